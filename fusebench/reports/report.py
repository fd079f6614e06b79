"""Everything a report shows, gathered from a run directory once for every output format."""

from __future__ import annotations

import json
import multiprocessing
import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..bench.loading import DatasetReader
from ..bench.schedulers import exit_with_the_parent
from ..bench.store import ResultStore
from ..bench.suite_config import PluginConfig
from ..datasets.sample import Sample
from ..errors import FuseBenchError
from ..images import read_image
from ..plugin_imports import import_plugins
from .detection import DETECTION_ALGORITHM, DETECTION_METRICS, detection_tables
from .figures import agreement_heatmap, bar_chart, cd_diagram, image_grid, surface_views
from .stats import Summary, summarise
from .tables import DatasetTable, MetricRecords, build_tables

MISSING = "—"  # how every format shows a failed or missing value
GRID_SAMPLES = 12  # image grids per dataset at most
SURFACE_SIDE = 64  # 3-D surface views only for toy images this small


@dataclass(frozen=True)
class DatasetReport:
    """One dataset of a run.

    Attributes
    ----------
    table : DatasetTable
        Means over the samples in the thesis' layout, best per row marked.
    samples : list of (str, DatasetTable)
        Each sample's own table (its values), in run order.
    summary : Summary
        Mean ± std, ranks, wins, Friedman/Nemenyi, spread, metric agreement, over the
        configurations with at least one successful score.
    detection : tuple of DataFrame, optional
        The thesis' tables 4.2 and 4.3 of the run's ``cwd_detection`` scores
        (:func:`~fusebench.reports.detection.detection_tables`), when it holds some.
    """

    dataset: str
    table: DatasetTable
    samples: list[tuple[str, DatasetTable]]
    summary: Summary
    detection: tuple[pd.DataFrame, pd.DataFrame] | None = None


@dataclass(frozen=True)
class Report:
    """A run's results and how they were made.

    Attributes
    ----------
    run_dir : Path
    run : dict
        The latest run's record in the store (run_id, started_at, finished_at, status,
        suite_name, suite_source, suite_hash, fusebench_version, scheduler, workers).
    provenance : dict
        Versions, Python, platform, host, CPUs and command line of that run.
    results : pandas.DataFrame
        Every score the run planned (``status`` ok, failed or pending).
    datasets : list of DatasetReport
        Datasets with at least one successful score, in run order.
    fused_images : dict
        (dataset, sample) → [(algorithm label, path)] of the kept fused images (see
        :func:`sample_images` for the images themselves, sources included).
    surfaces : bool
        Also draw 3-D surface views of the images of samples small enough (the thesis' fig. 3.3).
    metrics : dict, optional
        (name, variant) → the run's record of the metric (suite.json), which labels and orients
        every table; None for a run recorded before suite.json described its metrics (the
        registry does, with the suite's plugins imported).
    """

    run_dir: Path
    run: dict[str, Any]
    provenance: dict[str, Any]
    results: pd.DataFrame
    datasets: list[DatasetReport]
    fused_images: dict[tuple[str, str], list[tuple[str, Path]]] = field(default_factory=dict)
    surfaces: bool = False
    metrics: MetricRecords | None = None
    # dataset label → its reader (None: it cannot be loaded), for the image grids' samples
    loaded: dict[str, DatasetReader | None] = field(default_factory=dict, repr=False, compare=False)

    @property
    def failures(self) -> pd.DataFrame:
        """Scores that failed or never ran."""
        return self.results[self.results["status"] != "ok"]


def build_report(run_dir: str | Path, alpha: float = 0.05, surfaces: bool = False) -> Report:
    """Gather the latest run of ``run_dir`` (finished or partial) into a :class:`Report`.

    ``alpha`` is the significance level of the Nemenyi critical difference; ``surfaces`` adds 3-D
    surface views of the images of samples no larger than :data:`SURFACE_SIDE` pixels.

    Failed and pending scores are kept in ``results`` and make their table cells NaN (shown as
    missing, never as 0); the statistics use the successful ones.
    """
    run_dir = Path(run_dir)
    with ResultStore(run_dir, create=False) as store:
        runs = store.runs()
        if not runs:
            raise FuseBenchError(f"{run_dir}: the store holds no run yet")
        run = runs[-1]
        results = store.results(run["run_id"])
        kept = store.kept_images()
        keys = store.db.execute(
            "SELECT DISTINCT dataset, sample, algorithm, fusion_key FROM planned WHERE run_id = ?",
            (run["run_id"],),
        ).fetchall()
    provenance = json.loads(run.pop("provenance") or "{}")
    run.pop("suite_text", None)
    manifest = _manifest(run_dir)
    metrics = recorded_metrics(manifest)
    if metrics is None:
        # an older run: its metrics' labels and directions come from the registry, with the
        # suite's own plugins
        import_plugins(tuple(manifest.get("plugins", ())))
    results.attrs["colour_notes"] = manifest.get("colour_notes", {})
    datasets = []
    tables = {table.dataset: table for table in build_tables(results, metrics=metrics)}
    loaded: dict[str, DatasetReader | None] = {}
    for dataset, rows in results.groupby("dataset", sort=False):
        if not (rows["status"] == "ok").any():
            continue
        samples = [
            (str(sample), build_tables(sample_rows, metrics=metrics)[0])
            for sample, sample_rows in rows.groupby("sample", sort=False)
        ]
        # a configuration that failed everywhere has nothing to rank: left out of the statistics
        scored = rows.groupby("algorithm", sort=False)["status"].transform(
            lambda s: (s == "ok").any()
        )
        datasets.append(
            DatasetReport(
                str(dataset),
                tables[dataset],
                samples,
                summarise(rows[scored], alpha=alpha, metrics=metrics),
                _detection(rows, manifest.get("algorithms", ())),
            )
        )
    fused: dict[tuple[str, str], list[tuple[str, Path]]] = {}
    for dataset, sample, algorithm, key in keys:
        if key in kept and (run_dir / kept[key][0]).is_file():
            fused.setdefault((dataset, sample), []).append((algorithm, run_dir / kept[key][0]))
    return Report(run_dir, run, provenance, results, datasets, fused, surfaces, metrics, loaded)


def _detection(
    rows: pd.DataFrame, algorithms: Sequence[Mapping[str, Any]]
) -> tuple[pd.DataFrame, pd.DataFrame] | None:
    """Tables 4.2 and 4.3 of a dataset's stored ``cwd_detection`` scores, None without any.

    Configurations that the tables cannot tell apart leave them out, with a warning.
    """
    labels = [a.get("label") for a in algorithms if a.get("name") == DETECTION_ALGORITHM]
    scores = rows["algorithm"].isin(labels) & rows["metric"].isin(list(DETECTION_METRICS.values()))
    if not scores.any():
        return None
    try:
        return detection_tables(rows, algorithms)
    except FuseBenchError as exc:
        warnings.warn(
            f"dataset {rows['dataset'].iloc[0]}: no detection tables: {exc}", stacklevel=3
        )
        return None


def _manifest(run_dir: Path) -> dict[str, Any]:
    """The run directory's suite.json ({} when it is missing or damaged)."""
    try:
        return json.loads((run_dir / "suite.json").read_text())
    except (OSError, ValueError):
        return {}


def recorded_metrics(manifest: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]] | None:
    """(name, variant) → the manifest's record of each metric; None if directions are missing.

    The manifest does not record the metrics' directions for runs made before it did.
    """
    records = manifest.get("metrics", [])
    if not records or any("direction" not in record for record in records):
        return None
    return {(record["name"], record["variant"]): record for record in records}


def sample_images(
    report: Report, dataset: str, sample: str
) -> tuple[list[tuple[str, np.ndarray]], float]:
    """A sample's sources and kept fused images, labelled, with their data range (image grids).

    The sources come from the dataset as ``suite.json`` describes it (generated data is rebuilt,
    folders are read), followed by the ground-truth target mask when the sample has one (white
    on black); when the dataset cannot be loaded any more the grid shows the fused images only.
    """
    images: list[tuple[str, np.ndarray]] = []
    data_range = 255.0
    if dataset not in report.loaded:
        report.loaded[dataset] = _dataset_reader(report.run_dir, dataset)
    found = _read(report.loaded[dataset], sample)
    if found is not None:
        images += list(zip(found.source_names, found.sources))
        data_range = found.data_range
        if found.target_mask is not None:
            images.append(("ground-truth target", np.where(found.target_mask, data_range, 0.0)))
    for label, path in report.fused_images.get((dataset, sample), []):
        image, data_range = read_image(path)
        images.append((label, image))
    return images, data_range


def _dataset_reader(run_dir: Path, dataset: str) -> DatasetReader | None:
    """A reader of the run's dataset ``dataset`` by sample id, or None when it cannot be loaded.

    Only the samples of the image grids are read, as a run's workers read theirs: never the
    whole dataset.
    """
    try:
        config = next(d for d in _manifest(run_dir)["datasets"] if d["label"] == dataset)
        return DatasetReader(
            PluginConfig(dataset, config["name"], config["variant"], config["params"])
        )
    except (OSError, ValueError, KeyError, StopIteration, FuseBenchError):
        return None


def _read(reader: DatasetReader | None, sample: str) -> Sample | None:
    """The sample from ``reader``, or None when it is gone or rejected now."""
    try:
        return None if reader is None else reader.read(sample)
    except (OSError, ValueError, FuseBenchError):
        return None


# at most this many processes draw a report's figures (None: one per CPU)
FIGURE_PROCESSES: int | None = None
# (kind, caption, paths) of a drawn figure
Figure = tuple[str, str, list[Path]]


def report_figures(
    report: Report, folder: Path, pdf: bool = True, grid_raster: str = "png"
) -> list[list[Figure]]:
    """Each dataset's figures (kind, caption, paths), drawn into ``folder``, in report order.

    :func:`_figure_jobs` says which figures a dataset has.

    Matplotlib draws on one core, and the bar charts of a run with many metrics take seconds
    each, so the figures are drawn by up to one forked process per CPU (where the platform
    forks; else, or with one CPU, one after the other). Each figure writes its own files.
    """
    jobs = [
        _figure_jobs(report, index, dataset, folder, pdf, grid_raster)
        for index, dataset in enumerate(report.datasets)
    ]
    drawn = iter(_draw_all([draw for dataset_jobs in jobs for _, _, draw in dataset_jobs]))
    return [
        [(kind, caption, next(drawn)) for kind, caption, _ in dataset_jobs] for dataset_jobs in jobs
    ]


def _draw_all(draws: Sequence[Callable[[], list[Path]]]) -> list[list[Path]]:
    """Every ``draw()``, in order: in forked processes where that pays (:func:`report_figures`)."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    processes = min(len(draws), FIGURE_PROCESSES or cpus or 1)
    if processes < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [draw() for draw in draws]
    # fork: the children have matplotlib and the report's data already; a new interpreter would
    # spend seconds importing them
    context = multiprocessing.get_context("fork")
    # a drawing process ends with the report's (killed, say) instead of waiting for work forever
    with ProcessPoolExecutor(
        processes, mp_context=context, initializer=exit_with_the_parent
    ) as pool:
        return list(pool.map(_call, draws))


def _call(draw: Callable[[], list[Path]]) -> list[Path]:
    return draw()


def _figure_jobs(
    report: Report,
    index: int,
    dataset: DatasetReport,
    folder: Path,
    pdf: bool,
    grid_raster: str,
) -> list[tuple[str, str, Callable[[], list[Path]]]]:
    """(kind, caption, draw) of a dataset's figures: ``draw()`` writes one into ``folder``.

    Kinds: ``"plot"`` (bar chart, CD diagram when the Friedman test applies, agreement heat map)
    and ``"images"`` (a grid of sources and fused images for each of the first
    :data:`GRID_SAMPLES` samples, and their surface views when ``report.surfaces``). File names come
    from ``index`` only, since labels may hold any character. Each figure is built once and
    written as a raster file (PNG; the image grids as ``grid_raster``, "png" or "jpeg") and,
    with ``pdf``, a PDF.
    """
    name, summary = dataset.dataset, dataset.summary
    stem = Path(folder) / f"dataset-{index}"
    figures = [
        (
            "plot",
            f"mean scores ± std, {name}",
            partial(
                bar_chart,
                summary.mean,
                summary.std,
                stem.with_name(f"{stem.name}-means"),
                title=name,
                directions=dict(dataset.table.directions),
                pdf=pdf,
            ),
        )
    ]
    if summary.friedman is not None:
        figures.append(
            (
                "plot",
                f"critical-difference diagram (Nemenyi, α = {summary.friedman.alpha:g}), {name}",
                partial(
                    cd_diagram,
                    summary.mean_ranks,
                    summary.friedman.critical_difference,
                    stem.with_name(f"{stem.name}-cd"),
                    title=name,
                    pdf=pdf,
                ),
            )
        )
    figures.append(
        (
            "plot",
            f"agreement between metrics (Kendall's τ), {name}",
            partial(
                agreement_heatmap,
                summary.agreement,
                stem.with_name(f"{stem.name}-agreement"),
                title=name,
                pdf=pdf,
            ),
        )
    )
    for position, (sample, _) in enumerate(dataset.samples[:GRID_SAMPLES]):
        images, data_range = sample_images(report, name, sample)
        if not images:
            continue
        sample_stem = stem.with_name(f"{stem.name}-sample-{position}")
        figures.append(
            (
                "images",
                f"sources and fused images, {name} / {sample}",
                partial(
                    image_grid,
                    images,
                    sample_stem,
                    data_range=data_range,
                    title=f"{name} / {sample}",
                    pdf=pdf,
                    raster=grid_raster,
                ),
            )
        )
        grey = [(label, image) for label, image in images if image.ndim == 2]
        if report.surfaces and grey and max(max(image.shape) for _, image in grey) <= SURFACE_SIDE:
            figures.append(
                (
                    "images",
                    f"surface views, {name} / {sample}",
                    partial(
                        surface_views,
                        grey,
                        sample_stem.with_name(sample_stem.name + "-surfaces"),
                        title=f"{name} / {sample}",
                        max_side=SURFACE_SIDE,
                        pdf=pdf,
                    ),
                )
            )
    return figures
