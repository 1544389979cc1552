"""An independent finite-element model of the guide rails under the moving shoes (MODEL.md §4, §6, §7).

This module shares no code with the model it checks: it imports nothing from
``elevator_sway``. It reads a run only as recorded numbers (the columns
``time``, ``car.y``, ``car.theta``, ``drive.l``, ``drive.v``, ``building.y_roof``
and the shoe columns) and the parameters only as plain values (a mapping of
MODEL.md names to numbers), and rebuilds everything else from MODEL.md:

- each rail (§6): Euler-Bernoulli beam, Hermite cubic elements, consistent
  mass, bracket springs k_b at z_j = H - (j - 1) l_span, free ends, assembled
  as ``scipy.sparse`` matrices in physical degrees of freedom (no modes);
- damping: every mode of the discrete beam gets the ratio zeta_rail, as in the
  spec: C = M Phi diag(2 zeta omega) Phi^T M, built once from a dense
  ``scipy.linalg.eigh`` of the assembled (K, M) (it is the only dense matrix;
  ``damping="rayleigh"`` gives a sparse alpha M + beta K instead);
- the sway (§7): bracket j's ground end moves psi(z_j) Y(t), psi the cubic
  cantilever shape;
- the shoes (§4): the upper and lower shoe on each rail, at z_1 = H - l(t) and
  z_2 = z_1 - h_T - h_B, moving with the recorded drive; the approach
  Delta = w(z_k) - y_k (left rail) or y_k - w(z_k) (right rail) with
  y_1 = y_c + h_T theta, y_2 = y_c - h_B theta from the recorded car motion;
  the force law with preload, lift-off and retainer plate and the roller
  dashpot c_sr on dDelta/dt while the roller touches; w(z_k) and the shoe's
  load on the rail both through the element's Hermite shape functions at z_k;
- time integration: implicit Newmark, average acceleration
  (gamma = 1/2, beta = 1/4), fixed step. The contact is solved implicitly
  every step: with the effective stiffness K_eff = K + 2 C / dt + 4 M / dt^2
  inverted once, the rail's displacement is u = u* - K_eff^-1 G^T F, so the
  two shoes' approaches solve Delta + S F(Delta) = Delta* with the 2 x 2
  dynamic flexibility S = G K_eff^-1 G^T; the piecewise-linear law is solved
  exactly by trying its 3 x 3 branch pairs (:func:`solve_shoes`).

The car motion is prescribed, not coupled back: the check asks whether the
rail and contact model of the library turns the same car motion into the same
shoe forces. :func:`moving_load_series` is the closed-form benchmark (a
constant force crossing a simply supported span), :func:`travel_windows` and
:func:`window_measures` cut a run into start, acceleration, cruise,
deceleration and arrival and measure each.
"""
from __future__ import annotations

import math
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
from numba import njit
from scipy.signal import butter, sosfiltfilt

__all__ = ["WINDOWS", "travel_windows", "window_measures", "RailFE", "build_rail", "solve_shoes", "force_law",
           "run_rail", "moving_load_series", "simply_supported_span", "run_moving_load", "recorded_motion",
           "Newmark", "MOTION_COLUMNS", "RAIL_PARAMETERS", "LOWPASS_HZ"]

WINDOWS = ("start", "acceleration", "cruise", "deceleration", "arrival")
"""The phases of a run in time order: parked before departure, speeding up, constant speed, slowing down,
parked after arrival."""

RAIL_PARAMETERS = ("H", "l_span", "E_rail", "I_rail", "rho_rail", "k_b", "zeta_rail", "f0", "k_sr", "k_rr",
                   "k_cr", "d0", "c_sr", "h_T", "h_B")
"""The MODEL.md parameters this module reads (SI units)."""

LOWPASS_HZ = 20.0
"""Cutoff of the low-passed force peaks [Hz] (MODEL.md §9: below the rail's first mode, 26 Hz)."""


# ---------------------------------------------------------------------------------------------------------------
# windows and measures of a recorded run


def travel_windows(t: np.ndarray, v: np.ndarray, tol: float = 1e-9) -> dict[str, tuple[float, float]]:
    """Split a run into :data:`WINDOWS` from its recorded car speed ``v`` [m/s] at times ``t`` [s].

    Returns name -> (t_from, t_to) [s]: start = before the car moves, acceleration = from departure to the first
    sample at full speed, cruise = at full speed, deceleration = from the last sample at full speed to the stop,
    arrival = after the stop. Raises ValueError for a run that never moves.
    """
    t, v = np.asarray(t, dtype=float), np.abs(np.asarray(v, dtype=float))
    moving = np.flatnonzero(v > tol)
    if moving.size == 0:
        raise ValueError("the car never moves (|drive.v| is zero throughout): a parked run has no travel windows")
    v_max = v.max()
    full = np.flatnonzero(v >= v_max * (1.0 - 1e-6))
    t_dep, t_stop = t[max(moving[0] - 1, 0)], t[min(moving[-1] + 1, t.size - 1)]
    return {"start": (float(t[0]), float(t_dep)), "acceleration": (float(t_dep), float(t[full[0]])),
            "cruise": (float(t[full[0]]), float(t[full[-1]])), "deceleration": (float(t[full[-1]]), float(t_stop)),
            "arrival": (float(t_stop), float(t[-1]))}


def _interval_mean(t: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval mid times [s] and mean force dJ/dt over each interval [N] from a cumulative impulse J [N s]."""
    return 0.5 * (t[1:] + t[:-1]), np.diff(J) / np.diff(t)


def _lowpass(t: np.ndarray, f: np.ndarray, cutoff: float = LOWPASS_HZ) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass of samples f at times t (uniform) [same unit as f]."""
    fs = 1.0 / float(np.median(np.diff(t)))
    return sosfiltfilt(butter(4, cutoff, fs=fs, output="sos"), f)


def window_measures(t: np.ndarray, J_F: np.ndarray, J_P: np.ndarray | None = None, y_mid: np.ndarray | None = None,
                    windows: Mapping[str, tuple[float, float]] | None = None,
                    cutoff: float = LOWPASS_HZ) -> dict[str, dict[str, float]]:
    """Per-window measures of one shoe from its cumulative contact impulse ``J_F`` [N s] on the output times ``t``.

    Returns window -> {``rms`` [N]: RMS of the interval-mean force; ``fluctuation_rms`` [N]: its RMS about the
    window mean; ``amplitude`` [N]: sqrt(2) fluctuation_rms (the steady force amplitude of MODEL.md §9);
    ``mean`` [N];
    ``lowpass_peak`` [N]: peak of the interval-mean force low-passed at ``cutoff`` Hz (filtered over the whole
    run, then cut); with ``J_P`` [N s] also ``plate_impulse`` [N s]; with ``y_mid`` [m] also ``rope_peak`` [m]:
    the peak |rope midpoint|}.
    """
    tm, f = _interval_mean(t, J_F)
    f_lp = _lowpass(tm, f, cutoff)
    out: dict[str, dict[str, float]] = {}
    for name, (a, b) in (windows or {"all": (t[0], t[-1])}).items():
        m = (tm >= a) & (tm <= b)
        if m.sum() < 2:
            raise ValueError(f"window {name!r} [{a}, {b}] s holds fewer than two output intervals")
        w = {"mean": float(f[m].mean()), "rms": float(np.sqrt(np.mean(f[m] ** 2))),
             "fluctuation_rms": float(np.std(f[m])), "lowpass_peak": float(f_lp[m].max())}
        w["amplitude"] = math.sqrt(2.0) * w["fluctuation_rms"]
        if J_P is not None:
            w["plate_impulse"] = float(np.interp(b, t, J_P) - np.interp(a, t, J_P))
        if y_mid is not None:
            k = (t >= a) & (t <= b)
            w["rope_peak"] = float(np.abs(y_mid[k]).max())
        out[name] = w
    return out


# ---------------------------------------------------------------------------------------------------------------
# the rail


def _hermite(xi: float, L: float) -> np.ndarray:
    """Hermite cubic shape functions (w_a, w'_a, w_b, w'_b) at local coordinate xi in [0, 1] of an element L [m]."""
    x2, x3 = xi * xi, xi * xi * xi
    return np.array([1 - 3 * x2 + 2 * x3, L * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, L * (x3 - x2)])


def _psi(z: np.ndarray, H: float) -> np.ndarray:
    """Building's cubic cantilever mode shape 1.5 (z/H)^2 - 0.5 (z/H)^3 (MODEL.md §7) [-]."""
    s = np.asarray(z, dtype=float) / H
    return 1.5 * s * s - 0.5 * s**3


@dataclass
class RailFE:
    """One rail in physical degrees of freedom (node i: w at 2 i [m], dw/dz at 2 i + 1 [-]); SI units.

    ``K`` [N/m ...] includes the bracket springs, ``M`` [kg ...] is the consistent mass, ``C`` [N s/m ...] the
    damping (dense ndarray for modal damping, sparse for Rayleigh), ``bracket_dofs`` the w-DOF of each bracket
    (top first, as ``bracket_z``), ``omega`` the circular frequencies of the discrete beam [rad/s].
    """

    node_z: np.ndarray
    K: sp.csr_matrix
    M: sp.csr_matrix
    C: object
    bracket_z: np.ndarray
    bracket_dofs: np.ndarray
    k_b: float
    omega: np.ndarray

    @property
    def n_dof(self) -> int:
        return 2 * self.node_z.size

    def load_vectors(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`load_vector` for many heights: (first DOF of each element (n,), weights (n, 4))."""
        z = np.asarray(z, dtype=float)
        e = np.clip(np.searchsorted(self.node_z, z, side="right") - 1, 0, self.node_z.size - 2)
        L = self.node_z[e + 1] - self.node_z[e]
        xi = np.clip((z - self.node_z[e]) / L, 0.0, 1.0)
        x2, x3 = xi * xi, xi**3
        return 2 * e, np.stack([1 - 3 * x2 + 2 * x3, L * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, L * (x3 - x2)], axis=1)

    def load_vector(self, z: float) -> tuple[np.ndarray, np.ndarray]:
        """(DOF indices (4,), Hermite weights (4,)) of a unit point load / displacement read-out at height z [m]."""
        e = int(np.clip(np.searchsorted(self.node_z, z, side="right") - 1, 0, self.node_z.size - 2))
        L = self.node_z[e + 1] - self.node_z[e]
        xi = min(max((z - self.node_z[e]) / L, 0.0), 1.0)
        return np.arange(2 * e, 2 * e + 4), _hermite(xi, L)


def _mesh(H: float, l_span: float, elements_per_span: int, extra: tuple[float, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """Node heights (ascending) and bracket heights (top first) [m]: every bracket and rail end is a node, each
    span (and the bottom overhang, proportionally) cut into ``elements_per_span`` equal elements."""
    n_b = int(math.floor(H / l_span + 1e-9)) + 1
    bracket_z = H - l_span * np.arange(n_b)
    keys = np.unique(np.concatenate([[0.0, H], bracket_z, np.asarray(extra, dtype=float)]))
    keys = keys[(keys >= 0.0) & (keys <= H)]
    nodes = [keys[0]]
    for a, b in zip(keys[:-1], keys[1:]):
        n = max(1, int(math.ceil(elements_per_span * (b - a) / l_span - 1e-9)))
        nodes.extend(np.linspace(a, b, n + 1)[1:])
    return np.array(nodes), bracket_z


def build_rail(values: Mapping[str, float], elements_per_span: int = 4, damping: str = "modal",
               rayleigh_hz: tuple[float, float] = (26.0, 144.0)) -> RailFE:
    """Assemble one rail of MODEL.md §6 from the parameter ``values`` (MODEL.md names, SI).

    ``damping``: "modal" (every mode of the discrete beam at zeta_rail, as the spec says), "rayleigh"
    (alpha M + beta K with zeta_rail at the two frequencies ``rayleigh_hz`` [Hz]) or "none".
    Returns a :class:`RailFE`.
    """
    H, l_span, k_b = float(values["H"]), float(values["l_span"]), float(values["k_b"])
    EI, rho_A = float(values["E_rail"]) * float(values["I_rail"]), float(values["rho_rail"])
    if elements_per_span < 1:
        raise ValueError(f"elements_per_span = {elements_per_span} must be >= 1")
    node_z, bracket_z = _mesh(H, l_span, elements_per_span)
    n_dof = 2 * node_z.size
    rows, cols, kv, mv = [], [], [], []
    for e, L in enumerate(np.diff(node_z)):
        k = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                  [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
        m = rho_A * L / 420 * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                        [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
        idx = np.arange(2 * e, 2 * e + 4)
        rows.append(np.repeat(idx, 4))
        cols.append(np.tile(idx, 4))
        kv.append(k.ravel())
        mv.append(m.ravel())
    bracket_dofs = np.array([2 * int(np.argmin(np.abs(node_z - z))) for z in bracket_z])
    rows.append(bracket_dofs)
    cols.append(bracket_dofs)
    kv.append(np.full(bracket_dofs.size, k_b))
    mv.append(np.zeros(bracket_dofs.size))
    r, c = np.concatenate(rows), np.concatenate(cols)
    K = sp.coo_matrix((np.concatenate(kv), (r, c)), shape=(n_dof, n_dof)).tocsr()
    M = sp.coo_matrix((np.concatenate(mv), (r, c)), shape=(n_dof, n_dof)).tocsr()
    w2, vecs = scipy.linalg.eigh(K.toarray(), M.toarray())
    omega = np.sqrt(np.clip(w2, 0.0, None))
    zeta = float(values["zeta_rail"])
    if damping == "modal":
        Mv = M @ vecs
        C = (Mv * (2.0 * zeta * omega)) @ Mv.T
        C = 0.5 * (C + C.T)
    elif damping == "rayleigh":
        w_a, w_b = (2 * math.pi * f for f in rayleigh_hz)
        alpha, beta = 2 * zeta * w_a * w_b / (w_a + w_b), 2 * zeta / (w_a + w_b)
        C = (alpha * M + beta * K).tocsr()
    elif damping == "none":
        C = sp.csr_matrix((n_dof, n_dof))
    else:
        raise ValueError(f"damping = {damping!r} must be 'modal', 'rayleigh' or 'none'")
    return RailFE(node_z=node_z, K=K, M=M, C=C, bracket_z=bracket_z, bracket_dofs=bracket_dofs, k_b=k_b, omega=omega)


# ---------------------------------------------------------------------------------------------------------------
# the shoes


def force_law(delta, values: Mapping[str, float]) -> np.ndarray:
    """MODEL.md §4 compressive force F(Delta) [N] for approach Delta [m] (vectorised)."""
    k_e = values["k_sr"] * values["k_rr"] / (values["k_sr"] + values["k_rr"])
    delta0 = values["f0"] / k_e
    d = np.asarray(delta, dtype=float)
    plate = np.where(d > values["d0"], values["k_cr"] * (d - values["d0"]), 0.0)
    return np.where(d > -delta0, values["f0"] + k_e * d, 0.0) + plate


@njit(cache=True)
def _solve_pair(x1, x2, s11, s12, s21, s22, o1, o2, c_rate, f0, k_e, k_cr, delta0, d0, p1, p2):
    """Compiled core of :func:`solve_shoes` (scalars in and out): (Delta1, Delta2, F_tot1, F_tot2, b1, b2, ok)."""
    lower = (-np.inf, -delta0, d0)
    upper = (-delta0, d0, np.inf)
    best_bad, best_violation, best_distance = True, np.inf, 99
    r_d1 = r_d2 = r_t1 = r_t2 = 0.0
    r_b1 = r_b2 = 1
    for b1 in range(3):
        for b2 in range(3):
            # the branch's total force c + k Delta per shoe (lifted: 0; roller: law + dashpot; plate: + k_cr)
            k1 = 0.0 if b1 == 0 else k_e + c_rate + (k_cr if b1 == 2 else 0.0)
            c1 = 0.0 if b1 == 0 else f0 + o1 - (k_cr * d0 if b1 == 2 else 0.0)
            k2 = 0.0 if b2 == 0 else k_e + c_rate + (k_cr if b2 == 2 else 0.0)
            c2 = 0.0 if b2 == 0 else f0 + o2 - (k_cr * d0 if b2 == 2 else 0.0)
            # (I + S diag(k)) Delta = target - S c
            a11, a12, a21, a22 = 1.0 + s11 * k1, s12 * k2, s21 * k1, 1.0 + s22 * k2
            r1, r2 = x1 - s11 * c1 - s12 * c2, x2 - s21 * c1 - s22 * c2
            det = a11 * a22 - a12 * a21
            d1, d2 = (r1 * a22 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det
            violation = (max(lower[b1] - d1, 0.0) + max(d1 - upper[b1], 0.0)
                         + max(lower[b2] - d2, 0.0) + max(d2 - upper[b2], 0.0))
            bad = violation > 1e-12 * (1e-3 + abs(d1) + abs(d2))
            distance = abs(b1 - p1) + abs(b2 - p2)
            better = (not bad and best_bad) or (bad == best_bad and (
                violation < best_violation or (violation == best_violation and distance < best_distance)))
            if better:
                best_bad, best_violation, best_distance = bad, violation, distance
                r_d1, r_d2, r_t1, r_t2, r_b1, r_b2 = d1, d2, c1 + k1 * d1, c2 + k2 * d2, b1, b2
    return r_d1, r_d2, r_t1, r_t2, r_b1, r_b2, not best_bad


def solve_shoes(target: np.ndarray, S: np.ndarray, dashpot_offset: np.ndarray, c_rate: float, f0: float,
                k_e: float, k_cr: float, delta0: float, d0: float, previous: tuple[int, int] = (1, 1)
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int], bool]:
    """Solve Delta + S F_tot(Delta) = target for the two shoes on one rail, exactly.

    ``target`` (2,) [m] is the approach the rail would give without the shoes' own forces of this step, ``S``
    (2, 2) [m/N] the dynamic flexibility between the shoes. While a roller touches (Delta > -delta0) its total
    force is the law plus the dashpot, F_tot = F(Delta) + c_sr dDelta/dt, and with Newmark's rate
    dDelta/dt = (2/dt) Delta + r this is F(Delta) + ``c_rate`` Delta + ``dashpot_offset`` with
    c_rate = 2 c_sr / dt [N/m] and dashpot_offset = c_sr r [N]. Each shoe's branch is 0 = lifted off,
    1 = roller, 2 = retainer plate on the rail; each of the 9 branch pairs is a 2 x 2 linear system, and a pair
    whose solution lies in its own branches solves the problem. F alone is monotone, but the dashpot makes
    F_tot jump at lift-off, so there may be none or two: of two, the pair nearest ``previous`` is kept; of none,
    the one with the smallest branch violation (``ok`` False).

    Returns (Delta [m] (2,), law force F [N] (2,), total force F_tot [N] (2,), branches, ok).
    """
    d1, d2, t1, t2, b1, b2, ok = _solve_pair(float(target[0]), float(target[1]), float(S[0, 0]), float(S[0, 1]),
                                             float(S[1, 0]), float(S[1, 1]), float(dashpot_offset[0]),
                                             float(dashpot_offset[1]), c_rate, f0, k_e, k_cr, delta0, d0,
                                             int(previous[0]), int(previous[1]))
    delta = np.array([d1, d2])
    law = np.where(delta > -delta0, f0 + k_e * delta, 0.0) + np.where(delta > d0, k_cr * (delta - d0), 0.0)
    return delta, law, np.array([t1, t2]), (int(b1), int(b2)), bool(ok)


# ---------------------------------------------------------------------------------------------------------------
# Newmark average acceleration


def _single_thread():
    """One BLAS thread while stepping: the products are small, and on a shared machine threads only contend."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


class Newmark:
    """Implicit Newmark, average acceleration (gamma = 1/2, beta = 1/4), fixed step ``dt`` [s], for
    M u'' + C u' + K u = f on ``n_col`` independent load cases at once (the left and right rail share K, M, C).

    The effective stiffness K_eff = K + (2/dt) C + (4/dt^2) M is inverted once (dense: the modal damping matrix
    is dense anyway, and the shoes need columns of K_eff^-1 at moving points). :meth:`predict` returns u*, the
    displacement at the end of the step under the external forces ``f`` alone; a caller that adds point forces
    F at the end of the step adds K_eff^-1 g F to it (:meth:`influence`) and then calls :meth:`commit`.
    """

    def __init__(self, K, M, C, dt: float, u0: np.ndarray, v0: np.ndarray | None = None,
                 a0: np.ndarray | None = None) -> None:
        if not dt > 0:
            raise ValueError(f"dt = {dt} must be > 0 s")
        self.dt = float(dt)
        self.M = sp.csr_matrix(M)
        self.C = C if isinstance(C, np.ndarray) else sp.csr_matrix(C)
        Kd = K.toarray() if sp.issparse(K) else np.asarray(K)
        Cd = self.C if isinstance(self.C, np.ndarray) else self.C.toarray()
        K_eff = Kd + (2.0 / dt) * Cd + (4.0 / dt**2) * self.M.toarray()
        inv = scipy.linalg.inv(0.5 * (K_eff + K_eff.T))
        self.K_eff_inv = 0.5 * (inv + inv.T)
        self.u = np.array(u0, dtype=float, copy=True)
        self.v = np.zeros_like(self.u) if v0 is None else np.array(v0, dtype=float)
        self.a = np.zeros_like(self.u) if a0 is None else np.array(a0, dtype=float)

    def predict(self, f: np.ndarray) -> np.ndarray:
        """u* [m ...]: K_eff^-1 (f + M (4/dt^2 u + 4/dt v + a) + C (2/dt u + v)) for the external forces f."""
        dt = self.dt
        rhs = f + self.M @ ((4.0 / dt**2) * self.u + (4.0 / dt) * self.v + self.a)
        q = (2.0 / dt) * self.u + self.v
        if self.u.ndim == 1:
            return self.K_eff_inv @ (rhs + self.C @ q)
        # column by column: BLAS is much faster on matrix-vector products than on an n x 2 right-hand side
        out = np.empty_like(rhs)
        for j in range(rhs.shape[1]):
            out[:, j] = self.K_eff_inv @ (rhs[:, j] + self.C @ q[:, j])
        return out

    def influence(self, dofs: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """K_eff^-1 g [m/N ...] for the point-load vector g with ``weights`` on ``dofs``."""
        return self.K_eff_inv[:, dofs] @ weights

    def commit(self, u_new: np.ndarray) -> None:
        """Accept u_new as the end-of-step displacement: v and a by the Newmark relations."""
        dt = self.dt
        a_new = (4.0 / dt**2) * (u_new - self.u) - (4.0 / dt) * self.v - self.a
        self.v = self.v + 0.5 * dt * (self.a + a_new)
        self.a = a_new
        self.u = u_new


# ---------------------------------------------------------------------------------------------------------------
# the classic benchmark: a constant force crossing a simply supported span


def moving_load_series(x, t: np.ndarray, L: float, EI: float, rho_A: float, P: float, speed: float,
                       n_terms: int = 200) -> np.ndarray:
    """Deflection w(x, t) [m] of an undamped simply supported span L [m] (EI [N m2], rho_A [kg/m]) under a
    constant force P [N] entering at t = 0 with ``speed`` [m/s], while the force is on the span (the classic
    series solution, e.g. Fryba, Vibration of solids and structures under moving loads, 1972, §1.3):

        w = 2 P / (rho_A L) sum_n sin(n pi x / L) / (omega_n^2 - Omega_n^2) (sin Omega_n t - Omega_n/omega_n sin omega_n t)

    with omega_n = (n pi / L)^2 sqrt(EI / rho_A), Omega_n = n pi speed / L. Positive in the direction of P.
    ``x`` [m] may be a number or an array like ``t`` (e.g. the load's own position speed t).
    """
    t = np.asarray(t, dtype=float)
    x = np.broadcast_to(np.asarray(x, dtype=float), t.shape)
    w = np.zeros_like(t)
    for n in range(1, n_terms + 1):
        omega = (n * math.pi / L) ** 2 * math.sqrt(EI / rho_A)
        Omega = n * math.pi * speed / L
        w += np.sin(n * math.pi * x / L) / (omega**2 - Omega**2) * (np.sin(Omega * t) - Omega / omega * np.sin(omega * t))
    return 2.0 * P / (rho_A * L) * w


def simply_supported_span(L: float, EI: float, rho_A: float, n_elements: int) -> RailFE:
    """A simply supported span [0, L] of Hermite elements (the end deflections removed by stiff supports,
    1e9 x the span's midspan stiffness), undamped."""
    node_z = np.linspace(0.0, L, n_elements + 1)
    values = {"H": L, "l_span": L / n_elements, "E_rail": EI, "I_rail": 1.0, "rho_rail": rho_A,
              "k_b": 1e9 * 48.0 * EI / L**3, "zeta_rail": 0.0}
    rail = build_rail(values, elements_per_span=1, damping="none")
    keep = np.isin(rail.bracket_dofs, [0, 2 * (node_z.size - 1)])
    # only the two end supports: rebuild K without the inner "brackets"
    K = rail.K.tolil()
    for d in rail.bracket_dofs[~keep]:
        K[d, d] -= values["k_b"]
    return RailFE(node_z=rail.node_z, K=K.tocsr(), M=rail.M, C=rail.C, bracket_z=rail.bracket_z[keep],
                  bracket_dofs=rail.bracket_dofs[keep], k_b=values["k_b"], omega=rail.omega)


def run_moving_load(L: float = 2.5, EI: float = 2.1e5, rho_A: float = 13.54, P: float = 1000.0,
                    speed: float = 5.0, n_elements: int = 16, dt: float | None = None) -> dict[str, np.ndarray]:
    """The benchmark through this module's own machinery: a constant force P [N] moving at ``speed`` [m/s]
    over a simply supported span, applied through the Hermite shape functions at its position (as the shoes
    are) and integrated by :class:`Newmark`. Defaults: one span of the Table 1 rail at 5 m/s.

    Returns {"time" [s], "fe" and "series": midspan deflection [m], "fe_under", "series_under": deflection
    under the load [m]} while the load is on the span.
    """
    span = simply_supported_span(L, EI, rho_A, n_elements)
    T = L / speed
    if dt is None:
        dt = T / 2000
    n = int(round(T / dt))
    dt = T / n
    mid_dofs, mid_w = span.load_vector(0.5 * L)
    t = dt * np.arange(n + 1)
    fe, under = np.zeros(n + 1), np.zeros(n + 1)
    with _single_thread():
        nm = Newmark(span.K, span.M, span.C, dt, np.zeros(span.n_dof))
        for i in range(1, n + 1):
            dofs, w = span.load_vector(speed * t[i])
            f = np.zeros(span.n_dof)
            f[dofs] += P * w
            u = nm.predict(f)
            nm.commit(u)
            fe[i] = mid_w @ u[mid_dofs]
            under[i] = w @ u[dofs]
    series = moving_load_series(0.5 * L, t, L, EI, rho_A, P, speed)
    series_under = moving_load_series(speed * t, t, L, EI, rho_A, P, speed)
    return {"time": t, "fe": fe, "series": series, "fe_under": under, "series_under": series_under}


# ---------------------------------------------------------------------------------------------------------------
# the rails driven by a recorded run

MOTION_COLUMNS = ("time", "car.y", "car.theta", "drive.l", "drive.v", "building.y_roof")
"""The recorded columns that drive :func:`run_rail` (SI units)."""


def recorded_motion(columns: Mapping[str, np.ndarray]):
    """Interpolants of a recorded run: returns a function of times t [s] (array) -> (l [m], y_c [m],
    dy_c/dt [m/s], theta [rad], dtheta/dt [rad/s], Y_roof [m]), each an array like t.

    l(t) is the cubic Hermite interpolant of the recorded l and v = dl/dt; y_c, theta and Y are cubic splines
    through the records (the output interval must be short enough to resolve the car's motion: the records of
    a run with ``output_interval`` = its step are exact at the samples).
    """
    from scipy.interpolate import CubicHermiteSpline, CubicSpline

    missing = [c for c in MOTION_COLUMNS if c not in columns]
    if missing:
        raise ValueError(f"the recorded run lacks the column(s) {missing}; needs {MOTION_COLUMNS}")
    t = np.asarray(columns["time"], dtype=float)
    l_fn = CubicHermiteSpline(t, columns["drive.l"], columns["drive.v"])
    y_fn = CubicSpline(t, columns["car.y"])
    th_fn = CubicSpline(t, columns["car.theta"])
    Y_fn = CubicSpline(t, columns["building.y_roof"])
    dy_fn, dth_fn = y_fn.derivative(), th_fn.derivative()

    def motion(tt):
        return l_fn(tt), y_fn(tt), dy_fn(tt), th_fn(tt), dth_fn(tt), Y_fn(tt)

    return motion


@njit(cache=True)
def _march(Kinv, C, m_ptr, m_idx, m_val, u0, f_unit, Y, e_up, w_up, e_low, w_low, y_all, ydot_all, dt, sub, c_sr,
           f0, k_e, k_cr, delta0, d0, rec):
    """The Newmark steps of :func:`run_rail` (both rails, columns 0 = left, 1 = right), compiled.

    Fills rec[i, shoe, (F, J_F, J_P, gap)] at every ``sub``-th step; returns the number of shoe solves that found
    no consistent branch pair.
    """
    n = u0.shape[0]
    u = u0.copy()
    v = np.zeros((n, 2))
    a = np.zeros((n, 2))
    u_new = np.zeros((n, 2))
    rhs = np.zeros(n)
    q = np.zeros(n)
    c_rate = 2.0 * c_sr / dt
    a0, a1, a2 = 4.0 / dt**2, 4.0 / dt, 2.0 / dt
    F_prev = rec[0, :, 0].copy()
    P_prev = np.zeros(4)
    J = np.zeros(4)
    JP = np.zeros(4)
    F_now = np.zeros(4)
    P_now = np.zeros(4)
    gap = np.zeros(4)
    prev = np.ones((2, 2), dtype=np.int64)
    unresolved = 0
    n_out = rec.shape[0] - 1
    step = 0
    for i in range(1, n_out + 1):
        for _ in range(sub):
            step += 1
            eu, el = e_up[step], e_low[step]
            wu, wl = w_up[step], w_low[step]
            # influence of a unit shoe load at the end of the step: K_eff^-1 g (MODEL.md §4 through Hermite weights)
            # K_eff^-1 is symmetric: combine its rows
            infl_u = wu[0] * Kinv[eu] + wu[1] * Kinv[eu + 1] + wu[2] * Kinv[eu + 2] + wu[3] * Kinv[eu + 3]
            infl_l = wl[0] * Kinv[el] + wl[1] * Kinv[el + 1] + wl[2] * Kinv[el + 2] + wl[3] * Kinv[el + 3]
            s11 = wu @ infl_u[eu:eu + 4]
            s12 = wu @ infl_l[eu:eu + 4]
            s21 = wl @ infl_u[el:el + 4]
            s22 = wl @ infl_l[el:el + 4]
            for col in range(2):
                sgn = 1.0 if col == 0 else -1.0  # left rail: Delta = g u - y, load -F g; right rail mirrored
                # u* = K_eff^-1 (f + M (a0 u + a1 v + a) + C (a2 u + v))
                for r in range(n):
                    q[r] = a2 * u[r, col] + v[r, col]
                    rhs[r] = f_unit[r] * Y[step]
                    p_r = 0.0
                    for k in range(m_ptr[r], m_ptr[r + 1]):
                        c = m_idx[k]
                        p_r += m_val[k] * (a0 * u[c, col] + a1 * v[c, col] + a[c, col])
                    rhs[r] += p_r
                rhs += C @ q
                u_star = Kinv @ rhs
                gu = wu @ u_star[eu:eu + 4]
                gl = wl @ u_star[el:el + 4]
                bu = wu @ q[eu:eu + 4]  # g (2/dt u + v): the rate's part known before the step
                bl = wl @ q[el:el + 4]
                x1, x2 = sgn * (gu - y_all[step, 0]), sgn * (gl - y_all[step, 1])
                r1 = sgn * (a2 * y_all[step, 0] - bu - ydot_all[step, 0])  # dDelta/dt = (2/dt) Delta + r
                r2 = sgn * (a2 * y_all[step, 1] - bl - ydot_all[step, 1])
                d1, d2, t1, t2, b1, b2, ok = _solve_pair(x1, x2, s11, s12, s21, s22, c_sr * r1, c_sr * r2, c_rate,
                                                         f0, k_e, k_cr, delta0, d0, prev[col, 0], prev[col, 1])
                prev[col, 0], prev[col, 1] = b1, b2
                if not ok:
                    unresolved += 1
                for r in range(n):
                    u_new[r, col] = u_star[r] - sgn * (t1 * infl_u[r] + t2 * infl_l[r])
                for k, d in ((col, d1), (col + 2, d2)):
                    F_now[k] = (f0 + k_e * d if d > -delta0 else 0.0) + (k_cr * (d - d0) if d > d0 else 0.0)
                    P_now[k] = k_cr * (d - d0) if d > d0 else 0.0
                    gap[k] = d0 - d
            # Newmark: a and v from the new displacement
            for r in range(n):
                for col in range(2):
                    a_new = a0 * (u_new[r, col] - u[r, col]) - a1 * v[r, col] - a[r, col]
                    v[r, col] += 0.5 * dt * (a[r, col] + a_new)
                    a[r, col] = a_new
                    u[r, col] = u_new[r, col]
            for k in range(4):
                J[k] += 0.5 * dt * (F_prev[k] + F_now[k])
                JP[k] += 0.5 * dt * (P_prev[k] + P_now[k])
                F_prev[k], P_prev[k] = F_now[k], P_now[k]
        for k in range(4):
            rec[i, k, 0], rec[i, k, 1], rec[i, k, 2], rec[i, k, 3] = F_now[k], J[k], JP[k], gap[k]
    return unresolved


def run_rail(columns: Mapping[str, np.ndarray], values: Mapping[str, float], dt: float = 1.25e-4,
             elements_per_span: int = 4, damping: str = "modal", t_end: float | None = None,
             rail: RailFE | None = None) -> dict[str, np.ndarray]:
    """Both rails of MODEL.md §6 in direct FE, loaded by the four shoes of a recorded run, by implicit Newmark.

    ``columns``: the recorded run (:data:`MOTION_COLUMNS` at least, uniform output times); ``values``: the
    parameters (:data:`RAIL_PARAMETERS`, SI). The car's y_c, theta and the rope length l are prescribed from the
    records; the shoes' heights z_1 = H - l, z_2 = z_1 - h_T - h_B; the brackets' ground ends move psi(z_j) Y.
    ``dt`` [s] is rounded down to divide the output interval. The run starts at rest in static equilibrium
    under the preloads (rollers in their linear range), as the library's does.

    Returns {"time" [s] (the output times), "shoe.F_XX" law force [N], "shoe.J_XX", "plate.J_XX" cumulative
    impulses of the law and plate forces [N s] (trapezoid per step), "plate.gap_XX" [m], for XX in UL UR LL LR;
    "wall" [s], "dt" [s], "unresolved" (steps whose shoe solve had no consistent branch pair)}.
    """
    missing = [k for k in RAIL_PARAMETERS if k not in values]
    if missing:
        raise ValueError(f"values lack the parameter(s) {missing}")
    t_rec = np.asarray(columns["time"], dtype=float)
    out_dt = float(np.median(np.diff(t_rec)))
    if not np.allclose(np.diff(t_rec), out_dt, rtol=1e-6, atol=1e-12):
        raise ValueError("the recorded run's output times must be uniform")
    if not 0 < dt <= out_dt:
        raise ValueError(f"dt = {dt} s must lie in (0, {out_dt:g}] s (the output interval)")
    sub = int(math.ceil(out_dt / dt - 1e-9))
    dt = out_dt / sub
    t_end = float(t_rec[-1] if t_end is None else t_end)
    n_out = int(round((t_end - t_rec[0]) / out_dt))
    start = _time.perf_counter()
    H, h_T, h_B = float(values["H"]), float(values["h_T"]), float(values["h_B"])
    f0, d0, k_cr, c_sr = (float(values[k]) for k in ("f0", "d0", "k_cr", "c_sr"))
    k_e = float(values["k_sr"]) * float(values["k_rr"]) / (float(values["k_sr"]) + float(values["k_rr"]))
    delta0 = f0 / k_e
    rail = rail or build_rail(values, elements_per_span, damping)
    n = rail.n_dof
    psi_b = _psi(rail.bracket_z, H) * rail.k_b
    motion = recorded_motion(columns)
    # the prescribed motion on the whole step grid at once: shoe heights, shoe lateral positions and rates
    t_steps = t_rec[0] + dt * np.arange(n_out * sub + 1)
    l, y_c, dy_c, theta, dtheta, Y = motion(t_steps)
    z_up = H - l
    z_all = np.stack([z_up, z_up - h_T - h_B], axis=1)
    y_all = np.stack([y_c + h_T * theta, y_c - h_B * theta], axis=1)
    ydot_all = np.stack([dy_c + h_T * dtheta, dy_c - h_B * dtheta], axis=1)
    e_up, w_up = rail.load_vectors(z_all[:, 0])
    e_low, w_low = rail.load_vectors(z_all[:, 1])

    # static equilibrium at t0 (MODEL.md §9): (K + k_e G^T G) u = -/+ (f0 -/+ k_e y) G^T 1 + bracket forces
    K0 = rail.K.toarray()
    u0 = np.zeros((n, 2))
    for col, sgn in ((0, -1.0), (1, 1.0)):  # left rail: Delta = g u - y; right rail: Delta = y - g u
        A = K0.copy()
        f = np.zeros(n)
        f[rail.bracket_dofs] += psi_b * Y[0]
        for e0, w, yk in ((e_up[0], w_up[0], y_all[0, 0]), (e_low[0], w_low[0], y_all[0, 1])):
            dofs = np.arange(e0, e0 + 4)
            A[np.ix_(dofs, dofs)] += k_e * np.outer(w, w)
            f[dofs] += sgn * (f0 + sgn * k_e * yk) * w
        u0[:, col] = np.linalg.solve(A, f)
    d_start = np.array([w_up[0] @ u0[e_up[0]:e_up[0] + 4, 0] - y_all[0, 0],
                        y_all[0, 0] - w_up[0] @ u0[e_up[0]:e_up[0] + 4, 1],
                        w_low[0] @ u0[e_low[0]:e_low[0] + 4, 0] - y_all[0, 1],
                        y_all[0, 1] - w_low[0] @ u0[e_low[0]:e_low[0] + 4, 1]])
    F_prev = force_law(d_start, values)
    f_unit = np.zeros((n, 2))
    f_unit[rail.bracket_dofs, :] = psi_b[:, None]
    with _single_thread():
        nm = Newmark(rail.K, rail.M, rail.C, dt, u0)
        C = nm.C if isinstance(nm.C, np.ndarray) else nm.C.toarray()
        M = nm.M
        rec = np.zeros((n_out + 1, 4, 4))  # per output: F, J, JP, gap of the four shoes
        rec[0, :, 0] = F_prev
        rec[0, :, 3] = d0 - d_start
        unresolved = _march(np.ascontiguousarray(nm.K_eff_inv), np.ascontiguousarray(C), M.indptr, M.indices,
                            M.data, np.ascontiguousarray(u0), f_unit[:, 0].copy(), Y, e_up, w_up, e_low, w_low,
                            y_all, ydot_all, dt, sub, c_sr, f0, k_e, k_cr, delta0, d0, rec)
    out = {f"{q}_{s_}": rec[:, k, i].copy() for i, q in enumerate(("shoe.F", "shoe.J", "plate.J", "plate.gap"))
           for k, s_ in enumerate(("UL", "UR", "LL", "LR"))}
    out["time"] = t_rec[0] + out_dt * np.arange(n_out + 1)
    out["wall"] = np.array(_time.perf_counter() - start)
    out["dt"] = np.array(dt)
    out["unresolved"] = np.array(unresolved)
    return out
