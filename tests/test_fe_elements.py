"""The FE element classes and assembly kernels (tlsph.fe.elements, tlsph.fe.assembly): patch tests of tri3 and quad4
on distorted meshes (a linear field gives F exactly, a uniform stress no interior force), quad4's Flanagan-Belytschko
hourglass control (zero for linear fields, restoring for the hourglass modes, which it removes from the null space),
the lumped mass against scikit-fem's consistent mass, line2 against the 1D solver's strain to the bit, the stable
step (each element's bound at or below the power-iteration limit, the factor between them, and a central-difference
loop that grows at 1.05 times the limit and stays bounded at 0.95), thread-count independence, and the refusal of
inverted and zero-area cells.

Meshes: a structured grid of squares (side H) whose interior nodes are moved at random by up to 25 % of the spacing
(fixed seeds), triangles by splitting each quad along a diagonal."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from skfem import Basis, BilinearForm, ElementQuad1, ElementTriP1, MeshQuad, MeshTri, asm

from tlsph.body.geometry import bar_mesh
from tlsph.errors import InputError
from tlsph.fe import assembly as A
from tlsph.fe.elements import ELEMENTS, Line2, Quad4, Tri3, for_cell_type
from tlsph.fe.solver import BulkViscosity, ElementRates, _assemble, _strain_viscosity

E, NU, RHO = 3.0e4, 0.2, 2.4e-9  # MPa, -, tonne/mm^3 (concrete)
LAM = E * NU / ((1 + NU) * (1 - 2 * NU))
MU = E / (2 * (1 + NU))
M = LAM + 2 * MU  # plane strain P-wave modulus
H = 2.0  # grid spacing [mm]

# measured on the 10 x 8 grids below (seeds 1-3, 25 % distortion, nu = 0.2, plane strain), min_e dt_e / (2/omega_max):
# tri3 0.43-0.50, quad4 (alpha 0.1) 0.51-0.57; on the undistorted grids tri3 0.83, quad4 0.70 (alpha 0.1)
STEP_FACTOR = {"tri3": 0.40, "quad4": 0.45}


@pytest.fixture(autouse=True)
def one_thread():
    """One numba thread: these meshes are small, and on a loaded 2-core machine each parallel launch of two threads
    costs a millisecond (the step loops below call thousands). The thread-count test sets its own."""
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(threads)


def grid(nx=10, ny=8, jitter=0.25, seed=1):
    """Points (n, 3), quads (m, 4) counter-clockwise, and the interior node indices of an nx x ny grid of squares of
    side H, interior nodes moved by up to ``jitter`` H in x and y."""
    xs, ys = np.meshgrid(np.arange(nx + 1) * H, np.arange(ny + 1) * H, indexing="ij")
    P = np.zeros((xs.size, 3))
    P[:, 0] = xs.ravel()
    P[:, 1] = ys.ravel()
    idx = np.arange(xs.size).reshape(nx + 1, ny + 1)
    inner = idx[1:-1, 1:-1].ravel()
    P[inner, :2] += np.random.default_rng(seed).uniform(-jitter * H, jitter * H, (len(inner), 2))
    q = np.c_[idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()]
    return P, q, inner


def split(q):
    return np.vstack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])


def mesh(name, **kw):
    P, q, inner = grid(**kw)
    cells = split(q) if name == "tri3" else q
    return P, cells, inner, ELEMENTS[name].operators(P, cells)


def dense_stiffness(op, n):
    """K (2n, 2n) of the in-plane DOFs, column by column from the operator."""
    K = np.zeros((2 * n, 2 * n))
    for c in range(2 * n):
        u = np.zeros((n, 3))
        u[c // 2, c % 2] = 1.0
        K[:, c] = -op.forces(u)[:, :2].ravel()
    return K


# -- registry ----------------------------------------------------------------------------------------------------------


def test_registry():
    assert {k: v.cell_type for k, v in ELEMENTS.items()} == {"line2": "line", "tri3": "triangle", "quad4": "quad",
                                                            "tet4": "tetra", "hex8": "hexahedron"}
    assert for_cell_type("triangle") is Tri3 and for_cell_type("quad") is Quad4 and for_cell_type("line") is Line2
    with pytest.raises(InputError) as e:
        for_cell_type("wedge", "body.file", "part.msh")
    assert e.value.key == "body.file" and "wedge" in str(e.value) and "quad" in str(e.value)
    assert Quad4.hourglass and not Tri3.hourglass


# -- patch tests -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["tri3", "quad4"])
def test_linear_field_gives_exact_F(name):
    P, cells, _, ops = mesh(name)
    rng = np.random.default_rng(7)
    G = np.zeros((3, 3))
    G[:2, :2] = rng.uniform(-1e-3, 1e-3, (2, 2))
    u = P @ G.T + np.array([0.3, -0.2, 0.0])  # u_i = G_ij X_j + c_i
    F = np.zeros((ops.n_cells * ops.n_points, 3, 3))
    A.deformation_gradient(u, ops.cells, ops.B, F)
    err = np.abs(F - (np.eye(3) + G)).max() / np.abs(G).max()
    assert err < 1e-12, err
    Hg = np.zeros_like(F)
    A.displacement_gradient(u, ops.cells, ops.B, Hg)
    assert np.abs(Hg - G).max() / np.abs(G).max() < 1e-12
    # a translation: exactly zero (the difference form)
    A.displacement_gradient(np.tile([1.7, -3.1, 0.0], (len(P), 1)), ops.cells, ops.B, Hg)
    assert not Hg.any()


@pytest.mark.parametrize("name", ["tri3", "quad4"])
def test_uniform_stress_gives_no_interior_force(name):
    P, cells, inner, ops = mesh(name)
    n = len(P)
    s = np.array([[2.0, 0.7, 0.0], [0.7, -1.3, 0.0], [0.0, 0.0, 0.4]])  # MPa
    sig = np.broadcast_to(s, (ops.n_cells * ops.n_points, 3, 3)).copy()
    f = np.zeros((n, 3))
    A.internal_forces(sig, ops.B, ops.w, A.node_element_csr(ops.cells, n), f)
    typical = np.abs(s).max() * H  # a nodal force of the stress over one cell's edge [N/mm]
    assert np.abs(f[inner]).max() < 1e-12 * typical
    boundary = np.setdiff1d(np.arange(n), inner)
    assert np.abs(f[boundary]).max() > 0.1 * typical
    # the right edge carries the traction resultant: sum f = -height sigma . e_x
    right = np.flatnonzero(np.isclose(P[:, 0], P[:, 0].max()))
    height = P[:, 1].max()
    np.testing.assert_allclose(f[right].sum(axis=0), -height * s[:, 0], rtol=0, atol=1e-12 * typical)
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * typical


# -- hourglass ---------------------------------------------------------------------------------------------------------


def _hourglass(P, cells, ops, u, coeff=0.1, factor=A.NO_FACTOR):
    n, m = len(P), len(cells)
    k = A.hourglass_stiffness(ops, M, coeff)
    f, Q, en = np.zeros((n, 3)), np.zeros((m, 2)), np.zeros(m)
    A.hourglass_forces(u, ops.cells, ops.gamma, k, factor, A.node_element_csr(ops.cells, n), Q, en, f)
    return f, en, k


def test_hourglass_vanishes_for_linear_fields_on_distorted_quads():
    P, cells, _, ops = mesh("quad4")
    x, y = P[cells, 0], P[cells, 1]
    assert np.abs(np.einsum("ea,ea->e", ops.gamma, x)).max() < 1e-14 * x.max()  # gamma . X = 0
    assert np.abs(np.einsum("ea,ea->e", ops.gamma, y)).max() < 1e-14 * y.max()
    assert np.abs(ops.gamma.sum(axis=1)).max() < 1e-15
    G = np.array([[1.0, -0.4, 0.0], [0.3, 0.6, 0.0], [0.0, 0.0, 0.0]]) * 1e-3
    u = P @ G.T + np.array([0.1, 0.2, 0.0])
    f, en, k = _hourglass(P, cells, ops, u)
    scale = k.max() * np.abs(G).max() * H  # the hourglass force of a strain |G| over one cell
    assert np.abs(f).max() < 1e-12 * scale
    assert en.max() < 1e-24 * k.max() * (np.abs(G).max() * H) ** 2


def test_hourglass_mode_of_one_quad():
    # a rectangle: the one-point stress does not see the mode u_x = h = (1, -1, 1, -1); the hourglass force does
    P = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [3.0, 2.0, 0.0], [0.0, 2.0, 0.0]])
    cells = np.array([[0, 1, 2, 3]])
    ops = Quad4.operators(P, cells)
    np.testing.assert_allclose(ops.gamma[0], 0.25 * Quad4.HOURGLASS_BASE, atol=1e-15)
    u = np.zeros((4, 3))
    u[:, 0] = 1e-3 * Quad4.HOURGLASS_BASE
    op = A.ElasticOperator(ops, 4, LAM, MU)
    assert np.abs(op.forces(u)).max() < 1e-12 * M * 1e-3  # zero energy without hourglass control
    f, en, k = _hourglass(P, cells, ops, u, coeff=0.2)
    np.testing.assert_allclose(f[:, 0], -k[0] * ops.gamma[0] * 1e-3, rtol=1e-13)  # q = gamma . u = 1e-3
    np.testing.assert_allclose(en[0], 0.5 * k[0] * 1e-6, rtol=1e-13)
    np.testing.assert_allclose(k[0], 0.5 * 0.2 * M * 6.0 * np.einsum("paj,paj->", ops.B[0], ops.B[0]), rtol=1e-14)
    assert np.sum(f * u) < 0  # restoring
    # a distorted quad: still restoring, energy = -1/2 u . f (a quadratic form), the y mode too
    Pd = P.copy()
    Pd[2, :2] = [3.6, 2.5]
    opsd = Quad4.operators(Pd, cells)
    u[:, 1] = -2e-3 * Quad4.HOURGLASS_BASE
    f, en, k = _hourglass(Pd, cells, opsd, u)
    assert np.sum(f * u) < 0 and en[0] > 0
    np.testing.assert_allclose(en.sum(), -0.5 * np.sum(f * u), rtol=1e-13)
    # the per-element factor scales the force (e.g. 1 - omega)
    f2, en2, _ = _hourglass(Pd, cells, opsd, u, factor=np.array([0.25]))
    np.testing.assert_allclose(f2, 0.25 * f, rtol=1e-15, atol=0)
    np.testing.assert_allclose(en2, 0.25 * en, rtol=1e-15)


def test_hourglass_modes_of_a_patch_are_held():
    # the checkerboard u_x = (-1)^(i+j) on the distorted grid: restoring, with the energy of the quadratic form
    nx, ny = 10, 8
    P, cells, _, ops = mesh("quad4", nx=nx, ny=ny)
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    u = np.zeros((len(P), 3))
    u[:, 0] = 1e-3 * (-1.0) ** (i + j).ravel()
    f, en, k = _hourglass(P, cells, ops, u)
    assert np.sum(f * u) < 0 and (en > 0).all()
    np.testing.assert_allclose(en.sum(), -0.5 * np.sum(f * u), rtol=1e-12)
    # the null space of the assembled operator: rigid motions (3) and the hourglass modes without control, rigid
    # motions only with it, on an undistorted and a distorted small grid
    for jitter in (0.0, 0.25):
        P, cells, _, ops = mesh("quad4", nx=4, ny=3, jitter=jitter)
        n = len(P)
        zero = []
        for hk in (None, A.hourglass_stiffness(ops, M, 0.1)):
            ev = np.linalg.eigvalsh(dense_stiffness(A.ElasticOperator(ops, n, LAM, MU, hk), n))
            zero.append(int(np.sum(np.abs(ev) < 1e-9 * ev.max())))
        assert zero[0] > 3 and zero[1] == 3, (jitter, zero)


# -- mass --------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["tri3", "quad4"])
def test_lumped_mass_is_the_consistent_row_sum(name):
    P, cells, _, ops = mesh(name)
    n = len(P)
    m = A.lumped_mass(ops.cells, ops, RHO, n)
    area = P[:, 0].max() * P[:, 1].max()
    np.testing.assert_allclose(m.sum(), RHO * area, rtol=1e-14)
    np.testing.assert_allclose(ops.measure.sum(), area, rtol=1e-14)
    Mesh, Elem = (MeshTri, ElementTriP1) if name == "tri3" else (MeshQuad, ElementQuad1)
    basis = Basis(Mesh(P[:, :2].T.copy(), cells.T.copy()), Elem(), intorder=4)
    consistent = asm(BilinearForm(lambda u, v, w: RHO * u * v), basis)
    np.testing.assert_allclose(m, np.asarray(consistent.sum(axis=1)).ravel(), rtol=1e-12)
    if name == "tri3":
        np.testing.assert_allclose(ops.nodal_w, np.repeat(ops.w / 3, 3, axis=1), rtol=1e-15)
    else:  # not equal shares on a distorted quad
        assert np.abs(ops.nodal_w / ops.w - 0.25).max() > 0.02


# -- line2 = the 1D solver ---------------------------------------------------------------------------------------------


def test_line2_keeps_the_1d_solver_bits():
    mesh1 = bar_mesh(100.0, 37)
    n = len(mesh1.nodes)
    P = np.zeros((n, 3))
    P[:, 0] = mesh1.nodes
    cells = np.c_[np.arange(n - 1), np.arange(1, n)]
    ops = Line2.operators(P, cells, dx=mesh1.dx)
    u = np.zeros((n, 3))
    u[:, 0] = np.random.default_rng(3).uniform(-1e-2, 1e-2, n)
    Hg = np.zeros((n - 1, 3, 3))
    A.displacement_gradient(u, ops.cells, ops.B, Hg)
    z = np.zeros(n - 1)
    er = ElementRates(z.copy(), z.copy(), z.copy(), z.copy())
    c = np.sqrt(M / RHO)
    _strain_viscosity(u, er, BulkViscosity(np.ascontiguousarray(ops.B[:, 0, 1, 0]), mesh1.dx, RHO, c, 1.5, 0.06,
                                           False, False), 0.0)
    assert np.array_equal(Hg[:, 0, 0], er.eps)  # to the bit
    assert np.array_equal(er.eps, (u[1:, 0] - u[:-1, 0]) * (1.0 / mesh1.dx))
    # forces, mass and step agree with the 1D solver's (to round-off: the 1D solver adds sigma_i - sigma_(i-1))
    sig = np.zeros((n - 1, 3, 3))
    sig[:, 0, 0] = M * er.eps
    f = np.zeros((n, 3))
    A.internal_forces(sig, ops.B, ops.w, A.node_element_csr(ops.cells, n), f)
    f1, fv = np.zeros((n, 3)), np.zeros((n, 3))
    _assemble(sig[:, 0, 0].copy(), z, f1, fv)
    np.testing.assert_allclose(f, f1, rtol=0, atol=1e-13 * np.abs(f1).max())
    mass = A.lumped_mass(ops.cells, ops, RHO, n)
    expect = np.full(n, RHO * mesh1.dx)
    expect[[0, -1]] *= 0.5
    np.testing.assert_allclose(mass, expect, rtol=1e-15)
    dt = A.element_steps(ops, M, RHO)
    np.testing.assert_allclose(dt, mesh1.dx / c, rtol=1e-15)
    lim = A.power_iteration_limit(ops, mass, LAM, MU)
    # dx / c is the lumped 1D mesh's exact limit (its odd-even mode); the power iteration approaches it from above
    assert dt.min() <= lim < (1 + 1e-5) * dt.min()


# -- stable step -------------------------------------------------------------------------------------------------------


def test_power_iteration_matches_the_dense_eigenvalue():
    for name in ("tri3", "quad4"):
        P, cells, _, ops = mesh(name, nx=5, ny=4, seed=4)
        n = len(P)
        mass = A.lumped_mass(ops.cells, ops, RHO, n)
        hk = A.hourglass_stiffness(ops, M, 0.1) if name == "quad4" else None
        K = dense_stiffness(A.ElasticOperator(ops, n, LAM, MU, hk), n)
        s = 1.0 / np.sqrt(np.repeat(mass, 2))
        assert np.abs(K - K.T).max() < 1e-12 * np.abs(K).max()
        exact = 2.0 / np.sqrt(np.linalg.eigvalsh(0.5 * (K + K.T) * s[:, None] * s[None, :]).max())
        lim = A.power_iteration_limit(ops, mass, LAM, MU, hk)
        assert exact * (1 - 1e-12) <= lim < exact * (1 + 1e-4), (name, lim / exact - 1)
        # prescribed DOFs (the left edge fixed) remove modes: the limit can only rise, to that of the reduced K
        free = np.ones((n, 3))
        free[np.isclose(P[:, 0], 0.0)] = 0.0
        keep = free[:, :2].ravel() > 0
        Kr = (0.5 * (K + K.T) * s[:, None] * s[None, :])[np.ix_(keep, keep)]
        exact_r = 2.0 / np.sqrt(np.linalg.eigvalsh(Kr).max())
        lim_r = A.power_iteration_limit(ops, mass, LAM, MU, hk, free=free)
        assert exact_r * (1 - 1e-12) <= lim_r < exact_r * (1 + 1e-4) and exact_r >= exact * (1 - 1e-12)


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


@pytest.mark.parametrize("name", ["tri3", "quad4"])
def test_stable_step(name):
    factors = []
    # the undistorted grid too: there LS-DYNA's 2A / longest edge of tri3 lies 1.9 % above the limit
    for jitter, seed in ((0.0, 1), (0.25, 1), (0.25, 2), (0.25, 3)):
        P, cells, _, ops = mesh(name, jitter=jitter, seed=seed)
        n = len(P)
        mass = A.lumped_mass(ops.cells, ops, RHO, n)
        coeff = 0.1 if name == "quad4" else 0.0
        hk = A.hourglass_stiffness(ops, M, coeff) if coeff else None
        lim = A.power_iteration_limit(ops, mass, LAM, MU, hk)
        dt = A.element_steps(ops, M, RHO, hourglass=coeff)
        # the element bound: every dt_e is at most its element's own limit, which bounds the assembled limit from
        # below, so the step of the mesh, min_e dt_e, is at or below 2 / omega_max (a larger element's dt_e need not be)
        assert dt.min() <= lim
        factors.append((dt.min() / lim, dt.max() / lim))
        assert dt.min() >= STEP_FACTOR[name] * lim, (name, seed, dt.min() / lim)
        if jitter and seed == 1:
            op = A.ElasticOperator(ops, n, LAM, MU, hk)
            u0 = np.zeros((n, 3))
            u0[:, :2] = np.random.default_rng(5).uniform(-1e-3, 1e-3, (n, 2))
            assert _run(op, mass, u0, 0.95 * lim, 1500) < 4.0  # bounded: 1/sqrt(1 - 0.95^2) = 3.2 at most
            assert _run(op, mass, u0, 1.05 * lim, 200) > 1e6  # grows
    print(name, "(min_e, max_e) dt_e / limit:", np.round(factors, 3).tolist())


# -- determinism -------------------------------------------------------------------------------------------------------


def test_node_element_csr_and_thread_count():
    P, cells, _, ops = mesh("quad4")
    n = len(P)
    csr = A.node_element_csr(cells, n)
    assert csr.indptr[-1] == cells.size
    for i in range(n):
        e, a = csr.elem[csr.indptr[i]:csr.indptr[i + 1]], csr.local[csr.indptr[i]:csr.indptr[i + 1]]
        assert (np.diff(e) > 0).all() and (cells[e, a] == i).all()
    empty = A.node_element_csr(cells, n + 2)  # nodes in no cell: no entries, no force
    assert empty.indptr[-1] == empty.indptr[-3]
    rng = np.random.default_rng(11)
    u = np.zeros((n, 3))
    u[:, :2] = rng.uniform(-1e-3, 1e-3, (n, 2))
    k = A.hourglass_stiffness(ops, M, 0.1)
    threads = numba.get_num_threads()
    results = []
    try:
        for t in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(t)
            op = A.ElasticOperator(ops, n, LAM, MU, k)
            results.append((op.forces(u), op.F.copy(), op.energy.copy()))
    finally:
        numba.set_num_threads(threads)
    for a, b in zip(results[0], results[-1]):
        assert np.array_equal(a, b)


# -- refusals ----------------------------------------------------------------------------------------------------------


def _refused(El, P, cells, index, words):
    with pytest.raises(InputError) as e:
        El.operators(P, cells, "body.file", "panel.msh")
    msg = str(e.value)
    assert e.value.key == "body.file" and e.value.value == "panel.msh"
    assert f"cell {index}" in msg and words in msg, msg


def test_bad_cells_are_refused_by_index():
    P, q, _ = grid(4, 3)
    t = split(q)
    bad = t.copy()
    bad[5] = bad[5, ::-1]  # clockwise
    _refused(Tri3, P, bad, 5, "inverted")
    bad = t.copy()
    bad[7, 2] = bad[7, 1]  # repeated node
    _refused(Tri3, P, bad, 7, "zero area")
    Pc = np.vstack([P, [[1.0, 1.0, 0.0], [2.0, 2.0, 0.0], [3.0, 3.0, 0.0]]])  # collinear
    bad = np.vstack([t, [[len(P), len(P) + 1, len(P) + 2]]])
    _refused(Tri3, Pc, bad, len(t), "zero area")
    bad = q.copy()
    bad[3] = bad[3, ::-1]
    bad[9] = bad[9, ::-1]
    _refused(Quad4, P, bad, 3, "inverted")
    with pytest.raises(InputError, match=r"and 1 other cell\)"):
        Quad4.operators(P, bad)
    bad = q.copy()
    bad[2, 3] = bad[2, 0]  # a repeated node: a triangle-shaped quad of positive area
    _refused(Quad4, P, bad, 2, "repeated node")
    Pn = P.copy()
    c = q[6]
    Pn[c[2], :2] = 0.25 * Pn[c[0], :2] + 0.75 * (0.5 * (Pn[c[1], :2] + Pn[c[3], :2]))  # a dart: not convex
    _refused(Quad4, Pn, q[[0, 6]], 1, "not convex")
    Pl = np.zeros((4, 3))
    Pl[:, 0] = [0.0, 1.0, 1.0, 2.0]
    _refused(Line2, Pl, np.array([[0, 1], [1, 2], [2, 3]]), 1, "X_1 <= X_0")
    with pytest.raises(InputError):
        Tri3.operators(P, q)  # quads are no triangles


@pytest.mark.parametrize("kind", ["tri3", "quad4"])
def test_the_2d_kernels_are_the_generic_ones_to_the_bit(kind):
    """deformation_gradient_2d and internal_forces_2d (what an FE body's step uses) give the generic kernels'
    values to the bit on a distorted mesh with a random in-plane displacement and stress."""
    rng = np.random.default_rng(11)
    P, cells, _, ops = mesh(kind, seed=3)
    n = len(P)
    u = np.zeros((n, 3))
    u[:, :2] = rng.normal(size=(n, 2)) * 1e-3
    m = len(cells)
    F1, F2 = np.zeros((m, 3, 3)), np.zeros((m, 3, 3))
    A.deformation_gradient(u, ops.cells, ops.B, F1)
    A.deformation_gradient_2d(u, ops.cells, ops.B, F2)
    np.testing.assert_array_equal(F1, F2)
    sig = np.zeros((m, 3, 3))
    sig[:, :2, :2] = rng.normal(size=(m, 2, 2))
    sig[:, 2, 2] = rng.normal(size=m)  # (plane stress's sigma_zz: not read by in-plane forces)
    csr = A.node_element_csr(ops.cells, n)
    f1, f2 = np.zeros((n, 3)), np.zeros((n, 3))
    A.internal_forces(sig, ops.B, ops.w, csr, f1)
    A.internal_forces_2d(sig, ops.B, ops.w, csr, f2)
    np.testing.assert_array_equal(f1, f2)
