"""Diagnostics of an SPH state: kernel (Shepard) smoothing and the energy in particle-scale oscillation.

The particle-scale part of a field is what its kernel average does not carry: delta f_i = f_i - fbar_i with
fbar_i = sum_j V_j W_ij f_j / sum_j V_j W_ij (the particle itself included, images with their reflection).
Zero-energy (hourglass) modes live there: a growing odd-even pattern shows as growing energy in delta v.

A helper of the tests (the long 3D stability run), not of the package: no run or study reads it.
"""

from __future__ import annotations

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.sph.kernels import w_and_dwdr
from tlsph.sph.neighbours import VW


@nb.njit(cache=True, parallel=True)
def shepard(pairs, V, f, w0, out):
    """Shepard-normalised kernel average of a vector field f (n, 3); ``w0`` = W(0, h)."""
    indptr = pairs.indptr  # one attribute per statement (see tlsph.sph.equations.deformation_gradient)
    nbr = pairs.nbr
    code = pairs.code
    geo = pairs.geo
    T = pairs.table
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        s = V[i] * w0
        a0 = s * f[i, 0]
        a1 = s * f[i, 1]
        a2 = s * f[i, 2]
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            c = code[k]
            sy = -1.0 if (c & 1) else 1.0
            sz = -1.0 if (c & 2) else 1.0
            vw = T[geo[k], VW]  # V_j W_ij
            s += vw
            a0 += vw * f[j, 0]
            a1 += vw * sy * f[j, 1]
            a2 += vw * sz * f[j, 2]
        out[i, 0] = a0 / s
        out[i, 1] = a1 / s
        out[i, 2] = a2 / s


def particle_scale_energy(model, v) -> float:
    """Energy of the particle-scale velocity, sum_i m_i |v_i - vbar_i|^2 over the free particles [mJ].

    Twice its kinetic energy: by equipartition the estimate of the whole (kinetic + potential) energy of the
    particle-scale motion.
    """
    nb_ = model.nb
    vbar = np.empty_like(v)
    w0, _ = w_and_dwdr(nb_.kernel, nb_.dim, 0.0, nb_.h)
    shepard(nb_.pairs, model.V, np.ascontiguousarray(v), w0, vbar)
    dv = (v - vbar) * model.free
    return float(np.sum(model.mass[:, None] * dv * dv))
