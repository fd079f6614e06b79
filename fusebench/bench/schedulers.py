"""Where chunks run: a local pool of worker processes, or a dask.distributed cluster.

Both take the chunks and hand every :class:`~fusebench.bench.work.TaskResult` to a callback in the
driver as it arrives; only the driver writes the store.

The local pool gives each worker process one chunk at a time over a pipe and receives one result
per task, and a word as each of its metrics starts. A task's clock starts with the previous result
(or the chunk's assignment), so the driver enforces the per-task timeout: a worker whose task runs
past it, or that dies (a crash, a kill, running out of memory), is replaced; that task is recorded
as failed, named by the metric it was running if it was scoring ("ssim of laplacian: timed out
after 900 s"), and the rest of its chunk goes back to the queue.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import replace
from multiprocessing.connection import Connection, wait
from typing import TYPE_CHECKING, TypeAlias

from ..errors import FuseBenchError
from .plan import Chunk, Task
from .work import Running, TaskResult, execute_chunk, failed_task, run_chunk

if TYPE_CHECKING:  # the fork contexts exist on POSIX only
    from multiprocessing.context import ForkContext, ForkServerContext, SpawnContext

    _Context: TypeAlias = ForkContext | ForkServerContext | SpawnContext

SCHEDULERS = ("local", "dask-local", "dask")
ResultCallback = Callable[[TaskResult], None]
STOP_GRACE_SECONDS = 2.0
# the built-in plugins, imported once in the fork server rather than in every worker
PRELOADED = ("fusebench.algorithms", "fusebench.metrics", "fusebench.datasets")


def _worker_main(connection: Connection) -> None:
    """A local worker: run the chunks it receives until told to stop or the driver is gone."""
    exit_with_the_parent()
    try:
        while True:
            chunk = connection.recv()
            if chunk is None:
                return
            for result in run_chunk(chunk, lambda label: connection.send(Running(label))):
                connection.send(result)
    except (EOFError, BrokenPipeError, KeyboardInterrupt):
        return  # the driver stopped or was killed


def exit_with_the_parent() -> None:
    """End this child process as soon as its parent is gone, even in the middle of a task.

    A daemon thread waits on the sentinel multiprocessing hands a child, a pipe whose other end
    only the parent (and children forked after this one, which end the same way) holds: it
    becomes readable when the parent exits or is killed. Without it a child of a killed parent
    would wait for work forever.
    """
    parent = multiprocessing.parent_process()

    def wait_for_the_parent() -> None:
        if parent is not None:
            wait([parent.sentinel])
            os._exit(1)

    threading.Thread(target=wait_for_the_parent, daemon=True).start()


class _Worker:
    """The driver's handle on one worker process and the chunk it is running."""

    def __init__(self, context: _Context) -> None:
        self.connection, child = context.Pipe()
        self.process = context.Process(target=_worker_main, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.chunk: Chunk | None = None
        self.left: list[Task] = []  # tasks of the chunk without a result yet; the first runs
        self.deadline = 0.0  # when the running task times out
        self.metric: str | None = None  # the running task's metric, once it is scoring

    def assign(self, chunk: Chunk) -> None:
        self.chunk, self.left, self.metric = chunk, list(chunk.tasks), None
        try:
            self.connection.send(chunk)
        except OSError:
            pass  # the process is gone: the pipe reads as closed and the loop replaces it

    def stop(self) -> None:
        try:
            self.connection.send(None)
        except OSError:
            pass
        self.process.join(STOP_GRACE_SECONDS)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.connection.close()


class LocalScheduler:
    """A pool of ``workers`` processes with a per-task ``timeout`` in seconds."""

    name = "local"

    def __init__(self, workers: int, timeout: float):
        self.workers, self.timeout = workers, timeout

    def run(self, chunks: Sequence[Chunk], on_result: ResultCallback) -> None:
        """Run ``chunks`` in the worker pool, handing each task's result to ``on_result``."""
        queue = deque(chunks)
        context = _start_context()
        pool = [_Worker(context) for _ in range(min(self.workers, len(queue)))]
        try:
            for worker in pool:
                self._assign(worker, queue)
            while any(w.left for w in pool):
                busy = [w for w in pool if w.left]
                wait_for = max(0.0, min(w.deadline for w in busy) - time.monotonic())
                ready = wait([w.connection for w in busy], wait_for)
                for index, worker in enumerate(pool):
                    if not worker.left:
                        continue
                    if worker.connection in ready:
                        try:
                            result = worker.connection.recv()
                        except (EOFError, OSError):
                            worker.process.join(STOP_GRACE_SECONDS)  # for its exit code
                            reason = (
                                f"the worker process died (exit code {worker.process.exitcode})"
                            )
                        else:
                            if isinstance(result, Running):  # the task's clock runs on
                                worker.metric = result.metric
                                continue
                            worker.left.pop(0)
                            worker.metric = None
                            worker.deadline = time.monotonic() + self.timeout
                            if not worker.left:
                                self._assign(worker, queue)  # first: the worker goes on
                            on_result(result)
                            continue
                    elif time.monotonic() > worker.deadline:
                        reason = f"timed out after {self.timeout:g} s"
                    else:
                        continue
                    pool[index] = self._replace(worker, reason, queue, on_result, context)
                    self._assign(pool[index], queue)
        finally:
            for worker in pool:
                worker.stop()

    def _assign(self, worker: _Worker, queue: deque[Chunk]) -> None:
        if queue:
            worker.assign(queue.popleft())
            worker.deadline = time.monotonic() + self.timeout

    def _replace(
        self,
        worker: _Worker,
        reason: str,
        queue: deque[Chunk],
        on_result: ResultCallback,
        context: _Context,
    ) -> _Worker:
        """Fail the worker's current task, requeue the rest of its chunk, start a new worker.

        The current task is the first without a result (its clock started with the previous
        result, or the chunk's assignment), so every lost worker fails one task: whatever
        killed it cannot kill worker after worker.
        """
        worker.process.kill()
        worker.process.join()
        worker.connection.close()
        failed, *rest = worker.left
        # a task stopped while scoring is named by its metric: the fusion was done
        running = failed.label if worker.metric is None else f"{worker.metric} of {failed.label}"
        on_result(failed_task(failed, f"{running}: {reason}"))
        if rest:
            assert worker.chunk is not None  # tasks are left only of an assigned chunk
            queue.appendleft(replace(worker.chunk, tasks=tuple(rest)))
        return _Worker(context)


def _start_context() -> _Context:
    """How worker processes start.

    ``fork`` where it is safe — on Linux, from a process with a single thread — starts a worker
    in milliseconds with everything the driver imported and loaded; otherwise ``forkserver``
    (fusebench and the built-in plugins imported once, in the server: about as long as the
    driver's own start-up), or ``spawn`` where neither exists.
    """
    methods = multiprocessing.get_all_start_methods()
    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    if "forkserver" in methods:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["fusebench.bench.work", *PRELOADED])
        return context
    return multiprocessing.get_context("spawn")


class DaskScheduler:
    """Chunks as tasks of a dask.distributed cluster: at ``address``, or a new LocalCluster.

    The per-task timeout is not enforced here: dask cannot interrupt a running task. A worker
    lost while running a chunk fails that chunk's tasks (after dask's own retries).
    """

    def __init__(self, address: str | None, workers: int):
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise FuseBenchError(
                "the dask schedulers need dask.distributed: pip install 'fusebench[dask]'"
            ) from None
        self.address, self.workers = address, workers
        self.name = "dask" if address else "dask-local"

    def run(self, chunks: Sequence[Chunk], on_result: ResultCallback) -> None:
        """Run ``chunks`` on the dask cluster, handing each task's result to ``on_result``."""
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        if self.address is None:
            cluster = LocalCluster(
                n_workers=self.workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
        try:
            with Client(cluster if cluster is not None else self.address) as client:
                futures = {
                    client.submit(execute_chunk, chunk, pure=False): chunk for chunk in chunks
                }
                for future in as_completed(futures):
                    chunk = futures[future]
                    try:
                        results: list[TaskResult] = future.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker
                        results = [
                            failed_task(t, f"{t.label}: dask: {type(exc).__name__}: {exc}")
                            for t in chunk.tasks
                        ]
                    for result in results:
                        on_result(result)
        except OSError as exc:
            raise FuseBenchError(
                f"cannot reach the dask scheduler at {self.address}: {exc}"
            ) from None
        finally:
            if cluster is not None:
                cluster.close()


def make_scheduler(
    kind: str, workers: int, timeout: float, address: str | None
) -> LocalScheduler | DaskScheduler:
    """The scheduler for ``--scheduler kind`` (see :data:`SCHEDULERS`)."""
    if kind == "local":
        if address:
            raise FuseBenchError("--address is for --scheduler dask")
        return LocalScheduler(workers, timeout)
    if kind == "dask-local":
        if address:
            raise FuseBenchError(
                "--address is for --scheduler dask; dask-local starts its own cluster"
            )
        return DaskScheduler(None, workers)
    if kind == "dask":
        if not address:
            raise FuseBenchError(
                "--scheduler dask needs --address tcp://HOST:PORT of a running dask scheduler"
            )
        return DaskScheduler(address, workers)
    raise FuseBenchError(f"unknown scheduler {kind!r}; valid: {', '.join(SCHEDULERS)}")
