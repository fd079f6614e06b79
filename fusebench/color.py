"""BT.601 luminance/chrominance, the colour policy of fusion (docs/conventions.md) and of scoring.

Scoring has two colour modes (:data:`COLOUR_MODES`, the ``colour`` option of
:func:`fusebench.score`): ``"luminance"`` scores the BT.601 luminance of colour images, and
``"per-channel"`` follows the MATLAB code of the VIFB and MEFB benchmarks (each channel of a colour
fused image scored on its own and the scores averaged; colour sources of a grey fused image reduced
with MATLAB's ``rgb2gray``).
"""

from __future__ import annotations

import numpy as np

from .errors import ParameterError

# how a metric without colour support scores colour images (fusebench.score's ``colour``)
COLOUR_MODES = ("luminance", "per-channel")

# Rows give Y, Cb, Cr from R, G, B. Chrominance is kept zero-centred (no offset), so the
# transform does not depend on the data range.
_RGB_TO_YCBCR = np.array(
    [
        [0.299, 0.587, 0.114],
        [-0.168736, -0.331264, 0.5],
        [0.5, -0.418688, -0.081312],
    ]
)
_YCBCR_TO_RGB = np.linalg.inv(_RGB_TO_YCBCR)

# MATLAB's rgb2gray takes its weights as the first row of the inverse of its NTSC YIQ-to-RGB
# matrix (ntsc2rgb), not the rounded 0.299/0.587/0.114; computed the same way so that scores of
# double data match MATLAB's to the last bits: [0.298936021293775, 0.587043074451121,
# 0.114020904255103].
MATLAB_GREY_WEIGHTS = np.linalg.inv(
    np.array(
        [
            [1.0, 0.956, 0.621],
            [1.0, -0.272, -0.647],
            [1.0, -1.106, 1.703],
        ]
    )
)[0]


def is_colour(image: np.ndarray) -> bool:
    """True for an (H, W, 3) image."""
    return image.ndim == 3


def luminance(image: np.ndarray) -> np.ndarray:
    """Y = 0.299 R + 0.587 G + 0.114 B of a colour image; a grey image is returned unchanged."""
    return image @ _RGB_TO_YCBCR[0] if is_colour(image) else image


def has_equal_channels(image: np.ndarray) -> bool:
    """True for an (H, W, 3) image whose three channels are exactly equal (grey stored as RGB)."""
    return (
        is_colour(image)
        and np.array_equal(image[..., 0], image[..., 1])
        and np.array_equal(image[..., 0], image[..., 2])
    )


def grey_luminance(image: np.ndarray) -> np.ndarray:
    """What the ``"luminance"`` colour mode scores: :func:`luminance`, but exact for grey-as-RGB.

    A colour image whose three channels are equal is returned as its first channel, so that it
    scores exactly as the grey image it is (0.299 v + 0.587 v + 0.114 v is not exactly v).
    """
    if has_equal_channels(image):
        return image[..., 0].copy()
    return luminance(image)


def matlab_grey(image: np.ndarray) -> np.ndarray:
    """MATLAB's ``rgb2gray`` of double data (unrounded); a grey image is returned unchanged.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, 3)

    Returns
    -------
    ndarray of float64, shape (H, W)
        ``R w0 + G w1 + B w2`` with :data:`MATLAB_GREY_WEIGHTS`.
    """
    if not is_colour(image):
        return image
    w = MATLAB_GREY_WEIGHTS
    return image[..., 0] * w[0] + image[..., 1] * w[1] + image[..., 2] * w[2]


def check_colour_mode(colour: str) -> str:
    """``colour`` if it is one of :data:`COLOUR_MODES`, else :class:`ParameterError` naming them."""
    if not isinstance(colour, str) or colour not in COLOUR_MODES:
        raise ParameterError(
            f"colour must be one of {', '.join(map(repr, COLOUR_MODES))}, not {colour!r}"
        )
    return colour


def rgb_to_ycbcr(image: np.ndarray) -> np.ndarray:
    """BT.601 YCbCr (zero-centred chroma) of an (H, W, 3) RGB image."""
    return image @ _RGB_TO_YCBCR.T


def ycbcr_to_rgb(image: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rgb_to_ycbcr`."""
    return image @ _YCBCR_TO_RGB.T


def with_chroma_of(fused_y: np.ndarray, sources: list[np.ndarray]) -> np.ndarray:
    """Give a fused luminance the chrominance of the colour sources.

    One colour source: its CbCr is restored. Several: their CbCr is averaged. No colour source:
    the luminance is returned as it is.
    """
    chroma = [rgb_to_ycbcr(s)[..., 1:] for s in sources if is_colour(s)]
    if not chroma:
        return fused_y
    return ycbcr_to_rgb(np.dstack([fused_y, np.mean(chroma, axis=0)]))
