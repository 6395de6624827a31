"""Cone-joint solids (issue 6): exact B-spline joint faces, splitting two touching boxes, checks, STEP."""

import math

import numpy as np
import pytest

from freecad_cone.design import solids as S
from freecad_cone.design.profiles import BicubicPatch, PlanarProfile, inscribed_rectangle, inset_rectangle

X, Y, Z = np.eye(3)
T = 3.0  # thickness along the prism axis y


def boxes():
    return S.box((0, 0, -4), (10, T, 4)), S.box((0, 0, 0), (10, T, 5))  # A below, B above z = 0


def split_planar(profile):
    A, B = boxes()
    tool, surf = S.planar_joint_tool(profile, S.fuse(A, B))
    res = S.split_union(A, B, tool)
    return A, B, res, surf, S.check_split(res, A, B)


@pytest.mark.parametrize("kind,params", [("n", (2.0, 1.5, 2.0)), ("n", (1.0, -2.5, 3.0)), ("z", (1.5, 1.0, 1.2, 1.5))])
def test_planar_joint_split_is_valid_and_conserves_volume(kind, params):
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, kind, params)
    A, B, res, surf, chk = split_planar(p)
    assert chk.ok, chk.problems
    assert chk.valid_a and chk.valid_b and chk.closed and res.pieces_a == res.pieces_b == 1
    assert chk.volume_rel_error < 1e-9
    assert chk.overlap_volume < 1e-9 * min(chk.volume_a, chk.volume_b)
    # exact: part A gains T·∫g dx, the joint faces have area T·arc length
    assert chk.volume_a == pytest.approx(120.0 + T * p.area_between_chord(), rel=1e-9)
    assert chk.volume_b == pytest.approx(150.0 - T * p.area_between_chord(), rel=1e-9)
    assert chk.joint_area_a == pytest.approx(T * p.length(), rel=1e-8)
    assert chk.joint_area_b == pytest.approx(chk.joint_area_a, rel=1e-12)
    assert chk.joint_gap < 1e-9


def _max_edge_tolerance(shape) -> float:
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    exp, worst = TopExp_Explorer(shape, TopAbs_EDGE), 0.0
    while exp.More():
        worst = max(worst, S.BRep_Tool.Tolerance_s(TopoDS.Edge_s(exp.Current())))
        exp.Next()
    return worst


@pytest.mark.parametrize("kind,params,end_slopes", [
    ("n", (2.0, 1.5, 2.0), (0, 0)), ("n", (0.8, -3.5, 0.8), (0, 0)), ("z", (1.5, 1.0, 1.2, 1.5), (0, 0)),
    ("n", (2.0, 1.5, 2.0), (math.tan(math.radians(60)), -1.0)),  # hooked ends (steep, no kink here)
    ("z", (1.5, 1.0, 1.2, 1.5), (-math.tan(math.radians(45)), math.tan(math.radians(70))))])
def test_prism_split_is_exact_and_keeps_occ_tolerances(kind, params, end_slopes):
    """Two prisms split in their section and swept: volumes to 1e-12 (the 3D split of the same
    boxes by the swept face: the same volumes), edges within OCC's 1e-7, the joint face shared."""
    A, B = boxes()
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, kind, params, ends="clamped", end_slopes=end_slopes)
    res = S.split_prism_union(A, B, p)
    chk = S.check_split(res, A, B)
    assert chk.ok, chk.problems
    assert chk.volume_a == pytest.approx(120.0 + T * p.area_between_chord(), rel=1e-12)
    assert chk.volume_rel_error < 1e-13
    assert max(_max_edge_tolerance(res.part_a), _max_edge_tolerance(res.part_b)) < 2e-7
    shared = [f for f in S.sub_shapes(res.part_a, S.TopAbs_FACE)
              if any(f.IsSame(g) for g in S.sub_shapes(res.part_b, S.TopAbs_FACE))]
    # OCC's adaptive area integration misses more on a hooked face (steep at its ends): 6e-6 seen
    area_tol = 2e-5 if any(end_slopes) else 1e-7
    assert len(shared) == 1 and S.area(shared[0]) == pytest.approx(T * p.length(), rel=area_tol)
    tool, _ = S.planar_joint_tool(p, S.fuse(A, B))
    three_d = S.check_split(S.split_union(A, B, tool), A, B)
    assert three_d.volume_a == pytest.approx(chk.volume_a, rel=1e-9)


def test_prism_overlap_is_measured_in_2d_as_the_3d_common_measures_it():
    """The pieces of a planar split and the same pieces pushed 0.2 mm into each other: their overlap
    from the caps' 2D common equals OCC's 3D common (and is 0 where they only touch); a solid that
    is not a prism along the axis gets None (the 3D Boolean then decides)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeWedge
    from OCP.gp import gp_Trsf, gp_Vec

    A, B = boxes()
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (2.0, 1.5, 2.0), ends="clamped")
    res = S.split_prism_union(A, B, p)
    assert S.prism_common_volume(res.part_a, res.part_b, Y) == pytest.approx(0.0, abs=1e-12)
    chk = S.check_split(res, A, B, prism_axis=Y)
    assert chk.ok, chk.problems
    move = gp_Trsf()
    move.SetTranslation(gp_Vec(0.0, 0.0, -0.2))
    pushed = BRepBuilderAPI_Transform(res.part_b, move, True).Shape()
    two_d = S.prism_common_volume(res.part_a, pushed, Y)
    assert two_d > 0.2 * 4 * T  # at least the flat ends: 0.2 mm × 4 mm × T
    assert two_d == pytest.approx(S.common_volume(res.part_a, pushed), rel=1e-9)
    wedge = BRepPrimAPI_MakeWedge(10.0, T, 5.0, 0.0).Shape()  # its top tapers along Y: no prism along Y
    assert S.prism_common_volume(A, wedge, Y) is None
    assert S.prism_common_volume(A, B, Y) == pytest.approx(0.0, abs=1e-12)


def test_tool_is_turned_where_its_tangent_runs_into_the_part_that_goes_on():
    """A goes on 4 mm beyond the contact's right end, where the profile's end tangent dips into it:
    the straight continuation would end inside A (OCC: "a shell is not closed"), so that end's
    line is turned 15 degrees away from the chord (a kink, triple knot) and the split is exact."""
    A, B = S.box((0, 0, -4), (14, T, 4)), S.box((0, 0, 0), (10, T, 5))
    union = S.fuse(A, B)
    ext = 0.05 * float(np.linalg.norm(np.ptp(S.bbox_corners(union), axis=0)))
    for h, turned in ((1.5, False), (-1.5, True)):
        p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (2.0, h, 2.0))
        z_range = S.frame_range(union, p.frame.origin, p.frame.ez, ext)
        ends = S.extension_ends(p, union, ext, 0.5 * sum(z_range))
        tangents = (p.slope(0.0), p.slope(p.a))
        slopes = None if all(s == t for (s, _), t in zip(ends, tangents)) else tuple(s for s, _ in ends)
        if not turned:
            assert slopes is None
            continue
        assert slopes[0] == p.slope(0.0) and slopes[1] == pytest.approx(math.tan(math.radians(15)), abs=1e-12)
        sp = S.extended_profile_spline(p, ext, slopes)
        assert float(sp(p.a + ext)) == pytest.approx(float(p.height(p.a)) + slopes[1] * ext, abs=1e-12)
        for tool, ok in ((S.planar_joint_tool(p, union)[0], True), (S.planar_joint_face(p, z_range, ext)[0], False)):
            res = S.split_union(A, B, tool, union=union)
            chk = S.check_split(res, A, B)
            assert chk.ok is ok, chk.problems
        chk = S.check_split(S.split_union(A, B, S.planar_joint_tool(p, union)[0], union=union), A, B)
        assert chk.volume_a == pytest.approx(168.0 + T * p.area_between_chord(), rel=1e-7)
        assert chk.volume_rel_error < 1e-8 and chk.joint_gap < 1e-9


def test_tool_ends_short_between_the_parts_where_every_line_from_the_end_runs_in(monkeypatch):
    """A T-junction as on the 30 degree bonded tower: beyond the contact's left end a 0.2 mm
    channel runs between B's overhang and A's ledge, and a post of A stands in it 0.5 mm from
    the end. Every line from the end (the tangent, turned 15-45 degrees) enters A or B within the
    pad, so the tangent's line is cut short halfway to the post. The full line cuts the post in
    two; the split rejoins A's two pieces (:func:`solids._rejoined`), so that gives the same
    parts, and without the rejoin it fails."""
    A = S.fuse(S.fuse(S.box((0, 0, -4), (10, T, 4)), S.box((-3, 0, -4), (3, T, 3.9))),
               S.box((-0.7, 0, -0.1), (0.2, T, 0.15)))
    B = S.fuse(S.box((0, 0, 0), (10, T, 5)), S.box((-3, 0, 0.1), (3, T, 4.9)))
    union = S.fuse(A, B)
    ext = 0.05 * float(np.linalg.norm(np.ptp(S.bbox_corners(union), axis=0)))
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (2.0, 1.5, 2.0), ends="clamped")
    z_range = S.frame_range(union, p.frame.origin, p.frame.ez, ext)
    (s0, e0), (s1, e1) = S.extension_ends(p, union, ext, 0.5 * sum(z_range))
    assert ext > 0.7 and abs(s0) < 1e-12 and abs(s1) < 1e-12  # the clamped ends' tangents: the chord
    assert e0 == pytest.approx(0.25, abs=1e-6) and e1 == ext
    full_line = S.planar_joint_face(p, z_range, ext)[0]
    for tool in (S.planar_joint_tool(p, union)[0], full_line):
        chk = S.check_split(S.split_union(A, B, tool, union=union), A, B)
        assert chk.ok, chk.problems
        assert chk.volume_a == pytest.approx(S.volume(A) + T * p.area_between_chord(), rel=1e-9)
        assert chk.volume_rel_error < 1e-9 and chk.joint_gap < 1e-9
    with monkeypatch.context() as m:
        m.setattr(S, "_rejoined", lambda pieces, others: pieces)
        full = S.split_union(A, B, full_line, union=union)
        assert (full.pieces_a, full.pieces_b) == (2, 1) and not S.check_split(full, A, B).ok


def test_joint_face_is_the_exact_profile():
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (2.0, 1.5, 2.0))
    face, surf = S.planar_joint_face(p, (-1.0, 4.0), 0.5)
    assert surf.UDegree() == 3 and surf.VDegree() == 1 and not surf.IsURational()
    assert S.is_valid(face)
    u0, u1, v0, v1 = surf.Bounds()
    assert (u0, u1) == pytest.approx((-0.5, 10.5))
    for x in np.linspace(0, 10, 23):
        for v in (-1.0, 1.5, 4.0):
            q = surf.Value(x, v)
            assert [q.X(), q.Y(), q.Z()] == pytest.approx(p.point(x, v), abs=1e-12)
    # the extension continues the end tangents
    q = surf.Value(-0.5, 0.0)
    assert q.Z() == pytest.approx(-0.5 * p.slope(0.0), abs=1e-12)


def test_points_on_a_deep_hook_lie_on_its_tool():
    """A deep, steep n-type hook (height 2.2 over 2.3 mm, the shouldered scarecrow's): OCC's
    point–face distance misses the foot for some points of the swept profile (63 of 1203 here,
    0.17 mm off) and the split's check found no joint face; ``point_distance`` projects again."""
    from OCP.gp import gp_Pnt

    from freecad_cone.design.profiles import PlanarFrame

    ex, ey = np.array([0.45867834951626957, 0.0, -0.8886023698398687]), np.array([0.8886023698398687, 0.0,
                                                                                  0.45867834951626957])
    frame = PlanarFrame(np.array([15.0, 5.0, 56.0]), ex, ey, np.cross(ex, ey))
    prof = PlanarProfile(frame, 2.2933917475813477, 4.443011849199344, "n",
                         (0.9351168344764069, -2.199598187311823, 0.39999730533467603), "clamped")
    tool, _ = S.planar_joint_face(prof, (-11.0, 1.0), 5.66)
    pts = [gp_Pnt(*map(float, frame.to_world(x, float(prof.height(x)), z)))
           for x in np.linspace(0.0, prof.a, 401) for z in (-7.5, -5.0, -2.5)]
    assert max(S.point_distance(q, tool, 1e-6) for q in pts) < 1e-9
    # a point off the face stays off: its distance as the nearest of 20 001 points of the profile
    off = (1.0, float(prof.height(1.0)) + 0.25)
    xs = np.linspace(0.0, prof.a, 20001)
    nearest = float(np.min(np.hypot(xs - off[0], prof.height(xs) - off[1])))
    q = gp_Pnt(*map(float, frame.to_world(*off, -5.0)))
    assert S.point_distance(q, tool, 1e-6) == pytest.approx(nearest, abs=1e-6)


def test_a_tool_that_does_not_separate_the_parts_is_named():
    """Every piece on one side (the tool crossed A alone): the check says so, and does not fail
    on OCC's distance to an empty shape."""
    A, B = S.box((0, 0, 0), (10, 10, 10)), S.box((0, 0, 10), (10, 10, 10))
    union = S.fuse(A, B)
    res = S.SplitResult(union, S._as_one([]), union, A, 1, 0, [])
    chk = S.check_split(res, A, B)
    assert not chk.ok and chk.problems == ["the joint surface did not separate the parts: no solid for B"]


def test_tilted_principal_direction_split():
    g = math.radians(20)
    u = np.array([math.sin(g), 0, math.cos(g)])
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], u, Y, "n", (1.5, 1.2, 1.5))
    A, B, res, surf, chk = split_planar(p)
    assert chk.ok, chk.problems
    assert chk.volume_a == pytest.approx(120.0 + T * p.area_between_chord(), rel=1e-9)


def test_too_high_joint_is_reported():
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (2.0, 6.0, 2.0))  # B is only 5 high
    A, B, res, surf, chk = split_planar(p)
    assert not chk.ok and any("piece" in m for m in chk.problems)


def split_patch(h):
    A, B = S.box((0, 0, -4), (10, 8, 4)), S.box((0, 0, 0), (10, 8, 5))
    face = np.array([[0, 0, 0], [10, 0, 0], [10, 8, 0], [0, 8, 0]], float)
    c, e1, e2, l1, l2 = inset_rectangle(*inscribed_rectangle(face, Z), 1.0)
    patch = BicubicPatch.n_type(c, e1, e2, l1, l2, h)
    tool, surf = S.patch_joint_shell(patch, [[-1, -1, 0], [11, -1, 0], [11, 9, 0], [-1, 9, 0]])
    res = S.split_union(A, B, tool)
    return A, B, patch, res, S.check_split(res, A, B)


@pytest.mark.parametrize("h", [2.0, -1.5])
def test_patch_joint_split(h):
    A, B, patch, res, chk = split_patch(h)
    assert chk.ok, chk.problems
    assert chk.volume_rel_error < 1e-9 and chk.overlap_volume < 1e-9 * min(chk.volume_a, chk.volume_b)
    assert chk.volume_a == pytest.approx(320.0 + 9 / 16 * h * patch.l1 * patch.l2, rel=1e-9)
    # joint faces: the bump plus the flat rest of the 10 × 8 contact
    bump = S.area(S.patch_face(patch)[0])
    assert chk.joint_area_a == pytest.approx(80.0 - patch.l1 * patch.l2 + bump, rel=1e-8)
    assert bump > patch.l1 * patch.l2


def test_step_round_trip(tmp_path):
    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "z", (1.5, 1.0, 1.2, 1.5))
    _, _, res, _, chk = split_planar(p)
    _, _, _, res3, chk3 = split_patch(2.0)
    shapes = {"Part A/1": res.part_a, "Part B": res.part_b, "bump A": res3.part_a}
    paths = S.write_step(shapes, tmp_path)
    assert sorted(q.name for q in paths.values()) == ["Part_A_1.step", "Part_B.step", "bump_A.step"]
    for name, path in paths.items():
        back = S.read_step(path)
        solids = S.sub_shapes(back, S.TopAbs_SOLID)
        assert len(solids) == 1 and S.is_valid(back)
        assert S.volume(back) == pytest.approx(S.volume(shapes[name]), rel=1e-9)
        assert "MILLI" in path.read_text().upper()


def test_z_type_patch_joint_split():
    """The 3D z-type patch splits the union like the n-type: valid solids, volume exact to the patch's
    signed volume (ridge into B, valley into A)."""
    A, B = S.box((0, 0, -4), (10, 8, 4)), S.box((0, 0, 0), (10, 8, 5))
    face = np.array([[0, 0, 0], [10, 0, 0], [10, 8, 0], [0, 8, 0]], float)
    c, e1, e2, l1, l2 = inset_rectangle(*inscribed_rectangle(face, Z), 1.0)
    patch = BicubicPatch.z_type(c, e1, e2, l1, l2, 2.5, 1.0, 1)
    tool, _ = S.patch_joint_shell(patch, [[-1, -1, 0], [11, -1, 0], [11, 9, 0], [-1, 9, 0]])
    res = S.split_union(A, B, tool)
    chk = S.check_split(res, A, B)
    assert chk.ok, chk.problems
    assert chk.volume_rel_error < 1e-9 and chk.overlap_volume < 1e-9 * min(chk.volume_a, chk.volume_b)
    assert patch.volume_above_base() > 0  # the ridge is the larger bump
    assert chk.volume_a == pytest.approx(320.0 + patch.volume_above_base(), rel=1e-9)


def test_patch_tenon_moves_exact_blocks_and_refuses_one_that_leaves_the_part():
    A, B = S.box((0, 0, -4), (10, 8, 4)), S.box((0, 0, 0), (10, 8, 5))
    face = np.array([[0, 0, 0], [10, 0, 0], [10, 8, 0], [0, 8, 0]], float)
    c, e1, e2, l1, l2 = inset_rectangle(*inscribed_rectangle(face, Z), 1.0)
    res = S.patch_tenon(BicubicPatch.z_type(c, e1, e2, l1, l2, 2.0, 1.5, 0), A, B)
    chk = S.check_split(res, A, B)
    assert chk.ok, chk.problems
    # half the rectangle rises 2 into B, the other half sinks 1.5 into A
    assert chk.volume_a == pytest.approx(320.0 + 0.5 * l1 * l2 * (2.0 - 1.5), rel=1e-12)
    with pytest.raises(RuntimeError, match="leaves the part"):
        S.patch_tenon(BicubicPatch.n_type(c, e1, e2, l1, l2, 6.0), A, B)  # B is 5 high


def test_local_patch_split_matches_the_extended_split_and_spares_the_rest(monkeypatch):
    """The 3D local construction: on two boxes it gives the extended split's volumes; on an L-shaped
    A whose contact plane, extended, runs through A's other leg, the extended split cuts A in two
    (the split then rejoins the two pieces: the same parts as the local one's) while the local
    one leaves that leg alone."""
    A, B = S.box((0, 0, -4), (10, 8, 4)), S.box((0, 0, 0), (10, 8, 5))
    face = np.array([[0, 0, 0], [10, 0, 0], [10, 8, 0], [0, 8, 0]], float)
    c, e1, e2, l1, l2 = inset_rectangle(*inscribed_rectangle(face, Z), 1.0)
    patch = BicubicPatch.n_type(c, e1, e2, l1, l2, 2.0, [0.2, 0.0, 1.0])
    res = S.local_patch_split(patch, A, B)
    chk = S.check_split(res, A, B)
    assert chk.ok, chk.problems
    tool, _ = S.patch_joint_shell(patch, [[-1, -1, 0], [11, -1, 0], [11, 9, 0], [-1, 9, 0]])
    ext = S.split_union(A, B, tool)
    assert S.volume(res.part_a) == pytest.approx(S.volume(ext.part_a), rel=1e-9)
    bump = 9 / 16 * 2.0 * l1 * l2 * float(patch.u @ Z)  # heights along the tilted u: sheared, cos(tilt)
    assert S.volume(res.part_a) == pytest.approx(320.0 + bump, rel=1e-9)
    # A: a slab under B plus a leg rising beside B, through the plane z = 0 extended
    from freecad_cone.design.solids import fuse

    L = fuse(S.box((0, 0, -4), (15, 8, 4)), S.box((12, 0, 0), (3, 8, 6)))
    assert S.volume(L) == pytest.approx(624.0, rel=1e-12)
    B2 = S.box((0, 0, 0), (10, 8, 5))
    tool2, _ = S.patch_joint_shell(patch, [[-1, -1, 0], [16, -1, 0], [16, 9, 0], [-1, 9, 0]])
    with monkeypatch.context() as m:
        m.setattr(S, "_rejoined", lambda pieces, others: pieces)
        assert S.split_union(L, B2, tool2).pieces_a == 2  # the leg is cut off
    res2 = S.local_patch_split(patch, L, B2)
    ext2 = S.split_union(L, B2, tool2)  # the leg's two pieces rejoined: the same parts
    for r in (res2, ext2):
        chk2 = S.check_split(r, L, B2)
        assert chk2.ok, chk2.problems
        assert S.volume(r.part_a) == pytest.approx(624.0 + bump, rel=1e-9)
        assert S.volume(r.part_b) == pytest.approx(400.0 - bump, rel=1e-9)
    assert S.common_volume(res2.part_a, ext2.part_a) == pytest.approx(624.0 + bump, rel=1e-9)
    # the leg's faces the plane cut are merged again: the L's 8 faces with its top split into the
    # joint's ring and patch (both shared with B in the B-rep) and the rest
    faces_a, faces_b = S.sub_shapes(ext2.part_a, S.TopAbs_FACE), S.sub_shapes(ext2.part_b, S.TopAbs_FACE)
    assert len(faces_a) == 10 and sum(any(f.IsSame(g) for g in faces_b) for f in faces_a) == 2


def test_split_pieces_cross_processes_exactly_and_keep_their_shared_face():
    """What a design worker sends back: both pieces in one binary B-rep. The volumes come back
    exact, and the cut face stays one face of both; sent apart, they would share none."""
    from freecad_cone.occ import dump_shapes, load_shapes

    p = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (2.0, 1.5, 2.0))
    _, _, res, _, chk = split_planar(p)
    assert chk.ok, chk.problems

    def shared(a, b):
        fb = S.sub_shapes(b, S.TopAbs_FACE)
        return sum(any(f.IsSame(g) for g in fb) for f in S.sub_shapes(a, S.TopAbs_FACE))

    assert shared(res.part_a, res.part_b) >= 1
    a, b = load_shapes(dump_shapes([res.part_a, res.part_b]))
    assert S.volume(a) == S.volume(res.part_a) and S.volume(b) == S.volume(res.part_b)
    assert S.is_valid(a) and S.is_valid(b)
    assert shared(a, b) == shared(res.part_a, res.part_b)
    (a1,), (b1,) = load_shapes(dump_shapes([res.part_a])), load_shapes(dump_shapes([res.part_b]))
    assert shared(a1, b1) == 0


def test_two_touching_bricks_are_fused_with_occs_gluing_option(monkeypatch):
    """Two bricks of a 30° bonded tower, each already split by joints with its other neighbours
    (a design that went another way, session 16; ``data/bonded_tower_bricks_fuse.bin``). OCC's
    plain fuse of them took 18.5 s (face–face intersections of their B-spline faces); the glued
    one 0.03 s (bench figures in docs/design.md). The union is one valid solid of their total
    volume, with the faces the plain fuse gives (15 before merging, 11 after)."""
    from pathlib import Path

    from OCP.BOPAlgo import BOPAlgo_GlueShift
    from OCP.TopAbs import TopAbs_SOLID

    from freecad_cone.occ import load_shapes

    a, b = load_shapes((Path(__file__).parent / "data" / "bonded_tower_bricks_fuse.bin").read_bytes())
    glues, boolean = [], S.boolean

    def recording(op, *args, **kwargs):
        glues.append(op.Glue())
        return boolean(op, *args, **kwargs)

    monkeypatch.setattr(S, "boolean", recording)
    u = S.fuse(a, b)
    assert glues == [BOPAlgo_GlueShift]  # the glued fuse was taken: no plain one
    assert S.is_valid(u) and len(S.sub_shapes(u, TopAbs_SOLID)) == 1
    assert S.volume(u) == pytest.approx(S.volume(a) + S.volume(b), rel=1e-9)
    assert len(S.sub_shapes(u, S.TopAbs_FACE)) == 11
    assert len(S.sub_shapes(S.fuse(a, b, merge=False), S.TopAbs_FACE)) == 15
