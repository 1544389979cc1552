"""Resonance maps (resonance.py): the reduced modal model against the full one, crossings, parking, the CLI."""
import numpy as np
import pytest

import elevator_sway as es
from elevator_sway import cli, linear, resonance

P = es.Parameters()


@pytest.mark.parametrize("l", [167.4, 86.4, 10.0])
def test_reduced_modes_match_full_model(l):
    """Rails condensed statically: the lowest rope/car frequencies equal the full model's within 0.2 %."""
    full = [m.frequency for m in linear.modal_analysis(linear.linear_model(P, l)) if m.rail < 0.5][:6]
    reduced = resonance.position_modes(P, l).frequency[:6]
    np.testing.assert_allclose(reduced, full, rtol=2e-3)


def test_modal_response_matches_state_space():
    """The modal frequency response equals python-control's evaluation of the full model (off resonance 0.5 %)."""
    l = 86.4
    pm = resonance.position_modes(P, l)
    ss = linear.linearize(P, l)
    for f in (0.2, 0.3, 0.8, 2.5):
        H = ss(2j * np.pi * f)
        for name in ("rope.y_mid", "car.a_y"):
            got = resonance.response_map([pm], [f], name)[0, 0]
            want = abs(H[linear.signal_index(linear.OUTPUT_NAMES, name), 0])
            assert abs(got / want - 1) < 0.005, (f, name, got, want)


def test_bottom_landing_resonance_found_and_moves_with_T1():
    """T1 = 4 s: mode 1 comes within 10 % of the building at the bottom landings; shorter T1 moves it up the shaft."""
    lengths = np.linspace(P.rope_length_min, P.rope_length_max, 200)
    freqs, _ = resonance.frequency_map(P, lengths, 3)
    zones = [c for c in resonance.crossings(P, lengths, freqs) if c["mode"] == 0]
    assert len(zones) == 1
    z = zones[0]
    assert z["from_landing"] == pytest.approx(1.0) and z["closest_landing"] == pytest.approx(1.0)
    assert 0.05 < z["detuning"] < 0.09  # 0.268 Hz against 0.25 Hz
    previous = 1.0
    for T1 in (3.6, 3.2, 2.8):
        p = P.replace(T1=T1)
        zone = [c for c in resonance.crossings(p, lengths, freqs) if c["mode"] == 0][0]
        assert zone["exact_landing"] is not None and zone["exact_landing"] > previous
        # independent check: the string's fundamental at that landing is 1/T1 (within the coupling shift)
        l_x = float(resonance.rope_length_of_landing(p, zone["exact_landing"]))
        from elevator_sway.rope import string_frequencies
        assert abs(string_frequencies(l_x, p.m_car, p.rho, p.g, 1)[0] * T1 - 1) < 0.01
        previous = zone["exact_landing"]


def test_safe_parking_avoids_the_resonant_bottom():
    """For T1 = 4 s the bottom landing's rope response is the largest; the calmest landings lie mid-shaft."""
    rows = resonance.safe_parking(P)
    by_landing = {r["landing"]: r for r in rows}
    assert max(rows, key=lambda r: r["rope_y_mid"])["landing"] == 1
    assert max(rows, key=lambda r: r["car_a_y"])["landing"] == P.n_landings  # the top follows the building most
    assert all(10 <= r["landing"] <= 45 for r in rows[:5])
    assert by_landing[1]["rank"] > 40 and by_landing[P.n_landings]["rank"] > 40
    assert sorted(r["rank"] for r in rows) == list(range(1, P.n_landings + 1))


def test_cli_modes_and_resonance_map(tmp_path, capsys):
    """`modes --l 167.4` prints the table; `resonance-map` writes every figure with its CSV."""
    assert cli.main(["modes", "--l", "167.4", "--count", "5", "--npz", str(tmp_path / "m.npz")]) == 0
    out = capsys.readouterr().out
    assert "0.268" in out and (tmp_path / "m.npz").exists()
    assert cli.main(["resonance-map", "--out", str(tmp_path / "r"), "--positions", "20", "--nfreq", "50"]) == 0
    files = {p.name for p in (tmp_path / "r").iterdir()}
    assert {"frequencies.png", "frequencies.csv", "crossings.csv", "response.png", "response_rope_y_mid.csv",
            "response_car_a_y.csv", "safe_parking.csv"} <= files
    rows = (tmp_path / "r" / "response_car_a_y.csv").read_text().splitlines()
    assert len(rows) == 21 and len(rows[0].split(",")) == 52
    assert cli.main(["modes"]) == 2  # neither --l nor --landing
