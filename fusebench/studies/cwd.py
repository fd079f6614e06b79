"""Concealed-weapon detection tables of thesis ch. 4, run through the bench runner.

:func:`detection_study` runs a suite of the algorithm ``cwd_detection`` (the detection as a 0/1
image) scored by the target metrics ``detection_accuracy`` and ``detection_reliability``
against each sample's ground-truth ``meta["target_mask"]`` — so the study has the runner's
store, workers and resume — and returns the thesis' tables of the stored scores:

* Table 4.2 — cluster-number sweep: FCM at every K of ``clusters``.
* Table 4.3 — clustering schemes (``fcm``, ``kmeans``, ``gmm``) at K = ``scheme_clusters`` (8, or
  ``"best"``: the sweep's best K).

:func:`fusebench.reports.detection.detection_tables` turns the scores into the tables, for this
study and for reports alike (``fusebench report`` of any run holding such scores, e.g. of
``suites/thesis-cwd-detection.toml``).

Conventions:

* **Weapon.** The detection looks for the warmest cluster (``weapon="hot"``) or the coldest
  (``"cold"``), an algorithm parameter; the study sets it from the samples' ``meta["weapon"]``
  (``"hot"`` where a sample has none), so a dataset must hold one kind of weapon, unless
  ``options`` gives ``weapon``.
* **Best K.** With ``scheme_clusters="best"`` the study runs the sweep first, then the whole
  suite in the same run directory: the runner keeps the sweep's scores, so the second run
  computes the schemes' configurations only, and the run directory's latest run (what reports
  read) holds both tables.
* **Output.** The suite uses ``output = "raw"`` and keeps no fused images
  (:mod:`fusebench.algorithms.cwd` says why).
"""

from __future__ import annotations

import re
import shutil
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..api import load_dataset
from ..bench import RunSummary, Suite, parse_suite, run_suite
from ..bench.suite_config import PluginConfig, SuiteValidationError
from ..datasets.sample import Sample
from ..errors import FuseBenchError, InputError, ParameterError
from ..images import write_image
from ..registry import DATASETS
from ..reports.detection import (
    DETECTION_ALGORITHM,
    DETECTION_METRICS,
    SCHEME_ORDER,
    SCORE_COLUMNS,
    detection_tables,
)

__all__ = ["SCORE_COLUMNS", "cwd_tables", "detection_study", "sample_weapon"]

SOURCE = "fusebench.studies.cwd"
RESERVED = ("clusters", "clustering")  # set by the tables' rows, not options
DEFAULT_WEAPON = "hot"


def detection_study(
    dataset: str,
    *,
    params: Mapping[str, Any] | None = None,
    root: str | Path | None = None,
    clusters: Iterable[int] = range(2, 9),
    schemes: Sequence[str] = SCHEME_ORDER,
    scheme_clusters: int | str = 8,
    options: Mapping[str, Any] | None = None,
    run_dir: str | Path | None = None,
    workers: int | None = None,
    progress: bool = True,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Thesis tables 4.2 (cluster-number sweep, FCM) and 4.3 (clustering schemes) of a dataset.

    Runs a suite of ``cwd_detection`` configurations through the bench runner, so scores already
    in ``run_dir`` are not computed again, and the run can use several workers and be resumed.

    Parameters
    ----------
    dataset : str
        Registered dataset ``name[:variant]`` whose samples are (visible, infrared) pairs with a
        ground-truth ``meta["target_mask"]`` (``cwd``; one's own pairs: ``folder`` with
        ``mask=``).
    params : mapping, optional
        Dataset parameters.
    root : str or Path, optional
        Data folder, for datasets with a ``root`` parameter.
    clusters : iterable of int
        The K of the sweep (each ≥ 2), in the order of table 4.2.
    schemes : sequence of str
        Clusterings of table 4.3.
    scheme_clusters : int or "best"
        K of table 4.3: a number, or ``"best"`` for the sweep's best K (the largest accuracy +
        reliability, the smaller K on ties).
    options : mapping, optional
        Further ``cwd_detection`` parameters, the same for every configuration: ``m``,
        ``threshold_membership``, ``seed``, ``weapon`` (default: the samples' ``meta["weapon"]``).
    run_dir : str or Path, optional
        Default ``runs/cwd-detection-<dataset>``.
    workers : int, optional
        Worker processes (default: the CPUs available).
    progress : bool
        Progress of the run on stderr.

    Returns
    -------
    sweep, schemes_table : pandas.DataFrame
        ``sweep``: index ``K``, columns ``accuracy``, ``reliability`` (means over the samples, NaN
        where a score failed). ``schemes_table``: index ``scheme``, same columns;
        ``schemes_table.attrs["K"]`` holds the K used. Both tables' ``attrs`` also hold
        ``weapon``, ``run_dir`` and ``tasks_computed`` (0 when the run directory held every score
        already).

    Raises
    ------
    FuseBenchError
        Bad arguments, an unknown dataset, a sample without a target mask or not a pair, a
        dataset mixing hot and cold weapons (without ``options["weapon"]``), a run directory in
        use.
    """
    ks, schemes, options = _checked(clusters, schemes, scheme_clusters, options)
    params = _dataset_params(dataset, params, root)
    name = "cwd-detection-" + re.sub(r"[^A-Za-z0-9._-]", "-", dataset)
    entry = {**params, "name": dataset}
    # the dataset and the options checked once, before any configuration is made of them
    checked = _parse(
        _document(name, entry, [{"name": DETECTION_ALGORITHM, **options}]), name, run_dir
    )
    samples = _samples(checked.datasets[0])
    if "weapon" not in options:
        options["weapon"] = sample_weapon(samples, f"the samples of dataset {dataset}")

    def run(algorithms: list[dict[str, Any]]) -> tuple[Suite, RunSummary]:
        suite = _parse(_document(name, entry, algorithms), name, run_dir)
        return suite, run_suite(suite, workers=workers, progress=progress)

    sweep = [{"name": DETECTION_ALGORITHM, **options, "clusters": k} for k in ks]
    computed = 0
    if scheme_clusters == "best":
        suite, summary = run(sweep)
        computed += summary.tasks_computed
        k_used = _tables(summary, suite, ks, ["fcm"], "best")[1].attrs["K"]
    else:
        k_used = int(scheme_clusters)
    others = [
        {"name": DETECTION_ALGORITHM, **options, "clusters": k_used, "clustering": scheme}
        for scheme in schemes
        if not (scheme == "fcm" and k_used in ks)  # that one is a row of the sweep already
    ]
    suite, summary = run(sweep + others)
    tables = _tables(summary, suite, ks, schemes, k_used)
    for table in tables:
        table.attrs.update(
            weapon=options["weapon"],
            run_dir=str(summary.run_dir),
            tasks_computed=computed + summary.tasks_computed,
        )
    return tables


def cwd_tables(
    samples: Iterable[Sample],
    *,
    clusters: Iterable[int] = range(2, 9),
    schemes: Sequence[str] = SCHEME_ORDER,
    scheme_clusters: int | str = 8,
    run_dir: str | Path | None = None,
    workers: int = 1,
    progress: bool = False,
    **options: Any,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`detection_study` of samples in memory (formerly ``fusebench.reports.cwd_tables``).

    The samples' sources and target masks are written as a ``folder`` dataset
    (``<run_dir>/samples``, replaced on every call; lossless for 8- and 16-bit data, float
    samples as float32 TIFF, which rounds float64 data) and the study runs on it.

    Parameters
    ----------
    samples : iterable of Sample
        (visible, infrared) samples with ``meta["target_mask"]``; their ``meta["weapon"]`` sets
        ``weapon`` unless it is given.
    clusters, schemes, scheme_clusters, workers, progress
        As in :func:`detection_study`.
    run_dir : str or Path, optional
        Run directory; default a temporary one, removed afterwards.
    **options
        Further ``cwd_detection`` parameters (``m``, ``threshold_membership``, ``seed``,
        ``weapon``).

    Returns
    -------
    sweep, schemes_table : pandas.DataFrame
        As :func:`detection_study` returns them.
    """
    samples = list(samples)
    _check_options(options)
    if not samples:
        raise InputError("cwd_tables needs at least one sample")
    _check_pairs(samples, "the samples")
    if "weapon" not in options:
        options["weapon"] = sample_weapon(samples)
    with tempfile.TemporaryDirectory(prefix="fusebench-cwd-") as scratch:
        folder = Path(run_dir if run_dir is not None else scratch)
        root = _write_samples(samples, folder / "samples")
        return detection_study(
            "folder",
            params={"sources": ["visible/*.*", "infrared/*.*"], "mask": "mask/*.*"},
            root=root,
            clusters=clusters,
            schemes=schemes,
            scheme_clusters=scheme_clusters,
            options=options,
            run_dir=folder / "run" if run_dir is None else run_dir,
            workers=workers,
            progress=progress,
        )


def sample_weapon(samples: Sequence[Sample], where: str = "the samples") -> str:
    """The one kind of weapon of ``samples``: their ``meta["weapon"]``, ``"hot"`` where unset.

    Raises
    ------
    InputError
        The samples hold hot and cold weapons (``where`` names them in the message).
    """
    weapons = {str(sample.meta.get("weapon", DEFAULT_WEAPON)) for sample in samples}
    if len(weapons) > 1:
        raise InputError(
            f"{where} mix {' and '.join(sorted(weapons))} weapons (meta['weapon']), and the "
            "detection looks for one kind: study each kind on its own, or set the weapon parameter"
        )
    return weapons.pop() if weapons else DEFAULT_WEAPON


def _checked(
    clusters: Iterable[int],
    schemes: Sequence[str],
    scheme_clusters: Any,
    options: Mapping[str, Any] | None,
) -> tuple[list[int], list[str], dict[str, Any]]:
    """The arguments checked: K values, schemes, options (a copy)."""
    ks = list(clusters)
    if not ks or not all(_is_integer(k) and k >= 2 for k in ks):
        raise ParameterError(f"clusters must be integers ≥ 2 (at least one), got {ks!r}")
    ks = [int(k) for k in ks]
    if len(set(ks)) < len(ks):
        raise ParameterError(f"clusters lists a K more than once: {ks!r}")
    schemes = list(schemes)
    unknown = [s for s in schemes if s not in SCHEME_ORDER]
    if not schemes or unknown or len(set(schemes)) < len(schemes):
        raise ParameterError(
            f"schemes must be distinct clusterings of {SCHEME_ORDER} (at least one), "
            f"got {schemes!r}"
        )
    if not (scheme_clusters == "best" or (_is_integer(scheme_clusters) and scheme_clusters >= 2)):
        raise ParameterError(
            f"scheme_clusters must be an integer ≥ 2 or 'best', not {scheme_clusters!r}"
        )
    options = dict(options or {})
    _check_options(options)
    return ks, schemes, options


def _is_integer(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _check_options(options: Mapping[str, Any]) -> None:
    for reserved in RESERVED:
        if reserved in options:
            raise ParameterError(f"{reserved!r} is set by the detection tables, not an option")


def _dataset_params(
    dataset: str, params: Mapping[str, Any] | None, root: str | Path | None
) -> dict[str, Any]:
    """The dataset's parameters with ``root`` resolved (workers may run elsewhere)."""
    params = dict(params or {})
    if root is not None:
        if "root" in params:
            raise ParameterError("give the root once: root= or params['root']")
        if "root" not in DATASETS.get(dataset).params:
            raise ParameterError(f"dataset {dataset} reads no data folder, so it takes no root")
        params["root"] = str(Path(root).expanduser().resolve())
    return params


def _document(
    name: str, dataset: Mapping[str, Any], algorithms: list[dict[str, Any]]
) -> dict[str, Any]:
    """The study's suite document: the detection masks scored raw (module docstring)."""
    return {
        "suite": {
            "name": name,
            "metrics": list(DETECTION_METRICS.values()),
            "keep_fused": "none",
            "output": "raw",
        },
        "datasets": [dict(dataset)],
        "algorithms": algorithms,
    }


def _parse(document: dict[str, Any], name: str, run_dir: str | Path | None) -> Suite:
    try:
        return parse_suite(document, source=SOURCE, default_name=name, run_dir=run_dir)
    except SuiteValidationError as exc:
        # the document is built here, so the suite's source and line numbers would only distract
        raise FuseBenchError("; ".join(problem.message for problem in exc.problems)) from None


def _samples(config: PluginConfig) -> list[Sample]:
    """The dataset's samples, checked before the run: pairs, each with a target mask."""
    try:
        samples = load_dataset(config.key, **config.params)
    except FuseBenchError as exc:
        raise FuseBenchError(f"dataset {config.label}: {exc}") from exc
    if not samples:
        raise InputError(f"dataset {config.label} has no samples")
    _check_pairs(samples, f"dataset {config.label}")
    return samples


def _check_pairs(samples: Sequence[Sample], where: str) -> None:
    for sample in samples:
        if sample.target_mask is None:
            raise InputError(
                f"{where}: sample {sample.id!r} has no ground-truth target mask "
                "(meta['target_mask'])"
            )
        if len(sample.sources) != 2:
            raise InputError(
                f"{where}: sample {sample.id!r} has {len(sample.sources)} source(s), not the "
                "two (visible, infrared) the detection needs"
            )


def _tables(
    summary: RunSummary,
    suite: Suite,
    ks: list[int],
    schemes: list[str],
    k_used: int | str,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The run's scores through the one rule of :mod:`fusebench.reports.detection`."""
    algorithms = [
        {"label": c.label, "name": c.name, "params": dict(c.params)} for c in suite.algorithms
    ]
    return detection_tables(
        summary.results, algorithms, clusters=ks, schemes=schemes, scheme_clusters=k_used
    )


def _write_samples(samples: Sequence[Sample], root: Path) -> Path:
    """The samples as a ``folder`` dataset in ``root`` (emptied first): visible, infrared, mask."""
    shutil.rmtree(root, ignore_errors=True)  # files of other samples would be read as samples
    for index, sample in enumerate(samples):
        suffix = ".tif" if sample.data_range == 1.0 else ".png"  # PNG holds 8/16-bit only
        for role, image in zip(("visible", "infrared"), sample.sources):
            write_image(root / role / f"{index:04d}{suffix}", image, sample.data_range)
        mask = np.asarray(sample.target_mask, dtype=bool)  # checked to be there
        write_image(root / "mask" / f"{index:04d}.png", np.where(mask, 255.0, 0.0))
    return root
