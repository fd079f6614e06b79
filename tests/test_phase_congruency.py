"""Phase congruency (docs/metrics.md): both presets against independent references, PC's properties.

References: ``kovesi2010`` against phasepack's ``phasecong`` (a port of Kovesi's phasecong3);
``liu2007`` against a transcription of docs/metrics.md below (full-plane complex FFTs, every
response held, the noise energy from the inverse-transformed filters), which the optimised module
must match, with the documented low-pass and with the toolbox's (``lowpass_grid="toolbox"``,
transcribed from ``myphasecong3.m``'s ``lowpassfilter``). All agree to ~1e-14; the stated
tolerance is 1e-10 absolute on maps in [0, 1].
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from skimage import data
from structure_cases import synthetic_case

import fusebench
from fusebench.errors import InputError, ParameterError, UnknownNameError
from fusebench.metrics.features import FeatureCache
from fusebench.metrics.phase_congruency import (
    _FILTER_PARAMS,
    EPSILON,
    LOWPASS_GRIDS,
    PRESETS,
    _angular_distance,
    _BankKey,
    _cached_bank,
    _HalfPlaneGrid,
    _mod_period,
    _rayleigh_mode,
    frequency_grid,
    lowpass_filter,
    phase_congruency,
)

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # phasepack warns that pyfftw is missing
    import phasepack

TOLERANCE = 1e-10


@pytest.fixture(scope="module")
def camera() -> np.ndarray:
    return data.camera().astype(np.float64)[100:356, 150:406]


@pytest.fixture(scope="module")
def odd_crop() -> np.ndarray:
    """A non-square crop with both sides odd, from a second image."""
    return data.coins().astype(np.float64)[40:241, 60:233]


def phasepack_reference(image: np.ndarray, **params):
    """phasepack's maps plus the overall PC formed from its per-orientation maps and amplitudes."""
    maximum, minimum, orientation, _, pc_orient, responses, _ = phasepack.phasecong(image, **params)
    pc_orient = np.array(pc_orient)
    sum_amplitude = np.array([sum(np.abs(eo) for eo in scales) for scales in responses])
    pc = (pc_orient * sum_amplitude).sum(axis=0) / (sum_amplitude.sum(axis=0) + EPSILON)
    return pc, pc_orient, maximum, minimum, orientation


def axis_degrees(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Distance between orientations modulo 180°."""
    difference = np.abs(first - second) % 180
    return np.minimum(difference, 180 - difference)


# --- kovesi2010 against phasepack ----------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("image_name", ["camera", "odd_crop"])
def test_kovesi2010_matches_phasepack(image_name, request):
    image = request.getfixturevalue(image_name)
    pc, pc_orient, maximum, minimum, orientation = phasepack_reference(image, nscale=4)
    result = phase_congruency(image, "kovesi2010")
    np.testing.assert_allclose(result.pc_orient, pc_orient, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.pc, pc, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.M, maximum, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.m, minimum, rtol=0, atol=TOLERANCE)
    # phasepack rounds the orientation to whole degrees
    assert axis_degrees(result.orientation, orientation).max() <= 0.5 + 1e-6


def test_kovesi2010_parameters_reach_the_computation(camera):
    params = dict(
        nscale=3, norient=4, minWaveLength=4, mult=2.0, sigmaOnf=0.65, k=3.0, cutOff=0.4, g=8.0
    )
    _, pc_orient, maximum, minimum, _ = phasepack_reference(camera, **params)
    result = phase_congruency(camera, "kovesi2010", **params)
    np.testing.assert_allclose(result.pc_orient, pc_orient, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.M, maximum, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.m, minimum, rtol=0, atol=TOLERANCE)


def test_kovesi2010_fixed_noise_threshold_matches_phasepack(camera):
    _, pc_orient, *_ = phasepack_reference(camera, nscale=4, noiseMethod=5.0)
    result = phase_congruency(camera, "kovesi2010", noiseMethod=5.0)
    np.testing.assert_allclose(result.pc_orient, pc_orient, rtol=0, atol=TOLERANCE)


def test_rayleigh_mode_estimates_the_rayleigh_parameter():
    sample = np.random.default_rng(3).rayleigh(scale=2.0, size=200_000)
    assert _rayleigh_mode(sample) == pytest.approx(2.0, rel=0.05)
    assert _rayleigh_mode(np.zeros(10)) == 0


def test_mode_noise_method_runs_for_both_presets(camera):
    for preset in PRESETS:
        result = phase_congruency(camera, preset, noiseMethod=-2)
        assert np.all(np.isfinite(result.pc)) and 0 <= result.pc.min() <= result.pc.max() <= 1


# --- liu2007 against a transcription of docs/metrics.md -------------------------------------------


def toolbox_lowpass(rows, cols):
    """``lowpassfilter(size, 0.45, 15)`` of myphasecong3.m: a grid centred on index ⌊N/2⌋ (from
    0) and divided by N, then ``fftshift`` of the whole filter."""
    x = (np.arange(cols) - cols // 2) / cols
    y = (np.arange(rows) - rows // 2) / rows
    grid_x, grid_y = np.meshgrid(x, y)
    return np.fft.fftshift(1 / (1 + (np.sqrt(grid_x**2 + grid_y**2) / 0.45) ** (2 * 15)))


def spec_filters(
    shape,
    preset="liu2007",
    nscale=4,
    norient=6,
    minWaveLength=3,
    mult=2.1,
    sigmaOnf=0.55,
    dThetaOnSigma=1.2,
    lowpass_grid="filters",
):
    """Steps 1–2 of docs/metrics.md: the full-plane filters F_so, as filters[o][s] (with the
    toolbox's low-pass for ``lowpass_grid="toolbox"``)."""
    rows, cols = shape
    x, y = np.meshgrid(*frequency_grid(rows, cols))
    radius = np.sqrt(x**2 + y**2)
    if lowpass_grid == "toolbox":
        lowpass = toolbox_lowpass(rows, cols)
    else:
        lowpass = 1 / (1 + (radius / 0.45) ** (2 * 15))
    radius[0, 0] = 1
    theta = np.arctan2(-y, x)
    radial = []
    for s in range(nscale):
        f0 = 1 / (minWaveLength * mult**s)
        filter_s = np.exp(-(np.log(radius / f0) ** 2) / (2 * np.log(sigmaOnf) ** 2)) * lowpass
        filter_s[0, 0] = 0
        radial.append(filter_s)
    filters = []
    for o in range(norient):
        phi = o * math.pi / norient
        dtheta = np.abs(
            np.arctan2(
                np.sin(theta) * np.cos(phi) - np.cos(theta) * np.sin(phi),
                np.cos(theta) * np.cos(phi) + np.sin(theta) * np.sin(phi),
            )
        )
        if preset == "liu2007":
            spread = np.exp(-(dtheta**2) / (2 * ((math.pi / norient) / dThetaOnSigma) ** 2))
        else:  # phasecong3's raised cosine
            spread = (np.cos(np.clip(dtheta * norient / 2, 0, math.pi)) + 1) / 2
        filters.append([r * spread for r in radial])
    return filters


def spec_liu2007(
    image,
    nscale=4,
    norient=6,
    minWaveLength=3,
    mult=2.1,
    sigmaOnf=0.55,
    dThetaOnSigma=1.2,
    k=2.0,
    cutOff=0.5,
    g=10.0,
    lowpass_grid="filters",
):
    """``liu2007`` of docs/metrics.md, step by step, with full-plane complex transforms."""
    rows, cols = image.shape
    spectrum = np.fft.fft2(image)
    pc_orient, total_energy, total_amplitude = [], 0, 0
    bank = spec_filters(
        image.shape,
        "liu2007",
        nscale,
        norient,
        minWaveLength,
        mult,
        sigmaOnf,
        dThetaOnSigma,
        lowpass_grid,
    )
    for filters in bank:
        responses = [np.fft.ifft2(spectrum * f) for f in filters]
        amplitudes = [np.abs(eo) for eo in responses]
        sum_amplitude = sum(amplitudes)  # step 3
        sum_even = sum(eo.real for eo in responses)
        sum_odd = sum(eo.imag for eo in responses)
        norm = np.sqrt(sum_even**2 + sum_odd**2) + EPSILON
        phase_even, phase_odd = sum_even / norm, sum_odd / norm
        energy = sum(
            eo.real * phase_even
            + eo.imag * phase_odd
            - np.abs(eo.real * phase_odd - eo.imag * phase_even)
            for eo in responses
        )
        mean_noise = -np.median(amplitudes[0] ** 2) / math.log(0.5)  # step 4
        power = mean_noise / np.sum(filters[0] ** 2)
        spatial = [np.real(np.fft.ifft2(f)) * math.sqrt(rows * cols) for f in filters]
        noise2 = 2 * power * sum(np.sum(f**2) for f in spatial) + 4 * power * sum(
            np.sum(spatial[i] * spatial[j]) for i in range(nscale) for j in range(i + 1, nscale)
        )
        tau = math.sqrt(noise2 / 2)
        threshold = (tau * math.sqrt(math.pi / 2) + k * math.sqrt((2 - math.pi / 2) * tau**2)) / 1.7
        width = sum_amplitude / (np.maximum.reduce(amplitudes) + EPSILON) / nscale  # step 5
        weight = 1 / (1 + np.exp((cutOff - width) * g))
        weighted = weight * np.maximum(energy - threshold, 0)  # step 6
        pc_orient.append(weighted / sum_amplitude)
        total_energy = total_energy + weighted
        total_amplitude = total_amplitude + sum_amplitude
    pc = total_energy / (total_amplitude + EPSILON)
    angles = np.arange(norient) * math.pi / norient  # step 7
    s_xx = sum((p * math.cos(a)) ** 2 for p, a in zip(pc_orient, angles))
    s_yy = sum((p * math.sin(a)) ** 2 for p, a in zip(pc_orient, angles))
    s_xy = sum((p * math.cos(a)) * (p * math.sin(a)) for p, a in zip(pc_orient, angles))
    a, c, b = s_xx / (norient / 2), s_yy / (norient / 2), s_xy / norient
    d = np.sqrt(b**2 + (a - c) ** 2) + EPSILON
    return pc, np.array(pc_orient), (a + c + d) / 2, (a + c - d) / 2


@pytest.mark.parametrize("lowpass_grid", LOWPASS_GRIDS)
@pytest.mark.parametrize("shape", [(48, 64), (37, 29), (30, 41)])
def test_liu2007_follows_the_spec(camera, shape, lowpass_grid):
    image = camera[: shape[0], : shape[1]]
    pc, pc_orient, maximum, minimum = spec_liu2007(image, lowpass_grid=lowpass_grid)
    result = phase_congruency(image, lowpass_grid=lowpass_grid)
    assert result.preset == "liu2007" and result.lowpass_grid == lowpass_grid
    np.testing.assert_allclose(result.pc, pc, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.pc_orient, pc_orient, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.M, maximum, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.m, minimum, rtol=0, atol=TOLERANCE)


def test_liu2007_parameters_reach_the_computation(camera):
    image = camera[:40, :52]
    params = dict(
        nscale=3,
        norient=4,
        minWaveLength=4,
        mult=1.8,
        sigmaOnf=0.6,
        dThetaOnSigma=1.5,
        k=3.0,
        cutOff=0.3,
        g=6.0,
    )
    pc, pc_orient, maximum, _ = spec_liu2007(image, **params)
    result = phase_congruency(image, "liu2007", **params)
    np.testing.assert_allclose(result.pc, pc, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.pc_orient, pc_orient, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(result.M, maximum, rtol=0, atol=TOLERANCE)
    assert result.params == {**PRESETS["liu2007"].defaults, **params}


@pytest.mark.parametrize(
    "case",
    json.loads((Path(__file__).parent / "data" / "qp_octave.json").read_text())["cases"],
    ids=lambda case: f"{case['kind']}-{case['seed']}-{case['shape']}",
)
def test_toolbox_lowpass_grid_gives_myphasecong3_maps(case):
    """Octave running Liu's myphasecong3.m: the sums of its maps agree to ≤ 1e-13 relative."""
    _, _, fused = synthetic_case(case["kind"], case["seed"], tuple(case["shape"]))
    result = phase_congruency(fused, lowpass_grid="toolbox")
    for name, expected in case["myphasecong3_fused_sums"].items():
        assert getattr(result, name).sum() == pytest.approx(expected, rel=1e-12), name


def test_liu2007_orientation_is_the_principal_axis_of_the_moments(camera):
    result = phase_congruency(camera)
    norient = result.pc_orient.shape[0]
    angles = np.arange(norient) * math.pi / norient
    squared = result.pc_orient**2
    a = np.tensordot(np.cos(angles) ** 2, squared, 1) / (norient / 2)
    c = np.tensordot(np.sin(angles) ** 2, squared, 1) / (norient / 2)
    b = np.tensordot(np.cos(angles) * np.sin(angles), squared, 1) / norient
    expected = np.degrees(np.arctan2(b, a - c) / 2) % 180
    assert axis_degrees(result.orientation, expected).max() < 1e-8


# --- hand-checkable pieces ------------------------------------------------------------------------


def test_frequency_grid_of_a_4_by_5_image():
    x, y = frequency_grid(4, 5)
    np.testing.assert_array_equal(x, [0, 0.25, 0.5, -0.5, -0.25])  # odd: (−2…2)/4, shifted
    np.testing.assert_array_equal(y, [0, 0.25, -0.5, -0.25])  # even: (−2…1)/4, shifted


def test_lowpass_grids_of_a_4_by_5_image():
    def butterworth(x, y):
        return 1 / (1 + (math.hypot(x, y) / 0.45) ** 30)

    # the toolbox's columns: (−2…2)/5 centred by fftshift, so index k holds (k + 1)/5 wrapped
    # (zero frequency at index 4); its rows (even) are the filters' grid
    toolbox_x, filters_x = [0.2, 0.4, -0.4, -0.2, 0], [0, 0.25, 0.5, -0.5, -0.25]
    y = [0, 0.25, -0.5, -0.25]
    for grid, x in (("toolbox", toolbox_x), ("filters", filters_x)):
        expected = [[butterworth(column, row) for column in x] for row in y]
        np.testing.assert_allclose(lowpass_filter(4, 5, grid), expected, rtol=1e-13, atol=0)
    np.testing.assert_array_equal(lowpass_filter(6, 8, "toolbox"), lowpass_filter(6, 8))


@pytest.mark.parametrize("lowpass_grid", LOWPASS_GRIDS)
@pytest.mark.parametrize("preset", list(PRESETS))
@pytest.mark.parametrize("shape", [(4, 5), (16, 16), (9, 12), (13, 11)])
def test_half_plane_filters_are_the_symmetric_and_antisymmetric_parts(preset, shape, lowpass_grid):
    """The module keeps F_e = (F(k) + F(−k))/2 and F_o = (F(k) − F(−k))/2 on the half plane,
    also where the toolbox's low-pass is not symmetric (odd sizes)."""
    params = PRESETS[preset].resolve({})
    filter_params = tuple((name, params[name]) for name in _FILTER_PARAMS if name in params)
    grid = _HalfPlaneGrid(_BankKey(shape, preset, filter_params, lowpass_grid))
    rows, cols = shape
    negated = np.ix_((-np.arange(rows)) % rows, (-np.arange(cols)) % cols)
    half = slice(0, cols // 2 + 1)
    bank = spec_filters(shape, preset, **dict(filter_params), lowpass_grid=lowpass_grid)
    for index, filters in enumerate(bank):
        kept = grid.orientation(index, materialise=True)
        for scale, full in enumerate(filters):
            np.testing.assert_allclose(
                kept.even[scale], ((full + full[negated]) / 2)[:, half], rtol=0, atol=1e-12
            )
            np.testing.assert_allclose(
                kept.odd[scale], ((full - full[negated]) / 2)[:, half], rtol=0, atol=1e-12
            )
            assert kept.even[scale][0, 0] == 0 and kept.odd[scale][0, 0] == 0  # zero frequency


def test_radial_filter_at_a_hand_computed_frequency():
    params = PRESETS["liu2007"].resolve({})
    key = _BankKey(
        (64, 64), "liu2007", tuple((name, params[name]) for name in _FILTER_PARAMS), "filters"
    )
    grid = _HalfPlaneGrid(key)
    radial = grid.radial[0]  # scale 1: f0 = 1/3
    # along the positive x axis column j holds frequency j/64; the filter peaks next to 1/3
    assert int(np.argmax(radial[0])) == round(64 / 3)
    assert radial[0, 16] == pytest.approx(
        math.exp(-(math.log(0.25 * 3) ** 2) / (2 * math.log(0.55) ** 2)), rel=1e-12
    )
    assert grid.lowpass[0][0, 16] == pytest.approx(1 / (1 + (0.25 / 0.45) ** 30), rel=1e-12)


def test_angular_distance_equals_the_spec_atan2_form():
    theta = np.concatenate(
        [
            np.random.default_rng(5).uniform(-math.pi, math.pi, 10_000),
            [-math.pi, math.pi, 0.0, -math.pi / 2, math.pi / 2],
        ]
    )
    for phi in np.arange(6) * math.pi / 6:
        spec = np.abs(
            np.arctan2(
                np.sin(theta) * math.cos(phi) - np.cos(theta) * math.sin(phi),
                np.cos(theta) * math.cos(phi) + np.sin(theta) * math.sin(phi),
            )
        )
        np.testing.assert_allclose(_angular_distance(theta, phi), spec, rtol=0, atol=1e-12)


def test_mod_period_is_np_mod_bit_for_bit():
    for period in (math.pi, 180.0):
        angles = np.concatenate(
            [
                np.random.default_rng(6).uniform(-period, period, 10_000),
                [
                    period,
                    -period,
                    0.0,
                    -0.0,
                    -1e-300,
                    -5e-324,
                    np.nextafter(period, 0),
                    np.nextafter(-period, 0),
                ],
            ]
        )
        expected = np.mod(angles, period)
        reduced = _mod_period(
            angles.copy(), period, np.empty(angles.shape, dtype=bool), scratch=np.empty_like(angles)
        )
        np.testing.assert_array_equal(reduced.view(np.int64), expected.view(np.int64))


@pytest.mark.parametrize("preset", list(PRESETS))
def test_cached_bank_holds_the_filters_of_each_orientation(preset):
    params = PRESETS[preset].resolve({})
    key = _BankKey(
        (24, 30),
        preset,
        tuple((name, params[name]) for name in _FILTER_PARAMS if name in params),
        "filters",
    )
    _cached_bank.cache_clear()
    grid = _HalfPlaneGrid(key)
    for index, cached in enumerate(_cached_bank(key)):
        alone = grid.orientation(index, materialise=True)
        assert cached.angle == alone.angle and cached.noise_gain == alone.noise_gain
        for kept, built in ((cached.even, alone.even), (cached.odd, alone.odd)):
            np.testing.assert_array_equal(kept, built)
            assert not kept.flags.writeable
    _cached_bank.cache_clear()


# --- properties -----------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("preset", list(PRESETS))
def test_maps_lie_in_their_ranges(camera, odd_crop, preset):
    for image in (camera, odd_crop):
        result = phase_congruency(image, preset)
        for pc in (result.pc, result.pc_orient):
            assert np.all(np.isfinite(pc)) and pc.min() >= 0 and pc.max() <= 1
        assert 0 <= result.orientation.min() and result.orientation.max() <= 180


@pytest.mark.parametrize("preset", list(PRESETS))
def test_overall_pc_is_a_weighted_mean_of_the_orientations(camera, preset):
    result = phase_congruency(camera, preset)
    assert np.all(result.pc <= result.pc_orient.max(axis=0) + 1e-12)
    # the weights ΣA_o/(Σ_o ΣA_o + ε) sum to just under 1 for 8-bit-scale data
    assert np.all(result.pc >= result.pc_orient.min(axis=0) * (1 - 1e-4) - 1e-12)


@pytest.mark.parametrize("preset", list(PRESETS))
def test_moments(camera, preset):
    """M − m = d ≥ ε; M ≥ ε/2 and m ≥ −ε/2, with m = −ε/2 and M = ε/2 where PC = 0."""
    result = phase_congruency(camera, preset)
    assert np.all(result.M - result.m >= EPSILON * (1 - 1e-9))
    assert result.M.min() >= EPSILON / 2 * (1 - 1e-9)
    assert result.m.min() >= -EPSILON / 2 * (1 + 1e-9)
    flat = result.pc_orient.max(axis=0) == 0
    assert flat.any()
    np.testing.assert_allclose(result.m[flat], -EPSILON / 2, rtol=1e-9)
    np.testing.assert_allclose(result.M[flat], EPSILON / 2, rtol=1e-9)


@pytest.mark.parametrize("preset", list(PRESETS))
def test_a_step_edge_is_congruent_and_flat_regions_are_not(preset):
    """A step centred on a sample column (an odd-symmetric profile about that column).

    A step falling between two samples has its point of congruence half a sample from both and
    gives PC ≈ 0.72 on each; the FFT's periodicity adds a second step at the image border.
    """
    image = np.full((64, 256), 50.0)
    image[:, 129:] = 200.0
    image[:, 128] = 125.0
    result = phase_congruency(image, preset)
    assert result.pc[:, 128].min() > 0.9
    flat = np.concatenate([result.pc[:, 16:112], result.pc[:, 144:240]], axis=1)
    assert flat.max() < 0.1
    assert flat.max() < result.pc[:, 128].min() / 10
    # orientation 0 is a vertical edge, 90 a horizontal one
    assert axis_degrees(result.orientation[32, 128], 0) < 1
    assert axis_degrees(phase_congruency(image.T, preset).orientation[128, 32], 90) < 1


@pytest.mark.slow
@pytest.mark.parametrize("preset", list(PRESETS))
def test_brightness_offset_and_contrast_invariance(camera, preset):
    base = phase_congruency(camera, preset)
    shifted = phase_congruency(camera + 1000.0, preset)
    np.testing.assert_allclose(shifted.pc_orient, base.pc_orient, rtol=0, atol=1e-9)
    for gain in (0.5, 3.0):
        # exact but for the absolute ε guards, negligible at 8-bit scale
        scaled = phase_congruency(gain * camera - 20.0, preset)
        np.testing.assert_allclose(scaled.pc, base.pc, rtol=0, atol=1e-4)
        np.testing.assert_allclose(scaled.pc_orient, base.pc_orient, rtol=0, atol=1e-4)
        np.testing.assert_allclose(scaled.M, base.M, rtol=0, atol=1e-4)


@pytest.mark.parametrize("preset", list(PRESETS))
@pytest.mark.parametrize("shape", [(2, 2), (3, 7), (5, 4), (201, 173), (64, 17)])
def test_odd_and_non_square_sizes(preset, shape):
    image = np.random.default_rng(sum(shape)).uniform(0, 255, shape)
    result = phase_congruency(image, preset)
    assert result.pc.shape == shape and result.pc_orient.shape == (6, *shape)
    for array in (result.pc, result.pc_orient, result.M, result.m, result.orientation):
        assert np.all(np.isfinite(array))


@pytest.mark.parametrize("preset", list(PRESETS))
@pytest.mark.parametrize("value", [0.0, 37.5])
def test_constant_image_gives_zero_maps(preset, value):
    result = phase_congruency(np.full((33, 40), value), preset)
    assert not np.any(result.pc) and not np.any(result.pc_orient)
    np.testing.assert_array_equal(result.M, EPSILON / 2)
    np.testing.assert_array_equal(result.m, -EPSILON / 2)
    np.testing.assert_array_equal(result.orientation, 0)


@pytest.mark.slow
def test_integer_images_and_threads_give_the_same_maps(camera):
    result = phase_congruency(camera)
    as_bytes = phase_congruency(camera.astype(np.uint8))
    np.testing.assert_array_equal(as_bytes.pc_orient, result.pc_orient)
    one_thread = phase_congruency(camera, workers=1)
    np.testing.assert_array_equal(one_thread.pc_orient, result.pc_orient)
    np.testing.assert_array_equal(one_thread.M, result.M)
    np.testing.assert_allclose(one_thread.pc, result.pc, rtol=1e-14, atol=0)


def test_result_is_read_only_and_records_its_parameters(camera):
    result = phase_congruency(camera, "kovesi2010", nscale=5)
    assert result.preset == "kovesi2010" and result.params["nscale"] == 5
    assert "dThetaOnSigma" not in result.params
    with pytest.raises(ValueError):
        result.pc[0, 0] = 1
    with pytest.raises(AttributeError):
        result.pc = None


def test_public_export_and_feature_cache(camera):
    assert fusebench.phase_congruency is phase_congruency
    cache = FeatureCache()
    first = cache.phase_congruency(camera, preset="kovesi2010")
    again = cache.phase_congruency(camera.copy(), preset="kovesi2010", lowpass_grid="filters")
    assert again is first and cache.computed["phase_congruency"] == 1
    odd = camera[:63, :45]
    toolbox = cache.phase_congruency(odd, lowpass_grid="toolbox")
    assert cache.phase_congruency(odd) is not toolbox and cache.computed["phase_congruency"] == 3
    assert toolbox.lowpass_grid == "toolbox"
    assert np.abs(toolbox.pc - cache.phase_congruency(odd).pc).max() > 1e-3


# --- errors ---------------------------------------------------------------------------------------


def test_unknown_names_list_the_valid_ones(camera):
    with pytest.raises(UnknownNameError, match="valid: liu2007, kovesi2010"):
        phase_congruency(camera, "kovesi2013")
    with pytest.raises(UnknownNameError, match="dThetaOnSigma.*valid: .*noiseMethod"):
        phase_congruency(camera, "kovesi2010", dThetaOnSigma=1.2)
    with pytest.raises(UnknownNameError, match="nscales"):
        phase_congruency(camera, nscales=4)
    with pytest.raises(UnknownNameError, match="valid: filters, toolbox"):
        phase_congruency(camera, lowpass_grid="kovesi")


@pytest.mark.parametrize(
    "params",
    [
        {"nscale": 0},
        {"nscale": 2.5},
        {"norient": 0},
        {"sigmaOnf": 1.0},
        {"mult": 1.0},
        {"minWaveLength": 1},
        {"cutOff": 1.5},
        {"k": -1},
        {"noiseMethod": -3},
        {"g": float("nan")},
        {"k": "2"},
        {"dThetaOnSigma": 0},
    ],
)
def test_invalid_parameter_values(camera, params):
    with pytest.raises(ParameterError):
        phase_congruency(camera[:16, :16], **params)


def test_kovesi2010_needs_two_scales(camera):
    with pytest.raises(ParameterError, match="nscale"):
        phase_congruency(camera, "kovesi2010", nscale=1)
    assert np.all(np.isfinite(phase_congruency(camera[:32, :32], nscale=1).pc))


@pytest.mark.parametrize(
    "image",
    [
        np.full((8, 8), np.nan),
        np.array([[0.0, np.inf], [1.0, 2.0]]),
        np.zeros((8, 8, 3)),
        np.zeros(8),
        np.zeros((1, 8)),
        np.zeros((8, 8), dtype=complex),
    ],
)
def test_bad_images_are_refused(image):
    with pytest.raises(InputError):
        phase_congruency(image)


def test_workers_must_be_positive(camera):
    with pytest.raises(ParameterError):
        phase_congruency(camera, workers=0)
