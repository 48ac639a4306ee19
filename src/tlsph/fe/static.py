"""The static linear-elastic reference solution of a 2D or 3D body: what the SPH runs of a body are checked against.

A 2D :class:`~tlsph.body.body.Body` of triangles (quads are split into two triangles each) or a 3D body of
tetrahedra (hexahedra are split into six tetrahedra each, below) is solved for the equilibrium of small-strain
isotropic linear elasticity under prescribed displacements, with scikit-fem's Lagrange elements (P2 by default,
P1 on request) and scipy's sparse direct solver. It is the reference of the elastic body cases
``plate-hole-sph-elastic`` (the hole's stress concentration, the stress along the ligament) and
``lpanel-sph-elastic`` (the secant stiffness F/U of the L panel's load strip, :func:`lpanel_stiffness`), and of
the secant stiffness (a reaction over a prescribed displacement) of 3D mesh bodies.

Equations (units mm, N, MPa, mJ). 2D: displacement u(x, y) in the x-y plane, strain eps = sym(grad u), and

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

Boundary conditions are :class:`Fixed` rows: a component (0 = x, 1 = y; 2 = z in 3D) of the displacement
prescribed on a set of the body's nodes [mm]. With P2 the edge-midpoint DOFs of the boundary edges whose two end
nodes are both in the set get the mean of the end values (exact for values linear along the edge), so a constraint
acts on whole boundary edges, as on the continuum; an interior node in a set constrains its vertex DOF only. The
body's **symmetry planes** are applied automatically (``symmetry=True``, the default): each plane X[axis] = offset
with axis 0 or 1 adds zero normal displacement on the nodes lying on it (to 1e-8 of the body's size) and on the
boundary edges between them; in 2D a plane z = c (axis 2) is the 2D state itself and adds nothing. Pass
``symmetry=False`` to impose them yourself. Two rows that prescribe different values to one DOF are refused, and so
are conditions that leave a rigid-body motion free.

**3D** (a body of dimension 3; ``plane`` does not apply and ``thickness`` must stay 1.0). Displacement
u(x, y, z), the same equations with the full 3D law sigma = lambda tr(eps) I + 2 mu eps, lambda = E nu / ((1 + nu)
(1 - 2 nu)), mu = E / (2 (1 + nu)); in Voigt form (eps_xx, eps_yy, eps_zz, gamma_yz, gamma_xz, gamma_xy) sigma =
E / ((1 + nu)(1 - 2 nu)) [[1 - nu, nu, nu, 0, 0, 0], [nu, 1 - nu, nu, 0, 0, 0], [nu, nu, 1 - nu, 0, 0, 0],
(1 - 2 nu) / 2 on the three shear terms]. Elements: tetrahedral P1 (4 nodes) or P2 (10: the vertices and the
edge midpoints). K [N/mm] and the reactions [N] are the body's own, the energy 1/2 u^T K u [mJ]. A hexahedron
(meshio's / VTK's node order) is split into the six tetrahedra around its 0-6 diagonal (:data:`HEX_TETS`), which
cut each face along one diagonal; that is conforming where every face two hexahedra share is cut along the same
diagonal from both sides -- true for a structured grid of like-oriented cells (as
:func:`tlsph.body.shapes.box` builds), checked for every mesh, and a mesh that fails it is refused (give it as
tetrahedra). With P2 the midpoint DOFs of the boundary edges (the edges of the boundary triangles) whose two end
nodes are both in a set get the mean of the end values, as in 2D; every symmetry plane, of axis 0, 1 or 2, adds
zero normal displacement; the conditions must hold the six rigid motions (three translations, three rotations).
A 3D solution gives the nodal displacement (n, 3), the reactions of components 0-2 and the energy; the stress and
the displacement between nodes (:meth:`StaticSolution.stress_at`, :meth:`~StaticSolution.displacement_at`,
:attr:`~StaticSolution.nodal_stress`) are 2D only and refused in 3D with ValueError.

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
ed. (1970) (the two plane problems); Dompierre, Labbe, Vallet & Camarero, *How to subdivide pyramids, prisms and
hexahedra into tetrahedra*, 8th International Meshing Roundtable (1999) (conforming splits of hexahedra);
Gustafsson & McBain, scikit-fem, JOSS 5 (2020) 2369.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from matplotlib.tri import Triangulation
from skfem import (Basis, BilinearForm, ElementTetP1, ElementTetP2, ElementTriP1, ElementTriP2, ElementVector,
                   LinearForm, MeshTet, MeshTri, asm, condense)
from skfem.models.elasticity import linear_elasticity

from tlsph.body.body import Body
from tlsph.physics.elasticity import elastic_constants

PLANES = ("stress", "strain")
"""The 2D states: plane stress (sigma_zz = 0) and plane strain (eps_zz = 0)."""

SYMMETRY_TOL = 1e-8
"""A node lies on a symmetry plane when it is within this fraction of the body's size of it."""

HEX_TETS = ((0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6))
"""The six tetrahedra of a hexahedron (meshio's / VTK's node order: 0-3 one face, 4-7 the opposite one, i + 4
above i) around its 0-6 diagonal. They split each face along one diagonal, :data:`HEX_FACE_DIAGONALS`."""

HEX_FACE_DIAGONALS = (((0, 1, 2, 3), (0, 2)), ((4, 5, 6, 7), (4, 6)), ((0, 1, 5, 4), (0, 5)),
                      ((1, 2, 6, 5), (1, 6)), ((2, 3, 7, 6), (3, 6)), ((3, 0, 4, 7), (0, 7)))
"""Each face of a hexahedron (its local nodes) and the diagonal (local nodes) along which :data:`HEX_TETS` split
it. Two hexahedra sharing a face must split it along the same diagonal for the tetrahedra to be conforming: true
for a structured grid whose cells all have the same orientation (node 0 at the same corner), checked for any mesh."""


@dataclass(frozen=True, eq=False)  # eq=False: fields are arrays, and == between them is no bool
class Fixed:
    """A prescribed displacement: component ``component`` (0 = x, 1 = y, 2 = z: a 3D body's only) of the nodes
    ``nodes`` (indices of the body's points) equals ``value`` [mm] (one value for all, or one per node)."""

    nodes: np.ndarray
    component: int
    value: float | np.ndarray = 0.0

    def __post_init__(self):
        nodes = np.unique(np.asarray(self.nodes, np.int64).ravel())
        if nodes.size == 0:
            raise ValueError("a Fixed condition on an empty node set: it would constrain nothing")
        if self.component not in (0, 1, 2):
            raise ValueError(f"displacement component {self.component!r}: must be 0 (x), 1 (y) or 2 (z, 3D only)")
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
    """The sorted node indices of the body's facet set ``name`` (2D: the end nodes of its edges, 3D: the corner
    nodes of its faces), or of its node set of that name when it has no such facet set."""
    if name in body.facet_sets:
        return np.unique(np.asarray(body.facet_sets[name], np.int64))
    if name in body.node_sets:
        return np.unique(np.asarray(body.node_sets[name], np.int64))
    raise ValueError(f"the body has no facet or node set {name!r}; it has {body.regions}")


# -- the mesh and its DOFs ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Discretisation:
    """The skfem mesh of a body and the maps between the body's points and the mesh's vertices."""

    mesh: MeshTri | MeshTet
    vertex_of: np.ndarray  # (body.n,) mesh vertex of each body point, -1 for a point no cell uses
    basis: Basis  # vector P1 or P2
    scalar: Basis  # the scalar element of the same order, same quadrature
    boundary_edges: np.ndarray  # (2, nb) body point indices of the mesh's boundary edges
    boundary_facets: np.ndarray  # (nb,) their mesh indices: facets in 2D, edges in 3D (where P2 has its mid DOFs)
    cache: dict = field(default_factory=dict, repr=False)  # the point finder, built on first use

    @property
    def dim(self) -> int:
        return self.mesh.p.shape[0]


def _discretise(body: Body, order: int) -> _Discretisation:
    if body.dim not in (2, 3) or not body.is_mesh:
        raise ValueError(f"the static FE reference needs a 2D mesh body (triangles, quads) or a 3D mesh body "
                         f"(tetrahedra, hexahedra); this one is a {body.dim}D "
                         f"{'mesh' if body.is_mesh else 'particle set'}")
    cells = np.asarray(body.cells, np.int64)
    if body.dim == 3:
        simp = _tetrahedra(body.cell_type, cells)
    elif body.cell_type == "triangle":
        simp = cells
    elif body.cell_type == "quad":
        # two triangles per quad (its 0-2 diagonal): cheap, and conforming because quads share whole edges
        simp = np.vstack([cells[:, [0, 1, 2]], cells[:, [0, 2, 3]]])
    else:
        raise ValueError(f"cell type {body.cell_type!r}: the static FE reference takes triangles or quads")
    if len(simp) == 0:
        raise ValueError("the body has no cells")
    if order not in (1, 2):
        raise ValueError(f"element order {order!r}: must be 1 (P1) or 2 (P2)")
    # points no cell uses (a gmsh geometry point, say) would leave zero rows in K: the mesh takes the used ones
    used = np.unique(simp)
    vertex_of = np.full(body.n, -1, np.int64)
    vertex_of[used] = np.arange(used.size)
    d = body.dim
    P = np.asarray(body.points, float)[used, :d]
    Mesh, P1, P2 = (MeshTri, ElementTriP1, ElementTriP2) if d == 2 else (MeshTet, ElementTetP1, ElementTetP2)
    mesh = Mesh(np.ascontiguousarray(P.T), np.ascontiguousarray(vertex_of[simp].T))
    elem = P2() if order == 2 else P1()
    basis = Basis(mesh, ElementVector(elem))
    scalar = basis.with_element(elem)
    if d == 2:
        bf = mesh.boundary_facets()
        return _Discretisation(mesh, vertex_of, basis, scalar, used[mesh.facets[:, bf]], bf)
    be = mesh.boundary_edges()  # the edges of the boundary triangles
    return _Discretisation(mesh, vertex_of, basis, scalar, used[mesh.edges[:, be]], be)


def _tetrahedra(cell_type: str, cells: np.ndarray) -> np.ndarray:
    """The tetrahedra (s, 4) of a 3D body's cells: tetrahedra as they are, hexahedra split into six each
    (:data:`HEX_TETS`) once the split is known to be conforming (:data:`HEX_FACE_DIAGONALS`)."""
    if cell_type == "tetra":
        if cells.shape[1] != 4:
            raise ValueError(f"tetra cells with {cells.shape[1]} nodes: the static FE reference takes 4-node "
                             f"tetrahedra")
        return cells
    if cell_type != "hexahedron":
        raise ValueError(f"cell type {cell_type!r}: the static FE reference takes tetrahedra or hexahedra in 3D")
    if cells.shape[1] != 8:
        raise ValueError(f"hexahedron cells with {cells.shape[1]} nodes: the static FE reference takes 8-node "
                         f"hexahedra")
    faces = np.array([f for f, _ in HEX_FACE_DIAGONALS])
    diags = np.array([g for _, g in HEX_FACE_DIAGONALS])
    F = np.sort(cells[:, faces].reshape(-1, 4), axis=1)  # (6 m, 4): each face of each cell, by its nodes
    G = np.sort(cells[:, diags].reshape(-1, 2), axis=1)  # the diagonal its tetrahedra cut it along
    n = int(cells.max()) + 1
    _, group = np.unique(F, axis=0, return_inverse=True)
    group = group.ravel()
    code = G[:, 0] * n + G[:, 1]
    lo = np.full(group.max() + 1, np.iinfo(np.int64).max)
    hi = np.full(group.max() + 1, -1)
    np.minimum.at(lo, group, code)
    np.maximum.at(hi, group, code)
    bad = int(np.sum(lo != hi))
    if bad:
        raise ValueError(f"the six-tetrahedra split of the hexahedra (around each one's 0-6 diagonal) does not "
                         f"conform: {bad} face(s) shared by two hexahedra are cut along different diagonals from "
                         f"the two sides (cells of different orientation); give the body as tetrahedra")
    return cells[:, np.array(HEX_TETS)].reshape(-1, 4)


def _dofs(disc: _Discretisation, nodes: np.ndarray, component: int,
          values: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The vector DOFs of a node set's component, and their prescribed values when ``values`` (one per node) are
    given: the vertex DOFs, plus (P2) the midpoint DOFs of the boundary edges with both ends in the set (2D: the
    boundary facets, 3D: the edges of the boundary triangles)."""
    nodes = np.asarray(nodes, np.int64)
    if nodes.size == 0:
        raise ValueError("an empty node set")
    if disc.dim == 2 and component not in (0, 1):
        raise ValueError(f"displacement component {component!r}: must be 0 (x) or 1 (y) in 2D")
    if component not in (0, 1, 2):
        raise ValueError(f"displacement component {component!r}: must be 0 (x), 1 (y) or 2 (z) in 3D")
    if nodes.min() < 0 or nodes.max() >= len(disc.vertex_of):
        raise ValueError(f"node indices out of range 0..{len(disc.vertex_of) - 1}")
    v = disc.vertex_of[nodes]
    if np.any(v < 0):
        raise ValueError(f"{int(np.sum(v < 0))} node(s) of the set belong to no cell of the body")
    dofs = [disc.basis.nodal_dofs[component, v]]
    vals = [values] if values is not None else []
    mid = disc.basis.facet_dofs if disc.dim == 2 else disc.basis.edge_dofs
    if mid.shape[0]:
        a, b = disc.boundary_edges
        inset = np.isin(a, nodes) & np.isin(b, nodes)
        dofs.append(mid[component, disc.boundary_facets[inset]])
        if values is not None:
            at = np.zeros(len(disc.vertex_of))  # the set's values by body point
            at[nodes] = values
            vals.append(0.5 * (at[a[inset]] + at[b[inset]]))
    d = np.concatenate(dofs).astype(np.int64)
    return d, (np.concatenate(vals) if values is not None else np.empty(0))


def _symmetry_conditions(body: Body) -> list[Fixed]:
    lo, hi = body.bounds()
    tol = SYMMETRY_TOL * float(np.max(hi - lo) or 1.0)
    used = np.unique(np.asarray(body.cells))
    out = []
    for plane in body.symmetry:
        if plane.axis == 2 and body.dim == 2:
            continue  # z = c: the 2D state is already symmetric about its own plane
        on = used[np.abs(body.points[used, plane.axis] - plane.offset) <= tol]
        if on.size == 0:
            raise ValueError(f"no node of the body lies on its symmetry plane {plane.name}")
        out.append(Fixed(on, plane.axis, 0.0))
    return out


def _rigid_modes_held(disc: _Discretisation, D: np.ndarray) -> None:
    """Refuse conditions that leave a rigid-body motion of the body free (2D: x, y translation and rotation about
    z; 3D: three translations and three rotations): the prescribed DOFs must see all of them as independent
    motions."""
    X = disc.basis.doflocs  # (dim, N): location of each vector DOF
    d = X.shape[0]
    comp = np.arange(disc.basis.N) % d  # interleaved DOFs: x, y(, z), x, y(, z), ...
    c = X.mean(axis=1)  # rotation about the centroid keeps the columns of comparable size
    r = X - c[:, None]
    size = float(np.ptp(X, axis=1).max() or 1.0)
    if d == 2:
        R = np.column_stack([comp == 0, comp == 1, np.where(comp == 0, -r[1], r[0])]).astype(float)
        R[:, 2] /= size
        what = "both translations and the rotation"
    else:
        # the rotation about axis a moves X by e_a x r: component k of it at each DOF of component k
        rot = [np.choose(comp, [np.zeros_like(r[0]), -r[2], r[1]]),  # about x: (0, -rz, ry)
               np.choose(comp, [r[2], np.zeros_like(r[0]), -r[0]]),  # about y: (rz, 0, -rx)
               np.choose(comp, [-r[1], r[0], np.zeros_like(r[0])])]  # about z: (-ry, rx, 0)
        R = np.column_stack([comp == 0, comp == 1, comp == 2] + [q / size for q in rot]).astype(float)
        what = "the three translations and the three rotations"
    m = R.shape[1]
    s = np.linalg.svd(R[D], compute_uv=False) if D.size >= m else np.zeros(1)
    if s.min() <= 1e-10 * s.max():
        raise ValueError(f"the conditions leave a rigid-body motion of the body free (prescribe enough "
                         f"displacements to hold {what})")


# -- the solution -------------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class StaticSolution:
    """The static linear-elastic solution of a body (see the module docstring). Units: mm, N, MPa, mJ."""

    body: Body
    young: float
    poisson: float
    plane: str | None  # 'stress' or 'strain' in 2D, None in 3D
    thickness: float  # [mm] in 2D; 1.0 in 3D
    order: int
    displacement: np.ndarray  # (n, 3) at the body's points [mm] (z zero in 2D); NaN at points no cell uses
    energy: float  # strain energy t/2 u^T K u [mJ]
    _disc: _Discretisation = field(repr=False)
    _u: np.ndarray = field(repr=False)  # vector DOFs [mm]
    _Ku: np.ndarray = field(repr=False)  # K u per unit thickness [N/mm]
    _lam: float = field(repr=False)  # lambda* [MPa] (3D: lambda)
    _mu: float = field(repr=False)
    _cache: dict = field(default_factory=dict, repr=False)  # the projected stress, computed on first use

    def _only_2d(self, what: str) -> None:
        if self._disc.dim != 2:
            raise ValueError(f"{what} of a 3D solution: not provided (the static FE reference gives a 3D body's "
                             f"displacement, reactions and energy only)")

    @property
    def _stress_dofs(self) -> np.ndarray:
        """(3, N_scalar): the projected sxx, syy, sxy (a stiffness-only use, the L panel's, never needs them)."""
        self._only_2d("the stress")
        if "stress" not in self._cache:
            self._cache["stress"] = _project_stress(self._disc, self._u, self._lam, self._mu)
        return self._cache["stress"]

    def reaction(self, nodes, component: int) -> float:
        """The total reaction [N, over the thickness in 2D] at a node set's DOFs of one component (0, 1, or 2 in
        3D): t sum (K u - f)_i with f = 0 (t = 1 in 3D), the force the supports exert on the body there (its vertex
        DOFs and, with P2, the midpoints of the boundary edges between its nodes). On a set whose displacement is
        prescribed it is the force that drives it; the sum over all prescribed DOFs of a component is zero
        (equilibrium)."""
        d, _ = _dofs(self._disc, np.unique(np.asarray(nodes, np.int64).ravel()), component)
        return float(self.thickness * self._Ku[d].sum())

    def stress_at(self, points, projected: bool = True) -> np.ndarray:
        """The Cauchy stress (k, 3, 3) [MPa] at points (k, 2) (or (k, 3); z ignored) of the body: by default the
        continuous L2 projection of the element stress, with ``projected=False`` the raw element stress. The
        zz component is 0 in plane stress and lambda* (eps_xx + eps_yy) = nu (sxx + syy) in plane strain. Points
        outside the mesh are refused with ValueError. 2D only (a 3D solution refuses it)."""
        self._only_2d("stress_at")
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
        """The displacement (k, 3) [mm] at points (k, 2) or (k, 3) of the body, interpolated by the elements. 2D
        only (a 3D solution refuses it: its nodal values are :attr:`displacement`)."""
        self._only_2d("displacement_at")
        P = _as_points(points)
        cells, X = _locate(self._disc, P)
        Phi = _probe(self._disc.scalar, cells, X)
        out = np.zeros((len(P), 3))
        out[:, 0], out[:, 1] = Phi @ self._u[0::2], Phi @ self._u[1::2]
        return out

    @property
    def nodal_stress(self) -> np.ndarray:
        """The projected stress (n, 3, 3) [MPa] at the body's points (NaN at points no cell uses). 2D only."""
        self._only_2d("nodal_stress")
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
    lam, mu = lame_3d(young, poisson)
    return (lam if plane == "strain" else 2 * lam * mu / (lam + 2 * mu)), mu


def lame_3d(young: float, poisson: float) -> tuple[float, float]:
    """(lambda, mu) [MPa] of 3D isotropic elasticity: lambda = E nu / ((1 + nu)(1 - 2 nu)), mu = E / (2 (1 + nu))."""
    if not (young > 0 and np.isfinite(young)):
        raise ValueError(f"Young's modulus {young!r}: must be a positive number [MPa]")
    if not (-1.0 < poisson < 0.5):
        raise ValueError(f"Poisson's ratio {poisson!r}: must lie in (-1, 0.5)")
    lam, mu, _ = elastic_constants(young, poisson)
    return lam, mu


def solve_static(body: Body, young: float, poisson: float, plane: str = "stress", thickness: float = 1.0,
                 conditions=(), order: int = 2, symmetry: bool = True) -> StaticSolution:
    """Solve the static linear-elastic problem of a 2D or 3D body (see the module docstring).

    ``young`` [MPa], ``poisson``, ``plane`` ('stress' or 'strain'; 2D only: a 3D body ignores it and uses the full
    3D constants lambda, mu), ``thickness`` [mm] (2D: scales reactions and energy; 3D: must stay 1.0, else
    ValueError -- a 3D body's reactions are its own), ``conditions``: :class:`Fixed` rows; ``order``: 2 (P2, the
    default) or 1 (P1); ``symmetry``: add the body's symmetry planes as zero normal displacement (True) or not
    (False: the caller's conditions hold them).
    """
    if not (thickness > 0 and np.isfinite(thickness)):
        raise ValueError(f"thickness {thickness!r}: must be a positive number [mm]")
    if body.dim == 3:
        if thickness != 1.0:
            raise ValueError(f"thickness {thickness!r} of a 3D body: it has none (leave it 1.0); its reactions are "
                             f"over its own extent")
        lam, mu = lame_3d(young, poisson)
        plane = None
    else:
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
    u[ok] = 0.0  # z stays zero in 2D
    for k in range(disc.dim):
        u[ok, k] = x[disc.basis.nodal_dofs[k, disc.vertex_of[ok]]]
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
