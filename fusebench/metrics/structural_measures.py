"""Structure and edge metrics: ``qsf`` and ``qm`` (``qc`` and ``qy`` are in :mod:`.ssim_measures`).

``qsf`` (Zheng et al. 2007)
    Ratio of spatial-frequency error: the fused image's four-direction spatial frequency against
    a reference built from the sources' largest gradient in every direction.
``qm`` (Wang & Liu 2008)
    Multiscale edge preservation: Haar-wavelet detail coefficients of the fused image against
    the sources', weighted by the sources' detail energy, over two levels.

Variants reproduce Liu's toolbox (``liu2012``: ``metricZheng.m``, ``metricPWW.m``). Both take any
number of sources (the largest gradient, the summed weights).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..registry import register_metric
from .features import FeatureCache
from .gradient import LIU_2012_TPAMI

ZHENG_2007 = (
    "Y. Zheng, E. A. Essock, B. C. Hansen, A. M. Haun, A new metric based on extended "
    "spatial frequency and its application to DWT based fusion algorithms, "
    "Information Fusion 8(2), 177–192, 2007"
)
WANG_LIU_2008 = (
    "P.-W. Wang, B. Liu, A novel image fusion metric based on multi-scale "
    "analysis, Proc. 9th Int. Conf. Signal Processing (ICSP), 965–968, 2008"
)

DIAGONAL_WEIGHT = math.sqrt(2) / 2  # Zheng's w_d = 1/√2 for the diagonal neighbours
QM_LEVELS = (2 / 3, 1 / 3)  # metricPWW.m's α_1, α_2 of the two Haar levels


# --- qsf -----------------------------------------------------------------------------------------


def directional_differences(image: np.ndarray) -> tuple[np.ndarray, ...]:
    """First differences to the left, upper, upper-left and upper-right neighbour.

    Returns
    -------
    tuple of ndarray
        F(i, j) − F(i, j−1), F(i, j) − F(i−1, j), F(i, j) − F(i−1, j−1), F(i, j) − F(i−1, j+1),
        over the pixels that have that neighbour.
    """
    image = np.asarray(image, dtype=np.float64)
    return (
        image[:, 1:] - image[:, :-1],
        image[1:] - image[:-1],
        image[1:, 1:] - image[:-1, :-1],
        image[1:, :-1] - image[:-1, 1:],
    )


_DIRECTION_WEIGHTS = (1.0, 1.0, DIAGONAL_WEIGHT, DIAGONAL_WEIGHT)


def extended_spatial_frequency(image: np.ndarray) -> float:
    """Zheng's SF = √(RF² + CF² + MDF² + SDF²), diagonals weighted by w_d = 1/√2.

    Each term is Σ (difference)² / (M N) over the pixels with that neighbour (the diagonal ones
    times w_d); M N is the image's size in every direction.
    """
    size = np.asarray(image).size
    return math.sqrt(
        sum(
            weight * float(np.vdot(diff, diff)) / size
            for weight, diff in zip(_DIRECTION_WEIGHTS, directional_differences(image))
        )
    )


def reference_spatial_frequency(sources: Sequence[np.ndarray]) -> float:
    """SF_R: the same sums over the largest absolute source difference in every direction."""
    size = np.asarray(sources[0]).size
    total = 0.0
    for weight, *diffs in zip(_DIRECTION_WEIGHTS, *map(directional_differences, sources)):
        largest = np.maximum.reduce([np.abs(diff) for diff in diffs])
        total += weight * float(np.vdot(largest, largest)) / size
    return math.sqrt(total)


@register_metric(
    "qsf",
    kind="blind",
    direction="zero",
    range=(-1.0, math.inf),
    citation=ZHENG_2007,
    summary="ratio of spatial-frequency error (SF_F − SF_R)/SF_R, four directions",
)
def qsf(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Zheng's ratio of spatial-frequency error rSFe = (SF_F − SF_R) / SF_R.

    SF_F is :func:`extended_spatial_frequency` of the fused image; SF_R the same sums taken over
    the reference gradients Grad_D(R) = max_X |Grad_D(X)| of the sources in each of the four
    directions D (:func:`reference_spatial_frequency`). Liu's toolbox ``metricZheng.m``
    computes exactly this (``liu2012`` is this function).

    The ideal value is 0: rSFe > 0 means over-fused (more activity than the sources hold),
    rSFe < 0 under-fused; so its ``direction`` is ``"zero"``: tables mark and rank the value of
    least magnitude best.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
        One or more.
    features : FeatureCache
        Keeps SF_R per sample (``"qsf_reference"``).

    Returns
    -------
    float
        ≥ −1; NaN when every source is constant (SF_R = 0), as the toolbox.

    Examples
    --------
    >>> import numpy as np
    >>> from fusebench.metrics.features import FeatureCache
    >>> image = np.add.outer(np.arange(8.0), np.arange(8.0) ** 2)
    >>> qsf(image, [image, np.zeros((8, 8))], FeatureCache())
    0.0
    """
    reference = features.get("qsf_reference", reference_spatial_frequency, tuple(sources))
    if reference == 0:
        return math.nan
    return (extended_spatial_frequency(fused) - reference) / reference


register_metric(
    "qsf",
    variant="liu2012",
    citation=f"{ZHENG_2007}; {LIU_2012_TPAMI}",
    summary="Liu's metricZheng.m: the same computation (agrees to round-off)",
)(qsf)


# --- qm ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HaarDetails:
    """The three detail bands of one level of a Haar wavelet decomposition (orthonormal)."""

    horizontal: np.ndarray
    vertical: np.ndarray
    diagonal: np.ndarray

    @property
    def bands(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The horizontal, vertical and diagonal bands, in that order."""
        return self.horizontal, self.vertical, self.diagonal


def haar_details(image: np.ndarray, levels: int = len(QM_LEVELS)) -> list[HaarDetails]:
    """Haar detail bands of ``levels`` levels, as Simoncelli's ``buildWpyr(im, N, 'haar')``.

    Each level splits the 2×2 blocks [[a, b], [c, d]] of the current approximation into
    (a + b + c + d)/2 (the next approximation) and the details (a − b + c − d)/2,
    (a + b − c − d)/2 and (a − b − c + d)/2. An odd last row or column is dropped, as
    ``buildWpyr``'s subsampling (from the second sample, step 2) does. The details' signs follow
    one convention for every image; the metric only sees differences and squares.

    Returns
    -------
    list of HaarDetails
        Finest level first.
    """
    approximation = np.asarray(image, dtype=np.float64)
    details = []
    for _ in range(levels):
        rows, cols = (size - size % 2 for size in approximation.shape)
        if rows == 0 or cols == 0:
            raise InputError(
                f"a {image.shape[0]}×{image.shape[1]} image has no {levels}-level "
                "Haar decomposition"
            )
        blocks = approximation[:rows, :cols].reshape(rows // 2, 2, cols // 2, 2)
        a, b = blocks[:, 0, :, 0], blocks[:, 0, :, 1]
        c, d = blocks[:, 1, :, 0], blocks[:, 1, :, 1]
        top, bottom, left, right = a + b, c + d, a + c, b + d
        details.append(HaarDetails((left - right) / 2, (top - bottom) / 2, (a - b - c + d) / 2))
        approximation = (top + bottom) / 2
    return details


def _edge_preservation(source: HaarDetails, fused: HaarDetails) -> np.ndarray:
    """EP = Σ_bands exp(−|band_X − band_F|), in (0, 3]."""
    total = None
    for source_band, fused_band in zip(source.bands, fused.bands):
        term = np.subtract(source_band, fused_band)
        np.abs(term, out=term)
        np.negative(term, out=term)
        np.exp(term, out=term)
        total = term if total is None else np.add(total, term, out=total)
    return total


def _detail_energy(details: HaarDetails) -> np.ndarray:
    """W = H² + V² + D²."""
    return sum(band * band for band in details.bands)


def _detail_energies(features: FeatureCache, image: np.ndarray) -> list[np.ndarray]:
    """W of every Haar level of an image, cached (a source's, per sample)."""

    def energies(image: np.ndarray) -> list[np.ndarray]:
        return [
            _detail_energy(level) for level in features.get("haar_details", haar_details, image)
        ]

    return features.get("haar_detail_energies", energies, image)


@register_metric(
    "qm",
    kind="blind",
    direction="higher",
    range=(0.0, 3.0),
    citation=WANG_LIU_2008,
    summary="two-level Haar edge preservation weighted by the sources' detail energy",
)
def qm(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Wang & Liu's multiscale edge-preservation metric Q_M (Liu's toolbox ``metricPWW.m``).

    Per Haar level s (:func:`haar_details`) and source X: EP_s^X = Σ_{band ∈ H, V, D}
    exp(−|band_X − band_F|) and W_s^X = H_X² + V_X² + D_X²;
    Q_s = Σ_X Σ EP_s^X W_s^X / Σ_X Σ W_s^X; Q_M = Q_1^{2/3} Q_2^{1/3}. ``liu2012`` is this
    function. Guard (the toolbox gives NaN): where every source's detail energy is zero at a
    level, Q_s is the unweighted mean of EP over sources and positions.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
        One or more, at least 4×4.
    features : FeatureCache
        Keeps every image's Haar details (``"haar_details"``) and the sources' detail energies.

    Returns
    -------
    float
        In (0, 3]; 3 when the fused image's details equal those of every source.
    """
    fused_details = features.get("haar_details", haar_details, fused)
    source_details = [features.get("haar_details", haar_details, source) for source in sources]
    source_energies = [_detail_energies(features, source) for source in sources]
    value = 1.0
    for level, exponent in enumerate(QM_LEVELS):
        preserved = weights = 0.0
        mean_preservation = 0.0
        for details, energies in zip(source_details, source_energies):
            preservation = _edge_preservation(details[level], fused_details[level])
            energy = energies[level]
            preserved += float(np.vdot(preservation, energy))
            weights += float(energy.sum())
            mean_preservation += float(preservation.mean()) / len(sources)
        value *= (preserved / weights if weights > 0 else mean_preservation) ** exponent
    return value


register_metric(
    "qm",
    variant="liu2012",
    citation=f"{WANG_LIU_2008}; {LIU_2012_TPAMI}",
    summary="Liu's metricPWW.m (buildWpyr 'haar', 2 levels): the same computation; "
    "NaN where fusebench guards constant sources",
)(qm)
