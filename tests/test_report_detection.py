"""Concealed-weapon detection in reports: tables 4.2/4.3 and the mosaics with their ground truth."""

import json

import numpy as np
import pytest

import fusebench
from fusebench.bench import load_suite, run_suite
from fusebench.reports import (
    build_report,
    render_json,
    render_latex,
    render_markdown,
    sample_images,
)
from fusebench.reports.cwd_tables import cwd_tables
from fusebench.reports.html import render_html

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

SUITE = """
[suite]
name = "cwd-report"
metrics = ["target_contrast", "background_ssim"]

[[datasets]]
name = "cwd"
count = 2
size = 96

[[algorithms]]
name = "{algorithm}"
"""


def run(tmp_path, algorithm):
    path = tmp_path / f"{algorithm}.toml"
    path.write_text(SUITE.format(algorithm=algorithm))
    run_suite(load_suite(path, run_dir=tmp_path / algorithm), workers=1, progress=False)
    return build_report(tmp_path / algorithm)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    return run(tmp_path_factory.mktemp("cwd"), "cwd")


def test_the_report_holds_the_detection_tables_of_the_samples(report):
    (dataset,) = report.datasets
    sweep, schemes = dataset.detection
    samples = list(fusebench.load_dataset("cwd", count=2, size=96))
    expected_sweep, expected_schemes = cwd_tables(samples)
    np.testing.assert_array_equal(sweep.to_numpy(), expected_sweep.to_numpy())
    np.testing.assert_array_equal(schemes.to_numpy(), expected_schemes.to_numpy())
    assert list(sweep.index) == list(range(2, 9)) and schemes.attrs["K"] == 8


def test_every_format_shows_them(report, tmp_path):
    sweep, schemes = report.datasets[0].detection
    markdown = render_markdown(report)
    assert "### Concealed-weapon detection (thesis tables 4.2 and 4.3)" in markdown
    assert f"| gmm | {schemes.loc['gmm', 'accuracy']:.3g}" in markdown
    assert "Table 4.3: detection with each clustering scheme at K = 8" in markdown
    latex = render_latex(report)
    assert "(thesis table 4.2)" in latex and latex.count(r"\begin{tabular}{lrr}") == 2
    document = json.loads(render_json(report))
    detection = document["datasets"][0]["detection"]
    assert detection["K"] == 8
    assert detection["sweep"]["8"]["reliability"] == sweep.loc[8, "reliability"]
    page = render_html(report, tmp_path / "report.html").read_text()
    assert page.count('class="sortable detection"') == 2


def test_image_grids_show_the_mosaic_with_the_ground_truth(report):
    images, data_range = sample_images(report, "cwd", "scene01")
    labels = [label for label, _ in images]
    assert labels == ["visible", "infrared", "ground-truth target", "cwd"]
    truth = fusebench.load_dataset("cwd", count=1, size=96)
    mask = next(iter(truth)).meta["weapon_mask"]
    np.testing.assert_array_equal(images[2][1], np.where(mask, data_range, 0.0))


def test_runs_without_the_cwd_algorithm_have_no_detection_tables(tmp_path):
    report = run(tmp_path, "laplacian")
    assert report.datasets[0].detection is None
    assert "Concealed-weapon detection" not in render_markdown(report)


def test_user_pairs_with_masks_get_the_tables_too(tmp_path):
    """The workflow for one's own data: a folder of visible, infrared and mask files."""
    from fusebench.images import write_image

    data = tmp_path / "data"
    for sample in fusebench.load_dataset("cwd", count=2, size=96):
        for band, image in zip(("vi", "ir"), sample.sources):
            write_image(data / band / f"{sample.id}.png", image)
        write_image(data / "mask" / f"{sample.id}.png", sample.meta["weapon_mask"] * 255.0)
    suite = tmp_path / "mine.toml"
    suite.write_text(f"""
[suite]
name = "mine"
metrics = ["background_ssim"]

[[datasets]]
name = "folder"
root = "{data}"
sources = ["vi/*.png", "ir/*.png"]
mask = "mask/*.png"

[[algorithms]]
name = "cwd"
""")
    run_suite(load_suite(suite, run_dir=tmp_path / "run"), workers=1, progress=False)
    report = build_report(tmp_path / "run")
    sweep, _ = report.datasets[0].detection
    expected, _ = cwd_tables(fusebench.load_dataset("cwd", count=2, size=96))
    np.testing.assert_array_equal(sweep.to_numpy(), expected.to_numpy())
    assert report.results.loc[report.results["metric"] == "background_ssim", "value"].min() > 0.95
