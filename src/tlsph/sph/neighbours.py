"""The fixed neighbour list of Total-Lagrangian SPH and its corrected kernel gradients.

Built once in the reference configuration with ``scipy.spatial.cKDTree`` and stored as CSR arrays over the real
particles (free and driven). A neighbour is either a real particle or an image of one across the symmetry planes
(see :func:`tlsph.geometry.symmetry_images`); an entry stores the index of the real particle it copies and a
sign code (bit 0: y reflected, bit 1: z reflected), so images cost no state of their own: an image moves, and
carries stress, as the mirror of its source (v' = S v, P' = S P S).

Corrected gradient (Randles & Libersky 1996; Vignjevic, Campbell & Libersky 2000). With
grad_i W_ij = dW/dr (X_i - X_j)/r the gradient of W(|X_i - X_j|, h) with respect to X_i, and

    A_i = sum_j V_j (X_j - X_i) (x) grad_i W_ij,
    g_ij = A_i^{-T} grad_i W_ij,

the estimate  grad f(X_i) = sum_j V_j (f_j - f_i) (x) g_ij  is exact for linear f at every particle, boundaries
included. (Sign convention: g_ij points from i towards j for a lone neighbour; F_i = I + sum_j V_j (u_j - u_i) (x)
g_ij, i.e. F_ab = d x_a / d X_b.) For the momentum equation each entry also stores the gradient the neighbour
uses towards i, gbs_ij = A_j^{-T} S (-grad_i W_ij), so that the image's term S P_j S g_{j'i} = S (P_j gbs_ij).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.spatial import cKDTree

from tlsph.geometry import Lattice, symmetry_images
from tlsph.kernels import KERNELS, w_and_dwdr

BYTES_PER_PAIR = 4 + 1 + 3 * 8 * 3  # index, sign code, dX, g, gbs


@dataclass
class Neighbours:
    indptr: np.ndarray  # (n + 1,) int64
    nbr: np.ndarray  # (pairs,) int32: the real particle an entry refers to
    code: np.ndarray  # (pairs,) int8: reflection bits (1: y, 2: z)
    dX: np.ndarray  # (pairs, 3): X_j' - X_i in the reference configuration
    g: np.ndarray  # (pairs, 3): corrected gradient g_ij
    gbs: np.ndarray  # (pairs, 3): A_j^{-T} S (-grad_i W_ij)
    A: np.ndarray  # (n, 3, 3): correction matrices (unused dimensions set to identity)
    h: float
    kernel: int
    dim: int
    n_ghost: int  # distinct images that are a neighbour of some particle

    @property
    def n_pairs(self) -> int:
        return int(self.nbr.shape[0])

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.indptr, self.nbr, self.code, self.dX, self.g, self.gbs))


def estimate_pairs(n: int, dim: int, lam: float) -> int:
    """Approximate number of directed pairs: particles times lattice points within 2h (for memory checks)."""
    r = 2 * lam
    per = {1: 2 * r, 2: np.pi * r * r, 3: 4 / 3 * np.pi * r**3}[dim]
    return int(n * per * 1.1) + n


@nb.njit(cache=True, parallel=True)
def _gradients(indptr, dX, kind, dim, h, gradw):
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for k in range(indptr[i], indptr[i + 1]):
            r = np.sqrt(dX[k, 0] ** 2 + dX[k, 1] ** 2 + dX[k, 2] ** 2)
            _, dw = w_and_dwdr(kind, dim, r, h)
            # grad_i W(|X_i - X_j|) = dW/dr (X_i - X_j)/r = -dW/dr dX/r
            for a in range(3):
                gradw[k, a] = -dw * dX[k, a] / r


@nb.njit(cache=True, parallel=True)
def _correction(indptr, dX, gradw, V, nbr, dim, A):
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for a in range(3):
            for b in range(3):
                A[i, a, b] = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            vj = V[nbr[k]]
            for a in range(3):
                for b in range(3):
                    A[i, a, b] += vj * dX[k, a] * gradw[k, b]
        for a in range(dim, 3):
            A[i, a, a] = 1.0


@nb.njit(cache=True, parallel=True)
def _corrected(indptr, nbr, code, gradw, AinvT, g, gbs):
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for k in range(indptr[i], indptr[i + 1]):
            j = nbr[k]
            c = code[k]
            sy = -1.0 if (c & 1) else 1.0
            sz = -1.0 if (c & 2) else 1.0
            m0 = -gradw[k, 0]
            m1 = -gradw[k, 1] * sy
            m2 = -gradw[k, 2] * sz
            for a in range(3):
                g[k, a] = AinvT[i, a, 0] * gradw[k, 0] + AinvT[i, a, 1] * gradw[k, 1] + AinvT[i, a, 2] * gradw[k, 2]
                gbs[k, a] = AinvT[j, a, 0] * m0 + AinvT[j, a, 1] * m1 + AinvT[j, a, 2] * m2


def build(lat: Lattice, h: float, kernel: str = "cubic", volume: np.ndarray | None = None,
          planes: str = "all") -> Neighbours:
    """Neighbour list, images across the symmetry ``planes`` and corrected gradients, support radius 2h."""
    n = lat.n
    radius = 2.0 * h
    Xg, src, sign = symmetry_images(lat, radius, planes)
    pts = np.concatenate([lat.X, Xg]) if len(Xg) else lat.X
    tree_all = cKDTree(pts)
    tree_real = cKDTree(lat.X)
    # pairs (i real, j any point) with 0 < r < 2h: W and its gradient vanish at r = 2h
    sdm = tree_real.sparse_distance_matrix(tree_all, radius, output_type="ndarray")
    i, j, r = sdm["i"].astype(np.int64), sdm["j"].astype(np.int64), sdm["v"]
    keep = (r > 0) & (r < radius * (1 - 1e-12))
    i, j = i[keep], j[keep]
    is_img = j >= n
    src_all = np.where(is_img, src[np.where(is_img, j - n, 0)] if len(src) else 0, j)
    code = np.zeros(len(j), np.int8)
    if len(Xg):
        sg = sign[np.where(is_img, j - n, 0)]
        code = np.where(is_img, (sg[:, 1] < 0).astype(np.int8) + 2 * (sg[:, 2] < 0).astype(np.int8), 0).astype(np.int8)
    order = np.lexsort((src_all, i))
    i, j, src_all, code = i[order], j[order], src_all[order], code[order]
    dX = pts[j] - lat.X[i]
    n_ghost = int(np.unique(j[j >= n]).size)
    del j, sdm
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(i, minlength=n), out=indptr[1:])
    nbr = src_all.astype(np.int32)
    V = np.full(n, lat.volume) if volume is None else np.asarray(volume, float)
    kind = KERNELS[kernel]
    gradw = np.empty_like(dX)
    _gradients(indptr, dX, kind, lat.dim, float(h), gradw)
    A = np.empty((n, 3, 3))
    _correction(indptr, dX, gradw, V, nbr, lat.dim, A)
    AinvT = np.ascontiguousarray(np.transpose(np.linalg.inv(A), (0, 2, 1)))
    g = np.empty_like(dX)
    gbs = np.empty_like(dX)
    _corrected(indptr, nbr, code, gradw, AinvT, g, gbs)
    return Neighbours(indptr, nbr, code, dX, g, gbs, A, float(h), kind, lat.dim, n_ghost)
