"""Rate equations of Total-Lagrangian SPH as compiled pair loops over the fixed CSR neighbour list.

One equation per function (PySPH's habit), each with its formula; all loops run in parallel over particles and
gather from their neighbours, so no two threads write the same entry. Notation of :mod:`tlsph.sph.neighbours`:
j is the real particle an entry refers to, S its reflection (image neighbours), V_j the reference volume.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from tlsph.kernels import w_and_dwdr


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


@nb.njit(cache=True, parallel=True)
def pair_forces(indptr, nbr, code, g, gbs, dX, V, P, F, u, x, v, omega, kind, dim, h, rho0, c0,
                av_alpha, av_beta, hg, modulus, f_s, f_v, f_h, mu_max):
    """Stress, artificial-viscosity and hourglass forces in one pass over the pairs (gather form).

    * Stress (momentum of Table 3-1 in the momentum-conserving adjoint form, see :func:`stress_forces`):
      f^s_i = sum_j V_i V_j (P_i g_ij - S P_j S g_j'i).
    * Monaghan artificial viscosity (Monaghan 1992; Randles & Libersky 1996), with the reference kernel gradient
      grad_i W_ij = dW/dr (X_i - X_j)/r and current pair vectors x_ij = x_i - x_j, v_ij = v_i - v_j: for
      approaching pairs (v_ij . x_ij < 0), mu_ij = h v_ij . x_ij / (|x_ij|^2 + 0.01 h^2) and
      Pi_ij = (-alpha c0 mu_ij + beta mu_ij^2) / rho0;  f^v_i = -sum_j m_i m_j Pi_ij grad_i W_ij (1 - w_i)(1 - w_j).
    * Hourglass (zero-energy mode) control after Ganzenmueller (2015): the pair's displacement that the mean
      linear field of its two particles does not predict, e_ij = (S u_j - u_i) - 1/2 (H_i + S H_j S) X_ij with
      H = F - I and X_ij = X_j' - X_i, is penalised by f^h_i = hg M sum_j V_i V_j W_ij e_ij / |X_ij|^2
      (1 - w_i)(1 - w_j). e_ij vanishes for every linear field (the patch test is kept), and e_ji = -e_ij, so the
      pair forces cancel (momentum is kept). The factor (1 - w_i)(1 - w_j) with w the damage makes both
      stabilisation forces fade with damage: nothing carries load across a fully damaged zone.
    ``mu_max[i]`` receives the largest |mu_ij| of particle i (for the time step).
    """
    n = indptr.shape[0] - 1
    use_av = av_alpha > 0.0 or av_beta > 0.0
    use_hg = hg > 0.0
    for i in nb.prange(n):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        q0 = 0.0
        q1 = 0.0
        q2 = 0.0
        h0 = 0.0
        h1 = 0.0
        h2 = 0.0
        mmax = 0.0
        fi = 1.0 - omega[i]
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            sy, sz = _signs(code[k])
            vj = V[j]
            b0 = gbs[k, 0]
            b1 = gbs[k, 1]
            b2 = gbs[k, 2]
            g0 = g[k, 0]
            g1 = g[k, 1]
            g2 = g[k, 2]
            s0 += vj * (P[i, 0, 0] * g0 + P[i, 0, 1] * g1 + P[i, 0, 2] * g2
                        - (P[j, 0, 0] * b0 + P[j, 0, 1] * b1 + P[j, 0, 2] * b2))
            s1 += vj * (P[i, 1, 0] * g0 + P[i, 1, 1] * g1 + P[i, 1, 2] * g2
                        - sy * (P[j, 1, 0] * b0 + P[j, 1, 1] * b1 + P[j, 1, 2] * b2))
            s2 += vj * (P[i, 2, 0] * g0 + P[i, 2, 1] * g1 + P[i, 2, 2] * g2
                        - sz * (P[j, 2, 0] * b0 + P[j, 2, 1] * b1 + P[j, 2, 2] * b2))
            if use_av or use_hg:
                fade = fi * (1.0 - omega[j])
                if fade <= 0.0:
                    continue
                X0 = dX[k, 0]
                X1 = dX[k, 1]
                X2 = dX[k, 2]
                r2 = X0 * X0 + X1 * X1 + X2 * X2
                r = np.sqrt(r2)
                w, dw = w_and_dwdr(kind, dim, r, h)
                if use_av:
                    # x_ij = x_i - x_j = -(X_ij + S x_j - x_i), v_ij likewise
                    xi0 = -(X0 + x[j, 0] - x[i, 0])
                    xi1 = -(X1 + sy * x[j, 1] - x[i, 1])
                    xi2 = -(X2 + sz * x[j, 2] - x[i, 2])
                    vi0 = v[i, 0] - v[j, 0]
                    vi1 = v[i, 1] - sy * v[j, 1]
                    vi2 = v[i, 2] - sz * v[j, 2]
                    vx = vi0 * xi0 + vi1 * xi1 + vi2 * xi2
                    if vx < 0.0:
                        mu = h * vx / (xi0 * xi0 + xi1 * xi1 + xi2 * xi2 + 0.01 * h * h)
                        if -mu > mmax:
                            mmax = -mu
                        pi_ij = (-av_alpha * c0 * mu + av_beta * mu * mu) / rho0
                        # grad_i W_ij = dW/dr (X_i - X_j)/r = -dw X_ij / r; m_i m_j = rho0^2 V_i V_j
                        c = -rho0 * rho0 * vj * pi_ij * fade * (-dw / r)
                        q0 += c * X0
                        q1 += c * X1
                        q2 += c * X2
                if use_hg:
                    e0 = u[j, 0] - u[i, 0]
                    e1 = sy * u[j, 1] - u[i, 1]
                    e2 = sz * u[j, 2] - u[i, 2]
                    # 1/2 (H_i + S H_j S) X_ij with H = F - I
                    for a in range(3):
                        sa = 1.0 if a == 0 else (sy if a == 1 else sz)
                        acc = 0.0
                        for bb in range(3):
                            sb = 1.0 if bb == 0 else (sy if bb == 1 else sz)
                            hi = F[i, a, bb] - (1.0 if a == bb else 0.0)
                            hj = sa * sb * (F[j, a, bb] - (1.0 if a == bb else 0.0))
                            xb = X0 if bb == 0 else (X1 if bb == 1 else X2)
                            acc += 0.5 * (hi + hj) * xb
                        if a == 0:
                            e0 -= acc
                        elif a == 1:
                            e1 -= acc
                        else:
                            e2 -= acc
                    c = hg * modulus * vj * w * fade / r2
                    h0 += c * e0
                    h1 += c * e1
                    h2 += c * e2
        vi = V[i]
        f_s[i, 0] = vi * s0
        f_s[i, 1] = vi * s1
        f_s[i, 2] = vi * s2
        f_v[i, 0] = vi * q0
        f_v[i, 1] = vi * q1
        f_v[i, 2] = vi * q2
        f_h[i, 0] = vi * h0
        f_h[i, 1] = vi * h1
        f_h[i, 2] = vi * h2
        mu_max[i] = mmax


@nb.njit(cache=True, parallel=True)
def xsph_velocity(indptr, nbr, code, dX, V, v, omega, kind, dim, h, eps, out):
    """XSPH velocity (Monaghan 1989): v_i + eps sum_j V_j (S v_j - v_i) W_ij (1 - w_i)(1 - w_j).

    In this Total-Lagrangian scheme it moves the particle positions only; F still comes from eq. (3-10) with
    the particle velocities, so XSPH changes the displayed displacement and the pair separations that the
    artificial viscosity sees, not the strain.
    """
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
            w, _ = w_and_dwdr(kind, dim, r, h)
            c = V[j] * w * fi * (1.0 - omega[j])
            a0 += c * (v[j, 0] - v[i, 0])
            a1 += c * (sy * v[j, 1] - v[i, 1])
            a2 += c * (sz * v[j, 2] - v[i, 2])
        out[i, 0] = v[i, 0] + eps * a0
        out[i, 1] = v[i, 1] + eps * a1
        out[i, 2] = v[i, 2] + eps * a2


@nb.njit(cache=True, parallel=True)
def hourglass_stiffness_bound(indptr, dX, V, nbr, kind, dim, h):
    """max_i sum_j V_j W_ij / |X_ij|^2: with it, 2 hg (M/rho0) times this bounds the largest eigenvalue of the
    hourglass operator (Gershgorin), so 2 / sqrt of that bounds the stable step it allows."""
    n = indptr.shape[0] - 1
    out = np.zeros(n)
    for i in nb.prange(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            r2 = dX[k, 0] ** 2 + dX[k, 1] ** 2 + dX[k, 2] ** 2
            w, _ = w_and_dwdr(kind, dim, np.sqrt(r2), h)
            s += V[nbr[k]] * w / r2
        out[i] = s
    return out.max()
