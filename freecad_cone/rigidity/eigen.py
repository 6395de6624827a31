"""Smallest non-zero eigenpairs of a symmetric positive semi-definite sparse matrix with a known null space.

Shift-invert Lanczos (ARPACK through scipy's eigsh) on P (A − σI)⁻¹ P, P the projector off the known
null space, σ a small negative shift so that A − σI is positive definite (σ = 0 fails on a singular A).
The factorisation is MKL PARDISO's when pypardiso is installed (a supernodal Cholesky with nested
dissection), else SuperLU's.  SuperLU gets a nested-dissection ordering computed here from the node
coordinates (scipy offers none; its minimum-degree orderings made a 12.9k-node block 3× slower to
factorise).  The lumped-mass problem reuses that one factor as a preconditioner of LOBPCG
(``mass_eigenpairs``) instead of factorising a second matrix; it falls back to its own shift-invert
when LOBPCG does not converge.
"""

from __future__ import annotations

import ctypes
import os
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as sla

__all__ = ["ND_MIN_PART_NODES", "Eigen", "Factor", "choose_backend", "mass_eigenpairs", "nested_dissection",
           "ritz_shift", "smallest_eigenpairs"]


_PARDISO = None


def _pardiso_solver():
    """One PARDISO handle per process: pypardiso searches the file system for MKL each time one is made."""
    global _PARDISO
    if _PARDISO is None:
        import pypardiso

        _PARDISO = pypardiso.PyPardisoSolver(mtype=2)  # real symmetric positive definite
    return _PARDISO


def _cores() -> int:
    # MKL sizes its thread pool from the host's cores, not this process's CPU affinity; on a container
    # with 2 of many cores that oversubscription made each solve 100× slower.
    return max(1, len(os.sched_getaffinity(0)))


#: SuperLU's fill-in explodes on blocky 3D meshes (12.9k-node block: 25 s against PARDISO's 5.8 s) but not
#: on assemblies of many slender parts (56k nodes of flat bars: 6.7 s against 9.6 s): "auto" picks PARDISO
#: when one part has at least this many nodes.
PARDISO_MIN_PART_NODES = 4000


#: Nested dissection (below) against SuperLU's minimum degree: 3× less work on a 12.9k-node block, but 1.7×
#: the fill on assemblies of slender rods (an octahedron of 12 rods, 4k nodes), where minimum degree is
#: near optimal: solve_system orders by nested dissection when one part has at least this many nodes.
ND_MIN_PART_NODES = 4000


def choose_backend(largest_part_nodes: int) -> str:
    if largest_part_nodes >= PARDISO_MIN_PART_NODES:
        try:
            import pypardiso  # noqa: F401

            return "pardiso"
        except ImportError:
            pass
    return "superlu"


def node_graph(A: sp.spmatrix) -> sp.csr_matrix:
    """The pattern of a (3n × 3n) matrix of 3-dof nodes as an (n × n) node adjacency."""
    C = sp.coo_matrix(A)
    n = A.shape[0] // 3
    G = sp.csr_matrix((np.ones(C.nnz), (C.row // 3, C.col // 3)), shape=(n, n))
    G.data[:] = 1.0
    return G


def nested_dissection(graph: sp.spmatrix, coords: np.ndarray, leaf: int = 16) -> np.ndarray:
    """A fill-reducing node ordering: recursive bisection by planes across the coordinate axes with vertex
    separators, each separator numbered after the two halves it separates (George's nested dissection).
    Each cut is the one with the smallest separator among planes at the 35, 50 and 65 % quantiles along each
    axis (a plane at the median can run along a slender part and cut it lengthwise).  scipy has no
    nested-dissection ordering (METIS is not installed), and on 3D meshes SuperLU's minimum-degree
    orderings give it 3× more work."""
    G = sp.csr_matrix(graph)
    x = np.asarray(coords, float)
    out: list[np.ndarray] = []

    def separator(sub, left):
        # the smaller of the two one-sided separators: nodes of one half with a neighbour in the other
        sep_l = left & (sub @ (~left).astype(float) > 0)
        sep_r = ~left & (sub @ left.astype(float) > 0)
        return sep_l if sep_l.sum() <= sep_r.sum() else sep_r

    def split(idx: np.ndarray) -> None:
        if len(idx) <= leaf:
            out.append(idx)
            return
        xi = x[idx]
        sub = G[idx][:, idx]
        best = None
        for ax in range(3):
            for q in (0.35, 0.5, 0.65):
                left = xi[:, ax] < np.quantile(xi[:, ax], q)
                if not left.any() or left.all():
                    continue
                sep = separator(sub, left)
                na, nb = int((left & ~sep).sum()), int((~left & ~sep).sum())
                if na == 0 or nb == 0:
                    continue
                # separator size, with a mild preference for balanced halves
                cost = sep.sum() * (1.0 + 0.5 * abs(na - nb) / (na + nb))
                if best is None or cost < best[0]:
                    best = (cost, left, sep)
        if best is None:
            out.append(idx)
            return
        _, left, sep = best
        split(idx[left & ~sep])
        split(idx[~left & ~sep])
        out.append(idx[sep])

    split(np.arange(G.shape[0]))
    return np.concatenate(out)


class Factor:
    """Solves (A) x = b for a sparse symmetric positive definite A, by PARDISO if available, else SuperLU.

    ``coords``: (n/3, 3) node coordinates of A's 3-dof nodes, for SuperLU's nested-dissection ordering
    (without them SuperLU orders by minimum degree)."""

    def __init__(self, A: sp.spmatrix, backend: str = "auto", coords: np.ndarray | None = None):
        A = sp.csr_matrix(A)
        self.n = A.shape[0]
        if backend == "auto":
            backend = choose_backend(self.n // 3)
        self.backend = backend
        self._perm = None
        if backend == "pardiso":
            self._A = sp.triu(A, format="csr")
            self._A.sort_indices()
            self._ps = _pardiso_solver()
            self._ps.libmkl.MKL_Set_Num_Threads(ctypes.c_int(_cores()))
            self._ps.factorize(self._A)
            self._token = object()
            self._ps._freecad_cone_token = self._token
        elif backend == "superlu":
            if coords is not None and len(coords) * 3 == self.n:
                nodes = nested_dissection(node_graph(A), coords)
                self._perm = (3 * nodes[:, None] + np.arange(3)).ravel()
                self._inv = np.empty_like(self._perm)
                self._inv[self._perm] = np.arange(self.n)
                # diag_pivot_thresh=0 keeps the diagonal pivots, so SuperLU keeps this order too
                self._lu = sla.splu(sp.csc_matrix(A[self._perm][:, self._perm]), permc_spec="NATURAL",
                                    diag_pivot_thresh=0.0, options={"SymmetricMode": True})
            else:
                self._lu = sla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                    options={"SymmetricMode": True})
        else:
            raise ValueError(f"unknown backend {backend!r}")

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b, dtype=float)
        if self.backend == "pardiso":
            if getattr(self._ps, "_freecad_cone_token", None) is not self._token:
                raise RuntimeError("this PARDISO factor was replaced by a newer one")
            # pypardiso's public solve() hashes the whole matrix on every call to see whether it is the one
            # factorised; phase 33 (solve only) with the kept factor skips that.
            self._ps.set_phase(33)
            # one thread for the triangular solves: they are memory-bound, and with two the pool's
            # synchronisation made each solve several times slower here
            self._ps.libmkl.MKL_Set_Num_Threads(ctypes.c_int(1))
            return self._ps._call_pardiso(self._A, np.asfortranarray(b))
        if self._perm is not None:
            return self._lu.solve(b[self._perm])[self._inv]
        return self._lu.solve(b)


@dataclass
class Eigen:
    values: np.ndarray
    vectors: np.ndarray  # columns, unit norm
    time_factor: float
    time_solve: float
    backend: str
    factor: Factor | None = field(default=None, repr=False)  # of A − σI, for reuse
    shift: float = 0.0


def ritz_shift(A: sp.spmatrix, basis: sp.spmatrix, null_dim: int) -> float | None:
    """An upper bound of the smallest non-zero eigenvalue of A: Rayleigh–Ritz on ``basis`` (the bodies' rigid
    motions, 6 per body).  With joints much softer than parts it is close to λ1, which is what makes it a
    good place for the shift: shift-invert converges in a few dozen steps when |σ| ≲ λ1, and in hundreds
    when |σ| ≫ λ1."""
    Phi = sp.csr_matrix(basis)
    Ar = (Phi.T @ (A @ Phi)).toarray()
    Mr = (Phi.T @ Phi).toarray()
    Ar = (Ar + Ar.T) / 2
    try:
        import scipy.linalg as la

        w = la.eigh(Ar, Mr, eigvals_only=True)
    except Exception:  # noqa: BLE001 - a singular metric (bodies without nodes) leaves no estimate
        return None
    w = w[null_dim:]
    return float(w[0]) if len(w) and w[0] > 0 else None


def smallest_eigenpairs(A: sp.spmatrix, k: int, null: np.ndarray | None = None, sigma: float | None = None,
                        backend: str = "auto", tol: float = 1e-10, estimate: float | None = None,
                        coords: np.ndarray | None = None) -> Eigen:
    """The ``k`` smallest eigenpairs of A outside span(``null``) (orthonormal columns, A @ null ≈ 0).

    ``estimate``: an upper bound of the smallest one (see ``ritz_shift``), which places the shift;
    ``coords``: node coordinates for the factor's ordering (see ``Factor``)."""
    n = A.shape[0]
    Z = np.zeros((n, 0)) if null is None else null
    k = min(k, n - Z.shape[1] - 1)
    if k <= 0:
        return Eigen(np.zeros(0), np.zeros((n, 0)), 0.0, 0.0, "none")
    if sigma is None:
        top = float(A.diagonal().max())
        sigma = -1e-8 * top
        if estimate is not None and estimate > 0:
            # close to zero compared with λ1, but far enough from it for a positive definite factorisation
            sigma = -max(min(0.05 * estimate, 1e-8 * top), 1e-13 * top)
    t0 = time.perf_counter()
    F = Factor(A - sigma * sp.identity(n, format="csr"), backend, coords)
    t1 = time.perf_counter()

    def project(x):
        return x - Z @ (Z.T @ x) if Z.shape[1] else x

    def op(x):
        return project(F.solve(project(x).reshape(n, -1))).reshape(x.shape)

    L = sla.LinearOperator((n, n), matvec=op, matmat=op, dtype=float)
    rng = np.random.default_rng(0)
    v0 = project(rng.standard_normal(n))
    ncv = min(n - 1, max(2 * k + 1, k + 20))
    theta, V = sla.eigsh(L, k=k, which="LA", v0=v0, ncv=ncv, tol=tol)
    lam = sigma + 1.0 / theta
    order = np.argsort(lam)
    t2 = time.perf_counter()
    return Eigen(lam[order], V[:, order], t1 - t0, t2 - t1, F.backend, F, sigma)


def mass_eigenpairs(A: sp.spmatrix, m: np.ndarray, k: int, null: np.ndarray, plain: Eigen, rtol: float = 1e-3,
                    rounds: int = 6, per_round: int = 4) -> Eigen | None:
    """The ``k`` smallest eigenpairs of D A D (D = M^-1/2, M = diag(``m``)) outside span(``null``), by LOBPCG
    preconditioned with the factor of A − σI that ``plain`` (A's own shift-invert) made.

    T = D⁻¹(A − σI)⁻¹D⁻¹ is nearly the inverse of D A D off its null space: T·DAD is similar to (A − σI)⁻¹A,
    whose eigenvalues there are λ/(λ − σ) ∈ [0.95, 1] (σ ≥ −0.05 λ1), so a few block iterations from A's
    eigenvectors converge.  The test is on the preconditioned residual λ‖T r‖ (≈ the angle to the true
    eigenvector; the eigenvalue error is about its square): the plain residual ‖r‖ cannot go below
    ε‖D A D‖, which with stiff joints and small elements is 1e-4 λ1 and more.  LOBPCG runs in ``rounds`` of
    ``per_round`` iterations, restarted from its last block, until λ‖T r‖ ≤ ``rtol`` ‖x‖ for every pair;
    None if it is not reached (the caller then factorises D A D itself). SciPy 1.17's LOBPCG got there on
    a 3264-DOF beam in round 4 (rounds of 4 iterations; the pairs' tests 2e-3 after round 3), where
    earlier SciPy took at most 3."""
    F = plain.factor
    n = A.shape[0]
    k = min(k, n - null.shape[1] - 1)
    if F is None or k <= 0 or plain.vectors.shape[1] < k:
        return None
    t0 = time.perf_counter()
    s = np.sqrt(m)
    d = 1.0 / s
    Am = (sp.diags(d) @ A @ sp.diags(d)).tocsr()

    def prec(x):
        x = x.reshape(n, -1)
        return s[:, None] * F.solve(s[:, None] * x)

    X = s[:, None] * plain.vectors[:, :k]
    if null.shape[1]:
        X = X - null @ (null.T @ X)
    X = la.orth(X)
    if X.shape[1] < k:
        return None
    M = sla.LinearOperator((n, n), matvec=prec, matmat=prec, dtype=float)
    for _ in range(rounds):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "not reaching the requested tolerance": the test below decides
            try:
                w, X = sla.lobpcg(Am, X, M=M, Y=null if null.shape[1] else None, tol=1e-30, maxiter=per_round,
                                  largest=False)
            except (np.linalg.LinAlgError, ValueError):
                return None
        order = np.argsort(w)
        w, X = w[order], X[:, order] / np.linalg.norm(X[:, order], axis=0)
        TR = prec(Am @ X - X * w)
        if null.shape[1]:  # T magnifies what is left of r along the null space, which LOBPCG never uses
            TR -= null @ (null.T @ TR)
        err = w * np.linalg.norm(TR, axis=0)
        if np.all(w > 0) and np.all(err <= rtol):
            leak = np.abs(null.T @ X).max() if null.shape[1] else 0.0
            if leak > 1e-6:
                return None
            return Eigen(w, X, 0.0, time.perf_counter() - t0, "lobpcg (" + plain.backend + " factor)")
    return None
