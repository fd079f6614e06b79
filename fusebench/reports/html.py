"""A :class:`~fusebench.reports.report.Report` as one self-contained HTML file.

The file needs no network: styles and the sorting script are inline and the figures are PNGs
(the image grids JPEGs) embedded as ``data:`` URIs. Every value cell says where it comes from
in its ``title`` (shown on hover) and in ``data-*`` attributes (run, dataset, sample or sample
count, algorithm, ``metric:variant``, quantity) and holds the full-precision number in
``data-value``, which the script sorts by when a column header is clicked (missing values last).
All text taken from the run is escaped, attributes included.
"""

from __future__ import annotations

import base64
import html
import math
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import pandas as pd

from ..bench.identity import identity_text
from ..images import write_bytes
from .detection import SCORE_COLUMNS
from .render import number_cells
from .report import GRID_SAMPLES, MISSING, DatasetReport, Figure, Report, report_figures
from .stats import Friedman, Summary
from .tables import MEAN_RANK_LABEL, SIGNIFICANT_DIGITS, DatasetTable, MetricRecords, label_metrics

FAILED_NOTE = "failed or missing"
# how format_row writes non-finite values → how the page shows them
SHOWN = {"nan": MISSING, "inf": "∞", "-inf": "−∞"}
EXTERNAL_MARK = "†"  # after the label of a column of result files made elsewhere
# data-value spellings that JavaScript's Number() reads back (it reads "inf" as NaN)
JS_NUMBERS = {math.inf: "Infinity", -math.inf: "-Infinity"}
IMAGE_MEDIA_TYPES = {".png": "image/png", ".jpg": "image/jpeg"}  # of the embedded figures

# A trace part: (data attribute name, raw value, how the title shows it; '' for not at all).
Part = tuple[str, str, str]

STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 80em; padding: 0 1em;
       color: #222; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 0.9em; }
/* captions on one line: a narrow table would otherwise wrap them word by word */
caption { text-align: left; font-weight: 600; padding-bottom: 0.3em; white-space: nowrap; }
th, td { border-bottom: 1px solid #ddd; padding: 0.2em 0.6em; text-align: left; }
td[data-value] { text-align: right; font-variant-numeric: tabular-nums; }
thead th { border-bottom: 2px solid #888; }
table.sortable thead th { cursor: pointer; user-select: none; }
table.sortable thead th[aria-sort=ascending]::after { content: " ▲"; }
table.sortable thead th[aria-sort=descending]::after { content: " ▼"; }
tfoot td, tfoot th { border-top: 2px solid #888; }
td.missing { color: #999; }
td.error { white-space: pre-wrap; font-family: monospace; font-size: 0.85em; }
figure { margin: 0.8em 0; }
figure img { max-width: 100%; height: auto; }
details { margin: 0.6em 0 1em; }
summary { cursor: pointer; font-weight: 600; }
.note { color: #555; font-size: 0.9em; }
"""

# Sorts a table's body rows by the clicked column: data-value numerically (NaN last in both
# directions), other cells by their text; a second click reverses. Ties keep their order.
SCRIPT = """
(function () {
  "use strict";
  function keyOf(cell) {
    var raw = cell ? cell.getAttribute("data-value") : null;
    return raw === null ? {number: null, text: cell ? cell.textContent.trim() : ""}
                        : {number: Number(raw), text: ""};
  }
  function compare(a, b, direction) {
    if (a.number !== null && b.number !== null) {
      var aMissing = isNaN(a.number), bMissing = isNaN(b.number);
      if (aMissing || bMissing) { return aMissing - bMissing; }
      return direction * ((a.number > b.number) - (a.number < b.number));
    }
    return direction * a.text.localeCompare(b.text);
  }
  function sortBy(table, header, column) {
    var direction = header.getAttribute("aria-sort") === "ascending" ? -1 : 1;
    var body = table.tBodies[0];
    var rows = Array.prototype.map.call(body.rows, function (row, index) {
      return {row: row, key: keyOf(row.cells[column]), index: index};
    });
    rows.sort(function (a, b) { return compare(a.key, b.key, direction) || a.index - b.index; });
    rows.forEach(function (item) { body.appendChild(item.row); });
    Array.prototype.forEach.call(header.parentNode.cells, function (other) {
      other.removeAttribute("aria-sort");
    });
    header.setAttribute("aria-sort", direction === 1 ? "ascending" : "descending");
  }
  document.querySelectorAll("table.sortable").forEach(function (table) {
    var headers = table.tHead.rows[0].cells;
    Array.prototype.forEach.call(headers, function (header, column) {
      header.tabIndex = 0;
      header.addEventListener("click", function () { sortBy(table, header, column); });
      header.addEventListener("keydown", function (event) {
        if (event.key === "Enter" || event.key === " ") {
          event.preventDefault();
          sortBy(table, header, column);
        }
      });
    });
  });
})();
"""


def render_html(report: Report, path: str | Path, digits: int | None = SIGNIFICANT_DIGITS) -> Path:
    """Write the whole report as one self-contained HTML file (:func:`html_document`).

    Parameters
    ----------
    report : Report
        As :func:`~fusebench.reports.report.build_report` makes it.
    path : str or Path
        The file to write (its folder is created if needed; an existing file is replaced).
    digits : int or None
        Significant digits of the numbers shown; None shows every value in full. The
        ``data-value`` attributes always hold the full precision.

    Returns
    -------
    Path
        ``path``.
    """
    return write_bytes(path, html_document(report, digits).encode("utf-8"))


def html_document(report: Report, digits: int | None = SIGNIFICANT_DIGITS) -> str:
    """The whole report as one self-contained HTML document (see :func:`render_html`).

    Notes
    -----
    Contents: the run's provenance and its failed or pending scores; per dataset the means in
    the thesis' layout (best per row in bold), mean ± std, mean ranks, wins, the Friedman tests
    with the Nemenyi critical difference, each metric's spread and the metrics' agreement, the
    figures (bar chart, critical-difference diagram, agreement heat map, image grids of the first
    :data:`GRID_SAMPLES` samples) and every sample's own table.
    """
    keys = _metric_keys(report.results, report.metrics)
    title = (
        f"fusebench report: {report.run.get('suite_name') or 'run'} (run {report.run['run_id']})"
    )
    with tempfile.TemporaryDirectory(prefix="fusebench-html-") as folder:
        # the image grids are JPEG: as PNG the fused images of a run would make up most of the page
        figures = report_figures(report, Path(folder), pdf=False, grid_raster="jpeg")
        sections = [
            _dataset_section(report, index, dataset, keys, digits, figures[index])
            for index, dataset in enumerate(report.datasets)
        ]
    body = [
        f"<h1>{escape(title)}</h1>",
        _contents(report),
        _provenance_section(report),
        _failures_section(report),
        *sections,
    ]
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{escape(title)}</title>",
            f"<style>{STYLE}</style>",
            "</head>",
            "<body>",
            *body,
            f"<script>{SCRIPT}</script>",
            "</body>",
            "</html>",
            "",
        ]
    )


# --- run-level sections ----------------------------------------------------------------------


def _contents(report: Report) -> str:
    links = "".join(
        f'<li><a href="#dataset-{index}">{escape(dataset.dataset)}</a></li>'
        for index, dataset in enumerate(report.datasets)
    )
    return (
        '<nav><ul><li><a href="#provenance">provenance</a></li>'
        f'<li><a href="#failures">failed and pending scores</a></li>{links}</ul></nav>'
    )


def _provenance_section(report: Report) -> str:
    run, details = report.run, report.provenance
    rows = [
        ("run id", run.get("run_id")),
        ("suite", run.get("suite_name")),
        ("suite file", run.get("suite_source")),
        ("suite SHA-256", run.get("suite_hash")),
        ("status", run.get("status")),
        ("started", run.get("started_at")),
        ("finished", run.get("finished_at") or "not finished"),
        ("fusebench", run.get("fusebench_version") or details.get("fusebench")),
        ("Python", details.get("python")),
        ("platform", details.get("platform")),
        ("machine", details.get("machine")),
        ("host", details.get("host")),
        ("CPUs", details.get("cpus")),
        ("scheduler", run.get("scheduler")),
        ("workers", run.get("workers")),
        ("command", " ".join(map(str, details.get("command") or []))),
        ("run directory", report.run_dir),
    ]
    versions = details.get("dependencies") or {}
    # plugins that are not fusebench's own, by the identity that keyed their results
    plugins = [
        (f"{record.get('kind')} {record.get('plugin')}", identity_text(record))
        for record in details.get("plugins") or ()
    ]
    return "\n".join(
        [
            '<section id="provenance"><h2>Provenance</h2>',
            _key_value_table("run", rows, "provenance"),
            _key_value_table(
                "dependencies",
                [(name, version or "not installed") for name, version in versions.items()],
                "dependencies",
            ),
            *([_key_value_table("plugins", plugins, "plugins")] if plugins else []),
            "</section>",
        ]
    )


def _key_value_table(caption: str, rows: Iterable[tuple[str, object]], css: str) -> str:
    body = "".join(
        f'<tr><th scope="row">{escape(key)}</th>'
        f"<td>{escape(MISSING if value is None else value)}</td></tr>"
        for key, value in rows
    )
    return f'<table class="{css}"><caption>{escape(caption)}</caption><tbody>{body}</tbody></table>'


def _failures_section(report: Report) -> str:
    failures = report.failures
    counts = failures["status"].value_counts()
    summary = (
        f"{counts.get('failed', 0)} failed and {counts.get('pending', 0)} pending of "
        f"{len(report.results)} planned scores."
    )
    shown = {dataset.dataset for dataset in report.datasets}
    unscored = [
        str(name) for name in pd.unique(report.results["dataset"]) if str(name) not in shown
    ]
    parts = [
        '<section id="failures"><h2>Failed and pending scores</h2>',
        f"<p>{escape(summary)}</p>",
    ]
    if unscored:
        parts.append(
            f'<p class="note">Datasets without any successful score (not shown below): '
            f"{escape(', '.join(unscored))}.</p>"
        )
    if not failures.empty:
        header = ["dataset", "sample", "algorithm", "metric:variant", "status", "error"]
        rows = "".join(
            "<tr>"
            + "".join(
                f"<td>{escape(text)}</td>"
                for text in (
                    row.dataset,
                    row.sample,
                    row.algorithm,
                    f"{row.metric}:{row.variant}",
                    row.status,
                )
            )
            + f'<td class="error">{escape("" if pd.isna(row.error) else row.error)}</td></tr>'
            for row in failures.itertuples(index=False)
        )
        parts.append(
            f'<table class="sortable failures"><caption>failed and pending scores</caption>'
            f"{_head(header)}<tbody>{rows}</tbody></table>"
        )
    parts.append("</section>")
    return "\n".join(parts)


# --- one dataset -------------------------------------------------------------------------------


def _dataset_section(
    report: Report,
    index: int,
    dataset: DatasetReport,
    keys: Mapping[str, str],
    digits: int | None,
    figures: Sequence[Figure],
) -> str:
    name, summary, table = dataset.dataset, dataset.summary, dataset.table
    run = str(report.run["run_id"])

    def trace(
        quantity: str, algorithm: str | None = None, metric: str | None = None, *more: Part
    ) -> list[Part]:
        """The trace of a cell computed over the dataset's samples."""
        found = [
            ("run", run, f"run {run}"),
            ("dataset", name, name),
            ("samples", str(summary.samples), f"{quantity} of {_samples(summary.samples)}"),
        ]
        if algorithm is not None:
            found.append(("algorithm", algorithm, algorithm))
        if metric is not None:
            found.append(("metric", keys.get(metric, metric), metric))
        return [*found, *more, ("quantity", quantity, "")]

    pieces = [
        f'<section id="dataset-{index}" data-dataset="{escape(name)}">',
        f"<h2>{escape(name)} ({escape(_samples(table.samples))})</h2>",
    ]
    if table.note:
        pieces.append(f'<p class="note">colour: {escape(table.note)}</p>')
    if table.external:
        pieces.append(
            f'<p class="note">{EXTERNAL_MARK} external result: fused elsewhere, read from '
            f"its file and scored by fusebench ({escape(', '.join(table.external))})</p>"
        )
    pieces += [
        _thesis_table(
            table,
            "means",
            f"means over {_samples(table.samples)}, best per row in bold",
            lambda algorithm, metric: trace("mean", algorithm, metric),
            lambda algorithm: trace(MEAN_RANK_LABEL, algorithm),
            digits,
        ),
        _mean_std_table(summary, trace, digits),
        _per_metric_table(
            summary.ranks,
            summary.mean_ranks,
            "ranks",
            "mean rank per metric (1 = best) and over all metrics",
            ("mean rank", "mean rank (all metrics)"),
            trace,
            digits,
        ),
        _per_metric_table(
            summary.wins,
            summary.total_wins,
            "wins",
            "wins: samples where the algorithm has the best value (ties all win)",
            ("wins", "total wins"),
            trace,
            digits,
        ),
        _friedman_table(summary, trace, digits),
        _spread_table(summary, trace, digits),
        _agreement_table(summary, trace, keys, digits),
        _detection_tables(dataset, trace, digits),
        _figures(dataset, figures),
        _sample_tables(run, dataset, keys, digits),
        "</section>",
    ]
    return "\n".join(pieces)


def _thesis_table(
    table: DatasetTable,
    css: str,
    caption: str,
    cell_trace: Callable[..., list[Part]],
    rank_trace: Callable[..., list[Part]],
    digits: int | None,
) -> str:
    """Rows metrics (with direction), columns algorithms, best per row bold, mean ranks below."""
    algorithms = [str(label) for label in table.means.columns]
    rows = []
    for metric in table.means.index:
        values, best = table.means.loc[metric], table.best.loc[metric]
        texts = number_cells(values, best, digits, SHOWN)
        cells = "".join(
            _cell(value, text, cell_trace(algorithm, metric), is_best)
            for algorithm, value, text, is_best in zip(algorithms, values, texts, best)
        )
        rows.append(
            f"<tr>{_row_header(metric)}<td>{escape(table.directions[metric])}</td>{cells}</tr>"
        )
    ranks = table.mean_ranks.reindex(table.means.columns)
    rank_best = ranks.eq(ranks.min())
    rank_cells = "".join(
        _cell(value, text, rank_trace(algorithm), is_best)
        for algorithm, value, text, is_best in zip(
            algorithms, ranks, number_cells(ranks, rank_best, digits, SHOWN), rank_best
        )
    )
    head = _head(["metric", "better", *algorithms], table.external)
    return (
        f'<table class="sortable {css}"><caption>{escape(caption)}</caption>'
        f"{head}<tbody>{''.join(rows)}</tbody>"
        f'<tfoot><tr><th scope="row">{escape(MEAN_RANK_LABEL)}</th><td>lower</td>{rank_cells}'
        f"</tr></tfoot></table>"
    )


def _mean_std_table(summary: Summary, trace: Callable[..., list[Part]], digits: int | None) -> str:
    algorithms = [str(label) for label in summary.mean.columns]
    rows = []
    for metric in summary.mean.index:
        means, stds = summary.mean.loc[metric], summary.std.loc[metric]
        cells = []
        # one format for the means of a row and one for its deviations
        for algorithm, mean, std, mean_text, std_text in zip(
            algorithms,
            means,
            stds,
            number_cells(means, None, digits, SHOWN),
            number_cells(stds, None, digits, SHOWN),
        ):
            text = mean_text if math.isnan(mean) or math.isnan(std) else f"{mean_text} ± {std_text}"
            cells.append(
                _cell(
                    mean,
                    text,
                    trace("mean ± std", algorithm, metric),
                    extra={"data-std": js_number(std)},
                )
            )
        rows.append(f"<tr>{_row_header(metric)}{''.join(cells)}</tr>")
    return (
        f'<table class="sortable mean-std"><caption>mean ± standard deviation over '
        f"{escape(_samples(summary.samples))} (sorted by the mean)</caption>"
        f"{_head(['metric', *algorithms])}<tbody>{''.join(rows)}</tbody></table>"
    )


def _per_metric_table(
    frame: pd.DataFrame,
    total: pd.Series,
    css: str,
    caption: str,
    quantities: tuple[str, str],
    trace: Callable[..., list[Part]],
    digits: int | None,
) -> str:
    """Mean ranks (css "ranks", lower is better) or win counts per metric, with a totals row.

    ``quantities`` names the per-metric values and the totals; the best per row is bold.
    """
    algorithms = [str(label) for label in frame.columns]

    def cells(values: pd.Series, quantity: str, metric: str | None = None) -> str:
        values = values.astype(float)
        if css == "ranks":
            best = values.eq(values.min())
            texts = number_cells(values, best, digits, SHOWN)
        else:
            best = values.eq(values.max()) & (values > 0)  # nobody wins where all have 0 wins
            texts = [str(int(value)) for value in values]
        return "".join(
            _cell(value, text, trace(quantity, algorithm, metric), is_best)
            for algorithm, value, text, is_best in zip(algorithms, values, texts, best)
        )

    each, overall = quantities
    rows = "".join(
        f"<tr>{_row_header(metric)}{cells(frame.loc[metric], each, metric)}</tr>"
        for metric in frame.index
    )
    footer = (
        f'<tr><th scope="row">{escape(overall)}</th>'
        f"{cells(total.reindex(frame.columns), overall)}</tr>"
    )
    return (
        f'<table class="sortable {css}"><caption>{escape(caption)}</caption>'
        f"{_head(['metric', *algorithms])}<tbody>{rows}</tbody><tfoot>{footer}</tfoot></table>"
    )


def _friedman_table(summary: Summary, trace: Callable[..., list[Part]], digits: int | None) -> str:
    tests: list[tuple[str | None, str, Friedman | None]] = [
        (None, "all metrics (sample × metric blocks)", summary.friedman),
        *((metric, metric, test) for metric, test in summary.friedman_per_metric.items()),
    ]
    alpha = next((test.alpha for _, _, test in tests if test is not None), None)
    columns = ["χ²", "p", "N", "k", "critical difference"]
    rows = []
    for metric, label, test in tests:
        values = (
            [math.nan] * len(columns)
            if test is None
            else [
                test.statistic,
                test.p_value,
                test.blocks,
                test.treatments,
                test.critical_difference,
            ]
        )
        texts = [number_cells([value], None, digits, SHOWN)[0] for value in values[:2]]
        texts += [MISSING if math.isnan(value) else str(int(value)) for value in values[2:4]]
        texts += number_cells(values[4:], None, digits, SHOWN)
        note = (
            "not computed: fewer than 2 algorithms or 2 complete blocks"
            if test is None
            else "undefined (every block tied)"
        )
        cells = "".join(
            _cell(value, text, trace(f"Friedman {column}", metric=metric), missing_note=note)
            for value, text, column in zip(values, texts, columns)
        )
        rows.append(f"<tr>{_row_header(label)}{cells}</tr>")
    level = f"Nemenyi critical difference at α = {alpha:g}" if alpha is not None else "Nemenyi"
    return (
        f'<table class="sortable friedman"><caption>Friedman tests (χ² with ties corrected, '
        f"p-value, N blocks, k algorithms) and {escape(level)}</caption>"
        f"{_head(['test', *columns])}<tbody>{''.join(rows)}</tbody></table>"
    )


def _spread_table(summary: Summary, trace: Callable[..., list[Part]], digits: int | None) -> str:
    rows = []
    for metric, value in summary.spread.astype(float).items():
        # each metric in its own units: one format per value, not one per column
        text = number_cells([value], None, digits, SHOWN)[0]
        cell = _cell(
            value,
            text,
            trace("spread", metric=metric),
            missing_note="undefined (a mean is missing or infinite)",
        )
        rows.append(f"<tr>{_row_header(metric)}{cell}</tr>")
    return (
        f'<table class="sortable spread"><caption>spread: standard deviation of each metric\'s '
        f"means across the algorithms (in the metric's units)</caption>"
        f"{_head(['metric', 'spread'])}<tbody>{''.join(rows)}</tbody></table>"
    )


def _detection_tables(
    dataset: DatasetReport, trace: Callable[..., list[Part]], digits: int | None
) -> str:
    """The thesis' tables 4.2 (K sweep) and 4.3 (clustering schemes), when the run has them."""
    if dataset.detection is None:
        return ""
    sweep, schemes = dataset.detection
    captions = (
        "table 4.2: detection with FCM clustering against the number of clusters K "
        "(mean over samples; accuracy = |A∩B|/|A|, reliability = |A∩B|/|B|, A the ground "
        "truth, B the detection)",
        f"table 4.3: detection with each clustering scheme at K = {schemes.attrs.get('K')}",
    )
    tables = []
    for table, row_name, caption in ((sweep, "K", captions[0]), (schemes, "scheme", captions[1])):
        columns = [number_cells(table[column], None, digits, SHOWN) for column in SCORE_COLUMNS]
        rows = []
        for position, key in enumerate(table.index):
            cells = "".join(
                _cell(
                    table[column].iloc[position],
                    texts[position],
                    trace(column, None, None, (row_name, str(key), f"{row_name} {key}")),
                )
                for column, texts in zip(SCORE_COLUMNS, columns)
            )
            rows.append(f'<tr><th scope="row">{escape(key)}</th>{cells}</tr>')
        tables.append(
            f'<table class="sortable detection"><caption>{escape(caption)}</caption>'
            f"{_head([row_name, *SCORE_COLUMNS])}<tbody>{''.join(rows)}</tbody></table>"
        )
    return "\n".join(tables)


def _agreement_table(
    summary: Summary, trace: Callable[..., list[Part]], keys: Mapping[str, str], digits: int | None
) -> str:
    metrics = [str(label) for label in summary.agreement.columns]
    rows = []
    for metric in summary.agreement.index:
        values = summary.agreement.loc[metric].astype(float)
        cells = "".join(
            _cell(
                value,
                text,
                trace(
                    "Kendall τ",
                    None,
                    metric,
                    ("metric-other", keys.get(other, other), f"vs {other}"),
                ),
                missing_note="undefined (constant ranking or fewer than 2 algorithms)",
            )
            for other, value, text in zip(
                metrics, values, number_cells(values, None, digits, SHOWN)
            )
        )
        rows.append(f"<tr>{_row_header(metric)}{cells}</tr>")
    return (
        f'<table class="sortable agreement"><caption>agreement between metrics: Kendall\'s '
        f"τ between the algorithm orders of their means (1 = same order, −1 = reversed)"
        f"</caption>{_head(['metric', *metrics])}<tbody>{''.join(rows)}</tbody></table>"
    )


def _figures(dataset: DatasetReport, figures: Sequence[Figure]) -> str:
    """The dataset's drawn figures, embedded as data URIs."""
    pieces = [
        "<h3>Figures</h3>",
        *(embedded_figure(caption, paths) for kind, caption, paths in figures if kind == "plot"),
        "<h3>Images</h3>",
    ]
    if len(dataset.samples) > GRID_SAMPLES:
        pieces.append(
            f'<p class="note">Image grids of the first {GRID_SAMPLES} of '
            f"{len(dataset.samples)} samples only.</p>"
        )
    pieces += [
        embedded_figure(caption, paths) for kind, caption, paths in figures if kind == "images"
    ]
    return "\n".join(pieces)


def embedded_figure(caption: str, paths: Sequence[Path]) -> str:
    """A ``<figure>`` with the PNG or JPEG at ``paths[0]`` as a data URI, and its caption."""
    path = Path(paths[0])
    media = IMAGE_MEDIA_TYPES[path.suffix]
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (
        f'<figure><img src="data:{media};base64,{data}" alt="{escape(caption)}">'
        f"<figcaption>{escape(caption)}</figcaption></figure>"
    )


def _sample_tables(
    run: str, dataset: DatasetReport, keys: Mapping[str, str], digits: int | None
) -> str:
    name = dataset.dataset

    def trace(quantity: str, sample: str, algorithm: str, metric: str | None = None) -> list[Part]:
        found = [
            ("run", run, f"run {run}"),
            ("dataset", name, name),
            ("sample", sample, f"sample {sample}"),
            ("algorithm", algorithm, algorithm),
        ]
        if metric is not None:
            found.append(("metric", keys.get(metric, metric), metric))
        return [*found, ("quantity", quantity, "" if quantity == "value" else quantity)]

    tables = [
        _thesis_table(
            table,
            "sample",
            f"sample {sample}, best per row in bold",
            lambda algorithm, metric, sample=sample: trace("value", sample, algorithm, metric),
            lambda algorithm, sample=sample: trace(MEAN_RANK_LABEL, sample, algorithm),
            digits,
        )
        for sample, table in dataset.samples
    ]
    return (
        f"<details><summary>per-sample tables ({escape(_samples(len(dataset.samples)))})</summary>"
        f"{''.join(tables)}</details>"
    )


# --- cells and helpers -------------------------------------------------------------------------


def _cell(
    value: float,
    text: str,
    parts: Sequence[Part],
    best: bool = False,
    missing_note: str = FAILED_NOTE,
    extra: Mapping[str, str] | None = None,
) -> str:
    """A value cell: ``text`` (bold if ``best``), its trace in title and data-*, the full value."""
    value = float(value)
    title = " · ".join(shown for _, _, shown in parts if shown)
    attributes = {f"data-{name}": raw for name, raw, _ in parts}
    attributes.update(extra or {})
    attributes["data-value"] = js_number(value)
    if math.isnan(value):
        attributes["class"] = "missing"
        title = f"{missing_note} · {title}"
    attributes["title"] = title
    content = escape(text)
    return f"<td{_attributes(attributes)}>{f'<strong>{content}</strong>' if best else content}</td>"


def js_number(value: float) -> str:
    """``value`` as a JavaScript number literal, ``NaN`` and ``±Infinity`` included."""
    value = float(value)
    return "NaN" if math.isnan(value) else JS_NUMBERS.get(value, repr(value))


def _head(labels: Sequence[str], external: Sequence[str] = ()) -> str:
    """A header row; ``external`` labels (result files made elsewhere) are marked."""
    cells = "".join(
        f'<th scope="col" class="external" title="external result; click to sort">'
        f"{escape(label)}{EXTERNAL_MARK}</th>"
        if label in external
        else f'<th scope="col" title="click to sort">{escape(label)}</th>'
        for label in labels
    )
    return f"<thead><tr>{cells}</tr></thead>"


def _row_header(metric: str) -> str:
    return f'<th scope="row">{escape(metric)}</th>'


def _attributes(attributes: Mapping[str, str]) -> str:
    return "".join(f' {name}="{escape(value)}"' for name, value in attributes.items())


def _samples(count: int) -> str:
    return f"{count} sample{'' if count == 1 else 's'}"


def _metric_keys(results: pd.DataFrame, metrics: MetricRecords | None) -> dict[str, str]:
    """Metric label (as the tables show it) → ``metric:variant``."""
    labelled, _ = label_metrics(results, metrics)
    return dict(zip(labelled["metric"], results["metric"] + ":" + results["variant"]))


def escape(text: object) -> str:
    """Text (or any value) safe in HTML content and attribute values."""
    return html.escape(str(text), quote=True)
