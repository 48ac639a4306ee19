"""Symmetry planes on any axis at any offset (issue 30 item 4): the images of ``plane_images``, the x bit of the
neighbour list's sign code, and every pair kernel with images across x, y and z planes.

A half (quarter, ...) model with its planes must give, at its particles, what the whole body made of the particles
and their mirrored copies gives for a field compatible with the mirrors (u' = S u, v' = S v, P' = S P S): the images
carry exactly the terms the copies would. And on an irregular particle set (the per-entry geometry table) the
corrected gradient with images stays exact for the linear fields the mirror allows.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tlsph.body.body import Plane
from tlsph.body.geometry import bar_lattice, plane_images, symmetry_images
from tlsph.sph import equations
from tlsph.sph.neighbours import build

SP = equations.StabParams(h=0.0, rho0=2.0, c0=3.0, av_alpha=0.7, av_beta=0.4, hg=1.5, modulus=5.0)


class Particles:
    """A particle set that is not a Lattice: only what ``neighbours.build`` reads."""

    def __init__(self, X, dp, dim, volume=None):
        self.X = np.asarray(X, float)
        self.n = len(self.X)
        self.dp = dp
        self.dim = dim
        self.volume = volume


def _block(dim, counts, start, dp=1.0):
    """A block of cell-centred lattice points: counts[a] points from start[a] along axis a (unused axes 0)."""
    axes = [start[a] + (np.arange(counts[a]) + 0.5) * dp for a in range(dim)]
    grid = np.meshgrid(*axes, indexing="ij")
    X = np.zeros((grid[0].size, 3))
    for a in range(dim):
        X[:, a] = grid[a].ravel()
    return X


# -- plane_images ---------------------------------------------------------------------------------------------------


def _as_set(Xg, src, sign):
    return sorted((int(s), tuple(np.round(x, 12)), tuple(g)) for x, s, g in zip(Xg, src, sign))


def test_one_plane_on_x_and_on_y_with_offsets():
    X = _block(2, (4, 3), (5.0, -1.0))  # x in (5, 9), y in (-1, 2)
    r = 1.6
    for plane, axis in ((Plane(0, 5.0), 0), (Plane(1, -1.0), 1)):
        Xg, src, sign = plane_images(X, (plane,), r, 2)
        c = plane.offset
        near = np.flatnonzero(X[:, axis] - c < r)  # images within r beyond the plane
        assert sorted(src.tolist()) == sorted(near.tolist())
        expect = X[src].copy()
        expect[:, axis] = 2 * c - X[src, axis]
        np.testing.assert_array_equal(Xg, expect)
        s = np.ones(3)
        s[axis] = -1.0
        assert np.all(sign == s)
        assert np.all((Xg[:, axis] < c) & (Xg[:, axis] > c - r))
    # the body on the other side of the plane: x <= 9
    Xg, src, sign = plane_images(X, (Plane(0, 9.0),), r, 2)
    assert np.all((Xg[:, 0] > 9.0) & (Xg[:, 0] < 9.0 + r))
    np.testing.assert_array_equal(Xg[:, 0], 18.0 - X[src, 0])


def test_planes_on_x_and_y_combine():
    X = _block(2, (3, 3), (0.0, 0.0))
    r = 1.2  # the first row and column only: x, y = 0.5
    Xg, src, sign = plane_images(X, (Plane(0), Plane(1)), r, 2)
    got = _as_set(Xg, src, sign)
    expect = []
    for i, p in enumerate(X):
        for sx, sy in ((-1, 1), (1, -1), (-1, -1)):
            q = np.array([sx * p[0], sy * p[1], 0.0])
            if (sx > 0 or -q[0] < r) and (sy > 0 or -q[1] < r):
                expect.append((i, tuple(np.round(q, 12)), (float(sx), float(sy), 1.0)))
    assert got == sorted(expect)
    assert {tuple(s) for s in sign} == {(-1.0, 1.0, 1.0), (1.0, -1.0, 1.0), (-1.0, -1.0, 1.0)}
    # 3 x images (column x = 0.5), 3 y images, 1 corner image reflected in both
    assert len(Xg) == 7


def test_two_parallel_planes_generate_the_group():
    """A body between mirrors x = 1 and x = 3 (W = 2): every reflection and translation by 2W within the radius, and
    none beyond it, against a brute-force enumeration of the group (r > W: images of images)."""
    X = _block(2, (2, 2), (1.0, 0.0))
    r = 4.5
    Xg, src, sign = plane_images(X, (Plane(0, 3.0), Plane(0, 1.0)), r, 2)
    expect = []
    for i, p in enumerate(X):
        for k in range(-5, 6):
            for s in (1.0, -1.0):
                x = s * p[0] + (4.0 * k if s > 0 else 2.0 + 4.0 * k)  # translations by 2W; reflections about 1 + 2k
                if (s, k) != (1.0, 0) and 1.0 - r < x < 3.0 + r:
                    expect.append((i, (round(x, 12), p[1], 0.0), (s, 1.0, 1.0)))
    assert _as_set(Xg, src, sign) == sorted(expect)
    assert np.any(np.abs(Xg[:, 0] - 2.0) > 3.0)  # beyond the first mirror images (within 3 of the centre)


def _bar_images_before_bodies(lat, radius, planes):
    """The bar's images as tlsph built them before bodies (symmetry_images at 4f2282d, its own loop over the
    bar's lateral axes): the oracle that symmetry_images, now plane_images of the bar's planes, must still equal."""
    a = lat.half_width
    W = 2 * a
    axes = [1] if lat.dim == 2 else [1, 2]
    if planes == "all":
        mmax = int(np.ceil(radius / W)) + 1
        opts = [(0, 1.0)] + [(m, 1.0 if m % 2 == 0 else -1.0) for m in range(-mmax, mmax + 1) if m != 0]
    else:
        opts = [(0, 1.0), (-1, -1.0)]
    combos = [[o] for o in opts] if len(axes) == 1 else [[o1, o2] for o1 in opts for o2 in opts]
    lo, hi = (-a - radius, a + radius) if planes == "all" else (-a - radius, a)
    Xs, srcs, signs = [], [], []
    for combo in combos:
        if all(m == 0 for m, _ in combo):
            continue
        Xi, sg, keep = lat.X.copy(), np.ones(3), np.ones(lat.n, bool)
        for ax, (m, sgn) in zip(axes, combo):
            Xi[:, ax] = sgn * lat.X[:, ax] + m * W
            sg[ax] = sgn
            keep &= (Xi[:, ax] > lo) & (Xi[:, ax] < hi)
        if np.any(keep):
            Xs.append(Xi[keep])
            srcs.append(np.arange(lat.n)[keep])
            signs.append(np.tile(sg, (int(keep.sum()), 1)))
    return np.concatenate(Xs), np.concatenate(srcs).astype(np.int64), np.concatenate(signs)


def test_bar_planes_give_the_bar_images_and_list_to_the_bit():
    """The bar's "all" and "lower" as planes: the images the bar had before bodies (an independent copy of that
    code, above) in the same order, so the same neighbour list to the bit, by its strings and by its planes."""
    for dim in (2, 3):
        lat = bar_lattice(20.0, 10, dim, 5, n_layers=2)
        a = lat.half_width
        lateral = range(1, dim)
        for mode, planes in (("all", [Plane(ax, s * a) for ax in lateral for s in (-1, 1)]),
                             ("lower", [Plane(ax, -a) for ax in lateral])):
            for lam in (1.3, 3.25):
                got = plane_images(lat.X, tuple(planes), 2 * lam * lat.dp, dim)
                ref = _bar_images_before_bodies(lat, 2 * lam * lat.dp, mode)
                assert all(np.array_equal(g, e) for g, e in zip(got, ref))
                assert all(np.array_equal(g, e) for g, e in zip(symmetry_images(lat, 2 * lam * lat.dp, mode), ref))
            n1, n2 = build(lat, 1.3 * lat.dp, planes=mode), build(lat, 1.3 * lat.dp, planes=tuple(planes))
            for f in ("indptr", "isplit", "nbr", "code", "geo", "table", "b", "Ainv"):
                assert np.array_equal(getattr(n1, f), getattr(n2, f)), (dim, mode, f)
            assert n1.n_ghost == n2.n_ghost


def test_refusals():
    X = _block(2, (3, 3), (0.0, 0.0))
    with pytest.raises(ValueError, match="2D body"):
        plane_images(X, (Plane(2),), 1.0, 2)
    with pytest.raises(ValueError, match="1D body"):
        plane_images(X, (Plane(1),), 1.0, 1)
    with pytest.raises(ValueError, match="at most two"):
        plane_images(X, (Plane(0, 0.0), Plane(0, 3.0), Plane(0, 6.0)), 1.0, 2)
    with pytest.raises(ValueError, match="coincide"):
        plane_images(X, (Plane(1, 0.0), Plane(1, 0.0)), 1.0, 2)
    with pytest.raises(ValueError, match="both sides"):
        plane_images(X, (Plane(0, 1.5),), 1.0, 2)
    with pytest.raises(ValueError, match="outside"):
        plane_images(X, (Plane(0, 0.0), Plane(0, 2.0)), 1.0, 2)
    with pytest.raises(ValueError, match="tuple of Plane"):
        build(Particles(X, 1.0, 2, 1.0), 1.0, planes="all")
    assert build(Particles(X, 1.0, 2, 1.0), 1.0, planes="none").n_ghost == 0
    assert len(plane_images(X, (), 1.0, 2)[0]) == 0


# -- half models against whole bodies ---------------------------------------------------------------------------------


def _group(planes, dim, reach):
    """The elements (sign (3,), shift (3,)) of the group the planes generate that move a point by less than
    ``reach`` beyond them: identity first, one factor per axis (an axis with two planes: its translations and
    reflections, as far as ``reach``)."""
    per_axis = []
    for axis in range(3):
        cs = sorted(p.offset for p in planes if p.axis == axis)
        opts = [(1.0, 0.0)]
        if len(cs) == 1:
            opts.append((-1.0, 2 * cs[0]))
        elif len(cs) == 2:
            W = cs[1] - cs[0]
            M = int(np.ceil(reach / W)) + 1
            opts += [(1.0, m * W) if m % 2 == 0 else (-1.0, cs[0] + cs[1] + m * W) for m in range(-M, M + 1) if m]
        per_axis.append(opts)
    out = []
    for combo in itertools.product(*per_axis):
        out.append((np.array([s for s, _ in combo]), np.array([t for _, t in combo])))
    return out


class Pair:
    """A model (half or whole) and its neighbour list."""

    def __init__(self, X, dim, h, planes, V=None):
        self.X = X
        self.n = len(X)
        self.V = np.full(self.n, 1.0) if V is None else V
        self.nb = build(Particles(X, 1.0, dim, None), h, "cubic", volume=self.V, planes=planes)
        self.pairs = self.nb.pairs

    def F(self, u):
        F = np.full((self.n, 3, 3), np.nan)
        equations.deformation_gradient(self.pairs, u, F)
        return F

    def stress_forces(self, P):
        Q = np.empty_like(P)
        equations.corrected_stress(P, self.pairs.Ainv, Q)
        f = np.full((self.n, 3), np.nan)
        equations.stress_forces(self.pairs, self.V, Q, f)
        return f

    def stabilisation(self, F, u, x, v, omega, sp):
        fv, fh, mu = np.full((self.n, 3), np.nan), np.full((self.n, 3), np.nan), np.full(self.n, np.nan)
        equations.stabilisation_forces(self.pairs, self.V, F, u, x, v, omega, sp, fv, fh, mu)
        return fv, fh, mu

    def divergence(self, P):
        out = np.full((self.n, 3), np.nan)
        equations.divergence(self.pairs, P, out)
        return out

    def xsph(self, v, omega):
        out = np.full((self.n, 3), np.nan)
        equations.xsph_velocity(self.pairs, v, omega, 0.3, out)
        return out


def _close(a, b, what):
    scale = np.abs(b).max()
    assert scale > 0, what
    err = np.abs(a - b).max() / scale
    assert err <= 1e-12, f"{what}: relative difference {err:.3g}"


CASES = {
    # name: (dim, counts, start, planes, h); the planes pass through lattice points or cell faces
    "x = 5": (2, (5, 4), (5.0, 0.0), (Plane(0, 5.0),), 2.0),
    "x = 5 (body below)": (2, (5, 4), (0.0, 0.0), (Plane(0, 5.0),), 1.3),
    "x = 5, y = -3": (2, (5, 4), (5.0, -3.0), (Plane(0, 5.0), Plane(1, -3.0)), 2.0),
    "x = 0 and x = 3": (2, (3, 4), (0.0, 0.0), (Plane(0, 0.0), Plane(0, 3.0)), 2.0),
    "z = 2 (3D)": (3, (4, 3, 3), (0.0, 0.0, 2.0), (Plane(2, 2.0),), 1.3),
    "x = -1, z = 2 (3D)": (3, (3, 3, 3), (-1.0, 0.0, 2.0), (Plane(0, -1.0), Plane(2, 2.0)), 1.3),
}


@pytest.fixture(scope="module", params=list(CASES))
def mirrored(request):
    """(name, half model, whole model, each particle's sign of the whole model, the image codes the planes make,
    whether the whole model is complete (no axis with two mirrors, whose copies go on for ever))."""
    dim, counts, start, planes, h = CASES[request.param]
    X = _block(dim, counts, start)
    n = len(X)
    group = _group(planes, dim, 2 * (2 * h))  # neighbours of neighbours: the stress force reads their A_j
    whole = np.concatenate([X * s + t for s, t in group])
    signs = np.repeat(np.array([s for s, _ in group]), n, axis=0)
    half = Pair(X, dim, h, planes)
    full = Pair(whole, dim, h, ())
    codes = {int((s[1] < 0) + 2 * (s[2] < 0) + 4 * (s[0] < 0)) for s, _ in group[1:]}
    complete = all(sum(p.axis == a for p in planes) < 2 for a in range(3))
    return request.param, half, full, signs, codes, complete


def _mirror_vectors(a, signs):
    """A vector field of the half model's particles (n, 3) on every copy: S a."""
    return np.tile(a, (len(signs) // len(a), 1)) * signs


def _mirror_tensors(P, signs):
    """A tensor field (n, 3, 3) on every copy: S P S."""
    return np.tile(P, (len(signs) // len(P), 1, 1)) * signs[:, :, None] * signs[:, None, :]


def test_half_model_uses_the_lattice_table_and_the_x_bit(mirrored):
    name, half, full, signs, codes, complete = mirrored
    planes = CASES[name][3]
    assert half.nb.n_image_pairs > 0
    img = np.concatenate([np.arange(half.nb.isplit[i], half.nb.indptr[i + 1]) for i in range(half.n)])
    direct = np.concatenate([np.arange(half.nb.indptr[i], half.nb.isplit[i]) for i in range(half.n)])
    found = set(half.pairs.code[img].tolist())
    assert found <= codes and not np.any(half.pairs.code[direct])
    if complete:  # every reflection and product of reflections has neighbours (at the corners)
        assert found == codes
        # each entry's table row is its own reference offset X_j' - X_i, X_j' = S X_j + t (one image per code)
        X = half.X
        rows = np.repeat(np.arange(half.n), np.diff(half.nb.indptr))
        S = np.stack([np.where(half.pairs.code & bit, -1.0, 1.0) for bit in (4, 1, 2)], axis=1)
        t = np.zeros(3)
        for p in planes:
            t[p.axis] = 2 * p.offset
        dX = S * X[half.pairs.nbr] + np.where(S < 0, t, 0.0) - X[rows]
        np.testing.assert_allclose(half.nb.dX, dX, rtol=0, atol=1e-12 * np.abs(dX).max())
    # the images' rows are lattice offsets (the planes lie on lattice points or cell faces): the small table
    assert len(half.nb.table) < half.nb.n_pairs / 2, name
    assert len(full.nb.table) < full.nb.n_pairs / 2


def test_half_model_deformation_gradient_equals_the_whole_body(mirrored):
    name, half, full, signs, _, complete = mirrored
    rng = np.random.default_rng(30)
    u = rng.normal(size=(half.n, 3)) * 1e-2
    F_half = half.F(u)
    F_full = full.F(_mirror_vectors(u, signs))[:half.n]
    _close(F_half - np.eye(3), F_full - np.eye(3), f"{name}: F")
    if complete:  # no axis with two mirrors: the whole body is finite, and its F at the copies is S F S
        F_all = full.F(_mirror_vectors(u, signs))
        _close(F_all, _mirror_tensors(F_half, signs), f"{name}: F of the copies")


def test_half_model_stress_forces_equal_the_whole_body(mirrored):
    name, half, full, signs, _, _ = mirrored
    rng = np.random.default_rng(31)
    P = rng.normal(size=(half.n, 3, 3))
    _close(half.stress_forces(P), full.stress_forces(_mirror_tensors(P, signs))[:half.n], f"{name}: stress force")
    _close(half.divergence(P), full.divergence(_mirror_tensors(P, signs))[:half.n], f"{name}: divergence")


@pytest.mark.parametrize("xsph", [False, True])
def test_half_model_stabilisation_equals_the_whole_body(mirrored, xsph):
    """Viscosity (alpha and beta) and hourglass control for a mirror-compatible u, v, F, damage, and the positions'
    displacement x (its own compiled variant when it is not u), and the XSPH velocity."""
    name, half, full, signs, _, _ = mirrored
    rng = np.random.default_rng(32)
    n = half.n
    u = rng.normal(size=(n, 3)) * 0.05
    x = u + rng.normal(size=(n, 3)) * 0.02 if xsph else u
    v = rng.normal(size=(n, 3))
    F = np.eye(3) + rng.normal(size=(n, 3, 3)) * 0.05
    omega = rng.uniform(0.0, 0.5, n)
    omega[::5] = 0.0
    sp = SP._replace(h=float(half.nb.h))
    got = half.stabilisation(F, u, x, v, omega, sp)
    uf = _mirror_vectors(u, signs)
    xf = _mirror_vectors(x, signs) if xsph else uf
    whole = full.stabilisation(_mirror_tensors(F, signs), uf, xf, _mirror_vectors(v, signs),
                               np.tile(omega, len(signs) // n), sp)
    for g, w, what in zip(got, whole, ("viscosity", "hourglass", "mu_max")):
        _close(g, w[:n], f"{name}: {what}")
    assert np.any(got[2] > 0)
    _close(half.xsph(v, omega), full.xsph(_mirror_vectors(v, signs), np.tile(omega, len(signs) // n))[:n],
           f"{name}: xsph")


# -- an irregular particle set: the per-entry table ------------------------------------------------------------------


@pytest.mark.parametrize("planes", [(Plane(0, 0.0),), (Plane(0, 0.0), Plane(1, 0.0))], ids=["x", "x and y"])
@pytest.mark.parametrize("dim", [2, 3])
def test_irregular_set_linear_field_exact_with_images(planes, dim):
    """A jittered lattice with unequal volumes and planes x = 0 (and y = 0): F of every linear field the mirrors
    allow (u_a odd about a plane on axis a, the other components even: no shear across a plane) is exact at every
    particle, the planes' neighbours included."""
    rng = np.random.default_rng(300 + dim + 10 * len(planes))
    counts = (5, 4, 3)[:dim]
    X = _block(dim, counts, (0.0, 0.0, 0.0))
    X[:, :dim] += rng.uniform(-0.25, 0.25, size=(len(X), dim))
    V = rng.uniform(0.7, 1.3, len(X))
    m = Pair(X, dim, 1.5, planes, V)
    assert len(m.nb.table) == m.nb.n_pairs  # one row per entry
    assert np.any(m.pairs.code & 4)
    G = np.zeros((3, 3))
    G[:dim, :dim] = rng.normal(size=(dim, dim)) * 1e-2
    shift = np.zeros(3)
    shift[:dim] = rng.normal(size=dim)
    for p in planes:  # a plane on axis a: u_a odd about it, u_b (b != a) even: G_ab = G_ba = 0, no shift along a
        a = p.axis
        keep = G[a, a]
        G[a, :] = 0.0
        G[:, a] = 0.0
        G[a, a] = keep
        shift[a] = 0.0
    u = X @ G.T + shift
    F = m.F(u)
    assert np.abs(F - (np.eye(3) + G)).max() <= 1e-12 * np.abs(G).max()
