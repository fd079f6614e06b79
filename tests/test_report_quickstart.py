"""The quickstart's reports: every figure kept, each drawn once per file, small enough to embed."""

import base64
import collections
import html
import io
import re
from pathlib import Path

import pytest
from matplotlib.figure import Figure
from PIL import Image

from fusebench.cli import main
from fusebench.reports import build_report, figures
from fusebench.reports import report as report_module

pytestmark = pytest.mark.slow  # a whole run of the quickstart suite

QUICKSTART = Path(__file__).resolve().parents[1] / "suites" / "quickstart.toml"
# The figures the reports had before they were made faster: per dataset the bar chart, the
# critical-difference diagram and the agreement heat map, and an image grid per sample (bars has
# one sample, each multifocus dataset two).
SAMPLES = (1, 2, 2)
FIGURE_FILES = sorted(
    f"dataset-{index}-{name}.{suffix}"
    for index, samples in enumerate(SAMPLES)
    for name in ("means", "cd", "agreement", *(f"sample-{i}" for i in range(samples)))
    for suffix in ("png", "pdf")
)
BUILT = {"_bar_figure": 3, "_cd_figure": 3, "_heatmap_figure": 3, "_image_grid_figure": 5}
HTML_LIMIT = 3_000_000


@pytest.fixture(scope="module")
def quickstart(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("quickstart") / "run"
    assert main(["run", str(QUICKSTART), "--run-dir", str(run_dir), "--quiet"]) == 0
    return run_dir


@pytest.fixture
def counted(monkeypatch):
    """Counts of figures built, per builder, and of draws, per figure (drawn in this process)."""
    monkeypatch.setattr(report_module, "FIGURE_PROCESSES", 1)
    built, drawn = collections.Counter(), collections.Counter()
    for name in BUILT:
        build = getattr(figures, name)

        def counting(*args, name=name, build=build, **options):
            built[name] += 1
            return build(*args, **options)

        monkeypatch.setattr(figures, name, counting)
    draw = Figure.draw

    def counting_draws(fig, renderer):
        drawn[id(fig)] += 1
        return draw(fig, renderer)

    monkeypatch.setattr(Figure, "draw", counting_draws)
    return built, drawn


def test_markdown_has_every_figure_built_once_and_drawn_once_per_file(
    quickstart, tmp_path, counted
):
    built, drawn = counted
    assert main(["report", str(quickstart), "-o", str(tmp_path / "report.md")]) == 0
    assert sorted(path.name for path in (tmp_path / "report_figures").iterdir()) == FIGURE_FILES
    assert built == BUILT
    # the PNG and the PDF: no layout pass, no second rendering of a file
    assert list(drawn.values()) == [2] * sum(BUILT.values())


def test_html_has_every_figure_compact_at_the_resolution_set(quickstart, tmp_path, counted):
    built, drawn = counted
    path = tmp_path / "report.html"
    assert main(["report", str(quickstart), "--format", "html", "-o", str(path)]) == 0
    assert path.stat().st_size < HTML_LIMIT
    assert built == BUILT and list(drawn.values()) == [1] * sum(BUILT.values())

    report = build_report(quickstart)
    expected = []
    for dataset in report.datasets:
        name, alpha = dataset.dataset, dataset.summary.friedman.alpha
        expected += [
            f"mean scores ± std, {name}",
            f"critical-difference diagram (Nemenyi, α = {alpha:g}), {name}",
            f"agreement between metrics (Kendall's τ), {name}",
            *(f"sources and fused images, {name} / {sample}" for sample, _ in dataset.samples),
        ]
    found = re.findall(
        r'<img src="data:(image/\w+);base64,([^"]+)" alt="([^"]*)">', path.read_text()
    )
    assert [html.unescape(alt) for _, _, alt in found] == expected

    bars = report.datasets[1]
    bar_inches = figures._bar_figure(
        bars.summary.mean, bars.summary.std, bars.dataset, dict(bars.table.directions)
    ).get_size_inches()
    for media, data, alt in found:
        with Image.open(io.BytesIO(base64.b64decode(data))) as image:
            if alt.startswith("sources and fused images"):
                # grey JPEG, every 256-pixel image at its own size, four to a row
                assert (media, image.format, image.mode) == ("image/jpeg", "JPEG", "L")
                assert image.width == round(4 * (256 + 2 * figures.PAD * figures.PNG_DPI))
            else:
                assert (media, image.format) == ("image/png", "PNG")
                assert image.mode in ("L", "P")  # grey or a palette, never 24-bit RGB
            if alt == f"mean scores ± std, {bars.dataset}":
                assert image.size == pytest.approx(tuple(bar_inches * figures.PNG_DPI), abs=1)


def test_figures_drawn_in_parallel_are_those_drawn_one_by_one(quickstart, tmp_path, monkeypatch):
    """The forked processes that draw the figures write exactly what one process would."""
    written = {}
    for processes in (1, 2):
        monkeypatch.setattr(report_module, "FIGURE_PROCESSES", processes)
        folder = tmp_path / str(processes)
        assert main(["report", str(quickstart), "-f", "html", "-o", str(folder / "r.html")]) == 0
        assert main(["report", str(quickstart), "-o", str(folder / "r.md")]) == 0
        figures_folder = folder / "r_figures"
        written[processes] = {
            "html": (folder / "r.html").read_bytes(),
            **{path.name: path.read_bytes() for path in figures_folder.glob("*.png")},
        }
    assert sorted(written[2]) == sorted(written[1]) and len(written[1]) == 1 + len(SAMPLES) * 3 + 5
    assert written[2] == written[1]
