"""``analyse_rigidity``: worst-case rigidity of an assembly (paper §4.2), in one call."""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp

from ..model import Assembly
from .contacts import DEFAULT_TANGENTIAL
from .eigen import ND_MIN_PART_NODES, Eigen, choose_backend, mass_eigenpairs, ritz_shift, smallest_eigenpairs
from .kinematics import ZeroModes, body_twist_basis, describe_motion, zero_modes
from .system import FESystem, build_system

__all__ = ["RigidityResult", "analyse_rigidity", "solve_system"]


@dataclass
class RigidityResult:
    """Worst-case rigidity of an assembly. Units: mm, N, s.

    ``lambda1``: the paper's measure, the smallest non-zero eigenvalue of K + J as a plain Rayleigh
    quotient E(Δx)/|Δx|² in N/mm, 0 for a flexible assembly (as the paper's Table 1).  It falls as the
    mesh gets finer (|Δx|² sums over all nodes), so compare it only between meshes of the same size.
    ``lambda1_mass``: the same mode of (K + J)u = λMu with lumped masses, an angular frequency squared
    (s⁻²) that a finer mesh leaves nearly unchanged; 0 for a flexible assembly as well.
    ``*_substructure``: the smallest positive eigenvalue either way (what the paper optimises for
    flexible assemblies).
    """

    rigid: bool
    lambda1: float
    lambda1_substructure: float
    lambda1_mass: float
    lambda1_mass_substructure: float
    eigenvalues: list[float]
    eigenvalues_mass: list[float]
    zero_modes: list[list[dict]]
    trivial_modes: int
    rigid_body_modes: int
    moving_parts: list[str]
    worst_load: dict[str, dict]
    suggestions: list[dict]
    n_nodes: int
    n_parts: int
    n_joints: int
    time_s: dict[str, float]
    backend: str = ""
    contacts: list[dict] = field(default_factory=list)
    skipped_contacts: list[dict] = field(default_factory=list)
    optimization: dict | None = None
    warnings: list[str] = field(default_factory=list)
    displacement: np.ndarray | None = field(default=None, repr=False)  # worst-case Δx*, (n_nodes, 3)
    load: np.ndarray | None = field(default=None, repr=False)  # f = (K + J)Δx*, (n_nodes, 3)
    system: FESystem | None = field(default=None, repr=False)

    @property
    def n_mechanisms(self) -> int:
        return len(self.zero_modes)

    def to_dict(self) -> dict:
        return {
            "rigid": self.rigid,
            "lambda1": self.lambda1,
            "lambda1_substructure": self.lambda1_substructure,
            "lambda1_mass": self.lambda1_mass,
            "lambda1_mass_substructure": self.lambda1_mass_substructure,
            "eigenvalues": self.eigenvalues,
            "eigenvalues_mass": self.eigenvalues_mass,
            "zero_modes": self.zero_modes,
            "trivial_modes": self.trivial_modes,
            "rigid_body_modes": self.rigid_body_modes,
            "moving_parts": self.moving_parts,
            "worst_load": self.worst_load,
            "suggestions": self.suggestions,
            "contacts": self.contacts,
            "skipped_contacts": self.skipped_contacts,
            "optimization": self.optimization,
            "n_nodes": self.n_nodes,
            "n_parts": self.n_parts,
            "n_joints": self.n_joints,
            "time_s": self.time_s,
            "backend": self.backend,
            "units": {"lambda1": "N/mm (plain Rayleigh quotient, paper Table 1)",
                      "lambda1_mass": "1/s² (generalised, lumped mass)", "length": "mm", "force": "N"},
            "warnings": self.warnings,
        }

    def __str__(self) -> str:
        verdict = "rigid" if self.rigid else f"flexible ({self.n_mechanisms} mechanism mode(s): " + \
            ", ".join(self.moving_parts) + ")"
        return (f"{verdict}; lambda1 = {self.lambda1:.6g} N/mm (plain), lambda1_mass = {self.lambda1_mass:.6g} 1/s², "
                f"substructure {self.lambda1_substructure:.6g}; {self.trivial_modes} trivial, "
                f"{self.rigid_body_modes} rigid-body mode(s); {len(self.contacts)} contact(s) as springs; "
                f"{self.n_nodes} nodes; {self.time_s['total']:.2f} s")


@dataclass
class Solved:
    """The raw eigen-analysis of one FE system (used again by reinforcement and optimisation)."""

    zm: ZeroModes
    free: np.ndarray  # free dof indices
    A: sp.csr_matrix  # K + J on free dofs
    null: np.ndarray  # node-space null basis on free dofs
    plain: Eigen
    mass: Eigen | None
    mass_diag: np.ndarray


def deflation(system: FESystem):
    """(zero modes, free dofs, K + J on them, body twists Φ, null motions Zn, their orthonormal basis, count)."""
    zm = zero_modes(system)
    free = np.flatnonzero(np.repeat(~system.fixed, 3))
    A = system.stiffness()[free][:, free].tocsr()
    Phi = body_twist_basis(system, zm.free_bodies, zm.lengths)[free]
    Zn = Phi @ zm.null if zm.null.shape[1] else np.zeros((len(free), 0))
    Zq = la.orth(Zn) if Zn.size else Zn
    return zm, free, A, Phi, Zn, Zq, zm.null.shape[1]


def solve_system(system: FESystem, modes: int = 4, mass: bool = True, backend: str = "auto") -> Solved:
    zm, free, A, Phi, Zn, Zq, nz = deflation(system)
    largest = max(len(v) for v in system.part_nodes.values())
    if backend == "auto":
        backend = choose_backend(largest)
    # free dofs come in node triples; the coordinates select SuperLU's nested-dissection ordering
    coords = system.nodes[free[::3] // 3] if largest >= ND_MIN_PART_NODES else None
    plain = smallest_eigenpairs(A, modes, Zq, backend=backend, estimate=ritz_shift(A, Phi, nz), coords=coords)
    m = np.repeat(system.mass, 3)[free]
    eig_m = None
    if mass:
        d = 1.0 / np.sqrt(m)
        Zm = la.orth(np.sqrt(m)[:, None] * Zn) if Zn.size else Zn
        eig_m = mass_eigenpairs(A, m, modes, Zm, plain)
        if eig_m is None:  # LOBPCG did not converge: shift-invert with a factor of its own
            Am = (sp.diags(d) @ A @ sp.diags(d)).tocsr()
            eig_m = smallest_eigenpairs(Am, modes, Zm, backend=backend, coords=coords,
                                        estimate=ritz_shift(Am, sp.diags(np.sqrt(m)) @ Phi, nz))
        eig_m.vectors = d[:, None] * eig_m.vectors
        eig_m.vectors /= np.linalg.norm(eig_m.vectors, axis=0)
    plain.factor = None  # its memory (hundreds of MB on big meshes) is not needed past this point
    if eig_m is not None:
        eig_m.factor = None
    return Solved(zm, free, A, Zq, plain, eig_m, m)


def _per_part(system: FESystem, f: np.ndarray) -> dict[str, dict]:
    out = {}
    for name, idx in system.part_nodes.items():
        fi, xi = f[idx], system.nodes[idx]
        c = xi.mean(axis=0)
        out[name] = {"force": fi.sum(axis=0).tolist(), "torque": np.cross(xi - c, fi).sum(axis=0).tolist(),
                     "about": c.tolist()}
    return out


def analyse_rigidity(assembly: Assembly, modes: int = 4, suggest: int = 0, optimize: bool = False,
                     element_size: float | dict | None = None, joint_stiffness: dict | None = None,
                     joint_radius: float | None = None, mass: bool = True, backend: str = "auto",
                     between: tuple[str, str] | None = None, keep_system: bool = True, contacts: bool = True,
                     contact_stiffness: float | None = None,
                     contact_tangential: float = DEFAULT_TANGENTIAL) -> RigidityResult:
    """Worst-case rigidity of ``assembly`` at its current poses (Liu et al. 2022, §4).

    ``modes``: non-zero eigenpairs to compute; ``suggest``: number of reinforcing bars to propose
    (§5.2), between the parts ``between`` or automatically between nearby parts; ``optimize``: run the
    linkage geometry optimisation (§5.1) when the assembly is a linkage of straight bars.
    ``element_size`` (mm, or {part: mm}), ``joint_stiffness`` ({joint: N/m or {direction: N/m}}) and
    ``joint_radius`` (mm) are passed to ``build_system``.  ``backend``: "auto", "pardiso" or "superlu".
    ``contacts``: springs at the contacts between parts that share no joint (``contacts.py``: bilateral
    normal springs of ``contact_stiffness`` N/mm³, default E/h, and tangential ones ``contact_tangential``
    times as stiff).
    """
    with _single_threaded_blas():
        return _analyse(assembly, modes, suggest, optimize, element_size, joint_stiffness, joint_radius, mass,
                        backend, between, keep_system, dict(contacts=contacts, contact_stiffness=contact_stiffness,
                                                            contact_tangential=contact_tangential))


def _single_threaded_blas():
    """The dense algebra here is small (≤ a few hundred unknowns), where OpenBLAS's thread pool only costs:
    on these 2-core machines under load, 25× slower SVDs and eigh with 2 threads than with 1."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _analyse(assembly, modes, suggest, optimize, element_size, joint_stiffness, joint_radius, mass, backend,
             between, keep_system, contact_options) -> RigidityResult:
    t0 = time.perf_counter()
    system = build_system(assembly, element_size, joint_stiffness, joint_radius, **contact_options)
    t1 = time.perf_counter()
    solved = solve_system(system, modes, mass, backend)
    t2 = time.perf_counter()
    result = result_from(system, solved)
    if suggest:
        from .reinforce import suggest_bars

        result.suggestions = suggest_bars(system, solved, suggest, between=between, backend=backend)
    if optimize:
        from .linkage import optimise_assembly_linkage

        result.optimization = optimise_assembly_linkage(assembly, element_size=element_size)
    t3 = time.perf_counter()
    result.time_s = {"mesh": system.time_mesh, "stiffness": system.time_stiffness, "contacts": system.time_contacts,
                     "eigen": t2 - t1, "total": t3 - t0}
    result.warnings = list(assembly.warnings) + system.warnings
    if not keep_system:
        result.system = None
    return result


def result_from(system: FESystem, solved: Solved) -> RigidityResult:
    zm, plain, em = solved.zm, solved.plain, solved.mass
    rigid = zm.n_mechanisms == 0
    lam = float(plain.values[0]) if len(plain.values) else 0.0
    lam_m = float(em.values[0]) if em is not None and len(em.values) else 0.0
    motions = [describe_motion(system, zm, zm.mechanisms[:, i]) for i in range(zm.n_mechanisms)]
    moving = sorted({m["part"] for mode in motions for m in mode})
    u = np.zeros(3 * system.n_nodes)
    f = np.zeros(3 * system.n_nodes)
    if len(plain.values):
        u[solved.free] = plain.vectors[:, 0]
        f[solved.free] = solved.A @ plain.vectors[:, 0]
    return RigidityResult(
        rigid=rigid, lambda1=lam if rigid else 0.0, lambda1_substructure=lam,
        lambda1_mass=lam_m if rigid else 0.0, lambda1_mass_substructure=lam_m,
        eigenvalues=[float(v) for v in plain.values],
        eigenvalues_mass=[] if em is None else [float(v) for v in em.values],
        zero_modes=motions, trivial_modes=zm.trivial, rigid_body_modes=zm.rigid, moving_parts=moving,
        worst_load=_per_part(system, f.reshape(-1, 3)), suggestions=[], n_nodes=system.n_nodes,
        n_parts=len(system.part_nodes), n_joints=len(system.joints),
        time_s={}, backend=plain.backend, contacts=[c.to_dict() for c in system.contacts],
        skipped_contacts=list(system.skipped_contacts), displacement=u.reshape(-1, 3), load=f.reshape(-1, 3),
        system=system)
