"""``fusebench info``: how a run directory's runs were made."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_command


def add_parser(commands) -> None:
    """Add the ``info`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "info",
        run,
        "show how a run directory's runs were made",
        "Print each run's times, status, suite hash, versions (fusebench, dependencies, FFT "
        "backend), platform, scheduler, task counts and timings, and the failed scores of the "
        "latest run.",
    )
    parser.add_argument("run_dir", type=Path, metavar="DIR", help="run directory")


def run(args: argparse.Namespace) -> int:
    """``fusebench info``: provenance and outcome of a run directory's runs."""
    from ..bench import run_info

    print(run_info(args.run_dir))
    return 0
