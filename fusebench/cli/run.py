"""``fusebench run``: run a suite (resumable), print its tables, failures and where results are."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import ParameterError
from ..ranges import TIMEOUT, TIMEOUT_NOUN
from .common import (
    DEFAULT_SUITE,
    EXIT_TASKS_FAILED,
    EXIT_USER_ERROR,
    FAILURES_SHOWN,
    add_command,
    find_default_suite,
    number,
)


def add_parser(commands) -> None:
    """Add the ``run`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "run",
        run,
        "run a benchmark suite (resumable) and print its tables",
        "Fuse every sample of the suite's datasets with every algorithm configuration, score every "
        "applicable metric and print per dataset a table (rows metrics, columns algorithms, best "
        "per row marked) and the mean ranks. Results go to an SQLite store in the run directory "
        "as they arrive; running the same suite into the same directory again computes only what "
        "is missing (after a crash or kill, or for a changed parameter, metric, input file, "
        "plugin version or code, or fusebench version; --recompute forces the rest). A task "
        "that fails or runs past the timeout is recorded as failed and the run goes on. Exit "
        "code: 0 all scored, 1 some task failed, 2 bad usage or input or a file that cannot be "
        "written (fused images that cannot be kept are left out; their scores are kept), 130 "
        "interrupted.",
        "examples:\n  fusebench run                      # suites/quickstart.toml, generated data\n"
        "  fusebench run my-suite.toml --run-dir runs/today --workers 2\n"
        "  fusebench run my-suite.toml --recompute 'laplacian(levels=3)' ssim\n"
        "  fusebench run suites/thesis-night-vision.toml --root ~/data/TNO\n"
        "  fusebench run my-suite.toml --scheduler dask --address tcp://10.0.0.5:8786",
    )
    parser.add_argument(
        "suite",
        nargs="?",
        type=Path,
        metavar="SUITE",
        help=f"suite file (TOML); default: {DEFAULT_SUITE} in the current "
        "directory, else the one of the fusebench source checkout",
    )
    parser.add_argument(
        "--run-dir",
        "-o",
        type=Path,
        metavar="DIR",
        help="run directory, instead of the suite's run_dir (default runs/<name>)",
    )
    parser.add_argument(
        "--workers",
        "-j",
        type=number(int),
        metavar="N",
        help="worker processes (default: the number of CPUs)",
    )
    # the values are checked where they are defined (bench.schedulers, bench.export), which
    # imports pandas: not worth it for 'fusebench fuse'
    parser.add_argument(
        "--scheduler",
        default="local",
        metavar="local|dask-local|dask",
        help="local process pool (default), a new dask LocalCluster "
        "(dask-local), or a running dask cluster (dask, with --address)",
    )
    parser.add_argument(
        "--address", metavar="ADDR", help="dask scheduler address, e.g. tcp://HOST:8786"
    )
    parser.add_argument(
        "--root",
        type=Path,
        metavar="PATH",
        help="data folder for every dataset of the suite that reads one (its root)",
    )
    parser.add_argument(
        "--timeout",
        type=number(float, within=TIMEOUT, noun=TIMEOUT_NOUN),
        metavar="SECONDS",
        help="seconds one task (one sample, one algorithm, its scores) may take, at most "
        f"{int(TIMEOUT.high)}; default: the suite's timeout (900)",
    )
    parser.add_argument(
        "--recompute",
        nargs="*",
        metavar="LABEL",
        help="compute again what the run directory holds already: everything, or the "
        "algorithm configurations and metrics with these labels (as results name them); "
        "put it after the suite file",
    )
    parser.add_argument(
        "--quiet",
        "-q",
        action="store_true",
        help="no progress output (for CI logs); the tables are still printed",
    )


def run(args: argparse.Namespace) -> int:
    """``fusebench run``: run a suite, print the tables, the failures and where the results are."""
    # pandas and tqdm load only for these commands, keeping fuse/score/list quick to start
    from ..bench import load_suite, run_suite

    if args.suite is None and any(label.endswith(".toml") for label in args.recompute or ()):
        raise ParameterError(
            "--recompute takes labels; put the suite file before it "
            "(fusebench run SUITE --recompute LABEL ...)"
        )
    suite = load_suite(args.suite or find_default_suite(), run_dir=args.run_dir, root=args.root)
    summary = run_suite(
        suite,
        workers=args.workers,
        scheduler=args.scheduler,
        address=args.address,
        timeout=args.timeout,
        progress=not args.quiet,
        # a bare --recompute: everything
        recompute=True if args.recompute == [] else (args.recompute or False),
    )
    return print_run(suite, summary)


def print_run(suite, summary) -> int:
    """Print the tables, result-file problems and failures of a finished run; the exit code.

    Parameters
    ----------
    suite : fusebench.bench.Suite
        The suite that was run.
    summary : fusebench.bench.RunSummary
        What :func:`fusebench.bench.run_suite` returned.

    Returns
    -------
    int
        0 when every score is there, 1 when some failed, 2 when fused images could not be
        kept (their scores are there).
    """
    from ..bench.selection import skipped_line
    from ..reports import build_tables, render_text

    scored = summary.results[summary.results["status"] == "ok"]
    for table in build_tables(scored, summary.colour_notes):
        print(render_text(table), end="\n\n")
    for dataset in suite.datasets:
        if dataset.label not in set(summary.results["dataset"]):
            print(
                f"{dataset.label}: nothing scored (no metric of the suite applies: reference "
                f"metrics need a ground truth, blind metrics the sources)",
                end="\n\n",
            )
    reused = summary.tasks_total - summary.tasks_computed
    print(
        f"{summary.tasks_computed} task(s) computed, {reused} already in the run directory, "
        f"{summary.seconds:.1f} s"
    )
    print(
        f"results: {summary.run_dir / 'results.csv'} (store: {summary.run_dir / 'results.sqlite'})"
    )
    if summary.problems:
        print(f"\n{len(summary.problems)} problem(s) with result files:", file=sys.stderr)
        for problem in summary.problems:
            print(f"  {problem}", file=sys.stderr)
    if summary.skipped:
        print(f"\n{len(summary.skipped)} invalid sample(s) skipped:", file=sys.stderr)
        for skipped in summary.skipped:
            print(f"  {skipped_line(skipped)}", file=sys.stderr)
    failures = summary.failures
    if not failures.empty:
        _print_failures(summary, failures)
    if summary.unkept:
        print(
            f"fusebench: error: {len(summary.unkept)} fused image(s) not kept (their scores "
            f"are): {summary.unkept[0]}",
            file=sys.stderr,
        )
        return EXIT_USER_ERROR
    return 0 if failures.empty else EXIT_TASKS_FAILED


def _print_failures(summary, failures) -> None:
    """The failed scores on stderr, the first :data:`FAILURES_SHOWN` of them."""
    print(f"\n{len(failures)} score(s) failed:", file=sys.stderr)
    for row in failures.head(FAILURES_SHOWN).itertuples():
        print(
            f"  {row.dataset} {row.sample} {row.algorithm} {row.metric}:{row.variant}: {row.error}",
            file=sys.stderr,
        )
    if len(failures) > FAILURES_SHOWN:
        print(
            f"  … and {len(failures) - FAILURES_SHOWN} more ('fusebench info {summary.run_dir}')",
            file=sys.stderr,
        )
