"""Results are keyed by their plugins' identity: an edited plugin is recomputed, built-in keys stay.

``data/builtin_keys.json`` holds the keys of two built-in suites as fusebench computed them
before plugin identities entered the keys (commit 527e4c0: ``build_plan`` of
``data/layout_suite.toml`` and ``data/builtin_keys_suite.toml``, one row per planned score:
dataset, sample, column, metric label, fusion key, score key).
"""

import hashlib
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import fusebench
from fusebench import registry
from fusebench.bench import identity, load_suite, plan, run_suite
from fusebench.bench.identity import Identities
from fusebench.plugin_imports import import_plugins
from fusebench.registry import ALGORITHMS, METRICS, Plugin

DATA = Path(__file__).parent / "data"

ALGORITHM = """
import fusebench


@fusebench.register_algorithm("t_identity_gain")
def gain(sources, log=""):
    \"\"\"The first source times a gain; appends a line to ``log`` per call.\"\"\"
    if log:
        with open(log, "a") as handle:
            handle.write("fused\\n")
    return {gain} * sources[0]
"""

METRIC = """
import numpy as np

import fusebench


@fusebench.register_metric("t_identity_level", direction="higher", kind="fused")
def level(fused):
    \"\"\"The fused image's mean, scaled.\"\"\"
    return {scale} * float(np.mean(fused))
"""

SUITE = """
[suite]
name = "identity"
plugins = ["algorithm.py", "metric.py"]
metrics = ["rmse", "t_identity_level"]

[[datasets]]
name = "bars"
size = 16

[[algorithms]]
name = "t_identity_gain"
label = "gain"
log = "{log}"

[[algorithms]]
name = "average"
"""


@pytest.fixture
def suite(tmp_path, scoped_registries):
    """A suite of a plugin algorithm and metric (files beside it) and built-in ones."""
    (tmp_path / "algorithm.py").write_text(ALGORITHM.format(gain=0.5))
    (tmp_path / "metric.py").write_text(METRIC.format(scale=1.0))
    path = tmp_path / "suite.toml"
    path.write_text(SUITE.format(log=(tmp_path / "fusions.log").as_posix()))
    return path


def run(cli, suite, *options):
    """``fusebench run`` into the suite's run directory: (computed, reused) tasks, results."""
    run_dir = suite.parent / "run"
    code, out, err = cli("run", suite, "--run-dir", run_dir, "-j", 1, "-q", *options)
    assert code == 0, err
    computed, reused = map(int, re.search(r"(\d+) task\(s\) computed, (\d+) already", out).groups())
    results = fusebench.bench.load_results(run_dir)
    values = {(r.algorithm, r.metric): r.value for r in results.itertuples()}
    return (computed, reused), values


def fusions(suite):
    log = suite.parent / "fusions.log"
    return len(log.read_text().splitlines()) if log.exists() else 0


def test_an_edited_plugin_file_is_recomputed_and_the_rest_reused(cli, suite):
    counts, before = run(cli, suite)
    assert counts == (2, 0)
    assert run(cli, suite)[0] == (0, 2)

    (suite.parent / "algorithm.py").write_text(ALGORITHM.format(gain=0.25))
    counts, after = run(cli, suite)
    assert counts == (1, 1)  # the edited algorithm's task; the average's is in the store
    assert after["gain", "t_identity_level"] == pytest.approx(
        before["gain", "t_identity_level"] / 2, rel=0.02
    )
    assert after["average", "rmse"] == before["average", "rmse"]

    (suite.parent / "metric.py").write_text(METRIC.format(scale=3.0))
    fused = fusions(suite)
    counts, last = run(cli, suite)
    assert counts == (2, 0)  # every task has a score of the edited metric to compute
    assert fusions(suite) == fused  # of the kept images: nothing is fused again
    assert last["average", "t_identity_level"] == 3 * after["average", "t_identity_level"]
    assert last["average", "rmse"] == before["average", "rmse"]
    assert last["gain", "rmse"] == after["gain", "rmse"]


def test_a_new_version_of_an_installed_plugin_is_recomputed(cli, suite, monkeypatch):
    def installed(version):
        def versioned(self, plugin, file):
            return f"t-identity-lab=={version}" if plugin.name == "t_identity_gain" else None

        monkeypatch.setattr(Identities, "_versioned", versioned)

    installed("1.0")
    assert run(cli, suite)[0] == (2, 0)
    assert run(cli, suite)[0] == (0, 2)
    installed("1.1")
    assert run(cli, suite)[0] == (1, 1)
    code, out, _ = cli("info", suite.parent / "run")
    assert code == 0
    assert "algorithm t_identity_gain:default: t-identity-lab==1.0" in out
    assert "algorithm t_identity_gain:default: t-identity-lab==1.1" in out


def test_info_suite_json_and_reports_name_each_plugin_s_identity(cli, suite):
    run(cli, suite)
    run_dir = suite.parent / "run"
    digest = hashlib.sha256((suite.parent / "algorithm.py").read_bytes()).hexdigest()
    line = f"algorithm t_identity_gain:default: sha256:{digest} ({suite.parent / 'algorithm.py'})"
    code, out, _ = cli("info", run_dir)
    assert code == 0 and line in out, out
    assert "metric t_identity_level:default: sha256:" in out
    assert "average" not in out.split("plugins that are not")[1]  # built-ins are fusebench's

    manifest = json.loads((run_dir / "suite.json").read_text())
    identities = {c["label"]: c["identity"] for c in manifest["algorithms"]}
    assert identities == {
        "gain": f"sha256:{digest}",
        "average": f"fusebench=={fusebench.__version__}",
    }
    code, out, _ = cli("report", run_dir, "--no-figures")
    assert code == 0 and f"plugin {line}".replace("_", "\\_") in out


def test_recompute_everything_or_the_labelled_configurations(cli, suite):
    run(cli, suite)
    assert fusions(suite) == 1
    assert run(cli, suite, "--recompute")[0] == (2, 0)
    assert fusions(suite) == 2  # fused again, not read back
    assert run(cli, suite, "--recompute", "gain")[0] == (1, 1)
    assert fusions(suite) == 3
    assert run(cli, suite, "--recompute", "rmse")[0] == (2, 0)
    assert fusions(suite) == 3  # a metric's scores, of the kept images
    code, out, _ = cli("info", suite.parent / "run")
    assert "recomputed (--recompute): everything" in out
    assert "recomputed (--recompute): gain" in out


def test_an_unknown_recompute_label_is_a_one_line_error(cli, suite):
    code, out, err = cli(
        "run", suite, "--run-dir", suite.parent / "run", "-q", "--recompute", "avrage"
    )
    assert code == 2 and out == ""
    assert err.strip().count("\n") == 0
    assert "unknown label(s) 'avrage'; did you mean 'average'?" in err
    assert not (suite.parent / "run" / "results.csv").exists()
    code, _, err = cli("run", "--recompute", "average", suite)
    assert code == 2 and "put the suite file before it" in err


def test_run_suite_takes_recompute_labels(suite):
    loaded = load_suite(suite, run_dir=suite.parent / "run")
    assert run_suite(loaded, workers=1, progress=False).tasks_computed == 2
    assert run_suite(loaded, workers=1, progress=False, recompute="average").tasks_computed == 1
    made = plan.build_plan(loaded)
    assert (
        plan.recomputed(made, loaded, []) == plan.recomputed(made, loaded, False) == (set(), set())
    )
    scores, fusions = plan.recomputed(made, loaded, plan.recompute_option(iter(["rmse"])))
    assert len(scores) == 2 and fusions == set()  # a metric's scores, of the kept images
    assert plan.recompute_option("rmse") == ["rmse"]
    for wrong in ([1], None):
        with pytest.raises(fusebench.FuseBenchError, match="recompute must be"):
            run_suite(loaded, workers=1, progress=False, recompute=wrong)


DATASET = """
import numpy as np

import fusebench


@fusebench.register_dataset("t_identity_pairs", has_reference=True)
def pairs(size=8):
    \"\"\"One pair of ramps.{note}\"\"\"
    ramp = np.tile(np.arange(size, dtype=float), (size, 1))
    yield fusebench.Sample("ramp", [ramp, ramp.T], np.maximum(ramp, ramp.T), data_range=255.0)
"""


def test_a_dataset_plugin_s_identity_is_in_the_keys_of_its_samples(tmp_path, scoped_registries):
    path = tmp_path / "dataset.py"
    path.write_text(DATASET.format(note=""))
    suite = tmp_path / "suite.toml"
    suite.write_text(
        f'[suite]\nplugins = ["{path.as_posix()}"]\nmetrics = ["rmse"]\n'
        '[[datasets]]\nname = "t_identity_pairs"\n[[algorithms]]\nname = "average"\n'
    )
    before = plan.build_plan(load_suite(suite))
    path.write_text(DATASET.format(note=" Edited."))  # the same samples, other code
    after = plan.build_plan(load_suite(suite))
    assert before.samples[0].digest == after.samples[0].digest  # the content the workers check
    assert before.rows[0].fusion_key != after.rows[0].fusion_key
    assert before.rows[0].score_key != after.rows[0].score_key
    assert [r["plugin"] for r in after.plugins] == ["t_identity_pairs:default"]


@pytest.mark.parametrize("name", ["layout_suite.toml", "builtin_keys_suite.toml"])
def test_built_in_results_keep_the_keys_they_had(name, monkeypatch):
    recorded = json.loads((DATA / "builtin_keys.json").read_text())
    # the keys hold the fusebench version: compute them as that version did
    monkeypatch.setattr(plan, "__version__", recorded["fusebench"])
    made = plan.build_plan(load_suite(DATA / name))
    rows = [
        [r.dataset, r.sample, r.algorithm, r.metric_label, r.fusion_key, r.score_key]
        for r in made.rows
    ]
    assert rows == recorded["suites"][name]
    assert made.plugins == []


# --- identities ----------------------------------------------------------------------------------


def identity_of(func, kind="algorithm"):
    return Identities().of(Plugin(kind, "t_identity_probe", "default", func, {}))


def test_a_built_in_plugin_is_named_by_fusebench_s_version():
    plugin = ALGORITHMS.get("laplacian")
    assert Identities().of(plugin) == f"fusebench=={fusebench.__version__}"
    assert Identities().key_parts(plugin) == ()
    assert Identities().key_parts(METRICS.get("ssim")) == ()


def test_a_plugin_file_is_named_by_the_sha256_of_what_was_imported(
    tmp_path, scoped_registries, monkeypatch
):
    # a .pyc written at the first import would hold for an edit of the same size in the same
    # second: the bytes hashed are the bytes executed
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    path = tmp_path / "algorithm.py"
    path.write_text(ALGORITHM.format(gain=2))
    import_plugins((str(path),))
    plugin = ALGORITHMS.get("t_identity_gain")
    first = Identities().of(plugin)
    assert first == "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()  # as sha256sum
    assert Identities().key_parts(plugin) == (first,)

    path.write_text(ALGORITHM.format(gain=3))
    assert Identities().of(plugin) == first  # the code this process runs
    import_plugins((str(path),))  # as the next suite naming it does: imported again
    edited = ALGORITHMS.get("t_identity_gain")
    assert edited.func is not plugin.func and edited.func([np.ones((2, 2))])[0, 0] == 3
    assert Identities().of(edited) == "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()
    import_plugins((str(path),))  # unchanged: not imported again
    assert ALGORITHMS.get("t_identity_gain").func is edited.func


def test_a_scoped_block_gives_back_the_module_of_the_plugins_it_restores(
    tmp_path, scoped_registries
):
    path = tmp_path / "algorithm.py"
    path.write_text(ALGORITHM.format(gain=2))
    import_plugins((str(path),))
    first = ALGORITHMS.get("t_identity_gain")
    with ALGORITHMS.scoped(), METRICS.scoped(), registry.DATASETS.scoped():
        path.write_text(ALGORITHM.format(gain=3))
        import_plugins((str(path),))
        assert ALGORITHMS.get("t_identity_gain").func is not first.func
    assert ALGORITHMS.get("t_identity_gain").func is first.func
    assert sys.modules[first.func.__module__].gain is first.func  # and it is named by gain=2
    assert Identities().of(first) != "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()
    import_plugins((str(path),))
    assert ALGORITHMS.get("t_identity_gain").func([np.ones((1, 1))])[0, 0] == 3


@pytest.fixture
def site(tmp_path, monkeypatch):
    """A folder on sys.path for modules and fake distributions; forgotten afterwards."""
    folder = tmp_path / "site"
    folder.mkdir()
    monkeypatch.syspath_prepend(str(folder))
    # what packages_distributions() would find there, without scanning every distribution again
    monkeypatch.setattr(registry, "_distributions", lambda: {"t_identity_mod": ["t-identity-lab"]})
    before = set(sys.modules)
    yield folder
    for name in set(sys.modules) - before:
        if name.startswith("t_identity_"):
            del sys.modules[name]


def install(site, name, version, record):
    """A distribution ``name`` whose RECORD lists ``record`` (paths relative to ``site``)."""
    info = site / f"{name.replace('-', '_')}-0.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    (info / "RECORD").write_text("".join(f"{path},,\n" for path in record))
    (info / "top_level.txt").write_text("t_identity_mod\n")


def module_function(site, source="def fuse(sources):\n    return sources[0]\n"):
    import importlib

    (site / "t_identity_mod.py").write_text(source)
    sys.modules.pop("t_identity_mod", None)
    return importlib.import_module("t_identity_mod").fuse


def test_an_installed_distribution_is_named_by_its_version(site):
    func = module_function(site)
    install(site, "t-identity-lab", "1.0", ["t_identity_mod.py"])
    assert identity_of(func) == "t-identity-lab==1.0"
    install(site, "t-identity-lab", "1.1", ["t_identity_mod.py"])
    assert identity_of(func) == "t-identity-lab==1.1"


def test_an_editable_or_shadowed_distribution_is_named_by_its_source(site):
    # an editable install's RECORD lists its .pth file, not the source it points to; a checkout
    # on PYTHONPATH shadows the installed files: either way the version says nothing of the code
    func = module_function(site)
    install(site, "t-identity-lab", "1.0", ["__editable__.t_identity_lab-1.0.pth"])
    source = (site / "t_identity_mod.py").read_bytes()
    assert identity_of(func) == "sha256:" + hashlib.sha256(source).hexdigest()


def test_a_module_of_a_package_is_named_by_the_package_s_sources(site):
    import importlib

    package = site / "t_identity_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "helpers.py").write_text("GAIN = 2\n")
    (package / "plugins.py").write_text(
        "from .helpers import GAIN\n\ndef fuse(sources):\n    return GAIN * sources[0]\n"
    )
    func = importlib.import_module("t_identity_pkg.plugins").fuse
    first = identity_of(func)
    assert first.startswith("sha256:") and identity_of(func) == first
    (package / "helpers.py").write_text("GAIN = 3\n")  # a module the plugin imports
    # this process still runs the old code: naming it by the new source would be a lie
    with pytest.raises(fusebench.FuseBenchError, match="changed since this process imported it"):
        identity_of(func)
    for name in ("t_identity_pkg", "t_identity_pkg.plugins", "t_identity_pkg.helpers"):
        del sys.modules[name]
    importlib.invalidate_caches()
    edited = importlib.import_module("t_identity_pkg.plugins").fuse
    assert identity_of(edited) not in (first, None)


def test_a_function_without_a_file_is_named_by_its_source():
    namespace = {"__name__": "t_identity_nowhere"}
    exec("def fuse(sources):\n    return sources[0]\n", namespace)
    first = identity_of(namespace["fuse"])
    assert first.startswith("sha256:")
    assert (
        identity.Identities().of(
            Plugin("algorithm", "t_identity_probe", "default", namespace["fuse"], {})
        )
        == first
    )
