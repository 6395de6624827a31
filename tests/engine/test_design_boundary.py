"""Distance to the union's boundary in a 2D joint's plane (the realiser's margin constraint)."""

from __future__ import annotations

import numpy as np

from freecad_cone.design.boundary import PlanarRegion, cap_loops, section_loops
from freecad_cone.design.realize import BoundaryDistance, LoopDistance
from freecad_cone.design.solids import fuse
from freecad_cone.motion.samples import box


def _segment_distance(p, loops):
    """Exact distance of p to the loops' segments, every segment (brute force)."""
    best = np.inf
    for lp in loops:
        a, b = lp, np.roll(lp, -1, axis=0)
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        best = min(best, float(np.min(np.linalg.norm(p - a - t[:, None] * ab, axis=1))))
    return best


def _bricks():
    """Two 20 x 10 bricks of a 30 degree running-bond tower: the upper one rests on the lower
    one's last 4.23 mm (y is the prism axis), so the contact runs between two corners of the union."""
    lower = box(20.0, 0.0, 0.0, 20.0, 10.0, 10.0).wrapped
    upper = box(35.77, 0.0, 10.0, 20.0, 10.0, 10.0).wrapped
    return fuse(lower, upper)


def test_loop_distance_is_exact_where_vertex_samples_lose_the_short_contacts_margin():
    union = _bricks()
    spacing = 1.28  # 0.01 of the 14-brick tower's size, as the pipeline samples it
    loops = section_loops(union, (38.0, 5.0, 10.0), (0.0, 1.0, 0.0), spacing)
    region = PlanarRegion(loops, (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    exact, sampled = LoopDistance(loops, region), BoundaryDistance(np.vstack(loops), region)
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(34.0, 42.0, 400), np.full(400, 5.0), rng.uniform(8.0, 12.0, 400)])
    want = np.array([_segment_distance(p, loops) for p in pts])
    inside = region.inside(pts)
    np.testing.assert_allclose(np.abs(exact(pts)), want, atol=1e-12)
    assert np.all((exact(pts) < 0) == ~inside)
    # on the contact line 0.5 mm from the corner at x = 40: 0.5 mm from the boundary, more than the
    # margin 0.08 x 4.23 = 0.34 mm; the vertex samples less their chord error say 0
    p = np.array([[39.5, 5.0, 10.0]])
    assert abs(exact(p)[0] - 0.5) < 1e-9
    assert sampled(p)[0] < 0.34


def test_loop_distance_cells_give_every_segments_nearest_on_and_off_the_grid():
    """The per-cell candidate segments hold each point's nearest segment: the distances equal the
    brute force over every segment, near a curved section (a cylinder on a box: segments of two
    lengths), inside, outside and far off the grid (more than two cells beyond the loops)."""
    import cadquery as cq

    cyl = cq.Solid.makeCylinder(6.0, 10.0, cq.Vector(10, 0, 10), cq.Vector(0, 1, 0))
    union = cq.Solid.makeBox(20.0, 10.0, 10.0).fuse(cyl).clean().wrapped
    loops = section_loops(union, (10.0, 5.0, 5.0), (0.0, 1.0, 0.0), 1.0)
    region = PlanarRegion(loops, (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    exact = LoopDistance(loops, region)
    rng = np.random.default_rng(11)
    near = np.column_stack([rng.uniform(-2, 22, 600), np.full(600, 5.0), rng.uniform(-2, 18, 600)])
    far = np.column_stack([rng.uniform(-60, 80, 200), rng.uniform(0, 10, 200), rng.uniform(-60, 80, 200)])
    pts = np.vstack([near, far])
    got = exact(pts)
    want = np.array([_segment_distance(p, loops) for p in pts])
    np.testing.assert_allclose(np.abs(got), want, rtol=0, atol=1e-12)  # the far ones off the plane too
    # to the bit what the same arithmetic gives over every segment
    assert np.array_equal(np.abs(got), exact.to_every_segment(pts))
    assert np.all((got[:600] < 0) == ~region.inside(near))
    assert np.all(got[600:][np.abs(far[:, 0] - 10) > 20] < 0)  # outside the union
    assert len(exact(np.zeros((0, 3)))) == 0 and len(exact.shortfall(np.zeros((0, 3)), 1.0)) == 0
    # the realiser's margin shortfall skips the points whose cell is farther inside than the margin
    need = rng.uniform(0.0, 3.0, len(pts))
    fresh = LoopDistance(loops, region)
    short = fresh.shortfall(pts[:600], need[:600])
    assert np.array_equal(short, np.maximum(need[:600] - got[:600], 0.0))
    assert np.count_nonzero(short == 0) > 100 and np.count_nonzero(short > 0) > 100
    assert np.array_equal(fresh.shortfall(pts, need), np.maximum(need - got, 0.0))  # off the grid too
    unsigned = LoopDistance(loops)  # no inside test: every cell's bound counts
    assert np.array_equal(unsigned.shortfall(near, need[:600]), np.maximum(need[:600] - np.abs(got[:600]), 0.0))


def test_curved_edges_are_sampled_finer_than_lines():
    import cadquery as cq

    cyl = cq.Solid.makeCylinder(5.0, 10.0, cq.Vector(0, 0, 0), cq.Vector(0, 1, 0)).wrapped
    loops = section_loops(cyl, (0.0, 5.0, 0.0), (0.0, 1.0, 0.0), 1.0)
    pts = np.vstack(loops)
    # a circle of radius 5 sampled every 1/4 mm: ~126 points, chord error 0.25² / 40 < 2e-3
    assert len(pts) >= 120
    exact = LoopDistance(loops)
    q = np.array([[0.0, 5.0, 0.0], [2.0, 5.0, 1.0]])
    np.testing.assert_allclose(exact(q), [5.0, 5.0 - np.hypot(2.0, 1.0)], atol=2e-3)


def test_a_prisms_cap_gives_its_section_without_the_section_boolean():
    """The bricks and a cylinder on a box (curved edges): the cap's outline, moved to the section
    plane, is the section's (every point of each on the other's loops within their chord error);
    a shape with no single cap across the axis (tilted; two prisms side by side) gives None."""
    import cadquery as cq

    from freecad_cone.motion.samples import rotated

    cyl = cq.Solid.makeCylinder(6.0, 10.0, cq.Vector(10, 0, 10), cq.Vector(0, 1, 0))
    axis = (0.0, 1.0, 0.0)
    for union, origin, chord in ((_bricks(), (38.0, 5.0, 10.0), 1e-12),
                                 (cq.Solid.makeBox(20.0, 10.0, 10.0).fuse(cyl).clean().wrapped, (10.0, 4.0, 5.0),
                                  0.25 ** 2 / (8 * 6.0))):
        cut = section_loops(union, origin, axis, 1.0)
        cap = cap_loops(union, origin, axis, 1.0)
        assert len(cap) == len(cut) == 1
        assert np.allclose(np.vstack(cap)[:, 1], origin[1])
        assert np.abs(LoopDistance(cut)(np.vstack(cap))).max() <= chord + 1e-9
        assert np.abs(LoopDistance(cap)(np.vstack(cut))).max() <= chord + 1e-9
    tilted = rotated(box(0.0, 0.0, 0.0, 20.0, 10.0, 10.0), (1, 0, 0), 10.0).wrapped
    assert cap_loops(tilted, (10.0, 5.0, 5.0), axis, 1.0) is None
    apart = cq.Compound.makeCompound([cq.Solid.makeBox(5, 10, 5), cq.Solid.makeBox(5, 10, 5, cq.Vector(10, 0, 0))])
    assert cap_loops(apart.wrapped, (2.0, 5.0, 2.0), axis, 1.0) is None


def _leg():
    """Two 4 x 4 x 10 boxes stacked (a leg of the Horse-sized case): a 4 mm contact, margin 0.32 mm."""
    return box(0.0, 0.0, 0.0, 4.0, 4.0, 10.0).wrapped, box(0.0, 0.0, 10.0, 4.0, 4.0, 10.0).wrapped


def test_mesh_distance_is_exact_on_planar_faces_where_samples_miss_a_small_contacts_margin():
    from freecad_cone.design.boundary import surface_boundary, surface_triangles
    from freecad_cone.design.realize import MeshDistance

    union = fuse(*_leg())
    spacing = 2.0  # the pipeline's 3D step on a Horse-sized assembly (0.02 of its size)
    exact = MeshDistance(surface_triangles(union, spacing, 0.05 * spacing))
    sampled = BoundaryDistance(surface_boundary(union, spacing))
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0.05, 3.95, 300), rng.uniform(0.05, 3.95, 300), rng.uniform(8.0, 12.0, 300)])
    # inside a box: the distance to its nearest face
    x, y, z = pts.T
    want = np.min(np.column_stack([x, 4 - x, y, 4 - y, z, 20 - z]), axis=1)
    np.testing.assert_allclose(exact(pts), want, atol=1e-9)
    # the samples' chord error is more than the margin: a point 0.5 mm inside looks closer than 0.32 mm
    assert sampled.err > 0.32
    p = np.array([[0.5, 2.0, 10.2]])
    assert abs(exact(p)[0] - 0.5) < 1e-9 and sampled(p)[0] < 0.32


def test_patch_sites_take_the_exact_distance_only_where_the_samples_cannot_resolve_the_margin():
    from freecad_cone.design.pipeline import _patch_site
    from freecad_cone.design.realize import MeshDistance
    from freecad_cone.design.sites import find_sites
    from freecad_cone.motion.structure import from_shapes

    def site_of(a, b):
        st = from_shapes([("a", a), ("b", b)], ["a"], 1.0)
        return find_sites(st, ["a", "b"], False).sites[0]

    small = _leg()
    ps = _patch_site(site_of(*small), fuse(*small), 2.0, *small)
    assert isinstance(ps.boundary, MeshDistance)
    # 40 mm contacts (margin 3.2 mm) keep the samples at the same step
    large = box(0.0, 0.0, 0.0, 40.0, 40.0, 10.0).wrapped, box(0.0, 0.0, 10.0, 40.0, 40.0, 10.0).wrapped
    ps = _patch_site(site_of(*large), fuse(*large), 2.0, *large)
    assert isinstance(ps.boundary, BoundaryDistance)


def test_signed_sample_distance_takes_the_side_from_its_own_query_and_changes_nothing():
    """3D margins (``BoundaryDistance`` with a ``SurfaceSide``): where a point's nearest boundary
    sample is a face sample sampled once, that sample's tangent plane gives the side without the
    side's own KD query. The signed distances are the same to the bit as with that query."""
    import cadquery as cq

    from freecad_cone.design.boundary import SurfaceSide, surface_boundary

    cyl = cq.Solid.makeCylinder(6.0, 10.0, cq.Vector(10, 0, 10), cq.Vector(0, 1, 0))
    union = cq.Solid.makeBox(20.0, 10.0, 10.0).fuse(cyl).clean().wrapped
    pts, fpts, fnrm = surface_boundary(union, 1.0, with_normals=True)
    side = SurfaceSide(fpts, fnrm)
    fast = BoundaryDistance(pts, side)
    # face borders are sampled by both faces and by the edge: those samples keep the side's query
    assert 0 < np.count_nonzero(fast._side_of >= 0) < len(fpts)
    rng = np.random.default_rng(5)
    p = np.column_stack([rng.uniform(-2, 22, 4000), rng.uniform(-2, 12, 4000), rng.uniform(-2, 18, 4000)])
    d, nearest = fast.tree.query(p)
    assert np.count_nonzero(fast._side_of[nearest] >= 0) > 0.5 * len(p)  # the shortcut is taken
    want = np.maximum(d - fast.err, 0.0)
    want = np.where(side.inside(p), want, -want)
    got = fast(p)
    assert np.array_equal(got, want)


def test_surface_side_agrees_with_occs_classifier_outside_convex_edges():
    """A sample on a border of two faces has both faces' normals: with one of them, a point outside
    the convex edge whose nearest sample it is looked inside (behind the other face). Random points
    farther than twice the samples' chord error from the boundary: the same side as OCC's solid
    classifier, on a union with convex edges (the box's), concave ones (where the cylinder meets
    it) and curved faces."""
    import cadquery as cq
    from OCP.BRepClass3d import BRepClass3d_SolidClassifier
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_IN

    from freecad_cone.design.boundary import SurfaceSide, surface_boundary

    cyl = cq.Solid.makeCylinder(6.0, 10.0, cq.Vector(10, 0, 10), cq.Vector(0, 1, 0))
    union = cq.Solid.makeBox(20.0, 10.0, 10.0).fuse(cyl).clean().wrapped
    pts, fpts, fnrm = surface_boundary(union, 1.0, with_normals=True)
    signed = BoundaryDistance(pts, SurfaceSide(fpts, fnrm))
    rng = np.random.default_rng(5)
    p = np.column_stack([rng.uniform(-2, 22, 4000), rng.uniform(-2, 12, 4000), rng.uniform(-2, 18, 4000)])
    d = signed(p)
    clear = np.abs(d) > 2 * signed.err + 1e-6
    assert np.count_nonzero(clear) > 1500
    classifier = BRepClass3d_SolidClassifier(union)
    occ_inside = []
    for q in p[clear]:
        classifier.Perform(gp_Pnt(*map(float, q)), 1e-7)
        occ_inside.append(classifier.State() == TopAbs_IN)
    assert np.array_equal(np.array(occ_inside), d[clear] > 0)
