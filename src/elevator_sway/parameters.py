"""Model parameters: one typed, validated object with SI units (MODEL.md §2).

Every field carries its unit, a description and its allowed range in the
dataclass metadata; :class:`Parameters` checks every value on construction and
raises :class:`ParameterError` naming the parameter, the value and the range.
The defaults are Table 1 of Wang et al. (2025) plus the **[choice]** items of
docs/model.md (rope damping, rail modal damping, sheave at the roof) and the
numerical settings shown converged by ``tests/test_convergence.py``.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from typing import Any

from .building import CUBIC_PARTICIPATION, DEFAULT_MODAL_MASS

__all__ = ["Parameters", "ParameterError", "parameter_table"]


class ParameterError(ValueError):
    """A parameter value outside its allowed range (names the parameter)."""


def _p(default: Any, unit: str, description: str, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, hi_open: bool = False, choices: tuple | None = None) -> Any:
    return field(default=default, metadata={"unit": unit, "description": description, "min": lo, "max": hi,
                                            "min_open": lo_open, "max_open": hi_open, "choices": choices})


@dataclass(frozen=True)
class Parameters:
    """All physical and numerical parameters of the coupled model (SI units).

    Build with keyword arguments (``Parameters(m_car=3500.0)``), change with
    :meth:`replace`, list with :func:`parameter_table`. Construction validates
    every field; a bad value raises :class:`ParameterError` whose message names
    the field, the value and the allowed range.
    """

    # --- traction rope (MODEL.md §2, §3) ---
    rho_rope: float = _p(1.005, "kg/m", "linear density of one rope", 0.01, 100.0)
    n_ropes: int = _p(4, "1", "number of ropes lumped into one equivalent rope", 1, 20)
    E_rope: float = _p(8e10, "Pa", "rope Young's modulus (static stretch only; enters nothing lateral)", 1e8, 1e13)
    A_rope: float = _p(1e-4, "m2", "cross-section area of one rope", 1e-8, 1.0)
    c_rope: float = _p(0.13, "N.s/m2", "rope viscous damping per metre [choice: ~1 % critical at 0.27 Hz]", 0.0, 1e4)
    # --- car (MODEL.md §5) ---
    m_car: float = _p(3000.0, "kg", "car mass", 0.0, 1e5, lo_open=True)
    J_car: float = _p(4240.0, "kg.m2", "car moment of inertia about its centre", 0.0, 1e6, lo_open=True)
    h_T: float = _p(1.8, "m", "upper guide shoes (and rope hitch) above the car centre", 0.0, 10.0, lo_open=True)
    h_B: float = _p(1.8, "m", "lower guide shoes below the car centre", 0.0, 10.0, lo_open=True)
    # --- roller guide shoes (MODEL.md §4) ---
    k_sr: float = _p(4e4, "N/m", "helical spring stiffness of a roller guide", 1.0, 1e9)
    c_sr: float = _p(200.0, "N.s/m", "roller guide dashpot, acts while the roller touches [choice]", 0.0, 1e6)
    k_rr: float = _p(4e5, "N/m", "elastomer tyre stiffness of a roller", 1.0, 1e10)
    k_cr: float = _p(4e7, "N/m", "retainer plate to rail contact stiffness", 1.0, 1e11)
    d0: float = _p(0.005, "m", "retainer plate clearance", 0.0, 0.1, lo_open=True)
    f0: float = _p(120.0, "N", "roller pre-tightening force", 0.0, 1e5)
    # --- guide rails and brackets (MODEL.md §6) ---
    E_rail: float = _p(2.1e11, "Pa", "rail Young's modulus", 1e8, 1e13)
    I_rail: float = _p(1e-6, "m4", "rail second moment of area (bending in y)", 1e-10, 1.0)
    rho_rail: float = _p(13.54, "kg/m", "rail mass per metre", 0.1, 1e4)
    l_span: float = _p(2.5, "m", "bracket spacing (rail span)", 0.1, 50.0)
    k_b: float = _p(3e6, "N/m", "bracket stiffness", 1e3, 1e11)
    zeta_rail: float = _p(0.02, "1", "modal damping ratio of every rail mode [choice]", 0.0, 1.0, hi_open=True)
    # --- building and sway (MODEL.md §1, §7) ---
    g: float = _p(9.81, "m/s2", "gravitational acceleration", 0.0, 100.0, lo_open=True)
    H: float = _p(171.0, "m", "building height; sheave at the roof [choice]", 1.0, 2000.0)
    storey_height: float = _p(3.0, "m", "storey height (landing k at z = (k-1) storey_height)", 0.5, 20.0)
    n_landings: int = _p(55, "1", "number of landings served", 2, 1000)
    T1: float = _p(4.0, "s", "building fundamental period", 0.2, 30.0)
    A_roof: float = _p(0.1, "m", "roof sway amplitude of the paper's sine", 0.0, 5.0)
    zeta_building: float = _p(0.02, "1", "damping ratio of the building's fundamental mode (modal building: ground "
                              "motion, wind)", 0.0, 0.99)
    participation: float = _p(CUBIC_PARTICIPATION, "1", "participation factor of the ground motion at the roof "
                              "(1.591: cubic cantilever shape, uniform mass)", 0.0, 10.0)
    modal_mass: float = _p(DEFAULT_MODAL_MASS, "kg", "generalised mass of the fundamental mode (roof-normalised "
                           "shape) that a roof-level wind force drives", 1.0, 1e12)
    clearance: float = _p(0.3, "m", "free lateral distance from the rope to the hoistway (rope.y_max beyond it is "
                          "an exceedance) [choice]", 0.0, 10.0, lo_open=True)
    # --- numerics (MODEL.md §3, §6, §9) ---
    n_rope_segments: int = _p(200, "1", "rope segments N (xi grid); 200 converges the lower-shoe forces of a run", 4, 2000)
    n_rail_modes: int = _p(138, "1", "rail modes kept per rail (138 = the two lowest bands, up to 126 Hz)", 1, 5000)
    rail_elements_per_span: int = _p(4, "1", "Hermite beam elements per rail span", 1, 64)
    rail_residual_flexibility: bool = _p(True, "1", "add the static flexibility of the dropped rail modes at the shoes")
    rope_hitch_moment: bool = _p(True, "1", "include the restoring moment -T(1) h_T theta of the rope pull [choice]")
    dt: float = _p(0.0, "s", "Zhai time step; 0 = automatic: largest output_interval/k <= min(dt_cap, 0.9 stability bound)",
                   0.0, 0.05)
    dt_cap: float = _p(6.25e-4, "s", "largest step the automatic dt may take (accuracy, shown converged)", 1e-6, 0.05)
    zhai_psi: float = _p(0.5, "1", "Zhai parameter psi (displacement)", 0.0, 1.0)
    zhai_phi: float = _p(0.5, "1", "Zhai parameter phi (velocity); must not exceed psi", 0.0, 1.0)
    zhai_split_min: float = _p(0.1, "1", "smallest step fraction a breakpoint split may create", 0.0, 0.5)
    zhai_ratio_power: int = _p(-1, "1", "variable-step weights after a split: -1 = 1/r (default), +1 = r (MODEL.md §9)",
                               -1, 1, choices=(-1, 1))
    output_interval: float = _p(0.005, "s", "spacing of the recorded output samples", 1e-4, 10.0)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type in ("bool", bool):
                if not isinstance(value, (bool, int)) or value not in (0, 1, True, False):
                    raise ParameterError(f"{f.name} = {value!r}: must be true or false")
                object.__setattr__(self, f.name, bool(value))
                continue
            if f.type in ("int", int):
                if isinstance(value, bool) or not isinstance(value, numbers.Real) or not float(value).is_integer():
                    raise ParameterError(f"{f.name} = {value!r}: must be an integer in {_range_text(f)}")
                value = int(value)
            else:
                if isinstance(value, (bool, str)) or not isinstance(value, numbers.Real):
                    raise ParameterError(f"{f.name} = {value!r}: must be a number in {_range_text(f)}")
                value = float(value)
            object.__setattr__(self, f.name, value)
            if not math.isfinite(value) or not _in_range(f, value):
                raise ParameterError(f"{f.name} = {value!r} [{f.metadata['unit']}] is outside the allowed range "
                                     f"{_range_text(f)} ({f.metadata['description']})")
        self._check_combinations()

    def _check_combinations(self) -> None:
        if 0.0 < self.dt < 1e-6:
            raise ParameterError(f"dt = {self.dt!r} s: must be 0 (automatic) or in [1e-06, 0.05] s")
        if self.zhai_ratio_power not in (-1, 1):
            raise ParameterError(f"zhai_ratio_power = {self.zhai_ratio_power}: must be -1 (1/r weights) or +1 "
                                 "(r weights, MODEL.md §9)")
        if self.zhai_psi < self.zhai_phi:
            raise ParameterError(f"zhai_psi = {self.zhai_psi} < zhai_phi = {self.zhai_phi}: the Zhai scheme is "
                                 "unstable for psi < phi (MODEL.md §9); use zhai_psi >= zhai_phi")
        top_rope = self.rope_length_at_landing(self.n_landings)
        if top_rope <= 0.0:
            raise ParameterError(
                f"H = {self.H} m is too low for n_landings = {self.n_landings}, storey_height = {self.storey_height} m, "
                f"h_T + h_B = {self.h_T + self.h_B} m: the rope at the top landing would be {top_rope:.3f} m long "
                "(must be > 0)")
        if self.l_span > self.H:
            raise ParameterError(f"l_span = {self.l_span} m exceeds H = {self.H} m: the rail needs at least one span")
        if self.g <= 0:
            raise ParameterError("g must be > 0")

    # --- derived quantities (MODEL.md §2) ---
    @property
    def rho(self) -> float:
        """Linear density of the equivalent rope, n_ropes * rho_rope [kg/m]."""
        return self.n_ropes * self.rho_rope

    @property
    def k_e(self) -> float:
        """Series stiffness of helical spring and tyre, k_sr k_rr / (k_sr + k_rr) [N/m]."""
        return self.k_sr * self.k_rr / (self.k_sr + self.k_rr)

    @property
    def delta0(self) -> float:
        """Initial compression of a roller under its preload, f0 / k_e [m]."""
        return self.f0 / self.k_e

    @property
    def omega_building(self) -> float:
        """Building circular frequency 2 pi / T1 [rad/s]."""
        return 2.0 * math.pi / self.T1

    def landing_height(self, landing: int) -> float:
        """Floor level of a landing.

        Parameters
        ----------
        landing : int
            Landing number, 1 = bottom.

        Returns
        -------
        float
            (landing - 1) storey_height [m].
        """
        return (landing - 1) * self.storey_height

    def car_centre_height(self, landing: int) -> float:
        """Height of the car centre with the car at a landing.

        Parameters
        ----------
        landing : int
            Landing number, 1 = bottom.

        Returns
        -------
        float
            The landing's floor level + h_B [m].
        """
        return self.landing_height(landing) + self.h_B

    def rope_length_at_landing(self, landing: int) -> float:
        """Rope length with the car at a landing (MODEL.md §1).

        Parameters
        ----------
        landing : int
            Landing number, 1 = bottom.

        Returns
        -------
        float
            H - z_c - h_T [m], z_c the car centre's height.
        """
        return self.H - self.car_centre_height(landing) - self.h_T

    @property
    def rope_length_min(self) -> float:
        """Shortest rope length the hoistway allows (car at the top landing) [m]."""
        return self.rope_length_at_landing(self.n_landings)

    @property
    def rope_length_max(self) -> float:
        """Longest rope length the hoistway allows (car at the bottom landing) [m]."""
        return self.rope_length_at_landing(1)

    def replace(self, **changes: Any) -> Parameters:
        """A copy with some fields changed, validated again.

        Parameters
        ----------
        **changes
            New values by field name, in the fields' SI units (``T1=5.0``); an unknown name raises
            :class:`ParameterError`.

        Returns
        -------
        Parameters
            The new parameter set.
        """
        unknown = [k for k in changes if k not in self.names()]
        if unknown:
            raise ParameterError(f"unknown parameter(s) {unknown}; known: {', '.join(self.names())}")
        return dataclasses.replace(self, **changes)

    @classmethod
    def names(cls) -> list[str]:
        """Names of all fields.

        Returns
        -------
        list of str
            The field names, in declaration order.
        """
        return [f.name for f in dataclasses.fields(cls)]

    @classmethod
    def parse_value(cls, name: str, text: str) -> Any:
        """Convert a string to the type of a field (for ``--set NAME=VALUE``).

        Parameters
        ----------
        name : str
            Field name; an unknown one raises :class:`ParameterError`.
        text : str
            The value as typed, in the field's SI unit (``true``/``false`` for a switch).

        Returns
        -------
        float, int or bool
            The value [unit of the field], not yet range-checked (construction checks it).
        """
        fields = {f.name: f for f in dataclasses.fields(cls)}
        if name not in fields:
            raise ParameterError(f"unknown parameter {name!r}; known: {', '.join(fields)}")
        kind = fields[name].type
        if kind in ("bool", bool):
            low = text.strip().lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise ParameterError(f"{name} = {text!r}: must be true or false")
        try:
            number = float(text)
        except ValueError:
            raise ParameterError(f"{name} = {text!r}: not a number") from None
        if kind in ("int", int):
            if not number.is_integer():
                raise ParameterError(f"{name} = {text!r}: must be an integer")
            return int(number)
        return number

    def as_dict(self) -> dict[str, Any]:
        """All fields as a plain dict.

        Returns
        -------
        dict
            Field name -> value [SI unit of the field].
        """
        return dataclasses.asdict(self)


def _in_range(f: dataclasses.Field, value: float) -> bool:
    lo, hi = f.metadata["min"], f.metadata["max"]
    if lo is not None and (value < lo or (f.metadata["min_open"] and value == lo)):
        return False
    if hi is not None and (value > hi or (f.metadata["max_open"] and value == hi)):
        return False
    return True


def _range_text(f: dataclasses.Field) -> str:
    if f.metadata.get("choices"):
        return " or ".join(f"{c:+g}" if isinstance(c, (int, float)) else str(c) for c in f.metadata["choices"])
    lo, hi = f.metadata["min"], f.metadata["max"]
    left = "(" if f.metadata["min_open"] else "["
    right = ")" if f.metadata["max_open"] else "]"
    return f"{left}{lo:g}, {hi:g}{right}" if lo is not None else "any"


def parameter_table() -> list[dict[str, Any]]:
    """One row per parameter, in declaration order.

    Returns
    -------
    list of dict
        Keys name, default [unit], unit (SI; "1" for a pure number), min, max, range (the allowed set as text:
        "[lo, hi]", with "(" or ")" for an open end, or the choices "-1 or +1") and description.
    """
    rows = []
    for f in dataclasses.fields(Parameters):
        rows.append({"name": f.name, "default": f.default, "unit": f.metadata["unit"], "min": f.metadata["min"],
                     "max": f.metadata["max"], "range": _range_text(f), "description": f.metadata["description"]})
    return rows


def _numpydoc_fields() -> str:
    """The numpydoc 'Parameters' section of :class:`Parameters`, from the fields' metadata (one place)."""
    lines = ["", "", "    Parameters", "    ----------"]
    for f in dataclasses.fields(Parameters):
        unit = "-" if f.metadata["unit"] == "1" else f.metadata["unit"]
        default = f"{f.default:g}" if isinstance(f.default, float) else repr(f.default)
        lines.append(f"    {f.name} : {f.type}, default {default}")
        lines.append(f"        {f.metadata['description']} [{unit}]; allowed {_range_text(f)}.")
    return "\n".join(lines) + "\n"


if Parameters.__doc__:  # (None under python -OO)
    Parameters.__doc__ = Parameters.__doc__.rstrip() + _numpydoc_fields()
