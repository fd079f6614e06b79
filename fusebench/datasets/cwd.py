"""``cwd``: synthetic concealed-weapon scenes, visible and infrared (thesis ch. 4).

Each scene shows one person from the waist up in front of a wall, built in this order:

1. **Geometry.** A head ellipse (semi-axes 0.09 × 0.12 of the image side) on a neck above a torso
   ellipse (semi-axes 0.25 × 0.45) that runs out at the bottom, at a seeded horizontal position;
   ``meta["body_mask"]`` is their union. A handgun-like weapon (a barrel bar 0.26 × 0.075 of the
   side with a grip bar 0.15 × 0.085 at one end, seeded rotation within ±35° and seeded position
   in the chest) lies inside the torso; ``meta["weapon_mask"]`` is its silhouette.
2. **Visible.** The wall is scikit-image's ``brick`` texture, dimmed; the clothing a mid-grey
   fabric (fine seeded grain and soft folds); the face scikit-image's ``astronaut`` face cropped
   into the head ellipse. The weapon is concealed: it leaves no trace in the visible band. Sensor
   noise of 2 grey levels.
3. **Infrared.** About 0.1 K per grey level (wall ≈ 22 °C at 60, bare skin ≈ 34 °C at 170). Wall
   60 ± 35 grey levels of smooth seeded variation, clothed body 140 ± 20 (a broad spread, as in
   real thermal scenes, that uses up several of the K clusters), the face's bare skin 170 ± 10
   (warmer, with a face's pattern of cooler and warmer patches), the weapon 185 (``weapon="hot"``)
   or 5 (``weapon="cold"``, about 16 °C, colder than anything else); then optics blur (σ 0.7) and
   noise of 1 grey level. A hot weapon is metal warmed by the body and seen through thin fabric
   (about 35.5 °C): a little warmer than the warmest skin, so it is the hottest class as the
   thesis' rule presumes, but not an outlier far above everything (at 225 it would be about
   40 °C, hotter than the body core). How far it sits above the skin decides the cluster number
   from which FCM gives the weapon a class of its own (K = 9–10 on these scenes); from there on the
   threshold, the mean of that class, is the weapon's own mean, and the detection loses the
   weapon's blurred rim.

Both bands are 8-bit valued; ``has_reference`` is False (there is no "correct" fusion), the
ground truth for detection is ``meta["weapon_mask"]``, the weapon's silhouette. With a blur below a
pixel and a weapon about 10 pixels wide (128² scenes) it coincides, but for 1–4 of about 500
pixels, with the half-contrast region of the imaged weapon, where the weapon's contrast
dominates: the region an annotator of the infrared image would mark. Its rim pixels carry 0.5–0.8
of the weapon's contrast.
"""

from __future__ import annotations

import numpy as np
from skimage.transform import resize

from ..color import luminance
from ..errors import ParameterError
from ..registry import register_dataset
from .bundled import bundled_image
from .common import (
    DATA_RANGE,
    MAX_SIZE,
    SEED_RANGE,
    fit_to_size,
    quantise,
    random_stream,
    smooth_field,
    spatial_gaussian,
)
from .sample import Sample

WEAPONS = ("hot", "cold")
MAX_SCENES = 1000
HEAD_AXES, HEAD_CENTRE = (0.09, 0.12), 0.22  # (columns, rows) and centre row, of the side
TORSO_AXES, TORSO_CENTRE = (0.25, 0.45), 0.80
NECK_HALF_WIDTH = 0.04
BARREL, GRIP = (0.26, 0.075), (0.15, 0.085)  # (length, thickness), of the side
WEAPON_ANGLE = 35.0  # degrees, largest rotation either way
FACE_CROP = (slice(30, 190), slice(165, 285))  # the astronaut's head in the 512 × 512 image
WALL_DIMMING, CLOTH_GREY, CLOTH_GRAIN, CLOTH_FOLDS = 0.6, 110.0, 12.0, 25.0
VISIBLE_NOISE = 2.0
WALL_TEMPERATURE, WALL_VARIATION = 60.0, 35.0
BODY_TEMPERATURE, BODY_VARIATION = 140.0, 20.0
FACE_TEMPERATURE, FACE_VARIATION = 170.0, 10.0
WEAPON_TEMPERATURE = {"hot": 185.0, "cold": 5.0}
INFRARED_BLUR, INFRARED_NOISE = 0.7, 1.0


def _ellipse(shape, centre, axes):
    rows, cols = np.ogrid[: shape[0], : shape[1]]
    return ((cols - centre[1]) / axes[0]) ** 2 + ((rows - centre[0]) / axes[1]) ** 2 <= 1.0


def _bar(shape, start, angle, length, thickness):
    """Pixels of a bar from ``start`` (row, col) along ``angle`` (radians, 0 = to the right)."""
    rows, cols = np.mgrid[: shape[0], : shape[1]].astype(np.float64)
    along = (cols - start[1]) * np.cos(angle) - (rows - start[0]) * np.sin(angle)
    across = (cols - start[1]) * np.sin(angle) + (rows - start[0]) * np.cos(angle)
    return (along >= 0) & (along <= length) & (np.abs(across) <= thickness / 2)


def person(size: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Head, body (head, neck and torso) and weapon masks of one seeded figure.

    Returns
    -------
    head, body, weapon : ndarray of bool, shape (size, size)
    """
    shape = (size, size)
    column = size * (0.5 + rng.uniform(-0.1, 0.1))
    head = _ellipse(shape, (HEAD_CENTRE * size, column), (HEAD_AXES[0] * size, HEAD_AXES[1] * size))
    torso = _ellipse(
        shape, (TORSO_CENTRE * size, column), (TORSO_AXES[0] * size, TORSO_AXES[1] * size)
    )
    cols = np.arange(size)[None, :]
    rows = np.arange(size)[:, None]
    neck = (
        (np.abs(cols - column) <= NECK_HALF_WIDTH * size)
        & (rows >= HEAD_CENTRE * size)
        & (rows <= TORSO_CENTRE * size)
    )
    angle = np.deg2rad(rng.uniform(-WEAPON_ANGLE, WEAPON_ANGLE))
    # the barrel starts left of the chest centre so the whole gun stays on the torso
    start = (size * rng.uniform(0.55, 0.7), column + size * rng.uniform(-0.14, -0.06))
    barrel = _bar(shape, start, angle, BARREL[0] * size, BARREL[1] * size)
    # the grip hangs from the barrel's rear end, perpendicular to it (downwards when unrotated)
    grip = _bar(shape, start, angle - np.pi / 2, GRIP[0] * size, GRIP[1] * size)
    return head, head | neck | torso, (barrel | grip) & torso


def visible_band(
    size: int, head: np.ndarray, body: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Dimmed brick wall, fabric-textured clothing and the astronaut's face; weapon hidden."""
    wall = WALL_DIMMING * fit_to_size(luminance(np.asarray(bundled_image("brick"), float)), size)
    grain = spatial_gaussian(rng.standard_normal((size, size)), 0.7)
    folds = 2.0 * smooth_field(rng, (size, size), 0.06 * size) - 1.0
    cloth = CLOTH_GREY + CLOTH_GRAIN * grain / (grain.std() or 1.0) + CLOTH_FOLDS * folds
    image = np.where(body, cloth, wall)
    rows, cols = np.nonzero(head)
    top, left = rows.min(), cols.min()
    face = luminance(np.asarray(bundled_image("astronaut"), float)[FACE_CROP])
    face = resize(
        face,
        (rows.max() - top + 1, cols.max() - left + 1),
        order=1,
        anti_aliasing=True,
        preserve_range=True,
    )
    image[rows, cols] = face[rows - top, cols - left]
    return quantise(image + VISIBLE_NOISE * rng.standard_normal(image.shape))


def infrared_band(
    head: np.ndarray,
    body: np.ndarray,
    weapon_mask: np.ndarray,
    weapon: str,
    rng: np.random.Generator,
) -> np.ndarray:
    """Cool wall, warm body, warmer skin and the weapon at its own temperature; blurred, noisy."""
    shape = body.shape
    wall = WALL_TEMPERATURE + WALL_VARIATION * (
        2.0 * smooth_field(rng, shape, 0.15 * shape[0]) - 1.0
    )
    clothed = BODY_TEMPERATURE + BODY_VARIATION * (
        2.0 * smooth_field(rng, shape, 0.08 * shape[0]) - 1.0
    )
    skin = FACE_TEMPERATURE + FACE_VARIATION * (
        2.0 * smooth_field(rng, shape, 0.03 * shape[0]) - 1.0
    )
    thermal = np.where(body, clothed, wall)
    thermal = np.where(head, skin, thermal)
    thermal = np.where(weapon_mask, WEAPON_TEMPERATURE[weapon], thermal)
    blurred = spatial_gaussian(thermal, INFRARED_BLUR)
    return quantise(blurred + INFRARED_NOISE * rng.standard_normal(shape))


@register_dataset(
    "cwd",
    has_reference=False,
    modalities=("visible", "infrared"),
    choices={"weapon": WEAPONS},
    citation="Z. Liu, PhD thesis, University of Ottawa, 2007, ch. 4 (concealed weapon detection)",
    ranges={"count": (1, MAX_SCENES), "size": (32, MAX_SIZE), **SEED_RANGE},
)
def cwd(*, count: int = 4, size: int = 128, seed: int = 0, weapon: str = "hot"):
    """Concealed-weapon scenes: a person whose clothing hides a weapon seen only in infrared.

    Parameters
    ----------
    count : int
        Number of scenes (at least 1).
    size : int
        Side of the square images (at least 32).
    seed : int
        Seed of the figure's and weapon's placement, textures, thermal variation and noise.
    weapon : str
        ``"hot"`` (default): the weapon is warmer than the body; ``"cold"``: colder than the wall.

    Yields
    ------
    Sample
        Id ``"sceneNN"``; sources (visible, infrared), no reference; ``meta`` holds
        ``weapon_mask`` (also as ``target_mask``) and ``body_mask`` (bool) and the parameters.
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ParameterError(f"cwd: count must be a positive integer, not {count!r}")
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 32:
        raise ParameterError(f"cwd: size must be an integer of at least 32, not {size!r}")
    if weapon not in WEAPONS:
        raise ParameterError(f"cwd: weapon must be one of {WEAPONS}, not {weapon!r}")
    for index in range(1, count + 1):
        name = f"scene{index:02d}"
        rng = random_stream(seed, name, "cwd")
        head, body, weapon_mask = person(size, rng)
        visible = visible_band(size, head, body, rng)
        infrared = infrared_band(head, body, weapon_mask, weapon, rng)
        # the weapon is also the target of the target metrics (its contrast in the mosaic, the
        # visible image kept away from it)
        meta = {
            "weapon_mask": weapon_mask,
            "target_mask": weapon_mask,
            "body_mask": body,
            "weapon": weapon,
            "size": size,
        }
        yield Sample(
            id=name,
            sources=[visible, infrared],
            reference=None,
            data_range=DATA_RANGE,
            source_names=("visible", "infrared"),
            meta=meta,
        )
