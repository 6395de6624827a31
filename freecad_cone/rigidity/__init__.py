"""Worst-case rigidity of assemblies with mechanical joints (Liu et al., CGF 2022) — pure Python, no FreeCAD.

    from freecad_cone.rigidity import analyse_rigidity
    result = analyse_rigidity(assembly, modes=4, suggest=3)
    print(result); result.to_dict()

Modules: materials (E, ν, density from FreeCAD strings), mesh (gmsh tetrahedra), fem (stiffness, mass),
joints (A_allow, A_k, S_k), contacts (springs at contacts between parts), system (K, J, bodies),
kinematics (zero modes: rigid, trivial, mechanisms), eigen (deflated shift-invert, nested dissection,
LOBPCG for the lumped-mass problem), analysis (the call above), reinforce (§5.2), linkage (§5.1, for
``linkage_assembly`` linkages and any assembly of bars), builders (frameworks and linkages from points
and bars).
"""

from .analysis import RigidityResult, analyse_rigidity
from .builders import framework_assembly, linkage_assembly
from .linkage import optimise_bar_linkage, optimise_linkage
from .materials import DEFAULT_MATERIAL, Material

__all__ = ["DEFAULT_MATERIAL", "Material", "RigidityResult", "analyse_framework", "analyse_rigidity",
           "framework_assembly", "linkage_assembly", "optimise_bar_linkage", "optimise_linkage"]


def analyse_framework(points, edges, radius=None, grounded=(), **kwargs) -> RigidityResult:
    """A bar-and-joint framework (points, edges) as rods with ball joints, analysed."""
    return analyse_rigidity(framework_assembly(points, edges, radius, grounded), **kwargs)
