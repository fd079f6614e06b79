"""How fusion metrics respond to misregistration of the sources, run through the bench runner.

The dataset ``misregistered`` turns each registered pair of another dataset into one sample per
condition (a shift and a scale change of the **second** source); :func:`misregistration_study`
runs a suite of it, so the study has the runner's store, workers and resume, and returns the
scores with each condition's shift and scale. :mod:`fusebench.reports.robustness` averages and
renders them (the ``fusebench robustness`` command).

Conventions (decided here, so results are comparable between runs):

* **Shift.** A shift of ``t`` pixels moves the second source by ``t`` in x (columns) *and* ``t``
  in y (rows), i.e. a diagonal displacement of ``t·√2`` pixels.
* **Scale.** A scale change ``s`` magnifies the second source by ``1 + s`` about the image centre
  (so a pure scale change does not also translate the image).
* Both are applied in one :func:`fusebench.applications.registration.warp` (bilinear). Pixels that
  the warp maps from outside the image (NaN) are filled with the **nearest** valid pixel (edge
  replication).
* **Margin.** The sources are fused at full size; then a fixed margin — the same for every
  condition, by default ``ceil(max shift + max scale · (side / 2)) + 1`` pixels — is cropped from
  the fused image, the sources and the reference before scoring, so filled borders do not
  dominate the scores.
* **What is scored against.** The study asks how a metric's verdict degrades as misregistration
  grows, so blind metrics score the fused image against the **original (registered)** sources
  and reference metrics against the sample's reference (both cropped). A fused image built from
  misaligned inputs then looks worse against the truth, which is what the study measures.
* Colour sources are warped per channel.

A condition's sample is ``<pair id>@shift=<t>,scale=<s>``; :func:`condition_of` reads it back.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import ndimage

from ..api import load_dataset
from ..datasets.sample import Sample
from ..errors import FuseBenchError, InputError, ParameterError
from ..ranges import Range
from ..registry import DATASETS, METRICS, register_dataset

DEFAULT_SHIFTS = (0.0, 1.0, 2.0, 3.0, 4.0)
DEFAULT_SCALES = (0.0, 0.01, 0.02, 0.03)
AUTOMATIC_MARGIN = -1
MAX_SHIFT = 1000.0  # pixels; beyond the image the second source is its border pixels only
MAX_SCALE_CHANGE = 10.0  # s of the magnification 1 + s, which must stay positive
MAX_MARGIN = 10000  # pixels cropped per side
COLUMNS = ["dataset", "sample", "shift", "scale", "algorithm", "metric", "value"]
_CONDITION = re.compile(r"^(?P<pair>.*)@shift=(?P<shift>[^,]+),scale=(?P<scale>[^,]+)$")


def _fill_nearest(image: np.ndarray) -> np.ndarray:
    """Replace NaN pixels by the nearest finite pixel."""
    missing = np.isnan(image)
    if not missing.any():
        return image
    if missing.all():
        raise InputError("misregistration moves the whole image out of view")
    indices = ndimage.distance_transform_edt(missing, return_distances=False, return_indices=True)
    return image[tuple(indices)]


def misregister(image: np.ndarray, shift: float, scale: float) -> np.ndarray:
    """``image`` shifted by ``shift`` px in x and y and magnified by ``1 + scale`` about its centre.

    Borders are filled with the nearest pixel; ``shift = scale = 0`` returns a float copy.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, C)
    shift : float
        Pixels, in x and in y.
    scale : float
        Scale change s (magnification 1 + s).

    Returns
    -------
    ndarray of float64, the shape of ``image``
    """
    # the registration pipeline pulls in every algorithm: imported when a study first needs it
    from ..applications.registration import warp

    image = np.asarray(image, dtype=np.float64)
    if shift == 0 and scale == 0:
        return image.copy()
    k = 1.0 + float(scale)
    if k <= 0:
        raise InputError(f"scale change {scale!r} gives a non-positive magnification")
    rows, cols = image.shape[:2]
    cy, cx = (rows - 1) / 2.0, (cols - 1) / 2.0
    dx, dy = cx * (1.0 - k) + shift, cy * (1.0 - k) + shift
    if image.ndim == 2:
        return _fill_nearest(warp(image, k, dx, dy, (rows, cols)))
    return np.stack(
        [
            _fill_nearest(warp(image[..., c], k, dx, dy, (rows, cols)))
            for c in range(image.shape[2])
        ],
        axis=-1,
    )


def default_margin(shape: Sequence[int], shifts: Sequence[float], scales: Sequence[float]) -> int:
    """Pixels cropped from each side: the largest displacement any condition causes, plus one."""
    largest = (
        max(abs(float(t)) for t in shifts)
        + max(abs(float(s)) for s in scales) * max(shape[:2]) / 2.0
    )
    return int(math.ceil(largest)) + 1


def _crop(image: np.ndarray | None, margin: int) -> np.ndarray | None:
    if image is None or margin == 0:
        return image
    return np.asarray(image)[margin:-margin, margin:-margin]


def condition_id(pair: str, shift: float, scale: float) -> str:
    """The sample id of one condition of a pair."""
    return f"{pair}@shift={float(shift):g},scale={float(scale):g}"


def condition_of(sample_id: str) -> tuple[str, float, float]:
    """``(pair id, shift, scale)`` of a condition's sample id (:func:`condition_id`).

    Raises
    ------
    InputError
        The id is not a condition's.
    """
    found = _CONDITION.match(sample_id)
    if found is None:
        raise InputError(f"{sample_id!r} is not a misregistration condition's sample id")
    return found["pair"], float(found["shift"]), float(found["scale"])


def _base_dataset(base: str | Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """(name, parameters) of ``base``.

    ``base`` is ``"name[:variant]"`` or a table with ``name`` and the dataset's parameters.
    """
    if isinstance(base, str):
        name, params = base, {}
    elif isinstance(base, Mapping):
        params = dict(base)
        name = params.pop("name", "")
    else:
        raise ParameterError(
            f"misregistered: base must be a dataset name or a table with its name "
            f"and parameters, got {base!r}"
        )
    if not isinstance(name, str) or not name:
        raise ParameterError(
            'misregistered: base names no dataset (base = "name" or base = {name = "...", ...})'
        )
    if name.partition(":")[0] == "misregistered":
        raise ParameterError("misregistered: base cannot be misregistered itself")
    return name, params


def _levels(shifts: Sequence[Any], scales: Sequence[Any]) -> tuple[tuple[float, ...], ...]:
    """The shifts and scale changes as floats; neither empty, none repeated."""
    shifts, scales = tuple(map(float, shifts)), tuple(map(float, scales))
    for label, levels in (("shifts", shifts), ("scales", scales)):
        if not levels:
            raise ParameterError(f"misregistered: {label} is empty")
        repeated = [level for index, level in enumerate(levels) if level in levels[:index]]
        if repeated:  # a repeated level would count twice in the means
            raise ParameterError(f"misregistered: {label}: {repeated[0]:g} given more than once")
    return shifts, scales


def check_conditions(params: Mapping[str, Any]) -> None:
    """The base dataset with its parameters and the conditions, checked before loading it.

    The registered check: the base's parameters are bound as loading it binds them.
    """
    name, base_params = _base_dataset(params["base"])
    DATASETS.get(name).bind(base_params)
    _levels(params["shifts"], params["scales"])


@register_dataset(
    "misregistered",
    has_reference=False,
    modalities=("registered", "misregistered"),
    citation="Z. Liu, PhD thesis, University of Ottawa, 2007 (misregistration "
    "robustness of fusion metrics)",
    ranges={
        "shifts": (-MAX_SHIFT, MAX_SHIFT),
        "scales": Range(-1, MAX_SCALE_CHANGE, open_low=True),
        "margin": (AUTOMATIC_MARGIN, MAX_MARGIN),
    },
    check=check_conditions,
)
def misregistered(
    base: str = "",
    samples: tuple = (),
    shifts: tuple = DEFAULT_SHIFTS,
    scales: tuple = DEFAULT_SCALES,
    margin: int = AUTOMATIC_MARGIN,
) -> list[Sample]:
    """Each registered pair of ``base`` under every shift × scale change of its second source.

    One sample per pair and condition (id :func:`condition_id`): its algorithms fuse the
    misregistered sources (``meta["fusion_sources"]``) and the fused image is cropped by the
    margin (``meta["crop"]``); it is scored against the pair's registered sources, reference and
    target mask, cropped alike (module docstring). ``meta`` also holds ``pair``, ``shift``,
    ``scale``.

    Parameters
    ----------
    base : str or mapping
        The dataset of registered pairs: ``"name[:variant]"``, or (in a suite) a table with its
        ``name`` and parameters, ``base = {name = "multifocus", size = 128}``.
    samples : tuple of str
        Pair ids to keep, in the dataset's order (default: every pair).
    shifts : tuple of float
        Shifts in pixels, in x and in y alike.
    scales : tuple of float
        Scale changes s (magnification 1 + s); 0.01 is 1 %.
    margin : int
        Pixels cropped from every side; -1: :func:`default_margin` of each pair.

    Returns
    -------
    list of Sample

    Raises
    ------
    ParameterError, InputError
        No base, no conditions, a repeated level, a margin that does not fit, unknown pair ids,
        or a pair with fewer than two sources.
    """
    name, params = _base_dataset(base)
    shifts, scales = _levels(shifts, scales)
    if margin < AUTOMATIC_MARGIN:
        raise ParameterError(f"misregistered: margin must be ≥ 0 (or -1, automatic), got {margin}")
    pairs = _selected(load_dataset(name, **params), samples, name)
    conditions = []
    for pair in pairs:
        if len(pair.sources) < 2:
            raise InputError(
                f"dataset {name}: sample {pair.id} has {len(pair.sources)} source(s); "
                f"the study misregisters the second source, so it needs a dataset of "
                f"registered pairs"
            )
        shape = pair.sources[0].shape[:2]
        cut = default_margin(shape, shifts, scales) if margin == AUTOMATIC_MARGIN else margin
        if 2 * cut >= min(shape):
            raise InputError(
                f"dataset {name}: margin {cut} does not fit sample {pair.id} of size "
                f"{shape[0]} × {shape[1]}"
            )
        scored = [_crop(source, cut) for source in pair.sources]
        mask = pair.target_mask
        meta = {} if mask is None else {"target_mask": _crop(mask, cut)}
        for shift in shifts:
            for scale in scales:
                moved = [
                    pair.sources[0],
                    misregister(pair.sources[1], shift, scale),
                    *pair.sources[2:],
                ]
                conditions.append(
                    Sample(
                        condition_id(pair.id, shift, scale),
                        scored,
                        _crop(pair.reference, cut),
                        pair.data_range,
                        pair.source_names,
                        {
                            **meta,
                            "fusion_sources": moved,
                            "crop": cut,
                            "pair": pair.id,
                            "shift": shift,
                            "scale": scale,
                        },
                    )
                )
    return conditions


def _selected(pairs: list[Sample], ids: Sequence[str], dataset: str) -> list[Sample]:
    """The pairs named by ``ids`` (every pair without), in the dataset's order."""
    if not pairs:
        raise InputError(f"dataset {dataset} has no samples")
    if not ids:
        return pairs
    known = [pair.id for pair in pairs]
    unknown = [pair_id for pair_id in ids if pair_id not in known]
    if unknown:
        shown = ", ".join(known[:10]) + (", …" if len(known) > 10 else "")
        raise InputError(
            f"dataset {dataset} has no sample {', '.join(map(repr, unknown))}; its "
            f"{len(known)} sample id(s): {shown}"
        )
    return [pair for pair in pairs if pair.id in ids]


def misregistration_study(
    dataset: str,
    algorithms: Sequence,
    metrics: Sequence,
    *,
    params: Mapping[str, Any] | None = None,
    root: str | Path | None = None,
    samples: Sequence[str] = (),
    shifts: Sequence[float] = DEFAULT_SHIFTS,
    scales: Sequence[float] = DEFAULT_SCALES,
    margin: int | None = None,
    run_dir: str | Path | None = None,
    workers: int | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Scores of fused images as the second source of each pair is misregistered.

    Runs a suite of the ``misregistered`` dataset of ``dataset`` through the bench runner, so
    scores already in ``run_dir`` are not computed again, and the run can use several workers
    and be resumed.

    Parameters
    ----------
    dataset : str
        Registered dataset ``name[:variant]`` of registered pairs (two or more sources).
    algorithms : sequence
        As in a suite: ``"name[:variant]"``, or a mapping with ``name`` and parameters (also
        ``("name", params)``).
    metrics : sequence
        As in a suite: ``"name[:variant]"`` or a mapping with ``name``, ``variant``, ``label``.
        Reference metrics need a dataset with references.
    params : mapping, optional
        Dataset parameters.
    root : str or Path, optional
        Data folder, for datasets with a ``root`` parameter.
    samples : sequence of str
        Pair ids to study (default: every pair).
    shifts, scales : sequence of float
        The conditions (see :func:`misregistered`).
    margin : int, optional
        Pixels cropped from every side; default :func:`default_margin` of each pair.
    run_dir : str or Path, optional
        Default ``runs/robustness-<dataset>``.
    workers : int, optional
        Worker processes (default: the CPUs available).
    progress : bool
        Progress of the run on stderr.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS` (``sample`` the pair id, ``metric`` the suite's metric label),
        one row per score in the run's order, NaN where a score failed. ``attrs``: ``margins``
        (pair id → pixels cropped), ``directions`` (metric label → its direction as the run
        recorded it), ``run_dir`` and ``tasks_computed`` (0 when the run directory held every
        score already).

    Raises
    ------
    FuseBenchError
        Bad arguments, an unknown plugin, a dataset that is not of pairs, a reference metric on a
        dataset without references, a run directory in use.
    """
    from ..bench import parse_suite, run_suite
    from ..bench.suite_config import SuiteValidationError

    params = dict(params or {})
    if root is not None:
        if "root" in params:
            raise ParameterError("give the root once: root= or params['root']")
        if "root" not in DATASETS.get(dataset).params:
            raise ParameterError(f"dataset {dataset} reads no data folder, so it takes no root")
        params["root"] = str(Path(root).expanduser().resolve())  # workers may run elsewhere
    name = "robustness-" + re.sub(r"[^A-Za-z0-9._-]", "-", dataset)
    entry = {
        "name": "misregistered",
        "base": {**params, "name": dataset},
        "samples": list(samples),
        "shifts": [float(t) for t in shifts],
        "scales": [float(s) for s in scales],
        "margin": AUTOMATIC_MARGIN if margin is None else margin,
    }
    # scored as the algorithms return them (no clipping or rounding): the study measures the
    # metrics' response to misregistration, not to the output convention
    document = {
        "suite": {"name": name, "metrics": list(metrics), "keep_fused": "none", "output": "raw"},
        "datasets": [entry],
        "algorithms": [_algorithm_entry(a) for a in algorithms],
    }
    try:
        suite = parse_suite(
            document, source="fusebench robustness", default_name=name, run_dir=run_dir
        )
    except SuiteValidationError as exc:
        # the document is built here, so the suite's source and line numbers would only distract
        raise FuseBenchError("; ".join(problem.message for problem in exc.problems)) from None
    config = suite.datasets[0]
    conditions = load_dataset(config.key, **config.params)
    _check_references(conditions, suite.metrics, dataset)
    summary = run_suite(suite, workers=workers, progress=progress)
    return _study_frame(summary, suite, conditions, dataset)


def _algorithm_entry(algorithm: Any) -> Any:
    """A suite's algorithm entry from ``"name"``, a mapping, or ``("name", params)``."""
    if isinstance(algorithm, (str, Mapping)):
        return algorithm
    try:
        name, params = algorithm
    except (TypeError, ValueError):
        raise InputError(
            f"algorithm must be 'name', a mapping or ('name', params), got {algorithm!r}"
        ) from None
    return {"name": name, **dict(params or {})}


def _check_references(conditions: list[Sample], metrics: Sequence, dataset: str) -> None:
    """Reference metrics need a reference in every pair: say so before running."""
    reference_metrics = [m.label for m in metrics if METRICS.get(m.key).info.kind == "reference"]
    missing = [s.meta["pair"] for s in conditions if s.reference is None]
    if reference_metrics and missing:
        raise InputError(
            f"dataset {dataset}: sample {missing[0]} has no reference, which the "
            f"reference metric(s) {', '.join(reference_metrics)} need; use blind "
            f"metrics (see 'fusebench list metrics')"
        )


def _study_frame(summary, suite, conditions: list[Sample], dataset: str) -> pd.DataFrame:
    """The run's results with each condition's pair, shift and scale."""
    results = summary.results
    labels = {(m.name, m.variant): m.label for m in suite.metrics}
    by_id = {sample.id: sample.meta for sample in conditions}
    frame = pd.DataFrame(
        {
            "dataset": dataset,
            "sample": [by_id[s]["pair"] for s in results["sample"]],
            "shift": [by_id[s]["shift"] for s in results["sample"]],
            "scale": [by_id[s]["scale"] for s in results["sample"]],
            "algorithm": results["algorithm"],
            "metric": [labels[key] for key in zip(results["metric"], results["variant"])],
            "value": results["value"].where(results["status"] == "ok"),
        },
        columns=COLUMNS,
    )
    frame.attrs["margins"] = {meta["pair"]: meta["crop"] for meta in by_id.values()}
    frame.attrs["directions"] = {m.label: METRICS.get(m.key).info.direction for m in suite.metrics}
    frame.attrs["run_dir"] = str(summary.run_dir)
    frame.attrs["tasks_computed"] = summary.tasks_computed
    return frame
