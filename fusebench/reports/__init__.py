"""Reports of benchmark results: tables in the thesis' layout, statistics, figures and renderings.

``build_report(run_dir)`` gathers a run once; ``render_markdown``, ``render_latex``, ``render_csv``,
``render_json`` and ``render_html`` write it in each format.
"""

from .._moved import moved_names
from .html import render_html
from .render import render_csv, render_json, render_latex, render_markdown, summary_frame
from .report import DatasetReport, Report, build_report, sample_images
from .stats import Friedman, Summary, friedman_test, nemenyi_critical_difference, summarise
from .subjective import compare_correlations, evaluate
from .tables import (
    DatasetTable,
    best_marks,
    build_tables,
    mean_ranks,
    mean_table,
    metric_direction,
    metric_label,
    render_text,
)

__all__ = [
    "DatasetReport",
    "DatasetTable",
    "Friedman",
    "Report",
    "Summary",
    "best_marks",
    "build_report",
    "build_tables",
    "friedman_test",
    "mean_ranks",
    "mean_table",
    "metric_direction",
    "metric_label",
    "nemenyi_critical_difference",
    "render_csv",
    "render_html",
    "render_json",
    "render_latex",
    "render_markdown",
    "render_text",
    "sample_images",
    "summarise",
    "summary_frame",
    "compare_correlations",
    "evaluate",
]

# the subjective study (validate_metrics, Validation) moved to fusebench.studies.subjective
__getattr__ = moved_names(__name__, "fusebench.studies.subjective")
