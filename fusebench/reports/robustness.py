"""Renderings of a misregistration study (:mod:`fusebench.studies.robustness`).

:func:`misregistration_figure` plots metric against misregistration; :func:`mean_study` averages
the study's pairs and adds the change from the registered condition, :func:`relative_drops` picks
that change at the largest shift and at the largest scale change, and
:func:`robustness_markdown`, :func:`robustness_latex` and :func:`robustness_json` render both (the
``fusebench robustness`` command). The study's conventions (shift, scale, margin, what is scored
against) are in :mod:`fusebench.studies.robustness`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .._moved import moved_names
from ..errors import InputError
from ..registry import DIRECTION_PHRASES, METRICS
from .figures import LITERAL_TEXT, save_figure
from .render import escape_latex, escape_markdown, markdown_table, number_cells, plain_value
from .report import MISSING

CONDITION = ["shift", "scale", "algorithm", "metric"]  # what identifies a condition's value


def misregistration_figure(
    frame: pd.DataFrame, stem, title: str = "", pdf: bool = True
) -> list[Path]:
    """Metric against misregistration, one line per algorithm, one column per metric.

    The first row plots the metrics against the shift at the smallest scale change (0), the
    second against the scale change at the smallest shift (0). A row whose slice holds fewer
    than two misregistration levels is left out.

    Returns
    -------
    list of pathlib.Path
        ``[png, pdf]`` (``[png]`` with ``pdf=False``).
    """
    if frame.empty:
        raise InputError("misregistration_figure needs a non-empty study")
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(embedded_figure(frame, title), Path(stem), pdf)


def _slices(frame: pd.DataFrame) -> list[tuple[str, pd.DataFrame, float]]:
    """``(axis, rows, base)`` of the one-axis slices through the least misregistered condition.

    The shifts at the smallest scale change and the scale changes at the smallest shift (``base``
    is the other axis' level), each only when it holds two or more levels.
    """
    slices = []
    for axis, other in (("shift", "scale"), ("scale", "shift")):
        base = frame[other].abs().min()
        rows = frame[frame[other].abs() == base]
        if rows[axis].nunique() > 1:
            slices.append((axis, rows, base))
    return slices


def embedded_figure(frame: pd.DataFrame, title: str) -> Figure:
    """The misregistration figure: one row of panels per one-axis slice, one column per metric."""
    metrics = list(dict.fromkeys(frame["metric"]))
    algorithms = list(dict.fromkeys(frame["algorithm"]))
    labels = {
        "shift": "shift (px, x and y; scale change {:g})",
        "scale": "scale change s (×(1+s); shift {:g} px)",
    }
    panels = [(axis, rows, labels[axis].format(base)) for axis, rows, base in _slices(frame)]
    if not panels:
        panels.append(("shift", frame, "shift (px)"))
    fig = Figure(figsize=(3.2 * len(metrics) + 0.4, 2.8 * len(panels) + 0.6), layout="constrained")
    axes = fig.subplots(len(panels), len(metrics), squeeze=False)
    for r, (axis_name, data, xlabel) in enumerate(panels):
        for c, metric in enumerate(metrics):
            ax = axes[r][c]
            for algorithm in algorithms:
                line = data[(data["metric"] == metric) & (data["algorithm"] == algorithm)]
                line = line.groupby(axis_name)["value"].mean().sort_index()
                ax.plot(line.index.to_numpy(), line.to_numpy(), marker="o", label=str(algorithm))
            ax.set_title(str(metric))
            ax.set_xlabel(xlabel)
            ax.grid(alpha=0.3)
            if c == 0:
                ax.set_ylabel("score")
    axes[0][-1].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


# --- several samples -----------------------------------------------------------------------------

DROP_COLUMNS = ["metric", "algorithm", "axis", "shift", "scale", "value", "relative_change"]


def mean_study(frame: pd.DataFrame) -> pd.DataFrame:
    """Mean over samples of misregistration studies, and its change from the registered condition.

    Parameters
    ----------
    frame : pandas.DataFrame
        :func:`fusebench.studies.robustness.misregistration_study` rows (columns ``shift``,
        ``scale``, ``algorithm``, ``metric``, ``value``; several pairs), every pair over the
        same conditions.

    Returns
    -------
    pandas.DataFrame
        ``shift, scale, algorithm, metric, value, relative_change`` in the study's order, one row
        per condition: ``value`` is the mean over the samples (NaN if a sample's is NaN) and
        ``relative_change = (value − registered) / |registered|``, where ``registered`` is the value
        at the smallest shift and scale change (NaN where ``registered`` is 0).

    Raises
    ------
    InputError
        An empty frame, or samples that cover different conditions.
    """
    if frame.empty:
        raise InputError("mean_study needs a non-empty study")
    groups = frame.groupby(CONDITION, sort=False)["value"]
    if groups.size().nunique() > 1:
        raise InputError(
            "the samples' studies cover different conditions; mean_study needs the "
            "same shifts, scales, algorithms and metrics for every sample"
        )
    mean = groups.agg(lambda values: values.mean(skipna=False)).reset_index()
    registered = mean[
        (mean["shift"].abs() == mean["shift"].abs().min())
        & (mean["scale"].abs() == mean["scale"].abs().min())
    ]
    pairs = pd.MultiIndex.from_frame(mean[["algorithm", "metric"]])
    base = registered.set_index(["algorithm", "metric"])["value"].reindex(pairs).to_numpy()
    with np.errstate(divide="ignore", invalid="ignore"):
        change = (mean["value"].to_numpy() - base) / np.abs(base)
    mean["relative_change"] = np.where(base != 0, change, np.nan)
    return mean


def relative_drops(mean: pd.DataFrame) -> pd.DataFrame:
    """The change from registered at the largest misregistration along each axis.

    Parameters
    ----------
    mean : pandas.DataFrame
        :func:`mean_study` rows.

    Returns
    -------
    pandas.DataFrame
        ``metric, algorithm, axis, shift, scale, value, relative_change``: per metric and
        algorithm the row at the largest shift (at the smallest scale change; ``axis`` "shift")
        and the row at the largest scale change (at the smallest shift; ``axis`` "scale") — the
        slices :func:`misregistration_figure` plots. An axis with one level has no rows.
    """
    parts = []
    for axis, rows, _ in _slices(mean):
        largest = rows[axis].abs().max()
        parts.append(rows[rows[axis].abs() == largest].assign(axis=axis))
    if not parts:
        return pd.DataFrame(columns=DROP_COLUMNS)
    return pd.concat(parts, ignore_index=True)[DROP_COLUMNS]


def condition_table(mean: pd.DataFrame, metric: str) -> pd.DataFrame:
    """One metric's means: rows ``(shift, scale)``, columns algorithms, in the study's order."""
    rows = mean[mean["metric"] == metric]
    conditions = pd.MultiIndex.from_tuples(
        list(dict.fromkeys(zip(rows["shift"], rows["scale"]))), names=["shift", "scale"]
    )
    return rows.pivot(index=["shift", "scale"], columns="algorithm", values="value").reindex(
        index=conditions, columns=list(dict.fromkeys(rows["algorithm"]))
    )


def _percent(scale: float) -> str:
    return f"{scale * 100:g}"


def _description(dataset: str, samples: Sequence[str], margins: Sequence[int]) -> str:
    low, high = min(margins), max(margins)
    margin = f"{low} px" if low == high else f"{low}–{high} px (by image size)"
    plural = "" if len(samples) == 1 else "s"
    return (
        f"Mean over {len(samples)} sample{plural} of {dataset}. The second source is shifted "
        f"by t px in x and in y and magnified by 1 + s about the image centre (bilinear, "
        f"borders filled with the nearest pixel), the sources are fused, and a margin of "
        f"{margin} is cropped from every side of the fused image, the sources and the "
        f"reference before scoring. Blind metrics score against the registered sources, "
        f"reference metrics against the reference (conventions: fusebench.studies.robustness)."
    )


def _drop_levels(mean: pd.DataFrame) -> str:
    """Which conditions the drop compares, in words."""
    shift, scale = mean["shift"].abs().min(), mean["scale"].abs().min()
    return (
        f"registered (shift {shift:g} px, scale change {_percent(scale)} %) to the largest "
        f"shift (at scale change {_percent(scale)} %) and to the largest scale change (at "
        f"shift {shift:g} px)"
    )


DROP_SIGN = "negative: the score fell; whether that is worse depends on the metric's direction"


def _drop_header(drops: pd.DataFrame) -> dict[str, str]:
    """Axis → column heading naming its largest level."""
    headings = {}
    for axis, rows in drops.groupby("axis", sort=False):
        level = rows[axis].iloc[0]
        headings[axis] = (
            f"shift {level:g} px" if axis == "shift" else f"scale change {_percent(level)} %"
        )
    return headings


def _direction(metric: str, directions: Mapping[str, str] | None) -> str:
    """A metric label's direction: as the study recorded it, else the registry's."""
    if directions and metric in directions:
        return directions[metric]
    return METRICS.get(metric).info.direction


def _drop_rows(
    mean: pd.DataFrame, directions: Mapping[str, str] | None
) -> tuple[list[str], list[list[str]]]:
    """Headings and rows (metric, better, algorithm, one formatted change per axis)."""
    drops = relative_drops(mean)
    headings = _drop_header(drops)
    if not headings:
        return [], []
    changes = (
        drops.set_index(["metric", "algorithm", "axis"])["relative_change"].unstack("axis") * 100
    )
    rows = []
    for metric in dict.fromkeys(mean["metric"]):
        for algorithm in dict.fromkeys(mean["algorithm"]):
            cells = number_cells(changes.loc[(metric, algorithm), list(headings)], None, 3)
            rows.append(
                [
                    metric,
                    _direction(metric, directions),
                    algorithm,
                    *(cell if cell == MISSING else f"{cell} %" for cell in cells),
                ]
            )
    return list(headings.values()), rows


def robustness_markdown(
    mean: pd.DataFrame,
    *,
    dataset: str,
    samples: Sequence[str],
    margins: Sequence[int],
    figure: str | None = None,
    directions: Mapping[str, str] | None = None,
) -> str:
    """The mean tables per metric and the relative-drop summary as Markdown.

    Parameters
    ----------
    mean : pandas.DataFrame
        :func:`mean_study` rows.
    dataset : str
        Dataset label for the title.
    samples : sequence of str
        Ids of the samples averaged.
    margins : sequence of int
        Margin cropped from each sample.
    figure : str, optional
        Link target of the figure's PNG (relative to the Markdown file).
    directions : mapping, optional
        Metric label → direction, as the study's run recorded it (``attrs["directions"]`` of
        :func:`~fusebench.studies.robustness.misregistration_study`); default: the registry's.
    """
    lines = [
        f"# Misregistration robustness: {escape_markdown(dataset)}",
        "",
        escape_markdown(_description(dataset, samples, margins)),
        "",
        "Means over samples, 4 significant digits (every value: robustness.csv).",
        "",
    ]
    for metric in dict.fromkeys(mean["metric"]):
        table = condition_table(mean, metric)
        rows = [
            [f"{shift:g}", _percent(scale), *number_cells(table.loc[(shift, scale)], None, 4)]
            for shift, scale in table.index
        ]
        lines += [
            f"## {escape_markdown(metric)} ({DIRECTION_PHRASES[_direction(metric, directions)]})",
            "",
            markdown_table(
                ["shift (px)", "scale change (%)", *table.columns], rows, numeric_from=2
            ),
            "",
        ]
    headings, rows = _drop_rows(mean, directions)
    lines += ["## Relative drop from registered", ""]
    if headings:
        lines += [
            escape_markdown(
                f"(value − registered) / |registered| in %, from {_drop_levels(mean)}; {DROP_SIGN}."
            ),
            "",
            markdown_table(["metric", "better", "algorithm", *headings], rows, numeric_from=3),
            "",
        ]
    else:
        lines += ["Not applicable: neither the shifts nor the scale changes have two levels.", ""]
    if figure is not None:
        lines += [f"![metric against misregistration, mean over samples]({figure})", ""]
    return "\n".join(lines).rstrip() + "\n"


def robustness_latex(
    mean: pd.DataFrame,
    *,
    dataset: str,
    samples: Sequence[str],
    margins: Sequence[int],
    directions: Mapping[str, str] | None = None,
) -> str:
    r"""One booktabs table per metric and one of the relative drops (``\usepackage{booktabs}``).

    Parameters as :func:`robustness_markdown`.
    """

    def cell(text: str) -> str:
        return "--" if text == MISSING else escape_latex(text)

    parts = [
        f"% Misregistration robustness: {escape_latex(dataset)}",
        f"% {escape_latex(_description(dataset, samples, margins))}",
        "% needs \\usepackage{booktabs}",
    ]
    for metric in dict.fromkeys(mean["metric"]):
        table = condition_table(mean, metric)
        lines = [
            r"\begin{table}[htbp]",
            r"\centering",
            r"\begin{tabular}{rr" + "r" * len(table.columns) + "}",
            r"\toprule",
            " & ".join(["Shift (px)", r"Scale (\%)", *map(escape_latex, table.columns)]) + r" \\",
            r"\midrule",
        ]
        lines += [
            " & ".join(
                [
                    f"{shift:g}",
                    _percent(scale),
                    *map(cell, number_cells(table.loc[(shift, scale)], None, 4)),
                ]
            )
            + r" \\"
            for shift, scale in table.index
        ]
        direction = _direction(metric, directions)
        lines += [
            r"\bottomrule",
            r"\end{tabular}",
            rf"\caption{{{escape_latex(dataset)}: {escape_latex(metric)} "
            rf"({DIRECTION_PHRASES[direction]}) against misregistration, mean over "
            rf"{len(samples)} sample(s).}}",
            r"\end{table}",
        ]
        parts.append("\n".join(lines))
    headings, rows = _drop_rows(mean, directions)
    if headings:
        lines = [
            r"\begin{table}[htbp]",
            r"\centering",
            r"\begin{tabular}{lll" + "r" * len(headings) + "}",
            r"\toprule",
            " & ".join(["Metric", "Better", "Algorithm", *map(escape_latex, headings)]) + r" \\",
            r"\midrule",
            *(" & ".join(map(cell, row)) + r" \\" for row in rows),
            r"\bottomrule",
            r"\end{tabular}",
            # the formula is written for LaTeX: the plain text's − and | would not typeset
            rf"\caption{{Relative change $(v - v_0) / |v_0|$ of the mean, from "
            rf"{escape_latex(_drop_levels(mean))}; {escape_latex(DROP_SIGN)}.}}",
            r"\end{table}",
        ]
        parts.append("\n".join(lines))
    return "\n\n".join(parts) + "\n"


def robustness_json(
    mean: pd.DataFrame,
    *,
    dataset: str,
    samples: Sequence[str],
    margins: Sequence[int],
    directions: Mapping[str, str] | None = None,
) -> str:
    """The mean per condition and the relative drops at full precision (NaN as ``null``).

    Parameters as :func:`robustness_markdown`.
    """

    def records(frame: pd.DataFrame) -> list[dict]:
        return [
            {key: plain_value(value) for key, value in row.items()}
            for row in frame.to_dict(orient="records")
        ]

    document = {
        "dataset": dataset,
        "description": _description(dataset, samples, margins),
        "samples": list(samples),
        "margins": dict(zip(samples, map(int, margins))),
        "directions": {
            metric: _direction(metric, directions) for metric in dict.fromkeys(mean["metric"])
        },
        "mean": records(mean),
        "relative_drops": records(relative_drops(mean)),
    }
    return json.dumps(document, indent=1) + "\n"


# the study itself lived here before it moved to fusebench.studies.robustness
__getattr__ = moved_names(__name__, "fusebench.studies.robustness")
