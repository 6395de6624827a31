"""Cone_Design: design cone joints for the active assembly and write them into the document (MOCCA §5-6)."""

from . import _common, _panel
from .design_panel import DesignPanel

#: the defaults of ``bin/freecad-cone design`` (used as they are when there is no GUI)
OPTIONS = {"alpha_deg": 5.0, "joint_type": "auto"}


def summary(d: dict) -> str:
    """The design's summary (as ``bin/freecad-cone design`` prints it) and what was written."""
    from freecad_cone.fc.cone_joints import format_written

    return "\n".join([d["summary"], *format_written(d.get("written", {}))])


class Command(_panel.PanelCommand):
    icon = "Cone_Design"
    menu = "Design cone joints"
    tooltip = ("Design cone joints so the assembly stands (or interlocks) and comes apart: options in a "
               "task panel; the new solids replace the parts in a ConeJoints group, in one undo step")
    panel_class = DesignPanel
    defaults = OPTIONS

    def apply(self, doc, assembly, options: dict):
        from freecad_cone.fc.cone_joints import run_design
        from freecad_cone.fc.progress import freecad_progress

        with freecad_progress("Designing cone joints") as step:
            d = run_design(doc, assembly.Name, progress=step, **options)
        _common.show_result(self.menu, summary(d))
