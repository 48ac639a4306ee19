"""Isotropic linear elasticity in plain Python: the one place the moduli and the P-wave speed are computed.

The config layer (derived quantities, the checks of physical scales) and the constitutive models use these two
functions, so M and c_e are the same number everywhere. Units: MPa, tonne/mm^3, mm/s.

Plain floats only: with finite but extreme inputs a result may overflow to ``inf`` or vanish, and a division may
raise :class:`ArithmeticError`; callers that take unchecked input (``tlsph.config``) guard for both.
"""

from __future__ import annotations

import math


def elastic_constants(young: float, poisson: float) -> tuple[float, float, float]:
    """Lame's lambda, mu and the constrained (P-wave) modulus M = lambda + 2 mu = E(1-nu)/((1+nu)(1-2nu)) [MPa]."""
    lam = young * poisson / ((1 + poisson) * (1 - 2 * poisson))
    mu = young / (2 * (1 + poisson))
    return lam, mu, lam + 2 * mu


def wave_speed(M: float, rho: float) -> float:
    """P-wave speed of uniaxial strain, c_e = sqrt(M/rho) [mm/s] (M in MPa, rho in tonne/mm^3)."""
    return math.sqrt(M / rho)
