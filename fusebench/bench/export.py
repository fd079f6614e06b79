"""Reading a run directory: results exported from the store, and the run's provenance."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pandas as pd

from ..errors import FuseBenchError
from ..images import write_bytes
from .identity import identity_line
from .selection import skipped_line
from .store import ResultStore

EXPORT_FORMATS = ("csv", "json", "parquet")


def load_results(run_dir: str | Path, run_id: int | None = None) -> pd.DataFrame:
    """The results of a run in ``run_dir`` (default: its latest run) as a table."""
    with ResultStore(run_dir, create=False) as store:
        if store.latest_run() is None:
            raise FuseBenchError(f"{run_dir}: the store holds no run yet")
        return store.results(run_id)


def export_results(run_dir: str | Path, format: str, path: str | Path) -> Path:
    """Write the latest run's results as CSV, JSON (a list of records) or Parquet.

    Missing values (failed or pending scores) are ``nan`` in CSV and ``null`` in JSON; values
    round-trip exactly (shortest repr); an infinite value (PSNR of identical images) is ``inf``
    in CSV and ``Infinity`` in JSON, as Python's ``json`` writes and reads it. The file is
    written whole or not at all (:func:`~fusebench.images.write_bytes`).
    """
    return write_bytes(Path(path), exported(run_dir, format))


def exported(run_dir: str | Path, format: str) -> bytes:
    """The file :func:`export_results` writes, as bytes."""
    if format not in EXPORT_FORMATS:
        raise FuseBenchError(
            f"unknown export format {format!r}; valid: {', '.join(EXPORT_FORMATS)}"
        )
    results = load_results(run_dir)
    if format == "csv":
        text: str = results.to_csv(index=False, na_rep="nan")
        return text.encode()
    if format == "json":
        # pandas' to_json rounds to 10 digits; the records keep every bit
        records = results.astype(object).where(results.notna(), None).to_dict(orient="records")
        return (json.dumps(records, indent=1) + "\n").encode()
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise FuseBenchError(
            "Parquet export needs pyarrow: pip install 'fusebench[parquet]'"
        ) from None
    buffer = io.BytesIO()
    results.to_parquet(buffer, index=False)
    return buffer.getvalue()


def run_info(run_dir: str | Path) -> str:
    """A readable account of every run in ``run_dir``: provenance, timings, outcomes, failures."""
    with ResultStore(run_dir, create=False) as store:
        runs = store.runs()
        if not runs:
            raise FuseBenchError(f"{run_dir}: the store holds no run yet")
        lines = [f"run directory {run_dir} ({len(runs)} run(s))"]
        for run in runs:
            details = json.loads(run["provenance"] or "{}")
            summary = store.task_summary(run["run_id"])
            versions = ", ".join(
                f"{name} {version}"
                for name, version in details.get("dependencies", {}).items()
                if version
            )
            scores = summary["scores"]
            tasks = summary["tasks"]
            lines += [
                "",
                f"run {run['run_id']}: {run['status']}, {run['started_at']} → "
                f"{run['finished_at'] or '(not finished)'}",
                f"  suite {run['suite_name']} ({run['suite_source']}), sha256 {run['suite_hash']}",
                f"  fusebench {run['fusebench_version']}; python {details.get('python', '?')}; "
                f"{details.get('platform', '?')}; host {details.get('host', '?')}, "
                f"{details.get('cpus', '?')} CPU(s)",
                f"  dependencies: {versions}",
                f"  scheduler {run['scheduler']}, {run['workers']} worker(s)",
                f"  tasks computed: {sum(tasks.values())} ({tasks.get('ok', 0)} ok, "
                f"{tasks.get('failed', 0)} failed), {summary['task_seconds_total']:.2f} s of "
                f"work, slowest {summary['task_seconds_max']:.2f} s",
                f"  scores of the suite: {sum(scores.values())} ({scores.get('ok', 0)} ok, "
                f"{scores.get('failed', 0)} failed, {scores.get('pending', 0)} pending)",
            ]
            lines += [
                f"    slow: {dataset} {sample} {algorithm}: {seconds:.2f} s"
                for dataset, sample, algorithm, seconds in summary["slowest"]
            ]
            if details.get("fft"):  # runs recorded before the FFT backends have none
                lines.append(
                    f"  FFT backend: {details['fft']['backend']} {details['fft']['version']}"
                )
            if details.get("colour"):
                lines.append(f"  colour: {details['colour']}")
            plugins = details.get("plugins") or []
            if plugins:
                lines.append("  plugins that are not fusebench's own (identity, source):")
                lines += [f"    {identity_line(record)}" for record in plugins]
            recompute = details.get("recompute")
            if recompute:
                forced = "everything" if recompute is True else ", ".join(recompute)
                lines.append(f"  recomputed (--recompute): {forced}")
            for found in details.get("results", []):
                complete = sum(count == total for count, total in found["coverage"].values())
                lines.append(
                    f"  {found['where']}: {found['path']}, {len(found['coverage'])} "
                    f"method(s) ({complete} on every sample), {len(found['sha256'])} "
                    f"file(s), {len(found['stray'])} stray"
                )
            lines += [f"    problem: {problem}" for problem in details.get("result_problems", [])]
            lines += [
                f"  {skipped_line(skipped)}" for skipped in details.get("skipped_samples", [])
            ]
        registrations = store.registrations()
        if not registrations.empty:
            lines += ["", "registered sources (x_first = scale·x_source + dx; rows/columns kept):"]
            lines += [
                f"  {row.dataset} {row.sample} {row.source}: scale {row.scale:.4f}, "
                f"dx {row.dx:+.2f}, dy {row.dy:+.2f}, rows {row.crop[0]}–{row.crop[1]}, "
                f"columns {row.crop[2]}–{row.crop[3]}"
                for row in registrations.itertuples()
            ]
        failures = store.results()
        failures = failures[failures["status"] == "failed"]
        if not failures.empty:
            lines += ["", f"failed scores of the latest run ({len(failures)}):"]
            lines += [
                f"  {row.dataset} {row.sample} {row.algorithm} {row.metric}:{row.variant}: "
                f"{row.error}"
                for row in failures.head(20).itertuples()
            ]
            if len(failures) > 20:
                lines.append(f"  … and {len(failures) - 20} more (fusebench export)")
    return "\n".join(lines)
