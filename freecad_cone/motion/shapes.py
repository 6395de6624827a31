"""OCP (OpenCASCADE) helpers for the engine: BREP text in, faces, planes, areas, volumes out."""

from __future__ import annotations

import io

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
from OCP.BRepGProp import BRepGProp
from OCP.BRepTools import BRepTools
from OCP.GeomAbs import GeomAbs_Plane
from OCP.GeomLib import GeomLib_IsPlanarSurface
from OCP.gp import gp_Quaternion, gp_Trsf, gp_Vec
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape

from ..model import ModelError, Pose


def shape_from_brep(text: str) -> TopoDS_Shape:
    """A shape from OCC's BREP text (what FreeCAD's ``exportBrepToString`` writes)."""
    shape = TopoDS_Shape()
    BRepTools.Read_s(shape, io.BytesIO(text.encode()), BRep_Builder())
    if shape.IsNull():
        raise ModelError("BREP text does not describe a shape")
    return shape


def brep_text(shape: TopoDS_Shape) -> str:
    buf = io.BytesIO()
    BRepTools.Write_s(shape, buf)
    return buf.getvalue().decode()


def transformed(shape: TopoDS_Shape, pose: Pose) -> TopoDS_Shape:
    """The shape moved by ``pose`` (local → world), as a copy."""
    trsf = gp_Trsf()
    x, y, z, w = (float(v) for v in pose.q)
    trsf.SetTransformation(gp_Quaternion(x, y, z, w), gp_Vec(*(float(v) for v in pose.t)))
    return BRepBuilderAPI_Transform(shape, trsf, True).Shape()


#: relative accuracy of the adaptive Gauss integration of volumes and areas. OCC's default rule is
#: not adaptive: on a block split by a deep B-spline hook it gave the new block a volume 2.2 % off
#: (its centroid 0.1 mm), and those masses went into the equilibrium test of designed solids
GPROP_EPS = 1e-10


def volume_centroid(shape: TopoDS_Shape) -> tuple[float, np.ndarray]:
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props, GPROP_EPS)
    c = props.CentreOfMass()
    return float(props.Mass()), np.array([c.X(), c.Y(), c.Z()])


def area_centroid(shape: TopoDS_Shape) -> tuple[float, np.ndarray]:
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, props, GPROP_EPS)
    c = props.CentreOfMass()
    return float(props.Mass()), np.array([c.X(), c.Y(), c.Z()])


def bounding_box(shape: TopoDS_Shape) -> tuple[np.ndarray, np.ndarray]:
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    xmin, ymin, zmin, xmax, ymax, zmax = box.Get()
    return np.array([xmin, ymin, zmin]), np.array([xmax, ymax, zmax])


def faces(shape: TopoDS_Shape) -> list:
    """Faces in FreeCAD's numbering (Face1 is index 0): TopExp::MapShapes order."""
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return [TopoDS.Face_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


def face_plane(face, tol: float = 1e-7) -> tuple[np.ndarray, np.ndarray] | None:
    """(point, outward unit normal) of a planar face, None for any other surface.

    B-spline or ruled faces that are flat (lofts, NURBS-converted solids) count as planar.
    """
    surf = BRepAdaptor_Surface(face, True)
    if surf.GetType() == GeomAbs_Plane:
        pln = surf.Plane()
    else:
        test = GeomLib_IsPlanarSurface(BRep_Tool.Surface_s(face), tol)
        if not test.IsPlanar():
            return None
        pln = test.Plan()
        # the fitted plane's orientation is arbitrary: orient it along the face's own normal
        return _oriented_plane(face, pln)
    ax = pln.Axis()
    loc, d = ax.Location(), ax.Direction()
    n = np.array([d.X(), d.Y(), d.Z()])
    if not pln.Direct():  # left-handed frame: the plane's normal is X × Y, not its axis
        xd, yd = pln.XAxis().Direction(), pln.YAxis().Direction()
        n = np.cross([xd.X(), xd.Y(), xd.Z()], [yd.X(), yd.Y(), yd.Z()])
    if face.Orientation() == TopAbs_REVERSED:
        n = -n
    return np.array([loc.X(), loc.Y(), loc.Z()]), n / np.linalg.norm(n)


def plane_basis(normal) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane orthogonal to ``normal`` (t1 × t2 = normal)."""
    n = np.asarray(normal, float)
    axis = np.eye(3)[int(np.argmin(np.abs(n)))]
    t1 = np.cross(axis, n)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def _oriented_plane(face, pln) -> tuple[np.ndarray, np.ndarray]:
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.BRepTools import BRepTools

    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
    props = BRepLProp_SLProps(BRepAdaptor_Surface(face, True), 0.5 * (umin + umax), 0.5 * (vmin + vmax), 1, 1e-9)
    n = props.Normal()
    face_n = np.array([n.X(), n.Y(), n.Z()])
    if face.Orientation() == TopAbs_REVERSED:
        face_n = -face_n
    d, loc = pln.Axis().Direction(), pln.Location()
    axis = np.array([d.X(), d.Y(), d.Z()])
    return np.array([loc.X(), loc.Y(), loc.Z()]), axis if axis @ face_n > 0 else -axis
