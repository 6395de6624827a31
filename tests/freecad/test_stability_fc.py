"""The "Stability analysis" command (commands/stability_report.py) on real FreeCAD documents.

The command object is the one the workbench registers (loaded as freecad_cone_commands, as
freecad_cone.fc.gui does); ``Activated`` is what the menu entry calls.
"""

import importlib
import json

import FreeCAD as App
import Part
import pytest

from freecad_cone.errors import ModelError
from freecad_cone.fc import build, samples
from freecad_cone.fc.gui import commands_package

BOX = (20.0, 30.0, 40.0)  # the loose box on the slab: length (x), width (y), height (z)


@pytest.fixture
def command():
    return importlib.import_module(f"{commands_package().__name__}.stability_report").Command()


def _activate(command, doc):
    App.setActiveDocument(doc.Name)
    command.Activated()


def _box_on_slab(doc):
    asm = build.new_assembly(doc)
    slab = build.add_box(asm, "Slab", 100.0, 100.0, 10.0, App.Placement(App.Vector(-50, -50, 0), App.Rotation()))
    build.add_box(asm, "Box", *BOX, App.Placement(App.Vector(-10, -15, 10), App.Rotation()))
    build.ground(asm, slab)
    doc.recompute()
    return asm


def _added(doc, before):
    return [o for o in doc.Objects if o.Name not in before]


def test_box_on_grounded_slab(doc, command):
    _box_on_slab(doc)
    before = {o.Name for o in doc.Objects}
    _activate(command, doc)
    added = _added(doc, before)
    assert sorted(o.Name for o in added) == ["StabilityContacts", "StabilityReport"]
    rep = doc.getObject("StabilityReport")
    assert rep.Equilibrium is True and rep.Energy == 0.0
    assert rep.Contacts == 1
    assert rep.Analysis == "3D"  # planar="auto": one contact fixes no prism axis
    # frictionless (the command's default): any tilt lets the box slide off
    assert rep.TiltAngle == 0.0
    parts = json.loads(rep.Parts)
    # a planar contact leaves the half-space above it: the largest cone has a 90° half-angle
    # about +z; the slab comes first in the sequence, nothing holds it: the whole sphere
    assert parts["Box"]["disassembly_cone_deg"] == pytest.approx(90.0, abs=1e-6)
    assert parts["Box"]["disassembly_axis"] == pytest.approx([0, 0, 1], abs=1e-6)
    assert parts["Box"]["assemblable"] and not parts["Box"]["movable"]
    assert parts["Slab"]["grounded"] and parts["Slab"]["disassembly_cone_deg"] == pytest.approx(180.0)
    data = json.loads(rep.Json)
    assert data["equilibrium"] is True and data["contacts"] == 1 and data["energy_force"] == 0.0
    assert data["analysis"] == "3D" and data["planar"] is False and data["planar_requested"] == "auto"
    # the contact polygon is the box's footprint on the slab's top face
    (wire,) = doc.getObject("StabilityContacts").Shape.Wires
    assert Part.Face(wire).Area == pytest.approx(BOX[0] * BOX[1], rel=1e-9)
    bb = wire.BoundBox
    assert (bb.XMin, bb.XMax, bb.YMin, bb.YMax, bb.ZMin, bb.ZMax) == pytest.approx((-10, 10, -15, 15, 10, 10), abs=1e-6)


def test_prisms_along_one_axis_record_the_mode(doc, command):
    """Boxes of one depth along y whose contacts (z and x) fix that axis: prisms along y. The command
    asks for planar="auto" with its tilt sweep, which tilts out of their plane: 3D, and the report
    says so and why; without the sweep "auto" analyses them in the plane."""
    from freecad_cone.fc.reader import read_assembly
    from freecad_cone.motion import analyse_stability

    asm = build.new_assembly(doc)
    slab = build.add_box(asm, "Slab", 60.0, 5.0, 10.0, App.Placement(App.Vector(0, 0, -10), App.Rotation()))
    build.add_box(asm, "Wall", 10.0, 5.0, 30.0, App.Placement(App.Vector(0, 0, 0), App.Rotation()))
    build.add_box(asm, "Block", 20.0, 5.0, 10.0, App.Placement(App.Vector(10, 0, 0), App.Rotation()))
    build.ground(asm, slab)
    doc.recompute()
    _activate(command, doc)
    rep = doc.getObject("StabilityReport")
    assert rep is not None and rep.Contacts == 3 and rep.Analysis == "3D"
    data = json.loads(rep.Json)
    assert data["prism_axis"] == pytest.approx([0, 1, 0], abs=1e-9)
    assert data["planar_requested"] == "auto" and "tilt sweep" in data["planar_note"]
    res = analyse_stability(read_assembly(doc, asm.Name, with_brep=True), planar="auto")
    assert res.planar and res.equilibrium
    assert res.summary().splitlines()[0] == "analysis: planar, 3 DOF per part (prism axis 0, 1, 0)"


# samples.leaning_pair: three 10 mm cubes (5 mm deep), each shifted by `offset` along x. The two
# upper ones stand while the centroid of everything above each contact is over it: the top one
# needs offset ≤ 5, the upper pair (centroid at 1.5 offset + 5 above the base's right edge at 10)
# offset ≤ 10/3.
LIMIT = 10.0 / 3.0


@pytest.mark.parametrize("offset", [0.97 * LIMIT, 1.03 * LIMIT])
def test_leaning_stack(doc, command, offset):
    samples.leaning_pair(doc, offset=offset)
    doc.recompute()
    stable = offset < LIMIT
    _activate(command, doc)
    rep = doc.getObject("StabilityReport")
    assert rep is not None
    assert rep.Contacts == 2
    data = json.loads(rep.Json)
    # contact normals all along z fix no prism axis, the equal slabs do (y), as design finds it; the
    # command's tilt sweep tilts out of their plane: 3D
    assert rep.Analysis == "3D" and data["prism_axis"] == pytest.approx([0, 1, 0], abs=1e-9)
    assert "tilt sweep" in data["planar_note"]
    assert rep.Equilibrium is stable
    if stable:
        assert rep.Energy == 0.0
    else:
        assert rep.Energy > 0 and data["energy_force"] == pytest.approx(rep.Energy, rel=1e-6)
    parts = json.loads(rep.Parts)
    for name in ("c1", "c2"):  # the upper pair topples together about the base's edge
        assert parts[name]["movable"] is not stable
        assert parts[name]["disassembly_cone_deg"] == pytest.approx(90.0, abs=1e-6)
    assert not parts["c0"]["movable"]
    # each contact is the overlap of two 10 × 5 faces shifted by `offset`
    wires = doc.getObject("StabilityContacts").Shape.Wires
    assert sorted(Part.Face(w).Area for w in wires) == pytest.approx([(10.0 - offset) * 5.0] * 2, rel=1e-9)


def test_part_without_shape_leaves_the_document_unchanged(doc, command):
    asm = _box_on_slab(doc)
    asm.newObject("Part::Feature", "Hollow")  # a part with no solid at all (a null shape)
    doc.recompute()
    names = [o.Name for o in doc.Objects]
    with pytest.raises(ModelError, match="part 'Hollow' has no shape"):
        command.run(doc, asm)
    assert [o.Name for o in doc.Objects] == names
    _activate(command, doc)  # the menu entry: reports the error instead of raising
    assert [o.Name for o in doc.Objects] == names
    assert doc.getObject("StabilityReport") is None


def test_assembly_without_parts_is_a_clear_error(doc, command):
    asm = build.new_assembly(doc)
    doc.recompute()
    names = [o.Name for o in doc.Objects]
    try:
        with pytest.raises(ModelError):
            command.run(doc, asm)
    finally:
        assert [o.Name for o in doc.Objects] == names
