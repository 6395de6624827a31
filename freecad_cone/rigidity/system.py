"""The assembled FE system of an assembly: nodes, K (parts), J (joints), lumped masses, bodies."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..model import Assembly
from .contacts import DEFAULT_TANGENTIAL, ContactSprings
from .fem import lumped_mass, tet_stiffness
from .joints import BLOCKED_STIFFNESS, DEFAULT_STIFFNESS, JointConstraint, joint_kinematics, joint_rows, select_nodes
from .materials import DEFAULT_MATERIAL, Material, material_of
from .mesh import TetMesh, default_element_size, mesh_brep

__all__ = ["Body", "FESystem", "build_system", "joint_matrix"]

UNMODELLED_JOINTS = ("RackPinion", "Gears", "Belt")
AXIAL_JOINTS = ("Revolute", "Cylindrical", "Slider", "Screw")


def _principal_extents(x: np.ndarray) -> np.ndarray:
    """Sorted side lengths of the box with the same spread as the points (√12 σ along each principal axis)."""
    w = np.linalg.eigvalsh(np.cov((x - x.mean(0)).T))
    return np.sqrt(12 * np.maximum(w, 0.0))


@dataclass
class Body:
    """A connected piece of one part's mesh: it moves rigidly in a zero mode."""

    part: str
    nodes: np.ndarray  # global node indices
    centroid: np.ndarray
    volume: float
    second_moment: np.ndarray  # ∫ (x − c)(x − c)ᵀ dV, mm⁵
    symmetry_axes: np.ndarray  # (k, 3): axes about which the body is rotationally symmetric (k = 0, 1 or 3)


@dataclass
class FESystem:
    nodes: np.ndarray
    K: sp.csr_matrix
    mass: np.ndarray
    joints: list[JointConstraint]
    bodies: list[Body]
    part_nodes: dict[str, np.ndarray]
    fixed: np.ndarray  # bool per node: nodes of grounded parts
    materials: dict[str, Material]
    element_size: dict[str, float]
    warnings: list[str] = field(default_factory=list)
    time_mesh: float = 0.0
    time_stiffness: float = 0.0
    extra_K: list[tuple[np.ndarray, np.ndarray, float]] = field(default_factory=list)  # (dofs, w, k): k (w·u)²
    surface: dict[str, np.ndarray] = field(default_factory=dict)  # global indices of each part's boundary nodes
    meshes: dict[str, TetMesh] = field(default_factory=dict)  # world coordinates
    contacts: list[ContactSprings] = field(default_factory=list)
    skipped_contacts: list[dict] = field(default_factory=list)
    time_contacts: float = 0.0

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    def J(self) -> sp.csr_matrix:
        return joint_matrix(self.joints, self.n_nodes)

    def stiffness(self) -> sp.csr_matrix:
        """K + J (+ contact springs, reinforcement bars), N/mm."""
        A = self.K + self.J()
        for c in self.contacts:
            A = A + c.matrix()
        for dofs, w, k in self.extra_K:
            A = A + sp.coo_matrix((k * np.outer(w, w).ravel(), (np.repeat(dofs, len(dofs)), np.tile(dofs, len(dofs)))),
                                  shape=A.shape).tocsr()
        return A.tocsr()


def joint_matrix(joints: list[JointConstraint], n_nodes: int) -> sp.csr_matrix:
    rows, cols, vals = [], [], []
    for jc in joints:
        if len(jc.A) == 0:
            continue
        Jk = jc.A.T @ (jc.stiffness[:, None] * jc.A)
        d = jc.dofs
        rows.append(np.repeat(d, len(d)))
        cols.append(np.tile(d, len(d)))
        vals.append(Jk.ravel())
    n = 3 * n_nodes
    if not rows:
        return sp.csr_matrix((n, n))
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def _symmetry_axes(S: np.ndarray, tol: float = 0.03) -> np.ndarray:
    """Axes of rotational symmetry of a body from its second moment (equal moments about the other two)."""
    w, V = np.linalg.eigh(S)
    scale = max(w[-1], 1e-30)
    eq01, eq12 = abs(w[1] - w[0]) < tol * scale, abs(w[2] - w[1]) < tol * scale
    if eq01 and eq12:
        return np.eye(3)
    if eq01:
        return V[:, 2][None, :]
    if eq12:
        return V[:, 0][None, :]
    return np.zeros((0, 3))


def _surface_nodes(mesh: TetMesh) -> np.ndarray:
    faces = np.sort(mesh.tets[:, [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]]].reshape(-1, 3), axis=1)
    uniq, count = np.unique(faces, axis=0, return_counts=True)
    return np.unique(uniq[count == 1])


def _bodies(part: str, mesh: TetMesh, offset: int) -> list[Body]:
    m = len(mesh.tets)
    r = np.repeat(mesh.tets, 4, axis=1).ravel()
    c = np.tile(mesh.tets, (1, 4)).ravel()
    adj = sp.coo_matrix((np.ones(16 * m), (r, c)), shape=(len(mesh.nodes),) * 2)
    ncomp, label = connected_components(adj, directed=False)
    vol = mesh.volumes
    out = []
    for k in range(ncomp):
        sel = label[mesh.tets[:, 0]] == k
        x = mesh.nodes[mesh.tets[sel]]
        v = vol[sel]
        cen = (x.mean(axis=1) * v[:, None]).sum(0) / v.sum()
        # exact second moment of a tetrahedron about cen: V/20 (Σ_i d_i d_iᵀ + (Σ d_i)(Σ d_i)ᵀ)
        d = x - cen
        s = d.sum(axis=1)
        S = (np.einsum("m,mai,maj->ij", v, d, d) + np.einsum("m,mi,mj->ij", v, s, s)) / 20.0
        out.append(Body(part, np.where(label == k)[0] + offset, cen, float(v.sum()), S, _symmetry_axes(S)))
    return out


def _joint_stiffness(joint, labels, blocked, overrides) -> np.ndarray:
    spec = overrides.get(joint.name, joint.extra.get("stiffness") if isinstance(joint.extra, dict) else None)
    out = []
    for lab in labels:
        s = BLOCKED_STIFFNESS if lab in blocked else DEFAULT_STIFFNESS
        if isinstance(spec, (int, float)):
            s = BLOCKED_STIFFNESS if lab in blocked and spec >= BLOCKED_STIFFNESS else float(spec)
        elif isinstance(spec, dict) and lab in spec:
            s = float(spec[lab])
        out.append(s)
    return np.array(out)


def build_system(assembly: Assembly, element_size: float | dict | None = None, joint_stiffness: dict | None = None,
                 joint_radius: float | None = None, default_material: Material = DEFAULT_MATERIAL,
                 max_joint_nodes: int = 16, contacts: bool = True, contact_stiffness: float | None = None,
                 contact_tangential: float = DEFAULT_TANGENTIAL) -> FESystem:
    """Mesh every part, assemble K and the joints' J (paper §4.1) for ``assembly`` at its current poses.

    ``element_size``: mm for every part, or {part name: mm}; default per part: see ``default_element_size``.
    ``joint_stiffness``: {joint name: N/m, or {direction label: N/m}} overriding the paper's defaults
    (1e4 N/m; 1e8 N/m along directions blocked by material, e.g. along a revolute pin).
    ``joint_radius``: mm around the joint origin whose nodes carry a joint (default: the picked circle's
    or cylinder's radius, else half the part's middle bounding-box extent).
    ``contacts``: add springs at the contacts between parts that share no joint (see ``contacts.py``), with
    ``contact_stiffness`` N/mm³ normal to the contact (default E/h) and ``contact_tangential`` times that
    along it.
    """
    t0 = time.perf_counter()
    warnings: list[str] = []
    overrides = joint_stiffness or {}
    meshes, mats, sizes = {}, {}, {}
    for name, part in assembly.parts.items():
        if not part.brep:
            warnings.append(f"part '{name}' has no shape (BREP): left out")
            continue
        size = element_size.get(name) if isinstance(element_size, dict) else element_size
        size = float(size) if size else default_element_size(part.brep)
        local = mesh_brep(part.brep, size)
        meshes[name] = local.transformed(part.placement.R, part.placement.t)
        mats[name] = material_of(part.material, default_material)
        sizes[name] = size
    t1 = time.perf_counter()
    blocks, masses, part_nodes, bodies, surface, offset = [], [], {}, [], {}, 0
    for name, mesh in meshes.items():
        blocks.append(tet_stiffness(mesh, mats[name]))
        masses.append(lumped_mass(mesh, mats[name]))
        part_nodes[name] = np.arange(offset, offset + len(mesh.nodes))
        bodies.extend(_bodies(name, mesh, offset))
        surface[name] = _surface_nodes(mesh) + offset
        offset += len(mesh.nodes)
    if not blocks:
        raise ValueError("the assembly has no part with a shape to analyse")
    K = sp.block_diag(blocks, format="csr")
    nodes = np.vstack([m.nodes for m in meshes.values()])
    fixed = np.zeros(len(nodes), dtype=bool)
    for g in assembly.grounded:
        if g in part_nodes:
            fixed[part_nodes[g]] = True
    extents = {name: _principal_extents(m.nodes) for name, m in meshes.items()}
    joints = []
    for j in assembly.active_joints():
        if j.type in UNMODELLED_JOINTS:
            warnings.append(f"joint '{j.name}' ({j.type}) couples motions, which is not modelled: left out")
            continue
        if j.part1 not in meshes or (j.part2 is not None and j.part2 not in meshes):
            warnings.append(f"joint '{j.name}' connects a part without a shape: left out")
            continue
        p1 = assembly.parts[j.part1]
        f1 = p1.placement * j.frame1
        f2 = assembly.parts[j.part2].placement * j.frame2 if j.part2 is not None else j.frame2
        kin = joint_kinematics(j.type, f1, f2, j.ref1.kind, j.ref2.kind, j.distance, j.angle)
        sides = []
        for pname, frame, ref in ((j.part1, f1, j.ref1), (j.part2, f2, j.ref2)):
            if pname is None:
                sides.append(None)
                continue
            r = joint_radius or (1.05 * ref.radius if ref.radius else 0.5 * extents[pname][1])
            r = max(r, 1.5 * sizes[pname])
            axis = frame.R[:, 2] if j.type in AXIAL_JOINTS else None
            loc = select_nodes(meshes[pname].nodes, frame.t, r, max_nodes=max_joint_nodes, axis=axis)
            sides.append(part_nodes[pname][loc])
        x1 = nodes[sides[0]]
        x2 = None if sides[1] is None else nodes[sides[1]]
        A, labels = joint_rows(kin, x1, x2)
        n1, n2 = len(x1), (0 if x2 is None else len(x2))
        n_eff = n1 if n2 == 0 else n1 * n2 / (n1 + n2)
        # N/m → N/mm, and per unit relative translation whatever the number of nodes (see joint_rows)
        s = _joint_stiffness(j, labels, kin.blocked, overrides) * 1e-3 / n_eff
        other = np.zeros(0, dtype=np.int64) if sides[1] is None else sides[1]
        joints.append(JointConstraint(j.name, j.type, (j.part1, j.part2), (sides[0], other), A, s, labels,
                                      kin.origin, kin.note))
    t2 = time.perf_counter()
    system = FESystem(nodes, K, np.concatenate(masses), joints, bodies, part_nodes, fixed, mats, sizes, warnings,
                      time_mesh=t1 - t0, time_stiffness=t2 - t1, surface=surface, meshes=meshes)
    if contacts and len(meshes) > 1:
        from .contacts import contact_springs

        system.contacts, system.skipped_contacts, more = contact_springs(assembly, system, contact_stiffness,
                                                                         contact_tangential)
        system.warnings.extend(more)
    system.time_contacts = time.perf_counter() - t2
    return system

