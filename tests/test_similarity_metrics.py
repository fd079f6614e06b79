"""Similarity of the fused image to the sources (psnr/mse/rmse/ssim_sources, cc, scd), ce, and the
vifb/cddfuse variants of mi_qu."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from benchmark_samples import mefb_mismatches, vifb_mismatches
from evaluator_inputs import generated_triple, matlab_case, real_triple

from fusebench import score
from fusebench.errors import InputError
from fusebench.metrics.features import FeatureCache

EVALUATOR = json.loads((Path(__file__).parent / "data" / "cddfuse_evaluator.json").read_text())
OCTAVE = json.loads((Path(__file__).parent / "data" / "vifb_octave.json").read_text())
EVALUATOR_NAMES = {
    "MI": "mi_qu:cddfuse",
    "MSE": "mse_sources:cddfuse",
    "CC": "cc:cddfuse",
    "PSNR": "psnr_sources:cddfuse",
    "SCD": "scd:cddfuse",
    "SSIM": "ssim_sources:cddfuse",
}


def value(metric, fused, sources, **kwargs):
    as_float = lambda image: np.asarray(image, dtype=np.float64)  # noqa: E731
    return score(metric, as_float(fused), sources=[as_float(s) for s in sources], **kwargs)


def flat(level, shape=(16, 16)):
    return np.full(shape, float(level))


# --- hand-computed values ------------------------------------------------------------------------


def test_errors_against_the_sources():
    fused, sources = flat(0), [flat(1), flat(3)]
    assert value("mse_sources", fused, sources) == 5.0  # (1 + 9)/2
    assert value("rmse_sources", fused, sources) == 2.0  # (1 + 3)/2
    assert value("psnr_sources", fused, sources) == pytest.approx(10 * math.log10(255**2 / 5))
    # VIFB's "mse" per source is √(Σ d²)/(MN): √256/256 and √(9·256)/256
    assert value("rmse_sources:vifb", fused, sources) == pytest.approx((16 + 48) / 256 / 2)
    assert value("psnr_sources:vifb", fused, sources) == pytest.approx(
        20 * math.log10(255 / math.sqrt(0.125))
    )
    assert value("psnr_sources:mefb", fused, sources) == value("psnr_sources:vifb", fused, sources)
    # the evaluator's peak is max(F), not L
    assert value("psnr_sources:cddfuse", flat(10), [flat(11), flat(13)]) == pytest.approx(
        10 * math.log10(100 / 5), rel=1e-6
    )
    assert value("psnr_sources", flat(4), [flat(4), flat(4)]) == math.inf


def test_ssim_sources_is_the_mean_of_the_metric_ssim():
    rng = np.random.default_rng(3)
    first, second = (np.round(rng.uniform(0, 255, (30, 40))) for _ in range(2))
    fused = np.round((first + second) / 2)
    each = [score("ssim", fused, reference=s) for s in (first, second)]
    assert value("ssim_sources", fused, [first, second]) == pytest.approx(np.mean(each), rel=1e-13)
    assert value("ssim_sources:vifb", fused, [first, second]) == pytest.approx(sum(each), rel=1e-13)
    assert value("ssim_sources", first, [first, first]) == pytest.approx(1.0)
    assert value("ssim_sources:cddfuse", first, [first, first]) == pytest.approx(2.0)


def test_ssim_sources_takes_the_moments_from_the_cache():
    rng = np.random.default_rng(4)
    sources = [rng.uniform(0, 255, (24, 24)) for _ in range(2)]
    features = FeatureCache()
    for _ in range(3):
        fused = rng.uniform(0, 255, (24, 24))
        for metric in ("ssim_sources", "qy"):
            score(metric, fused, sources=sources, features=features)
    # each source's moments once per sample, each fused image's once, shared by the two metrics
    assert features.computed["window_moments"] == 2 + 3


def test_correlations():
    ramp = np.arange(64.0).reshape(8, 8)
    assert value("cc", ramp, [ramp, 2 * ramp + 1]) == pytest.approx(1.0)
    assert value("cc", ramp, [ramp, -ramp]) == pytest.approx(0.0, abs=1e-15)
    assert value("cc", ramp, [ramp, flat(3, (8, 8))]) == pytest.approx(0.5)  # constant: 0
    assert math.isnan(value("cc:cddfuse", ramp, [ramp, flat(3, (8, 8))]))  # the evaluator: NaN


def test_scd_of_the_sum_of_the_sources_is_two():
    rng = np.random.default_rng(5)
    first, second = rng.uniform(0, 100, (20, 20)), rng.uniform(0, 100, (20, 20))
    # F − S_2 = S_1 and F − S_1 = S_2: both correlations are 1
    assert value("scd", first + second, [first, second]) == pytest.approx(2.0)
    assert value("scd:cddfuse", first + second, [first, second]) == pytest.approx(2.0, rel=1e-6)
    # F = S_1 leaves F − S_1 constant (term 0) and F − S_2 = S_1 − S_2
    expected = np.corrcoef((first - second).ravel(), first.ravel())[0, 1]
    assert value("scd", first, [first, second]) == pytest.approx(expected)
    with pytest.raises(InputError, match="two sources"):
        value("scd", first, [first, second, first])


def test_cross_entropy_by_hand():
    source = np.array([[0.0, 0.0, 1.0, 1.0]])
    fused = np.array([[0.0, 1.0, 1.0, 1.0]])
    expected = 0.5 * math.log2(0.5 / 0.25) + 0.5 * math.log2(0.5 / 0.75)
    for metric in ("ce", "ce:vifb", "ce:mefb"):
        assert value(metric, fused, [source, source]) == pytest.approx(expected)
    # the same distribution, pixels permuted: 0
    assert value("ce", fused[:, ::-1], [fused, fused]) == 0.0
    # a level F lacks is skipped rather than infinite
    assert math.isfinite(value("ce", flat(1, (1, 4)), [source, source]))


def test_cross_entropy_vifb_rounds_as_matlabs_uint8_rgb2gray():
    source = np.array([[0.4, 0.5, 1.49, 2.5]])  # → 0, 1, 1, 3 (half away from zero)
    fused = np.array([[0.0, 1.0, 1.0, 3.0]])
    assert value("ce:vifb", fused, [source, source]) == 0.0


def test_mi_variants_bin_differently():
    halves = np.zeros((16, 16))
    halves[:, 8:] = 100.0
    # identical two-level images: MI = H = ln 2 per source in nats
    for metric in ("mi_qu:vifb", "mi_qu:cddfuse", "mi_qu:nats"):
        assert value(metric, halves, [halves, halves]) == pytest.approx(2 * math.log(2))
    # VIFB stretches each image to 0…255 first: a narrow-range copy is still determined by F
    narrow = np.where(halves > 0, 1.0, 0.0)
    assert value("mi_qu:vifb", narrow, [halves, halves]) == pytest.approx(2 * math.log(2))
    assert value("mi_qu:nats", narrow, [halves, halves]) == pytest.approx(2 * math.log(2))
    raw = np.where(halves > 0, 0.7, 0.2)  # two raw values in one 255/256-wide bin
    assert value("mi_qu:nats", raw, [halves, halves]) == 0.0
    assert value("mi_qu:cddfuse", raw, [halves, halves]) == pytest.approx(2 * math.log(2))
    assert value("mi_qu:vifb", flat(5), [flat(5), flat(5)]) == 0.0


# --- oracles ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "case",
    [c for c in EVALUATOR["cases"] if "generator" in c],
    ids=lambda c: f"{c['generator']}-{c['seed']}",
)
def test_cddfuse_variants_reproduce_the_evaluator_on_generated_images(case):
    fused, first, second = generated_triple(case["generator"], case["seed"])
    for key, name in EVALUATOR_NAMES.items():
        assert value(name, fused, [first, second]) == pytest.approx(
            case["values"][key], rel=1e-6
        ), key


def test_cddfuse_variants_reproduce_the_evaluator_on_real_pairs(shared_data):
    for case in (c for c in EVALUATOR["cases"] if "pair" in c):
        fused, visible, infrared = real_triple(shared_data, case["pair"], case["method"])
        for key, name in EVALUATOR_NAMES.items():
            assert value(name, fused, [visible, infrared]) == pytest.approx(
                case["values"][key], rel=1e-6
            ), key


def test_cddfuse_evaluator_departs_from_the_defaults_on_a_real_pair(shared_data):
    fused, visible, infrared = real_triple(shared_data, "fight", "ADF")
    sources = [visible, infrared]
    # peak max(F) < 255 lowers the PSNR; SSIM is summed with a 7×7 box and L = 2
    assert value("psnr_sources:cddfuse", fused, sources) < value("psnr_sources", fused, sources)
    assert value("ssim_sources:cddfuse", fused, sources) != pytest.approx(
        2 * value("ssim_sources", fused, sources), rel=1e-2
    )
    assert value("cc:cddfuse", fused, sources) == pytest.approx(
        value("cc", fused, sources), rel=1e-5
    )


@pytest.mark.slow
def test_vifb_variants_reproduce_vifbs_published_values(shared_data):
    metrics = {
        "ce:vifb": "Cross_entropy",
        "mi_qu:vifb": "Mutinf",
        "psnr_sources:vifb": "Psnr",
        "rmse_sources:vifb": "Rmse",
        "ssim_sources:vifb": "Ssim",
    }
    compared, mismatches = vifb_mismatches(shared_data, ("manWalking", "walking"), metrics)
    assert compared == 2 * 23 * len(metrics)
    assert mismatches == []


@pytest.mark.slow
def test_mefb_variants_reproduce_mefbs_table(shared_data):
    metrics = {"ce:mefb": "Cross_entropy", "psnr_sources:mefb": "Psnr"}
    pairs = {"Door": "input/Door/Door_{}.jpg", "Igloo": "input/Igloo/Igloo_{}.jpg"}
    compared, mismatches = mefb_mismatches(shared_data, pairs, metrics)
    assert compared == 2 * 21 * len(metrics)
    assert mismatches == []


OCTAVE_NAMES = {
    "Cross_entropy": "ce:vifb",
    "Mutinf": "mi_qu:vifb",
    "Psnr": "psnr_sources:vifb",
    "Rmse": "rmse_sources:vifb",
    "Ssim": "ssim_sources:vifb",
}


@pytest.mark.parametrize("case", OCTAVE["cases"], ids=lambda c: f"{c['kind']}-{c['seed']}")
def test_vifb_variants_reproduce_vifbs_matlab_code_run_in_octave(case):
    fused, visible, infrared = matlab_case(case["kind"], case["seed"])
    for theirs, ours in OCTAVE_NAMES.items():
        # Octave's rgb2gray of double data rounds MATLAB's weights to 6 digits (0.298936 …):
        # VIFB's PSNR and RMSE of a grey F with a colour source differ by ~1e-9 there
        tolerance = 1e-8 if case["kind"] == "grey-fused" and theirs in ("Psnr", "Rmse") else 1e-12
        assert score(ours, fused, sources=[visible, infrared], colour="per-channel") == (
            pytest.approx(case["values"][theirs], rel=tolerance)
        ), theirs
