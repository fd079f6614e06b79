"""Fixed grids of panels for the report figures, sized from their text in inches.

Matplotlib's layout engines (constrained, tight) find the room labels need by drawing the whole
figure, once more before each file it is saved to, and that was most of a report's time. A
report's figures are regular grids whose text is known when they are built, so the room is
measured here from the text alone (:func:`text_size`) and the figure is sized around its panels:
a long label makes the figure larger rather than the panels smaller.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import matplotlib
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.textpath import text_to_path

POINTS = 72  # per inch
PAD = 0.08  # inches between a panel's text and the edge of its cell


def text_size(texts: Iterable[str], size: float | str) -> tuple[float, float]:
    """Width of the widest of ``texts`` and the height of one line, in inches, at ``size``.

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
    widths = [
        text_to_path.get_text_width_height_descent(text, font, ismath=False)[0] for text in texts
    ]
    _, height, _ = text_to_path.get_text_width_height_descent("Ág", font, ismath=False)
    return max(widths, default=0.0) / POINTS, height / POINTS


def title_height(size: float | str, pad: float | None = None) -> float:
    """Room in inches for a one-line axes title at ``size`` above a panel, its pad included."""
    pad = matplotlib.rcParams["axes.titlepad"] if pad is None else pad
    return text_size([], size)[1] + pad / POINTS


def tick_room() -> float:
    """Inches between an axis and its tick labels: the tick and the label's pad (rcParams)."""
    ticks = matplotlib.rcParams
    return (ticks["xtick.major.size"] + ticks["xtick.major.pad"]) / POINTS


@dataclass(frozen=True)
class PanelGrid:
    """Rows × columns of equal panels, each with fixed room around it, and a header above all.

    All lengths are in inches: ``width`` × ``height`` is one panel's axes; ``left``, ``right``,
    ``top`` and ``bottom`` the room for its labels within its cell; ``header`` the room above
    the grid for the figure's title.
    """

    rows: int
    columns: int
    width: float
    height: float
    left: float = PAD
    right: float = PAD
    top: float = PAD
    bottom: float = PAD
    header: float = 0.0

    @property
    def cell(self) -> tuple[float, float]:
        """Width and height of one cell: a panel and the room around it."""
        return self.left + self.width + self.right, self.top + self.height + self.bottom

    @property
    def size(self) -> tuple[float, float]:
        """Width and height of the whole figure."""
        cell_width, cell_height = self.cell
        return self.columns * cell_width, self.header + self.rows * cell_height

    def figure(self) -> Figure:
        """A new figure of this size, without a layout engine."""
        return Figure(figsize=self.size)

    def arrange(self, fig: Figure, axes: Sequence[Axes]) -> None:
        """Resize ``fig`` to this grid and move ``axes`` (panels 0, 1, ...) to their cells.

        For a grid whose room is measured after its panels are drawn (their tick labels).
        """
        fig.set_size_inches(self.size)
        for index, ax in enumerate(axes):
            ax.set_position(self._rectangle(index))

    def add_panel(self, fig: Figure, index: int, **options) -> Axes:
        """Add the axes of panel ``index`` (row by row from the top left) to ``fig``.

        ``options`` go to :meth:`matplotlib.figure.Figure.add_axes` (``projection="3d"``, ...).
        """
        return fig.add_axes(self._rectangle(index), **options)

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
        x = column * cell_width + self.left
        y = height - self.header - row * cell_height - self.top - self.height
        return x / width, y / height, self.width / width, self.height / height


def suptitle_room(title: str) -> float:
    """Room in inches above a grid for the figure title ``title`` (none for '')."""
    if not title:
        return 0.0
    return text_size([title], matplotlib.rcParams["figure.titlesize"])[1] + 2 * PAD


def add_suptitle(fig: Figure, title: str, header: float) -> None:
    """Centre ``title`` in the top ``header`` inches of ``fig`` (nothing for '')."""
    if title:
        _, height = fig.get_size_inches()
        fig.suptitle(title, y=1 - (header / 2) / height, va="center")
