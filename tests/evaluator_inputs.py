"""Inputs on which CDDFuse's evaluator was run as an oracle (tests/data/cddfuse_evaluator.json).

Generated triples (F, A, B) are rebuilt from their seed; real ones from the VIFB pairs in
../shared/data as the rounded BT.601 luminance of the files (the evaluator scores grey images).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

GENERATED_SHAPE = (72, 96)


def generated_triple(kind: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F, A, B) of one generated case: grey levels 0…255 (F raw for ``kind="raw-fused"``)."""
    rng = np.random.default_rng(seed)
    rows, cols = GENERATED_SHAPE
    if kind in ("random", "raw-fused"):
        first = rng.integers(0, 256, GENERATED_SHAPE).astype(np.float64)
        second = rng.integers(0, 256, GENERATED_SHAPE).astype(np.float64)
    elif kind == "smooth-edges":
        y, x = np.mgrid[0:rows, 0:cols]
        first = 60 + 1.5 * x + 80 * (y > rows // 2) + rng.normal(0, 3, GENERATED_SHAPE)
        second = 200 - 1.2 * y + 50 * (x > cols // 3) + rng.normal(0, 3, GENERATED_SHAPE)
    elif kind == "flat-regions":
        first = np.full(GENERATED_SHAPE, 40.0)
        first[10:40, 20:70] = 180 + rng.integers(-5, 6, (30, 50))
        second = np.full(GENERATED_SHAPE, 120.0)
        second[30:, :48] = 20.0
    else:
        raise ValueError(kind)
    first, second = (np.clip(np.round(s), 0, 255) for s in (first, second))
    fused = 0.5 * first + 0.5 * second + rng.normal(0, 4, GENERATED_SHAPE)
    fused = np.clip(fused, 0, 255)
    if kind == "flat-regions":
        fused[:20, :30] = 77.0  # a flat patch in F too
    if kind != "raw-fused":
        fused = np.round(fused)
    return fused, first, second


GENERATED_CASES = [
    ("random", 1),
    ("random", 2),
    ("smooth-edges", 3),
    ("flat-regions", 4),
    ("raw-fused", 5),
]
REAL_CASES = [("fight", "ADF"), ("kettle", "CNN"), ("manWalking", "GFF")]


def real_triple(shared_data: Path, pair: str, method: str):
    """(F, VI, IR) of a VIFB pair and method, each the rounded luminance of its file."""
    from fusebench import read_image
    from fusebench.color import luminance

    root = shared_data / "VIFB-checkout"

    def grey(path: Path) -> np.ndarray:
        return np.round(luminance(read_image(path)[0]))

    return (
        grey(root / "output" / "fused_images" / f"{pair}_{method}.jpg"),
        grey(root / "input" / "VI" / f"{pair}.jpg"),
        grey(root / "input" / "IR" / f"{pair}.jpg"),
    )


def matlab_case(kind: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F, VI, IR) uint8-valued inputs VIFB's MATLAB code ran on (tests/data/vifb_octave.json).

    ``narrow``: grey images spanning only part of 0…255 (VIFB's MI stretches them);
    ``colour``: colour F and VI, grey IR; ``grey-fused``: grey F, colour VI, grey IR.
    """
    rng = np.random.default_rng(seed)
    shape = (40, 52)
    if kind == "narrow":
        vi = rng.integers(60, 120, shape)
        ir = rng.integers(10, 250, shape)
        fused = np.round((vi + ir) / 2 + rng.normal(0, 3, shape)).clip(40, 200)
    elif kind in ("colour", "grey-fused"):
        vi = rng.integers(0, 256, shape + (3,))
        ir = rng.integers(0, 256, shape)
        fused = np.round(0.5 * vi + 0.5 * ir[..., None] + rng.normal(0, 5, shape + (3,)))
        fused = fused.clip(0, 255)
        if kind == "grey-fused":
            fused = fused[..., 1]
    else:
        raise ValueError(kind)
    return tuple(np.asarray(x, dtype=np.float64) for x in (fused, vi, ir))


MATLAB_CASES = [("narrow", 11), ("narrow", 12), ("colour", 13), ("grey-fused", 14)]
