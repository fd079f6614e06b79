"""Wavelet fusion: the decimated DWT and Rockinger's shift-invariant Haar DWT (docs/algorithms.md).

Both decompose every source, combine the detail bands with a detail rule and the coarsest
approximation with a base rule (:mod:`fusebench.algorithms.rules`), and invert.

``sidwt`` follows the transform of Rockinger's MATLAB fusion toolbox (``fuse_sih.m``, v1.0 1999,
and its N-source v2.0 by Fernandez Canga), an undecimated ("à trous") Haar bank whose filters at
level k = 1, 2, ... are, along each axis,

    low:  (x[n + a_k] + x[n + b_k]) / 2        high: (x[n + b_k] − x[n + a_k]) / 2

with taps (a_1, b_1) = (0, 1) and (a_k, b_k) = (−2^(k−2), +2^(k−2)) for k ≥ 2: tap weights ½
(low-pass DC gain 1, not the orthonormal 1/√2), the first level causal and the coarser ones
centred. Each row is filtered first (horizontal pass), then each column; a level yields three
detail bands (horizontal/vertical pass high/high, high/low, low/high), all combined with the detail
rule, and a low/low band that feeds the next level; the last low/low band is the base. Synthesis
is the adjoint, x[n] = ½(L[n − a] + L[n − b] + H[n − b] − H[n − a]), which inverts the analysis
exactly. PyWavelets' ``swt2`` is not used: besides needing sides divisible by 2^levels, its
periodised Haar is aligned differently, and its fused images differ from the toolbox's by up to a
few grey levels (about 62 dB PSNR in the interior on an 8-bit pair).

Borders differ on purpose. The toolbox mirrors every band (whole-sample reflection) before each
filter, which makes its transform non-invertible within 2^levels − 1 pixels of the border (two
identical sources do not give back the source there). Here the sources are mirrored once
(half-sample symmetric, numpy ``symmetric``) by a margin wider than the transform's reach, the
bank runs circularly on the padded image and the result is cropped: reconstruction is exact
everywhere, and pixels at least 2^levels − 1 from the border (with max-abs details) equal the
toolbox's result to rounding.

``dwt`` uses PyWavelets ``wavedec2``/``waverec2`` with mode ``symmetric``; any discrete pywt
wavelet is accepted. Odd sizes need no padding (``waverec2`` returns one extra row/column, which
is cropped). PyWavelets' "level value too high" warning for small images is silenced:
those levels are dominated by border coefficients but are still exactly invertible, and
:func:`check_levels` enforces the project's limit.
"""

from __future__ import annotations

import warnings
from collections.abc import Hashable, Mapping, Sequence

import numpy as np
import pywt

from ..errors import ParameterError
from ..registry import register_algorithm
from .common import LEVELS_RANGE, check_levels
from .rules import BASE_RULES, DETAIL_RULES, combine_base, combine_details

RULE_CHOICES = {"rule": DETAIL_RULES, "base_rule": BASE_RULES}
BASE_BAND = "base"

# Li's consistency rule (3×3 maximum, then a 3×3 vote) reaches 2 pixels beyond a coefficient.
WINDOW_RULE_REACH = 2


def fuse_bands(
    decompositions: Sequence[Mapping[Hashable, np.ndarray]],
    base_key: Hashable,
    rule: str,
    base_rule: str,
) -> dict[Hashable, np.ndarray]:
    """Combine per-source decompositions band by band.

    Parameters
    ----------
    decompositions : sequence of mapping
        One mapping band key → coefficient array per source, all with the same keys and shapes.
    base_key : hashable
        Key of the coarsest low-pass band, combined with ``base_rule``; every other band is
        combined with ``rule``.
    rule, base_rule : str
        A detail rule of ``DETAIL_RULES`` and a base rule of ``BASE_RULES``.

    Returns
    -------
    dict
        The fused decomposition, with the keys of the first source's.
    """
    fused = {}
    for key in decompositions[0]:
        bands = [decomposition[key] for decomposition in decompositions]
        fused[key] = (
            combine_base(bands, base_rule) if key == base_key else combine_details(bands, rule)
        )
    return fused


def _discrete_wavelet(name: str) -> pywt.Wavelet:
    try:
        return pywt.Wavelet(name)
    except ValueError:
        raise ParameterError(
            f"dwt: unknown or non-discrete wavelet {name!r}; use a PyWavelets discrete wavelet "
            f"such as db4, sym8, coif3, bior2.2 or haar (all: pywt.wavelist(kind='discrete'))"
        ) from None


@register_algorithm(
    "dwt",
    choices=RULE_CHOICES,
    ranges=LEVELS_RANGE,
    citation="H. Li, B. S. Manjunath, S. K. Mitra, Multisensor image fusion using "
    "the wavelet transform, Graphical Models and Image Processing 57(3), 1995",
)
def dwt(
    sources: list[np.ndarray],
    levels: int = 4,
    wavelet: str = "db4",
    rule: str = "max-abs",
    base_rule: str = "mean",
) -> np.ndarray:
    """Decimated wavelet transform fusion (PyWavelets wavedec2, symmetric borders).

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float arrays of one shape.
    levels : int
        Decomposition depth.
    wavelet : str
        Any discrete PyWavelets wavelet (``db4`` = Daubechies with four vanishing moments).
    rule : str
        Detail rule for the horizontal, vertical and diagonal bands of every level.
    base_rule : str
        Rule for the coarsest approximation band.

    Returns
    -------
    ndarray
        Fused image, same shape as the sources.
    """
    check_levels(sources[0].shape, levels, "dwt")
    bank = _discrete_wavelet(wavelet)
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message="Level value of .* is too high", category=UserWarning
        )
        decompositions = [
            _keyed(pywt.wavedec2(s, bank, mode="symmetric", level=levels)) for s in sources
        ]
    fused = fuse_bands(decompositions, BASE_BAND, rule, base_rule)
    image = pywt.waverec2(_listed(fused, levels), bank, mode="symmetric")
    height, width = sources[0].shape
    return image[:height, :width]


def _keyed(coeffs: list) -> dict[Hashable, np.ndarray]:
    """PyWavelets' [cA, (cH, cV, cD) coarse → fine] as {base, (level, orientation)}."""
    keyed: dict[Hashable, np.ndarray] = {BASE_BAND: coeffs[0]}
    for level, details in enumerate(coeffs[1:]):
        for orientation, band in enumerate(details):
            keyed[(level, orientation)] = band
    return keyed


def _listed(keyed: Mapping[Hashable, np.ndarray], levels: int) -> list:
    """Inverse of :func:`_keyed`."""
    return [keyed[BASE_BAND]] + [
        tuple(keyed[(level, o)] for o in range(3)) for level in range(levels)
    ]


def _haar_taps(level: int) -> tuple[int, int]:
    """Offsets (a, b) of the two non-zero taps at ``level`` (1-based), as in ``fuse_sih.m``."""
    if level == 1:
        return 0, 1
    half_spacing = 2 ** (level - 2)
    return -half_spacing, half_spacing


def _shifted(x: np.ndarray, offset: int, axis: int) -> np.ndarray:
    """``y[n] = x[n + offset]`` along ``axis``, circularly."""
    return np.roll(x, -offset, axis=axis)


def _analyse(x: np.ndarray, level: int, axis: int) -> tuple[np.ndarray, np.ndarray]:
    first, second = (_shifted(x, tap, axis) for tap in _haar_taps(level))
    return (first + second) / 2, (second - first) / 2


def _synthesise(low: np.ndarray, high: np.ndarray, level: int, axis: int) -> np.ndarray:
    # ½(L[n−a] + L[n−b] + H[n−b] − H[n−a]), grouped to shift two arrays instead of four
    a, b = _haar_taps(level)
    return (_shifted(low - high, -a, axis) + _shifted(low + high, -b, axis)) / 2


def sidwt_decompose(image: np.ndarray, levels: int) -> dict[Hashable, np.ndarray]:
    """Rockinger's undecimated Haar decomposition, computed circularly.

    Parameters
    ----------
    image : ndarray
        2-D array (already padded by the caller if its borders matter).
    levels : int
        Decomposition depth.

    Returns
    -------
    dict
        ``(level, "high-high" | "high-low" | "low-high")`` detail bands, named by the
        horizontal then the vertical pass, and the ``"base"`` approximation; every band has the
        size of ``image``.
    """
    bands: dict[Hashable, np.ndarray] = {}
    approximation = image
    for level in range(1, levels + 1):
        row_low, row_high = _analyse(approximation, level, axis=1)
        bands[(level, "high-low")], bands[(level, "high-high")] = _analyse(row_high, level, axis=0)
        approximation, bands[(level, "low-high")] = _analyse(row_low, level, axis=0)
    bands[BASE_BAND] = approximation
    return bands


def sidwt_reconstruct(bands: Mapping[Hashable, np.ndarray], levels: int) -> np.ndarray:
    """Exact inverse of :func:`sidwt_decompose`."""
    approximation = bands[BASE_BAND]
    for level in range(levels, 0, -1):
        row_low = _synthesise(approximation, bands[(level, "low-high")], level, axis=0)
        row_high = _synthesise(
            bands[(level, "high-low")], bands[(level, "high-high")], level, axis=0
        )
        approximation = _synthesise(row_low, row_high, level, axis=1)
    return approximation


@register_algorithm(
    "sidwt",
    choices=RULE_CHOICES,
    ranges=LEVELS_RANGE,
    citation="O. Rockinger, Image sequence fusion using a shift-invariant wavelet "
    "transform, ICIP 1997; Rockinger's fusion toolbox, fuse_sih.m",
)
def sidwt(
    sources: list[np.ndarray], levels: int = 4, rule: str = "max-abs", base_rule: str = "mean"
) -> np.ndarray:
    """Shift-invariant (undecimated à trous) Haar wavelet fusion, as Rockinger's ``fuse_sih``.

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float arrays of one shape.
    levels : int
        Decomposition depth.
    rule : str
        Detail rule for the three detail bands of every level.
    base_rule : str
        Rule for the last approximation band.

    Returns
    -------
    ndarray
        Fused image, same shape as the sources.
    """
    check_levels(sources[0].shape, levels, "sidwt")
    # Wider than what a cropped pixel can see (2^levels − 1 pixels through analysis and synthesis,
    # plus the windowed rules), so the circular wrap never reaches the image.
    margin = 2**levels + WINDOW_RULE_REACH
    decompositions = [sidwt_decompose(np.pad(s, margin, mode="symmetric"), levels) for s in sources]
    fused = sidwt_reconstruct(fuse_bands(decompositions, BASE_BAND, rule, base_rule), levels)
    return fused[margin:-margin, margin:-margin]
