"""The static linear-elastic FE reference of a 3D body (tlsph.fe.static): patch tests on distorted tetrahedra (a
linear field is reproduced to round-off by P1 and P2), the reaction of a box in uniaxial stress, P2's faster
convergence in bending, the six rigid modes, symmetry planes of every axis, the split of hexahedra and the
refusals. Bodies are tlsph.body.shapes.box's gmsh meshes, distorted here, and mirror images built here."""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.body.body import Body, Plane
from tlsph.body.shapes import box
from tlsph.fe.static import Fixed, facet_nodes, lame_3d, solve_static

E, NU = 70800.0, 0.3
L, W, H = 3.0, 2.0, 1.5  # the box [0, L] x [0, W] x [0, H] [mm]
FACES = ("left", "right", "bottom", "top", "back", "front")


def _distorted(b: Body, frac: float, seed: int = 0) -> Body:
    """The body with each node moved at random by up to ``frac`` of the smallest cell edge along every axis on
    which it is not on the box's boundary: the faces stay plane, every cell changes shape."""
    rng = np.random.default_rng(seed)
    lo, hi = b.bounds()
    P = b.points.copy()
    edges = P[b.cells[:, 1:]] - P[b.cells[:, :1]]
    h = float(np.linalg.norm(edges, axis=2).min())
    tol = 1e-9 * float(np.max(hi - lo))
    free = (P > lo + tol) & (P < hi - tol)
    P += np.where(free, frac * h * rng.uniform(-0.5, 0.5, P.shape), 0.0)
    return Body(P, 3, b.cell_type, b.cells, node_sets=b.node_sets, facet_sets=b.facet_sets, symmetry=b.symmetry)


def _corner(b: Body, x, y, z) -> np.ndarray:
    return np.flatnonzero(np.all(np.abs(b.points - [x, y, z]) < 1e-9, axis=1))


def _three_two_one(b: Body) -> list[Fixed]:
    """The left face held in x only, the corner (0, 0, 0) in y and z and the corner (0, W, 0) in z: the six rigid
    modes held, the lateral contraction free."""
    o, yw = _corner(b, 0, 0, 0), _corner(b, 0, W, 0)
    return [Fixed(facet_nodes(b, "left"), 0), Fixed(o, 1), Fixed(o, 2), Fixed(yw, 2)]


def _mirror_z(b: Body) -> Body:
    """The body and its mirror image in z = 0 as one body (the nodes on z = 0 shared), with the union of each node
    set: a body symmetric about z = 0 whose half is ``b``."""
    P = b.points
    on = np.abs(P[:, 2]) < 1e-12
    image = np.arange(b.n) + b.n  # the index of each node's image
    image[on] = np.flatnonzero(on)
    keep = np.r_[np.arange(b.n), np.flatnonzero(~on) + b.n]
    renum = np.full(2 * b.n, -1)
    renum[keep] = np.arange(keep.size)
    Q = np.vstack([P, P * [1.0, 1.0, -1.0]])[keep]
    cells = np.vstack([b.cells, image[b.cells]])
    sets = {k: np.unique(np.r_[v, image[v]]) for k, v in b.node_sets.items()}
    return Body(Q, 3, b.cell_type, renum[cells], node_sets={k: renum[v] for k, v in sets.items()})


# -- patch tests -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("structured", [True, False])
def test_uniaxial_stress_is_exact(order, structured):
    """A distorted box pulled by U in x at its right face, held by the 3-2-1 supports: u = U x / L, v = -nu U y / L,
    w = -nu U z / L at every node, the reaction E W H U / L on the right face and its opposite on the left, and
    the energy half of F U (Clapeyron), all to round-off."""
    b = _distorted(box(L, W, H, nx=4, ny=3, nz=3, structured=structured), 0.4, seed=order)
    U = 1e-3
    s = solve_static(b, E, NU, conditions=_three_two_one(b) + [Fixed(facet_nodes(b, "right"), 0, U)], order=order)
    P = b.points
    assert s.displacement.shape == (b.n, 3)
    want = np.c_[U * P[:, 0] / L, -NU * U * P[:, 1] / L, -NU * U * P[:, 2] / L]
    np.testing.assert_allclose(s.displacement, want, rtol=0, atol=1e-12 * U)
    F = s.reaction(facet_nodes(b, "right"), 0)
    assert F == pytest.approx(E * W * H * U / L, rel=1e-10)
    assert s.reaction(facet_nodes(b, "left"), 0) == pytest.approx(-F, rel=1e-10)
    for face in ("bottom", "top", "back", "front"):  # the sides are free: no reaction in their normal direction
        axis = 1 if face in ("bottom", "top") else 2
        assert abs(s.reaction(facet_nodes(b, face), axis)) < 1e-9 * F
    assert s.energy == pytest.approx(0.5 * F * U, rel=1e-10)
    assert s.plane is None and s.thickness == 1.0


@pytest.mark.parametrize("order", [1, 2])
def test_linear_field_on_the_whole_boundary_is_reproduced(order):
    """u = A x + c prescribed, one value per node, on the whole boundary of a distorted box gives the same field at
    the interior nodes to round-off (with P2 the boundary edges' midpoints get the mean of their ends' values);
    each component's reactions add up to zero."""
    b = _distorted(box(L, W, H, nx=4, ny=4, nz=3), 0.5, seed=3)
    A = np.array([[2.0, -0.7, 0.4], [1.3, -1.1, 0.2], [-0.5, 0.9, 1.7]]) * 1e-3
    c = np.array([0.01, -0.02, 0.005])
    edge = np.unique(np.concatenate([facet_nodes(b, k) for k in FACES]))
    assert edge.size < b.n  # there are interior nodes
    u_exact = b.points @ A.T + c
    s = solve_static(b, E, NU, conditions=[Fixed(edge, k, u_exact[edge, k]) for k in range(3)], order=order)
    np.testing.assert_allclose(s.displacement, u_exact, rtol=0, atol=1e-13)
    lam, mu = lame_3d(E, NU)
    eps = 0.5 * (A + A.T)
    sig = lam * np.trace(eps) * np.eye(3) + 2 * mu * eps
    assert s.energy == pytest.approx(0.5 * np.sum(sig * eps) * L * W * H, rel=1e-10)
    for k in range(3):
        assert abs(s.reaction(edge, k)) < 1e-9 * np.abs(sig).max()


def test_hexahedra_are_split_conformingly():
    """box's structured hexahedra split into six tetrahedra each reproduce uniaxial stress exactly (P2); a mesh
    whose split would not conform (the second of two hexahedra numbered from another corner) is refused."""
    b = _distorted(box(L, W, H, nx=3, ny=2, nz=2, hexes=True), 0.3)
    assert b.cell_type == "hexahedron"
    U = 1e-3
    s = solve_static(b, E, NU, conditions=_three_two_one(b) + [Fixed(facet_nodes(b, "right"), 0, U)])
    assert s.reaction(facet_nodes(b, "right"), 0) == pytest.approx(E * W * H * U / L, rel=1e-10)
    np.testing.assert_allclose(s.displacement[:, 1], -NU * U * b.points[:, 1] / L, rtol=0, atol=1e-12 * U)
    # two unit cubes along x; the second numbered from its corner (2, 1, 0): the same cell rotated half a turn
    # about z, so their shared face x = 1 is cut along the diagonal (1, 0, 0)-(1, 1, 1) by one and
    # (1, 1, 0)-(1, 0, 1) by the other
    P = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1, 2)], float)
    n = {tuple(p): i for i, p in enumerate(P.astype(int))}
    first = [n[p] for p in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]]
    second = [n[p] for p in [(2, 1, 0), (1, 1, 0), (1, 0, 0), (2, 0, 0), (2, 1, 1), (1, 1, 1), (1, 0, 1), (2, 0, 1)]]
    held = [Fixed(np.flatnonzero(P[:, 0] == 0), k) for k in range(3)]
    solve_static(Body(P, 3, "hexahedron", np.array([first])), E, NU, conditions=held)
    with pytest.raises(ValueError, match="does not conform"):
        solve_static(Body(P, 3, "hexahedron", np.array([first, second])), E, NU, conditions=held)
    shifted = [n[p] for p in [(1, 0, 0), (2, 0, 0), (2, 1, 0), (1, 1, 0), (1, 0, 1), (2, 0, 1), (2, 1, 1), (1, 1, 1)]]
    solve_static(Body(P, 3, "hexahedron", np.array([first, shifted])), E, NU, conditions=held)


# -- bending: P2 converges faster than P1 ------------------------------------------------------------------------------


def _cantilever_stiffness(n: int, order: int) -> float:
    """F/U [N/mm] of the box 10 x 2 x 2 (5n x n x n cells, 6 tetrahedra each) clamped at x = 0, its tip face moved
    by U in y (free in x and z): a cantilever under a tip load."""
    b = box(10.0, 2.0, 2.0, nx=5 * n, ny=n, nz=n)
    clamp, tip = facet_nodes(b, "left"), facet_nodes(b, "right")
    U = 1e-2
    s = solve_static(b, 1000.0, 0.3, conditions=[Fixed(clamp, k) for k in range(3)] + [Fixed(tip, 1, U)],
                     order=order)
    return s.reaction(tip, 1) / U


def test_p2_converges_faster_than_p1_in_bending():
    """The cantilever's F/U: P1 (linear tetrahedra lock in bending) is far too stiff and falls towards P2 under
    refinement (15.81, 7.45, 5.63 N/mm at n = 1, 2, 3); P2 moves little (4.083, 3.969, 3.950) and lies 1.8 %
    above Timoshenko's beam, 1 / (L^3 / (3 E I) + L / (5/6 G A)) = 3.879 N/mm (the clamp's lateral restraint
    stiffens it). P2 on the coarsest mesh is nearer the fine P2 than P1 on the finest."""
    k1 = [_cantilever_stiffness(n, 1) for n in (1, 2, 3)]
    k2 = [_cantilever_stiffness(n, 2) for n in (1, 2, 3)]
    assert k1[0] > k1[1] > k1[2] > k2[2] and k2[0] > k2[1] > k2[2]
    assert abs(k1[2] - k2[2]) < abs(k1[1] - k2[2]) < abs(k1[0] - k2[2])
    assert abs(k2[0] - k2[2]) < 0.1 * abs(k1[2] - k2[2])
    assert abs(k2[1] - k2[2]) < 0.25 * abs(k2[0] - k2[2])  # quadratic-ish convergence
    E_, nu, I, A = 1000.0, 0.3, 2.0 * 2.0**3 / 12, 4.0
    timoshenko = 1 / (10.0**3 / (3 * E_ * I) + 10.0 / (5 / 6 * E_ / (2 * (1 + nu)) * A))
    assert 1.0 < k2[2] / timoshenko < 1.03
    assert k1 == pytest.approx([15.809, 7.4549, 5.6329], rel=1e-3)
    assert k2 == pytest.approx([4.0833, 3.9690, 3.9499], rel=1e-3)


# -- symmetry planes -------------------------------------------------------------------------------------------------


def test_symmetry_planes_of_every_axis_are_applied():
    """Planes x = 0, y = 0, z = 0 on the box hold the normal displacement of their faces exactly as Fixed rows do
    (P2: their edges' midpoints too); without the z plane the body floats in z and is refused; a Fixed that
    contradicts the z plane is refused."""
    b = _distorted(box(L, W, H, nx=3, ny=3, nz=2), 0.4, seed=5)
    sym = b.with_symmetry((Plane(0, 0.0), Plane(1, 0.0), Plane(2, 0.0)))
    load = [Fixed(facet_nodes(b, "right"), 0, 1e-3)]
    auto = solve_static(sym, E, NU, conditions=load)
    explicit = solve_static(b, E, NU, conditions=load + [Fixed(facet_nodes(b, f), k)
                                                         for f, k in (("left", 0), ("bottom", 1), ("back", 2))])
    np.testing.assert_allclose(auto.displacement, explicit.displacement, rtol=0, atol=1e-15)
    assert auto.reaction(facet_nodes(b, "back"), 2) == pytest.approx(explicit.reaction(facet_nodes(b, "back"), 2),
                                                                      rel=1e-12)
    assert auto.energy == pytest.approx(explicit.energy, rel=1e-12)
    with pytest.raises(ValueError, match="rigid-body motion"):
        solve_static(b.with_symmetry((Plane(0, 0.0), Plane(1, 0.0))), E, NU, conditions=load)
    with pytest.raises(ValueError, match="rigid-body motion"):
        solve_static(sym, E, NU, conditions=load, symmetry=False)
    with pytest.raises(ValueError, match="different values"):
        solve_static(sym, E, NU, conditions=load + [Fixed(facet_nodes(b, "back"), 2, 1e-4)])


@pytest.mark.parametrize("order", [1, 2])
def test_half_body_with_a_z_plane_is_half_the_whole(order):
    """A cantilever bent in y, symmetric about z = 0: its upper half with the plane z = 0 (a distorted mesh) has
    half the tip reaction of the whole body (the half and its mirror image) and the same displacement there."""
    half = _distorted(box(6.0, 2.0, 1.0, nx=4, ny=2, nz=2), 0.4, seed=7)
    whole = _mirror_z(half)
    U = 1e-2

    def tip_stiffness(b, symmetry):
        clamp, tip = facet_nodes(b, "left"), facet_nodes(b, "right")
        s = solve_static(b.with_symmetry(symmetry), E, NU, conditions=[Fixed(clamp, k) for k in range(3)]
                         + [Fixed(tip, 1, U)], order=order)
        return s, s.reaction(tip, 1) / U

    sh, kh = tip_stiffness(half, (Plane(2, 0.0),))
    sw, kw = tip_stiffness(whole, ())
    assert kw == pytest.approx(2 * kh, rel=1e-10)
    assert sw.energy == pytest.approx(2 * sh.energy, rel=1e-10)
    np.testing.assert_allclose(sw.displacement[:half.n], sh.displacement, rtol=0, atol=1e-12 * U)
    assert np.abs(sh.displacement[np.abs(half.points[:, 2]) < 1e-12, 2]).max() == 0.0
    assert np.abs(sw.displacement[:, 2]).max() > 1e-3 * U  # the whole body does contract in z off the plane


# -- rigid modes and refusals ----------------------------------------------------------------------------------------


def test_six_rigid_modes_must_be_held():
    b = box(L, W, H, nx=2, ny=2, nz=2)
    left, right = facet_nodes(b, "left"), facet_nodes(b, "right")
    o, yw = _corner(b, 0, 0, 0), _corner(b, 0, W, 0)
    pull = Fixed(right, 0, 1e-3)
    for conds in ([Fixed(left, 0)],  # x on one face: y, z and the rotation about x free
                  [Fixed(left, 0), pull],  # and pulled: the same
                  [Fixed(left, 0), Fixed(left, 1), pull],  # z free
                  [Fixed(left, 0), Fixed(o, 1), Fixed(o, 2), pull]):  # the rotation about x free
        with pytest.raises(ValueError, match="rigid-body motion"):
            solve_static(b, E, NU, conditions=conds)
    solve_static(b, E, NU, conditions=[Fixed(left, 0), Fixed(o, 1), Fixed(o, 2), Fixed(yw, 2), pull])


def test_refusals_and_3d_arguments():
    b = box(L, W, H, nx=2, ny=2, nz=1)
    ok = _three_two_one(b) + [Fixed(facet_nodes(b, "right"), 0, 1e-3)]
    s = solve_static(b, E, NU, conditions=ok)
    # plane does not apply in 3D: plane strain gives the same solution
    np.testing.assert_array_equal(solve_static(b, E, NU, "strain", conditions=ok).displacement, s.displacement)
    with pytest.raises(ValueError, match="thickness"):
        solve_static(b, E, NU, "stress", 2.0, ok)
    with pytest.raises(ValueError, match="Poisson"):
        solve_static(b, E, 0.5, conditions=ok)
    with pytest.raises(ValueError, match="order"):
        solve_static(b, E, NU, conditions=ok, order=3)
    with pytest.raises(ValueError, match="component"):
        Fixed([0], 3)
    with pytest.raises(ValueError, match="component"):
        s.reaction(facet_nodes(b, "right"), 3)
    for call in (lambda: s.stress_at([[1.0, 1.0, 1.0]]), lambda: s.displacement_at([[1.0, 1.0, 1.0]]),
                 lambda: s.nodal_stress):
        with pytest.raises(ValueError, match="3D"):
            call()
    with pytest.raises(ValueError, match="3D mesh body"):  # a 3D particle set
        solve_static(Body(b.points, 3, volumes=np.ones(b.n)), E, NU, conditions=ok)
    # a point no cell uses gets no DOF: NaN displacement, and it cannot be held
    lone = Body(np.vstack([b.points, [[9.0, 9.0, 9.0]]]), 3, "tetra", b.cells, node_sets=b.node_sets)
    sl = solve_static(lone, E, NU, conditions=ok)
    assert np.all(np.isnan(sl.displacement[-1])) and np.all(np.isfinite(sl.displacement[:-1]))
    with pytest.raises(ValueError, match="no cell"):
        solve_static(lone, E, NU, conditions=ok + [Fixed([b.n], 2)])


def test_component_z_on_a_2d_body_is_refused():
    """Fixed takes component 2 (it has no body); a 2D body refuses it when it is solved, and in reactions."""
    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    b = Body(P, 2, "triangle", np.array([[0, 1, 2], [0, 2, 3]]))
    ok = [Fixed([0, 3], 0), Fixed([0], 1), Fixed([1, 2], 0, 1e-3)]
    for order in (1, 2):
        with pytest.raises(ValueError, match="must be 0 \\(x\\) or 1 \\(y\\) in 2D"):
            solve_static(b, E, NU, conditions=ok + [Fixed([0], 2)], order=order)
    s = solve_static(b, E, NU, conditions=ok)
    assert s.displacement.shape == (4, 3) and np.all(s.displacement[:, 2] == 0.0)
    with pytest.raises(ValueError, match="in 2D"):
        s.reaction([1, 2], 2)
