"""2D test assemblies for cone-joint design (polygons in the x–z plane, z up; see motion.samples).

* :func:`leaning_tower` — a grounded base and ``n`` unit blocks, each course shifted by
  h·tan(tilt) (MOCCA Fig. 19's leaning tower, one block per course);
* :func:`bonded_tower` — a leaning tower of MOCCA Fig. 19's size: two bricks per course in
  running bond (14 bricks, 27 contacts on a grounded base);
* :func:`tree` — a MOCCA Fig. 18-like puzzle of our own geometry (we do not have the paper's): a
  two-block trunk on a grounded base, with on each side a branch hung on the trunk by a vertical
  contact and a second branch that rests on it and leans on the trunk (7 parts, 10 contacts);
* :func:`stack` — MOCCA Fig. 17-like: blocks stacked in a staircase that overhangs its base;
* :func:`scarecrow` — MOCCA Fig. 15-like: a post on a grounded base with two arms hung on its
  sides by vertical contacts only (not in equilibrium with planar contacts);
* :func:`shouldered_scarecrow` — the same with MOCCA Table 1's counts (4 parts, 5 joints): the
  post narrows to a neck above two shoulders, and each arm rests on a shoulder and against the
  neck, its centroid far outside the shoulder (two contacts of one pair, Fig. 8);
* :func:`sphere_pieces` — MOCCA Fig. 16's 6-part sphere (3D OCP solids): the sphere cut by the
  planes x = ±y, y = ±z, z = ±x into one piece around each half-axis, 12 planar contacts;
* :func:`horse_like` — a 3D assembly of MOCCA's Horse's size (13 parts on a grounded slab; our own
  geometry, boxes): four two-part legs under a body, a neck and a tail on the body's end faces and
  a head on the neck's, 15 contacts. The neck, head and tail hang on vertical contacts.
"""

from __future__ import annotations

import math

from ..motion.samples import rectangle


def leaning_tower(n: int = 5, tilt_deg: float = 10.0, size: float = 20.0) -> dict[str, list]:
    dx = size * math.tan(math.radians(tilt_deg))
    polys = {"base": rectangle(-size, -size, 3 * size, size)}
    for k in range(n):
        polys[f"b{k + 1}"] = rectangle(k * dx, k * size, size, size)
    return polys


def bonded_tower(courses: int = 7, tilt_deg: float = 10.0, width: float = 20.0,
                 height: float = 10.0) -> dict[str, list]:
    """``courses`` courses of two bricks (``b{k}a``, ``b{k}b``) on a grounded base, every other
    course shifted by half a brick (running bond) and each by h·tan(tilt) more than the one below."""
    dx = height * math.tan(math.radians(tilt_deg))
    polys = {"base": rectangle(-width, -height, 4 * width, height)}
    for k in range(courses):
        x0 = k * dx + (0.5 * width if k % 2 else 0.0)
        polys[f"b{k}a"] = rectangle(x0, k * height, width, height)
        polys[f"b{k}b"] = rectangle(x0 + width, k * height, width, height)
    return polys


def tree(arm: float = 30.0, arm_height: float = 12.0, branch: float = 20.0, arm_y: float = 24.0) -> dict[str, list]:
    """A trunk of two blocks (t1, t2) on a base; an arm (la, ra) hung on each side of t1 by a
    vertical contact ``arm_height`` long at height ``arm_y``, ``arm`` long; a branch (lb, rb)
    ``branch`` long on each arm, against t1 and t2."""
    top = arm_y + arm_height
    return {"base": rectangle(-40.0, -10.0, 110.0, 10.0), "t1": rectangle(10.0, 0.0, 20.0, 40.0),
            "t2": rectangle(10.0, 40.0, 20.0, 40.0), "la": rectangle(10.0 - arm, arm_y, arm, arm_height),
            "ra": rectangle(30.0, arm_y, arm, arm_height), "lb": rectangle(10.0 - branch, top, branch, 12.0),
            "rb": rectangle(30.0, top, branch, 12.0)}


def stack(n: int = 9, overhang: float = 0.125, width: float = 30.0, height: float = 15.0) -> dict[str, list]:
    """``n`` blocks on a grounded base, each shifted right by ``overhang`` × width."""
    polys = {"base": rectangle(-width, -height, 3 * width, height)}
    for k in range(n):
        polys[f"s{k + 1}"] = rectangle(k * overhang * width, k * height, width, height)
    return polys


def scarecrow(post_w: float = 20.0, post_h: float = 80.0, arm_w: float = 20.0, arm_h: float = 24.0) -> dict[str, list]:
    y0 = post_h - 1.5 * arm_h
    return {
        "base": rectangle(-40.0, -10.0, 80.0 + post_w, 10.0),
        "post": rectangle(0.0, 0.0, post_w, post_h),
        "arm_l": rectangle(-arm_w, y0, arm_w, arm_h),
        "arm_r": rectangle(post_w, y0, arm_w, arm_h),
    }


def shouldered_scarecrow(post_w: float = 20.0, neck_w: float = 10.0, shoulder: float = 56.0, post_h: float = 80.0,
                         arm_w: float = 25.0, arm_h: float = 24.0) -> dict[str, list]:
    """A post ``post_w`` wide up to its shoulders at ``shoulder``, then a neck ``neck_w`` wide up to
    ``post_h``; each arm (``arm_w`` × ``arm_h``) on a shoulder ((post_w − neck_w)/2 of it) and against
    the neck. With planar contacts an arm tips about the shoulder's outer edge, sliding up the neck."""
    a = (post_w - neck_w) / 2
    post = [(0.0, 0.0), (post_w, 0.0), (post_w, shoulder), (post_w - a, shoulder), (post_w - a, post_h),
            (a, post_h), (a, shoulder), (0.0, shoulder)]
    return {"base": rectangle(-40.0, -10.0, 80.0 + post_w, 10.0), "post": post,
            "arm_l": rectangle(a - arm_w, shoulder, arm_w, arm_h),
            "arm_r": rectangle(post_w - a, shoulder, arm_w, arm_h)}


def sphere_pieces(radius: float = 30.0) -> list[tuple[str, object]]:
    """[(name, OCP solid)] for the pieces "+x", "-x", "+y", "-y", "+z", "-z" (sphere ∩ the
    pyramid from the centre over the cube face on that half-axis)."""
    import cadquery as cq

    sphere = cq.Solid.makeSphere(radius, angleDegrees1=-90, angleDegrees2=90)
    far = 2.0 * radius
    out = []
    for k in range(3):
        for sign in (1, -1):
            base = []
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = [0.0, 0.0, 0.0]
                p[k], p[(k + 1) % 3], p[(k + 2) % 3] = sign * far, a * far, b * far
                base.append(cq.Vector(*p))
            apex = cq.Vector(0, 0, 0)
            faces = [cq.Face.makeFromWires(cq.Wire.makePolygon(base, close=True))]
            faces += [cq.Face.makeFromWires(cq.Wire.makePolygon([apex, base[i], base[(i + 1) % 4]], close=True))
                      for i in range(4)]
            pyramid = cq.Solid.makeSolid(cq.Shell.makeShell(faces)).fix()
            piece = sphere.intersect(pyramid).Solids()[0]
            out.append((("+" if sign > 0 else "-") + "xyz"[k], piece.wrapped))
    return out


def horse_like() -> list[tuple[str, object]]:
    """[(name, OCP solid)]: "ground" (to be grounded), legs ``leg{k}l`` / ``leg{k}u`` (k = 0..3),
    "body", "neck", "head", "tail" (see the module docstring)."""
    from ..motion.samples import box

    parts = {"ground": box(-20, -20, -5, 100, 52, 5)}
    for k, (x, y) in enumerate([(0, 0), (0, 8), (36, 0), (36, 8)]):
        parts[f"leg{k}l"] = box(x, y, 0, 4, 4, 10)
        parts[f"leg{k}u"] = box(x, y, 10, 4, 4, 10)
    parts["body"] = box(0, 0, 20, 40, 12, 10)
    parts["neck"] = box(40, 2, 24, 8, 8, 14)
    parts["head"] = box(48, 2, 32, 12, 8, 6)
    parts["tail"] = box(-6, 4, 22, 6, 4, 6)
    return [(n, s.wrapped) for n, s in parts.items()]
