"""Perception-inspired metrics: qcb, qcv, vif, mef_ssim and their variants."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
from perceptual_inputs import case_images
from published import MEFB_TABLE_METHODS, mefb_table, vifb_values

import fusebench
from fusebench.metrics.features import FeatureCache
from fusebench.metrics.matlab import liu_normalise, matlab_rgb2gray_uint8, matlab_round
from fusebench.metrics.mef_ssim import _downsample
from fusebench.metrics.perceptual import _block_sums, _freqspace

ORACLES = json.loads((Path(__file__).parent / "data" / "perceptual_oracles.json").read_text())
VIFB_PAIR = "fight"
# pairs without saturated flat windows, where VIF's variance threshold meets round-off (docs)
MEFB_PAIRS = ("Door", "Chair")


def significant(value: float, digits: int = 5) -> float:
    """``value`` as the benchmarks' files hold it (dlmwrite: 5 significant digits)."""
    return float(f"{value:.{digits}g}")


# --- MATLAB helpers ------------------------------------------------------------------------------


def test_matlab_round_takes_halves_away_from_zero():
    values = np.array([0.5, 1.5, 2.5, -0.5, -2.5, 0.49999999999999994, 2.4])
    assert matlab_round(values).tolist() == [1, 2, 3, -1, -3, 0, 2]


def test_liu_normalise_stretches_and_rounds():
    image = np.array([[10.0, 20.0], [30.0, 110.0]])
    assert liu_normalise(image).tolist() == [[0, 26], [51, 255]]  # 25.5 → 26, 51 → 51
    zeros = np.zeros((2, 2))
    assert liu_normalise(zeros) is not zeros and not liu_normalise(zeros).any()


def test_liu_normalise_divisor_moves_rounding_halves():
    # max − min = 170: offset 1 is 1.5 exactly; /255 first (im2double) lands it below or above
    image = np.array([85.0, 86.0, 255.0])
    assert liu_normalise(image).tolist() == [0, 2, 255]
    assert liu_normalise(image, divisor=255.0)[1] in (1.0, 2.0)


def test_freqspace_matches_matlab_grid():
    # MATLAB: freqspace(6) = [-1 -2/3 -1/3 0 1/3 2/3], freqspace(5) = [-0.8 -0.4 0 0.4 0.8]
    assert np.allclose(np.fft.fftshift(_freqspace(6)), [-1, -2 / 3, -1 / 3, 0, 1 / 3, 2 / 3])
    assert np.allclose(np.fft.fftshift(_freqspace(5)), [-0.8, -0.4, 0, 0.4, 0.8])


def test_block_sums_zero_pad_partial_tiles():
    values = np.arange(1.0, 21.0).reshape(4, 5)
    sums = _block_sums(values, 3)
    assert sums.shape == (2, 2)
    assert sums[0, 0] == values[:3, :3].sum() and sums[1, 1] == values[3:, 3:].sum()


def test_downsample_is_two_by_two_mean_with_mirrored_edge():
    image = np.arange(15.0).reshape(3, 5)
    small = _downsample(image)
    assert small.shape == (2, 3)
    assert small[0, 0] == image[:2, :2].mean()
    assert small[1, 2] == image[2, 4]  # the last row and column mirror onto themselves


def test_rgb2gray_uint8_rounds_matlab_weights():
    pixel = np.array([[[200.0, 100.0, 50.0]]])
    expected = round(200 * 0.298936021293775 + 100 * 0.587043074451121 + 50 * 0.114020904255103)
    assert matlab_rgb2gray_uint8(pixel)[0, 0] == expected


# --- hand-checkable properties -------------------------------------------------------------------


@pytest.fixture
def pair():
    a, b, f = case_images(2, 70, 53, 1)
    return a, b, f


def test_perfect_copies_score_the_ideal(pair):
    a, _, _ = pair
    assert fusebench.score("qcv", a, sources=[a, a]) == 0.0
    assert fusebench.score("qcb", a, sources=[a, a]) == pytest.approx(1.0, abs=1e-12)
    # the desired patch's strength carries the code's +0.001, so not exactly 1
    assert fusebench.score("mef_ssim", a, sources=[a, a]) == pytest.approx(1.0, abs=1e-9)
    # VIF-P of an image against itself is 1 (g = 1, σ_v² at its floor)
    assert fusebench.score("vif:cddfuse", a, sources=[a, a]) == pytest.approx(2.0, abs=1e-6)


def test_qcb_qcv_ignore_affine_grey_changes(pair):
    # Liu's stretch to 0..255 removes gain and offset (up to the rounding of the stretch)
    a, b, f = pair
    for name in ("qcb", "qcv"):
        assert fusebench.score(name, 2 * f + 3, sources=[a, b]) == fusebench.score(
            name, f, sources=[a, b]
        )


def test_worse_fusion_scores_worse(pair):
    a, b, f = pair
    noisy = np.clip(f + np.random.default_rng(0).normal(0, 40, f.shape), 0, 255)
    assert fusebench.score("qcb", noisy, sources=[a, b]) < fusebench.score("qcb", f, sources=[a, b])
    assert fusebench.score("qcv", noisy, sources=[a, b]) > fusebench.score("qcv", f, sources=[a, b])
    for name in ("vif", "vif:cddfuse", "mef_ssim"):
        assert fusebench.score(name, noisy, sources=[a, b]) < fusebench.score(
            name, f, sources=[a, b]
        ), name


def test_variants_registered_with_inherited_contract():
    expected = {
        "qcb": {"default", "liu2012", "vifb", "mefb"},
        "qcv": {"default", "liu2012", "vifb", "mefb"},
        "vif": {"default", "mefb", "cddfuse"},
        "mef_ssim": {"default", "mefb"},
    }
    plugins = {}
    for plugin in fusebench.registry.METRICS:
        plugins.setdefault(plugin.name, {})[plugin.variant] = plugin
    for name, variants in expected.items():
        assert set(plugins[name]) == variants
        for plugin in plugins[name].values():
            assert plugin.meta["kind"] == "blind" and plugin.meta["summary"]
    assert plugins["qcv"]["mefb"].meta["direction"] == "lower"
    assert plugins["qcb"]["mefb"].meta["colour"] and not plugins["qcb"]["vifb"].meta["colour"]


def test_sources_features_computed_once(pair):
    a, b, f = pair
    cache = FeatureCache()
    for fused in (f, f[::-1].copy()):
        for name in ("qcb", "qcv", "vif", "vif:cddfuse", "mef_ssim"):
            fusebench.score(name, fused, sources=[a, b], features=cache)
    assert cache.computed["chen_blum_masked_contrast"] == 2
    assert cache.computed["chen_varshney_source"] == 2
    assert cache.computed["vif_levels"] == 4  # two sources and two fused images
    assert cache.computed["mef_ssim_desired"] == 3  # one stack, three scales


# --- oracles: the reference code's own numbers ---------------------------------------------------


@pytest.mark.parametrize("case", ORACLES["cases"], ids=lambda c: f"seed{c['seed']}")
def test_reference_code_values(case):
    a, b, f = case_images(case["seed"], case["height"], case["width"], case["channels"])
    for key, expected in case.items():
        if ":" in key:
            got = fusebench.score(key, f, sources=[a, b])
            assert got == pytest.approx(expected, rel=1e-10, abs=0), key


def _vifb_images(root: Path, pair: str, method: str):
    read = lambda path: fusebench.read_image(path, keep_channels=True)[0]  # noqa: E731
    sources = [read(root / "input" / band / f"{pair}.jpg") for band in ("VI", "IR")]
    return read(root / "output" / "fused_images" / f"{pair}_{method}.jpg"), sources


@pytest.mark.slow
@pytest.mark.parametrize("name,vifb_name", [("qcb", "Qcb"), ("qcv", "Qcv")])
def test_vifb_published_values(shared_data, name, vifb_name):
    root = shared_data / "VIFB-checkout"
    published = vifb_values(root, vifb_name)
    agree = total = 0
    cache = FeatureCache()
    for (pair, method), value in sorted(published.items())[::2]:  # half the methods
        fused_path = root / "output" / "fused_images" / f"{pair}_{method}.jpg"
        if pair != VIFB_PAIR or not fused_path.exists():
            continue
        fused, sources = _vifb_images(root, pair, method)
        got = fusebench.score(
            f"{name}:vifb", fused, sources=sources, colour="per-channel", features=cache
        )
        total += 1
        agree += significant(got) == value
    # SwinFusion's and YDTR's files were re-saved after VIFB scored them
    assert total >= 12 and agree >= total - 1


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,mefb_name", [("qcb", "Qcb"), ("qcv", "Qcv"), ("vif", "VIF"), ("mef_ssim", "MEF_SSIM")]
)
def test_mefb_published_table(shared_data, name, mefb_name):
    root = shared_data / "MEFB-subset"
    _, table = mefb_table(root)
    read = lambda path: fusebench.read_image(path, keep_channels=True)[0]  # noqa: E731
    checked = 0
    for pair in MEFB_PAIRS:
        folder = root / "input" / pair
        sources = [read(folder / f"{pair}_A.jpg"), read(folder / f"{pair}_B.jpg")]
        cache = FeatureCache()
        for method in MEFB_TABLE_METHODS[::3]:
            fused_path = next((root / "output" / "fused_images").glob(f"{pair}_{method}.*"))
            got = fusebench.score(f"{name}:mefb", read(fused_path), sources=sources, features=cache)
            assert significant(got) == table[pair, method, mefb_name], (pair, method)
            checked += 1
    assert checked == 2 * len(MEFB_TABLE_METHODS[::3])


@pytest.mark.slow
def test_mefb_vif_near_saturated_windows(shared_data):
    # Igloo has saturated flat windows: MATLAB's variance round-off there (~1e-10, Sheikh's
    # threshold) picks the source at some pixels; the table still agrees to 2e-4
    root = shared_data / "MEFB-subset"
    _, table = mefb_table(root)
    read = lambda path: fusebench.read_image(path, keep_channels=True)[0]  # noqa: E731
    folder = root / "input" / "Igloo"
    sources = [read(folder / "Igloo_A.jpg"), read(folder / "Igloo_B.jpg")]
    cache = FeatureCache()
    for method in MEFB_TABLE_METHODS[::4]:
        fused = read(next((root / "output" / "fused_images").glob(f"Igloo_{method}.*")))
        got = fusebench.score("vif:mefb", fused, sources=sources, features=cache)
        assert got == pytest.approx(table["Igloo", method, "VIF"], rel=2e-4), method


# --- speed ---------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name", ["qcb", "qcv", "vif", "vif:cddfuse", "mef_ssim"])
def test_speed_with_cached_sources(name):
    rng = np.random.default_rng(5)
    sources = [np.round(rng.uniform(0, 255, (576, 768))) for _ in range(2)]
    cache = FeatureCache()
    fusebench.score(name, (sources[0] + sources[1]) / 2, sources=sources, features=cache)
    fused = np.round((sources[0] + 3 * sources[1]) / 4)
    start = time.perf_counter()
    fusebench.score(name, fused, sources=sources, features=cache)
    elapsed = time.perf_counter() - start
    # the target is 50 ms on an idle core (docs/metrics.md has the measurements); this bound
    # leaves room for a loaded machine and still fails for any per-pixel Python loop
    assert elapsed < 2.0, f"{name}: {elapsed * 1e3:.0f} ms"
    assert math.isfinite(fusebench.score(name, fused, sources=sources, features=cache))
