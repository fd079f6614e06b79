"""``multifocus``: two differently focused views of a sharp reference image.

A focus layout splits the image between the sources: source A is sharp where the ground-truth focus
map ``meta["focus_map"]`` is True and defocused elsewhere, source B the other way round, so the
sharp reference is recoverable pixel by pixel. Layouts (parameter ``mask``):

``halves``
    A is sharp on the left half, B on the right half.
``blobs``
    Smooth random regions: seeded white noise low-pass filtered (Gaussian of 8 % of the shorter
    side) and split at its median, so each source is sharp on about half the image.
``depth``
    A depth-dependent defocus driven by the disparity map of scikit-image's ``stereo_motorcycle``
    (its left view is the default image; other images get the map resampled to their frame, a
    synthetic depth layout). Disparity d is proportional to inverse depth, and a thin lens' circle
    of confusion grows linearly with the inverse-depth distance from the focused plane, so blur
    grows linearly with disparity: with d_split the median disparity, A (focused near) is sharp
    where d ≥ d_split and its blur grows as d_split − d beyond that; B (focused far) is sharp where
    d < d_split and its blur grows as d − d_split. Each source's depth of field thus ends where the
    other's begins (recorded as ``meta["focus_disparity"]``, the centres of the two in-focus
    disparity ranges). Both sources share one blur-per-disparity gain, set so that the pixel
    farthest from either in-focus range gets the full ``sigma`` (or ``radius``).

Blur (parameter ``blur``): ``gaussian`` of standard deviation ``sigma`` or a uniform ``disk`` of
``radius`` (pixels, fractional radii anti-aliased at the rim). Spatially varying blur is rendered
by blending the two nearest of 8 evenly spaced blur strengths, so a pixel of zero blur is the
reference pixel exactly. Sources are rounded to 8-bit values; ``meta["blur_strength"]`` holds each
source's per-pixel σ or radius.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import ndimage
from skimage.transform import resize

from ..errors import ParameterError
from ..registry import register_dataset
from .bundled import check_reference_images, motorcycle_disparity, reference_images
from .common import (
    DATA_RANGE,
    SEED_RANGE,
    WORKING_SIZE,
    fit_to_size,
    quantise,
    random_stream,
    smooth_field,
    spatial_gaussian,
)
from .sample import Sample

MASKS = ("halves", "blobs", "depth")
BLURS = ("gaussian", "disk")
DEFAULT_IMAGES = ("camera", "astronaut", "coffee", "ascent")
BLUR_LEVELS = 8
# pixels of defocus: a disk of radius r is a (2r + 1)² kernel convolved directly, a Gaussian
# is separable and cheap
MAX_SIGMA, MAX_RADIUS = 100.0, 32.0
BLOB_SMOOTHING = 0.08  # of the shorter side: a few large regions per image


class FocusLayout(NamedTuple):
    """Where each source is in focus and how strongly it is blurred elsewhere."""

    focus_map: np.ndarray  # bool: True where source A is the sharp one
    blur_amounts: tuple[np.ndarray, np.ndarray]  # per source, fraction of the full blur, 0..1
    source_names: tuple[str, str]
    meta: dict


def halves_layout(shape: tuple[int, int], size: int, rng: np.random.Generator) -> FocusLayout:
    """A sharp on the left half, B on the right half."""
    focus_map = np.zeros(shape, dtype=bool)
    focus_map[:, : shape[1] // 2] = True
    return FocusLayout(focus_map, (~focus_map * 1.0, focus_map * 1.0), ("left", "right"), {})


def blobs_layout(shape: tuple[int, int], size: int, rng: np.random.Generator) -> FocusLayout:
    """Smooth random regions, about half the image each."""
    field = smooth_field(rng, shape, BLOB_SMOOTHING * min(shape))
    focus_map = field > np.median(field)
    return FocusLayout(focus_map, (~focus_map * 1.0, focus_map * 1.0), ("A", "B"), {})


def depth_layout(shape: tuple[int, int], size: int, rng: np.random.Generator) -> FocusLayout:
    """Blur linear in disparity distance from each source's in-focus range (module docstring)."""
    disparity = fit_to_size(motorcycle_disparity(), size)
    if disparity.shape != shape:
        disparity = resize(disparity, shape, order=1, mode="reflect", preserve_range=True)
    split = float(np.median(disparity))
    near_excess = np.maximum(split - disparity, 0.0)  # A, focused near, blurs with distance
    far_excess = np.maximum(disparity - split, 0.0)  # B, focused far, blurs when nearer
    gain = 1.0 / max(near_excess.max(), far_excess.max(), np.finfo(float).tiny)
    meta = {
        "disparity": disparity,
        "split_disparity": split,
        "focus_disparity": ((split + disparity.max()) / 2, (disparity.min() + split) / 2),
    }
    return FocusLayout(
        disparity >= split, (near_excess * gain, far_excess * gain), ("near", "far"), meta
    )


# Every layout takes (image shape, working size, random stream), whether it needs them or not, so
# that the generator can call any of them.
LAYOUTS = {"halves": halves_layout, "blobs": blobs_layout, "depth": depth_layout}


def disk_kernel(radius: float) -> np.ndarray:
    """Normalised uniform disk of a possibly fractional ``radius``.

    A rim pixel weighs its approximate coverage, so the kernel changes continuously with the radius
    and is the identity below half a pixel.
    """
    reach = int(np.ceil(radius + 0.5))
    y, x = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    kernel = np.clip(radius + 0.5 - np.hypot(x, y), 0.0, 1.0)
    return kernel / kernel.sum()


def blurred(image: np.ndarray, blur: str, strength: float) -> np.ndarray:
    """``image`` blurred by a Gaussian (σ = ``strength``) or a disk (radius = ``strength``)."""
    if strength == 0:
        return image
    if blur == "gaussian":
        return spatial_gaussian(image, strength)
    kernel = disk_kernel(strength)
    return ndimage.convolve(
        image, kernel.reshape(kernel.shape + (1,) * (image.ndim - 2)), mode="reflect"
    )


def defocus(image: np.ndarray, amount: np.ndarray, blur: str, strength: float) -> np.ndarray:
    """Blur pixels by ``amount`` × ``strength``, blending the two nearest quantised strengths."""
    position = amount * BLUR_LEVELS
    lower = np.minimum(np.floor(position), BLUR_LEVELS - 1)
    weight = position - lower
    needed = np.union1d(lower[weight < 1], lower[weight > 0] + 1)
    if image.ndim == 3:
        lower, weight = lower[..., None], weight[..., None]
    result = np.zeros_like(image)
    for level in needed:
        share = np.where(lower == level, 1.0 - weight, 0.0) + np.where(
            lower + 1 == level, weight, 0.0
        )
        result += share * blurred(image, blur, strength * level / BLUR_LEVELS)
    return quantise(result)


@register_dataset(
    "multifocus",
    has_reference=True,
    modalities=("focus A", "focus B"),
    choices={"mask": MASKS, "blur": BLURS},
    citation="Z. Liu, PhD thesis, University of Ottawa, 2007 (assessment with a ground truth)",
    ranges={
        "size": WORKING_SIZE,
        "sigma": (0, MAX_SIGMA),
        "radius": (0, MAX_RADIUS),
        **SEED_RANGE,
    },
    check=check_reference_images,
)
def multifocus(
    *,
    images: tuple = (),
    folder: str = "",
    size: int = 256,
    colour: bool = False,
    mask: str = "halves",
    blur: str = "gaussian",
    sigma: float = 2.0,
    radius: float = 3.0,
    seed: int = 0,
):
    """Multi-focus pairs with a known sharp reference and focus map.

    Parameters
    ----------
    images : tuple of str
        Bundled image names (see :data:`fusebench.datasets.bundled.BUNDLED_IMAGES`) or file stems in
        ``folder``. Empty: ``("motorcycle",)`` for ``mask="depth"``, else camera, astronaut,
        coffee and ascent; with a folder, all its images.
    folder : str
        Folder of user reference images (rescaled to 8-bit values).
    size : int
        Working size: shorter side resized to ``size`` and the centre square kept; 0 = native.
    colour : bool
        Keep colour references in RGB (blurred per channel); default luminance.
    mask : {"halves", "blobs", "depth"}
        Focus layout (module docstring).
    blur : {"gaussian", "disk"}
        Defocus kernel.
    sigma : float
        Standard deviation (pixels) of the full Gaussian defocus.
    radius : float
        Radius (pixels) of the full disk defocus.
    seed : int
        Seed of the ``blobs`` layout (the others are deterministic).

    Yields
    ------
    Sample
        Id ``"<image>/<mask>"``; sources (A, B), reference = the sharp image; ``meta`` holds
        ``focus_map`` (True where A is sharp), ``blur_strength`` (per-source σ or radius maps),
        the parameters and, for ``depth``, ``disparity``, ``split_disparity`` and
        ``focus_disparity`` (A's, B's).
    """
    strength = sigma if blur == "gaussian" else radius
    if not strength >= 0:
        raise ParameterError(
            f"multifocus: {'sigma' if blur == 'gaussian' else 'radius'} must be "
            f"non-negative, not {strength}"
        )
    default = ("motorcycle",) if mask == "depth" else DEFAULT_IMAGES
    for name, reference in reference_images(images, folder, size, colour, default):
        layout = LAYOUTS[mask](reference.shape[:2], size, random_stream(seed, name, "multifocus"))
        sources = [defocus(reference, amount, blur, strength) for amount in layout.blur_amounts]
        meta = {
            "focus_map": layout.focus_map,
            "blur_strength": tuple(amount * strength for amount in layout.blur_amounts),
            "image": name,
            "mask": mask,
            "blur": blur,
            "strength": strength,
            **layout.meta,
        }
        yield Sample(
            id=f"{name}/{mask}",
            sources=sources,
            reference=reference,
            data_range=DATA_RANGE,
            source_names=layout.source_names,
            meta=meta,
        )
