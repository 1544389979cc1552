"""Ride quality of the car: ISO 8041 frequency weighting and the ISO 18738-1 peak-to-peak measures.

What is followed, and what not:

- The weighting is the ISO 8041 / ISO 2631-1 analogue definition: band limiting
  (2nd-order Butterworth high-pass f1 and low-pass f2), a-v transition
  (f3, f4, Q4) and upward step (f5, Q5, f6, Q6), gain K. Lateral car
  vibration uses Wd (f1 = 0.4 Hz, f2 = 100 Hz, f3 = f4 = 2 Hz, Q4 = 0.63).
  It is applied exactly in the frequency domain (FFT of the zero-padded
  record times H(j 2 pi f)), so there is no bilinear warping; the record's
  sampling must resolve the content (5 ms output: 100 Hz Nyquist, where Wd is
  already down to 0.013).
- ISO 18738-1 peak-to-peak: the record is cut into half-cycles at its zero
  crossings; a peak-to-peak value is the difference between the extreme of one
  half-cycle and the extreme of the next (opposite sign). The measures are the
  maximum peak-to-peak and A95, the peak-to-peak value that 95 % of them do
  not exceed. ISO 18738-1 evaluates lateral vibration over the constant-speed
  region of a run; :func:`ride_measures` takes the window as an argument
  (the cruise of a drive run, the whole record of a parked car). The
  standard's 10 Hz low-pass for the "max peak-to-peak" of vertical
  vibration and its instrument requirements are not modelled.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["WEIGHTINGS", "weighting_response", "weight", "peak_to_peak", "a95", "ride_measures", "MILLI_G"]

MILLI_G = 9.80665e-3
"""One milli-g in m/s2."""

WEIGHTINGS = {
    # name: (f1, Q1, f2, Q2, f3, f4, Q4, f5, Q5, f6, Q6, K)   (ISO 8041 table; inf = not present)
    "Wb": (0.4, 1 / math.sqrt(2), 100.0, 1 / math.sqrt(2), 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024),
    "Wc": (0.4, 1 / math.sqrt(2), 100.0, 1 / math.sqrt(2), 8.0, 8.0, 0.63, math.inf, 1, math.inf, 1, 1.0),
    "Wd": (0.4, 1 / math.sqrt(2), 100.0, 1 / math.sqrt(2), 2.0, 2.0, 0.63, math.inf, 1, math.inf, 1, 1.0),
    "We": (0.4, 1 / math.sqrt(2), 100.0, 1 / math.sqrt(2), 1.0, 1.0, 0.63, math.inf, 1, math.inf, 1, 1.0),
}
"""ISO 8041 parameters of the weightings used for whole-body vibration [Hz, -]."""


def weighting_response(f, name: str = "Wd") -> np.ndarray:
    """Complex frequency response H(j 2 pi f) of an ISO 8041 weighting at frequencies ``f`` [Hz]."""
    f1, q1, f2, q2, f3, f4, q4, f5, q5, f6, q6, K = WEIGHTINGS[name]
    s = 2j * np.pi * np.asarray(f, dtype=float)
    w1, w2, w3, w4 = (2 * np.pi * x for x in (f1, f2, f3, f4))
    high_pass = s**2 / (s**2 + s * w1 / q1 + w1**2)
    low_pass = w2**2 / (s**2 + s * w2 / q2 + w2**2)
    transition = (1 + s / w3) / (1 + s / (q4 * w4) + (s / w4) ** 2)
    if math.isinf(f5):
        step = 1.0
    else:
        w5, w6 = 2 * np.pi * f5, 2 * np.pi * f6
        step = (s**2 + s * w5 / q5 + w5**2) / (s**2 + s * w6 / q6 + w6**2)
    return K * high_pass * low_pass * transition * step


def weight(signal, fs: float, name: str = "Wd") -> np.ndarray:
    """The record ``signal`` (sampled at ``fs`` Hz) weighted by ``name``, same units and length.

    Exact in the frequency domain: FFT of the record zero-padded to at least
    twice its length, times H(j 2 pi f), inverse FFT.
    """
    x = np.asarray(signal, dtype=float)
    n = 1 << int(np.ceil(np.log2(max(2 * x.size, 2))))
    spectrum = np.fft.rfft(x - x.mean(), n)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    return np.fft.irfft(spectrum * weighting_response(f, name), n)[:x.size]


def peak_to_peak(signal) -> np.ndarray:
    """Peak-to-peak values of a record: |extreme of half-cycle k - extreme of half-cycle k+1| (units of the record)."""
    x = np.asarray(signal, dtype=float)
    sign = np.sign(x)
    nz = np.flatnonzero(sign != 0)
    if nz.size < 2:
        return np.zeros(0)
    x, sign = x[nz], sign[nz]
    edges = np.flatnonzero(np.diff(sign) != 0) + 1
    bounds = np.r_[0, edges, x.size]
    extremes = np.array([x[a:b][np.argmax(np.abs(x[a:b]))] for a, b in zip(bounds[:-1], bounds[1:])])
    # the first and last half-cycles are cut by the record's ends: keep only complete ones
    extremes = extremes[1:-1]
    return np.abs(np.diff(extremes))


def a95(values) -> float:
    """The value that 95 % of ``values`` do not exceed (ISO 18738-1 A95; 0 for no values)."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return 0.0
    k = max(int(math.ceil(0.95 * v.size)) - 1, 0)
    return float(v[k])


def ride_measures(t, a_y, window: tuple[float, float] | None = None, name: str = "Wd") -> dict[str, float]:
    """ISO 18738-1 lateral ride measures of the car acceleration ``a_y`` [m/s2] sampled at times ``t`` [s].

    Weighting over the whole record, evaluation over ``window`` (default all).
    Returns max peak-to-peak and A95 peak-to-peak, weighted (``*_Wd``) and
    unweighted, in m/s2 and milli-g.
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(a_y, dtype=float)
    fs = 1.0 / float(np.median(np.diff(t)))
    weighted = weight(a, fs, name)
    m = np.ones(t.size, bool) if window is None else (t >= window[0]) & (t <= window[1])
    out = {}
    for label, x in (("", a), (f"_{name}", weighted)):
        p2p = peak_to_peak(x[m])
        out[f"a_y_max_pp{label}"] = float(p2p.max()) if p2p.size else 0.0
        out[f"a_y_a95_pp{label}"] = a95(p2p)
    for key in list(out):
        out[key + "_mg"] = out[key] / MILLI_G
    return out
