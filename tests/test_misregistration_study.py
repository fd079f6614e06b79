"""The misregistration study (fusebench.studies.robustness) and its report."""

import json

import numpy as np
import pandas as pd
import pytest

import fusebench
from fusebench.bench import ResultStore
from fusebench.reports.robustness import mean_study, misregistration_figure, relative_drops
from fusebench.studies.robustness import (
    condition_id,
    condition_of,
    default_margin,
    misregister,
    misregistration_study,
)

ALGORITHMS = ["average", ("laplacian", {"levels": 3})]
METRICS = ["qabf", "ssim"]
PAIR = "camera/halves"


@pytest.fixture(scope="module")
def sample():
    return fusebench.load_dataset("multifocus", size=64)[0]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("robustness") / "run"


@pytest.fixture(scope="module")
def study(sample, run_dir):
    assert sample.id == PAIR and sample.reference is not None
    return misregistration_study(
        "multifocus",
        ALGORITHMS,
        METRICS,
        params={"size": 64},
        samples=[PAIR],
        run_dir=run_dir,
        workers=1,
        progress=False,
    )


@pytest.mark.slow
def test_study_shape(study):
    assert list(study.columns) == [
        "dataset",
        "sample",
        "shift",
        "scale",
        "algorithm",
        "metric",
        "value",
    ]
    assert len(study) == 5 * 4 * 2 * 2
    assert set(study["sample"]) == {PAIR} and set(study["dataset"]) == {"multifocus"}
    assert set(study["algorithm"]) == {"average", "laplacian(levels=3)"}
    assert np.isfinite(study["value"]).all()
    assert study.attrs["directions"] == {"qabf": "higher", "ssim": "higher"}


def test_the_study_is_a_run_in_the_store_and_resumes(study, run_dir):
    with ResultStore(run_dir, create=False) as store:
        stored = store.results()
    assert len(stored) == len(study) and (stored["status"] == "ok").all()
    assert condition_of(stored["sample"].iloc[0]) == (PAIR, 0.0, 0.0)
    assert (
        json.loads((run_dir / "suite.json").read_text())["datasets"][0]["name"] == "misregistered"
    )
    again = misregistration_study(
        "multifocus",
        ALGORITHMS,
        METRICS,
        params={"size": 64},
        samples=[PAIR],
        run_dir=run_dir,
        workers=1,
        progress=False,
    )
    assert again.attrs["tasks_computed"] == 0 and study.attrs["tasks_computed"] == 40
    pd.testing.assert_frame_equal(again, study)


def test_zero_misregistration_equals_direct(sample, study):
    margin = default_margin(sample.sources[0].shape, (0, 1, 2, 3, 4), (0.0, 0.01, 0.02, 0.03))
    crop = (slice(margin, -margin),) * 2
    zero = study[(study["shift"] == 0) & (study["scale"] == 0)]
    for name, params, label in [
        ("average", {}, "average"),
        ("laplacian", {"levels": 3}, "laplacian(levels=3)"),
    ]:
        fused = fusebench.fuse(sample.sources, name, **params)[crop]
        for metric in METRICS:
            expected = fusebench.score(
                metric,
                fused,
                sources=[s[crop] for s in sample.sources],
                reference=sample.reference[crop],
                data_range=sample.data_range,
            )
            got = zero[(zero["algorithm"] == label) & (zero["metric"] == metric)]["value"]
            assert got.item() == pytest.approx(expected, abs=1e-12)


def test_a_misregistered_value_equals_fusing_the_moved_source(sample, study):
    margin = study.attrs["margins"][PAIR]
    crop = (slice(margin, -margin),) * 2
    moved = [sample.sources[0], misregister(sample.sources[1], 2, 0.01)]
    fused = fusebench.fuse(moved, "average")[crop]
    expected = fusebench.score("qabf", fused, sources=[s[crop] for s in sample.sources])
    got = study[
        (study["shift"] == 2)
        & (study["scale"] == 0.01)
        & (study["algorithm"] == "average")
        & (study["metric"] == "qabf")
    ]["value"]
    assert got.item() == pytest.approx(expected, abs=1e-12)


def test_zero_misregistration_without_margin(sample, tmp_path):
    frame = misregistration_study(
        "multifocus",
        ["average"],
        ["qabf"],
        params={"size": 64},
        samples=[PAIR],
        shifts=(0,),
        scales=(0.0,),
        margin=0,
        run_dir=tmp_path / "run",
        workers=1,
        progress=False,
    )
    fused = fusebench.fuse(sample.sources, "average")
    assert frame["value"].item() == pytest.approx(
        fusebench.score("qabf", fused, sources=sample.sources), abs=1e-12
    )


def test_qabf_decreases_with_shift(study):
    qabf = study[(study["metric"] == "qabf") & (study["scale"] == 0)]
    monotone = []
    for _, group in qabf.groupby("algorithm"):
        values = group.sort_values("shift")["value"].to_numpy()
        monotone.append(bool(np.all(np.diff(values) <= 1e-6)))
        assert values[-1] < values[0]
    assert any(monotone)


def test_misregister_identity_and_shift():
    image = np.arange(100, dtype=float).reshape(10, 10)
    assert np.array_equal(misregister(image, 0, 0.0), image)
    moved = misregister(image, 1, 0.0)
    assert np.allclose(moved[1:, 1:], image[:-1, :-1])
    assert np.isfinite(moved).all()


def test_condition_ids_read_back():
    assert condition_of(condition_id("a/b@c", 1.5, 0.01)) == ("a/b@c", 1.5, 0.01)
    with pytest.raises(fusebench.errors.InputError, match="not a misregistration condition"):
        condition_of("camera/halves")


def test_study_records_its_margin(sample, study):
    assert study.attrs["margins"] == {
        PAIR: default_margin(sample.sources[0].shape, (0, 1, 2, 3, 4), (0.0, 0.01, 0.02, 0.03))
    }


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"shifts": ()}, "shifts is empty"),
        ({"scales": (0.0, 0.0)}, "given more than once"),
        ({"samples": ["nope"]}, "has no sample 'nope'"),
        ({"margin": 40}, "does not fit"),
    ],
)
def test_study_errors_are_one_line(tmp_path, arguments, message):
    with pytest.raises(fusebench.errors.FuseBenchError, match=message):
        misregistration_study(
            "multifocus",
            ["average"],
            ["qabf"],
            params={"size": 64},
            run_dir=tmp_path / "run",
            workers=1,
            progress=False,
            **{"samples": [PAIR], **arguments},
        )


def test_reference_metrics_need_references(tmp_path):
    with pytest.raises(fusebench.errors.InputError, match="has no reference"):
        misregistration_study(
            "irvis",
            ["average"],
            ["ssim"],
            params={"size": 64},
            run_dir=tmp_path / "run",
            workers=1,
            progress=False,
        )


def test_mean_study_averages_samples_and_relates_to_registered(study):
    other = study.assign(value=study["value"] * 0.5 + 0.1)
    mean = mean_study(pd.concat([study, other.assign(sample="b")]))
    assert list(mean.columns) == [
        "shift",
        "scale",
        "algorithm",
        "metric",
        "value",
        "relative_change",
    ]
    conditions = ["shift", "scale", "algorithm", "metric"]
    assert mean[conditions].equals(study[conditions])
    assert np.allclose(mean["value"], (study["value"] + other["value"]) / 2, rtol=0, atol=1e-15)
    row = mean[
        (mean["shift"] == 4)
        & (mean["scale"] == 0)
        & (mean["algorithm"] == "average")
        & (mean["metric"] == "ssim")
    ]
    registered = mean[
        (mean["shift"] == 0)
        & (mean["scale"] == 0)
        & (mean["algorithm"] == "average")
        & (mean["metric"] == "ssim")
    ]["value"].item()
    assert row["relative_change"].item() == pytest.approx(
        (row["value"].item() - registered) / abs(registered), abs=1e-15
    )
    assert (mean[(mean["shift"] == 0) & (mean["scale"] == 0)]["relative_change"] == 0).all()


def test_mean_study_rejects_uneven_samples(study):
    uneven = pd.concat([study, study.iloc[1:].assign(sample="b")])
    with pytest.raises(fusebench.errors.InputError, match="different conditions"):
        mean_study(uneven)


def test_relative_drops_pick_the_largest_shift_and_scale(study):
    drops = relative_drops(mean_study(study))
    assert len(drops) == 2 * 2 * 2  # (shift, scale) × algorithms × metrics
    by_axis = dict(tuple(drops.groupby("axis")))
    assert set(by_axis["shift"]["shift"]) == {4} and set(by_axis["shift"]["scale"]) == {0}
    assert set(by_axis["scale"]["shift"]) == {0} and set(by_axis["scale"]["scale"]) == {0.03}
    assert (by_axis["shift"]["relative_change"] < 0).all()  # qabf and ssim fall with shift


@pytest.mark.slow
def test_figure_written(study, tmp_path):
    paths = misregistration_figure(study, tmp_path / "misreg", title="multifocus")
    assert [p.name for p in paths] == ["misreg.png", "misreg.pdf"]
    assert all(p.stat().st_size > 0 for p in paths)
