"""Renderings of a study of metrics against subjective scores (docs/reports.md).

:func:`fusebench.studies.subjective.subjective_study` runs the study (through the benchmark
runner) and returns a :class:`~fusebench.studies.subjective.Validation`. The renderers write the
thesis' table B.1 (rows criteria, columns metrics, with 95 % bootstrap intervals), the curve fitted
per metric and scatter plots of the scores against each metric, as Markdown, LaTeX (booktabs), CSV,
JSON or one self-contained HTML file. Scores a dataset marks as synthetic (``meta["synthetic"]``)
put a banner on every rendering.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from .._moved import moved_names
from ..images import write_bytes
from ..studies.subjective import Validation
from .figures import scatter_fit
from .html import STYLE, embedded_figure, escape, js_number
from .render import escape_latex, escape_markdown, markdown_table, plain_value
from .subjective import (
    CONFIDENCE,
    MISSING,
    PARAMETER_NAMES,
    Fit,
    criteria_intervals,
    criteria_table,
    format_criteria_table,
)

SYNTHETIC_BANNER = "SYNTHETIC opinion scores — for exercising the machinery only"
SYNTHETIC_NOTE = (
    "The dataset's scores come from a made-up model, not from observers: the criteria "
    "say how each metric follows that model, nothing about human perception."
)
# the thesis' table B.1 calls the PLCC after the fit "CORR"
ROW_LABELS = {"PLCC": "CORR (PLCC)"}
DECIMALS = 3
FIT_HEADER = ("metric", "model", "parameters", "n", "attempts")


# --- shared pieces -------------------------------------------------------------------------------


def _title(validation: Validation) -> str:
    return f"Metrics against subjective scores: {validation.dataset}"


def _description(validation: Validation) -> str:
    params = ", ".join(f"{key}={_value_text(value)}" for key, value in validation.params.items())
    summary = validation.summary
    return (
        f"Dataset {validation.dataset}"
        + (f" ({params})" if params else "")
        + f" · {validation.samples} images · scores "
        + ("with" if validation.has_std else "without")
        + " standard deviations · run directory "
        f"{validation.run_dir} ({summary.tasks_computed} of {summary.tasks_total} task(s) "
        f"computed now)."
    )


def _value_text(value: Any) -> str:
    """A parameter value as ``--param`` takes it (``camera,moon`` for a tuple)."""
    return ",".join(map(str, value)) if isinstance(value, (tuple, list)) else str(value)


def _table_note(validation: Validation) -> str:
    if validation.n_bootstrap:
        intervals = (
            f"{CONFIDENCE * 100:g} % percentile bootstrap intervals in brackets "
            f"({validation.n_bootstrap} resamples of the images, curve refitted in each, "
            f"seed {validation.seed})"
        )
    else:
        intervals = "no bootstrap intervals (0 resamples)"
    return (
        f"{intervals}. CORR is the PLCC between the fitted curve Q(x) and the scores, RMSE their "
        "root-mean-square difference (score units); SROCC and KROCC are between the metric and "
        "the scores, so their sign shows the metric's direction; OR is the fraction of images "
        "with |score − Q(x)| > 2·std (only with standard deviations). "
        f"{MISSING} = undefined (see the notes)."
    )


def _rows(validation: Validation) -> pd.DataFrame:
    """Table B.1 as text cells, rows relabelled as the thesis prints them."""
    table = format_criteria_table(validation.evaluations, DECIMALS)
    return table.rename(index=ROW_LABELS)


def _parameters(fit: Fit) -> str:
    return (
        ", ".join(
            f"{name} = {value:.4g}" for name, value in zip(PARAMETER_NAMES[fit.model], fit.params)
        )
        or MISSING
    )


def _attempts(fit: Fit) -> str:
    return "; ".join(
        f"{attempt.model} {attempt.status}: {attempt.message}" for attempt in fit.attempts
    )


def _fit_rows(validation: Validation) -> list[list[str]]:
    """metric, model, parameters, n (dropped), attempts."""
    rows = []
    for label, result in validation.evaluations.items():
        fit = result["fit"]
        used = f"{result['n']}" + (f" ({result['dropped']} dropped)" if result["dropped"] else "")
        rows.append([label, fit.model, _parameters(fit), used, _attempts(fit)])
    return rows


def validation_figures(
    validation: Validation, folder: str | Path, pdf: bool = True
) -> list[tuple[str, str, list[Path]]]:
    """Draw one scatter plot per metric into ``folder``: (metric, caption, paths).

    File names come from the metric's position only (``scatter-<i>``), since labels may hold any
    character.
    """
    ylabel = "synthetic opinion score" if validation.synthetic else "subjective score"
    figures = []
    for index, (label, result) in enumerate(validation.evaluations.items()):
        pairs = validation.data[validation.data["metric"] == label]
        fit = result["fit"]
        title = f"{label}: CORR {_short(result['plcc'])}, SROCC {_short(result['srocc'])}" + (
            " (SYNTHETIC scores)" if validation.synthetic else ""
        )
        paths = scatter_fit(
            pairs["value"],
            pairs["score"],
            fit,
            Path(folder) / f"scatter-{index}",
            title=title,
            xlabel=label,
            ylabel=ylabel,
            pdf=pdf,
        )
        figures.append((label, f"{ylabel} against {label}, fitted curve {fit.model}", paths))
    return figures


def _short(value: float) -> str:
    return MISSING if not math.isfinite(value) else f"{value:.{DECIMALS}f}"


# --- Markdown ------------------------------------------------------------------------------------


def validation_markdown(
    validation: Validation,
    figures_dir: str | Path | None = None,
    link_base: str | Path | None = None,
) -> str:
    """Table B.1, the fitted curves and the notes as Markdown.

    Parameters
    ----------
    figures_dir : str or Path, optional
        Write the scatter plots (PNG and PDF) here and link the PNGs, relative to ``link_base``
        (the Markdown file's folder).
    """
    lines = [f"# {escape_markdown(_title(validation))}", ""]
    if validation.synthetic:
        lines += [
            f"> **{escape_markdown(SYNTHETIC_BANNER)}.** {escape_markdown(SYNTHETIC_NOTE)}",
            "",
        ]
    rows = _rows(validation)
    lines += [
        escape_markdown(_description(validation)),
        "",
        "## Table B.1: criteria per metric",
        "",
        markdown_table(
            ["criterion", *rows.columns], [[label, *rows.loc[label]] for label in rows.index]
        ),
        "",
        escape_markdown(_table_note(validation)),
        "",
        "## Fitted curves",
        "",
        "The 5-parameter logistic of Sheikh, Sabir & Bovik (2006), falling back to the "
        "4-parameter logistic and then to a straight line; every attempt is listed.",
        "",
        markdown_table(FIT_HEADER, _fit_rows(validation), numeric_from=len(FIT_HEADER)),
        "",
    ]
    notes = [
        (label, note)
        for label, result in validation.evaluations.items()
        for note in result["notes"]
    ]
    if notes:
        lines += [
            "## Notes",
            "",
            *(f"- **{escape_markdown(label)}**: {escape_markdown(note)}" for label, note in notes),
            "",
        ]
    if figures_dir is not None:
        lines += ["## Scatter plots", ""]
        for _, caption, paths in validation_figures(validation, figures_dir):
            target = Path(paths[0]).relative_to(link_base) if link_base is not None else paths[0]
            lines += [f"![{escape_markdown(caption)}]({Path(target).as_posix()})", ""]
    return "\n".join(lines).rstrip() + "\n"


# --- LaTeX ---------------------------------------------------------------------------------------


def validation_latex(validation: Validation) -> str:
    r"""Table B.1 and the fitted curves as two booktabs tables (needs ``\usepackage{booktabs}``)."""
    banner = SYNTHETIC_BANNER.replace("—", "---")
    rows = _rows(validation)
    columns = list(rows.columns)
    header = "\n".join(
        [
            f"% {escape_latex(_title(validation))}",
            *([f"% {banner}"] if validation.synthetic else []),
            "% needs \\usepackage{booktabs}",
        ]
    )

    def cell(text: str) -> str:
        return "--" if text == MISSING else escape_latex(text)

    criteria = [
        r"\begin{table}[htbp]",
        r"\centering",
        r"\begin{tabular}{l" + "r" * len(columns) + "}",
        r"\toprule",
        " & ".join(["Criterion", *map(escape_latex, columns)]) + r" \\",
        r"\midrule",
        *(
            " & ".join([escape_latex(label), *map(cell, rows.loc[label])]) + r" \\"
            for label in rows.index
        ),
        r"\bottomrule",
        r"\end{tabular}",
    ]
    # written for LaTeX rather than escaped: the plain note's |, >, − and · would not typeset
    intervals = (
        f"{CONFIDENCE * 100:g}\\,\\% bootstrap intervals in brackets "
        f"({validation.n_bootstrap} resamples, seed {validation.seed})"
        if validation.n_bootstrap
        else "no bootstrap intervals"
    )
    caption = (
        f"{escape_latex(validation.dataset)}, {validation.samples} images: criteria of the "
        f"metrics against the subjective scores; {intervals}. CORR: PLCC of the fitted curve "
        r"$Q(x)$; SROCC, KROCC: rank correlations of the metric with the scores; RMSE in "
        r"score units; OR: fraction of images with $|y - Q(x)| > 2\sigma$; -- undefined."
    )
    if validation.synthetic:
        caption = rf"\textbf{{{banner}.}} " + caption
    criteria += [rf"\caption{{{caption}}}", r"\end{table}"]

    fits = [
        r"\begin{table}[htbp]",
        r"\centering",
        r"\begin{tabular}{llll}",
        r"\toprule",
        r"Metric & Model & Parameters & $n$ \\",
        r"\midrule",
        *(" & ".join(map(cell, row[:4])) + r" \\" for row in _fit_rows(validation)),
        r"\bottomrule",
        r"\end{tabular}",
        rf"\caption{{{escape_latex(validation.dataset)}: curves fitted to the scores "
        r"(5-parameter logistic, else 4-parameter logistic, else linear).}",
        r"\end{table}",
    ]
    return "\n\n".join([header, "\n".join(criteria), "\n".join(fits)]) + "\n"


# --- CSV and JSON --------------------------------------------------------------------------------

CSV_COLUMNS = (
    "dataset",
    "metric",
    "criterion",
    "value",
    "ci_low",
    "ci_high",
    "n",
    "dropped",
    "model",
    "parameters",
    "synthetic",
)


def validation_frame(validation: Validation) -> pd.DataFrame:
    """One row per (metric, criterion) at full precision, with the fit and the synthetic flag.

    ``parameters`` is the fit's parameters as a JSON object (name → value).
    """
    values = criteria_table(validation.evaluations)
    low, high = criteria_intervals(validation.evaluations)
    rows = []
    for label, result in validation.evaluations.items():
        fit = result["fit"]
        parameters = json.dumps(dict(zip(PARAMETER_NAMES[fit.model], fit.params)))
        for criterion in values.index:
            rows.append(
                (
                    validation.dataset,
                    label,
                    criterion,
                    values.loc[criterion, label],
                    low.loc[criterion, label],
                    high.loc[criterion, label],
                    result["n"],
                    result["dropped"],
                    fit.model,
                    parameters,
                    validation.synthetic,
                )
            )
    return pd.DataFrame(rows, columns=list(CSV_COLUMNS))


def validation_csv(validation: Validation) -> str:
    """:func:`validation_frame` as CSV (NaN as ``nan``)."""
    return validation_frame(validation).to_csv(index=False, na_rep="nan")


def validation_json(validation: Validation) -> str:
    """Everything at full precision: criteria with intervals, fits, notes and the paired data.

    NaN is ``null``; an infinite metric value (PSNR of an identical image) is ``Infinity``.
    """
    values = criteria_table(validation.evaluations)
    low, high = criteria_intervals(validation.evaluations)
    metrics = {}
    for label, result in validation.evaluations.items():
        fit = result["fit"]
        metrics[label] = {
            "criteria": {
                criterion: {
                    "value": plain_value(values.loc[criterion, label]),
                    "ci": [
                        plain_value(low.loc[criterion, label]),
                        plain_value(high.loc[criterion, label]),
                    ],
                }
                for criterion in values.index
            },
            "fit": {
                "model": fit.model,
                "params": dict(zip(PARAMETER_NAMES[fit.model], fit.params)),
                "attempts": [
                    {"model": a.model, "status": a.status, "message": a.message}
                    for a in fit.attempts
                ],
            },
            "n": result["n"],
            "dropped": result["dropped"],
            "bootstrap": result["bootstrap"],
            "notes": list(result["notes"]),
        }
    document = {
        "title": _title(validation),
        "synthetic": validation.synthetic,
        "banner": SYNTHETIC_BANNER if validation.synthetic else None,
        "dataset": validation.dataset,
        "params": dict(validation.params),
        "samples": validation.samples,
        "run_dir": str(validation.run_dir),
        "tasks_total": validation.summary.tasks_total,
        "tasks_computed": validation.summary.tasks_computed,
        "seed": validation.seed,
        "n_bootstrap": validation.n_bootstrap,
        "confidence": CONFIDENCE,
        "metrics": metrics,
        "data": [
            {key: plain_value(value) for key, value in row.items()}
            for row in validation.data.to_dict(orient="records")
        ],
    }
    return json.dumps(document, indent=1, default=str) + "\n"


# --- HTML ----------------------------------------------------------------------------------------

BANNER_STYLE = """
.banner { border: 3px solid #b00; background: #fee; color: #800; font-weight: 700;
          font-size: 1.2em; padding: 0.6em 1em; }
"""


def validation_html(validation: Validation, path: str | Path) -> Path:
    """Write table B.1, the fits, the notes and the scatter plots as one self-contained HTML file.

    See :func:`validation_html_document`.

    Returns
    -------
    Path
        ``path``.
    """
    return write_bytes(Path(path), validation_html_document(validation).encode("utf-8"))


def validation_html_document(validation: Validation) -> str:
    """Table B.1, the fits, the notes and the scatter plots as one self-contained HTML document.

    The scatter plots are embedded PNGs; every text from the dataset or the metrics is escaped.
    Value cells hold the full-precision value and interval in ``data-value``, ``data-low`` and
    ``data-high``.
    """
    title = _title(validation)
    rows = _rows(validation)
    values = criteria_table(validation.evaluations)
    low, high = criteria_intervals(validation.evaluations)
    labels = list(rows.columns)
    body = []
    for position, criterion in enumerate(rows.index):
        cells = "".join(
            f'<td data-metric="{escape(label)}" data-value="{js_number(values.iat[position, j])}" '
            f'data-low="{js_number(low.iat[position, j])}" '
            f'data-high="{js_number(high.iat[position, j])}" '
            f'title="{escape(f"{label} · {criterion}")}">{escape(rows.iat[position, j])}</td>'
            for j, label in enumerate(labels)
        )
        body.append(f'<tr><th scope="row">{escape(criterion)}</th>{cells}</tr>')
    criteria = (
        f'<table class="criteria"><caption>table B.1: criteria per metric</caption>'
        f"{_header(['criterion', *labels])}<tbody>{''.join(body)}</tbody></table>"
    )
    fits = (
        f'<table class="fits"><caption>fitted curves</caption>{_header(FIT_HEADER)}<tbody>'
        + "".join(
            "<tr>" + "".join(f"<td>{escape(text)}</td>" for text in row) + "</tr>"
            for row in _fit_rows(validation)
        )
        + "</tbody></table>"
    )
    notes = "".join(
        f"<li><strong>{escape(label)}</strong>: {escape(note)}</li>"
        for label, result in validation.evaluations.items()
        for note in result["notes"]
    )
    with tempfile.TemporaryDirectory(prefix="fusebench-subjective-") as folder:
        figures = [
            embedded_figure(caption, paths)
            for _, caption, paths in validation_figures(validation, folder, pdf=False)
        ]
    banner = (
        [f'<p class="banner" role="alert">{escape(SYNTHETIC_BANNER)}. {escape(SYNTHETIC_NOTE)}</p>']
        if validation.synthetic
        else []
    )
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{escape(title)}</title>",
            f"<style>{STYLE}{BANNER_STYLE}</style>",
            "</head>",
            "<body>",
            f"<h1>{escape(title)}</h1>",
            *banner,
            f'<p class="note">{escape(_description(validation))}</p>',
            criteria,
            f'<p class="note">{escape(_table_note(validation))}</p>',
            fits,
            *([f"<h2>Notes</h2><ul>{notes}</ul>"] if notes else []),
            "<h2>Scatter plots</h2>",
            *figures,
            "</body>",
            "</html>",
            "",
        ]
    )


def _header(labels: Sequence[str]) -> str:
    return (
        "<thead><tr>"
        + "".join(f'<th scope="col">{escape(label)}</th>' for label in labels)
        + "</tr></thead>"
    )


# the study itself lived here before it moved to fusebench.studies.subjective
__getattr__ = moved_names(__name__, "fusebench.studies.subjective")
