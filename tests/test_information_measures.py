"""nmi, te, qncie and fmi: hand-computed cases, invariants, and the reference copies' numbers.

Oracle numbers (tests/data/information_measures_oracle.json) come from Liu's toolbox and MEFB's
MATLAB files run unchanged in Octave on the inputs :func:`make_case` generates; MEFB's published
table (5 significant digits) is checked on a sample of the MEFB-subset pairs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from published import mefb_table

import fusebench
import fusebench.metrics.fmi
import fusebench.metrics.information_measures
from fusebench.color import matlab_grey
from fusebench.errors import InputError, ParameterError
from fusebench.metrics.features import FeatureCache
from fusebench.metrics.matlab import liu_normalise, matlab_round

ORACLE = json.loads(
    (Path(__file__).parent / "data" / "information_measures_oracle.json").read_text()
)
SHAPE = (37, 45)


def make_case(kind: str, seed: int, shape: tuple[int, int] = SHAPE):
    """Seeded source pair and fused image (the inputs the oracle numbers were computed on)."""
    rng = np.random.default_rng(seed)
    h, w = shape
    y, x = np.mgrid[0:h, 0:w]
    if kind == "random":
        a = rng.integers(0, 256, shape).astype(float)
        b = rng.integers(0, 256, shape).astype(float)
        f = np.round(0.6 * a + 0.4 * b)
    elif kind == "smooth-edges":
        a = np.clip(40 + 3 * x + 60 * (y > h // 2) + rng.normal(0, 4, shape), 0, 255).round()
        b = np.clip(200 - 2 * y - 80 * (x > w // 3) + rng.normal(0, 4, shape), 0, 255).round()
        f = (a + b) / 2  # not integer: the normalisation rounds it
    elif kind == "narrow-range":
        a = rng.integers(50, 90, shape).astype(float)
        b = rng.integers(100, 120, shape).astype(float)
        f = np.maximum(a, b) + rng.integers(0, 3, shape)
    elif kind == "flat-regions":
        a = np.where(x < w // 2, 30.0, rng.integers(0, 256, shape))
        b = np.where(y < h // 2, 220.0, 0.0)
        f = np.where(x < w // 2, b, a)
    else:
        raise ValueError(kind)
    return a, b, f


def named_case(name: str):
    """The oracle input called ``name`` in the fixture (see its comment)."""
    if name == "colour_10":
        channels = [make_case("smooth-edges", 10 + k) for k in range(3)]
        return tuple(np.stack([c[i] for c in channels], axis=2) for i in range(3))
    if name == "grey-sources_20":
        a, b, f = named_case("colour_10")
        return a[..., 0], b[..., 1], f
    kind, _, seed = name.rpartition("_")
    return make_case(kind, int(seed))


def score(metric, fused, sources, **kwargs):
    return fusebench.score(metric, fused, sources=sources, colour="per-channel", **kwargs)


# --- shared pieces -------------------------------------------------------------------------------


def test_matlab_round_takes_halves_away_from_zero():
    assert matlab_round(np.array([0.5, 1.5, 2.5, 2.4999, -0.5])).tolist() == [1, 2, 3, 2, -1]


def test_liu_normalise_stretches_rounds_and_fails_like_the_toolbox_on_constants():
    assert liu_normalise(np.array([10.0, 12.0, 11.0, 20.0])).tolist() == [0, 51, 26, 255]
    zeros = np.zeros((3, 3))
    assert np.array_equal(liu_normalise(zeros), zeros)
    assert np.isnan(liu_normalise(np.full((3, 3), 7.0))).all()
    a, b, _ = make_case("random", 1)
    for metric in ("nmi:liu2012", "te:liu2012", "qncie:liu2012"):
        assert math.isnan(score(metric, np.full(SHAPE, 7.0), [a, b]))


# --- agreement with the reference copies ---------------------------------------------------------


@pytest.mark.parametrize("variant", ["liu2012", "mefb"])
@pytest.mark.parametrize("metric", ["nmi", "te", "qncie"])
def test_copies_agree_with_their_matlab_code(metric, variant):
    for name, values in ORACLE[variant].items():
        if name.startswith("vifb") or metric not in values:
            continue
        a, b, f = named_case(name)
        assert score(f"{metric}:{variant}", f, [a, b]) == pytest.approx(values[metric], rel=1e-12)


@pytest.mark.parametrize("metric", ["nmi", "te", "qncie"])
def test_liu2012_agrees_with_the_toolbox_on_a_real_pair(metric, shared_data):
    vifb = shared_data / "VIFB-checkout"
    images = [
        fusebench.read_image(path, keep_channels=True)[0]
        for path in (
            vifb / "input" / "IR" / "fight.jpg",
            vifb / "input" / "VI" / "fight.jpg",
            vifb / "output" / "fused_images" / "fight_ADF.jpg",
        )
    ]
    a, b, f = (matlab_grey(image) for image in images)
    expected = ORACLE["liu2012"]["vifb-fight-ADF-grey"][metric]
    assert score(f"{metric}:liu2012", f, [a, b]) == pytest.approx(expected, rel=1e-12)


def mefb_sample(subset: Path, pairs: tuple[str, ...], methods: tuple[str, ...]):
    """(pair, method, sources, fused) of MEFB-subset, read as MATLAB's imread does."""
    for folder in sorted(subset.glob("input/*")):
        source_a = next(folder.glob("*_A.*"))
        pair = source_a.name[: -len("_A" + source_a.suffix)]
        if pair not in pairs:
            continue
        sources = [
            fusebench.read_image(path, keep_channels=True)[0]
            for path in (source_a, source_a.with_name(f"{pair}_B{source_a.suffix}"))
        ]
        for method in methods:
            fused_path = next((subset / "output" / "fused_images").glob(f"{pair}_{method}.*"))
            yield pair, method, sources, fusebench.read_image(fused_path, keep_channels=True)[0]


def rounds_to(value: float, published: float, digits: int = 5) -> bool:
    """``value`` rounds to ``published`` at MEFB's 5 significant digits."""
    unit = 10.0 ** (math.floor(math.log10(abs(published))) - digits + 1)
    return abs(value - published) <= 0.5 * unit * (1 + 1e-9)


@pytest.mark.slow
def test_mefb_variants_reproduce_the_published_table(shared_data):
    subset = shared_data / "MEFB-subset"
    _, table = mefb_table(subset)
    checked = 0
    for pair, method, sources, fused in mefb_sample(
        subset, ("Chair", "Garage", "Igloo"), ("DEM", "GFF", "MEFNet", "U2Fusion")
    ):
        features = FeatureCache()
        for metric, name in (("nmi:mefb", "NMI"), ("te:mefb", "TE"), ("qncie:mefb", "Qncie")):
            value = score(metric, fused, sources, features=features)
            assert rounds_to(value, table[pair, method, name]), (pair, method, name, value)
            checked += 1
    assert checked == 36


# --- definitions: hand-computed cases and invariants ----------------------------------------------

# A's rows and F's columns split the grey levels: A and F independent, B = F
HALF_A = np.array([[0.0, 0.0], [255.0, 255.0]])
HALF_F = np.array([[0.0, 255.0], [0.0, 255.0]])


def test_nmi_hand_computed():
    # independent A: MI = 0; B = F: 2·1/(1 + 1) = 1
    assert score("nmi", HALF_F, [HALF_A, HALF_F]) == pytest.approx(1.0, abs=1e-15)


def test_nmi_invariants():
    a, b, f = make_case("smooth-edges", 3)
    assert score("nmi", a, [a, a]) == pytest.approx(2.0, rel=1e-14)
    assert score("nmi", f, [a, b]) == pytest.approx(score("nmi", f, [b, a]), rel=1e-14)
    assert score("nmi", np.full(SHAPE, 9.0), [a, b]) == 0.0
    assert 0.0 < score("nmi", f, [a, b]) < 2.0


def test_te_hand_computed():
    q = 1.85
    # B = F binary and equiprobable: Σ = 2 (1/2)^q / (1/4)^(q−1) = 2^(q−1); independent A gives 0
    expected = (1 - 2 ** (q - 1)) / (1 - q)
    assert score("te", HALF_F, [HALF_A, HALF_F]) == pytest.approx(expected, rel=1e-14)
    assert score("te", HALF_F, [HALF_A, HALF_F], q=3.0) == pytest.approx((1 - 4) / (1 - 3))


def test_te_invariants_and_the_transposed_marginals_of_liu():
    a, b, f = make_case("smooth-edges", 3)
    assert score("te", np.full(SHAPE, 9.0), [a, b]) == pytest.approx(0.0, abs=1e-12)
    assert score("te", f, [a, b]) > 0
    with pytest.raises(ParameterError):
        score("te", f, [a, b], q=1.0)
    # Liu's marginals differ from the definition's unless the histograms are symmetric
    assert score("te:liu2012", a, [a, a]) == pytest.approx(
        score("te", liu_normalise(a), [liu_normalise(a)] * 2)
    )
    assert score("te:liu2012", f, [a, b]) != pytest.approx(
        score("te", liu_normalise(f), [liu_normalise(a), liu_normalise(b)]), rel=1e-3
    )


def test_qncie_invariants():
    rng = np.random.default_rng(7)
    # NCC(X, X) = H_256(X): 1 for a flat histogram, so identical images give R = ones, Q = 1
    flat = rng.permutation(np.repeat(np.arange(256.0), 4)).reshape(32, 32)
    assert score("qncie", flat, [flat, flat]) == pytest.approx(1.0, rel=1e-12)
    # NCC of independent images is near 0: R ≈ I gives 1 + log_256(1/3) ≈ 0.80
    noise = [rng.integers(0, 256, (400, 400)).astype(float) for _ in range(3)]
    assert score("qncie", noise[2], noise[:2]) == pytest.approx(1 + math.log(1 / 3, 256), abs=0.02)
    a, b, f = make_case("random", 1)
    assert score("qncie", f, [a, b]) == pytest.approx(score("qncie", f, [b, a]), rel=1e-12)


def test_mefb_wrapper_scores_the_first_channel_against_grey_sources():
    a, b, f = named_case("grey-sources_20")
    for metric in ("nmi", "te", "qncie"):
        assert score(f"{metric}:mefb", f, [a, b]) == score(f"{metric}:liu2012", f[..., 0], [a, b])
    with pytest.raises(InputError, match="grey images only"):
        score("nmi:mefb", f[..., 0], [np.stack([a] * 3, axis=2), np.stack([b] * 3, axis=2)])


# --- fmi -----------------------------------------------------------------------------------------


def test_matlab_sobel_edges_marks_one_column_of_a_step():
    step = np.zeros((6, 16))
    step[:, 8:] = 255.0
    edges = fusebench.metrics.fmi.matlab_sobel_edges(step)
    # columns 7 and 8 have equal strength: thinning keeps the one whose right neighbour is weaker
    assert np.array_equal(np.flatnonzero(edges.any(axis=0)), [8]) and edges[:, 8].all()


@pytest.mark.slow
def test_fmi_mefb_agrees_with_the_authors_code():
    for name, values in ORACLE["mefb"].items():
        if "fmi" in values:
            a, b, f = named_case(name)
            assert score("fmi:mefb", f, [a, b]) == pytest.approx(values["fmi"], rel=1e-12)


def test_fmi_mefb_reproduces_the_published_table(shared_data):
    subset = shared_data / "MEFB-subset"
    _, table = mefb_table(subset)
    checked = 0
    for pair, method, sources, fused in mefb_sample(
        subset, ("Chair", "Igloo"), ("GFF", "MEF-GAN", "U2Fusion")
    ):
        value = score("fmi:mefb", fused, sources)
        assert rounds_to(value, table[pair, method, "FMI"]), (pair, method, value)
        checked += 1
    assert checked == 6


def test_fmi_edge_table_equals_the_direct_computation(monkeypatch):
    from fusebench.metrics import fmi as fmi_module

    a, b, f = make_case("flat-regions", 5)
    by_table = score("fmi", f, [a, b], feature="edge")
    monkeypatch.setattr(fmi_module, "LOOKUP_WINDOW", 0)
    assert score("fmi", f, [a, b], feature="edge") == pytest.approx(by_table, abs=1e-15)


def test_fmi_definition_invariants():
    a, b, f = make_case("smooth-edges", 3, shape=(20, 24))
    assert score("fmi", a, [a, a]) == 1.0
    for feature in ("none", "gradient", "edge", "dct", "wavelet"):
        value = score("fmi", f, [a, b], feature=feature)
        assert 0.0 < value < 1.0, feature
        assert value == pytest.approx(score("fmi", f, [b, a], feature=feature), rel=1e-12)
    # two flat windows, whatever their grey levels, rescale to one uniform PDF: FMI 1
    assert score("fmi", np.full((5, 5), 3.0), [np.full((5, 5), 9.0)] * 2) == pytest.approx(1.0)
    with pytest.raises(ParameterError):
        score("fmi", f, [a, b], feature="sift")
    with pytest.raises(ParameterError):
        score("fmi", f, [a, b], window=4)


def _direct_window_fmi(source, fused):
    """The cell-by-cell Fast-FMI of window PDF rows (the L × L joint table formed explicitly):
    the reference the module's segment form is checked against."""
    from fusebench.metrics.fmi import _entropy_terms, _sequential_sum

    length = source.shape[1]
    positions = np.arange(1.0, length + 1)
    centred_s = source - (_sequential_sum(source) / length)[:, None]
    centred_f = fused - (_sequential_sum(fused) / length)[:, None]
    covariance = _sequential_sum(centred_s * centred_f)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(
            covariance == 0,
            0.0,
            covariance
            / np.sqrt(
                _sequential_sum(centred_s * centred_s) * _sequential_sum(centred_f * centred_f)
            ),
        )
    spreads = [
        np.sqrt(np.maximum(pdf @ positions**2 - (pdf @ positions) ** 2, 0.0))
        for pdf in (source, fused)
    ]
    source_cdf = np.cumsum(source, axis=1)[:, None, :]
    fused_cdf = np.cumsum(fused, axis=1)[:, :, None]
    bound = np.where(
        (c >= 0)[:, None, None],
        np.minimum(fused_cdf, source_cdf),
        np.maximum(fused_cdf + source_cdf - 1.0, 0.0),
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        bound_correlation = (bound - fused_cdf * source_cdf).sum(axis=(1, 2)) / (
            spreads[0] * spreads[1]
        )
        weight = np.where(
            (c == 0) | (spreads[0] == 0) | (spreads[1] == 0), 0.0, c / bound_correlation
        )
    mass = np.diff(np.diff(np.pad(bound, ((0, 0), (1, 0), (1, 0))), axis=1), axis=2)
    joint = (
        weight[:, None, None] * mass
        + (1 - weight)[:, None, None] * fused[:, :, None] * source[:, None, :]
    )
    joint_entropy = _entropy_terms(joint).sum(axis=(1, 2))
    source_entropy = _entropy_terms(source).sum(axis=1)
    fused_entropy = _entropy_terms(fused).sum(axis=1)
    information = source_entropy + fused_entropy - joint_entropy
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(information == 0, 0.0, 2 * information / (source_entropy + fused_entropy))


def _direct_fmi(fused, sources, feature, window=3):
    """The metric window by window through :func:`_direct_window_fmi` (no table, no chunks)."""
    from fusebench.metrics import fmi as im

    fused_rows = im._window_rows(im.fmi_feature(fused, feature), window)
    total = np.zeros(fused_rows.shape[0])
    for source in sources:
        source_rows = im._window_rows(im.fmi_feature(source, feature), window)
        unequal = np.any(source_rows != fused_rows, axis=1)
        values = np.ones(len(unequal))
        values[unequal] = _direct_window_fmi(
            im._window_pdfs(source_rows[unequal]), im._window_pdfs(fused_rows[unequal])
        )
        total += values
    return float(np.mean(total / len(sources)))


@pytest.mark.slow
@pytest.mark.parametrize("feature", ["none", "gradient", "edge", "dct", "wavelet"])
def test_fmi_fast_path_equals_the_direct_computation(feature):
    for seed in range(3):
        rng = np.random.default_rng(seed)
        a = rng.integers(0, 256, (19, 23)).astype(float)
        b = rng.integers(0, 256, (19, 23)).astype(float)
        a[2:9, 3:12] = 17.0  # flat windows, equal in both sources and not
        b[5:12, 8:16] = 200.0
        b[14:, :6] = a[14:, :6]
        f = np.round(0.6 * a + 0.4 * b)
        f[2:7, 3:8] = 90.0
        f[14:, :4] = a[14:, :4]
        for fused in (f, rng.integers(0, 256, (19, 23)).astype(float)):
            expected = _direct_fmi(fused, [a, b], feature)
            assert score("fmi", fused, [a, b], feature=feature) == pytest.approx(
                expected, rel=1e-12
            )
    # the edge table over every pair of binary 3 × 3 patterns, against the direct values
    if feature == "edge":
        from fusebench.metrics import fmi as im

        table = im._binary_window_table(3).reshape(512, 512)
        codes = np.arange(512)
        pdfs = im._window_pdfs(((codes[:, None] >> np.arange(9)) & 1).astype(np.float64))
        for source_code in (0, 1, 7, 100, 255, 256, 510, 511):
            direct = _direct_window_fmi(np.broadcast_to(pdfs[source_code], pdfs.shape), pdfs)
            direct[source_code] = 1.0  # equal windows score 1
            np.testing.assert_allclose(table[source_code], direct, rtol=1e-12, atol=1e-14)
