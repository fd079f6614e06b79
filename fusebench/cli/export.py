"""``fusebench export``: a run's results as CSV, JSON or Parquet."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_command, write_output


def add_parser(commands) -> None:
    """Add the ``export`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "export",
        run,
        "export a run's results as CSV, JSON or Parquet",
        "Write the latest run's results in a run directory: one row per score with dataset, "
        "sample, algorithm, params, metric, variant, value, status (ok, failed, pending), error "
        "and seconds.",
        "example:\n  fusebench export runs/quickstart --format parquet -o quickstart.parquet",
    )
    parser.add_argument("run_dir", type=Path, metavar="DIR", help="run directory")
    parser.add_argument(
        "--format",
        "-f",
        default="csv",
        metavar="csv|json|parquet",
        help="file format (default csv; parquet needs pyarrow)",
    )
    parser.add_argument(
        "--output",
        "-o",
        type=Path,
        metavar="FILE",
        required=True,
        help="file to write, - for standard output",
    )


def run(args: argparse.Namespace) -> int:
    """``fusebench export``: the latest run's results to a file."""
    from ..bench.export import exported

    written = write_output(exported(args.run_dir, args.format), args.output)
    if written is not None:
        print(f"wrote {written}")
    return 0
