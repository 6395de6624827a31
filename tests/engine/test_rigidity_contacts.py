"""Contacts between parts as springs: glued blocks against one block, a box on a slab, a peg in a hole."""

import numpy as np
import pytest

from freecad_cone.model import Assembly, Part, Pose
from freecad_cone.rigidity.analysis import analyse_rigidity
from freecad_cone.rigidity.builders import brep_text, linkage_assembly
from freecad_cone.rigidity.materials import DEFAULT_MATERIAL


def box(name, lx, ly, lz, at=(0, 0, 0)):
    import cadquery as cq

    return Part(name, name, Pose(at), brep=brep_text(cq.Workplane().box(lx, ly, lz, centered=False)))


H = 2.5


@pytest.fixture(scope="module")
def glued():
    one = analyse_rigidity(Assembly("One", parts={"AB": box("AB", 80, 10, 10)}), element_size=H, modes=1)
    two = Assembly("Two", parts={"A": box("A", 40, 10, 10), "B": box("B", 40, 10, 10, (40, 0, 0))})
    default = DEFAULT_MATERIAL.E / H  # N/mm³, the default normal contact stiffness
    runs = {f: analyse_rigidity(two, element_size=H, modes=1, contact_stiffness=f * default) for f in (0.1, 1, 100)}
    return one, runs, default


def test_glued_blocks_approach_one_block_as_the_contact_stiffens(glued):
    one, runs, default = glued
    assert one.rigid and one.lambda1_mass > 0
    ratio = {f: r.lambda1_mass / one.lambda1_mass for f, r in runs.items()}
    for r in runs.values():
        # the springs resist no rigid motion of the pair: still 6 rigid-body modes, no mechanism
        assert r.rigid and r.rigid_body_modes == 6 and r.n_mechanisms == 0
        (c,) = r.contacts
        assert c["kind"] == "planar" and c["area"] == pytest.approx(100.0) and c["springs"] >= 9
        assert abs(c["normal"][0]) == pytest.approx(1.0)
    f = sorted(ratio)
    assert all(ratio[a] < ratio[b] for a, b in zip(f, f[1:]))  # stiffer contact, stiffer assembly
    assert ratio[0.1] < 0.7  # a soft contact is the weak link of the bending mode across it
    assert 0.85 < ratio[1] < 1.0
    assert 0.98 < ratio[100] < 1.01  # glued: the single block's first bending frequency within 2 %
    assert runs[1].contacts[0]["total_normal_stiffness_N_per_mm"] == pytest.approx(100.0 * default)


def test_contact_springs_off_unlike_a_joint_leave_the_blocks_apart(glued):
    two = Assembly("Two", parts={"A": box("A", 40, 10, 10), "B": box("B", 40, 10, 10, (40, 0, 0))})
    r = analyse_rigidity(two, element_size=H, modes=1, contacts=False)
    # the six relative motions, one of them counted trivial (B spins on its square section's axis)
    assert not r.rigid and r.n_mechanisms + r.trivial_modes == 6 and r.contacts == []


def slab_and_box():
    return Assembly("Rest", parts={"Slab": box("Slab", 60, 40, 5), "Box": box("Box", 30, 20, 10, (10, 8, 5))},
                    grounded=["Slab"])


def test_box_on_a_grounded_slab_is_held_by_its_contact_only():
    a = slab_and_box()
    on = analyse_rigidity(a, element_size=3.0, modes=1)
    off = analyse_rigidity(a, element_size=3.0, modes=1, contacts=False)
    assert on.rigid and on.n_mechanisms == 0 and on.lambda1 > 0 and on.lambda1_mass > 0
    assert on.rigid_body_modes == 0  # grounded
    (c,) = on.contacts
    assert set(c["parts"]) == {"Slab", "Box"} and c["area"] == pytest.approx(600.0)
    assert not off.rigid and off.n_mechanisms == 6 and off.moving_parts == ["Box"]
    assert off.lambda1 == 0.0
    # frictionless (no tangential springs): the box slides in x and y and spins about the normal
    slip = analyse_rigidity(a, element_size=3.0, modes=1, contact_tangential=0.0)
    assert slip.n_mechanisms == 3
    for mode in slip.zero_modes:
        (m,) = mode
        assert abs(m["velocity"][2]) < 1e-8
        assert abs(m["angular_velocity"][0]) < 1e-8 and abs(m["angular_velocity"][1]) < 1e-8
    # sliding is the weak direction of a friction contact: softer than pressing it
    assert on.lambda1_substructure < analyse_rigidity(a, element_size=3.0, modes=1,
                                                      contact_tangential=1.0).lambda1_substructure


def test_peg_in_a_hole_curved_contact():
    import cadquery as cq

    block = cq.Workplane().box(40, 40, 20).faces(">Z").workplane().hole(10)
    peg = cq.Workplane().circle(5).extrude(30).translate((0, 0, -10))
    a = Assembly("Peg", parts={"Block": Part("Block", "Block", Pose(), brep=brep_text(block)),
                               "Peg": Part("Peg", "Peg", Pose(), brep=brep_text(peg))}, grounded=["Block"])
    held = analyse_rigidity(a, element_size=2.5, modes=1)
    (c,) = held.contacts
    assert c["kind"] == "curved" and c["area"] == pytest.approx(2 * np.pi * 5 * 20, rel=0.02)
    assert held.rigid and held.lambda1 > 0
    slip = analyse_rigidity(a, element_size=2.5, modes=1, contact_tangential=0.0)
    # frictionless: the peg slides along its axis (a mechanism) and spins on it (trivial: nothing else moves)
    assert slip.n_mechanisms == 1 and slip.trivial_modes == 1
    (m,) = slip.zero_modes[0]
    v = np.array(m["velocity"])
    assert abs(v[2]) == pytest.approx(1.0, abs=1e-6) and np.linalg.norm(v[:2]) < 1e-6


def test_contacts_at_joints_are_left_to_the_joints():
    # a four-bar's bars touch face to face at their revolute joints: no contact springs, still one mechanism
    four = linkage_assembly([(0, 0, 0), (100, 0, 0), (100, 100, 0), (0, 100, 0)], [[0, 1], [1, 2], [2, 3], [3, 0]])
    r = analyse_rigidity(four, element_size=5.0, modes=1)
    assert r.contacts == [] and r.n_mechanisms == 1
    # three bars on one pin: bars 1 and 2 are each joined to bar 0, not to each other, and touch around
    # the pin: that contact is the pin's bearing, so both still turn freely
    star = linkage_assembly([(0, 0, 0), (100, 0, 0), (0, 100, 0), (-80, -60, 0)], [[0, 1], [0, 2], [0, 3]])
    r = analyse_rigidity(star, element_size=5.0, modes=1)
    assert r.contacts == [] and r.n_mechanisms == 2
    assert any("bearing of joint" in s["reason"] and set(s["parts"]) == {"Bar1", "Bar2"} for s in r.skipped_contacts)
