"""Reference metrics rmse, nlse, psnr, corr, de, mi, ssim (docs/metrics.md) and their parts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage, signal
from skimage import data
from skimage.metrics import structural_similarity

import fusebench
from fusebench.errors import InputError, UnknownNameError
from fusebench.metrics.error import corr, nlse, psnr, rmse
from fusebench.metrics.information import (
    bin_indices,
    de,
    entropy,
    histogram,
    joint_histogram,
    mi,
    mutual_information,
)
from fusebench.metrics.structural import ssim, ssim_map, window_statistics

SYMMETRIC = {"rmse": rmse, "corr": corr}
SYMMETRIC_RANGED = {"psnr": psnr, "de": de, "mi": mi, "ssim": ssim}


@pytest.fixture(scope="module")
def camera() -> np.ndarray:
    return data.camera().astype(np.float64)


def as_image(array: np.ndarray) -> np.ndarray:
    """What the harness shows metrics of an 8-bit fused result: clipped and rounded."""
    return np.clip(np.round(array), 0, 255)


@pytest.fixture(scope="module")
def distorted(camera) -> np.ndarray:
    noise = np.random.default_rng(7).normal(0.0, 8.0, camera.shape)
    return as_image(ndimage.gaussian_filter(camera, 1.0) + noise)


# --- hand-computed cases -------------------------------------------------------------------------

# R = [[0, 1], [2, 3]], F = [[1, 1], [2, 5]]: differences 1, 0, 0, 2 → Σ(R − F)² = 5, MSE = 5/4.
# ΣR² = 0 + 1 + 4 + 9 = 14, ΣF² = 1 + 1 + 4 + 25 = 31, ΣR·F = 0 + 1 + 4 + 15 = 20.
# H(R): four levels of p = 1/4 → 2 bits. H(F): p = 1/2, 1/4, 1/4 → ½·1 + 2·¼·2 = 1.5 bits.
# Joint cells (0,1), (1,1), (2,2), (3,5), p = 1/4 each; p(R) = 1/4; p(F=1) = 1/2,
# p(F=2) = p(F=5) = 1/4:
# MI = ¼[log2(¼/(¼·½))·2 + log2(¼/(¼·¼))·2] = ¼[1 + 1 + 2 + 2] = 1.5 bits.
R_2X2 = np.array([[0.0, 1.0], [2.0, 3.0]])
F_2X2 = np.array([[1.0, 1.0], [2.0, 5.0]])


def test_error_metrics_by_hand():
    assert rmse(F_2X2, R_2X2) == pytest.approx(math.sqrt(5 / 4), rel=1e-15)
    assert nlse(F_2X2, R_2X2) == pytest.approx(math.sqrt(5 / 14), rel=1e-15)
    assert psnr(F_2X2, R_2X2, 255.0) == pytest.approx(10 * math.log10(255**2 / (5 / 4)), rel=1e-15)
    assert psnr(F_2X2, R_2X2, 65535.0) == pytest.approx(
        10 * math.log10(65535**2 / (5 / 4)), rel=1e-15
    )
    assert corr(F_2X2, R_2X2) == pytest.approx(2 * 20 / (14 + 31), rel=1e-15)


def test_nlse_is_normalised_by_the_reference():
    # Swapping roles divides by ΣF² = 31 instead of ΣR² = 14.
    assert nlse(R_2X2, F_2X2) == pytest.approx(math.sqrt(5 / 31), rel=1e-15)


def test_information_metrics_by_hand():
    assert entropy(histogram(R_2X2, 255.0)) == pytest.approx(2.0, abs=1e-15)
    assert entropy(histogram(F_2X2, 255.0)) == pytest.approx(1.5, abs=1e-15)
    assert de(F_2X2, R_2X2, 255.0) == pytest.approx(0.5, abs=1e-15)
    assert mi(F_2X2, R_2X2, 255.0) == pytest.approx(1.5, abs=1e-15)
    assert mutual_information(R_2X2, F_2X2, 255.0, base=math.e) == pytest.approx(1.5 * math.log(2))


def test_mutual_information_of_independent_images_is_exactly_zero():
    # Every (R, F) pair has p = 1/4 = p(R)·p(F): independent, MI = 0.
    reference = np.array([[0.0, 0.0], [255.0, 255.0]])
    fused = np.array([[0.0, 255.0], [0.0, 255.0]])
    assert mi(fused, reference, 255.0) == 0.0


def test_ssim_of_flat_windows_by_hand():
    # 11×11 images give one window; flat ones have σ = 0, so SSIM = (2ab + C1)/(a² + b² + C1)
    # with C1 = (0.01·255)² = 6.5025 (the C2 factors cancel).
    flat_100, flat_110 = np.full((11, 11), 100.0), np.full((11, 11), 110.0)
    expected = (2 * 100 * 110 + 6.5025) / (100**2 + 110**2 + 6.5025)
    assert ssim(flat_110, flat_100, 255.0) == pytest.approx(expected, rel=1e-12)
    assert ssim_map(window_statistics(flat_100, flat_110), 255.0).shape == (1, 1)


# --- histogram binning ---------------------------------------------------------------------------


def test_8bit_grey_levels_have_one_bin_each():
    levels = np.arange(256.0)
    np.testing.assert_array_equal(bin_indices(levels, 255.0), np.arange(256))
    np.testing.assert_array_equal(histogram(levels, 255.0), np.ones(256))


def test_bins_span_the_data_range_and_clip_out_of_range_values():
    # 16-bit: bin width 65535/256 ≈ 256 levels; L itself in the last bin.
    levels_16bit = np.array([0, 255, 256, 32767, 32768, 65535.0])
    np.testing.assert_array_equal(bin_indices(levels_16bit, 65535.0), [0, 0, 1, 127, 128, 255])
    np.testing.assert_array_equal(bin_indices(np.array([0.0, 0.5, 1.0]), 1.0), [0, 128, 255])
    # A raw fused array: below 0 → first bin, above L → last bin.
    np.testing.assert_array_equal(bin_indices(np.array([-3.0, 255.0, 300.0]), 255.0), [0, 255, 255])


def test_joint_histogram_rows_follow_the_first_image():
    joint = joint_histogram(R_2X2, F_2X2, 255.0)
    assert joint.shape == (256, 256) and joint.sum() == 4
    assert joint[0, 1] == joint[1, 1] == joint[2, 2] == joint[3, 5] == 1


def test_entropy_units_and_flat_histogram():
    uniform = histogram(np.arange(256.0), 255.0)
    assert entropy(uniform) == pytest.approx(8.0, abs=1e-12)
    assert entropy(uniform, base=math.e) == pytest.approx(8.0 * math.log(2), abs=1e-12)
    constant = entropy(histogram(np.full((4, 4), 17.0), 255.0))
    assert constant == 0.0 and math.copysign(1.0, constant) == 1.0  # +0.0, not −0.0


def test_mutual_information_matches_histogram2d(camera, distorted):
    counts, _, _ = np.histogram2d(
        camera.ravel(), distorted.ravel(), bins=256, range=[[0, 255], [0, 255]]
    )
    p = counts / counts.sum()
    p_row, p_col = p.sum(axis=1), p.sum(axis=0)
    nonzero = p > 0
    expected_bits = np.sum(p[nonzero] * np.log2(p[nonzero] / np.outer(p_row, p_col)[nonzero]))
    assert mi(distorted, camera, 255.0) == pytest.approx(expected_bits, rel=1e-12)
    assert mutual_information(camera, distorted, 255.0, base=math.e) == pytest.approx(
        expected_bits * math.log(2), rel=1e-12
    )


# --- degenerate inputs ---------------------------------------------------------------------------


def test_guards_for_zero_and_constant_images():
    zeros, ones = np.zeros((12, 12)), np.ones((12, 12))
    assert nlse(zeros, zeros) == 0.0
    assert nlse(ones, zeros) == math.inf
    assert corr(zeros, zeros) == 1.0
    assert corr(ones, zeros) == 0.0
    assert psnr(zeros, zeros, 255.0) == math.inf
    assert rmse(ones * 5, ones * 2) == 3.0
    assert de(ones * 5, ones * 2, 255.0) == 0.0
    assert mi(ones * 5, ones * 2, 255.0) == 0.0
    assert mi(np.arange(144.0).reshape(12, 12), ones, 255.0) == 0.0
    assert ssim(zeros, zeros, 255.0) == 1.0
    values = [f(ones, zeros) for f in (rmse, corr)] + [
        f(ones, zeros, 255.0) for f in (psnr, de, mi, ssim)
    ]
    assert not any(math.isnan(v) for v in values)


def test_integer_inputs_do_not_overflow():
    black, white = np.zeros((2, 2), np.uint8), np.full((2, 2), 255, np.uint8)
    assert rmse(black, white) == 255.0
    assert corr(white, white) == 1.0


def test_ssim_needs_a_full_window():
    with pytest.raises(InputError, match="smaller than the 11×11 window"):
        ssim(np.zeros((10, 40)), np.zeros((10, 40)), 255.0)


def test_shape_mismatch_is_an_input_error():
    with pytest.raises(InputError, match="differ in shape"):
        rmse(np.zeros((4, 4)), np.zeros((4, 5)))


# --- invariants ----------------------------------------------------------------------------------


def test_metrics_of_an_image_with_itself(camera):
    assert rmse(camera, camera) == 0.0
    assert nlse(camera, camera) == 0.0
    assert psnr(camera, camera, 255.0) == math.inf
    assert corr(camera, camera) == pytest.approx(1.0, abs=1e-15)
    assert de(camera, camera, 255.0) == 0.0
    assert mi(camera, camera, 255.0) == pytest.approx(entropy(histogram(camera, 255.0)), rel=1e-12)
    assert ssim(camera, camera, 255.0) == 1.0


def test_symmetric_metrics(camera, distorted):
    for name, metric in SYMMETRIC.items():
        assert metric(camera, distorted) == pytest.approx(metric(distorted, camera), rel=1e-12), (
            name
        )
    for name, metric in SYMMETRIC_RANGED.items():
        assert metric(camera, distorted, 255.0) == pytest.approx(
            metric(distorted, camera, 255.0), rel=1e-12
        ), name


def test_bounds_on_random_pairs():
    rng = np.random.default_rng(3)
    for _ in range(5):
        reference = rng.integers(0, 256, (32, 32)).astype(np.float64)
        fused = as_image(reference * rng.uniform(0, 1) + rng.normal(0, 40, reference.shape))
        h_ref, h_fused = entropy(histogram(reference, 255.0)), entropy(histogram(fused, 255.0))
        assert 0.0 <= corr(fused, reference) <= 1.0
        assert -1.0 <= ssim(fused, reference, 255.0) <= 1.0
        assert psnr(fused, reference, 255.0) >= 0.0
        assert 0.0 <= de(fused, reference, 255.0) <= 8.0
        assert 0.0 <= mi(fused, reference, 255.0) <= min(h_ref, h_fused) + 1e-12


@pytest.mark.slow
def test_monotone_under_growing_noise(camera):
    noise = np.random.default_rng(11).normal(0.0, 1.0, camera.shape)
    series = [as_image(camera + sigma * noise) for sigma in (2, 5, 10, 20, 40)]
    assert_monotone(camera, series)


@pytest.mark.slow
def test_monotone_under_growing_blur(camera):
    series = [as_image(ndimage.gaussian_filter(camera, sigma)) for sigma in (0.5, 1, 2, 4)]
    assert_monotone(camera, series)


def assert_monotone(reference: np.ndarray, series: list[np.ndarray]) -> None:
    """Errors grow and similarities shrink along a series of increasingly distorted images."""
    growing = {
        "rmse": [rmse(f, reference) for f in series],
        "nlse": [nlse(f, reference) for f in series],
    }
    shrinking = {
        name: [metric(f, reference, 255.0) for f in series]
        for name, metric in (("psnr", psnr), ("mi", mi), ("ssim", ssim))
    }
    shrinking["corr"] = [corr(f, reference) for f in series]
    for name, values in growing.items():
        assert np.all(np.diff(values) > 0), (name, values)
    for name, values in shrinking.items():
        assert np.all(np.diff(values) < 0), (name, values)


def test_de_grows_with_coarser_quantisation(camera):
    # Quantising to 2^(8−k) levels merges bins pairwise at every step, so H(F) cannot increase.
    values = [de(np.floor(camera / 2**k) * 2**k, camera, 255.0) for k in range(1, 7)]
    assert values[0] > 0 and np.all(np.diff(values) > 0), values


# --- SSIM against independent implementations ----------------------------------------------------


def test_ssim_matches_scikit_image(camera, distorted):
    expected = structural_similarity(
        camera,
        distorted,
        gaussian_weights=True,
        sigma=1.5,
        use_sample_covariance=False,
        data_range=255,
    )
    assert ssim(distorted, camera, 255.0) == pytest.approx(expected, abs=1e-9)


def matlab_window() -> np.ndarray:
    """fspecial('gaussian', 11, 1.5): the 2-D kernel, small values cut at eps·max, normalised."""
    u, v = np.meshgrid(np.arange(-5, 6), np.arange(-5, 6))
    window = np.exp(-(u**2 + v**2) / (2 * 1.5**2))
    window[window < np.finfo(float).eps * window.max()] = 0
    return window / window.sum()


def test_ssim_matches_a_direct_transcription_of_ssim_index_m(camera, distorted):
    # ssim_index.m with filter2(window, ·, 'valid') as a direct 2-D correlation.
    img1, img2 = camera[100:196, 200:328], distorted[100:196, 200:328]
    window = matlab_window()

    def filter2(image):
        return signal.correlate2d(image, window, mode="valid")

    c1, c2 = (0.01 * 255) ** 2, (0.03 * 255) ** 2
    mu1, mu2 = filter2(img1), filter2(img2)
    sigma1_sq = filter2(img1 * img1) - mu1 * mu1
    sigma2_sq = filter2(img2 * img2) - mu2 * mu2
    sigma12 = filter2(img1 * img2) - mu1 * mu2
    expected_map = ((2 * mu1 * mu2 + c1) * (2 * sigma12 + c2)) / (
        (mu1 * mu1 + mu2 * mu2 + c1) * (sigma1_sq + sigma2_sq + c2)
    )
    np.testing.assert_allclose(
        ssim_map(window_statistics(img1, img2), 255.0), expected_map, rtol=0, atol=1e-12
    )
    assert ssim(img2, img1, 255.0) == pytest.approx(expected_map.mean(), abs=1e-12)


def test_same_shape_statistics_are_zero_padded(camera, distorted):
    x, y = camera[:40, :50], distorted[:40, :50]
    window = matlab_window()

    def filter2_same(image):
        return signal.correlate2d(image, window, mode="same", boundary="fill", fillvalue=0)

    stats = window_statistics(x, y, shape="same")
    assert stats.mean_x.shape == x.shape
    np.testing.assert_allclose(stats.mean_x, filter2_same(x), atol=1e-10)
    np.testing.assert_allclose(stats.var_y, filter2_same(y * y) - filter2_same(y) ** 2, atol=1e-8)
    expected_cov = filter2_same(x * y) - filter2_same(x) * filter2_same(y)
    np.testing.assert_allclose(stats.cov_xy, expected_cov, atol=1e-8)


def test_data_range_sets_the_constants_and_16bit_rescaling_is_invariant(camera, distorted):
    # v → 257·v maps 0…255 onto 0…65535; with L = 65535 every metric must be unchanged.
    value_8bit = ssim(distorted, camera, 255.0)
    assert ssim(distorted * 257, camera * 257, 65535.0) == pytest.approx(value_8bit, abs=1e-12)
    for metric in (psnr, mi, de):
        assert metric(distorted * 257, camera * 257, 65535.0) == pytest.approx(
            metric(distorted, camera, 255.0), rel=1e-12
        ), metric.__name__
    # The same 8-bit data declared 16-bit get 257² times larger constants: a different score.
    assert ssim(distorted, camera, 65535.0) > value_8bit + 0.1


# --- through the public API ----------------------------------------------------------------------


def test_colour_images_are_scored_on_luminance():
    rng = np.random.default_rng(5)
    reference = rng.integers(0, 256, (24, 24, 3)).astype(np.float64)
    fused = as_image(reference + rng.normal(0, 20, reference.shape))

    def luma(image):
        return 0.299 * image[..., 0] + 0.587 * image[..., 1] + 0.114 * image[..., 2]

    for name in ("rmse", "nlse", "psnr", "corr", "de", "mi", "ssim"):
        direct = fusebench.score(name, luma(fused), reference=luma(reference))
        assert fusebench.score(name, fused, reference=reference) == pytest.approx(
            direct, rel=1e-12
        ), name


def test_score_passes_the_data_range(camera, distorted):
    assert fusebench.score("psnr", distorted, reference=camera, data_range=65535) == pytest.approx(
        psnr(distorted, camera, 65535.0)
    )
    assert fusebench.score("psnr", camera, reference=camera) == math.inf


def test_reference_metrics_need_a_reference(camera):
    with pytest.raises(InputError, match="needs a reference"):
        fusebench.score("ssim", camera, sources=[camera, camera])


def test_unknown_metric_lists_valid_names(camera):
    with pytest.raises(UnknownNameError) as error:
        fusebench.score("ssmi", camera, reference=camera)
    for name in ("corr", "de", "mi", "nlse", "psnr", "rmse", "ssim"):
        assert name in str(error.value)


def test_metadata():
    listed = {m["name"]: m for m in fusebench.list_metrics()}
    directions = {
        "rmse": "lower",
        "nlse": "lower",
        "de": "lower",
        "psnr": "higher",
        "corr": "higher",
        "mi": "higher",
        "ssim": "higher",
    }
    for name, direction in directions.items():
        meta = listed[name]
        assert meta["kind"] == "reference" and meta["direction"] == direction, name
        assert meta["variant"] == "default" and meta["params"] == {} and meta["citation"], name
        assert meta["description"], name
    assert listed["ssim"]["range"] == (-1.0, 1.0)
    assert listed["mi"]["range"] == (0.0, 8.0)
