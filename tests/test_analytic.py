"""The exact solutions of the bar pulled at both ends (docs/theory.md): hand-checkable values.

Table 4-1 material (E = 70800 MPa, nu = 0.125, rho = 1.55e-9 t/mm^3), L = 100 mm, v = 1e5 mm/s:
M = E(1-nu)/((1+nu)(1-2nu)) = 73422.2 MPa, c_e = sqrt(M/rho) = 6.88253e6 mm/s, L/c_e = 1.45295e-5 s.
"""

import math

import numpy as np
import pytest

from tlsph.config import load_config
from tlsph.problem.analytic import Bar, exact_for

E, NU, RHO, L, V = 70800.0, 0.125, 1.55e-9, 100.0, 1.0e5
M = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))
C = math.sqrt(M / RHO)
TS = L / C


@pytest.fixture
def bar():
    return Bar(L=L, rho=RHO, M=M, v=V, eps_i=0.022)


def test_constants_of_table_4_1(bar):
    assert M == pytest.approx(73422.2222, rel=1e-9)
    assert bar.c == pytest.approx(6.882527e6, rel=1e-6)
    assert bar.t_star == pytest.approx(1.452955e-5, rel=1e-6)
    assert bar.t_end == pytest.approx(2 * bar.t_star, rel=1e-15)
    # 1e5 mm/s lies in the softening window v/c_e < eps_i < 2v/c_e ...
    assert V / C == pytest.approx(0.0145295, rel=1e-5) and bar.softens
    # ... the paper's 7e4 mm/s does not (2v/c_e = 0.0203 < eps_i)
    assert not Bar(L=L, rho=RHO, M=M, v=7e4, eps_i=0.022).softens
    assert not Bar(L=L, rho=RHO, M=M, v=V).softens  # elastic material


def test_from_config_matches_hand_values():
    b = Bar.from_config(load_config("fe-101"))
    assert (b.L, b.rho, b.v, b.eps_i) == (L, RHO, V, 0.022)
    assert b.M == pytest.approx(M, rel=1e-14) and b.softens
    be = Bar.from_config(load_config("fe-101", {"material.model": "elastic"}))
    assert be.eps_i is None and not be.softens
    u, *_ = exact_for(load_config("fe-101"), [50.0], 1.5 * TS)
    assert u[0] == pytest.approx(2 * V * 0.5 * TS, rel=1e-12)  # behind the unloading front


@pytest.mark.parametrize("soft", [False, True])
def test_front_arrival_times(bar, soft):
    """A point at x is reached by the wave from the left end at (L + x)/c_e and from the right at (L - x)/c_e."""
    for x in (-80.0, -30.0, 30.0, 80.0):
        t_near = (L - abs(x)) / C
        for t, n in ((0.999 * t_near, 0), (1.001 * t_near, 1)):
            _, vel, eps, _ = bar.fields([x], t, softening=soft)
            assert eps[0] == pytest.approx(n * V / C, abs=1e-15)
            assert vel[0] == pytest.approx(n * math.copysign(V, x), abs=1e-9)
    # the centre is reached by both at t* = L/c_e, not before
    _, _, eps, _ = bar.fields([-1e-9, 1e-9], 0.999 * TS, softening=soft)
    assert np.all(eps == 0)


def test_elastic_plateaus(bar):
    """(a): v/c_e behind one front, 2v/c_e and zero velocity where the two waves have crossed."""
    t = 1.5 * TS
    x = np.array([-90.0, -60.0, -10.0, 0.0, 10.0, 60.0, 90.0])  # crossing zone |x| < c(t - t*) = 50 mm
    u, vel, eps, sig = bar.fields(x, t, softening=False)
    e1 = V / C
    assert eps == pytest.approx([e1, e1, 2 * e1, 2 * e1, 2 * e1, e1, e1], rel=1e-14)
    assert vel == pytest.approx([-V, -V, 0, 0, 0, V, V], abs=1e-9)
    assert sig == pytest.approx(M * eps, rel=1e-15)
    assert sig[0] == pytest.approx(RHO * C * V, rel=1e-12)  # the end stress rho c_e v = 1066.8 MPa
    assert RHO * C * V == pytest.approx(1066.79, rel=1e-5)
    # eq. (2-11): u = -v<t - (x + L)/c> + v<t - (L - x)/c>
    ref = -V * np.maximum(t - (x + L) / C, 0) + V * np.maximum(t - (L - x) / C, 0)
    assert u == pytest.approx(ref, abs=1e-15)
    assert u[3] == 0.0 and bar.opening(t, softening=False) == 0.0


def test_softening_unloading_zone(bar):
    """(b): behind the unloading fronts |x| < c_e (t - t*): sigma = 0, eps = 0, velocity +-2v."""
    for tau in (1.1, 1.5, 1.9, 2.0):
        t = tau * TS
        s = C * (t - TS)
        assert s == pytest.approx((tau - 1) * L, rel=1e-12)
        x = np.array([-0.999 * s, -0.5 * s, 0.5 * s, 0.999 * s])
        u, vel, eps, sig = bar.fields(x, t)
        assert np.all(sig == 0) and np.all(eps == 0)
        assert vel == pytest.approx([-2 * V, -2 * V, 2 * V, 2 * V], rel=1e-15)
        assert u == pytest.approx(np.sign(x) * 2 * V * (t - TS), rel=1e-12)
        # ahead of the fronts only the near wave: eps = v/c_e, velocity +-v
        if tau < 2:
            xo = np.array([-1.001 * s, 1.001 * s])
            _, vo, eo, so = bar.fields(xo, t)
            assert eo == pytest.approx([V / C] * 2, rel=1e-14)
            assert vo == pytest.approx([-V, V], rel=1e-15)
            assert so == pytest.approx([RHO * C * V] * 2, rel=1e-12)


def test_crack_opening(bar):
    for tau in (0.0, 0.5, 1.0, 1.25, 1.5, 2.0):
        t = tau * TS
        assert bar.opening(t) == pytest.approx(4 * V * max(t - TS, 0), abs=1e-15)
    assert bar.opening(1.5 * TS) == pytest.approx(4 * 1e5 * 0.5 * 1.4529547e-5, rel=1e-6)  # 2.906 mm
    # the jump of u across x = 0 is the opening
    u, *_ = bar.fields([-1e-9, 1e-9], 1.5 * TS)
    assert u[1] - u[0] == pytest.approx(bar.opening(1.5 * TS), rel=1e-9)
    # before t*, (b) and (a) coincide
    for t in (0.3 * TS, TS):
        fa, fb = bar.fields(np.linspace(-L, L, 41), t, False), bar.fields(np.linspace(-L, L, 41), t, True)
        for a, b in zip(fa, fb):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("soft", [False, True])
def test_energy_balance_many_times(bar, soft):
    """W = K + U + D to 1e-9 relative, D = 0; W = 2 rho c_e v^2 t; closed forms of K and U region by region."""
    e0 = RHO * V**2 * L  # 1550 mJ/mm^2
    for tau in np.linspace(0, 2, 57):
        t = tau * TS
        en = bar.energies(t, softening=soft)
        w, k, u, d = en["external_work"], en["kinetic"], en["elastic"], en["dissipated"]
        assert d == 0.0
        assert w == pytest.approx(2 * RHO * C * V**2 * t, rel=1e-12, abs=1e-300)
        assert abs(w - (k + u + d)) <= 1e-9 * max(w, 1e-300)
        if tau <= 1:
            k_ref = u_ref = e0 * tau  # equipartition in travelling waves
        else:
            k_ref, u_ref = e0 * (2 - tau), e0 * (3 * tau - 2)  # (a): the crossing zone holds 2v/c_e at rest
            if soft:
                k_ref, u_ref = u_ref, k_ref  # (b): the unloading zone moves at 2v, unstrained
        assert k == pytest.approx(k_ref, rel=1e-9, abs=1e-12)
        assert u == pytest.approx(u_ref, rel=1e-9, abs=1e-12)
    assert bar.energies(bar.t_end)["external_work"] == pytest.approx(4 * e0, rel=1e-12)


def test_energy_balance_hand_integration(bar):
    """The energies again, by brute-force quadrature of the fields on a fine grid (independent of breakpoints)."""
    x = np.linspace(-L, L, 400001)
    for soft in (False, True):
        for tau in (0.7, 1.3, 1.8):
            _, vel, eps, sig = bar.fields(x, tau * TS, softening=soft)
            k = np.trapezoid(0.5 * RHO * vel**2, x)
            u = np.trapezoid(0.5 * sig * eps, x)
            en = bar.energies(tau * TS, softening=soft)
            assert k == pytest.approx(en["kinetic"], rel=1e-4)
            assert u == pytest.approx(en["elastic"], rel=1e-4)


@pytest.mark.parametrize("soft", [False, True])
def test_displacement_continuity(bar, soft):
    """u is continuous everywhere in (a) and everywhere except x = 0 in (b), where it jumps by the opening."""
    x = np.linspace(-L, L, 20001)  # includes x = 0
    dx = x[1] - x[0]
    for tau in (0.5, 1.0, 1.5, 2.0):
        t = tau * TS
        u, vel, eps, _ = bar.fields(x, t, softening=soft)
        jumps = np.abs(np.diff(u))
        # the largest slope anywhere is 2v/c_e; away from a jump |du| <= 2 v/c_e dx
        bound = 2 * V / C * dx * (1 + 1e-9)
        bad = np.flatnonzero(jumps > bound)
        if soft and tau > 1:
            i0 = np.flatnonzero(x == 0)[0]
            assert set(bad) <= {i0 - 1, i0}  # the two intervals touching the centre (u(0) = 0)
            assert u[i0 + 1] - u[i0 - 1] == pytest.approx(bar.opening(t), abs=4 * V / C * dx)
        else:
            assert bad.size == 0
        assert u[0] == pytest.approx(-V * t, rel=1e-12) and u[-1] == pytest.approx(V * t, rel=1e-12)


@pytest.mark.parametrize("t", [-1e-9, -1.0, 2.001 * TS, 3 * TS, float("nan")])
def test_outside_window_raises(bar, t):
    with pytest.raises(ValueError, match="window"):
        bar.fields([0.0], t)
    with pytest.raises(ValueError):
        bar.opening(t)
    with pytest.raises(ValueError):
        bar.energies(t)


def test_window_edges_accepted(bar):
    for t in (0.0, bar.t_end):
        bar.fields([0.0], t)
        bar.energies(t)
