"""The 2D realiser's inner loop alone: the cost of one candidate joint.

    python bench/bench_realise.py [--repeat 3] [--out FILE]   (engine venv; ~40 s)

Designs the stack and the 30° leaning tower once (one worker) to capture every
``realise_planar`` call with its inputs, then realises those joints again ``--repeat`` times
in this process and reports the best CPU time, the candidates evaluated and the time per
candidate. ``--out`` writes each realisation's type, parameters, distance, feasibility and
candidate count, so that two versions of the realiser can be compared to the bit
(``cmp``): a change meant only to be faster must leave that file as it was.

Measured (session 12, one after the other on one VM): 15 realisations, 11 394 candidates, the
same file to the bit; at 9fcf4b4 (before that session's changes) 5.67 s, 0.498 ms per candidate;
at 9d6dc60 3.98 s, 0.349 ms. Earlier quieter runs of the same code: 5.1 s and 3.9–4.4 s. The VM's
run-to-run noise is 10–30 %: compare runs made one after the other.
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


def captured_calls() -> list[tuple[tuple, dict]]:
    calls = []
    original = pipeline.realise_planar

    def recording(*args, **kwargs):
        calls.append((copy.deepcopy(args), copy.deepcopy(kwargs)))
        return original(*args, **kwargs)

    pipeline.realise_planar = recording
    try:
        pipeline.design_assembly(shapes=prisms_from_polygons(DS.stack(), 10.0), grounded=["base"], alpha_deg=None,
                                 workers=1)
        pipeline.design_assembly(shapes=prisms_from_polygons(DS.leaning_tower(6, 30), 10.0), grounded=["base"],
                                 alpha_deg=5.0, workers=1)
    finally:
        pipeline.realise_planar = original
    return calls


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", help="write the realisations here (compare two versions with cmp)")
    args = ap.parse_args()
    calls = captured_calls()
    best, lines, evaluations = float("inf"), [], 0
    for _ in range(args.repeat):
        fresh = copy.deepcopy(calls)  # the sites' boundaries remember their cells: start cold each time
        t = time.process_time()
        results = [realize.realise_planar(*a, **kw) for a, kw in fresh]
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
