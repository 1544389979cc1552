"""Where along the hoistway the rope and car resonate with the building: frequency maps, response maps, parking.

Built on :mod:`elevator_sway.linear`: at each car position the linear model is
reduced to the rope and car (rails condensed statically, their lowest mode is
26 Hz) and its undamped modes are found from the symmetric problem
K phi = w^2 M phi (the discrete rope and its coupling to the car are
conservative, so M K is symmetric to round-off). Frequency responses use these
modes with their modal damping (the diagonal of phi^T C phi), which is what
makes 200 positions x 400 frequencies take seconds.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import linear
from .parameters import Parameters

__all__ = ["PositionModes", "position_modes", "frequency_map", "crossings", "response_map", "safe_parking",
           "rope_length_of_landing", "landing_of_rope_length"]


@dataclass
class PositionModes:
    """Modes of the reduced rope-car model at one rope length.

    ``frequency`` [Hz], ``damping`` (modal damping ratio), ``shapes`` (mass-normalised, columns),
    ``share_rope``/``share_car_y``/``share_car_theta`` (kinetic-energy fractions), and the
    modal input/output matrices used by :func:`response_map`.
    """

    l: float
    frequency: np.ndarray
    damping: np.ndarray
    share_rope: np.ndarray
    share_car_y: np.ndarray
    share_car_theta: np.ndarray
    modal_input: np.ndarray     # (n_modes, n_inputs): phi^T M F (modal force per unit input)
    modal_disp: np.ndarray      # (n_outputs, n_modes): output per unit modal displacement
    modal_vel: np.ndarray       # (n_outputs, n_modes): output per unit modal velocity
    direct: np.ndarray          # (n_outputs, n_inputs): static feedthrough D
    input_rate: np.ndarray      # (n_modes, n_inputs): phi^T M G (modal force per unit input rate)


def rope_length_of_landing(params: Parameters, landing) -> np.ndarray:
    """Rope length [m] with the car at ``landing`` (1-based; fractional landings interpolate)."""
    return params.H - (np.asarray(landing, dtype=float) - 1) * params.storey_height - params.h_B - params.h_T


def landing_of_rope_length(params: Parameters, l) -> np.ndarray:
    """The (fractional) landing number at which the rope is ``l`` [m] long."""
    return 1 + (params.H - params.h_B - params.h_T - np.asarray(l, dtype=float)) / params.storey_height


def position_modes(params: Parameters, l: float) -> PositionModes:
    """Undamped modes and modal matrices of the reduced rope-car model at rope length ``l`` [m]."""
    red = linear.reduced_model(linear.second_order_model(params, l))
    model = red.info["model"]
    N = model.n_seg
    mass = np.r_[np.full(N - 1, model.rho * l / N), model.m_car, model.J_car]
    K = -(mass[:, None] * red.K)
    K = 0.5 * (K + K.T)
    C = -(mass[:, None] * red.C)
    s = 1.0 / np.sqrt(mass)
    w2, Q = np.linalg.eigh(s[:, None] * K * s[None, :])
    phi = s[:, None] * Q  # mass-normalised: phi^T M phi = I
    w = np.sqrt(np.clip(w2, 0.0, None))
    modal_c = (phi * (C @ phi)).sum(axis=0)
    zeta = np.where(w > 0, modal_c / (2 * np.maximum(w, 1e-12)), 0.0)
    ke = mass[:, None] * phi**2
    return PositionModes(
        l=l, frequency=w / (2 * np.pi), damping=zeta, share_rope=ke[:N - 1].sum(axis=0),
        share_car_y=ke[N - 1], share_car_theta=ke[N],
        modal_input=phi.T @ (mass[:, None] * red.F), modal_disp=red.Cx @ phi, modal_vel=red.Cv @ phi,
        direct=red.D, input_rate=phi.T @ (mass[:, None] * red.G))


def frequency_map(params: Parameters, rope_lengths, n_modes: int = 8) -> tuple[np.ndarray, list[PositionModes]]:
    """Lowest ``n_modes`` natural frequencies [Hz] at each rope length: array (len(rope_lengths), n_modes)."""
    with linear.single_blas_thread():
        per = [position_modes(params, float(l)) for l in rope_lengths]
    return np.array([pm.frequency[:n_modes] for pm in per]), per


def crossings(params: Parameters, rope_lengths, freqs: np.ndarray, band: float = 0.1) -> list[dict]:
    """Where a mode comes within +-``band`` of the building frequency 1/T1 along the hoistway.

    One dict per mode and contiguous zone: ``mode`` (0-based), ``from_landing``/``to_landing``
    (fractional landings of the zone), ``closest_landing`` and ``closest_rope_length`` [m] (where
    |f / f_b - 1| is smallest), ``detuning`` there (f / f_b - 1), and ``exact_landing`` where the
    frequency equals 1/T1 (linear interpolation; None if it only comes near).
    """
    f_b = 1.0 / params.T1
    ls = np.asarray(rope_lengths, dtype=float)
    landing = landing_of_rope_length(params, ls)
    out = []
    for k in range(freqs.shape[1]):
        ratio = freqs[:, k] / f_b - 1
        inside = np.abs(ratio) <= band
        edges = np.flatnonzero(np.diff(np.r_[0, inside.astype(int), 0]))
        for start, stop in zip(edges[::2], edges[1::2]):
            seg = np.arange(start, stop)
            best = seg[np.argmin(np.abs(ratio[seg]))]
            exact = None
            for i in seg[:-1]:
                if ratio[i] * ratio[i + 1] < 0:
                    frac = ratio[i] / (ratio[i] - ratio[i + 1])
                    exact = float(landing[i] + frac * (landing[i + 1] - landing[i]))
            out.append({"mode": k, "from_landing": float(landing[seg].min()), "to_landing": float(landing[seg].max()),
                        "closest_landing": float(landing[best]), "closest_rope_length": float(ls[best]),
                        "detuning": float(ratio[best]), "exact_landing": exact})
    return out


def response_map(per: list[PositionModes], freqs_hz, output: str, input_name: str = "building.y_roof"):
    """|output / input| over (position, frequency) from the modal models: array (len(per), len(freqs)).

    Units: output unit per input unit (m/m for rope.y_mid, (m/s2)/m for car.a_y).
    """
    o = linear.signal_index(linear.OUTPUT_NAMES, output)
    i = linear.signal_index(linear.INPUT_NAMES, input_name)
    s = 2j * np.pi * np.asarray(freqs_hz, dtype=float)
    out = np.empty((len(per), s.size))
    for p, pm in enumerate(per):
        w = 2 * np.pi * pm.frequency
        denom = s[None, :] ** 2 + 2 * pm.damping[:, None] * w[:, None] * s[None, :] + w[:, None] ** 2
        # modal coordinate q = (f + s g) / denom: f the modal force, g the modal roof-velocity coupling
        q = (pm.modal_input[:, i][:, None] + s[None, :] * pm.input_rate[:, i][:, None]) / denom
        y = pm.modal_disp[o] @ q + pm.modal_vel[o] @ (s[None, :] * q) + pm.direct[o, i]
        out[p] = np.abs(y)
    return out


def safe_parking(params: Parameters, T1: float | None = None) -> list[dict]:
    """Landings ranked by their steady response to a sine sway of period ``T1`` [s] (default params.T1).

    Each row: ``landing``, ``rope_length`` [m], ``rope_y_mid`` [m] and ``car_a_y`` [m/s2] for a
    sway of amplitude ``params.A_roof``, their ranks among the landings (1 = calmest) and
    ``rank``, the order by the worse of the two responses relative to their hoistway maxima.
    """
    p = params if T1 is None else params.replace(T1=T1)
    landings = np.arange(1, p.n_landings + 1)
    _, per = frequency_map(p, rope_length_of_landing(p, landings))
    f = np.array([1.0 / p.T1])
    rope_amp = p.A_roof * response_map(per, f, "rope.y_mid")[:, 0]
    acc_amp = p.A_roof * response_map(per, f, "car.a_y")[:, 0]
    score = np.maximum(rope_amp / rope_amp.max(), acc_amp / acc_amp.max())
    rank_rope = np.argsort(np.argsort(rope_amp)) + 1
    rank_car = np.argsort(np.argsort(acc_amp)) + 1
    rows = []
    for rank, k in enumerate(np.argsort(score, kind="stable"), start=1):
        rows.append({"rank": rank, "landing": int(landings[k]), "rope_length": float(per[k].l),
                     "rope_y_mid": float(rope_amp[k]), "car_a_y": float(acc_amp[k]),
                     "rank_rope": int(rank_rope[k]), "rank_car": int(rank_car[k]), "score": float(score[k])})
    return rows
