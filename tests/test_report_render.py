"""Reports of a real run as Markdown, LaTeX, CSV and JSON: values, marks, failures, escaping."""

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fusebench.bench import load_results
from fusebench.cli import main
from fusebench.reports import (
    build_report,
    render_csv,
    render_json,
    render_latex,
    render_markdown,
    summary_frame,
)

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

PLUGINS = Path(__file__).parent / "plugins" / "runner_plugins.py"

SUITE = f"""
[suite]
name = "report-test"
plugins = ["{PLUGINS}"]
metrics = ["rmse", "ssim", "psnr", "qabf"]

[[datasets]]
name = "bars"
size = 32

[[datasets]]
name = "multifocus"
images = ["camera", "ascent"]
size = 64

[[algorithms]]
name = "average"

[[algorithms]]
name = "laplacian"
levels = 2

[[algorithms]]
name = "maximum"

[[algorithms]]
name = "t_runner_fault"
mode = "raise"  # the default: the label is the bare name
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    suite = folder / "suite.toml"
    suite.write_text(SUITE)
    assert (
        main(["run", str(suite), "--run-dir", str(folder / "run"), "--quiet", "--workers", "1"])
        == 1
    )
    return folder / "run"


def store_means(run_dir):
    results = load_results(run_dir)
    return results.groupby(["dataset", "metric", "algorithm"])["value"].agg(
        lambda values: values.mean(skipna=False)
    )


def markdown_tables(text):
    """dataset → {metric: [cells]} of each dataset's first (thesis-layout) table."""
    tables, dataset, in_table = {}, None, False
    for line in text.splitlines():
        heading = re.match(r"## (\S+) \(\d+ samples?\)", line)
        if heading:
            dataset, in_table = heading[1].replace("\\", ""), True
            tables[dataset] = {}
        elif (
            dataset
            and in_table
            and line.startswith("| ")
            and not line.startswith("| metric")
            and not line.startswith("| ---")
        ):
            cells = [c.strip() for c in line.strip("|").split("|")]
            tables[dataset][cells[0].replace("\\", "")] = cells[2:]
        elif dataset and in_table and tables[dataset] and not line.startswith("|"):
            in_table = False
    return tables


def test_markdown_tables_hold_the_store_values_exactly(run_dir):
    report = build_report(run_dir)
    text = render_markdown(report, digits=None)
    means = store_means(run_dir)
    tables = markdown_tables(text)
    assert set(tables) == {"bars", "multifocus"}
    for dataset, rows in tables.items():
        algorithms = list(
            report.datasets[[d.dataset for d in report.datasets].index(dataset)].table.means.columns
        )
        assert algorithms == ["average", "laplacian(levels=2)", "maximum", "t_runner_fault"]
        for metric in ("rmse", "ssim", "psnr", "qabf"):
            cells = [cell.strip("*") for cell in rows[metric]]
            for algorithm, cell in zip(algorithms, cells):
                expected = means[dataset, metric, algorithm]
                if np.isnan(expected):
                    assert cell == "—"  # the failed configuration: missing, never 0
                else:
                    assert float(cell) == expected


def test_best_marks_follow_each_metric_direction(run_dir):
    tables = markdown_tables(render_markdown(build_report(run_dir), digits=None))
    means = store_means(run_dir)
    for dataset, rows in tables.items():
        for metric, pick in (("rmse", min), ("ssim", max), ("qabf", max)):
            values = means[dataset, metric].dropna()
            marked = [cell for cell in rows[metric] if cell.startswith("**")]
            assert [float(cell.strip("*")) for cell in marked] == [pick(values)]
    # bars: the maximum is the reference itself, so its PSNR is inf and it is best
    assert tables["bars"]["psnr"][2] == "**inf**"


def test_rounded_tables_round_the_store_values(run_dir):
    tables = markdown_tables(render_markdown(build_report(run_dir), digits=4))
    means = store_means(run_dir)
    for metric, cells in tables["multifocus"].items():
        if metric == "mean rank":
            continue
        for algorithm, cell in zip(["average", "laplacian(levels=2)", "maximum"], cells):
            value = means["multifocus", metric, algorithm]
            decimals = len(cell.strip("*").split(".")[1])
            assert float(cell.strip("*")) == round(value, decimals)


def test_markdown_summaries_and_failures(run_dir):
    report = build_report(run_dir)
    text = render_markdown(report)
    assert "### Mean ± standard deviation over samples" in text
    assert "Friedman test over" in text and "Nemenyi critical difference" in text
    assert "Kendall's τ" in text and "### Per sample" in text
    assert "#### camera/halves" in text and "#### ascent/halves" in text
    failures = report.failures
    assert len(failures) == 2 * 4 + 1 * 4 and set(failures["status"]) == {"failed"}
    assert f"## Failed or missing scores ({len(failures)})" in text
    assert "RuntimeError: deliberate failure" in text
    assert f"Run {report.run['run_id']} of {run_dir}" in text.replace("\\", "")


def test_latex_is_a_booktabs_table_per_dataset(run_dir):
    text = render_latex(build_report(run_dir))
    assert text.count(r"\begin{tabular}{llrrrr}") == 2
    for command in (r"\toprule", r"\midrule", r"\bottomrule", r"\end{table}"):
        assert text.count(command) >= 2
    assert r"t\_runner\_fault" in text and "--" in text
    assert text.count("{") == text.count("}")
    assert re.search(r"rmse & lower & [^\n]*\\textbf\{", text)
    if shutil.which("pdflatex") is None:
        pytest.skip("no pdflatex: the string checks above stand in for a compile")
    document = (
        "\\documentclass{article}\\usepackage{booktabs}\\usepackage[utf8]{inputenc}"
        "\\begin{document}\n" + text + "\\end{document}\n"
    )
    folder = run_dir.parent / "latex"
    folder.mkdir(exist_ok=True)
    (folder / "report.tex").write_text(document)
    done = subprocess.run(
        ["pdflatex", "-interaction=nonstopmode", "report.tex"],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout[-2000:]


def test_csv_and_json_carry_full_precision(run_dir):
    report = build_report(run_dir)
    means = store_means(run_dir)
    frame = pd.read_csv(pd.io.common.StringIO(render_csv(report)))
    assert len(frame) == len(summary_frame(report)) == 2 * 4 * 4
    for row in frame.itertuples():
        expected = means[row.dataset, row.metric, row.algorithm]
        assert (np.isnan(row.mean) and np.isnan(expected)) or row.mean == expected
    document = json.loads(render_json(report))
    bars = next(d for d in document["datasets"] if d["dataset"] == "bars")
    assert bars["mean"]["rmse"]["average"] == means["bars", "rmse", "average"]
    assert bars["mean"]["rmse"]["t_runner_fault"] is None
    assert bars["directions"]["rmse"] == "lower"
    assert document["run"]["run_id"] == report.run["run_id"]
    assert len(document["failures"]) == len(report.failures)


def test_report_command_writes_markdown_with_figures(run_dir, tmp_path, capsys):
    output = tmp_path / "out" / "report.md"
    assert main(["report", str(run_dir), "-o", str(output)]) == 0
    text = output.read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) >= 2 * 3  # per dataset: means, CD diagram, agreement (+ image grids)
    for link in links:
        png = output.parent / link
        assert png.is_file() and png.with_suffix(".pdf").is_file()
    assert any("-sample-" in link for link in links)  # the image grids


def test_surface_views_are_drawn_for_toy_samples_when_asked(run_dir, tmp_path):
    from fusebench.reports.report import report_figures

    report = build_report(run_dir, surfaces=True)
    drawn = [
        paths
        for figures in report_figures(report, tmp_path, pdf=False)
        for kind, caption, paths in figures
        if caption.startswith("surface views")
    ]
    assert len(drawn) == 1 + 2  # bars (32 px) and both multifocus samples (64 px)
    assert all(paths[0].is_file() for paths in drawn)


def test_report_command_errors(run_dir, tmp_path, capsys):
    assert main(["report", str(run_dir), "--format", "docx"]) == 2
    assert "unknown report format 'docx'" in capsys.readouterr().err
    assert main(["report", str(run_dir), "--format", "html"]) == 2
    assert "needs -o" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == 2
    assert "no run here" in capsys.readouterr().err
    assert main(["report", str(run_dir), "--format", "csv"]) == 0
    assert capsys.readouterr().out.startswith("dataset,samples,metric,direction,algorithm,mean")
