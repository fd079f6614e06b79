"""The self-contained HTML report: contents, traceability, escaping, and a headless browser."""

import base64
import json
import os
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from fusebench.cli import main
from fusebench.images import write_image
from fusebench.reports import html as html_report
from fusebench.reports import report as report_module
from fusebench.reports.html import render_html
from fusebench.reports.report import build_report

pytestmark = pytest.mark.slow  # subprocesses, real data or whole runs

PLUGINS = (Path(__file__).parent / "plugins" / "runner_plugins.py").resolve()
CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
APT_TIMEOUT = 600

MAIN_SUITE = """
[suite]
name = "tiny"
metrics = ["rmse", "ssim", "qabf", "pblind"]

[[datasets]]
name = "bars"
size = 32

[[datasets]]
name = "multifocus"
images = ["camera"]
size = 64

[[algorithms]]
name = "average"

[[algorithms]]
name = "laplacian"
levels = 2
"""

# Labels, sample ids (from file names), errors and the suite's file name all carry markup.
EVIL_DATASET = "d<script>alert(2)</script>\"&'Ü"
EVIL_ALGORITHM = "avg \"<script>alert(3)</script>'"
ESCAPE_SUITE = """
[suite]
name = "escape"
plugins = [{plugins}]
metrics = ["pblind", "t_runner_broken", "rmse", "psnr"]

[[datasets]]
name = "folder"
label = {dataset}
root = {root}
sources = ["*/*_A.*", "*/*_B.*"]

[[datasets]]
name = "bars"
size = 16

[[algorithms]]
name = "average"
label = {algorithm}

[[algorithms]]
name = "maximum"
"""
# A file name cannot hold "/", so the sample id gets its "</script>" from the folder pattern
# "*/*_A.*", which joins the directory's and the file's captures with "/".
EVIL_DIRECTORY = "a\"b'<script>alert(1)<"
EVIL_FILE_STEM = "script>Ü"
EVIL_SAMPLE = "a\"b'<script>alert(1)</script>Ü"


# --- runs and pages ------------------------------------------------------------------------------


def run_cli(suite: Path, run_dir: Path) -> int:
    return main(["run", str(suite), "--run-dir", str(run_dir), "--quiet", "--workers", "1"])


@pytest.fixture(scope="module")
def main_page(tmp_path_factory):
    """(report, HTML file) of a small run on generated data."""
    folder = tmp_path_factory.mktemp("html-main")
    suite = folder / "tiny.toml"
    suite.write_text(MAIN_SUITE)
    assert run_cli(suite, folder / "run") == 0
    report = build_report(folder / "run")
    return report, render_html(report, folder / "report.html")


@pytest.fixture(scope="module")
def escape_page(tmp_path_factory):
    """(report, HTML file) of a run whose text is full of markup; image grids limited to 1."""
    folder = tmp_path_factory.mktemp("html-escape")
    rng = np.random.default_rng(3)
    for directory, stem in ((EVIL_DIRECTORY, EVIL_FILE_STEM), ("plain", "x")):
        for role in "AB":
            write_image(
                folder / "data" / directory / f"{stem}_{role}.png",
                rng.integers(0, 256, (16, 16)).astype(float),
                255,
            )
    suite_dir = folder / "x<script>alert(4)<"
    suite_dir.mkdir()
    suite = suite_dir / "script>.toml"  # the suite file: .../x<script>alert(4)</script>.toml
    # JSON strings are TOML basic strings (quotes escaped, non-ASCII kept)
    values = {
        key: json.dumps(str(value), ensure_ascii=False)
        for key, value in {
            "plugins": PLUGINS,
            "root": folder / "data",
            "dataset": EVIL_DATASET,
            "algorithm": EVIL_ALGORITHM,
        }.items()
    }
    suite.write_text(ESCAPE_SUITE.format(**values), encoding="utf-8")
    assert run_cli(suite, folder / "run") == 1  # t_runner_broken fails every score
    report = build_report(folder / "run")  # imports the suite's plugins (their metrics' metadata)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(html_report, "GRID_SAMPLES", 1)
        patch.setattr(report_module, "GRID_SAMPLES", 1)
        page = render_html(report, folder / "report.html")
    return report, page


class Node:
    def __init__(self, tag, attrs, parent=None):
        self.tag, self.attrs, self.parent, self.children, self.texts = tag, attrs, parent, [], []

    @property
    def text(self) -> str:
        return "".join(self.texts) + "".join(child.text for child in self.children)

    def find(self, tag=None, **attrs) -> list["Node"]:
        """Descendants with this tag and these attributes (class_: one of the classes)."""
        found = []
        for child in self.children:
            wanted_class = attrs.get("class_")
            matches = (
                (tag is None or child.tag == tag)
                and all(child.attrs.get(k) == v for k, v in attrs.items() if k != "class_")
                and (
                    wanted_class is None or wanted_class in (child.attrs.get("class") or "").split()
                )
            )
            if matches:
                found.append(child)
            found += child.find(tag, **attrs)
        return found


class TreeBuilder(HTMLParser):
    """A small DOM from html.parser (entities decoded in text and attributes)."""

    VOID = {"meta", "img", "br", "hr", "link", "input"}

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.root = self.current = Node("#document", {})

    def handle_starttag(self, tag, attrs):
        node = Node(tag, dict(attrs), self.current)
        self.current.children.append(node)
        if tag not in self.VOID:
            self.current = node

    def handle_endtag(self, tag):
        node = self.current
        while node is not self.root and node.tag != tag:
            node = node.parent
        assert node.tag == tag, f"</{tag}> closes nothing"
        self.current = node.parent

    def handle_data(self, data):
        self.current.texts.append(data)


def parse(path: Path) -> Node:
    builder = TreeBuilder()
    builder.feed(path.read_text(encoding="utf-8"))
    builder.close()
    assert builder.current is builder.root, "unclosed elements"
    return builder.root


def sections(document: Node) -> dict[str, Node]:
    return {
        node.attrs["data-dataset"]: node
        for node in document.find("section")
        if "data-dataset" in node.attrs
    }


def body_rows(table: Node) -> list[Node]:
    return table.find("tbody")[0].find("tr")


def header_texts(table: Node) -> list[str]:
    return [cell.text for cell in table.find("thead")[0].find("th")]


def plural(count: int) -> str:
    return f"{count} sample{'' if count == 1 else 's'}"


# --- static checks --------------------------------------------------------------------------------


@pytest.mark.parametrize("page", ["main_page", "escape_page"])
def test_the_page_is_self_contained_utf8(page, request):
    _, path = request.getfixturevalue(page)
    document = parse(path)
    assert document.find("meta", charset="utf-8")
    assert not document.find("link")
    assert all("src" not in script.attrs for script in document.find("script"))
    for node in document.find():
        for name in ("src", "href"):
            if name in node.attrs:
                assert node.attrs[name].startswith(("data:", "#")), node.attrs[name]
    images = document.find("img")
    assert images
    # plots are PNG, grids of (fused) images JPEG
    magic = {"image/png": b"\x89PNG\r\n\x1a\n", "image/jpeg": b"\xff\xd8\xff"}
    for image in images:
        media, data = image.attrs["src"].removeprefix("data:").split(";base64,")
        assert media == ("image/jpeg" if "fused images" in image.attrs["alt"] else "image/png")
        assert base64.b64decode(data).startswith(magic[media])


def test_provenance_and_failure_counts(main_page):
    report, path = main_page
    provenance = parse(path).find("section", id="provenance")[0]
    rows = {row.find("th")[0].text: row.find("td")[0].text for row in provenance.find("tr")}
    run = report.run
    assert rows["run id"] == str(run["run_id"]) and rows["suite"] == "tiny"
    assert rows["suite file"].endswith("tiny.toml") and rows["suite SHA-256"] == run["suite_hash"]
    assert rows["status"] == "finished" and rows["started"] == run["started_at"]
    assert rows["finished"] == run["finished_at"]
    details = report.provenance
    for key, name in (
        ("python", "Python"),
        ("platform", "platform"),
        ("host", "host"),
        ("cpus", "CPUs"),
        ("fusebench", "fusebench"),
    ):
        assert rows[name] == str(details[key])
    assert rows["scheduler"] == "local" and rows["workers"] == "1"
    assert rows["numpy"] == np.__version__ and "scipy" in rows
    failures = parse(path).find("section", id="failures")[0]
    assert f"0 failed and 0 pending of {len(report.results)} planned scores" in failures.text
    assert not failures.find("table")


def test_means_tables_are_the_report_tables_with_traceable_cells(main_page):
    report, path = main_page
    found = sections(parse(path))
    assert list(found) == [dataset.dataset for dataset in report.datasets]
    run_id = report.run["run_id"]
    for dataset in report.datasets:
        table = dataset.table
        [means] = found[dataset.dataset].find("table", class_="means")
        algorithms = list(table.means.columns)
        assert header_texts(means) == ["metric", "better", *algorithms]
        rows = body_rows(means)
        assert [row.find("th")[0].text for row in rows] == list(table.means.index)
        for row, metric in zip(rows, table.means.index):
            cells = row.find("td")
            assert cells[0].text == table.directions[metric]
            for cell, algorithm in zip(cells[1:], algorithms):
                value = table.means.loc[metric, algorithm]
                assert float(cell.attrs["data-value"]) == value  # full precision
                assert float(cell.text) == pytest.approx(value, rel=1e-3)
                assert bool(cell.find("strong")) == table.best.loc[metric, algorithm]
                assert cell.attrs["title"] == (
                    f"run {run_id} · {dataset.dataset} · mean of "
                    f"{plural(table.samples)} · {algorithm} · {metric}"
                )
                assert cell.attrs["data-run"] == str(run_id)
                assert cell.attrs["data-dataset"] == dataset.dataset
                assert cell.attrs["data-samples"] == str(table.samples)
                assert cell.attrs["data-algorithm"] == algorithm
                assert cell.attrs["data-metric"] == f"{metric}:default"
        [footer] = means.find("tfoot")[0].find("tr")
        ranks = [float(cell.attrs["data-value"]) for cell in footer.find("td")[1:]]
        assert ranks == table.mean_ranks.tolist()


def test_summary_tables_and_figures_of_each_dataset(main_page):
    report, path = main_page
    found = sections(parse(path))
    for dataset in report.datasets:
        section, summary = found[dataset.dataset], dataset.summary
        metrics, algorithms = list(summary.mean.index), list(summary.mean.columns)
        [mean_std] = section.find("table", class_="mean-std")
        cell = body_rows(mean_std)[0].find("td")[0]
        assert "±" in cell.text or summary.samples == 1  # one sample: no deviation
        assert float(cell.attrs["data-value"]) == summary.mean.iloc[0, 0]
        for css, frame, total in (
            ("ranks", summary.ranks, summary.mean_ranks),
            ("wins", summary.wins, summary.total_wins),
        ):
            [table] = section.find("table", class_=css)
            assert header_texts(table) == ["metric", *algorithms]
            assert [
                [float(c.attrs["data-value"]) for c in row.find("td")] for row in body_rows(table)
            ] == frame.astype(float).to_numpy().tolist()
            totals = table.find("tfoot")[0].find("td")
            assert [float(c.attrs["data-value"]) for c in totals] == total.astype(float).tolist()
        [friedman] = section.find("table", class_="friedman")
        overall, *per_metric = body_rows(friedman)
        assert len(per_metric) == len(metrics)
        test = summary.friedman
        statistic, p, n, k, cd = overall.find("td")
        assert (n.text, k.text) == (str(test.blocks), str(test.treatments))
        assert test.blocks == summary.samples * len(metrics)
        assert float(cd.attrs["data-value"]) == test.critical_difference
        assert float(p.attrs["data-value"]) == test.p_value
        assert cd.attrs["data-quantity"] == "Friedman critical difference"
        [spread] = section.find("table", class_="spread")
        assert [
            float(row.find("td")[0].attrs["data-value"]) for row in body_rows(spread)
        ] == pytest.approx(summary.spread.tolist(), nan_ok=True)
        [agreement] = section.find("table", class_="agreement")
        assert header_texts(agreement) == ["metric", *metrics] and len(body_rows(agreement)) == len(
            metrics
        )
        # figures: bars, CD diagram (Friedman computed), agreement, one grid per sample
        captions = [figure.find("figcaption")[0].text for figure in section.find("figure")]
        assert len(captions) == 3 + len(dataset.samples)
        assert captions[1].startswith("critical-difference diagram")
        assert all(
            caption.endswith(f"{dataset.dataset} / {sample}")
            for caption, (sample, _) in zip(captions[3:], dataset.samples)
        )
        # per-sample tables, folded away
        [details] = section.find("details")
        samples = details.find("table", class_="sample")
        assert len(samples) == len(dataset.samples)
        for table, (sample, _) in zip(samples, dataset.samples):
            cells = body_rows(table)[0].find("td")[1:]
            assert {cell.attrs["data-sample"] for cell in cells} == {sample}
            assert f"sample {sample}" in cells[0].attrs["title"]


def test_all_text_from_the_run_is_escaped(escape_page):
    report, path = escape_page
    text = path.read_text(encoding="utf-8")
    assert report.datasets[0].samples[0][0] == EVIL_SAMPLE  # the sample id came from the files
    assert "<script>alert" not in text and '</script>"' not in text
    assert text.count("<script") == 1 and text.count("</script>") == 1  # the sorting script only
    for raw in (EVIL_DATASET, EVIL_ALGORITHM, EVIL_SAMPLE, "alert(4)</script>.toml"):
        assert html_report.escape(raw) in text, raw
    assert 'data-sample="a&quot;b&#x27;&lt;script&gt;alert(1)&lt;/script&gt;Ü"' in text
    assert "Ü" in text and "&Uuml;" not in text  # UTF-8, not entities
    # the parser gives the original text back
    document = parse(path)
    assert list(sections(document)) == [EVIL_DATASET, "bars"]
    provenance = document.find("section", id="provenance")[0]
    rows = {row.find("th")[0].text: row.find("td")[0].text for row in provenance.find("tr")}
    assert rows["suite file"].endswith("x<script>alert(4)</script>.toml")


def test_failed_scores_are_listed_and_shown_as_missing(escape_page):
    report, path = escape_page
    document = parse(path)
    failures = document.find("section", id="failures")[0]
    assert f"{len(report.failures)} failed and 0 pending" in failures.text
    [table] = failures.find("table")
    assert header_texts(table) == [
        "dataset",
        "sample",
        "algorithm",
        "metric:variant",
        "status",
        "error",
    ]
    rows = body_rows(table)
    assert len(rows) == len(report.failures) == 6
    first = [cell.text for cell in rows[0].find("td")]
    assert first[:5] == [
        EVIL_DATASET,
        EVIL_SAMPLE,
        EVIL_ALGORITHM,
        "t_runner_broken:default",
        "failed",
    ]
    assert "ValueError: metric exploded" in first[5]
    for section in sections(document).values():
        [means] = section.find("table", class_="means")
        [broken] = [row for row in body_rows(means) if row.find("th")[0].text == "t_runner_broken"]
        for cell in broken.find("td")[1:]:
            assert cell.text == "—" and cell.attrs["data-value"] == "NaN"
            assert cell.attrs["title"].startswith("failed or missing · ")
            assert not cell.find("strong")


def test_infinite_values_are_shown_as_infinity(escape_page):
    _, path = escape_page
    [means] = sections(parse(path))["bars"].find("table", class_="means")
    [psnr] = [row for row in body_rows(means) if row.find("th")[0].text == "psnr"]
    maximum = psnr.find("td")[2]  # the maximum of the bars is the reference exactly
    assert maximum.attrs["data-algorithm"] == "maximum"
    assert maximum.text == "∞" and maximum.attrs["data-value"] == "Infinity"
    assert maximum.find("strong")


def test_image_grids_are_limited_and_say_so(escape_page):
    report, path = escape_page
    section = sections(parse(path))[EVIL_DATASET]
    assert len(report.datasets[0].samples) == 2
    assert "Image grids of the first 1 of 2 samples only." in section.text
    grids = [
        f for f in section.find("figure") if "sources and fused" in f.find("figcaption")[0].text
    ]
    assert len(grids) == 1


# --- in a browser ---------------------------------------------------------------------------------


def ensure_chromium() -> str | None:
    """None when Chromium and its driver are installed (apt-get if root), else why not."""
    if CHROMIUM.is_file() and CHROMEDRIVER.is_file():
        return None
    if shutil.which("apt-get") is None or os.geteuid() != 0:
        return "needs root and apt-get to install them"
    install = ["apt-get", "install", "-y", "chromium", "chromium-driver"]
    # the package lists may be missing or stale: update once, then try again
    for command in (install, ["apt-get", "update"], install):
        try:
            done = subprocess.run(
                command,
                capture_output=True,
                text=True,
                timeout=APT_TIMEOUT,
                env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"},
            )
        except subprocess.TimeoutExpired:
            return f"{' '.join(command)} took more than {APT_TIMEOUT} s"
        if command is install and done.returncode == 0:
            break
    else:
        return f"apt-get install failed: {(done.stderr or done.stdout).strip()[-300:]}"
    if CHROMIUM.is_file() and CHROMEDRIVER.is_file():
        return None
    return "apt-get installed chromium and chromium-driver, but not at these paths"


@pytest.fixture(scope="module")
def browser():
    webdriver = pytest.importorskip("selenium.webdriver")
    problem = ensure_chromium()
    if problem:
        pytest.skip(f"no headless Chromium ({CHROMIUM}, {CHROMEDRIVER}): {problem}")
    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for argument in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu"):
        options.add_argument(argument)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = webdriver.ChromeService(executable_path=str(CHROMEDRIVER))
    driver = webdriver.Chrome(options=options, service=service)
    yield driver
    driver.quit()


def open_page(driver, path: Path) -> None:
    driver.get(path.resolve().as_uri())
    assert driver.execute_script("return document.readyState") == "complete"


def column_values(table, column: int) -> list[str]:
    from selenium.webdriver.common.by import By

    return [
        row.find_elements(By.CSS_SELECTOR, "th, td")[column].get_attribute("data-value")
        or row.find_elements(By.CSS_SELECTOR, "th, td")[column].text
        for row in table.find_elements(By.CSS_SELECTOR, "tbody tr")
    ]


def assert_no_severe_log(driver) -> None:
    severe = [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]
    assert not severe, severe


def test_the_page_in_headless_chromium(browser, main_page):
    from selenium.webdriver.common.by import By

    report, path = main_page
    open_page(browser, path)
    found = browser.find_elements(By.CSS_SELECTOR, "section[data-dataset]")
    assert [section.get_attribute("data-dataset") for section in found] == [
        dataset.dataset for dataset in report.datasets
    ]
    for section, dataset in zip(found, report.datasets):
        rows = section.find_elements(By.CSS_SELECTOR, "table.means tbody tr")
        assert len(rows) == len(dataset.table.means.index)
        assert len(rows[0].find_elements(By.TAG_NAME, "td")) == 1 + len(dataset.table.means.columns)
        assert len(section.find_elements(By.CSS_SELECTOR, "table.sample")) == len(dataset.samples)
        assert len(section.find_elements(By.TAG_NAME, "table")) == 7 + len(dataset.samples)
    widths = browser.execute_script(
        "return Array.from(document.images)"
        ".map(function (i) { return i.complete ? i.naturalWidth : 0; });"
    )
    assert len(widths) == sum(3 + len(dataset.samples) for dataset in report.datasets)
    assert all(width > 0 for width in widths), widths

    # click the first algorithm's header of the first means table: ascending, then descending
    table = found[0].find_element(By.CSS_SELECTOR, "table.means")
    header = table.find_elements(By.CSS_SELECTOR, "thead th")[2]
    before = [float(value) for value in column_values(table, 2)]
    header.click()
    assert [float(value) for value in column_values(table, 2)] == sorted(before)
    assert header.get_attribute("aria-sort") == "ascending"
    header.click()
    assert [float(value) for value in column_values(table, 2)] == sorted(before, reverse=True)
    assert header.get_attribute("aria-sort") == "descending"
    # a text column sorts by its text; the mean-rank row stays at the foot
    table.find_elements(By.CSS_SELECTOR, "thead th")[0].click()
    assert column_values(table, 0) == sorted(report.datasets[0].table.means.index)
    assert table.find_element(By.CSS_SELECTOR, "tfoot th").text == "mean rank"
    assert_no_severe_log(browser)


def test_escaped_page_in_chromium_runs_no_injected_script_and_sorts_nan_last(browser, escape_page):
    from selenium.common.exceptions import NoAlertPresentException
    from selenium.webdriver.common.by import By

    report, path = escape_page
    open_page(browser, path)
    with pytest.raises(NoAlertPresentException):
        _ = browser.switch_to.alert  # reading the property raises when no alert is open
    sections_found = browser.find_elements(By.CSS_SELECTOR, "section[data-dataset]")
    assert sections_found[0].get_attribute("data-dataset") == EVIL_DATASET
    assert browser.execute_script("return document.querySelectorAll('script').length") == 1
    # bars: pblind finite, psnr with an infinity, t_runner_broken all NaN
    table = sections_found[1].find_element(By.CSS_SELECTOR, "table.means")
    header = table.find_elements(By.CSS_SELECTOR, "thead th")[3]  # "maximum"
    assert header.text == "maximum"
    values = column_values(table, 3)
    header.click()
    ascending = column_values(table, 3)
    header.click()
    descending = column_values(table, 3)
    finite = sorted((v for v in values if v != "NaN"), key=float)
    assert ascending == finite + ["NaN"] and descending == finite[::-1] + ["NaN"]
    assert "Infinity" in finite
    widths = browser.execute_script(
        "return Array.from(document.images).map(function (i) { return i.naturalWidth; });"
    )
    assert widths and all(width > 0 for width in widths)
    assert_no_severe_log(browser)
