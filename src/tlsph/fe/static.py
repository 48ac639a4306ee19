"""The static linear-elastic reference solution of a 2D body: what the SPH runs of a body are checked against.

A 2D :class:`~tlsph.body.body.Body` of triangles (quads are split into two triangles each) is solved for the
equilibrium of small-strain isotropic linear elasticity under prescribed displacements, with scikit-fem's
Lagrange elements (P2 by default, P1 on request) and scipy's sparse direct solver. It is the reference of the
elastic body cases ``plate-hole-sph-elastic`` (the hole's stress concentration, the stress along the ligament)
and ``lpanel-sph-elastic`` (the secant stiffness F/U of the L panel's load strip, :func:`lpanel_stiffness`).

Equations (units mm, N, MPa, mJ). Displacement u(x, y) in the x-y plane, strain eps = sym(grad u), and

    div sigma = 0 in the body,     u_i = g_i on the prescribed DOFs,     sigma n = 0 on the rest of the boundary,

with sigma = lambda* tr(eps) I + 2 mu eps in the plane, mu = E / (2 (1 + nu)) and

- **plane strain** (eps_zz = 0): lambda* = lambda = E nu / ((1 + nu)(1 - 2 nu)); sigma_zz = lambda tr(eps)
  = nu (sigma_xx + sigma_yy); in Voigt form sigma = E / ((1 + nu)(1 - 2 nu)) [[1 - nu, nu, 0], [nu, 1 - nu, 0],
  [0, 0, (1 - 2 nu) / 2]] (eps_xx, eps_yy, gamma_xy);
- **plane stress** (sigma_zz = 0): lambda* = 2 lambda mu / (lambda + 2 mu) = E nu / (1 - nu^2), eps_zz =
  -nu (sigma_xx + sigma_yy) / E; in Voigt form sigma = E / (1 - nu^2) [[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]].

The weak form t integral(sigma(u) : eps(v)) dA = 0 for every v vanishing on the prescribed DOFs is assembled per
unit thickness (the stiffness K [N/mm per mm of thickness]) and condensed on the prescribed DOFs; there are no
applied forces or body forces, so every load enters through a prescribed displacement. The thickness t [mm]
scales forces and energies only (a uniform thickness does not change u).

Boundary conditions are :class:`Fixed` rows: a component (0 = x, 1 = y) of the displacement prescribed on a set of
the body's nodes [mm]. With P2 the edge-midpoint DOFs of the boundary edges whose two end nodes are both in the set
get the mean of the end values (exact for values linear along the edge), so a constraint acts on whole boundary
edges, as on the continuum; an interior node in a set constrains its vertex DOF only. The body's **symmetry planes**
are applied automatically (``symmetry=True``, the default): each plane X[axis] = offset with axis 0 or 1 adds zero
normal displacement on the nodes lying on it (to 1e-8 of the body's size) and on the boundary edges between them;
a plane z = c (axis 2) is the 2D state itself and adds nothing. Pass ``symmetry=False`` to impose them yourself.
Two rows that prescribe different values to one DOF are refused, and so are conditions that leave a rigid-body
motion free.

Results (:class:`StaticSolution`): the nodal displacement at the body's points; the **reaction** of a node set,
the force [N, over the whole thickness] that the supports exert on the body at those DOFs, t (K u)_i summed over
the set's DOFs (the residual K u - f with f = 0; at the free DOFs it is zero); the stress at any points, by default
from a continuous L2 projection of the element stress (below); and the strain energy t/2 u^T K u [mJ], which by
Clapeyron's theorem equals half the sum of reaction times prescribed displacement.

Stress: the finite-element stress of P2 (P1) elements is piecewise linear (constant) and jumps across element
edges. :meth:`StaticSolution.stress_at` by default returns its L2 projection onto the continuous P2 (P1) scalar
space of the same mesh, component by component: M s = integral(sigma_ij phi) dA with M the consistent mass matrix
-- a smooth field with well-defined values on the boundary (at the hole's edge of the plate of the tests, on the
moderate mesh, 0.15 % below the fine mesh's value). ``projected=False`` gives the raw element stress of the
element the point lies in (on an element edge: one of the elements meeting there).

References: Zienkiewicz, Taylor & Zhu, *The Finite Element Method: Its Basis and Fundamentals*, 7th ed. (2013)
(plane stress and plane strain; stress recovery by projection); Timoshenko & Goodier, *Theory of Elasticity*, 3rd
ed. (1970) (the two plane problems); Gustafsson & McBain, scikit-fem, JOSS 5 (2020) 2369.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from matplotlib.tri import Triangulation
from skfem import (Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector, LinearForm, MeshTri, asm,
                   condense)
from skfem.models.elasticity import linear_elasticity

from tlsph.body.body import Body
from tlsph.physics.elasticity import elastic_constants

PLANES = ("stress", "strain")
"""The 2D states: plane stress (sigma_zz = 0) and plane strain (eps_zz = 0)."""

SYMMETRY_TOL = 1e-8
"""A node lies on a symmetry plane when it is within this fraction of the body's size of it."""


@dataclass(frozen=True, eq=False)  # eq=False: fields are arrays, and == between them is no bool
class Fixed:
    """A prescribed displacement: component ``component`` (0 = x, 1 = y) of the nodes ``nodes`` (indices of the
    body's points) equals ``value`` [mm] (one value for all, or one per node)."""

    nodes: np.ndarray
    component: int
    value: float | np.ndarray = 0.0

    def __post_init__(self):
        nodes = np.unique(np.asarray(self.nodes, np.int64).ravel())
        if nodes.size == 0:
            raise ValueError("a Fixed condition on an empty node set: it would constrain nothing")
        if self.component not in (0, 1):
            raise ValueError(f"displacement component {self.component!r}: must be 0 (x) or 1 (y) in 2D")
        value = np.asarray(self.value, float)
        if value.ndim == 0:
            value = np.full(nodes.size, float(value))
        else:
            # one value per node, in the order the caller gave the nodes: sort them with the nodes
            given = np.asarray(self.nodes, np.int64).ravel()
            if value.shape != given.shape:
                raise ValueError(f"Fixed values have shape {value.shape}; they must be a number or one per node "
                                 f"{given.shape}")
            order = np.argsort(given, kind="stable")
            g, v = given[order], value[order]
            first = np.r_[True, g[1:] != g[:-1]]
            if np.any(np.abs(np.diff(v)[~first[1:]]) > 0):
                raise ValueError("a Fixed condition gives one node two different values")
            value = v[first]
        if not np.all(np.isfinite(value)):
            raise ValueError("Fixed values must be finite numbers [mm]")
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "value", value)


def facet_nodes(body: Body, name: str) -> np.ndarray:
    """The sorted node indices of the body's facet set ``name`` (2D: the end nodes of its edges), or of its node
    set of that name when it has no such facet set."""
    if name in body.facet_sets:
        return np.unique(np.asarray(body.facet_sets[name], np.int64))
    if name in body.node_sets:
        return np.unique(np.asarray(body.node_sets[name], np.int64))
    raise ValueError(f"the body has no facet or node set {name!r}; it has {body.regions}")


# -- the mesh and its DOFs ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Discretisation:
    """The skfem mesh of a body and the maps between the body's points and the mesh's vertices."""

    mesh: MeshTri
    vertex_of: np.ndarray  # (body.n,) mesh vertex of each body point, -1 for a point no cell uses
    basis: Basis  # vector P1 or P2
    scalar: Basis  # the scalar element of the same order, same quadrature
    boundary_edges: np.ndarray  # (2, nb) body point indices of the mesh's boundary edges
    boundary_facets: np.ndarray  # (nb,) their mesh facet indices
    cache: dict = field(default_factory=dict, repr=False)  # the point finder, built on first use


def _discretise(body: Body, order: int) -> _Discretisation:
    if body.dim != 2 or not body.is_mesh:
        raise ValueError(f"the static FE reference needs a 2D mesh body; this one is a {body.dim}D "
                         f"{'mesh' if body.is_mesh else 'particle set'}")
    if body.cell_type == "triangle":
        tri = np.asarray(body.cells, np.int64)
    elif body.cell_type == "quad":
        # two triangles per quad (its 0-2 diagonal): cheap, and conforming because quads share whole edges
        q = np.asarray(body.cells, np.int64)
        tri = np.vstack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    else:
        raise ValueError(f"cell type {body.cell_type!r}: the static FE reference takes triangles or quads")
    if len(tri) == 0:
        raise ValueError("the body has no cells")
    if order not in (1, 2):
        raise ValueError(f"element order {order!r}: must be 1 (P1) or 2 (P2)")
    # points no cell uses (a gmsh geometry point, say) would leave zero rows in K: the mesh takes the used ones
    used = np.unique(tri)
    vertex_of = np.full(body.n, -1, np.int64)
    vertex_of[used] = np.arange(used.size)
    P = np.asarray(body.points, float)[used, :2]
    mesh = MeshTri(np.ascontiguousarray(P.T), np.ascontiguousarray(vertex_of[tri].T))
    elem = ElementTriP2() if order == 2 else ElementTriP1()
    basis = Basis(mesh, ElementVector(elem))
    scalar = basis.with_element(elem)
    bf = mesh.boundary_facets()
    return _Discretisation(mesh, vertex_of, basis, scalar, used[mesh.facets[:, bf]], bf)


def _dofs(disc: _Discretisation, nodes: np.ndarray, component: int,
          values: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The vector DOFs of a node set's component, and their prescribed values when ``values`` (one per node) are
    given: the vertex DOFs, plus (P2) the midpoint DOFs of the boundary edges with both ends in the set."""
    nodes = np.asarray(nodes, np.int64)
    if nodes.size == 0:
        raise ValueError("an empty node set")
    if component not in (0, 1):
        raise ValueError(f"displacement component {component!r}: must be 0 (x) or 1 (y) in 2D")
    if nodes.min() < 0 or nodes.max() >= len(disc.vertex_of):
        raise ValueError(f"node indices out of range 0..{len(disc.vertex_of) - 1}")
    v = disc.vertex_of[nodes]
    if np.any(v < 0):
        raise ValueError(f"{int(np.sum(v < 0))} node(s) of the set belong to no cell of the body")
    dofs = [disc.basis.nodal_dofs[component, v]]
    vals = [values] if values is not None else []
    if disc.basis.facet_dofs.shape[0]:
        a, b = disc.boundary_edges
        inset = np.isin(a, nodes) & np.isin(b, nodes)
        dofs.append(disc.basis.facet_dofs[component, disc.boundary_facets[inset]])
        if values is not None:
            where = {int(n): float(x) for n, x in zip(nodes, values)}
            vals.append(np.array([(where[int(p)] + where[int(q)]) / 2 for p, q in zip(a[inset], b[inset])]))
    d = np.concatenate(dofs).astype(np.int64)
    return d, (np.concatenate(vals) if values is not None else np.empty(0))


def _symmetry_conditions(body: Body) -> list[Fixed]:
    lo, hi = body.bounds()
    tol = SYMMETRY_TOL * float(np.max(hi - lo) or 1.0)
    used = np.unique(np.asarray(body.cells))
    out = []
    for plane in body.symmetry:
        if plane.axis == 2:
            continue  # z = c: the 2D state is already symmetric about its own plane
        on = used[np.abs(body.points[used, plane.axis] - plane.offset) <= tol]
        if on.size == 0:
            raise ValueError(f"no node of the body lies on its symmetry plane {plane.name}")
        out.append(Fixed(on, plane.axis, 0.0))
    return out


def _rigid_modes_held(disc: _Discretisation, D: np.ndarray) -> None:
    """Refuse conditions that leave a rigid-body motion (x, y translation, rotation about z) of the body free:
    the prescribed DOFs must see all three as independent motions."""
    X = disc.basis.doflocs  # (2, N): location of each vector DOF
    comp = np.arange(disc.basis.N) % 2  # interleaved DOFs: x, y, x, y, ...
    c = X.mean(axis=1)  # rotation about the centroid keeps the three columns of comparable size
    R = np.column_stack([comp == 0, comp == 1, np.where(comp == 0, -(X[1] - c[1]), X[0] - c[0])]).astype(float)
    R[:, 2] /= float(np.ptp(X, axis=1).max() or 1.0)
    s = np.linalg.svd(R[D], compute_uv=False) if D.size >= 3 else np.zeros(1)
    if s.min() <= 1e-10 * s.max():
        raise ValueError("the conditions leave a rigid-body motion of the body free (prescribe enough "
                         "displacements to hold both translations and the rotation)")


# -- the solution -------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class StaticSolution:
    """The static linear-elastic solution of a body (see the module docstring). Units: mm, N, MPa, mJ."""

    body: Body
    young: float
    poisson: float
    plane: str
    thickness: float
    order: int
    displacement: np.ndarray  # (n, 3) at the body's points [mm]; NaN at points no cell uses
    energy: float  # strain energy t/2 u^T K u [mJ]
    _disc: _Discretisation = field(repr=False)
    _u: np.ndarray = field(repr=False)  # vector DOFs [mm]
    _Ku: np.ndarray = field(repr=False)  # K u per unit thickness [N/mm]
    _lam: float = field(repr=False)  # lambda* [MPa]
    _mu: float = field(repr=False)
    _cache: dict = field(default_factory=dict, repr=False)  # the projected stress, computed on first use

    @property
    def _stress_dofs(self) -> np.ndarray:
        """(3, N_scalar): the projected sxx, syy, sxy (a stiffness-only use, the L panel's, never needs them)."""
        if "stress" not in self._cache:
            self._cache["stress"] = _project_stress(self._disc, self._u, self._lam, self._mu)
        return self._cache["stress"]

    def reaction(self, nodes, component: int) -> float:
        """The total reaction [N, over the thickness] at a node set's DOFs of one component: t sum (K u - f)_i
        with f = 0, the force the supports exert on the body there (its vertex DOFs and, with P2, the midpoints of
        the boundary edges between its nodes). On a set whose displacement is prescribed it is the force that
        drives it; the sum over all prescribed DOFs of a component is zero (equilibrium)."""
        d, _ = _dofs(self._disc, np.unique(np.asarray(nodes, np.int64).ravel()), component)
        return float(self.thickness * self._Ku[d].sum())

    def stress_at(self, points, projected: bool = True) -> np.ndarray:
        """The Cauchy stress (k, 3, 3) [MPa] at points (k, 2) (or (k, 3); z ignored) of the body: by default the
        continuous L2 projection of the element stress, with ``projected=False`` the raw element stress. The
        zz component is 0 in plane stress and lambda* (eps_xx + eps_yy) = nu (sxx + syy) in plane strain. Points
        outside the mesh are refused with ValueError."""
        P = _as_points(points)
        cells, X = _locate(self._disc, P)
        if projected:
            Phi = _probe(self._disc.scalar, cells, X)
            sxx, syy, sxy = (Phi @ self._stress_dofs.T).T
        else:
            Gx, Gy = _probe(self._disc.scalar, cells, X, grad=True)
            ux, uy = self._u[0::2], self._u[1::2]
            exx, eyy, exy = Gx @ ux, Gy @ uy, 0.5 * (Gy @ ux + Gx @ uy)
            tr = exx + eyy
            sxx, syy, sxy = self._lam * tr + 2 * self._mu * exx, self._lam * tr + 2 * self._mu * eyy, 2 * self._mu * exy
        return _tensor(sxx, syy, sxy, self.poisson if self.plane == "strain" else 0.0)

    def displacement_at(self, points) -> np.ndarray:
        """The displacement (k, 3) [mm] at points (k, 2) or (k, 3) of the body, interpolated by the elements."""
        P = _as_points(points)
        cells, X = _locate(self._disc, P)
        Phi = _probe(self._disc.scalar, cells, X)
        out = np.zeros((len(P), 3))
        out[:, 0], out[:, 1] = Phi @ self._u[0::2], Phi @ self._u[1::2]
        return out

    @property
    def nodal_stress(self) -> np.ndarray:
        """The projected stress (n, 3, 3) [MPa] at the body's points (NaN at points no cell uses)."""
        v = self._disc.vertex_of
        s = np.full((3, len(v)), np.nan)
        ok = v >= 0
        s[:, ok] = self._stress_dofs[:, self._disc.scalar.nodal_dofs[0, v[ok]]]
        return _tensor(*s, self.poisson if self.plane == "strain" else 0.0)


def _tensor(sxx, syy, sxy, nu_zz: float) -> np.ndarray:
    out = np.zeros((len(sxx), 3, 3))
    out[:, 0, 0], out[:, 1, 1] = sxx, syy
    out[:, 0, 1] = out[:, 1, 0] = sxy
    out[:, 2, 2] = nu_zz * (np.asarray(sxx) + np.asarray(syy))
    return out


def _as_points(points) -> np.ndarray:
    P = np.asarray(points, float)
    if P.ndim == 1:
        P = P[None]
    if P.ndim != 2 or P.shape[1] not in (2, 3):
        raise ValueError(f"points have shape {np.shape(points)}; they must be (k, 2) or (k, 3)")
    return P[:, :2]


def _locate(disc: _Discretisation, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cell of each point, its reference coordinates (2, k)). matplotlib's trapezoid map finds the cells (skfem's
    own finder falls back to a dense search over all cells, too much memory for many points); a point on the
    boundary that rounding puts just outside is found by nudging it inwards a little in turn."""
    m = disc.mesh
    if "finder" not in disc.cache:
        disc.cache["finder"] = Triangulation(m.p[0], m.p[1], m.t.T).get_trifinder()
    finder = disc.cache["finder"]
    cells = np.asarray(finder(P[:, 0], P[:, 1]), np.int64)
    eps = 1e-9 * float(np.ptp(m.p, axis=1).max())
    for dx, dy in ((eps, 0), (-eps, 0), (0, eps), (0, -eps)):
        miss = cells < 0
        if not miss.any():
            break
        cells[miss] = finder(P[miss, 0] + dx, P[miss, 1] + dy)
    if np.any(cells < 0):
        raise ValueError(f"{int(np.sum(cells < 0))} point(s) lie outside the body's mesh, e.g. "
                         f"{P[np.argmax(cells < 0)].tolist()}")
    X = disc.basis.mapping.invF(P.T[:, :, None], tind=cells)[:, :, 0]
    return cells, X


def _probe(basis: Basis, cells: np.ndarray, X: np.ndarray, grad: bool = False):
    """The sparse matrix (k, N) that evaluates a scalar field of ``basis`` (or, with ``grad``, the two matrices of
    its x and y derivatives) at points given by their cells and reference coordinates."""
    k = len(cells)
    cols = basis.element_dofs[:, cells]  # (Nbfun, k)
    rows = np.broadcast_to(np.arange(k), cols.shape)
    Xq = X[:, :, None]
    fields = [basis.elem.gbasis(basis.mapping, Xq, j, tind=cells)[0] for j in range(basis.Nbfun)]
    if not grad:
        vals = np.array([np.asarray(f)[:, 0] for f in fields])
        return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(k, basis.N))
    G = np.array([f.grad[:, :, 0] for f in fields])  # (Nbfun, 2, k)
    return tuple(sp.csr_matrix((G[:, a].ravel(), (rows.ravel(), cols.ravel())), shape=(k, basis.N))
                 for a in (0, 1))


def lame_2d(young: float, poisson: float, plane: str) -> tuple[float, float]:
    """(lambda*, mu) [MPa] of the 2D state: lambda* = lambda in plane strain, 2 lambda mu / (lambda + 2 mu) =
    E nu / (1 - nu^2) in plane stress."""
    if plane not in PLANES:
        raise ValueError(f"plane {plane!r}: must be 'stress' or 'strain'")
    if not (young > 0 and np.isfinite(young)):
        raise ValueError(f"Young's modulus {young!r}: must be a positive number [MPa]")
    if not (-1.0 < poisson < 0.5):
        raise ValueError(f"Poisson's ratio {poisson!r}: must lie in (-1, 0.5)")
    lam, mu, M = elastic_constants(young, poisson)
    return (lam if plane == "strain" else 2 * lam * mu / M), mu


def solve_static(body: Body, young: float, poisson: float, plane: str = "stress", thickness: float = 1.0,
                 conditions=(), order: int = 2, symmetry: bool = True) -> StaticSolution:
    """Solve the static linear-elastic problem of a 2D body (see the module docstring).

    ``young`` [MPa], ``poisson``, ``plane`` ('stress' or 'strain'), ``thickness`` [mm] (scales reactions and
    energy), ``conditions``: :class:`Fixed` rows; ``order``: 2 (P2, the default) or 1 (P1); ``symmetry``: add the
    body's symmetry planes as zero normal displacement (True) or not (False: the caller's conditions hold them).
    """
    if not (thickness > 0 and np.isfinite(thickness)):
        raise ValueError(f"thickness {thickness!r}: must be a positive number [mm]")
    lam, mu = lame_2d(young, poisson, plane)
    disc = _discretise(body, order)
    conditions = list(conditions) + (_symmetry_conditions(body) if symmetry else [])
    if not conditions:
        raise ValueError("no conditions: a body held nowhere has no static solution")
    x = np.zeros(disc.basis.N)
    given = np.zeros(disc.basis.N, bool)
    for c in conditions:
        if not isinstance(c, Fixed):
            raise ValueError(f"condition {c!r}: must be a Fixed")
        d, v = _dofs(disc, c.nodes, c.component, c.value)
        clash = given[d] & ~np.isclose(x[d], v, rtol=1e-12, atol=1e-12 * (np.abs(v).max() or 1.0))
        if clash.any():
            raise ValueError(f"conditions prescribe different values to {int(clash.sum())} DOF(s) of component "
                             f"{c.component} (e.g. a Fixed on a symmetry plane's nodes)")
        x[d], given[d] = v, True
    D = np.flatnonzero(given)
    _rigid_modes_held(disc, D)
    K = asm(linear_elasticity(lam, mu), disc.basis).tocsr()
    f = np.zeros(disc.basis.N)
    A, b, _, I = condense(K, f, x=x, D=D)
    try:
        # K is symmetric positive definite once the rigid motions are held: SuperLU in its symmetric mode (minimum
        # degree on A + A^T, no pivoting) is about twice as fast as spsolve's default and as accurate
        lu = spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError as e:
        raise ValueError(f"the stiffness is singular under these conditions ({e}): a part of the body is "
                         f"held nowhere") from None
    x[I] = lu.solve(b)
    if not np.all(np.isfinite(x)):
        raise ValueError("the solve gave non-finite displacements: the conditions do not hold the body")
    Ku = K @ x
    energy = 0.5 * thickness * float(x @ Ku)
    u = np.full((body.n, 3), np.nan)
    ok = disc.vertex_of >= 0
    u[ok, 0] = x[disc.basis.nodal_dofs[0, disc.vertex_of[ok]]]
    u[ok, 1] = x[disc.basis.nodal_dofs[1, disc.vertex_of[ok]]]
    u[ok, 2] = 0.0
    return StaticSolution(body, float(young), float(poisson), plane, float(thickness), order, u, energy, disc, x,
                          Ku, lam, mu)


def _project_stress(disc: _Discretisation, x: np.ndarray, lam: float, mu: float) -> np.ndarray:
    """The L2 projection (3, N_scalar) of the element stress onto the continuous scalar space: M s = (sigma, phi)."""
    S = disc.scalar
    gx, gy = S.interpolate(x[0::2]).grad, S.interpolate(x[1::2]).grad  # (2, nelems, nqp) each
    exx, eyy, exy = gx[0], gy[1], 0.5 * (gx[1] + gy[0])
    tr = exx + eyy
    comps = (lam * tr + 2 * mu * exx, lam * tr + 2 * mu * eyy, 2 * mu * exy)
    M = asm(BilinearForm(lambda u, v, w: u * v), S).tocsc()
    rhs = LinearForm(lambda v, w: w["s"] * v)
    lu = spla.splu(M, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return np.array([lu.solve(asm(rhs, S, s=c)) for c in comps])


# -- the L panel --------------------------------------------------------------------------------------------------

LPANEL = {"young": 25850.0, "poisson": 0.18, "thickness": 100.0, "U": 0.1}
"""The L panel of ``lpanel-sph-elastic``: E [MPa], nu, thickness [mm] and the strip's displacement U [mm]."""


def lpanel_stiffness(body: Body, plane: str = "stress", hold_strip_x: bool = False, order: int = 2,
                     young: float = LPANEL["young"], poisson: float = LPANEL["poisson"],
                     thickness: float = LPANEL["thickness"], U: float = LPANEL["U"]) -> float:
    """The secant stiffness F/U [N/mm] of the L panel's load strip: the reference of ``lpanel-sph-elastic``.

    The body is the L panel (outline (0,0)-(250,0)-(250,250)-(500,250)-(500,500)-(0,500) mm) with facet sets
    ``clamped`` (the bottom edge y = 0, 0 <= x <= 250: both components held) and ``load_strip`` (y = 250,
    470 <= x <= 500: vertical displacement U, horizontal motion free, or held too with ``hold_strip_x``), as
    :func:`tlsph.body.shapes.l_panel` builds it. F is the vertical reaction of the strip over the thickness, so
    F/U = 2 W / U^2 with W the strain energy. Linear elasticity makes it independent of U.

    The stress is singular at the re-entrant corner (250, 250), at the ends of the clamped edge and most of all at
    the strip's inner end x = 470 (a rigid punch: square-root singular), so F/U converges slowly on a uniform mesh
    (0.55 % high at size 6.25 mm, P2) and fast on one graded towards those points (tests/test_fe_static.py: 0.05 %
    per halving at size 12.5 with size/25 at the points; converged about 60170 N/mm in plane stress, plane strain
    3.40 % stiffer, the strip's horizontal motion held 4.5 % stiffer).
    """
    strip, clamped = facet_nodes(body, "load_strip"), facet_nodes(body, "clamped")
    conds = [Fixed(clamped, 0), Fixed(clamped, 1), Fixed(strip, 1, U)]
    if hold_strip_x:
        conds.append(Fixed(strip, 0))
    sol = solve_static(body, young, poisson, plane, thickness, conds, order, symmetry=False)
    return sol.reaction(strip, 1) / U
