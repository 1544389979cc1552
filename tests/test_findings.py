"""The paper's findings (MODEL.md §10), one test each: asserted where this model reproduces them, pinned where not.

No parameter is tuned: every run uses the Table 1 defaults. Where a finding
does not follow, the test pins what the model does and the README explains
why with numbers (section "What the model says about the paper's findings").
Contact-force comparisons use the measures of MODEL.md §9 (steady amplitude =
sqrt(2) x RMS of the interval-mean force, the 20 Hz low-passed force, plate
impulse), never raw impact peaks.

Travel findings and convergence (docs/convergence.md): where the car rattles
between its plates, even those measures move under dt/2, 2N and 2 modes
(findings.SPREAD). A finding on a measure that converges is asserted; one that
rests on a measure that does not is asserted on the defaults, says so, and is
checked with the refined runs: on up-5 and down-5 here, on all of Table 2 in the
slow test at the end.
"""
import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import measures, rope, sweep
from elevator_sway.validation import findings
from elevator_sway.validation.figures import stage_windows

P = es.Parameters()
LANDINGS = {"bottom": 1, "middle": 28, "top": 55}


@pytest.fixture(scope="module")
def parked():
    return {name: es.simulate(f"stationary-{name}") for name in LANDINGS}


@pytest.fixture(scope="module")
def table2():
    return {(case, d): es.simulate(f"table2-{case}-{d}") for case in range(1, 11) for d in ("up", "down")}


@pytest.fixture(scope="module")
def refined5(table2):
    """up-5 and down-5 at the defaults and under each refinement: {direction: {label: result}}."""
    out = {}
    for d in ("up", "down"):
        base = table2[(5, d)]
        out[d] = {"default": base, **{k: es.simulate(f"table2-5-{d}", findings.refined_parameters(k, base.dt, base.params))
                                    for k in findings.REFINEMENTS}}
    return out


def _spread(values):
    """(max - min) / first of a list of values [-]."""
    return (max(values) - min(values)) / values[0]


def _stages(result):
    """(acceleration, cruise, deceleration) windows of a run [s] (the report's windows)."""
    w = stage_windows(result)
    return w["acceleration"], w["cruise"], w["deceleration"]


def _moving_peak_force(result):
    """Largest 20 Hz low-passed shoe force of the four shoes while the car moves [N]."""
    pr = result.scenario.drive
    peaks = []
    for s in measures.SHOES:
        t, f = measures.low_passed(result, f"shoe.J_{s}")
        peaks.append(f[measures.moving_mask(t, pr)].max())
    return max(peaks)


def _moving_min_gap(result):
    m = measures.moving_mask(result.time, result.scenario.drive)
    return min(result[f"plate.gap_{s}"][m].min() for s in measures.SHOES)


def test_rope_resonates_at_the_bottom_landing(parked):
    """At rest: the rope fundamental at the bottom is near the building's 0.25 Hz; rope amplitude bottom > middle > top."""
    f1 = {k: rope.string_frequencies(P.rope_length_at_landing(n), P.m_car, P.rho, P.g, 1)[0] for k, n in LANDINGS.items()}
    assert abs(f1["bottom"] * P.T1 - 1) < 0.1  # 0.269 Hz against 0.25 Hz
    assert f1["middle"] * P.T1 > 2 and f1["top"] * P.T1 > 30
    amp = {k: np.abs(r["rope.y_mid"]).max() for k, r in parked.items()}
    assert amp["bottom"] > amp["middle"] > amp["top"]
    assert amp["bottom"] > findings.RESONANCE_FACTOR * max(amp["middle"], amp["top"])  # 0.78 m, 0.13 m, 0.11 m


def test_steady_contact_force_follows_rope_except_in_the_upper_shaft(parked):
    """Paper: steady contact force largest at the bottom, following the rope. Model: bottom > middle, but top > bottom.

    Pinned (MODEL.md §10 (1)): to follow a 0.1 m, 4 s sway at the top landing
    the car must move m_c w^2 A psi / (4 k_e) = 4.8 mm against its rails,
    beyond the 3.3 mm roller lift-off, so the top landing lifts off and hits
    its retainer plates every cycle and its steady force exceeds the bottom's.
    """
    w = 2 * np.pi / P.T1
    relative = P.m_car * w**2 * P.A_roof * float(es.mode_shape(P.H - 5.4, P.H)) / (4 * P.k_e)
    assert relative > P.delta0  # 4.8 mm > 3.3 mm
    force = {k: measures.steady_force_amplitude(r, "UL") for k, r in parked.items()}
    rope_amp = {k: measures.steady_amplitude(r.time, r["rope.y_mid"], 60.0) for k, r in parked.items()}
    assert force["bottom"] > 1.5 * force["middle"]  # follows the rope between these two
    assert rope_amp["bottom"] > findings.RESONANCE_FACTOR * rope_amp["middle"]
    assert force["top"] > force["bottom"]  # not the paper's ordering: lift-off in the upper shaft
    assert parked["top"]["shoe.F_UL"].min() == 0.0 and parked["top"]["plate.P_UL"].max() > 0.0
    assert parked["middle"]["shoe.F_UL"][parked["middle"].time > 60].min() > 0.0  # middle: rollers stay on


def test_early_contact_forces_are_high_because_the_car_lags_the_rails(parked):
    """The sway starts with a velocity jump the car cannot follow: early forces exceed the steady ones (middle, top).

    At the bottom the resonant rope keeps building up (beating), so there the
    late forces are as large as the early ones: pinned.
    """
    for name in ("middle", "top"):
        early, late = findings.early_late(parked[name], P.f0)
        assert early > findings.EARLY_LATE_FACTOR * late, (name, early, late)
    early, late = findings.early_late(parked["bottom"], P.f0)
    assert 0.7 < early / late < 1.3


def test_contact_force_during_travel_is_set_by_position_more_than_by_stage(refined5, parked):
    """Paper: at 5 m/s the contact force is far larger at constant speed. Model: larger in cruise than in the
    acceleration stage going up, but largest where the car is in the upper shaft (deceleration going up,
    acceleration going down): pinned, same cause as the top landing.

    Convergence: up-5's acceleration and cruise amplitudes converge (< 2 % under dt/2, 2N, 2 modes); its
    deceleration (arrival in the upper shaft, the plates hit) and down-5's acceleration and cruise do not
    (findings.SPREAD: 10 % and 17 %). The orderings are asserted on all four runs, the spreads are held.
    """
    amp = {d: {k: [measures.steady_force_amplitude(r, "UL", w) for w in _stages(r)] for k, r in runs.items()}
           for d, runs in refined5.items()}
    for label in amp["up"]:
        amp_up, amp_down = amp["up"][label], amp["down"][label]
        assert amp_up[1] > findings.STAGE_FACTOR * amp_up[0], label  # cruise > acceleration near the bottom (up)
        assert amp_up[2] > amp_up[1], label  # but arrival in the upper shaft dominates
        assert amp_down[0] > amp_down[1] > amp_down[2], label  # down: departure from the upper shaft dominates
        # and travelling beats standing at the bottom landing (the paper's 'higher than stationary'): 442 N vs 143 N
        assert amp_up[1] > findings.STAGE_FACTOR * measures.steady_force_amplitude(parked["bottom"], "UL"), label
    stage = {d: [_spread([amp[d][k][i] for k in amp[d]]) for i in range(3)] for d in amp}
    assert max(stage["up"][:2]) < 0.02, stage  # converged: acceleration, cruise going up
    # not converged: held at 1.5x the spread measured (docs/convergence.md)
    assert stage["up"][2] < 1.5 * findings.SPREAD["stage_up"], stage
    assert max(stage["down"]) < 1.5 * findings.SPREAD["stage_down"], stage


def test_travel_rope_findings_outlast_the_unconverged_down_runs(table2, refined5):
    """The rope findings compare the down runs' peak rope midpoint, which does not converge (up to
    findings.SPREAD['rope_down'] = 3.3 % under dt/2, 2N, 2 modes; docs/convergence.md, down-5's post-arrival
    peak). They hold by margins several times that spread; the up runs' peaks converge (< 0.02 %)."""
    up = {c: np.abs(table2[(c, "up")]["rope.y_mid"]).max() for c in range(1, 11)}
    down = {c: np.abs(table2[(c, "down")]["rope.y_mid"]).max() for c in range(1, 11)}
    s = findings.SPREAD["rope_down"]
    assert min(up[c] / down[c] for c in up) > 1 + 5 * s  # up > down: 1.21 at the least
    assert down[1] > (1 + 5 * s) * down[10]  # down falls overall: 0.437 -> 0.350 m
    peaks = {d: [float(np.abs(r["rope.y_mid"]).max()) for r in runs.values()] for d, runs in refined5.items()}
    assert _spread(peaks["up"]) < 10 * findings.SPREAD["rope_up"], peaks
    assert 0.01 < _spread(peaks["down"]) < 1.5 * s, peaks  # down-5: not converged (2.9 %), held


def test_parametric_component_at_v_over_l_span_is_real_but_small(table2):
    """MODEL.md §10 (2): the rail's varying stiffness drives the rollers at v / l_span (2 Hz at 5 m/s).

    Without sway the cruise force is a clean 2.00 Hz line (the preload meeting
    bracket and mid-span in turn), but only ~1.5 N; with the sway it grows
    (the sway-driven force is modulated too) yet stays far below the
    sway-driven peak near 2/T1 = 0.5 Hz. So the paper's '2 Hz contact force'
    is present, and small while only the rollers touch.
    """
    f_param = 5.0 / P.l_span
    freq, still = findings.cruise_spectrum(es.simulate("up-5", es.Parameters(A_roof=0.0)))
    assert abs(freq[np.argmax(still)] - f_param) < 0.05  # the strongest line is v / l_span
    line_still = still.max()
    assert 0.2 < line_still < 5.0  # newtons: small against the 120 N preload
    freq, swayed = findings.cruise_spectrum(table2[(5, "up")])
    near = (freq > 0.9 * f_param) & (freq < 1.1 * f_param)
    line_sway = swayed[near].max()
    assert line_sway > 3 * line_still  # grows with the contact force
    top = freq > 0.3
    assert line_sway < 0.5 * swayed[top].max()
    assert abs(freq[top][np.argmax(swayed[top])] - 2 / P.T1) < 0.15


def test_peak_rope_amplitude_falls_with_speed_sharply_below_4_m_s_going_up(table2):
    """Peak rope midpoint falls with v_max going up, about 2.5x faster per m/s below 4 m/s than above; overall down."""
    up = np.array([np.abs(table2[(c, "up")]["rope.y_mid"]).max() for c in range(1, 11)])
    down = np.array([np.abs(table2[(c, "down")]["rope.y_mid"]).max() for c in range(1, 11)])
    assert np.all(np.diff(up) < 0.005)  # monotone within 5 mm
    assert up[0] > 1.35 * up[-1]
    slope_low = (up[0] - up[3]) / 3.0
    slope_high = (up[3] - up[-1]) / 6.0
    assert slope_low > 2.0 * slope_high
    assert down[0] > down[-1] and np.polyfit(np.arange(1, 11), down, 1)[0] < 0  # down: falls overall, fluctuating


def test_upward_travel_shakes_the_rope_more_than_downward(table2):
    """For every Table 2 case the peak rope midpoint going up exceeds going down."""
    for c in range(1, 11):
        assert np.abs(table2[(c, "up")]["rope.y_mid"]).max() > np.abs(table2[(c, "down")]["rope.y_mid"]).max(), c


def test_peak_contact_force_and_plate_displacement_versus_speed(table2):
    """Paper: both grow with v_max. Model: going up they grow from 1 to 3 m/s and then level off; going down they are
    set by the start in the upper shaft and barely depend on v_max: pinned (the position effect again).

    Convergence: the plate penetration converges (within findings.SPREAD['penetration'] = 2.1 %); the 20 Hz
    low-passed peak while moving and the plate impulse do not (up to 60 % and 45 %). The growth and the plateau
    hold under dt/2, 2N and 2 modes; 'flat going down' (within 15 %) holds at the defaults only (1.26 at dt/2):
    the slow test below holds both.
    """
    f_up = np.array([_moving_peak_force(table2[(c, "up")]) for c in range(1, 11)])
    f_down = np.array([_moving_peak_force(table2[(c, "down")]) for c in range(1, 11)])
    gap_up = np.array([_moving_min_gap(table2[(c, "up")]) for c in range(1, 11)])
    assert f_up[2] > 3 * f_up[0] and gap_up[2] < 3 * gap_up[0] < 0  # growth at low speed (gap more negative)
    assert f_up[3:].min() > 0.6 * f_up[3:].max()  # then a plateau, no steady growth
    assert f_down.max() < 1.15 * f_down.min()  # flat going down
    # the converging plate impulse of the up runs follows the same rise and plateau
    impulse_up = [sum(np.diff(table2[(c, "up")][f"plate.J_{s}"]).sum() for s in measures.SHOES) for c in range(1, 11)]
    assert impulse_up[2] > 3 * impulse_up[0]


# the report's verdict on each of the paper's findings, in the report's order: PASS where the tests above assert
# the finding, FAIL where they pin a departure (the README's findings table says why), N/A for Figure 8 without
# the OpenSees cross-check
EXPECTED_VERDICTS = [("8", "N/A"), ("8", "N/A"), ("9-11", "PASS"), ("9", "FAIL"), ("10", "PASS"), ("11", "PASS"),
                     ("9-11", "FAIL"), ("9-11", "FAIL"), ("12", "FAIL"), ("13", "PASS"), ("14", "PASS"),
                     ("14", "PASS"), ("14", "PASS"), ("15", "FAIL"), ("15", "FAIL"), ("15", "FAIL"), ("15", "FAIL"),
                     ("16", "PASS"), ("16", "FAIL"), ("17", "PASS"), ("17", "PASS"), ("17", "PASS"), ("18", "FAIL"),
                     ("18", "FAIL"), ("19", "FAIL"), ("19", "FAIL")]


def test_the_report_gives_the_verdicts_these_tests_assert_and_pin(parked, table2):
    """The report's findings (validation/findings.py, the same criteria) on the same runs: reproduced where the tests
    above assert, departures where they pin, each departure with its reason."""
    runs = dict(parked, **{f"table2-{c}-{d}": r for (c, d), r in table2.items()})
    runs["up-5"], runs["down-5"] = table2[(5, "up")], table2[(5, "down")]
    runs["up-5 without sway"] = es.simulate("up-5", es.Parameters(A_roof=0.0))
    rows = [dict(sweep.case_measures(table2[(c, d)]), experiment=f"table2-{c}-{d}") for c in range(1, 11)
            for d in ("up", "down")]
    found = findings.findings(runs, rows, None)
    assert [(f.figures, f.status) for f in found] == EXPECTED_VERDICTS
    assert all(f.reason for f in found if f.status != "PASS")



@pytest.mark.slow
def test_travel_findings_under_refinement(table2):
    """Every Table 2 run under dt/2, 2N and 2 modes (60 runs, ~3 min): the travel findings on the converging
    measures hold in every version; those on the low-passed peak and the impulse, which do not converge, are held
    as measured (docs/convergence.md): the growth and plateau hold, 'flat going down' widens to 1.26, and the
    report's Figure 18 verdict going up flips (rank correlation 0.66 at the defaults, 0.90 with 2N)."""
    from scipy import stats

    versions = {"default": {k: r for k, r in table2.items()}}
    for label in findings.REFINEMENTS:
        versions[label] = {k: es.simulate(f"table2-{k[0]}-{k[1]}", findings.refined_parameters(label, r.dt, r.params))
                           for k, r in table2.items()}
    rho_up, flat, peaks = {}, {}, {}
    for label, runs in versions.items():
        up = np.array([np.abs(runs[(c, "up")]["rope.y_mid"]).max() for c in range(1, 11)])
        down = np.array([np.abs(runs[(c, "down")]["rope.y_mid"]).max() for c in range(1, 11)])
        peaks[label] = (up, down)
        assert np.all(np.diff(up) < 0.005) and up[0] > 1.35 * up[-1], label
        assert (up[0] - up[3]) / 3.0 > 2.0 * (up[3] - up[-1]) / 6.0, label
        assert down[0] > down[-1] and np.polyfit(np.arange(1, 11), down, 1)[0] < 0, label
        assert np.all(up > down), label
        f_up = np.array([_moving_peak_force(runs[(c, "up")]) for c in range(1, 11)])
        f_down = np.array([_moving_peak_force(runs[(c, "down")]) for c in range(1, 11)])
        gap_up = np.array([_moving_min_gap(runs[(c, "up")]) for c in range(1, 11)])
        impulse_up = [sum(np.diff(runs[(c, "up")][f"plate.J_{s}"]).sum() for s in measures.SHOES) for c in range(1, 11)]
        assert f_up[2] > 3 * f_up[0] and gap_up[2] < 3 * gap_up[0] < 0, label
        assert f_up[3:].min() > 0.6 * f_up[3:].max(), label
        assert impulse_up[2] > 3 * impulse_up[0], label
        flat[label] = f_down.max() / f_down.min()
        rho_up[label] = float(stats.spearmanr(np.arange(1, 11), f_up)[0])
    assert max(_spread([peaks[k][0][c] for k in peaks]) for c in range(10)) < 10 * findings.SPREAD["rope_up"]
    assert max(_spread([peaks[k][1][c] for k in peaks]) for c in range(10)) < 1.5 * findings.SPREAD["rope_down"]
    assert flat["default"] < 1.15 and max(flat.values()) < 1.4, flat  # measured 1.05 / 1.26 / 1.23 / 1.06
    assert rho_up["default"] < findings.RANK_CORRELATION and 0.5 < min(rho_up.values()) and max(rho_up.values()) < 0.95, rho_up
