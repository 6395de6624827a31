"""analyse_stability: result keys, assemblability over a sequence, tilt sweep, interlocking, support-free."""

import json
import math

import pytest

from freecad_cone.model import Assembly, ModelError, Part, Pose
from freecad_cone.motion import analyse_stability, from_polygons, from_shapes
from freecad_cone.motion import samples as sm
from freecad_cone.motion.shapes import brep_text

ISSUE_KEYS = {"equilibrium", "energy", "contacts", "parts", "tilt_angle_deg", "tilt_direction", "interlocking",
              "support_free", "time_ms"}


def stack_assembly():
    """Slab (grounded), box a on it, box b on a; BREP local, placements in the model."""
    def part(name, shape, t):
        return Part(name, name, Pose(t), brep=brep_text(shape.wrapped))

    return Assembly("Stack", parts={
        "slab": part("slab", sm.box(-50, -50, -10, 100, 100, 10), (0, 0, 0)),
        "a": part("a", sm.box(0, 0, 0, 20, 20, 20), (-10, -10, 0)),
        "b": part("b", sm.box(0, 0, 0, 10, 10, 10), (-5, -5, 20)),
    }, grounded=["slab"])


def test_result_dict_has_the_issue_keys_and_is_json():
    r = analyse_stability(stack_assembly(), tilt=True, friction=0.3, key="b", support_free=True)
    d = r.to_dict()
    assert ISSUE_KEYS <= set(d)
    json.dumps(d)
    assert d["equilibrium"] is True and d["contacts"] == 2 and d["support_free"] is True
    assert set(d["parts"]) == {"slab", "a", "b"}
    assert set(d["parts"]["a"]) >= {"movable", "disassembly_cone_deg", "assemblable"}
    assert d["interlocking"] is False  # with b held, a slides off the slab
    assert d["time_ms"] > 0
    assert "equilibrium: yes" in r.summary()


def test_the_assemblys_mates_are_named_as_not_holding_the_parts():
    """FreeCAD assemblies position parts with Fixed joints; the statics judge the parts as blocks
    on their contacts and say so: b on a's edge falls although a Fixed joint "holds" it."""
    from dataclasses import replace

    from freecad_cone.model import Joint

    asm = stack_assembly()
    asm.parts["b"] = replace(asm.parts["b"], placement=Pose((8, -5, 20)))  # its centroid beyond a's edge
    plain = analyse_stability(asm)
    assert plain.notes == [] and "note:" not in plain.summary()
    mated = replace(asm, joints=[Joint("Fix", "Fixed", "a", "b"), Joint("Fix001", "Fixed", "slab", "a"),
                                 Joint("Hinge", "Revolute", "slab", "a")])
    r = analyse_stability(mated)
    note = ("the assembly's 3 joint(s) (Fixed 2, Revolute 1) place the parts but do not hold them here: "
            "each part stands or falls on its contacts")
    assert r.notes == [note] and f"note: {note}" in r.summary() and r.to_dict()["notes"] == [note]
    assert r.equilibrium is False and r.relative_energy == pytest.approx(plain.relative_energy, rel=1e-9)


def test_sequence_sets_the_disassembly_cones():
    asm = stack_assembly()
    r = analyse_stability(asm)  # default: the assembly's order slab, a, b
    assert [r.parts[n].disassembly_cone_deg for n in ("slab", "a", "b")] == pytest.approx([180, 90, 90])
    assert r.parts["b"].disassembly_axis == pytest.approx([0, 0, 1])
    r = analyse_stability(asm, sequence=["b", "a", "slab"])
    assert r.sequence == ["b", "a", "slab"]
    assert r.parts["b"].disassembly_cone_deg == 180.0
    assert r.parts["a"].disassembly_axis == pytest.approx([0, 0, -1])  # a leaves b downwards
    assert r.parts["slab"].disassembly_cone_deg == pytest.approx(90.0)
    with pytest.raises(ModelError, match="not in the assembly"):
        analyse_stability(asm, sequence=["x"])


def test_a_partial_sequence_puts_unlisted_grounded_parts_first_and_a_repeated_part_is_refused():
    from freecad_cone.motion.structure import complete_sequence

    names, grounded = ["a", "slab", "b", "c"], ["slab"]
    assert complete_sequence(names, grounded, ["b"]) == ["slab", "b", "a", "c"]
    assert complete_sequence(names, grounded, []) == ["slab", "a", "b", "c"]
    assert complete_sequence(names, grounded, ["slab", "c", "a", "b"]) == ["slab", "c", "a", "b"]
    with pytest.raises(ModelError, match="names b more than once"):
        complete_sequence(names, grounded, ["b", "a", "b"])
    assert complete_sequence(names, grounded, ["a", "slab"]) == ["a", "slab", "b", "c"]  # as listed
    # on the stack: b alone listed, the grounded slab still first (it went last, taking b's floor)
    r = analyse_stability(stack_assembly(), sequence=["b"])
    assert r.sequence == ["slab", "b", "a"]
    assert r.parts["b"].disassembly_cone_deg == pytest.approx(180.0)  # b touches only a, not yet placed
    assert r.parts["a"].disassembly_cone_deg == pytest.approx(0.0, abs=1e-6)  # held between slab and b
    # no sequence: the grounded part first, wherever the document lists it (a's cone is then from the slab)
    asm = stack_assembly()
    later = Assembly("Stack", parts={k: asm.parts[k] for k in ("a", "b", "slab")}, grounded=["slab"])
    r = analyse_stability(later)
    assert r.sequence == ["slab", "a", "b"] and r.parts["a"].disassembly_cone_deg == pytest.approx(90.0)


@pytest.mark.parametrize("mu", [-0.1, math.nan, math.inf])
def test_a_bad_friction_coefficient_is_refused(mu):
    with pytest.raises(ModelError, match="friction coefficient must be a non-negative number"):
        analyse_stability(stack_assembly(), friction=mu)


def test_assemblability_against_alpha():
    a, b = sm.cone_joint(slope_deg=50.0)
    cone = from_shapes([("base", a), ("top", b)], grounded=["base"])
    assert analyse_stability(cone, alpha_deg=5).parts["top"].assemblable
    assert not analyse_stability(cone, alpha_deg=45).parts["top"].assemblable
    a, b = sm.mortise_tenon()
    mt = from_shapes([("base", a), ("top", b)], grounded=["base"])
    p = analyse_stability(mt, alpha_deg=5).parts["top"]
    assert (p.disassembly_cone_deg, p.assemblable, p.removable) == (0.0, False, True)
    assert analyse_stability(mt, alpha_deg=None).parts["top"].assemblable


def test_tilt_sweep_finds_the_weakest_azimuth_of_the_friction_pyramid():
    """A cube with μ = 0.3 on a slab. The 8-sided inscribed pyramid (generators along x, y and the
    diagonals) has the radial function μ cos(π/8)/cos(φ − π/8) for φ within 45° of a generator;
    of 24 azimuths (15° apart) the worst are 15° from a generator: μ_eff = 0.3 cos 22.5°/cos 7.5°."""
    st = from_shapes([("slab", sm.box(-50, -50, -10, 100, 100, 10)), ("cube", sm.box(-5, -5, 0, 10, 10, 10))],
                     grounded=["slab"])
    r = analyse_stability(st, friction=0.3, tilt=True)
    mu_eff = 0.3 * math.cos(math.pi / 8) / math.cos(math.radians(7.5))
    assert r.tilt_angle_deg == pytest.approx(math.degrees(math.atan(mu_eff)), abs=0.02)
    assert abs(r.tilt_direction[2]) < 1e-9 and math.hypot(*r.tilt_direction) == pytest.approx(1.0)
    assert analyse_stability(st, tilt=True).tilt_angle_deg == 0.0  # frictionless
    assert len(r.tilt_per_axis) == 24


@pytest.mark.parametrize("dovetail,grounded,expected", [(True, ["base"], True), (True, [], True),
                                                        (False, ["base"], False)])
def test_single_key_interlocking(dovetail, grounded, expected):
    """A slider in a groove along y, locked by a pin through it into the base. Dovetailed, the
    slider cannot lift, the pin stops it along y: held pin ⇒ nothing else moves. In a straight
    slot the slider lifts off along the pin."""
    base, slider, pin = sm.dovetail_pin(dovetail)
    st = from_shapes([("base", base), ("slider", slider), ("pin", pin)], grounded=grounded)
    assert len(st.contacts) == 12
    r = analyse_stability(st, key="pin")
    assert r.interlocking is expected and r.key_removable
    assert r.parts["pin"].disassembly_cone_deg == 0.0  # the pin leaves along +z only
    if dovetail:
        r = analyse_stability(st, key="slider")
        assert r.interlocking is False and r.key_removable is False
    with pytest.raises(ModelError, match="key 'nope'"):
        analyse_stability(st, key="nope")


def counterweight():
    st = from_polygons({"S": sm.rectangle(-3, -1, 3, 1), "C": sm.rectangle(-1.5, 0, 4, 1),
                        "W": sm.rectangle(-1.5, 1, 1, 3)}, grounded=["S"])
    return st


def test_support_free_needs_every_stage_in_equilibrium():
    """C alone overhangs the support (centroid 0.5 beyond the edge at 0); with W (area 3,
    centroid −1) the pair's centroid is (2 − 3)/7 < 0: stable once complete."""
    r = analyse_stability(counterweight(), planar=True, support_free=True)
    assert r.equilibrium and r.support_free is False and r.unsupported_stages == ["C"]
    r = analyse_stability(counterweight(), planar=True, support_free=True, sequence=["S", "W", "C"])
    assert r.unsupported_stages == ["W"]  # W first has nothing under it
    tower = from_polygons(sm.leaning_stack_polygons(4, 0.19), grounded=["c0"])
    assert analyse_stability(tower, planar=True, support_free=True).support_free is True


def test_planar_auto():
    st = counterweight()
    assert analyse_stability(st, planar="auto").planar is True
    assert analyse_stability(st, planar="auto", tilt=True).planar is False  # the sweep tilts out of plane
    assert analyse_stability(st, planar="auto", tilt_axis=(0, 1, 0)).planar is True
    with pytest.raises(ModelError, match="no planar analysis: the tilt axis is not the prism axis"):
        analyse_stability(st, planar=True, tilt_axis=(1, 0, 0))
    with pytest.raises(ModelError, match="no planar analysis: gravity is not in their plane"):
        analyse_stability(st, planar=True, gravity=(0, -1, -1))
    swept = analyse_stability(st, planar=True, tilt=True)  # asked for: the sweep is about the prism axis
    assert swept.planar is True and abs(abs(swept.tilt_axis[1]) - 1) < 1e-9
    assert swept.tilt_angle_deg == pytest.approx(analyse_stability(st, planar="auto", tilt_axis=(0, 1, 0))
                                                 .tilt_angle_deg)
    note = analyse_stability(st, planar="auto", gravity=(0, -1, -1)).planar_note
    assert note == "the parts are prisms along 0, 1, 0, but gravity is not in their plane"


def test_planar_auto_keeps_a_3d_assembly_whose_contact_normals_share_a_plane_in_3d():
    """A post under a beam twice its depth with a block on the beam's end face: every contact
    normal lies in the x-z plane, but the parts are no prisms of one thickness, so planar="auto"
    must analyse it in 3D (until session 7 it took the contacts' axis and analysed one plane)."""
    shapes = [("ground", sm.box(-10, -10, -5, 40, 30, 5)), ("post", sm.box(0, 0, 0, 6, 6, 12)),
              ("beam", sm.box(0, -3, 12, 16, 12, 6)), ("end", sm.box(16, 0, 13, 5, 6, 4))]
    r = analyse_stability(from_shapes(shapes, grounded=["ground"]), planar="auto")
    assert not r.planar
    slab = [("a", sm.box(0, 0, 0, 20, 10, 5)), ("b", sm.box(5, 0, 5, 10, 10, 5)), ("c", sm.box(15, 0, 6, 5, 10, 3))]
    assert analyse_stability(from_shapes(slab, grounded=["a"]), planar="auto").planar
