"""Squared distances from many vectors to one finitely generated cone, for a cone that moves a little
from call to call.

dist²(f, cone(A)) = min_{λ ≥ 0} ‖f − Aλ‖² is one NNLS problem per f. ``scipy.optimize.nnls`` takes
one right-hand side per call (~0.1 ms each); the realiser asks for 10–60 of them per candidate
joint, over thousands of candidates whose sampled normals barely move between neighbouring
candidates (Nelder–Mead steps). So the optimal passive set (columns with λ > 0) of every f is kept
and tried first, for all f at once: a batched least-squares solve on those columns, then the KKT
test — λ > 0 on them and Aᵀr ≤ tol on every column — which proves the point optimal (the problem
is convex). The vectors that fail it get up to :data:`REPAIR_STEPS` batched Lawson–Hanson steps
from there (drop the columns whose λ is not positive, else add the steepest one), each proved
by the same test: in 3D a small move often changes the optimal set by a column or two (on the
slope's realisation the steps fixed 11 306 of the 20 229 sets that failed, and the cold solves
fell from 23 697 to 8 923). Only the rest are re-solved by scipy's nnls (scipy's has no warm
start), whose answer gives their new passive set. The result is the NNLS optimum either way;
the projection onto a closed convex cone is unique, so the distance does not depend on which λ
reached it.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

#: KKT tolerance on Aᵀr for unit right-hand sides (columns of A are unit-ish generalised normals)
KKT_TOL = 1e-11
#: batched Lawson–Hanson steps tried from the remembered sets before a row goes to nnls
REPAIR_STEPS = 3


class ConeDistances:
    """``d(A, F)`` → Σ_k dist²(F_k, cone(columns of A)) for the rows F_k of F (``d.each``: per row).
    One instance per family of calls with the same F (the warm start is per row of F and per
    column index of A)."""

    def __init__(self):
        self._passive = None  # (idx, used, largest column index): each row's passive set, padded to d
        self.warm_hits = 0
        self.repaired = 0
        self.cold_solves = 0

    def __call__(self, a: np.ndarray, faces: np.ndarray) -> float:
        return float(self.each(a, faces).sum())

    def each(self, a: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """dist²(F_k, cone(A)) per row F_k."""
        a = np.asarray(a, float)
        faces = np.asarray(faces, float)
        k = len(faces)
        if k == 0:
            return np.zeros(0)
        d, m = a.shape
        dist = np.full(k, np.nan)
        if self._passive is not None and len(self._passive[0]) == k and self._passive[2] < m:
            idx, used = self._passive[0].copy(), self._passive[1].copy()
            dist, lam, grad = self._warm(a, faces, idx, used)
            todo = np.flatnonzero(np.isnan(dist))
            self.warm_hits += k - len(todo)
            failed = len(todo)
            for _ in range(REPAIR_STEPS):  # Lawson–Hanson steps from the remembered sets, batched
                if not len(todo):
                    break
                u, lt, gt = used[todo], lam[todo], grad[todo]
                neg = u & (lt <= 0)
                drop = neg.any(axis=1)
                u[neg] = False  # infeasible: drop the non-positive columns
                grow = ~drop & (~u).any(axis=1)  # else take the steepest column into a free slot
                rows = np.flatnonzero(grow)
                slot = np.argmax(~u[rows], axis=1)
                idx[todo[rows], slot] = np.argmax(gt[rows], axis=1)
                u[rows, slot] = True
                used[todo] = u
                dt, lam[todo], grad[todo] = self._warm(a, faces[todo], idx[todo], used[todo])
                dist[todo] = dt
                todo = todo[np.isnan(dt)]
            self.repaired += failed - len(todo)
        else:
            idx, used = np.zeros((k, d), int), np.zeros((k, d), bool)
            todo = np.arange(k)
        for i in todo:
            lam_i, res = nnls(a, faces[i])
            dist[i] = res * res
            q = np.flatnonzero(lam_i > 0)[:d]
            idx[i], used[i] = 0, False
            idx[i, :len(q)], used[i, :len(q)] = q, True
        self.cold_solves += len(todo)
        self._passive = (idx, used, int(idx[used].max()) if used.any() else -1)
        return dist

    @staticmethod
    def _warm(a, faces, idx, used):
        """(distances, λ, Aᵀr) of least squares on each row's columns idx[used]: the distance where
        the KKT conditions prove it the NNLS optimum, NaN elsewhere."""
        k, p = idx.shape
        cols = a.T[idx] * used[:, :, None]  # (k, p, d): the passive columns, zero padding
        gram = cols @ cols.transpose(0, 2, 1)  # (k, p, p)
        gram += np.eye(p)[None] * (~used)[:, :, None]  # identity on the padding: λ = 0 there
        rhs = np.einsum("kpd,kd->kp", cols, faces)
        try:
            lam = np.linalg.solve(gram, rhs[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:  # a singular set: every row of this batch to nnls
            return np.full(k, np.nan), np.zeros((k, p)), np.zeros((k, a.shape[1]))
        r = faces - np.einsum("kpd,kp->kd", cols, lam)
        grad = r @ a  # (k, m): Aᵀr per row
        ok = np.all((lam > 0) | ~used, axis=1) & (np.max(grad, axis=1) <= KKT_TOL)
        return np.where(ok, np.einsum("kd,kd->k", r, r), np.nan), lam, grad
