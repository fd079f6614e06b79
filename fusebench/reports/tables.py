"""Result tables in the thesis' layout (docs/reports.md): rows metrics, columns algorithms.

Building a table (:func:`build_tables`) is separate from rendering it (:func:`render_text`), so
every report format starts from the same :class:`DatasetTable`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
import pandas as pd

from ..registry import METRICS

SIGNIFICANT_DIGITS = 4
MAX_EXTRA_DIGITS = 4
BEST_MARK = "*"
MEAN_RANK_LABEL = "mean rank"
PandasT = TypeVar("PandasT", pd.Series, pd.DataFrame)


@dataclass(frozen=True)
class DatasetTable:
    """The summary of one dataset.

    Attributes
    ----------
    dataset : str
        Dataset label.
    samples : int
        Number of samples scored.
    means : pandas.DataFrame
        Mean over samples; index = metric labels (``name`` or ``name:variant``), columns =
        algorithm labels, both in run order.
    directions : pandas.Series
        Metric label → ``"higher"``, ``"lower"`` or ``"zero"`` (which is better; ``"zero"``:
        the value closest to 0).
    best : pandas.DataFrame of bool
        Same shape as ``means``: the best value(s) of each row.
    mean_ranks : pandas.Series
        Algorithm label → mean rank over samples and metrics (1 = best).
    note : str
        Colour note ('' for grey sources).
    external : tuple of str
        Algorithm labels that are result files made elsewhere (``origin == "external"``).
    """

    dataset: str
    samples: int
    means: pd.DataFrame
    directions: pd.Series
    best: pd.DataFrame
    mean_ranks: pd.Series
    note: str = ""
    external: tuple[str, ...] = ()


def metric_label(metric: str, variant: str) -> str:
    """``name``, or ``name:variant`` when the variant is not the metric's default."""
    return metric if variant == METRICS.default_variant(metric) else f"{metric}:{variant}"


def metric_direction(metric: str, variant: str) -> str:
    """``"higher"``, ``"lower"`` or ``"zero"``, from the metric's registered metadata."""
    return METRICS.get(metric, variant).info.direction


MetricRecords = Mapping[tuple[str, str], Mapping[str, Any]]
"""(name, variant) → a run's record of that metric (suite.json's ``metrics`` entries: label,
direction, kind ...)."""


def build_tables(
    results: pd.DataFrame,
    colour_notes: Mapping[str, str] | None = None,
    metrics: MetricRecords | None = None,
) -> list[DatasetTable]:
    """One :class:`DatasetTable` per dataset of a results table, in run order.

    Parameters
    ----------
    results : pandas.DataFrame
        Columns dataset, sample, algorithm, metric, variant, value (as ``results.csv``).
    colour_notes : mapping, optional
        Dataset label → colour note; defaults to ``results.attrs["colour_notes"]``.
    metrics : mapping, optional
        The run's own records of its metrics (see :func:`label_metrics`).

    Examples
    --------
    Any tidy results will do, not only a run's (docs/reports.md, "Tables and statistics of any
    tidy results"):

    >>> results = pd.DataFrame(
    ...     {
    ...         "dataset": "mine",
    ...         "sample": ["s1", "s1", "s2", "s2"],
    ...         "algorithm": ["average", "laplacian"] * 2,
    ...         "metric": "rmse",
    ...         "variant": "default",
    ...         "value": [9.0, 4.0, 7.0, 5.0],
    ...     }
    ... )
    >>> (table,) = build_tables(results)
    >>> table.means
    algorithm  average  laplacian
    metric
    rmse           8.0        4.5
    >>> table.best.loc["rmse"].tolist(), table.directions["rmse"]
    ([False, True], 'lower')
    """
    if colour_notes is None:
        colour_notes = results.attrs.get("colour_notes", {})
    labelled, directions = label_metrics(results, metrics)
    tables = []
    for dataset, rows in labelled.groupby("dataset", sort=False):
        means = mean_table(rows)
        row_directions = pd.Series(
            {label: directions[label] for label in means.index}, dtype=object
        )
        tables.append(
            DatasetTable(
                dataset=str(dataset),
                samples=rows["sample"].nunique(),
                means=means,
                directions=row_directions,
                best=best_marks(means, row_directions),
                mean_ranks=mean_ranks(rows, row_directions),
                note=colour_notes.get(dataset, ""),
                external=external_labels(rows),
            )
        )
    return tables


def external_labels(results: pd.DataFrame) -> tuple[str, ...]:
    """The algorithm labels of result files made elsewhere, in order of appearance."""
    if "origin" not in results:
        return ()
    return tuple(pd.unique(results.loc[results["origin"] == "external", "algorithm"]).astype(str))


def label_metrics(
    results: pd.DataFrame, metrics: MetricRecords | None = None
) -> tuple[pd.DataFrame, dict[str, str]]:
    """Results with metric labels in the metric column; label → direction.

    A metric the run recorded (``metrics``, from its suite.json) is labelled and oriented as it
    was when the run was made, so a report does not change with the code or need the metric's
    plugin; any other by the suite's ``metric_label`` where one was given, else
    :func:`metric_label`, and :func:`metric_direction`, from the registry.
    """
    metrics = metrics or {}
    given = (
        results["metric_label"] if "metric_label" in results else pd.Series("", index=results.index)
    ).fillna("")
    triples = pd.DataFrame(
        {"metric": results["metric"], "variant": results["variant"], "label": given}
    ).drop_duplicates()
    labels, directions = {}, {}
    for name, variant, label in triples.itertuples(index=False):
        record = metrics.get((name, variant))
        if record is not None:
            labels[name, variant, label] = record["label"]
            directions[record["label"]] = record["direction"]
        else:
            labels[name, variant, label] = label or metric_label(name, variant)
            directions[labels[name, variant, label]] = metric_direction(name, variant)
    labelled = results.assign(
        metric=[labels[key] for key in zip(results["metric"], results["variant"], given)]
    )
    return labelled, directions


def mean_table(results: pd.DataFrame) -> pd.DataFrame:
    """Mean value per (metric, algorithm) over samples, rows and columns in order of appearance.

    A NaN (undefined) value makes its cell NaN rather than silently averaging fewer samples.
    """
    means = (
        results.groupby(["metric", "algorithm"], sort=False)["value"]
        .agg(lambda values: values.mean(skipna=False))
        .unstack("algorithm")
    )
    return means.reindex(
        index=pd.unique(results["metric"]), columns=pd.unique(results["algorithm"])
    )


def badness(values: PandasT, direction: object) -> PandasT:
    """Values turned so that smaller is better.

    As they are for a ``"lower"`` metric, negated for ``"higher"``, their magnitude for ``"zero"``
    (closest to 0 is best).

    ``direction`` broadcasts against ``values`` by position: one direction, one per value, or
    (for a metric × algorithm frame) one per row as a column of shape (n, 1).
    """
    direction = np.broadcast_to(np.asarray(direction, dtype=object), values.shape)
    return values.where(direction == "lower", -values).where(direction != "zero", values.abs())


def best_marks(means: pd.DataFrame, directions: Mapping[str, str]) -> pd.DataFrame:
    """True where a cell holds the best value of its row (ties all marked; NaN never best).

    ``inf`` counts as the largest value, so a perfect PSNR is best for a "higher" metric.
    """
    turned = badness(means, np.array([directions[label] for label in means.index])[:, None])
    return turned.eq(turned.min(axis=1), axis=0) & means.notna()


def mean_ranks(results: pd.DataFrame, directions: Mapping[str, str]) -> pd.Series:
    """Mean rank per algorithm: ranked per (sample, metric), 1 = best, ties averaged.

    Ranks are averaged over every (sample, metric) an algorithm was scored on; NaN values are
    not ranked.
    """
    return (
        block_ranks(results, directions)
        .groupby(results["algorithm"], sort=False)
        .mean()
        .reindex(pd.unique(results["algorithm"]))
    )


def block_ranks(results: pd.DataFrame, directions: Mapping[str, str]) -> pd.Series:
    """Each value's rank in its (sample, metric) block: 1 = best, ties averaged, NaN unranked."""
    turned = badness(results["value"], results["metric"].map(directions))
    return turned.groupby([results["sample"], results["metric"]]).rank(method="average")


def render_text(table: DatasetTable) -> str:
    """Plain-text rendering for the terminal: aligned columns, the best per row marked ``*``."""
    # algorithm labels get the width of a mark, so they line up with the digits below them
    header = ["metric", "better", *(f"{label} " for label in table.means.columns)]
    body = [
        [
            label,
            table.directions[label],
            *_number_cells(table.means.loc[label], table.best.loc[label]),
        ]
        for label in table.means.index
    ]
    ranks = table.mean_ranks
    footer = [MEAN_RANK_LABEL, "lower", *_number_cells(ranks, ranks.eq(ranks.min()))]
    widths = [max(len(row[i]) for row in [header, *body, footer]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        # labels left-aligned, numbers right-aligned; a marked cell keeps its digits in line
        return "  ".join(
            cell.ljust(width) if i < 2 else cell.rjust(width)
            for i, (cell, width) in enumerate(zip(cells, widths))
        ).rstrip()

    plural = "" if table.samples == 1 else "s"
    rule = "-" * len(line(header))
    lines = [
        f"{table.dataset} ({table.samples} sample{plural})",
        line(header),
        rule,
        *map(line, body),
        rule,
        line(footer),
        f"{BEST_MARK} best per row; mean rank over samples and metrics, 1 = best",
    ]
    if table.note:
        lines.append(f"colour: {table.note}")
    return "\n".join(lines)


def _number_cells(values: pd.Series, best: pd.Series) -> list[str]:
    """Formatted values, the best followed by BEST_MARK and the others by a space."""
    cells = format_row(values.to_numpy(dtype=float), best)
    return [cell + (BEST_MARK if is_best else " ") for cell, is_best in zip(cells, best)]


def format_row(
    values: np.ndarray, best: pd.Series, significant: int | None = SIGNIFICANT_DIGITS
) -> list[str]:
    """One number format per row, ``significant`` digits for its largest finite magnitude.

    Digits are added (up to MAX_EXTRA_DIGITS) while an unmarked cell would read exactly like a
    marked one, so a mark is never given to one of two numbers that look equal. With
    ``significant=None`` every value is written in full (the shortest repr that reads back
    exactly).
    """
    if significant is None:
        return [repr(float(value)) if np.isfinite(value) else str(value) for value in values]
    kind, precision = _row_format(values, significant)
    for extra in range(MAX_EXTRA_DIGITS + 1):
        cells = [_format_number(value, f".{precision + extra}{kind}") for value in values]
        shown_best = {cell for cell, is_best in zip(cells, best) if is_best}
        if not any(cell in shown_best for cell, is_best in zip(cells, best) if not is_best):
            break
    return cells


def _row_format(values: np.ndarray, significant: int) -> tuple[str, int]:
    """(format type, precision): fixed decimals, or scientific for very large/small magnitudes."""
    finite = np.abs(values[np.isfinite(values)])
    largest = finite.max() if finite.size else 0.0
    if largest == 0:
        return "f", significant
    if largest >= 1e6 or largest < 1e-4:
        return "g", significant  # reads better than a row of zeros
    return "f", int(np.clip(significant - 1 - np.floor(np.log10(largest)), 0, 6))


def _format_number(value: float, spec: str) -> str:
    return format(value, spec) if np.isfinite(value) else str(value)  # 'inf', '-inf', 'nan'
