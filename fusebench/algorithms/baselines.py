"""Single-scale baselines (docs/algorithms.md): average, pixel maximum, PCA weighting, a copy.

They give the floor any multiresolution method should beat, and ``select`` is a sanity check for
metrics (fusing by copying a source must score as that source).
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..registry import register_algorithm

# Relative gap under which the two largest covariance eigenvalues count as equal.
EIGENVALUE_TIE = 1e-12
MAX_SOURCES = 255  # the largest source index ``select`` takes (its call checks the count)


@register_algorithm("average", citation="pixel-wise mean, the basic fusion baseline")
def average(sources: list[np.ndarray]) -> np.ndarray:
    """Pixel-wise mean of the sources.

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float arrays of one shape.

    Returns
    -------
    ndarray
    """
    return np.mean(sources, axis=0)


@register_algorithm("maximum", citation="pixel-wise maximum (Rockinger's toolbox 'select maximum')")
def maximum(sources: list[np.ndarray]) -> np.ndarray:
    """Pixel-wise maximum of the sources (of the values, not of their magnitudes).

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float arrays of one shape.

    Returns
    -------
    ndarray
    """
    return np.max(sources, axis=0)


def pca_weights(sources: list[np.ndarray]) -> np.ndarray:
    """Weights of :func:`pca`: the principal eigenvector of the sources' covariance, summing to 1.

    The covariance is the N × N matrix of the sources taken as N variables over the pixels. An
    eigenvector's sign is arbitrary, so its components' magnitudes are used: for positively
    correlated sources (the usual case, where all components share a sign) this is exactly the
    classical v / Σv of Rockinger's ``fuse_pca``; for anti-correlated sources, where v / Σv would
    give negative weights or divide by zero, it keeps a convex combination. When no principal
    direction exists (all sources constant, or the two largest eigenvalues equal, e.g.
    uncorrelated sources of equal variance) the weights are equal.

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float arrays of one shape.

    Returns
    -------
    ndarray, shape (N,)
        Non-negative weights summing to 1.
    """
    covariance = np.cov(np.stack([s.ravel() for s in sources]))
    eigenvalues, eigenvectors = np.linalg.eigh(covariance)  # ascending eigenvalues
    largest, second = eigenvalues[-1], eigenvalues[-2]
    if largest <= 0 or largest - second <= EIGENVALUE_TIE * largest:
        return np.full(len(sources), 1 / len(sources))
    principal = np.abs(eigenvectors[:, -1])
    return principal / principal.sum()


@register_algorithm("pca", citation="principal-component weighting (Rockinger's toolbox fuse_pca)")
def pca(sources: list[np.ndarray]) -> np.ndarray:
    """Weighted sum of the sources with weights from their principal component.

    See :func:`pca_weights` for the sign convention and the degenerate cases.

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float arrays of one shape.

    Returns
    -------
    ndarray
    """
    return np.tensordot(pca_weights(sources), np.stack(sources), axes=1)


@register_algorithm(
    "select", citation="copy of one source, a sanity baseline", ranges={"index": (0, MAX_SOURCES)}
)
def select(sources: list[np.ndarray], index: int = 0) -> np.ndarray:
    """Copy of source ``index`` (0-based), a sanity baseline.

    Parameters
    ----------
    sources : list of ndarray
        Two or more 2-D float arrays of one shape.
    index : int
        Which source to return, 0 … N − 1.

    Returns
    -------
    ndarray
        A copy, so the fused image never aliases an input.
    """
    if (
        isinstance(index, bool)
        or not isinstance(index, (int, np.integer))
        or not 0 <= index < len(sources)
    ):
        raise ParameterError(
            f"select: index must be an integer from 0 to {len(sources) - 1} "
            f"(one of the {len(sources)} sources), got {index!r}"
        )
    return sources[index].copy()
