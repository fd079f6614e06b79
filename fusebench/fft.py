"""The Fourier transforms fusebench computes, on SciPy, ducc0 or pyFFTW.

Phase congruency, the perceptual metrics (``qcb``, ``qcv``) and ``fmi``'s DCT feature transform
through this module. Three backends give the same results to rounding (the tests hold them to
1e-12 of SciPy's):

``scipy``
    :mod:`scipy.fft` (pocketfft), always installed.
``ducc0``
    ducc0's FFTs, the successor of pocketfft (GPL-2.0-or-later; ``pip install
    'fusebench[fast]'``).
``pyfftw``
    FFTW through pyFFTW (whose wheels contain FFTW, GPL-2.0-or-later). Each problem (shape,
    type, axes, threads) is planned once with ``FFTW_MEASURE``; FFTW's wisdom then gives every
    later call its plan in microseconds, made on the caller's arrays, so results never share
    memory with pyFFTW's buffers and threads can transform in parallel.

The automatic choice (:data:`AUTOMATIC_ORDER`) is the first installed of ducc0, pyFFTW and
SciPy: ducc0 was the faster of the two fast ones on the development machine
(docs/performance.md). The environment variable ``FUSEBENCH_FFT`` forces one;
:func:`set_backend` and :func:`use_backend` set that variable, so that the worker processes a
run starts inherit the choice.

>>> import numpy as np
>>> from fusebench import fft
>>> with fft.use_backend("scipy"):
...     fft.current_backend()
...     np.round(fft.irfft2(fft.rfft2(np.eye(3)), s=(3, 3)), 12)
'scipy'
array([[1., 0., 0.],
       [0., 1., 0.],
       [0., 0., 1.]])

The steerable pyramid (pyrtools) calls NumPy's FFT inside pyrtools and stays on it.
"""

from __future__ import annotations

import difflib
import functools
import math
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib import import_module, metadata
from typing import Any

import numpy as np

from .errors import FuseBenchError, UnknownNameError

BACKENDS = ("scipy", "ducc0", "pyfftw")
#: Tried in this order when no backend is forced: the first one installed is used.
AUTOMATIC_ORDER = ("ducc0", "pyfftw", "scipy")
BACKEND_VARIABLE = "FUSEBENCH_FFT"
# the distribution whose version the provenance records, and what installs it
_DISTRIBUTIONS = {"scipy": "scipy", "ducc0": "ducc0", "pyfftw": "pyFFTW"}
_INSTALLED_BY = {"scipy": "scipy", "ducc0": "'fusebench[fast]'", "pyfftw": "pyFFTW"}


class _SciPy:
    """:mod:`scipy.fft`."""

    name = "scipy"

    def __init__(self) -> None:
        import scipy.fft

        self.fft = scipy.fft

    def rfft2(self, x: np.ndarray, s: Sequence[int] | None, workers: int) -> np.ndarray:
        return self.fft.rfft2(x, s=s, workers=workers)

    def irfft2(
        self, x: np.ndarray, s: Sequence[int], workers: int, overwrite_x: bool
    ) -> np.ndarray:
        if not overwrite_x:
            return self.fft.irfft2(x, s=s, workers=workers)
        # the columns in place, then the rows: irfft2 allocates a complex temporary, and
        # touching its fresh pages costs more than the second call
        columns = self.fft.ifft(x, n=s[0], axis=-2, workers=workers, overwrite_x=True)
        return self.fft.irfft(columns, n=s[1], axis=-1, workers=workers, overwrite_x=True)

    def dctn(self, x: np.ndarray, workers: int) -> np.ndarray:
        return self.fft.dctn(x, norm="ortho", workers=workers)

    def next_fast_len(self, n: int, real: bool) -> int:
        return int(self.fft.next_fast_len(n, real=real))


class _Ducc0:
    """ducc0.fft: ``inorm=2`` divides an inverse by N, as SciPy's.

    One thread per transform, whatever ``workers`` says: ducc0 (like FFTW) splits a transform
    differently for each thread count, and the last bits of the result follow the split
    (r2c of a 512 × 512 image: 4e-12 between one and two threads). SciPy's threads take whole
    1-D transforms, so its results do not depend on them; with one thread neither do these, and
    phase congruency still spreads its orientations over threads.
    """

    name = "ducc0"

    def __init__(self) -> None:
        import ducc0

        self.fft = ducc0.fft

    def rfft2(self, x: np.ndarray, s: Sequence[int] | None, workers: int) -> np.ndarray:
        return self.fft.r2c(_fitted(_real(x), s), axes=(-2, -1), nthreads=1)

    def irfft2(
        self, x: np.ndarray, s: Sequence[int], workers: int, overwrite_x: bool
    ) -> np.ndarray:
        return self.fft.c2r(
            _fitted(_complex(x), (s[0], s[1] // 2 + 1)),
            axes=(-2, -1),
            lastsize=s[1],
            forward=False,
            inorm=2,
            allow_overwriting_input=overwrite_x,
            nthreads=1,
        )

    def dctn(self, x: np.ndarray, workers: int) -> np.ndarray:
        return self.fft.dct(_real(x), type=2, inorm=1, nthreads=1)  # inorm=1: orthonormal

    def next_fast_len(self, n: int, real: bool) -> int:
        return int(self.fft.good_size(n, real))


class _PyFFTW:
    """pyFFTW's FFTW objects, planned once per problem (see the module notes).

    One thread per transform, as :class:`_Ducc0` and for the same reason.
    """

    name = "pyfftw"
    effort = "FFTW_MEASURE"

    def __init__(self) -> None:
        import pyfftw

        self.pyfftw = pyfftw

    def rfft2(self, x: np.ndarray, s: Sequence[int] | None, workers: int) -> np.ndarray:
        x = _fitted(_real(x), s)
        out = self._empty((*x.shape[:-1], x.shape[-1] // 2 + 1), _complex_type(x.dtype))
        return self._execute(x, out, (-2, -1), "FFTW_FORWARD")

    def irfft2(
        self, x: np.ndarray, s: Sequence[int], workers: int, overwrite_x: bool
    ) -> np.ndarray:
        half_plane = _fitted(_complex(x), (s[0], s[1] // 2 + 1))
        if not (overwrite_x and half_plane.flags.writeable):
            # FFTW's complex-to-real transforms overwrite their input
            half_plane = np.array(half_plane)
        out = self._empty((*half_plane.shape[:-1], s[1]), half_plane.real.dtype)
        return self._execute(half_plane, out, (-2, -1), "FFTW_BACKWARD")

    def dctn(self, x: np.ndarray, workers: int) -> np.ndarray:
        x = _real(x)
        out = self._empty(x.shape, x.dtype)
        axes = tuple(range(x.ndim))
        self._execute(x, out, axes, ["FFTW_REDFT10"] * x.ndim)
        # FFTW's REDFT10 is 2·Σ x_n cos(πk(2n + 1)/2N): orthonormal with 1/√(2N) per axis and a
        # further 1/√2 on each axis's first coefficient
        out *= 1 / math.sqrt(math.prod(2 * size for size in x.shape))
        for axis in axes:
            out[(slice(None),) * axis + (0,)] /= math.sqrt(2)
        return out

    def next_fast_len(self, n: int, real: bool) -> int:
        return int(self.pyfftw.next_fast_len(n))

    def _empty(self, shape: tuple[int, ...], dtype: Any) -> np.ndarray:
        return self.pyfftw.empty_aligned(shape, dtype=dtype)

    def _execute(
        self, x: np.ndarray, out: np.ndarray, axes: tuple[int, ...], direction: Any
    ) -> np.ndarray:
        """Transform ``x`` into ``out`` with a plan made for these two arrays, scaled as SciPy's."""
        fftw = self.pyfftw.FFTW

        def plan(flags: tuple[str, ...], source: np.ndarray, target: np.ndarray) -> Any:
            return fftw(source, target, axes=axes, direction=direction, flags=flags, threads=1)

        try:
            transform = plan((self.effort, "FFTW_WISDOM_ONLY"), x, out)
        except RuntimeError:
            # First time for this problem: measuring overwrites the arrays, so it measures on
            # scratch ones, whose plan goes into FFTW's wisdom. Should their alignment differ
            # from the caller's, FFTW_ESTIMATE plans without touching the data.
            plan((self.effort,), np.empty_like(x), np.empty_like(out))
            try:
                transform = plan((self.effort, "FFTW_WISDOM_ONLY"), x, out)
            except RuntimeError:
                transform = plan(("FFTW_ESTIMATE",), x, out)
        transform(normalise_idft=True)
        return out


def _real(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x)
    return x if x.dtype in (np.float32, np.float64) else x.astype(np.float64)


def _complex(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x)
    return x if x.dtype in (np.complex64, np.complex128) else x.astype(np.complex128)


def _complex_type(real_type: np.dtype) -> np.dtype:
    return np.result_type(real_type, np.complex64)


def _fitted(x: np.ndarray, shape: Sequence[int] | None) -> np.ndarray:
    """``x`` cut or zero-padded to ``shape`` on its last two axes (SciPy's ``s``)."""
    if shape is None:
        return x
    for axis, size in zip((-2, -1), shape):
        x = _fitted_axis(x, axis, size)
    return x


def _fitted_axis(x: np.ndarray, axis: int, size: int) -> np.ndarray:
    if x.shape[axis] == size:
        return x
    shape = list(x.shape)
    shape[axis] = size
    fitted = np.zeros(shape, dtype=x.dtype)
    kept = min(size, x.shape[axis])
    index = [slice(None)] * x.ndim
    index[axis] = slice(0, kept)
    fitted[tuple(index)] = x[tuple(index)]
    return fitted


_CLASSES = {"scipy": _SciPy, "ducc0": _Ducc0, "pyfftw": _PyFFTW}


@functools.cache
def _loaded(name: str | None) -> _SciPy | _Ducc0 | _PyFFTW:
    """The backend called ``name`` (None: the automatic choice), imported once."""
    if name is None:  # the first installed of AUTOMATIC_ORDER; the last, SciPy, always is
        for candidate in AUTOMATIC_ORDER[:-1]:
            try:
                return _loaded(candidate)
            except FuseBenchError:
                pass
        return _loaded(AUTOMATIC_ORDER[-1])
    if name not in _CLASSES:
        close = difflib.get_close_matches(str(name), BACKENDS, n=1)
        hint = f"did you mean {close[0]}? " if close else ""
        raise UnknownNameError(
            f"unknown FFT backend {name!r} ({BACKEND_VARIABLE}): {hint}"
            f"choose from {', '.join(BACKENDS)}"
        )
    try:
        return _CLASSES[name]()
    except ImportError:
        raise FuseBenchError(
            f"FFT backend {name} is not installed: pip install {_INSTALLED_BY[name]}, "
            f"or unset {BACKEND_VARIABLE}"
        ) from None


def _backend() -> _SciPy | _Ducc0 | _PyFFTW:
    return _loaded(os.environ.get(BACKEND_VARIABLE, "").strip().lower() or None)


def set_backend(name: str | None) -> None:
    """Use the backend ``name`` from now on (None: the automatic choice).

    It sets (or removes) ``FUSEBENCH_FFT`` in this process's environment, so that the worker
    processes a run starts afterwards use it too.

    Raises
    ------
    UnknownNameError
        ``name`` is not one of :data:`BACKENDS`.
    FuseBenchError
        The backend is not installed.
    """
    if name is None:
        os.environ.pop(BACKEND_VARIABLE, None)
        return
    name = name.strip().lower()
    _loaded(name)
    os.environ[BACKEND_VARIABLE] = name


@contextmanager
def use_backend(name: str | None) -> Iterator[None]:
    """Use the backend ``name`` inside the ``with`` block (None: the automatic choice).

    The previous choice (``FUSEBENCH_FFT`` set or not) is restored afterwards.
    """
    previous = os.environ.get(BACKEND_VARIABLE)
    set_backend(name)
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop(BACKEND_VARIABLE, None)
        else:
            os.environ[BACKEND_VARIABLE] = previous


def current_backend() -> str:
    """The name of the backend transforms use now."""
    return _backend().name


def backend_record() -> dict[str, str | None]:
    """The current backend and its installed version, as runs record them."""
    name = current_backend()
    try:
        version: str | None = metadata.version(_DISTRIBUTIONS[name])
    except metadata.PackageNotFoundError:  # imported from a source tree
        version = getattr(import_module(name), "__version__", None)
    return {"backend": name, "version": version}


def rfft2(x: np.ndarray, s: Sequence[int] | None = None, *, workers: int = 1) -> np.ndarray:
    """2-D FFT of a real array over its last two axes, the half plane (as :func:`scipy.fft.rfft2`).

    ``s`` cuts or zero-pads the input first; ``workers`` is the number of SciPy's threads (the
    fast backends transform on one, so that no result depends on the thread count).
    """
    return _backend().rfft2(x, s, workers)


def irfft2(
    x: np.ndarray, s: Sequence[int], *, workers: int = 1, overwrite_x: bool = False
) -> np.ndarray:
    """Inverse of :func:`rfft2` with output shape ``s``, divided by N (:func:`scipy.fft.irfft2`).

    ``overwrite_x`` allows the transform to overwrite ``x`` (faster: no copy, no temporary).
    """
    return _backend().irfft2(x, s, workers, overwrite_x)


def dctn(x: np.ndarray, *, workers: int = 1) -> np.ndarray:
    """Orthonormal DCT-II over every axis (:func:`scipy.fft.dctn` with ``norm="ortho"``)."""
    return _backend().dctn(x, workers)


def next_fast_len(n: int, real: bool = False) -> int:
    """The smallest length ≥ n that the current backend transforms quickly."""
    return _backend().next_fast_len(n, real)
