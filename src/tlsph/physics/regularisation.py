"""Nonlocal integral damage (Pijaudier-Cabot & Bazant 1987): the weights, their normalised sparse matrix, the
nonlocal equivalent strain, and the Y d(omega) check of the dissipated energy.

Only the variable that drives damage is nonlocal; the strain that sets the stress stays local. For points X_i
(FE: the element centres of the free bar, in reference coordinates) with volumes V_i,

    ebar_i = sum_j a_ij <eps_j>+,      a_ij = alpha(|X_i - X_j|) V_j / sum_k alpha(|X_i - X_k|) V_k,

<.>+ the tensile part (the driving strain of the tension-only default), so a constant field is kept and the weights
renormalise themselves where the support leaves the bar (at the loaded ends). The weight (eq. 3-2 of Vignjevic et
al. 2014 in 1D), with l the characteristic length:

* ``gauss``: alpha(r) = exp(-r^2 / (2 l^2)), l its standard deviation, kept for r <= c l (``truncation`` c,
  default 3, the cut-off inclusive);
* ``bell``: alpha(r) = (1 - r^2/R^2)^2 for r < R, R = sqrt(7) l, which has the same variance l^2 (Bazant & Jirasek
  2002).

The matrix is built once (CSR, O(n l / dx) entries) and applied each step by a compiled gather loop. When the
whole support of a point lies inside its own element (c l < dx, or R < dx) the matrix is the identity, a_ii = 1
exactly, and a nonlocal run is bit for bit the local one.

Any body (2D and 3D, for the FE solver of a body; :func:`body_weights`): the same alpha over the integration points
within the support, found by a k-d tree, with a stated boundary treatment (``normalised``, the form above, or
Borino et al.'s ``symmetric``) and an optional visibility criterion across notches and corners; applied by
:func:`nonlocal_average` (no clipping: the caller passes the equivalent strain). :func:`body_entry_count`,
:func:`spacing_warning` and :func:`check_nonlocal_length` are the checks before building.

Units: lengths in mm, strains dimensionless, energy densities in mJ/mm^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.errors import InputError

WEIGHTS = ("gauss", "bell")
BELL_RADIUS = math.sqrt(7.0)  # R / l of the bell weight with variance l^2


@dataclass(frozen=True)
class NonlocalParams:
    """The nonlocal model of a material: characteristic length ``length`` [mm], ``weight`` (gauss or bell) and, for
    gauss, the cut-off ``truncation`` in units of l."""

    length: float
    weight: str = "gauss"
    truncation: float = 3.0
    visibility: bool = False  # material.nonlocal_visibility: pairs across the body's boundary dropped (2D bodies)

    def __post_init__(self):
        if not (self.length > 0 and math.isfinite(self.length)):
            raise InputError("material.nonlocal_length", self.length, "must be a finite number > 0 [mm]")
        if self.weight not in WEIGHTS:
            raise InputError("material.nonlocal_weight", self.weight, f"must be one of {', '.join(WEIGHTS)}")
        if not self.truncation > 0:
            raise InputError("material.nonlocal_truncation", self.truncation, "must be > 0")

    @property
    def radius(self) -> float:
        """Support radius [mm]: c l (gauss, inclusive) or R = sqrt(7) l (bell, exclusive)."""
        return self.truncation * self.length if self.weight == "gauss" else BELL_RADIUS * self.length

    def alpha(self, r) -> np.ndarray:
        """The unnormalised weight alpha(r), zero outside the support."""
        r = np.abs(np.asarray(r, dtype=float))
        if self.weight == "gauss":
            return np.where(r <= self.truncation * self.length, np.exp(-r * r / (2.0 * self.length**2)), 0.0)
        R = BELL_RADIUS * self.length
        return np.where(r < R, (1.0 - (r / R) ** 2) ** 2, 0.0)


class Weights(NamedTuple):
    """The normalised weights a_ij as CSR arrays (rows: points; a row sums to 1)."""

    indptr: np.ndarray  # (n + 1,) int64
    indices: np.ndarray  # (nnz,) int64
    data: np.ndarray  # (nnz,) float


def entry_count(n: int, reach: float) -> int:
    """The entries :func:`weights` makes for ``n`` points spaced evenly (the FE element centres), counted before
    it runs (the memory check): ``reach`` the support radius in spacings (radius / dx). Each point pairs with
    itself and with the k = floor(reach) points on each side that the bar has, so n (2k + 1) - k (k + 1) in all
    (the ends have fewer: counted exactly), n^2 when the support spans the bar (k >= n - 1). Counted inclusively
    (a point at exactly k dx counts; the bell weight's edge is exclusive, so it may hold 2 (n - k) fewer)."""
    n = int(n)
    k = min(n - 1, int(math.floor(max(0.0, float(reach)) * (1 + 1e-9))))
    return n * (2 * k + 1) - k * (k + 1)


def weights(X: np.ndarray, V: np.ndarray, p: NonlocalParams) -> Weights:
    """a_ij for points at ``X`` (n,) (sorted, reference coordinates) with volumes ``V`` (n,), over those points only
    (the free bar), each row normalised to 1."""
    X = np.asarray(X, dtype=float)
    V = np.asarray(V, dtype=float)
    n = len(X)
    lo = np.searchsorted(X, X - p.radius, side="left")
    hi = np.searchsorted(X, X + p.radius, side="right")
    counts = hi - lo
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(counts, out=indptr[1:])
    rows = np.repeat(np.arange(n), counts)
    cols = np.arange(indptr[-1]) - np.repeat(indptr[:-1], counts) + np.repeat(lo, counts)
    a = p.alpha(X[cols] - X[rows]) * V[cols]
    keep = a > 0
    if not keep.all():  # the searchsorted window may hold points exactly at an exclusive edge
        rows, cols, a = rows[keep], cols[keep], a[keep]
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    sums = np.add.reduceat(a, indptr[:-1]) if len(a) else np.zeros(n)
    data = a / np.repeat(sums, np.diff(indptr))
    return Weights(indptr, cols.astype(np.int64), data)


@nb.njit(cache=True, parallel=True)
def nonlocal_strain(w, eps, out):
    """ebar_i = sum_j a_ij max(eps_j, 0) (gather form; ``w`` the :class:`Weights` tuple)."""
    indptr = w.indptr  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    indices = w.indices
    data = w.data
    for i in nb.prange(out.shape[0]):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * max(eps[indices[k]], 0.0)
        out[i] = s


@nb.njit(cache=True, parallel=True)
def release_rate_work(eps, omega, Y_prev, omega_prev, dY, M, compression):
    """The damage dissipation density as the trapezoidal integral of Y d(omega), per point, in place.

    Y = 1/2 M eps^2 is the energy release rate of the secant law (sigma = (1 - omega) M eps) where damage acts
    (eps > 0, or always with compression damage), 0 elsewhere; dY += 1/2 (Y_prev + Y) (omega - omega_prev). The
    sum must agree with the ledger's stress work minus stored energy (a check, not the booking)."""
    for i in nb.prange(eps.shape[0]):
        e = eps[i]
        y = 0.5 * M * e * e if (compression or e > 0.0) else 0.0
        dY[i] += 0.5 * (Y_prev[i] + y) * (omega[i] - omega_prev[i])
        Y_prev[i] = y
        omega_prev[i] = omega[i]


# -- any body: points in 2D and 3D -------------------------------------------------------------------------------
#
# The FE solver of a 2D/3D body averages over its integration points X (n, 3), volumes (areas) V (n,): the same
# alpha, found by a k-d tree instead of searchsorted, with a choice of how a row treats the part of its support
# that lies outside the body (see body_weights).

TREATMENTS = ("normalised", "symmetric")
CHUNK_ENTRIES = 2_000_000
"""Candidate pairs per chunk of rows in :func:`body_weights` (about 110 MB of temporaries, measured): the peak
memory is the final CSR arrays (16 bytes an entry), one copy of an array while they are joined (8 bytes an entry)
and one chunk, whatever n: 289 MB for a result of 178 MB at 1e5 points and 111 entries each."""

_UNIT_BALL = {1: 2.0, 2: math.pi, 3: 4.0 / 3.0 * math.pi}  # the measure of the unit ball in 1, 2, 3 dimensions


def full_space_integral(p: NonlocalParams, dim: int) -> float:
    """V_inf = the integral of alpha over the whole line, plane or space [mm^dim] (the normaliser of a point whose
    support lies inside the body). With l the length, c the truncation and R = sqrt(7) l:

    * gauss: 1D sqrt(2 pi) l erf(c/sqrt2); 2D 2 pi l^2 (1 - exp(-c^2/2));
      3D (2 pi)^(3/2) l^3 (erf(c/sqrt2) - sqrt(2/pi) c exp(-c^2/2));
    * bell: 1D 16 R / 15; 2D pi R^2 / 3; 3D 32 pi R^3 / 105."""
    ell, c = p.length, p.truncation
    if dim not in (1, 2, 3):
        raise ValueError(f"dimension {dim!r}: must be 1, 2 or 3")
    if p.weight == "gauss":
        e, g = math.erf(c / math.sqrt(2.0)), math.exp(-c * c / 2.0)
        return {1: math.sqrt(2 * math.pi) * ell * e, 2: 2 * math.pi * ell**2 * (1 - g),
                3: (2 * math.pi) ** 1.5 * ell**3 * (e - math.sqrt(2 / math.pi) * c * g)}[dim]
    R = BELL_RADIUS * ell
    return {1: 16 * R / 15, 2: math.pi * R**2 / 3, 3: 32 * math.pi * R**3 / 105}[dim]


def _points(X) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2 or not 1 <= X.shape[1] <= 3:
        raise ValueError(f"points have shape {X.shape}; they must be (n,) or (n, d), d = 1, 2 or 3")
    return X


def point_dimension(X) -> int:
    """The dimension a point set spans: the number of axes along which it varies (a 2D body's points given as
    (n, 3) with z = 0 span 2), at least 1."""
    X = _points(X)
    if len(X) == 0:
        return 1
    return max(1, int(np.count_nonzero(np.ptp(X, axis=0) > 0)))


def body_entry_count(V, radius: float, dim: int) -> int:
    """An estimate of the entries :func:`body_weights` makes, before it runs (the memory check): a point of volume
    V_i pairs with about omega_d r^d / V_i points (omega_d the measure of the unit ball: 2, pi, 4/3 pi; r the support
    radius), at least itself and at most n, summed over the points.

    On a uniform grid of spacing dx, V_i = dx^d, that is pi (r/dx)^2 per point in 2D and 4/3 pi (r/dx)^3 in 3D. An
    interior point's true count N is the number of lattice points in the ball, which the unit cells around them
    bound: pi (r/dx - 1/sqrt2)^2 <= N <= pi (r/dx + 1/sqrt2)^2 in 2D (half-diagonal sqrt3/2 in 3D), within 1 %
    for r = 6 dx (113 for 113.1). Points near the boundary see less of their ball, so the total over a body is an
    over-estimate by about the boundary layer's share (on a graded mesh the density of a point's neighbours
    differs from its own 1/V_i: an estimate, not a bound)."""
    V = np.asarray(V, dtype=float)
    per = _UNIT_BALL[dim] * float(radius) ** dim / V
    return int(math.ceil(np.sum(np.clip(per, 1.0, float(len(V))))))


def typical_spacing(V, dim: int) -> float:
    """The typical point spacing of a set of volumes V [mm^dim]: median(V)^(1/dim), the side of the square (cube)
    of a point's volume (a tri3 of edge h has area sqrt3/4 h^2: its spacing is 0.66 h)."""
    return float(np.median(np.asarray(V, dtype=float))) ** (1.0 / dim)


def spacing_warning(p: NonlocalParams, V, dim: int) -> str | None:
    """A warning (the caller logs it) when the nonlocal length or the support radius lies below the typical point
    spacing h = :func:`typical_spacing`; None otherwise.

    A support radius below h: most rows hold only their own point and the average is local (the limit in which a
    1D run is the local one bit for bit). A length below h (support still above): the weight is resolved by a few
    points only, and the band the length should set is a mesh band."""
    h = typical_spacing(V, dim)
    key = "material.nonlocal_length"
    own = np.asarray(V, dtype=float) ** (1.0 / dim)  # each point's own spacing
    # graded: the spacings' 90th percentile 1.5 times their 10th or more (a uniform mesh's cells vary less)
    graded = own.size and np.percentile(own, 90) > 1.5 * np.percentile(own, 10)
    if p.radius < h:
        return (f"the nonlocal support radius {p.radius:.6g} mm ({key} = {p.length:g} mm) is below the typical point "
                f"spacing {h:.6g} mm: the weights are (nearly) the identity and the damage is local"
                + _where(own, p.radius, graded))
    if p.length < h:
        return (f"{key} = {p.length:g} mm is below the typical point spacing {h:.6g} mm: the nonlocal weight is "
                f"resolved by a few points only, the damage band is set by the mesh rather than by l"
                + _where(own, p.length, graded))
    return None


def _where(own, length: float, graded: bool) -> str:
    """On a graded mesh, where the warning holds: the share of the points whose own spacing exceeds ``length``
    and the spacings' range (a refined band may resolve l where the coarse rest does not)."""
    if not graded:
        return ""
    share = float(np.mean(own > length))
    return (f" ({share:.0%} of the points are spaced wider than {length:g} mm; spacings {own.min():.3g} to "
            f"{own.max():.3g} mm on this graded mesh)")


def check_nonlocal_length(p: NonlocalParams, X, key: str = "material.nonlocal_length") -> None:
    """Refuse a nonlocal length at or above the body's size (the largest side of the bounding box of its points X,
    or of a :class:`~tlsph.body.body.Body`): every row would then average over the whole body. Raises
    :class:`~tlsph.errors.InputError` naming ``key`` and the length, as 1D refuses a length beyond the bar."""
    if hasattr(X, "bounds"):
        lo, hi = X.bounds()
        size = float(np.max(hi - lo))
    else:
        P = _points(X)
        size = float(np.max(np.ptp(P, axis=0))) if len(P) else 0.0
    if not p.length < size:
        raise InputError(key, p.length, f"must be shorter than the body (its largest extent {size:g} mm)")


# -- visibility: the boundary of a 2D mesh and segments that cross it

_EDGES = {"triangle": [(0, 1), (1, 2), (2, 0)], "quad": [(0, 1), (1, 2), (2, 3), (3, 0)]}


def boundary_edges(body) -> np.ndarray:
    """The boundary of a 2D mesh body as segments (m, 2) of node indices: the cell edges used by exactly one cell
    (sorted node pairs, in lexicographic order). Holes and notches included; a symmetry plane's edge too (its
    mirror image is not part of the body here)."""
    if not getattr(body, "is_mesh", False) or body.dim != 2 or body.cell_type not in _EDGES:
        raise ValueError("the visibility criterion needs a 2D mesh body (triangle or quad cells)")
    c = np.asarray(body.cells, np.int64)
    e = c[:, np.array(_EDGES[body.cell_type])].reshape(-1, 2)
    e = np.sort(e, axis=1)
    uniq, counts = np.unique(e, axis=0, return_counts=True)
    return uniq[counts == 1]


@nb.njit(cache=True, parallel=True)
def _hidden(X, rows, cols, e_ptr, e_idx, A, B, hidden):
    """hidden[k] = the segment X[rows[k]] - X[cols[k]] crosses one of the boundary edges A[e] - B[e] listed for its
    row (e_idx[e_ptr[i]:e_ptr[i + 1]]): a proper crossing, both orientation tests of opposite strict signs, so a
    segment that only touches the boundary (through a vertex, such as the re-entrant corner) stays visible. The
    pair's points are taken in index order so that (i, j) and (j, i) give the same answer to the bit."""
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        j = cols[k]
        hidden[k] = False
        if i == j or e_ptr[i] == e_ptr[i + 1]:
            continue
        a = min(i, j)
        b = max(i, j)
        px = X[a, 0]
        py = X[a, 1]
        qx = X[b, 0]
        qy = X[b, 1]
        for m in range(e_ptr[i], e_ptr[i + 1]):
            e = e_idx[m]
            ax = A[e, 0]
            ay = A[e, 1]
            bx = B[e, 0]
            by = B[e, 1]
            d1 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
            d2 = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax)
            if not ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)):
                continue
            d3 = (qx - px) * (ay - py) - (qy - py) * (ax - px)
            d4 = (qx - px) * (by - py) - (qy - py) * (bx - px)
            if (d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0):
                hidden[k] = True
                break


class _Visibility(NamedTuple):
    e_ptr: np.ndarray  # (n + 1,) the boundary edges near each point, CSR
    e_idx: np.ndarray
    A: np.ndarray  # (m, 2) edge ends
    B: np.ndarray


def _visibility(body, X: np.ndarray, radius: float) -> _Visibility:
    """The boundary edges each point's segments may cross: those whose midpoint lies within radius + half the
    longest edge of it (an edge that meets a segment of length <= radius from X_i has a point within radius of
    X_i). Points deeper inside than that get none and cost nothing."""
    from scipy.spatial import cKDTree

    edges = boundary_edges(body)
    P = np.asarray(body.points, float)[:, :2]
    A, B = P[edges[:, 0]].copy(), P[edges[:, 1]].copy()
    half = 0.5 * float(np.max(np.hypot(*(B - A).T))) if len(edges) else 0.0
    reach = (radius + half) * (1 + 1e-9) + 1e-12
    n = len(X)
    X2 = np.zeros((n, 2))
    X2[:, : min(2, X.shape[1])] = X[:, :2]
    near = cKDTree(X2).sparse_distance_matrix(cKDTree(0.5 * (A + B)), reach, output_type="ndarray")
    key = np.sort(near["i"].astype(np.int64) * max(1, len(edges)) + near["j"])
    rows = key // max(1, len(edges))
    e_ptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=e_ptr[1:])
    return _Visibility(e_ptr, key % max(1, len(edges)), A, B)


def _chunks(X: np.ndarray, V: np.ndarray, p: NonlocalParams, dim: int, visibility, chunk_entries: int):
    """The rows of alpha_ij V_j chunk by chunk, consecutive rows, columns sorted within each row. Pairs are found
    by a k-d tree of the whole set queried with a tree of each chunk's points (scipy's sparse_distance_matrix, the
    fastest of scipy's queries here: 0.9 s and 0.25 s of sorting for 1e5 points at 113 entries each, against 2.3 s
    for query_ball_point's lists of sorted indices), at a radius a hair above the support, then cut by alpha itself
    (its own inclusive or exclusive edge, on the distances computed here as 1D computes them).
    Yields (first row, counts, cols, a)."""
    from scipy.spatial import cKDTree

    n = len(X)
    tree = cKDTree(X)
    query = p.radius * (1 + 1e-9)
    per = np.clip(_UNIT_BALL[dim] * p.radius**dim / V, 1.0, float(n))
    # chunk boundaries from the estimated entries per row, so a chunk holds about chunk_entries pairs
    bounds = np.searchsorted(np.cumsum(per), np.arange(1, int(np.sum(per) // chunk_entries) + 1) * chunk_entries)
    bounds = np.unique(np.concatenate([[0], bounds, [n]]))
    vis = _visibility(visibility, X, p.radius) if visibility is not None else None
    for s, e in zip(bounds[:-1], bounds[1:]):
        found = cKDTree(X[s:e]).sparse_distance_matrix(tree, query, output_type="ndarray")
        key = np.sort(found["i"].astype(np.int64) * n + found["j"])  # rows, then columns, ascending
        del found
        rows, cols = key // n + s, key % n
        del key
        d = X[cols] - X[rows]
        r = np.sqrt(np.einsum("kd,kd->k", d, d)) if X.shape[1] > 1 else np.abs(d[:, 0])
        del d
        a = p.alpha(r) * V[cols]
        keep = a > 0  # the query's hair and the bell's exclusive edge
        if vis is not None:
            hidden = np.empty(len(rows), np.bool_)
            _hidden(X, rows, cols, vis.e_ptr, vis.e_idx, vis.A, vis.B, hidden)
            keep &= ~hidden
        if not keep.all():
            rows, cols, a = rows[keep], cols[keep], a[keep]
        yield s, np.bincount(rows - s, minlength=e - s), cols, a


def _prepare(X, V, p, dim, visibility):
    X = _points(X)
    V = np.asarray(V, dtype=float)
    if V.shape != (len(X),):
        raise ValueError(f"volumes have shape {V.shape}; they must be ({len(X)},)")
    if len(V) and not np.all(V > 0):
        raise ValueError(f"volume {V[np.argmin(V)]!r} at point {int(np.argmin(V))}: volumes must be > 0")
    dim = point_dimension(X) if dim is None else int(dim)
    if visibility is not None and (dim != 2 or X.shape[1] < 2):
        raise ValueError("the visibility criterion is built for 2D bodies only")
    return X, V, dim


def body_weights(X, V, p: NonlocalParams, *, treatment: str = "normalised", visibility=None, dim: int | None = None,
                 chunk_entries: int = CHUNK_ENTRIES) -> Weights:
    """The nonlocal weights a_ij of points X (n, d) (reference coordinates [mm], d = 1, 2 or 3; a 2D body's
    points may be (n, 3) with z = 0) with volumes V (n,) [mm^dim], over the points within the support radius
    (``p.radius``: c l inclusive for gauss, R = sqrt(7) l exclusive for bell), as CSR :class:`Weights`: rows in
    the order of X, columns ascending. alpha_ij = alpha(|X_i - X_j|), V_r,i = sum_k alpha_ik V_k (the part of the
    weight's integral that the body holds around X_i) and ``treatment``:

    * ``"normalised"`` (boundary-corrected; Pijaudier-Cabot & Bazant 1987, Jirasek 1998, the 1D solver's):
      a_ij = alpha_ij V_j / V_r,i. Each row sums to 1, so a constant field is kept; where the support leaves the
      body the remaining neighbours are scaled up.
    * ``"symmetric"`` (Borino, Failla & Parrinello 2003):
      a_ij = (1 - V_r,i / V_inf) delta_ij + alpha_ij V_j / V_inf, V_inf = :func:`full_space_integral` (p, dim).
      The weight alpha_ij = alpha_ji is used as it is (a_ij / V_j is symmetric off the diagonal), a constant field is
      kept (the rows sum to 1), and the missing part of the support goes to the point itself. Inside the body
      V_r,i differs from V_inf only by the quadrature of alpha on the points (2e-4 on a grid at l = 2 dx), so the
      diagonal's extra term is that small there, of either sign.

    At a re-entrant corner (the L panel's: a point there sees 3/4 of its disc, V_r = 3/4 V_inf) the normalised
    form averages the most: the neighbours' weights are raised by 4/3 and the point's own weight stays
    alpha(0) V_i / V_r; the symmetric form averages less, a_ii = 1/4 + V_i / V_inf, so a strain peak at the corner
    is smoothed less and its nonlocal value is the larger of the two (damage starts there earlier with it).

    ``visibility``: a 2D mesh :class:`~tlsph.body.body.Body` holding the points; a pair whose segment crosses its
    boundary (:func:`boundary_edges`: across a notch, around a re-entrant corner) is dropped before V_r is summed
    (the visibility criterion of the element-free Galerkin method, Belytschko, Lu & Gu 1994; OOFEM's nonlocal
    barriers; boundary treatments compared by Grassl, Xenos, Jirasek & Horak 2014). The points must lie inside
    the body (integration points), not on its boundary: a segment that only touches the boundary is seen. Cost:
    each pair of a point within radius + one edge of the boundary is tested against the boundary edges near that
    point (a compiled loop); the other points cost nothing: +0.5 s (11 %) on 4.4 s for the L panel's 99 544
    triangles at l = 4 mm.

    ``dim`` (V_inf and the chunk estimate) is inferred from the axes along which X varies unless given.
    Determinism: the result does not depend on ``chunk_entries`` (candidate pairs handled at a time, see
    :data:`CHUNK_ENTRIES`: the peak memory stays O(n x entries per point)) nor on the threads. Build time: 1.7 to
    2.2 s for 1e5 points at 113 entries each (l = 2 dx, gauss), about 150 ns an entry, on this 2-core VM.
    Along a line (X (n,) or (n, 1), or (n, 3) with y = z = 0) the normalised rows are :func:`weights`' to round-off
    (bit for bit where the two find the same support)."""
    if treatment not in TREATMENTS:
        raise ValueError(f"treatment {treatment!r}: must be one of {', '.join(TREATMENTS)}")
    X, V, dim = _prepare(X, V, p, dim, visibility)
    n = len(X)
    counts, cols, data = [], [], []
    v_inf = full_space_integral(p, dim)
    for s, c, j, a in _chunks(X, V, p, dim, visibility, max(1, int(chunk_entries))):
        starts = np.zeros(len(c), np.int64)
        np.cumsum(c[:-1], out=starts[1:])
        # every row holds its own point (r = 0, alpha = 1), so no row is empty for reduceat
        sums = np.add.reduceat(a, starts)
        if treatment == "normalised":
            a = a / np.repeat(sums, c)
        else:
            a = a / v_inf
            diag = np.flatnonzero(j == np.repeat(np.arange(s, s + len(c)), c))  # one per row: its own point
            a[diag] += 1.0 - sums / v_inf
        counts.append(c)
        cols.append(j)
        data.append(a)
    indptr = np.zeros(n + 1, np.int64)
    if n:
        np.cumsum(np.concatenate(counts), out=indptr[1:])
    # one array at a time, each chunk list emptied as it is joined: the peak is the result plus one copy of an array
    indices = np.concatenate(cols).astype(np.int64, copy=False) if cols else np.zeros(0, np.int64)
    cols.clear()
    data = np.concatenate(data).astype(float, copy=False) if data else np.zeros(0)
    return Weights(indptr, indices, data)


def body_normalisers(X, V, p: NonlocalParams, *, visibility=None, dim: int | None = None,
                     chunk_entries: int = CHUNK_ENTRIES) -> np.ndarray:
    """V_r,i = sum_k alpha_ik V_k [mm^dim] for each point (over the visible pairs with ``visibility``), as
    :func:`body_weights` sums it; divided by :func:`full_space_integral` it is the share of the support inside the
    body (1 inside, 1/2 at a straight edge, 3/4 at a re-entrant corner). Memory O(n): rows are summed chunk by
    chunk and not kept."""
    X, V, dim = _prepare(X, V, p, dim, visibility)
    out = []
    for _, c, _, a in _chunks(X, V, p, dim, visibility, max(1, int(chunk_entries))):
        starts = np.zeros(len(c), np.int64)
        np.cumsum(c[:-1], out=starts[1:])
        out.append(np.add.reduceat(a, starts))
    return np.concatenate(out) if out else np.zeros(0)


@nb.njit(cache=True, parallel=True)
def nonlocal_average(w, values, out):
    """out_i = sum_j a_ij values_j (gather form; ``w`` the :class:`Weights` tuple; ``values`` the equivalent strain
    already, nothing clipped here, unlike :func:`nonlocal_strain`)."""
    indptr = w.indptr  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    indices = w.indices
    data = w.data
    for i in nb.prange(out.shape[0]):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * values[indices[k]]
        out[i] = s


@nb.njit(cache=True, parallel=True)
def release_rate_work_tensor(eps, omega, Y_prev, omega_prev, dY, lam, mu, compression):
    """:func:`release_rate_work` of a tensor strain (n, 3, 3): Y = 1/2 eps : C : eps = 1/2 (lambda (tr eps)^2
    + 2 mu eps : eps), the energy release rate of the secant law sigma = (1 - omega) C : eps where damage acts
    (tr eps > 0, or always with compression damage; :func:`tlsph.physics.damage.stress_factor`), 0 elsewhere;
    dY += 1/2 (Y_prev + Y) (omega - omega_prev). Its sum over the body is a check of the ledger's stress work minus
    stored energy (Lemaitre & Chaboche: the dissipation rate of isotropic damage is Y omega_dot)."""
    for i in nb.prange(eps.shape[0]):
        tr = eps[i, 0, 0] + eps[i, 1, 1] + eps[i, 2, 2]
        y = 0.0
        if compression or tr > 0.0:
            ee = 0.0
            for a in range(3):
                for b in range(3):
                    ee += eps[i, a, b] * eps[i, a, b]
            y = 0.5 * (lam * tr * tr + 2.0 * mu * ee)
        dY[i] += 0.5 * (Y_prev[i] + y) * (omega[i] - omega_prev[i])
        Y_prev[i] = y
        omega_prev[i] = omega[i]
