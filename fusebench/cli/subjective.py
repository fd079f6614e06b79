"""``fusebench subjective``: validate metrics against subjective scores (the thesis' table B.1)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..ranges import SEED, Range
from .common import (
    EXIT_TASKS_FAILED,
    add_command,
    add_param_option,
    check_report_format,
    number,
    params,
    write_markdown,
    write_output,
)

BOOTSTRAP = Range(0, 10**6)  # resamples per metric: a million is minutes, more never ends


def add_parser(commands) -> None:
    """Add the ``subjective`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "subjective",
        run,
        "validate metrics against subjective scores (table B.1, fitted curves, scatter plots)",
        "Score every image of a dataset with subjective scores (live, subjective_csv, or the "
        "synthetic graded_distortions) with reference metrics, fit each metric to the scores with "
        "the 5-parameter logistic (falling back to 4-parameter, then linear) and report the "
        "thesis' table B.1: CORR (PLCC after fitting), SROCC, KROCC, RMSE and the outlier ratio "
        "per metric, with bootstrap 95 % intervals, the fitted curves and scatter plots. The "
        "metric values go to a run directory (default runs/subjective-DATASET), so a second "
        "validation computes only what is missing. Exit code: 0 all scored, 1 some score failed "
        "(its image is left out, noted), 2 bad usage or input, 130 interrupted.",
        "examples:\n  fusebench subjective graded_distortions --metrics rmse ssim pref fssim\n"
        "  fusebench subjective live --root ~/data/databaserelease2 --param subset=gblur \\\n"
        "      --metrics ssim pref fssim -o table-b1.md        # + table-b1_figures/\n"
        "  fusebench subjective subjective_csv --root ~/data/mine --metrics ssim --format html "
        "-o mine.html",
    )
    parser.add_argument(
        "dataset",
        metavar="DATASET",
        help="dataset with subjective scores (meta['score']), NAME[:VARIANT]",
    )
    parser.add_argument(
        "--metrics",
        "-m",
        nargs="+",
        required=True,
        metavar="METRIC",
        help="reference metrics NAME[:VARIANT] (see 'fusebench list metrics')",
    )
    parser.add_argument(
        "--root", type=Path, metavar="PATH", help="data folder of the dataset (its root parameter)"
    )
    add_param_option(parser, "dataset")
    parser.add_argument(
        "--run-dir",
        type=Path,
        metavar="DIR",
        help="run directory (default runs/subjective-DATASET)",
    )
    parser.add_argument(
        "--workers",
        "-j",
        type=number(int),
        metavar="N",
        help="worker processes (default: the number of CPUs)",
    )
    parser.add_argument(
        "--format",
        "-f",
        default="md",
        metavar="md|latex|csv|json|html",
        help="md (default), latex (booktabs), csv (one row per metric and "
        "criterion), json (everything, with the paired data) or html "
        "(self-contained; needs -o)",
    )
    parser.add_argument(
        "--output",
        "-o",
        type=Path,
        metavar="PATH",
        help="file to write, - for standard output (the default, except for html); "
        "Markdown writes its scatter plots to <stem>_figures/",
    )
    parser.add_argument(
        "--seed",
        type=number(int, within=SEED),
        default=0,
        metavar="N",
        help="seed of the bootstrap (default 0)",
    )
    parser.add_argument(
        "--bootstrap",
        type=number(int, within=BOOTSTRAP),
        default=1000,
        metavar="N",
        help="bootstrap resamples per metric (default 1000; 0: no intervals)",
    )
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    """``fusebench subjective``: metrics against a dataset's subjective scores, in one format."""
    from ..reports.validation import (
        validation_csv,
        validation_html_document,
        validation_json,
        validation_latex,
        validation_markdown,
    )
    from ..studies.subjective import subjective_study

    check_report_format(args.format, args.output)
    validation = subjective_study(
        args.dataset,
        args.metrics,
        params=params(args.param),
        root=args.root,
        run_dir=args.run_dir,
        workers=args.workers,
        seed=args.seed,
        n_bootstrap=args.bootstrap,
        progress=not args.quiet,
    )
    if args.format == "md":
        written = write_markdown(
            lambda folder, base: validation_markdown(
                validation, figures_dir=folder, link_base=base
            ),
            args.output,
        )
    else:
        render = {
            "latex": validation_latex,
            "csv": validation_csv,
            "json": validation_json,
            "html": validation_html_document,
        }[args.format]
        written = write_output(render(validation), args.output)
    if written is not None:
        print(f"wrote {written}")
    failures = validation.summary.failures
    if failures.empty:
        return 0
    print(
        f"{len(failures)} score(s) failed and are left out of the evaluation "
        f"('fusebench info {validation.run_dir}')",
        file=sys.stderr,
    )
    return EXIT_TASKS_FAILED
