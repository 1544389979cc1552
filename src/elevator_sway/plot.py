"""Figures of a run: rope midpoint, upper-left shoe force and plate gap against time (paper Figs 9-12, 14-16).

:func:`figure_spec` says what the figure shows (panels, lines, labels, colours); two renderers draw it:
:func:`plot_result` through matplotlib (a Figure to keep working on, or a PNG) and
:func:`elevator_sway.quickplot.write_png`, which writes the same panels as a PNG without importing matplotlib
(the command line's default: about 0.07 s of CPU instead of 0.5 s, docs/speed.md).
"""
from __future__ import annotations

import os
import textwrap
from dataclasses import dataclass, field

import numpy as np

__all__ = ["plot_result", "envelope", "figure_spec", "FigureSpec", "Panel", "Line", "FIGSIZE", "DPI"]

ENVELOPE_BINS = 1500
"""A line longer than twice this many samples is drawn as its min/max envelope over this many bins (the figure is
about 1000 pixels wide, so it looks the same and draws several times faster)."""
FIGSIZE = (9.0, 8.0)
"""Size of the figure [inch]."""
DPI = 110
"""Resolution of the PNG [pixel per inch]: 990 x 880 pixels."""
TITLE_CHARS = 125
"""Title lines longer than this many characters are wrapped: at 9 pt a line of DejaVu Sans averages about 7
pixels a character, so 125 characters stay inside the 990-pixel figure."""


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


@dataclass
class Line:
    """One drawn line: samples (already reduced by :func:`envelope`), colour (``#rrggbb``), width [pt], style
    (``"-"``, ``"--"`` or ``":"``) and legend label (None: not in a legend)."""

    t: np.ndarray
    y: np.ndarray
    color: str
    width: float
    style: str = "-"
    label: str | None = None


@dataclass
class Panel:
    """One set of axes: its y label, lines, horizontal reference lines (value, colour, width [pt], style), whether
    it has a legend (upper right), and the colour of its y label."""

    ylabel: str
    lines: list[Line]
    hlines: list[tuple[float, str, float, str]] = field(default_factory=list)
    legend: bool = False
    label_color: str = "#000000"


@dataclass
class FigureSpec:
    """What a run's figure shows: a title (``note`` as its second line), three panels stacked on one time axis,
    and optionally a second y axis on the right of the first panel (the rope length of a moving run)."""

    title: str
    panels: list[Panel]
    xlabel: str = "time [s]"
    twin: Panel | None = None
    y_bins: int = 5
    """At most this many intervals between y ticks (each tick is a costly object in matplotlib)."""


C0, C1, C2, C3 = "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728"  # matplotlib's first colours


def figure_spec(result, note: str | None = None) -> FigureSpec:
    """The panels of a run's figure (rope midpoint [m]; upper-left shoe roller and plate forces [N]; upper-left
    plate gap [mm]; rope length [m] on a second axis when the car moves). Returns a :class:`FigureSpec`."""
    t = result["time"]

    def line(y, color, width, style="-", label=None):
        return Line(*envelope(t, y), color, width, style, label)

    forces = [line(result["shoe.F_UL"], C1, 0.6, label="F_UL (roller)")]
    if np.any(result["plate.P_UL"] > 0):
        forces.append(line(result["plate.P_UL"], C3, 0.6, label="P_UL (retainer plate)"))
    panels = [Panel("rope midpoint y [m]", [line(result["rope.y_mid"], C0, 0.8)]),
              Panel("upper-left shoe force [N]", forces, legend=True),
              Panel("upper-left plate gap [mm]", [line(1e3 * result["plate.gap_UL"], C2, 0.6)],
                    hlines=[(0.0, "#000000", 0.5, "--")])]
    twin = None
    if np.ptp(result["drive.l"]) > 0:
        twin = Panel("rope length l [m]", [line(result["drive.l"], "#999999", 0.8, ":")], label_color="#808080")
    title = result.scenario.name + (f" - {result.scenario.description}" if result.scenario.description else "")
    lines = textwrap.wrap(title, TITLE_CHARS, break_on_hyphens=False) + (textwrap.wrap(note, TITLE_CHARS) if note
                                                                          else [])
    return FigureSpec("\n".join(lines), panels, twin=twin)


def margins(spec: FigureSpec) -> dict:
    """Fixed margins of the figure as fractions of its size (left, right, bottom, top, hspace): the three panels
    and their labels are always the same, so no layout engine is needed; each line of the title after the first
    lowers the top by 2 % of the height."""
    return dict(left=0.1, right=0.91 if spec.twin else 0.97, bottom=0.07, top=0.95 - 0.02 * spec.title.count("\n"),
                hspace=0.08)


def plot_result(result, path: str | os.PathLike | None = None, note: str | None = None):
    """Three stacked panels against time, drawn by matplotlib; saves a PNG to ``path`` if given (``note``: added
    to the title).

    With ``path`` the figure is drawn by the Agg canvas alone (pyplot is not imported: a command line run pays
    for neither pyplot nor a GUI backend); without it, through pyplot so that it shows in a notebook.
    Returns the matplotlib Figure.
    """
    spec = figure_spec(result, note)
    if path is not None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=FIGSIZE)
        FigureCanvasAgg(fig)
        axes = fig.subplots(3, 1, sharex=True)
    else:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)

    def draw(ax, panel):
        for ln in panel.lines:
            ax.plot(ln.t, ln.y, lw=ln.width, color=ln.color, ls=ln.style, label=ln.label)
        for value, color, width, style in panel.hlines:
            ax.axhline(value, color=color, lw=width, ls=style)
        ax.set_ylabel(panel.ylabel, color=panel.label_color)
        if panel.legend:
            ax.legend(loc="upper right", fontsize=8)

    for ax, panel in zip(axes, spec.panels):
        draw(ax, panel)
    axes[-1].set_xlabel(spec.xlabel)
    if spec.twin is not None:
        twin = axes[0].twinx()
        draw(twin, spec.twin)
        twin.locator_params(axis="y", nbins=spec.y_bins)  # as the Pillow renderer's second axis
    fig.suptitle(spec.title, fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.locator_params(axis="y", nbins=spec.y_bins)
    fig.subplots_adjust(**margins(spec))
    if path is not None:
        fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 1})  # fast zlib: the PNG is larger, not worse
    return fig
