"""Can any joint on a vertical contact hold a hung arm and still let it out within α? (research)

    python tools/arm_hold_lp.py   (engine venv; a few seconds)

A relaxation of the realiser's problem for the 3-joint scarecrow's right arm (``samples.scarecrow``:
contact x = 20, y 44…68; arm 20 × 24 mm, centroid (30, 56)): contact forces λ ≥ 0 along unit
normals n at points p, every n within 90° − α of the removal direction d (MOCCA Eq. 18's
K(−d, π/2 − α)), must balance the arm's weight with no moment. The points are on the contact line
or up to ``depth`` off it, and a normal may point anywhere in that cone at any point, so a joint
curve (whose normals follow its slope) can do no better: where this LP is infeasible no profile
holds the arm. It prints the removal directions (degrees from +x) that admit a holding joint at
α 10°, 25° and 35°, and which normals carry the load at d = 50°, α = 25° (session 21: the top end
hooks at 115°, the bottom end pushes out at 12–15°; clamped profile ends, g' = 0, cannot have
those end normals).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

CONTACT_X, Y0, Y1, CENTROID = 20.0, 44.0, 68.0, (30.0, 56.0)


def columns(d_deg: float, alpha: float, depth: float, ny: int, ns: int, na: int):
    """The generalised normals (n, (p − c) × n) of the candidate contact points, with (y, offset, angle)."""
    d, half = np.radians(d_deg), np.radians(90.0 - alpha)
    cols, meta = [], []
    for y in np.linspace(Y0, Y1, ny):
        for s in (np.linspace(-depth, depth, ns) if ns > 1 else [0.0]):
            for a in np.linspace(d - half, d + half, na):
                n = np.array([np.cos(a), np.sin(a)])
                px, py = CONTACT_X + s - CENTROID[0], y - CENTROID[1]
                cols.append([n[0], n[1], px * n[1] - py * n[0]])
                meta.append((y, s, float(np.degrees(a))))
    return np.array(cols).T, meta


def solve(d_deg: float, alpha: float, depth: float = 8.0, ny: int = 13, ns: int = 9, na: int = 27):
    """The least total force holding the arm (weight 1 down at its centroid), or None."""
    A, meta = columns(d_deg, alpha, depth, ny, ns, na)
    r = linprog(np.ones(A.shape[1]), A_eq=A, b_eq=[0.0, 1.0, 0.0], bounds=(0, None), method="highs")
    return (r.x, meta) if r.status == 0 else None


def main() -> int:
    for alpha in (10.0, 25.0, 35.0):
        ok = [d for d in range(-65, 66, 5) if abs(d) <= 90 - alpha and solve(d, alpha) is not None]
        print(f"alpha {alpha:g}: removal directions (deg from +x) that admit a holding joint: {ok}")
    ok = [d for d in range(-65, 66, 5) if solve(d, 25.0, depth=0.0, ns=1) is not None]
    print(f"alpha 25, points on the contact line only: {ok}")
    x, meta = solve(50.0, 25.0, depth=0.0, ny=25, ns=1, na=53)
    print("d 50, alpha 25, on the line: the normals that carry the load")
    for lam, (y, _, ang) in zip(x, meta):
        if lam > 1e-9:
            print(f"  y {y:.1f}  normal {ang:.1f} deg  force {lam:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
