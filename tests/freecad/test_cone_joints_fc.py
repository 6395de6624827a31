"""Cone-joint results written into a real Assembly document (issue 6): replacement solids,
re-pointed joints, grounding, one undo step, and a failed write that changes nothing."""

import FreeCAD as App
import numpy as np
import pytest
import UtilsAssembly

from freecad_cone.design import solids as S
from freecad_cone.design.profiles import PlanarProfile
from freecad_cone.errors import ModelError
from freecad_cone.fc import build, cone_joints
from freecad_cone.fc.convert import pose_of
from freecad_cone.fc.reader import grounded_joint_objects, joint_objects, movable_parts, read_assembly
from freecad_cone.fc.solving import freecad_solve
from freecad_cone.motion.shapes import shape_from_brep, transformed, volume_centroid

X, Y, Z = np.eye(3)
T = 3.0
#: where the pair sits in the assembly: a rotation and a shift, so local != assembly coordinates
G = App.Placement(App.Vector(20, -5, 7), App.Rotation(App.Vector(1, 2, 3), 35))


class FakeJoint:
    def __init__(self, d):
        self.d = d

    def to_dict(self):
        return dict(self.d)


class FakeResult:
    """What freecad_cone.design.pipeline.DesignResult offers write_cone_joints."""

    def __init__(self, parts, joints):
        self.parts, self.joints = parts, joints

    def to_dict(self):
        return {"parts": list(self.parts), "joints": [j.to_dict() for j in self.joints]}


def split_solids(kind, params):
    """The two boxes (design frame: A below z = 0, B above) split by a planar joint, and the profile."""
    A, B = S.box((0, 0, -4), (10, T, 4)), S.box((0, 0, 0), (10, T, 5))
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, kind, params)
    tool, _ = S.planar_joint_tool(p, S.fuse(A, B))
    res = S.split_union(A, B, tool)
    assert S.check_split(res, A, B).ok
    return res.part_a, res.part_b, p


def fake_result(names, kind="n", params=(2.0, 1.5, 2.0)):
    a, b, p = split_solids(kind, params)
    g = pose_of(G)
    joint = FakeJoint({"parts": list(names), "type": kind, "u": list(G.Rotation.multVec(App.Vector(0, 0, 1))),
                       "params": dict(zip(("w1", "h", "w2") if kind == "n" else ("w1", "h1", "h2", "w2"), params)),
                       "realized": {"half_angle_deg": 17.5}})
    return FakeResult({names[0]: transformed(a, g), names[1]: transformed(b, g)}, [joint])


def build_doc(doc):
    asm = build.new_assembly(doc)
    a = build.add_box(asm, "A", 10, T, 4, G.multiply(App.Placement(App.Vector(0, 0, -4), App.Rotation())))
    b = build.add_box(asm, "B", 10, T, 5, G)
    build.ground(asm, a)
    with build.no_solve_on_creation():
        # on the side faces x = 0, at the common corner (0, 0, 0): survives the joint design
        side_a = build.ref(asm, a, build.face_towards(a, (-1, 0, 0)), build.vertex_at(a, (0, 0, 4)))
        side_b = build.ref(asm, b, build.face_towards(b, (-1, 0, 0)), build.vertex_at(b, (0, 0, 0)))
        build.add_joint(asm, "Fixed", side_a, side_b, name="Side")
        # on the contact faces, at their centres: the cone joint replaces these faces
        build.add_joint(asm, "Fixed", build.ref(asm, a, build.face_towards(a, (0, 0, 1))),
                        build.ref(asm, b, build.face_towards(b, (0, 0, -1))), name="Contact")
    doc.recompute()
    return asm


def snapshot(doc):
    """Everything write_cone_joints may touch, comparable with ==."""
    out = {}
    for o in doc.Objects:
        d = {"type": o.TypeId, "label": o.Label, "vis": bool(getattr(o, "Visibility", True)),
             "in": sorted(p.Name for p in o.InList)}
        if hasattr(o, "Group"):
            d["group"] = [c.Name for c in o.Group]
        if hasattr(o, "Placement"):
            d["plc"] = tuple(o.Placement.Base) + tuple(o.Placement.Rotation.Q)
        if o.isDerivedFrom("Part::Feature"):
            d["volume"] = round(o.Shape.Volume, 9)
        for prop in ("Reference1", "Reference2"):
            r = getattr(o, prop, None)
            if r:
                d[prop] = (r[0].Name, list(r[1]))
        for prop in ("Detach1", "Detach2"):
            if hasattr(o, prop):
                d[prop] = bool(getattr(o, prop))
        for prop in ("Placement1", "Placement2"):
            if hasattr(o, prop):
                p = getattr(o, prop)
                d[prop] = tuple(p.Base) + tuple(p.Rotation.Q)
        if hasattr(o, "ObjectToGround"):
            d["ground"] = o.ObjectToGround.Name if o.ObjectToGround else None
        out[o.Name] = d
    return out


def jcs_global(j, index):
    return UtilsAssembly.getJcsGlobalPlc(getattr(j, f"Placement{index}"), getattr(j, f"Reference{index}"))


def test_write_cone_joints(doc):
    asm = build_doc(doc)
    side, contact = doc.getObject("Side"), doc.getObject("Contact")
    jcs_before = {j.Name: [jcs_global(j, 1), jcs_global(j, 2)] for j in (side, contact)}
    before = snapshot(doc)
    result = fake_result(["A", "B"])
    out = cone_joints.write_cone_joints(doc, asm, result)

    group = doc.getObject(out["group"])
    assert group.TypeId == "App::DocumentObjectGroup" and group.Label == "ConeJoints" and group in asm.Group
    feats = group.Group
    assert len(feats) == 2 and all(f.TypeId == "Part::Feature" for f in feats)
    a_new, b_new = doc.getObject(out["parts"]["A"]), doc.getObject(out["parts"]["B"])
    assert {a_new.Label, b_new.Label} == {"A (cone)", "B (cone)"}
    for name, feat in (("A", a_new), ("B", b_new)):
        orig = doc.getObject(name)
        # the exact solid: the OCC volume of the feature's own BREP against the engine's
        assert S.volume(shape_from_brep(feat.Shape.exportBrepToString())) == pytest.approx(
            S.volume(result.parts[name]), rel=1e-9)
        assert feat.Shape.Volume == pytest.approx(S.volume(result.parts[name]), rel=1e-3)  # FreeCAD's cruder rule
        assert feat.Placement.isSame(orig.Placement, 1e-12)
        # local shape + placement = the engine's solid in assembly coordinates
        world = sorted(tuple(round(c, 7) for c in v.Point)
                       for v in cone_joints.part_shape_from_ocp(result.parts[name], App.Placement()).Vertexes)
        assert sorted(tuple(round(c, 7) for c in v.Point) for v in feat.Shape.Vertexes) == world
        assert feat.SourcePart == orig and list(feat.JointTypes) == ["n"]
        assert list(feat.RealizedHalfAngles) == [17.5] and '"w1": 2.0' in feat.JointParams
        # originals kept, hidden, out of the assembly
        assert not orig.Visibility and orig not in asm.Group and orig.Shape.Volume == pytest.approx(
            {"A": 120.0, "B": 150.0}[name], rel=1e-12)

    model = read_assembly(doc, asm.Name, with_brep=False)
    assert set(model.parts) == {a_new.Name, b_new.Name}
    # the reader's mass properties are OCC's adaptive integrals, not FreeCAD's Shape.Volume: they
    # add up to the two boxes' 270 mm³, and the centroids are the engine's (assembly coordinates)
    assert model.parts[a_new.Name].volume + model.parts[b_new.Name].volume == pytest.approx(270.0, rel=1e-9)
    for name, feat in (("A", a_new), ("B", b_new)):
        vol, centroid = volume_centroid(result.parts[name])
        assert model.parts[feat.Name].volume == pytest.approx(vol, rel=1e-9)
        assert model.parts[feat.Name].centroid == pytest.approx(centroid, abs=1e-9)
    assert model.grounded == [a_new.Name]
    assert grounded_joint_objects(asm)[0].ObjectToGround == a_new
    # every joint stays in the assembly's coordinate system: the GroundedJoint had left it with the
    # original part (removeObject takes what links to it along), and each recompute then warned that
    # its link went "out of the allowed scope"
    for j in joint_objects(asm) + grounded_joint_objects(asm):
        assert j.getParentGeoFeatureGroup() == asm, j.Name
    # the new parts are in the ConeJoints folder, which FreeCAD's assembly lists too: read once
    assert [o.Name for o, _, _ in movable_parts(asm)] == [a_new.Name, b_new.Name]

    # "Side" is re-pointed; "Contact"'s faces are gone: reported, attached with detached connectors.
    # Both keep their connectors where they were.
    for j in (side, contact):
        assert j.Reference1[0] == asm and all(s.startswith(a_new.Name + ".") for s in j.Reference1[1])
        assert all(s.startswith(b_new.Name + ".") for s in j.Reference2[1])
        for i, old in enumerate(jcs_before[j.Name], start=1):
            now = jcs_global(j, i)
            assert (now.Base - old.Base).Length < 1e-9 and now.Rotation.isSame(old.Rotation, 1e-9), (j.Name, i)
    assert not side.Detach1 and not side.Detach2 and contact.Detach1 and contact.Detach2
    repointed = {(r["joint"], r["reference"]) for r in out["repointed"]}
    assert repointed == {("Side", "Reference1"), ("Side", "Reference2"), ("GroundedJoint", "ObjectToGround")}
    missing = {(r["joint"], r["reference"]): r for r in out["not_repointed"]}
    assert set(missing) == {("Contact", "Reference1"), ("Contact", "Reference2")}
    assert missing[("Contact", "Reference1")]["elements"] == ["Face6"]
    assert before["Contact"]["Reference1"][1] == ["A.Face6", "A.Face6"]
    # FreeCAD's own solver takes the re-pointed assembly as it is: nothing moves
    ref = freecad_solve(doc, asm.Name)
    assert ref["code"] == 0 and ref["max_move_mm"] < 1e-9 and ref["max_residual_mm"] < 1e-9

    # one undo step restores everything
    doc.undo()
    assert snapshot(doc) == before
    assert {j.Name for j in joint_objects(asm)} == {"Side", "Contact"}


def test_second_design_replaces_the_previous_result(doc):
    asm = build_doc(doc)
    first = cone_joints.write_cone_joints(doc, asm, fake_result(["A", "B"]))
    a_new, b_new = first["parts"]["A"], first["parts"]["B"]
    # the next design names the replacements (they are the assembly's parts now)
    second_result = fake_result([a_new, b_new], "z", (1.5, 1.0, 1.2, 1.5))
    second = cone_joints.write_cone_joints(doc, asm, second_result)
    assert second["group"] == first["group"] and second["parts"] == {a_new: a_new, b_new: b_new}
    group = doc.getObject(second["group"])
    assert len(group.Group) == 2
    feat = doc.getObject(a_new)
    assert S.volume(shape_from_brep(feat.Shape.exportBrepToString())) == pytest.approx(
        S.volume(second_result.parts[a_new]), rel=1e-9)
    assert feat.SourcePart == doc.getObject("A") and list(feat.JointTypes) == ["z"]
    side = doc.getObject("Side")
    assert all(s.startswith(a_new + ".") for s in side.Reference1[1])
    assert {(r["joint"], r["reference"]) for r in second["repointed"]} == {("Side", "Reference1"),
                                                                          ("Side", "Reference2")}
    assert {(r["joint"], r["reference"]) for r in second["not_repointed"]} == {("Contact", "Reference1"),
                                                                              ("Contact", "Reference2")}
    assert read_assembly(doc, asm.Name, with_brep=False).grounded == [a_new]


def test_failed_write_changes_nothing(doc, monkeypatch):
    asm = build_doc(doc)
    before, undos = snapshot(doc), doc.UndoCount
    bad = fake_result(["A", "Nope"])
    with pytest.raises(ModelError, match="'Nope', which does not exist"):
        cone_joints.write_cone_joints(doc, asm, bad)
    assert snapshot(doc) == before and doc.UndoCount == undos

    def boom(*args):
        raise RuntimeError("boom")

    # a failure half-way through the transaction: everything done before it is undone
    monkeypatch.setattr(cone_joints, "_repoint_grounded", boom)
    with pytest.raises(ModelError, match="boom"):
        cone_joints.write_cone_joints(doc, asm, fake_result(["A", "B"]))
    assert snapshot(doc) == before and doc.UndoCount == undos
    assert doc.getObject("ConeJoints") is None
