"""Local Gaussian-window statistics, the SSIM map, and the metric ssim (SPEC §4.1).

The computation reproduces Wang's reference MATLAB code ``ssim_index.m`` (2004): window
``fspecial('gaussian', 11, 1.5)`` normalised to sum 1, statistics by
``filter2(window, ·, 'valid')``, biased moments σ² = E[x²] − μ² and σ_xy = E[xy] − μ_x μ_y, and the one-fraction SSIM formula of
its ``C1 > 0 & C2 > 0`` branch. The 2-D window is separable (exp(−(u² + v²)/2σ²) is the outer
product of two 1-D Gaussians), so it is applied as two 1-D passes; results agree with a direct 2-D
filter to round-off (~1e-15 relative).

:func:`window_statistics` is the shared building block: ``fssim`` and Piella's ``liu2012`` variant
use it on intensities (and on phase-congruency maps), ``pblind_prime`` with ``shape="same"``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..errors import InputError, ParameterError
from ..registry import register_metric
from .common import float_pair

WINDOW_SIZE = 11
WINDOW_SIGMA = 1.5
SSIM_K1 = 0.01
SSIM_K2 = 0.03


def _gaussian_kernel(size: int, sigma: float) -> np.ndarray:
    """1-D factor of MATLAB's ``fspecial('gaussian', size, sigma)``, normalised to sum 1.

    fspecial also zeroes values below eps·max; for 11 taps at σ = 1.5 the smallest is ~1.5e-5 of
    the maximum, so that step changes nothing.
    """
    offsets = np.arange(size) - (size - 1) / 2
    kernel = np.exp(-offsets**2 / (2 * sigma**2))
    return kernel / kernel.sum()


GAUSSIAN_KERNEL = _gaussian_kernel(WINDOW_SIZE, WINDOW_SIGMA)


@dataclass(frozen=True)
class WindowStatistics:
    """Gaussian-weighted local moments of two images, one value per window position.

    Attributes
    ----------
    mean_x, mean_y : ndarray
        Local means μ_x, μ_y.
    var_x, var_y : ndarray
        Local variances E[x²] − μ² (biased, as in ``ssim_index.m``). The subtraction can leave a
        round-off of either sign (~1e-16·E[x²]) where the window is flat: clamp at 0 before a
        square root.
    cov_xy : ndarray
        Local covariance E[xy] − μ_x μ_y.
    """

    mean_x: np.ndarray
    mean_y: np.ndarray
    var_x: np.ndarray
    var_y: np.ndarray
    cov_xy: np.ndarray


def _window_filter(image: np.ndarray, shape: str) -> np.ndarray:
    """``filter2(window, image, shape)`` with the 11×11 Gaussian window, as two 1-D passes."""
    along_rows = ndimage.correlate1d(image, GAUSSIAN_KERNEL, axis=1, mode="constant", cval=0.0)
    # The column pass runs along the rows of the transposed view: scipy.ndimage filters the
    # contiguous axis about twice as fast.
    filtered = ndimage.correlate1d(along_rows.T, GAUSSIAN_KERNEL, axis=1, mode="constant",
                                   cval=0.0).T
    if shape == "same":
        return filtered
    margin = WINDOW_SIZE // 2
    return filtered[margin:-margin, margin:-margin]


def window_statistics(x: np.ndarray, y: np.ndarray, shape: str = "valid") -> WindowStatistics:
    """Local means, variances and covariance of two images in the 11×11 Gaussian window (σ = 1.5).

    Parameters
    ----------
    x, y : ndarray, shape (H, W)
        Images (or feature maps) of one shape.
    shape : {"valid", "same"}
        As MATLAB's ``filter2``: ``"valid"`` keeps the (H − 10) × (W − 10) windows lying wholly
        inside the image; ``"same"`` keeps H × W, the image zero-padded beyond its border.

    Returns
    -------
    WindowStatistics

    Raises
    ------
    InputError
        Images of different shapes, not 2-D, or smaller than the window for ``"valid"``.
    """
    x, y = float_pair(x, y)
    if x.ndim != 2:
        raise InputError(f"window statistics need 2-D images, got shape {x.shape}")
    if shape not in ("valid", "same"):
        raise ParameterError(f"shape must be 'valid' or 'same', not {shape!r}")
    if shape == "valid" and min(x.shape) < WINDOW_SIZE:
        raise InputError(f"a {x.shape[0]}×{x.shape[1]} image is smaller than the "
                         f"{WINDOW_SIZE}×{WINDOW_SIZE} window")
    mean_x = _window_filter(x, shape)
    mean_y = _window_filter(y, shape)
    return WindowStatistics(
        mean_x=mean_x,
        mean_y=mean_y,
        var_x=_window_filter(x * x, shape) - mean_x * mean_x,
        var_y=_window_filter(y * y, shape) - mean_y * mean_y,
        cov_xy=_window_filter(x * y, shape) - mean_x * mean_y,
    )


def ssim_constants(data_range: float) -> tuple[float, float]:
    """C1 = (0.01 L)², C2 = (0.03 L)²."""
    return (SSIM_K1 * data_range) ** 2, (SSIM_K2 * data_range) ** 2


def ssim_map(stats: WindowStatistics, data_range: float) -> np.ndarray:
    """SSIM per window: (2μ_xμ_y + C1)(2σ_xy + C2) / ((μ_x² + μ_y² + C1)(σ_x² + σ_y² + C2)).

    Parameters
    ----------
    stats : WindowStatistics
        From :func:`window_statistics`.
    data_range : float
        L, which sets C1 and C2. With L > 0 both constants are positive, so the denominator is
        never zero (up to the round-off noted on :class:`WindowStatistics`, ≪ C2).

    Returns
    -------
    ndarray
        Same shape as the statistics; 1 where the two windows are identical.
    """
    c1, c2 = ssim_constants(data_range)
    mean_product = stats.mean_x * stats.mean_y
    numerator = (2 * mean_product + c1) * (2 * stats.cov_xy + c2)
    denominator = ((stats.mean_x * stats.mean_x + stats.mean_y * stats.mean_y + c1)
                   * (stats.var_x + stats.var_y + c2))
    return numerator / denominator


@register_metric(
    "ssim", direction="higher", kind="reference", range=(-1.0, 1.0),
    citation="Z. Wang, A. C. Bovik, H. R. Sheikh, E. P. Simoncelli, Image quality assessment: "
             "from error visibility to structural similarity, IEEE Trans. Image Process. 13(4), "
             "600–612, 2004",
)
def ssim(fused: np.ndarray, reference: np.ndarray, data_range: float) -> float:
    """Structural similarity (Wang et al. 2004): mean of the SSIM map, as ``ssim_index.m``.

    11×11 Gaussian window σ = 1.5, 'valid' windows only, C1 = (0.01 L)², C2 = (0.03 L)², no
    downsampling.

    Parameters
    ----------
    fused, reference : ndarray, shape (H, W)
        Images of one shape, at least 11×11.
    data_range : float
        L (255, 65535 or 1.0).

    Returns
    -------
    float
        1 for identical images. Constant images need no guard: C1, C2 > 0, so two flat images
        score their luminance similarity (2μ_Rμ_F + C1)/(μ_R² + μ_F² + C1).

    Raises
    ------
    InputError
        Images smaller than the window (``ssim_index.m`` returns −inf there).
    """
    return float(np.mean(ssim_map(window_statistics(reference, fused), data_range)))
