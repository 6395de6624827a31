"""FreeCAD's progress indicator for the engine's long runs (``design_assembly(progress=…)``).

In the GUI it is the status bar's progress bar, and Esc cancels: the next step then raises
``FreeCAD.Base.FreeCADAbort`` (after FreeCAD asks whether to abort), which ends the design before
anything is written, so the document stays as it was. In freecadcmd it prints to the console.
Every step also goes to the report view's log. Between steps (they can be seconds apart) the
engine calls the callback's ``heartbeat()`` (while it waits for its worker processes, and from
IPOPT's iterations), which processes Qt's events, so the window repaints and takes the Esc."""

from __future__ import annotations

from contextlib import contextmanager

import FreeCAD as App


def is_abort(exc: BaseException) -> bool:
    """The user cancelled (Esc on FreeCAD's progress bar)."""
    abort = getattr(App.Base, "FreeCADAbort", None)
    return abort is not None and isinstance(exc, abort)


@contextmanager
def freecad_progress(title: str, indicator=None):
    """A ``progress(message)`` callback on FreeCAD's progress indicator (``indicator``: one to use
    instead, e.g. a test's), stopped when the block ends however it ends."""
    bar = indicator if indicator is not None else App.Base.ProgressIndicator()
    bar.start(title, 0)  # 0 steps: a busy bar (how many iterations a design takes is not known)

    def step(message: str) -> None:
        App.Console.PrintLog(f"freecad-cone: {message}\n")
        if App.GuiUp:
            import FreeCADGui as Gui

            Gui.getMainWindow().statusBar().showMessage(f"{title}: {message}")
        bar.next(True)  # True: may raise FreeCADAbort when the user pressed Esc

    def heartbeat() -> None:
        """Between steps (the engine waits for its workers, or IPOPT iterates): Qt's events, so the
        window repaints and Esc reaches the bar within a fraction of a second. The bar's next()
        alone does not process them (measured in FreeCAD 1.0: a timer due during a 2 s build
        fired only at the next step). While the bar runs, FreeCAD's progress bar filters the
        user's input but Esc, so no command can run in between."""
        if App.GuiUp:
            from PySide import QtWidgets

            QtWidgets.QApplication.processEvents()
        bar.next(True)

    step.heartbeat = heartbeat
    try:
        yield step
    finally:
        bar.stop()
