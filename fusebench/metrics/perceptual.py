"""Human-perception-inspired fusion metrics: ``qcb``, ``qcv`` and ``vif``.

``mef_ssim`` is in :mod:`.mef_ssim`.

- ``qcb`` (Chen–Blum 2009): the sources and the fused image pass a contrast sensitivity function
  (CSF), then Peli's band-limited local contrast and a masking non-linearity; per pixel the
  fused image keeps a fraction min/max of each source's masked contrast, the sources weighted by
  their share of the squared masked contrast; Q is the mean over pixels.
- ``qcv`` (Chen–Varshney 2007, lower is better): per 16×16 block, the CSF-filtered mean square
  difference between each source and the fused image, weighted by the source's edge saliency
  Σ g^α in that block.
- ``vif`` (Han, Cai, Cao, Xu 2013): Sheikh and Bovik's visual information fidelity of the fused
  image against each source on four Gaussian scales; per pixel and scale the source with the
  smaller gain g counts; each scale's ratio of information kept to information available is
  weighted (1, 0, 0.15, 1)/2.15. Variant ``cddfuse`` is a different measure under this name: the
  sum over the sources of pixel-domain VIF-P of the fused image against each.

Every FFT goes through :mod:`fusebench.fft` (one worker; SciPy, ducc0 or pyFFTW), and every
per-source intermediate (masked contrast, spectra, saliency, VIF pyramids and moments) goes through
the feature cache, so a sample's sources are filtered once however many fused images are scored.

MATLAB details reproduced everywhere (the MATLAB copies are the reference implementations):
``freqspace`` grids (DC at index ⌊n/2⌋ of the shifted grid), ``filter2`` 'same' with zero
padding and 'valid', ``blkproc``'s zero padding of partial blocks, ``round`` half away from
zero, ``rgb2gray`` weights and its rounding of uint8 data, ``im2double`` of uint8 data (÷255).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import fft
from ..registry import register_metric
from .common import row_blocks
from .copies import CDDFUSE_2023
from .features import FeatureCache
from .gradient import LIU_2012_TPAMI, VIFB_2020, gradients
from .matlab import liu_normalise
from .mefb import MEFB_2021, mefb_score
from .windows import separable_filter

FFT_WORKERS = 1

CHEN_BLUM_2009 = (
    "Y. Chen, R. S. Blum, A new automated quality assessment algorithm for image "
    "fusion, Image and Vision Computing 27(10), 1421–1432, 2009"
)
CHEN_VARSHNEY_2007 = (
    "H. Chen, P. K. Varshney, A human perception inspired quality metric for "
    "image fusion based on regional information, Information Fusion 8(2), "
    "193–207, 2007"
)
HAN_2013 = (
    "Y. Han, Y. Cai, Y. Cao, X. Xu, A new image fusion performance metric based on "
    "visual information fidelity, Information Fusion 14(2), 127–135, 2013"
)


# --- MATLAB arithmetic ----------------------------------------------------------------------------


def _freqspace(n: int) -> np.ndarray:
    """MATLAB ``freqspace`` frequencies of an n-point axis, reordered to FFT order (DC first)."""
    return np.fft.ifftshift((np.arange(n) - n // 2) * (2.0 / n))


@functools.lru_cache(maxsize=16)
def _radial_frequency(shape: tuple[int, int], divisor: float) -> np.ndarray:
    """√(u² + v²) on the FFT grid of ``shape``, u = (W/divisor)·f_x and v = (H/divisor)·f_y.

    Only the half-plane of a real FFT (the first W//2 + 1 columns) is returned: the filters
    built on it are even in both frequencies, so the filtered image is real.
    """
    rows, cols = shape
    u = (cols / divisor) * _freqspace(cols)[: cols // 2 + 1]
    v = (rows / divisor) * _freqspace(rows)
    return np.sqrt(u[None, :] ** 2 + v[:, None] ** 2)


def _spectrum(image: np.ndarray) -> np.ndarray:
    return fft.rfft2(image, workers=FFT_WORKERS)


def _inverse(spectrum: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    return fft.irfft2(spectrum, s=shape, workers=FFT_WORKERS)


def _block_sums(values: np.ndarray, size: int) -> np.ndarray:
    """Sums over ``size`` × ``size`` tiles, partial tiles zero-padded (MATLAB ``blkproc``)."""
    rows, cols = values.shape
    padded = np.zeros((-(-rows // size) * size, -(-cols // size) * size))
    padded[:rows, :cols] = values
    return padded.reshape(padded.shape[0] // size, size, -1, size).sum(axis=(1, 3))


# --- Chen–Blum (qcb) -----------------------------------------------------------------------------


@dataclass(frozen=True)
class ChenBlumParameters:
    """Constants of Chen and Blum's metric as their reference code sets them.

    CSF: S(r) = exp(−(r/f0)²) − a·exp(−(r/f1)²), r in cycles per degree with u = W/30·f_x,
    v = H/30·f_y (the toolbox's viewing geometry). Local contrast C = (G_σ1 ∗ I)/(G_σ2 ∗ I) − 1
    with the unnormalised Gaussians exp(−(x² + y²)/2σ²)/(2πσ²) on a 31×31 support, zero-padded.
    Masking: C' = t·|C|^p / (h·|C|^q + Z) with p = 3, q = 2 (fixed: computed as products).
    """

    f0: float = 15.3870
    f1: float = 1.3456
    a: float = 0.7622
    frequency_divisor: float = 30.0
    sigmas: tuple[float, float] = (2.0, 4.0)
    support: int = 15
    t: float = 1.0
    h: float = 1.0
    z: float = 1e-4


CHEN_BLUM = ChenBlumParameters()


@functools.lru_cache(maxsize=16)
def _chen_blum_csf(shape: tuple[int, int]) -> np.ndarray:
    c = CHEN_BLUM
    r = _radial_frequency(shape, c.frequency_divisor)
    return np.exp(-((r / c.f0) ** 2)) - c.a * np.exp(-((r / c.f1) ** 2))


@functools.lru_cache(maxsize=8)
def _blur_spectra(padded_shape: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """Real-FFT spectra of the two contrast Gaussians, centred on the origin of ``padded_shape``.

    The image is zero-padded by at least the kernel's width on each axis before the product
    of spectra, so the circular convolution is ``filter2``'s linear 'same' one.
    """
    c = CHEN_BLUM
    offsets = np.arange(-c.support, c.support + 1)
    rows = offsets % padded_shape[0]
    cols = offsets % padded_shape[1]
    spectra = []
    for sigma in c.sigmas:
        factor = np.exp(-(offsets**2) / (2 * sigma * sigma))
        kernel = np.zeros(padded_shape)
        kernel[np.ix_(rows, cols)] = np.outer(factor, factor) / (2 * math.pi * sigma * sigma)
        spectra.append(_spectrum(kernel))
    return tuple(spectra)


def _contrast_blurs(image: np.ndarray) -> tuple[np.ndarray, ...]:
    """``filter2(G_σ, image, 'same')`` for both contrast Gaussians: one forward FFT, two back."""
    rows, cols = image.shape
    width = 2 * CHEN_BLUM.support
    padded_shape = (
        fft.next_fast_len(rows + width, real=True),
        fft.next_fast_len(cols + width, real=True),
    )
    spectrum = fft.rfft2(image, s=padded_shape, workers=FFT_WORKERS)
    return tuple(
        _inverse(spectrum * kernel, padded_shape)[:rows, :cols]
        for kernel in _blur_spectra(padded_shape)
    )


def chen_blum_masked_contrast(image: np.ndarray, divisor: float = 1.0) -> np.ndarray:
    """Masked local contrast C' of one image (normalised, CSF-filtered), as ``metricChenBlum.m``.

    Parameters
    ----------
    image : ndarray, shape (H, W)
    divisor : float
        Passed to :func:`liu_normalise` (255: the image was uint8 before ``im2double``).

    Returns
    -------
    ndarray of float64, shape (H, W)
    """
    c = CHEN_BLUM
    grey = liu_normalise(image, divisor=divisor)
    spectrum = _spectrum(grey)
    spectrum *= _chen_blum_csf(grey.shape)
    fine, coarse = _contrast_blurs(_inverse(spectrum, grey.shape))
    masked = np.empty(grey.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        for rows in row_blocks(grey.shape):
            contrast = np.abs(fine[rows] / coarse[rows] - 1)
            squared = contrast * contrast  # p = 3 and q = 2 as products: pow() is slower
            masked[rows] = c.t * (squared * contrast) / (c.h * squared + c.z)
    return masked


def chen_blum(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    features: FeatureCache,
    *,
    divisor: float = 1.0,
) -> float:
    """Chen–Blum Q: mean over pixels of Σ_k λ_k · min(C'_k, C'_F)/max(C'_k, C'_F).

    λ_k = C'_k² / Σ_j C'_j² (for two sources exactly the toolbox's ramda1, ramda2).
    """
    source_contrasts = [
        features.get(
            "chen_blum_masked_contrast", chen_blum_masked_contrast, source, divisor=divisor
        )
        for source in sources
    ]
    weights = features.get(
        "chen_blum_weights",
        lambda images, divisor: _chen_blum_weights(source_contrasts),
        tuple(sources),
        divisor=divisor,
    )
    fused_contrast = chen_blum_masked_contrast(fused, divisor)
    total = 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        for rows in row_blocks(fused_contrast.shape):
            fused_block = fused_contrast[rows]
            # min/max is the ratio C'_k/C'_F where C'_k < C'_F, else C'_F/C'_k (NaN where
            # either is NaN or both are 0), with one division instead of two
            quality = sum(
                weight[rows]
                * (
                    np.minimum(contrast[rows], fused_block)
                    / np.maximum(contrast[rows], fused_block)
                )
                for weight, contrast in zip(weights, source_contrasts)
            )
            total += float(np.sum(quality))
    return total / fused_contrast.size


def _chen_blum_weights(contrasts: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """The saliency weights λ_k = C'_k² / Σ_j C'_j² of the sources (per sample)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        energy = sum(contrast * contrast for contrast in contrasts)
        return tuple(contrast * contrast / energy for contrast in contrasts)


@register_metric(
    "qcb",
    kind="blind",
    direction="higher",
    range=(0.0, 1.0),
    citation=CHEN_BLUM_2009,
    summary="Chen–Blum CSF/local-contrast preservation, saliency-weighted mean",
)
def qcb(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Chen–Blum perceptual quality Q_CB (higher is better, in [0, 1]).

    The paper's pipeline with its constants, as its reference implementation (Liu's
    ``metricChenBlum.m``) computes it: each image stretched to 0..255 and rounded, CSF-filtered
    (:class:`ChenBlumParameters`), local contrast and masking, preservation min/max ratio,
    saliency weights λ_k = C'_k²/Σ_j C'_j², mean over pixels.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    features : FeatureCache
        The sources' masked contrasts are cached here.

    Returns
    -------
    float

    References
    ----------
    Y. Chen, R. S. Blum, Image and Vision Computing 27(10), 1421–1432, 2009.
    """
    return chen_blum(fused, sources, features)


@register_metric(
    "qcb",
    variant="liu2012",
    citation=LIU_2012_TPAMI,
    summary="Liu's metricChenBlum.m: as the default (its reference implementation)",
)
@register_metric(
    "qcb",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsQcb.m: Liu's code per channel (colour='per-channel')",
)
def qcb_liu2012(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q_CB as Liu's toolbox and VIFB compute it on double images: the default pipeline.

    VIFB's wrapper converts to double first, so ``im2double`` changes nothing; it scores a
    colour fused image per channel (use ``colour="per-channel"``).
    """
    return chen_blum(fused, sources, features)


@register_metric(
    "qcb",
    variant="mefb",
    colour=True,
    citation=MEFB_2021,
    summary="MEFB's metricsQcb.m: uint8 data through im2double (÷255) before the "
    "rounding stretch; per channel, grey sources: the fused red channel",
)
def qcb_mefb(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q_CB as MEFB's ``metricsQcb.m``: ``im2double`` divides the uint8 images by 255.

    That comes before Liu's rounding stretch; colour is handled by :func:`.mefb.mefb_score`.
    """
    return mefb_score(
        lambda f, s: chen_blum(f, s, features, divisor=255.0), fused, sources, features
    )


# --- Chen–Varshney (qcv) -------------------------------------------------------------------------


@dataclass(frozen=True)
class ChenVarshneyParameters:
    """Constants of ``metricChen.m``: 16×16 regions, saliency exponent α = 5, Mannos–Sakrison CSF.

    The CSF is 2.6·(0.0192 + 0.144 r)·exp(−(0.144 r)^1.1) with u = W/8·f_x, v = H/8·f_y.
    """

    window: int = 16
    alpha: float = 5.0
    frequency_divisor: float = 8.0


CHEN_VARSHNEY = ChenVarshneyParameters()


@functools.lru_cache(maxsize=16)
def _mannos_sakrison_csf(shape: tuple[int, int]) -> np.ndarray:
    r = _radial_frequency(shape, CHEN_VARSHNEY.frequency_divisor)
    return 2.6 * (0.0192 + 0.144 * r) * np.exp(-((0.144 * r) ** 1.1))


@dataclass(frozen=True)
class ChenVarshneySource:
    """A source's share of Q_CV: its block saliency Σ g^α and the spectrum of its grey levels.

    The grey levels are normalised; the CSF is linear, so the difference with the fused image is
    filtered as a difference of spectra.
    """

    saliency: np.ndarray
    spectrum: np.ndarray


def chen_varshney_source(image: np.ndarray, features: FeatureCache) -> ChenVarshneySource:
    """:class:`ChenVarshneySource` of one source image."""
    grey = liu_normalise(image)
    magnitude = sobel_magnitude(grey, features)
    return ChenVarshneySource(
        _block_sums(magnitude**CHEN_VARSHNEY.alpha, CHEN_VARSHNEY.window), _spectrum(grey)
    )


def sobel_magnitude(image: np.ndarray, features: FeatureCache) -> np.ndarray:
    """Sobel edge strength with zero padding (``filter2`` 'same'), through the gradient cache."""
    return gradients(features, image, scheme="liu2012").magnitude


def chen_varshney(
    fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache
) -> float:
    """Chen–Varshney Q = Σ_blocks Σ_k λ_k D_k / Σ_blocks Σ_k λ_k (lower is better).

    D_k is the block mean (over the full 16×16 tile, zero-padded at the border as ``blkproc``)
    of the squared CSF-filtered difference source_k − fused of the normalised images.
    """
    grey = liu_normalise(fused)
    fused_spectrum = _spectrum(grey)
    csf = _mannos_sakrison_csf(grey.shape)
    area = CHEN_VARSHNEY.window**2
    weighted, total = 0.0, 0.0
    for source in sources:
        share = features.get(
            "chen_varshney_source", lambda image: chen_varshney_source(image, features), source
        )
        difference = _inverse((share.spectrum - fused_spectrum) * csf, grey.shape)
        distortion = _block_sums(difference * difference, CHEN_VARSHNEY.window) / area
        weighted = weighted + share.saliency * distortion
        total = total + share.saliency
    return float(np.sum(weighted) / np.sum(total))


@register_metric(
    "qcv",
    kind="blind",
    direction="lower",
    range=(0.0, math.inf),
    citation=CHEN_VARSHNEY_2007,
    summary="Chen–Varshney saliency-weighted CSF-filtered block distortion",
)
def qcv(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Chen–Varshney perceptual distortion Q_CV (lower is better, 0 for a perfect match).

    The paper's regional measure with the constants of its reference implementation (Liu's
    ``metricChen.m``): images stretched to 0..255 and rounded; per 16×16 region, saliency
    λ = Σ g^5 of the source's Sobel strength and distortion D = mean of the squared
    Mannos–Sakrison-filtered difference (:class:`ChenVarshneyParameters`); Q =
    Σ_r Σ_k λ_k D_k / Σ_r Σ_k λ_k.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    features : FeatureCache
        The sources' saliency and spectra are cached here.

    Returns
    -------
    float

    References
    ----------
    H. Chen, P. K. Varshney, Information Fusion 8(2), 193–207, 2007.
    """
    return chen_varshney(fused, sources, features)


@register_metric(
    "qcv",
    variant="liu2012",
    citation=LIU_2012_TPAMI,
    summary="Liu's metricChen.m: as the default (its reference implementation)",
)
@register_metric(
    "qcv",
    variant="vifb",
    citation=VIFB_2020,
    summary="VIFB's metricsQcv.m: Liu's code per channel (colour='per-channel')",
)
def qcv_liu2012(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q_CV as Liu's toolbox and VIFB compute it: the default pipeline (VIFB per channel)."""
    return chen_varshney(fused, sources, features)


@register_metric(
    "qcv",
    variant="mefb",
    colour=True,
    citation=MEFB_2021,
    summary="MEFB's metricsQcv.m: Liu's code per channel; grey sources: the fused "
    "red channel alone",
)
def qcv_mefb(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q_CV as MEFB's ``metricsQcv.m`` (``double`` first, so no ÷255).

    Colour is handled by :func:`.mefb.mefb_score`.
    """
    return mefb_score(lambda f, s: chen_varshney(f, s, features), fused, sources, features)


# --- visual information fidelity (vif) -----------------------------------------------------------

VIF_SCALES = 4
VIF_GUARD = 1e-10  # Sheikh's threshold for "no variance" and the floor of σ_v²
HAN_NOISE = 0.005 * 255 * 255  # Han et al.'s visual noise σ_n²
HAN_SCALE_WEIGHTS = np.array([1.0, 0.0, 0.15, 1.0]) / 2.15
HAN_PIXEL_OFFSET = 1e-7  # added to every pixel's VID and VIND before the sums
CDDFUSE_NOISE = 2.0
LN_10 = math.log(10)


@functools.lru_cache(maxsize=8)
def _vif_kernel(scale: int) -> np.ndarray:
    """1-D factor of ``fspecial('gaussian', N, N/5)``, N = 2^(5 − scale) + 1 (17, 9, 5, 3).

    fspecial's zeroing of values below eps·max never applies at these sizes.
    """
    size = 2 ** (VIF_SCALES - scale + 1) + 1
    offsets = np.arange(size) - (size - 1) / 2
    factor = np.exp(-(offsets**2) / (2 * (size / 5) ** 2))
    return factor / factor.sum()


@dataclass(frozen=True)
class VifLevel:
    """One scale of an image: the image at that scale and its local Gaussian mean and variance.

    Both over 'valid' windows, the variance biased (σ² = E[x²] − μ²) and clipped at 0. The moments
    are computed on first use: Han's VIF never needs those of the fused image's second scale
    (weighted 0).
    """

    image: np.ndarray
    scale: int

    @functools.cached_property
    def mean(self) -> np.ndarray:
        """Local Gaussian mean of the image over 'valid' windows."""
        return separable_filter(self.image, _vif_kernel(self.scale), "valid")

    @functools.cached_property
    def variance(self) -> np.ndarray:
        """Local Gaussian variance of the image (biased, clipped at 0) over 'valid' windows."""
        variance = separable_filter(self.image * self.image, _vif_kernel(self.scale), "valid")
        mean = self.mean
        for rows in row_blocks(variance.shape):
            block = variance[rows]
            block -= mean[rows] * mean[rows]
            np.maximum(block, 0.0, out=block)
        return variance


def vif_levels(image: np.ndarray) -> tuple[VifLevel, ...]:
    """The four scales of Sheikh's pixel-domain VIF.

    Scale s > 1 is scale s − 1 filtered ('valid') with scale s's Gaussian and subsampled by 2 from
    its first pixel.
    """
    levels = [VifLevel(np.asarray(image, dtype=np.float64), 1)]
    for scale in range(2, VIF_SCALES + 1):
        coarser = separable_filter(levels[-1].image, _vif_kernel(scale), "valid", step=2)
        levels.append(VifLevel(coarser, scale))
    return tuple(levels)


def vif_reference_guards(reference: VifLevel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The parts of :func:`vif_terms` that depend on the reference alone (read-only).

    Returns
    -------
    denominator, flat, variance : ndarray
        σ_r² + 1e-10, the mask σ_r² < 1e-10, and σ_r² set to 0 there.
    """
    flat = reference.variance < VIF_GUARD
    variance = reference.variance.copy()
    variance[flat] = 0
    guards = (reference.variance + VIF_GUARD, flat, variance)
    for array in guards:
        array.setflags(write=False)
    return guards


def _cached_guards(features: FeatureCache, image: np.ndarray) -> tuple[tuple[np.ndarray, ...], ...]:
    """:func:`vif_reference_guards` of every scale of an image, cached."""
    return features.get(
        "vif_reference_guards",
        lambda im: tuple(vif_reference_guards(level) for level in _cached_levels(features, im)),
        image,
    )


def vif_product_mean(reference: VifLevel, distorted: VifLevel, scale: int) -> np.ndarray:
    """E[r d] over the scale's windows (the filtered product; σ_rd = E[r d] − μ_r μ_d)."""
    return separable_filter(reference.image * distorted.image, _vif_kernel(scale), "valid")


def vif_terms(
    reference: VifLevel,
    distorted: VifLevel,
    product_mean: np.ndarray,
    guards: tuple[np.ndarray, np.ndarray, np.ndarray],
    visual_noise: float,
    rows: slice,
) -> tuple[np.ndarray, np.ndarray]:
    """Gain g and the VID argument g² σ_r²/(σ_v² + σ_n²) at ``rows`` of one scale.

    Sheikh's guarded estimates: g = σ_rd/(σ_r² + 1e-10), σ_v² = σ_d² − g σ_rd; where
    σ_r² < 1e-10 (σ_r² := 0), σ_d² < 1e-10 or g < 0: g = 0 and σ_v² = σ_d²; σ_v² floored at
    1e-10. (His code sets σ_v² = 0 where σ_d² < 1e-10, which the floor makes 1e-10 as well.)

    Parameters
    ----------
    reference, distorted : VifLevel
        The scale of each image.
    product_mean : ndarray
        :func:`vif_product_mean` of the two.
    guards : tuple of ndarray
        :func:`vif_reference_guards` of ``reference``.
    visual_noise : float
        σ_n².
    rows : slice
        The window rows computed (the terms are per pixel: callers go a block at a time).

    Returns
    -------
    gain, signal : ndarray
        g and g² σ_r²/(σ_v² + σ_n²), whose log10(1 + ·) is the information kept.
    """
    denominator, flat_reference, reference_variance = (guard[rows] for guard in guards)
    distorted_variance = distorted.variance[rows]
    covariance = product_mean[rows] - reference.mean[rows] * distorted.mean[rows]
    gain = covariance / denominator
    no_gain = gain < 0
    no_gain |= flat_reference
    no_gain |= distorted_variance < VIF_GUARD
    np.copyto(gain, 0.0, where=no_gain)
    noise = np.multiply(gain, covariance, out=covariance)  # σ_d² − g σ_rd is σ_d² where g = 0
    np.subtract(distorted_variance, noise, out=noise)
    np.maximum(noise, VIF_GUARD, out=noise)
    noise += visual_noise
    signal = gain * gain
    signal *= reference_variance
    signal /= noise
    return gain, signal


def _natural_log_sum(signal: np.ndarray) -> float:
    """Σ ln(1 + x) over a C-contiguous ``signal`` (overwritten).

    ln costs about half of log10 (callers divide the sum by ln 10 once), and it is taken of the
    products of pairs of factors, half as many logarithms: the factors are at most
    1 + σ_d²/σ_n², so a product stays finite (for grey levels up to ~1e76) and adds one rounding.
    """
    factors = signal.ravel()
    factors += 1
    half = factors.size // 2
    products = factors[:half] * factors[half : 2 * half]
    total = float(np.sum(np.log(products, out=products)))
    if factors.size % 2:
        total += math.log(factors[-1])
    return total


def information_available(
    levels: tuple[VifLevel, ...], visual_noise: float
) -> tuple[np.ndarray, ...]:
    """VIND terms of every scale, log10(1 + σ_r²/σ_n²) with σ_r² < 1e-10 taken as 0.

    They depend on the reference alone, so a source's are computed once.
    """
    return tuple(
        np.log10(1 + np.where(level.variance < VIF_GUARD, 0.0, level.variance) / visual_noise)
        for level in levels
    )


def _cached_levels(features: FeatureCache, image: np.ndarray) -> tuple[VifLevel, ...]:
    return features.get("vif_levels", vif_levels, image)


def _cached_available(
    features: FeatureCache, image: np.ndarray, visual_noise: float
) -> tuple[np.ndarray, ...]:
    return features.get(
        "vif_available",
        lambda im, visual_noise: information_available(_cached_levels(features, im), visual_noise),
        image,
        visual_noise=visual_noise,
    )


def han_vif(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Han et al.'s VIF: Σ_s w_s · Σ(VID_min + c)/Σ(VIND_min + c), c = 1e-7.

    Per pixel the source of smallest gain is taken (ties: the last source, as MATLAB's
    ``M_G1 < M_G2``).

    The selection comes first and the logarithm of VID is taken of the chosen source only: the
    same numbers as computing every source's VID and selecting, at a quarter of the logarithms.
    """
    fused_levels = _cached_levels(features, fused)
    source_levels = [_cached_levels(features, source) for source in sources]
    available = [_cached_available(features, source, HAN_NOISE) for source in sources]
    guards = [_cached_guards(features, source) for source in sources]
    total = 0.0
    for scale, weight in enumerate(HAN_SCALE_WEIGHTS, start=1):
        if weight == 0:
            # Han's second scale is weighted 0: its ratio (finite for finite images, the VIND sum
            # being positive) adds exactly 0, so it is not computed (the scale itself is still
            # built, the coarser ones come from it).
            continue
        distorted = fused_levels[scale - 1]
        references = [levels[scale - 1] for levels in source_levels]
        products = [vif_product_mean(reference, distorted, scale) for reference in references]
        kept = chosen_available = 0.0
        for rows in row_blocks(distorted.mean.shape):
            chosen = None
            for index in reversed(range(len(sources))):
                gain, signal = vif_terms(
                    references[index],
                    distorted,
                    products[index],
                    guards[index][scale - 1],
                    HAN_NOISE,
                    rows,
                )
                candidate = (gain, signal, available[index][scale - 1][rows])
                if chosen is None:
                    chosen = candidate
                    continue
                smaller = gain < chosen[0]
                chosen = tuple(np.where(smaller, new, old) for new, old in zip(candidate, chosen))
            kept += _natural_log_sum(chosen[1])
            chosen_available += float(np.sum(chosen[2]))
        offsets = distorted.mean.size * HAN_PIXEL_OFFSET  # c added to every pixel's terms
        total += weight * ((kept / LN_10 + offsets) / (chosen_available + offsets))
    return float(total)


@register_metric(
    "vif",
    kind="blind",
    direction="higher",
    range=(0.0, math.inf),
    citation=HAN_2013,
    summary="Han et al.'s VIF for fusion: per pixel the source of least gain, four "
    "scales weighted (1, 0, 0.15, 1)/2.15",
)
def vif(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Visual information fidelity for fusion, VIFF (Han et al. 2013; higher is better).

    On each of four Gaussian scales (:func:`vif_levels`) every source is compared with the
    fused image by Sheikh's gain–noise model (:func:`vif_terms`) with visual noise
    σ_n² = 0.005·255²; per pixel the source with the smaller gain counts; the scale's ratio
    Σ(VID + c)/Σ(VIND + c) is weighted (1, 0, 0.15, 1)/2.15. As the authors' code (MEFB's copy).

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    features : FeatureCache
        Every image's scales and local moments are cached here.

    Returns
    -------
    float

    References
    ----------
    Y. Han, Y. Cai, Y. Cao, X. Xu, Information Fusion 14(2), 127–135, 2013.
    """
    return han_vif(fused, sources, features)


@register_metric(
    "vif",
    variant="mefb",
    colour=True,
    citation=MEFB_2021,
    summary="MEFB's metricsVIF.m: the authors' code per channel; grey sources: the "
    "fused red channel alone",
)
def vif_mefb(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """VIFF as MEFB's ``metricsVIF.m``: the default per channel, by :func:`.mefb.mefb_score`."""
    return mefb_score(lambda f, s: han_vif(f, s, features), fused, sources, features)


def vif_pixel(
    reference: np.ndarray,
    distorted: np.ndarray,
    features: FeatureCache,
    *,
    visual_noise: float = CDDFUSE_NOISE,
) -> float:
    """Sheikh and Bovik's pixel-domain VIF-P: Σ_s Σ kept / Σ_s Σ available (NaN → 1)."""
    reference_levels = _cached_levels(features, reference)
    distorted_levels = _cached_levels(features, distorted)
    available = _cached_available(features, reference, visual_noise)
    guards = _cached_guards(features, reference)
    kept_total = available_total = 0.0
    for scale in range(1, VIF_SCALES + 1):
        reference_level = reference_levels[scale - 1]
        distorted_level = distorted_levels[scale - 1]
        product = vif_product_mean(reference_level, distorted_level, scale)
        for rows in row_blocks(product.shape):
            _, signal = vif_terms(
                reference_level, distorted_level, product, guards[scale - 1], visual_noise, rows
            )
            kept_total += _natural_log_sum(signal)
        available_total += np.sum(available[scale - 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.float64(kept_total / LN_10) / available_total
    return 1.0 if np.isnan(ratio) else float(ratio)


@register_metric(
    "vif",
    variant="cddfuse",
    citation=CDDFUSE_2023,
    summary="CDDFuse's Evaluator.VIFF: Σ over sources of VIF-P(source, F) with "
    "σ_n² = 2, no per-pixel source selection, equal scale weights",
)
def vif_cddfuse(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """The evaluator's ``VIFF(F, A, B)``: ``compare_viff(A, F) + compare_viff(B, F)``.

    Each is Sheikh's VIF-P with σ_n² = 2: a different measure from Han's (two sources give up
    to ~2).
    """
    return float(sum(vif_pixel(source, fused, features) for source in sources))
