"""Figures of benchmark results.

Metric bars, critical-difference diagrams, metric agreement, image grids, 3-D surface views of toy
images, and scatter plots of subjective scores against a metric with the fitted curve (the
registration figure is in :mod:`.registration`).

Every figure is drawn on a bare :class:`matplotlib.figure.Figure` (no pyplot, no global backend)
and written as ``<stem>.png`` (150 dpi) and ``<stem>.pdf``. Labels come from users, so text is
rendered literally: mathtext and LaTeX are switched off while a figure is built and saved.
Output is byte-for-byte reproducible (no timestamps in the metadata).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .._moved import moved_names
from ..errors import InputError, ParameterError
from ..images import write_bytes
from ..registry import DIRECTION_PHRASES
from .subjective import Fit, predict

PNG_DPI = 150
MAX_COLUMNS = 4
DIRECTION_NOTES = {direction: f"({phrase})" for direction, phrase in DIRECTION_PHRASES.items()}
# set for building *and* saving: tick labels are created lazily at draw time
LITERAL_TEXT = {"text.usetex": False, "text.parse_math": False}
NOTE_SIZE = 8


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


def cd_groups(mean_ranks: pd.Series, critical_difference: float) -> list[tuple[str, ...]]:
    """The groups of algorithms a critical-difference diagram joins with a line.

    A group is a run of algorithms consecutive in rank order whose mean ranks differ by less than
    ``critical_difference`` (largest minus smallest). Only maximal runs are returned — none lies
    inside another — and only runs of at least two algorithms: an algorithm significantly
    different from all others is in no group. Runs may overlap.

    Parameters
    ----------
    mean_ranks : pandas.Series
        Algorithm label → mean rank (1 = best).
    critical_difference : float
        Positive critical difference.

    Returns
    -------
    list of tuple of str
        The groups, each in rank order, ordered by their best member. Ties keep the input order.

    Raises
    ------
    InputError
        Empty or non-finite ranks.
    ParameterError
        A critical difference that is not a positive finite number.

    Examples
    --------
    >>> ranks = pd.Series({"A": 1.0, "B": 1.5, "C": 3.0, "D": 3.2})
    >>> cd_groups(ranks, 1.0)
    [('A', 'B'), ('C', 'D')]
    >>> cd_groups(ranks, 2.1)
    [('A', 'B', 'C'), ('B', 'C', 'D')]
    """
    ranks = _sorted_ranks(mean_ranks)
    cd = _checked_cd(critical_difference)
    values = ranks.to_numpy()
    names = [str(name) for name in ranks.index]
    groups = []
    previous_end = 0
    for start, low in enumerate(values):
        end = start
        while end + 1 < len(values) and values[end + 1] - low < cd:
            end += 1
        # the last member of a run never moves left as the start moves right, so a run lies
        # inside an earlier one exactly when it ends no later than its predecessor
        if end > start and end > previous_end:
            groups.append(tuple(names[start : end + 1]))
        previous_end = end
    return groups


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

    Returns
    -------
    list of pathlib.Path
        ``[png_path, pdf_path]`` (``[png_path]`` with ``pdf=False``, which skips the slower PDF).

    Raises
    ------
    InputError
        No images, or an image of another shape.
    ParameterError
        A ``data_range`` that is not positive and finite, or ``columns`` < 1.
    """
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(_image_grid_figure(images, data_range, title, columns), stem, pdf)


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


def save_figure(fig: Figure, stem: Path, pdf: bool = True) -> list[Path]:
    """Write ``fig`` as ``<stem>.png`` (and ``<stem>.pdf``) without timestamps.

    Each file is written whole or not at all (:func:`~fusebench.images.write_bytes`).
    """
    stem = Path(stem)
    # appended rather than Path.with_suffix, which would eat a dotted stem's tail ("fig.v2")
    png = write_bytes(stem.with_name(stem.name + ".png"), _figure_bytes(fig, "png", dpi=PNG_DPI))
    if not pdf:
        return [png]
    pdf_path = write_bytes(stem.with_name(stem.name + ".pdf"), _figure_bytes(fig, "pdf"))
    return [png, pdf_path]


def _figure_bytes(fig: Figure, format: str, **options: Any) -> bytes:
    """The file of ``fig`` in ``format`` ("png" or "pdf"), without its timestamp."""
    buffer = io.BytesIO()
    metadata = {"Software": None} if format == "png" else {"CreationDate": None}
    fig.savefig(buffer, format=format, metadata=metadata, **options)
    return buffer.getvalue()


def _grid_shape(count: int, columns: int) -> tuple[int, int]:
    """(rows, columns) of a grid holding ``count`` panels with at most ``columns`` per row."""
    columns = min(columns, count)
    return math.ceil(count / columns), columns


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
    rows, columns = _grid_shape(len(mean.index), MAX_COLUMNS)
    panel_width = max(3.0, 0.45 * len(algorithms) + 1.2)
    fig = Figure(figsize=(panel_width * columns, 3.4 * rows), layout="constrained")
    for i, metric in enumerate(mean.index):
        ax = fig.add_subplot(rows, columns, i + 1)
        _bar_panel(ax, means[i], stds[i], positions, colours)
        note = DIRECTION_NOTES.get(directions.get(metric), "")
        ax.set_title(f"{metric} {note}".strip(), fontsize=10)
        ax.set_xticks(
            positions,
            labels=algorithms,
            rotation=45,
            ha="right",
            rotation_mode="anchor",
            fontsize=8,
        )
        ax.set_xlim(-0.6, len(algorithms) - 0.4)
    if title:
        fig.suptitle(title)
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


def _sorted_ranks(mean_ranks: pd.Series) -> pd.Series:
    """The mean ranks as floats, best first (stable for ties); refuses empty or non-finite ones."""
    ranks = pd.Series(mean_ranks, dtype=float)
    if ranks.empty:
        raise InputError("no mean ranks given")
    if not np.isfinite(ranks.to_numpy()).all():
        bad = [str(name) for name, value in ranks.items() if not np.isfinite(value)]
        raise InputError(f"mean ranks must be finite; not so for {', '.join(bad)}")
    return ranks.sort_values(kind="stable")


def _checked_cd(critical_difference: float) -> float:
    """The critical difference as a float; refuses non-positive or non-finite values."""
    cd = float(critical_difference)
    if not (math.isfinite(cd) and cd > 0):
        raise ParameterError(f"critical difference must be a positive number, not {cd}")
    return cd


def _cd_figure(mean_ranks: pd.Series, critical_difference: float, title: str) -> Figure:
    """The figure of :func:`cd_diagram`, in data units: ranks along x, the rank axis at y = 0."""
    ranks = _sorted_ranks(mean_ranks)
    cd = _checked_cd(critical_difference)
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
    # the constrained layout makes room for the labels drawn outside the axes
    fig = Figure(
        figsize=(max(4.0, 0.8 * (right - left)), 0.9 * (top - bottom)), layout="constrained"
    )
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.set_xlim(left, right)
    ax.set_ylim(bottom, top)
    line = {"color": "black", "linewidth": 1, "clip_on": False}

    ax.plot([1, count], [0, 0], **line)
    for tick in range(1, count + 1):
        ax.plot([tick, tick], [0, 0.1], **line)
        ax.text(tick, 0.15, str(tick), ha="center", va="bottom", fontsize=9)
    for tick in np.arange(1.5, count):
        ax.plot([tick, tick], [0, 0.05], **line)

    ax.plot([1, 1 + cd], [0.7, 0.7], **line)
    for end in (1, 1 + cd):
        ax.plot([end, end], [0.65, 0.75], **line)
    ax.text(1 + cd / 2, 0.78, f"CD = {cd:.2f}", ha="center", va="bottom", fontsize=9)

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
        ax.text(left - 0.05, y, f"{name} ({value:.2f})", ha="right", va="center", fontsize=9)
    for j, (name, value) in enumerate(zip(names[half:][::-1], values[half:][::-1])):
        y = first_row - row * j
        ax.plot([value, value, right], [0, y, y], **line)
        ax.text(right + 0.05, y, f"({value:.2f}) {name}", ha="left", va="center", fontsize=9)
    ax.plot(values, np.zeros(count), "o", color="black", markersize=3, clip_on=False)
    if title:
        ax.set_title(title)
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
    side = 0.6 * count + 2.5
    fig = Figure(figsize=(side + 1.0, side), layout="constrained")
    ax = fig.add_subplot()
    cmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="lightgrey")
    image = ax.imshow(np.ma.masked_invalid(values), cmap=cmap, vmin=-1, vmax=1)
    for (i, j), value in np.ndenumerate(values):
        if np.isnan(value):
            text, colour = "n/a", "dimgrey"
        else:
            # white on the dark ends of the colour map
            text, colour = f"{value:.2f}", "white" if abs(value) > 0.6 else "black"
        ax.text(j, i, text, ha="center", va="center", fontsize=8, color=colour)
    ax.set_xticks(
        range(count),
        labels=[str(c) for c in tau.columns],
        rotation=45,
        ha="right",
        rotation_mode="anchor",
        fontsize=8,
    )
    ax.set_yticks(range(count), labels=[str(r) for r in tau.index], fontsize=8)
    fig.colorbar(image, ax=ax, shrink=0.8)
    if title:
        ax.set_title(title)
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

    rows, columns = _grid_shape(len(images), columns)
    aspect = max(image.shape[0] / image.shape[1] for _, image in images)
    cell = 2.6
    fig = Figure(figsize=(cell * columns, (cell * aspect + 0.4) * rows), layout="constrained")
    for i, (label, image) in enumerate(images):
        ax = fig.add_subplot(rows, columns, i + 1)
        if image.ndim == 2:
            ax.imshow(image, cmap="gray", vmin=0, vmax=data_range)
        else:
            ax.imshow(np.clip(image / data_range, 0.0, 1.0))
        ax.set_title(label, fontsize=9)
        ax.set_axis_off()
    if title:
        fig.suptitle(title)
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
    rows, columns = _grid_shape(len(images), MAX_COLUMNS)
    fig = Figure(figsize=(3.4 * columns, 3.2 * rows), layout="constrained")
    for i, (label, image) in enumerate(images):
        ax = fig.add_subplot(rows, columns, i + 1, projection="3d")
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
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("x", fontsize=8)
        ax.set_ylabel("y", fontsize=8)
        ax.tick_params(labelsize=7)
    if title:
        fig.suptitle(title)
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
