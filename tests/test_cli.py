"""The fusebench command, in-process through main() and as the installed console script."""

import argparse
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tifffile

import fusebench
from fusebench import cli
from fusebench.cli.common import number, write_output
from fusebench.errors import ParameterError
from fusebench.images import output_image, read_image, write_image

CONSOLE_SCRIPT = Path(sys.executable).with_name("fusebench")

TINY_SUITE = """
[suite]
name = "tiny"
metrics = ["rmse", "ssim"]

[[datasets]]
name = "bars"
size = 32

[[algorithms]]
name = "average"

[[algorithms]]
name = "laplacian"
levels = 2
"""


def run_main(capsys, *argv):
    """(exit code, stdout, stderr) of main(argv)."""
    code = cli.main([str(arg) for arg in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_console_script(*argv, cwd=None):
    """(exit code, stdout, stderr) of the installed ``fusebench`` command."""
    if not CONSOLE_SCRIPT.is_file():
        pytest.skip(f"console script not installed at {CONSOLE_SCRIPT}")
    done = subprocess.run(
        [str(CONSOLE_SCRIPT), *map(str, argv)], capture_output=True, text=True, cwd=cwd, timeout=120
    )
    return done.returncode, done.stdout, done.stderr


@pytest.fixture(params=["main", "console script"])
def fusebench_command(request, capsys):
    """Runs a command line either through main() or through the console script."""
    if request.param == "main":
        return lambda *argv, cwd=None: run_main(capsys, *argv)
    return run_console_script


@pytest.fixture
def images(tmp_path):
    """Two 8-bit grey sources, a reference and a few broken files, written to tmp_path."""
    rng = np.random.default_rng(3)
    a, b = rng.integers(0, 256, (2, 24, 20)).astype(float)
    paths = {
        "a": write_image(tmp_path / "a.png", a),
        "b": write_image(tmp_path / "b.png", b),
        "reference": write_image(tmp_path / "reference.png", np.maximum(a, b)),
        "narrow": write_image(tmp_path / "narrow.png", a[:, :-2]),
        "deep": write_image(tmp_path / "deep.png", b * 257, 65535),
    }
    nan_image = np.full((24, 20), 0.5, dtype=np.float32)
    nan_image[3, 4] = np.nan
    tifffile.imwrite(tmp_path / "nan.tif", nan_image)
    truncated = paths["b"].read_bytes()
    (tmp_path / "truncated.png").write_bytes(truncated[: len(truncated) // 2])
    return {**paths, "nan": tmp_path / "nan.tif", "truncated": tmp_path / "truncated.png"}


def assert_one_error_line(code, err, *fragments):
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("fusebench: error: "), err
    for fragment in fragments:
        assert fragment in lines[0]


# --- list ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_list_shows_variants_parameters_and_metric_metadata(fusebench_command):
    code, out, err = fusebench_command("list")
    assert code == 0 and err == ""
    for heading in ("algorithms (", "metrics (", "datasets ("):
        assert heading in out
    assert "rolp:toet" in out and "rolp:rockinger (default)" in out
    assert "levels=4" in out and "rule=max-abs {max-abs|salience-match|consistency}" in out
    assert "lower is better; reference; range [0, inf]" in out  # rmse
    rmse_line = next(line for line in out.splitlines() if line.strip().startswith("rmse "))
    assert "mean" in rmse_line.lower()  # the one-line description follows the name


def test_list_of_one_kind(capsys):
    code, out, _ = run_main(capsys, "list", "datasets")
    assert code == 0 and out.startswith("datasets (") and "algorithms (" not in out
    assert "size=128" in out  # bars' default


# --- fuse and score --------------------------------------------------------------------------


@pytest.mark.slow
def test_fuse_writes_the_clipped_fused_image(fusebench_command, images, tmp_path):
    out_path = tmp_path / "out" / "fused.png"
    code, out, err = fusebench_command(
        "fuse",
        images["a"],
        images["b"],
        "-a",
        "laplacian",
        "--param",
        "levels=2",
        "-p",
        "rule=consistency",
        "-o",
        out_path,
    )
    assert code == 0 and err == "", err
    assert str(out_path) in out
    written, data_range = read_image(out_path)
    sources = [read_image(images[key])[0] for key in "ab"]
    expected = fusebench.fuse(sources, "laplacian", levels=2, rule="consistency")
    assert data_range == 255
    np.testing.assert_array_equal(written, output_image(expected, 255))


@pytest.mark.slow
def test_score_prints_the_value(fusebench_command, images):
    fused = images["a"]
    code, out, err = fusebench_command(
        "score", "ssim", "--fused", fused, "--reference", images["reference"]
    )
    assert code == 0 and err == "", err
    image, reference = read_image(fused)[0], read_image(images["reference"])[0]
    assert float(out) == fusebench.score("ssim", image, reference=reference, data_range=255)


@fusebench.register_metric("t_cli_spread", direction="higher", kind="blind")
def spread(fused, sources, power=1.0):
    """Fused standard deviation over the sources' largest (test plugin, in-process only)."""
    return (np.std(fused) / max(np.std(s) for s in sources)) ** power


def test_score_of_a_blind_metric_with_parameters(capsys, images):
    code, out, _ = run_main(
        capsys,
        "score",
        "t_cli_spread",
        "--fused",
        images["a"],
        "--sources",
        images["a"],
        images["b"],
        "--param",
        "power=2",
    )
    a, b = (read_image(images[key])[0] for key in "ab")
    assert code == 0 and float(out) == pytest.approx(spread(a, [a, b], power=2.0))


@pytest.mark.parametrize(
    "case, argv, fragments",
    [
        (
            "different shapes",
            ["fuse", "{a}", "{narrow}", "-a", "average"],
            ["differ in size", "narrow.png: 24×18"],
        ),
        ("NaN in a float TIFF", ["fuse", "{a}", "{nan}", "-a", "average"], ["nan.tif", "NaN"]),
        (
            "truncated PNG",
            ["fuse", "{a}", "{truncated}", "-a", "average"],
            ["truncated.png", "cannot read"],
        ),
        (
            "unknown algorithm",
            ["fuse", "{a}", "{b}", "-a", "lapalcian"],
            ["unknown algorithm 'lapalcian'; did you mean laplacian? valid:"],
        ),
        (
            "unknown parameter",
            ["fuse", "{a}", "{b}", "-a", "laplacian", "--param", "levls=2"],
            ["unknown parameter(s) levls; valid: base_rule, levels, rule"],
        ),
        (
            "bad parameter value",
            ["fuse", "{a}", "{b}", "-a", "laplacian", "--param", "levels=two"],
            ["levels='two' is not an integer from 1 to 16"],
        ),
        ("mixed bit depths", ["fuse", "{a}", "{deep}", "-a", "average"], ["differ in data range"]),
        ("one source", ["fuse", "{a}", "-a", "average"], ["at least 2 source images"]),
        (
            "no reference",
            ["score", "rmse", "--fused", "{a}", "--sources", "{a}", "{b}"],
            ["needs a reference"],
        ),
        (
            "missing file",
            ["score", "rmse", "--fused", "{a}", "--reference", "{missing}"],
            ["missing.png: no such file"],
        ),
    ],
)
@pytest.mark.slow
def test_bad_input_gives_one_error_line_and_no_output(
    fusebench_command, images, tmp_path, case, argv, fragments
):
    out_path = tmp_path / "fused.png"
    paths = {**images, "missing": tmp_path / "missing.png"}
    argv = [arg.format(**paths) for arg in argv] + (["-o", out_path] if argv[0] == "fuse" else [])
    before = set(tmp_path.iterdir())
    code, out, err = fusebench_command(*argv)
    assert_one_error_line(code, err, *fragments)
    assert out == ""
    assert set(tmp_path.iterdir()) == before  # no output file, no temporary left behind


@pytest.mark.parametrize(
    "argv",
    [
        ["fuse", "a.png", "b.png", "-o", "x.png"],  # no -a
        ["fuse", "a.png", "b.png", "-a", "average", "-o", "x.png", "-p", "levels"],
        ["list", "plugins"],
        ["frobnicate"],
        [],
    ],
)
def test_usage_errors_exit_with_2_and_one_line(capsys, argv):
    code, out, err = run_main(capsys, *argv)
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert re.fullmatch(r"fusebench( \w+)?: error: .+ \(see 'fusebench( \w+)? --help'\)\n", err)


def test_help_exits_with_0(capsys):
    code, out, _ = run_main(capsys, "run", "--help")
    assert code == 0 and "suites/quickstart.toml" in out and "--run-dir DIR" in out


# --- the package: command modules and shared helpers ---------------------------------------------

COMMAND_NAMES = [
    "run",
    "validate",
    "evaluate",
    "export",
    "report",
    "subjective",
    "register",
    "robustness",
    "datasets",
    "info",
    "list",
    "fuse",
    "score",
]


def test_every_command_module_has_add_parser_and_run():
    for module in cli.COMMANDS:
        assert callable(module.add_parser) and callable(module.run), module.__name__
    # every module of the package but the shared ones is a command in COMMANDS
    modules = {path.stem for path in Path(cli.__file__).parent.glob("*.py")}
    modules -= {"__init__", "common"}
    assert modules == {module.__name__.rpartition(".")[2] for module in cli.COMMANDS}


def test_help_lists_every_command_in_order(capsys):
    code, out, _ = run_main(capsys, "--help")
    assert code == 0
    listed = re.findall(r"^    (\S+)", out.partition("\ncommands:\n")[2], re.M)
    assert listed == COMMAND_NAMES
    code, out, _ = run_main(capsys, "datasets", "--help")
    assert code == 0 and re.findall(r"^    (\S+)", out, re.M) == ["info"]


def test_building_the_parser_imports_no_heavy_library():
    heavy = ("pandas", "dask", "matplotlib", "tqdm")
    code = (
        f"import sys, fusebench.cli as cli; cli.build_parser(); "
        f"print(sorted(m for m in {heavy} if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize(
    "kind, allow_zero, accepted, rejected, expected",
    [
        (
            int,
            False,
            {"1": 1, "12": 12, " 3 ": 3},
            ["0", "-1", "1.5", "x", "", "9" * 5000],
            "expected a positive integer",
        ),
        (
            int,
            True,
            {"0": 0, "7": 7},
            ["-1", "0.0", "nan"],
            "expected a non-negative integer",
        ),
        (
            float,
            False,
            {"0.5": 0.5, "2": 2.0},
            ["0", "-0.1", "nan", "inf", "1e400", "x"],
            "expected a positive number",
        ),
        (
            float,
            True,
            {"0": 0.0, "1.5": 1.5},
            ["-0.5", "inf", "nan", "x"],
            "expected a non-negative number",
        ),
    ],
)
def test_number_accepts_and_rejects_at_the_boundaries(
    kind, allow_zero, accepted, rejected, expected
):
    convert = number(kind, allow_zero=allow_zero)
    for text, value in accepted.items():
        assert convert(text) == value and type(convert(text)) is kind
    for text in rejected:
        with pytest.raises(argparse.ArgumentTypeError) as raised:
            convert(text)
        assert str(raised.value) == f"{expected}, got {text!r}"
        # converted by a command itself, the error names the option and is a user error
        with pytest.raises(ParameterError) as raised:
            convert(text, option="--digits")
        assert str(raised.value) == f"--digits: {expected}, got {text!r}"


def test_write_output_prints_to_stdout_without_a_path(capsys):
    assert write_output("table\n", None) is None
    assert capsys.readouterr().out == "table\n"


def test_write_output_writes_a_file_atomically(capsys, tmp_path, monkeypatch):
    path = tmp_path / "deep" / "report.md"
    assert write_output("new ✓\n", path) == path
    assert path.read_text(encoding="utf-8") == "new ✓\n" and capsys.readouterr().out == ""

    def interrupted(source, target):
        raise OSError("disk full")

    # a write that fails leaves the old file whole and no temporary behind
    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(OSError):
        write_output("half", path)
    assert path.read_text(encoding="utf-8") == "new ✓\n"
    assert [p.name for p in path.parent.iterdir()] == ["report.md"]


# --- run -------------------------------------------------------------------------------------


@pytest.mark.slow
def test_run_prints_tables_and_writes_results(fusebench_command, tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY_SUITE)
    code, out, err = fusebench_command("run", suite, "--run-dir", tmp_path / "run", "--quiet")
    assert code == 0 and err == "", err
    lines = out.splitlines()
    assert lines[0] == "bars (1 sample)"
    assert lines[1].split() == ["metric", "better", "average", "laplacian(levels=2)"]
    assert any(line.startswith("mean rank") for line in lines)
    assert (
        f"results: {tmp_path / 'run' / 'results.csv'} "
        f"(store: {tmp_path / 'run' / 'results.sqlite'})" in lines
    )
    assert "2 task(s) computed, 0 already in the run directory" in out
    results = pd.read_csv(tmp_path / "run" / "results.csv")
    assert len(results) == 2 * 2 and set(results["metric"]) == {"rmse", "ssim"}
    assert (tmp_path / "run" / "fused" / "bars" / "bars" / "laplacian(levels=2).png").is_file()


def test_run_without_suite_uses_the_quickstart_of_the_current_directory(
    capsys, tmp_path, monkeypatch
):
    (tmp_path / "suites").mkdir()
    (tmp_path / "suites" / "quickstart.toml").write_text(TINY_SUITE)
    monkeypatch.chdir(tmp_path)
    code, out, _ = run_main(capsys, "run", "-q")
    assert code == 0 and "results: runs/tiny/results.csv" in out
    assert (tmp_path / "runs" / "tiny" / "results.csv").is_file()


def test_the_source_checkout_quickstart_is_found_and_valid(tmp_path):
    from fusebench.bench import load_suite

    found = cli.find_default_suite(cwd=tmp_path)
    assert found == Path(fusebench.__file__).resolve().parents[1] / "suites" / "quickstart.toml"
    suite = load_suite(found)
    assert [a.name for a in suite.algorithms] == [
        "laplacian",
        "gradient",
        "rolp",
        "dwt",
        "sidwt",
        "steerable",
        "average",
        "pca",
    ]
    names = {m.name for m in suite.metrics}
    assert {"rmse", "nlse", "psnr", "corr", "de", "mi", "ssim", "pref", "fssim"} <= names
    assert {
        "mi_qu",
        "qabf",
        "piella_q",
        "piella_qw",
        "piella_qe",
        "pblind",
        "fblind",
        "pblind_prime",
    } <= names


def test_run_without_any_quickstart_is_a_clear_error(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(
        fusebench, "__file__", str(tmp_path / "site-packages" / "fusebench" / "__init__.py")
    )
    code, _, err = run_main(capsys, "run")
    assert_one_error_line(
        code, err, "no SUITE given and no suites/quickstart.toml found", "pass a suite file"
    )


@pytest.mark.slow
def test_run_with_a_bad_suite_names_it(fusebench_command, tmp_path):
    suite = tmp_path / "bad.toml"
    suite.write_text(TINY_SUITE.replace('name = "average"', 'name = "averag"'))
    code, _, err = fusebench_command("run", suite, "--run-dir", tmp_path / "run")
    assert_one_error_line(
        code, err, f"{suite}: 1 problem: ", "algorithm #1 (averag): unknown algorithm 'averag'"
    )
    assert not (tmp_path / "run").exists()


def test_run_says_when_a_dataset_had_nothing_to_score(capsys, tmp_path):
    suite = tmp_path / "no-reference.toml"
    suite.write_text(
        TINY_SUITE + '\n[[datasets]]\nname = "irvis"\nimages = ["camera"]\nsize = 32\n'
    )
    code, out, _ = run_main(capsys, "run", suite, "--run-dir", tmp_path / "run", "-q")
    assert code == 0 and "bars (1 sample)" in out
    assert "irvis: nothing scored (no metric of the suite applies" in out


# --- validate, export, info ----------------------------------------------------------------------


def test_validate_accepts_a_good_suite(capsys, tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY_SUITE)
    code, out, err = run_main(capsys, "validate", suite)
    assert code == 0 and out.strip() == f"{suite}: valid" and err == ""
    assert not (tmp_path / "runs").exists()  # nothing was run


def test_validate_reports_every_problem_with_its_line(capsys, tmp_path):
    suite = tmp_path / "bad.toml"
    text = (
        TINY_SUITE.replace('metrics = ["rmse", "ssim"]', 'metrics = ["rmse", "sim"]')
        .replace('name = "average"', 'name = "averag"')
        .replace("levels = 2", 'levels = "many"')
    )
    suite.write_text(text)
    lines = text.splitlines()
    code, out, err = run_main(capsys, "validate", suite)
    assert code == 2 and out == ""
    reported = err.splitlines()
    assert reported[-1] == f"{suite}: 3 problem(s)"
    # an unknown plugin is reported at its table's header, a bad value at its own line
    expected_lines = [
        lines.index('metrics = ["rmse", "sim"]') + 1,
        lines.index('name = "averag"'),
        lines.index('levels = "many"') + 1,
    ]
    assert [line.split(":")[1] for line in reported[:-1]] == [str(n) for n in expected_lines]
    assert "unknown metric 'sim'" in reported[0] and "unknown algorithm 'averag'" in reported[1]
    assert "levels" in reported[2]


@pytest.mark.slow
def test_export_and_info_of_a_run(capsys, tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY_SUITE)
    assert (
        run_main(capsys, "run", suite, "--run-dir", tmp_path / "run", "-q", "--workers", "1")[0]
        == 0
    )
    code, out, _ = run_main(
        capsys, "export", tmp_path / "run", "--format", "json", "-o", tmp_path / "r.json"
    )
    assert code == 0 and out.strip() == f"wrote {tmp_path / 'r.json'}"
    records = json.loads((tmp_path / "r.json").read_text())
    assert len(records) == 4 and {r["status"] for r in records} == {"ok"}
    code, out, _ = run_main(capsys, "info", tmp_path / "run")
    assert code == 0 and "run 1: finished" in out and "scheduler local, 1 worker(s)" in out
    code, _, err = run_main(
        capsys, "export", tmp_path / "run", "--format", "xlsx", "-o", tmp_path / "r"
    )
    assert_one_error_line(code, err, "unknown export format 'xlsx'; valid: csv, json, parquet")
    code, _, err = run_main(capsys, "info", tmp_path / "nothing")
    assert_one_error_line(code, err, "no run here")


def test_run_option_values_are_checked(capsys, tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY_SUITE)
    assert run_main(capsys, "run", suite, "--workers", "0")[0] == 2
    code, _, err = run_main(
        capsys, "run", suite, "--scheduler", "slurm", "--run-dir", tmp_path / "r"
    )
    assert_one_error_line(code, err, "unknown scheduler 'slurm'; valid: local, dask-local, dask")


def test_datasets_info_describes_a_dataset_or_its_problems(capsys, tmp_path):
    code, out, _ = run_main(capsys, "datasets", "info", "bars", "-p", "size=32")
    assert code == 0
    assert "samples: 1 (id bars)" in out and "sizes (H × W): 32 × 32 (1)" in out
    (tmp_path / "ir").mkdir()
    (tmp_path / "vi").mkdir()
    write_image(tmp_path / "ir" / "a.png", np.zeros((8, 8)), 255)
    write_image(tmp_path / "vi" / "a.png", np.zeros((8, 9)), 255)
    write_image(tmp_path / "ir" / "b.png", np.zeros((8, 8)), 255)
    code, out, _ = run_main(
        capsys, "datasets", "info", "folder", "--root", tmp_path, "-p", "sources=ir/*.png,vi/*.png"
    )
    assert code == 0
    assert "missing partner: b" in out and "size mismatch in a" in out


def test_list_citations_numbers_each_work_once_with_its_citers(cli):
    code, out, err = cli("list", "metrics", "--citations")
    assert code == 0 and err == ""
    works = [line for line in out.splitlines() if line.startswith("  [")]
    assert len(works) == len(set(works)) and out.startswith(f"metrics: {len(works)} works cited")
    vifb = next(
        i for i, line in enumerate(out.splitlines()) if "VIFB: a visible and infrared" in line
    )
    citers = out.splitlines()[vifb + 1]
    assert "qabf:hong2007" in citers and "qcb:vifb" in citers and "qabf:default" not in citers


@pytest.mark.slow
def test_a_reader_that_leaves_early_ends_the_command_quietly():
    # a reader that has already left (as `| head -1` has once it read its line): the first write
    # fails, whatever the size of the listing and the pipe's buffer
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        listing = subprocess.run(
            [sys.executable, "-m", "fusebench", "list"],
            stdout=write_end,
            stderr=subprocess.PIPE,
            timeout=120,
        )
    finally:
        os.close(write_end)
    assert listing.returncode == 141
    assert listing.stderr == b""
