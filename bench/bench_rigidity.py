"""Benchmark of the worst-case rigidity analysis next to the paper's Table 1 (Liu et al. 2022).

    /root/.cache/freecad-cone/venv/bin/python bench/bench_rigidity.py [--quick] [--big-block]

Assemblies: braced planar grids of flat bars with revolute joints (rigid, like the paper's linkages),
meshed to about 5 000 and 50 000 nodes (targets: < 2 s and < 30 s in total on these 2-core machines);
one blocky part of 12 855 nodes, solved as now (nested-dissection ordering, one factor for both
eigenproblems) and as before (SuperLU's minimum-degree ordering, one factor per eigenproblem);
``--big-block``: the same block at 45 677 nodes (minutes).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
CASE_BLOCK = os.environ.get("BENCH_RIGIDITY_BLOCK", "1") == "1"

from freecad_cone.rigidity.analysis import analyse_rigidity  # noqa: E402
from freecad_cone.rigidity.builders import linkage_assembly  # noqa: E402

PAPER = [("ROLLING CHASSIS (paper)", 153, 190, 4827, 5.607, 16.526, 22.133),
         ("TECHNIC BIRD (paper)", 84, 109, 1900, 1.105, 1.809, 2.914)]


def braced_grid(n: int, cell: float = 100.0):
    """n × n square cells, each with one diagonal: 2n(n+1) + n² bars."""
    idx = {(i, j): k for k, (i, j) in enumerate((i, j) for j in range(n + 1) for i in range(n + 1))}
    pts = [(i * cell, j * cell, 0.0) for j in range(n + 1) for i in range(n + 1)]
    bars = []
    for j in range(n + 1):
        for i in range(n):
            bars.append([idx[i, j], idx[i + 1, j]])
    for i in range(n + 1):
        for j in range(n):
            bars.append([idx[i, j], idx[i, j + 1]])
    for i in range(n):
        for j in range(n):
            bars.append([idx[i, j], idx[i + 1, j + 1]])
    return linkage_assembly(pts, bars, width=12.0, thickness=5.0)


def block_assembly():
    import cadquery as cq

    from freecad_cone.model import Assembly, Part, Pose
    from freecad_cone.rigidity.builders import brep_text

    return Assembly("Block", parts={"Block": Part("Block", "Block", Pose(), brep=brep_text(
        cq.Workplane().box(200, 60, 30)))})


def previous_eigen(system, modes: int = 4):
    """The eigen step as it was before nested dissection and the shared factor: SuperLU with its
    minimum-degree ordering, and a second factorisation for the lumped-mass problem.  (values, s)"""
    import numpy as np
    import scipy.linalg as la
    import scipy.sparse as sp

    from freecad_cone.rigidity.analysis import deflation
    from freecad_cone.rigidity.eigen import ritz_shift, smallest_eigenpairs

    t0 = time.perf_counter()
    _, free, A, Phi, Zn, Zq, nz = deflation(system)
    plain = smallest_eigenpairs(A, modes, Zq, backend="superlu", estimate=ritz_shift(A, Phi, nz))
    m = np.repeat(system.mass, 3)[free]
    d = 1.0 / np.sqrt(m)
    Am = (sp.diags(d) @ A @ sp.diags(d)).tocsr()
    Zm = la.orth(np.sqrt(m)[:, None] * Zn) if Zn.size else Zn
    mass = smallest_eigenpairs(Am, modes, Zm, backend="superlu",
                               estimate=ritz_shift(Am, sp.diags(np.sqrt(m)) @ Phi, nz))
    return plain.values, mass.values, time.perf_counter() - t0


CASES = [("grid 3×3 bars, ~6k nodes", 3, 6.0, 2.0), ("grid 5×5 bars, ~56k nodes", 5, 3.0, 30.0)]


def _row(name, parts, joints, r, wall, note):
    t = r.time_s
    return (f"{name:34s} {parts:5d} {joints:6d} {r.n_nodes:6d} {t['mesh'] + t['stiffness'] + t['contacts']:9.3f} "
            f"{t['eigen']:8.3f} {wall:8.3f}  {str(r.rigid):5s}  {r.lambda1:.4g}  {r.lambda1_mass:.4g}  {note}")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="the 5k-node case only")
    ap.add_argument("--big-block", action="store_true", help="also one blocky part of ~46k nodes (minutes)")
    args = ap.parse_args()
    print(f"{'assembly':34s} {'parts':>5s} {'joints':>6s} {'nodes':>6s} {'mesh+K s':>9s} {'eigen s':>8s} "
          f"{'total s':>8s}  rigid  lambda1 (N/mm)  lambda1_mass (1/s²)  target/backend")
    for name, parts, joints, nodes, tk, te, tt in PAPER:
        print(f"{name:34s} {parts:5d} {joints:6d} {nodes:6d} {tk:9.3f} {te:8.3f} {tt:8.3f}  yes")
    ok = True
    for name, n, h, target in CASES[:1] if args.quick else CASES:
        a = braced_grid(n)
        t0 = time.perf_counter()
        r = analyse_rigidity(a, element_size=h, modes=4)
        wall = time.perf_counter() - t0
        ok &= wall < target
        print(_row(name, r.n_parts, r.n_joints, r, wall, f"<{target:g}s {'ok' if wall < target else 'SLOW'}  "
                   f"{r.backend}, {len(r.skipped_contacts)} contacts at pins skipped"), flush=True)
    if CASE_BLOCK and not args.quick:
        from freecad_cone.rigidity.system import build_system

        block = block_assembly()
        sizes = [("one block 200×60×30", 3.0)] + ([("one block 200×60×30, fine", 1.9)] if args.big_block else [])
        for name, h in sizes:
            for backend in ("pardiso", "superlu"):
                try:
                    t0 = time.perf_counter()
                    r = analyse_rigidity(block, element_size=h, backend=backend)
                except ImportError:
                    continue
                print(_row(f"{name}, {backend}", 1, 0, r, time.perf_counter() - t0, r.backend), flush=True)
            if h == 3.0:
                system = build_system(block, element_size=h)
                plain, mass, te = previous_eigen(system)
                same = max(abs(plain[0] / r.eigenvalues[0] - 1), abs(mass[0] / r.eigenvalues_mass[0] - 1))
                print(f"{name + ', superlu before':34s} {1:5d} {0:6d} {system.n_nodes:6d} {'':9s} {te:8.3f} {'':8s}  "
                      f"eigen step only (MMD ordering, 2 factors); lambda1 and lambda1_mass agree to {same:.1e}",
                      flush=True)
    print("(mesh+K includes gmsh and the contact search; eigen covers both eigenproblems: plain K+J and the "
          "lumped-mass one)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
