"""Tests of the guide-rail model (MODEL.md §6): rail.py.

The reference for the static checks is a direct finite-element solve written
here from scratch (own Hermite beam assembly with scipy.sparse, 16 elements per
span, bracket springs, free ends), independent of rail.beam_matrices.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from numpy.testing import assert_allclose

from elevator_sway import rail
from elevator_sway.building import mode_shape
from elevator_sway.parameters import Parameters

SHOE_HEIGHTS = (0.0, 1.0, 3.6, 165.6, 167.4)  # lower/upper shoes at the bottom landing, upper shoes near the top


# ---------------------------------------------------------------- independent direct FE reference
def _brackets(p: Parameters) -> np.ndarray:
    """Bracket heights, ascending, from MODEL.md §6: z_j = H - (j - 1) l_r, j = 1 ... floor(H / l_r) + 1."""
    n_b = int(p.H // p.l_span) + 1
    return np.sort(p.H - p.l_span * np.arange(n_b))


def _reference_mesh(p: Parameters, extra=(), per_span=16) -> np.ndarray:
    zb = _brackets(p)
    pieces = [np.linspace(0.0, zb[0], max(2, math.ceil(per_span * zb[0] / p.l_span)) + 1)]
    pieces += [np.linspace(a, b, per_span + 1) for a, b in zip(zb[:-1], zb[1:], strict=True)]
    z = np.sort(np.concatenate(pieces + [np.atleast_1d(np.asarray(extra, dtype=float))]))
    return z[np.concatenate([[True], np.diff(z) > 1e-9])]


def _reference_stiffness(p: Parameters, z: np.ndarray) -> sps.csc_matrix:
    """Hermite beam stiffness (w, w' per node) with the bracket springs on w, free ends."""
    EI = p.E_rail * p.I_rail
    L = np.diff(z)
    # element stiffness in the DOF order (w_a, w'_a, w_b, w'_b)
    base = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], dtype=float)
    powers = np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]])  # factor L^powers
    ke = EI * base[None] * L[:, None, None] ** (powers[None] - 3)
    dofs = 2 * np.arange(L.size)[:, None] + np.arange(4)[None, :]
    rows = np.repeat(dofs, 4, axis=1).ravel()
    cols = np.tile(dofs, (1, 4)).ravel()
    zb = _brackets(p)
    ib = np.array([int(np.argmin(np.abs(z - zz))) for zz in zb])
    assert np.max(np.abs(z[ib] - zb)) < 1e-9
    rows = np.concatenate([rows, 2 * ib])
    cols = np.concatenate([cols, 2 * ib])
    vals = np.concatenate([ke.ravel(), np.full(ib.size, p.k_b)])
    n = 2 * z.size
    return sps.csc_matrix((vals, (rows, cols)), shape=(n, n))


def _reference_mass(p: Parameters, z: np.ndarray) -> sps.csc_matrix:
    """Consistent Hermite mass matrix of the rail (rho_r per metre)."""
    L = np.diff(z)
    base = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22], [-13, -3, -22, 4]], dtype=float)
    powers = np.array([[0, 1, 0, 1], [1, 2, 1, 2], [0, 1, 0, 1], [1, 2, 1, 2]])
    me = p.rho_rail / 420 * base[None] * L[:, None, None] ** (powers[None] + 1)
    dofs = 2 * np.arange(L.size)[:, None] + np.arange(4)[None, :]
    n = 2 * z.size
    return sps.csc_matrix((me.ravel(), (np.repeat(dofs, 4, axis=1).ravel(), np.tile(dofs, (1, 4)).ravel())),
                          shape=(n, n))


def _reference_flexibility(p: Parameters, load_z: float, eval_z) -> np.ndarray:
    """Deflection at eval_z [m/N] under a unit point load at load_z, direct sparse solve K w = f."""
    eval_z = np.atleast_1d(np.asarray(eval_z, dtype=float))
    z = _reference_mesh(p, np.concatenate([[load_z], eval_z]))
    K = _reference_stiffness(p, z)
    f = np.zeros(2 * z.size)
    f[2 * int(np.argmin(np.abs(z - load_z)))] = 1.0
    w = spla.spsolve(K, f)
    return np.array([w[2 * int(np.argmin(np.abs(z - ze)))] for ze in eval_z])


@pytest.fixture(scope="module")
def default_model():
    return rail.rail_model(Parameters())


# ---------------------------------------------------------------- 1. geometry
def test_rail_geometry():
    """69 brackets (top at the roof, lowest at 1.0 m); every bracket is a mesh node; the mesh spans [0, H]."""
    p = Parameters()
    zb = rail.bracket_heights(p.H, p.l_span)
    assert zb.size == 69
    assert zb[0] == pytest.approx(171.0, abs=1e-12)
    assert zb.min() == pytest.approx(1.0, abs=1e-9)
    assert_allclose(np.sort(zb), _brackets(p), atol=1e-9)
    for eps in (1, 2, 4, 8):
        z = rail.rail_mesh(p.H, p.l_span, eps)
        assert z[0] == 0.0 and z[-1] == pytest.approx(p.H, abs=1e-12)
        assert np.all(np.diff(z) > 0)
        assert np.max(np.min(np.abs(z[:, None] - zb[None, :]), axis=0)) < 1e-9
        # eps elements per span: the node count is set by the 68 spans plus the 1 m overhang
        assert z.size == 1 + math.ceil(eps * 1.0 / p.l_span - 1e-9) + 68 * eps
        assert np.max(np.diff(z)) <= p.l_span / eps + 1e-9
    rm = rail.rail_model(p)
    assert_allclose(rm.bracket_z, zb)
    assert_allclose(rm.node_z, rail.rail_mesh(p.H, p.l_span, p.rail_elements_per_span))


# ---------------------------------------------------------------- 2. modes
def test_rail_modes_mass_normalised_and_stiffness_orthogonal(default_model):
    """phi^T M phi = I and phi^T K phi = diag(omega^2), with the bracket springs in K (no rigid-body modes)."""
    rm = default_model
    n = rm.n_modes
    assert_allclose(rm.phi.T @ rm.mass @ rm.phi, np.eye(n), atol=1e-10)
    KK = rm.phi.T @ rm.stiffness @ rm.phi
    assert_allclose(np.diag(KK), rm.omega**2, rtol=1e-9)
    assert np.max(np.abs(KK - np.diag(np.diag(KK)))) < 1e-9 * rm.omega[-1] ** 2
    assert np.all(np.diff(rm.omega) >= 0)
    # the stiffness is the free-free beam plus k_b on every bracket's w (own assembly at the model's mesh)
    K_ref = _reference_stiffness(Parameters(), rm.node_z).toarray()
    assert_allclose(rm.stiffness, K_ref, rtol=1e-12, atol=1e-9 * np.abs(K_ref).max())


def test_rail_mass_matrix_carries_the_rail_mass(default_model):
    """Rigid translation and rotation see the rail's mass rho_r H and second moment rho_r H^3 / 3."""
    p = Parameters()
    rm = default_model
    z = rm.node_z
    translation = np.zeros(2 * z.size)
    translation[0::2] = 1.0
    rotation = np.zeros(2 * z.size)
    rotation[0::2], rotation[1::2] = z, 1.0
    assert_allclose(translation @ rm.mass @ translation, p.rho_rail * p.H, rtol=1e-12)
    assert_allclose(rotation @ rm.mass @ rotation, p.rho_rail * p.H**3 / 3, rtol=1e-12)
    assert_allclose(rm.mass, _reference_mass(p, z).toarray(), rtol=1e-12, atol=1e-12 * np.abs(rm.mass).max())
    # the rigid motions bend nothing: only the springs resist them
    assert_allclose(translation @ rm.stiffness @ translation, 69 * p.k_b, rtol=1e-9)


def _reference_omega(p: Parameters, z: np.ndarray, k: int = 20) -> np.ndarray:
    w2 = spla.eigsh(_reference_stiffness(p, z), k=k, M=_reference_mass(p, z), sigma=0.0, which="LM",
                    return_eigenvectors=False)
    return np.sqrt(np.sort(w2))


def test_rail_frequencies_match_independent_eigensolve():
    """Lowest 20 frequencies = own sparse eigensolve on the model's mesh (1e-8) and a 16-per-span mesh (0.1 %)."""
    p = Parameters()
    fine = rail.rail_model(Parameters(rail_elements_per_span=8, n_rail_modes=20))
    assert_allclose(fine.omega, _reference_omega(p, fine.node_z), rtol=1e-8)
    converged = _reference_omega(p, _reference_mesh(p, per_span=16))
    assert_allclose(fine.omega, converged, rtol=1e-4)
    assert_allclose(rail.rail_model(p).omega[:20], converged, rtol=1e-3)


def test_rail_first_frequency_band(default_model):
    """Brackets included: lowest mode ~26 Hz (no rigid-body mode); one band of 69 modes below sqrt(k_b/(rho_r l_r))."""
    p = Parameters()
    f = default_model.omega_all / (2 * math.pi)
    assert f[0] > 20.0
    # one mode per bracket in the first pass band, then a stop band (MODEL.md §6: "roughly 26-47 Hz")
    f_bracket = math.sqrt(p.k_b / (p.rho_rail * p.l_span)) / (2 * math.pi)  # 47.4 Hz, a span moving on its bracket
    assert np.sum(f < f_bracket) == 69
    assert 24.0 < f[0] < 28.0 and 38.0 < f[68] < f_bracket and f[69] > 1.4 * f_bracket
    # a rail on rigid supports would have the simply-supported span frequency inside the band
    f_ss = (math.pi / p.l_span) ** 2 * math.sqrt(p.E_rail * p.I_rail / p.rho_rail) / (2 * math.pi)
    assert f[0] < f_ss < f[68]


def test_rail_frequencies_converge_with_elements_per_span():
    """The lowest 20 frequencies with 2, 4, 8 elements per span converge; 4 vs 8 agree within 0.1 %."""
    f = {eps: rail.rail_model(Parameters(rail_elements_per_span=eps, n_rail_modes=20)).omega for eps in (2, 4, 8)}
    d24 = np.abs(f[2] / f[4] - 1)
    d48 = np.abs(f[4] / f[8] - 1)
    assert np.all(d48 < 1e-3), d48
    assert np.all(d48 < d24), (d24, d48)
    # Hermite elements converge from above (Rayleigh-Ritz)
    assert np.all(f[2] >= f[4] * (1 - 1e-12)) and np.all(f[4] >= f[8] * (1 - 1e-12))


def test_rail_model_rejects_too_many_modes():
    """n_rail_modes larger than the number of DOFs is refused with a message naming n_rail_modes."""
    with pytest.raises(ValueError, match="n_rail_modes"):
        rail.rail_model(Parameters(rail_elements_per_span=1, n_rail_modes=1000))


def test_rail_model_from_the_disk_cache_is_a_fresh_solve_bit_for_bit(tmp_path, monkeypatch):
    """A solution left in the shared disk cache by a process with another BLAS configuration (here two threads)
    is not read: a process gets the bits its own solve gives, so Dask workers that read the cache and the
    process that solved the problem agree bit for bit (issue 12: they differed by 1e-16 in a sweep)."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    p = Parameters()

    def build(cache: str, threads: int | None = None) -> rail.RailModel:
        monkeypatch.setenv("ELEVATOR_SWAY_CACHE", str(tmp_path / cache))
        rail._rail_model_cached.cache_clear()
        if threads is None:
            return rail.rail_model(p)
        with monkeypatch.context() as m:
            m.setattr(rail, "_single_blas_thread", lambda: threadpoolctl.threadpool_limits(threads, user_api="blas"))
            return rail.rail_model(p)

    try:
        other = build("shared", threads=2)  # writes its solution into "shared"
        reader = build("shared")
        fresh = build("empty")
    finally:
        rail._rail_model_cached.cache_clear()
    if np.array_equal(other.phi, fresh.phi):
        pytest.skip("one and two BLAS threads give the same bits on this machine")
    for name in ("phi", "omega_all", "residual", "bracket_forcing"):
        assert np.array_equal(getattr(reader, name), getattr(fresh, name)), name


# ---------------------------------------------------------------- 4. static point load
@pytest.mark.parametrize("load_z", [2.25, 167.25, 101.0, 171.0, 1.0, 0.5, 0.0])
def test_rail_static_flexibility_matches_direct_fe_solve(default_model, load_z):
    """Modal + residual static flexibility (mid-span, bracket, roof, overhang) = independent direct FE within 1 %."""
    p = Parameters()
    reference = _reference_flexibility(p, load_z, load_z)[0]
    assert_allclose(default_model.static_flexibility(load_z)[0], reference, rtol=1e-2)
    # rail.static_deflection_fe: under the load and along the rail
    deflection = rail.static_deflection_fe(p, load_z, 250.0)
    assert_allclose(deflection(load_z)[0], 250.0 * reference, rtol=1e-2)
    eval_z = np.array([0.0, 1.0, 3.5, 100.0, 170.0]) + 0.0 * load_z
    assert_allclose(deflection(eval_z), 250.0 * _reference_flexibility(p, load_z, eval_z), rtol=1e-2,
                    atol=1e-3 * 250.0 * reference)


def test_rail_static_deflection_fe_finer_mesh_matches_reference():
    """static_deflection_fe with its own elements_per_span (8) also agrees with the direct reference."""
    p = Parameters()
    for load_z in (3.6, 165.6):
        ref = _reference_flexibility(p, load_z, load_z)[0]
        assert_allclose(rail.static_deflection_fe(p, load_z, 1.0, elements_per_span=8)(load_z)[0], ref, rtol=1e-3)


def test_rail_bottom_overhang_flexibility(default_model):
    """The 1 m free overhang is soft: flexibility at z = 0 is about 1/(2e5) m/N (MODEL.md §6), direct FE agrees."""
    flex = default_model.static_flexibility(0.0)[0]
    assert_allclose(flex, 1.0 / 2e5, rtol=0.2)
    assert_allclose(flex, _reference_flexibility(Parameters(), 0.0, 0.0)[0], rtol=1e-2)
    # softer than the pure cantilever of 1 m, which ignores the bracket's and the rail's give
    p = Parameters()
    assert flex > 1.0**3 / (3 * p.E_rail * p.I_rail)


# ---------------------------------------------------------------- 5. residual flexibility and mode count
def test_rail_residual_flexibility_makes_static_flexibility_exact():
    """For 20 ... 160 kept modes, modal + residual flexibility is unchanged; modal-only converges from below."""
    z = np.array(SHOE_HEIGHTS)
    counts = (20, 40, 80, 160)
    full, modal_only, residual = {}, {}, {}
    for n in counts:
        rm = rail.rail_model(Parameters(n_rail_modes=n))
        full[n] = rm.static_flexibility(z)
        modal_only[n] = (rm.mode_shapes(z) ** 2 / rm.omega**2).sum(axis=1)
        residual[n] = rm.residual_flexibility(z)
        assert np.all(residual[n] >= 0), (n, residual[n])
        assert_allclose(full[n], modal_only[n] + residual[n], rtol=1e-12)
    for n in counts[1:]:
        assert_allclose(full[n], full[counts[0]], rtol=1e-9)
        assert np.all(modal_only[n] >= modal_only[counts[0]] * (1 - 1e-12))
    # the exact value is the independent direct solve: at mesh nodes (z = 0, 1.0) to round-off; inside an
    # element (3.6, 165.6, 167.4) the Hermite interpolation of a point load is stiffer, by < 1 % at 4 per span
    reference = np.array([_reference_flexibility(Parameters(), zz, zz)[0] for zz in z])
    assert_allclose(full[counts[0]][:2], reference[:2], rtol=1e-9)
    assert np.all(full[counts[0]] <= reference * (1 + 1e-9))
    assert_allclose(full[counts[0]], reference, rtol=1e-2)
    # at the overhang (lower shoes of a car at the bottom landing) the kept modes alone miss a share
    # that shrinks with every added block of modes
    miss = np.array([1 - modal_only[n][0] / full[n][0] for n in counts])
    assert np.all(miss > 0) and np.all(np.diff(miss) < 0), miss
    assert miss[-1] < 0.5 * miss[0]


def test_rail_residual_blocks_are_positive_semidefinite(default_model):
    """R = K^-1 - Phi Omega^-2 Phi^T is positive semidefinite: every element block and R(z, z) >= 0."""
    rm = default_model
    for e in range(rm.node_z.size - 1):
        block = rm.residual[2 * e:2 * e + 4, 2 * e:2 * e + 4]
        assert_allclose(block, block.T, rtol=0, atol=1e-14)
        eig = np.linalg.eigvalsh(block)
        assert eig.min() >= -1e-9 * max(eig.max(), 1e-30)
    zs = np.linspace(-1.0, 172.0, 701)
    assert np.all(rm.residual_flexibility(zs) >= 0)


def test_rail_residual_bracket_response_completes_static_sway():
    """Kept-mode statics + residual_bracket = direct FE rail pulled by brackets moved psi(z_j) (unit roof sway)."""
    p = Parameters()
    rm = rail.rail_model(Parameters(n_rail_modes=20))
    nodes = np.array([0, 1, 2, 7, 100, 200, rm.node_z.size - 1])  # model mesh nodes (0, 0.5, 1.0, 3.5 m ... H)
    check = rm.node_z[nodes]
    z = _reference_mesh(p, check)
    K = _reference_stiffness(p, z)
    zb = _brackets(p)
    f = np.zeros(2 * z.size)
    for zz in zb:
        f[2 * int(np.argmin(np.abs(z - zz)))] = p.k_b * float(mode_shape(zz, p.H))
    w = spla.spsolve(K, f)
    w_ref = np.array([w[2 * int(np.argmin(np.abs(z - zz)))] for zz in check])
    w_model = rm.mode_shapes(check) @ (rm.bracket_forcing / rm.omega**2) + rm.residual_bracket[2 * nodes]
    assert_allclose(w_model, w_ref, rtol=1e-8, atol=1e-12)
    # a long rail on many springs follows its brackets almost exactly
    assert_allclose(w_ref, mode_shape(check, p.H), atol=2e-3 * float(mode_shape(171.0, p.H)))


# ---------------------------------------------------------------- 6. mode shapes at any height
def test_rail_mode_shapes_reproduce_nodal_values(default_model):
    """mode_shapes at the mesh nodes returns the nodal w-values exactly."""
    rm = default_model
    assert_allclose(rm.mode_shapes(rm.node_z), rm.phi[0::2], rtol=0, atol=1e-14 * np.abs(rm.phi[0::2]).max())


def test_rail_mode_shapes_are_C1_across_elements(default_model):
    """Interpolated modes are continuous with a continuous slope (= the nodal slope DOF) at element boundaries."""
    rm = default_model
    z = rm.node_z
    inner = np.arange(1, z.size - 1, 7)
    dz = 1e-6
    scale_w = np.abs(rm.phi[0::2]).max(axis=0)
    scale_s = np.abs(rm.phi[1::2]).max(axis=0)
    below2, below, above, above2 = (rm.mode_shapes(z[inner] + s) for s in (-2 * dz, -dz, dz, 2 * dz))
    assert np.all(np.abs(above - below) <= 2 * dz * scale_s * 1.01)
    slope_left = (3 * rm.phi[2 * inner] - 4 * below + below2) / (2 * dz)  # one-sided, second order
    slope_right = (-3 * rm.phi[2 * inner] + 4 * above - above2) / (2 * dz)
    assert_allclose(slope_left, rm.phi[2 * inner + 1], rtol=0, atol=1e-4 * scale_s.max())
    assert_allclose(slope_right, rm.phi[2 * inner + 1], rtol=0, atol=1e-4 * scale_s.max())
    assert np.all(scale_w > 0)


def test_rail_hermite_interpolation_is_exact_for_cubics():
    """mode_shape_at reproduces any cubic from its nodal values and slopes (Hermite interpolation, clamped ends)."""
    node_z = np.array([0.0, 0.4, 1.0, 3.5, 4.1, 6.0])
    coeffs = [(0.3, -1.2, 0.7, 0.05), (1.0, 0.0, -0.2, 0.01)]
    phi = np.empty((2 * node_z.size, len(coeffs)))
    for k, (c0, c1, c2, c3) in enumerate(coeffs):
        phi[0::2, k] = c0 + c1 * node_z + c2 * node_z**2 + c3 * node_z**3
        phi[1::2, k] = c1 + 2 * c2 * node_z + 3 * c3 * node_z**2
    zs = np.linspace(0.0, 6.0, 97)
    got = rail.mode_shape_at(node_z, phi, zs)
    for k, (c0, c1, c2, c3) in enumerate(coeffs):
        assert_allclose(got[:, k], c0 + c1 * zs + c2 * zs**2 + c3 * zs**3, rtol=1e-12, atol=1e-12)


def test_rail_mode_shapes_clamp_outside_rail(default_model):
    """mode_shapes(z) for z below 0 or above H returns the end values."""
    rm = default_model
    H = Parameters().H
    assert_allclose(rm.mode_shapes([-0.5, -100.0]), np.repeat(rm.mode_shapes(0.0), 2, axis=0), rtol=0, atol=0)
    assert_allclose(rm.mode_shapes([H + 0.3, 1e4]), np.repeat(rm.mode_shapes(H), 2, axis=0), rtol=0, atol=0)
    assert_allclose(rm.residual_flexibility([-0.5, H + 0.3]), rm.residual_flexibility([0.0, H]), rtol=0, atol=0)


# ---------------------------------------------------------------- 7. bracket forcing
def test_rail_bracket_forcing(default_model):
    """b_n = sum_j k_b psi(z_j) phi_n(z_j) over the 69 brackets."""
    rm = default_model
    p = Parameters()
    zb = _brackets(p)
    expected = p.k_b * (mode_shape(zb, p.H)[:, None] * rm.mode_shapes(zb)).sum(axis=0)
    assert_allclose(rm.bracket_forcing, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())
    assert np.abs(rm.bracket_forcing).max() > 0


def test_rail_resampling_onto_another_mesh_is_exact_for_cubics_and_round_trips():
    # a cubic w(z) is exactly a Hermite field on any mesh: its DOFs on one mesh resample to its exact values and
    # slopes on a mesh with other brackets and elements
    a, b = rail.rail_mesh(171.0, 2.5, 4), rail.rail_mesh(171.0, 2.0, 5)
    w = lambda z: 1e-3 + 2e-5 * z - 3e-7 * z**2 + 1e-9 * z**3  # noqa: E731
    dw = lambda z: 2e-5 - 6e-7 * z + 3e-9 * z**2  # noqa: E731
    u = np.empty(2 * a.size)
    u[0::2], u[1::2] = w(a), dw(a)
    got = rail.resample_dofs(a, u, b)
    assert_allclose(got[0::2], w(b), rtol=0, atol=1e-15)
    assert_allclose(got[1::2], dw(b), rtol=0, atol=1e-15)
    # any Hermite field: onto a mesh that holds every node of the first (8 elements per span) and back is exact
    rng = np.random.default_rng(3)
    u = rng.standard_normal(2 * a.size)
    fine = rail.rail_mesh(171.0, 2.5, 8)
    assert np.isin(np.round(a, 9), np.round(fine, 9)).all()
    back = rail.resample_dofs(fine, rail.resample_dofs(a, u, fine), a)
    assert_allclose(back, u, rtol=0, atol=1e-12)
