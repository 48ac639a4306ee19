"""Compiled assembly kernels of explicit FE on any mesh of :mod:`tlsph.fe.elements`: gradients, forces, mass, step.

Every kernel is a **gather**: each output entry (a point's F, a node's force) is written by exactly one iteration
of a ``prange`` loop, which reads what it needs (a node reads its elements through the node -> element CSR of
:func:`node_element_csr`, in element order), so no two threads write one entry, no atomics are needed, and the
results are identical to the bit on any thread count. Units: mm, N, MPa, mJ; 3D forces and energies are N and mJ,
2D ones per unit thickness (N/mm, mJ/mm), 1D ones per unit section; the caller multiplies by the thickness on
output, as SPH does. The generic kernels (:func:`displacement_gradient`, :func:`deformation_gradient`,
:func:`internal_forces`, :func:`linear_stress`, :func:`lumped_mass`) take any cell (k nodes, q points, 1D to 3D);
the ``_2d`` ones are 2D's faster copies, :func:`hourglass_forces` is quad4's and :func:`hourglass_forces_3d`
hex8's (:func:`hourglass_kernel` picks one, :func:`hourglass_buffers` sizes its ``Q``).

Notation: cell e with nodes n_a = cells[e, a] (a = 0..k-1; the kernels take ``ops.cells``, int64 and C-contiguous,
so that each kernel compiles once), integration points p = 0..q-1 with weights w_ep and
gradients B_epa = dN_a/dX (the :class:`tlsph.fe.elements.Operators`), point arrays (m q, 3, 3) with (e, p) at row
e q + p, nodal arrays (n, 3). Small strain in the reference configuration (Total-Lagrangian, as SPH):

- displacement gradient (:func:`displacement_gradient`) and deformation gradient (:func:`deformation_gradient`)

      H_ep = sum_{a >= 1} (u_{n_a} - u_{n_0}) (x) B_epa,      F_ep = I + H_ep,     (F_ij = dx_i / dX_j)

  the difference form of sum_a u_a (x) B_a (equal since sum_a B_a = 0): a translation gives exactly zero, and for
  the 2-node line it is ``(u[e+1] - u[e]) * inv_dx``, the 1D solver's operand order, bit for bit;
- internal forces (:func:`internal_forces`), the discrete divergence of the stress (Cauchy = first Piola in small
  strain; Belytschko, Liu & Moran 2000, eq. 4.5.14, f^int = integral B^T sigma dOmega):

      f_i = - sum_{(e, a) : n_a = i} sum_p w_ep sigma_ep . B_epa;

- Flanagan-Belytschko hourglass forces of the one-point quad (:func:`hourglass_forces`, :func:`hourglass_stiffness`),
  the stiffness form (so that a hourglass mode is held in a quasi-static run, not only damped): per in-plane
  component j the generalised hourglass strain, force and energy

      q_ej = sum_a gamma_ea u_{n_a, j},     f_{n_a, j} = - k_e s_e gamma_ea q_ej,     E_e = 1/2 k_e s_e |q_e|^2,

      k_e = 1/2 alpha M A_e (B:B)_e,        (B:B)_e = sum_a |B_a|^2,

  gamma the FB vectors of :class:`tlsph.fe.elements.Quad4` (Flanagan & Belytschko 1981, IJNME 17:679-706, eq. 72),
  M the P-wave modulus (plane strain lambda + 2 mu, plane stress E / (1 - nu^2)), alpha the coefficient, s_e an
  optional per-element factor (e.g. 1 - omega, if the caller wants the force to fade in softening elements as
  SPH's stabilisation does; none: s = 1). k_e is the stabilisation parameter c^Q = 1/2 alpha kappa A b_iI b_iI of
  Belytschko, Liu & Moran (2000, eq. 8.7.14 [mem]; there with the bulk modulus kappa), here with FB's modulus
  lambda + 2 mu. On a square k = alpha M; a square's exact pure-bending energy (plane strain beam, sigma_yy = 0)
  needs alpha = 4 E' / (3 M), E' = E / (1 - nu^2) (1.25 at nu = 0.2), so the usual small coefficients (LS-DYNA's
  QM 0.05 - 0.15) leave a coarse mesh too soft in in-plane bending. The form is total, not incremental: the force
  is a function of the current u, so with a factor that falls the stored 1/2 k s q^2 falls with it; the forces
  come in their own array, the caller books the work of that channel, and work minus energy is what the fading
  released. gamma is orthogonal to linear fields, so the force vanishes (to round-off) for every linear
  displacement on any quad (the patch test holds); it resists the hourglass modes (u_x or u_y = h = (1, -1, 1, -1)
  on a parallelogram: q = 1), which the one-point stress does not see, and with it the assembled operator's null
  space is the rigid motions alone;
- the same for hex8's four FB modes alpha, three components each (:func:`hourglass_forces_3d`; gamma^alpha of
  :class:`tlsph.fe.elements.Hex8`):

      q_e^alpha_j = sum_a gamma_e^alpha_a u_{n_a, j},   f_{n_a, j} = - k_e s_e sum_alpha gamma_e^alpha_a q_e^alpha_j,
      E_e = 1/2 k_e s_e sum_(alpha, j) (q_e^alpha_j)^2,   k_e = 1/2 alpha M V_e (B:B)_e,

  quad4's k_e with the volume for the area (M = lambda + 2 mu). On a cube of side h, B:B = 3 / (2 h^2) and
  gamma^alpha = h^alpha / 8, so k = 3/4 alpha M h, and the cube's exact pure-bending energy (u_x = a xi eta,
  uniaxial stress sigma_xx = E eps_xx: 2/3 E a^2 h; q = a) needs alpha = 16 E / (9 M) (1.6 at nu = 0.2): the
  usual small coefficients leave a coarse hex mesh too soft in bending, as for quad4. The 12 modes are held, and
  the assembled operator's null space is the six rigid motions alone (tests/test_fe_elements_3d.py);
- lumped mass (:func:`lumped_mass`): the row sums of the consistent mass, m_i = sum_{(e, a)} rho_e integral(N_a)
  dA_e (tri3: rho A / 3 per node; quad4: 2x2 Gauss, not A/4 on a distorted quad; line2: rho dx / 2; tet4: rho V / 4;
  hex8: 2x2x2 Gauss, not V/8 on a distorted hexahedron);
- stable step (:func:`element_steps`, :func:`power_iteration_limit`): dt_e = l_e / c_e with c_e = sqrt(M_e / rho_e),
  and the central-difference limit 2 / omega_max of the assembled operator, omega_max^2 the largest eigenvalue of
  M^-1 K (stress and hourglass), by power iteration.

Measured factors min_e dt_e / (2 / omega_max) (tests/test_fe_elements.py: 10 x 8 grids of squares, interior nodes
moved by up to 25 % of the spacing, seeds 1-3, plane strain, nu = 0.2; power iteration to 1e-6):

=================  ==================  ===========  ===================================================
element            distorted grids     undistorted  LS-DYNA's length (not used): distorted, undistorted
=================  ==================  ===========  ===================================================
tri3               0.43 - 0.50         0.83         2A / longest edge: 0.47 - 0.58, **1.02** (unsafe)
quad4, alpha 0.1   0.51 - 0.57         0.70         A / max(edge, diagonal): 0.44 - 0.52, 0.71
quad4, alpha 1.0   0.48 - 0.54         0.67
=================  ==================  ===========  ===================================================

In 3D (tests/test_fe_elements_3d.py: 4 x 3 x 3 grids of cubes, every coordinate not on the box's boundary moved by
up to 20 % of the spacing, seeds 1-3; tet4 as Kuhn's six tetrahedra per cube, and gmsh's mesh of a 4 x 3 x 2 mm box
at size 1 (321 nodes, 994 tetrahedra); nu = 0.2):

=================  ==================  ===========  ===================================================
element            distorted           undistorted  LS-DYNA's length (not used): distorted, undistorted
=================  ==================  ===========  ===================================================
tet4               0.40 - 0.46; gmsh   0.61         3V / largest face: 0.57 - 0.68, **1.06** (unsafe);
                   0.33                             gmsh 0.50
hex8, alpha 0.1    0.52 - 0.53         0.59         V / largest face: 0.78 - 0.81, **1.03** (unsafe)
hex8, alpha 1.0    0.51                0.58
=================  ==================  ===========  ===================================================

nu = 0 and 0.45 give the same ranges within 0.07 (hex8 at 0.45: 0.59 - 0.60, 0.66); 25 % distortion (seed 4): tet4
0.38, hex8 0.50. A large tetrahedron's own dt_e is up to 1.17 times the limit on gmsh's mesh (only the smallest
bounds it). The hex8 hourglass term uses the largest eigenvalue of the Gram matrix of the four gamma^alpha
(:func:`hourglass_gram_max`), not their summed squares (4 times larger on a cube).

On a 40 x 32 grid of the same distortion the worst element is worse: tri3 0.33, quad4 0.50. nu = 0 and 0.45 give
the same ranges within 0.04; the hourglass stiffness lowers the limit by about 0.05 % at alpha 0.1 and 0.4 % at
alpha 1. So a run at min_e dt_e is stable on every mesh and takes up to 3 times the steps it needs on strongly
distorted ones; :func:`power_iteration_limit`, once at the start, would give the rest (damage only
lowers the stiffness; bulk viscosity lowers the limit, as in 1D): not used by the runs yet. A large element's own dt_e is not bounded by the
mesh's limit (tri3: up to 1.35 times it on the distorted grids); only the smallest is.

In a prange loop every array is taken from its tuple by one attribute per statement: numba's parallel backend
copies arrays unpacked from a tuple, and writes to the copies are lost (see materials.update_tensor).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.fe.elements import Operators

NO_FACTOR = np.zeros(0)
"""The empty per-element factor of :func:`hourglass_forces`: the full hourglass stiffness everywhere."""


class NodeElements(NamedTuple):
    """CSR from each node to the (element, local node index) pairs it belongs to, in element order."""

    indptr: np.ndarray  # (n + 1,) int64: node i's entries are indptr[i] .. indptr[i + 1]
    elem: np.ndarray  # (entries,) int64: the element e
    local: np.ndarray  # (entries,) int64: a, with cells[e, a] = i


def node_element_csr(cells, n_nodes: int) -> NodeElements:
    """The :class:`NodeElements` of ``cells`` (m, k) over ``n_nodes`` nodes. Each node's entries are sorted by
    element, then local index: the fixed summation order of the gather kernels. A node in no cell has none."""
    c = np.asarray(cells, dtype=np.int64)
    m, k = c.shape
    nodes = c.ravel()
    order = np.argsort(nodes, kind="stable")  # stable over the element-major ravel: element order within a node
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.bincount(nodes, minlength=n_nodes), out=indptr[1:])
    return NodeElements(indptr, (order // k).astype(np.int64), (order % k).astype(np.int64))


@nb.njit(cache=True, parallel=True)
def displacement_gradient(u, cells, B, H):
    """H_ep = sum_{a >= 1} (u_{n_a} - u_{n_0}) (x) B_epa into ``H`` (m q, 3, 3); ``u`` (n, 3), ``B`` (m, q, k, 3)."""
    m = B.shape[0]
    q = B.shape[1]
    k = B.shape[2]
    for e in nb.prange(m):
        n0 = cells[e, 0]
        for p in range(q):
            r = e * q + p
            for i in range(3):
                u0 = u[n0, i]
                for j in range(3):
                    s = 0.0
                    for a in range(1, k):
                        s += (u[cells[e, a], i] - u0) * B[e, p, a, j]
                    H[r, i, j] = s


@nb.njit(cache=True, parallel=True)
def deformation_gradient(u, cells, B, F):
    """F_ep = I + H_ep (:func:`displacement_gradient`) into ``F`` (m q, 3, 3)."""
    m = B.shape[0]
    q = B.shape[1]
    k = B.shape[2]
    for e in nb.prange(m):
        n0 = cells[e, 0]
        for p in range(q):
            r = e * q + p
            for i in range(3):
                u0 = u[n0, i]
                for j in range(3):
                    s = 0.0
                    for a in range(1, k):
                        s += (u[cells[e, a], i] - u0) * B[e, p, a, j]
                    F[r, i, j] = s + 1.0 if i == j else s


@nb.njit(cache=True, parallel=True)
def internal_forces(sig, B, w, csr, f):
    """f_i = - sum_{(e, a) : n_a = i} sum_p w_ep sig_ep . B_epa into ``f`` (n, 3); ``sig`` (m q, 3, 3), ``csr`` the
    :class:`NodeElements`. One node per iteration, its elements in CSR order."""
    indptr = csr.indptr  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    elem = csr.elem
    local = csr.local
    q = B.shape[1]
    n = f.shape[0]
    for i in nb.prange(n):
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        for t in range(indptr[i], indptr[i + 1]):
            e = elem[t]
            a = local[t]
            for p in range(q):
                r = e * q + p
                wp = w[e, p]
                b0 = B[e, p, a, 0]
                b1 = B[e, p, a, 1]
                b2 = B[e, p, a, 2]
                f0 -= wp * (sig[r, 0, 0] * b0 + sig[r, 0, 1] * b1 + sig[r, 0, 2] * b2)
                f1 -= wp * (sig[r, 1, 0] * b0 + sig[r, 1, 1] * b1 + sig[r, 1, 2] * b2)
                f2 -= wp * (sig[r, 2, 0] * b0 + sig[r, 2, 1] * b1 + sig[r, 2, 2] * b2)
        f[i, 0] = f0
        f[i, 1] = f1
        f[i, 2] = f2


@nb.njit(cache=True, parallel=True)
def deformation_gradient_2d(u, cells, B, F):
    """:func:`deformation_gradient` of a 2D mesh (B_z = 0, u_z = 0): the four in-plane entries by the same sums
    (the generic kernel's other terms are products with zero, so the values are the same to the bit), F_zz = 1 and
    the out-of-plane entries 0; a third of the work."""
    m = B.shape[0]
    q = B.shape[1]
    k = B.shape[2]
    for e in nb.prange(m):
        n0 = cells[e, 0]
        ux0 = u[n0, 0]
        uy0 = u[n0, 1]
        for p in range(q):
            r = e * q + p
            s00 = 0.0
            s01 = 0.0
            s10 = 0.0
            s11 = 0.0
            for a in range(1, k):
                na = cells[e, a]
                dx = u[na, 0] - ux0
                dy = u[na, 1] - uy0
                bx = B[e, p, a, 0]
                by = B[e, p, a, 1]
                s00 += dx * bx
                s01 += dx * by
                s10 += dy * bx
                s11 += dy * by
            F[r, 0, 0] = s00 + 1.0
            F[r, 0, 1] = s01
            F[r, 0, 2] = 0.0
            F[r, 1, 0] = s10
            F[r, 1, 1] = s11 + 1.0
            F[r, 1, 2] = 0.0
            F[r, 2, 0] = 0.0
            F[r, 2, 1] = 0.0
            F[r, 2, 2] = 1.0


@nb.njit(cache=True, parallel=True)
def internal_forces_2d(sig, B, w, csr, f):
    """:func:`internal_forces` of a 2D mesh (B_z = 0): the in-plane components by the same sums (the generic
    kernel's z terms are products with zero), f_z = 0."""
    indptr = csr.indptr  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    elem = csr.elem
    local = csr.local
    q = B.shape[1]
    n = f.shape[0]
    for i in nb.prange(n):
        f0 = 0.0
        f1 = 0.0
        for t in range(indptr[i], indptr[i + 1]):
            e = elem[t]
            a = local[t]
            for p in range(q):
                r = e * q + p
                wp = w[e, p]
                b0 = B[e, p, a, 0]
                b1 = B[e, p, a, 1]
                f0 -= wp * (sig[r, 0, 0] * b0 + sig[r, 0, 1] * b1)
                f1 -= wp * (sig[r, 1, 0] * b0 + sig[r, 1, 1] * b1)
        f[i, 0] = f0
        f[i, 1] = f1
        f[i, 2] = 0.0


def hourglass_stiffness(ops: Operators, modulus, coeff: float) -> np.ndarray:
    """k_e = 1/2 coeff M w_e (B:B)_e (m,) of quad4 operators ``ops`` [MPa = N/mm per mm of thickness: w_e the
    area] or hex8 operators [N/mm: w_e the volume]; ``modulus`` M [MPa], a number or one per element (see the
    module docstring)."""
    if ops.gamma.shape[1] == 0:
        raise ValueError("these operators have no hourglass vectors (only quad4 and hex8 have hourglass modes)")
    bb = np.einsum("epaj,epaj->e", ops.B, ops.B)
    return 0.5 * float(coeff) * np.asarray(modulus, dtype=float) * ops.w[:, 0] * bb


@nb.njit(cache=True, parallel=True)
def hourglass_forces(u, cells, gamma, k, factor, csr, Q, energy, f):
    """Flanagan-Belytschko stiffness hourglass forces into ``f`` (n, 3) (z zero), the hourglass "stress"
    Q_e = k_e s_e q_e into ``Q`` (m, 2) and the energy 1/2 k_e s_e |q_e|^2 [mJ per mm of thickness] into
    ``energy`` (m,).

    ``gamma`` (m, 4) the FB vectors, ``k`` (m,) from :func:`hourglass_stiffness`, ``factor`` (m,) the per-element
    factor s_e or :data:`NO_FACTOR` (s = 1), ``csr`` the :class:`NodeElements`. q_ej = sum_{a >= 1} gamma_ea
    (u_{n_a, j} - u_{n_0, j}), equal to gamma_e . u_j since sum_a gamma_ea = 0, exactly zero for a translation.
    Two passes: the elements (Q, energy), then the nodes gather f_i = - sum_{(e, a)} gamma_ea Q_e."""
    indptr = csr.indptr  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    elem = csr.elem
    local = csr.local
    m = gamma.shape[0]
    kk = gamma.shape[1]
    scaled = factor.shape[0] > 0
    for e in nb.prange(m):
        ke = k[e] * factor[e] if scaled else k[e]
        n0 = cells[e, 0]
        q0 = 0.0
        q1 = 0.0
        for a in range(1, kk):
            g = gamma[e, a]
            na = cells[e, a]
            q0 += g * (u[na, 0] - u[n0, 0])
            q1 += g * (u[na, 1] - u[n0, 1])
        Q[e, 0] = ke * q0
        Q[e, 1] = ke * q1
        energy[e] = 0.5 * ke * (q0 * q0 + q1 * q1)
    n = f.shape[0]
    for i in nb.prange(n):
        f0 = 0.0
        f1 = 0.0
        for t in range(indptr[i], indptr[i + 1]):
            e = elem[t]
            g = gamma[e, local[t]]
            f0 -= g * Q[e, 0]
            f1 -= g * Q[e, 1]
        f[i, 0] = f0
        f[i, 1] = f1
        f[i, 2] = 0.0


@nb.njit(cache=True, parallel=True)
def hourglass_forces_3d(u, cells, gamma, k, factor, csr, Q, energy, f):
    """:func:`hourglass_forces` of hex8's four Flanagan-Belytschko modes, three components each: the forces into
    ``f`` (n, 3), the hourglass "stress" Q_e^alpha_j = k_e s_e q_e^alpha_j into ``Q`` (m, 4, 3) and the energy
    1/2 k_e s_e sum_(alpha, j) (q_e^alpha_j)^2 [mJ] into ``energy`` (m,).

    ``gamma`` (m, 4, 8) the FB vectors of :class:`tlsph.fe.elements.Hex8`, ``k`` (m,) from
    :func:`hourglass_stiffness`, ``factor`` (m,) the per-element s_e or :data:`NO_FACTOR` (s = 1). q_e^alpha_j =
    sum_{a >= 1} gamma_e^alpha_a (u_{n_a, j} - u_{n_0, j}) (exactly zero for a translation), f_{i, j} =
    - sum_{(e, a) : n_a = i} sum_alpha gamma_e^alpha_a Q_e^alpha_j: elements first, then one node per iteration in
    CSR order (a kernel of its own, so that quad4's :func:`hourglass_forces` and its bits are untouched)."""
    indptr = csr.indptr  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    elem = csr.elem
    local = csr.local
    m = gamma.shape[0]
    modes = gamma.shape[1]
    kk = gamma.shape[2]
    scaled = factor.shape[0] > 0
    for e in nb.prange(m):
        ke = k[e] * factor[e] if scaled else k[e]
        n0 = cells[e, 0]
        en = 0.0
        for al in range(modes):
            q0 = 0.0
            q1 = 0.0
            q2 = 0.0
            for a in range(1, kk):
                g = gamma[e, al, a]
                na = cells[e, a]
                q0 += g * (u[na, 0] - u[n0, 0])
                q1 += g * (u[na, 1] - u[n0, 1])
                q2 += g * (u[na, 2] - u[n0, 2])
            Q[e, al, 0] = ke * q0
            Q[e, al, 1] = ke * q1
            Q[e, al, 2] = ke * q2
            en += q0 * q0 + q1 * q1 + q2 * q2
        energy[e] = 0.5 * ke * en
    n = f.shape[0]
    for i in nb.prange(n):
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        for t in range(indptr[i], indptr[i + 1]):
            e = elem[t]
            a = local[t]
            for al in range(modes):
                g = gamma[e, al, a]
                f0 -= g * Q[e, al, 0]
                f1 -= g * Q[e, al, 1]
                f2 -= g * Q[e, al, 2]
        f[i, 0] = f0
        f[i, 1] = f1
        f[i, 2] = f2


def hourglass_buffers(ops: Operators) -> np.ndarray:
    """The hourglass "stress" array ``Q`` its kernel fills: (m, 2) for quad4 (:func:`hourglass_forces`),
    (m, 4, 3) for hex8 (:func:`hourglass_forces_3d`)."""
    m = ops.gamma.shape[0]
    return np.zeros((m, 2)) if ops.gamma.ndim == 2 else np.zeros((m, ops.gamma.shape[1], 3))


def hourglass_kernel(ops: Operators):
    """The hourglass force kernel of ``ops``: :func:`hourglass_forces` (quad4, gamma (m, 4)) or
    :func:`hourglass_forces_3d` (hex8, gamma (m, 4, 8)); both take (u, cells, gamma, k, factor, csr, Q, energy,
    f)."""
    return hourglass_forces if ops.gamma.ndim == 2 else hourglass_forces_3d


def hourglass_gram_max(gamma: np.ndarray) -> np.ndarray:
    """g_e (m,): the largest eigenvalue of sum_alpha gamma^alpha (x) gamma^alpha, the bound of the hourglass energy
    per component (1/2 k sum_alpha (gamma^alpha . u_j)^2 <= 1/2 k g_e |u_j|^2): |gamma_e|^2 for quad4's one vector
    (m, 4); for hex8's four (m, 4, 8) the largest eigenvalue of their 4 x 4 Gram matrix (the same nonzero
    eigenvalues), 1/8 on a cube."""
    if gamma.ndim == 2:
        return np.einsum("ea,ea->e", gamma, gamma)
    return np.linalg.eigvalsh(np.einsum("eka,ela->ekl", gamma, gamma))[:, -1]


@nb.njit(cache=True, parallel=True)
def linear_stress(F, lam, mu, sig):
    """The isotropic linear-elastic stress sig = lam tr(eps) I + 2 mu eps, eps = sym(F) - I, into ``sig`` (m q, 3, 3).

    For the elastic operator of :func:`power_iteration_limit` and the tests; a run's stress comes from
    :func:`tlsph.physics.materials.update_tensor`. Plane strain: lam = lambda (F_zz = 1); plane stress: the
    in-plane lam* = 2 lambda mu / (lambda + 2 mu) (sig_zz, which the 2D forces do not read, is then not zero);
    the 1D line in uniaxial strain: sig_xx = (lam + 2 mu) eps_xx."""
    n = F.shape[0]
    for r in nb.prange(n):
        tr = F[r, 0, 0] + F[r, 1, 1] + F[r, 2, 2] - 3.0
        for i in range(3):
            for j in range(3):
                e = 0.5 * (F[r, i, j] + F[r, j, i]) - (1.0 if i == j else 0.0)
                sig[r, i, j] = 2.0 * mu * e + (lam * tr if i == j else 0.0)


def lumped_mass(cells, ops: Operators, rho, n_nodes: int) -> np.ndarray:
    """Nodal masses (n_nodes,) [tonne per mm of thickness in 2D]: the row sums of the consistent mass,
    m_i = sum_{(e, a) : n_a = i} rho_e integral(N_a) dA_e (``ops.nodal_w``; ``rho`` [tonne/mm^3] a number or one per
    element) over ``cells`` (m, k), the cells ``ops`` was built from. Summed in the order of the cells (numpy's
    bincount: sequential, deterministic)."""
    c = np.asarray(cells, dtype=np.int64)
    if c.shape != ops.nodal_w.shape:
        raise ValueError(f"cells of shape {c.shape} for operators of {ops.nodal_w.shape} cells and nodes")
    rho_e = np.broadcast_to(np.asarray(rho, dtype=float), (len(c),))
    return np.bincount(c.ravel(), weights=(rho_e[:, None] * ops.nodal_w).ravel(), minlength=n_nodes)


def element_steps(ops: Operators, modulus, rho, hourglass: float = 0.0) -> np.ndarray:
    """dt_e = l_e / (c_e sqrt(1 + alpha g_e / 2)) (m,) [s], c_e = sqrt(M_e / rho_e): ``modulus`` M [MPa] the
    P-wave modulus (plane strain lambda + 2 mu, plane stress E / (1 - nu^2), uniaxial strain and 3D lambda + 2 mu),
    ``rho`` [tonne/mm^3], each a number or one per element; ``hourglass`` alpha, the coefficient of
    :func:`hourglass_stiffness` (quad4, hex8; 0 without hourglass control); g_e of :func:`hourglass_gram_max`
    (quad4: |gamma_e|^2).

    Each dt_e is at most the element's own limit 2 / omega_e for 0 <= nu < 1/2 (the bound of
    :mod:`tlsph.fe.elements`: omega_e^2 <= (M w B:B + k g) / m_min, k g = alpha M w B:B g / 2),
    so min_e dt_e is at most the assembled limit 2 / omega_max; a per-element factor s_e <= 1 on the hourglass
    stiffness only raises the limit."""
    dt = ops.length / np.sqrt(np.asarray(modulus, dtype=float) / np.asarray(rho, dtype=float))
    if hourglass and ops.gamma.shape[1]:
        if ops.gamma.ndim == 2:  # quad4: the expression as it was, for its bits
            dt = dt / np.sqrt(1.0 + 0.5 * float(hourglass) * np.einsum("ea,ea->e", ops.gamma, ops.gamma))
        else:
            dt = dt / np.sqrt(1.0 + 0.5 * float(hourglass) * hourglass_gram_max(ops.gamma))
    return dt


class ElasticOperator:
    """The assembled elastic operator u -> K u = -(f_stress + f_hourglass) of a mesh (linear stress), with its
    scratch arrays; what :func:`power_iteration_limit` and the tests apply."""

    def __init__(self, ops: Operators, n_nodes: int, lam: float, mu: float, hourglass_k=None):
        self.ops = ops
        self.cells = ops.cells
        self.n = n_nodes
        self.lam, self.mu = float(lam), float(mu)
        self.csr = node_element_csr(self.cells, n_nodes)
        mq = ops.B.shape[0] * ops.B.shape[1]
        self.F = np.zeros((mq, 3, 3))
        self.sig = np.zeros((mq, 3, 3))
        self.f = np.zeros((n_nodes, 3))
        self.hk = None if hourglass_k is None else np.ascontiguousarray(hourglass_k, dtype=float)
        if self.hk is not None:
            m = ops.B.shape[0]
            self.fh = np.zeros((n_nodes, 3))
            self.Q = hourglass_buffers(ops)  # (m, 2) quad4, (m, 4, 3) hex8
            self.energy = np.zeros(m)
            self._hourglass = hourglass_kernel(ops)

    def forces(self, u: np.ndarray) -> np.ndarray:
        """-K u (n, 3): the stress forces plus the hourglass forces (a new array)."""
        deformation_gradient(u, self.cells, self.ops.B, self.F)
        linear_stress(self.F, self.lam, self.mu, self.sig)
        internal_forces(self.sig, self.ops.B, self.ops.w, self.csr, self.f)
        out = self.f.copy()
        if self.hk is not None:
            self._hourglass(u, self.cells, self.ops.gamma, self.hk, NO_FACTOR, self.csr, self.Q, self.energy,
                            self.fh)
            out += self.fh
        return out


def power_iteration_limit(ops: Operators, mass, lam: float, mu: float, hourglass_k=None, free=None,
                          iterations: int = 20000, rtol: float = 1e-7, seed: int = 0) -> float:
    """The central-difference stability limit 2 / omega_max [s] of the assembled lumped-mass operator.

    omega_max^2 is the largest eigenvalue of M^-1 K, K the stiffness of the linear elastic stress (``lam``, ``mu``
    [MPa], as :func:`linear_stress` takes them) through :func:`internal_forces`, plus the hourglass stiffness
    ``hourglass_k`` (m,) (:func:`hourglass_stiffness`, times any per-element factor) when given. ``mass`` (n,)
    nodal masses; ``free`` (n, 3) optional, nonzero where a DOF is free (default: every DOF of the mesh's
    dimensions (those B has components in: x; x, y; x, y, z) of a node with mass; prescribed DOFs only lower
    omega_max, so the free body is the safe bound).

    Power iteration on the symmetric form M^-1/2 K M^-1/2 from a random vector (``seed``), one operator
    application (four kernels) per iteration; it stops when the Rayleigh quotient changes by less than ``rtol``
    over 20 iterations, or after ``iterations``. The quotient rises monotonically towards omega_max^2 from below,
    so the limit returned is at or above the true one: by 1e-9 to 5e-6 relative on the test grids (against a
    dense eigensolve, and against rtol = 1e-9), after 100 to 10 000 iterations (most where the top of the
    spectrum is clustered: undistorted grids). Run it once per mesh, not per step."""
    n = len(mass)
    dims = np.flatnonzero(np.any(ops.B != 0.0, axis=(0, 1, 2)))
    mask = np.zeros((n, 3), dtype=bool)
    mask[:, dims] = True
    mask &= (np.asarray(mass) > 0.0)[:, None]
    if free is not None:
        mask &= np.asarray(free) != 0
    op = ElasticOperator(ops, n, lam, mu, hourglass_k)
    s = np.zeros((n, 3))
    s[mask] = 1.0 / np.sqrt(np.broadcast_to(np.asarray(mass, float)[:, None], (n, 3))[mask])
    rng = np.random.default_rng(seed)
    x = np.zeros((n, 3))
    x[mask] = rng.standard_normal(int(mask.sum()))
    x /= np.linalg.norm(x)
    history = []
    lam_max = 0.0
    for it in range(iterations):
        y = -op.forces(s * x) * s
        y[~mask] = 0.0
        lam_max = float(np.sum(x * y))
        history.append(lam_max)
        norm = np.linalg.norm(y)
        if norm == 0.0:
            raise ValueError("the operator is zero: no stiffness on the free DOFs")
        x = y / norm
        if it >= 20 and abs(lam_max - history[-21]) <= rtol * lam_max:
            break
    return 2.0 / math.sqrt(lam_max)


__all__ = ["ElasticOperator", "NO_FACTOR", "NodeElements", "deformation_gradient", "deformation_gradient_2d",
           "displacement_gradient", "internal_forces_2d", "element_steps", "hourglass_buffers", "hourglass_forces",
           "hourglass_forces_3d", "hourglass_gram_max", "hourglass_kernel", "hourglass_stiffness", "internal_forces",
           "linear_stress", "lumped_mass", "node_element_csr", "power_iteration_limit"]
