"""Operating-system faults are user errors: every write of the command line (``fuse -o``,
``report -o``, ``export -o``, the run directory, kept fused images) that meets a permission, a
folder or file in the way or a full disk ends with one line and exit code 2, leaves no partial
or temporary file, and a run keeps every score it computed. Damaged and read-only stores, runs
rejected while loading, ``-o -``, devices as targets, the umask, and a report killed while it
draws its figures.

Root ignores file modes: unwritable folders and files are made with ``chattr +i`` there (the
tests that need one skip where it cannot be set), with ``chmod`` otherwise.
"""

import errno
import os
import shutil
import signal
import sqlite3
import stat
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from fusebench.bench import load_suite, run_suite
from fusebench.cli.common import write_markdown
from fusebench.errors import OutputError
from fusebench.images import write_bytes, write_image
from fusebench.metrics.features import FeatureCache

PROJECT = Path(__file__).resolve().parents[1]
DEV_FULL = Path("/dev/full")
TINY_SUITE = """
[suite]
name = "tiny"
metrics = ["rmse", "ssim"]
keep_fused = "all"

[[datasets]]
name = "bars"
size = 32

[[algorithms]]
name = "average"

[[algorithms]]
name = "laplacian"
levels = 2
"""
SCORES = 4  # of TINY_SUITE: one sample, two algorithms, two metrics


# --- helpers -------------------------------------------------------------------------------------


def assert_user_error(code, err, *fragments):
    """Exit code 2, at most three lines on stderr, one of them the error, and no traceback."""
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) <= 3 and "Traceback" not in err, err
    errors = [line for line in lines if line.startswith("fusebench: error: ")]
    assert len(errors) == 1, err
    for fragment in fragments:
        assert fragment in errors[0], err


def leftovers(folder: Path) -> list[Path]:
    """Temporary files and folders of fusebench's writers under ``folder``."""
    return [path for path in folder.rglob(".tmp-*")]


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path under ``folder`` with its bytes (None for folders)."""
    return {
        str(path.relative_to(folder)): None if path.is_dir() else path.read_bytes()
        for path in sorted(folder.rglob("*"))
    }


@contextmanager
def unwritable(path: Path):
    """``path``, a folder or file, made unwritable for this process (root included).

    Skips the test where that is not possible (no chattr, a file system without attributes).
    """
    if os.geteuid() != 0:
        mode = path.stat().st_mode
        path.chmod(mode & ~0o222)

        def undo():
            path.chmod(mode)

    else:
        if shutil.which("chattr") is None:
            pytest.skip("running as root without chattr: no way to make a folder unwritable")
        done = subprocess.run(["chattr", "+i", str(path)], capture_output=True, text=True)
        if done.returncode != 0:
            pytest.skip(f"chattr +i is not possible here: {done.stderr.strip()}")

        def undo():
            subprocess.run(["chattr", "-i", str(path)], check=True)

    try:
        probe = path / ".probe" if path.is_dir() else path
        try:
            with open(probe, "a"):
                pass
        except OSError:
            pass
        else:
            pytest.skip(f"{path} stays writable for this process")
        yield path
    finally:
        undo()


def query(run_dir: Path, sql: str):
    db = sqlite3.connect(f"file:{run_dir / 'results.sqlite'}?mode=ro", uri=True)
    try:
        return db.execute(sql).fetchall()
    finally:
        db.close()


@pytest.fixture(scope="module")
def suite_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("suite") / "tiny.toml"
    path.write_text(TINY_SUITE)
    return path


@pytest.fixture(scope="module")
def finished_run(suite_file, tmp_path_factory):
    """A run directory of TINY_SUITE, made once (copy it before changing it)."""
    run_dir = tmp_path_factory.mktemp("finished") / "run"
    summary = run_suite(load_suite(suite_file, run_dir=run_dir), workers=1, progress=False)
    assert summary.ok
    return run_dir


@pytest.fixture
def run_dir(finished_run, tmp_path):
    """A copy of the finished run, to damage."""
    copy = tmp_path / "run"
    shutil.copytree(finished_run, copy)
    return copy


@pytest.fixture
def sources(tmp_path):
    rng = np.random.default_rng(1)
    a, b = rng.integers(0, 256, (2, 16, 16)).astype(float)
    return write_image(tmp_path / "a.png", a), write_image(tmp_path / "b.png", b)


def fuse_to(cli, sources, output):
    return cli("fuse", *sources, "-a", "average", "-o", output)


# --- the one writer: modes, streams, leftovers ---------------------------------------------------


def written_with_umask(umask: int, cli, *commands) -> set[str]:
    """The modes (octal) of the files the command lines write into their ``-o`` folder."""
    previous = os.umask(umask)
    try:
        for argv in commands:
            code, _, err = cli(*argv)
            assert code == 0, err
    finally:
        os.umask(previous)
    folders = {Path(argv[-1]).parent for argv in commands}
    written = [path for folder in folders for path in folder.rglob("*") if path.is_file()]
    assert len(written) >= len(commands)
    return {oct(stat.S_IMODE(path.stat().st_mode)) for path in written}


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_new_files_follow_the_umask(cli, run_dir, sources, tmp_path, umask, mode):
    out = tmp_path / "out"
    commands = [
        ("fuse", *sources, "-a", "average", "-o", out / "fused.png"),
        ("export", run_dir, "-o", out / "results.csv"),
        ("export", run_dir, "-f", "parquet", "-o", out / "results.parquet"),
        ("report", run_dir, "--no-figures", "-o", out / "report.md"),
        ("report", run_dir, "-f", "latex", "-o", out / "report.tex"),
    ]
    assert written_with_umask(umask, cli, *commands) == {oct(mode)}


@pytest.mark.slow
def test_reports_with_figures_follow_the_umask(cli, run_dir, tmp_path):
    out = tmp_path / "out"
    commands = [
        ("report", run_dir, "-o", out / "report.md"),
        ("report", run_dir, "-f", "html", "-o", out / "report.html"),
    ]
    assert written_with_umask(0o022, cli, *commands) == {oct(0o644)}
    assert len(list((out / "report_figures").iterdir())) > 2


def test_a_run_writes_its_files_with_the_umask(suite_file, tmp_path):
    previous = os.umask(0o022)
    try:
        run_suite(load_suite(suite_file, run_dir=tmp_path / "run"), workers=1, progress=False)
    finally:
        os.umask(previous)
    written = [p for p in (tmp_path / "run").rglob("*") if p.is_file() and p.name != ".lock"]
    assert {p.name for p in written} >= {"results.csv", "suite.json", "average.png"}
    assert {oct(stat.S_IMODE(p.stat().st_mode)) for p in written} == {oct(0o644)}


def test_a_replaced_file_keeps_its_mode_and_a_link_stays_a_link(tmp_path):
    target = tmp_path / "kept.txt"
    target.write_text("old")
    target.chmod(0o640)
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    write_bytes(target, b"new")
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    write_bytes(link, b"through the link")
    assert link.is_symlink() and target.read_text() == "through the link"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640 and not leftovers(tmp_path)


def test_dash_writes_to_standard_output(capsysbinary, run_dir, sources, tmp_path):
    from fusebench import cli as command_line

    def run(*argv):
        code = command_line.main([str(arg) for arg in argv])
        captured = capsysbinary.readouterr()
        assert code == 0, captured.err
        return captured.out

    assert run("fuse", *sources, "-a", "average", "-o", tmp_path / "fused.png").startswith(b"wrote")
    image = run("fuse", *sources, "-a", "average", "-o", "-")
    assert image == (tmp_path / "fused.png").read_bytes()
    run("export", run_dir, "-o", tmp_path / "results.csv")
    assert run("export", run_dir, "-o", "-") == (tmp_path / "results.csv").read_bytes()
    assert run("report", run_dir, "-o", "-") == run("report", run_dir)
    assert not [p for p in tmp_path.iterdir() if p.name == "-" or p.name.startswith("-_")]


@pytest.mark.slow
def test_an_html_report_goes_to_standard_output_with_dash(capsysbinary, run_dir):
    from fusebench import cli as command_line

    assert command_line.main(["report", str(run_dir), "--format", "html", "-o", "-"]) == 0
    html = capsysbinary.readouterr().out
    assert html.startswith(b"<!DOCTYPE html>") and b"<img" in html


@pytest.mark.skipif(not DEV_FULL.exists(), reason="no /dev/full here")
@pytest.mark.parametrize(
    "argv",
    [
        ("fuse", "SOURCES", "-a", "average", "-o", DEV_FULL),
        ("report", "RUN", "-o", DEV_FULL),
        pytest.param(("report", "RUN", "--format", "html", "-o", DEV_FULL), marks=pytest.mark.slow),
        ("report", "RUN", "--format", "csv", "-o", DEV_FULL),
        ("export", "RUN", "-o", DEV_FULL),
        ("export", "RUN", "--format", "json", "-o", DEV_FULL),
    ],
    ids=["fuse", "report-md", "report-html", "report-csv", "export-csv", "export-json"],
)
def test_a_full_device_is_written_to_not_replaced(cli, run_dir, sources, argv):
    named = {"SOURCES": list(sources), "RUN": [run_dir]}
    argv = [part for arg in argv for part in named.get(str(arg), [arg])]
    code, out, err = cli(*argv)
    assert_user_error(code, err, "cannot write /dev/full: no space left on device")
    assert stat.S_ISCHR(DEV_FULL.stat().st_mode)
    assert not Path("/dev/full_figures").exists() and not list(Path("/dev").glob(".tmp-*"))


@pytest.mark.skipif(not DEV_FULL.exists(), reason="no /dev/full here")
@pytest.mark.parametrize("command", [("list",), ("list", "datasets")])
def test_standard_output_on_a_full_device_is_one_line(cli, monkeypatch, command):
    # a long listing fails while it is written, a short one when it is flushed at the end
    with open(DEV_FULL, "w") as full:
        monkeypatch.setattr(sys, "stdout", full)
        code, _, err = cli(*command)
        assert_user_error(code, err, "no space left on device")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_written_to(cli, run_dir, tmp_path):
    fifo = tmp_path / "results.fifo"
    os.mkfifo(fifo)
    reader = subprocess.Popen(["cat", str(fifo)], stdout=subprocess.PIPE)
    code, _, err = cli("export", run_dir, "-o", fifo)
    out, _ = reader.communicate(timeout=30)
    assert code == 0, err
    assert out.decode().startswith("dataset,sample,algorithm") and stat.S_ISFIFO(
        fifo.stat().st_mode
    )


def test_a_folder_where_the_file_should_be(cli, run_dir, sources, tmp_path):
    for suffix, argv in (
        (".png", ("fuse", *sources, "-a", "average")),
        (".md", ("report", run_dir)),
        (".tex", ("report", run_dir, "-f", "latex")),
        (".csv", ("export", run_dir)),
    ):
        folder = tmp_path / f"taken{suffix}"
        folder.mkdir()
        (folder / "inside.txt").write_text("mine")
        code, _, err = cli(*argv, "-o", folder)
        assert_user_error(code, err, f"cannot write {folder}: it is a directory")
        assert (folder / "inside.txt").read_text() == "mine"
        assert not leftovers(tmp_path) and not (tmp_path / "taken_figures").exists()


def test_a_file_where_a_folder_should_be(cli, run_dir, sources, tmp_path):
    blocker = tmp_path / "notes.txt"
    blocker.write_text("mine")
    for argv in (
        ("fuse", *sources, "-a", "average", "-o", blocker / "fused.png"),
        ("report", run_dir, "-o", blocker / "deeper" / "report.md"),
        ("export", run_dir, "-o", blocker / "results.csv"),
    ):
        code, _, err = cli(*argv)
        assert_user_error(code, err, f"{blocker} is a file, not a directory")
    assert blocker.read_text() == "mine" and not leftovers(tmp_path)


def test_an_unwritable_folder(cli, run_dir, sources, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("old report")
    with unwritable(out):
        for argv in (
            ("fuse", *sources, "-a", "average", "-o", out / "fused.png"),
            ("report", run_dir, "-o", out / "report.md"),
            ("report", run_dir, "-o", out / "new" / "report.md"),
            ("export", run_dir, "-f", "json", "-o", out / "results.json"),
        ):
            code, _, err = cli(*argv)
            assert_user_error(code, err, "permission denied")
        assert [p.name for p in out.iterdir()] == ["report.md"]
    assert (out / "report.md").read_text() == "old report"


def test_a_failed_write_keeps_the_old_file_whole(monkeypatch, tmp_path):
    path = tmp_path / "results.csv"
    path.write_text("old")

    def full(source, target):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "replace", full)
    with pytest.raises(OutputError, match=f"cannot write {path}: no space left on device"):
        write_bytes(path, b"new")
    assert path.read_text() == "old" and not leftovers(tmp_path)


def test_an_unwritable_feature_cache_only_warns(tmp_path):
    blocker = tmp_path / "cache"
    blocker.write_text("not a folder")
    cache = FeatureCache(blocker)
    image = np.arange(64.0).reshape(8, 8)
    with pytest.warns(RuntimeWarning, match="feature cache: cannot write"):
        value = cache.get("twice", lambda image: image * 2, image)
    np.testing.assert_array_equal(value, image * 2)


# --- the run directory -----------------------------------------------------------------------


def test_an_unwritable_fused_folder_keeps_every_score(cli, suite_file, tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "fused").write_text("in the way")
    code, out, err = cli("run", suite_file, "--run-dir", run_dir, "-q", "-j", "1")
    assert_user_error(code, err, "2 fused image(s) not kept", "fused is a file, not a directory")
    assert "2 task(s) computed" in out and "laplacian" in out  # the tables are printed
    assert query(run_dir, "SELECT count(*) FROM scores WHERE status = 'ok'") == [(SCORES,)]
    assert query(run_dir, "SELECT count(*) FROM fused WHERE path IS NULL") == [(2,)]
    assert query(run_dir, "SELECT status FROM runs") == [("finished",)]
    assert (run_dir / "results.csv").read_text().count(",ok,") == SCORES
    assert not leftovers(run_dir)
    # a report of the run shows the scores, without the images
    code, out, err = cli("report", run_dir)
    assert code == 0 and "laplacian" in out, err


def test_an_immutable_fused_folder_keeps_every_score(cli, suite_file, tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / "fused").mkdir(parents=True)
    with unwritable(run_dir / "fused"):
        code, _, err = cli("run", suite_file, "--run-dir", run_dir, "-q", "-j", "1")
    assert_user_error(code, err, "not kept", "permission denied")
    assert query(run_dir, "SELECT count(*) FROM scores WHERE status = 'ok'") == [(SCORES,)]


def test_a_results_file_that_cannot_be_written_keeps_the_scores(cli, suite_file, tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / "results.csv").mkdir(parents=True)
    code, _, err = cli("run", suite_file, "--run-dir", run_dir, "-q", "-j", "1")
    assert_user_error(code, err, f"cannot write {run_dir / 'results.csv'}: it is a directory")
    assert query(run_dir, "SELECT count(*) FROM scores WHERE status = 'ok'") == [(SCORES,)]
    assert not leftovers(run_dir)


def test_a_run_directory_that_cannot_be_made(cli, suite_file, tmp_path):
    blocker = tmp_path / "runs"
    blocker.write_text("a file")
    code, _, err = cli("run", suite_file, "--run-dir", blocker, "-q")
    assert_user_error(code, err, f"{blocker} is a file, not a directory")
    code, _, err = cli("run", suite_file, "--run-dir", blocker / "tiny", "-q")
    assert_user_error(code, err, f"{blocker} is a file, not a directory")
    assert blocker.read_text() == "a file"
    parent = tmp_path / "locked"
    parent.mkdir()
    with unwritable(parent):
        code, _, err = cli("run", suite_file, "--run-dir", parent / "run", "-q")
        assert_user_error(code, err, f"cannot write {parent / 'run'}: permission denied")
        assert list(parent.iterdir()) == []


BROKEN_DATASETS = {
    "missing root": '[[datasets]]\nname = "folder"\nroot = "{root}/nowhere"\n'
    'sources = ["*_a.png", "*_b.png"]\n',
    "truncated image": '[[datasets]]\nname = "folder"\nroot = "{root}"\n'
    'sources = ["*_a.png", "*_b.png"]\n',
    "no files": '[[datasets]]\nname = "folder"\nroot = "{root}"\n'
    'sources = ["*_x.png", "*_y.png"]\n',
}


@pytest.mark.parametrize("kind", BROKEN_DATASETS)
@pytest.mark.parametrize("existing", [False, True], ids=["new", "existing empty"])
def test_a_run_rejected_while_loading_leaves_no_run_directory(cli, tmp_path, kind, existing):
    data = tmp_path / "data"
    data.mkdir()
    write_image(data / "one_a.png", np.zeros((8, 8)))
    good = (data / "one_a.png").read_bytes()
    (data / "one_b.png").write_bytes(good[: len(good) // 2])
    suite = tmp_path / "broken.toml"
    suite.write_text(
        '[suite]\nname = "broken"\nmetrics = ["qabf"]\n\n[[algorithms]]\nname = "average"\n\n'
        + BROKEN_DATASETS[kind].format(root=data)
    )
    run_dir = tmp_path / "runs" / "broken"
    if existing:
        run_dir.mkdir(parents=True)
    code, _, err = cli("run", suite, "--run-dir", run_dir, "-q")
    assert_user_error(code, err, "folder")
    if existing:
        assert list(run_dir.iterdir()) == []
    else:
        assert not (tmp_path / "runs").exists()


def test_a_later_failure_of_a_new_run_leaves_no_run_directory(suite_file, tmp_path, monkeypatch):
    from fusebench.bench.store import ResultStore

    def full(*args, **kwargs):
        raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(ResultStore, "begin_run", full)
    with pytest.raises(OutputError, match="no space left on device"):
        run_suite(load_suite(suite_file, run_dir=tmp_path / "a" / "run"), progress=False)
    assert list(tmp_path.iterdir()) == []  # "a" too: the run made it


# --- damaged and read-only stores ----------------------------------------------------------------


def overwrite(path: Path, offset: int, data: bytes) -> None:
    with open(path, "r+b") as handle:
        handle.seek(offset)
        handle.write(data)


def damage(run_dir: Path, how: str) -> str:
    """Damage the store of ``run_dir``; returns what the error says."""
    store = run_dir / "results.sqlite"
    size = store.stat().st_size
    if how == "header":
        overwrite(store, 0, np.random.default_rng(0).bytes(100))
        return "file is not a database"
    if how == "middle":  # a page of the middle: random bytes over its b-tree header
        page = 4096
        overwrite(store, (size // page // 2) * page, np.random.default_rng(1).bytes(512))
        return "is damaged"
    if how == "truncated":
        with open(store, "r+b") as handle:
            handle.truncate(size // 2)
        return "is damaged"
    db = sqlite3.connect(store)
    if how == "dropped column":
        db.execute("ALTER TABLE scores DROP COLUMN error")
        message = "table scores has no column error"
    else:
        db.execute("DROP TABLE tasks")
        message = "it has no table tasks"
    db.commit()
    db.close()
    return message


@pytest.mark.parametrize(
    "how", ["header", "middle", "truncated", "dropped column", "dropped table"]
)
def test_a_damaged_store_is_one_line_for_every_reader_and_run(cli, run_dir, suite_file, how):
    message = damage(run_dir, how)
    before = snapshot(run_dir)
    for argv in (
        ("info", run_dir),
        ("report", run_dir),
        ("export", run_dir, "-o", run_dir.parent / "out.csv"),
        ("run", suite_file, "--run-dir", run_dir, "-q"),
    ):
        code, _, err = cli(*argv)
        assert_user_error(code, err, f"{run_dir / 'results.sqlite'}", message)
    assert snapshot(run_dir) == before and not (run_dir.parent / "out.csv").exists()


@pytest.mark.slow
def test_random_bytes_anywhere_in_the_store_never_give_a_traceback(cli, finished_run, tmp_path):
    size = (finished_run / "results.sqlite").stat().st_size
    for offset in range(0, size, 1024):
        run_dir = tmp_path / f"at-{offset}"
        shutil.copytree(finished_run, run_dir)
        overwrite(run_dir / "results.sqlite", offset, np.random.default_rng(offset).bytes(256))
        for argv in (("info", run_dir), ("export", run_dir, "-o", "-")):
            code, _, err = cli(*argv)
            assert code in (0, 2) and "Traceback" not in err, (offset, err)
            if code == 2:
                assert_user_error(code, err, "results.sqlite")


@pytest.mark.parametrize("what", ["store file", "run directory"])
def test_a_read_only_store_is_read_but_not_run_into(cli, run_dir, suite_file, tmp_path, what):
    csv_before = (run_dir / "results.csv").read_text()
    before = snapshot(run_dir)
    with unwritable(run_dir / "results.sqlite" if what == "store file" else run_dir):
        code, out, err = cli("info", run_dir)
        assert code == 0 and "scores of the suite: 4 (4 ok" in out, err
        code, out, err = cli("report", run_dir, "--format", "csv")
        assert code == 0 and "laplacian" in out, err
        code, _, err = cli("export", run_dir, "-o", tmp_path / "results.csv")
        assert code == 0 and (tmp_path / "results.csv").read_text() == csv_before, err
        code, _, err = cli("run", suite_file, "--run-dir", run_dir, "-q")
        assert_user_error(code, err, "cannot write", str(run_dir))
    after = snapshot(run_dir)
    assert {name: after[name] for name in before} == before  # -shm and -wal may be left
    assert query(run_dir, "SELECT count(*) FROM runs") == [(1,)]


# --- Markdown reports and their figures ----------------------------------------------------------


def drawing(*names, fail=False):
    """A renderer for write_markdown: draws files ``names`` and links them (then fails)."""

    def render(folder, base):
        folder.mkdir(parents=True)
        for name in names:
            write_bytes(folder / name, name.encode())
        if fail:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return "".join(
            f"![{name}]({(folder / name).relative_to(base).as_posix()})\n" for name in names
        )

    return render


def test_write_markdown_replaces_the_report_and_its_figures_together(tmp_path):
    path = tmp_path / "out" / "report.md"
    assert write_markdown(drawing("old.png", "kept.png"), path) == path
    # the hidden folder of a killed report (its process is gone) goes with the next report
    abandoned = path.parent / ".tmp-report.md-999999999-x" / "report_figures"
    abandoned.mkdir(parents=True)
    write_markdown(drawing("new.png", "kept.png"), path)
    assert sorted(p.name for p in path.parent.iterdir()) == ["report.md", "report_figures"]
    assert sorted(p.name for p in (path.parent / "report_figures").iterdir()) == [
        "kept.png",
        "new.png",
    ]
    assert (
        path.read_text()
        == "![new.png](report_figures/new.png)\n![kept.png](report_figures/kept.png)\n"
    )


def test_write_markdown_that_fails_while_drawing_leaves_the_old_report(tmp_path):
    path = tmp_path / "report.md"
    write_markdown(drawing("old.png"), path)
    before = snapshot(tmp_path)
    with pytest.raises(OSError):
        write_markdown(drawing("new.png", fail=True), path)
    assert snapshot(tmp_path) == before


def test_write_markdown_without_figures_removes_the_old_folder(tmp_path):
    path = tmp_path / "report.md"
    (tmp_path / "report_figures").mkdir()
    assert write_markdown(lambda folder, base: "# no figures\n", path) == path
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md"]


@pytest.mark.slow
def test_a_report_that_fails_while_drawing_leaves_the_old_one(cli, run_dir, tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert cli("report", run_dir, "-o", out / "report.md")[0] == 0
    text = (out / "report.md").read_text()
    links = [line.split("](")[1][:-1] for line in text.splitlines() if "](report_" in line]
    assert links and all((out / link).is_file() for link in links)
    before = snapshot(out)
    from fusebench.reports import figures

    def full(fig, format, **options):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(figures, "_figure_bytes", full)
    code, _, err = cli("report", run_dir, "-o", out / "report.md")
    assert_user_error(code, err, "no space left on device")
    assert snapshot(out) == before


@pytest.mark.slow
def test_a_report_killed_while_drawing_leaves_no_figure_folder(finished_run, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    argv = [sys.executable, "-m", "fusebench", "report", str(finished_run), "-o"]
    for _attempt in range(3):  # the figures are drawn within a second or two: catch one
        process = subprocess.Popen(
            [*argv, str(out / "report.md")], cwd=PROJECT, stderr=subprocess.PIPE
        )
        deadline = time.monotonic() + 120
        drawn = []
        while process.poll() is None and time.monotonic() < deadline and not drawn:
            drawn = list(out.glob(".tmp-report.md-*/report_figures/*"))
            time.sleep(0.005)
        process.send_signal(signal.SIGKILL)
        process.communicate()
        if drawn and process.returncode == -signal.SIGKILL:
            break
        shutil.rmtree(out)
        out.mkdir()
    else:
        pytest.skip("the report finished before it could be killed while drawing")
    assert not (out / "report_figures").exists() and not (out / "report.md").exists()
    # the next report removes what the killed one left, and writes both
    done = subprocess.run([*argv, str(out / "report.md")], cwd=PROJECT, timeout=300)
    assert done.returncode == 0
    assert sorted(p.name for p in out.iterdir()) == ["report.md", "report_figures"]
