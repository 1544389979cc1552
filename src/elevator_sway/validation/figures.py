"""The paper's Figures 8-16 drawn from this model's runs (Figures 17-19 come from :func:`elevator_sway.sweep.table2_figures`).

Each function takes :class:`~elevator_sway.simulate.Result` objects and returns a
matplotlib Figure; :func:`png_base64` turns a Figure into the base64 text of a
PNG for an HTML data URI. Panels follow the paper's captions: (a), (b), (c).
Contact forces are drawn raw (thin) and 20 Hz low-passed (thick): raw impact
peaks do not converge (MODEL.md §9), the low-passed force does.
"""
from __future__ import annotations

import base64
import io

import numpy as np

__all__ = ["png_base64", "file_base64", "figure8", "figure_parked", "figure12", "figure13", "figure14", "figure15",
           "figure16", "stage_windows", "crosscheck_overlay"]

DPI = 80


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def png_base64(fig) -> str:
    """The Figure as a PNG, base64-encoded (ASCII); closes the Figure."""
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def file_base64(path) -> str:
    """A PNG file's bytes, base64-encoded (ASCII)."""
    with open(path, "rb") as fh:
        return base64.b64encode(fh.read()).decode("ascii")


def stage_windows(result) -> dict[str, tuple[float, float]]:
    """Time windows [s] of a run's stages: acceleration (1-3), cruise (4), deceleration (5-7)."""
    pr = result.scenario.drive
    tj, ta, tv = pr.times.t_j, pr.times.t_a, pr.times.t_v
    acc = (pr.t_start, pr.t_start + 2 * tj + ta)
    cruise = (acc[1], acc[1] + tv)
    return {"acceleration": acc, "cruise": cruise, "deceleration": (cruise[1], cruise[1] + 2 * tj + ta)}


def _shade_stages(ax, result) -> None:
    colours = {"acceleration": "tab:green", "cruise": "tab:blue", "deceleration": "tab:red"}
    for name, (a, b) in stage_windows(result).items():
        ax.axvspan(a, b, color=colours[name], alpha=0.07, lw=0)


def _force_panel(ax, result, shoe: str = "UL") -> None:
    from .. import measures

    ax.plot(result.time, result[f"shoe.F_{shoe}"], lw=0.4, color="0.65", label=f"F_{shoe} raw")
    t, f = measures.low_passed(result, f"shoe.J_{shoe}")
    ax.plot(t, f, lw=1.0, color="C1", label=f"F_{shoe}, 20 Hz low-pass")
    ax.set_ylabel(f"contact force F_{shoe} [N]")
    ax.legend(loc="upper right", fontsize=7)


def _finish(fig, axes, title: str):
    for ax in np.atleast_1d(axes):
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=9)
    return fig


def figure8(bottom, fe_series: dict | None = None, fe_label: str = "FE reference"):
    """Fig. 8: the bottom landing, (a) rope midpoint, (b) upper-left retainer-plate force; FE overlay if given.

    ``fe_series`` is one case of a cross-check's ``series`` ({"time", "zhai": {...}, "ref": {...}}).
    """
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True, constrained_layout=True)
    t = bottom.time
    axes[0].plot(t, bottom["rope.y_mid"], lw=0.8, color="C0", label="this model (modified Zhai)")
    axes[1].plot(t, bottom["plate.P_UL"], lw=0.6, color="C3", label="this model (modified Zhai)")
    if fe_series is not None:
        ref = fe_series.get("ref", {})
        tr = np.asarray(fe_series.get("time", []))
        if "rope.y_mid" in ref and tr.size:
            axes[0].plot(tr, np.asarray(ref["rope.y_mid"]), lw=0.8, ls="--", color="k", label=fe_label)
        if "plate.P_UL" in ref and tr.size:
            axes[1].plot(tr, np.asarray(ref["plate.P_UL"]), lw=0.8, ls="--", color="k", label=fe_label)
        elif "plate.J_UL" in ref and tr.size > 1:  # the FE gives the plate impulse: compare interval-mean forces
            mid = 0.5 * (tr[1:] + tr[:-1])
            axes[1].plot(mid, np.diff(np.asarray(ref["plate.J_UL"])) / np.diff(tr), lw=0.8, ls="--", color="k",
                         label=f"{fe_label}, interval-mean dJ/dt")
            zhai = fe_series.get("zhai", {})
            if "plate.J_UL" in zhai:
                axes[1].plot(mid, np.diff(np.asarray(zhai["plate.J_UL"])) / np.diff(tr), lw=0.8, color="C0",
                             label="this model, interval-mean dJ/dt (same samples)")
    axes[0].set_ylabel("(a) rope midpoint y [m]")
    axes[1].set_ylabel("(b) plate force P_UL [N]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=7)
    title = "this model against the FE model" if fe_series is not None else "this model (FE cross-check not available)"
    return _finish(fig, axes, f"Figure 8: bottom landing, {title}")


def figure_parked(result, number: int, where: str):
    """Figs. 9-11: a parked car, (a) rope midpoint, (b) upper-left shoe contact force."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True, constrained_layout=True)
    axes[0].plot(result.time, result["rope.y_mid"], lw=0.8, color="C0")
    axes[0].set_ylabel("(a) rope midpoint y [m]")
    _force_panel(axes[1], result)
    axes[1].set_ylabel("(b) upper-left contact force [N]")
    axes[1].set_xlabel("time [s]")
    return _finish(fig, axes, f"Figure {number}: car parked at the {where} landing ({result.scenario.description})")


def figure12(parked: dict):
    """Fig. 12: upper-left plate gap s = d0 - delta at the (a) bottom, (b) middle, (c) top landing."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    for ax, (label, name) in zip(axes, (("(a) bottom", "bottom"), ("(b) middle", "middle"), ("(c) top", "top"))):
        r = parked[name]
        ax.plot(r.time, 1e3 * r["plate.gap_UL"], lw=0.6, color="C2")
        ax.axhline(0.0, color="k", lw=0.6, ls="--")
        ax.set_ylabel(f"{label}\ngap s_UL [mm]")
    axes[-1].set_xlabel("time [s]")
    return _finish(fig, axes, "Figure 12: retainer plate to rail relative displacement, upper-left shoe "
                              "(s <= 0: plate on the rail)")


def figure13(profile, t_rest: float = 0.0):
    """Fig. 13: the seven-stage operating profile: l(t), v(t), a(t), jerk(t)."""
    plt = _plt()
    t = np.linspace(profile.t_start - t_rest, profile.t_end + t_rest, 4001)
    l, v, a, j = profile.evaluate(t)
    fig, axes = plt.subplots(4, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    for ax, y, label in zip(axes, (l, v, a, j), ("l(t) [m]", "v(t) [m/s]", "a(t) [m/s2]", "jerk(t) [m/s3]")):
        ax.plot(t, y, lw=1.0)
        ax.set_ylabel(label)
    tj, ta, tv = profile.times.t_j, profile.times.t_a, profile.times.t_v
    edges = np.cumsum([profile.t_start, tj, ta, tj, tv, tj, ta, tj])
    for ax in axes:
        for e in edges:
            ax.axvline(e, color="0.6", lw=0.5, ls=":")
    for k in range(7):
        axes[0].text(0.5 * (edges[k] + edges[k + 1]), l.max(), str(k + 1), ha="center", va="top", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return _finish(fig, axes, f"Figure 13: operating profile (t_j = {tj:g} s, t_a = {ta:g} s, t_v = {tv:g} s; "
                              "v > 0 going down)")


def _two_runs(up, down, draw, number: int, title: str, ylabel: str):
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.6), constrained_layout=True)
    for ax, r, label in ((axes[0], up, "(a) upward"), (axes[1], down, "(b) downward")):
        _shade_stages(ax, r)
        draw(ax, r)
        ax.set_ylabel(f"{label}\n{ylabel}")
    axes[-1].set_xlabel("time [s] (shaded: acceleration / cruise / deceleration)")
    return _finish(fig, axes, f"Figure {number}: {title}")


def figure14(up, down):
    """Fig. 14: rope midpoint at v_max = 5 m/s, (a) up, (b) down; rope length on a second axis."""
    def draw(ax, r):
        ax.plot(r.time, r["rope.y_mid"], lw=0.7, color="C0")
        ax2 = ax.twinx()
        ax2.plot(r.time, r["drive.l"], lw=0.8, ls=":", color="0.5")
        ax2.set_ylabel("rope length l [m]", color="0.5", fontsize=8)

    return _two_runs(up, down, draw, 14, "rope midpoint displacement, v_max = 5 m/s", "rope midpoint y [m]")


def figure15(up, down):
    """Fig. 15: upper-left shoe contact force at v_max = 5 m/s, (a) up, (b) down."""
    return _two_runs(up, down, lambda ax, r: _force_panel(ax, r), 15, "guide shoe contact force, v_max = 5 m/s",
                     "F_UL [N]")


def figure16(up, down):
    """Fig. 16: upper-left plate gap at v_max = 5 m/s, (a) up, (b) down."""
    def draw(ax, r):
        ax.plot(r.time, 1e3 * r["plate.gap_UL"], lw=0.6, color="C2")
        ax.axhline(0.0, color="k", lw=0.6, ls="--")

    return _two_runs(up, down, draw, 16, "retainer plate to rail relative displacement (upper left), v_max = 5 m/s",
                     "gap s_UL [mm]")


def crosscheck_overlay(case: str, series: dict, ref_label: str):
    """One panel per signal: this model against the reference of a cross-check case."""
    plt = _plt()
    zhai, ref = series.get("zhai", {}), series.get("ref", {})
    names = [n for n in zhai if n in ref] or list(zhai) or list(ref)
    t = np.asarray(series.get("time", []))
    t_ref = np.asarray(series.get("time_ref", t))
    fig, axes = plt.subplots(max(1, len(names)), 1, figsize=(8, 1.9 * max(1, len(names)) + 0.6), sharex=True,
                             constrained_layout=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        if name in zhai:
            ax.plot(t, np.asarray(zhai[name]), lw=0.8, label="this model (Zhai)")
        if name in ref:
            tr = t_ref if np.asarray(ref[name]).size == t_ref.size else t
            ax.plot(tr, np.asarray(ref[name]), lw=0.8, ls="--", color="k", label=ref_label)
        ax.set_ylabel(name, fontsize=8)
        ax.legend(loc="upper right", fontsize=7)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{case}: this model against {ref_label}", fontsize=9)
    return fig
