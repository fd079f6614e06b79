"""A suite's cost against its sample count: per-stage time, overhead and the driver's memory.

    python benchmarks/bench_suite.py [--counts 40 400] [--size 512] [--workers 2]

Generated grey pairs (``--size`` pixels square, 8-bit PNG, written once to a temporary folder;
nothing is downloaded) are run through ``run_suite`` in a new process per case, so that each
process's peak memory is its own; each case reads its pairs with the ``folder`` dataset from a
folder of its own (links to the first pairs):

1. ``cheap``: ``average`` scored by ``mse_sources``, for each of ``--counts`` pairs;
2. ``realistic``: three algorithms × three metrics on the first ``--realistic`` pairs.

For each case it prints the stages' wall times (plan: reading the datasets and naming every
task; run: the workers' fusions and scores, the store's writes included; store: the time spent
in the store's calls, writes and the final read of the results), the per-call sum (each fusion
and metric timed directly, one after the other on one core, on the same samples, in another
process: the work without the runner) and the run's wall time over it; then CPU seconds, which
other load on the machine does not inflate: the driver's, the workers' together
(``RUSAGE_CHILDREN``) and the calls', and what the workers spent per pair beyond the calls
(reading the pair, checking its digest, the pipe); last the peak resident memory of the driver
process (``ru_maxrss``) and of its largest worker.
The last line compares the driver's peak memory at the largest and the smallest count (target:
within 1.3×: the driver holds no pixels).

Run it against another checkout with ``PYTHONPATH=<checkout> python benchmarks/bench_suite.py``
(the script uses only what fusebench's ``main`` has too).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CHEAP = {"algorithms": ["average"], "metrics": ["mse_sources"]}
REALISTIC = {
    "algorithms": ["average", "laplacian", "dwt"],
    "metrics": ["mse_sources", "qabf", "mi_qu"],
}
PATTERNS = ("ir/*.png", "vi/*.png")
ROW = "  {:9s} {:>5} {:>6} {:>6} {:>6} {:>7} {:>8} {:>7} {:>7} {:>7} {:>8} {:>9} {:>6} {:>6}  {}"
HEADER = (
    "case",
    "pairs",
    "scores",
    "plan s",
    "run s",
    "store s",
    "call sum",
    "run/sum",
    "drv cpu",
    "wkr cpu",
    "call cpu",
    "ms/pair +",
    "drv MB",
    "wkr MB",
    "scores by key",
)


def write_pairs(root: Path, count: int, size: int) -> None:
    """``count`` seeded pairs: a smooth scene with a different detail pattern in each source."""
    from fusebench.images import write_image

    rows, cols = np.mgrid[0:size, 0:size] / size
    for index in range(count):
        rng = np.random.default_rng(index)
        scene = 128 + 60 * np.sin(2 * np.pi * (rows * rng.uniform(1, 4) + cols * rng.uniform(1, 4)))
        for role, phase in (("ir", 0.0), ("vi", np.pi / 2)):
            detail = 40 * np.sin(2 * np.pi * 16 * (rows + cols) + phase)
            noise = rng.normal(0, 4, (size, size))
            image = np.clip(np.round(scene + detail + noise), 0, 255).astype(np.uint8)
            write_image(root / role / f"{index:05d}.png", image)


def linked_pairs(pairs: Path, root: Path, count: int) -> Path:
    """A folder of the first ``count`` pairs (links), so that each case's dataset is its own."""
    for role in ("ir", "vi"):
        (root / role).mkdir(parents=True)
        for source in sorted((pairs / role).glob("*.png"))[:count]:
            (root / role / source.name).symlink_to(source)
    return root


def suite_table(root: Path, case: dict) -> dict:
    return {
        "suite": {"name": "bench-suite", "metrics": case["metrics"]},
        "datasets": [{"name": "folder", "root": str(root), "sources": list(PATTERNS)}],
        "algorithms": [
            {"name": name, **({"levels": 4} if name == "laplacian" else {})}
            for name in case["algorithms"]
        ],
    }


def child_run(table: dict, run_dir: str, workers: int) -> dict:
    """In a new process: run the suite, timing its stages and the peak memory."""
    import fusebench.bench.runner as runner
    from fusebench.bench import parse_suite, run_suite
    from fusebench.bench.store import ResultStore

    seconds = {"plan": 0.0, "store": 0.0}

    def timed(stage, function):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                seconds[stage] += time.perf_counter() - start

        return wrapper

    runner.build_plan = timed("plan", runner.build_plan)
    for name in ("record", "begin_run", "finish_run", "results", "done_scores"):
        setattr(ResultStore, name, timed("store", getattr(ResultStore, name)))
    suite = parse_suite(table)
    start = time.perf_counter()
    summary = run_suite(suite, run_dir=run_dir, workers=workers, progress=False)
    total = time.perf_counter() - start
    assert summary.ok, summary.failures
    driver = resource.getrusage(resource.RUSAGE_SELF)
    workers = resource.getrusage(resource.RUSAGE_CHILDREN)  # the workers, ended and waited for
    return {
        "total": total,
        "plan": seconds["plan"],
        "run": total - seconds["plan"],
        "store": seconds["store"],
        "scores": len(summary.results),
        "values": stored_scores(Path(run_dir)),
        "driver_cpu": driver.ru_utime + driver.ru_stime,
        "worker_cpu": workers.ru_utime + workers.ru_stime,
        "driver_mb": driver.ru_maxrss / 1024,
        "worker_mb": workers.ru_maxrss / 1024,
    }


def stored_scores(run_dir: Path) -> str:
    """A fingerprint of the store's scores by key, to compare two checkouts' runs."""
    with sqlite3.connect(run_dir / "results.sqlite") as db:
        rows = db.execute("SELECT score_key, value FROM scores ORDER BY score_key").fetchall()
    return hashlib.sha256(json.dumps(rows).encode()).hexdigest()[:12]


def child_calls(table: dict) -> dict:
    """In a new process: every fusion and score called directly, one core, the same samples.

    The first pair is run once untimed before (the imports and caches of a first call, which the
    runner's workers inherit from the driver).
    """
    os.environ["FUSEBENCH_THREADS"] = "1"
    from threadpoolctl import threadpool_limits

    import fusebench
    from fusebench.images import output_image, read_image
    from fusebench.metrics.features import FeatureCache

    threadpool_limits(limits=1)
    dataset = table["datasets"][0]
    root = Path(dataset["root"])
    names = sorted(path.name for path in (root / "ir").glob("*.png"))

    def seconds(name: str) -> np.ndarray:
        """Wall and CPU seconds of the pair's calls."""
        sources = [read_image(root / role / name)[0] for role in ("ir", "vi")]
        features = FeatureCache()  # as the runner's, once per sample
        spent = np.zeros(2)
        for algorithm in table["algorithms"]:
            params = {key: value for key, value in algorithm.items() if key != "name"}
            start = np.array([time.perf_counter(), time.process_time()])
            fused = fusebench.fuse(sources, algorithm["name"], **params)
            spent += np.array([time.perf_counter(), time.process_time()]) - start
            view = output_image(fused, 255.0, "image")
            for metric in table["suite"]["metrics"]:
                start = np.array([time.perf_counter(), time.process_time()])
                fusebench.score(metric, view, sources=sources, data_range=255.0, features=features)
                spent += np.array([time.perf_counter(), time.process_time()]) - start
        return spent

    seconds(names[0])
    wall, cpu = sum(seconds(name) for name in names)  # one pair in memory at a time
    return {"calls": wall, "calls_cpu": cpu}


def in_child(mode: str, table: dict, *args: object) -> dict:
    """Run ``mode`` in a new Python process (the same fusebench) and return its result."""
    command = [sys.executable, __file__, "--child", mode, json.dumps([table, *args])]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"{mode} failed:\n{done.stderr}")
    return json.loads(done.stdout.splitlines()[-1])


def measure(pairs: Path, tmp: Path, label: str, case: dict, count: int, workers: int) -> dict:
    root = linked_pairs(pairs, tmp / f"pairs-{label}-{count}", count)
    table = suite_table(root, case)
    run = in_child("run", table, str(tmp / f"run-{label}-{count}"), workers)
    calls = in_child("calls", table)
    row = (
        label,
        count,
        run["scores"],
        f"{run['plan']:.2f}",
        f"{run['run']:.2f}",
        f"{run['store']:.2f}",
        f"{calls['calls']:.2f}",
        f"{run['run'] / calls['calls']:.2f}",
        f"{run['driver_cpu']:.2f}",
        f"{run['worker_cpu']:.2f}",
        f"{calls['calls_cpu']:.2f}",
        f"{1000 * (run['worker_cpu'] - calls['calls_cpu']) / count:.1f}",
        f"{run['driver_mb']:.0f}",
        f"{run['worker_mb']:.0f}",
        run["values"],
    )
    print(ROW.format(*row), flush=True)
    return run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[40, 400])
    parser.add_argument("--realistic", type=int, default=20, help="pairs of the realistic case")
    parser.add_argument("--size", type=int, default=512, help="side of the generated pairs")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        mode, given = args.child
        table, *rest = json.loads(given)
        result = child_run(table, *rest) if mode == "run" else child_calls(table)
        print(json.dumps(result))
        return 0

    import fusebench

    print(
        f"fusebench {fusebench.__version__} from {Path(fusebench.__file__).parent.parent}, "
        f"python {sys.version.split()[0]}, {args.workers} workers, {args.size}×{args.size} pairs"
    )
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        pairs = tmp / "pairs"
        write_pairs(pairs, max(args.counts + [args.realistic]), args.size)
        print(ROW.format(*HEADER))
        driver = {}
        for count in args.counts:
            driver[count] = measure(pairs, tmp, "cheap", CHEAP, count, args.workers)["driver_mb"]
        measure(pairs, tmp, "realistic", REALISTIC, args.realistic, args.workers)
    small, large = min(args.counts), max(args.counts)
    print(
        f"  driver peak memory, {large} vs {small} pairs: {driver[large] / driver[small]:.2f}× "
        f"(target ≤ 1.3×)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
