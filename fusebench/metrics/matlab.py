"""MATLAB's arithmetic, as the reference copies (Liu's toolbox, VIFB, MEFB) compute with it.

One implementation each of the rules several copies share: ``round`` (halves away from zero),
``rgb2gray`` of 8-bit data (the weighted sum rounded to a grey level) and Liu's ``normalize1``
(stretch to 0…255 and round).
"""

from __future__ import annotations

import numpy as np

from ..color import matlab_grey
from .common import row_blocks


def matlab_round(values: np.ndarray) -> np.ndarray:
    """MATLAB's ``round``: halves away from zero (``np.round`` rounds them to even).

    Exact: ``x − ⌊x⌋`` is representable, so 0.49999999999999994 stays 0, where ``⌊x + ½⌋``
    gives 1.

    Examples
    --------
    >>> matlab_round(np.array([0.5, 1.5, 2.5, -0.5, 0.49999999999999994])).tolist()
    [1.0, 2.0, 3.0, -1.0, 0.0]
    """
    magnitude = np.abs(values)
    whole = np.floor(magnitude)
    whole += (magnitude - whole) >= 0.5
    return np.copysign(whole, values)


def matlab_rgb2gray_uint8(image: np.ndarray) -> np.ndarray:
    """MATLAB's ``rgb2gray`` of ``uint8`` data, as float64 grey levels; a grey image passes.

    The weighted sum of :func:`fusebench.color.matlab_grey`, rounded half away from zero and
    kept within 0…255, as MATLAB's conversion back to ``uint8`` does.
    """
    if image.ndim == 2:
        return image
    return np.clip(matlab_round(matlab_grey(image)), 0, 255)


def liu_normalise(image: np.ndarray, *, divisor: float = 1.0) -> np.ndarray:
    """Liu's ``normalize1.m``: stretch to 0…255 by the image's min and max, then round.

    Parameters
    ----------
    image : ndarray
        Any shape (MEFB applies it to one channel, Liu to the whole image).
    divisor : float
        Divide by this first: 255 reproduces ``im2double`` of uint8 data. It changes which
        values land exactly on a rounding half: with max − min = 170, say, every odd offset
        is a half (1.5, 4.5, …) in exact arithmetic and falls either side after the division.

    Returns
    -------
    ndarray of float64
        Integer grey levels 0…255. An all-zero image is returned unchanged (divided); any other
        constant image gives NaN everywhere (0/0, as in MATLAB, which then fails indexing its
        histogram), so the metrics using it return NaN.

    Examples
    --------
    >>> liu_normalise(np.array([10.0, 12.0, 11.0, 20.0])).tolist()
    [0.0, 51.0, 26.0, 255.0]
    """
    data = np.asarray(image, dtype=np.float64)
    # dividing by a positive number keeps the order: the bounds are the image's, divided
    high, low = data.max() / divisor, data.min() / divisor
    if high == 0 and low == 0:
        return data / divisor
    normalised = np.empty(data.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        for rows in row_blocks(data.shape):
            normalised[rows] = matlab_round((data[rows] / divisor - low) / (high - low) * 255)
    return normalised
