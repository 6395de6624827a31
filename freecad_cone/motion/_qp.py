"""Thin wrapper around osqp: accurate settings, polished solutions, and a quiet stdout.

osqp's C core prints "Polishing not needed ..." on stdout even with ``verbose=False``; the CLI
writes JSON on stdout, so the file descriptor is silenced around each call.
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

SETTINGS = {
    "verbose": False,
    "eps_abs": 1e-10,
    "eps_rel": 1e-10,
    "eps_prim_inf": 1e-12,
    "eps_dual_inf": 1e-12,
    "max_iter": 200000,
    "polishing": True,
    "polish_refine_iter": 10,
    "warm_starting": True,
}

SOLVED = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
INFEASIBLE = (osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE, osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE)


@contextlib.contextmanager
def quiet_stdout():
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, ValueError, OSError):  # e.g. pytest capture or FreeCAD's console object
        fd = 1
    sys.stdout.flush()
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


@dataclass
class QPResult:
    x: np.ndarray
    y: np.ndarray
    status: str
    solved: bool
    infeasible: bool
    polished: bool
    iterations: int


class QP:
    """min ½ xᵀPx + qᵀx  s.t.  l ≤ Ax ≤ u, set up once; ``solve(q=...)`` re-solves warm-started."""

    def __init__(self, P, q, A, l, u, **settings):
        self.n = P.shape[0]
        self._solver = osqp.OSQP()
        opts = {**SETTINGS, **settings}
        with quiet_stdout():
            self._solver.setup(sp.triu(sp.csc_matrix(P), format="csc"), np.asarray(q, float), sp.csc_matrix(A),
                               np.asarray(l, float), np.asarray(u, float), **opts)

    def warm_start(self, x=None, y=None) -> None:
        """Start the next solve from this primal and/or dual point (instead of the last solution)."""
        kw = {k: np.asarray(v, float) for k, v in (("x", x), ("y", y)) if v is not None}
        if kw:
            self._solver.warm_start(**kw)

    def solve(self, q=None, l=None, u=None) -> QPResult:
        upd = {k: np.asarray(v, float) for k, v in (("q", q), ("l", l), ("u", u)) if v is not None}
        with quiet_stdout():
            if upd:
                self._solver.update(**upd)
            r = self._solver.solve(raise_error=False)
        st = r.info.status_val
        return QPResult(
            x=np.array(r.x, dtype=float) if r.x is not None else np.full(self.n, np.nan),
            y=np.array(r.y, dtype=float) if r.y is not None else np.array([]),
            status=str(r.info.status),
            solved=st in SOLVED,
            infeasible=st in INFEASIBLE,
            polished=r.info.status_polish == 1,
            iterations=int(r.info.iter),
        )
