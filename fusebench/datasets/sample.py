"""The unit every dataset yields."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import FuseBenchError, PluginError, SampleProblems, first_of
from ..images import read_only


@dataclass
class Sample:
    """One fusion problem.

    Attributes
    ----------
    id : str
        Stable identifier within its dataset (e.g. ``"camera/halves"``).
    sources : list of ndarray
        Two or more float64 images of one H × W in their native scale; empty when the sample
        brings ready-made images to score instead (``meta["candidates"]``).
    reference : ndarray or None
        Ground-truth fused image, when the dataset has one.
    data_range : float
        255, 65535 or 1.0.
    source_names : tuple of str
        Modality or role of each source (``("visible", "infrared")``, ``("near", "far")``).
    meta : dict
        Anything else the generator knows: ground-truth masks, parameters, achieved RMSE.
        ``meta["candidates"]`` (label → image) holds images to score as if fused, with no fusion
        (the equal-RMSE distortion set). ``meta["target_mask"]`` (bool, H × W) is the ground-truth
        target region that target metrics score against. A study whose algorithms fuse other
        images than those they are scored against gives them as ``meta["fusion_sources"]``, and
        ``meta["crop"]`` (pixels) is cut from every side of the fused image before it is scored
        (the misregistration study: :mod:`fusebench.studies.robustness`).
    """

    id: str
    sources: list[np.ndarray]
    reference: np.ndarray | None = None
    data_range: float = 255.0
    source_names: tuple[str, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def fusion_sources(self) -> list[np.ndarray]:
        """What algorithms fuse: ``meta["fusion_sources"]``, else the sources."""
        return self.meta.get("fusion_sources", self.sources)

    @property
    def crop(self) -> int:
        """Pixels cut from every side of a fused image before scoring (``meta["crop"]``, 0)."""
        return int(self.meta.get("crop", 0))

    def cropped(self, fused: np.ndarray) -> np.ndarray:
        """``fused`` with :attr:`crop` pixels cut from every side."""
        margin = self.crop
        return fused[margin:-margin, margin:-margin] if margin else fused

    @property
    def target_mask(self) -> np.ndarray | None:
        """The ground-truth target region (``meta["target_mask"]``), or None."""
        return self.meta.get("target_mask")

    def __post_init__(self) -> None:
        if not self.source_names:
            self.source_names = tuple(f"source{i + 1}" for i in range(len(self.sources)))

    def read_only(self) -> Sample:
        """A copy of the sample with read-only views of its images, for plugins (no array copied).

        The sources, reference, target mask, fusion sources and candidate images, so that no
        plugin can change what the next one sees; the sample itself stays as it is.
        """
        meta = dict(self.meta)
        for key in ("target_mask", "fusion_sources", "candidates"):
            if key in meta:
                meta[key] = _read_only(meta[key])
        return replace(
            self,
            sources=_read_only(self.sources),
            reference=_read_only(self.reference),
            meta=meta,
        )


def _read_only(value: Any) -> Any:
    """Read-only views of an array, or of the arrays of a list or dict; anything else as it is."""
    if isinstance(value, np.ndarray):
        return read_only(value)
    if isinstance(value, list):
        return [_read_only(item) for item in value]
    if isinstance(value, dict):
        return {key: _read_only(item) for key, item in value.items()}
    return value


def checked_samples(name: str, produce: Callable[[], Iterable[Any]]) -> Iterator[Sample]:
    """The samples of a dataset plugin one at a time; its faults as one-line errors naming it.

    Parameters
    ----------
    name : str
        The dataset's ``name:variant``, for the messages.
    produce : callable
        Calls the plugin's function: ``produce()`` returns its samples (a generator runs as the
        samples are taken).

    Yields
    ------
    Sample

    Raises
    ------
    FuseBenchError
        The dataset's own errors (a missing folder, a :class:`~fusebench.errors.SampleProblems`
        after the samples it accepts), as they are.
    PluginError
        It raised any other exception (or called ``sys.exit``), yielded something that is not a
        :class:`Sample`, or gave two samples one id (results are keyed by sample id; found when
        the samples are all taken).
    """
    ids: Counter[str] = Counter()
    try:
        for sample in produce():
            if not isinstance(sample, Sample):
                raise PluginError(
                    f"dataset plugin {name} yielded a {type(sample).__name__}, not a "
                    f"fusebench.Sample"
                )
            ids[str(sample.id)] += 1  # the id as the store keeps it
            yield sample
    except FuseBenchError:
        raise
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - a plugin's error of any type
        raise dataset_fault(name, exc, f"after {ids.total()} sample(s)") from None
    repeated = [f"{id_!r} ({count} times)" for id_, count in ids.items() if count > 1]
    if repeated:
        raise PluginError(
            f"dataset plugin {name} yielded duplicate sample ids: {first_of(repeated)} "
            f"(every sample needs its own id)"
        )


def dataset_fault(name: str, exc: BaseException, when: str) -> PluginError:
    """The one-line error of a dataset plugin that raised ``exc`` (``when``: "after 2 samples")."""
    why = " ".join(str(exc).split())
    what = f"{type(exc).__name__}: {why}" if why else type(exc).__name__
    if isinstance(exc, SystemExit):
        what = f"it called sys.exit({exc.code!r})"
    return PluginError(f"dataset plugin {name} failed {when}: {what}")


def collect_samples(name: str, produce: Callable[[], Iterable[Any]]) -> list[Sample]:
    """:func:`checked_samples` as a list.

    A :class:`~fusebench.errors.SampleProblems` raised after some samples were yielded holds
    them in its ``accepted``, as it does for a loader that returns a list.
    """
    samples: list[Sample] = []
    try:
        samples.extend(checked_samples(name, produce))
    except SampleProblems as exc:
        if exc.general or not samples:
            raise
        raise exc.renamed(str(exc), exc.dataset, samples + exc.accepted) from None
    return samples
