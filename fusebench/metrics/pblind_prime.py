"""P′blind (``pblind_prime``): Zhao, Laganière & Liu's feature-based blind metric, "Q_P".

The sources' phase congruency, maximum and minimum moment maps, masked where PC exceeds a
threshold, against the fused image's unmasked maps: per feature, the best window correlation over
the sources and the "max" image (each feature of the max image from the source of largest PC),
combined over the features. ``pblind_prime:liu2012`` is Liu's toolbox ``metricZhao.m`` exactly
(the default with the toolbox's low-pass grid, which differs on images with an odd side);
``pblind_prime:mefb`` is it behind MEFB's colour wrapper. Phase congruency comes from the feature
cache; per sample, ``"pblind_prime_sources"`` keeps the sources' side.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..registry import register_metric
from .features import FeatureCache
from .gradient import LIU_2012_TPAMI
from .mefb import MEFB_2021, mefb_score
from .pc_metrics import PC_CONSTANT, phase_congruencies, pointwise_maximum
from .phase_congruency import LOWPASS_GRIDS, PRESETS
from .windows import LocalMoments, Window, local_covariance, local_moments

FEATURE_THRESHOLD = 0.1  # P′blind's mask threshold on PC (metricZhao.m's fea_threshold)
FEATURES = ("pc", "M", "m")  # P′blind's feature maps: PC, maximum and minimum moment

ZHAO_2007 = (
    "J. Zhao, R. Laganière, Z. Liu, Performance assessment of combinative pixel-level "
    "image fusion based on an absolute feature measurement, Int. J. Innovative "
    "Computing, Information and Control 3(6A), 1433–1447, 2007"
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

    return pointwise_maximum(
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


def _prepare_pblind_prime_sources(
    features: FeatureCache, sources: tuple, preset: str, lowpass_grid: str, threshold: float
) -> PblindPrimeSources:
    """Cache entry of P′blind's source side; the sources' PC itself comes from the cache."""
    congruency = phase_congruencies(features, sources, preset=preset, lowpass_grid=lowpass_grid)
    return pblind_prime_sources(congruency, threshold)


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
    (pc_fused,) = phase_congruencies(features, [fused], preset=preset, lowpass_grid=lowpass_grid)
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
