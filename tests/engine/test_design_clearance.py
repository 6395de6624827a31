"""Clearance for printed/milled cone joints (issue 6, export-step --clearance): B inset by the gap."""

import functools
import math

import numpy as np
import pytest
from OCP.BRep import BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace

from freecad_cone.design import clearance as C
from freecad_cone.design import solids as S
from freecad_cone.design.profiles import BicubicPatch, PlanarProfile, inscribed_rectangle, inset_rectangle

X, Y, Z = np.eye(3)
T = 3.0  # thickness of the planar joints along y


def planar_pair(kind, params):
    A, B = S.box((0, 0, -4), (10, T, 4)), S.box((0, 0, 0), (10, T, 5))
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, kind, params)
    tool, _ = S.planar_joint_tool(p, S.fuse(A, B))
    res = S.split_union(A, B, tool)
    assert S.check_split(res, A, B).ok
    return p, res.part_a, res.part_b


def c1_planar_pair():
    """The n-type pair with a double knot inserted in the joint surface: the same geometry, but only
    C1 as a B-spline (as the engine's realised joints can be)."""
    A, B = S.box((0, 0, -4), (10, T, 4)), S.box((0, 0, 0), (10, T, 5))
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (2.0, 1.5, 2.0))
    _, surf = S.planar_joint_tool(p, S.fuse(A, B))
    c1 = surf.Copy()
    c1.InsertUKnot(3.7, 2, 1e-9)  # not one of its knots (those are simple)
    res = S.split_union(A, B, BRepBuilderAPI_MakeFace(c1, 1e-7).Face())
    assert S.check_split(res, A, B).ok
    return p, res.part_a, res.part_b


def patch_pair(h):
    A, B = S.box((0, 0, -4), (10, 8, 4)), S.box((0, 0, 0), (10, 8, 5))
    face = np.array([[0, 0, 0], [10, 0, 0], [10, 8, 0], [0, 8, 0]], float)
    c, e1, e2, l1, l2 = inset_rectangle(*inscribed_rectangle(face, Z), 1.0)
    patch = BicubicPatch.n_type(c, e1, e2, l1, l2, h)
    tool, _ = S.patch_joint_shell(patch, [[-1, -1, 0], [11, -1, 0], [11, 9, 0], [-1, 9, 0]])
    res = S.split_union(A, B, tool)
    return res.part_a, res.part_b


def test_flat_contact_is_inset_exactly():
    A, B = S.box((0, 0, -4), (10, T, 4)), S.box((0, 0, 0), (10, T, 5))
    a, b = C.apply_clearance(A, B, 0.1)
    assert a is A
    assert S.is_valid(b) and len(S.sub_shapes(b, S.TopAbs_SOLID)) == 1
    assert C.boundary_distance(A, b) == pytest.approx(0.1, rel=1e-9)
    assert S.volume(B) - S.volume(b) == pytest.approx(10 * T * 0.1, rel=1e-9)
    assert S.common_volume(A, b) == pytest.approx(0.0, abs=1e-12)


def test_n_type_joint_inset_by_the_gap():
    p, A, B = planar_pair("n", (2.0, 1.5, 2.0))
    rel = {}
    for gap in (0.1, 0.05):
        res = C.inset(A, B, gap)
        c = res.check
        assert c.ok, c.problems
        assert res.shape_a is A and c.solids_b == 1 and c.valid_b
        # the joint face is the whole swept profile: area = thickness × arc length
        assert c.joint_area == pytest.approx(T * p.length(), rel=1e-8)
        assert c.distance == pytest.approx(gap, rel=1e-4)
        assert c.overlap_volume < 1e-9
        rel[gap] = (c.volume_removed - c.expected_removed) / c.expected_removed
        assert abs(rel[gap]) < 5e-5
    # the band between the joint and its offset differs from gap × area at second order in the gap
    assert 1.5 < rel[0.1] / rel[0.05] < 2.5


def test_c1_joint_surface():
    """OCC offsets an offset surface only on C2 surfaces: a C1 joint face is thickened directly."""
    p, A, B = c1_planar_pair()
    (face,) = C.shared_faces(B, A)
    surf = BRep_Tool.Surface_s(face)
    assert surf.IsCNu(1) and not surf.IsCNu(2)
    c = C.inset(A, B, 0.1).check
    assert c.ok, c.problems
    assert c.distance == pytest.approx(0.1, rel=1e-4)
    assert c.volume_removed == pytest.approx(0.1 * T * p.length(), rel=5e-5)


@pytest.mark.parametrize("kind,params,hook", [("n", (2.0, 1.5, 2.0), (60.0, 45.0)),
                                              ("z", (1.5, 1.0, 1.2, 1.5), (45.0, 70.0))])
@pytest.mark.parametrize("goes_on", ["a", "b"])
@pytest.mark.parametrize("side", ["b", "a"])
def test_hooked_joint_takes_a_clearance_across_its_kinks(kind, params, hook, goes_on, side):
    """A hooked joint on a block that goes on beyond both ends of the contact (A below, or B
    above): the hook's tangent runs into that block, so the split tool turns there
    (solids.extension_ends), a kink (C⁰ knots) at the joint face's ends. Thickening the face across
    the kink failed (OCC: C0 geometry), and a slab that ended at the kink left the parts 0.53–0.58 ×
    gap apart; with the cylinders around the kink edges either side is inset by the gap."""
    short, long_ = ((0, 0), (10, T)), ((-4, 0), (18, T))
    (xa, wa), (xb, wb) = (long_, short) if goes_on == "a" else (short, long_)
    A, B = S.box((xa[0], 0, -4), (wa[0], T, 4)), S.box((xb[0], 0, 0), (wb[0], T, 5))
    sign = 1.0 if goes_on == "a" else -1.0  # the hook turns into the block that goes on
    slopes = (sign * math.tan(math.radians(hook[0])), -sign * math.tan(math.radians(hook[1])))
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, kind, params, "clamped", slopes)
    res = S.split_prism_union(A, B, p)
    a, b = (res.part_a, res.part_b) if side == "b" else (res.part_b, res.part_a)
    (face,) = C.shared_faces(b, a)
    assert not BRep_Tool.Surface_s(face).IsCNu(1)  # the kinks
    assert len(C._kink_edges(face)) == 2
    for gap in (0.1, 0.05):
        c = C.inset(a, b, gap).check
        assert c.ok, c.problems
        assert c.distance == pytest.approx(gap, rel=1e-4)
        assert c.joint_area == pytest.approx(T * p.length(), rel=2e-5)
        assert c.overlap_volume < 1e-9
        assert c.volume_removed == pytest.approx(gap * T * p.length(), rel=0.02)


def test_z_type_joint_other_side():
    p, A, B = planar_pair("z", (1.5, 1.0, 1.2, 1.5))
    b, a = C.apply_clearance(B, A, 0.1)  # inset the lower part this time
    assert b is B
    assert C.boundary_distance(B, a) == pytest.approx(0.1, rel=1e-4)
    removed = S.volume(A) - S.volume(a)
    assert removed == pytest.approx(0.1 * T * p.length(), rel=2e-5)


def test_patch_joint_both_sides():
    """The 3D n-type joint: a Bézier bump in a planar ring, kinked along the rectangle. Insetting
    the upper part (a dent around the bump) and the lower part (the bump) are the two kink cases."""
    A, B = patch_pair(2.0)
    gap = 0.05
    for first, second in ((A, B), (B, A)):
        c = C.inset(first, second, gap).check
        assert c.ok, c.problems
        assert c.valid_b and c.solids_b == 1 and c.overlap_volume < 1e-9
        # the planar slab is PLANE_SHIFT thinner where the patch rises into the inset part
        assert gap * (1 - C.PLANE_SHIFT) * (1 - 1e-6) <= c.distance <= gap * (1 + 1e-4)
        # wedge filled at the kink on the side that wraps around the bump: up to 2 % more
        assert -1e-3 < (c.volume_removed - c.expected_removed) / c.expected_removed < 0.02


def test_gap_zero_returns_the_shapes_unchanged():
    _, A, B = planar_pair("n", (2.0, 1.5, 2.0))
    a, b = C.apply_clearance(A, B, 0.0)
    assert a is A and b is B


def test_bad_input_and_failed_checks():
    _, A, B = planar_pair("n", (2.0, 1.5, 2.0))
    with pytest.raises(C.ClearanceError, match="negative"):
        C.apply_clearance(A, B, -0.1)
    far = S.box((20, 0, 0), (5, 5, 5))
    with pytest.raises(C.ClearanceError, match="share no surface"):
        C.apply_clearance(A, far, 0.1)
    # a B that was not inset fails the distance and the volume checks
    faces = C.shared_faces(B, A)
    chk = C.check_clearance(A, B, B, 0.1, faces)
    assert not chk.ok and chk.distance == pytest.approx(0.0, abs=1e-9)
    assert any("minimum distance" in m for m in chk.problems) and any("B lost 0" in m for m in chk.problems)


@functools.cache
def designed_3d(case):
    """(slab, b) as the 3D design leaves them: case "slope-n", "diagonal-n" or "diagonal-z"."""
    from freecad_cone.design.pipeline import design_assembly
    from freecad_cone.motion.samples import box, rotated

    if case.startswith("slope"):
        shapes = [("slab", rotated(box(-30, -20, -10, 60, 40, 10), (0, 1, 0), 10)),
                  ("b", rotated(box(-10, -10, 0, 20, 20, 12), (0, 1, 0), 10))]
    else:
        shapes = [("slab", box(0, 0, 0, 20, 20, 10)), ("b", box(10.8, 10.8, 10, 20, 20, 10))]
    r = design_assembly(shapes=[(n, s.wrapped) for n, s in shapes], grounded=["slab"], alpha_deg=5.0,
                        joint_type=case[-1])
    (j,) = r.joints
    assert j.realisation.kind == f"patch-{case[-1]}" and not j.split_problems
    return r.parts["slab"], r.parts["b"]


@pytest.mark.parametrize("case", ["slope-n", "diagonal-n", "diagonal-z"])
@pytest.mark.parametrize("side", ["b", "slab"])
def test_designed_3d_patch_joint_takes_a_clearance(case, side):
    """export-step --clearance on what the 3D design writes (not a test patch): each part of the
    designed slope and diagonal overhang inset by 0.1 mm in turn. Three of these failed before the
    slabs were fused into one tool and a slab stopped growing into B's coplanar faces: the deep
    z-type (ridge and valley 6 mm on 8 mm) left either part in 2 solids, and the slope's slab lost
    5.2 % more than gap x area."""
    slab, b = designed_3d(case)
    other, inset_part = (slab, b) if side == "b" else (b, slab)
    gap = 0.1
    res = C.inset(other, inset_part, gap)
    c = res.check
    assert c.ok, c.problems
    assert res.faces >= 1 and c.valid_b and c.solids_b == 1 and c.overlap_volume < 1e-9
    assert gap * (1 - C.PLANE_SHIFT) * (1 - 1e-6) <= c.distance <= gap * (1 + 1e-4)
    # more than gap × area only by the wedges at the kinks, within the check's edge-length bound
    excess = (c.volume_removed - c.expected_removed) / c.expected_removed
    assert -1e-3 < excess <= 0.01 + gap * c.edge_length / c.joint_area
