"""Validating metrics against subjective scores: ``graded_distortions``, ``subjective_study``, the
renderers and ``fusebench subjective``."""

import dataclasses
import json
import re
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest

import fusebench
from fusebench.bench import ResultStore
from fusebench.datasets.graded import LADDERS, LEVELS
from fusebench.errors import ParameterError
from fusebench.images import write_image
from fusebench.registry import DATASETS
from fusebench.reports.subjective import evaluate
from fusebench.reports.validation import SYNTHETIC_BANNER, validation_html, validation_markdown
from fusebench.studies.subjective import subjective_study

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

SMALL = {"images": ("camera", "coins"), "size": 64, "types": ("gaussian_blur", "jpeg")}
SMALL_ARGS = ["-p", "images=camera,coins", "-p", "size=64", "-p", "types=gaussian_blur,jpeg"]
BOOTSTRAP = 20
B1_ROWS = ("CORR (PLCC)", "SROCC", "KROCC", "RMSE", "OR")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """One run directory for the small graded set: only its first use computes."""
    return tmp_path_factory.mktemp("subjective") / "run"


@pytest.fixture(scope="module")
def validation(run_dir):
    return subjective_study(
        "graded_distortions",
        ["rmse", "ssim"],
        params=SMALL,
        run_dir=run_dir,
        workers=1,
        n_bootstrap=BOOTSTRAP,
        progress=False,
    )


def small_command(cli, run_dir, *more):
    return cli(
        "subjective",
        "graded_distortions",
        "--metrics",
        "rmse",
        "ssim",
        *SMALL_ARGS,
        "--run-dir",
        run_dir,
        "--workers",
        1,
        "--bootstrap",
        BOOTSTRAP,
        "--quiet",
        *more,
    )


# --- graded_distortions ---------------------------------------------------------------------------


def test_graded_distortions_is_deterministic_complete_and_synthetic():
    first = fusebench.load_dataset("graded_distortions", **SMALL)
    second = fusebench.load_dataset("graded_distortions", **SMALL)
    assert DATASETS.get("graded_distortions").meta["has_reference"]
    assert [sample.id for sample in first] == [
        f"{image}/{kind}/{level}"
        for image in SMALL["images"]
        for kind in SMALL["types"]
        for level in range(1, LEVELS + 1)
    ]
    for a, b in zip(first, second):
        assert a.sources == [] and list(a.meta["candidates"]) == ["distorted"]
        assert a.reference.shape == (64, 64)
        np.testing.assert_array_equal(
            a.meta["candidates"]["distorted"], b.meta["candidates"]["distorted"]
        )
        assert a.meta["score"] == b.meta["score"] and 0 <= a.meta["score"] <= 100
        assert a.meta["score_std"] > 0 and a.meta["synthetic"] is True
        assert a.meta["parameter"] == LADDERS[a.meta["distortion"]][a.meta["level"] - 1]
    reseeded = fusebench.load_dataset("graded_distortions", **SMALL, seed=1)
    assert [s.meta["score"] for s in reseeded] != [s.meta["score"] for s in first]


def test_graded_scores_rise_with_the_level_on_average_per_type():
    samples = fusebench.load_dataset("graded_distortions")
    assert len(samples) == LEVELS * 4 * 5  # levels × default types × default images
    frame = pd.DataFrame(
        [
            {"distortion": s.meta["distortion"], "level": s.meta["level"], "score": s.meta["score"]}
            for s in samples
        ]
    )
    means = frame.groupby(["distortion", "level"])["score"].mean().unstack()
    assert sorted(means.index) == sorted(LADDERS)
    assert (np.diff(means.to_numpy(), axis=1) > 0).all(), means


def test_graded_distortions_rejects_unknown_or_repeated_types():
    for types in (("blur",), ("jpeg", "jpeg"), ()):
        with pytest.raises(ParameterError, match="types must be distinct names"):
            fusebench.load_dataset("graded_distortions", types=types)


# --- subjective_study -----------------------------------------------------------------------------


def test_subjective_study_evaluates_the_stored_values(validation, run_dir):
    assert list(validation.evaluations) == ["rmse", "ssim"] and validation.synthetic
    assert validation.samples == 20 and validation.run_dir == run_dir
    with ResultStore(run_dir) as store:
        stored = store.results()
    samples = {s.id: s for s in fusebench.load_dataset("graded_distortions", **SMALL)}
    for metric in ("rmse", "ssim"):
        rows = stored[stored["metric"] == metric]
        assert len(rows) == 20 and (rows["status"] == "ok").all()
        expected = evaluate(
            rows["value"],
            [samples[s].meta["score"] for s in rows["sample"]],
            [samples[s].meta["score_std"] for s in rows["sample"]],
            seed=0,
            n_bootstrap=BOOTSTRAP,
        )
        result = validation.evaluations[metric]
        for criterion in ("plcc", "srocc", "krocc", "rmse", "outlier_ratio"):
            assert result[criterion] == pytest.approx(expected[criterion], nan_ok=True)
        assert result["ci"] == expected["ci"] and result["n"] == 20
        pairs = validation.data[validation.data["metric"] == metric]
        assert list(pairs["sample"]) == list(rows["sample"])
    first = samples["camera/jpeg/3"]
    value = validation.data.query("metric == 'ssim' and sample == 'camera/jpeg/3'")["value"].item()
    assert value == pytest.approx(
        fusebench.score("ssim", first.meta["candidates"]["distorted"], reference=first.reference)
    )


def test_a_second_validation_computes_nothing(validation, run_dir):
    again = subjective_study(
        "graded_distortions",
        ["rmse", "ssim"],
        params=SMALL,
        run_dir=run_dir,
        workers=1,
        n_bootstrap=BOOTSTRAP,
        progress=False,
    )
    assert again.summary.tasks_total == 20 and again.summary.tasks_computed == 0
    assert again.evaluations["ssim"]["plcc"] == validation.evaluations["ssim"]["plcc"]


def test_renderers_escape_and_embed(validation, tmp_path):
    hostile = dataclasses.replace(validation, dataset="<script>alert(1)</script> & co")
    page = validation_html(hostile, tmp_path / "page.html").read_text(encoding="utf-8")
    assert "<script>" not in page and "&lt;script&gt;alert(1)&lt;/script&gt; &amp; co" in page
    assert "\\<script\\>" in validation_markdown(hostile)
    real = dataclasses.replace(validation, synthetic=False)
    assert SYNTHETIC_BANNER not in validation_markdown(real)


# --- fusebench subjective -------------------------------------------------------------------------


def test_markdown_on_stdout_and_in_a_file_with_figures(cli, validation, run_dir, tmp_path):
    code, out, err = small_command(cli, run_dir)
    assert code == 0 and err == "", err
    assert f"**{SYNTHETIC_BANNER}.**" in out
    header = next(line for line in out.splitlines() if line.startswith("| criterion"))
    assert header.split("|")[2:4] == [" rmse ", " ssim "]
    for label in B1_ROWS:
        row = next(line for line in out.splitlines() if line.startswith(f"| {label} |"))
        assert len(row.split("|")) == 5  # criterion, rmse, ssim between the outer bars
    plcc = f"{validation.evaluations['ssim']['plcc']:.3f}"
    assert plcc in next(line for line in out.splitlines() if line.startswith("| CORR (PLCC)"))
    assert "0 of 20 task(s) computed now" in out

    target = tmp_path / "b1.md"
    code, out, err = small_command(cli, run_dir, "-o", target)
    assert code == 0 and out == f"wrote {target}\n"
    text = target.read_text(encoding="utf-8")
    for index in range(2):
        for suffix in (".png", ".pdf"):
            assert (tmp_path / "b1_figures" / f"scatter-{index}{suffix}").is_file()
        assert f"(b1_figures/scatter-{index}.png)" in text


class _Page(HTMLParser):
    """Tags, image sources and text of an HTML page."""

    def __init__(self):
        super().__init__()
        self.tags, self.sources, self.text = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        attributes = dict(attrs)
        for name in ("src", "href"):
            if name in attributes:
                self.sources.append(attributes[name])

    def handle_data(self, data):
        self.text.append(data)


def test_json_csv_latex_and_html_outputs_parse(cli, validation, run_dir, tmp_path):
    outputs = {}
    for form in ("json", "csv", "latex", "html"):
        outputs[form] = tmp_path / f"b1.{form}"
        code, out, err = small_command(cli, run_dir, "--format", form, "-o", outputs[form])
        assert code == 0 and err == "", err

    document = json.loads(outputs["json"].read_text(encoding="utf-8"))
    assert document["synthetic"] is True and document["banner"] == SYNTHETIC_BANNER
    assert list(document["metrics"]) == ["rmse", "ssim"] and document["samples"] == 20
    ssim = document["metrics"]["ssim"]
    assert ssim["criteria"]["PLCC"]["value"] == pytest.approx(
        validation.evaluations["ssim"]["plcc"]
    )
    assert ssim["fit"]["model"] == validation.evaluations["ssim"]["fit"].model
    assert len(document["data"]) == 40 and set(document["data"][0]) == {
        "sample",
        "metric",
        "value",
        "score",
        "score_std",
    }

    frame = pd.read_csv(outputs["csv"])
    assert len(frame) == 2 * 5 and set(frame["criterion"]) == {
        "PLCC",
        "SROCC",
        "KROCC",
        "RMSE",
        "OR",
    }
    assert frame["synthetic"].all()
    srocc = frame.query("metric == 'rmse' and criterion == 'SROCC'")["value"].item()
    assert srocc == pytest.approx(validation.evaluations["rmse"]["srocc"])
    assert set(json.loads(frame["parameters"].iloc[0])) <= {
        "beta1",
        "beta2",
        "beta3",
        "beta4",
        "beta5",
        "slope",
        "intercept",
    }

    latex = outputs["latex"].read_text(encoding="utf-8")
    assert latex.count(r"\begin{table}") == latex.count(r"\end{table}") == 2
    assert latex.count(r"\toprule") == latex.count(r"\bottomrule") == 2
    assert "SYNTHETIC opinion scores --- for exercising the machinery only" in latex
    body = latex.split(r"\midrule")[1].split(r"\bottomrule")[0].strip().splitlines()
    assert [line.split(" & ")[0] for line in body] == list(B1_ROWS)
    assert all(line.count("&") == 2 and line.endswith(r"\\") for line in body)
    assert latex.count("{") == latex.count("}")

    page = _Page()
    page.feed(outputs["html"].read_text(encoding="utf-8"))
    assert page.tags.count("img") == 2
    assert page.sources and all(src.startswith("data:image/png;base64,") for src in page.sources)
    assert "script" not in page.tags and "link" not in page.tags
    text = "".join(page.text)
    assert SYNTHETIC_BANNER in text and all(label in text for label in B1_ROWS)


CSV_ROWS = [
    ("dist/a1.png", "refs/a.png", 10, 0.0),
    ("dist/a2.png", "refs/a.png", 35, 1.5),
    ("dist/a3.png", "refs/a.png", 70, 3.0),
    ("dist/b1.png", "refs/b.png", 15, 0.0),
    ("dist/b2.png", "refs/b.png", 45, 2.0),
    ("dist/b3.png", "refs/b.png", 80, 4.0),
]


def test_a_csv_dataset_through_the_command(cli, tmp_path):
    """subjective_csv with --root: real (not synthetic) scores with standard deviations."""
    rng = np.random.default_rng(5)
    references = {
        name: np.round(rng.uniform(0, 255, (24, 24))) for name in ("refs/a.png", "refs/b.png")
    }
    for name, image in references.items():
        write_image(tmp_path / "data" / name, image)
    lines = ["distorted,reference,score,std"]
    for distorted, reference, score, blur in CSV_ROWS:
        image = references[reference] + rng.normal(0, 1 + blur * 8, (24, 24))
        write_image(tmp_path / "data" / distorted, np.clip(np.round(image), 0, 255))
        lines.append(f"{distorted},{reference},{score},{2 + blur}")
    (tmp_path / "data" / "scores.csv").write_text("\n".join(lines) + "\n")

    code, out, err = cli(
        "subjective",
        "subjective_csv",
        "--root",
        tmp_path / "data",
        "--metrics",
        "rmse",
        "ssim",
        "--run-dir",
        tmp_path / "run",
        "--workers",
        1,
        "--bootstrap",
        BOOTSTRAP,
        "--quiet",
        "--format",
        "json",
    )
    assert code == 0 and err == "", err
    document = json.loads(out)
    assert document["synthetic"] is False and document["banner"] is None
    assert document["samples"] == 6 and document["dataset"] == "subjective_csv"
    rmse = document["metrics"]["rmse"]
    assert rmse["criteria"]["SROCC"]["value"] == pytest.approx(1.0)  # noise grows with the score
    assert rmse["criteria"]["OR"]["value"] is not None  # the std column defines it
    assert [row["sample"] for row in document["data"][:6]] == [row[0] for row in CSV_ROWS]

    code, out, err = cli(
        "subjective",
        "subjective_csv",
        "--root",
        tmp_path / "data",
        "--metrics",
        "rmse",
        "--run-dir",
        tmp_path / "run",
        "--workers",
        1,
        "--bootstrap",
        0,
        "--quiet",
    )
    assert code == 0 and SYNTHETIC_BANNER not in out and "0 of 6 task(s) computed now" in out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["bars", "--metrics", "ssim"], "dataset bars has no subjective scores (meta['score'])"),
        (
            ["graded_distortions", "--metrics", "qabf", *SMALL_ARGS],
            "metric qabf (blind) applies to no sample of graded_distortions",
        ),
        (["graded_distortions", "--metrics", "nosuch"], "unknown metric 'nosuch'"),
        (
            ["graded_distortions", "--metrics", "ssim", "-p", "types=blur"],
            "types must be distinct names",
        ),
        (["subjective_csv", "--metrics", "ssim"], "no root folder given"),
        (["graded_distortions", "--metrics", "ssim", "--root", "."], "takes no root"),
        (
            ["graded_distortions", "--metrics", "ssim", "--format", "pdf"],
            "unknown report format 'pdf'",
        ),
        (
            ["graded_distortions", "--metrics", "ssim", "--format", "html"],
            "--format html needs -o FILE",
        ),
    ],
)
def test_errors_are_one_line(cli, tmp_path, argv, fragment):
    code, out, err = cli("subjective", *argv, "--run-dir", tmp_path / "run", "--quiet")
    assert code == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("fusebench: error: ") and fragment in lines[0], (
        err
    )
    assert not (tmp_path / "run").exists()  # nothing ran


def test_option_values_are_checked(cli, tmp_path):
    for option, value in (("--bootstrap", "-1"), ("--seed", "x"), ("--workers", "0")):
        code, _, err = cli("subjective", "graded_distortions", "--metrics", "ssim", option, value)
        assert code == 2 and re.search(rf"{option}.*expected a", err), err
