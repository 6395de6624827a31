"""GUI tier: runs inside a real FreeCAD 1.0 window (under Xvfb)."""

import contextlib
import importlib
import json
import os

import FreeCAD as App
import FreeCADGui as Gui
import pytest
from PySide import QtWidgets

ARTIFACTS = os.environ.get("FREECAD_CONE_ARTIFACTS", os.path.join(os.getcwd(), "artifacts"))
REPO = os.environ["FREECAD_CONE_REPO"]


@pytest.fixture(scope="module")
def workbench():
    assert "ConeWorkbench" in Gui.listWorkbenches()
    Gui.activateWorkbench("ConeWorkbench")
    QtWidgets.QApplication.processEvents()
    return Gui.activeWorkbench()


def _report_text() -> str:
    mw = Gui.getMainWindow()
    view = mw.findChild(QtWidgets.QTextEdit, "Report view")
    return view.toPlainText() if view else ""


def test_workbench_activates(workbench):
    assert workbench.name() == "ConeWorkbench"
    assert workbench.MenuText == "Cone"
    assert os.path.isfile(workbench.Icon)


def test_commands_registered_with_icons(workbench):
    from freecad_cone.fc import gui

    names = [n for n, _ in gui.commands_package().COMMANDS]
    assert names, "no commands"
    for name in names:
        cmd = Gui.Command.get(name)
        assert cmd is not None, name
        info = cmd.getInfo()
        assert os.path.isfile(info["pixmap"]), (name, info["pixmap"])
        assert info["menuText"]


def test_menu_and_toolbar(workbench):
    mw = Gui.getMainWindow()
    menus = [a.text().replace("&", "") for a in mw.menuBar().actions()]
    assert "Cone" in menus
    bars = [t.windowTitle() for t in mw.findChildren(QtWidgets.QToolBar) if t.isVisible()]
    assert "Cone" in bars


def test_assembly_info_command_reports(workbench):
    os.environ["FREECAD_CONE_NO_DIALOGS"] = "1"
    doc = App.openDocument(os.path.join(REPO, "examples", "four_bar.FCStd"))
    try:
        Gui.runCommand("Cone_AssemblyInfo")
        QtWidgets.QApplication.processEvents()
        text = _report_text()
        assert "4 parts, 4 joints, 1 grounded" in text
    finally:
        App.closeDocument(doc.Name)


def test_no_errors_in_report_view(workbench):
    text = _report_text()
    bad = [line for line in text.splitlines() if ("Traceback" in line or "Error" in line) and "freecad" in line.lower()]
    assert not bad, bad


def test_screenshot(workbench):
    os.makedirs(ARTIFACTS, exist_ok=True)
    path = os.path.join(ARTIFACTS, "gui-workbench.png")
    doc = App.openDocument(os.path.join(REPO, "examples", "four_bar.FCStd"))
    try:
        Gui.SendMsgToActiveView("ViewFit")
        Gui.activeDocument().activeView().viewIsometric()
        Gui.SendMsgToActiveView("ViewFit")
        for _ in range(5):
            QtWidgets.QApplication.processEvents()
        pix = Gui.getMainWindow().grab()
        assert pix.save(path)
        view_path = os.path.join(ARTIFACTS, "gui-3dview.png")
        Gui.activeDocument().activeView().saveImage(view_path, 800, 600, "White")
    finally:
        App.closeDocument(doc.Name)
    assert os.path.getsize(path) > 10_000
    assert os.path.getsize(view_path) > 5_000


@pytest.fixture
def example(workbench, tmp_path):
    import shutil

    os.environ["FREECAD_CONE_NO_DIALOGS"] = "1"
    path = tmp_path / "four_bar.FCStd"
    shutil.copy(os.path.join(REPO, "examples", "four_bar.FCStd"), path)
    doc = App.openDocument(str(path))
    App.setActiveDocument(doc.Name)
    yield doc
    App.closeDocument(doc.Name)


def test_solve_command_writes_placements_in_one_undo_step(example):
    from freecad_cone.fc.reader import read_assembly
    from freecad_cone.fc.solving import joint_residuals

    crank = example.getObject("Crank")
    before = App.Placement(crank.Placement)
    crank.Placement = App.Placement(before.Base + App.Vector(1, 2, 3), before.Rotation)
    Gui.runCommand("Cone_Solve")
    QtWidgets.QApplication.processEvents()
    res = joint_residuals(read_assembly(example, with_brep=False))
    assert max(max(v) for v in res.values()) < 1e-9
    assert "status: redundant   DOF: 1" in _report_text()
    assert "freecad-cone: write placements" in example.UndoNames


def test_live_solve_toggles(example):
    from freecad_cone.fc import live

    Gui.runCommand("Cone_LiveSolve")
    assert live.is_active(example)
    Gui.runCommand("Cone_LiveSolve")
    assert not live.is_active(example)


@contextlib.contextmanager
def _leaning_document(name: str):
    """samples.leaning_pair_document(name), active, message boxes off; afterwards any task panel
    left open (by a failure) is closed with the document, so the next test starts clean."""
    from freecad_cone.fc import samples

    os.environ["FREECAD_CONE_NO_DIALOGS"] = "1"
    doc = samples.leaning_pair_document(name)
    try:
        doc.recompute()
        App.setActiveDocument(doc.Name)
        yield doc
    finally:
        Gui.Control.closeDialog()
        App.closeDocument(doc.Name)


def _open_panel(command: str):
    """Run ``command`` from the workbench and return the task panel it opened."""
    Gui.runCommand(command)
    QtWidgets.QApplication.processEvents()
    assert Gui.Control.activeDialog(), f"{command} opened no task panel"
    return importlib.import_module("freecad_cone_commands._panel").last_panel


def test_stability_and_rigidity_reports(example):
    panel = _open_panel("Cone_Stability")
    assert panel.options() == {"alpha_deg": 5.0, "friction": None, "tilt": True, "key": None,
                               "support_free": False, "sequence": None, "planar": "auto"}
    assert panel.accept() is True and not Gui.Control.activeDialog()
    Gui.runCommand("Cone_Rigidity")
    QtWidgets.QApplication.processEvents()
    st = example.getObject("StabilityReport")
    rg = example.getObject("RigidityReport")
    assert st is not None and rg is not None, _report_text()[-2000:]
    assert st.Contacts == 3 and st.Equilibrium is False
    assert rg.Rigid is False and rg.MechanismModes == 1 and rg.Lambda1 == 0.0
    assert example.getObject("StabilityContacts").Shape.Wires
    assert example.getObject("RigidityWorstLoad").Shape.Edges
    assert len(example.getObject("RigidityMotion").Shape.Solids) == 3  # one arrow per moving part
    deformed = example.getObject("RigidityDeformed")
    assert deformed is not None and deformed.Mesh.CountFacets > 100


def test_design_command_replaces_parts_with_cone_joint_solids(tmp_path):
    """Cone_Design from the menu on a leaning stack that topples: one undo step adds the ConeJoints
    group, the new solids are shown and the originals hidden, and the document then stands."""
    from freecad_cone.fc.reader import read_assembly
    from freecad_cone.motion import analyse_stability

    with _leaning_document("design_gui") as doc:
        panel = _open_panel("Cone_Design")
        assert panel.options() == {"alpha_deg": 5.0, "joint_type": "auto", "lateral_deg": None,
                                   "support_free": False, "key": None, "mortise_tenon": False, "min_radius": 0.0,
                                   "sequence": None, "max_iterations": 4}
        assert [panel.key.itemText(i) for i in range(1, panel.key.count())] == ["c0", "c1", "c2"]
        panel.accept()
        QtWidgets.QApplication.processEvents()
        assert not Gui.Control.activeDialog()
        group = next((o for o in doc.Objects if o.Label.startswith("ConeJoints")), None)
        assert group is not None, _report_text()[-2000:]
        assert len(group.Group) == 3
        assert all(f.ViewObject.Visibility and not f.SourcePart.ViewObject.Visibility for f in group.Group)
        assert "equilibrium: before False, after True" in _report_text() and "goals met" in _report_text()
        assert "new solids in group 'ConeJoints': c0 -> c0_cone" in _report_text()
        assert analyse_stability(read_assembly(doc, "Assembly", with_brep=True), alpha_deg=5.0).equilibrium
        assert any("cone" in n.lower() or "design" in n.lower() for n in doc.UndoNames), doc.UndoNames


def test_stability_panel_options_reach_the_report():
    """Friction, a key, support-free, a partial sequence and planar "no", set in the panel, are
    what the analysis ran with (its JSON in the report)."""
    with _leaning_document("stability_panel") as doc:
        panel = _open_panel("Cone_Stability")
        panel.friction.setValue(0.6)
        panel.tilt.setChecked(False)
        panel.key.setCurrentIndex(3)  # c2
        panel.support_free.setChecked(True)
        panel.sequence.setText("c2")
        panel.planar.setCurrentText("no")
        os.makedirs(ARTIFACTS, exist_ok=True)
        shot = os.path.join(ARTIFACTS, "gui-stability-panel.png")
        assert Gui.getMainWindow().grab().save(shot) and os.path.getsize(shot) > 10000
        assert panel.accept() is True and not Gui.Control.activeDialog()
        QtWidgets.QApplication.processEvents()
        rep = doc.getObject("StabilityReport")
        assert rep is not None, _report_text()[-2000:]
        d = json.loads(rep.Json)
        assert d["friction"] == 0.6 and d["key"] == "c2" and d["support_free"] is not None
        assert d["sequence"] == ["c0", "c2", "c1"] and d["analysis"] == "3D" and d["tilt_angle_deg"] is None
        # with μ 0.6 the offset stack still topples (friction holds no overturning)
        assert rep.Equilibrium is False and d["planar_requested"] is False


def test_export_step_command_writes_checked_files_and_leaves_the_document(tmp_path):
    """Cone_Design, then Cone_ExportStep into a new folder with a 0.1 mm clearance: one file per
    part plus assembly.step, the joints inset, and the document not changed by the export; an
    empty folder field is a message with the panel kept open."""
    from freecad_cone.design.solids import read_step, volume

    with _leaning_document("export_gui") as doc:
        design = _open_panel("Cone_Design")
        design.min_radius.setValue(0.15)  # above the clearance: the joints can be inset
        assert design.accept() is True
        QtWidgets.QApplication.processEvents()
        before, undo = sorted(o.Name for o in doc.Objects), list(doc.UndoNames)
        panel = _open_panel("Cone_ExportStep")
        assert panel.folder.text().endswith("export_gui_step")
        panel.folder.setText("  ")
        assert panel.accept() is False and Gui.Control.activeDialog()
        QtWidgets.QApplication.processEvents()
        assert "choose a folder for the STEP files" in _report_text()
        out = tmp_path / "parts"
        panel.folder.setText(str(out))
        panel.clearance.setValue(0.1)
        assert panel.accept() is True and not Gui.Control.activeDialog()
        QtWidgets.QApplication.processEvents()
        files = sorted(os.listdir(out))
        assert files == ["assembly.step", "c0_cone.step", "c1_cone.step", "c2_cone.step"], files
        assert _report_text().count("clearance 0.1 mm: ") == 2  # both joints inset
        # the inset took material away: less than the three 500 mm³ boxes, by the gap times the joints' area
        total = sum(volume(read_step(out / f)) for f in files if f != "assembly.step")
        assert 1500.0 - 20.0 < total < 1500.0 - 0.5
        assert sorted(o.Name for o in doc.Objects) == before and list(doc.UndoNames) == undo
        Gui.runCommand("Cone_AssemblyInfo")  # lists the cone joints the design recorded
        QtWidgets.QApplication.processEvents()
        assert "Cone joints:\n  c0 (cone) - c1 (cone): " in _report_text()


def test_design_panel_cancel_leaves_the_document_unchanged():
    with _leaning_document("design_cancel") as doc:
        before = sorted(o.Name for o in doc.Objects)
        undo = list(doc.UndoNames)
        panel = _open_panel("Cone_Design")
        panel.no_alpha.setChecked(True)
        panel.mortise_tenon.setChecked(True)
        panel.key.setCurrentIndex(2)
        panel.sequence.setText(" c2, c1 ")
        panel.iterations.setValue(2)
        opts = panel.options()
        assert opts["alpha_deg"] is None and opts["mortise_tenon"] and opts["key"] == "c1"
        assert opts["sequence"] == ["c2", "c1"] and opts["max_iterations"] == 2
        # a part the assembly does not have: a message, and the panel stays open to correct it
        panel.sequence.setText("c2, c9")
        assert panel.accept() is False
        QtWidgets.QApplication.processEvents()
        assert Gui.Control.activeDialog() and "Assembly sequence: 'c9' is not a part of assembly" in _report_text()
        assert sorted(o.Name for o in doc.Objects) == before and list(doc.UndoNames) == undo
        os.makedirs(ARTIFACTS, exist_ok=True)
        shot = os.path.join(ARTIFACTS, "gui-design-panel.png")
        assert Gui.getMainWindow().grab().save(shot) and os.path.getsize(shot) > 10000
        panel.reject()
        QtWidgets.QApplication.processEvents()
        assert not Gui.Control.activeDialog()
        assert sorted(o.Name for o in doc.Objects) == before and list(doc.UndoNames) == undo


def test_esc_on_the_progress_bar_cancels_the_design_and_leaves_the_document_unchanged():
    """Cone_Design shows its steps on FreeCAD's progress bar; a user who presses Esc there (here:
    an indicator whose next step raises FreeCADAbort, as FreeCAD's does then) gets a warning, and
    the document keeps its objects and undo steps."""

    class EscAtFourthCall:
        instances = []

        def __init__(self):
            self.steps, self.stopped = 0, False
            EscAtFourthCall.instances.append(self)

        def start(self, text, total):
            self.text = text

        def next(self, can_abort=False):
            self.steps += 1
            if can_abort and self.steps == 4:
                raise App.Base.FreeCADAbort("aborted by the user")

        def stop(self):
            self.stopped = True

    real = App.Base.ProgressIndicator
    with _leaning_document("design_esc") as doc:
        try:
            before, undo = sorted(o.Name for o in doc.Objects), list(doc.UndoNames)
            panel = _open_panel("Cone_Design")
            App.Base.ProgressIndicator = EscAtFourthCall
            panel.accept()
            QtWidgets.QApplication.processEvents()
            (bar,) = EscAtFourthCall.instances
            assert bar.text == "Designing cone joints" and bar.steps == 4 and bar.stopped
            assert "Design cone joints: cancelled; the document is unchanged" in _report_text()
            assert sorted(o.Name for o in doc.Objects) == before and list(doc.UndoNames) == undo
        finally:
            App.Base.ProgressIndicator = real


def _slow_joint_build(args):
    """The joints' worker body, 1.5 s longer (module level: it is pickled by name)."""
    import time

    from freecad_cone.design import pipeline

    time.sleep(1.5)
    return pipeline._real_build_remote(args)


def test_the_window_processes_events_between_the_designs_steps(monkeypatch):
    """With FreeCAD's own progress bar: while the worker processes build a joint (here made
    1.5 s slower) the engine's heartbeats let Qt process events, so a timer due 0.3 s after
    the first joint is built fires before the second is (without them the window would
    freeze from one step to the next)."""
    import time

    from PySide import QtCore

    from freecad_cone.design import pipeline
    from freecad_cone.fc import cone_joints, samples
    from freecad_cone.fc.progress import freecad_progress

    monkeypatch.setattr(pipeline, "_real_build_remote", pipeline._build_remote, raising=False)
    monkeypatch.setattr(pipeline, "_build_remote", _slow_joint_build)
    doc = samples.leaning_pair_document("design_heartbeat")
    at, fired = {}, []
    try:
        with freecad_progress("Designing cone joints") as step:
            def recording(message):
                at[message.split(": ")[-1]] = time.monotonic()
                if message.endswith("built (1 of 2)"):
                    QtCore.QTimer.singleShot(300, lambda: fired.append(time.monotonic()))
                step(message)

            recording.heartbeat = step.heartbeat
            summary = cone_joints.run_design(doc, "Assembly", alpha_deg=5.0, progress=recording)
        second = next(t for m, t in at.items() if m.endswith("built (2 of 2)"))
        assert summary["equilibrium_after"]
        assert fired and fired[0] < second, (fired, at)
    finally:
        App.closeDocument(doc.Name)
