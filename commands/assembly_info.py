"""Cone_AssemblyInfo: list the parts, joints and grounded parts the engines will see, and the cone
joints a design recorded on the parts."""

from . import _common


class Command(_common.AssemblyCommand):
    icon = "Cone_AssemblyInfo"
    menu = "Assembly info"
    tooltip = "List the parts, joints and grounded parts of the active assembly as freecad-cone reads them"

    def run(self, doc, assembly):
        from freecad_cone.cli import format_info
        from freecad_cone.fc.cone_joints import assembly_cone_joints
        from freecad_cone.fc.reader import read_assembly

        model = read_assembly(doc, assembly.Name, with_brep=False)
        _common.show_result(self.menu, format_info(model, assembly_cone_joints(doc, assembly.Name)))
