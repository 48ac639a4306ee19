"""SPH particles of a body: a lattice clipped to it or one particle per cell, layers of particles added outside it
along an edge, and the particles a named region selects.

- **Lattice** (:func:`lattice_particles`): the cell centres of a square (cubic) lattice of spacing dp, aligned so
  that every symmetry plane runs half a spacing from the nearest particles (its images then continue the
  lattice), kept where they lie inside a cell of the mesh (:meth:`Body.contains`); each has the volume dp^dim.
- **Cells** (:func:`cell_particles`): one particle per cell at its centroid with the cell's area or volume:
  unequal volumes and spacings, an irregular set that the corrected gradients of
  :mod:`tlsph.sph.neighbours` handle with a table of one row per neighbour entry.
- **A layer** along an edge region (a facet set; :func:`layer_particles`): the lattice continued outside the
  body, the points within ``depth`` + dp/2 of the edge whose nearest point on it lies within one of its segments
  (not beyond its ends), outside the body and on the body's side of every symmetry plane. With ``depth`` = 2h the
  layer is at least 2h thick, as the bar's driven layers are (``ceil(2h/dp)`` rows on a straight edge), so the
  kernel of a particle near the edge sees no free surface (docs/physics notes, pitfall 3). ``inside = True``
  selects the body's own particles by the same rule, mirrored.

Units: mm. 2D edges are segments; layers along 3D faces are not built yet (a clear error).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tlsph.body.body import Body

BODY = 0  # Particles.kind of a particle of the body; a layer's particles have 1 + the index of its condition


@dataclass(frozen=True)
class Particles:
    """Reference positions X (n, 3), volumes V (n,) [mm^dim], the spacing dp [mm] (the lattice's; for cell
    particles the square (cube) root of the mean volume), the dimension and each particle's kind (:data:`BODY`,
    or 1 + the condition whose layer it belongs to). What :func:`tlsph.sph.neighbours.build` takes."""

    X: np.ndarray
    V: np.ndarray
    dp: float
    dim: int
    kind: np.ndarray
    lattice: bool  # a lattice of spacing dp (the neighbour table then has a row per offset)
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))  # a lattice point (the lattice's alignment)

    @property
    def n(self) -> int:
        return len(self.X)

    @property
    def volume(self) -> float:
        return float(self.dp ** self.dim)

    def with_layer(self, X: np.ndarray, kind: int) -> "Particles":
        """These particles and a layer's, of volume dp^dim each, marked ``kind``."""
        return Particles(np.concatenate([self.X, X]), np.concatenate([self.V, np.full(len(X), self.volume)]),
                         self.dp, self.dim, np.concatenate([self.kind, np.full(len(X), kind, np.int8)]),
                         self.lattice, self.origin)


def _origin(body: Body, dp: float) -> np.ndarray:
    """A lattice point: half a spacing inside the lower corner of the bounding box, shifted on each axis with a
    symmetry plane so that the plane lies half a spacing from the lattice (X_plane - origin = (k + 1/2) dp)."""
    lo, _ = body.bounds()
    o = lo + 0.5 * dp
    for pl in body.symmetry:
        o[pl.axis] = pl.offset + 0.5 * dp
    o[body.dim:] = 0.0
    return o


def _grid(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, dp: float, dim: int) -> np.ndarray:
    """The lattice points (origin + k dp) in the box [lo, hi] (unused dimensions at 0)."""
    axes = []
    for a in range(3):
        if a >= dim:
            axes.append(np.zeros(1))
            continue
        k0 = int(np.ceil((lo[a] - origin[a]) / dp - 1e-9))
        k1 = int(np.floor((hi[a] - origin[a]) / dp + 1e-9))
        axes.append(origin[a] + dp * np.arange(k0, k1 + 1))
    g = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([c.ravel() for c in g])


def _body_side(body: Body, P: np.ndarray) -> np.ndarray:
    """Whether each point lies on the body's side of every symmetry plane (the side of the body's centroid)."""
    ok = np.ones(len(P), bool)
    c = body.points.mean(axis=0)
    for pl in body.symmetry:
        side = np.sign(c[pl.axis] - pl.offset) or 1.0
        ok &= side * (P[:, pl.axis] - pl.offset) > 0
    return ok


def lattice_particles(body: Body, dp: float) -> Particles:
    """The lattice of spacing ``dp`` clipped to the body (see the module docstring)."""
    if not body.is_mesh:
        raise ValueError("a lattice is clipped to a mesh's cells; this body is a particle set")
    lo, hi = body.bounds()
    origin = _origin(body, dp)
    P = _grid(lo, hi, origin, dp, body.dim)
    P = P[body.contains(P) & _body_side(body, P)]
    return Particles(P, np.full(len(P), dp ** body.dim), float(dp), body.dim, np.zeros(len(P), np.int8), True,
                     origin)


def cell_particles(body: Body) -> Particles:
    """One particle per cell: its centroid, with the cell's area or volume."""
    if not body.is_mesh:
        return Particles(np.asarray(body.points, float), np.asarray(body.volumes, float),
                         float(np.mean(body.volumes)) ** (1.0 / body.dim), body.dim,
                         np.zeros(body.n, np.int8), False)
    V = body.cell_volumes()
    return Particles(body.centroids(), V, float(np.mean(V)) ** (1.0 / body.dim), body.dim,
                     np.zeros(len(V), np.int8), False)


def _segments(body: Body, region: str) -> np.ndarray:
    """The segments (f, 2, 2) of a 2D edge region."""
    f = np.asarray(body.facet_sets[region])
    if body.dim != 2 or f.ndim != 2 or f.shape[1] != 2:
        raise ValueError(f"region {region!r}: layers are built along the edges of a 2D body (3D faces: not yet)")
    return body.points[f][:, :, :2]


def distance_to_edge(body: Body, region: str, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance of each point to the edge region [mm], whether its nearest point on the edge lies within the
    edge: inside a segment, or at a vertex two of the region's segments share, not beyond one of its ends)."""
    S = _segments(body, region)
    f = np.asarray(body.facet_sets[region])
    a, b = S[:, 0], S[:, 1]  # (f, 2)
    d = b - a
    L2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
    Q = P[:, None, :2] - a[None]  # (k, f, 2)
    t = np.einsum("kfa,fa->kf", Q, d) / L2
    dist = np.linalg.norm(Q - np.clip(t, 0.0, 1.0)[..., None] * d[None], axis=2)
    rows = np.arange(len(P))
    j = np.argmin(dist, axis=1)
    tj = t[rows, j]
    tol = 1e-9
    nodes, counts = np.unique(f, return_counts=True)
    shared = set(nodes[counts > 1].tolist())
    end = np.where(tj < 0, f[j, 0], f[j, 1])
    at_shared = np.array([int(e) in shared for e in end], bool)
    within = ((tj >= -tol) & (tj <= 1 + tol)) | at_shared
    return dist[rows, j], within


def layer_particles(body: Body, parts: Particles, region: str, depth: float, taken: np.ndarray | None = None
                    ) -> np.ndarray:
    """The reference positions (k, 3) of the layer along edge ``region``: lattice points outside the body within
    ``depth`` + dp/2 of the edge (see the module docstring), not in ``taken`` (positions of particles already
    placed, (m, 3))."""
    dp = parts.dp
    lo, hi = body.bounds()
    reach = depth + dp
    P = _grid(lo - reach, hi + reach, parts.origin, dp, body.dim)
    P = P[_body_side(body, P)]
    dist, within = distance_to_edge(body, region, P)
    keep = within & (dist < depth + 0.5 * dp - 1e-9 * dp)
    P = P[keep]
    P = P[~body.contains(P)]
    if taken is not None and len(taken) and len(P):
        key = lambda A: np.round((A - parts.origin) / dp).astype(np.int64)  # noqa: E731 (lattice indices)
        have = {tuple(r) for r in key(taken)}
        P = P[np.array([tuple(r) not in have for r in key(P)], bool)]
    return P


def inside_layer(body: Body, parts: Particles, region: str, depth: float) -> np.ndarray:
    """Indices of the body's particles (kind :data:`BODY`) within ``depth`` + dp/2 of edge ``region`` whose
    nearest point on it lies within a segment."""
    idx = np.flatnonzero(parts.kind == BODY)
    dist, within = distance_to_edge(body, region, parts.X[idx])
    return idx[within & (dist < depth + 0.5 * parts.dp - 1e-9 * parts.dp)]


def nearest(X: np.ndarray, P: np.ndarray) -> np.ndarray:
    """For each point of P (k, 3) the index of the nearest point of X (n, 3), the lowest index among equally near
    ones; in blocks of points, so that the distances held stay about 4 million."""
    X = np.asarray(X, float)
    P = np.atleast_2d(np.asarray(P, float))
    out = np.empty(len(P), np.int64)
    block = max(1, 4_000_000 // max(len(X), 1))
    for lo in range(0, len(P), block):
        d = np.sum((X[None, :, :] - P[lo:lo + block, None, :]) ** 2, axis=2)
        out[lo:lo + block] = np.argmin(d, axis=1)
    return out


def region_particles(body: Body, parts: Particles, region: str) -> np.ndarray:
    """The body's particles a region selects: those inside its cells (a cell set), within dp/2 + a little of its
    edge (a facet set: the first row), or nearest each of its nodes (a node set of points)."""
    idx = np.flatnonzero(parts.kind == BODY)
    if region in body.cell_sets:
        sub = Body(body.points, body.dim, body.cell_type, np.asarray(body.cells)[body.cell_sets[region]])
        return idx[sub.contains(parts.X[idx])]
    if region in body.facet_sets and body.dim == 2:
        dist, within = distance_to_edge(body, region, parts.X[idx])
        return idx[within & (dist < parts.dp)]
    nodes = np.asarray(body.node_sets[region])
    return idx[np.unique(nearest(parts.X[idx], body.points[nodes]))]
