"""Squared distances from many vectors to one finitely generated cone, for a cone that moves a little
from call to call.

dist²(f, cone(A)) = min_{λ ≥ 0} ‖f − Aλ‖² is one NNLS problem per f. ``scipy.optimize.nnls`` takes
one right-hand side per call (~0.1 ms each); the realiser asks for 10–60 of them per candidate
joint, over thousands of candidates whose sampled normals barely move between neighbouring
candidates (Nelder–Mead steps). So the optimal passive set (columns with λ > 0) of every f is kept
and tried first, for all f at once: a batched least-squares solve on those columns, then the KKT
test — λ > 0 on them and Aᵀr ≤ tol on every column — which proves the point optimal (the problem
is convex). The vectors that fail it get Lawson–Hanson's active-set steps, batched over them, from
there (a least-squares point with a non-positive λ: step back from the last feasible point until
a λ reaches 0 and drop that column; a feasible one that is not optimal: add the steepest column),
each proved by the same test, while the steps are cheaper than nnls on the rows left
(:func:`_worth_a_step`). Only the rest are solved by scipy's nnls (it has no warm start), whose
answer gives their new passive set.

The steps began as up to three simplified ones (drop every non-positive column, else add one; no
step back). On the Horse-sized case's first joints that left ~1.7·10⁴ nnls solves per joint,
0.1 ms each and half of the realisation's time; the full steps leave ~10², and the joints' time
fell by a quarter (the same parameters to 4 decimals: the distances differ in the last bits).
The result is the NNLS optimum either way; the projection onto a closed convex cone is unique,
so the distance does not depend on which λ reached it.
"""

from __future__ import annotations

import contextlib
import functools

import numpy as np
from scipy.optimize import nnls

#: KKT tolerance on Aᵀr for unit right-hand sides (columns of A are unit-ish generalised normals)
KKT_TOL = 1e-11
#: batched Lawson–Hanson steps per dimension of the space before a row goes to nnls
STEPS_PER_DIMENSION = 4


@functools.lru_cache(maxsize=16)
def _eye(p: int) -> np.ndarray:
    e = np.eye(p)
    e.flags.writeable = False
    return e


def _worth_a_step(rows: int, d: int, m: int) -> bool:
    """Whether a batched step is cheaper than nnls on the ``rows`` left (d × m problems). Measured:
    a step ~120 µs whatever the rows; nnls ~11 µs per row at 3 × 50 (2D joints), ~83 µs at
    6 × 220 (3D). So the 2D rows that the remembered sets leave go straight to nnls unless there
    are many, while in 3D the steps win from two rows on (the Horse-sized case's realisation had
    ~1.7·10⁴ nnls solves per joint; the steps leave ~10²)."""
    return rows * (5.0 + 0.06 * d * m) > 120.0


class ConeDistances:
    """``d(A, F)`` → Σ_k dist²(F_k, cone(columns of A)) for the rows F_k of F (``d.each``: per row;
    ``d.each_many``: for several A at once). One instance per family of calls with the same F (the
    warm start is per row of F and per column index of A, and per lane: see :meth:`each_many`)."""

    def __init__(self):
        self._passive = {}  # lane → (idx, used, largest column index): each row's passive set, padded to d
        self.warm_hits = 0
        self.repaired = 0
        self.cold_solves = 0

    def __call__(self, a: np.ndarray, faces: np.ndarray) -> float:
        return float(self.each(a, faces).sum())

    def each(self, a: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """dist²(F_k, cone(A)) per row F_k."""
        return self.each_many(np.asarray(a, float)[None], faces)[0]

    def each_many(self, a: np.ndarray, faces: np.ndarray, lanes=None) -> np.ndarray:
        """(L, k): dist²(F_k, cone(A_l)) for each of the L matrices ``a`` (L, d, m), solved as one
        batch. ``lanes``: each A_l's key for the remembered passive sets (several searches in
        lockstep keep their own; default None, one shared). A key without sets of its own starts
        from the shared ones; each key then keeps the sets of its last A_l. ``faces`` (L, k, d):
        each A_l its own rows F_k."""
        a = np.asarray(a, float)
        faces = np.asarray(faces, float)
        n_a, d, m = a.shape
        k = faces.shape[-2] if faces.ndim == 3 else len(faces)
        if k == 0:
            return np.zeros((n_a, 0))
        lanes = [None] * n_a if lanes is None else list(lanes)
        idx, used = np.zeros((n_a * k, d), int), np.zeros((n_a * k, d), bool)
        remembered = np.zeros(n_a * k, bool)  # rows that start from a remembered set
        for g, key in enumerate(lanes):
            sets = self._passive.get(key, self._passive.get(None))
            if sets is not None and len(sets[0]) == k and sets[2] < m:
                idx[g * k:(g + 1) * k], used[g * k:(g + 1) * k] = sets[0], sets[1]
                remembered[g * k:(g + 1) * k] = True
        # each row's matrix, and its right-hand side
        if faces.ndim == 3:
            rhs = faces.reshape(n_a * k, d)
        else:
            rhs = faces if n_a == 1 else np.tile(faces, (n_a, 1))
        of = None if n_a == 1 else np.repeat(np.arange(n_a), k)
        dist = self._active_set(a, of, rhs, idx, used, remembered)
        todo = np.flatnonzero(np.isnan(dist))
        for i in todo:
            lam_i, res = nnls(a[0 if of is None else of[i]], rhs[i])
            dist[i] = res * res
            q = np.flatnonzero(lam_i > 0)[:d]
            idx[i], used[i] = 0, False
            idx[i, :len(q)], used[i, :len(q)] = q, True
        self.cold_solves += len(todo)
        for g, key in enumerate(lanes):
            ig, ug = idx[g * k:(g + 1) * k], used[g * k:(g + 1) * k]
            self._passive[key] = (ig, ug, int(ig[ug].max()) if ug.any() else -1)
        return dist.reshape(n_a, k)

    def _active_set(self, a, of, faces, idx, used, remembered) -> np.ndarray:
        """Lawson–Hanson, batched over the rows (row i: A = a[of[i]], or a[0] when ``of`` is None;
        right-hand side faces[i]), from each row's remembered passive set (``idx``, ``used``:
        updated in place). Distances where the KKT test proves the optimum, NaN where a row did
        not get there within its steps (or its set filled up or went singular)."""
        k, p = idx.shape
        dist, z, grad = self._warm(a, of, faces, idx, used)
        self.warm_hits += int(np.count_nonzero(~np.isnan(dist) & remembered))
        live = np.flatnonzero(np.isnan(dist))
        x = np.zeros((k, p))
        has_x = np.zeros(k, bool)  # x: a feasible point (λ > 0 on the set) to step back towards
        m = a.shape[2]
        for _ in range(STEPS_PER_DIMENSION * p):
            if not _worth_a_step(len(live), p, m):
                break
            live = live[~np.isnan(z[live]).any(axis=1)]  # a singular set: nnls decides
            if not len(live):
                break
            u, zl, xl, hx = used[live], z[live], x[live], has_x[live]
            neg = u & (zl <= 0)
            back = neg.any(axis=1)
            # an infeasible least-squares point: step from x towards it until a λ reaches 0 and drop
            # that column (without a feasible x yet: drop every non-positive one)
            step = back & hx
            if step.any():
                xs, zs, ns = xl[step], zl[step], neg[step]
                with np.errstate(divide="ignore", invalid="ignore"):
                    ratio = np.where(ns, xs / (xs - zs), np.inf)
                ratio[np.isnan(ratio)] = 0.0  # np.nan_to_num(nan=0, posinf=inf): −inf cannot occur (x ≥ 0 ≥ z)
                first = ratio.argmin(axis=1)
                t = np.minimum(np.maximum(ratio[np.arange(len(first)), first], 0.0), 1.0)[:, None]
                xs = xs + t * (zs - xs)
                gone = (xs <= 0.0) & u[step]
                gone[np.arange(len(first)), first] = True
                xs[gone] = 0.0
                xl[step], u[step] = xs, u[step] & ~gone
            u[back & ~hx] &= ~neg[back & ~hx]
            # a feasible one that is not optimal: it is the new x; the steepest column joins the set
            grow = ~back
            xl[grow], hx[grow] = zl[grow], True
            full = grow & u.all(axis=1)
            g = np.flatnonzero(grow & ~full)
            if len(g):
                gg = grad[live[g]].copy()
                gg[np.nonzero(u[g])[0], idx[live[g]][u[g]]] = -np.inf  # the set's own columns
                slot = (~u[g]).argmax(axis=1)
                idx[live[g], slot] = gg.argmax(axis=1)
                u[g, slot] = True
                xl[g, slot] = 0.0
            used[live], x[live], has_x[live] = u, xl, hx
            live = live[~full]  # a full set that is not optimal: nnls decides
            dt, z[live], grad[live] = self._warm(a, None if of is None else of[live], faces[live], idx[live],
                                                 used[live])
            dist[live] = dt
            self.repaired += int(np.count_nonzero(~np.isnan(dt)))
            live = live[np.isnan(dt)]
        return dist

    @staticmethod
    def _warm(a, of, faces, idx, used):
        """(distances, λ, Aᵀr) of least squares on each row's columns idx[used] of its A = a[of]:
        the distance where the KKT conditions prove it the NNLS optimum, NaN elsewhere."""
        k, p = idx.shape
        one = of is None  # one A for every row: the arithmetic of a single matrix (r @ A below)
        cols = (a[0].T[idx] if one else a.transpose(0, 2, 1)[of[:, None], idx]) * used[:, :, None]  # (k, p, d)
        gram = cols @ cols.transpose(0, 2, 1)  # (k, p, p)
        gram += _eye(p)[None] * (~used)[:, :, None]  # identity on the padding: λ = 0 there
        rhs = np.einsum("kpd,kd->kp", cols, faces)
        try:
            lam = np.linalg.solve(gram, rhs[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:  # a singular set: row by row, λ = NaN on the singular ones
            lam = np.full((k, p), np.nan)
            for i in range(k):
                with contextlib.suppress(np.linalg.LinAlgError):
                    lam[i] = np.linalg.solve(gram[i], rhs[i])
        r = faces - np.einsum("kpd,kp->kd", cols, lam)
        grad = r @ a[0] if one else np.einsum("kd,kdm->km", r, a[of])  # (k, m): Aᵀr per row
        ok = ((lam > 0) | ~used).all(axis=1) & (grad.max(axis=1) <= KKT_TOL)  # methods: cheaper than np.all/np.max
        return np.where(ok, np.einsum("kd,kd->k", r, r), np.nan), lam, grad
