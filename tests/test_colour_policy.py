"""The colour option of score(): BT.601 luminance, or per channel as VIFB's/MEFB's MATLAB code."""

from pathlib import Path

import numpy as np
import pytest

import fusebench
from fusebench import cli
from fusebench.color import COLOUR_MODES, MATLAB_GREY_WEIGHTS, luminance
from fusebench.images import read_image, write_image
from fusebench.metrics.features import FeatureCache

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

VIFB = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "VIFB-checkout"
# the weights MATLAB's rgb2gray prints (format long) for double data
MATLAB_WEIGHTS_PRINTED = (0.298936021293775, 0.587043074451121, 0.114020904255103)


def smooth_colour(rng, shape=(40, 36)):
    """A colour image with structure (smoothed noise plus a ramp), values in 0–255."""
    base = rng.normal(size=(*shape, 3))
    for axis in (0, 1):
        base = (base + np.roll(base, 1, axis) + np.roll(base, -1, axis)) / 3
    ramp = np.linspace(0, 1, shape[1])[None, :, None] * np.array([40.0, 10.0, -30.0])
    return np.clip(128 + 60 * base + ramp, 0, 255).round()


@pytest.fixture
def images():
    rng = np.random.default_rng(11)
    visible = smooth_colour(rng)
    infrared = smooth_colour(rng)[..., 1]
    fused = np.clip(
        0.6 * visible + 0.4 * infrared[..., None] + rng.normal(0, 4, visible.shape), 0, 255
    ).round()
    return {"visible": visible, "infrared": infrared, "fused": fused}


def test_matlab_weights_are_rgb2grays():
    assert MATLAB_GREY_WEIGHTS == pytest.approx(MATLAB_WEIGHTS_PRINTED, abs=1e-15)
    assert tuple(MATLAB_GREY_WEIGHTS) != (0.299, 0.587, 0.114)


def test_per_channel_colour_fused_is_the_mean_of_channel_scores(images):
    fused, visible, infrared = images["fused"], images["visible"], images["infrared"]
    per_channel = fusebench.score(
        "qabf:hong2007", fused, sources=[visible, infrared], colour="per-channel"
    )
    channels = [
        fusebench.score("qabf:hong2007", fused[..., k], sources=[visible[..., k], infrared])
        for k in range(3)
    ]
    assert len(set(channels)) == 3  # the channels do score differently
    assert per_channel == pytest.approx(sum(channels) / 3, rel=1e-12)
    luminance_score = fusebench.score("qabf:hong2007", fused, sources=[visible, infrared])
    assert abs(per_channel - luminance_score) > 1e-4


@pytest.mark.parametrize("metric", ["rmse", "psnr"])
def test_per_channel_reference_metric(images, metric):
    fused, reference = images["fused"], images["visible"]
    per_channel = fusebench.score(metric, fused, reference=reference, colour="per-channel")
    channels = [
        fusebench.score(metric, fused[..., k], reference=reference[..., k]) for k in range(3)
    ]
    assert per_channel == pytest.approx(np.mean(channels), rel=1e-12)
    # a grey reference is compared with every channel as it is
    grey_reference = images["infrared"]
    per_channel = fusebench.score(metric, fused, reference=grey_reference, colour="per-channel")
    channels = [fusebench.score(metric, fused[..., k], reference=grey_reference) for k in range(3)]
    assert per_channel == pytest.approx(np.mean(channels), rel=1e-12)


def test_grey_fused_and_colour_source_use_matlab_rgb2gray(images):
    visible, infrared = images["visible"], images["infrared"]
    fused = luminance(images["fused"]).round()
    by_hand = sum(w * visible[..., k] for k, w in enumerate(MATLAB_WEIGHTS_PRINTED))
    expected = fusebench.score("qabf:hong2007", fused, sources=[by_hand, infrared])
    value = fusebench.score(
        "qabf:hong2007", fused, sources=[visible, infrared], colour="per-channel"
    )
    assert value == pytest.approx(expected, rel=1e-9)
    bt601 = fusebench.score("qabf:hong2007", fused, sources=[visible, infrared])
    assert bt601 == fusebench.score("qabf:hong2007", fused, sources=[luminance(visible), infrared])
    assert abs(value - bt601) > 1e-6
    # and for a colour reference of a grey fused image
    rmse = fusebench.score("rmse", fused, reference=visible, colour="per-channel")
    assert rmse == pytest.approx(np.sqrt(np.mean((fused - by_hand) ** 2)), rel=1e-12)
    assert rmse != pytest.approx(np.sqrt(np.mean((fused - luminance(visible)) ** 2)), rel=1e-9)


def test_equal_channel_colour_scores_as_grey_in_luminance_mode(images):
    infrared, fused = images["infrared"], luminance(images["fused"]).round()
    as_rgb = np.dstack([infrared] * 3)
    fused_rgb = np.dstack([fused] * 3)
    visible = images["visible"]
    assert fusebench.score(
        "qabf:hong2007", fused_rgb, sources=[visible, as_rgb]
    ) == fusebench.score("qabf:hong2007", fused, sources=[visible, infrared])
    assert fusebench.score("rmse", fused_rgb, reference=as_rgb) == fusebench.score(
        "rmse", fused, reference=infrared
    )
    # the plain BT.601 weighted sum is not exact, which is why equal channels are special
    assert not np.array_equal(luminance(as_rgb), infrared)


def test_per_channel_does_not_collapse_an_equal_channel_fused_image(images):
    visible, infrared = images["visible"], images["infrared"]
    fused = luminance(images["fused"]).round()
    as_rgb = np.dstack([fused] * 3)
    per_channel = fusebench.score(
        "qabf:hong2007", as_rgb, sources=[visible, infrared], colour="per-channel"
    )
    as_grey = fusebench.score(
        "qabf:hong2007", fused, sources=[visible, infrared], colour="per-channel"
    )
    channels = [
        fusebench.score("qabf:hong2007", fused, sources=[visible[..., k], infrared])
        for k in range(3)
    ]
    assert per_channel == pytest.approx(np.mean(channels), rel=1e-12)
    assert abs(per_channel - as_grey) > 1e-6


@pytest.mark.parametrize("bad", ["rgb", "Luminance", "", None])
def test_invalid_colour_names_the_valid_values(images, bad):
    with pytest.raises(fusebench.ParameterError) as caught:
        fusebench.score("rmse", images["fused"], reference=images["visible"], colour=bad)
    message = str(caught.value)
    assert "\n" not in message
    assert all(f"'{mode}'" in message for mode in COLOUR_MODES)


def test_per_channel_views_come_through_the_cache(images):
    visible, infrared = images["visible"], images["infrared"]
    other_fused = np.clip(images["fused"][::-1] * 0.5 + visible * 0.5, 0, 255).round()
    cache = FeatureCache()
    for fused in (images["fused"], other_fused):
        for _ in range(2):  # e.g. two metrics sharing the gradients
            fusebench.score(
                "qabf:hong2007",
                fused,
                sources=[visible, infrared],
                colour="per-channel",
                features=cache,
            )
    # one gradient field per distinct grey image: 3 visible channels, the infrared image, 3
    # channels of each fused image
    assert cache.computed["sobel_gradients"] == 3 + 1 + 2 * 3
    assert cache.computed["channel"] == 3 + 2 * 3
    # plain qabf uses another Sobel boundary scheme: its own gradients, again once per image
    for fused in (images["fused"], other_fused):
        fusebench.score(
            "qabf", fused, sources=[visible, infrared], colour="per-channel", features=cache
        )
    assert cache.computed["sobel_gradients"] == 2 * (3 + 1 + 2 * 3)
    assert cache.computed["channel"] == 3 + 2 * 3
    # the same array object for the same content, even from a copy of the image
    first = cache.view("channel", lambda image, index: image[..., index], visible.copy(), index=0)
    again = cache.view("channel", lambda image, index: image[..., index], visible, index=0)
    assert first is again and not first.flags.writeable
    assert cache.computed["channel"] == 3 + 2 * 3


def test_grey_reductions_come_through_the_cache(images):
    visible, infrared = images["visible"], images["infrared"]
    cache = FeatureCache()
    for fused in (luminance(images["fused"]).round(), infrared.copy() * 0.9):
        for colour in COLOUR_MODES:
            fusebench.score(
                "qabf:hong2007", fused, sources=[visible, infrared], colour=colour, features=cache
            )
    # the visible image reduced twice (BT.601, MATLAB) whatever the fused images
    assert cache.computed["grey"] == 2
    assert cache.computed["sobel_gradients"] == 2 + 1 + 2


def test_colour_metrics_get_the_images_unchanged(images):
    from fusebench.registry import register_metric

    seen = []

    @register_metric("t_colour_spy", direction="lower", kind="reference", colour=True)
    def spy(fused, reference):
        seen.append((fused.shape, reference.shape))
        return 0.0

    for colour in COLOUR_MODES:
        fusebench.score("t_colour_spy", images["fused"], reference=images["visible"], colour=colour)
    assert seen == [(images["fused"].shape, images["visible"].shape)] * 2


def test_read_image_keep_channels(tmp_path, images):
    grey = images["infrared"]
    path = write_image(tmp_path / "grey_as_rgb.png", np.dstack([grey] * 3))
    collapsed, data_range = read_image(path)
    kept, kept_range = read_image(path, keep_channels=True)
    assert collapsed.shape == grey.shape and np.array_equal(collapsed, grey)
    assert kept.shape == (*grey.shape, 3) and all(
        np.array_equal(kept[..., k], grey) for k in range(3)
    )
    assert data_range == kept_range == 255.0
    # a grey file stays grey
    assert read_image(write_image(tmp_path / "grey.png", grey), keep_channels=True)[0].ndim == 2


def test_cli_per_channel_prints_the_api_value(tmp_path, capsys, images):
    fused_grey = luminance(images["fused"]).round()
    paths = {
        "f": write_image(tmp_path / "f.png", np.dstack([fused_grey] * 3)),
        "a": write_image(tmp_path / "a.png", images["visible"]),
        "b": write_image(tmp_path / "b.png", images["infrared"]),
    }
    argv = ["score", "qabf:hong2007", "--fused", paths["f"], "--sources", paths["a"], paths["b"]]
    values = {}
    for colour in COLOUR_MODES:
        assert cli.main([str(arg) for arg in [*argv, "--colour", colour]]) == 0
        values[colour] = float(capsys.readouterr().out)
    fused, _ = read_image(paths["f"], keep_channels=True)
    assert fused.ndim == 3
    expected = fusebench.score(
        "qabf:hong2007",
        fused,
        sources=[images["visible"], images["infrared"]],
        colour="per-channel",
    )
    assert values["per-channel"] == expected
    assert values["luminance"] == fusebench.score(
        "qabf:hong2007", fused_grey, sources=[images["visible"], images["infrared"]]
    )
    assert values["per-channel"] != values["luminance"]


def test_cli_rejects_an_unknown_colour(tmp_path, capsys, images):
    path = write_image(tmp_path / "f.png", images["fused"])
    code = cli.main(
        ["score", "rmse", "--fused", str(path), "--reference", str(path), "--colour", "rgb"]
    )
    assert code == 2
    assert "per-channel" in capsys.readouterr().err


def test_per_channel_matches_vifb_published_qabf():
    """VIFB's MATLAB Qabf of every method's fused image of three pairs (metricsQabf.m)."""
    if not (VIFB / "input").is_dir() or not (VIFB / "output").is_dir():
        pytest.skip(f"VIFB checkout not present at {VIFB}")
    samples = {s.id: s for s in fusebench.load_dataset("vifb", root=str(VIFB / "input"))}
    errors, luminance_errors = [], []
    for pair in ("carLight", "carShadow", "carWhite"):
        sample, cache = samples[pair], FeatureCache()
        for path in sorted((VIFB / "output" / "fused_images").glob(f"{pair}_*.jpg")):
            method = path.stem[len(pair) + 1 :]
            published = VIFB / "output" / "evaluation_metrics_single" / f"{pair}_{method}_Qabf.txt"
            if not published.is_file():
                continue
            expected = float(published.read_text().split()[0])
            fused, data_range = read_image(path, keep_channels=True)
            value = fusebench.score(
                "qabf:hong2007",
                fused,
                sources=sample.sources,
                data_range=data_range,
                colour="per-channel",
                features=cache,
            )
            errors.append(abs(value - expected) / abs(expected))
            if method == "ADF":  # the default policy does not reproduce VIFB's numbers
                grey = fusebench.score(
                    "qabf:hong2007",
                    fused,
                    sources=sample.sources,
                    data_range=data_range,
                    features=cache,
                )
                luminance_errors.append(abs(grey - expected) / abs(expected))
    assert len(errors) >= 60
    # SwinFusion and YDTR re-saved some fused images after VIFB scored them (e.g. carShadow)
    assert np.mean(np.array(errors) <= 1e-3) >= 0.95
    assert np.median(errors) < 1e-4
    assert max(luminance_errors) > 1e-3
