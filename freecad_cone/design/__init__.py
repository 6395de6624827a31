"""Cone-joint design (MOCCA §5–6): parametric joint geometry, its motion cones, the design itself and
OCC solids. Never imports FreeCAD.

* :mod:`.profiles` — n-/z-type cubic-spline profiles of planar contacts, the 3D n-type bicubic
  patch (optionally sheared along a tilted u), inscribed rectangles, parameter bounds and exact
  soundness checks (pure numpy/scipy);
* :mod:`.joint_cone` — sampled generalised normals and motion/disassembly cones (Theorem 3.2);
* :mod:`.sites`, :mod:`.kinematic`, :mod:`.realize`, :mod:`.boundary` — joint sites, kinematic
  design (Eq. 13, IPOPT), geometric realisation (Eq. 18–19) and the distance-to-boundary samples;
* :mod:`.pipeline` — ``design_assembly``: the whole loop, with verdicts on the realised solids;
* :mod:`.solids` — exact B-spline joint faces, splitting two parts' union, checks, STEP (OCP);
  :mod:`.clearance` — insetting one side of a joint for fabrication.
  Only :mod:`.profiles` and :mod:`.joint_cone` are imported here (casadi and OCP are slow to
  import): import the others directly.
  Note: :mod:`.profiles` is pure numpy/scipy, but :mod:`.joint_cone` imports
  :mod:`freecad_cone.motion`, whose package imports OCP.
"""

from .joint_cone import JointCone, patch_exact_half_angle, patch_joint_cone, planar_exact_cone, planar_joint_cone
from .profiles import (
    N_TYPE,
    PARAM_NAMES,
    S_TYPE,
    Z_TYPE,
    BicubicPatch,
    PlanarFrame,
    PlanarProfile,
    SoundnessLimits,
    inscribed_rectangle,
    inset_rectangle,
    param_bounds,
    soundness,
)

__all__ = [
    "N_TYPE", "PARAM_NAMES", "S_TYPE", "Z_TYPE", "BicubicPatch", "JointCone", "PlanarFrame", "PlanarProfile",
    "SoundnessLimits",
    "inscribed_rectangle", "inset_rectangle", "param_bounds", "patch_exact_half_angle", "patch_joint_cone",
    "planar_exact_cone", "planar_joint_cone", "soundness",
]
