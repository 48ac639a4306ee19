"""Rate equations of Total-Lagrangian SPH as compiled pair loops over the fixed CSR neighbour list.

One equation per function (PySPH's habit), each with its formula; all loops run in parallel over particles and
gather from their neighbours, so no two threads write the same entry. Notation of :mod:`tlsph.sph.neighbours`:
j is the real particle an entry refers to, S its reflection (image neighbours; S = I for direct ones),
w_ij = V_j grad_i W_ij, b_i = sum_j w_ij, A_i the correction matrix, V_j the reference volume.

The kernels are compiled with floating-point contraction and reassociation (``FASTMATH``; no assumption that
values are finite, so a NaN still reaches the energy check): that lets LLVM fuse multiply-adds, which halves the
cost of a pair loop, at the price of round-off-level differences in summation order.
"""

from __future__ import annotations

from typing import NamedTuple

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.kernels import w_and_dwdr
from tlsph.sph.neighbours import FASTMATH


@nb.njit(cache=True, inline="always")
def _signs(c):
    sy = -1.0 if (c & 1) else 1.0
    sz = -1.0 if (c & 2) else 1.0
    return sy, sz


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _outer_add(G, d0, d1, d2, w0, w1, w2):
    """G + d (x) w for a 3x3 accumulator held as a 9-tuple (row-major): registers, not memory."""
    return (G[0] + d0 * w0, G[1] + d0 * w1, G[2] + d0 * w2,
            G[3] + d1 * w0, G[4] + d1 * w1, G[5] + d1 * w2,
            G[6] + d2 * w0, G[7] + d2 * w1, G[8] + d2 * w2)


class KernelParams(NamedTuple):
    """The kernel of a neighbour list: its code (:data:`tlsph.kernels.KERNELS`), dimension and h [mm]."""

    kind: int
    dim: int
    h: float


class StabParams(NamedTuple):
    """Parameters of :func:`stabilisation_forces` [mm, tonne/mm^3, mm/s, MPa]."""

    h: float
    rho0: float
    c0: float
    av_alpha: float
    av_beta: float
    hg: float
    modulus: float


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def deformation_gradient(pairs, u, F):
    """F_i = I + sum_j V_j (S u_j - u_i) (x) g_ij = I + (sum_j S u_j (x) w_ij - u_i (x) b_i) A_i^{-1}.

    This is eq. (3-10) of the paper, dF_i/dt = sum_j V_j (v_j - v_i) (x) g_ij (Vignjevic, Reveles & Campbell
    2006), integrated exactly by the central-difference scheme: since u^{n+1} = u^n + dt v^{n+1/2}, summing the
    rate over the steps gives this displacement form, which accumulates no round-off drift. With
    g_ij = A_i^{-T} grad_i W_ij, (d (x) A^{-T} w) = (d (x) w) A^{-1}: the correction is applied once per particle.
    Direct neighbours are summed apart from the images so that their loop carries no reflection. ``pairs`` is the
    :class:`~tlsph.sph.neighbours.Pairs` tuple.
    """
    # one attribute per statement, no tuple unpacking: numba's parallel backend copies arrays unpacked from a
    # tuple (numba 0.68; writes to them would be lost, and the copies cost a pass over the pairs)
    indptr = pairs.indptr
    isplit = pairs.isplit
    nbr = pairs.nbr
    code = pairs.code
    w = pairs.w
    b = pairs.b
    Ainv = pairs.Ainv
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        u0 = u[i, 0]
        u1 = u[i, 1]
        u2 = u[i, 2]
        # the -u_i (x) b_i term starts the sum
        G = (-u0 * b[i, 0], -u0 * b[i, 1], -u0 * b[i, 2], -u1 * b[i, 0], -u1 * b[i, 1], -u1 * b[i, 2],
             -u2 * b[i, 0], -u2 * b[i, 1], -u2 * b[i, 2])
        for k in range(indptr[i], isplit[i]):
            j = nbr[k]
            G = _outer_add(G, u[j, 0], u[j, 1], u[j, 2], w[k, 0], w[k, 1], w[k, 2])
        for k in range(isplit[i], indptr[i + 1]):
            j = nbr[k]
            sy, sz = _signs(code[k])
            G = _outer_add(G, u[j, 0], sy * u[j, 1], sz * u[j, 2], w[k, 0], w[k, 1], w[k, 2])
        for a in range(3):
            for c in range(3):
                F[i, a, c] = (1.0 if a == c else 0.0) + G[3 * a] * Ainv[i, 0, c] + G[3 * a + 1] * Ainv[i, 1, c] \
                    + G[3 * a + 2] * Ainv[i, 2, c]


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def corrected_stress(P, Ainv, Q):
    """Q_i = P_i A_i^{-T}: the stress with the particle's gradient correction folded in."""
    for i in nb.prange(P.shape[0]):
        for a in range(3):
            for c in range(3):
                Q[i, a, c] = P[i, a, 0] * Ainv[i, c, 0] + P[i, a, 1] * Ainv[i, c, 1] + P[i, a, 2] * Ainv[i, c, 2]


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _matvec(Q, j, w0, w1, w2):
    """Q_j w as a 3-tuple."""
    return (Q[j, 0, 0] * w0 + Q[j, 0, 1] * w1 + Q[j, 0, 2] * w2,
            Q[j, 1, 0] * w0 + Q[j, 1, 1] * w1 + Q[j, 1, 2] * w2,
            Q[j, 2, 0] * w0 + Q[j, 2, 1] * w1 + Q[j, 2, 2] * w2)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def stress_forces(pairs, V, Q, f):
    """f_i = sum_j V_i V_j (P_i g_ij - S P_j S g_j'i) = V_i (Q_i b_i + sum_j S Q_j S w_ij),  Q = P A^{-T}.

    Momentum of Table 3-1 in the form that conserves it with corrected gradients (g_ij != -g_ji, so the symmetric
    form of the table would not): the exact adjoint of :func:`deformation_gradient`, sum_i f_i . v_i =
    -sum_i V_i P_i : dF_i/dt, so the internal forces do exactly the work the stress does (energy), and the pair
    terms cancel in sum_i f_i (linear momentum). It is the "correction inside P_i" form of LAMMPS smd/tlsph.
    The second form follows from g_ij = A_i^{-T} grad_i W_ij and g_j'i = S A_j^{-T} S grad_j' W_j'i.
    """
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    isplit = pairs.isplit
    nbr = pairs.nbr
    code = pairs.code
    w = pairs.w
    b = pairs.b
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        a0, a1, a2 = _matvec(Q, i, b[i, 0], b[i, 1], b[i, 2])  # the Q_i b_i term
        for k in range(indptr[i], isplit[i]):
            q0, q1, q2 = _matvec(Q, nbr[k], w[k, 0], w[k, 1], w[k, 2])
            a0 += q0
            a1 += q1
            a2 += q2
        for k in range(isplit[i], indptr[i + 1]):
            sy, sz = _signs(code[k])
            q0, q1, q2 = _matvec(Q, nbr[k], w[k, 0], sy * w[k, 1], sz * w[k, 2])
            a0 += q0
            a1 += sy * q1
            a2 += sz * q2
        vi = V[i]
        f[i, 0] = vi * a0
        f[i, 1] = vi * a1
        f[i, 2] = vi * a2


@nb.njit(cache=True, parallel=True)
def stabilisation_weights(pairs, V, kp, kw, dwr):
    """Per-entry weights of the stabilisation terms: kw = V_j W_ij / |X_ij|^2 and dwr = V_j (dW/dr)(r) / r."""
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    nbr = pairs.nbr
    dX = pairs.dX
    kind = kp.kind
    dim = kp.dim
    h = kp.h
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for k in range(indptr[i], indptr[i + 1]):
            r2 = dX[k, 0] ** 2 + dX[k, 1] ** 2 + dX[k, 2] ** 2
            r = np.sqrt(r2)
            wv, dw = w_and_dwdr(kind, dim, r, h)
            kw[k] = V[nbr[k]] * wv / r2
            dwr[k] = V[nbr[k]] * dw / r


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def stabilisation_forces(pairs, kw, dwr, V, F, u, x, v, omega, sp, f_v, f_h, mu_max):
    """Monaghan artificial viscosity and hourglass control, faded by damage (one pass, gather form).

    * Artificial viscosity (Monaghan 1992; Randles & Libersky 1996), with the reference kernel gradient
      grad_i W_ij = dW/dr (X_i - X_j)/r and current pair vectors x_ij = x_i - x_j, v_ij = v_i - v_j: for
      approaching pairs (v_ij . x_ij < 0), mu_ij = h v_ij . x_ij / (|x_ij|^2 + 0.01 h^2) and
      Pi_ij = (-alpha c0 mu_ij + beta mu_ij^2) / rho0;  f^v_i = -sum_j m_i m_j Pi_ij grad_i W_ij (1 - w_i)(1 - w_j).
    * Hourglass (zero-energy mode) control after Ganzenmueller (2015): the pair's displacement that the mean
      linear field of its two particles does not predict, e_ij = (S u_j - u_i) - 1/2 (H_i + S H_j S) X_ij with
      H = F - I and X_ij = X_j' - X_i, is penalised by f^h_i = hg M sum_j V_i V_j W_ij e_ij / |X_ij|^2
      (1 - w_i)(1 - w_j). e_ij vanishes for every linear field (the patch test is kept) and e_ji = -e_ij, so the
      pair forces cancel (momentum is kept).
    The factor (1 - w_i)(1 - w_j), w the damage, makes both fade with damage: nothing carries load across a fully
    damaged zone. ``mu_max[i]`` receives the largest |mu_ij| of particle i (for the time step). ``sp`` is the
    :class:`StabParams` tuple (h, rho0, c0 = c_e, alpha, beta, hg, modulus = M).
    """
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    nbr = pairs.nbr
    code = pairs.code
    dX = pairs.dX
    h = sp.h
    rho0 = sp.rho0
    c0 = sp.c0
    av_alpha = sp.av_alpha
    av_beta = sp.av_beta
    hg = sp.hg
    modulus = sp.modulus
    n = indptr.shape[0] - 1
    use_av = av_alpha > 0.0 or av_beta > 0.0
    use_hg = hg > 0.0
    rho2 = rho0 * rho0
    for i in nb.prange(n):
        q0 = 0.0
        q1 = 0.0
        q2 = 0.0
        e0 = 0.0  # sum_j t_ij (S u_j - u_i - 1/2 S H_j S X_ij), t_ij = kw_ij (1 - w_j)
        e1 = 0.0
        e2 = 0.0
        s0 = 0.0  # sum_j t_ij X_ij (H_i is applied once at the end)
        s1 = 0.0
        s2 = 0.0
        mmax = 0.0
        fi = 1.0 - omega[i]
        if fi > 0.0:
            ui0 = u[i, 0]
            ui1 = u[i, 1]
            ui2 = u[i, 2]
            for k in range(indptr[i], indptr[i + 1]):
                j = nbr[k]
                fj = 1.0 - omega[j]
                if fj <= 0.0:
                    continue
                sy, sz = _signs(code[k])
                X0 = dX[k, 0]
                X1 = dX[k, 1]
                X2 = dX[k, 2]
                if use_av:
                    # x_ij = x_i - x_j' = -(X_ij + S x_j - x_i); v_ij = v_i - S v_j
                    xi0 = -(X0 + x[j, 0] - x[i, 0])
                    xi1 = -(X1 + sy * x[j, 1] - x[i, 1])
                    xi2 = -(X2 + sz * x[j, 2] - x[i, 2])
                    vx = (v[i, 0] - v[j, 0]) * xi0 + (v[i, 1] - sy * v[j, 1]) * xi1 + (v[i, 2] - sz * v[j, 2]) * xi2
                    if vx < 0.0:
                        mu = h * vx / (xi0 * xi0 + xi1 * xi1 + xi2 * xi2 + 0.01 * h * h)
                        if -mu > mmax:
                            mmax = -mu
                        pi_ij = (-av_alpha * c0 * mu + av_beta * mu * mu) / rho0
                        # f_i = -m_i m_j Pi grad_i W = rho0^2 V_i Pi (V_j dW/dr / r) X_ij
                        c = rho2 * pi_ij * fj * dwr[k]
                        q0 += c * X0
                        q1 += c * X1
                        q2 += c * X2
                if use_hg:
                    t = kw[k] * fj
                    # (S H_j S) X_ij, H = F - I: (S H S)_ab = s_a s_b H_ab
                    hx0 = (F[j, 0, 0] - 1.0) * X0 + sy * F[j, 0, 1] * X1 + sz * F[j, 0, 2] * X2
                    hx1 = sy * F[j, 1, 0] * X0 + (F[j, 1, 1] - 1.0) * X1 + sy * sz * F[j, 1, 2] * X2
                    hx2 = sz * F[j, 2, 0] * X0 + sy * sz * F[j, 2, 1] * X1 + (F[j, 2, 2] - 1.0) * X2
                    e0 += t * (u[j, 0] - ui0 - 0.5 * hx0)
                    e1 += t * (sy * u[j, 1] - ui1 - 0.5 * hx1)
                    e2 += t * (sz * u[j, 2] - ui2 - 0.5 * hx2)
                    s0 += t * X0
                    s1 += t * X1
                    s2 += t * X2
        vi = V[i]
        f_v[i, 0] = vi * fi * q0
        f_v[i, 1] = vi * fi * q1
        f_v[i, 2] = vi * fi * q2
        if use_hg and fi > 0.0:
            c = hg * modulus * vi * fi
            f_h[i, 0] = c * (e0 - 0.5 * ((F[i, 0, 0] - 1.0) * s0 + F[i, 0, 1] * s1 + F[i, 0, 2] * s2))
            f_h[i, 1] = c * (e1 - 0.5 * (F[i, 1, 0] * s0 + (F[i, 1, 1] - 1.0) * s1 + F[i, 1, 2] * s2))
            f_h[i, 2] = c * (e2 - 0.5 * (F[i, 2, 0] * s0 + F[i, 2, 1] * s1 + (F[i, 2, 2] - 1.0) * s2))
        else:
            f_h[i, 0] = 0.0
            f_h[i, 1] = 0.0
            f_h[i, 2] = 0.0
        mu_max[i] = mmax


@nb.njit(cache=True, parallel=True)
def divergence(indptr, nbr, code, w, Ainv, P, out):
    """Corrected SPH divergence of a tensor field, (div P)_i = sum_j V_j (S P_j S - P_i) g_ij (tests, diagnostics)."""
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for a in range(3):
            out[i, a] = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            sy, sz = _signs(code[k])
            s = (1.0, sy, sz)
            g = (Ainv[i, 0, 0] * w[k, 0] + Ainv[i, 1, 0] * w[k, 1] + Ainv[i, 2, 0] * w[k, 2],
                 Ainv[i, 0, 1] * w[k, 0] + Ainv[i, 1, 1] * w[k, 1] + Ainv[i, 2, 1] * w[k, 2],
                 Ainv[i, 0, 2] * w[k, 0] + Ainv[i, 1, 2] * w[k, 1] + Ainv[i, 2, 2] * w[k, 2])
            for a in range(3):
                acc = 0.0
                for c in range(3):
                    acc += (s[a] * s[c] * P[j, a, c] - P[i, a, c]) * g[c]
                out[i, a] += acc


@nb.njit(cache=True, parallel=True)
def xsph_velocity(pairs, V, v, omega, kp, eps, out):
    """XSPH velocity (Monaghan 1989): v_i + eps sum_j V_j (S v_j - v_i) W_ij (1 - w_i)(1 - w_j).

    In this Total-Lagrangian scheme it moves the particle positions only; F still comes from eq. (3-10) with
    the particle velocities, so XSPH changes the displayed displacement and the pair separations that the
    artificial viscosity sees, not the strain. ``kp`` is the :class:`KernelParams` tuple.
    """
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    nbr = pairs.nbr
    code = pairs.code
    dX = pairs.dX
    kind = kp.kind
    dim = kp.dim
    h = kp.h
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        fi = 1.0 - omega[i]
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            sy, sz = _signs(code[k])
            r = np.sqrt(dX[k, 0] ** 2 + dX[k, 1] ** 2 + dX[k, 2] ** 2)
            wv, _ = w_and_dwdr(kind, dim, r, h)
            c = V[j] * wv * fi * (1.0 - omega[j])
            a0 += c * (v[j, 0] - v[i, 0])
            a1 += c * (sy * v[j, 1] - v[i, 1])
            a2 += c * (sz * v[j, 2] - v[i, 2])
        out[i, 0] = v[i, 0] + eps * a0
        out[i, 1] = v[i, 1] + eps * a1
        out[i, 2] = v[i, 2] + eps * a2


@nb.njit(cache=True, parallel=True)
def hourglass_stiffness_bound(indptr, kw):
    """max_i sum_j V_j W_ij / |X_ij|^2 (= sum of ``kw``): 2 hg (M/rho0) times this bounds the largest eigenvalue
    of the hourglass operator (Gershgorin), so 2 / sqrt of that bounds the stable step it allows."""
    n = indptr.shape[0] - 1
    out = np.zeros(n)
    for i in nb.prange(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += kw[k]
        out[i] = s
    return out.max()
