"""Report speed and size: every format of ``fusebench report`` against the run it describes.

    python benchmarks/bench_reports.py [--repeats 3] [--run-repeats 3] [--baseline DIR]

1. ``fusebench run suites/quickstart.toml`` into a fresh temporary directory, ``--run-repeats``
   times: the run's wall time (a new process: Python start-up and imports included).
2. Each report format of ``fusebench report`` on the last of those runs, each in a new process
   writing a file (Markdown with its PNG and PDF figures, Markdown without figures, LaTeX, CSV,
   JSON, HTML), ``--repeats`` times. With ``--baseline DIR`` (another checkout of fusebench, e.g.
   ``git worktree add --detach /tmp/wt-reports-baseline main``) every command runs with that
   code too, interleaved with this checkout's, on the same run.

Prints the median and minimum of each, each report's median against the run's (target: at most
1.0), and the size of each report (target for the HTML: under 3 MB); the Markdown report's size
counts its figure folder.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PROJECT = Path(__file__).resolve().parents[1]
SUITE = PROJECT / "suites" / "quickstart.toml"
# format → (options after the run directory, file written relative to the output folder)
REPORTS = {
    "md + figures": (["-o", "{out}/report.md"], "report.md"),
    "md, no figures": (["-o", "{out}/plain.md", "--no-figures"], "plain.md"),
    "latex": (["-f", "latex", "-o", "{out}/report.tex"], "report.tex"),
    "csv": (["-f", "csv", "-o", "{out}/report.csv"], "report.csv"),
    "json": (["-f", "json", "-o", "{out}/report.json"], "report.json"),
    "html": (["-f", "html", "-o", "{out}/report.html"], "report.html"),
}


def fusebench(code: Path, *arguments: str) -> float:
    """Wall time of ``python -m fusebench ARGUMENTS`` with the package of checkout ``code``."""
    environment = {**os.environ, "PYTHONPATH": str(code)}
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "fusebench", *arguments],
        cwd=code,
        env=environment,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


def size(path: Path) -> int:
    """Bytes of a report: its file, and for Markdown its figure folder beside it."""
    figures = path.with_name(path.stem + "_figures")
    extra = sum(p.stat().st_size for p in figures.iterdir()) if figures.is_dir() else 0
    return path.stat().st_size + extra


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="timings per report format")
    parser.add_argument("--run-repeats", type=int, default=3, help="timed runs of the suite")
    parser.add_argument(
        "--baseline", type=Path, help="another fusebench checkout to time the same reports with"
    )
    args = parser.parse_args()
    contenders = {"this": PROJECT}
    if args.baseline is not None:
        contenders["baseline"] = args.baseline.resolve()

    with tempfile.TemporaryDirectory(prefix="bench-reports-") as folder:
        work = Path(folder)
        runs = []
        for attempt in range(args.run_repeats):
            run_dir = work / f"run-{attempt}"
            runs.append(fusebench(PROJECT, "run", str(SUITE), "--run-dir", str(run_dir), "--quiet"))
        run_median = statistics.median(runs)
        print(
            f"run  quickstart: median {run_median:.2f} s, min {min(runs):.2f} s "
            f"({args.run_repeats} runs, {os.cpu_count()} CPUs)"
        )

        times: dict[tuple[str, str], list[float]] = {}
        sizes: dict[tuple[str, str], int] = {}
        for repeat in range(args.repeats):
            for name, (options, written) in REPORTS.items():
                for contender, code in contenders.items():
                    out = work / f"{contender}-{repeat}"
                    given = [option.format(out=out) for option in options]
                    elapsed = fusebench(code, "report", str(run_dir), *given)
                    times.setdefault((contender, name), []).append(elapsed)
                    sizes[contender, name] = size(out / written)

    print(f"\n{'code':<9} {'report':<15} {'median':>8} {'min':>8} {'÷ run':>6} {'size':>10}")
    for name in REPORTS:
        for contender in contenders:
            taken = times[contender, name]
            median = statistics.median(taken)
            print(
                f"{contender:<9} {name:<15} {median:>7.2f}s {min(taken):>7.2f}s "
                f"{median / run_median:>6.2f} {sizes[contender, name] / 1e6:>8.2f}MB"
            )


if __name__ == "__main__":
    main()
