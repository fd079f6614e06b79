"""Pyramid fusion: Laplacian, gradient and ratio-of-low-pass pyramids (docs/algorithms.md).

The three algorithms share one REDUCE/EXPAND pair and one analysis/synthesis loop; they differ
only in the bands a level yields and in how a level is rebuilt from its bands (a
:class:`PyramidTransform`). The conventions follow Rockinger's Image Fusion Toolbox, the reference
these algorithms are compared with:

- **Filters.** w = [1 4 6 4 1]/16, applied separably. REDUCE = blur with w, keep rows and
  columns 0, 2, 4, … (0-based). EXPAND = insert zeros (samples at the even positions, so the last
  row/column of the doubled grid is zero), blur with 2w per axis.
- **Borders.** Before every filter its input is extended like the toolbox's ``es2``: rows and
  columns mirrored without repeating the edge pixel (numpy ``"reflect"``, scipy ``"mirror"``) on
  all four sides, the four corner blocks of the extension left at zero; the filter is then
  applied 'valid'. The zero corners are the toolbox's, kept on purpose: a full mirror (scipy
  ``mode="mirror"`` straight away) differs only within a few pixels of each level's corners, but
  these differences survive fusion (up to ~60 grey levels at the image corners, PSNR to the
  toolbox down to 44 dB on 8-bit TNO pairs), while with ``es2`` all three reproduce the toolbox
  to rounding. (A plain numpy ``reflect`` would fill the corners; docs/algorithms.md says ``es2``.)
- **Odd sizes.** A level with an odd side is first extended by one mirrored row (bottom) and/or
  column (right), the toolbox's ``adb``. That level's bands live on the extended grid, the
  combination rules run there, and reconstruction crops back to the level's size after adding
  the level's detail.
- **gradient.** Z = M + (v⊗v)∗M, v = [1 2 1]/4; D_l = (d_l∗d_l)∗Z for the four first-difference
  kernels d_l (horizontal [1 −1], vertical, diagonals [[0 −1],[1 0]]/√2 and [[−1 0],[0 1]]/√2);
  each orientation is combined over the sources on its own, and the level's detail is
  −⅛ Σ_l D_l. The next level is REDUCE(M) and synthesis adds the detail to EXPAND of the
  coarser level. This does not invert: for identical sources the details sum to M − w∗M, so a
  level comes back as EXPAND(REDUCE(M)) + M − w∗M ≠ M (smooth textures at ~27 dB PSNR after 4
  levels; constants exactly, except within 3·2^levels pixels of the corners where the zero
  corners of ``es2`` act; linear ramps exactly away from the borders). The diagonal kernels are
  computed as the toolbox computes them, d/√2 convolved with itself in floating point
  (0.4999999999999999, not ½): max-abs ties between opposite coefficients (|D_A| = |D_B|, which
  occur on 8-bit data) are decided by that rounding, and exact halves would flip about 0.03 % of
  the pixels relative to the toolbox.
- **rolp.** R = M / (EXPAND(REDUCE(M)) + ε), ε = 1e-6, synthesis M = (EXPAND(coarser) + ε)·R,
  exact. Variant ``rockinger`` applies the detail rule to R (the toolbox's ``fuse_rat``);
  variant ``toet`` applies it to the contrast R − 1 (Toet's selection, max |R − 1|) and adds the
  1 back.
- **N sources.** Every band is combined over all sources with the rules of :mod:`.rules`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np
from scipy import ndimage, signal

from ..errors import ParameterError
from ..registry import register_algorithm
from .common import LEVELS_RANGE, check_levels
from .rules import BASE_RULES, DETAIL_RULES, combine_base, combine_details

LOWPASS_TAPS = np.array([1.0, 4.0, 6.0, 4.0, 1.0]) / 16
INTERPOLATION_TAPS = 2 * LOWPASS_TAPS
GRADIENT_PREFILTER_TAPS = np.array([1.0, 2.0, 1.0]) / 4
RATIO_EPS = 1e-6

RATIO_SELECTIONS = ("ratio", "ratio-1")


def _first_difference_kernels() -> list[np.ndarray]:
    """Burt & Kolczynski's horizontal, two diagonal and vertical first-difference kernels."""
    horizontal = np.array([[1.0, -1.0]])
    anti_diagonal = np.array([[0.0, -1.0], [1.0, 0.0]]) / np.sqrt(2)
    main_diagonal = np.array([[-1.0, 0.0], [0.0, 1.0]]) / np.sqrt(2)
    return [horizontal, anti_diagonal, horizontal.T, main_diagonal]


def _centred_3x3(kernel: np.ndarray) -> np.ndarray:
    """Embed a kernel of at most 3×3 in a centred 3×3 one (a 1×3 row becomes the middle row)."""
    rows, cols = kernel.shape
    top, left = (3 - rows) // 2, (3 - cols) // 2
    embedded = np.zeros((3, 3))
    embedded[top : top + rows, left : left + cols] = kernel
    return embedded


#: The four orientation kernels d_l ∗ d_l of the gradient pyramid, each 3×3.
GRADIENT_KERNELS = tuple(_centred_3x3(signal.convolve2d(d, d)) for d in _first_difference_kernels())


def _extend_mirrored(image: np.ndarray, width: int) -> np.ndarray:
    """The toolbox's ``es2``: mirror ``width`` rows/columns on every side, corner blocks zero."""
    extended = np.pad(image, width, mode="reflect")
    for rows in (slice(None, width), slice(-width, None)):
        for cols in (slice(None, width), slice(-width, None)):
            extended[rows, cols] = 0
    return extended


def _separable_filter(image: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """Filter rows, then columns, with a symmetric 1-D kernel: ``es2`` extension, 'valid' part."""
    radius = len(taps) // 2
    extended = _extend_mirrored(image, radius)
    # Only outputs whose window lies inside the extended array are kept, so the mode is irrelevant.
    rows_filtered = ndimage.convolve1d(extended, taps, axis=1)[:, radius:-radius]
    return ndimage.convolve1d(rows_filtered, taps, axis=0)[radius:-radius, :]


def extend_to_even(image: np.ndarray) -> np.ndarray:
    """Append one mirrored row and/or column so that both sides are even (the toolbox's ``adb``)."""
    rows, cols = image.shape
    return np.pad(image, ((0, rows % 2), (0, cols % 2)), mode="reflect")


def reduce(image: np.ndarray) -> np.ndarray:
    """REDUCE: blur with w and keep the even rows and columns.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        An odd side is first extended by one mirrored row/column (:func:`extend_to_even`).

    Returns
    -------
    ndarray, shape (ceil(H/2), ceil(W/2))
    """
    return _separable_filter(extend_to_even(image), LOWPASS_TAPS)[::2, ::2]


def expand(image: np.ndarray) -> np.ndarray:
    """EXPAND: zero-insert to twice the size (samples at even positions), blur with 2w per axis.

    Parameters
    ----------
    image : ndarray, shape (h, w)

    Returns
    -------
    ndarray, shape (2h, 2w)
    """
    rows, cols = image.shape
    upsampled = np.zeros((2 * rows, 2 * cols))
    upsampled[::2, ::2] = image
    return _separable_filter(upsampled, INTERPOLATION_TAPS)


@dataclass(frozen=True)
class PyramidTransform:
    """What one pyramid level stores and how it is rebuilt.

    Attributes
    ----------
    bands_of : callable
        ``bands_of(level, coarser) -> list of arrays``: the level's bands, from the level image
        (even-sized) and its REDUCE.
    synthesise : callable
        ``synthesise(expanded_coarser, bands) -> level``: the even-sized level image from
        EXPAND of the coarser level and the (combined) bands.
    """

    bands_of: Callable[[np.ndarray, np.ndarray], list[np.ndarray]]
    synthesise: Callable[[np.ndarray, list[np.ndarray]], np.ndarray]


@dataclass(frozen=True)
class Pyramid:
    """A decomposed image.

    Attributes
    ----------
    bands : list of list of ndarray
        Per level, finest first, the level's bands on its even-extended grid.
    base : ndarray
        The coarsest low-pass image.
    shapes : list of tuple of int
        Per level, finest first, the level's size before the even extension.
    """

    bands: list[list[np.ndarray]]
    base: np.ndarray
    shapes: list[tuple[int, int]]


def decompose(image: np.ndarray, levels: int, transform: PyramidTransform) -> Pyramid:
    """Decompose an image into ``levels`` levels of a pyramid transform."""
    level = np.asarray(image, dtype=np.float64)
    bands, shapes = [], []
    for _ in range(levels):
        shapes.append(level.shape)
        even = extend_to_even(level)
        coarser = reduce(even)
        bands.append(transform.bands_of(even, coarser))
        level = coarser
    return Pyramid(bands, level, shapes)


def reconstruct(pyramid: Pyramid, transform: PyramidTransform) -> np.ndarray:
    """Rebuild the image from a pyramid, cropping each level back to its original size."""
    level = pyramid.base
    for bands, (rows, cols) in zip(reversed(pyramid.bands), reversed(pyramid.shapes)):
        level = transform.synthesise(expand(level), bands)[:rows, :cols]
    return level


def _laplacian_bands(level: np.ndarray, coarser: np.ndarray) -> list[np.ndarray]:
    return [level - expand(coarser)]


def _laplacian_synthesis(expanded: np.ndarray, bands: list[np.ndarray]) -> np.ndarray:
    return expanded + bands[0]


def _gradient_bands(level: np.ndarray, coarser: np.ndarray) -> list[np.ndarray]:
    prefiltered = _extend_mirrored(level + _separable_filter(level, GRADIENT_PREFILTER_TAPS), 1)
    return [ndimage.convolve(prefiltered, kernel)[1:-1, 1:-1] for kernel in GRADIENT_KERNELS]


def _gradient_synthesis(expanded: np.ndarray, bands: list[np.ndarray]) -> np.ndarray:
    return expanded - sum(bands) / 8


def _ratio_bands(level: np.ndarray, coarser: np.ndarray, offset: int) -> list[np.ndarray]:
    return [level / (expand(coarser) + RATIO_EPS) - offset]


def _ratio_synthesis(expanded: np.ndarray, bands: list[np.ndarray], offset: int) -> np.ndarray:
    return (expanded + RATIO_EPS) * (bands[0] + offset)


LAPLACIAN = PyramidTransform(_laplacian_bands, _laplacian_synthesis)
GRADIENT = PyramidTransform(_gradient_bands, _gradient_synthesis)


def ratio_transform(select: str = "ratio") -> PyramidTransform:
    """Ratio-of-low-pass transform, its band R (``"ratio"``) or the contrast R − 1 (``"ratio-1"``).

    The band is what the detail rule compares and combines; synthesis adds the offset back.
    """
    if select not in RATIO_SELECTIONS:
        raise ParameterError(f"rolp: select must be one of {RATIO_SELECTIONS}, got {select!r}")
    offset = RATIO_SELECTIONS.index(select)  # 0 for R, 1 for R − 1
    return PyramidTransform(
        partial(_ratio_bands, offset=offset), partial(_ratio_synthesis, offset=offset)
    )


def fuse_pyramids(
    sources: Sequence[np.ndarray],
    transform: PyramidTransform,
    levels: int,
    rule: str,
    base_rule: str,
    algorithm: str,
) -> np.ndarray:
    """Decompose every source, combine band by band over the sources, reconstruct.

    Parameters
    ----------
    sources : sequence of ndarray, shape (H, W)
        Two or more images of one size.
    transform : PyramidTransform
    levels : int
        Decomposition depth, checked with :func:`.common.check_levels`.
    rule : str
        Detail rule for every band (one of :data:`.rules.DETAIL_RULES`).
    base_rule : str
        Rule for the coarsest low-pass image (one of :data:`.rules.BASE_RULES`).
    algorithm : str
        Name used in error messages.

    Returns
    -------
    ndarray of float64, shape (H, W)
    """
    check_levels(np.shape(sources[0]), levels, algorithm)
    pyramids = [decompose(source, levels, transform) for source in sources]
    bands = [
        [combine_details([p.bands[k][b] for p in pyramids], rule) for b in range(len(level_bands))]
        for k, level_bands in enumerate(pyramids[0].bands)
    ]
    base = combine_base([p.base for p in pyramids], base_rule)
    return reconstruct(Pyramid(bands, base, pyramids[0].shapes), transform)


_RULE_CHOICES = {"rule": DETAIL_RULES, "base_rule": BASE_RULES}


@register_algorithm(
    "laplacian",
    choices=_RULE_CHOICES,
    ranges=LEVELS_RANGE,
    citation="P. J. Burt, E. H. Adelson, IEEE Trans. Commun. 31(4), 1983",
)
def laplacian(sources, levels=4, rule="max-abs", base_rule="mean"):
    """Laplacian pyramid fusion (Burt & Adelson), w = [1 4 6 4 1]/16, exact reconstruction."""
    return fuse_pyramids(sources, LAPLACIAN, levels, rule, base_rule, "laplacian")


@register_algorithm(
    "gradient",
    choices=_RULE_CHOICES,
    ranges=LEVELS_RANGE,
    citation="P. J. Burt, R. J. Kolczynski, Proc. ICCV 1993, pp. 173-182",
)
def gradient(sources, levels=4, rule="max-abs", base_rule="mean"):
    """Gradient pyramid fusion (Burt & Kolczynski): four oriented second differences per level."""
    return fuse_pyramids(sources, GRADIENT, levels, rule, base_rule, "gradient")


@register_algorithm(
    "rolp",
    variants={"rockinger": {"select": "ratio"}, "toet": {"select": "ratio-1"}},
    choices={**_RULE_CHOICES, "select": RATIO_SELECTIONS},
    ranges=LEVELS_RANGE,
    citation="A. Toet, Pattern Recognit. Lett. 9(4), 1989, pp. 245-253",
)
def rolp(sources, levels=4, rule="max-abs", base_rule="mean", select="ratio"):
    """Ratio-of-low-pass pyramid fusion (Toet); the detail rule compares R or R − 1 by variant."""
    return fuse_pyramids(sources, ratio_transform(select), levels, rule, base_rule, "rolp")
