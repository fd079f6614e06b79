"""Metrics against subjective scores (the thesis' appendix B), run through the bench runner.

:func:`subjective_study` scores a dataset whose samples carry subjective scores (``live``,
``subjective_csv``, ``graded_distortions``) through the benchmark runner — so a study is resumable
and reuses the run directory's store — pairs each image's metric value with its score and
evaluates every metric with :func:`fusebench.reports.subjective.evaluate` (the curve fits, the
correlations and their bootstrap intervals). :mod:`fusebench.reports.validation` renders the
:class:`Validation` it returns. (``validate_metrics`` is its former name; "validate" is what
``fusebench validate`` does to a suite.)
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..api import is_applicable, load_dataset
from ..bench import RunSummary, parse_suite, run_suite
from ..bench.suite import ENTRY_KEYS
from ..bench.suite_config import PluginConfig, SuiteValidationError
from ..errors import FuseBenchError, InputError, ParameterError
from ..registry import DATASETS, METRICS
from ..reports.subjective import evaluate

SOURCE = "fusebench subjective"
DATA_COLUMNS = ("sample", "metric", "value", "score", "score_std")


@dataclass(frozen=True)
class Validation:
    """Metrics evaluated against a dataset's subjective scores.

    Attributes
    ----------
    dataset : str
        The dataset's label (``name`` or ``name:variant``).
    params : mapping
        The dataset parameters that differ from its defaults.
    evaluations : dict
        Metric label → the result of :func:`~fusebench.reports.subjective.evaluate`, in the
        order the metrics were given.
    data : pandas.DataFrame
        The paired data, one row per (metric, image): ``sample``, ``metric`` (label), ``value``
        (NaN where the score failed or the metric does not apply), ``score``, ``score_std`` (NaN
        when unknown), metric by metric in sample order.
    synthetic : bool
        Some sample marks its score as synthetic (``meta["synthetic"]``).
    run_dir : Path
        The run directory holding the metric values.
    summary : RunSummary
        What the run did (``tasks_computed`` is 0 when everything was in the run directory).
    seed : int or None
        Seed of the bootstrap.
    n_bootstrap : int
        Bootstrap resamples per metric.
    """

    dataset: str
    params: Mapping[str, Any]
    evaluations: dict[str, dict]
    data: pd.DataFrame
    synthetic: bool
    run_dir: Path
    summary: RunSummary
    seed: int | None
    n_bootstrap: int

    @property
    def samples(self) -> int:
        """Number of images with a subjective score."""
        return int(self.data["sample"].nunique())

    @property
    def has_std(self) -> bool:
        """Some image has a standard deviation of its score (the outlier ratio is defined)."""
        return bool(np.isfinite(self.data["score_std"].to_numpy(dtype=float)).any())


def subjective_study(
    dataset: str,
    metrics: Sequence[str | Mapping[str, Any]],
    *,
    params: Mapping[str, Any] | None = None,
    root: str | Path | None = None,
    run_dir: str | Path | None = None,
    workers: int | None = None,
    seed: int | None = 0,
    n_bootstrap: int = 1000,
    progress: bool = True,
) -> Validation:
    """Score a dataset with subjective scores and evaluate each metric against them.

    Parameters
    ----------
    dataset : str
        Registered dataset ``name[:variant]`` whose samples have ``meta["score"]`` and one
        candidate image each (``live``, ``subjective_csv``, ``graded_distortions``).
    metrics : sequence
        Metrics as in a suite file: ``"name[:variant]"`` or a mapping with ``name``, optional
        ``variant`` and parameters. Only reference metrics apply: the samples bring the distorted
        image and its reference, no sources.
    params : mapping, optional
        Dataset parameters (strings are converted to the defaults' types, as from the CLI).
    root : str or Path, optional
        Data folder, for datasets with a ``root`` parameter (replaces ``params["root"]``).
    run_dir : str or Path, optional
        Run directory; default ``runs/subjective-<dataset>``. Metric values already in it are not
        computed again.
    workers : int, optional
        Worker processes (default: the CPUs available).
    seed : int or None
        Seed of the bootstrap (see :func:`~fusebench.reports.subjective.evaluate`).
    n_bootstrap : int
        Bootstrap resamples per metric; 0 skips the intervals.
    progress : bool
        Progress of the run on stderr.

    Returns
    -------
    Validation

    Raises
    ------
    FuseBenchError
        Bad arguments, an unknown dataset or metric, a dataset without subjective scores or with
        several candidate images per sample, a metric that applies to no sample, a run directory
        in use. A metric score that fails does not raise: its image is left out of that metric's
        evaluation (noted).

    Notes
    -----
    The dataset is loaded once to read the scores (before the run, so that a dataset without
    scores fails at once) and once more by the runner.
    """
    if isinstance(n_bootstrap, bool) or not isinstance(n_bootstrap, int) or n_bootstrap < 0:
        raise ParameterError(f"n_bootstrap must be a non-negative integer, got {n_bootstrap!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ParameterError(f"seed must be a non-negative integer or None, got {seed!r}")
    params = dict(params or {})
    clashes = sorted(set(params) & set(ENTRY_KEYS))
    if clashes:
        raise ParameterError(f"{', '.join(clashes)} cannot be dataset parameters")
    if root is not None and "root" not in DATASETS.get(dataset).params:
        raise ParameterError(f"dataset {dataset} reads no data folder, so it takes no root")
    name = "subjective-" + re.sub(r"[^A-Za-z0-9._-]", "-", dataset)
    document = {
        "suite": {"name": name, "metrics": list(metrics), "keep_fused": "none"},
        "datasets": [{**params, "name": dataset}],
    }
    try:
        suite = parse_suite(document, source=SOURCE, default_name=name, run_dir=run_dir, root=root)
    except SuiteValidationError as exc:
        # the document is built here, so the suite's source and line numbers would only distract
        raise FuseBenchError("; ".join(problem.message for problem in exc.problems)) from None
    config = suite.datasets[0]
    scores, synthetic = _scores(config, suite.metrics)
    summary = run_suite(suite, workers=workers, progress=progress)

    results = summary.results
    values = results["value"].where(results["status"] == "ok")
    frames, evaluations = [], {}
    has_std = bool(np.isfinite(scores["score_std"].to_numpy()).any())
    for metric in suite.metrics:
        rows = (results["metric"] == metric.name) & (results["variant"] == metric.variant)
        by_sample = pd.Series(values[rows].to_numpy(), index=results.loc[rows, "sample"])
        pairs = scores.assign(
            metric=metric.label, value=by_sample.reindex(scores["sample"]).to_numpy()
        )
        evaluations[metric.label] = evaluate(
            pairs["value"],
            pairs["score"],
            pairs["score_std"] if has_std else None,
            seed=seed,
            n_bootstrap=n_bootstrap,
        )
        frames.append(pairs[list(DATA_COLUMNS)])
    return Validation(
        config.label,
        dict(config.params),
        evaluations,
        pd.concat(frames, ignore_index=True),
        synthetic,
        summary.run_dir,
        summary,
        seed,
        n_bootstrap,
    )


def validate_metrics(*args: Any, **kwargs: Any) -> Validation:
    """Deprecated name of :func:`subjective_study` (same arguments)."""
    warnings.warn(
        "validate_metrics is now fusebench.studies.subjective.subjective_study",
        DeprecationWarning,
        stacklevel=2,
    )
    return subjective_study(*args, **kwargs)


def _scores(dataset: PluginConfig, metrics: Sequence[PluginConfig]) -> tuple[pd.DataFrame, bool]:
    """Each sample's score and standard deviation, and whether any is synthetic.

    Also checks that every sample is one image to score and that every metric applies to some
    sample, so that a mistake fails before the run.
    """
    try:
        samples = load_dataset(dataset.key, **dataset.params)
    except FuseBenchError as exc:
        raise FuseBenchError(f"dataset {dataset.label}: {exc}") from exc
    unscored = [sample.id for sample in samples if "score" not in sample.meta]
    if len(unscored) == len(samples):
        raise InputError(f"dataset {dataset.label} has no subjective scores (meta['score'])")
    if unscored:
        raise InputError(
            f"dataset {dataset.label}: {len(unscored)} of {len(samples)} samples have "
            f"no subjective score (meta['score']), e.g. {unscored[0]}"
        )
    for sample in samples:
        count = len(sample.meta.get("candidates") or {})
        if count != 1:
            raise InputError(
                f"dataset {dataset.label}: sample {sample.id} brings {count} candidate "
                "images; a subjective score belongs to one image, so each sample "
                "needs exactly one (meta['candidates'])"
            )
    for metric in metrics:
        plugin = METRICS.get(metric.key)
        if not any(is_applicable(plugin, sample) for sample in samples):
            has = (
                "a reference" if samples[0].reference is not None else "no reference",
                "sources" if samples[0].sources else "no sources",
                "a target mask" if samples[0].target_mask is not None else "no target mask",
            )
            raise ParameterError(
                f"metric {metric.label} ({plugin.info.kind}) applies to no "
                f"sample of {dataset.label}: reference metrics need a reference, "
                f"blind metrics sources, target metrics a target mask, and its "
                f"samples have {has[0]}, {has[1]} and {has[2]}"
            )
    frame = pd.DataFrame(
        {
            "sample": [sample.id for sample in samples],
            "score": [_number(sample.meta["score"]) for sample in samples],
            "score_std": [_number(sample.meta.get("score_std")) for sample in samples],
        }
    )
    return frame, any(bool(sample.meta.get("synthetic")) for sample in samples)


def _number(value: Any) -> float:
    return math.nan if value is None else float(value)
