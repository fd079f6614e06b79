"""The result tables: means, best marks by direction, mean ranks and text rendering."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fusebench.bench import RESULT_COLUMNS
from fusebench.plugin_imports import import_plugins
from fusebench.reports import best_marks, build_tables, mean_ranks, mean_table, render_text


@pytest.fixture(scope="module", autouse=True)
def runner_plugins():
    """The test metrics t_runner_error (lower is better) and t_runner_contrast (higher)."""
    import_plugins((str(Path(__file__).parent / "plugins" / "runner_plugins.py"),))


def results_frame(rows):
    """A results table from (sample, algorithm, metric, variant, value) tuples of one dataset."""
    frame = pd.DataFrame(rows, columns=["sample", "algorithm", "metric", "variant", "value"])
    return frame.assign(
        dataset="d",
        params="{}",
        status="ok",
        error=None,
        seconds=0.0,
        origin="fused",
        metric_label="",
    )[list(RESULT_COLUMNS)]


TINY_RESULTS = results_frame(
    [
        # sample s1: error (lower) A 1 < B 2 = C 2 ; contrast (higher) A 0.5 < B 0.9 < C inf
        ("s1", "A", "t_runner_error", "plain", 1.0),
        ("s1", "B", "t_runner_error", "plain", 2.0),
        ("s1", "C", "t_runner_error", "plain", 2.0),
        ("s1", "A", "t_runner_contrast", "default", 0.5),
        ("s1", "B", "t_runner_contrast", "default", 0.9),
        ("s1", "C", "t_runner_contrast", "default", math.inf),
        # sample s2: error A 3 > B 1 < C 2 ; contrast A 0.7 = B 0.7 > C 0.1
        ("s2", "A", "t_runner_error", "plain", 3.0),
        ("s2", "B", "t_runner_error", "plain", 1.0),
        ("s2", "C", "t_runner_error", "plain", 2.0),
        ("s2", "A", "t_runner_contrast", "default", 0.7),
        ("s2", "B", "t_runner_contrast", "default", 0.7),
        ("s2", "C", "t_runner_contrast", "default", 0.1),
    ]
)


def test_table_means_and_best_marks_follow_the_direction():
    [table] = build_tables(TINY_RESULTS)
    assert table.samples == 2 and list(table.means.columns) == ["A", "B", "C"]
    assert table.means.loc["t_runner_error"].tolist() == [2.0, 1.5, 2.0]
    assert table.means.loc["t_runner_contrast"].tolist() == [
        pytest.approx(0.6),
        pytest.approx(0.8),
        math.inf,
    ]
    # lower: the minimum is best; higher: the maximum, inf included
    assert table.best.loc["t_runner_error"].tolist() == [False, True, False]
    assert table.best.loc["t_runner_contrast"].tolist() == [False, False, True]


def test_best_marks_ties_and_nan():
    means = pd.DataFrame({"A": [1.0, np.nan], "B": [1.0, np.nan]}, index=["m1", "m2"])
    best = best_marks(means, {"m1": "higher", "m2": "lower"})
    assert best.to_numpy().tolist() == [[True, True], [False, False]]


def test_mean_ranks_by_hand():
    # ranks (1 = best, ties averaged):
    #   s1 error A1 B2.5 C2.5 ; s1 contrast A3 B2 C1 ; s2 error A3 B1 C2 ; s2 contrast A1.5 B1.5 C3
    [table] = build_tables(TINY_RESULTS)
    assert table.mean_ranks.to_dict() == {
        "A": (1 + 3 + 3 + 1.5) / 4,
        "B": (2.5 + 2 + 1 + 1.5) / 4,
        "C": (2.5 + 1 + 2 + 3) / 4,
    }
    # default variants: the metric labels are the names
    directions = {"t_runner_error": "lower", "t_runner_contrast": "higher"}
    assert mean_ranks(TINY_RESULTS, directions).tolist() == table.mean_ranks.tolist()


def test_closest_to_zero_is_best_for_a_zero_direction_metric():
    # qsf-like values: −0.3 is nearer 0 than 0.5 and −0.6, so A is best and ranks 1
    means = pd.DataFrame({"A": [-0.3], "B": [0.5], "C": [-0.6]}, index=["m"])
    assert best_marks(means, {"m": "zero"}).to_numpy().tolist() == [[True, False, False]]
    frame = results_frame(
        [
            ("s1", "A", "m", "default", -0.3),
            ("s1", "B", "m", "default", 0.5),
            ("s1", "C", "m", "default", -0.6),
            ("s2", "A", "m", "default", 0.2),
            ("s2", "B", "m", "default", -0.1),
            ("s2", "C", "m", "default", 0.2),
        ]
    )
    # s1: A 1, B 2, C 3; s2: B 1, A and C tie at 2.5
    assert mean_ranks(frame, {"m": "zero"}).to_dict() == {"A": 1.75, "B": 1.5, "C": 2.75}


def test_a_nan_value_shows_in_the_mean_and_is_not_ranked():
    frame = TINY_RESULTS.copy()
    frame.loc[0, "value"] = np.nan  # s1, A, error
    means = mean_table(frame)
    assert np.isnan(means.loc["t_runner_error", "A"])
    [table] = build_tables(frame)
    assert table.mean_ranks["A"] == pytest.approx((3 + 3 + 1.5) / 3)


def test_metric_rows_are_labelled_with_non_default_variants():
    frame = pd.concat(
        [
            TINY_RESULTS,
            TINY_RESULTS[TINY_RESULTS["metric"] == "t_runner_error"].assign(variant="double"),
        ]
    )
    [table] = build_tables(frame)
    assert list(table.means.index) == [
        "t_runner_error",
        "t_runner_contrast",
        "t_runner_error:double",
    ]


def test_text_rendering_marks_the_best_and_prints_the_colour_note():
    [table] = build_tables(TINY_RESULTS, colour_notes={"d": "luminance fused"})
    text = render_text(table)
    lines = text.splitlines()
    assert lines[0] == "d (2 samples)"
    header = lines[1].split()
    assert header == ["metric", "better", "A", "B", "C"]
    error_row = next(line for line in lines if line.startswith("t_runner_error"))
    assert error_row.split() == ["t_runner_error", "lower", "2.000", "1.500*", "2.000"]
    contrast_row = next(line for line in lines if line.startswith("t_runner_contrast"))
    assert contrast_row.split() == ["t_runner_contrast", "higher", "0.6000", "0.8000", "inf*"]
    rank_row = next(line for line in lines if line.startswith("mean rank"))
    assert rank_row.split()[2:] == ["lower", "2.125", "1.750*", "2.125"]
    assert lines[-1] == "colour: luminance fused"
    # numbers are right-aligned: the columns end at the same place in every row
    assert len({len(line) for line in (lines[1], error_row)}) == 1


def test_digits_are_added_where_a_mark_would_separate_equal_looking_numbers():
    frame = results_frame(
        [
            ("s1", "A", "t_runner_contrast", "default", 0.995912),
            ("s1", "B", "t_runner_contrast", "default", 0.995874),
            ("s1", "A", "t_runner_error", "plain", 0.5),
            ("s1", "B", "t_runner_error", "plain", 0.5),
        ]
    )
    rows = {
        line.split()[0]: line.split()[2:]
        for line in render_text(build_tables(frame)[0]).splitlines()
        if line.startswith("t_runner")
    }
    assert rows["t_runner_contrast"] == ["0.99591*", "0.99587"]
    assert rows["t_runner_error"] == ["0.5000*", "0.5000*"]  # a true tie keeps the short format
