"""Summary statistics: mean ± std, ranks, wins, Friedman/Nemenyi, spread and metric agreement."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from fusebench.bench import RESULT_COLUMNS
from fusebench.reports.stats import friedman_test, nemenyi_critical_difference, summarise
from fusebench.reports.tables import build_tables


def results_frame(rows):
    """A results table from (sample, algorithm, metric, value) tuples of one dataset."""
    frame = pd.DataFrame(rows, columns=["sample", "algorithm", "metric", "value"])
    return frame.assign(
        dataset="d",
        params="{}",
        variant="default",
        status="ok",
        error=None,
        seconds=0.0,
        origin="fused",
        metric_label="",
    )[list(RESULT_COLUMNS)]


def grid(metric, values):
    """Rows of one metric from {sample: (A, B, C)}."""
    return [
        (sample, algorithm, metric, value)
        for sample, row in values.items()
        for algorithm, value in zip("ABC", row)
    ]


# rmse is lower-is-better, ssim higher-is-better; ties in s4 rmse (A = B) and s3 ssim (A = C)
RESULTS = results_frame(
    grid(
        "rmse",
        {
            "s1": (1.0, 2.0, 3.0),
            "s2": (2.0, 1.0, 3.0),
            "s3": (1.0, 3.0, 2.0),
            "s4": (2.0, 2.0, 4.0),
        },
    )
    + grid(
        "ssim",
        {
            "s1": (0.9, 0.8, 0.7),
            "s2": (0.8, 0.9, 0.6),
            "s3": (0.9, 0.6, 0.9),
            "s4": (0.7, 0.8, 0.5),
        },
    )
)
# ranks (1 = best):  rmse  s1 A1 B2 C3 | s2 A2 B1 C3 | s3 A1 B3 C2   | s4 A1.5 B1.5 C3
#                    ssim  s1 A1 B2 C3 | s2 A2 B1 C3 | s3 A1.5 B3 C1.5 | s4 A2 B1 C3


def test_means_and_sample_std_by_hand():
    summary = summarise(RESULTS)
    assert (summary.dataset, summary.samples) == ("d", 4)
    assert list(summary.mean.index) == ["rmse", "ssim"] and list(summary.mean.columns) == [
        "A",
        "B",
        "C",
    ]
    assert summary.mean.loc["rmse"].tolist() == [1.5, 2.0, 3.0]
    assert summary.mean.loc["ssim"].tolist() == pytest.approx([0.825, 0.775, 0.675])
    assert summary.std.loc["rmse"].tolist() == pytest.approx(
        [math.sqrt(1 / 3), math.sqrt(2 / 3), math.sqrt(2 / 3)]
    )
    # ssim A: deviations .075 -.025 .075 -.125 from .825
    assert summary.std.loc["ssim", "A"] == pytest.approx(math.sqrt(0.0275 / 3))


def test_ranks_and_mean_ranks_by_hand_and_as_the_tables():
    summary = summarise(RESULTS)
    assert summary.ranks.loc["rmse"].tolist() == [5.5 / 4, 7.5 / 4, 11 / 4]
    assert summary.ranks.loc["ssim"].tolist() == [6.5 / 4, 7 / 4, 10.5 / 4]
    assert summary.mean_ranks.tolist() == [12 / 8, 14.5 / 8, 21.5 / 8]
    [table] = build_tables(RESULTS)
    pd.testing.assert_series_equal(summary.mean_ranks, table.mean_ranks)


def test_wins_count_every_tied_best():
    summary = summarise(RESULTS)
    # rmse: s1 A, s2 B, s3 A, s4 A and B ; ssim: s1 A, s2 B, s3 A and C, s4 B
    assert summary.wins.loc["rmse"].tolist() == [3, 2, 0]
    assert summary.wins.loc["ssim"].tolist() == [2, 2, 1]
    assert summary.total_wins.to_dict() == {"A": 5, "B": 4, "C": 1}


def test_friedman_over_sample_metric_blocks_by_hand():
    friedman = summarise(RESULTS).friedman
    # rank sums A 12, B 14.5, C 21.5 over N = 8 blocks, expected 16 each; six untied blocks add
    # 2 to the within-block sum of squares, the two tied ones 1.5: chi2 = 2 * 48.5 / 15
    assert (friedman.blocks, friedman.treatments, friedman.alpha) == (8, 3, 0.05)
    assert friedman.statistic == pytest.approx(97 / 15)
    assert friedman.p_value == pytest.approx(math.exp(-97 / 30))  # chi-square, 2 dof: exp(-x/2)
    assert friedman.critical_difference == pytest.approx(
        2.343 * math.sqrt(3 * 4 / (6 * 8)), abs=1e-3
    )


def test_friedman_per_metric_by_hand():
    per_metric = summarise(RESULTS).friedman_per_metric
    assert list(per_metric) == ["rmse", "ssim"]
    # rmse rank sums 5.5 7.5 11 (expected 8), ssim 6.5 7 10.5; within sum of squares 7.5 both
    assert per_metric["rmse"].statistic == pytest.approx(2 * 15.5 / 7.5)
    assert per_metric["ssim"].statistic == pytest.approx(2 * 9.5 / 7.5)
    assert per_metric["rmse"].blocks == 4


def test_spread_is_the_population_std_of_the_means():
    spread = summarise(RESULTS).spread
    assert spread["rmse"] == pytest.approx(math.sqrt(7 / 18))  # means 1.5 2 3
    assert spread["ssim"] == pytest.approx(math.sqrt(14) / 60)  # means .825 .775 .675


def test_a_failed_value_blanks_its_mean_and_leaves_ranks_and_friedman():
    frame = RESULTS.copy()
    failed = (frame["sample"] == "s1") & (frame["algorithm"] == "A") & (frame["metric"] == "rmse")
    frame.loc[failed, ["status", "value", "error"]] = ["failed", np.nan, "boom"]
    summary = summarise(frame)
    assert np.isnan(summary.mean.loc["rmse", "A"]) and np.isnan(summary.std.loc["rmse", "A"])
    assert summary.mean.loc["rmse", "B"] == 2.0
    # s1 rmse ranks B1 C2 without A
    assert summary.ranks.loc["rmse"].tolist() == [4.5 / 3, 6.5 / 4, 10 / 4]
    assert summary.wins.loc["rmse"].tolist() == [2, 3, 0]
    [table] = build_tables(frame)
    pd.testing.assert_series_equal(summary.mean_ranks, table.mean_ranks)
    # the s1 rmse block is dropped: rank sums A 11, B 12.5, C 18.5 over N = 7, expected 14
    assert summary.friedman.blocks == 7
    assert summary.friedman.statistic == pytest.approx(2 * 31.5 / 13)
    assert summary.friedman_per_metric["rmse"].blocks == 3
    # agreement leaves A out of the rmse pair: B better than C under both metrics
    assert summary.agreement.loc["rmse", "ssim"] == 1.0
    assert np.isnan(summary.spread["rmse"])


def test_a_pending_value_counts_as_missing():
    frame = RESULTS.copy()
    pending = (frame["sample"] == "s2") & (frame["algorithm"] == "C") & (frame["metric"] == "ssim")
    frame.loc[pending, "status"] = "pending"  # its value is ignored even if present
    summary = summarise(frame)
    assert np.isnan(summary.mean.loc["ssim", "C"])
    assert summary.friedman.blocks == 7


def test_infinite_values_are_extreme_not_missing():
    # identical images give PSNR inf, the best value of a higher-is-better metric
    frame = results_frame(
        grid("psnr", {"s1": (math.inf, 30.0, 30.0), "s2": (20.0, math.inf, 25.0)})
    )
    summary = summarise(frame)
    assert summary.mean.loc["psnr"].tolist() == [math.inf, math.inf, 27.5]
    assert np.isnan(summary.std.loc["psnr", "A"])
    assert summary.std.loc["psnr", "C"] == pytest.approx(math.sqrt(12.5))
    assert summary.ranks.loc["psnr"].tolist() == [2.0, 1.75, 2.25]  # s1 A1 B2.5 C2.5 ; s2 A3 B1 C2
    assert summary.wins.loc["psnr"].tolist() == [1, 1, 0]
    assert summary.friedman.blocks == 2
    assert np.isnan(summary.spread["psnr"])


def test_agreement_is_kendall_tau_on_direction_adjusted_means():
    frame = results_frame(
        grid("rmse", {"s1": (1.0, 2.0, 3.0)})  # lower: A > B > C
        + grid("ssim", {"s1": (0.9, 0.8, 0.7)})  # higher: A > B > C
        + grid("psnr", {"s1": (10.0, 20.0, 30.0)})  # higher: C > B > A
        + grid("corr", {"s1": (0.5, 0.5, 0.5)})
    )  # constant: no order
    agreement = summarise(frame).agreement
    assert list(agreement.index) == list(agreement.columns) == ["rmse", "ssim", "psnr", "corr"]
    assert agreement.loc["rmse", "ssim"] == pytest.approx(1.0)
    assert agreement.loc["rmse", "psnr"] == pytest.approx(-1.0)
    assert agreement.loc["ssim", "psnr"] == pytest.approx(-1.0)
    assert agreement.loc["rmse", "rmse"] == pytest.approx(1.0)
    assert agreement.loc["corr"].isna().all() and agreement["corr"].isna().all()


def test_agreement_with_a_tie_is_tau_b():
    frame = results_frame(
        grid("rmse", {"s1": (1.0, 1.0, 2.0)}) + grid("ssim", {"s1": (0.9, 0.8, 0.7)})
    )
    # pairs AB tied in rmse, AC and BC concordant: tau-b = 2 / sqrt(2 * 3)
    assert summarise(frame).agreement.loc["rmse", "ssim"] == pytest.approx(2 / math.sqrt(6))


def test_non_default_variants_are_labelled():
    qabf = results_frame(grid("qabf", {"s1": (0.5, 0.6, 0.7), "s2": (0.6, 0.5, 0.7)}))
    frame = pd.concat([qabf.assign(variant="liu2012"), qabf])
    summary = summarise(frame)
    assert list(summary.mean.index) == ["qabf:liu2012", "qabf"]
    assert list(summary.friedman_per_metric) == ["qabf:liu2012", "qabf"]
    assert summary.ranks.loc["qabf:liu2012"].tolist() == [2.5, 2.5, 1.0]


def test_one_algorithm_or_one_sample_gives_no_friedman():
    one_algorithm = summarise(RESULTS[RESULTS["algorithm"] == "A"])
    assert one_algorithm.friedman is None and one_algorithm.friedman_per_metric["rmse"] is None
    assert one_algorithm.agreement.isna().all().all()
    one_sample = summarise(RESULTS[RESULTS["sample"] == "s1"])
    assert one_sample.friedman is not None and one_sample.friedman.blocks == 2  # rmse and ssim
    assert one_sample.friedman_per_metric["rmse"] is None
    assert one_sample.std.isna().all().all()


def test_summarise_takes_one_dataset():
    with pytest.raises(ValueError, match="one dataset"):
        summarise(pd.concat([RESULTS, RESULTS.assign(dataset="other")]))


@pytest.mark.parametrize("treatments", [3, 4, 6])
def test_friedman_agrees_with_scipy_including_ties(treatments):
    rng = np.random.default_rng(treatments)
    values = rng.integers(0, 3, size=(12, treatments)).astype(float)  # few levels: many ties
    expected = stats.friedmanchisquare(*values.T)
    friedman = friedman_test(values)
    assert friedman.statistic == pytest.approx(expected.statistic)
    assert friedman.p_value == pytest.approx(expected.pvalue)
    assert (friedman.blocks, friedman.treatments) == (12, treatments)


def test_friedman_with_two_treatments_is_the_sign_test_statistic():
    # scipy refuses k = 2; with 2 wins and 1 loss chi2 = (W - L)**2 / (W + L)
    friedman = friedman_test([[1.0, 2.0], [1.0, 2.0], [2.0, 1.0]])
    assert friedman.statistic == pytest.approx(1 / 3)
    assert friedman.p_value == pytest.approx(stats.chi2.sf(1 / 3, 1))


def test_friedman_drops_incomplete_blocks_and_needs_two():
    values = [[1.0, 2.0, 3.0], [np.nan, 1.0, 2.0], [3.0, 2.0, 1.0]]
    assert friedman_test(values).blocks == 2
    assert friedman_test(values[:2]) is None
    assert friedman_test([[1.0], [2.0]]) is None


def test_friedman_of_all_ties_is_undefined():
    friedman = friedman_test(np.ones((3, 4)))
    assert np.isnan(friedman.statistic) and np.isnan(friedman.p_value)


# Demšar (2006), table 5: q_alpha of the Nemenyi test for k = 2..10
DEMSAR_Q = {
    0.05: [1.960, 2.343, 2.569, 2.728, 2.850, 2.949, 3.031, 3.102, 3.164],
    0.10: [1.645, 2.052, 2.291, 2.459, 2.589, 2.693, 2.780, 2.855, 2.920],
}


@pytest.mark.parametrize("alpha", sorted(DEMSAR_Q))
def test_nemenyi_q_matches_demsar_table(alpha):
    for k, q in zip(range(2, 11), DEMSAR_Q[alpha]):
        blocks = 10
        q_alpha = nemenyi_critical_difference(k, blocks, alpha) / math.sqrt(
            k * (k + 1) / (6 * blocks)
        )
        assert q_alpha == pytest.approx(q, abs=1e-3)


def test_nemenyi_critical_difference_example():
    assert nemenyi_critical_difference(4, 14) == pytest.approx(
        2.569 * math.sqrt(4 * 5 / (6 * 14)), abs=1e-4
    )
    assert nemenyi_critical_difference(4, 14) == pytest.approx(1.2535, abs=1e-3)
    with pytest.raises(ValueError):
        nemenyi_critical_difference(1, 14)
