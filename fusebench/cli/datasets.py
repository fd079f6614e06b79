"""``fusebench datasets info``: what a dataset on disk holds, or what is wrong with it."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_command, add_param_option, dataset_params


def add_parser(commands) -> None:
    """Add the ``datasets`` command and its ``info`` to the sub-parsers ``commands``."""
    datasets = commands.add_parser(
        "datasets",
        help="inspect datasets on disk",
        description="Inspect a dataset before running a suite on it.",
    )
    datasets_commands = datasets.add_subparsers(title="commands", metavar="COMMAND", required=True)
    parser = add_command(
        datasets_commands,
        "info",
        run,
        "counts, sizes, modalities and problems of a dataset",
        "Load a dataset (generated, or read from its root folder) and print its number of samples, "
        "source roles, colour and grey counts, image sizes, data ranges and references, or every "
        "problem the loader found (missing partners, unreadable files, size mismatches).",
        "examples:\n  fusebench datasets info tno --root ~/data/TNO\n"
        "  fusebench datasets info folder --root data -p sources=ir/*.png,vi/*.png",
    )
    parser.add_argument("name", metavar="NAME", help="dataset (see 'fusebench list datasets')")
    parser.add_argument(
        "--root", type=Path, metavar="PATH", help="data folder, for datasets that read one"
    )
    add_param_option(parser, "dataset")


def run(args: argparse.Namespace) -> int:
    """``fusebench datasets info``: what a dataset holds, or what is wrong with it."""
    from ..datasets.info import dataset_info

    print(dataset_info(args.name, **dataset_params(args)))
    return 0
