"""Which samples a suite runs: ``samples``, ``exclude``, ``limit`` and ``skip_invalid`` in its
``[[datasets]]`` tables, checked by ``fusebench validate`` and applied by ``fusebench run``."""

import json
import pickle
from dataclasses import replace

import numpy as np
import pytest

import fusebench
from fusebench.bench import ResultStore, load_suite, run_info, run_suite
from fusebench.bench.selection import SampleSelection, SelectedSamples
from fusebench.bench.suite import validate_suite
from fusebench.datasets.folder import folder
from fusebench.errors import FuseBenchError, SampleProblems
from fusebench.images import write_image

PAIRS = ("pair01", "pair02", "pair03")
MISMATCH = "size mismatch in pair02: a/pair02.png 8×8, b/pair02.png 6×8"


@pytest.fixture
def root(tmp_path):
    """Three folder pairs a/<id>.png + b/<id>.png; pair02's sources differ in size."""
    rng = np.random.default_rng(3)
    for sample in PAIRS:
        for role in "ab":
            shape = (6, 8) if (sample, role) == ("pair02", "b") else (8, 8)
            write_image(tmp_path / "data" / role / f"{sample}.png", rng.integers(0, 256, shape))
    return tmp_path / "data"


def params(root):
    return {"root": str(root), "sources": ("a/*.png", "b/*.png")}


def load_selected(name, params, selection):
    """The selection's samples (read to the end) and those it skipped."""
    selected = SelectedSamples(name, params, selection)
    selected.samples = list(selected)
    return selected


def ids(selected):
    return [sample.id for sample in selected.samples]


def test_the_folder_loader_reports_its_rejected_and_accepted_samples(root):
    taken = []
    with pytest.raises(SampleProblems) as info:
        for sample in folder(**params(root)):  # those without a problem, then the error
            taken.append(sample)
    assert [sample.id for sample in taken] == ["pair01", "pair03"]
    assert str(info.value) == f"folder {root}: 1 problem: {MISMATCH}"
    assert info.value.dataset == "folder" and info.value.general == []
    assert info.value.rejected == {"pair02": [MISMATCH]}
    assert info.value.accepted == []  # yielded before
    with pytest.raises(SampleProblems) as info:
        fusebench.load_dataset("folder", **params(root))  # a list: they are in the error
    assert [sample.id for sample in info.value.accepted] == ["pair01", "pair03"]
    copy = pickle.loads(pickle.dumps(info.value))  # as an error crosses to another process
    assert (str(copy), copy.dataset, copy.rejected) == (
        str(info.value),
        "folder",
        {"pair02": [MISMATCH]},
    )


def test_a_rejected_sample_fails_the_load_with_the_options_that_go_on(root):
    with pytest.raises(FuseBenchError) as info:
        load_selected("folder", params(root), SampleSelection())
    assert str(info.value) == (
        f"folder {root}: 1 problem: {MISMATCH}; to run without it, add "
        'exclude = ["pair02"] or skip_invalid = true to the dataset\'s [[datasets]] table'
    )


@pytest.mark.parametrize(
    "selection, kept, skipped",
    [
        (SampleSelection(exclude=("pair02",)), ["pair01", "pair03"], []),
        (SampleSelection(skip_invalid=True), ["pair01", "pair03"], ["pair02"]),
        (SampleSelection(samples=("pair03", "pair01")), ["pair01", "pair03"], []),
        (SampleSelection(skip_invalid=True, limit=1), ["pair01"], ["pair02"]),
        (SampleSelection(exclude=("pair01", "pair02"), limit=5), ["pair03"], []),
    ],
)
def test_selections(root, selection, kept, skipped):
    selected = load_selected("folder", params(root), selection)
    assert ids(selected) == kept  # in the dataset's order
    assert list(selected.skipped) == skipped
    assert all(selected.skipped[sample] == [MISMATCH] for sample in skipped)


def test_a_selection_of_a_valid_dataset(tmp_path):
    selection = SampleSelection(samples=("camera/blobs",), limit=1)
    selected = load_selected("multifocus", {"mask": "blobs", "size": 32}, selection)
    assert ids(selected) == ["camera/blobs"] and selected.skipped == {}
    every = load_selected("multifocus", {"mask": "blobs", "size": 32}, SampleSelection(limit=2))
    assert len(every.samples) == 2


def test_unknown_ids_are_listed_with_the_closest_ids(root):
    selection = SampleSelection(samples=("pair1", "pair03"), exclude=("zebra",), skip_invalid=True)
    with pytest.raises(FuseBenchError) as info:
        load_selected("folder", params(root), selection)
    assert str(info.value) == (
        "no such sample(s): samples: 'pair1' (did you mean 'pair01'?); exclude: 'zebra' "
        "(the dataset's 3 sample ids: pair01, pair03, pair02)"
    )


def test_a_selected_rejected_sample_fails_unless_skipped(root):
    with pytest.raises(FuseBenchError, match='add exclude = \\["pair02"\\] or skip_invalid'):
        load_selected("folder", params(root), SampleSelection(samples=("pair02",)))
    with pytest.raises(FuseBenchError, match=r"selection \(samples = \[\"pair02\"\], skip_inv"):
        load_selected(
            "folder", params(root), SampleSelection(samples=("pair02",), skip_invalid=True)
        )


def test_problems_of_no_sample_are_not_skipped(root):
    broken = {"root": str(root), "sources": ("a/*.png", "c/*.png")}  # c/ does not exist
    with pytest.raises(SampleProblems, match="c/\\*.png matches no file"):
        load_selected("folder", broken, SampleSelection(skip_invalid=True))


def test_an_error_passed_on_from_another_loader_is_not_skipped(root, scoped_registries):
    """A loader that calls ``folder`` and changes its samples does not vouch for folder's."""

    @fusebench.register_dataset("t_select_wrapped", has_reference=False)
    def wrapped(root=""):
        """Folder pairs with their sources swapped (test plugin)."""
        samples = list(folder(root=root, sources=("a/*.png", "b/*.png")))
        return [replace(sample, sources=sample.sources[::-1]) for sample in samples]

    with pytest.raises(SampleProblems):
        load_selected("t_select_wrapped", {"root": str(root)}, SampleSelection(skip_invalid=True))


def test_vifb_passes_its_accepted_samples_on(tmp_path):
    rng = np.random.default_rng(4)
    for name, shape in (("fight", (6, 8)), ("kettle", (6, 9))):
        write_image(tmp_path / "VI" / f"{name}.jpg", rng.integers(0, 256, (6, 8, 3)))
        write_image(tmp_path / "IR" / f"{name}.jpg", rng.integers(0, 256, shape))
    selected = load_selected("vifb", {"root": str(tmp_path)}, SampleSelection(skip_invalid=True))
    assert ids(selected) == ["fight"] and list(selected.skipped) == ["kettle"]
    assert selected.samples[0].sources[1].ndim == 2  # infrared made grey, as on a full load


# --- the suite file --------------------------------------------------------------------------


def suite_file(tmp_path, root, extra):
    path = tmp_path / "suite.toml"
    path.write_text(
        f"""\
[suite]
metrics = ["en"]

[[datasets]]
name = "folder"
root = "{root}"
sources = ["a/*.png", "b/*.png"]
{extra}
[[algorithms]]
name = "average"
"""
    )
    return path


@pytest.mark.parametrize(
    "extra, message",
    [
        ("limit = 0", "limit must be a positive whole number of samples, got 0"),
        ("limit = 2.5", "limit must be a positive whole number of samples, got 2.5"),
        ("limit = true", "limit must be a positive whole number of samples, got True"),
        ('samples = "pair01"', "samples must be a list of sample ids, got 'pair01'"),
        ('exclude = ["a", ""]', "exclude must be a list of sample ids, got ['a', '']"),
        ('samples = ["a", "a"]', "samples lists 'a' more than once"),
        ('skip_invalid = "yes"', "skip_invalid must be true or false, got 'yes'"),
        ('samples = ["a"]\nexclude = ["a"]', "samples and exclude both name 'a'"),
    ],
)
def test_selection_keys_are_checked_with_their_lines(tmp_path, root, extra, message):
    problems = validate_suite(suite_file(tmp_path, root, extra))
    assert [(problem.line, problem.message) for problem in problems] == [
        (8 + extra.count("\n"), f"dataset #1 (folder): {message}")
    ]


def test_selection_keys_the_dataset_takes_stay_its_parameters(tmp_path):
    path = tmp_path / "suite.toml"
    path.write_text(
        """\
[suite]
metrics = ["rmse"]

[[datasets]]
name = "misregistered"
base = {name = "multifocus", mask = "blobs", size = 64}
samples = ["camera/blobs"]
limit = 2
shifts = [1.0]
scales = [0.0]

[[algorithms]]
name = "average"
"""
    )
    (dataset,) = load_suite(path).datasets
    assert dataset.params["samples"] == ("camera/blobs",)
    assert dataset.selection == SampleSelection(limit=2)


def test_validate_checks_ids_as_the_run_does(tmp_path, root, cli):
    path = suite_file(tmp_path, root, 'samples = ["pair1"]\nskip_invalid = true')
    code, out, err = cli("validate", path)
    assert code == 2 and "did you mean 'pair01'?" in err and "valid" not in out
    path = suite_file(tmp_path, root, "skip_invalid = true")
    code, out, err = cli("validate", path)
    assert code == 0, err
    assert out.splitlines() == [
        f"{path}: valid",
        f"  dataset folder: skipped sample pair02 (skip_invalid): {MISMATCH}",
    ]


def test_a_run_skips_and_reports_the_invalid_samples(tmp_path, root, capsys):
    path = suite_file(tmp_path, root, "skip_invalid = true")
    summary = run_suite(load_suite(path, run_dir=tmp_path / "run"), workers=1, progress=False)
    assert summary.ok and sorted(set(summary.results["sample"])) == ["pair01", "pair03"]
    skipped = [{"dataset": "folder", "sample": "pair02", "problems": [MISMATCH]}]
    assert summary.skipped == skipped
    with ResultStore(tmp_path / "run", create=False) as store:
        (run,) = store.runs()
    assert json.loads(run["provenance"])["skipped_samples"] == skipped
    assert (
        f"  dataset folder: skipped sample pair02 (skip_invalid): {MISMATCH}"
        in run_info(tmp_path / "run").splitlines()
    )
    manifest = json.loads((tmp_path / "run" / "suite.json").read_text())
    assert manifest["datasets"][0]["selection"] == {"skip_invalid": True}
    from fusebench.cli.run import print_run

    assert print_run(load_suite(path), summary) == 0
    assert (
        f"1 invalid sample(s) skipped:\n  dataset folder: skipped sample pair02 (skip_invalid): "
        f"{MISMATCH}" in capsys.readouterr().err
    )


def test_tno_names_the_options_for_its_mismatched_scenes(tmp_path):
    """The full TNO archive has Triclobs scenes whose bands differ in size (tno module)."""
    rng = np.random.default_rng(5)
    for name, shape in {
        "FEL_images/Duine_sequence/visual/7400v.bmp": (8, 8),
        "FEL_images/Duine_sequence/thermal/7400i.bmp": (8, 8),
        "Triclobs_images/Marne_15/Marne_15_Vis.bmp": (8, 8),
        "Triclobs_images/Marne_15/Marne_15_II.bmp": (8, 8),
        "Triclobs_images/Marne_15/Marne_15_IR.bmp": (6, 8),
    }.items():
        write_image(tmp_path / name, rng.integers(0, 256, shape))
    archive = {"root": str(tmp_path), "bands": ("visual", "thermal")}
    with pytest.raises(FuseBenchError) as info:
        load_selected("tno", archive, SampleSelection())
    assert str(info.value).startswith(f"tno {tmp_path}: 1 problem: size mismatch in Triclobs/")
    assert str(info.value).endswith(
        'add exclude = ["Triclobs/Marne_15"] or skip_invalid = true to the dataset\'s '
        "[[datasets]] table"
    )
    skipping = load_selected("tno", archive, SampleSelection(skip_invalid=True))
    assert ids(skipping) == ["FEL/Duine/7400"] and list(skipping.skipped) == ["Triclobs/Marne_15"]
    # tno's own exclude parameter, which a suite's exclude key is for tno, leaves it unread
    excluded = load_selected(
        "tno", {**archive, "exclude": ("Triclobs/Marne_15",)}, SampleSelection()
    )
    assert ids(excluded) == ["FEL/Duine/7400"] and excluded.skipped == {}
