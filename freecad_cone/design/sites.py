"""Joint sites: the planar contacts that become cone joints, oriented by the assembly sequence (MOCCA §6.2).

A site joins an earlier part A (fixed while B is inserted; grounded parts come first) and a
later part B; its normal points from A into B, so the site's motion cones describe B's motion
relative to A — the edge "from P_j to P_i" of the paper's directed parts-graph. Contacts that
cannot carry a joint (curved already, too small, between two grounded parts) are kept as they
are and reported with the reason.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..motion.contacts import Contact
from ..motion.shapes import plane_basis
from ..motion.structure import Structure

MIN_SPAN_FRACTION = 0.02  # of the model's length scale: shorter contacts get no joint


@dataclass
class JointSite:
    index: int
    part_a: str
    part_b: str
    contact: Contact  # oriented A -> B
    normal: np.ndarray
    centre: np.ndarray
    tangents: list[np.ndarray]  # one in-plane tangent (planar) or two (3D), orthonormal with the normal
    corners: np.ndarray  # segment ends (planar, at mid-depth) or polygon vertices (3D)
    extents: list[tuple[float, float]] = field(default_factory=list)  # (min, max) along each tangent
    # the contacts the two parts have in all, joints or not: with more than one (Fig. 8) a joint
    # surface extended beyond its contact runs into the others, so the joint is built over its contact
    pair_contacts: int = 1

    @property
    def span(self) -> float:
        return float(min(hi - lo for lo, hi in self.extents))

    def to_dict(self) -> dict:
        return {"index": self.index, "parts": [self.part_a, self.part_b],
                "normal": [float(v) for v in self.normal], "centre": [float(v) for v in self.centre],
                "span": self.span}


@dataclass
class SiteReport:
    sites: list[JointSite]
    kept: list[tuple[Contact, str]]  # planar/curved contacts left as they are, with the reason


def sequence_rank(structure: Structure, sequence: Sequence[str]) -> dict[str, int]:
    """Grounded parts first (rank −1), then the sequence."""
    rank = {n: k for k, n in enumerate(sequence)}
    for b in structure.bodies:
        if b.grounded:
            rank[b.name] = -1
    return rank


def find_sites(structure: Structure, sequence: Sequence[str], planar: bool,
               min_span_fraction: float = MIN_SPAN_FRACTION) -> SiteReport:
    rank = sequence_rank(structure, sequence)
    sites, kept = [], []
    min_span = min_span_fraction * structure.length_scale
    pairs = Counter(frozenset((c.part_a, c.part_b)) for c in structure.contacts)
    for c in structure.contacts:
        ra, rb = rank[c.part_a], rank[c.part_b]
        if ra == rb == -1:
            kept.append((c, "between two grounded parts"))
            continue
        oriented = c if ra < rb else c.reversed()
        if c.kind != "planar":
            kept.append((oriented, "curved contact: kept as it is"))
            continue
        n = oriented.normal
        centre = np.asarray(oriented.centroid, float)
        if planar:
            e3 = np.asarray(structure.prism_axis, float)
            tangents = [np.cross(e3, n)]
            tangents[0] /= np.linalg.norm(tangents[0])
        else:
            tangents = list(plane_basis(n))
        rel = np.asarray(oriented.points, float) - centre
        extents = [(float(np.min(rel @ t)), float(np.max(rel @ t))) for t in tangents]
        if planar:
            corners = np.array([centre + extents[0][0] * tangents[0], centre + extents[0][1] * tangents[0]])
        else:
            corners = np.asarray(oriented.points, float)
        site = JointSite(len(sites), oriented.part_a, oriented.part_b, oriented, n, centre, tangents, corners, extents,
                         pairs[frozenset((c.part_a, c.part_b))])
        if site.span < min_span:
            kept.append((oriented, f"contact {site.span:.3g} mm wide: too small for a joint (< {min_span:.3g} mm)"))
            continue
        sites.append(site)
    return SiteReport(sites, kept)
