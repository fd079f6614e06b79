"""Haghighat's feature mutual information, Fast-FMI (``fmi``, ``fmi:mefb``).

Each source and the fused image are turned into a feature image (the pixels, gradient, Sobel
edges, DCT or wavelet coefficients); for every w × w window the two windows' values, normalised
into PDFs, give a joint PDF by the Fast-FMI estimate (:func:`_window_fmi`), whose normalised MI is
averaged over the windows and the sources. MEFB's ``metricsFMI.m`` is Haghighat's code with its
default, the edge feature, scored per channel.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import fft
from ..errors import ParameterError
from ..registry import register_metric
from .features import FeatureCache
from .mefb import MEFB_2021, mefb_score

HAGHIGHAT_2014 = (
    "M. Haghighat, M. A. Razian, Fast-FMI: non-reference image fusion metric, 8th "
    "IEEE Int. Conf. on Application of Information and Communication Technologies "
    "(AICT), 1–3, 2014; M. B. A. Haghighat, A. Aghagolzadeh, H. Seyedarabi, A "
    "non-reference image fusion metric based on mutual information of image "
    "features, Computers & Electrical Engineering 37(5), 744–756, 2011"
)

FMI_FEATURES = ("none", "gradient", "edge", "dct", "wavelet")
SOBEL_EDGE_SCALE = 4.0  # MATLAB edge's automatic threshold: cutoff = 4 · mean(g²)
EDGE_TIE_TOLERANCE = 100 * np.finfo(float).eps
_WINDOW_CHUNK = 4096


def matlab_sobel_edges(image: np.ndarray) -> np.ndarray:
    """MATLAB's ``edge(image)``: Sobel, automatic threshold, thinning.

    The default method of the Image Processing Toolbox's ``edge``.

    Gradients g_x, g_y are the correlations with [[−1,0,1],[−2,0,2],[−1,0,1]]/8 and its
    transpose, borders replicated; g² = g_x² + g_y² is compared with 4 · mean(g²). A pixel above
    it is an edge when it is a local maximum of g² across the dominant direction: along the row
    where |g_x| ≥ |g_y| − 100 ε (left neighbour ≤, right neighbour <), along the column where
    |g_y| ≥ |g_x| − 100 ε (upper ≤, lower <); missing neighbours at the border pass.

    Parameters
    ----------
    image : ndarray, shape (H, W)

    Returns
    -------
    ndarray of bool
        On integer-valued images every intermediate is exact (multiples of 1/64), so the map is
        MATLAB's bit for bit. (GNU Octave's ``edge`` thins differently.)
    """
    padded = np.pad(np.asarray(image, dtype=np.float64), 1, mode="edge")
    rows = padded[:-2] + 2 * padded[1:-1] + padded[2:]
    cols = padded[:, :-2] + 2 * padded[:, 1:-1] + padded[:, 2:]
    g_x = np.subtract(rows[:, 2:], rows[:, :-2]) / 8
    g_y = np.subtract(cols[2:], cols[:-2]) / 8
    strength = g_x * g_x + g_y * g_y
    cutoff = SOBEL_EDGE_SCALE * strength.sum() / strength.size
    np.abs(g_x, out=g_x)
    np.abs(g_y, out=g_y)
    # a local maximum across the dominant direction; one comparison of neighbours serves both
    # sides (left ≤ here ⇔ not here > left)
    along_row = g_x >= g_y - EDGE_TIE_TOLERANCE
    rising = strength[:, :-1] <= strength[:, 1:]
    along_row[:, 1:] &= rising
    along_row[:, :-1] &= ~rising
    along_column = g_y >= g_x - EDGE_TIE_TOLERANCE
    rising = strength[:-1] <= strength[1:]
    along_column[1:] &= rising
    along_column[:-1] &= ~rising
    along_row |= along_column
    along_row &= strength > cutoff
    return along_row


def _rescaled(image: np.ndarray) -> np.ndarray:
    """Min–max to [0, 1]; a constant image becomes ones (the FMI code's ``rerange``)."""
    low, high = image.min(), image.max()
    return np.ones_like(image) if high == low else (image - low) / (high - low)


def fmi_feature(image: np.ndarray, feature: str) -> np.ndarray:
    """The feature image Haghighat's Fast-FMI code compares (``feature`` of :func:`fmi`).

    ``"none"``: the pixels; ``"gradient"``: MATLAB's ``gradient(image)``, the horizontal
    derivative only (central differences, one-sided on the first and last column);
    ``"edge"``: :func:`matlab_sobel_edges` as 0/1; ``"dct"``: the orthonormal 2-D DCT-II of the
    whole image (``dct2``); ``"wavelet"``: one level of the discrete Meyer DWT, [cA cH; cV cD]
    rescaled to [0, 1] (PyWavelets' 62-tap ``dmey`` with symmetric extension; MATLAB's
    ``dwt2(…, 'dmey')`` uses a 102-tap filter, so this feature is not MATLAB's to the bit).
    """
    image = np.asarray(image, dtype=np.float64)
    if feature == "none":
        return image
    if feature == "gradient":
        return np.gradient(image, axis=1)
    if feature == "edge":
        return matlab_sobel_edges(image).astype(np.float64)
    if feature == "dct":
        return fft.dctn(image)
    if feature == "wavelet":
        import pywt

        approximation, (horizontal, vertical, diagonal) = pywt.dwt2(image, "dmey", mode="symmetric")
        return _rescaled(np.block([[approximation, horizontal], [vertical, diagonal]]))
    raise ParameterError(f"fmi: feature must be one of {', '.join(FMI_FEATURES)}")


def _feature_image(image: np.ndarray, kind: str) -> np.ndarray:
    return fmi_feature(image, kind)


def _window_rows(image: np.ndarray, size: int) -> np.ndarray:
    """Every ``size`` × ``size`` window inside the image, one row each, read column by column.

    As MATLAB's ``sub(:)``: the order fixes the windows' CDFs.
    """
    windows = np.lib.stride_tricks.sliding_window_view(image, (size, size))
    return windows.transpose(0, 1, 3, 2).reshape(-1, size * size)


def _window_pdfs(rows: np.ndarray) -> np.ndarray:
    """Each window min–max rescaled (constant → ones) and divided by its sum."""
    low = rows.min(axis=1, keepdims=True)
    span = rows.max(axis=1, keepdims=True) - low
    flat = span == 0
    scaled = np.where(flat, 1.0, (rows - low) / np.where(flat, 1.0, span))
    return scaled / scaled.sum(axis=1, keepdims=True)


def _window_fmi(source: np.ndarray, fused: np.ndarray) -> np.ndarray:
    """FMI of each pair of window PDFs (rows), by the Fast-FMI joint-PDF estimate.

    The joint PDF mixes the product of the marginals with the Fréchet bound of their CDFs:
    the upper bound min(F, A) when the PDFs' Pearson correlation c ≥ 0, the lower bound
    max(F + A − 1, 0) when c < 0, weighted by c over the bound's own correlation (0 if c = 0 or
    a PDF has zero spread). FMI = 2 MI / (H(A) + H(F)), 0 when MI = 0.

    Computed without forming the L × L joint table: the bound's cell masses are the lengths of
    the segments of [0, 1] cut by both CDFs' breakpoints (for the lower bound, by F and 1 − A),
    at most 2L − 1 cells, so the joint entropy is the product part's closed form,
    (1 − φ)(ΣA·H(F) + ΣF·H(A) − ΣF·ΣA·log2|1 − φ|), corrected on those cells; and the bound's
    Σ min(F_i, A_j) is Σ over segments of length × #(F > u) × #(A > u). This agrees with the
    cell-by-cell computation to rounding (≈1e-15); the discrete choices (c, the spreads, the
    entropies of the marginals) are computed exactly as the code does.
    """
    length = source.shape[1]
    rows = source.shape[0]
    positions = np.arange(1.0, length + 1)
    # MATLAB's order of summation: for two constant windows the centred PDFs are not exactly 0
    # (nine times fl(1/9) sums to 1 + 2⁻⁵²), and c = s/√(s·s) = 1 (not 0/0) makes their FMI 1
    centred_s = source - (_sequential_sum(source) / length)[:, None]
    centred_f = fused - (_sequential_sum(fused) / length)[:, None]
    covariance = _sequential_sum(centred_s * centred_f)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(
            covariance == 0,
            0.0,
            covariance
            / np.sqrt(
                _sequential_sum(centred_s * centred_s) * _sequential_sum(centred_f * centred_f)
            ),
        )
    spreads = [
        np.sqrt(np.maximum(pdf @ positions**2 - (pdf @ positions) ** 2, 0.0))
        for pdf in (source, fused)
    ]
    source_cdf = np.cumsum(source, axis=1)
    fused_cdf = np.cumsum(fused, axis=1)
    upper = c >= 0
    # the source's breakpoints in u: A_j (upper bound), 1 − A_j ascending (lower bound)
    breaks = np.where(
        upper[:, None], source_cdf[:, :-1], np.maximum(1.0 - source_cdf[:, -2::-1], 0.0)
    )
    # merge both CDFs' inner breakpoints, tagging each with its origin in the lowest bit of its
    # (non-negative, hence order-preserving) IEEE bit pattern shifted left by one
    keys = np.concatenate([fused_cdf[:, :-1], breaks], axis=1).view(np.int64) << 1
    keys[:, length - 1 :] |= 1
    keys.sort(axis=1)
    from_source = (keys & 1).astype(np.intp)
    merged = (keys >> 1).view(np.float64)
    cuts = np.empty((rows, 2 * length), dtype=np.float64)
    cuts[:, 0] = 0.0
    cuts[:, 1:-1] = merged
    cuts[:, -1] = 1.0
    segment = np.maximum(np.diff(cuts, axis=1), 0.0)
    counted = np.zeros((rows, 2 * length - 1), dtype=np.intp)
    np.cumsum(from_source, axis=1, out=counted[:, 1:])
    source_index = counted  # source breakpoints at or below each segment
    fused_index = np.arange(2 * length - 1) - counted
    source_index = np.where(upper[:, None], source_index, length - 1 - source_index)
    # Σ_ij bound_ij = ∫ #(F > u) · #(A > u) du (upper), ∫ #(F > u) · #(1 − A < u) du (lower)
    bound_sum = np.einsum(
        "ij,ij->i", segment, ((length - fused_index) * (length - source_index)).astype(np.float64)
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        bound_correlation = (bound_sum - fused_cdf.sum(axis=1) * source_cdf.sum(axis=1)) / (
            spreads[0] * spreads[1]
        )
        weight = np.where(
            (c == 0) | (spreads[0] == 0) | (spreads[1] == 0), 0.0, c / bound_correlation
        )
    rest = 1 - weight
    log_s = np.log2(np.where(source > 0, source, 1.0))
    log_f = np.log2(np.where(fused > 0, fused, 1.0))
    source_entropy = (-source * log_s).sum(axis=1)
    fused_entropy = (-fused * log_f).sum(axis=1)
    total_s, total_f = source.sum(axis=1), fused.sum(axis=1)
    log_rest = np.log2(np.where(rest == 0, 1.0, np.abs(rest)))
    product_entropy = rest * (
        total_s * fused_entropy + total_f * source_entropy - total_s * total_f * log_rest
    )
    offsets = (np.arange(rows) * length)[:, None]
    fused_index = fused_index + offsets
    source_index = source_index + offsets
    product = rest[:, None] * fused.ravel()[fused_index] * source.ravel()[source_index]
    product_terms = -product * (
        log_rest[:, None] + log_f.ravel()[fused_index] + log_s.ravel()[source_index]
    )
    cell = weight[:, None] * segment + product
    joint_entropy = product_entropy + (_entropy_terms(cell) - product_terms).sum(axis=1)
    information = source_entropy + fused_entropy - joint_entropy
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(information == 0, 0.0, 2 * information / (source_entropy + fused_entropy))


def _sequential_sum(rows: np.ndarray) -> np.ndarray:
    """Row sums added left to right, as MATLAB sums a short vector (numpy sums pairwise)."""
    total = rows[:, 0].copy()
    for column in range(1, rows.shape[1]):
        total += rows[:, column]
    return total


def _entropy_terms(p: np.ndarray) -> np.ndarray:
    """−p log2 |p|, 0 where p = 0 (the code's real(−p log2 p) for a negative estimate)."""
    magnitude = np.abs(p)
    return -p * np.log2(np.where(magnitude > 0, magnitude, 1.0))


LOOKUP_WINDOW = 3  # binary 3 × 3 windows have 2⁹ patterns: FMI by table look-up
# every window position costs O(w² log w): 9 × 9 takes ~8× the 3 × 3 default's time
MAX_FMI_WINDOW = 15


def check_window(params: Mapping[str, Any]) -> None:
    """Fast-FMI's window is centred: its size must be odd (checked before scoring)."""
    if params["window"] % 2 == 0:
        raise ParameterError(f"window must be odd, got {params['window']}")


@functools.cache
def _binary_window_table(window: int) -> np.ndarray:
    """FMI of every pair of binary window patterns, flattened.

    The entry of a pair is source code · 2^(w²) + fused code; equal patterns score 1 (the code's
    rule for equal windows).
    """
    length = window * window
    codes = np.arange(2**length)
    pdfs = _window_pdfs(((codes[:, None] >> np.arange(length)) & 1).astype(np.float64))
    source_codes, fused_codes = (code.ravel() for code in np.meshgrid(codes, codes, indexing="ij"))
    table = np.empty(codes.size * codes.size)
    for start in range(0, table.size, _WINDOW_CHUNK):
        part = slice(start, start + _WINDOW_CHUNK)
        table[part] = _window_fmi(pdfs[source_codes[part]], pdfs[fused_codes[part]])
    table[source_codes == fused_codes] = 1.0
    table.flags.writeable = False
    return table


def _pattern_codes(binary: np.ndarray, window: int) -> np.ndarray:
    """Each window's 0/1 values as bits, bit r + w·s for row r, column s (column-major)."""
    bits = binary.astype(np.intp)
    height, width = bits.shape[0] - window + 1, bits.shape[1] - window + 1
    # each column's w bits first, then w columns side by side: 2w shifts instead of w²
    columns = bits[:height].copy()
    for row in range(1, window):
        columns |= bits[row : row + height] << row
    codes = columns[:, :width].copy()
    for column in range(1, window):
        codes |= columns[:, column : column + width] << (window * column)
    return codes.ravel()


def _binary_fmi_map(
    source_features: Sequence[np.ndarray], fused_feature: np.ndarray, window: int
) -> np.ndarray:
    """:func:`_fmi_map` for 0/1 feature images (edges) through :func:`_binary_window_table`."""
    table = _binary_window_table(window)
    fused_codes = _pattern_codes(fused_feature, window)
    total = np.zeros(fused_codes.size)
    for feature in source_features:
        pair_codes = _pattern_codes(feature, window) << (window * window)
        pair_codes |= fused_codes
        total += table[pair_codes]
    return total / len(source_features)


def _is_binary(image: np.ndarray) -> bool:
    return bool(np.all((image == 0) | (image == 1)))


def _fmi_map(
    source_features: Sequence[np.ndarray], fused_feature: np.ndarray, window: int
) -> np.ndarray:
    """Per-window FMI averaged over the sources, for every window position (flattened)."""
    if window == LOOKUP_WINDOW and all(map(_is_binary, (*source_features, fused_feature))):
        return _binary_fmi_map(source_features, fused_feature, window)
    fused_rows = _window_rows(fused_feature, window)
    total = np.zeros(fused_rows.shape[0])
    for feature in source_features:
        source_rows = _window_rows(feature, window)
        for start in range(0, fused_rows.shape[0], _WINDOW_CHUNK):
            part = slice(start, start + _WINDOW_CHUNK)
            equal = np.all(source_rows[part] == fused_rows[part], axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                values = _window_fmi(
                    _window_pdfs(source_rows[part]), _window_pdfs(fused_rows[part])
                )
            total[part] += np.where(equal, 1.0, values)
    return total / len(source_features)


def _fmi(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    features: FeatureCache,
    feature: str,
    window: int,
) -> float:
    if feature not in FMI_FEATURES:
        raise ParameterError(f"fmi: feature must be one of {', '.join(FMI_FEATURES)}")
    if window < 1 or window % 2 == 0:
        raise ParameterError("fmi: window must be an odd positive size")
    source_features = [
        features.get("fmi_feature", _feature_image, source, kind=feature) for source in sources
    ]
    fused_feature = fmi_feature(fused, feature)
    return float(np.mean(_fmi_map(source_features, fused_feature, window)))


@register_metric(
    "fmi",
    kind="blind",
    direction="higher",
    range=(0.0, 1.0),
    citation=HAGHIGHAT_2014,
    choices={"feature": FMI_FEATURES},
    ranges={"window": (1, MAX_FMI_WINDOW)},
    check=check_window,
    summary="Haghighat's Fast-FMI: mean over w×w windows of the sources' mean "
    "normalised feature MI with the fused image (pixels by default)",
)
def fmi(
    fused: np.ndarray,
    sources: list[np.ndarray],
    features: FeatureCache,
    feature: str = "none",
    window: int = 3,
) -> float:
    """Haghighat's feature mutual information, Fast-FMI (sliding-window) form.

    Each image is mapped to a feature image (``feature``). In every ``window`` × ``window``
    window the source's and the fused image's feature values, rescaled to [0, 1] (a constant
    window to ones) and divided by their sum, are read as marginal PDFs a, f over the window's
    positions (column by column). Their joint PDF is Nelsen's estimate from the marginals:
    p = φ M + (1 − φ) f aᵀ, M the cell masses of the Fréchet upper bound min(F_i, A_j) of the
    CDFs when the Pearson correlation c of a and f is ≥ 0 (the lower bound max(F_i + A_j − 1, 0)
    when c < 0), φ = c / corr(bound). The window's FMI is 2 I(a, f) / (H(a) + H(f)) (1 where
    the two windows are equal); the metric is the mean over windows of the sources' mean FMI.

    Parameters
    ----------
    fused : ndarray
    sources : list of ndarray
        Two or more images of the fused image's shape.
    features : FeatureCache
        Keeps the sources' feature images.
    feature : {"none", "gradient", "edge", "dct", "wavelet"}
        The published choices (see :func:`fmi_feature`); "none" (raw pixels) is the default the
        authors' code documents.
    window : int
        Odd window size w; windows lie inside the image (no padding), so the map has
        (H − w + 1)(W − w + 1) entries.

    Returns
    -------
    float
        In [0, 1] up to the estimate's rounding; 1 when the fused image equals every source.

    References
    ----------
    .. [1] M. Haghighat, M. A. Razian, Fast-FMI: non-reference image fusion metric, IEEE AICT,
       2014.
    .. [2] M. B. A. Haghighat, A. Aghagolzadeh, H. Seyedarabi, A non-reference image fusion
       metric based on mutual information of image features, Computers & Electrical
       Engineering 37(5), 744–756, 2011.

    Examples
    --------
    >>> image = np.arange(30.0).reshape(5, 6) % 7
    >>> fmi(image, [image, image], FeatureCache())
    1.0
    """
    return _fmi(fused, sources, features, feature, window)


@register_metric(
    "fmi",
    variant="mefb",
    colour=True,
    citation=MEFB_2021,
    summary="MEFB's metricsFMI.m (the authors' code): MATLAB's Sobel edge map as "
    "the feature, w = 3; per channel (first channel for grey sources)",
)
def fmi_mefb(fused: np.ndarray, sources: list[np.ndarray], features: FeatureCache) -> float:
    """MEFB's ``metricsFMI.m``: Haghighat's code as called with its defaults, per channel.

    The code's default feature is ``"edge"`` (MATLAB's Sobel :func:`matlab_sobel_edges`) with
    w = 3, although its help text documents raw pixels. (Its window loop tests the second
    source for equality with the fused window as *rescaled* for the first source; with MATLAB's
    order of summation, see :func:`_window_fmi`, such windows still score 1 to within 1e-15, so
    nothing here reproduces it.) Colour as :func:`.mefb.mefb_score`.
    """
    return mefb_score(
        lambda plane, planes: _fmi(plane, planes, features, "edge", 3),
        fused,
        sources,
        features,
        grey=None,
    )
