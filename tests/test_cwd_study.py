"""Concealed-weapon detection tables (thesis 4.2/4.3): algorithm, metrics, rule and study.

Expected values are computed here directly with ``detect_weapon`` and ``accuracy_reliability``.
"""

import json

import numpy as np
import pandas as pd
import pytest

import fusebench
from fusebench.applications.cwd import accuracy_reliability, detect_weapon
from fusebench.bench import ResultStore
from fusebench.color import luminance
from fusebench.errors import FuseBenchError, InputError, ParameterError
from fusebench.images import output_image
from fusebench.registry import register_dataset
from fusebench.reports import build_report
from fusebench.reports.detection import detection_tables
from fusebench.reports.render import detection_markdown
from fusebench.studies.cwd import detection_study, sample_weapon

PARAMS = {"count": 2, "size": 96}


def expected_row(samples, clusters, clustering, weapon="hot"):
    """Mean (accuracy, reliability) of detect_weapon's masks over the samples."""
    scores = [
        accuracy_reliability(
            s.target_mask,
            detect_weapon(
                s.sources[0], s.sources[1], clusters=clusters, clustering=clustering, weapon=weapon
            ).mask,
        )
        for s in samples
    ]
    return np.mean(scores, axis=0)


def assert_row(table, key, expected):
    np.testing.assert_allclose(
        table.loc[key, ["accuracy", "reliability"]].to_numpy(float), expected, rtol=0, atol=1e-12
    )


# --- the algorithm and the metrics ---------------------------------------------------------------


@pytest.fixture(scope="module")
def scene():
    return fusebench.load_dataset("cwd", count=1, size=64)[0]


def test_cwd_detection_is_the_mask_as_a_0_1_image(scene):
    fused = fusebench.fuse(scene.sources, "cwd_detection", clusters=5, clustering="kmeans")
    mask = detect_weapon(*scene.sources, clusters=5, clustering="kmeans").mask
    assert fused.dtype == np.float64 and set(np.unique(fused)) == {0.0, 1.0}
    np.testing.assert_array_equal(fused, mask.astype(float))


def test_output_image_keeps_a_grey_mask_but_not_a_coloured_one(scene):
    fused = fusebench.fuse(scene.sources, "cwd_detection")
    for data_range in (255, 65535, 1.0):
        np.testing.assert_array_equal(output_image(fused, data_range, "image"), fused)
    # colour sources: fuse gives the mask their chrominance; raw, its luminance is the mask again,
    # but clipping the channels (output = "image") moves it
    visible, infrared = scene.sources
    tint = np.random.default_rng(0).uniform(-60, 60, visible.shape)
    colour = np.clip(np.stack([visible + tint, visible, visible - tint], axis=-1), 0, 255)
    coloured = fusebench.fuse([colour, infrared], "cwd_detection")
    truth = scene.target_mask
    expected = accuracy_reliability(truth, detect_weapon(luminance(colour), infrared).mask)
    for metric, value in zip(("detection_accuracy", "detection_reliability"), expected):
        assert fusebench.score(metric, coloured, target_mask=truth) == value
    clipped = output_image(coloured, 255, "image")
    assert fusebench.score("detection_reliability", clipped, target_mask=truth) != expected[1]


def test_detection_metrics_hand_case():
    truth = np.zeros((4, 4), bool)
    truth[:2, :2] = True  # 4 pixels
    detected = np.zeros((4, 4))
    detected[:2, :1] = 1.0  # 2 of them
    detected[3, 3] = 1.0  # and one false alarm
    detected[2, 0] = 0.4  # not above 0.5: not detected
    assert fusebench.score("detection_accuracy", detected, target_mask=truth) == 0.5
    assert fusebench.score("detection_reliability", detected, target_mask=truth) == pytest.approx(
        2 / 3
    )
    info = fusebench.registry.METRICS.get("detection_reliability").info
    assert (info.kind, info.direction, tuple(info.range)) == ("target", "higher", (0.0, 1.0))
    assert "thesis" in info.citation


# --- the rule, on results made by hand -----------------------------------------------------------

ALGORITHMS = [
    {"label": "k2", "name": "cwd_detection", "params": {"clusters": 2}},
    {"label": "k4", "name": "cwd_detection", "params": {"clusters": 4}},
    {"label": "k8", "name": "cwd_detection", "params": {}},
    {"label": "km", "name": "cwd_detection", "params": {"clustering": "kmeans"}},
    {"label": "lap", "name": "laplacian", "params": {"levels": 3}},
]
# (accuracy, reliability) per label and sample
SCORES = {
    "k2": [(1.0, 0.2), (1.0, 0.4)],
    "k4": [(0.9, 0.8), (0.7, 0.8)],
    "k8": [(0.8, 0.9), (0.8, 0.9)],
    "km": [(0.6, 1.0), (0.8, 1.0)],
    "lap": [(0.0, 0.0), (0.0, 0.0)],
}


def results(scores=SCORES, failed=()):
    rows = []
    for label, pairs in scores.items():
        for index, pair in enumerate(pairs):
            for metric, value in zip(("detection_accuracy", "detection_reliability"), pair):
                status = "failed" if (label, index, metric) in failed else "ok"
                rows.append(("cwd", f"s{index}", label, metric, value, status))
    return pd.DataFrame(
        rows, columns=["dataset", "sample", "algorithm", "metric", "value", "status"]
    )


def test_the_rule_means_over_samples():
    sweep, schemes = detection_tables(results(), ALGORITHMS)
    assert list(sweep.index) == [2, 4, 8] and sweep.index.name == "K"
    assert list(sweep.columns) == ["accuracy", "reliability"]
    assert_row(sweep, 2, (1.0, 0.3))
    assert_row(sweep, 4, (0.8, 0.8))
    # the K of the k-means configuration; FCM's row there is the sweep's
    assert schemes.attrs["K"] == 8 and list(schemes.index) == ["fcm", "kmeans"]
    assert_row(schemes, "fcm", (0.8, 0.9))
    assert_row(schemes, "kmeans", (0.7, 1.0))


def test_the_rule_leaves_a_cell_with_a_failed_score_missing():
    sweep, _ = detection_tables(results(failed={("k4", 1, "detection_reliability")}), ALGORITHMS)
    assert sweep.loc[4, "accuracy"] == pytest.approx(0.8) and np.isnan(sweep.loc[4, "reliability"])


def test_the_rule_picks_the_best_k_the_smaller_on_ties():
    tied = {**SCORES, "k4": [(0.8, 0.9), (0.8, 0.9)]}  # 1.7, as K = 8
    _, schemes = detection_tables(
        results(tied), ALGORITHMS, schemes=["fcm"], scheme_clusters="best"
    )
    assert schemes.attrs["K"] == 4 and list(schemes.index) == ["fcm"]
    # without k-means and GMM configurations the schemes' K is the best one too
    only_fcm = [a for a in ALGORITHMS if a["label"] != "km"]
    assert detection_tables(results(tied), only_fcm)[1].attrs["K"] == 4


def test_the_rule_takes_the_rows_asked_for_in_order():
    sweep, schemes = detection_tables(results(), ALGORITHMS, clusters=[8, 2], schemes=["kmeans"])
    assert list(sweep.index) == [8, 2] and list(schemes.index) == ["kmeans"]
    with pytest.raises(InputError, match="no cwd_detection scores of fcm at K = 3"):
        detection_tables(results(), ALGORITHMS, clusters=[3])
    with pytest.raises(InputError, match="gmm at K = 8"):
        detection_tables(results(), ALGORITHMS, schemes=["gmm"])
    with pytest.raises(ParameterError, match="scheme_clusters"):
        detection_tables(results(), ALGORITHMS, scheme_clusters="worst")


def test_the_rule_needs_one_setting_one_dataset_and_scores():
    other = [
        *ALGORITHMS[:-1],
        {"label": "cold", "name": "cwd_detection", "params": {"weapon": "cold"}},
    ]
    scores = {**SCORES, "cold": SCORES["k8"]}
    with pytest.raises(InputError, match="differ in weapon, not only in clusters and clustering"):
        detection_tables(results(scores), other)
    two = pd.concat([results(), results().assign(dataset="other")])
    with pytest.raises(InputError, match="per dataset"):
        detection_tables(two, ALGORITHMS)
    with pytest.raises(InputError, match="no detection_accuracy or detection_reliability"):
        detection_tables(results({"lap": SCORES["lap"]}), ALGORITHMS)


# --- the study's checks, before anything runs ----------------------------------------------------


@pytest.mark.parametrize(
    ("arguments", "error", "message"),
    [
        ({"clusters": [1, 8]}, ParameterError, "clusters must be integers ≥ 2"),
        ({"clusters": []}, ParameterError, "at least one"),
        ({"clusters": [4, 4]}, ParameterError, "more than once"),
        ({"schemes": ["dbscan"]}, ParameterError, "schemes must be distinct clusterings"),
        ({"scheme_clusters": "worst"}, ParameterError, "scheme_clusters must be"),
        ({"options": {"clustering": "gmm"}}, ParameterError, "'clustering' is set by the"),
        ({"options": {"levelz": 3}}, FuseBenchError, "levelz"),
        ({"root": "."}, ParameterError, "reads no data folder"),
    ],
)
def test_study_errors_are_one_line(tmp_path, arguments, error, message):
    arguments = {"params": {"count": 1, "size": 64}, **arguments}
    with pytest.raises(error, match=message) as raised:
        detection_study("cwd", run_dir=tmp_path / "run", workers=1, progress=False, **arguments)
    assert "\n" not in str(raised.value)
    assert not (tmp_path / "run").exists()  # refused before the run


def test_the_study_needs_target_masks(tmp_path):
    with pytest.raises(InputError, match="has no ground-truth target mask") as raised:
        detection_study("bars", run_dir=tmp_path / "run", progress=False)
    assert "\n" not in str(raised.value)


@pytest.fixture
def mixed_weapons(scoped_registries):
    @register_dataset("mixed_weapons", has_reference=False)
    def mixed():
        hot = fusebench.load_dataset("cwd", count=1, size=64)
        cold = fusebench.load_dataset("cwd", count=1, size=64, weapon="cold", seed=1)
        return [hot[0], fusebench.Sample("cold01", *_fields(cold[0]))]

    return "mixed_weapons"


def _fields(sample):
    return sample.sources, sample.reference, sample.data_range, sample.source_names, sample.meta


def test_a_dataset_of_hot_and_cold_weapons_is_refused(mixed_weapons, tmp_path):
    with pytest.raises(
        InputError, match="dataset mixed_weapons mix cold and hot weapons"
    ) as raised:
        detection_study(mixed_weapons, run_dir=tmp_path / "run", workers=1, progress=False)
    assert "\n" not in str(raised.value) and "set the weapon parameter" in str(raised.value)
    assert not (tmp_path / "run").exists()


def test_the_samples_weapon():
    hot, cold = (fusebench.Sample("s", [], None, 255, (), {"weapon": w}) for w in ("hot", "cold"))
    unset = fusebench.Sample("u", [], None, 255, (), {})
    assert sample_weapon([cold, cold]) == "cold" and sample_weapon([unset, hot]) == "hot"
    with pytest.raises(InputError):
        sample_weapon([unset, cold])


# --- the study, through the runner ---------------------------------------------------------------


@pytest.fixture(scope="module")
def samples():
    return fusebench.load_dataset("cwd", **PARAMS)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("cwd-study") / "run"


@pytest.fixture(scope="module")
def study(run_dir):
    return detection_study("cwd", params=PARAMS, run_dir=run_dir, workers=1, progress=False)


@pytest.mark.slow
def test_the_study_equals_direct_detection(study, samples):
    sweep, schemes = study
    assert list(sweep.index) == list(range(2, 9)) and sweep.index.name == "K"
    assert list(schemes.index) == ["fcm", "kmeans", "gmm"] and schemes.index.name == "scheme"
    for k in range(2, 9):
        assert_row(sweep, k, expected_row(samples, k, "fcm"))
    for scheme in ("fcm", "kmeans", "gmm"):
        assert_row(schemes, scheme, expected_row(samples, 8, scheme))
    assert schemes.attrs["K"] == 8 and schemes.attrs["weapon"] == "hot"


@pytest.mark.slow
def test_the_study_is_a_run_in_the_store_and_resumes(study, run_dir):
    # 7 FCM K + k-means and GMM at K = 8, on 2 scenes
    assert study[1].attrs["tasks_computed"] == 18 and study[1].attrs["run_dir"] == str(run_dir)
    with ResultStore(run_dir, create=False) as store:
        stored = store.results()
    assert len(stored) == 18 * 2 and (stored["status"] == "ok").all()
    manifest = json.loads((run_dir / "suite.json").read_text())
    assert manifest["output"] == "raw" and {a["name"] for a in manifest["algorithms"]} == {
        "cwd_detection"
    }
    again = detection_study("cwd", params=PARAMS, run_dir=run_dir, workers=1, progress=False)
    assert again[0].attrs["tasks_computed"] == again[1].attrs["tasks_computed"] == 0
    for table, before in zip(again, study):
        assert list(table.index) == list(before.index)
        np.testing.assert_array_equal(table.to_numpy(), before.to_numpy())


@pytest.mark.slow
def test_the_best_k_runs_the_schemes_after_the_sweep(samples, tmp_path):
    ks = (6, 7, 8)
    totals = {k: expected_row(samples, k, "fcm").sum() for k in ks}
    best = min(k for k in ks if totals[k] == max(totals.values()))
    sweep, schemes = detection_study(
        "cwd",
        params=PARAMS,
        clusters=ks,
        schemes=("fcm", "kmeans"),
        scheme_clusters="best",
        run_dir=tmp_path / "run",
        workers=1,
        progress=False,
    )
    assert schemes.attrs["K"] == best and list(sweep.index) == list(ks)
    assert_row(schemes, "kmeans", expected_row(samples, best, "kmeans"))
    assert_row(schemes, "fcm", expected_row(samples, best, "fcm"))
    assert schemes.attrs["tasks_computed"] == (3 + 1) * 2  # the sweep, then k-means at the best K
    # the directory's latest run holds both tables: its report shows them at the same K
    shown = build_report(tmp_path / "run").datasets[0].detection
    for table, made in zip(shown, (sweep, schemes)):
        assert list(table.index) == list(made.index)
        np.testing.assert_array_equal(table.to_numpy(), made.to_numpy())
    assert shown[1].attrs["K"] == best


@pytest.mark.slow
def test_a_cold_weapon_is_looked_for_as_cold(tmp_path):
    params = {"count": 1, "size": 64, "weapon": "cold"}
    cold = fusebench.load_dataset("cwd", **params)
    sweep, schemes = detection_study(
        "cwd",
        params=params,
        clusters=(8,),
        schemes=("fcm",),
        run_dir=tmp_path / "run",
        workers=1,
        progress=False,
    )
    assert schemes.attrs["weapon"] == "cold"
    assert_row(sweep, 8, expected_row(cold, 8, "fcm", weapon="cold"))
    labels = json.loads((tmp_path / "run" / "suite.json").read_text())["algorithms"]
    assert [a["params"] for a in labels] == [{"weapon": "cold"}]


@pytest.mark.slow
def test_a_given_weapon_overrides_the_samples(mixed_weapons, tmp_path):
    sweep, _ = detection_study(
        mixed_weapons,
        clusters=(8,),
        schemes=("fcm",),
        options={"weapon": "hot"},
        run_dir=tmp_path / "run",
        workers=1,
        progress=False,
    )
    mixed = fusebench.load_dataset(mixed_weapons)
    assert_row(sweep, 8, expected_row(mixed, 8, "fcm", weapon="hot"))


@pytest.mark.slow
def test_cwd_tables_of_samples_is_the_study_under_its_old_name(samples):
    with pytest.warns(DeprecationWarning, match="fusebench.studies.cwd.cwd_tables"):
        from fusebench.reports.cwd_tables import cwd_tables
    sweep, schemes = cwd_tables(samples, clusters=(4, 8), schemes=("fcm", "kmeans"))
    for k in (4, 8):
        assert_row(sweep, k, expected_row(samples, k, "fcm"))
    assert_row(schemes, "kmeans", expected_row(samples, 8, "kmeans"))
    assert schemes.attrs["tasks_computed"] == 3 * 2
    with pytest.raises(ParameterError):
        cwd_tables(samples, clustering="gmm")
    text = detection_markdown(sweep, schemes)
    assert "Table 4.2" in text and "Table 4.3" in text and "K = 8" in text
    assert "| kmeans |" in text and text.count("\n| 8 |") == 1
