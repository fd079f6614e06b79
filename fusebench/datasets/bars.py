"""``bars``: the toy pair of the thesis (Liu 2007, fig. 3.2).

Source A shows one bright horizontal bar across the centre of a dark square, source B the same bar
turned vertical; the ideal fusion is the cross both make, their pointwise maximum. Bars are
``size // 8`` thick (at least 1 pixel) and span the middle three quarters of the image, with square
ends; bar pixels are 255 and the background 0.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..registry import register_dataset
from .common import DATA_RANGE, MAX_SIZE, NOISE, SEED_RANGE, quantise, random_stream
from .sample import Sample

BACKGROUND = 0.0
BAR = 255.0


def bar_pair(size: int) -> tuple[np.ndarray, np.ndarray]:
    """The noiseless horizontal-bar and vertical-bar images of side ``size``."""
    if size < 8:
        raise ParameterError(f"bars: size must be at least 8, not {size}")
    thickness = max(1, size // 8)
    across = slice(size // 8, size - size // 8)
    centre = slice((size - thickness) // 2, (size - thickness) // 2 + thickness)
    horizontal = np.full((size, size), BACKGROUND)
    horizontal[centre, across] = BAR
    return horizontal, horizontal.T.copy()


@register_dataset(
    "bars",
    has_reference=True,
    modalities=("horizontal", "vertical"),
    citation="Z. Liu, PhD thesis, University of Ottawa, 2007, fig. 3.2",
    ranges={"size": (8, MAX_SIZE), "noise": NOISE, **SEED_RANGE},
)
def bars(*, size: int = 128, noise: float = 0.0, seed: int = 0):
    """Toy pair: a horizontal bar (A) and a vertical bar (B); reference = their pointwise maximum.

    Parameters
    ----------
    size : int
        Side of the square images (at least 8).
    noise : float
        Standard deviation (grey levels) of Gaussian noise added to each source, then rounded and
        clipped to 0..255; 0 gives the exact toy pair. The reference stays noiseless.
    seed : int
        Seed of the noise.

    Yields
    ------
    Sample
        One sample, id ``"bars"``; ``meta["bar_mask"]`` is the cross (bool).
    """
    horizontal, vertical = bar_pair(size)
    rng = random_stream(seed, "bars")
    sources = [
        quantise(image + noise * rng.standard_normal(image.shape)) if noise else image
        for image in (horizontal, vertical)
    ]
    reference = np.maximum(horizontal, vertical)
    yield Sample(
        id="bars",
        sources=sources,
        reference=reference,
        data_range=DATA_RANGE,
        source_names=("horizontal", "vertical"),
        meta={"bar_mask": reference == BAR, "noise": noise},
    )
