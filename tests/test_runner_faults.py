"""The runner under faults: a killed driver and a resume, failing and hanging tasks, what a second
run recomputes, the dask scheduler, worker counts, and the run directory's lock.

Every suite imports the test plugins from ``plugins/runner_plugins.py`` (by absolute path), so
that the worker processes register them too.
"""

import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fusebench.bench import ResultStore, load_suite, run_suite
from fusebench.cli import main

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

PLUGINS = (Path(__file__).parent / "plugins" / "runner_plugins.py").resolve()
PROJECT = Path(__file__).resolve().parents[1]
KEY_COLUMNS = ["dataset", "sample", "algorithm", "metric", "variant"]
COMPARED = ["dataset", "sample", "algorithm", "params", "metric", "variant", "value", "status"]
COMPUTED = re.compile(r"(\d+) task\(s\) computed, (\d+) already in the run directory")
CLI_TIMEOUT = 120  # seconds any one fusebench subprocess may take before the test fails

try:
    import psutil
except ImportError:  # pragma: no cover - psutil comes with distributed
    psutil = None


# --- helpers -------------------------------------------------------------------------------------


def write_suite(directory: Path, text: str, name: str = "suite.toml") -> Path:
    path = directory / name
    path.write_text(text)
    return path


def run(path: Path, run_dir: Path, **options):
    """run_suite on a suite file, without progress output."""
    options.setdefault("workers", 1)
    return run_suite(load_suite(path, run_dir=run_dir), progress=False, **options)


def _interruptible() -> None:
    # a shell starts background jobs with SIGINT ignored, and Python then never turns it into
    # KeyboardInterrupt: the tests that interrupt a run give it the user's default back
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def fusebench_process(*args: str) -> subprocess.Popen:
    """``python -m fusebench ARGS`` as a subprocess of this interpreter, run from the project."""
    return subprocess.Popen(
        [sys.executable, "-m", "fusebench", *map(str, args)],
        cwd=PROJECT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_interruptible,
    )


@pytest.fixture
def spawn():
    """:func:`fusebench_process`, with every process still running at the end of the test killed."""
    started = []

    def start(*args):
        started.append(fusebench_process(*args))
        return started[-1]

    yield start
    for process in started:
        if process.poll() is None:
            process.kill()
            process.communicate()


def finish(process: subprocess.Popen, timeout: float = CLI_TIMEOUT) -> tuple[int, str, str]:
    """Wait for a subprocess (killing it, and failing, when it takes longer than ``timeout``)."""
    try:
        out, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
        pytest.fail(f"fusebench {process.args[3:]} took more than {timeout} s:\n{out}\n{err}")
    return process.returncode, out, err


def read_results(path: Path) -> pd.DataFrame:
    """A results CSV exactly as written: ``nan`` for missing values, floats round-tripped."""
    return pd.read_csv(path, keep_default_na=False, na_values=["nan"], dtype={"params": str})


def query(run_dir: Path, sql: str, *parameters):
    """Rows of a query on a run directory's store, opened read-only."""
    db = sqlite3.connect(f"file:{run_dir / 'results.sqlite'}?mode=ro", uri=True, timeout=10)
    try:
        return db.execute(sql, parameters).fetchall()
    finally:
        db.close()


def log_lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def compared(results: pd.DataFrame) -> pd.DataFrame:
    return results[COMPARED].reset_index(drop=True)


def assert_same_results(left: pd.DataFrame, right: pd.DataFrame) -> None:
    """Same rows in the same order with bit-identical values."""
    pd.testing.assert_frame_equal(compared(left), compared(right), check_exact=True)


def stray_workers() -> list:
    """Local worker processes still alive: children of this process' multiprocessing fork server
    (the workers of in-process runs; the pool stops them all at the end of a run)."""
    if psutil is None:
        return []
    strays = []
    for child in psutil.Process().children():
        try:
            if "forkserver" in " ".join(child.cmdline()):
                strays += [
                    p for p in child.children(recursive=True) if p.status() != psutil.STATUS_ZOMBIE
                ]
        except psutil.Error:
            continue
    return strays


def alive(processes) -> list:
    """The processes among ``processes`` that still run (a zombie has exited)."""
    living = []
    for process in processes:
        try:
            if process.is_running() and process.status() != psutil.STATUS_ZOMBIE:
                living.append(process)
        except psutil.Error:
            continue
    return living


# --- 1. SIGKILL of the driver, then resume -------------------------------------------------------

KILL_SUITE = f"""
[suite]
name = "kill"
plugins = ["{PLUGINS}"]
metrics = ["rmse", "ssim", "qabf", "t_runner_error", "t_runner_error:double", "t_runner_contrast"]

[[datasets]]
name = "t_runner_pairs"
count = 6
size = 32

[[algorithms]]
name = "t_runner_blend"
weight = [0.2, 0.5, 0.8]
delay = 0.3
"""
KILL_TASKS = 18  # 6 samples x 3 weights
KILL_SCORES = 3 * 3 * 6 + 3 * 3 * 2  # even samples: 4 reference + 2 blind metrics; odd: 2 blind


def test_a_killed_run_resumes_to_the_results_of_an_uninterrupted_run(tmp_path, spawn):
    suite = write_suite(tmp_path, KILL_SUITE)
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    command = ("run", suite, "--workers", "2", "--quiet", "--run-dir")
    victim = spawn(*command, killed)
    descendants = {}
    scores, deadline = 0, time.monotonic() + 60
    while time.monotonic() < deadline and victim.poll() is None:
        if psutil is not None:
            try:
                for child in psutil.Process(victim.pid).children(recursive=True):
                    descendants.setdefault(child.pid, child)
            except psutil.Error:
                pass
        if (killed / "results.sqlite").exists():
            try:
                scores = query(killed, "SELECT count(*) FROM scores")[0][0]
            except sqlite3.Error:  # the schema is not there yet
                scores = 0
            if scores:
                break
        time.sleep(0.02)
    assert victim.poll() is None, f"the run ended before it was killed: {victim.communicate()}"
    assert 0 < scores < KILL_SCORES, f"no partial state to kill the run in ({scores} scores)"
    os.kill(victim.pid, signal.SIGKILL)  # the driver only: its workers must notice by themselves
    assert victim.wait(10) == -signal.SIGKILL

    if psutil is not None:
        assert len(descendants) >= 2, "the driver had no worker processes"
        deadline = time.monotonic() + 10
        while alive(descendants.values()) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = alive(descendants.values())
        for process in left:  # do not leave them behind either way
            process.kill()
        assert not left, f"processes of the killed driver outlived it: {[p.pid for p in left]}"

    # the store left by the kill opens cleanly and holds a part of the scores
    db = sqlite3.connect(killed / "results.sqlite")
    try:
        assert db.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
        partial = db.execute("SELECT count(*) FROM scores").fetchone()[0]
        done_tasks = db.execute("SELECT count(*) FROM tasks WHERE run_id = 1").fetchone()[0]
        planned = db.execute("SELECT count(*) FROM planned WHERE run_id = 1").fetchone()[0]
        assert db.execute("SELECT finished_at FROM runs WHERE run_id = 1").fetchone() == (None,)
    finally:
        db.close()
    assert planned == KILL_SCORES and 0 < partial < KILL_SCORES
    assert 0 < done_tasks < KILL_TASKS

    resume = spawn(*command, killed)
    # meanwhile (the tasks mostly sleep), the uninterrupted run, in this process
    uninterrupted = run(suite, clean, workers=2)
    assert uninterrupted.ok and uninterrupted.tasks_computed == KILL_TASKS
    code, out, err = finish(resume)
    assert code == 0, err
    computed, already = map(int, COMPUTED.search(out).groups())
    assert computed + already == KILL_TASKS
    assert already == done_tasks and computed < KILL_TASKS
    assert query(killed, "SELECT count(*) FROM tasks WHERE run_id = 2") == [(computed,)]
    # the killed run is marked so once the next run holds the directory
    assert query(killed, "SELECT status FROM runs ORDER BY run_id") == [("killed",), ("finished",)]

    exports = [tmp_path / "killed.csv", tmp_path / "clean.csv"]
    for directory, file in zip((killed, clean), exports):
        assert main(["export", str(directory), "--format", "csv", "-o", str(file)]) == 0
    resumed, clean_results = map(read_results, exports)
    assert len(resumed) == len(clean_results) == KILL_SCORES
    assert len(resumed) == query(killed, "SELECT count(*) FROM planned WHERE run_id = 2")[0][0]
    assert not resumed.duplicated(KEY_COLUMNS).any()
    assert (resumed["status"] == "ok").all()
    assert_same_results(resumed, clean_results)
    # the kept fused images are the same files too
    kept = sorted(p.relative_to(killed) for p in (killed / "fused").rglob("*.png"))
    assert len(kept) == KILL_TASKS
    assert kept == sorted(p.relative_to(clean) for p in (clean / "fused").rglob("*.png"))
    for relative in kept:
        assert (killed / relative).read_bytes() == (clean / relative).read_bytes()
    assert not list((killed / "fused").rglob(".tmp-*"))


@pytest.mark.skipif(psutil is None, reason="needs psutil to follow the worker processes")
def test_a_worker_in_a_hung_task_does_not_outlive_a_killed_driver(tmp_path, spawn):
    log = tmp_path / "hung.log"
    suite = write_suite(
        tmp_path,
        f"""
[suite]
plugins = ["{PLUGINS}"]
timeout = 3
metrics = ["t_runner_contrast"]

[[datasets]]
name = "t_runner_pairs"
count = 1

[[algorithms]]
name = "t_runner_hang"
log = "{log}"
""",
    )
    driver = spawn("run", suite, "--run-dir", tmp_path / "run", "--workers", "1", "--quiet")
    descendants, deadline = {}, time.monotonic() + 60
    try:
        while time.monotonic() < deadline and driver.poll() is None and not log_lines(log):
            try:
                for child in psutil.Process(driver.pid).children(recursive=True):
                    descendants.setdefault(child.pid, child)
            except psutil.Error:
                pass
            time.sleep(0.05)
        if not log_lines(log):
            pytest.fail("the task did not start")  # not the expected failure
        worker = psutil.Process(int(log_lines(log)[0]))
        descendants.setdefault(worker.pid, worker)
        os.kill(driver.pid, signal.SIGKILL)
        driver.wait(10)
        # the driver would have stopped the task at its 3 s timeout; give the worker more than that
        deadline = time.monotonic() + 5
        while alive(descendants.values()) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = alive(descendants.values())
        assert not left, f"processes of the killed driver outlived it: {[p.pid for p in left]}"
    finally:
        for process in alive(descendants.values()):
            process.kill()


# --- 2. failure isolation ------------------------------------------------------------------------

FAULT_SUITE = f"""
[suite]
name = "faults"
plugins = ["{PLUGINS}"]
metrics = ["rmse", "t_runner_error", "t_runner_contrast", "t_runner_broken"]

[[datasets]]
name = "t_runner_pairs"
count = 2

[[algorithms]]
name = "t_runner_blend"
label = "good"

[[algorithms]]
name = "t_runner_fault"
label = "fault"
mode = ["raise", "nan", "shape", "exit"]

[[algorithms]]
name = "t_runner_blend"
label = "after"
weight = 0.3
"""
WHY = {
    "raise": "RuntimeError: deliberate failure",
    "nan": "NaN",
    "shape": "shape",
    "exit": "worker process died (exit code 3)",
}


def test_faulty_algorithms_and_metrics_fail_alone(tmp_path, capsys):
    suite = write_suite(tmp_path, FAULT_SUITE)
    out_dir = tmp_path / "run"
    code = main(["run", str(suite), "--run-dir", str(out_dir), "--workers", "2", "--quiet"])
    out, err = capsys.readouterr()
    assert code == 1
    results = read_results(out_dir / "results.csv")
    assert len(results) == 2 * 6 * 4 - 6 * 2  # scene/1 has no reference: no rmse, t_runner_error
    assert COMPUTED.search(out).groups() == ("12", "0")

    good = results[results["algorithm"].isin(["good", "after"])]
    fine = good[good["metric"] != "t_runner_broken"]
    assert len(fine) == 2 * (3 + 1) and (fine["status"] == "ok").all()
    assert np.isfinite(fine["value"]).all() and fine["error"].isna().all()
    broken = good[good["metric"] == "t_runner_broken"]
    assert len(broken) == 4 and (broken["status"] == "failed").all()
    assert broken["value"].isna().all()
    assert broken["error"].str.contains("metric exploded").all()
    assert broken["error"].str.contains("t_runner_broken").all()

    for mode, why in WHY.items():
        rows = results[results["algorithm"] == f"fault(mode={mode})"]
        assert len(rows) == 4 + 2, mode
        assert (rows["status"] == "failed").all() and rows["value"].isna().all(), mode
        assert rows["error"].str.contains(why, regex=False).all(), (mode, set(rows["error"]))
        assert rows["error"].str.startswith(f"fault(mode={mode}): ").all(), mode
        # no fused image is kept for a task that produced none
        assert not list((out_dir / "fused").rglob(f"fault*mode={mode}*"))
    assert len(list((out_dir / "fused").rglob("*.png"))) == 2 * 2

    failures = results[results["status"] == "failed"]
    assert f"{len(failures)} score(s) failed:" in err
    assert "deliberate failure" in err and "metric exploded" in err
    assert "t_runner_pairs scene/0 good t_runner_broken:default: " in err

    assert main(["info", str(out_dir)]) == 0
    info = capsys.readouterr().out
    assert f"failed scores of the latest run ({len(failures)}):" in info
    assert "tasks computed: 12 (0 ok, 12 failed)" in info
    assert f"({len(results) - len(failures)} ok, {len(failures)} failed, 0 pending)" in info
    for mode, why in WHY.items():
        assert re.search(
            rf"scene/0 fault\(mode={mode}\) \S+: fault\(mode={mode}\): .*" + re.escape(why), info
        ), mode
    assert (
        "scene/0 after t_runner_broken:default: t_runner_broken:default of after: "
        "ValueError: metric exploded" in info
    )
    assert not stray_workers()


def test_a_metric_returning_nan_is_a_failed_score(tmp_path):
    suite = write_suite(
        tmp_path,
        f"""
[suite]
plugins = ["{PLUGINS}"]
metrics = ["t_runner_contrast", {{name = "t_runner_broken", nan = true}}]

[[datasets]]
name = "t_runner_pairs"
count = 1

[[algorithms]]
name = "t_runner_blend"
""",
    )
    summary = run(suite, tmp_path / "run")
    results = summary.results.set_index("metric")
    assert results.loc["t_runner_contrast", "status"] == "ok"
    assert results.loc["t_runner_broken", "status"] == "failed"
    assert np.isnan(results.loc["t_runner_broken", "value"])
    assert "NaN" in results.loc["t_runner_broken", "error"]
    assert list(summary.failures["metric"]) == ["t_runner_broken"] and not summary.ok


# --- 3. timeout ----------------------------------------------------------------------------------


def test_a_task_past_the_timeout_fails_and_its_worker_is_replaced(tmp_path):
    log = tmp_path / "fusions.log"
    suite = write_suite(
        tmp_path,
        f"""
[suite]
plugins = ["{PLUGINS}"]
timeout = 2
metrics = ["t_runner_contrast"]

[[datasets]]
name = "t_runner_pairs"
count = 1

[[algorithms]]
name = "t_runner_fault"
label = "hang"
mode = "loop"

[[algorithms]]
name = "t_runner_blend"
label = "next"
log = "{log}"

[[algorithms]]
name = "t_runner_blend"
label = "last"
weight = 0.8
log = "{log}"
""",
    )
    started = time.monotonic()
    # one worker: the tasks after the hanging one can only run on its replacement
    summary = run(suite, tmp_path / "run", workers=1)
    assert time.monotonic() - started < 30
    results = summary.results.set_index("algorithm")
    assert results.loc["hang", "status"] == "failed"
    assert results.loc["hang", "error"] == "hang: timed out after 2 s"
    assert list(results.loc[["next", "last"], "status"]) == ["ok", "ok"]
    assert sorted(log_lines(log)) == ["0.5", "0.8"]
    assert summary.tasks_computed == 3
    assert not stray_workers(), "the hanging worker was not stopped"


def test_a_metric_past_the_timeout_is_named_in_the_error(tmp_path):
    suite = write_suite(
        tmp_path,
        f"""
[suite]
plugins = ["{PLUGINS}"]
timeout = 2
metrics = ["t_runner_contrast", {{name = "t_runner_sleepy", seconds = 60, label = "Sleepy"}}]

[[datasets]]
name = "t_runner_pairs"
count = 1

[[algorithms]]
name = "t_runner_blend"
label = "blend"
""",
    )
    started = time.monotonic()
    summary = run(suite, tmp_path / "run", workers=1)
    assert time.monotonic() - started < 30
    errors = set(summary.results["error"])
    assert errors == {"Sleepy of blend: timed out after 2 s"}  # the metric, not the algorithm
    assert not stray_workers(), "the hanging worker was not stopped"


def test_the_timeout_option_overrides_the_suite(tmp_path, capsys):
    suite = write_suite(
        tmp_path,
        f"""
[suite]
plugins = ["{PLUGINS}"]
metrics = ["t_runner_contrast"]

[[datasets]]
name = "t_runner_pairs"
count = 1

[[algorithms]]
name = "t_runner_fault"
mode = "loop"
""",
    )
    started = time.monotonic()
    code = main(
        [
            "run",
            str(suite),
            "--run-dir",
            str(tmp_path / "run"),
            "--workers",
            "1",
            "--timeout",
            "1.5",
            "--quiet",
        ]
    )
    assert time.monotonic() - started < 30
    assert code == 1
    assert "t_runner_fault(mode=loop): timed out after 1.5 s" in capsys.readouterr().err


# --- 4. what a second run recomputes -------------------------------------------------------------


def resume_suite(
    log: Path, low: float = 0.3, extra_metric: str = "", keep: str = "all", seed: int = 0
) -> str:
    metrics = ", ".join(
        f'"{m}"' for m in ["rmse", "t_runner_error", "t_runner_contrast", extra_metric] if m
    )
    return f"""
[suite]
name = "resume"
plugins = ["{PLUGINS}"]
keep_fused = "{keep}"
metrics = [{metrics}]

[[datasets]]
name = "t_runner_pairs"
label = "first"
count = 2

[[datasets]]
name = "t_runner_pairs"
label = "second"
count = 3
seed = {seed}

[[algorithms]]
name = "t_runner_blend"
label = "low"
weight = {low}
log = "{log}"

[[algorithms]]
name = "t_runner_blend"
label = "high"
weight = 0.8
log = "{log}"
"""


RESUME_TASKS = (2 + 3) * 2


def fused_records(run_dir: Path) -> list:
    return query(run_dir, "SELECT * FROM fused ORDER BY fusion_key")


def test_a_second_run_computes_nothing_and_gives_the_same_results(tmp_path):
    log, run_dir = tmp_path / "fusions.log", tmp_path / "run"
    suite = write_suite(tmp_path, resume_suite(log))
    first = run(suite, run_dir, workers=2)
    assert first.ok and first.tasks_total == first.tasks_computed == RESUME_TASKS
    assert len(log_lines(log)) == RESUME_TASKS
    fused = fused_records(run_dir)
    second = run(suite, run_dir, workers=2)
    assert (second.run_id, second.tasks_total, second.tasks_computed) == (2, RESUME_TASKS, 0)
    assert_same_results(second.results, first.results)
    pd.testing.assert_series_equal(second.results["seconds"], first.results["seconds"])
    assert len(log_lines(log)) == RESUME_TASKS
    assert fused_records(run_dir) == fused
    assert query(run_dir, "SELECT count(*) FROM tasks WHERE run_id = 2") == [(0,)]


def test_a_changed_parameter_recomputes_exactly_its_configuration(tmp_path):
    log, run_dir = tmp_path / "fusions.log", tmp_path / "run"
    before = run(write_suite(tmp_path, resume_suite(log)), run_dir)
    changed = write_suite(tmp_path, resume_suite(log, low=0.4), "changed.toml")
    after = run(changed, run_dir)
    assert after.tasks_computed == 5  # the "low" configuration on the 5 samples
    assert log_lines(log)[RESUME_TASKS:] == ["0.4"] * 5
    high = before.results["algorithm"] == "high"
    assert_same_results(after.results[high], before.results[high])
    low_values = after.results.loc[~high, "value"].values
    assert (low_values != before.results.loc[~high, "value"].values).any()
    # what a fresh run of the changed suite gives
    assert_same_results(after.results, run(changed, tmp_path / "fresh").results)


@pytest.mark.parametrize("keep", ["all", "none"])
def test_an_added_metric_reads_the_kept_images_instead_of_fusing_again(tmp_path, keep):
    log, run_dir = tmp_path / "fusions.log", tmp_path / "run"
    before = run(write_suite(tmp_path, resume_suite(log, keep=keep)), run_dir)
    fused = fused_records(run_dir)
    assert len(fused) == RESUME_TASKS
    assert len(list(run_dir.rglob("*.png"))) == (RESUME_TASKS if keep == "all" else 0)
    added = write_suite(tmp_path, resume_suite(log, keep=keep, extra_metric="qabf"), "added.toml")
    after = run(added, run_dir)
    assert after.ok and after.tasks_computed == RESUME_TASKS  # every task has a new score
    if keep == "all":
        assert len(log_lines(log)) == RESUME_TASKS, "fused again although the images were kept"
        assert fused_records(run_dir) == fused
    else:
        assert len(log_lines(log)) == 2 * RESUME_TASKS, "nothing kept, so it must fuse again"
    old = after.results["metric"] != "qabf"
    assert_same_results(after.results[old], before.results)
    assert (after.results.loc[~old, "status"] == "ok").all() and (~old).sum() == RESUME_TASKS
    # the new scores are those of a fresh run, which fused the images itself
    assert_same_results(after.results, run(added, tmp_path / "fresh").results)


def test_a_changed_input_recomputes_only_its_dataset(tmp_path):
    log, run_dir = tmp_path / "fusions.log", tmp_path / "run"
    before = run(write_suite(tmp_path, resume_suite(log)), run_dir)
    after = run(write_suite(tmp_path, resume_suite(log, seed=1), "seed.toml"), run_dir)
    assert after.tasks_computed == 3 * 2  # the 3 samples of "second", 2 configurations
    assert len(log_lines(log)) == RESUME_TASKS + 6
    first = before.results["dataset"] == "first"
    assert_same_results(after.results[first], before.results[first])
    second_values = after.results.loc[~first, "value"].values
    assert (second_values != before.results.loc[~first, "value"].values).all()


def test_failed_tasks_and_scores_are_retried_on_the_next_run(tmp_path):
    log, run_dir = tmp_path / "fusions.log", tmp_path / "run"
    fusion_flag, metric_flag = tmp_path / "fusion-works", tmp_path / "metric-works"
    suite = write_suite(
        tmp_path,
        f"""
[suite]
plugins = ["{PLUGINS}"]
metrics = ["t_runner_contrast", {{name = "t_runner_flaky_metric", flag = "{metric_flag}"}}]

[[datasets]]
name = "t_runner_pairs"
count = 2

[[algorithms]]
name = "t_runner_flaky"
label = "flaky"
flag = "{fusion_flag}"

[[algorithms]]
name = "t_runner_blend"
label = "blend"
log = "{log}"
""",
    )
    first = run(suite, run_dir)
    assert first.tasks_computed == 4
    results = first.results
    flaky, blend = results["algorithm"] == "flaky", results["algorithm"] == "blend"
    flaky_metric = results["metric"] == "t_runner_flaky_metric"
    assert (results.loc[flaky, "status"] == "failed").all() and flaky.sum() == 4
    assert (results.loc[flaky_metric, "status"] == "failed").all()
    assert results.loc[flaky, "error"].str.contains("flag file missing").all()
    assert list(results.loc[blend, "status"]) == ["ok", "failed"] * 2
    assert list(results.loc[blend, "metric"]) == ["t_runner_contrast", "t_runner_flaky_metric"] * 2
    assert len(log_lines(log)) == 2

    # still failing: every task with a failed score is tried again
    again = run(suite, run_dir)
    assert again.tasks_computed == 4 and len(again.failures) == len(first.failures)
    assert len(log_lines(log)) == 2

    fusion_flag.touch()
    metric_flag.touch()
    fixed = run(suite, run_dir)
    assert fixed.ok and fixed.tasks_computed == 4
    assert len(log_lines(log)) == 2, "the blend images were kept: the retry reads them back"
    assert query(run_dir, "SELECT status, count(*) FROM tasks WHERE run_id = 3 GROUP BY 1") == [
        ("ok", 4)
    ]
    assert run(suite, run_dir).tasks_computed == 0
    assert_same_results(fixed.results, run(suite, tmp_path / "fresh").results)


# --- 5, 6. schedulers and worker counts give identical results -----------------------------------

BUILTIN_SUITE = f"""
[suite]
name = "builtin"
plugins = ["{PLUGINS}"]
metrics = ["rmse", "ssim", "qabf", "pblind", "fblind", "pref", "mi_qu", "piella_q",
           "t_runner_error", "t_runner_contrast"]

[[datasets]]
name = "bars"
size = 64

[[datasets]]
name = "multifocus"
size = 64

[[datasets]]
name = "t_runner_pairs"
count = 2
size = 32

[[algorithms]]
name = "average"

[[algorithms]]
name = "laplacian"
levels = 3

[[algorithms]]
name = "dwt"
"""


@pytest.fixture(scope="module")
def builtin_runs(tmp_path_factory):
    """The built-in suite run with 1 and with 2 local workers."""
    directory = tmp_path_factory.mktemp("builtin")
    suite = write_suite(directory, BUILTIN_SUITE)
    return suite, {
        workers: run(suite, directory / f"workers{workers}", workers=workers) for workers in (1, 2)
    }


def test_one_and_two_workers_give_identical_results(builtin_runs):
    _, summaries = builtin_runs
    one, two = summaries[1].results, summaries[2].results
    assert summaries[1].ok and summaries[2].ok
    assert summaries[1].tasks_computed == summaries[2].tasks_computed == (1 + 4 + 2) * 3
    pc = one[one["metric"].isin(["pblind", "fblind", "pref"])]
    # blind ones on all 7 samples, pref on the 6 with a reference
    assert len(pc) == 7 * 3 * 2 + 6 * 3 and np.isfinite(pc["value"]).all()
    assert set(one["dataset"]) == {"bars", "multifocus", "t_runner_pairs"}
    assert_same_results(one, two)


def test_the_dask_scheduler_gives_the_local_results(builtin_runs, tmp_path):
    pytest.importorskip("distributed")
    suite, summaries = builtin_runs
    run_dir = tmp_path / "dask"
    summary = run(suite, run_dir, workers=2, scheduler="dask-local")
    with ResultStore(run_dir, create=False) as store:
        assert [(r["scheduler"], r["workers"]) for r in store.runs()] == [("dask-local", 2)]
    assert summary.ok and summary.tasks_computed == summaries[2].tasks_computed
    assert_same_results(summary.results, summaries[2].results)
    assert sorted(p.relative_to(run_dir) for p in run_dir.rglob("*.png")) == sorted(
        p.relative_to(summaries[2].run_dir) for p in summaries[2].run_dir.rglob("*.png")
    )


# --- 7. the run directory's lock -----------------------------------------------------------------


def test_a_run_directory_in_use_is_refused(tmp_path, capsys, spawn):
    slow = write_suite(
        tmp_path,
        f"""
[suite]
plugins = ["{PLUGINS}"]
metrics = ["t_runner_contrast"]

[[datasets]]
name = "t_runner_pairs"
count = 1

[[algorithms]]
name = "t_runner_blend"
delay = 60
""",
        "slow.toml",
    )
    quick = write_suite(tmp_path, slow.read_text().replace("delay = 60", "delay = 0"), "quick.toml")
    run_dir = tmp_path / "run"
    holder = spawn("run", slow, "--run-dir", run_dir, "--workers", "1", "--quiet")
    deadline = time.monotonic() + 240  # a loaded machine takes long to start a process
    started = False
    while not started and time.monotonic() < deadline and holder.poll() is None:
        time.sleep(0.05)
        try:
            started = query(run_dir, "SELECT count(*) FROM runs")[0][0] > 0
        except sqlite3.Error:
            pass
    assert started, f"the slow run did not start: {holder.poll()}"

    code = main(["run", str(quick), "--run-dir", str(run_dir), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert f"fusebench: error: {run_dir} is in use by another fusebench run" in err
    assert holder.poll() is None
    assert query(run_dir, "SELECT count(*) FROM runs") == [(1,)]  # the refused run left no trace

    holder.send_signal(signal.SIGINT)  # the driver only; it stops its worker itself
    code, _, err = finish(holder, timeout=30)
    assert code == 130 and "fusebench: interrupted" in err

    assert query(run_dir, "SELECT status FROM runs") == [("interrupted",)]
    # the lock went with its process
    assert main(["run", str(quick), "--run-dir", str(run_dir), "--quiet"]) == 0
    assert "1 task(s) computed, 0 already" in capsys.readouterr().out


def test_a_suite_that_stops_keeping_images_fuses_again_instead_of_failing(tmp_path):
    # the store knows the kept images of the first run, but the second keeps none: its tasks have
    # no path to read them back from, so they fuse again (they failed with a TypeError once)
    log, run_dir = tmp_path / "fusions.log", tmp_path / "run"
    before = run(write_suite(tmp_path, resume_suite(log, keep="all")), run_dir)
    added = write_suite(tmp_path, resume_suite(log, keep="none", extra_metric="qabf"), "added.toml")
    after = run(added, run_dir)
    assert after.ok and after.tasks_computed == RESUME_TASKS
    assert len(log_lines(log)) == 2 * RESUME_TASKS
    old = after.results["metric"] != "qabf"
    assert_same_results(after.results[old], before.results)
    assert_same_results(after.results, run(added, tmp_path / "fresh").results)
