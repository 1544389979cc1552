"""The paper's findings (docs/model.md §10): what the paper says, the criterion, this model's numbers, a verdict.

:func:`findings` computes every finding from the runs of :func:`elevator_sway.validation.report.model_runs`
and the Table 2 sweep rows; ``elevator-sway report`` shows them and ``tests/test_findings.py`` uses the same
criteria.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .external import External

__all__ = ["Finding", "findings", "FINDING_FUNCTIONS", "SEP", "UNEXPECTED", "RESONANCE_FACTOR", "EARLY_LATE_FACTOR",
           "EARLY_BEFORE", "LATE_AFTER", "STAGE_FACTOR", "early_late", "cruise_spectrum", "SPREAD", "NOT_CONVERGED",
           "REFINEMENTS", "refined_parameters", "RANK_CORRELATION", "GROWTH_FACTOR"]

# The criteria, shared with tests/test_findings.py (the report checks the paper's claims with them; the tests
# assert or pin what this model does with the same numbers).
RESONANCE_FACTOR = 4.0
"""Parked: the peak rope midpoint at the bottom landing exceeds this many times the middle's and the top's."""
EARLY_LATE_FACTOR = 4.0
"""Parked: the early contact-force deviation exceeds this many times the late one."""
EARLY_BEFORE, LATE_AFTER = 20.0, 60.0
"""[s]: 'early' is before EARLY_BEFORE, 'late' after LATE_AFTER (runs of 120 s)."""
STAGE_FACTOR = 2.0
"""A contact-force amplitude 'far larger' than another: more than this many times."""

RANK_CORRELATION = 0.8
"""A measure 'grows with v_max': its Spearman rank correlation with v_max is at least this [-] ..."""
GROWTH_FACTOR = 1.2
"""... and its 10 m/s value at least this many times its 1 m/s value (Figures 18, 19)."""

REFINEMENTS = ("dt/2", "2N", "2 modes")
"""The refined runs of the convergence study (benchmarks/convergence.py), each against the run at the defaults."""


def refined_parameters(refinement: str, base_dt: float, params):
    """The Parameters of a refined run: ``params`` with dt halved from ``base_dt`` [s] (the base run's smallest
    automatic step, held for the whole run), the rope segments doubled or the rail modes doubled."""
    if refinement == "dt/2":
        return params.replace(dt=base_dt / 2)
    if refinement == "2N":
        return params.replace(n_rope_segments=2 * params.n_rope_segments)
    if refinement == "2 modes":
        return params.replace(n_rail_modes=2 * params.n_rail_modes)
    raise ValueError(f"refinement = {refinement!r} must be one of {', '.join(REFINEMENTS)}")


# How far the travel measures move under dt/2, 2N and 2 modes (benchmarks/convergence.py, docs/convergence.md):
# the largest relative change measured over the runs a finding uses. tests/test_findings.py asserts the findings
# on the measures that converge and holds these spreads (the slow tests re-measure them).
SPREAD = {
    "rope_up": 0.0002,         # peak rope midpoint, the 10 up runs (converged)
    "rope_down": 0.033,        # peak rope midpoint, the 10 down runs: not converged (1 %) in 7 of them
    "penetration": 0.021,      # peak plate penetration d0 - s while moving, Table 2 (within 2.1 %)
    "stage_up": 0.102,         # steady F_UL amplitude per stage, up-5: the deceleration (arrival in the upper shaft)
    "stage_down": 0.173,       # steady F_UL amplitude per stage, down-5: acceleration 16.9 %, cruise 17.3 %
    "lowpass_moving": 0.60,    # 20 Hz low-passed force peak while moving, Table 2: 7-60 %
}
"""Largest relative change [-] of each travel measure under dt/2, 2N and 2 modes."""

NOT_CONVERGED = {
    "stage": ("not converged (docs/convergence.md): the stage amplitudes in the upper shaft move by up to "
              f"{100 * SPREAD['stage_up']:.0f} % (up-5, deceleration) and {100 * SPREAD['stage_down']:.0f} % "
              "(down-5) under dt/2, 2N and 2 modes; the ordering of the stages holds in all four runs"),
    "rope_down": ("the down runs' peak rope midpoint is not converged (docs/convergence.md): it moves by up to "
                  f"{100 * SPREAD['rope_down']:.1f} % under dt/2, 2N and 2 modes, less than the margins here"),
    "lowpass_moving": ("not converged (docs/convergence.md): the 20 Hz low-passed peak while moving moves by up to "
                       f"{100 * SPREAD['lowpass_moving']:.0f} % under dt/2, 2N and 2 modes (one impact sets it)"),
    "lowpass_up": ("the rank correlation was 0.66 / 0.73 / 0.90 / 0.71 at the defaults / dt/2 / 2N / 2 modes: "
                   "this verdict is not robust"),
    "lowpass_down": "the rank correlation stayed <= -0.03 at the defaults, dt/2, 2N and 2 modes: the verdict holds",
}
"""Notes added to the evidence of the findings that rest on a measure that does not converge."""


@dataclass
class Finding:
    """One of the paper's findings: what the paper says, what this model gives, and the verdict."""

    figures: str
    claim: str
    criterion: str
    evidence: str
    status: str  # "PASS", "FAIL" or "N/A"
    reason: str = ""


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _steady_rope(r) -> float:
    from elevator_sway import measures

    a, b = measures.steady_window(r)
    return measures.steady_amplitude(r.time, r["rope.y_mid"], a, b)


def _upper_shaft_reason(p) -> str:
    import elevator_sway as es

    w = 2 * 3.141592653589793 / p.T1
    psi = float(es.mode_shape(p.H - p.rope_length_at_landing(p.n_landings), p.H))
    move = p.m_car * w**2 * p.A_roof * psi / (4 * p.k_e)
    return (f"MODEL.md §10 (1), README findings table: to follow the {p.A_roof:g} m, {p.T1:g} s sway at the top "
            f"landing the car must move m_c w^2 A psi / (4 k_e) = {1e3 * move:.1f} mm against its rails, beyond the "
            f"{1e3 * p.delta0:.1f} mm roller lift-off: in the upper shaft the rollers lift off and the retainer plates "
            "hit every cycle, so the car's position in the shaft, not the rope, sets the contact force there.")


SEP = "\n\n"
"""Separates the parts of a finding's reason (each part is listed once on the page)."""

UNEXPECTED = "Not explained: README.md reports this finding as reproduced; a FAIL here is a regression to investigate."


def early_late(r, f0: float) -> tuple[float, float]:
    """Largest |F_UL - f0| of the 20 Hz low-passed force before EARLY_BEFORE and after LATE_AFTER [N]."""
    from elevator_sway import measures

    t, f = measures.low_passed(r, "shoe.J_UL")
    dev = abs(f - f0)
    return float(dev[t < EARLY_BEFORE].max()), float(dev[t > LATE_AFTER].max())


def cruise_spectrum(r, shoe: str = "UL"):
    """Amplitude spectrum of the shoe's interval-mean force in the cruise: (frequencies [Hz], amplitudes [N])."""
    import numpy as np

    from elevator_sway import measures

    from .figures import stage_windows

    a, b = stage_windows(r)["cruise"]
    t, f = measures.interval_mean_force(r, f"shoe.J_{shoe}")
    m = (t >= a) & (t <= b)
    x = f[m] - f[m].mean()
    win = np.hanning(x.size)
    return np.fft.rfftfreq(x.size, float(np.median(np.diff(t)))), np.abs(np.fft.rfft(x * win)) * 2 / win.sum()


def _envelope(t, y, width: float = 2.0):
    """Running max of |y| over windows of ``width`` seconds: (window centres [s], envelope)."""
    import numpy as np

    edges = np.arange(t[0], t[-1] + width, width)
    idx = np.searchsorted(t, edges)
    centres, env = [], []
    for a, b, e in zip(idx[:-1], idx[1:], edges[:-1]):
        if b > a:
            centres.append(e + 0.5 * width)
            env.append(np.abs(y[a:b]).max())
    return np.array(centres), np.array(env)


def _zero_crossing_rate(t, y) -> float:
    """Mean frequency from the zero crossings of y - mean(y) [Hz]."""
    import numpy as np

    x = y - y.mean()
    n = np.count_nonzero(np.signbit(x[1:]) != np.signbit(x[:-1]))
    return n / (2.0 * (t[-1] - t[0])) if t[-1] > t[0] else float("nan")


FINDING_FUNCTIONS: list = []
"""The registry: one function per paper figure (or group of figures), in the paper's order; each takes the
:class:`_Context` and returns its findings."""


def _paper_figure(figures: str):
    """Register a finding function for the paper's ``figures``."""
    def register(function):
        function.figures = figures
        FINDING_FUNCTIONS.append(function)
        return function
    return register


class _Context:
    """What the finding functions share: the runs, the Table 2 rows, the FE cross-check, and measures that more
    than one figure uses (computed once)."""

    def __init__(self, runs: dict, table2_rows: list[dict], fe: External | None) -> None:
        import elevator_sway as es

        self.runs, self.table2_rows, self.fe = runs, table2_rows, fe
        self.p = es.Parameters()
        self.landings = {"bottom": 1, "middle": 28, "top": 55}
        self.parked = {k: runs[k] for k in self.landings}
        self.upper = _upper_shaft_reason(self.p)
        self.up, self.down = runs["up-5"], runs["down-5"]
        self.pr = self.up.scenario.drive

    @functools.cached_property
    def f1(self) -> dict:
        """Bessel fundamental of the rope at each parked landing [Hz]."""
        from elevator_sway import rope

        p = self.p
        return {k: float(rope.string_frequencies(p.rope_length_at_landing(n), p.m_car, p.rho, p.g, 1)[0])
                for k, n in self.landings.items()}

    @functools.cached_property
    def force(self) -> dict:
        """Steady F_UL amplitude at each parked landing [N]."""
        from elevator_sway import measures

        return {k: measures.steady_force_amplitude(r, "UL") for k, r in self.parked.items()}

    @functools.cached_property
    def rope_amp(self) -> dict:
        """Steady rope-midpoint amplitude at each parked landing [m]."""
        return {k: _steady_rope(r) for k, r in self.parked.items()}

    @functools.cached_property
    def order_f(self) -> list:
        """The parked landings ordered by their steady F_UL amplitude."""
        return sorted(self.landings, key=self.force.get)


@_paper_figure("8")
def fig8(ctx: _Context) -> list[Finding]:
    """Figure 8: the modified Zhai method against the FE model, and its speed."""
    fe = ctx.fe
    out: list[Finding] = []
    # Fig. 8: against the FE model (the paper: ANSYS; here: OpenSees, if that cross-check ran)
    claim8 = "The modified Zhai method agrees with the finite-element (ANSYS) model at the bottom landing"
    crit8 = "OpenSees FE cross-check, bottom-landing case: rope midpoint peak and RMS within 10 %"
    claim8b = "and is faster than the FE model (paper: 6 min 1 s against 21 min 38 s)"
    crit8b = "wall time of this model below the FE model's, same case"
    if fe is None or not fe.ok:
        why = ("cross-checks skipped (--skip-crosschecks)" if fe is None
               else f"OpenSees cross-check not available: {fe.reason.splitlines()[0]}")
        out.append(Finding("8", claim8, crit8, "-", "N/A", why))
        out.append(Finding("8", claim8b, crit8b, "-", "N/A", why))
    else:
        rows = [r for r in fe.value.get("rows", []) if "rope" in str(r.get("signal", ""))]
        bottom = [r for r in rows if "bottom" in str(r.get("case", ""))] or rows
        if not bottom:
            out.append(Finding("8", claim8, crit8, "-", "N/A", "the FE cross-check has no rope-midpoint row"))
        else:
            r0 = bottom[0]
            ok = abs(float(r0["peak_diff_pct"])) <= 10 and abs(float(r0["rms_diff_pct"])) <= 10
            ev = (f"{r0['case']}: peak {float(r0['peak_zhai']):.4g} vs {float(r0['peak_ref']):.4g} m "
                  f"({float(r0['peak_diff_pct']):+.1f} %), RMS {float(r0['rms_zhai']):.4g} vs {float(r0['rms_ref']):.4g} m "
                  f"({float(r0['rms_diff_pct']):+.1f} %)")
            out.append(Finding("8", claim8, crit8, ev, _verdict(ok),
                               "" if ok else "see the OpenSees cross-check's notes below"))
        timing = fe.value.get("timing", [])
        tb = [t for t in timing if "bottom" in str(t.get("case", ""))] or timing
        if tb:
            t0 = tb[0]
            ok = float(t0["zhai_s"]) < float(t0["ref_s"])
            out.append(Finding("8", claim8b, crit8b, f"{t0['case']}: {float(t0['zhai_s']):.3g} s against "
                               f"{float(t0['ref_s']):.3g} s (FE)", _verdict(ok),
                               "" if ok else "the FE reference ran faster than this model"))
        else:
            out.append(Finding("8", claim8b, crit8b, "-", "N/A", "the FE cross-check reports no timing"))
    return out


@_paper_figure("9-11")
def figs9_11(ctx: _Context) -> list[Finding]:
    """Figures 9-11: the parked car: resonance at the bottom, early forces, the steady force."""
    import numpy as np


    p, landings, parked, upper = ctx.p, ctx.landings, ctx.parked, ctx.upper
    f1, force, rope_amp = ctx.f1, ctx.force, ctx.rope_amp
    out: list[Finding] = []
    # Figs. 9-11: parked car
    peak = {k: float(np.abs(r["rope.y_mid"]).max()) for k, r in parked.items()}
    ok = abs(f1["bottom"] * p.T1 - 1) < 0.1 and peak["bottom"] > RESONANCE_FACTOR * max(peak["middle"], peak["top"])
    out.append(Finding(
        "9-11", "Parked, the rope resonates at the bottom landing (its fundamental close to the building's), "
        "and its amplitude falls rapidly higher up",
        f"Bessel f1 at the bottom within 10 % of 1/T1; peak rope midpoint at the bottom > {RESONANCE_FACTOR:g}x "
        "middle and top",
        f"f1 = {f1['bottom']:.3f} / {f1['middle']:.3f} / {f1['top']:.2f} Hz (building {1 / p.T1:.3f} Hz); peak "
        f"{peak['bottom']:.3f} / {peak['middle']:.3f} / {peak['top']:.3f} m (bottom / middle / top)",
        _verdict(ok), "" if ok else UNEXPECTED))
    for where in landings:
        early, late = early_late(parked[where], p.f0)
        ok = early > EARLY_LATE_FACTOR * late
        reason = ""
        if not ok:
            reason = (UNEXPECTED if where != "bottom" else
                      "README findings table: at the bottom the resonant rope keeps building up and beats "
                      f"(f1 = {f1['bottom']:.3f} Hz against {1 / p.T1:.3f} Hz), so the late forces are as large as the "
                      "early ones; the early lag is there but the rope's growth hides it.")
        out.append(Finding(
            {"bottom": "9", "middle": "10", "top": "11"}[where],
            f"Early contact forces are high (the car lags the rails) and fall as the response settles: "
            f"{where} landing", f"max |F_UL - f0| (20 Hz low-pass) for t < {EARLY_BEFORE:g} s > {EARLY_LATE_FACTOR:g}x that for "
            f"t > {LATE_AFTER:g} s",
            f"early {early:.1f} N, late {late:.1f} N (ratio {early / late:.2f})", _verdict(ok), reason))
    ok = force["bottom"] > force["middle"] and force["bottom"] > force["top"]
    ev = (f"steady F_UL amplitude {force['bottom']:.0f} / {force['middle']:.0f} / {force['top']:.0f} N; steady rope "
          f"amplitude {rope_amp['bottom']:.3f} / {rope_amp['middle']:.3f} / {rope_amp['top']:.3f} m (bottom / middle / top)")
    out.append(Finding("9-11", "The steady contact force is much higher at the bottom landing than at the other two",
                       "steady F_UL amplitude (sqrt 2 x RMS, last 60 s) at the bottom > middle and > top", ev,
                       _verdict(ok), "" if ok else upper))
    order_f = ctx.order_f
    order_r = sorted(landings, key=rope_amp.get)
    ok = order_f == order_r
    out.append(Finding("9-11", "The contact force increases with the rope's vibration amplitude",
                       "the three landings rank the same by steady F_UL amplitude as by steady rope amplitude",
                       f"by force: {' < '.join(order_f)}; by rope: {' < '.join(order_r)}", _verdict(ok),
                       "" if ok else upper))
    return out


@_paper_figure("12")
def fig12(ctx: _Context) -> list[Finding]:
    """Figure 12: the plate gap follows the contact force."""
    import numpy as np

    from elevator_sway import measures

    landings, parked, upper, order_f = ctx.landings, ctx.parked, ctx.upper, ctx.order_f
    out: list[Finding] = []
    # Fig. 12: plate gap resembles the contact force
    corr = {}
    for k, r in parked.items():
        corr[k] = float(np.corrcoef(r["shoe.F_UL"], -r["plate.gap_UL"])[0, 1])
    gap_amp = {k: measures.steady_amplitude(r.time, r["plate.gap_UL"], *measures.steady_window(r)) for k, r in parked.items()}
    order_g = sorted(landings, key=gap_amp.get)
    ok = min(corr.values()) > 0.9 and order_g == order_f
    out.append(Finding(
        "12", "The plate-to-rail relative displacement follows the same pattern as the contact force",
        "correlation of F_UL with -s_UL > 0.9 at every landing, and the landings rank the same by steady gap "
        "amplitude as by steady force amplitude",
        f"correlation {corr['bottom']:.3f} / {corr['middle']:.3f} / {corr['top']:.3f}; steady gap amplitude "
        f"{1e3 * gap_amp['bottom']:.2f} / {1e3 * gap_amp['middle']:.2f} / {1e3 * gap_amp['top']:.2f} mm; by gap: "
        f"{' < '.join(order_g)}", _verdict(ok),
        "" if ok else "The roller law ties the gap to the force only while the roller touches." + SEP + upper))
    return out


@_paper_figure("13")
def fig13(ctx: _Context) -> list[Finding]:
    """Figure 13: the seven-stage profile."""
    import numpy as np

    pr = ctx.pr
    out: list[Finding] = []
    # Fig. 13: operating profile
    t = np.linspace(pr.t_start, pr.t_end, 20001)
    l, v, a, j = pr.evaluate(t)
    tj, ta, tv = pr.times.t_j, pr.times.t_a, pr.times.t_v
    jump = float(np.abs(np.diff(j)).max())
    ok = (abs(tj - 1) < 1e-9 and abs(ta - 4) < 1e-9 and abs(tv - 24) < 1e-9 and abs(abs(l[-1] - l[0]) - 150) < 1e-6
          and abs(np.abs(v).max() - 5) < 1e-3 and np.abs(a).max() <= 1.0 + 1e-9 and jump < 0.05 * np.abs(j).max())
    out.append(Finding(
        "13", "Seven-stage profile (fifth-order polynomial): case 5 travels 150 m in 36 s at v_max 5 m/s, a_max 1 m/s2",
        "t_j = 1, t_a = 4, t_v = 24 s (MODEL.md §8); travel 150 m; max |v| = 5 m/s; max |a| <= 1 m/s2; jerk continuous "
        "(largest change between 20 001 samples < 5 % of the peak jerk)",
        f"t_j = {tj:g}, t_a = {ta:g}, t_v = {tv:g} s; travel {abs(l[-1] - l[0]):.3f} m; max |v| {np.abs(v).max():.4f} m/s; "
        f"max |a| {np.abs(a).max():.4f} m/s2; largest jerk change between samples {jump:.2g} m/s3 (peak jerk "
        f"{np.abs(j).max():.3g} m/s3)",
        _verdict(ok), "" if ok else UNEXPECTED))
    return out


@_paper_figure("14")
def fig14(ctx: _Context) -> list[Finding]:
    """Figure 14: the rope midpoint at 5 m/s, up and down."""
    import numpy as np

    from elevator_sway import measures

    up, down = ctx.up, ctx.down
    out: list[Finding] = []
    # Fig. 14: rope midpoint at 5 m/s
    def motion(r):
        m = measures.moving_mask(r.time, r.scenario.drive)
        return r.time[m], r["rope.y_mid"][m]

    tu, yu = motion(up)
    tc, env = _envelope(tu, yu)
    k = int(np.argmax(env))
    q = tu.size // 4
    f_first, f_last = _zero_crossing_rate(tu[:q], yu[:q]), _zero_crossing_rate(tu[-q:], yu[-q:])
    ok = (env[k] > 1.2 * env[0] and 0 < k < env.size - 1 and 0.5 * env[k] <= env[-1] < env[k]
          and f_last > f_first)
    out.append(Finding(
        "14", "Going up, the rope midpoint amplitude grows as the car rises, then falls slightly; its frequency rises",
        "2 s envelope while moving: peak > 1.2x the departure value and inside the run; at arrival below the peak "
        "but above half of it ('slightly'); zero-crossing frequency of the last quarter > first quarter",
        f"envelope: departure {env[0]:.3f} m, peak {env[k]:.3f} m at t = {tc[k]:.0f} s, at arrival "
        f"{env[-1]:.3f} m; frequency {f_first:.2f} -> {f_last:.2f} Hz", _verdict(ok), "" if ok else UNEXPECTED))
    td, yd = down.time, down["rope.y_mid"]
    tcd, envd = _envelope(td, yd)
    kd = int(np.argmax(envd))
    d = down.scenario.drive
    first = envd[(tcd >= d.t_start) & (tcd <= d.t_start + (d.t_end - d.t_start) / 3)]
    ok = tcd[kd] >= d.t_start + 2 * (d.t_end - d.t_start) / 3 and envd[kd] > 2 * first.max()
    out.append(Finding(
        "14", "Going down, the rope amplitude grows gradually until resonance (long rope near the bottom), then "
        "grows significantly", "the largest 2 s envelope comes in the last third of the run or after it, and is "
        "> 2x the largest of the run's first third",
        f"first third {first.max():.3f} m; peak {envd[kd]:.3f} m at t = {tcd[kd]:.0f} s (run {d.t_start:g}-{d.t_end:g} s)",
        _verdict(ok), "" if ok else UNEXPECTED))
    pu, pd = float(np.abs(up["rope.y_mid"]).max()), float(np.abs(down["rope.y_mid"]).max())
    out.append(Finding("14", "The rope vibrates more going up than going down (5 m/s)",
                       "peak |rope midpoint| up > down", f"up {pu:.3f} m, down {pd:.3f} m", _verdict(pu > pd),
                       "" if pu > pd else UNEXPECTED))
    return out


@_paper_figure("15")
def fig15(ctx: _Context) -> list[Finding]:
    """Figure 15: the contact force at 5 m/s, by stage, and its 2 Hz component."""
    import numpy as np

    from elevator_sway import measures

    from .figures import stage_windows

    p, landings, upper, runs, force, pr = ctx.p, ctx.landings, ctx.upper, ctx.runs, ctx.force, ctx.pr
    up, down = ctx.up, ctx.down
    out: list[Finding] = []
    # Fig. 15: contact force at 5 m/s
    amp = {}
    for name, r in (("up", up), ("down", down)):
        w = stage_windows(r)
        amp[name] = {s: measures.steady_force_amplitude(r, "UL", w[s]) for s in w}
    for name in ("up", "down"):
        a3 = amp[name]
        ok = a3["cruise"] > STAGE_FACTOR * max(a3["acceleration"], a3["deceleration"])
        out.append(Finding(
            "15", f"The contact force at constant speed is substantially greater than while accelerating or "
            f"decelerating ({name})", f"F_UL amplitude (sqrt 2 x RMS) in the cruise > {STAGE_FACTOR:g}x that of each other stage",
            f"acceleration {a3['acceleration']:.0f} N, cruise {a3['cruise']:.0f} N, deceleration "
            f"{a3['deceleration']:.0f} N; {NOT_CONVERGED['stage']}", _verdict(ok), "" if ok else
            "README findings table: the stage in the upper shaft dominates (deceleration going up, acceleration "
            "going down), for the same reason as the top landing." + SEP + upper))
    still = {k: force[k] for k in landings}
    ok = all(amp[n]["cruise"] > STAGE_FACTOR * max(still.values()) for n in ("up", "down"))
    out.append(Finding(
        "15", "... and significantly higher than with the car parked",
        f"cruise F_UL amplitude, up and down, > {STAGE_FACTOR:g}x the largest steady amplitude parked (bottom, "
        "middle, top)",
        f"cruise up {amp['up']['cruise']:.0f} N, down {amp['down']['cruise']:.0f} N; parked "
        f"{still['bottom']:.0f} / {still['middle']:.0f} / {still['top']:.0f} N; {NOT_CONVERGED['stage']}", _verdict(ok),
        "" if ok else "parked at the top landing the rollers lift off and the plates hit every cycle, and the down "
        "run's cruise passes the mid-shaft where the car follows the sway easily." + SEP + upper))
    f_param = pr.v_max / p.l_span
    freq, spec = cruise_spectrum(up)
    band = freq > 0.3
    f_main = float(freq[band][np.argmax(spec[band])])
    near = (freq > 0.9 * f_param) & (freq < 1.1 * f_param)
    line_sway = float(spec[near].max())
    freq0, spec0 = cruise_spectrum(runs["up-5 without sway"])
    near0 = (freq0 > 0.9 * f_param) & (freq0 < 1.1 * f_param)
    line_still = float(spec0[near0].max())
    ok = abs(f_main - f_param) < 0.1 * f_param
    out.append(Finding(
        "15", "The contact force oscillates at about 2 Hz, the parametric frequency v / l_r of the rail stiffness",
        f"strongest line of the cruise F_UL spectrum above 0.3 Hz within 10 % of v / l_r = {f_param:g} Hz (up-5)",
        f"strongest line {f_main:.2f} Hz ({spec[band].max():.0f} N); line at v / l_r {line_sway:.1f} N with sway, "
        f"{line_still:.2f} N without (A_roof = 0)", _verdict(ok), "" if ok else
        "MODEL.md §10 (2), README: the v / l_r component is real but small while only the rollers touch "
        f"(k_e much below the rail's local stiffness): a clean {f_param:g} Hz line of {line_still:.1f} N without sway, "
        f"{line_sway:.0f} N with it, while the sway-driven force at {f_main:.2f} Hz (near 2/T1) is larger."))
    return out


@_paper_figure("16")
def fig16(ctx: _Context) -> list[Finding]:
    """Figure 16: the plate displacement moving against parked."""
    import numpy as np

    from elevator_sway import measures

    p, parked, upper, up, down = ctx.p, ctx.parked, ctx.upper, ctx.up, ctx.down
    out: list[Finding] = []
    # Fig. 16: plate displacement while moving vs parked
    def penetration(r, moving: bool) -> float:
        m = measures.moving_mask(r.time, r.scenario.drive) if moving else np.ones(r.time.size, bool)
        return float(max(np.abs(r[f"plate.gap_{s}"][m] - p.d0).max() for s in ("UL", "UR")))

    moving = {"up": penetration(up, True), "down": penetration(down, True)}
    rest = {k: penetration(r, False) for k, r in parked.items()}
    for name in ("up", "down"):
        ok = moving[name] > max(rest.values())
        out.append(Finding(
            "16", f"The plate-to-rail relative displacement while moving is larger than parked ({name})",
            "max |s - d0| of the upper shoes while moving > that of every parked landing",
            f"moving {1e3 * moving[name]:.2f} mm; parked {1e3 * rest['bottom']:.2f} / {1e3 * rest['middle']:.2f} / "
            f"{1e3 * rest['top']:.2f} mm", _verdict(ok), "" if ok else upper))
    return out


@_paper_figure("17-19")
def figs17_19(ctx: _Context) -> list[Finding]:
    """Figures 17-19: the Table 2 trends with v_max."""
    import numpy as np
    from scipy import stats

    from elevator_sway import measures
    from elevator_sway.profile import TABLE2

    p, upper, table2_rows = ctx.p, ctx.upper, ctx.table2_rows
    out: list[Finding] = []
    # Figs. 17-19: Table 2
    by = {r["experiment"]: r for r in table2_rows}
    vmax = np.array([TABLE2[c][0] for c in range(1, 11)])

    def series(key, d):
        return np.array([float(by[f"table2-{c}-{d}"][key]) for c in range(1, 11)])

    ru, rd = series("rope_y_mid_peak", "up"), series("rope_y_mid_peak", "down")
    rho_u = float(stats.spearmanr(vmax, ru)[0])
    slope_low, slope_high = (ru[0] - ru[3]) / 3.0, (ru[3] - ru[-1]) / 6.0
    ok = rho_u <= -0.9 and slope_low > 2 * slope_high
    out.append(Finding(
        "17", "Going up, the peak rope amplitude falls with v_max, sharply below 4 m/s",
        "Spearman rank correlation with v_max <= -0.9; mean fall per m/s from 1 to 4 m/s > 2x that from 4 to 10 m/s",
        f"{ru[0]:.3f} -> {ru[3]:.3f} -> {ru[-1]:.3f} m (1, 4, 10 m/s); rank correlation {rho_u:.2f}; "
        f"{1e3 * slope_low:.1f} against {1e3 * slope_high:.1f} mm per m/s", _verdict(ok), "" if ok else UNEXPECTED))
    fit = float(np.polyfit(vmax, rd, 1)[0])
    ok = rd[0] > rd[-1] and fit < 0
    out.append(Finding("17", "Going down, it falls overall, with fluctuations",
                       "1 m/s above 10 m/s and a negative least-squares slope",
                       f"{rd[0]:.3f} -> {rd[-1]:.3f} m; slope {1e3 * fit:.1f} mm per m/s; "
                       f"{int(np.count_nonzero(np.diff(rd) > 0))} of 9 steps rise; {NOT_CONVERGED['rope_down']}",
                       _verdict(ok), "" if ok else UNEXPECTED))
    n_up = int(np.count_nonzero(ru > rd))
    out.append(Finding("17", "Upward travel shakes the rope more than downward travel",
                       "peak rope midpoint up > down in every Table 2 case",
                       f"{n_up} of 10 cases, up / down >= {float((ru / rd).min()):.2f}; {NOT_CONVERGED['rope_down']}",
                       _verdict(n_up == 10),
                       "" if n_up == 10 else UNEXPECTED))
    why_speed = ("README findings table: going up they rise from 1 to 3 m/s and then level off; going down they are set "
                 "by the start in the upper shaft and do not depend on v_max (the position effect)." + SEP + upper)
    for number, key, label, unit, scale in (
            (18, "F_{}_lowpass_peak_moving", "peak contact force (20 Hz low-pass, largest of the four shoes)", "N", 1.0),
            (19, "gap_{}_min_moving", "peak plate-to-rail penetration d0 - s (largest of the four shoes)", "mm", 1e3)):
        for d in ("up", "down"):
            per_shoe = np.array([series(key.format(s), d) for s in measures.SHOES])
            vals = per_shoe.max(axis=0) if number == 18 else (p.d0 - per_shoe.min(axis=0))
            rho = float(stats.spearmanr(vmax, vals)[0])
            ok = rho >= RANK_CORRELATION and vals[-1] >= GROWTH_FACTOR * vals[0]
            out.append(Finding(
                str(number), f"The {label} grows with v_max ({d})",
                f"Spearman rank correlation with v_max >= {RANK_CORRELATION:g} and the 10 m/s value >= "
                f"{GROWTH_FACTOR:g}x the 1 m/s value",
                f"{scale * vals[0]:.4g} -> {scale * vals[2]:.4g} -> {scale * vals[-1]:.4g} {unit} (1, 3, 10 m/s); "
                f"rank correlation {rho:.2f}"
                + (f"; {NOT_CONVERGED['lowpass_moving']}; {NOT_CONVERGED['lowpass_' + d]}" if number == 18 else ""),
                _verdict(ok), "" if ok else why_speed))
    return out


def findings(runs: dict, table2_rows: list[dict], fe: External | None) -> list[Finding]:
    """Every finding of the paper, in the paper's order, from the registry :data:`FINDING_FUNCTIONS`.

    ``runs``: :func:`elevator_sway.validation.report.model_runs`; ``table2_rows``: the sweep measures of the 20
    Table 2 runs; ``fe``: the OpenSees cross-check (None: skipped). Returns a list of :class:`Finding`.
    """
    ctx = _Context(runs, table2_rows, fe)
    return [f for function in FINDING_FUNCTIONS for f in function(ctx)]
