"""Cone_Design: design cone joints for the active assembly and write them into the document (MOCCA §5-6)."""

from . import _common, _panel
from .design_panel import DesignPanel

#: the defaults of ``bin/freecad-cone design`` (used as they are when there is no GUI)
OPTIONS = {"alpha_deg": 5.0, "joint_type": "auto"}


def summary(d: dict) -> str:
    w = d.get("written", {})
    joints = d.get("joints", [])
    lines = [f"{len(joints)} cone joint(s): " + ", ".join(
        f"{'-'.join(j.get('parts', []))} {j.get('type', '?')} "
        f"({(j.get('realized') or {}).get('half_angle_deg', float('nan')):.1f} deg)" for j in joints)]
    for key in ("equilibrium_before", "equilibrium_after", "assemblable_after"):
        if key in d:
            lines.append(f"{key.replace('_', ' ')}: {d[key]}")
    if d.get("moving_after"):
        lines.append("moves after: " + ", ".join(d["moving_after"]))
    if "unmet_goals" in d:
        lines.append("goals met" if not d["unmet_goals"] else "goals NOT met: " + ", ".join(d["unmet_goals"]))
    if w.get("parts"):
        lines.append(f"new solids in group '{w['group']}': " + ", ".join(f"{a} -> {b}" for a, b in w["parts"].items()))
    for r in w.get("not_repointed", []):
        lines.append(f"joint {r['joint']} {r['reference']}: {', '.join(r['elements'])} not re-pointed "
                     f"({r.get('action', r['reason'])})")
    return "\n".join(lines)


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
