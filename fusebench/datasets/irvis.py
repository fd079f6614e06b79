"""``irvis``: synthetic infrared/visible pairs with warm targets hidden in the dark (thesis ch. 3).

Each natural reference image (the *scene*) gives one pair, built in this order:

1. **Targets.** ``targets`` person-like figures, one per equal-width column of the image at a seeded
   position within it: an upright ellipse body (semi-axes 0.16 h × 0.42 h, standing on the
   figure's bottom) under an overlapping head disk (radius 0.1 h, centre 0.12 h below the top),
   h = 28–42 % of the image height (less when many figures share a narrow image).
   ``meta["target_mask"]`` is their union: one connected region per figure unless figures are
   only a few pixels tall.
2. **Visible.** Illumination 1 everywhere except in shadows, where it falls to ``low_light``: a
   soft-edged ellipse (semi-axes 0.5 h × 0.7 h) around each target and, so that darkness alone does
   not give the targets away, decoy shadows without targets (the brightest 20 % of a seeded smooth
   field). Visible = scene × illumination + Gaussian sensor noise of ``noise`` grey levels. The
   targets leave no trace in the visible band beyond the shadow they stand in.
3. **Infrared.** A smooth thermal background (70 ± 25 grey levels of seeded low-frequency
   variation, plus 15 % of the scene's smoothed contrast, standing for emissivity differences),
   the targets pasted at body 190 / head 215, then optics blur (Gaussian σ 1) and noise of 2 grey
   levels. Targets are therefore far warmer than any background pixel.

Both bands are 8-bit valued. There is no fused reference: no image is "the" correct fusion of a
visible and an infrared view, so ``has_reference`` is False. ``meta["scene"]`` keeps the noiseless,
fully lit scene and ``meta["illumination"]`` the shading, for studies of the visible band alone;
neither is a fusion ground truth.
"""

from __future__ import annotations

import numpy as np

from ..color import luminance
from ..errors import ParameterError
from ..ranges import Range
from ..registry import register_dataset
from .bundled import check_reference_images, reference_images
from .common import (
    DATA_RANGE,
    NOISE,
    SEED_RANGE,
    WORKING_SIZE,
    quantise,
    random_stream,
    smooth_field,
    spatial_gaussian,
)
from .sample import Sample

DEFAULT_IMAGES = ("camera", "motorcycle", "brick", "rocket")
MAX_TARGETS = 32  # one image column strip each
TARGET_HEIGHT = (0.28, 0.42)  # of the image height
BODY_AXES = (0.16, 0.42)  # semi-axes (columns, rows) of the body, in target heights
HEAD_RADIUS, HEAD_CENTRE = 0.1, 0.12  # in target heights, the centre below the top: a neck overlap
SHADOW_AXES = (0.5, 0.7)  # semi-axes of the shadow around a target, in target heights
DECOY_FRACTION = 0.2  # of the image area darkened without a target
BACKGROUND_TEMPERATURE, BACKGROUND_VARIATION, EMISSIVITY_CONTRAST = 70.0, 25.0, 0.15
BODY_TEMPERATURE, HEAD_TEMPERATURE = 190.0, 215.0
INFRARED_BLUR, INFRARED_NOISE = 1.0, 2.0


def _ellipse(shape: tuple[int, int], centre: tuple[float, float], axes: tuple[float, float]):
    rows, cols = np.ogrid[: shape[0], : shape[1]]
    return ((cols - centre[1]) / axes[0]) ** 2 + ((rows - centre[0]) / axes[1]) ** 2 <= 1.0


def place_targets(shape: tuple[int, int], count: int, rng: np.random.Generator):
    """Body and head masks and shadow regions of ``count`` figures, one per image column strip.

    Returns
    -------
    body, head, shadow : ndarray of bool
    heights : list of float
        Height (pixels) of each figure.
    """
    height, width = shape
    strip = width / count
    body, head, shadow = (np.zeros(shape, dtype=bool) for _ in range(3))
    heights = []
    for index in range(count):
        # a figure's body must fit its strip, so many targets on a narrow image get smaller
        size = min(rng.uniform(*TARGET_HEIGHT) * height, 0.9 * strip / (2 * BODY_AXES[0]))
        half_width = BODY_AXES[0] * size
        column = index * strip + rng.uniform(half_width, strip - half_width)
        top = rng.uniform(0.05 * height, 0.95 * height - size)
        body |= _ellipse(
            shape,
            (top + size * (1 - BODY_AXES[1]), column),
            (BODY_AXES[0] * size, BODY_AXES[1] * size),
        )
        head |= _ellipse(shape, (top + HEAD_CENTRE * size, column), (HEAD_RADIUS * size,) * 2)
        shadow |= _ellipse(
            shape, (top + size / 2, column), (SHADOW_AXES[0] * size, SHADOW_AXES[1] * size)
        )
        heights.append(size)
    return body, head, shadow, heights


def visible_band(
    scene: np.ndarray,
    shadow: np.ndarray,
    softness: float,
    low_light: float,
    noise: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """The darkened, noisy visible image and its illumination map."""
    decoys = smooth_field(rng, shadow.shape, 0.1 * min(shadow.shape))
    darkness = shadow | (decoys > np.quantile(decoys, 1 - DECOY_FRACTION))
    shade = np.clip(spatial_gaussian(darkness * 1.0, softness), 0.0, 1.0)
    illumination = 1.0 - (1.0 - low_light) * shade
    lit = scene * (illumination[..., None] if scene.ndim == 3 else illumination)
    return quantise(lit + noise * rng.standard_normal(scene.shape)), illumination


def infrared_band(
    scene: np.ndarray, body: np.ndarray, head: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Smooth thermal background with the warm targets pasted in, blurred and noisy."""
    shape = body.shape
    grey = luminance(scene)
    variation = 2.0 * smooth_field(rng, shape, 0.15 * min(shape)) - 1.0
    structure = spatial_gaussian(grey, 2.0) - grey.mean()
    thermal = (
        BACKGROUND_TEMPERATURE + BACKGROUND_VARIATION * variation + EMISSIVITY_CONTRAST * structure
    )
    thermal = np.where(body, BODY_TEMPERATURE, thermal)
    thermal = np.where(head, HEAD_TEMPERATURE, thermal)
    blurred = spatial_gaussian(thermal, INFRARED_BLUR)
    return quantise(blurred + INFRARED_NOISE * rng.standard_normal(shape))


@register_dataset(
    "irvis",
    has_reference=False,
    modalities=("visible", "infrared"),
    citation="Z. Liu, PhD thesis, University of Ottawa, 2007, ch. 3 (context "
    "enhancement of night-time surveillance imagery)",
    ranges={
        "size": WORKING_SIZE,
        "targets": (1, MAX_TARGETS),
        "low_light": Range(0, 1, open_low=True),
        "noise": NOISE,
        **SEED_RANGE,
    },
    check=check_reference_images,
)
def irvis(
    *,
    images: tuple = (),
    folder: str = "",
    size: int = 256,
    colour: bool = False,
    targets: int = 2,
    low_light: float = 0.15,
    noise: float = 4.0,
    seed: int = 0,
):
    """Visible/infrared pairs: warm person-like targets standing in dark parts of the visible scene.

    Parameters
    ----------
    images : tuple of str
        Bundled image names or file stems in ``folder`` used as scenes. Empty: camera, motorcycle,
        brick and rocket; with a folder, all its images.
    folder : str
        Folder of user scene images (rescaled to 8-bit values).
    size : int
        Working size: shorter side resized to ``size`` and the centre square kept; 0 = native.
    colour : bool
        Keep a colour scene's visible band in RGB (the infrared band is always grey).
    targets : int
        Number of figures per image (at least 1).
    low_light : float
        Fraction of the light left in the shadows, in (0, 1].
    noise : float
        Standard deviation (grey levels) of the visible sensor noise.
    seed : int
        Seed of target placement, shadows, thermal background and noise.

    Yields
    ------
    Sample
        Id ``"<image>"``; sources (visible, infrared), no reference; ``meta`` holds
        ``target_mask`` (bool), ``illumination``, ``scene`` and the parameters.
    """
    if targets < 1:
        raise ParameterError(f"irvis: targets must be at least 1, not {targets}")
    if not 0 < low_light <= 1:
        raise ParameterError(f"irvis: low_light must lie in (0, 1], not {low_light}")
    for name, scene in reference_images(images, folder, size, colour, DEFAULT_IMAGES):
        rng = random_stream(seed, name, "irvis")
        body, head, shadow, heights = place_targets(scene.shape[:2], targets, rng)
        visible, illumination = visible_band(
            scene, shadow, 0.1 * float(np.mean(heights)), low_light, noise, rng
        )
        infrared = infrared_band(scene, body, head, rng)
        meta = {
            "target_mask": body | head,
            "illumination": illumination,
            "scene": scene,
            "image": name,
            "targets": targets,
            "low_light": low_light,
            "noise": noise,
        }
        yield Sample(
            id=name,
            sources=[visible, infrared],
            reference=None,
            data_range=DATA_RANGE,
            source_names=("visible", "infrared"),
            meta=meta,
        )
