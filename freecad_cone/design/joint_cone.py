"""Motion cones of realised cone joints (MOCCA §3, Theorem 3.2, used by §6.3).

The joint curve/surface is sampled on a regular parameter grid (``motion.cones.sample_parametric_joint``)
with the profile's exact normals (from the spline's exact derivatives, :mod:`.profiles`); the
generalised normals n = [n̂; (r̂ − ref)/scale × n̂] (Eq. 1) of the samples give the rigid motion
cone V = Ñ* of part B (the +u side) relative to part A, and the normals alone its translational
part T(V) (Eq. 11), whose largest circular cone is the joint's disassembly cone.

By Theorem 3.2 the sampled cone contains the exact one: sampled half-angles are ≥ the exact ones.
For a planar joint the exact translational cone is the angular interval of directions within 90°
of every normal, so with y' ∈ [s_min, s_max] (exact, :meth:`PlanarProfile.slope_range`)

    half-angle = 90° − (atan s_max − atan s_min) / 2,   axis at −(atan s_max + atan s_min)/2 from u.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..motion.cones import (
    SAMPLES_2D,
    SAMPLES_3D,
    CircularCone,
    MotionCone,
    generalized_normals,
    largest_circular_cone,
    planar_generalized_normals,
    sample_parametric_joint,
)
from ..motion.contacts import Contact
from .profiles import BicubicPatch, PlanarProfile


@dataclass
class JointCone:
    """Sampled joint: points/normals (world, normals from A into B), rigid motion cone, disassembly cone."""

    points: np.ndarray
    normals: np.ndarray
    motion_cone: MotionCone  # rows: generalised normals (k, 3) planar or (k, 6)
    translational: CircularCone  # largest circular cone of removal translations of B
    planar_basis: tuple | None = None

    @property
    def half_angle_deg(self) -> float:
        return self.translational.half_angle_deg

    def translation_normals(self) -> np.ndarray:
        if self.planar_basis is None:
            return self.normals
        e1, e2, _ = self.planar_basis
        return np.column_stack([self.normals @ e1, self.normals @ e2])

    def admits(self, direction, alpha_deg: float, tol: float = 1e-12) -> bool:
        """K(d, α) ⊆ T(V): every sampled normal has n̂·d ≥ sin α (|d| = 1; planar: d in the plane)."""
        d = np.asarray(direction, float)
        if self.planar_basis is not None and d.shape[-1] == 3:
            e1, e2, _ = self.planar_basis
            d = np.array([d @ e1, d @ e2])
        d = d / np.linalg.norm(d)
        return bool(np.min(self.translation_normals() @ d) >= math.sin(math.radians(alpha_deg)) - tol)

    def to_contact(self, part_a: str, part_b: str, area: float = 0.0) -> Contact:
        """The joint as a curved :class:`motion.contacts.Contact` for the equilibrium/assembly engine."""
        return Contact(part_a, part_b, self.points.copy(), self.normals.copy(), float(area),
                       self.points.mean(axis=0), kind="curved")


def planar_joint_cone(profile: PlanarProfile, n_samples: int = SAMPLES_2D, ref=None, scale: float | None = None,
                      basis=None) -> JointCone:
    """Sampled motion cone of a planar joint in the plane ``basis`` = (e1, e2, e3) (default the joint frame).

    ``ref``/``scale`` are the moment reference point and length scale (default p1 and the span).
    """
    fr = profile.frame
    basis = basis or (fr.ex, fr.ey, fr.ez)
    ref = fr.origin if ref is None else ref
    scale = profile.a if scale is None else scale

    def curve(x):
        return profile.point(x), profile.normal(x)

    pts, nrm = sample_parametric_joint(curve, n_samples, u_range=(0.0, profile.a))
    rows = planar_generalized_normals(pts, nrm, basis, ref, scale)
    e1, e2, _ = basis
    cone = largest_circular_cone(np.column_stack([nrm @ e1, nrm @ e2]))
    return JointCone(pts, nrm, MotionCone(rows), cone, tuple(np.asarray(e, float) for e in basis))


def patch_joint_cone(patch: BicubicPatch, n_samples: int = SAMPLES_3D, ref=None, scale: float | None = None,
                     flat_points=None) -> JointCone:
    """Sampled 6D motion cone of a 3D patch joint; ``flat_points`` (e.g. the contact polygon's vertices)
    add the surrounding planar contact (normal u) where the patch does not cover the contact."""
    ref = patch.origin + 0.5 * (patch.l1 * patch.e1 + patch.l2 * patch.e2) if ref is None else ref
    scale = math.hypot(patch.l1, patch.l2) if scale is None else scale

    def surface(s, t):
        return patch.point(s, t)[0], patch.normal(s, t)[0]

    pts, nrm = sample_parametric_joint(surface, n_samples, (0.0, 1.0), (0.0, 1.0))
    if flat_points is not None and len(flat_points):
        fp = np.atleast_2d(np.asarray(flat_points, float))
        pts = np.vstack([pts, fp])
        nrm = np.vstack([nrm, np.tile(patch.plane_normal, (len(fp), 1))])
    rows = generalized_normals(pts, nrm, ref, scale)
    return JointCone(pts, nrm, MotionCone(rows), largest_circular_cone(nrm))


def planar_exact_cone(profile: PlanarProfile) -> tuple[float, np.ndarray]:
    """Exact (half-angle in degrees, world axis) of the planar joint's translational cone (docstring)."""
    lo, hi = profile.slope_range()
    half = 90.0 - math.degrees(math.atan(hi) - math.atan(lo)) / 2.0
    phi = -(math.atan(hi) + math.atan(lo)) / 2.0  # from ey towards ex
    fr = profile.frame
    return half, math.cos(phi) * fr.ey + math.sin(phi) * fr.ex


def patch_exact_half_angle(patch: BicubicPatch, n: int = 801) -> float:
    """Half-angle 90° − atan(max |∇z|) of a patch whose normals are symmetric about u (e.g. n-type);
    then the largest cone's axis is u and the steepest normal bounds it. ``max |∇z|`` on an n × n grid."""
    return 90.0 - math.degrees(math.atan(patch.max_slope(n)))
