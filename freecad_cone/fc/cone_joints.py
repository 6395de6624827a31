"""Cone-joint design results -> document, and the assembly's parts -> STEP files (issue 6).

:func:`write_cone_joints` is the only place that writes design results into a document. In one
undo step it adds a Part::Feature per changed part (label "<original> (cone)", the new solid in
the part's own coordinates, the original's placement) to a "ConeJoints" group inside the
assembly, so the new solids are parts of the assembly; the originals leave the assembly for the
document root, hidden but kept. Joints that referenced an original are re-pointed element by
element — FreeCAD names elements by their index ("Face6"), which the new shape does not keep, so
each is found again by geometry, in the part's frame:

* a vertex: the new vertex at the same point;
* an edge: an edge on the same curve (same type, the old edge's points on the new curve and the
  new edge's midpoint on the old one) that passes through the joint's JCS point;
* a face: a face on the same surface (same type, the old face's vertices on the new surface) that
  contains the JCS point and has the same normal there;

and a reference is listed as "not re-pointed" when one of its elements has no match (the contact
face a cone joint replaced, typically): it is attached to the nearest element of the same kind
with its connector detached (``Detach1/2``), so the connector stays exactly where it was and the
assembly stays readable. Grounded joints ground the replacement.

:func:`export_step` writes one STEP file per part and one for the whole assembly, optionally with
the clearance of :mod:`freecad_cone.design.clearance` between the parts a ConeJoints group says
are joined, and checks every file by reading it back.
"""

from __future__ import annotations

import json
import math
import os

import Part
import UtilsAssembly

from ..model import ModelError
from .convert import pose_of
from .reader import find_assembly, grounded_joint_objects, joint_objects, movable_parts, named
from .reports import _json_default
from .writer import transaction

GROUP = "ConeJoints"
PROPERTY_GROUP = "ConeJoint"
#: relative to the part's size: how close two points must be to count as the same
MATCH_TOL = 1e-7
#: radians: how close two normals / tangents must be
ANGLE_TOL = 1e-6


# --- shapes ---------------------------------------------------------------------------------------


def part_shape_from_ocp(ocp_shape, placement):
    """A FreeCAD shape, in the coordinates of a part at ``placement``, from an OCP shape in the
    assembly's coordinates (BREP text in between: FreeCAD and OCP are separate OCC builds)."""
    from ..motion.shapes import brep_text, transformed

    local = transformed(ocp_shape, pose_of(placement).inverse())
    shape = Part.Shape()
    shape.importBrepFromString(brep_text(local))
    return shape


def _ocp_from_part_shape(shape):
    from ..motion.shapes import shape_from_brep

    return shape_from_brep(shape.exportBrepToString())


def _size(shape) -> float:
    return max(1.0, float(shape.BoundBox.DiagonalLength))


# --- finding an element again in a new shape -------------------------------------------------------


def _on_curve(curve, p, tol) -> bool:
    try:
        return (curve.value(curve.parameter(p)) - p).Length < tol
    except Exception:
        return False


def _on_surface(surface, p, tol) -> bool:
    try:
        u, v = surface.parameter(p)
        return (surface.value(u, v) - p).Length < tol
    except Exception:
        return False


def _normal_at(face, p):
    u, v = face.Surface.parameter(p)
    return face.normalAt(u, v)


def _match_vertex(old, new_shape, tol):
    best = None
    for i, v in enumerate(new_shape.Vertexes, start=1):
        d = (v.Point - old.Point).Length
        if d < tol and (best is None or d < best[0]):
            best = (d, f"Vertex{i}")
    return best[1] if best else None


def _edge_points(edge):
    a, b = edge.ParameterRange
    return [edge.valueAt(a + (b - a) * t) for t in (0.0, 0.5, 1.0)]


def _match_edge(old, new_shape, jcs, tol):
    best = None
    for i, e in enumerate(new_shape.Edges, start=1):
        if e.Curve.TypeId != old.Curve.TypeId:
            continue
        if not all(_on_curve(e.Curve, p, tol) for p in _edge_points(old)):
            continue
        if not _on_curve(old.Curve, _edge_points(e)[1], tol):
            continue
        d = e.distToShape(Part.Vertex(jcs))[0]
        if d < tol and (best is None or d < best[0]):
            best = (d, f"Edge{i}")
    return best[1] if best else None


def _match_face(old, new_shape, jcs, tol):
    try:
        n_old = _normal_at(old, jcs)
    except Exception:
        return None
    samples = [v.Point for v in old.Vertexes] or [old.CenterOfMass]
    best = None
    for i, f in enumerate(new_shape.Faces, start=1):
        if f.Surface.TypeId != old.Surface.TypeId:
            continue
        if not all(_on_surface(f.Surface, p, tol) for p in samples):
            continue
        d = f.distToShape(Part.Vertex(jcs))[0]
        if d >= tol:
            continue
        try:
            if n_old.getAngle(_normal_at(f, jcs)) > ANGLE_TOL:
                continue
        except Exception:
            continue
        if best is None or d < best[0]:
            best = (d, f"Face{i}")
    return best[1] if best else None


def nearest_element(element: str, new_shape, point):
    """The element of ``new_shape`` of the same kind as ``element`` (vertex, edge, face) nearest to
    ``point``: a stand-in for an element that has no match."""
    for kind, items in (("Vertex", new_shape.Vertexes), ("Edge", new_shape.Edges), ("Face", new_shape.Faces)):
        if element.startswith(kind) and items:
            v = Part.Vertex(point)
            i = min(range(len(items)), key=lambda k: items[k].distToShape(v)[0])
            return f"{kind}{i + 1}"
    return None


def match_element(old_shape, element: str, new_shape, jcs, tol: float):
    """The name of ``element`` of ``old_shape`` in ``new_shape`` (both in the same frame), found by
    geometry (see the module docstring); None when there is none. ``jcs``: the joint's JCS point."""
    if not element:
        return ""
    try:
        old = old_shape.getElement(element)
    except Exception:
        return None
    if element.startswith("Vertex"):
        return _match_vertex(old, new_shape, tol)
    if element.startswith("Edge"):
        return _match_edge(old, new_shape, jcs, tol)
    if element.startswith("Face"):
        return _match_face(old, new_shape, jcs, tol)
    return None


# --- writing ----------------------------------------------------------------------------------------


def _joint_dicts(result) -> list[dict]:
    return [j.to_dict() if hasattr(j, "to_dict") else dict(j) for j in getattr(result, "joints", [])]




def _group_of(asm):
    for o in asm.Group:
        # FreeCAD names a second assembly's group ConeJoints001
        if o.TypeId == "App::DocumentObjectGroup" and (o.Name.startswith(GROUP) or o.Label.startswith(GROUP)):
            return o
    return None


def _add_props(feat):
    for kind, name, doc in (
        ("App::PropertyLinkGlobal", "SourcePart", "the original part this solid replaces (kept, hidden)"),
        ("App::PropertyStringList", "JointTypes", "type of each cone joint of this part (n, z, patch-n, patch-z)"),
        ("App::PropertyString", "JointParams", "this part's cone joints as JSON: parts, type, u, params, realized"),
        ("App::PropertyFloatList", "RealizedHalfAngles", "realised disassembly cone half-angle of each joint (deg)"),
    ):
        if not hasattr(feat, name):
            feat.addProperty(kind, name, PROPERTY_GROUP, doc)
            feat.setEditorMode(name, 1)


def _containers(obj, asm) -> list:
    """The groups inside ``asm`` (and ``asm`` itself) that hold ``obj``."""
    inside = set(o.Name for o in asm.Group)
    return [p for p in obj.InList
            if hasattr(p, "Group") and obj in p.Group and (p == asm or p.Name in inside)]


def _hide(obj):
    obj.Visibility = False
    vo = getattr(obj, "ViewObject", None)
    if vo is not None:
        vo.Visibility = False


def _sub_path(ref_root, sub: str, asm) -> list[str]:
    """The object path of a reference's sub-name up to and including the assembly ([] when the
    reference's root is the assembly itself)."""
    if ref_root == asm:
        return []
    names = sub.split(".")
    return names[:names.index(asm.Name) + 1] if asm.Name in names else []


class _Plan:
    """What one changed part becomes: computed before the transaction, so that bad input fails
    before the document is touched."""

    def __init__(self, name, part, parent_plc, source, feature, shape, joints):
        self.name = name  # the part's name in the result
        self.part = part  # the object in the assembly now (an original or a previous result)
        self.placement = parent_plc.multiply(part.Placement)
        self.source = source  # the original part
        self.feature = feature  # the previous result to update, or None for a new one
        self.shape = shape  # the new solid in the part's coordinates
        self.joints = joints
        self.new = None  # the feature written


def _plan(doc, asm, result) -> list[_Plan]:
    parts = {obj.Name: (obj, plc) for obj, plc, _ in movable_parts(asm)}
    group = _group_of(asm)
    joints = _joint_dicts(result)
    plans = []
    for name, ocp_shape in result.parts.items():
        if name not in parts:
            what = "does not exist" if doc.getObject(name) is None else f"is not a part of assembly {named(asm)}"
            raise ModelError(f"the design result changes part '{name}', which {what}")
        obj, parent_plc = parts[name]
        if obj.TypeId == "App::LinkElement":
            raise ModelError(f"part {named(obj)} is an element of a link array: it cannot be replaced by a solid")
        if ocp_shape is None or ocp_shape.IsNull():
            raise ModelError(f"the design result gives part {named(obj)} an empty shape")
        source = getattr(obj, "SourcePart", None) or obj
        feature = obj if hasattr(obj, "SourcePart") else None
        if feature is None and group is not None:
            feature = next((o for o in group.Group if getattr(o, "SourcePart", None) == obj), None)
        shape = part_shape_from_ocp(ocp_shape, parent_plc.multiply(obj.Placement))
        if not shape.Solids or not shape.isValid():
            raise ModelError(f"the new shape of part {named(obj)} is not a valid solid")
        mine = [j for j in joints if name in j.get("parts", [])]
        plans.append(_Plan(name, obj, parent_plc, source, feature, shape, mine))
    return plans


def _reference_moves(asm, plans) -> list[dict]:
    """For each joint reference on a changed part: its new element names (None where not found)."""
    by_part = {p.part.Name: p for p in plans}
    moves = []
    for j in joint_objects(asm):
        for index in (1, 2):
            ref = getattr(j, f"Reference{index}")
            if not ref or len(ref) != 2 or not ref[1]:
                continue
            moving = UtilsAssembly.getMovingPart(asm, ref)
            if moving is None or moving.Name not in by_part:
                continue
            plan = by_part[moving.Name]
            elt_obj = UtilsAssembly.getObject(ref)
            if elt_obj is None:  # a broken reference: not ours to mend
                moves.append({"joint": j, "index": index, "ref": ref, "plan": plan, "elements": None,
                              "missing": list(ref[1]), "placement": None})
                continue
            rel = UtilsAssembly.getObjPlcRelativeToPart(asm, ref)  # element's object -> part frame
            jcs_plc = rel.multiply(getattr(j, f"Placement{index}"))
            old = Part.getShape(elt_obj, "", needSubElement=False, refine=False, transform=False)
            if not rel.isIdentity():
                old = old.transformed(rel.toMatrix(), True)
            tol = MATCH_TOL * _size(plan.shape)
            new_elements, missing = [], []
            for sub in ref[1]:
                element = UtilsAssembly.getElementName(sub)
                found = match_element(old, element, plan.shape, jcs_plc.Base, tol)
                if found is None:
                    missing += [element] if element not in missing else []
                    found = nearest_element(element, plan.shape, jcs_plc.Base)
                new_elements.append(found)
            if None in new_elements:
                new_elements = None
            moves.append({"joint": j, "index": index, "ref": ref, "plan": plan, "elements": new_elements,
                          "missing": missing, "placement": jcs_plc})
    return moves


def _fill_feature(feat, plan):
    feat.Shape = plan.shape
    feat.Placement = plan.placement
    feat.Label = f"{plan.source.Label} (cone)"
    _add_props(feat)
    feat.SourcePart = plan.source
    feat.JointTypes = [str(j.get("type", "")) for j in plan.joints]
    feat.JointParams = json.dumps(plan.joints, default=_json_default)
    feat.RealizedHalfAngles = [float((j.get("realized") or {}).get("half_angle_deg", math.nan)) for j in plan.joints]
    feat.Visibility = True


def write_cone_joints(doc, assembly_obj, result) -> dict:
    """Write a design result (``result.parts``: name -> OCP solid in assembly coordinates;
    ``result.joints``: objects with ``to_dict()``) into ``doc`` in one undo step; see the module
    docstring. On any failure the document is left as it was and ModelError says why.

    Returns {"group", "parts": {result name: new object name}, "repointed", "not_repointed"}."""
    asm = assembly_obj if not isinstance(assembly_obj, str) else find_assembly(doc, assembly_obj)
    try:
        plans = _plan(doc, asm, result)
        moves = _reference_moves(asm, plans) if plans else []
    except ModelError:
        raise
    except Exception as e:  # nothing is written yet
        raise ModelError(f"cannot write the cone joints into assembly {named(asm)}: {type(e).__name__}: {e}") from e
    if not plans:
        return {"group": None, "parts": {}, "repointed": [], "not_repointed": []}
    if not doc.UndoMode:  # headless documents start without undo: the abort below needs it
        doc.UndoMode = 1
    out = {"group": None, "parts": {}, "repointed": [], "not_repointed": []}
    current = asm
    try:
        with transaction(doc, "freecad-cone: cone joints"):
            group = _group_of(asm)
            if group is None:
                group = doc.addObject("App::DocumentObjectGroup", GROUP)
                asm.addObject(group)
            out["group"] = group.Name
            for plan in plans:
                current = plan.part
                feat = plan.feature or doc.addObject("Part::Feature", f"{plan.source.Name}_cone")
                _fill_feature(feat, plan)
                if feat not in group.Group:
                    group.addObject(feat)
                plan.new = feat
                out["parts"][plan.name] = feat.Name
            # before the originals leave: the assembly's removeObject takes the objects that link
            # to the part along (a GroundedJoint still on it would leave the assembly, its links
            # then "out of the allowed scope")
            _repoint_grounded(asm, plans, out)
            for plan in plans:
                current = plan.part
                if plan.part != plan.new:
                    for c in _containers(plan.part, asm):
                        if c != asm:
                            c.removeObject(plan.part)
                    if plan.part in asm.Group:
                        asm.removeObject(plan.part)
                    _hide(plan.part)
            for m in moves:
                _repoint(asm, m, out)
    except ModelError:
        raise
    except Exception as e:
        raise ModelError(f"cannot write the cone joints of {named(current)}: {type(e).__name__}: {e}") from e
    return out


def _repoint(asm, m, out):
    """Point a joint reference at the new feature. Where an element has no match the reference
    goes to the nearest element of the same kind with the connector detached (Detach1/2), so the
    joint keeps its connector where it was and the assembly stays readable; it is reported."""
    j, index, ref, plan = m["joint"], m["index"], m["ref"], m["plan"]
    name = f"Reference{index}"
    if m["elements"] is None:
        out["not_repointed"].append({"joint": j.Name, "reference": name, "part": plan.part.Name,
                                     "elements": m["missing"],
                                     "reason": "its element is missing, or the new shape has none of its kind",
                                     "action": "left on the original part"})
        return
    new_subs = []
    for sub, element in zip(ref[1], m["elements"]):
        path = _sub_path(ref[0], sub, asm) + [plan.new.Name]
        new_subs.append(".".join(path) + "." + element)
    setattr(j, name, (ref[0], new_subs))
    setattr(j, f"Placement{index}", m["placement"])  # now relative to the new feature (the part's frame)
    entry = {"joint": j.Name, "reference": name, "from": list(ref[1]), "to": new_subs}
    if m["missing"]:
        setattr(j, f"Detach{index}", True)
        out["not_repointed"].append({**entry, "part": plan.part.Name, "elements": m["missing"],
                                     "reason": "no element of the new shape matches it",
                                     "action": "attached to the nearest element of the same kind, connector detached"})
    else:
        out["repointed"].append(entry)


def _repoint_grounded(asm, plans, out):
    by_part = {p.part.Name: p for p in plans if p.part != p.new}
    for g in grounded_joint_objects(asm):
        obj = g.ObjectToGround
        if obj is not None and obj.Name in by_part:
            new = by_part[obj.Name].new
            g.ObjectToGround = new
            if hasattr(g, "Placement"):
                g.Placement = new.Placement
            out["repointed"].append({"joint": g.Name, "reference": "ObjectToGround", "from": [obj.Name],
                                     "to": [new.Name]})


def run_design(doc, assembly_name: str | None = None, progress=None, **options) -> dict:
    """Design the cone joints of an assembly (:func:`freecad_cone.design.pipeline.design_assembly`)
    and write them into the document. Returns the design's summary with the write's under "written".
    ``progress(message)``: called at each step of the design (:mod:`freecad_cone.fc.progress`); what
    it raises cancels the design before anything is written."""
    from ..design.pipeline import design_assembly
    from .reader import read_assembly

    asm = find_assembly(doc, assembly_name)
    model = read_assembly(doc, asm.Name, with_brep=True)
    result = design_assembly(model, progress=progress, **options)
    written = write_cone_joints(doc, asm, result)
    d = dict(result.to_dict())
    d["written"] = written
    d["summary"] = result.summary()
    return d


def format_written(w: dict) -> list[str]:
    """What :func:`write_cone_joints` did, as report lines: the new solids and the joints it could
    not re-point."""
    lines = []
    if w.get("parts"):
        lines.append(f"new solids in group '{w['group']}': " + ", ".join(f"{a} -> {b}" for a, b in w["parts"].items()))
    for r in w.get("not_repointed", []):
        lines.append(f"joint {r['joint']} {r['reference']}: {', '.join(r['elements'])} not re-pointed "
                     f"({r.get('action', r['reason'])})")
    return lines


# --- STEP export ------------------------------------------------------------------------------------


def _step_stems(labels: list[str]) -> list[str]:
    from ..design.solids import unique_stems

    return unique_stems(labels, reserved=("assembly",))


def _write_assembly_step(shapes: list, names: list[str], path: str) -> None:
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Interface import Interface_Static
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer

    w = STEPControl_Writer()
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    for shape, name in zip(shapes, names):
        Interface_Static.SetCVal_s("write.step.product.name", name)
        if w.Transfer(shape, STEPControl_AsIs) != IFSelect_RetDone:
            raise ModelError(f"STEP transfer of '{name}' failed")
    if w.Write(path) != IFSelect_RetDone:
        raise ModelError(f"{path}: STEP write failed")


def _output_folder(outdir: str) -> str:
    full = os.path.abspath(outdir)
    if os.path.exists(full) and not os.path.isdir(full):
        raise ModelError(f"{outdir}: exists and is not a folder")
    if not os.path.exists(full):
        parent = os.path.dirname(full)
        if not os.path.isdir(parent):
            raise ModelError(f"{outdir}: folder '{parent}' does not exist")
        try:
            os.mkdir(full)
        except OSError as e:
            raise ModelError(f"{outdir}: cannot create it ({e.strerror})") from e
    if not os.access(full, os.W_OK):
        raise ModelError(f"{outdir}: folder is not writable")
    return full


def recorded_joints(parts: dict) -> tuple[list[dict], list[dict]]:
    """The cone joints the parts' JointParams record (a ConeJoints group's), once each, with their
    parts by current name (A first: B is the part on the +u side, the one a clearance insets), and
    the joints whose parts are not both in ``parts`` (name -> object)."""
    resolve = {}
    for name, obj in parts.items():
        resolve[name] = name
        src = getattr(obj, "SourcePart", None)
        if src is not None:
            resolve.setdefault(src.Name, name)
    joints, skipped, seen = [], [], set()
    for obj in parts.values():
        try:
            recorded = json.loads(getattr(obj, "JointParams", "") or "[]")
        except ValueError:
            raise ModelError(f"part {named(obj)} has JointParams that are not JSON") from None
        for j in recorded:
            a, b = (j.get("parts") or [None, None])[:2]
            if a in resolve and b in resolve:
                pair = (resolve[a], resolve[b])
                if pair not in seen and pair[::-1] not in seen:
                    seen.add(pair)
                    joints.append({**j, "parts": list(pair)})
            else:
                skipped.append({"parts": [a, b], "reason": "not both parts of the assembly"})
    return joints, skipped


def joined_pairs(parts: dict) -> tuple[list[tuple[str, str]], list[dict]]:
    """(A, B) part-name pairs of :func:`recorded_joints`, and the joints skipped."""
    joints, skipped = recorded_joints(parts)
    return [tuple(j["parts"]) for j in joints], skipped


def assembly_cone_joints(doc, assembly: str | None = None) -> list[dict]:
    """The cone joints recorded on the assembly's parts (:func:`recorded_joints`), each with
    its parts' labels: what ``info`` lists."""
    asm = find_assembly(doc, assembly)
    objs = {obj.Name: obj for obj, _, _ in movable_parts(asm)}
    joints, _ = recorded_joints(objs)
    return [{**j, "labels": [objs[n].Label for n in j["parts"]]} for j in joints]


def export_step(doc, outdir: str, assembly: str | None = None, clearance: float = 0.0) -> dict:
    """One STEP file per part (in the part's own coordinates, mm, named by label) and assembly.step
    (every part at its placement); each file read back and checked. ``clearance`` > 0 insets the
    second part of every joined pair (:func:`joined_pairs`) by that gap (checked as in
    :func:`freecad_cone.design.clearance.check_clearance`). At clearance 0 the joined pairs are
    checked not to overlap. ``outdir`` is created if its parent exists; when the export fails, an
    ``outdir`` it created and left empty is removed again. The result's ``warnings``: a clearance
    with no cone joint to apply to."""
    if not clearance >= 0 or math.isinf(clearance):
        raise ModelError(f"--clearance must be a non-negative number of mm, got {clearance:g}")
    asm = find_assembly(doc, assembly)
    created = not os.path.lexists(outdir)
    folder = _output_folder(outdir)
    try:
        d = _export_step(asm, folder, clearance)
    except BaseException:
        if created:
            try:
                os.rmdir(folder)  # only if still empty
            except OSError:
                pass
        raise
    d["warnings"] = []
    if clearance > 0 and not d["pairs"]:
        d["warnings"].append(f"--clearance {clearance:g} mm has no cone joint to apply to (no ConeJoints group "
                             "joining parts of the assembly): the parts are exported as they are")
    return d


def format_export(d: dict) -> str:
    """The text report of :func:`export_step`'s result."""
    lines = [f"part '{label}': {f['path']}  volume {f['volume']:.6f} mm^3" for label, f in d["files"].items()]
    lines.append(f"assembly: {d['assembly']}  volume {d['assembly_volume']:.6f} mm^3")
    for p in d["pairs"]:
        a, b = p["parts"]
        if d["clearance"] > 0:
            lines.append(f"clearance {d['clearance']:g} mm: {b} inset from {a}: distance {p['distance']:.6g} mm, "
                         f"{p['volume_removed']:.6g} mm^3 removed ({p['expected_removed']:.6g} expected)")
        else:
            lines.append(f"joined {a}-{b}: common volume {p['overlap_volume']:.3g} mm^3")
    return "\n".join(lines)


def _export_step(asm, folder: str, clearance: float) -> dict:
    from ..design import solids as S
    from ..design.clearance import ClearanceError, inset
    from ..motion._qp import quiet_stdout
    from ..motion.shapes import transformed

    objs, world, local, placement = {}, {}, {}, {}
    for obj, parent_plc, _ in movable_parts(asm):
        shape = Part.getShape(obj, "", needSubElement=False, refine=False, transform=False)
        if shape is None or shape.isNull() or not shape.Solids:
            raise ModelError(f"part {named(obj)} has no solid: it cannot be exported as STEP")
        objs[obj.Name] = obj
        placement[obj.Name] = pose_of(parent_plc.multiply(obj.Placement))
        local[obj.Name] = _ocp_from_part_shape(shape)
        world[obj.Name] = transformed(local[obj.Name], placement[obj.Name])
    if not objs:
        raise ModelError(f"assembly {named(asm)} has no parts to export")
    pairs, skipped = joined_pairs(objs)
    pair_report = []
    for a, b in pairs:
        if clearance > 0:
            try:
                res = inset(world[a], world[b], clearance)
            except ClearanceError as e:
                raise ModelError(f"clearance between {named(objs[a])} and {named(objs[b])}: {e}") from e
            if not res.check.ok:
                raise ModelError(f"clearance between {named(objs[a])} and {named(objs[b])}: "
                                 + "; ".join(res.check.problems))
            world[b] = res.shape_b
            local[b] = transformed(res.shape_b, placement[b].inverse())
            pair_report.append({"parts": [a, b], **res.check.to_dict()})
        else:
            ov = S.common_volume(world[a], world[b])
            vmin = min(S.volume(world[a]), S.volume(world[b]))
            if not ov < 1e-9 * vmin:
                raise ModelError(f"parts {named(objs[a])} and {named(objs[b])} overlap (common volume {ov:.3g} mm^3)")
            pair_report.append({"parts": [a, b], "overlap_volume": ov})
    names = list(objs)
    stems = _step_stems([objs[n].Label for n in names])
    files = {}
    with quiet_stdout():
        for n, stem in zip(names, stems):
            path = S.write_step({stem: local[n]}, folder)[stem]
            files[n] = str(path)
        asm_path = os.path.join(folder, "assembly.step")
        _write_assembly_step([world[n] for n in names], [objs[n].Label for n in names], asm_path)
        back = {n: S.read_step(files[n]) for n in names}
        back_asm = S.read_step(asm_path)
    out_files = {}
    for n in names:
        expect = S.sub_shapes(local[n], S.TopAbs_SOLID)
        got = S.sub_shapes(back[n], S.TopAbs_SOLID)
        v_expect, v_got = S.volume(local[n]), S.volume(back[n])
        if len(got) != len(expect) or not S.is_valid(back[n]) or abs(v_got - v_expect) > 1e-6 * v_expect:
            raise ModelError(f"{files[n]}: reads back as {len(got)} solid(s) of volume {v_got:.9g} mm^3 "
                             f"(valid {S.is_valid(back[n])}), expected {len(expect)} of {v_expect:.9g}")
        label = objs[n].Label if objs[n].Label not in out_files else f"{objs[n].Label} ({n})"
        out_files[label] = {"path": files[n], "volume": v_got, "name": n}
    total = sum(S.volume(world[n]) for n in names)
    got_total = S.volume(back_asm)
    n_solids = sum(len(S.sub_shapes(local[n], S.TopAbs_SOLID)) for n in names)
    if len(S.sub_shapes(back_asm, S.TopAbs_SOLID)) != n_solids or abs(got_total - total) > 1e-6 * total:
        raise ModelError(f"{asm_path}: reads back as {len(S.sub_shapes(back_asm, S.TopAbs_SOLID))} solid(s) of "
                         f"volume {got_total:.9g} mm^3, expected {n_solids} of {total:.9g}")
    return {"files": out_files, "assembly": asm_path, "assembly_volume": got_total, "clearance": float(clearance),
            "pairs": pair_report, "skipped_pairs": skipped}
