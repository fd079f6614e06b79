"""``fusebench evaluate``: score ready-made fused images against a dataset, without a suite file."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from .common import add_command, add_param_option, check_report_format, number, params
from .report import write_report
from .run import print_run


def add_parser(commands) -> None:
    """Add the ``evaluate`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "evaluate",
        run,
        "score ready-made fused images (published results, your network's outputs) without a suite",
        "Score result images that fusebench did not make against a dataset's samples: each "
        "--results pattern names a file per sample ({id}: the sample id; {method}: the column "
        "label, or LABEL=PATTERN for one method; {root}: the dataset's root; extensions may be "
        "globs). Files are read where they are and their scores kept in a run directory keyed by "
        "the files' content, so running the command again computes only new or re-saved files. "
        "Prints the tables and writes a report with -o. Missing, stray and ambiguous files are "
        "listed; a file that does not decode or has another size fails its scores and the rest "
        "goes on. Exit codes as for 'fusebench run'.",
        "examples:\n  fusebench evaluate vifb --root VIFB \\\n"
        "      --results '{root}/output/fused_images/{id}_{method}.jpg' \\\n"
        "      -m qabf:hong2007 mi_qu --colour per-channel -f html -o vifb.html\n"
        "  fusebench evaluate folder -p 'sources=ir/*.png,vis/*.png' --root pairs \\\n"
        "      --results MyNet='out/{id}.png' -m qabf piella_q",
    )
    parser.add_argument(
        "dataset",
        metavar="DATASET[:VARIANT]",
        help="dataset whose samples the results belong to (see 'fusebench list datasets')",
    )
    parser.add_argument(
        "--root", type=Path, metavar="PATH", help="the dataset's folder (its root parameter)"
    )
    add_param_option(parser, "dataset")
    parser.add_argument(
        "--results",
        "-r",
        action="append",
        required=True,
        type=_results_option,
        metavar="[LABEL=]PATTERN",
        help="result files, repeatable: a pattern with {id} and {method}, or "
        "LABEL=PATTERN for one method's files",
    )
    parser.add_argument(
        "--metrics",
        "-m",
        nargs="+",
        required=True,
        metavar="METRIC",
        help="metrics, NAME[:VARIANT] (see 'fusebench list metrics')",
    )
    parser.add_argument(
        "--colour",
        default="luminance",
        metavar="luminance|per-channel",
        help="score colour images on their luminance (default) or per RGB "
        "channel, averaged (VIFB's and MEFB's MATLAB code)",
    )
    parser.add_argument(
        "--run-dir",
        type=Path,
        metavar="DIR",
        help="run directory (default runs/evaluate-<dataset>)",
    )
    parser.add_argument(
        "--format",
        "-f",
        default=None,
        metavar="md|latex|csv|json|html",
        help="also write a report in this format (default md with -o)",
    )
    parser.add_argument(
        "--output", "-o", type=Path, metavar="FILE", help="report file (see 'fusebench report')"
    )
    parser.add_argument(
        "--workers",
        "-j",
        type=number(int),
        metavar="N",
        help="worker processes (default: the number of CPUs)",
    )
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    """``fusebench evaluate``: a one-dataset suite of result patterns, run, printed, reported."""
    from ..bench import parse_suite, run_suite

    format = args.format or ("md" if args.output is not None else None)
    if format is not None:
        check_report_format(format, args.output)
    name = "evaluate-" + _plain_name(args.dataset)
    dataset = {"name": args.dataset, **params(args.param)}
    results = [
        {"pattern": pattern} if label is None else {"label": label, "pattern": pattern}
        for label, pattern in args.results
    ]
    document = {
        "suite": {"name": name, "colour": args.colour, "metrics": args.metrics},
        "datasets": [dataset],
        "results": results,
    }
    suite = parse_suite(
        document,
        source="fusebench evaluate",
        default_name=name,
        run_dir=args.run_dir or Path("runs", name),
        root=args.root,
    )
    summary = run_suite(suite, workers=args.workers, progress=not args.quiet)
    code = print_run(suite, summary)
    if format is not None:
        write_report(summary.run_dir, format, args.output, digits=4)
    return code


def _results_option(text: str) -> tuple[str | None, str]:
    """``LABEL=PATTERN`` or ``PATTERN``: a label is a plain name before the first '='."""
    label, separator, pattern = text.partition("=")
    if separator and label and not any(char in label for char in "/{}*?[\\"):
        return label, pattern
    return None, text


def _plain_name(text: str) -> str:
    """``text`` with every character outside letters, digits, '.', '_' and '-' made '-'."""
    return re.sub(r"[^A-Za-z0-9._-]", "-", text)
