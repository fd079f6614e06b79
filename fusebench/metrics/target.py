"""Target visibility and detection against a ground-truth target mask (thesis chs. 3 and 4).

The thesis' chapter 3 is on night-vision context enhancement, chapter 4 on concealed weapons.

Context enhancement must make warm targets stand out while leaving the visible scene as it was.
These metrics measure the two halves on samples that carry ``meta["target_mask"]`` (the
generated ``irvis`` pairs):

- ``target_contrast``: |mean of the fused image over the targets − mean over a ring of
  background around them| / L. The ring starts ``inner`` pixels from the targets, so the blurred
  target edge is not counted as background, and ends ``outer`` pixels out, so the contrast is
  local (the scene's illumination varies across the frame).
- ``background_ssim``: mean SSIM (the ``ssim`` metric's map: 11 × 11 Gaussian window, 'valid'
  windows) between the fused image and the visible source over the windows that do not touch a
  target — how well the fused image keeps the visible appearance where there is nothing to
  enhance.

Concealed-weapon detection (thesis ch. 4) is scored on the same footing: the algorithm
``cwd_detection`` returns its detection as a 0/1 image, and

- ``detection_accuracy``: |A∩B|/|A|, the share of the ground-truth target A that is detected;
- ``detection_reliability``: |A∩B|/|B|, the share of the detection B that is target (1 − the
  false-alarm fraction),

with B the fused image's pixels above 0.5, as
:func:`fusebench.applications.cwd.accuracy_reliability` computes them. Their means over samples
are the thesis' tables 4.2 and 4.3 (:mod:`fusebench.reports.detection`).

All four are ``kind="target"`` metrics: the harness supplies ``target_mask``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import ndimage

from ..errors import InputError, ParameterError
from ..registry import register_metric
from .common import LIU_2007_THESIS
from .structural import ssim_map, window_statistics
from .windows import WINDOW_SIZE


def _check_mask(target_mask: np.ndarray) -> None:
    if not target_mask.any():
        raise InputError("the target mask is empty: there is no target to measure")


MAX_RING = 1000  # pixels; each is one dilation of the whole mask
MAX_SOURCE_INDEX = 255


def check_ring(params: Mapping[str, Any]) -> None:
    """``target_contrast``'s ring needs ``inner < outer`` (checked before any scoring)."""
    if not params["inner"] < params["outer"]:
        raise ParameterError(
            f"need inner < outer, got inner={params['inner']}, outer={params['outer']}"
        )


@register_metric(
    "target_contrast",
    direction="higher",
    kind="target",
    range=(0.0, 1.0),
    citation=LIU_2007_THESIS,
    ranges={"inner": (0, MAX_RING - 1), "outer": (1, MAX_RING)},
    check=check_ring,
)
def target_contrast(
    fused: np.ndarray, target_mask: np.ndarray, data_range: float, inner: int = 3, outer: int = 10
) -> float:
    """Local target/background contrast: |mean(F over targets) − mean(F over a ring)| / L.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
        The fused (or enhanced) image.
    target_mask : ndarray of bool, shape (H, W)
        Ground-truth target pixels.
    data_range : float
        L (255, 65535 or 1.0).
    inner, outer : int
        The background ring holds the pixels more than ``inner`` and at most ``outer`` pixels
        (city-block dilation steps) from a target.

    Returns
    -------
    float
        In [0, 1] for images within [0, L].

    Raises
    ------
    InputError
        An empty target mask, ``outer <= inner``, or a ring with no pixel inside the image.
    """
    _check_mask(target_mask)
    if not 0 <= inner < outer:
        raise InputError(
            f"target_contrast: need 0 <= inner < outer, got inner={inner}, outer={outer}"
        )
    near = ndimage.binary_dilation(target_mask, iterations=inner) if inner else target_mask
    ring = ndimage.binary_dilation(target_mask, iterations=outer) & ~near
    if not ring.any():
        raise InputError("target_contrast: the targets leave no background ring inside the image")
    return float(abs(fused[target_mask].mean() - fused[ring].mean()) / data_range)


@register_metric(
    "background_ssim",
    direction="higher",
    kind="target",
    range=(-1.0, 1.0),
    citation=LIU_2007_THESIS,
    ranges={"source": (0, MAX_SOURCE_INDEX)},  # its call checks the number of sources
)
def background_ssim(
    fused: np.ndarray,
    sources: list[np.ndarray],
    target_mask: np.ndarray,
    data_range: float,
    source: int = 0,
) -> float:
    """Mean SSIM between the fused image and one source over the windows touching no target.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
        The fused (or enhanced) image, at least 11 × 11.
    sources : list of ndarray
        The sources; ``sources[source]`` is compared (the visible image comes first in the
        (visible, infrared) samples).
    target_mask : ndarray of bool, shape (H, W)
        Ground-truth target pixels.
    data_range : float
        L, which sets SSIM's constants.
    source : int
        Index of the source to compare with.

    Returns
    -------
    float
        1 where the fused image equals the source away from the targets.

    Raises
    ------
    InputError
        An empty target mask, a source index out of range, or targets touching every window.
    """
    _check_mask(target_mask)
    if not 0 <= source < len(sources):
        raise InputError(f"background_ssim: source={source} but there are {len(sources)} sources")
    similarity = ssim_map(window_statistics(fused, sources[source]), data_range)
    # a 'valid' window at map position (i, j) covers image rows i … i + 10 and columns j … j + 10
    touched = ndimage.maximum_filter(target_mask, size=WINDOW_SIZE, mode="constant")
    half = WINDOW_SIZE // 2
    away = ~touched[half : target_mask.shape[0] - half, half : target_mask.shape[1] - half]
    if not away.any():
        raise InputError("background_ssim: every SSIM window touches a target")
    return float(similarity[away].mean())


DETECTED = 0.5  # a detection image's pixels above this are the detected region


def _accuracy_reliability(fused: np.ndarray, target_mask: np.ndarray) -> tuple[float, float]:
    # the detection pipeline pulls in every algorithm: imported when a detection is first scored
    from ..applications.cwd import accuracy_reliability

    return accuracy_reliability(target_mask, fused > DETECTED)


@register_metric(
    "detection_accuracy",
    direction="higher",
    kind="target",
    range=(0.0, 1.0),
    citation=LIU_2007_THESIS,
)
def detection_accuracy(fused: np.ndarray, target_mask: np.ndarray) -> float:
    """Detection accuracy |A∩B|/|A| of a detection image (thesis ch. 4).

    Parameters
    ----------
    fused : ndarray, shape (H, W)
        A detection as an image, 1 inside the detected region B and 0 elsewhere (the algorithm
        ``cwd_detection``); pixels above 0.5 are B.
    target_mask : ndarray of bool, shape (H, W)
        Ground-truth target A.

    Returns
    -------
    float
        In [0, 1]; 1 for an empty A (nothing to find, nothing missed).
    """
    return _accuracy_reliability(fused, target_mask)[0]


@register_metric(
    "detection_reliability",
    direction="higher",
    kind="target",
    range=(0.0, 1.0),
    citation=LIU_2007_THESIS,
)
def detection_reliability(fused: np.ndarray, target_mask: np.ndarray) -> float:
    """Detection reliability |A∩B|/|B| of a detection image (thesis ch. 4).

    Parameters
    ----------
    fused : ndarray, shape (H, W)
        A detection as an image, 1 inside the detected region B and 0 elsewhere (the algorithm
        ``cwd_detection``); pixels above 0.5 are B.
    target_mask : ndarray of bool, shape (H, W)
        Ground-truth target A.

    Returns
    -------
    float
        In [0, 1]; 1 − reliability is the false-alarm fraction; 1 for an empty B (no false alarm
        raised).
    """
    return _accuracy_reliability(fused, target_mask)[1]
