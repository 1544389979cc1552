"""Response measures of a run: peaks, steady amplitudes and impact measures (MODEL.md §9, §10).

A retainer-plate impact lasts a few milliseconds; its raw peak force depends
on the smallest change of Δt, N or the mode count. The kernel integrates every
shoe's contact force F and plate force P over every step (columns ``shoe.J_*``
and ``plate.J_*``, cumulative impulse [N.s]), so two impact measures that do
not depend on the output rate are available:

- impulse per impact: the plate impulse of each contact episode (consecutive
  output intervals with plate impulse), and the total plate impulse;
- low-passed force: the interval-mean force dJ/dt, filtered by a zero-phase
  4th-order Butterworth low-pass at ``cutoff`` (default 20 Hz, below the
  26 Hz first rail mode), and its peak.

Neither converges everywhere. Where the car rattles between its retainer
plates (parked near the top, the upper shaft of a run) the refinements Δt/2,
2N and twice the rail modes reorder the impacts, and no force measure of a
single trajectory converges to 2 %: docs/convergence.md lists, per named
experiment, which measures converge and the spread of the others
(``python benchmarks/convergence.py``).
"""
from __future__ import annotations

import numpy as np

from . import filters

__all__ = ["peaks", "clearance_measures", "interval_mean_force", "low_passed", "impact_measures", "steady_amplitude",
           "steady_force_amplitude", "steady_window", "moving_mask", "SHOES", "DEFAULT_CUTOFF"]

SHOES = ("UL", "UR", "LL", "LR")
DEFAULT_CUTOFF = 20.0
"""Low-pass cutoff of the low-passed force measures [Hz]."""


def peaks(result) -> dict[str, float]:
    """Peak |rope midpoint| [m], |car y| [m], |car a_y| [m/s2], max F and P per shoe [N], min gap per shoe [m]."""
    out = {"rope.y_mid": float(np.abs(result["rope.y_mid"]).max()),
           "car.y": float(np.abs(result["car.y"]).max()),
           "car.theta": float(np.abs(result["car.theta"]).max()),
           "car.a_y": float(np.abs(result["car.a_y"]).max())}
    for s in SHOES:
        out[f"shoe.F_{s}"] = float(result[f"shoe.F_{s}"].max())
    for s in SHOES:
        out[f"plate.P_{s}"] = float(result[f"plate.P_{s}"].max())
    for s in SHOES:
        out[f"plate.gap_{s}"] = float(result[f"plate.gap_{s}"].min())
    if "rope.y_max" in result.columns:
        out["rope.y_max"] = float(result["rope.y_max"].max())
    return out


def clearance_measures(result, clearance: float | None = None) -> dict[str, float]:
    """The rope along its length against the hoistway's clearance, from the ``rope.y_max`` column.

    ``clearance`` [m] defaults to the run's ``Parameters.clearance``. A sample exceeds when rope.y_max >
    clearance; the time of an exceedance is the output intervals that end at exceeding samples (the rule by
    which the solver accumulates ``rope.exceed_time`` and ``rope.exceedances``).

    Returns ``rope.y_max`` [m] (the peak over the run), ``rope.x_at_max`` [m] (distance from the sheave at that
    peak), ``rope.t_at_max`` [s], ``clearance`` [m], ``rope.exceedances`` (episodes of consecutive exceeding
    samples), ``rope.exceed_time`` [s], ``rope.first_exceedance`` [s] (nan if none).
    """
    c = float(result.params.clearance if clearance is None else clearance)
    if not (np.isfinite(c) and c > 0):
        raise ValueError(f"clearance = {clearance!r} must be a finite number > 0 [m]")
    t, y = result["time"], result["rope.y_max"]
    k = int(np.argmax(y))
    over = y > c
    starts = over & ~np.concatenate([[False], over[:-1]])
    time_over = float(np.sum(np.diff(t)[over[1:]]))
    first = float(t[np.argmax(over)]) if over.any() else float("nan")
    return {"rope.y_max": float(y[k]), "rope.x_at_max": float(result["rope.x_at_max"][k]), "rope.t_at_max": float(t[k]),
            "clearance": c, "rope.exceedances": float(starts.sum()), "rope.exceed_time": time_over,
            "rope.first_exceedance": first}


def interval_mean_force(result, name: str, grid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Mean force over each output interval from the cumulative impulse column ``name`` (e.g. ``plate.J_UL``);
    with ``grid`` [s], over the intervals of that grid instead (the impulse interpolated there: exact at grid
    times that are output times, so two runs with different output rates compare on one grid).

    Returns (interval mid times [s], mean force [N]).
    """
    t = result["time"] if grid is None else np.asarray(grid, dtype=float)
    J = result[name] if grid is None else np.interp(t, result["time"], result[name])
    return 0.5 * (t[1:] + t[:-1]), np.diff(J) / np.diff(t)


def low_passed(result, name: str, cutoff: float = DEFAULT_CUTOFF) -> tuple[np.ndarray, np.ndarray]:
    """Zero-phase Butterworth low-pass (order 4, ``cutoff`` Hz) of the interval-mean force; (t [s], F [N])."""
    t, f = interval_mean_force(result, name)
    fs = 1.0 / np.median(np.diff(t))
    if cutoff >= 0.5 * fs:
        raise ValueError(f"cutoff = {cutoff} Hz must lie below the Nyquist frequency {0.5 * fs:g} Hz of the output")
    # filters.py, not scipy.signal: importing scipy.signal takes longer than a short run's simulation
    return t, filters.lowpass_zero_phase(f, cutoff, fs, order=4) if f.size > 27 else f


def impact_measures(result, cutoff: float = DEFAULT_CUTOFF) -> dict[str, float]:
    """Converging impact measures per shoe.

    Returns, for each shoe XX: ``plate.impulse_total_XX`` [N.s] (all plate
    contact), ``plate.impacts_XX`` (number of contact episodes),
    ``plate.impulse_max_XX`` [N.s] (largest impulse of one episode),
    ``plate.P_lp_XX`` [N] and ``shoe.F_lp_XX`` [N] (peaks of the low-passed
    plate and shoe forces).
    """
    out: dict[str, float] = {}
    for s in SHOES:
        dJ = np.diff(result[f"plate.J_{s}"])
        contact = dJ > 0
        episodes = []
        acc = 0.0
        for c, d in zip(contact, dJ):
            if c:
                acc += d
            elif acc > 0:
                episodes.append(acc)
                acc = 0.0
        if acc > 0:
            episodes.append(acc)
        out[f"plate.impulse_total_{s}"] = float(result[f"plate.J_{s}"][-1] - result[f"plate.J_{s}"][0])
        out[f"plate.impacts_{s}"] = float(len(episodes))
        out[f"plate.impulse_max_{s}"] = float(max(episodes)) if episodes else 0.0
        out[f"plate.P_lp_{s}"] = float(low_passed(result, f"plate.J_{s}", cutoff)[1].max())
        out[f"shoe.F_lp_{s}"] = float(low_passed(result, f"shoe.J_{s}", cutoff)[1].max())
    return out


def steady_amplitude(t: np.ndarray, x: np.ndarray, t_from: float, t_to: float | None = None) -> float:
    """Half the peak-to-peak of x over t_from <= t <= t_to (units of x)."""
    m = (t >= t_from) & (t <= (t_to if t_to is not None else t[-1]))
    if not m.any():
        raise ValueError(f"no samples between t = {t_from} and {t_to}")
    return 0.5 * float(x[m].max() - x[m].min())


def moving_mask(t: np.ndarray, drive) -> np.ndarray:
    """Where the car moves: a boolean array, True where ``drive.t_start <= t <= drive.t_end`` (``t`` [s], ``drive`` a
    run's :class:`~elevator_sway.profile.Profile`)."""
    t = np.asarray(t)
    return (t >= drive.t_start) & (t <= drive.t_end)


def steady_window(result) -> tuple[float, float]:
    """The window [s] in which a run's response is steady: the last half of a parked run, the cruise of a drive run."""
    drive = result.scenario.drive
    if hasattr(drive, "times"):  # a seven-stage Profile: the constant-speed stage
        start = drive.t_start + 2 * drive.times.t_j + drive.times.t_a
        return start, start + drive.times.t_v
    t = result["time"]
    return 0.5 * (t[0] + t[-1]), t[-1]


def steady_force_amplitude(result, shoe: str = "UL", window: tuple[float, float] | None = None) -> float:
    """Steady contact-force amplitude of a shoe [N]: sqrt(2) x RMS of the force fluctuation in the steady window.

    Uses the interval-mean force from the cumulative impulse (so every impact
    inside an output interval counts, whatever the output rate); for a sine it
    is the sine's amplitude. It depends on the impacts far less than a peak
    does, but converges to 2 % in only some named experiments
    (docs/convergence.md lists which).
    """
    a, b = window if window is not None else steady_window(result)
    t, f = interval_mean_force(result, f"shoe.J_{shoe}")
    m = (t >= a) & (t <= b)
    if m.sum() < 2:
        raise ValueError(f"no samples in the steady window [{a}, {b}] s")
    return float(np.sqrt(2.0) * np.std(f[m]))
