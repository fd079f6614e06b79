"""Third-party plugins: the example package under examples/ installed and found by entry points."""

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "fusebench-example-plugin"


@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory):
    """An environment in which the example plugin package is installed (into a private folder)."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(EXAMPLE),
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    return {**os.environ, "PYTHONPATH": str(target)}


def run_python(code, env):
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_plugins_are_discovered_and_run(plugin_env):
    out = run_python(
        """
        import json, numpy as np, fusebench
        sample = fusebench.load_dataset("squares", count=1, size=32)[0]
        fused = fusebench.fuse(sample.sources, "local_variance", window=3)
        print(json.dumps({
            "algorithms": [a["name"] for a in fusebench.list_algorithms()],
            "ssim": fusebench.score("ssim", fused, reference=sample.reference),
            "sf_fused": fusebench.score("spatial_frequency", fused, sources=sample.sources),
            "sf_blurred": fusebench.score(
                "spatial_frequency", sample.sources[0], sources=sample.sources
            ),
        }))
    """,
        plugin_env,
    )
    result = json.loads(out)
    assert "local_variance" in result["algorithms"] and "laplacian" in result["algorithms"]
    # selecting the sharper source per pixel recovers the sharp squares better than either source
    assert result["ssim"] > 0.9
    assert result["sf_fused"] > result["sf_blurred"]


def test_plugin_parameters_are_validated(plugin_env):
    out = run_python(
        """
        import numpy as np, fusebench
        try:
            fusebench.fuse([np.zeros((8, 8))] * 2, "local_variance", size=3)
        except fusebench.UnknownNameError as exc:
            print(exc)
    """,
        plugin_env,
    )
    assert "unknown parameter(s) size; valid: window" in out


def test_plugins_appear_in_the_cli_listing(plugin_env):
    done = subprocess.run(
        [sys.executable, "-m", "fusebench", "list", "metrics"],
        env=plugin_env,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "spatial_frequency" in done.stdout


def test_a_broken_plugin_warns_and_the_rest_still_works(tmp_path):
    dist = tmp_path / "broken_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[fusebench.algorithms]\nbroken = no_such_module_xyz:thing\n"
    )
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    done = subprocess.run(
        [
            sys.executable,
            "-W",
            "always",
            "-c",
            "import fusebench; print(len(fusebench.list_algorithms()))",
        ],
        env=env,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "cannot load algorithm plugin 'broken'" in done.stderr
    assert int(done.stdout) >= 10


def test_a_suite_can_name_plugins(plugin_env, tmp_path):
    suite = tmp_path / "plugins.toml"
    suite.write_text(
        textwrap.dedent(f"""
        [suite]
        name = "plugins"
        run_dir = "{(tmp_path / "run").as_posix()}"
        metrics = ["ssim", "spatial_frequency"]

        [[datasets]]
        name = "squares"
        count = 2
        size = 48

        [[algorithms]]
        name = "local_variance"

        [[algorithms]]
        name = "average"
    """)
    )
    done = subprocess.run(
        [sys.executable, "-m", "fusebench", "run", str(suite), "--quiet"],
        env=plugin_env,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    import pandas as pd

    results = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(results) == 2 * 2 * 2
    means = results.groupby(["metric", "algorithm"])["value"].mean()
    assert means["ssim", "local_variance"] > means["ssim", "average"]
    assert "local_variance" in done.stdout and "spatial_frequency" in done.stdout


def test_a_new_version_of_an_installed_plugin_is_recomputed(plugin_env, tmp_path):
    # a copy of the installed plugin, whose version is bumped as an upgrade would
    site = tmp_path / "site"
    shutil.copytree(plugin_env["PYTHONPATH"], site)
    env = {**plugin_env, "PYTHONPATH": str(site)}
    suite = tmp_path / "suite.toml"
    suite.write_text(
        textwrap.dedent(f"""
        [suite]
        run_dir = "{(tmp_path / "run").as_posix()}"
        metrics = ["ssim"]
        [[datasets]]
        name = "multifocus"
        size = 48
        [[algorithms]]
        name = "local_variance"
        [[algorithms]]
        name = "average"
    """)
    )

    def fusebench(*argv):
        done = subprocess.run(
            [sys.executable, "-m", "fusebench", *map(str, argv)],
            env=env,
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, done.stderr
        return done.stdout

    def computed():
        out = fusebench("run", suite, "-q", "-j", 1)
        return re.search(r"(\d+) task\(s\) computed, (\d+) already", out).groups()

    samples = int(computed()[0]) // 2
    assert computed() == ("0", str(2 * samples))
    metadata = next(site.glob("fusebench_example_plugin-*.dist-info")) / "METADATA"
    metadata.write_text(metadata.read_text().replace("Version: 0.1.0", "Version: 0.2.0"))
    # the plugin's configuration only: the average is fusebench's own
    assert computed() == (str(samples), str(samples))
    info = fusebench("info", tmp_path / "run")
    for version in ("0.1.0", "0.2.0"):
        assert f"algorithm local_variance:default: fusebench-example-plugin=={version}" in info
