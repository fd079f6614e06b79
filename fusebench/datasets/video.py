"""``video``: synthetic IR/EO frame sequences for registration (thesis ch. 2, docs/datasets.md).

A person-like figure (ellipse body under a head disk, as in ``irvis``) walks across a static
scene, left to right and slightly downhill, so that its head-top moves in both axes. The scene is
defined in the infrared (IR) frame geometry; the EO camera sees it through the known transform

    x_IR = k · x_EO + Δx,   y_IR = k · y_EO + Δy

(pixel coordinates, x = column, y = row), i.e. EO pixel (x, y) shows the scene point
(k·x + Δx, k·y + Δy). Both cameras render the figure analytically (with a one-pixel soft edge,
so the head-top position is not quantised to whole pixels) rather than by resampling, so the
ground truth holds exactly.

* **IR**: smooth thermal background (70 ± 25 grey levels), the figure at 200 (head 215), optics
  blur σ 1 and noise of 2 grey levels.
* **EO**: an intensity-remapped view of the same thermal world (230 − 0.7·T, so the warm figure
  is dark) plus an EO-only fine texture fixed to the EO image (±25 grey levels), noise 3.

Everything is seeded; images are 8-bit valued.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import map_coordinates

from ..errors import ParameterError
from ..ranges import Range
from ..registry import register_dataset
from .common import (
    DATA_RANGE,
    MAX_SIZE,
    SEED_RANGE,
    quantise,
    random_stream,
    smooth_field,
    spatial_gaussian,
)
from .irvis import BODY_AXES, HEAD_CENTRE, HEAD_RADIUS
from .sample import Sample

FIGURE_HEIGHT = 0.35  # of the image size
PATH_COLUMNS = (0.22, 0.72)  # first and last figure centre column, of the image size
PATH_TOPS = (0.22, 0.36)  # first and last head-top row, of the image size
BACKGROUND, VARIATION, BODY, HEAD = 70.0, 25.0, 200.0, 215.0
IR_BLUR, IR_NOISE, EO_NOISE, EO_TEXTURE = 1.0, 2.0, 3.0, 25.0
MAX_FRAMES = 1000
MAX_SCALE = 10.0  # EO → IR magnification k; the figure must stay in view
MAX_SHIFT = float(MAX_SIZE)  # pixels of Δx, Δy


def _soft_ellipse(shape, centre, axes):
    """Coverage in [0, 1] of an ellipse, with a linear edge about one pixel wide."""
    rows, cols = np.ogrid[: shape[0], : shape[1]]
    radius = np.sqrt(((cols - centre[1]) / axes[0]) ** 2 + ((rows - centre[0]) / axes[1]) ** 2)
    # (radius − 1)·min(axes) approximates the distance to the outline in pixels
    return np.clip(0.5 - (radius - 1.0) * min(axes), 0.0, 1.0)


def _silhouette(shape, top, column, height):
    """Body and head coverage of a figure whose head-top is at (row ``top``, column ``column``)."""
    head_top_offset = HEAD_CENTRE - HEAD_RADIUS  # the head disk pokes above nothing else
    top = top - head_top_offset * height
    body = _soft_ellipse(
        shape,
        (top + height * (1 - BODY_AXES[1]), column),
        (BODY_AXES[0] * height, BODY_AXES[1] * height),
    )
    head = _soft_ellipse(shape, (top + HEAD_CENTRE * height, column), (HEAD_RADIUS * height,) * 2)
    return body, head


def _paint(background, body, head):
    """The background with the warm figure blended in by its coverage."""
    coverage = np.maximum(body, head)
    temperature = np.where(head >= body, HEAD, BODY)
    return background + (temperature - background) * coverage


def video_sequence(
    frames: int = 12,
    size: int = 128,
    scale: float = 1.1,
    dx: float = 4.0,
    dy: float = -3.0,
    seed: int = 0,
):
    """Synchronised IR and EO frames of a walking figure with a known EO → IR transform.

    Parameters
    ----------
    frames : int
        Number of frames (at least 2).
    size : int
        Height and width of both cameras' frames (at least 32).
    scale, dx, dy : float
        The ground truth k, Δx, Δy of ``x_IR = k·x_EO + Δx``, ``y_IR = k·y_EO + Δy``.
    seed : int
        Seed of the backgrounds, textures, path jitter and noise.

    Returns
    -------
    ir_frames, eo_frames : list of ndarray
        ``frames`` float64 arrays of shape (size, size), 8-bit valued.
    truth : tuple of float
        ``(scale, dx, dy)``.
    """
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 2:
        raise ParameterError(f"video: frames must be an integer of at least 2, not {frames!r}")
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 32:
        raise ParameterError(f"video: size must be an integer of at least 32, not {size!r}")
    if not scale > 0:
        raise ParameterError(f"video: scale must be positive, not {scale!r}")
    rng = random_stream(seed, "video")
    shape = (size, size)
    thermal = BACKGROUND + VARIATION * (2.0 * smooth_field(rng, shape, 0.15 * size) - 1.0)
    texture = EO_TEXTURE * (2.0 * smooth_field(rng, shape, 1.5) - 1.0)
    # EO pixel (r, c) sees the IR-world point (k·r + Δy, k·c + Δx); the thermal field is smooth,
    # so bilinear sampling of it is exact enough for a background
    rows, cols = np.mgrid[:size, :size].astype(np.float64)
    thermal_eo = map_coordinates(
        thermal, [scale * rows + dy, scale * cols + dx], order=1, mode="reflect"
    )
    jitter = rng.uniform(-0.03, 0.03, size=2) * size
    columns = np.linspace(*PATH_COLUMNS, frames) * size + jitter[0]
    tops = np.linspace(*PATH_TOPS, frames) * size + jitter[1]
    height = FIGURE_HEIGHT * size
    ir_frames, eo_frames = [], []
    for column, top in zip(columns, tops):
        body, head = _silhouette(shape, top, column, height)
        ir = _paint(thermal, body, head)
        ir_frames.append(
            quantise(spatial_gaussian(ir, IR_BLUR) + IR_NOISE * rng.standard_normal(shape))
        )
        body, head = _silhouette(shape, (top - dy) / scale, (column - dx) / scale, height / scale)
        world = _paint(thermal_eo, body, head)
        eo = 230.0 - 0.7 * world + texture * (1.0 - np.maximum(body, head))
        eo_frames.append(quantise(eo + EO_NOISE * rng.standard_normal(shape)))
    return ir_frames, eo_frames, (float(scale), float(dx), float(dy))


@register_dataset(
    "video",
    has_reference=False,
    modalities=("visible", "infrared"),
    citation="Z. Liu, PhD thesis, University of Ottawa, 2007, ch. 2 (IR/visible "
    "image registration from a moving person's head-top)",
    ranges={
        "frames": (2, MAX_FRAMES),
        "size": (32, MAX_SIZE),
        "scale": Range(0, MAX_SCALE, open_low=True),
        "dx": (-MAX_SHIFT, MAX_SHIFT),
        "dy": (-MAX_SHIFT, MAX_SHIFT),
        **SEED_RANGE,
    },
)
def video(
    *,
    frames: int = 12,
    size: int = 128,
    scale: float = 1.1,
    dx: float = 4.0,
    dy: float = -3.0,
    seed: int = 0,
):
    """Frame pairs of a synthetic IR/EO sequence with a known misregistration, one Sample per frame.

    Parameters
    ----------
    frames, size, scale, dx, dy, seed
        As for :func:`video_sequence`.

    Yields
    ------
    Sample
        Id ``"frameNN"``; sources (visible = the raw, unregistered EO frame, infrared), no
        reference; ``meta["transform"]`` = (k, Δx, Δy) mapping EO to IR, ``meta["frame"]`` the
        frame index. Register the sequence with :func:`fusebench.applications.registration.register`
        before fusing.
    """
    ir_frames, eo_frames, truth = video_sequence(frames, size, scale, dx, dy, seed)
    for index, (ir, eo) in enumerate(zip(ir_frames, eo_frames)):
        yield Sample(
            id=f"frame{index:02d}",
            sources=[eo, ir],
            reference=None,
            data_range=DATA_RANGE,
            source_names=("visible", "infrared"),
            meta={"transform": truth, "frame": index},
        )
