"""Assemblies of flat bars and revolute joints: mechanisms, the paper's Fig. 12 orderings, reinforcement."""

import numpy as np
import pytest

from freecad_cone.rigidity.analysis import analyse_rigidity
from freecad_cone.rigidity.builders import linkage_assembly

SQUARE = [(0, 0, 0), (100, 0, 0), (100, 100, 0), (0, 100, 0)]
FOUR_BAR = [[0, 1], [1, 2], [2, 3], [3, 0]]
H = 5.0  # element size, mm


def braced(d1=0.0, d2=0.0):
    """Fig. 12 (a): the four-bar with a short bar across corner 0 (legs d1) and one across corner 2 (legs d2)."""
    pts, bars = list(SQUARE), [list(b) for b in FOUR_BAR]
    if d1:
        pts += [(d1, 0, 0), (0, d1, 0)]
        bars[0], bars[3] = [0, 4, 1], [3, 5, 0]
        bars.append([4, 5])
    if d2:
        k = len(pts)
        pts += [(100, 100 - d2, 0), (100 - d2, 100, 0)]
        bars[1], bars[2] = [1, k, 2], [2, k + 1, 3]
        bars.append([k, k + 1])
    return linkage_assembly(pts, bars)


def test_four_bar_has_exactly_one_mechanism():
    r = analyse_rigidity(braced(), element_size=H)
    assert not r.rigid and r.n_mechanisms == 1
    assert r.lambda1 == 0.0 and r.lambda1_mass == 0.0 and r.lambda1_substructure > 0
    assert r.rigid_body_modes == 6 and r.trivial_modes == 0
    assert len(r.moving_parts) == 3  # relative to the reference bar, the other three move
    motion = {m["part"]: m for m in r.zero_modes[0]}
    # a parallelogram: the two side bars turn by the same angle about z, the far bar translates
    turning = [p for p in r.moving_parts if abs(motion[p]["angular_velocity"][2]) > 1e-9]
    sides = [np.array(motion[p]["angular_velocity"]) for p in turning]
    assert len(sides) == 2 and np.allclose(sides[0], sides[1], atol=1e-8)
    assert abs(sides[0][0]) < 1e-8 and abs(sides[0][1]) < 1e-8
    d = r.to_dict()
    assert d["rigid"] is False and d["zero_modes"] and set(d["time_s"]) >= {"stiffness", "eigen", "total"}


def test_grounded_four_bar_moves_the_other_three_bars():
    a = braced()
    a.grounded.append("Bar0")
    r = analyse_rigidity(a, element_size=H)
    assert r.rigid_body_modes == 0 and r.n_mechanisms == 1
    assert r.moving_parts == ["Bar1", "Bar2", "Bar3"]


def test_diagonal_bar_makes_it_rigid():
    r = analyse_rigidity(linkage_assembly(SQUARE, FOUR_BAR + [[0, 2]]), element_size=H)
    assert r.rigid and r.n_mechanisms == 0 and r.lambda1 > 0
    assert r.lambda1 == pytest.approx(r.eigenvalues[0]) and r.lambda1_mass > 0
    # the worst-case load f = (K + J)Δx* is self-equilibrated for a free assembly
    total = np.sum([v["force"] for v in r.worst_load.values()], axis=0)
    assert np.linalg.norm(total) < 1e-8 * np.abs(r.load).sum()


def test_fig12a_braces_order_the_rigidity():
    lam = [analyse_rigidity(a, element_size=H) for a in (braced(), braced(30), braced(30, 30), braced(60, 60))]
    assert not lam[0].rigid and all(r.rigid for r in lam[1:])
    values = [r.lambda1 for r in lam]
    assert values[0] == 0 < values[1] < values[2] < values[3]
    masses = [r.lambda1_mass for r in lam]
    assert masses[0] == 0 < masses[1] < masses[2] < masses[3]


def collinear(overlap):
    """Fig. 12 (b): two collinear bars pinned together at both ends of their overlap."""
    pts = [(0, 0, 0), (100, 0, 0), (100 - overlap, 0, 0), (200 - overlap, 0, 0)]
    return linkage_assembly(pts, [[0, 2, 1], [2, 1, 3]])


def test_fig12b_more_overlap_is_stiffer_and_jitter_is_weaker():
    short, long = collinear(20), collinear(50)
    tight = [analyse_rigidity(a, element_size=H) for a in (short, long)]
    # jitter: loose joints, 2e3 N/m instead of the default 1e4 N/m, set per joint name
    loose = [analyse_rigidity(a, element_size=H, joint_stiffness={j.name: 2e3 for j in a.joints})
             for a in (short, long)]
    assert all(r.rigid for r in tight + loose)
    assert tight[0].lambda1 < tight[1].lambda1 and loose[0].lambda1 < loose[1].lambda1
    assert loose[0].lambda1 < tight[0].lambda1 and loose[1].lambda1 < tight[1].lambda1


def test_reinforcement_suggestions_make_the_four_bar_rigid():
    r = analyse_rigidity(braced(), element_size=H, suggest=2)
    assert len(r.suggestions) == 2
    best = r.suggestions[0]
    assert best["score"] >= r.suggestions[1]["score"] > 0
    assert best["rigid_after"] and best["mechanisms_after"] == 0 and best["lambda1_after"] > 0
    assert best["part1"] != best["part2"]


def test_geometry_optimisation_raises_lambda1_of_a_tall_triangle():
    from freecad_cone.rigidity.linkage import LinkageModel, optimise_linkage

    tri = linkage_assembly([(0, 0, 0), (100, 0, 0), (25, 150, 0)], [[0, 1], [1, 2], [2, 0]])
    model = LinkageModel(tri, element_size=6.0)
    P = model.points.copy()
    lam, solved = model.lambda1(P)
    g = model.gradient(P, solved, [2])
    for c in (0, 1):  # the eigenvalue derivative uᵀ dA u against a finite difference of λ1 itself
        Pp, Pm = P.copy(), P.copy()
        Pp[2, c] += 0.5
        Pm[2, c] -= 0.5
        fd = (model.lambda1(Pp)[0] - model.lambda1(Pm)[0]) / 1.0
        assert g[2, c] == pytest.approx(fd, rel=0.02)
    out = optimise_linkage(tri, fixed_points=[0, 1], iterations=3, element_size=6.0)
    assert out["lambda1_before"] == pytest.approx(lam)
    assert out["lambda1_after"] > 1.03 * out["lambda1_before"]
    assert out["lambda1_after_remeshed"] > out["lambda1_before_remeshed"]
    assert out["points_after"][:2] == out["points_before"][:2]  # the fixed bottom edge stays
    assert np.all(np.diff(out["history"]) >= 0)


def _box_bar(name, p, q, z, width=8.0, height=5.0):
    """A FreeCAD-style bar: a box from pivot p to pivot q, pivots on its local edge y = 0 (as fc.samples)."""
    import cadquery as cq

    from freecad_cone.model import Part, Pose
    from freecad_cone.rigidity.builders import brep_text

    d = np.subtract(q, p)
    pose = Pose.from_axis_angle([0, 0, 1], np.arctan2(d[1], d[0]), [p[0], p[1], z])
    solid = cq.Workplane().box(float(np.hypot(*d)), width, height, centered=False)
    return Part(name, name, pose, brep=brep_text(solid))


def _pin(name, jtype, a, b, point):
    from freecad_cone.model import Joint, Pose

    at = Pose(point)
    return Joint(name, jtype, a.name, b.name, a.placement.inverse() * at, b.placement.inverse() * at)


def bar_triangle_with_a_block():
    """A triangle of three box bars pinned at their edges (no ``linkage`` spec), plus a block fixed under
    the grounded bar: what a FreeCAD document gives."""
    import cadquery as cq

    from freecad_cone.model import Assembly, Part, Pose
    from freecad_cone.rigidity.builders import brep_text

    A, B, C = (0.0, 0.0), (100.0, 0.0), (25.0, 150.0)
    ground, left, right = _box_bar("Ground", A, B, 0.0), _box_bar("Left", A, C, 5.0), _box_bar("Right", B, C, 10.0)
    block = Part("Block", "Block", Pose([40.0, 0.0, -20.0]),
                 brep=brep_text(cq.Workplane().box(20, 8, 20, centered=False)))
    joints = [_pin("PinA", "Revolute", ground, left, (*A, 5.0)), _pin("PinB", "Revolute", ground, right, (*B, 7.5)),
              _pin("PinC", "Revolute", left, right, (*C, 10.0)), _pin("Glue", "Fixed", ground, block, (50.0, 4.0, 0.0))]
    parts = {p.name: p for p in (ground, left, right, block)}
    return Assembly("Bars", parts=parts, joints=joints, grounded=["Ground"])


def test_geometry_optimisation_of_any_assembly_of_bars():
    from freecad_cone.rigidity.linkage import BarLinkage, optimise_bar_linkage

    a = bar_triangle_with_a_block()
    model = BarLinkage(a, element_size=6.0)
    assert [n["part"] for n in model.not_bars] == ["Block"] and model.not_bars[0]["reason"].startswith("not slender")
    assert model.normal is not None and abs(model.normal[2]) == pytest.approx(1.0)
    assert set(model.bars) == {"Ground", "Left", "Right"}
    # the ends of each bar are its outermost joint points; the block's joint is a middle point of Ground
    assert len(model.bars["Ground"]["vertices"]) == 3
    out = optimise_bar_linkage(a, iterations=2, element_size=6.0)
    assert "error" not in out and out["lambda1_after"] > 1.02 * out["lambda1_before"] > 0
    assert np.all(np.diff(out["history"]) >= 0)
    moved = {name: np.subtract(j["after"], j["before"]) for name, j in out["joints"].items()}
    # the grounded bar's and the block's joint points stay; the apex moves in the plane of the linkage
    for name in ("PinA", "PinB", "Glue"):
        assert np.abs(moved[name]).max() == 0.0
    assert np.linalg.norm(moved["PinC"][:2]) > 1.0 and moved["PinC"][2] == pytest.approx(0.0, abs=1e-12)
    assert out["not_bars"] == model.not_bars


def test_generic_bar_model_reproduces_the_linkage_builder_values():
    from freecad_cone.rigidity.linkage import BarLinkage, LinkageModel

    tri = linkage_assembly([(0, 0, 0), (100, 0, 0), (25, 150, 0)], [[0, 1], [1, 2], [2, 0]])
    lam_spec, _ = LinkageModel(tri, element_size=6.0).lambda1(np.asarray(tri.linkage["points"], float))
    del tri.linkage
    generic = BarLinkage(tri, element_size=6.0)
    lam, solved = generic.lambda1(generic.points)
    assert lam == pytest.approx(lam_spec, rel=1e-9)
    # the eigenvalue derivative against a finite difference of λ1, for the apex moving along x
    P = generic.points.copy()
    apex = int(np.argmax(P[:, 1]))
    g = generic.gradient(P, solved)
    Pp, Pm = P.copy(), P.copy()
    Pp[apex, 0] += 0.5
    Pm[apex, 0] -= 0.5
    assert g[apex, 0] == pytest.approx(generic.lambda1(Pp)[0] - generic.lambda1(Pm)[0], rel=0.02)


def test_optimize_reports_parts_that_are_not_bars():
    import cadquery as cq

    from freecad_cone.model import Assembly, Part, Pose
    from freecad_cone.rigidity.builders import brep_text

    cube = Part("Cube", "Cube", Pose(), brep=brep_text(cq.Workplane().box(20, 20, 20)))
    r = analyse_rigidity(Assembly("One", parts={"Cube": cube}), element_size=5.0, modes=1, optimize=True)
    assert r.optimization["not_bars"][0]["part"] == "Cube"
    assert "not slender" in r.optimization["not_bars"][0]["reason"]
    assert r.optimization["error"].startswith("nothing to optimise")
