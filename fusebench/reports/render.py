"""A :class:`~fusebench.reports.report.Report` as Markdown, LaTeX (booktabs), CSV or JSON.

Numbers are rounded to ``digits`` significant digits per row (the same decimals across a row,
more where a best and a non-best value would otherwise print alike), or written in full with
``digits=None``. Missing or failed values print as "—" (LaTeX "--"), never as 0.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..bench.identity import identity_line
from .detection import SCORE_COLUMNS
from .report import GRID_SAMPLES, MISSING, DatasetReport, Figure, Report, report_figures
from .tables import MEAN_RANK_LABEL, DatasetTable, format_row

MARKDOWN_SPECIAL = str.maketrans({c: "\\" + c for c in "\\`*_[]<>|#"})
MARKDOWN_SPELLINGS = {"nan": MISSING}
LATEX_SPELLINGS = {"nan": "--"}
LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}


def escape_markdown(text: str) -> str:
    """Text safe inside a Markdown table cell (no markup, no HTML, no column break)."""
    return str(text).translate(MARKDOWN_SPECIAL).replace("\n", " ")


def escape_latex(text: str) -> str:
    """``text`` with LaTeX's special characters escaped and newlines made spaces."""
    return "".join(LATEX_SPECIAL.get(c, c) for c in str(text)).replace("\n", " ")


def number_cells(
    values, best=None, digits: int | None = 4, spellings: Mapping[str, str] = MARKDOWN_SPELLINGS
) -> list[str]:
    """Formatted values of one row, as :func:`.tables.format_row` writes them.

    ``best`` marks (or None) decide the extra digits, not the markup; ``spellings`` replaces
    the non-finite values' text (each format shows missing and infinite values its own way).
    """
    values = np.asarray(values, dtype=float)
    marks = np.zeros(values.shape, dtype=bool) if best is None else np.asarray(best, dtype=bool)
    return [spellings.get(cell, cell) for cell in format_row(values, marks, digits)]


# --- Markdown ------------------------------------------------------------------------------------


def render_markdown(
    report: Report,
    digits: int | None = 4,
    figures_dir: Path | None = None,
    link_base: Path | None = None,
) -> str:
    """The whole report as Markdown.

    Parameters
    ----------
    digits : int or None
        Significant digits; None writes every value in full.
    figures_dir : Path, optional
        Write the figures (PNG and PDF) here and link the PNGs, relative to ``link_base`` (the
        Markdown file's folder).
    """
    lines = [
        f"# fusebench report: {escape_markdown(report.run.get('suite_name') or '')}",
        "",
        provenance_text(report, escape_markdown),
        "",
        (
            "Tables: means over samples"
            + (
                f", {digits} significant digits (full precision: "
                "`fusebench report --format csv` or `json`)"
                if digits
                else ", full precision"
            )
            + "; **bold** = best per row by the metric's direction; — = failed or missing."
        ),
        "",
    ]
    figures = (
        report_figures(report, figures_dir)
        if figures_dir is not None
        else [None] * len(report.datasets)
    )
    for dataset, dataset_figures in zip(report.datasets, figures):
        lines += _markdown_dataset(dataset, digits, dataset_figures, link_base)
    failures = report.failures
    if not failures.empty:
        lines += [
            f"## Failed or missing scores ({len(failures)})",
            "",
            markdown_table(
                ["dataset", "sample", "algorithm", "metric", "status", "error"],
                [
                    [
                        row.dataset,
                        row.sample,
                        row.algorithm,
                        f"{row.metric}:{row.variant}",
                        row.status,
                        row.error or "",
                    ]
                    for row in failures.itertuples()
                ],
            ),
            "",
        ]
    return "\n".join(lines).rstrip() + "\n"


def _markdown_dataset(
    dataset: DatasetReport,
    digits: int | None,
    figures: Sequence[Figure] | None,
    link_base: Path | None,
) -> list[str]:
    table, summary = dataset.table, dataset.summary
    plural = "" if table.samples == 1 else "s"
    lines = [
        f"## {escape_markdown(dataset.dataset)} ({table.samples} sample{plural})",
        "",
        _markdown_thesis_table(table, digits),
        "",
    ]
    if table.note:
        lines += [f"Colour: {escape_markdown(table.note)}.", ""]
    algorithms = list(summary.mean.columns)  # those with a successful score
    mean_std = [
        [
            label,
            *(
                _mean_std(summary.mean.loc[label, a], summary.std.loc[label, a], digits)
                for a in algorithms
            ),
        ]
        for label in summary.mean.index
    ]
    lines += [
        "### Mean ± standard deviation over samples",
        "",
        markdown_table(["metric", *algorithms], mean_std),
        "",
    ]
    ranks = [
        [f"mean rank: {label}", *number_cells(summary.ranks.loc[label], None, digits)]
        for label in summary.ranks.index
    ]
    ranks.append(["**mean rank, all metrics**", *number_cells(summary.mean_ranks, None, digits)])
    wins = [
        [f"wins: {label}", *map(str, summary.wins.loc[label].astype(int))]
        for label in summary.wins.index
    ]
    wins.append(["**wins, all metrics**", *map(str, summary.total_wins.astype(int))])
    lines += [
        "### Ranks (1 = best) and wins (samples where best, ties count for each)",
        "",
        markdown_table(["", *algorithms], ranks + wins),
        "",
        friedman_text(summary),
        "",
    ]
    lines += [
        "### Discrimination: spread of each metric across algorithms",
        "",
        markdown_table(
            ["metric", "spread"],
            [
                [label, cell]
                for label, cell in zip(
                    summary.spread.index, number_cells(summary.spread, None, digits)
                )
            ],
        ),
        "",
    ]
    tau = summary.agreement
    lines += [
        "### Agreement between metrics: Kendall's τ of the algorithm rankings they induce",
        "",
        markdown_table(
            ["", *tau.columns],
            [
                [label, *number_cells(tau.loc[label], None, 3 if digits else None)]
                for label in tau.index
            ],
        ),
        "",
    ]
    if dataset.detection is not None:
        lines += [
            "### Concealed-weapon detection (thesis tables 4.2 and 4.3)",
            "",
            detection_markdown(*dataset.detection, digits),
            "",
        ]
    if figures is not None:
        lines += _markdown_figures(dataset, figures, link_base)
    lines += ["### Per sample", ""]
    for sample, sample_table in dataset.samples:
        lines += [
            f"#### {escape_markdown(sample)}",
            "",
            _markdown_thesis_table(sample_table, digits),
            "",
        ]
    return lines


def _markdown_thesis_table(table: DatasetTable, digits: int | None) -> str:
    rows = []
    for label in table.means.index:
        cells = number_cells(table.means.loc[label], table.best.loc[label], digits)
        rows.append(
            [
                label,
                table.directions[label],
                *(
                    f"**{cell}**" if best else cell
                    for cell, best in zip(cells, table.best.loc[label])
                ),
            ]
        )
    ranks = table.mean_ranks
    rank_best = ranks.eq(ranks.min())
    rows.append(
        [
            MEAN_RANK_LABEL,
            "lower",
            *(
                f"**{cell}**" if best else cell
                for cell, best in zip(number_cells(ranks, rank_best, digits), rank_best)
            ),
        ]
    )
    return markdown_table(["metric", "better", *table.means.columns], rows, numeric_from=2)


def detection_markdown(sweep: pd.DataFrame, schemes: pd.DataFrame, digits: int | None = 3) -> str:
    """Markdown of :func:`~fusebench.reports.detection.detection_tables`' tables, with captions."""

    def rows(table: pd.DataFrame) -> list[list[str]]:
        columns = [number_cells(table[name], None, digits) for name in SCORE_COLUMNS]
        return [[str(key), *cells] for key, *cells in zip(table.index, *columns)]

    return "\n".join(
        [
            "Table 4.2: detection with FCM clustering against the number of clusters K (mean over "
            "samples; accuracy = |A∩B|/|A|, reliability = |A∩B|/|B|, A the ground truth, B the "
            "detection).",
            "",
            markdown_table(["K", *SCORE_COLUMNS], rows(sweep)),
            "",
            f"Table 4.3: detection with each clustering scheme at K = {schemes.attrs.get('K')} "
            "(mean over samples).",
            "",
            markdown_table(["scheme", *SCORE_COLUMNS], rows(schemes)),
        ]
    )


def markdown_table(
    header: Sequence[str], rows: Sequence[Sequence[str]], numeric_from: int = 1
) -> str:
    """A pipe table; cells are escaped except the ones this module marks up (``**…**``)."""

    def cell(text: str) -> str:
        text = str(text)
        if text.startswith("**") and text.endswith("**") and len(text) > 4:
            return f"**{escape_markdown(text[2:-2])}**"
        return escape_markdown(text)

    align = ["---" if i < numeric_from else "---:" for i in range(len(header))]
    return "\n".join(
        "| " + " | ".join(parts) + " |"
        for parts in [[cell(h) for h in header], align, *[[cell(c) for c in row] for row in rows]]
    )


def _markdown_figures(
    dataset: DatasetReport, figures: Sequence[Figure], link_base: Path | None
) -> list[str]:
    lines = ["### Figures", ""]
    for _, caption, paths in figures:
        target = paths[0].relative_to(link_base) if link_base is not None else paths[0]
        lines += [f"![{escape_markdown(caption)}]({target.as_posix()})", ""]
    if len(dataset.samples) > GRID_SAMPLES:
        lines += [
            f"Image grids of the first {GRID_SAMPLES} of {len(dataset.samples)} samples only.",
            "",
        ]
    return lines


def _mean_std(mean: float, std: float, digits: int | None) -> str:
    if math.isnan(mean):
        return MISSING
    low, spread = number_cells(pd.Series([mean, std]), None, digits)
    return low if math.isnan(std) else f"{low} ± {spread}"


def provenance_text(report: Report, escape: Callable[[str], str]) -> str:
    """One paragraph: which run, which suite, which software on which machine."""
    run, details = report.run, report.provenance
    versions = ", ".join(
        f"{name} {version}" for name, version in details.get("dependencies", {}).items() if version
    )
    # plugins that are not fusebench's own, for runs that record them
    plugins = "".join(
        f" · plugin {identity_line(record)}" for record in details.get("plugins") or ()
    )
    return escape(
        f"Run {run['run_id']} of {report.run_dir} · suite {run.get('suite_name')} "
        f"({run.get('suite_source')}, sha256 {run.get('suite_hash')}) · {run['status']}, "
        f"{run['started_at']} → {run.get('finished_at') or 'not finished'} · fusebench "
        f"{run.get('fusebench_version')} · Python {details.get('python', '?')} on "
        f"{details.get('platform', '?')} ({details.get('cpus', '?')} CPUs) · scheduler "
        f"{run.get('scheduler')}, {run.get('workers')} worker(s) · {versions}{plugins}"
    )


def friedman_text(summary) -> str:
    """A sentence on the summary's Friedman test and Nemenyi critical difference."""
    test = summary.friedman
    if test is None:
        return "Friedman test: not applicable (fewer than 2 algorithms or complete blocks)."
    return (
        f"Friedman test over {test.blocks} complete (sample, metric) blocks and "
        f"{test.treatments} algorithms: χ² = {test.statistic:.4g}, p = {test.p_value:.3g}; "
        f"Nemenyi critical difference at α = {test.alpha}: CD = {test.critical_difference:.4g} "
        f"(mean ranks closer than CD are not significantly different)."
    )


# --- LaTeX ---------------------------------------------------------------------------------------


def render_latex(report: Report, digits: int | None = 4) -> str:
    r"""One booktabs ``table`` per dataset: the thesis layout plus the mean-rank row.

    Needs ``\usepackage{booktabs}`` in the preamble.
    """
    parts = [
        f"% fusebench report: {escape_latex(provenance_text(report, str))}",
        "% needs \\usepackage{booktabs}",
    ]
    for dataset in report.datasets:
        table, summary = dataset.table, dataset.summary
        columns = list(table.means.columns)
        lines = [
            r"\begin{table}[htbp]",
            r"\centering",
            r"\begin{tabular}{ll" + "r" * len(columns) + "}",
            r"\toprule",
            " & ".join(["Metric", "Better", *map(escape_latex, columns)]) + r" \\",
            r"\midrule",
        ]
        for label in table.means.index:
            cells = number_cells(
                table.means.loc[label], table.best.loc[label], digits, LATEX_SPELLINGS
            )
            cells = [
                rf"\textbf{{{c}}}" if best else c for c, best in zip(cells, table.best.loc[label])
            ]
            lines.append(
                " & ".join([escape_latex(label), table.directions[label], *cells]) + r" \\"
            )
        ranks = table.mean_ranks
        rank_best = ranks.eq(ranks.min())
        cells = [
            rf"\textbf{{{c}}}" if best else c
            for c, best in zip(number_cells(ranks, rank_best, digits, LATEX_SPELLINGS), rank_best)
        ]
        lines += [
            r"\midrule",
            " & ".join(["Mean rank", "lower", *cells]) + r" \\",
            r"\bottomrule",
            r"\end{tabular}",
        ]
        plural = "" if table.samples == 1 else "s"
        caption = (
            f"{escape_latex(dataset.dataset)} ({table.samples} sample{plural}): means over "
            f"samples; bold: best per row"
        )
        if summary.friedman is not None:
            caption += (
                f"; Friedman $\\chi^2 = {summary.friedman.statistic:.4g}$, "
                f"$p = {summary.friedman.p_value:.3g}$, Nemenyi CD = "
                f"{summary.friedman.critical_difference:.3g}"
            )
        lines += [rf"\caption{{{caption}.}}", r"\end{table}"]
        parts.append("\n".join(lines))
        if dataset.detection is not None:
            parts.append(_latex_detection(dataset, digits))
    return "\n\n".join(parts) + "\n"


def _latex_detection(dataset: DatasetReport, digits: int | None) -> str:
    """The thesis' tables 4.2 and 4.3 side by side in one booktabs table."""
    sweep, schemes = dataset.detection
    lines = [r"\begin{table}[htbp]", r"\centering"]
    for table, row_name in ((sweep, "$K$"), (schemes, "Scheme")):
        columns = [
            number_cells(table[name], None, digits, LATEX_SPELLINGS) for name in SCORE_COLUMNS
        ]
        lines += [
            r"\begin{tabular}{lrr}",
            r"\toprule",
            " & ".join([row_name, "Accuracy", "Reliability"]) + r" \\",
            r"\midrule",
        ]
        lines += [
            " & ".join([escape_latex(str(key)), *cells]) + r" \\"
            for key, *cells in zip(table.index, *columns)
        ]
        lines += [r"\bottomrule", r"\end{tabular}", r"\quad"]
    lines[-1:] = [
        rf"\caption{{{escape_latex(dataset.dataset)}: concealed-weapon detection, mean over "
        rf"samples. Left: FCM against the number of clusters $K$ (thesis table 4.2); "
        rf"right: clustering schemes at $K = {schemes.attrs.get('K')}$ (table 4.3).}}",
        r"\end{table}",
    ]
    return "\n".join(lines)


# --- CSV and JSON --------------------------------------------------------------------------------

SUMMARY_COLUMNS = (
    "dataset",
    "samples",
    "metric",
    "direction",
    "algorithm",
    "mean",
    "std",
    "mean_rank",
    "wins",
    "best",
)


def summary_frame(report: Report) -> pd.DataFrame:
    """One row per (dataset, metric, algorithm): mean, std, mean rank, wins, best mark."""
    rows = []
    for dataset in report.datasets:
        table, summary = dataset.table, dataset.summary
        # configurations that failed everywhere are rows too, with missing values
        std, ranks, wins = (
            frame.reindex(index=table.means.index, columns=table.means.columns)
            for frame in (summary.std, summary.ranks, summary.wins)
        )
        for label in table.means.index:
            for algorithm in table.means.columns:
                rows.append(
                    (
                        dataset.dataset,
                        table.samples,
                        label,
                        table.directions[label],
                        algorithm,
                        table.means.loc[label, algorithm],
                        std.loc[label, algorithm],
                        ranks.loc[label, algorithm],
                        wins.loc[label, algorithm],
                        bool(table.best.loc[label, algorithm]),
                    )
                )
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS)).astype({"wins": "Int64"})


def render_csv(report: Report) -> str:
    """The summary table (:func:`summary_frame`) at full precision."""
    return summary_frame(report).to_csv(index=False, na_rep="nan")


def render_json(report: Report) -> str:
    """Run, provenance, every dataset's summary and the failures, at full precision.

    NaN is ``null``; infinite values are ``Infinity`` (as Python's ``json`` writes them).
    """

    def frame(data: pd.DataFrame) -> dict:
        return {
            str(row): {str(col): plain_value(data.loc[row, col]) for col in data.columns}
            for row in data.index
        }

    def series(data: pd.Series) -> dict:
        return {str(key): plain_value(value) for key, value in data.items()}

    datasets = []
    for dataset in report.datasets:
        summary = dataset.summary
        test = summary.friedman
        datasets.append(
            {
                "dataset": dataset.dataset,
                "samples": dataset.table.samples,
                "directions": series(dataset.table.directions),
                "mean": frame(dataset.table.means),
                "std": frame(summary.std),
                "best": frame(dataset.table.best),
                "ranks": frame(summary.ranks),
                "mean_ranks": series(summary.mean_ranks),
                "wins": frame(summary.wins),
                "total_wins": series(summary.total_wins),
                "friedman": None
                if test is None
                else {
                    "statistic": test.statistic,
                    "p_value": test.p_value,
                    "blocks": test.blocks,
                    "treatments": test.treatments,
                    "critical_difference": test.critical_difference,
                    "alpha": test.alpha,
                },
                "spread": series(summary.spread),
                "agreement": frame(summary.agreement),
                "detection": None
                if dataset.detection is None
                else {
                    "sweep": frame(dataset.detection[0]),
                    "schemes": frame(dataset.detection[1]),
                    "K": dataset.detection[1].attrs.get("K"),
                },
            }
        )
    failures = report.failures[
        ["dataset", "sample", "algorithm", "metric", "variant", "status", "error"]
    ]
    document = {
        "run": report.run,
        "provenance": report.provenance,
        "datasets": datasets,
        "failures": [
            {k: plain_value(v) for k, v in row.items()}
            for row in failures.to_dict(orient="records")
        ],
    }
    return json.dumps(document, indent=1, default=str) + "\n"


def plain_value(value):
    """NumPy scalars as Python ones, NaN/None as None."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return None if math.isnan(value) else float(value)
    return value
