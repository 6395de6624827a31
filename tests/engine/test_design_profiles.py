"""Parametric cone-joint profiles (MOCCA §5.1, Fig. 6/7/9): interpolation, exact derivatives, bounds."""

import math

import numpy as np
import pytest

from freecad_cone.design.profiles import (
    BicubicPatch,
    PlanarProfile,
    SoundnessLimits,
    control_points,
    inscribed_rectangle,
    inset_rectangle,
    param_bounds,
    soundness,
    unit_height_offsets,
)

X, Y, Z = np.eye(3)


def n_profile(h=1.5, w=2.0, L=10.0):
    return PlanarProfile.from_contact([0, 0, 0], [L, 0, 0], Z, Y, "n", (w, h, w))


def symmetric_n_max_slope(h, w, L):
    """Hand-derived natural cubic spline through (0,0),(w,0),(L/2,h),(L-w,0),(L,0): second derivatives
    M1 = M3 = m1, M2 = m2 from the tridiagonal system; the slope peaks where y'' = 0 on [w, L/2]."""
    a, b = w, L / 2 - w
    m1 = 9 * h / (b * (2 * a + 1.5 * b))
    m2 = -3 * h / b**2 - m1 / 2
    tau = m1 / (m1 - m2)
    inner = -m1 * b * (1 - tau) ** 2 / 2 + m2 * b * tau**2 / 2 + h / b - (m2 - m1) * b / 6
    return max(m1 * a / 3, inner)


@pytest.mark.parametrize("kind,params", [("n", (2.0, 1.5, 3.0)), ("z", (1.5, 1.0, 0.7, 2.0))])
def test_profile_interpolates_control_points_with_natural_ends(kind, params):
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, kind, params)
    xs, hs = control_points(kind, params, 10.0)
    assert p.height(xs) == pytest.approx(hs, abs=1e-12)
    assert p.curvature_term(np.array([0.0, 10.0])) == pytest.approx([0, 0], abs=1e-10)
    assert np.allclose(p.point(0.0), [0, 0, 0]) and np.allclose(p.point(10.0), [10, 0, 0])
    assert len(xs) == 2 + (3 if kind == "n" else 4)


def test_exact_derivatives_and_normals():
    p = n_profile()
    x = np.linspace(0.1, 9.9, 37)
    eps = 1e-6
    fd = (p.height(x + eps) - p.height(x - eps)) / (2 * eps)
    assert p.slope(x) == pytest.approx(fd, abs=1e-8)
    n, t = p.normal(x), p.tangent(x)
    assert np.linalg.norm(n, axis=1) == pytest.approx(1.0)
    assert np.einsum("ij,ij->i", n, t) == pytest.approx(0.0, abs=1e-14)
    assert np.all(n @ Z > 0)  # from A (below) into B (above, +u)


def test_slope_range_matches_hand_derived_spline():
    for h, w in [(1.5, 2.0), (0.7, 1.0), (3.0, 3.5)]:
        p = n_profile(h, w)
        lo, hi = p.slope_range()
        s = symmetric_n_max_slope(h, w, 10.0)
        assert hi == pytest.approx(s, rel=1e-12) and lo == pytest.approx(-s, rel=1e-12)
        xs = np.linspace(0, 10, 200001)
        assert np.max(p.slope(xs)) == pytest.approx(s, rel=1e-8)


def test_tilted_principal_direction_is_a_height_field_along_u():
    g = math.radians(25)
    u = np.array([math.sin(g), 0, math.cos(g)])
    p = PlanarProfile.from_contact([1, 0, 2], [9, 0, 2], u, Y, "n", (1.5, 1.0, 1.5))
    assert np.allclose(p.frame.ey, u)
    assert p.b == pytest.approx(8 * math.sin(g)) and p.a == pytest.approx(8 * math.cos(g))
    assert np.allclose(p.point(p.a), [9, 0, 2])
    # the joint is a graph over ex: points minus the chord are multiples of u
    x = np.linspace(0, p.a, 11)
    d = p.point(x) - p.frame.to_world(x, p.chord_slope * x)
    assert np.allclose(np.cross(d, u), 0, atol=1e-12)
    assert d @ u == pytest.approx(p.offset(x), abs=1e-12)
    with pytest.raises(ValueError):
        PlanarProfile.from_contact([0, 0, 0], [1, 0, 0], X, Y, "n", (0.2, 0.1, 0.2))  # u along the contact


def test_bounds_and_exact_soundness_include_the_spline_overshoot():
    lim = SoundnessLimits(below=4.0, above=5.0, margin=0.5, min_width=0.5)
    b = param_bounds("n", 10.0, lim)
    assert b == [(0.5, 8.5), (-3.5, 3.5), (0.5, 8.5)]
    assert len(param_bounds("z", 10.0, lim)) == 4
    assert soundness(n_profile(1.5), lim) == []
    (lo1, hi1), = unit_height_offsets("n", (2.0, 2.0), 10.0)
    assert hi1 == pytest.approx(1.0) and lo1 < 0  # the natural spline dips below the chord
    p = n_profile(3.0)
    assert p.offset_range() == pytest.approx((3.0 * lo1, 3.0), rel=1e-12)
    # h = -3.5 is inside the box bound but the overshoot then rises lo1*(-3.5) into B: fine here;
    # with a thin part B the exact check catches it
    thin = SoundnessLimits(below=4.0, above=0.35, margin=0.05, min_width=0.5)
    r = soundness(n_profile(-3.5), thin)
    assert r and "rises" in r[0]
    assert soundness(n_profile(4.6), lim) and "rises" in soundness(n_profile(4.6), lim)[0]
    with pytest.raises(ValueError):
        control_points("n", (6.0, 1.0, 5.0), 10.0)


def test_bicubic_patch_interpolates_and_is_the_closed_form_bump():
    h, l1, l2 = 2.0, 8.0, 6.0
    p = BicubicPatch.n_type([1, 1, 0], X, Y, l1, l2, h)
    g = np.linspace(0, 1, 4)
    S, T = np.meshgrid(g, g, indexing="ij")
    expect = np.zeros((4, 4))
    expect[1:3, 1:3] = h
    assert p.height(S.ravel(), T.ravel()).reshape(4, 4) == pytest.approx(expect, abs=1e-12)
    rng = np.random.default_rng(0)
    s, t = rng.random(50), rng.random(50)
    assert p.height(s, t) == pytest.approx(h * 81 / 4 * s * (1 - s) * t * (1 - t), abs=1e-12)
    eps = 1e-6
    gx = (p.height(s + eps, t) - p.height(s - eps, t)) / (2 * eps * l1)
    gy = (p.height(s, t + eps) - p.height(s, t - eps)) / (2 * eps * l2)
    assert p.gradient(s, t) == pytest.approx(np.column_stack([gx, gy]), abs=1e-7)
    assert p.volume_above_base() == pytest.approx(9 / 16 * h * l1 * l2, rel=1e-12)
    assert np.all(p.normal(s, t) @ Z > 0)
    assert p.point([0.5], [0.5])[0] == pytest.approx([5, 4, h * 81 / 64])


def test_inscribed_rectangle():
    c, e1, e2, l1, l2 = inscribed_rectangle([[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0]], Z)
    assert l1 * l2 == pytest.approx(12.0, rel=1e-6)
    assert np.allclose(np.cross(e1, e2), Z)
    c, e1, e2, l1, l2 = inscribed_rectangle([[0, 0, 0], [4, 0, 0], [0, 4, 0]], Z)
    assert l1 * l2 == pytest.approx(4.0, rel=1e-6)  # half the right triangle
    corners = [c, c + l1 * e1, c + l2 * e2, c + l1 * e1 + l2 * e2]
    assert all(p[0] >= -1e-9 and p[1] >= -1e-9 and p[0] + p[1] <= 4 + 1e-6 for p in corners)
    c2, _, _, m1, m2 = inset_rectangle(c, e1, e2, l1, l2, 0.25)
    assert (m1, m2) == pytest.approx((l1 - 0.5, l2 - 0.5))


def _inside_polygon(P, normal, pts, tol=1e-9):
    from scipy.spatial import ConvexHull

    n = np.asarray(normal, float) / np.linalg.norm(normal)
    t1 = np.cross(n, [1, 0, 0] if abs(n[0]) < 0.9 else [0, 1, 0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    q = lambda X: np.column_stack([(np.asarray(X) - P[0]) @ t1, (np.asarray(X) - P[0]) @ t2])  # noqa: E731
    eq = ConvexHull(q(P)).equations
    return bool(np.all(q(pts) @ eq[:, :2].T + eq[:, 2] <= tol))


def test_inscribed_rectangle_agrees_with_lps_over_the_aspect_ratio_and_lists_the_ties():
    """Per edge direction the largest rectangle is a concave program (SLSQP); checked against the
    independent method it replaced: an LP per aspect ratio (max l, the 4 corners inside every
    edge's half-plane), dense in the ratio. On a regular hexagon (circumradius R) the three edge
    directions tie at the central rectangle R × R·√3 (area √3 R²): ``ties=True`` lists all three,
    the one with a side nearest ``prefer`` first, its e1 along ``prefer``."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(7)
    for _ in range(4):
        k = int(rng.integers(3, 14))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        r = rng.uniform(4, 12, k)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        t1 = np.cross(n, [1, 0, 0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        P = (r * np.cos(ang) * 1.7)[:, None] * t1 + (r * np.sin(ang))[:, None] * t2 + [3.0, -2.0, 1.0]
        c, e1, e2, l1, l2 = inscribed_rectangle(P, n)
        assert np.cross(e1, e2) @ n == pytest.approx(1.0, abs=1e-12)
        assert _inside_polygon(P, n, [c, c + l1 * e1, c + l2 * e2, c + l1 * e1 + l2 * e2])
        from scipy.spatial import ConvexHull

        q = np.column_stack([(P - P[0]) @ t1, (P - P[0]) @ t2])
        hull = q[ConvexHull(q).vertices]
        best_lp = 0.0
        for e in np.roll(hull, -1, axis=0) - hull:
            R = np.column_stack([e, [-e[1], e[0]]]) / np.linalg.norm(e)
            H = hull @ R
            E = np.roll(H, -1, axis=0) - H
            out = np.column_stack([E[:, 1], -E[:, 0]])
            off = np.einsum("ij,ij->i", out, H)
            for ratio in np.exp(np.linspace(np.log(0.1), np.log(10.0), 61)):
                A = np.vstack([np.column_stack([out[:, 0], out[:, 1], out[:, 0] * i + out[:, 1] * j * ratio])
                               for i in (0, 1) for j in (0, 1)])
                res = linprog([0, 0, -1], A_ub=A, b_ub=np.tile(off, 4), bounds=[(None, None)] * 2 + [(0, None)])
                best_lp = max(best_lp, res.x[2] ** 2 * ratio)
        assert l1 * l2 >= best_lp * (1 - 1e-8)  # at least the LPs' best on the ratio grid
        assert l1 * l2 <= best_lp * 1.01  # and the grid (8 % apart in the ratio) comes close
    R = 5.0
    hexagon = [[R * np.cos(a), R * np.sin(a), 2.0] for a in np.radians(np.arange(0, 360, 60) + 10.0)]
    prefer = [np.cos(np.radians(100.0)), np.sin(np.radians(100.0)), 0.3]
    ties = inscribed_rectangle(hexagon, Z, prefer=prefer, ties=True)
    assert len(ties) == 3
    for c, e1, e2, l1, l2 in ties:
        assert l1 * l2 == pytest.approx(np.sqrt(3) * R ** 2, rel=1e-7)
        assert sorted((l1, l2)) == pytest.approx([R, R * np.sqrt(3)], rel=1e-6)
        assert c + 0.5 * (l1 * e1 + l2 * e2) == pytest.approx([0, 0, 2.0], abs=1e-6)  # centred
    ref = np.array([np.cos(np.radians(100.0)), np.sin(np.radians(100.0)), 0.0])
    # the sides run at 10°, 70°, 130° (+ 90°): 100° is along the first's long side (√3 R; its
    # short side R runs along the edges at 10°)
    assert ties[0][1] @ ref == pytest.approx(1.0, abs=1e-6) and ties[0][3] == pytest.approx(R * np.sqrt(3), rel=1e-6)
    assert all(max(abs(t[1] @ ref), abs(t[2] @ ref)) < 0.87 for t in ties[1:])
    assert inscribed_rectangle(hexagon, Z, prefer=prefer)[1] == pytest.approx(ties[0][1])
    # a square's four edges give one rectangle, also when prefer is halfway between its sides
    square = [[0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0]]
    assert len(inscribed_rectangle(square, Z, prefer=[1, 1, 0], ties=True)) == 1


def test_tilted_patch_normals_are_exact_and_its_boundary_stays_in_the_plane():
    """A sheared (tilted-u) n-type patch: normals equal the cross product of finite-difference
    tangents, and the rectangle's boundary is still in the contact plane (heights vanish there)."""
    d = np.array([0.4, -0.3, 1.0])
    p = BicubicPatch.n_type([0, 0, 0], [1, 0, 0], [0, 1, 0], 20.0, 10.0, 3.0, d)
    assert np.allclose(p.u, d / np.linalg.norm(d))
    for s, t in ((0.3, 0.6), (0.5, 0.5), (0.8, 0.1)):
        h = 1e-6
        ds = (p.point(s + h, t) - p.point(s - h, t))[0] / (2 * h)
        dt = (p.point(s, t + h) - p.point(s, t - h))[0] / (2 * h)
        n = np.cross(ds, dt)
        assert np.linalg.norm(n / np.linalg.norm(n) - p.normal(s, t)[0]) < 1e-8
    edge = np.linspace(0, 1, 7)
    assert np.allclose(p.point(edge, np.zeros(7))[:, 2], 0.0, atol=1e-12)
    assert np.allclose(p.point(np.ones(7), edge)[:, 2], 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="too close to the contact plane"):
        BicubicPatch.n_type([0, 0, 0], [1, 0, 0], [0, 1, 0], 20.0, 10.0, 3.0, [1.0, 0.0, 0.1])


@pytest.mark.parametrize("axis", [0, 1])
def test_z_type_patch_interpolates_and_is_the_closed_form_ridge_and_valley(axis):
    """3D z-type patch (our extension): heights h1, −h2 on the middle rows of the 4 × 4 grid give
    φ(s)·(9/2)·t(1−t), φ the cubic through (0, 0), (1/3, h1), (2/3, −h2), (1, 0); axis 1 swaps s and t."""
    h1, h2, l1, l2 = 2.0, 1.5, 8.0, 6.0
    p = BicubicPatch.z_type([1, 1, 0], X, Y, l1, l2, h1, h2, axis)
    g = np.linspace(0, 1, 4)
    S, T = np.meshgrid(g, g, indexing="ij")
    expect = np.zeros((4, 4))
    expect[1, 1:3], expect[2, 1:3] = h1, -h2
    if axis == 1:
        expect = expect.T
    assert p.height(S.ravel(), T.ravel()).reshape(4, 4) == pytest.approx(expect, abs=1e-12)
    rng = np.random.default_rng(1)
    s, t = rng.random(50), rng.random(50)
    a, b = (s, t) if axis == 0 else (t, s)
    # Lagrange cubic through the four nodes
    phi = (h1 * a * (a - 2 / 3) * (a - 1) / ((1 / 3) * (-1 / 3) * (-2 / 3))
           - h2 * a * (a - 1 / 3) * (a - 1) / ((2 / 3) * (1 / 3) * (-1 / 3)))
    assert p.height(s, t) == pytest.approx(phi * 4.5 * b * (1 - b), abs=1e-12)
    edge = np.linspace(0, 1, 9)
    for ss, tt in ((edge, 0 * edge), (edge, 0 * edge + 1), (0 * edge, edge), (0 * edge + 1, edge)):
        assert np.allclose(p.height(ss, tt), 0.0, atol=1e-12)  # the boundary stays in the contact plane
    eps = 1e-6
    gx = (p.height(s + eps, t) - p.height(s - eps, t)) / (2 * eps * l1)
    gy = (p.height(s, t + eps) - p.height(s, t - eps)) / (2 * eps * l2)
    assert p.gradient(s, t) == pytest.approx(np.column_stack([gx, gy]), abs=1e-7)
    # the volume above the base (from the Bézier poles) against the closed form: ∫φ is Simpson's
    # 3/8 rule, (3/8)(h1 − h2), and ∫(9/2)t(1−t) = 3/4
    assert p.volume_above_base() == pytest.approx(9 / 32 * (h1 - h2) * l1 * l2, rel=1e-12)
    with pytest.raises(ValueError, match="axis"):
        BicubicPatch.z_type([0, 0, 0], X, Y, l1, l2, h1, h2, 2)


@pytest.mark.parametrize("ends", ["natural", "clamped", "hooked"])
def test_cubic_pieces_are_scipys_spline_with_exact_extremes(ends):
    """profiles.CubicPieces (the realiser's fast spline) against scipy's make_interp_spline and a
    PPoly root search for the extremes of y and y', on random nodes (some nearly coincident);
    "hooked": clamped to random end slopes."""
    from scipy.interpolate import PPoly, make_interp_spline

    from freecad_cone.design.profiles import CubicPieces

    rng = np.random.default_rng(0)
    for _ in range(200):
        x = np.sort(rng.uniform(0, 10, rng.integers(4, 8)))
        y = rng.normal(size=len(x))
        if ends == "hooked":
            s0, s1 = rng.normal(scale=2.0, size=2)
            sp = make_interp_spline(x, y, k=3, bc_type=([(1, s0)], [(1, s1)]))
            cp = CubicPieces(x, y, "clamped", slopes=(s0, s1))
            assert cp(x[[0, -1]], 1) == pytest.approx([s0, s1], abs=1e-12)
        else:
            sp, cp = make_interp_spline(x, y, k=3, bc_type=ends), CubicPieces(x, y, ends)
        xq = np.linspace(x[0], x[-1], 97)
        for nu in range(3):
            ref = sp(xq, nu)
            assert np.max(np.abs(cp(xq, nu) - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))
        v, dv = cp.values_and_slopes(xq)
        assert np.array_equal(v, cp(xq)) and np.array_equal(dv, cp(xq, 1))
        for nu in (0, 1):
            pp = PPoly.from_spline(sp).derivative(nu) if nu else PPoly.from_spline(sp)
            roots = pp.derivative().roots(extrapolate=False)
            cand = np.concatenate([x, [t for t in np.atleast_1d(roots) if x[0] <= t <= x[-1]]])
            lo, hi = cp.extremes(nu)
            scale = max(1.0, np.max(np.abs(pp(cand))))
            assert lo == pytest.approx(np.min(pp(cand)), abs=1e-12 * scale)
            assert hi == pytest.approx(np.max(pp(cand)), abs=1e-12 * scale)
        assert cp.integral() == pytest.approx(sp.integrate(x[0], x[-1]), rel=1e-11, abs=1e-12)


def test_hooked_profile_turns_off_the_contact_line_at_its_ends():
    """A hooked profile (clamped to end slopes, realize.HOOK_MAX_DEG) still passes through the
    contact's end points and the control points; its offset leaves them at the given slopes, its
    B-spline (for OCC) is the same curve; natural ends with slopes are refused."""
    s0, s1 = math.tan(math.radians(50)), math.tan(math.radians(-30))
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (3.0, 1.5, 3.0), "clamped", (s0, s1))
    flat = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (3.0, 1.5, 3.0), "clamped")
    assert p.hooked and not flat.hooked
    assert p.offset(np.array([0.0, 10.0])) == pytest.approx([0.0, 0.0], abs=1e-12)
    assert p.offset(np.array([0.0, 10.0]), 1) == pytest.approx([s0, s1], abs=1e-12)
    assert flat.offset(np.array([0.0, 10.0]), 1) == pytest.approx([0.0, 0.0], abs=1e-12)
    xn, yn = p.nodes
    assert p.offset(xn) == pytest.approx(yn, abs=1e-12)
    xq = np.linspace(0, 10, 41)
    assert p.spline(xq) == pytest.approx(p.offset(xq), abs=1e-12)
    assert p.spline(xq, 1) == pytest.approx(p.offset(xq, 1), abs=1e-11)
    # the end slopes change the curve, not only the ends: 50° up at x = 0 lifts its first stretch
    assert p.offset(np.array([1.0]))[0] > flat.offset(np.array([1.0]))[0] + 0.3
    with pytest.raises(ValueError, match="clamped"):
        PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (3.0, 1.5, 3.0), "natural", (s0, 0.0))


def test_s_type_is_a_free_spline_over_evenly_spaced_nodes():
    """The s-type (our extension): the clamped, possibly hooked spline through (0, 0), (k·a/6, h_k)
    and (a, 0) — scipy's make_interp_spline through those points —, its bounds and soundness, and
    its mortise-and-tenon steps (one per node's cell, tiling the nodes' span)."""
    from scipy.interpolate import make_interp_spline

    from freecad_cone.design.profiles import S_NODES, S_TYPE, tenon_segments

    hs = (0.5, 1.8, -0.7, 2.2, 0.9)
    s0, s1 = 0.8, -1.3
    p = PlanarProfile.from_contact([0, 0, 0], [12, 0, 0], Z, Y, S_TYPE, hs, "clamped", (s0, s1))
    xs = np.linspace(0, 12, S_NODES + 2)
    assert np.array_equal(p.nodes[0], xs) and p.nodes[1] == pytest.approx([0, *hs, 0], abs=0)
    ref = make_interp_spline(xs, [0, *hs, 0], k=3, bc_type=([(1, s0)], [(1, s1)]))
    xq = np.linspace(0, 12, 97)
    assert p.offset(xq) == pytest.approx(ref(xq), abs=1e-12)
    assert p.offset(xq, 1) == pytest.approx(ref(xq, 1), abs=1e-11)
    lo, hi = p.offset_range()
    dense = ref(np.linspace(0, 12, 20001))
    assert lo == pytest.approx(dense.min(), abs=1e-7) and hi == pytest.approx(dense.max(), abs=1e-7)
    assert hi > max(hs)  # the spline overshoots its highest node
    lim = SoundnessLimits(below=3.0, above=2.5, margin=0.5, min_width=1.0)
    assert param_bounds(S_TYPE, 12.0, lim) == [(-2.0, 2.0)] * S_NODES
    assert any("rises" in r for r in soundness(p, lim))
    with pytest.raises(ValueError, match="too short"):
        param_bounds(S_TYPE, 5.0, lim)  # nodes 5/6 mm apart, closer than 1 mm
    steps = tenon_segments(S_TYPE, hs, 12.0)
    assert [h for _, _, h in steps] == list(hs)
    assert steps[0][0] == pytest.approx(1.0) and steps[-1][1] == pytest.approx(11.0)
    assert all(b[0] == pytest.approx(a[1]) for a, b in zip(steps, steps[1:]))
    with pytest.raises(ValueError, match="heights"):
        control_points(S_TYPE, hs[:4], 12.0)
