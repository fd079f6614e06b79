"""The public API: fuse and score validate their input and apply the colour policy."""

import numpy as np
import pytest

import fusebench
from fusebench.color import luminance, rgb_to_ycbcr
from fusebench.errors import InputError, UnknownNameError

rng = np.random.default_rng(7)


def test_fuse_rejects_bad_sources():
    good = np.zeros((32, 32))
    with pytest.raises(InputError, match="at least 2"):
        fusebench.fuse([], "laplacian")
    with pytest.raises(InputError, match="differ in size"):
        fusebench.fuse([good, np.zeros((32, 31))], "laplacian")
    with pytest.raises(InputError, match="NaN"):
        fusebench.fuse([good, np.full((32, 32), np.nan)], "laplacian")
    with pytest.raises(InputError, match="too small for 4 levels"):
        fusebench.fuse([np.zeros((8, 8))] * 2, "laplacian", levels=4)
    with pytest.raises(
        UnknownNameError,
        match="unknown algorithm 'lapalcian'; did you mean laplacian\\? valid: .*laplacian",
    ):
        fusebench.fuse([good, good], "lapalcian")
    with pytest.raises(UnknownNameError, match="unknown parameter"):
        fusebench.fuse([good, good], "laplacian", level=3)


def test_colour_and_grey_fusion_keeps_the_colour():
    visible = rng.integers(0, 256, (40, 48, 3)).astype(float)
    infrared = rng.integers(0, 256, (40, 48)).astype(float)
    fused = fusebench.fuse([visible, infrared], "average")
    assert fused.shape == (40, 48, 3)
    # the luminance is the average of the luminances, the chrominance the visible image's
    np.testing.assert_allclose(luminance(fused), (luminance(visible) + infrared) / 2, atol=1e-9)
    np.testing.assert_allclose(
        rgb_to_ycbcr(fused)[..., 1:], rgb_to_ycbcr(visible)[..., 1:], atol=1e-9
    )


def test_fused_output_is_float64_and_raw():
    a = np.full((16, 16), 250.0)
    b = np.full((16, 16), 255.0)
    fused = fusebench.fuse([a, b], "average")
    assert fused.dtype == np.float64
    np.testing.assert_allclose(fused, 252.5)  # not rounded: the raw output is kept


def test_score_checks_what_the_metric_needs():
    image = rng.integers(0, 256, (24, 24)).astype(float)
    with pytest.raises(InputError, match="needs a reference"):
        fusebench.score("rmse", image)
    with pytest.raises(InputError, match="differ in shape"):
        fusebench.score("rmse", image, reference=image[:-1])
    with pytest.raises(InputError, match="fused image: contains"):
        fusebench.score("rmse", np.full((4, 4), np.inf), reference=np.zeros((4, 4)))
    with pytest.raises(InputError, match="data_range"):
        fusebench.score("psnr", image, reference=image, data_range=0)
    assert fusebench.score("rmse", image, reference=image) == 0.0


def test_score_uses_luminance_for_colour():
    colour = rng.integers(0, 256, (24, 24, 3)).astype(float)
    grey = luminance(colour)
    assert fusebench.score("rmse", colour, reference=grey) == pytest.approx(0.0, abs=1e-12)


def test_load_dataset_validates_parameters():
    with pytest.raises(UnknownNameError, match="unknown dataset 'nope'"):
        fusebench.load_dataset("nope")
    with pytest.raises(UnknownNameError, match="unknown parameter"):
        fusebench.load_dataset("bars", colour="red")
    samples = fusebench.load_dataset("bars", size=32)
    assert samples[0].reference is not None and len(samples[0].sources) == 2


def test_the_version_is_pyproject_s():
    from importlib import metadata
    from pathlib import Path

    from fusebench.bench.suite import tomllib

    project = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]
    assert fusebench.__version__ == metadata.version("fusebench") == project["version"]
