"""Sliding-window statistics shared by the metric families (docs/metrics.md, "Windows").

Windows slide at stride 1 (:class:`Window`): the 11×11 Gaussian window of Wang's ``ssim_index.m``
(``fspecial('gaussian', 11, 1.5)``, :func:`gaussian_filter`; ``ssim``, ``fssim``, ``fblind``,
``pblind_prime``, Piella's ``liu2012``) or a box of uniform weights (:func:`box_sums`; 8×8 for
Piella's index, 5×5 for the ``pref`` rule). :func:`local_moments` computes one image's local mean
and variance; :func:`local_covariance` combines two images' moments with one more filter, so an
image compared with several others (the fused image with every source) is filtered once.

Moments are biased, σ² = E[x²] − μ² and σ_xy = E[xy] − μ_x μ_y, as ``ssim_index.m``. Every map
returned here is C-contiguous: arithmetic between C- and Fortran-ordered arrays runs several
times slower.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import as_strided, sliding_window_view
from scipy import ndimage

from ..errors import InputError, ParameterError
from .features import FeatureCache

WINDOW_SIZE = 11
WINDOW_SIGMA = 1.5


def _gaussian_kernel(size: int, sigma: float) -> np.ndarray:
    """1-D factor of MATLAB's ``fspecial('gaussian', size, sigma)``, normalised to sum 1.

    The 2-D window is separable (exp(−(u² + v²)/2σ²) is the outer product of two 1-D Gaussians).
    fspecial also zeroes values below eps·max; for 11 taps at σ = 1.5 the smallest is ~1.5e-5 of
    the maximum, so that step changes nothing.
    """
    offsets = np.arange(size) - (size - 1) / 2
    kernel = np.exp(-(offsets**2) / (2 * sigma**2))
    return kernel / kernel.sum()


GAUSSIAN_KERNEL = _gaussian_kernel(WINDOW_SIZE, WINDOW_SIGMA)


# --- filters -------------------------------------------------------------------------------------

# Output rows per matrix product in the column pass of gaussian_filter (fastest of 8–64). Kernels
# longer than 11 taps take 8: with 16 the product's inner dimension (16 + taps − 1) reaches 32,
# which ran up to 2× slower for the 17-tap kernel (OpenBLAS, AMD EPYC). Any block gives the same
# values: the band's zeros add exact zeros.
_COLUMN_BLOCK = 16
_LONG_KERNEL_COLUMN_BLOCK = 8
_LONG_KERNEL_TAPS = 12


def _band_matrix(kernel: np.ndarray, rows: int, step: int = 1) -> np.ndarray:
    """The banded matrix whose row i is ``kernel`` shifted by i·``step``.

    Its shape is ``rows`` × ((``rows`` − 1)·``step`` + taps); its product with as many consecutive
    image rows correlates them with ``kernel`` down the columns, keeping every ``step``-th output
    row.
    """
    band = np.zeros((rows, (rows - 1) * step + kernel.size))
    for row in range(rows):
        band[row, row * step : row * step + kernel.size] = kernel
    return band


@functools.lru_cache(maxsize=16)
def _cached_band(kernel: tuple[float, ...], step: int = 1) -> np.ndarray:
    block = _COLUMN_BLOCK if len(kernel) < _LONG_KERNEL_TAPS else _LONG_KERNEL_COLUMN_BLOCK
    return _band_matrix(np.array(kernel), block, step)


def gaussian_filter(image: np.ndarray, shape: str = "valid") -> np.ndarray:
    """``filter2(fspecial('gaussian', 11, 1.5), image, shape)``: the local Gaussian-weighted mean.

    :func:`separable_filter` with :data:`GAUSSIAN_KERNEL`.

    Parameters
    ----------
    image : ndarray of float64, shape (H, W)
    shape : {"valid", "same"}
        As MATLAB's ``filter2``: ``"valid"`` keeps the (H − 10) × (W − 10) windows lying wholly
        inside the image (which must be at least 11×11); ``"same"`` keeps H × W, the image
        zero-padded beyond its border.

    Returns
    -------
    ndarray, C-contiguous
    """
    return separable_filter(image, GAUSSIAN_KERNEL, shape)


def separable_filter(
    image: np.ndarray, kernel: np.ndarray, shape: str = "valid", step: int = 1
) -> np.ndarray:
    """``filter2(outer(kernel, kernel), image, shape)`` for an odd-length 1-D ``kernel``.

    Two 1-D passes: along the rows by ``ndimage.correlate1d``, then down the columns as
    products of a band matrix with overlapping blocks of rows (BLAS does this pass about 3×
    faster than ``correlate1d``, whose column pass reads strided). Agrees with the 2-D
    correlation to round-off (~1e-15 relative).

    Parameters
    ----------
    image : ndarray of float64, shape (H, W)
    kernel : ndarray, shape (taps,)
    shape : {"valid", "same"}
        As :func:`gaussian_filter`.
    step : int
        Keep every ``step``-th row and column of the result, from the first (the filtered image
        ``[::step, ::step]``, the same values): the column pass computes only those.

    Returns
    -------
    ndarray, C-contiguous
    """
    taps = kernel.size
    margin = taps // 2
    band = _cached_band(tuple(float(value) for value in kernel), step)
    block = band.shape[0]
    rows, cols = image.shape
    out_rows = -(-(rows - 2 * margin if shape == "valid" else rows) // step)
    blocks = -(-out_rows // block)
    top = margin if shape == "same" else 0
    # The row pass goes into a buffer with zero rows around it: the zero padding of 'same', and
    # the rows a last, partial block reads beyond the image (the band's zeros meet them too).
    padded = np.empty((max((blocks * block - 1) * step + taps, top + rows), cols))
    padded[:top] = 0.0
    padded[top + rows :] = 0.0
    ndimage.correlate1d(image, kernel, axis=1, mode="constant", output=padded[top : top + rows])
    if shape == "valid":
        padded = padded[:, margin : cols - margin]
    if step > 1:
        padded = np.ascontiguousarray(padded[:, ::step])  # BLAS needs unit column stride
    row_step, col_step = padded.strides
    row_blocks = as_strided(
        padded,
        (blocks, band.shape[1], padded.shape[1]),
        (row_step * block * step, row_step, col_step),
        writeable=False,
    )
    return np.matmul(band, row_blocks).reshape(-1, padded.shape[1])[:out_rows]


def _sliding_runs(
    values: np.ndarray,
    length: int,
    axis: int,
    combine: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    """``combine`` reduced over every run of ``length`` consecutive entries along ``axis``.

    Built by doubling: runs of 1, 2, 4, … entries, combined by the binary digits of ``length``,
    so about log2(length) array operations. Every output combines its own inputs directly (no
    running total): with ``np.add`` a run of integers sums exactly and a run of zeros to exactly
    0; with ``np.logical_or`` it tells whether a run holds a True value.

    Returns
    -------
    ndarray
        ``values`` shortened to n − length + 1 along ``axis`` (the runs lying inside).
    """

    def part(array: np.ndarray, start: int, stop: int | None) -> np.ndarray:
        index = [slice(None)] * array.ndim
        index[axis] = slice(start, stop)
        return array[tuple(index)]

    count = values.shape[axis] - length + 1
    reduced = None
    offset, width, runs = 0, 1, values  # runs: ``width`` consecutive entries combined
    remaining = length
    while True:
        if remaining & 1:
            piece = part(runs, offset, offset + count)
            reduced = piece if reduced is None else combine(reduced, piece)
            offset += width
        remaining >>= 1
        if not remaining:
            return reduced
        runs = combine(part(runs, 0, -width), part(runs, width, None))
        width *= 2


def box_sums(image: np.ndarray, size: int) -> np.ndarray:
    """Sums over every ``size`` × ``size`` window lying wholly inside ``image`` (stride 1).

    Exact for integer values; the round-off otherwise stays that of direct sums of a few terms.

    Returns
    -------
    ndarray, shape (H − size + 1, W − size + 1)
    """
    rows = image.shape[0] - size + 1
    if image.ndim != 2 or rows <= _BOX_BLOCK or image.shape[1] < size:
        along_rows = _sliding_runs(image, size, axis=1, combine=np.add)
        return _sliding_runs(along_rows, size, axis=0, combine=np.add)
    # The same sums, a block of output rows at a time: the intermediate runs of a block stay in
    # the processor's cache instead of making full-image passes through memory.
    out = None
    for start in range(0, rows, _BOX_BLOCK):
        stop = min(start + _BOX_BLOCK, rows)
        block = image[start : stop + size - 1]
        along_rows = _sliding_runs(block, size, axis=1, combine=np.add)
        sums = _sliding_runs(along_rows, size, axis=0, combine=np.add)
        if out is None:
            out = np.empty((rows, sums.shape[1]), dtype=sums.dtype)
        out[start:stop] = sums
    return out


# Output rows per block in box_sums (a block's runs, ~70 rows of a 768-wide image, fit in L2).
_BOX_BLOCK = 64


def any_in_windows(mask: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """True for every ``rows`` × ``cols`` window lying inside ``mask`` that holds a True value."""
    along_rows = _sliding_runs(mask, cols, axis=1, combine=np.logical_or)
    return _sliding_runs(along_rows, rows, axis=0, combine=np.logical_or)


def flat_windows(image: np.ndarray, size: int) -> np.ndarray:
    """True for every ``size`` × ``size`` window (valid, stride 1) whose values are all equal.

    A window is flat when no horizontally or vertically adjacent pair inside it differs: an
    exact test, where a computed variance leaves round-off.
    """
    across = image[:, 1:] != image[:, :-1]
    down = image[1:, :] != image[:-1, :]
    return ~(any_in_windows(across, size, size - 1) | any_in_windows(down, size - 1, size))


# --- GNU Octave's round-off in flat windows ------------------------------------------------------


@functools.lru_cache(maxsize=4)
def octave_gaussian_window(size: int = WINDOW_SIZE, sigma: float = WINDOW_SIGMA) -> np.ndarray:
    """``ssim_index.m``'s Gaussian window under GNU Octave, bit for bit.

    ``fspecial('gaussian', size, sigma)`` (the image package's), divided by its ``sum(sum(·))``
    once more. Octave sums sequentially and takes glibc's ``exp``; ``math.exp`` is that ``exp``
    (NumPy's may differ by an ulp). The window is returned read-only.
    """
    offsets = [index - (size - 1) / 2 for index in range(size)]
    window = np.array(
        [[math.exp(-(row**2 + col**2) / (2 * sigma**2)) for col in offsets] for row in offsets]
    )
    window /= _sequential_sum(window.ravel(order="F"))  # fspecial: f /= sum (f(:))
    columns = [_sequential_sum(column) for column in window.T]
    window /= _sequential_sum(columns)  # ssim_index.m: window/sum(sum(window))
    window.setflags(write=False)
    return window


def _sequential_sum(values) -> float:
    total = 0.0
    for value in values:
        total += float(value)
    return total


def _octave_variance(patches: np.ndarray, window: np.ndarray) -> np.ndarray:
    """E[x²] − μ² of windows in the additions of Octave's ``filter2``.

    ``patches`` has the window's axes first (shape (k, k, ...)). Products ``weight · value`` are
    added one by one, from 0, the kernel's columns last to first and in each its rows last to
    first, no fused multiply-add.
    """
    mean = np.zeros(patches.shape[2:])
    mean_square = np.zeros(patches.shape[2:])
    for col in reversed(range(window.shape[1])):
        for row in reversed(range(window.shape[0])):
            values = patches[row, col]
            mean += window[row, col] * values
            mean_square += window[row, col] * (values * values)
    mean_square -= mean * mean
    return mean_square


def octave_flat_variance(levels: np.ndarray, window: np.ndarray) -> np.ndarray:
    """E[x²] − μ² of flat windows at ``levels`` as GNU Octave's ``filter2`` computes it.

    That is, its round-off, exactly ('valid' windows, Octave 7.3 with reference BLAS): Octave's
    ``conv2`` ('valid', liboctave's ``dconv2i``) adds ``weight · value`` products one by one in a
    fixed order (:func:`_octave_variance`; the kernel ``filter2`` flips back, last column and
    row first). In a flat window that order alone decides the round-off: −2.3e-13 at level 40,
    2.2e-11 at 200, exactly 0 at some levels.

    Parameters
    ----------
    levels : ndarray
        The windows' values.
    window : ndarray, shape (k, k)
        The weights (:func:`octave_gaussian_window`).

    Returns
    -------
    ndarray, the shape of ``levels``
    """
    levels = np.asarray(levels, dtype=np.float64)
    return _octave_variance(np.broadcast_to(levels, window.shape + levels.shape), window)


# Windows per block in octave_window_variance (a block's patches take 8 MB).
_PATCH_BLOCK = 8192


def octave_window_variance(
    image: np.ndarray, rows: np.ndarray, cols: np.ndarray, window: np.ndarray
) -> np.ndarray:
    """E[x²] − μ² of chosen 'valid' windows as GNU Octave's ``filter2`` computes them.

    The additions of :func:`octave_flat_variance` on each window's own values: exactly Octave's
    result, round-off included. It costs a few µs per window, so it serves the few windows where
    that round-off matters.

    Parameters
    ----------
    image : ndarray, shape (H, W)
    rows, cols : ndarray of int
        Top-left pixels of the windows.
    window : ndarray, shape (k, k)

    Returns
    -------
    ndarray, shape (len(rows),)
    """
    view = sliding_window_view(image, window.shape)
    out = np.empty(len(rows))
    for start in range(0, len(rows), _PATCH_BLOCK):
        block = slice(start, start + _PATCH_BLOCK)
        # window axes first: each of the k² additions then reads one contiguous row
        patches = np.ascontiguousarray(np.moveaxis(view[rows[block], cols[block]], 0, -1))
        out[block] = _octave_variance(patches, window)
    return out


# --- windows and moments -------------------------------------------------------------------------


@dataclass(frozen=True)
class Window:
    """A square window sliding over an image at stride 1.

    Attributes
    ----------
    kind : {"gaussian", "box"}
        ``"gaussian"``: the ``ssim`` window, 11×11, σ = 1.5; ``"box"``: uniform weights.
    size : int
        Side (11 for the Gaussian window).
    shape : {"valid", "same"}
        ``"valid"``: the windows lying wholly inside the image; ``"same"`` (Gaussian only): one
        window per pixel, the image zero-padded, as MATLAB's ``filter2``.
    """

    kind: str
    size: int
    shape: str = "valid"

    def __post_init__(self):
        if self.kind not in ("gaussian", "box"):
            raise ParameterError(f"window kind must be 'gaussian' or 'box', not {self.kind!r}")
        if self.shape not in ("valid", "same"):
            raise ParameterError(f"shape must be 'valid' or 'same', not {self.shape!r}")
        if self.kind == "gaussian" and self.size != WINDOW_SIZE:
            raise ParameterError(f"the Gaussian window is {WINDOW_SIZE}×{WINDOW_SIZE}")
        if self.kind == "box" and self.shape != "valid":
            raise ParameterError("box windows are 'valid' only")

    @classmethod
    def gaussian(cls, shape: str = "valid") -> Window:
        """The ``ssim`` Gaussian window (11×11, σ = 1.5), ``'valid'`` or ``'same'``."""
        return cls("gaussian", WINDOW_SIZE, shape)

    @classmethod
    def box(cls, size: int) -> Window:
        """A uniform ``size``×``size`` window ('valid' only)."""
        return cls("box", size)

    def mean(self, image: np.ndarray) -> np.ndarray:
        """The window's weighted mean at every position (C-contiguous)."""
        if self.kind == "gaussian":
            return gaussian_filter(image, self.shape)
        # exact for integer images whenever size² is a power of two (8×8)
        return box_sums(image, self.size) / (self.size * self.size)


@dataclass(frozen=True)
class LocalMoments:
    """Local mean and variance of one image at every window position.

    Attributes
    ----------
    image : ndarray of float64
        The image described, C-contiguous (not copied when it already is; like every array given
        to the feature cache it must not change afterwards). Cross moments need it.
    window : Window
    mean : ndarray
        Local mean μ.
    variance : ndarray
        E[x²] − μ². Where the window is flat the subtraction leaves a round-off of either sign
        (~1e-16·E[x²]): clamp at 0 before a square root. With exact flat detection it is
        exactly 0 there and never negative.
    flat : ndarray of bool or None
        Windows whose values are all equal, when detected exactly (else None).
    """

    image: np.ndarray
    window: Window
    mean: np.ndarray
    variance: np.ndarray
    flat: np.ndarray | None = None

    def window_rows(self, rows: slice) -> LocalMoments:
        """The moments of the windows in ``rows``, with the image rows those windows cover.

        ``rows`` are consecutive rows of 'valid' windows. Filters of such a block
        (:func:`local_covariance`) give exactly those rows of the whole image's filters when
        ``rows.start`` is a multiple of 16 (:data:`MAP_BLOCK` is): box sums always, Gaussian
        filters because :func:`separable_filter`'s column blocks then start at the same rows.
        """
        if self.window.shape != "valid":
            raise ParameterError("blocks of window rows need 'valid' windows")
        image_rows = slice(rows.start, rows.stop + self.window.size - 1)
        return LocalMoments(
            self.image[image_rows],
            self.window,
            self.mean[rows],
            self.variance[rows],
            None if self.flat is None else self.flat[rows],
        )


# Window rows per block in map_in_blocks (a multiple of separable_filter's column blocks, 16 or 8).
MAP_BLOCK = 64


def map_in_blocks(compute: Callable[[slice], np.ndarray], shape: tuple[int, ...]) -> np.ndarray:
    """The map of ``shape`` whose rows ``rows`` are ``compute(rows)``, a block of rows at a time.

    A map of window values computed a block at a time (with :meth:`LocalMoments.window_rows`)
    keeps its intermediates in the processor's cache, where whole-image temporaries pass through
    memory; the values are the same.
    """
    out = np.empty(shape)
    for start in range(0, shape[0], MAP_BLOCK):
        rows = slice(start, min(start + MAP_BLOCK, shape[0]))
        out[rows] = compute(rows)
    return out


def local_moments(image: np.ndarray, window: Window, exact_flat: bool = False) -> LocalMoments:
    """:class:`LocalMoments` of an image (integer images are converted: x² must not overflow).

    Parameters
    ----------
    image : ndarray, shape (H, W)
    window : Window
    exact_flat : bool
        Detect flat windows exactly (:func:`flat_windows`; 'valid' windows only) and give them
        variance (and, in :func:`local_covariance`, covariance) exactly 0; clamp round-off below 0
        elsewhere. Without it the moments are ``ssim_index.m``'s, round-off included.

    Raises
    ------
    InputError
        A non-2-D image, or one smaller than a 'valid' window.
    """
    image = np.ascontiguousarray(image, dtype=np.float64)
    size = window.size
    if image.ndim != 2:
        raise InputError(f"{size}×{size} windows need 2-D images, got shape {image.shape}")
    if window.shape == "valid" and min(image.shape) < size:
        raise InputError(
            f"a {image.shape[0]}×{image.shape[1]} image is smaller than the "
            f"{size}×{size} window: 'valid' windows need at least {size}×{size}"
        )
    mean = window.mean(image)
    variance = window.mean(image * image)
    variance -= mean * mean
    moments = LocalMoments(image, window, mean, variance)
    return with_exact_flat(moments) if exact_flat else moments


def with_exact_flat(moments: LocalMoments) -> LocalMoments:
    """The same moments with flat windows detected exactly (``local_moments``' ``exact_flat``).

    The mean is shared, the variance copied: ``moments`` is left as it is.
    """
    if moments.window.shape != "valid":
        raise ParameterError("exact flat detection needs 'valid' windows")
    flat = flat_windows(moments.image, moments.window.size)
    variance = np.maximum(moments.variance, 0.0)
    variance[flat] = 0.0
    return LocalMoments(moments.image, moments.window, moments.mean, variance, flat)


def cached_moments(
    features: FeatureCache, image: np.ndarray, window: Window, exact_flat: bool = False
) -> LocalMoments:
    """:func:`local_moments` of an image through the feature cache.

    Feature ``"window_moments"``; with ``exact_flat``, ``"flat_window_moments"`` derived from
    it, so the metrics wanting either kind of one window (``fssim`` and Piella's ``liu2012``)
    filter each image once.
    """
    if not exact_flat:
        return features.get("window_moments", local_moments, image, window=window)
    return features.get(
        "flat_window_moments",
        lambda image, window: with_exact_flat(cached_moments(features, image, window)),
        image,
        window=window,
    )


def local_covariance(first: LocalMoments, second: LocalMoments) -> np.ndarray:
    """E[xy] − μ_x μ_y at every window position; exactly 0 where either window is known flat.

    Raises
    ------
    InputError
        Moments of images of different shapes or of different windows.
    """
    if first.image.shape != second.image.shape:
        raise InputError(f"images differ in shape: {first.image.shape} and {second.image.shape}")
    if first.window != second.window:
        raise InputError(f"moments of different windows: {first.window} and {second.window}")
    covariance = first.window.mean(first.image * second.image)
    covariance -= first.mean * second.mean
    for moments in (first, second):
        if moments.flat is not None:
            covariance[moments.flat] = 0.0
    return covariance
