"""What the circulating copies of the metrics share.

Their citations, 8-bit grey levels, and the single precision of CDDFuse's evaluator.

Variant names: ``vifb`` (the VIFB benchmark's MATLAB ``metrics/metrics*.m``), ``mefb`` (the MEFB
benchmark's ``metrics/*.m``, also MFIFB's), ``cddfuse`` (``utils/Evaluator.py`` of MMIF-CDDFuse,
the evaluator most deep-fusion papers copy).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .features import FeatureCache
from .gradient import VIFB_2020
from .matlab import matlab_rgb2gray_uint8, matlab_round
from .mefb import MEFB_2021  # noqa: F401 - re-exported: the copies' citations in one place

__all__ = [
    "VIFB_2020",
    "MEFB_2021",
    "CDDFUSE_2023",
    "EIGHT_BIT_LEVELS",
    "evaluator_array",
    "grey_levels",
    "level_histogram",
    "matlab_channel_views",
]

CDDFUSE_2023 = (
    "Z. Zhao, H. Bai, J. Zhang, Y. Zhang, S. Xu, Z. Lin, R. Timofte, L. Van Gool, "
    "CDDFuse: correlation-driven dual-branch feature decomposition for multi-modality "
    "image fusion, CVPR 2023 (utils/Evaluator.py of MMIF-CDDFuse)"
)
EIGHT_BIT_LEVELS = 256


def evaluator_array(image: np.ndarray) -> np.ndarray:
    """``image`` in single precision, as CDDFuse's evaluator holds every image it scores."""
    return np.asarray(image, dtype=np.float32)


def grey_levels(image: np.ndarray, rounding: str) -> np.ndarray:
    """8-bit grey levels 0…255 of an image, as a copy's histogram indexes them.

    Parameters
    ----------
    image : ndarray
    rounding : {"floor", "half-even", "half-away"}
        ``"floor"``: MATLAB's ``floor(v)`` (VIFB/MEFB entropy); ``"half-even"``: NumPy's
        ``round`` (CDDFuse's evaluator); ``"half-away"``: MATLAB's ``uint8``/``int16``
        conversion of a non-negative value.

    Returns
    -------
    ndarray of intp

    Raises
    ------
    InputError
        A level outside 0…255 (the copies index a 256-entry histogram with it: MATLAB stops, and
        NumPy's ``uint8`` conversion is undefined there).
    """
    values = np.asarray(image, dtype=np.float64)
    if rounding == "floor":
        levels = np.floor(values)
    elif rounding == "half-even":
        levels = np.round(values)
    else:
        levels = matlab_round(values)
    if levels.size and (levels.min() < 0 or levels.max() > EIGHT_BIT_LEVELS - 1):
        raise InputError(
            f"grey levels must lie in 0…{EIGHT_BIT_LEVELS - 1} for this 8-bit copy, "
            f"got {levels.min():g}…{levels.max():g}"
        )
    return levels.astype(np.intp)


def level_histogram(levels: np.ndarray) -> np.ndarray:
    """Pixel counts of the 256 grey levels, shape ``(256,)``."""
    return np.bincount(levels.ravel(), minlength=EIGHT_BIT_LEVELS)


def matlab_channel_views(
    fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache
) -> list[tuple[np.ndarray, list[np.ndarray]]]:
    """The single-channel (F, sources) that VIFB's wrappers hand to a metric, in order.

    A colour F: channel k of F with channel k of each colour source, grey sources as they are
    (the harness' ``colour="per-channel"``). A grey F: colour sources reduced as VIFB's
    ``mutinf`` and ``ssim`` reduce them, ``rgb2gray`` of the uint8 data, which rounds — the
    harness' reduction is unrounded (that of ``rgb2gray`` of double data, as VIFB's PSNR uses).
    Views are taken through ``features``, so each is derived and hashed once.
    """
    if fused.ndim == 3:
        return [
            (_channel(features, fused, k), [_channel(features, s, k) for s in sources])
            for k in range(fused.shape[2])
        ]
    return [
        (
            fused,
            [
                features.view("matlab_rgb2gray_uint8", matlab_rgb2gray_uint8, s)
                if s.ndim == 3
                else s
                for s in sources
            ],
        )
    ]


def _channel(features: FeatureCache, image: np.ndarray, index: int) -> np.ndarray:
    if image.ndim == 2:
        return image
    # the key of fusebench.score's own channel views, so both share one array per channel
    return features.view("channel", lambda array, index: array[..., index], image, index=index)
