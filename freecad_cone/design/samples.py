"""2D test assemblies for cone-joint design (polygons in the x–z plane, z up; see motion.samples).

* :func:`leaning_tower` — a grounded base and ``n`` unit blocks, each course shifted by
  h·tan(tilt) (MOCCA Fig. 19's leaning tower, one block per course);
* :func:`stack` — MOCCA Fig. 17-like: blocks stacked in a staircase that overhangs its base;
* :func:`scarecrow` — MOCCA Fig. 15-like: a post on a grounded base with two arms hung on its
  sides by vertical contacts only (not in equilibrium with planar contacts).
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
