"""Suite option ``register = true``: sources aligned to the first, cropped to the common view."""

import re

import numpy as np
import pytest

import fusebench
from fusebench.applications import registration
from fusebench.applications.registration import Registration, warp
from fusebench.bench import ResultStore, align, load_suite, run_info, run_suite
from fusebench.bench.align import align_sample
from fusebench.bench.suite import SuiteValidationError
from fusebench.datasets.bundled import bundled_image
from fusebench.datasets.sample import Sample
from fusebench.errors import FuseBenchError
from fusebench.images import read_image, write_image

TRUTH = (1.02, 3.0, -2.0)  # x_first = 1.02·x_second + 3, y_first = 1.02·y_second − 2


def misregistered_pair(size=128):
    """A scene and a second view of it: the first view = TRUTH applied to the second."""
    scene = bundled_image("camera")[96 : 96 + size, 160 : 160 + size]
    scale, dx, dy = TRUTH
    # the second view, sampled where the first view's pixels come from (the inverse transform)
    second = warp(scene, 1 / scale, -dx / scale, -dy / scale, scene.shape)
    second = np.where(np.isfinite(second), second, scene.mean())
    return scene, second


@pytest.fixture(scope="module")
def aligned():
    first, second = misregistered_pair()
    mask = np.zeros(first.shape, bool)
    mask[50:60, 40:70] = True
    sample = Sample(
        "pair",
        [first, second],
        reference=first.copy(),
        data_range=255.0,
        source_names=("visible", "infrared"),
        meta={"target_mask": mask},
    )
    return sample, *align_sample(sample)


def test_the_transform_is_recovered(aligned):
    _, _, transforms = aligned
    (found,) = transforms
    assert found["source"] == "infrared"
    assert found["scale"] == pytest.approx(TRUTH[0], rel=0.01)
    assert found["dx"] == pytest.approx(TRUTH[1], abs=1.0)
    assert found["dy"] == pytest.approx(TRUTH[2], abs=1.0)


def test_the_sample_is_cropped_to_the_common_view(aligned):
    original, sample, (found,) = aligned
    top, bottom, left, right = found["crop"]
    assert sample.sources[0].shape == sample.sources[1].shape == (bottom - top, right - left)
    assert sample.reference.shape == sample.target_mask.shape == sample.sources[0].shape
    assert np.isfinite(sample.sources[1]).all()
    # the second view covers x_first in [3, 1.02·127 + 3] and y_first in [−2, 1.02·127 − 2]:
    # columns 3 (4 when the estimate of dx is above 3) … 127, rows 0 … 127
    assert top == 0 and left in (3, 4) and (bottom, right) == (128, 128)
    np.testing.assert_array_equal(sample.sources[0], original.sources[0][top:bottom, left:right])
    np.testing.assert_array_equal(sample.target_mask, original.target_mask[top:bottom, left:right])
    assert sample.meta["registration"] == [found]
    # aligned: the second source now matches the first far better than before
    before = np.abs(original.sources[1] - original.sources[0])[top:bottom, left:right].mean()
    after = np.abs(sample.sources[1] - sample.sources[0]).mean()
    assert after < 0.5 * before


def test_common_view_of_a_non_rectangular_coverage():
    covered = np.ones((20, 30), bool)
    covered[0, :5] = False  # a clipped corner: the top row loses the fewest covered pixels
    covered[:, 29] = False  # an uncovered column
    top, bottom, left, right = align._common_view(covered)
    assert covered[top:bottom, left:right].all()
    assert (top, bottom, left, right) == (1, 20, 0, 29)


def test_a_registration_gone_astray_is_an_error(monkeypatch):
    first, second = misregistered_pair(64)

    def astray(fixed, moving, **options):
        return Registration(1.0, 20.0, 0.0, 0.0, (1.0, 20.0, 0.0), [], [])

    monkeypatch.setattr(registration, "align_pair", astray)
    with pytest.raises(FuseBenchError, match="columns 20–64 of 64 × 64"):
        align_sample(Sample("pair", [first, second]))


def write_pair(folder):
    first, second = misregistered_pair()
    (folder / "a").mkdir(parents=True)
    (folder / "b").mkdir()
    write_image(folder / "a" / "scene.png", first, 255)
    write_image(folder / "b" / "scene.png", second, 255)


SUITE = """
[suite]
name = "registered"
register = {register}
metrics = ["qabf", "mi_qu"]

[[datasets]]
name = "folder"
root = "{root}"
sources = ["a/*.png", "b/*.png"]

[[algorithms]]
name = "laplacian"
levels = 3
"""


def run(tmp_path, register, directory):
    path = tmp_path / f"{directory}.toml"
    path.write_text(SUITE.format(register=str(register).lower(), root=tmp_path / "data"))
    return run_suite(load_suite(path, run_dir=tmp_path / directory), workers=1, progress=False)


@pytest.mark.slow
def test_a_registering_suite_fuses_the_aligned_sources(tmp_path):
    write_pair(tmp_path / "data")
    plain = run(tmp_path, False, "plain")
    registered = run(tmp_path, True, "registered")
    assert plain.ok and registered.ok
    with ResultStore(tmp_path / "registered") as store:
        (row,) = store.registrations().itertuples()
    assert (row.dataset, row.sample, row.source) == ("folder", "scene", "b")
    assert row.scale == pytest.approx(TRUTH[0], rel=0.01)
    top, bottom, left, right = row.crop
    fused, _ = read_image(
        tmp_path / "registered" / "fused" / "folder" / "scene" / "laplacian(levels=3).png"
    )
    assert fused.shape == (bottom - top, right - left)
    # scores equal those of the aligned sample scored directly
    sample = next(
        iter(
            fusebench.load_dataset(
                "folder", root=str(tmp_path / "data"), sources=("a/*.png", "b/*.png")
            )
        )
    )
    sample, _ = align_sample(sample)
    direct = fusebench.score(
        "qabf",
        np.clip(np.round(fusebench.fuse(sample.sources, "laplacian", levels=3)), 0, 255),
        sources=sample.sources,
    )
    value = registered.results.set_index("metric").loc["qabf", "value"]
    assert value == pytest.approx(direct, rel=1e-12)
    # fusing aligned sources gives a better-scored image than fusing misaligned ones
    assert value > plain.results.set_index("metric").loc["qabf", "value"]
    assert "registered sources" in run_info(tmp_path / "registered")
    assert re.search(
        r"folder scene b: scale 1\.0[12]\d*, dx \+[23]\.\d+, dy -[12]\.\d+, "
        r"rows 0–128, columns [34]–128",
        run_info(tmp_path / "registered"),
    )
    # a second run computes nothing
    again = run(tmp_path, True, "registered")
    assert again.tasks_computed == 0


def test_register_must_be_a_boolean(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SUITE.format(register='"yes"', root=tmp_path))
    with pytest.raises(SuiteValidationError) as error:
        load_suite(path)
    assert "register must be true or false" in str(error.value)
    assert any(problem.line == 4 for problem in error.value.problems)
