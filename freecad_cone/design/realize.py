"""Geometric realisation (MOCCA §6.3, Eq. 18–19): joint geometry whose motion cone fits V̄.

Per site, given the required cone's face normals {f_k} (kinematic design) and the removal
direction e of part B, find joint parameters Φ minimising

    Σ_k dist(cone({n_l(Φ)}), f̂_k),   dist = min_{λ ≥ 0} ‖f̂_k − Σ λ_l n_l‖²        (Eq. 18, 19)

subject to n̂_l · e ≥ sin α for every sampled normal (Eq. 17: the removal cone K(e, α) stays
inside the joint's translational cone) and soundness: every point of the joint curve away from
its flat ends at least ``margin`` inside the union of the two parts (the paper's signed distance
to the union's boundary, Fig. 14) and every profile interval at least ``min_width`` wide.

Each distance is a non-negative least-squares problem with 3 (2D) or 6 (3D) rows and ~50/200
columns: ``scipy.optimize.nnls`` (Lawson–Hanson active set) solves it exactly in ~0.1 ms, where
setting up an osqp problem per distance would cost more than the solve; that is why it is used
here instead of osqp. The realiser re-solves the same right-hand sides for thousands of nearby
candidates, so :class:`cone_projection.ConeDistances` first tries every right-hand side's previous
active set, all at once, and proves it optimal by the KKT conditions (6× faster; nnls only for
the rest). f̂_k are the unit face normals, so every face counts alike.

Search (the paper: "try as many initial values as possible"): a grid over Φ — the tilt of the
principal direction u from the contact normal, the widths and the heights — with the
constraints as penalties, then Nelder–Mead from the best few grid points. In 2D the grid is
evaluated as one batch (one boundary, generalised-normal and cone-distance call for all its
candidates) and the Nelder–Mead starts run in lockstep (:func:`_nelder_mead`, scipy's method step
for step as a generator; :func:`_in_lockstep`), each start keeping its own warm start.

2D joints are n- or z-type profiles (:class:`profiles.PlanarProfile`); 3D joints the n- or
z-type bicubic patch over a rectangle inscribed in the contact (:class:`profiles.BicubicPatch`),
with parameters (inset, h) or (inset, h1, h2, axis) and u the contact normal tilted by two angles.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.optimize import linprog, minimize, nnls
from scipy.spatial import cKDTree

from ..motion.cones import SAMPLES_2D, SAMPLES_3D, generalized_normals, planar_generalized_normals
from ..motion.equilibrium import StaticSystem
from .boundary import SurfaceSide, same_point_tolerance
from .cone_projection import ConeDistances
from .kinematic import SiteCone
from .profiles import (
    N_TYPE,
    PARAM_NAMES,
    S_NODES,
    S_TYPE,
    Z_TYPE,
    BicubicPatch,
    ContactFrames,
    PlanarProfile,
    inscribed_rectangle,
)

MAX_TILT_DEG = 75.0
MARGIN_FRACTION = 0.08  # of the contact's span
MIN_WIDTH_FRACTION = 0.08
#: 2D: on a flat end (between the contact's end and the first bump) the joint keeps this times its
#: distance from the end away from the union's boundary, at most the margin. The spline dips
#: below the chord there; unchecked, on the 30° bonded tower a joint's end dipped into an earlier
#: side joint's tenon and the split cut that tenon off (77 mm³, a third piece)
END_CLEARANCE = 0.5
PENALTY = 1e3
FEASIBLE_PENALTY = 1e4  # × PENALTY, for the last polish of an infeasible optimum (:func:`_polish_feasible`)
#: violations below this (1e-4 of the span or of sin α) are not polished: on the 30° leaning tower
#: polishing one at 1.3e-10 gave a steeper joint whose split failed the volume check, for nothing
POLISH_VIOLATION = 1e-8
#: default smallest radius of curvature of a 2D joint (mm; 0: none). With r > 0 an end mill of
#: radius r fits every bend, and insetting the joint by a fit clearance below r stays valid (narrow
#: deep joints otherwise self-intersect when offset). Until session 20 r was capped at 5 % of the
#: contact, silently: on the leaning stack's 4 mm contacts 0.3 mm asked gave 0.2 mm bends
MIN_RADIUS = 0.0
#: the bend radius is checked at this many times the realisation samples (at the samples alone
#: the curvature between them reached 1.1 / r)
RADIUS_CHECK_DENSITY = 4
#: the bound is a penalty, met to a small violation (0.148 mm for 0.15 asked on the leaning
#: stack): a joint's bend radius is reported short of the one asked below this fraction of it.
#: Aiming 3 % above instead cost that stack its equilibrium
RADIUS_SHORT = 0.98
NM_MAXITER = 250  # Nelder–Mead steps per refined grid point
#: 2D: a Nelder–Mead start stops once its best value has gained no more than 1e-7 + 1e-5·|best| in
#: 30 iterations. Its simplex tolerances (xatol 1e-4, fatol 1e-10) almost never stopped it: on the
#: 10° bonded tower 85 % of its 66 starts ran to the 250-iteration cap, their last 100 iterations
#: gaining a median 2.8e-6. With this stop the bench designs (6- and 14-brick towers, Tree, stack,
#: scarecrow α 10°, leaning pair) evaluate 16–44 % fewer candidates, with the same verdicts and
#: iterations, their sharpest realised cones within 0.35° and their mean ones within 2.1° (session 15)
NM_STALL = (30, 1e-7, 1e-5)
#: 3D: Nelder–Mead from this many best grid points per rectangle. With 1 the sphere's design hung
#: on which of two equal rectangles a contact got (assemblable with rounding's choice, not with
#: the other, nor with the best of both); with 2 and every equal rectangle searched it is, all 12
#: joints feasible (3 were not), in 50–57 s instead of 48 (docs/design.md, "3D rectangles")
PATCH_STARTS = 2
#: 3D: at most this many of a contact's tied inscribed rectangles are searched, those with a side
#: most nearly along the removal direction first. The sphere's contacts tie 2 each; a round
#: contact (a cylinder's end on a slab) ties one per edge of its polygon, and searching all 15
#: took 68 of a one-joint design's 69 s
MAX_TIED_RECTANGLES = 4
GOOD_DISTANCE = 1e-6  # Σ dist below which V ⊆ V̄ counts as met
#: 2D: a feasible n-type joint this close to V̄ (unit normals within ~0.6° of its cone) is kept
#: without searching the z-type. On the towers and the stack the z-type then never won (the n-type's
#: smaller sharpness decides), and searching it doubled those joints' realisation time
Z_WORTH_DISTANCE = 1e-4
FEASIBLE_VIOLATION = 1e-10  # scaled squared constraint violation counted as met
#: 2D, with ``escalate_from``: a joint whose best candidate still misses one of its wrenches by more
#: than this (distance of the unit wrench to the joint's cone) is searched once more on a grid one
#: step finer. The search is not mirror-symmetric: on the Tree-like puzzle one of two mirror-image
#: arm joints found its hook (wrench distance 0) and the other did not (0.19; 0 on the finer grid),
#: and the design took 4 iterations instead of 1
ESCALATE_DISTANCE = 0.05
#: 2D: a joint that alone holds its part (``realise_planar(lone=True)``) and still misses a wrench
#: by more than this, and by at most ESCALATE_DISTANCE (a near miss; a larger one is the family's
#: limit, as at the scarecrow's α 25°), is searched once more on a grid two steps finer. Nothing
#: else carries what such a joint misses: of the Tree-like puzzle at 20 other sizes (bench
#: ``--tree-family``), whose arm joints missed by 0.002–0.04, 10 were designed (8 in one
#: iteration) and 13 are with this (all in one iteration); every other bench design is the same
LONE_MISS_DISTANCE = GOOD_DISTANCE
#: 2D: a joint that still misses a wrench after the finer grids (by more than ESCALATE_DISTANCE; a
#: lone joint by more than LONE_MISS_DISTANCE) is searched once more with hooked ends: the profile
#: turns off the contact line at each end by an angle up to this (the split tool kinks there where
#: it must turn), instead of meeting it tangentially. Beyond the paper, whose profiles meet the
#: contact line at their ends; found by ``tools/arm_hold_lp.py``: the scarecrow's hung arm at α 25°
#: is held only through steep normals at the contact's two ends (docs/design.md, "Hooked ends")
HOOK_MAX_DEG = 70.0
HOOKED_ENDS = True  # the default of ``realise_planar(hooks=)``
#: each end's angles on the hooked search's grid (both ends hooked: 4 pairs). With 0 as well (8
#: pairs, one end plain) the Tree-like family took 348 s instead of 290 s, 19 of 20 designed either way
HOOK_SEEDS_DEG = (-45.0, 45.0)
#: 2D: a joint that alone holds its part and still misses a wrench after the hooked search (by more
#: than LONE_MISS_DISTANCE) is searched once more in the s-type family (a free spline over
#: :data:`~.profiles.S_NODES` evenly spaced nodes, hooked ends when hooks are allowed; our
#: extension): random candidates in the parameter box, then L-BFGS-B (forward-difference
#: gradients, each one batch) from the best of them in turn, at most FREE_STARTS, until one is good
#: enough. The n/z families, hooked, cannot hold the scarecrow's arms at α 25°; this family does
#: (docs/design.md, "Free-form joints"). Only lone joints: where other joints share a part's load
#: the next kinematic design can shift it, and a joint that cannot meet its wrench ran all the
#: starts (the shouldered scarecrow at α 10°: 19.5 s instead of 12.8, the same verdict)
FREE_FORM = True  # the default of ``realise_planar(free_form=)``, with S_TYPE among its kinds
FREE_CANDIDATES = 1600
FREE_STARTS = 8
FREE_STEP = 1e-6  # the forward differences' step, in the box's units (each parameter's range is 2)
#: L-BFGS-B iterations per start (42–253 seen on the scarecrow's arm; scipy's default, 15 000, would
#: let one start that crawls cost minutes)
FREE_MAXITER = 400
FACE_WEIGHT = 1e-2
#: the penalty aims this much above α: with a squared penalty an active constraint ends violated by
#: ~1/PENALTY, and on the 14-brick 30° tower joints ended at flanks 4.998° from the removal
#: direction (infeasible; a part then misses α). The feasibility verdict still uses α itself
ALPHA_AIM_DEG = 0.05
WRENCH_MARGIN = 0.03  # Σ dist below which V ⊆ V̄ counts as met
#: weight of the tie-break towards blunt joints: a sharper joint always has a larger cone(N), so
#: Eq. 18 alone cannot tell a joint that is just sharp enough from the sharpest one allowed
SHARPNESS = 1e-3


def _sharpness(normals, e, u) -> float:
    """1 − min_l n̂_l·e: 0 for a flat joint facing the removal direction, larger for steeper flanks."""
    d = np.asarray(u if e is None else e, float)
    return float(1.0 - np.min(normals @ d))


@dataclass
class Realisation:
    site_index: int
    kind: str  # "n" | "z" | "s" | "patch-n" | "patch-z"
    params: dict
    u: np.ndarray
    distance: float  # Σ_k dist (Eq. 18) at the optimum
    feasible: bool  # constraints met (assemblability of the samples and soundness)
    geometry: object  # PlanarProfile | BicubicPatch
    points: np.ndarray
    normals: np.ndarray
    rows: np.ndarray  # generalised normals of the samples (system coordinates)
    evaluations: int = 0
    notes: list[str] = field(default_factory=list)
    #: 2D: the worst distance of a loaded unit wrench from the joint's cone (0: carries them all)
    wrench_miss: float = 0.0
    #: 3D: the rectangle inscribed in the contact (corner, e1, e2, l1, l2), for the site's next
    #: realisations (its LPs took 1.4–3 s on each of the sphere's contacts, half of a joint's time)
    rectangle: tuple | None = None
    #: 2D: the section part B gains from A (area, first moment: :func:`moved_section`)
    section_moved: tuple | None = None

    def to_dict(self) -> dict:
        return {"site": self.site_index, "type": self.kind, "params": self.params,
                "u": [float(v) for v in self.u], "distance": self.distance, "feasible": self.feasible,
                "evaluations": self.evaluations, "wrench_miss": self.wrench_miss, "notes": list(self.notes)}


class BoundaryDistance:
    """Distance to the surface of the union of two parts (3D joints), from dense boundary samples
    (KD-tree), minus the sampling's chord error; signed (< 0 outside) when an inside test is
    given. 2D joints use the exact :class:`LoopDistance`."""

    def __init__(self, boundary_points: np.ndarray, region=None):
        self.region = region  # optional inside test (PlanarRegion, SurfaceSide): then signed, < 0 outside
        self.pts = np.asarray(boundary_points, float)
        self.tree = cKDTree(self.pts)
        d, _ = self.tree.query(self.pts, k=2)
        self.err = 0.5 * float(np.max(d[:, 1])) if len(self.pts) > 1 else 0.0
        self._side_of = self._face_samples(d[:, 1]) if isinstance(region, SurfaceSide) and len(self.pts) > 1 else None

    def _face_samples(self, next_sample: np.ndarray) -> np.ndarray:
        """Per boundary sample, the index of the same point among the side's face samples; −1 for
        the others and for samples with another within rounding of them (a face's border, sampled by
        both faces and the edge). A point whose nearest boundary sample is such a face sample has
        it as its nearest face sample too (the face samples are a subset of the boundary's), so the
        side needs no query of its own there: the same sample but at exact ties between two
        samples' distances, where the side's own query could have taken either."""
        d, i = self.region.tree.query(self.pts)
        return np.where((d == 0.0) & (next_sample > same_point_tolerance(self.pts)), i, -1)

    def __call__(self, p) -> np.ndarray:
        p = np.atleast_2d(p)
        d, j = self.tree.query(p)
        d = np.maximum(d - self.err, 0.0)
        if self._side_of is not None:
            d = np.where(self._inside(p, j), d, -d)
        elif self.region is not None:
            d = np.where(self.region.inside(p), d, -d)
        return d

    def _inside(self, p: np.ndarray, nearest: np.ndarray) -> np.ndarray:
        """``SurfaceSide.inside(p)``, its nearest face sample taken from the boundary query where it can."""
        f = self._side_of[nearest]
        other = f < 0
        if other.any():
            f[other] = self.region.tree.query(p[other])[1]
        return self.region.side(p, f)


class LoopDistance:
    """Distance to closed polylines (the section's loops, in order) in the joint's plane: exact to
    the segments, not to their vertices less a chord error as :class:`BoundaryDistance`; signed
    (< 0 outside) when an inside test is given.

    The vertex samples' chord error was half the sampling step, 0.01 of the assembly's size: on a
    14-brick tower 0.6 mm, more than the 0.34 mm margin of its 4.2 mm contacts, so a short contact
    between two corners of the union had no feasible joint (every first realisation of those
    missed by the full margin).

    Which segments can be nearest is worked out once per cell of a square grid over the loops'
    plane: a segment whose distance from the cell's centre exceeds the nearest one's by more than
    the cell's diagonal is nearest to no point of the cell. Cells are half the loops' sampling
    step on straight edges (the 90th percentile of the segments' lengths), at least 1/128 of the
    loops' extent. A cell that the loops do not cross lies on one side of them, so the inside test
    runs once per such cell, and per point only in the cells the loops cross. The cells are worked
    out by tiles of TILE × TILE, when a point first falls in one (a 14-brick tower's section has
    ~5000 cells, of which a joint's points visit a few tiles; all of them took 0.85 s of its
    design). Points off the grid (two cells beyond the loops' box) are measured to every segment.

    Until session 12 each point was measured to the segments at its 8 nearest vertices (a KD
    query) and tested inside one by one. This gives the same distances to the bit wherever that
    query held the nearest segment (the same arithmetic per segment: the stack's, the 6-block
    towers' and the 10° bonded tower's designs are the same to the bit, and every bench verdict
    and cone), is exact where it did not, and took a fifth off a 2D joint's realisation.
    :meth:`shortfall` skips the points that lie well inside. A point exactly on the loops gets
    −0.0 or 0.0 whichever side its cell's test would give."""

    TILE = 8
    CROSSED, OUTSIDE, INSIDE = 2, 0, 1  # a cell's side

    def __init__(self, loops: list[np.ndarray], region=None):
        self.region = region
        starts = [np.asarray(lp, float) for lp in loops if len(lp) > 1]
        self.a = np.vstack(starts)
        self.b = np.vstack([np.roll(lp, -1, axis=0) for lp in starts])
        self.ab = self.b - self.a
        self.ab2 = np.maximum(np.einsum("ij,ij->i", self.ab, self.ab), 1e-300)
        # the loops' plane: any orthonormal pair in it (a point's offset from the plane adds the same
        # to every segment's squared distance, so it does not change which segment is nearest)
        self._origin = self.a.mean(axis=0)
        vt = np.linalg.svd(self.a - self._origin, full_matrices=False)[2]
        self._plane = vt[:2].T  # (3, 2)
        a_uv, b_uv = (self.a - self._origin) @ self._plane, (self.b - self._origin) @ self._plane
        self._a_uv, self._ab_uv = a_uv, b_uv - a_uv
        self._ab_uv2 = np.maximum(np.einsum("ij,ij->i", self._ab_uv, self._ab_uv), 1e-300)
        ends = np.vstack([a_uv, b_uv])
        size = float(np.ptp(ends, axis=0).max())
        # what the bounds in the plane leave for rounding and for the loops' own distance from it
        # (their vertices off the fitted plane can bring a segment nearer in 3D by twice as much)
        off_plane = float(np.max(np.abs((np.vstack([self.a, self.b]) - self._origin) @ vt[2]))) if len(vt) > 2 else 0.0
        self._slack = 2 * off_plane + 64 * np.finfo(float).eps * (size + float(np.max(np.abs(self._origin))))
        self.cell = max(0.5 * float(np.percentile(np.sqrt(self.ab2), 90)), size / 128, 1e-12)
        self._grid_origin = ends.min(axis=0) - 2 * self.cell
        self._shape = np.ceil((ends.max(axis=0) + 2 * self.cell - self._grid_origin) / self.cell).astype(np.intp) + 1
        self._entry = np.full(int(np.prod(self._shape)), -1, dtype=np.intp)  # cell → its entry below
        self._start = self._count = self._flat = np.zeros(0, dtype=np.intp)  # candidates, flat
        self._side = np.zeros(0, dtype=np.int8)
        self._lower = np.zeros(0)  # no point of the cell is nearer to the loops (−inf: not inside)

    def _cells(self, cells: np.ndarray):
        """Per cell (rows of (i, j), in order): where its candidate segments begin in the flat list,
        how many, the list, its side and the lower bound of its points' distances."""
        half = 0.5 * math.sqrt(2.0) * self.cell
        slack = self._slack
        start, count, flat, sides, lowers = [], [], [], [], []
        offset = 0
        for chunk in np.array_split(cells, min(len(cells), len(cells) * len(self.a) // 200_000 + 1)):
            centres = self._grid_origin + (chunk + 0.5) * self.cell
            # only the segments that can be a candidate of one of these cells: within the nearest's
            # distance from the cells' middle plus twice their spread and twice the half diagonal
            mid = centres.mean(axis=0)
            spread = float(np.max(np.linalg.norm(centres - mid, axis=1)))
            dm = self._to_segments(mid[None], np.arange(len(self.a)))[0]
            near = np.flatnonzero(dm <= dm.min() + 2 * spread + 2 * half + 2 * slack)
            dc = self._to_segments(centres, near)  # (cells, near segments), from the centres
            dmin = dc.min(axis=1)
            # the segment nearest to a point of the cell is at most dmin + half from it, and every
            # segment at least its centre's distance − half
            cell_of, seg = np.nonzero(dc <= (dmin + 2 * half + 2 * slack)[:, None])
            side = np.full(len(chunk), self.CROSSED, dtype=np.int8)
            clear = dmin > half + slack
            if self.region is not None and clear.any():
                side[clear] = self.region.inside(self._origin + centres[clear] @ self._plane.T).astype(np.int8)
            lower = np.maximum(dmin - half - slack, 0.0)
            if self.region is not None:
                lower = np.where(side == self.INSIDE, lower, -np.inf)
            start.append(offset + np.searchsorted(cell_of, np.arange(len(chunk))))
            count.append(np.bincount(cell_of, minlength=len(chunk)))
            flat.append(near[seg])
            sides.append(side)
            lowers.append(lower)
            offset += len(seg)
        return tuple(np.concatenate(x) for x in (start, count, flat, sides, lowers))

    def _to_segments(self, q: np.ndarray, segs: np.ndarray) -> np.ndarray:
        """(points, segments) distances in the loops' plane (``q`` in its coordinates)."""
        rel = q[:, None, :] - self._a_uv[segs][None]
        ab = self._ab_uv[segs]
        t = np.minimum(np.maximum(np.einsum("ijk,jk->ij", rel, ab) / self._ab_uv2[segs], 0.0), 1.0)
        off = rel - t[..., None] * ab[None]
        return np.sqrt(np.einsum("ijk,ijk->ij", off, off))

    def _cells_of(self, p: np.ndarray) -> np.ndarray:
        """Each point's cell (its entry in the per-cell lists; −1 off the grid or not finite), its
        tile of TILE × TILE cells worked out first if need be."""
        q = ((p - self._origin) @ self._plane - self._grid_origin) / self.cell
        every = q.min() >= 0 and (q < self._shape).all()  # False for NaN too
        ok = True if every else np.all((q >= 0) & (q < self._shape), axis=1)
        ij = (q if every else np.where(ok[:, None], q, 0.0)).astype(np.intp)  # q ≥ 0: truncation floors
        entries = self._entry[ij[:, 0] * self._shape[1] + ij[:, 1]]
        missing = (entries < 0) if every else ok & (entries < 0)
        if missing.any():
            tiles = [self._tile(ti, tj) for ti, tj in np.unique(ij[missing] // self.TILE, axis=0)]
            new = [self._cells(cells) + (cells,) for cells in tiles]
            first = len(self._start)
            cells = np.vstack([t[-1] for t in new])
            self._entry[cells[:, 0] * self._shape[1] + cells[:, 1]] = first + np.arange(len(cells))
            starts, offset = [], len(self._flat)
            for t in new:
                starts.append(offset + t[0])
                offset += len(t[2])
            self._start = np.concatenate([self._start, *starts])
            self._count = np.concatenate([self._count, *(t[1] for t in new)])
            self._flat = np.concatenate([self._flat, *(t[2] for t in new)])
            self._side = np.concatenate([self._side, *(t[3] for t in new)])
            self._lower = np.concatenate([self._lower, *(t[4] for t in new)])
            entries = self._entry[ij[:, 0] * self._shape[1] + ij[:, 1]]
        return entries if every else np.where(ok, entries, -1)

    def _tile(self, ti: int, tj: int) -> np.ndarray:
        """The cells (i, j) of tile (ti, tj), cut at the grid's edge."""
        i, j = np.meshgrid(np.arange(ti * self.TILE, min((ti + 1) * self.TILE, self._shape[0])),
                           np.arange(tj * self.TILE, min((tj + 1) * self.TILE, self._shape[1])), indexing="ij")
        return np.column_stack([i.ravel(), j.ravel()])

    def _nearest(self, p: np.ndarray, seg: np.ndarray, count: np.ndarray) -> np.ndarray:
        """Distance of each point to the nearest of its ``count`` segments (``seg``, point by point)."""
        rel, ab = np.repeat(p, count, axis=0) - self.a[seg], self.ab[seg]
        # np.clip's own cost is most of this line's; maximum/minimum give the same values
        t = np.minimum(np.maximum(np.einsum("ij,ij->i", rel, ab) / self.ab2[seg], 0.0), 1.0)
        off = rel - t[:, None] * ab
        return np.sqrt(np.minimum.reduceat(np.einsum("ij,ij->i", off, off), np.cumsum(count) - count))

    def to_every_segment(self, p) -> np.ndarray:
        """Unsigned distances to the nearest of all the segments (the grid's reference)."""
        p = np.atleast_2d(np.asarray(p, float))
        n = len(self.a)
        return self._nearest(p, np.tile(np.arange(n), len(p)), np.full(len(p), n)) if len(p) else np.zeros(0)

    def __call__(self, p) -> np.ndarray:
        p = np.atleast_2d(np.asarray(p, float))
        return self._signed(p, self._cells_of(p)) if len(p) else np.zeros(0)

    def _signed(self, p: np.ndarray, entries: np.ndarray) -> np.ndarray:
        """The distances of points whose cells are ``entries`` (−1: to every segment)."""
        if entries.min() < 0:
            off = entries < 0
            d = np.empty(len(p))
            if not off.all():
                d[~off] = self._signed(p[~off], entries[~off])
            far = self.to_every_segment(p[off])
            d[off] = far if self.region is None else np.where(self.region.inside(p[off]), far, -far)
            return d
        count = self._count[entries]
        ends = np.cumsum(count)
        d = self._nearest(p, self._flat[np.repeat(self._start[entries] - (ends - count), count) + np.arange(ends[-1])],
                          count)
        if self.region is None:
            return d
        side = self._side[entries]
        inside = side == self.INSIDE
        check = (side == self.CROSSED) & (d != 0.0)  # on the loops (the joint's ends) the sign is moot
        if check.any():
            inside[check] = self.region.inside(p[check])
        return np.where(inside, d, -d)

    def shortfall(self, p, need) -> np.ndarray:
        """max(need − distance, 0) per point: ``np.maximum(need - self(p), 0.0)`` to the bit, the
        distance worked out only where the point's cell may be nearer than ``need`` (the realiser's
        margin: most of a joint's points lie well inside)."""
        p = np.atleast_2d(np.asarray(p, float))
        need = np.broadcast_to(np.asarray(need, float), (len(p),))
        if not len(p):
            return np.zeros(0)
        entries = self._cells_of(p)
        if entries.min() < 0:
            return np.maximum(need - self._signed(p, entries), 0.0)
        out = np.zeros(len(p))
        todo = ~(self._lower[entries] >= need)  # NaN needs too
        if todo.any():
            out[todo] = np.maximum(need[todo] - self._signed(p[todo], entries[todo]), 0.0)
        return out


class MeshDistance:
    """Distance to a closed surface given as small triangles (:func:`boundary.surface_triangles`),
    exact to the triangles: each point is measured to the ``k`` triangles with the nearest
    centroids (to the plane where its foot lies inside, else to the nearest edge). Signed (< 0
    outside) with an inside test, as :class:`BoundaryDistance`.

    Used for the joints whose margin the samples cannot resolve (``pipeline._patch_site``): the
    4 mm contacts of a Horse-sized assembly have a 0.32 mm margin, against the 1.2 mm error of
    :class:`BoundaryDistance` at the assembly's spacing. Not for every 3D joint: on the sphere the
    exact distance let its joints meet V̄, but the design lost its interlocking (and took 175 s
    instead of 70); the kinematic model does not yet predict single-key designs that well."""

    def __init__(self, triangles: np.ndarray, region=None, k: int = 12):
        self.region = region
        tri = np.asarray(triangles, float)
        self.starts = tri  # (m, 3 edges, 3): edge j runs from vertex j to j + 1
        self.edges = np.roll(tri, -1, axis=1) - tri
        self.edges2 = np.maximum(np.einsum("mjk,mjk->mj", self.edges, self.edges), 1e-300)
        nrm = np.cross(self.edges[:, 0], -self.edges[:, 2])
        self.normals = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        self.inward = np.cross(self.normals[:, None, :], self.edges)  # a foot is inside iff on their + side
        self.tree = cKDTree(tri.mean(axis=1))
        self.k = min(k, len(tri))

    def __call__(self, p) -> np.ndarray:
        p = np.atleast_2d(np.asarray(p, float))
        _, idx = self.tree.query(p, k=self.k)
        idx = np.asarray(idx).reshape(len(p), -1)
        rel = p[:, None, None, :] - self.starts[idx]  # (n, k, 3, 3)
        h = np.einsum("nkd,nkd->nk", rel[:, :, 0], self.normals[idx])
        inside = np.all(np.einsum("nkjd,nkjd->nkj", rel, self.inward[idx]) >= 0.0, axis=2)
        e = self.edges[idx]
        t = np.minimum(np.maximum(np.einsum("nkjd,nkjd->nkj", rel, e) / self.edges2[idx], 0.0), 1.0)
        off = rel - t[..., None] * e
        d2 = np.min(np.einsum("nkjd,nkjd->nkj", off, off), axis=2)
        d = np.sqrt(np.min(np.where(inside, np.minimum(h * h, d2), d2), axis=1))
        if self.region is not None:
            d = np.where(self.region.inside(p), d, -d)
        return d


def _unit_rows(f: np.ndarray) -> np.ndarray:
    return f / np.linalg.norm(f, axis=1, keepdims=True)


def _lp_max(obj, a_ub, a_eq, n) -> float | None:
    """max obj·v s.t. a_ub v ≥ 0, a_eq v = 1 (v boxed, so a cone that is unbounded gives the box)."""
    res = linprog(-obj, A_ub=-a_ub, b_ub=np.zeros(len(a_ub)), A_eq=a_eq[None, :], b_eq=[1.0],
                  bounds=[(-1e3, 1e3)] * n, method="highs")
    return -res.fun if res.status == 0 else None


def realised_cone_box(rows: np.ndarray, normals: np.ndarray, site_cone: SiteCone, system: StaticSystem) -> SiteCone:
    """The smallest V̄-shaped box containing a realised joint's cone V = {v: rows v ≥ 0} (small LPs):
    per tangent the extreme removal angles of T(V) (from the sample normals) and the extreme
    rotation ratios θ = ω_k / v_n of V's section at v_n = 1. Used to relax V̄'s bounds (§6.3)."""
    from .kinematic import _moment, _rows

    s = site_cone.site
    n = s.normal
    blo, bhi, tlo, thi = [], [], [], []
    # translations v = n̂ + Σ x_k t_k: normals·(n̂ + X x) ≥ 0 ⇔ (normals·X) x ≥ −normals·n̂
    tx = np.array(s.tangents).T
    a_ub = normals @ tx
    b0 = normals @ n
    for k in range(len(s.tangents)):
        ext = []
        for sign in (-1.0, 1.0):
            obj = np.zeros(len(s.tangents))
            obj[k] = -sign
            res = linprog(obj, A_ub=-a_ub, b_ub=b0, bounds=[(-1e3, 1e3)] * len(s.tangents), method="highs")
            ext.append(math.atan(sign * -res.fun) if res.status == 0 else sign * math.pi / 2)
        blo.append(ext[0])
        bhi.append(ext[1])
        base = _rows(system, n, s.centre)
        mom = _moment(system, np.cross(s.tangents[k], n))
        lo = _lp_max(-mom, rows, base, rows.shape[1])
        hi = _lp_max(mom, rows, base, rows.shape[1])
        tlo.append(-lo if lo is not None else site_cone.theta_lo[k])
        thi.append(hi if hi is not None else site_cone.theta_hi[k])
    return SiteCone(s, np.array(blo), np.array(bhi), np.array(tlo), np.array(thi), site_cone.twist)


# ---------------------------------------------------------------------------------------------------
# 2D


@dataclass
class PlanarSite:
    """What the 2D realiser needs of a site: the contact segment, its frame, the union's boundary."""

    p1: np.ndarray
    p2: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    prism_axis: np.ndarray
    boundary: LoopDistance
    depth_a: float  # extent of the union below the contact line (along −n̂)
    depth_b: float

    @cached_property
    def frames(self) -> ContactFrames:
        return ContactFrames(self.p1, self.p2, self.prism_axis)


def moved_section(pts, p1, p2, normal) -> tuple[np.ndarray, np.ndarray]:
    """What part B gains from part A when the flat contact p1–p2 (normal ``normal`` from A into B)
    becomes the profile through ``pts`` ((n, 3), or (L, n, 3) for L profiles; samples from one end
    to the other): the section's signed area (mm²; negative where the profile bulges into B) and
    its first moment ∫p dA (world, mm³), of the polygon the samples and the chord close."""
    p = np.asarray(pts, float)
    one = p.ndim == 2
    p = p[None] if one else p
    p1 = np.asarray(p1, float)
    chord = np.asarray(p2, float) - p1
    t_hat = chord / np.linalg.norm(chord)
    rel = p - p1
    t, h = rel @ t_hat, rel @ np.asarray(normal, float)
    t1, h1 = np.roll(t, -1, axis=1), np.roll(h, -1, axis=1)
    cross = t * h1 - t1 * h
    # traversed from p2 to p1, the same section has the other orientation
    sign = np.where(t[:, -1] >= t[:, 0], 1.0, -1.0)
    area = 0.5 * sign * cross.sum(axis=1)
    mt = sign * ((t + t1) * cross).sum(axis=1) / 6.0
    mh = sign * ((h + h1) * cross).sum(axis=1) / 6.0
    moment = area[:, None] * p1 + mt[:, None] * t_hat + mh[:, None] * np.asarray(normal, float)
    return (area[0], moment[0]) if one else (area, moment)


@dataclass
class OwnWeight:
    """A joint that alone holds its part B carries B's weight, which its own profile changes: B
    gains (or loses) the section between the flat contact and the profile. ``per_area`` (k, 2):
    for each of the joint's wrenches, the in-plane weight of B per mm² of its section (system
    units: the load case's, e1 and e2 components); ``area0``/``moment0``: the section B already
    has from this site in the masses the wrenches were computed with (:func:`moved_section` of
    the previous iteration's joint; 0 at first)."""

    per_area: np.ndarray
    area0: float = 0.0
    moment0: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def extra_load(self, area, moment, frame) -> np.ndarray:
        """(L, k, 3): the planar wrench (system coordinates) of the weight L candidates' sections
        (``area`` (L,), ``moment`` (L, 3)) add to B, for each of the k load cases."""
        da = np.asarray(area, float) - self.area0
        dm = np.asarray(moment, float) - self.moment0
        e12 = np.asarray(frame.basis[:2], float).T
        r = ((dm - np.outer(da, frame.ref)) / frame.scale) @ e12  # (L, 2): ∫(p − ref)/scale dA
        f = np.asarray(self.per_area, float)  # (k, 2)
        out = np.empty((len(da), len(f), 3))
        out[:, :, :2] = da[:, None, None] * f[None]
        out[:, :, 2] = r[:, :1] * f[None, :, 1] - r[:, 1:] * f[None, :, 0]
        return out


def planar_profile(ps: PlanarSite, tilt: float, kind: str, params) -> PlanarProfile:
    """``params``: the kind's, then for a hooked profile the two end angles (radians; the offset's
    end slopes are their tangents)."""
    u = math.cos(tilt) * ps.normal + math.sin(tilt) * ps.tangent
    k = len(PARAM_NAMES[kind])
    if len(params) == k:
        return ps.frames.profile(u, kind, params, ends="clamped")
    t1, t2 = params[k:]
    if max(abs(t1), abs(t2)) > math.radians(HOOK_MAX_DEG) + 1e-12:
        raise ValueError("end angle beyond the bound")
    return ps.frames.profile(u, kind, params[:k], ends="clamped", end_slopes=(math.tan(t1), math.tan(t2)))


def _profile_samples(profile: PlanarProfile, steps: np.ndarray):
    """Samples at n abscissae from 0 to a: ``np.linspace(0, a, n)`` to the last bit (``steps`` =
    arange(n)), without its per-call cost."""
    xs = steps * (profile.a / (len(steps) - 1))
    xs[-1] = profile.a
    return (xs, *profile.sample_at(xs))


def targets(site_cone: SiteCone, system: StaticSystem, wrenches=None) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals of V̄ and unit wrenches the joint must carry (see :class:`Objective`)."""
    faces = _unit_rows(site_cone.face_rows(system))
    ws = [w for w in (wrenches or []) if np.linalg.norm(w) > 1e-9]
    if not ws:
        return faces, np.zeros((0, faces.shape[1]))
    return faces, wrench_targets(np.array(ws))


def wrench_targets(ws: np.ndarray) -> np.ndarray:
    """The unit wrenches (k, d), then a small cone of directions around each (2d per wrench): the
    joint must carry it with a margin, or the denser sampling of the verification (and the parts'
    new centroids) tip it over. ``ws`` (L, k, d): each candidate's own wrenches, (L, k(1 + 2d), d)."""
    ws = np.asarray(ws, float)
    unit = ws / np.linalg.norm(ws, axis=-1, keepdims=True)
    dim = ws.shape[-1]
    steps = (np.eye(dim)[:, None, :] * np.array([-1.0, 1.0])[None, :, None]).reshape(2 * dim, dim)
    around = unit[..., None, :] + WRENCH_MARGIN * steps
    around = around.reshape(*unit.shape[:-2], unit.shape[-2] * 2 * dim, dim)
    return np.concatenate([unit, around / np.linalg.norm(around, axis=-1, keepdims=True)], axis=-2)


class Objective:
    """Eq. 18 on V̄'s faces, plus the same distance for the wrenches the kinematic design routes
    through the joint; when there are wrenches, the faces only break ties (weight :data:`FACE_WEIGHT`).

    Beyond the paper: equilibrium needs V ⊆ V̄ only in the directions the loads use. A joint family
    may be unable to contain a face of V̄ (a box in motion space) yet carry the actual wrench —
    e.g. a hook's pull comes with a lift, while V̄'s rotational face asks for a pure pull. With the
    wrenches in cone(N), the kinematic design's forces balance the loads on the realised joints.

    One instance per joint search: the distances are warm-started from the previous candidate's,
    faces and wrenches in one batch (they share the cone)."""

    def __init__(self, faces, wrenches):
        self.faces, self.wrenches = faces, wrenches
        self._targets = np.vstack([faces, wrenches]) if len(wrenches) else np.asarray(faces, float)
        self._weights = np.concatenate([np.full(len(faces), FACE_WEIGHT if len(wrenches) else 1.0),
                                        np.ones(len(wrenches))])
        self._distances = ConeDistances()

    def __call__(self, rows) -> float:
        return float(self._weights @ self._distances.each(rows.T, self._targets))

    def many(self, rows, lanes=None, wrenches=None) -> list[float]:
        """The objective of each candidate's rows (L, m, d) in one batch; ``lanes``: each
        candidate's search, for the cone distances' warm start (:meth:`ConeDistances.each_many`).
        ``wrenches`` (L, k, d): each candidate's own wrench targets (:func:`wrench_targets`), in
        place of the instance's."""
        rows = np.asarray(rows)
        tg = self._targets
        if wrenches is not None:
            tg = np.concatenate([np.broadcast_to(self.faces, (len(rows), *np.shape(self.faces))), wrenches], axis=1)
        each = self._distances.each_many(rows.transpose(0, 2, 1), tg, lanes)
        return [float(self._weights @ d) for d in each]


def realise_planar(site_cone: SiteCone, ps: PlanarSite, system: StaticSystem, direction, alpha_deg: float | None,
                   kinds=(N_TYPE, Z_TYPE), n_samples: int = SAMPLES_2D, margin: float | None = None,
                   min_width: float | None = None, max_tilt_deg: float = MAX_TILT_DEG, grid: int = 2,
                   refine: int = 2, wrenches=None, min_radius: float = MIN_RADIUS, fixed_u=None,
                   escalate_from: float | None = None, lone: bool = False, keep=None,
                   keep_only: bool = False, own_weight: OwnWeight | None = None,
                   hooks: bool | None = None, free_form: bool | None = None) -> Realisation:
    """``fixed_u``: the principal direction another joint between the same two parts already has
    (Fig. 8: one u for all of them), instead of searching the tilt. ``escalate_from``: search a
    finer grid when the best joint still misses a wrench at least this large (norm;
    :data:`ESCALATE_DISTANCE`). ``lone``: the joint alone holds its part (towards the parts
    before it), so nothing else carries what it misses: with ``escalate_from``, a near miss of a
    wrench is searched once more on a grid two steps finer (:data:`LONE_MISS_DISTANCE`).
    ``keep`` = (kind, z): the site's joint of the previous iteration, kept without a search when,
    on this iteration's shapes, cones and wrenches, it is feasible and good enough (meets V̄, or
    carries every wrench), else a candidate the search must beat. ``keep_only``: keep it whenever
    it is feasible (a joint the kinematic design took as it is: ``pipeline.FIX_MISSED_JOINTS``).
    ``own_weight``: each candidate's wrenches carry, besides ``wrenches``, the weight its own
    section adds to part B (:class:`OwnWeight`, aligned with ``wrenches``). ``hooks`` (default
    :data:`HOOKED_ENDS`): a joint that still misses a wrench after the finer grids may get hooked
    ends (:data:`HOOK_MAX_DEG`; never with a bend radius to keep, a kink has none). ``free_form``
    (default :data:`FREE_FORM`): with :data:`~.profiles.S_TYPE` among ``kinds``, a ``lone`` joint
    that still misses a wrench after that is searched in the s-type family (:func:`_search_free`); with
    ``kinds`` the s-type alone, it is the only search."""
    faces, wr = targets(site_cone, system, wrenches)
    objective = Objective(faces, wr)
    w0 = np.array([np.asarray(w, float) for w in wrenches or []]).reshape(-1, 3)
    carried = np.linalg.norm(w0, axis=1) > 1e-9  # the wrenches targets() keeps
    if own_weight is not None and not carried.any():
        own_weight = None
    span = float(np.linalg.norm(ps.p2 - ps.p1))
    fixed_tilt = None
    if fixed_u is not None:
        fu = np.asarray(fixed_u, float)
        fixed_tilt = math.atan2(float(fu @ ps.tangent), float(fu @ ps.normal))
        if abs(fixed_tilt) > math.radians(max_tilt_deg):
            raise ValueError(f"the shared principal direction is {math.degrees(fixed_tilt):.1f} deg from this "
                             f"contact's normal (more than {max_tilt_deg:g} deg)")
    margin = MARGIN_FRACTION * span if margin is None else margin
    min_width = MIN_WIDTH_FRACTION * span if min_width is None else min_width
    radius = min_radius
    hooks = (HOOKED_ENDS if hooks is None else hooks) and radius <= 0
    radius_steps = np.linspace(0.0, 1.0, RADIUS_CHECK_DENSITY * n_samples)
    sin_a = math.sin(math.radians(alpha_deg)) if alpha_deg is not None else 0.0
    sin_aim = math.sin(math.radians(alpha_deg + ALPHA_AIM_DEG)) if alpha_deg is not None else 0.0
    e = None if direction is None else np.asarray(direction, float)
    evals = [0]
    steps = np.arange(float(n_samples))

    def evaluate_many(kind, zs, penalty=PENALTY, lanes=None):
        """(score, info) of each candidate z; the boundary, the generalised normals and the cone
        distances of all of them in one batch (``lanes``: as :meth:`Objective.many`)."""
        out = [(math.inf, None)] * len(zs)
        built = []  # (position, profile, samples, normals, their removal direction, violation so far)
        needs = []
        for i, z in enumerate(zs):
            evals[0] += 1
            tilt = z[0] if fixed_tilt is None else fixed_tilt
            if abs(tilt) > math.radians(max_tilt_deg) + 1e-12:
                continue
            try:
                prof = planar_profile(ps, tilt, kind, z[1:])
            except ValueError:
                continue
            xs, pts, nrm = _profile_samples(prof, steps)
            ctrl = prof.nodes[0]
            viol = sum(max(0.0, min_width - g) ** 2 for g in np.diff(ctrl).tolist()) / span ** 2
            # exact extremes of the offset (spline overshoot included) within each part's depth along n̂:
            # the boundary-distance samples alone are unsigned and can step over a thin far wall
            lo, hi = prof.offset_range()
            c = abs(math.cos(tilt))
            viol += (max(0.0, hi * c - (ps.depth_b - margin)) ** 2
                     + max(0.0, -lo * c - (ps.depth_a - margin)) ** 2) / span ** 2
            # a milling tool (or a clearance offset) of radius r must fit every concave bend: |κ| ≤ 1/r
            if radius > 0:
                xr = radius_steps * prof.a
                kappa = np.abs(prof.curvature_term(xr)) / (1.0 + prof.slope(xr) ** 2) ** 1.5
                viol += float(np.sum(np.maximum(kappa * radius - 1.0, 0.0) ** 2)) / len(xr)
            # the margin away from the flat ends; on them at least END_CLEARANCE × the distance to
            # the end (the end itself lies on the union's boundary)
            need = np.minimum(margin, END_CLEARANCE * np.minimum(xs, prof.a - xs))
            need[(xs > ctrl[1]) & (xs < ctrl[-2])] = margin
            needs.append(need)
            ee = prof.frame.ey if e is None else e  # a free removal direction: along the joint's own u
            built.append((i, prof, pts, nrm, ee, viol))
        if not built:
            return out
        n = len(steps)
        pts_all = np.concatenate([b[2] for b in built])
        short = ps.boundary.shortfall(pts_all, np.concatenate(needs)).reshape(len(built), n)
        rows_all = planar_generalized_normals(pts_all, np.concatenate([b[3] for b in built]), system.basis,
                                              system.ref, system.scale).reshape(len(built), n, 3)
        own = [None] * len(built)
        tw = None
        if own_weight is not None:
            area, moment = moved_section(pts_all.reshape(len(built), n, 3), ps.p1, ps.p2, ps.normal)
            own = (w0[None] - own_weight.extra_load(area, moment, system))[:, carried]
            tw = wrench_targets(own)
        dists = objective.many(rows_all, None if lanes is None else [lanes[b[0]] for b in built], tw)
        for (i, prof, pts, nrm, ee, viol), sf, rows, dist, ow in zip(built, short, rows_all, dists, own):
            viol += float(np.sum(sf ** 2)) / span ** 2
            aim = viol
            if alpha_deg is not None:
                # n̂·e is unimodal in the slope y' (largest where n̂ ∥ e), so its minimum over the whole
                # profile is at the samples or at y''s exact extremes: between two samples of a sharp
                # 4 mm joint the flank turned 0.02° past α, and its brick missed α on the solids
                ne = np.concatenate([nrm @ ee, extreme_normals(prof) @ ee])
                viol += float(np.sum(np.maximum(sin_a - ne, 0.0) ** 2))
                aim += float(np.sum(np.maximum(sin_aim - ne, 0.0) ** 2))
            score = dist + penalty * aim + SHARPNESS * _sharpness(nrm, ee, prof.frame.ey)
            out[i] = (score, (prof, pts, nrm, rows, dist, viol, wrenches if ow is None else list(ow)))
        return out

    def evaluate(kind, z, penalty=PENALTY):
        return evaluate_many(kind, [z], penalty)[0]

    tilt_max = math.radians(max_tilt_deg)
    hmax = max(0.0, min(ps.depth_a, ps.depth_b) - margin)

    loaded = escalate_from is not None and any(np.linalg.norm(w) >= escalate_from for w in wrenches or [])

    def good_enough(found):
        """Met V̄ (Σ dist, faces and wrenches), or, for a joint that carries a load, every wrench
        (the faces then only break ties), and feasible."""
        if found is None or found[3][5] > FEASIBLE_VIOLATION:
            return False
        return found[3][4] <= Z_WORTH_DISTANCE or (
            loaded and _worst_wrench_distance(found[3][3], found[3][6], escalate_from) <= GOOD_DISTANCE)

    def polished(found):
        kind = found[1]
        return _polish_feasible(found, lambda z, penalty: evaluate(kind, z, penalty),
                                _scale(kind, found[2], span, tilt_max))

    grid_kinds = [k for k in kinds if k != S_TYPE]
    free_form = (FREE_FORM if free_form is None else free_form) and S_TYPE in kinds

    def best_of_kinds(g, found=None, hooked=False):
        for kind in grid_kinds:  # the simpler n-type first; a z-type only when it does better
            rz = _search(kind, evaluate_many, span, min_width, tilt_max, hmax, g, refine, fixed_tilt, hooked)
            if hooked and rz is not None and rz[3][5] > FEASIBLE_VIOLATION:
                rz = polished(rz)  # a steep hook's best ends at its bounds, a little violated
            if rz is not None and (found is None or _rank(rz[0], rz[3]) < _rank(found[0], found[3])):
                found = rz
            if good_enough(found):
                break
        return found

    found = None
    if keep is not None:
        kind, z = keep[0], np.asarray(keep[1], float)
        v, info = evaluate_many(kind, [z])[0]
        found = None if info is None else (v, kind, z, info)
    settled = keep_only and found is not None and found[3][5] <= FEASIBLE_VIOLATION
    if not settled and free_form and found is not None and found[1] == S_TYPE:
        # the previous iteration's s-type: the n/z families missed this joint there, so on the new
        # wrenches it is searched in the s-type family alone, from that joint first (on the
        # scarecrow at α 25° the second iteration's arm joint took 9.0 s searched afresh, 4 of them
        # in the n/z searches)
        if not good_enough(found):
            moved = _search_free(evaluate_many, span, min_width, tilt_max, hmax, fixed_tilt,
                                 len(found[2]) > 1 + S_NODES, good_enough, starts=[found[2]])
            if moved is not None and _rank(moved[0], moved[3]) < _rank(found[0], found[3]):
                found = moved
        settled = True
    if not settled and not good_enough(found):
        found = best_of_kinds(grid, found)

    def missed(found) -> float:  # its worst loaded wrench's distance from its cone
        return _worst_wrench_distance(found[3][3], found[3][6], escalate_from)

    if not settled and escalate_from is not None and found is not None and missed(found) > ESCALATE_DISTANCE:
        found = best_of_kinds(grid + 1, found)
    if not settled and lone and escalate_from is not None and found is not None and \
            LONE_MISS_DISTANCE < missed(found) <= ESCALATE_DISTANCE:
        found = best_of_kinds(grid + 2, found)
    if not settled and hooks and escalate_from is not None and found is not None and \
            missed(found) > (LONE_MISS_DISTANCE if lone else ESCALATE_DISTANCE):
        found = best_of_kinds(grid + 1, found, hooked=True)
    if not settled and free_form and (found is None or lone and escalate_from is not None and
                                      missed(found) > LONE_MISS_DISTANCE):
        free = _search_free(evaluate_many, span, min_width, tilt_max, hmax, fixed_tilt, hooks, good_enough)
        if free is not None and free[3][5] > FEASIBLE_VIOLATION:
            free = polished(free)
        if free is not None and (found is None or _rank(free[0], free[3]) < _rank(found[0], found[3])):
            found = free
    if found is None:
        raise ValueError(f"contact {span:.3g} mm long: too short for a joint with margin {margin:.3g}")
    if found[3][5] > POLISH_VIOLATION:
        found = polished(found)
    v, kind, z, (prof, pts, nrm, rows, dist, viol, carried_wrenches) = found
    if fixed_tilt is not None:
        z = np.concatenate([[fixed_tilt], z[1:]])
    params = dict(zip(PARAM_NAMES[kind], map(float, z[1:])))
    if prof.hooked:
        params["end_slope1"], params["end_slope2"] = prof.end_slopes
    params["tilt_deg"] = math.degrees(float(z[0]))
    rz = Realisation(-1, kind, params, prof.frame.ey.copy(), dist, viol <= FEASIBLE_VIOLATION, prof, pts, nrm, rows,
                     evals[0], wrench_miss=_worst_wrench_distance(rows, carried_wrenches, escalate_from or 0.0),
                     section_moved=moved_section(pts, ps.p1, ps.p2, ps.normal))
    if viol > FEASIBLE_VIOLATION:
        rz.notes.append(f"constraints violated by {math.sqrt(viol):.3g} (scaled)")
    return rz


def extreme_normals(prof: PlanarProfile) -> np.ndarray:
    """The unit normals of a 2D profile at its slope's exact extremes (spline overshoot included):
    with the samples' they bound n̂·e over the whole profile."""
    s_ext = np.array(prof.slope_range())
    return (np.outer(-s_ext, prof.frame.ex) + prof.frame.ey) / np.sqrt(1.0 + s_ext ** 2)[:, None]


def _worst_wrench_distance(rows, wrenches, least: float) -> float:
    """The largest distance to the cone of ``rows`` of a unit wrench whose norm is at least
    ``least`` (the wrenches themselves, not the margin cones about them)."""
    ws = [np.asarray(w, float) for w in (wrenches or [])]
    return max((nnls(rows.T, w / n)[1] for w in ws for n in [float(np.linalg.norm(w))] if n > 1e-9 and n >= least),
               default=0.0)


def _scale(kind, z, span, tilt_max) -> np.ndarray:
    """The search's scale of each entry of z = (tilt, the kind's params[, the two end angles])."""
    k = len(PARAM_NAMES[kind])
    return np.array([tilt_max] + [span] * k + [math.radians(HOOK_MAX_DEG)] * (len(z) - 1 - k))


def _search(kind, evaluate_many, span, min_width, tilt_max, hmax, grid, refine, fixed_tilt=None, hooked=False):
    """Grid over (tilt, widths, heights[, end angles]), then Nelder–Mead from the ``refine`` best
    points (the tilt only on the grid's one value when it is fixed). The grid is evaluated as one
    batch, and the Nelder–Mead searches run in lockstep, each step's points of all of them in one
    batch (:func:`_in_lockstep`)."""
    n_int = 4 if kind == N_TYPE else 5
    wmax = (span - (n_int - 2) * min_width) / 2
    if wmax <= min_width:
        return None
    tilts = np.linspace(-tilt_max, tilt_max, 2 * grid + 1) if fixed_tilt is None else np.array([fixed_tilt])
    ws = np.linspace(min_width, wmax, grid)
    hs = np.linspace(-hmax, hmax, 2 * grid + 1)
    cands = []
    for t in tilts:
        for w1 in ws:
            for w2 in ws:
                if kind == N_TYPE:
                    cands += [(t, w1, h, w2) for h in hs if abs(h) > 1e-12]
                else:
                    cands += [(t, w1, h1, h2, w2) for h1 in hs[::2] for h2 in hs[::2] if abs(h1) + abs(h2) > 1e-12]
    if hooked:
        ends = [(t1, t2) for t1 in np.radians(HOOK_SEEDS_DEG) for t2 in np.radians(HOOK_SEEDS_DEG)]
        cands = [c + e for c in cands for e in ends]
    if not cands:
        return None
    zs = [np.array(z) for z in cands]
    best = sorted(((_rank(*vi), vi, z) for vi, z in zip(evaluate_many(kind, zs), zs)), key=lambda b: b[0])[:refine]
    scale = _scale(kind, zs[0], span, tilt_max)

    def values(ys, lanes):
        return [v for v, _ in evaluate_many(kind, [y * scale for y in ys], lanes=lanes)]

    found = _in_lockstep([_nelder_mead(z / scale, xatol=1e-4, fatol=1e-10, maxiter=NM_MAXITER, stall=NM_STALL)
                          for _, _, z in best],
                         values)
    results = []
    for (_, (val, info), z), (x, _) in zip(best, found):
        zz = x * scale
        v, info2 = evaluate_many(kind, [zz])[0]
        if info2 is None or v > val:
            zz, v, info2 = z, val, info
        results.append((v, kind, zz, info2))
    return min(results, key=lambda r: _rank(r[0], r[3]))


def _search_free(evaluate_many, span, min_width, tilt_max, hmax, fixed_tilt, hooked, good_enough, starts=()):
    """The s-type's search (:data:`FREE_FORM`): z = (tilt, h1…h5[, two end angles]) in the box
    ±(tilt_max, hmax, HOOK_MAX_DEG), :data:`FREE_CANDIDATES` random points of it (one batch, a
    fixed seed: the design is deterministic), then L-BFGS-B from the best in turn until a result is
    ``good_enough``, at most :data:`FREE_STARTS`. Nelder–Mead, the n/z families' search, stalls in
    these 8 dimensions (session 23: random starts reached wrench distances of 0.02–0.08 on the
    scarecrow's arm, L-BFGS-B 0 from 3 of 8). None when the nodes would be closer than
    ``min_width``. ``starts``: points z to descend from first (the random ones are drawn only
    when none of those is good enough)."""
    if span / (S_NODES + 1) < min_width:
        return None
    hook = math.radians(HOOK_MAX_DEG) * (1 - 1e-9)
    box = np.array([tilt_max] + [max(hmax, 1e-9)] * S_NODES + ([hook] * 2 if hooked else []))
    lo, hi = -np.ones(len(box)), np.ones(len(box))
    if fixed_tilt is not None:  # not searched (evaluate_many uses the fixed one)
        lo[0] = hi[0] = 0.0

    def values(ys):
        return np.array([min(v, 1e12) for v, _ in evaluate_many(S_TYPE, [y * box for y in ys])])

    def value_and_gradient(y):
        v = values(np.vstack([y, y + FREE_STEP * np.eye(len(y))]))
        return v[0], (v[1:] - v[0]) / FREE_STEP

    def ranked_seeds():  # only when the given starts are not good enough
        seeds = np.random.default_rng(0).uniform(-1.0, 1.0, (FREE_CANDIDATES, len(box)))
        seeds[:, 0] = np.clip(seeds[:, 0], lo[0], hi[0])
        ranked = sorted(zip(evaluate_many(S_TYPE, [y * box for y in seeds]), seeds), key=lambda r: _rank(*r[0]))
        yield from (y for _, y in ranked[:FREE_STARTS])

    given = [np.clip(np.asarray(z, float) / box, lo, hi) for z in starts if len(z) == len(box)]
    best = None
    for y0 in itertools.chain(given, ranked_seeds()):
        res = minimize(value_and_gradient, y0, jac=True, method="L-BFGS-B", bounds=list(zip(lo, hi)),
                       options={"maxiter": FREE_MAXITER})
        v, info = evaluate_many(S_TYPE, [res.x * box])[0]
        if info is None:
            continue
        found = (v, S_TYPE, res.x * box, info)
        if best is None or _rank(v, info) < _rank(best[0], best[3]):
            best = found
        if good_enough(found):
            break
    return best


def _nelder_mead(x0, xatol: float, fatol: float, maxiter: int, stall=None):
    """scipy's Nelder–Mead (``minimize(method="Nelder-Mead")``: not adaptive, no bounds, only an
    iteration cap) step for step, as a generator: it yields the points it needs, (k, N), is sent
    their values, and returns (x, f). scipy's own calls the function one point at a time; this lets
    several searches share batches (:func:`_in_lockstep`). Its initial simplex and its shrink steps
    ask for all their points at once (they do not depend on each other's values).

    ``stall`` = (k, abs, rel), beyond scipy: stop when the best value has gained no more than
    abs + rel·|best| in the last k iterations (:data:`NM_STALL`)."""
    rho, chi, psi, sigma = 1.0, 2.0, 0.5, 0.5
    x0 = np.asarray(x0, float).flatten()
    n = len(x0)
    sim = np.empty((n + 1, n))
    sim[0] = x0
    for k in range(n):
        y = np.array(x0, copy=True)
        y[k] = (1 + 0.05) * y[k] if y[k] != 0 else 0.00025
        sim[k + 1] = y
    fsim = np.array((yield sim.copy()), float)
    for _ in range(2):  # scipy sorts twice (an unstable sort: ties may swap)
        ind = np.argsort(fsim)
        sim, fsim = np.take(sim, ind, 0), np.take(fsim, ind, 0)
    iterations = 1
    bests = [fsim[0]]
    while iterations < maxiter:
        if np.max(np.ravel(np.abs(sim[1:] - sim[0]))) <= xatol and np.max(np.abs(fsim[0] - fsim[1:])) <= fatol:
            break
        if stall is not None and len(bests) > stall[0] and \
                bests[-1 - stall[0]] - fsim[0] <= stall[1] + stall[2] * abs(fsim[0]):
            break
        xbar = np.add.reduce(sim[:-1], 0) / n
        xr = (1 + rho) * xbar - rho * sim[-1]
        fxr = (yield xr[None])[0]
        shrink = False
        if fxr < fsim[0]:
            xe = (1 + rho * chi) * xbar - rho * chi * sim[-1]
            fxe = (yield xe[None])[0]
            sim[-1], fsim[-1] = (xe, fxe) if fxe < fxr else (xr, fxr)
        elif fxr < fsim[-2]:
            sim[-1], fsim[-1] = xr, fxr
        elif fxr < fsim[-1]:  # outside contraction
            xc = (1 + psi * rho) * xbar - psi * rho * sim[-1]
            fxc = (yield xc[None])[0]
            if fxc <= fxr:
                sim[-1], fsim[-1] = xc, fxc
            else:
                shrink = True
        else:  # inside contraction
            xcc = (1 - psi) * xbar + psi * sim[-1]
            fxcc = (yield xcc[None])[0]
            if fxcc < fsim[-1]:
                sim[-1], fsim[-1] = xcc, fxcc
            else:
                shrink = True
        if shrink:
            sim[1:] = sim[0] + sigma * (sim[1:] - sim[0])
            fsim[1:] = yield sim[1:].copy()
        iterations += 1
        ind = np.argsort(fsim)
        sim, fsim = np.take(sim, ind, 0), np.take(fsim, ind, 0)
        bests.append(fsim[0])
    return sim[0], float(np.min(fsim))


def _in_lockstep(searches, values) -> list:
    """Run generator searches (:func:`_nelder_mead`) together: at each step the points every
    unfinished search asks for are evaluated by one ``values(points, lanes)`` call (``lanes``:
    each point's search) and sent back. Returns each search's result."""
    results = [None] * len(searches)
    asks = {}
    for i, g in enumerate(searches):
        asks[i] = next(g)
    while asks:
        order = list(asks)
        lanes = [i for i in order for _ in range(len(asks[i]))]
        vals = values([y for i in order for y in asks[i]], lanes)
        at, nxt = 0, {}
        for i in order:
            k = len(asks[i])
            try:
                nxt[i] = searches[i].send(vals[at:at + k])
            except StopIteration as done:
                results[i] = done.value
            at += k
        asks = nxt
    return results


def _polish_feasible(found, evaluate_z, scale):
    """Nelder–Mead once more from an infeasible optimum ``found`` = (value, kind, z, info) with the
    penalty ``FEASIBLE_PENALTY`` times heavier (``evaluate_z(z, penalty)`` → (value, info); the
    search in z / ``scale``); the result replaces it when it ranks better (feasible, or less violated).

    With a squared penalty the optimum of an active constraint always violates it a little,
    by about 1/PENALTY: on a 14-block bonded tower the joints of a brick removed at 44° met V̄
    exactly but missed α by 0.1° (flanks steeper than 85° from the removal direction), and the
    brick was not assemblable. Only infeasible results are polished, so the others do not change."""
    v0, key, z0, info0 = found
    heavy = PENALTY * FEASIBLE_PENALTY
    res = minimize(lambda y: evaluate_z(y * scale, heavy)[0], z0 / scale, method="Nelder-Mead",
                   options={"xatol": 1e-6, "fatol": 1e-12, "maxiter": NM_MAXITER})
    v, info = evaluate_z(res.x * scale, PENALTY)
    if info is None:
        return found
    viol0, viol = info0[5], info[5]
    better = viol <= FEASIBLE_VIOLATION or viol < viol0 * (1 - 1e-9)
    return (v, key, res.x * scale, info) if better else found


def _rank(value, info):
    """Feasible candidates (constraints met) before infeasible ones, then by objective value:
    an infeasible joint cannot be built (its split fails), however well it would carry the load."""
    feasible = info is not None and info[5] <= FEASIBLE_VIOLATION
    return (0 if feasible else 1, value)


# ---------------------------------------------------------------------------------------------------
# 3D (n-type patch)


@dataclass
class PatchSite:
    polygon: np.ndarray  # contact polygon (world)
    normal: np.ndarray
    boundary: BoundaryDistance | MeshDistance  # the exact one for small contacts (pipeline._patch_site)
    depth_a: float
    depth_b: float


def realise_patch(site_cone: SiteCone, ps: PatchSite, system: StaticSystem, direction, alpha_deg: float | None,
                  n_samples: int = SAMPLES_3D, margin: float | None = None, grid: int = 9,
                  wrenches=None, max_tilt_deg: float = 45.0, tilt_grid: int = 3, fixed_u=None,
                  kinds=(N_TYPE, Z_TYPE), rectangle=None) -> Realisation:
    """``fixed_u``: as for :func:`realise_planar` (Fig. 8), the two tilts then follow from it.
    ``kinds``: the n-type patch first; the z-type patch (both orientations) only when the n-type
    does not meet V̄ or its constraints — as in 2D. ``rectangle``: the contact's inscribed
    rectangle (:func:`profiles.inscribed_rectangle`) when a realisation of this site already has it.

    Without it, the patch is searched over each of the contact's largest rectangles (several when
    they tie, as on the sphere's near-regular contacts) and the best joint's rectangle is kept: the
    search's tilt grid follows the rectangle's sides, so which of two equal rectangles is taken
    changes the joint, and until session 11 rounding decided it."""
    faces, wr = targets(site_cone, system, wrenches)
    objective = Objective(faces, wr)
    rects = ([rectangle] if rectangle is not None
             else inscribed_rectangle(ps.polygon, ps.normal, prefer=direction, ties=True))
    tied = len(rects)
    rects = rects[:MAX_TIED_RECTANGLES]
    tmax = math.radians(max_tilt_deg)
    evaluators = [_patch_evaluator(r, objective, ps, system, direction, alpha_deg, n_samples, margin, fixed_u, tmax)
                  for r in rects]
    found = None
    for kind in kinds:
        for axis in ((0,) if kind == N_TYPE else (0, 1)):
            rz = _search_patch(kind, axis, evaluators, grid, tmax, tilt_grid if fixed_u is None else 1)
            if rz is not None and (found is None or _rank(rz[0], rz[3]) < _rank(found[0], found[3])):
                found = rz
        if found is not None and found[3][4] <= GOOD_DISTANCE and found[3][5] <= FEASIBLE_VIOLATION:
            break
    if found is None:
        raise ValueError("contact too thin for a patch joint")
    # no feasibility polish here (:func:`_polish_feasible`): on the sphere it cost the design its
    # assemblability and took 153 s instead of 66 (more iterations)
    v, (kind, axis, which), z, (patch, pts, nrm, rows, dist, viol) = found
    fixed = evaluators[which].fixed
    if fixed is not None:
        z = np.concatenate([z[:-2], fixed])
    params = {"inset": float(z[0]), "l1": float(patch.l1), "l2": float(patch.l2),
              "tilt1_deg": math.degrees(float(z[-2])), "tilt2_deg": math.degrees(float(z[-1]))}
    if kind == N_TYPE:
        params["h"] = float(z[1])
    else:
        params.update(h1=float(z[1]), h2=float(z[2]), axis=int(axis))
    rz = Realisation(-1, f"patch-{kind}", params, patch.u.copy(), dist, viol <= FEASIBLE_VIOLATION, patch, pts, nrm,
                     rows, sum(ev.count for ev in evaluators), rectangle=rects[which])
    if viol > FEASIBLE_VIOLATION:
        rz.notes.append(f"constraints violated by {math.sqrt(viol):.3g} (scaled)")
    if len(rects) > 1:
        some = f"{len(rects)} of {tied}" if tied > len(rects) else f"{len(rects)}"
        rz.notes.append(f"searched over {some} equal inscribed rectangles, kept #{which + 1}")
    return rz


@dataclass
class _PatchEvaluator:
    """A patch joint's objective and constraints over one rectangle: ``evaluate(kind, axis, z)``."""
    evaluate: object
    hmax: float  # the heights' bound
    fixed: tuple | None  # the tilts when u is fixed (Fig. 8)
    counter: list

    @property
    def count(self) -> int:
        return self.counter[0]


def _patch_evaluator(rectangle, objective, ps, system, direction, alpha_deg, n_samples, margin, fixed_u,
                     tmax) -> _PatchEvaluator:
    corner, e1, e2, l1, l2 = rectangle
    fixed = None
    if fixed_u is not None:
        fu = np.asarray(fixed_u, float)
        un = float(fu @ ps.normal)
        if un <= math.cos(tmax) * np.linalg.norm(fu):
            raise ValueError("the shared principal direction is too far from this contact's normal")
        fixed = (math.atan(float(fu @ e1) / un), math.atan(float(fu @ e2) / un))
    span = min(l1, l2)
    margin = MARGIN_FRACTION * span if margin is None else margin
    sin_a = math.sin(math.radians(alpha_deg)) if alpha_deg is not None else 0.0
    sin_aim = math.sin(math.radians(alpha_deg + ALPHA_AIM_DEG)) if alpha_deg is not None else 0.0
    e = None if direction is None else np.asarray(direction, float)
    flat = np.asarray(ps.polygon, float)
    flat_rows = generalized_normals(flat, np.tile(ps.normal, (len(flat), 1)), system.ref, system.scale)
    hmax = max(0.0, min(ps.depth_a, ps.depth_b) - margin)
    evals = [0]
    m = max(2, int(round(math.sqrt(n_samples))))
    st = np.linspace(0, 1, m)
    S, T = (g.ravel() for g in np.meshgrid(st, st, indexing="ij"))
    inner = (S > 0) & (S < 1) & (T > 0) & (T < 1)

    def evaluate(kind, axis, z):
        """z: (inset, h, tilt1, tilt2) for the n-type, (inset, h1, h2, tilt1, tilt2) for the z-type."""
        evals[0] += 1
        inset, hs = float(z[0]), [float(v) for v in z[1:-2]]
        t1, t2 = (float(z[-2]), float(z[-1])) if fixed is None else fixed
        if not (0 <= inset < 0.45) or max(map(abs, hs)) > hmax + 1e-12 or max(abs(t1), abs(t2)) > tmax:
            return math.inf, None
        o = corner + inset * (l1 * e1 + l2 * e2)
        d = ps.normal + math.tan(t1) * e1 + math.tan(t2) * e2  # tilted principal direction: a 3D hook
        a1, a2 = (1 - 2 * inset) * l1, (1 - 2 * inset) * l2
        try:
            patch = (BicubicPatch.n_type(o, e1, e2, a1, a2, hs[0], d) if kind == N_TYPE
                     else BicubicPatch.z_type(o, e1, e2, a1, a2, hs[0], hs[1], axis, d))
        except ValueError:
            return math.inf, None
        pts, nrm = patch.point(S, T), patch.normal(S, T)
        viol = 0.0
        d = ps.boundary(pts[inner])  # the border lies on the contact's edge, where the margin does not apply
        viol += float(np.sum(np.maximum(margin - d, 0.0) ** 2)) / span ** 2
        ee = patch.u if e is None else e
        aim = viol
        if alpha_deg is not None:
            ne = nrm @ ee
            viol += float(np.sum(np.maximum(sin_a - ne, 0.0) ** 2))
            aim += float(np.sum(np.maximum(sin_aim - ne, 0.0) ** 2))
        rows = np.vstack([generalized_normals(pts, nrm, system.ref, system.scale), flat_rows])
        dist = objective(rows)
        return dist + PENALTY * aim + SHARPNESS * _sharpness(nrm, ee, ps.normal), (patch, pts, nrm, rows, dist, viol)

    return _PatchEvaluator(evaluate, hmax, fixed, evals)


def _search_patch(kind, axis, evaluators, grid, tmax, tilt_grid):
    """Grid over (inset, heights, tilts) on every rectangle's evaluator, then Nelder–Mead from the
    :data:`PATCH_STARTS` best points of each; the best result wins. The z-type's grid is coarser
    in the heights (two of them) and untilted; Nelder–Mead still moves the tilts."""
    tilts = [0.0] if tilt_grid <= 1 or kind == Z_TYPE else list(np.linspace(-tmax, tmax, tilt_grid))
    scored = []
    for which, ev in enumerate(evaluators):
        hmax = ev.hmax
        if kind == N_TYPE:
            heights = [(h,) for h in np.linspace(-hmax, hmax, grid) if abs(h) > 1e-12]
            insets = np.linspace(0.02, 0.3, 4)
        else:
            hz = np.linspace(-hmax, hmax, 5)
            heights = [(h1, h2) for h1 in hz for h2 in hz if abs(h1) + abs(h2) > 1e-12]
            insets = np.linspace(0.02, 0.3, 3)
        cands = [(i, *h, a, b) for i in insets for h in heights for a in tilts for b in tilts]
        scored += [(ev.evaluate(kind, axis, np.array(c)), np.array(c), which) for c in cands]
    if not scored:
        return None
    scored.sort(key=lambda r: _rank(r[0][0], r[0][1]))
    starts = [s for which in range(len(evaluators)) for s in [s for s in scored if s[2] == which][:PATCH_STARTS]]
    results = []
    for (best_v, best_info), best_z, which in starts:
        evaluate, hmax = evaluators[which].evaluate, evaluators[which].hmax
        scale = np.array([1.0] + [max(hmax, 1e-9)] * (len(best_z) - 3) + [tmax, tmax])
        res = minimize(lambda y, sc=scale, f=evaluate: f(kind, axis, y * sc)[0], best_z / scale,
                       method="Nelder-Mead", options={"xatol": 1e-5, "fatol": 1e-10, "maxiter": 300})
        z = res.x * scale if res.fun <= best_v else best_z
        v, info = evaluate(kind, axis, z)
        if info is None or _rank(v, info) > _rank(best_v, best_info):
            z = best_z
            v, info = evaluate(kind, axis, z)
        if info is not None:
            results.append((v, (kind, axis, which), z, info))
    return min(results, key=lambda r: _rank(r[0], r[3])) if results else None
