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

from freecad_cone.design import samples as DS  # noqa: E402
from freecad_cone.design.pipeline import design_assembly  # noqa: E402
from freecad_cone.motion.samples import box, prisms_from_polygons, rotated  # noqa: E402

PLANAR = {"stack": (DS.stack, None), "lt10": (lambda: DS.leaning_tower(6, 10), 5.0),
          "lt30": (lambda: DS.leaning_tower(6, 30), 5.0), "bt10": (lambda: DS.bonded_tower(7, 10), 5.0),
          "bt30": (lambda: DS.bonded_tower(7, 30), 5.0), "tree": (DS.tree, 10.0)}


def design(name: str):
    if name == "sphere":
        return design_assembly(shapes=DS.sphere_pieces(30.0), alpha_deg=3.0, key="+z", max_iterations=2)
    if name == "horse":
        return design_assembly(shapes=DS.horse_like(), grounded=["ground"], alpha_deg=5.0)
    if name == "slope":
        slab = rotated(box(-30, -20, -10, 60, 40, 10), (0, 1, 0), 10)
        return design_assembly(shapes=[("slab", slab), ("block", rotated(box(-10, -10, 0, 20, 20, 12), (0, 1, 0), 10))],
                               grounded=["slab"], alpha_deg=5.0)
    if name == "diag":
        return design_assembly(shapes=[("g", box(0, 0, 0, 20, 20, 10)), ("a", box(10.8, 10.8, 10, 20, 20, 10))],
                               grounded=["g"], alpha_deg=5.0)
    polys, alpha = PLANAR[name]
    return design_assembly(shapes=prisms_from_polygons(polys(), 10.0), grounded=["base"], alpha_deg=alpha)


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
