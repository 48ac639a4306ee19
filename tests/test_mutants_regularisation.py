"""Tests aimed at the mutants of src/tlsph/physics/regularisation.py that survived its tests (tests/test_nonlocal.py,
tests/test_nonlocal_body.py) in `scripts/mutate.py` (issue 29). Each test checks what a caller of the function
sees and names the mutant it kills."""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.physics import regularisation as rg


def _y_tensor(eps, lam, mu):
    tr = np.trace(eps)
    return 0.5 * (lam * tr * tr + 2.0 * mu * np.sum(eps * eps))


def test_release_rate_work_tensor_uses_the_full_trace():
    """dY of one damage increment is 1/2 (Y_prev + Y) d(omega) with Y = 1/2 (lambda tr^2 + 2 mu eps:eps): the
    trace sums the three normal strains, and a tension-only law gives Y = 0 where the trace is negative.

    Kills NumberReplacer in release_rate_work_tensor (``eps[i, 1, 0]`` in the trace)."""
    lam, mu = 1.2e4, 8.0e3
    eps = np.zeros((3, 3, 3))
    eps[0] = np.diag([1e-3, 4e-4, -2e-4])  # tension, eps_yy counts
    eps[1] = np.diag([1e-3, -2e-3, 0.0])  # tr < 0: no damage energy without compression damage
    eps[2] = np.array([[2e-4, 3e-4, 0.0], [3e-4, 5e-4, 0.0], [0.0, 0.0, 1e-4]])  # shear too
    omega = np.array([0.5, 0.5, 0.25])
    Y_prev, omega_prev, dY = np.zeros(3), np.zeros(3), np.zeros(3)
    rg.release_rate_work_tensor(eps, omega, Y_prev, omega_prev, dY, lam, mu, False)
    want = np.array([_y_tensor(eps[0], lam, mu), 0.0, _y_tensor(eps[2], lam, mu)])
    np.testing.assert_allclose(Y_prev, want, rtol=1e-14)
    np.testing.assert_allclose(dY, 0.5 * want * omega, rtol=1e-14)
    np.testing.assert_array_equal(omega_prev, omega)
    # with compression damage the compressive point counts too
    Y_prev[:], omega_prev[:], dY[:] = 0.0, 0.0, 0.0
    rg.release_rate_work_tensor(eps, omega, Y_prev, omega_prev, dY, lam, mu, True)
    assert Y_prev[1] == pytest.approx(_y_tensor(eps[1], lam, mu), rel=1e-14) and Y_prev[1] > 0


@pytest.mark.parametrize("weight", rg.WEIGHTS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_full_space_integral_is_the_integral_of_alpha(weight, dim):
    """V_inf is the integral of alpha over the line, plane or space: checked against a quadrature of alpha(r) times
    the measure of the sphere of radius r (2, 2 pi r, 4 pi r^2), for both weights and a truncation other than 3.

    Kills NumberReplacer in full_space_integral (``15 * R / 15`` for the bell in 1D, and the other constants)."""
    p = rg.NonlocalParams(1.7, weight, truncation=2.5)
    r = np.linspace(0.0, p.radius, 200_001)
    shell = {1: 2.0 * np.ones_like(r), 2: 2.0 * np.pi * r, 3: 4.0 * np.pi * r * r}[dim]
    f = p.alpha(r) * shell
    numeric = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(r)))
    assert rg.full_space_integral(p, dim) == pytest.approx(numeric, rel=1e-6)


def _u_body():
    """A U of unit quads, 8 wide and 6 high with a notch 2 wide and 4 deep from the top (x in [3, 5], y in [2, 6]),
    turned by 0.3 rad; its points are the cell centres."""
    from types import SimpleNamespace

    nx, ny = 8, 6
    nodes = np.array([(x, y, 0.0) for y in range(ny + 1) for x in range(nx + 1)], float)
    cells, centres = [], []
    for cy in range(ny):
        for cx in range(nx):
            if 3 <= cx < 5 and cy >= 2:
                continue
            n0 = cy * (nx + 1) + cx
            cells.append((n0, n0 + 1, n0 + nx + 2, n0 + nx + 1))
            centres.append((cx + 0.5, cy + 0.5))
    # turned by 0.3 rad, so that no boundary edge is parallel to an axis
    c, s = np.cos(0.3), np.sin(0.3)
    turn = np.array([[c, -s], [s, c]])
    nodes[:, :2] = nodes[:, :2] @ turn.T
    body = SimpleNamespace(is_mesh=True, dim=2, cell_type="quad", cells=np.array(cells), points=nodes)
    return body, np.array(centres) @ turn.T


def _pairs(w):
    rows = np.repeat(np.arange(len(w.indptr) - 1), np.diff(w.indptr))
    return set(zip(rows.tolist(), w.indices.tolist()))


def _visible_pairs(X, w, P, edges):
    """The pairs of ``w`` whose segment crosses no boundary edge properly (both orientation tests of strict opposite
    signs, the points in index order as the kernel takes them), and how many were dropped: a plain reference."""
    rows = np.repeat(np.arange(len(w.indptr) - 1), np.diff(w.indptr))
    cols = w.indices
    p, q = X[np.minimum(rows, cols)][:, None, :], X[np.maximum(rows, cols)][:, None, :]
    a, b = P[edges[:, 0]][None], P[edges[:, 1]][None]

    def orient(o, s, t):
        return (s[..., 0] - o[..., 0]) * (t[..., 1] - o[..., 1]) - (s[..., 1] - o[..., 1]) * (t[..., 0] - o[..., 0])

    d1, d2, d3, d4 = orient(a, b, p), orient(a, b, q), orient(p, q, a), orient(p, q, b)
    hidden = (((d1 > 0) & (d2 < 0)) | ((d1 < 0) & (d2 > 0))) & (((d3 > 0) & (d4 < 0)) | ((d3 < 0) & (d4 > 0)))
    hidden = hidden.any(axis=1) & (rows != cols)
    return set(zip(rows[~hidden].tolist(), cols[~hidden].tolist())), int(hidden.sum())


def test_visibility_drops_exactly_the_pairs_whose_segment_crosses_the_boundary():
    """With the visibility criterion a pair is dropped when, and only when, its segment crosses an edge of the
    body's boundary properly (here: across the U's notch, and around its two inner corners); checked pair by pair
    against a plain reference, and each kept row still sums to 1.

    Kills ReplaceBinaryOperator_Mul_Div in _hidden (``(by - ay) / (qx - ax)`` in the second orientation test)."""
    body, X = _u_body()
    p = rg.NonlocalParams(1.0, "gauss", truncation=4.0)
    V = np.ones(len(X))
    full = rg.body_weights(X, V, p)
    seen = rg.body_weights(X, V, p, visibility=body)
    P = body.points[:, :2]
    edges = rg.boundary_edges(body)
    assert len(edges) == 36  # the outline of the U: 8 + 6 + 6 + 3 + 3 + 4 + 4 + 2
    want, dropped = _visible_pairs(X, full, P, edges)
    got = _pairs(seen)
    assert dropped > 20 and got == want
    np.testing.assert_allclose(np.add.reduceat(seen.data, seen.indptr[:-1]), 1.0, rtol=1e-12)


def test_body_normalisers_take_any_chunk_size():
    """V_r does not depend on the chunk size, a size below 1 included (taken as 1, as body_weights takes it).

    Kills NumberReplacer in body_normalisers (``max(0, int(chunk_entries))``: a zero size failed)."""
    body, X = _u_body()
    p = rg.NonlocalParams(1.0, "bell")
    V = np.ones(len(X))
    ref = rg.body_normalisers(X, V, p)
    for chunk in (0, 1, 37):
        np.testing.assert_array_equal(rg.body_normalisers(X, V, p, chunk_entries=chunk), ref)
    w = rg.body_weights(X, V, p, chunk_entries=0)
    np.testing.assert_array_equal(w.data, rg.body_weights(X, V, p).data)


def test_spacing_warning_calls_a_mesh_graded_above_a_spread_of_one_and_a_half():
    """The warning adds where it holds only on a graded mesh: the spacings' 90th percentile more than 1.5 times
    their 10th; at exactly 1.5 the mesh counts as uniform and the warning has no such clause.

    Kills ReplaceComparisonOperator_Gt_GtE in spacing_warning (``>= 1.5 *``)."""
    p = rg.NonlocalParams(0.1, "gauss")  # support 0.3 mm, below every spacing
    even = rg.spacing_warning(p, [1.0] * 5 + [1.5] * 5, 1)  # percentiles 1.0 and 1.5: a ratio of 1.5 exactly
    assert even is not None and "below the typical point spacing" in even and "graded mesh" not in even
    graded = rg.spacing_warning(p, [1.0] * 5 + [1.6] * 5, 1)
    assert "graded mesh" in graded and "100% of the points are spaced wider than 0.3 mm" in graded


def test_bell_weights_leave_out_the_points_on_the_edge_of_the_support():
    """The bell's support is exclusive: on a line of unit spacing with R = 3 exactly, a point 3 away is not a
    neighbour. Every entry of the weights is > 0, a row holds the 2 x 2 + 1 points within R (fewer at the ends),
    2 (n - k) fewer than entry_count's inclusive count, and each row sums to 1.

    Kills ReplaceComparisonOperator_Gt_GtE in weights (``keep = a >= 0``: zero entries kept at the edge)."""
    p = rg.NonlocalParams(3.0 / rg.BELL_RADIUS, "bell")
    assert p.radius == 3.0  # (the edge falls on the points exactly)
    n = 12
    X = np.arange(n, dtype=float)
    w = rg.weights(X, np.ones(n), p)
    assert np.all(w.data > 0)
    counts = np.diff(w.indptr)
    assert counts[n // 2] == 5 and counts[0] == 3
    assert int(w.indptr[-1]) == rg.entry_count(n, 3.0) - 2 * (n - 3)
    np.testing.assert_allclose(np.add.reduceat(w.data, w.indptr[:-1]), 1.0, rtol=1e-14)


def test_no_points_span_one_dimension_and_give_empty_weights():
    """point_dimension is at least 1, an empty point set included, so that empty weights can be built for it.

    Kills NumberReplacer in point_dimension (``return 0`` for no points: full_space_integral refused dimension 0)."""
    assert rg.point_dimension(np.zeros((0, 2))) == 1
    assert rg.point_dimension(np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0]])) == 2
    for treatment in rg.TREATMENTS:
        w = rg.body_weights(np.zeros((0, 2)), np.zeros(0), rg.NonlocalParams(1.0), treatment=treatment)
        assert w.indptr.tolist() == [0] and len(w.indices) == 0 and len(w.data) == 0
    assert len(rg.body_normalisers(np.zeros((0, 2)), np.zeros(0), rg.NonlocalParams(1.0))) == 0


def test_visibility_sees_a_long_boundary_edge_far_from_the_point():
    """A dart of two large triangles (tip (3, 0), wings (-5, 1) and (-5, -1), re-entrant vertex (0.5, 0)): its
    boundary edges are far longer than the support, so near the notch's end a pair crosses the notch's edges at
    points far from their midpoints. Every pair across the notch is dropped, checked against a plain reference
    over the grid points inside the dart.

    Kills ReplaceBinaryOperator_Sub_Add in _visibility (``np.hypot(*(B + A).T)``: the edges' reach taken from the
    distance of their midpoints to the origin instead of their length, too short here)."""
    from types import SimpleNamespace

    nodes = np.array([[3.0, 0.0, 0.0], [-5.0, 1.0, 0.0], [0.5, 0.0, 0.0], [-5.0, -1.0, 0.0]])
    body = SimpleNamespace(is_mesh=True, dim=2, cell_type="triangle", cells=np.array([[0, 1, 2], [0, 2, 3]]),
                           points=nodes)
    P = nodes[:, :2]

    def inside(q, a, b, c):
        def orient(o, s, t):
            return (s[0] - o[0]) * (t[1] - o[1]) - (s[1] - o[1]) * (t[0] - o[0])
        d = [orient(a, b, q), orient(b, c, q), orient(c, a, q)]
        return all(x > 1e-9 for x in d) or all(x < -1e-9 for x in d)

    X = np.array([(x, y) for x in np.arange(-4.95, 3.0, 0.1) for y in np.arange(-0.95, 1.0, 0.1)
                  if inside((x, y), P[0], P[1], P[2]) or inside((x, y), P[0], P[2], P[3])])
    p = rg.NonlocalParams(0.25 / 3.0, "gauss", truncation=3.0)  # support 0.25
    full = rg.body_weights(X, np.ones(len(X)), p)
    seen = rg.body_weights(X, np.ones(len(X)), p, visibility=body)
    edges = rg.boundary_edges(body)
    assert len(edges) == 4
    want, dropped = _visible_pairs(X, full, P, edges)
    got = _pairs(seen)
    assert dropped > 0 and got == want
