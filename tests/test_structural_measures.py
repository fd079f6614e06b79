"""Structure and edge metrics qsf, qm, qc, qy and the mefb/cddfuse variants of qabf, piella_qw,
pblind_prime: hand-computed cases, invariants, the reference code's numbers (Octave running Liu's
toolbox and MEFB, CDDFuse's evaluator: tests/data/structure_oracle.json) and MEFB's table."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from published import mefb_table
from structure_cases import CASES, synthetic_case

import fusebench
from fusebench.color import matlab_grey
from fusebench.errors import InputError
from fusebench.metrics.features import FeatureCache
from fusebench.metrics.structural_measures import (
    extended_spatial_frequency,
    haar_details,
    reference_spatial_frequency,
)

FIXTURE = json.loads((Path(__file__).parent / "data" / "structure_oracle.json").read_text())
SHAPES = {(kind, seed): shape for kind, seed, shape in CASES}


def case_images(tag: str, shared: Path | None = None):
    """(A, B, F) of a fixture tag, the arrays the oracle was given."""
    if tag == "vifb-fight-ADF":

        def grey(path):
            image = fusebench.read_image(path, keep_channels=True)[0]
            return matlab_grey(image) if image.ndim == 3 else image

        root = shared / "VIFB-checkout"
        return (
            grey(root / "input/IR/fight.jpg"),
            grey(root / "input/VI/fight.jpg"),
            grey(root / "output/fused_images/fight_ADF.jpg"),
        )
    if tag == "mefb-Chair-GFF":
        root = shared / "MEFB-subset"
        return tuple(
            fusebench.read_image(root / path, keep_channels=True)[0]
            for path in (
                "input/Chair/Chair_A.jpg",
                "input/Chair/Chair_B.jpg",
                "output/fused_images/Chair_GFF.jpg",
            )
        )
    kind, seed, *view = tag.split("-")
    a, b, f = synthetic_case(kind, int(seed), SHAPES[kind, int(seed)])
    return {
        "": (a, b, f),
        "rgb": (a, b, f),
        "greyfused": (a, b, f[..., 1]),
        "greysources": (a[..., 0], b[..., 2], f),
        "greyfirst": (a[..., 0], b, f),
        "greysecond": (a, b[..., 0], f),
    }["".join(view)]


def spec_of(key: str) -> str:
    variant, name = key.split(":")
    return f"{name}:{variant}"


ORACLE = [(tag, key) for tag, values in FIXTURE["octave"].items() for key in values]
# MEFB's Chair holds flat windows: there Octave's result is its own round-off (module docstring)
ROUND_OFF = {("mefb-Chair-GFF", "mefb:qc"): 1e-3}


@pytest.mark.slow
@pytest.mark.parametrize("tag, key", [pytest.param(t, k, id=f"{t}-{k}") for t, k in ORACLE])
def test_reference_code_numbers(tag, key, request):
    shared = request.getfixturevalue("shared_data") if tag.startswith(("vifb", "mefb")) else None
    a, b, f = case_images(tag, shared)
    expected = FIXTURE["octave"][tag][key]
    if expected == "error":  # MEFB's wrapper stops with an index error
        with pytest.raises(InputError, match="grey and one colour"):
            fusebench.score(spec_of(key), f, sources=[a, b])
        return
    value = fusebench.score(spec_of(key), f, sources=[a, b], colour="per-channel")
    if expected is None:
        assert math.isnan(value)
    else:
        assert value == pytest.approx(expected, rel=ROUND_OFF.get((tag, key), 1e-10))


@pytest.mark.slow
@pytest.mark.parametrize("tag", sorted(FIXTURE["cddfuse_qabf"]))
def test_qabf_cddfuse_matches_the_evaluator(tag, request):
    """The evaluator computes in float32 (its images are float32): agreement ~5e-8."""
    if tag.startswith("vifb"):
        root = request.getfixturevalue("shared_data") / "VIFB-checkout"
        _, pair, method = tag.split("-")

        def read(path):
            return np.round(matlab_grey(fusebench.read_image(root / path, keep_channels=True)[0]))

        a, b = read(f"input/IR/{pair}.jpg"), read(f"input/VI/{pair}.jpg")
        f = read(f"output/fused_images/{pair}_{method}.jpg")
    else:
        a, b, f = case_images(tag)
    value = fusebench.score("qabf:cddfuse", f, sources=[a, b])
    assert value == pytest.approx(FIXTURE["cddfuse_qabf"][tag], rel=2e-7)
    if tag.startswith("vifb"):  # real images have ties g_X = g_F > 0, where the scales differ
        assert value != fusebench.score("qabf:hong2007", f, sources=[a, b])


# --- hand-computed cases and invariants -----------------------------------------------------------


def test_extended_spatial_frequency_by_hand():
    image = np.array([[0.0, 2.0], [4.0, 10.0]])
    # rows: 2², 6²; columns: 4², 8²; main diagonal 10²; secondary (4 − 2)²; M N = 4
    expected = math.sqrt((4 + 36) / 4 + (16 + 64) / 4 + math.sqrt(0.5) * (100 + 4) / 4)
    assert extended_spatial_frequency(image) == pytest.approx(expected, rel=1e-15)
    # the reference takes the larger |difference| per direction and pixel
    other = np.array([[0.0, -5.0], [1.0, 10.0]])
    largest = math.sqrt((25 + 81) / 4 + (16 + 225) / 4 + math.sqrt(0.5) * (100 + 36) / 4)
    assert reference_spatial_frequency([image, other]) == pytest.approx(largest, rel=1e-15)


def test_qsf_sign_and_zero():
    a, b, f = synthetic_case("smooth", 3, (72, 96))
    assert fusebench.score("qsf", a, sources=[a, np.zeros_like(a)]) == 0.0
    assert fusebench.score("qsf", (a + b) / 2, sources=[a, b]) < 0  # averaging under-fuses
    assert math.isnan(fusebench.score("qsf", f, sources=[np.ones_like(a), np.ones_like(a)]))


def test_haar_details_match_buildwpyr():
    """buildWpyr(x, 1, 'haar') under Octave: bands ×2 (column-major 2×2) [5 −5 −6 0] (vertical
    differences), [−5 3 0 −2] (horizontal), [−7 3 4 14] (diagonal); lowpass ×2 [11 11 10 20].
    Signs are the pyramid's own; the metric sees only differences and squares of one band."""
    x = np.array([[1, 2, 5, 3], [7, 1, 0, 2], [4, 4, 9, 1], [0, 3, 2, 8]], dtype=float)
    (level,) = haar_details(x, levels=1)

    def octave_band(values):
        return np.abs(np.reshape(values, (2, 2), order="F"))

    assert np.array_equal(np.abs(2 * level.vertical), octave_band([5, -5, -6, 0]))
    assert np.array_equal(np.abs(2 * level.horizontal), octave_band([-5, 3, 0, -2]))
    assert np.array_equal(np.abs(2 * level.diagonal), octave_band([-7, 3, 4, 14]))
    # an odd last row and column are dropped
    (odd,) = haar_details(np.pad(x, ((0, 1), (0, 1)), constant_values=99.0), levels=1)
    assert np.array_equal(odd.diagonal, level.diagonal)


def test_qm_is_three_for_identical_details():
    a, b, _ = synthetic_case("smooth", 3, (72, 96))
    assert fusebench.score("qm", a, sources=[a, a]) == pytest.approx(3.0, rel=1e-15)
    assert fusebench.score("qm", a, sources=[a, b]) < 3.0
    flat = np.full((16, 16), 7.0)
    assert fusebench.score("qm", flat, sources=[flat, flat]) == 3.0  # guarded (toolbox: NaN)


@pytest.mark.parametrize("metric", ["qc", "qy", "qc:liu2012", "qy:liu2012"])
def test_identical_images_score_one(metric):
    a, _, _ = synthetic_case("smooth", 3, (72, 96))
    assert fusebench.score(metric, a, sources=[a, a]) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("metric", ["qc", "qy", "qc:mefb", "qy:mefb"])
def test_two_sources_only(metric):
    a, b, f = synthetic_case("random", 1, (64, 48))
    with pytest.raises(InputError, match="two sources"):
        fusebench.score(metric, f, sources=[a, b, a])


def test_qc_weight_is_clipped_not_the_value():
    """Default: sim ∈ [0, 1] weighs the two indices; liu2012 sets the value itself to 0 or 1."""
    a, b, f = synthetic_case("smooth", 4, (57, 83))
    default, liu = (
        fusebench.score("qc", f, sources=[a, b]),
        fusebench.score("qc:liu2012", f, sources=[a, b]),
    )
    assert -1 <= default <= 1 and -1 <= liu <= 1 and abs(default - liu) > 1e-3


def test_flat_windows_are_exact_in_the_toolbox_variants():
    """A 255-saturated block in a source and the fused image: exact zero variances there, so
    mefb's nan-mean stays within [−1, 1] (E[x²] − μ² would leave ±1e-12 round-off)."""
    a, b, f = synthetic_case("smooth", 3, (72, 96))
    for image in (b, f):
        image[20:50, 30:70] = 255.0
    for metric in ("qc:mefb", "qy:mefb"):
        assert -1 <= fusebench.score(metric, f, sources=[a, b]) <= 1


def test_mefb_wrapper_takes_the_first_channel_for_grey_sources():
    a, b, f = synthetic_case("colour", 6, (48, 40, 3))
    sources = [a[..., 0], b[..., 0]]
    for metric, single in [
        ("qabf:mefb", "qabf:hong2007"),
        ("pblind_prime:mefb", "pblind_prime:liu2012"),
    ]:
        assert fusebench.score(metric, f, sources=sources) == fusebench.score(
            single, f[..., 0], sources=sources
        )
        # colour sources and fused image: fusebench's per-channel mode
        assert fusebench.score(metric, f, sources=[a, b]) == pytest.approx(
            fusebench.score(single, f, sources=[a, b], colour="per-channel"), rel=1e-15
        )


# --- MEFB's published table -----------------------------------------------------------------------

MEFB_METRICS = {
    "Qabf": "qabf:mefb",
    "Qw": "piella_qw:mefb",
    "Qy": "qy:mefb",
    "Qc": "qc:mefb",
    "Qp": "pblind_prime:mefb",
}
# 5 significant digits; qc:mefb's flat windows hold MATLAB's round-off (docs/metrics.md)
MEFB_TOLERANCE = {"Qabf": 6e-5, "Qw": 6e-5, "Qy": 6e-5, "Qc": 2e-3, "Qp": 6e-5}


@pytest.mark.slow
@pytest.mark.parametrize("method", ["GFF", "DEM", "MEFNet", "U2Fusion"])
def test_mefb_published_table(shared_data, method):
    subset = shared_data / "MEFB-subset"
    _, table = mefb_table(subset)
    sources = [
        fusebench.read_image(subset / f"input/Chair/Chair_{s}.jpg", keep_channels=True)[0]
        for s in "AB"
    ]
    fused = fusebench.read_image(
        subset / f"output/fused_images/Chair_{method}.jpg", keep_channels=True
    )[0]
    cache = FeatureCache()
    for metric, spec in MEFB_METRICS.items():
        value = fusebench.score(spec, fused, sources=sources, features=cache)
        assert value == pytest.approx(table["Chair", method, metric], rel=MEFB_TOLERANCE[metric]), (
            metric
        )
