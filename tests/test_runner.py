"""The runner: results equal to direct scores, files written, output modes, candidates, store."""

import json
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import fusebench
from fusebench.bench import (
    RESULT_COLUMNS,
    ResultStore,
    export_results,
    load_results,
    load_suite,
    run_info,
    run_suite,
    safe_path_component,
)
from fusebench.errors import FuseBenchError
from fusebench.images import output_image, read_image

PLUGINS = Path(__file__).parent / "plugins" / "runner_plugins.py"

SUITE = f"""
[suite]
name = "tiny"
plugins = ["{PLUGINS}"]
metrics = ["t_runner_error", "t_runner_error:double", {{name = "t_runner_contrast", power = 2}}]

[[datasets]]
name = "t_runner_pairs"

[[algorithms]]
name = "t_runner_blend"

[[algorithms]]
name = "t_runner_blend"
weight = 0.8
"""


def run_tiny(tmp_path, text=SUITE, **options):
    path = tmp_path / "suite.toml"
    path.write_text(text)
    options.setdefault("workers", 1)
    return run_suite(load_suite(path, run_dir=tmp_path / "run"), progress=False, **options)


def test_runner_writes_tidy_results_equal_to_direct_scores(tmp_path):
    summary = run_tiny(tmp_path)
    results = summary.results
    on_disk = pd.read_csv(
        tmp_path / "run" / "results.csv", keep_default_na=False, na_values=["nan"]
    )
    assert tuple(on_disk.columns) == RESULT_COLUMNS
    pd.testing.assert_frame_equal(
        on_disk.drop(columns="error"), results.drop(columns="error"), check_dtype=False
    )
    # 3 samples × 2 configurations × (3 metrics with a reference, 1 blind metric without)
    assert len(results) == 2 * 3 + 2 * 1 + 2 * 3
    assert set(results["status"]) == {"ok"} and summary.ok
    assert summary.tasks_total == summary.tasks_computed == 6
    unreferenced = results[results["sample"] == "scene/1"]
    assert set(unreferenced["metric"]) == {"t_runner_contrast"}
    assert set(results["params"]) == {"{}", '{"weight":0.8}'}
    assert set(results["variant"]) == {"plain", "double", "default"}

    sample = fusebench.load_dataset("t_runner_pairs")[0]
    fused = output_image(fusebench.fuse(sample.sources, "t_runner_blend", weight=0.8), 255)
    expected = {
        ("t_runner_error", "plain"): fusebench.score(
            "t_runner_error", fused, reference=sample.reference
        ),
        ("t_runner_error", "double"): fusebench.score(
            "t_runner_error:double", fused, reference=sample.reference
        ),
        ("t_runner_contrast", "default"): fusebench.score(
            "t_runner_contrast", fused, sources=sample.sources, power=2
        ),
    }
    rows = results[
        (results["sample"] == "scene/0") & (results["algorithm"] == "t_runner_blend(weight=0.8)")
    ]
    assert {
        (m, v): value
        for m, v, value in rows[["metric", "variant", "value"]].itertuples(index=False)
    } == expected


def test_the_store_holds_every_result_with_its_timing(tmp_path):
    summary = run_tiny(tmp_path)
    with sqlite3.connect(tmp_path / "run" / "results.sqlite") as db:
        assert db.execute("PRAGMA journal_mode").fetchone() == ("wal",)
        scores = db.execute(
            "SELECT count(*), count(DISTINCT score_key), min(seconds) >= 0 "
            "FROM scores WHERE status = 'ok'"
        ).fetchone()
        tasks = db.execute(
            "SELECT count(*), sum(seconds > 0) FROM tasks WHERE run_id = ?", (summary.run_id,)
        ).fetchone()
        fused = db.execute("SELECT path, content_hash FROM fused").fetchall()
    assert scores == (14, 14, 1) and tasks == (6, 6)
    assert len(fused) == 6
    for path, digest in fused:  # every kept image is recorded with the hash of its bytes
        import hashlib

        assert hashlib.sha256((tmp_path / "run" / path).read_bytes()).hexdigest() == digest
    pd.testing.assert_frame_equal(load_results(tmp_path / "run"), summary.results)


def test_fused_images_are_written_losslessly_under_safe_paths(tmp_path):
    run_tiny(
        tmp_path, SUITE.replace('name = "t_runner_pairs"', 'name = "t_runner_pairs"\nbits = 16')
    )
    folder = tmp_path / "run" / "fused" / "t_runner_pairs" / "scene%2F0"
    assert sorted(p.name for p in folder.iterdir()) == [
        "t_runner_blend(weight=0.8).png",
        "t_runner_blend.png",
    ]
    image, data_range = read_image(folder / "t_runner_blend(weight=0.8).png")
    sample = fusebench.load_dataset("t_runner_pairs", bits=16)[0]
    fused = fusebench.fuse(sample.sources, "t_runner_blend", weight=0.8)
    assert data_range == 65535
    np.testing.assert_array_equal(image, output_image(fused, 65535))
    manifest = json.loads((tmp_path / "run" / "suite.json").read_text())
    algorithm = manifest["algorithms"][1]
    assert {key: algorithm[key] for key in ("label", "name", "variant", "params")} == {
        "label": "t_runner_blend(weight=0.8)",
        "name": "t_runner_blend",
        "variant": "default",
        "params": {"weight": 0.8},
    }
    assert algorithm["distribution"] is None and algorithm["module"].startswith("fusebench_suite_")


def test_keep_fused_chooses_the_images_written(tmp_path):
    text = SUITE.replace(
        'name = "tiny"', 'name = "tiny"\nkeep_fused = ["t_runner_blend(weight=0.8)"]'
    )
    run_tiny(tmp_path, text)
    kept = sorted(p.name for p in (tmp_path / "run" / "fused").rglob("*.png"))
    assert kept == ["t_runner_blend(weight=0.8).png"] * 3


@pytest.mark.parametrize(
    "text, expected",
    [
        ("../a/b", "%2E.%2Fa%2Fb"),
        ("camera/halves", "camera%2Fhalves"),
        ("rolp:toet(levels=3)", "rolp%3Atoet(levels=3)"),
        ("", "%"),
    ],
)
def test_safe_path_components(text, expected):
    assert safe_path_component(text) == expected


def test_output_mode_decides_what_the_metrics_see(tmp_path):
    # an offset pushes the fused image outside 0..255: "image" clips and rounds, "raw" does not
    text = SUITE.replace("weight = 0.8", "offset = 300.4")
    index = ["sample", "algorithm", "metric", "variant"]
    clipped = run_tiny(tmp_path, text).results.set_index(index)["value"]
    raw = run_tiny(
        tmp_path, text.replace('name = "tiny"', 'name = "tiny"\noutput = "raw"')
    ).results.set_index(index)["value"]
    key = ("scene/0", "t_runner_blend(offset=300.4)", "t_runner_error", "plain")
    sample = fusebench.load_dataset("t_runner_pairs")[0]
    assert clipped[key] == pytest.approx(np.mean(255 - sample.reference) / 255)
    assert raw[key] == pytest.approx(
        np.mean(np.abs((sample.sources[0] + sample.sources[1]) / 2 + 300.4 - sample.reference))
        / 255
    )


def test_candidate_samples_are_scored_as_they_are(tmp_path):
    log = tmp_path / "calls.log"
    text = SUITE.replace("t_runner_pairs", "t_runner_candidates").replace(
        'name = "t_runner_blend"\n', f'name = "t_runner_blend"\nlog = "{log}"\n'
    )
    results = run_tiny(tmp_path, text).results
    assert not log.exists()  # nothing was fused
    assert list(pd.unique(results["algorithm"])) == ["shifted", "flipped"]
    # no sources: the blind metric does not apply
    assert set(results["metric"]) == {"t_runner_error"} and set(results["params"]) == {"{}"}
    shifted = results[(results["algorithm"] == "shifted") & (results["variant"] == "plain")]
    assert shifted["value"].tolist() == [pytest.approx(5 / 255)]
    assert (tmp_path / "run" / "fused" / "t_runner_candidates" / "ref" / "flipped.png").is_file()


def test_a_bad_candidate_is_a_failed_task_and_the_others_are_scored(tmp_path):
    text = SUITE.replace(
        'name = "t_runner_pairs"', 'name = "t_runner_candidates"\nshape_error = true'
    )
    summary = run_tiny(tmp_path, text)
    failed = summary.failures
    assert set(failed["algorithm"]) == {"shifted"} and set(failed["status"]) == {"failed"}
    assert failed["error"].str.contains("differ in shape").all()
    flipped = summary.results[summary.results["algorithm"] == "flipped"]
    assert set(flipped["status"]) == {"ok"}
    assert not list((tmp_path / "run").rglob(".tmp-*"))


def test_a_run_without_algorithms_needs_candidate_samples(tmp_path):
    text = SUITE.split("[[algorithms]]")[0]
    assert (
        len(run_tiny(tmp_path, text.replace("t_runner_pairs", "t_runner_candidates")).results) == 4
    )
    with pytest.raises(
        FuseBenchError, match="sample scene/0 has no candidate images and the suite lists no"
    ):
        run_tiny(tmp_path, text)


def test_a_dataset_listed_twice_is_computed_once(tmp_path):
    log = tmp_path / "calls.log"
    text = (
        SUITE.replace('name = "t_runner_blend"\n', f'name = "t_runner_blend"\nlog = "{log}"\n')
        + '\n[[datasets]]\nname = "t_runner_pairs"\nlabel = "again"\n'
    )
    summary = run_tiny(tmp_path, text)
    assert len(log.read_text().splitlines()) == 6
    first, again = (
        summary.results[summary.results["dataset"] == label]
        for label in ("t_runner_pairs", "again")
    )
    assert first["value"].tolist() == again["value"].tolist() and len(first) == 14


def test_exports_agree_with_the_store(tmp_path):
    summary = run_tiny(tmp_path)
    run = tmp_path / "run"
    csv = pd.read_csv(
        export_results(run, "csv", tmp_path / "r.csv"), keep_default_na=False, na_values=["nan"]
    )
    records = json.loads(export_results(run, "json", tmp_path / "r.json").read_text())
    assert csv["value"].tolist() == summary.results["value"].tolist()
    assert [r["value"] for r in records] == summary.results["value"].tolist()  # every bit
    assert set(records[0]) == set(RESULT_COLUMNS) and records[0]["error"] is None
    pytest.importorskip("pyarrow")
    parquet = pd.read_parquet(export_results(run, "parquet", tmp_path / "r.parquet"))
    pd.testing.assert_frame_equal(parquet, summary.results)
    with pytest.raises(FuseBenchError, match="unknown export format 'xls'"):
        export_results(run, "xls", tmp_path / "r.xls")


def test_info_reports_provenance_and_counts(tmp_path):
    run_tiny(tmp_path)
    run_tiny(tmp_path)
    text = run_info(tmp_path / "run")
    assert "(2 run(s))" in text
    assert f"fusebench {fusebench.__version__}" in text
    assert f"numpy {np.__version__}" in text and "scipy" in text and "pyrtools" in text
    assert "tasks computed: 6 (6 ok, 0 failed)" in text  # run 1
    assert "tasks computed: 0 (0 ok, 0 failed)" in text  # run 2: everything was in the store
    assert text.count("scores of the suite: 14 (14 ok, 0 failed, 0 pending)") == 2
    with ResultStore(tmp_path / "run", create=False) as store:
        [first, second] = store.runs()
    assert first["status"] == second["status"] == "finished"
    assert first["suite_hash"] == second["suite_hash"] and len(first["suite_hash"]) == 64
    assert "t_runner_blend" in first["suite_text"]
    assert json.loads(first["provenance"])["dependencies"]["numpy"] == np.__version__


def test_reading_a_directory_without_a_run_is_a_clear_error(tmp_path):
    with pytest.raises(FuseBenchError, match="no run here"):
        run_info(tmp_path)
    (tmp_path / "results.sqlite").write_bytes(b"not a database at all" * 100)
    with pytest.raises(FuseBenchError, match=r"results.sqlite is damaged \(file is not a data"):
        load_results(tmp_path)


def test_bad_runner_arguments(tmp_path):
    with pytest.raises(FuseBenchError, match="workers must be a positive integer"):
        run_tiny(tmp_path, workers=0)
    with pytest.raises(FuseBenchError, match="unknown scheduler 'slurm'"):
        run_tiny(tmp_path, scheduler="slurm")
    with pytest.raises(FuseBenchError, match="needs --address"):
        run_tiny(tmp_path, scheduler="dask")


def test_a_chunk_computes_the_sources_phase_congruency_once(monkeypatch):
    from fusebench.bench import parse_suite
    from fusebench.bench.plan import build_plan, pending_chunks
    from fusebench.bench.work import run_chunk
    from fusebench.metrics import phase_congruency as pc_module

    computed = []
    original = pc_module.phase_congruency

    def counting(image, *args, **kwargs):
        computed.append(image.shape)
        return original(image, *args, **kwargs)

    monkeypatch.setattr(pc_module, "phase_congruency", counting)
    suite = parse_suite(
        {
            "suite": {"metrics": ["pblind", "fblind", "pref"]},
            "datasets": [{"name": "multifocus", "images": ["camera"], "size": 64}],
            "algorithms": [
                {"name": "average"},
                {"name": "maximum"},
                {"name": "laplacian", "levels": 2},
            ],
        }
    )
    [chunk] = pending_chunks(build_plan(suite), suite, set(), {}, "/nonexistent", workers=1)
    results = list(run_chunk(chunk))
    assert [len(r.scores) for r in results] == [3, 3, 3]
    assert all(s.status == "ok" for r in results for s in r.scores)
    # the two sources and the reference once for the chunk, each fused image once
    assert len(computed) == 3 + 3
