"""Scoring fused images fusebench did not make: ``[[results]]``, ``evaluate``, ``load_results``."""

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import fusebench
from fusebench.bench import load_suite, run_suite
from fusebench.bench.suite import validate_suite
from fusebench.datasets.results import find_results, parse_pattern
from fusebench.errors import FuseBenchError, InputError, ParameterError

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs


def touch(folder: Path, *names: str) -> None:
    for name in names:
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"")


# --- finding files -------------------------------------------------------------------------------


def test_longest_id_wins_and_methods_keep_underscores(tmp_path):
    touch(
        tmp_path,
        "walking_ADF.jpg",
        "walking2_ADF.jpg",
        "walking2_DCT_Corr.jpg",
        "walking_HMSD_GF.jpg",
        ".hidden_ADF.jpg",
        "notes.txt",
    )
    found = find_results(["walking", "walking2"], parse_pattern("{id}_{method}.jpg"), base=tmp_path)
    assert found.files == {
        "walking": {
            "ADF": tmp_path / "walking_ADF.jpg",
            "HMSD_GF": tmp_path / "walking_HMSD_GF.jpg",
        },
        "walking2": {
            "ADF": tmp_path / "walking2_ADF.jpg",
            "DCT_Corr": tmp_path / "walking2_DCT_Corr.jpg",
        },
    }
    assert found.labels == ["ADF", "DCT_Corr", "HMSD_GF"]
    assert found.missing == {"DCT_Corr": ["walking"], "HMSD_GF": ["walking2"]}
    assert found.stray == []  # hidden files and files of another shape are not results


def test_mixed_extensions_strays_and_ambiguous_files(tmp_path):
    touch(tmp_path, "res/a_M.bmp", "res/b_M.jpg", "res/c_M.jpg", "res/c_M.png", "res/zz_M.jpg")
    found = find_results(["a", "b", "c"], parse_pattern("res/{id}_{method}.*"), base=tmp_path)
    assert found.files == {
        "a": {"M": tmp_path / "res/a_M.bmp"},
        "b": {"M": tmp_path / "res/b_M.jpg"},
    }
    assert found.ambiguous == [("c", "M", [tmp_path / "res/c_M.jpg", tmp_path / "res/c_M.png"])]
    assert found.stray == [tmp_path / "res/zz_M.jpg"]
    problems = found.problems()
    assert any("M: no file for 1 sample(s): c" in p for p in problems)
    assert any("sample c has several files" in p for p in problems)
    assert any("1 file(s) match no sample" in p and "zz_M.jpg" in p for p in problems)


def test_ids_with_slashes_are_folders_and_fixed_labels(tmp_path):
    touch(tmp_path, "out/FEL/Duine/7404.png", "out/FEL/Tree/4906.png", "out/FEL/Tree/9999.png")
    found = find_results(
        ["FEL/Duine/7404", "FEL/Tree/4906"], parse_pattern("out/{id}.png", "MyNet"), base=tmp_path
    )
    assert found.files == {
        "FEL/Duine/7404": {"MyNet": tmp_path / "out/FEL/Duine/7404.png"},
        "FEL/Tree/4906": {"MyNet": tmp_path / "out/FEL/Tree/4906.png"},
    }
    assert found.stray == [tmp_path / "out/FEL/Tree/9999.png"]


def test_root_placeholder_and_absolute_patterns(tmp_path):
    touch(tmp_path, "checkout/output/x_A.jpg")
    pattern = parse_pattern("{root}/output/{id}_{method}.jpg")
    found = find_results(["x"], pattern, base="/nowhere", root=str(tmp_path / "checkout"))
    assert found.files == {"x": {"A": tmp_path / "checkout/output/x_A.jpg"}}
    absolute = parse_pattern(str(tmp_path / "checkout/output/{id}_{method}.jpg"))
    assert find_results(["x"], absolute, base="/nowhere").files == found.files


@pytest.mark.parametrize(
    "pattern, label, message",
    [
        ("", None, "non-empty string"),
        ("out/{method}.png", None, "needs {id} exactly once"),
        ("{id}/{id}.png", "L", "needs {id} exactly once"),
        ("{id}_{name}.png", None, "unknown placeholder(s) {name}"),
        ("{id}.png", None, "needs a label"),
        ("{id}_{method}.png", "L", "not both"),
        ("out/{root}/{id}.png", "L", "{root} may only start"),
        ("**/{id}.png", "L", "** is not supported"),
        ("{id}_{method.png", None, "unbalanced"),
    ],
)
def test_bad_patterns_are_rejected_with_the_reason(pattern, label, message):
    with pytest.raises(ParameterError) as raised:
        parse_pattern(pattern, label)
    assert message in str(raised.value)


# --- suites: a folder dataset with result files --------------------------------------------------


def write_png(path: Path, image: np.ndarray) -> None:
    fusebench.write_image(path, image, 255)


@pytest.fixture
def pairs(tmp_path):
    """Three grey 32×32 pairs (a/<id>.png, b/<id>.png) and results of two methods + one fixed."""
    rng = np.random.default_rng(7)
    ids = ["p1", "p2", "p10"]  # p1 is a prefix of p10
    images = {}
    for sample in ids:
        a, b = (np.round(rng.uniform(0, 255, (32, 32))) for _ in range(2))
        write_png(tmp_path / "data/a" / f"{sample}.png", a)
        write_png(tmp_path / "data/b" / f"{sample}.png", b)
        images[sample] = (a, b)
        write_png(tmp_path / "published" / f"{sample}_AVG_W.png", np.round((a + b) / 2))
        write_png(tmp_path / "published" / f"{sample}_MAX.png", np.maximum(a, b))
        write_png(tmp_path / "mynet" / f"{sample}.png", np.round(0.7 * a + 0.3 * b))
    return tmp_path, images


def write_suite(folder: Path, body: str) -> Path:
    path = folder / "suite.toml"
    path.write_text(body)
    return path


SUITE = """
[suite]
name = "ext"
keep_fused = "all"
metrics = ["qabf", "mi_qu"]

[[datasets]]
name = "folder"
root = "{root}"
sources = ["a/*.png", "b/*.png"]

[[algorithms]]
name = "average"

[[results]]
pattern = "published/{{id}}_{{method}}.png"

[[results]]
label = "MyNet"
pattern = "{{root}}/../mynet/{{id}}.*"
"""


def test_results_are_columns_beside_algorithms_with_the_api_values(pairs, monkeypatch):
    folder, images = pairs
    monkeypatch.chdir(folder)
    suite = load_suite(write_suite(folder, SUITE.format(root=folder / "data")))
    summary = run_suite(suite, run_dir=folder / "run", workers=1, progress=False)
    assert summary.ok and summary.problems == []
    results = summary.results
    assert set(results["algorithm"]) == {"average", "AVG_W", "MAX", "MyNet"}
    origins = results.groupby("algorithm")["origin"].first().to_dict()
    assert origins == {
        "average": "fused",
        "AVG_W": "external",
        "MAX": "external",
        "MyNet": "external",
    }
    for row in results[results["algorithm"] == "MAX"].itertuples():
        a, b = images[row.sample]
        assert row.value == fusebench.score(row.metric, np.maximum(a, b), sources=[a, b])
    # read in place: nothing of the results is copied into the run directory
    kept = sorted(
        p.relative_to(folder / "run").as_posix() for p in (folder / "run/fused").rglob("*.png")
    )
    assert kept == [f"fused/folder/{s}/average.png" for s in ("p1", "p10", "p2")]
    manifest = json.loads((folder / "run/suite.json").read_text())
    assert [r["coverage"] for r in manifest["results"]] == [
        {"AVG_W": [3, 3], "MAX": [3, 3]},
        {"MyNet": [3, 3]},
    ]
    exported = pd.read_csv(folder / "run/results.csv")
    assert set(exported.loc[exported["algorithm"] == "MyNet", "origin"]) == {"external"}


def test_rerun_computes_nothing_and_a_resaved_file_exactly_its_tasks(pairs, monkeypatch):
    folder, images = pairs
    monkeypatch.chdir(folder)
    suite = load_suite(write_suite(folder, SUITE.format(root=folder / "data")))
    first = run_suite(suite, run_dir=folder / "run", workers=1, progress=False)
    again = run_suite(suite, run_dir=folder / "run", workers=1, progress=False)
    assert again.tasks_computed == 0 and again.tasks_total == first.tasks_total == 12
    os.utime(folder / "published/p2_MAX.png")  # touched, same bytes: nothing to do
    assert run_suite(suite, run_dir=folder / "run", workers=1, progress=False).tasks_computed == 0
    a, b = images["p2"]
    write_png(folder / "published/p2_MAX.png", np.minimum(a, b))  # re-saved with new content
    changed = run_suite(suite, run_dir=folder / "run", workers=1, progress=False)
    assert changed.tasks_computed == 1
    row = changed.results.query("sample == 'p2' and algorithm == 'MAX' and metric == 'qabf'")
    assert row["value"].item() == fusebench.score("qabf", np.minimum(a, b), sources=[a, b])
    unchanged = changed.results.query("algorithm != 'MAX' or sample != 'p2'")
    previous = first.results.query("algorithm != 'MAX' or sample != 'p2'")
    assert unchanged["value"].tolist() == previous["value"].tolist()


def test_planted_problems_are_all_reported_and_the_rest_is_scored(pairs, monkeypatch, cli):
    folder, images = pairs
    monkeypatch.chdir(folder)
    (folder / "published/p10_MAX.png").unlink()  # missing
    (folder / "published/p2_AVG_W.png").write_bytes(b"not an image")  # does not decode
    write_png(folder / "published/p1_MAX.png", np.zeros((16, 32)))  # wrong size
    write_png(folder / "published/p3_MAX.png", np.zeros((32, 32)))  # stray
    suite_file = write_suite(folder, SUITE.format(root=folder / "data"))
    code, out, err = cli("validate", suite_file)
    assert code == 0
    assert "MAX: 2 of 3 samples" in out and "AVG_W: 3 of 3 samples" in out
    assert "MAX: no file for 1 sample(s): p10" in out
    assert "match no sample" in out and "p3_MAX.png" in out
    assert "p2_AVG_W.png: not an image file" in out
    assert "p1_MAX.png: 32×16 pixels, the sources are 32×32" in out
    code, out, err = cli("run", suite_file, "--run-dir", folder / "run", "-j", "1", "-q")
    assert code == 1  # failed tasks
    assert "MAX: no file for 1 sample(s): p10" in err and "p3_MAX.png" in err
    results = pd.read_csv(folder / "run/results.csv")
    failed = results[results["status"] == "failed"]
    assert set(zip(failed["sample"], failed["algorithm"])) == {("p2", "AVG_W"), ("p1", "MAX")}
    errors = dict(zip(failed["algorithm"], failed["error"]))
    assert "p2_AVG_W.png" in errors["AVG_W"] and "cannot read" in errors["AVG_W"]
    assert "32×16 pixels, the sources are 32×32" in errors["MAX"]
    assert not ((results["sample"] == "p10") & (results["algorithm"] == "MAX")).any()
    assert (results["status"] == "ok").sum() == 2 * (12 - 1 - 2)


@pytest.mark.parametrize(
    "results, message",
    [
        ('[[results]]\npattern = "published/{id}.png"\n', "needs a label"),
        ('[[results]]\npattern = "nowhere/{id}_{method}.png"\n', "does not exist"),
        (
            '[[results]]\npattern = "published/{id}_{method}.png"\ndatasets = ["nope"]\n',
            "unknown dataset label(s) 'nope'",
        ),
        (
            '[[results]]\npattern = "published/{id}_{method}.png"\nfolder = 1\n',
            "unknown key folder",
        ),
        ('[[results]]\nlabel = "average"\npattern = "mynet/{id}.png"\n', "already an algorithm's"),
    ],
)
def test_suite_problems_of_results_tables_have_lines(pairs, monkeypatch, results, message):
    folder, _ = pairs
    monkeypatch.chdir(folder)
    body = SUITE.format(root=folder / "data").split("[[results]]")[0] + results
    problems = validate_suite(write_suite(folder, body))
    assert [p.message for p in problems if message in p.message], problems
    assert all(p.line for p in problems if message in p.message)


def test_a_method_label_clashing_with_an_algorithm_is_an_error(pairs, monkeypatch):
    folder, images = pairs
    monkeypatch.chdir(folder)
    for sample, (a, b) in images.items():
        write_png(folder / "published" / f"{sample}_average.png", (a + b) / 2)
    suite = load_suite(write_suite(folder, SUITE.format(root=folder / "data")))
    with pytest.raises(FuseBenchError, match="average also name another column"):
        run_suite(suite, run_dir=folder / "run", workers=1, progress=False)


def test_evaluate_and_the_api_give_the_suite_numbers(pairs, monkeypatch, cli):
    folder, images = pairs
    monkeypatch.chdir(folder)
    code, out, err = cli(
        "evaluate",
        "folder",
        "--root",
        "data",
        "-p",
        "sources=a/*.png,b/*.png",
        "--results",
        "published/{id}_{method}.png",
        "--results",
        "MyNet=mynet/{id}.png",
        "-m",
        "qabf",
        "mi_qu",
        "-q",
        "--run-dir",
        "ev",
        "-f",
        "json",
        "-o",
        "report.json",
    )
    assert code == 0, err
    assert "AVG_W" in out and "MyNet" in out and "wrote report.json" in out
    results = pd.read_csv(folder / "ev/results.csv")
    samples = fusebench.load_dataset(
        "folder", root=str(folder / "data"), sources=("a/*.png", "b/*.png")
    )
    loaded = fusebench.load_results(samples, "published/{id}_{method}.png")
    loaded_mynet = fusebench.load_results(samples, "mynet/{id}.png", "MyNet")
    for sample in samples:
        # label is used: the query string below reads it as @label, which B007 cannot see
        for label, image in {**loaded[sample.id], **loaded_mynet[sample.id]}.items():  # noqa: B007
            for metric in ("qabf", "mi_qu"):
                row = results.query(
                    "sample == @sample.id and algorithm == @label and metric == @metric"
                )
                assert row["value"].item() == fusebench.score(metric, image, sources=sample.sources)
    code, out, _ = cli(
        "evaluate",
        "folder",
        "--root",
        "data",
        "-p",
        "sources=a/*.png,b/*.png",
        "--results",
        "published/{id}_{method}.png",
        "--results",
        "MyNet=mynet/{id}.png",
        "-m",
        "qabf",
        "mi_qu",
        "-q",
        "--run-dir",
        "ev",
    )
    assert code == 0 and "0 task(s) computed, 9 already in the run directory" in out


def test_load_results_lists_every_problem_or_warns(pairs):
    folder, _ = pairs
    (folder / "published/p1_MAX.png").unlink()
    (folder / "published/p2_MAX.png").write_bytes(b"junk")
    samples = fusebench.load_dataset(
        "folder", root=str(folder / "data"), sources=("a/*.png", "b/*.png")
    )
    with pytest.raises(InputError) as raised:
        fusebench.load_results(samples, str(folder / "published/{id}_{method}.png"))
    assert "2 problem(s)" in str(raised.value) and "p1" in str(raised.value)
    with pytest.warns(UserWarning, match="p2_MAX.png"):
        loaded = fusebench.load_results(
            samples, str(folder / "published/{id}_{method}.png"), strict=False
        )
    assert sorted(loaded["p10"]) == ["AVG_W", "MAX"] and sorted(loaded["p2"]) == ["AVG_W"]


# --- the benchmarks' own checkouts ---------------------------------------------------------------


def vifb_published(checkout: Path, metric: str) -> dict[tuple[str, str], float]:
    values = {}
    for path in (checkout / "output/evaluation_metrics_single").glob(f"*_{metric}.txt"):
        stem = path.name[: -len(f"_{metric}.txt")]
        values[stem] = float(path.read_text())
    return values


def test_vifb_checkout_reproduces_its_own_qabf_per_channel(shared_data, tmp_path, cli):
    checkout = shared_data / "VIFB-checkout"
    suite = Path(__file__).resolve().parents[1] / "suites" / "vifb-results.toml"
    code, out, err = cli(
        "run", suite, "--root", checkout, "--run-dir", tmp_path / "run", "-j", "2", "-q"
    )
    assert code == 0, err
    results = pd.read_csv(tmp_path / "run/results.csv")
    assert len(results) == 25 * 21 and set(results["origin"]) == {"external"}
    published = vifb_published(checkout, "Qabf")
    relative = np.array(
        [
            abs(row.value - published[f"{row.sample}_{row.algorithm}"])
            / abs(published[f"{row.sample}_{row.algorithm}"])
            for row in results.itertuples()
        ]
    )
    assert np.mean(relative <= 1e-3) >= 0.97
    assert np.median(relative) <= 1e-5
    # the same through evaluate into the same run directory: same keys, nothing computed
    code, out, err = cli(
        "evaluate",
        "vifb",
        "--root",
        checkout,
        "--results",
        "{root}/output/fused_images/{id}_{method}.jpg",
        "-m",
        "qabf:hong2007",
        "--colour",
        "per-channel",
        "--run-dir",
        tmp_path / "run",
        "-q",
    )
    assert code == 0 and "0 task(s) computed, 525 already" in out
    assert "scored per RGB channel" in out


def test_mfifb_checkout_with_mixed_extensions(shared_data, tmp_path, cli):
    checkout = shared_data / "MFIFB-checkout-subset"
    code, out, err = cli(
        "evaluate",
        "mfifb",
        "--root",
        checkout,
        "--results",
        "{root}/fused_images/{id}_{method}.*",
        "-m",
        "qabf",
        "--run-dir",
        tmp_path / "run",
        "-q",
    )
    assert code == 0, err
    results = pd.read_csv(tmp_path / "run/results.csv")
    assert results["algorithm"].nunique() == 30 and results["sample"].nunique() == 5
    assert len(results) == 150 and (results["status"] == "ok").all()
    assert {"DCT_Corr", "MST_SR"} <= set(results["algorithm"])


def test_metric_labels_name_table_rows_and_are_exported(pairs, monkeypatch):
    from fusebench.reports import build_tables

    folder, _ = pairs
    monkeypatch.chdir(folder)
    body = SUITE.format(root=folder / "data").replace(
        'metrics = ["qabf", "mi_qu"]',
        'metrics = [{name = "qabf", variant = "hong2007", label = "Qabf"}, "mi_qu"]',
    )
    summary = run_suite(
        load_suite(write_suite(folder, body)), run_dir=folder / "run", workers=1, progress=False
    )
    exported = pd.read_csv(folder / "run/results.csv")
    assert dict(zip(exported["variant"], exported["metric_label"])) == {
        "hong2007": "Qabf",
        "default": "mi_qu",
    }
    table = build_tables(summary.results)[0]
    assert list(table.means.index) == ["Qabf", "mi_qu"]
    assert table.directions["Qabf"] == "higher"
