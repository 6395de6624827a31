"""One call for the console and the CLI: equilibrium, assemblability, tilt, interlocking, support-free.

>>> from freecad_cone.motion import analyse_stability
>>> r = analyse_stability(model, alpha_deg=5, tilt=True, friction=0.6)   # model: freecad_cone.model.Assembly
>>> print(r.summary()); r.to_dict()
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..model import Assembly, ModelError
from .cones import SAMPLES_2D, SAMPLES_3D, CircularCone, disassembly_cone
from .contacts import Contact, SkippedContact
from .equilibrium import EQ_TOL, FRICTION_DIRECTIONS, SOLVER_EPS, StaticSystem
from .structure import Structure, from_assembly
from .tilt import N_AZIMUTHS, TOL_DEG, tilt_analysis

DEFAULT_ALPHA_DEG = 5.0  # MOCCA §7: "typically set as 5 degrees"


@dataclass
class PartResult:
    movable: bool  # moves in the motion-based solution: the load is not balanced on this part
    disassembly_cone_deg: float  # half-angle of the largest circular removal cone, given the sequence
    assemblable: bool  # that cone reaches alpha_deg
    removable: bool  # any removal direction at all (a single direction counts)
    disassembly_axis: list[float] | None
    grounded: bool = False

    def to_dict(self) -> dict:
        return {
            "movable": self.movable,
            "disassembly_cone_deg": round(self.disassembly_cone_deg, 6),
            "assemblable": self.assemblable,
            "removable": self.removable,
            "disassembly_axis": self.disassembly_axis,
            "grounded": self.grounded,
        }


@dataclass
class StabilityResult:
    equilibrium: bool
    energy: float  # motion-based infeasibility energy (Eq. 7/10), normalised (see equilibrium.py)
    energy_force: float  # the force-based energy (Eq. 8): equal by duality
    relative_energy: float
    contacts: list[Contact]
    skipped: list[SkippedContact]
    parts: dict[str, PartResult]
    sequence: list[str]
    alpha_deg: float | None
    planar: bool
    friction: float | None
    gravity: list[float]
    tolerance: float
    tilt_angle_deg: float | None = None
    tilt_axis: list[float] | None = None
    tilt_direction: list[float] | None = None
    tilt_per_axis: list = field(default_factory=list)
    interlocking: bool | None = None
    key: str | None = None
    key_removable: bool | None = None
    support_free: bool | None = None
    unsupported_stages: list[str] = field(default_factory=list)  # the part whose addition left a stage unstable
    time_ms: float = 0.0
    prism_axis: list[float] | None = None  # the parts' common prism axis, if any (planar or not)
    planar_requested: bool | str = False  # what was asked: True, False or "auto"
    planar_note: str | None = None  # why the analysis is 3D although the parts are prisms along one axis
    notes: list[str] = field(default_factory=list)

    @property
    def analysis(self) -> str:
        """'planar' (3 DOF per part, in the plane normal to the prism axis) or '3D' (6 DOF per part)."""
        return "planar" if self.planar else "3D"

    def analysis_line(self) -> str:
        """'analysis: planar, 3 DOF per part (prism axis 0, 1, 0)', or 'analysis: 3D' with planar_note if any."""
        if self.planar:
            return f"analysis: planar, 3 DOF per part (prism axis {_axis_text(self.prism_axis)})"
        return "analysis: 3D" + (f" ({self.planar_note})" if self.planar_note else "")

    def to_dict(self) -> dict:
        return {
            "equilibrium": self.equilibrium,
            "energy": self.energy,
            "energy_force": self.energy_force,
            "relative_energy": self.relative_energy,
            "contacts": len(self.contacts),
            "skipped_contacts": [s.to_dict() for s in self.skipped],
            "parts": {n: p.to_dict() for n, p in self.parts.items()},
            "sequence": list(self.sequence),
            "alpha_deg": self.alpha_deg,
            "planar": self.planar,
            "friction": self.friction,
            "gravity": self.gravity,
            "tolerance": self.tolerance,
            "tilt_angle_deg": self.tilt_angle_deg,
            "tilt_axis": self.tilt_axis,
            "tilt_direction": self.tilt_direction,
            "interlocking": self.interlocking,
            "key": self.key,
            "key_removable": self.key_removable,
            "support_free": self.support_free,
            "unsupported_stages": list(self.unsupported_stages),
            "time_ms": self.time_ms,
            "analysis": self.analysis,
            "prism_axis": self.prism_axis,
            "planar_requested": self.planar_requested,
            "planar_note": self.planar_note,
            "notes": list(self.notes),
        }

    def summary(self) -> str:
        lines = [self.analysis_line(),
                 f"equilibrium: {'yes' if self.equilibrium else 'NO'} (energy {self.energy:.3g}, force-based "
                 f"{self.energy_force:.3g}); {len(self.contacts)} contacts, {len(self.skipped)} skipped"]
        for n, p in self.parts.items():
            flags = [k for k, v in (("grounded", p.grounded), ("moves", p.movable)) if v]
            lines.append(f"  {n}: disassembly cone {p.disassembly_cone_deg:.2f} deg, "
                         f"{'assemblable' if p.assemblable else 'NOT assemblable'}"
                         + (f" ({', '.join(flags)})" if flags else ""))
        if self.tilt_angle_deg is not None:
            lines.append(f"tilt angle: {self.tilt_angle_deg:.2f} deg about {np.round(self.tilt_axis, 4).tolist()}")
        if self.interlocking is not None:
            lines.append(f"single-key interlocking with key {self.key}: {'yes' if self.interlocking else 'no'}")
        if self.support_free is not None:
            lines.append(f"support-free: {'yes' if self.support_free else 'no'}"
                         + (f" (unstable after adding {', '.join(self.unsupported_stages)})"
                            if self.unsupported_stages else ""))
        for s in self.skipped:
            lines.append(f"  skipped {s.part_a}/{s.face_a} – {s.part_b}/{s.face_b}: {s.reason}")
        lines += [f"note: {n}" for n in self.notes]
        lines.append(f"time: {self.time_ms:.0f} ms")
        return "\n".join(lines)


def _axis_text(axis) -> str:
    """'0, 1, 0' for an axis (rounded to 4 decimals, no '-0')."""
    return ", ".join(f"{round(float(x), 4) + 0.0:g}" for x in axis)


def _planar_note(structure: Structure, blocker: str | None, requested) -> str | None:
    """Why a 3D analysis of parts that are prisms along one axis (None if they are not)."""
    axis = structure.prism_axis
    if axis is None:
        return None
    where = f"the parts are prisms along {_axis_text(axis)}"
    if requested is False:
        return f"as asked; {where}, so each is also free to slide along it"
    return f"{where}, but {blocker}"


def _cone_result(cone: CircularCone, alpha_deg: float | None) -> tuple[float, bool, list | None]:
    assemblable = cone.removable if alpha_deg is None else (cone.removable and cone.half_angle_deg >= alpha_deg)
    axis = None if cone.axis is None else [float(x) for x in cone.axis]
    return cone.half_angle_deg, assemblable, axis


def assemblability(structure: Structure, sequence: Sequence[str] | None = None,
                   alpha_deg: float | None = DEFAULT_ALPHA_DEG) -> dict[str, tuple[CircularCone, bool]]:
    """Per part of ``sequence`` (default: assembly order) its disassembly cone from the parts before it."""
    seq = list(sequence) if sequence is not None else structure.names
    out = {}
    for j, name in enumerate(seq):
        cone = disassembly_cone(structure.contacts, name, seq[:j])
        out[name] = (cone, _cone_result(cone, alpha_deg)[1])
    return out


def interlocking_held(structure: Structure, key: str) -> list[str]:
    """The parts held in the interlocking test (see :func:`is_interlocking`): the key, and without
    grounded parts also the first other part of the sequence."""
    return [key] + ([] if structure.grounded else [n for n in structure.names if n != key][:1])


def is_interlocking(structure: Structure, key: str, planar: bool = False) -> bool:
    """Single-key interlocking (MOCCA §7): with the key held, no other part moves.

    Held: the key and the grounded parts; without grounded parts also the first non-key part
    of the sequence, as the reference the others must not move against (held alone, the key
    always lets the rest slide off it, opposite to its own removal direction).
    Test: equilibrium without friction under a push-apart load at every contact. A motion that
    only slides along contacts has zero power under that load, so the contact rows must also
    leave no free motion (full column rank); with both, no non-zero motion is admissible.
    """
    if key not in structure.names:
        raise ModelError(f"key '{key}' is not a part of the assembly")
    system = StaticSystem(structure.with_fixed(interlocking_held(structure, key)), planar=planar)
    if system.nv == 0:
        return True
    if not system.motion(system.push_apart_vector(), system.push_apart_reference_energy()).equilibrium:
        return False
    if system.nrows < system.nv:
        return False
    gram = (system.B.T @ system.B).toarray()
    ev = np.linalg.eigvalsh(gram)
    return bool(ev[0] > 1e-10 * max(1.0, ev[-1]))


def support_free_stages(structure: Structure, sequence: Sequence[str], gravity, planar: bool,
                        friction: float | None, **kw) -> list[str]:
    """Names of the parts after whose addition the partial assembly is not in equilibrium."""
    failing = []
    for k in range(1, len(sequence) + 1):
        stage = structure.subset(sequence[:k])
        system = StaticSystem(stage, planar=planar, friction=friction, **kw)
        if not system.motion(system.gravity_vector(gravity)).equilibrium:
            failing.append(sequence[k - 1])
    return failing


class PlanarUnavailable(ModelError):
    """A planar analysis was asked for where it does not apply; ``reason`` says why."""

    def __init__(self, reason: str):
        super().__init__(f"no planar analysis: {reason}")
        self.reason = reason


def _planar_blocker(structure: Structure, gravity, sweep: bool, tilt_axis) -> str | None:
    """Why the planar analysis cannot be used, or None: the parts are prisms along one axis, gravity
    is in their plane and nothing tilts out of it (``sweep``: a tilt sweep over every azimuth)."""
    axis = structure.prism_axis
    if axis is None:
        return ("the parts have no common prism axis (a planar analysis needs prisms along one axis and "
                "contacts whose normals span their plane)")
    g = np.asarray(gravity, float) / np.linalg.norm(gravity)
    if abs(g @ axis) > 1e-9:
        return "gravity is not in their plane"
    if sweep:
        return "the tilt sweep tilts out of their plane; tilt about the prism axis to stay planar"
    if tilt_axis is not None and abs(abs(np.asarray(tilt_axis, float) @ axis) - np.linalg.norm(tilt_axis)) > 1e-9:
        return "the tilt axis is not the prism axis"
    return None


def analyse_stability(assembly: Assembly | Structure, alpha_deg: float | None = DEFAULT_ALPHA_DEG,
                      sequence: Sequence[str] | None = None, tilt: bool = False, tilt_axis=None,
                      friction: float | None = None, key: str | None = None, support_free: bool = False,
                      density: float | None = None, gravity=(0.0, 0.0, -1.0), planar: bool | str = False,
                      tol: float | None = None, samples: int = SAMPLES_3D, samples_2d: int = SAMPLES_2D,
                      n_azimuths: int = N_AZIMUTHS, tilt_tol_deg: float = TOL_DEG,
                      friction_directions: int = FRICTION_DIRECTIONS, eq_tol: float = EQ_TOL,
                      solver_eps: float = SOLVER_EPS) -> StabilityResult:
    """Static analysis of an assembly (MOCCA §3–4, §7) at its current placements.

    ``assembly``: the pure model (parts need their BREP) or a prepared :class:`Structure`.
    ``density`` kg/mm³ (default: each part's material, else PLA 1.24e-6; wood is about 0.5e-6);
    ``gravity`` a direction; ``friction`` Coulomb μ (None: frictionless, as MOCCA);
    ``planar`` True for 3-DOF analysis of prisms along one axis, "auto" to use it when possible;
    ``tilt``/``tilt_axis``: smallest tilt over ``n_azimuths`` axes, or about the given axis;
    ``key``: single-key interlocking test; ``support_free``: every stage of the sequence in equilibrium;
    ``solver_eps``: osqp accuracy (1e-8 is 3-5× faster on hundreds of parts, verdicts unchanged).
    """
    t0 = time.perf_counter()
    if isinstance(assembly, Assembly):
        structure = from_assembly(assembly, density=density, tol=tol, samples=samples, gravity=gravity)
    elif isinstance(assembly, Structure):
        structure = assembly
    else:
        raise TypeError("analyse_stability needs an Assembly or a Structure")
    structure = structure.reordered(sequence or ())  # default: the grounded parts, then the others in order
    seq = structure.names
    requested = planar if planar == "auto" else bool(planar)
    # asked for planar, a sweep is about the prism axis only: it tilts out of the plane in "auto" only
    blocker = _planar_blocker(structure, gravity, tilt and tilt_axis is None and requested == "auto", tilt_axis)
    if requested is True and blocker:
        raise PlanarUnavailable(blocker)
    planar = blocker is None if requested == "auto" else requested
    opts = {"friction_directions": friction_directions, "samples_2d": samples_2d, "eq_tol": eq_tol, "eps": solver_eps}
    system = StaticSystem(structure, planar=planar, friction=friction, **opts)
    w = system.gravity_vector(gravity)
    motion = system.motion(w)
    force = system.force(w)

    parts = {}
    for name, (cone, ok) in assemblability(structure, seq, alpha_deg).items():
        deg, _, axis = _cone_result(cone, alpha_deg)
        parts[name] = PartResult(name in motion.moving, deg, ok, cone.removable, axis, structure.body(name).grounded)

    result = StabilityResult(
        equilibrium=motion.equilibrium, energy=motion.energy, energy_force=force.energy,
        relative_energy=motion.relative_energy, contacts=structure.contacts, skipped=structure.skipped,
        parts=parts, sequence=seq, alpha_deg=alpha_deg, planar=planar, friction=friction,
        gravity=[float(x) for x in np.asarray(gravity, float) / np.linalg.norm(gravity)],
        tolerance=structure.tolerance,
        prism_axis=None if structure.prism_axis is None else [float(x) for x in structure.prism_axis],
        planar_requested=requested,
        planar_note=None if planar else _planar_note(structure, blocker, requested),
        notes=[n for n in [assembly.mates_note() if isinstance(assembly, Assembly) else None] if n])
    if tilt or tilt_axis is not None:
        tr = tilt_analysis(system, gravity, axis=tilt_axis, n_azimuths=n_azimuths, tol_deg=tilt_tol_deg)
        result.tilt_angle_deg = tr.angle_deg
        result.tilt_axis = [float(x) for x in tr.axis]
        result.tilt_direction = [float(x) for x in tr.direction]
        result.tilt_per_axis = tr.per_axis
    if key is not None:
        result.key = key
        result.interlocking = is_interlocking(structure, key, planar=planar)
        others = [n for n in structure.names if n != key]
        result.key_removable = disassembly_cone(structure.contacts, key, others).removable
    if support_free:
        result.unsupported_stages = support_free_stages(structure, seq, gravity, planar, friction, **opts)
        result.support_free = not result.unsupported_stages
    result.time_ms = (time.perf_counter() - t0) * 1000.0
    return result
