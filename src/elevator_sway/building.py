"""Building sway: the fundamental cantilever mode and roof-motion signals (MODEL.md §7).

The building is an excitation only (it is not loaded back by the elevator).
Its roof displacement Y(t) moves the sheave by psi(H) Y and bracket j of both
rails by psi(z_j) Y.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import elementary

__all__ = ["mode_shape", "SineSway", "TabulatedSway", "ModalSway", "SwayError", "CUBIC_PARTICIPATION",
           "oscillator_propagator", "mode_shape_at", "modal_forcing", "modal_propagate", "modal_acceleration",
           "DEFAULT_MODAL_MASS", "MAX_GROUND_ACCELERATION", "check_ground_acceleration", "sine_phase_refusal"]

MAX_GROUND_ACCELERATION = 100.0
"""Largest |ground acceleration| a record may hold [m/s2] (about 10 g; the strongest records reach 3-4 g): beyond
it the record is refused as one in other units (cm/s2, mm/s2, or g taken as m/s2 the wrong way round). The
BuildingSway FMU refuses such a ground.a too."""

DEFAULT_MODAL_MASS = 2.0e7
"""Default generalised mass of the fundamental mode with the roof-normalised shape [kg] (a 57-storey tower of
about 1e8 kg has roughly a quarter of its mass in the mode's generalised mass)."""

CUBIC_PARTICIPATION = 0.375 / 0.2357142857142857
"""Participation factor of the cubic cantilever shape psi = 1.5 s^2 - 0.5 s^3 with uniform mass:
integral(psi) / integral(psi^2) over s = z / H in [0, 1] = 0.375 / 0.23571 = 1.591 (dimensionless)."""


class SwayError(ValueError):
    """A sway signal that cannot be used (non-finite values, bad time base)."""


def check_ground_acceleration(t: np.ndarray, a: np.ndarray, source: str, units: str | None = None,
                              error: type[ValueError] = SwayError) -> None:
    """Refuse a ground acceleration record beyond :data:`MAX_GROUND_ACCELERATION` (10 g) as one in other units.

    Parameters
    ----------
    t : array of float
        Sample times [s].
    a : array of float
        Ground acceleration at ``t`` [m/s2].
    source : str
        What the record is, for the message (a file name, or the parameter it was passed as).
    units : str, optional
        The units the values were read in before conversion and scaling to ``a`` (named in the message).
    error : type
        The exception to raise (default :class:`SwayError`).

    Returns
    -------
    None
        Raises ``error`` naming ``source``, the first sample over the limit (1-based) and its time.
    """
    big = np.flatnonzero(np.abs(a) > MAX_GROUND_ACCELERATION)
    if big.size:
        i = int(big[0])
        read = f" after the units ({units}) and scale" if units is not None else ""
        raise error(f"{source}: sample {i + 1} (t = {t[i]:g} s): acceleration {a[i]:.6g} m/s2{read} exceeds "
                    f"{MAX_GROUND_ACCELERATION:g} m/s2 (10 g): wrong units (cm/s2? g read as m/s2 or the other way "
                    "round?)")


def mode_shape(z, H: float):
    """The building's fundamental mode, a cubic cantilever shape.

    Parameters
    ----------
    z : float or array of float
        Height above the ground [m].
    H : float
        Building height [m].

    Returns
    -------
    array of float
        psi(z) = 1.5 (z/H)^2 - 0.5 (z/H)^3 [-] (psi(0) = 0, psi(H) = 1), of the shape of ``z``.
    """
    s = np.asarray(z, dtype=float) / H
    return 1.5 * s**2 - 0.5 * s**3


@njit(cache=True)
def mode_shape_at(z, H):
    """:func:`mode_shape` at one height z [m] for compiled code (the same expression; dimensionless)."""
    s = z / H
    return 1.5 * s**2 - 0.5 * s**3


def _checked_series(what: str, t, name: str, values) -> tuple[np.ndarray, np.ndarray]:
    """(t, values) as float arrays, or SwayError naming ``what`` and the sample: 1-D, same length >= 2, finite,
    t strictly increasing."""
    t, values = np.asarray(t, dtype=float), np.asarray(values, dtype=float)
    if t.ndim != 1 or t.size < 2 or t.shape != values.shape:
        raise SwayError(f"{what}: t and {name} must be 1-D arrays of the same length >= 2")
    for label, arr in (("t", t), (name, values)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise SwayError(f"{what}: {label}[{bad[0]}] = {arr[bad[0]]} is not finite")
    if np.any(np.diff(t) <= 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise SwayError(f"{what}: t must increase strictly (t[{i}] = {t[i]}, t[{i + 1}] = {t[i + 1]})")
    return t, values


def sine_phase_refusal(t: float, t_ref: float, w: float, period: float) -> str:
    """The message for a time t [s] at which the sine sway's phase w (t - t_ref) [rad] (w = 2 pi / period [rad/s],
    t_ref [s] where the phase is 0) lies beyond :data:`elementary.TRIG_MAX`: the phase, the limit, and the last time
    [s] the sine can reach at this period [s]. :class:`SineSway` and the BuildingSway FMUs refuse with it (the
    native wrapper, ``native.c``, writes the same text)."""
    return (f"the sine building's phase {w * (t - t_ref)!r} rad at t = {t!r} s exceeds elementary.TRIG_MAX = "
            f"{elementary.TRIG_MAX!r} rad: at T1 = {period!r} s it cannot run beyond t = "
            f"{t_ref + elementary.TRIG_MAX / w!r} s")


class SineSway:
    """The paper's roof sway Y(t) = A sin(2 pi (t - t_start) / T1) from t = t_start on (zero before).

    Parameters
    ----------
    amplitude : float
        Roof sway amplitude A [m], >= 0.
    period : float
        Sway period T1 [s], > 0.
    t_start : float, optional
        Time the sway starts [s] (default 0).
    """

    def __init__(self, amplitude: float, period: float, t_start: float = 0.0) -> None:
        if not (math.isfinite(amplitude) and amplitude >= 0):
            raise SwayError(f"A_roof = {amplitude!r} must be a finite number >= 0 [m]")
        if not (math.isfinite(period) and period > 0):
            raise SwayError(f"T1 = {period!r} must be a finite number > 0 [s]")
        self.amplitude, self.period, self.t_start = float(amplitude), float(period), float(t_start)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Roof motion at the given times.

        Parameters
        ----------
        t : float or array of float
            Times [s].

        Returns
        -------
        y : array of float
            Roof displacement Y(t) [m], of the shape of ``t``.
        v : array of float
            Roof velocity dY/dt [m/s].
        """
        t = np.asarray(t, dtype=float)
        w = 2 * math.pi / self.period
        tau = t - self.t_start
        on = tau >= 0
        phase = w * tau
        if np.any(on & ~(np.abs(phase) <= elementary.TRIG_MAX)):
            late = float(np.max(np.where(on, t, -np.inf)))
            raise SwayError("SineSway: " + sine_phase_refusal(late, self.t_start, w, self.period))
        # the library's own sine (elementary): the FMUs' building computes the same bits on every platform
        s, c = elementary.sincos_array(phase.ravel())
        return (np.where(on, self.amplitude * s.reshape(phase.shape), 0.0),
                np.where(on, self.amplitude * w * c.reshape(phase.shape), 0.0))

    def __repr__(self) -> str:
        return f"SineSway(amplitude={self.amplitude}, period={self.period}, t_start={self.t_start})"


class TabulatedSway:
    """Roof sway from a recorded time series (linear interpolation; held at the ends).

    Parameters
    ----------
    t : array of float
        Strictly increasing sample times [s].
    y : array of float
        Roof displacement at those times [m].
    v : array of float, optional
        Roof velocity [m/s]; if omitted, the derivative of the piecewise-linear
        displacement is used (the slope of each sample interval).
    """

    def __init__(self, t, y, v=None) -> None:
        t, y = _checked_series("sway time series", t, "y", y)
        if v is not None:
            v = np.asarray(v, dtype=float)
            if v.shape != t.shape:
                raise SwayError("sway time series: v must have the shape of t")
            bad = np.flatnonzero(~np.isfinite(v))
            if bad.size:
                raise SwayError(f"sway time series: v[{bad[0]}] = {v[bad[0]]} is not finite")
        self.t, self.y, self.v = t, y, v

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Roof motion at the given times, held at the ends of the record (velocity 0 outside).

        Parameters
        ----------
        t : float or array of float
            Times [s].

        Returns
        -------
        y : array of float
            Roof displacement Y(t) [m], of the shape of ``t``.
        v : array of float
            Roof velocity dY/dt [m/s].
        """
        t = np.asarray(t, dtype=float)
        y = np.interp(t, self.t, self.y)
        if self.v is not None:
            return y, np.interp(t, self.t, self.v)
        slope = np.diff(self.y) / np.diff(self.t)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, slope.size - 1)
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        return y, np.where(inside, slope[k], 0.0)


@njit(cache=True)
def oscillator_propagator(omega: float, zeta: float, h: float) -> tuple[float, float, float, float, float, float]:
    """Exact step over h [s] of q'' + 2 zeta w q' + w^2 q = f with f held (w = ``omega`` [rad/s], 0 <= zeta < 1):
    (q, q')(t + h) = Phi (q, q')(t) + Gamma f. Returns (Phi11, Phi12 [s], Phi21 [1/s], Phi22, Gamma1 [s2],
    Gamma2 [s]): the closed form of the matrix exponential of x' = A x + (0, 1) f, A = [[0, 1], [-w^2, -2 zeta w]],
    Gamma = A^-1 (Phi - I) (0, 1)."""
    w, z = omega, zeta
    wd = w * math.sqrt(1.0 - z * z)
    # elementary's exp, expm1, sin, cos (not libm's): the same bits in the library and in every FMU binary
    s, c = elementary.sincos(wd * h)
    k, e = z * w / wd, elementary.exp(-z * w * h)
    p11, p12 = e * (c + k * s), e * s / wd
    p21, p22 = -e * w * w / wd * s, e * (c - k * s)
    # Gamma = (int_0^h Phi_12, int_0^h Phi_22) = ((1 - Phi_11) / w^2, Phi_12); 1 - Phi_11 from exp - 1 and
    # cos - 1 (expm1, sin^2), not from Phi_11 itself: its first-order terms still cancel, so its relative error
    # grows as h shrinks (5e-13 at h = 1e-5 s, 1e-14 at 1e-3 s and above; checked against expm and mpmath)
    em1, cm1 = elementary.expm1(-z * w * h), -2.0 * elementary.sin(0.5 * wd * h) ** 2
    one_minus_p11 = -(cm1 + k * s + em1 * (1.0 + cm1 + k * s))
    return p11, p12, p21, p22, one_minus_p11 / (w * w), p12


@njit(cache=True)
def modal_forcing(ground_a, wind_force, participation, modal_mass):
    """The modal forcing f [m/s2] of q'' + 2 zeta w q' + w^2 q = f: -participation a_g + F_wind / modal_mass, from
    the ground acceleration a_g [m/s2] and the modal (roof-level) wind force F_wind [N] on the mode of generalised
    mass ``modal_mass`` [kg] (roof-normalised shape)."""
    return -participation * ground_a + wind_force / modal_mass


@njit(cache=True)
def modal_propagate(prop, q, q_dot, f):
    """One exact step of the modal oscillator: (q [m], q' [m/s]) after the step for which ``prop`` =
    (Phi11, Phi12, Phi21, Phi22, Gamma1, Gamma2) is :func:`oscillator_propagator`, with the forcing f [m/s2] held."""
    return (prop[0] * q + prop[1] * q_dot + prop[4] * f,
            prop[2] * q + prop[3] * q_dot + prop[5] * f)


@njit(cache=True)
def modal_acceleration(omega, zeta, q, q_dot, f):
    """Roof acceleration relative to the ground q'' = f - w^2 q - 2 zeta w q' [m/s2] (q, q', f: floats, or arrays of
    one shape, elementwise)."""
    return -omega * omega * q - 2 * zeta * omega * q_dot + f


@njit(cache=True)
def _modal_states(t, forcing, omega, zeta, states):
    """(q, q') at every sample t[i] from rest at t[0], the forcing held over each interval (propagator reused while
    the interval length stays the same)."""
    prop = np.zeros(6)
    h_prop = -1.0
    for i in range(t.size - 1):
        h = t[i + 1] - t[i]
        if h != h_prop:
            prop[0], prop[1], prop[2], prop[3], prop[4], prop[5] = oscillator_propagator(omega, zeta, h)
            h_prop = h
        states[i + 1, 0], states[i + 1, 1] = modal_propagate(prop, states[i, 0], states[i, 1], forcing[i])


@njit(cache=True)
def _modal_evaluate(t_grid, states, forcing, omega, zeta, times, out):
    """(q, q', q'') at ``times`` into out (n, 3): rest before t_grid[0]; inside an interval the exact step from its
    start; after the last sample the last forcing held."""
    prop = np.zeros(6)
    for j in range(times.size):
        tj = times[j]
        i = np.searchsorted(t_grid, tj, side="right") - 1
        if i < 0:
            out[j, 0], out[j, 1], out[j, 2] = 0.0, 0.0, 0.0
            continue
        q, v = states[i, 0], states[i, 1]
        if tj != t_grid[i]:
            prop[0], prop[1], prop[2], prop[3], prop[4], prop[5] = oscillator_propagator(omega, zeta, tj - t_grid[i])
            q, v = modal_propagate(prop, q, v, forcing[i])
        out[j, 0], out[j, 1] = q, v
        out[j, 2] = modal_acceleration(omega, zeta, q, v, forcing[i])


def _held(t_src, values, t_grid):
    """Zero-order hold of ``values`` (given at t_src) on t_grid: the last sample at or before each time, 0 before."""
    k = np.searchsorted(t_src, t_grid, side="right") - 1
    return np.where(k >= 0, values[np.clip(k, 0, None)], 0.0)


class ModalSway:
    """Roof sway of the building's fundamental mode driven by a ground acceleration record (an earthquake) and/or
    a roof-level wind force record.

    The roof displacement q relative to the ground obeys q'' + 2 zeta w q' + w^2 q = f,
    f = -participation a_g + F_wind / modal_mass (:func:`modal_forcing`), w = 2 pi / T1, from rest at the first
    sample; a_g and F_wind are held over each sample interval (as the BuildingSway FMU holds ground.a and wind.F
    over a communication step) and each interval is stepped exactly (:func:`oscillator_propagator`,
    :func:`modal_propagate`: the FMU's compiled step calls the same functions). With both records the forcing
    changes at the samples of either. ``evaluate(t)`` returns (q [m], q' [m/s]); before the first sample the roof
    is at rest, after the last one the last forcing is held.

    Parameters
    ----------
    t : array of float, optional
        Strictly increasing sample times of the ground record [s].
    ground_a : array of float, optional
        Ground acceleration at those times [m/s2].
    T1 : float
        Period of the fundamental mode [s].
    zeta : float
        Damping ratio of the mode [-], in [0, 1).
    participation : float
        Modal participation factor [-] (default: the cubic shape's, :data:`CUBIC_PARTICIPATION`).
    wind_t, wind_force : array of float, optional
        Sample times [s] and the modal (roof-level) wind force [N] of a wind record.
    modal_mass : float
        Generalised mass of the mode (roof-normalised shape) [kg], > 0: divides the wind force.
    """

    def __init__(self, t=None, ground_a=None, T1: float = 4.0, zeta: float = 0.02,
                 participation: float = CUBIC_PARTICIPATION, *, wind_t=None, wind_force=None,
                 modal_mass: float = DEFAULT_MODAL_MASS) -> None:
        if (t is None) != (ground_a is None) or (wind_t is None) != (wind_force is None):
            raise SwayError("give a record's times and values together (t with ground_a, wind_t with wind_force)")
        if t is None and wind_t is None:
            raise SwayError("a modal building needs a ground acceleration record, a wind force record, or both")
        if not (math.isfinite(T1) and T1 > 0):
            raise SwayError(f"T1 = {T1!r} must be a finite number > 0 [s]")
        if not (math.isfinite(zeta) and 0 <= zeta < 1):
            raise SwayError(f"zeta = {zeta!r} must lie in [0, 1)")
        if not (math.isfinite(participation) and participation >= 0):
            raise SwayError(f"participation = {participation!r} must be a finite number >= 0")
        if not (math.isfinite(modal_mass) and modal_mass > 0):
            raise SwayError(f"modal_mass = {modal_mass!r} must be a finite number > 0 [kg]")
        grids = []
        if t is not None:
            t, a = _checked_series("ground acceleration record", t, "ground_a", ground_a)
            check_ground_acceleration(t, a, "ground acceleration record ground_a")
            grids.append(t)
        if wind_t is not None:
            wind_t, wind_force = _checked_series("wind force record", wind_t, "wind_force", wind_force)
            grids.append(wind_t)
        grid = grids[0] if len(grids) == 1 else np.union1d(*grids)
        self.t = grid
        self.ground_a = _held(t, a, grid) if t is not None else np.zeros(grid.size)
        self.wind_force = _held(wind_t, wind_force, grid) if wind_t is not None else np.zeros(grid.size)
        self.omega, self.zeta, self.participation = 2 * math.pi / T1, float(zeta), float(participation)
        self.modal_mass = float(modal_mass)
        self.forcing = np.array([modal_forcing(ga, fw, self.participation, self.modal_mass)
                                 for ga, fw in zip(self.ground_a.tolist(), self.wind_force.tolist())])
        self.states = np.zeros((grid.size, 2))  # (q, q') at the samples
        _modal_states(grid, self.forcing, self.omega, self.zeta, self.states)

    @classmethod
    def from_parameters(cls, params, ground=None, wind=None) -> ModalSway:
        """The modal building of ``params`` (T1, zeta_building, participation, modal_mass) driven by ``ground``
        (an object with ``t`` [s] and ``a`` [m/s2], e.g. :class:`elevator_sway.ground_motion.GroundMotion`) and/or
        ``wind`` (``t`` [s] and ``F`` [N], e.g. :class:`elevator_sway.ground_motion.WindForce`)."""
        return cls(None if ground is None else ground.t, None if ground is None else ground.a, params.T1,
                   params.zeta_building, params.participation,
                   wind_t=None if wind is None else wind.t, wind_force=None if wind is None else wind.F,
                   modal_mass=params.modal_mass)

    def motion(self, t) -> np.ndarray:
        """The roof's motion relative to the ground.

        Parameters
        ----------
        t : float or array of float
            Times [s].

        Returns
        -------
        motion : array of float, shape (n, 3)
            Per time (flattened): roof displacement q [m], velocity q' [m/s] and acceleration q'' [m/s2].
        """
        times = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=float)).ravel())
        out = np.empty((times.size, 3))
        _modal_evaluate(self.t, self.states, self.forcing, self.omega, self.zeta, times, out)
        return out

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Roof motion relative to the ground, as a :class:`~elevator_sway.experiments.Scenario` reads a sway.

        Parameters
        ----------
        t : float or array of float
            Times [s].

        Returns
        -------
        q : array of float
            Roof displacement [m], of the shape of ``t``.
        v : array of float
            Roof velocity [m/s], of the shape of ``t``.
        """
        shape = np.shape(t)
        m = self.motion(t)
        return m[:, 0].reshape(shape), m[:, 1].reshape(shape)

    def acceleration(self, t, left: bool = False) -> np.ndarray:
        """Roof acceleration relative to the ground.

        Parameters
        ----------
        t : float or array of float
            Times [s].
        left : bool
            At a sample time the acceleration jumps with the forcing. ``True`` gives the value just before the
            sample (the forcing of the interval that ends there), which the BuildingSway FMU reports as a_roof at
            the end of a communication step; ``False`` the value just after.

        Returns
        -------
        a : array of float
            Roof acceleration q'' [m/s2], of the shape of ``t``.
        """
        m = self.motion(t)
        if not left:
            return m[:, 2].reshape(np.shape(t))
        k = np.searchsorted(self.t, np.atleast_1d(np.asarray(t, dtype=float)).ravel(), side="left") - 1
        f = np.where(k >= 0, self.forcing[np.clip(k, 0, None)], 0.0)
        a = modal_acceleration(self.omega, self.zeta, np.ascontiguousarray(m[:, 0]), np.ascontiguousarray(m[:, 1]),
                               np.ascontiguousarray(f, dtype=float))  # (elementwise: one compiled call)
        return a.reshape(np.shape(t))

    def __repr__(self) -> str:
        return (f"ModalSway({self.t.size} samples, T1={2 * math.pi / self.omega:g}, zeta={self.zeta}, "
                f"participation={self.participation:g}, modal_mass={self.modal_mass:g})")
