"""The options of Cone_Design as a FreeCAD task panel (the options of ``bin/freecad-cone design``).

OK runs the design (one undo step, see :func:`freecad_cone.fc.cone_joints.run_design`); Cancel
closes the panel and leaves the document as it was (:mod:`._panel`)."""

from __future__ import annotations

from . import _panel

GRAVITY = "(none: stand under gravity)"


def design_options(alpha_deg: float | None, joint_type: str, lateral_deg: float, support_free: bool,
                   key: str | None, mortise_tenon: bool, min_radius: float, sequence: list[str] | None = None,
                   max_iterations: int = 4) -> dict:
    """The panel's values as design_assembly's keyword arguments (0 lateral: off; an empty
    sequence: the default order)."""
    return {"alpha_deg": alpha_deg, "joint_type": joint_type, "lateral_deg": lateral_deg or None,
            "support_free": bool(support_free), "key": key or None, "mortise_tenon": bool(mortise_tenon),
            "min_radius": float(min_radius), "sequence": sequence or None, "max_iterations": int(max_iterations)}


class DesignPanel(_panel.OptionsPanel):
    title = "Design cone joints"

    def build(self, QtWidgets) -> None:
        lay = self.layout
        self.add_alpha(QtWidgets, "every part must come out within a cone of at least this half-angle")
        self.joint_type = QtWidgets.QComboBox()
        self.joint_type.addItems(["auto", "n", "z"])
        lay.addRow("Joint type", self.joint_type)
        self.lateral = QtWidgets.QDoubleSpinBox()
        self.lateral.setRange(0.0, 45.0)
        self.lateral.setSuffix(" deg")
        self.lateral.setToolTip("also stand with gravity tilted by this angle in any direction (0: off)")
        lay.addRow("Lateral stability", self.lateral)
        self.support_free = QtWidgets.QCheckBox("support-free")
        self.support_free.setToolTip("every stage of the assembly sequence stands without support")
        lay.addRow("", self.support_free)
        self.add_key(QtWidgets, GRAVITY, "single-key interlocking: this part goes in last and locks all others")
        self.mortise_tenon = QtWidgets.QCheckBox("mortise-and-tenon")
        self.mortise_tenon.setToolTip("build each joint as its tilted mortise-and-tenon variant "
                                      "(MOCCA Fig. 16d; 3D: a block over the patch)")
        lay.addRow("", self.mortise_tenon)
        self.min_radius = QtWidgets.QDoubleSpinBox()
        self.min_radius.setRange(0.0, 100.0)
        self.min_radius.setDecimals(3)
        self.min_radius.setSuffix(" mm")
        self.min_radius.setToolTip("smallest bend radius of a 2D joint (an end mill's; above any fit clearance)")
        lay.addRow("Minimum bend radius", self.min_radius)
        self.add_sequence(QtWidgets, "default: grounded parts, then the assembly's order",
                          "assembly order: part labels (or names), comma-separated; parts left out go in after "
                          "the listed ones (before the key), grounded ones before them")
        self.iterations = QtWidgets.QSpinBox()
        self.iterations.setRange(1, 20)
        self.iterations.setValue(4)
        self.iterations.setToolTip("kinematic design / geometric realisation rounds at most")
        lay.addRow("Iterations", self.iterations)

    def options(self) -> dict:
        """The values set; a sequence naming no part of the assembly is a ModelError."""
        return design_options(self.alpha_value(), self.joint_type.currentText(), self.lateral.value(),
                              self.support_free.isChecked(), self.key.currentData(), self.mortise_tenon.isChecked(),
                              self.min_radius.value(), self.sequence_value(), self.iterations.value())

