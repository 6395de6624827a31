"""Clearance between two parts that touch on joint surfaces (issue 6, ``export-step --clearance``). Pure OCP.

:func:`apply_clearance` insets part B's side of every surface it shares with part A by ``gap``, so
that printed or milled parts fit: afterwards B is ``gap`` from A across the joint and B lost about
``gap × joint area`` of volume.

How, and why this way. B − offset(A, gap) (``BRepOffsetAPI_MakeOffsetShape`` on the whole of A) and
offsetting B's joint faces in place (``BRepOffset_MakeOffset.SetOffsetOnFace``) are the textbook
answers, and both work on the swept n/z-type faces; on the 3D n-type joint (a Bézier patch in a
planar ring) they fail, crash the process or — worst — return a valid solid of the wrong volume
(at gaps ≤ 0.05 mm on the 10 × 8 mm test patch): the patch meets the ring along a kink whose angle
falls to zero at the rectangle's corners. So B is cut by one slab per shared face instead
(:func:`clearance_tools`), none of which needs the offset of a kinked shell:

* planar faces: a prism of the face along its normal (exact). The face is first grown by a
  margin across every edge (:func:`_grown_plane_face`): outwards, so that the slab crosses B's side
  faces instead of ending on them, and into its holes, where it fills the wedge that two slabs
  leave where B wraps around A at a kink; but by the gap only where B's face goes on in the same
  plane (:func:`_plane_slab_base`);
* curved faces: the face thickened by ``gap`` (``BRepOffset_MakeOffset`` with thickening — one
  smooth face, which it handles), extended within its surface's own parameter range (the joint
  tools of :mod:`.solids` are larger than the parts; a patch is not, the ring grows into it).
  On C2 surfaces the slab starts ``OVERSHOOT·gap`` inside A, so that no tool face coincides with
  B's face (the offset of an offset surface that this needs fails on C1 surfaces, which the
  engine's realised joints can be: there the slab starts on the face).

Next to a patch the slabs' tops would touch tangentially at the patch corners (the patch is tangent
to the ring there), which OCC's booleans do not survive: the planar slab is made
``PLANE_SHIFT`` (0.2 %) thinner when the patch rises into B and that much thicker when it dips out
of B, so the two tops never meet.

B is cut by the union of the slabs: cut by them as separate tools, OCC's Boolean left a deep
z-type patch's slab in B as a second solid.

The thickened faces are ``Geom_OffsetSurface``s, on which OCC's volume integration is unreliable
(it moved by 0.5 % with the requested accuracy on the test joints); ``ShapeCustom.ConvertToBSpline``
turns them into B-splines (measured deviation < 3e-8 mm), which also keeps the STEP files plain
B-spline geometry.

:func:`check_clearance` checks what issue 6 asks: both shapes valid solids, no overlap, the
minimum distance between their boundaries (``BRepExtrema_DistShapeShape`` on the shells: on solids
it reports 0 when its classifier puts a vertex of B inside A, as it did at gap 0.01 on the patch)
equal to ``gap`` within 1 %, and B's volume decreased by ``gap × joint area``: within 1 % plus
``gap × (edge length of the joint faces) / joint area``, since the band between a surface and its
offset differs from gap × area by terms of order gap² at the joint's edges and kinks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.BRepExtrema import BRepExtrema_DistShapeShape
from OCP.BRepGProp import BRepGProp
from OCP.BRepLib import BRepLib
from OCP.BRepOffset import BRepOffset_MakeOffset, BRepOffset_Skin
from OCP.BRepOffsetAPI import BRepOffsetAPI_MakeOffset, BRepOffsetAPI_MakeOffsetShape
from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakePrism
from OCP.BRepTools import BRepTools
from OCP.Geom import Geom_BSplineSurface
from OCP.GeomAbs import GeomAbs_Arc, GeomAbs_Intersection, GeomAbs_Plane
from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt, gp_Vec
from OCP.GProp import GProp_GProps
from OCP.Message import Message_ProgressRange
from OCP.ShapeCustom import ShapeCustom
from OCP.ShapeFix import ShapeFix_Face
from OCP.TopAbs import (
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_FORWARD,
    TopAbs_REVERSED,
    TopAbs_SHELL,
    TopAbs_SOLID,
    TopAbs_WIRE,
)
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopoDS import TopoDS
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

from ..occ import boolean
from . import solids as S

#: a planar face's slab is this fraction thinner (thicker) than the gap next to a curved face that
#: rises into B (dips out of B), see :func:`clearance_tools`
PLANE_SHIFT = 2e-3
#: curved faces' slabs start this fraction of the gap inside A (see :func:`_layer`)
OVERSHOOT = 0.5
#: the minimum distance must be gap within this relative error (the brief: 1 %)
DISTANCE_TOL = 0.01
#: the volume B loses must be gap × joint area within this relative error, plus gap × edge length / area
VOLUME_TOL = 0.01


class ClearanceError(RuntimeError):
    """The inset could not be built or fails a check; the message says which and by how much."""


@dataclass
class ClearanceCheck:
    gap: float
    valid_a: bool
    valid_b: bool
    solids_b: int
    distance: float  # between the two boundaries
    overlap_volume: float
    volume_before: float
    volume_after: float
    joint_area: float
    edge_length: float  # of the joint faces' edges, each once
    problems: list[str] = field(default_factory=list)

    @property
    def volume_removed(self) -> float:
        return self.volume_before - self.volume_after

    @property
    def expected_removed(self) -> float:
        return self.gap * self.joint_area

    @property
    def distance_rel_error(self) -> float:
        return abs(self.distance - self.gap) / self.gap if self.gap else 0.0

    @property
    def volume_rel_error(self) -> float:
        e = self.expected_removed
        return abs(self.volume_removed - e) / e if e else 0.0

    @property
    def volume_tol(self) -> float:
        return VOLUME_TOL + self.gap * self.edge_length / self.joint_area if self.joint_area else VOLUME_TOL

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict:
        return {"gap": self.gap, "distance": self.distance, "overlap_volume": self.overlap_volume,
                "volume_before": self.volume_before, "volume_after": self.volume_after,
                "volume_removed": self.volume_removed, "joint_area": self.joint_area,
                "expected_removed": self.expected_removed, "volume_rel_error": self.volume_rel_error,
                "volume_tol": self.volume_tol, "ok": self.ok, "problems": list(self.problems)}


def _diag(shape) -> float:
    return float(np.linalg.norm(np.ptp(S.bbox_corners(shape), axis=0)))


def shared_faces(shape_b, shape_a, tol: float | None = None) -> list:
    """Faces of B that lie on A's boundary (every interior sample point within ``tol`` of A).

    A face of B that only partly touches A raises :class:`ClearanceError`: insetting it whole would
    open a gap where the parts do not touch, and leaving it would leave no clearance where they do."""
    tol = 1e-6 * max(_diag(shape_a), _diag(shape_b)) if tol is None else tol
    # to A's shells: to the solid, OCC's distance is 0 wherever its classifier puts the point
    # inside, and beside a B-spline face it did 0.07 mm outside (a cap face of a designed arm next
    # to its s-type joint "partly touched" the post)
    boundary = S._as_one(S.sub_shapes(shape_a, TopAbs_SHELL))
    out = []
    for f in S.sub_shapes(shape_b, TopAbs_FACE):
        pts = S._face_samples([f], 9)
        on = [S.point_distance(p, boundary, tol) < tol for p in pts]
        if pts and all(on):
            out.append(f)
        elif any(on):
            raise ClearanceError(f"a face of B (area {S.area(f):.4g}) only partly touches A: "
                                 "split it along A's boundary first")
    return out


def _outward_normal_plane(face) -> tuple[gp_Pnt, np.ndarray]:
    pln = BRepAdaptor_Surface(face, True).Plane()
    ax = pln.Axis()
    d = ax.Direction()
    n = np.array([d.X(), d.Y(), d.Z()])
    if not pln.Direct():
        xd, yd = pln.XAxis().Direction(), pln.YAxis().Direction()
        n = np.cross([xd.X(), xd.Y(), xd.Z()], [yd.X(), yd.Y(), yd.Z()])
    if face.Orientation() == TopAbs_REVERSED:
        n = -n
    return ax.Location(), n / np.linalg.norm(n)


def _grown_plane_face(face, margin: float):
    """A planar face grown by ``margin`` across every edge: outer wire outwards, holes inwards."""
    fwd = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    mk = BRepOffsetAPI_MakeOffset(fwd, GeomAbs_Intersection)
    mk.Perform(margin)
    if not mk.IsDone():
        raise ClearanceError(f"cannot grow a planar joint face (area {S.area(face):.4g}) by {margin:g}")
    wires = []
    it = TopExp_Explorer(mk.Shape(), TopAbs_WIRE)
    while it.More():
        wires.append(TopoDS.Wire_s(it.Current()))
        it.Next()
    pln = BRepAdaptor_Surface(fwd, False).Plane()
    faces = [BRepBuilderAPI_MakeFace(pln, w, True).Face() for w in wires]
    outer = max(range(len(faces)), key=lambda i: S.area(faces[i]))
    mf = BRepBuilderAPI_MakeFace(pln, wires[outer], True)
    for i, w in enumerate(wires):
        if i != outer:
            mf.Add(w)
    fix = ShapeFix_Face(mf.Face())
    fix.FixOrientation()
    fix.Perform()
    grown = fix.Face()
    return grown.Reversed() if face.Orientation() == TopAbs_REVERSED else grown


def _extended_face(face, margin: float):
    """The face grown by about ``margin`` beyond its boundary, on its own surface.

    Planes grow across every edge, holes included (:func:`_grown_plane_face`); other surfaces
    within their own parameter bounds (a joint face cut from an extended tool surface grows, a
    Bézier patch bounded by the face does not: the planar ring around it grows into it)."""
    if BRepAdaptor_Surface(face, False).GetType() == GeomAbs_Plane:
        return _grown_plane_face(face, margin)
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    whole = BRep_Tool.Surface_s(face)
    p, d1u, d1v = gp_Pnt(), gp_Vec(), gp_Vec()
    whole.D1(0.5 * (u0 + u1), 0.5 * (v0 + v1), p, d1u, d1v)
    du = margin / max(d1u.Magnitude(), 1e-12)
    dv = margin / max(d1v.Magnitude(), 1e-12)
    surf = _smooth_piece(whole, (u0, u1, v0, v1))
    su0, su1, sv0, sv1 = surf.Bounds()
    bounds = (max(u0 - du, su0), min(u1 + du, su1), max(v0 - dv, sv0), min(v1 + dv, sv1))
    if surf is whole and all(abs(a - b) < 1e-12 for a, b in zip(bounds, (u0, u1, v0, v1))):
        return face
    grown = BRepBuilderAPI_MakeFace(surf, *bounds, 1e-7).Face()
    return grown.Reversed() if face.Orientation() == TopAbs_REVERSED else grown


def _smooth_piece(surf, uv):
    """The piece of a B-spline surface between the C⁰ knots (multiplicity ≥ degree) nearest the
    face's parameter range ``uv`` on either side; other surfaces as they are. A hooked 2D joint's
    tool turns where the joint face ends (:func:`.solids.extension_ends`): grown across the kink the
    face cannot be thickened (OCC: ``BRepOffset_C0Geometry``), so its slab ends there and a
    cylinder covers the kink (:func:`_kink_cylinders`)."""
    if not isinstance(surf, Geom_BSplineSurface):
        return surf
    bounds = list(surf.Bounds())
    cut = list(bounds)
    for d, c0 in enumerate(_c0_knots(surf)):
        tol = 1e-9 * max(1.0, bounds[2 * d + 1] - bounds[2 * d])
        cut[2 * d] = max([k for k in c0 if k <= uv[2 * d] + tol], default=bounds[2 * d])
        cut[2 * d + 1] = min([k for k in c0 if k >= uv[2 * d + 1] - tol], default=bounds[2 * d + 1])
    if cut == bounds:
        return surf
    piece = surf.Copy()
    piece.Segment(*cut)
    return piece


def _c0_knots(surf) -> tuple[list[float], list[float]]:
    """A B-spline surface's interior knots in u and in v where it is only C⁰ (multiplicity ≥ degree)."""
    return ([surf.UKnot(i) for i in range(2, surf.NbUKnots()) if surf.UMultiplicity(i) >= surf.UDegree()],
            [surf.VKnot(i) for i in range(2, surf.NbVKnots()) if surf.VMultiplicity(i) >= surf.VDegree()])


def _kink_edges(face) -> list[tuple[np.ndarray, np.ndarray]]:
    """The straight edges (end points) along which a curved joint face ends at a kink of its
    surface: the isolines at C⁰ knots on its boundary (a hooked 2D joint's tool turns there)."""
    surf = BRep_Tool.Surface_s(face)
    if not isinstance(surf, Geom_BSplineSurface):
        return []
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    out = []
    for in_u, c0, lo, hi in zip((True, False), _c0_knots(surf), (u0, v0), (u1, v1)):
        tol = 1e-9 * max(1.0, abs(hi - lo))
        for k in c0:
            if min(abs(k - lo), abs(k - hi)) > tol:
                continue
            ends = [surf.Value(k, v) if in_u else surf.Value(v, k) for v in ((v0, v1) if in_u else (u0, u1))]
            mid = surf.Value(k, 0.5 * (v0 + v1)) if in_u else surf.Value(0.5 * (u0 + u1), k)
            p0, p1, pm = (np.array([q.X(), q.Y(), q.Z()]) for q in (*ends, mid))
            length = float(np.linalg.norm(p1 - p0))
            if length > 0 and np.linalg.norm(pm - 0.5 * (p0 + p1)) <= 1e-9 * max(1.0, length):
                out.append((p0, p1))
    return out


def _kink_cylinders(face, gap: float, margin: float) -> list:
    """A cylinder of radius ``gap`` around each kink edge of the face (:func:`_kink_edges`). There
    the other part's wedge (or the inset part's own corner) meets the joint face's end: the slabs
    alone left B 0.53–0.58 × gap from A at a hooked joint's kink, where B's unshared face goes on."""
    tools = []
    for p0, p1 in _kink_edges(face):
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        base = p0 - margin * d
        ax = gp_Ax2(gp_Pnt(*map(float, base)), gp_Dir(*map(float, d)))
        tools.append(BRepPrimAPI_MakeCylinder(ax, gap, float(np.linalg.norm(p1 - p0)) + 2 * margin).Shape())
    return tools


def _thicken(face, offset: float):
    mo = BRepOffset_MakeOffset()
    mo.Initialize(face, offset, 1e-7, BRepOffset_Skin, False, False, GeomAbs_Arc, True, False)
    mo.MakeOffsetShape(Message_ProgressRange())
    if not mo.IsDone():
        raise ClearanceError(f"cannot thicken a joint face (area {S.area(face):.4g}) by {abs(offset):g} "
                             f"(OCC error {mo.Error()})")
    return mo.Shape()


def _coplanar_neighbours(shape_b, face, faces) -> list:
    """B's planar faces that continue ``face``'s plane across one of its edges and are not in ``faces``."""
    ancestors = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape_b, TopAbs_EDGE, TopAbs_FACE, ancestors)
    pnt, n = _outward_normal_plane(face)
    p0 = np.array([pnt.X(), pnt.Y(), pnt.Z()])
    tol = 1e-7 * max(1.0, _diag(shape_b))
    out = []
    for e in _edges(face):
        if not ancestors.Contains(e):
            continue
        for g in ancestors.FindFromKey(e):
            g = TopoDS.Face_s(g)
            if any(g.IsSame(x) for x in (face, *faces, *out)):
                continue
            if BRepAdaptor_Surface(g, False).GetType() != GeomAbs_Plane:
                continue
            q, ng = _outward_normal_plane(g)
            if ng @ n > 1.0 - 1e-9 and abs((np.array([q.X(), q.Y(), q.Z()]) - p0) @ n) < tol:
                out.append(g)
    return out


def _plane_slab_base(face, shape_b, faces, gap: float, margin: float):
    """The planar face's slab base: grown by ``margin`` across every edge, except by ``gap`` only
    where B's boundary goes on in the same plane (a joint face inside a larger face of B, as on a
    slab that a block stands on). There the inset is a step in B's face, and it must reach ``gap``
    beyond the joint for A's edge to be ``gap`` from B; more would remove volume for nothing (it
    was 5.2 % over gap × area on the 3D slope's slab with the margin everywhere)."""
    grown = _grown_plane_face(face, margin)
    beside = _coplanar_neighbours(shape_b, face, faces)
    if not beside:
        return grown
    beyond = boolean(BRepAlgoAPI_Cut(), beside, [_grown_plane_face(face, gap)])
    base = boolean(BRepAlgoAPI_Cut(), [grown], [beyond]) if beyond is not None else None
    if base is None:
        raise ClearanceError(f"cannot trim a planar joint face's slab (area {S.area(face):.4g}) to B's boundary")
    return base


def _layer(face, gap: float, margin: float, base=None):
    """The slab of thickness ``gap`` on B's side of one of B's faces (B's faces point out of B);
    ``base``: a planar face's grown face, when not :func:`_extended_face`'s.

    A curved face's slab starts ``OVERSHOOT·gap`` on A's side of the face, inside A: a slab whose
    base coincides with B's face made the cut fail on the patch joints at gaps below 0.1 mm. That
    needs the offset of an offset surface, which OCC only builds on C2 surfaces; on C1 surfaces (the
    joint faces may have double knots) the slab starts on the face."""
    ext = _extended_face(face, margin) if base is None else base
    if BRepAdaptor_Surface(face, False).GetType() == GeomAbs_Plane:
        _, n = _outward_normal_plane(face)
        return BRepPrimAPI_MakePrism(ext, gp_Vec(*(-gap * n))).Shape()
    surf = BRep_Tool.Surface_s(TopoDS.Face_s(ext))
    if not (surf.IsCNu(2) and surf.IsCNv(2)):
        return _thicken(ext, -gap)
    over = OVERSHOOT * gap
    mk = BRepOffsetAPI_MakeOffsetShape()
    mk.PerformByJoin(ext, over, 1e-7)
    if not mk.IsDone():
        raise ClearanceError(f"cannot offset a joint face (area {S.area(face):.4g}) by {over:g}")
    return _thicken(S.sub_shapes(mk.Shape(), TopAbs_FACE)[0], -(gap + over))


def _edges(shape) -> list:
    out, it = [], TopExp_Explorer(shape, TopAbs_EDGE)
    while it.More():
        out.append(TopoDS.Edge_s(it.Current()))
        it.Next()
    return out


def _neighbour_side(face, faces) -> int:
    """+1 when the curved faces that share an edge with planar ``face`` rise from its plane into B
    (B has a dent there), −1 when they dip out of B, 0 without curved neighbours."""
    pnt, n_out = _outward_normal_plane(face)
    p0 = np.array([pnt.X(), pnt.Y(), pnt.Z()])
    edges = _edges(face)
    side = 0
    for f in faces:
        if f.IsSame(face) or BRepAdaptor_Surface(f, False).GetType() == GeomAbs_Plane:
            continue
        if not any(e.IsSame(g) for e in edges for g in _edges(f)):
            continue
        u0, u1, v0, v1 = BRepTools.UVBounds_s(f)
        q = BRep_Tool.Surface_s(f).Value(0.5 * (u0 + u1), 0.5 * (v0 + v1))
        h = float((np.array([q.X(), q.Y(), q.Z()]) - p0) @ -n_out)
        side = 1 if h > 0 else (-1 if side == 0 else side)
    return side


def clearance_tools(shape_b, faces, gap: float) -> list:
    """The solids that B is cut by (see the module docstring)."""
    margin = 2.0 * gap + 1e-3 * _diag(shape_b)
    tools = []
    for f in faces:
        if BRepAdaptor_Surface(f, False).GetType() == GeomAbs_Plane:
            g = gap * (1.0 - PLANE_SHIFT * _neighbour_side(f, faces))
            tools.append(_layer(f, g, margin, _plane_slab_base(f, shape_b, faces, gap, margin)))
        else:
            tools.append(_layer(f, gap, margin))
            tools += _kink_cylinders(f, gap, margin)
    return tools


def _length(edges) -> float:
    total = 0.0
    for e in edges:
        props = GProp_GProps()
        BRepGProp.LinearProperties_s(e, props)
        total += props.Mass()
    return total


def _unique(shapes) -> list:
    out = []
    for x in shapes:
        if not any(x.IsSame(y) for y in out):
            out.append(x)
    return out


def boundary_distance(a, b) -> float:
    """Minimum distance between the shells of two solids (NaN when BRepExtrema finds none)."""
    d = BRepExtrema_DistShapeShape(S._as_one(S.sub_shapes(a, TopAbs_SHELL)), S._as_one(S.sub_shapes(b, TopAbs_SHELL)))
    d.Perform()
    return d.Value() if d.IsDone() and d.NbSolution() else math.nan


def check_clearance(shape_a, shape_b, new_b, gap: float, faces) -> ClearanceCheck:
    """The checks of the module docstring on B inset to ``new_b``; ``faces``: B's shared faces."""
    solids = S.sub_shapes(new_b, TopAbs_SOLID)
    chk = ClearanceCheck(gap, S.is_valid(shape_a), S.is_valid(new_b), len(solids), boundary_distance(shape_a, new_b),
                         S.common_volume(shape_a, new_b), S.volume(shape_b), S.volume(new_b),
                         S.area(S._as_one(faces)), _length(_unique([e for f in faces for e in _edges(f)])))
    p = chk.problems
    if not chk.valid_a or not chk.valid_b or len(solids) != 1:
        p.append(f"not two valid solids (A valid {chk.valid_a}, B valid {chk.valid_b}, B has {len(solids)} solid(s))")
    if not chk.overlap_volume < 1e-9 * chk.volume_after:
        p.append(f"the parts overlap: common volume {chk.overlap_volume:.3g} mm^3")
    if not chk.distance_rel_error <= DISTANCE_TOL:
        p.append(f"minimum distance {chk.distance:.6g} is not the gap {gap:g} within {DISTANCE_TOL:.0%}")
    if not chk.volume_rel_error <= chk.volume_tol:
        p.append(f"B lost {chk.volume_removed:.6g} mm^3, not gap x joint area = {chk.expected_removed:.6g} "
                 f"within {chk.volume_tol:.1%}")
    return chk


@dataclass
class ClearanceResult:
    shape_a: object
    shape_b: object
    check: ClearanceCheck | None
    faces: int


def inset(shape_a, shape_b, gap: float) -> ClearanceResult:
    """:func:`apply_clearance` with the check's numbers (``check`` is None at gap 0)."""
    if gap < 0:
        raise ClearanceError(f"clearance must not be negative, got {gap:g}")
    if gap == 0:
        return ClearanceResult(shape_a, shape_b, None, 0)
    faces = shared_faces(shape_b, shape_a)
    if not faces:
        raise ClearanceError("the parts share no surface: nothing to inset")
    tools = clearance_tools(shape_b, faces, gap)
    if len(tools) > 1:
        # one tool: cut by the ring's slab and the deep z-type patch's slab together (they overlap
        # where the ring is grown into the patch), OCC's Boolean left the patch's slab in B as a
        # second solid, on either part; cut by their union it gives one valid solid
        tools = [boolean(BRepAlgoAPI_Fuse(), tools[:1], tools[1:])]
        if tools[0] is None:
            raise ClearanceError("fusing the clearance layers of the joint faces failed")
    cut = boolean(BRepAlgoAPI_Cut(), [shape_b], tools)
    if cut is None:
        raise ClearanceError("cutting the clearance layer out of B failed")
    new_b = ShapeCustom.ConvertToBSpline_s(cut, False, False, True, False)
    # the approximated surfaces' edges need their pcurves and tolerances brought back in line
    # (BRepCheck rejected the patch joint at gap 0.2 without this)
    BRepLib.SameParameter_s(new_b, 1e-5, True)
    solids = S.sub_shapes(new_b, TopAbs_SOLID)
    if len(solids) == 1:
        new_b = solids[0]
    chk = check_clearance(shape_a, shape_b, new_b, gap, faces)
    return ClearanceResult(shape_a, new_b, chk, len(faces))


def apply_clearance(shape_a, shape_b, gap: float):
    """(A, B inset by ``gap`` along every surface it shares with A); raises :class:`ClearanceError`
    when the result fails a check. Gap 0 returns the two shapes unchanged."""
    res = inset(shape_a, shape_b, gap)
    if res.check is not None and not res.check.ok:
        raise ClearanceError("; ".join(res.check.problems))
    return res.shape_a, res.shape_b
