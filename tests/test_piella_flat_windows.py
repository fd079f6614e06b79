"""Piella's ``liu2012`` variant and ``piella_qw:mefb`` on flat windows, against Liu's toolbox and
MEFB's copy run by GNU Octave (tests/data/piella_flat_octave.json, made by
tests/piella_flat_cases.py), and the emulation of Octave's ``filter2`` additions behind them.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from piella_flat_cases import FIXTURE, flat_case, mef_case

import fusebench
from fusebench.metrics.features import FeatureCache
from fusebench.metrics.windows import (
    octave_flat_variance,
    octave_gaussian_window,
    octave_window_variance,
)

OCTAVE = json.loads(FIXTURE.read_text())
SYNTHETIC = [case for case in OCTAVE["cases"] if "kind" in case]
REAL = [case for case in OCTAVE["cases"] if "pair" in case]
METRICS = {
    "piella_q:liu2012": "metricPeilla_1",
    "piella_qw:liu2012": "metricPeilla_2",
    "piella_qw:mefb": "metricsQw",
}
# worst seen 3.5e-12 (constant-wide: λ = 24 multiplies the SSIM maps' own round-off)
TOLERANCE = 1e-11


def test_flat_window_round_off_is_octaves_bit_for_bit():
    levels, expected = np.array(OCTAVE["levels"]).T
    np.testing.assert_array_equal(octave_flat_variance(levels, octave_gaussian_window()), expected)


def octave_filter2(image, window):
    """filter2(window, image, 'valid') transcribed from liboctave's dconv2i: for each kernel
    column (last first) and row (last first), one daxpy over the output."""
    size = window.shape[0]
    rows, cols = image.shape[0] - size + 1, image.shape[1] - size + 1
    out = np.zeros((rows, cols))
    for col in reversed(range(size)):
        for row in reversed(range(size)):
            out += window[row, col] * image[row : row + rows, col : col + cols]
    return out


def test_window_variance_is_the_transcribed_filter2_bit_for_bit():
    rng = np.random.default_rng(3)
    window = octave_gaussian_window()
    image = np.full((30, 40), 255.0)
    image[rng.random(image.shape) < 0.02] = 254  # nearly flat windows: round-off matters
    image[:, 30:] = rng.integers(0, 256, (30, 10))
    mean = octave_filter2(image, window)
    expected = octave_filter2(image * image, window) - mean * mean
    rows, cols = np.nonzero(np.ones(expected.shape, bool))
    variance = octave_window_variance(image, rows, cols, window).reshape(expected.shape)
    np.testing.assert_array_equal(variance, expected)
    # a flat window's is octave_flat_variance's
    flat = octave_window_variance(np.full((11, 11), 40.0), np.array([0]), np.array([0]), window)
    np.testing.assert_array_equal(flat, octave_flat_variance(np.array([40.0]), window))


def assert_matches_octave(case, first, second, fused):
    features = FeatureCache()
    for metric, key in METRICS.items():
        value = fusebench.score(metric, fused, sources=[first, second], features=features)
        assert value == pytest.approx(case[key], rel=0, abs=TOLERANCE), metric


@pytest.mark.parametrize("case", SYNTHETIC, ids=lambda case: f"{case['kind']}-{case['seed']}")
def test_liu2012_and_mefb_match_octave_on_flat_windows(case):
    assert_matches_octave(case, *flat_case(case["kind"], case["seed"]))


@pytest.mark.slow
@pytest.mark.parametrize("case", REAL, ids=lambda case: f"{case['pair']}-{case['channel']}")
def test_liu2012_and_mefb_match_octave_on_a_saturated_exposure_pair(shared_data, case):
    # ICCV_10: flat and nearly flat windows in both sources (exact zeros were 1e-3 off, the
    # flat-window round-off alone 1.6e-10: nearly flat windows need Octave's additions too)
    images = mef_case(shared_data / "MEFB-subset", case["pair"], case["method"], case["channel"])
    assert_matches_octave(case, *images)


def test_the_issue_cases():
    # issue 16 item 7: metricPeilla(A, B, F, 1) 0.971343 and 0.928621 (fusebench was 0.955100 and
    # 0.921172, λ = ½ where the toolbox takes the round-off's ratio)
    cases = {case["kind"]: case for case in SYNTHETIC}
    for kind, published in (("bars-max", 0.971343), ("bars-mean", 0.928621)):
        first, second, fused = flat_case(kind)
        value = fusebench.score("piella_q:liu2012", fused, sources=[first, second])
        assert value == pytest.approx(cases[kind]["metricPeilla_1"], rel=0, abs=1e-13)
        assert round(value, 6) == published


def test_round_off_weights_can_leave_the_unit_interval():
    # flat 120 beside flat 77: round-off 2.18e-11 and −2.09e-11, λ = 24: Q = 1.37, as in Octave
    first, second, fused = flat_case("constant-wide")
    value = fusebench.score("piella_q:liu2012", fused, sources=[first, second])
    assert value > 1.3
    # the default's exact zeros give λ = ½ and Q0 = 0 for flat windows of different level
    assert fusebench.score("piella_q", fused, sources=[first, second]) == 0.0
