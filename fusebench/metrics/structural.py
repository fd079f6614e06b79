"""The SSIM map and the metric ssim (docs/metrics.md, "ssim").

The computation reproduces Wang's reference MATLAB code ``ssim_index.m`` (2004): window
``fspecial('gaussian', 11, 1.5)`` normalised to sum 1, statistics by
``filter2(window, ·, 'valid')``, biased moments σ² = E[x²] − μ² and σ_xy = E[xy] − μ_x μ_y (all
from :mod:`.windows`), and the one-fraction SSIM formula of its ``C1 > 0 & C2 > 0`` branch.

:class:`WindowStatistics` pairs two images' moments for :func:`ssim_map` (and ``fssim``'s map);
:meth:`WindowStatistics.from_moments` builds it from moments kept per image (``fssim``, ``fblind``,
Piella's ``liu2012``), so each pair costs one more filter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..registry import register_metric
from .common import float_pair
from .windows import LocalMoments, Window, local_covariance, local_moments

SSIM_K1 = 0.01
SSIM_K2 = 0.03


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

    @classmethod
    def from_moments(cls, x: LocalMoments, y: LocalMoments) -> WindowStatistics:
        """The statistics of two images from their own moments: one more filter (σ_xy)."""
        return cls(
            mean_x=x.mean,
            mean_y=y.mean,
            var_x=x.variance,
            var_y=y.variance,
            cov_xy=local_covariance(x, y),
        )

    def window_rows(self, rows: slice) -> WindowStatistics:
        """The statistics of the windows in ``rows`` (views; :func:`.windows.map_in_blocks`)."""
        return WindowStatistics(
            self.mean_x[rows],
            self.mean_y[rows],
            self.var_x[rows],
            self.var_y[rows],
            self.cov_xy[rows],
        )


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
    window = Window.gaussian(shape)
    return WindowStatistics.from_moments(local_moments(x, window), local_moments(y, window))


def ssim_constants(data_range: float) -> tuple[float, float]:
    """C1 = (0.01 L)², C2 = (0.03 L)²."""
    return (SSIM_K1 * data_range) ** 2, (SSIM_K2 * data_range) ** 2


def ssim_map(
    stats: WindowStatistics,
    data_range: float,
    mean_squares: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """SSIM per window: (2μ_xμ_y + C1)(2σ_xy + C2) / ((μ_x² + μ_y² + C1)(σ_x² + σ_y² + C2)).

    Parameters
    ----------
    stats : WindowStatistics
        From :func:`window_statistics`.
    data_range : float
        L, which sets C1 and C2. With L > 0 both constants are positive, so the denominator is
        never zero (up to the round-off noted on :class:`WindowStatistics`, ≪ C2).
    mean_squares : tuple of ndarray, optional
        μ_x² and μ_y², when the caller has them (the same values).

    Returns
    -------
    ndarray
        Same shape as the statistics; 1 where the two windows are identical.
    """
    c1, c2 = ssim_constants(data_range)
    # the formula's operations in its order, in place (the statistics may be shared)
    numerator = stats.mean_x * stats.mean_y
    numerator *= 2
    numerator += c1
    term = stats.cov_xy * 2
    term += c2
    numerator *= term
    if mean_squares is None:
        denominator = stats.mean_x * stats.mean_x
        denominator += np.multiply(stats.mean_y, stats.mean_y, out=term)
    else:
        denominator = np.add(*mean_squares)
    denominator += c1
    np.add(stats.var_x, stats.var_y, out=term)
    term += c2
    denominator *= term
    numerator /= denominator
    return numerator


@register_metric(
    "ssim",
    direction="higher",
    kind="reference",
    range=(-1.0, 1.0),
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
