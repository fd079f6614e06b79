"""Helpers shared by generated datasets: seeded random streams, 8-bit quantisation, working size.

Every generated image is "8-bit valued": float64 holding integers in 0..255, with ``data_range``
255, so that metrics see exactly what they would see on real 8-bit files.
"""

from __future__ import annotations

import zlib

import numpy as np
from scipy import ndimage
from skimage.transform import resize

from ..errors import ParameterError
from ..ranges import SEED, Range

DATA_RANGE = 255.0
MAX_SIZE = 4096  # pixels per side of a generated image: a 4096² float64 image is 128 MB
MAX_NOISE = 1000.0  # grey levels of noise (standard deviation); 8-bit values are clipped anyway
# the registered ranges shared by the generated datasets
WORKING_SIZE = Range(0, MAX_SIZE)  # the working size of bundled or user images; 0 = native
NOISE = Range(0, MAX_NOISE)
SEED_RANGE = {"seed": SEED}


def random_stream(seed: int, *keys: str) -> np.random.Generator:
    """A generator determined by ``seed`` and the ``keys`` (image name, purpose).

    Keying the stream by name, not by position, keeps one image's random fields unchanged when
    other images are added to or removed from a dataset.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed must be a non-negative integer, not {seed!r}")
    return np.random.default_rng([int(seed), *(zlib.crc32(key.encode()) for key in keys)])


def quantise(image: np.ndarray) -> np.ndarray:
    """Round to integers and clip to 0..255, as an 8-bit sensor or file would."""
    return np.clip(np.round(image), 0.0, DATA_RANGE)


def spatial_gaussian(image: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur over rows and columns only (channels stay separate); mirrored borders."""
    sigmas = (sigma, sigma) + (0,) * (image.ndim - 2)
    return ndimage.gaussian_filter(image, sigmas, mode="reflect")


def smooth_field(rng: np.random.Generator, shape: tuple[int, int], smoothing: float) -> np.ndarray:
    """Seeded white noise low-pass filtered by Gaussian ``smoothing`` (pixels), scaled to [0, 1]."""
    field = ndimage.gaussian_filter(rng.standard_normal(shape), smoothing, mode="wrap")
    return (field - field.min()) / (np.ptp(field) or 1.0)


def fit_to_size(array: np.ndarray, size: int) -> np.ndarray:
    """Resize so the shorter side is ``size`` and crop the centre ``size`` × ``size``.

    ``size=0`` keeps the array as it is. Resizing is bilinear with anti-aliasing when shrinking;
    the result is not rounded (callers quantise images, not disparity maps).
    """
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 0:
        raise ParameterError(f"size must be a non-negative integer (0 = native), not {size!r}")
    if size == 0:
        return np.asarray(array, dtype=np.float64)
    height, width = array.shape[:2]
    scale = size / min(height, width)
    shape = (max(size, round(height * scale)), max(size, round(width * scale)))
    resized = resize(
        np.asarray(array, dtype=np.float64),
        shape,
        order=1,
        mode="reflect",
        anti_aliasing=scale < 1,
        preserve_range=True,
    )
    top, left = (shape[0] - size) // 2, (shape[1] - size) // 2
    return resized[top : top + size, left : left + size]
