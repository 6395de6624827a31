"""What every command shares: finding the assembly, reporting, failing cleanly."""

from __future__ import annotations

import os
import traceback

import FreeCAD as App

from freecad_cone.errors import ModelError
from freecad_cone.fc import paths


def resources(name: str, menu: str, tooltip: str) -> dict:
    return {"Pixmap": paths.icon(name), "MenuText": menu, "ToolTip": tooltip}


def active_assembly(doc):
    """The assembly being edited, else the document's only root assembly."""
    from freecad_cone.fc.reader import find_assembly

    try:
        import UtilsAssembly

        active = UtilsAssembly.activeAssembly()
        if active is not None and active.Document == doc:
            return active
    except Exception:
        pass
    return find_assembly(doc)


def has_assembly(doc) -> bool:
    return doc is not None and any(o.isDerivedFrom("Assembly::AssemblyObject") for o in doc.Objects)


def report(text: str) -> None:
    App.Console.PrintMessage(text.rstrip("\n") + "\n")


def _dialog(kind: str, title: str, text: str) -> None:
    if not App.GuiUp or os.environ.get("FREECAD_CONE_NO_DIALOGS"):
        return
    import FreeCADGui as Gui
    from PySide import QtWidgets

    box = QtWidgets.QMessageBox(Gui.getMainWindow())
    box.setIcon(QtWidgets.QMessageBox.Warning if kind == "warning" else QtWidgets.QMessageBox.Information)
    box.setWindowTitle(title)
    box.setText(text)
    box.setModal(False)
    box.show()


def run_safely(title: str, action) -> bool:
    """Run a command body; bad input or a bug becomes a message, never a crash."""
    try:
        action()
        return True
    except ModelError as e:
        App.Console.PrintError(f"freecad-cone {title}: {e}\n")
        _dialog("warning", title, str(e))
    except Exception as e:
        App.Console.PrintError(f"freecad-cone {title}: internal error: {e}\n{traceback.format_exc()}")
        _dialog("warning", title, f"Internal error: {e}\n(see the report view)")
    except BaseException as e:  # FreeCAD's FreeCADAbort (Esc on its progress bar) is no Exception
        from freecad_cone.fc.progress import is_abort

        if not is_abort(e):
            raise
        App.Console.PrintWarning(f"freecad-cone {title}: cancelled; the document is unchanged\n")
    return False


def show_result(title: str, text: str) -> None:
    report(text)
    _dialog("info", title, text)


class AssemblyCommand:
    """A command on the active document's assembly: subclasses set ``icon``, ``menu`` and
    ``tooltip`` and implement ``run(doc, assembly)``; failures become messages."""

    icon = menu = tooltip = ""

    def GetResources(self):
        return resources(self.icon, self.menu, self.tooltip)

    def IsActive(self):
        return has_assembly(App.ActiveDocument)

    def Activated(self):
        def body():
            doc = App.ActiveDocument
            self.run(doc, active_assembly(doc))

        run_safely(self.menu, body)

    def run(self, doc, assembly):
        raise NotImplementedError
