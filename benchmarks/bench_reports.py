"""Report speed and size: every format of ``fusebench report`` against the run it describes.

    python benchmarks/bench_reports.py [--repeats 3] [--baseline DIR]

Each round runs ``fusebench run suites/quickstart.toml`` into a fresh temporary directory (a new
process: Python start-up and imports included), then writes each report format of
``fusebench report`` of that run, each in a new process (Markdown with its PNG and PDF figures,
Markdown without figures, LaTeX, CSV, JSON, HTML). With ``--baseline DIR`` (another checkout of
fusebench, e.g. ``git worktree add --detach /tmp/wt-reports-baseline main``) every report is also
written with that code, right after this checkout's, on the same run; ``--repeats`` rounds.
The machine's load changes during a round less than between rounds, so run and reports share one.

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
    drawn = path.suffix == ".md" and figures.is_dir()
    return path.stat().st_size + (sum(p.stat().st_size for p in figures.iterdir()) if drawn else 0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="rounds: a run and its reports")
    parser.add_argument(
        "--baseline", type=Path, help="another fusebench checkout to time the same reports with"
    )
    args = parser.parse_args()
    contenders = {"this": PROJECT}
    if args.baseline is not None:
        contenders["baseline"] = args.baseline.resolve()

    with tempfile.TemporaryDirectory(prefix="bench-reports-") as folder:
        work = Path(folder)
        runs: list[float] = []
        times: dict[tuple[str, str], list[float]] = {}
        sizes: dict[tuple[str, str], int] = {}
        for repeat in range(args.repeats):
            run_dir = work / f"run-{repeat}"
            runs.append(fusebench(PROJECT, "run", str(SUITE), "--run-dir", str(run_dir), "--quiet"))
            for name, (options, written) in REPORTS.items():
                for contender, code in contenders.items():
                    out = work / f"{contender}-{repeat}"
                    given = [option.format(out=out) for option in options]
                    elapsed = fusebench(code, "report", str(run_dir), *given)
                    times.setdefault((contender, name), []).append(elapsed)
                    sizes[contender, name] = size(out / written)
            print(f"round {repeat + 1}: run {runs[-1]:.2f} s", flush=True)
    run_median = statistics.median(runs)
    print(
        f"run  quickstart: median {run_median:.2f} s, min {min(runs):.2f} s "
        f"({args.repeats} runs, {os.cpu_count()} CPUs)"
    )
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
