"""The pure assembly model the engines consume: parts, joints, grounded parts.

No FreeCAD here. Poses follow FreeCAD's conventions so that values round-trip exactly:
lengths in mm, rotations as unit quaternions ``(x, y, z, w)`` (``Base.Rotation.Q``), and a
pose maps local to world coordinates, ``x_world = R @ x_local + t``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ModelError

__all__ = ["JOINT_TYPES", "Assembly", "Joint", "Limits", "ModelError", "Part", "Pose", "Reference"]


def _unit_quat(q) -> np.ndarray:
    q = np.asarray(q, dtype=float).reshape(4)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise ModelError(f"rotation quaternion {q.tolist()} is not a rotation")
    q = q / n
    return q if q[3] >= 0 else -q


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid transform. ``t`` in mm, ``q`` a unit quaternion (x, y, z, w)."""

    t: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))

    def __post_init__(self):
        object.__setattr__(self, "t", np.asarray(self.t, dtype=float).reshape(3).copy())
        object.__setattr__(self, "q", _unit_quat(self.q))

    @staticmethod
    def identity() -> Pose:
        return Pose()

    @property
    def R(self) -> np.ndarray:
        x, y, z, w = self.q
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )

    @staticmethod
    def from_matrix(R, t=(0.0, 0.0, 0.0)) -> Pose:
        """From a rotation matrix (re-orthogonalised) and a translation."""
        R = np.asarray(R, dtype=float)
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
        if np.linalg.det(R) < 0:
            raise ModelError("matrix is a reflection, not a rotation")
        tr = np.trace(R)
        if tr > 0:
            s = 2.0 * np.sqrt(tr + 1.0)
            q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
        else:
            i = int(np.argmax(np.diag(R)))
            j, k = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
            q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
            q[i] = s / 4
            q[j] = (R[j, i] + R[i, j]) / s
            q[k] = (R[k, i] + R[i, k]) / s
        return Pose(t, q)

    @staticmethod
    def from_axis_angle(axis, angle, t=(0.0, 0.0, 0.0)) -> Pose:
        axis = np.asarray(axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        return Pose(t, np.append(axis * np.sin(angle / 2), np.cos(angle / 2)))

    def __mul__(self, other: Pose) -> Pose:
        """Composition, as FreeCAD's ``Placement.multiply``: (self * other)(x) = self(other(x))."""
        x1, y1, z1, w1 = self.q
        x2, y2, z2, w2 = other.q
        q = [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
        return Pose(self.R @ other.t + self.t, q)

    def inverse(self) -> Pose:
        qi = np.array([-self.q[0], -self.q[1], -self.q[2], self.q[3]])
        inv = Pose(np.zeros(3), qi)
        return Pose(-(inv.R @ self.t), qi)

    def apply(self, x) -> np.ndarray:
        """Transform points (…, 3)."""
        return np.asarray(x, dtype=float) @ self.R.T + self.t

    def apply_vector(self, v) -> np.ndarray:
        return np.asarray(v, dtype=float) @ self.R.T

    def distance(self, other: Pose) -> tuple[float, float]:
        """(translation distance in mm, rotation angle in rad) between two poses."""
        d = float(np.linalg.norm(self.t - other.t))
        c = abs(float(np.dot(self.q, other.q)))
        return d, 2.0 * float(np.arccos(min(1.0, c)))

    def to_dict(self) -> dict:
        return {"base": [float(v) for v in self.t], "rotation": [float(v) for v in self.q]}

    @staticmethod
    def from_dict(d: dict) -> Pose:
        return Pose(d["base"], d["rotation"])

    def __repr__(self) -> str:
        return f"Pose(t={np.round(self.t, 6).tolist()}, q={np.round(self.q, 9).tolist()})"


#: FreeCAD 1.0 joint types, in the order of ``JointObject.JointTypes``.
JOINT_TYPES = (
    "Fixed",
    "Revolute",
    "Cylindrical",
    "Slider",
    "Ball",
    "Distance",
    "Parallel",
    "Perpendicular",
    "Angle",
    "RackPinion",
    "Screw",
    "Gears",
    "Belt",
)


@dataclass
class Reference:
    """One side of a joint: the element picked on a part and what kind of geometry it is.

    ``element`` is the sub-element name on the part's shape ("Face6", "Edge3", "Vertex1",
    or "" for the whole part); ``kind`` is its geometry as the solver needs it: "plane",
    "cylinder", "cone", "sphere", "torus", "line", "circle", "point", "curve", "surface",
    "part".  ``radius`` is set for cylinders, spheres and circles.
    """

    element: str = ""
    vertex: str = ""
    kind: str = "part"
    radius: float | None = None

    def to_dict(self) -> dict:
        return {"element": self.element, "vertex": self.vertex, "kind": self.kind, "radius": self.radius}

    @staticmethod
    def from_dict(d: dict) -> Reference:
        return Reference(d.get("element", ""), d.get("vertex", ""), d.get("kind", "part"), d.get("radius"))


@dataclass
class Limits:
    length_min: float | None = None
    length_max: float | None = None
    angle_min: float | None = None  # degrees, as FreeCAD stores them
    angle_max: float | None = None

    def to_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if v is not None}

    @staticmethod
    def from_dict(d: dict) -> Limits:
        return Limits(**{k: d.get(k) for k in ("length_min", "length_max", "angle_min", "angle_max")})


@dataclass
class Joint:
    """A mate between two parts.

    ``frame1``/``frame2`` are the joint coordinate systems (FreeCAD's JCS) in each part's
    local coordinates, with ``Offset1/2`` already applied as FreeCAD 1.0 applies them
    (``Placement1 = element frame * Offset1``); ``offset1``/``offset2`` keep those offsets
    so that an edit of an offset can be replayed: ``frame * old⁻¹ * new``. ``part2`` is None
    only for a joint to the assembly origin. ``distance``/``distance2`` are in mm; ``angle``
    in degrees.
    """

    name: str
    type: str
    part1: str
    part2: str | None
    frame1: Pose = field(default_factory=Pose)
    frame2: Pose = field(default_factory=Pose)
    offset1: Pose = field(default_factory=Pose)
    offset2: Pose = field(default_factory=Pose)
    ref1: Reference = field(default_factory=Reference)
    ref2: Reference = field(default_factory=Reference)
    distance: float = 0.0
    distance2: float = 0.0
    angle: float = 0.0
    activated: bool = True
    limits: Limits = field(default_factory=Limits)
    label: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def with_offset(self, side: int, offset: Pose) -> None:
        """Replace Offset1 (side 1) or Offset2 (side 2), moving the frame with it."""
        if side == 1:
            self.frame1 = self.frame1 * self.offset1.inverse() * offset
            self.offset1 = offset
        else:
            self.frame2 = self.frame2 * self.offset2.inverse() * offset
            self.offset2 = offset

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "label": self.label or self.name,
            "type": self.type,
            "part1": self.part1,
            "part2": self.part2,
            "frame1": self.frame1.to_dict(),
            "frame2": self.frame2.to_dict(),
            "offset1": self.offset1.to_dict(),
            "offset2": self.offset2.to_dict(),
            "ref1": self.ref1.to_dict(),
            "ref2": self.ref2.to_dict(),
            "distance": self.distance,
            "distance2": self.distance2,
            "angle": self.angle,
            "activated": self.activated,
            "limits": self.limits.to_dict(),
            "extra": self.extra,
        }

    @staticmethod
    def from_dict(d: dict) -> Joint:
        return Joint(
            name=d["name"],
            label=d.get("label", d["name"]),
            type=d["type"],
            part1=d["part1"],
            part2=d.get("part2"),
            frame1=Pose.from_dict(d["frame1"]),
            frame2=Pose.from_dict(d["frame2"]),
            offset1=Pose.from_dict(d.get("offset1", Pose().to_dict())),
            offset2=Pose.from_dict(d.get("offset2", Pose().to_dict())),
            ref1=Reference.from_dict(d.get("ref1", {})),
            ref2=Reference.from_dict(d.get("ref2", {})),
            distance=float(d.get("distance", 0.0)),
            distance2=float(d.get("distance2", 0.0)),
            angle=float(d.get("angle", 0.0)),
            activated=bool(d.get("activated", True)),
            limits=Limits.from_dict(d.get("limits", {})),
            extra=dict(d.get("extra", {})),
        )


@dataclass
class Part:
    """A rigid body of the assembly.

    ``placement`` is the global pose of the part's local frame; ``centroid`` is in world
    coordinates at that placement; ``brep`` is the shape in OCC's BREP text format, in the
    part's local coordinates (None when not exported).
    """

    name: str
    label: str
    placement: Pose
    volume: float = 0.0
    centroid: np.ndarray = field(default_factory=lambda: np.zeros(3))
    brep: str | None = None
    source: str = "Part::Feature"
    material: dict[str, Any] = field(default_factory=dict)
    size: float = 0.0  # half the bounding-box diagonal (mm): how far its points are from its centre

    def __post_init__(self):
        self.centroid = np.asarray(self.centroid, dtype=float).reshape(3)

    def local_centroid(self) -> np.ndarray:
        return self.placement.inverse().apply(self.centroid)

    def to_dict(self, with_brep: bool = True) -> dict:
        d = {
            "name": self.name,
            "label": self.label,
            "placement": self.placement.to_dict(),
            "volume": self.volume,
            "centroid": [float(v) for v in self.centroid],
            "source": self.source,
            "material": self.material,
            "size": self.size,
        }
        if with_brep:
            d["brep"] = self.brep
        return d

    @staticmethod
    def from_dict(d: dict) -> Part:
        return Part(
            name=d["name"],
            label=d.get("label", d["name"]),
            placement=Pose.from_dict(d["placement"]),
            volume=float(d.get("volume", 0.0)),
            centroid=np.asarray(d.get("centroid", [0, 0, 0]), dtype=float),
            brep=d.get("brep"),
            source=d.get("source", "Part::Feature"),
            material=dict(d.get("material", {})),
            size=float(d.get("size", 0.0)),
        )


def parse_part_names(text: str, labels: Mapping[str, str], what: str, assembly: str) -> list[str]:
    """The part names in ``text``, a comma-separated list of names or labels (``labels``: name ->
    label); one that is neither, or a label several parts have, is a :class:`ModelError` that
    names ``what`` and ``assembly``."""
    by_label: dict[str, list[str]] = {}
    for name, label in labels.items():
        by_label.setdefault(label, []).append(name)
    out = []
    for item in (n.strip() for n in text.split(",")):
        if not item:
            continue
        if item in labels:
            out.append(item)
        elif len(by_label.get(item, ())) == 1:
            out.append(by_label[item][0])
        elif item in by_label:
            raise ModelError(f"{what}: '{item}' is the label of parts {', '.join(by_label[item])} of assembly "
                             f"'{assembly}': give one of those names")
        else:
            raise ModelError(f"{what}: '{item}' is not a part of assembly '{assembly}'")
    return out


@dataclass
class Assembly:
    """Parts (by object name), joints and grounded parts of one assembly."""

    name: str
    label: str = ""
    parts: dict[str, Part] = field(default_factory=dict)
    joints: list[Joint] = field(default_factory=list)
    grounded: list[str] = field(default_factory=list)
    document: str = ""
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self):
        self.validate()

    def mates_note(self) -> str | None:
        """For the statics (stability, design): what the assembly's joints are there. A mate places
        two parts (FreeCAD assemblies are positioned with Fixed joints); it is not glue, so the parts
        are judged as blocks on their contacts. None without joints."""
        if not self.joints:
            return None
        counts: dict[str, int] = {}
        for j in self.joints:
            counts[j.type] = counts.get(j.type, 0) + 1
        kinds = ", ".join(f"{t} {n}" for t, n in counts.items())
        return (f"the assembly's {len(self.joints)} joint(s) ({kinds}) place the parts but do not hold them here: "
                "each part stands or falls on its contacts")

    def validate(self) -> None:
        for g in self.grounded:
            if g not in self.parts:
                raise ModelError(f"grounded part '{g}' is not a part of assembly '{self.name}'")
        names = set()
        for j in self.joints:
            if j.name in names:
                raise ModelError(f"joint name '{j.name}' appears twice in assembly '{self.name}'")
            names.add(j.name)
            if j.type not in JOINT_TYPES:
                raise ModelError(f"joint '{j.name}' has unknown type '{j.type}'")
            for p in (j.part1, j.part2):
                if p is not None and p not in self.parts:
                    raise ModelError(f"joint '{j.name}' references '{p}', which is not a part of the assembly")

    def joint(self, name: str) -> Joint:
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)

    def active_joints(self) -> list[Joint]:
        return [j for j in self.joints if j.activated]

    def to_dict(self, with_brep: bool = True) -> dict:
        return {
            "name": self.name,
            "label": self.label or self.name,
            "document": self.document,
            "parts": [p.to_dict(with_brep) for p in self.parts.values()],
            "joints": [j.to_dict() for j in self.joints],
            "grounded": list(self.grounded),
            "warnings": list(self.warnings),
        }

    @staticmethod
    def from_dict(d: dict) -> Assembly:
        return Assembly(
            name=d["name"],
            label=d.get("label", d["name"]),
            document=d.get("document", ""),
            parts={p["name"]: Part.from_dict(p) for p in d["parts"]},
            joints=[Joint.from_dict(j) for j in d["joints"]],
            grounded=list(d.get("grounded", [])),
            warnings=list(d.get("warnings", [])),
        )

    def to_json(self, with_brep: bool = True) -> str:
        return json.dumps(self.to_dict(with_brep), indent=1)

    @staticmethod
    def from_json(s: str) -> Assembly:
        return Assembly.from_dict(json.loads(s))
