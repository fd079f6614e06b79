"""Phase congruency speed and memory, side by side with phasepack (run as a script, not a test).

    python benchmarks/bench_phase_congruency.py [--repeats 15] [--skip-memory] [--skip-profile]
    python benchmarks/bench_phase_congruency.py --cpu-time   # CPU time, on a shared machine

Times ``phasepack.phasecong(image, nscale=4)`` and fusebench's ``kovesi2010`` and ``liu2007`` on
the same 512×512 float64 image (scikit-image's camera) in one process, with the same parameters
(phasepack's default nscale is 5; both sides use 4). The calls are interleaved, so that a change
of machine load hits every contender alike, and the median of the repeats is reported.

phasepack takes pyFFTW's ``fft2``/``ifft2`` when pyFFTW is installed and SciPy's ``fftpack``
otherwise; it is timed with ``fftpack`` (the baseline of the figures in docs/performance.md) and,
when pyFFTW is installed, with pyFFTW as well.

fusebench is timed with each installed FFT backend (:mod:`fusebench.fft`)
- warm: the filter bank of the shape is in its cache (the case for every image of a run after
  the first), with the default threads and with ``workers=1`` (one core);
- cold: the filter cache cleared before the call (default threads, automatic backend).

It prints the time of phase congruency's transforms alone with each backend, the agreement of
``kovesi2010`` with phasepack, where one core's time goes (the module's stages timed inside warm
``workers=1`` calls on the automatic backend, and the cold filter-bank build) and, in a
subprocess per preset and backend (so that nothing else counts), the peak resident memory
(``ru_maxrss``) of PC on a 4096×4096 float64 image, including the interpreter and the image.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from contextlib import contextmanager

import numpy as np
from skimage import data

from fusebench import fft
from fusebench.errors import FuseBenchError
from fusebench.metrics import phase_congruency as pc_module
from fusebench.metrics.phase_congruency import EPSILON, phase_congruency

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # phasepack warns that pyfftw is missing
    import phasepack

    phasepack_module = importlib.import_module("phasepack.phasecong")
    from scipy import fftpack

MEMORY_PROBE = """
import json, resource, sys, time
import numpy as np
from fusebench.metrics.phase_congruency import phase_congruency
image = np.random.default_rng(0).uniform(0, 255, (4096, 4096))
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
start = time.perf_counter()
phase_congruency(image, sys.argv[1])
print(json.dumps({"seconds": time.perf_counter() - start, "before_kib": before,
                  "peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def installed_backends() -> list[str]:
    """The FFT backends of :mod:`fusebench.fft` that are installed here, SciPy's first."""
    found = []
    for name in fft.BACKENDS:
        try:
            with fft.use_backend(name):
                found.append(name)
        except FuseBenchError:
            pass
    return found


@contextmanager
def phasepack_on_fftpack():
    """phasepack's transforms taken from scipy.fftpack for the duration (as without pyFFTW)."""
    chosen = phasepack_module.fft2, phasepack_module.ifft2
    phasepack_module.fft2, phasepack_module.ifft2 = fftpack.fft2, fftpack.ifft2
    try:
        yield
    finally:
        phasepack_module.fft2, phasepack_module.ifft2 = chosen


BASELINE = "phasepack(nscale=4), fftpack"


def contenders(image: np.ndarray, backends: list[str]) -> dict:
    """name → zero-argument call; the ``cold`` ones (last) clear the filter cache first."""

    def on_fftpack():
        with phasepack_on_fftpack():
            return phasepack.phasecong(image, nscale=4)

    def warm(preset, backend, **options):
        def call():
            with fft.use_backend(backend):
                return phase_congruency(image, preset, **options)

        return call

    def cold(preset):
        def call():
            pc_module._cached_bank.cache_clear()
            return phase_congruency(image, preset)

        return call

    calls = {BASELINE: on_fftpack}
    if phasepack_module.fft2 is not fftpack.fft2:
        calls["phasepack(nscale=4), pyfftw"] = lambda: phasepack.phasecong(image, nscale=4)
    for backend in backends:
        for preset in ("kovesi2010", "liu2007"):
            calls[f"{preset} warm, {backend}"] = warm(preset, backend)
            calls[f"{preset} warm, workers=1, {backend}"] = warm(preset, backend, workers=1)
    calls[f"kovesi2010 cold, {fft.current_backend()}"] = cold("kovesi2010")
    calls[f"liu2007 cold, {fft.current_backend()}"] = cold("liu2007")
    return calls


def time_interleaved(
    image: np.ndarray, repeats: int, backends: list[str], clock: Callable[[], float]
) -> dict[str, list[float]]:
    """Rounds of one call per contender; each round starts with both filter banks cached."""
    calls = contenders(image, backends)
    for call in calls.values():  # warm-up: imports, FFT plans
        call()
    seconds = {name: [] for name in calls}
    for _ in range(repeats):
        for preset in ("kovesi2010", "liu2007"):  # refill the cache the cold runs cleared
            phase_congruency(image, preset)
        for name, call in calls.items():
            start = clock()
            call()
            seconds[name].append(clock() - start)
    return seconds


def transforms(backend: str, spectrum: np.ndarray, half_filter: np.ndarray, count: int) -> None:
    """``count`` of phase congruency's transforms: spectrum × filter, irfft2 in place."""
    buffer = np.empty_like(spectrum)
    shape = (spectrum.shape[0], spectrum.shape[0])
    with fft.use_backend(backend):
        for _ in range(count):
            np.multiply(spectrum, half_filter, out=buffer)
            fft.irfft2(buffer, shape, overwrite_x=True)


def transform_times(
    backends: list[str], repeats: int, clock: Callable[[], float]
) -> dict[tuple[int, str], tuple[float, float]]:
    """(size, backend) → (median ms of 48 warm transforms, ms of the first at a new size).

    One thread; sizes 512 (the spectra stream through memory) and 128 (they stay in cache,
    48 × 8 transforms); the first call of a size includes planning (pyFFTW).
    """
    rng = np.random.default_rng(0)
    results = {}
    for size, count in ((512, 48), (128, 48 * 8)):
        spectrum = rng.standard_normal((size, size // 2 + 1)) * (1 + 1j)
        half_filter = rng.standard_normal(spectrum.shape)
        first = {}
        for backend in backends:
            start = clock()
            transforms(backend, spectrum, half_filter, 1)
            first[backend] = clock() - start
        seconds = {backend: [] for backend in backends}
        for _ in range(repeats):
            for backend in backends:
                start = clock()
                transforms(backend, spectrum, half_filter, count)
                seconds[backend].append(clock() - start)
        for backend in backends:
            median = statistics.median(seconds[backend])
            results[size, backend] = (median * 1e3, first[backend] * 1e3)
    return results


def agreement(image: np.ndarray) -> dict[str, float]:
    """Largest absolute differences between kovesi2010 and phasepack, map by map."""
    maximum, minimum, orientation, _, pc_orient, responses, _ = phasepack.phasecong(image, nscale=4)
    pc_orient = np.array(pc_orient)
    amplitude = np.array([sum(np.abs(eo) for eo in scales) for scales in responses])
    pc = (pc_orient * amplitude).sum(axis=0) / (amplitude.sum(axis=0) + EPSILON)
    ours = phase_congruency(image, "kovesi2010")
    turn = np.abs(ours.orientation - orientation) % 180
    return {
        "pc_orient": float(np.abs(ours.pc_orient - pc_orient).max()),
        "pc (from phasepack's PC and |EO|)": float(np.abs(ours.pc - pc).max()),
        "M": float(np.abs(ours.M - maximum).max()),
        "m": float(np.abs(ours.m - minimum).max()),
        "orientation (degrees; phasepack rounds)": float(np.minimum(turn, 180 - turn).max()),
    }


STAGES = {
    "transforms (spectrum × filter, 2 real inverse FFTs per filter)": ("_Lane", "_respond"),
    "noise threshold (|EO|² of the smallest scale, median)": ("_Lane", "_noise_threshold"),
    "per-pixel energy, spread weight and PC_o": (None, "_orientation_block"),
    "overall PC, moments, orientation": (None, "_combine_block"),
}


def stage_profile(
    image: np.ndarray, preset: str, repeats: int, clock: Callable[[], float]
) -> tuple[float, dict, float]:
    """Warm one-core call time, the time of each stage in it and the cold bank build (ms).

    The stages are timed by wrapping the module's functions for the duration of the profile;
    each figure is the median over the calls, so that a passing load counts least.
    """
    call_totals = dict.fromkeys(STAGES, 0.0)
    originals = []
    for stage, (owner_name, attribute) in STAGES.items():
        owner = getattr(pc_module, owner_name) if owner_name else pc_module
        original = getattr(owner, attribute)
        originals.append((owner, attribute, original))

        def timed(*args, _original=original, _stage=stage, **kwargs):
            start = clock()
            try:
                return _original(*args, **kwargs)
            finally:
                call_totals[_stage] += clock() - start

        setattr(owner, attribute, timed)
    wholes, stages = [], {stage: [] for stage in STAGES}
    try:
        phase_congruency(image, preset, workers=1)  # fills the filter cache
        for _ in range(repeats):
            call_totals.update(dict.fromkeys(call_totals, 0.0))
            start = clock()
            phase_congruency(image, preset, workers=1)
            wholes.append(clock() - start)
            for stage, total in call_totals.items():
                stages[stage].append(total)
    finally:
        for owner, attribute, original in originals:
            setattr(owner, attribute, original)
    builds = []
    for _ in range(repeats):
        pc_module._cached_bank.cache_clear()
        start = clock()
        pc_module._cached_bank(bank_key(image.shape, preset))
        builds.append(clock() - start)
    return (
        statistics.median(wholes) * 1e3,
        {stage: statistics.median(times) * 1e3 for stage, times in stages.items()},
        statistics.median(builds) * 1e3,
    )


def bank_key(shape: tuple[int, int], preset: str) -> pc_module._BankKey:
    """The filter cache's key for ``preset`` at its defaults, as phase_congruency forms it."""
    params = pc_module.PRESETS[preset].resolve({})
    return pc_module._BankKey(
        shape,
        preset,
        tuple((name, params[name]) for name in pc_module._FILTER_PARAMS if name in params),
        "filters",
    )


def peak_memory(preset: str, backend: str) -> dict:
    output = subprocess.run(
        [sys.executable, "-c", MEMORY_PROBE, preset],
        check=True,
        capture_output=True,
        text=True,
        env={**os.environ, fft.BACKEND_VARIABLE: backend},
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--skip-memory", action="store_true")
    parser.add_argument("--skip-profile", action="store_true")
    parser.add_argument(
        "--cpu-time",
        action="store_true",
        help="time the process's CPU time (all threads) instead of the wall clock: for one-core "
        "figures on a machine shared with other jobs",
    )
    args = parser.parse_args()
    clock = time.process_time if args.cpu_time else time.perf_counter

    image = data.camera().astype(np.float64)
    backends = installed_backends()
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(
        f"image {image.shape[0]}×{image.shape[1]} float64, {cpus} CPU(s), "
        f"numpy {np.__version__}, FFT backends {', '.join(backends)} (automatic: "
        f"{fft.current_backend()}), {args.repeats} interleaved repeats (median, min)"
    )
    seconds = time_interleaved(image, args.repeats, backends, clock)
    baseline = statistics.median(seconds[BASELINE])
    for name, values in seconds.items():
        median = statistics.median(values)
        print(
            f"  {name:38s} {median * 1e3:8.1f} ms  (min {min(values) * 1e3:6.1f})"
            f"  phasepack/this {baseline / median:5.2f}×"
        )

    print("phase congruency's transforms alone, one thread (spectrum × filter, irfft2 in place):")
    for (size, backend), (median, first) in transform_times(backends, args.repeats, clock).items():
        count = 48 if size == 512 else 48 * 8
        print(
            f"  {size}×{size}, {count} transforms, {backend:6s} {median:7.1f} ms"
            f"  (the first at this size: {first:6.1f} ms)"
        )

    print("kovesi2010 vs phasepack, largest absolute difference:")
    for name, value in agreement(image).items():
        print(f"  {name:42s} {value:.2e}")

    if not args.skip_profile:
        print(
            f"one core (workers=1), warm, {fft.current_backend()}, median ms per call "
            "(stages timed inside the calls):"
        )
        for preset in ("liu2007", "kovesi2010"):
            whole, stages, build = stage_profile(image, preset, args.repeats, clock)
            print(f"  {preset}: {whole:.1f} ms")
            for stage, ms in stages.items():
                print(f"    {stage:64s} {ms:6.1f}")
            print(
                f"    {'other (input checks, rfft2, allocation, threads; by difference)':64s} "
                f"{whole - sum(stages.values()):6.1f}"
            )
            print(f"    {'cold calls only: building the filter bank':64s} {build:6.1f}")

    if not args.skip_memory:
        print(
            "peak resident memory, 4096×4096 float64 "
            "(a subprocess each, interpreter and image included):"
        )
        for backend in backends:
            for preset in ("liu2007", "kovesi2010"):
                probe = peak_memory(preset, backend)
                print(
                    f"  {preset:10s} {backend:6s} peak {probe['peak_kib'] / 2**20:5.2f} GiB "
                    f"(before the call {probe['before_kib'] / 2**20:4.2f} GiB), "
                    f"{probe['seconds']:5.1f} s"
                )


if __name__ == "__main__":
    main()
