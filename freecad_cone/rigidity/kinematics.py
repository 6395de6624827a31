"""Zero modes at the level of rigid bodies: rigid-body motion, trivial spins and mechanisms.

Every part is elastic, so K + J has a zero mode exactly where every body moves rigidly and no joint
is strained: the null space of the body-level constraint matrix C = A Φ (Φ maps body twists to node
displacements).  Working with 6 unknowns per body makes the count exact instead of depending on an
eigenvalue threshold, and the same null space deflates the sparse eigenproblem.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp

from .system import FESystem
from .twists import rigid_basis

__all__ = ["ZeroModes", "body_twist_basis", "zero_modes"]


@dataclass
class ZeroModes:
    """Body-level zero modes; twist coordinates are (v at centroid, ω·L_b) per free body, 6 each."""

    free_bodies: list[int]  # indices into system.bodies that are not grounded
    lengths: np.ndarray  # L_b per free body
    null: np.ndarray  # (6B × nz) orthonormal
    rigid: int
    trivial: int
    mechanisms: np.ndarray  # (6B × m) orthonormal, orthogonal to rigid motions and trivial spins
    trivial_by_body: dict[int, int]
    reference: int | None  # body that the mechanism motions are shown relative to (ungrounded case)

    @property
    def n_mechanisms(self) -> int:
        return self.mechanisms.shape[1]


def body_twist_basis(system: FESystem, free_bodies: list[int], lengths: np.ndarray) -> sp.csr_matrix:
    """Φ: (3N × 6B) node displacements of each free body's twists."""
    rows, cols, vals = [], [], []
    for k, b in enumerate(free_bodies):
        body = system.bodies[b]
        B = rigid_basis(system.nodes[body.nodes], body.centroid, lengths[k]).reshape(len(body.nodes), 3, 6)
        r = (3 * body.nodes[:, None, None] + np.arange(3)[None, :, None]) + np.zeros((1, 1, 6), dtype=np.int64)
        c = np.broadcast_to(6 * k + np.arange(6), B.shape)
        rows.append(r.ravel())
        cols.append(c.ravel())
        vals.append(B.ravel())
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(3 * system.n_nodes, 6 * len(free_bodies))).tocsr()


def _constraint_matrix(system: FESystem, Phi: sp.csr_matrix) -> np.ndarray:
    blocks = [jc.A @ Phi[jc.dofs].toarray() for jc in system.joints if len(jc.A)]
    for dofs, w, _ in system.extra_K:
        blocks.append(w[None, :] @ Phi[dofs].toarray())
    for c in system.contacts:
        # up to 12 rows (two bodies) with the same null space as the contact's 3 rows per spring point,
        # scaled like one row; sqrt(stiffness) weights, so a zero-stiffness row would not count
        GP = sp.csr_matrix(sp.diags(np.sqrt(c.stiffness / c.stiffness.max())) @ c.G @ Phi)
        cols = np.unique(GP.indices)
        if len(cols) == 0:
            continue
        R = np.linalg.qr(GP[:, cols].toarray(), mode="r")
        row = np.zeros((R.shape[0], Phi.shape[1]))
        row[:, cols] = R / np.sqrt(len(c.points))
        blocks.append(row)
    return np.vstack(blocks) if blocks else np.zeros((0, Phi.shape[1]))


def _null(C: np.ndarray, n: int, tol: float) -> np.ndarray:
    if C.shape[0] == 0:
        return np.eye(n)
    _, s, vt = np.linalg.svd(C, full_matrices=True)
    rank = int((s > tol).sum())
    return vt[rank:].T


def zero_modes(system: FESystem, rtol: float = 1e-8) -> ZeroModes:
    free = [b for b, body in enumerate(system.bodies) if not system.fixed[body.nodes[0]]]
    lengths = np.array([max(np.sqrt(np.trace(system.bodies[b].second_moment) / system.bodies[b].volume), 1e-6)
                        for b in free])
    Phi = body_twist_basis(system, free, lengths)
    C = _constraint_matrix(system, Phi)
    n = 6 * len(free)
    smax = np.linalg.norm(C, 2) if C.size else 1.0
    tol = rtol * max(smax, 1e-30)
    Z = _null(C, n, tol)
    grounded = bool(system.fixed.any())
    # rigid motions of everything together (about the world origin)
    R = np.zeros((n, 0))
    if not grounded and n:
        R = np.zeros((n, 6))
        for k, b in enumerate(free):
            c = system.bodies[b].centroid
            R[6 * k : 6 * k + 3, :3] = np.eye(3)
            R[6 * k : 6 * k + 3, 3:] = -np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
            R[6 * k + 3 : 6 * k + 6, 3:] = np.eye(3) * lengths[k]  # q_ω = ω L
        R = la.orth(R)
    # trivial spins: one body turning about its own symmetry axis while all its joints hold
    T, by_body = [], {}
    for k, b in enumerate(free):
        axes = system.bodies[b].symmetry_axes
        if len(axes) == 0:
            continue
        cols = slice(6 * k, 6 * k + 6)
        Nb = _null(C[:, cols], 6, tol)
        if Nb.shape[1] == 0:
            continue
        Tb = np.zeros((6, len(axes)))
        Tb[3:, :] = axes.T
        u, s, vt = np.linalg.svd(Nb.T @ Tb)
        keep = s > 0.99  # the mesh's principal axis is a little off the line through the joints
        if not keep.any():
            continue
        spins = Nb @ u[:, : len(s)][:, keep]  # the null-space side of each near-coincident pair: exact zero modes
        full = np.zeros((n, spins.shape[1]))
        full[cols] = spins
        T.append(full)
        by_body[b] = int(keep.sum())
    RT = np.hstack([R] + T) if (T or R.size) else np.zeros((n, 0))
    Q = la.orth(RT) if RT.size else np.zeros((n, 0))
    rigid = R.shape[1]
    trivial = Q.shape[1] - rigid
    if Q.shape[1]:
        Zp = Z - Q @ (Q.T @ Z)
    else:
        Zp = Z
    mech = np.zeros((n, 0))
    if Zp.size:  # Z is orthonormal: what is left of it has singular values 1 or round-off
        u, s, _ = np.linalg.svd(Zp, full_matrices=False)
        mech = u[:, s > 1e-6]
    if trivial == 0:  # e.g. a single free body: its spins are rigid-body motions
        by_body = {}
    ref = None
    if not grounded and free:
        counts = {}
        for jc in system.joints:
            for p in jc.parts:
                counts[p] = counts.get(p, 0) + 1
        ref = max(range(len(free)), key=lambda k: (counts.get(system.bodies[free[k]].part, 0),
                                                    system.bodies[free[k]].volume))
    return ZeroModes(free, lengths, Z, rigid, trivial, mech, by_body, ref)


def describe_motion(system: FESystem, zm: ZeroModes, q: np.ndarray) -> list[dict]:
    """Per moving part: velocity of its centroid (mm) and angular velocity (rad) in mechanism ``q``,
    relative to the reference body when nothing is grounded, scaled so the fastest point moves 1 mm."""
    q = q.copy()
    if zm.reference is not None:
        k0 = zm.reference
        c0 = system.bodies[zm.free_bodies[k0]].centroid
        v0, w0 = q[6 * k0 : 6 * k0 + 3].copy(), q[6 * k0 + 3 : 6 * k0 + 6] / zm.lengths[k0]
        for k, b in enumerate(zm.free_bodies):
            c = system.bodies[b].centroid
            q[6 * k : 6 * k + 3] -= v0 + np.cross(w0, c - c0)
            q[6 * k + 3 : 6 * k + 6] -= w0 * zm.lengths[k]
    out = []
    for k, b in enumerate(zm.free_bodies):
        body = system.bodies[b]
        v, w = q[6 * k : 6 * k + 3], q[6 * k + 3 : 6 * k + 6] / zm.lengths[k]
        for axis in body.symmetry_axes if b in zm.trivial_by_body else []:
            w = w - axis * np.dot(w, axis)  # its own spin is trivial
        out.append((body.part, v, w, np.linalg.norm(v) + np.linalg.norm(w) * zm.lengths[k]))
    scale = max((o[3] for o in out), default=0.0)
    if scale <= 0:
        return []
    return [{"part": p, "velocity": (v / scale).tolist(), "angular_velocity": (w / scale).tolist()}
            for p, v, w, m in out if m > 1e-6 * scale]
