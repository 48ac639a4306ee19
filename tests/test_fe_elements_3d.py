"""The 3D FE elements and kernels (tlsph.fe.elements.Tet4, Hex8; tlsph.fe.assembly): patch tests on distorted meshes
(a linear field gives F exactly, a uniform stress no interior force), hex8's uniform gradient (FB's b = dV/dx / V,
not the centre gradient), its Flanagan-Belytschko hourglass control (zero for linear fields, the 12 modes excited
and held, the null space the rigid motions alone), the lumped mass against scikit-fem's consistent mass, the stable
step (each element's bound at or below the power-iteration limit, the factor between them, and a central-difference
loop that grows at 1.05 times the limit and stays bounded at 0.95), thread-count independence, and the refusal of
inverted and zero-volume cells by index.

Meshes: a structured grid of cubes (side H) whose node coordinates are moved at random by up to 20 % of the spacing
(fixed seeds) wherever they are not on the box's boundary (interior nodes in x, y, z; face nodes within their face;
edge nodes along their edge: the faces stay planes), the unit cube in 2 x 2 x 2 hexahedra with its interior node
moved, tetrahedra by splitting each hexahedron of the grid into Kuhn's six around its diagonal 0-6 (conforming), and
gmsh's tetrahedral mesh of a box."""

from __future__ import annotations

import gmsh
import numba
import numpy as np
import pytest
from skfem import Basis, BilinearForm, ElementHex1, ElementTetP1, MeshHex, MeshTet, asm

from tlsph.errors import InputError
from tlsph.fe import assembly as A
from tlsph.fe.elements import ELEMENTS, Hex8, Tet4, for_cell_type

E, NU, RHO = 3.0e4, 0.2, 2.4e-9  # MPa, -, tonne/mm^3 (concrete)
LAM = E * NU / ((1 + NU) * (1 - 2 * NU))
MU = E / (2 * (1 + NU))
M = LAM + 2 * MU  # the 3D P-wave modulus
H = 2.0  # grid spacing [mm]
BOX = (4.0, 3.0, 2.0)  # gmsh's box [mm]

# min_e dt_e / (2 / omega_max), measured (nu = 0.2; 0 and 0.45 within 0.07): tet4 on gmsh's box 0.334, on the Kuhn
# grids (20 % distortion, seeds 1-3) 0.40-0.46, undistorted 0.61; hex8 (alpha 0.1) distorted 0.52-0.53, undistorted
# 0.59 (alpha 1: 0.51, 0.58)
STEP_FACTOR = {"tet4": 0.30, "hex8": 0.45}


@pytest.fixture(autouse=True)
def one_thread():
    """One numba thread (small meshes, thousands of launches; see tests/test_fe_elements.py)."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def hex_grid(nx=4, ny=3, nz=3, jitter=0.2, seed=1):
    """Points (n, 3), hexahedra (m, 8) in VTK's order, and the interior node indices of an nx x ny x nz grid of
    cubes of side H, each coordinate strictly inside the box moved by up to ``jitter`` H."""
    xs, ys, zs = np.meshgrid(np.arange(nx + 1) * H, np.arange(ny + 1) * H, np.arange(nz + 1) * H, indexing="ij")
    P = np.stack([xs.ravel(), ys.ravel(), zs.ravel()], 1)
    inside = (P > 0.0) & (P < P.max(axis=0))
    P = P + inside * np.random.default_rng(seed).uniform(-jitter * H, jitter * H, P.shape)
    idx = np.arange(len(P)).reshape(nx + 1, ny + 1, nz + 1)
    corners = ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1))
    cells = np.stack([idx[i:nx + i, j:ny + j, k:nz + k].ravel() for i, j, k in corners], 1)
    return P, cells, np.flatnonzero(inside.all(axis=1))


KUHN = np.array([[0, 1, 2, 6], [0, 3, 2, 6], [0, 3, 7, 6], [0, 4, 7, 6], [0, 4, 5, 6], [0, 1, 5, 6]])


def kuhn(hexes):
    """Each hexahedron as Kuhn's six tetrahedra around its diagonal 0-6, each in positive order on the cube."""
    ref = (Hex8.CORNERS + 1.0) / 2.0
    out = []
    for k in KUHN:
        kk = k if np.linalg.det(ref[k[1:]] - ref[k[0]]) > 0 else k[[0, 2, 1, 3]]
        out.append(hexes[:, kk])
    return np.vstack(out)


def unit_cube_2x2x2():
    """The unit cube in 2 x 2 x 2 hexahedra, its one interior node moved off the centre."""
    P, cells, inner = hex_grid(2, 2, 2, jitter=0.0)
    P = P / (2 * H)
    assert len(inner) == 1
    P[inner[0]] += [0.13, -0.08, 0.11]
    return P, cells, inner


@pytest.fixture(scope="module")
def gmsh_box():
    """gmsh's tetrahedral mesh of the box BOX: points, tetrahedra, interior nodes."""
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.occ.addBox(0, 0, 0, *BOX)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 1.0)
        gmsh.model.mesh.generate(3)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        _, nodes = gmsh.model.mesh.getElementsByType(4)  # 4: the 4-node tetrahedron
    finally:
        gmsh.finalize()
    tags = tags.astype(np.int64)
    order = np.argsort(tags)
    pos = np.empty(tags.max() + 1, dtype=np.int64)
    pos[tags[order]] = np.arange(len(tags))
    P = xyz.reshape(-1, 3)[order]
    cells = pos[nodes.astype(np.int64)].reshape(-1, 4)
    tol = 1e-9
    inner = np.flatnonzero(((P > tol) & (P < np.array(BOX) - tol)).all(axis=1))
    return P, cells, inner


MESHES = ["tet4-gmsh", "tet4-kuhn", "hex8-grid", "hex8-cube"]


def mesh(kind, request=None, **kw):
    """Points, cells, interior nodes and operators of a named mesh."""
    if kind == "tet4-gmsh":
        P, cells, inner = request.getfixturevalue("gmsh_box")
    elif kind == "hex8-cube":
        P, cells, inner = unit_cube_2x2x2()
    else:
        P, hexes, inner = hex_grid(**kw)
        cells = kuhn(hexes) if kind.startswith("tet4") else hexes
    return P, cells, inner, ELEMENTS[kind[:4]].operators(P, cells)


def dense_stiffness(op, n):
    """K (3n, 3n) from the operator, column by column."""
    K = np.zeros((3 * n, 3 * n))
    for c in range(3 * n):
        u = np.zeros((n, 3))
        u[c // 3, c % 3] = 1.0
        K[:, c] = -op.forces(u).ravel()
    return K


# -- registry and single cells -----------------------------------------------------------------------------------------


def test_registry_3d():
    assert for_cell_type("tetra") is Tet4 and for_cell_type("hexahedron") is Hex8
    assert ELEMENTS["tet4"] is Tet4 and ELEMENTS["hex8"] is Hex8
    assert (Tet4.dim, Tet4.nodes, Tet4.points, Hex8.dim, Hex8.nodes, Hex8.points) == (3, 4, 1, 3, 8, 1)
    assert Hex8.hourglass and not Tet4.hourglass
    with pytest.raises(InputError) as e:
        for_cell_type("wedge", "body.file", "part.msh")
    assert e.value.key == "body.file" and "tetra (tet4)" in str(e.value) and "hexahedron (hex8)" in str(e.value)


def test_tet4_of_one_cell():
    P = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 4.0]])
    ops = Tet4.operators(P, np.array([[0, 1, 2, 3]]))
    B = np.array([[-1 / 2, -1 / 3, -1 / 4], [1 / 2, 0, 0], [0, 1 / 3, 0], [0, 0, 1 / 4]])
    np.testing.assert_allclose(ops.B[0, 0], B, rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(ops.w, [[4.0]], rtol=1e-15)
    np.testing.assert_allclose(ops.nodal_w, [[1.0] * 4], rtol=1e-15)
    np.testing.assert_allclose(ops.length, 1.0 / np.sqrt(np.sum(B ** 2)), rtol=1e-15)  # 2 sqrt((V/4) / (V B:B))
    assert ops.gamma.shape == (1, 0)


def _volume(x, order=4):
    """integral(det J) of a hexahedron x (8, 3) by order^3 Gauss points: an independent check of the volume."""
    g, wg = np.polynomial.legendre.leggauss(order)
    V = 0.0
    for a, wa in zip(g, wg):
        for b, wb in zip(g, wg):
            for c, wc in zip(g, wg):
                V += wa * wb * wc * Hex8.jacobian(x[None], np.array([a, b, c]))[1][0]
    return V


def test_hex8_uniform_gradient_is_dV_dx_over_V():
    # a box: the uniform gradient is the centre one, gamma = h / 8, nodal weights V / 8, length h / sqrt(3) on a cube
    C = (Hex8.CORNERS + 1.0) / 2.0
    cube = Hex8.operators(C * 2.0, np.arange(8)[None])
    np.testing.assert_allclose(cube.length, 2.0 / np.sqrt(3.0), rtol=1e-14)
    box = C * [3.0, 2.0, 1.5]
    ops = Hex8.operators(box, np.arange(8)[None])
    np.testing.assert_allclose(ops.w, [[9.0]], rtol=1e-15)
    np.testing.assert_allclose(ops.B[:, 0], Hex8.centre_gradient(box, np.arange(8)[None]), atol=1e-15)
    np.testing.assert_allclose(ops.gamma[0], Hex8.HOURGLASS_BASE / 8.0, atol=1e-15)
    np.testing.assert_allclose(ops.nodal_w, np.full((1, 8), 9.0 / 8.0), rtol=1e-15)
    # a distorted hexahedron (non-planar faces): V exact (against 4^3 Gauss points), b_a = dV/dx_a / V (V is linear
    # in each single coordinate, so the central difference is exact up to round-off), not the centre gradient
    x = box.copy()
    x[6] += [0.5, 0.3, 0.4]
    x[1] += [0.1, -0.2, 0.1]
    x[4] += [-0.2, 0.15, -0.1]
    cells = np.arange(8)[None]
    ops = Hex8.operators(x, cells)
    V = ops.w[0, 0]
    np.testing.assert_allclose(V, _volume(x), rtol=1e-14)
    d = 1e-3
    dV = np.zeros((8, 3))
    for a in range(8):
        for i in range(3):
            xp, xm = x.copy(), x.copy()
            xp[a, i] += d
            xm[a, i] -= d
            dV[a, i] = (Hex8.operators(xp, cells).w[0, 0] - Hex8.operators(xm, cells).w[0, 0]) / (2 * d)
    np.testing.assert_allclose(ops.B[0, 0], dV / V, rtol=0, atol=1e-11 * np.abs(dV / V).max())
    np.testing.assert_allclose(np.einsum("ai,aj->ij", x, ops.B[0, 0]), np.eye(3), atol=1e-14)  # sum x_a (x) b_a = I
    centre = Hex8.centre_gradient(x, cells)[0]
    np.testing.assert_allclose(np.einsum("ai,aj->ij", x, centre), np.eye(3), atol=1e-14)  # linear fields too, but
    assert np.abs(centre - ops.B[0, 0]).max() > 1e-3 * np.abs(ops.B).max()  # a different gradient
    assert np.abs(ops.nodal_w[0] / V - 0.125).max() > 0.005  # not V/8 on a distorted cell
    np.testing.assert_allclose(ops.nodal_w.sum(), V, rtol=1e-14)


# -- patch tests -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", MESHES)
def test_linear_field_gives_exact_F(kind, request):
    P, cells, _, ops = mesh(kind, request)
    G = np.random.default_rng(7).uniform(-1e-3, 1e-3, (3, 3))
    u = P @ G.T + np.array([0.3, -0.2, 0.1])  # u_i = G_ij X_j + c_i
    F = np.zeros((ops.n_cells * ops.n_points, 3, 3))
    A.deformation_gradient(u, ops.cells, ops.B, F)
    assert np.abs(F - (np.eye(3) + G)).max() / np.abs(G).max() < 1e-12
    Hg = np.zeros_like(F)
    A.displacement_gradient(u, ops.cells, ops.B, Hg)
    assert np.abs(Hg - G).max() / np.abs(G).max() < 1e-12
    A.displacement_gradient(np.tile([1.7, -3.1, 0.4], (len(P), 1)), ops.cells, ops.B, Hg)
    assert not Hg.any()  # a translation: exactly zero (the difference form)


@pytest.mark.parametrize("kind", MESHES)
def test_uniform_stress_gives_no_interior_force(kind, request):
    P, cells, inner, ops = mesh(kind, request)
    n = len(P)
    s = np.array([[2.0, 0.7, -0.4], [0.7, -1.3, 0.5], [-0.4, 0.5, 0.9]])  # MPa
    csr = A.node_element_csr(ops.cells, n)
    typical = np.abs(s).max() * np.cbrt(ops.measure.mean()) ** 2  # the stress over one cell's face [N]
    f = np.zeros((n, 3))
    A.internal_forces(np.broadcast_to(s, (ops.n_cells, 3, 3)).copy(), ops.B, ops.w, csr, f)
    assert len(inner) and np.abs(f[inner]).max() < 1e-12 * typical
    assert np.abs(f).max() > 0.05 * typical
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * typical * np.sqrt(n)
    # a diagonal stress: the nodes of each face of the box carry its traction resultant, sum f_i = -area sigma_ii n_i
    # (f_a = -sigma . integral(N_a n) dS over the boundary, exactly: the side faces' normals have no i component)
    d = np.diag([1.5, -0.5, 0.8])
    A.internal_forces(np.broadcast_to(d, (ops.n_cells, 3, 3)).copy(), ops.B, ops.w, csr, f)
    lo, hi = P.min(axis=0), P.max(axis=0)
    for i in range(3):
        area = np.prod(np.delete(hi - lo, i))
        for side, sign in ((lo[i], -1.0), (hi[i], 1.0)):
            on = np.isclose(P[:, i], side, rtol=0, atol=1e-9)
            np.testing.assert_allclose(f[on, i].sum(), -sign * area * d[i, i], rtol=1e-12)
    if kind == "hex8-grid":
        # the centre gradient fails the patch test on the distorted grid: FB's uniform gradient is needed (on the
        # 2 x 2 x 2 cube its one interior node happens to pass with either)
        Bc = np.ascontiguousarray(Hex8.centre_gradient(P, cells)[:, None])
        fc = np.zeros((n, 3))
        A.internal_forces(np.broadcast_to(s, (ops.n_cells, 3, 3)).copy(), Bc, ops.w, csr, fc)
        assert np.abs(fc[inner]).max() > 1e-4 * typical


# -- hourglass ---------------------------------------------------------------------------------------------------------


def _hourglass(P, ops, u, coeff=0.1, factor=A.NO_FACTOR):
    n, m = len(P), ops.n_cells
    k = A.hourglass_stiffness(ops, M, coeff)
    f, Q, en = np.zeros((n, 3)), A.hourglass_buffers(ops), np.zeros(m)
    assert Q.shape == (m, 4, 3) and A.hourglass_kernel(ops) is A.hourglass_forces_3d
    A.hourglass_forces_3d(u, ops.cells, ops.gamma, k, factor, A.node_element_csr(ops.cells, n), Q, en, f)
    return f, en, k


def test_hex8_hourglass_vanishes_for_linear_fields():
    P, cells, _, ops = mesh("hex8-grid")
    X = P[cells]  # (m, 8, 3)
    assert ops.gamma.shape == (len(cells), 4, 8)
    assert np.abs(np.einsum("eka,eaj->ekj", ops.gamma, X)).max() < 1e-14 * np.abs(X).max()  # gamma . X_j = 0
    assert np.abs(ops.gamma.sum(axis=2)).max() < 1e-15  # gamma . 1 = 0
    G = np.array([[1.0, -0.4, 0.2], [0.3, 0.6, -0.5], [0.1, 0.2, -0.7]]) * 1e-3
    u = P @ G.T + np.array([0.1, 0.2, -0.3])
    f, en, k = _hourglass(P, ops, u)
    scale = k.max() * np.abs(G).max() * H  # the hourglass force of a strain |G| over one cell
    assert np.abs(f).max() < 1e-12 * scale
    assert en.max() < 1e-24 * k.max() * (np.abs(G).max() * H) ** 2


def test_hex8_hourglass_modes_of_one_hex():
    cells = np.arange(8)[None]
    h = Hex8.HOURGLASS_BASE
    # a box: u_j = h^alpha (4 vectors x 3 components) has zero strain at the point; q = gamma . h = 1
    box = (Hex8.CORNERS + 1.0) / 2.0 * [3.0, 2.0, 1.5]
    # a distorted hexahedron: the zero-strain modes are h^alpha minus its linear part (u . b_k = 0 for all k)
    x = box.copy()
    x[6] += [0.5, 0.3, 0.4]
    x[1] += [0.1, -0.2, 0.1]
    x[4] += [-0.2, 0.15, -0.1]
    for P in (box, x):
        ops = Hex8.operators(P, cells)
        b = ops.B[0, 0]  # (8, 3)
        modes = h - (h @ b) @ P.T  # (4, 8): v^alpha = h^alpha - (h^alpha . b_k) X_k; = h on the box
        if P is box:
            np.testing.assert_allclose(modes, h, atol=1e-14)
        assert np.abs(modes @ b).max() < 1e-14
        op = A.ElasticOperator(ops, 8, LAM, MU)
        Hg = np.zeros((1, 3, 3))
        for alpha in range(4):
            for j in range(3):
                u = np.zeros((8, 3))
                u[:, j] = 1e-3 * modes[alpha]
                A.displacement_gradient(u, ops.cells, ops.B, Hg)
                assert np.abs(Hg).max() < 1e-15  # zero strain at the point
                assert np.abs(op.forces(u)).max() < 1e-12 * M * 1e-3 * 3.0  # no stress force: a zero-energy mode
                f, en, k = _hourglass(P, ops, u, coeff=0.2)
                assert np.sum(f * u) < 0 and en[0] > 0  # held: restoring, positive energy
                np.testing.assert_allclose(en[0], -0.5 * np.sum(f * u), rtol=1e-13)
                if P is box:  # q_alpha = gamma^alpha . h^alpha = 1, the others zero: f = -k gamma^alpha q
                    np.testing.assert_allclose(en[0], 0.5 * k[0] * 1e-6, rtol=1e-13)
                    np.testing.assert_allclose(f[:, j], -k[0] * ops.gamma[0, alpha] * 1e-3, rtol=1e-13, atol=1e-25)
        np.testing.assert_allclose(k[0], 0.5 * 0.2 * M * ops.w[0, 0] * np.sum(b * b), rtol=1e-14)
    # the per-element factor scales the force (e.g. 1 - omega)
    u = np.random.default_rng(2).normal(size=(8, 3)) * 1e-3
    f, en, _ = _hourglass(x, ops, u)
    f2, en2, _ = _hourglass(x, ops, u, factor=np.array([0.25]))
    np.testing.assert_allclose(f2, 0.25 * f, rtol=1e-15, atol=0)
    np.testing.assert_allclose(en2, 0.25 * en, rtol=1e-15)


def test_hex8_null_space_is_the_rigid_motions_with_hourglass_control():
    # one distorted hexahedron: 6 rigid motions + 12 hourglass modes without control, the 6 rigid motions with it;
    # the 2 x 2 x 2 cube with its interior node moved and a small distorted grid, likewise
    x = (Hex8.CORNERS + 1.0) / 2.0 * [3.0, 2.0, 1.5]
    x[6] += [0.5, 0.3, 0.4]
    one = (x, np.arange(8)[None])
    cube = unit_cube_2x2x2()[:2]
    grid = hex_grid(2, 2, 1, jitter=0.2, seed=3)[:2]
    for P, cells in (one, cube, grid):
        ops = Hex8.operators(P, cells)
        n = len(P)
        zero = []
        for hk in (None, A.hourglass_stiffness(ops, M, 0.1)):
            ev = np.linalg.eigvalsh(dense_stiffness(A.ElasticOperator(ops, n, LAM, MU, hk), n))
            zero.append(int(np.sum(np.abs(ev) < 1e-9 * ev.max())))
        assert zero[1] == 6 and zero[0] > 6, zero
        if P is x:
            assert zero[0] == 18


def test_hex8_hourglass_modes_of_a_patch_are_held():
    # the 3D checkerboard u_j = (-1)^(i+j+k) (FB's h^4 on every cell) on the distorted grid, all three components
    nx, ny, nz = 4, 3, 3
    P, cells, _, ops = mesh("hex8-grid")
    i, j, k = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1), indexing="ij")
    u = 1e-3 * np.outer((-1.0) ** (i + j + k).ravel(), [1.0, -0.5, 0.7])
    f, en, _ = _hourglass(P, ops, u)
    assert np.sum(f * u) < 0 and (en > 0).all()
    np.testing.assert_allclose(en.sum(), -0.5 * np.sum(f * u), rtol=1e-12)


# -- mass --------------------------------------------------------------------------------------------------------------

SKFEM_HEX = [0, 4, 3, 1, 7, 5, 2, 6]  # skfem's hexahedron node j is VTK's node SKFEM_HEX[j]


@pytest.mark.parametrize("kind", MESHES)
def test_lumped_mass_is_the_consistent_row_sum(kind, request):
    P, cells, _, ops = mesh(kind, request)
    n = len(P)
    m = A.lumped_mass(ops.cells, ops, RHO, n)
    volume = np.prod(P.max(axis=0) - P.min(axis=0))
    np.testing.assert_allclose(m.sum(), RHO * volume, rtol=1e-13)
    np.testing.assert_allclose(ops.measure.sum(), volume, rtol=1e-13)
    if kind.startswith("tet4"):
        basis = Basis(MeshTet(P.T.copy(), cells.T.copy()), ElementTetP1(), intorder=2)
    else:
        basis = Basis(MeshHex(P.T.copy(), cells[:, SKFEM_HEX].T.copy()), ElementHex1(), intorder=4)
    consistent = asm(BilinearForm(lambda u, v, w: RHO * u * v), basis)
    np.testing.assert_allclose(m, np.asarray(consistent.sum(axis=1)).ravel(), rtol=1e-12)
    np.testing.assert_allclose(ops.measure, basis.dx.sum(axis=1), rtol=1e-12)  # skfem's cell volumes
    if kind.startswith("tet4"):
        np.testing.assert_allclose(ops.nodal_w, np.repeat(ops.w / 4, 4, axis=1), rtol=1e-15)
    else:
        assert np.abs(ops.nodal_w / ops.w - 0.125).max() > 0.005


# -- stable step -------------------------------------------------------------------------------------------------------


def test_power_iteration_matches_the_dense_eigenvalue():
    for kind in ("tet4", "hex8"):
        P, hexes, _ = hex_grid(2, 2, 2, jitter=0.2, seed=4)
        cells = kuhn(hexes) if kind == "tet4" else hexes
        ops = ELEMENTS[kind].operators(P, cells)
        n = len(P)
        mass = A.lumped_mass(ops.cells, ops, RHO, n)
        hk = A.hourglass_stiffness(ops, M, 0.1) if kind == "hex8" else None
        K = dense_stiffness(A.ElasticOperator(ops, n, LAM, MU, hk), n)
        assert np.abs(K - K.T).max() < 1e-12 * np.abs(K).max()
        s = 1.0 / np.sqrt(np.repeat(mass, 3))
        exact = 2.0 / np.sqrt(np.linalg.eigvalsh(0.5 * (K + K.T) * s[:, None] * s[None, :]).max())
        lim = A.power_iteration_limit(ops, mass, LAM, MU, hk)
        assert exact * (1 - 1e-12) <= lim < exact * (1 + 1e-4), (kind, lim / exact - 1)


def _run(op, mass, u0, dt, steps):
    """Central differences v += dt f / m, u += dt v from rest; the largest mass-weighted norm of u reached."""
    u = u0.copy()
    v = np.zeros_like(u)
    norm0 = np.sqrt(np.sum(mass[:, None] * u0 ** 2))
    peak = 1.0
    for _ in range(steps):
        v += dt * op.forces(u) / mass[:, None]
        u += dt * v
        peak = max(peak, np.sqrt(np.sum(mass[:, None] * u ** 2)) / norm0)
    return peak


@pytest.mark.parametrize("name", ["tet4", "hex8"])
def test_stable_step(name, request):
    factors = []
    cases = [("grid", 0.0, 1), ("grid", 0.2, 1), ("grid", 0.2, 2), ("grid", 0.2, 3)]
    if name == "tet4":
        cases.append(("gmsh", None, None))
    for kind, jitter, seed in cases:
        if kind == "gmsh":
            P, cells, _ = request.getfixturevalue("gmsh_box")
        else:
            P, hexes, _ = hex_grid(jitter=jitter, seed=seed)
            cells = kuhn(hexes) if name == "tet4" else hexes
        ops = ELEMENTS[name].operators(P, cells)
        n = len(P)
        mass = A.lumped_mass(ops.cells, ops, RHO, n)
        for coeff in ((0.0,) if name == "tet4" else (0.1, 1.0)):
            hk = A.hourglass_stiffness(ops, M, coeff) if coeff else None
            lim = A.power_iteration_limit(ops, mass, LAM, MU, hk)
            dt = A.element_steps(ops, M, RHO, hourglass=coeff)
            assert dt.min() <= lim  # the element bound: min_e dt_e at or below 2 / omega_max
            factors.append((kind, jitter, seed, coeff, round(dt.min() / lim, 3), round(dt.max() / lim, 3)))
            assert dt.min() >= STEP_FACTOR[name] * lim, factors[-1]
            if jitter and seed == 1 and coeff <= 0.1:
                op = A.ElasticOperator(ops, n, LAM, MU, hk)
                u0 = np.random.default_rng(5).uniform(-1e-3, 1e-3, (n, 3))
                assert _run(op, mass, u0, 0.95 * lim, 1500) < 4.0  # bounded: 1/sqrt(1 - 0.95^2) = 3.2 at most
                assert _run(op, mass, u0, 1.05 * lim, 200) > 1e6  # grows
    print(name, "(mesh, jitter, seed, alpha, min_e dt_e / limit, max_e dt_e / limit):", factors)


def test_hex8_step_bound_uses_the_gram_eigenvalue():
    # on a cube the four gamma^alpha = h^alpha / 8 are orthogonal: g = 1/8, a quarter of sum |gamma^alpha|^2
    ops = Hex8.operators((Hex8.CORNERS + 1.0), np.arange(8)[None])
    np.testing.assert_allclose(A.hourglass_gram_max(ops.gamma), [0.125], rtol=1e-14)
    np.testing.assert_allclose(np.sum(ops.gamma ** 2), 0.5, rtol=1e-14)
    dt0 = A.element_steps(ops, M, RHO)
    np.testing.assert_allclose(A.element_steps(ops, M, RHO, hourglass=0.4), dt0 / np.sqrt(1.0 + 0.2 * 0.125),
                               rtol=1e-15)
    # the bound of the element's own limit, hourglass included, for any distorted cell of the grid
    P, cells, _, ops = mesh("hex8-grid")
    ratio = []
    for e in range(0, len(cells), 5):
        one = Hex8.operators(P[cells[e]], np.arange(8)[None])
        mass = A.lumped_mass(one.cells, one, RHO, 8)
        K = dense_stiffness(A.ElasticOperator(one, 8, LAM, MU, A.hourglass_stiffness(one, M, 1.0)), 8)
        s = 1.0 / np.sqrt(np.repeat(mass, 3))
        own = 2.0 / np.sqrt(np.linalg.eigvalsh(0.5 * (K + K.T) * s[:, None] * s[None, :]).max())
        ratio.append(A.element_steps(one, M, RHO, hourglass=1.0)[0] / own)
    assert max(ratio) <= 1.0 and min(ratio) > 0.4, (min(ratio), max(ratio))


# -- determinism -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["tet4", "hex8"])
def test_thread_count(name):
    P, hexes, _ = hex_grid(seed=2)
    cells = kuhn(hexes) if name == "tet4" else hexes
    ops = ELEMENTS[name].operators(P, cells)
    n = len(P)
    u = np.random.default_rng(11).uniform(-1e-3, 1e-3, (n, 3))
    k = A.hourglass_stiffness(ops, M, 0.1) if name == "hex8" else None
    threads = numba.get_num_threads()
    results = []
    try:
        for t in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(t)
            op = A.ElasticOperator(ops, n, LAM, MU, k)
            out = op.forces(u)
            results.append((out, op.F.copy()) + ((op.energy.copy(), op.Q.copy()) if k is not None else ()))
    finally:
        numba.set_num_threads(threads)
    for a, b in zip(results[0], results[-1]):
        assert np.array_equal(a, b)


# -- refusals ----------------------------------------------------------------------------------------------------------


def _refused(El, P, cells, index, words):
    with pytest.raises(InputError) as e:
        El.operators(P, cells, "body.file", "part.msh")
    msg = str(e.value)
    assert e.value.key == "body.file" and e.value.value == "part.msh"
    assert f"{El.name} cell {index}" in msg and words in msg, msg


def test_bad_3d_cells_are_refused_by_index():
    P, hexes, _ = hex_grid(3, 2, 2, jitter=0.1, seed=1)
    t = kuhn(hexes)
    bad = t.copy()
    bad[5] = bad[5, [0, 2, 1, 3]]  # two nodes swapped: inverted
    _refused(Tet4, P, bad, 5, "inverted")
    bad[9] = bad[9, [1, 0, 2, 3]]
    with pytest.raises(InputError, match=r"tet4 cell 5 \(and 1 other cell\)"):
        Tet4.operators(P, bad)
    bad = t.copy()
    bad[7, 3] = bad[7, 1]  # a repeated node
    _refused(Tet4, P, bad, 7, "zero volume")
    Pc = np.vstack([P, [[0.0, 0.0, 9.0], [1.0, 0.0, 9.0], [0.0, 1.0, 9.0], [1.0, 1.0, 9.0]]])  # coplanar
    bad = np.vstack([t, [np.arange(len(P), len(P) + 4)]])
    _refused(Tet4, Pc, bad, len(t), "zero volume")
    bad = hexes.copy()
    bad[4] = bad[4, [4, 5, 6, 7, 0, 1, 2, 3]]  # top and bottom faces swapped: mirror order
    _refused(Hex8, P, bad, 4, "inverted")
    bad = hexes.copy()
    bad[2, 6] = bad[2, 5]  # a repeated node: positive volume, det J = 0 at a corner
    _refused(Hex8, P, bad, 2, "repeated node")
    Pf = P.copy()
    c = hexes[3]
    Pf[c[6]] = 0.5 * (Pf[c[0]] + Pf[c[2]])  # corner 6 pulled down onto the bottom face's diagonal: a fold
    _refused(Hex8, Pf, hexes[[0, 3]], 1, "det J <= 0 at a corner")
    with pytest.raises(InputError):
        Hex8.operators(P, t)  # tetrahedra are no hexahedra
    with pytest.raises(InputError):
        Tet4.operators(P[:, :2], t)  # points must be (n, 3)
