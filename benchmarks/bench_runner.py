"""Runner speed: parallel speed-up, the cost of a fully cached re-run, and overhead per score row.

    python benchmarks/bench_runner.py [--size 256] [--skip-overhead]

1. A suite of 8 generated multi-focus pairs (4 bundled images × 2 focus masks, ``--size`` pixels)
   × 6 algorithms × every metric: wall time with 1 and 2 workers into fresh run directories,
   their ratio (target ≥ 1.7 on 2 cores), and a re-run into the 2-worker directory, which finds
   everything in the store (target: under 5 % of the first run). Wall times include loading the
   datasets and starting the workers.
   Measured twice: ``run_suite`` in this process (the runner's own cost) and ``fusebench run``
   in a new process each time (what a user waits for: Python start-up and imports included).
2. Overhead per score row: 200 and 1000 tiny samples (16 × 16 random pairs, ``tiny_pairs.py``)
   fused by ``average`` and scored by ``rmse`` through ``run_suite(workers=1)``, each against the
   same fusions and scores computed in a plain loop in this process; the slope of
   (runner − loop) between the two is what the store, the planning, the pipe to the worker and
   the bookkeeping cost per row (target < 5 ms); the intercept is the fixed cost of a run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import fusebench
from fusebench.bench import ResultStore, load_results, load_suite, parse_suite, run_suite
from fusebench.images import output_image

ALGORITHMS = ["laplacian", "gradient", "dwt", "sidwt", "steerable", "average"]
IMAGES = ["camera", "ascent", "coins", "moon"]
OVERHEAD_SAMPLES = (200, 1000)


def suite_text(size: int) -> str:
    """The suite file: every registered metric variant."""
    metrics = ", ".join(f'"{plugin.key}"' for plugin in fusebench.registry.METRICS)
    datasets = "".join(
        f'''
[[datasets]]
name = "multifocus"
label = "mf-{mask}"
mask = "{mask}"
images = {json.dumps(IMAGES)}
size = {size}
'''
        for mask in ("halves", "blobs")
    )
    algorithms = "".join(
        f'\n[[algorithms]]\nname = "{name}"\n' + ("levels = 4\n" if name != "average" else "")
        for name in ALGORITHMS
    )
    return f'[suite]\nname = "bench"\nmetrics = [{metrics}]\n{datasets}{algorithms}'


def timed_cli_run(suite: Path, run_dir: Path, workers: int) -> float:
    """Wall time of ``fusebench run`` in a new process (start-up and imports included)."""
    start = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "fusebench",
            "run",
            str(suite),
            "--run-dir",
            str(run_dir),
            "--workers",
            str(workers),
            "--quiet",
        ],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


def parallel_and_cached(size: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        suite_file = Path(tmp) / "bench.toml"
        suite_file.write_text(suite_text(size))
        suite = load_suite(suite_file)
        print(
            f"suite: 8 pairs {size}×{size} × {len(ALGORITHMS)} algorithms × {len(suite.metrics)} "
            f"metric variants"
        )
        # run_suite in this process (what the runner costs), then `fusebench run` in new processes
        # (what a user waits for, Python's start-up and imports included)
        one, first = timed_run(suite, Path(tmp) / "api1", 1)
        two, second = timed_run(suite, Path(tmp) / "api2", 2)
        cached, third = timed_run(suite, Path(tmp) / "api2", 2)
        assert first.ok and second.ok and third.tasks_computed == 0
        print(f"  run_suite, {len(first.results)} scores")
        report(
            one, two, cached, first.results["value"].tolist() == second.results["value"].tolist()
        )
        one = timed_cli_run(suite_file, Path(tmp) / "cli1", 1)
        two = timed_cli_run(suite_file, Path(tmp) / "cli2", 2)
        cached = timed_cli_run(suite_file, Path(tmp) / "cli2", 2)
        with ResultStore(Path(tmp) / "cli2", create=False) as store:
            assert not store.task_summary(store.latest_run())["tasks"]  # nothing recomputed
        print("  fusebench run (a new process each)")
        report(
            one,
            two,
            cached,
            load_results(Path(tmp) / "cli1")["value"].tolist() == first.results["value"].tolist(),
        )


def report(one: float, two: float, cached: float, identical: bool) -> None:
    print(f"    workers=1              {one:8.2f} s")
    print(f"    workers=2              {two:8.2f} s   speed-up {one / two:.2f}×  (target ≥ 1.7×)")
    print(
        f"    cached re-run          {cached:8.2f} s   {100 * cached / two:.1f} % of the first "
        f"run (target < 5 %)"
    )
    print(f"    values identical to workers=1 (run_suite): {identical}")


def timed_run(suite, run_dir: Path, workers: int):
    """Wall time and summary of ``run_suite`` in this process."""
    start = time.perf_counter()
    summary = run_suite(suite, run_dir=run_dir, workers=workers, progress=False)
    return time.perf_counter() - start, summary


def overhead() -> None:
    """Marginal cost per score row: the slope between a small and a large run of tiny tasks."""
    plugin = str(Path(__file__).with_name("tiny_pairs.py"))  # imported here and by the worker
    timings = {}
    with tempfile.TemporaryDirectory() as tmp:
        for count in OVERHEAD_SAMPLES:
            suite = parse_suite(
                {
                    "suite": {"name": "overhead", "metrics": ["rmse"], "plugins": [plugin]},
                    "datasets": [{"name": "bench_tiny_pairs", "count": count}],
                    "algorithms": [{"name": "average"}],
                }
            )
            samples = fusebench.load_dataset("bench_tiny_pairs", count=count)
            start = time.perf_counter()
            for sample in samples:
                fused = output_image(fusebench.fuse(sample.sources, "average"), 255)
                fusebench.score("rmse", fused, reference=sample.reference)
            loop = time.perf_counter() - start
            runner, summary = timed_run(suite, Path(tmp) / str(count), 1)
            assert summary.ok and len(summary.results) == count
            timings[count] = (loop, runner)
    (small, (loop_s, run_s)), (large, (loop_l, run_l)) = timings.items()
    per_row = ((run_l - loop_l) - (run_s - loop_s)) / (large - small)
    print(f"overhead: 16×16 pairs, average + rmse, one worker; {small} and {large} score rows")
    for count, (loop, runner) in timings.items():
        print(f"  {count:5d} rows: plain loop {loop:7.3f} s, run_suite {runner:7.3f} s")
    fixed = (run_s - loop_s) - per_row * small
    print(
        f"  overhead {1000 * per_row:.2f} ms per score row (target < 5 ms), plus {fixed:.2f} s "
        f"per run (planning, store, starting the worker)"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=256, help="side of the generated pairs")
    parser.add_argument("--skip-overhead", action="store_true")
    args = parser.parse_args(argv)
    print(f"fusebench {fusebench.__version__}, python {sys.version.split()[0]}")
    parallel_and_cached(args.size)
    if not args.skip_overhead:
        overhead()
    return 0


if __name__ == "__main__":
    sys.exit(main())
