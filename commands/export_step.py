"""Cone_ExportStep: the assembly's parts as fabricable STEP files, one per part (in its own
coordinates, named by label) and assembly.step, each read back and checked; with a clearance,
one side of every cone joint inset by that gap (``bin/freecad-cone export-step``).

The document is not changed. Options in a task panel: the folder and the clearance."""

from __future__ import annotations

import os

from . import _common, _panel


def default_folder(doc) -> str:
    """``<document>_step`` beside a saved document; else in the home folder."""
    if doc.FileName:
        return os.path.splitext(doc.FileName)[0] + "_step"
    return os.path.join(os.path.expanduser("~"), f"{doc.Name}_step")


class ExportPanel(_panel.OptionsPanel):
    title = "Export STEP parts"

    def build(self, QtWidgets) -> None:
        row = QtWidgets.QWidget()
        box = QtWidgets.QHBoxLayout(row)
        box.setContentsMargins(0, 0, 0, 0)
        self.folder = QtWidgets.QLineEdit(default_folder(self.doc))
        self.folder.setToolTip("the STEP files go into this folder (created if its parent exists)")
        browse = QtWidgets.QPushButton("Browse...")
        browse.clicked.connect(self._browse)
        box.addWidget(self.folder)
        box.addWidget(browse)
        self.layout.addRow("Folder", row)
        self.clearance = QtWidgets.QDoubleSpinBox()
        self.clearance.setRange(0.0, 5.0)
        self.clearance.setDecimals(3)
        self.clearance.setSingleStep(0.05)
        self.clearance.setSuffix(" mm")
        self.clearance.setToolTip("fit clearance: one side of every cone joint inset by this gap (0: none; design "
                                  "with a minimum bend radius above it)")
        self.layout.addRow("Clearance", self.clearance)

    def _browse(self):
        from PySide import QtWidgets

        start = self.folder.text() if os.path.isdir(self.folder.text()) else os.path.dirname(self.folder.text())
        chosen = QtWidgets.QFileDialog.getExistingDirectory(self.form, "Folder for the STEP files", start)
        if chosen:
            self.folder.setText(chosen)

    def options(self) -> dict:
        from freecad_cone.errors import ModelError

        folder = self.folder.text().strip()
        if not folder:
            raise ModelError("choose a folder for the STEP files")
        return {"outdir": os.path.expanduser(folder), "clearance": self.clearance.value()}


class Command(_panel.PanelCommand):
    icon = "Cone_ExportStep"
    menu = "Export STEP parts"
    tooltip = ("One checked STEP file per part and assembly.step, ready to fabricate; optionally with a fit "
               "clearance at every cone joint")
    panel_class = ExportPanel
    headless = ("Export STEP parts needs a folder: without a GUI use bin/freecad-cone export-step or "
                "freecad_cone.fc.cone_joints.export_step(doc, folder)")

    def apply(self, doc, assembly, options: dict):
        from freecad_cone.fc.cone_joints import export_step, format_export

        d = export_step(doc, options["outdir"], assembly.Name, clearance=options["clearance"])
        text = format_export(d) + "".join(f"\nwarning: {w}" for w in d["warnings"])
        _common.show_result(self.menu, text)
