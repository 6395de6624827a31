"""Write the designs of some bench cases, joint by joint, for comparing two commits with ``cmp``.

    PYTHONPATH=. python tools/design_fingerprint.py OUT.txt [CASE,CASE,...]   (engine venv)

Cases: stack, lt10, lt30 (6-block leaning towers), bt10, bt30 (14-brick bonded towers), tree,
diag (3D diagonal overhang), slope (3D block on a 10° slope), horse (the Horse-sized 3D case),
sphere (single-key, Fig. 16c); default stack,lt10,lt30,bt10,diag.
Each joint's ``to_dict`` (type, u, parameters, required and realised cones) is written with
``repr``, so equal files mean the same designs to the bit; the times go to stdout.
"""

from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bench.bench_design import shapes_of  # noqa: E402  (the bench's 3D cases, named as there)
from freecad_cone.design import samples as DS  # noqa: E402
from freecad_cone.design.pipeline import design_assembly  # noqa: E402

PLANAR = {"stack": (DS.stack, None), "lt10": (lambda: DS.leaning_tower(6, 10), 5.0),
          "lt30": (lambda: DS.leaning_tower(6, 30), 5.0), "bt10": (lambda: DS.bonded_tower(7, 10), 5.0),
          "bt30": (lambda: DS.bonded_tower(7, 30), 5.0), "tree": (DS.tree, 10.0)}
GROUND_3D = {"horse": "ground", "slope": "slab", "diagonal": "g"}


def design(name: str):
    if name == "sphere":
        return design_assembly(shapes=shapes_of("sphere"), alpha_deg=3.0, key="+z", max_iterations=2)
    name = "diagonal" if name == "diag" else name
    if name in GROUND_3D:
        return design_assembly(shapes=shapes_of(name), grounded=[GROUND_3D[name]], alpha_deg=5.0)
    polys, alpha = PLANAR[name]
    return design_assembly(shapes=shapes_of(polys()), grounded=["base"], alpha_deg=alpha)


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    names = (argv[1] if len(argv) > 1 else "stack,lt10,lt30,bt10,diag").split(",")
    with open(argv[0], "w") as out:
        for name in names:
            t = time.perf_counter()
            r = design(name)
            print(name, f"{time.perf_counter() - t:.2f} s", {k: round(v, 2) for k, v in r.time_s.items()}, flush=True)
            out.write(name + "\n")
            for j in r.joints:
                out.write(repr(j.to_dict()) + "\n")
            out.write(repr((r.equilibrium_after, r.assemblable_after, r.iterations, r.energy_history)) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
