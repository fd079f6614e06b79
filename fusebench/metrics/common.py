"""Input handling shared by the metric families."""

from __future__ import annotations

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


LIU_2007_THESIS = ("Z. Liu, Investigations on multi-sensor image system and its surveillance "
                   "applications, PhD thesis, University of Ottawa, 2007")
