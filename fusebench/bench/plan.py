"""What a run computes: tasks and scores named by keys derived from their inputs.

A **task** fuses one sample with one algorithm configuration (or takes one of the sample's
candidate images) and scores the result with every applicable metric. Keys are hashes of what
determines a result, never of labels or paths:

- fusion key: the fusebench version, the sample's content (sources, reference, target mask,
  data range), and the algorithm's name, variant and parameters (for a candidate: its label and
  content; for a result file of the suite's ``[[results]]``: the SHA-256 of its bytes, not its
  label or path);
- with the suite's ``register = true``, the sample's content is marked as registered (the
  alignment is a deterministic function of the content and the fusebench version);
- score key: the fusion key, the suite's ``output`` mode, its ``colour`` mode when it is not
  the default, and the metric's name, variant and parameters;
- for a plugin that is not fusebench's own, its identity (:mod:`fusebench.bench.identity`:
  distribution and version, or a hash of its source) is appended: an algorithm's to the fusion
  key, a metric's to the score key, a dataset's to the content of its samples.

So a changed parameter, metric variant, input file, plugin code or fusebench version gives new
keys for exactly the affected results, and the store already holds every result whose key is
unchanged. A renamed label or a moved dataset or results folder recomputes nothing; a re-saved
result file is scored again.
"""

from __future__ import annotations

import difflib
import hashlib
import json
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar
from urllib.parse import quote

import numpy as np

from .. import __version__
from ..api import colour_note, is_applicable
from ..color import is_colour
from ..datasets.results import ResultsFound, file_hash, find_results, probe_result
from ..datasets.sample import Sample
from ..errors import FuseBenchError, ParameterError, UnknownNameError, first_of
from ..images import is_integer_range
from ..metrics.features import image_digest
from ..registry import ALGORITHMS, DATASETS, METRICS, Plugin
from .identity import Identities
from .selection import SelectedSamples
from .suite_config import PluginConfig, Suite

SAFE_CHARACTERS = "-_.,=+()[]@"
# where a scored image comes from: a fusebench algorithm, the dataset's own candidate images, or
# a result file of the suite's [[results]] (made elsewhere)
FUSED, CANDIDATE, EXTERNAL = "fused", "candidate", "external"
_T = TypeVar("_T")


@dataclass(frozen=True)
class ScoreJob:
    """One metric score of a task."""

    key: str
    metric: PluginConfig


@dataclass(frozen=True)
class Task:
    """Fuse a sample with one configuration (or take a candidate image) and score it.

    Attributes
    ----------
    key : str
        The fusion key.
    label : str
        Algorithm configuration label, or candidate label.
    algorithm : PluginConfig or None
        None for a candidate image of the sample.
    params_json : str
        The configuration's non-default parameters (``"{}"`` for candidates).
    scores : tuple of ScoreJob
        The scores to compute.
    image_path : str or None
        Where the fused image is kept, relative to the run directory; None: not kept.
    stored_hash : str or None
        Content hash of the kept image of an earlier run, to be read instead of fusing again.
    result_file : str or None
        For a result of the suite's ``[[results]]``: the file (absolute), read where it is.
    result_hash : str or None
        Its SHA-256 when the run was planned (a file changed since then fails the task).
    """

    key: str
    label: str
    algorithm: PluginConfig | None
    params_json: str
    scores: tuple[ScoreJob, ...]
    image_path: str | None
    stored_hash: str | None = None
    result_file: str | None = None
    result_hash: str | None = None

    @property
    def origin(self) -> str:
        """:data:`FUSED`, :data:`CANDIDATE` or :data:`EXTERNAL`."""
        if self.result_file is not None:
            return EXTERNAL
        return CANDIDATE if self.algorithm is None else FUSED


@dataclass(frozen=True)
class Chunk:
    """Tasks of one sample, run one after the other by one worker (sources read once).

    No pixels travel with the chunk: the worker reads the sample ``sample_id`` of ``dataset``
    itself (:mod:`fusebench.bench.loading`) and checks its content against ``sample_digest``.
    The worker imports the suite's ``plugins`` first, and with ``register`` aligns the sample's
    sources before its tasks. ``colour`` is the suite's colour mode for scoring.
    """

    dataset: PluginConfig
    sample_id: str
    sample_digest: str
    output: str
    run_dir: str
    tasks: tuple[Task, ...]
    plugins: tuple[str, ...] = ()
    register: bool = False
    colour: str = "luminance"


@dataclass(frozen=True)
class PlannedScore:
    """One row of the run's results: where a score key appears in the suite."""

    position: int
    score_key: str
    fusion_key: str
    dataset: str
    sample: str
    algorithm: str
    params: str
    metric: str
    variant: str
    metric_params: str
    origin: str = FUSED
    metric_label: str = ""


@dataclass(frozen=True)
class PlannedSample:
    """What the driver keeps of a sample once it is planned: no pixels.

    Attributes
    ----------
    dataset : PluginConfig
    id : str
    digest : str
        :func:`sample_digest`, which the worker checks the sample it reads against.
    content : str
        The sample's part of its fusion keys (the digest, marked as registered or with the
        dataset plugin's identity where these apply).
    size : tuple of int or None
        H × W of its first source (or of its reference), for result files of another size.
    data_range : float
    applicable : tuple of PluginConfig
        The suite's metrics that can score it.
    colour_note : str
        How its colour is fused (:func:`~fusebench.api.colour_note`; '' for grey sources).
    in_colour : bool
        Whether any source is in colour.
    tasks : tuple of Task
        Its tasks, with their scores once the suite's result files are found.
    """

    dataset: PluginConfig
    id: str
    digest: str
    content: str
    size: tuple[int, int] | None
    data_range: float
    applicable: tuple[PluginConfig, ...]
    colour_note: str
    in_colour: bool
    tasks: tuple[Task, ...]


@dataclass
class Plan:
    """Every score of a suite (``rows``, in table order) and every task, per sample.

    ``samples`` holds what the run needs of each sample (:class:`PlannedSample`), never its
    pixels. ``results`` describes what each ``[[results]]`` pattern found (for provenance and
    ``fusebench validate``), ``problems`` lists its missing, stray and ambiguous files;
    ``skipped`` the samples left out by a dataset's ``skip_invalid = true`` (dataset label,
    sample id, the loader's problems with it). ``identities`` maps ``(kind, "name:variant")`` to
    the identity of every plugin of the suite, and ``plugins`` records those that are not
    fusebench's own (for the run's provenance).
    """

    rows: list[PlannedScore]
    samples: list[PlannedSample]
    results: list[dict[str, Any]] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    identities: dict[tuple[str, str], str] = field(default_factory=dict)
    plugins: list[dict[str, Any]] = field(default_factory=list)
    skipped: list[dict[str, Any]] = field(default_factory=list)


def content_key(*parts: Any) -> str:
    """SHA-256 of the parts as canonical JSON."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def sample_digest(sample: Sample) -> str:
    """Hash of what a sample's results depend on (not its id).

    Its images, target mask and data range, and the images fused in their place and the crop where a
    study gives them.
    """
    images = [image_digest(source) for source in sample.sources]
    reference = image_digest(sample.reference) if sample.reference is not None else None
    parts = ["sample", sample.data_range, images, reference]
    if sample.target_mask is not None:  # appended only when present: other samples keep their keys
        parts.append(image_digest(np.asarray(sample.target_mask, dtype=np.float64)))
    if "fusion_sources" in sample.meta or sample.crop:  # likewise
        parts.append(
            ["fusion", [image_digest(image) for image in sample.fusion_sources], sample.crop]
        )
    return content_key(*parts)


def build_plan(suite: Suite) -> Plan:
    """Read the suite's datasets, find its result files and name every task and score.

    The samples are read one at a time and only what the run needs of them is kept
    (:class:`PlannedSample`): the driver's memory does not grow with the samples' pixels.

    Raises
    ------
    FuseBenchError
        A dataset cannot be loaded or its sample selection names unknown ids (prefixed with its
        label; :class:`~fusebench.bench.selection.SelectedSamples`), a sample has neither sources
        to fuse nor candidate images, or a result label is also another column's label.
    """
    metrics = [(config, METRICS.get(config.key)) for config in suite.metrics]
    identities = Identities()
    # appended to the keys only for plugins that are not fusebench's own, so that built-in
    # results keep their keys
    metric_parts = {config.label: identities.key_parts(plugin) for config, plugin in metrics}
    algorithm_parts = {
        config.label: identities.key_parts(ALGORITHMS.get(config.key))
        for config in suite.algorithms
    }
    planned: list[PlannedSample] = []
    skipped = []
    for dataset in suite.datasets:
        dataset_parts = identities.key_parts(DATASETS.get(dataset.key))
        selected = SelectedSamples(dataset.key, dataset.params, dataset.selection)
        for sample in _labelled(dataset, selected):
            planned.append(
                _planned(dataset, sample, suite, dataset_parts, metrics, algorithm_parts)
            )
        skipped += [
            {"dataset": dataset.label, "sample": sample, "problems": problems}
            for sample, problems in selected.skipped.items()
        ]
    plan = Plan([], [], skipped=skipped)
    external = _find_results(suite, planned, plan)
    for planned_sample in planned:
        tasks = []
        for task in planned_sample.tasks + _result_tasks(
            planned_sample.content,
            external.get((planned_sample.dataset.label, planned_sample.id), {}),
        ):
            jobs = tuple(
                ScoreJob(score_key(task.key, suite, m, identity=metric_parts[m.label]), m)
                for m in planned_sample.applicable
            )
            image_path = (
                _image_path(planned_sample.dataset.label, planned_sample, task.label)
                if task.origin != EXTERNAL and suite.keeps(task.label)
                else None
            )
            tasks.append(replace(task, scores=jobs, image_path=image_path))
            plan.rows.extend(
                PlannedScore(
                    len(plan.rows),
                    job.key,
                    task.key,
                    planned_sample.dataset.label,
                    planned_sample.id,
                    task.label,
                    task.params_json,
                    job.metric.name,
                    job.metric.variant,
                    job.metric.params_json,
                    task.origin,
                    job.metric.label,
                )
                for job in jobs
            )
        plan.samples.append(replace(planned_sample, tasks=tuple(tasks)))
    plan.identities = dict(identities.found)
    plan.plugins = identities.records()
    return plan


def _labelled(dataset: PluginConfig, samples: Iterable[Sample]) -> Iterator[Sample]:
    """The samples; the dataset's errors prefixed with its label (not those of planning them)."""
    try:
        yield from samples
    except FuseBenchError as exc:
        raise FuseBenchError(f"dataset {dataset.label}: {exc}") from exc


def _planned(
    dataset: PluginConfig,
    sample: Sample,
    suite: Suite,
    dataset_parts: tuple[str, ...],
    metrics: list[tuple[PluginConfig, Plugin]],
    algorithm_parts: dict[str, tuple[str, ...]],
) -> PlannedSample:
    """What the run needs of a sample: its digest, metrics and tasks (without their scores)."""
    digest = sample_digest(sample)
    # registered sources are other images: their results get other keys
    content = content_key("registered", digest) if suite.register else digest
    if dataset_parts:  # the worker still checks the sample against its bare digest
        content = content_key("dataset", content, *dataset_parts)
    like = sample.sources[0] if sample.sources else sample.reference
    return PlannedSample(
        dataset,
        sample.id,
        digest,
        content,
        None if like is None else (like.shape[0], like.shape[1]),
        sample.data_range,
        tuple(config for config, plugin in metrics if is_applicable(plugin, sample)),
        colour_note(sample.sources),
        any(is_colour(source) for source in sample.sources),
        tuple(_fusions(sample, content, suite, algorithm_parts)),
    )


def score_key(
    fusion_key: str, suite: Suite, metric: PluginConfig, *, identity: tuple[str, ...] = ()
) -> str:
    """The key of one score (module docstring).

    The default colour mode adds nothing, so that runs from before colour modes keep their keys;
    ``identity`` is the metric plugin's part (:meth:`Identities.key_parts`).
    """
    colour = () if suite.colour == "luminance" else (suite.colour,)
    return content_key(
        "score",
        fusion_key,
        suite.output,
        *colour,
        metric.name,
        metric.variant,
        metric.params_json,
        *identity,
    )


def recompute_option(recompute: object) -> bool | list[str]:
    """The ``recompute`` option of a run as True, False or a list of labels.

    Raises
    ------
    ParameterError
        Neither a bool, a label nor an iterable of labels.
    """
    if isinstance(recompute, bool):
        return recompute
    if isinstance(recompute, str):
        return [recompute]
    given = list(recompute) if isinstance(recompute, Iterable) else [recompute]
    labels = [label for label in given if isinstance(label, str)]
    if len(labels) != len(given):
        raise ParameterError(f"recompute must be True, False or labels, got {recompute!r}")
    return labels


def recomputed(plan: Plan, suite: Suite, recompute: bool | list[str]) -> tuple[set[str], set[str]]:
    """The score keys and fusion keys to compute again, whatever the store holds.

    Parameters
    ----------
    plan : Plan
        The plan of ``suite``.
    suite : Suite
    recompute : bool or list of str
        True: everything; False: nothing; labels (:func:`recompute_option`): the algorithm
        configurations, candidates and result files (columns) and the metrics (rows) labelled
        so. An algorithm's images are fused again and all their scores computed; a metric's
        scores are computed again, of the images kept.

    Returns
    -------
    (set of str, set of str)
        Score keys to compute, and fusion keys whose kept images must not be read back.

    Raises
    ------
    UnknownNameError
        A label that is no column or metric of the suite.
    """
    if isinstance(recompute, bool):
        rows = plan.rows if recompute else []
        return {row.score_key for row in rows}, {row.fusion_key for row in rows}
    labels = recompute
    # a configuration that applies to no sample has no rows, and its label is still valid
    columns = {row.algorithm for row in plan.rows} | {c.label for c in suite.algorithms}
    metrics = {row.metric_label or row.metric for row in plan.rows} | {
        c.label for c in suite.metrics
    }
    unknown = [label for label in labels if label not in columns | metrics]
    if unknown:
        raise _unknown_labels(unknown, sorted(columns) + sorted(metrics - columns))
    wanted = set(labels)
    scores = {
        row.score_key
        for row in plan.rows
        if row.algorithm in wanted or (row.metric_label or row.metric) in wanted
    }
    return scores, {row.fusion_key for row in plan.rows if row.algorithm in wanted}


def _unknown_labels(unknown: list[str], valid: list[str]) -> UnknownNameError:
    close = difflib.get_close_matches(unknown[0], valid, n=1)
    hint = f"did you mean {close[0]!r}? " if close else ""
    return UnknownNameError(
        f"recompute: unknown label(s) {', '.join(map(repr, unknown))}; {hint}"
        f"labels of the suite: {first_of(valid, shown=20) or 'none'}"
    )


def _find_results(
    suite: Suite, planned: list[PlannedSample], plan: Plan
) -> dict[tuple[str, str], dict[str, tuple[str, str]]]:
    """(dataset label, sample id) → result label → (file, SHA-256), for every ``[[results]]``.

    A pattern is matched once per folder it resolves to (once, unless it uses ``{root}``)
    against the ids of every dataset it serves there; what it found and its problems go to
    ``plan.results`` and ``plan.problems``.
    """
    found: dict[tuple[str, str], dict[str, tuple[str, str]]] = {}
    taken = {config.label for config in suite.algorithms}
    for number, config in enumerate(suite.results, start=1):
        groups: dict[str, list[tuple[PluginConfig, list[PlannedSample]]]] = {}
        for dataset in suite.datasets:
            if config.serves(dataset.label):
                root = dataset.params.get("root") if config.pattern.uses_root else None
                samples = [sample for sample in planned if sample.dataset.label == dataset.label]
                groups.setdefault(str(config.pattern.resolve(config.base, root)), []).append(
                    (dataset, samples)
                )
        labels: set[str] = set()
        for served in groups.values():
            ids = [sample.id for _, samples in served for sample in samples]
            root = served[0][0].params.get("root") if config.pattern.uses_root else None
            result = find_results(ids, config.pattern, base=config.base, root=root)
            hashes = {
                str(file): file_hash(file)
                for files in result.files.values()
                for file in files.values()
            }
            where = f"results #{number} ({config.pattern.text})"
            plan.problems += [f"{where}: {problem}" for problem in result.problems()]
            plan.results.append(_describe(result, served, where, hashes))
            labels.update(result.labels)
            for dataset, samples in served:
                for sample in samples:
                    for label, file in result.files.get(sample.id, {}).items():
                        found.setdefault((dataset.label, sample.id), {})[label] = (
                            str(file),
                            hashes[str(file)],
                        )
                        problem = probe_result(file, sample.size)  # its task fails then
                        if problem is not None:
                            plan.problems.append(f"{where}: {label}: {problem}")
        clashes = sorted(labels & taken)
        if clashes:
            raise FuseBenchError(
                f"results #{number} ({config.pattern.text}): label(s) "
                f"{', '.join(clashes)} also name another column of the suite"
            )
        taken |= labels
    return found


def _describe(
    result: ResultsFound,
    served: list[tuple[PluginConfig, list[PlannedSample]]],
    where: str,
    hashes: dict[str, str],
) -> dict[str, Any]:
    """What a pattern found, for the run's provenance.

    Coverage, stray files and every file's SHA-256.
    """
    total = sum(len(samples) for _, samples in served)
    return {
        "pattern": result.pattern.text,
        "where": where,
        "path": str(result.path),
        "datasets": [dataset.label for dataset, _ in served],
        "coverage": {label: [count, total] for label, count, _ in result.coverage(total)},
        "stray": [str(path) for path in result.stray],
        "sha256": hashes,
    }


def _fusions(
    sample: Sample, content: str, suite: Suite, identities: dict[str, tuple[str, ...]]
) -> list[Task]:
    """The tasks of a sample's candidates or of the suite's algorithms, without their scores.

    ``content`` is the sample's part of the keys, ``identities`` maps each algorithm label to its
    plugin's part.
    """
    candidates = sample.meta.get("candidates")
    if candidates is not None:
        return [
            Task(
                content_key(
                    "candidate",
                    __version__,
                    content,
                    label,
                    image_digest(np.asarray(image, dtype=np.float64)),
                ),
                label,
                None,
                "{}",
                (),
                None,
            )
            for label, image in candidates.items()
        ]
    if not suite.algorithms and not suite.results:
        raise FuseBenchError(
            f"{suite.source}: sample {sample.id} has no candidate images and "
            f"the suite lists no [[algorithms]]"
        )
    return [
        Task(
            content_key(
                "fusion",
                __version__,
                content,
                config.name,
                config.variant,
                config.params_json,
                *identities[config.label],
            ),
            config.label,
            config,
            config.params_json,
            (),
            None,
        )
        for config in suite.algorithms
    ]


def _result_tasks(content: str, results: dict[str, tuple[str, str]]) -> tuple[Task, ...]:
    """The tasks of a sample's result files (label → file, SHA-256), without their scores."""
    return tuple(
        Task(
            content_key("result", __version__, content, file_digest),
            label,
            None,
            "{}",
            (),
            None,
            result_file=path,
            result_hash=file_digest,
        )
        for label, (path, file_digest) in results.items()
    )


def pending_chunks(
    plan: Plan,
    suite: Suite,
    done: set[str],
    stored: dict[str, str],
    run_dir: str,
    workers: int,
) -> list[Chunk]:
    """The chunks of work left: tasks with scores not in ``done``, grouped by sample.

    Parameters
    ----------
    done : set of str
        Score keys already in the store.
    stored : dict
        Fusion key → content hash of a kept fused image that may be read instead of fusing.
    workers : int
        Worker count; a sample's tasks are split into several chunks (at most one per worker)
        only when there are fewer samples than workers, so that no worker idles.
    """
    # reading back a kept image gives exactly what the metrics saw only when it was clipped and
    # rounded to integers; otherwise the task fuses again
    reusable = suite.output == "image"
    per_sample = []
    seen: set[str] = set()  # one sample may be listed by several datasets: compute it once
    for sample in plan.samples:
        left = []
        for task in sample.tasks:
            jobs = tuple(job for job in task.scores if job.key not in done)
            if not jobs or task.key in seen:
                continue
            seen.add(task.key)
            stored_hash = (
                stored.get(task.key)
                if reusable and task.origin != EXTERNAL and is_integer_range(sample.data_range)
                else None
            )
            left.append(replace(task, scores=jobs, stored_hash=stored_hash))
        if left:
            per_sample.append((sample, left))
    # split a sample only when there are fewer samples than workers, and then at most once per
    # worker: each worker computes the sources' features once (no worker gets two parts of one
    # sample)
    parts = max(1, -(-workers // max(1, len(per_sample))))
    chunks = []
    for sample, tasks in per_sample:
        for part in _split(tasks, parts):
            chunks.append(
                Chunk(
                    sample.dataset,
                    sample.id,
                    sample.digest,
                    suite.output,
                    run_dir,
                    tuple(part),
                    suite.plugins,
                    suite.register,
                    suite.colour,
                )
            )
    return chunks


def _split(items: Sequence[_T], parts: int) -> list[Sequence[_T]]:
    """``items`` in at most ``parts`` contiguous runs of near-equal length."""
    parts = min(parts, len(items))
    size, extra = divmod(len(items), parts)
    runs, start = [], 0
    for index in range(parts):
        stop = start + size + (index < extra)
        runs.append(items[start:stop])
        start = stop
    return runs


def _image_path(dataset: str, sample: PlannedSample, label: str) -> str:
    suffix = ".tif" if sample.data_range == 1.0 else ".png"  # PNG holds 8/16-bit integers only
    parts = [safe_path_component(text) for text in (dataset, sample.id, label)]
    return "/".join(["fused", *parts[:2], parts[2] + suffix])


def safe_path_component(text: str) -> str:
    """A file name for any label: percent-encoding of unsafe characters (reversible, distinct).

    A leading dot is encoded too, so no label gives a hidden file, ``.`` or ``..``.
    """
    encoded = quote(str(text), safe=SAFE_CHARACTERS)
    if encoded.startswith("."):
        encoded = "%2E" + encoded[1:]
    return encoded or "%"
