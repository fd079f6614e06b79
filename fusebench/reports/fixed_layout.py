"""Fixed grids of panels for the report figures, sized from their text in inches.

Matplotlib's layout engines (constrained, tight) find the room labels need by drawing the whole
figure, once more before each file it is saved to, and that was most of a report's time. A
report's figures are regular grids whose text is known when they are built, so the room is
measured here from the text alone (:func:`text_size`) and the figure is sized around its panels:
a long label makes the figure larger rather than the panels smaller.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import matplotlib
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import RendererAgg
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties

POINTS = 72  # per inch
PNG_DPI = 100  # of the raster files: screen resolution, 8-point labels are 11 pixels high
PAD = 0.08  # inches between a panel's text and the edge of its cell


def text_size(texts: Iterable[str], size: float | str) -> tuple[float, float]:
    """Width of the widest of ``texts`` and the height of one line, in inches, at ``size``.

    Measured as Agg draws text at :data:`PNG_DPI` (its hinting makes text up to 2 % wider than
    the font's outlines say); the PDF's text is no wider.

    Parameters
    ----------
    texts : iterable of str
        One-line texts, drawn literally (no mathtext); none gives a width of 0.
    size : float or str
        Font size in points, or a matplotlib size name such as ``"large"``.

    Returns
    -------
    (float, float)
        Width and line height (ascent and descent of the font, whatever the text).

    Examples
    --------
    >>> width, height = text_size(["ab", "abcd"], 10)
    >>> text_size(["abcd"], 10)[0] == width and 0.1 < height < 0.2
    True
    """
    font = FontProperties(size=size)
    measure = _renderer().get_text_width_height_descent
    widths = [measure(text, font, ismath=False)[0] for text in texts]
    _, height, _ = measure("Ág", font, ismath=False)
    return max(widths, default=0.0) / PNG_DPI, height / PNG_DPI


@functools.cache
def _renderer() -> RendererAgg:
    """An Agg renderer at :data:`PNG_DPI`, to measure text with."""
    return RendererAgg(1, 1, PNG_DPI)


def title_height(size: float | str, pad: float | None = None) -> float:
    """Room in inches for a one-line axes title at ``size`` above a panel, its pad included."""
    pad = matplotlib.rcParams["axes.titlepad"] if pad is None else pad
    return text_size([], size)[1] + pad / POINTS


def tick_room() -> float:
    """Inches between an axis and its tick labels: the tick and the label's pad (rcParams)."""
    ticks = matplotlib.rcParams
    return (ticks["xtick.major.size"] + ticks["xtick.major.pad"]) / POINTS


def grid_shape(count: int, columns: int) -> tuple[int, int]:
    """(rows, columns) of a grid holding ``count`` panels with at most ``columns`` per row."""
    columns = min(columns, count)
    return math.ceil(count / columns), columns


def label_overhang(labels: Sequence[str], size: float, first: float, spacing: float) -> float:
    """How far in inches x tick labels turned by 45° reach left of their panel (≤ 0: not at all).

    Label ``j`` (``size`` points) hangs from its tick ``first + j`` tick spacings (``spacing``
    inches) into the panel, and reaches left of it by its width / √2.
    """
    reaches = [
        text_size([label], size)[0] / math.sqrt(2) - (first + j) * spacing
        for j, label in enumerate(labels)
    ]
    return max(reaches, default=0.0)


def tick_labels_width(axis) -> float:
    """Width in inches of the widest major tick label ``axis`` will draw."""
    low, high = sorted(axis.get_view_interval())
    slack = 1e-9 * (high - low)
    ticks = [tick for tick in axis.get_major_locator()() if low - slack <= tick <= high + slack]
    size = matplotlib.rcParams[f"{axis.axis_name}tick.labelsize"]
    return text_size(axis.get_major_formatter().format_ticks(ticks), size)[0]


@dataclass(frozen=True)
class PanelGrid:
    """Rows × columns of equal panels, each with fixed room around it, under a figure title.

    All lengths are in inches: ``width`` × ``height`` is one panel's axes; ``left``, ``right``,
    ``top`` and ``bottom`` the room for its labels within its cell. The ``title`` ('' for none)
    is centred above the grid, and the figure is made wide enough for it.
    """

    rows: int
    columns: int
    width: float
    height: float
    left: float = PAD
    right: float = PAD
    top: float = PAD
    bottom: float = PAD
    title: str = ""

    @property
    def cell(self) -> tuple[float, float]:
        """Width and height of one cell: a panel and the room around it."""
        return self.left + self.width + self.right, self.top + self.height + self.bottom

    @property
    def header(self) -> float:
        """Room above the grid for the title."""
        if not self.title:
            return 0.0
        return text_size([], matplotlib.rcParams["figure.titlesize"])[1] + 2 * PAD

    @property
    def size(self) -> tuple[float, float]:
        """Width and height of the whole figure."""
        cell_width, cell_height = self.cell
        title_width = text_size([self.title], matplotlib.rcParams["figure.titlesize"])[0]
        width = max(self.columns * cell_width, title_width + 2 * PAD if self.title else 0.0)
        return width, self.header + self.rows * cell_height

    def figure(self) -> Figure:
        """A new figure of this size with its title, without a layout engine."""
        fig = Figure(figsize=self.size)
        if self.title:
            fig.suptitle(self.title, y=1 - self.header / 2 / self.size[1], va="center")
        return fig

    def add_panel(self, fig: Figure, index: int, **options) -> Axes:
        """Add the axes of panel ``index`` (row by row from the top left) to ``fig``.

        ``options`` go to :meth:`matplotlib.figure.Figure.add_axes` (``projection="3d"``, ...).
        """
        return fig.add_axes(self._rectangle(index), **options)

    def arrange(self, fig: Figure, axes: Sequence[Axes]) -> None:
        """Resize ``fig`` to this grid and move ``axes`` (panels 0, 1, ...) to their cells.

        For a grid whose room is measured after its panels are drawn (their tick labels).
        """
        fig.set_size_inches(self.size)
        for index, ax in enumerate(axes):
            ax.set_position(self._rectangle(index))
        if self.title:
            fig.suptitle(self.title, y=1 - self.header / 2 / self.size[1], va="center")

    def beside(
        self, index: int, placement: tuple[float, float, float]
    ) -> tuple[float, float, float, float]:
        """Where an axes beside panel ``index`` goes (a colour bar), as :meth:`_rectangle` says.

        ``placement`` is (gap from the panel, width) in inches and the fraction of the panel's
        height it spans, centred; the room for it is in :attr:`right`.
        """
        x, y, width, height = self._rectangle(index)
        gap, bar_width, fraction = placement
        figure_width, _ = self.size
        return (
            x + width + gap / figure_width,
            y + height * (1 - fraction) / 2,
            bar_width / figure_width,
            height * fraction,
        )

    def _rectangle(self, index: int) -> tuple[float, float, float, float]:
        """(left, bottom, width, height) of panel ``index``'s axes, in fractions of the figure."""
        row, column = divmod(index, self.columns)
        (cell_width, cell_height), (width, height) = self.cell, self.size
        # a title wider than the cells leaves them centred under it
        x = (width - self.columns * cell_width) / 2 + column * cell_width + self.left
        y = height - self.header - row * cell_height - self.top - self.height
        return x / width, y / height, self.width / width, self.height / height
