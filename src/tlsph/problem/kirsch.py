"""Kirsch's solution of a circular hole in a plate under uniaxial tension, and Heywood's finite-width correction:
the analytic side of the ``plate-hole`` cases.

**Kirsch (1898).** A circular hole of radius a in an infinite plate (plane stress or plane strain: the in-plane
stress does not depend on the elastic constants), remote uniaxial tension S along y. In polar coordinates (r, theta)
about the hole's centre, theta measured from the x axis (so theta = 0 is the ligament, across the load),

    sigma_rr = S/2 (1 - a^2/r^2) - S/2 (1 - 4 a^2/r^2 + 3 a^4/r^4) cos 2 theta
    sigma_tt = S/2 (1 + a^2/r^2) + S/2 (1 + 3 a^4/r^4) cos 2 theta
    sigma_rt = S/2 (1 + 2 a^2/r^2 - 3 a^4/r^4) sin 2 theta

(Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed., 1970, sect. 35, with the load turned from x to y: theta ->
theta - pi/2 flips the sign of the cos 2 theta and sin 2 theta terms). On the hole sigma_rr = sigma_rt = 0 and
sigma_tt = S (1 + 2 cos 2 theta): 3 S at theta = 0 (the points (+-a, 0)), -S at theta = pi/2 (the points (0, +-a));
far from it the stress tends to sigma_yy = S. Along the ligament y = 0, x >= a:

    sigma_yy(x, 0) = S (1 + a^2 / (2 x^2) + 3 a^4 / (2 x^4)).

**Finite width (Heywood 1952).** A hole of diameter d in a strip of width W under the gross remote stress S has a
net-section stress concentration K_tn = sigma_max / S_net = 2 + (1 - d/W)^3 with S_net = S W / (W - d), so the
gross factor is K_t,gross = sigma_max / S = K_tn / (1 - d/W). At d/W = 0.1: K_tn = 2.729, K_t,gross = 3.032 (the
issue's "about 3.03"; the P2 solution of tlsph.fe.static gives 3.036 for a strip 3 W long, tests/test_fe_static.py).
Heywood, *Designing by Photoelasticity* (1952); Pilkey & Pilkey, *Peterson's Stress Concentration Factors*, 3rd ed.
(2008), ch. 4 (holes in finite-width plates).

:func:`ligament_stress` with a width W is an **approximation** of the finite strip's ligament stress: Kirsch's
profile with its constant and its perturbation term rescaled, sigma_yy = S (c0 + c1 g(x)), g = a^2/(2 x^2) +
3 a^4/(2 x^4), so that (i) the hole-edge value is Heywood's K_t,gross S and (ii) the ligament a <= x <= W/2 carries
the remote load, integral(sigma_yy dx) = S W/2 (the force balance of a half-strip; without it the scaled profile
would not be a stress of the strip). At d/W = 0.1, c0 = 1.004 and c1 = 1.014 (Kirsch: 1 and 1). Against a fine
P2 solution of the quarter strip (W = 200, length 600, d = 20, plane stress; tlsph.fe.static, K_t = 3.036 there,
0.12 % above Heywood) it is within 0.45 % of the FE stress for a <= x <= 0.8 W/2 (plain Kirsch: 1.2 %, most of it
at the hole's edge), but it cannot follow the dip of the stress towards the strip's free edge: at x = 0.9 W/2 it
is 1.0 % high, at x = W/2 (FE 0.986 S) 2.4 % high -- use the FE solution where that part matters.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

ON_HOLE = 1.0 - 1e-12
"""A point at r >= a ON_HOLE is in the plate: one on the hole's edge given in Cartesian coordinates may come out
of the square root a rounding error inside it."""


class HeywoodKt(NamedTuple):
    """Heywood's stress concentration factors of a hole in a strip: ``net`` (over the net-section stress) and
    ``gross`` (over the remote stress)."""

    net: float
    gross: float


def heywood_kt(d_over_w: float) -> HeywoodKt:
    """Heywood's K_tn = 2 + (1 - d/W)^3 and K_t,gross = K_tn / (1 - d/W) for a hole of diameter d in a strip of
    width W under uniaxial tension (see the module docstring). d/W = 0 gives Kirsch's 3 and 3."""
    r = float(d_over_w)
    if not 0.0 <= r < 1.0:
        raise ValueError(f"d/W = {d_over_w!r}: the hole must be narrower than the strip (0 <= d/W < 1)")
    net = 2.0 + (1.0 - r) ** 3
    return HeywoodKt(net, net / (1.0 - r))


def _check(a: float, S: float) -> None:
    if not (a > 0 and np.isfinite(a)):
        raise ValueError(f"hole radius {a!r}: must be a positive number [mm]")
    if not np.isfinite(S):
        raise ValueError(f"remote stress {S!r}: must be a finite number [MPa]")


def kirsch_polar(r, theta, a: float, S: float):
    """Kirsch's (sigma_rr, sigma_tt, sigma_rt) [MPa] at polar coordinates (r [mm], theta [rad] from the x axis)
    about the hole of radius a under remote tension S along y (module docstring). NaN inside the hole (r < a)."""
    _check(a, S)
    r = np.asarray(r, float)
    theta = np.asarray(theta, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        q2 = np.where(r >= a * ON_HOLE, (a / r) ** 2, np.nan)
    q4 = q2 * q2
    c, s = np.cos(2 * theta), np.sin(2 * theta)
    srr = 0.5 * S * (1 - q2) - 0.5 * S * (1 - 4 * q2 + 3 * q4) * c
    stt = 0.5 * S * (1 + q2) + 0.5 * S * (1 + 3 * q4) * c
    srt = 0.5 * S * (1 + 2 * q2 - 3 * q4) * s
    return srr, stt, srt


def kirsch_stress(x, y, a: float, S: float):
    """Kirsch's (sigma_xx, sigma_yy, sigma_xy) [MPa] at Cartesian points (x, y) [mm], the hole of radius a centred
    at the origin, remote tension S [MPa] along y: the polar components of :func:`kirsch_polar` rotated by theta,

        sigma_xx = s_rr cos^2 - 2 s_rt sin cos + s_tt sin^2,   sigma_yy = s_rr sin^2 + 2 s_rt sin cos + s_tt cos^2,
        sigma_xy = (s_rr - s_tt) sin cos + s_rt (cos^2 - sin^2).

    NaN inside the hole (r < a)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    r, t = np.hypot(x, y), np.arctan2(y, x)
    srr, stt, srt = kirsch_polar(r, t, a, S)
    c, s = np.cos(t), np.sin(t)
    sxx = srr * c * c - 2 * srt * s * c + stt * s * s
    syy = srr * s * s + 2 * srt * s * c + stt * c * c
    sxy = (srr - stt) * s * c + srt * (c * c - s * s)
    return sxx, syy, sxy


def ligament_coefficients(a: float, W: float | None = None) -> tuple[float, float]:
    """(c0, c1) of the ligament profile sigma_yy = S (c0 + c1 g(x)), g = a^2/(2 x^2) + 3 a^4/(2 x^4): Kirsch's
    (1, 1) without a width; with the strip's width W [mm], the pair that gives Heywood's hole-edge value
    c0 + 2 c1 = K_t,gross and the force balance c0 (b - a) + c1 G = b over the ligament a <= x <= b = W/2, where
    G = integral_a^b g dx = a/2 (1 - a/b) + a/2 (1 - a^3/b^3)."""
    _check(a, 1.0)
    if W is None:
        return 1.0, 1.0
    if not (W > 2 * a and np.isfinite(W)):
        raise ValueError(f"strip width {W!r}: must exceed the hole's diameter {2 * a!r} [mm]")
    kt = heywood_kt(2 * a / W).gross
    b = W / 2
    G = a / 2 * (1 - a / b) + a / 2 * (1 - (a / b) ** 3)
    c1 = (kt * (b - a) - b) / (2 * (b - a) - G)
    return kt - 2 * c1, c1


def ligament_stress(x, a: float, S: float, W: float | None = None):
    """sigma_yy [MPa] along the ligament y = 0 at x >= a [mm] (NaN for x < a): Kirsch's S (1 + a^2/(2 x^2) +
    3 a^4/(2 x^4)) in an infinite plate (W = None), or, in a strip of width W under the gross remote stress S,
    the rescaled profile of :func:`ligament_coefficients` -- an approximation with Heywood's hole-edge value and
    the ligament's force balance (accuracy: module docstring)."""
    c0, c1 = ligament_coefficients(a, W)
    _check(a, S)
    x = np.asarray(x, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        q2 = np.where(x >= a * ON_HOLE, (a / x) ** 2, np.nan)
    return S * (c0 + c1 * (q2 / 2 + 1.5 * q2 * q2))
