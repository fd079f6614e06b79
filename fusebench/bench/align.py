"""The suite option ``register = true``: align each sample's sources before fusing.

Every source after the first is registered to the first (the fixed image) from the identity by
:func:`fusebench.applications.registration.align_pair` (scale and shift; its default similarity, the
normalised gradient field, which noisy infrared/visible pairs need) and warped into its geometry.
The warp leaves pixels without data near the border, so the sample (sources, reference, target mask)
is cropped to the rectangle that every warped source covers: nothing is extrapolated, and fused
images of registered samples are smaller than their sources by the misregistration found.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from ..applications import registration
from ..color import is_colour, luminance
from ..datasets.sample import Sample
from ..errors import FuseBenchError

# A crop that keeps less than this fraction of a side means the registration went astray
# (sources of one scene misregistered by more than a tenth of the frame are not a fusion input).
MINIMUM_KEPT = 0.9


def align_sample(sample: Sample) -> tuple[Sample, list[dict[str, Any]]]:
    """Register the sources after the first to it, warp them and crop to the common view.

    Parameters
    ----------
    sample : Sample
        Two or more sources of one size (colour sources are registered on their luminance and
        warped per channel).

    Returns
    -------
    Sample
        The aligned, cropped sample (``meta["registration"]`` holds the transforms).
    list of dict
        Per registered source: ``source`` (its name), ``scale``, ``dx``, ``dy`` (x_first =
        scale·x_source + dx) and ``crop`` ((top, bottom, left, right) rows/columns kept).

    Raises
    ------
    FuseBenchError
        The common view keeps less than 90 % of a side (the registration failed).
    """
    fixed = luminance(sample.sources[0])
    shape = fixed.shape
    aligned = [sample.sources[0]]
    transforms: list[dict[str, Any]] = []
    covered = np.ones(shape, bool)
    for name, source in zip(sample.source_names[1:], sample.sources[1:]):
        found = registration.align_pair(fixed, luminance(source), data_range=sample.data_range)
        transform = (found.scale, found.dx, found.dy)
        channels = (
            [source[..., c] for c in range(source.shape[2])] if is_colour(source) else [source]
        )
        warped = [registration.warp(channel, *transform, shape) for channel in channels]
        covered &= np.isfinite(warped[0])
        aligned.append(np.stack(warped, axis=-1) if is_colour(source) else warped[0])
        transforms.append({"source": name, "scale": found.scale, "dx": found.dx, "dy": found.dy})
    top, bottom, left, right = _common_view(covered)
    if min((bottom - top) / shape[0], (right - left) / shape[1]) < MINIMUM_KEPT:
        found_text = "; ".join(
            f"{t['source']}: scale {t['scale']:.4f}, dx {t['dx']:.2f}, dy {t['dy']:.2f}"
            for t in transforms
        )
        raise FuseBenchError(
            f"registration of sample {sample.id} leaves only rows {top}–{bottom} "
            f"and columns {left}–{right} of {shape[0]} × {shape[1]} in common "
            f"({found_text}); the sources do not look like views of one scene"
        )
    for record in transforms:
        record["crop"] = (top, bottom, left, right)
    window = (slice(top, bottom), slice(left, right))
    target = sample.target_mask
    meta = {**sample.meta, "registration": transforms}
    if target is not None:
        meta["target_mask"] = np.asarray(target)[window]
    return replace(
        sample,
        sources=[image[window] for image in aligned],
        reference=None if sample.reference is None else sample.reference[window],
        meta=meta,
    ), transforms


def _common_view(covered: np.ndarray) -> tuple[int, int, int, int]:
    """(top, bottom, left, right), exclusive ends, of a rectangle of ``covered`` pixels.

    A scale-and-shift warp covers an axis-aligned rectangle, so the bounding box of the covered
    pixels is wholly covered; the loop trims an edge only for shapes that are not rectangles.
    """
    rows, columns = np.flatnonzero(covered.any(axis=1)), np.flatnonzero(covered.any(axis=0))
    if rows.size == 0:
        return 0, 0, 0, 0
    top, bottom, left, right = rows[0], rows[-1] + 1, columns[0], columns[-1] + 1
    while top < bottom and left < right and not covered[top:bottom, left:right].all():
        edges = {
            "top": covered[top, left:right],
            "bottom": covered[bottom - 1, left:right],
            "left": covered[top:bottom, left],
            "right": covered[top:bottom, right - 1],
        }
        worst = min(edges, key=lambda edge: edges[edge].mean())
        top += worst == "top"
        bottom -= worst == "bottom"
        left += worst == "left"
        right -= worst == "right"
    return int(top), int(bottom), int(left), int(right)
