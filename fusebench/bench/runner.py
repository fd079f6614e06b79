"""Running a suite: fuse every sample with every configuration, score, write results.

Layout of a run directory::

    <output>/results.csv                       tidy: dataset, sample, algorithm, params, metric, variant, value
    <output>/suite.json                        the resolved configurations and colour notes
    <output>/fused/<dataset>/<sample>/<algorithm>.png   lossless, at the sample's bit depth (.tif for float data)

Path components are percent-encoded (``camera/halves`` → ``camera%2Fhalves``) so that any sample id
or label gives one safe, distinct file name.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from functools import partial
from pathlib import Path
from typing import Any, Callable
from urllib.parse import quote

import numpy as np
import pandas as pd
from tqdm import tqdm

from .. import __version__
from ..api import colour_note, fuse, is_applicable, load_dataset, score
from ..datasets.sample import Sample
from ..errors import FuseBenchError, SuiteError
from ..images import output_image, write_image
from ..metrics.features import FeatureCache
from ..registry import METRICS, Plugin
from .suite import PluginConfig, Suite

RESULT_COLUMNS = ("dataset", "sample", "algorithm", "params", "metric", "variant", "value")
SAFE_CHARACTERS = "-_.,=+()[]@"


def run_suite(suite: Suite, progress: bool = True) -> pd.DataFrame:
    """Run a benchmark suite and write its run directory.

    Every sample of every dataset is fused with every algorithm configuration (or, for samples
    with ``meta["candidates"]``, the candidate images are taken as they are), the fused image is
    written, and every applicable metric scores what ``suite.output_mode`` makes of it: reference
    metrics only where the sample has a reference, blind metrics only where it has sources.

    Parameters
    ----------
    suite : Suite
        A validated suite (see :func:`fusebench.bench.load_suite`).
    progress : bool
        Show a progress bar on stderr (only when stderr is a terminal).

    Returns
    -------
    pandas.DataFrame
        One row per (dataset, sample, algorithm, metric) with the columns of ``results.csv``.
        ``attrs["colour_notes"]`` maps dataset labels to the colour note of their samples
        (absent datasets had grey sources only).

    Raises
    ------
    FuseBenchError
        Any failure, prefixed with the dataset, sample and algorithm; ``results.csv`` is then not
        written (fused images already written stay, each complete).
    """
    loaded = [(dataset, _load(dataset)) for dataset in suite.datasets]
    metrics = [(config, METRICS.get(config.key)) for config in suite.metrics]
    steps = sum(len(_scored_images(sample, suite)) for _, samples in loaded for sample in samples)
    rows: list[tuple] = []
    colour_notes: dict[str, str] = {}
    with tqdm(total=steps, unit="image", file=sys.stderr, dynamic_ncols=True,
              disable=not (progress and sys.stderr.isatty())) as bar:
        for dataset, samples in loaded:
            notes = {colour_note(sample.sources) for sample in samples} - {""}
            if notes:
                colour_notes[dataset.label] = "; ".join(sorted(notes))
            for sample in samples:
                # one cache per sample: the sources' features are computed once for all images
                features = FeatureCache()
                for label, params_json, make_image in _scored_images(sample, suite):
                    bar.set_postfix_str(f"{dataset.label} {sample.id} {label}", refresh=False)
                    path = _image_path(suite.output, dataset.label, sample, label)
                    try:
                        scores = _write_and_score(make_image, path, sample, suite.output_mode, metrics,
                                                  features)
                    except FuseBenchError as exc:
                        raise FuseBenchError(
                            f"dataset {dataset.label}, sample {sample.id}, {label}: {exc}") from exc
                    rows.extend((dataset.label, sample.id, label, params_json, *metric_score)
                                for metric_score in scores)
                    bar.update()
    results = pd.DataFrame(rows, columns=list(RESULT_COLUMNS)).astype({"value": float})
    results.attrs["colour_notes"] = colour_notes
    _write_manifest(suite, colour_notes)
    write_results(results, suite.output / "results.csv")
    return results


def _write_and_score(make_image: Callable[[], np.ndarray], path: Path, sample: Sample,
                     output_mode: str, metrics: list[tuple[PluginConfig, Plugin]],
                     features: FeatureCache) -> list[tuple[str, str, float]]:
    """Make one image, write it, and score it: (metric, variant, value) per applicable metric.

    Reference metrics need the sample's reference; blind metrics need its sources (a candidate
    sample may come without them).
    """
    raw = make_image()
    write_image(path, raw, sample.data_range)
    view = output_image(raw, sample.data_range, output_mode)
    return [(config.name, config.variant,
             score(config.key, view, sources=sample.sources, reference=sample.reference,
                   data_range=sample.data_range, features=features, **config.params))
            for config, plugin in metrics
            if is_applicable(plugin, has_reference=sample.reference is not None,
                             has_sources=len(sample.sources) > 0)]


def _load(dataset: PluginConfig) -> list[Sample]:
    try:
        return load_dataset(dataset.key, **dataset.params)
    except FuseBenchError as exc:
        raise FuseBenchError(f"dataset {dataset.label}: {exc}") from exc


def _scored_images(sample: Sample, suite: Suite) -> list[tuple[str, str, Callable[[], np.ndarray]]]:
    """(label, params JSON, image maker) for each image of a sample to score.

    Candidate samples bring their images; the others are fused by each algorithm configuration.
    Images are made only when called, so the progress bar moves with the work.
    """
    candidates = sample.meta.get("candidates")
    if candidates is not None:
        return [(label, "{}", partial(np.asarray, image, dtype=np.float64))
                for label, image in candidates.items()]
    if not suite.algorithms:
        raise SuiteError(f"{suite.source}: sample {sample.id} has no candidate images and the suite "
                         f"lists no [[algorithms]]")
    return [(config.label, config.params_json,
             partial(fuse, sample.sources, config.key, **config.params)) for config in suite.algorithms]


def _image_path(output: Path, dataset: str, sample: Sample, label: str) -> Path:
    suffix = ".tif" if sample.data_range == 1.0 else ".png"  # PNG holds 8/16-bit integers only
    parts = [safe_path_component(text) for text in (dataset, sample.id, label)]
    return output.joinpath("fused", *parts[:2], parts[2] + suffix)


def safe_path_component(text: str) -> str:
    """A file name for any label: percent-encoding of unsafe characters (reversible, distinct).

    A leading dot is encoded too, so no label gives a hidden file, ``.`` or ``..``.
    """
    encoded = quote(str(text), safe=SAFE_CHARACTERS)
    if encoded.startswith("."):
        encoded = "%2E" + encoded[1:]
    return encoded or "%"


def _write_manifest(suite: Suite, colour_notes: dict[str, str]) -> None:
    """suite.json: what each label stands for (labels may be chosen freely) and the colour notes."""
    def describe(configs: tuple[PluginConfig, ...]) -> list[dict[str, Any]]:
        return [{"label": c.label, "name": c.name, "variant": c.variant, "params": dict(c.params)}
                for c in configs]

    manifest = {
        "suite": suite.name, "source": suite.source, "output_mode": suite.output_mode,
        "fusebench": __version__, "datasets": describe(suite.datasets),
        "algorithms": describe(suite.algorithms), "metrics": describe(suite.metrics),
        "colour_notes": colour_notes,
    }
    write_atomically(suite.output / "suite.json",
                     lambda path: path.write_text(json.dumps(manifest, indent=2, default=str) + "\n"))


def write_results(results: pd.DataFrame, path: str | Path) -> Path:
    """Write a results table as CSV atomically; NaN is written as ``nan``, infinity as ``inf``."""
    return write_atomically(Path(path), lambda tmp: results.to_csv(tmp, index=False, na_rep="nan"))


def write_atomically(path: Path, write: Callable[[Path], Any]) -> Path:
    """Call ``write`` on a temporary file beside ``path``, then rename it to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path

