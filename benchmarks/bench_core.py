"""Speed of the compiled Zhai solver against the same model under scipy's ``solve_ivp`` (MODEL.md §9).

For ``stationary-bottom`` (120 s) and ``up-5`` (46 s) at the default Parameters it prints the wall time,
inner steps, steps per second and real-time factor of ``elevator_sway.simulate`` (warm, best of 3), then
integrates the same equations, y = [X, V] -> [V, A] through the compiled ``system.accelerations``, with
``scipy.integrate.solve_ivp`` and prints its wall time, RHS evaluations, accuracy against Zhai and the
speed ratio. Timing targets (real-time factor >= 300, speed ratio >= 50) are printed, never asserted; the
exit status is 1 if solve_ivp and Zhai disagree beyond PEAK_TOLERANCE or RMS_TOLERANCE.

    python benchmarks/bench_core.py [--quick] [--method M] [--rtol R] [--atol A] [--window SECONDS]

``--quick`` (CI smoke run) limits solve_ivp to the first QUICK_WINDOW seconds.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from dataclasses import dataclass

import numba
import numpy as np
import scipy
from scipy.integrate import solve_ivp

import elevator_sway as es
from elevator_sway import measures, solver, system

EXPERIMENTS = ("stationary-bottom", "up-5")
REPEATS = 3                 # Zhai runs timed; the best counts
WARM_DURATION = 1.0         # [s] simulated by the untimed run that loads the numba cache
# solve_ivp setting: of a survey at the defaults (rtol no looser than scipy's default 1e-3), the fastest that
# passes both checks on both runs. Wall s, stationary-bottom 120 s / up-5 46 s, one run each, 2-core Xeon:
#   DOP853 rtol 1e-3 atol 1e-6: 11.5 / 15.8     RK45 1e-3/1e-6: 12.7 / 21.8     RK23 1e-3/1e-6: 9.0 / 13.2
#   DOP853 1e-6/1e-9: 16.8 / 35.9     DOP853 1e-8/1e-11: 24.6 / 58.4     RK45 1e-6/1e-9: 19.9 / 40.5
# RK23 fails the up-5 force RMS (+7 %), and so does RK45 at 1e-6 (+5.4 %); all agree on the rope peak to
# 1e-4. (RK23 at 1e-2/1e-5 passes, in 8.7 / 9.8 s, by chance: the same method at 1e-3 fails.) The explicit
# methods are held by stability (rail modes up to 126 Hz, plate contact), not by the tolerance. The implicit
# ones, with finite-difference Jacobians of 954 unknowns, are far slower: the first 20 s took Radau (1e-3)
# 118 s and LSODA (1e-6) 204 s; the first 2 s took BDF (1e-3) 96 s.
IVP_METHOD, IVP_RTOL, IVP_ATOL = "DOP853", 1e-3, 1e-6
IVP_BUDGET = 300.0          # [s] a solve_ivp run estimated longer than this runs on IVP_FALLBACK_WINDOW only
IVP_FALLBACK_WINDOW = 20.0  # [s]
PILOT_WINDOW = 1.0          # [s] short solve_ivp run that estimates the cost of a full one
QUICK_WINDOW = 5.0          # [s]
PEAK_TOLERANCE = 0.01       # relative, peak |rope.y_mid|
RMS_TOLERANCE = 0.05        # relative, RMS of shoe.F_UL's interval means (to the end of the cruise for a run)
RTF_TARGET = 300.0
RATIO_TARGET = 50.0


@dataclass
class ZhaiRun:
    """The best of REPEATS timed ``simulate`` runs."""

    result: es.Result
    wall: float  # [s]

    @property
    def span(self) -> float:
        """Simulated time [s]."""
        return float(self.result.time[-1] - self.result.time[0])

    @property
    def splits(self) -> int:
        """Breakpoint splits (extra inner steps)."""
        return int(self.result["solver.splits"][-1])

    @property
    def steps(self) -> int:
        """Inner steps: full steps plus breakpoint splits."""
        return self.result.steps + self.splits

    @property
    def rtf(self) -> float:
        """Real-time factor: simulated time / wall time."""
        return self.span / self.wall


@dataclass
class IvpRun:
    """One solve_ivp run with the outputs on the Zhai output grid."""

    method: str
    rtol: float
    atol: float
    wall: float       # [s]
    nfev: int
    window: float     # simulated time [s]
    note: str         # why this window
    y_mid: np.ndarray  # rope midpoint [m]
    f_ul: np.ndarray   # upper-left shoe force [N]
    j_ul: np.ndarray   # its cumulative impulse [N.s] (integrated with the state: interval means converge)


def time_zhai(name: str, params: es.Parameters, duration: float | None = None) -> ZhaiRun:
    """Warm the numba cache with a short untimed run, then time ``simulate`` REPEATS times; keep the best."""
    es.simulate(name, params, duration=WARM_DURATION, progress=False)
    best = None
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = es.simulate(name, params, duration=duration, progress=False)
        wall = time.perf_counter() - start
        if best is None or wall < best.wall:
            best = ZhaiRun(result, wall)
    return best


def rope_midpoint(X: np.ndarray, n_seg: int) -> np.ndarray:
    """Rope displacement at xi = 1/2 from states X (rows or a single state), as the solver records it."""
    if n_seg % 2 == 0:
        return X[..., n_seg // 2 - 1]
    return 0.5 * (X[..., n_seg // 2 - 1] + X[..., n_seg // 2])


class FirstOrderModel:
    """The coupled model as y' = f(t, y), y = [X, V, J], for ``solve_ivp``; starts at the solver's equilibrium.

    J [N.s] is the upper-left shoe's cumulative impulse (J' = F_UL), integrated with the state as the Zhai
    kernel integrates shoe.J_UL, so that both give the mean force over each output interval: every impact
    counts, where raw samples of an impact-laden force catch or miss the impacts.
    """

    def __init__(self, params: es.Parameters, scenario: es.Scenario) -> None:
        inp0 = scenario.inputs(np.array([0.0]))[0]
        start = solver.Solver(params, float(inp0[2]), scenario.l_range, inputs0=inp0)
        self.scenario = scenario
        self.model = start.model
        self.n = start.X.size
        self.y0 = np.concatenate([start.X, np.zeros(self.n), [0.0]])
        self.phi_up = np.empty(self.model.n_modes)
        self.phi_low = np.empty(self.model.n_modes)
        self.z_cache = system.fresh_z_cache()
        self.shoes = np.zeros((4, len(system.SHOE_FIELDS)))
        self.A = np.empty(self.n)
        self.calls = 0  # RHS evaluations, including those of finite-difference Jacobians

    def _accelerations(self, t: float, y: np.ndarray) -> None:
        inp = self.scenario.inputs(np.array([t]))[0]
        system.accelerations(y[:self.n], y[self.n:2 * self.n], inp, self.model, self.phi_up, self.phi_low,
                             self.z_cache, self.shoes, self.A)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """[V, A, F_UL] at time t [s] and state y."""
        self.calls += 1
        self._accelerations(t, y)
        return np.concatenate([y[self.n:2 * self.n], self.A, [self.shoes[0, system.S_FORCE]]])

    def shoe_forces(self, t: np.ndarray, Y: np.ndarray, shoe: int = 0) -> np.ndarray:
        """Contact force [N] of shoe ``shoe`` (0 = UL) at times t and states Y (one row per time)."""
        out = np.empty(t.size)
        for i in range(t.size):
            self._accelerations(float(t[i]), np.ascontiguousarray(Y[i]))
            out[i] = self.shoes[shoe, system.S_FORCE]
        return out


def solve(fom: FirstOrderModel, t_eval: np.ndarray, method: str, rtol: float, atol: float):
    """solve_ivp from t_eval[0] to t_eval[-1]; returns (solution, wall time [s])."""
    start = time.perf_counter()
    sol = solve_ivp(fom.rhs, (t_eval[0], t_eval[-1]), fom.y0, method=method, rtol=rtol, atol=atol, t_eval=t_eval)
    wall = time.perf_counter() - start
    if not sol.success:
        raise RuntimeError(f"solve_ivp ({method}) failed: {sol.message}")
    return sol, wall


def choose_window(fom: FirstOrderModel, duration: float, requested: float | None, method: str, rtol: float,
                  atol: float) -> tuple[float, str]:
    """Simulated span for solve_ivp: ``requested``, else the full run unless a pilot run predicts > IVP_BUDGET."""
    if requested is not None:
        window = min(requested, duration)
        return window, "full run" if window == duration else f"first {window:g} s of {duration:g} s, set by --window or --quick"
    _, pilot = solve(fom, np.array([0.0, PILOT_WINDOW]), method, rtol, atol)
    estimate = pilot * duration / PILOT_WINDOW
    if estimate <= IVP_BUDGET:
        return duration, "full run"
    window = min(IVP_FALLBACK_WINDOW, duration)
    return window, (f"first {window:g} s of {duration:g} s: a full run was estimated at {estimate:.0f} s "
                    f"> {IVP_BUDGET:.0f} s")


def run_ivp(fom: FirstOrderModel, t_eval: np.ndarray, method: str, rtol: float, atol: float, note: str) -> IvpRun:
    """Time one solve_ivp run on the grid ``t_eval``, then evaluate the outputs there (untimed)."""
    fom.calls = 0
    sol, wall = solve(fom, t_eval, method, rtol, atol)
    nfev = fom.calls
    states = np.ascontiguousarray(sol.y.T)
    return IvpRun(method, rtol, atol, wall, nfev, float(t_eval[-1] - t_eval[0]), note,
                  rope_midpoint(states, fom.model.n_seg), fom.shoe_forces(sol.t, states), states[:, -1].copy())


def rms(x: np.ndarray) -> float:
    """Root mean square."""
    return float(np.sqrt(np.mean(np.square(x))))


def relative(value: float, reference: float) -> float:
    """value / reference - 1."""
    return value / reference - 1.0


def verdict(ok: bool, good: str = "ok", bad: str = "FAIL") -> str:
    """A one-word outcome."""
    return good if ok else bad


def print_zhai(run: ZhaiRun) -> None:
    """Figures of the timed Zhai run."""
    r = run.result
    print(f"  Zhai (elevator_sway.simulate, warm, best of {REPEATS})")
    print(f"    wall time          {run.wall:.4f} s")
    print(f"    step dt            {r.dt:.6g} s smallest, automatic per 2 s block (whole-run bound {r.dt_max:.4g} s, "
          f"set by the {r.dt_limiter})")
    print(f"    inner steps        {run.steps} ({run.steps - run.splits} steps + {run.splits} breakpoint splits)")
    print(f"    inner steps / s    {run.steps / run.wall:.4g}")
    print(f"    real-time factor   {run.rtf:.1f} (target >= {RTF_TARGET:g}: {verdict(run.rtf >= RTF_TARGET, 'met', 'below')})")


def compare(zhai: ZhaiRun, ivp: IvpRun) -> dict[str, float]:
    """Print the solve_ivp figures beside Zhai's over the same span; returns the comparison figures."""
    peak_z, peak_i = float(np.abs(zhai.result["rope.y_mid"]).max()), float(np.abs(ivp.y_mid).max())
    # the RMS of the mean force over each output interval (from the cumulative impulses), to the end of the
    # cruise for a run: from the deceleration on the upper shaft's plate impacts do not converge (Zhai at other
    # steps moves them 2-9 %, benchmarks/cosim_accuracy.py); the whole run when parked
    n = ivp.j_ul.size
    t = zhai.result.time[:n]
    end = measures.steady_window(zhai.result)[1] if hasattr(zhai.result.scenario.drive, "times") else t[-1]
    keep = 0.5 * (t[1:] + t[:-1]) <= end + 1e-9
    mean_z = measures.interval_mean_force(zhai.result, "shoe.J_UL", t)[1]
    mean_i = np.diff(ivp.j_ul) / np.diff(t)
    rms_z, rms_i = rms(mean_z[keep]), rms(mean_i[keep])
    raw = t <= end + 1e-9
    raw_z, raw_i = rms(zhai.result["shoe.F_UL"][:n][raw]), rms(ivp.f_ul[raw])
    row = {"peak_diff": relative(peak_i, peak_z), "rms_diff": relative(rms_i, rms_z), "ratio": ivp.wall / zhai.wall}
    print(f"  solve_ivp ({ivp.method}, rtol {ivp.rtol:.0e}, atol {ivp.atol:.0e}; single run, outputs on the Zhai grid)")
    print(f"    window             {ivp.window:g} s ({ivp.note})")
    print(f"    wall time          {ivp.wall:.3f} s (solve_ivp call only; Zhai's includes its set-up)")
    print(f"    RHS evaluations    {ivp.nfev} (counted in the RHS: finite-difference Jacobians included)")
    print(f"    wall per RHS       {1e6 * ivp.wall / ivp.nfev:.1f} us (Zhai: {1e6 * zhai.wall / zhai.steps:.2f} us per "
          "inner step, set-up included)")
    print(f"    peak |rope.y_mid|  solve_ivp {peak_i:.6f} m, Zhai {peak_z:.6f} m, rel diff {row['peak_diff']:+.2e} "
          f"(tol {PEAK_TOLERANCE:.0%}): {verdict(abs(row['peak_diff']) <= PEAK_TOLERANCE)}")
    span = f"[{t[0]:g}, {min(end, t[-1]):g}] s"
    print(f"    RMS shoe.F_UL      interval means over {span}: solve_ivp {rms_i:.3f} N, Zhai {rms_z:.3f} N, rel diff "
          f"{row['rms_diff']:+.2e} (tol {RMS_TOLERANCE:.0%}): {verdict(abs(row['rms_diff']) <= RMS_TOLERANCE)}")
    print(f"                       (raw samples, not judged: solve_ivp {raw_i:.3f} N, Zhai {raw_z:.3f} N, "
          f"{relative(raw_i, raw_z):+.2e})")
    print(f"    speed ratio        solve_ivp / Zhai wall over the same {ivp.window:g} s: {row['ratio']:.1f}x "
          f"(Zhai {zhai.wall:.4f} s; target >= {RATIO_TARGET:g}x: {verdict(row['ratio'] >= RATIO_TARGET, 'met', 'below')})")
    return row


def bench_experiment(name: str, params: es.Parameters, args: argparse.Namespace) -> dict:
    """Benchmark one experiment; returns its summary row."""
    scenario = es.experiment(name, params)
    print(f"\n== {name}: {scenario.description}, {scenario.duration:g} s ==")
    full = time_zhai(name, params)
    print_zhai(full)
    fom = FirstOrderModel(params, scenario)
    window, note = choose_window(fom, scenario.duration, args.window, args.method, args.rtol, args.atol)
    zhai = full if window == scenario.duration else time_zhai(name, params, duration=window)
    t_eval = np.clip(zhai.result.time, 0.0, window)  # the grid's last time may exceed the span by round-off
    ivp = run_ivp(fom, t_eval, args.method, args.rtol, args.atol, note)
    row = compare(zhai, ivp)
    return {"name": name, "full": full, "ivp": ivp, **row}


def print_summary(rows: list[dict]) -> None:
    """The final table, one row per experiment."""
    head = (f"{'experiment':<18}{'sim [s]':>8}{'Zhai [s]':>10}{'steps':>9}{'steps/s':>10}{'RTF':>7}"
            f"{'ivp span':>9}{'ivp [s]':>9}{'RHS evals':>10}{'peak diff':>11}{'RMS diff':>10}{'ratio':>8}")
    print("\nSummary (Zhai: full run, warm, best of 3; ivp: solve_ivp single run; ratio = ivp / Zhai wall over "
          "the ivp span)")
    print(head)
    print("-" * len(head))
    for r in rows:
        full, ivp = r["full"], r["ivp"]
        print(f"{r['name']:<18}{full.span:>8.0f}{full.wall:>10.4f}{full.steps:>9d}{full.steps / full.wall:>10.3g}"
              f"{full.rtf:>7.0f}{ivp.window:>9.0f}{ivp.wall:>9.2f}{ivp.nfev:>10d}{r['peak_diff']:>+11.1e}"
              f"{r['rms_diff']:>+10.1e}{r['ratio']:>7.1f}x")
    print(f"targets (printed, not asserted): RTF >= {RTF_TARGET:g}, ratio >= {RATIO_TARGET:g}x; "
          f"solve_ivp: {rows[0]['ivp'].method}, rtol {rows[0]['ivp'].rtol:.0e}, atol {rows[0]['ivp'].atol:.0e}")


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (else what platform reports)."""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def print_machine() -> None:
    """Machine and library facts that the figures depend on."""
    parallel = any(getattr(k, "targetoptions", {}).get("parallel", False)
                   for k in (solver.advance, system.accelerations))
    blas = ", ".join(f"{v}={os.environ[v]}" for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS") if v in os.environ)
    print("\nMachine")
    print(f"  CPU                {cpu_model()} ({os.cpu_count()} logical CPUs)")
    print(f"  Python             {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
          f"numba {numba.__version__}")
    print(f"  threads            1: the kernels are @njit without parallel=True (parallel: {parallel}), so the numba "
          f"pool ({numba.get_num_threads()} threads) is unused; solve_ivp runs in this Python thread")
    print(f"  OpenBLAS           settings left as they are ({blas or 'OPENBLAS_NUM_THREADS and OMP_NUM_THREADS unset'})")


def parse_args(argv: list[str]) -> argparse.Namespace:
    """Command-line options; --quick implies --window QUICK_WINDOW."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"solve_ivp on the first {QUICK_WINDOW:g} s only (CI)")
    parser.add_argument("--method", default=IVP_METHOD, help=f"solve_ivp method (default {IVP_METHOD})")
    parser.add_argument("--rtol", type=float, default=IVP_RTOL, help=f"solve_ivp rtol (default {IVP_RTOL:g})")
    parser.add_argument("--atol", type=float, default=IVP_ATOL, help=f"solve_ivp atol (default {IVP_ATOL:g})")
    parser.add_argument("--window", type=float, default=None,
                        help="simulated span of solve_ivp [s] (default: the full run unless estimated too slow)")
    args = parser.parse_args(argv)
    if args.quick and args.window is None:
        args.window = QUICK_WINDOW
    if args.window is not None and not (math.isfinite(args.window) and args.window > 0):
        parser.error("--window must be a positive number of seconds")
    return args


def main(argv: list[str]) -> int:
    """Run the benchmark; returns the exit status (1 if solve_ivp and Zhai disagree beyond tolerance)."""
    args = parse_args(argv)
    params = es.Parameters()
    rows = [bench_experiment(name, params, args) for name in EXPERIMENTS]
    print_summary(rows)
    print_machine()
    failed = [r["name"] for r in rows if abs(r["peak_diff"]) > PEAK_TOLERANCE or abs(r["rms_diff"]) > RMS_TOLERANCE]
    if failed:
        print(f"\nFAIL: solve_ivp and Zhai disagree beyond tolerance for {', '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
