"""Squared distances from many vectors to one finitely generated cone, for a cone that moves a little
from call to call.

dist²(f, cone(A)) = min_{λ ≥ 0} ‖f − Aλ‖² is one NNLS problem per f. ``scipy.optimize.nnls`` takes
one right-hand side per call (~0.1 ms each); the realiser asks for 10–60 of them per candidate
joint, over thousands of candidates whose sampled normals barely move between neighbouring
candidates (Nelder–Mead steps). So the optimal passive set (columns with λ > 0) of every f is kept
and tried first, for all f at once: a batched least-squares solve on those columns, then the KKT
test — λ > 0 on them and Aᵀr ≤ tol on every column — which proves the point optimal (the problem
is convex). Only the vectors that fail it are re-solved by scipy's nnls, whose answer gives their
new passive set. The result is the NNLS optimum either way; the projection onto a closed convex
cone is unique, so the distance does not depend on which λ reached it.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

#: KKT tolerance on Aᵀr for unit right-hand sides (columns of A are unit-ish generalised normals)
KKT_TOL = 1e-11


class ConeDistances:
    """``d(A, F)`` → Σ_k dist²(F_k, cone(columns of A)) for the rows F_k of F (``d.each``: per row).
    One instance per family of calls with the same F (the warm start is per row of F and per
    column index of A)."""

    def __init__(self):
        self._passive: list[np.ndarray] | None = None
        self._padded = None  # (idx, used, largest column index) of the passive sets, padded to one width
        self.warm_hits = 0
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
        m = a.shape[1]
        dist = np.full(k, np.nan)
        passive = self._passive
        if passive is not None and len(passive) == k and self._padded[2] < m:
            dist = self._warm(a, faces, *self._padded[:2])
        todo = np.flatnonzero(np.isnan(dist))
        self.warm_hits += k - len(todo)
        if len(todo):
            if passive is None or len(passive) != k:
                passive = [np.zeros(0, int)] * k
            passive = list(passive)
            for i in todo:
                lam, res = nnls(a, faces[i])
                dist[i] = res * res
                passive[i] = np.flatnonzero(lam > 0)
            self.cold_solves += len(todo)
            self._set_passive(passive, a.shape[0])
        return dist

    def _set_passive(self, passive, d: int) -> None:
        self._passive = passive
        p = max(1, max(len(q) for q in passive))
        if p > d:  # not a basic solution (cannot happen for nnls's): no warm start
            self._padded = (None, None, np.inf)
            return
        idx = np.zeros((len(passive), p), int)
        used = np.zeros((len(passive), p), bool)
        for i, q in enumerate(passive):
            idx[i, :len(q)] = q
            used[i, :len(q)] = True
        self._padded = (idx, used, int(idx.max()))

    @staticmethod
    def _warm(a, faces, idx, used) -> np.ndarray:
        """Distances of the rows whose remembered passive set is still optimal; NaN for the others."""
        k = len(faces)
        p = idx.shape[1]
        cols = a.T[idx] * used[:, :, None]  # (k, p, d): the passive columns, zero padding
        gram = cols @ cols.transpose(0, 2, 1)  # (k, p, p)
        gram += np.eye(p)[None] * (~used)[:, :, None]  # identity on the padding: λ = 0 there
        rhs = np.einsum("kpd,kd->kp", cols, faces)
        try:
            lam = np.linalg.solve(gram, rhs[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            return np.full(k, np.nan)
        r = faces - np.einsum("kpd,kp->kd", cols, lam)
        grad = r @ a  # (k, m): Aᵀr per row
        ok = np.all((lam > 0) | ~used, axis=1) & (np.max(grad, axis=1) <= KKT_TOL)
        return np.where(ok, np.einsum("kd,kd->k", r, r), np.nan)
