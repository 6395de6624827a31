"""Geometry optimisation of linkages (paper §5.1): move the bars' end and joint points to raise λ1.

Objective (paper Eq. 4, 5, made dimensionless):
    E(q) = −λ1(q)/λ1(q₀) + w_geom [(Σ|p_i − p_j| − Σ|p̄_i − p̄_j|) / Σ|p̄_i − p̄_j|]²,
minimised by gradient descent with backtracking.  (The paper's w_rigid = −1, w_geom = 0.002 belong to
its own units of λ1 and length; dividing by the initial values makes one default work for any linkage.)
λ1 is the smallest non-zero eigenvalue of K + J (the substructure value for a flexible linkage).  Its
gradient is the eigenvalue derivative dλ/dq_i = uᵀ (d(K + J)/dq_i) u of the unit eigenvector u, so no
eigen-solve is repeated per parameter: d(K + J)/dq_i is the central difference of the assembled
matrices with every bar's mesh mapped (stretched and turned with its end points, never re-meshed),
which keeps the derivative smooth.  The paper used PyTorch's autodiff for the same quantity.

Two models of the points: ``LinkageModel`` for linkages made by ``builders.linkage_assembly`` (which
keep their points), ``BarLinkage`` for any assembly whose parts are bars, with the points taken from
the joints' positions (a FreeCAD document).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.sparse as sp

from ..model import Pose
from .builders import _pose_x_along, linkage_assembly
from .fem import tet_stiffness
from .joints import joint_kinematics, joint_rows
from .mesh import TetMesh
from .system import FESystem, _bodies, build_system

__all__ = ["BarLinkage", "LinkageModel", "optimise_assembly_linkage", "optimise_bar_linkage", "optimise_linkage"]


def _lambda1(system):
    """λ1 (plain problem) and the solved system, for the geometry optimisation's line search."""
    from .analysis import solve_system

    s = solve_system(system, modes=1, mass=False)
    return float(s.plain.values[0]), s


class LinkageModel:
    """The FE system of a ``linkage_assembly`` as a function of its points (z of each layer kept)."""

    def __init__(self, assembly, element_size=None, joint_stiffness=None):
        spec = assembly.linkage
        self.points = np.asarray(spec["points"], float)
        self.bars = [list(b) for b in spec["bars"]]
        self.thickness = float(spec["thickness"])
        self.base = build_system(assembly, element_size, joint_stiffness, contacts=False)
        self._local = []
        for k in range(len(self.bars)):
            p, q = self._ends(self.points, k)
            R0 = _pose_x_along(p, q).R
            idx = self.base.part_nodes[f"Bar{k}"]
            self._local.append(((self.base.nodes[idx] - p) @ R0, float(np.linalg.norm(q - p))))
        self._joint_vertex = []
        for jc in self.base.joints:
            _, v, k0, k1 = jc.name.rsplit("_", 3)
            self._joint_vertex.append((int(v), (int(k0) + int(k1)) * self.thickness / 2))

    def _ends(self, P, k):
        dz = np.array([0.0, 0.0, k * self.thickness])
        return P[self.bars[k][0]] + dz, P[self.bars[k][-1]] + dz

    def edges(self) -> list[tuple[int, int]]:
        return [(b[i], b[i + 1]) for b in self.bars for i in range(len(b) - 1)]

    def system(self, P: np.ndarray) -> FESystem:
        base = self.base
        nodes = base.nodes.copy()
        blocks, bodies = [], []
        for k in range(len(self.bars)):
            p, q = self._ends(P, k)
            R = _pose_x_along(p, q).R
            xi, L0 = self._local[k]
            idx = base.part_nodes[f"Bar{k}"]
            nodes[idx] = p + (xi * [np.linalg.norm(q - p) / L0, 1.0, 1.0]) @ R.T
            mesh = TetMesh(nodes[idx], base.meshes[f"Bar{k}"].tets)
            blocks.append(tet_stiffness(mesh, base.materials[f"Bar{k}"]))
            bodies.extend(_bodies(f"Bar{k}", mesh, int(idx[0])))
        joints = []
        for jc, (v, dz) in zip(base.joints, self._joint_vertex):
            origin = P[v] + np.array([0.0, 0.0, dz])
            kin = joint_kinematics(jc.type, Pose(origin), Pose(origin))
            A, _ = joint_rows(kin, nodes[jc.nodes[0]], nodes[jc.nodes[1]])
            joints.append(dataclasses.replace(jc, A=A, origin=origin))
        return dataclasses.replace(base, nodes=nodes, K=sp.block_diag(blocks, format="csr"), joints=joints,
                                   bodies=bodies)

    def lambda1(self, P):
        return _lambda1(self.system(P))

    def gradient(self, P, solved, free_vertices, h=1e-3):
        """dλ1/dP (x and y of the free vertices) by uᵀ (d(K+J)/dq) u."""
        u = solved.plain.vectors[:, 0]
        f = solved.free
        g = np.zeros_like(P)
        for v in free_vertices:
            for c in (0, 1):
                Pp, Pm = P.copy(), P.copy()
                Pp[v, c] += h
                Pm[v, c] -= h
                dA = self.system(Pp).stiffness()[f][:, f] - self.system(Pm).stiffness()[f][:, f]
                g[v, c] = float(u @ (dA @ u)) / (2 * h)
        return g


def _total_length(P, edges):
    return float(sum(np.linalg.norm(P[i] - P[j]) for i, j in edges))


def _total_length_grad(P, edges):
    g = np.zeros_like(P)
    for i, j in edges:
        d = (P[i] - P[j]) / np.linalg.norm(P[i] - P[j])
        g[i] += d
        g[j] -= d
    return g


def _descend(lambda1, gradient, P0, edges, project, iterations, w_geom, step):
    """Gradient descent with backtracking on E(P) = −λ1(P)/λ1(P₀) + w_geom (ΔL/L₀)² (see the module's
    docstring); ``project`` zeroes the components of a (V, 3) gradient that may not move."""
    L0 = _total_length(P0, edges)
    step = step or 0.1 * L0 / max(len(edges), 1)  # mm, the largest point move of a first try
    lam0, solved = lambda1(P0)

    def energy(P, lam):
        return -lam / lam0 + w_geom * ((_total_length(P, edges) - L0) / L0) ** 2

    P, lam, E = P0.copy(), lam0, energy(P0, lam0)
    history = [lam0]
    for _ in range(iterations):
        g = project(-gradient(P, solved) / lam0 + 2 * w_geom * (_total_length(P, edges) - L0) / L0**2 *
                    _total_length_grad(P, edges))
        norm = np.abs(g).max()
        if norm == 0:
            break
        alpha, moved = step / norm, False
        for _ in range(5):  # backtracking
            trial = P - alpha * g
            lam_t, solved_t = lambda1(trial)
            if energy(trial, lam_t) < E:
                P, lam, E, solved, moved = trial, lam_t, energy(trial, lam_t), solved_t, True
                break
            alpha /= 2
        history.append(lam)
        if not moved:
            break
    return P, lam0, lam, history, _total_length(P, edges) - L0


def optimise_linkage(assembly, fixed_points=(), iterations: int = 8, w_geom: float = 1.0, step: float | None = None,
                     element_size=None, joint_stiffness=None) -> dict:
    """Optimise the points of a ``linkage_assembly`` (those in ``fixed_points`` stay put) for a larger λ1."""
    model = LinkageModel(assembly, element_size, joint_stiffness)
    P0 = model.points.copy()
    edges = model.edges()
    free = [v for v in range(len(P0)) if v not in set(fixed_points)]

    def project(g):
        g[:, 2] = 0.0
        g[list(fixed_points)] = 0.0
        return g

    P, lam0, lam, history, dL = _descend(model.lambda1, lambda P, solved: model.gradient(P, solved, free), P0, edges,
                                         project, iterations, w_geom, step)
    spec = assembly.linkage
    after = linkage_assembly(P, model.bars, spec["width"], spec["thickness"], spec["joint_type"],
                             [int(p[3:]) for p in assembly.grounded if p.startswith("Bar")])
    from .analysis import analyse_rigidity

    remeshed = [analyse_rigidity(a, modes=1, mass=False, element_size=element_size, joint_stiffness=joint_stiffness,
                                 contacts=False) for a in (assembly, after)]
    return {"method": "linkage_assembly points", "lambda1_before": lam0, "lambda1_after": lam, "history": history,
            "lambda1_before_remeshed": remeshed[0].lambda1_substructure,
            "lambda1_after_remeshed": remeshed[1].lambda1_substructure,
            "points_before": P0.tolist(), "points_after": P.tolist(),
            "total_length_change": dL, "assembly_after": after}


# ----------------------------------------------------------------------------------------------
# Any assembly of bars: end points from the joints' positions

#: Joint types whose parts can be treated as bars between joint points.
BAR_JOINTS = ("Revolute", "Ball", "Fixed")
#: A bar is at least this many times longer than its middle principal extent.
SLENDER = 3.0
#: The line through a bar's two outermost joint points may be this far (degrees) off its long axis.
MAX_AXIS_ANGLE_DEG = 20.0


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector a to unit vector b."""
    v, c = np.cross(a, b), float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    V = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + V + V @ V / (1 + c)


class BarLinkage:
    """The FE system of any assembly whose parts are bars (slender prisms or cylinders) joined by revolute,
    ball or fixed joints, as a function of its joint points.

    Joint points ("vertices") are the joints' world origins, merged when they coincide.  Each bar's end
    points are its two outermost joint points along its long axis; moving them stretches the bar's mesh
    along the line between them and turns it with that line (never re-meshed, so λ1 changes smoothly).
    When every revolute axis is parallel (a planar linkage) points move in the plane across that axis.
    Parts that are not bars, and joints of other types, stay as they are; their joint points, and those
    on grounded parts, are fixed.  ``not_bars`` and ``unsupported_joints`` say which and why.
    """

    def __init__(self, assembly, element_size=None, joint_stiffness=None, fixed_parts=()):
        base = build_system(assembly, element_size, joint_stiffness, contacts=False)
        self.base = base
        joints = {j.name: j for j in assembly.active_joints()}
        self.frames = {}
        for jc in base.joints:
            j = joints[jc.name]
            f1 = assembly.parts[j.part1].placement * j.frame1
            f2 = assembly.parts[j.part2].placement * j.frame2 if j.part2 is not None else j.frame2
            self.frames[jc.name] = (j, f1, f2)
        size = float(np.ptp(base.nodes, axis=0).max())
        merge = max(1e-3 * size, 0.05 * min(base.element_size.values()))
        pts: list[np.ndarray] = []
        self.joint_vertex = {}
        for jc in base.joints:
            o = self.frames[jc.name][1].t
            near = [k for k, p in enumerate(pts) if np.linalg.norm(p - o) <= merge]
            if not near:
                near = [len(pts)]
                pts.append(o.copy())
            self.joint_vertex[jc.name] = near[0]
        self.points = np.array(pts).reshape(-1, 3)
        self.offsets = {name: self.frames[name][1].t - self.points[v] for name, v in self.joint_vertex.items()}
        self.unsupported_joints = [{"joint": jc.name, "type": jc.type,
                                    "reason": f"{jc.type} joints are not modelled as bar ends (only "
                                              f"{', '.join(BAR_JOINTS)}): its point stays fixed"}
                                   for jc in base.joints if jc.type not in BAR_JOINTS]
        self.not_bars, self.bars = [], {}
        for part, idx in base.part_nodes.items():
            verts = sorted({self.joint_vertex[jc.name] for jc in base.joints if part in jc.parts})
            reason, bar = self._bar(part, idx, verts)
            if reason:
                self.not_bars.append({"part": part, "reason": reason})
            else:
                self.bars[part] = bar
        axes = [self.frames[jc.name][1].R[:, 2] for jc in base.joints if jc.type == "Revolute"]
        self.normal = None
        if axes and not any(jc.type == "Ball" for jc in base.joints) and \
                all(abs(abs(a @ axes[0]) - 1) < 1e-6 for a in axes):
            self.normal = axes[0] / np.linalg.norm(axes[0])
        self._plane = np.eye(3) if self.normal is None else np.eye(3) - np.outer(self.normal, self.normal)
        for part, bar in list(self.bars.items()):
            e0, e1 = self.points[bar["ends"][0]], self.points[bar["ends"][1]]
            d = self._plane @ (e1 - e0)
            bar["length"] = float(np.linalg.norm(d))
            if bar["length"] < 1e-6 * size:
                self.not_bars.append({"part": part, "reason": "it lies along the linkage's revolute axes"})
                del self.bars[part]
                continue
            bar["dir"] = d / bar["length"]
        fixed = set()
        for jc in base.joints:
            v = self.joint_vertex[jc.name]
            if jc.type not in BAR_JOINTS or any(p is not None and (p not in self.bars or p in assembly.grounded
                                                                   or p in fixed_parts) for p in jc.parts):
                fixed.add(v)
            if jc.parts[1] is None:  # a joint to the assembly's origin
                fixed.add(v)
        self.fixed = sorted(fixed)
        self._blocks = {}
        for part in base.part_nodes:
            if part not in self.bars:
                self._blocks[part] = tet_stiffness(base.meshes[part], base.materials[part])

    def _bar(self, part, idx, verts):
        x = self.base.nodes[idx]
        w, V = np.linalg.eigh(np.cov((x - x.mean(0)).T))
        ext = np.sqrt(12 * np.maximum(w, 0.0))  # ascending
        if ext[2] < SLENDER * ext[1]:
            return f"not slender: length/width {ext[2] / max(ext[1], 1e-12):.2f} < {SLENDER:g}", None
        if len(verts) < 2:
            return f"{len(verts)} joint point(s): a bar needs two to set its ends", None
        axis = V[:, 2]
        t = self.points[verts] @ axis
        e0, e1 = verts[int(np.argmin(t))], verts[int(np.argmax(t))]
        span = self.points[e1] - self.points[e0]
        if np.linalg.norm(span) < 0.25 * ext[2]:
            return (f"its joint points are {np.linalg.norm(span):.3g} mm apart, under a quarter of its length "
                    f"{ext[2]:.3g} mm"), None
        angle = np.degrees(np.arccos(min(1.0, abs(span @ axis) / np.linalg.norm(span))))
        if angle > MAX_AXIS_ANGLE_DEG:
            return f"the line through its outermost joints is {angle:.1f}° off its long axis", None
        order = [verts[i] for i in np.argsort(t)]
        return None, {"ends": (e0, e1), "vertices": order}

    def edges(self) -> list[tuple[int, int]]:
        return [(b["vertices"][i], b["vertices"][i + 1]) for b in self.bars.values()
                for i in range(len(b["vertices"]) - 1)]

    def _map(self, part, P):
        """(R, x ↦ mapped x) of a bar for points P."""
        bar = self.bars[part]
        e0o = self.points[bar["ends"][0]]
        e0, e1 = P[bar["ends"][0]], P[bar["ends"][1]]
        d = self._plane @ (e1 - e0)
        length = float(np.linalg.norm(d))
        d /= length
        d0, s = bar["dir"], length / bar["length"]
        R = _rotation_between(d0, d)

        def apply(x):
            r = x - e0o
            return e0 + (r + (s - 1) * np.outer(r @ d0, d0)) @ R.T

        return R, apply

    def system(self, P: np.ndarray) -> FESystem:
        base = self.base
        nodes = base.nodes.copy()
        blocks, bodies, turn = [], [], {}
        for part, idx in base.part_nodes.items():
            if part in self.bars:
                R, apply = self._map(part, P)
                turn[part] = R
                nodes[idx] = apply(base.nodes[idx])
                mesh = TetMesh(nodes[idx], base.meshes[part].tets)
                blocks.append(tet_stiffness(mesh, base.materials[part]))
                bodies.extend(_bodies(part, mesh, int(idx[0])))
            else:
                blocks.append(self._blocks[part])
                bodies.extend(b for b in base.bodies if b.part == part)
        joints = []
        for jc in base.joints:
            j, f1, f2 = self.frames[jc.name]
            v = self.joint_vertex[jc.name]
            origin = P[v] + self.offsets[jc.name]
            R1 = turn.get(jc.parts[0], np.eye(3))
            g1 = Pose.from_matrix(R1 @ f1.R, origin)
            if jc.parts[1] is None:
                g2 = f2
            else:
                g2 = Pose.from_matrix(turn.get(jc.parts[1], np.eye(3)) @ f2.R, origin + (f2.t - f1.t))
            kin = joint_kinematics(jc.type, g1, g2, j.ref1.kind, j.ref2.kind, j.distance, j.angle)
            x2 = nodes[jc.nodes[1]] if len(jc.nodes[1]) else None
            A, _ = joint_rows(kin, nodes[jc.nodes[0]], x2)
            joints.append(dataclasses.replace(jc, A=A, origin=origin))
        return dataclasses.replace(base, nodes=nodes, K=sp.block_diag(blocks, format="csr"), joints=joints,
                                   bodies=bodies)

    def lambda1(self, P):
        return _lambda1(self.system(P))

    def directions(self, v) -> np.ndarray:
        """Unit directions (rows) in which point v may move."""
        if self.normal is None:
            return np.eye(3)
        from ..motion.shapes import plane_basis

        return np.array(plane_basis(self.normal))

    def gradient(self, P, solved, h=1e-3):
        """dλ1/dP of the free points by uᵀ (d(K+J)/dq) u, q along each point's allowed directions."""
        u = solved.plain.vectors[:, 0]
        f = solved.free
        g = np.zeros_like(P)
        for v in range(len(P)):
            if v in self.fixed:
                continue
            for e in self.directions(v):
                dA = self.system(P + h * np.outer(np.arange(len(P)) == v, e)).stiffness()[f][:, f] - \
                    self.system(P - h * np.outer(np.arange(len(P)) == v, e)).stiffness()[f][:, f]
                g[v] += float(u @ (dA @ u)) / (2 * h) * e
        return g

    def project(self, g):
        g = g @ self._plane  # the plane projector is symmetric
        g[self.fixed] = 0.0
        return g


def optimise_bar_linkage(assembly, iterations: int = 8, w_geom: float = 1.0, step: float | None = None,
                         element_size=None, joint_stiffness=None, fixed_parts=()) -> dict:
    """§5.1 for any assembly of bars (see ``BarLinkage``): λ1 before and after, the moved joint points."""
    model = BarLinkage(assembly, element_size, joint_stiffness, fixed_parts)
    out = {"method": "bars between joint points", "not_bars": model.not_bars,
           "unsupported_joints": model.unsupported_joints,
           "planar_normal": None if model.normal is None else model.normal.tolist()}
    free = [v for v in range(len(model.points)) if v not in model.fixed]
    if not model.bars or not free:
        why = "no part is a bar" if not model.bars else "every joint point is fixed (grounded or non-bar parts)"
        out["error"] = f"nothing to optimise: {why}"
        return out
    P0 = model.points.copy()
    P, lam0, lam, history, dL = _descend(model.lambda1, model.gradient, P0, model.edges(), model.project,
                                         iterations, w_geom, step)
    out.update({
        "lambda1_before": lam0, "lambda1_after": lam, "history": history, "total_length_change": dL,
        "points_before": P0.tolist(), "points_after": P.tolist(), "fixed_points": model.fixed,
        "joints": {name: {"before": (P0[v] + model.offsets[name]).tolist(),
                          "after": (P[v] + model.offsets[name]).tolist()} for name, v in model.joint_vertex.items()},
        "bars": {part: {"ends_before": [P0[b["ends"][0]].tolist(), P0[b["ends"][1]].tolist()],
                        "ends_after": [P[b["ends"][0]].tolist(), P[b["ends"][1]].tolist()]}
                 for part, b in model.bars.items()},
        "note": "λ1 on the bars' meshes stretched and turned with their end points (not re-meshed); "
                "contacts are left out",
    })
    return out


def optimise_assembly_linkage(assembly, element_size=None) -> dict:
    """``analyse_rigidity(optimize=True)``: the points of a ``linkage_assembly``, else any assembly of bars."""
    if getattr(assembly, "linkage", None) is None:
        return optimise_bar_linkage(assembly, element_size=element_size)
    fixed = sorted({v for k in range(len(assembly.linkage["bars"])) if f"Bar{k}" in assembly.grounded
                    for v in assembly.linkage["bars"][k]})
    out = optimise_linkage(assembly, fixed_points=fixed, element_size=element_size)
    out.pop("assembly_after")
    return out
