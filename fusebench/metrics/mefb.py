"""How MEFB's ``metrics*.m`` wrappers hand colour images to a single-channel metric.

Every MEFB metric file (``metricsQabf.m``, ``metricsQp.m``, ``metricsQc.m``, ``metricsQw.m``,
``metricsQy.m``, ...) starts with the same wrapper around its single-channel function ``Q``,
with A, B, F the two sources and the fused image as ``imread`` gives them:

1. A and B grey, F colour: F is replaced by its **first channel** (not by a grey reduction).
2. F grey: one call ``Q(A, B, F)``; colour sources are reduced inside ``Q``.
3. F colour: ``mean_k Q(A(:,:,k), B(:,:,k), F(:,:,k))`` (written with B whole when A is grey,
   but ``A(:,:,2)`` of a grey A fails first). With one grey and one colour source MATLAB stops
   with an index error, and MEFB's table has no value there.

Case 3 is fusebench's ``colour="per-channel"``; cases 1 and 2 are not. Inside
``Q`` a colour image is reduced by MATLAB's ``rgb2gray``, either of the ``double`` image
(``metricsQabf.m``, ``metricsQp.m``: unrounded, :func:`fusebench.color.matlab_grey`) or of the
``uint8`` image before ``double`` (``metricsQc.m``, ``metricsQw.m``, ``metricsQy.m``: rounded to
integers, :func:`.matlab.matlab_rgb2gray_uint8`); the information measures (``metricsNMI.m``,
``metricsTE.m``, ``metricsQncie.m``, ``metricsFMI.m``) take grey images only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..color import is_colour, matlab_grey
from ..errors import InputError
from .features import FeatureCache

MEFB_2021 = (
    "X. Zhang, Benchmarking and comparing multi-exposure image fusion algorithms, "
    "Information Fusion 74, 111–131, 2021"
)


def _channel(image: np.ndarray, index: int) -> np.ndarray:
    return image[..., index]


def _view_channel(features: FeatureCache, image: np.ndarray, index: int) -> np.ndarray:
    # the same view key as fusebench.score's per-channel mode: one array object per content
    return features.view("channel", _channel, image, index=index)


def _view_grey(
    features: FeatureCache, image: np.ndarray, grey: Callable[[np.ndarray], np.ndarray] | None
) -> np.ndarray:
    if not is_colour(image):
        return image
    if grey is None:
        raise InputError(
            "this MEFB metric cannot score a grey fused image against colour "
            "sources (its MATLAB code takes grey images only)"
        )
    return features.view("grey", lambda array, method: grey(array), image, method=grey.__name__)


def mefb_score(
    single: Callable[[np.ndarray, list[np.ndarray]], float],
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    features: FeatureCache,
    grey: Callable[[np.ndarray], np.ndarray] | None = matlab_grey,
) -> float:
    """A single-channel metric scored as MEFB's wrapper scores it (module docstring).

    Parameters
    ----------
    single : callable
        ``single(fused, [source_a, source_b]) -> float`` on 2-D images.
    fused : ndarray, shape (H, W) or (H, W, 3)
    sources : sequence of two ndarray, shape (H, W) or (H, W, 3)
    features : FeatureCache
        Keeps the channel and grey views (one array object per content).
    grey : callable or None
        How the metric's own function reduces a colour image: :func:`matlab_grey` or
        :func:`.matlab.matlab_rgb2gray_uint8`; None for functions that take grey images only.

    Returns
    -------
    float

    Raises
    ------
    InputError
        Not two sources, a colour fused image with one grey and one colour source, or (``grey``
        None) a grey fused image with colour sources: MEFB's code fails there.
    """
    if len(sources) != 2:
        raise InputError(f"MEFB's metrics take two sources, got {len(sources)}")
    first, second = sources
    if not is_colour(first) and not is_colour(second) and is_colour(fused):
        fused = _view_channel(features, fused, 0)
    if not is_colour(fused):
        return float(single(fused, [_view_grey(features, s, grey) for s in sources]))
    if not (is_colour(first) and is_colour(second)):
        raise InputError(
            "MEFB's wrapper fails for a colour fused image with one grey and one "
            "colour source (it indexes channel 2 of the grey image)"
        )
    values = [
        single(
            _view_channel(features, fused, k),
            [_view_channel(features, first, k), _view_channel(features, second, k)],
        )
        for k in range(3)
    ]
    return sum(float(value) for value in values) / 3  # MATLAB's mean(g): summed in order
