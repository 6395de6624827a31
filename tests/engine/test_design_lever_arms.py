"""The kinematic design's lever arms (``kinematic.rotational_reach``): the bound on how far past a
contact's end a joint can push, against the realiser itself, and the kinematic design keeping
within it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import nnls

from freecad_cone.design import samples as DS
from freecad_cone.design.kinematic import KinematicDesign, SiteCone, load_cases, rotational_reach
from freecad_cone.design.pipeline import _planar_site, _reach
from freecad_cone.design.realize import realise_planar
from freecad_cone.design.sites import find_sites
from freecad_cone.design.solids import fuse
from freecad_cone.motion.cones import planar_generalized_normals
from freecad_cone.motion.equilibrium import StaticSystem
from freecad_cone.motion.samples import prisms_from_polygons, rectangle
from freecad_cone.motion.structure import from_polygons, from_shapes

ALPHA = 5.0


def _bound(reach, half, gamma_deg, alpha_deg=ALPHA) -> float:
    """D_max (mm past the high end) from the constraint q·a ≥ b at equality: D = half / q."""
    ag = math.radians(alpha_deg + gamma_deg)
    a, b = rotational_reach(reach.height, reach.beyond[1], half, math.sin(ag), math.cos(ag))
    return half * a / b - half


@pytest.fixture(scope="module")
def side_contact():
    return _side_contact()


def _side_contact():
    """Two 20 × 20 blocks side by side: one vertical contact, nothing beyond its ends."""
    polys = {"a": rectangle(0.0, 0.0, 20.0, 20.0), "b": rectangle(20.0, 0.0, 20.0, 20.0)}
    shapes = {n: s.wrapped for n, s in prisms_from_polygons(polys, 10.0)}
    st = from_polygons(polys, grounded=["a"], depth=10.0)
    system = StaticSystem(st, planar=True)
    site = find_sites(st, st.names, planar=True).sites[0]
    union = fuse(shapes["a"], shapes["b"])
    ps = _planar_site(site, union, np.array([0.0, 1.0, 0.0]), 0.01 * st.length_scale, shapes["a"], shapes["b"])
    return site, ps, system, _reach(site, shapes["a"], shapes["b"])


def _push_past_the_end(side_contact, gamma_deg, past_mm) -> float:
    """The realiser's best joint for one push along n̂ ``past_mm`` past the high end, with the
    removal direction γ from n̂: the distance of that push to the joint's cone."""
    return _realise_push(side_contact, gamma_deg, past_mm)[1]


def _realise_push(side_contact, gamma_deg, past_mm, **kw):
    site, ps, system, _ = side_contact
    lo_x, hi_x = site.extents[0]
    L = system.scale
    flat = SiteCone(site, np.array([-math.pi / 2]), np.array([math.pi / 2]), np.array([-L / hi_x]),
                    np.array([L / -lo_x]))
    g = math.radians(gamma_deg)
    e = math.cos(g) * site.normal + math.sin(g) * site.tangents[0]
    p = site.centre + (hi_x + past_mm) * site.tangents[0]
    w = planar_generalized_normals([p], [site.normal], system.basis, system.ref, system.scale)[0]
    rz = realise_planar(flat, ps, system, e, ALPHA, wrenches=[w], **kw)
    return rz, float(nnls(rz.rows.T, w / np.linalg.norm(w))[1])


def test_the_reach_of_a_side_contact_is_its_depth_less_the_margin(side_contact):
    site, _, _, reach = side_contact
    assert site.span == pytest.approx(20.0)
    assert reach.height == pytest.approx(20.0 - 0.08 * 20.0)
    assert reach.beyond == pytest.approx((0.0, 0.0), abs=1e-6)  # OCC pads bounding boxes by 1e-7
    # at γ = 90° − α the joint is the flat contact in rotation: no push past the end
    assert _bound(reach, 10.0, 90.0 - ALPHA) == pytest.approx(0.0, abs=1e-6)
    assert _undercut_limit(reach.height, 90.0 - ALPHA) == pytest.approx(0.0, abs=1e-12)
    assert _bound(reach, 10.0, 45.0) == pytest.approx(reach.height / math.tan(math.radians(50.0)))


def _undercut_limit(height, gamma_deg, alpha_deg=ALPHA) -> float:
    """How far past the end any joint of that height can push, undercuts included: flanks tilted
    up to 90° − α + γ towards e and 90° − α − γ away, ``height`` apart along n̂."""
    return height / (math.tan(math.radians(alpha_deg + gamma_deg)) - math.tan(math.radians(gamma_deg - alpha_deg)))


@pytest.mark.parametrize("past, carried", [(0.7, True), (1.1, False)])
def test_the_realiser_carries_a_push_within_the_bound_and_none_past_the_undercut_limit(side_contact, past, carried):
    """γ 45°: the bound (no undercut) is 15.4 mm past the end, the limit with undercuts 52 mm. The
    realiser carries a push at 0.7 of the bound exactly; none carries one at 1.1 of the limit.
    (Measured in between, session 15: 30 mm carried, 40 mm missed by 0.048.)"""
    reach = side_contact[3]
    at = past * (_bound(reach, 10.0, 45.0) if carried else _undercut_limit(reach.height, 45.0))
    d = _push_past_the_end(side_contact, 45.0, at)
    assert (d < 1e-6) if carried else (d > 1e-2), d


def test_with_the_removal_direction_at_alpha_from_the_contact_no_push_past_the_end_is_carried(side_contact):
    """γ = 90° − α: the bound is 0. At the end the flat contact carries the push; 2 mm past it
    no joint does, its normals can tilt only towards e."""
    assert _push_past_the_end(side_contact, 90.0 - ALPHA, 0.0) < 1e-6
    assert _push_past_the_end(side_contact, 90.0 - ALPHA, 2.0) > 1e-2


def test_a_loaded_joint_whose_n_type_carries_its_load_is_not_searched_as_a_z_type(side_contact):
    """With ``escalate_from`` (the pipeline's), the n-type's carrying every wrench is enough: V̄'s
    faces, which the z-type might meet better, only break ties there. A push at the contact's end:
    the n-type carries it and misses the faces by ~1e-3, more than Z_WORTH_DISTANCE."""
    both, d_both = _realise_push(side_contact, 45.0, 0.0)
    n_only, d_n = _realise_push(side_contact, 45.0, 0.0, escalate_from=0.0)
    assert d_both < 1e-6 and d_n < 1e-6
    assert n_only.kind == "n" and n_only.evaluations < 0.7 * both.evaluations


def _violations(kin, reach, L: float) -> list[float]:
    """q·a − b of every site's two rotational faces, with the design's removal directions."""
    out = []
    sa, cb = math.sin(math.radians(ALPHA)), math.cos(math.radians(ALPHA))
    for c in kin.cones:
        s, e = c.site, kin.directions.get(c.site.part_b)
        if e is None:
            continue
        lo_x, hi_x = s.extents[0]
        cn, te = float(s.normal @ e), abs(float(s.tangents[0] @ e))
        sin_ag, cos_ag = sa * cn + cb * te, cb * cn - sa * te
        r = reach[s.index]
        for q, half, beyond in ((-c.theta_lo[0] * hi_x / L, hi_x, r.beyond[1]),
                                (c.theta_hi[0] * -lo_x / L, -lo_x, r.beyond[0])):
            a, b = rotational_reach(r.height, beyond, half, sin_ag, cos_ag)
            out.append(q * a - b)
    return out


def test_the_kinematic_design_keeps_its_lever_arms_within_reach():
    """Three courses of a 30° bonded tower: without the bound some rotational face asks for a
    push past what its joint can reach; with it none does, and the design still balances."""
    polys = DS.bonded_tower(3, 30.0)
    shapes = dict((n, s.wrapped) for n, s in prisms_from_polygons(polys, 10.0))
    st = from_shapes(list(shapes.items()), ["base"])
    system = StaticSystem(st, planar=True)
    rep = find_sites(st, st.names, planar=True)
    reach = {s.index: _reach(s, shapes[s.part_a], shapes[s.part_b]) for s in rep.sites}
    cases = load_cases(system, (0, 0, -1), None, None)
    free = KinematicDesign(system, None, rep, st.names, ALPHA).solve(cases)
    bounded = KinematicDesign(system, None, rep, st.names, ALPHA, reach=reach).solve(cases)
    assert free.equilibrium and bounded.equilibrium
    assert min(_violations(free, reach, system.scale)) < -1e-2
    assert min(_violations(bounded, reach, system.scale)) > -1e-6
