"""Reports of benchmark results: tables in the thesis' layout and their renderings."""

from .tables import (DatasetTable, best_marks, build_tables, mean_ranks, mean_table, metric_direction,
                     metric_label, render_text)

__all__ = ["DatasetTable", "best_marks", "build_tables", "mean_ranks", "mean_table", "metric_direction",
           "metric_label", "render_text"]
