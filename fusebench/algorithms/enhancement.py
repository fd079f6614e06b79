"""Context-enhancement algorithms of the thesis (ch. 3) and their baselines, registered.

- ``context_enhance``: the thesis' modified scheme
  (:func:`fusebench.applications.enhancement.context_enhancement`).
- ``aindane``: Tao & Asari's AINDANE enhancement of the visible image
  (:func:`fusebench.applications.enhancement.aindane_enhancement`).
- ``histeq``: histogram equalisation of the visible image.
- ``histmatch``: the visible image with its histogram matched to the infrared one's.

Source order is always (visible, infrared). ``aindane`` and ``histeq`` have a ``peak`` parameter,
the data's full-scale value (255 for 8-bit data, 65535 for 16-bit).
"""

from __future__ import annotations

import numpy as np
from skimage import exposure

from .._moved import moved_names
from ..applications.enhancement import (
    AINDANE_SCALES,
    EIGHT_BIT_PEAK,
    LIU_2007,
    TAO_ASARI_2005,
    aindane_enhancement,
    context_enhancement,
)
from ..errors import InputError
from ..ranges import POSITIVE, Range
from ..registry import register_algorithm
from .common import LEVELS_RANGE

MAX_SURROUND = 1000.0  # pixels; the Gaussian's cost grows with it (240 is the widest published)
MAX_BINS = 2**20  # histogram bins: 16-bit data needs 65536, a million is 8 MB


def _visible_infrared(sources: list[np.ndarray], algorithm: str) -> tuple[np.ndarray, np.ndarray]:
    if len(sources) != 2:
        raise InputError(
            f"{algorithm}: needs exactly two sources (visible, infrared), got {len(sources)}"
        )
    return sources[0], sources[1]


@register_algorithm("context_enhance", citation=LIU_2007, ranges=LEVELS_RANGE)
def context_enhance(sources: list[np.ndarray], levels: int = 4) -> np.ndarray:
    """Context enhancement: the visible image fused with its infrared-brightened copy.

    :func:`fusebench.applications.enhancement.context_enhancement` of the two sources.

    Parameters
    ----------
    sources : list of ndarray
        Exactly two 2-D float arrays of one shape: visible, infrared.
    levels : int
        Steerable pyramid height.

    Returns
    -------
    ndarray of float64
        In the visible image's scale.
    """
    visible, infrared = _visible_infrared(sources, "context_enhance")
    return context_enhancement(visible, infrared, levels)


@register_algorithm(
    "aindane",
    citation=TAO_ASARI_2005,
    ranges={"peak": POSITIVE, "scales": Range(0, MAX_SURROUND, open_low=True)},
)
def aindane(
    sources: list[np.ndarray], peak: float = EIGHT_BIT_PEAK, scales: tuple = AINDANE_SCALES
) -> np.ndarray:
    """AINDANE enhancement of the visible image (uses ``sources[0]`` only).

    :func:`fusebench.applications.enhancement.aindane_enhancement` of ``sources[0]``.

    Parameters
    ----------
    sources : list of ndarray
        2-D float arrays of one shape; only the first, the visible image, is used.
    peak : float
        Full-scale value of the data (255 for 8-bit).
    scales : tuple of float
        Surround scales c, in pixels.

    Returns
    -------
    ndarray of float64
        In [0, peak].
    """
    return aindane_enhancement(sources[0], peak, scales)


@register_algorithm(
    "histeq",
    citation="histogram equalisation (skimage.exposure.equalize_hist)",
    ranges={"peak": POSITIVE, "nbins": (2, MAX_BINS)},
)
def histeq(sources: list[np.ndarray], peak: float = EIGHT_BIT_PEAK, nbins: int = 256) -> np.ndarray:
    """Histogram equalisation of the visible image (uses ``sources[0]`` only).

    Parameters
    ----------
    sources : list of ndarray
        2-D float arrays of one shape; only the first, the visible image, is used.
    peak : float
        Full-scale value of the data: skimage's [0, 1] output is scaled to [0, peak].
    nbins : int
        Histogram bins (over the image's min–max range).

    Returns
    -------
    ndarray of float64
    """
    return peak * exposure.equalize_hist(np.asarray(sources[0], dtype=np.float64), nbins=nbins)


@register_algorithm("histmatch", citation="histogram matching (skimage.exposure.match_histograms)")
def histmatch(sources: list[np.ndarray]) -> np.ndarray:
    """The visible image with its histogram matched to the infrared image's.

    Parameters
    ----------
    sources : list of ndarray
        Exactly two 2-D float arrays of one shape: visible, infrared.

    Returns
    -------
    ndarray of float64
        Values taken from the infrared image, in its scale.
    """
    visible, infrared = _visible_infrared(sources, "histmatch")
    return exposure.match_histograms(visible, infrared).astype(np.float64)


# the enhancement pipelines lived here before they moved to fusebench.applications.enhancement
__getattr__ = moved_names(__name__, "fusebench.applications.enhancement")
