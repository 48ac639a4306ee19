"""Kirsch's hole in an infinite plate and Heywood's finite-width factor (tlsph.problem.kirsch): the hole's edge
values, a traction-free hole, the far field, equilibrium of the Cartesian field, and the ligament profile. The FE
comparison of the finite-width ligament profile is in tests/test_fe_static.py."""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.problem.kirsch import heywood_kt, kirsch_polar, kirsch_stress, ligament_coefficients, ligament_stress

A, S = 10.0, 7.0


def test_hole_edge_values():
    """sigma_tt = 3 S at theta = 0 (sigma_yy at (a, 0)) and -S at theta = pi/2 (sigma_xx at (0, a))."""
    sxx, syy, sxy = kirsch_stress(A, 0.0, A, S)
    assert syy == pytest.approx(3 * S) and sxx == pytest.approx(0.0, abs=1e-12) and sxy == pytest.approx(0.0, abs=1e-12)
    sxx, syy, sxy = kirsch_stress(0.0, A, A, S)
    assert sxx == pytest.approx(-S) and syy == pytest.approx(0.0, abs=1e-12)
    assert kirsch_stress(-A, 0.0, A, S)[1] == pytest.approx(3 * S)  # symmetric about x = 0


def test_hole_is_traction_free():
    th = np.linspace(-np.pi, np.pi, 73)
    srr, stt, srt = kirsch_polar(A, th, A, S)
    np.testing.assert_allclose(srr, 0.0, atol=1e-12 * S)
    np.testing.assert_allclose(srt, 0.0, atol=1e-12 * S)
    np.testing.assert_allclose(stt, S * (1 + 2 * np.cos(2 * th)), rtol=1e-12, atol=1e-12 * S)
    # the same in Cartesian components: sigma n = 0 with n the hole's normal
    x, y = A * np.cos(th), A * np.sin(th)
    sxx, syy, sxy = kirsch_stress(x, y, A, S)
    np.testing.assert_allclose(sxx * np.cos(th) + sxy * np.sin(th), 0.0, atol=1e-12 * S)
    np.testing.assert_allclose(sxy * np.cos(th) + syy * np.sin(th), 0.0, atol=1e-12 * S)


def test_far_field_is_the_remote_tension():
    th = np.linspace(0, 2 * np.pi, 17)
    r = 1e5 * A
    sxx, syy, sxy = kirsch_stress(r * np.cos(th), r * np.sin(th), A, S)
    np.testing.assert_allclose(syy, S, rtol=1e-9)
    np.testing.assert_allclose(sxx, 0.0, atol=1e-9 * S)
    np.testing.assert_allclose(sxy, 0.0, atol=1e-9 * S)


def test_cartesian_field_is_in_equilibrium():
    """d sxx/dx + d sxy/dy = 0 and d sxy/dx + d syy/dy = 0 (central differences at points off the hole): the
    rotation of the polar components to Cartesian ones is right."""
    rng = np.random.default_rng(0)
    r, t = rng.uniform(1.2 * A, 5 * A, 40), rng.uniform(0, 2 * np.pi, 40)
    x, y, h = r * np.cos(t), r * np.sin(t), 1e-4 * A

    def d(dx, dy):
        return (np.array(kirsch_stress(x + dx, y + dy, A, S)) - np.array(kirsch_stress(x - dx, y - dy, A, S))) / (2 * h)

    ddx, ddy = d(h, 0), d(0, h)
    np.testing.assert_allclose(ddx[0] + ddy[2], 0.0, atol=1e-6 * S / A)
    np.testing.assert_allclose(ddx[2] + ddy[1], 0.0, atol=1e-6 * S / A)


def test_inside_the_hole_is_nan():
    assert np.all(np.isnan(kirsch_stress(0.5 * A, 0.0, A, S)))
    assert np.isnan(ligament_stress(0.5 * A, A, S))


def test_heywood_values():
    """d/W = 0.1: K_tn = 2 + 0.9^3 = 2.729, K_t,gross = 2.729 / 0.9 = 3.032 (the issue's "about 3.03"); d/W = 0
    is Kirsch's 3."""
    k = heywood_kt(0.1)
    assert k.net == pytest.approx(2.729, abs=1e-12) and k.gross == pytest.approx(3.0322222, abs=1e-6)
    assert round(k.gross, 2) == 3.03
    assert heywood_kt(0.0) == (3.0, 3.0)
    assert heywood_kt(0.5).net == pytest.approx(2.125) and heywood_kt(0.5).gross == pytest.approx(4.25)
    for bad in (-0.1, 1.0, 2.0):
        with pytest.raises(ValueError, match="narrower"):
            heywood_kt(bad)


def test_ligament_profile():
    """Infinite plate: Kirsch's sigma_yy(x, 0) = S (1 + a^2/(2x^2) + 3a^4/(2x^4)). Finite strip: Heywood's value at
    the hole's edge, the remote load carried by the ligament (integral over a <= x <= W/2 equals S W/2), and
    Kirsch's profile back as W grows."""
    x = np.linspace(A, 20 * A, 400)
    np.testing.assert_allclose(ligament_stress(x, A, S), kirsch_stress(x, 0 * x, A, S)[1], rtol=1e-12)
    np.testing.assert_allclose(ligament_stress(x, A, S), S * (1 + A**2 / (2 * x**2) + 1.5 * A**4 / x**4), rtol=1e-12)
    W = 200.0
    assert ligament_stress(A, A, S, W) == pytest.approx(heywood_kt(2 * A / W).gross * S, rel=1e-12)
    xl = np.linspace(A, W / 2, 20001)
    force = np.trapezoid(ligament_stress(xl, A, S, W), xl)
    assert force == pytest.approx(S * W / 2, rel=1e-7)
    c0, c1 = ligament_coefficients(A, W)
    assert c0 == pytest.approx(1.00413, abs=1e-5) and c1 == pytest.approx(1.01405, abs=1e-5)
    assert ligament_coefficients(A) == (1.0, 1.0)
    np.testing.assert_allclose(ligament_stress(x, A, S, 1e6 * A), ligament_stress(x, A, S), rtol=1e-5)
    with pytest.raises(ValueError, match="width"):
        ligament_stress(x, A, S, 1.5 * A)
    with pytest.raises(ValueError, match="radius"):
        kirsch_stress(1.0, 1.0, 0.0, S)
