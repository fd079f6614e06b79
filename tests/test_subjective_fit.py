"""Subjective-score validation (docs/reports.md): the fit, criteria, bootstrap, Williams' t, B.1."""

import math
import warnings

import numpy as np
import pytest
from scipy import optimize, stats

from fusebench.reports import subjective
from fusebench.reports.subjective import (
    PARAMETER_NAMES,
    _williams,
    compare_correlations,
    criteria_intervals,
    criteria_table,
    evaluate,
    format_criteria_table,
    predict,
)

# any numpy/scipy warning leaking out of the module fails the test
pytestmark = pytest.mark.filterwarnings("error")

BOOTSTRAP = 200


def logistic5(x, b):
    """Sheikh et al. (2006), written independently of the module."""
    return b[0] * (0.5 - 1 / (1 + np.exp(b[1] * (x - b[2])))) + b[3] * x + b[4]


def draw(true, low, high, n=80, noise=2.0, seed=0):
    """Metric values uniform on [low, high], scores = true 5PL + Gaussian noise."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(low, high, n)
    return x, logistic5(x, true) + rng.normal(0, noise, n)


# decreasing DMOS (0–100) against a metric in [0, 1e-3]: a sigmoid with a slight linear trend
TRUE = (-80.0, 8000.0, 5e-4, -4000.0, 52.0)


def test_fit_recovers_a_known_5pl_and_criteria_match_independent_computations():
    x, y = draw(TRUE, 0, 1e-3, n=150, noise=1.0)
    result = evaluate(x, y, n_bootstrap=0)
    fit = result["fit"]
    assert fit.model == "logistic5" and fit.n == result["n"] == 150 and result["dropped"] == 0
    assert [a.status for a in fit.attempts] == ["ok"] and len(fit.params) == 5
    assert PARAMETER_NAMES[fit.model] == ("beta1", "beta2", "beta3", "beta4", "beta5")

    grid = np.linspace(x.min(), x.max(), 400)
    assert np.abs(logistic5(grid, fit.params) - logistic5(grid, TRUE)).max() < 1.0
    np.testing.assert_allclose(predict(fit, grid), logistic5(grid, fit.params), atol=1e-9)

    q = logistic5(x, fit.params)
    assert result["plcc"] == pytest.approx(np.corrcoef(q, y)[0, 1], abs=1e-12)
    assert result["rmse"] == pytest.approx(np.sqrt(np.mean((y - q) ** 2)), rel=1e-10)
    assert result["rmse"] == pytest.approx(1.0, abs=0.2)  # at the noise level
    assert result["srocc"] == pytest.approx(stats.spearmanr(x, y).statistic, abs=1e-12)
    assert result["krocc"] == pytest.approx(stats.kendalltau(x, y).statistic, abs=1e-12)
    assert result["srocc"] < -0.95  # decreasing relationship keeps its sign
    assert result["outlier_ratio"] is None and result["ci"]["outlier_ratio"] is None
    assert any("no bootstrap" in note for note in result["notes"])
    assert all(
        math.isnan(end) for key in ("plcc", "srocc", "krocc", "rmse") for end in result["ci"][key]
    )


def test_outlier_ratio_by_hand():
    # three points → the line: slope 0.5, intercept 0.5, Q = (0.5, 1, 1.5), residuals (-.5, 1, -.5)
    x, y = [0.0, 1.0, 2.0], [0.0, 2.0, 1.0]
    result = evaluate(x, y, score_std=[0.2, 0.6, 0.3], n_bootstrap=0)
    assert result["fit"].model == "linear" and result["fit"].params == pytest.approx((0.5, 0.5))
    assert result["outlier_ratio"] == pytest.approx(1 / 3)  # only 0.5 > 2·0.2
    assert evaluate(x, y, score_std=[0.2, 0.4, 0.3], n_bootstrap=0)[
        "outlier_ratio"
    ] == pytest.approx(2 / 3)
    missing = evaluate(x, y, score_std=[0.2, math.nan, 0.3], n_bootstrap=0)
    assert missing["outlier_ratio"] == pytest.approx(1 / 2) and missing["n"] == 3
    assert any("left out of the outlier ratio" in note for note in missing["notes"])


def naive_rmse(x, y, start):
    """RMSE of scipy's curve_fit (Levenberg–Marquardt, as MATLAB's nlinfit) from ``start``,
    or None when it does not converge."""
    # exp overflows from such starts, and the covariance cannot be estimated: both expected here
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            params, _ = optimize.curve_fit(lambda x, *b: logistic5(x, b), x, y, p0=start)
        except RuntimeError:
            return None
        return float(np.sqrt(np.mean((y - logistic5(x, params)) ** 2)))


@pytest.mark.parametrize(
    "low, high, true",
    [
        (0.0, 1e-3, (-90.0, 8000.0, 5e-4, 0.0, 50.0)),
        (9000.0, 11000.0, (-90.0, 1 / 250, 1e4, 0.0, 50.0)),
    ],
    ids=["range-1e-3", "around-1e4"],
)
@pytest.mark.parametrize("naive", ["ones", "matlab"])
def test_data_driven_start_succeeds_where_a_naive_start_fails(low, high, true, naive):
    x, y = draw(true, low, high, noise=2.0, seed=3)
    start = [1.0] * 5 if naive == "ones" else [y.max(), 1.0, x.mean(), 1.0, 1.0]
    result = evaluate(x, y, n_bootstrap=0)
    assert result["fit"].model == "logistic5"
    assert result["rmse"] < 2.5  # noise σ = 2
    assert np.abs(logistic5(x, result["fit"].params) - logistic5(x, true)).max() < 3.0
    rmse = naive_rmse(x, y, start)
    assert rmse is None or rmse > 2 * result["rmse"]


def random_trial(seed):
    """Noisy scores of a random 5PL: the trials searched for local optima of the fit."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 150))
    x = rng.uniform(0, 1, n)
    amplitude = rng.choice([-1, 1]) * rng.uniform(40, 100)
    true = (amplitude, rng.uniform(2, 20), rng.uniform(0.2, 0.8), rng.uniform(-15, 15), 50.0)
    return x, logistic5(x, true) + rng.normal(0, rng.uniform(2, 12), n)


def multistart_rmse(x, y, starts=100, seed=1):
    """The lowest RMSE of scipy's curve_fit (unbounded Levenberg–Marquardt) from random starts."""
    rng = np.random.default_rng(seed)
    best = math.inf
    for _ in range(starts):
        start = [
            rng.uniform(-2, 2) * np.ptp(y),
            10 ** rng.uniform(-0.5, 1.5) / x.std(),
            rng.uniform(x.min(), x.max()),
            rng.uniform(-1, 1) * np.ptp(y) / np.ptp(x),
            y.mean(),
        ]
        # exp overflows from some starts and some do not converge: expected here
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            try:
                params, _ = optimize.curve_fit(
                    lambda x, *b: logistic5(x, b), x, y, p0=start, maxfev=5000
                )
            except RuntimeError:
                continue
            best = min(best, float(np.sqrt(np.mean((y - logistic5(x, params)) ** 2))))
    return best


def test_several_starts_escape_the_local_optimum_of_one(monkeypatch):
    # Trial 60 of 120 searched: from the data-driven start alone the fit stops in a falling
    # sigmoid 14 % above the best RMSE of 100 random starts, a rising sigmoid on a strongly
    # falling line, which the start with the amplitude flipped reaches.
    x, y = random_trial(60)
    best = multistart_rmse(x, y)
    result = evaluate(x, y, n_bootstrap=0)
    assert result["fit"].model == "logistic5"
    assert result["rmse"] == pytest.approx(best, rel=1e-6)
    assert evaluate(x, y, n_bootstrap=0)["fit"] == result["fit"]  # deterministic
    monkeypatch.setattr(subjective, "STARTS", subjective.STARTS[:1])
    assert evaluate(x, y, n_bootstrap=0)["rmse"] > 1.1 * best


@pytest.mark.slow
def test_bootstrap_intervals_contain_the_estimate_and_follow_the_seed():
    x, y = draw(TRUE, 0, 1e-3, n=80, noise=2.0)
    std = np.full(x.size, 2.0)
    first = evaluate(x, y, score_std=std, seed=7, n_bootstrap=BOOTSTRAP)
    for key in ("plcc", "srocc", "krocc", "rmse", "outlier_ratio"):
        low, high = first["ci"][key]
        assert low <= first[key] <= high and low < high, key
    assert first["bootstrap"]["resamples"] == BOOTSTRAP and first["bootstrap"]["seed"] == 7
    assert sum(first["bootstrap"]["models"].values()) == BOOTSTRAP

    again = evaluate(x, y, score_std=std, seed=7, n_bootstrap=BOOTSTRAP)
    other = evaluate(x, y, score_std=std, seed=8, n_bootstrap=BOOTSTRAP)
    assert again["ci"] == first["ci"]
    assert other["ci"]["plcc"] != first["ci"]["plcc"] and other["ci"]["rmse"] != first["ci"]["rmse"]
    assert other["plcc"] == first["plcc"]  # the seed only moves the intervals


def test_constant_metric_gives_nan_criteria_with_a_note():
    result = evaluate(
        np.full(12, 0.4), np.arange(12.0), score_std=np.ones(12), n_bootstrap=BOOTSTRAP
    )
    assert result["fit"].model == "none" and result["fit"].params == ()
    assert [a.status for a in result["fit"].attempts] == ["skipped"] * 3
    assert all(
        math.isnan(result[key]) for key in ("plcc", "srocc", "krocc", "rmse", "outlier_ratio")
    )
    assert all(math.isnan(end) for interval in result["ci"].values() for end in interval)
    assert any("metric is constant" in note for note in result["notes"])
    assert any("bootstrap not run" in note for note in result["notes"])


@pytest.mark.parametrize(
    "scores", [lambda x: np.exp(x), lambda x: 2 * x + 1], ids=["exponential", "linear"]
)
def test_perfectly_monotone_data_fits(scores):
    x = np.linspace(0, 3, 20)
    y = scores(x)
    result = evaluate(x, y, n_bootstrap=0)
    assert result["fit"].model == "logistic5" and result["fit"].attempts[0].status == "ok"
    assert result["srocc"] == 1.0 and result["krocc"] == 1.0
    assert result["plcc"] > 0.9999 and result["rmse"] < 0.05


def test_non_finite_metric_values_are_dropped_and_counted():
    x, y = draw(TRUE, 0, 1e-3, n=40)
    holed = x.copy()
    holed[[3, 11]] = math.nan
    holed[20] = math.inf
    result = evaluate(holed, y, n_bootstrap=0)
    keep = np.isfinite(holed)
    clean = evaluate(x[keep], y[keep], n_bootstrap=0)
    assert result["n"] == 37 and result["dropped"] == 3
    assert "dropped 3 point(s) with a non-finite metric value" in result["notes"]
    for key in ("plcc", "srocc", "krocc", "rmse"):
        assert result[key] == clean[key]


@pytest.mark.slow
def test_four_points_skip_the_5pl():
    result = evaluate([0.0, 1.0, 2.0, 3.0], [1.0, 2.0, 5.0, 6.0], n_bootstrap=BOOTSTRAP)
    attempts = result["fit"].attempts
    assert attempts[0].model == "logistic5" and attempts[0].status == "skipped"
    assert "needs 5 distinct metric values, got 4" in attempts[0].message
    assert result["fit"].model in ("logistic4", "linear") and attempts[-1].status == "ok"
    assert any(note.startswith(f"fell back to {result['fit'].model}") for note in result["notes"])
    if result["fit"].model == "logistic4":  # four parameters through four points
        assert any("interpolates" in note for note in result["notes"])
    assert result["srocc"] == 1.0 and math.isfinite(result["rmse"])
    assert result["bootstrap"]["fell_back"] > 0  # duplicates in resamples leave fewer values


def test_three_points_fit_a_line():
    result = evaluate([0.0, 1.0, 2.0], [1.0, 2.0, 4.0], n_bootstrap=0)
    assert result["fit"].model == "linear"
    assert [a.status for a in result["fit"].attempts] == ["skipped", "skipped", "ok"]
    assert result["fit"].params == pytest.approx((1.5, 5 / 6))
    assert result["srocc"] == pytest.approx(1.0)


def test_fewer_than_three_points_give_nan_criteria():
    result = evaluate([0.0, math.nan, 1.0], [1.0, 2.0, 3.0], n_bootstrap=BOOTSTRAP)
    assert result["n"] == 2 and result["dropped"] == 1 and result["fit"].model == "none"
    assert all(math.isnan(result[key]) for key in ("plcc", "srocc", "krocc", "rmse"))
    assert any("at least 3 are needed" in note for note in result["notes"])
    assert math.isnan(evaluate([], [], n_bootstrap=0)["plcc"])


def test_identical_scores_leave_correlations_undefined():
    x = np.linspace(0, 1, 15)
    result = evaluate(x, np.full(15, 42.0), score_std=np.ones(15), n_bootstrap=BOOTSTRAP)
    assert result["fit"].model == "linear" and result["fit"].params == pytest.approx((0.0, 42.0))
    assert [a.status for a in result["fit"].attempts] == ["skipped", "skipped", "ok"]
    assert all(math.isnan(result[key]) for key in ("plcc", "srocc", "krocc"))
    assert result["rmse"] == 0.0 and result["outlier_ratio"] == 0.0
    assert any("scores are constant" in note for note in result["notes"])
    assert all(math.isnan(end) for end in result["ci"]["plcc"])
    assert any("no interval for plcc" in note for note in result["notes"])


def test_invalid_input_raises():
    with pytest.raises(ValueError, match="equal length"):
        evaluate([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="non-negative"):
        evaluate([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], score_std=[1.0, -1.0, 1.0])


@pytest.mark.slow
def test_identical_metrics_do_not_differ():
    x, y = draw(TRUE, 0, 1e-3, n=80, noise=2.0)
    result = compare_correlations(x, x, y, n_bootstrap=BOOTSTRAP)
    assert result["test"] == "williams_t" and result["criterion"] == "plcc"
    assert result["difference"] == 0.0 and result["statistic"] == 0.0
    assert result["p_value"] == pytest.approx(1.0)
    assert result["ci"] == (0.0, 0.0) and result["df"] == 77


@pytest.mark.slow
def test_a_clearly_better_metric_has_a_small_p_value():
    good, y = draw(TRUE, 0, 1e-3, n=80, noise=2.0)
    poor = -good + np.random.default_rng(1).normal(0, 1e-4, 80)  # noisier, and increasing
    result = compare_correlations(good, poor, y, seed=1, n_bootstrap=BOOTSTRAP)
    assert result["r1"] == pytest.approx(evaluate(good, y, n_bootstrap=0)["plcc"])
    assert result["r2"] == pytest.approx(evaluate(poor, y, n_bootstrap=0)["plcc"])
    assert result["difference"] == pytest.approx(result["r1"] - result["r2"])
    assert result["difference"] > 0.02
    assert result["p_value"] < 1e-6
    low, high = result["ci"]
    assert 0 < low <= result["difference"] <= high

    swapped = compare_correlations(poor, good, y, seed=1, n_bootstrap=0)
    assert swapped["statistic"] == pytest.approx(-result["statistic"])
    assert swapped["p_value"] == pytest.approx(result["p_value"])


def test_williams_t_by_hand():
    # r_jk = .2, r_jh = .5, r_kh = .1, n = 315: |R| = 1 + .02 - .04 - .25 - .01 = .72, r̄ = .35,
    # t = -.3 sqrt(314 · 1.1 / (2 · 314/312 · .72 + .35² · .9³)) = -4.49499
    statistic, p_value = _williams(0.2, 0.5, 0.1, 315, [])
    assert statistic == pytest.approx(-4.49499, abs=1e-5)
    assert p_value == pytest.approx(2 * stats.t.sf(4.494992541, 312), rel=1e-6)


def test_compare_with_a_constant_metric_is_undefined():
    x, y = draw(TRUE, 0, 1e-3, n=30)
    result = compare_correlations(x, np.ones(30), y, n_bootstrap=BOOTSTRAP)
    assert math.isnan(result["statistic"]) and math.isnan(result["p_value"])
    assert all(math.isnan(end) for end in result["ci"])
    assert any("undefined" in note for note in result["notes"])


@pytest.mark.slow
def test_criteria_table_in_the_layout_of_table_b1():
    x, y = draw(TRUE, 0, 1e-3, n=80, noise=2.0)
    results = {
        "good": evaluate(x, y, score_std=np.full(80, 2.0), n_bootstrap=BOOTSTRAP),
        "flat": evaluate(np.ones(80), y, n_bootstrap=0),
    }
    table = criteria_table(results)
    assert list(table.index) == ["PLCC", "SROCC", "KROCC", "RMSE", "OR"]
    assert list(table.columns) == ["good", "flat"]
    assert table.loc["PLCC", "good"] == results["good"]["plcc"]
    assert table.loc["OR", "good"] == results["good"]["outlier_ratio"]
    assert table["flat"].isna().all()

    low, high = criteria_intervals(results)
    assert (low.loc["RMSE", "good"], high.loc["RMSE", "good"]) == results["good"]["ci"]["rmse"]
    text = format_criteria_table(results)
    plcc_low, plcc_high = results["good"]["ci"]["plcc"]
    assert text.loc["PLCC", "good"] == (
        f"{results['good']['plcc']:.3f} [{plcc_low:.3f}, {plcc_high:.3f}]"
    )
    assert (text["flat"] == "—").all()
