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
        "'fusebench run' would reject before computing. Exit code 0 when the suite is valid, "
        "2 otherwise.",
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
    print(f"{args.suite}: valid")
    if suite.results:
        _print_results_found(suite)
    return 0


def _print_results_found(suite) -> None:
    """What each ``[[results]]`` pattern finds: methods, their coverage, and the problems."""
    from ..bench.plan import build_plan

    plan = build_plan(suite)
    for found in plan.results:
        print(f"{found['where']} → {found['path']} (datasets {', '.join(found['datasets'])}):")
        coverage = found["coverage"]
        for label, (count, total) in coverage.items():
            print(f"  {label}: {count} of {total} samples")
        if not coverage:
            print("  no result file found")
    for problem in plan.problems:
        print(f"  problem: {problem}")
