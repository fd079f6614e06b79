"""Compact raster files of rendered figures: greyscale or palette PNG, and JPEG for photographs.

A figure rendered by Agg is 24-bit RGB, most of it a few flat colours and the anti-aliased edges
between them. Stored as RGB PNG it is several times larger than it needs to be, which matters
for the HTML report that embeds every figure. Grey renderings are stored as 8-bit grey, exactly;
colour ones with a palette of their most frequent colours, which for a plot holds every area
colour (:func:`png_bytes`). Grids of photographs (fused images) are JPEG (:func:`jpeg_bytes`).
"""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

PALETTE_COLOURS = 256  # the most an 8-bit PNG palette holds
JPEG_QUALITY = 90  # high enough that no block or ringing artefact passes for a fusion artefact


def png_bytes(image: Image.Image) -> bytes:
    """``image`` (RGB) as an 8-bit PNG: grey if every pixel is grey, else with a palette.

    The palette holds the :data:`PALETTE_COLOURS` most frequent colours; a rendering with more
    (anti-aliased text on coloured areas, colour bars) shows each of the rarer ones as its
    nearest palette colour. The file holds no timestamp, so it is reproducible.

    Examples
    --------
    >>> pixels = np.zeros((2, 3, 3), dtype=np.uint8)
    >>> pixels[0, 0] = (255, 0, 0)
    >>> with Image.open(io.BytesIO(png_bytes(Image.fromarray(pixels)))) as image:
    ...     image.mode, image.convert("RGB").getpixel((0, 0))
    ('P', (255, 0, 0))
    """
    pixels = np.asarray(image.convert("RGB"))
    if (pixels[..., 0] == pixels[..., 1]).all() and (pixels[..., 1] == pixels[..., 2]).all():
        return _encoded(Image.fromarray(pixels[..., 0]), "PNG")
    return _encoded(_palette_image(image.convert("RGB"), pixels), "PNG")


def jpeg_bytes(image: Image.Image, quality: int = JPEG_QUALITY) -> bytes:
    """``image`` (RGB) as a JPEG: one grey channel if every pixel is grey, no chroma subsampling.

    Full-resolution colour keeps the edges of coloured text and of small details sharp.
    """
    pixels = np.asarray(image.convert("RGB"))
    if (pixels[..., 0] == pixels[..., 1]).all() and (pixels[..., 1] == pixels[..., 2]).all():
        return _encoded(Image.fromarray(pixels[..., 0]), "JPEG", quality=quality)
    return _encoded(Image.fromarray(pixels), "JPEG", quality=quality, subsampling=0)


def _palette_image(image: Image.Image, pixels: np.ndarray) -> Image.Image:
    """A palette image of ``pixels``: the most frequent colours, the rest mapped to the nearest.

    Ties in frequency go to the smaller colour value, so the result is reproducible.
    """
    counted = image.getcolors(maxcolors=pixels.shape[0] * pixels.shape[1])
    assert counted is not None  # maxcolors is the number of pixels
    counts = np.array([count for count, _ in counted])
    colours = np.array([colour for _, colour in counted], dtype=np.uint8)
    keys = _packed(colours)
    order = np.lexsort((keys, -counts))
    kept = colours[order[:PALETTE_COLOURS]]
    difference = colours[:, None, :].astype(np.int32) - kept[None, :, :]
    distances = (difference**2).sum(axis=2)
    # colour (24-bit key) → palette index; a table lookup maps every pixel at once
    index_of = np.zeros(1 << 24, dtype=np.uint8)
    index_of[keys] = distances.argmin(axis=1)
    indexed = Image.fromarray(index_of[_packed(pixels)])
    indexed.putpalette(kept.ravel().tolist())  # an L image becomes P
    return indexed


def _packed(colours: np.ndarray) -> np.ndarray:
    """RGB triples (last axis, uint8) as 24-bit integer keys, R + 256 G + 65536 B."""
    padded = np.zeros((*colours.shape[:-1], 4), dtype=np.uint8)
    padded[..., :3] = colours
    return padded.view("<u4")[..., 0]  # four bytes read as one little-endian number


def _encoded(image: Image.Image, format: str, **options) -> bytes:
    buffer = io.BytesIO()
    image.save(buffer, format=format, **options)
    return buffer.getvalue()
