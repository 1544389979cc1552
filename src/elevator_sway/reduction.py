"""Reduced-order models for controller design: modal truncation and balanced truncation, with their error.

The full linear model (:func:`elevator_sway.linear.linear_model`) has 954 states: 99 rope nodes, the car's
two degrees of freedom and 2 x 188 rail modes, each with its rate. A designer wants 10-40. Both methods report the
error they make.

- :func:`modal_truncation` (no extra dependency): the eigenvectors of A diagonalise the model; each
  mode (a complex pair, 2 states, or a real mode, 1 state) adds ``R / (s - lambda)`` to the response. The
  modes that matter least over the design band are dropped and their static part ``-R / lambda`` is added
  to D (static correction, exact at s = 0), so what is lost is only their dynamic part
  ``R s / (lambda (s - lambda))``. A mode's *dominance* is the peak of that part over the band relative to
  each channel's peak, and the modes of largest dominance are kept. The kept pairs are written in real
  2 x 2 blocks (state names ``m<k>_re``, ``m<k>_im``, sorted by frequency).
- :func:`balanced_truncation` (python-control's ``balred``, which needs slycot: ``pip install
  'elevator-sway[control]'``): the modes above ``prereduce_factor`` x the band's top are first condensed by
  modal truncation (a balanced realisation of 954 states whose rail modes reach kHz is badly conditioned),
  the design channels are scaled to unit peak, and ``balred`` truncates (``matchdc``: DC gain kept). Its
  error bound is twice the sum of the dropped Hankel singular values (in the scaled units). The result
  holds the design channels only.
  The rope and car modes are lightly damped (about 1 %) and many lie in the band (20 below 5 Hz with the car
  at the bottom landing): their Hankel singular values are nearly equal, so balanced truncation cannot drop
  any of them cheaply, and modal truncation is the better default here (see docs/control.md).

The *error* of a reduced model is measured per channel (input -> output) on a fine logarithmic grid over
the band, with every in-band natural frequency inserted so that no resonance peak is missed:
``max_f |H_r - H| / max_f |H|``, the band-limited H-infinity error relative to the channel's peak.
"""
from __future__ import annotations

import numpy as np

from . import linear
from .linear import INPUT_NAMES, OUTPUT_NAMES, LinearModel

__all__ = ["DESIGN_INPUTS", "DESIGN_OUTPUTS", "DEFAULT_BAND", "modal_truncation", "balanced_truncation", "reduce",
           "response_error", "band_grid", "METHODS"]

DESIGN_INPUTS = ("building_y_roof", "actuator_F", "actuator_M")
"""Inputs whose responses the reduction preserves by default (python-control names)."""
DESIGN_OUTPUTS = ("rope_y_mid", "car_y", "car_theta", "car_a_y")
"""Outputs whose responses the reduction preserves by default."""
DEFAULT_BAND = (0.05, 5.0)
"""Design band [Hz]: the building's sway (0.1-0.5 Hz) up to the car's rocking and the rope's harmonics."""
METHODS = ("modal", "balanced")


def band_grid(band, n: int = 2000, extra=()) -> np.ndarray:
    """A logarithmic grid over ``band`` [Hz] with ``n`` points plus the frequencies ``extra`` that fall in it [Hz]."""
    lo, hi = band
    f = np.geomspace(lo, hi, n)
    extra = np.asarray(extra, dtype=float)
    return np.unique(np.concatenate([f, extra[(extra > lo) & (extra < hi)]]))


def _channels(inputs, outputs) -> tuple[list[int], list[int]]:
    return ([linear.signal_index(INPUT_NAMES, n) for n in inputs],
            [linear.signal_index(OUTPUT_NAMES, n) for n in outputs])


def _modal_response(lam, Bm, Cm, D, f) -> np.ndarray:
    """Frequency response (outputs, inputs, len(f)) at ``f`` [Hz] of the modes lam with rows Bm and columns Cm."""
    s = 2j * np.pi * np.asarray(f)
    return np.einsum("ok,kf,ki->oif", Cm, 1.0 / (s[None, :] - lam[:, None]), Bm) + D[:, :, None]


def _response(A, B, C, D, f) -> np.ndarray:
    """Frequency response (outputs, inputs, len(f)) of a dense model at frequencies ``f`` [Hz]."""
    lam, V = np.linalg.eig(A)
    return _modal_response(lam, np.linalg.solve(V, B), C @ V, D, f)


def response_error(full: LinearModel, reduced: LinearModel, band=DEFAULT_BAND, inputs=DESIGN_INPUTS,
                   outputs=DESIGN_OUTPUTS, n_freq: int = 2000, _modal=None) -> dict:
    """The reduced model's frequency-response error against the full model over ``band`` [Hz].

    Returns a dict: ``error`` (outputs x inputs array of max_f |H_r - H| / max_f |H|, dimensionless),
    ``max`` (its largest entry), ``channels`` (the (output, input) names) and ``frequencies`` (the grid [Hz];
    it holds every natural frequency of the full model inside the band).
    """
    lam, Bm, Cm = _modal if _modal is not None else _modal_parts(full)
    f = band_grid(band, n_freq, np.abs(lam) / (2 * np.pi))
    i, o = _channels(inputs, outputs)
    H = _modal_response(lam, Bm[:, i], Cm[o], full.D[np.ix_(o, i)], f)
    i, o = ([reduced.input_names.index(n) for n in inputs], [reduced.output_names.index(n) for n in outputs])
    Hr = _response(reduced.A, reduced.B[:, i], reduced.C[o], reduced.D[np.ix_(o, i)], f)
    err = np.abs(Hr - H).max(axis=2) / np.abs(H).max(axis=2)
    return {"error": err, "max": float(err.max()), "channels": (list(outputs), list(inputs)), "frequencies": f}


def _modal_parts(lin: LinearModel):
    """Eigenvalues [1/s], modal input rows and output columns of the full model (all inputs and outputs).

    On one BLAS thread (:func:`elevator_sway.linear.single_blas_thread`).
    """
    with linear.single_blas_thread():
        lam, V = np.linalg.eig(lin.A)
        return lam, np.linalg.solve(V, lin.B), lin.C @ V


def _groups(lam: np.ndarray) -> list[np.ndarray]:
    """Indices of each mode: a complex pair (its upper member first) or a real mode."""
    upper = np.flatnonzero(lam.imag > 0)
    real = np.flatnonzero(lam.imag == 0)
    groups = []
    taken = np.zeros(lam.size, dtype=bool)
    for k in upper:
        cand = np.flatnonzero(~taken & (lam.imag < 0))
        j = cand[np.argmin(np.abs(lam[cand] - np.conj(lam[k])))]
        taken[j] = True
        groups.append(np.array([k, j]))
    groups += [np.array([k]) for k in real]
    return groups


def _real_blocks(lam, Bm, Cm, groups):
    """A, B, C of the kept modes in real form: a pair z (z' = lambda z + b u, y = 2 Re(c z)) as x = (Re z, Im z)."""
    n = sum(g.size for g in groups)
    A = np.zeros((n, n))
    B = np.zeros((n, Bm.shape[1]))
    C = np.zeros((Cm.shape[0], n))
    at = 0
    for g in groups:
        k = g[0]
        if g.size == 2:
            a, b = lam[k].real, lam[k].imag
            A[at:at + 2, at:at + 2] = [[a, -b], [b, a]]
            B[at], B[at + 1] = Bm[k].real, Bm[k].imag
            C[:, at], C[:, at + 1] = 2 * Cm[:, k].real, -2 * Cm[:, k].imag
        else:
            A[at, at] = lam[k].real
            B[at], C[:, at] = Bm[k].real, Cm[:, k].real
        at += g.size
    return A, B, C


def _static_correction(lam, Bm, Cm, dropped) -> np.ndarray:
    """The dropped modes' static response -sum R / lambda (outputs x inputs), real."""
    if not len(dropped):
        return np.zeros((Cm.shape[0], Bm.shape[1]))
    return -(Cm[:, dropped] @ (Bm[dropped] / lam[dropped, None])).real


def _modal_model(lin: LinearModel, groups, lam, Bm, Cm, info: dict) -> LinearModel:
    groups = sorted(groups, key=lambda g: abs(lam[g[0]]))
    kept = np.concatenate(groups) if groups else np.zeros(0, dtype=int)
    dropped = np.setdiff1d(np.arange(lam.size), kept)
    A, B, C = _real_blocks(lam, Bm, Cm, groups)
    D = lin.D + _static_correction(lam, Bm, Cm, dropped)
    info = dict(info, projection=lambda: _projection(lin, lam, groups))
    names = []
    for k, g in enumerate(groups, start=1):
        names += [f"m{k}_re", f"m{k}_im"] if g.size == 2 else [f"m{k}"]
    freqs = [float(abs(lam[g[0]]) / (2 * np.pi)) for g in groups]
    return LinearModel(A, B, C, D, names, list(lin.input_names), list(lin.output_names),
                       dict(lin.info, reduction=dict(info, mode_frequencies=freqs)))


def _projection(lin: LinearModel, lam, groups) -> np.ndarray:
    """The rows that map the full model's state onto the kept modes' real coordinates (x_r = Pi x).

    The left eigenvectors come from the same one-thread LAPACK call as ``lam`` (deterministic), so the
    mode indices of ``groups`` hold; the check below guards that.
    """
    with linear.single_blas_thread():
        lam_full, V = np.linalg.eig(lin.A)
        left = np.linalg.inv(V)
    rows = []
    for g in groups:
        k = g[0]
        if not np.isclose(lam_full[k], lam[k], rtol=1e-9, atol=1e-12):
            raise RuntimeError("the eigen-decomposition changed between calls: cannot map the modes")
        rows += [left[k].real, left[k].imag] if g.size == 2 else [left[k].real]
    return np.array(rows)


def modal_truncation(lin: LinearModel, n_states: int | None = None, band=DEFAULT_BAND, inputs=DESIGN_INPUTS,
                     outputs=DESIGN_OUTPUTS, tol: float | None = None) -> LinearModel:
    """Keep the ``n_states`` states of the modes that matter most over ``band`` [Hz]; the rest statically.

    Parameters
    ----------
    lin : LinearModel
        The full model (:func:`elevator_sway.linear.linear_model`).
    n_states : int, optional
        States to keep (>= 1); a complex mode takes 2, so an odd count leaves one state unused unless a real
        mode fits.
    tol : float, optional
        Instead of ``n_states``: the smallest model (in the dominance order) whose error
        (:func:`response_error`, largest channel) is at most ``tol`` [-] (a relative error, e.g. 0.02 for 2 %).
    band : (float, float)
        Design band [Hz] over which the dominance and the error are measured.
    inputs, outputs : sequence of str
        The channels whose responses are preserved (python-control names); the reduced model keeps all.

    Returns
    -------
    LinearModel
        A, B, C, D with the kept modes in real 2 x 2 blocks (states ``m1_re``, ``m1_im``, ... by frequency),
        the same inputs, outputs and units as ``lin``; ``info['reduction']`` holds the method, the kept mode
        frequencies [Hz], the measured error (:func:`response_error`) and ``projection()``, which returns
        the matrix Pi that maps a state of the full model onto the reduced one (x_r = Pi x), e.g. to apply a
        gain designed on the reduced model to the full state.
    """
    if (n_states is None) == (tol is None):
        raise ValueError("give exactly one of n_states or tol")
    if tol is not None and not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol = {tol!r} must be > 0 (a relative error, e.g. 0.02)")
    _check(lin, n_states if n_states is not None else 1, band)
    i, o = _channels(inputs, outputs)
    lam, Bm, Cm = _modal_parts(lin)
    groups = _groups(lam)
    f = band_grid(band, 600, np.abs(lam) / (2 * np.pi))
    s = 2j * np.pi * f
    peak = np.abs(_modal_response(lam, Bm[:, i], Cm[o], lin.D[np.ix_(o, i)], f)).max(axis=2)  # (outputs, inputs)
    # each mode's dynamic part R s / (lambda (s - lambda)): the part that the static correction does not keep
    dominance = np.empty(len(groups))
    for start in range(0, len(groups), 64):  # blocks of modes keep (outputs, inputs, freqs, modes) small
        block = groups[start:start + 64]
        part = 0.0
        for member in range(2):  # a pair's two conjugate members, or a real mode once
            k = np.array([g[min(member, g.size - 1)] for g in block])
            on = np.array([member < g.size for g in block], dtype=float)
            dyn = s[:, None] / (lam[k][None, :] * (s[:, None] - lam[k][None, :])) * on[None, :]  # (freqs, modes)
            R = Cm[o][:, k][:, None, :] * Bm[k][:, i].T[None, :, :]  # (outputs, inputs, modes)
            part = part + R[:, :, None, :] * dyn[None, None]
        dominance[start:start + 64] = (np.abs(part).max(axis=2) / peak[:, :, None]).max(axis=(0, 1))
    order = [groups[n] for n in np.argsort(-dominance, kind="stable")]

    def build(limit: int) -> LinearModel:
        kept, used = [], 0
        for g in order:
            if used + g.size <= limit:
                kept.append(g)
                used += g.size
        red = _modal_model(lin, kept, lam, Bm, Cm, {"method": "modal", "band": tuple(band), "n_states": used})
        red.info["reduction"]["error"] = response_error(lin, red, band, inputs, outputs, _modal=(lam, Bm, Cm))
        return red

    if n_states is not None:
        return build(n_states)
    lo, hi = 1, lin.A.shape[0] - 1  # the smallest model within tol: bisect on the state count
    best = build(hi)
    while lo < hi:
        mid = (lo + hi) // 2
        red = build(mid)
        if red.info["reduction"]["error"]["max"] <= tol:
            best, hi = red, red.A.shape[0]
        else:
            lo = mid + 1
    return best


def balanced_truncation(lin: LinearModel, n_states: int, band=DEFAULT_BAND, inputs=DESIGN_INPUTS,
                        outputs=DESIGN_OUTPUTS, prereduce_factor: float = 2.0) -> LinearModel:
    """Balanced truncation (python-control ``balred``, DC gain matched) of the design channels.

    Parameters as :func:`modal_truncation`; ``prereduce_factor``: the modes above this multiple of the band's
    top frequency are first condensed statically (a balanced realisation of all 954 states, whose rail modes
    reach kHz, is badly conditioned, and their large Hankel singular values in ``car_a_y`` would crowd out
    the band).

    Returns
    -------
    LinearModel
        States ``x1`` ... ``x<n_states>`` (balanced coordinates) with the inputs ``inputs`` and outputs
        ``outputs`` only (balancing weighs the channels it is given); ``info['reduction']`` holds the measured
        error, the pre-reduction's state count, the Hankel singular values and the bound
        ``2 sum(dropped hsv)`` on the pre-reduced model (channels scaled to unit peak, so it compares with the
        error).

    Raises
    ------
    elevator_sway.extras.MissingExtra
        If slycot is missing (``pip install 'elevator-sway[control]'``).
    """
    import control

    from .extras import require

    require("slycot", command="balanced truncation")
    _check(lin, n_states, band)
    i, o = _channels(inputs, outputs)
    lam, Bm, Cm = _modal_parts(lin)
    groups = [g for g in _groups(lam) if abs(lam[g[0]]) / (2 * np.pi) <= prereduce_factor * band[1]]
    pre = _modal_model(lin, groups, lam, Bm, Cm, {})
    if n_states >= pre.A.shape[0]:
        raise ValueError(f"n_states = {n_states}: the pre-reduced model has only {pre.A.shape[0]} states "
                         f"(modes up to {prereduce_factor:g} x {band[1]:g} Hz); ask for fewer")
    f = band_grid(band, 600, np.abs(lam) / (2 * np.pi))
    peak = np.abs(_modal_response(lam, Bm[:, i], Cm[o], lin.D[np.ix_(o, i)], f)).max(axis=2)
    so = 1.0 / peak.max(axis=1)  # each output to unit peak, then each input
    si = 1.0 / (peak * so[:, None]).max(axis=0)
    scaled = control.ss(pre.A, pre.B[:, i] * si[None, :], pre.C[o] * so[:, None],
                        pre.D[np.ix_(o, i)] * so[:, None] * si[None, :])
    hsv = np.asarray(control.hsvd(scaled))
    r = control.balred(scaled, n_states, method="matchdc")
    info = {"method": "balanced", "band": tuple(band), "n_states": n_states, "prereduced_states": pre.A.shape[0],
            "hsv": hsv, "bound": float(2 * hsv[n_states:].sum())}
    red = LinearModel(r.A, r.B / si[None, :], r.C / so[:, None], r.D / so[:, None] / si[None, :],
                      [f"x{k}" for k in range(1, n_states + 1)], list(inputs), list(outputs),
                      dict(lin.info, reduction=info))
    info["error"] = response_error(lin, red, band, inputs, outputs, _modal=(lam, Bm, Cm))
    return red


def reduce(lin: LinearModel, n_states: int | None = None, method: str = "modal", **kwargs) -> LinearModel:
    """A reduced model by :func:`modal_truncation` or :func:`balanced_truncation`.

    Parameters
    ----------
    lin : LinearModel
        The full model (:func:`elevator_sway.linear.linear_model`).
    n_states : int, optional
        States to keep (modal truncation may take ``tol=`` instead).
    method : {"modal", "balanced"}
        Which truncation.
    **kwargs
        Passed on: ``band`` [Hz], ``inputs``, ``outputs``, and ``tol`` [-] for the modal one.

    Returns
    -------
    LinearModel
        The reduced model, with ``info['reduction']`` (see the two methods).
    """
    if method == "modal":
        return modal_truncation(lin, n_states, **kwargs)
    if method == "balanced":
        return balanced_truncation(lin, n_states, **kwargs)
    raise ValueError(f"method = {method!r}: must be one of {', '.join(METHODS)}")


def _check(lin: LinearModel, n_states: int, band) -> None:
    n = lin.A.shape[0]
    if not (isinstance(n_states, (int, np.integer)) and 1 <= n_states < n):
        raise ValueError(f"n_states = {n_states!r} must be an integer in [1, {n - 1}] (the full model has {n})")
    lo, hi = band
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise ValueError(f"band = {band!r} Hz must be (low, high) with 0 < low < high")
