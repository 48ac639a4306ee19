"""Rate equations of Total-Lagrangian SPH as compiled pair loops over the fixed CSR neighbour list.

One equation per function (PySPH's habit), each with its formula; all loops run in parallel over particles and
gather from their neighbours, so no two threads write the same entry. Notation of :mod:`tlsph.sph.neighbours`:
j is the real particle an entry refers to, S its reflection (image neighbours), V_j the reference volume.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _signs(c):
    sy = -1.0 if (c & 1) else 1.0
    sz = -1.0 if (c & 2) else 1.0
    return sy, sz


@nb.njit(cache=True, parallel=True)
def deformation_gradient(indptr, nbr, code, g, V, u, F):
    """F_i = I + sum_j V_j (S u_j - u_i) (x) g_ij.

    This is eq. (3-10) of the paper, dF_i/dt = sum_j V_j (v_j - v_i) (x) g_ij (Vignjevic, Reveles & Campbell
    2006), integrated exactly by the central-difference scheme: since u^{n+1} = u^n + dt v^{n+1/2}, summing the
    rate over the steps gives this displacement form, which accumulates no round-off drift.
    """
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        f00 = 1.0
        f01 = 0.0
        f02 = 0.0
        f10 = 0.0
        f11 = 1.0
        f12 = 0.0
        f20 = 0.0
        f21 = 0.0
        f22 = 1.0
        ui0 = u[i, 0]
        ui1 = u[i, 1]
        ui2 = u[i, 2]
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            sy, sz = _signs(code[k])
            vj = V[j]
            d0 = vj * (u[j, 0] - ui0)
            d1 = vj * (sy * u[j, 1] - ui1)
            d2 = vj * (sz * u[j, 2] - ui2)
            g0 = g[k, 0]
            g1 = g[k, 1]
            g2 = g[k, 2]
            f00 += d0 * g0
            f01 += d0 * g1
            f02 += d0 * g2
            f10 += d1 * g0
            f11 += d1 * g1
            f12 += d1 * g2
            f20 += d2 * g0
            f21 += d2 * g1
            f22 += d2 * g2
        F[i, 0, 0] = f00
        F[i, 0, 1] = f01
        F[i, 0, 2] = f02
        F[i, 1, 0] = f10
        F[i, 1, 1] = f11
        F[i, 1, 2] = f12
        F[i, 2, 0] = f20
        F[i, 2, 1] = f21
        F[i, 2, 2] = f22


@nb.njit(cache=True, parallel=True)
def stress_forces(indptr, nbr, code, g, gbs, V, P, f):
    """f_i = sum_j V_i V_j (P_i g_ij - S P_j S g_j'i)   (momentum, Table 3-1, in the form that conserves momentum).

    With corrected gradients g_ij != -g_ji, so the symmetric form of Table 3-1 would not conserve momentum. This
    form is the exact adjoint of :func:`deformation_gradient`: sum_i f_i . v_i = -sum_i V_i P_i : dF_i/dt, so the
    internal forces do exactly the work the stress does (energy), and the pair terms cancel in sum_i f_i
    (linear momentum). It is the "correction inside P_i" form of LAMMPS smd/tlsph.
    """
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        p00 = P[i, 0, 0]
        p01 = P[i, 0, 1]
        p02 = P[i, 0, 2]
        p10 = P[i, 1, 0]
        p11 = P[i, 1, 1]
        p12 = P[i, 1, 2]
        p20 = P[i, 2, 0]
        p21 = P[i, 2, 1]
        p22 = P[i, 2, 2]
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            sy, sz = _signs(code[k])
            vj = V[j]
            g0 = g[k, 0]
            g1 = g[k, 1]
            g2 = g[k, 2]
            b0 = gbs[k, 0]
            b1 = gbs[k, 1]
            b2 = gbs[k, 2]
            a0 += vj * (p00 * g0 + p01 * g1 + p02 * g2 - (P[j, 0, 0] * b0 + P[j, 0, 1] * b1 + P[j, 0, 2] * b2))
            a1 += vj * (p10 * g0 + p11 * g1 + p12 * g2 - sy * (P[j, 1, 0] * b0 + P[j, 1, 1] * b1 + P[j, 1, 2] * b2))
            a2 += vj * (p20 * g0 + p21 * g1 + p22 * g2 - sz * (P[j, 2, 0] * b0 + P[j, 2, 1] * b1 + P[j, 2, 2] * b2))
        vi = V[i]
        f[i, 0] = vi * a0
        f[i, 1] = vi * a1
        f[i, 2] = vi * a2


@nb.njit(cache=True, parallel=True)
def divergence(indptr, nbr, code, g, V, P, out):
    """Corrected SPH divergence of a tensor field, (div P)_i = sum_j V_j (S P_j S - P_i) g_ij (tests, diagnostics)."""
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for a in range(3):
            out[i, a] = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            sy, sz = _signs(code[k])
            s = (1.0, sy, sz)
            for a in range(3):
                acc = 0.0
                for b in range(3):
                    acc += (s[a] * s[b] * P[j, a, b] - P[i, a, b]) * g[k, b]
                out[i, a] += V[j] * acc
