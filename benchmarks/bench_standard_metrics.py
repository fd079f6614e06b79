"""Time the field's standard metric set on one 768 × 576 pair, on one core.

Usage::

    python benchmarks/bench_standard_metrics.py [--repeats 5] [--variant default]
    python benchmarks/bench_standard_metrics.py --cddfuse path/to/MMIF-CDDFuse   # + the evaluator
    python benchmarks/bench_standard_metrics.py --cpu-time   # CPU time, on a shared machine

For each metric of :data:`STANDARD_SET` (the ``--variant`` of each, where it has one, else its
default) it reports the median time of one ``fusebench.score`` call with the sources' features
already in the feature cache and a fused image the cache has not seen (its own intermediates are
computed in the call) — what each further method of a benchmark costs — against the 50 ms budget,
and their sum against the 0.5 s budget for the whole set.

With ``--cddfuse`` (a checkout of github.com/Zhaozixiang1228/MMIF-CDDFuse; its
``utils/Evaluator.py`` needs opencv-python, scikit-learn and scikit-image in this environment), the
evaluator's metrics and fusebench's ``cddfuse`` variants run side by side on the same grey images,
one call each per repeat, and the ratio of the totals is the speed-up (target ≥ 20×), with the
largest difference of the values.
"""

from __future__ import annotations

import os

# One core: the process is pinned to CPU 0 and the BLAS pools are sized 1 before numpy starts.
for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import fusebench  # noqa: E402
from fusebench.metrics.features import FeatureCache  # noqa: E402
from fusebench.registry import METRICS  # noqa: E402

METRIC_BUDGET = 0.050
SET_BUDGET = 0.5
HEIGHT, WIDTH = 576, 768
STANDARD_SET = (
    "en",
    "sd",
    "sf",
    "ag",
    "ei",
    "ce",
    "mi_qu",
    "nmi",
    "fmi",
    "qncie",
    "te",
    "qsf",
    "qm",
    "qc",
    "qy",
    "qcb",
    "qcv",
    "vif",
    "scd",
    "cc",
    "psnr_sources",
    "rmse_sources",
    "ssim_sources",
    "qabf",
    "mef_ssim",
)
# the evaluator's method → fusebench's metric (its cddfuse variant)
CDDFUSE_PAIRS = {
    "EN": "en",
    "SD": "sd",
    "SF": "sf",
    "AG": "ag",
    "MI": "mi_qu",
    "SCD": "scd",
    "VIFF": "vif",
    "Qabf": "qabf",
    "SSIM": "ssim_sources",
    "MSE": "mse_sources",
    "CC": "cc",
    "PSNR": "psnr_sources",
}


def median_seconds(call, repeats: int, clock=time.perf_counter) -> float:
    times = []
    for repeat in range(repeats):
        start = clock()
        call(repeat)
        times.append(clock() - start)
    return statistics.median(times)


def the_pair() -> tuple[list[np.ndarray], list[np.ndarray]]:
    """A generated 768 × 576 infrared/visible pair and distinct fused images of it (grey, 8-bit)."""
    sample = fusebench.load_dataset("irvis", size=WIDTH, seed=3)[0]
    sources = [np.ascontiguousarray(source[:HEIGHT]) for source in sample.sources]
    base = fusebench.fuse(sources, "laplacian")
    rng = np.random.default_rng(0)
    fused = [np.clip(np.round(base + rng.normal(0, 0.5, base.shape)), 0, 255) for _ in range(12)]
    return sources, fused


def time_set(sources, fused, variant: str, repeats: int, clock) -> None:
    print(
        f"one call, {WIDTH} × {HEIGHT}, sources' features cached (median of {repeats}; "
        f"budget {METRIC_BUDGET * 1e3:.0f} ms):"
    )
    total = 0.0
    for name in STANDARD_SET:
        if name not in METRICS.names():
            print(f"  {name:14s} not registered")
            continue
        variants = [p.variant for p in METRICS if p.name == name]
        spec = f"{name}:{variant}" if variant in variants else name
        features = FeatureCache()
        fusebench.score(spec, fused[-1], sources=sources, features=features)  # sources' features
        seconds = median_seconds(
            lambda i, spec=spec, features=features: fusebench.score(
                spec, fused[i], sources=sources, features=features
            ),
            repeats,
            clock,
        )
        total += seconds
        print(f"  {spec:22s} {seconds * 1e3:8.1f} ms  ({seconds / METRIC_BUDGET:4.2f} of budget)")
    print(
        f"  {'whole set':22s} {total * 1e3:8.1f} ms  ({total / SET_BUDGET:4.2f} of "
        f"{SET_BUDGET:g} s)"
    )


def compare_with_cddfuse(checkout: Path, sources, fused, repeats: int, clock) -> None:
    spec = importlib.util.spec_from_file_location(
        "cddfuse_evaluator", checkout / "utils" / "Evaluator.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    evaluator = module.Evaluator
    # the evaluator reads images as float32 (image_read_cv2); its variants compute the same way
    a, b = (source.astype(np.float32) for source in sources)
    evaluated = [image.astype(np.float32) for image in fused]
    print(f"\nMMIF-CDDFuse's Evaluator against the cddfuse variants (median of {repeats}):")
    ours_total = theirs_total = 0.0
    for method, name in CDDFUSE_PAIRS.items():
        one_image = method in ("EN", "SD", "SF", "AG")
        args = (lambda f: (f,)) if one_image else (lambda f: (f, a, b))
        try:
            theirs = median_seconds(
                lambda i, method=method, args=args: getattr(evaluator, method)(*args(evaluated[i])),
                repeats,
                clock,
            )
        except Exception as exc:  # e.g. its SSIM on today's scikit-image (float without data_range)
            print(f"  {method:5s} evaluator fails here: {type(exc).__name__}: {exc}")
            continue
        features = FeatureCache()
        fusebench.score(f"{name}:cddfuse", fused[-1], sources=sources, features=features)
        ours = median_seconds(
            lambda i, name=name, features=features: fusebench.score(
                f"{name}:cddfuse", fused[i], sources=sources, features=features
            ),
            repeats,
            clock,
        )
        difference = abs(
            getattr(evaluator, method)(*args(evaluated[0]))
            - fusebench.score(f"{name}:cddfuse", fused[0], sources=sources)
        )
        ours_total, theirs_total = ours_total + ours, theirs_total + theirs
        print(
            f"  {method:5s} evaluator {theirs * 1e3:8.1f} ms  fusebench {ours * 1e3:7.1f} ms  "
            f"{theirs / ours:6.1f}×  |difference| {difference:.1e}"
        )
    print(
        f"  total evaluator {theirs_total:.2f} s, fusebench {ours_total:.3f} s: "
        f"{theirs_total / ours_total:.1f}× faster"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--variant",
        default="default",
        help="variant to time where a metric has it (default, vifb, mefb, liu2012, cddfuse)",
    )
    parser.add_argument(
        "--cddfuse",
        type=Path,
        metavar="CHECKOUT",
        help="an MMIF-CDDFuse checkout, to time its Evaluator side by side",
    )
    parser.add_argument(
        "--cpu-time",
        action="store_true",
        help="time the process's CPU time instead of the wall clock (on a "
        "machine shared with other jobs)",
    )
    args = parser.parse_args()
    clock = time.process_time if args.cpu_time else time.perf_counter
    sources, fused = the_pair()
    time_set(sources, fused, args.variant, args.repeats, clock)
    if args.cddfuse is not None:
        compare_with_cddfuse(args.cddfuse, sources, fused, args.repeats, clock)


if __name__ == "__main__":
    main()
