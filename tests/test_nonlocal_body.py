"""Nonlocal weights on any body (issue 31, item 4): the rows against the Gaussian's integrals on a uniform grid, a
constant and a linear field, the re-entrant corner under both boundary treatments and the visibility criterion,
memory O(n) and the build time at 1e5 points, and the 1D weights unchanged; in 3D (issue 34) the grid normaliser,
a linear field on a hex8 box and the re-entrant corner of a cube lattice without an octant (7/8)."""

from __future__ import annotations

import hashlib
import math
import time

import numpy as np
import pytest
import scipy.sparse as sp

from tlsph.body.shapes import build_shape
from tlsph.errors import InputError
from tlsph.physics import regularisation as rg


def grid(m: int, dx: float = 0.5, dim: int = 2):
    """Cell centres of the square (cube) [0, m dx]^dim, as (n, 3), and their volumes dx^dim."""
    g = (np.arange(m) + 0.5) * dx
    axes = np.meshgrid(*[g] * dim, indexing="ij")
    X = np.zeros((m**dim, 3))
    for a in range(dim):
        X[:, a] = axes[a].ravel()
    return X, np.full(m**dim, dx**dim)


def row(w: rg.Weights, i: int):
    s = slice(w.indptr[i], w.indptr[i + 1])
    return w.indices[s], w.data[s]


def inside(X, lo, hi, margin):
    """Points whose support (radius ``margin``) lies inside the box [lo, hi]."""
    return np.all((X[:, :2] > np.add(lo, margin)) & (X[:, :2] < np.subtract(hi, margin)), axis=1)


@pytest.fixture(scope="module")
def lpanel():
    b = build_shape("l_panel", {"size": 10.0, "corner_size": 1.0})
    return b, b.centroids(), b.cell_volumes()


# -- the uniform grid against the continuum -------------------------------------------------------------------------


@pytest.mark.parametrize("weight,tol", [("gauss", 3e-4), ("bell", 1e-3)])
def test_grid_normaliser_is_the_integral_of_the_weight(weight, tol):
    """Inside, sum_k alpha_ik V_k is the grid's quadrature of the weight's integral: 2 pi l^2 (1 - exp(-c^2/2)) for
    the Gaussian truncated at c l (c = 3), pi R^2 / 3 for the bell. Measured at l = 2 dx: -2.1e-4 (gauss) and
    -7.0e-4 (bell), the lattice points' count at the support's edge (the Gauss circle problem; the Gaussian's
    cut-off is a jump of exp(-4.5) = 1.1 % of its peak). Dropping the four points at exactly c l (an exclusive
    cut-off) would move the Gaussian's by 1.8e-3: the tolerance sees it."""
    dx, ell = 0.5, 1.0
    p = rg.NonlocalParams(ell, weight)
    X, V = grid(40, dx)
    w = rg.body_weights(X, V, p)
    Vr = rg.body_normalisers(X, V, p)
    v_inf = rg.full_space_integral(p, 2)
    assert v_inf == pytest.approx(2 * math.pi * ell**2 * (1 - math.exp(-4.5)) if weight == "gauss"
                                  else math.pi * 7 * ell**2 / 3, rel=1e-15)
    interior = np.flatnonzero(inside(X, 0.0, 40 * dx, p.radius))
    assert len(interior) > 100
    err = Vr[interior] / v_inf - 1
    print(f"\n{weight}: interior normaliser / integral - 1 = {err.min():.3e} .. {err.max():.3e}")
    assert np.max(np.abs(err)) < tol
    # an interior row: a_ij = alpha(r_ij) V_j / V_r,i to round-off, and the integral's within the quadrature
    i = interior[len(interior) // 2]
    cols, a = row(w, i)
    r = np.linalg.norm(X[cols] - X[i], axis=1)
    assert np.max(np.abs(a - p.alpha(r) * V[cols] / Vr[i])) < 1e-16
    assert np.max(np.abs(a / (p.alpha(r) * V[cols] / v_inf) - 1)) < tol
    # the support: the Gaussian's cut-off inclusive (the points at exactly 3 l = 6 dx are in), the bell's exclusive
    if weight == "gauss":
        assert np.count_nonzero(r == p.radius) == 4 and r.max() == p.radius
    else:
        assert r.max() < p.radius and len(cols) == 89
    # the share inside at a point dx/2 = l/4 from the edge, mid-side: Phi(1/4) = 0.599 (the half-plane's share of
    # the untruncated Gaussian; 0.601 measured for gauss)
    edge = np.argmin(np.linalg.norm(X[:, :2] - [0.5 * dx, 20 * dx], axis=1))
    assert X[edge, 0] == 0.5 * dx and Vr[edge] / v_inf == pytest.approx(0.5987, abs=0.01)


def test_3d_grid_normaliser_and_entries():
    """3D: the interior normaliser against (2 pi)^(3/2) l^3 (erf(c/sqrt2) - sqrt(2/pi) c exp(-c^2/2)), and the
    interior row's size within the lattice bound 4/3 pi (R -+ sqrt3/2)^3 around 4/3 pi R^3 (R = r/dx)."""
    dx, ell = 1.0, 1.5
    p = rg.NonlocalParams(ell)
    X, V = grid(14, dx, dim=3)
    w = rg.body_weights(X, V, p)
    v_inf = rg.full_space_integral(p, 3)
    c = 3.0
    assert v_inf == pytest.approx((2 * math.pi) ** 1.5 * ell**3 * (math.erf(c / math.sqrt(2))
                                  - math.sqrt(2 / math.pi) * c * math.exp(-c * c / 2)), rel=1e-15)
    centre = np.argmin(np.linalg.norm(X - 7 * dx, axis=1))
    cols, a = row(w, centre)
    Vr = np.sum(p.alpha(np.linalg.norm(X[cols] - X[centre], axis=1)) * V[cols])
    print(f"\n3D: interior normaliser / integral - 1 = {Vr / v_inf - 1:.3e}, row {len(cols)} entries "
          f"for 4/3 pi R^3 = {4 / 3 * math.pi * (p.radius / dx) ** 3:.1f}")
    assert abs(Vr / v_inf - 1) < 3e-3
    R, h = p.radius / dx, math.sqrt(3) / 2
    assert 4 / 3 * math.pi * (R - h) ** 3 <= len(cols) <= 4 / 3 * math.pi * (R + h) ** 3
    assert a.sum() == pytest.approx(1.0, abs=1e-14)


def test_3d_linear_field_on_a_hex8_box_is_exact_where_the_support_is_inside():
    """The 2D grid test in 3D, on a body: the cell centroids and volumes of a box of hexahedra (the box shape, a
    structured grid) reproduce a linear field to round-off where the support lies inside the box (the first moment
    vanishes by the grid's symmetry), not near its faces. l = 1.1 mm, so that no pair of centres lies at the
    truncation radius 3 l itself: at l = 1 mm pairs at 3 mm exactly (offsets (6, 0, 0) and (4, 4, 2) cells) fall in
    or out of the support with the 1e-12 round-off of gmsh's grid, and the cut-off's jump alpha(3 l) = exp(-4.5)
    makes a first moment of 2e-3 where a row loses one and keeps its mirror."""
    p = rg.NonlocalParams(1.1)
    body = build_shape("box", {"length": 10.0, "width": 10.0, "height": 10.0, "nx": 20, "ny": 20, "nz": 20,
                               "hexes": True})
    X, V = body.centroids(), body.cell_volumes()
    w = rg.body_weights(X, V, p)
    f = 0.3 + 0.011 * X[:, 0] - 0.023 * X[:, 1] + 0.017 * X[:, 2]
    out = np.zeros(len(X))
    rg.nonlocal_average(w, f, out)
    interior = np.all((X > p.radius) & (X < 10.0 - p.radius), axis=1)
    err = np.abs(out - f)
    assert interior.sum() > 50 and err[interior].max() < 1e-12
    assert err[~interior].max() > 1e-3


def test_3d_re_entrant_corner_of_a_grid_sees_seven_eighths():
    """The 2D corner test in 3D: on the lattice of the cube (-N..N)^3 without the open octant x, y, z > 0 (nodes
    with trapezoidal volumes, 7/8 at the corner), the corner node's normaliser is 7/8 of an interior one's, to
    round-off, and its normalised row sums to 1."""
    N = 7
    k = np.arange(-N, N + 1)
    c = k[:-1] + 0.5
    cells = ~np.all(np.stack(np.meshgrid(c, c, c, indexing="ij")) > 0, axis=0)
    Vn = np.zeros((2 * N + 1,) * 3)
    for di in (0, 1):
        for dj in (0, 1):
            for dk in (0, 1):
                Vn[di:di + 2 * N, dj:dj + 2 * N, dk:dk + 2 * N] += 0.125 * cells
    keep = Vn > 0
    X = np.column_stack([a[keep] for a in np.meshgrid(k, k, k, indexing="ij")]).astype(float)
    V = Vn[keep]
    p = rg.NonlocalParams(1.0)  # (the support, radius 3, of the node (-3, -3, -3) reaches no face of the lattice)
    corner = int(np.flatnonzero(np.all(X == 0, axis=1))[0])
    interior = int(np.flatnonzero(np.all(X == (-3, -3, -3), axis=1))[0])
    Vr = rg.body_normalisers(X, V, p)
    assert V[corner] == 0.875 and Vr[corner] / Vr[interior] == pytest.approx(0.875, abs=1e-12)
    cols, a = row(rg.body_weights(X, V, p), corner)
    assert a.sum() == pytest.approx(1.0, abs=1e-14)


# -- constant and linear fields -------------------------------------------------------------------------------------


def test_constant_field_is_kept_by_both_treatments(lpanel):
    """Every row sums to 1 (normalised: by construction; symmetric: the diagonal takes 1 - V_r/V_inf), on a grid
    and on the L panel's unstructured mesh, boundary and corner rows included; nonlocal_average keeps 0.03."""
    b, Xl, Vl = lpanel
    p = rg.NonlocalParams(1.0)
    for X, V, q in ((*grid(30), p), (Xl, Vl, rg.NonlocalParams(20.0))):
        for treatment in rg.TREATMENTS:
            w = rg.body_weights(X, V, q, treatment=treatment)
            sums = np.add.reduceat(w.data, w.indptr[:-1])
            assert np.max(np.abs(sums - 1)) < 1e-14, treatment
            out = np.zeros(len(X))
            rg.nonlocal_average(w, np.full(len(X), 0.03), out)
            assert np.max(np.abs(out - 0.03)) < 1e-15, treatment


def test_symmetric_treatment_uses_alpha_symmetrically(lpanel):
    """Borino et al.'s form: off the diagonal a_ij / V_j = alpha_ij / V_inf = a_ji / V_i (exactly the same alpha),
    the diagonal 1 - V_r,i / V_inf + V_i / V_inf; the normalised form is not symmetric at the boundary."""
    b, X, V = lpanel
    p = rg.NonlocalParams(20.0)
    n = len(X)
    ws = rg.body_weights(X, V, p, treatment="symmetric")
    A = sp.csr_matrix((ws.data, ws.indices, ws.indptr), shape=(n, n))
    off = (A - sp.diags(A.diagonal())) @ sp.diags(1 / V)
    assert abs(off - off.T).max() < 1e-18
    Vr = rg.body_normalisers(X, V, p)
    v_inf = rg.full_space_integral(p, 2)
    assert np.max(np.abs(A.diagonal() - (1 - Vr / v_inf + V / v_inf))) < 1e-15
    wn = rg.body_weights(X, V, p)
    N = sp.csr_matrix((wn.data, wn.indices, wn.indptr), shape=(n, n)) @ sp.diags(1 / V)
    assert abs(N - N.T).max() > 1e-6  # boundary rows are scaled up, their columns are not


@pytest.mark.parametrize("treatment", rg.TREATMENTS)
def test_linear_field_on_the_grid_is_exact_where_the_support_is_inside(treatment):
    """A linear field is reproduced where the support lies inside the body: the grid around such a point is
    symmetric, so the first moment sum_j a_ij (X_j - X_i) vanishes to round-off. Near an edge it does not (the
    normalised average is biased inwards there): the negative control."""
    p = rg.NonlocalParams(1.0)
    X, V = grid(36, 0.5)
    w = rg.body_weights(X, V, p, treatment=treatment)
    f = 0.3 + 0.011 * X[:, 0] - 0.023 * X[:, 1]
    out = np.zeros(len(X))
    rg.nonlocal_average(w, f, out)
    interior = inside(X, 0.0, 18.0, p.radius)
    err = np.abs(out - f)
    assert interior.sum() > 50 and err[interior].max() < 1e-12
    assert err[~interior].max() > 1e-3


def _rectangle_error(h: float, p: rg.NonlocalParams, width=30.0, height=24.0):
    body = build_shape("rectangle", {"width": width, "height": height, "size": h})
    X, V = body.centroids(), body.cell_volumes()
    w = rg.body_weights(X, V, p)
    interior = inside(X, 0.0, (width, height), p.radius * (1 + 1e-9))
    err = np.zeros(len(X))
    for g in (X[:, 0], X[:, 1]):  # f = x and f = y: the error is the first moment, a length
        out = np.zeros(len(X))
        rg.nonlocal_average(w, g, out)
        err += (out - g) ** 2
    return np.sqrt(err[interior]) / p.length, len(X), len(w.data) / len(X)


def test_linear_field_on_an_unstructured_mesh_falls_with_refinement():
    """The issue asks a linear field to 1e-12 on an unstructured mesh: it cannot be. The error at X_i is the first
    moment sum_j a_ij (X_j - X_i), the centroid quadrature of the integral of alpha(r) (x - x_i), which vanishes
    only on a point set symmetric about X_i. On gmsh triangles of a 30 x 24 mm rectangle, l = 2 mm (gauss, c = 3),
    centroids and areas, at points whose support is inside, measured: max 2.4e-3 l, rms 7.8e-4 l at h = 1 mm
    (l/h = 2); max 7.6e-4 l, rms 1.8e-4 l at h = 0.5 mm (l/h = 4). What holds, and is tested: it falls with
    refinement at fixed l (the rms as h^2, the smooth part's quadrature; the cut-off's jump of exp(-4.5) adds an
    O(h) part), and it is the quadrature's own error, far above round-off at most points (gmsh's frontal mesh has
    locally symmetric patches where it is round-off: 1e-14 at the best point)."""
    p = rg.NonlocalParams(2.0)
    coarse, n1, e1 = _rectangle_error(1.0, p)
    fine, n2, e2 = _rectangle_error(0.5, p)
    print(f"\nlinear field, unstructured: h = 1 mm ({n1} points, {e1:.0f} entries/point): max {coarse.max():.2e} l, "
          f"rms {np.sqrt(np.mean(coarse**2)):.2e} l; h = 0.5 mm ({n2} points, {e2:.0f}): max {fine.max():.2e} l, "
          f"rms {np.sqrt(np.mean(fine**2)):.2e} l")
    assert coarse.max() < 1e-2 and fine.max() < 2e-3
    assert fine.max() < 0.5 * coarse.max() and np.mean(fine**2) < 0.15 * np.mean(coarse**2)
    assert np.median(fine) > 1e-6  # not round-off: the quadrature's own error


# -- the re-entrant corner ------------------------------------------------------------------------------------------


def _grid_l(N: int):
    """Lattice nodes of the L (-N..N)^2 without the open quadrant x > 0, y < 0, dx = 1, with their tributary
    areas (a quarter of each cell of the body around a node: 1 inside, 1/2 on an edge, 3/4 at the re-entrant
    corner (0, 0)): the trapezoidal rule, under which the corner node sees exactly 3/4 of an interior sum."""
    k = np.arange(-N, N + 1)
    x, y = np.meshgrid(k, k, indexing="ij")
    cx, cy = np.meshgrid(k[:-1] + 0.5, k[:-1] + 0.5, indexing="ij")
    cells = ~((cx > 0) & (cy < 0))
    Vn = np.zeros(x.shape)
    for di in (0, 1):
        for dj in (0, 1):
            Vn[di:di + 2 * N, dj:dj + 2 * N] += 0.25 * cells
    keep = Vn > 0
    X = np.column_stack([x[keep], y[keep], np.zeros(keep.sum())]).astype(float)
    return X, Vn[keep]


def test_corner_of_a_grid_l_sees_three_quarters():
    """At the re-entrant corner V_r = 3/4 of the interior's (to round-off: the lattice's symmetry). Normalised:
    the row still sums to 1, its own weight V_i / V_r; symmetric: a_ii = 1 - V_r / V_inf + V_i / V_inf, about
    1/4 (within the grid quadrature of V_inf). A field peaked at the corner is smoothed less by the symmetric form:
    the larger nonlocal peak."""
    p = rg.NonlocalParams(2.0)
    X, V = _grid_l(14)
    corner = int(np.flatnonzero((X[:, 0] == 0) & (X[:, 1] == 0))[0])
    interior = int(np.flatnonzero((X[:, 0] == -7) & (X[:, 1] == 7))[0])
    Vr = rg.body_normalisers(X, V, p)
    v_inf = rg.full_space_integral(p, 2)
    assert V[corner] == 0.75 and Vr[corner] / Vr[interior] == pytest.approx(0.75, abs=1e-12)
    wn = rg.body_weights(X, V, p)
    ws = rg.body_weights(X, V, p, treatment="symmetric")
    cols, a = row(wn, corner)
    assert a.sum() == pytest.approx(1.0, abs=1e-14) and a[cols == corner][0] == pytest.approx(V[corner] / Vr[corner])
    cols, s = row(ws, corner)
    a_ii = s[cols == corner][0]
    print(f"\ncorner: V_r / V_r(interior) = {Vr[corner] / Vr[interior]:.15f}, V_r / V_inf = {Vr[corner] / v_inf:.6f}; "
          f"a_ii normalised {V[corner] / Vr[corner]:.4f}, symmetric {a_ii:.4f} (1/4 + V_i/V_inf = "
          f"{0.25 + V[corner] / v_inf:.4f})")
    assert a_ii == pytest.approx(0.25 + V[corner] / v_inf, abs=3e-4)
    assert s.sum() == pytest.approx(1.0, abs=1e-14)
    peak = np.exp(-np.linalg.norm(X, axis=1) / p.length)
    outs = {}
    for t, w in (("normalised", wn), ("symmetric", ws)):
        outs[t] = np.zeros(len(X))
        rg.nonlocal_average(w, peak, outs[t])
    assert outs["symmetric"][corner] > outs["normalised"][corner] + 0.1
    assert outs["symmetric"][interior] == pytest.approx(outs["normalised"][interior], rel=1e-3)


def test_corner_of_the_l_panel(lpanel):
    """Winkler's L panel, gmsh triangles refined to 1 mm at the corner, l = 20 mm: the centroid nearest the corner
    (0.6 mm from it) has V_r / V_inf = 0.754 (3/4 plus its offset and the quadrature), an interior point 0.998;
    the symmetric a_ii = 1 - V_r / V_inf + V_i / V_inf = 0.246."""
    b, X, V = lpanel
    p = rg.NonlocalParams(20.0)
    Vr = rg.body_normalisers(X, V, p)
    v_inf = rg.full_space_integral(p, 2)
    i = int(np.argmin(np.linalg.norm(X[:, :2] - 250.0, axis=1)))
    deep = int(np.argmin(np.linalg.norm(X[:, :2] - [125.0, 375.0], axis=1)))
    assert Vr[i] / v_inf == pytest.approx(0.75, abs=0.01) and Vr[deep] / v_inf == pytest.approx(1.0, abs=3e-3)
    cols, s = row(rg.body_weights(X, V, p, treatment="symmetric"), i)
    assert s[cols == i][0] == pytest.approx(0.25, abs=0.01)


def test_visibility_drops_the_pairs_around_the_corner(lpanel):
    """From a point P = (250 - a, 250 - b) below-left of the corner, the segment to Q = (250 + c, 250 + d) in the
    upper arm passes below the corner (through the missing square) when d a < b c: exactly those columns are
    dropped, nothing else; rows far from the boundary are untouched, the rows still sum to 1, and (i, j) is
    hidden exactly when (j, i) is."""
    b, X, V = lpanel
    p = rg.NonlocalParams(20.0)
    w0 = rg.body_weights(X, V, p)
    w1 = rg.body_weights(X, V, p, visibility=b)
    for target in ((245.0, 247.0), (240.0, 230.0), (249.5, 249.0)):
        i = int(np.argmin(np.linalg.norm(X[:, :2] - target, axis=1)))
        c0, c1 = row(w0, i)[0], row(w1, i)[0]
        a, bb = 250.0 - X[i, 0], 250.0 - X[i, 1]
        c, d = X[c0, 0] - 250.0, X[c0, 1] - 250.0
        hidden = c0[(c > 0) & (d > 0) & (d * a < bb * c)]
        assert len(hidden) > 20 and np.array_equal(np.setdiff1d(c0, c1), hidden)
        assert row(w1, i)[1].sum() == pytest.approx(1.0, abs=1e-14)
    n = len(X)
    M0 = sp.csr_matrix((np.ones(len(w0.data)), w0.indices, w0.indptr), shape=(n, n))
    M1 = sp.csr_matrix((np.ones(len(w1.data)), w1.indices, w1.indptr), shape=(n, n))
    dropped = M0 - M1
    assert dropped.min() == 0 and abs(dropped - dropped.T).max() == 0
    changed = np.flatnonzero(np.diff(w0.indptr) != np.diff(w1.indptr))
    print(f"\nvisibility: {dropped.nnz} pairs dropped ({dropped.nnz / len(w0.data):.2%}), {len(changed)} rows changed")
    assert np.all(np.linalg.norm(X[changed, :2] - 250.0, axis=1) < p.radius)  # only around the corner


def test_boundary_edges_of_the_l_panel(lpanel):
    b, _, _ = lpanel
    E = rg.boundary_edges(b)
    P = b.points[:, :2]
    assert np.hypot(*(P[E[:, 1]] - P[E[:, 0]]).T).sum() == pytest.approx(2000.0, rel=1e-12)  # its perimeter


# -- memory and time ------------------------------------------------------------------------------------------------


def test_entries_per_point_stay_constant_and_the_estimate_holds():
    """At fixed l / dx = 2 (gauss, c = 3: r = 6 dx) each interior row holds the 113 lattice points of the disc,
    whatever n; the mean over the body rises towards it as the boundary's share falls; the estimate
    n pi (r/dx)^2 = 113.1 n bounds the total from above."""
    p = rg.NonlocalParams(1.0)
    per = []
    for m in (40, 80, 160):
        X, V = grid(m)
        w = rg.body_weights(X, V, p)
        counts = np.diff(w.indptr)
        per.append(len(w.data) / len(X))
        assert counts.max() == 113 and np.all(counts[inside(X, 0.0, 0.5 * m, p.radius)] == 113)
        assert len(w.data) <= rg.body_entry_count(V, p.radius, 2) and counts.min() >= 113 / 4 * 0.9
    print(f"\nentries per point at n = 1600, 6400, 25600: {', '.join(f'{e:.1f}' for e in per)} (interior 113)")
    assert per[0] < per[1] < per[2] < 113
    n = 2000
    assert rg.body_entry_count(np.full(n, 1.0), 6.0, 2) == math.ceil(n * math.pi * 36)
    assert rg.body_entry_count(np.full(n, 8.0), 6.0, 3) == math.ceil(n * 4 / 3 * math.pi * 27)
    assert rg.body_entry_count(np.full(10, 1.0), 6.0, 2) == 100  # at most n per point


@pytest.mark.parametrize("reach", [1.5, 2.2, 3.7, 6.0, 8.3])
def test_entry_estimate_against_the_lattice_bound(reach):
    """An interior row's size N against pi R^2, R = r / dx: the unit squares around the lattice points bound it,
    pi (R - 1/sqrt2)^2 <= N <= pi (R + 1/sqrt2)^2."""
    p = rg.NonlocalParams(reach / 3.0)
    m = int(2 * reach) + 3
    X, V = grid(m, 1.0)
    centre = int(np.argmin(np.linalg.norm(X[:, :2] - m / 2, axis=1)))
    N = len(row(rg.body_weights(X, V, p), centre)[0])
    h = 1 / math.sqrt(2)
    assert math.pi * (reach - h) ** 2 <= N <= math.pi * (reach + h) ** 2


def test_build_time_at_1e5_points():
    """100 000 points (a 316 x 316 grid), l = 2 dx: the build time and one average printed (a bench row, not a
    target), memory O(n): about 111 entries a point."""
    X, V = grid(316, 1.0)
    p = rg.NonlocalParams(2.0)
    t0 = time.perf_counter()
    w = rg.body_weights(X, V, p)
    t1 = time.perf_counter()
    out, f = np.zeros(len(X)), np.linspace(0, 1, len(X))
    rg.nonlocal_average(w, f, out)
    t2 = time.perf_counter()
    rg.nonlocal_average(w, f, out)
    t3 = time.perf_counter()
    print(f"\nbuild of {len(X)} points, l = 2 dx: {t1 - t0:.2f} s, {len(w.data) / len(X):.1f} entries/point, "
          f"{(w.data.nbytes + w.indices.nbytes) / 1e6:.0f} MB; average {1e3 * (t3 - t2):.1f} ms "
          f"({1e9 * (t3 - t2) / len(w.data):.2f} ns/entry; first call {t2 - t1:.2f} s)")
    assert len(w.data) / len(X) < 113


def test_result_does_not_depend_on_the_chunks(lpanel):
    b, X, V = lpanel
    p = rg.NonlocalParams(20.0)
    for kw in ({}, {"treatment": "symmetric"}, {"visibility": b}):
        one = rg.body_weights(X, V, p, **kw)
        many = rg.body_weights(X, V, p, chunk_entries=20_000, **kw)
        assert all(np.array_equal(x, y) for x, y in zip(one, many)), kw


# -- 1D --------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n,ell,weight,c", [(101, 5.0, "gauss", 3.0), (1601, 2.5, "bell", 3.0),
                                            (333, 1.3, "gauss", 2.2), (50, 0.3, "gauss", 3.0)])
def test_along_a_line_the_body_weights_are_the_1d_weights(n, ell, weight, c):
    """Points along x, given as (n,) or (n, 3): the same entries as :func:`weights` (measured bit for bit: the
    same alpha, the same distances |x| = sqrt(x^2), the same row sums)."""
    X = (np.arange(n) + 0.5) * (200.0 / n) - 100.0
    V = np.full(n, 200.0 / n)
    p = rg.NonlocalParams(ell, weight, c)
    ref = rg.weights(X, V, p)
    for pts in (X, np.column_stack([X, np.zeros(n), np.zeros(n)])):
        w = rg.body_weights(pts, V, p)
        assert np.array_equal(w.indptr, ref.indptr) and np.array_equal(w.indices, ref.indices)
        assert np.max(np.abs(w.data - ref.data)) <= 1e-16


def test_the_1d_weights_keep_their_bits():
    """The 1D solver's weights, pinned: sha256 of (indptr, indices, data) and of nonlocal_strain's output as they
    were before the body weights were added. Pinned against this machine's exp: where numpy's exp gives other bits
    (another SIMD path) the test skips rather than fail for the library."""
    probe = rg.NonlocalParams(5.0).alpha(np.linspace(0.0, 15.0, 1001))
    if hashlib.sha256(probe.tobytes()).hexdigest()[:16] != "6f3f12b831a5fa07":
        pytest.skip("numpy's exp gives other bits here than where the hashes were taken")
    n = 333
    X = (np.arange(n) + 0.5) * (200.0 / n) - 100.0
    w = rg.weights(X, np.full(n, 200.0 / n), rg.NonlocalParams(1.3, "gauss", 2.2))
    e = np.sin(np.arange(n) * 0.37) * 0.01
    out = np.zeros(n)
    rg.nonlocal_strain(w, e, out)
    digest = hashlib.sha256(w.data.tobytes() + out.tobytes() + w.indices.tobytes()).hexdigest()[:16]
    assert digest == "da4b2a1908617841" and np.array_equal(w.indptr[-1:], [rg.entry_count(n, 2.2 * 1.3 * n / 200)])


# -- the kernel and the checks ----------------------------------------------------------------------------------------


def test_nonlocal_average_is_the_matrix_product_and_clips_nothing():
    X, V = grid(20)
    w = rg.body_weights(X, V, rg.NonlocalParams(1.0))
    f = np.sin(X[:, 0]) - 0.5  # negative values too
    out, clipped = np.zeros(len(X)), np.zeros(len(X))
    rg.nonlocal_average(w, f, out)
    A = sp.csr_matrix((w.data, w.indices, w.indptr), shape=(len(X), len(X)))
    assert np.max(np.abs(out - A @ f)) < 1e-15 and out.min() < -0.3
    rg.nonlocal_strain(w, f, clipped)
    assert np.allclose(clipped, A @ np.maximum(f, 0), atol=1e-15)


def test_spacing_warning_and_length_check(lpanel):
    b, X, V = lpanel  # 10 mm triangles, 1 mm at the corner: median spacing sqrt(median area)
    h = rg.typical_spacing(V, 2)
    assert 4.0 < h < 10.0
    assert rg.spacing_warning(rg.NonlocalParams(h * 1.01), V, 2) is None
    msg = rg.spacing_warning(rg.NonlocalParams(h * 0.9), V, 2)
    assert msg and "material.nonlocal_length" in msg and "resolved by a few points" in msg
    msg = rg.spacing_warning(rg.NonlocalParams(h / 4), V, 2)  # c l = 3/4 h: the support misses the neighbours
    assert msg and "identity" in msg
    rg.check_nonlocal_length(rg.NonlocalParams(499.0), b)
    for where in (b, X):
        with pytest.raises(InputError) as e:
            rg.check_nonlocal_length(rg.NonlocalParams(600.0), where)
        assert e.value.key == "material.nonlocal_length" and e.value.value == 600.0 and "shorter than" in str(e.value)


def test_bad_arguments():
    X, V = grid(5)
    p = rg.NonlocalParams(1.0)
    with pytest.raises(ValueError, match="treatment"):
        rg.body_weights(X, V, p, treatment="corrected")
    with pytest.raises(ValueError, match="volumes must be > 0"):
        rg.body_weights(X, np.zeros(len(X)), p)
    X3, V3 = grid(4, dim=3)
    with pytest.raises(ValueError, match="2D"):
        rg.body_weights(X3, V3, p, visibility=object())
    assert rg.point_dimension(X) == 2 and rg.point_dimension(X3) == 3 and rg.point_dimension(X[:, 0]) == 1
