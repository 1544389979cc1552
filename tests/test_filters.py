"""filters.py: the zero-phase Butterworth low-pass against scipy.signal (butter + sosfiltfilt)."""
import numpy as np
import pytest
from scipy import signal

from elevator_sway import filters


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("cutoff,fs", [(20.0, 200.0), (5.0, 50.0), (1.0, 1000.0)])
def test_matches_scipy(order, cutoff, fs):
    x = np.random.default_rng(order).standard_normal(3000).cumsum()
    expected = signal.sosfiltfilt(signal.butter(order, cutoff, fs=fs, output="sos"), x)
    got = filters.lowpass_zero_phase(x, cutoff, fs, order=order)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_sections_have_scipys_poles_and_unit_dc_gain():
    sos = filters.butter_lowpass_sos(4, 20.0, 200.0)
    ref = signal.butter(4, 20.0, fs=200.0, output="sos")
    np.testing.assert_allclose(np.sort_complex(signal.sos2zpk(sos)[1]), np.sort_complex(signal.sos2zpk(ref)[1]),
                               atol=1e-12)
    dc = np.prod(sos[:, :3].sum(axis=1) / sos[:, 3:].sum(axis=1))
    assert dc == pytest.approx(1.0, abs=1e-12)


def test_constant_passes_and_high_frequency_is_removed():
    fs, n = 200.0, 4000
    t = np.arange(n) / fs
    assert np.allclose(filters.lowpass_zero_phase(np.full(n, 3.5), 20.0, fs), 3.5, atol=1e-12)
    fast = np.sin(2 * np.pi * 60.0 * t)  # 60 Hz through a 20 Hz 4th-order low-pass, twice: (20/60)^16
    assert np.abs(filters.lowpass_zero_phase(fast, 20.0, fs)[200:-200]).max() < 1e-5


def test_refuses_a_cutoff_at_nyquist_and_a_short_signal():
    with pytest.raises(ValueError, match="Nyquist"):
        filters.butter_lowpass_sos(4, 100.0, 200.0)
    with pytest.raises(ValueError, match="samples"):
        filters.sosfiltfilt(filters.butter_lowpass_sos(4, 20.0, 200.0), np.ones(10))
