"""Running a suite into a run directory, resumably.

Layout of a run directory::

    <run_dir>/results.sqlite          the store: runs, planned scores, tasks, fused images, scores
    <run_dir>/results.csv             the latest run's results, derived from the store
    <run_dir>/suite.json              the resolved configurations and colour notes
    <run_dir>/fused/<dataset>/<sample>/<algorithm>.png  kept fused images (lossless; .tif for float)

Running a suite again into the same directory computes only the scores the store does not hold
(see :mod:`fusebench.bench.plan` for what names a result, and :mod:`fusebench.bench.identity` for
how a plugin's code is named), and what ``recompute`` asks for. Path components are
percent-encoded (``camera/halves`` → ``camera%2Fhalves``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any

import pandas as pd
from tqdm import tqdm

from .. import __version__
from ..api import scoring_note
from ..errors import FuseBenchError, OutputError, ParameterError, writing
from ..images import write_bytes
from ..ranges import check_timeout
from ..registry import ALGORITHMS, DATASETS, METRICS, Registry, provider
from .plan import (
    EXTERNAL,
    FUSED,
    PlannedSample,
    Task,
    build_plan,
    pending_chunks,
    recompute_option,
    recomputed,
)
from .provenance import provenance
from .schedulers import make_scheduler
from .selection import skipped_line
from .store import ResultStore
from .suite_config import PluginConfig, Suite
from .work import TaskResult

LOCK_NAME = ".lock"
LOG_EVERY_SECONDS = 30.0


@dataclass
class RunSummary:
    """What :func:`run_suite` did.

    Attributes
    ----------
    run_dir : Path
    run_id : int
        The run's number in the store.
    results : pandas.DataFrame
        Every score the suite asks for (columns of ``results.csv``), computed now or earlier;
        ``attrs["colour_notes"]`` maps dataset labels to their colour note.
    tasks_total, tasks_computed : int
        Tasks of the suite, and those that had something left to compute in this run.
    seconds : float
        Wall time of the run.
    colour_notes : dict
        Dataset label → how colour was fused and scored.
    problems : list of str
        Missing, stray and ambiguous files of the suite's ``[[results]]``.
    unkept : list of str
        Why each fused image that could not be written was not kept (one line each); their
        scores are recorded all the same.
    skipped : list of dict
        Samples left out by a dataset's ``skip_invalid = true``: dataset label, sample id and
        the loader's problems with it (also in the run's provenance, ``skipped_samples``).
    """

    run_dir: Path
    run_id: int
    results: pd.DataFrame
    tasks_total: int
    tasks_computed: int
    seconds: float
    colour_notes: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    unkept: list[str] = field(default_factory=list)
    skipped: list[dict[str, Any]] = field(default_factory=list)

    @property
    def failures(self) -> pd.DataFrame:
        """The rows whose score failed (or never ran)."""
        return self.results[self.results["status"] != "ok"]

    @property
    def ok(self) -> bool:
        """True when no score failed or was left unrun."""
        return bool(self.failures.empty)


def default_workers() -> int:
    """The CPUs available to this process."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def run_suite(
    suite: Suite,
    *,
    run_dir: str | Path | None = None,
    workers: int | None = None,
    scheduler: str = "local",
    address: str | None = None,
    timeout: float | None = None,
    progress: bool = True,
    recompute: bool | str | Iterable[str] = False,
) -> RunSummary:
    """Run a benchmark suite into a run directory, skipping what the directory already holds.

    Every sample of every dataset is fused with every algorithm configuration (or, for samples
    with ``meta["candidates"]``, the candidate images are taken as they are), its result files of
    the suite's ``[[results]]`` are read where they are, and each image is scored by every
    applicable metric: reference metrics where the sample has a reference, blind metrics where it
    has sources. Each task's results are committed to the store as they arrive.

    Parameters
    ----------
    suite : Suite
        A validated suite (see :func:`fusebench.bench.load_suite`).
    run_dir : str or Path, optional
        Default: the suite's ``run_dir``.
    workers : int, optional
        Worker processes (default: the CPUs available); for ``dask``, chunks are cut for this
        many workers.
    scheduler : {"local", "dask-local", "dask"}
        A local process pool, a new dask LocalCluster, or the dask cluster at ``address``.
    address : str, optional
        ``tcp://HOST:PORT`` of a dask scheduler (``scheduler="dask"``).
    timeout : float, optional
        Seconds a task may take (local scheduler), default the suite's ``timeout``.
    progress : bool
        Progress on stderr: a bar on a terminal, else a line every 30 s.
    recompute : bool, str or iterable of str
        Compute again what the store holds already: True, everything; labels (one as a
        string), the algorithm configurations, candidates and result files (columns) and the
        metrics labelled so (:func:`~fusebench.bench.plan.recomputed`). Default: nothing.

    Returns
    -------
    RunSummary
        Failed tasks do not raise: they are in ``summary.failures``; fused images that could
        not be written are in ``summary.unkept``, their scores in the store.

    Raises
    ------
    FuseBenchError
        Bad arguments, a dataset that cannot be loaded (the run directory is not made), a
        ``recompute`` label that is not the suite's, a run directory in use by another run, a
        damaged store, or a run directory, store or results file that cannot be written
        (:class:`~fusebench.errors.OutputError`; the scores computed until then are in the
        store).
    """
    run_dir = Path(run_dir if run_dir is not None else suite.run_dir)
    workers = default_workers() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"workers must be a positive integer, got {workers!r}")
    timeout = check_timeout(suite.timeout if timeout is None else timeout)
    forced = recompute_option(recompute)
    executor = make_scheduler(scheduler, workers, timeout, address)
    started = time.perf_counter()
    plan = build_plan(suite)  # before the run directory is made: a rejected run leaves none
    forced_scores, forced_fusions = recomputed(plan, suite, forced)
    with _RunLock(run_dir) as lock, ResultStore(run_dir) as store:
        store.mark_abandoned_runs()
        done = store.done_scores(row.score_key for row in plan.rows) - forced_scores
        stored = {
            key: digest
            for key, (_, digest) in store.kept_images().items()
            if key not in forced_fusions
        }
        chunks = pending_chunks(
            plan,
            suite,
            done,
            stored,
            str(run_dir.resolve()),
            workers,
        )
        tasks = {task.key: task for chunk in chunks for task in chunk.tasks}
        colour_notes = _colour_notes(plan.samples, suite.colour)
        if progress:
            for problem in plan.problems + [skipped_line(s) for s in plan.skipped]:
                print(f"fusebench: {problem}", file=sys.stderr, flush=True)
        record_of_run = {
            **provenance(),
            "colour": suite.colour,
            "results": plan.results,
            "result_problems": plan.problems,
            "plugins": plan.plugins,
            "recompute": forced,
            "skipped_samples": plan.skipped,
        }
        run_id = store.begin_run(
            suite.name,
            suite.source,
            suite.content_hash,
            _suite_text(suite),
            __version__,
            executor.name,
            workers,
            record_of_run,
            plan.rows,
        )
        lock.keep = True
        unkept: list[str] = []
        status = "failed"
        try:
            with _Progress(len(tasks), progress) as bar:

                def record(result: TaskResult) -> None:
                    task = tasks[result.key]
                    kept = None
                    if result.image is not None:
                        kept = _keep_image(run_dir, task, result, unkept)
                    elif task.result_file is not None:  # read in place: recorded, not copied
                        if task.result_hash is None:  # planned with its file (plan._fusions)
                            raise RuntimeError(f"{task.result_file}: no hash was planned")
                        kept = (task.result_file, task.result_hash)
                    store.record(run_id, result, kept)
                    bar.update(task, result)

                executor.run(chunks, record)
            status = "finished"
        except KeyboardInterrupt:
            status = "interrupted"
            raise
        finally:
            store.finish_run(run_id, status)
        results = store.results(run_id)
    results.attrs["colour_notes"] = colour_notes
    _write_manifest(suite, run_dir, colour_notes, plan.results, plan.identities)
    write_results(results, run_dir / "results.csv")
    total = len({task.key for sample in plan.samples for task in sample.tasks})
    return RunSummary(
        run_dir,
        run_id,
        results,
        total,
        len(tasks),
        time.perf_counter() - started,
        colour_notes,
        plan.problems,
        unkept,
        plan.skipped,
    )


def _keep_image(
    run_dir: Path, task: Task, result: TaskResult, unkept: list[str]
) -> tuple[str, str] | None:
    """Write a task's fused image into the run directory: its (path, hash), None if not written.

    An image that cannot be written is only not kept (why goes to ``unkept``): its scores are
    recorded all the same, since they are what the run is for.
    """
    # a worker encodes an image only for a task with a path, and hashes it
    if task.image_path is None or result.image is None or result.image_hash is None:
        raise RuntimeError(f"{task.label}: an image came back without path or hash")
    try:
        write_bytes(run_dir / task.image_path, result.image)
    except OutputError as exc:
        unkept.append(str(exc))
        return None
    return task.image_path, result.image_hash


def _colour_notes(samples: list[PlannedSample], colour: str) -> dict[str, str]:
    """Per dataset, how colour was fused (only where fusebench fused) and how it was scored."""
    notes: dict[str, dict[str, None]] = {}
    for sample in samples:
        found = notes.setdefault(sample.dataset.label, {})
        origins = {task.origin for task in sample.tasks}
        if FUSED in origins:
            found[sample.colour_note] = None
        if sample.in_colour or EXTERNAL in origins:
            found[scoring_note(colour)] = None
    return {
        label: "; ".join(note for note in found if note)
        for label, found in notes.items()
        if any(found)
    }


def _suite_text(suite: Suite) -> str:
    try:
        return Path(suite.source).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return ""


class _RunLock:
    """An exclusive lock on a run directory (released by the OS if the process is killed).

    The directory is made if needed, and removed again when the run fails before it began
    (before ``keep`` is set): a run that records nothing leaves no directory behind. A
    directory that was there stays, whatever happens.
    """

    def __init__(self, run_dir: Path):
        self.path = run_dir / LOCK_NAME
        self.handle: IO[str] | None = None
        self.made: Path | None = None  # the topmost folder made here
        self.keep = False

    def __enter__(self) -> _RunLock:
        directory = self.path.parent
        with writing(directory):
            missing = [folder for folder in (directory, *directory.parents) if not folder.exists()]
            self.made = missing[-1] if missing else None
            directory.mkdir(parents=True, exist_ok=True)
            try:
                self.handle = handle = open(self.path, "a+")
            except BaseException:
                self._remove_made()
                raise
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return self
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise FuseBenchError(f"{self.path.parent} is in use by another fusebench run") from None
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: Any) -> None:
        if self.handle is not None:
            self.handle.close()
        if kind is not None and not self.keep:
            self._remove_made()

    def _remove_made(self) -> None:
        if self.made is not None:
            shutil.rmtree(self.made, ignore_errors=True)


class _Progress:
    """Tasks done, failed and left with an ETA: a bar on a terminal, else periodic lines."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.failed = total, 0, 0
        self.enabled = enabled and total > 0
        self.bar = None
        self.last_log = time.monotonic()
        self.start = self.last_log
        if self.enabled and sys.stderr.isatty():
            # no monitor thread: worker processes are forked only from a single-threaded driver
            tqdm.monitor_interval = 0
            self.bar = tqdm(total=total, unit="task", file=sys.stderr, dynamic_ncols=True)

    def __enter__(self) -> _Progress:
        return self

    def update(self, task: Task, result: TaskResult) -> None:
        self.done += 1
        self.failed += result.failed
        if self.bar is not None:
            self.bar.set_postfix_str(f"failed {self.failed} · {task.label}", refresh=False)
            self.bar.update()
        elif self.enabled and (
            time.monotonic() - self.last_log >= LOG_EVERY_SECONDS or self.done == self.total
        ):
            self.last_log = time.monotonic()
            elapsed = self.last_log - self.start
            eta = elapsed / self.done * (self.total - self.done)
            print(
                f"fusebench: {self.done}/{self.total} tasks, {self.failed} failed, "
                f"{self.total - self.done} left, ETA {eta:.0f} s",
                file=sys.stderr,
                flush=True,
            )

    def __exit__(self, *exc: Any) -> None:
        if self.bar is not None:
            self.bar.close()


def _write_manifest(
    suite: Suite,
    run_dir: Path,
    colour_notes: dict[str, str],
    results: list[dict[str, Any]],
    identities: dict[tuple[str, str], str],
) -> None:
    """suite.json: what each label stands for and what each configuration's plugin was.

    What each label stands for (labels may be chosen freely) and, for every configuration, what its
    plugin was when the run was made (a metric's direction, kind, range, citation and summary; each
    plugin's module, distribution, version and identity), so that reports render the run as it
    was, without the registry; the colour mode and notes, and what the ``[[results]]`` patterns
    found.
    """

    def described(config: PluginConfig, registry: Registry) -> dict[str, Any]:
        record = describe_config(config, registry)
        record["identity"] = identities.get((registry.kind, config.key))
        return record

    manifest = {
        "suite": suite.name,
        "source": suite.source,
        "output": suite.output,
        "plugins": list(suite.plugins),
        "fusebench": __version__,
        "datasets": [described(c, DATASETS) for c in suite.datasets],
        "algorithms": [described(c, ALGORITHMS) for c in suite.algorithms],
        "metrics": [described(c, METRICS) for c in suite.metrics],
        "colour": suite.colour,
        "colour_notes": colour_notes,
        "results": results,
    }
    text = json.dumps(manifest, indent=2, default=str) + "\n"
    write_bytes(run_dir / "suite.json", text.encode())


def describe_config(config: PluginConfig, registry: Registry) -> dict[str, Any]:
    """A configuration as suite.json records it.

    Label, name, variant, parameters, the plugin's metadata (metrics:
    :class:`~fusebench.registry.MetricInfo` as a mapping; others: their citation) and
    :func:`~fusebench.registry.provider`.
    """
    plugin = registry.get(config.name, config.variant)
    if plugin.info is not None:
        about = asdict(plugin.info)
        # strict JSON has no Infinity: unbounded ends are written "inf" / "-inf"
        about["range"] = [
            bound if math.isfinite(bound) else str(bound) for bound in map(float, plugin.info.range)
        ]
    else:
        about = {"citation": plugin.meta.get("citation", "")}
    selection = {"selection": config.selection.describe()} if config.selection else {}
    return {
        "label": config.label,
        "name": config.name,
        "variant": config.variant,
        "params": dict(config.params),
        **selection,
        **about,
        **provider(plugin),
    }


def write_results(results: pd.DataFrame, path: str | Path) -> Path:
    """Write a results table as CSV atomically; NaN is written as ``nan``, infinity as ``inf``."""
    return write_bytes(Path(path), results.to_csv(index=False, na_rep="nan").encode())
