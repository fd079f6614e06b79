"""Histograms, entropy and mutual information, and the metrics de and mi (docs/metrics.md).

The building blocks are plain functions so that other metrics (``mi_qu``) and the registration
pipeline (MI over a changed region: pass ``x[mask]``, ``y[mask]``) reuse them.

Binning: ``bins`` equal bins span ``[0, data_range]``, bin k holding
``k·L/bins ≤ v < (k+1)·L/bins``, and the value L itself in the last bin (as ``np.histogram`` does).
With 256 bins and L = 255 every grey level 0…255 has its own bin; with L = 65535 a bin holds
about 256 levels. Values outside ``[0, L]`` — possible only in a raw fused array — are clipped
into the first or last bin, so that every pixel is counted.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..registry import register_metric
from .common import LIU_2007_THESIS, float_pair
from .copies import (
    CDDFUSE_2023,
    MEFB_2021,
    VIFB_2020,
    grey_levels,
    level_histogram,
    matlab_channel_views,
)
from .features import FeatureCache
from .matlab import matlab_round

HISTOGRAM_BINS = 256


def bin_indices(image: np.ndarray, data_range: float, bins: int = HISTOGRAM_BINS) -> np.ndarray:
    """The histogram bin of every pixel (see the module docstring for the binning rule).

    Parameters
    ----------
    image : ndarray
        Any shape.
    data_range : float
        L; the bins span ``[0, L]``.
    bins : int
        Number of bins.

    Returns
    -------
    ndarray of intp
        Same shape as ``image``, values in ``0 … bins − 1``.
    """
    # (v·bins)/L rather than v·(bins/L): v·bins is exact for a power-of-two bin count, so a value
    # on a bin edge gets exactly its integer bin number.
    position = np.asarray(image, dtype=np.float64) * bins
    position /= data_range
    np.clip(position, 0, bins - 1, out=position)
    return position.astype(np.intp)


def cached_bin_indices(
    features: FeatureCache, image: np.ndarray, data_range: float, bins: int = HISTOGRAM_BINS
) -> np.ndarray:
    """:func:`bin_indices` of an image through the feature cache (feature ``"bin_indices"``)."""
    return features.get("bin_indices", bin_indices, image, data_range=data_range, bins=bins)


def histogram(image: np.ndarray, data_range: float, bins: int = HISTOGRAM_BINS) -> np.ndarray:
    """Pixel counts per bin, shape ``(bins,)``."""
    return np.bincount(bin_indices(image, data_range, bins).ravel(), minlength=bins)


def joint_histogram(
    x: np.ndarray, y: np.ndarray, data_range: float, bins: int = HISTOGRAM_BINS
) -> np.ndarray:
    """Counts of pixel pairs (bin of x, bin of y), shape ``(bins, bins)``, rows indexed by x."""
    x, y = float_pair(x, y)
    return joint_histogram_of_bins(
        bin_indices(x, data_range, bins), bin_indices(y, data_range, bins), bins
    )


def joint_histogram_of_bins(
    x_bins: np.ndarray, y_bins: np.ndarray, bins: int = HISTOGRAM_BINS
) -> np.ndarray:
    """:func:`joint_histogram` from the two images' :func:`bin_indices` (arrays of one shape)."""
    if x_bins.shape != y_bins.shape:
        raise InputError(f"images differ in shape: {x_bins.shape} and {y_bins.shape}")
    pair_index = x_bins.ravel() * bins
    pair_index += y_bins.ravel()
    return np.bincount(pair_index, minlength=bins * bins).reshape(bins, bins)


def cached_joint_histogram(
    features: FeatureCache, x: np.ndarray, y: np.ndarray, data_range: float
) -> np.ndarray:
    """:func:`joint_histogram` (256 bins) through the feature cache (feature ``"joint_histogram"``).

    It is made from each image's cached bins (:func:`cached_bin_indices`), so an image paired
    with several others (the fused image with every source) is binned once.
    """

    def compute(pair: tuple[np.ndarray, np.ndarray], data_range: float) -> np.ndarray:
        return joint_histogram_of_bins(
            *(cached_bin_indices(features, image, data_range) for image in pair)
        )

    return features.get("joint_histogram", compute, (x, y), data_range=data_range)


def entropy(counts: np.ndarray, base: float = 2.0) -> float:
    """Shannon entropy −Σ p log p of a histogram (any shape, e.g. a joint histogram).

    Parameters
    ----------
    counts : ndarray
        Non-negative counts (or probabilities); empty bins contribute nothing (0 log 0 = 0).
    base : float
        Logarithm base: 2 for bits, ``math.e`` for nats.

    Returns
    -------
    float
        0 for a histogram with one occupied bin (a constant image).
    """
    occupied = np.asarray(counts, dtype=np.float64).ravel()
    occupied = occupied[occupied > 0]
    total = occupied.sum()
    # Σ (c/n) log(n/c): every term is ≥ 0, so a single occupied bin gives +0.0, not −0.0.
    return float(np.dot(occupied / total, np.log(total / occupied)) / math.log(base))


def mutual_information(
    x: np.ndarray, y: np.ndarray, data_range: float, bins: int = HISTOGRAM_BINS, base: float = 2.0
) -> float:
    """Mutual information Σ p(u,v) log [p(u,v) / (p(u) p(v))] of two images' grey levels.

    Parameters
    ----------
    x, y : ndarray
        Arrays of one shape (whole images, or the pixels of a region).
    data_range : float
        L; both images are binned over ``[0, L]``.
    bins : int
        Bins per axis of the joint histogram.
    base : float
        Logarithm base: 2 for bits, ``math.e`` for nats.

    Returns
    -------
    float
        ≥ 0, symmetric, equal to the entropy of x when y = x, and 0 when either image is
        constant. Computed from the pair counts c(u,v) as Σ (c/n) log(c·n / (c_x(u)·c_y(v))), so
        empirically independent images give exactly 0.
    """
    return mutual_information_of(joint_histogram(x, y, data_range, bins), base)


def mutual_information_of(joint: np.ndarray, base: float = 2.0) -> float:
    """:func:`mutual_information` from the joint histogram of the two images' bins."""
    rows, cols = np.nonzero(joint)
    pair_counts = joint[rows, cols].astype(np.float64)
    total = pair_counts.sum()
    marginal_products = joint.sum(axis=1)[rows].astype(np.float64) * joint.sum(axis=0)[cols]
    terms = pair_counts * np.log(pair_counts * total / marginal_products)
    # MI ≥ 0; the terms have both signs, so clamp the round-off of a near-independent pair.
    return max(0.0, float(terms.sum() / total / math.log(base)))


@register_metric(
    "de",
    direction="lower",
    kind="reference",
    range=(0.0, math.log2(HISTOGRAM_BINS)),
    citation=LIU_2007_THESIS,
)
def de(fused: np.ndarray, reference: np.ndarray, data_range: float) -> float:
    """Difference of entropy |H(R) − H(F)|, Shannon entropies in bits over 256 bins.

    Parameters
    ----------
    fused, reference : ndarray
        Images of one shape.
    data_range : float
        L; histograms span ``[0, L]`` (a raw fused array's out-of-range values are clipped into
        the end bins).

    Returns
    -------
    float
        In [0, 8]; 0 for images with the same grey-level distribution (not only identical ones).
        Constant images have entropy 0, so no guard is needed.
    """
    fused, reference = float_pair(fused, reference)
    return abs(entropy(histogram(reference, data_range)) - entropy(histogram(fused, data_range)))


@register_metric(
    "mi",
    direction="higher",
    kind="reference",
    range=(0.0, math.log2(HISTOGRAM_BINS)),
    citation=LIU_2007_THESIS,
)
def mi(fused: np.ndarray, reference: np.ndarray, data_range: float) -> float:
    """Mutual information of reference and fused image, in bits, 256×256 joint histogram.

    Parameters
    ----------
    fused, reference : ndarray
        Images of one shape.
    data_range : float
        L; histograms span ``[0, L]`` (a raw fused array's out-of-range values are clipped into
        the end bins).

    Returns
    -------
    float
        In [0, min(H(R), H(F))] ⊂ [0, 8]; H(R) when F = R. A constant image gives 0 (no guard
        needed: empty histogram cells are skipped).
    """
    return mutual_information(reference, fused, data_range)


MI_UNITS = {"bits": 2.0, "nats": math.e}
QU_2002 = (
    "G. Qu, D. Zhang, P. Yan, Information measure for performance of image fusion, "
    "Electronics Letters 38(7), 313–315, 2002"
)


@register_metric(
    "mi_qu",
    variant="nats",
    pins={"unit": "nats"},
    summary="Qu's fusion mutual information in nats (natural logarithm) instead of bits",
)
@register_metric(
    "mi_qu",
    direction="higher",
    kind="blind",
    range=(0.0, math.inf),
    citation=QU_2002,
    pins={"unit": "bits"},
)
def mi_qu(
    fused: np.ndarray,
    sources: list[np.ndarray],
    data_range: float,
    features: FeatureCache,
    unit: str = "bits",
) -> float:
    """Qu's fusion mutual information Σ_i MI(S_i, F), 256×256 joint histograms.

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray
        Two or more images of the fused image's shape; the sum runs over all of them.
    data_range : float
        L; histograms span ``[0, L]`` (see the module docstring for the binning).
    features : FeatureCache
        Keeps each source's joint histogram with the fused image (``"joint_histogram"``), which
        both units use, and every image's bins (:func:`cached_joint_histogram`).
    unit : {"bits", "nats"}
        Logarithm base 2 (variant ``default``) or e (variant ``nats``), pinned by the variant;
        nats = bits · ln 2.

    Returns
    -------
    float
        In [0, Σ_i H(S_i)] ⊂ [0, N · 8] bits: each term is at most the source's entropy, reached
        when F determines S_i (e.g. F = S_i), so identical sources and fused image give the
        maximum N · H(F). Constant images give 0 (no guard needed).
    """
    base = MI_UNITS[unit]
    joints = [cached_joint_histogram(features, source, fused, data_range) for source in sources]
    return float(sum(mutual_information_of(joint, base) for joint in joints))


# --- ce, and mi_qu as VIFB's and CDDFuse's copies compute it (statistics family) ------------------

BULANON_2009 = (
    "D. M. Bulanon, T. F. Burks, V. Alchanatis, Image fusion of visible and thermal "
    "images for fruit detection, Biosystems Engineering 103(1), 12–22, 2009"
)


def relative_entropy_of(source_counts: np.ndarray, fused_counts: np.ndarray) -> float:
    """Σ_l p_S(l) log2(p_S(l) / p_F(l)) over the levels occupied in both histograms.

    A level the source has and the fused image lacks would make the divergence infinite; it is
    left out, as every circulating copy does.
    """
    source_p = source_counts / source_counts.sum()
    fused_p = fused_counts / fused_counts.sum()
    both = (source_p > 0) & (fused_p > 0)
    return float(np.dot(source_p[both], np.log2(source_p[both] / fused_p[both])))


# Σ over a subset of levels of p_S log2(p_S/p_F) ≥ P log2 P (log-sum inequality, P the source's
# mass there), whose minimum is −1/(e ln 2) bits
CE_LOWER_BOUND = -1.0 / (math.e * math.log(2.0))


@register_metric(
    "ce",
    direction="lower",
    kind="blind",
    range=(CE_LOWER_BOUND, math.inf),
    citation=BULANON_2009,
    summary="Mean over the sources of the cross entropy (relative entropy, bits) of "
    "S_i's 256-bin histogram to F's, over levels occupied in both",
)
def ce(
    fused: np.ndarray, sources: list[np.ndarray], data_range: float, features: FeatureCache
) -> float:
    """Cross entropy of the sources and F, 1/n Σ_i Σ_l p_i(l) log2(p_i(l) / p_F(l)).

    The "cross entropy" of the fusion literature is the relative entropy (Kullback–Leibler
    divergence) of each source's grey-level distribution to the fused image's, averaged over the
    sources; levels empty in either histogram are skipped (see :func:`relative_entropy_of`).

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray
    data_range : float
        L; 256 bins over ``[0, L]`` as :func:`histogram`.
    features : FeatureCache
        Keeps each source's histogram (``"histogram"``).

    Returns
    -------
    float
        0 when F has the grey-level distribution of every source; ≥ 0 when F occupies every
        level a source does, and above −1/(e ln 2) ≈ −0.53 when levels are skipped.
    """
    fused_counts = histogram(fused, data_range)
    return float(
        np.mean(
            [
                relative_entropy_of(
                    features.get("histogram", histogram, source, data_range=data_range),
                    fused_counts,
                )
                for source in sources
            ]
        )
    )


def _matlab_level_histogram(image: np.ndarray) -> np.ndarray:
    """Counts of the grey levels 0…255, values rounded half away from zero (MATLAB's uint8)."""
    return level_histogram(grey_levels(image, "half-away"))


@register_metric(
    "ce",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsCross_entropy.m: the default with one bin per 8-bit grey "
    "level (values rounded as MATLAB's uint8 rgb2gray)",
)
@register_metric(
    "ce", variant="mefb", citation=MEFB_2021, summary="MEFB's metricsCross_entropy.m: as VIFB's"
)
def ce_vifb(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """The cross entropy with one bin per grey level 0…255 (VIFB's and MEFB's copy).

    Their histograms are indexed by the values themselves, which must be integers; a colour
    source of a grey fused image reaches them through ``rgb2gray`` of uint8 data, which rounds.
    Values are therefore rounded half away from zero, which leaves integer images unchanged
    and reproduces that reduction.
    """
    fused_counts = _matlab_level_histogram(fused)
    return float(
        np.mean(
            [
                relative_entropy_of(
                    features.get("matlab_level_histogram", _matlab_level_histogram, source),
                    fused_counts,
                )
                for source in sources
            ]
        )
    )


def _vifb_mi_levels(image: np.ndarray) -> np.ndarray:
    """VIFB's ``mutinf`` binning: min–max normalised to [0, 1], ×255, rounded (int16); 0 if flat."""
    image = np.asarray(image, dtype=np.float64)
    low, high = image.min(), image.max()
    if low == high:
        return np.zeros(image.shape, dtype=np.intp)
    return matlab_round((image - low) / (high - low) * 255).astype(np.intp)


# label pairs beyond this many are counted by sorting (np.unique) rather than in a dense array
JOINT_BINCOUNT_LIMIT = 1 << 20


def _mutual_information_of_labels(
    first: np.ndarray, first_count: int, second: np.ndarray, second_count: int
) -> float:
    """H(X) + H(Y) − H(X, Y) in nats of two label images (labels 0 … count − 1)."""
    first, second = first.ravel(), second.ravel()
    pairs = first.astype(np.int64) * second_count + second
    if first_count * second_count <= JOINT_BINCOUNT_LIMIT:
        joint = np.bincount(pairs, minlength=first_count * second_count)
    else:  # raw-valued labels: count the occupied pairs only
        joint = np.unique(pairs, return_counts=True)[1]
    return (
        entropy(np.bincount(first), math.e)
        + entropy(np.bincount(second), math.e)
        - entropy(joint, math.e)
    )


@register_metric(
    "mi_qu",
    variant="vifb",
    colour=True,
    citation=VIFB_2020,
    summary="VIFB's metricsMutinf.m: each image min–max normalised to 256 levels "
    "(round(255·(v − min)/(max − min))), MI in nats as Ha + Hb − Hab; "
    "colour as VIFB (per channel; rounded rgb2gray for a grey F)",
)
def mi_qu_vifb(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """Σ_i MI(S_i, F) in nats, each image first stretched to the levels 0…255 (VIFB's copy).

    VIFB's ``mutinf`` normalises each image to [0, 1] by its own minimum and maximum (a constant
    image to all 0), rounds 255 times that to an integer level, and takes MI = H(a) + H(b) −
    H(a, b) with natural logarithms. On 8-bit images spanning 0…255 this is the default's nats
    variant; otherwise the stretch changes the binning. Colour images are handled as VIFB's
    wrapper does (:func:`~fusebench.metrics.copies.matlab_channel_views`), whatever the colour
    mode: the channel scores are averaged.
    """
    return float(
        np.mean(
            [
                _vifb_mutual_information(channel, channel_sources, features)
                for channel, channel_sources in matlab_channel_views(fused, sources, features)
            ]
        )
    )


def _vifb_mutual_information(
    fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache
) -> float:
    fused_levels = _vifb_mi_levels(fused)
    return float(
        sum(
            _mutual_information_of_labels(
                features.get("vifb_mi_levels", _vifb_mi_levels, source),
                HISTOGRAM_BINS,
                fused_levels,
                HISTOGRAM_BINS,
            )
            for source in sources
        )
    )


def _value_labels(image: np.ndarray) -> tuple[np.ndarray, int]:
    """Each pixel's index among the image's distinct (float32) values, and their number.

    Integer-valued images (the usual case) are labelled by counting, without a sort.
    """
    values = np.asarray(image, dtype=np.float32).ravel()
    low = values.min()
    offsets = values - low
    if offsets.max() < JOINT_BINCOUNT_LIMIT and np.array_equal(offsets, np.floor(offsets)):
        offsets = offsets.astype(np.intp)
        present = np.bincount(offsets) > 0
        rank = np.cumsum(present) - 1
        return rank[offsets], int(present.sum())
    distinct, labels = np.unique(values, return_inverse=True)
    return labels.reshape(-1), len(distinct)


@register_metric(
    "mi_qu",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's MI: scikit-learn's mutual_info_score, one label per "
    "distinct value (no binning), in nats",
)
def mi_qu_cddfuse(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """MI(F, A) + MI(F, B) in nats, each distinct float32 value its own label (the evaluator's).

    ``mutual_info_score`` of the flattened images treats every distinct value as a cluster
    label: on integer images 0…255 that is 256 bins of unit width (the default's nats variant
    for L = 255); on a raw fused array every distinct value is a bin. A negative round-off
    total is clipped to 0, as the function does (its dropping of terms below machine epsilon
    moves the sum by less than 1e-12).
    """
    if len(sources) != 2:
        raise InputError(f"CDDFuse's evaluator scores two sources, got {len(sources)}")
    fused_labels, fused_count = _value_labels(fused)
    total = 0.0
    for source in sources:
        source_labels, source_count = features.get("value_labels", _value_labels, source)
        total += max(
            0.0,
            _mutual_information_of_labels(fused_labels, fused_count, source_labels, source_count),
        )
    return total
