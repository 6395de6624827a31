"""Parametric cone-joint geometry (MOCCA §5.1, Fig. 6, 7, 9). Pure numpy/scipy: no FreeCAD, no OCC.

Planar joints (parts are prisms along an axis e3). A contact is the segment p1 p2. The local frame
(Fig. 7) has its origin at p1, ``ey`` = the principal direction u (part B, the one on the +u side,
is removable along +u), ``ex`` ⊥ u in the plane with (p2 − p1)·ex > 0 and ``ez`` = ex × ey = ±e3.
In it p2 = (a, b). The joint curve is a height field along u over x ∈ [0, a]:

    y(x) = (b / a)·x + g(x),

the chord p1 p2 plus an offset g, the cubic spline through (0, 0), the control points q_k and
(a, 0) — natural (g'' = 0 at both ends) or clamped (g' = 0: the joint meets the rest of the
contact line tangentially, so the split tool can continue along that line; the design uses it):

* n-type, params (w1, h, w2): q = (w1, 0), ((w1 + a − w2)/2, h), (a − w2, 0) — a bump of height h
  (h > 0: a tenon of part A entering part B; h < 0 the reverse);
* z-type, params (w1, h1, h2, w2): with s = (a − w1 − w2)/3, q = (w1, 0), (w1 + s, h1),
  (w1 + 2s, −h2), (a − w2, 0) — two opposite n-type bumps;
* s-type (our extension, not the paper's), params (h1, …, h5): q = (k·a/6, h_k), k = 1…5 — a
  free spline over evenly spaced nodes, for a joint neither of the paper's families can make carry
  its load (docs/design.md, "Free-form joints"). The realiser gives it hooked ends (below).

The spline is evaluated from its per-interval cubic coefficients (:class:`CubicPieces`) and
converted on demand into a scipy B-spline (knots, coefficients), which converts exactly into an
OCC B-spline (see :mod:`.solids`); its derivatives are exact (piecewise polynomials). Because the
offset is linear in the heights for fixed widths, g = Σ h_k φ_k(x), and the exact height range
(including the natural spline's overshoot below 0 next to the bumps) gives exact height limits.

3D n-type joint (Fig. 9): over a rectangle l1 × l2 inscribed in the contact polygon, the unique
bicubic polynomial interpolating a 4 × 4 grid of heights (at 0, l/3, 2l/3, l in both directions;
the middle four h, the others 0) — a single Bézier patch whose control net is obtained by
inverting the Bernstein collocation matrix; outside the rectangle the contact stays planar. With
those heights the patch is h·(81/4)·s(1−s)·t(1−t) (s, t ∈ [0, 1]), zero on the rectangle's boundary.

3D z-type joint (our extension; the paper builds 3D n-type joints only): the same 4 × 4 grid with
the middle row s = 1/3 at h1 and s = 2/3 at −h2 (``axis`` 0; axis 1 the same along t): the 2D
z-type's two opposite bumps across the rectangle, ridge and valley running along the other side.
It is φ(s)·(9/2)·t(1−t) with φ the cubic through (0, 0), (1/3, h1), (2/3, −h2), (1, 0): still one
Bézier patch, zero on the boundary, so it is built and split exactly like the n-type.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline
from scipy.optimize import minimize

N_TYPE = "n"
Z_TYPE = "z"
S_TYPE = "s"
S_NODES = 5  # the s-type's interior nodes
PARAM_NAMES = {N_TYPE: ("w1", "h", "w2"), Z_TYPE: ("w1", "h1", "h2", "w2"),
               S_TYPE: tuple(f"h{k + 1}" for k in range(S_NODES))}


def _cross(a, b) -> np.ndarray:
    """a × b of two 3-vectors (np.cross costs ~10 µs per call; the realiser calls this ~10⁵ times)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    if n < 1e-15:
        raise ValueError("zero vector")
    return v / n


@dataclass(frozen=True)
class PlanarFrame:
    """Local frame of a planar joint (Fig. 7): origin p1, ey = u, ex ⊥ u towards p2, ez = ex × ey."""

    origin: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    ez: np.ndarray

    @classmethod
    def from_contact(cls, p1, p2, u, prism_axis) -> PlanarFrame:
        return ContactFrames(p1, p2, prism_axis).frame(u)

    def to_local(self, p) -> np.ndarray:
        q = np.asarray(p, float) - self.origin
        return np.stack([q @ self.ex, q @ self.ey, q @ self.ez], axis=-1)

    def to_world(self, x, y, z=0.0) -> np.ndarray:
        x, y, z = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float), np.asarray(z, float))
        return self.origin + x[..., None] * self.ex + y[..., None] * self.ey + z[..., None] * self.ez


class ContactFrames:
    """:meth:`PlanarFrame.from_contact` and :meth:`PlanarProfile.from_contact` for one contact
    and many principal directions u, what depends on the contact alone worked out once (the
    realiser builds ~10³ profiles per contact; the same arithmetic, so the same frames)."""

    def __init__(self, p1, p2, prism_axis):
        self.p1, p2 = np.asarray(p1, float), np.asarray(p2, float)
        self.e3 = _unit(prism_axis)
        self.d = p2 - self.p1
        self.length = np.linalg.norm(self.d)
        self.in_plane = not abs(self.d @ self.e3) > 1e-9 * max(1.0, self.length)

    def frame(self, u) -> PlanarFrame:
        e3, ey, d = self.e3, _unit(u), self.d
        if abs(ey @ e3) > 1e-9 or not self.in_plane:
            raise ValueError("u and the contact must lie in the plane normal to the prism axis")
        ez = e3 if _cross(ey, e3) @ d > 0 else -e3
        ex = _cross(ey, ez)
        if d @ ex <= 1e-9 * self.length:
            raise ValueError("the principal direction u is parallel to the contact: no height field")
        return PlanarFrame(self.p1, ex, ey, ez)

    def profile(self, u, kind: str, params, ends: str = "natural", end_slopes=(0.0, 0.0)) -> PlanarProfile:
        fr = self.frame(u)
        return PlanarProfile(fr, float(self.d @ fr.ex), float(self.d @ fr.ey), kind, params, ends, end_slopes)


def control_points(kind: str, params, a: float) -> tuple[np.ndarray, np.ndarray]:
    """Interpolation abscissae and offsets (p1, q_1.., p2) of an n- or z-type profile of span a."""
    p = [float(v) for v in params]
    if kind == N_TYPE:
        w1, h, w2 = p
        xs = [0.0, w1, 0.5 * (w1 + a - w2), a - w2, a]
        hs = [0.0, 0.0, h, 0.0, 0.0]
    elif kind == Z_TYPE:
        w1, h1, h2, w2 = p
        s = (a - w1 - w2) / 3.0
        xs = [0.0, w1, w1 + s, w1 + 2 * s, a - w2, a]
        hs = [0.0, 0.0, h1, -h2, 0.0, 0.0]
    elif kind == S_TYPE:
        if len(p) != S_NODES:
            raise ValueError(f"s-type takes {S_NODES} heights")
        xs = [a * k / (S_NODES + 1) for k in range(S_NODES + 2)]
        hs = [0.0, *p, 0.0]
    else:
        raise ValueError(f"unknown joint type {kind!r}")
    if any(x1 - x0 <= 1e-12 * a for x0, x1 in zip(xs, xs[1:])):
        raise ValueError(f"control points not strictly increasing: {xs} (widths out of bounds)")
    return np.array(xs), np.array(hs)


def _quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of a t² + b t + c (numerically stable form)."""
    if a == 0:
        return [-c / b] if b != 0 else []
    disc = b * b - 4 * a * c
    if disc < 0:
        return []
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    return [q / a] + ([c / q] if q != 0 else [])


class CubicPieces:
    """The cubic interpolating spline through a few points (x_i, y_i), natural (y'' = 0) or clamped
    (y' = ``slopes`` at the two ends, 0 by default) at both ends, as per-interval coefficients
    y = c0 + c1 t + c2 t² + c3 t³, t = x − x_i.

    It is the spline ``make_interp_spline(x, y, k=3, bc_type=ends)`` builds (tested to agree to
    1e-12 relative; 4e-14 seen), written out because the realiser builds ~10⁴ of them per joint:
    scipy takes ~0.17 ms to build one and find its extremes (Python overhead on 5 points), this
    ~13 µs. The exact extremes come from the roots of each piece's derivative in closed form.
    The coefficients are kept as plain floats (``_c``, ``_h``: the extremes loop over them) and
    as an array (``c``: vectorised evaluation).
    """

    def __init__(self, x, y, ends: str = "natural", slopes=(0.0, 0.0)):
        # plain floats and the Thomas algorithm: for 5–6 points numpy's per-call cost dominates
        x, y = [float(v) for v in x], [float(v) for v in y]
        n = len(x) - 1
        h = [x[i + 1] - x[i] for i in range(n)]
        dy = [(y[i + 1] - y[i]) / h[i] for i in range(n)]
        # tridiagonal system in the second derivatives M: sub, diag, sup, rhs
        sub, diag, sup, rhs = [0.0] * (n + 1), [1.0] * (n + 1), [0.0] * (n + 1), [0.0] * (n + 1)
        for i in range(1, n):
            sub[i], diag[i], sup[i] = h[i - 1], 2 * (h[i - 1] + h[i]), h[i]
            rhs[i] = 6 * (dy[i] - dy[i - 1])
        if ends == "clamped":  # y'(x_0) = s0, y'(x_n) = s1
            s0, s1 = float(slopes[0]), float(slopes[1])
            diag[0], sup[0], rhs[0] = 2 * h[0], h[0], 6 * (dy[0] - s0)
            sub[n], diag[n], rhs[n] = h[-1], 2 * h[-1], 6 * (s1 - dy[-1])
        elif ends != "natural":
            raise ValueError(f"unknown end condition {ends!r}")
        for i in range(1, n + 1):  # no pivoting needed: the matrix is diagonally dominant
            w = sub[i] / diag[i - 1]
            diag[i] -= w * sup[i - 1]
            rhs[i] -= w * rhs[i - 1]
        mm = [0.0] * (n + 1)
        mm[n] = rhs[n] / diag[n]
        for i in range(n - 1, -1, -1):
            mm[i] = (rhs[i] - sup[i] * mm[i + 1]) / diag[i]
        self.x = np.array(x)
        self._c = [(y[i], dy[i] - h[i] * (2 * mm[i] + mm[i + 1]) / 6, mm[i] / 2, (mm[i + 1] - mm[i]) / (6 * h[i]))
                   for i in range(n)]
        self._h = h
        self.c = np.array(self._c)  # (n, 4)

    def _piece(self, xq):
        xq = np.asarray(xq, float)
        i = np.minimum(np.maximum(np.searchsorted(self.x, xq, side="right") - 1, 0), len(self.c) - 1)
        return i, xq - self.x[i]

    def __call__(self, xq, nu: int = 0):
        i, t = self._piece(xq)
        c0, c1, c2, c3 = np.moveaxis(self.c[i], -1, 0)
        return self._eval(c0, c1, c2, c3, t, nu)

    def values_and_slopes(self, xq) -> tuple[np.ndarray, np.ndarray]:
        """y and y' at xq (one piece lookup for both)."""
        i, t = self._piece(xq)
        c0, c1, c2, c3 = self.c[i].T if t.ndim == 1 else np.moveaxis(self.c[i], -1, 0)
        return self._eval(c0, c1, c2, c3, t, 0), self._eval(c0, c1, c2, c3, t, 1)

    @staticmethod
    def _eval(c0, c1, c2, c3, t, nu):
        if nu == 0:
            return c0 + t * (c1 + t * (c2 + t * c3))
        if nu == 1:
            return c1 + t * (2 * c2 + 3 * t * c3)
        if nu == 2:
            return 2 * c2 + 6 * t * c3
        if nu == 3:
            return 6 * c3 + 0 * t
        raise ValueError("nu must be 0..3")

    def extremes(self, nu: int = 0) -> tuple[float, float]:
        """Exact (min, max) of the nu-th derivative (0 or 1) over [x_0, x_n]."""
        if nu not in (0, 1):
            raise ValueError("nu must be 0 or 1")
        vals = []
        for (c0, c1, c2, c3), h in zip(self._c, self._h):
            if nu == 0:  # the piece at its ends and where c1 + 2 c2 t + 3 c3 t² = 0
                ts = [0.0, h] + _quadratic_roots(3 * c3, 2 * c2, c1)
                vals += [c0 + t * (c1 + t * (c2 + t * c3)) for t in ts if 0.0 <= t <= h]
            else:  # y' at its ends and where y'' = 2 c2 + 6 c3 t = 0
                ts = [0.0, h] + ([-c2 / (3 * c3)] if c3 != 0 else [])
                vals += [c1 + t * (2 * c2 + 3 * t * c3) for t in ts if 0.0 <= t <= h]
        return min(vals), max(vals)

    def integral(self) -> float:
        h = np.diff(self.x)
        c0, c1, c2, c3 = self.c.T
        return float(np.sum(h * (c0 + h * (c1 / 2 + h * (c2 / 3 + h * c3 / 4)))))


@dataclass
class PlanarProfile:
    """An n- or z-type cubic-spline joint curve of a planar contact (module docstring)."""

    frame: PlanarFrame
    a: float  # span along ex
    b: float  # rise of p2 along u
    kind: str
    params: tuple
    ends: str = "natural"  # "natural" | "clamped"
    #: clamped ends: the offset's slopes g'(0), g'(a) (0: the profile meets the contact line
    #: tangentially; else it turns off it at a kink, a hook at the contact's end)
    end_slopes: tuple = (0.0, 0.0)

    def __post_init__(self):
        self.params = tuple(float(v) for v in self.params)
        self.end_slopes = tuple(float(v) for v in self.end_slopes)
        if self.ends == "natural" and any(self.end_slopes):
            raise ValueError("end slopes need clamped ends")
        if len(self.params) != len(PARAM_NAMES[self.kind]):
            raise ValueError(f"{self.kind}-type takes {PARAM_NAMES[self.kind]}")
        if self.ends not in ("natural", "clamped"):
            raise ValueError(f"unknown end condition {self.ends!r}")
        self.nodes = control_points(self.kind, self.params, self.a)  # interpolation abscissae, offsets
        self.pieces = CubicPieces(*self.nodes, ends=self.ends, slopes=self.end_slopes)

    @property
    def hooked(self) -> bool:
        """Its ends turn off the contact line (a kink there)."""
        return any(self.end_slopes)

    @cached_property
    def spline(self) -> BSpline:
        """The offset g as a scipy B-spline (for the exact conversion to OCC)."""
        bc = ([(1, self.end_slopes[0])], [(1, self.end_slopes[1])]) if self.hooked else self.ends
        return make_interp_spline(*self.nodes, k=3, bc_type=bc)

    @classmethod
    def from_contact(cls, p1, p2, u, prism_axis, kind: str, params, ends: str = "natural",
                     end_slopes=(0.0, 0.0)) -> PlanarProfile:
        return ContactFrames(p1, p2, prism_axis).profile(u, kind, params, ends, end_slopes)

    # --- the curve in the local frame -------------------------------------------------------
    @property
    def chord_slope(self) -> float:
        return self.b / self.a

    def offset(self, x, nu: int = 0):
        return self.pieces(x, nu)

    def height(self, x):
        """y(x) along u, from p1."""
        return self.chord_slope * np.asarray(x, float) + self.pieces(x)

    def slope(self, x):
        return self.chord_slope + self.pieces(x, 1)

    def curvature_term(self, x):
        return self.pieces(x, 2)

    def min_bend_radius(self, samples: int = 4001) -> float:
        """The smallest radius of curvature along the profile (mm; inf if straight), on a dense
        grid: the end mill that cuts either part's side of the joint must fit it."""
        xs = np.linspace(0.0, self.a, samples)
        kappa = np.abs(self.curvature_term(xs)) / (1.0 + self.slope(xs) ** 2) ** 1.5
        top = float(np.max(kappa))
        return math.inf if top <= 0.0 else 1.0 / top

    def offset_range(self) -> tuple[float, float]:
        """Exact (min, max) of the offset g over [0, a]."""
        return self.pieces.extremes()

    def slope_range(self) -> tuple[float, float]:
        """Exact (min, max) of y'(x) over [0, a] (y'' is piecewise linear: extremes at knots or its zeros)."""
        lo, hi = self.pieces.extremes(1)
        return lo + self.chord_slope, hi + self.chord_slope

    # --- in the world -------------------------------------------------------------------------
    def point(self, x, z=0.0) -> np.ndarray:
        return self.frame.to_world(x, self.height(x), z)

    def normal(self, x) -> np.ndarray:
        """Unit normal from part A (−u side) into part B (+u side): (−y', 1) in (ex, ey)."""
        s = np.asarray(self.slope(x), float)
        n = -s[..., None] * self.frame.ex + self.frame.ey
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def tangent(self, x) -> np.ndarray:
        s = np.asarray(self.slope(x), float)
        t = self.frame.ex + s[..., None] * self.frame.ey
        return t / np.linalg.norm(t, axis=-1, keepdims=True)

    def sample(self, n: int = 50, z=0.0) -> tuple[np.ndarray, np.ndarray]:
        return self.sample_at(np.linspace(0.0, self.a, n), z)

    def sample_at(self, xs, z=0.0) -> tuple[np.ndarray, np.ndarray]:
        """(points, unit normals) at the abscissae xs: :meth:`point` and :meth:`normal` in one pass."""
        xs = np.asarray(xs, float)
        g, dg = self.pieces.values_and_slopes(xs)
        fr = self.frame
        y, s = self.chord_slope * xs + g, self.chord_slope + dg
        pts = fr.origin + np.outer(xs, fr.ex) + np.outer(y, fr.ey) + np.multiply.outer(z, fr.ez)
        nrm = (np.outer(-s, fr.ex) + fr.ey) / np.sqrt(1.0 + s * s)[:, None]
        return pts, nrm

    def length(self) -> float:
        """Arc length ∫ √(1 + y'²) dx (Gauss-Legendre per spline piece, exact to ~1e-13)."""
        g, w = np.polynomial.legendre.leggauss(24)
        br = self.pieces.x
        tot = 0.0
        for x0, x1 in zip(br[:-1], br[1:]):
            xm, xr = 0.5 * (x0 + x1), 0.5 * (x1 - x0)
            tot += xr * float(w @ np.sqrt(1 + self.slope(xm + xr * g) ** 2))
        return tot

    def area_between_chord(self) -> float:
        """∫ g dx: area between the joint curve and the chord (exact). Part A gains it, B loses it."""
        return self.pieces.integral()


# --- bounds that keep the parts sound -----------------------------------------------------------

def unit_height_offsets(kind: str, widths, a: float) -> list[tuple[float, float]]:
    """Exact (min, max) of the offset per unit height of each height parameter (others 0).

    n-type: one entry (h); z-type: two entries (h1, h2). Used for exact height limits.
    """
    if kind == N_TYPE:
        w1, w2 = widths
        trials = [(w1, 1.0, w2)]
    else:
        w1, w2 = widths
        trials = [(w1, 1.0, 0.0, w2), (w1, 0.0, 1.0, w2)]
    out = []
    for p in trials:
        xs, hs = control_points(kind, p, a)
        out.append(CubicPieces(xs, hs, "natural").extremes())
    return out


@dataclass(frozen=True)
class SoundnessLimits:
    """Material the joint must leave: depth of part A below and of part B above the chord (along u),
    the margin kept from the parts' far faces, and the minimum width of every interval of the profile."""

    below: float
    above: float
    margin: float
    min_width: float


def param_bounds(kind: str, a: float, limits: SoundnessLimits) -> list[tuple[float, float]]:
    """Box bounds per parameter: widths in [min_width, a − ...], heights within the parts' depths.

    The box is necessary, not sufficient: the spline overshoots its control points, so also
    check :func:`soundness` (exact) — e.g. as a constraint of the realisation optimiser.
    """
    hmax = max(0.0, min(limits.below, limits.above) - limits.margin)
    if kind == S_TYPE:
        if a / (S_NODES + 1) < limits.min_width:
            raise ValueError("contact too short for a joint of this type")
        return [(-hmax, hmax)] * S_NODES
    n_int = 4 if kind == N_TYPE else 5
    wmax = a - (n_int - 1) * limits.min_width
    if wmax <= limits.min_width:
        raise ValueError("contact too short for a joint of this type")
    if kind == N_TYPE:
        return [(limits.min_width, wmax), (-hmax, hmax), (limits.min_width, wmax)]
    return [(limits.min_width, wmax), (-hmax, hmax), (-hmax, hmax), (limits.min_width, wmax)]


def soundness(profile: PlanarProfile, limits: SoundnessLimits) -> list[str]:
    """Reasons the profile would make a part unsound (empty list: sound). Exact for box-like parts
    whose faces opposite the contact are parallel to the chord at depths ``below``/``above``."""
    reasons = []
    xs, _ = control_points(profile.kind, profile.params, profile.a)
    gaps = np.diff(xs)
    if np.min(gaps) < limits.min_width - 1e-12:
        reasons.append(f"profile interval {np.min(gaps):.6g} < min width {limits.min_width:.6g}")
    lo, hi = profile.offset_range()
    if hi > limits.above - limits.margin + 1e-12:
        reasons.append(f"joint rises {hi:.6g} into part B (limit {limits.above - limits.margin:.6g})")
    if -lo > limits.below - limits.margin + 1e-12:
        reasons.append(f"joint sinks {-lo:.6g} into part A (limit {limits.below - limits.margin:.6g})")
    return reasons


# --- 3D n-type bicubic patch (Fig. 9) -----------------------------------------------------------

def _bernstein(t, nu: int = 0) -> np.ndarray:
    """(len(t), 4) cubic Bernstein basis (or its nu-th derivative) at t, read-only.

    Remembered for the last few sample vectors: the realiser evaluates thousands of patches at
    the same (s, t) samples, and computing the basis there (numpy's polyval and polyder) was a
    quarter of a 3D candidate's time (the sphere: 17 of 61 s); the values are the same bits."""
    t = np.atleast_1d(np.asarray(t, float)).ravel()
    if t.size > 4096:  # not remembered: the dense checks (max_slope's 401² samples) are one-offs
        return _bernstein_of.__wrapped__(t.tobytes(), nu)
    return _bernstein_of(t.tobytes(), nu)


@lru_cache(maxsize=16)
def _bernstein_of(t_bytes: bytes, nu: int) -> np.ndarray:
    t = np.frombuffer(t_bytes, float)
    c = np.array([[1, -3, 3, -1], [0, 3, -6, 3], [0, 0, 3, -3], [0, 0, 0, 1]], float)  # power coeffs
    P = np.polynomial.polynomial
    out = np.column_stack([P.polyval(t, P.polyder(c[i], nu)) if nu else P.polyval(t, c[i]) for i in range(4)])
    out.setflags(write=False)
    return out


GRID = np.array([0.0, 1 / 3, 2 / 3, 1.0])


@lru_cache(maxsize=1)
def _grid_inverse() -> np.ndarray:
    """M⁻¹ with M_ij = B_j(GRID_i): interpolation heights → Bézier control heights."""
    out = np.linalg.inv(_bernstein(GRID))
    out.setflags(write=False)
    return out


def interpolation_heights_n(h: float) -> np.ndarray:
    """The 16 interpolation heights of the 3D n-type joint: the middle four h, the others 0."""
    H = np.zeros((4, 4))
    H[1:3, 1:3] = h
    return H


def interpolation_heights_z(h1: float, h2: float, axis: int = 0) -> np.ndarray:
    """The 16 interpolation heights of the 3D z-type joint: along ``axis`` (0: s, 1: t) the middle
    two rows at h1 and −h2, the boundary 0."""
    H = np.zeros((4, 4))
    H[1, 1:3], H[2, 1:3] = h1, -h2
    if axis == 1:
        H = H.T
    elif axis != 0:
        raise ValueError(f"z-type patch axis must be 0 or 1, not {axis!r}")
    return H


@dataclass
class BicubicPatch:
    """Height field z = Σ P_ij B_i(s) B_j(t) along u over origin + s·l1·e1 + t·l2·e2, s, t ∈ [0, 1].

    ``heights`` are the 4 × 4 interpolation values at GRID × GRID (rows: s, columns: t); the
    Bézier control heights ``poles`` solve M P Mᵀ = H with M_ij = B_j(GRID_i).
    """

    origin: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    l1: float
    l2: float
    heights: np.ndarray
    #: the height direction (default e1 × e2). A tilted one shears the patch — a 3D hook; the
    #: rectangle's boundary, where the heights vanish, stays in the contact plane
    direction: np.ndarray | None = None
    poles: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.origin = np.asarray(self.origin, float)
        self.e1, self.e2 = _unit(self.e1), _unit(self.e2)
        if abs(self.e1 @ self.e2) > 1e-9:
            raise ValueError("rectangle axes must be orthogonal")
        self.direction = self.plane_normal if self.direction is None else _unit(self.direction)
        if self.direction @ self.plane_normal < 0.2:
            raise ValueError("height direction too close to the contact plane")
        self.heights = np.asarray(self.heights, float).reshape(4, 4)
        Mi = _grid_inverse()
        self.poles = Mi @ self.heights @ Mi.T

    @classmethod
    def n_type(cls, origin, e1, e2, l1, l2, h, direction=None) -> BicubicPatch:
        return cls(origin, e1, e2, l1, l2, interpolation_heights_n(h), direction)

    @classmethod
    def z_type(cls, origin, e1, e2, l1, l2, h1, h2, axis: int = 0, direction=None) -> BicubicPatch:
        return cls(origin, e1, e2, l1, l2, interpolation_heights_z(h1, h2, axis), direction)

    @property
    def plane_normal(self) -> np.ndarray:
        return _cross(self.e1, self.e2)

    @property
    def u(self) -> np.ndarray:
        """The principal direction: the height direction."""
        return self.direction

    @property
    def h(self) -> float:
        return float(self.heights[1, 1])

    def height(self, s, t):
        return np.einsum("ki,ij,kj->k", _bernstein(s), self.poles, _bernstein(t))

    def gradient(self, s, t) -> np.ndarray:
        """(k, 2) exact (∂z/∂x, ∂z/∂y) in lengths (x = s·l1, y = t·l2)."""
        bs, bt, ds, dt = _bernstein(s), _bernstein(t), _bernstein(s, 1), _bernstein(t, 1)
        zx = np.einsum("ki,ij,kj->k", ds, self.poles, bt) / self.l1
        zy = np.einsum("ki,ij,kj->k", bs, self.poles, dt) / self.l2
        return np.column_stack([zx, zy])

    def point(self, s, t) -> np.ndarray:
        s, t = np.atleast_1d(np.asarray(s, float)), np.atleast_1d(np.asarray(t, float))
        z = self.height(s, t)
        return (self.origin + (s * self.l1)[:, None] * self.e1 + (t * self.l2)[:, None] * self.e2
                + z[:, None] * self.u)

    def normal(self, s, t) -> np.ndarray:
        """Unit normals from part A (−u side) into part B (+u side)."""
        g = self.gradient(s, t)
        d = self.direction  # (e1 + z_x d) × (e2 + z_y d); for d = e1 × e2 this is N − z_x e1 − z_y e2
        n = self.plane_normal + g[:, 1:] * _cross(self.e1, d) + g[:, :1] * _cross(d, self.e2)
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def pole_points(self) -> np.ndarray:
        """(4, 4, 3) world control points of the exact Bézier patch (x, y poles are equally spaced)."""
        g = np.linspace(0, 1, 4)
        return (self.origin + (g[:, None, None] * self.l1) * self.e1 + (g[None, :, None] * self.l2) * self.e2
                + self.poles[:, :, None] * self.u)

    def sample(self, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
        m = max(2, int(round(math.sqrt(n))))
        s, t = np.meshgrid(np.linspace(0, 1, m), np.linspace(0, 1, m), indexing="ij")
        return self.point(s.ravel(), t.ravel()), self.normal(s.ravel(), t.ravel())

    def volume_above_base(self) -> float:
        """∫∫ z dA = l1·l2·mean of the Bézier control heights (each Bernstein integrates to 1/4)."""
        return float(self.l1 * self.l2 * self.poles.mean())

    def max_slope(self, n: int = 401) -> float:
        s, t = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
        return float(np.max(np.linalg.norm(self.gradient(s.ravel(), t.ravel()), axis=1)))


#: rectangles within this relative area of the largest tie (the sphere's near-regular contacts have
#: equal ones on symmetric edges, decided by rounding until session 11)
RECTANGLE_TIE = 1e-6
RECTANGLE_ASPECT = 10.0  # l2 / l1 within [1/10, 10]


def _edge_rectangle(H: np.ndarray) -> tuple[float, float, float, float]:
    """The largest axis-aligned rectangle (x0, y0, l1, l2) inside the convex ccw polygon ``H``:
    max log l1 + log l2 subject to its 4 corners in every edge's half-plane and the aspect bounds,
    a concave program with linear constraints (one optimum area), by SLSQP from a small square at
    the vertices' mean, then shrunk about its centre where it reaches outside (exactly inside)."""
    E = np.roll(H, -1, axis=0) - H
    out = np.column_stack([E[:, 1], -E[:, 0]]) / np.linalg.norm(E, axis=1)[:, None]
    off = np.einsum("ij,ij->i", out, H)
    corners = [np.column_stack([out[:, 0], out[:, 1], i * out[:, 0], j * out[:, 1]]) for i in (0, 1) for j in (0, 1)]
    A = np.vstack(corners + [[[0, 0, 1 / RECTANGLE_ASPECT, -1], [0, 0, -RECTANGLE_ASPECT, 1]]])
    b = np.concatenate([np.tile(off, 4), [0.0, 0.0]])
    m = H.mean(axis=0)
    s0 = 1e-3 * float(np.min(np.ptp(H, axis=0)))
    # SLSQP often ends with status 8 (a positive directional derivative in its line search) at
    # this ftol: at the optimum to rounding there (areas within 2e-8 of the LPs', which it replaced)
    res = minimize(lambda v: -math.log(v[2]) - math.log(v[3]), np.array([m[0] - s0 / 2, m[1] - s0 / 2, s0, s0]),
                   jac=lambda v: np.array([0.0, 0.0, -1.0 / v[2], -1.0 / v[3]]), method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda v: b - A @ v, "jac": lambda v: -A}],
                   bounds=[(None, None), (None, None), (1e-9 * s0, None), (1e-9 * s0, None)],
                   options={"ftol": 1e-15, "maxiter": 500})
    x0, y0, l1, l2 = (float(v) for v in res.x)
    c = np.array([x0 + l1 / 2, y0 + l2 / 2])
    if np.any(out @ c >= off):  # SLSQP ended outside: the start
        c, l1, l2 = m, s0, s0
    half = np.array([[i * l1 / 2, j * l2 / 2] for i in (-1, 1) for j in (-1, 1)])
    reach = (half @ out.T).max(axis=0)  # per edge: how far the rectangle reaches beyond its centre
    scale = min(1.0, float(np.min((off - out @ c) / reach)))
    return c[0] - scale * l1 / 2, c[1] - scale * l2 / 2, scale * l1, scale * l2


def inscribed_rectangle(polygon, normal, prefer=None, ties: bool = False):
    """A large rectangle inside a convex planar contact polygon (Fig. 9a).

    Returns (corner, e1, e2, l1, l2) with e1 × e2 = ``normal``. For every polygon edge direction,
    the largest rectangle with a side along it (aspect l2/l1 within 1/10 … 10;
    :func:`_edge_rectangle`); the largest area wins. The true maximum-area rectangle need not be
    edge-aligned, so this is a lower bound.

    e1 is the side most nearly along ``prefer`` projected into the plane, pointing along it (the
    design passes part B's removal direction: the patch's first tilt then leans towards it);
    without ``prefer`` (or one along the normal) the world axis most nearly in the plane stands
    in. Ties (areas within :data:`RECTANGLE_TIE`, e.g. symmetric edges of a near-regular polygon)
    go to the rectangle with a side most nearly along that direction; ``ties=True`` returns all
    the distinct tied rectangles instead, that one first. Until session 11 each edge took ~70
    HiGHS LPs (a log grid of aspect ratios, then a bounded search), 30–100× slower for the same
    areas (to 2e-8), and ties went to whichever edge rounding favoured.
    """
    P = np.asarray(polygon, float)
    nz = _unit(normal)
    c = P.mean(axis=0)
    a1 = _unit(P[1] - P[0] - ((P[1] - P[0]) @ nz) * nz)
    a2 = np.cross(nz, a1)
    q = np.column_stack([(P - c) @ a1, (P - c) @ a2])
    from scipy.spatial import ConvexHull

    hull = q[ConvexHull(q).vertices]  # counter-clockwise
    ref = None if prefer is None else np.asarray(prefer, float) - (np.asarray(prefer, float) @ nz) * nz
    if ref is None or np.linalg.norm(ref) <= 1e-6 * np.linalg.norm(prefer):
        axis = np.eye(3)[int(np.argmin(np.abs(nz)))]
        ref = axis - (axis @ nz) * nz
    ref = _unit(ref)
    found = []
    for e in np.roll(hull, -1, axis=0) - hull:
        d1 = _unit(e[0] * a1 + e[1] * a2)
        d2 = np.cross(nz, d1)
        R = np.column_stack([[e[0], e[1]], [-e[1], e[0]]]) / math.hypot(*e)  # edge frame -> q
        x0, y0, l1, l2 = _edge_rectangle(hull @ R)
        centre = c + (x0 + l1 / 2) * d1 + (y0 + l2 / 2) * d2
        # the side most nearly along ref as e1, pointing along it
        (g1, m1), (g2, m2) = max([((d1, l1), (d2, l2)), ((d2, l2), (-d1, l1)), ((-d1, l1), (-d2, l2)),
                                  ((-d2, l2), (d1, l1))], key=lambda s: float(s[0][0] @ ref))
        found.append((l1 * l2, round(float(g1 @ ref), 9), centre, g1, g2, m1, m2))
    best = max(f[0] for f in found)
    tied = sorted((f for f in found if f[0] >= (1 - RECTANGLE_TIE) * best), key=lambda f: -f[1])  # stable
    size = math.sqrt(best)
    distinct = []
    def same(f, g):  # one rectangle from two edges (a square's four), its e1 along either side
        if np.linalg.norm(f[2] - g[2]) > 1e-6 * size:
            return False
        lf, lg = np.array(f[5:7]), np.array(g[5:7])
        along = abs(float(f[3] @ g[3]))
        return ((along >= 1 - 1e-9 and np.allclose(lf, lg, rtol=1e-6))
                or (along <= 1e-9 and np.allclose(lf, lg[::-1], rtol=1e-6)))

    for f in tied:
        if not any(same(f, g) for g in distinct):
            distinct.append(f)
    out = [(centre - 0.5 * (l1 * e1 + l2 * e2), e1, e2, float(l1), float(l2))
           for _, _, centre, e1, e2, l1, l2 in distinct]
    return out if ties else out[0]


def inset_rectangle(corner, e1, e2, l1: float, l2: float, margin: float):
    """The rectangle shrunk by ``margin`` on every side (keeps the patch off the contact's boundary)."""
    if min(l1, l2) <= 2 * margin:
        raise ValueError("contact too small for a 3D joint with this margin")
    corner = np.asarray(corner, float) + margin * (np.asarray(e1, float) + np.asarray(e2, float))
    return corner, np.asarray(e1, float), np.asarray(e2, float), l1 - 2 * margin, l2 - 2 * margin


def tenon_segments(kind: str, params, a: float) -> list[tuple[float, float, float]]:
    """A profile's bumps as rectangles (x0, x1, height) for its tilted mortise-and-tenon variant
    (MOCCA Fig. 16d): n-type one tenon over [w1, a − w2]; z-type a tenon and a mortise, split
    at the middle of [w1, a − w2]; s-type a step of height h_k over each node's cell (the node
    ± half the nodes' spacing)."""
    p = [float(v) for v in params]
    if kind == S_TYPE:
        step = a / (S_NODES + 1)
        return [((k + 0.5) * step, (k + 1.5) * step, h) for k, h in enumerate(p)]
    if kind == N_TYPE:
        w1, h, w2 = p
        return [(w1, a - w2, h)]
    if kind == Z_TYPE:
        w1, h1, h2, w2 = p
        mid = 0.5 * (w1 + a - w2)
        return [(w1, mid, h1), (mid, a - w2, -h2)]
    raise ValueError(f"unknown joint type {kind!r}")
