"""Cone_Stability: equilibrium, assemblability and tilt of the active assembly (MOCCA)."""

from . import _common


class Command(_common.AssemblyCommand):
    icon = "Cone_Stability"
    menu = "Stability analysis"
    tooltip = "Contacts, equilibrium under gravity, disassembly cones and tilt; adds a StabilityReport"

    def run(self, doc, assembly):
        from freecad_cone.fc.reader import read_assembly
        from freecad_cone.fc.reports import add_points_feature, add_report
        from freecad_cone.fc.writer import transaction
        from freecad_cone.motion import analyse_stability

        # planar (3 DOF per part) when the parts are prisms along one axis, as `design` and the CLI's
        # `stability` judge them; the tilt sweep tilts out of their plane, so with it "auto" stays 3D
        result = analyse_stability(read_assembly(doc, assembly.Name, with_brep=True), tilt=True, planar="auto")
        d = result.to_dict()
        with transaction(doc, "freecad-cone: stability report"):
            rep = add_report(doc, "StabilityReport", d, {
                "Equilibrium": bool(d["equilibrium"]), "Energy": float(d["energy"]),
                "Contacts": int(d["contacts"]), "TiltAngle": float(d.get("tilt_angle_deg") or 0.0),
                "Parts": d["parts"], "Analysis": d["analysis"],
            })
            add_points_feature(doc, "StabilityContacts", [c.points for c in result.contacts])
        _common.show_result(self.menu, result.summary() + f"\nreport: {rep.Label}")
