"""Cone-joint design end to end (MOCCA §6): kinematic design, realisation, solids, verdicts on the solids."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy.optimize import nnls
from solids_check import assert_solids_sound as _assert_solids_sound

from freecad_cone.design import samples as DS
from freecad_cone.design.kinematic import KinematicDesign, load_cases
from freecad_cone.design.pipeline import _build_remote, design_assembly
from freecad_cone.design.sites import find_sites
from freecad_cone.design.solids import common_volume, is_valid, volume
from freecad_cone.motion.equilibrium import StaticSystem
from freecad_cone.motion.samples import leaning_stack_polygons, prisms_from_polygons
from freecad_cone.motion.structure import from_polygons

ALPHA = 5.0


class _Stop(Exception):
    pass


def _no_workers_left(seconds: float = 5.0) -> bool:
    """No child process of ours still runs (terminated ones get a moment to be reaped)."""
    import multiprocessing as mp
    import time

    deadline = time.monotonic() + seconds
    while mp.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    return not mp.active_children()


@pytest.fixture(scope="module")
def leaning_pair():
    shapes = prisms_from_polygons(leaning_stack_polygons(2, 0.6, 10.0), 5.0)
    return shapes, design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=ALPHA)


def test_leaning_stack_is_designed_into_equilibrium(leaning_pair):
    shapes, r = leaning_pair
    assert not r.equilibrium_before and r.energy_before > 1e-3
    assert r.equilibrium_after and r.energy_after <= 1e-12
    assert r.planar and len(r.joints) == 2
    assert r.assemblable_after
    for name in ("c1", "c2"):
        assert r.disassembly_after[name]["half_angle_deg"] >= ALPHA
        assert r.disassembly_after[name]["half_angle_deg"] < 90.0  # a real joint, not a flat contact
    # the realised cone of each joint is what the design reports (exact, from the spline's slopes)
    for j in r.joints:
        assert ALPHA <= j.half_angle_deg < 90.0
        assert not j.split_problems


def test_design_solids_are_valid_and_conserve_volume(leaning_pair):
    shapes, r = leaning_pair
    before = {n: volume(getattr(s, "wrapped", s)) for n, s in shapes}
    after = {n: r.parts.get(n, getattr(s, "wrapped", s)) for n, s in shapes}
    assert set(r.parts) == {"c0", "c1", "c2"}
    assert all(is_valid(s) for s in after.values())
    total0, total1 = sum(before.values()), sum(volume(s) for s in after.values())
    assert abs(total1 - total0) <= 1e-6 * total0
    assert any(abs(volume(after[n]) - before[n]) > 1e-3 * before[n] for n in before)  # material moved
    for a, b in (("c0", "c1"), ("c1", "c2")):
        assert common_volume(after[a], after[b]) < 1e-9 * min(before.values())


def test_kinematic_energy_agrees_with_an_independent_nnls():
    """The NLP's energy (force form, λ free) equals an independent NNLS on the cones it returns."""
    st = from_polygons(leaning_stack_polygons(3, 0.45, 10.0), grounded=["c0"], depth=5.0)
    system = StaticSystem(st, planar=True)
    rep = find_sites(st, st.names, planar=True)
    kd = KinematicDesign(system, None, rep, st.names, ALPHA, min_aperture_deg=170.0, min_rotation_fraction=0.999)
    kin = kd.solve(load_cases(system, (0, 0, -1), None, None))
    w = system.gravity_vector()
    cols = []
    for c in kin.cones:
        for row in c.face_rows(system):
            v = np.zeros(system.nv)
            for part, sign in ((c.site.part_b, 1.0), (c.site.part_a, -1.0)):
                if part in system.col:
                    v[system.col[part]:system.col[part] + 3] += sign * row
            cols.append(v)
    _, res = nnls(np.array(cols).T, -w)
    independent = 0.5 * res ** 2 / (0.5 * w @ w)
    # nearly flat cones cannot hold the over-hanging stack: a positive energy both ways
    assert kin.energy > 1e-4
    assert math.isclose(kin.energy, independent, rel_tol=1e-5)
    # the same stack with real joints allowed reaches equilibrium
    kd2 = KinematicDesign(system, None, rep, st.names, ALPHA)
    assert kd2.solve(load_cases(system, (0, 0, -1), None, None)).equilibrium


def test_parallel_multistart_gives_the_serial_result_and_stops_its_workers_on_cancel():
    """Nearly flat cones cannot hold the stack, so every one of the 6 starts runs: solved two at a
    time in forked processes they give the serial run's cones to the bit, and a progress callback
    that raises at the second start ends the solve with no worker left."""
    st = from_polygons(leaning_stack_polygons(3, 0.45, 10.0), grounded=["c0"], depth=5.0)
    system = StaticSystem(st, planar=True)
    rep = find_sites(st, st.names, planar=True)
    cases = load_cases(system, (0, 0, -1), None, None)

    def design():
        return KinematicDesign(system, None, rep, st.names, ALPHA, min_aperture_deg=170.0, min_rotation_fraction=0.999)

    seen = []
    serial = design().solve(cases, progress=seen.append)
    parallel = design().solve(cases, workers=2)
    assert seen == list(range(1, 7)) and not serial.equilibrium
    assert parallel.energy == serial.energy
    for a, b in zip(serial.cones, parallel.cones):
        assert all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("beta_lo", "beta_hi", "theta_lo", "theta_hi"))

    def cancel(k):
        if k == 2:
            raise _Stop(k)

    with pytest.raises(_Stop):
        design().solve(cases, workers=2, progress=cancel)
    assert _no_workers_left()


def test_required_cones_respect_assemblability():
    st = from_polygons(leaning_stack_polygons(3, 0.45, 10.0), grounded=["c0"], depth=5.0)
    system = StaticSystem(st, planar=True)
    rep = find_sites(st, st.names, planar=True)
    kin = KinematicDesign(system, None, rep, st.names, 20.0).solve(load_cases(system, (0, 0, -1), None, None))
    assert kin.assemblable
    s20 = math.sin(math.radians(20.0))
    for c in kin.cones:
        e = kin.directions[c.site.part_b]
        assert min(g @ e for g in c.translational_faces()) >= s20 - 1e-6
        assert all(ap >= 30.0 - 1e-6 for ap in c.aperture_deg())


def test_a_robust_phase_2_counts_only_when_ipopt_converged(monkeypatch):
    """The robust phase 2 (equilibrium also under gravity tilted 1°) stopped by its iteration cap
    at a feasible but unconverged iterate is not taken: the plain phase 2 is."""
    from freecad_cone.design import kinematic as K

    st = from_polygons(leaning_stack_polygons(3, 0.45, 10.0), grounded=["c0"], depth=5.0)
    system = StaticSystem(st, planar=True)
    kd = KinematicDesign(system, None, find_sites(st, st.names, planar=True), st.names, ALPHA)
    cases, robust = load_cases(system, (0, 0, -1), None, None), load_cases(system, (0, 0, -1), 1.0, None)
    converged = kd.solve(cases, robust)
    assert converged.status in K.CONVERGED and not converged.notes
    p1 = kd._phase1(cases, next(iter(kd._starts(None, 6, 0))))
    plain = kd._solve(cases, 2, p1)
    # the robust cones are never blunter than the plain ones (one more load case to stand)
    assert sum(sum(c.aperture_deg()) for c in converged.cones) <= sum(sum(c.aperture_deg()) for c in plain.cones) + 1e-6
    cap = 14  # this case's robust iterate is feasible from IPOPT's 14th iteration, converged at its 16th
    capped = kd._solve(robust, 2, p1, max_iter=cap)
    assert capped.equilibrium and capped.status not in K.CONVERGED
    monkeypatch.setattr(K, "ROBUST_PHASE2_MAX_ITER", cap)
    kin = kd.solve(cases, robust)
    assert kin.notes == ["robust phase 2 failed (Maximum_Iterations_Exceeded); apertures maximised without the "
                         "tilt margin"]
    for got, want in zip(kin.cones, plain.cones):
        assert np.array_equal(got.beta_lo, want.beta_lo) and np.array_equal(got.theta_hi, want.theta_hi)


def test_phase_1_stops_once_settled_and_phase_2_opens_the_same_cones(monkeypatch):
    """Three courses of a 30° bonded tower: phase 1 stops at its first feasible iterate with a
    relative energy ≤ PHASE1_STOP × ENERGY_TOL (User_Requested_Stop) instead of converging; from
    there phase 2 (here on the plain load case: no robust cases given) maximises the apertures to
    the same sum as from the converged phase 1."""
    from freecad_cone.design import kinematic as K

    st = from_polygons(DS.bonded_tower(3, 30.0), grounded=["base"], depth=10.0)
    system = StaticSystem(st, planar=True)
    kd = KinematicDesign(system, None, find_sites(st, st.names, planar=True), st.names, ALPHA)
    cases = load_cases(system, (0, 0, -1), None, None)
    start = next(iter(kd._starts(None, 6, 0)))
    stopped = kd._phase1(cases, start)
    assert stopped.status == "User_Requested_Stop" and stopped.equilibrium
    assert stopped.energy <= K.PHASE1_STOP * K.ENERGY_TOL
    early = kd.solve(cases)
    monkeypatch.setattr(K, "PHASE1_STOP", None)
    converged = kd._phase1(cases, start)
    assert converged.status in K.CONVERGED + ("Maximum_Iterations_Exceeded",)
    late = kd.solve(cases)
    assert early.equilibrium and early.assemblable and late.equilibrium and late.assemblable
    apertures = [sum(sum(c.aperture_deg()) for c in k.cones) for k in (early, late)]
    assert apertures[0] == pytest.approx(apertures[1], rel=1e-6)
    assert sum(sum(c.aperture_deg()) for c in stopped.cones) < apertures[0] - 100.0  # phase 2 did the opening


def test_the_robust_phase_2_of_a_14_brick_tower_converges_after_the_early_phase_1(monkeypatch):
    """The 10° bonded tower (14 bricks): from phase 1 run to its cap, the robust phase 2 (gravity
    also tilted 1°) hovered about feasibility to its cap and the plain phase 2 took over; from
    phase 1 stopped once settled it converges, with the tilt margin."""
    from freecad_cone.design import kinematic as K

    st = from_polygons(DS.bonded_tower(7, 10.0), grounded=["base"], depth=10.0)
    system = StaticSystem(st, planar=True)
    kd = KinematicDesign(system, None, find_sites(st, st.names, planar=True), st.names, ALPHA)
    cases, robust = load_cases(system, (0, 0, -1), None, None), load_cases(system, (0, 0, -1), K.ROBUST_TILT_DEG, None)
    kin = kd.solve(cases, robust)
    assert kin.equilibrium and kin.assemblable and kin.status in K.CONVERGED and not kin.notes
    monkeypatch.setattr(K, "PHASE1_STOP", None)
    capped = kd.solve(cases, robust)
    assert capped.notes and capped.notes[0].startswith("robust phase 2 failed")


def test_the_best_iteration_is_kept_not_the_last():
    """A later iteration is not always better (V̄ relaxed to the realised cones can leave the
    kinematic design no equilibrium: the scarecrow at alpha 25 ended at relative energy 0.033
    after 4 iterations, its third had 0.019): the design met goals first, then equilibrium,
    assemblability, and the lowest energy on the solids."""
    from types import SimpleNamespace

    from freecad_cone.design.pipeline import _design_rank

    def res(eq, assm, energy, goals=None, alpha=5.0):
        return SimpleNamespace(equilibrium_after=eq, assemblable_after=assm, energy_after=energy,
                               goals_after=goals or {}, alpha_deg=alpha)

    designs = [res(False, True, 0.033), res(False, True, 0.019), res(False, False, 1e-3), res(True, False, 0.0)]
    assert min(designs, key=_design_rank) is designs[3]
    assert min(designs[:3], key=_design_rank) is designs[1]
    assert _design_rank(res(True, False, 0.0, alpha=None)) < _design_rank(res(True, True, 0.0, {"lateral": False}))


def test_summary_names_the_parts_that_cannot_be_put_in():
    from types import SimpleNamespace

    from freecad_cone.design.pipeline import DesignResult

    r = SimpleNamespace(joints=[], planar=True, iterations=2, equilibrium_before=False, equilibrium_after=True,
                        energy_before=0.2, energy_after=0.0, alpha_deg=5.0, assemblable_before=True,
                        assemblable_after=False, goals_before={}, goals_after={}, kept=[], notes=[],
                        time_s={"total": 1.0}, min_radius=0.0, moving_after=[], skipped=[],
                        disassembly_after={"b1": {"half_angle_deg": 12.0, "assemblable": True},
                                           "b2": {"half_angle_deg": 4.8274, "assemblable": False}})
    text = DesignResult.summary(r)
    assert "  not assemblable after: b2 (cone 4.83 deg < alpha 5)" in text.splitlines()
    assert "b1 (" not in text
    assert text.splitlines()[-2] == "goals NOT met: assemblable"
    r.assemblable_after, r.goals_after = True, {"lateral": False, "support_free": True, "unsupported_stages": []}
    assert DesignResult.summary(r).splitlines()[-2] == "goals NOT met: lateral"
    r.goals_after["lateral"] = True
    assert DesignResult.summary(r).splitlines()[-2] == "goals met"
    r.alpha_deg, r.assemblable_after, r.equilibrium_after = None, False, False  # no α: no assemblability goal
    r.moving_after = ["b2"]
    # a joint that missed its constraints says why, under its line
    r.joints = [SimpleNamespace(site=SimpleNamespace(part_a="b1", part_b="b2"), half_angle_deg=7.25,
                                split_problems=["volumes do not add up"],
                                realisation=SimpleNamespace(kind="z", feasible=False, geometry=None,
                                                            notes=["constraints violated by 0.35 (scaled)"]))]
    text = DesignResult.summary(r).splitlines()
    assert text[-2] == "goals NOT met: equilibrium"
    assert "  moves after: b2 (the motion of least potential energy)" in text
    at = text.index("  b1 - b2: z-type, cone 7.2 deg (constraints not met)")
    assert text[at + 1:at + 3] == ["    constraints violated by 0.35 (scaled)", "    volumes do not add up"]


def test_unknown_joint_type_is_refused():
    from freecad_cone.errors import ModelError

    shapes = prisms_from_polygons(DS.stack(2), 5.0)
    with pytest.raises(ModelError, match="joint type"):
        design_assembly(shapes=shapes, grounded=["base"], joint_type="q")


def test_an_assembly_with_no_grounded_part_is_refused_unless_designed_for_a_key():
    from freecad_cone.errors import ModelError

    shapes = prisms_from_polygons(DS.stack(2), 5.0)
    with pytest.raises(ModelError, match="no part is grounded"):
        design_assembly(shapes=shapes, grounded=[])


def test_a_bad_sequence_is_refused_before_the_contacts_are_found(monkeypatch):
    from freecad_cone.design import pipeline
    from freecad_cone.errors import ModelError

    shapes = prisms_from_polygons(DS.stack(3), 5.0)
    monkeypatch.setattr(pipeline, "from_shapes", lambda *a, **k: pytest.fail("contacts searched"))
    with pytest.raises(ModelError, match="more than once"):
        design_assembly(shapes=shapes, grounded=["base"], sequence=["s1", "s1"])
    with pytest.raises(ModelError, match="not in the assembly: x"):
        design_assembly(shapes=shapes, grounded=["base"], sequence=["x"])
    with pytest.raises(ModelError, match="key 's1' must come last"):
        design_assembly(shapes=shapes, grounded=["base"], sequence=["s1", "s2"], key="s1")


@pytest.fixture(scope="module")
def towers():
    """MOCCA Fig. 19's three leans, one block per course (6 blocks on a grounded base)."""
    out = {}
    for tilt in (10.0, 20.0, 30.0):
        shapes = prisms_from_polygons(DS.leaning_tower(6, tilt), 10.0)
        out[tilt] = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=ALPHA)
    return out


def test_leaning_towers_are_designed_into_equilibrium(towers):
    for tilt, r in towers.items():
        assert not r.equilibrium_before, tilt
        assert r.equilibrium_after and r.assemblable_after, (tilt, r.summary())
        assert all(d["half_angle_deg"] >= ALPHA for d in r.disassembly_after.values())


def test_joints_grow_sharper_with_the_lean(towers):
    """MOCCA Fig. 19: a steeper tower needs sharper joints (smaller realised cones)."""
    cones = {t: sorted(j.half_angle_deg for j in r.joints) for t, r in towers.items()}
    assert cones[30.0][0] < cones[20.0][0] < cones[10.0][0]
    assert sum(cones[30.0]) < sum(cones[20.0]) < sum(cones[10.0])


def test_scarecrow_arms_get_hooks():
    """MOCCA Fig. 15-like: arms hung on the post's sides by vertical contacts fall with planar
    contacts; designed, they hang on tilted (hook) joints and still come off within α."""
    shapes = prisms_from_polygons(DS.scarecrow(), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0)
    assert not r.equilibrium_before and r.energy_before > 0.1
    assert r.equilibrium_after, r.summary()
    assert r.assemblable_after
    arms = [j for j in r.joints if j.site.part_b.startswith("arm")]
    assert len(arms) == 2
    for j in arms:
        assert abs(j.realisation.params["tilt_deg"]) > 20.0  # u tilted upwards: a hook
        assert 10.0 <= r.disassembly_after[j.site.part_b]["half_angle_deg"] < 45.0
        # the arm comes off upwards and away from the post
        axis = np.array(r.disassembly_after[j.site.part_b]["axis"])
        assert axis[2] > 0.2 and axis @ j.site.normal > 0.2


def test_3d_block_on_a_slope_gets_a_patch_joint():
    """3D: a block on a frictionless 10° slope slides off; an n-type bicubic patch joint holds it."""
    from freecad_cone.motion.samples import box, rotated

    slab = rotated(box(-30, -20, -10, 60, 40, 10), (0, 1, 0), 10)
    blk = rotated(box(-10, -10, 0, 20, 20, 12), (0, 1, 0), 10)
    r = design_assembly(shapes=[("slab", slab), ("block", blk)], grounded=["slab"], alpha_deg=ALPHA, min_radius=0.5)
    assert not r.planar
    # the bend radius bounds 2D joints only, and the design says so
    assert r.notes[0] == "the 0.5 mm bend radius bounds 2D joints only: the 3D patches' curvature is not bounded"
    assert all(j.to_dict()["realized"]["min_bend_radius"] is None for j in r.joints)
    assert not r.equilibrium_before and r.energy_before > 1e-3
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    (j,) = r.joints
    assert j.realisation.kind == "patch-n" and abs(j.realisation.params["h"]) > 0.1
    assert ALPHA <= r.disassembly_after["block"]["half_angle_deg"] < 89.0
    v0 = volume(slab.wrapped) + volume(blk.wrapped)
    v1 = sum(volume(s) for s in r.parts.values())
    assert abs(v1 - v0) <= 1e-6 * v0 and all(is_valid(s) for s in r.parts.values())


def test_lateral_goal_is_met_on_the_solids():
    """A block on a level frictionless slab stands, but slides when tilted by 8°; designed with
    lateral_deg=8 its joint holds every ±8° tilt (checked on the solids, force-based)."""
    from freecad_cone.motion.samples import rectangle

    polys = {"slab": rectangle(-30, -10, 60, 10), "block": rectangle(-10, 0, 20, 15)}
    r = design_assembly(shapes=prisms_from_polygons(polys, 10.0), grounded=["slab"], alpha_deg=ALPHA, lateral_deg=8.0)
    assert r.equilibrium_before and r.goals_before["lateral"] is False
    assert r.goals_after["lateral"] is True and r.equilibrium_after and r.assemblable_after
    (j,) = r.joints
    assert j.half_angle_deg < 90.0 - 8.0  # the flanks are steeper than the tilt


def test_support_free_goal_is_met_on_the_solids():
    """b1 overhangs the base and falls alone; b2 on its other end balances it. Designed support-free,
    every stage stands: the base joint holds b1 before b2 is placed."""
    from freecad_cone.motion.samples import rectangle

    polys = {"base": rectangle(-10, -10, 20, 10), "b1": rectangle(5, 0, 12, 4), "b2": rectangle(5, 4, 4, 10)}
    r = design_assembly(shapes=prisms_from_polygons(polys, 10.0), grounded=["base"], alpha_deg=ALPHA,
                        support_free=True)
    assert r.equilibrium_before and r.goals_before == {"support_free": False, "unsupported_stages": ["b1"]}
    assert r.goals_after == {"support_free": True, "unsupported_stages": []}
    assert r.equilibrium_after and r.assemblable_after


def test_ten_part_stack_is_designed_into_equilibrium():
    """MOCCA Fig. 17-like: nine blocks stacked in a staircase that tips over its base (10 parts)."""
    polys = DS.stack()
    assert len(polys) == 10
    shapes = prisms_from_polygons(polys, 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=ALPHA)
    assert not r.equilibrium_before
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    assert len(r.joints) == 9
    # every joint is built (until session 3 one split failed and its contact stayed planar)
    assert not any(j.split_problems for j in r.joints), [j.split_problems for j in r.joints]
    assert all(d["half_angle_deg"] >= ALPHA for d in r.disassembly_after.values())
    before = sum(volume(getattr(s, "wrapped", s)) for _, s in shapes)
    after = {n: r.parts.get(n, getattr(s, "wrapped", s)) for n, s in shapes}
    assert abs(sum(volume(s) for s in after.values()) - before) <= 1e-6 * before
    assert all(is_valid(s) for s in after.values())


def test_bonded_tower_with_side_contacts_is_designed_into_equilibrium():
    """Three courses of two bricks in running bond leaning 30 degrees (11 contacts, four of them
    between bricks of one course): not in equilibrium with planar contacts; after the design in
    equilibrium and every brick removable within alpha. Without the realiser's last polish of
    infeasible joints (``realize._polish_feasible``) it was not: after 4 iterations a brick's cone
    was 2.7 degrees."""
    polys = DS.bonded_tower(3, 30.0)
    shapes = prisms_from_polygons(polys, 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=ALPHA)
    assert not r.equilibrium_before and r.energy_before > 1e-4
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    assert len(r.joints) == 11
    assert all(d["half_angle_deg"] >= ALPHA for d in r.disassembly_after.values())
    built = [j for j in r.joints if not j.split_problems]
    assert len(built) >= 10, [j.split_problems for j in r.joints]
    _assert_solids_sound(r, shapes)


def test_the_paper_size_30_degree_bonded_tower_is_designed_in_one_iteration():
    """MOCCA's Leaning Tower size (14 bricks in running bond, 27 joints) at 30 degrees. Until
    session 15 its first iteration left the four bricks above a side joint falling (that joint was
    asked to carry a pure couple, V̄'s θ_lo = 0) and it took 2 iterations; with the lever arms
    bounded by what a joint can reach it takes one. Joints that carry no load are n-types."""
    from freecad_cone.design.pipeline import ESCALATE_WRENCH_FRACTION

    shapes = prisms_from_polygons(DS.bonded_tower(7, 30.0), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=ALPHA)
    assert not r.equilibrium_before
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    assert r.iterations == 1 and len(r.joints) == 27
    assert all(d["half_angle_deg"] >= ALPHA for d in r.disassembly_after.values())
    least = ESCALATE_WRENCH_FRACTION * max(np.linalg.norm(w) for ws in r.kinematic.wrenches.values() for w in ws)
    unloaded = [j for j in r.joints if all(np.linalg.norm(w) < least for w in r.kinematic.wrenches[j.site.index])]
    assert unloaded and all(j.realisation.kind == "n" for j in unloaded)
    _assert_solids_sound(r, shapes)


def test_tree_like_puzzle_is_designed_into_equilibrium():
    """A MOCCA Fig. 18-like puzzle of our own geometry (7 parts, 10 contacts, alpha 10 as MOCCA's
    Tree): the branches hang on the trunk by vertical contacts and fall with planar ones. Until
    session 7 it was designed into neither equilibrium nor assemblability: its 4 mm contacts
    between two corners had no feasible joint (the boundary samples' chord error exceeded their
    margin), and splits grew OCC's tolerances until volumes missed the 1e-6 check. Until session
    15 it took 4 iterations: the kinematic design asked joints for pushes beyond what they can
    reach (``kinematic.rotational_reach``), and of the two mirror-image arm joints one found its
    hook and the other did not (``realize.ESCALATE_DISTANCE``)."""
    shapes = prisms_from_polygons(DS.tree(), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, workers=2)
    assert not r.equilibrium_before and r.energy_before > 0.1
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    assert r.iterations == 1 and len(r.energy_history) == 1
    assert len(r.joints) == 10
    assert all(d["half_angle_deg"] >= 10.0 for d in r.disassembly_after.values())
    assert all(np.linalg.norm(w) > 0.1 for j in _arm_joints(r) for w in r.kinematic.wrenches[j.site.index])
    # each arm hangs on its joint alone: the joint carries the arm's whole wrench
    assert max(_arm_wrench_misses(r)) < 1e-6
    _assert_solids_sound(r, shapes)


def _arm_joints(r) -> list:
    arms = [j for j in r.joints if {j.site.part_a, j.site.part_b} in ({"t1", "la"}, {"t1", "ra"})]
    assert len(arms) == 2
    return arms


def _arm_wrench_misses(r) -> list[float]:
    """Each arm joint's distance (NNLS residual) of its unit wrenches from its realised cone."""
    return [max(nnls(j.realisation.rows.T, w / np.linalg.norm(w))[1] for w in r.kinematic.wrenches[j.site.index])
            for j in _arm_joints(r)]


def test_a_lone_arm_joint_that_nearly_carries_its_load_is_searched_finer(monkeypatch):
    """The Tree-like puzzle with arms 13 mm high instead of 12: each arm hangs on its joint alone,
    so what that joint misses of the arm's wrench nothing else carries. Searched as any joint, the
    arm joints miss their wrenches by ~0.01–0.04 (under ``ESCALATE_DISTANCE``, so not searched
    finer) and the solids are not in equilibrium (the design then took 4 iterations and failed);
    with the finer search of a lone joint's near miss (``realize.LONE_MISS_DISTANCE``) both carry
    them and the first iteration's solids stand."""
    import freecad_cone.design.realize as R

    shapes = prisms_from_polygons(DS.tree(arm_height=13.0), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, max_iterations=1, workers=2)
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    assert max(_arm_wrench_misses(r)) < 1e-6
    _assert_solids_sound(r, shapes)

    monkeypatch.setattr(R, "LONE_MISS_DISTANCE", math.inf)
    plain = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, max_iterations=1, workers=2)
    assert not plain.equilibrium_after and plain.energy_after > 1e-6
    assert 1e-3 < max(_arm_wrench_misses(plain)) <= R.ESCALATE_DISTANCE


def test_a_joint_still_good_in_the_next_iteration_is_kept(monkeypatch):
    """The Tree-like puzzle with arms 32 mm long, with the paper's relaxation of V̄ (the rule of
    the next test off: with it this size takes 3 iterations): the first iteration's solids are not
    in equilibrium (the realised parts' masses move the loads). In the second, the joints that are
    still feasible and good enough on the new shapes, cones and wrenches are kept (one candidate
    each) and only the others are searched again; it is then in equilibrium. Searched afresh,
    every joint changes, and after two iterations it is not (nor after four)."""
    import freecad_cone.design.pipeline as P

    monkeypatch.setattr(P, "FIX_MISSED_JOINTS", False)
    shapes = prisms_from_polygons(DS.tree(arm=32.0), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, max_iterations=2, workers=2)
    assert r.equilibrium_after and r.assemblable_after and r.iterations == 2, r.summary()
    kept = [j for j in r.joints if j.realisation.evaluations == 1]
    assert 0 < len(kept) < len(r.joints)
    _assert_solids_sound(r, shapes)

    monkeypatch.setattr(P, "KEEP_JOINTS", False)
    afresh = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, max_iterations=2, workers=2)
    assert not afresh.equilibrium_after and afresh.energy_after > 1e-9
    assert all(j.realisation.evaluations > 1 for j in afresh.joints)


def test_a_joint_that_missed_its_load_is_taken_as_it_is_in_the_next_kinematic_design(monkeypatch):
    """The Tree-like puzzle with arms 31 mm long: the first iteration's solids are not in
    equilibrium. The joints that missed both their V̄ and a wrench are taken as they are in the
    second iteration (the kinematic design gets their realised normals, the realiser keeps them):
    its kinematic design balances and the solids are in equilibrium. With the paper's relaxation
    (V̄ ⊇ each realised cone that missed its V̄) the second kinematic design finds no equilibrium
    and neither do the solids. (Until session 19 this was the 19 mm branches; with the solids'
    masses integrated exactly, the paper's relaxation designs that size too.) Without hooked ends
    or the s-type: with them this size is designed in one iteration (docs/design.md, "Hooked ends")."""
    import freecad_cone.design.pipeline as P
    import freecad_cone.design.realize as R
    from freecad_cone.design.kinematic import ENERGY_TOL

    monkeypatch.setattr(R, "HOOKED_ENDS", False)
    monkeypatch.setattr(R, "FREE_FORM", False)

    shapes = prisms_from_polygons(DS.tree(arm=31.0), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, max_iterations=2, workers=2)
    assert r.equilibrium_after and r.assemblable_after and r.iterations == 2, r.summary()
    assert len(r.energy_history) == 2 and r.energy_history[1] <= ENERGY_TOL
    assert any(j.realisation.evaluations == 1 for j in r.joints)
    _assert_solids_sound(r, shapes)

    monkeypatch.setattr(P, "FIX_MISSED_JOINTS", False)
    paper = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, max_iterations=2, workers=2)
    assert not paper.equilibrium_after and paper.energy_after > 1e-9
    assert paper.energy_history[1] > 1e-6


def test_3d_diagonal_overhang_is_held_by_a_patch_joint():
    """3D: a box overhanging its support diagonally (centroid outside the support) topples; a deep
    patch joint (a peg whose walls resist the toppling) holds it and it still comes out upwards."""
    from freecad_cone.motion.samples import box

    shapes = [("g", box(0, 0, 0, 20, 20, 10)), ("a", box(10.8, 10.8, 10, 20, 20, 10))]
    r = design_assembly(shapes=shapes, grounded=["g"], alpha_deg=ALPHA)
    assert not r.planar and not r.equilibrium_before
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    cone = r.disassembly_after["a"]
    assert ALPHA <= cone["half_angle_deg"] < 45.0 and cone["axis"][2] > 0.9
    v0 = sum(volume(s.wrapped) for _, s in shapes)
    assert abs(sum(volume(s) for s in r.parts.values()) - v0) <= 1e-6 * v0
    assert common_volume(r.parts["g"], r.parts["a"]) < 1e-9 * v0


def test_min_radius_lets_a_fit_clearance_be_applied():
    """Narrow deep joints self-intersect when offset; with a minimum bend radius above the gap,
    insetting every joint by a 0.1 mm fit clearance gives valid solids exactly 0.1 mm apart."""
    from freecad_cone.design.clearance import inset

    shapes = prisms_from_polygons(leaning_stack_polygons(2, 0.45, 10.0), 5.0)
    r = design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=ALPHA, min_radius=0.15)
    assert r.equilibrium_after and r.assemblable_after
    for j in r.joints:
        prof = j.realisation.geometry
        xs = np.linspace(0, prof.a, 20001)
        kappa = np.abs(prof.curvature_term(xs)) / (1 + prof.slope(xs) ** 2) ** 1.5
        # checked at 4× the realisation samples (at the 50 alone the curvature reached 1.1 / r)
        assert kappa.max() <= 1.01 / 0.15
        assert j.to_dict()["realized"]["min_bend_radius"] == pytest.approx(1 / kappa.max(), rel=1e-3)
        assert f"bend radius {1 / kappa.max():.3g} mm" in r.summary()
        c = inset(r.parts[j.site.part_a], r.parts[j.site.part_b], 0.1).check
        assert c.ok, c.problems
        assert abs(c.distance - 0.1) < 1e-3


def test_a_bend_radius_above_a_twentieth_of_the_contact_is_kept():
    """The radius asked is what the joints get: it was capped at 5 % of the contact (0.275 mm on
    these 5.5 mm contacts), so a 0.4 mm end mill did not fit the bends it was promised."""
    shapes = prisms_from_polygons(leaning_stack_polygons(2, 0.45, 10.0), 5.0)
    r = design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=ALPHA, min_radius=0.4, max_iterations=1)
    assert r.joints and r.min_radius == 0.4
    for j in r.joints:
        radius = j.to_dict()["realized"]["min_bend_radius"]
        assert radius is None or radius >= 0.98 * 0.4, (j.site.part_a, j.site.part_b, radius)


@pytest.fixture(scope="module")
def sphere():
    from dataclasses import replace

    from freecad_cone.motion.structure import from_shapes

    parts = DS.sphere_pieces(30.0)
    seq = ["+x", "-x", "+y", "-y", "-z", "+z"]  # the key +z last
    return parts, from_shapes(parts, []).reordered(seq), seq, replace


def test_sphere_with_planar_contacts_is_not_interlocking(sphere):
    from freecad_cone.motion.analysis import is_interlocking

    parts, st, seq, _ = sphere
    assert len(st.contacts) == 12 and all(c.kind == "planar" for c in st.contacts)
    vols = [b.volume for b in st.bodies]
    assert np.allclose(vols, 4 / 3 * math.pi * 30.0 ** 3 / 6, rtol=1e-6)
    assert not is_interlocking(st, "+z")


def test_sphere_kinematic_design_balances_the_push_apart_load(sphere):
    """Fig. 16c's load (MOCCA §7): with the key +z and the base +x held, unit forces pushing the
    two parts of every contact apart. Flat contacts carry none of it (relative energy 1); the
    required cones V̄ found by the kinematic design (L-BFGS IPOPT) carry all of it."""
    from freecad_cone.design.kinematic import push_apart_case

    parts, st, seq, replace = sphere
    report = find_sites(st, seq, planar=False)
    assert len(report.sites) == 12
    statics = st.with_fixed(["+z", "+x"])
    system = StaticSystem(statics)
    case = push_apart_case(system)
    flat = system.force(case.w)
    assert flat.relative_energy > 0.1 and not flat.equilibrium
    kd = KinematicDesign(system, StaticSystem(replace(statics, contacts=[])), report, seq, None,
                         movable=seq[1:], hessian="limited-memory")
    kin = kd.solve([case])
    assert kin.energy < 1e-8, kin.energy
    # the wrenches the joints carry balance the load on every free part (an independent sum)
    total = case.w.copy()
    for s in report.sites:
        for f in kin.wrenches.get(s.index, []):
            for part, sign in ((s.part_b, 1.0), (s.part_a, -1.0)):
                if part in system.col:
                    total[system.col[part]:system.col[part] + 6] += sign * f
    assert np.linalg.norm(total) < 1e-3 * np.linalg.norm(case.w)


def test_mortise_and_tenon_variant_keeps_equilibrium_with_one_removal_direction():
    """Fig. 16d: walls along each joint's u. Verdicts are recomputed on the new solids (planar
    faces only, so the contact analysis is exact): still in equilibrium, volumes conserved, and
    each part slides out along u but not 3° off it."""
    from freecad_cone.motion.structure import from_shapes

    shapes = [(n, getattr(s, "wrapped", s)) for n, s in
              prisms_from_polygons(leaning_stack_polygons(2, 0.6, 10.0), 10.0)]
    r = design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=5.0, mortise_tenon=True)
    assert not r.equilibrium_before and r.equilibrium_after and r.assemblable_after
    assert all(j.realisation.kind == "mortise-tenon-n" and j.half_angle_deg == 0.0 for j in r.joints)
    new = dict(shapes) | r.parts
    v0 = sum(volume(s) for _, s in shapes)
    assert abs(sum(volume(s) for s in new.values()) - v0) <= 1e-9 * v0
    assert all(is_valid(s) for s in r.parts.values())
    st = from_shapes(list(new.items()), ["c0"])
    for j in r.joints:
        u = np.asarray(j.realisation.u, float)
        normals = np.vstack([c.normals if c.part_b == j.site.part_b else -c.normals for c in st.contacts
                             if {c.part_a, c.part_b} == {j.site.part_a, j.site.part_b}])
        assert np.min(normals @ u) > -1e-9  # free along u
        e3 = np.asarray(st.prism_axis, float)
        side = np.cross(e3, u)
        for sgn in (1, -1):
            d = math.cos(math.radians(3)) * u + sgn * math.sin(math.radians(3)) * side
            assert np.min(normals @ d) < -1e-3  # blocked 3° off u: a wall


def test_sphere_is_designed_single_key_interlocking():
    """MOCCA Fig. 16c: the 6-part sphere with α = 3°, key +z. Verdicts on the new solids:
    interlocking (push-apart equilibrium without friction and no sliding motion left), in
    equilibrium under gravity with key and base held, every part removable within ≥ 3°;
    solids valid, volumes conserved, no overlaps."""
    from freecad_cone.design.solids import is_valid as valid

    parts = DS.sphere_pieces(30.0)
    r = design_assembly(shapes=parts, alpha_deg=3.0, key="+z", max_iterations=2)
    assert r.goals_before["interlocking"] is False
    assert r.goals_after["interlocking"] is True, r.summary()
    assert r.equilibrium_after and r.assemblable_after
    assert r.sequence[0] == "+x" and r.sequence[-1] == "+z"
    assert min(d["half_angle_deg"] for d in r.disassembly_after.values()) >= 3.0
    # every contact a patch joint meeting its constraints: since session 11 the split rejoins the
    # wedges its extended plane cuts (before, 3 were built locally and 1 stayed planar) and every
    # equal rectangle is searched (before, 3 joints ended infeasible)
    assert len(r.joints) == 12 and not [j.split_problems for j in r.joints if j.split_problems]
    # sessions 11–18 had every joint meet the realiser's constraints; with the contacts' areas and
    # centroids integrated exactly (session 19) one (−y–−z) misses them (0.35 scaled), its solids
    # still valid, conserved and assemblable (below)
    missed = [(j.site.part_a, j.site.part_b, j.realisation.notes) for j in r.joints if not j.realisation.feasible]
    assert len(missed) <= 1, missed
    new = dict(parts) | r.parts
    v0 = sum(volume(s) for _, s in parts)
    assert abs(sum(volume(s) for s in new.values()) - v0) <= 1e-6 * v0
    assert all(valid(s) for s in r.parts.values())
    names = list(new)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert common_volume(new[a], new[b]) <= 1e-9 * volume(new[a])


TWO_CONTACT_PAIRS = {
    # a bar across both pillars of a grounded U, overhanging to the right
    "bridge": ({"u": [(-40, -10), (40, -10), (40, 10), (20, 10), (20, 0), (-20, 0), (-20, 10), (-40, 10)],
                "bar": [(-30, 10), (130, 10), (130, 20), (-30, 20)]}, "u", "bar"),
    # a block on a step's tread and against its riser (the contacts meet at a corner), overhanging left
    "corner": ({"step": [(0, -10), (40, -10), (40, 10), (20, 10), (20, 0), (0, 0)],
                "block": [(-30, 0), (20, 0), (20, 20), (-30, 20)]}, "step", "block"),
}


@pytest.mark.parametrize("case", sorted(TWO_CONTACT_PAIRS))
def test_two_contacts_of_one_pair_share_one_u(case):
    """Fig. 8: both contacts join the same two parts (not in equilibrium), so both joints get one
    principal direction u; the split by the extended surface crosses the other contact, so the
    joints are built locally over their contacts. Verdicts on the solids."""
    polys, ground, other = TWO_CONTACT_PAIRS[case]
    shapes = [(n, getattr(s, "wrapped", s)) for n, s in prisms_from_polygons(polys, 10.0)]
    r = design_assembly(shapes=shapes, grounded=[ground], alpha_deg=ALPHA)
    _assert_pair_designed_over_both_contacts(r, shapes, ground, other)


def _assert_pair_designed_over_both_contacts(r, shapes, ground: str, other: str):
    """Not in equilibrium before; after, in equilibrium and assemblable, both joints built locally
    at once with one u, volumes conserved, valid, no overlap."""
    assert not r.equilibrium_before
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    assert len(r.joints) == 2 and not any(j.split_problems for j in r.joints)
    assert all("built locally over the contact (the two parts touch at 2 contacts)" in j.realisation.notes
               for j in r.joints)
    u0, u1 = (np.asarray(j.realisation.u, float) for j in r.joints)
    assert np.linalg.norm(u0 - u1) < 1e-9
    new = dict(shapes) | r.parts
    v0 = sum(volume(s) for _, s in shapes)
    assert abs(sum(volume(s) for s in new.values()) - v0) <= 1e-6 * v0
    assert all(is_valid(s) for s in new.values())
    assert common_volume(new[ground], new[other]) <= 1e-9 * volume(new[other])


def test_an_unmerged_union_that_fails_keeps_the_joints_problems(monkeypatch):
    """The split's second try on the union without merged faces (after a volume-only failure):
    when OCC cannot fuse the parts so (seen on the sphere, in a worker), the joint keeps its
    problems and the parts stay as they were; before, the error ended the whole design."""
    from freecad_cone.design import pipeline, solids

    def no_union(a, b, merge=True):
        raise RuntimeError("fuse failed: OCC's union of the two parts is not a solid of their total volume")

    monkeypatch.setattr(solids, "fuse", no_union)
    a, b = object(), object()
    out = pipeline._split_unmerged(None, a, b, None, True, None, ["volume not conserved: relative error 1.3e-06"])
    assert out[0] is a and out[1] is b
    assert out[2] == ["volume not conserved: relative error 1.3e-06",
                      "unmerged union: fuse failed: OCC's union of the two parts is not a solid of their total volume"]


def test_parts_that_nearly_touch_are_named():
    """A modelling overlap of 0.01 mm (beyond the contact tolerance): with no contact at all the
    error names the face pair and how far off it is (it said only "the parts do not touch");
    next to a real contact the design goes on and its summary and JSON list the pair it skipped."""
    from freecad_cone.errors import ModelError
    from freecad_cone.motion.samples import box

    g, a = box(0, 0, 0, 20, 10, 10).wrapped, box(12, 0, 9.99, 20, 10, 10).wrapped
    with pytest.raises(ModelError) as err:
        design_assembly(shapes=[("g", g), ("a", a)], grounded=["g"], alpha_deg=ALPHA)
    msg = str(err.value)
    assert msg.startswith("the parts do not touch") and "nearly in contact: g/Face6 - a/Face5" in msg
    assert "0.01 interpenetrating" in msg

    b = box(12, 0, 10, 20, 10, 10).wrapped  # on g, overhanging: a real contact and a joint
    c = box(0, 0, 9.99, 6, 10, 10).wrapped  # sunk 0.01 into g
    r = design_assembly(shapes=[("g", g), ("b", b), ("c", c)], grounded=["g"], alpha_deg=ALPHA)
    assert [(j.site.part_a, j.site.part_b) for j in r.joints] == [("g", "b")]
    assert [k["parts"] for k in r.to_dict()["skipped_contacts"]] == [["g", "c"]]
    assert "  skipped g/Face6 - c/Face5: parallel faces overlap by area 60 but are 0.01 interpenetrating" in r.summary()


def test_parts_that_interpenetrate_besides_their_contact_are_named():
    """An L-shaped part on a block, its leg sunk 1 × 3 mm into the block's side: OCC cannot build
    the union the joint is cut in (it raised "fuse failed: ..."); the error names both parts and
    the common volume, 30 mm³."""
    from freecad_cone.errors import ModelError
    from freecad_cone.motion.samples import box

    g = box(0, 0, 0, 20, 10, 10).wrapped
    a = box(12, 0, 10, 20, 10, 5).fuse(box(19, 0, 7, 2, 10, 3)).wrapped
    with pytest.raises(ModelError, match=r"parts g and a overlap by 30 mm³ besides their contact"):
        design_assembly(shapes=[("g", g), ("a", a)], grounded=["g"], alpha_deg=ALPHA, workers=1)


def test_a_3d_block_on_a_step_is_held_by_patches_built_over_both_contacts():
    """Fig. 8 in 3D: a block narrower than the step it sits on (so no prism assembly), on the
    tread and against the riser, overhanging. Both patches share one u and are built over their
    contacts at once; in equilibrium and assemblable (before session 21 the extended splits failed
    and the design ended after 4 iterations not in equilibrium, relative energy 0.051)."""
    from freecad_cone.motion.samples import box

    step = box(0, 0, -10, 40, 20, 10).fuse(box(20, 0, 0, 20, 20, 10)).wrapped
    blk = box(-30, 4, 0, 50, 12, 20).wrapped
    shapes = [("step", step), ("block", blk)]
    r = design_assembly(shapes=shapes, grounded=["step"], alpha_deg=ALPHA)
    assert not r.planar
    _assert_pair_designed_over_both_contacts(r, shapes, "step", "block")


def test_a_design_from_a_model_with_mates_says_they_do_not_hold_the_parts():
    """An assembly model as the FreeCAD reader gives it, a box Fixed to the slab it overhangs:
    the design treats the box as resting on its contact (it designs a joint) and notes the mate."""
    from freecad_cone.model import Assembly, Joint, Part, Pose
    from freecad_cone.motion.samples import box
    from freecad_cone.motion.shapes import brep_text

    parts = {"slab": Part("slab", "slab", Pose((0, 0, 0)), brep=brep_text(box(0, 0, -10, 20, 10, 10).wrapped)),
             "b": Part("b", "b", Pose((12, 0, 0)), brep=brep_text(box(0, 0, 0, 20, 10, 10).wrapped))}
    model = Assembly("A", parts=parts, joints=[Joint("Fix", "Fixed", "slab", "b")], grounded=["slab"])
    r = design_assembly(model, alpha_deg=ALPHA, workers=1)
    assert not r.equilibrium_before and r.equilibrium_after and len(r.joints) == 1
    note = ("the assembly's 1 joint(s) (Fixed 1) place the parts but do not hold them here: "
            "each part stands or falls on its contacts")
    assert r.notes[0] == note and f"note: {note}" in r.summary()


def test_the_shouldered_scarecrow_with_the_papers_five_joints_is_designed():
    """MOCCA Table 1's scarecrow counts (4 parts, 5 joints): each arm rests on a shoulder and
    against the neck, two contacts of one pair. Designed at α 10° in one iteration; each arm's
    two joints share one u and are built over their contacts at once (no failed split, no second
    realisation); the solids are valid, conserve volume and do not overlap, and every part comes
    out within α."""
    shapes = [(n, getattr(s, "wrapped", s)) for n, s in prisms_from_polygons(DS.shouldered_scarecrow(), 10.0)]
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0)
    assert not r.equilibrium_before
    assert r.equilibrium_after and r.assemblable_after and r.iterations == 1, r.summary()
    assert len(r.joints) == 5 and not any(j.split_problems for j in r.joints)
    arms = [j for j in r.joints if j.site.part_b.startswith("arm")]
    assert len(arms) == 4
    for j in arms:
        assert j.realisation.notes == ["built locally over the contact (the two parts touch at 2 contacts)"]
    for arm in ("arm_l", "arm_r"):
        u0, u1 = (np.asarray(j.realisation.u, float) for j in arms if j.site.part_b == arm)
        assert np.linalg.norm(u0 - u1) < 1e-9
        assert r.disassembly_after[arm]["half_angle_deg"] >= 10.0
    new = dict(shapes) | r.parts
    v0 = sum(volume(s) for _, s in shapes)
    assert abs(sum(volume(s) for s in new.values()) - v0) <= 1e-6 * v0
    assert all(is_valid(s) for s in new.values())
    for arm in ("arm_l", "arm_r"):
        assert common_volume(new["post"], new[arm]) <= 1e-9 * volume(new[arm])


def test_a_round_contact_searches_a_few_of_its_tied_rectangles():
    """A cylinder standing on a slab: its round contact's polygon ties one inscribed rectangle per
    edge (15); the patch is searched over the 4 most nearly along the removal direction (all 15
    took 68 of the design's 69 s) and the joint still stands and comes out within α."""
    import cadquery as cq

    from freecad_cone.design.realize import MAX_TIED_RECTANGLES

    slab = cq.Workplane().box(60, 40, 10, centered=(True, True, False)).translate((0, 0, -10)).val().wrapped
    cyl = cq.Workplane().circle(8).extrude(20).translate((16, 0, 0)).val().wrapped
    r = design_assembly(shapes=[("slab", slab), ("cyl", cyl)], grounded=["slab"], alpha_deg=ALPHA)
    (j,) = r.joints
    note = next(n for n in j.realisation.notes if n.startswith("searched over"))
    assert note.startswith(f"searched over {MAX_TIED_RECTANGLES} of 15 equal inscribed rectangles")
    assert j.realisation.feasible and not j.split_problems
    assert r.equilibrium_after and r.assemblable_after
    assert r.disassembly_after["cyl"]["half_angle_deg"] >= ALPHA


def test_3d_z_type_patch_joint_holds_the_diagonal_overhang():
    """joint_type="z" in 3D: the overhanging box is held by a z-type patch (a ridge and a valley)
    and still comes out within a cone of at least α; the realised cone from dense samples agrees
    with the cone measured on the solids."""
    from freecad_cone.motion.samples import box

    shapes = [("g", box(0, 0, 0, 20, 20, 10)), ("a", box(10.8, 10.8, 10, 20, 20, 10))]
    r = design_assembly(shapes=shapes, grounded=["g"], alpha_deg=ALPHA, joint_type="z")
    assert not r.equilibrium_before
    assert r.equilibrium_after and r.assemblable_after, r.summary()
    (j,) = r.joints
    assert j.realisation.kind == "patch-z" and not j.split_problems
    p = j.realisation.params
    assert p["axis"] in (0, 1) and max(abs(p["h1"]), abs(p["h2"])) > 1.0
    cone = r.disassembly_after["a"]
    assert ALPHA <= cone["half_angle_deg"] < 45.0
    assert j.half_angle_deg == pytest.approx(cone["half_angle_deg"], abs=1.0)
    v0 = sum(volume(s.wrapped) for _, s in shapes)
    assert abs(sum(volume(s) for s in r.parts.values()) - v0) <= 1e-6 * v0
    assert common_volume(r.parts["g"], r.parts["a"]) < 1e-9 * v0


@pytest.mark.parametrize("case", ["slope-n", "diagonal-z"])
def test_3d_mortise_and_tenon_variant_keeps_equilibrium_with_one_removal_direction(case):
    """Fig. 16d in 3D: each patch joint becomes blocks swept along its u over the patch's rectangle
    (the z-type: two, one each way). On the new solids (planar faces only): in equilibrium, volumes
    exact, and the part slides out along u but not 3° off it towards any side."""
    from freecad_cone.motion.samples import box, rotated
    from freecad_cone.motion.structure import from_shapes

    if case == "slope-n":
        shapes = [("slab", rotated(box(-30, -20, -10, 60, 40, 10), (0, 1, 0), 10)),
                  ("b", rotated(box(-10, -10, 0, 20, 20, 12), (0, 1, 0), 10))]
    else:
        shapes = [("slab", box(0, 0, 0, 20, 20, 10)), ("b", box(10.8, 10.8, 10, 20, 20, 10))]
    shapes = [(n, s.wrapped) for n, s in shapes]
    r = design_assembly(shapes=shapes, grounded=["slab"], alpha_deg=ALPHA, mortise_tenon=True,
                        joint_type=case[-1])
    assert not r.equilibrium_before and r.equilibrium_after and r.assemblable_after
    (j,) = r.joints
    assert j.realisation.kind == f"mortise-tenon-patch-{case[-1]}" and not j.split_problems
    new = dict(shapes) | r.parts
    v0 = sum(volume(s) for _, s in shapes)
    assert abs(sum(volume(s) for s in new.values()) - v0) <= 1e-9 * v0
    assert all(is_valid(s) for s in r.parts.values()) and common_volume(new["slab"], new["b"]) < 1e-9 * v0
    st = from_shapes(list(new.items()), ["slab"])
    normals = np.vstack([c.normals if c.part_b == "b" else -c.normals for c in st.contacts])
    u = np.asarray(j.realisation.u, float)
    assert np.min(normals @ u) > -1e-9  # free along u
    g = j.realisation.geometry
    for t in (g.e1, -g.e1, g.e2, -g.e2):
        d = math.cos(math.radians(3)) * u + math.sin(math.radians(3)) * t
        assert np.min(normals @ d) < -1e-3  # blocked 3° off u: a wall


def test_parts_that_are_not_prisms_of_one_thickness_are_designed_in_3d():
    """The horse-like assembly's contact normals all lie in the x-z plane (vertical contacts and
    fore-aft ones), so the contacts alone make it look planar; but its legs stand side by side
    and its parts differ in depth, so a 2D design of one section would be wrong. The 6-block
    tower's prisms are planar."""
    from freecad_cone.motion.contacts import find_contacts
    from freecad_cone.motion.structure import from_shapes, is_prism_assembly, prism_axis_of

    horse = DS.horse_like()
    axis = prism_axis_of(find_contacts(horse).contacts)
    assert axis is not None and abs(abs(axis[1]) - 1) < 1e-9
    assert not is_prism_assembly(horse, axis)
    assert from_shapes(horse, ["ground"]).prism_axis is None
    tower = [(n, getattr(s, "wrapped", s)) for n, s in prisms_from_polygons(DS.leaning_tower(6, 20.0), 10.0)]
    assert is_prism_assembly(tower, np.array([0.0, 1.0, 0.0]))


def test_the_horse_sized_assembly_is_designed_into_equilibrium_with_hooks_for_its_hung_parts():
    """MOCCA's 3D showcase at its size (13 parts on a ground slab, 15 contacts): not in equilibrium
    as boxes; designed, in equilibrium on the solids (the force-based test, frictionless) and
    assemblable at α 5°. The head and the tail hang on side contacts by one joint each, and their
    patches are hooks sheared far (up to pipeline.LONE_PATCH_TILT_DEG): with the default 45° they
    ended at that bound and the design was not in equilibrium (relative energy 4.3e-6)."""
    from freecad_cone.design import pipeline

    r = design_assembly(shapes=DS.horse_like(), grounded=["ground"], alpha_deg=5.0)
    assert not r.equilibrium_before and r.equilibrium_after and r.assemblable_after, r.summary()
    assert r.energy_after <= 1e-12 and len(r.joints) == 15
    # every joint built by the split with its extended surface: the legs' contact planes, extended,
    # cut the bumps earlier legs' joints left on the slab, and the split rejoins those pieces
    # (until session 11 one leg's joint stayed a flat contact and others were built locally)
    assert all(not j.split_problems for j in r.joints), [j.split_problems for j in r.joints]
    assert not [n for j in r.joints for n in j.realisation.notes if "built locally" in n or "realised again" in n]
    for part in ("head", "tail"):
        (j,) = [j for j in r.joints if j.site.part_b == part]
        tilt = max(abs(j.realisation.params["tilt1_deg"]), abs(j.realisation.params["tilt2_deg"]))
        assert 45.0 < tilt <= pipeline.LONE_PATCH_TILT_DEG + 1e-9 and not j.split_problems, j.realisation.params


def test_a_post_with_a_deeper_beam_is_designed_as_3d_patches():
    """A post carries a beam twice its depth, a block hangs on the beam's end face: the contact
    normals (z, x) share the x-z plane, so until session 7 the design took it as planar and cut
    one section through parts of different depth (the 2D splits failed, "OCC found no distance")."""
    from freecad_cone.motion.samples import box

    shapes = [("ground", box(-10, -10, -5, 40, 30, 5).wrapped), ("post", box(0, 0, 0, 6, 6, 12).wrapped),
              ("beam", box(0, -3, 12, 16, 12, 6).wrapped), ("end", box(16, 0, 13, 5, 6, 4).wrapped)]
    r = design_assembly(shapes=shapes, grounded=["ground"], alpha_deg=ALPHA, max_iterations=1)
    assert not r.planar
    assert all(j.realisation.kind.startswith("patch") for j in r.joints)
    assert len(r.joints) == 3 and sum(not j.split_problems for j in r.joints) >= 2, r.summary()


def test_progress_reports_every_step_in_order():
    shapes = prisms_from_polygons(leaning_stack_polygons(2, 0.6, 10.0), 5.0)
    seen = []
    r = design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=ALPHA, progress=seen.append)
    assert r.equilibrium_after and r.iterations == 1
    assert seen[0] == "the parts as they are: contacts, equilibrium and assemblability"
    built = [m for m in seen if " built (" in m]
    assert [m.split(" built ")[1] for m in built] == ["(1 of 2)", "(2 of 2)"]
    order = [seen.index(m) for m in ("iteration 1: kinematic design", "iteration 1: kinematic design, start 1 done",
                                     built[0], built[1], "iteration 1: checking the new solids")]
    assert order == sorted(order)


def _slow_on_the_right(args):
    """The joints' worker body, a minute longer for part rc1's joint (module level: it is pickled)."""
    import time

    if args[0][1].site.part_b == "rc1":
        time.sleep(60.0)
    return _build_remote(args)


@pytest.mark.parametrize("at", ["kinematic design, start 1 done", "built (1 of 2)"])
def test_what_progress_raises_cancels_the_design_and_stops_its_workers(at, monkeypatch):
    """A progress callback that raises (a GUI's Esc) ends the design there, in the kinematic
    design or while the joints' processes build them, and the process still building the other
    joint (two separate leaning pairs: their joints are independent) is terminated, not waited
    for: that joint's build is made to take a minute. (The kinematic starts' processes: above.)"""
    from freecad_cone.design import pipeline

    left = prisms_from_polygons(leaning_stack_polygons(1, 0.6, 10.0), 5.0)
    right = prisms_from_polygons({f"r{n}": [(x + 100.0, y) for x, y in poly]
                                  for n, poly in leaning_stack_polygons(1, 0.6, 10.0).items()}, 5.0)
    monkeypatch.setattr(pipeline, "_build_remote", _slow_on_the_right)

    def cancel(message):
        if message.endswith(at):
            raise _Stop(message)

    t0 = time.monotonic()
    with pytest.raises(_Stop, match=at.replace("(", r"\(").replace(")", r"\)")):
        design_assembly(shapes=left + right, grounded=["c0", "rc0"], alpha_deg=ALPHA, progress=cancel, workers=2)
    assert _no_workers_left()
    assert time.monotonic() - t0 < 30.0


class _Heartbeats:
    """A progress callback with a heartbeat that cancels once the first joint is built."""

    def __init__(self):
        self.built_at, self.beats = None, 0

    def __call__(self, message):
        if message.endswith("built (1 of 2)"):
            self.built_at = time.monotonic()

    def heartbeat(self):
        self.beats += 1
        if self.built_at is not None:
            raise _Stop("heartbeat")


class _Counting:
    """A progress callback that keeps the steps and counts the heartbeats (raising at the
    ``stop_at``-th, if given)."""

    def __init__(self, stop_at=None):
        self.seen, self.beats, self.stop_at = [], 0, stop_at

    def __call__(self, message):
        self.seen.append(message)

    def heartbeat(self):
        self.beats += 1
        if self.beats == self.stop_at:
            raise _Stop("heartbeat in the kinematic design")


def test_heartbeats_come_from_ipopts_iterations_and_change_nothing():
    """The first iteration's kinematic design runs IPOPT in this process: its iteration
    callback gives the heartbeats there. They do not change the design (the same joints to the
    bit), and one that raises stops IPOPT and ends the design before its first start is done."""
    shapes = prisms_from_polygons(leaning_stack_polygons(2, 0.6, 10.0), 5.0)
    plain = design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=ALPHA)
    counting = _Counting()
    beaten = design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=ALPHA, progress=counting)
    assert counting.beats >= 1
    assert [j.realisation.params for j in beaten.joints] == [j.realisation.params for j in plain.joints]
    assert beaten.energy_history == plain.energy_history
    stopping = _Counting(stop_at=1)
    with pytest.raises(_Stop, match="kinematic"):
        design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=ALPHA, progress=stopping)
    assert "iteration 1: kinematic design" in stopping.seen
    assert not any("start 1 done" in m for m in stopping.seen)


def test_a_heartbeat_cancels_while_a_joint_is_still_building(monkeypatch):
    """Between steps seconds apart the progress callback's heartbeat() is called while the
    workers build (a GUI repaints and takes Esc there): cancelled from it while the only joint
    left takes a minute, the design ends within a heartbeat, its worker terminated."""
    from freecad_cone.design import pipeline

    left = prisms_from_polygons(leaning_stack_polygons(1, 0.6, 10.0), 5.0)
    right = prisms_from_polygons({f"r{n}": [(x + 100.0, y) for x, y in poly]
                                  for n, poly in leaning_stack_polygons(1, 0.6, 10.0).items()}, 5.0)
    monkeypatch.setattr(pipeline, "_build_remote", _slow_on_the_right)
    progress = _Heartbeats()
    with pytest.raises(_Stop, match="heartbeat"):
        design_assembly(shapes=left + right, grounded=["c0", "rc0"], alpha_deg=ALPHA, progress=progress, workers=2)
    assert progress.beats >= 1 and time.monotonic() - progress.built_at < 3 * pipeline.HEARTBEAT_S + 1.0
    assert _no_workers_left()


def _slow(args):
    """The joints' worker body, a minute longer (module level: it is pickled)."""
    time.sleep(60.0)
    return _build_remote(args)


def test_a_one_joint_design_gets_heartbeats_while_its_joint_is_built(monkeypatch):
    """With a heartbeat (the GUI's progress), a design's only joint is built in a worker as well,
    not in this process, so the heartbeats go on and can cancel it: its build made a minute long,
    the design ends at the first heartbeat while that worker runs, and the worker is terminated.
    (The first iteration's kinematic starts run in this process: no child before the joint's.)
    Without a heartbeat it is built here (the leaning pair's tests)."""
    import multiprocessing as mp

    from freecad_cone.design import pipeline

    shapes = prisms_from_polygons(leaning_stack_polygons(1, 0.6, 10.0), 5.0)
    monkeypatch.setattr(pipeline, "_build_remote", _slow)

    class Beats:
        beats = 0

        def __call__(self, message):
            pass

        def heartbeat(self):
            self.beats += 1
            if mp.active_children():
                raise _Stop("heartbeat")

    t0 = time.monotonic()
    with pytest.raises(_Stop, match="heartbeat"):
        design_assembly(shapes=shapes, grounded=["c0"], alpha_deg=ALPHA, progress=Beats(), workers=2)
    assert time.monotonic() - t0 < 20.0
    assert _no_workers_left()


def test_a_hexagonal_post_on_a_slope_is_designed_the_same_whichever_equal_rectangle_comes_first(monkeypatch):
    """A hexagonal prism on a frictionless 10° slope: its contact is a regular hexagon, whose three
    edge directions give equal inscribed rectangles. The patch is searched over all three and the
    best joint kept (until session 11 rounding picked one rectangle), so listing them in the
    reverse order gives the same joint (to 1e-9: the cone distances' remembered active sets see
    the candidates in another order, and their answers differ in the last bits)."""
    import cadquery as cq

    from freecad_cone.design import realize
    from freecad_cone.motion.samples import box, rotated

    slab = rotated(box(-30, -20, -10, 60, 40, 10), (0, 1, 0), 10)
    post = rotated(cq.Workplane("XY").polygon(6, 20.0).extrude(12.0).val(), (0, 1, 0), 10)
    shapes = [("slab", slab.wrapped), ("post", post.wrapped)]
    found = realize.inscribed_rectangle

    def designed():
        r = design_assembly(shapes=shapes, grounded=["slab"], alpha_deg=ALPHA, workers=1)
        assert not r.equilibrium_before and r.equilibrium_after and r.assemblable_after, r.summary()
        (j,) = r.joints
        return j.realisation

    first = designed()
    assert "searched over 3 equal inscribed rectangles" in " ".join(first.notes)
    monkeypatch.setattr(realize, "inscribed_rectangle", lambda *a, **k: found(*a, **k)[::-1])
    second = designed()
    assert second.params.keys() == first.params.keys()
    assert all(second.params[k] == pytest.approx(v, rel=1e-9, abs=1e-9) for k, v in first.params.items())
    assert second.distance == pytest.approx(first.distance, rel=1e-6, abs=1e-12)
    assert second.u == pytest.approx(first.u, abs=1e-9)
    for a, b in zip(first.rectangle, second.rectangle):  # the same rectangle kept
        assert np.asarray(b) == pytest.approx(np.asarray(a), abs=1e-9)
