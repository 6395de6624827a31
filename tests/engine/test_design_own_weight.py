"""A joint that alone holds its part carries that part's weight as the joint itself leaves it
(``realize.OwnWeight``, ``realize.moved_section``, the pipeline's ``OWN_WEIGHT``)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import nnls
from test_design_lever_arms import ALPHA, _side_contact

from freecad_cone.design.kinematic import KinematicDesign, load_cases
from freecad_cone.design.pipeline import _own_weight, _thickness
from freecad_cone.design.realize import OwnWeight, moved_section, realise_planar
from freecad_cone.design.sites import find_sites
from freecad_cone.design.solids import split_prism_union
from freecad_cone.motion import shapes as S
from freecad_cone.motion.cones import planar_generalized_normals
from freecad_cone.motion.equilibrium import StaticSystem
from freecad_cone.motion.samples import prisms_from_polygons, rectangle


def test_the_moved_section_is_the_polygon_between_the_profile_and_the_chord():
    # a 3 × 2 box bulging into B (+normal) over a 10 mm chord, in a plane turned about z
    c, s = np.cos(0.3), np.sin(0.3)
    t_hat, n_hat = np.array([c, s, 0.0]), np.array([-s, c, 0.0])
    p1 = np.array([5.0, -2.0, 7.0])
    path = [(0, 0), (4, 0), (4, 2), (7, 2), (7, 0), (10, 0)]
    dense = np.vstack([np.linspace(a, b, 20, endpoint=False) for a, b in zip(path, path[1:])] + [np.array([path[-1]])])
    pts = p1 + dense[:, :1] * t_hat + dense[:, 1:] * n_hat
    area, moment = moved_section(pts, p1, p1 + 10 * t_hat, n_hat)
    assert area == pytest.approx(-6.0, rel=1e-12)  # B gives 3 × 2 mm² to A
    assert moment == pytest.approx(-6.0 * (p1 + 5.5 * t_hat + 1.0 * n_hat), rel=1e-12)
    back = moved_section(pts[::-1], p1, p1 + 10 * t_hat, n_hat)  # the same section, traversed from p2
    assert back[0] == pytest.approx(area, rel=1e-12) and back[1] == pytest.approx(moment, rel=1e-12)
    # into A instead: B gains it; several profiles at once
    mirrored = p1 + dense[:, :1] * t_hat - dense[:, 1:] * n_hat
    areas, moments = moved_section(np.stack([pts, mirrored]), p1, p1 + 10 * t_hat, n_hat)
    assert areas == pytest.approx([-6.0, 6.0], rel=1e-12)
    assert moments[1] == pytest.approx(6.0 * (p1 + 5.5 * t_hat - 1.0 * n_hat), rel=1e-12)


def test_the_extra_load_is_the_planar_wrench_of_the_moved_weight():
    st_polys = {"a": rectangle(0.0, 0.0, 20.0, 20.0), "b": rectangle(20.0, 0.0, 20.0, 20.0)}
    from freecad_cone.motion.structure import from_polygons

    system = StaticSystem(from_polygons(st_polys, grounded=["a"], depth=10.0), planar=True)
    per_area = np.array([[0.0, -0.01], [0.003, -0.009]])  # two load cases' weight per mm² (e1, e2)
    centroid = np.array([25.0, 5.0, 12.0])
    area = 4.0
    own = OwnWeight(per_area, area0=1.5, moment0=1.5 * np.array([21.0, 5.0, 3.0]))
    extra = own.extra_load(np.array([area]), (area * centroid)[None], system)[0]
    e1, e2, _ = system.basis
    for k, f in enumerate(per_area):
        force = f[0] * e1 + f[1] * e2
        now = planar_generalized_normals([centroid], [force * area], system.basis, system.ref, system.scale)[0]
        before = planar_generalized_normals([[21.0, 5.0, 3.0]], [force * 1.5], system.basis, system.ref,
                                            system.scale)[0]
        assert extra[k] == pytest.approx(now - before, rel=1e-12, abs=1e-15)


@pytest.fixture(scope="module")
def hung_block_with_its_own_weight():
    """The hung block's joint searched for the weight it leaves the block, and split."""
    site, ps, system, _ = _side_contact()
    st = system.structure
    report = find_sites(st, st.names, planar=True)
    kin = KinematicDesign(system, None, report, st.names, ALPHA).solve(load_cases(system, (0, 0, -1), None, None))
    assert kin.equilibrium
    shapes = {n: s.wrapped for n, s in prisms_from_polygons({"a": rectangle(0.0, 0.0, 20.0, 20.0),
                                                             "b": rectangle(20.0, 0.0, 20.0, 20.0)}, 10.0)}
    own = _own_weight(site, kin, system, _thickness(shapes["b"], st.prism_axis), None)
    rz = realise_planar(kin.cones[0], ps, system, kin.directions["b"], ALPHA, wrenches=kin.wrenches[0],
                        escalate_from=0.0, own_weight=own)
    split = split_prism_union(shapes["a"], shapes["b"], rz.geometry)
    return system, kin, own, rz, split


def test_the_wrench_a_lone_joint_is_searched_for_is_the_weight_its_part_has_after_the_split(
        hung_block_with_its_own_weight):
    system, kin, own, rz, split = hung_block_with_its_own_weight
    body = system.structure.body("b")
    volume, centroid = S.volume_centroid(split.part_b)
    assert abs(volume - body.volume) > 0.01 * body.volume  # the joint moves weight between the blocks
    # the realiser's section against the solids: B's volume and first moment
    area, moment = rz.section_moved
    thickness = _thickness(split.part_b, system.structure.prism_axis)
    assert thickness * area == pytest.approx(volume - body.volume, rel=1e-3)
    assert thickness * moment == pytest.approx(volume * centroid - body.volume * body.centroid, rel=1e-3)
    # the joint carries its block's weight as the split left it, in the kinematic load's units
    w0 = kin.wrenches[0][0]
    need = w0 - own.extra_load(np.array([area]), moment[None], system)[0, 0]
    weight = kin.wrench_loads[0][0][system.col["b"]:system.col["b"] + 3]  # the load on b before
    scale = volume / body.volume
    force = (weight[0] * system.basis[0] + weight[1] * system.basis[1]) * scale
    after = -planar_generalized_normals([centroid], [force], system.basis, system.ref, system.scale)[0]
    assert w0 == pytest.approx(-weight, rel=1e-6, abs=1e-9)  # alone: the joint carries b's whole weight
    assert need == pytest.approx(after, rel=2e-3, abs=1e-6)
    assert rz.wrench_miss <= 1e-6
    assert nnls(rz.rows.T, after / np.linalg.norm(after))[1] <= 2e-3


def test_the_tree_with_22_mm_branches_is_designed_when_the_arms_joints_carry_their_own_weight(monkeypatch):
    """Iteration 2 searches each lone arm's joint for the wrench it leaves the arm (the kinematic
    masses are iteration 1's solids; a candidate's section is counted against the one they hold):
    the solids are in equilibrium. Searched for the kinematic wrench alone, the same kinematic
    designs give solids that are not. (Without hooked ends or the s-type: with them, arms hooked at
    their ends carry the wrench either way.)"""
    import freecad_cone.design.pipeline as P
    import freecad_cone.design.realize as R
    from freecad_cone.design import samples as DS
    from freecad_cone.design.pipeline import design_assembly

    monkeypatch.setattr(R, "HOOKED_ENDS", False)
    monkeypatch.setattr(R, "FREE_FORM", False)

    shapes = prisms_from_polygons(DS.tree(branch=22.0), 10.0)
    r = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, max_iterations=2, workers=2)
    assert r.equilibrium_after and r.assemblable_after and r.iterations == 2, r.summary()
    monkeypatch.setattr(P, "OWN_WEIGHT", False)
    plain = design_assembly(shapes=shapes, grounded=["base"], alpha_deg=10.0, max_iterations=2, workers=2)
    assert plain.energy_history == pytest.approx(r.energy_history, rel=1e-6, abs=1e-15)
    assert not plain.equilibrium_after and plain.energy_after > 1e-9
