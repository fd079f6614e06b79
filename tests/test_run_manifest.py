"""A run directory describes itself: suite.json records every configuration's plugin as it was,
and reports read that, so they do not change with the code or need the run's plugins."""

import hashlib
import json
import subprocess
import sys
import textwrap

import pytest

import fusebench

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

PLUGIN = """
import fusebench


@fusebench.register_metric("t_manifest_gap", direction="{direction}", kind="blind",
                           range=(0.0, float("inf")), citation="A. Author, {citation}",
                           summary="mean absolute gap to the first source")
def gap(fused, sources):
    return float(abs(fused - sources[0]).mean())
"""

SUITE = """
[suite]
name = "manifest"
plugins = ["{plugin}"]
metrics = ["t_manifest_gap", "en", {{name = "qsf", label = "rSFe"}}]

[[datasets]]
name = "bars"
size = 32

[[algorithms]]
name = "average"

[[algorithms]]
name = "laplacian"
levels = 2
"""


def report_elsewhere(run_dir, output_format):
    """The report rendered by a fresh process, which has imported no plugin of the run."""
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "fusebench",
            "report",
            str(run_dir),
            "-f",
            output_format,
            "--no-figures",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.fixture(scope="module")
def made_run(tmp_path_factory):
    """A finished run of a suite with a plugin file (registered once per test process)."""
    from fusebench import cli as command_line

    folder = tmp_path_factory.mktemp("manifest")
    plugin = folder / "plugin.py"
    plugin.write_text(PLUGIN.format(direction="lower", citation="2001"))
    (folder / "suite.toml").write_text(SUITE.format(plugin=plugin))
    assert (
        command_line.main(
            ["run", str(folder / "suite.toml"), "--run-dir", str(folder / "run"), "-q"]
        )
        == 0
    )
    return folder / "run", plugin


def test_suite_json_records_each_plugin_as_it_was(made_run):
    run_dir, plugin = made_run
    manifest = json.loads((run_dir / "suite.json").read_text())
    metrics = {record["label"]: record for record in manifest["metrics"]}
    assert metrics["t_manifest_gap"] == {
        "label": "t_manifest_gap",
        "name": "t_manifest_gap",
        "variant": "default",
        "params": {},
        "direction": "lower",
        "kind": "blind",
        "inputs": ["fused", "sources"],
        "range": [0.0, "inf"],
        "citation": "A. Author, 2001",
        "colour": False,
        "summary": "mean absolute gap to the first source",
        "module": metrics["t_manifest_gap"]["module"],
        "distribution": None,
        "version": None,
        "identity": "sha256:" + hashlib.sha256(plugin.read_bytes()).hexdigest(),
    }
    assert metrics["rSFe"]["name"] == "qsf" and metrics["rSFe"]["direction"] == "zero"
    assert metrics["en"]["distribution"] == "fusebench"
    assert metrics["en"]["version"] == fusebench.__version__
    assert metrics["en"]["identity"] == f"fusebench=={fusebench.__version__}"
    laplacian = manifest["algorithms"][1]
    assert (laplacian["label"], laplacian["params"]) == ("laplacian(levels=2)", {"levels": 2})
    assert laplacian["module"] == "fusebench.algorithms.pyramids"
    assert manifest["datasets"][0]["distribution"] == "fusebench"


def test_a_run_reports_the_same_after_its_plugin_changes_or_is_gone(made_run, cli):
    run_dir, plugin = made_run
    before = {
        form: cli("report", run_dir, "-f", form, "--no-figures")[1] for form in ("md", "json")
    }
    # the gap is "lower is better" in the run: the average's smaller gap is marked best
    assert "| t\\_manifest\\_gap | lower | **" in before["md"]

    # the plugin's code changes direction: the run was made with "lower", and reports say so
    plugin.write_text(PLUGIN.format(direction="higher", citation="2024"))
    assert report_elsewhere(run_dir, "md") == before["md"]
    # and the plugin is gone from this machine
    plugin.unlink()
    for form in ("md", "json"):
        assert report_elsewhere(run_dir, form) == before[form]


def test_a_run_recorded_before_suite_json_described_its_metrics_is_reported_from_the_registry(
    tmp_path, cli
):
    (tmp_path / "suite.toml").write_text(
        textwrap.dedent("""
        [suite]
        metrics = ["en", "qsf"]
        [[datasets]]
        name = "bars"
        size = 32
        [[algorithms]]
        name = "average"
    """)
    )
    run_dir = tmp_path / "run"
    assert cli("run", tmp_path / "suite.toml", "--run-dir", run_dir, "-q")[0] == 0
    manifest = json.loads((run_dir / "suite.json").read_text())
    for record in manifest["metrics"]:  # as suite.json was written before
        for key in ("direction", "kind", "inputs", "range", "citation", "colour", "summary"):
            del record[key]
    (run_dir / "suite.json").write_text(json.dumps(manifest))
    code, out, _ = cli("report", run_dir, "--no-figures")
    assert code == 0 and "| qsf | zero |" in out and "| en | higher |" in out, out
