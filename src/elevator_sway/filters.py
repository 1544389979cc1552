"""Zero-phase Butterworth low-pass filter with numpy and a compiled recursion (no scipy).

The converging force measures (:mod:`elevator_sway.measures`) low-pass every shoe's interval-mean force.
``scipy.signal`` gave the same result, but importing it costs more than the whole simulation of a short
run; these few lines compute what ``scipy.signal.butter(order, cutoff, fs=fs, output="sos")`` followed by
``scipy.signal.sosfiltfilt(sos, x)`` computes (odd extension of ``3 (2 n_sections + 1)`` samples at both
ends, steady-state initial conditions), which ``tests/test_filters.py`` checks against scipy.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["butter_lowpass_sos", "sosfilt", "sosfiltfilt", "lowpass_zero_phase"]


def butter_lowpass_sos(order: int, cutoff: float, fs: float) -> np.ndarray:
    """Second-order sections (n_sections, 6) [b0 b1 b2 1 a1 a2] of a digital Butterworth low-pass.

    ``cutoff`` [Hz] is the -3 dB frequency, ``fs`` [Hz] the sample rate; the analog prototype is prewarped
    and mapped by the bilinear transform. An odd order ends with a first-order section (b2 = a2 = 0).
    """
    if not 0.0 < cutoff < 0.5 * fs:
        raise ValueError(f"cutoff = {cutoff} Hz must lie in (0, {0.5 * fs:g}) Hz (the Nyquist frequency)")
    warped = 2.0 * fs * math.tan(math.pi * cutoff / fs)  # prewarped analog cutoff [rad/s]
    k = np.arange(order)
    poles_analog = warped * np.exp(1j * math.pi * (2 * k + order + 1) / (2 * order))
    poles = (2.0 * fs + poles_analog) / (2.0 * fs - poles_analog)  # bilinear transform; every zero at z = -1
    gain = float(np.real(np.prod(warped / (2.0 * fs - poles_analog))))  # unit gain at DC
    # one section per conjugate pair (and one for a real pole of an odd order)
    upper = sorted((p for p in poles if p.imag > 1e-12), key=lambda p: -abs(p))  # farthest from |z| = 1 first
    sections = [[1.0, 2.0, 1.0, 1.0, -2.0 * p.real, abs(p) ** 2] for p in upper]
    if order % 2:
        real = float(poles[np.argmin(np.abs(poles.imag))].real)
        sections.append([1.0, 1.0, 0.0, 1.0, -real, 0.0])
    sos = np.array(sections)
    sos[0, :3] *= gain
    return sos


def _section_zi(sos: np.ndarray) -> np.ndarray:
    """Initial states (n_sections, 2) for which a unit step input is the steady state (scipy's sosfilt_zi)."""
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for s, (b0, b1, b2, _, a1, a2) in enumerate(sos):
        # lfilter_zi of one section: (I - A) z = B with the transposed direct form II companion matrix
        A = np.array([[-a1, 1.0], [-a2, 0.0]])
        B = np.array([b1 - a1 * b0, b2 - a2 * b0])
        zi[s] = scale * np.linalg.solve(np.eye(2) - A, B)
        scale *= (b0 + b1 + b2) / (1.0 + a1 + a2)
    return zi


@njit(cache=True)
def sosfilt(sos, x, zi):
    """Filter ``x`` through the cascade ``sos`` from the section states ``zi`` (transposed direct form II)."""
    y = x.copy()
    z = zi.copy()
    for s in range(sos.shape[0]):
        b0, b1, b2, a1, a2 = sos[s, 0], sos[s, 1], sos[s, 2], sos[s, 4], sos[s, 5]
        z0, z1 = z[s, 0], z[s, 1]
        for i in range(y.size):
            xi = y[i]
            yi = b0 * xi + z0
            z0 = b1 * xi - a1 * yi + z1
            z1 = b2 * xi - a2 * yi
            y[i] = yi
    return y


def sosfiltfilt(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Forward-backward (zero-phase) filtering of ``x`` by ``sos``, padded by odd extension at both ends."""
    x = np.asarray(x, dtype=float)
    n_sections = sos.shape[0]
    trailing_zeros = min(int(np.sum(sos[:, 2] == 0)), int(np.sum(sos[:, 5] == 0)))
    pad = 3 * (2 * n_sections + 1 - trailing_zeros)
    if x.size <= pad:
        raise ValueError(f"the signal has {x.size} samples; zero-phase filtering needs more than {pad}")
    ext = np.concatenate([2 * x[0] - x[pad:0:-1], x, 2 * x[-1] - x[-2:-pad - 2:-1]])
    zi = _section_zi(sos)
    y = sosfilt(sos, ext, zi * ext[0])
    y = sosfilt(sos, y[::-1].copy(), zi * y[-1])[::-1]
    return y[pad:-pad].copy()


def lowpass_zero_phase(x: np.ndarray, cutoff: float, fs: float, order: int = 4) -> np.ndarray:
    """``x`` low-passed at ``cutoff`` [Hz] (sample rate ``fs`` [Hz]) by a zero-phase Butterworth of ``order``.

    Returns an array of the same length and unit as ``x``.
    """
    return sosfiltfilt(butter_lowpass_sos(order, cutoff, fs), x)
