"""Validation of an objective metric against subjective scores (docs/reports.md).

Per image a metric value x and a subjective score y (MOS or DMOS), optionally the score's standard
deviation. The metric is mapped to the score scale by the 5-parameter logistic of Sheikh, Sabir &
Bovik (2006),

    Q(x) = β1 [½ − 1/(1 + exp(β2 (x − β3)))] + β4 x + β5
         = β1 [expit(β2 (x − β3)) − ½] + β4 x + β5,

fitted by bounded nonlinear least squares from three data-driven starts, keeping the lowest
residual. When that fit is impossible or fails, the chain falls back to the 4-parameter logistic
(the same curve without the linear term),

    Q(x) = β1 [expit(β2 (x − β3)) − ½] + β4,

and then to the straight line Q(x) = β1 x + β2. This 4PL is the VQEG form
(b1 − b2) / (1 + exp(−(x − b3)/|b4|)) + b2 reparametrised: its asymptotes b1, b2 are β4 ± β1/2, its
midpoint b3 is β3 and its scale |b4| is 1/β2. It is kept in Sheikh's parametrisation so that the
parameters of the two logistics mean the same thing and the 4PL is the 5PL without β4 x.

Criteria, as in VQEG's reports and the thesis' table B.1: PLCC and RMSE between Q(x) and y, SROCC
and KROCC (Kendall's τ-b) between x and y, the outlier ratio (fraction with |y − Q(x)| > 2·std_i)
when standard deviations are given, and 95 % percentile bootstrap intervals that resample images
and refit the curve in each resample. :func:`compare_correlations` tests whether two metrics
predict the same scores equally well.

Degenerate inputs (constant metric or scores, missing values, few points) give NaN criteria with a
note saying why, never an exception or a numpy/scipy warning; only malformed input (arrays of
different lengths, negative deviations) raises.
"""

from __future__ import annotations

import math
import warnings
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy import optimize, special, stats

# criterion key → row label of table B.1 (the thesis' "CORR" is the PLCC after fitting)
CRITERIA = {
    "plcc": "PLCC",
    "srocc": "SROCC",
    "krocc": "KROCC",
    "rmse": "RMSE",
    "outlier_ratio": "OR",
}
PARAMETER_NAMES = {
    "logistic5": ("beta1", "beta2", "beta3", "beta4", "beta5"),
    "logistic4": ("beta1", "beta2", "beta3", "beta4"),
    "linear": ("slope", "intercept"),
    "none": (),
}
CHAIN = ("logistic5", "logistic4", "linear")
MIN_POINTS = 3  # with two points every correlation is ±1
CONFIDENCE = 0.95
MISSING = "—"
# Bounds in standardised units (x and y scaled to zero mean and unit deviation, spans s_x, s_y):
# amplitudes within 10 score spans, slopes within 10 score spans per metric span, the midpoint
# within half a metric span of the data, steepness ≤ 100 (a transition 1 % of std(x) wide).
AMPLITUDE_SPANS = 10.0
OFFSET_SPANS = 20.0  # the offset also absorbs β4·β3, hence twice the amplitude bound
MAX_STEEPNESS = 100.0
MIDPOINT_MARGIN = 0.5
# Nearly linear or noisy data leave the logistic's shape almost free (flat valleys, a step
# creeping towards a gap between points): 40 evaluations per parameter end such a run as "did
# not converge" instead of letting it crawl; relative tolerances of 1e-6 fix RMSE and PLCC far
# beyond the 3 decimals reported.
EVALUATIONS_PER_PARAMETER = 40
TOLERANCE = 1e-6
# a 5PL optimum may exceed the line's residual by rounding only: it contains the line (β1 = 0)
NESTED_TOLERANCE = 1e-9
# Starts of the logistic fits, as (factor of the data-driven amplitude, steepness per std(x)):
# the data-driven start, its amplitude flipped (a strong linear term can turn the sigmoid against
# the SROCC) and a steeper one. Each runs to convergence and the lowest residual wins. The data-
# driven start alone ended in a worse local optimum in 25 of 120 random noisy data sets, these
# three in 17 (docs/reports.md); a fourth, flipped and steeper, improved one more for 1/3 more time.
STARTS = ((1.0, 1.0), (-1.0, 1.0), (1.0, 3.0))


@dataclass(frozen=True)
class Attempt:
    """One model of the fitting chain.

    Attributes
    ----------
    model : str
        ``"logistic5"``, ``"logistic4"`` or ``"linear"``.
    status : str
        ``"ok"`` (used), ``"failed"`` (tried and rejected) or ``"skipped"`` (not tried).
    message : str
        Why: the optimiser's message, the reason of a rejection, or what prevented the attempt.
    """

    model: str
    status: str
    message: str


@dataclass(frozen=True)
class Fit:
    """The curve mapping metric values to scores.

    Attributes
    ----------
    model : str
        ``"logistic5"``, ``"logistic4"``, ``"linear"`` or ``"none"`` (no curve could be fitted:
        fewer than 3 points or a constant metric).
    params : tuple of float
        In the metric's and scores' own units, named by ``PARAMETER_NAMES[model]``.
    attempts : tuple of Attempt
        Every model of the chain in order, up to the one used.
    n : int
        Number of points fitted.
    """

    model: str
    params: tuple[float, ...]
    attempts: tuple[Attempt, ...]
    n: int


def predict(fit: Fit, metric_values: ArrayLike) -> np.ndarray:
    """The fitted curve Q(x) at ``metric_values`` (NaN everywhere for model ``"none"``)."""
    x = np.asarray(metric_values, dtype=float)
    p = fit.params
    with np.errstate(all="ignore"):
        if fit.model == "logistic5":
            return p[0] * (special.expit(p[1] * (x - p[2])) - 0.5) + p[3] * x + p[4]
        if fit.model == "logistic4":
            return p[0] * (special.expit(p[1] * (x - p[2])) - 0.5) + p[3]
        if fit.model == "linear":
            return p[0] * x + p[1]
    return np.full(x.shape, math.nan)


def evaluate(
    metric_values: ArrayLike,
    scores: ArrayLike,
    score_std: ArrayLike | None = None,
    seed: int | None = 0,
    n_bootstrap: int = 1000,
) -> dict:
    """Fit the metric to subjective scores and compute the criteria of table B.1.

    Parameters
    ----------
    metric_values : array_like, shape (n,)
        The metric's value per image. Non-finite values drop their image (noted).
    scores : array_like, shape (n,)
        MOS or DMOS per image. Non-finite scores drop their image (noted).
    score_std : array_like, shape (n,), optional
        Standard deviation of each score; enables the outlier ratio. Images with a non-finite
        deviation stay in every other criterion but are left out of the outlier ratio (noted).
    seed : int or None
        Seed of the bootstrap's generator (:func:`numpy.random.default_rng`).
    n_bootstrap : int
        Bootstrap resamples; 0 skips the intervals.

    Returns
    -------
    dict
        ``plcc``, ``srocc``, ``krocc``, ``rmse`` : float (NaN when undefined, with a note);
        ``outlier_ratio`` : float, or None without ``score_std``;
        ``fit`` : :class:`Fit`;
        ``ci`` : criterion → (low, high), the 95 % percentile interval over resamples of images
        with the curve refitted in each (``None`` for the outlier ratio without ``score_std``,
        ``(nan, nan)`` with a note when the bootstrap cannot give one);
        ``bootstrap`` : ``resamples``, ``seed``, ``failed`` (no curve or a NaN criterion),
        ``fell_back`` (a model other than the full data's), ``models`` (model → count);
        ``n`` : points used; ``dropped`` : points dropped; ``notes`` : list of str.

    Raises
    ------
    ValueError
        Arrays of different lengths or not one-dimensional, a negative standard deviation,
        or a negative ``n_bootstrap``.

    Notes
    -----
    The 5PL starts from the data (β1 = ±(max y − min y) with the sign of the SROCC,
    β2 = 1/std(x), β3 = mean x, β4 = 0, β5 = mean y), from the same with β1 negated and from the
    first with β2 = 3/std(x) (:data:`STARTS`); each run converges on its own and the lowest
    residual is kept (the earliest on a tie), so the result is deterministic. The fit runs on
    standardised x and y, so metrics in [0, 1e-3] or around 1e4 converge alike. A logistic with
    p parameters needs
    p distinct metric values; a 5PL optimum with a larger residual than the straight line is a
    local minimum (the 5PL contains the line) and is rejected. RMSE is sqrt(mean((y − Q)²)),
    without a degrees-of-freedom correction.

    Every resample reruns the whole chain from the same starts, so the intervals include the
    fit's own instability (its fallbacks are counted). A fit takes about 5 to some tens of
    milliseconds (three starts; nearly linear data are the slow case), so 1000 resamples take
    tens of seconds to a few minutes.
    """
    if n_bootstrap < 0:
        raise ValueError(f"n_bootstrap must be non-negative, got {n_bootstrap}")
    (x, y), s, dropped, notes = _clean(
        [metric_values, scores], score_std, ("metric value", "score")
    )
    fit, criteria, assess_notes = _assess(x, y, s)
    notes += assess_notes
    if s is not None and not np.isfinite(s).all():
        notes.append(
            f"{int((~np.isfinite(s)).sum())} point(s) without a standard deviation are "
            "left out of the outlier ratio"
        )

    ci = {key: (math.nan, math.nan) for key in CRITERIA}
    summary = {"resamples": 0, "seed": seed, "failed": 0, "fell_back": 0, "models": {}}
    if n_bootstrap == 0:
        notes.append("no bootstrap requested: intervals are NaN")
    elif fit.model == "none":
        notes.append("bootstrap not run: no curve could be fitted to the full data")
    else:

        def assess(i):
            resample_fit, resample_criteria, _ = _assess(x[i], y[i], None if s is None else s[i])
            return (resample_fit.model,), resample_criteria

        samples, summary = _bootstrap(assess, len(x), (fit.model,), seed, n_bootstrap)
        ci, ci_notes = _intervals(samples, n_bootstrap)
        notes += ci_notes
        if summary["failed"] or summary["fell_back"]:
            notes.append(
                f"bootstrap: {summary['failed']} of {n_bootstrap} resamples failed, "
                f"{summary['fell_back']} fell back from {fit.model} "
                f"(models {summary['models']})"
            )
    if s is None:
        ci["outlier_ratio"] = None
    return {
        **criteria,
        "fit": fit,
        "ci": ci,
        "bootstrap": summary,
        "n": len(x),
        "dropped": dropped,
        "notes": notes,
    }


def compare_correlations(
    x1: ArrayLike, x2: ArrayLike, y: ArrayLike, seed: int | None = 0, n_bootstrap: int = 1000
) -> dict:
    """Whether two metrics' PLCCs with the same scores differ (Williams' t, Steiger 1980).

    Each metric is fitted to the scores as in :func:`evaluate`; r1 = PLCC(Q1(x1), y),
    r2 = PLCC(Q2(x2), y) and r12 = PLCC(Q1(x1), Q2(x2)). The correlations share the scores, so
    they are dependent; Steiger (1980, eq. 7) recommends Williams' t,

        t = (r1 − r2) sqrt( (n − 1)(1 + r12) / (2 (n − 1)/(n − 3) |R| + r̄² (1 − r12)³) ),

    |R| = 1 − r1² − r2² − r12² + 2 r1 r2 r12, r̄ = (r1 + r2)/2, with n − 3 degrees of freedom
    (two-sided p-value). The PLCC after fitting is used rather than the SROCC because it is the
    criterion the fit exists for and needs no orientation of decreasing metrics; the test treats
    the fitted curves as fixed, which the paired bootstrap of r1 − r2 (both curves refitted on the
    same resampled images) does not.

    Parameters
    ----------
    x1, x2 : array_like, shape (n,)
        The two metrics' values per image.
    y : array_like, shape (n,)
        Subjective scores. Images with a non-finite value in any of the three are dropped.
    seed : int or None
        Seed of the bootstrap's generator.
    n_bootstrap : int
        Bootstrap resamples; 0 skips the interval.

    Returns
    -------
    dict
        ``criterion`` ("plcc"), ``test`` ("williams_t"), ``r1``, ``r2``, ``r12``,
        ``difference`` (r1 − r2), ``statistic``, ``df``, ``p_value``, ``ci`` (95 % percentile
        interval of the difference), ``bootstrap`` (as in :func:`evaluate`), ``fit1``, ``fit2``,
        ``n``, ``dropped``, ``notes``. Undefined values are NaN with a note.
    """
    if n_bootstrap < 0:
        raise ValueError(f"n_bootstrap must be non-negative, got {n_bootstrap}")
    (a, b, scores), _, dropped, notes = _clean(
        [x1, x2, y], None, ("first metric value", "second metric value", "score")
    )
    n = len(scores)
    fit1, fit2, r1, r2, r12 = _paired(a, b, scores)
    difference = r1 - r2
    statistic, p_value = _williams(r1, r2, r12, n, notes)

    ci = (math.nan, math.nan)
    summary = {"resamples": 0, "seed": seed, "failed": 0, "fell_back": 0, "models": {}}
    if n_bootstrap == 0:
        notes.append("no bootstrap requested: the interval is NaN")
    elif not math.isfinite(difference):
        notes.append("bootstrap not run: the difference is undefined on the full data")
    else:

        def difference_of(i):
            first, second, c1, c2, _ = _paired(a[i], b[i], scores[i])
            return (first.model, second.model), {"difference": c1 - c2}

        samples, summary = _bootstrap(difference_of, n, (fit1.model, fit2.model), seed, n_bootstrap)
        intervals, ci_notes = _intervals(samples, n_bootstrap)
        ci = intervals["difference"]
        notes += ci_notes
        if summary["failed"] or summary["fell_back"]:
            notes.append(
                f"bootstrap: {summary['failed']} of {n_bootstrap} resamples failed, "
                f"{summary['fell_back']} fell back from the full data's models"
            )
    return {
        "criterion": "plcc",
        "test": "williams_t",
        "r1": r1,
        "r2": r2,
        "r12": r12,
        "difference": difference,
        "statistic": statistic,
        "df": n - 3,
        "p_value": p_value,
        "ci": ci,
        "bootstrap": summary,
        "fit1": fit1,
        "fit2": fit2,
        "n": n,
        "dropped": dropped,
        "notes": notes,
    }


def criteria_table(results: Mapping[str, dict]) -> pd.DataFrame:
    """The criteria in the layout of table B.1: rows criteria, columns metrics.

    Parameters
    ----------
    results : mapping of str to dict
        Metric name → the result of :func:`evaluate`, in column order.

    Returns
    -------
    pandas.DataFrame
        Float values; index ``PLCC, SROCC, KROCC, RMSE, OR``. An outlier ratio without standard
        deviations is NaN. SROCC and KROCC keep their sign (negative for a metric that falls as
        DMOS rises); PLCC is that of the fitted curve and so normally positive.
    """
    values = {
        name: [_as_float(result[key]) for key in CRITERIA] for name, result in results.items()
    }
    return pd.DataFrame(values, index=list(CRITERIA.values()), columns=list(results), dtype=float)


def criteria_intervals(results: Mapping[str, dict]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Lower and upper ends of the 95 % bootstrap intervals, shaped as :func:`criteria_table`."""
    ends = [
        {
            name: [_as_float((result["ci"][key] or (None, None))[end]) for key in CRITERIA]
            for name, result in results.items()
        }
        for end in (0, 1)
    ]
    return tuple(
        pd.DataFrame(frame, index=list(CRITERIA.values()), columns=list(results), dtype=float)
        for frame in ends
    )


def format_criteria_table(results: Mapping[str, dict], decimals: int = 3) -> pd.DataFrame:
    """Table B.1 as text: cells ``"0.912 [0.880, 0.940]"``.

    An undefined value prints as "—"; a value without an interval prints alone.
    """
    values = criteria_table(results)
    low, high = criteria_intervals(results)

    def cell(value, lo, hi):
        if not math.isfinite(value):
            return MISSING
        text = f"{value:.{decimals}f}"
        if math.isfinite(lo) and math.isfinite(hi):
            text += f" [{lo:.{decimals}f}, {hi:.{decimals}f}]"
        return text

    rows, columns = values.shape
    return pd.DataFrame(
        [
            [cell(values.iat[i, j], low.iat[i, j], high.iat[i, j]) for j in range(columns)]
            for i in range(rows)
        ],
        index=values.index,
        columns=values.columns,
    )


def _as_float(value) -> float:
    return math.nan if value is None else float(value)


def _clean(
    columns: list[ArrayLike], score_std: ArrayLike | None, names: tuple[str, ...]
) -> tuple[list[np.ndarray], np.ndarray | None, int, list[str]]:
    """Float columns with the rows holding a non-finite value dropped, the std aligned."""
    arrays = [np.asarray(column, dtype=float) for column in columns]
    std = None if score_std is None else np.asarray(score_std, dtype=float)
    given = arrays + ([] if std is None else [std])
    if any(array.ndim != 1 or array.shape != arrays[0].shape for array in given):
        raise ValueError(
            "inputs must be one-dimensional and of equal length, got shapes "
            + ", ".join(str(array.shape) for array in given)
        )
    if std is not None and (std < 0).any():
        raise ValueError("standard deviations must be non-negative")
    notes = []
    keep = np.ones(arrays[0].shape, dtype=bool)
    for name, array in zip(names, arrays):
        bad = ~np.isfinite(array)
        if bad.any():
            notes.append(f"dropped {int(bad.sum())} point(s) with a non-finite {name}")
        keep &= ~bad
    dropped = int((~keep).sum())
    return ([array[keep] for array in arrays], None if std is None else std[keep], dropped, notes)


def _assess(x: np.ndarray, y: np.ndarray, s: np.ndarray | None) -> tuple[Fit, dict, list[str]]:
    """Fit and criteria of one set of points, with notes on anything undefined."""
    notes = []
    n = len(x)
    constant_x = n > 0 and np.ptp(x) == 0
    constant_y = n > 0 and np.ptp(y) == 0
    if n < MIN_POINTS:
        notes.append(
            f"only {n} usable point(s): at least {MIN_POINTS} are needed, criteria are NaN"
        )
    elif constant_x:
        notes.append(
            f"metric is constant (all {x[0]:g}): correlations and the fit are undefined, "
            "criteria are NaN"
        )
    elif constant_y:
        notes.append(
            f"scores are constant (all {y[0]:g}): correlations are undefined; the fit is "
            "the horizontal line through them"
        )
    fit = _fit_chain(x, y)
    notes += _fallback_notes(fit)
    if fit.model.startswith("logistic") and n <= len(fit.params):
        notes.append(
            f"{fit.model} has as many parameters as points: it interpolates, so PLCC and "
            "RMSE say nothing about prediction"
        )
    q = predict(fit, x)

    nan = math.nan
    usable = fit.model != "none"
    residual = np.abs(y - q)
    criteria = {
        "plcc": _pearson(q, y) if usable else nan,
        "srocc": nan,
        "krocc": nan,
        "rmse": float(np.sqrt(np.mean(residual**2))) if usable else nan,
        "outlier_ratio": None,
    }
    if usable and not constant_y and np.ptp(q) == 0:
        notes.append("the fitted curve is constant over the data: PLCC is undefined")
    if n >= MIN_POINTS and not constant_x and not constant_y:
        criteria["srocc"] = float(stats.spearmanr(x, y).statistic)
        criteria["krocc"] = float(stats.kendalltau(x, y).statistic)
    if s is not None:
        known = np.isfinite(s)
        if not usable:
            criteria["outlier_ratio"] = nan
        elif not known.any():
            criteria["outlier_ratio"] = nan
            notes.append("no point has a standard deviation: the outlier ratio is NaN")
        else:
            criteria["outlier_ratio"] = float(np.mean(residual[known] > 2 * s[known]))
    return fit, criteria, notes


def _fit_chain(x: np.ndarray, y: np.ndarray) -> Fit:
    """The first model of the chain that fits, with every attempt up to it."""
    n = len(x)
    distinct = np.unique(x).size
    if n < MIN_POINTS or distinct < 2:
        reason = f"fewer than {MIN_POINTS} points" if n < MIN_POINTS else "metric is constant"
        return Fit("none", (), tuple(Attempt(model, "skipped", reason) for model in CHAIN), n)

    attempts = []
    line = _fit_line(x, y)
    line_sse = float(np.sum((y - predict(line, x)) ** 2))
    constant_scores = np.ptp(y) == 0
    for model in ("logistic5", "logistic4"):
        size = len(PARAMETER_NAMES[model])
        if constant_scores:
            attempts.append(Attempt(model, "skipped", "scores are constant"))
        elif distinct < size:
            attempts.append(
                Attempt(model, "skipped", f"needs {size} distinct metric values, got {distinct}")
            )
        else:
            params, attempt = _fit_logistic(model, x, y, line_sse)
            attempts.append(attempt)
            if params is not None:
                return Fit(model, params, tuple(attempts), n)
    attempts.append(Attempt("linear", "ok", "closed-form least squares"))
    return Fit("linear", line.params, tuple(attempts), n)


def _fallback_notes(fit: Fit) -> list[str]:
    if fit.model in ("none", "logistic5"):
        return []
    reasons = "; ".join(f"{a.model} {a.status}: {a.message}" for a in fit.attempts[:-1])
    return [f"fell back to {fit.model} ({reasons})"]


def _fit_line(x: np.ndarray, y: np.ndarray) -> Fit:
    # centred sums: polyfit-like accuracy for metrics around 1e4 with a small spread
    dx = x - x.mean()
    slope = float(np.sum(dx * (y - y.mean())) / np.sum(dx * dx))
    return Fit("linear", (slope, float(y.mean() - slope * x.mean())), (), len(x))


def _fit_logistic(
    model: str, x: np.ndarray, y: np.ndarray, line_sse: float
) -> tuple[tuple[float, ...] | None, Attempt]:
    """Bounded least squares of a logistic on standardised data; params in original units."""
    mx, sx, my, sy = x.mean(), x.std(), y.mean(), y.std()
    u, v = (x - mx) / sx, (y - my) / sy
    span_u, span_v = np.ptp(u), np.ptp(v)
    rho = stats.spearmanr(x, y).statistic
    sign = -1.0 if rho < 0 else 1.0
    with_slope = model == "logistic5"

    # the data-driven start and its variants (STARTS); in standardised units β2 = 1/std(x) is 1,
    # β3 = mean x and β5 = mean y are 0
    starts = [
        [factor * sign * span_v, steepness, 0.0] + ([0.0] if with_slope else []) + [0.0]
        for factor, steepness in STARTS
    ]
    amplitude = AMPLITUDE_SPANS * span_v
    slope = AMPLITUDE_SPANS * span_v / span_u
    lower = [-amplitude, 0.0, u.min() - MIDPOINT_MARGIN * span_u]
    upper = [amplitude, MAX_STEEPNESS, u.max() + MIDPOINT_MARGIN * span_u]
    if with_slope:
        lower.append(-slope)
        upper.append(slope)
    lower.append(-OFFSET_SPANS * span_v)
    upper.append(OFFSET_SPANS * span_v)

    def residuals(a):
        g = special.expit(a[1] * (u - a[2]))
        return a[0] * (g - 0.5) + (a[3] * u if with_slope else 0.0) + a[-1] - v

    def jacobian(a):
        g = special.expit(a[1] * (u - a[2]))
        dg = a[0] * g * (1.0 - g)
        columns = [g - 0.5, dg * (u - a[2]), -dg * a[1]] + ([u] if with_slope else [])
        return np.column_stack(columns + [np.ones_like(u)])

    result, failure = _best_of_starts(residuals, jacobian, starts, (lower, upper))
    if result is None:
        return None, Attempt(model, "failed", failure)
    sse = 2.0 * result.cost * sy * sy
    # the absolute term lets a 5PL match an exact line (line_sse = 0) to rounding
    if with_slope and sse > line_sse * (1.0 + NESTED_TOLERANCE) + NESTED_TOLERANCE * sy * sy:
        return None, Attempt(
            model,
            "failed",
            "converged to a local minimum with a larger residual "
            f"than the straight line ({result.message})",
        )
    a = result.x
    params = [sy * a[0], a[1] / sx, mx + sx * a[2]]
    if with_slope:
        params += [sy * a[3] / sx, my + sy * (a[4] - a[3] * mx / sx)]
    else:
        params += [my + sy * a[3]]
    at_bound = [name for name, active in zip(PARAMETER_NAMES[model], result.active_mask) if active]
    message = result.message + (f" ({', '.join(at_bound)} at a bound)" if at_bound else "")
    return tuple(float(p) for p in params), Attempt(model, "ok", message)


def _best_of_starts(residuals, jacobian, starts: list[list[float]], bounds: tuple) -> tuple:
    """The converged ``least_squares`` run of lowest cost over ``starts`` (the earliest on a tie).

    Returns
    -------
    result : scipy.optimize.OptimizeResult or None
        None when no start converged.
    failure : str
        Why the first start failed, when none converged.
    """
    best, failures = None, []
    for start in starts:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                result = optimize.least_squares(
                    residuals,
                    start,
                    jac=jacobian,
                    bounds=bounds,
                    method="trf",
                    ftol=TOLERANCE,
                    xtol=TOLERANCE,
                    max_nfev=EVALUATIONS_PER_PARAMETER * len(start),
                )
            except (ValueError, np.linalg.LinAlgError) as error:
                failures.append(f"least_squares raised: {error}")
                continue
        if result.status <= 0 or not np.isfinite(result.x).all() or not np.isfinite(result.cost):
            failures.append(f"did not converge: {result.message}")
        elif best is None or result.cost < best.cost:
            best = result
    return best, (failures[0] if best is None else "")


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's r, NaN when either side is constant (instead of scipy's warning)."""
    da, db = a - a.mean(), b - b.mean()
    denominator = math.sqrt(float(np.sum(da * da)) * float(np.sum(db * db)))
    if denominator == 0 or not math.isfinite(denominator):
        return math.nan
    return float(np.clip(np.sum(da * db) / denominator, -1.0, 1.0))


def _paired(a: np.ndarray, b: np.ndarray, y: np.ndarray) -> tuple[Fit, Fit, float, float, float]:
    fit1, fit2 = _fit_chain(a, y), _fit_chain(b, y)
    if "none" in (fit1.model, fit2.model):
        return fit1, fit2, math.nan, math.nan, math.nan
    q1, q2 = predict(fit1, a), predict(fit2, b)
    return fit1, fit2, _pearson(q1, y), _pearson(q2, y), _pearson(q1, q2)


def _williams(r1: float, r2: float, r12: float, n: int, notes: list[str]) -> tuple[float, float]:
    """Williams' t and its two-sided p-value (Steiger 1980, eq. 7), NaN with a note if undefined."""
    if n < 4:
        notes.append(f"Williams' t needs at least 4 points, got {n}")
        return math.nan, math.nan
    if not all(map(math.isfinite, (r1, r2, r12))):
        notes.append(
            "a correlation is undefined (constant metric, scores or fitted curve): no test"
        )
        return math.nan, math.nan
    if r1 == r2:
        # identical correlations (e.g. the same metric twice): 0/0 in the formula when r12 = 1
        return 0.0, 1.0
    determinant = max(0.0, 1 - r1**2 - r2**2 - r12**2 + 2 * r1 * r2 * r12)
    mean_r = (r1 + r2) / 2
    denominator = 2 * (n - 1) / (n - 3) * determinant + mean_r**2 * (1 - r12) ** 3
    if denominator <= 0:
        notes.append("Williams' t is undefined: the correlation matrix is singular")
        return math.nan, math.nan
    t = (r1 - r2) * math.sqrt((n - 1) * (1 + r12) / denominator)
    return float(t), float(2 * stats.t.sf(abs(t), n - 3))


def _bootstrap(
    assess, n: int, references: tuple[str, ...], seed: int | None, n_bootstrap: int
) -> tuple[dict, dict]:
    """Criteria over resamples of the n images drawn with replacement.

    ``assess(indices) -> (models, criteria)``; a resample fails when a model is "none" or a
    criterion is NaN, and falls back when its models are not ``references`` (the full data's).
    """
    rng = np.random.default_rng(seed)
    samples: dict[str, list[float]] = {}
    models: Counter = Counter()
    failed = fell_back = 0
    for indices in rng.integers(0, n, size=(n_bootstrap, n)):
        used, criteria = assess(indices)
        models["+".join(used)] += 1
        values = {key: float(value) for key, value in criteria.items() if value is not None}
        if "none" in used or not all(map(math.isfinite, values.values())):
            failed += 1
        elif used != references:
            fell_back += 1
        for key, value in values.items():
            samples.setdefault(key, []).append(value)
    summary = {
        "resamples": n_bootstrap,
        "seed": seed,
        "failed": failed,
        "fell_back": fell_back,
        "models": dict(models),
    }
    return {key: np.asarray(values) for key, values in samples.items()}, summary


def _intervals(samples: dict[str, np.ndarray], n_bootstrap: int) -> tuple[dict, list[str]]:
    """Percentile intervals; (nan, nan) when fewer than half the resamples give a value."""
    tail = 100 * (1 - CONFIDENCE) / 2
    intervals, notes = {}, []
    for key, values in samples.items():
        finite = values[np.isfinite(values)]
        if len(finite) < n_bootstrap / 2:
            intervals[key] = (math.nan, math.nan)
            # an interval from the few resamples that happen to be defined would be biased
            notes.append(
                f"no interval for {key}: only {len(finite)} of {n_bootstrap} resamples give a value"
            )
        else:
            low, high = np.percentile(finite, [tail, 100 - tail])
            intervals[key] = (float(low), float(high))
    return intervals, notes
