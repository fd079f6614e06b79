"""Plugins cannot corrupt each other: they are handed read-only arrays, and a plugin that writes
into them, returns complex values, yields bad samples, or exits or hangs at import is one clear
error (a failed task in a run) while every other plugin's results stay as they were.

The plugins are those of ``plugins/isolation_plugins.py``, imported by path (as suites do).
"""

import os
import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import fusebench
from fusebench.bench import load_suite, parse_suite, run_suite
from fusebench.bench.plan import build_plan, pending_chunks
from fusebench.bench.work import run_chunk
from fusebench.errors import ParameterError, PluginError
from fusebench.metrics.features import FeatureCache
from fusebench.plugin_imports import IMPORT_TIMEOUT_VARIABLE, import_plugins

PLUGINS = (Path(__file__).parent / "plugins" / "isolation_plugins.py").resolve()
PROJECT = Path(__file__).resolve().parents[1]
WRITES = ("setitem", "iadd", "out", "sort")
MUST_NOT = "must not modify its inputs, which are read-only (copy an array before changing it)"
MUST_NOT_RE = re.escape(MUST_NOT)
COMPARED = ["dataset", "sample", "algorithm", "metric", "variant", "value", "status"]


@pytest.fixture
def plugins(scoped_registries):
    """The isolation plugins, registered for the test only."""
    import_plugins((str(PLUGINS),))


def pair(size=16, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (size, size)).astype(float) for _ in range(2)]


def assert_one_line_error(code, err, *fragments):
    """Exit 2, at most three lines on stderr, no traceback, and the fragments in the message."""
    assert code == 2, err
    assert len(err.strip().splitlines()) <= 3, err
    assert "Traceback" not in err
    assert err.startswith("fusebench: error: ")
    for fragment in fragments:
        assert fragment in err, err


# --- the API: read-only inputs, the caller's arrays untouched ------------------------------------


@pytest.mark.parametrize("how", WRITES)
def test_an_algorithm_writing_into_its_sources_is_an_error_and_they_stay_intact(plugins, how):
    sources = pair()
    before = [s.copy() for s in sources]
    with pytest.raises(PluginError, match=rf"^algorithm t_iso_overwrite:default {MUST_NOT_RE}: "):
        fusebench.fuse(sources, "t_iso_overwrite", how=how)
    for source, original in zip(sources, before):
        np.testing.assert_array_equal(source, original)
        assert source.flags.writeable  # the caller's arrays are not frozen, only what is handed
    # and the same sources fuse as before with a well-behaved algorithm
    np.testing.assert_array_equal(fusebench.fuse(sources, "average"), (before[0] + before[1]) / 2)


def test_colour_sources_reach_the_algorithm_read_only_too(plugins):
    rng = np.random.default_rng(1)
    sources = [rng.uniform(0, 255, (8, 8, 3)), rng.uniform(0, 255, (8, 8))]
    with pytest.raises(PluginError, match="must not modify its inputs"):
        fusebench.fuse(sources, "t_iso_overwrite")


def test_an_algorithm_handing_back_a_source_gives_the_caller_an_array_of_its_own(plugins):
    sources = pair()
    fused = fusebench.fuse(sources, "t_iso_first")
    np.testing.assert_array_equal(fused, sources[0])
    assert fused.flags.writeable and not np.shares_memory(fused, sources[0])


@pytest.mark.parametrize(
    ("metric", "images"),
    [
        ("t_iso_overwrite_fused", {}),
        ("t_iso_overwrite_sources", {"sources": True}),
        ("t_iso_overwrite_reference", {"reference": True}),
    ],
)
def test_a_metric_writing_into_an_image_is_an_error_and_the_callers_arrays_stay(
    plugins, metric, images
):
    sources = pair()
    fused, reference = (sources[0] + sources[1]) / 2, np.maximum(*sources)
    arrays = [fused, reference, *sources]
    before = [a.copy() for a in arrays]
    given = {
        "sources": sources if images.get("sources") else None,
        "reference": reference if images.get("reference") else None,
    }
    with pytest.raises(PluginError, match=rf"^metric {metric}:default {MUST_NOT_RE}: ValueError: "):
        fusebench.score(metric, fused, **given)
    for array, original in zip(arrays, before):
        np.testing.assert_array_equal(array, original)
        assert array.flags.writeable


@pytest.mark.parametrize("how", WRITES)
def test_a_metric_writing_into_the_fused_image_leaves_the_next_metric_its_image(plugins, how):
    sources = pair()
    fused = (sources[0] + 2 * sources[1]) / 3
    cache = FeatureCache()
    expected = fusebench.score("qabf", fused, sources=sources)
    with pytest.raises(PluginError, match="t_iso_overwrite_fused:default must not modify"):
        fusebench.score("t_iso_overwrite_fused", fused, features=cache, how=how)
    assert fusebench.score("qabf", fused, sources=sources, features=cache) == expected


def test_a_metric_writing_into_a_cached_feature_leaves_it_intact_for_the_others(plugins):
    sources = pair()
    fused = (sources[0] + 2 * sources[1]) / 3
    expected = fusebench.score("qabf", fused, sources=sources)
    cache = FeatureCache()
    with pytest.raises(PluginError, match="t_iso_overwrite_feature:default must not modify"):
        fusebench.score("t_iso_overwrite_feature", fused, sources=sources, features=cache)
    assert cache.computed["sobel_gradients"] == 1
    assert fusebench.score("qabf", fused, sources=sources, features=cache) == expected
    assert cache.computed["sobel_gradients"] == 3  # the first source's came from the cache


def test_cached_features_are_read_only_whatever_they_are_made_of():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Pair:
        first: np.ndarray
        second: np.ndarray

    cache = FeatureCache()
    image = np.arange(12.0).reshape(3, 4)
    computed = {
        "array": lambda im: im * 2,
        "tuple": lambda im: (im * 2, [im + 1, {"deep": im - 1}]),
        "dataclass": lambda im: Pair(im * 2, im + 1),
    }
    arrays = {
        "array": lambda value: [value],
        "tuple": lambda value: [value[0], value[1][0], value[1][1]["deep"]],
        "dataclass": lambda value: [value.first, value.second],
    }
    for name, compute in computed.items():
        value = cache.get(name, compute, image)
        assert cache.get(name, compute, image) is value
        assert all(not array.flags.writeable for array in arrays[name](value)), name
    # a feature that is its image itself: handed out read-only, the image stays writeable
    same = cache.get("identity", lambda im: im, image)
    assert same is not image and np.shares_memory(same, image)
    assert not same.flags.writeable and image.flags.writeable
    assert cache.get("scalar", lambda im: float(im.sum()), image) == 66.0


def test_features_read_back_from_disk_are_read_only(tmp_path):
    image = np.arange(12.0).reshape(3, 4)
    FeatureCache(tmp_path).get("double", lambda im: im * 2, image)
    again = FeatureCache(tmp_path)
    value = again.get("double", lambda im: im * 2, image)
    assert again.computed["double"] == 0 and not value.flags.writeable


def test_a_shared_cache_hands_a_metric_one_view_per_array_so_digests_are_remembered():
    cache = FeatureCache()
    image = np.zeros((4, 5))
    view = cache.read_only(image)
    assert cache.read_only(image) is view and not view.flags.writeable
    assert cache.read_only(view) is view  # already read-only: as it is
    cache.digest(view)
    assert id(view) in cache._digests


# --- complex results -----------------------------------------------------------------------------


@pytest.mark.parametrize("imaginary", [1.0, 0.0])
def test_an_algorithm_returning_complex_values_is_an_error_without_a_warning(plugins, imaginary):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning, no dropped imaginary part
        with pytest.raises(PluginError, match=r"^algorithm t_iso_complex:default returned complex"):
            fusebench.fuse(pair(), "t_iso_complex", imaginary=imaginary)


@pytest.mark.parametrize("form", ["python", "complex64", "complex128", "array"])
@pytest.mark.parametrize("imaginary", [2.0, 0.0])
def test_a_metric_returning_a_complex_value_is_an_error(plugins, form, imaginary):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(
            PluginError, match=r"^metric t_iso_complex_metric:default returned comp"
        ):
            fusebench.score("t_iso_complex_metric", np.ones((4, 4)), imaginary=imaginary, form=form)


# --- dataset plugins -----------------------------------------------------------------------------


def test_a_dataset_raising_mid_iteration_is_one_error_naming_it(plugins):
    with pytest.raises(PluginError) as caught:
        fusebench.load_dataset("t_iso_pairs", fail_at=2)
    assert str(caught.value) == (
        "dataset plugin t_iso_pairs:default failed after 2 sample(s): "
        "RuntimeError: sample 2 is unreadable"
    )


def test_a_dataset_with_duplicate_ids_is_one_error_listing_them(plugins):
    with pytest.raises(PluginError) as caught:
        fusebench.load_dataset("t_iso_pairs", count=4, duplicate="pair/again")
    assert str(caught.value) == (
        "dataset plugin t_iso_pairs:default yielded duplicate sample ids: 'pair/again' (3 times) "
        "(every sample needs its own id)"
    )


def test_a_dataset_yielding_something_else_than_samples_is_an_error(plugins):
    with pytest.raises(PluginError, match="yielded a dict, not a fusebench.Sample"):
        fusebench.load_dataset("t_iso_pairs", yield_junk=True)


def test_a_dataset_calling_sys_exit_is_an_error_not_an_exit(scoped_registries):
    @fusebench.register_dataset("t_iso_exiting", has_reference=False)
    def exiting():
        yield from ()
        sys.exit(4)

    with pytest.raises(PluginError, match=r"t_iso_exiting:default failed .*sys\.exit\(4\)"):
        fusebench.load_dataset("t_iso_exiting")


def test_a_datasets_own_errors_pass_as_they_are(scoped_registries):
    @fusebench.register_dataset("t_iso_own_error", has_reference=False)
    def own_error():
        raise fusebench.InputError("no images in /nowhere")

    with pytest.raises(fusebench.InputError, match="^no images in /nowhere$"):
        fusebench.load_dataset("t_iso_own_error")


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ("fail_at = 1", "failed after 1 sample(s): RuntimeError: sample 1 is unreadable"),
        ('duplicate = "pair/x"', "yielded duplicate sample ids: 'pair/x' (2 times)"),
    ],
)
def test_a_run_of_a_faulty_dataset_is_refused_before_its_run_directory_exists(
    tmp_path, cli, scoped_registries, params, message
):
    suite = tmp_path / "suite.toml"
    suite.write_text(
        f'[suite]\nplugins = ["{PLUGINS}"]\nmetrics = ["psnr"]\n\n'
        f'[[datasets]]\nname = "t_iso_pairs"\nlabel = "bad"\n{params}\n\n'
        '[[algorithms]]\nname = "average"\n'
    )
    run_dir = tmp_path / "run"
    code, out, err = cli("run", suite, "--run-dir", run_dir, "--quiet", "--workers", "1")
    assert_one_line_error(code, err, "dataset bad: dataset plugin t_iso_pairs:default", message)
    assert not run_dir.exists()
    # and the datasets command says the same
    extra = ["--param", params.replace(" ", "").replace('"', "")]
    code, _, err = cli("datasets", "info", "t_iso_pairs", *extra)
    assert_one_line_error(code, err, "dataset plugin t_iso_pairs:default", message)


# --- plugin modules that exit or hang at import --------------------------------------------------


def plugin_file(directory: Path, body: str) -> Path:
    path = directory / "plugin.py"
    path.write_text(f"import fusebench\n\n{body}\n")
    return path


def test_a_plugin_calling_sys_exit_at_import_is_one_error(tmp_path, cli, scoped_registries):
    path = plugin_file(tmp_path, "import sys\nsys.exit(4)")
    with pytest.raises(PluginError) as caught:
        import_plugins((str(path),))
    assert str(caught.value) == f"cannot import plugin {path}: it called sys.exit(4)"
    assert not [m for m in list(sys.modules.values()) if getattr(m, "__file__", "") == str(path)]

    suite = tmp_path / "suite.toml"
    suite.write_text(
        '[suite]\nplugins = ["plugin.py"]\nmetrics = ["psnr"]\n\n'
        '[[datasets]]\nname = "bars"\n\n[[algorithms]]\nname = "average"\n'
    )
    code, _, err = cli("run", suite, "--run-dir", tmp_path / "run", "--quiet")
    assert_one_line_error(code, err, "it called sys.exit(4)", "plugin.py")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("hang", ["import time\ntime.sleep(600)", "while True:\n    pass"])
def test_a_plugin_hanging_at_import_is_stopped_with_one_error(
    tmp_path, cli, monkeypatch, scoped_registries, hang
):
    monkeypatch.setenv(IMPORT_TIMEOUT_VARIABLE, "0.5")
    path = plugin_file(tmp_path, hang)
    previous = signal.getsignal(signal.SIGALRM)
    started = time.monotonic()
    with pytest.raises(PluginError) as caught:
        import_plugins((str(path),))
    assert time.monotonic() - started < 10
    assert str(caught.value) == (
        f"cannot import plugin {path}: still running after 0.5 s (a hang? "
        f"{IMPORT_TIMEOUT_VARIABLE} sets the limit)"
    )
    assert signal.getsignal(signal.SIGALRM) is previous
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)

    suite = tmp_path / "suite.toml"
    suite.write_text('[suite]\nplugins = ["plugin.py"]\n\n[[datasets]]\nname = "bars"\n')
    code, _, err = cli("run", suite, "--run-dir", tmp_path / "run", "--quiet")
    assert_one_line_error(code, err, "still running after 0.5 s")
    assert not (tmp_path / "run").exists()


def test_a_plugin_importing_in_time_is_not_disturbed(tmp_path, monkeypatch, scoped_registries):
    monkeypatch.setenv(IMPORT_TIMEOUT_VARIABLE, "0.5")
    path = plugin_file(
        tmp_path,
        "import time\ntime.sleep(0.1)\n\n"
        '@fusebench.register_algorithm("t_iso_in_time")\n'
        "def in_time(sources):\n    return sources[0]\n",
    )
    import_plugins((str(path),))
    time.sleep(0.7)  # past the limit: no alarm is left to go off
    assert "t_iso_in_time" in fusebench.registry.ALGORITHMS.names()


@pytest.mark.parametrize("setting", ["soon", "0", "-1", "nan", "inf"])
def test_a_bad_import_timeout_setting_is_refused(monkeypatch, setting):
    monkeypatch.setenv(IMPORT_TIMEOUT_VARIABLE, setting)
    with pytest.raises(ParameterError, match=f"{IMPORT_TIMEOUT_VARIABLE} must be a positive"):
        import_plugins(("fusebench.algorithms",))


# --- in a run: a mutating plugin leaves the others' scores unchanged ------------------------------


def chunk_results(suite_table):
    """The scores of every task of a one-sample suite, run in this process as a worker would."""
    suite = parse_suite(suite_table)
    [chunk] = pending_chunks(build_plan(suite), suite, set(), {}, "/nonexistent", workers=1)
    return {
        (result.key, score.key): (score.value, score.status, score.error)
        for result in run_chunk(chunk)
        for score in result.scores
    }


def test_in_a_chunk_a_mutating_algorithm_fails_and_the_next_ones_score_as_without_it(plugins):
    def table(algorithms, metrics=("psnr", "ssim", "qabf", "t_iso_overwrite_sources")):
        return {
            "suite": {"plugins": [str(PLUGINS)], "metrics": list(metrics)},
            "datasets": [{"name": "t_iso_pairs", "count": 1, "size": 32}],
            "algorithms": [{"name": name} for name in algorithms],
        }

    clean = chunk_results(table(["average", "laplacian"], ["psnr", "ssim", "qabf"]))
    mixed = chunk_results(table(["t_iso_overwrite", "average", "laplacian"]))
    assert all(status == "ok" for _, status, _ in clean.values()) and len(clean) == 6
    for key, value in clean.items():
        assert mixed[key] == value  # bit-identical, although a plugin tried to overwrite
    failed = {key: error for key, (_, status, error) in mixed.items() if status == "failed"}
    # the algorithm's 4 scores, and the metric that overwrites a source on the two others
    assert len(failed) == 4 + 2
    assert (
        sum(
            f"t_iso_overwrite: algorithm t_iso_overwrite:default {MUST_NOT}" in e
            for e in failed.values()
        )
        == 4
    )
    assert (
        sum(f"metric t_iso_overwrite_sources:default {MUST_NOT}" in e for e in failed.values()) == 2
    )


def test_in_a_chunk_metrics_overwriting_the_image_or_a_feature_leave_the_others_intact(plugins):
    def table(metrics):
        return {
            "suite": {"plugins": [str(PLUGINS)], "metrics": metrics},
            "datasets": [{"name": "t_iso_pairs", "count": 1, "size": 24}],
            "algorithms": [{"name": "average"}, {"name": "t_iso_complex"}],
        }

    clean = chunk_results(table(["qabf", "psnr"]))
    mixed = chunk_results(
        table(["t_iso_overwrite_feature", "t_iso_overwrite_fused", "qabf", "psnr"])
    )
    for key, value in clean.items():
        assert mixed[key] == value
    errors = sorted({error for _, status, error in mixed.values() if status == "failed"})
    assert [e for e in errors if "t_iso_complex" in e.partition(":")[0]] == [
        "t_iso_complex: algorithm t_iso_complex:default returned complex values"
    ]
    assert any(
        e.startswith("t_iso_overwrite_feature:default of average: metric ") and MUST_NOT in e
        for e in errors
    )
    assert any(e.startswith("t_iso_overwrite_fused:default of average: ") for e in errors)


@pytest.mark.slow
@pytest.mark.parametrize("scheduler", ["local", "dask-local"])
def test_a_run_with_a_mutating_plugin_keeps_the_others_scores(
    tmp_path, scoped_registries, scheduler
):
    if scheduler != "local":
        pytest.importorskip("distributed")

    def suite(name, algorithms, metrics):
        path = tmp_path / f"{name}.toml"
        path.write_text(
            f'[suite]\nplugins = ["{PLUGINS}"]\nmetrics = {metrics}\n\n'
            '[[datasets]]\nname = "multifocus"\nsize = 48\nimages = ["camera", "coins"]\n'
            '\n[[datasets]]\nname = "t_iso_pairs"\ncount = 2\nsize = 32\n'
            + "".join(f'\n[[algorithms]]\nname = "{a}"\n' for a in algorithms)
        )
        summary = run_suite(
            load_suite(path, run_dir=tmp_path / name),
            workers=2,
            scheduler=scheduler,
            progress=False,
        )
        return summary.results

    metrics = '["psnr", "ssim", "qabf"]'
    clean = suite("clean", ["average", "laplacian"], metrics)
    mixed = suite(
        "mixed",
        ["t_iso_overwrite", "average", "laplacian"],
        '["t_iso_overwrite_fused", "t_iso_overwrite_feature", "psnr", "ssim", "qabf"]',
    )
    assert (clean["status"] == "ok").all()
    kept = mixed[mixed["algorithm"] != "t_iso_overwrite"]
    kept = kept[kept["metric"].isin(["psnr", "ssim", "qabf"])]
    pd.testing.assert_frame_equal(
        kept[COMPARED].reset_index(drop=True),
        clean[COMPARED].reset_index(drop=True),
        check_exact=True,
    )
    mutated = mixed[mixed["algorithm"] == "t_iso_overwrite"]
    assert len(mutated) and (mutated["status"] == "failed").all()
    assert mutated["error"].str.contains(MUST_NOT, regex=False).all()
    overwriting = mixed[mixed["metric"].str.startswith("t_iso_overwrite")]
    assert (overwriting["status"] == "failed").all()


@pytest.mark.slow
def test_the_cli_records_a_mutating_algorithm_as_failed(tmp_path):
    suite = tmp_path / "suite.toml"
    suite.write_text(
        f'[suite]\nplugins = ["{PLUGINS}"]\nmetrics = ["psnr"]\n\n'
        '[[datasets]]\nname = "multifocus"\nsize = 48\nimages = ["camera"]\n\n'
        '[[algorithms]]\nname = "t_iso_overwrite"\n\n[[algorithms]]\nname = "average"\n'
    )
    done = subprocess.run(
        [sys.executable, "-m", "fusebench", "run", str(suite), "-o", str(tmp_path / "run"), "-q"],
        cwd=PROJECT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1, done.stderr
    assert (
        "t_iso_overwrite psnr:default: t_iso_overwrite: algorithm t_iso_overwrite:default "
        f"{MUST_NOT}: ValueError: assignment destination is read-only" in done.stderr
    )
    results = pd.read_csv(tmp_path / "run" / "results.csv")
    assert list(results["status"]) == ["failed", "ok"]


@pytest.mark.slow
def test_the_builtin_plugins_do_not_write_into_their_inputs():
    """Every built-in algorithm and metric runs on read-only inputs (a write would fail it)."""
    sources = pair(size=64)
    fused = (sources[0] + sources[1]) / 2
    mask = np.zeros(fused.shape, bool)
    mask[16:32, 16:32] = True
    given = {"sources": sources, "reference": np.maximum(*sources), "target_mask": mask}
    before = {name: np.copy(value) for name, value in [("fused", fused), *given.items()]}
    failures, ran, tried = [], 0, 0
    for registry, call in [
        (fusebench.registry.ALGORITHMS, lambda key: fusebench.fuse(sources, key)),
        (fusebench.registry.METRICS, lambda key: fusebench.score(key, fused, **given)),
    ]:
        for plugin in registry:
            if not plugin.func.__module__.startswith("fusebench."):
                continue  # another test's plugin
            tried += 1
            try:
                call(plugin.key)
                ran += 1
            except PluginError as exc:
                failures.append(str(exc))
            except Exception:  # noqa: BLE001 - e.g. too small for its levels: not checked here
                pass
    assert not failures
    assert ran > 0.9 * tried  # most of them ran to the end on these images
    for name, value in [("fused", fused), *given.items()]:
        np.testing.assert_array_equal(value, before[name], err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("body", "warning"),
    [
        ("import sys\nsys.exit(3)", "it called sys.exit(3)"),
        ("import time\ntime.sleep(600)", "importing it: still running after 1 s"),
    ],
)
def test_an_entry_point_exiting_or_hanging_at_import_warns_and_the_rest_works(
    tmp_path, body, warning
):
    (tmp_path / "isolation_entry_xyz.py").write_text(body + "\n")
    dist = tmp_path / "isolation_entry-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: isolation-entry\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[fusebench.algorithms]\nbad = isolation_entry_xyz\n")
    done = subprocess.run(
        [
            sys.executable,
            "-W",
            "always",
            "-c",
            "import fusebench; print(len(fusebench.list_algorithms()))",
        ],
        env={
            **os.environ,
            "PYTHONPATH": f"{tmp_path}{os.pathsep}{PROJECT}",
            IMPORT_TIMEOUT_VARIABLE: "1",
        },
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert f"cannot load algorithm plugin 'bad' (isolation_entry_xyz): {warning}" in done.stderr
    assert int(done.stdout) >= 10
