"""Dense samples of a solid's boundary (OCP), for the realiser's distance-to-boundary constraint (Fig. 14).

2D: the section of the solid by the joint's plane as ordered loops (every ``spacing`` along each
edge) with an even–odd inside test, so the distance is signed. 3D: points on every face on a
(u, v) grid of about ``spacing``, kept when inside the face, with outward normals for the sign
(:class:`SurfaceSide`).
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Section
from OCP.BRepClass import BRepClass_FaceClassifier
from OCP.BRepTools import BRepTools
from OCP.GCPnts import GCPnts_AbscissaPoint
from OCP.gp import gp_Dir, gp_Pln, gp_Pnt, gp_Pnt2d
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_IN, TopAbs_ON
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS


def _edge_points(edge, spacing: float, curve_refine: int = 1) -> np.ndarray:
    """Points every ``spacing`` along the edge, every ``spacing / curve_refine`` unless it is a line."""
    from OCP.GeomAbs import GeomAbs_Line

    c = BRepAdaptor_Curve(edge)
    t0, t1 = c.FirstParameter(), c.LastParameter()
    length = GCPnts_AbscissaPoint.Length_s(c)
    if c.GetType() != GeomAbs_Line:
        spacing /= curve_refine
    n = max(2, int(math.ceil(length / spacing)) + 1)
    out = []
    for t in np.linspace(t0, t1, n):  # uniform in the parameter: fine for lines and B-spline profiles
        p = c.Value(float(t))
        out.append((p.X(), p.Y(), p.Z()))
    return np.array(out)


def section_loops(shape, origin, normal, spacing: float, curve_refine: int = 4) -> list[np.ndarray]:
    """The section's boundary as closed loops of points in order (edges joined into wires with
    ShapeAnalysis_FreeBounds; each wire walked with BRepTools_WireExplorer, which orients edges).
    Curved edges (earlier joints) are sampled ``curve_refine`` times denser: a polyline's chord
    error there is ~ step² / (8 r), (1/16 of it at 4×), where on lines it is none."""
    from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
    from OCP.TopTools import TopTools_HSequenceOfShape

    # the constructor builds the section (PerformNow): no second Build()
    sec = BRepAlgoAPI_Section(shape, gp_Pln(gp_Pnt(*map(float, origin)), gp_Dir(*map(float, normal))))
    edges = TopTools_HSequenceOfShape()
    exp = TopExp_Explorer(sec.Shape(), TopAbs_EDGE)
    while exp.More():
        edges.Append(exp.Current())
        exp.Next()
    wires = TopTools_HSequenceOfShape()
    ShapeAnalysis_FreeBounds.ConnectEdgesToWires_s(edges, 1e-6, False, wires)
    loops = [_wire_points(TopoDS.Wire_s(wires.Value(i)), spacing, curve_refine) for i in range(1, wires.Length() + 1)]
    return [lp for lp in loops if len(lp)]


def cap_loops(shape, origin, axis, spacing: float, curve_refine: int = 4) -> list[np.ndarray] | None:
    """A prism's section through ``origin`` across ``axis``, from its cap: the boundary of its one
    planar face farthest along ``axis``, moved into the plane through ``origin``. A prism's
    section is its cap's outline, so these are the curves :func:`section_loops` finds, without
    OCC's section Boolean (0.14 s a joint on the 14-brick tower, 14 % of its design). None when
    the shape has no single cap face there (not a prism, or caps OCC left in pieces)."""
    from OCP.GeomAbs import GeomAbs_Plane
    from OCP.TopAbs import TopAbs_WIRE

    a = np.asarray(axis, float) / np.linalg.norm(axis)
    caps = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        surf = BRepAdaptor_Surface(face)
        if surf.GetType() == GeomAbs_Plane:
            d = surf.Plane().Axis().Direction()
            if abs(d.X() * a[0] + d.Y() * a[1] + d.Z() * a[2]) > 1.0 - 1e-9:
                loc = surf.Plane().Location()
                caps.append((float(np.array([loc.X(), loc.Y(), loc.Z()]) @ a), face))
        exp.Next()
    if not caps:
        return None
    top = max(level for level, _ in caps)
    at_top = [f for level, f in caps if top - level <= 1e-6]
    if len(at_top) != 1:
        return None
    shift = (float(np.asarray(origin, float) @ a) - top) * a
    loops = []
    wexp = TopExp_Explorer(at_top[0], TopAbs_WIRE)
    while wexp.More():
        pts = _wire_points(TopoDS.Wire_s(wexp.Current()), spacing, curve_refine, at_top[0])
        if len(pts):
            loops.append(pts + shift)
        wexp.Next()
    return loops


def _wire_points(wire, spacing: float, curve_refine: int, face=None) -> np.ndarray:
    """The wire's edges in order (BRepTools_WireExplorer orients them), each sampled by
    :func:`_edge_points`, as one array."""
    from OCP.BRepTools import BRepTools_WireExplorer
    from OCP.TopAbs import TopAbs_REVERSED

    pts = []
    we = BRepTools_WireExplorer(wire) if face is None else BRepTools_WireExplorer(wire, face)
    while we.More():
        e = _edge_points(we.Current(), spacing, curve_refine)
        pts.append(e[::-1] if we.Current().Orientation() == TopAbs_REVERSED else e)
        we.Next()
    return np.vstack(pts) if pts else np.zeros((0, 3))


class PlanarRegion:
    """Even–odd point-in-region test for loops in a plane (vectorised ray casting in 2D).

    The segments are bucketed into horizontal bands between consecutive vertex heights: a ray at
    height y in band [Y_k, Y_k+1) crosses exactly the segments with min y ≤ Y_k < max y (the
    half-open rule of the plain test), so each point is tested against its band's few segments
    instead of all of them (the realiser calls this ~10⁴ times per joint)."""

    def __init__(self, loops: list[np.ndarray], e1, e2):
        self.e1, self.e2 = np.asarray(e1, float), np.asarray(e2, float)
        segs = []
        for lp in loops:
            uv = np.column_stack([lp @ self.e1, lp @ self.e2])
            segs.append(np.hstack([uv, np.roll(uv, -1, axis=0)]))
        self.segs = np.vstack(segs) if segs else np.zeros((0, 4))
        self.segs = self.segs[self.segs[:, 1] != self.segs[:, 3]]  # horizontal segments never count
        x0, y0, x1, y1 = self.segs.T
        self.levels = np.unique(np.concatenate([y0, y1]))
        lo, hi = np.minimum(y0, y1), np.maximum(y0, y1)
        members = [np.flatnonzero((lo <= yk) & (yk < hi)) for yk in self.levels]
        width = max([1] + [len(m) for m in members])
        # per band: the segments' x at y as x = c + y·s, padded with x = −inf (never right of p)
        self.c = np.full((len(self.levels), width), -np.inf)
        self.s = np.zeros((len(self.levels), width))
        for k, m in enumerate(members):
            slope = (x1[m] - x0[m]) / (y1[m] - y0[m])
            self.c[k, :len(m)] = x0[m] - y0[m] * slope
            self.s[k, :len(m)] = slope

    def inside(self, points) -> np.ndarray:
        p = np.atleast_2d(points)
        x, y = p @ self.e1, p @ self.e2
        band = np.searchsorted(self.levels, y, side="right") - 1
        valid = (band >= 0) & (band < len(self.levels) - 1)
        band = np.minimum(np.maximum(band, 0), len(self.levels) - 1)  # np.clip's own cost is most of it
        xi = self.c[band] + y[:, None] * self.s[band]
        return valid & (np.count_nonzero(x[:, None] < xi, axis=1) % 2 == 1)


def surface_boundary(shape, spacing: float, with_normals: bool = False):
    """Points on every face on a (u, v) grid of about ``spacing`` (kept when inside the face) and
    along every edge. ``with_normals``: also the outward unit normals of the face samples
    ((points, face_points, face_normals)), for a signed distance."""
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.TopAbs import TopAbs_REVERSED

    pts, fpts, fnrm = [], [], []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        surf = BRepAdaptor_Surface(face, True)
        flip = -1.0 if face.Orientation() == TopAbs_REVERSED else 1.0
        u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
        p00, p10, p01 = (surf.Value(u, v) for u, v in ((u0, v0), (u1, v0), (u0, v1)))
        lu = max(p00.Distance(p10), spacing)
        lv = max(p00.Distance(p01), spacing)
        nu, nv = max(2, int(math.ceil(lu / spacing)) + 1), max(2, int(math.ceil(lv / spacing)) + 1)
        for u in np.linspace(u0, u1, nu):
            for v in np.linspace(v0, v1, nv):
                if BRepClass_FaceClassifier(face, gp_Pnt2d(float(u), float(v)), 1e-7).State() in (TopAbs_IN, TopAbs_ON):
                    p = surf.Value(float(u), float(v))
                    pts.append((p.X(), p.Y(), p.Z()))
                    if with_normals:
                        props = BRepLProp_SLProps(surf, float(u), float(v), 1, 1e-9)
                        if props.IsNormalDefined():
                            d = props.Normal()
                            fpts.append(pts[-1])
                            fnrm.append((flip * d.X(), flip * d.Y(), flip * d.Z()))
        exp.Next()
        ex2 = TopExp_Explorer(face, TopAbs_EDGE)
        while ex2.More():
            pts.extend(map(tuple, _edge_points(TopoDS.Edge_s(ex2.Current()), spacing)))
            ex2.Next()
    if with_normals:
        return np.array(pts, float), np.array(fpts, float).reshape(-1, 3), np.array(fnrm, float).reshape(-1, 3)
    return np.array(pts, float)


class SurfaceSide:
    """Inside test of a closed surface from outward-normal samples: p is inside when it lies
    behind the nearest sample's tangent plane (exact for the flat faces of a contact region,
    a sampling-accurate sign near curved ones). A point sampled by several faces (their common
    border) takes the mean of their normals: with one face's normal, points outside a convex edge
    whose nearest sample is on the border counted as inside when it was the other face's (49 of
    2 020 random points clear of a box-and-cylinder union, up to 3.3 mm outside; none now)."""

    def __init__(self, points: np.ndarray, normals: np.ndarray):
        from scipy.spatial import cKDTree

        self.pts, self.nrm = np.asarray(points, float), np.asarray(normals, float)
        self.tree = cKDTree(self.pts)
        if len(self.pts) > 1:
            self.nrm = _pseudo_normals(self.tree, self.pts, self.nrm)

    def inside(self, p) -> np.ndarray:
        p = np.atleast_2d(p)
        _, i = self.tree.query(p)
        return self.side(p, i)

    def side(self, p: np.ndarray, nearest: np.ndarray) -> np.ndarray:
        """Inside by the given nearest samples' tangent planes."""
        return np.einsum("ij,ij->i", p - self.pts[nearest], self.nrm[nearest]) <= 0.0


def same_point_tolerance(pts: np.ndarray) -> float:
    """Samples closer than this are one point sampled twice (by two faces, or a face and an edge)."""
    return 1e-9 * float(np.max(np.ptp(pts, axis=0)))


def _pseudo_normals(tree, pts: np.ndarray, nrm: np.ndarray) -> np.ndarray:
    """The normals with each point sampled by several faces (their common border) given the mean
    of those faces' normals: the edge's pseudo-normal, whose tangent plane tells the side of a point
    nearest to that edge (one face's plane does not: outside a convex edge, behind the other face)."""
    pairs = tree.query_pairs(same_point_tolerance(pts), output_type="ndarray")
    if not len(pairs):
        return nrm
    out = nrm.copy()
    g = nx.Graph()
    g.add_edges_from(map(tuple, pairs))
    for group in nx.connected_components(g):
        idx = np.fromiter(group, int)
        m = nrm[idx].sum(axis=0)
        n = np.linalg.norm(m)
        if n > 1e-12:
            out[idx] = m / n
    return out


def surface_triangles(shape, max_edge: float, deflection: float) -> np.ndarray:
    """The shape's boundary as triangles (m, 3, 3): OCC's mesh (``BRepMesh_IncrementalMesh``,
    linear ``deflection``), each triangle bisected at its longest edge until no edge is longer
    than ``max_edge`` (planar faces come as a few long triangles; :class:`realize.MeshDistance`
    finds a point's nearest triangle among those with the nearest centroids, which needs small ones)."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopLoc import TopLoc_Location

    BRepMesh_IncrementalMesh(shape, deflection, False, 0.2, False)
    tris = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        exp.Next()
        if tri is None:
            continue
        trsf = loc.Transformation()
        nodes = np.array([[q.X(), q.Y(), q.Z()] for q in
                          (tri.Node(i).Transformed(trsf) for i in range(1, tri.NbNodes() + 1))])
        idx = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)]) - 1
        tris.append(nodes[idx])
    t = np.concatenate(tris) if tris else np.zeros((0, 3, 3))
    for _ in range(64):  # bisect each long triangle's longest edge (a fan of slivers stays a fan)
        ln = np.linalg.norm(t - np.roll(t, -1, axis=1), axis=2)  # edge k runs from vertex k to k+1
        k = np.argmax(ln, axis=1)
        big = ln[np.arange(len(t)), k] > max_edge
        if not np.any(big):
            break
        tb, kb = t[big], k[big]
        rows = np.arange(len(tb))
        p0, p1, p2 = tb[rows, kb], tb[rows, (kb + 1) % 3], tb[rows, (kb + 2) % 3]
        mid = 0.5 * (p0 + p1)
        t = np.concatenate([t[~big], np.stack([p0, mid, p2], 1), np.stack([mid, p1, p2], 1)])
    return t
