"""Kinematic design (MOCCA §6.2, Eq. 13): the required joint motion cones V̄ of every joint site.

Each site's V̄ (in the joint frame: normal n̂ from A into B, tangents t_k, rotation axes
a_k = t_k × n̂) is a polyhedral cone; per tangent k (one in 2D, two in 3D), at the contact centre c:

* translational faces — B's removal directions between the angles β_lo and β_hi from n̂ towards
  t_k; the faces' generalised normals are the forces g_lo = −sin β_lo n̂ + cos β_lo t_k and
  g_hi = sin β_hi n̂ − cos β_hi t_k;
* rotational faces — θ_lo v_n ≤ ω_k ≤ θ_hi v_n for the rotation ω_k about a_k (the paper's
  rectangle/cuboid section): generalised normals −θ_lo n̂ + a_k (a moment) and θ_hi n̂ − a_k.
  θ_lo < 0 < θ_hi is a push along n̂ at a lever arm 1/|θ| (beyond the contact's ends: at its
  ends θ is the flat contact's). In 2D, where the parts' depths are known (``reach``), the arm is
  bounded by what a joint can realise (:func:`rotational_reach`);
* 3D also twist faces — n̂ ± τ times a moment about n̂ (τ = 0: no twist restraint, as a flat contact);
* plus n̂ at the contact's corners, the flat contact's own faces (the joint keeps flat ends).

Ψ = (β, θ, τ) per site, bounded so that V̄ ⊆ the planar contact's cone (β ∈ [−90°, 90°],
θ within the contact's lever arms) with apertures β_hi − β_lo ≥ ``min_aperture_deg`` and
θ_hi − θ_lo ≥ ``min_rotation_fraction`` of the flat contact's, so that V̄ stays realisable
(Fig. 12's grey bound).

Improvement over the paper: Eq. 13 minimises the motion-based energy E(w, V̄) — itself a maximum
over motions, so a bilevel problem. By duality (Eq. 8) E = min_{λ ≥ 0} ½‖Σ λ_k f_k(Ψ) + w‖², so
we minimise over (Ψ, λ, d) jointly: one smooth single-level NLP, solved with IPOPT (casadi).
Phase 1 minimises the energy; if it reaches equilibrium, phase 2 keeps equilibrium as an
equality — also under gravity tilted by ``robust_tilt_deg`` — and maximises the apertures, so
the joints are as blunt as stability allows (a steeper lean needs sharper joints, Fig. 19),
and a realisation that is slightly blunter than V̄ still stands.

Assemblability (Eq. 12): each free part j has a removal direction e_j = −d_j (unit) with
ĝ·e_j ≥ sin α for every translational face of its sites towards earlier parts, and n̂·e_j ≥ sin α
for the planar contacts kept as they are.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from contextlib import closing
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import nnls

from ..motion.equilibrium import StaticSystem
from ..motion.tilt import tilted_gravity
from .sites import JointSite, SiteReport

MIN_APERTURE_DEG = 30.0
MIN_ROTATION_FRACTION = 0.25
ROBUST_TILT_DEG = 1.0
TWIST_MAX = 0.5  # moment/(normal force × length scale) a 3D joint may resist about its normal
ENERGY_TOL = 1e-9  # relative energy counted as equilibrium by the kinematic model
#: IPOPT iterations of phase 1 with the exact Hessian (the gravity designs). Its objective's tiny
#: aperture term (1e-6) keeps IPOPT from converging: it ran to 3000 iterations on the towers
#: (0.8 s) with the energy at 1e-10 long before; phase 2 maximises the apertures anyway. With 600
#: every bench case gives the same design (300 changed the diagonal overhang's). Single-key
#: designs (L-BFGS phase 1) keep 3000: at 600 the sphere's design lost its interlocking
PHASE1_MAX_ITER = 600
#: ... and it stops (IPOPT's iteration callback) at the first iterate that meets every bound and
#: constraint within 1e-9 with a relative energy at most this × ENERGY_TOL per load case: the
#: aperture tie-break kept the energy hovering about 1e-10 after that (0.6e-10 … 1.3e-9 from
#: iteration 350 to 600 on the 14-brick 30° tower). Phase 2 maximises the apertures from there.
#: None: run to PHASE1_MAX_ITER (session 16: phase 1 then took 1.3–1.65 s of the 14-brick towers'
#: ~2.4 s; see docs/design.md, "Phase 1 stops once it has settled")
PHASE1_STOP = 0.1
#: seconds between heartbeats while waiting for worker processes (a forked start here, the
#: joints being built in the pipeline): ``heartbeat()`` lets a GUI repaint and take a cancel
HEARTBEAT_S = 0.25
#: IPOPT iterations of the robust phase 2 (equilibrium also under the tilted gravities), which
#: counts only when IPOPT converged. Where it converged it took 14–181 iterations on every bench
#: case and engine test but one (1152, two contacts of one pair bridged). Where it did not, it
#: hovered about feasibility to 1500 on the 10° bonded tower (2.9 s) and on the 3D diagonal
#: overhang, and stopped infeasible at 1313 on the 30° one, before the phase 2 without the tilt
#: took over: their last iterates were feasible at some counts (the 10° tower's at 400, 3e-9)
ROBUST_PHASE2_MAX_ITER = 400
CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: phase 1's tie-break towards blunt joints (× Σ apertures), which phase 2 then maximises
APERTURE_WEIGHT = 1e-6
#: a phase-1 optimum short of equilibrium but with a relative energy below this is polished
#: without the aperture term
POLISH_ENERGY = 1e-5


@dataclass(frozen=True)
class SiteReach:
    """What a 2D joint at a site can reach (mm): ``height``, its largest height along n̂ (the
    realiser's bound, the parts' depth less the margin), and ``beyond`` (low end, high end), how
    far the union of the two parts goes on past the contact's ends along its tangent."""

    height: float
    beyond: tuple[float, float]


def rotational_reach(height: float, beyond: float, half: float, sin_ag, cos_ag):
    """The realisable lever arm of a rotational face at the contact end ``half`` mm from the
    centre, as a constraint q · a ≥ b on its lever fraction q = |θ| · half / L (1 at the flat
    contact's end): returns (a, b). ``sin_ag``, ``cos_ag``: sin and cos of α + γ, with γ = ∠(n̂, e)
    for the removal direction e (numbers or casadi expressions: the constraint is smooth in e).

    The face is a push along n̂ whose line of action lies D = half / q from the centre. A joint
    whose normals keep within 90° − α of e carries it only with a flat stretch there or with
    normals tilted both ways from n̂, and those tilted away from e have at most 90° − α − γ to
    spare. Two flanks ``height`` apart along n̂, one tilted φ₁ towards e and one φ₂ away, move the
    line of action height / (cot φ₁ + cot φ₂) past the points they stand on, and those lie at most
    ``beyond`` past the end. With every normal within 90° of n̂ (no undercut of the contact line,
    φ₁ ≤ 90°) that is D ≤ half + beyond + height · cot(α + γ): the bound used here. At γ = 90° − α
    (and nothing beyond) it is the flat contact in rotation, q = 1. Undercuts (φ₁ up to
    90° − α + γ) allow up to height / (tan(α + γ) − tan(γ − α)).

    Measured with the realiser alone, each site asked to carry one such push (session 15, α 5°;
    tests/engine/test_design_lever_arms.py): on two 20 × 20 blocks side by side (height 18.4 mm,
    nothing beyond the ends) it carried a push 30 mm past the end at γ 20° (bound 39.5; 45 mm
    missed), 30 mm at γ 45° (bound 15.4; 40 mm missed by 0.048), 10 mm at γ 60° (8.6), 1 mm at
    γ 70° (4.9: 2 mm missed by 0.04), none at γ 85° (0). On a side contact of the 30° bonded tower
    (10 mm, height 19.5 mm) 14 mm at γ 45° (bound 16.3; 16 mm missed by 0.12). So the bound is
    about what the n- and z-type profiles reach up to γ ≈ 60°, and more than they reach at steeper
    removal directions."""
    return (1.0 + beyond / half) * sin_ag + (height / half) * cos_ag, sin_ag


@dataclass
class SiteCone:
    """The required motion cone V̄ of one site (angles in radians, θ per scaled length)."""

    site: JointSite
    beta_lo: np.ndarray  # per tangent
    beta_hi: np.ndarray
    theta_lo: np.ndarray
    theta_hi: np.ndarray
    twist: tuple[float, float] = (0.0, 0.0)

    def translational_faces(self) -> list[np.ndarray]:
        n = self.site.normal
        out = []
        for t, lo, hi in zip(self.site.tangents, self.beta_lo, self.beta_hi):
            out.append(-math.sin(lo) * n + math.cos(lo) * t)
            out.append(math.sin(hi) * n - math.cos(hi) * t)
        return out

    def face_rows(self, system: StaticSystem) -> np.ndarray:
        """Generalised normals f_k (rows, in the system's coordinates) of V̄'s faces."""
        s = self.site
        base = _rows(system, s.normal, s.centre)
        rows = [_rows(system, g, s.centre) for g in self.translational_faces()]
        for k, t in enumerate(s.tangents):
            m = _moment(system, np.cross(t, s.normal))
            rows.append(-self.theta_lo[k] * base + m)
            rows.append(self.theta_hi[k] * base - m)
        rows += [_rows(system, s.normal, p) for p in s.corners]
        if not system.planar:
            m = _moment(system, s.normal)
            rows.append(base + self.twist[1] * m)
            rows.append(base - self.twist[0] * m)
        return np.array(rows)

    def aperture_deg(self) -> list[float]:
        return [math.degrees(h - lo) for lo, h in zip(self.beta_lo, self.beta_hi)]

    def to_dict(self) -> dict:
        return {"beta_lo_deg": [math.degrees(b) for b in self.beta_lo],
                "beta_hi_deg": [math.degrees(b) for b in self.beta_hi],
                "theta_lo": [float(v) for v in self.theta_lo], "theta_hi": [float(v) for v in self.theta_hi],
                "twist": list(self.twist), "aperture_deg": self.aperture_deg()}


@dataclass(frozen=True)
class FixedJoint:
    """A realised joint the kinematic design takes as it is: its sample points' generalised
    normals carry the site's wrench, its unit normals bound the removal direction (α), and ``box``
    (the smallest V̄ containing its cone) stands for it among the result's cones."""

    box: SiteCone
    rows: np.ndarray
    normals: np.ndarray

    @classmethod
    def of(cls, box: SiteCone, rows: np.ndarray, normals: np.ndarray) -> FixedJoint:
        """With the rows and the normals reduced to their cones' extreme rays: the same cone of
        wrenches, and the same α bound (a unit normal in the cone of others has n·e ≥ sin α when
        they have). A 2D joint's 50 samples come down to a few, and IPOPT's time with them (on
        the Tree-like family 50 rows per fixed joint took a relaxed kinematic design to 50 s)."""
        return cls(box, rows[_extreme_rays(rows)], normals[_extreme_rays(normals)])


def _extreme_rays(vectors: np.ndarray, tol: float = 1e-9) -> list[int]:
    """Indices of vectors that generate the cone of all of them: each in turn is dropped when the
    ones still kept (but itself) generate it (NNLS residual ≤ tol of its norm)."""
    keep = [i for i in range(len(vectors)) if np.linalg.norm(vectors[i]) > 0.0]
    for i in list(keep):
        others = [k for k in keep if k != i]
        if others and nnls(vectors[others].T, vectors[i])[1] <= tol * np.linalg.norm(vectors[i]):
            keep = others
    return keep


@dataclass
class LoadCase:
    w: np.ndarray  # generalised loads of all free parts (system columns)
    parts: set[str] | None = None  # the stage's parts (None: all)


@dataclass
class KinematicResult:
    cones: list[SiteCone]
    directions: dict[str, np.ndarray]  # removal direction e_j = −d_j of each free part
    energy: float  # relative energy (Σ over load cases of E / ½‖w‖²) of phase 1
    equilibrium: bool
    assemblable: bool
    phase2: bool
    status: str
    notes: list[str] = field(default_factory=list)
    #: per site, the wrench each load case needs the joint to carry (Σ_k λ_k f_k, system coordinates)
    wrenches: dict[int, list[np.ndarray]] = field(default_factory=dict)
    #: the bounds and constraints met (IPOPT converged, or violated by at most 1e-7)
    feasible: bool = True
    #: per site, the load vector (``LoadCase.w``) of the case each of its ``wrenches`` is for
    wrench_loads: dict[int, list[np.ndarray]] = field(default_factory=dict)


def _moment_matrix(system: StaticSystem, point) -> np.ndarray:
    """M with rows(g, p) = M @ g: [g; ((p − ref)/L) × g], projected to the plane when planar."""
    r = (np.asarray(point, float) - system.ref) / system.scale
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    m = np.vstack([np.eye(3), skew])
    if system.planar:
        e1, e2, e3 = system.basis
        return np.vstack([e1 @ m[:3], e2 @ m[:3], e3 @ m[3:]])
    return m


def _rows(system: StaticSystem, g, p) -> np.ndarray:
    return _moment_matrix(system, p) @ np.asarray(g, float)


def _moment(system: StaticSystem, axis) -> np.ndarray:
    """The row of a pure unit moment about ``axis``."""
    a = np.asarray(axis, float)
    if system.planar:
        return np.array([0.0, 0.0, a @ system.basis[2]])
    return np.concatenate([np.zeros(3), a])


def load_cases(system: StaticSystem, gravity, lateral_deg: float | None, stages: list[set[str]] | None
               ) -> list[LoadCase]:
    """Gravity (or gravity tilted by ``lateral_deg`` over azimuths) for the whole assembly or each stage."""
    g = np.asarray(gravity, float) / np.linalg.norm(gravity)
    dirs = [g] if not lateral_deg else tilted_gravities(system, g, lateral_deg)
    cases = []
    for d in dirs:
        w = system.gravity_vector(d)
        if stages is None:
            cases.append(LoadCase(w))
            continue
        for st in stages:
            cases.append(LoadCase(_stage_load(system, d, st), st))
    return cases


def push_apart_case(system: StaticSystem) -> LoadCase:
    """MOCCA §7's interlocking load: at every contact, unit forces pushing its two parts apart
    (push_apart_vector divides them by the number of contacts; λ ~ 1 suits IPOPT better)."""
    return LoadCase(system.push_apart_vector() * max(1, len(system.structure.contacts)))


def tilted_gravities(system: StaticSystem, g, deg: float) -> list[np.ndarray]:
    if system.planar:
        axes = [system.basis[2], -system.basis[2]]
    else:
        e1, e2 = _perp(g)
        axes = [math.cos(a) * e1 + math.sin(a) * e2 for a in np.linspace(0, 2 * math.pi, 8, endpoint=False)]
    return [tilted_gravity(g, ax, deg) for ax in axes]


def _perp(v):
    a = np.eye(3)[int(np.argmin(np.abs(v)))]
    e1 = np.cross(v, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(v, e1)


def _stage_load(system: StaticSystem, g, parts: set[str]) -> np.ndarray:
    bodies = [b for b in system.structure.bodies if not b.grounded]
    total = sum(b.weight for b in bodies)
    return system.wrench_vector((b.name, g * b.weight / total, b.centroid) for b in bodies if b.name in parts)


class KinematicDesign:
    """Builds and solves Eq. 13 for one structure, its sites and its kept contacts."""

    def __init__(self, system: StaticSystem, kept_system: StaticSystem | None, report: SiteReport,
                 sequence: list[str], alpha_deg: float | None, min_aperture_deg: float = MIN_APERTURE_DEG,
                 min_rotation_fraction: float = MIN_ROTATION_FRACTION, lower: dict[int, SiteCone] | None = None,
                 movable: Sequence[str] | None = None, hessian: str = "exact",
                 reach: dict[int, SiteReach] | None = None, own_u: Sequence[str] = (),
                 fixed: dict[int, FixedJoint] | None = None):
        """``reach``: per site index, what its 2D joint can reach (bounds V̄'s lever arms,
        :func:`rotational_reach`); ``own_u``: parts whose joint the realiser lets come out along
        its own u rather than the removal direction (there γ = 0, the most the bound allows);
        ``fixed``: per site index, a realised joint taken as it is (no V̄ designed there)."""
        self.system, self.kept, self.report = system, kept_system, report
        self.reach = reach or {}
        self.own_u = set(own_u)
        # parts that need a removal direction: the system's free parts, unless some parts are held
        # for the statics but must still go in (the key of an interlocking assembly)
        self.movable = list(movable) if movable is not None else None
        # "limited-memory" (L-BFGS) for the push-apart load of an interlocking design: there the
        # exact Hessian of the bilinear λ·f(Ψ) is so indefinite that IPOPT regularises it by ~1e5
        # and creeps (3000 iterations, no progress on the 6-part sphere); L-BFGS reaches E ~ 1e-10
        self.hessian = hessian
        self.sites = report.sites
        self.sequence = sequence
        self.alpha = None if alpha_deg is None else math.radians(alpha_deg)
        self.min_ap = math.radians(min_aperture_deg)
        self.min_rot = min_rotation_fraction
        self.lower = lower or {}  # site index -> a realised joint's cone, which V̄ must contain
        self.fixed = fixed or {}  # site index -> a realised joint taken as it is (no V̄ designed)
        self._heartbeat = None  # solve()'s, while it runs in this process (not in forked starts)
        self.nt = 1 if system.planar else 2

    # ------------------------------------------------------------------------------------------
    def bounds(self, site: JointSite) -> dict[str, list[tuple[float, float]]]:
        """Per parameter family, per tangent, (low, high) bounds: V̄ ⊆ the flat contact's cone."""
        h, L = math.pi / 2, self.system.scale
        out = {"beta_lo": [(-h, h - self.min_ap)] * self.nt, "beta_hi": [(-h + self.min_ap, h)] * self.nt,
               "theta_lo": [], "theta_hi": []}
        for lo_x, hi_x in site.extents:
            rmin, rmax = -L / max(hi_x, 1e-12), L / max(-lo_x, 1e-12)
            out["theta_lo"].append((rmin, rmax - self.min_rot * (rmax - rmin)))
            out["theta_hi"].append((rmin + self.min_rot * (rmax - rmin), rmax))
        low = self.lower.get(site.index)
        if low is not None:  # relaxed to the realised cone (MOCCA §6.3, last paragraph): V̄ ⊇ V
            for key in ("beta_lo", "theta_lo"):
                out[key] = [(a, max(a, min(b, v))) for (a, b), v in zip(out[key], getattr(low, key))]
            for key in ("beta_hi", "theta_hi"):
                out[key] = [(min(b, max(a, v)), b) for (a, b), v in zip(out[key], getattr(low, key))]
        return out

    def solve(self, cases: list[LoadCase], robust_cases: list[LoadCase] | None = None,
              initial: KinematicResult | None = None, starts: int = 6, seed: int = 0,
              workers: int = 1, progress=None, heartbeat=None) -> KinematicResult:
        """Multi-start phase 1 (the first start that reaches equilibrium and assemblability wins,
        else the lowest energy), then phase 2 from it (on ``robust_cases``, else on ``cases``).
        ``workers`` > 1 solves the next starts in that many forked processes while the earlier ones
        are judged: the same starts, taken in the same order by the same rule, so the result is the
        serial one (a relaxed iteration that finds no equilibrium runs all 7 starts, ~1.3 s each on
        the Horse-sized case).
        ``progress(k)`` after the k-th start (it may raise to cancel); ``heartbeat()`` about every
        :data:`HEARTBEAT_S`, from IPOPT's iterations in this process and while waiting for a
        forked start (it may raise too)."""
        self._heartbeat = heartbeat
        try:
            return self._solve_starts(cases, robust_cases, initial, starts, seed, workers, progress)
        finally:
            self._heartbeat = None

    def _solve_starts(self, cases, robust_cases, initial, starts, seed, workers, progress) -> KinematicResult:
        p1 = None
        with closing(self._phase1_results(cases, list(self._starts(initial, starts, seed)), workers)) as results:
            for k, r in enumerate(results, 1):
                if progress is not None:
                    progress(k)
                if p1 is None or (r.feasible and not p1.feasible) or r.feasible == p1.feasible and (
                        r.energy < p1.energy - 1e-12 or (r.assemblable and not p1.assemblable)):
                    p1 = r
                if p1.equilibrium and p1.assemblable:
                    break
        if not p1.equilibrium:
            return p1
        if robust_cases is None:  # no tilt margin asked for: phase 2 on the plain cases
            robust_cases = cases
        p2 = self._solve(robust_cases, phase=2, initial=p1,
                         max_iter=ROBUST_PHASE2_MAX_ITER if robust_cases is not cases else None)
        # phase 2: feasible, equilibrium kept; the robust one converged, not merely feasible where
        # the iteration cap stopped it
        if p2.equilibrium and (robust_cases is cases or p2.status in CONVERGED):
            p2.energy = p1.energy
            return p2
        if robust_cases is not cases:
            plain = self._solve(cases, phase=2, initial=p1)
            if plain.equilibrium:
                plain.energy = p1.energy
                plain.notes.append(f"robust phase 2 failed ({p2.status}); apertures maximised without the tilt margin")
                return plain
        p1.notes.append(f"phase 2 failed ({p2.status}); kept the phase-1 cones")
        return p1

    def _phase1(self, cases: list[LoadCase], start: KinematicResult) -> KinematicResult:
        """Phase 1 from one start, polished where it stopped just short of equilibrium."""
        r = self._solve(cases, phase=1, initial=start)
        if self.hessian != "exact" and not r.equilibrium and r.energy < 1e-3:
            polished = self._solve(cases, phase=1, initial=r, hessian="exact")  # Newton, near the optimum
            if polished.energy < r.energy:
                r = polished
        if not r.equilibrium and r.energy < POLISH_ENERGY:
            # the energy alone, from near its optimum: the aperture term's pull (phase 2's job)
            # kept the 13-part 3D assembly at E ~ 1e-8 through 3000 iterations
            polished = self._solve(cases, phase=1, initial=r, hessian="exact", aperture_weight=0.0)
            if polished.energy < r.energy:
                r = polished
        return r

    def _phase1_results(self, cases: list[LoadCase], starts: list[KinematicResult], workers: int):
        """Phase 1 from each start, in order; with ``workers`` > 1 up to that many ahead at once in
        forked processes (IPOPT is deterministic, so each result is the one a serial run gets).
        The consumer may stop early: the starts still running are then terminated."""
        if workers <= 1 or len(starts) <= 1:
            for start in starts:
                yield self._phase1(cases, start)
            return
        import multiprocessing as mp

        global _FORKED
        _FORKED = (self, cases)
        pool = mp.get_context("fork").Pool(min(workers, len(starts)))
        try:
            pending = [pool.apply_async(_phase1_forked, (st,)) for st in starts[:workers]]
            for k in range(len(starts)):
                ahead = pending.pop(0)
                while self._heartbeat is not None and not ahead.ready():
                    ahead.wait(HEARTBEAT_S)
                    if not ahead.ready():
                        self._heartbeat()
                r = ahead.get()
                if k + workers < len(starts):
                    pending.append(pool.apply_async(_phase1_forked, (starts[k + workers],)))
                yield r
        finally:
            pool.terminate()
            pool.join()
            _FORKED = None

    def _starts(self, initial: KinematicResult | None, count: int, seed: int):
        """Initial cones for the multi-start (phase 1 is non-convex: λ·f(Ψ) is bilinear)."""
        if initial is not None:
            yield initial
        rng = np.random.default_rng(seed)
        for k in range(count):
            cones = []
            for s in self.sites:
                b = self.bounds(s)
                vals = {}
                for key, bb in b.items():
                    lo, hi = np.array(bb).T
                    frac = [0.999, 0.5, 0.75, 0.25][k] if k < 4 else rng.uniform(0.05, 0.95)
                    if key.endswith("_lo"):
                        frac = 1.0 - frac
                    vals[key] = lo + frac * (hi - lo)
                cones.append(SiteCone(s, vals["beta_lo"], vals["beta_hi"], vals["theta_lo"], vals["theta_hi"]))
            yield KinematicResult(cones, {}, math.inf, False, False, False, "start")

    def _solve(self, cases: list[LoadCase], phase: int, initial: KinematicResult | None,
               hessian: str | None = None, aperture_weight: float = APERTURE_WEIGHT,
               max_iter: int | None = None) -> KinematicResult:
        sysm, nt = self.system, self.nt
        x, x0, lbx, ubx = [], [], [], []
        g_expr, lbg, ubg = [], [], []

        def var(name, n, lo, hi, start):
            v = ca.SX.sym(name, n)
            x.append(v)
            lbx.extend(np.broadcast_to(lo, n).tolist())
            ubx.extend(np.broadcast_to(hi, n).tolist())
            x0.extend(np.clip(np.broadcast_to(start, n), np.broadcast_to(lo, n), np.broadcast_to(hi, n)).tolist())
            return v

        def cons(e, lo, hi):
            g_expr.append(e)
            n = e.shape[0]
            lbg.extend([lo] * n)
            ubg.extend([hi] * n)

        params: dict[int, dict] = {}
        wrench_expr: dict[int, list] = {}
        wrench_loads: dict[int, list] = {}
        prev = {c.site.index: c for c in initial.cones} if initial else {}
        aperture_sum = 0
        for s in self.sites:
            if s.index in self.fixed:
                continue
            b = self.bounds(s)
            pc = prev.get(s.index)
            ps = {}
            for key, bb in b.items():
                lo, hi = np.array(bb).T
                start = getattr(pc, key) if pc is not None else 0.5 * (lo + hi)
                ps[key] = var(f"{key}{s.index}", nt, lo, hi, start)
            cons(ps["beta_hi"] - ps["beta_lo"], self.min_ap, math.pi)
            rng_rot = np.array([hb[1] - la[0] for la, hb in zip(b["theta_lo"], b["theta_hi"])])
            cons((ps["theta_hi"] - ps["theta_lo"]) / ca.DM(rng_rot), self.min_rot, 1.0)
            aperture_sum = aperture_sum + ca.sum1(ps["beta_hi"] - ps["beta_lo"])
            aperture_sum = aperture_sum + ca.sum1((ps["theta_hi"] - ps["theta_lo"]) / ca.DM(rng_rot))
            if not sysm.planar:
                ps["twist"] = var(f"tw{s.index}", 2, 0.0, TWIST_MAX, list(pc.twist) if pc is not None else 0.0)
                aperture_sum = aperture_sum - ca.sum1(ps["twist"]) / TWIST_MAX
            params[s.index] = ps

        # removal directions of the free parts
        dirs = {}
        free = [n for n in self.sequence if n in sysm.col] if self.movable is None else self.movable
        for name in free:
            start = initial.directions[name] if initial and name in initial.directions else self._start_direction(name)
            if sysm.planar:
                e1, e2, _ = sysm.basis
                th = var(f"th_{name}", 1, -10.0, 10.0, math.atan2(start @ e2, start @ e1))
                dirs[name] = ca.cos(th) * ca.DM(e1) + ca.sin(th) * ca.DM(e2)
            else:
                e = var(f"e_{name}", 3, -1.0, 1.0, start)
                cons(ca.dot(e, e), 1.0, 1.0)
                dirs[name] = e

        # face rows f_k(Ψ) as expressions
        site_rows = {}
        for s in self.sites:
            if s.index in self.fixed:
                continue
            ps = params[s.index]
            m = ca.DM(_moment_matrix(sysm, s.centre))
            n = ca.DM(s.normal)
            base = ca.DM(_rows(sysm, s.normal, s.centre))
            rows = []
            for k, t in enumerate(s.tangents):
                lo, hi = ps["beta_lo"][k], ps["beta_hi"][k]
                rows.append(m @ (-ca.sin(lo) * n + ca.cos(lo) * ca.DM(t)))
                rows.append(m @ (ca.sin(hi) * n - ca.cos(hi) * ca.DM(t)))
                mom = ca.DM(_moment(sysm, np.cross(t, s.normal)))
                rows.append(-ps["theta_lo"][k] * base + mom)
                rows.append(ps["theta_hi"][k] * base - mom)
            rows += [ca.DM(_rows(sysm, s.normal, p)) for p in s.corners]
            if not sysm.planar:
                mom = ca.DM(_moment(sysm, s.normal))
                rows.append(base + ps["twist"][1] * mom)
                rows.append(base - ps["twist"][0] * mom)
            site_rows[s.index] = rows

        # assemblability (Eq. 12)
        if self.alpha is not None:
            sa = math.sin(self.alpha)
            for s in self.sites:
                if s.part_b not in dirs:
                    continue
                if s.index in self.fixed:
                    cons(ca.DM(self.fixed[s.index].normals) @ dirs[s.part_b], sa, ca.inf)
                    continue
                lo, hi = params[s.index]["beta_lo"], params[s.index]["beta_hi"]
                e = dirs[s.part_b]
                for k, t in enumerate(s.tangents):
                    t = ca.DM(t)
                    n = ca.DM(s.normal)
                    cons(ca.dot(-ca.sin(lo[k]) * n + ca.cos(lo[k]) * t, e), sa, ca.inf)
                    cons(ca.dot(ca.sin(hi[k]) * n - ca.cos(hi[k]) * t, e), sa, ca.inf)
            for c, _ in self.report.kept:
                if c.part_b in dirs:
                    cons(ca.dot(ca.DM(c.normal), dirs[c.part_b]), sa, ca.inf)
            if sysm.planar:
                for s in self.sites:
                    if s.index not in self.fixed:
                        self._lever_arms(s, params[s.index], dirs.get(s.part_b), cons)

        # energies (force form, Eq. 8) per load case
        energy = 0
        for ci, case in enumerate(cases):
            res = ca.DM(case.w)
            cols_keep = np.ones(sysm.nv, bool)
            if case.parts is not None:
                for name, c0 in sysm.col.items():
                    if name not in case.parts:
                        cols_keep[c0:c0 + sysm.dof] = False
            for s in self.sites:
                if case.parts is not None and not (self._in(s.part_a, case) and self._in(s.part_b, case)):
                    continue
                if s.part_a not in sysm.col and s.part_b not in sysm.col:
                    continue  # between two held parts: carries nothing (and its λ would be free)
                fx = self.fixed.get(s.index)
                if fx is not None:
                    lam = var(f"l{ci}_{s.index}", len(fx.rows), 0.0, ca.inf, 0.1)
                    f = ca.DM(fx.rows.T) @ lam
                else:
                    lam = var(f"l{ci}_{s.index}", len(site_rows[s.index]), 0.0, ca.inf, 0.1)
                    f = sum(lam[k] * r for k, r in enumerate(site_rows[s.index]))
                wrench_expr.setdefault(s.index, []).append(f)
                wrench_loads.setdefault(s.index, []).append(case.w)
                res = res + self._place(f, s.part_a, s.part_b)
            if self.kept is not None and self.kept.nrows:
                rows = np.arange(self.kept.nrows)
                if case.parts is not None:
                    ok = [self._in(self.kept.structure.contacts[self.kept.row_contact[r]].part_a, case)
                          and self._in(self.kept.structure.contacts[self.kept.row_contact[r]].part_b, case)
                          for r in rows]
                    rows = rows[np.array(ok, bool)] if len(rows) else rows
                if len(rows):
                    lam = var(f"k{ci}", len(rows), 0.0, ca.inf, 0.1)
                    bt = ca.DM(self.kept.B[rows].T.toarray())
                    res = res + bt @ lam
            idx = np.flatnonzero(cols_keep).tolist()
            res = res[idx]
            scale = 0.5 * float(case.w @ case.w) or 1.0
            if phase == 1:
                energy = energy + 0.5 * ca.dot(res, res) / scale
            else:
                cons(res, 0.0, 0.0)

        if phase == 1:
            f_obj = energy - aperture_weight * aperture_sum
        else:
            f_obj = -aperture_sum
        X = ca.vertcat(*x)
        G = ca.vertcat(*g_expr) if g_expr else ca.SX(0, 1)
        if max_iter is None:
            max_iter = PHASE1_MAX_ITER if phase == 1 and self.hessian == "exact" else 3000
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": max_iter,
                "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-8}
        if (hessian or self.hessian) != "exact":
            opts["ipopt.hessian_approximation"] = hessian or self.hessian
        beat = None
        done = None
        if phase == 1 and self.hessian == "exact" and aperture_weight > 0 and PHASE1_STOP is not None:
            done = self._settled(ca.Function("energy", [X], [energy]), len(cases), lbx, ubx, lbg, ubg)
        if self._heartbeat is not None or done is not None:
            beat = _IterationCallback(X.shape[0], G.shape[0], self._heartbeat, done)
            opts["iteration_callback"] = beat
        solver = ca.nlpsol("kinematic", "ipopt", {"x": X, "f": f_obj, "g": G}, opts)
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        if beat is not None and beat.error is not None:
            raise beat.error
        status = solver.stats()["return_status"]
        xv = np.array(sol["x"]).ravel()
        vals = ca.Function("vals", [X], [energy if phase == 1 else ca.SX(0)])
        e_val = float(vals(xv)) if phase == 1 else 0.0

        cones = []
        for s in self.sites:
            if s.index in self.fixed:
                cones.append(self.fixed[s.index].box)
                continue
            ps = params[s.index]
            fv = {key: np.array(ca.Function("v", [X], [v])(xv)).ravel() for key, v in ps.items()}
            tw = (float(fv["twist"][0]), float(fv["twist"][1])) if "twist" in fv else (0.0, 0.0)
            cones.append(SiteCone(s, fv["beta_lo"], fv["beta_hi"], fv["theta_lo"], fv["theta_hi"], tw))
        directions = {}
        for name, e in dirs.items():
            fe = ca.Function("e", [X], [e])
            v = np.array(fe(xv)).ravel()
            directions[name] = v / np.linalg.norm(v)
        g_val = np.array(ca.Function("g", [X], [G])(xv)).ravel() if G.shape[0] else np.zeros(0)
        violation = float(max(np.max(np.concatenate([np.array(lbg) - g_val, g_val - np.array(ubg), [0.0]])),
                              np.max(np.concatenate([np.array(lbx) - xv, xv - np.array(ubx), [0.0]]))))
        # IPOPT may stop with an error in a step after it has reached a feasible optimum (L-BFGS)
        feasible = status in CONVERGED or violation <= 1e-7
        assemblable = self.alpha is None or (feasible and self._assemblable(cones, directions))
        eq = feasible and (e_val <= ENERGY_TOL * len(cases) if phase == 1 else True)
        wrenches = {i: [np.array(ca.Function("w", [X], [f])(xv)).ravel() for f in fs] for i, fs in wrench_expr.items()}
        return KinematicResult(cones, directions, e_val, eq, assemblable, phase == 2, status, wrenches=wrenches,
                               feasible=feasible, wrench_loads=wrench_loads)

    @staticmethod
    def _settled(energy_fn, n_cases: int, lbx, ubx, lbg, ubg):
        """Phase 1's stop: the iterate's energy at most PHASE1_STOP × the equilibrium tolerance and
        every bound and constraint met within 1e-9."""
        lo_x, hi_x, lo_g, hi_g = (np.asarray(v, float) for v in (lbx, ubx, lbg, ubg))
        limit = PHASE1_STOP * ENERGY_TOL * n_cases

        def done(x, g) -> bool:
            if float(energy_fn(x)) > limit:
                return False
            viol = max(float(np.max(lo_x - x, initial=0.0)), float(np.max(x - hi_x, initial=0.0)),
                       float(np.max(lo_g - g, initial=0.0)), float(np.max(g - hi_g, initial=0.0)))
            return viol <= 1e-9

        return done

    # ------------------------------------------------------------------------------------------
    @staticmethod
    def _in(name: str, case: LoadCase) -> bool:
        return case.parts is None or name in case.parts

    def _place(self, f, part_a: str, part_b: str):
        sysm = self.system
        out = ca.DM.zeros(sysm.nv, 1)
        out = ca.SX(out)
        if part_b in sysm.col:
            c = sysm.col[part_b]
            out[c:c + sysm.dof] = out[c:c + sysm.dof] + f
        if part_a in sysm.col:
            c = sysm.col[part_a]
            out[c:c + sysm.dof] = out[c:c + sysm.dof] - f
        return out

    def _start_direction(self, name: str) -> np.ndarray:
        """The mean normal of the part's contacts towards earlier parts (else up against gravity)."""
        ns = [s.normal for s in self.sites if s.part_b == name]
        ns += [c.normal for c, _ in self.report.kept if c.part_b == name]
        v = np.sum(ns, axis=0) if ns else np.array([0.0, 0.0, 1.0])
        if self.system.planar:
            e3 = self.system.basis[2]
            v = v - (v @ e3) * e3
        nv = np.linalg.norm(v)
        return v / nv if nv > 1e-12 else np.array(self.system.basis[0] if self.system.planar else [0.0, 0.0, 1.0])

    def _lever_arms(self, s: JointSite, ps: dict, e, cons) -> None:
        """V̄'s rotational faces within the lever arms a joint can realise (:func:`rotational_reach`),
        for e and −e's reflection about n̂ alike: the bound is the tighter for the larger |t·e|."""
        r = self.reach.get(s.index)
        if r is None:
            return
        sa, cb = math.sin(self.alpha), math.cos(self.alpha)
        lo_x, hi_x = s.extents[0]
        L = self.system.scale
        q_lo = -ps["theta_lo"][0] * (hi_x / L)  # the face at the high end (θ_lo = −L / hi_x there)
        q_hi = ps["theta_hi"][0] * (-lo_x / L)
        if e is None or s.part_b in self.own_u:
            c, te = 1.0, 0.0
        else:
            c, te = ca.dot(ca.DM(s.normal), e), ca.dot(ca.DM(s.tangents[0]), e)
        for sign in ((1.0, -1.0) if not isinstance(te, float) else (1.0,)):
            sin_ag, cos_ag = sa * c + cb * sign * te, cb * c - sa * sign * te
            for q, half, beyond in ((q_lo, hi_x, r.beyond[1]), (q_hi, -lo_x, r.beyond[0])):
                a, b = rotational_reach(r.height, beyond, half, sin_ag, cos_ag)
                cons(q * a - b, 0.0, ca.inf)

    def _assemblable(self, cones: list[SiteCone], directions: dict[str, np.ndarray], tol: float = 1e-6) -> bool:
        sa = math.sin(self.alpha)
        for c in cones:
            e = directions.get(c.site.part_b)
            if e is None:
                continue
            fx = self.fixed.get(c.site.index)
            faces = fx.normals if fx is not None else c.translational_faces()
            if any(g @ e < sa - tol for g in faces):
                return False
        return all(c.normal @ directions[c.part_b] >= sa - tol for c, _ in self.report.kept if c.part_b in directions)


_FORKED: tuple[KinematicDesign, list[LoadCase]] | None = None  # the design a forked start solves


def _phase1_forked(start: KinematicResult) -> KinematicResult:
    design, cases = _FORKED
    design._heartbeat = None  # the parent's (a GUI's) callback is not for a forked child
    return design._phase1(cases, start)


class _IterationCallback(ca.Callback):
    """IPOPT's iteration callback (casadi ``iteration_callback``). ``heartbeat()`` at the first
    iteration and then every :data:`HEARTBEAT_S`, so that a GUI stays responsive through a long
    in-process solve (the sphere's first L-BFGS start and polish, ~20 s): whatever it raises stops
    IPOPT (a non-zero return: User_Requested_Stop) and is raised again after the solve; it does
    not change the iterates (the same solution to the bit, with and without). ``done(x, g)``
    (phase 1's :data:`PHASE1_STOP`) stops IPOPT at the first iterate where it is true."""

    def __init__(self, nx: int, ng: int, heartbeat, done=None):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.heartbeat, self.done = nx, ng, heartbeat, done
        self.error, self.last = None, -math.inf
        self.construct("heartbeat", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        if self.done is not None and self.done(np.array(arg[0]).ravel(),
                                               np.array(arg[2]).ravel() if self.ng else np.zeros(0)):
            return [1]
        now = time.monotonic()
        if self.heartbeat is not None and self.error is None and now - self.last >= HEARTBEAT_S:
            self.last = now
            try:
                self.heartbeat()
            except BaseException as exc:  # a GUI's cancel (FreeCADAbort is a BaseException)
                self.error = exc
        return [1 if self.error is not None else 0]
