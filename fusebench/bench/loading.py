"""How a worker reads the sample of a chunk: by its id, from the dataset as the worker sees it.

The driver plans from each sample's id and digest and sends no pixels; a worker holds one dataset
at a time (that of its last chunk) and reads the samples it is given:

- from a :class:`~fusebench.datasets.listed.ListedSamples` (the built-in disk datasets), each
  sample alone;
- from any other dataset, by taking its samples in order up to the one asked for. The local pool
  hands out chunks in plan order, so a worker's ids come in the dataset's order and one pass
  serves them all; an id behind the last one taken starts the dataset again.

Either way the worker holds the sample it runs and no other.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable
from functools import partial
from typing import Any, TypeVar

from ..datasets.listed import ListedSamples
from ..datasets.sample import Sample, dataset_fault
from ..errors import FuseBenchError
from ..registry import DATASETS
from .selection import accepted_stream
from .suite_config import PluginConfig

_T = TypeVar("_T")


class DatasetReader:
    """Reads samples of one dataset by id (module docstring).

    Parameters
    ----------
    config : PluginConfig
        The dataset and its parameters, as the suite gives them.
    """

    def __init__(self, config: PluginConfig):
        plugin = DATASETS.get(config.key)
        self.name = plugin.key
        self.produce: Callable[[], Iterable[Any]] = partial(
            plugin.func, **plugin.bind(config.params)
        )
        first = self._guarded(self.produce, "when called")
        self.loaders = first.sample_loaders() if isinstance(first, ListedSamples) else None
        # the first pass takes the samples of the call above (a loader returning a list has
        # read them all already)
        self.stream = accepted_stream(self.name, lambda: first, [])
        self.taken: set[str] = set()  # the ids the stream has passed
        self.lock = threading.Lock()  # a dask worker may run chunks in several threads

    def read(self, sample_id: str) -> Sample:
        """The sample ``sample_id``.

        Raises
        ------
        FuseBenchError
            The dataset has no such sample (or rejects it); its loader's errors as they are.
        """
        if self.loaders is not None:
            load = self.loaders.get(sample_id)
            if load is None:
                raise _missing(sample_id)
            return self._guarded(load, f"reading sample {sample_id}")
        with self.lock:
            if sample_id in self.taken:  # behind: start again
                self._restart()
            try:
                for sample in self.stream:
                    self.taken.add(sample.id)
                    if sample.id == sample_id:
                        return sample
            except BaseException:
                self._restart()  # the stream is dead after its dataset's error
                raise
            self._restart()
            raise _missing(sample_id)

    def _guarded(self, call: Callable[[], _T], when: str) -> _T:
        """``call()``; a plugin's fault as one error naming the dataset, as when iterating it."""
        try:
            return call()
        except FuseBenchError:
            raise
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - a plugin's error of any type
            raise dataset_fault(self.name, exc, when) from None

    def _restart(self) -> None:
        # a suite that skips rejected samples never sends a worker one of them
        self.stream, self.taken = accepted_stream(self.name, self.produce, []), set()


def _missing(sample_id: str) -> FuseBenchError:
    return FuseBenchError(f"the worker's copy of the dataset has no sample {sample_id}")


_readers: dict[str, DatasetReader] = {}  # the last dataset this worker process read
_readers_lock = threading.Lock()


def dataset_reader(config: PluginConfig) -> DatasetReader:
    """The worker's reader of the dataset ``config`` (one dataset at a time per process)."""
    cache_key = f"{config.key} {config.params_json}"
    with _readers_lock:
        if cache_key not in _readers:
            _readers.clear()
            _readers[cache_key] = DatasetReader(config)
        return _readers[cache_key]
