"""The realiser's inner loop alone: the cost of one candidate joint.

    python bench/bench_realise.py [--repeat 3] [--out FILE] [--3d]   (engine venv; ~40 s,
        --3d ~3 min)

Designs the stack and the 30° leaning tower once (one worker) to capture every
``realise_planar`` call with its inputs, then realises those joints again ``--repeat`` times
in this process and reports the best CPU time, the candidates evaluated and the time per
candidate. ``--out`` writes each realisation's type, parameters, distance, feasibility and
candidate count, so that two versions of the realiser can be compared to the bit
(``cmp``): a change meant only to be faster must leave that file as it was.

Measured (session 12, one after the other on one VM): 15 realisations, 11 394 candidates, the
same file to the bit; at 9fcf4b4 (before that session's changes) 5.67 s, 0.498 ms per candidate;
at 9d6dc60 3.98 s, 0.349 ms. Earlier quieter runs of the same code: 5.1 s and 3.9–4.4 s. The VM's
run-to-run noise is 10–30 %: compare runs made one after the other. Session 14 (the grid as one
batch, a joint's Nelder–Mead starts in lockstep), three pairs with ``--repeat 3``: 4.68 / 4.55 /
4.13 s at 2465e37, 4.13 / 3.52 / 3.42 s after, the same file.

``--3d`` captures the first 3 ``realise_patch`` calls of the Horse-sized case (small contacts:
``MeshDistance``) and of the single-key sphere (``BoundaryDistance``) instead.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from freecad_cone.design import pipeline, realize  # noqa: E402
from freecad_cone.design import samples as DS  # noqa: E402
from freecad_cone.motion.samples import prisms_from_polygons  # noqa: E402


class _Enough(Exception):
    pass


def captured_calls(three_d: bool = False, per_design: int = 3) -> list[tuple[str, tuple, dict]]:
    name = "realise_patch" if three_d else "realise_planar"
    calls = []
    original = getattr(pipeline, name)

    def recording(*args, **kwargs):
        calls.append((name, copy.deepcopy(args), copy.deepcopy(kwargs)))
        if three_d and len(calls) % per_design == 0:
            raise _Enough
        return original(*args, **kwargs)

    setattr(pipeline, name, recording)
    try:
        if three_d:
            for kw in ({"shapes": DS.horse_like(), "grounded": ["ground"], "alpha_deg": 5.0},
                       {"shapes": DS.sphere_pieces(30.0), "alpha_deg": 3.0, "key": "+z"}):
                try:
                    pipeline.design_assembly(workers=1, max_iterations=1, **kw)
                except _Enough:
                    pass
        else:
            pipeline.design_assembly(shapes=prisms_from_polygons(DS.stack(), 10.0), grounded=["base"],
                                     alpha_deg=None, workers=1)
            pipeline.design_assembly(shapes=prisms_from_polygons(DS.leaning_tower(6, 30), 10.0),
                                     grounded=["base"], alpha_deg=5.0, workers=1)
    finally:
        setattr(pipeline, name, original)
    return calls


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", help="write the realisations here (compare two versions with cmp)")
    ap.add_argument("--3d", dest="three_d", action="store_true",
                    help="the 3D realiser: the Horse-sized case's and the sphere's first 3 joints")
    args = ap.parse_args()
    calls = captured_calls(args.three_d)
    best, lines, evaluations = float("inf"), [], 0
    for _ in range(args.repeat):
        fresh = copy.deepcopy(calls)  # the sites' boundaries remember their cells: start cold each time
        t = time.process_time()
        results = [getattr(realize, name)(*a, **kw) for name, a, kw in fresh]
        best = min(best, time.process_time() - t)
        lines = [repr((r.kind, r.params, r.distance, r.feasible, r.evaluations)) for r in results]
        evaluations = sum(r.evaluations for r in results)
    print(f"{len(calls)} realisations, {evaluations} candidates: best of {args.repeat} {best:.2f} s CPU, "
          f"{1e3 * best / evaluations:.3f} ms per candidate")
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
