"""Motion cones (MOCCA §3): generalised normals, largest circular cones, sampling, Fig. 2."""

import math

import numpy as np
import pytest

from freecad_cone.motion import analyse_stability, from_shapes, largest_circular_cone
from freecad_cone.motion import samples as sm
from freecad_cone.motion.cones import (
    contact_motion_cone,
    disassembly_cone,
    generalized_normals,
    planar_generalized_normals,
    sample_joint,
    sample_parametric_joint,
)

rng = np.random.default_rng(3)


def ring_of_normals(polar_deg, k=12):
    g = math.radians(polar_deg)
    return np.array([[math.sin(g) * math.cos(p), math.sin(g) * math.sin(p), math.cos(g)]
                     for p in np.linspace(0, 2 * math.pi, k, endpoint=False)])


def test_generalized_normal_is_the_power_of_a_rigid_motion():
    """n·v is the normal velocity n̂·(t + ω × (r − ref)) of the contact point under v = [t; ω]."""
    pts, nrm = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    ref, scale = np.array([0.3, -1.0, 2.0]), 7.0
    g = generalized_normals(pts, nrm, ref, scale)
    t, omega = rng.normal(size=3), rng.normal(size=3)
    expected = np.einsum("ij,ij->i", nrm, t + np.cross(omega, pts - ref))
    assert g @ np.concatenate([t, scale * omega]) == pytest.approx(expected, rel=1e-12)
    basis = (np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), np.array([0, -1.0, 0]))
    flat = pts.copy()
    flat[:, 1] = 0
    n2 = nrm.copy()
    n2[:, 1] = 0
    p2 = planar_generalized_normals(flat, n2, basis, ref * [1, 0, 1], scale)
    g2 = generalized_normals(flat, n2, ref * [1, 0, 1], scale)
    assert p2[:, 2] == pytest.approx(g2[:, 3:] @ basis[2])


@pytest.mark.parametrize("polar", [10.0, 35.0, 60.0])
def test_largest_cone_of_a_ring_of_normals(polar):
    c = largest_circular_cone(ring_of_normals(polar))
    assert c.half_angle_deg == pytest.approx(90.0 - polar, abs=1e-6)
    assert c.axis == pytest.approx([0, 0, 1], abs=1e-6)


def test_largest_cone_special_cases():
    assert largest_circular_cone(np.zeros((0, 3))).half_angle_deg == 180.0
    one = largest_circular_cone([[0, 1.0, 0]])
    assert one.half_angle_deg == pytest.approx(90.0) and one.axis == pytest.approx([0, 1, 0])
    slot = largest_circular_cone([[1.0, 0, 0], [-1.0, 0, 0]])  # sliding in a plane is left
    assert slot.half_angle_deg == 0.0 and slot.removable
    single = largest_circular_cone([[1.0, 0, 0], [-1.0, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]])
    assert single.half_angle_deg == 0.0 and single.removable  # only +z: a single-direction joint
    boxed = largest_circular_cone(np.vstack([np.eye(3), -np.eye(3)]))
    assert boxed.half_angle_deg == 0.0 and not boxed.removable


def test_largest_cone_is_maximal_against_brute_force():
    for _ in range(5):
        d0 = rng.normal(size=3)
        d0 /= np.linalg.norm(d0)
        n = rng.normal(size=(8, 3)) + 1.5 * d0
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        c = largest_circular_cone(n)
        s = math.sin(math.radians(c.half_angle_deg))
        assert np.min(n @ c.axis) == pytest.approx(s, abs=1e-9)
        dirs = rng.normal(size=(20000, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        assert np.max(np.min(dirs @ n.T, axis=1)) <= s + 1e-9
        # every direction on the cone's boundary separates: n̂·d ≥ 0
        u = np.cross(c.axis, [1.0, 0, 0] if abs(c.axis[0]) < 0.9 else [0, 1.0, 0])
        u /= np.linalg.norm(u)
        w = np.cross(c.axis, u)
        a = math.radians(c.half_angle_deg)
        rim = [math.cos(a) * c.axis + math.sin(a) * (math.cos(p) * u + math.sin(p) * w)
               for p in np.linspace(0, 2 * math.pi, 64)]
        assert np.min(np.array(rim) @ n.T) >= -1e-9


def test_largest_cone_by_nnls_agrees_with_the_qp_on_dense_steep_normals():
    """Lawson–Hanson's LDP by NNLS against the QP min ‖x‖² s.t. N x ≥ 1 solved by osqp (the
    method before it), on 800 noisy normals of a steep, tilted dome: the same axis and angle."""
    import scipy.sparse as sp

    from freecad_cone.motion._qp import QP

    _, nrm = sample_parametric_joint(dome(78.0), 800, (0, 1), (0, 1))
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    n = (nrm + 0.01 * rng.normal(size=nrm.shape)) @ q.T
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    c = largest_circular_cone(n)
    res = QP(sp.eye(3, format="csc"), np.zeros(3), sp.csc_matrix(n), np.ones(len(n)), np.full(len(n), np.inf)).solve()
    assert res.solved
    x = res.x / np.linalg.norm(res.x)
    assert c.axis == pytest.approx(x, abs=1e-7)
    assert c.half_angle_deg == pytest.approx(math.degrees(math.asin(np.min(n @ x))), abs=1e-7)
    assert 5.0 < c.half_angle_deg < 12.0  # 90° − 78° less the noise


def dome(theta_max_deg):
    """A spherical cap of polar extent θmax (unit sphere, normals outward): the exact disassembly
    cone of a part resting in it is K(+z, 90° − θmax)."""
    tm = math.radians(theta_max_deg)

    def surface(u, v):
        th, ph = u * tm, v * 2 * math.pi
        n = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
        return n, n

    return surface


def test_theorem_3_2_sampling_converges_from_outside():
    """Ṅ ⊆ N ⇒ V ⊆ Ṽ: subsets of a dense sampling give larger cones, approaching the exact one."""
    pts, nrm = sample_parametric_joint(dome(40.0), 4000, (0, 1), (0, 1))
    dense = largest_circular_cone(nrm).half_angle_deg
    assert dense == pytest.approx(50.0, abs=1e-6)
    angles = []
    for n in (4, 10, 50, 200):
        p, m = sample_joint(pts, nrm, n)
        assert len(p) == n
        angles.append(largest_circular_cone(m).half_angle_deg)
        # rigid motion cones too: any motion the dense joint admits, the sampled one admits
        v_dense = contact_motion_cone(pts, nrm)
        v_samp = contact_motion_cone(p, m)
        for _ in range(200):
            v = rng.normal(size=6)
            if v_dense.contains(v):
                assert v_samp.contains(v)
    assert all(a >= dense - 1e-9 for a in angles)
    assert angles[-1] - dense < 0.5  # 200 samples per 3D joint: within half a degree


def fig2_cones():
    builders = {"single-direction": sm.mortise_tenon, "planar": sm.planar_pair,
                "cone (curved)": lambda: sm.cone_joint(slope_deg=50.0),
                "cone (B-spline)": lambda: sm.cone_joint(slope_deg=50.0, nurbs=True),
                "cone (piecewise planar)": lambda: sm.pyramid_joint(slope_deg=50.0)}
    out = {}
    for name, build in builders.items():
        a, b = build()
        st = from_shapes([("base", a), ("top", b)], grounded=["base"])
        r = analyse_stability(st)
        assert r.equilibrium, name  # Fig. 2: all four are in equilibrium under gravity
        out[name] = (disassembly_cone(st.contacts, "top", ["base"]), st)
    return out


def test_fig2_disassembly_cones_nest():
    cones = fig2_cones()
    planar, single = cones["planar"][0], cones["single-direction"][0]
    assert planar.half_angle_deg == pytest.approx(90.0, abs=1e-6)
    assert single.half_angle_deg == 0.0 and single.removable
    for name in ("cone (curved)", "cone (B-spline)", "cone (piecewise planar)"):
        c = cones[name][0]
        assert c.half_angle_deg == pytest.approx(90.0 - 50.0, abs=0.5), name
        assert c.axis == pytest.approx([0, 0, 1], abs=1e-3)
        # nesting: the cone joint's removal cone lies inside the planar contact's, and the
        # single-direction joint's only direction (+z) lies inside the cone joint's
        a = math.radians(c.half_angle_deg)
        rim = np.array([[math.sin(a) * math.cos(p), math.sin(a) * math.sin(p), math.cos(a)]
                        for p in np.linspace(0, 2 * math.pi, 36)])
        assert all(planar.contains_direction(d) for d in rim)
        assert c.contains_direction([0, 0, 1])
        assert not c.contains_direction([math.sin(a + 0.05), 0, math.cos(a + 0.05)])
    assert not planar.contains_direction([1, 0, -0.01])
    curved = cones["cone (curved)"][1]
    assert [c.kind for c in curved.contacts].count("curved") == 1
    assert max(len(c.points) for c in curved.contacts) == 200


def test_largest_cone_of_dense_smooth_samples_is_not_lost():
    """1600 samples of a steep 3D z-type patch: osqp stops at its iteration limit on this QP
    (hundreds of nearly active rows) and the cone used to be reported empty; the SLSQP polish
    finds it, and it is the max-min value a brute-force search over directions finds."""
    from freecad_cone.design.profiles import BicubicPatch

    p = BicubicPatch.z_type([0, 0, 0], [1, 0, 0], [0, 1, 0], 8.0, 8.0, -6.1, -6.1, 1)
    g = np.linspace(0, 1, 40)
    S, T = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    n = p.normal(S, T)
    c = largest_circular_cone(n)
    assert c.axis is not None and 5.0 < c.half_angle_deg < 10.0
    s = math.sin(math.radians(c.half_angle_deg))
    assert np.min(n @ c.axis) == pytest.approx(s, abs=1e-9)
    # brute force: directions within 15° of +z, finely
    th, ph = np.meshgrid(np.radians(np.linspace(0, 15, 301)), np.linspace(0, 2 * math.pi, 721), indexing="ij")
    dirs = np.column_stack([(np.sin(th) * np.cos(ph)).ravel(), (np.sin(th) * np.sin(ph)).ravel(), np.cos(th).ravel()])
    best = np.max(np.min(dirs @ n.T, axis=1))
    assert best <= s + 1e-9 and best == pytest.approx(s, abs=2e-4)
