"""Blind metrics mi_qu, qabf and Piella's Q, Q_W, Q_E (docs/metrics.md), with their variants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal
from skimage import data

import fusebench
from fusebench.errors import InputError, ParameterError
from fusebench.metrics.features import FeatureCache
from fusebench.metrics.gradient import (
    DEFAULT_QABF,
    LIU2012_QABF,
    hong2007_implementation,
    prewitt_magnitude,
    sobel_gradients,
)
from fusebench.metrics.information import entropy, histogram
from fusebench.metrics.piella import toolbox_saliency
from fusebench.metrics.windows import (
    GAUSSIAN_KERNEL,
    Window,
    any_in_windows,
    flat_windows,
    gaussian_filter,
    local_moments,
    octave_flat_variance,
    octave_gaussian_window,
)
from fusebench.registry import METRICS

QABF = ("qabf", "qabf:hong2007", "qabf:liu2012")
PIELLA = tuple(
    f"{name}{variant}"
    for name in ("piella_q", "piella_qw", "piella_qe")
    for variant in ("", ":liu2012")
)
BLIND = ("mi_qu", "mi_qu:nats", *QABF, *PIELLA)
HALF_PI = math.pi / 2


def score(metric, fused, sources, **kwargs):
    return fusebench.score(metric, fused, sources=sources, data_range=255, **kwargs)


@pytest.fixture(scope="module")
def multifocus():
    sample = fusebench.load_dataset("multifocus", mask="halves", images=("camera",), size=128)[0]
    return sample.sources, sample.reference


@pytest.fixture(scope="module")
def camera_pair():
    """A textured 8-bit pair and a fusion of it (96 × 112 crops of two scikit-image photos)."""
    first = data.camera()[200:296, 180:292].astype(np.float64)
    second = np.round(255 * data.moon()[150:246, 200:312] / data.moon().max())
    return first, second, np.round(0.6 * first + 0.4 * second)


def sigmoid(x, gamma, kappa, sigma):
    return gamma / (1 + math.exp(kappa * (x - sigma)))


# --- gradients by hand ---------------------------------------------------------------------------

# A vertical step, 3 × 3: columns 0, 0, 10.
STEP = np.array([[0.0, 0.0, 10.0]] * 3)


def test_mirror_sobel_by_hand():
    # Mirrored borders repeat the edge pixel: column −1 = column 0, column 3 = column 2, so the
    # step is seen by columns 1 and 2 only: s_x = (1 + 2 + 1)(10 − 0) = 40, s_y = 0 (equal rows).
    gradients = sobel_gradients(STEP, "mirror")
    np.testing.assert_array_equal(gradients.magnitude, [[0, 40, 40]] * 3)
    # α = atan(0/40) = 0 on the edge; π/2 where s_x = 0 (the flat column, also s_y = 0).
    np.testing.assert_array_equal(gradients.orientation, [[HALF_PI, 0, 0]] * 3)


def test_zero_padded_sobel_by_hand():
    # VIFB: s_x = correlation with [[1,0,−1],[2,0,−2],[1,0,−1]], zero padding. At the top middle
    # pixel (0, 1) the row above is zero: s_x = 2(0 − 10) + 1(0 − 10) = −30, and
    # s_y = Σ_c (1, 2, 1)_c (x[1, c] − 0) = 10; at (1, 2) the zero column beyond the border
    # gives s_x = (1 + 2 + 1)(0 − 0) = 0 → α = π/2, g = |s_y| = 0.
    vifb = sobel_gradients(STEP, "vifb")
    assert vifb.magnitude[0, 1] == math.sqrt(30**2 + 10**2)
    assert vifb.orientation[0, 1] == pytest.approx(math.atan(10 / -30), abs=1e-15)
    assert vifb.magnitude[1, 2] == 0 and vifb.orientation[1, 2] == HALF_PI
    # Liu: the same magnitudes (s_x of the opposite sign), and s_x := 1e-5 where 0 before atan.
    # At (0, 2): s_x = 0 (zero column beyond, zero column 1), s_y = Σ_c (1, 2, 1)_c x[1, c] over
    # columns 1, 2, 3 = 0 + 2·10 + 0 = 20 → α = atan(20/1e-5).
    liu = sobel_gradients(STEP, "liu2012")
    np.testing.assert_array_equal(liu.magnitude, vifb.magnitude)
    assert liu.orientation[0, 1] == pytest.approx(math.atan(10 / 30), abs=1e-15)
    assert liu.orientation[0, 2] == pytest.approx(math.atan(20 / 1e-5), abs=1e-15)
    assert liu.orientation[1, 2] == 0.0  # atan(0 / 1e-5)


def test_sobel_and_prewitt_match_2d_correlation(camera_pair):
    image = camera_pair[0]
    sobel_x = np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]])
    padded = np.pad(image, 1, mode="symmetric")
    s_x = signal.correlate2d(padded, sobel_x, mode="valid")
    s_y = signal.correlate2d(padded, sobel_x.T, mode="valid")
    np.testing.assert_array_equal(sobel_gradients(image).magnitude, np.sqrt(s_x**2 + s_y**2))
    prewitt_x = np.array([[1, 0, -1]] * 3)
    p_x = signal.correlate2d(image, prewitt_x, mode="same")  # zero padding, as filter2
    p_y = signal.correlate2d(image, prewitt_x.T, mode="same")
    np.testing.assert_array_equal(prewitt_magnitude(image), np.sqrt(p_x**2 + p_y**2))


def test_qabf_of_halved_contrast_by_hand():
    # F = A/2: g_F = g_A/2 and the orientation is unchanged wherever A has an edge, so every
    # weighted pixel has G = 0.5, A = 1: Q = Q_g(0.5) Q_α(1); pixels without an edge weigh 0.
    rng = np.random.default_rng(1)
    source = rng.integers(0, 128, (12, 13)) * 2.0
    fused = source / 2
    xydeas = sigmoid(0.5, 0.9994, -15, 0.5) * sigmoid(1.0, 0.9879, -22, 0.8)
    assert score("qabf", fused, [source, source]) == pytest.approx(xydeas, rel=1e-14)
    assert score("qabf:hong2007", fused, [source, source]) == pytest.approx(xydeas, rel=1e-14)
    # Liu: Q_g(0.5) Q_α(1) on edge pixels, and the zero-gradient pixels (weight 1e-5, G = 1 after
    # the guards, α = atan(0/1e-5) = 0 on both) count fully in the per-pixel mean.
    edges = sobel_gradients(source, "liu2012").magnitude > 0
    liu_edge = sigmoid(0.5, 1, -10, 0.5) * sigmoid(1.0, 1, -20, 0.75)
    liu_flat = sigmoid(1.0, 1, -10, 0.5) * sigmoid(1.0, 1, -20, 0.75)
    expected = np.where(edges, liu_edge, liu_flat).mean()
    assert score("qabf:liu2012", fused, [source, source]) == pytest.approx(expected, rel=1e-12)


def test_orientation_agreement_wraps_except_in_hong2007():
    # A: a horizontal step, s_x = 0 → α_A = π/2 by the rule. F: the same step on a gentle column
    # ramp, so s_x ≠ 0 and α_F = atan(s_y/s_x) lies just below +π/2 for the default's s_x sign
    # and just above −π/2 for VIFB's: the default's wrapped A calls the edges parallel either
    # way; VIFB's unwrapped 1 − |α_A − α_F|/(π/2) calls them almost opposite. (Liu's variant
    # wraps too, but its per-pixel mean also counts the ramp's edges where A has none.)
    source = np.zeros((9, 9))
    source[5:] = 90.0
    fused = source + np.arange(9.0)
    inside = (slice(4, 6), slice(1, 8))  # the rows that see the step, away from the borders
    vifb_f = sobel_gradients(fused, "vifb").orientation[inside]
    assert np.all(vifb_f < -HALF_PI + 0.03)
    assert np.all(sobel_gradients(source, "vifb").orientation[inside] == HALF_PI)
    default = score("qabf", fused, [source, source])
    assert default > 0.9
    # (VIFB's zero-padded borders add agreeing edges, so its value does not fall to ~0)
    assert score("qabf:hong2007", fused, [source, source]) < default - 0.3


# --- Q0 and the saliency weights by hand ---------------------------------------------------------

RAMP = np.arange(64.0).reshape(8, 8)  # one 8×8 window: μ = 31.5, biased σ² = (64² − 1)/12


def q0(mean_x, var_x, mean_y, var_y, cov):
    return 4 * cov * mean_x * mean_y / ((var_x + var_y) * (mean_x**2 + mean_y**2))


def test_piella_q_of_one_window_by_hand():
    var = (64**2 - 1) / 12  # 341.25
    fused = 2 * RAMP + 3  # μ = 66, σ² = 4 var, σ_xy = 2 var with the ramp
    expected = q0(31.5, var, 66.0, 4 * var, 2 * var)
    # = 4 · 2v · μ_x μ_y / (5v (μ_x² + μ_y²)) = 1.6 · 2079 / 5348.25
    assert expected == pytest.approx(1.6 * 2079 / 5348.25, rel=1e-15)
    for metric in ("piella_q", "piella_qw"):
        assert score(metric, fused, [RAMP, RAMP]) == pytest.approx(expected, rel=1e-14)
    # A second source 3·ramp: σ² = 9 var, so λ = 1/10 for the ramp and 9/10 for it.
    triple = 3 * RAMP
    expected_pair = 0.1 * expected + 0.9 * q0(94.5, 9 * var, 66.0, 4 * var, 6 * var)
    assert score("piella_q", fused, [RAMP, triple]) == pytest.approx(expected_pair, rel=1e-14)


def test_piella_qw_weights_windows_by_the_larger_saliency():
    # 8 × 9: two windows, columns 0–7 and 1–8. A is 0 except column 8 = 64; B = the column
    # index; F = B / 2.
    a = np.zeros((8, 9))
    a[:, 8] = 64.0
    b = np.tile(np.arange(9.0), (8, 1))
    fused = b / 2
    # y = x/2 gives Q0 = σ²μ² / ((5/4)σ² · (5/4)μ²) = 16/25 in any window.
    half = 16 / 25
    # Window 0: A all zero (s_A = 0, Q0(A, F) = 0 since μ_A = 0), s_B = (8² − 1)/12 = 5.25.
    q_window0 = half
    # Window 1: A has μ = 8, σ² = 64²/8 − 8² = 448; F (0.5 … 4): μ = 2.25, σ² = 5.25/4;
    # E[A·F] = 64 · 4 / 8 = 32, σ_AF = 32 − 8 · 2.25 = 14.
    q0_a = q0(8.0, 448.0, 2.25, 5.25 / 4, 14.0)
    q_window1 = (448 * q0_a + 5.25 * half) / (448 + 5.25)
    assert score("piella_q", fused, [a, b]) == pytest.approx((q_window0 + q_window1) / 2, rel=1e-14)
    # c(w) = max(s_A, s_B): 5.25 for window 0, 448 for window 1
    expected = (5.25 * q_window0 + 448 * q_window1) / (5.25 + 448)
    assert score("piella_qw", fused, [a, b]) == pytest.approx(expected, rel=1e-14)


def test_uiqi_guard_for_zero_denominators():
    flat = np.full((8, 8), 7.0)
    assert score("piella_q", flat, [flat, flat]) == 1.0  # equal flat windows
    assert score("piella_q", flat + 1, [flat, flat]) == 0.0  # different flat windows
    zero = np.zeros((8, 8))
    assert score("piella_q", zero, [zero, zero]) == 1.0
    # A flat source against a varying fused window: σ_xy = 0, a defined 0 (no guard needed).
    assert score("piella_q", RAMP, [flat, flat]) == 0.0


def test_window_helpers_match_brute_force():
    rng = np.random.default_rng(5)
    image = rng.integers(0, 3, (17, 21)).astype(float)
    image[2:14, 3:16] = 2.5
    windows = np.lib.stride_tricks.sliding_window_view
    np.testing.assert_array_equal(
        Window.box(8).mean(image) * 64, windows(image, (8, 8)).sum(axis=(2, 3))
    )
    for size in (8, 11):
        expected = np.ptp(windows(image, (size, size)), axis=(2, 3)) == 0
        np.testing.assert_array_equal(flat_windows(image, size), expected)
    mask = rng.random((15, 16)) > 0.97
    np.testing.assert_array_equal(
        any_in_windows(mask, 5, 7), windows(mask, (5, 7)).any(axis=(2, 3))
    )
    gaussian = np.outer(GAUSSIAN_KERNEL, GAUSSIAN_KERNEL)
    np.testing.assert_allclose(
        gaussian_filter(image, "valid"),
        signal.correlate2d(image, gaussian, "valid"),
        rtol=0,
        atol=1e-13,
    )


def test_gaussian_filter_is_filter2_and_c_contiguous():
    # widths 32 and 43: row strides that the filter pads (a power of two) and leaves alone
    rng = np.random.default_rng(6)
    window = np.outer(GAUSSIAN_KERNEL, GAUSSIAN_KERNEL)
    for image in (rng.uniform(0, 255, (24, 32)), rng.uniform(0, 255, (19, 43))):
        for shape in ("valid", "same"):
            filtered = gaussian_filter(image, shape)
            assert filtered.flags.c_contiguous
            np.testing.assert_allclose(
                filtered, signal.correlate2d(image, window, shape), rtol=0, atol=1e-12
            )


def test_liu2012_piella_q_with_one_source_twice_is_ssim(camera_pair):
    # λ = ½ for two copies of one source, so Q = mean SSIM(F, A) = the ssim metric.
    first, _, fused = camera_pair
    expected = fusebench.score("ssim", fused, reference=first)
    assert score("piella_q:liu2012", fused, [first, first]) == pytest.approx(expected, abs=1e-12)


def test_liu2012_constant_sources_by_hand():
    # Every window flat. SSIM of flat windows is its luminance term (C2/C2 = 1), C1 = (0.01·255)².
    c1 = (0.01 * 255) ** 2

    def luminance(x, y):
        return (2 * x * y + c1) / (x**2 + y**2 + c1)

    # metricPeilla.m's σ² there is Octave's filter2 round-off, 5.5e-12 at level 100 and 1.4e-12
    # at 50 (tests/data/piella_flat_octave.json): not 0, so no guard, and λ = their ratio, 0.8
    a, b, f = (np.full((16, 16), level) for level in (100.0, 50.0, 75.0))
    expected = 0.8 * luminance(75, 100) + 0.2 * luminance(75, 50)
    assert score("piella_q:liu2012", f, [a, b]) == pytest.approx(expected, rel=1e-12)
    # every window alike: Q_W = Q
    assert score("piella_qw:liu2012", f, [a, b]) == pytest.approx(expected, rel=1e-12)
    # at levels 119 and 155 the round-off is exactly 0: σ² = 0.5 each (the guard), λ = ½
    a, b = np.full((16, 16), 119.0), np.full((16, 16), 155.0)
    expected = 0.5 * (luminance(75, 119) + luminance(75, 155))
    assert score("piella_q:liu2012", f, [a, b]) == pytest.approx(expected, rel=1e-12)
    assert score("piella_qw:liu2012", f, [a, b]) == pytest.approx(expected, rel=1e-12)


def test_liu2012_flat_saliency_is_octaves_round_off():
    window = octave_gaussian_window()
    assert window.sum() == pytest.approx(1, abs=1e-15)
    np.testing.assert_array_equal(window, window.T)
    levels = np.array([0.0, 40.0, 100.0, 200.0])
    # Octave's filter2 on an 11×11 window of each level (tests/data/piella_flat_octave.json)
    expected = [0.0, -2.2737367544323206e-13, 5.4569682106375694e-12, 2.1827872842550278e-11]
    np.testing.assert_array_equal(octave_flat_variance(levels, window), expected)
    # in an image: the flat windows get exactly that, the others their own variance
    image = np.full((20, 30), 40.0)
    image[:, 15:] = 200.0
    moments = local_moments(image, Window.gaussian())
    saliency = toolbox_saliency(moments)
    assert set(saliency[:, :5].ravel()) == {expected[1]}
    assert set(saliency[:, -5:].ravel()) == {expected[3]}
    np.testing.assert_array_equal(saliency[:, 5:-5], moments.variance[:, 5:-5])
    assert saliency[:, 5:-5].min() > 1e-2


# --- direct transcriptions of the circulating MATLAB code ----------------------------------------


def vifb_qabf(a, b, f):
    """VIFB's metricsQabf.m, line by line with 2-D convolutions (conv2 flips the kernels)."""
    h1 = np.array([[1, 2, 1], [0, 0, 0], [-1, -2, -1]])
    h3 = np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]])

    def gradient(image):
        image = 255 * image  # 255*im2double(double(x))
        sx = signal.convolve2d(image, h3, mode="same")
        sy = signal.convolve2d(image, h1, mode="same")
        with np.errstate(divide="ignore", invalid="ignore"):
            angle = np.where(sx == 0, HALF_PI, np.arctan(sy / sx))
        return np.sqrt(sx**2 + sy**2), angle

    (ga, aa), (gb, ab), (gf, af) = gradient(a), gradient(b), gradient(f)

    def preservation(g, angle):
        with np.errstate(divide="ignore", invalid="ignore"):
            strength = np.where(g > gf, gf / g, np.where(g == gf, gf, g / gf))
        agreement = 1 - np.abs(angle - af) / HALF_PI
        return (
            0.9994
            / (1 + np.exp(-15 * (strength - 0.5)))
            * 0.9879
            / (1 + np.exp(-22 * (agreement - 0.8)))
        )

    return np.sum(preservation(ga, aa) * ga + preservation(gb, ab) * gb) / np.sum(ga + gb)


def liu_xydeas(a, b, f):
    """metricXydeas.m, line by line (filter2 = correlation, zero padding 'same')."""
    flt1 = np.array([[-1, 0, 1], [-2, 0, 2], [-1, 0, 1]])
    flt2 = np.array([[-1, -2, -1], [0, 0, 0], [1, 2, 1]])

    def gradient(image):
        x = signal.correlate2d(image, flt1, mode="same")
        y = signal.correlate2d(image, flt2, mode="same")
        g = np.sqrt(x * x + y * y)
        x = x + (x == 0) * 0.00001
        return g, np.arctan(y / x)

    (ga, aa), (gb, ab), (gf, af) = gradient(a), gradient(b), gradient(f)
    results = []
    for g, angle in ((ga, aa), (gb, ab)):
        bimap = g > gf
        g = g + (g == 0) * 0.00001
        buffer1 = gf / g
        gf = gf + (gf == 0) * 0.00001
        buffer2 = g / gf
        strength = bimap * buffer1 + (1 - bimap) * buffer2
        agreement = np.abs(np.abs(angle - af) - np.pi / 2) * 2 / np.pi
        q = 1 / (1 + np.exp(-10 * (strength - 0.5))) * 1 / (1 + np.exp(-20 * (agreement - 0.75)))
        results.append((q, g))
    (qa, wa), (qb, wb) = results
    return np.mean((qa * wa + qb * wb) / (wa + wb))


def liu_peilla(a, b, f, sw):
    """metricPeilla.m for sw = 1, 2 with ssim_index.m's moments by 2-D correlation."""
    window = np.outer(GAUSSIAN_KERNEL, GAUSSIAN_KERNEL)

    def filter2(image):
        return signal.correlate2d(image, window, mode="valid")

    def moments(x, y):
        mx, my = filter2(x), filter2(y)
        return mx, my, filter2(x * x) - mx * mx, filter2(y * y) - my * my, filter2(x * y) - mx * my

    def ssim(x, y):
        c1, c2 = (0.01 * 255) ** 2, (0.03 * 255) ** 2
        mx, my, vx, vy, cxy = moments(x, y)
        return ((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))

    _, _, s1, s2, _ = moments(a, b)
    test = (s1 + s2 == 0) * 0.5
    s1, s2 = s1 + test, s2 + test
    ramda = s1 / (s1 + s2)
    q = ramda * ssim(f, a) + (1 - ramda) * ssim(f, b)
    if sw == 1:
        return q.mean()
    cw = np.maximum(s1, s2)
    return np.sum(cw / cw.sum() * q)


@pytest.mark.slow
def test_variants_match_transcriptions_of_the_matlab_code(camera_pair):
    first, second, fused = camera_pair
    for f in (fused, first, np.round((first + second) / 2)):
        assert score("qabf:hong2007", f, [first, second]) == pytest.approx(
            vifb_qabf(first, second, f), abs=1e-12
        )
        assert score("qabf:liu2012", f, [first, second]) == pytest.approx(
            liu_xydeas(first, second, f), abs=1e-12
        )
        assert score("piella_q:liu2012", f, [first, second]) == pytest.approx(
            liu_peilla(first, second, f, 1), abs=1e-12
        )
        assert score("piella_qw:liu2012", f, [first, second]) == pytest.approx(
            liu_peilla(first, second, f, 2), abs=1e-12
        )


def test_hong2007_intensity_scale_only_moves_ties(camera_pair):
    first, second, _ = camera_pair
    # F = A: every pixel of A is a tie. VIFB's ×255 puts Q_g at Γ_g there; scale 1 (the Python
    # ports) gives Q_g(g_F), slightly less. B's pixels are not ties and do not move.
    vifb = score("qabf:hong2007", first, [first, second])
    ports = score("qabf:hong2007", first, [first, second], intensity_scale=1.0)
    assert 0 < vifb - ports < 5.5e-4
    with pytest.raises(ParameterError, match="intensity_scale"):
        score("qabf:hong2007", first, [first, second], intensity_scale=0.0)


# --- mutual information --------------------------------------------------------------------------


def test_mi_qu_is_the_sum_of_two_histogram2d_mutual_informations(camera_pair):
    first, second, fused = camera_pair

    def mutual_information(x, y):
        joint, _, _ = np.histogram2d(x.ravel(), y.ravel(), bins=256, range=[[0, 255], [0, 255]])
        p = joint / joint.sum()
        px, py = p.sum(axis=1, keepdims=True), p.sum(axis=0, keepdims=True)
        nonzero = p > 0
        return np.sum(p[nonzero] * np.log2(p[nonzero] / (px @ py)[nonzero]))

    expected = mutual_information(first, fused) + mutual_information(second, fused)
    bits = score("mi_qu", fused, [first, second])
    assert bits == pytest.approx(expected, rel=1e-12)
    assert score("mi_qu:nats", fused, [first, second]) == pytest.approx(
        bits * math.log(2), rel=1e-12
    )
    three = score("mi_qu", fused, [first, second, second])
    assert three == pytest.approx(expected + mutual_information(second, fused), rel=1e-12)


# --- properties ----------------------------------------------------------------------------------


@pytest.mark.slow
def test_perfect_fusion_beats_average_and_copying(multifocus):
    (a, b), reference = multifocus
    average = np.round((a + b) / 2)
    for metric in QABF + PIELLA:
        perfect = score(metric, reference, [a, b])
        for label, other in (("average", average), ("copy A", a), ("copy B", b)):
            assert perfect > score(metric, other, [a, b]), f"{metric}: perfect vs {label}"


@pytest.mark.slow
def test_values_lie_in_the_declared_ranges(multifocus, camera_pair):
    (a, b), reference = multifocus
    rng = np.random.default_rng(2)
    noise = np.clip(np.round(reference + rng.normal(0, 30, reference.shape)), 0, 255)
    cases = [
        (reference, [a, b]),
        (noise, [a, b]),
        (255 - reference, [a, b]),
        (camera_pair[2], list(camera_pair[:2])),
    ]
    ranges = {(m["name"], m["variant"]): m["range"] for m in fusebench.list_metrics()}
    for metric in BLIND:
        name, _, variant = metric.partition(":")
        low, high = ranges[name, variant or "default"]
        for fused, sources in cases:
            assert low <= score(metric, fused, sources) <= high, metric


@pytest.mark.slow
def test_symmetric_in_the_sources(multifocus):
    (a, b), reference = multifocus
    fused = np.round(0.7 * a + 0.3 * b)
    for metric in BLIND:
        # liu2012's guarded g_F carries over to the second source (documented): the guard differs
        # between the orders only where g_F = 0 < g_X, by Q_g(1e-5/g_X) − Q_g(0).
        tolerance = 1e-6 if metric == "qabf:liu2012" else 1e-12
        assert score(metric, fused, [a, b]) == pytest.approx(
            score(metric, fused, [b, a]), abs=tolerance
        ), metric


def test_identical_images_give_the_maximum_where_the_definition_says_so(camera_pair):
    image = camera_pair[0]
    pair = [image, image]
    # qabf default and liu2012: G = 1 and A = 1 everywhere → Q_g(1) Q_α(1), their maximum
    # (for liu2012 the maximum over G ≤ 1, which integer images always have).
    assert score("qabf", image, pair) == pytest.approx(DEFAULT_QABF.peak(), rel=1e-14)
    assert score("qabf:liu2012", image, pair) == pytest.approx(LIU2012_QABF.peak(), rel=1e-14)
    # hong2007: its tie rule gives G = 255 g_F (VIFB's scale), so Q_g = Γ_g to double precision
    # for every nonzero 8-bit gradient: identical images reach its supremum Γ_g Q_α(1) ...
    hong = hong2007_implementation()
    assert score("qabf:hong2007", image, pair) == pytest.approx(hong.supremum(), rel=1e-14)
    # ... but not with the Python ports' scale 1, where a tie gives Q_g(g_F) < Γ_g.
    ports = score("qabf:hong2007", image, pair, intensity_scale=1.0)
    assert hong.supremum() - 5.5e-4 < ports < hong.supremum()
    # Piella (both variants): every similarity is 1 → Q = Q_W = Q_E = 1, the maximum.
    for metric in PIELLA:
        assert score(metric, image, pair) == pytest.approx(1.0, abs=1e-12), metric
    # mi_qu: each MI(S, F) reaches H(S) → 2 H(image).
    expected = 2 * entropy(histogram(image, 255))
    assert score("mi_qu", image, pair) == pytest.approx(expected, rel=1e-12)


def test_degenerate_inputs_give_defined_values():
    shape = (16, 16)
    constant, zero = np.full(shape, 120.0), np.zeros(shape)
    noise = np.random.default_rng(4).integers(0, 256, shape).astype(float)
    cases = [
        (constant, [constant, constant]),
        (zero, [zero, zero]),
        (np.full(shape, 60.0), [constant, zero]),
        (noise, [constant, constant]),
        (constant, [noise, constant]),
        (noise, [zero, zero]),
    ]
    for metric in BLIND:
        for fused, sources in cases:
            assert math.isfinite(score(metric, fused, sources)), metric
    xydeas_peak = DEFAULT_QABF.peak()
    # default qabf, no source edges: every pixel and source weighs equally (guard) ...
    assert score("qabf", constant, [constant, constant]) == pytest.approx(xydeas_peak, rel=1e-14)
    # ... and edges the sources lack score G = 0 → Q_g(0) ≈ 5.5e-4 of the peak
    assert score("qabf", noise, [constant, constant]) < 1e-3
    # hong2007 on all-zero images: ties with g_F = 0 give G = 0 (VIFB's tie rule) under the
    # same guard: Q_g(0) Q_α(1)
    expected = sigmoid(0, 0.9994, -15, 0.5) * sigmoid(1, 0.9879, -22, 0.8)
    assert score("qabf:hong2007", zero, [zero, zero]) == pytest.approx(expected, rel=1e-12)
    # liu2012: the 1e-5 guards make G = 1, α = 0 on both → its peak
    assert score("qabf:liu2012", zero, [zero, zero]) == pytest.approx(
        LIU2012_QABF.peak(), rel=1e-14
    )
    for metric in ("mi_qu", "mi_qu:nats"):
        assert score(metric, constant, [constant, zero]) == 0.0
    # Piella default, constant sources: Q_W falls back to uniform weights, = Q
    for fused in (constant, noise):
        assert score("piella_qw", fused, [constant, zero]) == score(
            "piella_q", fused, [constant, zero]
        )


@pytest.mark.slow
def test_several_sources(camera_pair):
    first, second, fused = camera_pair
    third = np.round((first + second) / 2)
    for metric in BLIND:
        value = score(metric, fused, [first, second, third])
        assert math.isfinite(value), metric
    # Repeating a source changes nothing where weights are normalised: qabf (both global
    # pooling variants), Piella (λ = 1/3 each instead of ½, same maximum saliency).
    for metric in ("qabf", "qabf:hong2007", *PIELLA):
        assert score(metric, fused, [first, first, first]) == pytest.approx(
            score(metric, fused, [first, first]), abs=1e-12
        ), metric
    # liu2012 also up to its carried-over guard
    assert score("qabf:liu2012", fused, [first] * 3) == pytest.approx(
        score("qabf:liu2012", fused, [first] * 2), abs=1e-6
    )


def test_refusals_are_clear():
    image = np.zeros((16, 16))
    for metric in BLIND:
        with pytest.raises(InputError, match="at least 2 source images"):
            score(metric, image, [image])
    small = np.zeros((10, 10))
    with pytest.raises(InputError, match="at least 8×8"):
        score("piella_q", small[:7, :7], [small[:7, :7]] * 2)
    with pytest.raises(InputError, match="at least 11×11"):
        score("piella_qe:liu2012", small, [small, small])


def test_sources_gradients_are_computed_once_per_sample(multifocus):
    (a, b), reference = multifocus
    cache = FeatureCache()
    fused_images = [reference, np.round((a + b) / 2), a + 0.0]
    fused_images[2][0, 0] += 1  # a third distinct image
    for fused in fused_images:
        for metric in ("qabf", "piella_qe"):
            score(metric, fused, [a, b], features=cache)
    # 2 sources + 3 fused images, each once, shared by qabf and piella_qe's edge images
    assert cache.computed["sobel_gradients"] == 5
    assert cache.computed["window_moments"] == 5
    assert cache.computed["edge_window_moments"] == 5


def test_piella_indices_are_shared_by_q_qw_and_qe(multifocus):
    (a, b), reference = multifocus
    cache = FeatureCache()
    for fused in (reference, np.round((a + b) / 2)):
        for metric in PIELLA:
            score(metric, fused, [a, b], features=cache)
    # per variant and fused image one evaluation of the images' windows and one of the edge
    # maps', which Q, Q_W and Q_E share; the sources' λ and weights once per variant and kind
    assert cache.computed["piella_indices"] == 2 * 2 * 2
    assert cache.computed["piella_saliency"] == 2 * 2
    # each image's moments once per window (box and Gaussian); the default's flat-detected ones
    # from them (liu2012 keeps the round-off)
    assert cache.computed["window_moments"] == 4 * 2
    assert cache.computed["flat_window_moments"] == 4


def test_mi_qu_units_share_the_joint_histograms(multifocus):
    (a, b), reference = multifocus
    cache = FeatureCache()
    bits = score("mi_qu", reference, [a, b], features=cache)
    nats = score("mi_qu:nats", reference, [a, b], features=cache)
    assert cache.computed["joint_histogram"] == 2
    assert nats == pytest.approx(bits * math.log(2), rel=1e-12)


def test_metadata():
    listed = {(m["name"], m["variant"]): m for m in fusebench.list_metrics()}
    expected = {
        "mi_qu": ("default", "nats"),
        "qabf": ("default", "hong2007", "liu2012"),
        "piella_q": ("default", "liu2012"),
        "piella_qw": ("default", "liu2012"),
        "piella_qe": ("default", "liu2012"),
    }
    for name, variants in expected.items():
        assert METRICS.default_variant(name) == "default"
        for variant in variants:
            meta = listed[name, variant]
            assert meta["direction"] == "higher" and meta["kind"] == "blind"
            assert meta["citation"]
    assert "Xydeas" in listed["qabf", "default"]["citation"]
    assert "VIFB" in listed["qabf", "hong2007"]["citation"]
    assert "comparative study" in listed["qabf", "liu2012"]["citation"]
    assert "Piella" in listed["piella_qe", "liu2012"]["citation"]
    assert "Qu" in listed["mi_qu", "default"]["citation"]
    assert listed["qabf", "default"]["inputs"] == ("fused", "sources", "features")
    assert listed["piella_qe", "default"]["inputs"] == (
        "fused",
        "sources",
        "data_range",
        "features",
    )
    summaries = {
        listed[name, variant]["description"]
        for name, variants in expected.items()
        for variant in variants
    }
    assert len(summaries) == sum(map(len, expected.values()))  # every variant says how it differs
    assert listed["qabf", "hong2007"]["params"] == {"intensity_scale": 255.0}
    assert listed["piella_q", "liu2012"]["params"] == {}


def test_16bit_rescaling_changes_only_the_scale_dependent_guards(camera_pair):
    # v → 257 v maps 0…255 onto 0…65535. Ratios, orientations, UIQI and SSIM with L = 65535 are
    # invariant; VIFB's tie value G = 255 g_F and Liu's absolute 1e-5 guards are not.
    first, second, fused = camera_pair
    for metric in ("mi_qu", "qabf", *PIELLA):
        eight = score(metric, fused, [first, second])
        sixteen = fusebench.score(
            metric, fused * 257, sources=[first * 257, second * 257], data_range=65535
        )
        assert sixteen == pytest.approx(eight, rel=1e-10), metric
