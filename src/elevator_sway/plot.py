"""Figures of a run: rope midpoint, upper-left shoe force and plate gap against time (paper Figs 9-12, 14-16)."""
from __future__ import annotations

import os

import numpy as np

__all__ = ["plot_result", "envelope"]

ENVELOPE_BINS = 1500
"""A line longer than twice this many samples is drawn as its min/max envelope over this many bins (the figure is
about 1000 pixels wide, so it looks the same and draws several times faster)."""


def envelope(t: np.ndarray, y: np.ndarray, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """The samples to draw for (t, y): all of them if few, else each bin's minimum and maximum in time order.

    Every extreme of ``y`` survives, so peaks stay visible. Returns (t [unit of t], y [unit of y]).
    """
    n = t.size
    if n <= 2 * bins:
        return t, y
    width = -(-n // bins)  # samples per bin (the last bin padded with the last sample)
    padded = np.concatenate([y, np.full(bins * width - n, y[-1])]).reshape(bins, width)
    start = np.arange(bins) * width
    idx = np.unique(np.minimum(np.concatenate([start + padded.argmin(axis=1), start + padded.argmax(axis=1)]), n - 1))
    return t[idx], y[idx]


def plot_result(result, path: str | os.PathLike | None = None, note: str | None = None):
    """Three stacked panels against time; saves a PNG to ``path`` if given (``note``: added to the title).

    With ``path`` the figure is drawn by the Agg canvas alone (pyplot is not imported: a command line run pays
    for neither pyplot nor a GUI backend); without it, through pyplot so that it shows in a notebook.
    Returns the matplotlib Figure.
    """
    if path is not None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(9, 8))
        FigureCanvasAgg(fig)
        axes = fig.subplots(3, 1, sharex=True)
    else:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    t = result["time"]

    def line(ax, y, **kw):
        ax.plot(*envelope(t, y), **kw)

    line(axes[0], result["rope.y_mid"], lw=0.8, color="C0")
    axes[0].set_ylabel("rope midpoint y [m]")
    line(axes[1], result["shoe.F_UL"], lw=0.6, color="C1", label="F_UL (roller)")
    if np.any(result["plate.P_UL"] > 0):
        line(axes[1], result["plate.P_UL"], lw=0.6, color="C3", label="P_UL (retainer plate)")
    axes[1].set_ylabel("upper-left shoe force [N]")
    axes[1].legend(loc="upper right", fontsize=8)
    line(axes[2], 1e3 * result["plate.gap_UL"], lw=0.6, color="C2")
    axes[2].axhline(0.0, color="k", lw=0.5, ls="--")
    axes[2].set_ylabel("upper-left plate gap [mm]")
    axes[2].set_xlabel("time [s]")
    moving = np.ptp(result["drive.l"]) > 0
    if moving:
        ax2 = axes[0].twinx()
        line(ax2, result["drive.l"], color="0.6", lw=0.8, ls=":")
        ax2.set_ylabel("rope length l [m]", color="0.5")
    title = result.scenario.name + (f" - {result.scenario.description}" if result.scenario.description else "")
    if note:
        title += f"\n{note}"
    fig.suptitle(title, fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.locator_params(axis="y", nbins=5)  # each tick is a costly object: a few are enough here
    # fixed margins instead of a layout engine: the three panels and labels are always the same
    fig.subplots_adjust(left=0.1, right=0.91 if moving else 0.97, bottom=0.07, top=0.93 if note else 0.95,
                        hspace=0.08)
    if path is not None:
        fig.savefig(path, dpi=110, pil_kwargs={"compress_level": 1})  # fast zlib: the PNG is larger, not worse
    return fig
