"""Seeded synthetic inputs of the structure-and-edge oracle fixtures.

The values of tests/data/structure_oracle.json were computed by the reference MATLAB code (Liu's
toolbox, MEFB) under GNU Octave, and by CDDFuse's evaluator, on exactly these arrays; the tests
regenerate them from the recorded kind, seed and shape.
"""

from __future__ import annotations

import numpy as np


def synthetic_case(
    kind: str, seed: int, shape: tuple[int, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(source A, source B, fused) of integer grey levels 0..255 as float64.

    kind
        ``"random"``: independent uniform levels, fused a rounded noisy mixture;
        ``"smooth"``: smooth shading with step edges and mild noise (no flat windows);
        ``"zeros"``: ``"random"`` with a 16×16 block that is 0 in all three images (the
        toolbox's 0/0 windows); ``"colour"``: ``"smooth"`` per channel, shape (H, W, 3).
    """
    rng = np.random.default_rng(seed)
    if kind == "colour":
        channels = [synthetic_case("smooth", seed * 10 + k, shape[:2]) for k in range(3)]
        return tuple(np.dstack([c[i] for c in channels]) for i in range(3))
    rows, cols = shape
    if kind in ("random", "zeros"):
        first = rng.integers(0, 256, shape).astype(float)
        second = rng.integers(0, 256, shape).astype(float)
    elif kind == "smooth":
        y, x = np.mgrid[0:rows, 0:cols] / max(shape)
        phase = rng.uniform(0, 2 * np.pi, 4)
        first = 120 + 60 * np.sin(7 * x + phase[0]) * np.cos(5 * y + phase[1]) + 50 * (x > 0.4)
        second = 110 + 70 * np.cos(6 * x * y + phase[2]) - 45 * (y > 0.55) + 30 * (x + y > 0.9)
        first = first + rng.normal(0, 2, shape)
        second = second + rng.normal(0, 2, shape)
    else:
        raise ValueError(kind)
    weight = rng.uniform(0.3, 0.7)
    fused = weight * first + (1 - weight) * second + rng.normal(0, 6, shape)
    images = [np.clip(np.round(image), 0, 255) for image in (first, second, fused)]
    if kind == "zeros":
        for image in images:
            image[8:24, 10:26] = 0
    return tuple(images)


CASES = [
    ("random", 1, (64, 48)),
    ("random", 2, (61, 47)),
    ("smooth", 3, (72, 96)),
    ("smooth", 4, (57, 83)),
    ("zeros", 5, (64, 64)),
    ("colour", 6, (48, 40, 3)),
]
