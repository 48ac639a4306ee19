"""The fixed neighbour list of Total-Lagrangian SPH and its kernel gradients.

Built once in the reference configuration with ``scipy.spatial.cKDTree`` and stored as CSR arrays over the real
particles (free and driven). A neighbour is either a real particle or an image of one across the symmetry planes
(see :func:`tlsph.geometry.symmetry_images`); an entry stores the index of the real particle it copies and a
sign code (bit 0: y reflected, bit 1: z reflected), so images cost no state of their own: an image moves, and
carries stress, as the mirror of its source (v' = S v, P' = S P S). Within each row the direct neighbours come
first (``indptr[i] .. isplit[i]``), then the images (``isplit[i] .. indptr[i+1]``), so the common loop needs no
sign logic.

Corrected gradient (Randles & Libersky 1996; Vignjevic, Campbell & Libersky 2000). With
grad_i W_ij = dW/dr (X_i - X_j)/r the gradient of W(|X_i - X_j|, h) with respect to X_i, and

    A_i = sum_j V_j (X_j - X_i) (x) grad_i W_ij,
    g_ij = A_i^{-T} grad_i W_ij,

the estimate  grad f(X_i) = sum_j V_j (f_j - f_i) (x) g_ij  is exact for linear f at every particle, boundaries
included. (Sign convention: g_ij points from i towards j for a lone neighbour; F_i = I + sum_j V_j (u_j - u_i) (x)
g_ij, i.e. F_ab = d x_a / d X_b.) The correction is a per-particle matrix, so it is applied per particle, not
stored per pair: an entry stores only w_ij = V_j grad_i W_ij (and dX_ij = X_j' - X_i for the stabilisation
terms), and ``b_i = sum_j w_ij`` (zero in the interior of the lattice).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np
from scipy.spatial import cKDTree

from tlsph.geometry import Lattice, symmetry_images
from tlsph.kernels import KERNELS, w_and_dwdr

FASTMATH = {"contract", "reassoc", "nsz", "arcp"}  # no nnan/ninf: NaN and inf must still propagate
BYTES_PER_PAIR = 4 + 1 + 3 * 8 + 3 * 8 + 2 * 8  # index, sign code, w, dX, two stabilisation weights


class Pairs(NamedTuple):
    """The neighbour list as the pair kernels take it (one typed tuple instead of eight positional arrays)."""

    indptr: np.ndarray  # (n + 1,) int64
    isplit: np.ndarray  # (n,) int64
    nbr: np.ndarray  # (pairs,) int32
    code: np.ndarray  # (pairs,) int8
    w: np.ndarray  # (pairs, 3)
    dX: np.ndarray  # (pairs, 3)
    b: np.ndarray  # (n, 3)
    Ainv: np.ndarray  # (n, 3, 3)


@dataclass
class Neighbours:
    indptr: np.ndarray  # (n + 1,) int64
    isplit: np.ndarray  # (n,) int64: first image entry of each row
    nbr: np.ndarray  # (pairs,) int32: the real particle an entry refers to
    code: np.ndarray  # (pairs,) int8: reflection bits (1: y, 2: z)
    w: np.ndarray  # (pairs, 3): V_j grad_i W_ij
    dX: np.ndarray  # (pairs, 3): X_j' - X_i in the reference configuration
    b: np.ndarray  # (n, 3): sum_j w_ij
    Ainv: np.ndarray  # (n, 3, 3): inverse correction matrices (unused dimensions: identity)
    h: float
    kernel: int
    dim: int
    n_ghost: int  # distinct images that are a neighbour of some particle

    @property
    def pairs(self) -> Pairs:
        return Pairs(self.indptr, self.isplit, self.nbr, self.code, self.w, self.dX, self.b, self.Ainv)

    @property
    def n_pairs(self) -> int:
        return int(self.nbr.shape[0])

    @property
    def n_image_pairs(self) -> int:
        return int(np.sum(self.indptr[1:] - self.isplit))

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.indptr, self.isplit, self.nbr, self.code, self.w, self.dX))

    def corrected_gradients(self, V: np.ndarray) -> np.ndarray:
        """g_ij = A_i^{-T} grad_i W_ij per entry (pairs, 3), for particle volumes ``V``: tests and diagnostics."""
        rows = np.repeat(np.arange(len(self.indptr) - 1), np.diff(self.indptr))
        return np.einsum("kba,kb->ka", self.Ainv[rows], self.w / V[self.nbr][:, None])


def estimate_pairs(n: int, dim: int, lam: float) -> int:
    """Approximate number of directed pairs: particles times lattice points within 2h (for memory checks)."""
    r = 2 * lam
    per = {1: 2 * r, 2: np.pi * r * r, 3: 4 / 3 * np.pi * r**3}[dim]
    return int(n * per * 1.1) + n


@nb.njit(cache=True, parallel=True)
def _gradients(indptr, dX, nbr, V, kind, dim, h, w):
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for k in range(indptr[i], indptr[i + 1]):
            r = np.sqrt(dX[k, 0] ** 2 + dX[k, 1] ** 2 + dX[k, 2] ** 2)
            _, dw = w_and_dwdr(kind, dim, r, h)
            # grad_i W(|X_i - X_j|) = dW/dr (X_i - X_j)/r = -dW/dr dX/r
            c = -V[nbr[k]] * dw / r
            for a in range(3):
                w[k, a] = c * dX[k, a]


@nb.njit(cache=True, parallel=True)
def _correction(indptr, dX, w, dim, A, b):
    n = indptr.shape[0] - 1
    for i in nb.prange(n):
        for a in range(3):
            b[i, a] = 0.0
            for c in range(3):
                A[i, a, c] = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            for a in range(3):
                b[i, a] += w[k, a]
                for c in range(3):
                    A[i, a, c] += dX[k, a] * w[k, c]
        for a in range(dim, 3):
            A[i, a, a] = 1.0


def build(lat: Lattice, h: float, kernel: str = "cubic", volume: np.ndarray | None = None,
          planes: str = "all") -> Neighbours:
    """Neighbour list, images across the symmetry ``planes`` and kernel gradients, support radius 2h."""
    n = lat.n
    radius = 2.0 * h
    Xg, src, sign = symmetry_images(lat, radius, planes)
    pts = np.concatenate([lat.X, Xg]) if len(Xg) else lat.X
    tree_all = cKDTree(pts)
    tree_real = cKDTree(lat.X)
    # pairs (i real, j any point) with 0 < r < 2h: W and its gradient vanish at r = 2h
    sdm = tree_real.sparse_distance_matrix(tree_all, radius, output_type="ndarray")
    i, j, r = sdm["i"].astype(np.int64), sdm["j"].astype(np.int64), sdm["v"]
    del sdm
    keep = (r > 0) & (r < radius * (1 - 1e-12))
    i, j = i[keep], j[keep]
    del keep, r
    is_img = j >= n
    src_all = j.copy()
    code = np.zeros(len(j), np.int8)
    if len(Xg):
        src_all[is_img] = src[j[is_img] - n]
        sg = sign[j[is_img] - n]
        code[is_img] = (sg[:, 1] < 0).astype(np.int8) + 2 * (sg[:, 2] < 0).astype(np.int8)
    # rows by particle; within a row the direct neighbours first, each group by source index (memory locality)
    order = np.lexsort((src_all, is_img, i))
    i, j, src_all, code, is_img = i[order], j[order], src_all[order], code[order], is_img[order]
    del order
    dX = pts[j] - lat.X[i]
    n_ghost = int(np.unique(j[is_img]).size) if len(Xg) else 0
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(i, minlength=n), out=indptr[1:])
    isplit = indptr[:-1] + np.bincount(i[~is_img], minlength=n)
    del i, j, is_img
    nbr = src_all.astype(np.int32)
    V = np.full(n, lat.volume) if volume is None else np.asarray(volume, float)
    kind = KERNELS[kernel]
    w = np.empty_like(dX)
    _gradients(indptr, dX, nbr, V, kind, lat.dim, float(h), w)
    A = np.empty((n, 3, 3))
    b = np.empty((n, 3))
    _correction(indptr, dX, w, lat.dim, A, b)
    Ainv = np.ascontiguousarray(np.linalg.inv(A))
    del A
    return Neighbours(indptr, isplit, nbr, code, w, dX, b, Ainv, float(h), kind, lat.dim, n_ghost)
