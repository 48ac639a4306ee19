"""Particle lattices and FE meshes of the bar.

The free bar is [-L, L] along x. SPH: ``n_x`` particles at the cell centres x_i = -L + (i + 1/2) dp, dp = 2L/n_x
(an odd ``n_x`` puts a particle at x = 0); in 2D/3D, ``n_t`` particles across a square section of side n_t dp,
centred on the axis. Driven layers of ``n_layers`` particles (at least 2h thick) continue the lattice outside
[-L, L], so the loaded ends sit at x = -L and x = +L as in the exact solution. FE: ``n_x`` two-node elements of
length dx = 2L/n_x, nodes at -L + i dx.

Symmetry planes on the long faces y = +-a and z = +-a (a = n_t dp / 2) are represented by images of the
particles under the reflections across them: an image of index m != 0 along an axis maps y to y + m W (m even,
translation by whole section widths W = 2a) or to -y + m W (m odd, a reflection). Only images closer than 2h to
the section are kept. They are generated once, like the neighbour list.

Planes on any axis at any offset (:class:`tlsph.body.body.Plane`, :func:`plane_images`) generalise this: an image
is X' = S X + t, S = diag(s_x, s_y, s_z) with s_a = -1 on the axes it is reflected in, and per axis a
t_a = 2c (one plane X[a] = c: X'[a] = 2c - X[a]), t_a = m W for even m and c1 + c2 + m W for odd m (two planes
c1 < c2, W = c2 - c1: the bar's case with c1 = -a, c2 = a), or 0 (no plane, or the point's own coordinate). The
neighbour list stores only S per entry (its sign code, :mod:`tlsph.sph.neighbours`): t enters the reference
separation X_j' - X_i alone, and an image's displacement, velocity and stress are S u, S v and S P S.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from tlsph.body.body import Body, Plane

FREE, DRIVEN_LEFT, DRIVEN_RIGHT = 0, 1, 2


@dataclass(frozen=True)
class Lattice:
    """Reference positions X (n, 3) of the real particles and their role (FREE, DRIVEN_LEFT, DRIVEN_RIGHT)."""

    X: np.ndarray
    kind: np.ndarray
    dp: float
    dim: int
    n_x: int
    n_t: int
    n_layers: int
    half_width: float  # a = n_t dp / 2 (0 in 1D)

    @property
    def n(self) -> int:
        return len(self.X)

    @property
    def n_free(self) -> int:
        return int(np.sum(self.kind == FREE))

    @property
    def n_driven(self) -> int:
        return int(np.sum(self.kind != FREE))

    @property
    def volume(self) -> float:
        """Reference volume of a particle: dp^dim (per unit area in 1D, per unit depth in 2D) [mm^dim]."""
        return self.dp**self.dim


def bar_lattice(length: float, n_x: int, dim: int = 1, n_t: int = 1, n_layers: int = 0) -> Lattice:
    """Cubic lattice of the bar with ``n_layers`` driven layers outside each end."""
    L = length / 2
    dp = length / n_x
    i = np.arange(-n_layers, n_x + n_layers)
    x = -L + (i + 0.5) * dp
    kind_x = np.where(i < 0, DRIVEN_LEFT, np.where(i >= n_x, DRIVEN_RIGHT, FREE))
    if dim == 1:
        X = np.zeros((len(x), 3))
        X[:, 0] = x
        return Lattice(X, kind_x.astype(np.int8), dp, 1, n_x, 1, n_layers, 0.0)
    a = n_t * dp / 2
    t = -a + (np.arange(n_t) + 0.5) * dp
    if dim == 2:
        xx, yy = np.meshgrid(x, t, indexing="ij")
        zz = np.zeros_like(xx)
        kk = np.repeat(kind_x[:, None], n_t, axis=1)
    else:
        xx, yy, zz = np.meshgrid(x, t, t, indexing="ij")
        kk = np.repeat(np.repeat(kind_x[:, None, None], n_t, axis=1), n_t, axis=2)
    X = np.column_stack([xx.ravel(), yy.ravel(), zz.ravel()])
    return Lattice(X, kk.ravel().astype(np.int8), dp, dim, n_x, n_t, n_layers, a)


def axis_indices(lat: Lattice) -> np.ndarray:
    """Indices of the free particles on the bar axis, x ascending (n_t odd: the centre row).

    For even ``n_t`` no row lies on the axis; the row nearest to it (the lattice is symmetric) is used.
    """
    free = np.flatnonzero(lat.kind == FREE)
    if lat.dim == 1:
        idx = free
    else:
        lateral = np.abs(lat.X[free, 1]) + np.abs(lat.X[free, 2])
        idx = free[np.isclose(lateral, lateral.min(), rtol=0, atol=1e-9 * lat.dp)]
        # several rows are equally near the axis when n_t is even: take the one with the largest y and z
        if len(idx) > lat.n_x:
            key = lat.X[idx, 1] + 1e-3 * lat.X[idx, 2]
            idx = idx[np.isclose(key, key.max(), rtol=0, atol=1e-12 * lat.dp)]
    return idx[np.argsort(lat.X[idx, 0], kind="stable")]


def bar_planes(lat: Lattice, planes: str = "all") -> tuple[Plane, ...]:
    """The bar's symmetry planes: "all" the long faces y = +-a and z = +-a, "lower" y = -a and z = -a only (a quarter
    model of a bar twice as wide), "none" (and every 1D bar) none."""
    if planes not in ("all", "lower", "none"):
        raise ValueError(f"symmetry planes {planes!r}: must be 'all', 'lower' or 'none'")
    if lat.dim == 1 or planes == "none":
        return ()
    a = lat.half_width
    return tuple(p for axis in range(1, lat.dim)
                 for p in ((Plane(axis, -a), Plane(axis, a)) if planes == "all" else (Plane(axis, -a),)))


def symmetry_images(lat: Lattice, radius: float, planes: str = "all"):
    """Images of the particles across the bar's symmetry planes (:func:`bar_planes`) that lie within ``radius`` of
    the section: :func:`plane_images` of them ("all": the whole group the two parallel mirrors of each axis
    generate). Returns (Xg (m, 3), source (m,), sign (m, 3)): positions, index of the particle each image copies,
    and the diagonal of the reflection S (vectors map as v' = S v, tensors as P' = S P S)."""
    return plane_images(lat.X, bar_planes(lat, planes), radius, lat.dim)


def plane_images(X: np.ndarray, planes: tuple, radius: float, dim: int):
    """Images of the points ``X`` (n, 3) under the reflections across ``planes`` and their compositions, those within
    ``radius`` of the body.

    ``planes``: :class:`tlsph.body.body.Plane` objects (anything with ``axis`` and ``offset``), at most two per axis,
    each axis below ``dim``. Per axis a, with c the offset(s):

    - one plane X[a] = c: the reflection X'[a] = 2c - X[a] (sign -1); images are kept where X'[a] lies less than
      ``radius`` beyond the plane (the body must lie on one side of it);
    - two planes c1 < c2 (the body between two parallel mirrors, W = c2 - c1; the bar's "all"): the whole group
      they generate: X'[a] = X[a] + m W for even m != 0 (translations by 2W, sign
      +1) and X'[a] = -X[a] + (c1 + c2) + m W for odd m (sign -1; m = -1 and 1 are the two mirrors), kept where
      c1 - radius < X'[a] < c2 + radius.

    Planes on different axes combine: every product of one option per axis (the point itself, or one of its images
    along that axis) except the point itself, e.g. planes x = 0 and y = 0 give the images reflected in x, in y and
    in both. So an image is X' = S X + t with S = diag(sign) and t the offsets above (zero on axes without a
    plane); the current position of an image is x' = S x + t, so a pair's separation x_j' - x_i = X_j' - X_i +
    S u_j - u_i needs only the signs once the reference separation X_j' - X_i is stored.

    Returns (Xg (m, 3), source (m,), sign (m, 3)). Raises ValueError for a plane whose axis is
    not below ``dim``, more than two planes on an axis, two coincident planes, and points on both sides of a lone
    plane or outside two.
    """
    X = np.asarray(X, float)
    empty = np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros((0, 3))
    by_axis: dict[int, list[float]] = {}
    for p in planes:
        axis, c = int(p.axis), float(p.offset)
        if not 0 <= axis < dim:
            raise ValueError(f"symmetry plane {'xyz'[axis] if 0 <= axis < 3 else axis} = {c:g}: a {dim}D body has "
                             f"planes on {', '.join('xyz'[:dim])} only")
        by_axis.setdefault(axis, []).append(c)
    n = len(X)
    span = float(np.ptp(X[:, :dim])) if n else 0.0
    tol = 1e-9 * max(span, radius, 1e-300)
    per_axis = []  # (axis, [(sign, shift)], lo, hi): image coordinate sign * X[axis] + shift kept in (lo, hi)
    for axis in sorted(by_axis):
        cs = sorted(by_axis[axis])
        name = "xyz"[axis]
        if len(cs) > 2:
            raise ValueError(f"{len(cs)} symmetry planes on {name}: at most two (a body between two mirrors)")
        if len(cs) == 2 and abs(cs[1] - cs[0]) <= tol:
            raise ValueError(f"symmetry planes {name} = {cs[0]:g} and {name} = {cs[1]:g} coincide")
        x = X[:, axis]
        if len(cs) == 1:
            c = cs[0]
            above, below = bool(np.any(x > c + tol)), bool(np.any(x < c - tol))
            if above and below:
                raise ValueError(f"particles on both sides of the symmetry plane {name} = {c:g}")
            opts = [(-1.0, 2 * c)]
            lo, hi = (c - radius, np.inf) if not below else (-np.inf, c + radius)
        else:
            c1, c2 = cs
            if n and (x.min() < c1 - tol or x.max() > c2 + tol):
                raise ValueError(f"particles outside the symmetry planes {name} = {c1:g} and {name} = {c2:g}")
            W = c2 - c1
            mmax = int(np.ceil(radius / W)) + 1
            opts = [(1.0, m * W) if m % 2 == 0 else (-1.0, (c1 + c2) + m * W)
                    for m in range(-mmax, mmax + 1) if m != 0]
            lo, hi = c1 - radius, c2 + radius
        per_axis.append((axis, [None] + opts, lo, hi))  # None: the point itself along this axis
    if n == 0 or not per_axis:
        return empty
    Xs, srcs, signs = [], [], []
    idx = np.arange(n)
    for combo in itertools.product(*[opts for _axis, opts, _lo, _hi in per_axis]):
        if all(o is None for o in combo):
            continue
        Xi = X.copy()
        sg = np.ones(3)
        keep = np.ones(n, bool)
        for (axis, _opts, lo, hi), o in zip(per_axis, combo):
            if o is None:
                continue
            s, t = o
            Xi[:, axis] = s * X[:, axis] + t
            sg[axis] = s
            keep &= (Xi[:, axis] > lo) & (Xi[:, axis] < hi)
        if np.any(keep):
            Xs.append(Xi[keep])
            srcs.append(idx[keep])
            signs.append(np.tile(sg, (int(keep.sum()), 1)))
    if not Xs:
        return empty
    return np.concatenate(Xs), np.concatenate(srcs).astype(np.int64), np.concatenate(signs)


@dataclass(frozen=True)
class Mesh1D:
    """Two-node elements on [-L, L]: node positions (n_x + 1,) and element length dx."""

    nodes: np.ndarray
    dx: float

    @property
    def n_elements(self) -> int:
        return len(self.nodes) - 1

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.nodes[1:] + self.nodes[:-1])


def bar_mesh(length: float, n_x: int) -> Mesh1D:
    L = length / 2
    dx = length / n_x
    return Mesh1D(-L + dx * np.arange(n_x + 1), dx)


def bar_body(lat: Lattice, planes: str = "all") -> Body:
    """The bar's SPH lattice as a :class:`~tlsph.body.body.Body` (a particle set, volumes dp^dim), with the
    regions ``free``, ``left_driven`` and ``right_driven`` (the driven end layers) and, for ``planes`` "all" or
    "lower" in 2D/3D, the symmetry planes of the long faces (y = +-a, z = +-a; "lower": y = -a, z = -a). The
    bar's solver builds its images from ``planes`` itself (:func:`symmetry_images`); this is the bar described
    as a body, the form the other bodies have (docs/bodies.md)."""
    sets = {"free": np.flatnonzero(lat.kind == FREE), "left_driven": np.flatnonzero(lat.kind == DRIVEN_LEFT),
            "right_driven": np.flatnonzero(lat.kind == DRIVEN_RIGHT)}
    return Body(lat.X, lat.dim, volumes=np.full(lat.n, lat.volume), node_sets=sets, symmetry=bar_planes(lat, planes))


def bar_mesh_body(mesh: Mesh1D) -> Body:
    """The bar's 1D FE mesh as a :class:`~tlsph.body.body.Body` of line cells, with the node regions ``left_driven``
    (x = -L), ``right_driven`` (x = +L) and ``free`` (the others)."""
    n = len(mesh.nodes)
    X = np.zeros((n, 3))
    X[:, 0] = mesh.nodes
    cells = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    sets = {"left_driven": np.array([0]), "right_driven": np.array([n - 1]), "free": np.arange(1, n - 1)}
    return Body(X, 1, "line", cells, node_sets=sets)
