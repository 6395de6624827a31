"""What the static analysis needs of an assembly: bodies (weight, centroid, grounded) and contacts.

Built from the pure :class:`~freecad_cone.model.Assembly` (BREP text per part), from OCP shapes
in world coordinates, or from 2D polygons (prisms along y, the paper's planar examples).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..model import Assembly, ModelError
from . import shapes as S
from .cones import SAMPLES_3D
from .contacts import REL_TOL, Contact, SkippedContact, contacts_from_polygons, find_contacts, polygon_area_centroid

#: kg/mm³. PLA is 1.24 g/cm³; pine wood about 0.5 g/cm³ (WOOD_DENSITY), concrete 2.4 g/cm³.
PLA_DENSITY = 1.24e-6
WOOD_DENSITY = 0.5e-6
DEFAULT_DENSITY = PLA_DENSITY
STANDARD_GRAVITY = 9.80665  # m/s²; weights in N for masses in kg


@dataclass
class Body:
    name: str
    volume: float  # mm³
    centroid: np.ndarray  # world, mm
    density: float = DEFAULT_DENSITY  # kg/mm³
    grounded: bool = False

    @property
    def weight(self) -> float:
        """N."""
        return self.volume * self.density * STANDARD_GRAVITY


@dataclass
class Structure:
    """Bodies in assembly order, and the contacts between them (normals from part_a into part_b)."""

    bodies: list[Body]
    contacts: list[Contact]
    skipped: list[SkippedContact] = field(default_factory=list)
    tolerance: float = 0.0
    length_scale: float = 1.0
    prism_axis: np.ndarray | None = None  # set when every part is a prism along this axis

    def __post_init__(self):
        names = [b.name for b in self.bodies]
        if len(set(names)) != len(names):
            raise ModelError("two bodies share a name")
        known = set(names)
        for c in self.contacts:
            if c.part_a not in known or c.part_b not in known:
                raise ModelError(f"contact between '{c.part_a}' and '{c.part_b}' names an unknown part")

    @property
    def names(self) -> list[str]:
        return [b.name for b in self.bodies]

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)

    @property
    def grounded(self) -> list[str]:
        return [b.name for b in self.bodies if b.grounded]

    def reference_point(self) -> np.ndarray:
        return np.mean([b.centroid for b in self.bodies], axis=0)

    def subset(self, names: Iterable[str]) -> Structure:
        """The stage made of ``names`` (kept in assembly order) and the contacts among them."""
        keep = set(names)
        bodies = [b for b in self.bodies if b.name in keep]
        contacts = [c for c in self.contacts if c.part_a in keep and c.part_b in keep]
        return replace(self, bodies=bodies, contacts=contacts)

    def with_fixed(self, names: Iterable[str]) -> Structure:
        fixed = set(names)
        bodies = [replace(b, grounded=b.grounded or b.name in fixed) for b in self.bodies]
        return replace(self, bodies=bodies)

    def reordered(self, sequence: Sequence[str]) -> Structure:
        """The bodies in the order of :func:`complete_sequence` (``sequence`` checked and completed)."""
        order = {n: k for k, n in enumerate(complete_sequence(self.names, self.grounded, sequence))}
        return replace(self, bodies=sorted(self.bodies, key=lambda b: order[b.name]))


def complete_sequence(names: Sequence[str], grounded: Iterable[str], sequence: Sequence[str]) -> list[str]:
    """An assembly sequence over all of ``names`` from a user's partial one: unlisted grounded parts
    first (they are in place before anything goes in), then ``sequence``, then the unlisted free
    parts in assembly order. A part named twice or a name not in the assembly is a
    :class:`ModelError` naming it. A grounded part may be listed after free ones (to ask whether
    the assembly goes together upside down, say)."""
    seq, known, fixed = list(sequence), set(names), set(grounded)
    missing = [n for n in seq if n not in known]
    if missing:
        raise ModelError(f"sequence names parts that are not in the assembly: {', '.join(missing)}")
    twice = [n for k, n in enumerate(seq) if n in seq[:k]]
    if twice:
        raise ModelError(f"sequence names {', '.join(dict.fromkeys(twice))} more than once")
    listed = set(seq)
    return [n for n in names if n in fixed and n not in listed] + seq + \
        [n for n in names if n not in fixed and n not in listed]


def parse_density(value) -> float | None:
    """kg/mm³ from a FreeCAD material value such as '1240 kg/m^3', '1.24 g/cm^3' or a number (kg/m³)."""
    if value is None:
        return None
    if isinstance(value, (int, float)):
        return float(value) * 1e-9
    m = re.match(r"\s*([-+0-9.eE]+)\s*(\S*)", str(value))
    if not m:
        return None
    num, unit = float(m.group(1)), m.group(2).replace("³", "^3").lower()
    factor = {"": 1e-9, "kg/m^3": 1e-9, "g/cm^3": 1e-6, "kg/mm^3": 1.0, "t/mm^3": 1e3, "g/mm^3": 1e-3}.get(unit)
    return None if factor is None else num * factor


def prism_axis_of(contacts: Sequence[Contact], tol: float = 1e-6) -> np.ndarray | None:
    """The axis orthogonal to every contact normal, if there is one (planar problems)."""
    if not contacts:
        return None
    normals = np.vstack([c.normals for c in contacts])
    # vt is 3×3 either way; full_matrices=True also formed the N×N U: 0.69 s for the ~4000 sampled
    # normals of a designed 14-brick tower, 0.3 ms without (the same singular vectors to the bit)
    _, sv, vt = np.linalg.svd(normals, full_matrices=False)
    if len(sv) < 3 or sv[-1] <= tol * max(1.0, sv[0]):
        axis = vt[-1]
        if len(sv) >= 2 and sv[-2] <= tol * max(1.0, sv[0]):
            return None  # all normals parallel: no unique plane
        k = int(np.argmax(np.abs(axis)))
        return axis * np.sign(axis[k])
    return None


def all_face_normals(shapes) -> np.ndarray:
    from . import _occ_contacts as occ

    out = []
    for _, shape in shapes:
        for face in S.faces(shape):
            pl = S.face_plane(face)
            out.extend([pl[1]] if pl is not None else occ.normal_samples(face, 5))
    return np.array(out, float).reshape(-1, 3)


def sides_and_caps(normals: np.ndarray, axis) -> bool:
    """Every normal ±axis (a cap) or ⊥ axis (a side)."""
    dots = np.abs(normals @ np.asarray(axis, float))
    return bool(np.all((dots < 1e-7) | (dots > 1 - 1e-7)))


def extent_spread(shapes, axis) -> tuple[float, float]:
    """(how far the parts' extents along ``axis`` differ, the largest part's size)."""
    ext = np.array([[(S.bounding_box(s)[0] @ axis), (S.bounding_box(s)[1] @ axis)] for _, s in shapes])
    size = max(float(np.ptp(np.vstack(S.bounding_box(s)), axis=0).max()) for _, s in shapes)
    return float(np.ptp(ext[:, 0]) + np.ptp(ext[:, 1])), size


def is_prism_assembly(shapes, axis) -> bool:
    """Every part a prism along ``axis`` (faces ±axis or ⊥ axis) and all of one extent along it:
    what a planar (3-DOF) analysis and the 2D joint design assume. Contact normals all ⊥ one axis
    do not make an assembly planar: a horse of boxes has them (vertical and fore–aft contacts),
    but its legs stand side by side."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    spread, size = extent_spread(shapes, axis)
    return spread <= 1e-6 * size and sides_and_caps(all_face_normals(shapes), axis)


def prism_axis_of_shapes(shapes, gravity) -> np.ndarray | None:
    """The common extrusion axis of a planar assembly: every face's normal is ±axis (caps) or
    ⊥ axis (sides), the axis is ⊥ gravity and, among such axes (a box is a prism three ways),
    the one along which every part has the same extent (a slab of equal thickness).

    Needed for stacks, whose contact normals are all parallel and so do not fix the plane."""
    normals = all_face_normals(shapes)
    cands = []
    for cand in normals:
        if abs(cand @ gravity) > 1e-9 or any(abs(abs(cand @ c) - 1) < 1e-9 for c in cands):
            continue
        if sides_and_caps(normals, cand):
            cands.append(cand * np.sign(cand[int(np.argmax(np.abs(cand)))]))
    if not cands:
        return None
    best = min(cands, key=lambda a: extent_spread(shapes, a)[0])
    spread, size = extent_spread(shapes, best)
    return best if spread <= 1e-6 * size else None  # parts offset along it: a 3D problem


def from_polygons(polygons: Mapping[str, Sequence] | Sequence[tuple[str, Sequence]], grounded: Iterable[str] = (),
                  depth: float = 1.0, density: float = DEFAULT_DENSITY, tol: float | None = None,
                  rel_tol: float = REL_TOL) -> Structure:
    """2D polygons (u, v) as prisms (u, y, v) with y ∈ [0, depth]; gravity along -v is -z."""
    items = list(polygons.items()) if isinstance(polygons, Mapping) else list(polygons)
    rep = contacts_from_polygons(items, depth=depth, tol=tol, rel_tol=rel_tol)
    grounded = set(grounded)
    bodies = []
    for name, poly in items:
        area, c = polygon_area_centroid(poly)
        bodies.append(Body(name, area * depth, np.array([c[0], depth / 2, c[1]]), density, name in grounded))
    return Structure(bodies, rep.contacts, rep.skipped, rep.tolerance, rep.length_scale, np.array([0.0, 1.0, 0.0]))


def from_shapes(shapes: Sequence[tuple[str, object]], grounded: Iterable[str] = (),
                density: float | Mapping[str, float] = DEFAULT_DENSITY, tol: float | None = None,
                rel_tol: float = REL_TOL, samples: int = SAMPLES_3D, workers: int = 1, heartbeat=None,
                heartbeat_s: float = 0.25, prism_axis=None, gravity=None) -> Structure:
    """OCP shapes (TopoDS_Shape, or anything with ``.wrapped``) in world coordinates; ``workers``,
    ``heartbeat``, ``prism_axis`` (the parts are known to be prisms along it: a sampling hint):
    as :func:`~freecad_cone.motion.contacts.find_contacts`.

    The structure's prism axis comes from the contacts' normals; where they do not fix it (a
    stack: all parallel) and ``gravity`` is given, from the shapes (:func:`prism_axis_of_shapes`),
    so that stability and design judge a stack of equal slabs alike."""
    shapes = [(n, getattr(s, "wrapped", s)) for n, s in shapes]
    rep = find_contacts(shapes, tol=tol, rel_tol=rel_tol, samples=samples, workers=workers, heartbeat=heartbeat,
                        heartbeat_s=heartbeat_s, prism_axis=prism_axis)
    grounded = set(grounded)
    bodies = []
    for name, shape in shapes:
        vol, c = S.volume_centroid(shape)
        rho = density.get(name, DEFAULT_DENSITY) if isinstance(density, Mapping) else density
        bodies.append(Body(name, vol, c, rho, name in grounded))
    axis = prism_axis_of(rep.contacts)
    if axis is not None and not is_prism_assembly(shapes, axis):
        axis = None  # the contacts' normals share a plane, but the parts are no prisms of one thickness
    if axis is None and gravity is not None:
        axis = prism_axis_of_shapes(shapes, np.asarray(gravity, float) / np.linalg.norm(gravity))
    return Structure(bodies, rep.contacts, rep.skipped, rep.tolerance, rep.length_scale, axis)


def from_assembly(assembly: Assembly, density: float | None = None, tol: float | None = None,
                  rel_tol: float = REL_TOL, samples: int = SAMPLES_3D, gravity=None) -> Structure:
    """The parts of ``assembly`` at their placements (BREP text in part-local coordinates);
    ``gravity``: as :func:`from_shapes`.

    Density: ``density`` if given, else the part's material Density, else :data:`DEFAULT_DENSITY`.
    """
    if not assembly.parts:
        raise ModelError(f"assembly '{assembly.label or assembly.name}' has no parts")
    shapes, dens = [], {}
    for part in assembly.parts.values():
        if not part.brep:
            raise ModelError(f"part '{part.label or part.name}' has no BREP shape (read the assembly with its BREP)")
        shapes.append((part.name, S.transformed(S.shape_from_brep(part.brep), part.placement)))
        dens[part.name] = density if density is not None else (
            parse_density(part.material.get("Density")) or DEFAULT_DENSITY)
    # the bodies' volumes and centroids are OCC's adaptive integrals of the BREP, not the reader's
    # (FreeCAD's Shape.Volume uses the default rule: 0.06 % off on a designed part, 2 % on a deep hook)
    return from_shapes(shapes, assembly.grounded, dens, tol=tol, rel_tol=rel_tol, samples=samples, gravity=gravity)
