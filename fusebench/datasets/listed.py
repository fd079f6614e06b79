"""Samples listed by id before any is read: a dataset whose workers read one sample alone.

A dataset function returns its samples (a list, or a generator that yields them one at a time).
A run's driver takes them in order, keeps what it plans with and drops the pixels; each worker
then needs only the samples of its chunks. By default a worker takes the dataset's samples in
order up to the one it needs (the samples before are read and dropped). A loader that can list
its ids without reading the files returns a :class:`ListedSamples` instead, and workers read the
samples they need and no other (docs/plugins.md, "Datasets larger than memory").
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from functools import partial

from ..errors import InputError
from .problems import Problems
from .sample import Sample

# read(sample id, problems): the sample, or None with what is wrong with it added to problems
Reader = Callable[[str, Problems], "Sample | None"]


@dataclass(frozen=True)
class ListedSamples:
    """A dataset's sample ids, in its order, and how to read each sample on its own.

    Iterating reads every sample in order, yields those without problems and then raises every
    problem (those of the listing first) as one :class:`~fusebench.errors.SampleProblems` of
    ``dataset`` (:meth:`~fusebench.datasets.problems.Problems.raise_if_any`).

    Attributes
    ----------
    ids : sequence of str
        The sample ids, in the dataset's order (those the loader will reject included).
    read : callable
        ``read(sample_id, problems)``: the sample, or None having added its problems to
        ``problems`` (:class:`~fusebench.datasets.problems.Problems`: ``problems.add(message,
        sample=sample_id)``).
    dataset : str
        The loader's name, for the error.
    where : str
        Where it read (its root), for the error.
    listed : Problems
        What listing found: problems of no single sample, and of samples it rejects unread.

    Examples
    --------
    >>> import numpy as np
    >>> def read(sample_id, problems):
    ...     return Sample(sample_id, [np.zeros((2, 2)), np.ones((2, 2))])
    >>> listed = ListedSamples(("a", "b"), read, "toy", "here")
    >>> [sample.id for sample in listed], listed.sample_loaders()["b"]().id
    (['a', 'b'], 'b')
    """

    ids: Sequence[str]
    read: Reader
    dataset: str
    where: str = ""
    listed: Problems = field(default_factory=Problems)

    def __iter__(self) -> Iterator[Sample]:
        problems = self.listed.copy()
        for sample_id in self.ids:
            sample = self.read(sample_id, problems)
            if sample is not None and not problems.general:  # nothing is taken past those
                yield sample
        problems.raise_if_any(self.dataset, self.where)

    def sample_loaders(self) -> dict[str, Callable[[], Sample]]:
        """Sample id → a function reading that sample alone (raising its problems)."""
        return {sample_id: partial(self._read_one, sample_id) for sample_id in self.ids}

    def converted(self, convert: Callable[[Sample], Sample], dataset: str) -> ListedSamples:
        """The same samples, each passed through ``convert``, named ``dataset`` in errors."""

        def read(sample_id: str, problems: Problems) -> Sample | None:
            sample = self.read(sample_id, problems)
            return None if sample is None else convert(sample)

        return replace(self, read=read, dataset=dataset)

    def _read_one(self, sample_id: str) -> Sample:
        problems = self.listed.copy()
        sample = self.read(sample_id, problems)
        if sample is None or problems.general:
            found = (
                problems.general
                + self.listed.rejected.get(sample_id, [])
                + problems.messages[len(self.listed.messages) :]  # those of reading it
            )
            listing = "; ".join(dict.fromkeys(found))
            raise InputError(f"{self.dataset} {self.where}: sample {sample_id}: {listing}")
        return sample
