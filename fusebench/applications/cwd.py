"""Concealed-weapon detection and multiresolution mosaic (docs/applications.md, thesis ch. 4).

Given a visible image V and an infrared image R of the same scene:

1. **Clustering.** R's intensities are clustered into K classes: fuzzy c-means (m = 2 by
   default; the thesis' method), or k-means / a Gaussian mixture fitted by EM as alternatives.
   Every clustering starts from the same deterministic partition: the exact 1-D k-means optimum
   (contiguous intensity groups of least within-group sum of squares, by dynamic programming).
   Centres evenly spaced over R's range can leave FCM and k-means in a poor local optimum that
   spends a cluster on the weapon's blurred rim (FCM objectives up to 40 % above the optimum on
   scenes with an isolated hot weapon); quantile starts would put all centres in the large body
   and background classes. The GMM starts from the groups' means, variances and weight shares.
2. **Threshold.** The cluster with the highest centre (``weapon="hot"``; the lowest for a colder
   weapon, ``weapon="cold"``) is the weapon class. The threshold is the mean intensity of the
   pixels whose membership in it exceeds ``threshold_membership`` (0.1); the detection is
   R ≥ threshold (R ≤ threshold for a cold weapon; ≥ not >, so that a uniform weapon is found).
3. **Mosaic.** V and R are decomposed (steerable pyramid as in
   :mod:`fusebench.algorithms.steerable`, or the Laplacian pyramid of
   :mod:`fusebench.algorithms.pyramids`), the mask's Gaussian pyramid g_k gives per-level weights,
   each band is combined as c = g_k·c_R + (1 − g_k)·c_V and the result is reconstructed: the
   infrared image shows inside the detected region, the visible image elsewhere, blended over a
   width that grows with the level, so the seams are smooth. docs/applications.md names no other
   one; the thesis compares three ways of combining the region, which fusebench reads as ``combine``
   = ``"spline"`` (the formula above), ``"binary"`` (g_k thresholded at ½, a hard cut at every
   scale: shows what the smooth weights buy) and ``"select"`` (inside the region the
   larger-magnitude coefficient of the two in each detail band and R's low-pass: the weapon's
   brightness with the visible texture kept on top of it).

The clustering runs on R's distinct values weighted by their counts (at most 256 for 8-bit data),
which is exactly the pixel-wise clustering at a fraction of the cost. Images with more than
``MAX_VALUES`` distinct values (float data) are clustered on a seeded random sample of
``MAX_VALUES`` pixels; every pixel's membership is then computed from the fitted centres.

:func:`accuracy_reliability` scores a detection against a ground-truth mask. The registered
algorithm ``cwd`` (:mod:`fusebench.algorithms.cwd`) returns :func:`detect_weapon`'s mosaic, and
``cwd_detection`` its mask, which the metrics ``detection_accuracy`` and ``detection_reliability``
score (the thesis' tables 4.2 and 4.3: :mod:`fusebench.studies.cwd`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from ..algorithms.common import check_levels
from ..algorithms.pyramids import (
    LAPLACIAN,
    LOWPASS_TAPS,
    Pyramid,
    decompose,
    extend_to_even,
    reconstruct,
)
from ..algorithms.steerable import pyramid_padding, steerable_pyramid
from ..errors import InputError, ParameterError

CLUSTERINGS = ("fcm", "kmeans", "gmm")
PYRAMIDS = ("steerable", "laplacian")
COMBINATIONS = ("spline", "binary", "select")
WEAPONS = ("hot", "cold")
MAX_VALUES = 65536  # distinct intensities clustered before sampling
MAX_ITERATIONS = 300
TOLERANCE = 1e-6  # of R's range: stop when no centre moves further
VARIANCE_FLOOR = 1e-4  # of R's squared range: keeps a GMM component from collapsing on one value
START_VALUES = 256  # the starting partition costs O(K·n²): finer data is binned to this many


@dataclass(frozen=True)
class Detection:
    """Result of :func:`detect_weapon`.

    Attributes
    ----------
    mask : ndarray of bool, shape (H, W)
        Detected weapon pixels.
    memberships : ndarray of float64, shape (K, H, W)
        Membership of each pixel in each cluster, summing to 1 over K: fuzzy memberships (fcm),
        one-hot (kmeans), posterior probabilities (gmm).
    centres : ndarray of float64, shape (K,)
        Cluster centres (GMM: component means), ascending.
    weapon_cluster : int
        Index into ``centres`` of the weapon class.
    threshold : float
        Intensity threshold applied to the infrared image.
    mosaic : ndarray of float64, shape (H, W), or None
        Infrared inside the detection, visible outside, blended per pyramid level; None from
        :func:`locate_weapon`.
    """

    mask: np.ndarray
    memberships: np.ndarray
    centres: np.ndarray
    weapon_cluster: int
    threshold: float
    mosaic: np.ndarray | None = None


def fcm_memberships(values: np.ndarray, centres: np.ndarray, m: float = 2.0) -> np.ndarray:
    """Fuzzy c-means memberships u_ik = 1 / Σ_j (d_ik / d_jk)^(2/(m−1)).

    Parameters
    ----------
    values : ndarray, shape (N,)
    centres : ndarray, shape (K,)
    m : float
        Fuzzifier, > 1.

    Returns
    -------
    ndarray, shape (K, N)
        Columns sum to 1; a value equal to a centre belongs to it alone.
    """
    distance = np.abs(values[None, :] - centres[:, None])
    exact = distance == 0
    # Inverse-distance form: u_ik ∝ d_ik^(−2/(m−1)), normalised over k; exact hits get all weight.
    with np.errstate(divide="ignore"):
        inverse = np.where(exact, 0.0, distance ** (-2.0 / (m - 1.0)))
    hit = exact.any(axis=0)
    inverse[:, hit] = exact[:, hit]
    return inverse / inverse.sum(axis=0, keepdims=True)


def fuzzy_c_means(
    values: np.ndarray, initial: np.ndarray, m: float = 2.0, weights: np.ndarray | None = None
) -> np.ndarray:
    """Fit fuzzy c-means centres to 1-D data (Bezdek's alternating updates).

    Parameters
    ----------
    values : ndarray, shape (N,)
    initial : ndarray, shape (K,)
        Starting centres; the fit is deterministic given them.
    m : float
        Fuzzifier, > 1.
    weights : ndarray, shape (N,), optional
        Multiplicity of each value (pixel counts of distinct intensities).

    Returns
    -------
    ndarray, shape (K,)
        Centres, ascending.
    """
    weights = np.ones_like(values) if weights is None else weights
    tolerance = TOLERANCE * (np.ptp(values) or 1.0)
    centres = np.asarray(initial, dtype=np.float64)
    for _ in range(MAX_ITERATIONS):
        powered = fcm_memberships(values, centres, m) ** m * weights
        updated = powered @ values / powered.sum(axis=1)
        converged = np.max(np.abs(updated - centres)) < tolerance
        centres = updated
        if converged:
            break
    return np.sort(centres)


def optimal_partition(values: np.ndarray, weights: np.ndarray, clusters: int) -> np.ndarray:
    """Exact weighted 1-D k-means: contiguous groups of least within-group sum of squares.

    Dynamic programming over where each group ends (in 1-D an optimal k-means partition is
    contiguous in the sorted values), O(K·N²) time and O(N²) memory.

    Parameters
    ----------
    values : ndarray, shape (N,)
        Distinct values, ascending.
    weights : ndarray, shape (N,)
        Positive multiplicities.
    clusters : int
        Number of groups K; there are only N groups when N < K.

    Returns
    -------
    ndarray of int, shape (N,)
        Group of each value, non-decreasing from 0.
    """
    n = len(values)
    sums = [np.r_[0.0, np.cumsum(weights * values**power)] for power in (0, 1, 2)]
    first, last = np.ogrid[:n, :n]
    mass, total, squares = (cumulative[last + 1] - cumulative[first] for cumulative in sums)
    with np.errstate(divide="ignore", invalid="ignore"):
        cost = np.where(last >= first, squares - total**2 / mass, np.inf)  # one group: first..last
    best = cost[0]  # best[j]: least cost of values 0..j in the groups placed so far
    starts = []
    for _ in range(min(clusters, n) - 1):
        candidates = np.r_[np.inf, best[:-1]][:, None] + cost  # the new last group starts at row
        starts.append(np.argmin(candidates, axis=0))
        best = candidates[starts[-1], np.arange(n)]
    labels = np.zeros(n, dtype=int)
    end = n - 1
    for group, start in zip(range(len(starts), 0, -1), reversed(starts)):
        labels[start[end] : end + 1] = group
        end = start[end] - 1
    return labels


def _starting_partition(values, weights, clusters):
    """Means, variances and weight shares of the K starting groups (:func:`optimal_partition`).

    More than ``START_VALUES`` values are first binned evenly over their range. With fewer distinct
    values than clusters the top group is repeated, so the hottest start stays the highest.
    """
    if len(values) > START_VALUES:
        edges = np.linspace(values[0], values[-1], START_VALUES + 1)[1:-1]
        _, bins = np.unique(np.searchsorted(edges, values), return_inverse=True)
        bin_mass = np.bincount(bins, weights)
        labels = optimal_partition(
            np.bincount(bins, weights * values) / bin_mass, bin_mass, clusters
        )[bins]
    else:
        labels = optimal_partition(values, weights, clusters)
    mass = np.bincount(labels, weights)
    means = np.bincount(labels, weights * values) / mass
    variances = np.bincount(labels, weights * values**2) / mass - means**2
    index = np.minimum(np.arange(clusters), len(mass) - 1)
    return means[index], variances[index], mass[index] / mass[index].sum()


def _kmeans(values, weights, initial):
    """Weighted Lloyd iterations in 1-D; an emptied cluster keeps its centre."""
    centres = np.asarray(initial, dtype=np.float64)
    for _ in range(MAX_ITERATIONS):
        labels = np.argmin(np.abs(values[None, :] - centres[:, None]), axis=0)
        totals = np.bincount(labels, weights, len(centres))
        sums = np.bincount(labels, weights * values, len(centres))
        updated = np.where(totals > 0, sums / np.where(totals > 0, totals, 1), centres)
        if np.array_equal(updated, centres):
            break
        centres = updated
    return np.sort(centres)


def _hard_memberships(values, centres):
    labels = np.argmin(np.abs(values[None, :] - centres[:, None]), axis=0)
    return (labels[None, :] == np.arange(len(centres))[:, None]).astype(np.float64)


def _gmm_posteriors(values, means, variances, priors):
    log_density = (
        np.log(priors)[:, None]
        - 0.5 * np.log(2 * np.pi * variances)[:, None]
        - (values[None, :] - means[:, None]) ** 2 / (2 * variances[:, None])
    )
    log_density -= log_density.max(axis=0, keepdims=True)
    posterior = np.exp(log_density)
    return posterior / posterior.sum(axis=0, keepdims=True)


def _gmm(values, weights, means, variances, priors, evaluate):
    """EM for a 1-D Gaussian mixture, one variance per component, from the given start.

    Returns the sorted means and the posteriors of ``evaluate``.
    """
    span = np.ptp(values) or 1.0
    floor = VARIANCE_FLOOR * span**2
    variances = np.maximum(variances, floor)
    total = weights.sum()
    for _ in range(MAX_ITERATIONS):
        responsibility = _gmm_posteriors(values, means, variances, priors) * weights
        mass = responsibility.sum(axis=1) + 1e-12 * total  # an emptied component stays finite
        updated = responsibility @ values / mass
        variances = np.maximum(responsibility @ values**2 / mass - updated**2, floor)
        priors = mass / mass.sum()
        converged = np.max(np.abs(updated - means)) < TOLERANCE * span
        means = updated
        if converged:
            break
    order = np.argsort(means)
    means, variances, priors = means[order], variances[order], priors[order]
    return means, _gmm_posteriors(evaluate, means, variances, priors)


def cluster_intensities(
    image: np.ndarray, clusters: int = 8, clustering: str = "fcm", m: float = 2.0, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Cluster an image's intensities.

    Parameters
    ----------
    image : ndarray, shape (H, W)
    clusters : int
        Number of clusters K (≥ 2).
    clustering : str
        ``"fcm"``, ``"kmeans"`` or ``"gmm"``.
    m : float
        FCM fuzzifier.
    seed : int
        Seed of the pixel sample drawn when the image has more than ``MAX_VALUES`` distinct values.

    Returns
    -------
    centres : ndarray, shape (K,)
        Ascending.
    memberships : ndarray, shape (K, H, W)

    Notes
    -----
    All three clusterings start from :func:`optimal_partition` of the intensities, so the result
    is deterministic and, for k-means on 8-bit data, the global optimum.
    """
    if clustering not in CLUSTERINGS:
        raise ParameterError(f"cwd: clustering must be one of {CLUSTERINGS}, got {clustering!r}")
    if isinstance(clusters, bool) or not isinstance(clusters, (int, np.integer)) or clusters < 2:
        raise ParameterError(f"cwd: clusters must be an integer ≥ 2, got {clusters!r}")
    if clustering == "fcm" and not m > 1:
        raise ParameterError(f"cwd: the fuzzifier m must exceed 1, got {m!r}")
    pixels = np.asarray(image, dtype=np.float64).ravel()
    values, inverse, counts = np.unique(pixels, return_inverse=True, return_counts=True)
    if len(values) > MAX_VALUES:
        sample = np.random.default_rng(seed).choice(pixels, MAX_VALUES, replace=False)
        fit_values, fit_counts = np.unique(sample, return_counts=True)
    else:
        fit_values, fit_counts = values, counts
    weights = fit_counts.astype(np.float64)
    initial, variances, priors = _starting_partition(fit_values, weights, clusters)
    if clustering == "fcm":
        centres = fuzzy_c_means(fit_values, initial, m, weights)
        memberships = fcm_memberships(values, centres, m)
    elif clustering == "kmeans":
        centres = _kmeans(fit_values, weights, initial)
        memberships = _hard_memberships(values, centres)
    else:
        centres, memberships = _gmm(fit_values, weights, initial, variances, priors, values)
    return centres, memberships[:, inverse.ravel()].reshape((clusters,) + np.shape(image))


def _gaussian_levels(mask: np.ndarray, levels: int) -> list[np.ndarray]:
    """g_0 … g_levels: the mask and its REDUCEs, each level on its even-extended grid.

    The REDUCE here mirrors the borders (scipy's ``"mirror"``), not the fusion pyramids' ``es2``
    extension, which lets a constant sag near the corners: weights must stay 1 over a full mask.
    """
    level, pyramid = mask, []
    for _ in range(levels):
        even = extend_to_even(level)
        pyramid.append(even)
        blurred = ndimage.convolve1d(even, LOWPASS_TAPS, axis=0, mode="mirror")
        level = ndimage.convolve1d(blurred, LOWPASS_TAPS, axis=1, mode="mirror")[::2, ::2]
    return pyramid + [level]


def _combine(
    c_visible: np.ndarray, c_infrared: np.ndarray, weight: np.ndarray, combine: str, detail: bool
) -> np.ndarray:
    """One band of the mosaic: the region's coefficients weighted into the visible ones.

    ``detail`` is False for the low-pass base, which "select" takes from the infrared image (the
    weapon's brightness) rather than by magnitude.
    """
    if combine == "binary":
        weight = weight >= 0.5
    region = c_infrared
    if combine == "select" and detail:
        region = np.where(np.abs(c_infrared) >= np.abs(c_visible), c_infrared, c_visible)
    return weight * region + (1.0 - weight) * c_visible


def mosaic(
    visible: np.ndarray,
    infrared: np.ndarray,
    mask: np.ndarray,
    *,
    pyramid: str = "steerable",
    levels: int = 2,
    combine: str = "spline",
) -> np.ndarray:
    """Multiresolution mosaic: infrared where ``mask`` is set, visible elsewhere.

    Parameters
    ----------
    visible, infrared : ndarray, shape (H, W)
    mask : ndarray of bool, shape (H, W)
    pyramid : str
        ``"steerable"`` (pyrtools ``SteerablePyramidSpace``, order 3, with the padding of
        :mod:`.steerable`) or ``"laplacian"`` (:mod:`.pyramids`).
    levels : int
        Decomposition depth.
    combine : str
        How a band's coefficients are combined, with g_k the mask's Gaussian pyramid:
        ``"spline"`` (default; c_k = g_k·c_R + (1 − g_k)·c_V, Burt and Adelson's
        multiresolution spline), ``"binary"`` (g_k thresholded at ½: a hard cut at every scale),
        ``"select"`` (in the region, the larger-magnitude coefficient of the two in the detail
        bands and the infrared base: the visible texture inside the region survives).

    Returns
    -------
    ndarray of float64, shape (H, W)
    """
    if pyramid not in PYRAMIDS:
        raise ParameterError(f"cwd: pyramid must be one of {PYRAMIDS}, got {pyramid!r}")
    if combine not in COMBINATIONS:
        raise ParameterError(f"cwd: combine must be one of {COMBINATIONS}, got {combine!r}")
    check_levels(np.shape(visible), levels, "cwd")
    weight = np.asarray(mask, dtype=np.float64)
    if pyramid == "laplacian":
        p_visible, p_infrared = (
            decompose(image, levels, LAPLACIAN) for image in (visible, infrared)
        )
        g = _gaussian_levels(weight, levels)
        bands = [
            [_combine(v[0], r[0], g[k], combine, detail=True)]
            for k, (v, r) in enumerate(zip(p_visible.bands, p_infrared.bands))
        ]
        base = _combine(p_visible.base, p_infrared.base, g[levels], combine, detail=False)
        return reconstruct(Pyramid(bands, base, p_visible.shapes), LAPLACIAN)
    margin, rows, cols = pyramid_padding(np.shape(visible), levels, "spatial")
    padded = [
        np.pad(np.asarray(image, dtype=np.float64), (rows, cols), mode="symmetric")
        for image in (visible, infrared, weight)
    ]
    p_visible, p_infrared = (steerable_pyramid(image, levels, "spatial") for image in padded[:2])
    # Padded sides are multiples of 2^levels, so each REDUCE halves exactly and g_k matches the
    # bands of that size (the residual high-pass and level 0 share the full size).
    by_shape = {g.shape: g for g in _gaussian_levels(padded[2], levels)}
    p_visible.pyr_coeffs = {
        key: _combine(
            band,
            p_infrared.pyr_coeffs[key],
            by_shape[band.shape],
            combine,
            detail=key != "residual_lowpass",
        )
        for key, band in p_visible.pyr_coeffs.items()
    }
    height, width = np.shape(visible)
    return p_visible.recon_pyr()[margin : margin + height, margin : margin + width]


def locate_weapon(
    infrared: np.ndarray,
    *,
    clusters: int = 8,
    m: float = 2.0,
    threshold_membership: float = 0.1,
    clustering: str = "fcm",
    seed: int = 0,
    weapon: str = "hot",
) -> Detection:
    """Detect a concealed weapon in the infrared image, without the mosaic.

    The first step of :func:`detect_weapon`, whose parameters it takes; what the detection
    metrics score (the algorithm ``cwd_detection``) needs nothing more.

    Returns
    -------
    Detection
        With ``mosaic = None``.
    """
    infrared = np.asarray(infrared, dtype=np.float64)
    if weapon not in WEAPONS:
        raise ParameterError(f"cwd: weapon must be one of {WEAPONS}, got {weapon!r}")
    centres, memberships = cluster_intensities(infrared, clusters, clustering, m, seed)
    hot = weapon == "hot"
    weapon_cluster = len(centres) - 1 if hot else 0
    members = memberships[weapon_cluster] > threshold_membership
    if not members.any():  # a k-means cluster can end up empty; the threshold is its centre
        threshold = float(centres[weapon_cluster])
    else:
        threshold = float(infrared[members].mean())
    # ≥ rather than the thesis' >: a noiseless uniform weapon sits exactly at the threshold and
    # would vanish with >; on noisy data the two differ only in the pixels equal to the threshold
    mask = infrared >= threshold if hot else infrared <= threshold
    return Detection(mask, memberships, centres, weapon_cluster, threshold)


def detect_weapon(
    visible: np.ndarray,
    infrared: np.ndarray,
    *,
    clusters: int = 8,
    m: float = 2.0,
    threshold_membership: float = 0.1,
    clustering: str = "fcm",
    pyramid: str = "steerable",
    levels: int = 2,
    combine: str = "spline",
    seed: int = 0,
    weapon: str = "hot",
) -> Detection:
    """Detect a concealed weapon in the infrared image and mosaic it into the visible one.

    Parameters
    ----------
    visible, infrared : ndarray, shape (H, W)
        Registered grey images of one size (any size the pyramid depth allows).
    clusters : int
        Number of intensity clusters K.
    m : float
        FCM fuzzifier.
    threshold_membership : float
        Pixels whose membership in the weapon class exceeds this set the threshold.
    clustering : str
        ``"fcm"``, ``"kmeans"`` or ``"gmm"``.
    pyramid : str
        ``"steerable"`` or ``"laplacian"`` for the mosaic.
    levels : int
        Mosaic pyramid depth (2–4 in the thesis).
    combine : str
        ``"spline"``, ``"binary"`` or ``"select"``: how the mosaic combines a band's coefficients
        (:func:`mosaic`).
    seed : int
        Seed of the pixel sample for images with very many distinct values.
    weapon : str
        ``"hot"``: the weapon is the warmest class (highest centre); ``"cold"``: the coldest.

    Returns
    -------
    Detection
    """
    visible = np.asarray(visible, dtype=np.float64)
    infrared = np.asarray(infrared, dtype=np.float64)
    if visible.ndim != 2 or visible.shape != infrared.shape:
        raise InputError(
            f"cwd: needs two grey images of one size, got {visible.shape} and {infrared.shape}"
        )
    detection = locate_weapon(
        infrared,
        clusters=clusters,
        m=m,
        threshold_membership=threshold_membership,
        clustering=clustering,
        seed=seed,
        weapon=weapon,
    )
    blended = mosaic(
        visible, infrared, detection.mask, pyramid=pyramid, levels=levels, combine=combine
    )
    return replace(detection, mosaic=blended)


def accuracy_reliability(truth: np.ndarray, detected: np.ndarray) -> tuple[float, float]:
    """Detection accuracy |A∩B|/|A| and reliability |A∩B|/|B| (thesis ch. 4).

    Parameters
    ----------
    truth : ndarray of bool
        Ground-truth mask A.
    detected : ndarray of bool
        Detection B, same shape.

    Returns
    -------
    accuracy, reliability : float
        In [0, 1]; 1 − reliability is the false-alarm fraction. An empty A gives accuracy 1
        (nothing to find, nothing missed); an empty B gives reliability 1 (no false alarm
        raised). Both empty: (1, 1).
    """
    truth, detected = np.asarray(truth, dtype=bool), np.asarray(detected, dtype=bool)
    if truth.shape != detected.shape:
        raise InputError(f"cwd: masks of different shapes {truth.shape} and {detected.shape}")
    both = np.count_nonzero(truth & detected)
    found, raised = np.count_nonzero(truth), np.count_nonzero(detected)
    return (float(both / found) if found else 1.0, float(both / raised) if raised else 1.0)
