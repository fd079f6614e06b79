"""Simoncelli steerable pyramid fusion through pyrtools (docs/algorithms.md, the thesis' transform).

Each source is decomposed into a residual high-pass band, ``levels`` levels of 4 oriented
band-pass bands (order 3) and a residual low-pass band. The band-pass and residual high-pass
bands are combined with the detail rule, the residual low-pass with the base rule, and the fused
pyramid is reconstructed.

Variants:

- ``spatial`` (default, the thesis'): ``pyrtools.SteerablePyramidSpace(order=3)``, i.e. the
  ``sp3`` filters, convolutions with pyrtools' default ``reflect1`` borders. The ``sp3`` filters are
  only approximately invertible: an unmodified pyramid (two identical sources) at ``levels=4``
  comes back at about 46–50 dB PSNR on 8-bit images (largest error 2–7 grey levels; a flat image
  within ±0.15 %). That is the method, not a defect; the tests hold it to ≥ 45 dB and < 6 grey
  levels on textured 8-bit images.
- ``frequency``: ``pyrtools.SteerablePyramidFreq(order=3)``, raised-cosine masks in the Fourier
  domain, circular borders; reconstruction is near-perfect (largest errors about 0.002 grey levels
  on 8-bit images).

Sizes: pyrtools needs sides of at least 17·2^(levels−1) for the spatial pyramid (``sp3``'s 17-tap
low-pass) and 2^(levels+2) for the frequency one, which moreover is exact only for even sides.
Each source is therefore mirrored (half-sample symmetric) by 2^(levels+1) pixels on every side,
which keeps the filters' border effects (and the frequency variant's circular wrap) mostly outside
the image, and further on the bottom and right up to those minima and to a multiple of 2^levels;
the result is cropped back. Any size accepted by :func:`check_levels` works, odd and non-square
included.
"""

from __future__ import annotations

import numpy as np
import pyrtools

from ..registry import register_algorithm
from .common import LEVELS_RANGE, check_levels
from .wavelets import RULE_CHOICES, fuse_bands

ORDER = 3  # 4 orientations, the sp3 filters
TRANSFORMS = ("spatial", "frequency")
BASE_BAND = "residual_lowpass"
SP3_LOWPASS_SIZE = max(
    pyrtools.pyramids.filters.parse_filter("sp3_filters", normalize=False)["lofilt"].shape
)


def pyramid_padding(
    shape: tuple[int, int], levels: int, transform: str
) -> tuple[int, tuple, tuple]:
    """Margin and ``np.pad`` widths (rows, columns) that give pyrtools a size it handles."""
    margin = 2 ** (levels + 1)
    minimum = SP3_LOWPASS_SIZE * 2 ** (levels - 1) if transform == "spatial" else 2 ** (levels + 2)
    step = 2**levels
    widths = []
    for side in shape:
        padded = (
            -(-max(side + 2 * margin, minimum) // step) * step
        )  # round up to a multiple of step
        widths.append((margin, padded - side - margin))
    return margin, widths[0], widths[1]


def steerable_pyramid(image: np.ndarray, levels: int, transform: str):
    """The pyrtools steerable pyramid of ``image``: ``levels`` levels, order 3, of ``transform``."""
    if transform == "spatial":
        return pyrtools.pyramids.SteerablePyramidSpace(image, height=levels, order=ORDER)
    return pyrtools.pyramids.SteerablePyramidFreq(image, height=levels, order=ORDER)


@register_algorithm(
    "steerable",
    choices={**RULE_CHOICES, "transform": TRANSFORMS},
    ranges=LEVELS_RANGE,
    variants={"spatial": {"transform": "spatial"}, "frequency": {"transform": "frequency"}},
    citation="E. P. Simoncelli, W. T. Freeman, The steerable pyramid: a flexible "
    "architecture for multi-scale derivative computation, ICIP 1995; "
    "Z. Liu et al., Image fusion by using steerable pyramid, Pattern "
    "Recognition Letters 22, 2001",
)
def steerable(
    sources: list[np.ndarray],
    levels: int = 4,
    rule: str = "max-abs",
    base_rule: str = "mean",
    transform: str = "spatial",
) -> np.ndarray:
    """Steerable pyramid fusion, 4 orientations (pyrtools, order 3).

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float arrays of one shape.
    levels : int
        Pyramid height (number of oriented band-pass levels).
    rule : str
        Detail rule for the oriented bands and the residual high-pass.
    base_rule : str
        Rule for the residual low-pass.
    transform : str
        ``"spatial"`` (``sp3`` convolution filters) or ``"frequency"``; set by the variant.

    Returns
    -------
    ndarray
        Fused image, same shape as the sources.
    """
    check_levels(sources[0].shape, levels, "steerable")
    margin, row_widths, column_widths = pyramid_padding(sources[0].shape, levels, transform)
    pyramids = [
        steerable_pyramid(
            np.pad(s, (row_widths, column_widths), mode="symmetric"), levels, transform
        )
        for s in sources
    ]
    fused_pyramid = pyramids[0]  # reconstructs whatever coefficients it holds
    fused_pyramid.pyr_coeffs = fuse_bands(
        [p.pyr_coeffs for p in pyramids], BASE_BAND, rule, base_rule
    )
    height, width = sources[0].shape
    return fused_pyramid.recon_pyr()[margin : margin + height, margin : margin + width]
