"""Rate equations of Total-Lagrangian SPH as compiled pair loops over the fixed CSR neighbour list.

One equation per function (PySPH's habit), each with its formula; all loops run in parallel over particles and
gather from their neighbours, so no two threads write the same entry. Notation of :mod:`tlsph.sph.neighbours`:
j is the real particle an entry refers to, S = diag(s_x, s_y, s_z) its reflection (image neighbours, from the
entry's sign code: :func:`_signs`; S = I for direct ones), w_ij = V_j grad_i W_ij, b_i = sum_j w_ij, A_i the
correction matrix, V_j the reference volume. An entry's
geometry (dX_ij, w_ij and the stabilisation weights) is row ``geo[k]`` of the small ``table``, which stays in the L1
cache: the loops stream 7 bytes per entry (neighbour, sign code, table row) and gather the neighbours' fields.

Three pair passes per step: :func:`deformation_gradient`, :func:`stress_forces` and
:func:`stabilisation_forces` (artificial viscosity and hourglass control in one branch-free loop that LLVM
vectorises, each term its own inline function with its formula, the neighbours' data read from one record per
particle). The first and the last are vectorised across entries by LLVM's loop vectoriser (four neighbours per
vector, their fields gathered one by one); the stress pass is written for the SLP vectoriser instead (one entry's
nine products per two vectors and a scalar, from consecutive memory: :func:`_stress_forces`). Measured on the
3D bar, one thread: the SLP form is 1.35x faster for the stress pass; for the stabilisation loop it was slower
(16.9 against 14.0 ms: the viscosity's per-pair scalars and division do not pack), and the hourglass term alone in
SLP form beside a viscosity loop kept as it is gained 3 % (less than two loops cost in complexity); for the
deformation gradient 11 % (with u padded to four components per step), about what flat indexing gave it. Neither
was kept. One pass for the stress and the stabilisation together was measured slower with the branched
stabilisation loop (some thirty accumulators and neighbour values, more than the 16 vector registers of an AVX2
core: it spills) and no faster with the vectorised one (3D bar, one and two threads), so the passes stay apart.
The pair loops read the neighbours' arrays and the table as flat row-major vectors (:func:`_flat`, views of the same
memory): entry j of a field of width w is at w j + c, a shift or an lea, where a 2-D array's row stride is a runtime
value and costs an integer multiply per gathered array and entry (flat: 10 % off the stabilisation pass, 8 % off the
deformation gradient, 2 % off the stress pass, same results to the bit, 3D bar, one thread).

The kernels are compiled with floating-point contraction and reassociation (``FASTMATH``; no assumption that
values are finite, so a NaN still reaches the energy check): that lets LLVM fuse multiply-adds, which halves the
cost of a pair loop, at the price of round-off-level differences in summation order.

Every image loop applies all three signs (planes on any axis: :func:`tlsph.body.geometry.plane_images`), the bar's
y and z reflections included; its x sign is then +1, and the bar's runs gave the same results to the bit as with the
loops that had no x sign (scripts/compare_runs.py on 2D and 3D runs with planes "all" and "lower", XSPH, lambda
3.25, both kernels): a product by +-1 is exact, and LLVM compiled the sums in the same order.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from tlsph._numba import slp_vectorised
from tlsph.sph.neighbours import DWR, DX, FASTMATH, KW, TABLE_COLUMNS, VW, W_GRAD


@intrinsic
def _bits(typingctx, x):
    """The IEEE-754 bit pattern of a float64 as an int64 (a bitcast: no instruction)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, b):
    """The float64 whose bit pattern is the int64 ``b`` (the inverse of :func:`_bits`)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen


@nb.njit(cache=True, inline="always")
def _signs(c):
    """The diagonal (s_x, s_y, s_z) of an entry's reflection S from its code (bit 0: y, bit 1: z, bit 2: x)."""
    sx = -1.0 if (c & 4) else 1.0
    sy = -1.0 if (c & 1) else 1.0
    sz = -1.0 if (c & 2) else 1.0
    return sx, sy, sz


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _outer_add(G, d0, d1, d2, w0, w1, w2):
    """G + d (x) w for a 3x3 accumulator held as a 9-tuple (row-major): registers, not memory."""
    return (G[0] + d0 * w0, G[1] + d0 * w1, G[2] + d0 * w2,
            G[3] + d1 * w0, G[4] + d1 * w1, G[5] + d1 * w2,
            G[6] + d2 * w0, G[7] + d2 * w1, G[8] + d2 * w2)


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
def _deformation_gradient(pairs, u, T, F):
    """The loop of :func:`deformation_gradient`; ``u`` and the table ``T`` flat (:func:`_flat`)."""
    # one attribute per statement, no tuple unpacking: numba's parallel backend copies arrays unpacked from a
    # tuple (numba 0.68; writes to them would be lost, and the copies cost a pass over the pairs)
    indptr = pairs.indptr
    isplit = pairs.isplit
    nbr = pairs.nbr
    code = pairs.code
    geo = pairs.geo
    b = pairs.b
    Ainv = pairs.Ainv
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        u0 = u[3 * i]
        u1 = u[3 * i + 1]
        u2 = u[3 * i + 2]
        # the -u_i (x) b_i term starts the sum
        G = (-u0 * b[i, 0], -u0 * b[i, 1], -u0 * b[i, 2], -u1 * b[i, 0], -u1 * b[i, 1], -u1 * b[i, 2],
             -u2 * b[i, 0], -u2 * b[i, 1], -u2 * b[i, 2])
        for k in range(indptr[i], isplit[i]):
            uj = 3 * nbr[k]
            w = TABLE_COLUMNS * geo[k] + W_GRAD
            G = _outer_add(G, u[uj], u[uj + 1], u[uj + 2], T[w], T[w + 1], T[w + 2])
        for k in range(isplit[i], indptr[i + 1]):
            uj = 3 * nbr[k]
            w = TABLE_COLUMNS * geo[k] + W_GRAD
            sx, sy, sz = _signs(code[k])
            G = _outer_add(G, sx * u[uj], sy * u[uj + 1], sz * u[uj + 2], T[w], T[w + 1], T[w + 2])
        for a in range(3):
            for c in range(3):
                F[i, a, c] = (1.0 if a == c else 0.0) + G[3 * a] * Ainv[i, 0, c] + G[3 * a + 1] * Ainv[i, 1, c] \
                    + G[3 * a + 2] * Ainv[i, 2, c]


def deformation_gradient(pairs, u, F):
    """F_i = I + sum_j V_j (S u_j - u_i) (x) g_ij = I + (sum_j S u_j (x) w_ij - u_i (x) b_i) A_i^{-1}.

    This is eq. (3-10) of the paper, dF_i/dt = sum_j V_j (v_j - v_i) (x) g_ij (Vignjevic, Reveles & Campbell
    2006), integrated exactly by the central-difference scheme: since u^{n+1} = u^n + dt v^{n+1/2}, summing the
    rate over the steps gives this displacement form, which accumulates no round-off drift. With
    g_ij = A_i^{-T} grad_i W_ij, (d (x) A^{-T} w) = (d (x) w) A^{-1}: the correction is applied once per particle.
    Direct neighbours are summed apart from the images so that their loop carries no reflection. ``pairs`` is the
    :class:`~tlsph.sph.neighbours.Pairs` tuple; ``u`` (n, 3), ``F`` (n, 3, 3) written.
    """
    _deformation_gradient(pairs, _flat(u), _flat(pairs.table), F)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def corrected_stress(P, Ainv, Q):
    """Q_i = P_i A_i^{-T}: the stress with the particle's gradient correction folded in."""
    for i in nb.prange(P.shape[0]):
        for a in range(3):
            for c in range(3):
                Q[i, a, c] = P[i, a, 0] * Ainv[i, c, 0] + P[i, a, 1] * Ainv[i, c, 1] + P[i, a, 2] * Ainv[i, c, 2]


# s_a s_b of the nine components (a, b) of S Q S, row-major, for each reflection code (bit 0: y, bit 1: z, bit 2: x;
# rows 0..3, the bar's codes, are those of the y and z reflections alone)
_SIGNS9 = np.array([np.outer(s, s).ravel() for s in
                    ([1.0 - 2.0 * ((c >> 2) & 1), 1.0 - 2.0 * (c & 1), 1.0 - 2.0 * ((c >> 1) & 1)] for c in range(8))])
# No entry of a neighbour list holds this index (a list of 2^32 - 1 particles cannot be built): see _stress_forces
_NO_ENTRY = 0xFFFFFFFF


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _stress_term(A, Q9, j, Wt, g, s):
    """The neighbour's term of the stress force, S Q_j S w_ij, added component by component:
    A_k += Q_j,k (w_ij)_b s_a s_b for k = 3a + b (row-major; the row sums are taken once per particle).

    ``Wt[g]`` is the entry's w_ij tiled three times (w, w, w), so that the nine products take consecutive
    components of both operands: the SLP vectoriser packs them into two 4-wide multiply-adds and one scalar one.
    ``s`` the nine signs s_a s_b (all 1 for direct neighbours: the products fold away); ``Q9`` and ``Wt`` flat.
    """
    qj = 9 * j
    wg = 9 * g
    return (A[0] + Q9[qj] * (Wt[wg] * s[0]), A[1] + Q9[qj + 1] * (Wt[wg + 1] * s[1]),
            A[2] + Q9[qj + 2] * (Wt[wg + 2] * s[2]), A[3] + Q9[qj + 3] * (Wt[wg + 3] * s[3]),
            A[4] + Q9[qj + 4] * (Wt[wg + 4] * s[4]), A[5] + Q9[qj + 5] * (Wt[wg + 5] * s[5]),
            A[6] + Q9[qj + 6] * (Wt[wg + 6] * s[6]), A[7] + Q9[qj + 7] * (Wt[wg + 7] * s[7]),
            A[8] + Q9[qj + 8] * (Wt[wg + 8] * s[8]))


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def _stress_forces(pairs, V, Q9, Wt, f):
    """The loops of :func:`stress_forces`, written for LLVM's SLP vectoriser (compiled with it on:
    :func:`tlsph._numba.slp_vectorised`).

    Each entry's nine products are packed into vector operations (consecutive components of Q_j and of the tiled
    gradient ``Wt``: two 4-wide loads of each, no gathers). LLVM's loop vectoriser would otherwise take the loop
    and vectorise it across entries, gathering each of the nine components of Q from four neighbours one by one:
    1.35x slower on the 3D bar (one and two threads). The test of an impossible entry (``_NO_ENTRY``) makes the
    loop's trip count unknown to the loop vectoriser, which leaves the loop to the SLP vectoriser; it costs a
    compare per entry.
    """
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    isplit = pairs.isplit
    nbr = pairs.nbr
    code = pairs.code
    geo = pairs.geo
    b = pairs.b
    n = indptr.shape[0] - 1
    one = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    for i in nb.prange(n):
        A = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for k in range(indptr[i], isplit[i]):
            j = nbr[k]
            if j == _NO_ENTRY:
                break
            A = _stress_term(A, Q9, j, Wt, geo[k], one)
        for k in range(isplit[i], indptr[i + 1]):
            j = nbr[k]
            if j == _NO_ENTRY:
                break
            c = code[k]
            s = (_SIGNS9[c, 0], _SIGNS9[c, 1], _SIGNS9[c, 2], _SIGNS9[c, 3], _SIGNS9[c, 4], _SIGNS9[c, 5],
                 _SIGNS9[c, 6], _SIGNS9[c, 7], _SIGNS9[c, 8])
            A = _stress_term(A, Q9, j, Wt, geo[k], s)
        # the Q_i b_i term
        qi = 9 * i
        a0 = Q9[qi] * b[i, 0] + Q9[qi + 1] * b[i, 1] + Q9[qi + 2] * b[i, 2]
        a1 = Q9[qi + 3] * b[i, 0] + Q9[qi + 4] * b[i, 1] + Q9[qi + 5] * b[i, 2]
        a2 = Q9[qi + 6] * b[i, 0] + Q9[qi + 7] * b[i, 1] + Q9[qi + 8] * b[i, 2]
        vi = V[i]
        f[i, 0] = vi * (a0 + (A[0] + A[1] + A[2]))
        f[i, 1] = vi * (a1 + (A[3] + A[4] + A[5]))
        f[i, 2] = vi * (a2 + (A[6] + A[7] + A[8]))


def stress_forces(pairs, V, Q, f):
    """f_i = sum_j V_i V_j (P_i g_ij - S P_j S g_j'i) = V_i (Q_i b_i + sum_j S Q_j S w_ij),  Q = P A^{-T}.

    Momentum of Table 3-1 in the form that conserves it with corrected gradients (g_ij != -g_ji, so the symmetric
    form of the table would not): the exact adjoint of :func:`deformation_gradient`, sum_i f_i . v_i =
    -sum_i V_i P_i : dF_i/dt, so the internal forces do exactly the work the stress does (energy), and the pair
    terms cancel in sum_i f_i (linear momentum). It is the "correction inside P_i" form of LAMMPS smd/tlsph.
    The second form follows from g_ij = A_i^{-T} grad_i W_ij and g_j'i = S A_j^{-T} S grad_j' W_j'i.
    ``Q`` (n, 3, 3) from :func:`corrected_stress`.
    """
    with slp_vectorised():
        _stress_forces(pairs, V, _flat(Q), _flat(pairs.wtile), f)


def _flat(a: np.ndarray) -> np.ndarray:
    """An array as one flat row-major vector, the same memory where it is C-contiguous (the pair kernels' view)."""
    return np.ascontiguousarray(a).reshape(-1)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _viscosity_term(h, h2, ac0, beta, vx, d0, d1, d2):
    """Monaghan's viscosity of a pair (Monaghan 1992): (rho0 Pi_ij, mu_ij), given v_ij . x_ij = ``vx`` and
    x_ij = d: mu_ij = h min(v_ij . x_ij, 0) / (|x_ij|^2 + 0.01 h^2) and rho0 Pi_ij = -alpha c0 mu_ij + beta mu_ij^2
    (``h2`` = 0.01 h^2, ``ac0`` = alpha c0). Separating pairs (vx >= 0) get mu = 0, so Pi = 0, without a branch,
    so that the row loop vectorises (see :func:`_stabilisation_row`)."""
    mu = h * min(vx, 0.0) / (d0 * d0 + d1 * d1 + d2 * d2 + h2)
    return -ac0 * mu + beta * mu * mu, mu


# The stabilisation pass reads its neighbours' data from one record per particle (:func:`neighbour_record`): u (3),
# v (3), the damage w, and H = F - I (9, row-major): 16 doubles, 128 bytes, two cache lines where the array is
# 64-byte aligned (:func:`record_array`). One record instead of four arrays (x, v, w, F) made the pass 4-10 % faster
# on the 3D bar: a neighbour's data is one address and two lines, and H is formed once per particle, not per pair.
REC_U, REC_V, REC_W, REC_H = 0, 3, 6, 7
REC_WIDTH = 16


def record_array(n: int) -> np.ndarray:
    """An (n, REC_WIDTH) float array whose rows start on 64-byte boundaries (a cache line)."""
    buf = np.zeros(n * REC_WIDTH + 8)
    first = (-buf.ctypes.data % 64) // 8
    return buf[first:first + n * REC_WIDTH].reshape(n, REC_WIDTH)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def neighbour_record(u, v, omega, F9, R):
    """R_i = (u_i, v_i, w_i, H_i = F_i - I): the data the stabilisation pass gathers from a neighbour (``F9``: F
    flat, nine per particle)."""
    for i in nb.prange(u.shape[0]):
        for a in range(3):
            R[i, REC_U + a] = u[i, a]
            R[i, REC_V + a] = v[i, a]
        R[i, REC_W] = omega[i]
        for a in range(9):
            R[i, REC_H + a] = F9[9 * i + a] - (1.0 if a % 4 == 0 else 0.0)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _hourglass_term(R, j, X0, X1, X2, sx, sy, sz, ui0, ui1, ui2):
    """The part of the pair's hourglass error e_ij that involves the neighbour: (S u_j - u_i) - 1/2 S H_j S X_ij,
    H = F - I (Ganzenmueller 2015); the particle's own -1/2 H_i X_ij is applied once per particle from
    sum_j t_ij X_ij. (S H S)_ab = s_a s_b H_ab; u_j and H_j from the record ``R`` (:func:`neighbour_record`)."""
    uj = REC_WIDTH * j + REC_U
    rj = REC_WIDTH * j + REC_H
    hx0 = R[rj] * X0 + sx * sy * R[rj + 1] * X1 + sx * sz * R[rj + 2] * X2
    hx1 = sx * sy * R[rj + 3] * X0 + R[rj + 4] * X1 + sy * sz * R[rj + 5] * X2
    hx2 = sx * sz * R[rj + 6] * X0 + sy * sz * R[rj + 7] * X1 + R[rj + 8] * X2
    return (sx * R[uj] - ui0 - 0.5 * hx0, sy * R[uj + 1] - ui1 - 0.5 * hx1, sz * R[uj + 2] - ui2 - 0.5 * hx2)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _entry(nbr, code, geo, T, k, images):
    """Entry k of a row: neighbour j, table row g, reflection signs (1 for direct entries, where ``images`` is
    False and the sign logic folds away) and X_ij = X_j' - X_i."""
    sx = 1.0
    sy = 1.0
    sz = 1.0
    if images:
        sx, sy, sz = _signs(code[k])
    g = geo[k]
    tg = TABLE_COLUMNS * g + DX
    return nbr[k], g, sx, sy, sz, T[tg], T[tg + 1], T[tg + 2]


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _viscosity_pair(R, x, T, j, g, sx, sy, sz, X0, X1, X2, xv):
    """The pair's viscous factor c_ij = rho0 Pi_ij (1 - w_j) dwr_ij (its force on i is c_ij X_ij, times rho0 V_i
    (1 - w_i)) and the bit pattern of its -mu_ij, 0 for a fully damaged neighbour (which sets no mu_max).
    ``xv`` = (x_i, v_i, h, 0.01 h^2, alpha c0, beta); x_ij = x_i - x_j' = -(X_ij + S x_j - x_i), v_ij = v_i - S v_j,
    v_j and w_j from the record ``R``, x_j from ``x``, or the record's u where ``x`` is None (no XSPH: x = u).
    f_i = -m_i m_j Pi_ij grad_i W_ij = rho0^2 V_i Pi_ij (V_j dW/dr / r) X_ij."""
    xi0, xi1, xi2, vi0, vi1, vi2, h, h2, ac0, beta = xv
    rj = REC_WIDTH * j
    if x is None:  # a compiled variant of its own (numba prunes the branch for a None argument)
        xj0 = R[rj + REC_U]
        xj1 = R[rj + REC_U + 1]
        xj2 = R[rj + REC_U + 2]
    else:
        xj0 = x[3 * j]
        xj1 = x[3 * j + 1]
        xj2 = x[3 * j + 2]
    d0 = -(X0 + sx * xj0 - xi0)
    d1 = -(X1 + sy * xj1 - xi1)
    d2 = -(X2 + sz * xj2 - xi2)
    vx = (vi0 - sx * R[rj + REC_V]) * d0 + (vi1 - sy * R[rj + REC_V + 1]) * d1 \
        + (vi2 - sz * R[rj + REC_V + 2]) * d2
    fj = 1.0 - R[rj + REC_W]
    pi, mu = _viscosity_term(h, h2, ac0, beta, vx, d0, d1, d2)
    return pi * fj * T[TABLE_COLUMNS * g + DWR], _bits(-mu if fj > 0.0 else 0.0)


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _hourglass_pair(R, T, j, g, sx, sy, sz, X0, X1, X2, ui):
    """The pair's hourglass weight t_ij = kw_ij (1 - w_j) (zero for a fully damaged neighbour: no branch needed)
    and the neighbour's part of its error, (S u_j - u_i) - 1/2 S H_j S X_ij (:func:`_hourglass_term`)."""
    d0, d1, d2 = _hourglass_term(R, j, X0, X1, X2, sx, sy, sz, ui[0], ui[1], ui[2])
    return T[TABLE_COLUMNS * g + KW] * (1.0 - R[REC_WIDTH * j + REC_W]), d0, d1, d2


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _stabilisation_row(nbr, code, geo, T, R, x, k0, k1, images, xv, ui, acc):
    """Entries k0..k1 of a row added to ``acc`` = (q (3), mu bits, e (3), s (3)): q += c_ij X_ij and the largest
    -mu (:func:`_viscosity_pair`), e += t_ij (S u_j - u_i - 1/2 S H_j S X_ij) and s += t_ij X_ij
    (:func:`_hourglass_pair`; H_i is applied once per particle, from s).

    Both terms are always summed (with one of them switched off its sum is exactly zero, or unused): loops
    specialised to viscosity only and hourglass only cost four more compiled copies of this loop, 20 s more of cold
    compilation of the SPH step (60.7 against 40.9 s), for runs that are not the default.

    The loop has no branch, and the largest -mu is an integer maximum of bit patterns (:func:`_bits`; -mu >= 0,
    and non-negative doubles order as their bit patterns do, so it is the same number): LLVM then vectorises the
    loop over the entries. A float maximum keeps it scalar (LLVM vectorises a float max reduction only where NaN is
    ruled out, and these kernels let NaN through). Viscosity and hourglass share one loop: they read the same
    entry, table row and record of the neighbour. On the 3D bar (lambda 1.3, one core) the viscosity loop alone
    took 14.3 ms per step with a branch on approach, 12.7 ms branch-free with a float maximum, 8.1 ms with the
    integer one; one loop for both terms was about 10 % faster than two."""
    q0, q1, q2, mb, e0, e1, e2, s0, s1, s2 = acc
    for k in range(k0, k1):
        j, g, sx, sy, sz, X0, X1, X2 = _entry(nbr, code, geo, T, k, images)
        c, b = _viscosity_pair(R, x, T, j, g, sx, sy, sz, X0, X1, X2, xv)
        mb = b if b > mb else mb
        q0 += c * X0
        q1 += c * X1
        q2 += c * X2
        t, d0, d1, d2 = _hourglass_pair(R, T, j, g, sx, sy, sz, X0, X1, X2, ui)
        e0 += t * d0
        e1 += t * d1
        e2 += t * d2
        s0 += t * X0
        s1 += t * X1
        s2 += t * X2
    return q0, q1, q2, mb, e0, e1, e2, s0, s1, s2


@nb.njit(cache=True, inline="always", fastmath=FASTMATH)
def _stabilisation_sums(nbr, code, geo, T, R, x, k0, k1, k2, xv, ui):
    """A row's sums (q, mu bits, e, s) of :func:`_stabilisation_row`: the direct entries k0..k1, then the images
    k1..k2 (called with images=False, the sign logic of the direct loop folds away)."""
    acc = (0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    acc = _stabilisation_row(nbr, code, geo, T, R, x, k0, k1, False, xv, ui, acc)
    return _stabilisation_row(nbr, code, geo, T, R, x, k1, k2, True, xv, ui, acc)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH)
def _stabilisation_forces(pairs, V, R, x, T, sp, f_v, f_h, mu_max):
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    isplit = pairs.isplit
    nbr = pairs.nbr
    code = pairs.code
    geo = pairs.geo
    h = sp.h
    rho0 = sp.rho0
    av_beta = sp.av_beta
    hg = sp.hg
    modulus = sp.modulus
    n = indptr.shape[0] - 1
    use_av = sp.av_alpha > 0.0 or av_beta > 0.0
    use_hg = hg > 0.0
    h2 = 0.01 * h * h
    ac0 = sp.av_alpha * sp.c0
    for i in nb.prange(n):
        # q = sum_j c_ij X_ij; mb: bits of the largest -mu; e = sum_j t_ij (S u_j - u_i - 1/2 S H_j S X_ij);
        # s = sum_j t_ij X_ij
        q0, q1, q2, mb, e0, e1, e2, s0, s1, s2 = (0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        ri = REC_WIDTH * i
        fi = 1.0 - R[ri + REC_W]
        if fi > 0.0:
            ui = (R[ri + REC_U], R[ri + REC_U + 1], R[ri + REC_U + 2])
            if x is None:
                xi = ui
            else:
                xi = (x[3 * i], x[3 * i + 1], x[3 * i + 2])
            xv = (xi[0], xi[1], xi[2], R[ri + REC_V], R[ri + REC_V + 1], R[ri + REC_V + 2], h, h2, ac0, av_beta)
            q0, q1, q2, mb, e0, e1, e2, s0, s1, s2 = _stabilisation_sums(nbr, code, geo, T, R, x, indptr[i],
                                                                         isplit[i], indptr[i + 1], xv, ui)
        vi = V[i]
        cv = vi * fi * rho0  # rho0^2 Pi_ij = rho0 (rho0 Pi_ij)
        f_v[i, 0] = cv * q0
        f_v[i, 1] = cv * q1
        f_v[i, 2] = cv * q2
        if use_hg and fi > 0.0:
            c = hg * modulus * vi * fi
            H = ri + REC_H
            f_h[i, 0] = c * (e0 - 0.5 * (R[H] * s0 + R[H + 1] * s1 + R[H + 2] * s2))
            f_h[i, 1] = c * (e1 - 0.5 * (R[H + 3] * s0 + R[H + 4] * s1 + R[H + 5] * s2))
            f_h[i, 2] = c * (e2 - 0.5 * (R[H + 6] * s0 + R[H + 7] * s1 + R[H + 8] * s2))
        else:
            f_h[i, 0] = 0.0
            f_h[i, 1] = 0.0
            f_h[i, 2] = 0.0
        mu_max[i] = _from_bits(mb) if use_av else 0.0  # (with alpha = beta = 0 the force is exactly 0)


def stabilisation_forces(pairs, V, F, u, x, v, omega, sp, f_v, f_h, mu_max, record=None):
    """Monaghan artificial viscosity and hourglass control, faded by damage (one pass, gather form).

    * Artificial viscosity (Monaghan 1992; Randles & Libersky 1996), with the reference kernel gradient
      grad_i W_ij = dW/dr (X_i - X_j)/r and current pair vectors x_ij = x_i - x_j', v_ij = v_i - S v_j: for
      approaching pairs (v_ij . x_ij < 0), mu_ij = h v_ij . x_ij / (|x_ij|^2 + 0.01 h^2) and
      Pi_ij = (-alpha c0 mu_ij + beta mu_ij^2) / rho0;  f^v_i = -sum_j m_i m_j Pi_ij grad_i W_ij (1 - w_i)(1 - w_j).
    * Hourglass (zero-energy mode) control after Ganzenmueller (2015): the pair's displacement that the mean
      linear field of its two particles does not predict, e_ij = (S u_j - u_i) - 1/2 (H_i + S H_j S) X_ij with
      H = F - I and X_ij = X_j' - X_i, is penalised by f^h_i = hg M sum_j V_i V_j W_ij e_ij / |X_ij|^2
      (1 - w_i)(1 - w_j). e_ij vanishes for every linear field (the patch test is kept) and e_ji = -e_ij, so the
      pair forces cancel (momentum is kept).
    The factor (1 - w_i)(1 - w_j), w the damage, makes both fade with damage: nothing carries load across a fully
    damaged zone. ``mu_max[i]`` receives the largest |mu_ij| of particle i over the pairs that interact (for the
    time step). ``sp`` is the :class:`StabParams` tuple (h, rho0, c0 = c_e, alpha, beta, hg, modulus = M); ``x`` the
    displacement of the current positions: without XSPH it is u, and the caller passes ``u`` itself (the same
    array), which the loop then reads from the record (a compiled variant of its own; the hourglass term reads u
    from the record in both; the two variants agree to round-off, not to the bit: LLVM orders their sums its own
    way). ``record``: scratch of :func:`record_array` (allocated when not given), filled by
    :func:`neighbour_record`.
    """
    R = record_array(len(u)) if record is None else record
    neighbour_record(u, v, omega, _flat(F), R)
    # without XSPH (x is u) the viscosity takes the neighbours' positions from the record, where the hourglass term
    # takes u: three gathered fields fewer per entry, 7 % off the pass (3D bar, one and two threads)
    _stabilisation_forces(pairs, V, _flat(R), None if x is u else _flat(x), _flat(pairs.table), sp, f_v, f_h,
                          mu_max)


@nb.njit(cache=True, parallel=True)
def divergence(pairs, P, out):
    """Corrected SPH divergence of a tensor field, (div P)_i = sum_j V_j (S P_j S - P_i) g_ij (tests, diagnostics)."""
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    nbr = pairs.nbr
    code = pairs.code
    geo = pairs.geo
    T = pairs.table
    Ainv = pairs.Ainv
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for a in range(3):
            out[i, a] = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            s = _signs(code[k])
            w = (T[geo[k], W_GRAD], T[geo[k], W_GRAD + 1], T[geo[k], W_GRAD + 2])
            g = (Ainv[i, 0, 0] * w[0] + Ainv[i, 1, 0] * w[1] + Ainv[i, 2, 0] * w[2],
                 Ainv[i, 0, 1] * w[0] + Ainv[i, 1, 1] * w[1] + Ainv[i, 2, 1] * w[2],
                 Ainv[i, 0, 2] * w[0] + Ainv[i, 1, 2] * w[1] + Ainv[i, 2, 2] * w[2])
            for a in range(3):
                acc = 0.0
                for c in range(3):
                    acc += (s[a] * s[c] * P[j, a, c] - P[i, a, c]) * g[c]
                out[i, a] += acc


@nb.njit(cache=True, parallel=True)
def xsph_velocity(pairs, v, omega, eps, out):
    """XSPH velocity (Monaghan 1989): v_i + eps sum_j V_j (S v_j - v_i) W_ij (1 - w_i)(1 - w_j).

    In this Total-Lagrangian scheme it moves the particle positions only; F still comes from eq. (3-10) with
    the particle velocities, so XSPH changes the displayed displacement and the pair separations that the
    artificial viscosity sees, not the strain.
    """
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    nbr = pairs.nbr
    code = pairs.code
    geo = pairs.geo
    T = pairs.table
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        fi = 1.0 - omega[i]
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            sx, sy, sz = _signs(code[k])
            c = T[geo[k], VW] * fi * (1.0 - omega[j])
            a0 += c * (sx * v[j, 0] - v[i, 0])
            a1 += c * (sy * v[j, 1] - v[i, 1])
            a2 += c * (sz * v[j, 2] - v[i, 2])
        out[i, 0] = v[i, 0] + eps * a0
        out[i, 1] = v[i, 1] + eps * a1
        out[i, 2] = v[i, 2] + eps * a2


@nb.njit(cache=True, parallel=True)
def hourglass_stiffness_bound(pairs):
    """max_i sum_j V_j W_ij / |X_ij|^2 (= sum of the entries' kw): 2 hg (M/rho0) times this bounds the largest
    eigenvalue of the hourglass operator (Gershgorin), so 2 / sqrt of that bounds the stable step it allows."""
    indptr = pairs.indptr  # one attribute per statement (see deformation_gradient)
    geo = pairs.geo
    T = pairs.table
    n = indptr.shape[0] - 1
    out = np.zeros(n)
    for i in nb.prange(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += T[geo[k], KW]
        out[i] = s
    return out.max() if n else 0.0
