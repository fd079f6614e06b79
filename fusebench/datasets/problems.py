"""Collecting a loader's problems per sample, so that one error reports them all.

A loader adds each problem it finds with the sample it belongs to (or none: a pattern matching no
file), yields the samples that have none, and at the end raises every problem in one
:class:`~fusebench.errors.SampleProblems` (``"<loader> <root>: 3 problems: a; b; c"``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from ..errors import SampleProblems
from .sample import Sample


class Problems:
    """Problems found while loading a dataset, in the order found, each of one sample or of none.

    Examples
    --------
    >>> problems = Problems()
    >>> problems.append("ir/*.png matches no file")
    >>> problems.add("size mismatch in b: ...", sample="b")
    >>> problems.rejects("b"), problems.rejects("a"), problems.general
    (True, False, ['ir/*.png matches no file'])
    """

    def __init__(self) -> None:
        self.messages: list[str] = []
        self.general: list[str] = []
        self.rejected: dict[str, list[str]] = {}

    def add(self, message: str, sample: str | None = None) -> None:
        """Record ``message``, a problem of ``sample`` (None: of no single sample)."""
        self.messages.append(message)
        if sample is None:
            self.general.append(message)
        else:
            self.rejected.setdefault(sample, []).append(message)

    def append(self, message: str) -> None:
        """Record a problem of no single sample (so that a list's users can take this instead)."""
        self.add(message)

    def extend(self, messages: Iterable[str], sample: str | None = None) -> None:
        """Record several problems of ``sample`` (None: of no single sample)."""
        for message in messages:
            self.add(message, sample)

    def copy(self) -> Problems:
        """A new collection holding the problems found so far."""
        problems = Problems()
        problems.messages = list(self.messages)
        problems.general = list(self.general)
        problems.rejected = {sample: list(found) for sample, found in self.rejected.items()}
        return problems

    def rejects(self, sample: str) -> bool:
        """Whether ``sample`` has a problem."""
        return sample in self.rejected

    def __bool__(self) -> bool:
        return bool(self.messages)

    def raise_if_any(self, dataset: str, where: str, accepted: Sequence[Sample] = ()) -> None:
        """Raise every problem as one :class:`SampleProblems` of ``dataset``.

        The message is ``"<dataset> <where>: 2 problems: a; b"``. A loader that yields its samples
        has yielded those without a problem before; one that builds a list passes them as
        ``accepted`` (:func:`~fusebench.datasets.sample.collect_samples` adds the yielded ones).
        """
        if not self.messages:
            return
        messages = list(dict.fromkeys(self.messages))
        count = f"{len(messages)} problem{'s' * (len(messages) > 1)}"
        raise SampleProblems(
            f"{dataset} {where}: {count}: " + "; ".join(messages),
            dataset=dataset,
            rejected=self.rejected,
            general=self.general,
            accepted=[] if self.general else list(accepted),
        )
