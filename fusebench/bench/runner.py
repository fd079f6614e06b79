"""Running a suite into a run directory, resumably.

Layout of a run directory::

    <run_dir>/results.sqlite          the store: runs, planned scores, tasks, fused images, scores
    <run_dir>/results.csv             the latest run's results, derived from the store
    <run_dir>/suite.json              the resolved configurations and colour notes
    <run_dir>/fused/<dataset>/<sample>/<algorithm>.png  kept fused images (lossless; .tif for float)

Running a suite again into the same directory computes only the scores the store does not hold
(see :mod:`fusebench.bench.plan` for what names a result). Path components are percent-encoded
(``camera/halves`` → ``camera%2Fhalves``).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from .. import __version__
from ..api import colour_note, scoring_note
from ..color import is_colour
from ..errors import FuseBenchError, ParameterError
from ..images import write_bytes
from ..registry import ALGORITHMS, DATASETS, METRICS, Registry, provider
from .plan import EXTERNAL, FUSED, PluginConfig, Task, build_plan, pending_chunks
from .provenance import provenance
from .schedulers import make_scheduler
from .store import ResultStore
from .suite import Suite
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
    """

    run_dir: Path
    run_id: int
    results: pd.DataFrame
    tasks_total: int
    tasks_computed: int
    seconds: float
    colour_notes: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    @property
    def failures(self) -> pd.DataFrame:
        """The rows whose score failed (or never ran)."""
        return self.results[self.results["status"] != "ok"]

    @property
    def ok(self) -> bool:
        """True when no score failed or was left unrun."""
        return self.failures.empty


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

    Returns
    -------
    RunSummary
        Failed tasks do not raise: they are in ``summary.failures``.

    Raises
    ------
    FuseBenchError
        Bad arguments, a dataset that cannot be loaded, a run directory in use by another run.
    """
    run_dir = Path(run_dir if run_dir is not None else suite.run_dir)
    workers = default_workers() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"workers must be a positive integer, got {workers!r}")
    timeout = suite.timeout if timeout is None else timeout
    if not timeout > 0:
        raise ParameterError(f"timeout must be a positive number of seconds, got {timeout!r}")
    executor = make_scheduler(scheduler, workers, timeout, address)
    started = time.perf_counter()
    # the datasets load first: one that cannot be loaded leaves no run directory behind
    plan = build_plan(suite)
    with _RunLock(run_dir), ResultStore(run_dir) as store:
        store.mark_abandoned_runs()
        done = store.done_scores(row.score_key for row in plan.rows)
        stored = {key: digest for key, (_, digest) in store.kept_images().items()}
        chunks = pending_chunks(
            plan,
            suite,
            done,
            stored,
            str(run_dir.resolve()),
            workers,
            embed_samples=executor.name == "local",
        )
        tasks = {task.key: task for chunk in chunks for task in chunk.tasks}
        colour_notes = _colour_notes(plan.samples, suite.colour)
        if progress:
            for problem in plan.problems:
                print(f"fusebench: {problem}", file=sys.stderr, flush=True)
        record_of_run = {
            **provenance(),
            "colour": suite.colour,
            "results": plan.results,
            "result_problems": plan.problems,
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
        status = "failed"
        try:
            with _Progress(len(tasks), progress) as bar:

                def record(result: TaskResult) -> None:
                    task = tasks[result.key]
                    kept = None
                    if result.image is not None:
                        write_bytes(run_dir / task.image_path, result.image)
                        kept = (task.image_path, result.image_hash)
                    elif task.result_file is not None:  # read in place: recorded, not copied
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
    _write_manifest(suite, run_dir, colour_notes, plan.results)
    write_results(results, run_dir / "results.csv")
    total = len({task.key for *_, sample_tasks in plan.samples for task in sample_tasks})
    return RunSummary(
        run_dir,
        run_id,
        results,
        total,
        len(tasks),
        time.perf_counter() - started,
        colour_notes,
        plan.problems,
    )


def _colour_notes(samples, colour: str) -> dict[str, str]:
    """Per dataset, how colour was fused (only where fusebench fused) and how it was scored."""
    notes: dict[str, dict[str, None]] = {}
    for dataset, sample, _, tasks in samples:
        found = notes.setdefault(dataset.label, {})
        origins = {task.origin for task in tasks}
        if FUSED in origins:
            found[colour_note(sample.sources)] = None
        if any(is_colour(source) for source in sample.sources) or EXTERNAL in origins:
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
    """An exclusive lock on a run directory (released by the OS if the process is killed)."""

    def __init__(self, run_dir: Path):
        self.path = run_dir / LOCK_NAME
        self.handle = None

    def __enter__(self) -> _RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.handle = open(self.path, "a+")
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return self
        try:
            fcntl.flock(self.handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.handle.close()
            raise FuseBenchError(f"{self.path.parent} is in use by another fusebench run") from None
        return self

    def __exit__(self, *exc: Any) -> None:
        self.handle.close()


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
    suite: Suite, run_dir: Path, colour_notes: dict[str, str], results: list[dict[str, Any]]
) -> None:
    """suite.json: what each label stands for and what each configuration's plugin was.

    What each label stands for (labels may be chosen freely) and, for every configuration, what its
    plugin was when the run was made (a metric's direction, kind, range, citation and summary; each
    plugin's module, distribution and version), so that reports render the run as it was, without
    the registry; the colour mode and notes, and what the ``[[results]]`` patterns found.
    """
    manifest = {
        "suite": suite.name,
        "source": suite.source,
        "output": suite.output,
        "plugins": list(suite.plugins),
        "fusebench": __version__,
        "datasets": [describe_config(c, DATASETS) for c in suite.datasets],
        "algorithms": [describe_config(c, ALGORITHMS) for c in suite.algorithms],
        "metrics": [describe_config(c, METRICS) for c in suite.metrics],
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
    return {
        "label": config.label,
        "name": config.name,
        "variant": config.variant,
        "params": dict(config.params),
        **about,
        **provider(plugin),
    }


def write_results(results: pd.DataFrame, path: str | Path) -> Path:
    """Write a results table as CSV atomically; NaN is written as ``nan``, infinity as ``inf``."""
    return write_bytes(Path(path), results.to_csv(index=False, na_rep="nan").encode())
