"""What the options task panels share (Cone_Design's and Cone_Stability's): the form, the fields
both have (assemblability cone, interlocking key, assembly sequence), OK and Cancel, opening.

OK reads the options first: a bad one (a sequence naming a part the assembly lacks) is a message
and the panel stays open; then the panel closes and ``on_done(doc, assembly, options)`` runs, its
failures a message too. Cancel closes the panel and leaves the document as it was."""

from __future__ import annotations

import FreeCAD as App

from . import _common


class OptionsPanel:
    title = ""  # the task panel's title and the messages'

    def __init__(self, doc, assembly, parts: list[tuple[str, str]], on_done):
        from PySide import QtWidgets

        self.doc, self.assembly, self.on_done = doc, assembly, on_done
        self.parts, self.labels = parts, dict(parts)
        self.form = QtWidgets.QWidget()
        self.form.setWindowTitle(self.title)
        self.layout = QtWidgets.QFormLayout(self.form)
        self.build(QtWidgets)

    def build(self, QtWidgets) -> None:
        raise NotImplementedError

    def options(self) -> dict:
        raise NotImplementedError

    def add_alpha(self, QtWidgets, tooltip: str) -> None:
        """``alpha`` (degrees) and its ``no_alpha`` box: no assemblability goal."""
        self.alpha = QtWidgets.QDoubleSpinBox()
        self.alpha.setRange(0.1, 60.0)  # in (0, 90) as the CLI's --alpha; "none" is the box below
        self.alpha.setValue(5.0)
        self.alpha.setSuffix(" deg")
        self.alpha.setToolTip(tooltip)
        self.no_alpha = QtWidgets.QCheckBox("none")
        self.no_alpha.setToolTip("no assemblability goal")
        self.no_alpha.toggled.connect(lambda on: self.alpha.setEnabled(not on))
        self.layout.addRow("Assemblability cone", self.alpha)
        self.layout.addRow("", self.no_alpha)

    def alpha_value(self) -> float | None:
        return None if self.no_alpha.isChecked() else self.alpha.value()

    def add_key(self, QtWidgets, none_text: str, tooltip: str) -> None:
        self.key = QtWidgets.QComboBox()
        self.key.addItem(none_text, None)
        for name, label in self.parts:
            self.key.addItem(label, name)
        self.key.setToolTip(tooltip)
        self.layout.addRow("Interlocking key", self.key)

    def add_sequence(self, QtWidgets, placeholder: str, tooltip: str) -> None:
        self.sequence = QtWidgets.QLineEdit()
        self.sequence.setPlaceholderText(placeholder)
        self.sequence.setToolTip(tooltip)
        self.layout.addRow("Assembly sequence", self.sequence)

    def sequence_value(self) -> list[str] | None:
        """The sequence's part names (None: empty, the default order); an unknown part is a ModelError."""
        from freecad_cone.model import parse_part_names

        return parse_part_names(self.sequence.text(), self.labels, "Assembly sequence", self.assembly.Label) or None

    def accept(self):
        import FreeCADGui as Gui

        options = {}
        if not _common.run_safely(self.title, lambda: options.update(self.options())):
            return False  # the panel stays open to correct the value
        Gui.Control.closeDialog()
        _common.run_safely(self.title, lambda: self.on_done(self.doc, self.assembly, options))
        return True

    def reject(self):
        import FreeCADGui as Gui

        Gui.Control.closeDialog()
        return True


#: the task panel last opened (the GUI tests drive it)
last_panel: OptionsPanel | None = None


class PanelCommand(_common.AssemblyCommand):
    """A command whose options come from a task panel (``panel_class``, which OK makes call
    ``apply(doc, assembly, options)``); without a GUI it applies ``defaults``, or with none raises
    ``headless`` as a ModelError."""

    panel_class: type | None = None
    defaults: dict | None = None
    headless = ""

    def run(self, doc, assembly):
        from freecad_cone.errors import ModelError

        if show(self.panel_class, doc, assembly, self.apply) is None:
            if self.defaults is None:
                raise ModelError(self.headless)
            self.apply(doc, assembly, dict(self.defaults))

    def apply(self, doc, assembly, options: dict):
        raise NotImplementedError


def show(panel_class, doc, assembly, on_done) -> OptionsPanel | None:
    """Open a ``panel_class`` panel (headless: None, and the caller runs with its defaults)."""
    global last_panel
    if not App.GuiUp:
        return None
    import FreeCADGui as Gui

    from freecad_cone.errors import ModelError
    from freecad_cone.fc.reader import read_assembly

    if Gui.Control.activeDialog():
        raise ModelError("another task panel is open: close it first")
    model = read_assembly(doc, assembly.Name, with_brep=False, mass_properties=False)
    panel = panel_class(doc, assembly, [(p.name, p.label or p.name) for p in model.parts.values()], on_done)
    Gui.Control.showDialog(panel)
    last_panel = panel
    return panel
