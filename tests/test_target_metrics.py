"""Target-visibility metrics (kind "target"): target_contrast and background_ssim."""

import numpy as np
import pytest
from scipy import ndimage
from skimage.metrics import structural_similarity

import fusebench
from fusebench.api import is_applicable
from fusebench.datasets.sample import Sample
from fusebench.errors import InputError
from fusebench.registry import METRICS


def square_target(shape=(40, 40), box=(15, 25)):
    mask = np.zeros(shape, bool)
    mask[box[0] : box[1], box[0] : box[1]] = True
    return mask


def test_target_contrast_hand_case():
    mask = square_target()
    image = np.full(mask.shape, 40.0)
    image[mask] = 200.0
    # the ring (3 < distance <= 10) is all background: |200 − 40| / 255
    assert fusebench.score("target_contrast", image, target_mask=mask) == pytest.approx(160 / 255)
    # the blurred edge inside `inner` is not background
    edged = image.copy()
    edged[ndimage.binary_dilation(mask, iterations=3) & ~mask] = 120.0
    assert fusebench.score("target_contrast", edged, target_mask=mask) == pytest.approx(160 / 255)
    assert fusebench.score("target_contrast", edged, target_mask=mask, inner=0) < 160 / 255


def test_target_contrast_is_zero_on_a_flat_image_and_local():
    mask = square_target()
    assert fusebench.score("target_contrast", np.full(mask.shape, 90.0), target_mask=mask) == 0.0
    # a brightness ramp far from the target (outside the ring) does not change the contrast
    image = np.full(mask.shape, 50.0)
    image[mask] = 100.0
    ramped = image.copy()
    ramped[:, 36:] += 100.0
    assert fusebench.score("target_contrast", ramped, target_mask=mask) == fusebench.score(
        "target_contrast", image, target_mask=mask
    )


def test_background_ssim_matches_skimage_away_from_targets():
    rng = np.random.default_rng(3)
    visible = rng.uniform(0, 255, (48, 48))
    fused = visible + rng.normal(0, 20, visible.shape)
    mask = square_target((48, 48), (20, 28))
    _, full = structural_similarity(
        fused,
        visible,
        data_range=255,
        gaussian_weights=True,
        sigma=1.5,
        use_sample_covariance=False,
        full=True,
    )
    # windows of 'valid' position (i, j) are centred at (i + 5, j + 5); those within 5 px
    # (Chebyshev) of the target touch it
    centres = np.ones_like(mask)
    centres[:5], centres[-5:], centres[:, :5], centres[:, -5:] = False, False, False, False
    centres[15:33, 15:33] = False
    expected = full[centres].mean()
    value = fusebench.score(
        "background_ssim", fused, sources=[visible, visible * 0.5], target_mask=mask
    )
    assert value == pytest.approx(expected, rel=1e-9)


def test_background_ssim_bounds_and_source_choice():
    rng = np.random.default_rng(4)
    visible, infrared = rng.uniform(0, 255, (2, 32, 32))
    mask = square_target((32, 32), (12, 18))
    assert fusebench.score(
        "background_ssim", visible, sources=[visible, infrared], target_mask=mask
    ) == pytest.approx(1.0)
    # changing the image inside the targets only leaves the score at 1
    changed = visible.copy()
    changed[mask] = 255.0
    assert fusebench.score(
        "background_ssim", changed, sources=[visible, infrared], target_mask=mask
    ) == pytest.approx(1.0)
    assert (
        fusebench.score(
            "background_ssim", visible, sources=[visible, infrared], target_mask=mask, source=1
        )
        < 0.2
    )
    with pytest.raises(InputError, match="source=2"):
        fusebench.score(
            "background_ssim", visible, sources=[visible, infrared], target_mask=mask, source=2
        )


def test_bad_masks():
    image = np.zeros((20, 20))
    with pytest.raises(InputError, match="needs a target mask"):
        fusebench.score("target_contrast", image)
    with pytest.raises(InputError, match="differ in size"):
        fusebench.score("target_contrast", image, target_mask=np.ones((10, 10), bool))
    with pytest.raises(InputError, match="empty"):
        fusebench.score("target_contrast", image, target_mask=np.zeros((20, 20), bool))
    with pytest.raises(InputError, match="no background ring"):
        fusebench.score("target_contrast", image, target_mask=np.ones((20, 20), bool))
    with pytest.raises(InputError, match="needs the source images"):
        fusebench.score("background_ssim", image, target_mask=square_target((20, 20), (8, 12)))


def test_applicability():
    with_mask = Sample("a", [np.zeros((4, 4))] * 2, meta={"target_mask": np.ones((4, 4), bool)})
    without = Sample("b", [np.zeros((4, 4))] * 2)
    for name in ("target_contrast", "background_ssim"):
        assert is_applicable(METRICS.get(name), with_mask)
        assert not is_applicable(METRICS.get(name), without)
    assert is_applicable(METRICS.get("qabf"), without)
    assert not is_applicable(METRICS.get("ssim"), without)


@pytest.mark.slow
def test_context_enhancement_raises_contrast_and_keeps_the_background():
    """On irvis, context_enhance: contrast far above the visible image's, background SSIM above
    every MRA fusion's (the issue's check, through the metrics)."""
    for sample in fusebench.load_dataset("irvis", images=("camera", "motorcycle")):
        mask, visible = sample.target_mask, sample.sources[0]
        enhanced = fusebench.fuse(sample.sources, "context_enhance")
        assert fusebench.score(
            "target_contrast", enhanced, target_mask=mask
        ) > 10 * fusebench.score("target_contrast", visible, target_mask=mask)
        kept = fusebench.score(
            "background_ssim", enhanced, sources=sample.sources, target_mask=mask
        )
        for name in ("laplacian", "dwt", "steerable"):
            fused = fusebench.fuse(sample.sources, name)
            assert (
                kept
                > fusebench.score(
                    "background_ssim", fused, sources=sample.sources, target_mask=mask
                )
                + 0.02
            ), (sample.id, name)
