"""Concealed-weapon detection in reports: tables 4.2/4.3 of stored scores, mosaics with their truth.

Reports compute no detection: every report here is built (and rendered) with ``detect_weapon``
replaced by a function that fails.
"""

import json
from pathlib import Path

import numpy as np
import pytest

import fusebench
import fusebench.algorithms.cwd
import fusebench.applications.cwd
from fusebench.applications.cwd import accuracy_reliability, detect_weapon
from fusebench.bench import load_suite, run_suite
from fusebench.reports import (
    build_report,
    render_json,
    render_latex,
    render_markdown,
    sample_images,
)
from fusebench.reports.html import render_html
from fusebench.studies.cwd import detection_study

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

PROJECT = Path(__file__).resolve().parents[1]
MOSAICS = """
[suite]
name = "cwd-report"
metrics = ["target_contrast", "background_ssim"]

[[datasets]]
name = "cwd"
count = 2
size = 96

[[algorithms]]
name = "cwd"
"""
DETECTIONS = """
[suite]
name = "cwd-detection-report"
output = "raw"
keep_fused = "none"
metrics = ["detection_accuracy", "detection_reliability"]

[[datasets]]
{dataset}

[[algorithms]]
name = "cwd_detection"
clusters = {clusters}

[[algorithms]]
name = "cwd_detection"
clustering = ["kmeans", "gmm"]
"""
CWD = 'name = "cwd"\ncount = 2\nsize = 96'


def no_detection(*args, **kwargs):
    raise AssertionError("a report ran a detection")


@pytest.fixture
def forbid_detection(monkeypatch):
    """Call it once the runs are made: from then on, a detection fails."""

    def forbid():
        monkeypatch.setattr(fusebench.applications.cwd, "detect_weapon", no_detection)
        monkeypatch.setattr(fusebench.algorithms.cwd, "detect_weapon", no_detection)
        monkeypatch.setattr(fusebench.algorithms.cwd, "locate_weapon", no_detection)

    return forbid


def expected_tables(samples, clusters, schemes=("fcm", "kmeans", "gmm"), k=8):
    def row(clusters, clustering):
        return np.mean(
            [
                accuracy_reliability(
                    s.target_mask,
                    detect_weapon(*s.sources, clusters=clusters, clustering=clustering).mask,
                )
                for s in samples
            ],
            axis=0,
        )

    return np.array([row(c, "fcm") for c in clusters]), np.array([row(k, s) for s in schemes])


def run(tmp_path, text, name):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    run_suite(load_suite(path, run_dir=tmp_path / name), workers=1, progress=False)
    return tmp_path / name


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cwd")
    run_dir = run(folder, DETECTIONS.format(dataset=CWD, clusters=list(range(2, 9))), "detect")
    with pytest.MonkeyPatch.context() as patch:  # undone before the next test's runs
        patch.setattr(fusebench.applications.cwd, "detect_weapon", no_detection)
        patch.setattr(fusebench.algorithms.cwd, "detect_weapon", no_detection)
        patch.setattr(fusebench.algorithms.cwd, "locate_weapon", no_detection)
        built = build_report(run_dir)
        rendered = {
            "markdown": render_markdown(built),
            "latex": render_latex(built),
            "json": json.loads(render_json(built)),
            "html": render_html(built, folder / "report.html").read_text(),
        }
    return built, rendered


def test_the_report_holds_the_detection_tables_of_the_stored_scores(report):
    (dataset,) = report[0].datasets
    sweep, schemes = dataset.detection
    samples = fusebench.load_dataset("cwd", count=2, size=96)
    expected_sweep, expected_schemes = expected_tables(samples, range(2, 9))
    np.testing.assert_allclose(sweep.to_numpy(), expected_sweep, rtol=0, atol=1e-12)
    np.testing.assert_allclose(schemes.to_numpy(), expected_schemes, rtol=0, atol=1e-12)
    assert list(sweep.index) == list(range(2, 9)) and schemes.attrs["K"] == 8
    assert list(schemes.index) == ["fcm", "kmeans", "gmm"]


def test_every_format_shows_them(report):
    built, rendered = report
    sweep, schemes = built.datasets[0].detection
    markdown = rendered["markdown"]
    assert "### Concealed-weapon detection (thesis tables 4.2 and 4.3)" in markdown
    assert f"| gmm | {schemes.loc['gmm', 'accuracy']:.3g}" in markdown
    assert "Table 4.3: detection with each clustering scheme at K = 8" in markdown
    latex = rendered["latex"]
    assert "(thesis table 4.2)" in latex and latex.count(r"\begin{tabular}{lrr}") == 2
    assert "$K = 8$ (table 4.3)" in latex
    detection = rendered["json"]["datasets"][0]["detection"]
    assert detection["K"] == 8
    assert detection["sweep"]["8"]["reliability"] == sweep.loc[8, "reliability"]
    assert detection["schemes"]["kmeans"]["accuracy"] == schemes.loc["kmeans", "accuracy"]
    page = rendered["html"]
    assert page.count('class="sortable detection"') == 2
    assert "table 4.3: detection with each clustering scheme at K = 8" in page


def test_the_suite_file_and_the_study_make_the_same_run(
    tmp_path, monkeypatch, cli, forbid_detection
):
    """``fusebench run suites/thesis-cwd-detection.toml && fusebench report`` shows the tables,
    and the study with its defaults finds every score of that run in place."""
    monkeypatch.chdir(PROJECT)
    run_dir = tmp_path / "run"
    suite = PROJECT / "suites" / "thesis-cwd-detection.toml"
    code, _, err = cli("run", suite, "--run-dir", run_dir, "--workers", "1")
    assert code == 0, err
    sweep, schemes = detection_study("cwd", run_dir=run_dir, workers=1, progress=False)
    assert schemes.attrs["tasks_computed"] == 0
    forbid_detection()
    code, out, err = cli("report", run_dir)
    assert code == 0, err
    assert "Table 4.2: detection with FCM clustering" in out
    assert "Table 4.3: detection with each clustering scheme at K = 8" in out
    built = build_report(run_dir)
    for table, made in zip(built.datasets[0].detection, (sweep, schemes)):
        np.testing.assert_array_equal(table.to_numpy(), made.to_numpy())
    # the measured values of docs/applications.md (two digits)
    assert sweep.loc[8].tolist() == pytest.approx([0.90, 0.98], abs=0.005)
    assert schemes.loc["kmeans"].tolist() == pytest.approx([0.83, 0.99], abs=0.005)


def test_a_run_of_mosaics_has_no_detection_tables(tmp_path, forbid_detection):
    run_dir = run(tmp_path, MOSAICS, "mosaics")
    forbid_detection()
    built = build_report(run_dir)
    assert built.datasets[0].detection is None
    assert "Concealed-weapon detection" not in render_markdown(built)
    # the image grids show the mosaic with the ground truth
    images, data_range = sample_images(built, "cwd", "scene01")
    labels = [label for label, _ in images]
    assert labels == ["visible", "infrared", "ground-truth target", "cwd"]
    mask = fusebench.load_dataset("cwd", count=1, size=96)[0].meta["weapon_mask"]
    np.testing.assert_array_equal(images[2][1], np.where(mask, data_range, 0.0))


def test_configurations_the_tables_cannot_tell_apart_give_none(tmp_path, forbid_detection):
    text = DETECTIONS.format(dataset='name = "cwd"\ncount = 1\nsize = 64', clusters=[8])
    text = text.replace('clustering = ["kmeans", "gmm"]', 'weapon = "cold"')
    run_dir = run(tmp_path, text, "two-weapons")
    forbid_detection()
    with pytest.warns(UserWarning, match="differ in weapon"):
        built = build_report(run_dir)
    assert built.datasets[0].detection is None


def test_user_pairs_with_masks_get_the_tables_too(tmp_path, forbid_detection):
    """The workflow for one's own data: a folder of visible, infrared and mask files."""
    from fusebench.images import write_image

    data = tmp_path / "data"
    samples = fusebench.load_dataset("cwd", count=2, size=96)
    for sample in samples:
        for band, image in zip(("vi", "ir"), sample.sources):
            write_image(data / band / f"{sample.id}.png", image)
        write_image(data / "mask" / f"{sample.id}.png", sample.meta["weapon_mask"] * 255.0)
    folder = f'name = "folder"\nroot = "{data}"\nsources = ["vi/*.png", "ir/*.png"]\n'
    folder += 'mask = "mask/*.png"'
    text = DETECTIONS.format(dataset=folder, clusters=[4, 8])
    text += '\n[[algorithms]]\nname = "cwd"\n'
    text = text.replace('keep_fused = "none"', 'keep_fused = ["cwd"]')
    text = text.replace('"detection_reliability"]', '"detection_reliability", "background_ssim"]')
    run_dir = run(tmp_path, text, "mine")
    forbid_detection()
    built = build_report(run_dir)
    sweep, schemes = built.datasets[0].detection
    expected_sweep, expected_schemes = expected_tables(samples, (4, 8))
    np.testing.assert_allclose(sweep.to_numpy(), expected_sweep, rtol=0, atol=1e-12)
    np.testing.assert_allclose(schemes.to_numpy(), expected_schemes, rtol=0, atol=1e-12)
    results = built.results
    mosaics = results[(results["algorithm"] == "cwd") & (results["metric"] == "background_ssim")]
    assert len(mosaics) == 2 and mosaics["value"].min() > 0.95
