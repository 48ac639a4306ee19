"""The static linear-elastic FE reference of a 2D body (tlsph.fe.static): patch tests (a linear displacement field
is reproduced to round-off by P1 and P2, on distorted meshes), the plane stress and plane strain moduli, reactions
and energy, the refusals, the plate with a hole against Heywood's stress concentration and the L panel's secant
stiffness. Meshes are built here, with skfem or gmsh directly: the geometry of the body cases belongs to
tlsph.body.shapes, which these tests do not need."""

from __future__ import annotations

import gmsh
import numpy as np
import pytest
from skfem import MeshTri

from tlsph.body.body import Body, Plane
from tlsph.fe.static import Fixed, facet_nodes, lame_2d, lpanel_stiffness, solve_static
from tlsph.problem.kirsch import heywood_kt, ligament_stress

E, NU = 70800.0, 0.125


# -- meshes ----------------------------------------------------------------------------------------------------------


def _rect_body(lx=3.0, ly=2.0, nx=7, ny=5, distort=0.0, seed=0, quads=False, symmetry=()) -> Body:
    """A rectangle [0, lx] x [0, ly] of triangles (or quads), its interior nodes moved at random by up to
    ``distort`` of a cell (a patch test on straight-sided cells of any shape), with facet sets left, right, bottom,
    top."""
    rng = np.random.default_rng(seed)
    x = np.sort(np.r_[0.0, rng.uniform(0.1, 0.9, nx - 2) * lx, lx])
    y = np.sort(np.r_[0.0, rng.uniform(0.1, 0.9, ny - 2) * ly, ly])
    X, Y = np.meshgrid(x, y, indexing="ij")
    P = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
    inner = (P[:, 0] > 0) & (P[:, 0] < lx) & (P[:, 1] > 0) & (P[:, 1] < ly)
    h = min(np.diff(x).min(), np.diff(y).min())
    P[inner, :2] += distort * h * rng.uniform(-0.5, 0.5, (inner.sum(), 2))
    idx = np.arange(X.size).reshape(nx, ny)
    q = np.c_[idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()]
    cells = q if quads else np.vstack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    sides = {"left": idx[0, :], "right": idx[-1, :], "bottom": idx[:, 0], "top": idx[:, -1]}
    facets = {k: np.c_[v[:-1], v[1:]] for k, v in sides.items()}
    return Body(P, 2, "quad" if quads else "triangle", cells, node_sets=sides, facet_sets=facets,
                symmetry=tuple(symmetry))


def _skfem_body(mesh: MeshTri) -> Body:
    """A Body of an skfem triangle mesh (its vertices, in order, and its triangles)."""
    return Body(np.c_[mesh.p.T, np.zeros(mesh.nvertices)], 2, "triangle", mesh.t.T.astype(np.int64))


def _gmsh_body(named_curves: dict, symmetry=()) -> Body:
    """The Body of gmsh's current 2D mesh: its nodes, triangles, and the line elements of each named list of curves
    as a facet set (and node set)."""
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    index = np.full(int(tags.max()) + 1, -1, np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    pts = xyz.reshape(-1, 3).copy()
    pts[:, 2] = 0.0
    etypes, _, enodes = gmsh.model.mesh.getElements(2)
    tri = np.concatenate([n for t, n in zip(etypes, enodes) if t == 2]).astype(np.int64).reshape(-1, 3)
    facets = {}
    for name, curves in named_curves.items():
        segs = [np.concatenate(gmsh.model.mesh.getElements(1, c)[2]).astype(np.int64).reshape(-1, 2) for c in curves]
        facets[name] = index[np.vstack(segs)]
    return Body(pts, 2, "triangle", index[tri], node_sets={k: np.unique(v) for k, v in facets.items()},
                facet_sets=facets, symmetry=tuple(symmetry))


def _curves(pred) -> list[int]:
    """The model's curves whose bounding box (x0, y0, x1, y1) satisfies ``pred``."""
    out = []
    for _, c in gmsh.model.getEntities(1):
        x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(1, c)
        if pred(x0, y0, x1, y1):
            out.append(c)
    return out


def _graded(size: float, fine: float, reach: float, points=(), curves=()) -> None:
    """Mesh size ``fine`` at the given points or curves, growing linearly to ``size`` at distance ``reach``."""
    fld = gmsh.model.mesh.field
    dist = fld.add("Distance")
    if points:
        fld.setNumbers(dist, "PointsList", list(points))
    if curves:
        fld.setNumbers(dist, "CurvesList", list(curves))
        fld.setNumber(dist, "Sampling", 200)
    th = fld.add("Threshold")
    fld.setNumber(th, "InField", dist)
    fld.setNumber(th, "SizeMin", fine)
    fld.setNumber(th, "SizeMax", size)
    fld.setNumber(th, "DistMin", 0.0)
    fld.setNumber(th, "DistMax", reach)
    fld.setAsBackgroundMesh(th)
    for opt in ("Mesh.MeshSizeExtendFromBoundary", "Mesh.MeshSizeFromPoints", "Mesh.MeshSizeFromCurvature"):
        gmsh.option.setNumber(opt, 0)


def quarter_plate(size: float, hole_size: float, W=200.0, length=600.0, d=20.0) -> Body:
    """The quarter of a W x length plate with a central hole of diameter d: [0, W/2] x [0, length/2] less the disk
    r < d/2, mesh size ``hole_size`` on the hole growing to ``size`` at 4 d from it; facet sets hole, x0, y0, top,
    side, symmetry planes x = 0 and y = 0 (as tlsph.body.shapes.plate_with_hole(quarter=True) names them)."""
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("plate")
        occ = gmsh.model.occ
        a, b, h = d / 2, W / 2, length / 2
        occ.cut([(2, occ.addRectangle(0, 0, 0, b, h))], [(2, occ.addDisk(0, 0, 0, a, a))])
        occ.synchronize()
        tol = 1e-6 * W
        hole = _curves(lambda x0, y0, x1, y1: x1 < a + tol and y1 < a + tol)
        _graded(size, hole_size, 4 * d, curves=hole)
        gmsh.model.mesh.generate(2)
        return _gmsh_body({
            "hole": hole,
            "x0": _curves(lambda x0, y0, x1, y1: x1 < tol and y1 - y0 > tol),
            "y0": _curves(lambda x0, y0, x1, y1: y1 < tol and x1 - x0 > tol),
            "top": _curves(lambda x0, y0, x1, y1: y0 > h - tol),
            "side": _curves(lambda x0, y0, x1, y1: x0 > b - tol),
        }, (Plane(0, 0.0), Plane(1, 0.0)))
    finally:
        gmsh.finalize()


def lpanel_body(size: float) -> Body:
    """The L panel (0,0)-(250,0)-(250,250)-(500,250)-(500,500)-(0,500) mm with facet sets clamped (y = 0,
    0 <= x <= 250) and load_strip (y = 250, 470 <= x <= 500). Mesh size ``size``, graded down to size/25 at the
    re-entrant corner and at the ends of the clamped edge and of the strip: the stress is singular there (the strip
    acts like a rigid punch, square-root singular at its inner end x = 470), and a uniform mesh converges F/U
    several times more slowly (0.55 % off at size 6.25)."""
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("lpanel")
        geo = gmsh.model.geo
        xy = [(0, 0), (250, 0), (250, 250), (470, 250), (500, 250), (500, 500), (0, 500)]
        p = [geo.addPoint(x, y, 0) for x, y in xy]
        lines = [geo.addLine(p[i], p[(i + 1) % len(p)]) for i in range(len(p))]
        geo.addPlaneSurface([geo.addCurveLoop(lines)])
        geo.synchronize()
        _graded(size, size / 25, 4 * size, points=p[:5])
        gmsh.model.mesh.generate(2)
        return _gmsh_body({"clamped": [lines[0]], "load_strip": [lines[3]]})
    finally:
        gmsh.finalize()


def _uniaxial(body, plane, order, delta=1e-3, hold_lateral=False, thickness=2.0):
    conds = [Fixed(facet_nodes(body, "left"), 0), Fixed(facet_nodes(body, "bottom"), 1),
             Fixed(facet_nodes(body, "right"), 0, delta)]
    if hold_lateral:
        conds.append(Fixed(facet_nodes(body, "top"), 1))
    return solve_static(body, E, NU, plane, thickness, conds, order)


# -- patch tests -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_uniform_tension_is_exact(order, plane):
    """Uniaxial stress by prescribed end displacements on a distorted mesh: u = delta x / L, v = -nu' delta y / L
    (nu' = nu in plane stress, nu / (1 - nu) in plane strain), sigma_xx = E' delta / L with E' = E (plane stress)
    or E / (1 - nu^2) (plane strain), to round-off, at nodes and anywhere in the body."""
    b = _rect_body(distort=0.6)
    lx, ly, t, delta = 3.0, 2.0, 2.0, 1e-3
    s = _uniaxial(b, plane, order, delta, thickness=t)
    Ep, nup = (E, NU) if plane == "stress" else (E / (1 - NU**2), NU / (1 - NU))
    P = b.points
    np.testing.assert_allclose(s.displacement[:, 0], delta * P[:, 0] / lx, rtol=0, atol=1e-12 * delta)
    np.testing.assert_allclose(s.displacement[:, 1], -nup * delta * P[:, 1] / lx, rtol=0, atol=1e-12 * delta)
    sxx = Ep * delta / lx
    rng = np.random.default_rng(1)
    Q = np.c_[rng.uniform(0, lx, 50), rng.uniform(0, ly, 50)]
    want = np.zeros((3, 3))
    want[0, 0] = sxx
    want[2, 2] = NU * sxx if plane == "strain" else 0.0
    for projected in (True, False):
        np.testing.assert_allclose(s.stress_at(Q, projected=projected), np.broadcast_to(want, (50, 3, 3)),
                                   rtol=0, atol=1e-10 * sxx)
    np.testing.assert_allclose(s.nodal_stress, np.broadcast_to(want, (b.n, 3, 3)), rtol=0, atol=1e-10 * sxx)
    np.testing.assert_allclose(s.displacement_at(Q)[:, 0], delta * Q[:, 0] / lx, rtol=0, atol=1e-12 * delta)
    # the reaction is the stress times the loaded face's area, on P2 with the edge midpoints' share included
    F = s.reaction(facet_nodes(b, "right"), 0)
    assert F == pytest.approx(sxx * ly * t, rel=1e-10)
    assert s.reaction(facet_nodes(b, "left"), 0) == pytest.approx(-F, rel=1e-10)
    assert s.energy == pytest.approx(0.5 * F * delta, rel=1e-10)  # Clapeyron
    assert s.energy == pytest.approx(0.5 * sxx**2 / Ep * lx * ly * t, rel=1e-10)


@pytest.mark.parametrize("order", [1, 2])
def test_linear_field_on_the_whole_boundary_is_reproduced(order):
    """The classic patch test: u = A x + c prescribed (one value per node) on the whole boundary of a distorted
    patch gives the same linear field inside, and its constant stress, to round-off."""
    b = _rect_body(nx=6, ny=6, distort=0.7, seed=3)
    A = np.array([[2.0, -0.7], [1.3, -1.1]]) * 1e-3
    c = np.array([0.01, -0.02])
    edge = np.unique(np.concatenate([facet_nodes(b, k) for k in ("left", "right", "bottom", "top")]))
    u_exact = b.points[:, :2] @ A.T + c
    conds = [Fixed(edge, k, u_exact[edge, k]) for k in (0, 1)]
    s = solve_static(b, E, NU, "stress", 1.0, conds, order)
    np.testing.assert_allclose(s.displacement[:, :2], u_exact, rtol=0, atol=1e-13)
    eps = 0.5 * (A + A.T)
    lam, mu = lame_2d(E, NU, "stress")
    sig = lam * np.trace(eps) * np.eye(2) + 2 * mu * eps
    got = s.stress_at(b.centroids()[:, :2])
    np.testing.assert_allclose(got[:, :2, :2], np.broadcast_to(sig, (len(b.cells), 2, 2)), rtol=0, atol=1e-9)
    # equilibrium: the boundary reactions of each component add up to zero
    for k in (0, 1):
        assert abs(s.reaction(edge, k)) < 1e-9 * np.abs(sig).max()


def test_quads_are_split_and_agree_with_triangles():
    tri = _uniaxial(_rect_body(distort=0.3), "stress", 2)
    quad = _uniaxial(_rect_body(distort=0.3, quads=True), "stress", 2)
    np.testing.assert_allclose(quad.displacement, tri.displacement, rtol=0, atol=1e-14)


# -- moduli, reactions, energy --------------------------------------------------------------------------------------


@pytest.mark.parametrize("plane, hold, modulus", [
    ("stress", False, lambda e, n: e),  # uniaxial stress
    ("stress", True, lambda e, n: e / (1 - n**2)),  # lateral strain held in the plane
    ("strain", False, lambda e, n: e / (1 - n**2)),  # eps_zz = 0 only
    ("strain", True, lambda e, n: e * (1 - n) / ((1 + n) * (1 - 2 * n))),  # uniaxial strain: M
])
def test_the_2d_states_give_their_moduli(plane, hold, modulus):
    """The secant stiffness of a pulled block, F / (A delta / L), is the modulus of its state of strain."""
    b = _rect_body(nx=4, ny=3)
    lx, ly, t, delta = 3.0, 2.0, 2.0, 1e-3
    s = _uniaxial(b, plane, 2, delta, hold_lateral=hold, thickness=t)
    F = s.reaction(facet_nodes(b, "right"), 0)
    assert F / (ly * t * delta / lx) == pytest.approx(modulus(E, NU), rel=1e-10)
    sig = s.stress_at([[1.0, 1.0]])[0]
    exx = delta / lx
    if plane == "strain":  # sigma_zz = nu (sxx + syy), the out-of-plane stress that holds eps_zz = 0
        assert sig[2, 2] == pytest.approx(NU * (sig[0, 0] + sig[1, 1]), rel=1e-10)
    if hold:  # the lateral stress that holds eps_yy = 0: lambda* eps_xx
        assert sig[1, 1] == pytest.approx(lame_2d(E, NU, plane)[0] * exx, rel=1e-10)
        assert s.reaction(facet_nodes(b, "top"), 1) == pytest.approx(sig[1, 1] * lx * t, rel=1e-10)


def test_lame_2d():
    lam, mu = lame_2d(E, NU, "stress")
    assert lam == pytest.approx(E * NU / (1 - NU**2)) and mu == pytest.approx(E / (2 * (1 + NU)))
    assert lame_2d(E, NU, "strain")[0] == pytest.approx(E * NU / ((1 + NU) * (1 - 2 * NU)))


def test_symmetry_planes_are_applied_automatically():
    """A body with symmetry planes x = 0 and y = 0 needs only its load: the planes hold the normal displacement
    of the nodes on them, exactly as Fixed rows would; symmetry=False leaves them to the caller."""
    b = _rect_body(distort=0.4, symmetry=(Plane(0, 0.0), Plane(1, 0.0), Plane(2, 0.0)))
    load = [Fixed(facet_nodes(b, "right"), 0, 1e-3)]
    auto = solve_static(b, E, NU, "stress", 1.0, load)
    explicit = _uniaxial(b, "stress", 2, thickness=1.0)
    np.testing.assert_allclose(auto.displacement, explicit.displacement, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="rigid-body motion"):
        solve_static(b, E, NU, "stress", 1.0, load, symmetry=False)
    with pytest.raises(ValueError, match="different values"):  # a Fixed that contradicts a symmetry plane
        solve_static(b, E, NU, "stress", 1.0, load + [Fixed(facet_nodes(b, "left"), 0, 1e-4)])


def test_unused_points_are_left_out():
    """A point no cell uses (a gmsh geometry point, say) gets no DOF: NaN displacement, and it cannot be held."""
    m = MeshTri.init_tensor(np.linspace(0, 1, 4), np.linspace(0, 1, 4))
    b0 = _skfem_body(m)
    b = Body(np.vstack([b0.points, [[5.0, 5.0, 0.0]]]), 2, "triangle", b0.cells)
    left, right = np.flatnonzero(b0.points[:, 0] == 0), np.flatnonzero(b0.points[:, 0] == 1)
    conds = [Fixed(left, 0), Fixed(left[:1], 1), Fixed(right, 0, 1e-3)]
    s = solve_static(b, E, NU, "stress", 1.0, conds)
    assert np.all(np.isnan(s.displacement[-1])) and np.all(np.isfinite(s.displacement[:-1]))
    with pytest.raises(ValueError, match="no cell"):
        solve_static(b, E, NU, "stress", 1.0, conds + [Fixed([b.n - 1], 1)])


def test_refusals():
    b = _rect_body()
    ok = [Fixed(facet_nodes(b, "left"), 0), Fixed(facet_nodes(b, "bottom"), 1)]
    with pytest.raises(ValueError, match="empty node set"):
        Fixed([], 0)
    with pytest.raises(ValueError, match="component"):
        Fixed([0], 3)  # (2, z, is a 3D body's: refused on a 2D body when solved, tests/test_fe_static_3d.py)
    with pytest.raises(ValueError, match="one per node"):
        Fixed([0, 1], 0, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="2D mesh body"):  # a 1D bar
        solve_static(Body(np.c_[np.arange(3.0), np.zeros((3, 2))], 1, "line", np.array([[0, 1], [1, 2]])), E, NU,
                     conditions=[Fixed([0], 0)])
    with pytest.raises(ValueError, match="2D mesh body"):  # a particle set
        solve_static(Body(b.points, 2, volumes=np.ones(b.n)), E, NU, conditions=ok)
    with pytest.raises(ValueError, match="plane"):
        solve_static(b, E, NU, "axisymmetric", 1.0, ok)
    with pytest.raises(ValueError, match="Poisson"):
        solve_static(b, E, 0.5, "strain", 1.0, ok)
    with pytest.raises(ValueError, match="thickness"):
        solve_static(b, E, NU, "stress", 0.0, ok)
    with pytest.raises(ValueError, match="order"):
        solve_static(b, E, NU, "stress", 1.0, ok, order=3)
    with pytest.raises(ValueError, match="no conditions"):
        solve_static(b, E, NU, "stress", 1.0, [])
    with pytest.raises(ValueError, match="rigid-body motion"):  # x held on a line: y and nothing else free
        solve_static(b, E, NU, "stress", 1.0, ok[:1])
    with pytest.raises(ValueError, match="no facet or node set"):
        facet_nodes(b, "hole")
    s = solve_static(b, E, NU, "stress", 1.0, ok + [Fixed(facet_nodes(b, "right"), 0, 1e-3)])
    with pytest.raises(ValueError, match="outside the body"):
        s.stress_at([[1.0, 1.0], [10.0, 1.0]])
    with pytest.raises(ValueError, match="empty node set"):
        s.reaction([], 0)
    with pytest.raises(ValueError, match="component"):
        s.reaction(facet_nodes(b, "right"), 2)


# -- the plate with a hole -------------------------------------------------------------------------------------------


def _plate(size, hole_size, order=2):
    b = quarter_plate(size, hole_size)
    s = solve_static(b, E, NU, "stress", 1.0, [Fixed(facet_nodes(b, "top"), 1, 0.1)], order)
    S = s.reaction(facet_nodes(b, "top"), 1) / 100.0  # the far-field (gross) stress: F / (W/2 t)
    return b, s, S


def test_plate_with_hole_approaches_heywood():
    """The quarter plate (W = 200, length 600, d = 20, plane stress): sigma_yy at the hole's edge (a, 0) over the
    far-field stress converges to Heywood's K_t,gross = 3.032 (d/W = 0.1): 3.0178 at size 20 / 1 on the hole,
    3.0312 at 10 / 0.5 (3.036 on a fine mesh: the slow test). The hole is traction free, sigma_xx = -1.03 S at
    (0, a) (Kirsch's -S, raised by the finite width), and the supports balance the load."""
    kt = heywood_kt(0.1).gross
    coarse = _plate(20.0, 1.0)
    b, s, S = _plate(10.0, 0.5)
    K = [sol.stress_at([[10.0, 0.0]])[0, 1, 1] / Si for _, sol, Si in (coarse, (b, s, S))]
    assert abs(K[1] / kt - 1) < 0.03 and abs(K[1] / kt - 1) < 0.005
    assert abs(K[1] - kt) < abs(K[0] - kt)  # it converges
    assert s.stress_at([[10.0, 0.0]], projected=False)[0, 1, 1] / S == pytest.approx(kt, rel=0.005)
    th = np.linspace(0, np.pi / 2, 13)
    sig = s.stress_at(np.c_[10 * np.cos(th), 10 * np.sin(th)])
    traction = np.einsum("kij,kj->ki", sig[:, :2, :2], np.c_[np.cos(th), np.sin(th)])
    assert np.abs(traction).max() < 0.01 * S
    assert sig[-1, 0, 0] / S == pytest.approx(-1.03, abs=0.01)
    assert s.reaction(facet_nodes(b, "y0"), 1) == pytest.approx(-100.0 * S, rel=1e-9)  # the symmetry plane's
    assert s.reaction(facet_nodes(b, "side"), 0) == pytest.approx(0.0, abs=1e-9 * S)  # free: no reaction
    # along the ligament: the finite-width approximation of tlsph.problem.kirsch follows the FE stress
    x = np.linspace(10.0, 80.0, 71)
    fe = s.stress_at(np.c_[x, np.zeros_like(x)])[:, 1, 1]
    np.testing.assert_allclose(ligament_stress(x, 10.0, S, 200.0), fe, rtol=0.006)


@pytest.mark.slow
def test_plate_with_hole_fine():
    """A fine mesh (size 4, 0.12 on the hole; 7168 nodes, ~4 s): K_t = 3.0358, within 0.15 % of Heywood; P1 on
    the same mesh within 1 %. Along the ligament the approximation of tlsph.problem.kirsch is within 0.5 % for
    a <= x <= 0.8 W/2 and misses the dip at the free edge (FE 0.986 S at x = W/2, 2.4 %)."""
    kt = heywood_kt(0.1).gross
    b, s, S = _plate(4.0, 0.12)
    assert s.stress_at([[10.0, 0.0]])[0, 1, 1] / S == pytest.approx(kt, rel=0.0015)
    _, s1, S1 = _plate(4.0, 0.12, order=1)
    assert s1.stress_at([[10.0, 0.0]])[0, 1, 1] / S1 == pytest.approx(kt, rel=0.01)
    x = np.linspace(10.0, 80.0, 141)
    fe = s.stress_at(np.c_[x, np.zeros_like(x)])[:, 1, 1]
    np.testing.assert_allclose(ligament_stress(x, 10.0, S, 200.0), fe, rtol=0.005)
    assert s.stress_at([[100.0, 0.0]])[0, 1, 1] / S == pytest.approx(0.986, abs=0.003)


# -- the L panel -----------------------------------------------------------------------------------------------------

LPANEL_CONVERGED = 60170.0
"""F/U [N/mm] of the plane-stress L panel, P2, extrapolated from the graded meshes of lpanel_body, sizes 50 ... 3.125
(60306, 60234, 60202, 60186, 60178: each change about half the last, so the limit lies about 8 below the last)."""


def test_lpanel_secant_stiffness():
    """The L panel's load strip (E = 25850, nu = 0.18, t = 100, U = 0.1, plane stress): F/U converges to about
    60170 N/mm (changes 0.12 %, 0.05 % at sizes 50, 25, 12.5); plane strain is 3.40 % stiffer; holding the strip's
    horizontal motion too makes it 4.5 % stiffer (the issue's "about 4 %")."""
    ks = [lpanel_stiffness(lpanel_body(h)) for h in (50.0, 25.0, 12.5)]
    changes = np.abs(np.diff(ks)) / ks[1:]
    assert changes[-1] < 0.002 and changes[-1] < changes[0]
    assert ks[-1] == pytest.approx(LPANEL_CONVERGED, rel=0.002)
    b = lpanel_body(12.5)
    assert lpanel_stiffness(b, plane="strain") / ks[-1] == pytest.approx(1.0340, abs=5e-4)
    assert lpanel_stiffness(b, hold_strip_x=True) / ks[-1] == pytest.approx(1.045, abs=1e-3)
    # F/U is twice the strain energy over U^2 (Clapeyron), whatever U
    strip, clamped = facet_nodes(b, "load_strip"), facet_nodes(b, "clamped")
    s = solve_static(b, 25850.0, 0.18, "stress", 100.0, [Fixed(clamped, 0), Fixed(clamped, 1), Fixed(strip, 1, 0.3)])
    assert s.reaction(strip, 1) / 0.3 == pytest.approx(ks[-1], rel=1e-10)
    assert 2 * s.energy / 0.3**2 == pytest.approx(ks[-1], rel=1e-10)


@pytest.mark.slow
def test_lpanel_converged():
    """Sizes 6.25 and 3.125 (6335 and 23197 nodes, ~20 s): F/U 60186 and 60178 N/mm, within 0.03 % of the
    extrapolated 60170; the ratios do not move (plane strain 1.03405, strip held 1.0449). P1 on the same meshes:
60404 and 60289, 0.2 % high at the finest."""
    k1, k2 = (lpanel_stiffness(lpanel_body(h)) for h in (6.25, 3.125))
    assert abs(k2 - k1) / k2 < 0.0005 and k2 == pytest.approx(LPANEL_CONVERGED, rel=0.0003)
    b = lpanel_body(6.25)
    assert lpanel_stiffness(b, plane="strain") / k1 == pytest.approx(1.03405, abs=1e-4)
    assert lpanel_stiffness(b, hold_strip_x=True) / k1 == pytest.approx(1.0449, abs=2e-4)
