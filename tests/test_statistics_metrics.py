"""Statistics of the fused image: en, sd, sf, ag, ei and their vifb, mefb, cddfuse variants."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from benchmark_samples import mefb_mismatches, vifb_mismatches
from evaluator_inputs import generated_triple, matlab_case, real_triple

from fusebench import score
from fusebench.errors import InputError
from fusebench.registry import METRICS

EVALUATOR = json.loads((Path(__file__).parent / "data" / "cddfuse_evaluator.json").read_text())
OCTAVE = json.loads((Path(__file__).parent / "data" / "vifb_octave.json").read_text())


def value(metric, fused, **kwargs):
    return score(metric, np.asarray(fused, dtype=np.float64), **kwargs)


# --- hand-computed values ------------------------------------------------------------------------


def test_entropy_of_two_and_four_equal_levels():
    assert value("en", [[0, 255]]) == pytest.approx(1.0, abs=1e-15)
    assert value("en", [[0, 10], [20, 30]]) == pytest.approx(2.0, abs=1e-15)
    assert value("en", np.full((5, 5), 7.0)) == 0.0


def test_entropy_variants_bin_non_integer_values_differently():
    fused = [[0.4, 0.6], [0.4, 0.6]]
    assert value("en", fused) == 0.0  # one bin of width 255/256
    assert value("en:vifb", fused) == 0.0  # floor: both level 0
    assert value("en:cddfuse", fused) == pytest.approx(1.0)  # round: levels 0 and 1
    assert value("en:cddfuse", [[0.5, 1.5]]) == pytest.approx(1.0)  # half to even: 0 and 2
    assert value("en:vifb", [[2.5, 1.5]]) == pytest.approx(1.0)


def test_eight_bit_copies_refuse_levels_outside_0_255():
    for metric in ("en:vifb", "en:mefb", "en:cddfuse"):
        with pytest.raises(InputError, match="0…255"):
            value(metric, [[0.0, 300.0]])


def test_sd_is_the_population_standard_deviation():
    assert value("sd", [[0, 2]]) == 1.0
    rng = np.random.default_rng(0)
    image = rng.uniform(0, 255, (20, 30))
    assert value("sd:vifb", image) == value("sd", image) == pytest.approx(np.std(image), rel=1e-14)
    assert value("sd:cddfuse", image) == pytest.approx(np.std(image), rel=1e-6)
    assert value("sd:cddfuse", image) == float(np.std(image.astype(np.float32)))


def test_spatial_frequency_normalisations():
    step = [[0, 2], [0, 2]]
    assert value("sf", step) == pytest.approx(math.sqrt(2))  # (4 + 4)/4
    assert value("sf:mefb", step) == value("sf", step)
    assert value("sf:cddfuse", step) == pytest.approx(2.0)  # (4 + 4)/2 differences
    assert value("sf", np.full((4, 4), 9.0)) == 0.0


def test_vifb_spatial_frequency_lays_the_channels_side_by_side():
    colour = np.zeros((2, 2, 3))
    colour[..., 1], colour[..., 2] = 3.0, 7.0
    # each channel is flat; the seams add 2 rows × ((3 − 0)² + (7 − 3)²) over 2 × 6 pixels
    assert value("sf:vifb", colour) == pytest.approx(math.sqrt(50 / 12))
    assert value("sf", colour, colour="per-channel") == 0.0
    grey = np.random.default_rng(1).uniform(0, 255, (9, 7))
    assert value("sf:vifb", grey) == value("sf", grey)


def test_average_gradient_forms():
    step = [[0, 2], [0, 2]]
    assert value("ag", step) == pytest.approx(math.sqrt(2))  # one pixel: √((4 + 0)/2)
    # MATLAB's gradient gives 2 at all four pixels; the sum is divided by (2 − 1)(2 − 1)
    assert value("ag:vifb", step) == pytest.approx(4 * math.sqrt(2))
    assert value("ag:mefb", step) == value("ag:vifb", step)
    assert value("ag:cddfuse", step) == pytest.approx(math.sqrt(2))
    assert value("ag", np.full((3, 3), 5.0)) == 0.0
    with pytest.raises(InputError):
        value("ag", [[1.0, 2.0, 3.0]])


def test_edge_intensity_of_a_step():
    # columns 0 0 10 10: the Sobel x-derivative is 4·10 at the two middle columns, 0 elsewhere
    image = np.tile([0.0, 0.0, 10.0, 10.0], (3, 1))
    assert value("ei", image) == pytest.approx(20.0)
    assert value("ei:vifb", image) == value("ei:mefb", image) == value("ei", image)
    assert value("ei", np.full((6, 6), 3.0)) == 0.0


def test_registrations():
    for name in ("en", "sd", "sf", "ag", "ei"):
        plugin = METRICS.get(name)
        assert plugin.meta["kind"] == "fused" and plugin.meta["direction"] == "higher"
        for variant in ("vifb", "mefb"):
            assert METRICS.get(f"{name}:{variant}").meta["kind"] == "fused"
            assert METRICS.get(f"{name}:{variant}").meta["summary"]
    assert {p.variant for p in METRICS if p.name == "ei"} == {"default", "vifb", "mefb"}
    assert METRICS.get("sf:vifb").meta["colour"] and not METRICS.get("sf:mefb").meta["colour"]


def test_invariants_on_a_real_looking_image():
    rng = np.random.default_rng(2)
    image = np.round(np.clip(128 + 40 * rng.standard_normal((40, 50)), 0, 255))
    for name in ("sd", "sf", "ag", "ei"):
        # adding a constant changes none of them; scaling by 2 doubles them
        assert value(name, image + 10) == pytest.approx(value(name, image), rel=1e-12)
        assert value(name, 2 * image, data_range=510) == pytest.approx(2 * value(name, image))
    assert 0 < value("en", image) <= 8


# --- oracles ------------------------------------------------------------------------------------

EVALUATOR_NAMES = {"EN": "en:cddfuse", "SD": "sd:cddfuse", "SF": "sf:cddfuse", "AG": "ag:cddfuse"}


@pytest.mark.parametrize(
    "case",
    [c for c in EVALUATOR["cases"] if "generator" in c],
    ids=lambda c: f"{c['generator']}-{c['seed']}",
)
def test_cddfuse_variants_reproduce_the_evaluator_on_generated_images(case):
    fused, _, _ = generated_triple(case["generator"], case["seed"])
    for key, name in EVALUATOR_NAMES.items():
        assert value(name, fused) == pytest.approx(case["values"][key], rel=1e-6), key


def test_cddfuse_variants_reproduce_the_evaluator_on_real_pairs(shared_data):
    for case in (c for c in EVALUATOR["cases"] if "pair" in c):
        fused, _, _ = real_triple(shared_data, case["pair"], case["method"])
        for key, name in EVALUATOR_NAMES.items():
            assert value(name, fused) == pytest.approx(case["values"][key], rel=1e-6), key


def test_cddfuse_evaluator_departs_from_the_defaults_on_a_real_pair(shared_data):
    fused, _, _ = real_triple(shared_data, "fight", "ADF")
    assert value("sf:cddfuse", fused) > value("sf", fused)  # fewer differences than pixels
    assert value("ag:cddfuse", fused) != pytest.approx(value("ag", fused), rel=1e-3)
    assert value("en:cddfuse", fused) == pytest.approx(value("en", fused), abs=1e-12)


@pytest.mark.slow
def test_vifb_variants_reproduce_vifbs_published_values(shared_data):
    metrics = {
        "en:vifb": "Entropy",
        "sd:vifb": "Variance",
        "sf:vifb": "Spatial_frequency",
        "ag:vifb": "Avg_gradient",
        "ei:vifb": "Edge_intensity",
    }
    # manWalking: grey infrared (VIFB's b1 == 1 branch); walking: both colour
    compared, mismatches = vifb_mismatches(shared_data, ("manWalking", "walking"), metrics)
    assert compared == 2 * 23 * len(metrics)
    assert mismatches == []


@pytest.mark.slow
def test_mefb_variants_reproduce_mefbs_table(shared_data):
    metrics = {
        "en:mefb": "Entropy",
        "sd:mefb": "SD",
        "sf:mefb": "Spatial_frequency",
        "ag:mefb": "Avg_gradient",
        "ei:mefb": "Edge_intensity",
    }
    pairs = {"Door": "input/Door/Door_{}.jpg", "Igloo": "input/Igloo/Igloo_{}.jpg"}
    compared, mismatches = mefb_mismatches(shared_data, pairs, metrics)
    assert compared == 2 * 21 * len(metrics)
    assert mismatches == []


OCTAVE_NAMES = {
    "Avg_gradient": "ag:vifb",
    "Edge_intensity": "ei:vifb",
    "Entropy": "en:vifb",
    "Spatial_frequency": "sf:vifb",
    "Variance": "sd:vifb",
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
