"""Figures of a run: rope midpoint, upper-left shoe force and plate gap against time (paper Figs 9-12, 14-16)."""
from __future__ import annotations

import os

import numpy as np

__all__ = ["plot_result"]


def plot_result(result, path: str | os.PathLike | None = None, note: str | None = None):
    """Three stacked panels against time; saves a PNG to ``path`` if given (``note``: added to the title).
    Returns the matplotlib Figure."""
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    t = result["time"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True, constrained_layout=True)
    axes[0].plot(t, result["rope.y_mid"], lw=0.8, color="C0")
    axes[0].set_ylabel("rope midpoint y [m]")
    axes[1].plot(t, result["shoe.F_UL"], lw=0.6, color="C1", label="F_UL (roller)")
    if np.any(result["plate.P_UL"] > 0):
        axes[1].plot(t, result["plate.P_UL"], lw=0.6, color="C3", label="P_UL (retainer plate)")
    axes[1].set_ylabel("upper-left shoe force [N]")
    axes[1].legend(loc="upper right", fontsize=8)
    axes[2].plot(t, 1e3 * result["plate.gap_UL"], lw=0.6, color="C2")
    axes[2].axhline(0.0, color="k", lw=0.5, ls="--")
    axes[2].set_ylabel("upper-left plate gap [mm]")
    axes[2].set_xlabel("time [s]")
    moving = np.ptp(result["drive.l"]) > 0
    if moving:
        ax2 = axes[0].twinx()
        ax2.plot(t, result["drive.l"], color="0.6", lw=0.8, ls=":")
        ax2.set_ylabel("rope length l [m]", color="0.5")
    title = result.scenario.name + (f" - {result.scenario.description}" if result.scenario.description else "")
    if note:
        title += f"\n{note}"
    fig.suptitle(title, fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
