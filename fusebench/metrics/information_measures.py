"""Information-theoretic fusion metrics: nmi, te and qncie (fmi is in :mod:`.fmi`).

All of them compare each source with the fused image through a joint distribution and pool the
sources. ``nmi``, ``te`` and ``qncie`` use the 256 × 256 joint grey-level histogram of
:mod:`.information` (bins spanning ``[0, data_range]``); ``fmi`` estimates a joint distribution
per 3 × 3 window from the two windows' marginals (:func:`.fmi.fmi`).

Variants. Liu's toolbox (``liu2012``: ``metricMI.m``, ``metricWang.m``, ``tsallis.m``) and MEFB
(``mefb``: ``metricsNMI.m``, ``metricsTE.m``, ``metricsQncie.m``, copies of Liu's code, and
``metricsFMI.m``, Haghighat's code) first stretch every image to 0…255 and round it
(:func:`liu_normalise`), so they score the images' *shapes* of histogram, not their grey levels;
``tsallis.m`` also pairs each joint cell with the marginals of the transposed cell. MEFB's
wrapper (:func:`.mefb.mefb_score`) scores colour images channel by channel, except that a colour
fused image with grey sources is scored by its first channel only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..ranges import Range
from ..registry import register_metric
from .features import FeatureCache
from .gradient import LIU_2012_TPAMI
from .information import (
    HISTOGRAM_BINS,
    cached_joint_histogram,
    entropy,
    joint_histogram_of_bins,
    mutual_information_of,
)
from .matlab import liu_normalise
from .mefb import MEFB_2021, mefb_score

HOSSNY_2008 = (
    "M. Hossny, S. Nahavandi, D. Creighton, Comments on 'Information measure for "
    "performance of image fusion', Electronics Letters 44(18), 1066–1067, 2008"
)
CVEJIC_2006 = (
    "N. Cvejic, C. N. Canagarajah, D. R. Bull, Image fusion metric based on mutual "
    "information and Tsallis entropy, Electronics Letters 42(11), 626–627, 2006"
)
WANG_2008 = (
    "Q. Wang, Y. Shen, J. Jin, Performance evaluation of image fusion techniques, in "
    "T. Stathaki (ed.), Image Fusion: Algorithms and Applications, ch. 19, 469–492, "
    "Academic Press, 2008"
)

CVEJIC_Q = 1.85  # the q Cvejic et al. chose, and Liu's toolbox and MEFB use
LIU_LEVELS = 255.0


# --- shared pieces --------------------------------------------------------------------------------


def _liu_normalised(features: FeatureCache, image: np.ndarray) -> np.ndarray:
    return features.get("liu_normalise", liu_normalise, image)


def _liu_joint_histograms(
    sources: Sequence[np.ndarray], fused: np.ndarray, features: FeatureCache
) -> list[np.ndarray] | None:
    """Joint histograms (source levels × fused levels) of the Liu-normalised images.

    None when an image is constant and not all zero (the toolbox fails there, see
    :func:`liu_normalise`).
    """
    fused_levels = liu_normalise(fused)
    levels = [_liu_normalised(features, source) for source in sources]
    if any(np.isnan(image.flat[0]) for image in (*levels, fused_levels)):
        return None
    fused_bins = _liu_bins(fused_levels)
    return [
        joint_histogram_of_bins(_cached_liu_bins(features, source), fused_bins) for source in levels
    ]


def _liu_bins(levels: np.ndarray) -> np.ndarray:
    """The 256 histogram bins of Liu-normalised images: their integer levels 0…255 themselves."""
    return levels.astype(np.intp)


def _cached_liu_bins(features: FeatureCache, levels: np.ndarray) -> np.ndarray:
    return features.get("liu_bins", _liu_bins, levels)


def _joint_histograms(
    sources: Sequence[np.ndarray], fused: np.ndarray, data_range: float, features: FeatureCache
) -> list[np.ndarray]:
    """Joint histograms (source bins × fused bins) as :func:`~.information.mi_qu` caches them."""
    return [cached_joint_histogram(features, source, fused, data_range) for source in sources]


# --- nmi ------------------------------------------------------------------------------------------


def _hossny_nmi(joints: Sequence[np.ndarray]) -> float:
    """Σ_S 2 MI(S, F) / (H(S) + H(F)) from the joint histograms (S rows, F columns)."""
    total = 0.0
    for joint in joints:
        marginal_sum = entropy(joint.sum(axis=1)) + entropy(joint.sum(axis=0))
        # two constant images share nothing: the term is 0 (MI = 0), not 0/0
        if marginal_sum > 0:
            total += 2.0 * mutual_information_of(joint) / marginal_sum
    return total


@register_metric(
    "nmi",
    kind="blind",
    direction="higher",
    range=(0.0, 2.0),
    citation=HOSSNY_2008,
    summary="Hossny's normalised MI Σ 2 MI(S,F)/(H(S)+H(F)), 256-bin histograms "
    "over [0, data_range]",
)
def nmi(
    fused: np.ndarray, sources: list[np.ndarray], data_range: float, features: FeatureCache
) -> float:
    """Hossny's normalised mutual information of the sources and the fused image.

    NMI = 2 Σ_S MI(S, F) / (H(S) + H(F)), Shannon entropies and MI in bits from the
    256 × 256 joint grey-level histogram of each source S with the fused image F.

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray
        Two or more images of the fused image's shape; the sum runs over all of them.
    data_range : float
        L; histograms span ``[0, L]`` (as :func:`~.information.mi_qu`, whose cached joint
        histograms it shares).
    features : FeatureCache

    Returns
    -------
    float
        Each term lies in [0, 1] (MI ≤ min(H(S), H(F))), so NMI ∈ [0, N] for N sources; it is
        N when F = S for every source. A term whose two images are both constant is 0.

    References
    ----------
    .. [1] M. Hossny, S. Nahavandi, D. Creighton, Comments on "Information measure for
       performance of image fusion", Electronics Letters 44(18), 1066–1067, 2008.

    Examples
    --------
    >>> image = np.arange(64.0).reshape(8, 8)
    >>> round(nmi(image, [image, image], 255.0, FeatureCache()), 12)
    2.0
    """
    return _hossny_nmi(_joint_histograms(sources, fused, data_range, features))


def nmi_liu(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """Liu's ``metricMI.m`` (sw = 1): :func:`nmi` of the Liu-normalised images (one channel).

    Returns
    -------
    float
        NaN where the toolbox fails: a constant, not all-zero image, or two constant images
        in one term (0/0).
    """
    joints = _liu_joint_histograms(sources, fused, features)
    if joints is None:
        return math.nan
    total = 0.0
    for joint in joints:
        marginal_sum = entropy(joint.sum(axis=1)) + entropy(joint.sum(axis=0))
        if marginal_sum == 0:
            return math.nan
        total += 2.0 * mutual_information_of(joint) / marginal_sum
    return total


register_metric(
    "nmi",
    variant="liu2012",
    citation=LIU_2012_TPAMI,
    summary="Liu's metricMI.m: each image first stretched to 0..255 by its min/max "
    "and rounded (normalize1.m); NaN for constant images",
)(nmi_liu)


@register_metric(
    "nmi",
    variant="mefb",
    colour=True,
    citation=MEFB_2021,
    summary="MEFB's metricsNMI.m: Liu's nmi per channel (colour fused image with "
    "grey sources: its first channel)",
)
def nmi_mefb(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """MEFB's ``metricsNMI.m``: :func:`nmi_liu` through :func:`.mefb.mefb_score`."""
    return mefb_score(
        lambda plane, planes: nmi_liu(plane, planes, features), fused, sources, features, grey=None
    )


# --- te -------------------------------------------------------------------------------------------


def tsallis_information(
    joint: np.ndarray, q: float, *, transposed_marginals: bool = False
) -> float:
    """Tsallis mutual information I_q = (1 − Σ p(s,f)^q / (p(s) p(f))^(q−1)) / (1 − q).

    Parameters
    ----------
    joint : ndarray, shape (bins, bins)
        Joint histogram, rows indexed by the source's bin, columns by the fused image's.
    q : float
        Tsallis order, q ≠ 1 (q → 1 gives Shannon's MI in nats).
    transposed_marginals : bool
        Liu's ``tsallis.m``: cell (i, j) is divided by p_F(i) p_S(j), the marginals of the
        transposed cell, and cells where that product is 0 are skipped.

    Returns
    -------
    float
        ≥ 0 for q > 1 (the sum is ≥ 1) with correct marginals.
    """
    p = joint / joint.sum()
    source_marginal, fused_marginal = p.sum(axis=1), p.sum(axis=0)
    if transposed_marginals:
        products = np.outer(fused_marginal, source_marginal)
        cells = (products != 0) & (p > 0)  # empty cells add 0 (0^q = 0)
    else:
        products = np.outer(source_marginal, fused_marginal)
        cells = p > 0
    total = np.sum(p[cells] ** q / products[cells] ** (q - 1))
    return float((1.0 - total) / (1.0 - q))


MAX_TSALLIS_ORDER = 10.0  # p**q of the histogram cells underflows to 0 long before


def check_order(params: Mapping[str, Any]) -> None:
    """Tsallis' order q = 1 divides by 0 (it is Shannon's limit): rejected before scoring."""
    if params["q"] == 1:
        raise ParameterError("q must differ from 1")


@register_metric(
    "te",
    kind="blind",
    direction="higher",
    range=(0.0, math.inf),
    citation=CVEJIC_2006,
    summary="Cvejic's Tsallis MI Σ_S I_q(S,F), q = 1.85, 256-bin histograms over [0, data_range]",
    ranges={"q": Range(0, MAX_TSALLIS_ORDER, open_low=True)},
    check=check_order,
)
def te(
    fused: np.ndarray,
    sources: list[np.ndarray],
    data_range: float,
    features: FeatureCache,
    q: float = CVEJIC_Q,
) -> float:
    """Cvejic's Tsallis-entropy fusion metric Σ_S I_q(S, F).

    I_q(S, F) = (1 − Σ_{s,f} p(s,f)^q / (p(s) p(f))^(q−1)) / (1 − q), from the 256 × 256 joint
    grey-level histogram of each source S with the fused image F.

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray
        Two or more images of the fused image's shape; the sum runs over all of them.
    data_range : float
        L; histograms span ``[0, L]``.
    features : FeatureCache
    q : float
        Tsallis order, ≠ 1; 1.85 as Cvejic et al.

    Returns
    -------
    float
        ≥ 0 for q > 1; 0 when F is constant.

    References
    ----------
    .. [1] N. Cvejic, C. N. Canagarajah, D. R. Bull, Image fusion metric based on mutual
       information and Tsallis entropy, Electronics Letters 42(11), 626–627, 2006.
    """
    if q == 1:
        raise ParameterError("te: q must differ from 1")
    joints = _joint_histograms(sources, fused, data_range, features)
    return float(sum(tsallis_information(joint, q) for joint in joints))


def te_liu(
    fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache, q: float = CVEJIC_Q
) -> float:
    """Liu's ``metricMI.m`` (sw = 2) / ``tsallis.m``: Liu-normalised images, transposed marginals.

    Returns
    -------
    float
        NaN for a constant, not all-zero image (where the toolbox fails).
    """
    if q == 1:
        raise ParameterError("te: q must differ from 1")
    joints = _liu_joint_histograms(sources, fused, features)
    if joints is None:
        return math.nan
    return float(sum(tsallis_information(joint, q, transposed_marginals=True) for joint in joints))


# the transposed marginals can take the sum below 1, so the copies' values can be negative
register_metric(
    "te",
    variant="liu2012",
    pins={"q": CVEJIC_Q},
    range=(-math.inf, math.inf),
    citation=LIU_2012_TPAMI,
    summary="Liu's metricMI.m sw=2 (tsallis.m): images stretched to 0..255 and "
    "rounded; cell (i,j) divided by p_F(i)·p_S(j) (transposed marginals)",
)(te_liu)


@register_metric(
    "te",
    variant="mefb",
    colour=True,
    range=(-math.inf, math.inf),
    citation=MEFB_2021,
    summary="MEFB's metricsTE.m: Liu's te per channel (colour fused image with grey "
    "sources: its first channel)",
)
def te_mefb(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """MEFB's ``metricsTE.m``: :func:`te_liu` (q = 1.85) through :func:`.mefb.mefb_score`."""
    return mefb_score(
        lambda plane, planes: te_liu(plane, planes, features), fused, sources, features, grey=None
    )


# --- qncie ----------------------------------------------------------------------------------------


def nonlinear_correlation(joint: np.ndarray) -> float:
    """Wang's nonlinear correlation coefficient NCC = H(X) + H(Y) − H(X, Y), logs to base b.

    b is the number of bins per axis of ``joint``, so NCC ∈ [0, 1].
    """
    base = joint.shape[0]
    return mutual_information_of(joint, base)


def ncie(correlations: np.ndarray) -> float:
    """Nonlinear correlation information entropy 1 + Σ_i (λ_i/K) log_b(λ_i/K) of an NCC matrix.

    Parameters
    ----------
    correlations : ndarray, shape (K, K)
        Symmetric, ones on the diagonal, NCC values (logs to base b = 256) elsewhere.

    Returns
    -------
    float
        In [0, 1]: 0 for uncorrelated images (R = I), 1 when all are fully dependent (λ = K,
        0, …; 0 log 0 taken as 0).
    """
    size = correlations.shape[0]
    share = np.clip(np.linalg.eigvalsh(correlations), 0.0, None) / size
    share = share[share > 0]
    return float(1.0 + np.sum(share * np.log(share)) / math.log(HISTOGRAM_BINS))


def _correlation_matrix(
    sources: Sequence[np.ndarray],
    fused: np.ndarray,
    pair_joint: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    """The NCC matrix of (sources…, fused) in that order, from ``pair_joint(x, y)``."""
    images = [*sources, fused]
    size = len(images)
    matrix = np.eye(size)
    for i in range(size):
        for j in range(i + 1, size):
            matrix[i, j] = matrix[j, i] = nonlinear_correlation(pair_joint(images[i], images[j]))
    return matrix


@register_metric(
    "qncie",
    kind="blind",
    direction="higher",
    range=(0.0, 1.0),
    citation=WANG_2008,
    summary="Wang's NCIE of the NCC matrix of sources and fused image, 256-bin "
    "histograms over [0, data_range], logs to base 256",
)
def qncie(
    fused: np.ndarray, sources: list[np.ndarray], data_range: float, features: FeatureCache
) -> float:
    """Wang, Shen and Jin's nonlinear correlation information entropy Q_NCIE.

    R is the K × K matrix (K = sources + 1) of nonlinear correlation coefficients
    NCC(X, Y) = H_b(X) + H_b(Y) − H_b(X, Y) between every two of the images (b = 256 bins, logs
    to base b), with ones on the diagonal; Q_NCIE = 1 + Σ_i (λ_i/K) log_b(λ_i/K) over R's
    eigenvalues λ_i.

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray
        Two or more images of the fused image's shape.
    data_range : float
        L; histograms span ``[0, L]``.
    features : FeatureCache
        Keeps the sources' pairwise joint histograms and each source's with the fused image.

    Returns
    -------
    float
        In [0, 1]: 0 when all images are independent, 1 when they determine one another.

    References
    ----------
    .. [1] Q. Wang, Y. Shen, J. Jin, Performance evaluation of image fusion techniques, in
       Image Fusion: Algorithms and Applications (T. Stathaki, ed.), 469–492, 2008.
    .. [2] Q. Wang, Y. Shen, J. Q. Zhang, A nonlinear correlation measure for multivariable
       data set, Physica D 200(3–4), 287–295, 2005.

    Examples
    --------
    >>> image = np.arange(256.0).reshape(16, 16)
    >>> round(qncie(image, [image, image], 255.0, FeatureCache()), 12)
    1.0
    """
    return ncie(
        _correlation_matrix(
            sources, fused, lambda x, y: cached_joint_histogram(features, x, y, data_range)
        )
    )


def qncie_liu(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """Liu's ``metricWang.m``: :func:`qncie` of the Liu-normalised images, eigenvalues unguarded.

    Returns
    -------
    float
        NaN for a constant, not all-zero image, or when an eigenvalue is 0 or below (the
        toolbox's λ log λ is then NaN or complex).
    """
    fused_levels = liu_normalise(fused)
    levels = [_liu_normalised(features, source) for source in sources]
    if any(np.isnan(image.flat[0]) for image in (*levels, fused_levels)):
        return math.nan
    # the matrix of the images' bins: the sources' cached, the fused image's binned once
    source_bins = [_cached_liu_bins(features, source) for source in levels]
    matrix = _correlation_matrix(source_bins, _liu_bins(fused_levels), joint_histogram_of_bins)
    eigenvalues = np.linalg.eigvalsh(matrix)
    if np.any(eigenvalues <= 0):
        return math.nan
    size = matrix.shape[0]
    return float(
        1.0 + np.sum(eigenvalues / size * np.log2(eigenvalues / size)) / math.log2(HISTOGRAM_BINS)
    )


register_metric(
    "qncie",
    variant="liu2012",
    citation=LIU_2012_TPAMI,
    summary="Liu's metricWang.m: images stretched to 0..255 and rounded first "
    "(normalize1.m); NaN for constant images or a zero eigenvalue",
)(qncie_liu)


@register_metric(
    "qncie",
    variant="mefb",
    colour=True,
    citation=MEFB_2021,
    summary="MEFB's metricsQncie.m: Liu's qncie per channel (colour fused image "
    "with grey sources: its first channel)",
)
def qncie_mefb(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """MEFB's ``metricsQncie.m``: :func:`qncie_liu` through :func:`.mefb.mefb_score`."""
    return mefb_score(
        lambda plane, planes: qncie_liu(plane, planes, features),
        fused,
        sources,
        features,
        grey=None,
    )


# --- fmi ------------------------------------------------------------------------------------------
