"""Time every registered metric on a 512×512 multi-focus pair, on one core.

Usage::

    python benchmarks/bench_metrics.py [--size 512] [--repeats 5]

For each metric it reports the median time of one ``fusebench.score`` call with the sources'
features (phase congruency, gradients) already in the feature cache and a fused image whose own
intermediates are computed in the call (its phase congruency excepted, timed separately) — what
each further algorithm of a run costs — and the ratio to issue 3's 50 ms budget for the non-PC
metrics. Then the whole blind set on a fused image the cache has never seen (its PC included),
against the 0.5 s budget, and, as a baseline measured in the same run, scikit-image's SSIM.
"""

from __future__ import annotations

import os

# One core: the process is pinned to CPU 0 (so fusebench's own threads share it) and the BLAS
# pools are sized 1 before numpy starts them.
for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import fusebench  # noqa: E402
from fusebench.api import is_applicable  # noqa: E402
from fusebench.metrics.features import FeatureCache  # noqa: E402
from fusebench.registry import METRICS  # noqa: E402

METRIC_BUDGET = 0.050
PC_MODULES = ("fusebench.metrics.pc_metrics", "fusebench.metrics.pblind_prime")
BLIND_SET_BUDGET = 0.5


def median_seconds(call, repeats: int) -> float:
    times = []
    for repeat in range(repeats):
        start = time.perf_counter()
        call(repeat)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    sample = fusebench.load_dataset("multifocus", mask="blobs", images=("camera",), size=args.size)[
        0
    ]
    base = fusebench.fuse(sample.sources, "laplacian")
    rng = np.random.default_rng(0)
    # a distinct fused image per call, so its own features are computed inside the timing
    fused_images = [
        np.clip(np.round(base + rng.normal(0, 0.5, base.shape)), 0, 255)
        for _ in range(args.repeats + 1)
    ]

    # the pair has no target mask: the target metrics have nothing to score
    metrics = [
        m
        for m in fusebench.list_metrics()
        if is_applicable(METRICS.get(m["name"], m["variant"]), sample)
    ]
    cache = FeatureCache()
    for metric in metrics:  # warm the cache with the sources' and the reference's features
        spec = f"{metric['name']}:{metric['variant']}"
        fusebench.score(
            spec,
            fused_images[-1],
            sources=sample.sources,
            reference=sample.reference,
            features=cache,
        )

    # The per-metric figures leave out the fused image's phase congruency (timed on its own below);
    # its gradients and other cheap intermediates are computed inside the timing.
    pc_seconds = median_seconds(lambda i: cache.phase_congruency(fused_images[i]), args.repeats)

    print(f"{args.size}×{args.size}, one core, median of {args.repeats}; sources' features cached")
    print(f"{'metric':<24}{'ms':>9}{'ratio to 50 ms':>16}")
    blind_specs = []
    for metric in metrics:
        spec = f"{metric['name']}:{metric['variant']}"
        if metric["kind"] == "blind":
            blind_specs.append(spec)
        # median_seconds calls the lambda before the loop moves on; the default binds it anyway
        seconds = median_seconds(
            lambda i, spec=spec: fusebench.score(
                spec,
                fused_images[i],
                sources=sample.sources,
                reference=sample.reference,
                features=cache,
            ),
            args.repeats,
        )
        uses_pc = METRICS.get(spec).func.__module__ in PC_MODULES
        ratio = "(PC metric)" if uses_pc else f"{seconds / METRIC_BUDGET:.2f}"
        print(f"{spec:<24}{seconds * 1e3:>9.1f}{ratio:>16}")
    print(f"{'phase congruency (fused)':<24}{pc_seconds * 1e3:>9.1f}")

    fresh = [np.clip(f + 1, 0, 255) for f in fused_images]  # unseen by the cache again
    blind_set = median_seconds(
        lambda i: [
            fusebench.score(spec, fresh[i], sources=sample.sources, features=cache)
            for spec in blind_specs
        ],
        args.repeats,
    )
    print(
        f"\nwhole blind set ({len(blind_specs)} metrics): {blind_set * 1e3:.0f} ms, "
        f"ratio to the {BLIND_SET_BUDGET:.1f} s budget {blind_set / BLIND_SET_BUDGET:.2f}"
    )

    from skimage.metrics import structural_similarity

    skimage_ssim = median_seconds(
        lambda i: structural_similarity(
            sample.reference,
            fused_images[i],
            data_range=255,
            gaussian_weights=True,
            sigma=1.5,
            use_sample_covariance=False,
        ),
        args.repeats,
    )
    ours = median_seconds(
        lambda i: fusebench.score("ssim", fused_images[i], reference=sample.reference), args.repeats
    )
    print(
        f"baseline: scikit-image SSIM {skimage_ssim * 1e3:.1f} ms; "
        f"fusebench ssim {ours * 1e3:.1f} ms "
        f"(ratio {skimage_ssim / ours:.2f}× faster)"
    )


if __name__ == "__main__":
    main()
