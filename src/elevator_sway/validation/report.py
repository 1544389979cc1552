"""``elevator-sway report``: one self-contained HTML page with the paper's Figures 8-19, findings and cross-checks.

The page (``OUT/report.html``, every figure embedded as a base64 PNG) holds:

1. the paper's findings (MODEL.md §10, the captions of Figs 8-19), each with the
   numbers this model gives and a PASS/FAIL computed from the runs here, never
   written in; where the model does not reproduce a finding the page says so and
   gives the reason documented in README.md / docs/model.md;
2. Figures 8-19 drawn from this model (8: against the OpenSees FE cross-check
   when that is available; 17-19: :func:`elevator_sway.sweep.table2_figures`);
3. the cross-checks (OpenSees FE, stiff scipy solver), analytic checks (Bessel
   string, rigid car on its shoe springs, static rail deflection), the
   validation funnels, and the run times.

Cross-checks and funnels come from modules that may not exist yet in a given
checkout; each runs in its own process with a time limit, and a missing module,
an error or a timeout becomes a "not available: <reason>" section.

Module-level imports stay cheap: the command line imports this module to build
its parser; numpy, matplotlib and the simulations load inside :func:`run`.
"""
from __future__ import annotations

import argparse
import html
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["DESCRIPTION", "add_arguments", "run", "build_report", "Finding"]

DESCRIPTION = ("Write one self-contained HTML page (figures embedded as PNG) that reproduces the paper's Figures "
               "8-19 from this model, states each of the paper's findings with a PASS/FAIL computed from the runs, "
               "and renders the cross-checks (OpenSees FE, stiff solver), the analytic checks, the validation "
               "funnels and the run times.\n\n"
               "--quick runs the paper's cases in full (they take seconds) but shortens the cross-checks, uses the "
               "fast validation subset with the library runner only, and limits every external part to "
               "--timeout seconds (default 45 s quick, 3600 s full).")

PAPER_FIGURES = tuple(range(8, 20))
"""The paper's figures this report reproduces (one embedded image each)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``elevator-sway report``."""
    parser.add_argument("--out", default="out/report",
                        help="output folder (default out/report); writes report.html and findings.json")
    parser.add_argument("--quick", action="store_true",
                        help="short cross-checks, fast validation subset (for tests, about a minute)")
    parser.add_argument("--skip-crosschecks", action="store_true",
                        help="leave out the OpenSees and stiff-solver cross-checks and the validation funnels")
    parser.add_argument("--timeout", type=float,
                        help="time limit of each cross-check and of the validation [s] (default 45 quick, 3600 full)")
    parser.add_argument("--crosscheck-duration", type=float,
                        help="simulated time of the cross-checks [s] (default 8 quick; full: each one's own default)")


def run(args: argparse.Namespace) -> int:
    """Build the report; prints where it is and the findings' tally. Returns the exit status (0)."""
    path, summary = build_report(Path(args.out), quick=args.quick, skip_crosschecks=args.skip_crosschecks,
                                 timeout=args.timeout, crosscheck_duration=args.crosscheck_duration)
    print(f"wrote {path} in {summary['wall_time']:.1f} s: findings {summary['PASS']} pass, {summary['FAIL']} fail, "
          f"{summary['N/A']} not available; sections not available: {', '.join(summary['unavailable']) or 'none'}")
    return 0


# ---------------------------------------------------------------------------------------------------------------
# external parts, each in its own process


@dataclass
class External:
    """The outcome of one external part: ``value`` when it ran, else ``reason`` (why it is not available)."""

    name: str
    value: object = None
    reason: str = ""
    wall_time: float = float("nan")
    used_kwargs: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.reason


def _external_child(conn, module: str, function: str, kwargs: dict, log_path: str = "") -> None:
    """Child process: call module.function(**kwargs restricted to what it accepts); send (status, payload, ...)."""
    import importlib
    import inspect
    import traceback

    try:
        os.setsid()  # its own process group: a timeout ends it and anything it started, nothing else
    except OSError:
        pass
    _die_with_parent()
    import signal
    import sys

    # a timeout sends SIGTERM: exit through Python so that the child's locks and temporary files are released
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    if log_path:  # C-level output (OpenSees, FMUs) goes to the part's log, not into the report's terminal
        fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        os.close(fd)
    start = time.perf_counter()
    try:
        try:
            mod = importlib.import_module(module)
        except ImportError as e:
            conn.send(("missing", f"{module} is not importable ({type(e).__name__}: {e})", 0.0, []))
            return
        func = getattr(mod, function, None)
        if func is None:
            conn.send(("missing", f"{module} has no function {function}()", 0.0, []))
            return
        params = inspect.signature(func).parameters
        takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
        use = {k: v for k, v in kwargs.items() if takes_any or k in params}
        value = func(**use)
        conn.send(("ok", value, time.perf_counter() - start, sorted(use)))
    except BaseException as e:  # noqa: BLE001 - every failure becomes a reason on the page
        tb = traceback.format_exc(limit=6)
        conn.send(("error", f"{module}.{function} raised {type(e).__name__}: {e}\n{tb}",
                   time.perf_counter() - start, []))
    finally:
        conn.close()


def _die_with_parent() -> None:
    """Linux: end this process when the report's process ends (so an interrupted report leaves nothing running)."""
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class _ExternalJob:
    """module.function(**kwargs) running in a spawned process, collected with a deadline."""

    def __init__(self, name: str, module: str, function: str, kwargs: dict, timeout: float, log_path: str = "") -> None:
        import multiprocessing

        self.name, self.timeout, self.log_path = name, timeout, log_path
        ctx = multiprocessing.get_context("spawn")
        self._conn, child_conn = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_external_child, args=(child_conn, module, function, kwargs, log_path),
                                 name=f"report-{name}")
        self._start = time.perf_counter()
        self._proc.start()
        child_conn.close()

    def result(self) -> External:
        remaining = self.timeout - (time.perf_counter() - self._start)
        ready = self._conn.poll(max(0.0, remaining))
        if not ready:
            self._stop()
            return External(self.name, reason=self._with_log(f"timed out after {self.timeout:g} s (stopped)"),
                            wall_time=time.perf_counter() - self._start)
        try:
            status, payload, wall, used = self._conn.recv()
        except EOFError:
            self._proc.join(5)
            return External(self.name, reason=self._with_log(f"the process ended without a result (exit code "
                                                             f"{self._proc.exitcode})"),
                            wall_time=time.perf_counter() - self._start)
        self._proc.join(10)
        if self._proc.is_alive():
            self._stop()
        if status == "ok":
            return External(self.name, value=payload, wall_time=wall, used_kwargs=used)
        return External(self.name, reason=self._with_log(payload), wall_time=wall)

    def _with_log(self, reason: str) -> str:
        first, sep, rest = reason.partition("\n")
        return f"{first} (output of the process: {self.log_path})" + sep + rest if self.log_path else reason

    def _stop(self) -> None:
        """End the child's process group (made by the child itself, setsid): politely first, then for sure."""
        import signal

        for sig, grace in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 5.0)):
            try:
                os.killpg(self._proc.pid, sig)
            except (OSError, ProcessLookupError):
                if sig == signal.SIGKILL:
                    self._proc.kill()
            self._proc.join(grace)
            if not self._proc.is_alive():
                return


# ---------------------------------------------------------------------------------------------------------------
# the model's runs


def _model_runs() -> tuple[dict, list[dict]]:
    """Every run the figures and findings need, with their run times."""
    import elevator_sway as es

    runs, times = {}, []

    def go(key, name, params=None, note=""):
        start = time.perf_counter()
        r = es.simulate(name, params, progress=False)
        runs[key] = r
        times.append({"run": name + note, "simulated_s": float(r.time[-1] - r.time[0]), "wall_s": r.wall_time,
                      "call_s": time.perf_counter() - start, "rtf": r.real_time_factor, "dt": r.dt,
                      "steps": r.steps})
        return r

    for where in ("bottom", "middle", "top"):
        go(where, f"stationary-{where}")
    go("up-5", "up-5")
    go("down-5", "down-5")
    go("up-5 without sway", "up-5", es.Parameters(A_roof=0.0), " (A_roof = 0: no sway)")
    for case in range(1, 11):
        for d in ("up", "down"):
            go(f"table2-{case}-{d}", f"table2-{case}-{d}")
    return runs, times


# ---------------------------------------------------------------------------------------------------------------
# findings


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


def _early_late(r, f0: float) -> tuple[float, float]:
    from elevator_sway import measures

    t, f = measures.low_passed(r, "shoe.J_UL")
    dev = abs(f - f0)
    return float(dev[t < 20].max()), float(dev[t > 60].max())


def _cruise_spectrum(r, shoe: str = "UL"):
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


def _findings(runs: dict, table2_rows: list[dict], fe: External | None) -> list[Finding]:
    import numpy as np
    from scipy import stats

    import elevator_sway as es
    from elevator_sway import measures, rope
    from elevator_sway.profile import TABLE2

    from .figures import stage_windows

    p = es.Parameters()
    out: list[Finding] = []
    landings = {"bottom": 1, "middle": 28, "top": 55}
    parked = {k: runs[k] for k in landings}
    upper = _upper_shaft_reason(p)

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

    # Figs. 9-11: parked car
    f1 = {k: float(rope.string_frequencies(p.rope_length_at_landing(n), p.m_car, p.rho, p.g, 1)[0])
          for k, n in landings.items()}
    peak = {k: float(np.abs(r["rope.y_mid"]).max()) for k, r in parked.items()}
    ok = abs(f1["bottom"] * p.T1 - 1) < 0.1 and peak["bottom"] > 2 * peak["middle"] and peak["bottom"] > 2 * peak["top"]
    out.append(Finding(
        "9-11", "Parked, the rope resonates at the bottom landing (its fundamental close to the building's), "
        "and its amplitude falls rapidly higher up",
        "Bessel f1 at the bottom within 10 % of 1/T1; peak rope midpoint at the bottom > 2x middle and top",
        f"f1 = {f1['bottom']:.3f} / {f1['middle']:.3f} / {f1['top']:.2f} Hz (building {1 / p.T1:.3f} Hz); peak "
        f"{peak['bottom']:.3f} / {peak['middle']:.3f} / {peak['top']:.3f} m (bottom / middle / top)",
        _verdict(ok), "" if ok else UNEXPECTED))
    for where in landings:
        early, late = _early_late(parked[where], p.f0)
        ok = early > 2 * late
        reason = ""
        if not ok:
            reason = (UNEXPECTED if where != "bottom" else
                      "README findings table: at the bottom the resonant rope keeps building up and beats "
                      f"(f1 = {f1['bottom']:.3f} Hz against {1 / p.T1:.3f} Hz), so the late forces are as large as the "
                      "early ones; the early lag is there but the rope's growth hides it.")
        out.append(Finding(
            {"bottom": "9", "middle": "10", "top": "11"}[where],
            f"Early contact forces are high (the car lags the rails) and fall as the response settles: "
            f"{where} landing", "max |F_UL - f0| (20 Hz low-pass) for t < 20 s > 2x that for t > 60 s",
            f"early {early:.1f} N, late {late:.1f} N (ratio {early / late:.2f})", _verdict(ok), reason))
    force = {k: measures.steady_force_amplitude(r, "UL") for k, r in parked.items()}
    rope_amp = {k: _steady_rope(r) for k, r in parked.items()}
    ok = force["bottom"] > force["middle"] and force["bottom"] > force["top"]
    ev = (f"steady F_UL amplitude {force['bottom']:.0f} / {force['middle']:.0f} / {force['top']:.0f} N; steady rope "
          f"amplitude {rope_amp['bottom']:.3f} / {rope_amp['middle']:.3f} / {rope_amp['top']:.3f} m (bottom / middle / top)")
    out.append(Finding("9-11", "The steady contact force is much higher at the bottom landing than at the other two",
                       "steady F_UL amplitude (sqrt 2 x RMS, last 60 s) at the bottom > middle and > top", ev,
                       _verdict(ok), "" if ok else upper))
    order_f = sorted(landings, key=force.get)
    order_r = sorted(landings, key=rope_amp.get)
    ok = order_f == order_r
    out.append(Finding("9-11", "The contact force increases with the rope's vibration amplitude",
                       "the three landings rank the same by steady F_UL amplitude as by steady rope amplitude",
                       f"by force: {' < '.join(order_f)}; by rope: {' < '.join(order_r)}", _verdict(ok),
                       "" if ok else upper))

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

    # Fig. 13: operating profile
    up, down = runs["up-5"], runs["down-5"]
    pr = up.scenario.drive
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

    # Fig. 14: rope midpoint at 5 m/s
    def motion(r):
        d = r.scenario.drive
        m = (r.time >= d.t_start) & (r.time <= d.t_end)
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

    # Fig. 15: contact force at 5 m/s
    amp = {}
    for name, r in (("up", up), ("down", down)):
        w = stage_windows(r)
        amp[name] = {s: measures.steady_force_amplitude(r, "UL", w[s]) for s in w}
    for name in ("up", "down"):
        a3 = amp[name]
        ok = a3["cruise"] > 1.5 * a3["acceleration"] and a3["cruise"] > 1.5 * a3["deceleration"]
        out.append(Finding(
            "15", f"The contact force at constant speed is substantially greater than while accelerating or "
            f"decelerating ({name})", "F_UL amplitude (sqrt 2 x RMS) in the cruise > 1.5x that of each other stage",
            f"acceleration {a3['acceleration']:.0f} N, cruise {a3['cruise']:.0f} N, deceleration "
            f"{a3['deceleration']:.0f} N", _verdict(ok), "" if ok else
            "README findings table: the stage in the upper shaft dominates (deceleration going up, acceleration "
            "going down), for the same reason as the top landing." + SEP + upper))
    still = {k: force[k] for k in landings}
    ok = all(amp[n]["cruise"] > 1.5 * max(still.values()) for n in ("up", "down"))
    out.append(Finding(
        "15", "... and significantly higher than with the car parked",
        "cruise F_UL amplitude, up and down, > 1.5x the largest steady amplitude parked (bottom, middle, top)",
        f"cruise up {amp['up']['cruise']:.0f} N, down {amp['down']['cruise']:.0f} N; parked "
        f"{still['bottom']:.0f} / {still['middle']:.0f} / {still['top']:.0f} N", _verdict(ok),
        "" if ok else "parked at the top landing the rollers lift off and the plates hit every cycle, and the down "
        "run's cruise passes the mid-shaft where the car follows the sway easily." + SEP + upper))
    f_param = pr.v_max / p.l_span
    freq, spec = _cruise_spectrum(up)
    band = freq > 0.3
    f_main = float(freq[band][np.argmax(spec[band])])
    near = (freq > 0.9 * f_param) & (freq < 1.1 * f_param)
    line_sway = float(spec[near].max())
    freq0, spec0 = _cruise_spectrum(runs["up-5 without sway"])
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

    # Fig. 16: plate displacement while moving vs parked
    def penetration(r, moving: bool) -> float:
        m = np.ones(r.time.size, bool)
        if moving:
            dr = r.scenario.drive
            m = (r.time >= dr.t_start) & (r.time <= dr.t_end)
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
                       f"{int(np.count_nonzero(np.diff(rd) > 0))} of 9 steps rise", _verdict(ok), "" if ok else UNEXPECTED))
    n_up = int(np.count_nonzero(ru > rd))
    out.append(Finding("17", "Upward travel shakes the rope more than downward travel",
                       "peak rope midpoint up > down in every Table 2 case", f"{n_up} of 10 cases", _verdict(n_up == 10),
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
            ok = rho >= 0.8 and vals[-1] >= 1.2 * vals[0]
            out.append(Finding(
                str(number), f"The {label} grows with v_max ({d})",
                "Spearman rank correlation with v_max >= 0.8 and the 10 m/s value >= 1.2x the 1 m/s value",
                f"{scale * vals[0]:.4g} -> {scale * vals[2]:.4g} -> {scale * vals[-1]:.4g} {unit} (1, 3, 10 m/s); "
                f"rank correlation {rho:.2f}", _verdict(ok), "" if ok else why_speed))
    return out


# ---------------------------------------------------------------------------------------------------------------
# analytic checks


def _exact_beam_flexibility(p, z_load: float, z_eval):
    """Static deflection [m/N] at ``z_eval`` of the rail under a unit load at ``z_load``: exact Euler-Bernoulli.

    Written apart from rail.py: the static solution of a beam loaded only at points is a cubic between them, so
    one slope-deflection element between consecutive points (brackets, ends, load, evaluation heights) is exact.
    """
    import numpy as np

    from elevator_sway.rail import bracket_heights

    z_eval = np.atleast_1d(np.asarray(z_eval, dtype=float))
    brackets = bracket_heights(p.H, p.l_span)
    nodes = np.unique(np.round(np.concatenate([brackets, [0.0, p.H, z_load], z_eval]), 9))
    EI = p.E_rail * p.I_rail
    n = 2 * nodes.size
    K = np.zeros((n, n))
    for e, L in enumerate(np.diff(nodes)):
        k = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                  [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
        K[2 * e:2 * e + 4, 2 * e:2 * e + 4] += k
    for zb in brackets:
        i = int(np.argmin(np.abs(nodes - zb)))
        K[2 * i, 2 * i] += p.k_b
    f = np.zeros(n)
    f[2 * int(np.argmin(np.abs(nodes - z_load)))] = 1.0
    w = np.linalg.solve(K, f)
    return np.array([w[2 * int(np.argmin(np.abs(nodes - z)))] for z in z_eval])


@dataclass
class CheckTable:
    """An analytic check: a title, what is compared, column names, rows (lists of cells) and a verdict per row."""

    title: str
    note: str
    columns: list
    rows: list


def _linear_at(p, l: float, cache: dict):
    """(second-order model, its modes) at rope length ``l``, computed once per report."""
    from elevator_sway.linear import modal_analysis, second_order_model

    if l not in cache:
        som = second_order_model(p, l)
        cache[l] = (som, modal_analysis(som.first_order()))
    return cache[l]


def _check_rope(p, quick: bool, cache: dict) -> CheckTable:
    import numpy as np

    from elevator_sway import rope, system

    landings = (1, 55) if quick else (1, 14, 28, 41, 51, 55)
    rows = []
    for landing in landings:
        l = p.rope_length_at_landing(landing)
        bessel = rope.string_frequencies(l, p.m_car, p.rho, p.g, 3)
        som, modes = _linear_at(p, l, cache)
        lay = system.layout(p.n_rope_segments, p.n_rail_modes)
        k_rope = som.K[lay.rope, lay.rope]
        discrete = np.sort(np.sqrt(np.clip(-np.linalg.eigvals(k_rope).real, 0, None)))[:3] / (2 * np.pi)
        coupled = [m.frequency for m in modes if m.rope > 0.5][:3]
        for k in range(3):
            d = 100 * (discrete[k] / bessel[k] - 1)
            c = coupled[k] if k < len(coupled) else float("nan")
            rows.append([landing, f"{l:.1f}", k + 1, f"{bessel[k]:.4f}", f"{discrete[k]:.4f}", f"{d:+.3f}",
                         f"{c:.4f}", f"{100 * (c / bessel[k] - 1):+.2f}", _verdict(abs(d) < 1.0)])
    return CheckTable(
        "Rope: natural frequencies against the Bessel string",
        "Exact frequencies of the fixed-fixed string with tension (m_c + rho (l - x)) g (rope.string_frequencies, "
        "Bessel J0/Y0) against the model's discretised rope with both ends held (eigenvalues of the rope block of the "
        f"linearised system, N = {p.n_rope_segments}): PASS within 1 %. The coupled column is the full linear model "
        "(car on its shoes, rails), modes whose kinetic energy is more than half in the rope: for information, the "
        "moving car end and the car modes (1.1 and 1.8 Hz) shift them.",
        ["landing", "l [m]", "mode", "Bessel [Hz]", "discrete rope [Hz]", "diff [%]", "coupled model [Hz]",
         "diff [%]", "verdict"], rows)


def _check_car(p, cache: dict) -> CheckTable:
    import numpy as np
    import scipy.linalg

    landing = p.n_landings
    l = p.rope_length_at_landing(landing)
    zc = p.car_centre_height(landing)
    z_up, z_low = zc + p.h_T, zc - p.h_B
    F = np.array([[_exact_beam_flexibility(p, za, [zb])[0] for zb in (z_up, z_low)] for za in (z_up, z_low)])
    F = 0.5 * (F + F.T)
    shoe_k = np.linalg.inv(F + np.eye(2) / p.k_e)  # roller in series with the rail, per rail (upper, lower)
    B = np.array([[1.0, p.h_T], [1.0, -p.h_B]])
    K = 2 * B.T @ shoe_k @ B
    # the rope as a static string from the sheave to the hitch: stiffness 1 / integral(dx / T(x))
    k_string = p.rho * p.g / np.log((p.m_car + p.rho * l) / p.m_car)
    b = np.array([1.0, p.h_T])
    K_rope = K + k_string * np.outer(b, b) + np.diag([0.0, p.m_car * p.g * p.h_T])
    M = np.diag([p.m_car, p.J_car])
    textbook = np.sqrt([4 * p.k_e / p.m_car, 2 * p.k_e * (p.h_T**2 + p.h_B**2) / p.J_car]) / (2 * np.pi)

    def eig(Kx):
        w2, vec = scipy.linalg.eigh(Kx, M)
        f = np.sqrt(w2) / (2 * np.pi)
        # label each mode by what dominates its kinetic energy (translation or rotation)
        share = (vec[0] ** 2 * p.m_car) / (vec[0] ** 2 * p.m_car + vec[1] ** 2 * p.J_car)
        return {("translation" if s > 0.5 else "rotation"): fk for fk, s in zip(f, share)}

    rails_only, full = eig(K), eig(K_rope)
    modes = _linear_at(p, l, cache)[1]
    model = {}
    for m in modes:
        key = "translation" if m.dominant == "car translation" else "rotation" if m.dominant == "car rotation" else None
        if key and key not in model:
            model[key] = m.frequency
    rows = []
    for i, key in enumerate(("translation", "rotation")):
        fm = model.get(key, float("nan"))
        d = 100 * (fm / full.get(key, float("nan")) - 1)
        rows.append([key, f"{textbook[i]:.4f}", f"{rails_only.get(key, float('nan')):.4f}",
                     f"{full.get(key, float('nan')):.4f}", f"{fm:.4f}", f"{d:+.2f}", _verdict(abs(d) < 2.0)])
    return CheckTable(
        f"Rigid car on its shoe springs (top landing, rope {l:.1f} m)",
        "Two-degree-of-freedom rigid car (y, theta; m_c, J_c): four rollers k_e on rigid supports (textbook "
        "sqrt(4 k_e / m_c), sqrt(2 k_e (h_T^2 + h_B^2) / J_c)); then each rail's exact static flexibility between the "
        "two shoe heights in series with the rollers; then the rope as a static string (stiffness "
        "rho g / ln((m_c + rho l) / m_c) at the hitch) and its restoring moment m_c g h_T. Compared with the linear "
        "model's modes dominated by car translation and rotation; PASS within 2 %. At the top landing the rope's "
        "fundamental (about 8 Hz) is far above the car modes, so a static rope is a fair model.",
        ["car mode", "rigid supports [Hz]", "+ rail flexibility [Hz]", "+ rope [Hz]", "linear model [Hz]", "diff [%]",
         "verdict"], rows)


def _check_rail(p) -> CheckTable:
    import numpy as np

    from elevator_sway.rail import rail_model, static_deflection_fe

    rm = rail_model(p)
    zb = p.H - p.l_span * np.arange(int(np.floor(p.H / p.l_span + 1e-9)) + 1)
    mid = float(zb[34] - 0.5 * p.l_span)
    cases = [("bottom free end (lower shoes, bottom landing)", 0.0), ("lowest bracket", float(zb[-1])),
             ("first span, mid-span", float(zb[-1] + 0.5 * p.l_span)), ("mid-shaft bracket", float(zb[34])),
             ("mid-shaft mid-span", mid), ("top free end at the roof bracket", p.H)]
    rows = []
    for label, z in cases:
        exact = float(_exact_beam_flexibility(p, z, [z])[0])
        fe = float(static_deflection_fe(p, z, 1.0)(np.array([z]))[0])
        modal = float(rm.static_flexibility(np.array([z]))[0])
        kept = float((rm.mode_shapes(np.array([z]))[0] ** 2 / rm.omega**2).sum())
        d_fe, d_modal = 100 * (fe / exact - 1), 100 * (modal / exact - 1)
        rows.append([label, f"{z:.2f}", f"{1e3 * p.f0 * exact:.4f}", f"{1 / exact:.4g}", f"{d_fe:+.2e}",
                     f"{d_modal:+.2e}", f"{100 * (kept / exact - 1):+.1f}",
                     _verdict(abs(d_fe) < 0.5 and abs(d_modal) < 0.5)])
    exact0 = float(_exact_beam_flexibility(p, 0.0, [0.0])[0])
    ok = abs(1 / exact0 / 2e5 - 1) < 0.3 and abs(p.f0 * exact0 / 0.6e-3 - 1) < 0.3
    rows.append(["MODEL.md §6: bottom overhang 'about 2e5 N/m', preload deflects it 'about 0.6 mm'", "0.00",
                 f"{1e3 * p.f0 * exact0:.4f}", f"{1 / exact0:.4g}", "", "", "", _verdict(ok)])
    return CheckTable(
        "Guide rail: static deflection under a point load",
        "Exact static deflection of the Euler-Bernoulli rail on its 69 bracket springs (an independent slope-deflection "
        "solve, exact for point loads) against rail.static_deflection_fe (Hermite FE, "
        f"{p.rail_elements_per_span} elements per span) and the run-time modal model ({p.n_rail_modes} kept modes "
        "+ residual flexibility); PASS when both are within 0.5 %. The 'kept modes only' column shows what dropping "
        "the residual flexibility would cost.",
        ["load point", "z [m]", "deflection under f0 [mm]", "point stiffness [N/m]", "FE diff [%]",
         "modal + residual diff [%]", "kept modes only diff [%]", "verdict"], rows)


# ---------------------------------------------------------------------------------------------------------------
# the page

CAPTIONS = {
    8: "Comparison between the proposed method and ANSYS results. (a) Horizontal displacement at the traction rope "
       "midpoint; (b) Contact force between the retainer plate of the upper-left guide shoe and the guide rail.",
    9: "Time histories for the car at the bottom floor. (a) Horizontal displacement at the traction rope midpoint; "
       "(b) Contact force between the upper guide shoe and the guide rail.",
    10: "Time histories for the car at the middle floor. (a) Horizontal displacement at the traction rope midpoint; "
        "(b) Contact force between the upper guide shoe and the guide rail.",
    11: "Time histories for the car at the top floor. (a) Horizontal displacement at the traction rope midpoint; "
        "(b) Contact force between the upper guide shoe and the guide rail.",
    12: "Time histories of the relative displacement between the retainer plate of the upper guide shoe and the "
        "guide rail. (a) Bottom floor; (b) Middle floor; (c) Top floor.",
    13: "Operating profile of elevator.",
    14: "Horizontal displacement at the traction rope midpoint for a maximum velocity of vmax = 5.0 m/s. "
        "(a) Upward motion; (b) Downward motion.",
    15: "Guide shoe-guide rail contact force at a maximum velocity of vmax = 5.0 m/s. (a) Upward motion; "
        "(b) Downward motion.",
    16: "Relative displacement between the retainer plate of the upper guide shoe and the guide rail at a maximum "
        "velocity of vmax = 5.0 m/s. (a) Upward motion; (b) Downward motion.",
    17: "Maximum horizontal displacement at the traction rope midpoint for different maximum operating velocities.",
    18: "Maximum guide shoe-guide rail contact forces for four guide shoes at different maximum operating "
        "velocities. (a) Upward motion; (b) Downward motion.",
    19: "Maximum relative displacement between the retainer plate and the guide rail for four guide shoes at "
        "different maximum operating speeds. (a) Upward motion; (b) Downward motion.",
}
"""The paper's captions of Figures 8-19 (seed text)."""

CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1250px; color: #222; background: #fff; }
h1 { font-size: 1.6em; } h2 { border-bottom: 2px solid #446; padding-bottom: 0.2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.5em; vertical-align: top; text-align: left; }
th { background: #e8eaf2; }
.PASS { background: #d6f5d6; font-weight: bold; } .FAIL { background: #f8d4d4; font-weight: bold; }
.NA { background: #eee; font-weight: bold; color: #555; }
.figure-row { display: flex; gap: 1em; align-items: flex-start; margin: 1em 0; }
.figure-row figure { margin: 0; flex: 0 0 640px; } .figure-row img { width: 640px; border: 1px solid #ccc; }
.findings-box { flex: 1; font-size: 0.85em; } .findings-box p { margin: 0.3em 0 0.8em 0; }
figcaption { font-size: 0.8em; color: #444; margin-top: 0.3em; }
.unavailable { background: #fff4d6; border-left: 5px solid #e0a800; padding: 0.5em 1em; }
pre { white-space: pre-wrap; font-size: 0.8em; background: #f6f6f6; padding: 0.5em; }
.wide img { max-width: 100%; border: 1px solid #ccc; }
"""


def _e(x) -> str:
    return html.escape(str(x))


def _badge(status: str) -> str:
    css = "NA" if status == "N/A" else status
    return f'<span class="{css}">&nbsp;{_e(status)}&nbsp;</span>'


def _table(columns: list, rows: list, table_id: str = "", verdict_col: str | None = None) -> str:
    head = "".join(f"<th>{_e(c)}</th>" for c in columns)
    body = []
    for row in rows:
        cells = []
        for c, v in zip(columns, row):
            if c == verdict_col and v in ("PASS", "FAIL", "N/A"):
                cells.append(f'<td class="{"NA" if v == "N/A" else v}">{_e(v)}</td>')
            else:
                cells.append(f"<td>{_e(_fmt(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    ident = f' id="{table_id}"' if table_id else ""
    return f"<table{ident}><tr>{head}</tr>{''.join(body)}</table>"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _img(data: str, cls: str, ident: str = "", alt: str = "") -> str:
    ident = f' id="{ident}"' if ident else ""
    return f'<img class="{cls}"{ident} alt="{_e(alt)}" src="data:image/png;base64,{data}">'


def _unavailable(what: str, reason: str) -> str:
    first, _, rest = reason.partition("\n")
    extra = f"<pre>{_e(rest)}</pre>" if rest.strip() else ""
    return f'<div class="unavailable"><b>not available: {_e(what)}</b>: {_e(first)}{extra}</div>'


def _dict_table(rows: list[dict], table_id: str = "", verdict_col: str | None = None, skip=()) -> str:
    columns: list[str] = []
    for r in rows:
        for k in r:
            if k not in columns and k not in skip:
                columns.append(k)
    return _table(columns, [[r.get(c, "") for c in columns] for r in rows], table_id, verdict_col)


def _crosscheck_section(title: str, ext: External | None, ref_label: str) -> tuple[str, int]:
    """HTML of one cross-check and the number of overlay figures in it."""
    from .figures import crosscheck_overlay, png_base64

    parts = [f"<h3>{_e(title)}</h3>"]
    if ext is None:
        return "".join(parts) + _unavailable(title, "skipped (--skip-crosschecks)"), 0
    if not ext.ok:
        return "".join(parts) + _unavailable(title, ext.reason), 0
    value = ext.value if isinstance(ext.value, dict) else {}
    parts.append(f"<p>{_e(value.get('name', title))}: ran in {ext.wall_time:.1f} s (called with "
                 f"{_e(', '.join(ext.used_kwargs) or 'no arguments')}).</p>")
    rows = value.get("rows", [])
    parts.append("<h4>Peaks and RMS</h4>" + (_dict_table(rows, f"{ref_label.split()[0].lower()}-rows")
                                            if rows else "<p>no rows</p>"))
    timing = value.get("timing", [])
    if timing:
        parts.append("<h4>Run times [s]</h4>" + _dict_table(timing))
    for key, extra in value.items():  # any further table the cross-check returns (e.g. a convergence study)
        if key not in ("rows", "timing", "series", "notes", "name") and isinstance(extra, list) and extra \
                and all(isinstance(r, dict) for r in extra):
            parts.append(f"<h4>{_e(key)}</h4>" + _dict_table(extra))
    for note in value.get("notes", []):
        parts.append(f"<p class='note'>{_e(note)}</p>")
    n = 0
    for case, series in (value.get("series") or {}).items():
        try:
            data = png_base64(crosscheck_overlay(case, series, ref_label))
            parts.append(f'<div class="wide">{_img(data, "crosscheck-figure", alt=str(case))}</div>')
            n += 1
        except Exception as e:  # noqa: BLE001 - a malformed series must not lose the rest of the page
            parts.append(_unavailable(f"overlay of {case}", f"{type(e).__name__}: {e}"))
    return "".join(parts), n


def _validation_section(ext: External | None) -> str:
    from .figures import file_base64

    parts = ["<h2 id='validation'>Validation funnels (elevator-sway validate)</h2>"]
    if ext is None:
        return "".join(parts) + _unavailable("validation", "skipped (--skip-crosschecks)")
    if not ext.ok:
        return "".join(parts) + _unavailable("validation", ext.reason)
    rows = list(ext.value or [])
    compared = [r for r in rows if r.get("passed") is not None]
    n_pass = sum(r.get("passed") is True for r in compared)
    others = {}
    for r in rows:
        if r.get("passed") is None:
            others[str(r.get("status", "not compared"))] = others.get(str(r.get("status", "not compared")), 0) + 1
    parts.append(f"<p>{n_pass} of {len(compared)} compared signals inside their funnels"
                 + "".join(f"; {n} rows {_e(k)}" for k, n in others.items())
                 + f" ({ext.wall_time:.1f} s; called with {_e(', '.join(ext.used_kwargs))}).</p>")
    # one line per experiment and runner; the failing signals in full; every row folded away below
    groups: dict[tuple, dict] = {}
    for r in rows:
        g = groups.setdefault((str(r.get("experiment", "")), str(r.get("runner", ""))),
                              {"compared": 0, "passed": 0, "failed": [], "other": {}})
        if r.get("passed") is None:  # count per status, keep the first reason as the example
            count, first = g["other"].get(str(r.get("status", "-")), (0, str(r.get("reason", ""))))
            g["other"][str(r.get("status", "-"))] = (count + 1, first)
        else:
            g["compared"] += 1
            g["passed"] += r.get("passed") is True
            if r.get("passed") is False:
                g["failed"].append(str(r.get("signal", "")))
    summary = []
    for (experiment, runner), g in groups.items():
        verdict = ("-" if not g["compared"] else "PASS" if g["passed"] == g["compared"] else "FAIL")
        summary.append([experiment, runner, f"{g['passed']} / {g['compared']}", ", ".join(g["failed"]),
                        "; ".join(f"{n} {status} (e.g. {first})" if first else f"{n} {status}"
                                  for status, (n, first) in g["other"].items()), verdict])
    parts.append(_table(["experiment", "runner", "signals inside the funnel", "failing signals",
                         "not compared (reason)", "verdict"], summary, "validation-rows", verdict_col="verdict"))
    wanted = ("experiment", "runner", "signal", "verdict", "status", "max_error", "max_error_rel", "points_outside",
              "tol_y", "reason", "run_wall_time")
    shown = []
    for r in rows:
        verdict = {True: "PASS", False: "FAIL"}.get(r.get("passed"), str(r.get("status", "-")))
        shown.append({k: (verdict if k == "verdict" else r.get(k, "")) for k in wanted if k == "verdict" or k in r})
    failing = [row for row in shown if row.get("verdict") == "FAIL"]
    if failing:
        parts.append("<h4>Failing signals</h4>" + _dict_table(failing, verdict_col="verdict"))
    parts.append(f"<details><summary>all {len(shown)} rows</summary>"
                 f"{_dict_table(shown, 'validation-all-rows', verdict_col='verdict')}</details>")
    embedded = 0
    for r in rows:
        plot = r.get("plot")
        if r.get("passed") is False and plot and str(plot).endswith(".png") and Path(plot).is_file() and embedded < 12:
            parts.append(f"<p>funnel of {_e(r.get('experiment'))} / {_e(r.get('runner'))} / {_e(r.get('signal'))}:</p>"
                         f'<div class="wide">{_img(file_base64(plot), "validation-figure", alt=str(plot))}</div>')
            embedded += 1
    return "".join(parts)


def _git_commit() -> str:
    import subprocess

    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def build_report(out: Path, quick: bool = False, skip_crosschecks: bool = False, timeout: float | None = None,
                 crosscheck_duration: float | None = None) -> tuple[Path, dict]:
    """Run everything and write ``out/report.html``; returns (path, summary counts and wall time)."""
    import tempfile

    import elevator_sway as es
    from elevator_sway import sweep

    from . import figures

    start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    timeout = timeout if timeout is not None else (45.0 if quick else 3600.0)
    # quick: 8 s simulated; full: each cross-check's own default duration, unless given
    duration = crosscheck_duration if crosscheck_duration is not None else (8.0 if quick else None)
    section_times: list[dict] = []

    jobs = {}
    if not skip_crosschecks:  # start the external parts first: they run beside the model's runs
        logs = out / "logs"
        logs.mkdir(exist_ok=True)
        few = {"cases": ("stationary-bottom",)} if quick else {}  # quick: the paper's Figure 8 case only
        if duration is not None:
            few["duration"] = duration
        from ..fmu import default_fmu_dir

        fmu_dir = default_fmu_dir()  # the source tree's FMUs, wherever we run
        # quick: the FE model needs about 8 ms of CPU per simulated ms, so it gets 3 s to finish in its limit
        fe = dict(few, **({"duration": 3.0} if quick and crosscheck_duration is None else {}))
        parts = (("fe", "OpenSees FE cross-check", "elevator_sway.validation.fe_opensees", "crosscheck", fe),
                 ("stiff", "stiff-solver cross-check", "elevator_sway.validation.stiff", "crosscheck",
                  dict(few, **({"refinements": 0} if quick else {}))),
                 ("validate", "validation", "elevator_sway.validation.validate", "run_validation",
                  dict({"out": str(out / "validation"), "subset": "fast" if quick else "full",
                        "runners": ("library",) if quick else ("library", "fmu"), "max_plots": 12},
                       **({"fmu_dir": str(fmu_dir)} if fmu_dir.is_dir() else {}))))
        for key, name, module, function, kwargs in parts:
            jobs[key] = _ExternalJob(name, module, function, kwargs, timeout, str(logs / f"{key}.log"))

    t0 = time.perf_counter()
    runs, run_times = _model_runs()
    section_times.append({"part": "model runs (paper's cases, full durations)", "wall_s": time.perf_counter() - t0})

    t0 = time.perf_counter()
    table2_rows = [dict(sweep.case_measures(runs[f"table2-{c}-{d}"]), experiment=f"table2-{c}-{d}")
                   for c in range(1, 11) for d in ("up", "down")]
    images: dict[int, str] = {}
    for number, where in ((9, "bottom"), (10, "middle"), (11, "top")):
        images[number] = figures.png_base64(figures.figure_parked(runs[where], number, where))
    images[12] = figures.png_base64(figures.figure12(runs))
    images[13] = figures.png_base64(figures.figure13(runs["up-5"].scenario.drive, t_rest=2.0))
    images[14] = figures.png_base64(figures.figure14(runs["up-5"], runs["down-5"]))
    images[15] = figures.png_base64(figures.figure15(runs["up-5"], runs["down-5"]))
    images[16] = figures.png_base64(figures.figure16(runs["up-5"], runs["down-5"]))
    with tempfile.TemporaryDirectory() as tmp:
        files = sweep.table2_figures(table2_rows, Path(tmp))
        for number, f in zip((17, 18, 19), files[:3]):
            images[number] = figures.file_base64(f)
        extra_ride = figures.file_base64(files[3]) if len(files) > 3 else ""
    section_times.append({"part": "figures 9-19", "wall_s": time.perf_counter() - t0})

    t0 = time.perf_counter()
    p = es.Parameters()
    checks = []
    from threadpoolctl import threadpool_limits

    linear_models: dict = {}
    # one BLAS thread: on a shared machine a threaded eigensolver can run ten times slower than a single thread
    with threadpool_limits(limits=1, user_api="blas"):
        for make in (lambda: _check_rope(p, quick, linear_models), lambda: _check_car(p, linear_models),
                     lambda: _check_rail(p)):
            try:
                checks.append(make())
            except Exception as e:  # noqa: BLE001 - one broken check must not lose the page
                checks.append(CheckTable("analytic check failed to run", f"{type(e).__name__}: {e}", [], []))
    section_times.append({"part": "analytic checks", "wall_s": time.perf_counter() - t0})

    t0 = time.perf_counter()
    ext = {k: j.result() for k, j in jobs.items()}
    section_times.append({"part": "waiting for the cross-checks and the validation (they ran beside the above)",
                          "wall_s": time.perf_counter() - t0})
    for e in ext.values():
        section_times.append({"part": f"{e.name} (own process)", "wall_s": e.wall_time})

    fe = ext.get("fe")
    fe_series = None
    if fe is not None and fe.ok and isinstance(fe.value, dict):
        series = fe.value.get("series") or {}
        key = next((k for k in series if "bottom" in str(k)), None)
        fe_series = series.get(key) if key else None
    images[8] = figures.png_base64(figures.figure8(runs["bottom"], fe_series, "OpenSees FE"))

    t0 = time.perf_counter()
    found = _findings(runs, table2_rows, fe)
    section_times.append({"part": "findings", "wall_s": time.perf_counter() - t0})

    t0 = time.perf_counter()
    page = _page(quick, found, images, extra_ride, checks, ext, run_times, section_times, start, duration, timeout)
    path = out / "report.html"
    tmp_path = path.with_suffix(".html.part")
    tmp_path.write_text(page.replace("@@WALL@@", f"{time.perf_counter() - start:.1f}"), encoding="utf-8")
    os.replace(tmp_path, path)
    import dataclasses
    import json

    (out / "findings.json").write_text(json.dumps([dataclasses.asdict(f) for f in found], indent=1), encoding="utf-8")
    summary = {s: sum(f.status == s for f in found) for s in ("PASS", "FAIL", "N/A")}
    summary["unavailable"] = [e.name for e in ext.values() if not e.ok]
    if skip_crosschecks:
        summary["unavailable"].append("cross-checks and validation (skipped)")
    summary["wall_time"] = time.perf_counter() - start
    return path, summary


def _page(quick, found, images, extra_ride, checks, ext, run_times, section_times, start, duration, timeout) -> str:
    import datetime

    import elevator_sway as es

    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    tally = {s: sum(f.status == s for f in found) for s in ("PASS", "FAIL", "N/A")}
    h = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
         "<title>elevator-sway validation report</title>", f"<style>{CSS}</style></head><body>",
         "<h1>elevator-sway: validation report</h1>",
         f"<p>Model: the coupled rope-car-shoe-rail model of Wang et al. (Buildings 2025, 15, 3608), docs/model.md; "
         f"elevator-sway {_e(es.__version__)}, commit {_e(_git_commit())}; generated {now} in @@WALL@@ s "
         f"({'quick' if quick else 'full'} report: the paper's cases run in full; cross-checks over "
         f"{f'{duration:g} s' if duration is not None else 'their default durations'} simulated, each external part "
         f"limited to {timeout:g} s; machine load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the "
         "end). Table 1 parameters throughout, nothing tuned.</p>",
         f"<p>Findings: {_badge('PASS')} {tally['PASS']} &nbsp; {_badge('FAIL')} {tally['FAIL']} &nbsp; "
         f"{_badge('N/A')} {tally['N/A']}. Every verdict is computed from this run against the criterion shown; "
         "where the model does not reproduce a finding the reason documented in README.md / docs/model.md is given.</p>",
         "<h2 id='findings-summary'>The paper's findings</h2>"]
    labels: dict[str, str] = {}
    for f in found:
        for piece in f.reason.split(SEP) if f.reason else []:
            labels.setdefault(piece, f"R{len(labels) + 1}")

    def refs(f) -> str:
        return ", ".join(labels[piece] for piece in f.reason.split(SEP)) if f.reason else ""

    rows = [[i + 1, f.figures, f.claim, f.criterion, f.evidence, f.status, refs(f)] for i, f in enumerate(found)]
    h.append(_table(["#", "figure", "paper's finding", "criterion (computed)", "this model", "verdict",
                     "reason (when not reproduced)"], rows, "findings", verdict_col="verdict"))
    if labels:
        h.append("<p><b>Reasons</b> (from README.md's findings table and MODEL.md §10, with this run's numbers):</p>"
                 "<ul id='reasons'>" + "".join(f"<li><b>{label}</b>: {_e(piece)}</li>" for piece, label in labels.items())
                 + "</ul>")

    h.append("<h2 id='figures'>Figures 8-19 from this model</h2>")
    for number in PAPER_FIGURES:
        mine = [f for f in found if str(number) == f.figures or
                ("-" in f.figures and int(f.figures.split("-")[0]) <= number <= int(f.figures.split("-")[1]))]
        box = "".join(f"<p>{_badge(f.status)} {_e(f.claim)}<br><i>{_e(f.evidence)}</i>"
                      + (f"<br>Reason ({refs(f)}): {_e(f.reason.replace(SEP, ' '))}" if f.reason else "") + "</p>"
                      for f in mine) or "<p>(no finding attached to this figure)</p>"
        h.append(f"<section id='figure-{number}'><h3>Figure {number}</h3><div class='figure-row'><figure>"
                 f"{_img(images[number], 'paper-figure', f'fig-{number}', f'Figure {number}')}"
                 f"<figcaption>Paper's caption: {_e(CAPTIONS[number])}</figcaption></figure>"
                 f"<div class='findings-box'><b>The paper's findings here</b>{box}</div></div></section>")
    if extra_ride:
        h.append("<h3>Beyond the paper: ride quality over the Table 2 runs (ISO 18738-1, Wd weighted)</h3>"
                 f"<div class='wide'>{_img(extra_ride, 'extra-figure', alt='ride quality')}</div>")

    h.append("<h2 id='crosschecks'>Cross-checks: the same system by other methods</h2>")
    for key, title, label in (("fe", "OpenSees finite-element model (elevator_sway.validation.fe_opensees)",
                               "OpenSees FE"),
                              ("stiff", "Stiff tight-tolerance solver (elevator_sway.validation.stiff)",
                               "stiff solver")):
        section, _ = _crosscheck_section(title, ext.get(key), label)
        h.append(section)

    h.append("<h2 id='analytic'>Analytic checks</h2>")
    for c in checks:
        h.append(f"<h3>{_e(c.title)}</h3><p>{_e(c.note)}</p>")
        if c.rows:
            h.append(_table(c.columns, c.rows, verdict_col="verdict"))

    h.append(_validation_section(ext.get("validate")))

    h.append("<h2 id='run-times'>Run times</h2>")
    h.append("<p>The paper: 6 min 1 s for a stationary case in MATLAB, 21 min 38 s in ANSYS 18.1. Here (one process, "
             "compiled kernel, warm cache; 'wall' is the solver's own time, 'call' includes setting up):</p>")
    h.append(_table(["run", "simulated [s]", "wall [s]", "call [s]", "real-time factor", "smallest dt [s]", "steps"],
                    [[r["run"], f"{r['simulated_s']:.1f}", f"{r['wall_s']:.3f}", f"{r['call_s']:.3f}",
                      f"{r['rtf']:.0f}", f"{r['dt']:.3g}", r["steps"]] for r in run_times], "run-times"))
    total = sum(r["wall_s"] for r in run_times)
    h.append(f"<p>All {len(run_times)} runs: {sum(r['simulated_s'] for r in run_times):.0f} s simulated in "
             f"{total:.1f} s of solver time.</p>")
    h.append(_table(["part of this report", "wall [s]"], [[s["part"], f"{s['wall_s']:.1f}"] for s in section_times]))
    h.append("</body></html>")
    return "\n".join(h)
