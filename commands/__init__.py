"""GUI commands of the Cone workbench: one module per command, each thin (gather input,
call the engine, write back). Loaded by freecad_cone.fc.gui as ``freecad_cone_commands``."""

from importlib import import_module

#: (command name, module) in menu and toolbar order
COMMANDS = [
    ("Cone_AssemblyInfo", "assembly_info"),
    ("Cone_Solve", "solve_incremental"),
    ("Cone_LiveSolve", "live_solve"),
    ("Cone_Stability", "stability_report"),
    ("Cone_Design", "design_cone_joints"),
    ("Cone_ExportStep", "export_step"),
    ("Cone_Rigidity", "rigidity_report"),
]


def all_commands():
    for name, module in COMMANDS:
        yield name, import_module(f"{__name__}.{module}").Command()
