"""Independent check of the time integration: the same equations on scipy's stiff solvers (MODEL.md §9, issue 5).

The coupled system M X'' = F(t, X, X') of :func:`elevator_sway.system.accelerations`
(the library's own compiled assembly, so this checks the integrator and not
a second copy of the physics) is written in first-order form

    y = [X, V],    y' = [V, A(t, X, V)]

and handed to :func:`scipy.integrate.solve_ivp` with a stiff, tight-tolerance
method (Radau IIA of order 5, or LSODA). The shoe force law is piecewise
linear with kinks at lift-off and at plate contact, and the roller dashpot
switches off at lift-off (a jump of the force). A high-order method stepping
across such a point loses its order, so each shoe's two breakpoints are
event functions, in the same modal-approach form the Zhai solver splits at
(``shoes[k, S_MODAL]`` against ``S_LIFT`` and ``S_PLATE``):

    g_lift,k  = Delta_m,k - (lift threshold)     g_plate,k = Delta_m,k - (plate threshold)

Every event is terminal: the integration stops on the breakpoint and starts
again from just past it (a forward-Euler nudge of about 1e-12 s, so that the
solver's first f(t0, y0) is on the new branch), and no step of the stiff
solver ever straddles a kink. After a restart the event that fired only
watches for the crossing back (the direction it did not cross in).

The Jacobian of A is taken by finite differences over groups of columns that
share no row (a greedy colouring of the structural pattern :func:`jacobian_pattern`:
rope tridiagonal, car coupled to the rope's last node and to every rail mode,
each rail's modes coupled among themselves through its two shoes), so one
Jacobian costs 2 (2 n_modes + 3) calls of the assembly instead of
2 (N + 1 + 2 n_modes); it goes to Radau as a sparse matrix (sparse LU) and
to LSODA as a dense one.

Measured (40 rope segments and 40 rail modes, 7 s of stationary-bottom, CPU time on a shared machine):
Radau with this grouped Jacobian and with scipy's own grouping on the same pattern (``jacobian="sparsity"``)
cost the same, 6.5 - 7.7 s; without the pattern (dense differences, dense LU) 47 s. At rtol 1e-9 the
problem is not stiff in practice: the excited rail and contact vibrations must be resolved, so Radau's
steps come out near 2e-4 s (a third of the Zhai step) with about nine calls of the assembly each, and
LSODA, mostly in its Adams mode, needs a seventh of Radau's right-hand-side calls (2.0 s) although it
re-forms its Jacobian at every restart and change of mode. The full size (200 segments, 138 modes)
takes Radau 47 s and LSODA 40 s for those 7 s; the Zhai solver 0.015 s.

Findings (benchmarks/stiff_crosscheck.py, 12 s of stationary-bottom and up-5): at its default step Zhai
agrees with the reference to 0.001 - 0.35 % of a signal's excursion pointwise and 0.15 % in peaks and
RMS at 40 segments and 40 modes. At the full size the retainer-plate impacts of the upper shoes are
stiffer (138 modes) and the sampled impact peaks differ by up to 8 % (car.a_y 7 %, pointwise 13 %),
falling at order 1 - 2 with dt; their 20 Hz low-passed forces agree to 0.4 % in peak and 0.01 % in
RMS (the raw peaks of MODEL.md §9 that do not converge, the low-passed ones that do); and the
difference falls at order 2 while the step is coarse.
It falls more slowly (order 1 - 1.6) at the finest steps because the roller dashpot switches off at
lift-off (the total force jumps by c_sr times the approach rate, MODEL.md §4): at a split point
Zhai takes the acceleration from whichever side of the jump the interpolated crossing lands on and
carries it through the next sub-step (an O(dt) velocity error per lift-off; splitting every crossing,
zhai_split_min = 0, does not help). With c_sr = 0 (a force law with kinks only) the observed order is
2.00 throughout (tests/test_stiff.py).

Both runs start from the preloaded static equilibrium at rest, as
:class:`elevator_sway.solver.Solver` does, and see the inputs of
``Scenario.inputs(t)``; the reference evaluates them at the exact times
its stages need, the Zhai solver samples them on its step grid. Outputs are
recomputed from the state on the Zhai solver's record grid with the same
definitions as its records (rope midpoint, car y, car a_y = X''_car, the
law force F of each shoe, without the dashpot).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy import sparse
from scipy.integrate import solve_ivp

from .. import measures, system
from ..experiments import Scenario, experiment
from ..parameters import Parameters
from ..simulate import simulate
from ..system import S_FORCE, S_LIFT, S_MODAL, S_PLATE

__all__ = ["SIGNALS", "StiffSystem", "ReferenceRun", "jacobian_pattern", "column_groups", "reference_run", "zhai_run", "ZhaiRun",
           "compare", "crosscheck", "CROSSCHECK_PARAMS", "CROSSCHECK_DURATION"]

SIGNALS = ("rope.y_mid", "car.y", "car.a_y", "shoe.F_UL", "shoe.F_UR", "shoe.F_LL", "shoe.F_LR",
           "shoe.F_lp_UL", "shoe.F_lp_UR", "shoe.F_lp_LL", "shoe.F_lp_LR")
"""Compared outputs (SI): rope midpoint [m], car lateral displacement [m] and acceleration [m/s2], shoe forces [N]
sampled, and the shoe forces low-passed at :data:`elevator_sway.measures.DEFAULT_CUTOFF` (20 Hz) from their impulse
(the measure MODEL.md §9 asks for plate impacts, whose sampled peaks do not converge) [N]."""


def low_passed_force(t: np.ndarray, impulse: np.ndarray) -> np.ndarray:
    """The 20 Hz low-pass of the interval-mean force dJ/dt (:func:`elevator_sway.measures.low_passed`) on ``t`` [N].

    NaN where the output ``t`` is too sparse for the filter.
    """
    if t.size < 3 or 0.5 / np.median(np.diff(t)) <= measures.DEFAULT_CUTOFF:
        return np.full(t.size, np.nan)  # output too sparse for the filter
    t_mid, force = measures.low_passed({"time": t, "J": impulse}, "J")
    return np.interp(t, t_mid, force)

CROSSCHECK_PARAMS = {"n_rope_segments": 40, "n_rail_modes": 40}
"""Reduced size used by :func:`crosscheck` when no ``params`` are given (the same for Zhai and the reference)."""

CROSSCHECK_DURATION = {"stationary-bottom": 12.0, "up-5": 12.0}
"""Default simulated time per case [s] for :func:`crosscheck`: both contain lift-off and plate impacts."""

RTOL = 1e-9
"""Relative tolerance of the reference solvers."""

ATOL_SCALE = {"rope": 1e-3, "car_y": 1e-5, "car_theta": 1e-6, "rail": 1e-5}
"""Typical magnitude of each block of X (rope [m], car [m], [rad], rail modal coordinates [m sqrt(kg)]);
the absolute tolerance is RTOL times it (times a frequency of 100 rad/s for the rates)."""


def _first_order(n: int, dX, dV) -> sparse.csc_matrix:
    """[[0, I, 0], [dX, dV, 0], [0, 0, 0]]: the Jacobian of [V, A, F] in y = [X, V, J] (impulse rows zero)."""
    zero = sparse.csr_matrix((4, n))
    return sparse.bmat([[None, sparse.identity(n), None], [dX, dV, None], [zero, zero, sparse.csr_matrix((4, 4))]],
                       format="csc")


def jacobian_pattern(model: system.Model) -> np.ndarray:
    """Structural pattern (rows: A, columns: X) of dA/dX, which dA/dV shares; boolean (n, n).

    Rope node i couples to its neighbours (the last one to the hitch, y_c + h_T theta);
    the car sees the rope's last node and every rail mode of both rails (through the shoes);
    a rail's modes see the car and each other (through the two shoes on that rail). With
    an active-guide state feedback the car rows see every state.
    """
    lay = system.layout(model.n_seg, model.n_modes)
    n = lay.size
    P = np.zeros((n, n), dtype=bool)
    rope = np.arange(lay.rope.start, lay.rope.stop)
    car = [lay.car_y, lay.car_theta]
    for i in rope:
        P[i, max(i - 1, 0):min(i + 2, rope.size)] = True
    P[rope[-1], car] = True
    P[np.ix_(car, [rope[-1]] + car)] = True
    for block in (lay.rail_left, lay.rail_right):
        P[np.ix_(car, range(block.start, block.stop))] = True
        P[block, block] = True
        P[np.ix_(range(block.start, block.stop), car)] = True
    if model.feedback_gain.shape[0] == 2:
        P[car, :] = True
    return P


def column_groups(pattern: np.ndarray) -> list[np.ndarray]:
    """Columns of ``pattern`` in groups that share no row (greedy colouring), for grouped finite differences."""
    n = pattern.shape[1]
    groups: list[list[int]] = []
    used: list[np.ndarray] = []  # rows touched by each group
    for j in range(n):
        rows = pattern[:, j]
        for g, touched in enumerate(used):
            if not np.any(touched & rows):
                groups[g].append(j)
                touched |= rows
                break
        else:
            groups.append([j])
            used.append(rows.copy())
    return [np.array(g) for g in groups]


class StiffSystem:
    """The coupled model as a first-order ODE y' = f(t, y), y = [X, V], for :func:`scipy.integrate.solve_ivp`.

    Parameters
    ----------
    params : Parameters
    scenario : Scenario
        Sway, drive, actuator (and feedback) as for :func:`elevator_sway.simulate`.

    Attributes ``n_rhs`` (calls of the assembly by the solver), ``n_jac`` (Jacobians)
    and ``n_jac_calls`` (calls of the assembly spent on them) count the work.
    """

    def __init__(self, params: Parameters, scenario: Scenario) -> None:
        self.params, self.scenario = params, scenario
        model = system.build_model(params)
        l0 = float(scenario.inputs(np.array([0.0]))[0, 2])
        X0 = system.static_equilibrium(params, model, l0)
        if scenario.feedback is not None:
            model = system.with_feedback(model, *scenario.feedback)
        self.model = model
        self.layout = system.layout(model.n_seg, model.n_modes)
        self.n = self.layout.size
        self.y0 = np.concatenate([X0, np.zeros(self.n), np.zeros(4)])
        self._scratch = system.new_scratch(model.n_modes)
        self.shoes = np.zeros((4, len(system.SHOE_FIELDS)))
        self._inp_t: list[float] = []
        self._inp_v: list[np.ndarray] = []
        self._last_t = math.nan
        self._last_y = np.full(self.y0.size, np.nan)
        self._last_g = np.zeros(8)
        pattern = jacobian_pattern(model)
        self.groups = column_groups(pattern)
        self._rows = [np.flatnonzero(pattern[:, g].any(axis=1)) for g in self.groups]
        self._col_of_row = []  # for each group: the column (of the group) that each touched row belongs to
        for g, rows in zip(self.groups, self._rows):
            owner = np.full(self.n, -1)
            for j in g:
                owner[pattern[:, j]] = j
            self._col_of_row.append(owner[rows])
        self.n_rhs = self.n_jac = self.n_jac_calls = 0
        scale = self.scales()
        self._fd_scale = {True: scale[:self.n], False: scale[self.n:]}  # smallest difference step base per entry

    # --- the assembly -----------------------------------------------------------------------------------------
    def inputs(self, t: float) -> np.ndarray:
        """Input vector at time t [s] (order of :data:`elevator_sway.system.INPUTS`), memoised for the last few t."""
        for k, tk in enumerate(self._inp_t):
            if tk == t:
                return self._inp_v[k]
        inp = np.ascontiguousarray(self.scenario.inputs(np.array([t]))[0], dtype=float)
        self._inp_t.append(t)
        self._inp_v.append(inp)
        if len(self._inp_t) > 8:
            del self._inp_t[0], self._inp_v[0]
        return inp

    def accelerations(self, t: float, X: np.ndarray, V: np.ndarray, out: np.ndarray | None = None,
                      shoes: np.ndarray | None = None) -> np.ndarray:
        """A = X'' at (t, X, V) by :func:`elevator_sway.system.accelerations`; shoe data into ``shoes``."""
        out = np.empty(self.n) if out is None else out
        shoes = self.shoes if shoes is None else shoes
        system.accelerations(X, V, self.inputs(t), self.model, *self._scratch, shoes, out)
        return out

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """f(t, y) = [V, A(t, X, V), F]: the last four are the shoes' law forces, whose integrals J are the impulses."""
        self.n_rhs += 1
        n = self.n
        out = np.empty(y.size)
        out[:n] = y[n:2 * n]
        self.accelerations(t, y[:n], y[n:2 * n], out[n:2 * n])
        out[2 * n:] = self.shoes[:, S_FORCE]
        return out

    def jacobian(self, t: float, y: np.ndarray) -> sparse.csc_matrix:
        """df/dy as a sparse matrix: [[0, I, 0], [dA/dX, dA/dV, 0], [0, 0, 0]] by grouped forward differences.

        The impulse rows are left at zero: J feeds back into nothing, so Newton converges on it all the same.
        """
        self.n_jac += 1
        n = self.n
        X, V = np.ascontiguousarray(y[:n]), np.ascontiguousarray(y[n:2 * n])
        shoes = np.empty_like(self.shoes)
        A0 = self.accelerations(t, X, V, shoes=shoes).copy()
        A1 = np.empty(n)
        blocks = []
        for base, other, is_x in ((X, V, True), (V, X, False)):
            rows_all, cols_all, vals_all = [], [], []
            for g, rows, owner in zip(self.groups, self._rows, self._col_of_row):
                h = 1.49e-8 * np.maximum(np.abs(base[g]), self._fd_scale[is_x][g])
                pert = base.copy()
                pert[g] += h
                h = pert[g] - base[g]  # the step actually taken (round-off)
                if is_x:
                    self.accelerations(t, pert, other, A1, shoes)
                else:
                    self.accelerations(t, other, pert, A1, shoes)
                self.n_jac_calls += 1
                step = np.zeros(n)
                step[g] = h
                rows_all.append(rows)
                cols_all.append(owner)
                vals_all.append((A1[rows] - A0[rows]) / step[owner])
            blocks.append(sparse.csr_matrix((np.concatenate(vals_all), (np.concatenate(rows_all),
                                                                         np.concatenate(cols_all))), shape=(n, n)))
        return _first_order(n, *blocks)

    def scales(self) -> np.ndarray:
        """Typical magnitude of every entry of y (from :data:`ATOL_SCALE`; rates at 100 rad/s)."""
        lay = self.layout
        s = np.empty(self.n)
        s[lay.rope] = ATOL_SCALE["rope"]
        s[lay.car_y] = ATOL_SCALE["car_y"]
        s[lay.car_theta] = ATOL_SCALE["car_theta"]
        s[lay.rail_left] = ATOL_SCALE["rail"]
        s[lay.rail_right] = ATOL_SCALE["rail"]
        return np.concatenate([s, 100.0 * s, np.ones(4)])  # impulses [N.s]

    # --- breakpoints ------------------------------------------------------------------------------------------
    def breakpoint_values(self, t: float, y: np.ndarray) -> np.ndarray:
        """The eight event values [g_lift,UL .. g_lift,LR, g_plate,UL .. g_plate,LR] [m] (memoised for the last (t, y))."""
        if t != self._last_t or not np.array_equal(y, self._last_y):
            n = self.n
            shoes = np.empty_like(self.shoes)
            self.accelerations(t, np.ascontiguousarray(y[:n]), np.ascontiguousarray(y[n:2 * n]), np.empty(n), shoes)
            self._last_g = np.concatenate([shoes[:, S_MODAL] - shoes[:, S_LIFT], shoes[:, S_MODAL] - shoes[:, S_PLATE]])
            self._last_t = t
            self._last_y = y.copy()
        return self._last_g

    def events(self, directions: np.ndarray) -> list:
        """Eight terminal event functions for solve_ivp, with the given crossing directions (0 = either)."""
        out = []
        for k in range(8):
            def g(t, y, k=k):
                return self.breakpoint_values(t, y)[k]
            g.terminal = True
            g.direction = float(directions[k])
            out.append(g)
        return out

    # --- outputs ----------------------------------------------------------------------------------------------
    def outputs(self, t: np.ndarray, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The :data:`SIGNALS` at times ``t`` from states ``Y`` (2n + 4, len(t)), defined as in the Zhai records."""
        n, N = self.n, self.model.n_seg
        out = {s: np.empty(t.size) for s in SIGNALS}
        shoes = np.empty_like(self.shoes)
        A = np.empty(n)
        for i, ti in enumerate(t):
            X, V = np.ascontiguousarray(Y[:n, i]), np.ascontiguousarray(Y[n:2 * n, i])
            self.accelerations(float(ti), X, V, A, shoes)
            out["rope.y_mid"][i] = X[N // 2 - 1] if N % 2 == 0 else 0.5 * (X[N // 2 - 1] + X[N // 2])
            out["car.y"][i] = X[N - 1]
            out["car.a_y"][i] = A[N - 1]
            for k, s in enumerate(system.SHOES):
                out[f"shoe.F_{s}"][i] = shoes[k, S_FORCE]
        for k, s in enumerate(system.SHOES):
            out[f"shoe.F_lp_{s}"] = low_passed_force(t, Y[2 * n + k])
        return out


@dataclass
class ReferenceRun:
    """A run of the stiff reference: signals on ``time``, work counts and wall time [s]."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    method: str
    rtol: float
    wall_time: float
    segments: int
    cpu_time: float = 0.0
    event_times: list[float] = field(default_factory=list)
    event_kinds: list[str] = field(default_factory=list)
    n_steps: int = 0
    n_rhs: int = 0
    n_jac: int = 0
    n_jac_calls: int = 0
    nudges: list[float] = field(default_factory=list)
    states: np.ndarray | None = None


EVENT_NAMES = [f"lift {s}" for s in system.SHOES] + [f"plate {s}" for s in system.SHOES]


def _past_breakpoint(ode: StiffSystem, t: float, y: np.ndarray, fired: list[int], crossing: np.ndarray,
                     limit: float = 1e-6) -> tuple[float, np.ndarray]:
    """A restart point just past the breakpoints ``fired`` crossed at (t, y): a forward-Euler nudge of dt >= 1e-12 s.

    The root of an event is found to a few ulps of t, and may sit on the old side of the kink. Started
    there, the solver's first derivative f(t0, y0) would carry the old branch (with the roller dashpot
    that switches off at lift-off, a jump in the rail accelerations) into its error estimate, and Radau
    then cuts its step to nothing. A nudge of dt costs an error of dt times that jump, below 1e-10 of the
    state at the dt used (about 1e-12 s).
    """
    f = ode.rhs(t, y)
    dt = 1e-12 * max(1.0, abs(t))
    while dt <= limit:
        y_new = y + dt * f
        g = ode.breakpoint_values(t + dt, y_new)
        if np.all(g[fired] * crossing > 0):
            return t + dt, y_new
        dt *= 4.0
    raise RuntimeError(f"breakpoint at t = {t:.12g} s: the state does not leave the kink within {limit:g} s "
                       "(a grazing or sliding contact)")


def reference_run(scenario: Scenario, params: Parameters, t_eval: np.ndarray, method: str = "Radau",
                  rtol: float = RTOL, max_segments: int = 100000, keep_states: bool = False,
                  jacobian: str = "grouped") -> ReferenceRun:
    """Integrate ``scenario`` from the preloaded equilibrium with solve_ivp, restarting at every shoe breakpoint.

    Parameters
    ----------
    scenario : Scenario
    params : Parameters
    t_eval : array
        Output times [s], increasing, from 0.
    method : {"Radau", "LSODA", "BDF"}
        The scipy method.
    rtol : float
        Relative tolerance; the absolute tolerance is rtol times :meth:`StiffSystem.scales`.
    max_segments : int
        Refuse to go on after this many restarts (a chattering contact).
    keep_states : bool
        Also return the states y (2n, len(t_eval)).
    jacobian : {"grouped", "sparsity", "dense"}
        "grouped": :meth:`StiffSystem.jacobian` (sparse for Radau and BDF, dense for LSODA); "sparsity":
        scipy's own grouped differences on the pattern of :func:`jacobian_pattern` (Radau and BDF only);
        "dense": the solver's own column-by-column differences (for comparison of cost).
    """
    from threadpoolctl import threadpool_limits

    # one BLAS thread: LSODA's LINPACK calls level-1 BLAS on short vectors, and threaded OpenBLAS then spins;
    # measured on the 2 shared cores, LSODA took 14x the CPU time (27 s against 2.0 s) with two threads
    with threadpool_limits(limits=1, user_api="blas"):
        return _reference_run(scenario, params, t_eval, method, rtol, max_segments, keep_states, jacobian)


def _reference_run(scenario, params, t_eval, method, rtol, max_segments, keep_states, jacobian) -> ReferenceRun:
    ode = StiffSystem(params, scenario)
    atol = rtol * ode.scales()
    t_end = float(t_eval[-1])
    t, y = float(t_eval[0]), ode.y0.copy()
    directions = np.zeros(8)
    Y = np.empty((ode.y0.size, t_eval.size))
    Y[:, 0] = y
    filled = 1
    run = ReferenceRun(t_eval, {}, method, rtol, 0.0, 0)
    start, cpu = time.perf_counter(), time.process_time()
    if jacobian == "grouped":
        options = {"jac": ode.jacobian if method != "LSODA" else (lambda t, y: ode.jacobian(t, y).toarray())}
    elif jacobian == "sparsity" and method in ("Radau", "BDF"):
        P = sparse.csr_matrix(jacobian_pattern(ode.model))
        options = {"jac_sparsity": _first_order(ode.n, P, P)}
    elif jacobian == "dense":
        options = {}
    else:
        raise ValueError(f"jacobian = {jacobian!r} must be 'grouped', 'dense' or (Radau, BDF) 'sparsity'")
    while t < t_end:
        if run.segments >= max_segments:
            raise RuntimeError(f"more than {max_segments} breakpoint restarts before t = {t:.6g} s")
        run.segments += 1
        g_start = ode.breakpoint_values(t, y).copy()
        sol = solve_ivp(ode.rhs, (t, t_end), y, method=method, t_eval=t_eval[filled:], rtol=rtol, atol=atol,
                        events=ode.events(directions), **options)
        if sol.status < 0:
            raise RuntimeError(f"{method} failed after t = {t:.6g} s: {sol.message}")
        k = len(sol.t)  # a segment between two close breakpoints may hold no output sample (then sol.t == [])
        if k:
            Y[:, filled:filled + k] = sol.y
            filled += k
        if sol.status != 1:
            break
        # a breakpoint: restart on it
        t_ev = min(float(te[0]) for te in sol.t_events if te.size)
        fired = [j for j, te in enumerate(sol.t_events) if te.size and float(te[0]) == t_ev]
        if not t_ev > t:
            raise RuntimeError(f"{method}: breakpoint restart made no progress at t = {t:.9g} s")
        new_directions = np.zeros(8)
        for j in fired:
            run.event_times.append(t_ev)
            run.event_kinds.append(EVENT_NAMES[j])
            # crossing direction: known if it was being watched one way, else from the side it started on;
            # the next segment watches only for the crossing back
            crossing = directions[j] if directions[j] != 0 else -math.copysign(1.0, g_start[j])
            new_directions[j] = -crossing
        y_ev = np.asarray(sol.y_events[fired[0]][0], dtype=float)
        t, y = _past_breakpoint(ode, t_ev, y_ev, fired, -new_directions[fired])
        run.nudges.append(t - t_ev)
        while filled < t_eval.size and t_eval[filled] <= t:  # an output sample inside the nudge (never seen)
            Y[:, filled] = y_ev + (t_eval[filled] - t_ev) * ode.rhs(t_ev, y_ev)
            filled += 1
        # a breakpoint passed just before this one keeps its watch (it still sits on its kink)
        near = np.abs(ode.breakpoint_values(t, y)) < 1e-12
        directions = np.where(near & (new_directions == 0), directions, new_directions)
    run.wall_time, run.cpu_time = time.perf_counter() - start, time.process_time() - cpu
    if filled != t_eval.size:
        raise RuntimeError(f"reference filled {filled} of {t_eval.size} output samples")
    run.signals = ode.outputs(t_eval, Y)
    run.n_rhs, run.n_jac, run.n_jac_calls = ode.n_rhs, ode.n_jac, ode.n_jac_calls
    if keep_states:
        run.states = Y
    return run


class ZhaiRun(NamedTuple):
    """A run of the library's Zhai solver: signals on ``time`` [s], wall and CPU time [s], smallest step dt [s]."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    wall_time: float
    dt: float
    cpu_time: float


def zhai_run(scenario: Scenario, params: Parameters) -> ZhaiRun:
    """The library's Zhai solver (:func:`elevator_sway.simulate`) on ``scenario`` with ``params``."""
    start, cpu = time.perf_counter(), time.process_time()
    res = simulate(scenario, params, progress=False)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    signals = {s: res[s].copy() for s in SIGNALS if "_lp_" not in s}
    for s in system.SHOES:
        signals[f"shoe.F_lp_{s}"] = low_passed_force(res.time, res[f"shoe.J_{s}"])
    return ZhaiRun(res.time, signals, wall, res.dt, cpu)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


def compare(zhai: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> list[dict]:
    """Peak, RMS and largest pointwise difference of each signal, Zhai against the reference.

    Peak is max |s| (for the shoe forces, the largest compressive force [N]); RMS is taken about the value at
    t = 0 (the static equilibrium: zero, or the preload f0 for a shoe force); ``err_pct`` is the largest
    |s_zhai - s_ref| over the run in % of the reference's largest |s - s(0)|.
    """
    rows = []
    for s in SIGNALS:
        a, b = zhai[s], ref[s]
        peak_a, peak_b = float(np.max(np.abs(a))), float(np.max(np.abs(b)))
        rms_a, rms_b = _rms(a - b[0]), _rms(b - b[0])
        swing = float(np.max(np.abs(b - b[0])))
        rows.append({"signal": s, "peak_zhai": peak_a, "peak_ref": peak_b, "peak_diff_pct": 100 * (peak_a - peak_b) / peak_b,
                     "rms_zhai": rms_a, "rms_ref": rms_b, "rms_diff_pct": 100 * (rms_a - rms_b) / rms_b,
                     "err_pct": 100 * float(np.max(np.abs(a - b))) / swing})
    return rows


def crosscheck(cases=("stationary-bottom", "up-5"), duration: float | None = None, method: str = "Radau",
               params: Parameters | None = None, refinements: int = 2) -> dict:
    """Zhai against the stiff reference on ``cases``: the table the validation report renders (SI units).

    Parameters
    ----------
    cases : sequence of str
        Named experiments.
    duration : float, optional
        Simulated time of every case [s]; default :data:`CROSSCHECK_DURATION` (12 s: both cases then hold
        lift-offs and plate impacts).
    method : {"Radau", "LSODA"}
        The scipy solver of the reference.
    params : Parameters, optional
        Used for both solvers; default ``Parameters(**CROSSCHECK_PARAMS)`` (40 rope segments, 40 rail modes:
        the full size, 200 and 138, takes Radau about 7 times the CPU time, 47 s for 7 s of stationary-bottom).
    refinements : int
        Also run Zhai at dt/2, ..., dt/2**refinements (fixed steps) to show the difference fall with dt.

    Returns
    -------
    dict
        ``name``; ``rows`` (case, signal, peak_zhai, peak_ref, peak_diff_pct, rms_zhai, rms_ref, rms_diff_pct,
        err_pct); ``timing`` (case, zhai_s, ref_s wall times, zhai_cpu_s, ref_cpu_s, ref_segments, ref_events,
        ref_rhs_calls, zhai_dt); ``convergence`` (case, signal, dt,
        err_pct, peak_diff_pct for each Zhai step); ``series`` {case: {time, zhai: {signal}, ref: {signal}}};
        ``notes``.
    """
    params = params or Parameters(**CROSSCHECK_PARAMS)
    out = {"name": f"stiff ODE ({method})", "rows": [], "timing": [], "convergence": [], "series": {}, "notes": []}
    if cases:  # load the compiled kernels before anything is timed
        simulate(experiment(cases[0], params, duration=10 * params.output_interval), params, progress=False)
    for case in cases:
        T = duration if duration is not None else CROSSCHECK_DURATION.get(case, 12.0)
        scenario = experiment(case, params, duration=T)
        base = zhai_run(scenario, params)
        t, zhai, zhai_s, dt0 = base.time, base.signals, base.wall_time, base.dt
        ref = reference_run(scenario, params, t, method=method)
        for row in compare(zhai, ref.signals):
            out["rows"].append({"case": case, **row})
        out["timing"].append({"case": case, "zhai_s": zhai_s, "ref_s": ref.wall_time, "zhai_cpu_s": base.cpu_time,
                              "ref_cpu_s": ref.cpu_time, "ref_segments": ref.segments, "ref_events": len(ref.event_times),
                              "ref_rhs_calls": ref.n_rhs + ref.n_jac_calls, "zhai_dt": dt0})
        out["series"][case] = {"time": t, "zhai": zhai, "ref": ref.signals}
        for k in range(refinements + 1):
            dt = dt0 / 2**k
            t_k, run = zhai_run(scenario, params.replace(dt=dt))[:2]
            if t_k.shape != t.shape or np.max(np.abs(t_k - t)) > 1e-9:
                raise RuntimeError("Zhai runs at different dt recorded different grids")
            for row in compare(run, ref.signals):
                out["convergence"].append({"case": case, "signal": row["signal"], "dt": dt, "err_pct": row["err_pct"],
                                           "peak_diff_pct": row["peak_diff_pct"], "rms_diff_pct": row["rms_diff_pct"]})
        conv = [c for c in out["convergence"] if c["case"] == case]
        if refinements > 0:
            err = np.array([[c["err_pct"] for c in conv if c["signal"] == s] for s in SIGNALS])
            orders = np.log2(err[:, :-1] / err[:, 1:])
            out["notes"].append(f"{case}: observed order of max|Zhai - reference| per halving of dt (over the "
                                f"signals): " + "; ".join(f"dt/{2**k} -> dt/{2**(k + 1)}: {o.min():.2f} - {o.max():.2f}"
                                                          for k, o in enumerate(orders.T)))
        kinds = sorted(set(ref.event_kinds))
        out["notes"].append(f"{case}: {T:g} s, Zhai dt = {dt0:.4g} s ({zhai_s:.2f} s wall); {method} rtol = {ref.rtol:g} "
                            f"({ref.wall_time:.1f} s wall, {ref.n_rhs} calls of the assembly + {ref.n_jac_calls} for "
                            f"{ref.n_jac} Jacobians), restarted at {len(ref.event_times)} breakpoints "
                            f"({', '.join(kinds) if kinds else 'none'})")
    out["notes"].append(f"same Parameters for both solvers: n_rope_segments = {params.n_rope_segments}, "
                        f"n_rail_modes = {params.n_rail_modes} (default 200 and 138)")
    out["notes"].append("times exclude the one-off set-up both share (compiled kernels, rail modes: a short warm-up "
                        "run goes first); the reference runs with one BLAS thread")
    out["notes"].append("RMS about the value at t = 0 (the preload f0 for shoe forces); err_pct: largest pointwise "
                        "|Zhai - reference| in % of the reference's largest excursion from t = 0")
    return out
