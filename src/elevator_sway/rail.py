"""Guide rail: a multi-span Euler-Bernoulli beam on elastic brackets, in modal coordinates (MODEL.md §6).

The rail spans z in [0, H] with free ends and rests only on brackets at
z_j = H - (j - 1) l_span. It is meshed with Hermite cubic beam elements
(``rail_elements_per_span`` per span, the bottom overhang proportionally), the
bracket springs are added to the stiffness, and the free-free modes with the
brackets included are computed once and mass-normalised. Mode shapes are
evaluated at any height with the element's Hermite interpolation.

Residual flexibility: the dropped modes (n > n_rail_modes) still carry the
rail's static flexibility. :func:`rail_model` returns, per element, the 4x4
block of the residual flexibility matrix R = K^-1 - Phi Omega^-2 Phi^T so
that R(z, z) at a shoe, and the static response of the dropped modes to the
bracket motion, can be added at run time. Modal part + residual part gives the
exact static deflection of the finite-element rail for any number of kept modes.

Degree-of-freedom order: node i (ascending z) has w at 2 i and dw/dz at 2 i + 1.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from .building import mode_shape

__all__ = ["RailModel", "rail_model", "bracket_heights", "rail_mesh", "beam_matrices", "mode_shape_at",
           "hermite_weights", "hermite_weights_lookup", "element_lookup", "modal_values", "static_deflection_fe",
           "resample_dofs", "generalized_eigh", "point_load_dofs", "project_onto_modes"]


def bracket_heights(H: float, l_span: float) -> np.ndarray:
    """Bracket heights z_j = H - (j - 1) l_span, j = 1 ... floor(H / l_span) + 1, top first [m]."""
    n_b = int(math.floor(H / l_span + 1e-9)) + 1
    return H - l_span * np.arange(n_b)


def rail_mesh(H: float, l_span: float, elements_per_span: int) -> np.ndarray:
    """Node heights (ascending, from 0 to H) of the Hermite mesh; every bracket is a node [m]."""
    zb = bracket_heights(H, l_span)[::-1]  # ascending
    overhang = zb[0]
    nodes = [0.0] if overhang > 1e-9 else []
    if overhang > 1e-9:
        n_oh = max(1, int(math.ceil(elements_per_span * overhang / l_span - 1e-9)))
        nodes += list(np.linspace(0.0, overhang, n_oh + 1)[1:])
    else:
        nodes = [zb[0]]
    for a, b in zip(zb[:-1], zb[1:]):
        nodes += list(np.linspace(a, b, elements_per_span + 1)[1:])
    return np.array(nodes)


def beam_matrices(node_z: np.ndarray, EI: float, rho_A: float) -> tuple[np.ndarray, np.ndarray]:
    """Assembled Hermite-element stiffness [N/m, N, N.m] and consistent mass [kg, kg.m, kg.m2] matrices."""
    n_dof = 2 * node_z.size
    K = np.zeros((n_dof, n_dof))
    M = np.zeros((n_dof, n_dof))
    for e, L in enumerate(np.diff(node_z)):
        k = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                                  [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
        m = rho_A * L / 420 * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                        [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += k
        M[s, s] += m
    return K, M


@dataclass(frozen=True)
class RailModel:
    """Modal model of one rail (both rails are identical).

    Attributes
    ----------
    node_z : (n_nodes,) node heights [m], ascending.
    bracket_z : (n_b,) bracket heights [m], top first.
    omega : (n_modes,) circular frequencies of the kept modes [rad/s], ascending.
    phi : (n_dof, n_modes) mass-normalised mode shapes at the DOFs (w in 1/sqrt(kg), slope in 1/(m sqrt(kg))).
    bracket_forcing : (n_modes,) b_n = sum_j k_b psi(z_j) phi_n(z_j): modal force per metre of roof sway [N/(m sqrt(kg))].
    residual : (n_dof, n_dof) residual flexibility R = K^-1 - Phi Omega^-2 Phi^T of the dropped modes [m/N ...].
    residual_bracket : (n_dof,) static response of the dropped modes to unit roof sway [m/m].
    omega_all : (n_dof,) all FE frequencies [rad/s] (for reporting the truncation).
    stiffness, mass : the assembled FE matrices (bracket springs included in stiffness).
    """

    node_z: np.ndarray
    bracket_z: np.ndarray
    omega: np.ndarray
    phi: np.ndarray
    bracket_forcing: np.ndarray
    residual: np.ndarray
    residual_bracket: np.ndarray
    omega_all: np.ndarray
    stiffness: np.ndarray
    mass: np.ndarray

    @property
    def n_modes(self) -> int:
        return self.omega.size

    def mode_shapes(self, z) -> np.ndarray:
        """Kept mode shapes at heights ``z``: array (len(z), n_modes) [1/sqrt(kg)]."""
        return mode_shape_at(self.node_z, self.phi, z)

    def residual_flexibility(self, z, z2=None) -> np.ndarray:
        """R(z, z2): flexibility of the dropped modes between heights ``z`` and ``z2`` (default z2 = z) [m/N]."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        z2 = z if z2 is None else np.broadcast_to(np.asarray(z2, dtype=float), z.shape)
        out = []
        for za, zb in zip(z, z2):
            ea, wa = _weights_py(self.node_z, float(za))
            eb, wb = _weights_py(self.node_z, float(zb))
            out.append(wa @ self.residual[2 * ea:2 * ea + 4, 2 * eb:2 * eb + 4] @ wb)
        return np.array(out)

    def static_flexibility(self, z) -> np.ndarray:
        """Full static point flexibility at heights ``z`` (modal + residual) [m/N]."""
        shapes = self.mode_shapes(z)
        return (shapes**2 / self.omega**2).sum(axis=1) + self.residual_flexibility(z)


def _weights_py(node_z: np.ndarray, z: float) -> tuple[int, np.ndarray]:
    e, n1, n2, n3, n4 = hermite_weights(node_z, z)
    return e, np.array([n1, n2, n3, n4])


@njit(cache=True, inline='always')
def _weights_in(node_z, e, z):
    L = node_z[e + 1] - node_z[e]
    x = (z - node_z[e]) / L
    if x < 0.0:
        x = 0.0
    elif x > 1.0:
        x = 1.0
    x2 = x * x
    x3 = x2 * x
    return e, 1.0 - 3.0 * x2 + 2.0 * x3, L * (x - 2.0 * x2 + x3), 3.0 * x2 - 2.0 * x3, L * (x3 - x2)


@njit(cache=True, inline='always')
def hermite_weights(node_z, z):
    """Element index e and Hermite weights (N1, N2, N3, N4) of height z on the mesh node_z.

    w(z) = N1 w_e + N2 w'_e + N3 w_{e+1} + N4 w'_{e+1}; heights outside the rail clamp to its ends.
    """
    n = node_z.size
    if z <= node_z[0]:
        e = 0
    elif z >= node_z[n - 1]:
        e = n - 2
    else:
        lo, hi = 0, n - 1
        while hi - lo > 1:  # bisection: node_z[lo] <= z < node_z[hi]
            mid = (lo + hi) // 2
            if node_z[mid] <= z:
                lo = mid
            else:
                hi = mid
        e = lo
    return _weights_in(node_z, e, z)


def element_lookup(node_z: np.ndarray) -> tuple[np.ndarray, float]:
    """A table of the element under each bucket of a uniform grid (bucket = half the shortest element) [-, m]."""
    step = 0.5 * float(np.min(np.diff(node_z)))
    edges = node_z[0] + step * np.arange(int(np.ceil((node_z[-1] - node_z[0]) / step)) + 1)
    table = np.clip(np.searchsorted(node_z, edges, side="right") - 1, 0, node_z.size - 2)
    return table.astype(np.int64), step


@njit(cache=True, inline='always')
def hermite_weights_lookup(node_z, lookup, step, z):
    """:func:`hermite_weights` in O(1) through the table of :func:`element_lookup`."""
    n = node_z.size
    if z <= node_z[0]:
        return _weights_in(node_z, 0, z)
    if z >= node_z[n - 1]:
        return _weights_in(node_z, n - 2, z)
    k = int((z - node_z[0]) / step)
    if k >= lookup.size:
        k = lookup.size - 1
    e = lookup[k]
    while e < n - 2 and z >= node_z[e + 1]:
        e += 1
    return _weights_in(node_z, e, z)


@njit(cache=True, fastmath=True, inline='always')
def modal_values(phi, e, n1, n2, n3, n4, out):
    """out[n] = phi_n(z) from the Hermite weights of z on element e (all kept modes)."""
    r0 = 2 * e
    for n in range(out.size):
        out[n] = n1 * phi[r0, n] + n2 * phi[r0 + 1, n] + n3 * phi[r0 + 2, n] + n4 * phi[r0 + 3, n]


def mode_shape_at(node_z: np.ndarray, phi: np.ndarray, z) -> np.ndarray:
    """Mode shapes (columns of ``phi``) Hermite-interpolated at heights ``z``: (len(z), n_modes)."""
    z = np.atleast_1d(np.asarray(z, dtype=float))
    out = np.empty((z.size, phi.shape[1]))
    for i, zz in enumerate(z):
        e, n1, n2, n3, n4 = hermite_weights(node_z, zz)
        modal_values(phi, e, n1, n2, n3, n4, out[i])
    return out


def resample_dofs(node_z: np.ndarray, u: np.ndarray, new_z: np.ndarray) -> np.ndarray:
    """The rail deflection ``u`` (DOFs w, dw/dz on the mesh ``node_z``) at the nodes ``new_z`` of another mesh:
    the DOF vector (w [m], dw/dz [-] at each new node) of its Hermite interpolation. Exact where the new nodes
    are nodes of the old mesh; heights outside the old mesh take its end elements' cubics."""
    out = np.empty(2 * new_z.size)
    for i, z in enumerate(new_z):
        e, *_ = hermite_weights(node_z, float(z))
        L = node_z[e + 1] - node_z[e]
        x = (float(z) - node_z[e]) / L
        x2, x3 = x * x, x * x * x
        we = u[2 * e:2 * e + 4]
        out[2 * i] = we @ np.array([1 - 3 * x2 + 2 * x3, L * (x - 2 * x2 + x3), 3 * x2 - 2 * x3, L * (x3 - x2)])
        out[2 * i + 1] = we @ np.array([(6 * x2 - 6 * x) / L, 1 - 4 * x + 3 * x2, (6 * x - 6 * x2) / L, 3 * x2 - 2 * x])
    return out


def point_load_dofs(node_z: np.ndarray, elem_lookup: np.ndarray, lookup_step: float, z: float) -> np.ndarray:
    """The rail's FE DOF vector (2 per node) of a unit point load at height z [m]: the Hermite weights on its
    element (:func:`hermite_weights_lookup`), zero elsewhere."""
    e, n1, n2, n3, n4 = hermite_weights_lookup(node_z, elem_lookup, lookup_step, z)
    g = np.zeros(2 * node_z.size)
    g[2 * e:2 * e + 4] = n1, n2, n3, n4
    return g


def project_onto_modes(u: np.ndarray, node_z: np.ndarray, model: RailModel) -> np.ndarray:
    """Modal coordinates [m sqrt(kg)] on ``model``'s kept modes of the rail motion ``u`` (DOFs w [m], dw/dz on the
    mesh ``node_z``): u Hermite-resampled onto the model's mesh if it differs (:func:`resample_dofs`), then
    q = Phi^T M u. All modes are M-orthonormal, so the part of u in the dropped modes is left out (the model's
    residual flexibility carries it)."""
    if not (node_z.shape == model.node_z.shape and np.array_equal(node_z, model.node_z)):
        u = resample_dofs(node_z, u, model.node_z)
    return model.phi.T @ (model.mass @ u)


def _cache_dir() -> Path | None:
    """Folder for the on-disk cache of rail eigen-solutions ($ELEVATOR_SWAY_CACHE, else ~/.cache/elevator-sway)."""
    root = os.environ.get("ELEVATOR_SWAY_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "elevator-sway")
    return Path(root) if root else None


def generalized_eigh(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All eigenvalues w^2 (ascending) and M-orthonormal eigenvectors of K v = w^2 M v, K symmetric, M symmetric
    positive definite, with numpy alone (the FMUs need no scipy): the Cholesky factor M = L L^T reduces it to
    the standard problem L^-1 K L^-T y = w^2 y, v = L^-T y."""
    L_inv = np.linalg.inv(np.linalg.cholesky(M))
    A = L_inv @ K @ L_inv.T
    w2, y = np.linalg.eigh(0.5 * (A + A.T))
    return w2, L_inv.T @ y


def _single_blas_thread():
    """One BLAS thread (threadpoolctl, if installed): the eigen-solution is then bit-identical in every process,
    whatever its thread settings (Dask workers run single-threaded BLAS), so a sweep's numbers do not depend on
    where a case ran. An FMU host without threadpoolctl gets the same solution to round-off."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _solver_fingerprint() -> str:
    """What decides the last bits of an eigen-solution besides the matrices: the numpy version, and the BLAS that
    numpy runs on (library, version, CPU kernel, threads now in effect), or without threadpoolctl the thread
    settings of the environment. One BLAS thread and two give solutions 5e-12 apart (5e-16 relative in w^2)."""
    parts = [f"numpy {np.__version__}"]
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        threads = [os.environ.get(v, "") for v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")]
        parts.append(f"threads {threads} of {os.cpu_count()} cpus")
    else:
        blas = [i for i in threadpool_info() if i.get("user_api") == "blas"]
        blas = [i for i in blas if "numpy" in str(i.get("filepath", ""))] or blas
        parts += sorted(f"{i.get('internal_api')} {i.get('version')} {i.get('architecture')} "
                        f"{i.get('num_threads')} threads" for i in blas)
    return "; ".join(parts)


def _eigen(K: np.ndarray, M: np.ndarray, n_modes: int, key: str) -> tuple[np.ndarray, np.ndarray]:
    """All eigenvalues w^2 and the lowest ``n_modes`` mass-normalised vectors of (K, M), cached on disk by ``key``.

    The generalised eigenproblem of the rail takes about a second; a process
    that has solved it once leaves the result (plain arrays, no pickle) for
    the next, so a CLI run or an FMU instantiation starts at once. The file
    name adds the solver's fingerprint to ``key``: the cache is shared by every
    process of the user (other environments, FMU hosts, Dask workers), and a
    process must read only what its own solve would give bit for bit, else a
    Dask worker reading the file and the process that solved the problem itself
    differ in the last bits of every result.
    """
    folder = _cache_dir()
    key = hashlib.sha256(f"{key} {_solver_fingerprint()}".encode()).hexdigest()[:24]
    path = folder / f"rail-{key}.npz" if folder is not None else None
    if path is not None and path.exists():
        try:
            with np.load(path, allow_pickle=False) as data:
                w2, vecs = data["w2"], data["vecs"]
            if w2.shape == (K.shape[0],) and vecs.shape == (K.shape[0], n_modes):
                return w2, vecs
        except (OSError, ValueError, KeyError):
            pass  # a damaged cache file is recomputed and replaced
    w2, vecs = generalized_eigh(K, M)
    vecs = np.ascontiguousarray(vecs[:, :n_modes])
    if path is not None:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=folder, suffix=".npz.part")
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, w2=w2, vecs=vecs)
            os.replace(tmp, path)
        except OSError:
            pass  # read-only home: no cache, same result
    return w2, vecs


@functools.lru_cache(maxsize=16)
def _rail_model_cached(H, l_span, elements_per_span, E_rail, I_rail, rho_rail, k_b, n_modes) -> RailModel:
    with _single_blas_thread():
        return _build_rail_model(H, l_span, elements_per_span, E_rail, I_rail, rho_rail, k_b, n_modes)


def _build_rail_model(H, l_span, elements_per_span, E_rail, I_rail, rho_rail, k_b, n_modes) -> RailModel:
    node_z = rail_mesh(H, l_span, elements_per_span)
    K, M = beam_matrices(node_z, E_rail * I_rail, rho_rail)
    zb = bracket_heights(H, l_span)
    bracket_nodes = np.array([int(np.argmin(np.abs(node_z - z))) for z in zb])
    K[2 * bracket_nodes, 2 * bracket_nodes] += k_b
    n_dof = K.shape[0]
    if not 1 <= n_modes <= n_dof:
        raise ValueError(f"n_rail_modes = {n_modes} must lie in [1, {n_dof}] for this rail mesh "
                         f"({n_dof} degrees of freedom)")
    # the key is the problem itself: a change of mesh or matrices can never reuse a stale solution
    key = hashlib.sha256(K.tobytes() + M.tobytes() + f"{n_modes} numpy-cholesky".encode()).hexdigest()[:24]
    w2, vecs = _eigen(K, M, n_modes, key)
    w2 = np.clip(w2, 0.0, None)
    vecs = vecs.copy()
    # sign convention: positive at the rail's largest w component (deterministic shapes)
    for n in range(n_modes):
        i = int(np.argmax(np.abs(vecs[0::2, n])))
        if vecs[2 * i, n] < 0:
            vecs[:, n] *= -1
    phi = np.ascontiguousarray(vecs)
    omega = np.sqrt(w2[:n_modes])
    # bracket excitation: force k_b psi(z_j) per metre of roof sway at each bracket's w-DOF
    f_bracket = np.zeros(n_dof)
    f_bracket[2 * bracket_nodes] = k_b * mode_shape(zb, H)
    bracket_forcing = phi.T @ f_bracket
    flexibility = np.linalg.inv(K)
    flexibility = 0.5 * (flexibility + flexibility.T)
    residual = flexibility - (phi / omega**2) @ phi.T
    residual_bracket = residual @ f_bracket
    return RailModel(node_z=node_z, bracket_z=zb, omega=omega, phi=phi, bracket_forcing=bracket_forcing,
                     residual=np.ascontiguousarray(residual),
                     residual_bracket=residual_bracket,
                     omega_all=np.sqrt(w2), stiffness=K, mass=M)


def rail_model(params) -> RailModel:
    """The modal rail model for ``params`` (cached per rail parameter set)."""
    return _rail_model_cached(params.H, params.l_span, params.rail_elements_per_span, params.E_rail,
                              params.I_rail, params.rho_rail, params.k_b, params.n_rail_modes)


def static_deflection_fe(params, load_z: float, load: float,
                         elements_per_span: int | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """Direct FE solve K w = f of the rail under a point load ``load`` [N] at ``load_z`` [m].

    Returns a function z -> w(z) [m] (Hermite interpolation of the solution).
    ``elements_per_span`` defaults to the model's setting; the load height
    becomes a mesh node so the solution is exact for the Hermite beam.
    """
    if not 0.0 <= load_z <= params.H:
        raise ValueError(f"load_z = {load_z} m lies outside the rail [0, {params.H}] m")
    eps = elements_per_span or params.rail_elements_per_span
    mesh = rail_mesh(params.H, params.l_span, eps)
    if np.min(np.abs(mesh - load_z)) > 1e-9 * params.l_span:  # a new node, unless one is already there
        mesh = np.sort(np.concatenate([mesh, [load_z]]))
    node_z = mesh
    K, _ = beam_matrices(node_z, params.E_rail * params.I_rail, params.rho_rail)
    for z in bracket_heights(params.H, params.l_span):
        i = int(np.argmin(np.abs(node_z - z)))
        K[2 * i, 2 * i] += params.k_b
    f = np.zeros(K.shape[0])
    f[2 * int(np.argmin(np.abs(node_z - load_z)))] = load
    w = np.linalg.solve(K, f)

    def deflection(z):
        return mode_shape_at(node_z, w[:, None], z)[:, 0]

    return deflection
