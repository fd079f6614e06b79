"""Image gradients and the Xydeas–Petrović edge-preservation metric ``qabf`` (docs/metrics.md).

Q^AB/F asks how much of each source's local edge strength g and orientation α survives in the
fused image. Per pixel and source X: a relative strength G^{XF} and an orientation agreement
A^{XF}, each through a sigmoid, Q^{XF} = Q_g(G) · Q_α(A); the sources' Q^{XF} are then pooled
with the sources' edge strengths as weights.

Gradients are per-image features. :func:`gradients` takes them from the harness' feature cache, so
a source's gradients are computed once per sample and reused by every fused image and by every
metric using the same *scheme*: ``qabf`` (default) and ``piella_qe`` (default) share the
``"mirror"`` Sobel gradients; ``piella_qe:liu2012`` uses :func:`prewitt_magnitude`.

The three ``qabf`` variants share one pipeline (:func:`edge_preservation`); a
:class:`QabfImplementation` holds what differs between them:

- ``default`` (docs/metrics.md): Sobel with mirror borders, s_x the correlation with
  [[−1,0,1],[−2,0,2],[−1,0,1]]; α = π/2 where s_x = 0; G = min/max of the
  strengths, 1 where equal; A = ||α_X − α_F| − π/2| / (π/2); Γ_g, κ_g, σ_g = 0.9994, −15, 0.5
  and Γ_α, κ_α, σ_α = 0.9879, −22, 0.8; weights g_X; Q = Σ_x Σ_X Q^{XF} w_X / Σ_x Σ_X w_X.
- ``hong2007`` (VIFB's ``metricsQabf.m``; the Python evaluators derived from it differ in the
  tie scale, see :func:`qabf_hong2007`): zero-padded
  'same' Sobel, s_x the correlation with [[1,0,−1],[2,0,−2],[1,0,−1]]; α = π/2 where s_x = 0;
  G = g_F where g_X = g_F (in VIFB's ×255 scale, see :func:`qabf_hong2007`); A = 1 − |α_X − α_F|
  / (π/2), not wrapped; default constants and pooling.
- ``liu2012`` (Liu's toolbox ``metricXydeas.m``): zero-padded Sobel, s_x as the default;
  s_x := 1e-5 where 0 before the arctangent; 1e-5 guards on g_X and g_F in the toolbox's order;
  wrapped A; Γ = 1, κ_g = −10, σ_g = 0.5, κ_α = −20, σ_α = 0.75; weights the guarded g_X; Q =
  mean over pixels of Σ_X Q^{XF} W_X / Σ_X W_X.

``cddfuse`` is ``hong2007`` with the tie scale 1, in float32 (gradient scheme ``"cddfuse"``) as
MMIF-CDDFuse's evaluator computes it; ``mefb`` is ``hong2007`` behind MEFB's colour wrapper.

s_y is the correlation with [[−1,−2,−1],[0,0,0],[1,2,1]] everywhere. The sign of s_x matters only
through the fixed α = π/2 of ``hong2007`` (its A does not wrap, so α → −α is not a symmetry there);
the default's and Liu's wrapped A are unchanged by it.

"Mirror" borders are read as the half-sample mirror that repeats the edge pixel (numpy and MATLAB
'symmetric', scipy 'reflect', scikit-image's Sobel default): a constant image has zero gradient
up to its border, and a border pixel's across-border derivative is the one-sided difference. The
whole-sample mirror would force that derivative to 0 on every border pixel.

Several sources. Every variant generalises by its weighting: the pooled sums run over all
sources (for ``liu2012`` the per-pixel Σ_X Q^{XF} W_X / Σ_X W_X). Liu's guarded fused strength
carries over from the first source to the next, as documented: the first source compares with the
unguarded g_F, every later one with g_F + 1e-5 where g_F = 0. Swapping the sources therefore
changes ``liu2012`` at pixels where g_F = 0 < g_X only, there by Q_g(1e-5/g_X) − Q_g(0) ≈
7e-7/g_X: below 1e-6 in all. N = 2 is exactly the MATLAB code; nothing here is two-source only.

Guards. Default: G = 1 where g_X = g_F (both zero included); α = π/2 where s_x = 0 (also where
s_y = 0: a flat neighbourhood is given the orientation the definition gives it). The global
weighted sum has no value when every source gradient is zero (constant sources; VIFB returns
NaN there): fusebench then weights every pixel and source equally, Q = mean of Q^{XF}, which is
the maximum Q_g(1) Q_α(1) for a constant fused image and about Q_g(0) ≈ 5.5e-4 times that where
the fused image has edges the sources lack. The same guard applies to ``hong2007``. ``liu2012``
needs none: its guarded weights are never zero.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..ranges import POSITIVE
from ..registry import register_metric
from .common import row_blocks
from .features import FeatureCache
from .mefb import MEFB_2021, mefb_score

HALF_PI = math.pi / 2
LIU_GUARD = 1e-5  # metricXydeas.m's "buffer*0.00001", added where a value is exactly 0
VIFB_INTENSITY_SCALE = 255.0
SOBEL_CENTRE_WEIGHT = 2.0
PREWITT_CENTRE_WEIGHT = 1.0

XYDEAS_2000 = (
    "C. S. Xydeas, V. Petrović, Objective image fusion performance measure, "
    "Electronics Letters 36(4), 308–309, 2000"
)
VIFB_2020 = (
    "X. Zhang, P. Ye, G. Xiao, VIFB: a visible and infrared image fusion benchmark, "
    "IEEE/CVF CVPR Workshops, 2020"
)
LIU_2012_TPAMI = (
    "Z. Liu, E. Blasch, Z. Xue, J. Zhao, R. Laganière, W. Wu, Objective assessment "
    "of multiresolution image fusion algorithms for context enhancement in night "
    "vision: a comparative study, IEEE Trans. Pattern Anal. Mach. Intell. 34(1), "
    "94–109, 2012"
)


# --- gradient features ---------------------------------------------------------------------------


@dataclass(frozen=True)
class GradientScheme:
    """How one implementation computes Sobel gradients and their orientation.

    Attributes
    ----------
    boundary : str
        ``numpy.pad`` mode: ``"symmetric"`` (mirror with the edge pixel repeated, MATLAB's
        'symmetric', scipy's 'reflect': a constant image has zero gradient up to its border) or
        ``"constant"`` (zero padding, as MATLAB's ``conv2``/``filter2`` 'same').
    x_sign : float
        +1: s_x is the correlation with [[−1,0,1],[−2,0,2],[−1,0,1]]; −1: with
        [[1,0,−1],[2,0,−2],[1,0,−1]] (VIFB's ``conv2`` with h3, which flips h3).
    zero_x_offset : float or None
        None: α = π/2 where s_x = 0. A number: s_x is replaced by it where s_x = 0 before
        α = atan(s_y/s_x), as Liu's toolbox does; the magnitude uses the unmodified s_x.
    precision : numpy floating type
        The type the image is converted to and the gradients computed in: float64, or float32
        for CDDFuse's evaluator (its float32 images; Q^AB/F terms computed from float32
        gradients stay in float32).
    """

    boundary: str
    x_sign: float
    zero_x_offset: float | None
    precision: type = np.float64


GRADIENT_SCHEMES = {
    "mirror": GradientScheme("symmetric", 1.0, None),
    "vifb": GradientScheme("constant", -1.0, None),
    "cddfuse": GradientScheme("constant", -1.0, None, np.float32),
    "liu2012": GradientScheme("constant", 1.0, LIU_GUARD),
}


@dataclass(frozen=True)
class Gradients:
    """Edge strength g = √(s_x² + s_y²) and orientation α ∈ [−π/2, π/2] of every pixel."""

    magnitude: np.ndarray
    orientation: np.ndarray


def sobel_gradients(image: np.ndarray, scheme: str = "mirror") -> Gradients:
    """3×3 Sobel gradient strength and orientation of an image.

    Parameters
    ----------
    image : ndarray, shape (H, W)
    scheme : {"mirror", "vifb", "cddfuse", "liu2012"}
        See :class:`GradientScheme` and :data:`GRADIENT_SCHEMES`.

    Returns
    -------
    Gradients
        In the scheme's precision. On integer-valued images s_x, s_y are exact integers, so the
        magnitude (√ of an exact integer, correctly rounded) is bit-identical to MATLAB's (to
        NumPy's in float32).
    """
    chosen = GRADIENT_SCHEMES[scheme]
    magnitude = np.empty(np.shape(image), dtype=chosen.precision)
    orientation = np.empty(np.shape(image), dtype=chosen.precision)
    for rows, padded in _padded_blocks(image, chosen.boundary, chosen.precision):
        s_x, s_y = _derivatives(padded, SOBEL_CENTRE_WEIGHT)
        if chosen.x_sign < 0:
            np.negative(s_x, out=s_x)
        magnitude[rows] = _magnitude(s_x, s_y)
        orientation[rows] = _orientation(s_x, s_y, chosen.zero_x_offset)
    return Gradients(magnitude, orientation)


def _padded_blocks(
    image: np.ndarray, boundary: str, precision: type = np.float64
) -> Iterator[tuple[slice, np.ndarray]]:
    """Blocks of rows of ``image``, each with the one-pixel border its 3×3 derivatives read.

    The blocks are those of :func:`.common.row_blocks`, taken from the image (as ``precision``)
    padded as ``numpy.pad`` mode ``boundary``: the per-pixel arithmetic then runs on blocks that
    stay in cache.
    """
    padded = np.pad(np.asarray(image, dtype=precision), 1, mode=boundary)
    for rows in row_blocks(np.shape(image)):
        yield rows, padded[rows.start : rows.stop + 2]


def _derivatives(padded: np.ndarray, centre_weight: float) -> tuple[np.ndarray, np.ndarray]:
    """3×3 Sobel (centre weight 2) or Prewitt (1) derivatives s_x, s_y of ``padded``'s inner pixels.

    ``padded`` is an image or a block of its rows with a one-pixel border (:func:`_padded_blocks`).

    s_x is the correlation with [[−1,0,1],[−c,0,c],[−1,0,1]] and s_y with its transpose, computed
    in separable form on slices of the padded image (about 4× faster than ``ndimage.sobel``).
    Exact on integer images, as MATLAB's 2-D filtering is.
    """
    across = padded[:, 2:] - padded[:, :-2]
    down = padded[2:] - padded[:-2]
    return (
        _smoothed(across[:-2], across[1:-1], across[2:], centre_weight),
        _smoothed(down[:, :-2], down[:, 1:-1], down[:, 2:], centre_weight),
    )


def _smoothed(
    before: np.ndarray, centre: np.ndarray, after: np.ndarray, centre_weight: float
) -> np.ndarray:
    """Before + c·centre + after, as a new array."""
    smoothed = centre_weight * centre
    smoothed += before
    smoothed += after
    return smoothed


def _magnitude(s_x: np.ndarray, s_y: np.ndarray) -> np.ndarray:
    """√(s_x² + s_y²)."""
    magnitude = s_x * s_x
    magnitude += s_y * s_y
    return np.sqrt(magnitude, out=magnitude)


def _orientation(s_x: np.ndarray, s_y: np.ndarray, zero_x_offset: float | None) -> np.ndarray:
    vertical = s_x == 0
    if zero_x_offset is not None:
        ratio = np.where(vertical, zero_x_offset, s_x)
        np.divide(s_y, ratio, out=ratio)
        return np.arctan(ratio, out=ratio)
    with np.errstate(divide="ignore", invalid="ignore"):  # where s_x = 0, replaced below
        ratio = np.divide(s_y, s_x)
    np.arctan(ratio, out=ratio)
    np.copyto(ratio, HALF_PI, where=vertical)
    return ratio


def gradients(features: FeatureCache, image: np.ndarray, scheme: str = "mirror") -> Gradients:
    """:func:`sobel_gradients` of ``image`` through the cache (feature ``"sobel_gradients"``)."""
    return features.get("sobel_gradients", sobel_gradients, image, scheme=scheme)


def prewitt_magnitude(image: np.ndarray) -> np.ndarray:
    """Prewitt gradient magnitude, zero padding: the edge images of Liu's ``metricPeilla.m``.

    Correlation with [[1,0,−1]] × 3 rows and with its transpose ('same', zero padding); the
    magnitude √(x² + y²) does not depend on the kernels' signs.
    """
    return _derivative_magnitude(image, "constant", PREWITT_CENTRE_WEIGHT)


def sobel_magnitude(image: np.ndarray, scheme: str = "mirror") -> np.ndarray:
    """The magnitude of :func:`sobel_gradients` alone (no orientation: about half the cost)."""
    return _derivative_magnitude(image, GRADIENT_SCHEMES[scheme].boundary, SOBEL_CENTRE_WEIGHT)


def _derivative_magnitude(image: np.ndarray, boundary: str, centre_weight: float) -> np.ndarray:
    magnitude = np.empty(np.shape(image))
    for rows, padded in _padded_blocks(image, boundary):
        magnitude[rows] = _magnitude(*_derivatives(padded, centre_weight))
    return magnitude


# --- the shared Q^AB/F pipeline ------------------------------------------------------------------


@dataclass(frozen=True)
class Sigmoid:
    """Γ / (1 + exp(κ (x − σ))): the perceptual mapping of a strength or orientation agreement."""

    gamma: float
    kappa: float
    sigma: float

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """The mapping of an array, as a new array."""
        mapped = x - self.sigma
        mapped *= self.kappa
        np.exp(mapped, out=mapped)
        mapped += 1.0
        return np.divide(self.gamma, mapped, out=mapped)


# (g_source, g_fused, source index) → (relative strength G, pooling weight)
StrengthRule = Callable[[np.ndarray, np.ndarray, int], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class QabfImplementation:
    """What one Q^AB/F implementation does differently; :func:`edge_preservation` does the rest.

    Attributes
    ----------
    scheme : str
        Gradient scheme (:data:`GRADIENT_SCHEMES`).
    strength : callable
        ``(g_source, g_fused, source_index) -> (G, weight)``.
    orientation : callable
        ``(α_source, α_fused) -> A``.
    strength_sigmoid, orientation_sigmoid : Sigmoid
        Q_g and Q_α.
    per_pixel_pooling : bool
        False: Σ_x Σ_X Q w / Σ_x Σ_X w. True: mean over pixels of Σ_X Q w / Σ_X w (Liu).
    strength_bound : float
        The largest G the strength rule can give (1 for a min/max ratio, ∞ otherwise).
    """

    scheme: str
    strength: StrengthRule
    orientation: Callable[[np.ndarray, np.ndarray], np.ndarray]
    strength_sigmoid: Sigmoid
    orientation_sigmoid: Sigmoid
    per_pixel_pooling: bool
    strength_bound: float

    def peak(self, strength: float = 1.0) -> float:
        """Q_g(G) · Q_α(1): with G = 1, the value of identical images (default and ``liu2012``)."""
        return float(
            self.strength_sigmoid(np.array([strength]))[0]
            * self.orientation_sigmoid(np.array([1.0]))[0]
        )

    def supremum(self) -> float:
        """Least upper bound of Q (A ≤ 1 in every variant; G up to :attr:`strength_bound`)."""
        return self.peak(self.strength_bound)


def edge_preservation(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    features: FeatureCache,
    implementation: QabfImplementation,
) -> float:
    """Q^{S_1…S_N/F} by one implementation.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
        Two or more.
    features : FeatureCache
        Supplies (and keeps) every image's gradients.
    implementation : QabfImplementation

    Returns
    -------
    float
    """
    fused_gradients = gradients(features, fused, implementation.scheme)
    source_gradients = [gradients(features, source, implementation.scheme) for source in sources]
    # Σ_x Σ_X Q^{XF} w_X, Σ_x Σ_X w_X and Σ_x Σ_X Q^{XF} (per-pixel pooling: Σ_x of the ratio),
    # summed a block of rows at a time so that the per-pixel temporaries stay in cache
    weighted = total_weight = total_quality = 0.0
    for rows in row_blocks(fused_gradients.magnitude.shape):
        terms = []  # (Q^{XF}, w_X) of every source
        for index, source in enumerate(source_gradients):
            strength, weight = implementation.strength(
                source.magnitude[rows], fused_gradients.magnitude[rows], index
            )
            quality = implementation.strength_sigmoid(strength)
            quality *= implementation.orientation_sigmoid(
                implementation.orientation(
                    source.orientation[rows], fused_gradients.orientation[rows]
                )
            )
            terms.append((quality, weight))
        if implementation.per_pixel_pooling:
            pooled = sum(quality * weight for quality, weight in terms)
            weighted += float(np.sum(pooled / sum(weight for _, weight in terms), dtype=np.float64))
            continue
        # sums in float64 whatever the terms' precision
        weighted += sum(
            float(np.sum(quality * weight, dtype=np.float64)) for quality, weight in terms
        )
        total_weight += sum(float(weight.sum(dtype=np.float64)) for _, weight in terms)
        total_quality += sum(float(quality.sum(dtype=np.float64)) for quality, _ in terms)
    pixels = fused_gradients.magnitude.size
    if implementation.per_pixel_pooling:
        return weighted / pixels
    if total_weight == 0:  # no source has an edge anywhere: weigh every pixel and source equally
        return total_quality / (pixels * len(sources))
    return weighted / total_weight


def _ratio_strength(
    g_source: np.ndarray, g_fused: np.ndarray, index: int
) -> tuple[np.ndarray, np.ndarray]:
    """G = min(g_X, g_F) / max(g_X, g_F), 1 where equal (both zero included); weight g_X."""
    larger = np.maximum(g_source, g_fused)
    ratio = np.divide(
        np.minimum(g_source, g_fused), larger, out=np.ones_like(larger), where=larger > 0
    )
    return ratio, g_source


def _vifb_strength(
    g_source: np.ndarray, g_fused: np.ndarray, index: int, intensity_scale: float
) -> tuple[np.ndarray, np.ndarray]:
    """VIFB's G: the ratio as the default, but g_F itself (in VIFB's scale) where g_X = g_F."""
    larger = np.maximum(g_source, g_fused)
    ratio = np.divide(
        np.minimum(g_source, g_fused), larger, out=np.zeros_like(larger), where=larger > 0
    )
    return np.where(g_source == g_fused, intensity_scale * g_fused, ratio), g_source


def _liu_guard(values: np.ndarray) -> np.ndarray:
    """``x + 1e-5·(x == 0)``: Liu's guard against division by a zero strength."""
    return np.where(values == 0, LIU_GUARD, values)


def _liu_strength(
    g_source: np.ndarray, g_fused: np.ndarray, index: int
) -> tuple[np.ndarray, np.ndarray]:
    """metricXydeas.m's G, guards in its order; the guarded g_F carries over to later sources."""
    fused = _liu_guard(g_fused)
    fused_seen = g_fused if index == 0 else fused
    stronger = g_source > fused_seen  # decided before the guards
    source = _liu_guard(g_source)
    return np.where(stronger, fused_seen / source, source / fused), source


def _wrapped_agreement(a_source: np.ndarray, a_fused: np.ndarray) -> np.ndarray:
    """A = ||α_X − α_F| − π/2| / (π/2): 1 for parallel edges (α and α ± π alike), 0 for normal."""
    agreement = np.abs(a_source - a_fused)
    agreement -= HALF_PI
    np.abs(agreement, out=agreement)
    agreement /= HALF_PI
    return agreement


def _unwrapped_agreement(a_source: np.ndarray, a_fused: np.ndarray) -> np.ndarray:
    """VIFB's A = 1 − |α_X − α_F| / (π/2), in [−1, 1]: α = ±π/2 − ε count as opposite."""
    agreement = np.abs(a_source - a_fused)
    agreement /= HALF_PI
    return np.subtract(1.0, agreement, out=agreement)


_XYDEAS_STRENGTH = Sigmoid(0.9994, -15.0, 0.5)
_XYDEAS_ORIENTATION = Sigmoid(0.9879, -22.0, 0.8)

DEFAULT_QABF = QabfImplementation(
    "mirror",
    _ratio_strength,
    _wrapped_agreement,
    _XYDEAS_STRENGTH,
    _XYDEAS_ORIENTATION,
    per_pixel_pooling=False,
    strength_bound=1.0,
)
LIU2012_QABF = QabfImplementation(
    "liu2012",
    _liu_strength,
    _wrapped_agreement,
    Sigmoid(1.0, -10.0, 0.5),
    Sigmoid(1.0, -20.0, 0.75),
    per_pixel_pooling=True,
    strength_bound=math.inf,
)


def hong2007_implementation(
    intensity_scale: float = VIFB_INTENSITY_SCALE, scheme: str = "vifb"
) -> QabfImplementation:
    """The ``hong2007`` implementation with VIFB's tie value G = ``intensity_scale`` · g_F.

    With ``scheme`` ``"cddfuse"``: the same gradients in float32.
    """
    return QabfImplementation(
        scheme,
        functools.partial(_vifb_strength, intensity_scale=intensity_scale),
        _unwrapped_agreement,
        _XYDEAS_STRENGTH,
        _XYDEAS_ORIENTATION,
        per_pixel_pooling=False,
        strength_bound=math.inf,
    )


@register_metric(
    "qabf",
    direction="higher",
    kind="blind",
    range=(0.0, DEFAULT_QABF.supremum()),
    citation=XYDEAS_2000,
)
def qabf(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Xydeas–Petrović Q^AB/F: edge strength and orientation preserved, weighted by source edges.

    docs/metrics.md: mirror-boundary 3×3 Sobel, α = atan(s_y/s_x) (π/2 where s_x = 0),
    G = min/max of the strengths (1 where equal), wrapped orientation agreement, Γ_g = 0.9994,
    κ_g = −15, σ_g = 0.5, Γ_α = 0.9879, κ_α = −22, σ_α = 0.8, weights g_X (L = 1), global
    weighted sum. See the module docstring for the guards and N sources.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    features : FeatureCache

    Returns
    -------
    float
        In (0, Q_g(1) Q_α(1) ≈ 0.9747]; the maximum exactly when the fused image and every
        source have the same gradients (e.g. all identical).
    """
    return edge_preservation(fused, sources, features, DEFAULT_QABF)


@register_metric(
    "qabf",
    variant="hong2007",
    range=(0.0, hong2007_implementation().supremum()),
    citation=f"{XYDEAS_2000}; {VIFB_2020}",
    ranges={"intensity_scale": POSITIVE},
    summary="VIFB's metricsQabf.m: zero-padded flipped Sobel, unwrapped orientation "
    "agreement, G = 255·g_F where the strengths tie",
)
def qabf_hong2007(
    fused: np.ndarray,
    sources: Sequence[np.ndarray],
    features: FeatureCache,
    intensity_scale: float = VIFB_INTENSITY_SCALE,
) -> float:
    """Q^AB/F as VIFB's ``metricsQabf.m`` (and, with ``intensity_scale=1``, its Python ports).

    Sobel by ``conv2(·, h, 'same')`` (zero padding; s_x = correlation with
    [[1,0,−1],[2,0,−2],[1,0,−1]], s_y with [[−1,−2,−1],[0,0,0],[1,2,1]]); α = π/2 where
    s_x = 0, else atan(s_y/s_x); G = g_F/g_X if g_X > g_F, **g_F** if g_X = g_F, else g_X/g_F;
    A = 1 − |α_X − α_F|/(π/2) without wrapping; default constants; global weighted sum
    Σ(Q^{AF} g_A + Q^{BF} g_B) / Σ(g_A + g_B).

    VIFB computes the gradients of ``255*im2double(double(X))``: ``im2double`` leaves an image
    that is already double unchanged, so the grey levels enter multiplied by 255. The tie value
    G = g_F is the only quantity that scale reaches (ratios and the normalised weights do not
    see it): with 8-bit images VIFB's tie is 255 g_F, i.e. Q_g ≈ Γ_g wherever g_X = g_F > 0.
    ``intensity_scale`` reproduces that (255, default); 1 gives the Python ports, which take the
    grey levels as they are (there Q_g(g_F) at a tie, 0.99885 for the smallest 8-bit gradient).
    The two differ by at most ~5.5e-4 times the weight share of tied pixels. Ports that
    correlate with h3 instead of convolving (a ``flip180`` before ``convolve2d``) flip the sign
    of s_x, which changes A wherever one orientation is the fixed π/2; fusebench follows VIFB.

    Guards: VIFB's value is NaN when every source gradient is zero; fusebench then takes the
    unweighted mean of Q^{XF} (module docstring).

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    features : FeatureCache
    intensity_scale : float
        Factor on the grey levels before the gradients, as seen by the tie rule.

    Returns
    -------
    float
        In (0, Γ_g Q_α(1)]. Identical 8-bit images reach that bound to double precision: every
        weighted pixel is a tie with G = 255 g_F ≥ 255, so Q_g = Γ_g. With ``intensity_scale=1``
        they score Q_g(g_F) < Γ_g per pixel instead.
    """
    if not (np.isfinite(intensity_scale) and intensity_scale > 0):
        raise ParameterError(
            f"qabf:hong2007: intensity_scale must be positive, got {intensity_scale!r}"
        )
    return edge_preservation(
        fused, sources, features, hong2007_implementation(float(intensity_scale))
    )


@register_metric(
    "qabf",
    variant="liu2012",
    range=(0.0, LIU2012_QABF.supremum()),
    citation=f"{XYDEAS_2000}; {LIU_2012_TPAMI}",
    summary="Liu's toolbox metricXydeas.m: 1e-5 guards, κ_g = −10, κ_α = −20, "
    "σ_α = 0.75, Γ = 1, mean over pixels of the per-pixel weighted Q",
)
def qabf_liu2012(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q^AB/F as Liu's fusion-metrics toolbox ``metricXydeas.m``.

    Sobel by ``filter2`` (correlation, zero padding): s_x with [[−1,0,1],[−2,0,2],[−1,0,1]],
    s_y with [[−1,−2,−1],[0,0,0],[1,2,1]]; g from the raw s_x, then s_x := 1e-5 where s_x = 0
    and α = atan(s_y/s_x). Per source X, in this order: b = [g_X > g_F]; g_X := g_X + 1e-5
    where 0; r1 = g_F/g_X; g_F := g_F + 1e-5 where 0 (kept for the next source); r2 = g_X/g_F;
    G = b r1 + (1 − b) r2; A = ||α_X − α_F| − π/2| · 2/π; Γ = 1, κ_g = −10, σ_g = 0.5,
    κ_α = −20, σ_α = 0.75; W_X = the guarded g_X; result = mean over pixels of
    Σ_X Q^{XF} W_X / Σ_X W_X (``mean2``, not the global weighted sum).

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    features : FeatureCache

    Returns
    -------
    float
        In (0, Q_α(1) ≈ 0.99331). Identical images give Q_g(1) Q_α(1) = (1 + e⁻⁵)⁻² ≈ 0.98666,
        the largest value reachable when G ≤ 1 (always for integer images; only the 1e-5 guard
        can push G above 1, where g_X = 0 < g_F < 1e-5).
    """
    return edge_preservation(fused, sources, features, LIU2012_QABF)


CDDFUSE_2023 = (
    "Z. Zhao, H. Bai, J. Zhang, Y. Zhang, S. Xu, Z. Lin, R. Timofte, L. Van Gool, "
    "CDDFuse: correlation-driven dual-branch feature decomposition for multi-modality "
    "image fusion, IEEE/CVF CVPR, 2023"
)

CDDFUSE_QABF = hong2007_implementation(1.0, scheme="cddfuse")


@register_metric(
    "qabf",
    variant="cddfuse",
    citation=f"{XYDEAS_2000}; {CDDFUSE_2023}",
    summary="MMIF-CDDFuse utils/Evaluator.py's Qabf: hong2007 with the grey levels "
    "unscaled (tie G = g_F, not 255 g_F), in float32 as the evaluator",
)
def qabf_cddfuse(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q^AB/F as MMIF-CDDFuse's ``Evaluator.Qabf``: :func:`qabf_hong2007`, ``intensity_scale=1``.

    Computed in float32 as the evaluator computes on its float32 images: gradients, strengths,
    orientations and each pixel's Q^{XF}; the sums in float64, where the evaluator sums in float32.
    The two agree to ~3e-8 on integer grey levels and to ~5e-5 on non-integer ones, where single
    precision decides the ties g_X = g_F and s_x = 0.

    Parameters
    ----------
    fused : ndarray, shape (H, W)
    sources : sequence of ndarray, shape (H, W)
    features : FeatureCache

    Returns
    -------
    float
    """
    return edge_preservation(fused, sources, features, CDDFUSE_QABF)


@register_metric(
    "qabf",
    variant="mefb",
    colour=True,
    citation=f"{XYDEAS_2000}; {MEFB_2021}",
    summary="MEFB's metricsQabf.m: VIFB's Qabf (hong2007) behind MEFB's colour "
    "wrapper "
    "(grey sources with a colour fused image: its first channel)",
)
def qabf_mefb(fused: np.ndarray, sources: Sequence[np.ndarray], features: FeatureCache) -> float:
    """Q^AB/F as MEFB's ``metricsQabf.m``: :func:`qabf_hong2007` behind MEFB's colour wrapper.

    The single-channel function of ``metricsQabf.m`` is VIFB's line for line; only the wrapper
    differs (:func:`.mefb.mefb_score`, colour reduced by the unrounded ``rgb2gray`` of
    ``double`` data). With colour sources and a colour fused image it is ``qabf:hong2007``
    scored with ``colour="per-channel"``.

    Parameters
    ----------
    fused : ndarray, shape (H, W) or (H, W, 3)
    sources : sequence of two ndarray, shape (H, W) or (H, W, 3)
    features : FeatureCache

    Returns
    -------
    float
    """
    return mefb_score(
        lambda channel, pair: qabf_hong2007(channel, pair, features), fused, sources, features
    )
