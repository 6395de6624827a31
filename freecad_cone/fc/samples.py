"""Sample assemblies built with FreeCAD's real Assembly API (examples, tests, benchmarks)."""

from __future__ import annotations

import math

import FreeCAD as App

from . import build


def _bar(asm, name, p, q, z, width=8.0, height=5.0):
    """A box from pivot p to pivot q (xy) at height z; pivots on its local edge y = 0."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    length = math.hypot(dx, dy)
    plc = App.Placement(App.Vector(p[0], p[1], z), App.Rotation(App.Vector(0, 0, 1), math.degrees(math.atan2(dy, dx))))
    return build.add_box(asm, name, length, width, height, plc)


def _pivot(asm, lower, upper, lower_at_start: bool, upper_at_start: bool, name: str, jtype="Revolute"):
    """Revolute between the top face of ``lower`` and the bottom face of ``upper``."""
    lo_x = 0.0 if lower_at_start else lower.Length.Value
    up_x = 0.0 if upper_at_start else upper.Length.Value
    r1 = build.ref(asm, lower, build.face_towards(lower, (0, 0, 1)),
                   build.vertex_at(lower, (lo_x, 0, lower.Height.Value)))
    r2 = build.ref(asm, upper, build.face_towards(upper, (0, 0, -1)), build.vertex_at(upper, (up_x, 0, 0)))
    return build.add_joint(asm, jtype, r1, r2, name=name)


def four_bar(doc, ground_len=100.0, crank=40.0, coupler=90.0, rocker=70.0, crank_deg=60.0, prefix=""):
    """A planar four-bar linkage of boxes with four revolute joints; the ground bar grounded."""
    asm = build.new_assembly(doc, prefix + "Assembly" if prefix else "Assembly")
    p0, p1 = (0.0, 0.0), (ground_len, 0.0)
    a = (crank * math.cos(math.radians(crank_deg)), crank * math.sin(math.radians(crank_deg)))
    d = math.dist(a, p1)
    if not abs(coupler - rocker) < d < coupler + rocker:
        raise ValueError("four-bar dimensions do not close")
    # B: intersection of circle(a, coupler) and circle(p1, rocker), the upper one
    t = (coupler**2 - rocker**2 + d**2) / (2 * d)
    h = math.sqrt(max(coupler**2 - t**2, 0.0))
    ex, ey = (p1[0] - a[0]) / d, (p1[1] - a[1]) / d
    b = (a[0] + t * ex - h * ey, a[1] + t * ey + h * ex)
    if b[1] < 0:
        b = (a[0] + t * ex + h * ey, a[1] + t * ey - h * ex)
    g = _bar(asm, "Ground", p0, p1, 0.0)
    c = _bar(asm, "Crank", p0, a, 5.0)
    k = _bar(asm, "Coupler", a, b, 10.0)
    r = _bar(asm, "Rocker", p1, b, 5.0)
    build.ground(asm, g)
    _pivot(asm, g, c, True, True, "PivotGroundCrank")
    _pivot(asm, c, k, False, True, "PivotCrankCoupler")
    _pivot(asm, r, k, False, False, "PivotRockerCoupler")
    _pivot(asm, g, r, False, True, "PivotGroundRocker")
    doc.recompute()
    return asm


def _element(obj, kind: str, local_point=None) -> str:
    """An element of ``obj`` of the kind a Distance joint's type depends on."""
    if kind == "point":
        return build.vertex_at(obj, local_point) if local_point is not None else "Vertex1"
    if kind == "plane":
        return "Face1"
    if kind == "line":
        return "Edge1"
    return ""


def build_recipe(doc, recipe, name: str = "Assembly"):
    """A FreeCAD assembly from a :class:`freecad_cone.recipes.Recipe`: boxes, grounded joints,
    and joints whose connectors are the recipe's frames (detached Placement1/2, so FreeCAD's
    solver and ours see exactly the same joints)."""
    from .convert import placement_of

    asm = build.new_assembly(doc, name)
    objs = {}
    for b in recipe.boxes:
        objs[b.name] = build.add_box(asm, b.name, *b.size, placement_of(b.placement))
    for b in recipe.boxes:
        if b.grounded:
            build.ground(asm, objs[b.name])
    with build.no_solve_on_creation():
        for j in recipe.joints:
            _recipe_joint(asm, objs, recipe, j)
    for b in recipe.boxes:  # FreeCAD's pre-solve while creating joints may have moved them
        objs[b.name].Placement = placement_of(b.placement)
    # no doc.recompute(): recomputing the assembly runs FreeCAD's solver, which crashes on
    # the bicycle sample (the boxes were recomputed one by one)
    return asm


def _recipe_joint(asm, objs, recipe, j):
    from .convert import placement_of

    o1, o2 = objs[j.part1], objs[j.part2]
    e1 = _element(o1, j.kinds[0], j.vertices[0])
    e2 = _element(o2, j.kinds[1], j.vertices[1])
    props = {"Distance": float(j.distance)}
    for key, value in (("EnableAngleMin", j.limits.angle_min), ("EnableAngleMax", j.limits.angle_max),
                       ("EnableLengthMin", j.limits.length_min), ("EnableLengthMax", j.limits.length_max)):
        if value is not None:
            props[key] = True
            props[key.replace("Enable", "")] = float(value)
    jobj = build.add_joint(asm, j.type, build.ref(asm, o1, e1), build.ref(asm, o2, e2), name=j.name, **props)
    jobj.Detach1 = jobj.Detach2 = True
    jobj.Placement1 = placement_of(_box_pose(recipe, j.part1).inverse() * j.w1)
    jobj.Placement2 = placement_of(_box_pose(recipe, j.part2).inverse() * j.w2)


def _box_pose(recipe, name):
    return recipe.by_name(name).placement


def glued_boxes(doc, name: str = "Assembly"):
    """Two boxes, A grounded and B on top of it, joined by a Fixed joint "Glue"."""
    asm = build.new_assembly(doc, name)
    a = build.add_box(asm, "A")
    b = build.add_box(asm, "B", placement=App.Placement(App.Vector(0, 0, 10), App.Rotation()))
    build.ground(asm, a)
    build.add_joint(asm, "Fixed", build.ref(asm, a, "Face6"), build.ref(asm, b, "Face5"), name="Glue")
    return asm


def leaning_pair(doc, name: str = "Assembly", offset: float = 6.0):
    """Three 10 × 5 × 10 boxes stacked along z, each shifted by ``offset`` along x, the lowest
    grounded; no joints (they stand on their contacts, and topple with offset > 10/3)."""
    asm = build.new_assembly(doc, name)
    boxes = [build.add_box(asm, f"c{k}", 10.0, 5.0, 10.0,
                           App.Placement(App.Vector(k * offset, 0, 10.0 * k), App.Rotation())) for k in range(3)]
    build.ground(asm, boxes[0])
    return asm


def leaning_pair_document(name: str = "leaning"):
    """A new document holding :func:`leaning_pair`, built in one committed transaction with undo on,
    so that a test can undo what a command does afterwards back to exactly this state."""
    doc = App.newDocument(name)
    doc.UndoMode = 1
    doc.openTransaction("build")
    leaning_pair(doc)
    doc.commitTransaction()
    return doc
