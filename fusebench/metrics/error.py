"""Pixel-error reference metrics: rmse, nlse, psnr, corr (docs/metrics.md).

R is the reference, F the fused image, L the data range. The declared ranges are the bounds the
definitions guarantee for images within ``[0, L]`` (the harness' default ``output="image"``); a raw
fused array outside that interval can fall outside them (e.g. a PSNR below 0).
"""

from __future__ import annotations

import math

import numpy as np

from ..registry import register_metric
from .common import LIU_2007_THESIS, float_pair


def _sum_of_squared_differences(fused: np.ndarray, reference: np.ndarray) -> float:
    difference = (fused - reference).ravel()
    return float(np.dot(difference, difference))


@register_metric(
    "rmse", direction="lower", kind="reference", range=(0.0, math.inf), citation=LIU_2007_THESIS
)
def rmse(fused: np.ndarray, reference: np.ndarray) -> float:
    """Root-mean-square error √(mean (R − F)²).

    Parameters
    ----------
    fused, reference : ndarray
        Images of one shape.

    Returns
    -------
    float
        0 for identical images; in grey levels of the images' own scale.
    """
    fused, reference = float_pair(fused, reference)
    return math.sqrt(_sum_of_squared_differences(fused, reference) / fused.size)


@register_metric(
    "nlse", direction="lower", kind="reference", range=(0.0, math.inf), citation=LIU_2007_THESIS
)
def nlse(fused: np.ndarray, reference: np.ndarray) -> float:
    """Normalised least-square error √(Σ(R − F)² / ΣR²).

    Not symmetric: the error is normalised by the reference's energy.

    Parameters
    ----------
    fused, reference : ndarray
        Images of one shape.

    Returns
    -------
    float
        0 for identical images. Guard for an all-zero reference (ΣR² = 0): 0 when F is all zero
        too (no error), +inf otherwise (any error relative to zero energy).
    """
    fused, reference = float_pair(fused, reference)
    error = _sum_of_squared_differences(fused, reference)
    energy = float(np.dot(reference.ravel(), reference.ravel()))
    if energy == 0.0:
        return 0.0 if error == 0.0 else math.inf
    return math.sqrt(error / energy)


@register_metric(
    "psnr", direction="higher", kind="reference", range=(0.0, math.inf), citation=LIU_2007_THESIS
)
def psnr(fused: np.ndarray, reference: np.ndarray, data_range: float) -> float:
    """Peak signal-to-noise ratio 10 log10(L² / MSE), in dB.

    Parameters
    ----------
    fused, reference : ndarray
        Images of one shape.
    data_range : float
        Peak value L (255, 65535 or 1.0).

    Returns
    -------
    float
        +inf for identical images (MSE = 0); kept as inf so that it ranks first.
    """
    fused, reference = float_pair(fused, reference)
    mse = _sum_of_squared_differences(fused, reference) / fused.size
    if mse == 0.0:
        return math.inf
    return 10.0 * math.log10(data_range * data_range / mse)


@register_metric(
    "corr", direction="higher", kind="reference", range=(0.0, 1.0), citation=LIU_2007_THESIS
)
def corr(fused: np.ndarray, reference: np.ndarray) -> float:
    """Correlation 2 ΣR·F / (ΣR² + ΣF²).

    Not mean-removed: 1 only when F = R, and |corr| ≤ 1 for any images (ΣR² + ΣF² ≥ 2|ΣR·F|).

    Parameters
    ----------
    fused, reference : ndarray
        Images of one shape.

    Returns
    -------
    float
        In [0, 1] for non-negative images. Guard: the denominator is zero only when both images
        are all zero, i.e. identical, which gives 1.
    """
    fused, reference = float_pair(fused, reference)
    fused, reference = fused.ravel(), reference.ravel()
    energy = float(np.dot(reference, reference) + np.dot(fused, fused))
    if energy == 0.0:
        return 1.0
    return 2.0 * float(np.dot(reference, fused)) / energy
