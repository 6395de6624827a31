"""Cone-joint design (MOCCA §6) on 2D samples: verdicts, realised cones and times against MOCCA Table 1.

    python bench/bench_design.py [--quick] [--sphere] [--paper-size] [--tree-family]   (engine venv;
        ~60 s, --quick ~5 s; --sphere adds Fig. 16c, ~50 s; --paper-size the 14-brick towers, the
        Tree-like puzzle and a Horse-sized 3D assembly, ~2 min; --tree-family only the Tree-like
        puzzle at 20 other sizes, how often it is designed and in how many iterations, ~6 min)

MOCCA's times are on a 64-core workstation with Knitro; the issue's target is a fifth of them
on these 2-core machines. Our Leaning Tower is one block per course (6 blocks + base, 6 joints),
not the paper's 14-part, 28-joint tower; ``--paper-size`` adds towers of that size (14 bricks in
running bond + base, 27 joints) at 10° and 30°, and a Tree-like puzzle (``samples.tree``, our
own geometry: 7 parts, 10 contacts, α 10° as in MOCCA's Tree) and a 3D assembly of the Horse's
size (``samples.horse_like``, boxes: 13 parts on a ground slab, 15 contacts). Our Stack is 9
blocks + base (the paper's has 10 parts). Our Scarecrow (``samples.scarecrow``) has 4 parts as
MOCCA's but 3 joints (its 5): each arm hangs on the post alone, and at MOCCA's α = 25° no n- or
z-type joint holds it, hooked or not; the s-type (a free spline, docs/design.md "Free-form joints",
session 23) does. It is designed at α = 10° too. The
shouldered scarecrow (``samples.shouldered_scarecrow``) has MOCCA's counts, 4 parts and 5 joints:
each arm rests on a shoulder of the post and against its neck (two contacts of one pair, Fig. 8).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from freecad_cone.design import samples as DS  # noqa: E402
from freecad_cone.design.pipeline import design_assembly  # noqa: E402
from freecad_cone.motion.samples import leaning_stack_polygons, prisms_from_polygons  # noqa: E402

PAPER_MIN = {"leaning tower 10": 0.23, "leaning tower 20": 0.45, "leaning tower 30": 0.38, "stack": 0.04,
             "scarecrow α 10": 0.08, "scarecrow α 25": 0.08,  # the paper's at α 25 (Table 1)
             "shouldered scarecrow α 10": 0.08, "shouldered scarecrow α 25": 0.08,
             "sphere, key +z": 2.98, "bonded tower 10": 0.23, "bonded tower 30": 0.38, "tree-like": 0.37,
             "horse-like (3D)": 9.82}


def cases(quick: bool, sphere: bool = False, paper_size: bool = False):
    yield "leaning pair", leaning_stack_polygons(2, 0.6, 10.0), "c0", 5.0
    if sphere:
        yield "sphere, key +z", "sphere", None, 3.0
    if paper_size:
        for t in (10, 30):
            yield f"bonded tower {t}", DS.bonded_tower(7, t), "base", 5.0
        yield "tree-like", DS.tree(), "base", 10.0
        yield "horse-like (3D)", "horse", "ground", 5.0
    if quick:
        return
    for t in (10, 20, 30):
        yield f"leaning tower {t}", DS.leaning_tower(6, t), "base", 5.0
    yield "stack", DS.stack(), "base", None
    yield "scarecrow α 10", DS.scarecrow(), "base", 10.0
    yield "scarecrow α 25", DS.scarecrow(), "base", 25.0  # MOCCA's α (Fig. 15): s-type arm joints
    yield "shouldered scarecrow α 10", DS.shouldered_scarecrow(), "base", 10.0
    yield "shouldered scarecrow α 25", DS.shouldered_scarecrow(), "base", 25.0
    yield "3D block on a 10° slope", "slope", "slab", 5.0
    yield "3D diagonal overhang", "diagonal", "g", 5.0


#: the Tree-like puzzle's other sizes (``samples.tree``'s parameters, mm; the sample: 30 / 12 / 20 / 24)
TREE_FAMILY = [{"arm": a} for a in (28.0, 29.0, 31.0, 32.0, 33.0)] + \
    [{"arm_height": h} for h in (10.0, 11.0, 12.5, 13.0, 14.0)] + \
    [{"branch": b} for b in (18.0, 19.0, 21.0, 22.0, 23.0)] + \
    [{"arm_y": y} for y in (22.0, 23.0, 25.0, 26.0, 27.0)]


def tree_family() -> int:
    """Each size of :data:`TREE_FAMILY` designed as the bench's Tree-like puzzle (α 10°): a test of
    how much the design hangs on the dimensions (each arm hangs on one joint alone)."""
    print(f"{'tree-like, size':28s} {'eq after':>8s} {'assembl.':>8s} {'iter.':>5s} {'energy':>8s} "
          f"{'candidates':>10s} {'total s':>7s}")
    designed = first = 0
    for size in TREE_FAMILY:
        r = design_assembly(shapes=prisms_from_polygons(DS.tree(**size), 10.0), grounded=["base"], alpha_deg=10.0)
        ok = r.equilibrium_after and r.assemblable_after
        designed += ok
        first += ok and r.iterations == 1
        label = ", ".join(f"{k} {v:g}" for k, v in size.items())
        print(f"{label:28s} {str(r.equilibrium_after):>8s} {str(r.assemblable_after):>8s} {r.iterations:5d} "
              f"{r.energy_after:8.2g} {sum(j.realisation.evaluations for j in r.joints):10d} {r.time_s['total']:7.2f}",
              flush=True)
    print(f"designed {designed} of {len(TREE_FAMILY)} ({first} in one iteration)")
    return 0


def shapes_of(polys):
    from freecad_cone.motion.samples import box, rotated

    if polys == "slope":
        return [("slab", rotated(box(-30, -20, -10, 60, 40, 10), (0, 1, 0), 10)),
                ("block", rotated(box(-10, -10, 0, 20, 20, 12), (0, 1, 0), 10))]
    if polys == "sphere":
        return DS.sphere_pieces(30.0)
    if polys == "horse":
        return DS.horse_like()
    if polys == "diagonal":
        return [("g", box(0, 0, 0, 20, 20, 10)), ("a", box(10.8, 10.8, 10, 20, 20, 10))]
    return prisms_from_polygons(polys, 10.0)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sphere", action="store_true", help="also the 6-part sphere, single-key interlocking")
    ap.add_argument("--paper-size", action="store_true",
                    help="also the 14-brick running-bond towers (MOCCA's size) and the Tree-like puzzle")
    ap.add_argument("--tree-family", action="store_true", help="only the Tree-like puzzle at 20 other sizes")
    args = ap.parse_args()
    if args.tree_family:
        return tree_family()
    print(f"{'case':26s} {'joints':>6s} {'eq before':>9s} {'eq after':>8s} {'assembl.':>8s} {'min cone':>8s} "
          f"{'mean cone':>9s} {'kin s':>6s} {'real s':>6s} {'solid s':>7s} {'verif s':>7s} {'total s':>7s} "
          f"{'paper s':>7s} {'target s':>8s}")
    for name, polys, ground, alpha in cases(args.quick, args.sphere, args.paper_size):
        if polys == "sphere":  # the goal is interlocking: "eq after" is then is_interlocking's verdict
            r = design_assembly(shapes=shapes_of(polys), alpha_deg=alpha, key="+z", max_iterations=2)
            r.equilibrium_before, r.equilibrium_after = r.goals_before["interlocking"], r.goals_after["interlocking"]
        else:
            r = design_assembly(shapes=shapes_of(polys), grounded=[ground], alpha_deg=alpha)
        cones = [j.half_angle_deg for j in r.joints]
        t = r.time_s
        paper = PAPER_MIN.get(name)
        ps = f"{paper * 60:7.1f} {paper * 12:8.1f}" if paper else f"{'-':>7s} {'-':>8s}"
        print(f"{name:26s} {len(r.joints):6d} {str(r.equilibrium_before):>9s} {str(r.equilibrium_after):>8s} "
              f"{str(r.assemblable_after):>8s} {min(cones):8.1f} {statistics.mean(cones):9.1f} {t['kinematic']:6.2f} "
              f"{t['realization']:6.2f} {t['solids']:7.2f} {t['verification']:7.2f} {t['total']:7.2f} {ps}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
