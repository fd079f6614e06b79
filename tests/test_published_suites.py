"""The published-table suites end to end, on one pair of each benchmark's checkout (a mini checkout
of links), against the benchmark's own values."""

import os
from pathlib import Path

import pandas as pd
import pytest
from published import mefb_table, vifb_values

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

SUITES = Path(__file__).resolve().parents[1] / "suites"
RESAVED = {"SwinFusion", "YDTR"}  # VIFB's files of these were re-saved after VIFB scored them


def mini_checkout(checkout: Path, target: Path, inputs: list[str], fused: list[str]) -> Path:
    """``target`` with links to some input folders/files and fused images of ``checkout``."""
    for relative in inputs + fused:
        link = target / relative
        link.parent.mkdir(parents=True, exist_ok=True)
        os.symlink(checkout / relative, link)
    return target


def five_digits(value: float) -> float:
    return float(f"{value:.5g}")


def test_vifb_published_suite_on_one_pair(shared_data, tmp_path, cli):
    checkout = shared_data / "VIFB-checkout"
    fused = sorted(
        p.relative_to(checkout).as_posix()
        for p in (checkout / "output/fused_images").glob("manWalking_*.jpg")
    )
    root = mini_checkout(
        checkout, tmp_path / "VIFB", ["input/VI/manWalking.jpg", "input/IR/manWalking.jpg"], fused
    )
    code, out, err = cli(
        "run",
        SUITES / "vifb-published.toml",
        "--root",
        root,
        "--run-dir",
        tmp_path / "run",
        "-j",
        "2",
        "-q",
    )
    assert code == 0, err
    results = pd.read_csv(tmp_path / "run/results.csv")
    assert results["metric_label"].nunique() == 13 and results["algorithm"].nunique() == 25
    for label, rows in results.groupby("metric_label"):
        published = vifb_values(checkout, label)
        kept = rows[~rows["algorithm"].isin(RESAVED)]
        equal = [
            five_digits(row.value) == published["manWalking", row.algorithm]
            for row in kept.itertuples()
        ]
        assert all(equal), (label, kept[[not e for e in equal]])


# known gap (docs/metrics.md): Qc's MATLAB round-off in flat saturated windows cannot be
# reproduced without MATLAB
MEFB_KNOWN_GAPS = {"Qc"}


@pytest.fixture(scope="module")
def mefb_chair(shared_data, tmp_path_factory):
    """MEFB's pair Chair (odd-sized, colour) through suites/mefb-published.toml."""
    from fusebench import cli

    subset = shared_data / "MEFB-subset"
    folder = tmp_path_factory.mktemp("mefb")
    fused = sorted(
        p.relative_to(subset).as_posix() for p in (subset / "output/fused_images").glob("Chair_*")
    )
    root = mini_checkout(subset, folder / "MEFB", ["input/Chair"], fused)
    code = cli.main(
        [
            "run",
            str(SUITES / "mefb-published.toml"),
            "--root",
            str(root),
            "--run-dir",
            str(folder / "run"),
            "-j",
            "2",
            "-q",
        ]
    )
    assert code == 0
    results = pd.read_csv(folder / "run/results.csv")
    _, table = mefb_table(subset)
    results["published"] = [
        table["Chair", row.algorithm, row.metric_label] for row in results.itertuples()
    ]
    results["relative"] = abs(results["value"] - results["published"]) / abs(results["published"])
    return results


def test_mefb_published_suite_on_one_pair(mefb_chair):
    assert mefb_chair["metric_label"].nunique() == 20 and mefb_chair["algorithm"].nunique() == 21
    exact = mefb_chair[~mefb_chair["metric_label"].isin(MEFB_KNOWN_GAPS)]
    # the table's 5 significant digits: half a unit of the 5th digit is at most 5e-5 relative
    assert (exact["relative"] <= 5e-5).all(), exact[exact["relative"] > 5e-5]


@pytest.mark.xfail(
    strict=True, reason="Qc: MATLAB round-off in flat saturated windows (up to 0.8 %)"
)
def test_mefb_known_gaps_on_one_pair(mefb_chair):
    gaps = mefb_chair[mefb_chair["metric_label"].isin(MEFB_KNOWN_GAPS)]
    assert (gaps["relative"] <= 1e-3).all()
