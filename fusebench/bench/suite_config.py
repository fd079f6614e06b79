"""What a suite file becomes: its configured plugins, results patterns, problems and labels.

:mod:`fusebench.bench.suite` reads suite files into these.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..datasets.results import ResultsPattern
from ..errors import SuiteError
from .selection import SampleSelection


@dataclass(frozen=True)
class PluginConfig:
    """One configured plugin of a suite: a dataset, an algorithm configuration or a metric.

    Attributes
    ----------
    label : str
        How results and tables name this configuration, unique within its kind in a suite.
        Default: the name, with the variant when it is not the default (``rolp:toet``) and, for
        algorithms, the non-default parameters (``laplacian(levels=3,rule=consistency)``).
    name, variant : str
        The registered plugin (``variant`` always explicit, e.g. ``"default"``).
    params : dict
        The parameters that differ from the plugin's defaults, converted to the defaults' types.
    selection : SampleSelection
        For a dataset, the samples the suite takes (``samples``, ``exclude``, ``limit``,
        ``skip_invalid``; :mod:`fusebench.bench.selection`); by default all of them.
    """

    label: str
    name: str
    variant: str
    params: Mapping[str, Any]
    selection: SampleSelection = field(default_factory=SampleSelection)

    @property
    def key(self) -> str:
        """``name:variant``, the registry address."""
        return f"{self.name}:{self.variant}"

    @property
    def params_json(self) -> str:
        """The non-default parameters as compact JSON with sorted keys (``"{}"`` when none)."""
        return json.dumps(dict(self.params), sort_keys=True, separators=(",", ":"), default=str)


@dataclass(frozen=True)
class ResultsConfig:
    """One ``[[results]]`` entry of a suite: a pattern of ready-made fused images.

    Attributes
    ----------
    pattern : ResultsPattern
    datasets : tuple of str
        Labels of the datasets whose samples it serves; empty: every dataset.
    base : Path
        The folder a relative pattern is relative to (the suite file's).
    """

    pattern: ResultsPattern
    datasets: tuple[str, ...]
    base: Path

    def serves(self, dataset: str) -> bool:
        """True when these results serve the dataset labelled ``dataset``."""
        return not self.datasets or dataset in self.datasets


@dataclass(frozen=True)
class Suite:
    """A validated benchmark suite.

    Attributes
    ----------
    name : str
        Suite name.
    run_dir : Path
        Run directory (results.csv, fused/ ...).
    output : str
        ``"image"`` or ``"raw"``: what the metrics see of the fused array.
    keep_fused : frozenset of str
        Labels of the algorithm configurations whose fused images are written to disk.
    keep_all : bool
        ``keep_fused = "all"``: candidate images that samples bring are written too.
    timeout : float
        Seconds allowed per task (fusing one sample with one configuration and scoring it).
    datasets, algorithms, metrics : tuple of PluginConfig
        In the order of the suite file, parameter grids expanded. ``algorithms`` may be empty when
        every sample brings its own candidate images (``sample.meta["candidates"]``).
    source : str
        Where the suite came from (its file name), used in messages.
    content_hash : str
        SHA-256 (hex) of the suite file's bytes, or of the document as sorted JSON.
    plugins : tuple of str
        Plugin modules the suite imports: module names, or absolute paths of ``.py`` files.
    register : bool
        Align each sample's sources to its first before fusing (:mod:`fusebench.bench.align`).
    results : tuple of ResultsConfig
        Ready-made fused images to score beside (or instead of) the algorithms.
    colour : str
        ``"luminance"`` or ``"per-channel"``: how colour images are scored
        (:func:`fusebench.score`'s ``colour``).
    """

    name: str
    run_dir: Path
    output: str
    keep_fused: frozenset[str]
    keep_all: bool
    timeout: float
    datasets: tuple[PluginConfig, ...]
    algorithms: tuple[PluginConfig, ...]
    metrics: tuple[PluginConfig, ...]
    source: str
    content_hash: str
    plugins: tuple[str, ...] = ()
    register: bool = False
    results: tuple[ResultsConfig, ...] = ()
    colour: str = "luminance"

    def keeps(self, label: str) -> bool:
        """Whether the fused images of ``label`` (a configuration or a candidate) are written."""
        return self.keep_all or label in self.keep_fused


@dataclass(frozen=True)
class SuiteProblem:
    """One mistake in a suite file.

    Attributes
    ----------
    line : int or None
        1-based line of the suite file, None when the problem has no single place.
    message : str
        What is wrong, naming the entry (``algorithm #2 (laplacian): ...``).
    """

    line: int | None
    message: str

    def format(self, source: str) -> str:
        """``source:line: message`` (``source: message`` without a line)."""
        return f"{source}:{self.line}: {self.message}" if self.line else f"{source}: {self.message}"


class SuiteValidationError(SuiteError):
    """Every problem of a suite, raised at once.

    Attributes
    ----------
    source : str
        The suite file.
    problems : list of SuiteProblem
        Sorted by line; problems without a line last.
    """

    def __init__(self, source: str, problems: Sequence[SuiteProblem]):
        self.source = source
        self.problems = list(problems)
        count = len(self.problems)
        listed = "; ".join(problem.format(source) for problem in self.problems)
        super().__init__(f"{source}: {count} problem{'' if count == 1 else 's'}: {listed}")


def config_label(name: str, params: Mapping[str, Any] | None = None) -> str:
    """The label of a configuration: ``name(k=v,...)``, or ``name`` alone without parameters.

    The one way fusebench writes a configuration: suites label theirs with it, and so does
    ``fusebench robustness`` its dataset.

    Parameters
    ----------
    name : str
        What is configured, e.g. ``"laplacian"``, ``"qabf:liu2012"`` or a label given in a suite.
    params : mapping, optional
        Parameter values, written sorted by key; sequences as ``a-b``, booleans in lower case.

    Returns
    -------
    str
    """
    if not params:
        return name
    return f"{name}(" + ",".join(f"{k}={_format_value(v)}" for k, v in sorted(params.items())) + ")"


def _format_value(value: Any) -> str:
    if isinstance(value, tuple):
        return "-".join(map(_format_value, value))
    return str(value).lower() if isinstance(value, bool) else str(value)
