"""Input handling and per-pixel blocking shared by the metric families."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..errors import InputError


def float_pair(first: np.ndarray, second: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two arrays of one shape as float64 (no copy when they already are).

    Integer inputs are converted so that differences and products cannot overflow; a shape
    mismatch is an :class:`~fusebench.errors.InputError` rather than silent broadcasting.
    """
    first = np.asarray(first, dtype=np.float64)
    second = np.asarray(second, dtype=np.float64)
    if first.shape != second.shape:
        raise InputError(f"images differ in shape: {first.shape} and {second.shape}")
    return first, second


LIU_2007_THESIS = (
    "Z. Liu, Investigations on multi-sensor image system and its surveillance "
    "applications, PhD thesis, University of Ottawa, 2007"
)


# Elements per block of row_blocks, 128 KiB of float64: a per-pixel computation's temporaries then
# stay in the processor's cache, where whole-image ones (3.5 MB at 768 × 576) make each NumPy
# operation several times slower per element.
PIXEL_BLOCK_SIZE = 16384


def row_blocks(shape: tuple[int, ...]) -> Iterator[slice]:
    """Consecutive slices of whole rows covering an array of ``shape``.

    Each covers about :data:`PIXEL_BLOCK_SIZE` elements (at least one row).
    """
    rows = shape[0]
    step = max(1, PIXEL_BLOCK_SIZE // max(1, int(np.prod(shape[1:]))))
    for start in range(0, rows, step):
        yield slice(start, min(start + step, rows))
