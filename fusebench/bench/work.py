"""What a worker does with a chunk: fuse, score, encode the image to keep; report every outcome.

This runs in worker processes (local pool or dask workers) and never touches the run's store:
it returns :class:`TaskResult` objects, which the driver alone records. Any exception of a plugin
becomes a failed task or score with its message; nothing here stops the run.
"""

from __future__ import annotations

import hashlib
import math
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from ..api import fuse, score
from ..datasets.results import file_hash, read_result
from ..datasets.sample import Sample
from ..errors import FuseBenchError
from ..images import encode_image, output_image, read_image, read_only
from ..metrics.features import FeatureCache
from ..metrics.phase_congruency import THREADS_VARIABLE
from ..plugin_imports import import_plugins
from .align import align_sample
from .loading import dataset_reader
from .plan import Chunk, Task, sample_digest

OK, FAILED = "ok", "failed"


@dataclass
class ScoreResult:
    """The outcome of one score: its value (None when failed), time, status and error."""

    key: str
    value: float | None
    seconds: float
    status: str
    error: str | None = None


@dataclass
class TaskResult:
    """The outcome of one task: fused-image record and one :class:`ScoreResult` per score.

    ``image`` holds the encoded file to keep (None when not kept, reused or failed);
    ``reused`` says the kept image of an earlier run was read instead of fusing; ``error`` is
    the reason when the fused image could not be made; ``registration`` the transforms found
    when the suite registers its samples (:func:`~fusebench.bench.align.align_sample`).
    """

    key: str
    scores: list[ScoreResult]
    fusion_seconds: float = 0.0
    image: bytes | None = None
    image_hash: str | None = None
    reused: bool = False
    error: str | None = None
    started: float = field(default_factory=time.time)
    registration: list[dict[str, Any]] | None = None

    @property
    def failed(self) -> bool:
        """True when the fused image could not be made or any score failed."""
        return self.error is not None or any(s.status != OK for s in self.scores)

    @property
    def seconds(self) -> float:
        """Time spent on the task: fusion plus every score."""
        return self.fusion_seconds + sum(s.seconds for s in self.scores)


@dataclass(frozen=True)
class Running:
    """A local worker's word to the driver that a task's metric starts (for a timeout's message)."""

    metric: str


def failed_task(task: Task, reason: str) -> TaskResult:
    """A task that produced nothing: every score failed with ``reason``."""
    return TaskResult(
        task.key,
        [ScoreResult(job.key, None, 0.0, FAILED, reason) for job in task.scores],
        error=reason,
    )


def run_chunk(chunk: Chunk, on_metric: Callable[[str], None] | None = None) -> Iterator[TaskResult]:
    """Run a chunk's tasks in order: one result per task, in order, whatever happens.

    ``on_metric(label)`` is called as each score starts (the local pool's driver then knows what
    a task that times out was running).
    """
    # One thread per worker, for phase congruency (FUSEBENCH_THREADS) and BLAS alike: the
    # workers are the parallelism (BLAS threads that spin while waiting would take the other
    # workers' cores), and results must not depend on how many workers there are.
    os.environ[THREADS_VARIABLE] = "1"
    try:
        import_plugins(chunk.plugins)
        sample = _load_sample(chunk)
        _limit_blas_threads()
        registration = None
        if chunk.register and len(sample.sources) > 1:
            sample, registration = align_sample(sample)
        sample = sample.read_only()  # no plugin can change what the chunk's next tasks see
    except Exception as exc:  # noqa: BLE001 - a plugin's error of any type is a failed task
        reason = f"dataset {chunk.dataset.label}, sample {chunk.sample_id}: {describe(exc)}"
        for task in chunk.tasks:
            yield failed_task(task, reason)
        return
    features = FeatureCache()  # the sources' features: computed once for the whole chunk
    for task in chunk.tasks:
        result = run_task(task, sample, chunk, features, on_metric)
        result.registration = registration
        yield result


_blas_limited = False


def _limit_blas_threads() -> None:
    """One BLAS thread from now on in this (worker) process: once, it takes milliseconds.

    Called after the plugins are imported, so that the BLAS libraries they load are limited too.
    """
    global _blas_limited
    if not _blas_limited:
        threadpool_limits(limits=1)
        _blas_limited = True


def execute_chunk(chunk: Chunk) -> list[TaskResult]:
    """:func:`run_chunk`'s results as a list (what a dask task returns)."""
    return list(run_chunk(chunk))


def run_task(
    task: Task,
    sample: Sample,
    chunk: Chunk,
    features: FeatureCache,
    on_metric: Callable[[str], None] | None = None,
) -> TaskResult:
    """Make the task's fused image, encode it if kept, and compute each score.

    ``on_metric(label)`` is called before each score, as in :func:`run_chunk`.

    The image is fused, or read back (kept by an earlier run), or taken from the candidate or result
    file.
    """
    started = time.time()
    clock = time.perf_counter()
    try:
        image, reused = _fused(task, sample, chunk)
        # read-only: no metric can change what the next one scores (one view for all of them)
        view = read_only(output_image(image, sample.data_range, chunk.output))
        encoded = None
        if task.image_path is not None and not reused:
            encoded = encode_image(
                image, sample.data_range, Path(task.image_path).suffix, name=task.image_path
            )
    except Exception as exc:  # noqa: BLE001
        result = failed_task(task, f"{task.label}: {describe(exc)}")
        result.fusion_seconds = time.perf_counter() - clock
        return result
    result = TaskResult(
        task.key,
        [],
        time.perf_counter() - clock,
        encoded,
        hashlib.sha256(encoded).hexdigest() if encoded is not None else None,
        reused,
        started=started,
    )
    for job in task.scores:
        if on_metric is not None:
            on_metric(job.metric.label)
        clock = time.perf_counter()
        try:
            value = score(
                job.metric.key,
                view,
                sources=sample.sources or None,
                reference=sample.reference,
                target_mask=sample.target_mask,
                data_range=sample.data_range,
                colour=chunk.colour,
                features=features,
                **job.metric.params,
            )
            if math.isnan(value):
                raise FuseBenchError("the metric returned NaN")
        except Exception as exc:  # noqa: BLE001
            result.scores.append(
                ScoreResult(
                    job.key,
                    None,
                    time.perf_counter() - clock,
                    FAILED,
                    f"{job.metric.key} of {task.label}: {describe(exc)}",
                )
            )
        else:
            result.scores.append(ScoreResult(job.key, value, time.perf_counter() - clock, OK))
    return result


def _fused(task: Task, sample: Sample, chunk: Chunk) -> tuple[np.ndarray, bool]:
    """The task's image and whether it is the kept file of an earlier run."""
    # a task that keeps no image (keep_fused changed since) has no path to read it back from
    if task.stored_hash is not None and task.image_path is not None:
        path = Path(chunk.run_dir, task.image_path)
        try:
            intact = hashlib.sha256(path.read_bytes()).hexdigest() == task.stored_hash
        except OSError:
            intact = False  # e.g. a dask worker that does not see the run directory
        if intact:
            return read_image(path)[0], True
    if task.result_file is not None:
        if file_hash(task.result_file) != task.result_hash:
            raise FuseBenchError(f"{task.result_file} changed since the run was planned; run again")
        return read_result(task.result_file, sample), False
    if task.algorithm is None:
        return np.asarray(sample.meta["candidates"][task.label], dtype=np.float64), False
    fused = fuse(sample.fusion_sources, task.algorithm.key, **task.algorithm.params)
    return sample.cropped(fused), False


def _load_sample(chunk: Chunk) -> Sample:
    """The chunk's sample, read by id from the dataset as this worker sees it."""
    sample = dataset_reader(chunk.dataset).read(chunk.sample_id)
    if sample_digest(sample) != chunk.sample_digest:
        raise FuseBenchError(
            "the worker's copy of the sample differs from the driver's (datasets "
            "must be the same files on every worker)"
        )
    return sample


def describe(exc: BaseException) -> str:
    """An exception as one line: fusebench's own errors by message, others with their type."""
    message = " ".join(str(exc).split())
    if isinstance(exc, FuseBenchError):
        return message
    return f"{type(exc).__name__}: {message}" if message else type(exc).__name__
