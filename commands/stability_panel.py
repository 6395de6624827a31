"""The options of Cone_Stability as a FreeCAD task panel (those of ``bin/freecad-cone stability``).

OK runs the analysis and adds its report (one undo step); Cancel closes the panel and leaves the
document as it was (:mod:`._panel`)."""

from __future__ import annotations

from . import _panel

NO_KEY = "(none)"
PLANAR = {"auto": "auto", "yes": True, "no": False}  # the combo's text -> analyse_stability's planar


def stability_options(alpha_deg: float | None, friction: float, tilt: bool, key: str | None, support_free: bool,
                      sequence: list[str] | None, planar: str) -> dict:
    """The panel's values as analyse_stability's keyword arguments (friction 0: frictionless)."""
    return {"alpha_deg": alpha_deg, "friction": float(friction) or None, "tilt": bool(tilt), "key": key or None,
            "support_free": bool(support_free), "sequence": sequence or None, "planar": PLANAR[planar]}


class StabilityPanel(_panel.OptionsPanel):
    title = "Stability analysis"

    def build(self, QtWidgets) -> None:
        lay = self.layout
        self.add_alpha(QtWidgets, "a part is assemblable when it comes out within a cone of this half-angle")
        self.friction = QtWidgets.QDoubleSpinBox()
        self.friction.setRange(0.0, 5.0)
        self.friction.setDecimals(3)
        self.friction.setSingleStep(0.05)
        self.friction.setSpecialValueText("0 (frictionless, as MOCCA)")
        self.friction.setToolTip("Coulomb friction coefficient at every contact")
        lay.addRow("Friction", self.friction)
        self.tilt = QtWidgets.QCheckBox("tilt sweep")
        self.tilt.setChecked(True)
        self.tilt.setToolTip("the smallest tilt of gravity, over every azimuth, that breaks equilibrium")
        lay.addRow("", self.tilt)
        self.add_key(QtWidgets, NO_KEY, "test single-key interlocking with this part as the key")
        self.support_free = QtWidgets.QCheckBox("support-free")
        self.support_free.setToolTip("is every stage of the assembly sequence in equilibrium?")
        lay.addRow("", self.support_free)
        self.add_sequence(QtWidgets, "default: grounded parts, then the assembly's order",
                          "assembly order for the disassembly cones: part labels (or names), comma-separated; "
                          "parts left out go in after the listed ones, grounded ones before them")
        self.planar = QtWidgets.QComboBox()
        self.planar.addItems(list(PLANAR))
        self.planar.setToolTip("3 DOF per part in the plane of prisms along one axis: auto when the parts are "
                               "such prisms, gravity is in their plane and no tilt sweep leaves it; yes (an error "
                               "if not possible); no (always 3D)")
        lay.addRow("Planar analysis", self.planar)

    def options(self) -> dict:
        """The values set; a sequence naming no part of the assembly is a ModelError."""
        return stability_options(self.alpha_value(), self.friction.value(), self.tilt.isChecked(),
                                 self.key.currentData(), self.support_free.isChecked(), self.sequence_value(),
                                 self.planar.currentText())

