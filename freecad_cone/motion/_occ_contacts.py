"""Face-pair contact tests on OCP faces (used by :func:`contacts.find_contacts`)."""

from __future__ import annotations

import math

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Common
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
from OCP.BRepLProp import BRepLProp_SLProps
from OCP.BRepTools import BRepTools
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.GeomAbs import GeomAbs_Line, GeomAbs_Plane
from OCP.gp import gp_Pnt, gp_Pnt2d, gp_Trsf, gp_Vec
from OCP.ShapeAnalysis import ShapeAnalysis_Surface
from OCP.TopAbs import TopAbs_EDGE, TopAbs_IN, TopAbs_ON, TopAbs_REVERSED
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS

from ..occ import boolean
from . import shapes as S
from .cones import sample_joint

COARSE = 9
NORMAL_GRID = 17
#: prisms along a known axis (:func:`curved_contact` ``axis``): samples across the thickness; the
#: profile gets the rest of the grid (see there)
PRISM_DEPTH_SAMPLES = 3


def _translate(shape, vec):
    trsf = gp_Trsf()
    trsf.SetTranslation(gp_Vec(*(float(v) for v in vec)))
    return BRepBuilderAPI_Transform(shape, trsf, True).Shape()


def _common(face_a, face_b, fuzzy: float):
    """Boolean common of two coplanar faces (OCP's General Fuse, fuzzy to absorb rounding)."""
    return boolean(BRepAlgoAPI_Common(), [face_a], [face_b], fuzzy, parallel=False)


def _boundary_points(shape, per_curve: int = 16) -> np.ndarray:
    pts = []
    exp = TopExp_Explorer(shape, TopAbs_EDGE)
    while exp.More():
        curve = BRepAdaptor_Curve(TopoDS.Edge_s(exp.Current()))
        t0, t1 = curve.FirstParameter(), curve.LastParameter()
        ts = [t0, t1] if curve.GetType() == GeomAbs_Line else np.linspace(t0, t1, per_curve)
        for t in ts:
            p = curve.Value(float(t))
            pts.append((p.X(), p.Y(), p.Z()))
        exp.Next()
    return np.array(pts, float).reshape(-1, 3)


def planar_contact(fa, fb, tol: float, report_gap: float, min_area: float):
    """Contact of two opposite planar faces: (points, normals, area, centroid, kind), a reason, or None."""
    from .contacts import hull_polygon

    pa, na = fa.plane
    _, cb = S.area_centroid(fb.face)
    gap = float(na @ (cb - pa))
    if abs(gap) > report_gap:
        return None
    moved = _translate(fb.face, -gap * na)
    common = _common(fa.face, moved, max(tol, 1e-9))
    if common is None:
        return "Boolean common of the faces failed"
    area, centroid = S.area_centroid(common)
    if area <= min_area:
        if abs(gap) <= tol and area > 0:
            return f"faces touch along an edge or at a point only (common area {area:.3g})"
        return None
    if abs(gap) > tol:
        what = "apart" if gap > 0 else "interpenetrating"
        return f"parallel faces overlap by area {area:.4g} but are {abs(gap):.3g} {what} (tolerance {tol:.3g})"
    poly = hull_polygon(_boundary_points(common), na)
    if len(poly) < 3:
        return "degenerate common region"
    pb, nb = fb.plane
    dev = float(np.max(np.abs((poly - pb) @ nb)))
    if dev > tol:
        return f"faces are not coplanar: deviation {dev:.3g} over the common region (tolerance {tol:.3g})"
    return poly, np.tile(na, (len(poly), 1)), area, centroid, "planar"


class _FaceSampler:
    """(u, v) sampling of a face: a 2D classifier built once (BRepTopAdaptor_FClass2d, much faster
    than a BRepClass_FaceClassifier per point) and a cached projector (ShapeAnalysis_Surface)."""

    def __init__(self, face):
        self.face = face
        self.adaptor = BRepAdaptor_Surface(face, True)
        self.flip = face.Orientation() == TopAbs_REVERSED
        self.surface = BRep_Tool.Surface_s(face)
        self._fclass = BRepTopAdaptor_FClass2d(face, 1e-9)
        self._analysis = None
        self._box = None
        self._plane = None  # (origin, x, y, z) of a plane: its projection in closed form
        if self.adaptor.GetType() == GeomAbs_Plane:
            ax = self.adaptor.Plane().Position()
            self._plane = tuple(np.array([d.X(), d.Y(), d.Z()]) for d in
                                (ax.Location(), ax.XDirection(), ax.YDirection(), ax.Direction()))

    def inside(self, u, v, tol=1e-9) -> bool:
        return self._fclass.Perform(gp_Pnt2d(u, v)) in (TopAbs_IN, TopAbs_ON)

    def far_from(self, p, tol: float) -> bool:
        """Whether p is farther than ``tol`` from the face's bounding box (OCC's, from the surface's
        poles: it holds the face), so that no point of the face is within ``tol`` of it. Always
        False on a plane: its projection is closed form, cheaper than the box."""
        if self._plane is not None:
            return False
        if self._box is None:
            box = Bnd_Box()
            BRepBndLib.Add_s(self.face, box, False)
            self._box = np.array(box.Get()).reshape(2, 3)
        lo, hi = self._box
        return float(np.linalg.norm(np.maximum(np.maximum(lo - p, p - hi), 0.0))) > tol

    def project(self, p, tol: float):
        """(u, v, distance) of the point of the surface nearest to p."""
        if self._plane is not None:  # P(u, v) = O + u·X + v·Y: ~20× faster than ShapeAnalysis_Surface
            o, x, y, z = self._plane
            d = np.asarray(p, float) - o
            return float(d @ x), float(d @ y), abs(float(d @ z))
        if self._analysis is None:
            self._analysis = ShapeAnalysis_Surface(self.surface)
        pnt = gp_Pnt(*p)
        uv = self._analysis.ValueOfUV(pnt, tol)
        return uv.X(), uv.Y(), self._analysis.Gap()

    def point_normal_jacobian(self, u, v):
        if self._plane is not None:
            o, x, y, z = self._plane
            return o + u * x + v * y, (-z if self.flip else z), 1.0
        props = BRepLProp_SLProps(self.adaptor, u, v, 1, 1e-9)
        if not props.IsNormalDefined():
            return None
        p, n = props.Value(), props.Normal()
        jac = props.D1U().Crossed(props.D1V()).Magnitude()
        nv = np.array([n.X(), n.Y(), n.Z()])
        return np.array([p.X(), p.Y(), p.Z()]), (-nv if self.flip else nv), jac


def same_face(fa, fb, tol: float, n: int = 3) -> bool:
    """Whether B's face is A's face over again, geometrically (the same face of two B-reps that
    do not share it: a piece made in another process). Checked on an n × n grid of A's points:
    each on B's face within ``tol``, with the opposite normal; the callers have already compared
    areas and bounding boxes."""
    s_a, s_b = _FaceSampler(fa), _FaceSampler(fb)
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(fa)
    seen = 0
    for u in np.linspace(umin, umax, n + 2)[1:-1]:
        for v in np.linspace(vmin, vmax, n + 2)[1:-1]:
            if not s_a.inside(u, v):
                continue
            pnj = s_a.point_normal_jacobian(u, v)
            if pnj is None:
                continue
            uu, vv, gap = s_b.project(pnj[0], tol)
            q = s_b.point_normal_jacobian(uu, vv) if gap <= tol and s_b.inside(uu, vv) else None
            if q is None or pnj[1] @ q[1] > -1.0 + 1e-9:
                return False
            seen += 1
    return seen > 0


def normal_samples(face, n: int = NORMAL_GRID, axis=None) -> np.ndarray:
    """Outward unit normals on an n × n grid over the face's whole (u, v) rectangle: a superset of
    the face's own normals up to the sampling, for the opposite-normals prefilter. A face swept
    along ``axis`` (:func:`_swept_along`) has the same normals at every depth: n along its profile
    at mid-depth, the same normals as the grid's."""
    fs = _FaceSampler(face)
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
    along = _swept_along(fs, (umin, umax, vmin, vmax), axis) if axis is not None else None
    us = np.linspace(umin, umax, n) if along != 0 else [0.5 * (umin + umax)]
    vs = np.linspace(vmin, vmax, n) if along != 1 else [0.5 * (vmin + vmax)]
    out = [q[1] for u in us for v in vs if (q := fs.point_normal_jacobian(u, v)) is not None]
    return np.array(out).reshape(-1, 3)


def _swept_along(sampler: _FaceSampler, bounds, axis) -> int | None:
    """Which of the face's parameters runs along ``axis`` (0: u, 1: v) — its derivative parallel
    to the axis and the normal across it, checked at five points — or None."""
    umin, umax, vmin, vmax = bounds
    ax = np.asarray(axis, float) / np.linalg.norm(axis)
    along = None
    for tu, tv in ((0.1, 0.5), (0.5, 0.5), (0.9, 0.5), (0.5, 0.1), (0.5, 0.9)):
        u, v = umin + tu * (umax - umin), vmin + tv * (vmax - vmin)
        props = BRepLProp_SLProps(sampler.adaptor, u, v, 1, 1e-9)
        if not props.IsNormalDefined():
            return None
        n = props.Normal()
        if abs(n.X() * ax[0] + n.Y() * ax[1] + n.Z() * ax[2]) > 1e-9:
            return None
        du, dv = props.D1U(), props.D1V()
        cos_u = abs(du.X() * ax[0] + du.Y() * ax[1] + du.Z() * ax[2]) / max(du.Magnitude(), 1e-300)
        cos_v = abs(dv.X() * ax[0] + dv.Y() * ax[1] + dv.Z() * ax[2]) / max(dv.Magnitude(), 1e-300)
        which = 1 if cos_v > 1 - 1e-9 else 0 if cos_u > 1 - 1e-9 else None
        if which is None or (along is not None and which != along):
            return None
        along = which
    return along


def _prism_grid(sampler: _FaceSampler, bounds, axis, samples: int):
    """(coarse u, coarse v, u, v) sample values for a face swept along ``axis``
    (:func:`_swept_along`), or None. A planar analysis sees every depth of such a face as the same
    profile point, so the square grid's m × m samples (29 × 29 for 200) gave it 29 profile points;
    this gives it ``samples`` / 2 profile points at :data:`PRISM_DEPTH_SAMPLES` depths, with
    fewer evaluations (300 against 841). The coarse pass runs along the profile at mid-depth:
    every contact between prisms of one thickness spans the whole thickness."""
    along = _swept_along(sampler, bounds, axis)
    if along is None:
        return None
    umin, umax, vmin, vmax = bounds
    m = max(12, samples // 2)
    profile = (umin, umax) if along == 1 else (vmin, vmax)
    depth = (vmin, vmax) if along == 1 else (umin, umax)
    coarse_p, coarse_d = np.linspace(*profile, 2 * COARSE), np.array([0.5 * (depth[0] + depth[1])])
    ps, ds = np.linspace(*profile, m), np.linspace(*depth, PRISM_DEPTH_SAMPLES)
    return (coarse_p, coarse_d, ps, ds) if along == 1 else (coarse_d, coarse_p, ds, ps)


def curved_contact(fa, fb, tol: float, cos_tol: float, samples: int, min_area: float, diag: float,
                   shared: bool = False, axis=None):
    """Area contact involving a curved face, by sampling the smaller face and projecting onto the other.

    ``shared``: A's and B's faces are one face of the B-rep (``IsSame``, as the two pieces of a
    split share the cut face), so the contact is exactly that face: it is sampled without the
    projections, which are most of the cost. ``axis``: the parts are prisms of one thickness
    along it (a planar assembly), so a face swept along it is sampled densely along its profile
    and at :data:`PRISM_DEPTH_SAMPLES` depths (:func:`_prism_grid`)."""
    swap = fb.area < fa.area and not shared
    src, dst = (fb, fa) if swap else (fa, fb)
    s_src, s_dst = _FaceSampler(src.face), _FaceSampler(dst.face)
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(src.face)

    def touching(u, v):
        if not s_src.inside(u, v):
            return None
        pnj = s_src.point_normal_jacobian(u, v)
        if pnj is None or shared:
            return pnj
        p, n, jac = pnj
        # a point far from B's box cannot touch B: its projection (ShapeAnalysis_Surface, ~0.1 ms
        # on a B-spline joint face) would only say so
        if s_dst.far_from(p, 2 * tol):
            return None
        uu, vv, gap = s_dst.project(p, tol)
        if gap > tol:
            return None
        if not s_dst.inside(uu, vv):
            return None
        q = s_dst.point_normal_jacobian(uu, vv)
        if q is None or n @ q[1] > -cos_tol:
            return None
        return p, n, jac

    grid = _prism_grid(s_src, (umin, umax, vmin, vmax), axis, samples) if axis is not None else None
    if grid is None:
        m = max(12, int(math.ceil(math.sqrt(4 * samples))))
        grid = (np.linspace(umin, umax, COARSE), np.linspace(vmin, vmax, COARSE),
                np.linspace(umin, umax, m), np.linspace(vmin, vmax, m))
    coarse_u, coarse_v, us, vs = grid
    # a coarse pass first: faces that only meet along an edge (most candidate pairs) are rejected
    # cheaply. A contact patch smaller than a coarse cell of the smaller face would be missed.
    if not shared and not any(touching(u, v) is not None for u in coarse_u for v in coarse_v):
        return None
    du, dv = us[1] - us[0], vs[1] - vs[0]
    pts, nrm, wts = [], [], []
    for i, u in enumerate(us):
        for j, v in enumerate(vs):
            hit = touching(u, v)
            if hit is None:
                continue
            pts.append(hit[0])
            nrm.append(hit[1])
            # cell weight: half/quarter cells on the parameter boundary
            w = (0.5 if i in (0, len(us) - 1) else 1.0) * (0.5 if j in (0, len(vs) - 1) else 1.0)
            wts.append(hit[2] * du * dv * w)
    if not pts:  # faces that only meet along an edge (e.g. neighbours around a joint) are no candidates
        return None
    pts, nrm, wts = np.array(pts), np.array(nrm), np.array(wts)
    area = float(wts.sum())
    if area <= min_area or len(pts) < 3:
        return f"curved faces touch over a negligible area ({area:.3g})"
    centroid = (pts * wts[:, None]).sum(axis=0) / wts.sum()
    if swap:  # sampled on B: its outward normals point from B into A
        nrm = -nrm
    pts, nrm = sample_joint(pts, nrm, samples, scale=diag)
    return pts, nrm, area, centroid, "curved"
