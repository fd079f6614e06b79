"""``fusebench validate``: check a suite file without running it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .common import EXIT_USER_ERROR, add_command


def add_parser(commands) -> None:
    """Add the ``validate`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "validate",
        run,
        "check a suite file without running it",
        "Read a suite and report every problem at once (unknown names, bad parameters, values "
        "outside their ranges, missing data folders), each with the line it comes from: what "
        "'fusebench run' would reject before computing. A suite that selects samples by id or "
        "skips invalid ones, or scores [[results]], has its datasets loaded to check them as a "
        "run would. Exit code 0 when the suite is valid, 2 otherwise.",
    )
    parser.add_argument("suite", type=Path, metavar="SUITE", help="suite file (TOML)")
    parser.add_argument(
        "--root", type=Path, metavar="PATH", help="data folder, as for 'fusebench run --root'"
    )


def run(args: argparse.Namespace) -> int:
    """``fusebench validate``: every problem of a suite, one per line."""
    from ..bench.suite import SuiteValidationError, load_suite

    try:
        suite = load_suite(args.suite, root=args.root)
        problems = []
    except SuiteValidationError as exc:
        suite, problems = None, exc.problems
    for problem in problems:
        where = f"{args.suite}:{problem.line}" if problem.line else str(args.suite)
        print(f"{where}: {problem.message}", file=sys.stderr)
    if problems:
        print(f"{args.suite}: {len(problems)} problem(s)", file=sys.stderr)
        return EXIT_USER_ERROR
    plan = None
    if suite.results or any(_needs_data(dataset.selection) for dataset in suite.datasets):
        from ..bench.plan import build_plan

        plan = build_plan(suite)  # the datasets, as a run loads them; an error exits with 2
    print(f"{args.suite}: valid")
    if plan is not None:
        _print_skipped(plan)
        _print_results_found(plan)
    return 0


def _needs_data(selection) -> bool:
    """Whether only loading the dataset checks the selection: sample ids, invalid samples."""
    return selection.names_samples or selection.skip_invalid


def _print_skipped(plan) -> None:
    """The samples a run would leave out (``skip_invalid``), each with the loader's reason."""
    from ..bench.selection import skipped_line

    for skipped in plan.skipped:
        print(f"  {skipped_line(skipped)}")


def _print_results_found(plan) -> None:
    """What each ``[[results]]`` pattern finds: methods, their coverage, and the problems."""
    for found in plan.results:
        print(f"{found['where']} → {found['path']} (datasets {', '.join(found['datasets'])}):")
        coverage = found["coverage"]
        for label, (count, total) in coverage.items():
            print(f"  {label}: {count} of {total} samples")
        if not coverage:
            print("  no result file found")
    for problem in plan.problems:
        print(f"  problem: {problem}")
