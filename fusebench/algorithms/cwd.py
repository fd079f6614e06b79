"""The concealed-weapon algorithms of :mod:`fusebench.applications.cwd` (thesis ch. 4).

- ``cwd``: the mosaic, infrared where the weapon is detected and visible elsewhere;
- ``cwd_detection``: the detection itself, as an image (1 inside the detected region, 0
  elsewhere), which the target metrics ``detection_accuracy`` and ``detection_reliability`` score
  against the sample's ground-truth mask (:mod:`fusebench.studies.cwd`, thesis tables 4.2/4.3).

A 0/1 image is a fixed point of the suite option ``output = "image"`` (clip to [0, L], round for
integer L) for every data range fusebench reads (255, 65535, 1.0), and of the lossless files kept
fused images are written to, so grey samples score alike under either option. Colour sources are
another matter: :func:`fusebench.fuse` restores the sources' chrominance to a grey fused image,
and clipping each channel of that would move its luminance off 0 and 1. The detection suite and
study therefore use ``output = "raw"``, which scores the luminance of the restored colour image —
the 0/1 mask again, to rounding.
"""

from __future__ import annotations

import numpy as np

from .._moved import moved_names
from ..applications.cwd import (
    CLUSTERINGS,
    COMBINATIONS,
    PYRAMIDS,
    WEAPONS,
    Detection,
    detect_weapon,
    locate_weapon,
)
from ..errors import InputError
from ..ranges import SEED, Range
from ..registry import register_algorithm
from .common import LEVELS_RANGE

MAX_CLUSTERS = 64  # the clustering keeps a membership per pixel and cluster

CHOICES = {
    "clustering": CLUSTERINGS,
    "pyramid": PYRAMIDS,
    "combine": COMBINATIONS,
    "weapon": WEAPONS,
}
CITATION = (
    "Z. Liu, PhD thesis, University of Ottawa, 2007, ch. 4; Z. Xue, R. S. Blum, Concealed "
    "weapon detection using color image fusion, Proc. Fusion 2003"
)
RANGES = {
    **LEVELS_RANGE,
    "clusters": (2, MAX_CLUSTERS),
    "m": Range(1, 100, open_low=True),  # the fuzzifier: m → 1 is k-means, large m uniform
    "threshold_membership": (0, 1),
    "seed": SEED,
}


def _visible_infrared(sources: list[np.ndarray], name: str) -> tuple[np.ndarray, np.ndarray]:
    """(visible, infrared) = ``sources``: exactly two grey images of one size."""
    if len(sources) != 2:
        raise InputError(
            f"{name}: needs exactly two sources (visible, infrared), got {len(sources)}"
        )
    visible, infrared = sources
    if visible.ndim != 2 or visible.shape != infrared.shape:
        raise InputError(
            f"{name}: needs two grey images of one size, got {visible.shape} and {infrared.shape}"
        )
    return visible, infrared


@register_algorithm("cwd", choices=CHOICES, ranges=RANGES, citation=CITATION)
def cwd(
    sources: list[np.ndarray],
    clusters: int = 8,
    m: float = 2.0,
    threshold_membership: float = 0.1,
    clustering: str = "fcm",
    pyramid: str = "steerable",
    levels: int = 2,
    combine: str = "spline",
    seed: int = 0,
    weapon: str = "hot",
) -> np.ndarray:
    """Concealed-weapon mosaic: infrared where a clustering detects the weapon, visible elsewhere.

    Parameters
    ----------
    sources : list of ndarray
        Exactly two images: visible, then infrared.
    clusters, m, threshold_membership, clustering, pyramid, levels, combine, seed, weapon
        As in :func:`detect_weapon`.

    Returns
    -------
    ndarray
        The mosaic, same shape as the sources.
    """
    detection: Detection = detect_weapon(
        *_visible_infrared(sources, "cwd"),
        clusters=clusters,
        m=m,
        threshold_membership=threshold_membership,
        clustering=clustering,
        pyramid=pyramid,
        levels=levels,
        combine=combine,
        seed=seed,
        weapon=weapon,
    )
    assert detection.mosaic is not None  # detect_weapon always blends one
    return detection.mosaic


@register_algorithm(
    "cwd_detection",
    choices={key: CHOICES[key] for key in ("clustering", "weapon")},
    ranges={key: RANGES[key] for key in ("clusters", "m", "threshold_membership", "seed")},
    citation=CITATION,
)
def cwd_detection(
    sources: list[np.ndarray],
    clusters: int = 8,
    m: float = 2.0,
    threshold_membership: float = 0.1,
    clustering: str = "fcm",
    seed: int = 0,
    weapon: str = "hot",
) -> np.ndarray:
    """Concealed-weapon detection as an image: 1 where the weapon is detected, 0 elsewhere.

    The target metrics ``detection_accuracy`` and ``detection_reliability`` read it as a mask
    (pixels above 0.5) against the sample's ground truth.

    Parameters
    ----------
    sources : list of ndarray
        Exactly two images: visible, then infrared.
    clusters, m, threshold_membership, clustering, seed, weapon
        As in :func:`locate_weapon`. The mosaic's ``pyramid``, ``levels`` and ``combine`` of the
        algorithm ``cwd`` do not change the detection, so they are not parameters here.

    Returns
    -------
    ndarray of float64
        :func:`locate_weapon`'s mask as 0.0 / 1.0, same shape as the sources.
    """
    _, infrared = _visible_infrared(sources, "cwd_detection")
    detection = locate_weapon(
        infrared,
        clusters=clusters,
        m=m,
        threshold_membership=threshold_membership,
        clustering=clustering,
        seed=seed,
        weapon=weapon,
    )
    return detection.mask.astype(np.float64)


# the detection pipeline lived here before it moved to fusebench.applications.cwd
__getattr__ = moved_names(__name__, "fusebench.applications.cwd")
