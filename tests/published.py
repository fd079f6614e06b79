"""The benchmarks' own published values, read from their checkouts in ../shared/data (test oracles).

- VIFB: ``output/evaluation_metrics_single/<pair>_<method>_<Metric>.txt``, one number each, as
  VIFB's MATLAB code wrote them (``dlmwrite``: 5 significant digits).
- MEFB: ``output/evaluation_metrics/evaluationMetrics.mat``, ``resultsMetrics`` of shape
  100 × 21 × 20 (pairs in ``util/configImgs.m`` order, metrics in ``util/configMetrics.m`` order,
  methods in :data:`MEFB_TABLE_METHODS` order — not ``configMethods.m``'s, see SOURCES.md).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

VIFB_METRICS = (
    "Avg_gradient",
    "Cross_entropy",
    "Edge_intensity",
    "Entropy",
    "Mutinf",
    "Psnr",
    "Qabf",
    "Qcb",
    "Qcv",
    "Rmse",
    "Spatial_frequency",
    "Ssim",
    "Variance",
)
# the method axis of MEFB's published table, matched value by value (SOURCES.md)
MEFB_TABLE_METHODS = (
    "DEM",
    "DSIFT_EF",
    "FMMEF",
    "GD",
    "GFF",
    "MEFOpt",
    "MEFAW",
    "MEFDSIFT",
    "MGFF",
    "MTI",
    "PMEF",
    "PWA",
    "SPD_MEF",
    "IFCNN",
    "MEFCNN",
    "MEFNet",
    "Deepfuse",
    "FusionDN",
    "MEF-GAN",
    "PMGI",
    "U2Fusion",
)
CONFIG_NAME = re.compile(r"struct\('name','([^']*)'")


def vifb_values(checkout: Path, metric: str) -> dict[tuple[str, str], float]:
    """(pair, method) → VIFB's value of ``metric`` (one of :data:`VIFB_METRICS`)."""
    pairs = config_names(checkout / "util" / "configImgsVI.m")
    values = {}
    for path in (checkout / "output" / "evaluation_metrics_single").glob(f"*_{metric}.txt"):
        stem = path.name[: -len(f"_{metric}.txt")]
        # the longest pair name that prefixes the stem (walking2_X is not walking's "2_X")
        pair = max((p for p in pairs if stem.startswith(p + "_")), key=len)
        values[pair, stem[len(pair) + 1 :]] = float(path.read_text())
    return values


def config_names(path: Path) -> list[str]:
    """The ``struct('name', ...)`` entries of a benchmark's ``util/config*.m``, in order."""
    return CONFIG_NAME.findall(path.read_text(errors="replace"))


def mefb_table(subset: Path) -> tuple[list[str], dict[tuple[str, str, str], float]]:
    """(pair names of the table, (pair, method, metric) → value) of MEFB's published table.

    Pair and metric names are those of ``configImgs.m`` / ``configMetrics.m`` (``Garage``, as
    MEFB wrote it; the folder is ``input/garage``); NaN entries are left out.
    """
    from scipy.io import loadmat

    table = loadmat(subset / "output" / "evaluation_metrics" / "evaluationMetrics.mat")[
        "resultsMetrics"
    ]
    pairs = config_names(subset / "util" / "configImgs.m")
    metrics = config_names(subset / "util" / "configMetrics.m")
    assert table.shape == (len(pairs), len(MEFB_TABLE_METHODS), len(metrics))
    values = {}
    for i, pair in enumerate(pairs):
        for j, method in enumerate(MEFB_TABLE_METHODS):
            for k, metric in enumerate(metrics):
                if np.isfinite(table[i, j, k]):
                    values[pair, method, metric] = float(table[i, j, k])
    return pairs, values
