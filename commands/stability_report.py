"""Cone_Stability: equilibrium, assemblability, tilt and interlocking of the active assembly (MOCCA):
options in a task panel, the result in a StabilityReport and the contact polygons."""

from . import _common, _panel
from .stability_panel import StabilityPanel

#: what runs without a GUI (no panel): planar (3 DOF per part) when the parts are prisms along one
#: axis, as `design` and the CLI's `stability` judge them; the tilt sweep tilts out of their plane,
#: so with it "auto" stays 3D
OPTIONS = {"tilt": True, "planar": "auto"}


class Command(_panel.PanelCommand):
    icon = "Cone_Stability"
    menu = "Stability analysis"
    tooltip = ("Contacts, equilibrium under gravity, disassembly cones, tilt and interlocking: options in a "
               "task panel; adds a StabilityReport")
    panel_class = StabilityPanel
    defaults = OPTIONS

    def apply(self, doc, assembly, options: dict):
        from freecad_cone.fc.reader import read_assembly
        from freecad_cone.fc.reports import add_points_feature, add_report
        from freecad_cone.fc.writer import transaction
        from freecad_cone.motion import analyse_stability

        result = analyse_stability(read_assembly(doc, assembly.Name, with_brep=True), **options)
        d = result.to_dict()
        with transaction(doc, "freecad-cone: stability report"):
            rep = add_report(doc, "StabilityReport", d, {
                "Equilibrium": bool(d["equilibrium"]), "Energy": float(d["energy"]),
                "Contacts": int(d["contacts"]), "TiltAngle": float(d.get("tilt_angle_deg") or 0.0),
                "Parts": d["parts"], "Analysis": d["analysis"],
            })
            add_points_feature(doc, "StabilityContacts", [c.points for c in result.contacts])
        _common.show_result(self.menu, result.summary() + f"\nreport: {rep.Label}")
