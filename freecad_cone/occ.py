"""OCC helpers the engines share (no FreeCAD: OCP from cadquery)."""

from __future__ import annotations

from OCP.TopTools import TopTools_ListOfShape


def is_occ_error(exc: BaseException) -> bool:
    """An exception OCC raised (``StdFail_NotDone``, ``Standard_Failure``…). OCP makes each OCC
    exception class its own Python class (``StdFail_NotDone`` does not derive from
    ``Standard_Failure`` there), so they are told by their module."""
    return type(exc).__module__.startswith("OCP")


#: OCC's own thread pool for Booleans. Off in a forked worker: the pool's threads do not survive
#: a fork, and a child that submits work to the copied pool waits for them forever
PARALLEL = True


def boolean(op, args, tools, fuzzy: float = 0.0, parallel: bool = True):
    """Run an OCC boolean/splitter builder (``BRepAlgoAPI_Common()``, ``…_Splitter()``…) on
    argument and tool shapes; the result shape, or None when OCC reports failure."""
    a, t = TopTools_ListOfShape(), TopTools_ListOfShape()
    for s in args:
        a.Append(s)
    for s in tools:
        t.Append(s)
    op.SetArguments(a)
    op.SetTools(t)
    if fuzzy:
        op.SetFuzzyValue(fuzzy)
    op.SetRunParallel(parallel and PARALLEL)
    op.Build()
    return op.Shape() if op.IsDone() else None


def dump_shapes(shapes) -> bytes:
    """Shapes as one binary B-rep (``BinTools``: exact doubles), for another process. They are
    written as one compound, so sub-shapes they share (the face both pieces of a split have) stay
    shared when :func:`load_shapes` reads them back. Sharing with shapes that stay behind is lost
    (a kept face of a piece and its neighbour part's): relinking those with ``BRepTools_ReShape``
    was tried and changed the volumes."""
    import io

    from OCP.BinTools import BinTools
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    comp, builder = TopoDS_Compound(), BRep_Builder()
    builder.MakeCompound(comp)
    for s in shapes:
        builder.Add(comp, s)
    buf = io.BytesIO()
    BinTools.Write_s(comp, buf)
    return buf.getvalue()


def load_shapes(data: bytes) -> list:
    import io

    from OCP.BinTools import BinTools
    from OCP.TopoDS import TopoDS_Iterator, TopoDS_Shape

    comp = TopoDS_Shape()
    BinTools.Read_s(comp, io.BytesIO(data))
    out, it = [], TopoDS_Iterator(comp)
    while it.More():
        out.append(it.Value())
        it.Next()
    return out
