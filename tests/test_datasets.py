"""Generated datasets (docs/datasets.md): bars, multifocus, irvis, distortions."""

import numpy as np
import pytest
from scipy import ndimage

import fusebench
from fusebench.color import luminance
from fusebench.datasets.bundled import BUNDLED_IMAGES, bundled_image, motorcycle_disparity
from fusebench.datasets.common import fit_to_size
from fusebench.datasets.distortions import DISTORTIONS, rmse
from fusebench.errors import ImageReadError, ParameterError, UnknownNameError

SMALL = 64


def assert_8bit(image):
    assert image.dtype == np.float64
    assert np.array_equal(image, np.round(image))
    assert image.min() >= 0 and image.max() <= 255


def all_images(sample):
    images = list(sample.sources) + [v for v in sample.meta.get("candidates", {}).values()]
    return images + ([sample.reference] if sample.reference is not None else [])


def assert_identical(first, second):
    assert [s.id for s in first] == [s.id for s in second]
    for a, b in zip(first, second):
        assert all(np.array_equal(x, y) for x, y in zip(all_images(a), all_images(b)))


def test_every_bundled_image_loads_offline():
    for name in BUNDLED_IMAGES:
        image = bundled_image(name)
        assert image.dtype == np.uint8 and image.ndim in (2, 3), name
    assert bundled_image("motorcycle").shape[:2] == motorcycle_disparity().shape
    assert np.isfinite(motorcycle_disparity()).all()


def test_bars_are_the_toy_pair():
    (sample,) = fusebench.load_dataset("bars")
    horizontal, vertical = sample.sources
    assert horizontal.shape == (128, 128) and sample.data_range == 255
    expected = np.zeros((128, 128))
    expected[56:72, 16:112] = 255  # 16 px thick, middle three quarters, square ends
    assert np.array_equal(horizontal, expected)
    assert np.array_equal(vertical, expected.T)
    assert np.array_equal(sample.reference, np.maximum(horizontal, vertical))
    assert sample.reference[64, 64] == 255 and sample.reference[64, 10] == 0
    assert sample.reference[10, 64] == 0 and sample.reference[20, 20] == 0
    assert sample.source_names == ("horizontal", "vertical")


def test_bars_noise_is_seeded():
    first = fusebench.load_dataset("bars", size=32, noise=5.0, seed=1)
    assert_identical(first, fusebench.load_dataset("bars", size=32, noise=5.0, seed=1))
    other = fusebench.load_dataset("bars", size=32, noise=5.0, seed=2)
    assert not np.array_equal(first[0].sources[0], other[0].sources[0])
    assert_8bit(first[0].sources[0])
    assert np.array_equal(first[0].reference, fusebench.load_dataset("bars", size=32)[0].reference)


@pytest.mark.parametrize("mask", ["halves", "blobs", "depth"])
@pytest.mark.parametrize("blur", ["gaussian", "disk"])
def test_multifocus_sources_are_sharp_where_the_focus_map_says(mask, blur):
    samples = fusebench.load_dataset(
        "multifocus", images=("camera", "motorcycle"), size=SMALL, mask=mask, blur=blur
    )
    assert [s.id for s in samples] == [f"camera/{mask}", f"motorcycle/{mask}"]
    for sample in samples:
        focus = sample.meta["focus_map"]
        near, far = sample.sources
        assert focus.shape == (SMALL, SMALL) and 0.2 < focus.mean() < 0.8
        assert np.array_equal(near[focus], sample.reference[focus])
        assert np.array_equal(far[~focus], sample.reference[~focus])
        assert np.abs(far[focus] - sample.reference[focus]).mean() > 0.5
        assert np.abs(near[~focus] - sample.reference[~focus]).mean() > 0.5
        for image in all_images(sample):
            assert_8bit(image)
            assert image.shape == (SMALL, SMALL)
        assert sample.data_range == 255


def test_multifocus_is_deterministic_and_blobs_follow_the_seed():
    params = dict(images=("coins",), size=SMALL, mask="blobs")
    first = fusebench.load_dataset("multifocus", **params, seed=3)
    assert_identical(first, fusebench.load_dataset("multifocus", **params, seed=3))
    other = fusebench.load_dataset("multifocus", **params, seed=4)
    assert not np.array_equal(first[0].meta["focus_map"], other[0].meta["focus_map"])
    halves = fusebench.load_dataset("multifocus", images=("coins",), size=SMALL)[0].meta[
        "focus_map"
    ]
    assert halves[:, : SMALL // 2].all() and not halves[:, SMALL // 2 :].any()


def test_multifocus_depth_uses_the_motorcycle_disparity():
    (sample,) = fusebench.load_dataset("multifocus", mask="depth", size=SMALL, sigma=3.0)
    assert sample.id == "motorcycle/depth" and sample.source_names == ("near", "far")
    disparity = fit_to_size(motorcycle_disparity(), SMALL)
    assert np.array_equal(sample.meta["disparity"], disparity)
    split = np.median(disparity)
    assert sample.meta["split_disparity"] == split
    assert np.array_equal(sample.meta["focus_map"], disparity >= split)
    near_blur, far_blur = sample.meta["blur_strength"]
    # blur linear in the disparity distance from each in-focus range; the largest is sigma
    gain = 3.0 / max(split - disparity.min(), disparity.max() - split)
    assert np.allclose(near_blur, gain * np.maximum(split - disparity, 0))
    assert np.allclose(far_blur, gain * np.maximum(disparity - split, 0))
    assert max(near_blur.max(), far_blur.max()) == pytest.approx(3.0)
    assert sample.meta["focus_disparity"][0] > split > sample.meta["focus_disparity"][1]


def test_multifocus_from_a_user_folder(tmp_path):
    rng = np.random.default_rng(0)
    fusebench.write_image(tmp_path / "grey.png", rng.integers(0, 256, (50, 70)).astype(float))
    fusebench.write_image(tmp_path / "rgb.png", rng.integers(0, 256, (40, 40, 3)).astype(float))
    samples = fusebench.load_dataset("multifocus", folder=str(tmp_path), size=32)
    assert [s.id for s in samples] == ["grey/halves", "rgb/halves"]
    assert all(s.reference.shape == (32, 32) for s in samples)
    colour = fusebench.load_dataset(
        "multifocus", folder=str(tmp_path), images=("rgb",), size=0, colour=True
    )
    assert [s.id for s in colour] == ["rgb/halves"]
    stored, _ = fusebench.read_image(tmp_path / "rgb.png")
    assert np.array_equal(colour[0].reference, stored)  # native size and colour kept exactly
    with pytest.raises(UnknownNameError, match="valid: grey, rgb"):
        fusebench.load_dataset("multifocus", folder=str(tmp_path), images=("nope",))
    with pytest.raises(ImageReadError, match="no such folder"):
        fusebench.load_dataset("multifocus", folder=str(tmp_path / "missing"))


def test_colour_references_stay_rgb_when_asked():
    grey, colour = (
        fusebench.load_dataset("multifocus", images=("astronaut",), size=SMALL, colour=flag)[0]
        for flag in (False, True)
    )
    assert grey.reference.shape == (SMALL, SMALL)
    assert colour.reference.shape == colour.sources[0].shape == (SMALL, SMALL, 3)
    focus = colour.meta["focus_map"]
    assert np.array_equal(colour.sources[0][focus], colour.reference[focus])


def test_irvis_targets_are_warm_in_infrared_and_dark_in_visible():
    samples = fusebench.load_dataset("irvis", size=SMALL * 2)
    assert [s.id for s in samples] == ["camera", "motorcycle", "brick", "rocket"]
    for sample in samples:
        visible, infrared = sample.sources
        target = sample.meta["target_mask"]
        assert sample.source_names == ("visible", "infrared") and sample.reference is None
        assert 0.02 < target.mean() < 0.2
        assert infrared[target].mean() > infrared[~target].mean() + 80
        assert np.percentile(infrared[target], 10) > np.percentile(infrared[~target], 99)
        assert visible[target].mean() < 0.5 * visible.mean()
        assert visible[target].mean() < 0.5 * sample.meta["scene"][target].mean()
        for image in sample.sources:
            assert_8bit(image)
            assert image.shape == (SMALL * 2, SMALL * 2)
    listing = {d["name"]: d for d in fusebench.list_datasets()}
    assert listing["irvis"]["has_reference"] is False


def test_irvis_is_seeded():
    params = dict(images=("camera",), size=SMALL, targets=3)
    first = fusebench.load_dataset("irvis", **params)
    assert_identical(first, fusebench.load_dataset("irvis", **params))
    other = fusebench.load_dataset("irvis", **params, seed=1)
    assert not np.array_equal(first[0].meta["target_mask"], other[0].meta["target_mask"])
    assert ndimage.label(first[0].meta["target_mask"])[1] == 3


def test_distortions_reach_the_target_rmse():
    samples = fusebench.load_dataset("distortions", images=("camera", "astronaut"), size=96)
    for sample in samples:
        assert (
            list(sample.meta["candidates"])
            == list(DISTORTIONS)
            == [
                "salt_pepper",
                "gaussian_noise",
                "speckle",
                "mean_shift",
                "contrast_stretch",
                "gaussian_blur",
                "jpeg",
            ]
        )
        assert sample.sources == [] and sample.meta["target_rmse"] == 11.0
        reference = sample.reference
        assert np.array_equal(
            reference, np.round(luminance(fit_to_size(bundled_image(sample.id), 96)))
        )
        for name, image in sample.meta["candidates"].items():
            assert_8bit(image)
            achieved = sample.meta["rmse"][name]
            assert achieved == rmse(image, reference)
            assert sample.meta["parameter"][name][0] == DISTORTIONS[name].parameter
            if name != "jpeg":
                assert achieved == pytest.approx(11.0, rel=0.02), name
        quality = sample.meta["parameter"]["jpeg"][1]
        render = DISTORTIONS["jpeg"].renderer(reference, None)
        errors = {q: abs(rmse(render(q), reference) - 11.0) for q in range(1, 101)}
        assert errors[quality] == min(errors.values())


def test_distortions_other_target_seed_and_colour():
    params = dict(images=("coins",), size=128)  # salt & pepper moves the RMSE in whole pixels
    first = fusebench.load_dataset("distortions", **params, target_rmse=6.0)
    assert_identical(first, fusebench.load_dataset("distortions", **params, target_rmse=6.0))
    rmses = first[0].meta["rmse"]
    assert all(rmses[n] == pytest.approx(6.0, rel=0.02) for n in DISTORTIONS if n != "jpeg")
    other = fusebench.load_dataset("distortions", **params, target_rmse=6.0, seed=5)[0]
    for name in ("salt_pepper", "gaussian_noise", "speckle"):  # mean_shift: dither moot at 6.0
        assert not np.array_equal(first[0].meta["candidates"][name], other.meta["candidates"][name])
    for name in ("contrast_stretch", "gaussian_blur", "jpeg"):
        assert np.array_equal(first[0].meta["candidates"][name], other.meta["candidates"][name])
    (colour,) = fusebench.load_dataset("distortions", images=("chelsea",), size=SMALL, colour=True)
    assert all(image.shape == (SMALL, SMALL, 3) for image in colour.meta["candidates"].values())
    assert colour.meta["rmse"]["gaussian_noise"] == pytest.approx(11.0, rel=0.02)


@pytest.mark.parametrize("name", [n for n in DISTORTIONS if n != "jpeg"])
def test_each_tuned_distortion_is_monotone_in_its_parameter(name):
    reference = np.round(fit_to_size(bundled_image("camera"), 48))
    render = DISTORTIONS[name].renderer(reference, np.random.default_rng(0))
    grid = np.linspace(0, 0.3 if name == "salt_pepper" else 3.0, 40)
    errors = [rmse(render(value), reference) for value in grid]
    assert errors[0] == 0 and np.all(np.diff(errors) >= -1e-12)


def test_unknown_choices_list_the_valid_values():
    with pytest.raises(ParameterError, match="'halves', 'blobs', 'depth'"):
        fusebench.load_dataset("multifocus", mask="stripes")
    with pytest.raises(ParameterError, match="'gaussian', 'disk'"):
        fusebench.load_dataset("multifocus", blur="box")
    for dataset in ("multifocus", "irvis", "distortions"):
        with pytest.raises(UnknownNameError, match="valid: aero, ascent, astronaut"):
            fusebench.load_dataset(dataset, images=("lena",))
    with pytest.raises(ParameterError, match="seed"):
        fusebench.load_dataset("multifocus", mask="blobs", seed=-1, size=SMALL)
