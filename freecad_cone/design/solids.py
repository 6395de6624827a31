"""Cone-joint solids with OCC (OCP): exact B-spline joint faces, splitting, checks, STEP (MOCCA §6.3, issue 6).

* :func:`planar_joint_face` — the swept n/z-type profile as one exact ``Geom_BSplineSurface``
  (degree 3 along the profile, 1 through the thickness). The profile's B-spline (knots and
  coefficients from scipy, :mod:`.profiles`) is a height field over x, so with the x-poles at the
  Greville abscissae the surface *is* {x·ex + y(x)·ey + z·ez}. It is extended beyond both ends of
  the contact by the profile's tangent lines (C² because the natural spline has y'' = 0 at its
  ends, so the extension lies in the same spline space; fitted exactly by least squares) and
  beyond the thickness, so that it cuts the parts' side faces transversally instead of ending on
  their edges. ``GeomAPI_Interpolate``/``GeomAPI_PointsToBSpline`` are not used: they choose their
  own (chord-length) parametrisation and end conditions, so their curve would not be the natural
  spline of the model whose exact derivatives give the motion cone.
* :func:`patch_joint_shell` — the 3D n-type Bézier patch (degree 3 × 3 B-spline face) plus the
  planar rest of the contact as a planar face with the patch's boundary wire as its hole: a shell
  whose two faces share the boundary edges.
* :func:`split_union` — fuse the two parts (``BRepAlgoAPI_Fuse`` + ``ShapeUpgrade_UnifySameDomain``),
  split the union by the tool (``BRepAlgoAPI_Splitter``) and give each piece to the side it
  mostly overlaps; :func:`check_split` — validity (``BRepCheck_Analyzer``), closed shells,
  volume conservation, overlap (``BRepAlgoAPI_Common``) and that both parts' new faces lie on the
  joint surface and coincide.
* :func:`write_step` / :func:`read_step` — one STEP file per part in mm (``STEPControl_Writer``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Tool
from OCP.BRepAlgoAPI import BRepAlgoAPI_Common, BRepAlgoAPI_Fuse, BRepAlgoAPI_Splitter
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeVertex, BRepBuilderAPI_Sewing
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepExtrema import BRepExtrema_DistShapeShape
from OCP.BRepGProp import BRepGProp
from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
from OCP.Geom import Geom_BSplineSurface, Geom_Plane
from OCP.gp import gp_Ax3, gp_Dir, gp_Pnt
from OCP.GProp import GProp_GProps
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader, STEPControl_Writer
from OCP.TColgp import TColgp_Array2OfPnt
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal
from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Shape
from scipy.interpolate import make_lsq_spline

from ..motion.shapes import GPROP_EPS
from ..occ import boolean, is_occ_error
from .profiles import BicubicPatch, PlanarProfile

# --- small OCC helpers ------------------------------------------------------------------------------


def box(corner, size) -> TopoDS_Shape:
    return BRepPrimAPI_MakeBox(gp_Pnt(*map(float, corner)), *map(float, size)).Shape()


def volume(shape) -> float:
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props, GPROP_EPS)
    return props.Mass()


def area(shape) -> float:
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, props, GPROP_EPS)
    return props.Mass()


def centroid(shape) -> np.ndarray:
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props, GPROP_EPS)
    c = props.CentreOfMass()
    return np.array([c.X(), c.Y(), c.Z()])


def is_valid(shape) -> bool:
    return BRepCheck_Analyzer(shape).IsValid()


def sub_shapes(shape, kind) -> list:
    out, exp = [], TopExp_Explorer(shape, kind)
    cast = {TopAbs_SOLID: TopoDS.Solid_s, TopAbs_FACE: TopoDS.Face_s, TopAbs_SHELL: TopoDS.Shell_s}[kind]
    while exp.More():
        out.append(cast(exp.Current()))
        exp.Next()
    return out


def bbox_corners(shape) -> np.ndarray:
    b = Bnd_Box()
    BRepBndLib.Add_s(shape, b)
    x0, y0, z0, x1, y1, z1 = b.Get()
    return np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])


def distance(a, b) -> float:
    """OCC's minimum distance; an error (not an OCC exception, which the callers would not
    catch) when OCC finds none (seen on an empty joint-face compound)."""
    d = BRepExtrema_DistShapeShape(a, b)
    d.Perform()
    if not d.IsDone() or d.NbSolution() == 0:
        raise RuntimeError("OCC found no distance between the shapes")
    return d.Value()


def point_distance(p, target, tol: float) -> float:
    """OCC's distance from the point ``p`` to ``target``; where that is not below ``tol``, the
    smaller of it and the projections onto the target's B-spline faces whose box holds ``p`` (the
    foot inside the face). OCC's point–surface extrema can miss the foot on a steep B-spline: on
    a deep hook (height 2.2 over 2.3 mm) it gave 0.168 mm for a point of a split's joint face that
    lies on the tool's surface to 1e-14, and that joint failed the check (no face on the tool)."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.GeomAbs import GeomAbs_BSplineSurface
    from OCP.gp import gp_Pnt2d
    from OCP.ShapeAnalysis import ShapeAnalysis_Surface
    from OCP.TopAbs import TopAbs_OUT

    d = distance(BRepBuilderAPI_MakeVertex(p).Vertex(), target)
    if d < tol:
        return d
    for f in sub_shapes(target, TopAbs_FACE):
        if BRepAdaptor_Surface(f).GetType() != GeomAbs_BSplineSurface:
            continue
        box = Bnd_Box()
        BRepBndLib.Add_s(f, box)
        box.Enlarge(tol)
        if box.IsOut(p):
            continue
        sas = ShapeAnalysis_Surface(BRep_Tool.Surface_s(f))
        u, v = sas.ValueOfUV(p, 0.1 * tol).Coord()
        if sas.Gap() < d and BRepClass_FaceClassifier(f, gp_Pnt2d(u, v), tol).State() != TopAbs_OUT:
            d = sas.Gap()
    return d


def common_volume(a, b) -> float:
    # OCC's two-argument constructors already build: a Build() after one ran the Boolean twice
    shape = boolean(BRepAlgoAPI_Common(), [a], [b])
    return volume(shape) if shape is not None else math.nan


def prism_common_volume(a, b, axis, rel_tol: float = 1e-9) -> float | None:
    """:func:`common_volume` of two right prisms along ``axis`` between the same two planes: the
    common area of their low caps × the thickness, a 2D Boolean (curve–curve intersections).
    None when either solid is not such a prism (every face a cap ⊥ ``axis`` or a side ∥ it, one
    low cap, volume = cap area × thickness to ``rel_tol``): then the 3D Boolean is needed.

    Why: the 3D common intersects the pieces' side faces, and two joint surfaces (B-spline
    extrusions) that meet tangentially along a line took OCC's surface–surface intersection
    13.6 s on the 30° bonded tower (all but 0.05 s of its solids stage); in 2D, 0.01 s."""
    from ..motion.structure import all_face_normals, sides_and_caps

    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    caps = []
    for s in (a, b):
        low_caps, low, thickness = prism_cap(s, axis)
        if len(low_caps) != 1 or thickness <= 0 or not sides_and_caps(all_face_normals([("", s)]), axis):
            return None
        vol = volume(s)
        if abs(vol - area(low_caps[0]) * thickness) > rel_tol * vol:
            return None
        caps.append((low_caps[0], low, thickness))
    (ca, la, ta), (cb, lb, tb) = caps
    if max(abs(la - lb), abs(ta - tb)) > rel_tol * max(ta, tb):
        return None
    shape = boolean(BRepAlgoAPI_Common(), [ca], [cb])
    return area(shape) * ta if shape is not None else math.nan


def _bspline_surface(poles: np.ndarray, uknots, umults, vknots, vmults, udeg: int, vdeg: int) -> Geom_BSplineSurface:
    nu, nv = poles.shape[:2]
    P = TColgp_Array2OfPnt(1, nu, 1, nv)
    for i in range(nu):
        for j in range(nv):
            P.SetValue(i + 1, j + 1, gp_Pnt(*map(float, poles[i, j])))

    def reals(v):
        a = TColStd_Array1OfReal(1, len(v))
        for k, x in enumerate(v):
            a.SetValue(k + 1, float(x))
        return a

    def ints(v):
        a = TColStd_Array1OfInteger(1, len(v))
        for k, x in enumerate(v):
            a.SetValue(k + 1, int(x))
        return a

    return Geom_BSplineSurface(P, reals(uknots), reals(vknots), ints(umults), ints(vmults), udeg, vdeg)


def _knots_mults(t) -> tuple[np.ndarray, np.ndarray]:
    k, m = np.unique(np.asarray(t, float), return_counts=True)
    return k, m


# --- joint tools -------------------------------------------------------------------------------------


def extended_profile_spline(profile: PlanarProfile, ext, end_slopes=None):
    """y(x) on [−ext, a + ext] as a cubic B-spline: the profile, continued by straight lines (exact);
    by its end tangents, or at ``end_slopes`` (y' beyond x = 0 and x = a) with a kink there.
    ``ext``: one length for both ends, or (before x = 0, beyond x = a)."""
    a, sp = profile.a, profile.spline
    ext0, ext1 = (float(ext), float(ext)) if np.ndim(ext) == 0 else map(float, ext)
    tangents = float(profile.slope(0.0)), float(profile.slope(a))
    s0, s1 = tangents if end_slopes is None else map(float, end_slopes)
    inner = np.unique(sp.t)  # 0, interior breakpoints, a
    # y'' jumps at a clamped end: a double knot (C¹); y' jumps where the line is not the tangent: triple (C⁰)
    extra = [2 if not math.isclose(s, tan, rel_tol=0.0, abs_tol=1e-12) else int(profile.ends == "clamped")
             for s, tan in zip((s0, s1), tangents)]
    inner = np.concatenate([[inner[0]] * extra[0], inner, [inner[-1]] * extra[1]])
    t = np.concatenate([[-ext0] * 4, inner, [a + ext1] * 4])
    y0, y1 = float(profile.height(0.0)), float(profile.height(a))

    def y(x):
        x = np.asarray(x, float)
        return np.where(x < 0, y0 + s0 * x, np.where(x > a, y1 + s1 * (x - a), profile.height(np.clip(x, 0, a))))

    # dense samples per knot interval determine the fit; the function lies in the spline space (C² joins)
    br = np.unique(t)
    xs = np.concatenate([np.linspace(x0, x1, 8, endpoint=False) for x0, x1 in zip(br[:-1], br[1:])] + [[br[-1]]])
    ext_sp = make_lsq_spline(xs, y(xs), t, k=3)
    err = float(np.max(np.abs(ext_sp(xs) - y(xs))))
    if err > 1e-10 * max(1.0, a):
        raise RuntimeError(f"extended profile does not reproduce the profile (error {err:.3g})")
    return ext_sp


def _profile_poles(profile: PlanarProfile, ext, end_slopes):
    """(knots t, x-poles at the Greville abscissae, y-poles) of the extended profile."""
    sp = extended_profile_spline(profile, ext, end_slopes)
    t, c = sp.t, sp.c
    return t, np.array([(t[i + 1] + t[i + 2] + t[i + 3]) / 3.0 for i in range(len(c))]), c


def planar_joint_curve(profile: PlanarProfile, z: float, ext, end_slopes=None):
    """The extended profile as one exact B-spline edge in the plane at frame coordinate ``z``
    (the section of :func:`planar_joint_face` there)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.Geom import Geom_BSplineCurve
    from OCP.TColgp import TColgp_Array1OfPnt

    t, greville, c = _profile_poles(profile, ext, end_slopes)
    pts = profile.frame.to_world(greville, c, float(z))
    poles = TColgp_Array1OfPnt(1, len(pts))
    for i, q in enumerate(pts):
        poles.SetValue(i + 1, gp_Pnt(*map(float, q)))
    uk, um = _knots_mults(t)
    knots, mults = TColStd_Array1OfReal(1, len(uk)), TColStd_Array1OfInteger(1, len(um))
    for i, (k, m) in enumerate(zip(uk, um)):
        knots.SetValue(i + 1, float(k))
        mults.SetValue(i + 1, int(m))
    return BRepBuilderAPI_MakeEdge(Geom_BSplineCurve(poles, knots, mults, 3)).Edge()


def planar_joint_face(profile: PlanarProfile, z_range, ext, end_slopes=None):
    """The swept profile as one exact B-spline face over x ∈ [−ext, a + ext], z ∈ z_range (frame
    coords); ``ext`` and ``end_slopes``: see :func:`extended_profile_spline`."""
    t, greville, c = _profile_poles(profile, ext, end_slopes)
    z0, z1 = map(float, z_range)
    fr = profile.frame
    poles = np.stack([fr.to_world(greville, c, z0), fr.to_world(greville, c, z1)], axis=1)
    uk, um = _knots_mults(t)
    surf = _bspline_surface(poles, uk, um, [z0, z1], [2, 2], 3, 1)
    face = BRepBuilderAPI_MakeFace(surf, 1e-7).Face()
    return face, surf


def frame_range(shape, origin, axis, pad: float) -> tuple[float, float]:
    d = (bbox_corners(shape) - np.asarray(origin, float)) @ np.asarray(axis, float)
    return float(d.min() - pad), float(d.max() + pad)


def planar_joint_tool(profile: PlanarProfile, union, pad_fraction: float = 0.05, with_ends: bool = False):
    """Tool face for :func:`split_union` spanning the union's extent through the thickness (plus a
    pad); ``with_ends``: also its :func:`extension_ends`."""
    diag = float(np.linalg.norm(np.ptp(bbox_corners(union), axis=0)))
    pad = pad_fraction * diag
    z_range = frame_range(union, profile.frame.origin, profile.frame.ez, pad)
    ends = extension_ends(profile, union, pad, 0.5 * sum(z_range))
    face, surf = planar_joint_face(profile, z_range, [e for _, e in ends], [s for s, _ in ends])
    return (face, surf, ends) if with_ends else (face, surf)


def prism_cap(union, axis):
    """(the union's planar faces at its low end along ``axis``, that end's offset along it, the
    union's extent along it): the cap a prism's section can be split in and swept from."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Plane

    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    levels = []  # (offset along the axis, face) of the faces normal to it (the bounding box is padded)
    for f in sub_shapes(union, TopAbs_FACE):
        surf = BRepAdaptor_Surface(f)
        if surf.GetType() != GeomAbs_Plane:
            continue
        pl = surf.Plane()
        d, o = pl.Axis().Direction(), pl.Location()
        if abs(abs(d.X() * axis[0] + d.Y() * axis[1] + d.Z() * axis[2]) - 1.0) <= 1e-9:
            levels.append((o.X() * axis[0] + o.Y() * axis[1] + o.Z() * axis[2], f))
    if not levels:
        return [], 0.0, 0.0
    lo, hi = min(v for v, _ in levels), max(v for v, _ in levels)
    tol = 1e-9 * max(1.0, hi - lo)
    return [f for v, f in levels if v - lo <= tol], lo, hi - lo


def split_prism_union(shape_a, shape_b, profile: PlanarProfile, union=None, pad_fraction: float = 0.05) -> SplitResult:
    """:func:`split_union` for two prisms along the profile's plane normal (a planar assembly):
    the union's cap face is split by the extended profile curve (a 2D split: curve–curve
    intersections) and the pieces are swept through the thickness as one compound, so the two
    new parts share their joint face.

    A 3D split by the swept tool face intersects it with the caps numerically: on the 14-brick
    bonded tower the first split of two plain boxes left edges 2.3e-3 mm out of tolerance, and
    those grew with every later split until volumes missed the 1e-6 check (1.3e-6). Swept
    pieces keep the profile's exact curve and OCC's 1e-7 tolerances. ``None`` when the union
    has no single cap face (its faces not merged), for the caller's 3D split."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Vec
    from OCP.ShapeCustom import ShapeCustom

    union = fuse(shape_a, shape_b) if union is None else union
    axis = profile.frame.ez
    caps, low, thickness = prism_cap(union, axis)
    if len(caps) != 1:
        return None
    tool, _, ends = planar_joint_tool(profile, union, pad_fraction, with_ends=True)
    edge = planar_joint_curve(profile, low - float(profile.frame.origin @ axis), [e for _, e in ends],
                              [s for s, _ in ends])
    faces = boolean(BRepAlgoAPI_Splitter(), [caps[0]], [edge])
    if faces is None:
        raise RuntimeError("splitter failed on the section")
    # a curve along the section's boundary (a tangent extension on an edge) leaves slivers as
    # wide as OCC's tolerance (2.4e-7 mm² on the 30° bonded tower); dropped, they change the
    # volumes by less than 1e-8
    pieces = sub_shapes(faces, TopAbs_FACE)
    kept = [f for f in pieces if area(f) > 1e-8 * area(caps[0])]
    if len(kept) < len(pieces):
        faces = _as_one(kept)
    swept = BRepPrimAPI_MakePrism(faces, gp_Vec(*map(float, thickness * axis))).Shape()
    # the swept curves' faces as B-spline surfaces (degree 3 × 1, exact): OCC's volume integration
    # does not converge on a linear extrusion of a B-spline with kinks (±1 % on a plain n-type
    # joint, whatever the tolerance), and does on the B-spline surface (to 1e-15)
    swept = ShapeCustom.ConvertToBSpline_s(swept, True, False, False, False)
    side_a, side_b, notes = [], [], []
    for sol in sub_shapes(swept, TopAbs_SOLID):
        (side_a if _side_of(sol, shape_a, shape_b) == "a" else side_b).append(sol)
    if len(side_a) != 1 or len(side_b) != 1:
        notes.append(f"split gave {len(side_a)} piece(s) for A and {len(side_b)} for B (expected 1 each)")
    return SplitResult(_as_one(side_a), _as_one(side_b), union, tool, len(side_a), len(side_b), notes)


def extension_ends(profile: PlanarProfile, union, ext: float, z: float) -> list[tuple[float, float]]:
    """(y', length in x) of the tool's straight lines beyond the contact's two ends: each end's
    tangent for ``ext``, unless that line runs into the union; then a line turned away from the
    chord (15°, 30° or 45°, either side) that does not; and when every such line runs in, the
    first that leaves the end outside the union, cut short at half the way to where it enters.

    Where one part goes on beyond the contact's end (a block half over the one below, as in a
    running bond) the tangent can run into it: a clamped end's tangent is the chord, and the
    part's face there is often an earlier joint's, whose spline overshoots the chord a little.
    The split then cuts a sliver off that part. On a 14-block bonded tower half of the first
    splits failed so, each then realised again and built locally (~2.6 s a joint). A tangent
    along a planar face is kept: OCC splits along coincident planes exactly, and the kinked line
    cost the leaning tower's splits their 1e-6 volume check.

    A line runs in when a stretch of it between two of its crossings with the union's faces
    (OCC's line–face intersector) lies inside; a line along a face (ON) stays out. Sampling the
    line at halving steps (as before) missed the tenon an earlier z-type joint hangs across it at
    a T-junction of the 30° bonded tower. There every line from the junction enters one of two
    earlier joints' tenons within the pad (2.6 mm): the tool must end in the gap between them,
    beyond which the split has nothing left to separate."""
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.gp import gp_Lin
    from OCP.IntCurvesFace import IntCurvesFace_ShapeIntersector
    from OCP.TopAbs import TopAbs_IN

    tol = 1e-7 * max(1.0, profile.a)
    shortest = 1e-3 * profile.a  # a shorter extension ends too close to the union for the split
    cls = BRepClass3d_SolidClassifier(union)
    hits = IntCurvesFace_ShapeIntersector()
    hits.Load(union, tol)
    fr, chord = profile.frame, math.atan(profile.chord_slope)

    def outside_for(x_end, s, sign) -> float:
        """How far (in x) the line from the end stays outside the union, up to ``ext``."""
        p0 = fr.to_world(x_end, float(profile.height(x_end)), z)
        d = fr.to_world(x_end + sign, float(profile.height(x_end)) + s * sign, z) - p0
        length = float(np.linalg.norm(d))
        start, end = 1e-6 * max(1.0, profile.a), ext * length  # the end itself lies on the boundary
        hits.Perform(gp_Lin(gp_Pnt(*map(float, p0)), gp_Dir(*map(float, d / length))), start, end)
        ws = sorted(hits.WParameter(i) for i in range(1, hits.NbPnt() + 1)) if hits.IsDone() else []
        cuts = [0.0] + [w for w in ws if start < w < end] + [end]
        for w0, w1 in zip(cuts[:-1], cuts[1:]):  # between crossings the line is in or out throughout
            cls.Perform(gp_Pnt(*map(float, p0 + (0.5 * (w0 + w1) / length) * d)), tol)
            if cls.State() == TopAbs_IN:
                return w0 / length
        return ext

    out = []
    for x_end, sign in ((0.0, -1.0), (profile.a, 1.0)):
        tangent = float(profile.slope(x_end))
        lines = [tangent] + [math.tan(chord + d) for k in (15, 30, 45) for d in (math.radians(k), -math.radians(k))
                             if abs(chord + d) < math.radians(80)]
        reach = []
        for s in lines:
            reach.append(outside_for(x_end, s, sign))
            if reach[-1] >= ext:
                out.append((s, ext))
                break
        else:
            short = [(s, 0.5 * r) for s, r in zip(lines, reach) if 0.5 * r >= shortest]
            out.append(short[0] if short else (tangent, ext))
    return out


def _prism(points_world, along) -> TopoDS_Shape:
    """The closed polygon ``points_world`` extruded by the vector ``along``: a solid."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakePolygon
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Vec

    mk = BRepBuilderAPI_MakePolygon()
    for p in points_world:
        mk.Add(gp_Pnt(*map(float, p)))
    mk.Close()
    face = BRepBuilderAPI_MakeFace(mk.Wire(), True).Face()
    return BRepPrimAPI_MakePrism(face, gp_Vec(*map(float, along))).Shape()


def _bop(op_cls, a, b) -> TopoDS_Shape:
    shape = boolean(op_cls(), [a], [b])
    if shape is None:
        raise RuntimeError(f"{op_cls.__name__} failed")
    return shape


def local_planar_split(profile: PlanarProfile, shape_a, shape_b, union=None, pad_fraction: float = 0.05) -> SplitResult:
    """The joint built inside the parallelogram over the contact only (x ∈ [0, a], heights within
    the profile's range, through the thickness): there the union is redistributed — below the
    profile to A, above it to B — and outside it nothing changes. The construction for two
    contacts of one pair (Fig. 8: the extended line of one runs through the other; the pipeline
    tries it first there), and the fallback for a contact whose extended split tool crosses other
    material of the two parts. Refused when A reaches above the contact line or B below it inside
    the parallelogram (then "below the profile" is not A's side)."""
    union = fuse(shape_a, shape_b) if union is None else union
    fr, a, b = profile.frame, profile.a, profile.b
    lo, hi = profile.offset_range()
    depth = 1.05 * max(abs(lo), abs(hi)) + 1e-3 * a
    diag = float(np.linalg.norm(np.ptp(bbox_corners(union), axis=0)))
    z0, z1 = frame_range(union, fr.origin, fr.ez, pad_fraction * diag)
    along = (z1 - z0) * fr.ez

    def box(y_lo, y_hi):
        return _prism([fr.to_world(0.0, y_lo, z0), fr.to_world(a, b + y_lo, z0), fr.to_world(a, b + y_hi, z0),
                       fr.to_world(0.0, y_hi, z0)], along)

    tool, _ = planar_joint_face(profile, (z0, z1), pad_fraction * diag)
    probe = fr.to_world(1e-3 * a, b / a * 1e-3 * a - 0.5 * depth, 0.5 * (z0 + z1))
    return _redistribute(shape_a, shape_b, union, box(-depth, depth), box(-depth, 0.0), tool, probe, "line")


def local_patch_split(patch: BicubicPatch, shape_a, shape_b, union=None) -> SplitResult:
    """The 3D analogue of :func:`local_planar_split`: the patch built inside the parallelepiped
    over its rectangle (swept along the patch's height direction through its height range), the
    rest of A and B unchanged. The fallback for a contact whose plane, extended to split the
    union, runs through other material of the two parts (the wedges of the sphere, Fig. 16c)."""
    union = fuse(shape_a, shape_b) if union is None else union
    depth = 1.05 * float(np.max(np.abs(patch.poles))) + 1e-3 * min(patch.l1, patch.l2)
    d = patch.u
    o = patch.origin
    rect = [o, o + patch.l1 * patch.e1, o + patch.l1 * patch.e1 + patch.l2 * patch.e2, o + patch.l2 * patch.e2]
    whole = _prism([p - depth * d for p in rect], 2 * depth * d)
    low = _prism([p - depth * d for p in rect], depth * d)
    probe = o + 0.5 * (patch.l1 * patch.e1 + patch.l2 * patch.e2) - 0.99 * depth * d
    return _redistribute(shape_a, shape_b, union, whole, low, patch_face(patch)[0], probe, "plane")


def _redistribute(shape_a, shape_b, union, whole, low, tool, probe, what: str) -> SplitResult:
    """Inside ``whole`` (``low``: its part below the contact), the union goes to A below ``tool`` and
    to B above it; outside ``whole`` nothing changes. Refused when A reaches above the contact or
    B below it inside ``whole`` (then "below the joint" is not A's side)."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut

    va, vb = volume(shape_a), volume(shape_b)
    a_in, a_low = volume(_bop(BRepAlgoAPI_Common, shape_a, whole)), volume(_bop(BRepAlgoAPI_Common, shape_a, low))
    b_low = volume(_bop(BRepAlgoAPI_Common, shape_b, low))
    if a_in - a_low > 1e-9 * va or b_low > 1e-9 * vb:
        raise RuntimeError(f"the parts do not lie on either side of the contact {what} around it: no local joint")
    pieces = boolean(BRepAlgoAPI_Splitter(), [whole], [tool], 0.0)
    parts = sub_shapes(pieces, TopAbs_SOLID) if pieces is not None else []
    if len(parts) != 2:
        raise RuntimeError(f"the joint surface cut the region around its contact into {len(parts)} pieces")
    below, above = parts if _inside(parts[0], probe) else parts[::-1]

    def unified(shape):
        uni = ShapeUpgrade_UnifySameDomain(shape, True, True, True)
        uni.Build()
        return uni.Shape()

    new_a = unified(fuse(_bop(BRepAlgoAPI_Cut, shape_a, whole), _bop(BRepAlgoAPI_Common, union, below)))
    new_b = unified(fuse(_bop(BRepAlgoAPI_Cut, shape_b, whole), _bop(BRepAlgoAPI_Common, union, above)))
    na, nb = len(sub_shapes(new_a, TopAbs_SOLID)), len(sub_shapes(new_b, TopAbs_SOLID))
    notes = [] if na == nb == 1 else [f"local joint gave {na} piece(s) for A and {nb} for B (expected 1 each)"]
    return SplitResult(new_a, new_b, union, tool, na, nb, notes)


def patch_tenon(patch: BicubicPatch, shape_a, shape_b, union=None) -> SplitResult:
    """The tilted mortise-and-tenon variant of a 3D patch joint (MOCCA Fig. 16d in 3D): over the
    patch's rectangle, a block swept along u — the n-type's height h (h > 0: a tenon of A in B;
    h < 0: a mortise in A that B fills); the z-type's rectangle halved across its ``axis``, h1 on
    the first half and −h2 on the second. Walls along u, so B comes out along u only. Built by
    Booleans (the block moves from one part to the other); refused when a block leaves the part
    it enters."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut

    H = patch.heights
    o, e1, e2, l1, l2, d = patch.origin, patch.e1, patch.e2, patch.l1, patch.l2, patch.u
    if np.allclose(H[1:3, 1:3], H[1, 1]):  # n-type
        blocks = [((0.0, 1.0), (0.0, 1.0), float(H[1, 1]))]
    elif np.allclose(H[1, 1:3], H[1, 1]) and np.allclose(H[2, 1:3], H[2, 1]):  # z-type along s
        blocks = [((0.0, 0.5), (0.0, 1.0), float(H[1, 1])), ((0.5, 1.0), (0.0, 1.0), float(H[2, 1]))]
    elif np.allclose(H[1:3, 1], H[1, 1]) and np.allclose(H[1:3, 2], H[1, 2]):  # z-type along t
        blocks = [((0.0, 1.0), (0.0, 0.5), float(H[1, 1])), ((0.0, 1.0), (0.5, 1.0), float(H[1, 2]))]
    else:
        raise ValueError("not an n- or z-type patch: no mortise-and-tenon variant")
    new_a, new_b, tools = shape_a, shape_b, []
    for (s0, s1), (t0, t1), h in blocks:
        if abs(h) <= 1e-9 * max(l1, l2):
            continue
        rect = [o + s * l1 * e1 + t * l2 * e2 for s, t in ((s0, t0), (s1, t0), (s1, t1), (s0, t1))]
        block = _prism(rect, h * d)
        into = shape_b if h > 0 else shape_a
        if abs(volume(_bop(BRepAlgoAPI_Common, into, block)) - volume(block)) > 1e-9 * volume(block):
            raise RuntimeError(f"the {'tenon' if h > 0 else 'mortise'} block leaves the part it enters")
        if h > 0:
            new_a, new_b = fuse(new_a, block), _bop(BRepAlgoAPI_Cut, new_b, block)
        else:
            new_a, new_b = _bop(BRepAlgoAPI_Cut, new_a, block), fuse(new_b, block)
        tools.append(sub_shapes(block, TopAbs_SHELL)[0])
    if not tools:
        raise ValueError("a flat patch: no mortise-and-tenon variant")
    na, nb = len(sub_shapes(new_a, TopAbs_SOLID)), len(sub_shapes(new_b, TopAbs_SOLID))
    notes = [] if na == nb == 1 else [f"mortise-and-tenon gave {na} piece(s) for A and {nb} for B (expected 1 each)"]
    union = fuse(shape_a, shape_b) if union is None else union
    return SplitResult(_one_solid(new_a), _one_solid(new_b), union, _as_one(tools), na, nb, notes)


def _one_solid(shape):
    solids = sub_shapes(shape, TopAbs_SOLID)
    return solids[0] if len(solids) == 1 else shape


def mortise_tenon_tool(profile: PlanarProfile, union, pad_fraction: float = 0.05):
    """The tilted mortise-and-tenon variant of a planar joint (MOCCA Fig. 16d, Fig. 7): the
    profile's bumps become rectangles whose walls run along u (the frame's ey), so B comes out
    along u only — a motion cone inside the curved joint's. An open polyline along the contact
    line, extruded through the thickness: a shell of planar faces."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakePolygon
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Vec

    from .profiles import tenon_segments

    fr, a, b = profile.frame, profile.a, profile.b
    diag = float(np.linalg.norm(np.ptp(bbox_corners(union), axis=0)))
    pad = pad_fraction * diag
    z0, z1 = frame_range(union, fr.origin, fr.ez, pad)

    def line(x):
        return b / a * x

    local = [(-pad, line(-pad))]
    for x0, x1, h in tenon_segments(profile.kind, profile.params, a):
        local += [(x0, line(x0)), (x0, line(x0) + h), (x1, line(x1) + h), (x1, line(x1))]
    local.append((a + pad, line(a + pad)))
    mk = BRepBuilderAPI_MakePolygon()
    last = None
    for x, y in local:
        if last is not None and math.hypot(x - last[0], y - last[1]) < 1e-9 * diag:
            continue
        mk.Add(gp_Pnt(*map(float, fr.to_world(x, y, z0))))
        last = (x, y)
    prism = BRepPrimAPI_MakePrism(mk.Wire(), gp_Vec(*map(float, (z1 - z0) * fr.ez)))
    return prism.Shape()


def patch_face(patch: BicubicPatch):
    """The Bézier patch as an exact degree-3 × 3 B-spline face over [0, 1]²."""
    surf = _bspline_surface(patch.pole_points(), [0.0, 1.0], [4, 4], [0.0, 1.0], [4, 4], 3, 3)
    return BRepBuilderAPI_MakeFace(surf, 1e-7).Face(), surf


def patch_joint_shell(patch: BicubicPatch, outer_polygon, tol: float = 1e-7):
    """Patch face + the planar rest of the contact plane, bounded by ``outer_polygon`` (a polygon in
    the plane, larger than the parts' contact so that the shell cuts the side faces), sewn into a
    shell (``BRepBuilderAPI_Sewing`` merges the patch's straight boundary edges with the hole's).
    The patch's boundary heights must be zero (true for the n-type heights)."""
    if np.max(np.abs(patch.poles[[0, -1], :])) > 1e-12 or np.max(np.abs(patch.poles[:, [0, -1]])) > 1e-12:
        raise ValueError("patch boundary is not in the contact plane")
    pf, surf = patch_face(patch)
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakePolygon

    def poly(pts):
        mk = BRepBuilderAPI_MakePolygon()
        for p in pts:
            mk.Add(gp_Pnt(*map(float, p)))
        mk.Close()
        return mk.Wire()

    u = patch.plane_normal
    o = patch.origin
    plane = Geom_Plane(gp_Ax3(gp_Pnt(*o), gp_Dir(*u), gp_Dir(*patch.e1)))
    outer = poly(outer_polygon)
    rect = [o, o + patch.l1 * patch.e1, o + patch.l1 * patch.e1 + patch.l2 * patch.e2, o + patch.l2 * patch.e2]
    mk = BRepBuilderAPI_MakeFace(plane.Pln(), outer)
    hole = poly(rect[::-1])
    mk.Add(hole)
    flat = mk.Face()
    from OCP.ShapeFix import ShapeFix_Face

    fix = ShapeFix_Face(flat)
    fix.FixOrientation()
    fix.Perform()
    flat = fix.Face()
    sew = BRepBuilderAPI_Sewing(tol)
    sew.Add(pf)
    sew.Add(flat)
    sew.Perform()
    return sew.SewedShape(), surf


# --- splitting -----------------------------------------------------------------------------------------


@dataclass
class SplitResult:
    part_a: TopoDS_Shape  # the new part on the −u side (was shape_a)
    part_b: TopoDS_Shape
    union: TopoDS_Shape
    tool: TopoDS_Shape
    pieces_a: int
    pieces_b: int
    notes: list[str] = field(default_factory=list)


def fuse(a, b, merge: bool = True) -> TopoDS_Shape:
    """The union of two touching solids, faces of one surface merged (``merge``).

    First with OCC's gluing option (the parts touch), else plainly. OCC's fuse sometimes returns
    an empty shape for solids that share sub-shapes with other solids split before (a sphere's
    pieces share its edges; seen on the 6-part sphere): then the union is built again from
    copies, and a union whose volume is not the sum is an error. Faces are merged only when
    that keeps the volume."""
    from OCP.BOPAlgo import BOPAlgo_GlueShift
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy

    want = volume(a) + volume(b)
    for attempt in range(3):
        x, y = (a, b) if attempt < 2 else (BRepBuilderAPI_Copy(a).Shape(), BRepBuilderAPI_Copy(b).Shape())
        op = BRepAlgoAPI_Fuse()
        if attempt == 0:
            # touching solids, whose faces coincide or meet but do not cross: OCC's gluing mode
            # skips the face–face intersections (one fuse of two 30° tower bricks took 18.5 s
            # without it, 0.03 s with it, the same 15 faces and volume); an overlap the glue
            # cannot handle shows in the volume, and the plain fuse is run
            op.SetGlue(BOPAlgo_GlueShift)
        fused = boolean(op, [x], [y])
        if fused is None or abs(volume(fused) - want) > 1e-6 * want:
            continue
        if not merge:
            return fused
        uni = ShapeUpgrade_UnifySameDomain(fused, True, True, True)
        try:
            uni.Build()
        except Exception as exc:  # StdFail_NotDone on a 2D bonded tower's local joint: keep the faces
            if not is_occ_error(exc):
                raise
            return fused
        # merging B-spline faces moves the volume a little (1.3e-6 relative on the 30° tower; the
        # realiser's sections and distances want the merged faces), an error of the merge more
        return uni.Shape() if abs(volume(uni.Shape()) - want) <= 1e-5 * want else fused
    raise RuntimeError("fuse failed: OCC's union of the two parts is not a solid of their total volume")


def _as_one(solids):
    if len(solids) == 1:
        return solids[0]
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    comp, bld = TopoDS_Compound(), BRep_Builder()
    bld.MakeCompound(comp)
    for s in solids:
        bld.Add(comp, s)
    return comp


def _inside(shape, point, tol: float = 1e-7) -> bool:
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.TopAbs import TopAbs_IN

    return BRepClass3d_SolidClassifier(shape, gp_Pnt(*map(float, point)), tol).State() == TopAbs_IN


def _side_of(piece, shape_a, shape_b) -> str:
    """Which original a piece of the split union belongs to: the one holding the piece's centroid
    when that is inside the piece and one original only (a point test instead of a Boolean common,
    ~100× cheaper); otherwise the one it overlaps most (the piece lies in A ∪ B, A and B disjoint)."""
    c = centroid(piece)
    if _inside(piece, c):
        in_a, in_b = _inside(shape_a, c), _inside(shape_b, c)
        if in_a != in_b:
            return "a" if in_a else "b"
    return "a" if common_volume(piece, shape_a) >= 0.5 * volume(piece) else "b"


def _rejoined(pieces: list, others: list) -> list:
    """One side's pieces fused again when they are one solid together: the tool, extended flat
    beyond the contact, also cuts that side's material elsewhere (the bumps an earlier joint left
    on a slab that several legs stand on, cut off by the next leg's contact plane; the Horse), and
    those cuts do not belong to this joint. Pieces that do not touch stay apart (and fail the
    split's one-piece-per-side check). The faces the cut split are merged again, except across the
    edges of the faces this side shares with the ``others`` (the joint's: merged, its flat ring
    would join the part's other faces in the contact plane), which stay shared."""
    if len(pieces) <= 1:
        return pieces
    whole = pieces[0]
    try:
        for piece in pieces[1:]:
            whole = fuse(whole, piece, merge=False)
    except Exception as exc:  # fuse's own error, or OCC's
        if isinstance(exc, RuntimeError) or is_occ_error(exc):
            return pieces
        raise
    solids = sub_shapes(whole, TopAbs_SOLID)
    if len(solids) != 1:
        return pieces
    return [_unified_keeping(solids[0], [f for o in others for f in sub_shapes(o, TopAbs_FACE)])]


def _unified_keeping(solid, neighbour_faces: list):
    """``solid`` with its same-domain faces merged, but not across an edge of a face it shares
    with ``neighbour_faces`` (``IsSame``); unchanged if the merge would move its volume."""
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopTools import TopTools_MapOfShape

    keep = TopTools_MapOfShape()
    for f in sub_shapes(solid, TopAbs_FACE):
        if any(f.IsSame(g) for g in neighbour_faces):
            exp = TopExp_Explorer(f, TopAbs_EDGE)
            while exp.More():
                keep.Add(exp.Current())
                exp.Next()
    uni = ShapeUpgrade_UnifySameDomain(solid, True, True, True)
    uni.KeepShapes(keep)
    try:
        uni.Build()
    except Exception as exc:
        if not is_occ_error(exc):
            raise
        return solid
    out = sub_shapes(uni.Shape(), TopAbs_SOLID)
    if len(out) != 1 or abs(volume(out[0]) - volume(solid)) > 1e-9 * volume(solid):
        return solid
    return out[0]


def split_union(shape_a, shape_b, tool, fuzzy: float = 0.0, union=None) -> SplitResult:
    """Split A ∪ B by ``tool``; each resulting solid goes to the original it overlaps most.
    ``union``: :func:`fuse` (A, B), when the caller has it."""
    union = fuse(shape_a, shape_b) if union is None else union
    pieces = boolean(BRepAlgoAPI_Splitter(), [union], [tool], fuzzy)
    if pieces is None:
        raise RuntimeError("splitter failed")
    side_a, side_b, notes = [], [], []
    for s in sub_shapes(pieces, TopAbs_SOLID):
        side = _side_of(s, shape_a, shape_b)
        (side_a if side == "a" else side_b).append(s)
    side_a = _rejoined(side_a, side_b)
    side_b = _rejoined(side_b, side_a)
    if len(side_a) != 1 or len(side_b) != 1:
        notes.append(f"split gave {len(side_a)} piece(s) for A and {len(side_b)} for B (expected 1 each)")
    return SplitResult(_as_one(side_a), _as_one(side_b), union, tool, len(side_a), len(side_b), notes)


# --- checks --------------------------------------------------------------------------------------------


def joint_faces(shape, surface_shape, tol: float, touching=None) -> list:
    """Faces of ``shape`` whose interior sample points (:func:`_face_samples`) all lie on ``surface_shape``
    (and, with ``touching``, on that other part too: a tool continued along the contact line also
    contains boundary faces of the union that only one part has).

    A face that ``touching`` has as well (``IsSame``: the splitter gives both pieces the cut face) is
    on the other part by construction; it is tested on the surface by one sample point. Each
    OCC point–shape distance costs ~2 ms, and these faces are most of a joint's."""
    own = sub_shapes(touching, TopAbs_FACE) if touching is not None else []

    def on(p, target) -> bool:
        return point_distance(p, target, tol) < tol

    out = []
    for f in sub_shapes(shape, TopAbs_FACE):
        if any(f.IsSame(g) for g in own):
            pts = _face_samples([f], 1)
            if pts and on(pts[0], surface_shape):
                out.append(f)
                continue
        pts = _face_samples([f], 3)
        if pts and all(on(p, surface_shape) for p in pts):
            if touching is None or any(on(p, touching) for p in pts):
                out.append(f)
    return out


@dataclass
class SplitCheck:
    valid_a: bool
    valid_b: bool
    closed: bool
    volume_a: float
    volume_b: float
    volume_before: float
    volume_rel_error: float
    overlap_volume: float
    joint_area_a: float
    joint_area_b: float
    joint_gap: float  # max distance of sample points of A's joint faces to B's (and back)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def _closed(shape) -> bool:
    shells = sub_shapes(shape, TopAbs_SHELL)
    return bool(shells) and all(BRep_Tool.IsClosed_s(s) for s in shells)


def _face_samples(faces, n: int = 9) -> list:
    """Up to ``n`` points per face strictly inside it: the surface evaluated at the UV centroids of
    triangles of the face's mesh (``BRepMesh_IncrementalMesh``), so faces with holes are covered too."""
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopLoc import TopLoc_Location

    pts = []
    for f in faces:
        BRepMesh_IncrementalMesh(f, 0.05 * math.sqrt(max(area(f), 1e-300)), False, 0.5, False)
        tri = BRep_Tool.Triangulation_s(f, TopLoc_Location())
        if tri is None or not tri.HasUVNodes():
            continue
        s = BRep_Tool.Surface_s(f)
        k = tri.NbTriangles()
        for i in np.unique(np.linspace(1, k, min(n, k)).round().astype(int)):
            a, b, c = tri.Triangle(int(i)).Get()
            uv = [tri.UVNode(j) for j in (a, b, c)]
            pts.append(s.Value(sum(p.X() for p in uv) / 3.0, sum(p.Y() for p in uv) / 3.0))
    return pts


def check_split(res: SplitResult, shape_a, shape_b, rel_tol: float = 1e-6, overlap_tol: float = 1e-9,
                gap_tol: float | None = None, prism_axis=None) -> SplitCheck:
    """The issue-6 checks on a split (see module docstring). ``prism_axis``: the pieces of a
    planar design are prisms along it, so their overlap is measured in 2D where they are
    (:func:`prism_common_volume`)."""
    va0, vb0 = volume(shape_a), volume(shape_b)
    va, vb = volume(res.part_a), volume(res.part_b)
    before = va0 + vb0
    rel = abs(va + vb - before) / before
    empty = [s for s, part in (("A", res.part_a), ("B", res.part_b)) if not sub_shapes(part, TopAbs_SOLID)]
    if empty:  # the tool did not separate the parts: every piece fell on one side (OCC finds no distance to the other)
        why = f"the joint surface did not separate the parts: no solid for {' or '.join(empty)}"
        return SplitCheck("A" not in empty and is_valid(res.part_a), "B" not in empty and is_valid(res.part_b),
                          False, va, vb, before, rel, 0.0, 0.0, 0.0, math.inf, res.notes + [why])
    ov = None if prism_axis is None else prism_common_volume(res.part_a, res.part_b, prism_axis)
    if ov is None:
        ov = common_volume(res.part_a, res.part_b)
    diag = float(np.linalg.norm(np.ptp(bbox_corners(res.union), axis=0)))
    gap_tol = 1e-6 * diag if gap_tol is None else gap_tol
    fa = joint_faces(res.part_a, res.tool, gap_tol, res.part_b)
    fb = joint_faces(res.part_b, res.tool, gap_tol, res.part_a)
    ca, cb = _as_one(fa) if fa else None, _as_one(fb) if fb else None
    gap = math.inf
    if ca is not None and cb is not None:
        # a face both parts share in the B-rep (IsSame: the splitter gives both pieces the cut
        # face) meets itself exactly; only the others are measured, point by point
        own_a = [f for f in fa if not any(f.IsSame(g) for g in fb)]
        own_b = [f for f in fb if not any(f.IsSame(g) for g in fa)]
        pa, pb = _face_samples(own_a) if own_a else [], _face_samples(own_b) if own_b else []
        gap = max([point_distance(p, cb, gap_tol) for p in pa] + [point_distance(p, ca, gap_tol) for p in pb] + [0.0])
    chk = SplitCheck(is_valid(res.part_a), is_valid(res.part_b), _closed(res.part_a) and _closed(res.part_b),
                     va, vb, before, rel, ov, area(ca) if ca else 0.0, area(cb) if cb else 0.0, gap)
    p = chk.problems
    p += res.notes
    if not (chk.valid_a and chk.valid_b):
        p.append(f"invalid shape (A valid {chk.valid_a}, B valid {chk.valid_b})")
    if not chk.closed:
        p.append("a shell is not closed")
    if rel > rel_tol:
        p.append(f"volume not conserved: relative error {rel:.3g}")
    if not ov < overlap_tol * min(va, vb):
        p.append(f"parts overlap: common volume {ov:.3g}")
    if not fa or not fb:
        p.append("no faces on the joint surface")
    elif abs(chk.joint_area_a - chk.joint_area_b) > rel_tol * max(chk.joint_area_a, chk.joint_area_b) or gap > gap_tol:
        p.append(f"joint faces do not meet (areas {chk.joint_area_a:.9g} vs {chk.joint_area_b:.9g}, gap {gap:.3g})")
    return chk


# --- STEP ----------------------------------------------------------------------------------------------


def _safe_name(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._")
    return s or "part"


def unique_stems(names, reserved=()) -> list[str]:
    """File-system-safe, case-insensitively unique file stems for ``names`` (``_2``, ``_3``… on clashes)."""
    used, out = {r.lower() for r in reserved}, []
    for name in names:
        base = _safe_name(name)
        stem, k = base, 1
        while stem.lower() in used:
            k += 1
            stem = f"{base}_{k}"
        used.add(stem.lower())
        out.append(stem)
    return out


def write_step(shapes_by_name: dict, folder) -> dict[str, Path]:
    """One STEP file per part, in millimetres (model units are mm), named by the (sanitised) name."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for (name, shape), stem in zip(shapes_by_name.items(), unique_stems(list(shapes_by_name))):
        w = STEPControl_Writer()
        Interface_Static.SetCVal_s("write.step.unit", "MM")
        Interface_Static.SetCVal_s("write.step.product.name", name)
        if w.Transfer(shape, STEPControl_AsIs) != IFSelect_RetDone:
            raise RuntimeError(f"STEP transfer failed for {name}")
        path = folder / f"{stem}.step"
        if w.Write(str(path)) != IFSelect_RetDone:
            raise RuntimeError(f"STEP write failed: {path}")
        out[name] = path
    return out


def read_step(path) -> TopoDS_Shape:
    r = STEPControl_Reader()
    if r.ReadFile(str(path)) != IFSelect_RetDone:
        raise RuntimeError(f"cannot read {path}")
    r.TransferRoots()
    return r.OneShape()
