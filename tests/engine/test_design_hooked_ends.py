"""Hooked ends (docs/design.md, "Hooked ends"): 2D joints whose profile turns off the contact line
at its ends, searched when a joint still misses its wrench after the finer grids."""

import math

from freecad_cone.design import realize as R
from freecad_cone.design import samples as DS
from freecad_cone.design.pipeline import design_assembly
from freecad_cone.motion.samples import prisms_from_polygons


def test_hooked_ends_bring_the_scarecrows_arms_near_their_wrench_at_alpha_25(monkeypatch):
    """The 3-joint scarecrow at α 25°, one iteration: each arm hangs on one side contact, which
    no profile tangent to the contact holds (tools/arm_hold_lp.py). Both arm joints are hooked,
    feasible, within the end-angle bound and miss their wrench by less than the plain families do;
    the relative energy of the designed solids falls by more than 10×. (Without the s-type,
    which holds them: test_design_free_form.py.)"""
    monkeypatch.setattr(R, "FREE_FORM", False)
    shapes = prisms_from_polygons(DS.scarecrow(), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=25.0, max_iterations=1, workers=2)
    arms = [j for j in r.joints if j.site.part_b.startswith("arm") or j.site.part_a.startswith("arm")]
    assert len(arms) == 2
    for j in arms:
        rz = j.realisation
        assert "end_slope1" in rz.params and rz.feasible and not j.split_problems
        assert max(abs(math.degrees(math.atan(rz.params[k]))) for k in ("end_slope1", "end_slope2")) \
            <= R.HOOK_MAX_DEG + 1e-9
        assert rz.wrench_miss < 0.04  # 0.032 measured; 0.042 and 0.43 without hooks
        assert j.half_angle_deg >= 25.0 - 1e-6
    monkeypatch.setattr(R, "HOOKED_ENDS", False)
    plain = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=25.0, max_iterations=1, workers=2)
    assert not any("end_slope1" in j.realisation.params for j in plain.joints)
    assert r.energy_after < plain.energy_after / 10, (r.energy_after, plain.energy_after)
    assert r.assemblable_after
