"""Summary statistics of one dataset's results (docs/reports.md).

Mean ± std per (metric, algorithm), mean ranks, win counts, the Friedman test with the Nemenyi
critical difference and the groups of algorithms it does not tell apart (:func:`cd_groups`, drawn
by the critical-difference diagram), each metric's spread across algorithms (the thesis'
"discrimination") and the agreement between the algorithm rankings the metrics induce.

Metrics are labelled and oriented as in :mod:`.tables` (``metric_label``, ``metric_direction``);
algorithms and metrics keep their order of first appearance in the results.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy import stats

from ..errors import InputError, ParameterError
from .tables import (
    MetricRecords,
    badness,
    best_marks,
    block_ranks,
    label_metrics,
    mean_ranks,
    mean_table,
)


@dataclass(frozen=True)
class Friedman:
    """A Friedman test and the Nemenyi critical difference for its mean ranks.

    Attributes
    ----------
    statistic : float
        Friedman chi-square, corrected for ties (NaN when every block is all ties).
    p_value : float
        Upper tail of chi-square with ``treatments - 1`` degrees of freedom.
    blocks : int
        N, the number of complete blocks used.
    treatments : int
        k, the number of algorithms.
    critical_difference : float
        Nemenyi CD at ``alpha``: two mean ranks further apart than this differ significantly.
    alpha : float
        Significance level of ``critical_difference``.
    """

    statistic: float
    p_value: float
    blocks: int
    treatments: int
    critical_difference: float
    alpha: float = 0.05


@dataclass(frozen=True)
class Summary:
    """The summary statistics of one dataset.

    Tables are indexed by metric label (``name`` or ``name:variant``) and have one column per
    algorithm label, both in order of first appearance. Only values with status "ok" count.

    Attributes
    ----------
    dataset : str
        Dataset label.
    samples : int
        Number of samples in the results.
    mean : pandas.DataFrame
        Mean over samples, as :func:`.tables.mean_table`: NaN when any sample's value is
        missing (failed or pending).
    std : pandas.DataFrame
        Sample standard deviation over samples (ddof=1), NaN under the same rule as ``mean``,
        with a single sample, or when a value is infinite.
    ranks : pandas.DataFrame
        Mean rank over the samples where the algorithm has a value (1 = best, ties averaged,
        direction-aware, ``inf`` an extreme value).
    mean_ranks : pandas.Series
        Algorithm → mean rank over all (sample, metric) blocks, as :func:`.tables.mean_ranks`.
    wins : pandas.DataFrame
        Number of samples where the algorithm has the best value (each tied best wins).
    total_wins : pandas.Series
        Algorithm → wins summed over metrics.
    friedman : Friedman or None
        Over the complete (sample, metric) blocks; None with fewer than 2 algorithms or 2
        complete blocks.
    friedman_per_metric : dict of str to Friedman or None
        Metric label → Friedman over the complete sample blocks of that metric.
    spread : pandas.Series
        Metric label → population standard deviation (ddof=0) of the metric's row of ``mean``:
        the compared algorithms are the whole set, not a sample of one. NaN when a mean in the
        row is NaN or infinite. In the metric's own units, so not comparable across metrics.
    agreement : pandas.DataFrame
        Metric label × metric label: Kendall's tau-b between the metrics' rows of ``mean``,
        each oriented so that larger is better (1 = same order of algorithms, -1 = reversed).
        Algorithms with a NaN mean in either row are left out of that pair; NaN where
        undefined (a constant row, or fewer than 2 algorithms left).
    """

    dataset: str
    samples: int
    mean: pd.DataFrame
    std: pd.DataFrame
    ranks: pd.DataFrame
    mean_ranks: pd.Series
    wins: pd.DataFrame
    total_wins: pd.Series
    friedman: Friedman | None
    friedman_per_metric: dict[str, Friedman | None]
    spread: pd.Series
    agreement: pd.DataFrame


def nemenyi_critical_difference(treatments: int, blocks: int, alpha: float = 0.05) -> float:
    """Nemenyi critical difference of mean ranks (Demšar 2006, eq. 5).

    ``CD = q_alpha * sqrt(k (k + 1) / (6 N))`` with ``q_alpha`` the studentized range quantile
    ``q(1 - alpha; k, inf) / sqrt(2)``.

    Parameters
    ----------
    treatments : int
        k, the number of algorithms compared (at least 2).
    blocks : int
        N, the number of blocks ranked (at least 1).
    alpha : float
        Significance level.
    """
    if treatments < 2 or blocks < 1:
        raise ValueError(f"need at least 2 treatments and 1 block, got {treatments} and {blocks}")
    q_alpha = _studentized_range_quantile(1 - alpha, treatments) / math.sqrt(2)
    return float(q_alpha * math.sqrt(treatments * (treatments + 1) / (6 * blocks)))


@functools.lru_cache(maxsize=64)
def _studentized_range_quantile(level: float, treatments: int) -> float:
    """The studentized range quantile ``q(level; treatments, inf)``.

    Kept: scipy integrates anew for each call (about 20 ms), and a report asks for the same
    ``treatments`` once per test of a dataset.
    """
    return float(stats.studentized_range.ppf(level, treatments, np.inf))


def friedman_test(values: ArrayLike, alpha: float = 0.05) -> Friedman | None:
    """Friedman test of a blocks × treatments matrix, lower values ranked better.

    Incomplete blocks (rows holding a NaN, e.g. from a failed run) are left out: the test
    needs every treatment ranked in every block. ``inf`` is an ordinary extreme value.

    The statistic is corrected for ties, in the form
    ``(k - 1) * sum_j (R_j - N (k + 1) / 2)**2 / sum_ij (r_ij - (k + 1) / 2)**2``
    (r_ij ranks within blocks, R_j their column sums), which equals
    :func:`scipy.stats.friedmanchisquare`; that function is not called because it refuses
    two treatments.

    Parameters
    ----------
    values : array_like, shape (blocks, treatments)
        One row per block; only the order within a row matters, so reversing the direction
        of every row gives the same test.
    alpha : float
        Significance level of the critical difference.

    Returns
    -------
    Friedman or None
        None with fewer than 2 treatments or fewer than 2 complete blocks.
    """
    matrix = np.asarray(values, dtype=float)
    matrix = matrix[~np.isnan(matrix).any(axis=1)]
    blocks, treatments = matrix.shape
    if treatments < 2 or blocks < 2:
        return None
    ranks = stats.rankdata(matrix, axis=1)
    middle = (treatments + 1) / 2
    between = ((ranks.sum(axis=0) - blocks * middle) ** 2).sum()
    within = ((ranks - middle) ** 2).sum()  # zero only when every block is all ties
    statistic = (treatments - 1) * between / within if within > 0 else math.nan
    return Friedman(
        statistic=float(statistic),
        p_value=float(stats.chi2.sf(statistic, treatments - 1)),
        blocks=blocks,
        treatments=treatments,
        critical_difference=nemenyi_critical_difference(treatments, blocks, alpha),
        alpha=alpha,
    )


def summarise(
    results: pd.DataFrame, alpha: float = 0.05, metrics: MetricRecords | None = None
) -> Summary:
    """The :class:`Summary` of one dataset's results.

    Parameters
    ----------
    results : pandas.DataFrame
        Rows of one dataset, columns as ``results.csv`` (dataset, sample, algorithm, metric,
        variant, value, status, ...).
    alpha : float
        Significance level of the Nemenyi critical differences.
    metrics : mapping, optional
        The run's own records of its metrics (labels, directions; see
        :func:`~fusebench.reports.tables.label_metrics`).

    Notes
    -----
    Only values with status "ok" are used. The overall Friedman test treats every
    (sample, metric) pair as a block, like the mean ranks; those blocks are not independent
    (metrics of one sample are correlated), so its p-value is indicative.

    Examples
    --------
    Any tidy results of one dataset will do (docs/reports.md, "Tables and statistics of any
    tidy results"):

    >>> results = pd.DataFrame(
    ...     {
    ...         "dataset": "mine",
    ...         "sample": ["s1", "s1", "s2", "s2"],
    ...         "algorithm": ["average", "laplacian"] * 2,
    ...         "metric": "ssim",
    ...         "variant": "default",
    ...         "value": [0.71, 0.93, 0.80, 0.90],
    ...         "status": "ok",
    ...     }
    ... )
    >>> summary = summarise(results)
    >>> summary.mean.round(3)
    algorithm  average  laplacian
    metric
    ssim         0.755      0.915
    >>> summary.wins.loc["ssim"].to_dict(), summary.samples
    ({'average': 0, 'laplacian': 2}, 2)
    """
    datasets = pd.unique(results["dataset"])
    if len(datasets) != 1:
        raise ValueError(f"summarise takes the results of one dataset, got {len(datasets)}")
    rows, directions = _labelled(results, metrics)
    algorithms = pd.unique(rows["algorithm"])
    means = mean_table(rows)
    metrics = means.index

    # an infinite value has no finite spread: masking it makes the cell NaN without inf - inf
    finite = rows["value"].where(np.isfinite(rows["value"]))
    std = (
        finite.groupby([rows["metric"], rows["algorithm"]], sort=False)
        .agg(lambda values: values.std(ddof=1, skipna=False))
        .unstack("algorithm")
        .reindex(index=metrics, columns=algorithms)
    )
    # a block is one sample and metric: the mean over a metric's blocks is its mean rank
    ranks = (
        block_ranks(rows, directions)
        .groupby([rows["metric"], rows["algorithm"]], sort=False)
        .mean()
        .unstack("algorithm")
        .reindex(index=metrics, columns=algorithms)
    )
    # best_marks on one sample's values marks its winners exactly as the tables mark the best
    wins = sum(
        best_marks(mean_table(group), directions)
        .reindex(index=metrics, columns=algorithms, fill_value=False)
        .astype(int)
        for _, group in rows.groupby("sample", sort=False)
    )

    turned = badness(rows["value"], rows["metric"].map(directions))
    block_badness = (
        turned.set_axis(pd.MultiIndex.from_frame(rows[["sample", "metric", "algorithm"]]))
        .unstack("algorithm")
        .reindex(columns=algorithms)
    )
    goodness = -badness(means, np.array([directions[label] for label in metrics])[:, None])

    return Summary(
        dataset=str(datasets[0]),
        samples=rows["sample"].nunique(),
        mean=means,
        std=std,
        ranks=ranks,
        mean_ranks=mean_ranks(rows, directions),
        wins=wins,
        total_wins=wins.sum(axis=0),
        friedman=friedman_test(block_badness, alpha),
        friedman_per_metric={
            label: friedman_test(block_badness.xs(label, level="metric"), alpha)
            for label in metrics
        },
        spread=means.where(np.isfinite(means)).std(axis=1, ddof=0, skipna=False),
        agreement=pd.DataFrame(kendall_tau_matrix(goodness), index=metrics, columns=metrics),
    )


def _labelled(
    results: pd.DataFrame, metrics: MetricRecords | None
) -> tuple[pd.DataFrame, dict[str, str]]:
    """Results with metric labels in the metric column and non-ok values NaN; label → direction."""
    rows, directions = label_metrics(results, metrics)
    return rows.assign(value=rows["value"].astype(float).where(rows["status"] == "ok")), directions


def kendall_tau_matrix(rows: ArrayLike) -> np.ndarray:
    """Kendall's tau-b between every two rows, over the columns where both are defined.

    As :func:`scipy.stats.kendalltau` on each pair of rows with their NaN columns left out, to
    the last bit (the same integer counts, the same division), in one pass over all pairs: for
    19 metrics scipy's 361 calls took most of a report's statistics.

    Parameters
    ----------
    rows : array_like
        m × k: a row per metric, a column per algorithm; NaN where undefined, ±inf allowed.

    Returns
    -------
    numpy.ndarray
        m × m; NaN where two rows share fewer than 2 defined columns, or where one of them is
        constant over those columns (no order).

    Examples
    --------
    >>> kendall_tau_matrix([[1.0, 2.0, 3.0], [3.0, 2.0, 1.0], [1.0, 1.0, np.nan]]).round(3)
    array([[ 1., -1., nan],
           [-1.,  1., nan],
           [nan, nan, nan]])
    """
    values = np.asarray(rows, dtype=float)
    defined = ~np.isnan(values)
    # order[a, i, j]: +1, 0 or -1 as row a has column i above, tied with or below column j, and
    # 0 where either is NaN (no comparison holds), so a product of two rows counts shared pairs
    x, y = values[:, :, None], values[:, None, :]
    order = (x > y).astype(np.int64) - (x < y)
    pair = defined[:, :, None] & defined[:, None, :]
    # every (i, j) pair appears twice, as (i, j) and (j, i), with the same products: halved
    concordant_minus_discordant = np.einsum("aij,bij->ab", order, order) // 2
    untied = np.einsum("aij,bij->ab", order * order, pair.astype(np.int64)) // 2
    shared = defined.astype(np.int64) @ defined.T.astype(np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = concordant_minus_discordant / np.sqrt(untied) / np.sqrt(untied.T)
    tau[(shared < 2) | (untied == 0) | (untied.T == 0)] = np.nan
    return np.clip(tau, -1.0, 1.0)


def cd_groups(mean_ranks: pd.Series, critical_difference: float) -> list[tuple[str, ...]]:
    """The groups of algorithms a critical-difference diagram joins with a line.

    A group is a run of algorithms consecutive in rank order whose mean ranks differ by less than
    ``critical_difference`` (largest minus smallest). Only maximal runs are returned — none lies
    inside another — and only runs of at least two algorithms: an algorithm significantly
    different from all others is in no group. Runs may overlap.

    Parameters
    ----------
    mean_ranks : pandas.Series
        Algorithm label → mean rank (1 = best).
    critical_difference : float
        Positive critical difference.

    Returns
    -------
    list of tuple of str
        The groups, each in rank order, ordered by their best member. Ties keep the input order.

    Raises
    ------
    InputError
        Empty or non-finite ranks.
    ParameterError
        A critical difference that is not a positive finite number.

    Examples
    --------
    >>> ranks = pd.Series({"A": 1.0, "B": 1.5, "C": 3.0, "D": 3.2})
    >>> cd_groups(ranks, 1.0)
    [('A', 'B'), ('C', 'D')]
    >>> cd_groups(ranks, 2.1)
    [('A', 'B', 'C'), ('B', 'C', 'D')]
    """
    ranks = sorted_ranks(mean_ranks)
    cd = checked_critical_difference(critical_difference)
    values = ranks.to_numpy()
    names = [str(name) for name in ranks.index]
    groups = []
    previous_end = 0
    for start, low in enumerate(values):
        end = start
        while end + 1 < len(values) and values[end + 1] - low < cd:
            end += 1
        # the last member of a run never moves left as the start moves right, so a run lies
        # inside an earlier one exactly when it ends no later than its predecessor
        if end > start and end > previous_end:
            groups.append(tuple(names[start : end + 1]))
        previous_end = end
    return groups


def sorted_ranks(mean_ranks: pd.Series) -> pd.Series:
    """The mean ranks as floats, best first (stable for ties); refuses empty or non-finite ones."""
    ranks = pd.Series(mean_ranks, dtype=float)
    if ranks.empty:
        raise InputError("no mean ranks given")
    if not np.isfinite(ranks.to_numpy()).all():
        bad = [str(name) for name, value in ranks.items() if not np.isfinite(value)]
        raise InputError(f"mean ranks must be finite; not so for {', '.join(bad)}")
    return ranks.sort_values(kind="stable")


def checked_critical_difference(critical_difference: float) -> float:
    """The critical difference as a float; refuses non-positive or non-finite values."""
    cd = float(critical_difference)
    if not (math.isfinite(cd) and cd > 0):
        raise ParameterError(f"critical difference must be a positive number, not {cd}")
    return cd
