"""SPH part 1: kernels, corrected gradients, sign convention, momentum, the elastic 1D bar."""

import numpy as np
import pytest

from tlsph.body.geometry import bar_lattice
from tlsph.config import load_config
from tlsph.driver.runner import model_for, simulate
from tlsph.problem import measures as ms
from tlsph.problem.analytic import Bar
from tlsph.problem.build import build as build_problem
from tlsph.problem.observers import History, history_measures
from tlsph.sph import equations
from tlsph.sph.kernels import kernel
from tlsph.sph.neighbours import VW, build
from tlsph.time import integrate
from tlsph.time.integrate import Boundary, CentralDifference

OFF = {"solver.av_alpha": 0.0, "solver.av_beta": 0.0, "solver.hourglass": 0.0, "solver.xsph": 0.0}
STABILISATION = {"off": OFF, "defaults": {}}


def deformation_gradient(lat, nb, u):
    F = np.zeros((lat.n, 3, 3))
    equations.deformation_gradient(nb.pairs, u, F)
    return F


@pytest.mark.parametrize("kind", ["cubic", "wendland"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_kernel_normalised_and_derivative(kind, dim):
    h = 1.3
    r = np.linspace(0, 2 * h, 200001)
    w, dw = kernel(r, h, dim, kind)
    shell = {1: 2.0 * np.ones_like(r), 2: 2 * np.pi * r, 3: 4 * np.pi * r**2}[dim]
    assert np.trapezoid(w * shell, r) == pytest.approx(1.0, abs=1e-8)
    num = np.gradient(w, r)
    assert np.allclose(dw[1:-1], num[1:-1], atol=1e-6 * np.abs(dw).max() + 1e-4 * np.abs(dw[1:-1]).max())
    assert kernel(np.array([2 * h, 3 * h]), h, dim, kind)[0].tolist() == [0.0, 0.0]


@pytest.mark.parametrize("lam", [1.3, 2.5])
@pytest.mark.parametrize("kind", ["cubic", "wendland"])
def test_patch_1d_linear_field_exact_everywhere(lam, kind):
    lat = bar_lattice(200.0, 101, 1, 1, n_layers=4)
    nb = build(lat, lam * lat.dp, kind)
    a = 3.7e-3
    u = np.zeros((lat.n, 3))
    u[:, 0] = a * lat.X[:, 0] + 0.123  # a rigid shift must not matter
    F = deformation_gradient(lat, nb, u)
    expect = np.eye(3)
    expect[0, 0] = 1 + a
    assert np.abs(F - expect).max() < 1e-10  # ends included


def test_sign_linear_stress_gives_its_divergence_interior():
    cfg = load_config("sph-1d-101", {"material.model": "elastic"})
    model = model_for(cfg)
    X = model.lat.X[:, 0]
    P = np.zeros((model.n, 3, 3))
    P[:, 0, 0] = 10.0 + 2.5 * X  # d sigma/dx = 2.5 MPa/mm
    f = np.zeros((model.n, 3))
    nb = model.nb
    Q = np.zeros_like(P)
    equations.corrected_stress(P, nb.Ainv, Q)
    equations.stress_forces(nb.pairs, model.V, Q, f)
    acc = f[:, 0] / model.mass
    expect = 2.5 / cfg.material.density  # rho0 a = div P: the sign convention of grad and of the momentum equation
    # interior: the particle's and its neighbours' supports inside the lattice (equal correction matrices)
    interior = np.abs(X) < X.max() - 4 * 2 * model.h
    assert interior.sum() > 50
    assert np.abs(acc[interior] / expect - 1).max() < 1e-10
    # the discrete divergence itself is exact everywhere for a linear field
    div = np.zeros((model.n, 3))
    equations.divergence(nb.pairs, P, div)
    assert np.abs(div[:, 0] / 2.5 - 1).max() < 1e-10


@pytest.mark.parametrize("stab", STABILISATION)
def test_momentum_change_equals_impulse_of_driven_layers(stab):
    cfg = load_config("sph-1d-101", {"material.model": "elastic", "output.end_time": 1.2,
                                     "output.times": [0.6, 1.2], "output.report_time": 0.6, **STABILISATION[stab]})
    p = build_problem(cfg)
    model = model_for(cfg)
    v_dir = model.v_dir.copy()
    v_dir[model.lat.X[:, 0] < 0, 0] = 0.0  # pull the right end only, so the momentum is not zero
    integ = CentralDifference(model, Boundary(model.free, v_dir), p.solver.cfl)  # the boundary is injected
    hist = History(model, model.section, p.t_c, 1, history_measures(p.derived.M, p.derived.dp))
    info = integrate.run(integ, integ.init(), p.schedule, [hist])
    assert info.status == "complete"
    mom, imp = hist.history()["momentum"], hist.history()["impulse"]
    assert abs(mom[-1]) > 1e-3 * np.abs(mom).max() > 0
    assert np.abs(mom - imp).max() < 1e-12 * np.abs(imp).max()


def _elastic_error(case, overrides):
    cfg = load_config(case, {"material.model": "elastic", **overrides})
    res, model = simulate(cfg)
    p = res.report
    return ms.rel_l2(p["u"], Bar.from_config(cfg).fields(p["x"], p.time)[0]), res, model


@pytest.mark.parametrize("stab", STABILISATION)
def test_elastic_bar_1d_201_error_and_energy(stab):
    err, res, _ = _elastic_error("sph-1d-201", STABILISATION[stab])
    assert err < 0.02
    assert res.summary["energy_error"] < 0.01
    assert res.summary["status"] == "complete"


@pytest.mark.parametrize("stab", STABILISATION)
def test_elastic_bar_1d_error_falls_with_dp(stab):
    errs, dps = [], []
    for n in (101, 201, 401, 801):
        err, _, _ = _elastic_error("sph-1d-201", {"geometry.n_x": n, **STABILISATION[stab]})
        errs.append(err)
        dps.append(200 / n)
    assert all(a > b for a, b in zip(errs, errs[1:])), errs
    order = ms.observed_order(dps, errs)
    print(f"SPH 1D elastic, {stab}: L2(u) errors {errs}, observed order {order:.3f}")
    # a step wave has a discontinuous strain: first order is the best any consistent scheme gets in L2 of u
    assert 0.8 < order < 1.3


@pytest.mark.parametrize("stab", STABILISATION)
def test_time_step_within_measured_stability_bound(stab):
    cfg = load_config("sph-1d-201", {"material.model": "elastic", **STABILISATION[stab]})
    model = model_for(cfg)
    ms0 = model.init_material()
    assert model.stable_dt(ms0) <= model.stable_dt_estimate()


def test_stable_step_accounts_for_strong_hourglass_control():
    cfg = load_config("sph-1d-201", {"material.model": "elastic", "solver.hourglass": 20.0})
    model = model_for(cfg)
    ms0 = model.init_material()
    measured = model.stable_dt_estimate()
    assert model.stable_dt(ms0) < model.dp / model.c_e  # the hourglass bound governs here
    assert model.stable_dt(ms0) <= measured


def test_divergence_of_a_general_linear_field_exact_everywhere():
    """The corrected divergence (div P)_i = sum_j V_j (P_j - P_i) A_i^-T w_ij is exact for every linear tensor field,
    every component and every particle, surfaces included (found by mutation: A^-1[0,0] for A^-1[0,1] in the y
    component of the corrected gradient passed the x-only test above)."""
    lat = bar_lattice(20.0, 11, dim=3, n_t=4)
    nb = build(lat, 1.3 * lat.dp, "cubic", planes="none")
    rng = np.random.default_rng(7)
    A = rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 3, 3))
    P = A + np.einsum("acd,nd->nac", B, lat.X)
    div = np.zeros((lat.n, 3))
    equations.divergence(nb.pairs, P, div)
    expect = np.einsum("acc->a", B)
    assert np.abs(div - expect).max() < 1e-9 * np.abs(B).sum()


def test_xsph_fades_with_the_damage_of_both_particles():
    """XSPH increment eps sum_j V_j (S v_j - v_i) W_ij (1 - w_i)(1 - w_j): with every particle's damage 0.5 it is a
    quarter of the undamaged one, with only the particle's own damage 0.5 half (no symmetry planes there: a particle
    next to a plane is its own image's neighbour) (found by mutation: 2 - w_i for 1 - w_i passed)."""
    lat = bar_lattice(20.0, 11, dim=3, n_t=3)
    rng = np.random.default_rng(11)
    v = rng.normal(size=(lat.n, 3))
    eps = 0.3

    def increment(omega, planes="all"):
        nb = build(lat, 1.3 * lat.dp, "cubic", planes=planes)
        out = np.zeros((lat.n, 3))
        equations.xsph_velocity(nb.pairs, v, omega, eps, out)
        return out - v

    base = increment(np.zeros(lat.n))
    assert np.abs(base).max() > 0.1
    # the undamaged increment itself, entry by entry from the geometry table (V_j W_ij) and the reflection signs
    nb = build(lat, 1.3 * lat.dp, "cubic", planes="all")
    p = nb.pairs
    rows = np.repeat(np.arange(lat.n), np.diff(p.indptr.astype(np.int64)))
    j = p.nbr.astype(np.int64)
    S = np.ones((len(j), 3))
    S[:, 1] = np.where(p.code & 1, -1.0, 1.0)
    S[:, 2] = np.where(p.code & 2, -1.0, 1.0)
    vw = p.table[p.geo.astype(np.int64), VW]
    terms = eps * vw[:, None] * (S * v[j] - v[rows])
    hand = np.stack([np.bincount(rows, terms[:, a], minlength=lat.n) for a in range(3)], axis=1)
    np.testing.assert_allclose(base, hand, rtol=1e-12, atol=1e-12 * np.abs(hand).max())
    np.testing.assert_allclose(increment(np.full(lat.n, 0.5)), 0.25 * base, rtol=1e-12, atol=1e-14)
    own = np.zeros(lat.n)
    own[5] = 0.5
    np.testing.assert_allclose(increment(own, "none")[5], 0.5 * increment(np.zeros(lat.n), "none")[5], rtol=1e-12)
    assert np.abs(increment(np.ones(lat.n))).max() == 0.0


def test_pairs_wtile_is_the_gradient_tiled_three_times():
    """stress_forces reads w_ij from ``Pairs.wtile`` (component k = 3a + b holds w_b): a wrong column would pass
    every interior test of a bar whose gradients share a component, so the layout is checked against the table."""
    lat = bar_lattice(20.0, 21, dim=3, n_t=5, n_layers=2)
    nb = build(lat, 1.3 * lat.dp)
    p = nb.pairs
    assert p.wtile.shape == (p.table.shape[0], 9) and p.wtile.flags["C_CONTIGUOUS"]
    for a in range(3):
        for b in range(3):
            np.testing.assert_array_equal(p.wtile[:, 3 * a + b], p.table[:, equations.W_GRAD + b])


def test_slp_vectorised_switches_numba_setting_and_restores_it():
    """The context turns LLVM's SLP vectoriser on for what compiles inside it, and restores numba's setting on exit,
    an exception included (other kernels keep numba's default)."""
    import numba

    from tlsph._numba import slp_vectorised

    before = numba.config.SLP_VECTORIZE
    with slp_vectorised():
        assert numba.config.SLP_VECTORIZE == 1
    assert numba.config.SLP_VECTORIZE == before
    with pytest.raises(RuntimeError):
        with slp_vectorised():
            raise RuntimeError("inside")
    assert numba.config.SLP_VECTORIZE == before
