"""Statistics of the fused image alone: en, sd, sf, ag, ei (kind ``"fused"``).

Each metric's default is its paper's formula; the variants reproduce the circulating copies:

- ``vifb``: the VIFB benchmark's MATLAB ``metrics*.m``, single-channel functions (score colour
  images with ``colour="per-channel"``, as VIFB's wrappers loop over the channels), except
  ``sf:vifb``, whose wrapper treats a colour image as one (H, 3W) image and so handles colour
  itself.
- ``mefb``: the MEFB benchmark's copies, the same single-channel functions as VIFB's (its
  ``metricsSpatial_frequency.m`` loops over the channels). MEFB's wrappers score only the first
  channel of a colour fused image of *grey* sources (its average gradient the ``rgb2gray`` of
  it); every MEFB pair is colour, and that branch is not reproduced.
- ``cddfuse``: MMIF-CDDFuse's ``utils/Evaluator.py``, which reads images as float32
  (``image_read_cv2``) and so computes in single precision; the variants do the same.

The VIFB/MEFB variants assume 8-bit grey levels (256 levels, whatever ``data_range`` is), as
their code does.

Stacked registrations apply bottom-up, so a name's default registration (``kind=...``) sits
directly above its function and the variants sharing that function above it.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..registry import register_metric
from .copies import (
    CDDFUSE_2023,
    MEFB_2021,
    VIFB_2020,
    evaluator_array,
    grey_levels,
    level_histogram,
)
from .gradient import sobel_magnitude
from .information import HISTOGRAM_BINS, entropy, histogram

# --- en ------------------------------------------------------------------------------------------


@register_metric(
    "en",
    kind="fused",
    direction="higher",
    range=(0.0, math.log2(HISTOGRAM_BINS)),
    citation="J. W. Roberts, J. van Aardt, F. Ahmed, Assessment of image fusion procedures using "
    "entropy, image quality, and multispectral classification, J. Appl. Remote Sens. "
    "2(1), 023522, 2008",
    summary="Shannon entropy (bits) of the fused image's 256-bin grey-level histogram over [0, L]",
)
def en(fused: np.ndarray, data_range: float) -> float:
    """Entropy −Σ p_l log2 p_l of the fused image's grey-level histogram.

    Parameters
    ----------
    fused : ndarray
    data_range : float
        L; 256 equal bins span ``[0, L]`` (:func:`fusebench.metrics.information.bin_indices`).

    Returns
    -------
    float
        In [0, 8] bits; 0 for a constant image, 8 for a uniform histogram.

    Examples
    --------
    >>> en(np.array([[0.0, 255.0]]), data_range=255)
    1.0
    """
    return entropy(histogram(fused, data_range))


@register_metric(
    "en",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsEntropy.m: histogram of floor(v) (unit bins, 8-bit "
    "levels whatever L is)",
)
@register_metric(
    "en",
    variant="mefb",
    citation=MEFB_2021,
    summary="MEFB's metricsEntropy.m: as VIFB's, histogram of floor(v)",
)
def en_vifb(fused: np.ndarray) -> float:
    """Entropy of the histogram of ``floor(v)``, v in 0…255 (VIFB's and MEFB's copy).

    The same as :func:`en` with L = 255 for integer images; a non-integer value falls in the
    bin of its integer part rather than in one of 256 bins of width 255/256.
    """
    return entropy(level_histogram(grey_levels(fused, "floor")))


@register_metric(
    "en",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's EN: histogram of round(v) (half to even), 8-bit",
)
def en_cddfuse(fused: np.ndarray) -> float:
    """Entropy of the histogram of ``round(v)`` (NumPy rounding, half to even), v in 0…255."""
    return entropy(level_histogram(grey_levels(fused, "half-even")))


# --- sd ------------------------------------------------------------------------------------------

RAO_1997 = (
    "Y.-J. Rao, In-fibre Bragg grating sensors, Measurement Science and Technology 8(4), "
    "355–375, 1997 (cited by VIFB/MEFB for SD)"
)


@register_metric(
    "sd",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsVariance.m ('Variance'): the population SD itself, as "
    "the default (round-off only)",
)
@register_metric(
    "sd",
    variant="mefb",
    citation=MEFB_2021,
    summary="MEFB's metricsSD.m: the population SD, as the default",
)
@register_metric(
    "sd",
    kind="fused",
    direction="higher",
    range=(0.0, math.inf),
    citation=RAO_1997,
    summary="Standard deviation √(mean (F − μ)²) of the fused image (population SD)",
)
def sd(fused: np.ndarray) -> float:
    """Standard deviation √(1/(MN) Σ (F − μ)²) of the fused image.

    VIFB's "Variance" is this standard deviation (its code takes the square root), not σ².

    Parameters
    ----------
    fused : ndarray

    Returns
    -------
    float
        ≥ 0, in grey levels; 0 for a constant image.

    Examples
    --------
    >>> sd(np.array([[0.0, 2.0]]))
    1.0
    """
    return float(np.std(np.asarray(fused, dtype=np.float64)))


@register_metric(
    "sd",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's SD: np.std in single precision (float32 images)",
)
def sd_cddfuse(fused: np.ndarray) -> float:
    """Population standard deviation computed in float32, as the evaluator's ``np.std``."""
    return float(np.std(evaluator_array(fused)))


# --- sf ------------------------------------------------------------------------------------------


def _squared_differences(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F(i, j) − F(i, j−1))² along rows and (F(i, j) − F(i−1, j))² down columns."""
    along_rows = np.diff(image, axis=1)
    down_columns = np.diff(image, axis=0)
    return np.square(along_rows, out=along_rows), np.square(down_columns, out=down_columns)


@register_metric(
    "sf",
    variant="mefb",
    citation=MEFB_2021,
    summary="MEFB's metricsSpatial_frequency.m: the default, per channel",
)
@register_metric(
    "sf",
    kind="fused",
    direction="higher",
    range=(0.0, math.inf),
    citation="A. M. Eskicioglu, P. S. Fisher, Image quality measures and their performance, "
    "IEEE Trans. Commun. 43(12), 2959–2965, 1995",
    summary="Spatial frequency √(RF² + CF²), the row and column differences' squares summed "
    "over the image and divided by MN",
)
def sf(fused: np.ndarray) -> float:
    """Spatial frequency √(RF² + CF²) (Eskicioglu & Fisher 1995).

    RF² = 1/(MN) Σ_i Σ_{j≥2} (F(i, j) − F(i, j−1))² and CF² = 1/(MN) Σ_{i≥2} Σ_j (F(i, j) −
    F(i−1, j))²: both sums are divided by the pixel count MN, not by the number of differences.

    Parameters
    ----------
    fused : ndarray, shape (M, N)

    Returns
    -------
    float
        ≥ 0, in grey levels; 0 for a constant image.

    Examples
    --------
    >>> sf(np.array([[0.0, 2.0], [0.0, 2.0]]))  # RF² = 8/4, CF² = 0
    1.4142135623730951
    """
    fused = np.asarray(fused, dtype=np.float64)
    along_rows, down_columns = _squared_differences(fused)
    return math.sqrt((along_rows.sum() + down_columns.sum()) / fused.size)


@register_metric(
    "sf",
    variant="vifb",
    colour=True,
    citation=VIFB_2020,
    summary="VIFB's metricsSpatial_frequency.m: a colour image is taken as one "
    "M × 3N image, its channels side by side (MATLAB's 2-D indexing of a "
    "3-D array)",
)
def sf_vifb(fused: np.ndarray) -> float:
    """Spatial frequency of a colour image's channels laid side by side (VIFB's copy).

    VIFB's code reads ``[m, n] = size(fused)`` of an M × N × 3 array, which gives n = 3N, and
    indexes ``fused(i, j)`` up to j = 3N: MATLAB then addresses the M × 3N matrix [R G B]. The
    row differences thus include the two seams between channels, and both sums are divided by
    3MN. A grey image scores as :func:`sf`.

    Parameters
    ----------
    fused : ndarray, shape (M, N) or (M, N, 3)
    """
    fused = np.asarray(fused, dtype=np.float64)
    if fused.ndim == 3:
        fused = np.concatenate([fused[..., k] for k in range(fused.shape[2])], axis=1)
    return sf(fused)


@register_metric(
    "sf",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's SF: each sum divided by its number of "
    "differences, M(N−1) and (M−1)N, in float32",
)
def sf_cddfuse(fused: np.ndarray) -> float:
    """√(mean of the squared row differences + mean of the squared column differences), float32."""
    along_rows, down_columns = _squared_differences(evaluator_array(fused))
    return float(np.sqrt(np.mean(along_rows) + np.mean(down_columns)))


# --- ag ------------------------------------------------------------------------------------------


def central_gradient_strength(image: np.ndarray) -> np.ndarray:
    """√((g_x² + g_y²)/2) with MATLAB's ``gradient``: central differences, one-sided at borders.

    Computed in the image's own floating type (float32 for the CDDFuse evaluator's images).
    """
    g_y, g_x = np.gradient(image)
    strength = g_x * g_x
    strength += g_y * g_y
    strength /= 2
    return np.sqrt(strength, out=strength)


@register_metric(
    "ag",
    kind="fused",
    direction="higher",
    range=(0.0, math.inf),
    citation="G. Cui, H. Feng, Z. Xu, Q. Li, Y. Chen, Detail preserved fusion of visible and "
    "infrared images using regional saliency extraction and multi-scale image "
    "decomposition, Optics Communications 341, 199–209, 2015",
    summary="Average gradient: mean of √((ΔxF² + ΔyF²)/2) over the (M−1)(N−1) pixels with "
    "forward differences",
)
def ag(fused: np.ndarray) -> float:
    """Average gradient 1/((M−1)(N−1)) Σ √((ΔxF² + ΔyF²)/2), forward differences (Cui 2015).

    ΔxF = F(i, j+1) − F(i, j) and ΔyF = F(i+1, j) − F(i, j) at the (M−1)(N−1) pixels having both.

    Parameters
    ----------
    fused : ndarray, shape (M, N), M, N ≥ 2

    Returns
    -------
    float
        ≥ 0, in grey levels per pixel; 0 for a constant image.

    Examples
    --------
    >>> ag(np.array([[0.0, 2.0], [0.0, 2.0]]))  # one pixel: √((4 + 0)/2)
    1.4142135623730951
    """
    fused = np.asarray(fused, dtype=np.float64)
    if min(fused.shape) < 2:
        raise InputError(f"the average gradient needs at least 2×2 pixels, got {fused.shape}")
    corner = fused[:-1, :-1]
    # √((across² + down²)/2), in place
    strength = np.subtract(fused[:-1, 1:], corner)
    strength *= strength
    down = np.subtract(fused[1:, :-1], corner)
    down *= down
    strength += down
    strength /= 2
    return float(np.mean(np.sqrt(strength, out=strength)))


@register_metric(
    "ag",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsAvg_gradient.m: MATLAB gradient (central differences, "
    "one-sided at the border) at all MN pixels, the sum divided by "
    "(M−1)(N−1)",
)
@register_metric(
    "ag", variant="mefb", citation=MEFB_2021, summary="MEFB's metricsAvg_gradient.m: as VIFB's"
)
def ag_vifb(fused: np.ndarray) -> float:
    """Σ over all MN pixels of MATLAB-``gradient`` strengths, divided by (M−1)(N−1)."""
    fused = np.asarray(fused, dtype=np.float64)
    rows, cols = fused.shape
    return float(central_gradient_strength(fused).sum() / ((rows - 1) * (cols - 1)))


@register_metric(
    "ag",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse evaluator's AG: central-difference strengths (as VIFB's) "
    "averaged over the MN pixels, in float32",
)
def ag_cddfuse(fused: np.ndarray) -> float:
    """Mean over the MN pixels of the central-difference strengths, float32."""
    return float(np.mean(central_gradient_strength(evaluator_array(fused))))


# --- ei ------------------------------------------------------------------------------------------


@register_metric(
    "ei",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsEdge_intensity.m (imfilter 'replicate'): the default",
)
@register_metric(
    "ei", variant="mefb", citation=MEFB_2021, summary="MEFB's metricsEdge_intensity.m: the default"
)
@register_metric(
    "ei",
    kind="fused",
    direction="higher",
    range=(0.0, math.inf),
    citation="B. Rajalingam, R. Priya, Hybrid multimodality medical image fusion technique for "
    "feature enhancement in medical diagnosis, Int. J. Eng. Sci. Invention, 2018",
    summary="Edge intensity: mean Sobel gradient magnitude √(s_x² + s_y²), the border pixel "
    "repeated",
)
def ei(fused: np.ndarray) -> float:
    """Edge intensity: the mean over all pixels of the 3×3 Sobel magnitude √(s_x² + s_y²).

    The image is extended by repeating its border pixel (for a 3×3 kernel MATLAB's
    'replicate' and 'symmetric' borders coincide): the ``"mirror"`` Sobel scheme of
    :mod:`.gradient`, its magnitude alone (the fused image's gradients are not worth caching:
    the orientation ``qabf`` would share costs more than the magnitude).

    Parameters
    ----------
    fused : ndarray, shape (M, N)

    Returns
    -------
    float
        ≥ 0; 0 for a constant image (the repeated border adds no edge).
    """
    return float(np.mean(sobel_magnitude(fused, "mirror")))
