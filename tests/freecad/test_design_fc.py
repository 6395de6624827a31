"""The whole design path inside FreeCAD: read the document, design, write the ConeJoints group,
read it back (the reader sees the new solids) and undo."""

import FreeCAD as App

from freecad_cone.fc import cone_joints, samples
from freecad_cone.fc.reader import read_assembly
from freecad_cone.motion import analyse_stability


def test_run_design_writes_stable_cone_joint_parts():
    doc = samples.leaning_pair_document("design_fc")
    try:
        before = read_assembly(doc, "Assembly", with_brep=True)
        assert analyse_stability(before, alpha_deg=5.0).equilibrium is False
        count = len(doc.Objects)

        d = cone_joints.run_design(doc, "Assembly", alpha_deg=5.0)
        assert d["equilibrium_before"] is False and d["equilibrium_after"] is True
        assert len(d["joints"]) == 2
        group = doc.getObject(d["written"]["group"])
        assert group is not None and len(group.Group) == 3
        for feat in group.Group:
            assert feat.Shape.isValid() and feat.Label.endswith("(cone)")
            assert feat.SourcePart is not None and not feat.SourcePart.Visibility

        # the document now stands: the reader picks up the new solids, the stability analysis agrees
        after = read_assembly(doc, "Assembly", with_brep=True)
        assert sorted(p.label for p in after.parts.values()) == ["c0 (cone)", "c1 (cone)", "c2 (cone)"]
        res = analyse_stability(after, alpha_deg=5.0)
        assert res.equilibrium is True
        assert all(p.assemblable for n, p in res.parts.items() if not p.grounded)
        # FreeCAD's Shape.Volume is 1e-4..1e-3 off on B-spline faces: OCC's adaptive integration on the BREP
        from freecad_cone.design.solids import volume
        from freecad_cone.motion.shapes import shape_from_brep

        total = sum(volume(shape_from_brep(p.brep)) for p in after.parts.values())
        assert abs(total - 1500.0) < 1e-6 * 1500.0
        assert after.grounded  # the grounded part's replacement is grounded

        doc.undo()
        assert len(doc.Objects) == count
        assert sorted(p.label for p in read_assembly(doc, "Assembly").parts.values()) == ["c0", "c1", "c2"]
    finally:
        App.closeDocument(doc.Name)


def test_run_design_writes_a_3d_z_type_patch_joint():
    """3D inside FreeCAD: a box overhanging its support diagonally, designed with joint_type="z":
    both new parts carry the patch-z joint (type, axis and heights in JointParams), the document
    stands afterwards, volumes are conserved, and undo restores it."""
    import json

    from freecad_cone.design.solids import volume
    from freecad_cone.fc import build
    from freecad_cone.motion.shapes import shape_from_brep

    doc = App.newDocument("design_z3d")
    try:
        doc.UndoMode = 1
        doc.openTransaction("build")
        asm = build.new_assembly(doc, "Assembly")
        g = build.add_box(asm, "g", 20.0, 20.0, 10.0)
        build.add_box(asm, "a", 20.0, 20.0, 10.0, App.Placement(App.Vector(10.8, 10.8, 10.0), App.Rotation()))
        build.ground(asm, g)
        doc.commitTransaction()
        count = len(doc.Objects)

        d = cone_joints.run_design(doc, "Assembly", alpha_deg=5.0, joint_type="z")
        assert d["equilibrium_before"] is False and d["equilibrium_after"] is True and d["assemblable_after"]
        (j,) = d["joints"]
        assert j["type"] == "patch-z" and j["params"]["axis"] in (0, 1)
        group = doc.getObject(d["written"]["group"])
        feats = {f.Label: f for f in group.Group}
        assert sorted(feats) == ["a (cone)", "g (cone)"]
        for f in feats.values():
            assert f.Shape.isValid() and list(f.JointTypes) == ["patch-z"]
            (p,) = json.loads(f.JointParams)
            assert p["type"] == "patch-z" and {"h1", "h2", "axis"} <= set(p["params"])

        after = read_assembly(doc, "Assembly", with_brep=True)
        res = analyse_stability(after, alpha_deg=5.0)
        assert res.equilibrium is True
        assert all(p.assemblable for p in res.parts.values() if not p.grounded)
        total = sum(volume(shape_from_brep(p.brep)) for p in after.parts.values())
        assert abs(total - 8000.0) < 1e-6 * 8000.0

        doc.undo()
        assert len(doc.Objects) == count
    finally:
        App.closeDocument(doc.Name)


class EscAfter:
    """FreeCAD's progress indicator as a user who presses Esc before its ``n``-th call (a step or
    a heartbeat between steps)."""

    def __init__(self, n: int):
        self.n, self.steps, self.stopped = n, 0, False

    def start(self, text, total):
        self.text = text

    def next(self, can_abort=False):
        self.steps += 1
        if can_abort and self.steps == self.n:
            raise App.Base.FreeCADAbort("aborted by the user")

    def stop(self):
        self.stopped = True


def test_a_design_cancelled_from_the_progress_bar_leaves_the_document_as_it_was():
    """Esc at the bar's 4th call (after the parts as they are, the kinematic design and its
    first start: the first joint built, or a heartbeat while it builds): FreeCADAbort reaches
    the caller, the bar is stopped, and the document has the same objects, placements and undo
    steps as before."""
    import pytest

    from freecad_cone.fc.progress import freecad_progress, is_abort

    doc = samples.leaning_pair_document("design_cancel_fc")
    try:
        names = sorted(o.Name for o in doc.Objects)
        undo = list(doc.UndoNames)
        placed = {o.Name: o.Placement for o in doc.Objects if hasattr(o, "Placement")}
        esc = EscAfter(4)
        with pytest.raises(App.Base.FreeCADAbort) as caught:
            with freecad_progress("Designing cone joints", indicator=esc) as step:
                cone_joints.run_design(doc, "Assembly", alpha_deg=5.0, progress=step)
        assert is_abort(caught.value) and esc.stopped and esc.steps == 4
        assert sorted(o.Name for o in doc.Objects) == names and list(doc.UndoNames) == undo
        assert all(doc.getObject(n).Placement.isSame(p, 1e-12) for n, p in placed.items())
        assert not any(o.Label.startswith("ConeJoints") for o in doc.Objects)
    finally:
        App.closeDocument(doc.Name)


def test_the_panel_commands_without_a_gui(doc, monkeypatch):
    """Headless (no task panel): Cone_Design designs with the CLI's defaults in one undo step;
    Cone_ExportStep, which needs a folder, says so and changes nothing."""
    import importlib

    from freecad_cone.fc.gui import commands_package

    messages = []
    monkeypatch.setattr(App.Console, "PrintError", lambda text: messages.append(text))
    samples.leaning_pair(doc)
    doc.recompute()
    doc.UndoMode = 1
    App.setActiveDocument(doc.Name)
    package = commands_package().__name__
    names = sorted(o.Name for o in doc.Objects)
    importlib.import_module(f"{package}.export_step").Command().Activated()
    assert sorted(o.Name for o in doc.Objects) == names
    assert any("Export STEP parts needs a folder" in m for m in messages), messages
    importlib.import_module(f"{package}.design_cone_joints").Command().Activated()
    group = next(o for o in doc.Objects if o.Label.startswith("ConeJoints"))
    assert len(group.Group) == 3 and not messages[1:], messages
    doc.undo()
    assert sorted(o.Name for o in doc.Objects) == names
