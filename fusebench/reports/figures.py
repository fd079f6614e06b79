"""Figures of benchmark results.

Metric bars, critical-difference diagrams, metric agreement, image grids, 3-D surface views of toy
images, and scatter plots of subjective scores against a metric with the fitted curve (the
registration figure is in :mod:`.registration`).

Every figure is drawn on a bare :class:`matplotlib.figure.Figure` (no pyplot, no global backend)
on a fixed grid sized from its text (:mod:`.fixed_layout`; no layout engine, which would draw
the figure once more for each file) and written as ``<stem>.png`` (100 dpi, grey or palette;
image grids may be JPEG) and ``<stem>.pdf``. Labels come from users, so text is
rendered literally: mathtext and LaTeX are switched off while a figure is built and saved.
Output is byte-for-byte reproducible (no timestamps in the metadata).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from .._moved import moved_names
from ..errors import InputError, ParameterError
from ..images import write_bytes
from ..registry import DIRECTION_PHRASES
from .fixed_layout import (
    PAD,
    PNG_DPI,
    PanelGrid,
    grid_shape,
    label_overhang,
    text_size,
    tick_labels_width,
    tick_room,
    title_height,
)
from .raster import jpeg_bytes, png_bytes
from .stats import cd_groups, checked_critical_difference, sorted_ranks
from .subjective import Fit, predict

RASTERS = {"png": ".png", "jpeg": ".jpg"}  # raster format → file suffix
MAX_COLUMNS = 4
DIRECTION_NOTES = {direction: f"({phrase})" for direction, phrase in DIRECTION_PHRASES.items()}
# set for building *and* saving: tick labels are created lazily at draw time
LITERAL_TEXT = {"text.usetex": False, "text.parse_math": False}
NOTE_SIZE = 8
TICK_SIZE = 8  # of the labels of algorithms and metrics along an axis
PANEL_TITLE_SIZE = 10
# a title's height given, matplotlib does not look for the axis decorations to put it above
TITLE_Y = 1.0
CD_TEXT_SIZE = 9
IMAGE_TITLE_SIZE = 9
IMAGE_CELL = 2.56  # inches: an image 256 pixels wide at PNG_DPI is drawn at its own size
COLOUR_BAR = (0.2, 0.2, 0.8)  # inches from the panel, inches wide, fraction of the panel's height


def bar_chart(
    mean: pd.DataFrame,
    std: pd.DataFrame,
    stem: Path,
    title: str = "",
    directions: Mapping[str, str] | None = None,
    pdf: bool = True,
) -> list[Path]:
    """Bar charts of metric means, one panel per metric, with standard deviations as error bars.

    Parameters
    ----------
    mean, std : pandas.DataFrame
        Metric label × algorithm, same index and columns. A NaN mean is drawn as a missing bar
        marked "n/a"; ±inf as a hatched bar clipped at the panel's edge marked "inf"/"-inf".
        NaN or infinite deviations draw no error bar.
    stem : pathlib.Path
        Output path without suffix; ``<stem>.png`` and ``<stem>.pdf`` are written.
    title : str
        Figure title ('' for none).
    directions : mapping of str to str, optional
        Metric label → ``"higher"``, ``"lower"`` or ``"zero"``; appends "(higher is better)",
        "(lower is better)" or "(closest to 0 is best)" to the panel titles of the metrics it
        names.

    Returns
    -------
    list of pathlib.Path
        ``[png_path, pdf_path]`` (``[png_path]`` with ``pdf=False``, which skips the slower PDF).

    Raises
    ------
    InputError
        Empty tables, ``std`` not shaped like ``mean``, or negative deviations.
    ParameterError
        A direction other than ``"higher"``/``"lower"``/``"zero"``.
    """
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(_bar_figure(mean, std, title, directions), stem, pdf)


def cd_diagram(
    mean_ranks: pd.Series, critical_difference: float, stem: Path, title: str = "", pdf: bool = True
) -> list[Path]:
    """Demšar's critical-difference diagram of mean ranks.

    An axis of ranks 1..k (best on the left); each algorithm is marked on it and joined to its
    label and mean rank, the better half on the left, the worse half on the right. A bar of
    length ``critical_difference`` is drawn above the axis and thick lines below it join the
    groups of :func:`cd_groups` (algorithms not significantly different).

    Parameters
    ----------
    mean_ranks : pandas.Series
        Algorithm label → mean rank (1 = best), at least two algorithms.
    critical_difference : float
        Positive critical difference (e.g. of the Nemenyi test).
    stem : pathlib.Path
        Output path without suffix; ``<stem>.png`` and ``<stem>.pdf`` are written.
    title : str
        Figure title ('' for none).

    Returns
    -------
    list of pathlib.Path
        ``[png_path, pdf_path]`` (``[png_path]`` with ``pdf=False``, which skips the slower PDF).

    Raises
    ------
    InputError
        Fewer than two algorithms or non-finite ranks.
    ParameterError
        A critical difference that is not a positive finite number.
    """
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(_cd_figure(mean_ranks, critical_difference, title), stem, pdf)


def agreement_heatmap(
    tau: pd.DataFrame, stem: Path, title: str = "", pdf: bool = True
) -> list[Path]:
    """Heat map of the agreement between metrics (e.g. Kendall's τ of their rankings).

    Parameters
    ----------
    tau : pandas.DataFrame
        Square metric × metric matrix with values in [-1, 1]; NaN cells are drawn grey and
        marked "n/a".
    stem : pathlib.Path
        Output path without suffix; ``<stem>.png`` and ``<stem>.pdf`` are written.
    title : str
        Figure title ('' for none).

    Returns
    -------
    list of pathlib.Path
        ``[png_path, pdf_path]`` (``[png_path]`` with ``pdf=False``, which skips the slower PDF).

    Raises
    ------
    InputError
        An empty or non-square matrix, or values outside [-1, 1].
    """
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(_heatmap_figure(tau, title), stem, pdf)


def image_grid(
    images: Sequence[tuple[str, np.ndarray]],
    stem: Path,
    data_range: float = 255,
    title: str = "",
    columns: int = 4,
    pdf: bool = True,
    raster: str = "png",
) -> list[Path]:
    """Labelled grid of images, e.g. the sources followed by each algorithm's fused image.

    All images share one fixed intensity scale, so they can be compared: grey images are drawn
    from 0 (black) to ``data_range`` (white), RGB images are divided by ``data_range`` and
    clipped to [0, 1]. Nothing is rescaled per image.

    Parameters
    ----------
    images : sequence of (str, numpy.ndarray)
        Label and image, ``(H, W)`` grey or ``(H, W, 3)`` RGB, in display order.
    stem : pathlib.Path
        Output path without suffix; ``<stem>.png`` and ``<stem>.pdf`` are written.
    data_range : float
        Intensity shown as white.
    title : str
        Figure title ('' for none).
    columns : int
        Images per row (fewer when there are fewer images).
    raster : {"png", "jpeg"}
        The raster file: lossless PNG, or ``<stem>.jpg``, a few times smaller for photographs.

    Returns
    -------
    list of pathlib.Path
        ``[png_path, pdf_path]`` (``[png_path]`` with ``pdf=False``, which skips the slower PDF;
        ``.jpg`` for the JPEG).

    Raises
    ------
    InputError
        No images, or an image of another shape.
    ParameterError
        A ``data_range`` that is not positive and finite, or ``columns`` < 1.
    """
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(
            _image_grid_figure(images, data_range, title, columns), stem, pdf, raster
        )


def surface_views(
    images: Sequence[tuple[str, np.ndarray]],
    stem: Path,
    title: str = "",
    max_side: int = 64,
    pdf: bool = True,
) -> list[Path]:
    """3-D surface plots of small grey images (intensity as height), one panel per image.

    Meant for toy inputs such as the bar images of the thesis' fig. 3.3; all panels share one
    height scale.

    Parameters
    ----------
    images : sequence of (str, numpy.ndarray)
        Label and ``(H, W)`` grey image, each side from 2 to ``max_side`` pixels.
    stem : pathlib.Path
        Output path without suffix; ``<stem>.png`` and ``<stem>.pdf`` are written.
    title : str
        Figure title ('' for none).
    max_side : int
        Largest height or width accepted.

    Returns
    -------
    list of pathlib.Path
        ``[png_path, pdf_path]`` (``[png_path]`` with ``pdf=False``, which skips the slower PDF).

    Raises
    ------
    InputError
        No images, an image that is not 2-D, or a side outside 2..``max_side``.
    """
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(_surface_figure(images, title, max_side), stem, pdf)


def save_figure(fig: Figure, stem: Path, pdf: bool = True, raster: str = "png") -> list[Path]:
    """Write ``fig`` as ``<stem>.png`` (or ``<stem>.jpg``) and ``<stem>.pdf``, without timestamps.

    The figure is drawn once per file: once by Agg at :data:`PNG_DPI` for the raster file (a
    grey or palette PNG, or a JPEG with ``raster="jpeg"``; :mod:`.raster`), once for the PDF.
    Each file is written whole or not at all (:func:`~fusebench.images.write_bytes`).
    """
    stem = Path(stem)
    # appended rather than Path.with_suffix, which would eat a dotted stem's tail ("fig.v2")
    paths = [write_bytes(stem.with_name(stem.name + RASTERS[raster]), _figure_bytes(fig, raster))]
    if pdf:
        paths.append(write_bytes(stem.with_name(stem.name + ".pdf"), _figure_bytes(fig, "pdf")))
    return paths


def _figure_bytes(fig: Figure, format: str) -> bytes:
    """The file of ``fig`` in ``format`` ("png", "jpeg" or "pdf"), without a timestamp."""
    if format == "pdf":
        buffer = io.BytesIO()
        fig.savefig(buffer, format="pdf", metadata={"CreationDate": None})
        return buffer.getvalue()
    fig.set_dpi(PNG_DPI)  # the PDF's images are resampled at the same resolution
    data, size = FigureCanvasAgg(fig).print_to_buffer()
    image = Image.frombuffer("RGBA", size, data, "raw", "RGBA", 0, 1).convert("RGB")
    return png_bytes(image) if format == "png" else jpeg_bytes(image)


def _bar_figure(
    mean: pd.DataFrame, std: pd.DataFrame, title: str, directions: Mapping[str, str] | None
) -> Figure:
    """The figure of :func:`bar_chart`."""
    if mean.empty:
        raise InputError("bar_chart needs at least one metric and one algorithm")
    if mean.shape != std.shape or not (
        mean.index.equals(std.index) and mean.columns.equals(std.columns)
    ):
        raise InputError(
            f"bar_chart: std ({std.shape[0]}×{std.shape[1]}) must have the metrics "
            f"and algorithms of mean ({mean.shape[0]}×{mean.shape[1]})"
        )
    means = mean.to_numpy(dtype=float)
    stds = std.to_numpy(dtype=float)
    if (stds < 0).any():
        raise InputError("bar_chart: standard deviations must not be negative")
    # dict() also takes a Series, whose truth value would be ambiguous
    directions = {} if directions is None else dict(directions)
    for metric, direction in directions.items():
        if direction not in DIRECTION_NOTES:
            raise ParameterError(
                f"direction of metric {metric!r} is {direction!r}; "
                f"expected one of {sorted(DIRECTION_NOTES)}"
            )

    algorithms = [str(name) for name in mean.columns]
    positions = np.arange(len(algorithms))
    palette = matplotlib.colormaps["tab10"]
    # one colour per algorithm, the same in every panel
    colours = np.array([palette(i % palette.N) for i in positions])
    rows, columns = grid_shape(len(mean.index), MAX_COLUMNS)
    label_width, label_height = text_size(algorithms, TICK_SIZE)
    reach = (label_width + label_height) / math.sqrt(2)  # of a label turned by 45°
    grid = PanelGrid(
        rows,
        columns,
        width=max(2.4, 0.45 * len(algorithms) + 0.6),
        height=2.4,
        top=title_height(PANEL_TITLE_SIZE),
        bottom=PAD + tick_room() + reach,
        title=title,
    )
    fig = grid.figure()
    panels = []
    for i, metric in enumerate(mean.index):
        ax = grid.add_panel(fig, i)
        _bar_panel(ax, means[i], stds[i], positions, colours)
        note = DIRECTION_NOTES.get(directions.get(metric), "")
        ax.set_title(f"{metric} {note}".strip(), fontsize=PANEL_TITLE_SIZE, y=TITLE_Y)
        ax.set_xticks(
            positions,
            labels=algorithms,
            rotation=45,
            ha="right",
            rotation_mode="anchor",
            fontsize=TICK_SIZE,
        )
        ax.set_xlim(-0.6, len(algorithms) - 0.4)
        panels.append(ax)
    # tick j is j + 0.6 ticks into the panel; its label reaches left by its width / √2
    overhang = label_overhang(algorithms, TICK_SIZE, 0.6, grid.width / (len(algorithms) + 0.2))
    # the tick labels of the values follow from each panel's range, known only now
    values_width = max(tick_labels_width(ax.yaxis) for ax in panels)
    grid = replace(grid, left=PAD + max(tick_room() + values_width, overhang))
    grid.arrange(fig, panels)
    return fig


def _bar_panel(
    ax, values: np.ndarray, errors: np.ndarray, positions: np.ndarray, colours: np.ndarray
) -> None:
    """Draw one metric's bars; infinite bars are clipped at the panel's edge."""
    finite = np.isfinite(values)
    spread = np.where(finite & np.isfinite(errors), errors, 0.0)
    # the bars start at 0, so the range always includes it
    top = float(np.max(values[finite] + spread[finite], initial=0.0))
    bottom = float(np.min(values[finite] - spread[finite], initial=0.0))
    if not finite.any():
        top = 1.0
    span = (top - bottom) or 1.0
    # headroom above for the error bars and the "inf" notes; room below only when needed
    high = top + 0.15 * span
    low = bottom - 0.15 * span if bottom < 0 or (values == -np.inf).any() else 0.0
    ax.set_ylim(low, high)

    ax.bar(positions[finite], values[finite], color=colours[finite])
    with_error = finite & np.isfinite(errors)
    ax.errorbar(
        positions[with_error],
        values[with_error],
        yerr=errors[with_error],
        fmt="none",
        ecolor="black",
        elinewidth=1,
        capsize=3,
    )
    for sign, edge, text, align in ((1, high, "inf", "top"), (-1, low, "-inf", "bottom")):
        infinite = values == sign * np.inf
        if infinite.any():
            ax.bar(
                positions[infinite],
                edge,
                color=colours[infinite],
                alpha=0.5,
                hatch="//",
                edgecolor="black",
                linewidth=0.5,
            )
            for x in positions[infinite]:
                ax.text(
                    x,
                    edge - sign * 0.02 * (high - low),
                    text,
                    ha="center",
                    va=align,
                    fontsize=NOTE_SIZE,
                )
    for x in positions[np.isnan(values)]:
        ax.text(x, 0.0, "n/a", ha="center", va="bottom", fontsize=NOTE_SIZE, color="dimgrey")
    ax.axhline(0.0, color="black", linewidth=0.6)


def _cd_figure(mean_ranks: pd.Series, critical_difference: float, title: str) -> Figure:
    """The figure of :func:`cd_diagram`, in data units: ranks along x, the rank axis at y = 0."""
    ranks = sorted_ranks(mean_ranks)
    cd = checked_critical_difference(critical_difference)
    count = len(ranks)
    if count < 2:
        raise InputError("a critical-difference diagram needs at least two algorithms")
    groups = cd_groups(ranks, cd)
    names = [str(name) for name in ranks.index]
    values = ranks.to_numpy()

    row = 0.35
    margin = 0.25 + 0.1 * (count - 1)
    left, right = 1 - margin, count + margin
    group_top = -0.25
    first_row = group_top - 0.2 * len(groups) - 0.15
    half = (count + 1) // 2
    bottom = first_row - row * (max(half, count - half) - 1) - 0.3
    top = 1.1
    left_labels = [f"{name} ({value:.2f})" for name, value in zip(names[:half], values[:half])]
    right_labels = [f"({value:.2f}) {name}" for name, value in zip(names[half:], values[half:])]
    # 0.8 inches per rank, 0.9 per unit up; the labels are drawn beside the axes
    grid = PanelGrid(
        1,
        1,
        width=0.8 * (right - left),
        height=0.9 * (top - bottom),
        left=PAD + 0.05 * 0.8 + text_size(left_labels, CD_TEXT_SIZE)[0],
        right=PAD + 0.05 * 0.8 + text_size(right_labels, CD_TEXT_SIZE)[0],
        title=title,
    )
    fig = grid.figure()
    ax = grid.add_panel(fig, 0)
    ax.set_axis_off()
    ax.set_xlim(left, right)
    ax.set_ylim(bottom, top)
    line = {"color": "black", "linewidth": 1, "clip_on": False}
    label = {"va": "center", "fontsize": CD_TEXT_SIZE}

    ax.plot([1, count], [0, 0], **line)
    for tick in range(1, count + 1):
        ax.plot([tick, tick], [0, 0.1], **line)
        ax.text(tick, 0.15, str(tick), ha="center", va="bottom", fontsize=CD_TEXT_SIZE)
    for tick in np.arange(1.5, count):
        ax.plot([tick, tick], [0, 0.05], **line)

    ax.plot([1, 1 + cd], [0.7, 0.7], **line)
    for end in (1, 1 + cd):
        ax.plot([end, end], [0.65, 0.75], **line)
    ax.text(1 + cd / 2, 0.78, f"CD = {cd:.2f}", ha="center", va="bottom", fontsize=CD_TEXT_SIZE)

    positions = dict(zip(names, values))
    for i, group in enumerate(groups):
        y = group_top - 0.2 * i
        ax.plot(
            [positions[group[0]] - 0.05, positions[group[-1]] + 0.05],
            [y, y],
            color="black",
            linewidth=4,
            solid_capstyle="butt",
            clip_on=False,
        )

    # the best on the top row at the left, the worst on the top row at the right, so that no
    # elbow crosses another
    for j, (name, value) in enumerate(zip(names[:half], values[:half])):
        y = first_row - row * j
        ax.plot([value, value, left], [0, y, y], **line)
        ax.text(left - 0.05, y, f"{name} ({value:.2f})", ha="right", **label)
    for j, (name, value) in enumerate(zip(names[half:][::-1], values[half:][::-1])):
        y = first_row - row * j
        ax.plot([value, value, right], [0, y, y], **line)
        ax.text(right + 0.05, y, f"({value:.2f}) {name}", ha="left", **label)
    ax.plot(values, np.zeros(count), "o", color="black", markersize=3, clip_on=False)
    return fig


def _heatmap_figure(tau: pd.DataFrame, title: str) -> Figure:
    """The figure of :func:`agreement_heatmap`."""
    values = tau.to_numpy(dtype=float)
    if values.size == 0 or values.shape[0] != values.shape[1]:
        raise InputError(
            f"agreement_heatmap needs a non-empty square matrix, not "
            f"{values.shape[0]}×{values.shape[1]}"
        )
    known = ~np.isnan(values)
    # a little slack for rounding in correlations computed elsewhere
    if (np.abs(values[known]) > 1 + 1e-9).any():
        raise InputError("agreement values must lie in [-1, 1]")

    count = values.shape[0]
    metrics = [str(c) for c in tau.columns]
    label_width, label_height = text_size(metrics, TICK_SIZE)
    reach = (label_width + label_height) / math.sqrt(2)  # of a label turned by 45°
    grid = PanelGrid(
        1,
        1,
        width=max(2.0, 0.55 * count),
        height=max(2.0, 0.55 * count),
        bottom=PAD + tick_room() + reach,
        title=title,
    )
    fig = grid.figure()
    ax = grid.add_panel(fig, 0)
    cmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="lightgrey")
    image = ax.imshow(np.ma.masked_invalid(values), cmap=cmap, vmin=-1, vmax=1)
    for (i, j), value in np.ndenumerate(values):
        if np.isnan(value):
            text, colour = "n/a", "dimgrey"
        else:
            # white on the dark ends of the colour map
            text, colour = f"{value:.2f}", "white" if abs(value) > 0.6 else "black"
        ax.text(j, i, text, ha="center", va="center", fontsize=TICK_SIZE, color=colour)
    ax.set_xticks(
        range(count),
        labels=metrics,
        rotation=45,
        ha="right",
        rotation_mode="anchor",
        fontsize=TICK_SIZE,
    )
    ax.set_yticks(range(count), labels=[str(r) for r in tau.index], fontsize=TICK_SIZE)
    bar = fig.colorbar(image, cax=fig.add_axes(grid.beside(0, COLOUR_BAR)))
    overhang = label_overhang(metrics, TICK_SIZE, 0.5, grid.width / count)
    grid = replace(
        grid,
        left=PAD + max(tick_room() + text_size(tau.index.astype(str), TICK_SIZE)[0], overhang),
        right=sum(COLOUR_BAR[:2]) + tick_room() + tick_labels_width(bar.ax.yaxis) + PAD,
    )
    grid.arrange(fig, [ax])
    bar.ax.set_position(grid.beside(0, COLOUR_BAR))
    return fig


def _checked_images(
    images: Sequence[tuple[str, np.ndarray]], function: str
) -> list[tuple[str, np.ndarray]]:
    """(label, float array) pairs; refuses an empty sequence."""
    checked = [(str(label), np.asarray(image, dtype=float)) for label, image in images]
    if not checked:
        raise InputError(f"{function} needs at least one image")
    return checked


def _image_grid_figure(
    images: Sequence[tuple[str, np.ndarray]], data_range: float, title: str, columns: int
) -> Figure:
    """The figure of :func:`image_grid`."""
    images = _checked_images(images, "image_grid")
    if not (math.isfinite(data_range) and data_range > 0):
        raise ParameterError(f"data_range must be a positive number, not {data_range}")
    if columns < 1:
        raise ParameterError(f"columns must be at least 1, not {columns}")
    for label, image in images:
        if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
            raise InputError(
                f"image {label!r} has shape {image.shape}; expected (H, W) grey or (H, W, 3) RGB"
            )

    rows, columns = grid_shape(len(images), columns)
    aspect = max(image.shape[0] / image.shape[1] for _, image in images)
    # a label wider than its image takes room from both sides of the cell
    overhang = (text_size([label for label, _ in images], IMAGE_TITLE_SIZE)[0] - IMAGE_CELL) / 2
    grid = PanelGrid(
        rows,
        columns,
        width=IMAGE_CELL,
        height=IMAGE_CELL * aspect,
        left=PAD + max(overhang, 0.0),
        right=PAD + max(overhang, 0.0),
        top=title_height(IMAGE_TITLE_SIZE),
        title=title,
    )
    fig = grid.figure()
    for i, (label, image) in enumerate(images):
        ax = grid.add_panel(fig, i)
        if image.ndim == 2:
            ax.imshow(image, cmap="gray", vmin=0, vmax=data_range)
        else:
            ax.imshow(np.clip(image / data_range, 0.0, 1.0))
        ax.set_title(label, fontsize=IMAGE_TITLE_SIZE, y=TITLE_Y)
        ax.set_axis_off()
    return fig


def _surface_figure(images: Sequence[tuple[str, np.ndarray]], title: str, max_side: int) -> Figure:
    """The figure of :func:`surface_views`."""
    images = _checked_images(images, "surface_views")
    for label, image in images:
        if image.ndim != 2:
            raise InputError(
                f"surface_views needs grey (H, W) images; {label!r} has shape {image.shape}"
            )
        if max(image.shape) > max_side or min(image.shape) < 2:
            raise InputError(
                f"surface_views is meant for toy images with sides of 2 to "
                f"{max_side} pixels; {label!r} is {image.shape[0]}×{image.shape[1]} "
                "(crop or downsample it, or raise max_side)"
            )

    # one height scale for all panels, so that they compare
    low = min(float(np.nanmin(image)) for _, image in images)
    high = max(float(np.nanmax(image)) for _, image in images)
    if high <= low:
        high = low + 1.0
    rows, columns = grid_shape(len(images), MAX_COLUMNS)
    # a 3-D axes draws its ticks and labels inside its box, short of the edges
    grid = PanelGrid(
        rows,
        columns,
        width=3.2,
        height=2.8,
        top=title_height(IMAGE_TITLE_SIZE),
        title=title,
    )
    fig = grid.figure()
    for i, (label, image) in enumerate(images):
        ax = grid.add_panel(fig, i, projection="3d")
        y, x = np.mgrid[0 : image.shape[0], 0 : image.shape[1]]
        ax.plot_surface(
            x,
            y,
            image,
            cmap="viridis",
            vmin=low,
            vmax=high,
            rstride=1,
            cstride=1,
            linewidth=0,
            antialiased=False,
        )
        ax.set_zlim(low, high)
        ax.set_title(label, fontsize=IMAGE_TITLE_SIZE, y=TITLE_Y)
        ax.set_xlabel("x", fontsize=8)
        ax.set_ylabel("y", fontsize=8)
        ax.tick_params(labelsize=7)
    return fig


def scatter_fit(
    metric_values: Sequence[float],
    scores: Sequence[float],
    fit: Fit,
    stem: Path,
    title: str = "",
    xlabel: str = "metric value",
    ylabel: str = "subjective score",
    pdf: bool = True,
) -> list[Path]:
    """Scatter plot of subjective scores against a metric, with its fitted curve (docs/reports.md).

    Parameters
    ----------
    metric_values, scores : sequence of float
        One point per image; pairs with a non-finite value are left out (as
        :func:`fusebench.reports.subjective.evaluate` leaves them out), and a plot without any
        finite pair says so instead of failing.
    fit : Fit
        The fitted curve (:class:`fusebench.reports.subjective.Fit`), drawn with
        :func:`~fusebench.reports.subjective.predict` over the range
        of the metric values; model ``"none"`` draws the points only, noted in the legend.
    stem : pathlib.Path
        Output path without suffix; ``<stem>.png`` and ``<stem>.pdf`` are written.
    title, xlabel, ylabel : str
        Figure title ('' for none) and axis labels.

    Returns
    -------
    list of pathlib.Path
        ``[png_path, pdf_path]`` (``[png_path]`` with ``pdf=False``, which skips the slower PDF).

    Raises
    ------
    InputError
        ``metric_values`` and ``scores`` of different lengths.
    """
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(
            _scatter_figure(metric_values, scores, fit, title, xlabel, ylabel), stem, pdf
        )


def _scatter_figure(
    metric_values: Sequence[float],
    scores: Sequence[float],
    fit: Fit,
    title: str,
    xlabel: str,
    ylabel: str,
) -> Figure:
    """The figure of :func:`scatter_fit`."""
    x = np.asarray(metric_values, dtype=float).ravel()
    y = np.asarray(scores, dtype=float).ravel()
    if x.shape != y.shape:
        raise InputError(f"scatter_fit: {x.size} metric values but {y.size} scores")
    usable = np.isfinite(x) & np.isfinite(y)
    x, y = x[usable], y[usable]

    fig = Figure(figsize=(4.6, 3.8), layout="constrained")
    ax = fig.add_subplot()
    ax.scatter(x, y, s=14, color="tab:blue", alpha=0.75, label=f"images (n = {x.size})")
    if x.size == 0:
        ax.text(
            0.5,
            0.5,
            "no image with both a metric value and a score",
            ha="center",
            va="center",
            transform=ax.transAxes,
            fontsize=NOTE_SIZE,
            color="dimgrey",
        )
    elif fit.model == "none":
        ax.plot([], [], " ", label="no curve fitted")
    else:
        curve = np.linspace(x.min(), x.max(), 200)
        ax.plot(
            curve, predict(fit, curve), color="tab:red", linewidth=1.5, label=f"fitted {fit.model}"
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(fontsize=NOTE_SIZE, loc="best")
    if title:
        ax.set_title(title, fontsize=10)
    return fig


# the registration figure lived here before it moved to fusebench.reports.registration
__getattr__ = moved_names(__name__, "fusebench.reports.registration")
