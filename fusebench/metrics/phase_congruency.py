"""Phase congruency of an image (docs/metrics.md): Kovesi's log-Gabor energy model, two generations.

:func:`phase_congruency` returns a :class:`PhaseCongruency` with the overall PC map, the
per-orientation maps, the maximum and minimum moments of the PC covariance and the orientation.

Presets
-------
``liu2007`` (default)
    Kovesi's ``phasecong2`` generation as used in Liu's thesis and toolbox (``myphasecong3.m``):
    Gaussian angular spread, noise threshold from the median of the smallest-scale energy squared
    propagated through the filter bank, spread width ΣA/(max A + ε)/nscale, moments with
    b = S_xy/norient, step by step as docs/metrics.md defines it. Where that definition and the
    MATLAB code differ, the definition is followed:

    - the low-pass filter is built on the same frequency grid as the log-Gabor filters and shifted
      with ``ifftshift``. The toolbox's ``lowpassfilter`` divides odd sizes by N instead of N − 1
      and centres with ``fftshift``, which puts it one sample off centre for odd sizes; even sizes
      are identical. ``lowpass_grid="toolbox"`` reproduces the toolbox's filter
      (:func:`lowpass_filter`): with it ``pblind_prime:liu2012`` matches ``metricZhao.m`` under
      Octave to ~1e-15 on odd sizes too, where the documented grid is 0.4–1.5 % off;
    - ``PC_o`` is defined as 0 where ΣA_o = 0 (MATLAB gives 0/0 = NaN there).

``kovesi2010``
    Kovesi's ``phasecong3``: raised-cosine angular spread (no ``dThetaOnSigma``), noise from the
    median of the smallest-scale amplitude with a geometric sum over scales, threshold
    max(T, ε) as in phasepack, width (ΣA/(max A + ε) − 1)/(nscale − 1), moments with
    b = 4·S_xy/norient, orientation from the summed odd-energy vector. ``phasepack.phasecong``
    (a port of phasecong3) is the test oracle. phasecong3 has no overall PC map; ``pc`` is the
    same normalised weighted energy as in ``liu2007`` (step 6).

Both presets take ``noiseMethod``: −1 median (default), −2 the mode of the smallest-scale
amplitude histogram (50 bins over [0, max], as phasecong3's ``rayleighmode``; phasepack bins over
[min, max]), ≥ 0 a fixed threshold used as T directly (no 1/1.7 rescaling in ``liu2007``).

Choices beyond the definition
--------------------------------
- ``orientation`` is in degrees in [0, 180], anticlockwise, not rounded (the MATLAB codes return
  ``round`` of it). ``liu2007``: the principal axis of the moments, atan2(b, a − c)/2, with this
  generation's b, as phasecong2's ``or``; ``kovesi2010``: phasecong3's feature orientation
  atan2(Σ sin φ_o ΣO_o, Σ cos φ_o ΣO_o).
- The moments follow the formula literally, so where PC = 0, M = ε/2 and m = −ε/2; in general
  M ≥ 0 and m ≥ −ε/2 (m ≥ 0 up to the ε in d).
- A constant image has no response (every filter is zero at zero frequency); it is returned
  without transforms so that FFT round-off cannot pose as structure: PC maps 0.
- The ε guards are absolute (1e-4), so PC is exactly invariant to a brightness offset but
  invariant to contrast scaling only where the responses are large against ε: 8- and 16-bit
  data in their native scale are unaffected; images scaled to [0, 1] differ measurably from the
  same image in 0–255 (see ``docs/performance.md``).

Computation
-----------
The image is real, so one ``rfft2`` gives its spectrum on the half plane. Each filter F is split
into its parts F_e and F_o that are symmetric and antisymmetric under k → −k; then
e = Re(ifft2(Î·F)) = irfft2(Î·F_e) and o = Im(ifft2(Î·F)) = irfft2(−i·Î·F_o): two real
inverse transforms on the half plane, together as costly as one complex transform on the full
plane but with contiguous real outputs (measured: also cheaper than one complex transform per
filter, whose interleaved output makes the per-pixel steps slower). The log-Gabor factor is
symmetric, so only the product P of the low-pass and the angular spread needs splitting (the
toolbox's low-pass is not symmetric for odd sizes); the filters' even and odd parts are the
log-Gabor factor times P's. The angular distance Δθ is θ − φ wrapped into [−π, π], which
equals the documented atan2 form up to rounding. With
f_s = Re(ifft2(F_s))·√(HW), Parseval gives Σ_x f_i f_j = Σ_k F_e,i F_e,j, so ``liu2007``'s
noise energy
N² = 2p(Σ_x Σ_s f_s² + 2 Σ_x Σ_{i<j} f_i f_j) = 2p Σ_k (Σ_s F_e,s)² comes from the filters, once
per shape; E_o uses Σ_s(e·φe + o·φo) = ((Σe)² + (Σo)²)/X. The filter bank of a shape and
parameter set is cached (:data:`FILTER_CACHE_BYTES`, :data:`CACHED_BANKS`; clear
with ``_cached_bank.cache_clear()``); larger banks are built one orientation at a time.

Orientations are dealt out to threads ("lanes", as many as CPUs while their working sets fit in
:data:`PARALLEL_EXTRA_BYTES`); a lane holds only the 2·nscale responses of the orientation in
hand and reuses its buffers. The per-pixel arithmetic runs in row blocks that stay in the CPU
cache. ``pc_orient``, ``M``, ``m`` and ``liu2007``'s orientation do not depend on the number of
threads; ``pc`` and ``kovesi2010``'s orientation add the lanes' partial sums, so they are
bit-identical for a given number of threads and differ between thread counts by rounding only.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import fft
from ..errors import InputError, ParameterError, UnknownNameError
from ..images import check_image
from .pc_presets import EPSILON, PRESETS, _Preset

LOWPASS_CUTOFF = 0.45
LOWPASS_ORDER = 15
#: Filter banks up to this size are kept (least recently used, a few shapes) for later images.
FILTER_CACHE_BYTES = 128 * 2**20
CACHED_BANKS = 4
#: Memory allowed for the working sets of parallel threads beyond the first.
PARALLEL_EXTRA_BYTES = 256 * 2**20
#: Pixels per block of the per-pixel arithmetic: its temporaries stay in the CPU's L2 cache,
#: and each NumPy call is long enough for parallel threads not to queue for the GIL.
BLOCK_ELEMENTS = 32768
MODE_HISTOGRAM_BINS = 50
THREADS_VARIABLE = "FUSEBENCH_THREADS"  # default thread count when set (see _available_cpus)


@dataclass(frozen=True, eq=False)
class PhaseCongruency:
    """Phase congruency maps of one image (read-only arrays, shared by the feature cache).

    Attributes
    ----------
    pc : ndarray, shape (H, W)
        Overall phase congruency Σ_o W_o·max(E_o − T_o, 0) / (Σ_o ΣA_o + ε), in [0, 1].
    pc_orient : ndarray, shape (norient, H, W)
        Per-orientation PC_o = W_o·max(E_o − T_o, 0) / ΣA_o (0 where ΣA_o = 0), in [0, 1].
        ``pc = Σ_o PC_o·ΣA_o / (Σ_o ΣA_o + ε)``: a weighted mean of the orientations.
    M, m : ndarray, shape (H, W)
        Maximum and minimum moments of the PC covariance (edge and corner strength).
    orientation : ndarray, shape (H, W)
        Degrees in [0, 180], anticlockwise; 0 is a vertical edge (see the module notes).
    preset : str
    params : mapping
        Every parameter of the preset with its value (defaults filled in).
    lowpass_grid : str
        The grid the low-pass filter was evaluated on (see :func:`lowpass_filter`).
    """

    pc: np.ndarray
    pc_orient: np.ndarray
    M: np.ndarray
    m: np.ndarray
    orientation: np.ndarray
    preset: str
    params: Mapping[str, float]
    lowpass_grid: str


# --- the filter bank ---------------------------------------------------------------------------


def frequency_grid(rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """Normalised frequency of each DFT index along the columns (x) and rows (y), step 1.

    Even N: (−N/2 … N/2 − 1)/N; odd N: (−(N−1)/2 … (N−1)/2)/(N − 1); then ``ifftshift`` so
    that index 0 holds zero frequency. The 2-D grid is their outer combination, r = √(x² + y²),
    θ = atan2(−y, x).

    Returns
    -------
    x : ndarray, shape (cols,)
    y : ndarray, shape (rows,)
    """
    return _axis_frequencies(cols), _axis_frequencies(rows)


def _axis_frequencies(size: int) -> np.ndarray:
    if size % 2:
        values = np.arange(-(size - 1) / 2, (size - 1) / 2 + 1) / (size - 1)
    else:
        values = np.arange(-size / 2, size / 2) / size
    return np.fft.ifftshift(values)


#: Where the low-pass is evaluated: the log-Gabor filters' grid (docs/metrics.md) or the toolbox's.
LOWPASS_GRIDS = ("filters", "toolbox")


def lowpass_filter(rows: int, cols: int, grid: str = "filters") -> np.ndarray:
    """The low-pass 1/(1 + (r/0.45)^30) by which every log-Gabor filter is multiplied, DFT order.

    ``"filters"`` (docs/metrics.md, phase congruency step 1): r on the log-Gabor filters' own grid
    (:func:`frequency_grid`). ``"toolbox"``: r on the grid of ``lowpassfilter`` in Liu's toolbox
    (``myphasecong3.m``, also in MEFB), per axis (j − ⌊N/2⌋)/N for j = 0 … N − 1 put in DFT
    order with ``fftshift``. For even N the two grids are equal. For odd N the toolbox divides by
    N instead of N − 1, and ``fftshift`` (which is not ``ifftshift`` for odd N) puts zero
    frequency at index N − 1: index k holds the frequency of index k + 1, so the toolbox's filter
    is one sample off centre and not symmetric under k → −k.

    Returns
    -------
    ndarray, shape (rows, cols)
    """
    if grid == "filters":
        x, y = frequency_grid(rows, cols)
    else:
        x, y = (np.fft.fftshift((np.arange(size) - size // 2) / size) for size in (cols, rows))
    radius = np.sqrt(x[np.newaxis, :] ** 2 + y[:, np.newaxis] ** 2)
    return 1 / (1 + (radius / LOWPASS_CUTOFF) ** (2 * LOWPASS_ORDER))


_FILTER_PARAMS = ("nscale", "norient", "minWaveLength", "mult", "sigmaOnf", "dThetaOnSigma")


@dataclass(frozen=True)
class _BankKey:
    """What the filters depend on: image shape, preset, filter parameters and low-pass grid."""

    shape: tuple[int, int]
    preset: str
    params: tuple[tuple[str, float], ...]
    lowpass_grid: str

    @property
    def half_plane_bytes(self) -> int:
        rows, cols = self.shape
        return rows * (cols // 2 + 1) * 8

    @property
    def nbytes(self) -> int:
        """Bytes of the materialised bank: an even and an odd half-plane filter per filter."""
        params = dict(self.params)
        return 2 * int(params["nscale"]) * int(params["norient"]) * self.half_plane_bytes


class _ScaleProducts(Sequence):
    """radial[s]·angular for each scale s, computed when accessed (for banks too large to keep)."""

    def __init__(self, radial: Sequence[np.ndarray], angular: np.ndarray):
        self._radial = radial
        self._angular = angular

    def __len__(self) -> int:
        return len(self._radial)

    def __getitem__(self, scale: int) -> np.ndarray:
        return self._radial[scale] * self._angular


@dataclass(frozen=True, eq=False)
class _OrientationFilters:
    """The filters of one orientation on the half plane (rows × (cols//2 + 1)).

    ``even[s]`` and ``odd[s]`` are the parts of scale s's filter that are symmetric and
    antisymmetric under k → −k; ``noise_gain`` = Σ_k(Σ_s F_e,s)² / Σ_k F_1² (full-plane sums).
    """

    angle: float
    even: Sequence[np.ndarray]
    odd: Sequence[np.ndarray]
    noise_gain: float


class _HalfPlaneGrid:
    """Radial log-Gabor filters and polar angles on the half plane of one image shape."""

    def __init__(self, key: _BankKey):
        rows, cols = key.shape
        self.params = dict(key.params)
        self.spread = PRESETS[key.preset].angular_spread
        x, y = frequency_grid(rows, cols)
        half = cols // 2 + 1
        # The angular spread and the low-pass are needed at k and at −k (index negation, exact
        # on the DFT grid).
        negated_cols, negated_rows = (-np.arange(half)) % cols, (-np.arange(rows)) % rows
        self.angles = tuple(
            np.arctan2(-column_y[:, np.newaxis], row_x[np.newaxis, :])
            for row_x, column_y in ((x[:half], y), (x[negated_cols], y[negated_rows]))
        )
        lowpass = lowpass_filter(rows, cols, key.lowpass_grid)
        self.lowpass = (lowpass[:, :half], lowpass[np.ix_(negated_rows, negated_cols)])

        radius = np.sqrt(x[np.newaxis, :half] ** 2 + y[:, np.newaxis] ** 2)
        radius[0, 0] = 1  # avoids ln 0 at zero frequency, where every filter is then set to 0
        log_radius = np.log(radius, out=radius)
        denominator = 2 * math.log(self.params["sigmaOnf"]) ** 2
        # the log-Gabor factors alone: they are symmetric under k → −k, the low-pass need not be
        self.radial = np.empty((self.params["nscale"], *radius.shape))
        for scale, radial in enumerate(self.radial):
            centre = 1 / (self.params["minWaveLength"] * self.params["mult"] ** scale)
            np.exp(-((log_radius - math.log(centre)) ** 2) / denominator, out=radial)
            radial[0, 0] = 0
        self.radial.flags.writeable = False
        # Full-plane sums of symmetric quantities from the half plane: every column except
        # 0 (and cols/2 for even cols) also stands for its mirror image.
        column_weights = np.full(half, 2.0)
        column_weights[0] = 1
        if cols % 2 == 0:
            column_weights[-1] = 1
        # Σ_k w·(Σ_s G_s·S_e)² and Σ_k w·G_1²·(S_e² + S_o²) are dot products with S_e², S_o²
        self.noise_weights = (column_weights * self.radial.sum(axis=0) ** 2).reshape(-1)
        self.smallest_weights = (column_weights * self.radial[0] ** 2).reshape(-1)

    def orientation(
        self, index: int, materialise: bool, out: np.ndarray | None = None
    ) -> _OrientationFilters:
        """Filters of orientation ``index`` (angle index·π/norient): arrays, or computed lazily.

        ``materialise`` computes them now, into ``out`` (shape (2, nscale, rows, half)) if given.
        """
        angle = index * math.pi / self.params["norient"]
        symmetric, antisymmetric = self._even_odd_parts(angle)
        symmetric_squared = np.square(symmetric).reshape(-1)
        noise_energy = np.dot(self.noise_weights, symmetric_squared)
        symmetric_squared += np.square(antisymmetric).reshape(-1)
        smallest_power = np.dot(self.smallest_weights, symmetric_squared)
        if materialise:
            if out is None:
                out = np.empty((2, *self.radial.shape))
            np.multiply(self.radial, symmetric, out=out[0])
            np.multiply(self.radial, antisymmetric, out=out[1])
            out.flags.writeable = False
            even, odd = out
        else:
            even = _ScaleProducts(self.radial, symmetric)
            odd = _ScaleProducts(self.radial, antisymmetric)
        # a smallest-scale filter without support (tiny images) sees no noise either
        noise_gain = float(noise_energy / smallest_power) if smallest_power > 0 else 0.0
        return _OrientationFilters(angle, even, odd, noise_gain)

    def _even_odd_parts(self, angle: float) -> tuple[np.ndarray, np.ndarray]:
        """(P(k) + P(−k))/2 and (P(k) − P(−k))/2 of P = low-pass × angular spread, in row blocks."""
        symmetric = np.empty(self.angles[0].shape)
        antisymmetric = np.empty_like(symmetric)
        for rows in _row_blocks(symmetric.shape):
            at_k, at_minus_k = (
                np.multiply(
                    self.spread(_angular_distance(theta[rows], angle), self.params), lowpass[rows]
                )
                for theta, lowpass in zip(self.angles, self.lowpass)
            )
            np.add(at_k, at_minus_k, out=symmetric[rows])
            np.subtract(at_k, at_minus_k, out=antisymmetric[rows])
        symmetric /= 2
        antisymmetric /= 2
        return symmetric, antisymmetric


def _angular_distance(theta: np.ndarray, angle: float) -> np.ndarray:
    """|Δθ|, the difference θ − φ wrapped into [−π, π], for θ in [−π, π] and φ in [0, π)."""
    distance = np.subtract(theta, angle)
    # a boolean mask times 2π: a masked (where=) add takes several times as long
    distance += np.multiply(np.less(distance, -math.pi), 2 * math.pi)
    return np.abs(distance, out=distance)


@functools.lru_cache(maxsize=CACHED_BANKS)
def _cached_bank(key: _BankKey) -> tuple[_OrientationFilters, ...]:
    grid = _HalfPlaneGrid(key)
    # one allocation for the whole bank: NumPy asks Linux to back it with huge pages, which
    # fault in faster than the pages of one array per filter
    bank = np.empty((int(dict(key.params)["norient"]), 2, *grid.radial.shape))
    return tuple(
        grid.orientation(index, materialise=True, out=filters) for index, filters in enumerate(bank)
    )


def _filter_source(key: _BankKey) -> Callable[[int], _OrientationFilters]:
    """Orientation index → its filters: from the cache for small banks, else built on demand."""
    if key.nbytes <= FILTER_CACHE_BYTES:
        return _cached_bank(key).__getitem__
    return functools.partial(_HalfPlaneGrid(key).orientation, materialise=False)


# --- the computation ---------------------------------------------------------------------------


def phase_congruency(
    image: np.ndarray,
    preset: str = "liu2007",
    *,
    lowpass_grid: str = "filters",
    workers: int | None = None,
    **params: Any,
) -> PhaseCongruency:
    """Phase congruency maps of a grey image (docs/metrics.md, "Phase congruency").

    Parameters
    ----------
    image : ndarray, shape (H, W)
        Grey image of any real dtype and scale, H, W ≥ 2. Convert colour images first.
    preset : {"liu2007", "kovesi2010"}
        ``liu2007``: Kovesi's phasecong2 generation as in Liu's thesis; ``kovesi2010``:
        phasecong3.
    lowpass_grid : {"filters", "toolbox"}
        Where the low-pass filter is evaluated (:func:`lowpass_filter`): ``"filters"``, the
        log-Gabor filters' grid (docs/metrics.md); ``"toolbox"``, the grid of ``lowpassfilter`` in
        Liu's ``myphasecong3.m``, which differs for odd sizes only.
    workers : int, optional
        Threads (default: the environment variable ``FUSEBENCH_THREADS`` if set, else the CPUs
        available to the process; fewer for large images, to bound memory). ``pc_orient``,
        ``M`` and ``m`` are identical for every value.
    **params
        nscale (4), norient (6), minWaveLength (3), mult (2.1), sigmaOnf (0.55),
        dThetaOnSigma (1.2, ``liu2007`` only), k (2), cutOff (0.5), g (10),
        noiseMethod (−1 median, −2 mode, ≥ 0 a fixed threshold).

    Returns
    -------
    PhaseCongruency

    Raises
    ------
    UnknownNameError
        Unknown preset, low-pass grid or parameter (the message lists the valid ones).
    ParameterError
        A parameter value out of range.
    InputError
        Not a 2-D real image of at least 2 × 2, or NaN/Inf values.
    """
    spec = PRESETS.get(preset)
    if spec is None:
        raise UnknownNameError(
            f"unknown phase congruency preset {preset!r}; valid: {', '.join(PRESETS)}"
        )
    if lowpass_grid not in LOWPASS_GRIDS:
        raise UnknownNameError(
            f"unknown low-pass grid {lowpass_grid!r}; valid: {', '.join(LOWPASS_GRIDS)}"
        )
    resolved = spec.resolve(params)
    image = check_image(image, "phase congruency input")
    if image.ndim != 2 or min(image.shape) < 2:
        raise InputError(
            f"phase congruency needs a 2-D image of at least 2 × 2, got shape {image.shape}"
        )
    key = _BankKey(
        image.shape,
        spec.name,
        tuple((name, resolved[name]) for name in _FILTER_PARAMS if name in resolved),
        lowpass_grid,
    )
    cpus = _available_cpus(workers)
    lanes = _lane_count(cpus, image.size, resolved)
    pc_orient = np.zeros((resolved["norient"], *image.shape))
    with ThreadPoolExecutor(lanes) as pool:
        if np.ptp(image) > 0:
            lane_sums = _orientation_passes(
                image, spec, resolved, key, cpus, lanes, pool, pc_orient
            )
        else:
            # No filter responds to zero frequency: a constant image has no response at all
            # (skipping the transforms keeps FFT round-off from posing as structure).
            lane_sums = [_Sums(image.shape, spec.orientation_from == "energy")]
        maps = [np.empty(image.shape) for _ in range(4)]
        list(
            pool.map(
                functools.partial(_combine_block, pc_orient, lane_sums, spec, maps),
                _row_blocks(image.shape),
            )
        )
    for array in (pc_orient, *maps):
        array.flags.writeable = False
    pc, maximum, minimum, orientation = maps
    return PhaseCongruency(
        pc=pc,
        pc_orient=pc_orient,
        M=maximum,
        m=minimum,
        orientation=orientation,
        preset=spec.name,
        params=resolved,
        lowpass_grid=lowpass_grid,
    )


def _available_cpus(workers: int | None) -> int:
    if workers is None:
        # the benchmark runner sets this in its worker processes: one thread each, so that
        # parallel workers do not compete for the cores and results do not vary with their count
        if os.environ.get(THREADS_VARIABLE):
            return _available_cpus(_threads_from_environment())
        if hasattr(os, "sched_getaffinity"):
            return len(os.sched_getaffinity(0))
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(
            f"phase congruency: workers must be a positive integer, got {workers!r}"
        )
    return workers


def _threads_from_environment() -> int:
    text = os.environ[THREADS_VARIABLE]
    try:
        return int(text)
    except ValueError:
        raise ParameterError(
            f"{THREADS_VARIABLE} must be a positive integer, got {text!r}"
        ) from None


def _lane_count(cpus: int, pixels: int, params: Mapping[str, float]) -> int:
    """Threads that share out the orientations: CPUs, capped by norient and by memory."""
    lane_bytes = (2 * params["nscale"] + 4) * pixels * 8  # responses, buffer, sums, scratch
    return max(1, min(cpus, params["norient"], 1 + PARALLEL_EXTRA_BYTES // lane_bytes))


class _Sums:
    """One lane's sums over its orientations: weighted energy, ΣA, (kovesi2010) ΣO vector."""

    def __init__(self, shape: tuple[int, int], with_energy_vector: bool):
        self.energy = np.zeros(shape)
        self.amplitude = np.zeros(shape)
        self.energy_vector = (np.zeros(shape), np.zeros(shape)) if with_energy_vector else ()


def _orientation_passes(
    image: np.ndarray,
    spec: _Preset,
    params: Mapping[str, float],
    key: _BankKey,
    cpus: int,
    lanes: int,
    pool: ThreadPoolExecutor,
    pc_orient: np.ndarray,
) -> list[_Sums]:
    """PC of every orientation into ``pc_orient``; returns each lane's sums.

    Orientations are dealt out round-robin to the lanes, one thread each; a lane reuses its
    buffers from one orientation to the next.
    """
    spectrum = fft.rfft2(image, workers=cpus)
    odd_spectrum = spectrum * -1j
    filters_of = _filter_source(key)

    def run(lane: int) -> _Sums:
        worker = _Lane(spectrum, odd_spectrum, spec, params, image.shape)
        for index in range(lane, params["norient"], lanes):
            worker.add_orientation(filters_of(index), pc_orient[index])
        return worker.sums

    return list(pool.map(run, range(lanes)))


class _Lane:
    """One thread's orientations: transforms, noise threshold and per-pixel arithmetic."""

    def __init__(
        self,
        spectrum: np.ndarray,
        odd_spectrum: np.ndarray,
        spec: _Preset,
        params: Mapping[str, float],
        shape: tuple[int, int],
    ):
        self.spectrum, self.odd_spectrum = spectrum, odd_spectrum
        self.spec, self.params, self.shape = spec, params, shape
        self.buffer = np.empty_like(spectrum)
        self.even: list = [None] * params["nscale"]
        self.odd: list = [None] * params["nscale"]
        self.sums = _Sums(shape, spec.orientation_from == "energy")
        self.blocks = _row_blocks(shape)
        block_rows = self.blocks[0].stop - self.blocks[0].start
        self.scratch = np.empty((_BLOCK_TEMPORARIES, block_rows, shape[1]))

    def add_orientation(self, filters: _OrientationFilters, pc_out: np.ndarray) -> None:
        """PC of one orientation into ``pc_out``, its sums into :attr:`sums`."""
        for scale in range(self.params["nscale"]):
            self._respond(self.even, scale, self.spectrum, filters.even[scale])
            self._respond(self.odd, scale, self.odd_spectrum, filters.odd[scale])
        threshold = self._noise_threshold(filters.noise_gain)
        for rows in self.blocks:
            scratch = self.scratch[:, : rows.stop - rows.start]
            _orientation_block(
                [e[rows] for e in self.even],
                [o[rows] for o in self.odd],
                threshold,
                self.spec,
                self.params,
                filters.angle,
                pc_out[rows],
                self.sums,
                rows,
                scratch,
            )

    def _respond(
        self, responses: list, scale: int, spectrum: np.ndarray, half_filter: np.ndarray
    ) -> None:
        """responses[scale] = irfft2(spectrum·half_filter), transformed in the lane's buffer."""
        np.multiply(spectrum, half_filter, out=self.buffer)
        # Release the previous orientation's response first so that the allocator hands its
        # pages to the new one: touching fresh pages costs nearly as much as the row pass.
        responses[scale] = None
        responses[scale] = fft.irfft2(self.buffer, self.shape, overwrite_x=True)

    def _noise_threshold(self, noise_gain: float) -> float:
        """T_o from the smallest scale's responses (step 4; phasecong3 for kovesi2010)."""
        method = self.params["noiseMethod"]
        if method >= 0:
            return method
        even, odd = self.even[0], self.odd[0]
        # |EO|² in the transform buffer's memory, free now and at least as large
        energy_squared = self.buffer.view(np.float64).reshape(-1)[: even.size].reshape(even.shape)
        for rows in self.blocks:
            odd_squared = np.multiply(
                odd[rows], odd[rows], out=self.scratch[0, : rows.stop - rows.start]
            )
            np.multiply(even[rows], even[rows], out=energy_squared[rows])
            energy_squared[rows] += odd_squared
        if method == -2:
            sigma = _rayleigh_mode(np.sqrt(energy_squared, out=energy_squared))
        else:
            sigma = _median_rayleigh_sigma(energy_squared, self.spec.median_of_squares)
        return self.spec.threshold(sigma, noise_gain, self.params)


def _row_blocks(shape: tuple[int, ...]) -> list[slice]:
    rows, cols = shape
    step = max(1, BLOCK_ELEMENTS // cols)
    return [slice(start, min(start + step, rows)) for start in range(0, rows, step)]


def _median_rayleigh_sigma(energy_squared: np.ndarray, median_of_squares: bool) -> float:
    """Rayleigh σ of the amplitude from the median (reorders ``energy_squared`` in place).

    A Rayleigh amplitude has median σ√(ln 4) and its square the median 2σ² ln 2. ``liu2007``
    takes the median of |EO|² (μ_n = −median/ln ½ = 2σ²), phasecong3 the median of |EO|; they
    differ only in averaging the two middle values of an even count.
    """
    values = energy_squared.reshape(-1)
    upper_index = values.size // 2
    values.partition(upper_index)
    upper = float(values[upper_index])
    lower = upper if values.size % 2 else float(values[:upper_index].max())
    if median_of_squares:
        return math.sqrt((lower + upper) / 2 / math.log(4))
    return (math.sqrt(lower) + math.sqrt(upper)) / 2 / math.sqrt(math.log(4))


def _rayleigh_mode(amplitude: np.ndarray) -> float:
    """Centre of the fullest of 50 histogram bins over [0, max] (phasecong3's ``rayleighmode``)."""
    top = float(amplitude.max())
    if top == 0:
        return 0.0
    counts, edges = np.histogram(amplitude, bins=MODE_HISTOGRAM_BINS, range=(0, top))
    peak = int(np.argmax(counts))
    return float(edges[peak] + edges[peak + 1]) / 2


_BLOCK_TEMPORARIES = 7


def _orientation_block(
    even: list[np.ndarray],
    odd: list[np.ndarray],
    threshold: float,
    spec: _Preset,
    params: Mapping[str, float],
    angle: float,
    pc_out: np.ndarray,
    sums: _Sums,
    rows: slice,
    scratch: np.ndarray,
) -> None:
    """Steps 3, 5 and 6 for a block of rows of one orientation, added into ``sums``.

    ``scratch`` holds the block's temporaries (_BLOCK_TEMPORARIES arrays of the block's shape).
    """
    sum_even, sum_odd, sum_amplitude, max_amplitude, deviation, amplitude, work = scratch
    _sum(even, out=sum_even)
    _sum(odd, out=sum_odd)
    for scale, (e, o) in enumerate(zip(even, odd)):
        np.multiply(e, e, out=amplitude)
        amplitude += np.multiply(o, o, out=work)
        np.sqrt(amplitude, out=amplitude)
        if scale:
            sum_amplitude += amplitude
            np.maximum(max_amplitude, amplitude, out=max_amplitude)
        else:
            np.copyto(sum_amplitude, amplitude)
            np.copyto(max_amplitude, amplitude)
        # |e·φo − o·φe| times X, with the mean phase vector φ = (Σe, Σo)/X
        np.multiply(e, sum_odd, out=amplitude)
        amplitude -= np.multiply(o, sum_even, out=work)
        if scale:
            deviation += np.abs(amplitude, out=amplitude)
        else:
            np.abs(amplitude, out=deviation)
    if sums.energy_vector:
        sums.energy_vector[0][rows] += np.multiply(sum_odd, math.cos(angle), out=work)
        sums.energy_vector[1][rows] += np.multiply(sum_odd, math.sin(angle), out=work)
    # E = Σ_s(e·φe + o·φo − |e·φo − o·φe|) = ((Σe)² + (Σo)² − deviation)/X, X = √(...) + ε
    energy = np.multiply(sum_even, sum_even, out=sum_even)
    energy += np.multiply(sum_odd, sum_odd, out=work)
    norm = np.sqrt(energy, out=work)
    norm += EPSILON
    energy -= deviation
    energy /= norm
    energy -= threshold
    np.maximum(energy, 0, out=energy)
    # W = 1/(1 + exp((cutOff − width)·g)), width = (ratio − offset)/(nscale − offset) with
    # ratio = ΣA/(max A + ε): the exponent is one multiply-add of the ratio.
    divisor = params["nscale"] - spec.width_offset
    exponent = np.add(max_amplitude, EPSILON, out=max_amplitude)
    np.divide(sum_amplitude, exponent, out=exponent)
    exponent *= -params["g"] / divisor
    exponent += params["g"] * (params["cutOff"] + spec.width_offset / divisor)
    denominator = np.exp(exponent, out=exponent)
    denominator += 1
    weighted = np.divide(energy, denominator, out=energy)
    sums.energy[rows] += weighted
    sums.amplitude[rows] += sum_amplitude
    # PC_o = weighted/ΣA; where ΣA = 0 every response and so the energy is 0, and PC_o = 0
    np.divide(
        weighted, np.maximum(sum_amplitude, np.finfo(float).tiny, out=sum_amplitude), out=pc_out
    )


def _sum(arrays: list[np.ndarray], out: np.ndarray) -> np.ndarray:
    """Σ arrays into ``out``, added in list order."""
    if len(arrays) == 1:
        np.copyto(out, arrays[0])
    else:
        np.add(arrays[0], arrays[1], out=out)
    for array in arrays[2:]:
        out += array
    return out


def _combine_block(
    pc_orient: np.ndarray,
    lane_sums: list[_Sums],
    spec: _Preset,
    maps: list[np.ndarray],
    rows: slice,
) -> None:
    """pc, M, m and orientation for a block of rows (steps 6 and 7).

    a = Σ_o (PC_o cos φ_o)²/(norient/2), c = Σ_o (PC_o sin φ_o)²/(norient/2) and
    b = xy_factor·Σ_o (PC_o cos φ_o)(PC_o sin φ_o)/norient are one product of a matrix with PC_o².
    The lanes' sums are added in lane order.
    """
    pc, maximum, minimum, orientation = (array[rows] for array in maps)
    energy = _sum([sums.energy[rows] for sums in lane_sums], out=np.empty_like(pc))
    amplitude = _sum([sums.amplitude[rows] for sums in lane_sums], out=np.empty_like(pc))
    amplitude += EPSILON
    np.divide(energy, amplitude, out=pc)

    norient, _, cols = pc_orient.shape
    angles = np.arange(norient) * math.pi / norient
    weights = np.stack(
        [
            np.cos(angles) ** 2 / (norient / 2),
            np.sin(angles) ** 2 / (norient / 2),
            np.cos(angles) * np.sin(angles) * (spec.xy_factor / norient),
        ]
    )
    squared = np.square(pc_orient[:, rows]).reshape(norient, -1)
    # einsum's own loop, not BLAS: this runs on the PC's threads already, and a BLAS product per
    # block started BLAS's threads on top of them (12 against 0.24 ms a block under load)
    a, c, b = np.einsum("wo,on->wn", weights, squared).reshape(3, -1, cols)
    # d = √(b² + (a − c)²) + ε, M = (a + c + d)/2, m = (a + c − d)/2
    difference = np.subtract(a, c, out=energy)
    trace = np.add(a, c, out=a)
    d = np.square(b, out=c)
    d += np.square(difference, out=amplitude)
    np.sqrt(d, out=d)
    d += EPSILON
    np.add(trace, d, out=maximum)
    maximum /= 2
    np.subtract(trace, d, out=minimum)
    minimum /= 2
    flags = np.empty(pc.shape, dtype=bool)
    if spec.orientation_from == "moments":
        axis = np.arctan2(b, difference, out=orientation)
        axis /= 2
        _mod_period(np.degrees(axis, out=axis), 180, flags, scratch=c)
    else:
        vector_x = _sum([sums.energy_vector[0][rows] for sums in lane_sums], out=energy)
        vector_y = _sum([sums.energy_vector[1][rows] for sums in lane_sums], out=amplitude)
        direction = _mod_period(
            np.arctan2(vector_y, vector_x, out=orientation), math.pi, flags, scratch=vector_x
        )
        np.degrees(direction, out=orientation)


def _mod_period(
    angles: np.ndarray, period: float, flags: np.ndarray, scratch: np.ndarray
) -> np.ndarray:
    """``angles`` in [−period, period] to np.mod(angles, period), in place, bit for bit.

    np.mod's general division and masked (``where=``) ufuncs take several times as long as
    adding the period times boolean masks.
    """
    shift = np.multiply(np.less(angles, 0, out=flags), period, out=scratch)
    np.greater_equal(angles, period, out=flags)
    angles += shift
    angles -= np.multiply(flags, period, out=shift)
    return angles
