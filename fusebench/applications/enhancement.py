"""Context enhancement of night-time visible imagery (thesis ch. 3) and AINDANE.

- :func:`context_enhancement`: the thesis' modified scheme. The infrared band brightens the
  visible one where it is hot, E = 255 · V′^(1 − R′) (V′, R′ the min–max normalised visible and
  infrared images, :func:`enhanced_visible`), and the visible image is then fused with E by the
  steerable pyramid (default rule, 4 orientations, 4 levels). The result stays in the visible
  band.
- :func:`aindane_enhancement`: Tao & Asari's adaptive and integrated neighbourhood-dependent
  approach for nonlinear enhancement (thesis eqs 3.3–3.8), a visible-only enhancement.

The registered algorithms ``context_enhance``, ``aindane``, ``histeq`` and ``histmatch``
(:mod:`fusebench.algorithms.enhancement`) call these. Images carry no data range, so:

- the context enhancement takes the scale from the visible image itself: 255 is replaced by V's
  own range, E = min V + (max V − min V) · V′^(1 − R′). For a full-range 8-bit visible image this
  is the thesis' 255 · V′^(1 − R′); in general it keeps E in V's range, and where R′ = 0 (the
  coldest pixels) E = V exactly, which is what "cold pixels leave it unchanged" asks.
- AINDANE has a ``peak`` parameter, the data's full-scale value (255 for 8-bit data, 65535 for
  16-bit). Its thresholds (grey levels 50 and 150, σ 3 and 10) are 8-bit grey levels and scale
  with ``peak`` / 255.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..algorithms.steerable import steerable

LIU_2007 = (
    "Z. Liu, PhD thesis, University of Ottawa, 2007, ch. 3 (context enhancement of "
    "night-time surveillance imagery, the modified scheme)"
)
TAO_ASARI_2005 = (
    "L. Tao, V. K. Asari, Adaptive and integrated neighborhood-dependent approach "
    "for nonlinear enhancement of color images, J. Electron. Imaging 14(4), 2005"
)
EIGHT_BIT_PEAK = 255.0
# Tao & Asari's three surround scales c of G = K·exp(−(x² + y²)/c²), outputs averaged equally.
AINDANE_SCALES = (5.0, 20.0, 240.0)
DARK_CDF = 0.1  # L is the grey level below which 10 % of the pixels lie


def min_max(image: np.ndarray) -> np.ndarray:
    """``image`` rescaled to [0, 1]; a constant image becomes all zeros.

    Parameters
    ----------
    image : ndarray

    Returns
    -------
    ndarray of float64
    """
    low, high = float(image.min()), float(image.max())
    if high == low:
        return np.zeros_like(image, dtype=np.float64)
    return (image - low) / (high - low)


def enhanced_visible(visible: np.ndarray, infrared: np.ndarray) -> np.ndarray:
    """E = min V + (max V − min V) · V′^(1 − R′), the visible image brightened where it is hot.

    Since V′ ≤ 1, V′^(1 − R′) ≥ V′: the hotter the pixel (R′ → 1) the closer E gets to max V,
    and where R′ = 0 E equals V.

    Parameters
    ----------
    visible, infrared : ndarray
        2-D arrays of one shape.

    Returns
    -------
    ndarray of float64
        In the visible image's range; 255 · V′^(1 − R′) for a visible image spanning 0–255.
    """
    low, high = float(visible.min()), float(visible.max())
    return low + (high - low) * min_max(visible) ** (1.0 - min_max(infrared))


def context_enhancement(visible: np.ndarray, infrared: np.ndarray, levels: int = 4) -> np.ndarray:
    """The visible image fused with its infrared-brightened copy (the thesis' modified scheme).

    The enhanced copy is :func:`enhanced_visible`; it is fused with the visible image by the
    steerable pyramid (spatial, max-abs details, mean base), so the result keeps the visible
    band's appearance while hot targets come out bright.

    Parameters
    ----------
    visible, infrared : ndarray
        2-D float arrays of one shape.
    levels : int
        Steerable pyramid height.

    Returns
    -------
    ndarray of float64
        In the visible image's scale.
    """
    return steerable([visible, enhanced_visible(visible, infrared)], levels=levels)


def aindane_z(image: np.ndarray, peak: float = EIGHT_BIT_PEAK) -> float:
    """AINDANE's darkness parameter z from L, the grey level at which the CDF reaches 0.1.

    z = 0 for L ≤ 50, (L − 50)/100 for 50 < L ≤ 150, 1 for L > 150 (8-bit grey levels).

    Parameters
    ----------
    image : ndarray
    peak : float
        Full-scale value of the data.

    Returns
    -------
    float
    """
    level = float(np.quantile(image, DARK_CDF)) * EIGHT_BIT_PEAK / peak
    return float(np.clip((level - 50.0) / 100.0, 0.0, 1.0))


def aindane_p(image: np.ndarray, peak: float = EIGHT_BIT_PEAK) -> float:
    """AINDANE's contrast exponent P from σ, the global standard deviation of the image.

    P = 3 for σ ≤ 3, (27 − 2σ)/7 for 3 < σ < 10, 1 for σ ≥ 10 (8-bit grey levels).

    Parameters
    ----------
    image : ndarray
    peak : float
        Full-scale value of the data.

    Returns
    -------
    float
    """
    sigma = float(np.std(image)) * EIGHT_BIT_PEAK / peak
    return float(np.clip((27.0 - 2.0 * sigma) / 7.0, 1.0, 3.0))


def aindane_enhancement(
    image: np.ndarray, peak: float = EIGHT_BIT_PEAK, scales: tuple = AINDANE_SCALES
) -> np.ndarray:
    """AINDANE enhancement of one image.

    I_n = I/peak is compressed by I′_n = [I_n^(0.75z+0.25) + 0.4(1 − z)(1 − I_n) + I_n^(2−z)]/2
    (:func:`aindane_z`), then contrast is restored against the surround, S = peak · I′_n^E with
    E = (I_G/I)^P (:func:`aindane_p`). The thesis leaves the surround's scale open; we follow
    Tao & Asari's multi-scale form: I_G is I blurred by G ∝ exp(−r²/c²) (a Gaussian of σ = c/√2)
    for each c in ``scales`` and the outputs S are averaged. I_G and I are floored at one grey
    level in the ratio so that black pixels do not divide by zero.

    Parameters
    ----------
    image : ndarray
        A 2-D image (the visible one).
    peak : float
        Full-scale value of the data (255 for 8-bit).
    scales : tuple of float
        Surround scales c, in pixels.

    Returns
    -------
    ndarray of float64
        In [0, peak].
    """
    image = np.asarray(image, dtype=np.float64)
    normalised = np.clip(image / peak, 0.0, 1.0)
    z = aindane_z(image, peak)
    compressed = (
        normalised ** (0.75 * z + 0.25)
        + 0.4 * (1.0 - z) * (1.0 - normalised)
        + normalised ** (2.0 - z)
    ) / 2.0
    p = aindane_p(image, peak)
    floor = peak / EIGHT_BIT_PEAK
    denominator = np.maximum(image, floor)
    outputs = []
    for scale in scales:
        surround = ndimage.gaussian_filter(image, scale / np.sqrt(2.0), mode="reflect")
        exponent = (np.maximum(surround, floor) / denominator) ** p
        outputs.append(peak * compressed**exponent)
    return np.mean(outputs, axis=0)
