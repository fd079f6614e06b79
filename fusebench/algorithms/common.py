"""Checks shared by the multiresolution algorithms."""

from __future__ import annotations

import numbers

from ..errors import InputError, ParameterError
from ..ranges import Range

MAX_LEVELS = 16  # 2·2^16 pixels per side: deeper than any image, and 2**levels stays cheap
# the registered range of every algorithm's levels; images set their own limit (check_levels)
LEVELS_RANGE = {"levels": Range(1, MAX_LEVELS)}


def check_levels(shape: tuple[int, ...], levels: int, algorithm: str, coarsest: int = 2) -> None:
    """Refuse a decomposition depth the image cannot support.

    Parameters
    ----------
    shape : tuple of int
        Image shape (H, W).
    levels : int
        Requested number of decomposition levels (≥ 1).
    algorithm : str
        Name used in the message.
    coarsest : int
        Smallest side, in pixels, the coarsest level may have.
    """
    if isinstance(levels, bool) or not isinstance(levels, numbers.Integral) or levels < 1:
        raise ParameterError(f"{algorithm}: levels must be a positive integer, got {levels!r}")
    if levels > MAX_LEVELS:  # before 2**levels, which a huge value would never finish
        raise ParameterError(
            f"{algorithm}: levels must be an integer from 1 to {MAX_LEVELS}, got {levels}"
        )
    smallest = min(shape[:2])
    if smallest < coarsest * 2**levels:
        raise InputError(
            f"{algorithm}: a {shape[0]}×{shape[1]} image is too small for {levels} levels "
            f"(needs at least {coarsest * 2**levels} pixels per side; use fewer levels)"
        )
