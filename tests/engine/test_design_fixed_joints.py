"""Realised joints the kinematic design takes as they are (``kinematic.FixedJoint``, the pipeline's
``FIX_MISSED_JOINTS``), and kinematic designs whose constraints cannot all be met."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import nnls
from test_design_lever_arms import ALPHA, _side_contact

from freecad_cone.design.kinematic import CONVERGED, ENERGY_TOL, FixedJoint, KinematicDesign, load_cases
from freecad_cone.design.realize import realise_planar, realised_cone_box
from freecad_cone.design.sites import find_sites


@pytest.fixture(scope="module")
def hung_block():
    """A block hung on a side contact alone, its joint designed and realised once."""
    site, ps, system, _ = _side_contact()
    st = system.structure
    report = find_sites(st, st.names, planar=True)
    cases = load_cases(system, (0, 0, -1), None, None)
    kin = KinematicDesign(system, None, report, st.names, ALPHA).solve(cases)
    assert kin.equilibrium
    rz = realise_planar(kin.cones[0], ps, system, kin.directions["b"], ALPHA, wrenches=kin.wrenches[0],
                        escalate_from=0.0)
    assert rz.feasible and rz.wrench_miss < 1e-6
    box = realised_cone_box(rz.rows, rz.normals, kin.cones[0], system)
    return site, system, report, cases, rz, box


def test_a_fixed_joint_carries_the_wrench_with_its_own_normals_and_bounds_the_removal_direction(hung_block):
    site, system, report, cases, rz, box = hung_block
    st = system.structure
    kin = KinematicDesign(system, None, report, st.names, ALPHA, fixed={0: FixedJoint(box, rz.rows, rz.normals)}
                          ).solve(cases)
    assert kin.feasible and kin.equilibrium and kin.energy <= ENERGY_TOL
    assert kin.cones[0] is box  # the joint's place among the cones: no V̄ was designed there
    w = kin.wrenches[0][0]
    assert np.linalg.norm(w) > 0.5  # it carries the block's whole weight ...
    assert nnls(rz.rows.T, w)[1] <= 1e-9 * np.linalg.norm(w)  # ... with the realised normals alone
    e = kin.directions["b"]
    assert np.min(rz.normals @ e) >= math.sin(math.radians(ALPHA)) - 1e-7
    assert kin.assemblable


def test_a_kinematic_design_whose_constraints_cannot_be_met_is_no_equilibrium(hung_block):
    """A fixed joint with normals n̂ and −n̂: no removal direction is within 90° − α of both. IPOPT
    ends infeasible; whatever its energy there, the result is neither feasible nor an equilibrium."""
    site, system, report, cases, rz, box = hung_block
    st = system.structure
    rows = np.vstack([rz.rows[:1], -rz.rows[:1]])
    bad = FixedJoint(box, rows, np.vstack([site.normal, -site.normal]))
    kin = KinematicDesign(system, None, report, st.names, ALPHA, fixed={0: bad}).solve(cases)
    assert kin.status not in CONVERGED
    assert not kin.feasible and not kin.equilibrium and not kin.assemblable


@pytest.fixture(scope="module")
def scarecrow_25():
    from freecad_cone.design import samples as DS
    from freecad_cone.motion.samples import prisms_from_polygons

    return prisms_from_polygons(DS.scarecrow(), 10.0)


def test_an_infeasible_kinematic_design_ends_the_iterations(scarecrow_25, monkeypatch):
    """When the second iteration's kinematic design cannot meet its bounds and constraints, its
    cones are not realised: the first iteration's design stands, and a note says why."""
    from dataclasses import replace

    from freecad_cone.design.pipeline import design_assembly

    solve, calls = KinematicDesign.solve, []

    def infeasible_second(self, *a, **kw):
        r = solve(self, *a, **kw)
        calls.append(r)
        return r if len(calls) == 1 else replace(r, feasible=False, equilibrium=False,
                                                 status="Infeasible_Problem_Detected")

    monkeypatch.setattr(KinematicDesign, "solve", infeasible_second)
    r = design_assembly(shapes=scarecrow_25, grounded=["base"], alpha_deg=25.0, max_iterations=4, workers=2)
    assert len(calls) == 2
    assert r.iterations == 1 and len(r.energy_history) == 1 and not r.equilibrium_after
    assert any("cannot all be met (IPOPT: Infeasible_Problem_Detected)" in n for n in r.notes)


def test_the_extreme_rays_generate_the_same_cone_and_no_fewer_do():
    from freecad_cone.design.kinematic import _extreme_rays

    rng = np.random.default_rng(1)
    gens = rng.normal(size=(5, 3))
    gens[:, 2] = np.abs(gens[:, 2]) + 2.0  # a pointed cone about +z
    vectors = np.vstack([gens, rng.uniform(0.0, 1.0, size=(40, 5)) @ gens, gens[:2]])  # inner rays, twins
    keep = _extreme_rays(vectors)
    assert 3 <= len(keep) <= 5
    for v in vectors:
        assert nnls(vectors[keep].T, v)[1] <= 1e-9 * np.linalg.norm(v)
    for i in keep:
        others = [k for k in keep if k != i]
        assert nnls(vectors[others].T, vectors[i])[1] > 1e-6 * np.linalg.norm(vectors[i])
