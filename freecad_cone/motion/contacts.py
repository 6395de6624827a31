"""Contacts between parts: planar polygons and sampled curved contacts, in world coordinates.

A contact joins part A and part B; its ``normals`` point from A into B (the direction B is
pushed by A, the direction B may move away). Planar contacts keep the vertices of their
contact polygon (convex hull of the common region: the forces at these vertices span every
force the region can transmit); curved contacts keep sampled points with their normals
(Theorem 3.2). Detection works on OCP shapes in world coordinates; ``contacts_from_polygons``
builds the contacts of 2D polygons (prisms along y) directly.

Tolerance: faces touch when they are opposite, their planes are at most ``tol`` apart (gap or
overlap) and the common area exceeds ``min_area``. By default ``tol`` = ``rel_tol`` × the
diagonal of the whole model's bounding box, so faces that share a plane only up to rounding
noise touch while modelling gaps larger than that are reported as skipped.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from . import shapes as S

REL_TOL = 1e-6
ANGLE_TOL_DEG = 0.5
REPORT_REL_GAP = 1e-2  # parallel faces up to 1 % of the model size apart are reported as skipped


@dataclass
class Contact:
    part_a: str
    part_b: str
    points: np.ndarray  # (k, 3)
    normals: np.ndarray  # (k, 3), unit, from A into B
    area: float
    centroid: np.ndarray
    kind: str = "planar"  # "planar" | "curved"
    face_a: str = ""
    face_b: str = ""

    @property
    def normal(self) -> np.ndarray:
        n = self.normals.mean(axis=0)
        return n / np.linalg.norm(n)

    @property
    def polygon(self) -> np.ndarray | None:
        return self.points if self.kind == "planar" else None

    def reversed(self) -> Contact:
        return Contact(self.part_b, self.part_a, self.points, -self.normals, self.area, self.centroid, self.kind,
                       self.face_b, self.face_a)

    def to_dict(self) -> dict:
        return {
            "parts": [self.part_a, self.part_b],
            "faces": [self.face_a, self.face_b],
            "kind": self.kind,
            "area": self.area,
            "normal": [float(v) for v in self.normal],
            "centroid": [float(v) for v in self.centroid],
            "points": np.round(self.points, 9).tolist(),
        }


@dataclass
class SkippedContact:
    part_a: str
    part_b: str
    face_a: str
    face_b: str
    reason: str

    def to_dict(self) -> dict:
        return {"parts": [self.part_a, self.part_b], "faces": [self.face_a, self.face_b], "reason": self.reason}


@dataclass
class ContactReport:
    contacts: list[Contact] = field(default_factory=list)
    skipped: list[SkippedContact] = field(default_factory=list)
    tolerance: float = 0.0
    length_scale: float = 1.0


# ----------------------------------------------------------------------------------------------
# 2D polygons (prisms along y)


def _ccw(poly) -> np.ndarray:
    p = np.asarray(poly, float).reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    signed = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return p if signed > 0 else p[::-1]


def polygon_area_centroid(poly) -> tuple[float, np.ndarray]:
    p = _ccw(poly)
    x, y = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    a = 0.5 * cross.sum()
    return float(a), np.array([((x + x1) * cross).sum(), ((y + y1) * cross).sum()]) / (6 * a)


def embed_2d(uv, y=0.0) -> np.ndarray:
    """2D (u, v) → 3D (u, y, v): the polygons live in the xz plane, prisms extend along +y."""
    uv = np.atleast_2d(np.asarray(uv, float))
    return np.column_stack([uv[:, 0], np.full(len(uv), y), uv[:, 1]])


def contacts_from_polygons(polygons: Mapping[str, Sequence] | Sequence[tuple[str, Sequence]], depth: float = 1.0,
                           tol: float | None = None, rel_tol: float = REL_TOL,
                           angle_tol_deg: float = ANGLE_TOL_DEG) -> ContactReport:
    """Segment contacts between 2D polygons (opposite, collinear, overlapping edges).

    Each contact is embedded as the rectangle segment × [0, depth] of the prisms along y.
    """
    items = list(polygons.items()) if isinstance(polygons, Mapping) else list(polygons)
    polys = [(name, _ccw(p)) for name, p in items]
    allpts = np.vstack([p for _, p in polys])
    diag = float(np.linalg.norm(np.append(allpts.max(axis=0) - allpts.min(axis=0), depth)))
    tol = rel_tol * diag if tol is None else tol
    report_gap = max(REPORT_REL_GAP * diag, 10 * tol)
    cos_tol = math.cos(math.radians(angle_tol_deg))
    rep = ContactReport(tolerance=tol, length_scale=diag)
    for i, (na, pa) in enumerate(polys):
        for nb, pb in polys[i + 1:]:
            if np.any(pa.min(0) > pb.max(0) + report_gap) or np.any(pb.min(0) > pa.max(0) + report_gap):
                continue
            for ia in range(len(pa)):
                a0, a1 = pa[ia], pa[(ia + 1) % len(pa)]
                la = np.linalg.norm(a1 - a0)
                ta = (a1 - a0) / la
                n_a = np.array([ta[1], -ta[0]])
                for ib in range(len(pb)):
                    b0, b1 = pb[ib], pb[(ib + 1) % len(pb)]
                    tb = (b1 - b0) / np.linalg.norm(b1 - b0)
                    if ta @ tb > -cos_tol:
                        continue
                    s = sorted(((b0 - a0) @ ta, (b1 - a0) @ ta))
                    s0, s1 = max(0.0, s[0]), min(la, s[1])
                    if s1 - s0 <= tol:
                        continue
                    gaps = [(b0 - a0) @ n_a, (b1 - a0) @ n_a]
                    gap = max(gaps, key=abs)
                    fa, fb = f"Edge{ia + 1}", f"Edge{ib + 1}"
                    if abs(gap) > report_gap:
                        continue
                    if abs(gap) > tol:
                        what = "apart" if gap > 0 else "overlapping"
                        rep.skipped.append(SkippedContact(na, nb, fa, fb, f"parallel edges {abs(gap):.3g} {what} "
                                                          f"(tolerance {tol:.3g})"))
                        continue
                    seg = np.array([a0 + s0 * ta, a0 + s1 * ta])
                    pts = np.vstack([embed_2d(seg, 0.0), embed_2d(seg[::-1], depth)])
                    n3 = embed_2d(n_a)[0]
                    rep.contacts.append(Contact(na, nb, pts, np.tile(n3, (4, 1)), float((s1 - s0) * depth),
                                                embed_2d(seg.mean(axis=0), depth / 2)[0], "planar", fa, fb))
    return rep


# ----------------------------------------------------------------------------------------------
# OCP shapes


def _overlap(box_a, box_b, margin) -> bool:
    return not (np.any(box_a[0] > box_b[1] + margin) or np.any(box_b[0] > box_a[1] + margin))


@dataclass
class _FaceInfo:
    face: object
    name: str
    box: tuple
    plane: tuple | None
    prism_axis: np.ndarray | None = None  # as find_contacts': how a swept face's normals are sampled
    _normals: np.ndarray | None = None
    _area: float | None = None

    @property
    def area(self) -> float:
        """The face's area, on demand: only faces that may be one face in both shapes need it
        (OCC integrates B-spline faces: 0.87 s for a designed 14-brick tower's 586 faces)."""
        if self._area is None:
            self._area = S.area_centroid(self.face)[0]
        return self._area

    def normals(self) -> np.ndarray:
        """Outward normals sampled over the face (its plane's one normal for a planar face)."""
        if self._normals is None:
            from . import _occ_contacts as occ

            self._normals = (self.plane[1][None, :] if self.plane is not None
                             else occ.normal_samples(self.face, axis=self.prism_axis))
        return self._normals


def _identical(fa: _FaceInfo, fb: _FaceInfo, tol: float) -> bool:
    """The same face in two B-reps that do not share it (``IsSame`` fails): equal areas and boxes,
    and A's points on B's face with opposite normals (:func:`_occ_contacts.same_face`)."""
    from . import _occ_contacts as occ

    if max(np.max(np.abs(fa.box[0] - fb.box[0])), np.max(np.abs(fa.box[1] - fb.box[1]))) > tol:
        return False
    if abs(fa.area - fb.area) > 1e-9 * max(fa.area, fb.area):
        return False
    return occ.same_face(fa.face, fb.face, tol)


#: a pair with a curved face whose sampled normals are nowhere within 60° of opposite cannot be
#: in area contact (opposite within ANGLE_TOL_DEG): rejected before any projection. Between two
#: samples of the 17 × 17 grid a normal would have to turn by ~59° for that to miss a contact.
OPPOSITE_PREFILTER = 0.5


def _face_infos(shape, prism_axis=None) -> list[_FaceInfo]:
    out = []
    for k, f in enumerate(S.faces(shape)):
        out.append(_FaceInfo(f, f"Face{k + 1}", S.bounding_box(f), S.face_plane(f), prism_axis))
    return out


def find_contacts(shapes: Sequence[tuple[str, object]], tol: float | None = None, rel_tol: float = REL_TOL,
                  angle_tol_deg: float = ANGLE_TOL_DEG, samples: int = 200, min_area: float | None = None,
                  workers: int = 1, heartbeat=None, heartbeat_s: float = 0.25, prism_axis=None) -> ContactReport:
    """Contacts between every pair of ``(name, shape)`` (OCP shapes in world coordinates).

    Planar face pairs: opposite normals within ``angle_tol_deg``, plane distance within ``tol``,
    common region (a fuzzy Boolean common of the faces) larger than ``min_area``. Pairs with a
    curved face: points sampled on A's face that lie on B's face within ``tol`` with opposite
    normals; about ``samples`` of them are kept (Theorem 3.2).

    ``workers`` > 1: the pairs in that many forked processes (each pair's contacts depend on that
    pair alone, and they are gathered in pair order, so the report is the serial one).
    ``heartbeat()``, if given, is called about every ``heartbeat_s`` while they run (between
    pairs when serial), so that a GUI stays responsive; what it raises ends the search, the
    processes terminated. ``prism_axis``: the shapes are prisms of one thickness along it (a planar
    assembly): curved faces swept along it are sampled along their profile
    (:func:`_occ_contacts.curved_contact`).
    """
    if not shapes:
        return ContactReport()
    boxes = [S.bounding_box(s) for _, s in shapes]
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    diag = float(np.linalg.norm(hi - lo))
    tol = rel_tol * diag if tol is None else tol
    min_area = (10 * tol) ** 2 if min_area is None else min_area
    report_gap = max(REPORT_REL_GAP * diag, 10 * tol)
    rep = ContactReport(tolerance=tol, length_scale=diag)
    pairs = [(i, j) for i in range(len(shapes)) for j in range(i + 1, len(shapes))
             if _overlap(boxes[i], boxes[j], report_gap)]
    finder = _PairContacts(shapes, tol, math.cos(math.radians(angle_tol_deg)), samples, min_area, diag, report_gap,
                           prism_axis)
    if workers > 1 and len(pairs) > 1:
        import multiprocessing as mp

        global _FORKED
        _FORKED = finder
        try:
            with mp.get_context("fork").Pool(min(workers, len(pairs))) as pool:  # terminated on exit
                running = pool.map_async(_pair_contacts_forked, pairs, chunksize=1)
                while not running.ready():
                    running.wait(heartbeat_s if heartbeat is not None else None)
                    if heartbeat is not None and not running.ready():
                        heartbeat()
                found = running.get()
        finally:
            _FORKED = None
    else:
        found, last = [], time.monotonic()
        for i, j in pairs:
            found.append(finder(i, j))
            if heartbeat is not None and time.monotonic() - last >= heartbeat_s:
                heartbeat()
                last = time.monotonic()
    for contacts, skipped in found:
        rep.contacts.extend(contacts)
        rep.skipped.extend(skipped)
    return rep


class _PairContacts:
    """The contacts of one pair of shapes (``finder(i, j)`` → (contacts, skipped)), each shape's
    face list made once."""

    def __init__(self, shapes, tol, cos_tol, samples, min_area, diag, report_gap, prism_axis=None):
        self.shapes, self.tol, self.cos_tol, self.samples = shapes, tol, cos_tol, samples
        self.min_area, self.diag, self.report_gap, self.prism_axis = min_area, diag, report_gap, prism_axis
        self.infos: dict[int, list[_FaceInfo]] = {}

    def faces(self, k: int) -> list[_FaceInfo]:
        if k not in self.infos:
            self.infos[k] = _face_infos(self.shapes[k][1], self.prism_axis)
        return self.infos[k]

    def __call__(self, i: int, j: int):
        from . import _occ_contacts as occ

        (na, _), (nb, _) = self.shapes[i], self.shapes[j]
        tol, gap = self.tol, self.report_gap
        fa_list, fb_list = self.faces(i), self.faces(j)
        contacts, skipped = [], []
        # a face the two shapes share (both pieces of a split keep the cut face) is their whole
        # contact there: no other face of the other shape can overlap it in area
        same = {(ka, kb) for ka, fa in enumerate(fa_list) for kb, fb in enumerate(fb_list)
                if fa.face.IsSame(fb.face) or _identical(fa, fb, tol)}
        taken_a, taken_b = {ka for ka, _ in same}, {kb for _, kb in same}
        for ka, fa in enumerate(fa_list):
            for kb, fb in enumerate(fb_list):
                if not _overlap(fa.box, fb.box, gap):
                    continue
                if fa.plane is not None and fb.plane is not None:
                    if fa.plane[1] @ fb.plane[1] > -self.cos_tol:
                        continue
                    res = occ.planar_contact(fa, fb, tol, gap, self.min_area)
                else:
                    shared = (ka, kb) in same
                    if not shared and (ka in taken_a or kb in taken_b):
                        continue
                    if not _overlap(fa.box, fb.box, tol):
                        continue
                    if not shared and -np.min(fa.normals() @ fb.normals().T) < OPPOSITE_PREFILTER:
                        continue
                    res = occ.curved_contact(fa, fb, tol, self.cos_tol, self.samples, self.min_area, self.diag,
                                             shared, self.prism_axis)
                if res is None:
                    continue
                if isinstance(res, str):
                    skipped.append(SkippedContact(na, nb, fa.name, fb.name, res))
                else:
                    pts, nrm, area, centroid, kind = res
                    contacts.append(Contact(na, nb, pts, nrm, area, centroid, kind, fa.name, fb.name))
        return contacts, skipped


_FORKED: _PairContacts | None = None  # the finder a forked worker runs


def _pair_contacts_forked(pair):
    from .. import occ

    occ.PARALLEL = False  # OCC's thread pool does not survive the fork (see occ.PARALLEL)
    return _FORKED(*pair)


def hull_polygon(points, normal) -> np.ndarray:
    """Vertices of the convex hull of coplanar ``points``, counter-clockwise about ``normal``."""
    pts = np.asarray(points, float)
    t1, t2 = S.plane_basis(normal)
    uv = np.column_stack([pts @ t1, pts @ t2])
    try:
        hull = ConvexHull(uv)
    except QhullError:
        return pts[:0]
    return pts[hull.vertices]
