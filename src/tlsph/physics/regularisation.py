"""Nonlocal integral damage (Pijaudier-Cabot & Bazant 1987): the weights, their normalised sparse matrix, the
nonlocal equivalent strain, and the Y d(omega) check of the dissipated energy.

Only the variable that drives damage is nonlocal; the strain that sets the stress stays local. For points X_i
(FE: the element centres of the free bar, in reference coordinates) with volumes V_i,

    ebar_i = sum_j a_ij <eps_j>+,      a_ij = alpha(|X_i - X_j|) V_j / sum_k alpha(|X_i - X_k|) V_k,

<.>+ the tensile part (the driving strain of the tension-only default), so a constant field is kept and the weights
renormalise themselves where the support leaves the bar (at the loaded ends). The weight (eq. 3-2 of Vignjevic et
al. 2014 in 1D), with l the characteristic length:

* ``gauss``: alpha(r) = exp(-r^2 / (2 l^2)), l its standard deviation, kept for r <= c l (``truncation`` c,
  default 3, the cut-off inclusive);
* ``bell``: alpha(r) = (1 - r^2/R^2)^2 for r < R, R = sqrt(7) l, which has the same variance l^2 (Bazant & Jirasek
  2002).

The matrix is built once (CSR, O(n l / dx) entries) and applied each step by a compiled gather loop. When the
whole support of a point lies inside its own element (c l < dx, or R < dx) the matrix is the identity, a_ii = 1
exactly, and a nonlocal run is bit for bit the local one.

Units: lengths in mm, strains dimensionless, energy densities in mJ/mm^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.errors import InputError

WEIGHTS = ("gauss", "bell")
BELL_RADIUS = math.sqrt(7.0)  # R / l of the bell weight with variance l^2


@dataclass(frozen=True)
class NonlocalParams:
    """The nonlocal model of a material: characteristic length ``length`` [mm], ``weight`` (gauss or bell) and, for
    gauss, the cut-off ``truncation`` in units of l."""

    length: float
    weight: str = "gauss"
    truncation: float = 3.0

    def __post_init__(self):
        if not (self.length > 0 and math.isfinite(self.length)):
            raise InputError("material.nonlocal_length", self.length, "must be a finite number > 0 [mm]")
        if self.weight not in WEIGHTS:
            raise InputError("material.nonlocal_weight", self.weight, f"must be one of {', '.join(WEIGHTS)}")
        if not self.truncation > 0:
            raise InputError("material.nonlocal_truncation", self.truncation, "must be > 0")

    @property
    def radius(self) -> float:
        """Support radius [mm]: c l (gauss, inclusive) or R = sqrt(7) l (bell, exclusive)."""
        return self.truncation * self.length if self.weight == "gauss" else BELL_RADIUS * self.length

    def alpha(self, r) -> np.ndarray:
        """The unnormalised weight alpha(r), zero outside the support."""
        r = np.abs(np.asarray(r, dtype=float))
        if self.weight == "gauss":
            return np.where(r <= self.truncation * self.length, np.exp(-r * r / (2.0 * self.length**2)), 0.0)
        R = BELL_RADIUS * self.length
        return np.where(r < R, (1.0 - (r / R) ** 2) ** 2, 0.0)


class Weights(NamedTuple):
    """The normalised weights a_ij as CSR arrays (rows: points; a row sums to 1)."""

    indptr: np.ndarray  # (n + 1,) int64
    indices: np.ndarray  # (nnz,) int64
    data: np.ndarray  # (nnz,) float


def entry_count(n: int, reach: float) -> int:
    """The entries :func:`weights` makes for ``n`` points spaced evenly (the FE element centres), counted before
    it runs (the memory check): ``reach`` the support radius in spacings (radius / dx). Each point pairs with
    itself and with the k = floor(reach) points on each side that the bar has, so n (2k + 1) - k (k + 1) in all
    (the ends have fewer: counted exactly), n^2 when the support spans the bar (k >= n - 1). Counted inclusively
    (a point at exactly k dx counts; the bell weight's edge is exclusive, so it may hold 2 (n - k) fewer)."""
    n = int(n)
    k = min(n - 1, int(math.floor(max(0.0, float(reach)) * (1 + 1e-9))))
    return n * (2 * k + 1) - k * (k + 1)


def weights(X: np.ndarray, V: np.ndarray, p: NonlocalParams) -> Weights:
    """a_ij for points at ``X`` (n,) (sorted, reference coordinates) with volumes ``V`` (n,), over those points only
    (the free bar), each row normalised to 1."""
    X = np.asarray(X, dtype=float)
    V = np.asarray(V, dtype=float)
    n = len(X)
    lo = np.searchsorted(X, X - p.radius, side="left")
    hi = np.searchsorted(X, X + p.radius, side="right")
    counts = hi - lo
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(counts, out=indptr[1:])
    rows = np.repeat(np.arange(n), counts)
    cols = np.arange(indptr[-1]) - np.repeat(indptr[:-1], counts) + np.repeat(lo, counts)
    a = p.alpha(X[cols] - X[rows]) * V[cols]
    keep = a > 0
    if not keep.all():  # the searchsorted window may hold points exactly at an exclusive edge
        rows, cols, a = rows[keep], cols[keep], a[keep]
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    sums = np.add.reduceat(a, indptr[:-1]) if len(a) else np.zeros(n)
    data = a / np.repeat(sums, np.diff(indptr))
    return Weights(indptr, cols.astype(np.int64), data)


@nb.njit(cache=True, parallel=True)
def nonlocal_strain(w, eps, out):
    """ebar_i = sum_j a_ij max(eps_j, 0) (gather form; ``w`` the :class:`Weights` tuple)."""
    indptr = w.indptr  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    indices = w.indices
    data = w.data
    for i in nb.prange(out.shape[0]):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * max(eps[indices[k]], 0.0)
        out[i] = s


@nb.njit(cache=True, parallel=True)
def release_rate_work(eps, omega, Y_prev, omega_prev, dY, M, compression):
    """The damage dissipation density as the trapezoidal integral of Y d(omega), per point, in place.

    Y = 1/2 M eps^2 is the energy release rate of the secant law (sigma = (1 - omega) M eps) where damage acts
    (eps > 0, or always with compression damage), 0 elsewhere; dY += 1/2 (Y_prev + Y) (omega - omega_prev). The
    sum must agree with the ledger's stress work minus stored energy (a check, not the booking)."""
    for i in nb.prange(eps.shape[0]):
        e = eps[i]
        y = 0.5 * M * e * e if (compression or e > 0.0) else 0.0
        dY[i] += 0.5 * (Y_prev[i] + y) * (omega[i] - omega_prev[i])
        Y_prev[i] = y
        omega_prev[i] = omega[i]
