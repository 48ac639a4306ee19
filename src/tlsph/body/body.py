"""A body: the reference geometry a solver discretises, with its named regions and symmetry planes.

A :class:`Body` is either a **mesh** (nodes and cells of one type of the body's dimension, as meshio names them:
``line``, ``triangle``, ``quad``, ``tetra``, ``hexahedron``) or a **particle set** (points with a volume each, no
cells). Either way it carries

- ``node_sets``: named sets of point indices (a gmsh physical group of any dimension: the nodes of its entities);
- ``cell_sets``: named sets of cell indices (physical groups of the body's dimension, other formats' cell sets);
- ``facet_sets``: named boundary pieces of dimension dim - 1 as node connectivity (2D: segments (f, 2), 3D:
  triangles or quads), the edges and faces a boundary condition may put a layer of particles along;
- ``symmetry``: mirror planes, each an axis (0, 1, 2 for x, y, z) and an offset [mm]: the body is one side of
  the plane and the other side is its mirror image.

Coordinates are (n, 3) in mm whatever the dimension (unused ones zero). 2D bodies lie in the x-y plane; their
volumes are areas [mm^2] (per unit thickness: the thickness is a parameter of the physics, not of the body).
Constructors: :func:`tlsph.body.geometry.bar_body` (the bar's lattice), :func:`tlsph.body.mesh.read_mesh` (a mesh
file), :mod:`tlsph.body.shapes` (gmsh shapes).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

CELL_DIMENSION = {"line": 1, "triangle": 2, "quad": 2, "tetra": 3, "hexahedron": 3}
"""The cell types a body may have (meshio's names) and their dimension."""


@dataclass(frozen=True)
class Plane:
    """A symmetry plane: X[axis] = offset [mm]."""

    axis: int
    offset: float = 0.0

    def __post_init__(self):
        if self.axis not in (0, 1, 2):
            raise ValueError(f"symmetry plane axis {self.axis!r}: must be 0, 1 or 2 (x, y, z)")

    @property
    def name(self) -> str:
        return f"{'xyz'[self.axis]} = {self.offset:g}"


@dataclass(frozen=True)
class Body:
    """Reference geometry and named regions (see the module docstring). Units: mm."""

    points: np.ndarray  # (n, 3)
    dim: int
    cell_type: str | None = None  # meshio's name; None for a particle set
    cells: np.ndarray | None = None  # (m, nodes per cell) int64
    volumes: np.ndarray | None = None  # (n,) particle volumes of a particle set [mm^dim]
    node_sets: Mapping[str, np.ndarray] = field(default_factory=dict)
    cell_sets: Mapping[str, np.ndarray] = field(default_factory=dict)
    facet_sets: Mapping[str, np.ndarray] = field(default_factory=dict)
    symmetry: tuple[Plane, ...] = ()

    def __post_init__(self):
        pts = np.asarray(self.points, float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"body points have shape {pts.shape}; they must be (n, 3)")
        if self.dim not in (1, 2, 3):
            raise ValueError(f"body dimension {self.dim!r}: must be 1, 2 or 3")
        if (self.cells is None) == (self.volumes is None):
            raise ValueError("a body has cells (a mesh) or volumes (a particle set), exactly one of them")
        if self.cells is not None:
            if CELL_DIMENSION.get(self.cell_type) != self.dim:
                raise ValueError(f"cell type {self.cell_type!r} is not a cell of a {self.dim}D body")
            c = np.asarray(self.cells)
            if c.ndim != 2 or (c.size and (c.min() < 0 or c.max() >= len(pts))):
                raise ValueError("body cells must be (m, k) indices of its points")
        elif np.shape(self.volumes) != (len(pts),):
            raise ValueError(f"particle volumes have shape {np.shape(self.volumes)}; they must be ({len(pts)},)")

    @property
    def n(self) -> int:
        return len(self.points)

    @property
    def is_mesh(self) -> bool:
        return self.cells is not None

    @property
    def regions(self) -> list[str]:
        """Every name a boundary condition or probe may use, sorted."""
        return sorted(set(self.node_sets) | set(self.cell_sets) | set(self.facet_sets))

    def cell_volumes(self) -> np.ndarray:
        """Length, area or volume of each cell [mm^dim] (quads and hexahedra as the sum of their simplices)."""
        return _cell_measure(self)

    def centroids(self) -> np.ndarray:
        """The centroid of each cell (n_cells, 3) [mm]: the mean of its nodes (of its simplices, weighted by their
        measure, for quads and hexahedra, which need not be parallelograms)."""
        return _cell_centroids(self)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The bounding box (lo, hi), each (3,) [mm]."""
        return self.points.min(axis=0), self.points.max(axis=0)

    def measure(self) -> float:
        """Total length, area or volume [mm^dim]."""
        return float(self.volumes.sum()) if self.cells is None else float(self.cell_volumes().sum())

    def contains(self, P: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Whether each point of P (k, 3) lies in a cell of the mesh (closed cells: on an edge counts as inside,
        up to ``tol`` times the body's size). A particle set contains nothing (it has no cells)."""
        return _contains(self, np.asarray(P, float), tol)

    def with_symmetry(self, planes) -> "Body":
        return Body(self.points, self.dim, self.cell_type, self.cells, self.volumes, self.node_sets,
                    self.cell_sets, self.facet_sets, tuple(planes))


# -- simplices of a cell, their measures and barycentric tests ---------------------------------------------------

# each cell type as simplices of its local nodes (quads: two triangles; hexahedra, meshio's node order: six tets)
CELL_SIMPLICES = {
    "line": [(0, 1)],
    "triangle": [(0, 1, 2)],
    "quad": [(0, 1, 2), (0, 2, 3)],
    "tetra": [(0, 1, 2, 3)],
    "hexahedron": [(0, 1, 3, 4), (1, 2, 3, 6), (1, 4, 5, 6), (3, 4, 6, 7), (1, 3, 4, 6)],
}


def _simplices(body: Body) -> tuple[np.ndarray, np.ndarray]:
    """(simplex node indices (s, dim + 1), the cell each simplex belongs to (s,))."""
    local = np.array(CELL_SIMPLICES[body.cell_type])
    c = np.asarray(body.cells, np.int64)
    simp = c[:, local].reshape(-1, local.shape[1])
    owner = np.repeat(np.arange(len(c)), len(local))
    return simp, owner


def _simplex_measure(P: np.ndarray, simp: np.ndarray, dim: int) -> np.ndarray:
    """Unsigned length, area or volume of each simplex."""
    E = P[simp[:, 1:], :dim] - P[simp[:, :1], :dim]  # (s, dim, dim): edge vectors as rows
    fact = {1: 1.0, 2: 2.0, 3: 6.0}[dim]
    return np.abs(np.linalg.det(E)) / fact


def _cell_measure(body: Body) -> np.ndarray:
    simp, owner = _simplices(body)
    return np.bincount(owner, _simplex_measure(body.points, simp, body.dim), minlength=len(body.cells))


def _cell_centroids(body: Body) -> np.ndarray:
    simp, owner = _simplices(body)
    m = _simplex_measure(body.points, simp, body.dim)
    c = body.points[simp].mean(axis=1)
    tot = np.bincount(owner, m, minlength=len(body.cells))
    out = np.column_stack([np.bincount(owner, m * c[:, a], minlength=len(body.cells)) for a in range(3)])
    return out / tot[:, None]


def _contains(body: Body, P: np.ndarray, tol: float) -> np.ndarray:
    # imported here: matplotlib and scipy.spatial add half a second to the start of every command that imports
    # the config (which imports this module for its Plane)
    from matplotlib.tri import Triangulation
    from scipy.spatial import cKDTree

    if body.cells is None or len(P) == 0:
        return np.zeros(len(P), bool)
    d = body.dim
    simp, _ = _simplices(body)
    lo, hi = body.bounds()
    eps = tol * float(np.max(hi - lo) or 1.0)
    if d == 1:
        a, b = body.points[simp[:, 0], 0], body.points[simp[:, 1], 0]
        s0, s1 = np.minimum(a, b), np.maximum(a, b)
        x = P[:, 0]
        return np.any((x[:, None] >= s0[None] - eps) & (x[:, None] <= s1[None] + eps), axis=1)
    if d == 2:
        # matplotlib's trapezoid map: exact point location in a triangulation, O(log n) per point; points on an
        # edge are found by nudging them a little towards each side in turn
        tri = Triangulation(body.points[:, 0], body.points[:, 1], simp)
        finder = tri.get_trifinder()
        inside = finder(P[:, 0], P[:, 1]) >= 0
        for dx, dy in ((eps, 0), (-eps, 0), (0, eps), (0, -eps)):
            rest = ~inside
            if not rest.any():
                break
            inside[rest] = finder(P[rest, 0] + dx, P[rest, 1] + dy) >= 0
        return inside
    V = body.points[simp]  # (s, 4, 3)
    T = np.transpose(V[:, 1:] - V[:, :1], (0, 2, 1))  # (s, 3, 3): columns the edge vectors
    Tinv = np.linalg.inv(T)
    centre = V.mean(axis=1)
    reach = float(np.max(np.linalg.norm(V - centre[:, None], axis=2)))
    tree = cKDTree(centre)
    inside = np.zeros(len(P), bool)
    # the tetrahedra whose centre lies within the largest centre-vertex distance of the point
    for i, ks in enumerate(tree.query_ball_point(P, r=reach + eps)):
        if ks:
            ks = np.asarray(ks)
            lam = np.einsum("kab,kb->ka", Tinv[ks], P[i] - V[ks, 0])
            rel = eps / reach
            inside[i] = bool(np.any((lam.min(axis=1) >= -rel) & (lam.sum(axis=1) <= 1.0 + rel)))
    return inside
