"""fusebench — a benchmark harness for pixel-level image fusion.

>>> import fusebench
>>> pair = fusebench.load_dataset("bars")[0]
>>> fused = fusebench.fuse(pair.sources, "laplacian", levels=4)
>>> fusebench.score(  # doctest: +SKIP
...     "ssim", fused, reference=pair.reference, data_range=pair.data_range
... )
"""

import importlib
from importlib import metadata

from .api import (
    fuse,
    list_algorithms,
    list_datasets,
    list_metrics,
    load_dataset,
    score,
    score_many,
)
from .datasets.listed import ListedSamples
from .datasets.results import load_results
from .datasets.sample import Sample
from .errors import (
    FuseBenchError,
    ImageReadError,
    InputError,
    ParameterError,
    PluginError,
    SuiteError,
    UnknownNameError,
)
from .images import read_image, write_image
from .metrics.features import FeatureCache
from .metrics.phase_congruency import phase_congruency
from .registry import register_algorithm, register_dataset, register_metric

try:  # the one version source is pyproject.toml, through the installed distribution's metadata
    __version__ = metadata.version("fusebench")
except metadata.PackageNotFoundError:  # a source tree on sys.path, never installed
    __version__ = "0+unknown"

# the application pipelines pull in every algorithm and scikit-image: imported on first use, so that
# `import fusebench` (and every CLI command) stays quick
_LAZY = {
    "Detection": ".applications.cwd",
    "accuracy_reliability": ".applications.cwd",
    "detect_weapon": ".applications.cwd",
    "register": ".applications.registration",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'fusebench' has no attribute {name!r}")


__all__ = [
    "Detection",
    "FeatureCache",
    "accuracy_reliability",
    "detect_weapon",
    "FuseBenchError",
    "ImageReadError",
    "InputError",
    "ListedSamples",
    "ParameterError",
    "PluginError",
    "Sample",
    "SuiteError",
    "UnknownNameError",
    "fuse",
    "list_algorithms",
    "list_datasets",
    "list_metrics",
    "load_dataset",
    "load_results",
    "phase_congruency",
    "read_image",
    "register",
    "register_algorithm",
    "register_dataset",
    "register_metric",
    "score",
    "score_many",
    "write_image",
]
