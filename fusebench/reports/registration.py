"""The figure of a frame-sequence registration (thesis figs. 2.6–2.8), as :mod:`.figures` draws."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from .figures import LITERAL_TEXT, NOTE_SIZE, save_figure


def registration_figure(registration, stem: Path, title: str = "", pdf: bool = True) -> list[Path]:
    """The spread of per-frame registration estimates and the head-top trajectories.

    As the thesis' figs. 2.6–2.8: top row, histograms of the per-frame-pair estimates of k, Δx
    and Δy (:attr:`~fusebench.applications.registration.Registration.per_frame`, ``"estimate"``)
    with the final (refined) transform marked by a solid line and the least-squares estimate by a
    dashed one; bottom, the IR head-tops and the EO head-tops mapped into IR coordinates by the
    final transform (image coordinates: y grows downwards).

    Parameters
    ----------
    registration : fusebench.applications.registration.Registration
        Result of :func:`fusebench.applications.registration.register`.
    stem : pathlib.Path
        Output path without suffix; ``<stem>.png`` and ``<stem>.pdf`` are written.
    title : str
        Figure title ('' for none).

    Returns
    -------
    list of pathlib.Path
        ``[png_path, pdf_path]`` (``[png_path]`` with ``pdf=False``, which skips the slower PDF).
    """
    with matplotlib.rc_context(LITERAL_TEXT):
        return save_figure(_registration_figure(registration, title), stem, pdf)


def _registration_figure(registration, title: str) -> Figure:
    """The figure of :func:`registration_figure`."""
    from matplotlib.ticker import MaxNLocator

    per_frame = list(registration.per_frame)
    estimates = np.array(
        [entry["estimate"] for entry in per_frame if entry.get("estimate")], dtype=float
    ).reshape(-1, 3)
    final = (registration.scale, registration.dx, registration.dy)
    least = tuple(registration.least_squares)

    fig = Figure(figsize=(9.0, 6.4), layout="constrained")
    axes = fig.subplot_mosaic(
        [["k", "dx", "dy"], ["path", "path", "path"]], height_ratios=[1.0, 1.3]
    )
    labels = {"k": "scale k", "dx": "Δx (px)", "dy": "Δy (px)"}
    for column, key in enumerate(("k", "dx", "dy")):
        ax = axes[key]
        values = estimates[:, column]
        values = values[np.isfinite(values)]
        if values.size:
            ax.hist(
                values,
                bins=min(10, max(3, values.size)),
                color="tab:blue",
                alpha=0.7,
                label=f"per frame pair (n = {values.size})",
            )
        else:
            ax.text(
                0.5,
                0.5,
                "no per-frame estimate",
                ha="center",
                va="center",
                transform=ax.transAxes,
                fontsize=NOTE_SIZE,
                color="dimgrey",
            )
        ax.axvline(
            final[column], color="tab:red", linewidth=1.5, label=f"final {final[column]:.4g}"
        )
        ax.axvline(
            least[column],
            color="black",
            linewidth=1.0,
            linestyle="--",
            label=f"least squares {least[column]:.4g}",
        )
        ax.set_xlabel(labels[key])
        ax.set_ylabel("frame pairs")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=NOTE_SIZE - 1, loc="best")

    ax = axes["path"]
    cos, sin = math.cos(registration.rotation), math.sin(registration.rotation)
    ir_points = np.array(
        [entry["ir_head"] for entry in per_frame if entry.get("ir_head")], dtype=float
    ).reshape(-1, 2)
    eo_points = np.array(
        [entry["eo_head"] for entry in per_frame if entry.get("eo_head")], dtype=float
    ).reshape(-1, 2)
    mapped = np.column_stack(
        [
            registration.scale * (cos * eo_points[:, 0] - sin * eo_points[:, 1]) + registration.dx,
            registration.scale * (sin * eo_points[:, 0] + cos * eo_points[:, 1]) + registration.dy,
        ]
    )
    ax.plot(
        ir_points[:, 0],
        ir_points[:, 1],
        "o-",
        color="tab:orange",
        markersize=5,
        label="IR head-top",
    )
    ax.plot(
        mapped[:, 0],
        mapped[:, 1],
        "x--",
        color="tab:blue",
        markersize=6,
        label="EO head-top mapped to IR",
    )
    if not len(ir_points) and not len(eo_points):
        ax.text(
            0.5,
            0.5,
            "no head-top found",
            ha="center",
            va="center",
            transform=ax.transAxes,
            fontsize=NOTE_SIZE,
            color="dimgrey",
        )
    ax.invert_yaxis()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (IR column, px)")
    ax.set_ylabel("y (IR row, px)")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(fontsize=NOTE_SIZE, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
