"""Each stabilisation term of the SPH solver by itself, against its formula (issue 19).

``equations.stabilisation_forces`` computes the Monaghan artificial viscosity and the hourglass control in one
pass, both faded by damage with (1 - w_i)(1 - w_j). Issue 19 found two mutants of it that no unit test caught
(viscosity applied to separating pairs; the damage fading of the hourglass term removed) and a wrong sign in the
viscous work ledger that only a thin energy margin caught. The tests here call the kernel on hand-placed
particles and on a small 3D bar with images, and compare with the formulas of its docstring evaluated in numpy,
and compare the ledger's work series of each term with its definition.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tlsph.body.geometry import FREE, Lattice
from tlsph.config import load_config
from tlsph.driver.runner import model_for, start
from tlsph.sph import equations
from tlsph.sph.neighbours import build
from tlsph.time import integrate

H = 1.3  # smoothing length of the hand-placed particles (dp = 1)
SP = equations.StabParams(h=H, rho0=2.0, c0=3.0, av_alpha=0.7, av_beta=0.4, hg=1.5, modulus=5.0)


class Tiny:
    """Hand-placed particles on a line (dp = 1, h = 1.3, V = 1) with their neighbour list and weights."""

    def __init__(self, xs, sp: equations.StabParams = SP):
        X = np.zeros((len(xs), 3))
        X[:, 0] = xs
        n = len(xs)
        lat = Lattice(X, np.full(n, FREE, np.int8), 1.0, 1, n, 1, 0, 0.0)
        self.n, self.X, self.stab = n, X, sp
        self.nb = build(lat, sp.h, "cubic")
        self.pairs = self.nb.pairs
        self.V = np.ones(n)


def _kernel(m, u, x, v, omega, F=None):
    """(f_v, f_h, mu_max) of ``equations.stabilisation_forces``; F defaults to the identity (H = 0)."""
    n = m.n
    if F is None:
        F = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    fv, fh, mu = np.full((n, 3), np.nan), np.full((n, 3), np.nan), np.full(n, np.nan)
    equations.stabilisation_forces(m.pairs, m.V, F, u, x, v, np.asarray(omega, float), m.stab, fv, fh, mu)
    return fv, fh, mu


def _cubic(r, h, dim):
    """Cubic B-spline W and dW/dr (written out here, apart from tlsph.sph.kernels)."""
    c = {1: 2 / (3 * h), 2: 10 / (7 * np.pi * h**2), 3: 1 / (np.pi * h**3)}[dim]
    q = r / h
    w = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, 0.25 * (2 - q) ** 3)
    dw = np.where(q < 1, -3 * q + 2.25 * q**2, -0.75 * (2 - q) ** 2) / h
    return c * w, c * dw


def _hand(m, u, x, v, omega, F, sp, dim):
    """The formulas of the docstring of ``stabilisation_forces``, entry by entry in numpy (images included):

    x_ij = x_i - x_j', v_ij = v_i - S v_j; where v_ij . x_ij < 0: mu_ij = h v_ij . x_ij / (|x_ij|^2 + 0.01 h^2),
    Pi_ij = (-alpha c0 mu + beta mu^2) / rho0, f^v_i = -sum_j m_i m_j Pi_ij grad_i W_ij (1 - w_i)(1 - w_j);
    e_ij = (S u_j - u_i) - 1/2 (H_i + S H_j S) X_ij, f^h_i = hg M sum_j V_i V_j W_ij e_ij / |X_ij|^2
    (1 - w_i)(1 - w_j); mu_max_i = max |mu_ij| over the approaching pairs that interact.
    (``x`` holds the displacement of the positions, as the model passes it: position = X + x.)
    """
    p = m.pairs
    n = m.n
    rows = np.repeat(np.arange(n), np.diff(p.indptr.astype(np.int64)))
    j = p.nbr.astype(np.int64)
    code = p.code.astype(np.int64)
    S = np.ones((len(j), 3))
    S[:, 1] = np.where(code & 1, -1.0, 1.0)
    S[:, 2] = np.where(code & 2, -1.0, 1.0)
    dX = m.nb.dX  # X_j' - X_i
    r = np.linalg.norm(dX, axis=1)
    W, dW = _cubic(r, sp.h, dim)
    grad = -dW[:, None] * dX / r[:, None]  # grad_i W_ij = dW/dr (X_i - X_j') / r
    om = np.asarray(omega, float)
    fade = (1 - om[rows]) * (1 - om[j])
    on = (om[rows] < 1) & (om[j] < 1)
    Vi, Vj = m.V[rows], m.V[j]
    # artificial viscosity
    xij = -(dX + S * x[j] - x[rows])  # x_i - x_j' with x_j' = X_j' + S x_j
    vij = v[rows] - S * v[j]
    vx = np.einsum("ka,ka->k", vij, xij)
    appr = (vx < 0) & on
    mu = np.where(appr, sp.h * vx / (np.einsum("ka,ka->k", xij, xij) + 0.01 * sp.h**2), 0.0)
    Pi = (-sp.av_alpha * sp.c0 * mu + sp.av_beta * mu**2) / sp.rho0
    mi, mj = sp.rho0 * Vi, sp.rho0 * Vj
    fv_k = -(mi * mj * Pi * fade)[:, None] * grad
    # hourglass
    Hm = F - np.eye(3)
    SHS = S[:, :, None] * Hm[j] * S[:, None, :]
    e = S * u[j] - u[rows] - 0.5 * np.einsum("kab,kb->ka", Hm[rows] + SHS, dX)
    fh_k = (sp.hg * sp.modulus * Vi * Vj * W / r**2 * fade * on)[:, None] * e
    fv = np.stack([np.bincount(rows, fv_k[:, a], minlength=n) for a in range(3)], axis=1)
    fh = np.stack([np.bincount(rows, fh_k[:, a], minlength=n) for a in range(3)], axis=1)
    mu_max = np.zeros(n)
    np.maximum.at(mu_max, rows, -mu)
    return fv, fh, mu_max


# -- (a) artificial viscosity acts on approaching pairs only --------------------------------------------------------


def test_viscosity_zero_for_separating_pairs_hand_placed():
    """Five particles on a line moving apart (v increasing along the line, so v_ij . x_ij > 0 for every pair):
    the viscous force is exactly zero and mu_max = 0; the same particles approaching (v reversed) give a
    non-zero force that matches the formula, and mu_max > 0.

    Catches: viscosity applied to separating pairs (issue 19: the old tests passed that mutant), a wrong sign of
    v_ij . x_ij, mu_max taken over separating pairs.
    """
    rng = np.random.default_rng(1)
    m = Tiny(np.arange(5.0))
    u = 0.05 * rng.standard_normal((m.n, 3)) * [1, 0, 0]
    x = u.copy()
    v = np.zeros((m.n, 3))
    v[:, 0] = np.cumsum(rng.uniform(0.5, 1.5, m.n))  # increasing: every pair separates
    omega = np.zeros(m.n)
    xc = m.X[:, 0] + x[:, 0]
    assert np.all(np.diff(xc) > 0)
    fv, _, mu = _kernel(m, u, x, v, omega)
    assert np.all(fv == 0.0) and np.all(mu == 0.0)
    # a lateral velocity does not make a pair approach (v_ij . x_ij is unchanged in 1D)
    v_lat = v + rng.standard_normal((m.n, 3)) * [0, 1, 1]
    fv2, _, mu2 = _kernel(m, u, x, v_lat, omega)
    assert np.all(fv2 == 0.0) and np.all(mu2 == 0.0)

    fv, _, mu = _kernel(m, u, x, -v, omega)
    assert np.all(mu > 0)
    hv, _, hmu = _hand(m, u, x, -v, omega, np.broadcast_to(np.eye(3), (m.n, 3, 3)), SP, 1)
    assert np.abs(fv).max() > 0
    np.testing.assert_allclose(fv, hv, rtol=0, atol=1e-12 * np.abs(hv).max())
    np.testing.assert_allclose(mu, hmu, rtol=1e-12)
    assert abs(fv[:, 0].sum()) < 1e-12 * np.abs(fv[:, 0]).sum()  # pair forces cancel


def test_viscosity_and_hourglass_signs_on_one_pair():
    """Two particles: approaching, the viscous force pushes them apart (f_0 points away from particle 1) and the
    pair forces are equal and opposite; a stretched pair (u_1 - u_0 > 0, H = 0) is pulled back together by the
    hourglass force, by hg M V_0 V_1 W(r) (u_1 - u_0) / r^2 exactly.

    Catches: a sign error in either term (energy injected instead of dissipated or restored).
    """
    m = Tiny(np.array([0.0, 1.0]))
    z = np.zeros((2, 3))
    v = z.copy()
    v[0, 0] = 2.0  # particle 0 runs into particle 1
    fv, fh, mu = _kernel(m, z, z, v, [0.0, 0.0])
    assert fv[0, 0] < 0 < fv[1, 0] and fv[0, 0] == pytest.approx(-fv[1, 0], rel=1e-14)
    hv, _, hmu = _hand(m, z, z, v, [0.0, 0.0], np.broadcast_to(np.eye(3), (2, 3, 3)), SP, 1)
    np.testing.assert_allclose(fv, hv, rtol=1e-12, atol=0)
    np.testing.assert_allclose(mu, hmu, rtol=1e-14, atol=0)
    assert mu[0] == pytest.approx(SP.h * 2.0 / (1.0 + 0.01 * SP.h**2), rel=1e-14) == mu[1]
    u = z.copy()
    u[1, 0] = 1e-3
    fv, fh, mu = _kernel(m, u, u, z, [0.0, 0.0])
    W, _ = _cubic(np.array([1.0]), SP.h, 1)
    assert fh[0, 0] == pytest.approx(SP.hg * SP.modulus * W[0] * 1e-3, rel=1e-12)
    assert fh[1, 0] == pytest.approx(-fh[0, 0], rel=1e-14) and fh[0, 0] > 0


def test_viscosity_zero_for_separating_pairs_3d_with_images():
    """A 3D bar with planes and images, stretched axially (v_x = c x along the current positions, no lateral
    velocity, so every pair, images included, separates or keeps its distance): no viscous force, mu_max = 0.
    Reversed (axial compression), the force matches the formula, images included.

    Catches: viscosity on separating pairs, a wrong reflection of v_j or x_j in the viscous term.
    """
    m = model_for(load_config("sph-3d-101", {"geometry.n_x": 15, "geometry.n_t": 3, "solver.av_alpha": 1.0,
                                             "solver.av_beta": 0.5, "geometry.lateral_motion": "free"}))
    assert m.nb.n_image_pairs > 0
    u = np.zeros((m.n, 3))
    u[:, 0] = 2e-3 * m.lat.X[:, 0]
    v = np.zeros((m.n, 3))
    v[:, 0] = 1e3 * (m.lat.X[:, 0] + u[:, 0])
    omega = np.zeros(m.n)
    fv, _, mu = _kernel(m, u, u, v, omega)
    assert np.all(fv == 0.0) and np.all(mu == 0.0)
    F = np.zeros((m.n, 3, 3))
    equations.deformation_gradient(m.pairs, u, F)
    fv, _, mu = _kernel(m, u, u, -v, omega, F=F)
    hv, _, hmu = _hand(m, u, u, -v, omega, F, m.stab, 3)
    assert np.abs(hv).max() > 0 and mu.max() > 0
    np.testing.assert_allclose(fv, hv, rtol=0, atol=1e-12 * np.abs(hv).max())
    np.testing.assert_allclose(mu, hmu, rtol=1e-12, atol=0)


# -- (b) both terms scale with (1 - w_i)(1 - w_j) ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def bar3d():
    m = model_for(load_config("sph-3d-101", {"geometry.n_x": 15, "geometry.n_t": 3, "solver.av_alpha": 1.0,
                                             "solver.av_beta": 0.5, "solver.hourglass": 2.0,
                                             "geometry.lateral_motion": "free"}))
    rng = np.random.default_rng(5)
    n = m.n
    u = 1e-2 * m.dp * rng.standard_normal((n, 3))
    x = u + 1e-3 * m.dp * rng.standard_normal((n, 3))  # positions need not follow u (XSPH)
    v = 1e3 * rng.standard_normal((n, 3))
    F = np.eye(3) + 1e-2 * rng.standard_normal((n, 3, 3))  # any H: the formula does not assume F = F(u)
    # a free particle in the corner next to the planes y = -a and z = -a: it sees its own images
    free = np.flatnonzero(m.lat.kind == FREE)
    Xf = m.lat.X[free]
    p = int(free[np.argmin(np.abs(Xf[:, 0]) + Xf[:, 1] + Xf[:, 2])])
    rows = np.repeat(np.arange(n), np.diff(m.nb.indptr))
    assert np.any((rows == p) & (m.pairs.nbr == p))  # an image of itself
    assert np.any((rows == p) & (m.pairs.code == 3))  # images across both planes
    return m, u, x, v, F, p


@pytest.mark.parametrize("w_p", [0.0, 0.3, 1.0])
def test_stabilisation_forces_match_formula_with_damage(bar3d, w_p):
    """Damage w_p on one particle p (0, 0.3, 1) next to two planes, random u, x, v and H on a 3D bar with images:
    f^v, f^h and mu_max of the kernel equal the docstring's formulas evaluated entry by entry in numpy (images,
    and p's images of itself, included) to 1e-12. Besides: p's own forces and mu_max vanish at w_p = 1, particles
    that do not see p are unaffected, and a neighbour i of p (intact) has forces affine in w_p,
    f_i(w_p) = (1 - w_p) f_i(0) + w_p f_i(1), since each of its pairs with p carries (1 - w_i)(1 - w_p) = 1 - w_p.

    Catches: the damage fading of the hourglass or the viscous term removed or applied once (issue 19: the old
    test passed the first), fading with w instead of 1 - w, a fully damaged particle that still interacts, a
    wrong reflection of u_j, H_j, x_j or v_j in either term.
    """
    m, u, x, v, F, p = bar3d
    omega = np.zeros(m.n)
    omega[p] = w_p
    fv, fh, mu = _kernel(m, u, x, v, omega, F=F)
    hv, hh, hmu = _hand(m, u, x, v, omega, F, m.stab, 3)
    assert np.abs(hv).max() > 0 and np.abs(hh).max() > 0
    np.testing.assert_allclose(fv, hv, rtol=0, atol=1e-12 * np.abs(hv).max())
    np.testing.assert_allclose(fh, hh, rtol=0, atol=1e-12 * np.abs(hh).max())
    np.testing.assert_allclose(mu, hmu, rtol=1e-12, atol=0)

    fv0, fh0, _ = _kernel(m, u, x, v, np.zeros(m.n), F=F)
    rows = np.repeat(np.arange(m.n), np.diff(m.nb.indptr))
    if w_p == 1.0:
        assert np.all(fv[p] == 0) and np.all(fh[p] == 0) and mu[p] == 0
    nbrs = np.unique(m.pairs.nbr[rows == p])
    others = np.setdiff1d(np.arange(m.n), np.append(nbrs, p))
    # particles that do not see p do not feel its damage at all
    np.testing.assert_array_equal(fv[others], fv0[others])
    np.testing.assert_array_equal(fh[others], fh0[others])
    if 0 < w_p < 1:
        # a neighbour i of p: f_i(w_p) = f_i(0) - w_p * (its pair terms with p), so f is affine in w_p
        fv1, fh1, _ = _kernel(m, u, x, v, np.where(np.arange(m.n) == p, 1.0, 0.0), F=F)
        i = nbrs[nbrs != p]
        np.testing.assert_allclose(fh[i], (1 - w_p) * fh0[i] + w_p * fh1[i], rtol=0,
                                   atol=1e-12 * np.abs(fh0).max())
        np.testing.assert_allclose(fv[i], (1 - w_p) * fv0[i] + w_p * fv1[i], rtol=0,
                                   atol=1e-12 * np.abs(fv0).max())


# -- (c) each term's work series against its definition -------------------------------------------------------------


class _Recorder:
    """Copies u^n, f^n (every channel) and the ledger at each look at a kicked state."""

    name = "recorder"

    def __init__(self):
        self.rows: list = []

    def observe(self, integ, state, ev):
        self.rows.append((state.step, state.u.copy(), state.f.copy(), integ.energies(state)))

    def data(self):
        return None

    def restore(self, data):
        pass


def test_work_series_of_each_channel_equals_its_definition():
    """sph-1d-101 with av_alpha 1 and hourglass 1, 50 steps: the ledger's ``viscosity`` and ``stabilisation``
    entries equal the running sums of W^{n+1/2} = -1/2 (f^n + f^{n+1}) . (u^{n+1} - u^n) over every DOF of
    their own channel (state.f channels 1 and 2 of the kicked state are f^n), to 1e-9; both are sizeable and
    the viscous one never decreases.

    Catches: a wrong sign of a channel's work in the ledger (issue 19: caught only by a thin energy margin),
    channels swapped, a rectangle rule instead of the trapezoidal one, the work of one channel booked to the
    other.
    """
    sim = start(load_config("sph-1d-101", {"solver.av_alpha": 1.0, "solver.hourglass": 1.0}))
    assert sim.model.channels == ("stress", "viscosity", "stabilisation")
    rec = _Recorder()
    sched = dataclasses.replace(sim.problem.schedule, max_steps=50)
    info = integrate.run(sim.integ, sim.state, sched, [rec])
    assert info.status == "complete" and len(rec.rows) == 51
    steps = [r[0] for r in rec.rows]
    assert steps == list(range(51))
    for c, name in ((1, "viscosity"), (2, "stabilisation")):
        acc = [0.0]
        for (_, u0, f0, _), (_, u1, f1, _) in zip(rec.rows[:-1], rec.rows[1:]):
            acc.append(acc[-1] - float(np.sum(0.5 * (f0[c] + f1[c]) * (u1 - u0))))
        ledger = np.array([r[3][name] for r in rec.rows])
        acc = np.array(acc)
        assert acc[-1] > 1e-3 * rec.rows[-1][3]["external_work"]  # sizeable (0.5 % and 0.3 % here)
        np.testing.assert_allclose(ledger, acc, rtol=0, atol=1e-9 * np.abs(acc).max())
    visc = np.array([r[3]["viscosity"] for r in rec.rows])
    assert visc[-1] > 0 and np.all(np.diff(visc) >= -1e-12 * visc[-1])


def test_viscosity_off_gives_exactly_no_force_and_a_fully_damaged_neighbour_sets_no_mu_max():
    """With alpha = beta = 0 the viscous force is exactly zero (no accumulator left over); a fully damaged
    neighbour adds nothing and does not set mu_max (the time step ignores it), while a partly damaged one does
    (found by mutation: an accumulator starting at -1 and fj >= 0 for fj > 0 both passed)."""
    m = Tiny(np.array([0.0, 1.0]))
    z = np.zeros((2, 3))
    v = z.copy()
    v[0, 0] = 2.0  # approaching
    off = Tiny(np.array([0.0, 1.0]), SP._replace(av_alpha=0.0, av_beta=0.0))
    fv, _, mu = _kernel(off, z, z, v, [0.0, 0.0])
    assert np.all(fv == 0.0) and np.all(mu == 0.0)
    _, _, mu = _kernel(m, z, z, v, [0.0, 1.0])
    assert mu[0] == 0.0  # its only neighbour is fully damaged
    _, _, mu = _kernel(m, z, z, v, [0.0, 0.999])
    assert mu[0] > 0.0
