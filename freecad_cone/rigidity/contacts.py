"""Contacts between parts as stiff springs (beyond the paper, which models mechanical joints only).

The contacts are those the stability analysis finds (``freecad_cone.motion.contacts.find_contacts`` on
the parts' solids at their placements): planar polygons and sampled curved patches.  Each becomes
springs between the surface nodes of part A that lie on the contact and part B's boundary at the same
points: B's displacement there is the linear interpolation of its boundary tetrahedron's corners,
evaluated at A's node itself (extrapolated by the distance between the two meshes' surfaces), so a
common rigid motion of the two parts strains no spring — the springs never take away rigid-body or
mechanism modes that the joints leave.

Linearisation.  A contact only pushes; a linear analysis cannot switch a spring off in tension, so
every contact is assumed closed and pre-loaded (by gravity or clamping) and stays closed under the
small perturbations the eigen-analysis is about: normal springs are bilateral.  Friction holds
tangential loads only up to μN; linearised about sticking, it becomes tangential springs, made
``tangential`` (default 0.1) times softer than the normal ones rather than Mindlin's elastic ratio of
about 0.8, so that sliding, whenever it is what gives first, shows as the weakest mode instead of a
friction contact counting as almost glued.  ``tangential=0`` is frictionless: parts may slide, which
shows as mechanism modes.

Stiffness.  ``stiffness`` in N/mm per mm² of contact (N/mm³); by default E/h of the softer part and the
larger element size of the two, i.e. a contact as stiff as one element layer of material: stiff enough
to transmit compression like the parts do, and not so stiff that the penalty dominates the spectrum.
(A 10 × 10 mm ABS contact at h = 2 mm: 1.2e5 N/mm, the order of the paper's 1e8 N/m for directions
blocked by material.)  Each node carries the contact area of its share of A's boundary triangles.

Which contacts: those between parts that share no joint (a joint already says how its parts touch,
with 1e8 N/m where material blocks; contact springs there would count the same faces twice and their
tangential springs would lock a revolute).  Contacts that are a joint's bearing are skipped as well:
a planar contact pierced by the axis of a revolute, cylindrical or screw joint (or holding a ball
joint's centre) of either part, e.g. two bars on one pin that are each joined to the pin but not to
each other; and a curved contact that is a surface of revolution about such an axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

__all__ = ["DEFAULT_TANGENTIAL", "ContactSprings", "boundary_faces", "contact_springs"]

DEFAULT_TANGENTIAL = 0.1
PIN_JOINTS = ("Revolute", "Cylindrical", "Screw")


@dataclass
class ContactSprings:
    """One contact's springs: relative displacements Δg = G Δx (3 rows per spring point: along the
    normal and two tangents), energy Δgᵀ diag(stiffness) Δg, stiffness in N/mm."""

    parts: tuple[str, str]
    kind: str  # "planar" | "curved"
    faces: tuple[str, str]
    area: float
    normal: np.ndarray
    points: np.ndarray  # (P, 3) spring points (part A's nodes)
    G: sp.csr_matrix  # (rows × 3 n_nodes)
    stiffness: np.ndarray
    normal_stiffness: float  # N/mm³
    tangential_stiffness: float
    warnings: list[str] = field(default_factory=list)

    def matrix(self) -> sp.csr_matrix:
        return (self.G.T @ sp.diags(self.stiffness) @ self.G).tocsr()

    def to_dict(self) -> dict:
        return {"parts": list(self.parts), "faces": list(self.faces), "kind": self.kind, "area": self.area,
                "normal": self.normal.tolist() if self.kind == "planar" else None, "springs": len(self.points),
                "normal_stiffness_N_per_mm3": self.normal_stiffness,
                "tangential_stiffness_N_per_mm3": self.tangential_stiffness,
                "total_normal_stiffness_N_per_mm": self.normal_stiffness * self.area}


def boundary_faces(tets: np.ndarray, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boundary triangles (f, 3) of a tet mesh, the tet each belongs to, and their outward unit normals."""
    local = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])
    faces = tets[:, local].reshape(-1, 3)
    _, first, count = np.unique(np.sort(faces, axis=1), axis=0, return_index=True, return_counts=True)
    keep = first[count == 1]
    tri, owner = faces[keep], keep // 4
    opposite = tets[owner, keep % 4]
    x = nodes[tri]
    nrm = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    flip = np.einsum("ij,ij->i", nrm, nodes[opposite] - x[:, 0]) > 0
    nrm[flip] *= -1
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    return tri, owner, nrm


def _tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents per row of ``n`` (k, 3)."""
    ref = np.where(np.abs(n[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(n, ref)
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n, t1)


def _in_convex_polygon(uv: np.ndarray, poly: np.ndarray, margin: float) -> np.ndarray:
    """Points (k, 2) inside the counter-clockwise convex polygon (m, 2), up to ``margin``."""
    inside = np.ones(len(uv), dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        e = b - a
        length = np.linalg.norm(e)
        if length == 0:
            continue
        inside &= (e[0] * (uv[:, 1] - a[1]) - e[1] * (uv[:, 0] - a[0])) / length >= -margin
    return inside


def _bary_tet(x: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (k, 4) of points x (k, 3) in tetrahedra (k, 4, 3)."""
    D = np.stack([corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 0]],
                 axis=2)
    rest = np.linalg.solve(D, (x - corners[:, 0])[:, :, None])[:, :, 0]
    return np.column_stack([1.0 - rest.sum(axis=1), rest])


class _Boundary:
    """Part B's boundary triangles, for finding where a point of A touches it."""

    def __init__(self, nodes_b: np.ndarray, tets_b: np.ndarray):
        self.nodes = nodes_b
        self.tri, self.owner, self.normal = boundary_faces(tets_b, nodes_b)
        self.tree = cKDTree(nodes_b[self.tri].mean(axis=1))

    def locate(self, x: np.ndarray, n: np.ndarray, tol: float, k: int = 8):
        """For each point x (moving along its normal n, from A into B): the boundary triangle of B facing it
        that its projection falls in (−1 if none within ``tol``), and the distance."""
        k = min(k, len(self.tri))
        _, cand = self.tree.query(x, k=k)
        cand = cand.reshape(len(x), k)
        best = np.full(len(x), -1)
        dist = np.full(len(x), np.inf)
        for j in range(k):
            f = cand[:, j]
            c = self.nodes[self.tri[f]]
            fn = self.normal[f]
            h = np.einsum("ij,ij->i", x - c[:, 0], fn)
            p = x - h[:, None] * fn
            # barycentric coordinates of the projection in the triangle
            v0, v1, v2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0], p - c[:, 0]
            d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
            d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
            den = d00 * d11 - d01 * d01
            b1 = (d11 * d20 - d01 * d21) / den
            b2 = (d00 * d21 - d01 * d20) / den
            inside = (b1 >= -1e-6) & (b2 >= -1e-6) & (b1 + b2 <= 1 + 1e-6)
            facing = np.einsum("ij,ij->i", fn, n) < -0.5  # B's outward normal against A's
            ok = inside & facing & (np.abs(h) <= tol) & (np.abs(h) < dist)
            best[ok], dist[ok] = f[ok], np.abs(h[ok])
        return best, dist


def _node_areas(tets_a: np.ndarray, nodes_a: np.ndarray, selected: np.ndarray) -> np.ndarray:
    """A third of the area of each of A's boundary triangles whose corners are all ``selected`` (local
    indices), per selected node."""
    tri, _, _ = boundary_faces(tets_a, nodes_a)
    mask = np.zeros(len(nodes_a), dtype=bool)
    mask[selected] = True
    tri = tri[mask[tri].all(axis=1)]
    x = nodes_a[tri]
    area = 0.5 * np.linalg.norm(np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), axis=1)
    acc = np.zeros(len(nodes_a))
    np.add.at(acc, tri.ravel(), np.repeat(area / 3.0, 3))
    return acc[selected]


def _face_normals(face, points: np.ndarray) -> np.ndarray:
    """Outward unit normals of an OCC face at the projections of ``points`` onto it: exact, so that a
    surface of revolution lets its part spin (a sampled or faceted normal would resist it a little)."""
    from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf
    from OCP.gp import gp_Pnt

    from ..motion._occ_contacts import _FaceSampler

    fs = _FaceSampler(face)
    out = np.full((len(points), 3), np.nan)
    for i, p in enumerate(points):
        proj = GeomAPI_ProjectPointOnSurf(gp_Pnt(*(float(v) for v in p)), fs.surface)
        if proj.NbPoints() == 0:
            continue
        res = fs.point_normal_jacobian(*proj.LowerDistanceParameters())
        if res is not None:
            out[i] = res[1] / np.linalg.norm(res[1])
    return out


def _is_bearing(contact, axes: list[tuple[str, np.ndarray, np.ndarray]], margin: float) -> str | None:
    """The name of a joint whose bearing this contact is, else None (see the module's docstring)."""
    from ..motion.shapes import plane_basis

    pts = np.asarray(contact.points, float)
    for name, o, z in axes:
        if contact.kind == "planar":
            n = contact.normal
            if z is not None:
                if abs(n @ z) < 0.5:
                    continue
                p = o + z * (n @ (contact.centroid - o)) / (n @ z)
            else:
                if abs(n @ (o - contact.centroid)) > margin:
                    continue
                p = o - n * (n @ (o - contact.centroid))
            t1, t2 = plane_basis(n)
            poly = np.column_stack([pts @ t1, pts @ t2])
            if _in_convex_polygon(np.array([[p @ t1, p @ t2]]), poly, margin)[0]:
                return name
        else:
            r = pts - o
            if z is not None:
                r = r - np.outer(r @ z, z)
            d = np.linalg.norm(r, axis=1)
            if d.mean() > 0 and d.std() < 0.02 * d.mean():
                return name
    return None


def contact_springs(assembly, system, stiffness: float | None = None, tangential: float = DEFAULT_TANGENTIAL,
                    tol: float | None = None) -> tuple[list[ContactSprings], list[dict], list[str]]:
    """Contact springs of ``assembly`` on the meshes of ``system`` (an FESystem without contacts):
    (springs, skipped contacts with the reason, warnings)."""
    from ..motion import shapes as S
    from ..motion.contacts import REL_TOL, REPORT_REL_GAP, find_contacts

    names = [n for n in system.meshes if assembly.parts[n].brep]
    lo = {n: system.meshes[n].nodes.min(axis=0) for n in names}
    hi = {n: system.meshes[n].nodes.max(axis=0) for n in names}
    diag = float(np.linalg.norm(np.max(list(hi.values()), axis=0) - np.min(list(lo.values()), axis=0)))
    tol = REL_TOL * diag if tol is None else tol
    gap = max(REPORT_REL_GAP * diag, 10 * tol)
    joined = {frozenset((j.part1, j.part2)) for j in assembly.active_joints() if j.part2 is not None}
    pins: dict[str, list] = {}
    for j in assembly.active_joints():
        if j.type not in PIN_JOINTS + ("Ball",):
            continue
        f1 = assembly.parts[j.part1].placement * j.frame1
        axis = f1.R[:, 2] if j.type in PIN_JOINTS else None
        for p in (j.part1, j.part2):
            if p is not None:
                pins.setdefault(p, []).append((j.name, f1.t, axis))
    shapes, springs, skipped, warnings = {}, [], [], []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if np.any(lo[a] > hi[b] + gap) or np.any(lo[b] > hi[a] + gap):
                continue
            if frozenset((a, b)) in joined:
                continue
            for n in (a, b):
                if n not in shapes:
                    shapes[n] = S.transformed(S.shape_from_brep(assembly.parts[n].brep), assembly.parts[n].placement)
            rep = find_contacts([(a, shapes[a]), (b, shapes[b])], tol=tol)
            skipped.extend(s.to_dict() for s in rep.skipped)
            for c in rep.contacts:
                h = max(system.element_size[c.part_a], system.element_size[c.part_b])
                bearing = _is_bearing(c, pins.get(c.part_a, []) + pins.get(c.part_b, []), h)
                if bearing:
                    skipped.append({"parts": [c.part_a, c.part_b], "faces": [c.face_a, c.face_b],
                                    "reason": f"bearing of joint '{bearing}' (modelled by the joint)"})
                    continue
                face_a = S.faces(shapes[c.part_a])[int(c.face_a[4:]) - 1] if c.kind == "curved" else None
                made = _springs(c, system, stiffness, tangential, tol, face_a)
                if isinstance(made, str):
                    skipped.append({"parts": [c.part_a, c.part_b], "faces": [c.face_a, c.face_b], "reason": made})
                    continue
                springs.append(made)
                warnings.extend(made.warnings)
    return springs, skipped, warnings


def _springs(c, system, stiffness, tangential, tol, face_a=None) -> ContactSprings | str:
    from ..motion.shapes import plane_basis

    A, B = c.part_a, c.part_b
    ha, hb = system.element_size[A], system.element_size[B]
    h = max(ha, hb)
    ia, ib = system.part_nodes[A], system.part_nodes[B]
    mesh_a, mesh_b = system.meshes[A], system.meshes[B]
    surf = system.surface[A] - ia[0]  # local indices of A's boundary nodes
    xa = mesh_a.nodes[surf]
    if c.kind == "planar":
        n = c.normal
        t1, t2 = plane_basis(n)
        poly = np.column_stack([c.points @ t1, c.points @ t2])
        near = np.abs((xa - c.centroid) @ n) <= 0.01 * min(ha, hb) + 2 * tol
        near &= _in_convex_polygon(np.column_stack([xa @ t1, xa @ t2]), poly, 0.01 * h)
        normals = np.tile(n, (len(xa), 1))
        reach = 0.01 * min(ha, hb) + 2 * tol
    else:
        tree = cKDTree(c.points)
        spacing = np.sqrt(c.area / max(len(c.points), 1))
        dist, k = tree.query(xa)
        near = dist <= spacing + ha
        normals = c.normals[k]
        if face_a is not None:
            exact = _face_normals(face_a, xa[near])
            good = np.isfinite(exact[:, 0]) & (np.einsum("ij,ij->i", exact, normals[near]) > 0.5)
            idx = np.flatnonzero(near)
            normals[idx[good]] = exact[good]
            near[idx[~good]] = False
        # the two faceted surfaces of a curved contact are apart by up to the chord height h²/8R
        reach = 0.25 * h + 2 * tol
    sel = np.flatnonzero(near)
    if len(sel) == 0:
        return f"no node of {A}'s mesh on the contact (element size {ha:.3g} mm)"
    bnd = _Boundary(mesh_b.nodes, mesh_b.tets)
    face, _ = bnd.locate(xa[sel], normals[sel], reach)
    ok = face >= 0
    sel, face = sel[ok], face[ok]
    if len(sel) == 0:
        return f"no node of {A}'s mesh lies on {B}'s mesh surface (element sizes {ha:.3g}, {hb:.3g} mm)"
    nodes_a = surf[sel]  # local to A
    x = mesh_a.nodes[nodes_a]
    n = normals[sel]
    tets = mesh_b.tets[bnd.owner[face]]
    beta = _bary_tet(x, mesh_b.nodes[tets])
    w = _node_areas(mesh_a.tets, mesh_a.nodes, nodes_a)
    if w.sum() <= 0:
        w = np.ones(len(nodes_a))
    w *= c.area / w.sum()
    E = min(system.materials[A].E, system.materials[B].E)
    kn = float(stiffness) if stiffness is not None else E / h
    kt = tangential * kn
    t1, t2 = _tangents(n)
    P = len(nodes_a)
    dirs = np.stack([n, t1, t2], axis=1)  # (P, 3 rows, 3)
    coef = np.column_stack([-np.ones(P), beta])  # (P, 5): A's node, then B's tet corners
    gnodes = np.column_stack([ia[nodes_a], ib[tets]])  # (P, 5) global node indices
    rows = np.broadcast_to(np.arange(3 * P).reshape(P, 3, 1, 1), (P, 3, 5, 3))
    cols = np.broadcast_to((3 * gnodes)[:, None, :, None] + np.arange(3), (P, 3, 5, 3))
    vals = coef[:, None, :, None] * dirs[:, :, None, :]
    G = sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * P, 3 * system.n_nodes))
    s = (w[:, None] * np.array([kn, kt, kt])).ravel()
    keep = s > 0
    warn = []
    spread = np.linalg.svd(x - x.mean(axis=0), compute_uv=False) if P > 1 else np.zeros(3)
    if P < 3 or spread[1] < 1e-6 * max(spread[0], 1e-30):
        warn.append(f"contact {A}–{B} ({c.face_a}/{c.face_b}): {P} spring point(s) in a line, so it carries no "
                    f"moment about that line; a smaller element size would spread them")
    return ContactSprings((A, B), c.kind, (c.face_a, c.face_b), float(c.area), c.normal, x, G[keep], s[keep],
                          kn, kt, warn)
