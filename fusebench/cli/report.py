"""``fusebench report``: a run's report in one format: tables, rankings, significance, figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..ranges import Range
from .common import add_command, check_report_format, number, write_markdown, write_output

DIGITS = Range(1, 17)  # significant digits: 17 tell every float64 apart


def add_parser(commands) -> None:
    """Add the ``report`` command to the ``fusebench`` sub-parsers ``commands``."""
    parser = add_command(
        commands,
        "report",
        run,
        "write a report of a run: tables, rankings, significance, figures",
        "Report the latest run of a run directory (finished or partial): per dataset and per "
        "sample the thesis' table (rows metrics, columns algorithms, best per row in bold by the "
        "metric's direction), mean ± std, ranks and win counts, the Friedman test with the "
        "Nemenyi critical difference, each metric's spread across algorithms and the agreement "
        "between metrics (Kendall's tau); with figures (bar charts, critical-difference diagram, "
        "agreement heat map, fused-image grids) in Markdown files and HTML. Failed or missing "
        "scores show as such, never as 0.",
        "examples:\n  fusebench report runs/quickstart                      # Markdown on stdout\n"
        "  fusebench report runs/quickstart -o report.md        # + report_figures/ (PNG, PDF)\n"
        "  fusebench report runs/quickstart --format html -o report.html"
        "   # one self-contained file\n"
        "  fusebench report runs/quickstart --format latex -o tables.tex   # booktabs tables",
    )
    parser.add_argument("run_dir", type=Path, metavar="DIR", help="run directory")
    parser.add_argument(
        "--format",
        "-f",
        default="md",
        metavar="md|latex|csv|json|html",
        help="md (default), latex (booktabs), csv (summary rows), json "
        "(everything, full precision) or html (self-contained; needs -o)",
    )
    parser.add_argument(
        "--output",
        "-o",
        type=Path,
        metavar="PATH",
        help="file to write, - for standard output (the default, except for html)",
    )
    parser.add_argument(
        "--digits",
        default="4",
        metavar="N|full",
        help="significant digits in md, latex and html tables (default 4), or "
        "'full' for every digit",
    )
    parser.add_argument(
        "--no-figures",
        action="store_true",
        help="Markdown: do not write figures next to the output file",
    )
    parser.add_argument(
        "--surfaces",
        action="store_true",
        help="add 3-D surface views of the images of toy samples (at most 64 "
        "pixels a side), as the thesis' fig. 3.3",
    )


def run(args: argparse.Namespace) -> int:
    """``fusebench report``: a run's report in one format."""
    check_report_format(args.format, args.output)
    # converted here rather than by argparse, so that a bad value is one error line
    digits = (
        None
        if args.digits == "full"
        else number(int, within=DIGITS)(args.digits, option="--digits")
    )
    write_report(
        args.run_dir,
        args.format,
        args.output,
        digits,
        figures=not args.no_figures,
        surfaces=args.surfaces,
    )
    return 0


def write_report(
    run_dir: Path,
    format: str,
    output: Path | None,
    digits: int | None,
    figures: bool = True,
    surfaces: bool = False,
) -> None:
    """Write a run's report in one format to ``output``, or to standard output (not html).

    Parameters
    ----------
    run_dir : Path
        The run directory.
    format : {"md", "latex", "csv", "json", "html"}
        The report format (checked by :func:`~fusebench.cli.common.check_report_format`).
    output : Path, optional
        The file (None or ``-``: standard output); Markdown writes its figures to
        ``<stem>_figures/`` beside it (:func:`~fusebench.cli.common.write_markdown`).
    digits : int, optional
        Significant digits in md, latex and html tables; None for every digit.
    figures : bool
        Markdown to a file: write the figures.
    surfaces : bool
        Add 3-D surface views of toy samples.
    """
    from ..reports import build_report, render_csv, render_json, render_latex, render_markdown
    from ..reports.html import html_document

    report = build_report(run_dir, surfaces=surfaces)
    if format == "md":
        written = write_markdown(
            lambda folder, base: render_markdown(
                report, digits, figures_dir=folder, link_base=base
            ),
            output,
            figures,
        )
    else:
        text = {
            "latex": lambda: render_latex(report, digits),
            "csv": lambda: render_csv(report),
            "json": lambda: render_json(report),
            "html": lambda: html_document(report, digits),
        }[format]()
        written = write_output(text, output)
    if written is not None:
        print(f"wrote {written}")
