"""The run directory's result store: one SQLite database (``results.sqlite``, WAL mode).

Tables
------
runs      one row per ``fusebench run`` into the directory: times, status (running, finished,
          failed, interrupted, killed), suite content and hash, provenance (versions, platform)
          as JSON.
planned   per run, every score the suite asks for, in table order, with its labels and origin
          (``fused``, ``candidate`` or ``external``): the run's results are ``planned`` joined
          with ``scores``.
tasks     per run, every task computed in it: status, seconds, error.
fused     fused-image records by fusion key: kept file (relative to the run directory; for a
          result file of ``[[results]]`` its absolute path, read in place), SHA-256, seconds.
scores    score records by score key: value, seconds, status (``ok`` | ``failed``), error, and the
          labels and hashes they were computed under.

A task's fused-image record, its scores and its ``tasks`` row are written in one transaction as
the task's result arrives, so a killed run loses only the tasks in flight, and a store left by a
kill opens cleanly (SQLite rolls back an unfinished transaction).

A run opens the store to write; ``info``, ``report`` and ``export`` only read it, so that a
store on a read-only file system can be read. A store whose file is damaged (not a database, a
malformed page, a table or column missing) raises :class:`~fusebench.errors.StoreError`, one that
cannot be written :class:`~fusebench.errors.OutputError`.
"""

from __future__ import annotations

import functools
import json
import sqlite3
import time
from collections.abc import Iterable, Sequence
from datetime import datetime, timezone
from pathlib import Path
from types import TracebackType
from typing import Any

import pandas as pd

from ..errors import FuseBenchError, OutputError, StoreError, writing
from .plan import PlannedScore
from .work import OK, TaskResult

STORE_NAME = "results.sqlite"
SCHEMA_VERSION = 1
RESULT_COLUMNS = (
    "dataset",
    "sample",
    "algorithm",
    "params",
    "metric",
    "variant",
    "value",
    "status",
    "error",
    "seconds",
    "origin",
    "metric_label",
)

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    run_id INTEGER PRIMARY KEY AUTOINCREMENT, started_at TEXT NOT NULL, finished_at TEXT,
    status TEXT NOT NULL, suite_name TEXT, suite_source TEXT, suite_hash TEXT, suite_text TEXT,
    fusebench_version TEXT, scheduler TEXT, workers INTEGER, provenance TEXT);
CREATE TABLE IF NOT EXISTS planned (
    run_id INTEGER NOT NULL, position INTEGER NOT NULL, score_key TEXT NOT NULL,
    fusion_key TEXT NOT NULL, dataset TEXT, sample TEXT, algorithm TEXT, params TEXT, metric TEXT,
    variant TEXT, metric_params TEXT, origin TEXT, metric_label TEXT,
    PRIMARY KEY (run_id, position));
CREATE TABLE IF NOT EXISTS tasks (
    run_id INTEGER NOT NULL, fusion_key TEXT NOT NULL, status TEXT NOT NULL, started_at REAL,
    seconds REAL, fusion_seconds REAL, error TEXT, PRIMARY KEY (run_id, fusion_key));
CREATE TABLE IF NOT EXISTS fused (
    fusion_key TEXT PRIMARY KEY, path TEXT, content_hash TEXT, seconds REAL, run_id INTEGER);
CREATE TABLE IF NOT EXISTS scores (
    score_key TEXT PRIMARY KEY, fusion_key TEXT NOT NULL, dataset TEXT, sample TEXT,
    algorithm TEXT, metric TEXT, variant TEXT, metric_params TEXT, value REAL, seconds REAL,
    status TEXT NOT NULL, error TEXT, run_id INTEGER, recorded_at REAL);
CREATE TABLE IF NOT EXISTS registrations (
    dataset TEXT NOT NULL, sample TEXT NOT NULL, source TEXT NOT NULL, scale REAL, dx REAL,
    dy REAL, crop TEXT, run_id INTEGER, PRIMARY KEY (dataset, sample, source));
"""
# added to schema 1 since: stores of earlier runs lack them; a run adds them, a reader reads
# them as empty
ADDED_TABLES = ("registrations",)
ADDED_COLUMNS = (("planned", "origin"), ("planned", "metric_label"))
# SQLite's messages that tell of the file system or another process, not of a damaged store
STORE_FAULTS = (
    ("readonly database", "read-only"),
    ("disk is full", "no space left on device"),
    ("unable to open", "unable to open the database or its -wal and -shm files"),
    ("disk I/O error", "disk I/O error"),
    ("database is locked", "locked by another process"),
)


def now_iso() -> str:
    """The current UTC time in ISO 8601, to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


class ResultStore:
    """The SQLite store of one run directory.

    Parameters
    ----------
    directory : str or Path
        The run directory.
    create : bool
        True (a run): create the store (and the directory) if needed, and write to it. False
        (reading: ``info``, ``report``, ``export``): open an existing store and only read it,
        which works on a read-only file system too; a missing store is an error.

    Raises
    ------
    StoreError
        The store is damaged or of another schema.
    OutputError
        The store cannot be written (with ``create``): read-only, no space left.

    Notes
    -----
    An :mod:`sqlite3` error raised in a ``with ResultStore(...)`` block leaves it as one of
    these as well.
    """

    def __init__(self, directory: str | Path, create: bool = True):
        self.path = Path(directory) / STORE_NAME
        self.read_only = not create
        if self.read_only and not self.path.is_file():
            raise FuseBenchError(f"{directory}: no run here (no {STORE_NAME})")
        # the labels recorded with each score (for people reading the database), from begin_run
        self._labels: dict[str, PlannedScore] = {}
        try:
            self.db = _connect(self.path, self.read_only)
            try:
                self.columns = self._open_schema()
            except BaseException:
                self.db.close()
                raise
        except sqlite3.DatabaseError as exc:
            raise store_error(self.path, exc, self.read_only) from None

    def _open_schema(self) -> dict[str, set[str]]:
        """Check the store's tables (a run creates or completes them); table → its columns."""
        found = _tables(self.db)
        if not found:
            if self.read_only:
                raise FuseBenchError(f"{self.path.parent}: the store holds no run yet")
            self.db.executescript(SCHEMA)
            self.db.execute("INSERT INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
            return _tables(self.db)
        version = (
            self.db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
            if "meta" in found
            else None
        )
        if version is not None and version[0] != str(SCHEMA_VERSION):
            raise StoreError(
                f"{self.path}: store schema {version[0]}, this fusebench "
                f"reads {SCHEMA_VERSION}; use a new run directory"
            )
        problem = _schema_problem(found) or _integrity_problem(self.db)
        if problem:
            raise StoreError(f"{self.path} is damaged ({problem})")
        if self.read_only:
            return found
        self.db.executescript(SCHEMA)  # the tables added since
        for table, column in ADDED_COLUMNS:
            if column not in found[table]:  # NULL reads as the old meaning
                self.db.execute(f"ALTER TABLE {table} ADD COLUMN {column} TEXT")
        if version is None:
            self.db.execute("INSERT INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
        return _tables(self.db)

    def close(self) -> None:
        """Close the database connection."""
        self.db.close()

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()
        if isinstance(exc, sqlite3.DatabaseError):
            raise store_error(self.path, exc, self.read_only) from None

    # --- what is there -------------------------------------------------------------------------

    def done_scores(self, keys: Iterable[str]) -> set[str]:
        """The keys among ``keys`` with a successful score (failed ones are computed again)."""
        wanted = set(keys)
        rows = self.db.execute("SELECT score_key FROM scores WHERE status = ?", (OK,))
        return {key for (key,) in rows if key in wanted}

    def kept_images(self) -> dict[str, tuple[str, str]]:
        """Fusion key → (relative path, SHA-256) of every kept fused image."""
        rows = self.db.execute(
            "SELECT fusion_key, path, content_hash FROM fused WHERE path IS NOT NULL"
        )
        return {key: (path, digest) for key, path, digest in rows}

    def latest_run(self) -> int | None:
        """The id of the newest run, or None when the store has none."""
        row = self.db.execute("SELECT max(run_id) FROM runs").fetchone()
        return None if row[0] is None else int(row[0])

    # --- writing -------------------------------------------------------------------------------

    def begin_run(
        self,
        suite_name: str,
        suite_source: str,
        suite_hash: str,
        suite_text: str,
        version: str,
        scheduler: str,
        workers: int,
        provenance: dict[str, Any],
        planned: Sequence[PlannedScore],
    ) -> int:
        """Record a new run and its planned scores; returns the run id."""
        with self._transaction():
            cursor = self.db.execute(
                "INSERT INTO runs (started_at, status, suite_name, suite_source, suite_hash, "
                "suite_text, fusebench_version, scheduler, workers, provenance) "
                "VALUES (?, 'running', ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    now_iso(),
                    suite_name,
                    suite_source,
                    suite_hash,
                    suite_text,
                    version,
                    scheduler,
                    workers,
                    json.dumps(provenance, sort_keys=True),
                ),
            )
            run_id = cursor.lastrowid
            if run_id is None:  # sqlite3 sets it after every successful INSERT
                raise RuntimeError(f"{self.path}: the new run got no run id")
            self.db.executemany(
                "INSERT INTO planned (run_id, position, score_key, fusion_key, dataset, sample, "
                "algorithm, params, metric, variant, metric_params, origin, metric_label) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                [
                    (
                        run_id,
                        p.position,
                        p.score_key,
                        p.fusion_key,
                        p.dataset,
                        p.sample,
                        p.algorithm,
                        p.params,
                        p.metric,
                        p.variant,
                        p.metric_params,
                        p.origin,
                        p.metric_label,
                    )
                    for p in planned
                ],
            )
        self._labels = {p.score_key: p for p in planned}
        return run_id

    def record(self, run_id: int, result: TaskResult, kept: tuple[str, str] | None) -> None:
        """Commit one task's outcome: its fused-image record, scores and task row.

        ``kept`` is the (relative path, SHA-256) of the fused image written for it, if any.
        """
        recorded = time.time()
        with self._transaction():
            if result.error is None and not result.reused:
                path, digest = kept or (None, None)
                self.db.execute(
                    "INSERT OR REPLACE INTO fused VALUES (?, ?, ?, ?, ?)",
                    (result.key, path, digest, result.fusion_seconds, run_id),
                )
            rows = []
            for item in result.scores:
                label = self._labels.get(item.key)
                names = (
                    (
                        label.dataset,
                        label.sample,
                        label.algorithm,
                        label.metric,
                        label.variant,
                        label.metric_params,
                    )
                    if label
                    else (None,) * 6
                )
                rows.append(
                    (
                        item.key,
                        result.key,
                        *names,
                        item.value,
                        item.seconds,
                        item.status,
                        item.error,
                        run_id,
                        recorded,
                    )
                )
            self.db.executemany(
                "INSERT OR REPLACE INTO scores VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                rows,
            )
            self.db.execute(
                "INSERT OR REPLACE INTO tasks VALUES (?, ?, ?, ?, ?, ?, ?)",
                (
                    run_id,
                    result.key,
                    "failed" if result.failed else OK,
                    result.started,
                    result.seconds,
                    result.fusion_seconds,
                    result.error,
                ),
            )
            label = self._labels.get(result.scores[0].key) if result.scores else None
            if result.registration and label is not None:
                self.db.executemany(
                    "INSERT OR REPLACE INTO registrations VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    [
                        (
                            label.dataset,
                            label.sample,
                            found["source"],
                            found["scale"],
                            found["dx"],
                            found["dy"],
                            json.dumps(found["crop"]),
                            run_id,
                        )
                        for found in result.registration
                    ],
                )

    def mark_abandoned_runs(self) -> None:
        """Runs still marked running were killed (the caller holds the directory's lock)."""
        with self._transaction():
            self.db.execute("UPDATE runs SET status = 'killed' WHERE status = 'running'")

    def finish_run(self, run_id: int, status: str) -> None:
        """Record a run's end: its finishing time and final ``status``."""
        with self._transaction():
            self.db.execute(
                "UPDATE runs SET finished_at = ?, status = ? WHERE run_id = ?",
                (now_iso(), status, run_id),
            )

    def _transaction(self) -> _Transaction:
        return _Transaction(self.db)

    # --- reading -------------------------------------------------------------------------------

    def results(self, run_id: int | None = None) -> pd.DataFrame:
        """The results of a run (default: the latest), one row per planned score, in order.

        Columns: :data:`RESULT_COLUMNS`; a score never computed has status ``pending``;
        ``origin`` and ``metric_label`` are ``""`` for runs recorded before they were.
        """
        run_id = self.latest_run() if run_id is None else run_id
        origin, label = (
            f"coalesce(p.{column}, '')" if column in self.columns["planned"] else "''"
            for column in ("origin", "metric_label")
        )
        rows = self.db.execute(
            "SELECT p.dataset, p.sample, p.algorithm, p.params, p.metric, p.variant, s.value, "
            f"coalesce(s.status, 'pending'), s.error, s.seconds, {origin}, {label} FROM planned p "
            "LEFT JOIN scores s ON s.score_key = p.score_key WHERE p.run_id = ? "
            "ORDER BY p.position",
            (run_id,),
        ).fetchall()
        table = pd.DataFrame(rows, columns=list(RESULT_COLUMNS))
        return table.astype({"value": float, "seconds": float})

    def registrations(self) -> pd.DataFrame:
        """The transforms of the suite option ``register = true``: one row per registered source.

        Columns dataset, sample, source, scale, dx, dy (x_first = scale·x_source + dx), crop
        ([top, bottom, left, right] kept), run_id.
        """
        if "registrations" not in self.columns:  # a store of an earlier run, read-only
            return pd.DataFrame(
                columns=["dataset", "sample", "source", "scale", "dx", "dy", "crop"]
            )
        rows = self.db.execute("SELECT * FROM registrations ORDER BY dataset, sample, source")
        table = pd.DataFrame(rows.fetchall(), columns=[d[0] for d in rows.description])
        table["crop"] = [json.loads(crop) for crop in table["crop"]]
        return table

    def runs(self) -> list[dict[str, Any]]:
        """Every run's row of the ``runs`` table, as a dict, in run-id order."""
        cursor = self.db.execute("SELECT * FROM runs ORDER BY run_id")
        names = [d[0] for d in cursor.description]
        return [dict(zip(names, row)) for row in cursor]

    def task_summary(self, run_id: int) -> dict[str, Any]:
        """Counts and timings of a run's computed tasks, and its planned scores by status."""
        counts = dict(
            self.db.execute(
                "SELECT status, count(*) FROM tasks WHERE run_id = ? GROUP BY status", (run_id,)
            ).fetchall()
        )
        seconds = self.db.execute(
            "SELECT sum(seconds), max(seconds) FROM tasks WHERE run_id = ?", (run_id,)
        ).fetchone()
        scores = dict(
            self.db.execute(
                "SELECT coalesce(s.status, 'pending'), count(*) FROM planned p LEFT JOIN scores s "
                "ON s.score_key = p.score_key WHERE p.run_id = ? GROUP BY 1",
                (run_id,),
            ).fetchall()
        )
        slowest = self.db.execute(
            "SELECT p.dataset, p.sample, p.algorithm, t.seconds FROM tasks t JOIN "
            "(SELECT DISTINCT run_id, fusion_key, dataset, sample, algorithm FROM planned) p "
            "ON p.run_id = t.run_id AND p.fusion_key = t.fusion_key WHERE t.run_id = ? "
            "ORDER BY t.seconds DESC LIMIT 5",
            (run_id,),
        ).fetchall()
        return {
            "tasks": counts,
            "task_seconds_total": seconds[0] or 0.0,
            "task_seconds_max": seconds[1] or 0.0,
            "scores": scores,
            "slowest": slowest,
        }


def _connect(path: Path, read_only: bool) -> sqlite3.Connection:
    """A connection to the store at ``path``: to write (WAL mode), or read-only."""
    if read_only:
        return _connect_read_only(path)
    with writing(path):
        path.parent.mkdir(parents=True, exist_ok=True)
    # isolation_level=None: transactions are opened explicitly (BEGIN ... COMMIT)
    db = sqlite3.connect(path, isolation_level=None, timeout=30)
    try:
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")  # durable against a killed process
    except BaseException:
        db.close()
        raise
    return db


def _connect_read_only(path: Path) -> sqlite3.Connection:
    """A connection that reads the store at ``path``, even on a read-only file system.

    Opened without ``mode=ro``, which would leave the WAL's ``-shm`` and ``-wal`` files behind
    (SQLite reads a write-protected file all the same); nothing is written through it. In a
    read-only folder, where SQLite cannot make the ``-shm`` index, a store with no ``-wal``
    file to read is opened as immutable.
    """
    uri = path.resolve().as_uri()
    db = sqlite3.connect(f"{uri}?mode=rw", uri=True, isolation_level=None, timeout=30)
    try:
        db.execute("SELECT count(*) FROM sqlite_master").fetchone()
        return db
    except sqlite3.OperationalError as exc:
        db.close()
        if "unable to open" not in str(exc) or Path(f"{path}-wal").exists():
            raise
    return sqlite3.connect(f"{uri}?immutable=1", uri=True, isolation_level=None)


def _tables(db: sqlite3.Connection) -> dict[str, set[str]]:
    """Table name → its column names, for every table of ``db``."""
    names = [row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
    quoted = {name: '"' + name.replace('"', '""') + '"' for name in names}
    return {
        name: {row[1] for row in db.execute(f"PRAGMA table_info({quoted[name]})")} for name in names
    }


@functools.cache
def _schema_tables() -> dict[str, set[str]]:
    """The tables and columns :data:`SCHEMA` makes."""
    db = sqlite3.connect(":memory:")
    try:
        db.executescript(SCHEMA)
        return _tables(db)
    finally:
        db.close()


def _schema_problem(found: dict[str, set[str]]) -> str | None:
    """The first table or column of :data:`SCHEMA` missing from ``found`` (none added since)."""
    for table, columns in _schema_tables().items():
        if table not in found:
            if table not in ADDED_TABLES:
                return f"it has no table {table}"
            continue
        missing = sorted(c for c in columns - found[table] if (table, c) not in ADDED_COLUMNS)
        if missing:
            return f"table {table} has no column {missing[0]}"
    return None


def _integrity_problem(db: sqlite3.Connection) -> str | None:
    """SQLite's first complaint about the pages of ``db`` (``PRAGMA quick_check``), if any."""
    found = db.execute("PRAGMA quick_check(1)").fetchone()[0]
    if found == "ok":
        return None
    # the first line names the schema ("*** in database main ***"): the second says what
    return " ".join(line for line in found.splitlines() if not line.startswith("***"))


def store_error(path: Path, exc: sqlite3.DatabaseError, read_only: bool) -> FuseBenchError:
    """The one-line error of an :mod:`sqlite3` error on the store at ``path``.

    The file system refusing (read-only, full) or another process holding the store is an
    :class:`~fusebench.errors.OutputError` (a plain error when reading); anything else means
    the file is damaged: :class:`~fusebench.errors.StoreError`.
    """
    message = " ".join(str(exc).split())
    for fragment, reason in STORE_FAULTS:
        if fragment in message:
            if read_only:
                return FuseBenchError(f"cannot read {path}: {reason}")
            return OutputError(f"cannot write {path}: {reason}")
    return StoreError(f"{path} is damaged ({message})")


class _Transaction:
    """``BEGIN IMMEDIATE`` … ``COMMIT``, rolled back on an exception."""

    def __init__(self, db: sqlite3.Connection):
        self.db = db

    def __enter__(self) -> None:
        self.db.execute("BEGIN IMMEDIATE")

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        self.db.execute("ROLLBACK" if kind else "COMMIT")
