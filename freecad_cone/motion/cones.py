"""Motion space of contacts and joints (MOCCA §3) and part motion cones (Eq. 11).

A point r̂ of a contact with unit normal n̂ (pointing from part A into part B, the direction B
may move) has the generalised normal n = [n̂; r̂ × n̂] (Eq. 1). The motion cone of B relative to
A is the half-space intersection V = {v : n·v ≥ 0 for all sampled n}; v = [t; ω] is B's
generalised velocity (translation of the reference point, rotation). Moments are taken about a
reference point ``ref`` and divided by a length ``scale`` so that the translational and the
rotational rows have comparable size (v = [t; scale·ω]).

Curved contacts are represented by samples (Theorem 3.2): the sampled cone contains the exact
one, so sampling can only let parts move more. An assembly found in equilibrium with sampled
joints is in equilibrium with the exact ones. 50 samples per 2D and 200 per 3D joint by default.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import lsq_linear, nnls

from ._qp import QP

SAMPLES_2D = 50
SAMPLES_3D = 200
#: KKT tolerance of the least-distance program's NNLS (unit rows): Eᵀr ≤ this on every column
LDP_KKT_TOL = 1e-9


def generalized_normals(points, normals, ref=(0.0, 0.0, 0.0), scale: float = 1.0) -> np.ndarray:
    """(k, 6) rows [n̂; ((r̂ - ref)/scale) × n̂]."""
    p = (np.atleast_2d(np.asarray(points, float)) - np.asarray(ref, float)) / scale
    n = np.atleast_2d(np.asarray(normals, float))
    return np.hstack([n, np.cross(p, n)])


def planar_generalized_normals(points, normals, basis, ref=(0.0, 0.0, 0.0), scale: float = 1.0) -> np.ndarray:
    """(k, 3) rows for a planar problem: in-plane normal (e1, e2 components) and the moment about e3.

    ``basis`` is (e1, e2, e3) with e3 = e1 × e2 the prism axis.
    """
    e12 = np.asarray(basis[:2], float).T  # (3, 2)
    p = ((np.atleast_2d(np.asarray(points, float)) - np.asarray(ref, float)) / scale) @ e12
    n = np.atleast_2d(np.asarray(normals, float)) @ e12
    # (p × n)·e3 of the in-plane components; the components along e3 add nothing, as e3 × e3 = 0
    out = np.empty((len(n), 3))
    out[:, :2] = n
    out[:, 2] = p[:, 0] * n[:, 1] - p[:, 1] * n[:, 0]
    return out


def farthest_point_subset(features: np.ndarray, k: int) -> np.ndarray:
    """Indices of ``k`` rows of ``features`` chosen by farthest-point sampling (keeps the extremes)."""
    m = len(features)
    if m <= k:
        return np.arange(m)
    centre = features.mean(axis=0)
    first = int(np.argmax(np.linalg.norm(features - centre, axis=1)))
    chosen = [first]
    dist = np.linalg.norm(features - features[first], axis=1)
    for _ in range(k - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(features - features[nxt], axis=1))
    return np.sort(np.array(chosen))


def sample_joint(points, normals, n_samples: int, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Theorem 3.2: a finite subset of a curved contact's (point, normal) samples.

    Farthest-point sampling over (point/scale, normal) keeps the contact's boundary and its
    extreme normals, which are the ones that bound the motion cone.
    """
    points = np.atleast_2d(np.asarray(points, float))
    normals = np.atleast_2d(np.asarray(normals, float))
    idx = farthest_point_subset(np.hstack([points / scale, normals]), n_samples)
    return points[idx], normals[idx]


def sample_parametric_joint(surface, n_samples: int = SAMPLES_3D, u_range=(0.0, 1.0), v_range=None):
    """Sample a parametric contact ``surface(u[, v]) -> (point, normal)`` on a regular grid (Theorem 3.2).

    With ``v_range`` None the contact is a 2D joint (a curve, ``surface(u)``), otherwise a 3D
    joint on ``u_range × v_range`` with about ``n_samples`` grid points.
    """
    if v_range is None:
        us = np.linspace(*u_range, n_samples)
        pn = [surface(u) for u in us]
    else:
        m = max(2, int(round(np.sqrt(n_samples))))
        pn = [surface(u, v) for u in np.linspace(*u_range, m) for v in np.linspace(*v_range, m)]
    pts = np.array([p for p, _ in pn], float)
    nrm = np.array([n for _, n in pn], float)
    return pts, nrm / np.linalg.norm(nrm, axis=1, keepdims=True)


@dataclass
class MotionCone:
    """V = {v : rows @ v ≥ 0} (Eq. 1 in half-space form)."""

    rows: np.ndarray

    @property
    def dim(self) -> int:
        return self.rows.shape[1]

    def contains(self, v, tol: float = 1e-9) -> bool:
        v = np.asarray(v, float)
        if len(self.rows) == 0:
            return True
        return bool(np.all(self.rows @ v >= -tol * max(1.0, np.linalg.norm(v))))

    def intersect(self, other: MotionCone) -> MotionCone:
        return MotionCone(np.vstack([self.rows, other.rows]))

    def translational(self) -> MotionCone:
        """T(·) of Eq. 11: the translations t with (t, 0) ∈ V, i.e. the rows' normal part only."""
        rows = self.rows[:, : self.dim // 2] if self.dim == 6 else self.rows[:, :2]
        return MotionCone(_unique_rows(_unit_rows(rows)))


def contact_motion_cone(points, normals, ref=(0.0, 0.0, 0.0), scale: float = 1.0, planar_basis=None) -> MotionCone:
    """Rigid motion cone of part B relative to A for one contact or joint (Eq. 1)."""
    if planar_basis is None:
        return MotionCone(generalized_normals(points, normals, ref, scale))
    return MotionCone(planar_generalized_normals(points, normals, planar_basis, ref, scale))


def _unit_rows(a: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(a, axis=1, keepdims=True)
    keep = n[:, 0] > 1e-12
    return a[keep] / n[keep]


def _unique_rows(a: np.ndarray, decimals: int = 9) -> np.ndarray:
    if len(a) == 0:
        return a
    _, idx = np.unique(np.round(a, decimals), axis=0, return_index=True)
    return a[np.sort(idx)]


@dataclass
class CircularCone:
    """The largest circular cone K(axis, half_angle) inside a translational motion cone.

    ``half_angle_deg`` is 180 when nothing constrains the part, 90 for a single planar
    contact, 0 when at most a single direction (or a lower-dimensional set) is left, in which
    case ``removable`` tells whether any removal direction exists at all.
    """

    axis: np.ndarray | None
    half_angle_deg: float
    removable: bool

    def contains_direction(self, d, tol_deg: float = 1e-6) -> bool:
        if self.axis is None:
            return self.half_angle_deg >= 180.0
        d = np.asarray(d, float) / np.linalg.norm(d)
        return bool(np.degrees(np.arccos(np.clip(d @ self.axis, -1, 1))) <= self.half_angle_deg + tol_deg)


def largest_circular_cone(normals) -> CircularCone:
    """Axis and half-angle of the largest circular cone in {t : n̂_k · t ≥ 0 ∀k}.

    Method: K(d, α) lies in the half-space n̂·t ≥ 0 iff n̂·d ≥ sin α (|d| = |n̂| = 1), so
    sin α* = max_{|d|=1} min_k n̂_k·d, a small SOCP. Its objective is homogeneous, so for α* > 0
    it is the least-distance program  min ‖x‖ s.t. N x ≥ 1  (3 variables, one row per normal):
    with x* its solution, sin α* = 1/‖x*‖ and the axis is x*/‖x*‖ (scaling any feasible (d, s) by
    1/s gives a feasible x of norm 1/s, and back). Equivalently ‖x*‖⁻¹ is the distance from the
    origin to the convex hull of the normals. No feasible x means α* ≤ 0: at most a
    lower-dimensional set of directions (e.g. the single direction of a mortise and tenon) or
    none is left.

    Solved exactly by Lawson & Hanson's reduction of the LDP to NNLS (:func:`_least_distance`).
    It was an osqp QP: on 200 sampled normals of a steep 3D joint osqp needed up to 139 000 ADMM
    iterations (220 ms) at the 1e-10 tolerances, where NNLS takes ~0.06 ms and gives the same
    axis to 1e-15.
    """
    n = _unique_rows(_unit_rows(np.atleast_2d(np.asarray(normals, float)).reshape(-1, np.shape(normals)[-1])))
    if len(n) == 0:
        return CircularCone(None, 180.0, True)
    if n.shape[1] == 2:
        n = np.column_stack([n, np.zeros(len(n))])
    x = _least_distance(n)
    if x is not None and np.all(np.isfinite(x)) and 0 < np.linalg.norm(x) < 1e8:
        axis = x / np.linalg.norm(x)
        s = float(np.min(n @ axis))  # the exact max-min value along this axis
        if s > 0:
            return CircularCone(axis, float(np.degrees(np.arcsin(min(1.0, s)))), True)
    return CircularCone(None, 0.0, _has_nonzero_direction(n))


def _least_distance(n: np.ndarray) -> np.ndarray | None:
    """min ‖x‖ s.t. n x ≥ 1, or None when no x is feasible (Lawson & Hanson, *Solving Least
    Squares Problems*, Ch. 23, algorithm LDP): with u ≥ 0 the NNLS solution of
    min ‖E u − f‖, E = [nᵀ; 1ᵀ], f = (0, …, 0, 1), and r = E u − f, x = −r[:d] / r[d];
    r = 0 means the constraints are incompatible.

    scipy's nnls (its 1.15+ rewrite; scipy issue #25389) can stop at a point that is not optimal:
    on 4 of 300 rings of normals its answer broke the KKT conditions (Eᵀ(f − E u) ≤ 0), and
    the x it gave violated the constraints. So its answer is checked, and where the test fails
    the problem is solved again by the bounded-variable least squares of ``lsq_linear`` (BVLS,
    exact on all 300, ~8× slower)."""
    k, d = n.shape
    e = np.vstack([n.T, np.ones((1, k))])
    f = np.zeros(d + 1)
    f[d] = 1.0
    u, _ = nnls(e, f)
    if np.max(e.T @ (f - e @ u)) > LDP_KKT_TOL:
        u = lsq_linear(e, f, bounds=(0.0, np.inf), method="bvls", tol=1e-14).x
    r = e @ u - f
    if not np.linalg.norm(r) > 1e-12 or not r[d] < 0:
        return None
    return -r[:d] / r[d]


def _has_nonzero_direction(n: np.ndarray) -> bool:
    """Whether {t : n t ≥ 0} ≠ {0}: a null direction of n, or some t with n t ≥ 0 and Σ n t = 1."""
    if np.linalg.matrix_rank(n, tol=1e-9) < n.shape[1]:
        return True
    k, d = n.shape
    A = sp.vstack([sp.csc_matrix(n), sp.csc_matrix(n.sum(axis=0, keepdims=True))], format="csc")
    l = np.concatenate([np.zeros(k), [1.0]])
    u = np.full(k + 1, np.inf)
    res = QP(sp.eye(d, format="csc"), np.zeros(d), A, l, u).solve()
    return res.solved and not res.infeasible


def translational_normals_towards(contacts, part: str, neighbours) -> np.ndarray:
    """Unit normals n̂ oriented from each neighbour into ``part``, for the contacts between them.

    The translations t of ``part`` that separate it from the neighbours are those with
    n̂·t ≥ 0 for every row (the translational part T(V) of each joint motion cone).
    """
    rows = []
    for c in contacts:
        if c.part_b == part and c.part_a in neighbours:
            rows.append(c.normals)
        elif c.part_a == part and c.part_b in neighbours:
            rows.append(-c.normals)
    if not rows:
        return np.zeros((0, 3))
    return _unique_rows(_unit_rows(np.vstack(rows)))


def part_motion_cone(contacts, part: str, placed) -> MotionCone:
    """Eq. 11: V_j = ∩_{i<j, i∈A(j)} T(V_ij), the translations that take ``part`` out of ``placed``."""
    return MotionCone(translational_normals_towards(contacts, part, set(placed)))


def disassembly_cone(contacts, part: str, placed) -> CircularCone:
    """The largest circular cone K(-d, α) of removal directions in the part motion cone."""
    return largest_circular_cone(part_motion_cone(contacts, part, placed).rows)
