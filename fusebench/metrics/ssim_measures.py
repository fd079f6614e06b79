"""SSIM-based fusion metrics: ``qc`` (Cvejic) and ``qy`` (Yang).

``qc`` (Cvejic et al. 2005)
    Local quality indices of the fused image against each source, weighted by how much of the
    fused image's covariance each source accounts for.
``qy`` (Yang et al. 2008)
    SSIM of the fused image against the sources, variance-weighted where the sources agree
    (SSIM(A, B) ≥ 0.75) and the better of the two where they do not.

Variants reproduce Liu's toolbox (``liu2012``: ``metricCvejic.m`` with ``sw = 2``,
``metricYang.m``) and MEFB (``mefb``: ``metricsQc.m``, ``metricsQy.m``, Liu's code behind MEFB's
colour wrapper, :mod:`.mefb`).

``qc`` and ``qy`` compare two sources with each other (a covariance share, SSIM(A, B)): they
take exactly two.

The toolbox's local SSIM ("``ssim_yang``", shared by ``qc:liu2012`` and ``qy:liu2012``) is
Wang's formula in a 7×7 Gaussian window (σ = 1.5, 'valid') with C1 = C2 = 2e-16, so it is
the universal quality index up to those constants. Flat windows (all values equal) get variance
and covariance exactly 0, as exact arithmetic gives: computed as E[x²] − μ², they hold
round-off of either sign (~1e-12 for grey level 255) that C = 2e-16 does not dominate, so the
SSIM of two flat windows, and the weights σ_AF / (σ_AF + σ_BF), σ_A² / (σ_A² + σ_B²), would be
ratios of round-off. GNU Octave running the copies unchanged gets such values (Q_Y = NaN, Q_C =
39 on MEFB's ICCV_10 with DEM, whose bright source is 22 % saturated) where MEFB's published
MATLAB numbers are 0.68751 and 0.56498; with exact flat windows fusebench reproduces those
(see docs/metrics.md). Windows without flat parts are the copies' to round-off.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..errors import InputError
from ..registry import register_metric
from .features import FeatureCache
from .gradient import LIU_2012_TPAMI
from .matlab import matlab_rgb2gray_uint8
from .mefb import MEFB_2021, mefb_score
from .piella import uiqi_map
from .structural import WindowStatistics, ssim_map
from .windows import (
    LocalMoments,
    Window,
    _gaussian_kernel,
    cached_moments,
    flat_windows,
    local_covariance,
    map_in_blocks,
    separable_filter,
)

CVEJIC_2005 = (
    "N. Cvejic, A. Łoza, D. Bull, N. Canagarajah, A similarity metric for assessment "
    "of image fusion algorithms, Int. J. Signal Processing 2(3), 178–182, 2005"
)
YANG_2008 = (
    "C. Yang, J.-Q. Zhang, X.-R. Wang, X. Liu, A novel similarity based quality metric "
    "for image fusion, Information Fusion 9(2), 156–160, 2008"
)

YANG_THRESHOLD = 0.75  # SSIM(A, B) from which the sources count as agreeing
LIU_SSIM_SIZE = 7
LIU_SSIM_CONSTANT = 2e-16  # ssim_yang's C1 = C2
LIU_SSIM_KERNEL = _gaussian_kernel(LIU_SSIM_SIZE, 1.5)
UIQI_WINDOW = Window.box(8)  # Wang & Bovik's 8×8 sliding window


def _two_sources(name: str, sources: Sequence[np.ndarray]) -> None:
    if len(sources) != 2:
        raise InputError(f"{name} compares two sources with each other; got {len(sources)}")


# --- the toolbox's local SSIM (qc:liu2012, qy:liu2012) ------------------------------------------


def _liu_filter(image: np.ndarray) -> np.ndarray:
    """``filter2(fspecial('gaussian', 7, 1.5), image, 'valid')`` (separable, C-contiguous).

    :func:`.windows.separable_filter`'s band-matrix column pass (agrees with two
    ``correlate1d`` passes to ~5e-16 relative, at about half the cost).
    """
    return separable_filter(image, LIU_SSIM_KERNEL, "valid")


@dataclass(frozen=True)
class LiuMoments:
    """One image's local mean and variance E[x²] − μ² in ``ssim_yang``'s window.

    ``flat`` marks the windows whose values are all equal; their variance is exactly 0.
    """

    image: np.ndarray
    mean: np.ndarray
    variance: np.ndarray
    flat: np.ndarray

    def window_rows(self, rows: slice) -> LiuMoments:
        """The moments of the windows in ``rows``, with the image rows they cover.

        As :meth:`.windows.LocalMoments.window_rows`: filtered blocks starting at multiples of 16
        rows give exactly those rows of the whole image's filters.
        """
        image_rows = slice(rows.start, rows.stop + LIU_SSIM_SIZE - 1)
        return LiuMoments(
            self.image[image_rows], self.mean[rows], self.variance[rows], self.flat[rows]
        )


def liu_moments(image: np.ndarray) -> LiuMoments:
    """:class:`LiuMoments` of an image (at least 11×11, as ``ssim_yang`` requires)."""
    image = np.ascontiguousarray(image, dtype=np.float64)
    if image.ndim != 2 or min(image.shape) < 11:
        raise InputError(
            f"the toolbox's SSIM needs 2-D images of at least 11×11, got {image.shape}"
        )
    mean = _liu_filter(image)
    variance = _liu_filter(image * image)
    variance -= mean * mean
    flat = flat_windows(image, LIU_SSIM_SIZE)
    variance[flat] = 0.0
    return LiuMoments(image, mean, variance, flat)


def _cached_liu_moments(features: FeatureCache, image: np.ndarray) -> LiuMoments:
    return features.get("liu_ssim_moments", liu_moments, image)


def _liu_mean_square(features: FeatureCache, image: np.ndarray) -> np.ndarray:
    """μ² of an image's :class:`LiuMoments`, cached (feature ``"liu_ssim_mean_square"``)."""

    def square(image: np.ndarray) -> np.ndarray:
        mean = _cached_liu_moments(features, image).mean
        return mean * mean

    return features.get("liu_ssim_mean_square", square, image)


def liu_covariance(first: LiuMoments, second: LiuMoments) -> np.ndarray:
    """``ssim_yang``'s covariance σ_12 = E[xy] − μ_1 μ_2 of two images.

    Exactly 0 where either window is flat.
    """
    if first.image.shape != second.image.shape:
        raise InputError(f"images differ in shape: {first.image.shape} and {second.image.shape}")
    covariance = _liu_filter(first.image * second.image)
    covariance -= first.mean * second.mean
    covariance[first.flat | second.flat] = 0.0
    return covariance


def liu_ssim(
    first: LiuMoments,
    second: LiuMoments,
    covariance: np.ndarray,
    mean_squares: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """``ssim_yang``'s SSIM map of two images from their moments and :func:`liu_covariance`.

    ((2 μ_1 μ_2 + C)(2 σ_12 + C)) / ((μ_1² + μ_2² + C)(σ_1² + σ_2² + C)), C = 2e-16, in the
    toolbox's order of operations. The arguments may be blocks of window rows
    (:meth:`LiuMoments.window_rows`, for :func:`.windows.map_in_blocks`); ``mean_squares``
    are μ_1² and μ_2² when the caller has them (the same values).
    """
    # the same operations in the same order as the formula, in place (fewer temporaries)
    numerator = first.mean * second.mean
    numerator *= 2
    numerator += LIU_SSIM_CONSTANT
    term = covariance * 2
    term += LIU_SSIM_CONSTANT
    numerator *= term
    if mean_squares is not None:
        denominator = np.add(*mean_squares)
    else:
        denominator = first.mean * first.mean
        np.multiply(second.mean, second.mean, out=term)
        denominator += term
    denominator += LIU_SSIM_CONSTANT
    np.add(first.variance, second.variance, out=term)
    term += LIU_SSIM_CONSTANT
    denominator *= term
    with np.errstate(divide="ignore", invalid="ignore"):
        numerator /= denominator
    return numerator


def _liu_ssim_with_fused(
    features: FeatureCache,
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    compute: Callable[[slice, list[np.ndarray], list[np.ndarray]], np.ndarray],
) -> np.ndarray:
    """The map ``compute(rows, ssim_maps, covariances)``, a block of window rows at a time.

    ``ssim_maps`` and ``covariances`` are each source's with F in those rows
    (:func:`.windows.map_in_blocks`). The covariances are filtered over the whole image (a
    Gaussian filter costs more in blocks) and are this call's own (``compute`` may overwrite
    them); μ² of the sources comes from the cache, F's is computed per block.
    """
    fused_moments = _cached_liu_moments(features, fused)
    source_moments = [_cached_liu_moments(features, source) for source in sources]
    source_squares = [_liu_mean_square(features, source) for source in sources]
    covariances = [liu_covariance(moments, fused_moments) for moments in source_moments]

    def block(rows: slice) -> np.ndarray:
        fused_rows = fused_moments.window_rows(rows)
        fused_square = fused_rows.mean * fused_rows.mean
        maps = [
            liu_ssim(
                moments.window_rows(rows),
                fused_rows,
                covariance[rows],
                (square[rows], fused_square),
            )
            for moments, square, covariance in zip(source_moments, source_squares, covariances)
        ]
        return compute(rows, maps, [covariance[rows] for covariance in covariances])

    return map_in_blocks(block, fused_moments.mean.shape)


# --- qc ------------------------------------------------------------------------------------------


def _mean_square(features: FeatureCache, image: np.ndarray, moments: LocalMoments) -> np.ndarray:
    """μ² of an image's window moments, cached (a source's, per sample)."""
    return features.get(
        "window_mean_square",
        lambda _, window: moments.mean * moments.mean,
        image,
        window=moments.window,
    )


def covariance_share(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Cvejic's sim = σ_AF / (σ_AF + σ_BF) clipped to [0, 1]; ½ where the sum is 0."""
    total = first + second
    share = np.divide(first, total, out=np.full_like(total, 0.5), where=total != 0)
    return np.clip(share, 0.0, 1.0, out=share)


@register_metric(
    "qc",
    kind="blind",
    direction="higher",
    range=(-1.0, 1.0),
    citation=CVEJIC_2005,
    summary="UIQI (8×8 windows) of F with each source, weighted by the clipped "
    "covariance share σ_AF/(σ_AF + σ_BF)",
)
def qc(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Cvejic's similarity-weighted quality index Q_C.

    Q_C = mean_w [sim(w) Q0(A, F | w) + (1 − sim(w)) Q0(B, F | w)], with Q0 the universal image
    quality index in 8×8 windows (:func:`.piella.uiqi_map`, stride 1, 'valid') and
    sim = σ_AF / (σ_AF + σ_BF) set to 0 below 0 and to 1 above 1 (:func:`covariance_share`; ½
    where σ_AF + σ_BF = 0, which the paper leaves undefined). Flat windows have exactly zero
    (co)variance (:func:`.windows.local_moments` with ``exact_flat``).

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of two ndarray, shape (H, W)
        At least 8×8.
    features : FeatureCache
        Keeps every image's window moments (shared with ``piella_q``) and the sources' μ².

    Returns
    -------
    float
        In [−1, 1]; 1 when the fused image equals both sources.
    """
    _two_sources("qc", sources)
    fused_moments = cached_moments(features, fused, UIQI_WINDOW, exact_flat=True)
    first, second = (
        cached_moments(features, source, UIQI_WINDOW, exact_flat=True) for source in sources
    )
    first_square, second_square = (
        _mean_square(features, source, moments) for source, moments in zip(sources, (first, second))
    )

    def cvejic_rows(rows: slice) -> np.ndarray:
        fused_rows, first_rows, second_rows = (
            moments.window_rows(rows) for moments in (fused_moments, first, second)
        )
        fused_square = fused_rows.mean * fused_rows.mean
        first_covariance = local_covariance(first_rows, fused_rows)
        second_covariance = local_covariance(second_rows, fused_rows)
        share = covariance_share(first_covariance, second_covariance)
        # the covariances are filtered once: uiqi_map takes them over (and overwrites them)
        first_quality = uiqi_map(
            first_rows, fused_rows, first_covariance, (first_square[rows], fused_square)
        )
        second_quality = uiqi_map(
            second_rows, fused_rows, second_covariance, (second_square[rows], fused_square)
        )
        # second + share · (first − second), in place
        first_quality -= second_quality
        first_quality *= share
        first_quality += second_quality
        return first_quality

    return float(np.mean(map_in_blocks(cvejic_rows, fused_moments.mean.shape)))


def liu_cvejic_map(
    fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache
) -> np.ndarray:
    """``metricCvejic.m``'s (``sw = 2``) per-window values, NaN where the toolbox has NaN.

    s = σ_AF / (σ_AF + σ_BF) with the toolbox's SSIM (:func:`liu_ssim`); q = s SSIM(A, F) +
    (1 − s) SSIM(B, F), then q := 0 where s < 0 and q := 1 where s > 1 (the *value*, not the
    weight, is clipped); NaN where σ_AF + σ_BF = 0 = σ_AF.
    """
    _two_sources("qc", sources)

    def cvejic_rows(
        rows: slice, ssim_maps: list[np.ndarray], covariances: list[np.ndarray]
    ) -> np.ndarray:
        (first_ssim, second_ssim), (first_cov, second_cov) = ssim_maps, covariances
        # share * SSIM(A, F) + (1 − share) * SSIM(B, F), the same operations in place
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.add(first_cov, second_cov, out=second_cov)
            np.divide(first_cov, share, out=share)
            quality = np.multiply(share, first_ssim, out=first_cov)
            np.subtract(1, share, out=first_ssim)
            first_ssim *= second_ssim
            quality += first_ssim
        quality[share < 0] = 0.0
        quality[share > 1] = 1.0
        return quality

    return _liu_ssim_with_fused(features, fused, sources, cvejic_rows)


@register_metric(
    "qc",
    variant="liu2012",
    citation=f"{CVEJIC_2005}; {LIU_2012_TPAMI}",
    summary="Liu's metricCvejic.m (sw=2): 7×7 Gaussian SSIM with C=2e-16, the value "
    "(not the weight) clipped to 0/1, NaN propagates",
)
def qc_liu2012(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q_C as Liu's toolbox ``metricCvejic.m`` with ``sw = 2``: mean of :func:`liu_cvejic_map`.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of two ndarray, shape (H, W)
        At least 11×11.
    features : FeatureCache

    Returns
    -------
    float
        NaN when any window has σ_AF = σ_BF = 0 exactly (``mean2`` of a map with NaN).
    """
    return float(np.mean(liu_cvejic_map(fused, sources, features)))


@register_metric(
    "qc",
    variant="mefb",
    colour=True,
    citation=f"{CVEJIC_2005}; {MEFB_2021}",
    summary="MEFB's metricsQc.m: liu2012 with NaN windows left out, behind MEFB's "
    "colour wrapper (rounded rgb2gray)",
)
def qc_mefb(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q_C as MEFB's ``metricsQc.m``: :func:`liu_cvejic_map` averaged over its non-NaN windows.

    Colour images as MEFB's wrapper hands them over (:func:`.mefb.mefb_score`, colour reduced
    by the rounded ``rgb2gray`` of 8-bit data).

    Parameters
    ----------
    fused : ndarray, shape (H, W) or (H, W, 3)
    sources : sequence of two ndarray, shape (H, W) or (H, W, 3)
    features : FeatureCache

    Returns
    -------
    float
    """

    def single(fused_channel, source_channels):
        return np.nanmean(liu_cvejic_map(fused_channel, source_channels, features))

    return mefb_score(single, fused, sources, features, grey=matlab_rgb2gray_uint8)


# --- qy ------------------------------------------------------------------------------------------


def yang_combination(
    source_ssim: np.ndarray,
    first_ssim: np.ndarray,
    second_ssim: np.ndarray,
    first_weight: np.ndarray,
) -> np.ndarray:
    """Yang's per-window value: the λ-weighted SSIM where the sources agree, else the larger SSIM.

    λ SSIM(A, F) + (1 − λ) SSIM(B, F) where SSIM(A, B) ≥ 0.75, max(SSIM(A, F), SSIM(B, F)) elsewhere
    (the toolbox's Q1 + Q2: NaN in λ propagates).
    """
    agree = source_ssim >= YANG_THRESHOLD
    # the same operations as the formula, with fewer temporaries
    weighted = first_weight * first_ssim
    other = np.subtract(1, first_weight)
    other *= second_ssim
    weighted += other
    weighted *= agree
    np.maximum(first_ssim, second_ssim, out=other)
    other *= ~agree
    weighted += other
    return weighted


def _yang_sources(sources: tuple, data_range: float, features: FeatureCache):
    """SSIM(A, B) map and λ = σ_A² / (σ_A² + σ_B²) (½ where both are 0), per sample."""
    first, second = (
        cached_moments(features, source, Window.gaussian(), exact_flat=True) for source in sources
    )
    total = first.variance + second.variance
    weight = np.divide(first.variance, total, out=np.full_like(total, 0.5), where=total > 0)
    return ssim_map(WindowStatistics.from_moments(first, second), data_range), weight


@register_metric(
    "qy",
    kind="blind",
    direction="higher",
    range=(-1.0, 1.0),
    citation=YANG_2008,
    summary="SSIM (11×11 Gaussian, Wang 2004) of F with the sources: variance-"
    "weighted "
    "where SSIM(A, B) ≥ 0.75, the larger elsewhere",
)
def qy(
    fused: np.ndarray, sources: Sequence[np.ndarray], data_range: float, features: FeatureCache
) -> float:
    """Yang's SSIM-based fusion quality Q_Y.

    Per window w: if SSIM(A, B | w) ≥ 0.75, λ(w) SSIM(A, F | w) + (1 − λ(w)) SSIM(B, F | w) with
    λ = σ_A² / (σ_A² + σ_B²) (½ where both are 0); otherwise max(SSIM(A, F | w), SSIM(B, F | w)).
    Q_Y is the mean over windows. SSIM is Wang et al.'s (``ssim``'s map: 11×11 Gaussian window
    σ = 1.5, 'valid', C1 = (0.01 L)², C2 = (0.03 L)²), flat windows with exactly zero variance.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of two ndarray, shape (H, W)
        At least 11×11.
    data_range : float
        L.
    features : FeatureCache
        Keeps the window moments (shared with ``ssim``-based metrics) and the sources' SSIM map.

    Returns
    -------
    float
        In [−1, 1]; 1 when the fused image equals both sources.
    """
    _two_sources("qy", sources)
    source_ssim, weight = features.get(
        "yang_sources",
        partial(_yang_sources, features=features),
        tuple(sources),
        data_range=data_range,
    )
    fused_moments = cached_moments(features, fused, Window.gaussian(), exact_flat=True)
    source_moments = [
        cached_moments(features, source, Window.gaussian(), exact_flat=True) for source in sources
    ]
    source_squares = [
        _mean_square(features, source, moments) for source, moments in zip(sources, source_moments)
    ]
    # the covariances filtered whole (a Gaussian filter costs more in blocks), the rest in blocks
    statistics = [
        WindowStatistics.from_moments(moments, fused_moments) for moments in source_moments
    ]

    def yang_rows(rows: slice) -> np.ndarray:
        fused_mean = fused_moments.mean[rows]
        fused_square = fused_mean * fused_mean
        first_ssim, second_ssim = (
            ssim_map(pair.window_rows(rows), data_range, (square[rows], fused_square))
            for pair, square in zip(statistics, source_squares)
        )
        return yang_combination(source_ssim[rows], first_ssim, second_ssim, weight[rows])

    return float(np.mean(map_in_blocks(yang_rows, fused_moments.mean.shape)))


def _liu_yang_sources(sources: tuple, features: FeatureCache) -> tuple[np.ndarray, np.ndarray]:
    """``metricYang.m``'s SSIM(A, B) map and unguarded λ = σ_A² / (σ_A² + σ_B²), per sample."""
    first, second = (_cached_liu_moments(features, source) for source in sources)
    source_ssim = liu_ssim(first, second, liu_covariance(first, second))
    with np.errstate(divide="ignore", invalid="ignore"):
        weight = first.variance / (first.variance + second.variance)
    return source_ssim, weight


def liu_yang_map(
    fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache
) -> np.ndarray:
    """``metricYang.m``'s per-window values (NaN where σ_A² + σ_B² = 0 = σ_A², any SSIM(A, B))."""
    _two_sources("qy", sources)
    source_ssim, weight = features.get(
        "liu_yang_sources", partial(_liu_yang_sources, features=features), tuple(sources)
    )

    def yang_rows(rows: slice, ssim_maps: list[np.ndarray], _) -> np.ndarray:
        return yang_combination(source_ssim[rows], *ssim_maps, weight[rows])

    return _liu_ssim_with_fused(features, fused, sources, yang_rows)


@register_metric(
    "qy",
    variant="liu2012",
    citation=f"{YANG_2008}; {LIU_2012_TPAMI}",
    summary="Liu's metricYang.m: 7×7 Gaussian SSIM with C1 = C2 = 2e-16, λ unguarded "
    "(NaN propagates)",
)
def qy_liu2012(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q_Y as Liu's toolbox ``metricYang.m``: mean of :func:`liu_yang_map`.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of two ndarray, shape (H, W)
        At least 11×11.
    features : FeatureCache

    Returns
    -------
    float
        NaN when both sources have exactly zero variance in some window (all-zero regions).
    """
    return float(np.mean(liu_yang_map(fused, sources, features)))


@register_metric(
    "qy",
    variant="mefb",
    colour=True,
    citation=f"{YANG_2008}; {MEFB_2021}",
    summary="MEFB's metricsQy.m: liu2012 with NaN windows left out, behind MEFB's "
    "colour wrapper (rounded rgb2gray)",
)
def qy_mefb(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q_Y as MEFB's ``metricsQy.m``: :func:`liu_yang_map` averaged over its non-NaN windows.

    Parameters
    ----------
    fused : ndarray, shape (H, W) or (H, W, 3)
    sources : sequence of two ndarray, shape (H, W) or (H, W, 3)
    features : FeatureCache

    Returns
    -------
    float
    """

    def single(fused_channel, source_channels):
        return np.nanmean(liu_yang_map(fused_channel, source_channels, features))

    return mefb_score(single, fused, sources, features, grey=matlab_rgb2gray_uint8)
