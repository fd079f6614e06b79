"""Report figures: files written, reproducible bytes, CD groups, fixed grey scale, literal text,
fixed grids with room for their labels, one draw per file, compact raster files."""

import io
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from fusebench.errors import InputError, ParameterError
from fusebench.reports import figures
from fusebench.reports.figures import (
    agreement_heatmap,
    bar_chart,
    cd_diagram,
    cd_groups,
    image_grid,
    surface_views,
)
from fusebench.reports.fixed_layout import PAD, PanelGrid, text_size
from fusebench.reports.raster import jpeg_bytes, png_bytes

# "$\frac{$" fails to parse as mathtext, so rendering it proves the text is taken literally
NASTY = ["$x$", "$\\frac{$", "<script>", "Düne/α"]

MEAN = pd.DataFrame(
    {"A": [1.0, np.nan, 3.0], "B": [2.0, np.inf, -1.0], "C": [0.5, 1.0, -np.inf]},
    index=["q", "m2", "m3"],
)
STD = pd.DataFrame(0.1, index=MEAN.index, columns=MEAN.columns)
RANKS = pd.Series({"A": 1.0, "B": 1.5, "C": 3.0, "D": 3.2})
TAU = pd.DataFrame(
    [[1.0, 0.5, np.nan], [0.5, 1.0, -0.8], [np.nan, -0.8, 1.0]],
    index=list("abc"),
    columns=list("abc"),
)
GRADIENT = np.tile(np.linspace(0, 255, 16), (12, 1))
RGB = np.dstack([GRADIENT, GRADIENT[:, ::-1], GRADIENT])

# the drawings use the labels above, so writing them proves user text is taken literally
TITLE = " ".join(NASTY)
DRAWINGS = {
    "bar_chart": lambda stem: bar_chart(
        MEAN.set_axis(NASTY[1:], axis=1),
        STD.set_axis(NASTY[1:], axis=1),
        stem,
        title=TITLE,
        directions={"q": "higher", "m3": "lower"},
    ),
    "cd_diagram": lambda stem: cd_diagram(RANKS.set_axis(NASTY), 1.0, stem, title=TITLE),
    "agreement_heatmap": lambda stem: agreement_heatmap(
        TAU.set_axis(NASTY[:3], axis=0).set_axis(NASTY[:3], axis=1), stem, title=TITLE
    ),
    "image_grid": lambda stem: image_grid(
        [(NASTY[0], GRADIENT), (NASTY[1], RGB), (NASTY[3], GRADIENT)], stem, title=TITLE
    ),
    "surface_views": lambda stem: surface_views(
        [(NASTY[1], GRADIENT[::2, ::2])], stem, title=TITLE
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(DRAWINGS))
def test_each_figure_writes_png_and_pdf_reproducibly_whatever_the_labels(tmp_path, name):
    # a dotted stem keeps its tail; missing folders are made
    first = DRAWINGS[name](tmp_path / "a" / "nested" / f"{name}.v2")
    second = DRAWINGS[name](tmp_path / "b" / name)

    png, pdf = first
    assert first == [
        tmp_path / "a" / "nested" / f"{name}.v2.png",
        tmp_path / "a" / "nested" / f"{name}.v2.pdf",
    ]
    with Image.open(png) as image:
        assert image.format == "PNG"
        assert 200 <= image.width <= 6000 and 150 <= image.height <= 6000
    assert pdf.read_bytes().startswith(b"%PDF")
    assert png.read_bytes() == second[0].read_bytes()
    assert pdf.read_bytes() == second[1].read_bytes()


@pytest.mark.parametrize(
    "cd, expected",
    [
        (1.0, [("A", "B"), ("C", "D")]),
        # A–C spans 2.0 < 2.1 but A–D spans 2.2: two overlapping maximal runs
        (2.1, [("A", "B", "C"), ("B", "C", "D")]),
        # A–D spans 2.2 < 2.5: everything is one group, and its sub-runs are not maximal
        (2.5, [("A", "B", "C", "D")]),
        # B–C differs by exactly 1.5, which is not *less* than the CD
        (1.5, [("A", "B"), ("C", "D")]),
        (0.1, []),
    ],
)
def test_cd_groups_are_the_maximal_runs_closer_than_cd(cd, expected):
    assert cd_groups(RANKS, cd) == expected


def test_cd_groups_sort_by_rank_and_leave_isolated_algorithms_out():
    ranks = pd.Series({"E": 4.0, "C": 2.5, "A": 1.0, "D": 3.9, "B": 1.2})
    assert cd_groups(ranks, 1.0) == [("A", "B"), ("D", "E")]
    # (B, C) is a run closer than 1.6, but it lies inside (A, B, C)
    assert cd_groups(ranks, 1.6) == [("A", "B", "C"), ("C", "D", "E")]


def test_cd_groups_refuse_bad_input(tmp_path):
    with pytest.raises(InputError, match="finite"):
        cd_groups(pd.Series({"A": 1.0, "B": np.nan}), 1.0)
    for cd in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ParameterError, match="critical difference"):
            cd_groups(RANKS, cd)
    with pytest.raises(InputError, match="two algorithms"):
        cd_diagram(pd.Series({"A": 1.0}), 1.0, tmp_path / "unused")


def test_cd_diagram_draws_one_thick_line_per_group():
    fig = figures._cd_figure(RANKS, 2.1, "")
    [ax] = fig.axes
    thick = [line for line in ax.lines if line.get_linewidth() == 4]
    spans = sorted([min(line.get_xdata()), max(line.get_xdata())] for line in thick)
    assert np.allclose(spans, [[0.95, 3.05], [1.45, 3.25]])
    labels = {text.get_text() for text in ax.texts}
    assert {"A (1.00)", "B (1.50)", "(3.00) C", "(3.20) D", "CD = 2.10"} <= labels


def test_bar_chart_marks_nan_and_clips_inf():
    fig = figures._bar_figure(MEAN, STD, "", {"q": "higher", "m3": "lower"})
    q, m2, m3 = fig.axes
    assert q.get_title() == "q (higher is better)" and m2.get_title() == "m2"
    assert m3.get_title() == "m3 (lower is better)"

    notes = [text.get_text() for text in m2.texts]
    assert notes.count("n/a") == 1 and notes.count("inf") == 1
    _, high = m2.get_ylim()
    assert np.isfinite(high) and high > 1.1  # above C's 1.0 + 0.1 error bar
    assert max(patch.get_height() for patch in m2.patches) == pytest.approx(high)

    assert [text.get_text() for text in m3.texts] == ["-inf"]
    low, _ = m3.get_ylim()
    assert np.isfinite(low)
    assert min(patch.get_height() for patch in m3.patches) == pytest.approx(low)


def test_bar_chart_refuses_inconsistent_input(tmp_path):
    with pytest.raises(InputError, match="std"):
        bar_chart(MEAN, STD.iloc[:2], tmp_path / "unused")
    with pytest.raises(InputError, match="negative"):
        bar_chart(MEAN, -STD, tmp_path / "unused")
    with pytest.raises(ParameterError, match="direction"):
        bar_chart(MEAN, STD, tmp_path / "unused", directions={"q": "up"})
    # a Series of directions (as in DatasetTable) is accepted
    fig = figures._bar_figure(MEAN, STD, "", pd.Series({"q": "lower"}))
    assert fig.axes[0].get_title() == "q (lower is better)"


def test_image_grid_uses_one_fixed_grey_scale():
    black, dim, white = np.zeros((8, 8)), np.full((8, 8), 40.0), np.full((8, 8), 255.0)
    orange = np.dstack([np.full((8, 8), 510.0), np.full((8, 8), 127.5), np.zeros((8, 8))])
    fig = figures._image_grid_figure(
        [("black", black), ("dim", dim), ("white", white), ("orange", orange)], 255, "", 4
    )
    grey_images = [ax.images[0] for ax in fig.axes[:3]]
    assert all((im.norm.vmin, im.norm.vmax) == (0, 255) for im in grey_images)

    # the rendered panels: a constant image would be autoscaled to a single colour otherwise
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())[..., :3].astype(float)
    means = []
    for ax in fig.axes:
        box = ax.images[0].get_window_extent()
        rows = slice(pixels.shape[0] - int(box.y1) + 3, pixels.shape[0] - int(box.y0) - 3)
        cols = slice(int(box.x0) + 3, int(box.x1) - 3)
        means.append(pixels[rows, cols].mean(axis=(0, 1)))
    assert means[0] == pytest.approx([0, 0, 0], abs=2)
    assert means[1] == pytest.approx([40, 40, 40], abs=2)
    assert means[2] == pytest.approx([255, 255, 255], abs=2)
    assert means[3] == pytest.approx([255, 127.5, 0], abs=2)  # divided by 255, then clipped


def test_image_grid_refuses_bad_images_and_parameters(tmp_path):
    with pytest.raises(InputError, match="at least one"):
        image_grid([], tmp_path / "unused")
    with pytest.raises(InputError, match="shape"):
        image_grid([("four", np.zeros((4, 4, 4)))], tmp_path / "unused")
    with pytest.raises(ParameterError, match="data_range"):
        image_grid([("g", GRADIENT)], tmp_path / "unused", data_range=0)
    with pytest.raises(ParameterError, match="columns"):
        image_grid([("g", GRADIENT)], tmp_path / "unused", columns=0)


def test_agreement_heatmap_has_a_fixed_scale_and_marks_nan(tmp_path):
    fig = figures._heatmap_figure(TAU * 0.1, "")
    ax = fig.axes[0]
    assert (ax.images[0].norm.vmin, ax.images[0].norm.vmax) == (-1, 1)
    cells = [text.get_text() for text in ax.texts]
    assert cells.count("n/a") == 2 and cells.count("0.05") == 2 and cells.count("-0.08") == 2
    with pytest.raises(InputError, match=r"\[-1, 1\]"):
        agreement_heatmap(TAU * 2, tmp_path / "unused")
    with pytest.raises(InputError, match="square"):
        agreement_heatmap(TAU.iloc[:2], tmp_path / "unused")


def test_surface_views_are_for_toy_images_only(tmp_path):
    with pytest.raises(InputError, match=r"toy.*'big' is 200×200"):
        surface_views([("small", GRADIENT), ("big", np.zeros((200, 200)))], tmp_path / "unused")
    with pytest.raises(InputError, match="grey"):
        surface_views([("rgb", RGB)], tmp_path / "unused")
    with pytest.raises(InputError, match="1×30"):
        surface_views([("line", np.zeros((1, 30)))], tmp_path / "unused")


@pytest.mark.parametrize("name", sorted(DRAWINGS))
def test_each_figure_is_drawn_once_per_file_without_a_layout_engine(tmp_path, name, monkeypatch):
    drawn = []
    draw = Figure.draw

    def counted(fig, renderer):
        assert fig.get_layout_engine() is None
        drawn.append(fig)
        return draw(fig, renderer)

    monkeypatch.setattr(Figure, "draw", counted)
    paths = DRAWINGS[name](tmp_path / name)
    assert len(paths) == 2 and len(drawn) == 2 and drawn[0] is drawn[1]


LONG = "a label much longer than any panel is wide, 60 characters of"


@pytest.mark.parametrize(
    "build",
    [
        lambda: figures._bar_figure(
            MEAN.set_axis(["A", LONG, "C"], axis=1), STD.set_axis(["A", LONG, "C"], axis=1), "", {}
        ),
        lambda: figures._heatmap_figure(
            TAU.set_axis([LONG, "b", "c"]).set_axis([LONG, "b", "c"], axis=1), LONG
        ),
        lambda: figures._cd_figure(RANKS.set_axis([LONG, "B", "C", LONG + "!"]), 1.0, LONG),
        lambda: figures._image_grid_figure([(LONG, GRADIENT), ("b", GRADIENT)], 255, "t", 4),
    ],
    ids=["bar_chart", "agreement_heatmap", "cd_diagram", "image_grid"],
)
def test_the_fixed_grids_make_room_for_long_labels(build):
    fig = build()
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    drawn = fig.get_tightbbox(canvas.get_renderer())  # inches, of what was drawn
    width, height = fig.get_size_inches()
    assert drawn.x0 >= -0.01 and drawn.y0 >= -0.01
    assert drawn.x1 <= width + 0.01 and drawn.y1 <= height + 0.01
    panel = fig.axes[0].bbox  # the panels keep their size: the figure grows instead
    assert panel.width >= 100 and panel.height >= 40


def test_image_grid_shows_256_pixel_images_at_their_own_size():
    fig = figures._image_grid_figure([("a", np.zeros((256, 256)))] * 5, 255, "title", 4)
    fig.set_dpi(figures.PNG_DPI)
    boxes = [ax.get_window_extent() for ax in fig.axes]
    assert [(box.width, box.height) for box in boxes] == [pytest.approx((256, 256))] * 5
    assert fig.get_size_inches() * figures.PNG_DPI == pytest.approx(
        [4 * (256 + 2 * 100 * PAD), fig.get_size_inches()[1] * 100]
    )


def test_png_is_grey_or_a_palette_exact_up_to_256_colours():
    rng = np.random.default_rng(0)
    grey = np.repeat(rng.integers(0, 256, (20, 30, 1), dtype=np.uint8), 3, axis=2)
    with Image.open(io.BytesIO(png_bytes(Image.fromarray(grey)))) as image:
        assert image.mode == "L" and (np.asarray(image) == grey[..., 0]).all()

    colours = rng.integers(0, 256, (256, 3), dtype=np.uint8)
    few = colours[rng.integers(0, 256, (40, 50))]
    with Image.open(io.BytesIO(png_bytes(Image.fromarray(few)))) as image:
        assert image.mode == "P" and (np.asarray(image.convert("RGB")) == few).all()

    # a colour beyond the 256 most frequent becomes its nearest palette colour
    many = few.copy()
    many[0, 0] = few[0, 0].astype(int) ^ 1  # a colour of its own, one pixel, off by one
    with Image.open(io.BytesIO(png_bytes(Image.fromarray(many)))) as image:
        shown = np.asarray(image.convert("RGB")).astype(int)
    assert (shown[1:] == few[1:]).all() and np.abs(shown[0, 0] - many[0, 0]).max() <= 1


def test_jpeg_is_grey_for_grey_images():
    grey = np.repeat(np.tile(np.arange(64, dtype=np.uint8) * 4, (32, 1))[..., None], 3, axis=2)
    with Image.open(io.BytesIO(jpeg_bytes(Image.fromarray(grey)))) as image:
        assert image.format == "JPEG" and image.mode == "L" and image.size == (64, 32)
        assert np.abs(np.asarray(image).astype(int) - grey[..., 0]).max() <= 4


def test_text_size_and_panel_grid_geometry():
    short, line = text_size(["ab"], 10)
    wide, _ = text_size(["ab", "abcdefgh"], 10)
    assert 0 < short < wide and text_size([], 10) == (0.0, line)
    assert text_size(["ab"], 20)[0] == pytest.approx(2 * short, rel=0.05)

    grid = PanelGrid(2, 3, width=2.0, height=1.0, left=0.5, right=0.1, top=0.2, bottom=0.3)
    assert grid.size == pytest.approx((3 * 2.6, 2 * 1.5))
    fig = grid.figure()
    ax = grid.add_panel(fig, 4)  # second row, second column
    x, y, w, h = ax.get_position().bounds
    width, height = grid.size
    assert (x * width, y * height, w * width, h * height) == pytest.approx(
        (2.6 + 0.5, 0.3, 2.0, 1.0)
    )
    # a title wider than the grid widens the figure and centres the panels under it
    titled = replace(grid, title="a title far wider than the three panels of this grid, " * 3)
    assert titled.size[0] > grid.size[0] and titled.header > 0
    fig = titled.figure()
    first, last = titled.add_panel(fig, 0).get_position(), titled.add_panel(fig, 2).get_position()
    width, _ = titled.size
    assert first.x0 * width - 0.5 == pytest.approx((1 - last.x1) * width - 0.1)
