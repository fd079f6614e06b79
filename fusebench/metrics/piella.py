"""Piella & Heijmans' quality indices ``piella_q``, ``piella_qw``, ``piella_qe`` (docs/metrics.md).

Each sliding window w compares the fused image F with every source S_i by a similarity index
and weighs the sources by their local saliency s_i (the window variance)::

    q(w)  = Σ_i λ_i(w) sim(S_i, F | w),      λ_i = s_i / Σ_j s_j
    Q     = mean_w q(w)
    Q_W   = Σ_w c(w) q(w),                   c(w) = max_i s_i(w) / Σ_w′ max_i s_i(w′)
    Q_E   = Q_W(S, F) · Q_W(S′, F′)^α,       S′, F′ gradient-magnitude images, α = 1

Variants (pinned by the parameter ``implementation``):

``default`` (Piella & Heijmans 2003, as docs/metrics.md)
    sim = UIQI Q0 = 4 σ_xy μ_x μ_y / ((σ_x² + σ_y²)(μ_x² + μ_y²)) in 8×8 windows with uniform
    weights, stride 1, 'valid'; edge images: the mirror-boundary Sobel magnitude of
    :mod:`.gradient` (the very feature ``qabf`` uses, shared through the cache).
``liu2012`` (Liu's toolbox ``metricPeilla.m``, as GNU Octave runs it)
    sim = the ``ssim`` map (11×11 Gaussian σ = 1.5, 'valid', :func:`.structural.ssim_map`) of
    (F, S_i); s_i = the same windows' σ_i² = E[x²] − μ², round-off included
    (:func:`toolbox_saliency`); edge images: Prewitt magnitude with zero padding
    (:func:`.gradient.prewitt_magnitude`).

Several sources: λ_i = s_i / Σ_j s_j and c uses max_i s_i; for N = 2 these are the papers'
λ = s_A/(s_A + s_B), 1 − λ and max(s_A, s_B). Nothing here is two-source only.

Guards, in the order applied:

- Flat windows (all values equal). ``default``: variance and covariance exactly 0, flatness
  tested exactly (no change between neighbours inside the window, :func:`.windows.local_moments`
  with ``exact_flat``); round-off below 0 in nearly flat windows is clamped to 0. ``liu2012``:
  the toolbox's σ², which in a flat window is not 0 but the round-off of E[x²] − μ² in Octave's
  ``filter2`` (−2.3e-13 at level 40, 2.2e-11 at 200, exactly 0 at 9 of the 256 8-bit levels),
  reproduced exactly (:func:`toolbox_saliency`; so is Octave's round-off in nearly flat windows,
  where it is a large part of a tiny variance). Where every source is flat, λ is
  the ratio of those round-offs: −0.0105 for flat 40 beside flat 200, 24 for 120 beside 77, so
  q, and the index, can leave [−1, 1]; c there is the larger round-off.
- Zero saliency: where Σ_j s_j = 0, λ_i = 1/N (½ for two). ``liu2012`` does this as the
  toolbox does, adding 0.5 to every σ_i² there (only where the round-offs sum to exactly 0:
  both sources at levels of zero round-off, such as 0, or round-offs that cancel); the added
  0.5 also enters c (the toolbox takes max over the guarded variances).
- Q0's zero denominator (both windows flat, or both of zero mean): 1 if the windows are equal,
  else 0. SSIM needs no guard (C1, C2 > 0).
- Q_W with Σ_w max_i s_i = 0 (only when every source is constant; default only): c is uniform,
  Q_W = Q.

Where the public code differs (fusebench follows docs/metrics.md):

- ``metricPeilla.m``'s ``ssim_index`` fixes L = 255; here C1 = (0.01 L)², C2 = (0.03 L)² with
  L = ``data_range``, identical for 8-bit images.
- The toolbox's Q_E line is ``Qe = Q*Qw^alpha`` in a branch that never assigns ``Q`` (the
  published file stops with an undefined-variable error); circulating copies use ``Qw*Qw^alpha``
  (the edge Q_W squared) or ``Qw^alpha``. fusebench computes Piella's Q_W(S, F) · Q_W(S′, F′)
  with α = 1 in both variants.
- ``liu2012``'s flat windows follow GNU Octave 7.3 with reference BLAS, which adds ``filter2``'s
  products one by one in a fixed order without fused multiply-add. MATLAB's ``conv2`` may add
  in another order, and then gives other round-off and other values wherever all sources are
  flat at different levels (not checked: no MATLAB here). Against Octave: ≤ 3.5e-12 on
  tests/data/piella_flat_octave.json (ICCV_10, a saturated exposure pair, included), ≤ 3e-12
  relative on other natural images (the SSIM maps' own round-off).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..registry import first_line, register_metric
from .features import FeatureCache
from .gradient import LIU_2012_TPAMI, gradients, prewitt_magnitude
from .matlab import matlab_rgb2gray_uint8
from .mefb import MEFB_2021, mefb_score
from .structural import WindowStatistics, ssim_map
from .windows import (
    LocalMoments,
    Window,
    any_in_windows,
    cached_moments,
    flat_windows,
    local_covariance,
    local_moments,
    octave_flat_variance,
    octave_gaussian_window,
    octave_window_variance,
)

LIU_FLAT_SALIENCY = 0.5  # metricPeilla.m's "test*0.5"
# Windows whose E[x²] − μ² is below this share of E[x²] (six digits lost to cancellation) get
# Octave's own round-off in liu2012's saliency: fusebench's filter adds in another order.
NEAR_FLAT = 1e-6
# liu2012's λ of all-flat windows is a ratio of round-offs (up to 24 for 8-bit levels): unbounded
ROUND_OFF_RANGE = (-math.inf, math.inf)

PIELLA_2003 = (
    "G. Piella, H. Heijmans, A new quality metric for image fusion, Proc. IEEE Int. "
    "Conf. Image Processing (ICIP), vol. 3, 173–176, 2003"
)


# --- similarity indices --------------------------------------------------------------------------


def uiqi_map(
    first: LocalMoments,
    second: LocalMoments,
    covariance: np.ndarray | None = None,
    mean_squares: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Wang & Bovik's universal image quality index Q0 per window, with the zero guard.

    Q0 = 4 σ_xy μ_x μ_y / ((σ_x² + σ_y²)(μ_x² + μ_y²)); where the denominator is 0, 1 if the two
    windows are equal and 0 otherwise.

    ``covariance``, when given, is :func:`.windows.local_covariance` of the two (already
    computed by the caller); it is overwritten with the result. ``mean_squares`` are μ_x² and
    μ_y² when the caller has them (the same values).
    """
    # the formula's operations in its order, in place
    quality = local_covariance(first, second) if covariance is None else covariance
    quality *= 4.0
    quality *= first.mean
    quality *= second.mean
    if mean_squares is None:
        squares = first.mean * first.mean
        squares += second.mean * second.mean
    else:
        squares = np.add(*mean_squares)
    denominator = first.variance + second.variance
    denominator *= squares
    with np.errstate(divide="ignore", invalid="ignore"):
        quality /= denominator
    undefined = denominator == 0
    if undefined.any():
        size = first.window.size
        equal = ~any_in_windows(first.image != second.image, size, size)
        quality[undefined] = equal[undefined]
    return quality


def _uiqi_similarity(fused: LocalMoments, source: LocalMoments, data_range: float) -> np.ndarray:
    return uiqi_map(source, fused)


def _ssim_similarity(fused: LocalMoments, source: LocalMoments, data_range: float) -> np.ndarray:
    """``ssim_index(fuse, img)`` of metricPeilla.m: the fused image first."""
    return ssim_map(WindowStatistics.from_moments(fused, source), data_range)


def _sobel_magnitude(features: FeatureCache, image: np.ndarray) -> np.ndarray:
    return gradients(features, image, "mirror").magnitude


@dataclass(frozen=True)
class PiellaImplementation:
    """What one implementation of Piella's indices does differently.

    Attributes
    ----------
    window : Window
        The 8×8 box or the 11×11 Gaussian window ('valid').
    similarity : callable
        ``(fused moments, source moments, data_range) -> map``.
    flat_saliency : float
        Added to every source's saliency where all are zero (0: λ = 1/N there, c weight 0).
    edges : str
        Key of :data:`EDGE_MAPS`, the gradient-magnitude images of Q_E.
    octave_round_off : bool
        False: flat windows get exactly zero (co)variance (detected exactly). True: the moments
        are ``ssim_index.m``'s, round-off included, and the saliency of flat and nearly flat
        windows is the variance GNU Octave's ``filter2`` leaves there (:func:`toolbox_saliency`).
    """

    window: Window
    similarity: Callable[[LocalMoments, LocalMoments, float], np.ndarray]
    flat_saliency: float
    edges: str
    octave_round_off: bool = False


# edge-map name → (features, image) -> gradient-magnitude image
EDGE_MAPS: dict[str, Callable[[FeatureCache, np.ndarray], np.ndarray]] = {
    "sobel": _sobel_magnitude,
    "prewitt": lambda features, image: prewitt_magnitude(image),
}

IMPLEMENTATIONS = {
    "piella2003": PiellaImplementation(Window.box(8), _uiqi_similarity, 0.0, "sobel"),
    "liu2012": PiellaImplementation(
        Window.gaussian(), _ssim_similarity, LIU_FLAT_SALIENCY, "prewitt", octave_round_off=True
    ),
}


# --- the indices ---------------------------------------------------------------------------------


def _moments(
    features: FeatureCache, image: np.ndarray, implementation: PiellaImplementation, of_edges: bool
) -> LocalMoments:
    """The cached moments of an image or of its edge map (keyed by the image itself).

    Flat windows are detected exactly unless the implementation keeps Octave's round-off.
    """
    exact_flat = not implementation.octave_round_off
    if not of_edges:
        return cached_moments(features, image, implementation.window, exact_flat=exact_flat)
    edge_map = EDGE_MAPS[implementation.edges]
    return features.get(
        "edge_window_moments",
        lambda original, window, edges, exact_flat: local_moments(
            edge_map(features, original), window, exact_flat=exact_flat
        ),
        image,
        window=implementation.window,
        edges=implementation.edges,
        exact_flat=exact_flat,
    )


def toolbox_saliency(moments: LocalMoments) -> np.ndarray:
    """σ² as ``metricPeilla.m`` weighs it under GNU Octave, round-off included.

    ``ssim_index.m``'s E[x²] − μ². Where that subtraction cancels, its round-off moves λ, so
    there the value is Octave's own: in flat windows the round-off of
    :func:`.windows.octave_flat_variance` (it depends on the level only: computed once per
    level), in windows that lost more than :data:`NEAR_FLAT` of E[x²] to cancellation the
    additions of Octave's ``filter2`` (:func:`.windows.octave_window_variance`). Elsewhere
    fusebench's own variance is within ~1e-9 relative of Octave's.

    Parameters
    ----------
    moments : LocalMoments
        Gaussian 'valid' moments, round-off included (no exact flat detection).

    Returns
    -------
    ndarray
        A new map.
    """
    image, window = moments.image, octave_gaussian_window()
    variance = moments.variance.copy()
    flat = flat_windows(image, moments.window.size)
    if flat.any():
        corners = image[: flat.shape[0], : flat.shape[1]][flat]  # each flat window's value
        levels, which = np.unique(corners, return_inverse=True)
        variance[flat] = octave_flat_variance(levels, window)[which]
    near = moments.variance <= NEAR_FLAT * (moments.variance + moments.mean * moments.mean)
    near &= ~flat
    if near.any():
        rows, cols = np.nonzero(near)
        variance[near] = octave_window_variance(image, rows, cols, window)
    return variance


def _saliency(
    features: FeatureCache, source: np.ndarray, implementation: PiellaImplementation, of_edges: bool
) -> np.ndarray:
    """s_i of one source: its window variance (``liu2012``: :func:`toolbox_saliency`)."""
    moments = _moments(features, source, implementation, of_edges)
    return toolbox_saliency(moments) if implementation.octave_round_off else moments.variance


def saliency_weights(
    saliencies: Sequence[np.ndarray], flat_saliency: float
) -> tuple[list[np.ndarray], np.ndarray]:
    """λ_i = s_i / Σ_j s_j per window, and the Q_W weight max_i s_i (before normalisation).

    Parameters
    ----------
    saliencies : sequence of ndarray
        s_i per window, one map per source.
    flat_saliency : float
        Added to every s_i where Σ_j s_j = 0 (Liu's 0.5); λ_i = 1/N there in any case.

    Returns
    -------
    lambdas : list of ndarray
        One map per source.
    weight : ndarray
    """
    total = sum(saliencies)
    if flat_saliency:
        added = flat_saliency * (total == 0)
        saliencies = [saliency + added for saliency in saliencies]
        total = sum(saliencies)
    with np.errstate(divide="ignore", invalid="ignore"):
        lambdas = [saliency / total for saliency in saliencies]
    undefined = total == 0
    if undefined.any():
        for lam in lambdas:
            lam[undefined] = 1.0 / len(lambdas)
    return lambdas, np.maximum.reduce(saliencies)


def _source_weights(
    features: FeatureCache, sources: Sequence[np.ndarray], implementation: str, of_edges: bool
) -> tuple[list[np.ndarray], np.ndarray]:
    """:func:`saliency_weights` of the sources, cached per sample (``"piella_saliency"``)."""

    def compute(sources: tuple, implementation: str, of_edges: bool):
        chosen = IMPLEMENTATIONS[implementation]
        return saliency_weights(
            [_saliency(features, source, chosen, of_edges) for source in sources],
            chosen.flat_saliency,
        )

    return features.get(
        "piella_saliency", compute, tuple(sources), implementation=implementation, of_edges=of_edges
    )


def window_quality(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    data_range: float,
    features: FeatureCache,
    implementation: str,
    of_edges: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """q(w) = Σ_i λ_i sim(S_i, F | w) and the Q_W weight max_i s_i(w), per window.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    data_range : float
        L, for the SSIM constants.
    features : FeatureCache
        Keeps every image's window moments (and edge maps) and the sources' weights.
    implementation : {"piella2003", "liu2012"}
        Key of :data:`IMPLEMENTATIONS`.
    of_edges : bool
        Compare the images' gradient-magnitude maps instead of the images.
    """
    chosen = IMPLEMENTATIONS[implementation]
    fused_moments = _moments(features, fused, chosen, of_edges)
    lambdas, weight = _source_weights(features, sources, implementation, of_edges)
    quality = None
    for lam, source in zip(lambdas, sources):
        term = chosen.similarity(
            fused_moments, _moments(features, source, chosen, of_edges), data_range
        )
        term *= lam
        quality = term if quality is None else np.add(quality, term, out=quality)
    return quality, weight


def _weighted_mean(quality: np.ndarray, weight: np.ndarray) -> float:
    """Σ_w c(w) q(w) with c = weight / Σ weight; uniform c when every weight is 0."""
    total = weight.sum()
    if total == 0:  # every source constant: no window is more salient than another
        return float(quality.mean())
    return float(np.sum(weight * quality) / total)


def _indices(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    data_range: float,
    features: FeatureCache,
    implementation: str,
    of_edges: bool = False,
) -> tuple[float, float]:
    """Q and Q_W of the images (or of their edge maps), cached per fused image and sources.

    Cached as ``"piella_indices"``: ``piella_q``, ``piella_qw`` and ``piella_qe`` share one
    evaluation.
    """

    def compute(images: tuple, implementation: str, of_edges: bool, data_range: float):
        quality, weight = window_quality(
            images[0], images[1:], data_range, features, implementation, of_edges
        )
        return float(quality.mean()), _weighted_mean(quality, weight)

    return features.get(
        "piella_indices",
        compute,
        (fused, *sources),
        implementation=implementation,
        of_edges=of_edges,
        data_range=data_range,
    )


def _register_variants(name: str):
    """Register a Piella index as ``default`` (Piella 2003) and ``liu2012`` (Liu's toolbox)."""

    def decorator(func):
        register_metric(
            name,
            direction="higher",
            kind="blind",
            range=(-1.0, 1.0),
            citation=PIELLA_2003,
            pins={"implementation": "piella2003"},
        )(func)
        register_metric(
            name,
            variant="liu2012",
            citation=f"{PIELLA_2003}; {LIU_2012_TPAMI}",
            pins={"implementation": "liu2012"},
            range=ROUND_OFF_RANGE,
            summary=f"{first_line(func).rstrip('.')}, as Liu's toolbox metricPeilla.m computes it",
        )(func)
        return func

    return decorator


@_register_variants("piella_q")
def piella_q(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    data_range: float,
    features: FeatureCache,
    implementation: str = "piella2003",
) -> float:
    """Piella's fusion quality index Q: mean over windows of Σ_i λ_i sim(S_i, F).

    ``default``: UIQI in 8×8 windows; ``liu2012``: SSIM maps (11×11 Gaussian), i.e.
    metricPeilla.m with sw = 1. See the module docstring for λ, N sources and the guards.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
        At least 8×8 (``default``) or 11×11 (``liu2012``).
    data_range : float
        L (SSIM constants of ``liu2012``).
    features : FeatureCache
    implementation : {"piella2003", "liu2012"}
        Pinned by the variant.

    Returns
    -------
    float
        In [−1, 1] (``liu2012``: outside it where all sources are flat at levels whose round-off
        makes λ leave [0, 1]); 1 when the fused image equals every source.
    """
    mean_index, _ = _indices(fused, sources, data_range, features, implementation)
    return mean_index


@_register_variants("piella_qw")
def piella_qw(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    data_range: float,
    features: FeatureCache,
    implementation: str = "piella2003",
) -> float:
    """Piella's weighted fusion quality index Q_W: windows weighted by max_i s_i.

    ``default``: UIQI in 8×8 windows; ``liu2012``: metricPeilla.m with sw = 2 (the weight uses the
    guarded variances). See the module docstring.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    data_range : float
    features : FeatureCache
    implementation : {"piella2003", "liu2012"}
        Pinned by the variant.

    Returns
    -------
    float
        In [−1, 1] (``liu2012``: outside it where all sources are flat at levels whose round-off
        makes λ leave [0, 1]); 1 when the fused image equals every source.
    """
    _, weighted_index = _indices(fused, sources, data_range, features, implementation)
    return weighted_index


@_register_variants("piella_qe")
def piella_qe(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    data_range: float,
    features: FeatureCache,
    implementation: str = "piella2003",
) -> float:
    """Piella's edge-dependent fusion quality index Q_E = Q_W(S, F) · Q_W(S′, F′), α = 1.

    S′, F′: mirror-boundary Sobel magnitudes (``default``, the gradients ``qabf`` uses) or
    zero-padded Prewitt magnitudes (``liu2012``). On the toolbox's own Q_E line see the module
    docstring.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    data_range : float
    features : FeatureCache
        Shares the Sobel gradients with ``qabf``.
    implementation : {"piella2003", "liu2012"}
        Pinned by the variant.

    Returns
    -------
    float
        In [−1, 1] (``liu2012``: outside it where all sources are flat at levels whose round-off
        makes λ leave [0, 1]); 1 when the fused image equals every source.
    """
    _, of_images = _indices(fused, sources, data_range, features, implementation)
    _, of_edges = _indices(fused, sources, data_range, features, implementation, of_edges=True)
    return of_images * of_edges


MEFB_SSIM_RANGE = 255.0  # ssim_index's L, fixed in metricsQw.m


@register_metric(
    "piella_qw",
    variant="mefb",
    colour=True,
    range=ROUND_OFF_RANGE,
    citation=f"{PIELLA_2003}; {MEFB_2021}",
    summary="MEFB's metricsQw.m: liu2012's Q_W of the Prewitt edge images (its sw = 3 "
    "with Qe = Qw), L = 255, behind MEFB's colour wrapper (rounded rgb2gray)",
)
def piella_qw_mefb(
    fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache
) -> float:
    """MEFB's "Q_W" (``metricsQw.m``): the weighted index of the images' *edge maps*.

    ``metricsQw.m`` is ``metricPeilla.m`` with ``sw = 3`` and its Q_E line replaced by
    ``Qe = Qw^alpha`` (α = 1): the value is Q_W(S′, F′) of the zero-padded Prewitt magnitudes
    with the ``liu2012`` machinery (SSIM 11×11, L = 255, Octave's round-off in the saliency of
    flat and nearly flat windows, the 0.5 guard), not Q_W of the images. Colour as MEFB's wrapper
    (:func:`.mefb.mefb_score`, colour reduced by the rounded ``rgb2gray`` of 8-bit data).

    Parameters
    ----------
    fused : ndarray, shape (H, W) or (H, W, 3)
    sources : sequence of two ndarray, shape (H, W) or (H, W, 3)
    features : FeatureCache

    Returns
    -------
    float
        In [−1, 1] but where flat edge windows make λ leave [0, 1] (see the module docstring).
    """

    def single(channel: np.ndarray, pair: list[np.ndarray]) -> float:
        _, of_edges = _indices(channel, pair, MEFB_SSIM_RANGE, features, "liu2012", of_edges=True)
        return of_edges

    return mefb_score(single, fused, sources, features, grey=matlab_rgb2gray_uint8)
