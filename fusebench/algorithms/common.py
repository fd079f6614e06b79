"""Checks shared by the multiresolution algorithms."""

from __future__ import annotations

import numbers

from ..errors import InputError, ParameterError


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
    smallest = min(shape[:2])
    if smallest < coarsest * 2**levels:
        raise InputError(
            f"{algorithm}: a {shape[0]}×{shape[1]} image is too small for {levels} levels "
            f"(needs at least {coarsest * 2**levels} pixels per side; use fewer levels)"
        )
