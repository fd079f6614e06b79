"""Phase-congruency metrics pref, fssim, pblind, fblind, pblind_prime (docs/metrics.md).

The building blocks are tested on hand-made maps; the registered metrics end to end on the real
phase congruency (liu2007) through the feature cache; ``pblind_prime:liu2012`` against Liu's
``metricZhao.m`` run by Octave (tests/data/qp_octave.json).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import ndimage
from structure_cases import synthetic_case

import fusebench
from fusebench.errors import InputError
from fusebench.metrics.features import FeatureCache
from fusebench.metrics.pblind_prime import pblind_prime_score, pblind_prime_sources
from fusebench.metrics.pc_metrics import fssim_map, window_correlations
from fusebench.metrics.structural import WindowStatistics, window_statistics
from fusebench.metrics.windows import GAUSSIAN_KERNEL, Window, box_sums, local_moments
from fusebench.registry import METRICS

PC_METRICS = ("pref", "fssim", "pblind", "fblind", "pblind_prime")
BLIND = ("pblind", "fblind", "pblind_prime")

# --- the pref window rule on 5×5 windows ---------------------------------------------------------

TOP_ROW = np.zeros((5, 5))
TOP_ROW[0] = 1.0
TOP_TWO_ROWS = np.zeros((5, 5))
TOP_TWO_ROWS[:2] = 1.0


def single_window(first: np.ndarray, second: np.ndarray) -> float:
    result = window_correlations(first, second)
    assert result.shape == (1, 1)
    return float(result[0, 0])


def test_window_rule_guards_by_hand():
    zero, constant, other_constant = np.zeros((5, 5)), np.full((5, 5), 0.3), np.full((5, 5), 0.5)
    assert single_window(zero, zero) == 1.0  # a + b = 0: no feature in either
    assert single_window(zero, TOP_ROW) == 0.0  # a·b = 0: a feature in one only
    assert single_window(TOP_ROW, zero) == 0.0
    assert single_window(constant, constant) == 1.0  # zero variance, windows equal
    assert single_window(constant, other_constant) == 0.0  # zero variance, windows differ
    assert single_window(constant, TOP_ROW) == 0.0  # one flat, one varying
    tiny = np.full((5, 5), 1e-200)  # a·b underflows; a, b are not 0
    assert single_window(tiny, tiny) == 1.0


def test_window_correlation_by_hand():
    # x = top row (Σx = Σx² = 5), y = top two rows (Σy = Σy² = 10), Σxy = 5, n = 25:
    # Σ(x − x̄)² = 5 − 25/25 = 4, Σ(y − ȳ)² = 10 − 100/25 = 6, Σ(x − x̄)(y − ȳ) = 5 − 50/25 = 3,
    # r = 3/√24 = √6/4.
    assert single_window(TOP_ROW, TOP_TWO_ROWS) == pytest.approx(math.sqrt(6) / 4, rel=1e-14)
    # y = the other four rows: Σy = 20, Σxy = 0 → cross −4, Σ(y − ȳ)² = 20 − 16 = 4, r = −1.
    assert single_window(TOP_ROW, 1.0 - TOP_ROW) == pytest.approx(-1.0, rel=1e-14)
    # contrast and offset do not change r
    assert single_window(3 * TOP_ROW + 0.2, TOP_TWO_ROWS) == pytest.approx(
        math.sqrt(6) / 4, rel=1e-12
    )


def test_near_constant_windows_keep_their_correlation():
    # 0.5 + 1e-9·x: a one-pass Σx² − (Σx)²/n would lose all digits of the 1e-18 scatter.
    assert single_window(0.5 + 1e-9 * TOP_ROW, TOP_TWO_ROWS) == pytest.approx(
        math.sqrt(6) / 4, rel=1e-6
    )


def brute_force_window_rule(first: np.ndarray, second: np.ndarray, size: int = 5) -> np.ndarray:
    """The rule window by window, straight from docs/metrics.md."""
    rows, cols = first.shape[0] - size + 1, first.shape[1] - size + 1
    result = np.empty((rows, cols))
    for i in range(rows):
        for j in range(cols):
            x, y = first[i : i + size, j : j + size], second[i : i + size, j : j + size]
            a, b = x.sum(), y.sum()
            if a + b == 0:
                result[i, j] = 1.0
            elif a * b == 0:
                result[i, j] = 0.0
            elif x.std() == 0 or y.std() == 0:
                result[i, j] = float(np.array_equal(x, y))
            else:
                result[i, j] = np.corrcoef(x.ravel(), y.ravel())[0, 1]
    return result


def test_window_rule_matches_a_window_by_window_evaluation():
    rng = np.random.default_rng(11)
    first, second = rng.random((30, 34)), rng.random((30, 34))
    first[:9] = 0.0  # empty windows in one map
    second[4:14] = 0.0  # ... overlapping empty windows in the other
    first[18:, 20:] = 0.3  # flat windows, equal ...
    second[20:, 18:] = 0.3
    second[:, :6] = 0.7  # ... and unequal
    expected = brute_force_window_rule(first, second)
    np.testing.assert_allclose(window_correlations(first, second), expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(
        window_correlations(first, second), window_correlations(second, first)
    )


def test_window_sums_are_exact_box_sums():
    image = np.arange(42.0).reshape(6, 7)
    expected = [[image[i : i + 5, j : j + 5].sum() for j in range(3)] for i in range(2)]
    np.testing.assert_array_equal(box_sums(image, 5), expected)


def test_window_rule_rejects_bad_maps():
    with pytest.raises(InputError, match="non-negative"):
        window_correlations(-TOP_ROW, TOP_ROW)
    with pytest.raises(InputError, match="at least 5×5"):
        window_correlations(np.zeros((4, 9)), np.zeros((4, 9)))


# --- the FSSIM map and shared window moments -----------------------------------------------------


def test_fssim_map_matches_the_direct_formula_on_one_window():
    rng = np.random.default_rng(5)
    reference, fused = rng.uniform(0, 255, (11, 11)), rng.uniform(0, 255, (11, 11))
    pc_reference, pc_fused = rng.random((11, 11)), rng.random((11, 11))
    weights = np.outer(GAUSSIAN_KERNEL, GAUSSIAN_KERNEL)

    def mean(image):
        return float(np.sum(weights * image))

    def covariance(x, y):
        return mean(x * y) - mean(x) * mean(y)

    c1, c2, c3 = (0.01 * 255) ** 2, (0.03 * 255) ** 2, 1e-4
    sd_r, sd_f = math.sqrt(covariance(reference, reference)), math.sqrt(covariance(fused, fused))
    luminance = (2 * mean(reference) * mean(fused) + c1) / (
        mean(reference) ** 2 + mean(fused) ** 2 + c1
    )
    contrast = (2 * sd_r * sd_f + c2) / (sd_r**2 + sd_f**2 + c2)
    structure = (covariance(pc_reference, pc_fused) + c3) / (
        math.sqrt(covariance(pc_reference, pc_reference) * covariance(pc_fused, pc_fused)) + c3
    )
    result = fssim_map(
        window_statistics(reference, fused), window_statistics(pc_reference, pc_fused), 255.0
    )
    assert result.shape == (1, 1)
    assert result[0, 0] == pytest.approx(luminance * contrast * structure, rel=1e-12)


def test_fssim_map_of_flat_pc_and_identical_images():
    rng = np.random.default_rng(6)
    image, zero_pc = rng.uniform(0, 255, (20, 20)), np.zeros((20, 20))
    np.testing.assert_allclose(
        fssim_map(window_statistics(image, image), window_statistics(zero_pc, zero_pc), 255.0),
        1.0,
        rtol=1e-12,
    )


def paired_statistics(x, y, shape):
    """The statistics from each image's own moments, as fssim and fblind combine them."""
    window = Window.gaussian(shape)
    return WindowStatistics.from_moments(local_moments(x, window), local_moments(y, window))


@pytest.mark.parametrize("shape", ["valid", "same"])
def test_paired_statistics_equal_window_statistics(shape):
    rng = np.random.default_rng(8)
    x, y = rng.random((23, 17)), rng.random((23, 17))
    shared = paired_statistics(x, y, shape)
    direct = window_statistics(x, y, shape)
    for name in ("mean_x", "mean_y", "var_x", "var_y", "cov_xy"):
        np.testing.assert_array_equal(getattr(shared, name), getattr(direct, name))
    # 8-bit arrays: x² and x·y must not wrap around
    x8, y8 = (np.round(255 * x)).astype(np.uint8), (np.round(255 * y)).astype(np.uint8)
    shared8 = paired_statistics(x8, y8, shape)
    direct8 = window_statistics(x8.astype(float), y8.astype(float), shape)
    np.testing.assert_array_equal(shared8.cov_xy, direct8.cov_xy)
    np.testing.assert_array_equal(shared8.var_x, direct8.var_x)


# --- P′blind on synthetic feature maps -----------------------------------------------------------


def literal_pblind_prime(sources, fused, threshold=0.1):
    """docs/metrics.md / metricZhao.m for N sources, transcribed pixel rule by pixel rule."""
    pcs = [s.pc for s in sources]
    pc_max = np.max(pcs, axis=0)
    winners = [np.argmax([p[i, j] for p in pcs[::-1]]) for i, j in np.ndindex(pc_max.shape)]
    winner = (len(pcs) - 1 - np.array(winners)).reshape(pc_max.shape)  # ties → later source
    masks = [p > threshold for p in pcs] + [pc_max > threshold]
    value = 1.0
    for feature in ("pc", "M", "m"):
        maps = [getattr(s, feature) for s in sources]
        max_map = np.choose(winner, maps)
        scores = []
        for candidate, mask in zip(maps + [max_map], masks):
            stats = window_statistics(candidate * mask, getattr(fused, feature), shape="same")
            c = (stats.cov_xy + 1e-4) / (np.sqrt(np.abs(stats.var_x * stats.var_y)) + 1e-4)
            scores.append(np.where(mask, c, 0.0))
        value *= np.max(scores, axis=0).sum() / masks[-1].sum()
    return value


def synthetic_features(rng: np.random.Generator, shape=(24, 28)) -> SimpleNamespace:
    pc = ndimage.gaussian_filter(rng.random(shape), 1.0)
    pc = np.clip((pc - pc.min()) / np.ptp(pc) - 0.3, 0.0, 1.0)  # zero areas, as real PC
    return SimpleNamespace(
        pc=pc, M=pc * rng.uniform(0.5, 1.0, shape), m=pc * rng.uniform(0.0, 0.2, shape)
    )


@pytest.mark.parametrize("count", [2, 3])
def test_pblind_prime_matches_the_literal_definition(count):
    rng = np.random.default_rng(count)
    sources = [synthetic_features(rng) for _ in range(count)]
    sources[1].pc[:4] = sources[0].pc[:4]  # tied PC with different moments: the later wins
    fused = synthetic_features(rng)
    value = pblind_prime_score(pblind_prime_sources(sources), fused)
    assert value == pytest.approx(literal_pblind_prime(sources, fused), rel=1e-12)


def test_pblind_prime_tie_takes_the_later_sources_moments():
    rng = np.random.default_rng(4)
    first = synthetic_features(rng)
    second = SimpleNamespace(pc=first.pc.copy(), M=first.M * 0.5, m=first.m * 0.5)
    max_candidate = pblind_prime_sources([first, second]).candidates["M"].maps[-1]
    np.testing.assert_array_equal(max_candidate, np.where(first.pc > 0.1, second.M, 0.0))


def test_pblind_prime_guard_without_source_features():
    rng = np.random.default_rng(9)
    flat = SimpleNamespace(
        pc=np.zeros((16, 16)), M=np.full((16, 16), 5e-5), m=np.full((16, 16), -5e-5)
    )
    empty = pblind_prime_sources([flat, flat])
    assert empty.feature_count == 0
    assert pblind_prime_score(empty, flat) == 1.0  # nothing to preserve
    assert pblind_prime_score(empty, synthetic_features(rng, (16, 16))) == 0.0  # features invented


# --- registration --------------------------------------------------------------------------------


def test_metadata():
    listed = {
        m["name"]: m
        for m in fusebench.list_metrics()
        if m["name"] in PC_METRICS and m["variant"] == "default"
    }
    assert set(listed) == set(PC_METRICS)
    for name, meta in listed.items():
        assert meta["direction"] == "higher"
        assert meta["kind"] == ("reference" if name in ("pref", "fssim") else "blind")
        assert "features" in meta["inputs"]  # phase congruency comes from the feature cache
        assert meta["params"]["preset"] == "liu2007"
        assert "Liu" in meta["citation"] and "2007" in meta["citation"]
    assert listed["pref"]["range"] == listed["pblind"]["range"] == (0.0, 1.0)
    assert listed["fssim"]["range"] == listed["fblind"]["range"] == (-1.0, 1.0)
    assert listed["pblind_prime"]["range"] == (-1.0, 1.0)
    assert "Zhao" in listed["pblind_prime"]["citation"]
    assert listed["pblind_prime"]["params"]["threshold"] == 0.1
    assert listed["pblind_prime"]["params"]["lowpass_grid"] == "filters"
    toolbox = next(
        m
        for m in fusebench.list_metrics()
        if m["name"] == "pblind_prime" and m["variant"] == "liu2012"
    )
    assert "Zhao" in toolbox["citation"] and "Liu" in toolbox["citation"]
    assert "lowpass_grid" not in toolbox["params"]  # pinned: metricZhao.m has no options


# --- end to end, on the real phase congruency ----------------------------------------------------


@pytest.fixture(scope="module")
def pair():
    return fusebench.load_dataset("multifocus", mask="halves", images=("camera",), size=128)[0]


@pytest.fixture(scope="module")
def cache():
    """One cache for the module: every image's PC is computed once."""
    return FeatureCache()


def score(metric, fused, sample, cache, **kwargs):
    sources = kwargs.pop("sources", sample.sources)
    supplied = (
        {"reference": kwargs.pop("reference", sample.reference)}
        if metric in ("pref", "fssim")
        else {"sources": sources}
    )
    return fusebench.score(
        metric, fused, data_range=sample.data_range, features=cache, **supplied, **kwargs
    )


def as_image(array: np.ndarray) -> np.ndarray:
    return np.clip(np.round(array), 0, 255)


@pytest.fixture(scope="module")
def fusions(pair):
    first, second = pair.sources
    perfect = np.where(pair.meta["focus_map"], first, second)
    assert np.array_equal(perfect, pair.reference)
    return {
        "perfect": perfect,
        "average": as_image((first + second) / 2),
        "copy A": first,
        "copy B": second,
    }


def test_reference_metrics_of_an_image_with_itself(pair, cache):
    for metric in ("pref", "fssim"):
        assert score(metric, pair.reference, pair, cache) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.slow
def test_metrics_agree_with_their_definitions_on_real_pc(pair, cache, fusions):
    """The cached-moment paths equal the direct computations of docs/metrics.md."""
    fused, reference = fusions["average"], pair.reference
    pc_fused, pc_reference = (cache.phase_congruency(image).pc for image in (fused, reference))
    direct_fssim = np.mean(
        fssim_map(
            window_statistics(reference, fused), window_statistics(pc_reference, pc_fused), 255.0
        )
    )
    assert score("fssim", fused, pair, cache) == pytest.approx(direct_fssim, rel=1e-12)
    # the window rule on real PC values (flat zero areas, edges) against the window-by-window loop
    corner = np.s_[:40, 70:110]  # holds all-zero windows of the reference PC
    np.testing.assert_allclose(
        window_correlations(pc_reference[corner], pc_fused[corner]),
        brute_force_window_rule(pc_reference[corner], pc_fused[corner]),
        rtol=0,
        atol=1e-12,
    )
    assert score("pref", fused, pair, cache) == np.mean(
        np.abs(window_correlations(pc_reference, pc_fused))
    )
    sources = [cache.phase_congruency(source) for source in pair.sources]
    assert score("pblind_prime", fused, pair, cache) == pytest.approx(
        literal_pblind_prime(sources, cache.phase_congruency(fused)), rel=1e-12
    )


@pytest.mark.parametrize("metric", ["pref", "fssim"])
def test_reference_metrics_decrease_with_blur_and_noise(pair, cache, metric):
    reference = pair.reference
    blurred = [as_image(ndimage.gaussian_filter(reference, sigma)) for sigma in (0.5, 1, 2, 4)]
    rng = np.random.default_rng(21)
    noise = rng.normal(0.0, 1.0, reference.shape)
    noisy = [as_image(reference + level * noise) for level in (4, 8, 16, 32)]
    for series in (blurred, noisy):
        values = [score(metric, image, pair, cache) for image in series]
        assert all(np.diff(values) < 0), values
        assert 0.0 < values[-1] < values[0] < 1.0


@pytest.mark.parametrize("metric", BLIND)
def test_blind_metrics_rank_the_perfect_fusion_first(pair, cache, fusions, metric):
    values = {name: score(metric, image, pair, cache) for name, image in fusions.items()}
    low, high = METRICS.get(metric).meta["range"]
    assert all(low <= v <= high + 1e-12 for v in values.values()), values
    assert values["perfect"] > values["average"], values
    if metric == "pblind_prime":
        assert values["perfect"] > max(values["copy A"], values["copy B"]), values
    else:
        # pblind and fblind keep the best match over the sources: a copy of a source matches it
        # exactly and gets their maximum, 1 — the perfect fusion cannot beat it.
        assert values["copy A"] == values["copy B"] == 1.0, values
        assert values["perfect"] < 1.0


@pytest.mark.parametrize("metric", BLIND)
def test_blind_metrics_are_symmetric_and_generalise(pair, cache, fusions, metric):
    first, second = pair.sources
    fused = fusions["average"]
    value = score(metric, fused, pair, cache)
    assert score(metric, fused, pair, cache, sources=[second, first]) == pytest.approx(
        value, abs=1e-12
    )
    # N = 3: a repeated source adds nothing to a maximum over the sources
    assert score(metric, fused, pair, cache, sources=[first, second, second]) == pytest.approx(
        value, abs=1e-12
    )


def test_identical_sources_and_fused_image(pair, cache, fusions):
    image = pair.reference
    identical = {
        metric: score(metric, image, pair, cache, sources=[image, image]) for metric in BLIND
    }
    assert identical["pblind"] == 1.0 and identical["fblind"] == 1.0  # their maximum
    # pblind_prime masks the sources' maps but not the fused one: below 1, yet above any
    # fusion of the defocused pair
    assert identical["pblind_prime"] < 1.0
    others = [
        score("pblind_prime", f, pair, cache, sources=[image, image])
        for f in (fusions["average"], fusions["copy A"])
    ]
    assert identical["pblind_prime"] > max(others)


def test_constant_images_give_defined_values(cache):
    flat, other_flat = np.full((32, 32), 80.0), np.full((32, 32), 160.0)
    texture = as_image(np.random.default_rng(2).uniform(0, 255, (32, 32)))

    def flat_score(metric, fused):
        return fusebench.score(
            metric, fused, sources=[flat, other_flat], reference=flat, features=cache
        )

    for fused in (flat, other_flat, texture):
        for metric in PC_METRICS:
            assert math.isfinite(flat_score(metric, fused)), (metric, fused[0, 0])
    # all-zero PC everywhere: every window is "no feature in either" → 1
    assert flat_score("pref", other_flat) == 1.0
    # flat intensities and PC: c = C2/C2 = f = C3/C3 = 1, fssim is the luminance term alone
    c1 = (0.01 * 255) ** 2
    assert flat_score("fssim", other_flat) == pytest.approx(
        (2 * 80 * 160 + c1) / (80**2 + 160**2 + c1), rel=1e-12
    )
    assert flat_score("fblind", other_flat) == 1.0  # it equals a source
    assert flat_score("pblind", other_flat) == 1.0
    assert flat_score("pblind_prime", other_flat) == 1.0  # |m_max| = 0, fused featureless
    assert flat_score("pblind_prime", texture) == 0.0  # |m_max| = 0, fused has features


@pytest.mark.slow
def test_feature_cache_computes_each_pc_once(pair, fusions):
    first, second = pair.sources
    fused_images = [
        fusions["average"],
        as_image(np.maximum(first, second)),
        as_image(np.minimum(first, second)),
        as_image(ndimage.gaussian_filter(fusions["average"], 1.0)),
        as_image(0.7 * first + 0.3 * second),
        as_image(0.3 * first + 0.7 * second),
    ]
    blind_only = FeatureCache()
    for fused in fused_images:
        for metric in BLIND:
            score(metric, fused, pair, blind_only)
    assert blind_only.computed["phase_congruency"] == 2 + 6  # the count
    features = FeatureCache()
    for fused in fused_images:
        for metric in PC_METRICS:
            score(metric, fused, pair, features)
    # 2 sources + 6 fused images + the reference (of pref and fssim)
    assert features.computed["phase_congruency"] == 2 + 6 + 1
    assert features.computed["fssim_moments"] == 2 + 6 + 1
    assert features.computed["pblind_prime_sources"] == 1
    # the perfect fusion is the reference: its PC is already known
    for metric in PC_METRICS:
        score(metric, fusions["perfect"], pair, features)
    assert features.computed["phase_congruency"] == 2 + 6 + 1


def test_window_moments_are_shared_between_metrics(pair, fusions):
    first, second = pair.sources
    features = FeatureCache()
    for fused in (fusions["average"], as_image(np.maximum(first, second))):
        for metric in (*PC_METRICS, "piella_q:liu2012"):
            score(metric, fused, pair, features)
    images = 2 + 2 + 1  # the sources, the fused images and the reference
    # the PC maps' 5×5 window moments: pref and pblind share the fused image's
    assert features.computed["pc_window_moments"] == images
    assert features.computed["pblind_candidates"] == 1  # the sources' side, once per sample
    # the intensities' ssim-window moments: fssim, fblind and Piella's liu2012 share them
    assert features.computed["window_moments"] == images


# --- Liu's toolbox: pblind_prime:liu2012 against metricZhao.m under Octave ----------------------

QP_OCTAVE = json.loads((Path(__file__).parent / "data" / "qp_octave.json").read_text())["cases"]


@pytest.mark.parametrize(
    "case", QP_OCTAVE, ids=lambda case: f"{case['kind']}-{case['seed']}-{case['shape']}"
)
def test_pblind_prime_liu2012_matches_metric_zhao(case):
    """Agreement ≤ 4e-15 relative on every case; the documented low-pass grid (the default) is
    0.4–2.8 % off where a side is odd and equal where both are even."""
    shape = tuple(case["shape"])
    first, second, fused = synthetic_case(case["kind"], case["seed"], shape)
    features = FeatureCache()
    expected = case["metricZhao"]
    value = fusebench.score(
        "pblind_prime:liu2012", fused, sources=[first, second], features=features
    )
    assert value == pytest.approx(expected, rel=1e-12)
    default = fusebench.score("pblind_prime", fused, sources=[first, second], features=features)
    if all(side % 2 == 0 for side in shape):
        assert default == pytest.approx(expected, rel=1e-12)
    else:
        assert abs(default - expected) > 3e-3 * expected
