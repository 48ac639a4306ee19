"""Issue 30 acceptance: patch tests of the corrected SPH operators on a body's particle sets.

- the lattice clipped to a gmsh rectangle and the cell centroids of an unstructured gmsh triangle mesh (unequal
  volumes), without and with symmetry planes at x = 0 and at y = 0 (fields compatible with the mirrors);
- a linear displacement field gives F exact to 1e-12 of |grad u| at every particle;
- a uniform stress gives zero force in the lattice's interior; on the irregular sets its force (the zeroth-order
  error of the corrected form) is measured and falls with refinement at fixed irregularity (the same mesh
  generator, the size halved);
- a linear stress field's divergence: pointwise (the force density f_i / V_i) it does not converge on the
  irregular sets, in the weak sense (against a smooth bump) at an order of at least 2; the numbers are printed by
  `python tests/test_body_patch.py`.
"""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.body import particles as bp
from tlsph.body import shapes
from tlsph.body.body import Plane
from tlsph.sph import equations
from tlsph.sph.neighbours import build

LAM = 1.3
W, H = 40.0, 20.0


def _set(kind: str, size: float, planes=()):
    body = shapes.rectangle(W, H, size).with_symmetry(planes)  # the lattice's dp is size / 2
    parts = bp.lattice_particles(body, size / 2) if kind == "lattice" else bp.cell_particles(body)
    h = LAM * parts.dp
    nb = build(parts, h, "cubic", volume=parts.V, planes=tuple(planes) if planes else "none")
    return body, parts, nb, h


def _interior(parts, h, planes=()):
    """Particles farther than 4h from every free edge (a symmetry plane is no edge: its images fill the kernel):
    their neighbours' kernels are whole too, so their correction matrices are the interior's."""
    X = parts.X
    far = np.ones(len(X), bool)
    on_plane = {(p.axis, p.offset) for p in planes}
    for axis, lo, hi in ((0, 0.0, W), (1, 0.0, H)):
        if (axis, lo) not in on_plane:
            far &= X[:, axis] > lo + 4 * h
        far &= X[:, axis] < hi - 4 * h
    return far


CASES = [("lattice", ()), ("cells", ()), ("cells", (Plane(0, 0.0),)), ("cells", (Plane(1, 0.0),)),
         ("lattice", (Plane(0, 0.0), Plane(1, 0.0)))]


@pytest.mark.parametrize("kind, planes", CASES, ids=lambda v: str(v))
def test_a_linear_displacement_gives_f_exactly(kind, planes):
    body, parts, nb, h = _set(kind, 2.0, planes)
    # mirror-compatible (u_x odd about x = 0, u_y even; likewise for y = 0): a diagonal gradient, plus shear
    # terms only where no plane forbids them
    G = np.array([[2e-3, 0.0, 0.0], [0.0, -1e-3, 0.0], [0.0, 0.0, 0.0]])
    if not planes:
        G[0, 1], G[1, 0] = 5e-4, -7e-4
    u = parts.X @ G.T
    F = np.zeros((parts.n, 3, 3))
    equations.deformation_gradient(nb.pairs, u, F)
    err = np.max(np.abs(F - (np.eye(3) + G)))
    assert err <= 1e-12 * np.linalg.norm(G)


def _force_density(nb, parts, P):
    Q = np.zeros_like(P)
    equations.corrected_stress(P, nb.Ainv, Q)
    f = np.zeros((parts.n, 3))
    equations.stress_forces(nb.pairs, parts.V, Q, f)
    return f / parts.V[:, None]


@pytest.mark.parametrize("planes", [(), (Plane(0, 0.0), Plane(1, 0.0))], ids=["free", "quarter"])
def test_a_uniform_stress_gives_no_interior_force_on_the_lattice(planes):
    body, parts, nb, h = _set("lattice", 2.0, planes)
    # sigma_xy = 0 where a plane would flip its sign across the mirror
    s = np.array([[30.0, 0.0 if planes else 7.0, 0], [0.0 if planes else 7.0, -12.0, 0], [0, 0, 5.0]])
    P = np.tile(s, (parts.n, 1, 1))
    fd = _force_density(nb, parts, P)
    inner = _interior(parts, h, planes)
    assert inner.sum() > 20
    assert np.max(np.abs(fd[inner])) < 1e-9 * np.abs(s).max() / parts.dp


W2, H2 = 80.0, 60.0  # the irregular sets: large enough for an interior 4h from every edge at a 4 mm mesh


def _cells(size):
    parts = bp.cell_particles(shapes.rectangle(W2, H2, size))
    nb = build(parts, LAM * parts.dp, "cubic", volume=parts.V, planes="none")
    X = parts.X
    m = 4 * LAM * parts.dp
    inner = (X[:, 0] > m) & (X[:, 0] < W2 - m) & (X[:, 1] > m) & (X[:, 1] < H2 - m)
    return parts, nb, inner


def _forces(nb, parts, P):
    return _force_density(nb, parts, P) * parts.V[:, None]


def _uniform_error(size):
    """The rms interior force per particle [N per mm of thickness] of a uniform stress, and dp."""
    parts, nb, inner = _cells(size)
    s = np.array([[30.0, 7.0, 0], [7.0, -12.0, 0], [0, 0, 0]])
    f = _forces(nb, parts, np.tile(s, (parts.n, 1, 1)))
    return float(np.sqrt(np.mean(np.sum(f[inner] ** 2, axis=1)))), parts.dp


def _linear_errors(size):
    """For P = P0 + a linear field with div P = (5, 3) MPa/mm: the rms pointwise error of the force density
    f_i/V_i in the interior [MPa/mm], and the relative error of the weak divergence sum_i f_i phi_i against
    int div P phi dA, phi = (1 - r^2/R^2)^3 a bump of radius R = 20 mm in the middle (zero near every edge)."""
    parts, nb, inner = _cells(size)
    X = parts.X
    P = np.zeros((parts.n, 3, 3))
    P[:, 0, 0] = 10 + 3 * X[:, 0]
    P[:, 0, 1] = 2 * X[:, 1]
    P[:, 1, 0] = -X[:, 0]
    P[:, 1, 1] = -5 + 4 * X[:, 1]
    div = np.array([5.0, 3.0])
    fd = _force_density(nb, parts, P)
    point = float(np.sqrt(np.mean(np.sum((fd[inner, :2] - div) ** 2, axis=1))))
    R = 20.0
    r = np.linalg.norm(X[:, :2] - [W2 / 2, H2 / 2], axis=1)
    phi = np.where(r < R, (1 - (r / R) ** 2) ** 3, 0.0)
    weak = np.sum(fd[:, :2] * (parts.V * phi)[:, None], axis=0)
    exact = div * np.pi * R**2 / 4  # int_0^R (1 - r^2/R^2)^3 2 pi r dr = pi R^2 / 4
    return point, float(np.max(np.abs(weak - exact) / np.abs(exact))), parts.dp


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_a_uniform_stress_on_cell_centroids_leaves_a_force_that_falls_with_refinement():
    """The zeroth-order error of the corrected adjoint form on an irregular set (cell centroids of gmsh's
    unstructured triangles, unequal volumes): the interior force of a uniform stress, measured at mesh sizes 4,
    2, 1 mm (the same generator: the same irregularity). Measured: 0.45, 0.19, 0.038 N/mm rms at dp = 2.6, 1.3,
    0.66 mm (|sigma| = 30 MPa), i.e. 0.6 %, 0.5 %, 0.2 % of |sigma| dp: it falls, at first order or faster."""
    e = [x for x, _ in (_uniform_error(s) for s in (4.0, 2.0, 1.0))]
    assert e[0] > 1.5 * e[1] > 0 and e[1] > 1.5 * e[2] > 0


def test_a_linear_stress_divergence_converges_in_the_weak_sense():
    """On the irregular sets the adjoint form's force density is not pointwise consistent: its interior error
    does not fall under refinement (measured 0.47, 0.76, 0.76 MPa/mm at dp = 2.6, 1.3, 0.66 mm, against
    |div P| = 5.8 MPa/mm): the error of a uniform stress is a fraction of |sigma| dp per particle, so of |sigma| / dp
    in the density, which does not vanish. Its weak form does converge: sum_i f_i phi_i, which
    is -sum_i V_i P_i : grad phi_i exactly (the adjoint of the corrected gradient), matches int div P phi at an
    order of at least 2 (measured 1e-3, 1.3e-6, 1.1e-7 at dp = 2.6, 1.3, 0.66 mm): what an explicit
    dynamic solution, which integrates the forces against the motion, sees."""
    errs = [_linear_errors(s) for s in (4.0, 2.0, 1.0)]
    point = np.array([p for p, _, _ in errs])
    weak = np.array([w for _, w, _ in errs])
    dp = np.array([d for _, _, d in errs])
    order = np.polyfit(np.log(dp), np.log(weak), 1)[0]
    assert order >= 2.0, (weak, dp, order)
    assert point[-1] > 0.5 * point[1]  # the pointwise error does not fall (see above): a change would show here


if __name__ == "__main__":
    for s in (4.0, 2.0, 1.0):
        (eu, dp), (ep, ew, _) = _uniform_error(s), _linear_errors(s)
        print(f"mesh size {s:g} mm, dp {dp:.3g} mm: uniform stress rms |f_i| = {eu:.3e} N/mm; linear stress: "
              f"pointwise |f/V - div P| = {ep:.3e} MPa/mm, weak relative error {ew:.3e}")
