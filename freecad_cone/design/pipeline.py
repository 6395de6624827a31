"""Cone-joint design of an assembly (MOCCA §6): kinematic design ⇄ geometric realisation ⇄ solids.

``design_assembly`` takes the pure model (or OCP shapes) with planar contacts and returns new
solids for the parts it changed, with one cone joint per designable contact:

1. sites (:mod:`.sites`) from the contacts, oriented by the assembly sequence;
2. kinematic design (:mod:`.kinematic`, Eq. 13): the required joint motion cones V̄ and removal
   directions, for gravity, for lateral tilts (``lateral_deg``) or for every stage (``support_free``);
3. geometric realisation (:mod:`.realize`, Eq. 18–19), site by site on the current solids, so that
   a joint keeps its margin from the boundary of the two parts — which includes the joints already
   made (the paper's "a certain distance to one another", Fig. 10d);
4. solids: the union of the two parts split by the exact B-spline joint surface (:mod:`.solids`),
   each split checked (valid, closed, volumes conserved, no overlap, faces meet);
5. verdicts on the realised solids, independent of the kinematic model: contacts detected afresh
   (curved faces densely sampled), the force-based equilibrium test and the disassembly cones;
6. if they fail: the parts' volumes and centroids are updated from the realised solids, the 2D
   joints that missed their V̄ and a wrench are taken as they are (:data:`FIX_MISSED_JOINTS`; 3D:
   V̄'s bounds are relaxed to the realised cones of the joints that missed them), and 2–5 repeat;
   a kinematic design whose constraints cannot be met ends the iterations.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ModelError
from ..model import Assembly
from ..motion import shapes as S
from ..motion.analysis import assemblability, interlocking_held, is_interlocking, support_free_stages
from ..motion.cones import SAMPLES_2D, SAMPLES_3D
from ..motion.equilibrium import StaticSystem
from ..motion.structure import (
    DEFAULT_DENSITY,
    Body,
    Structure,
    complete_sequence,
    from_shapes,
    parse_density,
)
from ..occ import is_occ_error
from .boundary import PlanarRegion, SurfaceSide, cap_loops, section_loops, surface_boundary, surface_triangles
from .joint_cone import planar_exact_cone
from .kinematic import (
    HEARTBEAT_S,
    ROBUST_TILT_DEG,
    FixedJoint,
    KinematicDesign,
    KinematicResult,
    SiteCone,
    SiteReach,
    load_cases,
    push_apart_case,
    tilted_gravities,
)
from .profiles import N_TYPE, PARAM_NAMES, S_TYPE, Z_TYPE
from .realize import (
    GOOD_DISTANCE,
    MARGIN_FRACTION,
    MAX_TILT_DEG,
    RADIUS_SHORT,
    BoundaryDistance,
    LoopDistance,
    MeshDistance,
    OwnWeight,
    PatchSite,
    PlanarSite,
    Realisation,
    extreme_normals,
    realise_patch,
    realise_planar,
    realised_cone_box,
)
from .sites import JointSite, find_sites

MAX_ITERATIONS = 4
RETRY_MARGIN = 0.2  # of the contact's span, when a joint's split fails (default margin 0.08)
DEFAULT_ALPHA_DEG = 5.0
MAX_PATCH_TILT_DEG = 80.0
#: 3D, under gravity: the patch of a part held by one joint alone on a side contact (its normal
#: more than 45° from gravity) may be sheared this far (a French cleat), its tilts searched on a
#: grid of this many values each (the default patch: 45°, 3). On the Horse-sized case the head
#: and the tail hang on side contacts; with 45° their joints ended at the bound and the design not
#: in equilibrium (relative energy 4.3e-6); with 60° and 5 it is in equilibrium after 2
#: iterations (hooks sheared 58° and 60°). 70° or 80° did worse (9e-8, 7.5e-6): a diagonal hook
#: at the bound won the grid
LONE_PATCH_TILT_DEG = 60.0
LONE_TILT_GRID = 5
SIDE_CONTACT_COS = math.cos(math.radians(45.0))  # a side (wall-like) contact: |n̂·ĝ| below this
#: 3D: a joint's margin is measured to the union's triangles (:class:`realize.MeshDistance`) when
#: the boundary samples' nominal chord error (half their step) exceeds this fraction of it (the
#: realiser's margin is at most MARGIN_FRACTION × the contact's span). The nominal one: the
#: measured one (half the largest gap between samples) grows where a face's (u, v) grid leaves
#: part of it unsampled, and switched some of the sphere's later joints too (one fewer built)
EXACT_MARGIN_FRACTION = 0.5
MESH_DEFLECTION = 0.05  # of the 3D boundary's step: the triangles' chord error
#: 2D: a joint searches a finer grid when it misses a wrench (``realise_planar(escalate_from=…)``)
#: only if that wrench is at least this fraction of the largest any joint carries: smaller ones are
#: mostly IPOPT's residue (multipliers ~1e-8 within its bound relaxation; on the Tree-like puzzle
#: 1.5e-6 of the largest), which no joint need carry and none of these can. A joint whose every
#: wrench is below it carries no load and is searched as an n-type only
ESCALATE_WRENCH_FRACTION = 1e-3
#: 2D: in iterations 2+ a site's joint is kept as it was (one candidate, no search) when, on the new
#: shapes, cones and wrenches, it is still feasible and good enough; before, every joint was searched
#: afresh, and each new joint moves the parts' masses and every later joint's boundary. On the
#: Tree-like family (bench ``--tree-family``) 2 more sizes of the 7 that failed after 4 iterations
#: are designed, in 2 (the paper, too, avoids "dramatic changes on the joint geometry")
KEEP_JOINTS = True
#: 2D: in iterations 2+ a joint that missed its V̄ and one of its wrenches (or is infeasible) is
#: taken as it is: the kinematic design gets its realised normals (their generalised normals carry
#: the site's wrench; their α bounds the part's removal direction) instead of a V̄ to design, and the
#: realiser keeps it (``realise_planar(keep_only=True)``). A joint that missed V̄ but carries its
#: wrenches keeps its V̄ free. MOCCA §6.3 instead relaxes V̄ to contain the realised cone V; but V̄'s
#: box (4 faces) ⊇ V carries less than V's own normals do (its dual cone is smaller), and relaxing
#: every joint that missed V̄ left the Tree-like family's relaxed kinematic designs with no
#: equilibrium (relative energy 1.5e-5 to 81, some infeasible): 15 of its 20 sizes were designed,
#: 18 with this rule (docs/design.md, "Realised joints taken as they are"). False: the paper's
#: relaxation (3D always has it: its realiser cannot keep a joint)
FIX_MISSED_JOINTS = True
#: 2D, under gravity, iterations 2+: a joint that alone holds its part (``lone``) is searched for
#: the wrenches its own profile leaves it: the section it moves between the two parts changes the
#: part's weight and centroid (``realise_planar(own_weight=…)``), while the kinematic wrenches are
#: for the masses before it (on the Tree-like puzzle's 32 mm arms an arm lost 15 % of its section,
#: its centroid 1.9 mm out). With it the 22 mm branches are designed; from iteration 1 on, where
#: the masses are the original parts', 14 of the family's 20 sizes were instead of 17
#: (docs/design.md, "The designed solids' masses", session 19)
OWN_WEIGHT = True


@dataclass
class JointDesign:
    site: JointSite
    required: SiteCone
    realisation: Realisation
    half_angle_deg: float  # of the realised joint's translational cone
    axis: np.ndarray
    split_problems: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"parts": [self.site.part_a, self.site.part_b], "type": self.realisation.kind,
                "u": [float(v) for v in self.realisation.u], "params": self.realisation.params,
                "required": self.required.to_dict(),
                "realized": {"half_angle_deg": self.half_angle_deg, "axis": [float(v) for v in self.axis],
                             "min_bend_radius": _bend_radius(self),
                             "distance": self.realisation.distance, "feasible": self.realisation.feasible,
                             "split_problems": list(self.split_problems), "notes": list(self.realisation.notes)},
                "contact": self.site.to_dict()}


def _bend_radius(joint) -> float | None:
    """A 2D joint's smallest radius of curvature (mm; None: a 3D patch or a straight profile)."""
    measure = getattr(joint.realisation.geometry, "min_bend_radius", None)
    radius = measure() if measure is not None else math.inf
    return None if math.isinf(radius) else radius


def unmet_goals(r) -> list[str]:
    """The goals a design's new solids miss: equilibrium, assemblability (when α is set) and each
    goal asked for (lateral, support_free, interlocking)."""
    out = [] if r.equilibrium_after else ["equilibrium"]
    if r.alpha_deg is not None and not r.assemblable_after:
        out.append("assemblable")
    return out + [k for k, v in r.goals_after.items() if k != "unsupported_stages" and not v]


@dataclass
class DesignResult:
    parts: dict[str, object]  # name -> new OCP solid (world coordinates), for the parts changed
    joints: list[JointDesign]
    equilibrium_before: bool
    equilibrium_after: bool
    assemblable_before: bool
    assemblable_after: bool
    energy_before: float
    energy_after: float
    energy_history: list[float]
    kinematic: KinematicResult | None
    disassembly_after: dict[str, dict]
    sequence: list[str]
    planar: bool
    alpha_deg: float | None
    kept: list[dict]
    iterations: int
    time_s: dict[str, float]
    notes: list[str] = field(default_factory=list)
    goals_before: dict = field(default_factory=dict)  # "lateral" / "support_free" verdicts when asked
    goals_after: dict = field(default_factory=dict)
    min_radius: float = 0.0  # the smallest bend radius asked of 2D joints (mm; 0: none)
    moving_after: list[str] = field(default_factory=list)  # not in equilibrium: what the motion moves
    # face pairs nearly in contact but beyond the tolerance (a modelling gap or overlap): no joint there
    skipped: list[dict] = field(default_factory=list)

    def unmet_goals(self) -> list[str]:
        return unmet_goals(self)

    def to_dict(self) -> dict:
        unmet = unmet_goals(self)
        return {
            "goals_met": not unmet, "unmet_goals": unmet,
            "equilibrium_before": self.equilibrium_before, "equilibrium_after": self.equilibrium_after,
            "assemblable_before": self.assemblable_before, "assemblable_after": self.assemblable_after,
            "energy_before": self.energy_before, "energy_after": self.energy_after,
            "energy_history": list(self.energy_history), "iterations": self.iterations,
            "joints": [j.to_dict() for j in self.joints], "parts": sorted(self.parts),
            "disassembly_after": self.disassembly_after, "sequence": self.sequence, "planar": self.planar,
            "alpha_deg": self.alpha_deg, "kept_contacts": self.kept, "skipped_contacts": self.skipped,
            "time_s": self.time_s, "notes": self.notes,
            "goals_before": self.goals_before, "goals_after": self.goals_after, "moving_after": self.moving_after,
            "removal_directions": ({k: [float(x) for x in v] for k, v in self.kinematic.directions.items()}
                                   if self.kinematic else {}),
        }

    def summary(self) -> str:
        # with a key, gravity is tested with the key held too (it goes in last and holds the rest)
        held = " with the key held" if "interlocking" in self.goals_after else ""
        lines = [f"cone-joint design: {len(self.joints)} joint(s), {'planar' if self.planar else '3D'}, "
                 f"{self.iterations} iteration(s)",
                 f"equilibrium{held}: before {self.equilibrium_before}, after {self.equilibrium_after} "
                 f"(relative energy {self.energy_before:.3g} -> {self.energy_after:.3g})",
                 f"assemblable (alpha {self.alpha_deg}): before {self.assemblable_before}, "
                 f"after {self.assemblable_after}"]
        if self.moving_after:
            lines.append("  moves after: " + ", ".join(self.moving_after) + " (the motion of least potential energy)")
        bound = "" if self.alpha_deg is None else f" < alpha {self.alpha_deg:g}"
        stuck = [f"{n} (cone {d['half_angle_deg']:.2f} deg{bound})"
                 for n, d in self.disassembly_after.items() if not d["assemblable"]]
        if stuck:
            lines.append("  not assemblable after: " + ", ".join(stuck))
        for j in self.joints:
            unmet = "" if j.realisation.feasible else " (constraints not met)"
            bend = ""
            radius = _bend_radius(j)
            if self.min_radius > 0 and radius is not None:
                short = f", under the {self.min_radius:g} mm asked" if radius < RADIUS_SHORT * self.min_radius else ""
                bend = f", bend radius {radius:.3g} mm{short}"
            lines.append(f"  {j.site.part_a} - {j.site.part_b}: {j.realisation.kind}-type, "
                         f"cone {j.half_angle_deg:.1f} deg{bend}{unmet}")
            lines += [f"    {n}" for n in j.realisation.notes + j.split_problems]
        for key, val in self.goals_after.items():
            if key != "unsupported_stages":
                mode = " (in the parts' plane)" if self.planar and key == "interlocking" else ""
                lines.append(f"{key.replace('_', '-')}{mode}: before {self.goals_before.get(key)}, after {val}")
        lines += [f"  kept {k['parts'][0]} - {k['parts'][1]}: {k['reason']}" for k in self.kept]
        lines += [f"  skipped {k['parts'][0]}/{k['faces'][0]} - {k['parts'][1]}/{k['faces'][1]}: {k['reason']} "
                  "(no joint there)" for k in self.skipped]
        lines += [f"note: {n}" for n in self.notes]
        unmet = unmet_goals(self)
        lines.append("goals met" if not unmet else "goals NOT met: " + ", ".join(u.replace("_", "-") for u in unmet))
        lines.append("time: " + ", ".join(f"{k} {v:.2f} s" for k, v in self.time_s.items()))
        return "\n".join(lines)


# ---------------------------------------------------------------------------------------------------


def _near_misses(skipped: list[dict], most: int = 3) -> str:
    """'' or "; nearly in contact: a/Face2 - b/Face5 (parallel faces 0.01 overlapping ...)", the
    first ``most`` of them: a modelling gap or overlap is the usual reason parts seem not to touch."""
    if not skipped:
        return ""
    shown = [f"{k['parts'][0]}/{k['faces'][0]} - {k['parts'][1]}/{k['faces'][1]} ({k['reason']})"
             for k in skipped[:most]]
    more = f" and {len(skipped) - most} more" if len(skipped) > most else ""
    return "; nearly in contact: " + ", ".join(shown) + more + " (move the parts to touch within the tolerance)"


def _world_shapes(model: Assembly) -> list[tuple[str, object]]:
    out = []
    for part in model.parts.values():
        if not part.brep:
            raise ModelError(f"part '{part.label or part.name}' has no BREP shape (read the assembly with its BREP)")
        out.append((part.name, S.transformed(S.shape_from_brep(part.brep), part.placement)))
    return out


def _structure_of(shapes: dict[str, object], names: list[str], grounded, density, planar_axis, workers: int = 1,
                  heartbeat=None):
    st = from_shapes([(n, shapes[n]) for n in names], grounded, density, workers=workers, heartbeat=heartbeat,
                     heartbeat_s=HEARTBEAT_S, prism_axis=planar_axis)
    if planar_axis is not None and st.prism_axis is None:
        st = replace(st, prism_axis=planar_axis)
    return st


def _interlocking_sequence(structure: Structure, order: list[str], key: str) -> list[str]:
    """Breadth-first from the first part over the contacts (networkx), the key last: every part
    then goes in against parts already placed. On the 6-part sphere the plain name order put the
    piece opposite the base second, touching nothing, and the design was not assemblable; this
    order gives an interlocking, assemblable result."""
    import networkx as nx

    g = nx.Graph()
    g.add_nodes_from(order)
    g.add_edges_from((c.part_a, c.part_b) for c in structure.contacts if key not in (c.part_a, c.part_b))
    rank = {n: k for k, n in enumerate(order)}
    seq: list[str] = []
    for start in order:
        if start in seq:
            continue
        seq.append(start)
        for _, child in nx.bfs_edges(g, start, sort_neighbors=lambda ns: sorted(ns, key=rank.__getitem__)):
            seq.append(child)
    fixed = set(structure.grounded)  # in place first, however the contacts reach them
    return [n for n in seq if n in fixed] + [n for n in seq if n not in fixed] + [key]


def _held(structure: Structure, key: str | None) -> list[str]:
    """The parts held for the statics: none beyond the grounded ones, or for an interlocking
    design those of the interlocking test."""
    return [] if key is None else interlocking_held(structure, key)


def _verdicts(structure: Structure, planar: bool, gravity, seq, alpha, lateral_deg=None, support_free=False,
              key=None):
    """Force-based equilibrium under gravity (with the key and base held when ``key``),
    disassembly cones, the optional goals (every tilt of gravity by ``lateral_deg``: the
    kinematic design's load cases; every stage; single-key interlocking) and, when not in
    equilibrium, the parts the least-energy motion moves."""
    system = StaticSystem(structure.with_fixed(_held(structure, key)), planar=planar)
    w = system.gravity_vector(gravity)
    force = system.force(w)
    moving = [] if force.equilibrium else list(system.motion(w).moving)
    cones = assemblability(structure, seq, alpha)
    dis = {n: {"half_angle_deg": float(c.half_angle_deg), "assemblable": bool(ok),
               "axis": None if c.axis is None else [float(x) for x in c.axis]}
           for n, (c, ok) in cones.items() if not structure.body(n).grounded}
    goals = {}
    if lateral_deg:
        goals["lateral"] = all(system.force(system.gravity_vector(d)).equilibrium
                               for d in tilted_gravities(system, gravity, lateral_deg))
    if support_free:
        failing = support_free_stages(structure, seq, gravity, planar, None)
        goals["support_free"] = not failing
        goals["unsupported_stages"] = failing
    if key is not None:
        goals["interlocking"] = is_interlocking(structure, key, planar=planar)
    return force, all(d["assemblable"] for d in dis.values()), dis, goals, moving


def _with_mass(structure: Structure, shapes: dict[str, object]) -> Structure:
    bodies = []
    for b in structure.bodies:
        vol, c = S.volume_centroid(shapes[b.name])
        bodies.append(Body(b.name, vol, c, b.density, b.grounded))
    return replace(structure, bodies=bodies)


def _depths(site: JointSite, shape_a, shape_b) -> tuple[float, float]:
    """How far A reaches below the contact and B above it (bounding boxes: an upper bound for the
    joint's height; the distance-to-boundary constraint keeps the joint inside the material)."""
    from .solids import bbox_corners

    da = float(np.max(-(bbox_corners(shape_a) - site.centre) @ site.normal))
    db = float(np.max((bbox_corners(shape_b) - site.centre) @ site.normal))
    return max(0.0, da), max(0.0, db)


def _reach(site: JointSite, shape_a, shape_b) -> SiteReach:
    """What a 2D joint at the site can reach, for the kinematic design's lever arms: the
    realiser's height bound, and how far the parts' bounding boxes go on past the contact's ends
    (at most as far as a bump of that height tilted by MAX_TILT_DEG leans)."""
    from .solids import bbox_corners

    height = max(0.0, min(_depths(site, shape_a, shape_b)) - MARGIN_FRACTION * site.span)
    along = (np.vstack([bbox_corners(shape_a), bbox_corners(shape_b)]) - site.centre) @ site.tangents[0]
    lo_x, hi_x = site.extents[0]
    lean = height * math.tan(math.radians(MAX_TILT_DEG))
    return SiteReach(height, (min(lean, max(0.0, lo_x - float(along.min()))),
                              min(lean, max(0.0, float(along.max()) - hi_x))))


def _planar_site(site: JointSite, union, axis, spacing, shape_a, shape_b) -> PlanarSite:
    loops = cap_loops(union, site.centre, axis, spacing) or section_loops(union, site.centre, axis, spacing)
    if not loops:
        raise ModelError(f"the plane of the joint {site.part_a}-{site.part_b} does not cut the parts")
    region = PlanarRegion(loops, site.tangents[0], site.normal)
    da, db = _depths(site, shape_a, shape_b)
    return PlanarSite(site.corners[0], site.corners[1], site.normal, site.tangents[0], np.asarray(axis, float),
                      LoopDistance(loops, region), da, db)


def _patch_site(site: JointSite, union, spacing, shape_a, shape_b) -> PatchSite:
    da, db = _depths(site, shape_a, shape_b)
    pts, fpts, fnrm = surface_boundary(union, spacing, with_normals=True)
    # signed: a joint must not leave the union through the far side of a thin part (the sphere's
    # pieces are wedges: unsigned, a bump through a wedge's tip looked far from the boundary)
    side = SurfaceSide(fpts, fnrm) if len(fpts) else None
    if 0.5 * spacing > EXACT_MARGIN_FRACTION * MARGIN_FRACTION * site.span:
        # the samples' chord error (half their step) is most of the joint's margin (a small
        # contact): to the union's triangles instead (chord error MESH_DEFLECTION × the step)
        dist = MeshDistance(surface_triangles(union, spacing, MESH_DEFLECTION * spacing), side)
    else:
        dist = BoundaryDistance(pts, side)
    return PatchSite(np.asarray(site.contact.points, float), site.normal, dist, da, db)


def _kinds(joint_type: str):
    if joint_type == "auto":  # the s-type only where the n- and z-types (hooked too) miss a load
        return (N_TYPE, Z_TYPE, S_TYPE)
    if joint_type in (N_TYPE, Z_TYPE):
        return (joint_type,)
    raise ModelError(f"unknown joint type '{joint_type}' (use n, z or auto)")


def design_assembly(model: Assembly | None = None, *, shapes: Sequence[tuple[str, object]] | None = None,
                    grounded: Sequence[str] = (), alpha_deg: float | None = DEFAULT_ALPHA_DEG,
                    joint_type: str = "auto", sequence: Sequence[str] | None = None,
                    lateral_deg: float | None = None, support_free: bool = False, gravity=(0.0, 0.0, -1.0),
                    density: float | None = None, max_iterations: int = MAX_ITERATIONS,
                    robust_tilt_deg: float = ROBUST_TILT_DEG, samples_2d: int = SAMPLES_2D,
                    samples_3d: int = SAMPLES_3D, workers: int | None = None,
                    min_radius: float = 0.0, key: str | None = None, mortise_tenon: bool = False,
                    progress: Callable[[str], None] | None = None) -> DesignResult:
    """Design cone joints for the assembly (module docstring). Either ``model`` (parts need BREP)
    or ``shapes`` [(name, OCP solid in world coordinates)] with ``grounded`` names.

    ``min_radius`` (mm, 2D joints): the smallest radius of curvature allowed — the end mill's, and
    an upper bound for a fit clearance applied later (``export-step --clearance``).

    ``key``: design for single-key interlocking (MOCCA §7, Fig. 16c) instead of gravity. The key
    goes in last; the kinematic design's load is the push-apart load at every contact with the
    key and the base (the grounded parts, else the sequence's first part) held, and the verdict
    on the solids is :func:`~freecad_cone.motion.analysis.is_interlocking`.

    ``mortise_tenon``: replace every realised joint by its tilted mortise-and-tenon variant
    (MOCCA Fig. 16d; in 3D a block over the patch's rectangle): walls along the joint's u, so
    each part comes out along one direction (assemblability is then judged without α) and the
    motion cones only shrink, so equilibrium and interlocking are kept — checked again on the
    new solids.

    ``progress(message)`` is called at every step (each kinematic start, each joint built, each
    check of the solids): for a progress bar, and to cancel. Whatever it raises ends the design
    there (the worker processes are stopped) and reaches the caller. If it has a ``heartbeat()``
    method, that is called about every :data:`HEARTBEAT_S` while this process waits for its
    workers (the joints being built, the relaxed iterations' kinematic starts, the contacts of
    the parts and of the new solids) and from IPOPT's iterations in the kinematic starts it
    solves itself, so that a GUI can repaint and take a cancel between steps seconds apart; it
    may raise to cancel too."""
    t_start = time.perf_counter()
    step = progress or _no_progress
    beat = getattr(progress, "heartbeat", None)
    workers = min(4, os.cpu_count() or 1) if workers is None else workers
    times = {"kinematic": 0.0, "realization": 0.0, "solids": 0.0, "verification": 0.0}
    kinds = _kinds(joint_type)
    # 3D "auto" is the paper's n-type patch: trying the z-type patch wherever the n-type misses V̄
    # tripled the sphere's realisation time and cost it its interlocking (its z joints came out
    # blunter); the z-type patch is built when asked for (joint_type="z")
    kinds_3d = (N_TYPE,) if joint_type == "auto" else kinds
    mates = model.mates_note() if model is not None else None
    notes: list[str] = [mates] if mates else []
    if model is not None:
        named = _world_shapes(model)
        grounded = list(model.grounded)
        dens = {p.name: density if density is not None else
                (parse_density(p.material.get("Density")) or DEFAULT_DENSITY) for p in model.parts.values()}
    elif shapes is not None:
        named = [(n, getattr(s, "wrapped", s)) for n, s in shapes]
        dens = density if density is not None else DEFAULT_DENSITY
    else:
        raise TypeError("design_assembly needs a model or shapes")
    if key is None and not grounded:
        raise ModelError("no part is grounded: under gravity nothing can stand. Ground the part the "
                         "assembly stands on (Assembly workbench: Toggle grounded), or design for "
                         "single-key interlocking (key)")
    names = [n for n, _ in named]
    listed = list(sequence or ())
    seq = complete_sequence(names, grounded, listed)  # checked before the parts' contacts are found
    if key is not None:
        if key not in names:
            raise ModelError(f"key '{key}' is not a part of the assembly")
        if key in set(grounded):
            raise ModelError(f"key '{key}' is grounded: the key must be a part that goes in last")
        if key in listed and listed[-1] != key:
            raise ModelError(f"the key '{key}' must come last in the sequence")
        seq = [n for n in seq if n != key] + [key]  # parts the sequence leaves out go before the key
    # OCC's adaptive volumes and centroids throughout (FreeCAD's Shape.Volume uses the default rule,
    # off on B-spline faces: motion.shapes.GPROP_EPS)
    g = np.asarray(gravity, float) / np.linalg.norm(gravity)
    structure = from_shapes(named, grounded, dens, workers=workers, heartbeat=beat, heartbeat_s=HEARTBEAT_S,
                            gravity=g)
    original = dict(named)
    if key is not None and not sequence:
        seq = _interlocking_sequence(structure, [n for n in seq if n != key], key)
    structure = structure.reordered(seq)
    seq = structure.names
    axis = structure.prism_axis  # from the contacts or for a stack the shapes: prisms of one thickness
    planar = axis is not None and abs(g @ axis) < 1e-9
    skipped = [k.to_dict() for k in structure.skipped]
    if not structure.contacts:
        raise ModelError("the parts do not touch: no contact to turn into a joint" + _near_misses(skipped))

    held = _held(structure, key)
    step("the parts as they are: contacts, equilibrium and assemblability")
    t0 = time.perf_counter()
    force0, assm0, _, goals0, _ = _verdicts(structure, planar, g, seq, alpha_deg, lateral_deg, support_free, key)
    times["verification"] += time.perf_counter() - t0
    report = find_sites(structure, seq, planar)
    if not report.sites:
        raise ModelError("no contact is large enough for a joint: "
                         + "; ".join(f"{c.part_a}-{c.part_b}: {r}" for c, r in report.kept))
    kept = [{"parts": [c.part_a, c.part_b], "reason": r} for c, r in report.kept]
    free = [n for n in seq if not structure.body(n).grounded]
    stages = None
    if support_free:
        gset = set(structure.grounded)
        stages = [gset | set(free[:k]) for k in range(1, len(free) + 1)]

    # a part held by one joint alone (towards earlier parts): the realiser lets it come out along
    # that joint's own u (make_job)
    towards_earlier: dict[str, int] = {}
    for part_b in [st.part_b for st in report.sites] + [c.part_b for c, _ in report.kept]:
        towards_earlier[part_b] = towards_earlier.get(part_b, 0) + 1
    lone = {n for n, k in towards_earlier.items() if k == 1}
    reach = ({st.index: _reach(st, original[st.part_a], original[st.part_b]) for st in report.sites}
             if planar else None)
    lower: dict[int, SiteCone] = {}
    fixed: dict[int, FixedJoint] = {}
    rectangles: dict[int, tuple] = {}  # 3D: each site's inscribed rectangle, from its first realisation
    kin_struct = structure
    history, best, last = [], None, None
    if min_radius > 0 and not planar:
        notes.append(f"the {min_radius:g} mm bend radius bounds 2D joints only: the 3D patches' curvature is "
                     "not bounded")
    spacing = 0.01 * structure.length_scale
    for it in range(1, max_iterations + 1):
        t0 = time.perf_counter()
        statics = kin_struct.with_fixed(held)
        system = StaticSystem(statics, planar=planar)
        kept_sys = StaticSystem(replace(statics, contacts=[c for c, _ in report.kept]), planar=planar)
        movable = [n for n in seq if not kin_struct.body(n).grounded] if key is not None else None
        if movable is not None and not kin_struct.grounded:
            movable = movable[1:]  # the base goes in first, against nothing
        kd = KinematicDesign(system, kept_sys, report, seq, alpha_deg, lower=lower, fixed=fixed, movable=movable,
                             hessian="exact" if key is None else "limited-memory", reach=reach, own_u=lone)
        if key is not None:
            cases = robust = [push_apart_case(system)]
        else:
            cases = load_cases(system, g, lateral_deg, stages)
            robust = (load_cases(system, g, (lateral_deg or 0.0) + robust_tilt_deg, stages)
                      if robust_tilt_deg else None)
        step(f"iteration {it}: kinematic design")
        # the starts ahead in parallel only in the relaxed iterations, where they mostly all run: in
        # the first a start mostly wins, and in a forked process IPOPT's BLAS has one thread (the
        # sphere's winning L-BFGS start: 18.2 s in this process, 36.3 s in a child)
        kin = kd.solve(cases, robust, initial=last.kinematic if last else None, workers=workers if last else 1,
                       heartbeat=beat,
                       progress=lambda k, it=it: step(f"iteration {it}: kinematic design, start {k} done"))
        times["kinematic"] += time.perf_counter() - t0
        if not kin.feasible and last is not None:
            # its cones would be an infeasible point's, and its energy no equilibrium's measure
            notes.append(f"iteration {it}: the kinematic design's bounds and constraints cannot all be met "
                         f"(IPOPT: {kin.status}); stopped at the designs so far")
            break
        history.append(kin.energy)
        if not kin.equilibrium:
            notes.append(f"iteration {it}: the kinematic design found no equilibrium (relative energy "
                         f"{kin.energy:.3g}{'' if kin.feasible else ', its constraints not all met'}); "
                         "realising the best cones found")

        current = dict(original)
        joints = []

        shared_u: dict[tuple[str, str], np.ndarray] = {}
        least = ESCALATE_WRENCH_FRACTION * max((float(np.linalg.norm(w)) for ws in kin.wrenches.values() for w in ws),
                                               default=0.0)

        def make_job(cone, system=system, kin=kin, current=current, shared_u=shared_u, least=least, previous=last):
            """The site's job without its OCC part (the union and its boundary samples: the worker's)."""
            site = cone.site
            a, b = site.part_a, site.part_b
            opts = ({"kinds": kinds, "n_samples": samples_2d, "min_radius": min_radius, "escalate_from": least}
                    if planar else {"n_samples": samples_3d, "kinds": kinds_3d})
            if planar and joint_type == "auto" and all(np.linalg.norm(w) < least
                                                         for w in kin.wrenches.get(site.index) or []):
                # a joint that carries no load: its V̄ only breaks ties, and the z-type (searched when
                # the n-type misses V̄) cost the 14-brick towers 10–14 % of their time for no verdict
                opts["kinds"] = (N_TYPE,)
            # a part held by this joint alone may come out along the joint's own u, whatever
            # the kinematic design's direction (its box model cannot tell which way a hook opens)
            direction = None if b in lone else kin.directions.get(b)
            # the site's joint of the previous iteration, as built into the solids (those masses are the kinematic's)
            prev = None if previous is None else next(
                (j for j in previous.joints if j.site.index == site.index and not j.split_problems), None)
            if planar and b in lone:
                opts["lone"] = True
                if OWN_WEIGHT and previous is not None and key is None and b in system.col:
                    own = _own_weight(site, kin, system, _thickness(original[b], axis), prev)
                    if own is not None:
                        opts["own_weight"] = own
            if not planar and direction is None and key is None and abs(site.normal @ g) < SIDE_CONTACT_COS:
                # a part hung on a wall by this joint alone: a hook sheared further, searched finer
                opts["max_tilt_deg"], opts["tilt_grid"] = LONE_PATCH_TILT_DEG, LONE_TILT_GRID
            if not planar and direction is not None:
                # a removal direction far from the normal needs a hook sheared at least that far
                oblique = float(np.degrees(np.arccos(np.clip(direction @ site.normal, -1.0, 1.0))))
                opts["max_tilt_deg"] = min(MAX_PATCH_TILT_DEG, max(45.0, oblique + 15.0))
            if planar and previous is not None and (KEEP_JOINTS or site.index in fixed):
                if prev is not None:
                    rz0 = prev.realisation
                    opts["keep"] = (rz0.kind, [math.radians(rz0.params["tilt_deg"])]
                                    + [rz0.params[k] for k in PARAM_NAMES[rz0.kind]]
                                    + [math.atan(rz0.params[k]) for k in ("end_slope1", "end_slope2")
                                       if "end_slope1" in rz0.params])
                    opts["keep_only"] = site.index in fixed
            if (a, b) in shared_u:  # Fig. 8: every joint between the same two parts has one u
                opts["fixed_u"] = shared_u[(a, b)]
            if site.index in rectangles:
                opts["rectangle"] = rectangles[site.index]
            job = (planar, cone, None, _frame(system), direction, alpha_deg, kin.wrenches.get(site.index), opts, None)
            return job, current[a], current[b]

        total = len(kin.cones)

        def finish(cone, bj, current=current, shared_u=shared_u, joints=joints, it=it, total=total):
            a, b = cone.site.part_a, cone.site.part_b
            if not bj.problems:
                current[a], current[b] = bj.part_a, bj.part_b
                shared_u.setdefault((a, b), np.asarray(bj.realisation.u, float))
            if bj.realisation.rectangle is not None:
                rectangles.setdefault(cone.site.index, bj.realisation.rectangle)
            joints.append(JointDesign(cone.site, cone, bj.realisation, bj.half_angle_deg, bj.axis, bj.problems))
            step(f"iteration {it}: joint {a}-{b} built ({len(joints)} of {total})")

        # batches of sites that share no part, in turn; a site is built from the solids the sites
        # before it (in this order) that share a part with it leave, so it waits only for those
        t0 = time.perf_counter()
        order = [c for batch in _independent_batches(kin.cones) for c in batch]
        site_args = (axis, spacing) if planar else (2 * spacing,)
        prep, built = _build_in_order(order, make_job, finish, planar, samples_3d, site_args, workers, beat)
        # the wall time after the sites' preparation, shared out by the stages' shares of the builds' time
        wall = time.perf_counter() - t0 - prep
        share = sum(bj.solids_s for bj in built) / max(sum(bj.total_s for bj in built), 1e-12)
        times["realization"] += prep + wall * (1 - share)
        times["solids"] += wall * share
        joints.sort(key=lambda j: j.site.index)

        step(f"iteration {it}: checking the new solids")
        t0 = time.perf_counter()
        changed = {n: s for n, s in current.items() if s is not original[n]}
        after = _structure_of(current, seq, structure.grounded, dens, axis if planar else None, workers, beat)
        force1, assm1, dis1, goals1, moving1 = _verdicts(after, planar, g, seq, alpha_deg, lateral_deg, support_free,
                                                         key)
        times["verification"] += time.perf_counter() - t0
        result = DesignResult(changed, joints, force0.equilibrium, force1.equilibrium, assm0, assm1,
                              force0.relative_energy, force1.relative_energy, history, kin, dis1, seq, planar,
                              alpha_deg, kept, it, times, notes, goals0, goals1, min_radius=min_radius,
                              moving_after=moving1, skipped=skipped)
        last = result
        if best is None or _design_rank(result) < _design_rank(best):
            best = result
        if not unmet_goals(result):
            break
        # iterate: masses from the realised solids; the joints that missed their V̄ and a wrench
        # taken as they are (2D), else V̄ ⊇ each realised cone that missed its V̄ (MOCCA §6.3)
        kin_struct = _with_mass(structure, current)
        for j in joints:
            rz, i = j.realisation, j.site.index
            if planar and FIX_MISSED_JOINTS:
                if j.split_problems:  # not in the solids: the site is the flat contact again
                    fixed.pop(i, None)
                elif i in fixed or not rz.feasible or (rz.distance > 1e-6 and rz.wrench_miss > GOOD_DISTANCE):
                    # the α bound as the realiser checks it: at the samples and the slope's extremes
                    normals = np.vstack([rz.normals, extreme_normals(rz.geometry)])
                    fixed[i] = FixedJoint.of(realised_cone_box(rz.rows, rz.normals, j.required, system), rz.rows,
                                             normals)
            elif rz.distance > 1e-6 or not rz.feasible:
                lower[i] = realised_cone_box(rz.rows, rz.normals, j.required, system)
        notes.append(f"iteration {it}: after realisation equilibrium {force1.equilibrium}, assemblable {assm1}")
    if best is not last:  # notes and history are the one list every iteration's result holds
        notes.append(f"kept iteration {best.iterations}'s design, the best of {last.iterations} "
                     f"(relative energy {best.energy_after:.3g}; the last had {last.energy_after:.3g})")
        best.iterations = last.iterations
    if mortise_tenon:
        step("the mortise-and-tenon variant")
        t0 = time.perf_counter()
        best = _mortise_tenon_variant(best, original, seq, structure, dens, axis, g, lateral_deg, support_free, key,
                                      workers, beat)
        times["solids"] += time.perf_counter() - t0
    best.time_s = {**times, "total": time.perf_counter() - t_start}
    return best


def _no_progress(message: str) -> None:
    pass


def _design_rank(r: DesignResult):
    """Which iteration's design to keep: goals met first, then equilibrium, assemblability and
    the lowest equilibrium energy on the solids (a later iteration is not always better: V̄
    relaxed to the cones realised can leave the kinematic design no equilibrium)."""
    assm = r.alpha_deg is None or r.assemblable_after
    return (bool(unmet_goals(r)), not r.equilibrium_after, not assm, r.energy_after)


def _mortise_tenon_variant(best: DesignResult, original, seq, structure, dens, axis, g, lateral_deg, support_free,
                           key, workers: int = 1, heartbeat=None) -> DesignResult:
    """The design's joints rebuilt as tilted mortise-and-tenon joints on the original parts (in
    the same order, so that each keeps its distance from those made before); a joint whose
    variant cannot be split stays the curved cone joint, and is reported."""
    from .solids import check_split, fuse, mortise_tenon_tool, patch_tenon, split_union

    planar = best.planar
    current = dict(original)
    joints, notes = [], []
    for j in best.joints:
        a, b = j.site.part_a, j.site.part_b
        if j.split_problems:  # the contact stayed planar
            joints.append(j)
            continue
        union = fuse(current[a], current[b])
        try:
            res = (split_union(current[a], current[b], mortise_tenon_tool(j.realisation.geometry, union)) if planar
                   else patch_tenon(j.realisation.geometry, current[a], current[b], union))
            axis_mt = j.realisation.geometry.frame.ez if planar else None
            problems = list(check_split(res, current[a], current[b], prism_axis=axis_mt).problems)
        except (RuntimeError, ValueError) as exc:
            problems = [f"split failed: {exc}"]
        if problems:
            notes.append(f"{a}-{b}: mortise-and-tenon not buildable ({'; '.join(problems)}); kept the cone joint")
            new_a, new_b, again = _split(j.realisation, current[a], current[b], union, planar, j.site)
            if not again:
                current[a], current[b] = new_a, new_b
            joints.append(replace(j, split_problems=again))
            continue
        current[a], current[b] = res.part_a, res.part_b
        rz = replace(j.realisation, kind=f"mortise-tenon-{j.realisation.kind}")
        joints.append(replace(j, realisation=rz, half_angle_deg=0.0, axis=np.asarray(j.realisation.u, float)))
    changed = {n: s for n, s in current.items() if s is not original[n]}
    after = _structure_of(current, seq, structure.grounded, dens, axis if planar else None, workers, heartbeat)
    force, assm, dis, goals, moving = _verdicts(after, planar, g, seq, None, lateral_deg, support_free, key)
    return replace(best, parts=changed, joints=joints, equilibrium_after=force.equilibrium, moving_after=moving,
                   energy_after=force.relative_energy, assemblable_after=assm, disassembly_after=dis,
                   goals_after=goals, alpha_deg=None,
                   notes=best.notes + notes + ["mortise-and-tenon variant: each joint admits one removal "
                                               "direction (its u), so assemblability is judged without alpha"])


def _independent_batches(cones: list[SiteCone]) -> list[list[SiteCone]]:
    """Sites grouped so that no two in a group share a part (a greedy colouring of the line
    graph of the parts-graph, networkx); groups in site order."""
    import networkx as nx

    g = nx.Graph()
    g.add_nodes_from(range(len(cones)))
    for i, ci in enumerate(cones):
        for j in range(i):
            if {ci.site.part_a, ci.site.part_b} & {cones[j].site.part_a, cones[j].site.part_b}:
                g.add_edge(i, j)
    colour = nx.greedy_color(g, strategy="smallest_last") if len(g) else {}
    groups: dict[int, list[int]] = {}
    for i in range(len(cones)):
        groups.setdefault(colour[i], []).append(i)
    return [[cones[i] for i in sorted(v)] for _, v in sorted(groups.items(), key=lambda kv: min(kv[1]))]


def _thickness(shape, axis) -> float:
    lo, hi = S.bounding_box(shape)
    return abs(float((hi - lo) @ np.asarray(axis, float)))


def _own_weight(site: JointSite, kin: KinematicResult, system: StaticSystem, thickness: float,
                previous: JointDesign | None) -> OwnWeight | None:
    """Part B's weight per mm² of its section in each of the site's load cases (the case's own
    units: its load vector over B's volume), and the section the kinematic masses already give B
    here (``previous``: the last iteration's joint, built into the solids those masses are of)."""
    loads = kin.wrench_loads.get(site.index)
    if not loads or len(loads) != len(kin.wrenches.get(site.index) or []):
        return None
    c = system.col[site.part_b]
    volume = system.structure.body(site.part_b).volume
    per_area = np.array([np.asarray(w, float)[c:c + 2] for w in loads]) * (thickness / volume)
    moved = None if previous is None else previous.realisation.section_moved
    if moved is None:
        return OwnWeight(per_area)
    return OwnWeight(per_area, float(moved[0]), np.asarray(moved[1], float))


def _frame(system: StaticSystem):
    """What the realiser needs of the static system (picklable, unlike its osqp solvers)."""
    from types import SimpleNamespace

    return SimpleNamespace(planar=system.planar, basis=system.basis, ref=system.ref, scale=system.scale)


def _realise_one(job):
    planar, cone, ps, frame, direction, alpha, wrenches, opts, _ = job
    fn = realise_planar if planar else realise_patch
    if "fixed_u" in opts:
        try:
            return fn(cone, ps, frame, direction, alpha, wrenches=wrenches, **opts)
        except ValueError as exc:  # the pair's u does not suit this contact: its own u, reported
            free = {k: v for k, v in opts.items() if k != "fixed_u"}
            rz = fn(cone, ps, frame, direction, alpha, wrenches=wrenches, **free)
            rz.notes.append(f"own principal direction: the pair's shared u does not fit ({exc})")
            return rz
    return fn(cone, ps, frame, direction, alpha, wrenches=wrenches, **opts)


@dataclass
class _BuiltJoint:
    """One site's joint: realised, split into the two new solids (or not: ``problems``), its cone."""

    realisation: Realisation
    part_a: object
    part_b: object
    problems: list[str]
    half_angle_deg: float
    axis: np.ndarray
    solids_s: float  # of its time, spent on the solids (splits and their checks)
    total_s: float


def _build_joint(job, shape_a, shape_b, planar: bool, samples_3d: int, site_args) -> _BuiltJoint:
    """Prepare the site (the union of its two parts and its boundary samples: ``site_args``),
    realise it, split the union by the joint and check the pieces; when that fails (e.g. a joint
    through a thin wall another joint left) realise it once more keeping further in, and as the
    last resort build it locally over the contact. A joint of a pair with several contacts is
    built locally first."""

    start = time.perf_counter()
    site = job[1].site
    union = _union_of(site, shape_a, shape_b)
    ps = (_planar_site if planar else _patch_site)(site, union, *site_args, shape_a, shape_b)
    job = job[:2] + (ps,) + job[3:8] + (union,)
    rz = _realise_one(job)
    rz.site_index = site.index
    t0 = time.perf_counter()
    # (in 3D only a realisation that meets its constraints: see _split_locally's last resort below)
    local_first = site.pair_contacts > 1 and (planar or rz.feasible)
    if local_first:
        # Fig. 8: the surface extended beyond this contact runs into the pair's other contacts,
        # where it cannot separate the two parts (on the shouldered scarecrow's arms the failed
        # splits, their retries and checks cost ~6 s before each joint was built locally anyway)
        new_a, new_b, problems = _split_locally(rz, shape_a, shape_b, union, planar,
                                                f"the two parts touch at {site.pair_contacts} contacts")
    if not local_first or problems:
        first = problems if local_first else []
        new_a, new_b, problems = _split(rz, shape_a, shape_b, union, planar, site)
        if problems and all(p.startswith("volume not conserved") for p in problems):
            new_a, new_b, problems = _split_unmerged(rz, shape_a, shape_b, union, planar, site, problems)
        problems = problems + first if problems else []
    solids_s = time.perf_counter() - t0
    if problems:
        # a fresh search: the previous iteration's joint may be what did not split
        again = ({k: v for k, v in job[7].items() if k not in ("keep", "keep_only")}
                 | {"margin": RETRY_MARGIN * site.span})
        if rz.rectangle is not None:
            again["rectangle"] = rz.rectangle
        retry = _realise_one(job[:7] + (again,) + job[8:])
        retry.site_index = site.index
        t0 = time.perf_counter()
        r_a, r_b, r_problems = _split(retry, shape_a, shape_b, union, planar, site)
        if not r_problems:
            rz, new_a, new_b = retry, r_a, r_b
            rz.notes.append(f"first realisation not buildable ({'; '.join(problems)}); "
                            f"realised again with margin {RETRY_MARGIN:g} x span")
            problems = []
        elif (planar or rz.feasible) and not local_first:
            new_a, new_b, local = _split_locally(rz, shape_a, shape_b, union, planar,
                                                 f"the split by the extended surface failed: {'; '.join(problems)}")
            problems = problems + local if local else []
        solids_s += time.perf_counter() - t0
    if planar:
        half, ax = planar_exact_cone(rz.geometry)
    else:  # sampled (Theorem 3.2: an upper bound of the exact half-angle), tilted patches too
        from .joint_cone import patch_joint_cone

        tc = patch_joint_cone(rz.geometry, n_samples=max(samples_3d, 400)).translational
        half, ax = tc.half_angle_deg, (tc.axis if tc.axis is not None else rz.geometry.u)
    return _BuiltJoint(rz, new_a, new_b, problems, float(half), np.asarray(ax, float), solids_s,
                       time.perf_counter() - start)


def _union_of(site: JointSite, shape_a, shape_b):
    """The union a joint is built in; a clear error naming the two parts when OCC cannot build it,
    most often because they overlap (interference: a union smaller than the two volumes)."""
    from .solids import common_volume, fuse, volume

    try:
        return fuse(shape_a, shape_b)
    except RuntimeError as exc:
        a, b = site.part_a, site.part_b
        try:
            common = common_volume(shape_a, shape_b)
        except Exception:  # only for the message
            common = 0.0
        if common > 1e-9 * min(volume(shape_a), volume(shape_b)):
            raise ModelError(f"parts {a} and {b} overlap by {common:.3g} mm³ besides their contact: cone joints "
                             "need parts that touch without interpenetrating") from exc
        raise ModelError(f"the joint between {a} and {b} cannot be built: {exc}") from exc


def _build_remote(args):
    """:func:`_build_joint` in a worker process; the shapes travel as binary B-reps."""
    from .. import occ

    occ.PARALLEL = False
    job, data, rest = args
    shape_a, shape_b = occ.load_shapes(data)
    bj = _build_joint(job, shape_a, shape_b, *rest)
    # both pieces in one B-rep, so the face they share stays shared (the contact detection uses it)
    bj.part_a, bj.part_b = (occ.dump_shapes([bj.part_a, bj.part_b]) if not bj.problems else None), None
    return bj


def _build_in_order(order, make_job, finish, planar: bool, samples_3d: int, site_args, workers: int,
                    heartbeat=None):
    """Build the joints of ``order`` with the results of exactly the sites before each that share a
    part with it, as a serial run in that order would, but each as soon as those are done, in
    ``workers`` processes. ``make_job(cone)`` → (job, shape A, shape B) from the current solids;
    ``finish(cone, built)`` takes a result; ``heartbeat()`` is called every :data:`HEARTBEAT_S`
    in which no joint finished. Returns (time spent in make_job, the results)."""
    parts = [{c.site.part_a, c.site.part_b} for c in order]
    deps = [{i for i in range(k) if parts[i] & parts[k]} for k in range(len(order))]
    prep, built = 0.0, []

    def prepared(k):
        nonlocal prep
        t = time.perf_counter()
        out = make_job(order[k])
        prep += time.perf_counter() - t
        return out

    # one joint is built here, unless there is a heartbeat and workers are allowed: then in a
    # worker too (its fork and shapes cost ~0.1 s), so that a GUI repaints and takes Esc meanwhile
    if workers <= 1 or (len(order) <= 1 and heartbeat is None):
        for k, cone in enumerate(order):
            job, a, b = prepared(k)
            built.append(_build_joint(job, a, b, planar, samples_3d, site_args))
            finish(cone, built[-1])
        return prep, built
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from ..occ import dump_shapes, load_shapes

    done, running, inputs = set(), {}, {}
    n = min(workers, len(order))
    pool = ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("fork"))
    try:
        while len(done) < len(order):
            for k in range(len(order)):
                if len(running) >= n:
                    break
                if k not in done and k not in running.values() and deps[k] <= done:
                    job, a, b = prepared(k)
                    inputs[k] = (a, b)
                    payload = (job, dump_shapes([a, b]), (planar, samples_3d, site_args))
                    running[pool.submit(_build_remote, payload)] = k
            finished, _ = wait(running, timeout=HEARTBEAT_S if heartbeat else None, return_when=FIRST_COMPLETED)
            if not finished:
                heartbeat()
            for fut in sorted(finished, key=running.get):
                k = running.pop(fut)
                bj = fut.result()
                a, b = inputs.pop(k)
                bj.part_a, bj.part_b = load_shapes(bj.part_a) if bj.part_a is not None else (a, b)
                built.append(bj)
                finish(order[k], bj)
                done.add(k)
    except BaseException:  # cancelled (progress raised) or failed: the running joints are not waited for
        _stop_workers(pool)
        raise
    pool.shutdown()
    return prep, built


def _stop_workers(pool) -> None:
    if hasattr(pool, "terminate_workers"):  # Python >= 3.14
        pool.terminate_workers()
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown() forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()


def _split(rz: Realisation, shape_a, shape_b, union, planar: bool, site: JointSite):
    from .solids import check_split, patch_joint_shell, planar_joint_tool, split_prism_union, split_union

    try:
        if planar:  # the section split; the 3D one when the union has no single cap face
            res = split_prism_union(shape_a, shape_b, rz.geometry, union)
            if res is None:
                res = split_union(shape_a, shape_b, planar_joint_tool(rz.geometry, union)[0], union=union)
        else:
            tool, _ = patch_joint_shell(rz.geometry, _grown_polygon(site, union))
            res = split_union(shape_a, shape_b, tool, union=union)
        chk = check_split(res, shape_a, shape_b, prism_axis=rz.geometry.frame.ez if planar else None)
        problems = list(chk.problems)
    except Exception as exc:
        problems = [f"split failed: {_error_text(exc)}"]
    if not problems:
        return res.part_a, res.part_b, []
    return shape_a, shape_b, problems


def _split_unmerged(rz: Realisation, shape_a, shape_b, union, planar: bool, site: JointSite, problems):
    """The split once more, of the union without its faces merged, when the merge moved its volume:
    ``solids.fuse`` accepts a merge within 1e-5 of the volume (the realiser's sections want the
    merged faces), and the split's check allows 1e-6. On the Tree-like puzzle one of the first
    splits failed only so (1.3e-6) and was then realised again and built locally."""
    from .solids import fuse, volume

    try:
        plain = fuse(shape_a, shape_b, merge=False)
    except Exception as exc:  # seen on the sphere: that union was not one solid of the parts' volume
        return shape_a, shape_b, problems + [f"unmerged union: {_error_text(exc)}"]
    if abs(volume(plain) - volume(union)) <= 1e-9 * volume(plain):
        return shape_a, shape_b, problems
    new_a, new_b, again = _split(rz, shape_a, shape_b, plain, planar, site)
    return (new_a, new_b, []) if not again else (shape_a, shape_b, problems)


def _split_locally(rz: Realisation, shape_a, shape_b, union, planar: bool, why: str):
    """The joint built inside the parallelogram (2D) or parallelepiped (3D) over its contact: first
    for a pair with several contacts (Fig. 8), else the last resort after the retry with a wider
    margin, where the extended split tool crossed other material of the two parts (the sphere's
    wedges). ``why`` goes into the note. Returns (A, B, problems prefixed "local: ")."""
    from .solids import check_split, local_patch_split, local_planar_split

    try:
        res = (local_planar_split if planar else local_patch_split)(rz.geometry, shape_a, shape_b, union)
        chk = check_split(res, shape_a, shape_b, prism_axis=rz.geometry.frame.ez if planar else None)
        if not chk.problems:
            rz.notes.append(f"built locally over the contact ({why})")
            return res.part_a, res.part_b, []
        return shape_a, shape_b, [f"local: {p}" for p in chk.problems]
    except Exception as exc:
        return shape_a, shape_b, [f"local: {_error_text(exc)}"]


def _error_text(exc: Exception) -> str:
    """The reason a joint's solids could not be built: our own errors and OCC's; anything else is a
    bug and is raised."""
    if isinstance(exc, (RuntimeError, ValueError)):
        return str(exc)
    if is_occ_error(exc):
        return f"OCC {type(exc).__name__}: {exc}".rstrip(": ")
    raise exc


def _grown_polygon(site: JointSite, union) -> np.ndarray:
    """A square in the contact plane larger than the union, for the 3D joint shell."""
    from .solids import bbox_corners

    diag = float(np.linalg.norm(np.ptp(bbox_corners(union), axis=0)))
    t1, t2 = site.tangents
    c = site.centre
    r = diag
    return np.array([c + r * (sx * t1 + sy * t2) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
