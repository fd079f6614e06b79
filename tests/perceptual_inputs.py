"""Seeded test images for the perception-inspired metrics' oracle fixtures.

The fixtures in ``tests/data/perceptual_oracles.json`` hold the values the reference MATLAB code
(run unchanged under GNU Octave) and the CDDFuse evaluator computed on exactly these images.
"""

from __future__ import annotations

import numpy as np

CASES = (  # (seed, height, width, channels)
    (1, 64, 80, 1),
    (2, 70, 53, 1),
    (3, 50, 61, 3),
    (4, 57, 96, 3),
)


def case_images(seed: int, height: int, width: int, channels: int) -> list[np.ndarray]:
    """Source A, source B (smooth waves, a flat block with sharp edges, noise) and a fused
    image (a seeded blend of the two, with noise); uint8 grey levels as float64, (H, W) or
    (H, W, channels)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    shape = (height, width) if channels == 1 else (height, width, channels)
    images = []
    for k in range(2):
        wave = 128 + 90 * np.sin(x / (4 + 3 * k) + rng.uniform(0, 6)) * np.cos(y / (6 + k))
        if channels > 1:
            wave = wave[..., None] + rng.uniform(-30, 30, channels)
        image = wave + rng.normal(0, 10, shape)
        top, left = rng.integers(0, height // 2), rng.integers(0, width // 2)
        image[top : top + height // 3, left : left + width // 3] = rng.integers(0, 256)
        images.append(np.clip(np.round(image), 0, 255))
    share = rng.uniform(0.3, 0.7)
    blend = share * images[0] + (1 - share) * images[1] + rng.normal(0, 4, shape)
    images.append(np.clip(np.round(blend), 0, 255))
    return images
