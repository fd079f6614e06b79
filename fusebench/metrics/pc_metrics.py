"""Phase-congruency fusion metrics of Liu's thesis (docs/metrics.md).

With a reference: ``pref`` (5×5-window correlation of PC maps) and ``fssim`` (SSIM with its
structure term computed on PC maps). Blind: ``pblind`` and ``fblind`` (the same comparisons made
against every source, keeping the best) and ``pblind_prime`` (P′blind of Zhao, Laganière & Liu,
Liu's toolbox ``metricZhao.m``, "Q_P"). ``pblind_prime:liu2012`` is ``metricZhao.m`` exactly: the
default with the toolbox's low-pass grid, which differs on images with an odd side;
``pblind_prime:mefb`` is it behind MEFB's colour wrapper.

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
:func:`fssim_map` (``fssim`` and ``fblind``), and
:func:`pblind_prime_sources` with :func:`pblind_prime_score` (``pblind_prime``). Window moments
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
from .gradient import LIU_2012_TPAMI
from .mefb import MEFB_2021, mefb_score
from .phase_congruency import LOWPASS_GRIDS, PRESETS
from .structural import WindowStatistics, ssim_constants
from .windows import LocalMoments, Window, cached_moments, local_covariance, local_moments

PREF_WINDOW = 5
PC_CONSTANT = 1e-4  # C3 of fssim's PC term and C of P′blind
FEATURE_THRESHOLD = 0.1  # P′blind's mask threshold on PC (metricZhao.m's fea_threshold)
FEATURES = ("pc", "M", "m")  # P′blind's feature maps: PC, maximum and minimum moment
# A window's variance computed as E[x²] − μ² loses about log10(μ²/σ²) digits; below this ratio
# the window is recomputed from its centred values.
CANCELLATION_LIMIT = 1e-6

ZHAO_2007 = (
    "J. Zhao, R. Laganière, Z. Liu, Performance assessment of combinative pixel-level "
    "image fusion based on an absolute feature measurement, Int. J. Innovative "
    "Computing, Information and Control 3(6A), 1433–1447, 2007"
)


def _pointwise_maximum(maps: Iterable[np.ndarray]) -> np.ndarray:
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


# --- P′blind (pblind_prime) ----------------------------------------------------------------------


@dataclass(frozen=True)
class FeatureCandidates:
    """The source side of P′blind for one feature map (PC, M or m).

    Attributes
    ----------
    moments : tuple of LocalMoments
        Gaussian-window moments ('same', zero-padded) of the masked candidate maps X·m_X: the N
        sources, then the max image.
    masks : tuple of bool ndarray
        Their masks m_X.
    deviations : tuple of ndarray
        √|σ_X²| of the same windows.
    """

    moments: tuple
    masks: tuple
    deviations: tuple

    @property
    def maps(self) -> tuple:
        """The masked candidate maps X·m_X."""
        return tuple(moments.image for moments in self.moments)


@dataclass(frozen=True)
class PblindPrimeSources:
    """Everything of P′blind that depends on the sources only, reused for every fused image.

    Attributes
    ----------
    candidates : dict
        :class:`FeatureCandidates` by feature name ("pc", "M", "m").
    feature_count : int
        |m_max|, the number of pixels where some source's PC exceeds the threshold.
    threshold : float
        The feature threshold on PC.
    """

    candidates: dict
    feature_count: int
    threshold: float


def pblind_prime_sources(
    source_features: Sequence, threshold: float = FEATURE_THRESHOLD
) -> PblindPrimeSources:
    """The sources' side of P′blind: masks, the "max" image, masked maps and their moments.

    Following docs/metrics.md and ``metricZhao.m``: masks m_i = P_i > threshold; the "max" image has
    P_max = max_i P_i and, at each pixel, the M and m of the source with the largest PC (ties go
    to the later source, as ``metricZhao.m``'s ``mask = pc1 > pc2`` gives them to the second);
    m_max = P_max > threshold, which is the union of the m_i. Candidates are the N masked sources
    and the masked max image (three for two sources, as ``metricZhao.m``).

    Parameters
    ----------
    source_features : sequence
        Each source's phase-congruency result, with attributes ``pc``, ``M`` and ``m``
        (arrays of one shape H × W).
    threshold : float
        Feature threshold on PC.

    Returns
    -------
    PblindPrimeSources
    """
    congruency = np.stack([source.pc for source in source_features])
    # argmax takes the first maximum; counting from the end gives ties to the later source.
    winner = len(congruency) - 1 - np.argmax(congruency[::-1], axis=0)
    masks = (*(congruency > threshold), congruency.max(axis=0) > threshold)
    candidates = {}
    for feature in FEATURES:
        maps = np.stack([getattr(source, feature) for source in source_features])
        max_map = np.take_along_axis(maps, winner[np.newaxis], axis=0)[0]
        moments = tuple(
            local_moments(np.where(mask, feature_map, 0.0), Window.gaussian("same"))
            for feature_map, mask in zip((*maps, max_map), masks)
        )
        candidates[feature] = FeatureCandidates(
            moments=moments,
            masks=masks,
            deviations=tuple(np.sqrt(np.abs(m.variance)) for m in moments),
        )
    return PblindPrimeSources(
        candidates=candidates, feature_count=int(np.count_nonzero(masks[-1])), threshold=threshold
    )


def best_masked_correlation(fused_map: np.ndarray, candidates: FeatureCandidates) -> np.ndarray:
    """P′blind's per-pixel score of one feature: the best local correlation over the candidates.

    For each candidate X (a masked source or the masked max image) and the unmasked fused map F,
    with Gaussian-window statistics (11×11, σ = 1.5, zero-padded 'same'):
    C_X = (σ_XF + C)/(√|σ_X² σ_F²| + C), C = 1e-4, where X's mask is set and 0 elsewhere; the
    result is the pointwise maximum over the candidates (including those zeros, as
    ``metricZhao.m``). The absolute value under the root (as ``metricZhao.m``) absorbs
    round-off-negative variances; C > 0 keeps the ratio finite. The root is taken as
    √|σ_X²|·√|σ_F²| (equal up to rounding), so that each factor is computed once.

    Parameters
    ----------
    fused_map : ndarray, shape (H, W)
        A feature map of the fused image (PC, M or m), unmasked.
    candidates : FeatureCandidates
        The same feature's candidates, from :func:`pblind_prime_sources`.

    Returns
    -------
    ndarray, shape (H, W)
        In [−1, 1] (up to round-off); 0 where no candidate's mask is set.
    """
    fused = local_moments(fused_map, Window.gaussian("same"))
    fused_deviation = np.sqrt(np.abs(fused.variance))
    scratch = np.empty_like(fused_deviation)

    def correlation(moments: LocalMoments, mask: np.ndarray, deviation: np.ndarray) -> np.ndarray:
        ratio = local_covariance(moments, fused)
        ratio += PC_CONSTANT
        denominator = np.multiply(deviation, fused_deviation, out=scratch)
        denominator += PC_CONSTANT
        ratio /= denominator
        ratio *= mask  # the ratio is finite (denominator ≥ C): this zeroes it off the mask
        return ratio

    return _pointwise_maximum(
        map(correlation, candidates.moments, candidates.masks, candidates.deviations)
    )


def pblind_prime_score(sources: PblindPrimeSources, fused_features) -> float:
    """P′blind = P_PC · P_M · P_m of a fused image, P_k = Σ best correlation / |m_max|.

    The sum of :func:`best_masked_correlation` runs over all pixels (it is 0 outside m_max). With
    two sources this is exactly ``metricZhao.m``'s computation; with N the maximum runs over N + 1
    candidates.

    Guard: when |m_max| = 0 (no source has a feature above the threshold, e.g. constant sources,
    whose PC is all zero) ``metricZhao.m`` divides 0 by 0. Here the value is then 1 if the fused
    image has no feature above the threshold either (nothing to preserve and nothing invented),
    else 0 — the ``pref`` rule "both empty → 1, one empty → 0" applied to the whole image.

    Parameters
    ----------
    sources : PblindPrimeSources
        From :func:`pblind_prime_sources`.
    fused_features
        The fused image's phase-congruency result (attributes ``pc``, ``M``, ``m``).

    Returns
    -------
    float
        In [−1, 1]: every C_X ≤ 1 (Cauchy–Schwarz) and the sum runs over the pixels of m_max.
    """
    if sources.feature_count == 0:
        return 0.0 if np.any(fused_features.pc > sources.threshold) else 1.0
    value = 1.0
    for feature, candidates in sources.candidates.items():
        best = best_masked_correlation(getattr(fused_features, feature), candidates)
        value *= float(best.sum()) / sources.feature_count
    return value


# --- the registered metrics ----------------------------------------------------------------------


def _phase_congruency(features: FeatureCache, images: Sequence[np.ndarray], **options: str) -> list:
    """Each image's PC from the cache; ``options``: ``preset`` and optionally ``lowpass_grid``."""
    return [features.phase_congruency(image, **options) for image in images]


def _prepare_pblind_prime_sources(
    features: FeatureCache, sources: tuple, preset: str, lowpass_grid: str, threshold: float
) -> PblindPrimeSources:
    """Cache entry of P′blind's source side; the sources' PC itself comes from the cache."""
    congruency = _phase_congruency(features, sources, preset=preset, lowpass_grid=lowpass_grid)
    return pblind_prime_sources(congruency, threshold)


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
            [pc.pc for pc in _phase_congruency(features, sources, preset=preset)]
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
    return float(np.mean(_pointwise_maximum(scores)))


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
    return float(np.mean(_pointwise_maximum(maps)))


#: Liu's ``metricZhao.m``: ``myphasecong3.m`` with its defaults (preset ``liu2007``) and its own
#: ``lowpassfilter`` grid, feature threshold 0.1.
TOOLBOX_QP = {"preset": "liu2007", "lowpass_grid": "toolbox", "threshold": FEATURE_THRESHOLD}


@register_metric(
    "pblind_prime",
    direction="higher",
    kind="blind",
    range=(-1.0, 1.0),
    citation=ZHAO_2007,
    choices={"preset": tuple(PRESETS), "lowpass_grid": LOWPASS_GRIDS},
    ranges={"threshold": (0, 1)},  # phase congruency lies in [0, 1]
)
def pblind_prime(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    features: FeatureCache,
    preset: str = "liu2007",
    lowpass_grid: str = "filters",
    threshold: float = FEATURE_THRESHOLD,
) -> float:
    """P′blind (Zhao, Laganière, Liu 2007; "Q_P" of Liu's toolbox): PC and moment preservation.

    Local correlations of the masked PC, maximum- and minimum-moment maps of the sources (and of
    their "max" image) with the fused image's; product of the three normalised sums. See
    :func:`pblind_prime_sources` and :func:`pblind_prime_score`.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray
        Two or more images of the fused image's shape.
    features : FeatureCache
        Supplies the phase congruency and its moments, and keeps the sources' side.
    preset : {"liu2007", "kovesi2010"}
        Phase-congruency preset (the thesis': liu2007).
    lowpass_grid : {"filters", "toolbox"}
        Grid of the phase congruency's low-pass filter (default ``"filters"``, as docs/metrics.md
        defines it; ``"toolbox"``: ``myphasecong3.m``'s, see
        :func:`.phase_congruency.lowpass_filter`). The two differ on images with an odd side only.
    threshold : float
        Feature threshold on PC (0.1).

    Returns
    -------
    float
        In [−1, 1]; below 1 even for identical images (module docstring). Guard for sources
        without features: :func:`pblind_prime_score`.

    References
    ----------
    .. [1] J. Zhao, R. Laganière, Z. Liu, Performance assessment of combinative pixel-level image
       fusion based on an absolute feature measurement, Int. J. Innovative Computing,
       Information and Control 3(6A), 1433–1447, 2007.
    """
    source_side = features.get(
        "pblind_prime_sources",
        partial(_prepare_pblind_prime_sources, features),
        tuple(sources),
        preset=preset,
        lowpass_grid=lowpass_grid,
        threshold=threshold,
    )
    (pc_fused,) = _phase_congruency(features, [fused], preset=preset, lowpass_grid=lowpass_grid)
    return pblind_prime_score(source_side, pc_fused)


register_metric(
    "pblind_prime",
    variant="liu2012",
    citation=f"{ZHAO_2007}; {LIU_2012_TPAMI}",
    pins=TOOLBOX_QP,
    summary="Liu's metricZhao.m: the default with myphasecong3.m's low-pass grid, one "
    "sample off centre on odd sizes",
)(pblind_prime)


@register_metric(
    "pblind_prime",
    variant="mefb",
    colour=True,
    citation=f"{ZHAO_2007}; {MEFB_2021}",
    summary="MEFB's metricsQp.m: liu2012 behind MEFB's colour wrapper (grey sources "
    "with a colour fused image: its first channel)",
)
def pblind_prime_mefb(
    fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache
) -> float:
    """MEFB's Q_P (``metricsQp.m``): ``pblind_prime:liu2012`` behind MEFB's colour wrapper.

    The single-channel function is Liu's ``metricZhao.m`` with ``myphasecong3.m`` unchanged, i.e.
    :func:`pblind_prime` with :data:`TOOLBOX_QP` (``pblind_prime:liu2012``); only the wrapper
    differs (:func:`.mefb.mefb_score`, colour reduced by the unrounded ``rgb2gray`` of ``double``
    data).

    Parameters
    ----------
    fused : ndarray, shape (H, W) or (H, W, 3)
    sources : sequence of two ndarray, shape (H, W) or (H, W, 3)
    features : FeatureCache

    Returns
    -------
    float

    References
    ----------
    .. [1] X. Zhang, Benchmarking and comparing multi-exposure image fusion algorithms,
       Information Fusion 74, 111–131, 2021.
    """
    return mefb_score(
        lambda channel, pair: pblind_prime(channel, pair, features, **TOOLBOX_QP),
        fused,
        sources,
        features,
    )
