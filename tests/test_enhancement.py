"""Context enhancement (docs/applications.md): context_enhance, aindane, histeq, histmatch."""

from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage
from skimage import exposure
from skimage.metrics import structural_similarity

import fusebench
import fusebench.algorithms.enhancement  # noqa: F401  (registers the four algorithms)
from fusebench.algorithms.enhancement import aindane, context_enhance, histeq, histmatch
from fusebench.algorithms.steerable import steerable
from fusebench.applications.enhancement import aindane_p, aindane_z, enhanced_visible
from fusebench.bench.suite import validate_suite
from fusebench.errors import InputError

PROJECT = Path(__file__).resolve().parents[1]
SHARED_TNO = PROJECT.parent / "shared" / "data" / "TNO"
MRA = ("laplacian", "gradient", "rolp", "dwt", "sidwt", "steerable")
SSIM_WINDOW = 7


@pytest.fixture(scope="module")
def irvis_pairs():
    return list(fusebench.load_dataset("irvis"))


def full_range_visible(shape=(4, 4)):
    """A visible image spanning 0–255 exactly, so that V′ = V / 255."""
    return np.linspace(0.0, 255.0, np.prod(shape)).reshape(shape)


# --- E = 255 · V′^(1 − R′) ---------------------------------------------------------------------


def test_cold_infrared_leaves_the_visible_image_unchanged():
    visible = full_range_visible()
    infrared = np.zeros_like(visible)
    infrared[0, 0] = 1.0  # one hot pixel so that R is not constant: R′ = 0 everywhere else
    assert np.allclose(enhanced_visible(visible, infrared)[1:], visible[1:])  # E = 255 V′


def test_hot_infrared_saturates_the_visible_image():
    visible = full_range_visible()
    infrared = np.zeros_like(visible)
    infrared[2, 1] = 40.0  # the hottest pixel: R′ = 1 there, so E = 255 V′^0 = 255
    enhanced = enhanced_visible(visible, infrared)
    assert enhanced[2, 1] == pytest.approx(255.0)
    assert np.allclose(np.delete(enhanced.ravel(), 9), np.delete(visible.ravel(), 9))


def test_hand_checked_intermediate_value():
    visible = np.array([[0.0, 255.0], [63.75, 255.0]])  # V′ = 0, 1, 0.25, 1
    infrared = np.array([[10.0, 10.0], [15.0, 20.0]])  # R′ = 0, 0, 0.5, 1
    expected = np.array([[0.0, 255.0], [255.0 * 0.25**0.5, 255.0]])  # 127.5
    assert np.allclose(enhanced_visible(visible, infrared), expected)


def test_enhancement_stays_in_the_visible_range_and_only_brightens():
    rng = np.random.default_rng(1)
    visible = 1000.0 + 3000.0 * rng.random((16, 16))  # 16-bit-like data, not full range
    infrared = rng.random((16, 16))
    enhanced = enhanced_visible(visible, infrared)
    assert visible.min() <= enhanced.min() and enhanced.max() <= visible.max() + 1e-9
    assert np.all(enhanced >= visible - 1e-9)


@pytest.mark.slow
def test_context_enhance_is_steerable_fusion_of_visible_and_enhanced(irvis_pairs):
    visible, infrared = irvis_pairs[0].sources
    expected = steerable([visible, enhanced_visible(visible, infrared)], levels=4)
    assert np.array_equal(context_enhance([visible, infrared]), expected)
    assert np.allclose(fusebench.fuse([visible, infrared], "context_enhance"), expected)


@pytest.mark.parametrize("algorithm", [context_enhance, histmatch])
def test_two_source_algorithms_refuse_other_counts(algorithm):
    image = np.zeros((64, 64))
    with pytest.raises(InputError, match="exactly two"):
        algorithm([image, image, image])


# --- AINDANE -----------------------------------------------------------------------------------


def image_with_tenth_percentile(level):
    """64 × 64 image whose 10 % quantile (the L of AINDANE) is ``level``."""
    return np.full((64, 64), float(level))


@pytest.mark.parametrize("level, z", [(20, 0.0), (50, 0.0), (100, 0.5), (150, 1.0), (200, 1.0)])
def test_aindane_z_branches(level, z):
    assert aindane_z(image_with_tenth_percentile(level)) == pytest.approx(z)


def test_aindane_z_uses_the_tenth_percentile():
    image = np.full((10, 10), 200.0)
    image.ravel()[:9] = 0.0  # 9 % dark pixels: the 10 % grey level is still bright
    assert aindane_z(image) == 1.0
    image.ravel()[:20] = 80.0  # 20 % at 80: L = 80, z = 0.3
    assert aindane_z(image) == pytest.approx(0.3)


@pytest.mark.parametrize("sigma, p", [(0.0, 3.0), (3.0, 3.0), (6.5, 2.0), (10.0, 1.0), (40.0, 1.0)])
def test_aindane_p_branches(sigma, p):
    image = np.array([100.0 - sigma, 100.0 + sigma] * 50)  # global std = sigma
    assert np.std(image) == pytest.approx(sigma)
    assert aindane_p(image) == pytest.approx(p)


def test_aindane_thresholds_scale_with_peak():
    image = image_with_tenth_percentile(100)
    assert aindane_z(image * 257.0, peak=65535.0) == pytest.approx(aindane_z(image))
    noisy = np.array([100.0 - 6.5, 100.0 + 6.5] * 50)
    assert aindane_p(noisy * 257.0, peak=65535.0) == pytest.approx(2.0)


def test_aindane_on_a_flat_image_is_the_intensity_transfer_alone():
    # constant image: I_G = I, so E = 1 and S = 255 · I′_n; L = 100 gives z = 0.5
    image = image_with_tenth_percentile(100)
    i_n, z = 100.0 / 255.0, 0.5
    expected = 255.0 * (i_n ** (0.75 * z + 0.25) + 0.4 * (1 - z) * (1 - i_n) + i_n ** (2 - z)) / 2
    assert np.allclose(aindane([image, image]), expected)


def test_aindane_brightens_a_dark_image_and_survives_black_pixels():
    rng = np.random.default_rng(3)
    image = np.clip(30.0 * rng.random((64, 64)), 0, None)
    image[:8, :8] = 0.0
    enhanced = aindane([image])
    assert np.all(np.isfinite(enhanced)) and enhanced.min() >= 0 and enhanced.max() <= 255
    assert enhanced.mean() > 2 * image.mean()


# --- histogram baselines -----------------------------------------------------------------------


def test_histeq_is_skimage_equalisation_of_the_visible_image(irvis_pairs):
    visible, infrared = irvis_pairs[0].sources
    expected = 255.0 * exposure.equalize_hist(visible, nbins=256)
    assert np.allclose(histeq([visible, infrared]), expected)
    assert np.allclose(fusebench.fuse([visible, infrared], "histeq"), expected)


def test_histmatch_gives_the_visible_image_the_infrared_histogram(irvis_pairs):
    # Interior quantiles only: the visible image is 8-bit valued, so all pixels of one grey level
    # map to one value, and at the extremes a tied level of ~1 % of the pixels sits between
    # quantiles of the infrared image; inside, the match is within about a grey level.
    quantiles = np.linspace(0.05, 0.95, 19)
    for sample in irvis_pairs:
        visible, infrared = sample.sources
        matched = histmatch([visible, infrared])
        target = np.quantile(infrared, quantiles)
        assert np.allclose(np.quantile(matched, quantiles), target, atol=1.5), sample.id
        assert not np.allclose(np.quantile(visible, quantiles), target, atol=10.0), sample.id
        # monotone: the visible image's ordering of pixels is kept
        order = np.argsort(visible, axis=None, kind="stable")
        assert np.all(np.diff(matched.ravel()[order]) >= 0), sample.id


# --- context enhancement against the multiresolution fusions ----------------------------------


def ssim_outside(image, visible, mask):
    """Mean SSIM to the visible image over the pixels whose window does not touch a target.

    skimage's SSIM map has one value per pixel, computed over a 7 × 7 window; the target mask is
    dilated by the window's radius so that only windows wholly in the background count.
    """
    _, ssim_map = structural_similarity(
        visible, np.clip(image, 0, 255), data_range=255, full=True, win_size=SSIM_WINDOW
    )
    background = ~ndimage.binary_dilation(mask, iterations=SSIM_WINDOW // 2 + 1)
    return ssim_map[background].mean()


def target_contrast(image, mask, data_range):
    """|mean(target) − mean(background ring)| / data range, the ring 4–10 pixels off the target.

    The 3-pixel gap keeps the infrared optics blur of the target's edge out of the ring.
    """
    ring = ndimage.binary_dilation(mask, iterations=10) & ~ndimage.binary_dilation(
        mask, iterations=3
    )
    return abs(image[mask].mean() - image[ring].mean()) / data_range


@pytest.mark.slow
def test_context_enhance_keeps_the_visible_background_better_than_fusion(irvis_pairs):
    for sample in irvis_pairs:
        visible = sample.sources[0]
        mask = sample.meta["target_mask"]
        enhanced = ssim_outside(fusebench.fuse(sample.sources, "context_enhance"), visible, mask)
        for name in MRA:
            fused = fusebench.fuse(sample.sources, name, levels=4)
            assert enhanced > ssim_outside(fused, visible, mask) + 0.02, (sample.id, name)
        assert enhanced > 0.9, sample.id


@pytest.mark.slow
def test_context_enhance_raises_target_contrast_over_the_visible_image(irvis_pairs):
    for sample in irvis_pairs:
        visible = sample.sources[0]
        mask = sample.meta["target_mask"]
        enhanced = fusebench.fuse(sample.sources, "context_enhance")
        before = target_contrast(visible, mask, sample.data_range)
        after = target_contrast(enhanced, mask, sample.data_range)
        assert after > before + 0.2, sample.id
        assert enhanced[mask].mean() > visible[mask].mean()  # the targets come out bright


# --- registration and the suite ----------------------------------------------------------------


def test_the_four_algorithms_are_registered():
    names = {entry["name"] for entry in fusebench.list_algorithms()}
    assert {"context_enhance", "aindane", "histeq", "histmatch"} <= names


def test_the_context_enhancement_suite_validates(monkeypatch, tmp_path):
    monkeypatch.chdir(PROJECT)  # suite roots are relative to the project root
    root = SHARED_TNO if SHARED_TNO.is_dir() else tmp_path  # without the data, check the rest
    assert validate_suite(PROJECT / "suites" / "thesis-context-enhancement.toml", root=root) == []
