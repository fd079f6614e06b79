"""Similarity of the fused image to the sources: six metrics of kind ``"blind"``.

psnr_sources, mse_sources, rmse_sources, ssim_sources, cc and scd.

F is the fused image, S_1 … S_n the sources, L the data range. The defaults combine the sources
as their papers do or, where a paper defines a two-image measure only, by the mean over the
sources. The variants reproduce the circulating copies (see :mod:`.statistics` for the naming):
VIFB's and MEFB's ``metricsPsnr/Rmse/Ssim.m`` (single-channel functions, scored with
``colour="per-channel"``) and CDDFuse's ``utils/Evaluator.py`` (float32 images, two sources).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..errors import InputError
from ..registry import register_metric
from .common import float_pair
from .copies import CDDFUSE_2023, MEFB_2021, VIFB_2020, evaluator_array, matlab_channel_views
from .features import FeatureCache
from .structural import WindowStatistics, ssim_constants, ssim_map
from .windows import Window, cached_moments, map_in_blocks

JAGALINGAM_2015 = (
    "P. Jagalingam, A. V. Hegde, A review of quality metrics for fused image, "
    "Aquatic Procedia 4, 133–142, 2015"
)
MA_2019 = (
    "J. Ma, Y. Ma, C. Li, Infrared and visible image fusion methods and applications: a "
    "survey, Information Fusion 45, 153–178, 2019"
)
WANG_2004 = (
    "Z. Wang, A. C. Bovik, H. R. Sheikh, E. P. Simoncelli, Image quality assessment: from "
    "error visibility to structural similarity, IEEE Trans. Image Process. 13(4), "
    "600–612, 2004"
)
ASLANTAS_2015 = (
    "V. Aslantas, E. Bendes, A new image quality metric for image fusion: the sum of "
    "the correlations of differences, AEU Int. J. Electron. Commun. 69(12), "
    "1890–1896, 2015"
)
VIFB_PEAK = 255.0
# skimage ≤ 0.19 took a float image's data range as that of its dtype, [−1, 1]: the evaluator's
# SSIM of float32 images in 0…255 ran with L = 2
EVALUATOR_SSIM_RANGE = 2.0
EVALUATOR_SSIM_WINDOW = 7  # structural_similarity's default uniform window
EVALUATOR_SAMPLE_COVARIANCE = EVALUATOR_SSIM_WINDOW**2 / (EVALUATOR_SSIM_WINDOW**2 - 1)


def _squared_error_sum(source: np.ndarray, fused: np.ndarray) -> float:
    source, fused = float_pair(source, fused)
    difference = (source - fused).ravel()
    return float(np.dot(difference, difference))


def _mean_squared_errors(fused: np.ndarray, sources: Sequence[np.ndarray]) -> list[float]:
    return [_squared_error_sum(source, fused) / fused.size for source in sources]


def _evaluator_pair(fused: np.ndarray, sources: Sequence[np.ndarray]):
    """F, A, B in float32, as the evaluator scores them (exactly two sources)."""
    if len(sources) != 2:
        raise InputError(f"CDDFuse's evaluator scores two sources, got {len(sources)}")
    return evaluator_array(fused), evaluator_array(sources[0]), evaluator_array(sources[1])


# --- mse_sources, rmse_sources, psnr_sources ----------------------------------------------------


@register_metric(
    "mse_sources",
    kind="blind",
    direction="lower",
    range=(0.0, math.inf),
    citation=MA_2019,
    summary="Mean over the sources of the mean squared error MSE(S_i, F)",
)
def mse_sources(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """Mean squared error of F against the sources, 1/n Σ_i mean (S_i − F)².

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray
        Images of the fused image's shape.

    Returns
    -------
    float
        ≥ 0 (grey levels squared); 0 only when F equals every source.
    """
    return float(np.mean(_mean_squared_errors(fused, sources)))


@register_metric(
    "mse_sources",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's MSE: the default for two sources, in float32",
)
def mse_sources_cddfuse(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """(mean (A − F)² + mean (B − F)²)/2 in float32, as the evaluator's ``MSE``."""
    return float(_evaluator_mse(*_evaluator_pair(fused, sources)))


def _evaluator_mse(fused: np.ndarray, first: np.ndarray, second: np.ndarray) -> np.floating:
    return (np.mean((first - fused) ** 2) + np.mean((second - fused) ** 2)) / 2


@register_metric(
    "rmse_sources",
    kind="blind",
    direction="lower",
    range=(0.0, math.inf),
    citation=JAGALINGAM_2015,
    summary="Mean over the sources of RMSE(S_i, F) = √(mean (S_i − F)²)",
)
def rmse_sources(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """Root-mean-square error of F against the sources, 1/n Σ_i √(mean (S_i − F)²).

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray

    Returns
    -------
    float
        ≥ 0, in grey levels.
    """
    return float(np.mean(np.sqrt(_mean_squared_errors(fused, sources))))


def _vifb_errors(fused: np.ndarray, sources: Sequence[np.ndarray]) -> list[float]:
    """VIFB's per-source "mse": √(Σ (S_i − F)²) / (MN), which is RMSE/√(MN)."""
    return [math.sqrt(_squared_error_sum(source, fused)) / fused.size for source in sources]


@register_metric(
    "rmse_sources",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsRmse.m: the mean of √(Σ (S_i − F)²)/(MN), i.e. RMSE/√(MN)",
)
def rmse_sources_vifb(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """Mean over the sources of √(Σ (S_i − F)²) / (MN): VIFB's "Rmse", RMSE divided by √(MN)."""
    return float(np.mean(_vifb_errors(fused, sources)))


@register_metric(
    "psnr_sources",
    kind="blind",
    direction="higher",
    range=(0.0, math.inf),
    citation=JAGALINGAM_2015,
    summary="10 log10(L² / MSE), MSE the mean over the sources of MSE(S_i, F)",
)
def psnr_sources(fused: np.ndarray, sources: list[np.ndarray], data_range: float) -> float:
    """Peak signal-to-noise ratio of F against the sources, 10 log10(L² / MSE), in dB.

    MSE is :func:`mse_sources`, the mean of the sources' mean squared errors.

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray
    data_range : float
        The peak L.

    Returns
    -------
    float
        +inf when F equals every source (MSE = 0).
    """
    mse = mse_sources(fused, sources)
    return math.inf if mse == 0.0 else 10.0 * math.log10(data_range * data_range / mse)


@register_metric(
    "psnr_sources",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsPsnr.m: 20 log10(255 / √e), e the mean of the sources' "
    "√(Σ (S_i − F)²)/(MN) instead of their MSE",
)
@register_metric(
    "psnr_sources", variant="mefb", citation=MEFB_2021, summary="MEFB's metricsPsnr.m: as VIFB's"
)
def psnr_sources_vifb(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """20 log10(255 / √e), e = mean over the sources of √(Σ (S_i − F)²) / (MN) (VIFB's, MEFB's)."""
    error = float(np.mean(_vifb_errors(fused, sources)))
    return math.inf if error == 0.0 else 20.0 * math.log10(VIFB_PEAK / math.sqrt(error))


@register_metric(
    "psnr_sources",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's PSNR: peak max(F) instead of L, in float32",
)
def psnr_sources_cddfuse(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """10 log10(max(F)² / MSE), MSE as :func:`mse_sources_cddfuse`, in float32."""
    fused, first, second = _evaluator_pair(fused, sources)
    with np.errstate(divide="ignore"):
        return float(10 * np.log10(np.max(fused) ** 2 / _evaluator_mse(fused, first, second)))


# --- ssim_sources --------------------------------------------------------------------------------


def _wang_ssim_scores(
    fused: np.ndarray, sources: Sequence[np.ndarray], data_range: float, features: FeatureCache
) -> list[float]:
    """Wang's SSIM (as the metric ``ssim``) of every source with F.

    Each image's moments come from the cache (F's are shared with the other metrics of the
    ``ssim`` window, ``qy``'s among them).
    """
    window = Window.gaussian()
    fused_moments = cached_moments(features, fused, window)
    return [
        _mean_ssim(
            WindowStatistics.from_moments(cached_moments(features, source, window), fused_moments),
            data_range,
        )
        for source in sources
    ]


def _mean_ssim(pair: WindowStatistics, data_range: float) -> float:
    """The mean of :func:`.structural.ssim_map`, computed a block of windows at a time."""
    return float(
        np.mean(
            map_in_blocks(
                lambda rows: ssim_map(pair.window_rows(rows), data_range), pair.mean_x.shape
            )
        )
    )


@register_metric(
    "ssim_sources",
    kind="blind",
    direction="higher",
    range=(-1.0, 1.0),
    citation=WANG_2004,
    summary="Mean over the sources of Wang's SSIM(S_i, F) (11×11 Gaussian, σ = 1.5, "
    "'valid' windows)",
)
def ssim_sources(
    fused: np.ndarray, sources: list[np.ndarray], data_range: float, features: FeatureCache
) -> float:
    """Structural similarity of F to the sources, 1/n Σ_i SSIM(S_i, F).

    SSIM is the metric ``ssim`` (Wang's ``ssim_index.m``: 11×11 Gaussian window, σ = 1.5, 'valid'
    windows, C1 = (0.01 L)², C2 = (0.03 L)²), each source's moments from the feature cache.

    Parameters
    ----------
    fused : ndarray, shape (H, W), at least 11×11
    sources : list of ndarray
    data_range : float
        L.
    features : FeatureCache

    Returns
    -------
    float
        In [−1, 1]; 1 when F equals every source.
    """
    return float(np.mean(_wang_ssim_scores(fused, sources, data_range, features)))


@register_metric(
    "ssim_sources",
    variant="vifb",
    range=(-2.0, 2.0),
    colour=True,
    citation=VIFB_2020,
    summary="VIFB's metricsSsim.m: the sum (not the mean) of the sources' SSIM, "
    "L = 255; colour as VIFB (per channel; rounded rgb2gray for a grey F)",
)
def ssim_sources_vifb(
    fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache
) -> float:
    """Σ_i SSIM(S_i, F), Wang's SSIM with L = 255 (VIFB's copy; n · the default for 8-bit data).

    Colour images are handled as VIFB's wrapper does
    (:func:`~fusebench.metrics.copies.matlab_channel_views`), whatever the colour mode: the
    channel scores are averaged.
    """
    return float(
        np.mean(
            [
                sum(_wang_ssim_scores(channel, channel_sources, VIFB_PEAK, features))
                for channel, channel_sources in matlab_channel_views(fused, sources, features)
            ]
        )
    )


@dataclass(frozen=True)
class EvaluatorMoments:
    """One image's local moments as scikit-image's SSIM takes them, in float32.

    7×7 uniform window with reflected borders (``ndimage.uniform_filter``); ``variance`` is the
    sample variance 49/48 (E[x²] − μ²), ``mean_square`` μ².
    """

    image: np.ndarray
    mean: np.ndarray
    variance: np.ndarray
    mean_square: np.ndarray


def _evaluator_box_mean(image: np.ndarray) -> np.ndarray:
    return ndimage.uniform_filter(image, size=EVALUATOR_SSIM_WINDOW)


def evaluator_moments(image: np.ndarray) -> EvaluatorMoments:
    """:class:`EvaluatorMoments` of an image (at least 7×7), converted to float32."""
    image = evaluator_array(image)
    if image.ndim != 2 or min(image.shape) < EVALUATOR_SSIM_WINDOW:
        raise InputError(f"scikit-image's SSIM needs 2-D images of at least 7×7, got {image.shape}")
    mean = _evaluator_box_mean(image)
    variance = EVALUATOR_SAMPLE_COVARIANCE * (_evaluator_box_mean(image * image) - mean * mean)
    return EvaluatorMoments(image, mean, variance, mean**2)


def evaluator_ssim(first: EvaluatorMoments, second: EvaluatorMoments) -> float:
    """``structural_similarity(first, second, data_range=2)`` of scikit-image 0.19 (its defaults).

    Its float32 operations in its order (the same value bit for bit), from the two images' own
    moments: the mean of the SSIM map with the 3-pixel border cropped, summed in float64.
    """
    c1, c2 = ssim_constants(EVALUATOR_SSIM_RANGE)
    covariance = EVALUATOR_SAMPLE_COVARIANCE * (
        _evaluator_box_mean(first.image * second.image) - first.mean * second.mean
    )
    numerator = (2 * first.mean * second.mean + c1) * (2 * covariance + c2)
    denominator = (first.mean_square + second.mean_square + c1) * (
        first.variance + second.variance + c2
    )
    border = EVALUATOR_SSIM_WINDOW // 2
    return float((numerator / denominator)[border:-border, border:-border].mean(dtype=np.float64))


@register_metric(
    "ssim_sources",
    variant="cddfuse",
    range=(-2.0, 2.0),
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's SSIM: the sum of scikit-image's default SSIM (7×7 "
    "box, sample covariance) with L = 2, in float32",
)
def ssim_sources_cddfuse(
    fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache
) -> float:
    """SSIM(F, A) + SSIM(F, B) as the evaluator's scikit-image 0.19 computed them.

    ``structural_similarity`` with its defaults (7×7 uniform window, sample covariance, the
    3-pixel border cropped) on the float32 images, with the data range it then took for float
    images, 2: C1 = 4e-4 and C2 = 3.6e-3 are negligible at grey levels 0…255, so flat windows
    score by round-off. :func:`evaluator_ssim` repeats scikit-image's computation (a second SSIM
    with another window and covariance, not the metric ``ssim``'s), F's moments once for both
    sources and the sources' from the feature cache (``"evaluator_moments"``).
    """
    if len(sources) != 2:
        raise InputError(f"CDDFuse's evaluator scores two sources, got {len(sources)}")
    fused_moments = evaluator_moments(fused)
    return float(
        sum(
            evaluator_ssim(
                fused_moments, features.get("evaluator_moments", evaluator_moments, source)
            )
            for source in sources
        )
    )


# --- cc, scd -------------------------------------------------------------------------------------


def _correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Pearson correlation of two images; 0 when either is constant (no linear relation to see)."""
    return _centred_correlation(_Centred(x), _Centred(y))


class _Centred:
    """An image minus its mean, flattened, with its sum of squares (a correlation's parts)."""

    def __init__(self, image: np.ndarray):
        self.values = (image - image.mean()).ravel()
        self.squares = float(np.dot(self.values, self.values))


def _centred_correlation(x: _Centred, y: _Centred) -> float:
    norm = math.sqrt(x.squares * y.squares)
    return 0.0 if norm == 0.0 else float(np.dot(x.values, y.values)) / norm


def _evaluator_correlation(x: np.ndarray, y: np.ndarray) -> np.floating:
    """Pearson correlation as the evaluator writes it, in float32; NaN for a constant image."""
    dx = x - np.mean(x)
    dy = y - np.mean(y)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sum(dx * dy) / np.sqrt(np.sum(dx**2) * np.sum(dy**2))


@register_metric(
    "cc",
    kind="blind",
    direction="higher",
    range=(-1.0, 1.0),
    citation=MA_2019,
    summary="Mean over the sources of the Pearson correlation r(S_i, F)",
)
def cc(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """Correlation coefficient of F with the sources, 1/n Σ_i r(S_i, F).

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray

    Returns
    -------
    float
        In [−1, 1]. A term whose source or fused image is constant counts 0.

    Examples
    --------
    >>> ramp = np.arange(16.0).reshape(4, 4)
    >>> cc(ramp, [ramp, 2 * ramp + 1])
    1.0
    """
    fused = np.asarray(fused, dtype=np.float64)
    centred = _Centred(fused)  # once for every source
    return float(
        np.mean(
            [
                _centred_correlation(_Centred(float_pair(source, fused)[0]), centred)
                for source in sources
            ]
        )
    )


@register_metric(
    "cc",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's CC: the default in float32; NaN for a constant image",
)
def cc_cddfuse(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """(r(A, F) + r(B, F))/2 in float32, as the evaluator's ``CC``."""
    fused, first, second = _evaluator_pair(fused, sources)
    return float((_evaluator_correlation(first, fused) + _evaluator_correlation(second, fused)) / 2)


def _two_sources(sources: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    if len(sources) != 2:
        raise InputError(f"SCD is defined for two sources, got {len(sources)}")
    return sources[0], sources[1]


@register_metric(
    "scd",
    kind="blind",
    direction="higher",
    range=(-2.0, 2.0),
    citation=ASLANTAS_2015,
    summary="Sum of the correlations of differences r(F − S_2, S_1) + r(F − S_1, S_2)",
)
def scd(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """Sum of the correlations of differences (Aslantas & Bendes 2015), two sources.

    F − S_2 is what the fusion took from S_1 (and F − S_1 from S_2):
    SCD = r(F − S_2, S_1) + r(F − S_1, S_2), r the Pearson correlation.

    Parameters
    ----------
    fused : ndarray
    sources : list of two ndarray

    Returns
    -------
    float
        In [−2, 2]. A term whose image is constant counts 0 (e.g. F = S_1 + c makes F − S_1
        constant).

    Raises
    ------
    InputError
        Not exactly two sources.
    """
    first, second = (np.asarray(s, dtype=np.float64) for s in _two_sources(sources))
    fused = np.asarray(fused, dtype=np.float64)
    return _correlation(*float_pair(fused - second, first)) + _correlation(
        *float_pair(fused - first, second)
    )


@register_metric(
    "scd",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's SCD: the default in float32; NaN for a constant difference",
)
def scd_cddfuse(fused: np.ndarray, sources: list[np.ndarray]) -> float:
    """r(A, F − B) + r(B, F − A) in float32, as the evaluator's ``SCD``."""
    fused, first, second = _evaluator_pair(fused, sources)
    return float(
        _evaluator_correlation(first, fused - second)
        + _evaluator_correlation(second, fused - first)
    )
