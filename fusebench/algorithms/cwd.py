"""The ``cwd`` algorithm: the concealed-weapon mosaic of :mod:`fusebench.applications.cwd`."""

from __future__ import annotations

import numpy as np

from .._moved import moved_names
from ..applications.cwd import CLUSTERINGS, COMBINATIONS, PYRAMIDS, WEAPONS, detect_weapon
from ..errors import InputError
from ..ranges import SEED, Range
from ..registry import register_algorithm
from .common import LEVELS_RANGE

MAX_CLUSTERS = 64  # the clustering keeps a membership per pixel and cluster


@register_algorithm(
    "cwd",
    choices={
        "clustering": CLUSTERINGS,
        "pyramid": PYRAMIDS,
        "combine": COMBINATIONS,
        "weapon": WEAPONS,
    },
    ranges={
        **LEVELS_RANGE,
        "clusters": (2, MAX_CLUSTERS),
        "m": Range(1, 100, open_low=True),  # the fuzzifier: m → 1 is k-means, large m uniform
        "threshold_membership": (0, 1),
        "seed": SEED,
    },
    citation="Z. Liu, PhD thesis, University of Ottawa, 2007, ch. 4; Z. Xue, "
    "R. S. Blum, Concealed weapon detection using color image fusion, "
    "Proc. Fusion 2003",
)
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
    if len(sources) != 2:
        raise InputError(f"cwd: needs exactly two sources (visible, infrared), got {len(sources)}")
    return detect_weapon(
        sources[0],
        sources[1],
        clusters=clusters,
        m=m,
        threshold_membership=threshold_membership,
        clustering=clustering,
        pyramid=pyramid,
        levels=levels,
        combine=combine,
        seed=seed,
        weapon=weapon,
    ).mosaic


# the detection pipeline lived here before it moved to fusebench.applications.cwd
__getattr__ = moved_names(__name__, "fusebench.applications.cwd")
