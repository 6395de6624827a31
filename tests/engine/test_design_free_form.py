"""The s-type, a free spline (docs/design.md, "Free-form joints"): searched for a joint that the
n- and z-types, hooked too, leave missing its load."""

import math

import numpy as np
import pytest
from solids_check import assert_solids_sound

from freecad_cone.design import clearance as C
from freecad_cone.design import realize as R
from freecad_cone.design import samples as DS
from freecad_cone.design.pipeline import design_assembly
from freecad_cone.design.profiles import PARAM_NAMES, S_TYPE
from freecad_cone.motion.samples import prisms_from_polygons


def test_the_scarecrow_at_alpha_25_is_designed_into_equilibrium_with_free_form_arm_joints():
    """The 3-joint scarecrow at MOCCA's α 25°: each arm hangs on one side contact, and the best
    hooked n/z joints miss the arm's wrench by 0.03 (test_design_hooked_ends.py; relative energy
    1.67e-4 on the solids). With the s-type both arm joints carry their wrench and the solids are
    in equilibrium (checked on the solids, dense sampling) and assemblable within α; the base's
    joint, which meets its V̄, stays an n-type."""
    shapes = prisms_from_polygons(DS.scarecrow(), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=25.0, workers=2)
    assert not r.equilibrium_before
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    assert r.energy_after <= 1e-9
    kinds = {frozenset((j.site.part_a, j.site.part_b)): j for j in r.joints}
    assert kinds[frozenset(("base", "post"))].realisation.kind == "n"
    for arm in ("arm_l", "arm_r"):
        j = kinds[frozenset(("post", arm))]
        rz = j.realisation
        assert rz.kind == S_TYPE and rz.feasible and not j.split_problems, (rz.kind, rz.notes, j.split_problems)
        assert set(PARAM_NAMES[S_TYPE]) <= set(rz.params)
        assert rz.wrench_miss <= R.GOOD_DISTANCE  # 0 measured
        assert j.half_angle_deg >= 25.0 - 1e-6
        if rz.geometry.hooked:
            assert max(abs(math.degrees(math.atan(s))) for s in rz.geometry.end_slopes) <= R.HOOK_MAX_DEG + 1e-9
    assert all(d["half_angle_deg"] >= 25.0 - 1e-6 for d in r.disassembly_after.values())
    assert_solids_sound(r, shapes)
    assert "s-type" in r.summary()
    # a fit clearance on either side of each arm joint (export-step --clearance): insetting the
    # left arm raised "a face of B only partly touches A", OCC's distance to the post being 0 at a
    # point of the arm's cap 0.07 mm from the joint (its classifier put it inside the post)
    parts = {n: r.parts.get(n, getattr(sh, "wrapped", sh)) for n, sh in shapes}
    for arm in ("arm_l", "arm_r"):
        for a, b in ((parts["post"], parts[arm]), (parts[arm], parts["post"])):
            c = C.inset(a, b, 0.1).check
            assert c.ok and c.distance == pytest.approx(0.1, rel=1e-4), c.problems


def test_the_free_form_search_is_deterministic_and_off_for_the_paper_families(monkeypatch):
    """The s-type is only searched with it among the kinds (joint type auto) and FREE_FORM on; its
    random starts have a fixed seed, so the same site gets the same joint."""
    shapes = prisms_from_polygons(DS.scarecrow(), 10.0)
    one = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=25.0, max_iterations=1, workers=2)
    two = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=25.0, max_iterations=1, workers=2)
    for a, b in zip(one.joints, two.joints):
        assert a.realisation.kind == b.realisation.kind and a.realisation.params == b.realisation.params
    assert any(j.realisation.kind == S_TYPE for j in one.joints)
    z = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=25.0, max_iterations=1, workers=2,
                        joint_type="z")
    assert {j.realisation.kind for j in z.joints} == {"z"}
    monkeypatch.setattr(R, "FREE_FORM", False)
    off = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=25.0, max_iterations=1, workers=2)
    assert S_TYPE not in {j.realisation.kind for j in off.joints}
    assert off.energy_after > 1e-5 and np.isfinite(off.energy_after)
