"""Nonlocal integral damage in the FE solver: the weights against their analytical form (ends included), the local
limit bit for bit, energy balance, the Y d(omega) check, mesh objectivity, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import erf

from test_cli_errors import assert_bad, cli
from tlsph.body.geometry import bar_mesh
from tlsph.config import load_config
from tlsph.driver.runner import simulate
from tlsph.physics import regularisation as rg

NL = {"solver.regularisation": "nonlocal"}


def nl_run(n: int, ell: float, **ov):
    cfg = load_config("fe-101", {**NL, "material.nonlocal_length": ell, "geometry.n_x": n, **ov})
    res, sim = simulate(cfg)
    assert res.summary["status"] == "complete", res.summary["error"]
    return res, sim


# -- the weights ---------------------------------------------------------------------------------------------------


def _gauss_mass(x, L, ell, c):
    """int over [-L, L] of the truncated Gaussian centred at x (r <= c l)."""
    a = min(c * ell, x + L)  # distance to the left end, or the cut-off
    b = min(c * ell, L - x)
    return ell * math.sqrt(math.pi / 2) * (erf(a / (ell * math.sqrt(2))) + erf(b / (ell * math.sqrt(2))))


def _bell_mass(x, L, R):
    def F(r):
        return r - 2 * r**3 / (3 * R**2) + r**5 / (5 * R**4)

    return F(min(R, x + L)) + F(min(R, L - x))


@pytest.mark.parametrize("weight", ["gauss", "bell"])
def test_weights_match_the_analytical_truncated_weight_at_the_ends(weight):
    """a_ij = alpha(r_ij) dx / int_bar alpha: the discrete row at the loaded end, in the middle, and one support
    length from the end, against the closed-form integral over the bar. The midpoint rule is O(dx^2) for the bell
    (alpha and its slope vanish at R) but O(dx) for the truncated Gaussian, whose cut-off is a jump of
    exp(-4.5) = 1.1 % of the peak: with l/dx = 20 that is about 1e-4 of the row's mass."""
    ell, L = 2.5, 100.0
    mesh = bar_mesh(2 * L, 1601)
    X, dx = mesh.centres, mesh.dx
    p = rg.NonlocalParams(ell, weight)
    w = rg.weights(X, np.full(len(X), dx), p)
    R = rg.BELL_RADIUS * ell
    for i in (0, 3, int(p.radius / dx) + 2, len(X) // 2, len(X) - 1):
        cols = w.indices[w.indptr[i]:w.indptr[i + 1]]
        a = w.data[w.indptr[i]:w.indptr[i + 1]]
        mass = _gauss_mass(X[i], L, ell, 3.0) if weight == "gauss" else _bell_mass(X[i], L, R)
        expect = p.alpha(X[cols] - X[i]) * dx / mass
        assert a.sum() == pytest.approx(1.0, abs=1e-13)
        assert np.max(np.abs(a - expect)) < (5e-4 if weight == "gauss" else 2e-5) * np.max(expect), i
    # rows reach exactly the support: the Gaussian's cut-off is inclusive, the bell's edge exclusive
    i = len(X) // 2
    r = np.abs(X[w.indices[w.indptr[i]:w.indptr[i + 1]]] - X[i])
    assert r.max() <= p.radius + 1e-12 and r.max() > p.radius - dx
    # a constant field is kept everywhere, ends included (the renormalisation)
    eps, out = np.full(len(X), 0.03), np.zeros(len(X))
    rg.nonlocal_strain(w, eps, out)
    assert np.allclose(out, 0.03, rtol=1e-13)


def test_bell_and_gauss_have_the_same_variance():
    ell = 1.7
    r = np.linspace(-20, 20, 400001)
    for weight in ("gauss", "bell"):
        a = rg.NonlocalParams(ell, weight, truncation=10.0).alpha(r)
        var = np.trapezoid(r * r * a, r) / np.trapezoid(a, r)
        assert var == pytest.approx(ell**2, rel=1e-6), weight


def test_only_the_tensile_part_drives():
    mesh = bar_mesh(200.0, 101)
    w = rg.weights(mesh.centres, np.full(101, mesh.dx), rg.NonlocalParams(5.0))
    eps = np.where(np.arange(101) % 2 == 0, 0.01, -0.05)
    out = np.zeros(101)
    rg.nonlocal_strain(w, eps, out)
    assert np.all(out >= 0) and np.all(out <= 0.01)


# -- the solver ------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("weight,ell", [("gauss", 0.3), ("bell", 0.5)])
def test_local_limit_is_bit_identical(weight, ell):
    """Support inside one element (3 l < dx, or R < dx): the weights are the identity, the run is the local one."""
    local, _ = simulate(load_config("fe-101"))
    nl, sim = nl_run(101, ell, **{"material.nonlocal_weight": weight})
    assert sim.model.weights is not None and np.all(sim.model.weights.data == 1.0)
    for k, v in local.history.items():
        np.testing.assert_array_equal(v, nl.history[k], err_msg=k)
    for a, b in zip(local.profiles, nl.profiles):
        for k in a.fields:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    skip = {"wall_s", "setup_s", "jit_s", "config_hash", "nonlocal_length", "case"}  # case: named after the overrides
    assert {k: v for k, v in local.summary.items() if k not in skip} == \
        {k: v for k, v in nl.summary.items() if k not in skip}
    assert nl.summary["nonlocal_length"] == ell and local.summary["nonlocal_length"] is None


@pytest.mark.parametrize("weight", ["gauss", "bell"])
def test_energy_balance_and_release_rate_check(weight):
    res, _ = nl_run(801, 2.5, **{"material.nonlocal_weight": weight})
    s = res.summary
    assert s["energy_error"] <= 1e-3
    assert s["peak_damage"] == 1.0
    # the dissipation booked by the ledger (stress work - stored energy) and the integral of Y d(omega) agree
    assert s["dissipated_damage_Y"] == pytest.approx(s["dissipated_damage"], rel=2e-3)
    h = res.history
    late = h["time_c"] > 1.2
    assert np.allclose(h["dissipated_damage_Y"][late], h["dissipated_damage"][late], rtol=5e-3)


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_mesh_objectivity():
    """The acceptance bars of the issue: spread (max - min) / mean of the damage dissipation <= 2 % and of
    width_half <= 3 % over the meshes; the local FE on the same meshes spreads by far more."""
    for ell, meshes in ((5.0, (201, 401, 801, 1601)), (2.5, (401, 801, 1601))):
        runs = [nl_run(n, ell)[0].summary for n in meshes]
        D = np.array([s["dissipated_damage"] for s in runs])
        W = np.array([s["width_half"] for s in runs])
        assert np.ptp(D) / D.mean() <= 0.02, (ell, D)
        assert np.ptp(W) / W.mean() <= 0.03, (ell, W)
    D_local = np.array([simulate(load_config("fe-101", {"geometry.n_x": n}))[0].summary["dissipated_damage"]
                        for n in (401, 801, 1601)])
    assert np.ptp(D_local) / D_local.mean() > 0.3


def test_dissipation_grows_with_the_length():
    D = [nl_run(401, ell)[0].summary["dissipated_damage"] for ell in (1.0, 2.0, 4.0)]
    assert D[0] < D[1] < D[2]


# -- config and command line -----------------------------------------------------------------------------------------


def test_show_prints_the_resolution_and_warns_when_unresolved():
    r = cli("show", "fe-101", "--set", "solver.regularisation=nonlocal", "--set", "material.nonlocal_length=2.5")
    assert r.returncode == 0, r.stderr
    assert "l = 2.5 mm = 1.262 dx" in r.stdout
    assert "WARNING: nonlocal length l = 2.5 mm is 1.26 dx" in r.stdout
    r = cli("show", "nl-fe-801-l2.5")
    assert r.returncode == 0, r.stderr
    assert "WARNING: nonlocal" not in r.stdout and "= 10.01 dx" in r.stdout


@pytest.mark.parametrize("sets,expected", [
    (["solver.regularisation=nonlocal"], ("material.nonlocal_length", "needs the characteristic length")),
    (["solver.regularisation=nonlocal", "material.nonlocal_length=0"], ("material.nonlocal_length", "0",
                                                                        "greater than 0")),
    (["solver.regularisation=nonlocal", "material.nonlocal_length=-2"], ("material.nonlocal_length", "-2")),
    (["solver.regularisation=nonlocal", "material.nonlocal_length=250"], ("material.nonlocal_length", "250",
                                                                          "shorter than the bar")),
    (["material.nonlocal_weight=box"], ("material.nonlocal_weight", "box", "'gauss' or 'bell'")),
    (["solver.regularisation=local"], ("solver.regularisation", "local", "'none' or 'nonlocal'")),
    (["material.nonlocal_truncation=0"], ("material.nonlocal_truncation", "0")),
])
def test_bad_nonlocal_input(sets, expected, tmp_path):
    args = [a for s in sets for a in ("--set", s)]
    assert_bad(cli("run", "fe-101", *args, "--out", str(tmp_path / "x")), *expected)
    assert not (tmp_path / "x").exists()


def test_nonlocal_with_sph_is_refused(tmp_path):
    r = cli("run", "sph-1d-101", "--set", "solver.regularisation=nonlocal", "--set", "material.nonlocal_length=2",
            "--out", str(tmp_path / "x"))
    assert_bad(r, "solver.regularisation", "'nonlocal'", "method 'fe' only")
