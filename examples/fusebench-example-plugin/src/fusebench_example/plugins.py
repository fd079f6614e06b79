"""One plugin of each kind, registered with fusebench's decorators.

Importing this module registers them; the entry points in pyproject.toml make fusebench import
it on demand, so users only ``pip install`` the package.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

import fusebench


@fusebench.register_algorithm("local_variance", citation="spatial-domain multi-focus selection")
def local_variance_fusion(sources, *, window=5):
    """Per pixel, the source with the largest local variance in a window × window neighbourhood.

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float images of one shape.
    window : int
        Side of the square neighbourhood (odd, ≥ 3).
    """
    if window < 3 or window % 2 == 0:
        raise fusebench.ParameterError(f"local_variance: window must be odd and >= 3, got {window}")
    stack = np.stack(sources)
    mean = np.stack([ndimage.uniform_filter(s, window, mode="mirror") for s in sources])
    mean_sq = np.stack([ndimage.uniform_filter(s * s, window, mode="mirror") for s in sources])
    choice = np.argmax(mean_sq - mean**2, axis=0)
    return np.take_along_axis(stack, choice[None], axis=0)[0]


@fusebench.register_metric(
    "spatial_frequency",
    direction="higher",
    kind="fused",
    range=(0, np.inf),
    citation="Eskicioglu & Fisher 1995",
)
def spatial_frequency(fused, *, data_range=255):
    """Spatial frequency √(RF² + CF²) of the fused image, in units of the data range.

    Parameters
    ----------
    fused : ndarray
        2-D fused image.
    data_range : float
        Scale of the image values; the result is divided by it so 8- and 16-bit agree.
    """
    row_frequency = np.mean(np.diff(fused, axis=1) ** 2)
    column_frequency = np.mean(np.diff(fused, axis=0) ** 2)
    return float(np.sqrt(row_frequency + column_frequency) / data_range)


@fusebench.register_dataset("squares", has_reference=True, modalities=("near", "far"))
def squares(*, count=2, size=64, seed=0):
    """Random bright squares on a dark background; each source blurs one half.

    Parameters
    ----------
    count : int
        Number of samples.
    size : int
        Side of each square image.
    seed : int
        Random seed.
    """
    rng = np.random.default_rng(seed)
    for index in range(count):
        reference = np.full((size, size), 40.0)
        for _ in range(4):
            top, left = rng.integers(0, size - size // 4, 2)
            reference[top : top + size // 4, left : left + size // 4] = 200.0
        blurred = np.round(ndimage.gaussian_filter(reference, 2))
        near, far = reference.copy(), reference.copy()
        near[:, size // 2 :] = blurred[:, size // 2 :]
        far[:, : size // 2] = blurred[:, : size // 2]
        yield fusebench.Sample(
            id=f"squares-{index}",
            sources=[near, far],
            reference=reference,
            data_range=255.0,
            source_names=("near", "far"),
        )
