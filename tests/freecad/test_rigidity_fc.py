"""The "Rigidity report" command on real FreeCAD documents: what it computes and what it adds."""

import importlib.util
import json
import os
import sys

import FreeCAD as App
import pytest

from freecad_cone.fc import build, samples
from freecad_cone.fc.reader import read_assembly
from freecad_cone.rigidity import analyse_rigidity

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _command():
    """The command object the workbench registers (commands/ loaded as freecad_cone.fc.gui loads it,
    without FreeCADGui)."""
    name = "freecad_cone_commands"
    if name not in sys.modules:
        folder = os.path.join(REPO, "commands")
        spec = importlib.util.spec_from_file_location(name, os.path.join(folder, "__init__.py"),
                                                      submodule_search_locations=[folder])
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return importlib.import_module(f"{name}.rigidity_report").Command()


def braced_four_bar(doc):
    """The sample four-bar with a fifth bar from the rocker's base to the crank's tip: two triangles."""
    asm = samples.four_bar(doc)
    ground, crank, rocker = doc.getObject("Ground"), doc.getObject("Crank"), doc.getObject("Rocker")
    p1 = (ground.Length.Value, 0.0)
    tip = crank.Placement.multVec(App.Vector(crank.Length.Value, 0, 0))
    brace = samples._bar(asm, "Brace", p1, (tip.x, tip.y), 10.0)
    samples._pivot(asm, rocker, brace, True, True, "PivotRockerBrace")
    samples._pivot(asm, crank, brace, False, False, "PivotCrankBrace")
    doc.recompute()
    return asm


def _report(doc):
    reps = [o for o in doc.Objects if o.Name.startswith("RigidityReport")]
    assert len(reps) == 1
    return reps[0]


def test_four_bar_report_is_flexible_with_one_mechanism(doc):
    asm = samples.four_bar(doc)
    _command().run(doc, asm)
    rep = _report(doc)
    assert rep.Rigid is False and rep.MechanismModes == 1
    assert rep.Lambda1 == 0.0 and rep.Lambda1Mass == 0.0 and rep.Lambda1Substructure > 0
    assert json.loads(rep.MovingParts) == ["Coupler", "Crank", "Rocker"]  # Ground is grounded
    d = json.loads(rep.Json)
    assert d["rigid"] is False and len(d["zero_modes"]) == 1 and d["rigid_body_modes"] == 0
    assert d["contacts"] == []  # every pair of bars that touch is joined
    # the same numbers as the engine on the document read directly (the command adds nothing of its own)
    again = analyse_rigidity(read_assembly(doc, asm.Name, with_brep=True))
    assert again.n_mechanisms == 1
    assert rep.Lambda1Substructure == pytest.approx(again.lambda1_substructure, rel=1e-9)
    # one motion arrow per moving part, the worst-load arrows and the deformed preview
    assert len(doc.getObject("RigidityMotion").Shape.Solids) == 3
    assert doc.getObject("RigidityWorstLoad").Shape.Edges
    assert doc.getObject("RigidityDeformed").Mesh.CountFacets > 0


def test_braced_four_bar_report_is_rigid(doc):
    asm = braced_four_bar(doc)
    _command().run(doc, asm)
    rep = _report(doc)
    assert rep.Rigid is True and rep.MechanismModes == 0 and json.loads(rep.MovingParts) == []
    assert rep.Lambda1 > 0 and rep.Lambda1Mass > 0
    assert rep.Lambda1 == pytest.approx(rep.Lambda1Substructure)
    d = json.loads(rep.Json)
    assert d["n_parts"] == 5 and d["n_joints"] == 6 and d["eigenvalues"][0] == pytest.approx(rep.Lambda1)
    assert doc.getObject("RigidityMotion") is None  # nothing moves


def test_box_resting_on_a_grounded_box_is_held_by_the_contact(doc):
    asm = build.new_assembly(doc)
    base = build.add_box(asm, "Base", 60.0, 40.0, 5.0)
    build.add_box(asm, "Top", 30.0, 20.0, 10.0, App.Placement(App.Vector(10, 8, 5), App.Rotation()))
    build.ground(asm, base)
    doc.recompute()
    _command().run(doc, asm)
    rep = _report(doc)
    d = json.loads(rep.Json)
    assert rep.Rigid is True and rep.MechanismModes == 0 and rep.Lambda1 > 0
    (c,) = d["contacts"]
    assert set(c["parts"]) == {"Base", "Top"} and c["area"] == pytest.approx(600.0)
    free = analyse_rigidity(read_assembly(doc, asm.Name, with_brep=True), contacts=False)
    assert not free.rigid and free.n_mechanisms == 6
