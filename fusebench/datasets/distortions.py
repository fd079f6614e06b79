"""``distortions``: the equal-RMSE experiment of the thesis (Liu 2007, tables 5.2/5.3).

Seven distorted versions of each reference image are tuned to one target RMSE (default 11 grey
levels), so RMSE and PSNR cannot tell them apart while structure-aware metrics can. The RMSE is that
of the final 8-bit image (rounded and clipped) against the reference.

Representation
--------------
One :class:`~fusebench.datasets.Sample` per reference image, id ``"<image>"``, in the *candidate*
form the benchmark runner scores without fusing:

- ``reference``: the undistorted image; ``sources``: empty — there is nothing to fuse, so only
  reference metrics apply;
- ``meta["candidates"]``: dict distortion name → distorted image, in the order of
  :data:`DISTORTIONS`. Each plays the role of a fused image scored against ``reference`` — one
  column of the thesis' table: ``score(metric, image, reference=sample.reference)``;
- ``meta["rmse"]``: dict name → achieved RMSE; ``meta["parameter"]``: dict name →
  (parameter name, value); ``meta["target_rmse"]``.

Distortions (x the reference, m its mean, L = 255; each is monotone in its parameter, with its
random field drawn once from the seed, so that bisection applies):

``salt_pepper``
    density p: pixels whose fixed uniform draw u < p/2 become 0, u > 1 − p/2 become L.
``gaussian_noise``
    standard deviation σ: x + σ z, z a fixed standard normal field.
``speckle``
    standard deviation σ of multiplicative uniform noise (as MATLAB's ``imnoise``):
    x + x σ √12 (u − ½).
``mean_shift``
    shift δ towards the side with more headroom (up when m ≤ L/2): floor(x ± δ + u) with a fixed
    uniform dither u, so that fractional shifts are representable in 8 bits.
``contrast_stretch``
    gain a: m + (1 + a)(x − m).
``gaussian_blur``
    standard deviation σ (mirrored borders).
``jpeg``
    Pillow baseline JPEG, in memory, at integer quality 1–100; RMSE is not monotone in quality, so
    every quality is tried and the nearest to the target is kept (the first on ties).

The continuous parameters are bisected until the RMSE is within 0.1 % of the target (or the bracket
has collapsed, for the stepwise salt & pepper); the value whose RMSE is nearest is kept. Salt &
pepper moves the RMSE in whole pixels — a flip adds x² or (L − x)² divided by the pixel count to the
MSE — so it stays within 2 % of the target only on large enough images: 256 × 256 at RMSE 11 lands
within 0.2 %, 128 × 128 suffices for RMSE 6, 96 × 96 at RMSE 4 may miss. A target that a distortion
cannot reach on an image (blur on a nearly flat image, say) raises
:class:`~fusebench.errors.InputError`.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from PIL import Image

from ..errors import InputError, ParameterError
from ..ranges import Range
from ..registry import register_dataset
from .bundled import check_reference_images, reference_images
from .common import DATA_RANGE, SEED_RANGE, WORKING_SIZE, quantise, random_stream, spatial_gaussian
from .sample import Sample

DEFAULT_IMAGES = ("camera", "ascent", "astronaut")
RELATIVE_TOLERANCE = 1e-3
MAX_BISECTIONS = 60
JPEG_QUALITIES = range(1, 101)

Render = Callable[[float], np.ndarray]
Search = Callable[[Callable[[float], float], float], float | None]


class Distortion(NamedTuple):
    """A distortion: its parameter's name, how to make its renderer, how to search the parameter."""

    parameter: str
    renderer: Callable[[np.ndarray, np.random.Generator], Render]
    search: Search


def bisection(initial_upper: float, max_upper: float) -> Search:
    """Search of a parameter in [0, ``max_upper``] whose error increases with it.

    The upper bracket doubles from ``initial_upper`` until its error reaches the target; the search
    gives ``None`` when even ``max_upper`` falls short. It stops within ``RELATIVE_TOLERANCE`` of
    the target, or returns the bracket end nearest the target once bisection is exhausted.
    """

    def search(error: Callable[[float], float], target: float) -> float | None:
        lower, upper = 0.0, initial_upper
        while error(upper) < target:
            if upper >= max_upper:
                return None
            upper = min(2 * upper, max_upper)
        for _ in range(MAX_BISECTIONS):
            middle = (lower + upper) / 2
            achieved = error(middle)
            if abs(achieved - target) <= RELATIVE_TOLERANCE * target:
                return middle
            lower, upper = (middle, upper) if achieved < target else (lower, middle)
        return min((lower, upper), key=lambda value: abs(error(value) - target))

    return search


def nearest_of(values: Sequence[int]) -> Search:
    """Search of the value whose error is nearest the target.

    The values are tried in order, the first kept on ties.
    """
    return lambda error, target: min(values, key=lambda value: abs(error(value) - target))


def salt_pepper(reference: np.ndarray, rng: np.random.Generator) -> Render:
    """Renderer of salt & pepper noise of a given density (nested pixel sets as it grows)."""
    draw = rng.uniform(size=reference.shape)
    return lambda density: np.where(
        draw < density / 2, 0.0, np.where(draw > 1 - density / 2, DATA_RANGE, reference)
    )


def gaussian_noise(reference: np.ndarray, rng: np.random.Generator) -> Render:
    """Renderer of additive Gaussian noise of a given standard deviation."""
    field = rng.standard_normal(reference.shape)
    return lambda sigma: quantise(reference + sigma * field)


def speckle(reference: np.ndarray, rng: np.random.Generator) -> Render:
    """Renderer of multiplicative uniform noise of a given standard deviation."""
    field = np.sqrt(12.0) * (rng.uniform(size=reference.shape) - 0.5)
    return lambda sigma: quantise(reference + reference * sigma * field)


def mean_shift(reference: np.ndarray, rng: np.random.Generator) -> Render:
    """Renderer of a dithered mean shift towards the side with more headroom."""
    direction = 1.0 if reference.mean() <= DATA_RANGE / 2 else -1.0
    dither = rng.uniform(size=reference.shape)
    return lambda shift: np.clip(np.floor(reference + direction * shift + dither), 0.0, DATA_RANGE)


def contrast_stretch(reference: np.ndarray, rng: np.random.Generator) -> Render:
    """Renderer of a linear contrast stretch about the mean."""
    mean = reference.mean()
    return lambda gain: quantise(mean + (1.0 + gain) * (reference - mean))


def gaussian_blur(reference: np.ndarray, rng: np.random.Generator) -> Render:
    """Renderer of a Gaussian blur of a given standard deviation."""
    return lambda sigma: quantise(spatial_gaussian(reference, sigma))


def jpeg(reference: np.ndarray, rng: np.random.Generator) -> Render:
    """Renderer of in-memory JPEG compression at a given integer quality."""
    pixels = Image.fromarray(reference.astype(np.uint8))

    def render(quality: float) -> np.ndarray:
        buffer = io.BytesIO()
        pixels.save(buffer, format="JPEG", quality=int(quality))
        buffer.seek(0)
        return np.asarray(Image.open(buffer), dtype=np.float64)

    return render


DISTORTIONS: dict[str, Distortion] = {
    "salt_pepper": Distortion("density", salt_pepper, bisection(1.0, 1.0)),
    "gaussian_noise": Distortion("sigma", gaussian_noise, bisection(16.0, 4096.0)),
    "speckle": Distortion("sigma", speckle, bisection(0.25, 256.0)),
    "mean_shift": Distortion("shift", mean_shift, bisection(16.0, DATA_RANGE)),
    "contrast_stretch": Distortion("gain", contrast_stretch, bisection(0.25, 256.0)),
    "gaussian_blur": Distortion("sigma", gaussian_blur, bisection(2.0, 1024.0)),
    "jpeg": Distortion("quality", jpeg, nearest_of(JPEG_QUALITIES)),
}
"""Name → distortion, in the thesis' order."""


def rmse(image: np.ndarray, reference: np.ndarray) -> float:
    """Root-mean-square difference over all pixels (and channels)."""
    return float(np.sqrt(np.mean((image - reference) ** 2)))


def tune(
    name: str, reference: np.ndarray, target: float, rng: np.random.Generator, image: str
) -> tuple[np.ndarray, float, float]:
    """Distorted image, parameter value, achieved RMSE of distortion ``name`` on ``reference``."""
    distortion = DISTORTIONS[name]
    render = distortion.renderer(reference, rng)
    value = distortion.search(lambda parameter: rmse(render(parameter), reference), target)
    if value is None:
        raise InputError(
            f"distortions: {name} cannot reach RMSE {target:g} on image {image!r} "
            f"within the range of its {distortion.parameter}"
        )
    distorted = render(value)
    return distorted, value, rmse(distorted, reference)


@register_dataset(
    "distortions",
    has_reference=True,
    modalities=(),
    citation="Z. Liu, PhD thesis, University of Ottawa, 2007, tables 5.2 and 5.3",
    # an RMSE above the grey-level range is no distortion of 8-bit values
    ranges={"size": WORKING_SIZE, "target_rmse": Range(0, DATA_RANGE, open_low=True), **SEED_RANGE},
    check=check_reference_images,
)
def distortions(
    *,
    images: tuple = (),
    folder: str = "",
    size: int = 256,
    colour: bool = False,
    target_rmse: float = 11.0,
    seed: int = 0,
):
    """Seven distortions of each reference image, all tuned to one RMSE (module docstring).

    Parameters
    ----------
    images : tuple of str
        Bundled image names or file stems in ``folder``. Empty: camera, ascent and astronaut; with
        a folder, all its images.
    folder : str
        Folder of user reference images (rescaled to 8-bit values).
    size : int
        Working size: shorter side resized to ``size`` and the centre square kept; 0 = native.
    colour : bool
        Keep colour references in RGB (distorted per channel; JPEG with Pillow's default chroma
        subsampling); the RMSE is then over all channels.
    target_rmse : float
        The RMSE (grey levels) every distortion is tuned to.
    seed : int
        Seed of the noise, salt & pepper and dither fields.

    Yields
    ------
    Sample
        Id ``"<image>"``, ``reference`` the undistorted image, no sources; ``meta["candidates"]``,
        ``meta["rmse"]``, ``meta["parameter"]`` (dicts keyed by distortion name) and
        ``meta["target_rmse"]``.
    """
    if not target_rmse > 0:
        raise ParameterError(f"distortions: target_rmse must be positive, not {target_rmse}")
    for image, reference in reference_images(images, folder, size, colour, DEFAULT_IMAGES):
        distorted, achieved, parameters = {}, {}, {}
        for name, distortion in DISTORTIONS.items():
            rng = random_stream(seed, image, name)
            distorted[name], value, achieved[name] = tune(name, reference, target_rmse, rng, image)
            parameters[name] = (distortion.parameter, value)
        yield Sample(
            id=image,
            sources=[],
            reference=reference,
            data_range=DATA_RANGE,
            meta={
                "candidates": distorted,
                "rmse": achieved,
                "parameter": parameters,
                "target_rmse": target_rmse,
                "image": image,
            },
        )
