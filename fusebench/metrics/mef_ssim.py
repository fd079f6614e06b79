"""MEF-SSIM (Ma, Zeng, Wang 2015), the multi-exposure fusion metric ``mef_ssim``.

Per 11×11 patch a desired patch is built from the exposure stack (the largest signal strength, a
structure weighted by a consistency-adapted power of each exposure's strength), compared with the
fused patch by SSIM's structure term; three dyadic scales are combined as a weighted geometric
mean. The sources' desired-patch terms go through the feature cache, so a sample's exposures are
processed once however many fused images are scored. ``mefb`` reproduces MEFB's
``metricsMEF_SSIM.m`` (the authors' ``mef_ssim.m`` behind MEFB's wrapper).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..color import is_colour
from ..registry import register_metric
from .common import row_blocks
from .features import FeatureCache
from .matlab import matlab_rgb2gray_uint8
from .mefb import MEFB_2021
from .windows import WINDOW_SIZE, box_sums, flat_windows, gaussian_filter

MA_2015 = (
    "K. Ma, K. Zeng, Z. Wang, Perceptual quality assessment for multi-exposure image "
    "fusion, IEEE Trans. Image Processing 24(11), 3345–3356, 2015"
)


# --- MEF-SSIM (mef_ssim) -------------------------------------------------------------------------

MEF_SSIM_K = 0.03
MEF_SSIM_STRENGTH_OFFSET = 0.001  # added to every patch's signal strength (the authors' code)
MEF_SSIM_MAX_EXPONENT = 10.0
MEF_SSIM_SCALE_WEIGHTS = np.array([0.0448, 0.2856, 0.3001]) / (0.0448 + 0.2856 + 0.3001)
MATLAB_EPS = float(np.finfo(np.float64).eps)


@dataclass(frozen=True)
class DesiredPatches:
    """The exposure stack's desired patch at every 11×11 window of one scale.

    In the form the SSIM terms need: r = scale · Σ_k a_k (x_k − μ_k) over the window (μ_k the box
    mean).

    Attributes
    ----------
    coefficients : ndarray, shape (K, H', W')
        scale · a_k, a_k = w_k / c_k (structure weight over signal strength).
        Zero where the weighted structure vanishes (its norm is 0: r stays 0).
    local_means : ndarray, shape (K, H', W')
        G[x_k], the Gaussian-window means of each exposure.
    variance : ndarray, shape (H', W')
        σ_r², the Gaussian-window variance of r.
    """

    coefficients: np.ndarray
    local_means: np.ndarray
    variance: np.ndarray


def desired_patches(stack: tuple[np.ndarray, ...]) -> DesiredPatches:
    """Ma et al.'s desired patch of an exposure stack at one scale (sources only: cacheable).

    Per window: strength c_k = ‖x_k − μ_k‖ + 0.001; consistency R = ‖Σ_k (x_k − μ_k)‖ /
    Σ_k ‖x_k − μ_k‖ (each with eps added, kept in (0, 1)); exponent p = min(tan(πR/2), 10);
    weights w_k ∝ (c_k/11)^p + eps; structure s = Σ_k w_k (x_k − μ_k)/c_k rescaled to norm
    max_k c_k. The norms are those of the mean-free window, Σ (x − μ)² = box sum of x² −
    121 μ² (exactly 0 on flat windows, which MATLAB's direct sums leave at round-off: there r
    is constant and only the constant SSIM term remains either way).
    """
    area = WINDOW_SIZE * WINDOW_SIZE
    box_means = [box_sums(x, WINDOW_SIZE) / area for x in stack]
    flat = [flat_windows(x, WINDOW_SIZE) for x in stack]

    def centred_product(k: int, j: int) -> np.ndarray:
        """Σ over the window of (x_k − μ_k)(x_j − μ_j)."""
        value = box_sums(stack[k] * stack[j], WINDOW_SIZE) - area * box_means[k] * box_means[j]
        return np.where(flat[k] | flat[j], 0.0, value)

    count = len(stack)
    products = {(k, j): centred_product(k, j) for k in range(count) for j in range(k, count)}
    norms = [np.sqrt(np.maximum(products[k, k], 0.0)) for k in range(count)]
    strengths = [norm + MEF_SSIM_STRENGTH_OFFSET for norm in norms]
    sum_norm = np.sqrt(
        np.maximum(sum(products[k, j] * (1 if k == j else 2) for (k, j) in products), 0.0)
    )
    consistency = (sum_norm + MATLAB_EPS) / (sum(norms) + MATLAB_EPS)
    consistency = np.clip(consistency, MATLAB_EPS, 1 - MATLAB_EPS)  # the code's R>1, R<0 fixes
    exponent = np.minimum(np.tan(math.pi / 2 * consistency), MEF_SSIM_MAX_EXPONENT)
    weights = [(strength / WINDOW_SIZE) ** exponent + MATLAB_EPS for strength in strengths]
    normaliser = sum(weights)
    coefficients = [weight / normaliser / strength for weight, strength in zip(weights, strengths)]
    structure_norm = np.sqrt(
        np.maximum(
            sum(
                coefficients[k] * coefficients[j] * products[k, j] * (1 if k == j else 2)
                for (k, j) in products
            ),
            0.0,
        )
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        rescale = np.where(structure_norm > 0, np.maximum.reduce(strengths) / structure_norm, 0.0)
    coefficients = np.stack([c * rescale for c in coefficients])

    local_means = np.stack([gaussian_filter(x) for x in stack])
    variance = sum(
        coefficients[k]
        * coefficients[j]
        * (1 if k == j else 2)
        * (gaussian_filter(stack[k] * stack[j]) - local_means[k] * local_means[j])
        for (k, j) in products
    )
    flat_all = np.logical_and.reduce(flat)
    variance = np.where(flat_all, 0.0, np.maximum(variance, 0.0))
    return DesiredPatches(coefficients, local_means, variance)


def _downsample(image: np.ndarray) -> np.ndarray:
    """``imfilter(I, ones(2)/4, 'symmetric', 'same')`` sampled at (1:2:end, 1:2:end)."""
    rows, cols = image.shape
    if rows % 2 or cols % 2:  # the mirrored last row or column completes the last 2×2 tiles
        image = np.pad(image, ((0, rows % 2), (0, cols % 2)), mode="symmetric")
    pairs = image[0::2] + image[1::2]
    return (pairs[:, 0::2] + pairs[:, 1::2]) / 4


def mef_ssim_scales(
    stack: tuple[np.ndarray, ...], levels: int
) -> tuple[tuple[np.ndarray, ...], ...]:
    """The exposure stack at each of ``levels`` dyadic scales (2×2 mean, then every other)."""
    scales = [tuple(np.asarray(x, dtype=np.float64) for x in stack)]
    for _ in range(levels - 1):
        scales.append(tuple(_downsample(x) for x in scales[-1]))
    return tuple(scales)


def mef_ssim_score(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    features: FeatureCache,
    *,
    data_range: float = 255.0,
) -> float:
    """MEF-SSIM: Π_l Q_l^β_l over three scales.

    Q_l is the mean of (2σ_rf + C)/(σ_r² + σ_f² + C), C = (0.03·L)², β = (0.0448, 0.2856, 0.3001)/Σ.
    """
    stack = tuple(sources)
    levels = len(MEF_SSIM_SCALE_WEIGHTS)
    scaled_stacks = features.get("mef_ssim_scales", lambda s: mef_ssim_scales(s, levels), stack)
    stability = (MEF_SSIM_K * data_range) ** 2
    image = np.asarray(fused, dtype=np.float64)
    total = 1.0
    for level, weight in enumerate(MEF_SSIM_SCALE_WEIGHTS):
        if level:
            image = _downsample(image)
        desired = features.get("mef_ssim_desired", desired_patches, scaled_stacks[level])
        fused_mean = gaussian_filter(image)
        fused_square = gaussian_filter(image * image)
        products = [gaussian_filter(x * image) for x in scaled_stacks[level]]
        quality_sum = 0.0
        for rows in row_blocks(fused_mean.shape):
            mean = fused_mean[rows]
            fused_variance = fused_square[rows] - mean * mean
            covariance = sum(
                coefficient[rows] * (product[rows] - local_mean[rows] * mean)
                for coefficient, local_mean, product in zip(
                    desired.coefficients, desired.local_means, products
                )
            )
            quality = (2 * covariance + stability) / (
                desired.variance[rows] + fused_variance + stability
            )
            quality_sum += float(np.sum(quality))
        total *= (quality_sum / fused_mean.size) ** weight
    return total


@register_metric(
    "mef_ssim",
    kind="blind",
    direction="higher",
    range=(0.0, 1.0),
    citation=MA_2015,
    summary="Ma–Zeng–Wang MEF-SSIM: SSIM structure against the exposure stack's "
    "desired patch, three scales",
)
def mef_ssim(
    fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache, data_range: float
) -> float:
    """MEF-SSIM of a multi-exposure fusion (higher is better, at most 1).

    For every 11×11 window of each scale the exposure stack (all sources at once) defines a
    desired patch (:func:`desired_patches`); the fused image is compared with it by SSIM with
    the Gaussian window (σ = 1.5) and C = (0.03·L)²; the three scales' means combine as
    Π Q_l^β_l. As the authors' ``mef_ms_ssim.m`` on grey images.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
        The whole exposure stack.
    features : FeatureCache
        The stack's scales and desired-patch terms are cached here.
    data_range : float
        L, 255 for 8-bit images.

    Returns
    -------
    float

    References
    ----------
    K. Ma, K. Zeng, Z. Wang, IEEE Trans. Image Processing 24(11), 3345–3356, 2015.
    """
    return mef_ssim_score(fused, sources, features, data_range=data_range)


@register_metric(
    "mef_ssim",
    variant="mefb",
    colour=True,
    citation=MEFB_2021,
    summary="MEFB's metricsMEF_SSIM.m: sources and fused image through rgb2gray of "
    "uint8 data (rounded to integers), L = 255",
)
def mef_ssim_mefb(
    fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache
) -> float:
    """MEF-SSIM as MEFB's wrapper: colour images through MATLAB's ``rgb2gray`` on uint8 data.

    Every colour image is so rounded to integer grey levels (grey images stay as they are), then
    ``mef_ms_ssim`` scores them.
    """

    def grey(image: np.ndarray) -> np.ndarray:
        if not is_colour(image):  # as it is: a view would hash it for nothing
            return image
        return features.view("matlab_rgb2gray_uint8", matlab_rgb2gray_uint8, image)

    return mef_ssim_score(grey(fused), [grey(source) for source in sources], features)
