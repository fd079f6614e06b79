"""Phase-congruency fusion metrics of Liu's thesis (docs/metrics.md).

With a reference: ``pref`` (5×5-window correlation of PC maps) and ``fssim`` (SSIM with its
structure term computed on PC maps). Blind: ``pblind`` and ``fblind`` (the same comparisons made
against every source, keeping the best); ``pblind_prime`` (P′blind of Zhao, Laganière & Liu,
"Q_P") is in :mod:`.pblind_prime`.

Every metric takes phase congruency from the harness' feature cache (``features``), never
computing it itself, so each distinct image's PC is computed once per preset however many metrics
and fused images use it. The default preset is ``liu2007``. More intermediates are kept in the
cache because they do not depend on the image compared with: per image ``"fssim_moments"`` (its
Gaussian-window moments of intensity and PC, shared by ``fssim`` and ``fblind``) and
``"pc_window_moments"`` (its PC map's side of the 5×5 window rule, shared by ``pref`` and
``pblind``); per sample, keyed by the tuple of sources, ``"pblind_candidates"`` (the sources'
and their maximum's window-rule sides) and ``"pblind_prime_sources"`` (the sources' masked
feature maps and their moments). A further fused image of the same sample costs only its own
share.

The shared pieces are plain functions: :func:`window_correlations` (the ``pref`` window rule, also
used by ``pblind``, through :func:`correlate_windows` on each map's cached :func:`map_moments`),
:func:`fssim_map` (``fssim`` and ``fblind``); :func:`phase_congruencies` and
:func:`pointwise_maximum` serve :mod:`.pblind_prime` too. Window moments
(5×5 box, 11×11 Gaussian) come from :mod:`.windows`.

Several sources. The blind definitions are written for two sources and generalise to N ≥ 2 by
taking the maximum over the sources: ``pblind`` compares the fused PC with every source's and
with their pointwise maximum, ``fblind`` takes the pointwise maximum of the N FSSIM maps, and
``pblind_prime`` the maximum over the N masked sources and the "max" image (each feature of the
max image taken from the source of largest PC). No metric here needs refusing: each reduces to
its two-source definition for N = 2.

Maximum values. ``pref`` and ``fssim`` are 1 when the fused image equals the reference. ``pblind``
and ``fblind`` are 1 when the fused image equals *any* source, because each keeps the best match
over the sources: by their definitions, copying one source scores the maximum. ``pblind_prime``
does not reach 1 for identical images in general: the sources' feature maps are masked
(P > threshold) while the fused map is not, so windows across a mask border differ.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import partial, reduce

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ..errors import InputError
from ..registry import register_metric
from .common import LIU_2007_THESIS
from .features import FeatureCache
from .phase_congruency import PRESETS
from .structural import WindowStatistics, ssim_constants
from .windows import LocalMoments, Window, cached_moments, local_covariance, local_moments

PREF_WINDOW = 5
PC_CONSTANT = 1e-4  # C3 of fssim's PC term and C of P′blind
# A window's variance computed as E[x²] − μ² loses about log10(μ²/σ²) digits; below this ratio
# the window is recomputed from its centred values.
CANCELLATION_LIMIT = 1e-6


def pointwise_maximum(maps: Iterable[np.ndarray]) -> np.ndarray:
    """The pointwise maximum of freshly computed maps, kept in the first one.

    One map is in memory at a time besides it, no stacked copy.
    """
    return reduce(lambda best, other: np.maximum(best, other, out=best), maps)


# --- the pref window rule (pref, pblind) ---------------------------------------------------------


def _centred_window_statistics(
    first: np.ndarray, second: np.ndarray, size: int, rows: np.ndarray, cols: np.ndarray
):
    """Variances, covariance and equality of the windows at (``rows``, ``cols``), centred.

    Each window is first offset by its top-left value, so a constant window becomes exactly zero
    and its variance exactly 0; the two-pass centring then keeps near-constant windows accurate.
    """
    windows = [sliding_window_view(image, (size, size))[rows, cols] for image in (first, second)]
    deviations = []
    for window in windows:
        offset = window - window[:, :1, :1]
        deviations.append(offset - offset.mean(axis=(1, 2), keepdims=True))
    dev_first, dev_second = deviations
    return (
        (dev_first * dev_first).mean(axis=(1, 2)),
        (dev_second * dev_second).mean(axis=(1, 2)),
        (dev_first * dev_second).mean(axis=(1, 2)),
        np.all(windows[0] == windows[1], axis=(1, 2)),
    )


@dataclass(frozen=True)
class MapMoments:
    """One non-negative map's side of the ``pref`` window rule.

    Attributes
    ----------
    moments : LocalMoments
        Box-window moments of the map.
    empty : ndarray of bool
        All-zero windows (mean exactly 0: the map is non-negative).
    imprecise : ndarray of bool
        Windows whose one-pass variance has lost more than six digits to cancellation.
    """

    moments: LocalMoments
    empty: np.ndarray
    imprecise: np.ndarray


def map_moments(image: np.ndarray, size: int = PREF_WINDOW) -> MapMoments:
    """One non-negative map's box-window moments, its side of the ``pref`` window rule.

    Raises
    ------
    InputError
        A map not 2-D, smaller than the window, or with negative values.
    """
    moments = local_moments(image, Window.box(size))
    if moments.image.min() < 0:
        raise InputError("the window rule is defined for non-negative (phase-congruency) maps")
    imprecise = moments.variance <= CANCELLATION_LIMIT * moments.mean * moments.mean
    return MapMoments(moments, empty=moments.mean == 0, imprecise=imprecise)


def correlate_windows(first: MapMoments, second: MapMoments) -> np.ndarray:
    """The ``pref`` window rule between two maps' :func:`map_moments`.

    See :func:`window_correlations`.
    """
    covariance = local_covariance(first.moments, second.moments)
    correlated = ~(first.empty | second.empty)
    cancelled = correlated & (first.imprecise | second.imprecise)
    equal = np.zeros_like(cancelled)
    variance_first, variance_second = first.moments.variance, second.moments.variance
    rows, cols = np.nonzero(cancelled)
    if rows.size:  # the maps' arrays are shared: correct copies
        variance_first, variance_second = variance_first.copy(), variance_second.copy()
        (
            variance_first[rows, cols],
            variance_second[rows, cols],
            covariance[rows, cols],
            equal[rows, cols],
        ) = _centred_window_statistics(
            first.moments.image, second.moments.image, first.moments.window.size, rows, cols
        )

    flat = (variance_first == 0) | (variance_second == 0)
    # Only correlated, non-flat windows keep this ratio; elsewhere it may divide by zero.
    with np.errstate(divide="ignore", invalid="ignore"):
        normalised = np.clip(covariance / np.sqrt(variance_first * variance_second), -1.0, 1.0)
    return np.where(correlated, np.where(flat, equal, normalised), first.empty & second.empty)


def window_correlations(
    first: np.ndarray, second: np.ndarray, size: int = PREF_WINDOW
) -> np.ndarray:
    """The ``pref`` window rule for two PC maps, at every window position (stride 1, valid).

    With a = Σ first, b = Σ second over the window:

    - a + b = 0 (both windows all zero: no feature in either) → r = 1;
    - a·b = 0 (exactly one window all zero: a feature in one only) → r = 0; tested as a = 0 or
      b = 0, so that a product of two tiny sums cannot underflow to zero;
    - either window of zero variance (constant, not zero) → r = 1 when the windows are equal,
      else 0;
    - otherwise r = the zero-mean normalised cross-correlation
      Σ(x − x̄)(y − ȳ) / √(Σ(x − x̄)² Σ(y − ȳ)²).

    The rule is symmetric in its two maps. Zero tests are exact: means of non-negative values are
    0 only for all-zero windows, and a window whose one-pass variance has lost more than six
    digits to cancellation (constant windows included) is recomputed from its centred values,
    where a constant window has variance exactly 0. Round-off beyond ±1 is clipped.

    Parameters
    ----------
    first, second : ndarray, shape (H, W)
        Non-negative maps (phase congruency), at least ``size`` × ``size``.
    size : int
        Window side (5 for ``pref`` and ``pblind``).

    Returns
    -------
    ndarray, shape (H − size + 1, W − size + 1)
        r in [−1, 1] per window.

    Raises
    ------
    InputError
        Maps of different shapes, not 2-D, smaller than the window, or with negative values.
    """
    return correlate_windows(map_moments(first, size), map_moments(second, size))


# --- the FSSIM map (fssim, fblind) ---------------------------------------------------------------


def _standard_deviation(variance: np.ndarray) -> np.ndarray:
    # E[x²] − μ² can be a round-off below zero in a flat window (see WindowStatistics).
    deviation = np.maximum(variance, 0.0)
    return np.sqrt(deviation, out=deviation)


def _ssim_term(first: np.ndarray, second: np.ndarray, constant: float) -> np.ndarray:
    """(2ab + C) / (a² + b² + C), as a new array: SSIM's luminance and contrast terms."""
    similarity = first * second
    similarity *= 2
    similarity += constant
    denominator = first * first
    denominator += second * second
    denominator += constant
    similarity /= denominator
    return similarity


def fssim_map(
    intensity: WindowStatistics, congruency: WindowStatistics, data_range: float
) -> np.ndarray:
    """FSSIM per window: l·c·f, SSIM with its structure term taken from PC maps.

    l = (2μ_Rμ_F + C1)/(μ_R² + μ_F² + C1) and c = (2σ_Rσ_F + C2)/(σ_R² + σ_F² + C2) on the
    intensities, f = (σ_{P_R P_F} + C3)/(σ_{P_R}σ_{P_F} + C3) on the PC maps, C1 = (0.01 L)²,
    C2 = (0.03 L)², C3 = 1e-4, with the statistics of the ``ssim`` window (11×11 Gaussian,
    σ = 1.5, 'valid').

    Guards: none needed — every denominator holds a positive constant. Variances are clamped at 0
    before their square roots. Two flat PC windows (e.g. constant images, whose PC is all zero)
    give f = C3/C3 = 1.

    Parameters
    ----------
    intensity : WindowStatistics
        ``window_statistics(reference, fused)`` of the intensities (the reference, or a source
        for ``fblind``).
    congruency : WindowStatistics
        The same for their overall PC maps.
    data_range : float
        L, which sets C1 and C2.

    Returns
    -------
    ndarray
        In [−1, 1]; 1 where the two images' windows are identical. Symmetric in the two images.
    """
    c1, c2 = ssim_constants(data_range)
    fssim = _ssim_term(intensity.mean_x, intensity.mean_y, c1)
    fssim *= _ssim_term(
        _standard_deviation(intensity.var_x), _standard_deviation(intensity.var_y), c2
    )
    structure = congruency.cov_xy + PC_CONSTANT
    denominator = _standard_deviation(congruency.var_x)
    denominator *= _standard_deviation(congruency.var_y)
    denominator += PC_CONSTANT
    structure /= denominator
    fssim *= structure
    return fssim


# --- statistics sharing one image's moments (fssim, fblind) ------------------------------------


@dataclass(frozen=True)
class FssimSide:
    """One image's side of the FSSIM statistics, kept in the feature cache as ``"fssim_moments"``.

    Attributes
    ----------
    intensity, congruency : LocalMoments
        Gaussian-window moments ('valid') of the image (the cache's ``"window_moments"``, which
        Piella's ``liu2012`` shares) and of its overall PC map.
    """

    intensity: LocalMoments
    congruency: LocalMoments


def _compute_fssim_side(features: FeatureCache, image: np.ndarray, preset: str) -> FssimSide:
    pc = features.phase_congruency(image, preset=preset).pc
    return FssimSide(
        intensity=cached_moments(features, image, Window.gaussian()),
        congruency=local_moments(pc, Window.gaussian()),
    )


def _fssim_map_between(
    features: FeatureCache, first: np.ndarray, second: np.ndarray, preset: str, data_range: float
) -> np.ndarray:
    """:func:`fssim_map` of two images.

    Each image's own moments come from the cache, so only the two cross moments are filtered per
    pair.
    """
    first_side, second_side = (
        features.get("fssim_moments", partial(_compute_fssim_side, features), image, preset=preset)
        for image in (first, second)
    )
    return fssim_map(
        WindowStatistics.from_moments(first_side.intensity, second_side.intensity),
        WindowStatistics.from_moments(first_side.congruency, second_side.congruency),
        data_range,
    )


# --- the registered metrics ----------------------------------------------------------------------


def phase_congruencies(
    features: FeatureCache, images: Sequence[np.ndarray], **options: str
) -> list:
    """Each image's PC from the cache; ``options``: ``preset`` and optionally ``lowpass_grid``."""
    return [features.phase_congruency(image, **options) for image in images]


def _pc_map_moments(features: FeatureCache, image: np.ndarray, preset: str) -> MapMoments:
    """:func:`map_moments` of an image's PC map, cached per image (``"pc_window_moments"``).

    ``pref`` and ``pblind`` share the fused image's.
    """
    return features.get(
        "pc_window_moments",
        lambda image, preset: map_moments(features.phase_congruency(image, preset=preset).pc),
        image,
        preset=preset,
    )


def _pblind_candidates(
    features: FeatureCache, sources: Sequence[np.ndarray], preset: str
) -> list[MapMoments]:
    """The maps ``pblind`` compares the fused PC with: each source's PC and their pointwise maximum.

    Cached per sample (``"pblind_candidates"``).
    """

    def compute(sources: tuple, preset: str) -> list[MapMoments]:
        maximum = np.maximum.reduce(
            [pc.pc for pc in phase_congruencies(features, sources, preset=preset)]
        )
        return [
            *(_pc_map_moments(features, source, preset) for source in sources),
            map_moments(maximum),
        ]

    return features.get("pblind_candidates", compute, tuple(sources), preset=preset)


_PC_METRIC = {"choices": {"preset": tuple(PRESETS)}}


@register_metric(
    "pref",
    direction="higher",
    kind="reference",
    range=(0.0, 1.0),
    citation=LIU_2007_THESIS,
    **_PC_METRIC,
)
def pref(
    fused: np.ndarray, reference: np.ndarray, features: FeatureCache, preset: str = "liu2007"
) -> float:
    """Phase-congruency similarity to the reference: mean |r| of the 5×5 window rule.

    r per 5×5 window position (stride 1, valid) of the PC maps P_R, P_F, by
    :func:`window_correlations` (whose guards make constant images, with all-zero PC, score 1
    against each other).

    Parameters
    ----------
    fused, reference : ndarray, shape (H, W)
        Images of one shape, at least 5×5.
    features : FeatureCache
        Supplies the phase congruency.
    preset : {"liu2007", "kovesi2010"}
        Phase-congruency preset.

    Returns
    -------
    float
        In [0, 1]; 1 when F = R.
    """
    return float(
        np.mean(
            np.abs(
                correlate_windows(
                    _pc_map_moments(features, reference, preset),
                    _pc_map_moments(features, fused, preset),
                )
            )
        )
    )


@register_metric(
    "fssim",
    direction="higher",
    kind="reference",
    range=(-1.0, 1.0),
    citation=LIU_2007_THESIS,
    **_PC_METRIC,
)
def fssim(
    fused: np.ndarray,
    reference: np.ndarray,
    data_range: float,
    features: FeatureCache,
    preset: str = "liu2007",
) -> float:
    """Feature SSIM: mean of the SSIM map whose structure term compares PC maps.

    See :func:`fssim_map` (the ``ssim`` window and constants, C3 = 1e-4 on PC).

    Parameters
    ----------
    fused, reference : ndarray, shape (H, W)
        Images of one shape, at least 11×11.
    data_range : float
        L, which sets C1 and C2.
    features : FeatureCache
        Supplies the phase congruency and keeps each image's window moments.
    preset : {"liu2007", "kovesi2010"}
        Phase-congruency preset.

    Returns
    -------
    float
        In [−1, 1]; 1 when F = R.
    """
    return float(np.mean(_fssim_map_between(features, reference, fused, preset, data_range)))


@register_metric(
    "pblind",
    direction="higher",
    kind="blind",
    range=(0.0, 1.0),
    citation=LIU_2007_THESIS,
    **_PC_METRIC,
)
def pblind(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    features: FeatureCache,
    preset: str = "liu2007",
) -> float:
    """Blind PC similarity: mean over 5×5 windows of the best |r| against the sources and their max.

    Per window position, r_X by the ``pref`` rule (:func:`window_correlations`) between P_F and
    P_X for X = each source and the pointwise maximum P_M = max_i P_i; window score
    max_X |r_X|.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
        At least 5×5.
    sources : sequence of ndarray
        Two or more images of the fused image's shape.
    features : FeatureCache
        Supplies the phase congruency.
    preset : {"liu2007", "kovesi2010"}
        Phase-congruency preset.

    Returns
    -------
    float
        In [0, 1]; 1 when F equals any source (module docstring).
    """
    fused_moments = _pc_map_moments(features, fused, preset)
    scores = (
        np.abs(correlate_windows(candidate, fused_moments))
        for candidate in _pblind_candidates(features, sources, preset)
    )
    return float(np.mean(pointwise_maximum(scores)))


@register_metric(
    "fblind",
    direction="higher",
    kind="blind",
    range=(-1.0, 1.0),
    citation=LIU_2007_THESIS,
    **_PC_METRIC,
)
def fblind(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    data_range: float,
    features: FeatureCache,
    preset: str = "liu2007",
) -> float:
    """Blind FSSIM: mean over windows of the pointwise maximum of the sources' FSSIM maps.

    The FSSIM map (:func:`fssim_map`) of F against each source S_i, with the PC maps P_i, P_F.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
        At least 11×11.
    sources : sequence of ndarray
        Two or more images of the fused image's shape.
    data_range : float
        L, which sets C1 and C2 of :func:`fssim_map`.
    features : FeatureCache
        Supplies the phase congruency and keeps each image's window moments.
    preset : {"liu2007", "kovesi2010"}
        Phase-congruency preset.

    Returns
    -------
    float
        In [−1, 1]; 1 when F equals any source (module docstring).
    """
    maps = (_fssim_map_between(features, source, fused, preset, data_range) for source in sources)
    return float(np.mean(pointwise_maximum(maps)))
