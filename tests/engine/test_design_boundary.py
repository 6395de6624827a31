"""Distance to the union's boundary in a 2D joint's plane (the realiser's margin constraint)."""

from __future__ import annotations

import numpy as np

from freecad_cone.design.boundary import PlanarRegion, section_loops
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
