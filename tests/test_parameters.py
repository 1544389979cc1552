"""Parameters (MODEL.md §2): Table 1 defaults, derived values, validation and the name/unit table."""
from __future__ import annotations

import math

import pytest

from elevator_sway.parameters import ParameterError, Parameters, parameter_table

TABLE1 = {
    "rho_rope": 1.005, "n_ropes": 4, "E_rope": 8e10, "A_rope": 1e-4, "m_car": 3000.0, "J_car": 4240.0,
    "h_T": 1.8, "h_B": 1.8, "k_sr": 4e4, "c_sr": 200.0, "k_rr": 4e5, "k_cr": 4e7, "E_rail": 2.1e11,
    "I_rail": 1e-6, "rho_rail": 13.54, "l_span": 2.5, "k_b": 3e6, "d0": 0.005, "f0": 120.0, "g": 9.81,
    "T1": 4.0, "A_roof": 0.1, "c_rope": 0.13, "zeta_rail": 0.02, "H": 171.0, "storey_height": 3.0,
    "n_landings": 55, "zhai_psi": 0.5, "zhai_phi": 0.5,
}

# every name MODEL.md §2 "Names" fixes for the Parameters object
MODEL_NAMES = ("rho_rope n_ropes E_rope A_rope m_car J_car h_T h_B k_sr c_sr k_rr k_cr E_rail I_rail rho_rail "
               "l_span k_b d0 f0 g H storey_height T1 A_roof c_rope zeta_rail n_rope_segments n_rail_modes dt "
               "zhai_psi zhai_phi").split()

ROWS = parameter_table()
TYPES = {name: Parameters.__dataclass_fields__[name].type for name in Parameters.names()}
NUMERIC_ROWS = [r for r in ROWS if TYPES[r["name"]] in ("float", "int", float, int)]
BOOL_ROWS = [r for r in ROWS if TYPES[r["name"]] in ("bool", bool)]


def _is_int(name):
    return TYPES[name] in ("int", int)


def test_defaults_are_table1():
    """Every default equals Table 1 of the paper (and the choices of docs/model.md)."""
    p = Parameters()
    for name, value in TABLE1.items():
        assert getattr(p, name) == pytest.approx(value, rel=1e-15), name
        assert type(getattr(p, name)) is type(value), name


def test_model_names_exist():
    """All parameter names fixed by MODEL.md §2 are fields of Parameters."""
    missing = [n for n in MODEL_NAMES if n not in Parameters.names()]
    assert missing == []


def test_derived_values():
    """k_e = 36 364 N/m, delta0 = 3.30 mm, rho = 4 x 1.005 kg/m, building frequency 2 pi / 4 s."""
    p = Parameters()
    assert p.k_e == pytest.approx(36364.0, abs=0.5)
    assert p.k_e == pytest.approx(4e4 * 4e5 / (4e4 + 4e5), rel=1e-15)
    assert p.delta0 == pytest.approx(0.00330, abs=5e-6)
    assert p.delta0 == pytest.approx(120.0 * 11.0 / 4e5, rel=1e-13)
    assert p.rho == pytest.approx(4.02, rel=1e-14)
    assert p.omega_building == pytest.approx(math.pi / 2, rel=1e-15)


@pytest.mark.parametrize("landing, length", [(1, 167.4), (28, 86.4), (55, 5.4), (51, 17.4)])
def test_rope_length_at_landings(landing, length):
    """Rope lengths H - z_c - h_T at landings 1, 28, 55 and 51 are 167.4, 86.4, 5.4 and 17.4 m."""
    p = Parameters()
    assert p.rope_length_at_landing(landing) == pytest.approx(length, abs=1e-12)
    assert p.landing_height(landing) == pytest.approx(3.0 * (landing - 1), abs=1e-12)
    assert p.car_centre_height(landing) == pytest.approx(3.0 * (landing - 1) + 1.8, abs=1e-12)


def test_rope_length_range_and_travel():
    """The hoistway rope lengths span 5.4 ... 167.4 m and the operating run 1 -> 51 is 150 m."""
    p = Parameters()
    assert p.rope_length_max == pytest.approx(167.4, abs=1e-12)
    assert p.rope_length_min == pytest.approx(5.4, abs=1e-12)
    assert p.rope_length_at_landing(1) - p.rope_length_at_landing(51) == pytest.approx(150.0, abs=1e-12)


@pytest.mark.parametrize("row", NUMERIC_ROWS, ids=lambda r: r["name"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_numeric_fields_reject_nan_inf(row, bad):
    """NaN and +-inf raise ParameterError naming the field."""
    with pytest.raises(ParameterError, match=rf"\b{row['name']}\b"):
        Parameters(**{row["name"]: bad})


def _outside_values(row):
    """Values just outside the allowed range (the bound itself if the bound is open)."""
    name, lo, hi = row["name"], row["min"], row["max"]
    f = Parameters.__dataclass_fields__[name]
    step = 1 if _is_int(name) else None
    out = []
    if lo is not None:
        out.append(lo if f.metadata["min_open"] else (lo - step if step else lo - 1e-6 * max(1.0, abs(lo))))
    if hi is not None:
        out.append(hi if f.metadata["max_open"] else (hi + step if step else hi + 1e-6 * max(1.0, abs(hi))))
    return out


@pytest.mark.parametrize("row", NUMERIC_ROWS, ids=lambda r: r["name"])
def test_numeric_fields_reject_out_of_range(row):
    """A value just outside a field's range (min/max from parameter_table) raises ParameterError naming it."""
    values = _outside_values(row)
    assert values, f"{row['name']} has no range"
    for value in values:
        with pytest.raises(ParameterError, match=rf"\b{row['name']}\b"):
            Parameters(**{row["name"]: value})


@pytest.mark.parametrize("row", NUMERIC_ROWS, ids=lambda r: r["name"])
def test_closed_bounds_are_not_range_errors(row):
    """A closed bound is inside the range: it never fails the range check (combination checks may still refuse)."""
    f = Parameters.__dataclass_fields__[row["name"]]
    for bound, is_open in ((row["min"], f.metadata["min_open"]), (row["max"], f.metadata["max_open"])):
        if bound is None or is_open:
            continue
        try:
            p = Parameters(**{row["name"]: bound})
        except ParameterError as err:
            assert "outside the allowed range" not in str(err), str(err)
        else:
            assert getattr(p, row["name"]) == bound


LENGTHS = ["h_T", "h_B", "d0", "l_span", "H", "storey_height", "A_rope"]
MASSES = ["rho_rope", "m_car", "J_car", "rho_rail"]
STIFFNESSES = ["k_sr", "k_rr", "k_cr", "k_b", "E_rope", "E_rail", "I_rail"]


@pytest.mark.parametrize("name", LENGTHS + MASSES + STIFFNESSES + ["dt_cap", "T1", "g", "output_interval"])
@pytest.mark.parametrize("value", [0.0, -1.0, -1e-12])
def test_zero_or_negative_physical_quantities_rejected(name, value):
    """Zero or negative lengths, masses, stiffnesses (and dt_cap, T1, g) raise ParameterError naming the field."""
    with pytest.raises(ParameterError, match=rf"\b{name}\b"):
        Parameters(**{name: value})


def test_dt_zero_means_automatic_negative_rejected():
    """dt = 0 (automatic step) is accepted; a negative dt is refused naming dt."""
    assert Parameters(dt=0.0).dt == 0.0
    assert Parameters(dt=2e-4).dt == 2e-4
    for bad in (-1e-4, -1.0):
        with pytest.raises(ParameterError, match=r"\bdt\b"):
            Parameters(dt=bad)


@pytest.mark.parametrize("name", [r["name"] for r in NUMERIC_ROWS if _is_int(r["name"])])
def test_integer_fields_reject_fractions(name):
    """Integer fields reject 2.5 (and a string) and turn an integral float into an int."""
    with pytest.raises(ParameterError, match=rf"\b{name}\b"):
        Parameters(**{name: 2.5})
    with pytest.raises(ParameterError, match=rf"\b{name}\b"):
        Parameters(**{name: "4"})
    default = getattr(Parameters(), name)
    p = Parameters(**{name: float(default)})
    assert getattr(p, name) == default and type(getattr(p, name)) is int


@pytest.mark.parametrize("row", BOOL_ROWS, ids=lambda r: r["name"])
def test_bool_fields(row):
    """Bool fields accept True/False (and from the strings true/false) and reject other values."""
    name = row["name"]
    for value in (True, False):
        assert getattr(Parameters(**{name: value}), name) is value
    assert Parameters.parse_value(name, "true") is True
    assert Parameters.parse_value(name, "False") is False
    for bad in (2, "yes", 0.5, None):
        with pytest.raises(ParameterError, match=rf"\b{name}\b"):
            Parameters(**{name: bad})
    with pytest.raises(ParameterError, match=rf"\b{name}\b"):
        Parameters.parse_value(name, "maybe")


def test_psi_below_phi_rejected():
    """zhai_psi < zhai_phi is refused (unstable, MODEL.md §9); psi >= phi is accepted."""
    with pytest.raises(ParameterError) as err:
        Parameters(zhai_psi=0.4, zhai_phi=0.5)
    assert "zhai_psi" in str(err.value) and "zhai_phi" in str(err.value)
    assert Parameters(zhai_psi=0.6, zhai_phi=0.5).zhai_psi == 0.6
    assert Parameters(zhai_psi=0.3, zhai_phi=0.3).zhai_phi == 0.3


@pytest.mark.parametrize("changes", [{"H": 100.0}, {"H": 165.5}, {"n_landings": 57}, {"storey_height": 3.2},
                                     {"h_T": 8.0}])
def test_building_too_low_rejected(changes):
    """A building too low for its landings (top-landing rope <= 0) is refused with a message naming H."""
    with pytest.raises(ParameterError, match=r"\bH = "):
        Parameters(**changes)


def test_building_just_high_enough_accepted():
    """H a little above the top car's hitch (165.6 m with the defaults) is accepted; rope there is H - 165.6."""
    p = Parameters(H=165.7)
    assert p.rope_length_min == pytest.approx(0.1, abs=1e-9)


def test_span_longer_than_building_rejected():
    """l_span > H is refused naming l_span."""
    with pytest.raises(ParameterError, match="l_span"):
        Parameters(H=10.0, l_span=20.0, n_landings=2, h_T=1.0, h_B=1.0)
    assert Parameters(H=10.0, l_span=10.0, n_landings=2, h_T=1.0, h_B=1.0).l_span == 10.0


def test_replace_validates():
    """replace() returns a validated copy, leaves the original alone, and refuses bad values and unknown names."""
    p = Parameters()
    q = p.replace(m_car=3500.0, n_ropes=6)
    assert (q.m_car, q.n_ropes, p.m_car, p.n_ropes) == (3500.0, 6, 3000.0, 4)
    assert {k: v for k, v in q.as_dict().items() if k not in ("m_car", "n_ropes")} == {
        k: v for k, v in p.as_dict().items() if k not in ("m_car", "n_ropes")}
    with pytest.raises(ParameterError, match="m_car"):
        p.replace(m_car=-1.0)
    with pytest.raises(ParameterError, match="zhai_psi"):
        p.replace(zhai_psi=0.2)
    with pytest.raises(ParameterError, match="no_such_thing"):
        p.replace(no_such_thing=1.0)


def test_frozen():
    """Parameters cannot be changed in place (use replace)."""
    p = Parameters()
    with pytest.raises(AttributeError):
        p.m_car = 1.0


def test_parse_value():
    """parse_value converts command-line strings and refuses unknown names and non-numbers."""
    assert Parameters.parse_value("m_car", "3500") == 3500.0
    assert Parameters.parse_value("dt", "2.5e-4") == 2.5e-4
    assert Parameters.parse_value("n_ropes", "6") == 6
    assert Parameters().replace(n_ropes=Parameters.parse_value("n_ropes", "6")).n_ropes == 6
    for on in ("1", "true", "yes", "on", " TRUE "):
        assert Parameters.parse_value("rope_hitch_moment", on) is True
    for off in ("0", "false", "no", "off"):
        assert Parameters.parse_value("rope_hitch_moment", off) is False
    with pytest.raises(ParameterError, match="bogus"):
        Parameters.parse_value("bogus", "1")
    with pytest.raises(ParameterError, match="m_car"):
        Parameters.parse_value("m_car", "heavy")


def test_parse_value_returns_field_type():
    """parse_value gives an int for integer fields and rejects a fraction there (its docstring's promise)."""
    assert type(Parameters.parse_value("n_ropes", "6")) is int
    with pytest.raises(ParameterError, match="n_ropes"):
        Parameters.parse_value("n_ropes", "2.5")


def test_parameter_table_complete():
    """parameter_table() lists every field once, with its default, a unit and a description."""
    names = [r["name"] for r in ROWS]
    assert names == Parameters.names()
    defaults = Parameters().as_dict()
    for row in ROWS:
        assert set(row) >= {"name", "default", "unit", "min", "max", "description"}
        assert isinstance(row["unit"], str) and row["unit"].strip(), row["name"]
        assert isinstance(row["description"], str) and len(row["description"].strip()) > 5, row["name"]
        assert row["default"] == defaults[row["name"]], row["name"]
        if row in NUMERIC_ROWS:
            assert row["min"] is not None and row["max"] is not None and row["min"] < row["max"], row["name"]
            assert row["min"] <= row["default"] <= row["max"], row["name"]


def test_error_message_names_value_and_range():
    """A range error quotes the field, the offending value, the unit and the allowed range."""
    with pytest.raises(ParameterError) as err:
        Parameters(k_cr=-5.0)
    msg = str(err.value)
    assert "k_cr" in msg and "-5" in msg and "N/m" in msg and "[1, 1e+11]" in msg
    assert isinstance(err.value, ValueError)
