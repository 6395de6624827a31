"""Parts as FEM: linear tetrahedra against beam theory, masses, the eigen solvers against dense algebra."""

import numpy as np
import pytest
import scipy.sparse.linalg as sla

from freecad_cone.model import Assembly, Part, Pose
from freecad_cone.rigidity.analysis import analyse_rigidity
from freecad_cone.rigidity.builders import brep_text
from freecad_cone.rigidity.eigen import smallest_eigenpairs
from freecad_cone.rigidity.fem import lumped_mass, tet_stiffness
from freecad_cone.rigidity.materials import DEFAULT_MATERIAL, Material, material_of
from freecad_cone.rigidity.mesh import mesh_brep

L, A_SIDE = 100.0, 10.0
STEEL = {"YoungsModulus": "210000 MPa", "PoissonRatio": "0.3", "Density": "7900 kg/m^3"}


def beam_brep():
    import cadquery as cq

    return brep_text(cq.Workplane().box(L, A_SIDE, A_SIDE))


def test_material_strings_as_freecad_stores_them():
    m = material_of(STEEL)
    assert m.E == pytest.approx(210000.0) and m.nu == pytest.approx(0.3)
    assert m.density == pytest.approx(7.9e-9)  # tonne/mm³
    assert material_of({"YoungsModulus": "2.3 GPa"}).E == pytest.approx(2300.0)
    assert material_of({}) is DEFAULT_MATERIAL
    with pytest.raises(ValueError):
        material_of({"YoungsModulus": "12 furlongs"})


def _cantilever(h, mat):
    mesh = mesh_brep(beam_brep(), h)
    K = tet_stiffness(mesh, mat).tocsc()
    x = mesh.nodes
    clamped = np.flatnonzero(x[:, 0] < -L / 2 + 1e-6)
    tip = np.flatnonzero(x[:, 0] > L / 2 - 1e-6)
    free = np.setdiff1d(np.arange(3 * len(x)), (3 * clamped[:, None] + np.arange(3)).ravel())
    lu = sla.splu(K[free][:, free])
    out = []
    for d in (0, 1):
        f = np.zeros(3 * len(x))
        f[3 * tip + d] = 1.0 / len(tip)  # 1 N spread over the tip face
        u = np.zeros(3 * len(x))
        u[free] = lu.solve(f[free])
        out.append(1.0 / u[3 * tip + d].mean())
    return out, mesh


def test_beam_axial_and_bending_stiffness_match_beam_theory():
    mat = Material(1000.0, 0.3, 1e-9)
    (k_axial, k_bend), mesh = _cantilever(1.0, mat)
    area, inertia, shear = A_SIDE**2, A_SIDE**4 / 12, mat.E / (2 * (1 + mat.nu))
    assert abs(mesh.volumes.sum() - L * area) < 1e-6 * L * area
    assert k_axial == pytest.approx(mat.E * area / L, rel=0.05)
    timoshenko = 1.0 / (L**3 / (3 * mat.E * inertia) + L / (5 / 6 * shear * area))
    assert k_bend == pytest.approx(timoshenko, rel=0.05)
    # linear tetrahedra are too stiff in bending on a coarse mesh: the error must shrink with h
    (_, k_coarse), _ = _cantilever(2.5, mat)
    assert k_coarse > 1.1 * timoshenko > k_bend / 1.05


def test_lumped_mass_is_the_part_mass():
    mesh = mesh_brep(beam_brep(), 3.0)
    m = lumped_mass(mesh, material_of(STEEL))
    assert m.sum() == pytest.approx(L * A_SIDE**2 * 7.9e-9, rel=1e-9)
    assert (m > 0).all()


def _single_beam(h):
    part = Part("Beam", "Beam", Pose.from_axis_angle([0, 0, 1], 0.3, [5, 6, 7]), brep=beam_brep(), material=STEEL)
    return analyse_rigidity(Assembly("One", parts={"Beam": part}), modes=2, element_size=h)


def test_free_beam_lambda_mass_is_mesh_independent_and_plain_lambda_is_not():
    coarse, fine = _single_beam(2.5), _single_beam(1.67)
    assert coarse.rigid and coarse.rigid_body_modes == 6 and coarse.trivial_modes == 0
    assert fine.n_nodes > 2 * coarse.n_nodes
    assert abs(fine.lambda1_mass / coarse.lambda1_mass - 1) < 0.10
    # first free-free bending mode: ω² = (4.730)⁴ EI / (ρ A L⁴)
    E, rho = 210000.0, 7.9e-9
    omega2 = 4.730**4 * E * A_SIDE**4 / 12 / (rho * A_SIDE**2 * L**4)
    assert fine.lambda1_mass == pytest.approx(omega2, rel=0.12)
    assert fine.eigenvalues_mass[1] == pytest.approx(fine.lambda1_mass, rel=0.02)  # square section: a pair
    # the paper's plain Rayleigh quotient E/|Δx|² drops roughly with the number of nodes
    assert fine.lambda1 < 0.7 * coarse.lambda1


def _small_system():
    import cadquery as cq

    mesh = mesh_brep(brep_text(cq.Workplane().box(40, 10, 6)), 3.0)
    K = tet_stiffness(mesh, DEFAULT_MATERIAL)
    return mesh, K


def test_deflated_shift_invert_matches_dense_eigh():
    from freecad_cone.rigidity.twists import rigid_basis

    mesh, K = _small_system()
    Z, _ = np.linalg.qr(rigid_basis(mesh.nodes, mesh.nodes.mean(0), 10.0))
    dense = np.linalg.eigh(K.toarray())[0]
    assert np.abs(dense[:6]).max() < 1e-8 * dense[-1]  # six rigid-body modes
    for backend in ("superlu",) + (("pardiso",) if _has_pardiso() else ()):
        eig = smallest_eigenpairs(K, 5, Z, backend=backend)
        assert np.allclose(eig.values, dense[6:11], rtol=1e-8)
        r = K @ eig.vectors - eig.vectors * eig.values
        assert np.abs(r).max() < 1e-6 * dense[10]
        assert np.abs(Z.T @ eig.vectors).max() < 1e-8


def _has_pardiso():
    try:
        import pypardiso  # noqa: F401
    except ImportError:
        return False
    return True


def test_nested_dissection_ordering_solves_the_same_with_less_fill():
    import cadquery as cq
    import scipy.sparse as sp

    from freecad_cone.rigidity.eigen import Factor, nested_dissection, node_graph

    mesh = mesh_brep(brep_text(cq.Workplane().box(40, 20, 20)), 2.0)
    K = tet_stiffness(mesh, DEFAULT_MATERIAL)
    B = K + 1e-6 * K.diagonal().max() * sp.identity(K.shape[0])
    order = nested_dissection(node_graph(B), mesh.nodes)
    assert np.array_equal(np.sort(order), np.arange(len(mesh.nodes)))
    nd, mmd = Factor(B, "superlu", mesh.nodes), Factor(B, "superlu")
    b = np.random.default_rng(0).standard_normal((K.shape[0], 2))
    x = nd.solve(b)
    assert np.abs(B @ x - b).max() < 1e-9 * np.abs(b).max()
    assert np.allclose(x, mmd.solve(b), rtol=1e-8, atol=1e-12 * np.abs(x).max())
    assert nd._lu.L.nnz < 0.95 * mmd._lu.L.nnz


@pytest.mark.parametrize("case", ["braced linkage", "beam"])
def test_lumped_mass_modes_from_the_shared_factor_match_their_own_shift_invert(case):
    """solve_system gets the lumped-mass eigenpairs by LOBPCG preconditioned with the plain problem's
    factor; the reference factorises D(K+J)D itself (the method before)."""
    import scipy.linalg as la
    import scipy.sparse as sp

    from freecad_cone.rigidity.analysis import solve_system
    from freecad_cone.rigidity.builders import linkage_assembly
    from freecad_cone.rigidity.system import build_system

    if case == "beam":
        part = Part("Beam", "Beam", Pose(), brep=beam_brep(), material=STEEL)
        system = build_system(Assembly("One", parts={"Beam": part}), element_size=2.5)
    else:  # stiff joints (1e8 N/m along the pins) next to soft ones: the hard case for iterative solvers
        square = [(0, 0, 0), (100, 0, 0), (100, 100, 0), (0, 100, 0)]
        system = build_system(linkage_assembly(square, [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]]), element_size=5.0)
    solved = solve_system(system, modes=4)
    assert solved.mass.backend.startswith("lobpcg")
    m = solved.mass_diag
    d = 1.0 / np.sqrt(m)
    Am = (sp.diags(d) @ solved.A @ sp.diags(d)).tocsr()
    ref = smallest_eigenpairs(Am, 4, la.orth(np.sqrt(m)[:, None] * solved.null), backend="superlu")
    assert np.allclose(solved.mass.values, ref.values, rtol=1e-6)
    u = d * ref.vectors[:, 0]
    assert abs(u @ solved.mass.vectors[:, 0]) / np.linalg.norm(u) > 1 - 1e-6
