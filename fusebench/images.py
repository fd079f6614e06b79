"""Reading, writing and checking images (docs/conventions.md).

Arrays are float64 in the file's native scale (0–255 for 8-bit, 0–65535 for 16-bit, 0–1 for float
files) and travel with their ``data_range``. PNG goes through pypng, which keeps 16-bit colour
(Pillow silently reduces it to 8 bits), except plain 8-bit grey or RGB files, which Pillow decodes
to the same values faster; BMP, JPEG and TIFF go through imageio.
"""

from __future__ import annotations

import io
import os
import stat
import tempfile
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .color import has_equal_channels
from .errors import ImageReadError, InputError, writing

SUPPORTED_SUFFIXES = (".png", ".bmp", ".jpg", ".jpeg", ".tif", ".tiff")
# the largest image read, in pixels: 10⁸ (e.g. 10 000 × 10 000) is 2.4 GB as float64 RGB; a
# larger header is refused before its pixels are decoded (FUSEBENCH_MAX_PIXELS overrides it)
DEFAULT_MAX_PIXELS = 100_000_000
INTEGER_RANGES = {255: np.uint8, 65535: np.uint16}
# what metrics see of a fused array: the image a file would hold, or the array as computed
OUTPUT_MODES = ("image", "raw")


def read_image(path: str | os.PathLike, *, keep_channels: bool = False) -> tuple[np.ndarray, float]:
    """Read a grey or RGB image file.

    Parameters
    ----------
    path : str or path-like
        PNG, BMP, JPEG or TIFF file, 8 or 16 bits per channel (or float TIFF in [0, 1]).
    keep_channels : bool
        Keep the file's channel count: an RGB file whose three channels are equal stays
        (H, W, 3), as MATLAB's ``imread`` reads it. Use it with ``score(...,
        colour="per-channel")``, which scores such a fused image channel by channel against
        colour sources, not as grey. Default False: such files are returned grey.

    Returns
    -------
    image : ndarray of float64, shape (H, W) or (H, W, 3)
        Values in the file's native scale. Colour files whose three channels are equal (infrared
        stored as RGB) are returned grey unless ``keep_channels``; an alpha channel is dropped.
    data_range : float
        255, 65535 or 1.0.

    Raises
    ------
    ImageReadError
        Missing, unreadable, truncated or unsupported file.
    """
    path = Path(path)
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise ImageReadError(
            f"{path}: unsupported image format {path.suffix!r} "
            f"(supported: {', '.join(SUPPORTED_SUFFIXES)})"
        )
    if not path.is_file():
        raise ImageReadError(f"{path}: no such file")
    try:
        kind = _format_of(path)
        _check_size(path, _header_size(path, kind))
        raw = _read_png(path) if kind == "png" else _read_other(path, kind)
    except ImageReadError:
        raise
    except Exception as exc:  # every decoder has its own exception types
        raise ImageReadError(f"{path}: cannot read image ({exc})") from None
    return _to_float(raw, path, keep_channels)


# leading bytes of each format: files are decoded by what they hold, as MATLAB's imread does
# (MEFB ships JPEG files named .png), not by their suffix
SIGNATURES = (
    (b"\x89PNG\r\n\x1a\n", "png"),
    (b"II*\x00", "tiff"),
    (b"MM\x00*", "tiff"),
    (b"\xff\xd8\xff", "jpeg"),
    (b"BM", "bmp"),
)
SUFFIX_FORMATS = {
    ".png": "png",
    ".tif": "tiff",
    ".tiff": "tiff",
    ".bmp": "bmp",
    ".jpg": "jpeg",
    ".jpeg": "jpeg",
}


def _format_of(path: Path) -> str:
    """The image format of a file by its first bytes (by its suffix when they say nothing)."""
    with open(path, "rb") as handle:
        head = handle.read(8)
    found = next((kind for signature, kind in SIGNATURES if head.startswith(signature)), None)
    return found or SUFFIX_FORMATS[path.suffix.lower()]


def max_pixels() -> int:
    """The largest image :func:`read_image` reads, in pixels (``FUSEBENCH_MAX_PIXELS`` or 10⁸)."""
    setting = os.environ.get("FUSEBENCH_MAX_PIXELS", "").strip()
    if not setting:
        return DEFAULT_MAX_PIXELS
    try:
        limit = int(setting)
    except ValueError:
        limit = 0
    if limit < 1:
        raise ImageReadError(
            f"FUSEBENCH_MAX_PIXELS must be a positive whole number of pixels, not {setting!r}"
        )
    return limit


def _header_size(path: Path, kind: str) -> tuple[int, int]:
    """(width, height) from the file's header, without decoding its pixels."""
    if kind == "png":
        import png

        reader = png.Reader(filename=str(path))
        reader.preamble()
        return reader.width, reader.height
    if kind == "tiff":
        import tifffile

        with tifffile.TiffFile(path) as tiff:
            page = tiff.pages[0]
            return int(page.imagewidth), int(page.imagelength)
    from PIL import Image

    with warnings.catch_warnings():  # Pillow's own bomb warning: the limit here is fusebench's
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        with Image.open(path) as image:  # opening reads the header only
            return image.size


def _check_size(path: Path, size: tuple[int, int]) -> None:
    width, height = size
    limit = max_pixels()
    if width * height > limit:
        raise ImageReadError(
            f"{path}: {width} x {height} pixels is more than fusebench reads ({limit:,} pixels; "
            "set FUSEBENCH_MAX_PIXELS to raise the limit)"
        )


def _read_png(path: Path) -> np.ndarray:
    import png

    reader = png.Reader(filename=str(path))
    reader.preamble()  # the chunks before the pixels
    plain = reader.bitdepth == 8 and reader.color_type in (0, 2)  # 8-bit grey or RGB
    if plain and reader.trns is None and reader.sbit is None:
        # pypng decodes row by row in Python (25 ms for 512 × 512); such a file holds nothing
        # pypng would convert, so Pillow's decoder gives the same values, 10× faster
        fast = _pillow_png(path)
        if fast is not None:
            return fast
    width, height, rows, info = png.Reader(filename=str(path)).asDirect()
    dtype = np.uint16 if info["bitdepth"] > 8 else np.uint8
    data = np.vstack([np.asarray(row, dtype=dtype) for row in rows])
    planes = info["planes"]
    if info["bitdepth"] not in (8, 16):  # 1/2/4-bit grey: scale to 8 bits
        data = (
            (data.astype(np.float64) * 255 / (2 ** info["bitdepth"] - 1)).round().astype(np.uint8)
        )
    return data.reshape(height, width, planes) if planes > 1 else data.reshape(height, width)


def _pillow_png(path: Path) -> np.ndarray | None:
    """An 8-bit grey or RGB PNG file by Pillow, its chunks' checksums verified; None if it fails.

    A file Pillow cannot read is left to pypng, whose errors are those fusebench reports.
    """
    from PIL import Image

    try:
        with warnings.catch_warnings():  # Pillow's own bomb limit: fusebench checked its own
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as image:
                image.verify()  # every chunk's CRC, as pypng checks them
            with Image.open(path) as image:
                if image.mode not in ("L", "RGB"):
                    return None
                return np.asarray(image)
    except Exception:  # noqa: BLE001 - any failure: pypng reads it, or says why not
        return None


def _read_other(path: Path, kind: str) -> np.ndarray:
    import imageio.v3 as iio

    # tifffile decodes LZW, Deflate, PackBits … (with imagecodecs); Pillow JPEG and BMP
    data = np.asarray(iio.imread(path, plugin="tifffile" if kind == "tiff" else "pillow"))
    if data.ndim == 3 and data.shape[0] in (1, 3, 4) and data.shape[-1] not in (1, 3, 4):
        raise ImageReadError(f"{path}: multi-page or planar images are not supported")
    return data


def _to_float(raw: np.ndarray, path: Path, keep_channels: bool = False) -> tuple[np.ndarray, float]:
    if raw.ndim == 3:
        if raw.shape[2] in (2, 4):  # drop alpha
            raw = raw[..., :-1]
        if raw.shape[2] == 1:
            raw = raw[..., 0]
        elif raw.shape[2] == 3 and not keep_channels and has_equal_channels(raw):  # grey as RGB
            raw = raw[..., 0]
    if raw.ndim not in (2, 3) or (raw.ndim == 3 and raw.shape[2] != 3):
        raise ImageReadError(f"{path}: unsupported image shape {raw.shape}")
    if raw.dtype == np.uint8 or raw.dtype == bool:
        return raw.astype(np.float64) * (255 if raw.dtype == bool else 1), 255.0
    if raw.dtype == np.uint16:
        return raw.astype(np.float64), 65535.0
    if raw.dtype in (np.float32, np.float64):
        image = raw.astype(np.float64)
        check_finite(image, str(path))
        if image.min() < 0 or image.max() > 1:
            raise ImageReadError(
                f"{path}: float image values must lie in [0, 1] "
                f"(found {image.min():g} … {image.max():g})"
            )
        return image, 1.0
    raise ImageReadError(f"{path}: unsupported pixel type {raw.dtype} (8/16-bit integer or float)")


def write_image(path: str | os.PathLike, image: np.ndarray, data_range: float = 255) -> Path:
    """Write an image losslessly at the bit depth implied by ``data_range``.

    Values are clipped to ``[0, data_range]`` and rounded for integer ranges (255 → 8-bit,
    65535 → 16-bit). ``data_range=1.0`` writes a float32 TIFF (use a ``.tif`` name). The file
    is written by :func:`write_bytes`: a failure leaves nothing half-written.

    Parameters
    ----------
    path : str or path-like
        Target; the suffix selects the format.
    image : ndarray, shape (H, W) or (H, W, 3)
    data_range : float
        255, 65535 or 1.0.

    Returns
    -------
    Path
        The written path.
    """
    path = Path(path)
    return write_bytes(path, encode_image(image, data_range, path.suffix, name=str(path)))


def encode_image(
    image: np.ndarray, data_range: float = 255, suffix: str = ".png", name: str = "image"
) -> bytes:
    """The bytes of the file :func:`write_image` would write for ``suffix`` (e.g. ``".png"``).

    ``name`` is used in error messages.
    """
    suffix = suffix.lower()
    image = np.asarray(image, dtype=np.float64)
    check_image(image, name)
    if data_range in INTEGER_RANGES:
        data = np.clip(np.round(image), 0, data_range).astype(INTEGER_RANGES[data_range])
    elif data_range == 1.0:
        if suffix not in (".tif", ".tiff"):
            raise InputError(f"{name}: float images (data_range=1.0) are written as .tif only")
        data = np.clip(image, 0, 1).astype(np.float32)
    else:
        raise InputError(f"{name}: data_range must be 255, 65535 or 1.0, not {data_range!r}")
    if suffix not in SUPPORTED_SUFFIXES:
        raise InputError(f"{name}: unsupported image format {suffix!r}")
    if data.dtype == np.uint16 and suffix in (".bmp", ".jpg", ".jpeg"):
        raise InputError(f"{name}: {suffix} cannot hold 16-bit images; use .png or .tif")
    buffer = io.BytesIO()
    _encode(buffer, data, suffix)
    return buffer.getvalue()


def write_bytes(path: str | os.PathLike, content: bytes) -> Path:
    """Write ``content`` to ``path`` whole or not at all; its folder is made when missing.

    A regular file is written to a temporary file beside it and renamed, so that neither a
    reader nor a failure ever sees half of it. A new file gets the mode the umask leaves of
    0666 (0644 under umask 022); a replaced one keeps its mode, and a symbolic link stays, its
    target replaced. A target that is neither a regular file nor a folder (``/dev/full``, a
    FIFO: see :func:`is_stream`) is written to as it is.

    Parameters
    ----------
    path : str or path-like
        The file.
    content : bytes
        All of it.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputError
        ``path`` cannot be written (permission, a folder or file in the way, no space): one
        line naming it; nothing is left behind.
    """
    path = Path(path)
    with writing(path):
        if is_stream(path):
            with open(path, "wb") as handle:
                handle.write(content)
            return path
        # replace a link's target, not the link (on a link, stat() describes the target)
        target = Path(os.path.realpath(path)) if path.is_symlink() else path
        mode = stat.S_IMODE(target.stat().st_mode) if target.is_file() else 0o666 & ~_umask()
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=target.suffix, dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(content)
            os.chmod(tmp, mode)  # mkstemp makes 0600
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    return path


def is_stream(path: str | os.PathLike) -> bool:
    """True when ``path`` exists and is neither a regular file nor a folder (a device, a FIFO)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:  # missing, or a path through a file: a regular file would be made there
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _umask() -> int:
    """The process' umask (read by setting it: 022 meanwhile, a safe value for other threads)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _encode(handle: io.BytesIO, data: np.ndarray, suffix: str) -> None:
    if suffix == ".png":
        import png

        height, width = data.shape[:2]
        planes = 1 if data.ndim == 2 else 3
        writer = png.Writer(width, height, greyscale=planes == 1, bitdepth=data.dtype.itemsize * 8)
        writer.write(handle, data.reshape(height, width * planes))
    elif suffix in (".tif", ".tiff"):
        import tifffile

        tifffile.imwrite(handle, data)
    else:
        import imageio.v3 as iio

        handle.write(iio.imwrite("<bytes>", data, plugin="pillow", extension=suffix))


def check_finite(image: np.ndarray, name: str) -> None:
    """Raise :class:`InputError` naming ``name`` if ``image`` holds NaN or Inf."""
    if not np.all(np.isfinite(image)):
        bad = int(np.size(image) - np.count_nonzero(np.isfinite(image)))
        raise InputError(f"{name}: contains {bad} NaN/Inf value(s)")


def check_image(image: np.ndarray, name: str) -> np.ndarray:
    """Validate one image array (numeric, (H, W) or (H, W, 3), finite) and return it as float64."""
    array = np.asarray(image)
    if array.dtype.kind not in "uifb":
        raise InputError(f"{name}: unsupported array dtype {array.dtype}")
    if array.ndim not in (2, 3) or (array.ndim == 3 and array.shape[2] != 3) or 0 in array.shape:
        raise InputError(f"{name}: expected an (H, W) or (H, W, 3) image, got shape {array.shape}")
    array = array.astype(np.float64, copy=False)
    check_finite(array, name)
    return array


def read_only(array: np.ndarray) -> np.ndarray:
    """``array`` if it is read-only, else a read-only view of it (no copy).

    What plugins are handed, so that one cannot change what the next one sees: writing into it
    raises ``ValueError: assignment destination is read-only``, and the caller's own array stays
    writeable.
    """
    if not array.flags.writeable:
        return array
    view = array.view()
    view.flags.writeable = False
    return view


def check_sources(
    sources: Sequence[np.ndarray],
    names: Sequence[str] | None = None,
    minimum: int = 2,
    check: Callable[[np.ndarray, str], np.ndarray] = check_image,
) -> list[np.ndarray]:
    """Validate a list of source images: at least ``minimum``, each valid, all of one H × W.

    ``check(image, name)`` validates one image: :func:`check_image`, or a feature cache's memo of
    it (:meth:`~fusebench.metrics.features.FeatureCache.checked_image`).
    """
    if isinstance(sources, np.ndarray):
        raise InputError("sources must be a list of images, not a single array")
    sources = list(sources)
    if len(sources) < minimum:
        raise InputError(f"need at least {minimum} source images, got {len(sources)}")
    names = list(names) if names is not None else [f"source {i + 1}" for i in range(len(sources))]
    checked = [check(s, n) for s, n in zip(sources, names)]
    shapes = {s.shape[:2] for s in checked}
    if len(shapes) > 1:
        listing = ", ".join(f"{n}: {s.shape[0]}×{s.shape[1]}" for s, n in zip(checked, names))
        raise InputError(f"sources differ in size ({listing}); register or crop them first")
    return checked


def is_integer_range(data_range: float) -> bool:
    """True for the integer image ranges (8- and 16-bit)."""
    return data_range in INTEGER_RANGES


def check_data_range(data_range: float) -> None:
    """Raise :class:`InputError` unless ``data_range`` is a positive finite number."""
    if not (np.isfinite(data_range) and data_range > 0):
        raise InputError(f"data_range must be positive, got {data_range!r}")


def check_output_mode(output: str) -> None:
    """Raise :class:`InputError` unless ``output`` is one of :data:`OUTPUT_MODES`."""
    if output not in OUTPUT_MODES:
        raise InputError(f"output must be 'image' or 'raw', not {output!r}")


def output_image(fused: np.ndarray, data_range: float, output: str = "image") -> np.ndarray:
    """What the metrics see of a raw fused array (docs/conventions.md, "Fused output").

    The one rule suites (``output`` of ``[suite]``), :func:`fusebench.fuse` and ``fusebench fuse``
    apply. ``output="image"`` clips to ``[0, data_range]`` and, for integer ranges, rounds: what
    a saved file holds. ``"raw"`` returns the array unchanged.

    Examples
    --------
    >>> output_image(np.array([-3.0, 7.4, 300.0]), 255).tolist()
    [0.0, 7.0, 255.0]
    >>> output_image(np.array([-0.5, 0.25]), 1.0).tolist()  # float data: clipped, not rounded
    [0.0, 0.25]
    """
    check_output_mode(output)
    if output == "raw":
        return fused
    clipped = np.clip(fused, 0, data_range)
    return np.round(clipped) if is_integer_range(data_range) else clipped
