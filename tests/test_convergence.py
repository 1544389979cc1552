"""Convergence of the default numerical settings (dt, N, rail modes) and of the impact measures (MODEL.md §9)."""
import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import measures

REFINEMENTS = {
    "dt/2": None,  # half the automatic step of the base run
    "2N": {"n_rope_segments": 2 * es.Parameters().n_rope_segments},
    "2 modes": {"n_rail_modes": 2 * es.Parameters().n_rail_modes},
}


def _summary(res):
    return {"rope": float(np.abs(res["rope.y_mid"]).max()),
            **{s: measures.steady_force_amplitude(res, s) for s in measures.SHOES}}


@pytest.fixture(scope="module", params=["stationary-bottom", "up-5"])
def runs(request):
    base = es.simulate(request.param)
    refined = {}
    for name, change in REFINEMENTS.items():
        change = change if change is not None else {"dt": base.dt / 2}
        refined[name] = es.simulate(request.param, es.Parameters(**change))
        if name == "dt/2":
            assert refined[name].dt == base.dt / 2
    return request.param, base, refined


def test_peak_rope_midpoint_converged(runs):
    """Halving dt, doubling N, doubling the mode count: peak rope-midpoint amplitude changes < 1 %."""
    name, base, refined = runs
    ref = _summary(base)["rope"]
    for label, res in refined.items():
        change = abs(_summary(res)["rope"] / ref - 1)
        assert change < 0.01, f"{name}, {label}: peak rope midpoint changes by {100 * change:.2f} %"


def test_steady_contact_force_amplitude_converged(runs):
    """Same refinements: steady contact-force amplitude (sqrt 2 x RMS in the steady window) changes < 2 % per shoe."""
    name, base, refined = runs
    ref = _summary(base)
    for label, res in refined.items():
        new = _summary(res)
        for s in measures.SHOES:
            change = abs(new[s] / ref[s] - 1)
            assert change < 0.02, f"{name}, {label}, shoe {s}: steady force amplitude changes {100 * change:.2f} %"


def test_impact_measures_converge_with_dt():
    """Plate impulse and low-passed plate force converge as dt shrinks (dt, dt/2, dt/4) at the bottom landing."""
    dt0 = es.simulate("stationary-bottom", duration=0.1).dt  # the automatic step
    runs = [es.simulate("stationary-bottom", es.Parameters(dt=dt)) for dt in (dt0, dt0 / 2, dt0 / 4)]
    imp = [measures.impact_measures(r) for r in runs]
    for key in ("plate.impulse_total_UL", "plate.impulse_total_UR", "plate.P_lp_UL", "plate.P_lp_UR"):
        values = np.array([m[key] for m in imp])
        assert values[-1] > 0
        assert abs(values[0] / values[-1] - 1) < 0.02, (key, values)
        assert abs(values[1] / values[-1] - 1) < 0.01, (key, values)


def test_total_plate_impulse_and_contact_amplitude_are_robust_where_raw_peaks_are_not():
    """A kicked car hitting its plates: the impulse converges with dt while the raw force peak scatters more."""
    from elevator_sway.solver import COLUMNS, Solver

    def kicked(dt):
        p = es.Parameters(dt=dt, A_roof=0.0, n_rope_segments=50)
        l0 = p.rope_length_at_landing(55)
        s = Solver(p, l0, (l0, l0))
        s.V[s.layout.car_y] = 0.05
        inp = np.array([0.0, 0.0, l0, 0.0, 0.0, 0.0, 0.0])
        return s.run(1.0, lambda t: np.tile(inp, (t.size, 1)))

    col = {n: i for i, n in enumerate(COLUMNS)}
    results = [kicked(dt) for dt in (5e-4, 2.5e-4, 1.25e-4, 2.5e-5)]
    ref = results[-1]
    j = [col[f"plate.J_{s}"] for s in measures.SHOES]
    p = [col[f"plate.P_{s}"] for s in measures.SHOES]
    impulse_err = [abs(r[-1, j].sum() / ref[-1, j].sum() - 1) for r in results[:-1]]
    peak_err = [abs(r[:, p].max() / ref[:, p].max() - 1) for r in results[:-1]]
    assert impulse_err[-1] < impulse_err[0] and impulse_err[-1] < 0.01
    assert max(impulse_err) < max(peak_err)  # the sampled raw peak is the least reliable measure


def _benchmark():
    """benchmarks/convergence.py as a module (it is a script, not part of the package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "convergence.py"
    spec = importlib.util.spec_from_file_location("convergence_benchmark", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_convergence_study_machinery():
    """The study's refined runs and relative changes, recomputed by hand on a short parked run; the tolerance rule."""
    cv = _benchmark()
    row = cv.study("stationary-middle", duration=4.0)
    base = es.simulate("stationary-middle", duration=4.0)
    assert row["dt"] == base.dt and row["N"] == 200 and row["modes"] == 138
    by_hand = {"dt/2": es.Parameters(dt=base.dt / 2), "2N": es.Parameters(n_rope_segments=400),
               "2 modes": es.Parameters(n_rail_modes=276)}
    ref = float(np.abs(base["rope.y_mid"]).max())
    ref_f = measures.steady_force_amplitude(base, "LL")
    t, f = measures.low_passed(base, "shoe.J_UR")
    assert row["values"]["rope"] == ref and row["values"]["F_LL steady"] == ref_f and row["values"]["F_UR lp"] == f.max()
    for label, p in by_hand.items():
        r = es.simulate("stationary-middle", p, duration=4.0)
        assert row["change"][label]["rope"] == pytest.approx(float(np.abs(r["rope.y_mid"]).max()) / ref - 1, abs=1e-15)
        assert row["change"][label]["F_LL steady"] == pytest.approx(
            measures.steady_force_amplitude(r, "LL") / ref_f - 1, abs=1e-15)
    assert set(row["values"]) == set(cv.measure_names())
    # the tolerance: rope 1 %, forces 2 %, the ride measures and the impulse only shown
    fake = {"values": dict.fromkeys(cv.measure_names(), 1.0),
            "change": {r: dict.fromkeys(cv.measure_names(), 0.0) for r in cv.REFINEMENTS}}
    fake["change"]["2N"].update({"rope": 0.011, "F_UL steady": -0.019, "F_LR lp": 0.021, "A95 Wd": 0.5})
    assert cv.unconverged(fake) == [("rope", "2N", 0.011), ("F_LR lp", "2N", 0.021)]
    assert cv.spread(fake, "rope") == pytest.approx(0.011)
    fake["change"]["dt/2"]["rope"] = -0.004
    assert cv.spread(fake, "rope") == pytest.approx(0.015)


@pytest.mark.parametrize("argv", [["--only", "no-such-experiment"], ["--set", "no_such_parameter=1"],
                                  ["--set", "dt_cap=-1"], ["--jobs", "0"]])
def test_convergence_benchmark_refuses_bad_arguments(argv, capsys):
    """An unknown experiment or parameter, a value out of range, no jobs: a usage error naming it, nothing run."""
    with pytest.raises(SystemExit) as exc:
        _benchmark().main(argv)
    assert exc.value.code == 2
    assert argv[1].split("=")[0] in capsys.readouterr().err


# The measures that do not converge at the defaults (docs/convergence.md): experiment -> {group: largest change
# measured under dt/2, 2N and 2 modes [%]}. Every group not listed converges (rope 1 %, forces 2 %).
NOT_CONVERGED = {
    "stationary-bottom": {"lp": 11.8},
    "stationary-top": {"rope": 2.7, "steady": 2.6},
    "up-5": {"lp": 33.9},
    "down-5": {"rope": 2.8, "steady": 28.2, "lp": 49.6},
    "table2-1-up": {"steady": 3.7, "lp": 14.4},
    "table2-1-down": {"steady": 19.7, "lp": 59.4},
    "table2-2-up": {"steady": 28.4, "lp": 46.7},
    "table2-2-down": {"steady": 13.8, "lp": 49.6},
    "table2-3-up": {"steady": 9.9, "lp": 32.2},
    "table2-3-down": {"rope": 1.6, "steady": 15.7, "lp": 49.1},
    "table2-4-up": {"steady": 14.7, "lp": 24.9},
    "table2-4-down": {"rope": 2.0, "steady": 20.0, "lp": 49.5},
    "table2-5-up": {"lp": 33.9},
    "table2-5-down": {"rope": 2.8, "steady": 28.2, "lp": 49.6},
    "table2-6-up": {"steady": 2.7, "lp": 24.9},
    "table2-6-down": {"rope": 3.0, "steady": 34.6, "lp": 49.6},
    "table2-7-up": {"lp": 24.3},
    "table2-7-down": {"rope": 3.3, "steady": 20.7, "lp": 49.8},
    "table2-8-up": {"steady": 6.4, "lp": 33.2},
    "table2-8-down": {"rope": 2.1, "steady": 41.8, "lp": 49.6},
    "table2-9-up": {"steady": 2.5, "lp": 50.1},
    "table2-9-down": {"rope": 1.7, "steady": 26.9, "lp": 49.5},
    "table2-10-up": {"steady": 3.2, "lp": 7.3},
    "table2-10-down": {"steady": 18.4, "lp": 47.2},
}
GROUPS = {"rope": ("rope",), "steady": tuple(f"F_{s} steady" for s in measures.SHOES),
          "lp": tuple(f"F_{s} lp" for s in measures.SHOES)}


@pytest.mark.slow
@pytest.mark.parametrize("name", es.experiment_names())
def test_every_experiment_converges_or_its_spread_is_held(name):
    """benchmarks/convergence.py on one named experiment (all 25 in turn): the peak rope midpoint within 1 %, the
    steady force amplitude and the 20 Hz low-passed peak of every shoe within 2 % under dt/2, 2N and 2 modes; where
    docs/convergence.md reports a measure as not converged, its largest change is held below 1.5x the measured one
    (+1 point), so a change that makes it worse fails. These runs reorder plate impacts chaotically: a different
    BLAS or compiler may move the unconverged values, never the converged ones beyond their tolerance."""
    row = _benchmark().study(name)
    tol = {"rope": 1.0, "steady": 2.0, "lp": 2.0}
    for group, keys in GROUPS.items():
        largest = 100 * max(abs(row["change"][r][k]) for r in row["change"] for k in keys)
        pinned = NOT_CONVERGED.get(name, {}).get(group)
        if pinned is None:
            assert largest < tol[group], f"{name} {group}: changes by {largest:.2f} % (converged before)"
        else:
            assert largest < 1.5 * pinned + 1.0, (
                f"{name} {group}: not converged, {largest:.2f} % (measured {pinned} %, docs/convergence.md)")
