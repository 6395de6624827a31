"""Contact detection between solids (OCP) and between 2D polygons."""

import math
import sys

import numpy as np
import pytest

from freecad_cone.model import Assembly, ModelError, Part, Pose
from freecad_cone.motion import contacts_from_polygons, find_contacts, from_assembly, from_shapes
from freecad_cone.motion import samples as sm
from freecad_cone.motion.shapes import brep_text


def world(*named):
    return [(n, s.wrapped) for n, s in named]


def test_box_on_slab_polygon_area_normal():
    rep = find_contacts(world(("slab", sm.box(-50, -50, -10, 100, 100, 10)), ("box", sm.box(-10, 5, 0, 30, 20, 40))))
    assert len(rep.contacts) == 1 and not rep.skipped
    c = rep.contacts[0]
    assert (c.part_a, c.part_b, c.kind) == ("slab", "box", "planar")
    assert c.area == pytest.approx(600.0, rel=1e-9)
    assert c.normal == pytest.approx([0, 0, 1])  # from the slab into the box
    assert c.centroid == pytest.approx([5, 15, 0], abs=1e-9)
    assert sorted(map(tuple, np.round(c.points, 9))) == [(-10, 5, 0), (-10, 25, 0), (20, 5, 0), (20, 25, 0)]


def test_partial_overlap_is_the_common_region():
    rep = find_contacts(world(("a", sm.box(0, 0, 0, 10, 10, 10)), ("b", sm.box(6, -3, 10, 10, 8, 5))))
    (c,) = rep.contacts
    assert c.area == pytest.approx(4 * 5)
    assert c.centroid == pytest.approx([8, 2.5, 10])


@pytest.mark.parametrize("dz,word", [(0.5, "apart"), (-0.5, "interpenetrating")])
def test_gaps_and_overlaps_beyond_tolerance_are_reported(dz, word):
    shapes = world(("slab", sm.box(-50, -50, -10, 100, 100, 10)), ("box", sm.box(0, 0, dz, 10, 10, 10)))
    rep = find_contacts(shapes)
    assert not rep.contacts
    (s,) = rep.skipped
    assert word in s.reason and "0.5" in s.reason and (s.face_a, s.face_b) == ("Face6", "Face5")
    # rounding noise is far below the default tolerance (1e-6 × model size)
    assert rep.tolerance == pytest.approx(1e-6 * math.sqrt(100**2 + 100**2 + 20.5**2), rel=1e-2)
    loose = find_contacts(shapes, tol=0.6)
    assert len(loose.contacts) == 1 and loose.contacts[0].area == pytest.approx(100.0, rel=1e-6)


def test_edge_touching_is_no_contact():
    rep = find_contacts(world(("a", sm.box(0, 0, 0, 10, 10, 10)), ("b", sm.box(10, 0, 10, 10, 10, 10))))
    assert not rep.contacts


def test_rotated_pair_keeps_area_and_turns_its_normal():
    axis, angle = (1.0, 2.0, 0.5), 33.0
    a = sm.rotated(sm.box(-50, -50, -10, 100, 100, 10), axis, angle)
    b = sm.rotated(sm.box(-10, -15, 0, 20, 30, 40), axis, angle)
    (c,) = find_contacts(world(("a", a), ("b", b))).contacts
    expected = Pose.from_axis_angle(axis, math.radians(angle)).apply_vector([0, 0, 1])
    assert c.area == pytest.approx(600.0, rel=1e-6)
    assert c.normal == pytest.approx(expected, abs=1e-9)


def test_curved_cone_contact_is_sampled_on_the_cone():
    slope = 50.0
    a, b = sm.cone_joint(slope_deg=slope, radius=15.0, height=10.0)
    rep = find_contacts([("base", a.wrapped), ("top", b.wrapped)], samples=120)
    (c,) = [c for c in rep.contacts if c.kind == "curved"]
    assert len(c.points) == 120
    # outward normals of the boss lean 50° from +z; points lie on r = 15 − (z − 10)/tan 50°
    assert c.normals[:, 2] == pytest.approx(np.full(120, math.cos(math.radians(slope))), abs=1e-6)
    r = np.hypot(c.points[:, 0], c.points[:, 1])
    assert r == pytest.approx(15 - (c.points[:, 2] - 10) / math.tan(math.radians(slope)), abs=1e-6)
    top_r = 15 - 10 / math.tan(math.radians(slope))
    lateral = math.pi * (15 + top_r) * math.hypot(10, 15 - top_r)
    assert c.area == pytest.approx(lateral, rel=0.01)
    assert {c.kind for c in rep.contacts} == {"planar", "curved"} and len(rep.contacts) == 3


def test_polygon_contacts_and_orientation():
    rep = contacts_from_polygons({"ground": sm.rectangle(-5, -1, 10, 1), "a": sm.rectangle(0, 0, 2, 1),
                                  "b": sm.rectangle(2, 0, 1, 3), "c": sm.rectangle(-3, 0.05, 2, 1)}, depth=4.0)
    pairs = {(c.part_a, c.part_b): c for c in rep.contacts}
    assert set(pairs) == {("ground", "a"), ("ground", "b"), ("a", "b")}
    assert pairs[("ground", "a")].normal == pytest.approx([0, 0, 1])
    assert pairs[("a", "b")].normal == pytest.approx([1, 0, 0])  # from a into b
    assert pairs[("a", "b")].area == pytest.approx(1 * 4.0)
    assert pairs[("ground", "b")].points.shape == (4, 3)
    (s,) = rep.skipped
    assert (s.part_a, s.part_b) == ("ground", "c") and "apart" in s.reason


def test_from_assembly_places_local_breps():
    """Parts carry BREP in local coordinates and a placement; contacts are found in world coordinates."""
    slab_local = sm.box(0, 0, 0, 100, 100, 10)
    block_local = sm.box(-10, -10, -20, 20, 20, 20)  # its local origin at the top centre
    turn = Pose.from_axis_angle((0, 0, 1), math.radians(30), t=(50, 50, 30))
    asm = Assembly("A", parts={
        "Slab": Part("Slab", "Slab", Pose(), brep=brep_text(slab_local.wrapped)),
        "Block": Part("Block", "Block", turn, brep=brep_text(block_local.wrapped)),
    }, grounded=["Slab"])
    st = from_assembly(asm)
    (c,) = st.contacts
    assert c.area == pytest.approx(400.0, rel=1e-9) and c.centroid == pytest.approx([50, 50, 10])
    assert st.body("Block").centroid == pytest.approx([50, 50, 20])
    assert st.body("Block").volume == pytest.approx(8000.0)
    world_shapes = [("Slab", slab_local), ("Block", sm.rotated(block_local, (0, 0, 1), 30).translate((50, 50, 30)))]
    assert from_shapes(world_shapes).contacts[0].area == pytest.approx(c.area)
    asm.parts["Block"].brep = None
    with pytest.raises(ModelError, match="no BREP"):
        from_assembly(asm)


def test_plane_projection_in_closed_form_equals_occ():
    """The contact sampler projects onto planes in closed form; it must give OCC's answers
    (ShapeAnalysis_Surface.ValueOfUV, BRepLProp_SLProps) on a located, rotated box."""
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.gp import gp_Pnt
    from OCP.ShapeAnalysis import ShapeAnalysis_Surface

    from freecad_cone.design import solids as DSol
    from freecad_cone.motion import _occ_contacts as C
    from freecad_cone.motion.samples import box, rotated

    shape = rotated(box(-30, -20, -10, 60, 40, 10), (0.3, 1, 0.2), 17).wrapped
    rng = np.random.default_rng(0)
    faces = DSol.sub_shapes(shape, DSol.TopAbs_FACE)
    assert len(faces) == 6
    for f in faces:
        fs = C._FaceSampler(f)
        assert fs._plane is not None
        sa = ShapeAnalysis_Surface(fs.surface)
        for p in rng.uniform(-40, 40, (20, 3)):
            uv = sa.ValueOfUV(gp_Pnt(*p), 1e-9)
            assert np.allclose(fs.project(p, 1e-9), (uv.X(), uv.Y(), sa.Gap()), atol=1e-12, rtol=0)
        for u, v in rng.uniform(-20, 20, (10, 2)):
            p, n, jac = fs.point_normal_jacobian(u, v)
            props = BRepLProp_SLProps(fs.adaptor, u, v, 1, 1e-9)
            q, m = props.Value(), props.Normal()
            assert np.allclose(p, (q.X(), q.Y(), q.Z()), atol=1e-12, rtol=0)
            assert np.allclose(n, np.array([m.X(), m.Y(), m.Z()]) * (-1 if fs.flip else 1), atol=1e-14, rtol=0)
            assert jac == pytest.approx(props.D1U().Crossed(props.D1V()).Magnitude(), abs=1e-14)


def test_a_face_two_breps_do_not_share_is_found_as_one_contact():
    """The pieces of a split share the cut face; copies made apart (as a worker process returns a
    joint's pieces next to a part built by another) do not. The contacts must be the same:
    found as the same face geometrically (equal areas and boxes, points on both)."""
    from freecad_cone.design import solids as DSol
    from freecad_cone.design.profiles import PlanarProfile
    from freecad_cone.occ import dump_shapes, load_shapes

    X, Y, Z = np.eye(3)
    A, B = DSol.box((0, 0, -4), (10, 3, 4)), DSol.box((0, 0, 0), (10, 3, 5))
    prof = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], Z, Y, "n", (2.0, 1.5, 2.0))
    tool, _ = DSol.planar_joint_tool(prof, DSol.fuse(A, B))
    res = DSol.split_union(A, B, tool)
    (a,), (b,) = load_shapes(dump_shapes([res.part_a])), load_shapes(dump_shapes([res.part_b]))
    fa, fb = DSol.sub_shapes(a, DSol.TopAbs_FACE), DSol.sub_shapes(b, DSol.TopAbs_FACE)
    assert not any(f.IsSame(g) for f in fa for g in fb)

    def key(rep):
        return sorted((c.face_a, c.face_b, round(c.area, 9), len(c.points), c.kind) for c in rep.contacts)

    shared = find_contacts([("A", res.part_a), ("B", res.part_b)])
    apart = find_contacts([("A", a), ("B", b)])
    assert len(shared.contacts) == 1 and shared.contacts[0].kind == "curved"
    assert shared.contacts[0].area == pytest.approx(3.0 * prof.length(), rel=1e-4)  # sampled quadrature
    assert key(apart) == key(shared)
    assert np.allclose(apart.contacts[0].points, shared.contacts[0].points, atol=1e-12)


class _Stop(Exception):
    pass


def _slow_pair(pair):
    """A pair's contacts in a worker, 0.5 s slower for the first pair (module level: pickled)."""
    import time

    from freecad_cone.motion import contacts

    if pair == (0, 1):
        time.sleep(0.5 if _SLOW_S is None else _SLOW_S)
    return contacts._PAIR(pair)


_SLOW_S = None


@pytest.mark.parametrize("workers", [1, 2])
def test_the_contact_search_gets_heartbeats_and_a_raising_one_stops_it(monkeypatch, workers):
    """While the pairs are searched (in workers, or here between pairs) ``heartbeat()`` comes
    about every ``heartbeat_s``: with the first pair 0.5 s slower, several times; the report is
    the one without heartbeats. A heartbeat that raises ends the search at once, with a pair
    made a minute long, and the workers are terminated."""
    import multiprocessing as mp
    import time

    from freecad_cone.motion import contacts

    shapes = world(("slab", sm.box(-50, -50, -10, 100, 100, 10)), ("a", sm.box(-10, 5, 0, 30, 20, 40)),
                   ("b", sm.box(20, 5, 0, 10, 20, 40)))
    plain = find_contacts(shapes, workers=workers)
    monkeypatch.setattr(contacts, "_PAIR", contacts._pair_contacts_forked, raising=False)
    monkeypatch.setattr(contacts, "_pair_contacts_forked", _slow_pair)
    if workers == 1:  # serial: the pairs run in this process, so slow the finder itself
        slow_finder = contacts._PairContacts.__call__

        def call(self, i, j):
            if (i, j) == (0, 1):
                time.sleep(0.5)
            return slow_finder(self, i, j)

        monkeypatch.setattr(contacts._PairContacts, "__call__", call)
    beats = []
    rep = find_contacts(shapes, workers=workers, heartbeat=lambda: beats.append(time.monotonic()), heartbeat_s=0.05)
    assert len(beats) >= (3 if workers > 1 else 1)
    assert [(c.part_a, c.part_b, c.area) for c in rep.contacts] == \
        [(c.part_a, c.part_b, c.area) for c in plain.contacts]
    if workers == 1:
        return
    monkeypatch.setattr(sys.modules[__name__], "_SLOW_S", 60.0)

    def stop():
        raise _Stop("heartbeat")

    t0 = time.monotonic()
    with pytest.raises(_Stop):
        find_contacts(shapes, workers=workers, heartbeat=stop, heartbeat_s=0.05)
    assert time.monotonic() - t0 < 5.0
    deadline = time.monotonic() + 5.0
    while mp.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not mp.active_children()


def test_contacts_found_in_forked_workers_are_the_serial_ones():
    """A box split by a B-spline n-type joint (a curved contact between the pieces) beside a third
    box: with two worker processes the report has the same contacts, points and normals to the
    bit, in the same order."""
    from freecad_cone.design import solids as DS
    from freecad_cone.design.profiles import PlanarProfile

    x, y, z = np.eye(3)
    a, b = DS.box((0, 0, -4), (10, 3, 4)), DS.box((0, 0, 0), (10, 3, 5))
    res = DS.split_prism_union(a, b, PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], z, y, "n", (2.0, 1.5, 2.0),
                                                                ends="clamped"))
    shapes = [("a", res.part_a), ("b", res.part_b), ("c", DS.box((10, 0, -4), (4, 3, 9)))]
    serial, forked = find_contacts(shapes), find_contacts(shapes, workers=2)
    assert len(serial.contacts) == 3 and sum(c.kind != "planar" for c in serial.contacts) == 1
    assert [(c.part_a, c.part_b, c.kind, c.face_a, c.face_b) for c in forked.contacts] == \
        [(c.part_a, c.part_b, c.kind, c.face_a, c.face_b) for c in serial.contacts]
    for s, f in zip(serial.contacts, forked.contacts):
        assert np.array_equal(s.points, f.points) and np.array_equal(s.normals, f.normals) and s.area == f.area


def _box_split_by_a_joint():
    """A 10 × 3 × 9 box split at z = 0 by an n-type B-spline joint swept along y (the split's
    pieces share the joint face), its profile, and a third box beside it."""
    from freecad_cone.design import solids as DS
    from freecad_cone.design.profiles import PlanarProfile

    _, y, z = np.eye(3)
    a, b = DS.box((0, 0, -4), (10, 3, 4)), DS.box((0, 0, 0), (10, 3, 5))
    prof = PlanarProfile.from_contact([0, 0, 0], [10, 0, 0], z, y, "n", (2.0, 1.5, 2.0), ends="clamped")
    return DS.split_prism_union(a, b, prof), prof, DS.box((10, 0, -4), (4, 3, 9))


def _counted_on_curved_faces(monkeypatch, method: str) -> list[int]:
    """[calls]: ``_FaceSampler.<method>`` counted on the faces that are not planes."""
    from freecad_cone.motion import _occ_contacts as O

    calls, original = [0], getattr(O._FaceSampler, method)

    def counted(self, *args):
        calls[0] += self._plane is None
        return original(self, *args)

    monkeypatch.setattr(O._FaceSampler, method, counted)
    return calls


def test_points_far_from_a_curved_faces_box_skip_its_projection_and_change_nothing(monkeypatch):
    """The curved-contact sampling skips projecting a point onto a B-spline face when the point is
    farther than the tolerance from that face's bounding box (a projection there could only say
    "no contact"): the same report to the bit as with every point projected, with fewer
    projections (a box split by a B-spline joint beside a third box, and the cone joint)."""
    from freecad_cone.motion import _occ_contacts as O

    res, _, third = _box_split_by_a_joint()
    base, top = sm.cone_joint(slope_deg=50.0, radius=15.0, height=10.0, nurbs=True)
    cases = [[("a", res.part_a), ("b", res.part_b), ("c", third)], [("base", base.wrapped), ("top", top.wrapped)]]
    calls = _counted_on_curved_faces(monkeypatch, "project")
    projections = []
    for shapes in cases:
        calls[0] = 0
        pruned = find_contacts(shapes)
        n_pruned = calls[0]
        with monkeypatch.context() as m:
            m.setattr(O._FaceSampler, "far_from", lambda self, p, tol: False)
            calls[0] = 0
            every = find_contacts(shapes)
            n_every = calls[0]
        assert any(c.kind == "curved" for c in every.contacts)
        projections.append((n_pruned, n_every))
        assert [(c.part_a, c.part_b, c.kind, c.face_a, c.face_b) for c in pruned.contacts] == \
            [(c.part_a, c.part_b, c.kind, c.face_a, c.face_b) for c in every.contacts]
        for s, f in zip(every.contacts, pruned.contacts):
            assert np.array_equal(s.points, f.points) and np.array_equal(s.normals, f.normals) and s.area == f.area
    # the split box: most of its B-spline face's coarse points lie far from the third box's faces
    # (162 projections → 36); the cone's contact points all lie within each other's boxes
    assert projections[0][0] < 0.5 * projections[0][1] and projections[1][0] == projections[1][1]


def test_a_prism_assemblys_swept_joint_face_is_sampled_along_its_profile(monkeypatch):
    """A box split by a B-spline joint swept along y, beside a third box, the pieces apart (as a
    worker returns them) and shared: with ``prism_axis`` the joint's contact has the same area
    (to the square grid's quadrature error) and holds ≥ 50 distinct profile points for the planar
    analysis instead of 29, from a quarter of the surface evaluations (the opposite-normals
    prefilter's samples along the profile too); the third box's contacts are the same."""
    from freecad_cone.motion.cones import planar_generalized_normals
    from freecad_cone.occ import dump_shapes, load_shapes

    x, y, z = np.eye(3)
    res, prof, third = _box_split_by_a_joint()
    (pa,), (pb,) = load_shapes(dump_shapes([res.part_a])), load_shapes(dump_shapes([res.part_b]))
    calls = _counted_on_curved_faces(monkeypatch, "point_normal_jacobian")
    basis = (x, z, y)
    for pieces in ((res.part_a, res.part_b), (pa, pb)):
        shapes = [("a", pieces[0]), ("b", pieces[1]), ("c", third)]
        found = {}
        for axis in (None, y):
            calls[0] = 0
            found[axis is None] = (find_contacts(shapes, prism_axis=axis), calls[0])
        (square, n_square), (prism, n_prism) = found[True], found[False]
        assert n_prism < 0.3 * n_square
        assert [(c.part_a, c.part_b, c.kind) for c in square.contacts] == [(c.part_a, c.part_b, c.kind)
                                                                           for c in prism.contacts]
        for s, p in zip(square.contacts, prism.contacts):
            if s.kind == "planar":
                assert np.array_equal(s.points, p.points) and s.area == p.area
                continue
            assert p.area == pytest.approx(3.0 * prof.length(), rel=2e-4)
            assert s.area == pytest.approx(3.0 * prof.length(), rel=2e-3)
            profile_points = [len(np.unique(np.round(planar_generalized_normals(c.points, c.normals, basis), 9),
                                            axis=0)) for c in (s, p)]
            assert profile_points[0] <= 29 and profile_points[1] >= 50
