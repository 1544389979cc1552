"""Ride quality (ride.py): ISO 8041 weightings against the standard's values, peak-to-peak and A95 on known signals."""
import numpy as np
import pytest

from elevator_sway import ride

# ISO 8041 gives the value of each weighting at its reference frequency 100 rad/s (15.915 Hz)
REFERENCE = {"Wb": 0.8126, "Wc": 0.5145, "Wd": 0.1261, "We": 0.06287}


@pytest.mark.parametrize("name", list(REFERENCE))
def test_weighting_at_the_reference_frequency(name):
    """|W(j 100 rad/s)| equals the ISO 8041 reference value (4 significant digits)."""
    assert abs(ride.weighting_response(100 / (2 * np.pi), name)) == pytest.approx(REFERENCE[name], rel=5e-4)


def test_wd_shape():
    """Wd: ~1 on its plateau (0.5-2 Hz), -6 dB/octave above 2 Hz (acceleration to velocity), high-pass below 0.4 Hz."""
    H = lambda f: abs(ride.weighting_response(f, "Wd"))  # noqa: E731
    assert 0.85 < H(0.5) < 1.02 and 0.98 < H(1.0) < 1.03 and 0.85 < H(2.0) < 0.95
    assert H(16.0) / H(8.0) == pytest.approx(0.5, rel=0.02)  # one octave, half the weight
    assert H(0.05) < 0.02 and H(0.1) / H(0.05) == pytest.approx(4.0, rel=0.05)  # second-order high-pass
    # ISO 2631-1 tabulates Wd = 1.011 at 1 Hz, 0.890 at 2 Hz, 0.512 at 4 Hz, 0.253 at 8 Hz
    for f, w in ((1.0, 1.011), (2.0, 0.890), (4.0, 0.512), (8.0, 0.253)):
        assert H(f) == pytest.approx(w, rel=0.01)


def test_time_domain_weighting_of_a_sine():
    """Weighting a steady 4 Hz sine scales it by |Wd(4 Hz)| (the frequency-domain filter is exact)."""
    fs, f = 200.0, 4.0
    t = np.arange(0, 40, 1 / fs)
    y = ride.weight(np.sin(2 * np.pi * f * t), fs, "Wd")
    steady = y[(t > 10) & (t < 30)]
    assert 0.5 * (steady.max() - steady.min()) == pytest.approx(abs(ride.weighting_response(f, "Wd")), rel=2e-3)


def test_peak_to_peak_and_a95_on_known_signals():
    """A sine of amplitude A gives peak-to-peak 2A everywhere; half-cycles of amplitudes 1..100 give A95 = 189."""
    t = np.linspace(0, 10, 10001)
    p2p = ride.peak_to_peak(0.3 * np.sin(2 * np.pi * 1.3 * t + 0.2))
    assert p2p.size > 20 and np.allclose(p2p, 0.6, rtol=1e-4)
    assert ride.a95(p2p) == pytest.approx(0.6, rel=1e-4)
    # half-cycles k = 1 ... 101 of alternating sign and amplitude k: peak-to-peak between neighbours = 2k + 1
    half = [(-1) ** k * k * np.sin(np.linspace(0, np.pi, 41)[1:-1]) for k in range(1, 102)]
    x = np.concatenate(half)
    values = ride.peak_to_peak(x)  # the first and last half-cycles are dropped: 2k + 1 for k = 2 ... 99
    np.testing.assert_allclose(values, 2 * np.arange(2, 100) + 1)
    v = 2 * np.arange(2, 100) + 1
    assert ride.a95(values) == np.sort(v)[int(np.ceil(0.95 * v.size)) - 1]  # 95 % of values at or below it
    assert np.mean(values <= ride.a95(values)) >= 0.95


def test_ride_measures_units():
    """ride_measures reports weighted and unweighted max and A95 peak-to-peak in m/s2 and milli-g."""
    t = np.arange(0, 30, 0.005)
    m = ride.ride_measures(t, 0.05 * np.sin(2 * np.pi * 1.0 * t), window=(5, 25))
    assert m["a_y_a95_pp"] == pytest.approx(0.1, rel=1e-3)
    assert m["a_y_a95_pp_Wd"] == pytest.approx(0.1 * abs(ride.weighting_response(1.0, "Wd")), rel=5e-3)
    assert m["a_y_max_pp_mg"] == pytest.approx(m["a_y_max_pp"] / 9.80665e-3)
