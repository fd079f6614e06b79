"""The concealed-weapon detection tables of thesis ch. 4, from a run's stored scores.

* Table 4.2 — cluster-number sweep: rows K, columns the mean detection ``accuracy`` and
  ``reliability`` over the samples, with FCM clustering.
* Table 4.3 — clustering schemes (``fcm``, ``kmeans``, ``gmm``) at one K.

The scores are those of the ``detection_accuracy`` and ``detection_reliability`` metrics of the
algorithm ``cwd_detection`` (the detection as a 0/1 image, scored against the sample's
ground-truth ``meta["target_mask"]``). :func:`detection_tables` is the one rule that turns them
into the tables: :func:`fusebench.studies.cwd.detection_study` returns it, and reports render it
for every run that holds such scores (they compute no detection themselves).

The rule:

* A configuration's row is the mean over the samples, each with equal weight, of its scores;
  a score that failed or is missing makes the cell missing (NaN), never an average over fewer
  samples.
* The configurations are told apart by ``clusters`` (K) and ``clustering`` alone; their other
  parameters (``weapon``, ``m``, ``threshold_membership``, ``seed``, …) must be one setting.
* Table 4.2 holds every FCM configuration (or the K asked for); table 4.3 every clustering at the
  schemes' K: the K of the run's k-means and GMM configurations when they share one, else the
  sweep's best K (the largest accuracy + reliability, the smaller K on ties).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..errors import InputError, ParameterError
from ..registry import ALGORITHMS

DETECTION_ALGORITHM = "cwd_detection"
SCORE_COLUMNS = ["accuracy", "reliability"]
# table column → the metric whose scores fill it
DETECTION_METRICS = {"accuracy": "detection_accuracy", "reliability": "detection_reliability"}
TABLE_PARAMS = ("clusters", "clustering")  # what tells the rows apart
SCHEME_ORDER = ("fcm", "kmeans", "gmm")


def detection_configs(algorithms: Iterable[Mapping[str, Any]]) -> dict[str, tuple[int, str]]:
    """Label → (K, clustering) of the ``cwd_detection`` configurations among ``algorithms``.

    Parameters
    ----------
    algorithms : iterable of mapping
        Configurations as a run's ``suite.json`` records them: ``label``, ``name`` and the
        non-default ``params``.

    Returns
    -------
    dict
        In the order given; empty when there is no ``cwd_detection`` configuration.

    Raises
    ------
    InputError
        The configurations differ in another parameter than ``clusters`` and ``clustering``.
    """
    defaults = ALGORITHMS.get(DETECTION_ALGORITHM).defaults
    configs: dict[str, tuple[int, str]] = {}
    settings: dict[str, dict[str, Any]] = {}
    for record in algorithms:
        if record.get("name") != DETECTION_ALGORITHM:
            continue
        params = {**defaults, **dict(record.get("params") or {})}
        configs[str(record["label"])] = (int(params["clusters"]), str(params["clustering"]))
        others = {k: v for k, v in params.items() if k not in TABLE_PARAMS}
        settings.setdefault(json.dumps(others, sort_keys=True, default=str), others)
    if len(settings) > 1:
        first, *rest = settings.values()
        differ = sorted({k for other in rest for k in first if other.get(k) != first[k]})
        raise InputError(
            f"the {DETECTION_ALGORITHM} configurations differ in {', '.join(differ)}, not only "
            f"in {' and '.join(TABLE_PARAMS)}: the detection tables need one setting of the others"
        )
    return configs


def mean_scores(results: pd.DataFrame, configs: Mapping[str, tuple[int, str]]) -> pd.DataFrame:
    """Each configuration's mean accuracy and reliability over the samples.

    Parameters
    ----------
    results : pandas.DataFrame
        A run's results (:meth:`fusebench.bench.ResultStore.results`) of one dataset: columns
        ``dataset``, ``sample``, ``algorithm`` (the label), ``metric``, ``value``, ``status``.
    configs : mapping
        Label → (K, clustering), from :func:`detection_configs`.

    Returns
    -------
    pandas.DataFrame
        Index (``K``, ``clustering``), columns :data:`SCORE_COLUMNS`, one row per configuration
        with scores, in run order; NaN where a score failed or is missing.

    Raises
    ------
    InputError
        The results hold several datasets (the tables are per dataset).
    """
    if results["dataset"].nunique() > 1:
        raise InputError("the detection tables are per dataset: give one dataset's results")
    metrics = list(DETECTION_METRICS.values())
    rows = results[results["algorithm"].isin(list(configs)) & results["metric"].isin(metrics)]
    values = rows["value"].where(rows["status"] == "ok")
    cells: dict[tuple[int, str], dict[str, float]] = {}
    for (label, metric), scores in values.groupby([rows["algorithm"], rows["metric"]], sort=False):
        column = next(name for name, used in DETECTION_METRICS.items() if used == metric)
        scores = scores.to_numpy(dtype=np.float64)
        mean = float(np.mean(scores)) if np.isfinite(scores).all() else np.nan
        cells.setdefault(configs[label], dict.fromkeys(SCORE_COLUMNS, np.nan))[column] = mean
    index = pd.MultiIndex.from_tuples(list(cells), names=["K", "clustering"])
    return pd.DataFrame(list(cells.values()), index=index, columns=SCORE_COLUMNS)


def best_clusters(sweep: pd.DataFrame) -> int:
    """The sweep's K of the largest accuracy + reliability (the smaller K on ties).

    Raises
    ------
    InputError
        No K of the sweep has both scores.
    """
    total = (sweep["accuracy"] + sweep["reliability"]).dropna()
    if total.empty:
        raise InputError("no K of the FCM sweep has scores to choose the best K from")
    return int(min(total.index[total == total.max()]))


def detection_tables(
    results: pd.DataFrame,
    algorithms: Iterable[Mapping[str, Any]],
    *,
    clusters: Sequence[int] | None = None,
    schemes: Sequence[str] | None = None,
    scheme_clusters: int | str | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Thesis tables 4.2 (cluster-number sweep, FCM) and 4.3 (clustering schemes) of stored scores.

    Parameters
    ----------
    results : pandas.DataFrame
        A run's results of one dataset (:meth:`fusebench.bench.ResultStore.results`).
    algorithms : iterable of mapping
        The run's algorithm configurations as ``suite.json`` records them (``label``, ``name``,
        ``params``).
    clusters : sequence of int, optional
        The K of table 4.2, in this order; default every FCM configuration's, ascending.
    schemes : sequence of str, optional
        The clusterings of table 4.3, in this order; default those the run holds at its K.
    scheme_clusters : int or "best", optional
        K of table 4.3: a number, ``"best"`` for the sweep's best K (:func:`best_clusters`), or
        None (default) for the K of the run's k-means and GMM configurations when they share
        one, else the best.

    Returns
    -------
    sweep, schemes_table : pandas.DataFrame
        ``sweep``: index ``K``, columns :data:`SCORE_COLUMNS`. ``schemes_table``: index
        ``scheme``, same columns; ``schemes_table.attrs["K"]`` holds the K used.

    Raises
    ------
    InputError
        No ``cwd_detection`` scores, configurations that differ in more than K and clustering,
        or a row asked for that the run does not hold.
    ParameterError
        ``scheme_clusters`` is neither an integer nor ``"best"``.
    """
    means = mean_scores(results, detection_configs(algorithms))
    if means.empty:
        raise InputError(
            f"the results hold no {' or '.join(DETECTION_METRICS.values())} scores of "
            f"{DETECTION_ALGORITHM}"
        )
    fcm = means.xs("fcm", level="clustering") if "fcm" in means.index.unique(1) else means.iloc[:0]
    ks = sorted(fcm.index) if clusters is None else [int(k) for k in clusters]
    sweep = pd.DataFrame(
        [_row(means, k, "fcm") for k in ks], index=pd.Index(ks, name="K"), columns=SCORE_COLUMNS
    )
    k_used = _scheme_clusters(means, sweep, scheme_clusters)
    held = means.xs(k_used, level="K").index if k_used in means.index.unique(0) else []
    names = [s for s in SCHEME_ORDER if s in held] if schemes is None else list(schemes)
    table = pd.DataFrame(
        [_row(means, k_used, scheme) for scheme in names],
        index=pd.Index(names, name="scheme"),
        columns=SCORE_COLUMNS,
    )
    table.attrs["K"] = k_used
    return sweep, table


def _row(means: pd.DataFrame, clusters: int, clustering: str) -> list[float]:
    if (clusters, clustering) not in means.index:
        raise InputError(
            f"the results hold no {DETECTION_ALGORITHM} scores of {clustering} at K = {clusters}"
        )
    return [float(v) for v in means.loc[(clusters, clustering), SCORE_COLUMNS]]


def _scheme_clusters(means: pd.DataFrame, sweep: pd.DataFrame, scheme_clusters: Any) -> int:
    """The K of table 4.3 (see :func:`detection_tables`)."""
    if scheme_clusters is None:
        others = {k for k, clustering in means.index if clustering != "fcm"}
        return others.pop() if len(others) == 1 else best_clusters(sweep)
    if scheme_clusters == "best":
        return best_clusters(sweep)
    if isinstance(scheme_clusters, (int, np.integer)) and not isinstance(scheme_clusters, bool):
        return int(scheme_clusters)
    raise ParameterError(f"scheme_clusters must be an integer or 'best', not {scheme_clusters!r}")
