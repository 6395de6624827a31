"""FreeCAD 1.0 Assembly document -> :class:`freecad_cone.model.Assembly`.

Coordinates of the model are the assembly's own (the assembly object's placement is left
out), so writing a placement back is ``obj.Placement = parent⁻¹ * pose``.
"""

from __future__ import annotations

import FreeCAD as App
import Part
import UtilsAssembly

from ..model import JOINT_TYPES, Assembly, Joint, Limits, ModelError, Reference
from ..model import Part as ModelPart
from .convert import pose_of

_SKIP_TYPES = {
    "Assembly::JointGroup",
    "Assembly::ViewGroup",
    "Assembly::BomGroup",
    "App::Origin",
    "App::Line",
    "App::Plane",
    "App::Point",
    "Spreadsheet::Sheet",
}


def named(obj) -> str:
    """How messages name a document object: 'Label' (Name), or 'Name' when they agree."""
    return f"'{obj.Label}'" if obj.Label == obj.Name else f"'{obj.Label}' ({obj.Name})"


def assemblies_in(doc) -> list:
    return [o for o in doc.Objects if o.isDerivedFrom("Assembly::AssemblyObject")]


def root_assemblies(doc) -> list:
    """Assemblies that are not inside another assembly."""
    found = assemblies_in(doc)
    return [a for a in found if not any(p in found for p in a.InListRecursive)]


def find_assembly(doc, name: str | None = None):
    """The assembly called ``name`` (object name or label), or the only root assembly."""
    if name:
        for a in assemblies_in(doc):
            if name in (a.Name, a.Label):
                return a
        raise ModelError(f"document '{doc.Name}' has no assembly named '{name}'")
    roots = root_assemblies(doc)
    if not roots:
        raise ModelError(f"document '{doc.Name}' has no assembly (Assembly::AssemblyObject)")
    if len(roots) > 1:
        names = ", ".join(a.Name for a in roots)
        raise ModelError(f"document '{doc.Name}' has {len(roots)} assemblies ({names}); choose one with --assembly")
    return roots[0]


def joint_group(assembly):
    for o in assembly.Group:
        if o.TypeId == "Assembly::JointGroup":
            return o
    return None


def joint_objects(assembly) -> list:
    jg = joint_group(assembly)
    return [o for o in (jg.Group if jg else []) if hasattr(o, "JointType")]


def grounded_joint_objects(assembly) -> list:
    jg = joint_group(assembly)
    return [o for o in (jg.Group if jg else []) if hasattr(o, "ObjectToGround")]


def _is_link_group(obj) -> bool:
    return obj.TypeId == "App::Link" and bool(getattr(obj, "ElementList", None))


def movable_parts(assembly) -> list[tuple[object, App.Placement, str]]:
    """(object, parent placement in assembly coordinates, source kind) for each rigid part, once
    (FreeCAD lists a folder's members in the enclosing assembly's Group too)."""
    out: list[tuple[object, App.Placement, str]] = []
    seen: set[str] = set()

    def visit(obj, parent_plc):
        tid = obj.TypeId
        if obj.Name in seen:
            return
        seen.add(obj.Name)
        if tid in _SKIP_TYPES or obj.isDerivedFrom("App::DocumentObjectGroup") and tid != "App::DocumentObjectGroup":
            return
        if tid == "App::DocumentObjectGroup":
            for c in obj.Group:
                visit(c, parent_plc)
        elif tid == "Assembly::AssemblyLink" or obj.isDerivedFrom("Assembly::AssemblyLink"):
            if not getattr(obj, "Rigid", True):
                raise ModelError(
                    f"sub-assembly {named(obj)} is flexible (Rigid = False); "
                    "freecad-cone treats sub-assemblies as rigid parts: set its Rigid property to True"
                )
            out.append((obj, parent_plc, "sub-assembly"))
        elif obj.isDerivedFrom("Assembly::AssemblyObject"):
            out.append((obj, parent_plc, "sub-assembly"))
        elif obj.isDerivedFrom("App::Part"):
            out.append((obj, parent_plc, "App::Part"))
        elif _is_link_group(obj):
            plc = parent_plc.multiply(obj.Placement)
            for e in obj.ElementList:
                visit(e, plc)
        elif obj.TypeId in ("App::Link", "App::LinkElement"):
            linked = obj.getLinkedObject(True)
            if linked is None:
                raise ModelError(f"link {named(obj)} points to no object")
            if linked.isDerivedFrom("Part::Feature") or linked.isDerivedFrom("App::Part"):
                out.append((obj, parent_plc, "App::Link"))
        elif obj.isDerivedFrom("Part::Feature"):
            out.append((obj, parent_plc, obj.TypeId))

    for child in assembly.Group:
        visit(child, App.Placement())
    return out


def _local_shape(obj):
    shape = Part.getShape(obj, "", needSubElement=False, refine=False, transform=False)
    if shape is None or shape.isNull():
        raise ModelError(f"part {named(obj)} has no shape")
    return shape


def _mass_properties(shape) -> tuple[float, object]:
    """Volume and part-local centroid of ``shape``'s solids by OCC's adaptive rule
    (:func:`~freecad_cone.motion.shapes.volume_centroid`, through BREP text: FreeCAD and OCP are
    separate OCC builds). FreeCAD's ``Shape.Volume`` and ``CenterOfMass`` use the default rule,
    2 % off on a designed part's deep B-spline hook (docs/design.md, session 19). No solid: the
    bounding box's centre and volume 0."""
    from ..motion.shapes import shape_from_brep, volume_centroid

    solids = shape.Solids
    if not solids:
        return 0.0, shape.BoundBox.Center
    vol, c = volume_centroid(shape_from_brep(Part.makeCompound(solids).exportBrepToString()))
    if vol <= 0:
        return 0.0, shape.BoundBox.Center
    return vol, App.Vector(*map(float, c))


def _material(obj) -> dict:
    target = obj.getLinkedObject(True) if obj.TypeId.startswith("App::Link") else obj
    mat = getattr(target, "ShapeMaterial", None)
    if mat is None:
        return {}
    props = dict(getattr(mat, "Properties", {}) or {})
    keep = {k: props[k] for k in ("Density", "YoungsModulus", "PoissonRatio") if k in props}
    if getattr(mat, "Name", ""):
        keep["Name"] = mat.Name
    return keep


def _reference_kind(elt_obj, element: str) -> Reference:
    """Classify the picked element the way the solver needs it."""
    origin_kinds = {"X_Axis": "line", "Y_Axis": "line", "Z_Axis": "line",
                    "XY_Plane": "plane", "XZ_Plane": "plane", "YZ_Plane": "plane"}
    if element in origin_kinds:
        return Reference(element, "", origin_kinds[element])
    if not element:
        return Reference("", "", "part")
    try:
        sub = elt_obj.Shape.getElement(element)
    except Exception:
        return Reference(element, "", "missing")
    if element.startswith("Vertex"):
        return Reference(element, "", "point")
    if element.startswith("Edge"):
        c = sub.Curve
        if c.TypeId in ("Part::GeomLine", "Part::GeomLineSegment"):
            return Reference(element, "", "line")
        if c.TypeId in ("Part::GeomCircle", "Part::GeomArcOfCircle"):
            return Reference(element, "", "circle", float(c.Radius))
        return Reference(element, "", "curve")
    if element.startswith("Face"):
        s = sub.Surface
        kinds = {"Part::GeomPlane": "plane", "Part::GeomCylinder": "cylinder", "Part::GeomCone": "cone",
                 "Part::GeomSphere": "sphere", "Part::GeomTorus": "torus"}
        kind = kinds.get(s.TypeId, "surface")
        radius = float(s.Radius) if kind in ("cylinder", "sphere") else None
        return Reference(element, "", kind, radius)
    return Reference(element, "", "part")


def _side(assembly, jobj, index: int, part_names: set[str]):
    ref = getattr(jobj, f"Reference{index}")
    label = f"joint {named(jobj)}"
    if ref is None or len(ref) != 2 or not ref[1]:
        raise ModelError(f"{label} has no Reference{index}: pick an element for it or delete the joint")
    sub = ref[1][0]
    elt_obj = UtilsAssembly.getObject(ref)
    part = UtilsAssembly.getMovingPart(assembly, ref)
    if elt_obj is None or part is None:
        missing = [n for n in sub.split(".")[:-1] if n and ref[0].Document.getObject(n) is None]
        what = f"'{missing[0]}', which no longer exists" if missing else f"'{sub}', which is not in the assembly"
        raise ModelError(f"{label} Reference{index} points to {what}")
    if part.Name not in part_names:
        raise ModelError(f"{label} Reference{index} is on {named(part)}, which is not a part of the assembly")
    frame = UtilsAssembly.getJcsPlcRelativeToPart(assembly, getattr(jobj, f"Placement{index}"), ref)
    element = UtilsAssembly.getElementName(sub)
    reference = _reference_kind(elt_obj, element)
    vertex = UtilsAssembly.getElementName(ref[1][1]) if len(ref[1]) > 1 else ""
    reference.vertex = vertex
    return part.Name, pose_of(frame), reference


def read_joint(assembly, jobj, part_names: set[str]) -> Joint:
    jtype = str(jobj.JointType)
    if jtype not in JOINT_TYPES:
        raise ModelError(f"joint {named(jobj)} has unknown type '{jtype}'")
    p1, f1, r1 = _side(assembly, jobj, 1, part_names)
    p2, f2, r2 = _side(assembly, jobj, 2, part_names)
    lim = Limits(
        length_min=float(jobj.LengthMin) if getattr(jobj, "EnableLengthMin", False) else None,
        length_max=float(jobj.LengthMax) if getattr(jobj, "EnableLengthMax", False) else None,
        angle_min=float(jobj.AngleMin) if getattr(jobj, "EnableAngleMin", False) else None,
        angle_max=float(jobj.AngleMax) if getattr(jobj, "EnableAngleMax", False) else None,
    )
    distance = float(getattr(jobj, "Distance", 0.0))
    return Joint(
        name=jobj.Name,
        label=jobj.Label,
        type=jtype,
        part1=p1,
        part2=p2,
        frame1=f1,
        frame2=f2,
        offset1=pose_of(jobj.Offset1),
        offset2=pose_of(jobj.Offset2),
        ref1=r1,
        ref2=r2,
        distance=distance,
        distance2=float(getattr(jobj, "Distance2", 0.0)),
        angle=distance if jtype == "Angle" else 0.0,
        activated=bool(getattr(jobj, "Activated", True)),
        limits=lim,
        extra={"detach1": bool(getattr(jobj, "Detach1", False)), "detach2": bool(getattr(jobj, "Detach2", False))},
    )


def read_assembly(doc, name: str | None = None, with_brep: bool = True, mass_properties: bool = True) -> Assembly:
    """Read an assembly of ``doc`` (see :func:`find_assembly`) into the pure model.

    ``mass_properties=False`` takes each part's volume and centroid from its bounding box
    (the solver only weighs parts by them; exact integrals cost more than the solve)."""
    asm = find_assembly(doc, name)
    parts: dict[str, ModelPart] = {}
    for obj, parent_plc, source in movable_parts(asm):
        shape = _local_shape(obj)  # in the part's own coordinates: no copy needed
        placement = parent_plc.multiply(obj.Placement)
        bb = shape.BoundBox
        if mass_properties:
            volume, centre = _mass_properties(shape)
        else:
            volume, centre = float(bb.XLength * bb.YLength * bb.ZLength), bb.Center
        parts[obj.Name] = ModelPart(
            name=obj.Name,
            label=obj.Label,
            placement=pose_of(placement),
            volume=volume,
            centroid=[*placement.multVec(centre)],
            brep=shape.exportBrepToString() if with_brep else None,
            source=source,
            material=_material(obj),
            size=float(bb.DiagonalLength) / 2,
        )
    names = set(parts)
    warnings: list[str] = []
    joints = [read_joint(asm, j, names) for j in joint_objects(asm)]
    grounded: list[str] = []
    for g in grounded_joint_objects(asm):
        obj = g.ObjectToGround
        if obj is None:
            raise ModelError(f"grounded joint {named(g)} grounds an object that no longer exists")
        if obj.Name not in names:
            raise ModelError(f"grounded joint {named(g)} grounds '{obj.Label}', which is not a part of the assembly")
        if obj.Name not in grounded:
            grounded.append(obj.Name)
    if not grounded and parts:
        warnings.append("no grounded part: the assembly floats as a whole")
    return Assembly(name=asm.Name, label=asm.Label, parts=parts, joints=joints, grounded=grounded,
                    document=doc.FileName or doc.Name, warnings=warnings)
