"""The options of Cone_Design as a FreeCAD task panel (the options of ``bin/freecad-cone design``).

OK runs the design (one undo step, see :func:`freecad_cone.fc.cone_joints.run_design`); Cancel
closes the panel and leaves the document as it was."""

from __future__ import annotations

import FreeCAD as App

from . import _common

GRAVITY = "(none: stand under gravity)"


def design_options(alpha_deg: float | None, joint_type: str, lateral_deg: float, support_free: bool,
                   key: str | None, mortise_tenon: bool, min_radius: float, sequence: list[str] | None = None,
                   max_iterations: int = 4) -> dict:
    """The panel's values as design_assembly's keyword arguments (0 lateral: off; an empty
    sequence: the default order)."""
    return {"alpha_deg": alpha_deg, "joint_type": joint_type, "lateral_deg": lateral_deg or None,
            "support_free": bool(support_free), "key": key or None, "mortise_tenon": bool(mortise_tenon),
            "min_radius": float(min_radius), "sequence": sequence or None, "max_iterations": int(max_iterations)}


class DesignPanel:
    def __init__(self, doc, assembly, parts: list[tuple[str, str]], on_done):
        from PySide import QtWidgets

        self.doc, self.assembly, self.on_done = doc, assembly, on_done
        self.labels = dict(parts)
        self.form = QtWidgets.QWidget()
        self.form.setWindowTitle("Design cone joints")
        lay = QtWidgets.QFormLayout(self.form)
        self.alpha = QtWidgets.QDoubleSpinBox()
        self.alpha.setRange(0.0, 60.0)
        self.alpha.setValue(5.0)
        self.alpha.setSuffix(" deg")
        self.alpha.setToolTip("every part must come out within a cone of at least this half-angle")
        self.no_alpha = QtWidgets.QCheckBox("none")
        self.no_alpha.setToolTip("no assemblability goal")
        self.no_alpha.toggled.connect(lambda on: self.alpha.setEnabled(not on))
        self.joint_type = QtWidgets.QComboBox()
        self.joint_type.addItems(["auto", "n", "z"])
        self.lateral = QtWidgets.QDoubleSpinBox()
        self.lateral.setRange(0.0, 45.0)
        self.lateral.setSuffix(" deg")
        self.lateral.setToolTip("also stand with gravity tilted by this angle in any direction (0: off)")
        self.support_free = QtWidgets.QCheckBox("support-free")
        self.support_free.setToolTip("every stage of the assembly sequence stands without support")
        self.key = QtWidgets.QComboBox()
        self.key.addItem(GRAVITY, None)
        for name, label in parts:
            self.key.addItem(label, name)
        self.key.setToolTip("single-key interlocking: this part goes in last and locks all others")
        self.mortise_tenon = QtWidgets.QCheckBox("mortise-and-tenon")
        self.mortise_tenon.setToolTip("build each joint as its tilted mortise-and-tenon variant "
                                      "(MOCCA Fig. 16d; 3D: a block over the patch)")
        self.min_radius = QtWidgets.QDoubleSpinBox()
        self.min_radius.setRange(0.0, 100.0)
        self.min_radius.setDecimals(3)
        self.min_radius.setSuffix(" mm")
        self.min_radius.setToolTip("smallest bend radius of a 2D joint (an end mill's; above any fit clearance)")
        self.sequence = QtWidgets.QLineEdit()
        self.sequence.setPlaceholderText("default: grounded parts, then the assembly's order")
        self.sequence.setToolTip("assembly order: part labels (or names), comma-separated; parts left out go "
                                 "in after the listed ones (before the key), grounded ones before them")
        self.iterations = QtWidgets.QSpinBox()
        self.iterations.setRange(1, 20)
        self.iterations.setValue(4)
        self.iterations.setToolTip("kinematic design / geometric realisation rounds at most")
        lay.addRow("Assemblability cone", self.alpha)
        lay.addRow("", self.no_alpha)
        lay.addRow("Joint type", self.joint_type)
        lay.addRow("Lateral stability", self.lateral)
        lay.addRow("", self.support_free)
        lay.addRow("Interlocking key", self.key)
        lay.addRow("", self.mortise_tenon)
        lay.addRow("Minimum bend radius", self.min_radius)
        lay.addRow("Assembly sequence", self.sequence)
        lay.addRow("Iterations", self.iterations)

    def options(self) -> dict:
        """The values set; a sequence naming no part of the assembly is a ModelError."""
        from freecad_cone.model import parse_part_names

        sequence = parse_part_names(self.sequence.text(), self.labels, "Assembly sequence", self.assembly.Label)
        return design_options(None if self.no_alpha.isChecked() else self.alpha.value(),
                              self.joint_type.currentText(), self.lateral.value(), self.support_free.isChecked(),
                              self.key.currentData(), self.mortise_tenon.isChecked(), self.min_radius.value(),
                              sequence, self.iterations.value())

    def accept(self):
        import FreeCADGui as Gui

        options = {}
        if not _common.run_safely("Design cone joints", lambda: options.update(self.options())):
            return False  # the panel stays open to correct the value
        Gui.Control.closeDialog()
        _common.run_safely("Design cone joints", lambda: self.on_done(self.doc, self.assembly, options))
        return True

    def reject(self):
        import FreeCADGui as Gui

        Gui.Control.closeDialog()
        return True


def show(doc, assembly, on_done) -> DesignPanel | None:
    """Open the panel (headless: None, and the caller runs with the defaults)."""
    if not App.GuiUp:
        return None
    import FreeCADGui as Gui

    from freecad_cone.errors import ModelError
    from freecad_cone.fc.reader import read_assembly

    if Gui.Control.activeDialog():
        raise ModelError("another task panel is open: close it first")
    model = read_assembly(doc, assembly.Name, with_brep=False, mass_properties=False)
    parts = [(p.name, p.label or p.name) for p in model.parts.values()]
    panel = DesignPanel(doc, assembly, parts, on_done)
    Gui.Control.showDialog(panel)
    return panel
