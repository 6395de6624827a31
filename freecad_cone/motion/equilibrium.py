"""Static equilibrium of rigid parts with unilateral contacts (MOCCA §4), two dual ways with osqp.

Motion-based (Eq. 7/10): E = max_v wᵀv − ½vᵀv  s.t.  B v ≥ 0, where v stacks the generalised
velocities of the free parts, w their generalised loads and each row of B is a contact's
generalised normal (+ on part B's columns, − on part A's: Eq. 4). Force-based (Eq. 8):
E = min_{f,s} ½sᵀs  s.t.  Bᵀf + s = −w, f ≥ 0 (A_eq = Bᵀ, Wang et al. 2019). By strong duality the
two energies are equal (and v* = −s*); the assembly is in equilibrium iff E = 0.

Units: forces are divided by the total weight W of the free parts, moments by W·L with L the
model's length scale, so energies are dimensionless and ``relative_energy`` = E / (½‖w‖²) is 1
for parts that nothing holds. The verdict is ``relative_energy ≤ eq_tol``.

Friction (off by default): Coulomb with a linearised cone. In 3D each contact point gets
``friction_directions`` generators n̂ + μ(cos φ t₁ + sin φ t₂) (an inscribed pyramid, exact
along the tangent axes t₁, t₂ = the contact plane's axes built from the world axis least
aligned with n̂, so exact for sliding along world axes on axis-aligned contacts); in planar mode
the two generators n̂ ± μ t are exact. The generators replace the normals in both forms (the
motion-based form then describes associated-flow motions, which is what duality gives; the
equilibrium verdict is the force-based one either way).

Planar mode (3 DOF per part): parts are prisms along ``structure.prism_axis``; rows are
[n̂·e₁, n̂·e₂, (r × n̂)·e₃] and loads must lie in the plane.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.sparse as sp

from ..model import ModelError
from ._qp import QP
from .cones import SAMPLES_2D, farthest_point_subset, generalized_normals, planar_generalized_normals
from .shapes import plane_basis
from .structure import Structure

EQ_TOL = 1e-12
#: osqp's eps_abs = eps_rel. 1e-10 makes the two forms agree to ~1e-9 relative; about 1e-8 is
#: enough for verdicts (and 3-5× faster on assemblies of hundreds of parts).
SOLVER_EPS = 1e-10
FRICTION_DIRECTIONS = 8


@dataclass
class MotionSolution:
    energy: float
    relative_energy: float
    equilibrium: bool
    velocities: dict[str, np.ndarray]
    moving: list[str]
    status: str


@dataclass
class ForceSolution:
    energy: float
    relative_energy: float
    equilibrium: bool
    residual: dict[str, np.ndarray]  # s per free part: the extra wrench needed to balance it
    contact_forces: list[np.ndarray]  # resultant force on part B of each contact, in units of W
    status: str


class StaticSystem:
    """The contact rows B and the load builder of one structure (one stage of an assembly)."""

    def __init__(self, structure: Structure, planar: bool = False, friction: float | None = None,
                 friction_directions: int = FRICTION_DIRECTIONS, samples_2d: int = SAMPLES_2D,
                 eq_tol: float = EQ_TOL, eps: float = SOLVER_EPS):
        self.structure = structure
        self.eps = eps
        self.planar = planar
        if friction is not None and not (np.isfinite(friction) and friction >= 0):
            raise ModelError(f"friction coefficient must be a non-negative number, got {friction}")
        self.friction = friction or None
        self.eq_tol = eq_tol
        self.ref = structure.reference_point()
        self.scale = structure.length_scale
        if planar:
            if structure.prism_axis is None:
                raise ModelError("planar analysis needs parts that are prisms along one axis")
            e3 = np.asarray(structure.prism_axis, float)
            e1, e2 = plane_basis(e3)
            self.basis = (e1, e2, e3)
        else:
            self.basis = None
        self.dof = 3 if planar else 6
        self.free = [b.name for b in structure.bodies if not b.grounded]
        self.col = {n: k * self.dof for k, n in enumerate(self.free)}
        self.nv = self.dof * len(self.free)
        self._build_rows(friction_directions, samples_2d)
        self._mqp: QP | None = None
        self._fqp: QP | None = None
        self._last_motion: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (w, v*, osqp's y*)

    # -- rows ---------------------------------------------------------------------------------

    def _generators(self, normals: np.ndarray, directions: int) -> list[np.ndarray]:
        """Per generator, the (k, 3) force directions at the contact points."""
        mu = self.friction
        if mu is None:
            return [normals]
        if self.planar:
            t = np.cross(self.basis[2], normals)
            return [normals + mu * t, normals - mu * t]
        gens = []
        frames = [plane_basis(n) for n in normals]
        t1 = np.array([f[0] for f in frames])
        t2 = np.array([f[1] for f in frames])
        for d in range(directions):
            phi = 2 * np.pi * d / directions
            gens.append(normals + mu * (np.cos(phi) * t1 + np.sin(phi) * t2))
        return gens

    def _contact_points(self, c, samples_2d):
        if not self.planar:
            return c.points, c.normals
        rows = planar_generalized_normals(c.points, c.normals, self.basis, self.ref, self.scale)
        _, idx = np.unique(np.round(rows, 9), axis=0, return_index=True)
        idx = np.sort(idx)
        if c.kind != "planar" and len(idx) > samples_2d:
            idx = idx[farthest_point_subset(rows[idx], samples_2d)]
        return c.points[idx], c.normals[idx]

    def _build_rows(self, directions, samples_2d):
        # per contact and generator, a block of rows: +row on part B's columns, −row on part A's
        blocks, contact_ids, forces = [], [], []
        for ci, c in enumerate(self.structure.contacts):
            pts, nrm = self._contact_points(c, samples_2d)
            for g in self._generators(nrm, directions):
                if self.planar:
                    rows = planar_generalized_normals(pts, g, self.basis, self.ref, self.scale)
                else:
                    rows = generalized_normals(pts, g, self.ref, self.scale)
                blocks.append((c.part_a, c.part_b, rows))
                contact_ids.append(np.full(len(rows), ci))
                forces.append(g)
        d = self.dof
        r, data_rows, cols, vals = 0, [], [], []
        for part_a, part_b, rows in blocks:
            k = len(rows)
            for part, sign in ((part_b, 1.0), (part_a, -1.0)):
                if part in self.col:
                    data_rows.append(np.repeat(np.arange(r, r + k), d))
                    cols.append(np.tile(np.arange(self.col[part], self.col[part] + d), k))
                    vals.append(sign * rows.ravel())
            r += k
        self.nrows = r

        def cat(parts, dtype):
            return np.concatenate(parts) if parts else np.zeros(0, dtype)

        self.B = sp.csc_matrix((cat(vals, float), (cat(data_rows, int), cat(cols, int))), shape=(r, self.nv))
        self.row_contact = cat(contact_ids, int)
        self.row_force = np.vstack(forces) if forces else np.zeros((0, 3))  # 3D force direction of each row

    # -- loads --------------------------------------------------------------------------------

    def wrench_vector(self, loads: Iterable[tuple[str, Sequence[float], Sequence[float]]]) -> np.ndarray:
        """w for (part, force, point of application) triples; forces on grounded parts are ignored."""
        w = np.zeros(self.nv)
        for part, force, point in loads:
            if part not in self.col:
                continue
            f = np.asarray(force, float)
            m = np.cross((np.asarray(point, float) - self.ref) / self.scale, f)
            k = self.col[part]
            if self.planar:
                e1, e2, e3 = self.basis
                if abs(f @ e3) > 1e-9 * max(1.0, np.linalg.norm(f)):
                    raise ModelError("planar analysis needs loads in the plane of the parts (orthogonal to the "
                                     "prism axis)")
                w[k:k + 3] += [f @ e1, f @ e2, m @ e3]
            else:
                w[k:k + 6] += np.concatenate([f, m])
        return w

    def gravity_vector(self, direction=(0.0, 0.0, -1.0)) -> np.ndarray:
        """Weights at the centroids, in units of the free parts' total weight."""
        g = np.asarray(direction, float)
        g = g / np.linalg.norm(g)
        bodies = [b for b in self.structure.bodies if not b.grounded]
        total = sum(b.weight for b in bodies)
        if total <= 0:
            return np.zeros(self.nv)
        return self.wrench_vector((b.name, g * b.weight / total, b.centroid) for b in bodies)

    def push_apart_vector(self) -> np.ndarray:
        """MOCCA §7: at each contact, a unit force pushing B away from A (and A away from B)."""
        cs = self.structure.contacts
        if not cs:
            return np.zeros(self.nv)
        loads = []
        for c in cs:
            loads.append((c.part_b, c.normal / len(cs), c.centroid))
            loads.append((c.part_a, -c.normal / len(cs), c.centroid))
        return self.wrench_vector(loads)

    # -- solves -------------------------------------------------------------------------------

    def _split(self, x) -> dict[str, np.ndarray]:
        return {n: x[self.col[n]:self.col[n] + self.dof].copy() for n in self.free}

    def _verdict(self, energy: float, w: np.ndarray, reference_energy: float | None) -> tuple[float, bool]:
        e0 = 0.5 * float(w @ w) if reference_energy is None else reference_energy
        rel = energy / e0 if e0 > 0 else 0.0
        return rel, rel <= self.eq_tol

    def push_apart_reference_energy(self) -> float:
        """½Σ|f|² of the push-apart loads: they may cancel on a part, so ½‖w‖² is no scale for them."""
        n = len(self.structure.contacts)
        return 1.0 / n if n else 0.0

    def balancing_forces(self, w: np.ndarray) -> np.ndarray | None:
        """Contact forces f ≥ 0 with Bᵀf = −w, or None when there are none.

        A linear feasibility problem (scipy's HiGHS). When it has a solution the assembly is in
        equilibrium and both energies are exactly 0 (v* = 0, s* = 0), so the QPs, which need
        many osqp iterations precisely in that case (many redundant contact forces), are skipped.
        """
        if self.nrows == 0:
            return None if np.any(w) else np.zeros(0)
        scale = max(1.0, float(np.max(np.abs(w))))
        res = scipy.optimize.linprog(np.zeros(self.nrows), A_eq=self.B.T.tocsc(), b_eq=-w, bounds=(0, None),
                                     method="highs", options={"primal_feasibility_tolerance": 1e-10 * scale})
        if res.status != 0:
            return None
        f = np.clip(res.x, 0, None)
        return f if np.max(np.abs(self.B.T @ f + w)) <= 1e-8 * scale else None

    def motion(self, w: np.ndarray, reference_energy: float | None = None) -> MotionSolution:
        """Eq. 7/10 with osqp: min ½vᵀv − wᵀv s.t. B v ≥ 0.

        ``relative_energy`` = E / ``reference_energy`` (default ½‖w‖², the energy with no contact).
        """
        if self.nv == 0:
            return MotionSolution(0.0, 0.0, True, {}, [], "no free part")
        if self.nrows and self.balancing_forces(w) is not None:
            return MotionSolution(0.0, 0.0, True, self._split(np.zeros(self.nv)), [], "balanced (LP)")
        if self.nrows == 0:
            v, status = w.copy(), "no contact"
        else:
            if self._mqp is None:
                self._mqp = QP(sp.eye(self.nv, format="csc"), -w, self.B, np.zeros(self.nrows),
                               np.full(self.nrows, np.inf), eps_abs=self.eps, eps_rel=self.eps)
                res = self._mqp.solve()
            else:
                res = self._mqp.solve(q=-w)
            if not res.solved and not np.all(np.isfinite(res.x)):
                raise RuntimeError(f"motion-based equilibrium QP not solved: {res.status}")
            # at the iteration limit (loads exactly on a face of the feasible cone) the last iterate is kept
            v, status = res.x, res.status
            if res.solved and len(res.y) == self.nrows:
                self._last_motion = (w.copy(), v.copy(), res.y.copy())
        # at the optimum wᵀv* = ‖v*‖² (KKT: v* = w + Bᵀf*, f*ᵀBv* = 0), so E = ½‖v*‖²; unlike wᵀv − ½vᵀv,
        # this is second order in the solver's error on v, which matters for E ≈ 0 verdicts
        energy = 0.5 * float(v @ v)
        rel, eq = self._verdict(energy, w, reference_energy)
        vel = self._split(v)
        scale = np.linalg.norm(w) or 1.0
        moving = [] if eq else [n for n, x in vel.items() if np.linalg.norm(x) > 1e-6 * scale]
        return MotionSolution(energy, rel, eq, vel, moving, status)

    def force(self, w: np.ndarray, reference_energy: float | None = None) -> ForceSolution:
        """Eq. 8 with osqp: min ½sᵀs s.t. Bᵀf + s = −w, f ≥ 0 (the independent, dual check)."""
        if self.nv == 0:
            return ForceSolution(0.0, 0.0, True, {}, [], "no free part")
        m, n = self.nrows, self.nv
        f_lp = self.balancing_forces(w) if m else None
        if f_lp is not None:
            f, s, status = f_lp, np.zeros(n), "balanced (LP)"
        elif m == 0:
            s = -w
            f = np.zeros(0)
            status = "no contact"
        else:
            l = np.concatenate([-w, np.zeros(m)])
            u = np.concatenate([-w, np.full(m, np.inf)])
            if self._fqp is None:
                P = sp.block_diag([sp.csc_matrix((m, m)), sp.eye(n)], format="csc")
                A = sp.vstack([sp.hstack([self.B.T, sp.eye(n)]), sp.hstack([sp.eye(m), sp.csc_matrix((m, n))])],
                              format="csc")
                self._fqp = QP(P, np.zeros(m + n), A, l, u, eps_abs=self.eps, eps_rel=self.eps)
                upd = {}
            else:
                upd = {"l": l, "u": u}
            last = self._last_motion
            if last is not None and np.array_equal(last[0], w):
                # the motion solution for the same load maps onto the force problem's primal-dual pair
                # (f = −y ≥ 0, s = −v; multipliers v for Bᵀf + s = −w and −Bv for f ≥ 0). osqp still
                # iterates until the force problem's own residuals meet eps, so this only saves time.
                _, v_m, y_m = last
                self._fqp.warm_start(x=np.concatenate([np.clip(-y_m, 0, None), -v_m]),
                                     y=np.concatenate([v_m, -(self.B @ v_m)]))
            res = self._fqp.solve(**upd)
            if not res.solved and not np.all(np.isfinite(res.x)):
                raise RuntimeError(f"force-based equilibrium QP not solved: {res.status}")
            f, s, status = np.clip(res.x[:m], 0, None), res.x[m:], res.status
        energy = 0.5 * float(s @ s)
        rel, eq = self._verdict(energy, w, reference_energy)
        per_contact = np.zeros((len(self.structure.contacts), 3))
        if m:
            np.add.at(per_contact, self.row_contact, f[:, None] * self.row_force)
        forces = list(per_contact)
        return ForceSolution(energy, rel, eq, self._split(s), forces, status)


def check_equilibrium(structure: Structure, gravity=(0.0, 0.0, -1.0), planar: bool = False,
                      friction: float | None = None, **kw) -> tuple[MotionSolution, ForceSolution]:
    """Both forms for the structure under gravity (convenience for scripts and tests)."""
    system = StaticSystem(structure, planar=planar, friction=friction, **kw)
    w = system.gravity_vector(gravity)
    return system.motion(w), system.force(w)
