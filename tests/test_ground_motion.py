"""Ground-motion readers (PEER NGA .AT2, two-column CSV) and the seeded KT-CP synthetic motion."""
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.integrate import trapezoid
from scipy.signal import welch

from elevator_sway.ground_motion import (
    STANDARD_GRAVITY,
    GroundMotionError,
    kanai_tajimi_psd,
    read_at2,
    read_ground_csv,
    saragoni_hart_envelope,
    synthetic_ground_motion,
    trapezoid_envelope,
)

AT2 = """PEER NGA STRONG MOTION DATABASE RECORD
Imperial Valley-06, 10/15/1979, El Centro Array #6, 230
ACCELERATION TIME SERIES IN UNITS OF G
NPTS=    7, DT=   .0050 SEC
  .1234567E-02 -.2345678E-02  .3000000E-01 -.4500000E-01  .0000000E+00
 -.1000000E-03  .7654321E-02
"""
VALUES_G = [0.1234567e-02, -0.2345678e-02, 0.3e-01, -0.45e-01, 0.0, -0.1e-03, 0.7654321e-02]


def _write(tmp_path, text, name="rec.AT2"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_at2_read_back_exactly(tmp_path):
    gm = read_at2(_write(tmp_path, AT2))
    assert gm.npts == 7 and gm.dt == 0.005
    assert gm.title == "Imperial Valley-06, 10/15/1979, El Centro Array #6, 230"
    assert gm.source.endswith("rec.AT2") and gm.units == "m/s2" and gm.file_units == "g"
    assert_array_equal(gm.t, np.arange(7) * 0.005)
    assert_array_equal(gm.a, np.array(VALUES_G) * STANDARD_GRAVITY)
    assert gm.pga == pytest.approx(0.045 * 9.80665, rel=1e-15)


def test_at2_header_variants_scale_and_g(tmp_path):
    old = (AT2.replace("PEER NGA STRONG MOTION DATABASE RECORD", "PACIFIC ENGINEERING AND ANALYSIS STRONG-MOTION DATA")
           .replace("TIME SERIES", "TIME HISTORY").replace("NPTS=    7, DT=   .0050 SEC", "    7    .00500    NPTS, DT"))
    lower = AT2.replace("NPTS=    7, DT=   .0050 SEC", "npts=7 dt=0.005 sec")
    for text in (old, lower):
        gm = read_at2(_write(tmp_path, text), scale=2.0, g=9.81)
        assert gm.dt == 0.005 and gm.npts == 7
        assert_array_equal(gm.a, np.array(VALUES_G) * (9.81 * 2.0))


@pytest.mark.parametrize("edit, line, field", [
    (lambda s: "\n".join(s.splitlines()[:3]) + "\n", ":4:", "header is missing"),
    (lambda s: s.replace("DT=   .0050", "DT=   -.0050"), ":4:", "field 'DT' = '-.0050'"),
    (lambda s: s.replace("DT=   .0050", "DT=   0.0"), ":4:", "'DT'"),
    (lambda s: s.replace("DT=   .0050", "DT=   __import__('os')"), ":4:", "'NPTS' and 'DT'"),
    (lambda s: s.replace("NPTS=    7", "NPTS=    8"), ":6:", "'NPTS' = 8"),
    (lambda s: s.replace("NPTS=    7", "NPTS=    6"), ":6:", "field 2"),
    (lambda s: s.replace("-.2345678E-02", "-.23456x8E-02"), ":5:", "field 2 = '-.23456x8E-02' is not a number"),
    (lambda s: s.replace("-.2345678E-02", "nan"), ":5:", "field 2 = 'nan' is not a number"),
    (lambda s: s.replace("-.2345678E-02", "1e999"), ":5:", "field 2 = '1e999' is not finite"),
    (lambda s: s.replace("UNITS OF G", "UNITS OF CM/S/S"), ":3:", "'units'"),
    (lambda s: s.replace("ACCELERATION TIME SERIES", "VELOCITY TIME SERIES"), ":3:", "'units'"),
])
def test_at2_malformed_refused_with_line_and_field(tmp_path, edit, line, field):
    path = _write(tmp_path, edit(AT2))
    with pytest.raises(GroundMotionError) as err:
        read_at2(path)
    msg = str(err.value)
    assert str(path) + line in msg and field in msg, msg


def test_csv_m_s2_default_and_g_option(tmp_path):
    path = _write(tmp_path, "time,acceleration\n0.0,0.5\n0.01,-1.25\n0.02,2.0\n", "rec.csv")
    gm = read_ground_csv(path)
    assert_array_equal(gm.t, [0.0, 0.01, 0.02])
    assert_array_equal(gm.a, [0.5, -1.25, 2.0])
    assert gm.dt == pytest.approx(0.01) and gm.file_units == "m/s2"
    gm_g = read_ground_csv(path, units="g", scale=3.0)
    # standard gravity: the unit g of strong-motion data (not the elevator model's local Parameters.g)
    assert_array_equal(gm_g.a, np.array([0.5, -1.25, 2.0]) * (9.80665 * 3.0))
    no_header = _write(tmp_path, "0,1\n0.5,2\n2.0,3\n", "nh.csv")
    gm = read_ground_csv(no_header)
    assert gm.npts == 3 and gm.dt is None


@pytest.mark.parametrize("text, where", [
    ("time,a\n0,1\n0.1,2,3\n", ":3: 3 fields"),
    ("time,a\n0,1\n0.1,abc\n", ":3: field 'acceleration' = 'abc' is not a number"),
    ("time,a\n0,1\n0.1,1e400\n", ":3: field 'acceleration' = '1e400' is not finite"),
    ("time,a\n0,1\n0.1,2\n0.1,3\n", ":4: field 'time' = '0.1' does not increase"),
    ("time,a\n0,1\n", "needs at least two samples"),
])
def test_csv_malformed_refused(tmp_path, text, where):
    path = _write(tmp_path, text, "bad.csv")
    with pytest.raises(GroundMotionError, match=None) as err:
        read_ground_csv(path)
    assert where in str(err.value), str(err.value)


def test_bad_factors_refused(tmp_path):
    path = _write(tmp_path, AT2)
    for kw in ({"scale": 0.0}, {"scale": float("nan")}, {"g": -9.8}):
        with pytest.raises(GroundMotionError, match=next(iter(kw))):
            read_at2(path, **kw)
    with pytest.raises(GroundMotionError, match="units"):
        read_ground_csv(path, units="cm/s2")


def test_baseline_correction_zero_mean(tmp_path):
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.005, 0.02, 400))
    a = np.sin(3.0 * t) + 0.37
    path = tmp_path / "offset.csv"
    path.write_text("t,a\n" + "".join(f"{ti!r},{ai!r}\n" for ti, ai in zip(t.tolist(), a.tolist())))
    gm = read_ground_csv(path, baseline_correct=True, scale=2.0)
    # the time-weighted mean is zero: the final ground velocity (trapezoidal integral) vanishes
    assert abs(trapezoid(gm.a, gm.t)) < 1e-12
    assert_allclose(gm.a + gm.baseline, 2.0 * a, rtol=0, atol=1e-14)
    gm_at2 = read_at2(_write(tmp_path, AT2), baseline_correct=True)
    assert abs(trapezoid(gm_at2.a, gm_at2.t)) < 1e-15


def test_kt_cp_psd_closed_form():
    """kanai_tajimi_psd (|H(iw)|^2 of the filters) against the rational formula of Kanai-Tajimi x Clough-Penzien."""
    f = np.linspace(0.0, 3.0, 301)
    w, wg, wf, zg, zf, g0 = 2 * np.pi * f, 2 * np.pi / 3.0, 2 * np.pi / 25.0, 0.35, 0.5, 0.02
    kt = (wg**4 + 4 * zg**2 * wg**2 * w**2) / ((wg**2 - w**2) ** 2 + 4 * zg**2 * wg**2 * w**2)
    cp = w**4 / ((wf**2 - w**2) ** 2 + 4 * zf**2 * wf**2 * w**2)
    assert_allclose(kanai_tajimi_psd(f, g0, 3.0, 0.35, 25.0, 0.5), g0 * kt * cp, rtol=1e-12, atol=0)


def test_synthetic_psd_recovered_from_long_stationary_sample():
    """Welch PSD of 2^20 stationary samples (14.6 h at 0.05 s) against the target KT-CP PSD, in 8 log-spaced
    bands from 2 f_f to 4 f_g (f_f = 0.025 Hz, f_g = 0.25 Hz): within 10 % in each; a 15 % wrong site period fails."""
    T_g, dt, n, g0 = 4.0, 0.05, 2**20, 0.01
    gm = synthetic_ground_motion((n - 1) * dt, dt, T_g, seed=20261218, g0=g0, envelope=None)
    assert gm.npts == n
    f, p = welch(gm.a, fs=1 / dt, nperseg=2048)
    edges = np.geomspace(0.05, 1.0, 9)
    bands = [(f >= lo) & (f < hi) for lo, hi in zip(edges[:-1], edges[1:])]

    def ratios(T):
        G = kanai_tajimi_psd(f, g0, T, T_f=10 * T_g)
        return np.array([p[m].mean() / G[m].mean() for m in bands])

    assert np.all(np.abs(ratios(T_g) - 1) < 0.10), ratios(T_g)
    assert np.any(np.abs(ratios(1.15 * T_g) - 1) > 0.10)   # the check can tell the site period


def test_synthetic_seed_reproducible_and_pga():
    kw = dict(duration=120.0, dt=0.02, T_g=5.0, pga=1.5)
    a1 = synthetic_ground_motion(**kw, seed=3)
    a2 = synthetic_ground_motion(**kw, seed=3)
    a3 = synthetic_ground_motion(**kw, seed=np.random.default_rng(3))
    assert_array_equal(a1.a, a2.a)
    assert_array_equal(a1.a, a3.a)
    assert a1.a.tobytes() == a2.a.tobytes()
    assert not np.array_equal(a1.a, synthetic_ground_motion(**kw, seed=4).a)
    assert a1.pga == pytest.approx(1.5, rel=1e-14) and a1.npts == 6001 and a1.t[-1] == pytest.approx(120.0)
    trap = synthetic_ground_motion(**kw, seed=3, envelope="trapezoid")
    assert trap.a[0] == 0.0 and trap.a[-1] == 0.0


def test_envelopes():
    T = 100.0
    assert saragoni_hart_envelope(0.2 * T, T) == pytest.approx(1.0, rel=1e-12)
    assert saragoni_hart_envelope(T, T) == pytest.approx(0.05, rel=1e-12)
    t = np.linspace(0, T, 10001)
    assert np.max(saragoni_hart_envelope(t, T)) == pytest.approx(1.0, abs=1e-6)
    assert_allclose(trapezoid_envelope(np.array([-1, 5, 10, 30, 60, 80, 100, 120.0]), T),
                    [0, 0.5, 1, 1, 1, 0.5, 0, 0], atol=1e-15)


@pytest.mark.parametrize("kw, name", [
    (dict(seed=None), "seed"),
    (dict(seed=1.5), "seed"),
    (dict(pga=-1.0), "pga"),
    (dict(pga=1.0, g0=1.0), "exactly one"),
    (dict(T_g=0.0), "T_g"),
    (dict(dt=1.0), "dt"),
    (dict(T_f=2.0), "T_f"),
    (dict(zeta_g=float("nan")), "zeta_g"),
    (dict(envelope="boxcar"), "envelope"),
])
def test_synthetic_bad_parameters(kw, name):
    args = dict(duration=60.0, dt=0.02, T_g=4.0, seed=1, pga=1.0) | kw
    with pytest.raises(GroundMotionError, match=name):
        synthetic_ground_motion(**args)


# ---------------------------------------------------------------- wind (issue 17, second part)

def test_gust_spectra_closed_forms_and_unit_variance():
    """von Kármán and Davenport against their formulas written out, each of unit variance."""
    from elevator_sway.ground_motion import davenport_psd, von_karman_psd

    f = np.array([0.001, 0.01, 0.1, 1.0])
    U, L = 30.0, 300.0
    assert_allclose(von_karman_psd(f, U, L), 4 * L / U / (1 + 70.8 * (f * L / U) ** 2) ** (5 / 6), rtol=1e-14)
    x = 1200 * f / U
    assert_allclose(f * davenport_psd(f, U), 4 * x**2 / (1 + x**2) ** (4 / 3) / 6, rtol=1e-14)
    grid = np.geomspace(1e-7, 1e4, 400001)
    assert trapezoid(von_karman_psd(grid, U, L), grid) == pytest.approx(1.0, rel=2e-3)
    assert trapezoid(davenport_psd(grid, U), grid) == pytest.approx(1.0, rel=2e-3)
    assert davenport_psd(0.0, U) == 0.0


@pytest.mark.parametrize("spectrum", ["von-karman", "davenport"])
def test_wind_force_psd_and_roof_rms_recovered_from_a_long_sample(spectrum):
    """2^19 samples (7.3 h at 0.05 s): the Welch PSD of the force within 10 % of S_F in 8 log-spaced bands from
    0.01 Hz to 5 Hz, and the modal building's roof-acceleration RMS (after the first 300 s) within 10 % of the
    prescribed a_rms; a 25 % wrong mean speed fails the PSD check."""
    from elevator_sway.building import ModalSway
    from elevator_sway.ground_motion import synthetic_wind_force, wind_force_psd

    dt, n, a_rms, T1, zeta, M, U = 0.05, 2**19, 0.05, 4.0, 0.02, 2.0e7, 30.0
    w = synthetic_wind_force((n - 1) * dt, dt, U, seed=20261218, a_rms=a_rms, T1=T1, zeta=zeta, modal_mass=M,
                             spectrum=spectrum)
    assert w.t.size == n and abs(w.F.mean()) < 0.05 * w.info["sigma_F"]
    f, p = welch(w.F, fs=1 / dt, nperseg=4096)
    edges = np.geomspace(0.01, 5.0, 9)
    bands = [(f >= lo) & (f < hi) for lo, hi in zip(edges[:-1], edges[1:])]

    def ratios(speed):
        S = wind_force_psd(f, a_rms, T1, zeta, M, speed, spectrum=spectrum, f_max=0.5 / dt)
        return np.array([p[m].mean() / S[m].mean() for m in bands])

    assert np.all(np.abs(ratios(U) - 1) < 0.10), ratios(U)
    assert np.any(np.abs(ratios(1.25 * U) - 1) > 0.10)
    acc = ModalSway(wind_t=w.t, wind_force=w.F, T1=T1, zeta=zeta, modal_mass=M).acceleration(w.t)
    assert np.sqrt(np.mean(acc[w.t > 300.0] ** 2)) == pytest.approx(a_rms, rel=0.10)


def test_wind_seeded_and_bad_parameters_named():
    from elevator_sway.ground_motion import synthetic_wind_force

    kw = dict(duration=60.0, dt=0.05, U=25.0, a_rms=0.03, T1=5.0)
    a, b = synthetic_wind_force(**kw, seed=1), synthetic_wind_force(**kw, seed=1)
    assert a.F.tobytes() == b.F.tobytes() and not np.array_equal(a.F, synthetic_wind_force(**kw, seed=2).F)
    for bad, name in [(dict(a_rms=0.0), "a_rms"), (dict(U=-1.0), "U"), (dict(dt=0.5), "dt"),
                      (dict(spectrum="kaimal"), "spectrum"), (dict(seed=None), "seed")]:
        with pytest.raises(GroundMotionError, match=name):
            synthetic_wind_force(**{**kw, "seed": 1, **bad})
