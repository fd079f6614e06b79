"""Reference images for the generators: those shipped with scikit-image and PyWavelets, or a folder.

Only images whose files ship inside the installed packages are offered, so nothing is ever
downloaded (scikit-image fetches its other images with pooch). ``camera`` is scikit-image's
(PyWavelets bundles the same picture); ``motorcycle`` is the left view of scikit-image's
``stereo_motorcycle``, whose disparity map drives the ``depth`` focus mask of
:mod:`fusebench.datasets.multifocus`.

Every reference is returned 8-bit valued (see :mod:`fusebench.datasets.common`): grey (BT.601
luminance of colour images, rounded) unless colour is asked for; user images of other bit depths
are rescaled to 0..255.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from ..color import luminance
from ..errors import ImageReadError, InputError, UnknownNameError
from ..images import SUPPORTED_SUFFIXES, read_image
from .common import DATA_RANGE, fit_to_size, quantise


def _skimage(name: str) -> Callable[[], np.ndarray]:
    def load() -> np.ndarray:
        import skimage.data

        return getattr(skimage.data, name)()

    return load


def _pywt(name: str) -> Callable[[], np.ndarray]:
    def load() -> np.ndarray:
        import pywt.data

        return getattr(pywt.data, name)()

    return load


def _motorcycle_left() -> np.ndarray:
    import skimage.data

    return skimage.data.stereo_motorcycle()[0]


BUNDLED_IMAGES: dict[str, Callable[[], np.ndarray]] = {
    **{
        name: _skimage(name)
        for name in (
            "astronaut",
            "brick",
            "camera",
            "cell",
            "checkerboard",
            "chelsea",
            "clock",
            "coffee",
            "coins",
            "grass",
            "gravel",
            "hubble_deep_field",
            "immunohistochemistry",
            "moon",
            "page",
            "retina",
            "rocket",
            "text",
        )
    },
    "motorcycle": _motorcycle_left,
    "ascent": _pywt("ascent"),
    "aero": _pywt("aero"),
}
"""Name → loader of every usable bundled 8-bit image (grey or RGB, uint8)."""


def _bundled_loader(name: str) -> Callable[[], np.ndarray]:
    try:
        return BUNDLED_IMAGES[name]
    except KeyError:
        raise UnknownNameError(
            f"unknown bundled image {name!r}; valid: {', '.join(sorted(BUNDLED_IMAGES))}"
        ) from None


@functools.cache
def bundled_image(name: str) -> np.ndarray:
    """The bundled image ``name`` as read-only uint8 (cached: suites reuse the same few images)."""
    image = np.asarray(_bundled_loader(name)())
    image.setflags(write=False)
    return image


@functools.cache
def motorcycle_disparity() -> np.ndarray:
    """Disparity (pixels) of the ``motorcycle`` left view, read-only float64.

    The map marks occluded/unmatched pixels (about 7 %) as infinite; they take the disparity of
    the nearest valid pixel, so every pixel has a depth.
    """
    import skimage.data

    disparity = np.asarray(skimage.data.stereo_motorcycle()[2], dtype=np.float64)
    invalid = ~np.isfinite(disparity)
    nearest = ndimage.distance_transform_edt(invalid, return_distances=False, return_indices=True)
    filled = disparity[tuple(nearest)]
    filled.setflags(write=False)
    return filled


def _folder_files(folder: str) -> dict[str, Path]:
    """Image files of ``folder`` by file stem, sorted by name."""
    directory = Path(folder).expanduser()
    if not directory.is_dir():
        raise ImageReadError(f"{directory}: no such folder")
    files: dict[str, Path] = {}
    for path in sorted(directory.iterdir()):
        if path.is_file() and path.suffix.lower() in SUPPORTED_SUFFIXES:
            if path.stem in files:
                raise InputError(
                    f"{directory}: {files[path.stem].name} and {path.name} share the "
                    f"name {path.stem!r}; rename one"
                )
            files[path.stem] = path
    if not files:
        raise ImageReadError(f"{directory}: no images ({', '.join(SUPPORTED_SUFFIXES)})")
    return files


def reference_images(
    images: Sequence[str], folder: str, size: int, colour: bool, default: Sequence[str]
) -> list[tuple[str, np.ndarray]]:
    """The named reference images at the working size, 8-bit valued.

    Parameters
    ----------
    images : sequence of str
        Names of bundled images, or file stems in ``folder``. Empty: ``default`` (bundled) or every
        image of ``folder``.
    folder : str
        A folder of user images; ``""`` uses the bundled images.
    size : int
        Working size (see :func:`~fusebench.datasets.common.fit_to_size`); 0 keeps the native size.
    colour : bool
        Keep colour images in RGB instead of converting them to luminance.
    default : sequence of str
        Bundled images used when ``images`` is empty and no folder is given.

    Returns
    -------
    list of (name, ndarray)
        Float64 images with integer values in 0..255.
    """
    names = tuple(str(name) for name in images)
    if folder:
        files = _named_files(names, folder)
        loaded = []
        for name in names or tuple(files):
            image, data_range = read_image(files[name])
            loaded.append((name, image * (DATA_RANGE / data_range)))
    else:
        loaded = [(name, bundled_image(name)) for name in names or tuple(default)]
    return [(name, _working_image(image, size, colour)) for name, image in loaded]


def _named_files(names: Sequence[str], folder: str) -> dict[str, Path]:
    """The image files of ``folder``, by stem, every name of ``names`` among them."""
    files = _folder_files(folder)
    unknown = [name for name in names if name not in files]
    if unknown:
        raise UnknownNameError(
            f"{folder}: no image named {', '.join(map(repr, unknown))}; valid: {', '.join(files)}"
        )
    return files


def check_reference_images(params: Mapping[str, Any]) -> None:
    """What :func:`reference_images` rejects, found without reading an image.

    A dataset's registered check: ``params["images"]`` must name bundled images, or with
    ``params["folder"]`` images of that folder, which must exist (it is listed, not read).

    Raises
    ------
    UnknownNameError, ImageReadError, InputError
        As :func:`reference_images` would.
    """
    names = tuple(str(name) for name in params["images"])
    folder = params.get("folder", "")
    if folder:
        _named_files(names, folder)
    else:
        for name in names:
            _bundled_loader(name)


def _working_image(image: np.ndarray, size: int, colour: bool) -> np.ndarray:
    fitted = fit_to_size(image, size)
    return quantise(fitted if colour else luminance(fitted))
