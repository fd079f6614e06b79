"""``fusebench robustness``: metric against a known misregistration, in-process through main()."""

import io
import json
import sys

import numpy as np
import pandas as pd
import pytest

import fusebench
from fusebench.cli import main
from fusebench.studies.robustness import default_margin, misregister

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

DATASET, SIZE = "multifocus", 48  # 4 samples with a reference
ALGORITHMS = ["average", "laplacian"]
METRICS = ["ssim", "qabf"]
SHIFTS, SCALES = [0, 1, 2], [0, 2]  # scales in percent, as on the command line
STUDY = [
    DATASET,
    "-p",
    f"size={SIZE}",
    "-a",
    *ALGORITHMS,
    "-m",
    *METRICS,
    "--shifts",
    *map(str, SHIFTS),
    "--scales",
    *map(str, SCALES),
]


@pytest.fixture(scope="module")
def samples():
    return fusebench.load_dataset(DATASET, size=SIZE)


@pytest.fixture(scope="module")
def studied(tmp_path_factory):
    """(exit code, stdout, stderr, out_dir) of one default-format run."""
    out = tmp_path_factory.mktemp("robustness")
    capture = pytest.MonkeyPatch()  # capsys is function-scoped
    stdout, stderr = io.StringIO(), io.StringIO()
    capture.setattr(sys, "stdout", stdout)
    capture.setattr(sys, "stderr", stderr)
    try:
        code = main(["robustness", *STUDY, "-o", str(out)])
    finally:
        capture.undo()
    return code, stdout.getvalue(), stderr.getvalue(), out


@pytest.fixture(scope="module")
def values(studied):
    return pd.read_csv(studied[3] / "robustness.csv")


def test_writes_values_tables_and_figure(studied, samples):
    code, out, err, folder = studied
    assert code == 0, err
    names = ["robustness.csv", "robustness.md", "robustness.png", "robustness.pdf"]
    assert sorted(p.name for p in folder.iterdir()) == sorted([*names, "run"])
    assert all((folder / name).stat().st_size > 0 for name in names)
    assert out.startswith("wrote ") and all(name in out for name in names)
    tasks = len(samples) * len(SHIFTS) * len(SCALES) * len(ALGORITHMS)
    assert f"({tasks} task(s) computed into {folder / 'run'})" in out


def test_a_second_run_reads_the_stored_scores(studied, cli):
    folder = studied[3]
    before = (folder / "robustness.csv").read_bytes()
    code, out, err = cli("robustness", *STUDY, "-o", folder, "-q")
    assert code == 0, err
    assert "(0 task(s) computed" in out and (folder / "robustness.csv").read_bytes() == before


def test_csv_holds_every_value(values, samples):
    assert list(values.columns) == [
        "dataset",
        "sample",
        "shift",
        "scale",
        "algorithm",
        "metric",
        "value",
    ]
    conditions = len(SHIFTS) * len(SCALES)
    assert len(values) == len(samples) * conditions * len(ALGORITHMS) * len(METRICS)
    keys = ["sample", "shift", "scale", "algorithm", "metric"]
    assert not values.duplicated(keys).any()
    assert set(values["dataset"]) == {DATASET}
    assert set(values["scale"]) == {s / 100 for s in SCALES}
    assert np.isfinite(values["value"]).all()


def test_registered_values_equal_a_direct_score(values, samples):
    margin = default_margin((SIZE, SIZE), SHIFTS, [s / 100 for s in SCALES])
    crop = (slice(margin, -margin),) * 2
    registered = values[(values["shift"] == 0) & (values["scale"] == 0)]
    for sample in samples:
        for algorithm in ALGORITHMS:
            fused = fusebench.fuse(sample.sources, algorithm)[crop]
            for metric in METRICS:
                expected = fusebench.score(
                    metric,
                    fused,
                    sources=[s[crop] for s in sample.sources],
                    reference=sample.reference[crop],
                    data_range=sample.data_range,
                )
                got = registered[
                    (registered["sample"] == sample.id)
                    & (registered["algorithm"] == algorithm)
                    & (registered["metric"] == metric)
                ]["value"]
                assert got.item() == pytest.approx(expected, abs=1e-12)


def test_every_value_matches_fusing_the_misregistered_sources(values, samples):
    sample = samples[-1]
    margin = default_margin((SIZE, SIZE), SHIFTS, [s / 100 for s in SCALES])
    crop = (slice(margin, -margin),) * 2
    registered = [source[crop] for source in sample.sources]
    mine = values[values["sample"] == sample.id]
    assert len(mine) == len(SHIFTS) * len(SCALES) * len(ALGORITHMS) * len(METRICS)
    for row in mine.itertuples():
        moved = [sample.sources[0], misregister(sample.sources[1], row.shift, row.scale)]
        fused = fusebench.fuse(moved, row.algorithm)[crop]
        expected = fusebench.score(
            row.metric,
            fused,
            sources=registered,
            reference=sample.reference[crop],
            data_range=sample.data_range,
        )
        assert row.value == pytest.approx(expected, rel=0, abs=1e-12)  # CSV round trip


def test_ssim_falls_with_shift(values):
    ssim = values[values["metric"] == "ssim"]
    for _, group in ssim.groupby(["sample", "algorithm", "scale"]):
        assert np.all(np.diff(group.sort_values("shift")["value"].to_numpy()) < 0)


def test_markdown_has_means_and_relative_drops(studied, values):
    text = (studied[3] / "robustness.md").read_text()
    assert "## ssim (higher is better)" in text and "## qabf (higher is better)" in text
    assert "a margin of 4 px" in text and "![" in text and "(robustness.png)" in text
    mean = values.groupby(["shift", "scale", "algorithm", "metric"])["value"].mean()
    registered = mean.loc[(0, 0, "laplacian", "ssim")]
    assert f"| 0 | 0 | {mean.loc[(0, 0, 'average', 'ssim')]:.4f} | {registered:.4f} |" in text
    drop = 100 * (mean.loc[(2, 0, "laplacian", "ssim")] - registered) / abs(registered)
    rows = [line for line in text.splitlines() if line.startswith("| ssim | higher | laplacian |")]
    assert len(rows) == 1 and f"| {drop:.1f} % |" in rows[0]
    assert "| shift 2 px | scale change 2 % |" in text


@pytest.mark.parametrize(
    "form, name",
    [("csv", "robustness_summary.csv"), ("json", "robustness.json"), ("latex", "robustness.tex")],
)
def test_other_formats(cli, tmp_path, samples, form, name):
    sample = samples[0].id
    code, out, err = cli(
        "robustness",
        DATASET,
        "-p",
        f"size={SIZE}",
        "--samples",
        sample,
        "-a",
        "average",
        "-m",
        "ssim",
        "--shifts",
        "0",
        "1",
        "--scales",
        "0",
        "3",
        "-f",
        form,
        "-o",
        tmp_path,
        "--quiet",
    )
    assert code == 0 and err == "", err
    assert (tmp_path / name).is_file() and (tmp_path / "robustness.png").is_file()
    values = pd.read_csv(tmp_path / "robustness.csv")
    assert set(values["sample"]) == {sample} and len(values) == 4
    text = (tmp_path / name).read_text()
    if form == "csv":
        summary = pd.read_csv(tmp_path / name)
        assert np.allclose(summary["value"], values["value"], rtol=0, atol=1e-12)
        assert summary["relative_change"].iloc[0] == 0
    elif form == "json":
        document = json.loads(text)
        margin = default_margin((SIZE, SIZE), (0, 1), (0, 0.03))
        assert document["samples"] == [sample] and document["margins"] == {sample: margin}
        assert document["dataset"] == f"{DATASET}(size={SIZE})"  # as a suite labels a configuration
        assert [row["value"] for row in document["mean"]] == pytest.approx(list(values["value"]))
        assert {row["axis"] for row in document["relative_drops"]} == {"shift", "scale"}
    else:
        assert text.count(r"\begin{tabular}") == 2 and r"scale change 3 \%" in text


def test_help_explains_the_study(cli):
    code, out, _ = cli("robustness", "--help")
    text = " ".join(out.split())
    assert code == 0
    for phrase in (
        "second source",
        "registered sources",
        "reference",
        "margin",
        "default 0 1 2 3 4",
        "default 0 1 2 3",
        "in percent",
    ):
        assert phrase in text


@pytest.mark.parametrize(
    "argv, message",
    [
        (["nosuch", "-a", "average", "-m", "ssim"], "unknown dataset 'nosuch'"),
        (["bars", "-p", "size=32", "-a", "nosuch", "-m", "ssim"], "unknown algorithm 'nosuch'"),
        (["bars", "-p", "size=32", "-a", "average", "-m", "nosuch"], "unknown metric 'nosuch'"),
        (
            [
                DATASET,
                "-p",
                "size=32",
                "--samples",
                "camera/halves",
                "nope",
                "-a",
                "average",
                "-m",
                "ssim",
            ],
            "has no sample 'nope'; its 4 sample id(s): camera/halves",
        ),
        (
            ["bars", "-a", "average", "-m", "ssim", "--shifts", "0", "-1"],
            "argument --shifts: expected a non-negative number, got '-1'",
        ),
        (
            ["bars", "-a", "average", "-m", "ssim", "--scales", "-2"],
            "argument --scales: expected a non-negative number, got '-2'",
        ),
        (
            ["bars", "-a", "average", "-m", "ssim", "--shifts", "0", "1", "1"],
            "--shifts: 1.0 given more than once",
        ),
        (
            ["distortions", "-p", "size=32", "-a", "average", "-m", "ssim"],
            "has 0 source(s); the study misregisters the second source",
        ),
        (
            ["irvis", "-p", "size=32", "-a", "average", "-m", "ssim"],
            "has no reference, which the reference metric(s) ssim need",
        ),
        (["bars", "-a", "average", "-m", "ssim", "-f", "html"], "unknown format 'html'"),
    ],
)
def test_errors_exit_2_with_a_message(cli, tmp_path, argv, message):
    out = tmp_path / "out"
    code, _, err = cli("robustness", *argv, "-o", out)
    assert code == 2
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_missing_output_is_a_usage_error(cli):
    code, _, err = cli("robustness", "bars", "-a", "average", "-m", "ssim")
    assert code == 2 and "the following arguments are required: --output/-o" in err
