"""SPH kernels with support radius 2h, normalised in 1D, 2D and 3D, and their radial derivatives.

* Cubic B-spline (Monaghan & Lattanzio 1985), q = r/h:
  W = sigma_d [1 - 3/2 q^2 + 3/4 q^3] for q < 1, sigma_d/4 (2 - q)^3 for 1 <= q < 2, 0 beyond;
  sigma_1 = 2/(3h), sigma_2 = 10/(7 pi h^2), sigma_3 = 1/(pi h^3).
* Wendland C2 (Wendland 1995; Dehnen & Aly 2012), s = q/2 = r/(2h):
  W = alpha_d (1 - s)^4 (1 + 4 s) in 2D and 3D, alpha_d (1 - s)^3 (1 + 3 s) in 1D (the C2 function of 1D);
  alpha_1 = 5/(8h), alpha_2 = 7/(4 pi h^2), alpha_3 = 21/(16 pi h^3).

Both are evaluated in the reference configuration only (Total-Lagrangian SPH): W(|X_i - X_j|, h0).
``dwdr`` is dW/dr; the gradient with respect to X_i of W(|X_i - X_j|) is dwdr * (X_i - X_j) / r.
"""

from __future__ import annotations

import math

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

CUBIC = 0
WENDLAND = 1
KERNELS = {"cubic": CUBIC, "wendland": WENDLAND}


@nb.njit(cache=True, inline="always")
def norm_const(kind: int, dim: int, h: float) -> float:
    if kind == CUBIC:
        if dim == 1:
            return 2.0 / (3.0 * h)
        if dim == 2:
            return 10.0 / (7.0 * math.pi * h * h)
        return 1.0 / (math.pi * h * h * h)
    if dim == 1:
        return 5.0 / (8.0 * h)
    if dim == 2:
        return 7.0 / (4.0 * math.pi * h * h)
    return 21.0 / (16.0 * math.pi * h * h * h)


@nb.njit(cache=True, inline="always")
def w_and_dwdr(kind: int, dim: int, r: float, h: float):
    """Kernel value W(r, h) and its derivative dW/dr."""
    q = r / h
    if q >= 2.0:
        return 0.0, 0.0
    c = norm_const(kind, dim, h)
    if kind == CUBIC:
        if q < 1.0:
            w = c * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
            dw = c * (-3.0 * q + 2.25 * q * q) / h
        else:
            t = 2.0 - q
            w = c * 0.25 * t * t * t
            dw = -c * 0.75 * t * t / h
        return w, dw
    s = 0.5 * q
    t = 1.0 - s
    if dim == 1:
        w = c * t * t * t * (1.0 + 3.0 * s)
        # d/ds [(1-s)^3 (1+3s)] = -12 s (1-s)^2
        dw = c * (-12.0 * s * t * t) * 0.5 / h
    else:
        w = c * t * t * t * t * (1.0 + 4.0 * s)
        # d/ds [(1-s)^4 (1+4s)] = -20 s (1-s)^3
        dw = c * (-20.0 * s * t * t * t) * 0.5 / h
    return w, dw


@nb.njit(cache=True)
def _eval(kind, dim, r, h, w, dw):
    for i in range(r.shape[0]):
        w[i], dw[i] = w_and_dwdr(kind, dim, r[i], h)


def kernel(r, h: float, dim: int, kind: str = "cubic"):
    """(W, dW/dr) at distances ``r`` (array): a NumPy-facing wrapper for tests and plots."""
    r = np.ascontiguousarray(np.atleast_1d(r), dtype=float)
    w = np.empty_like(r)
    dw = np.empty_like(r)
    _eval(KERNELS[kind], dim, r, float(h), w, dw)
    return w, dw
