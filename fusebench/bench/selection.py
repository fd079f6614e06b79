"""Which samples of a dataset a suite runs: ``samples``, ``exclude``, ``limit``, ``skip_invalid``.

Keys of a suite's ``[[datasets]]`` table beside the dataset's parameters (docs/running.md,
"Choosing samples"); a dataset that takes a parameter of one of these names (``tno``'s
``exclude``, ``misregistered``'s ``samples``) gets the key as that parameter instead.

``samples = ["id", …]``
    Only these samples, in the dataset's order.
``exclude = ["id", …]``
    Every sample but these; ids the loader rejects may be named too, and the run then goes on
    without them.
``limit = N``
    The first N samples (after ``samples`` and ``exclude``).
``skip_invalid = true``
    Samples the loader rejects (a pair of mismatched size, an unreadable file) are left out and
    reported (a warning line, the run summary, the run's provenance) instead of failing the run.

The suite file is checked when it is read; ids are checked against the dataset when it is loaded,
by ``fusebench validate`` and ``fusebench run`` alike (:class:`SelectedSamples`).
"""

from __future__ import annotations

import difflib
import json
from collections.abc import Callable, Container, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

from ..datasets.sample import Sample, checked_samples
from ..errors import FuseBenchError, SampleProblems, first_of
from ..registry import DATASETS

SELECTION_KEYS = ("samples", "exclude", "limit", "skip_invalid")


@dataclass(frozen=True)
class SampleSelection:
    """The samples a suite takes of one dataset (module docstring); the default takes them all.

    Attributes
    ----------
    samples : tuple of str
        Sample ids to keep (empty: every sample).
    exclude : tuple of str
        Sample ids to leave out.
    limit : int or None
        Keep at most this many samples.
    skip_invalid : bool
        Leave out the samples the loader rejects instead of failing.
    """

    samples: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    limit: int | None = None
    skip_invalid: bool = False

    def __bool__(self) -> bool:
        return self != SampleSelection()

    @property
    def names_samples(self) -> bool:
        """Whether the selection names sample ids (which only loading the dataset can check)."""
        return bool(self.samples or self.exclude)

    def describe(self) -> dict[str, Any]:
        """The keys that differ from the default, as the suite file gives them."""
        given: dict[str, Any] = {
            "samples": list(self.samples),
            "exclude": list(self.exclude),
            "limit": self.limit,
            "skip_invalid": self.skip_invalid,
        }
        return {key: value for key, value in given.items() if value not in ([], None, False)}


def split_selection(
    given: Mapping[str, Any], takes: Container[str]
) -> tuple[SampleSelection, dict[str, Any], list[tuple[str, str]]]:
    """Split the selection keys off a ``[[datasets]]`` table's keys.

    Parameters
    ----------
    given : mapping
        The table's keys other than name, variant and label.
    takes : container of str
        The dataset's parameter names: a selection key the dataset takes stays a parameter.

    Returns
    -------
    selection : SampleSelection
    params : dict
        The other keys: the dataset's parameters.
    problems : list of (str, str)
        (key, message) for every invalid selection key.

    Examples
    --------
    >>> selection, params, problems = split_selection({"limit": 2, "size": 64}, ["size"])
    >>> selection.limit, params, problems
    (2, {'size': 64}, [])
    >>> split_selection({"limit": 0}, [])[2]
    [('limit', 'limit must be a positive whole number of samples, got 0')]
    """
    chosen = {key: value for key, value in given.items() if key in SELECTION_KEYS}
    chosen = {key: value for key, value in chosen.items() if key not in takes}
    params = {key: value for key, value in given.items() if key not in chosen}
    problems: list[tuple[str, str]] = []
    ids = {key: _ids(key, chosen.get(key, []), problems) for key in ("samples", "exclude")}
    limit = chosen.get("limit")
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
        problems.append(
            ("limit", f"limit must be a positive whole number of samples, got {limit!r}")
        )
        limit = None
    skip = chosen.get("skip_invalid", False)
    if not isinstance(skip, bool):
        problems.append(("skip_invalid", f"skip_invalid must be true or false, got {skip!r}"))
        skip = False
    both = [sample for sample in ids["samples"] if sample in ids["exclude"]]
    if both:
        problems.append(("exclude", f"samples and exclude both name {_listed(both)}"))
    return SampleSelection(ids["samples"], ids["exclude"], limit, skip), params, problems


def _ids(key: str, value: Any, problems: list[tuple[str, str]]) -> tuple[str, ...]:
    """``value`` as a tuple of sample ids; a problem (and no ids) when it is not a list of them."""
    if not isinstance(value, list) or not all(isinstance(item, str) and item for item in value):
        problems.append((key, f"{key} must be a list of sample ids, got {value!r}"))
        return ()
    repeated = sorted({item for item in value if value.count(item) > 1})
    if repeated:
        problems.append((key, f"{key} lists {_listed(repeated)} more than once"))
    return tuple(dict.fromkeys(value))


class SelectedSamples:
    """A dataset's samples as ``selection`` takes them, each read as it is taken.

    Iterating yields them in the dataset's order, one at a time (the dataset is read once per
    iteration). What only reading every sample finds is raised at the end of the iteration,
    after the samples before it were taken: the loader's rejected samples when the selection
    neither excludes nor skips them, unknown ids, a selection that leaves no sample.

    Parameters
    ----------
    name : str
        Registered dataset, ``"name:variant"``.
    params : mapping
        Its parameters.
    selection : SampleSelection

    Attributes
    ----------
    skipped : dict of str to list of str
        Sample id → the loader's problems with it, for the samples ``skip_invalid`` left out;
        filled at the end of the iteration.

    Raises
    ------
    FuseBenchError
        When iterated: the loader's error, when it rejects samples the selection neither excludes
        nor skips (then naming the options that go on without them) or has problems no selection
        gets past; ids in ``samples`` or ``exclude`` that are no sample of the dataset (with the
        closest ids); a selection that leaves no sample.
    """

    def __init__(self, name: str, params: Mapping[str, Any], selection: SampleSelection):
        self.name, self.params, self.selection = name, params, selection
        self.skipped: dict[str, list[str]] = {}

    def __iter__(self) -> Iterator[Sample]:
        selection = self.selection
        plugin = DATASETS.get(self.name)
        produce = partial(plugin.func, **plugin.bind(self.params))
        rejections: list[SampleProblems] = []
        known, kept = [], 0
        for sample in accepted_stream(plugin.key, produce, rejections):
            known.append(sample.id)
            if self._takes(sample.id) and (selection.limit is None or kept < selection.limit):
                kept += 1
                yield sample
        rejected = rejections[0].rejected if rejections else {}
        wanted = [sample for sample in rejected if self._takes(sample)]
        if wanted and not selection.skip_invalid:
            raise FuseBenchError(f"{rejections[0]}; {_how_to_go_on(wanted)}")
        _check_ids(selection, known + list(rejected))
        if not kept:
            raise FuseBenchError(f"the selection ({_described(selection)}) leaves no sample")
        self.skipped = {sample: rejected[sample] for sample in wanted}

    def _takes(self, sample_id: str) -> bool:
        """Whether ``samples`` and ``exclude`` take the sample (``limit`` aside)."""
        return sample_id not in self.selection.exclude and (
            not self.selection.samples or sample_id in self.selection.samples
        )


def accepted_stream(
    name: str, produce: Callable[[], Iterable[Any]], rejections: list[SampleProblems]
) -> Iterator[Sample]:
    """The samples a dataset's loader accepts, one at a time, in its order.

    Parameters
    ----------
    name : str
        The dataset's ``name:variant``.
    produce : callable
        Calls the loader with its parameters (:func:`~fusebench.datasets.sample.checked_samples`).
    rejections : list
        Gets the :class:`~fusebench.errors.SampleProblems` of the samples the loader rejects
        (at the end); problems of no single sample, or of a loader the dataset's loader calls,
        are raised.
    """
    try:
        yield from checked_samples(name, produce)
    except SampleProblems as exc:
        if exc.general or exc.dataset != name.partition(":")[0]:
            raise  # a pattern matching nothing, or a loader's error passed on by another loader
        rejections.append(exc)
        yield from exc.accepted  # a loader that returns a list holds its samples there


def skipped_line(skipped: Mapping[str, Any]) -> str:
    """One line on a sample left out by ``skip_invalid`` (a :class:`~.plan.Plan`'s ``skipped``)."""
    return (
        f"dataset {skipped['dataset']}: skipped sample {skipped['sample']} (skip_invalid): "
        + "; ".join(skipped["problems"])
    )


def _how_to_go_on(rejected: Sequence[str]) -> str:
    """What to add to the dataset's table to run without the ``rejected`` samples."""
    ids = ", ".join(json.dumps(sample) for sample in rejected)
    return (
        f"to run without {'it' if len(rejected) == 1 else 'them'}, add exclude = [{ids}] or "
        "skip_invalid = true to the dataset's [[datasets]] table"
    )


def _check_ids(selection: SampleSelection, known: Sequence[str]) -> None:
    """Raise one error naming every id of ``samples`` and ``exclude`` that is not in ``known``."""
    found = set(known)
    wrong = []
    for key in ("samples", "exclude"):
        unknown = [sample for sample in getattr(selection, key) if sample not in found]
        if unknown:
            wrong.append(f"{key}: {', '.join(_unknown(sample, known) for sample in unknown)}")
    if wrong:
        raise FuseBenchError(
            f"no such sample(s): {'; '.join(wrong)} (the dataset's {len(known)} sample ids: "
            f"{first_of(list(known))})"
        )


def _unknown(sample: str, known: Sequence[str]) -> str:
    """``'id'``, with the closest known id as a suggestion."""
    close = difflib.get_close_matches(sample, known, n=1)
    return repr(sample) + (f" (did you mean {close[0]!r}?)" if close else "")


def _listed(ids: Sequence[str]) -> str:
    return ", ".join(map(repr, ids))


def _described(selection: SampleSelection) -> str:
    return ", ".join(f"{key} = {json.dumps(value)}" for key, value in selection.describe().items())
