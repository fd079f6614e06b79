"""Seeded folder pairs for the tests that pin a folder suite's scores (test_stream_samples.py).

Only :func:`fusebench.images.write_image` is used, so that an older fusebench writes the same files.
"""

import numpy as np

from fusebench.images import write_image

PAIRS = ("p1", "p2", "p3")


def write_folder_pairs(root):
    """Grey infrared, colour visible and a grey reference per pair, 40 × 48 PNG files."""
    for index, sample in enumerate(PAIRS):
        rng = np.random.default_rng(index)
        scene = rng.integers(0, 256, (40, 48)).astype(float)
        write_image(root / "ir" / f"{sample}.png", np.round(scene * 0.8))
        visible = np.stack([scene, np.roll(scene, 3, axis=1), 255 - scene], axis=-1)
        write_image(root / "vi" / f"{sample}.png", visible)
        write_image(root / "gt" / f"{sample}.png", scene)


def folder_suite_table(root):
    return {
        "suite": {"name": "folder-scores", "metrics": ["rmse", "ssim", "qabf", "en"]},
        "datasets": [
            {
                "name": "folder",
                "root": str(root),
                "sources": ["ir/*.png", "vi/*.png"],
                "reference": "gt/*.png",
            }
        ],
        "algorithms": [{"name": "average"}, {"name": "laplacian", "levels": 2}],
    }
