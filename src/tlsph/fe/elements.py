"""Finite elements as small classes: the gradient operators, weights and characteristic lengths of a mesh.

One class per element (the scikit-fem habit, ../shared/notes/style.md): class attributes declare what it is
(``name``, meshio's ``cell_type``, ``nodes`` per cell, integration ``points`` per cell, the dimension ``dim``,
whether it needs ``hourglass`` control), and one class method, :meth:`Element.operators`, turns reference points
(n, 3) and cells (m, k) into an :class:`Operators` tuple, vectorised over the cells. Everything is evaluated once,
in the reference configuration X (Total-Lagrangian, small strain); the per-step kernels that use the operators are
in :mod:`tlsph.fe.assembly`. Units: mm; 3D weights are volumes [mm^3], 2D weights areas per unit thickness [mm^2],
1D weights lengths per unit section [mm].

Elements (node a = 0..k-1 of a cell, counter-clockwise in 2D, VTK's order in 3D; X_a, Y_a, Z_a its reference
coordinates, x_a = (X_a, Y_a, Z_a)):

- :class:`Line2` (meshio "line"): the 1D bar's 2-node element on the x axis, dx = X_1 - X_0 > 0, one point,
  B = [-1/dx, 1/dx] (x components; y, z zero), w = dx, nodal weights dx/2, length dx. ``Line2.operators(..., dx=)``
  takes the bar's uniform spacing so that B_1 = 1.0/dx is the 1D solver's ``inv_dx`` bit for bit; with the
  difference form of :func:`tlsph.fe.assembly.displacement_gradient` the element strain is then
  ``(u[e+1, 0] - u[e, 0]) * inv_dx``, the operand order of :mod:`tlsph.fe.solver`.
- :class:`Tri3` (meshio "triangle"): the constant-strain triangle, one point. With (a, b, c) a cyclic permutation
  of (0, 1, 2) and the signed area 2A = (X_1 - X_0)(Y_2 - Y_0) - (X_2 - X_0)(Y_1 - Y_0),

      dN_a/dX = (Y_b - Y_c) / (2A),   dN_a/dY = (X_c - X_b) / (2A),   w = A,   nodal weights A/3.

- :class:`Quad4` (meshio "quad"): the bilinear quadrilateral with ONE point at the centre and Flanagan-Belytschko
  hourglass control (Flanagan & Belytschko 1981, IJNME 17:679-706, eq. 72 for gamma; Belytschko, Liu &
  Moran, *Nonlinear Finite Elements for Continua and Structures*, 2000, Sec. 8.7). The centre gradient equals FB's
  uniform (mean) gradient b_a = (1/A) integral(grad N_a) dA exactly in 2D:

      A = 1/2 [(X_2 - X_0)(Y_3 - Y_1) + (X_1 - X_3)(Y_2 - Y_0)]        (exact for the bilinear map, = 4 det J(0))
      b_x = 1/(2A) [Y_1 - Y_3, Y_2 - Y_0, Y_3 - Y_1, Y_0 - Y_2]
      b_y = 1/(2A) [X_3 - X_1, X_0 - X_2, X_1 - X_3, X_2 - X_0]
      gamma = 1/4 [h - (h . X) b_x - (h . Y) b_y],   h = (1, -1, 1, -1)   (FB's hourglass base vector)

  w = A. gamma is orthogonal to every linear field (gamma . 1 = 0, gamma . X = gamma . Y = 0, since b_x . X = 1,
  b_x . Y = 0, ...): this is FB's point, the hourglass force of :func:`tlsph.fe.assembly.hourglass_forces` acts on
  the non-linear part of the motion only, so the element keeps the patch test on any quad. On a parallelogram
  gamma = h/4. The nodal weights integral(N_a) dA (the row sums of the consistent mass over rho) are computed with
  2x2 Gauss quadrature, exact for the bilinear N_a det J; on a distorted quad they are not A/4 each.
- :class:`Tet4` (meshio "tetra"): the linear (constant-strain) tetrahedron, one point. With the edges
  e_k = x_k - x_0 (k = 1, 2, 3) the columns of J = dx/dxi and 6V = det J = e_1 . (e_2 x e_3) > 0 (VTK's order:
  node 3 on the side of the face 0-1-2 that its right-hand normal points to), the rows of J^-1 are the gradients of
  the barycentric coordinates N_1, N_2, N_3 (N_a = xi_a, x = x_0 + J xi):

      dN_1/dx = (e_2 x e_3) / (6V),   dN_2/dx = (e_3 x e_1) / (6V),   dN_3/dx = (e_1 x e_2) / (6V),
      dN_0/dx = -(dN_1/dx + dN_2/dx + dN_3/dx),   w = V,   nodal weights V/4.

- :class:`Hex8` (meshio "hexahedron", VTK's order: nodes 0-3 the face zeta = -1 counter-clockwise seen from
  zeta = +1, nodes 4-7 above them; corner (xi_a, eta_a, zeta_a) in {-1, 1}^3, N_a = 1/8 (1 + xi_a xi)(1 + eta_a
  eta)(1 + zeta_a zeta)): the trilinear hexahedron with ONE point and Flanagan-Belytschko hourglass control (FB
  1981 [mem]: the uniform gradient and the 3D base vectors Gamma_alpha; Belytschko, Liu & Moran 2000, Sec. 8.7).
  Its gradient is FB's uniform gradient, the mean of grad N_a over the exact volume of the trilinear map,

      V = integral(det J) dxi,     b_a = (1/V) integral(grad N_a) dV = (1/V) integral(adj(J)^T grad_xi N_a) dxi,

  both by 2x2x2 Gauss quadrature, which is exact here (det J, the cofactors of J and adj(J)^T grad_xi N_a are at
  most quadratic in each of xi, eta, zeta; FB write the same b_a = dV/dx_a / V in closed form; V is linear in each
  single nodal coordinate, which the tests use to check b_a by central differences). Unlike 2D, b_a is in general
  NOT the centre gradient J(0)^-T grad_xi N_a(0) (they agree on a parallelepiped): both reproduce linear fields
  (sum_a x_a (x) b_a = I), but only b_a passes the force patch test (sum_e V_e b_a^e = integral(grad N_a) dV over
  the support of N_a = 0 at an interior node: tests/test_fe_elements_3d.py shows the centre gradient failing it on
  the distorted grid). w = V; nodal weights
  integral(N_a) dV by the same quadrature (exact: N_a det J is at most cubic in each coordinate); not V/8 on a
  distorted hexahedron. FB's four hourglass base vectors are the nodal values of the products of the natural
  coordinates, and the hourglass shape vectors their parts orthogonal to the linear fields (FB 1981's 3D gamma,
  the form of quad4's eq. 72 with 1/8 for 1/4 [mem]):

      h^1 = eta zeta,  h^2 = zeta xi,  h^3 = xi eta,  h^4 = xi eta zeta   (at the corners),
      gamma^alpha = 1/8 [h^alpha - (h^alpha . X) b_x - (h^alpha . Y) b_y - (h^alpha . Z) b_z],   alpha = 1..4,

  (in VTK's order h^1 = (1, 1, -1, -1, -1, -1, 1, 1), FB's Gamma_1 in their node numbering, which is VTK's [mem])
  gamma^alpha . 1 = 0 and gamma^alpha . X = gamma^alpha . Y = gamma^alpha . Z = 0 on any hexahedron, so the
  hourglass forces of :func:`tlsph.fe.assembly.hourglass_forces_3d` vanish for linear fields; on a parallelepiped
  gamma^alpha = h^alpha / 8. The zero-energy modes of the one-point stress are, per component, the four fields
  u = h^alpha - (h^alpha . b_x) X - (h^alpha . b_y) Y - (h^alpha . b_z) Z (u . b = 0 for all three b; on a
  parallelepiped h^alpha itself): 12 in all, which the hourglass stiffness holds.

Characteristic length ``length`` for the stable step dt_e = length_e / c (c the P-wave speed of the element's
modulus M: 3D and plane strain lambda + 2 mu, plane stress E / (1 - nu^2); :func:`tlsph.fe.assembly.element_steps`): the
bound of one-point (uniform-strain) elements in the manner of Flanagan & Belytschko (1984, J. Appl. Mech. 51:35-40
[mem]), here with the smallest lumped nodal mass of the element (the row sums differ on a distorted quad):

    length_e = 2 sqrt(min_a integral(N_a) / (w_e (B:B)_e)),      (B:B)_e = sum_a |B_a|^2

(line2: dx; tri3: 2 / sqrt(3 B:B); quad4 on a square of side h: h / sqrt(2); tet4: 1 / sqrt(B:B); hex8 on a cube
of side h: h / sqrt(3)). It is a proof, not a fit: for any one-point element in 1D, 2D or 3D and 0 <= nu < 1/2
(lambda >= 0), eps : D : eps <= M max((tr eps)^2, eps : eps) <= M |u_e|^2 B:B
(D is linear in mu at fixed M, so its extremes are mu = 0 and mu = M/2; Cauchy-Schwarz on sum_a u_a (x) B_a,
whatever the dimension; M = lambda + 2 mu in 3D),
hence omega_e^2 <= M w B:B / (rho min_a integral(N_a)) = (2 c / length_e)^2, and the element eigenvalue inequality
(the assembled omega_max is at most the largest element omega_e, after Irons; Hughes, *The Finite Element
Method*, 1987, Ch. 9 [mem]) makes min_e dt_e a lower bound of the assembled limit 2 / omega_max on every mesh.
With the hourglass stiffness of :func:`tlsph.fe.assembly.hourglass_stiffness` the bound becomes
dt_e / sqrt(1 + alpha |gamma_e|^2 / 2) (:func:`tlsph.fe.assembly.element_steps` takes alpha); for hex8, whose
hourglass energy per component j is 1/2 k sum_alpha (gamma^alpha . u_j)^2 <= 1/2 k g_e |u_j|^2 with g_e the largest
eigenvalue of the 4 x 4 Gram matrix gamma^alpha . gamma^beta (|gamma|^2 of quad4's one vector; 1/8 on a cube, where
the four gamma^alpha = h^alpha / 8 are orthogonal), dt_e / sqrt(1 + alpha g_e / 2).

LS-DYNA's lengths of shell and 2D elements (LS-DYNA Theory Manual, "Time step control"; Ansys, "Characteristic
Length (LS-DYNA)"), 2A / longest edge for triangles and A / max(longest edge, longest diagonal) for quads, are no
such bound: on the grid of right triangles (squares split along a diagonal) 2A / longest edge lies 1.9 % (nu =
0.2) to 3.0 % (nu = 0.45) above the measured limit 2 / omega_max, so it is not used. Nor are its 3D lengths (the
smallest altitude 3V / largest face area of a tetrahedron, V / largest face area of a hexahedron): each lies 3 to
6 % above the measured limit on an undistorted grid. The factors between length_e / c and the measured limit are
stated in :mod:`tlsph.fe.assembly` and tested (tests/test_fe_elements.py, tests/test_fe_elements_3d.py).

Bad cells are refused with :class:`tlsph.errors.InputError` naming the first bad cell's index (and how many others
there are): a 2D cell with negative signed area (clockwise, inverted), with zero area (below 1e-12 of its longest
edge squared: collinear or repeated nodes), a quad whose bilinear map is not invertible (det J <= 0 at a corner:
not convex, or a repeated node), a line with X_1 <= X_0; a 3D cell with negative volume (inverted: a tetrahedron
whose node 3 lies below the face 0-1-2, a hexahedron whose faces 0-3 and 4-7 are swapped), with zero volume (below
1e-12 of its longest edge cubed: coplanar or repeated nodes), a hexahedron whose trilinear map is not invertible
(det J <= 0 at a corner: a folded or non-convex cell, or a repeated node). Cells are never reordered: a mesh written
clockwise is refused, not silently flipped.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import numpy as np

from tlsph.errors import InputError

ZERO_AREA = 1e-12
"""A 2D cell whose |area| is below this fraction of its longest edge squared has zero area (refused)."""
ZERO_VOLUME = 1e-12
"""A 3D cell whose |volume| is below this fraction of its longest edge cubed has zero volume (refused)."""


class Operators(NamedTuple):
    """What the kernels of :mod:`tlsph.fe.assembly` need of a mesh, per cell e and integration point p.

    Shapes: m cells, q points per cell, k nodes per cell. Flat integration-point arrays (F, sigma) are (m q, 3, 3)
    with the point (e, p) at row e q + p."""

    B: np.ndarray  # (m, q, k, 3): dN_a/dX at each point (unused dimensions zero) [1/mm]
    w: np.ndarray  # (m, q): integration weight, length or area per unit section or thickness [mm^dim]
    length: np.ndarray  # (m,): characteristic length of the stable step [mm]
    nodal_w: np.ndarray  # (m, k): integral(N_a) over the cell [mm^dim]: the consistent mass's row sums / rho
    gamma: np.ndarray  # FB hourglass vectors: quad4 (m, 4) (nodes); hex8 (m, 4, 8) (modes, nodes); else (m, 0)
    cells: np.ndarray  # (m, k) int64, C-contiguous: the cells, as the kernels take them (one compiled signature)

    @property
    def measure(self) -> np.ndarray:
        """Length or area of each cell, the sum of its weights (m,)."""
        return self.w.sum(axis=1)

    @property
    def n_cells(self) -> int:
        return self.B.shape[0]

    @property
    def n_points(self) -> int:
        """Integration points per cell."""
        return self.B.shape[1]


class Element:
    """An element type: metadata as class attributes and :meth:`operators` (see the module docstring)."""

    name: ClassVar[str]
    cell_type: ClassVar[str]  # meshio's name
    nodes: ClassVar[int]
    points: ClassVar[int]  # integration points per cell
    dim: ClassVar[int]
    hourglass: ClassVar[bool] = False

    @classmethod
    def operators(cls, points, cells, key: str = "body.file", value: object = None) -> Operators:
        """The :class:`Operators` of ``cells`` (m, k) int over ``points`` (n, 3) float [mm].

        A bad cell raises ``InputError(key, value, ...)`` naming its index (``key``, ``value``: the config key and
        value the mesh came from, e.g. "body.file" and the file name)."""
        X, c = cls._check(points, cells, key, value)
        return cls._operators(X, c, key, value)

    @classmethod
    def _check(cls, points, cells, key, value):
        X = np.asarray(points, dtype=float)
        c = np.asarray(cells)
        if X.ndim != 2 or X.shape[1] != 3:
            raise InputError(key, value, f"mesh points have shape {X.shape}; {cls.name} needs (n, 3)")
        if c.ndim != 2 or c.shape[1] != cls.nodes or not np.issubdtype(c.dtype, np.integer):
            raise InputError(key, value, f"cells of shape {c.shape} ({c.dtype}): {cls.name} cells are (m, "
                                         f"{cls.nodes}) node indices")
        if c.size and (c.min() < 0 or c.max() >= len(X)):
            raise InputError(key, value, f"cells name nodes outside 0..{len(X) - 1}")
        return X, np.array(c, dtype=np.int64, order="C")

    @classmethod
    def _operators(cls, X, c, key, value) -> Operators:  # pragma: no cover - abstract
        raise NotImplementedError


def _refuse(key, value, bad: np.ndarray, what: str, name: str) -> None:
    """Raise the InputError of the cells ``bad`` (a boolean mask), naming the first."""
    idx = np.flatnonzero(bad)
    if idx.size:
        k = idx.size - 1
        more = f" (and {k} other cell{'s' if k > 1 else ''})" if k else ""
        raise InputError(key, value, f"{name} cell {int(idx[0])}{more} {what}")


class Line2(Element):
    """The 2-node bar element on the x axis (the 1D solver's): B = [-1/dx, 1/dx], one point."""

    name = "line2"
    cell_type = "line"
    nodes = 2
    points = 1
    dim = 1

    @classmethod
    def operators(cls, points, cells, key: str = "body.file", value: object = None,
                  dx: float | None = None) -> Operators:
        """As :meth:`Element.operators`; ``dx`` [mm], when given, is the uniform spacing every element uses instead
        of X_1 - X_0 (the 1D solver's dx = 2L / n_x, whose 1.0/dx is its ``inv_dx``: the bits of its strain)."""
        X, c = cls._check(points, cells, key, value)
        length = X[c[:, 1], 0] - X[c[:, 0], 0]
        _refuse(key, value, ~(length > 0.0), "has X_1 <= X_0 (inverted or zero length): line cells run along +x",
                cls.name)
        if dx is not None:
            if not dx > 0.0:
                raise InputError(key, value, f"line2 spacing dx = {dx!r} must be positive")
            length = np.full(len(c), float(dx))
        m = len(c)
        inv = 1.0 / length  # element by element, the same division as the 1D solver's inv_dx = 1.0 / dx
        B = np.zeros((m, 1, 2, 3))
        B[:, 0, 0, 0] = -inv
        B[:, 0, 1, 0] = inv
        nodal = np.repeat((0.5 * length)[:, None], 2, axis=1)
        return Operators(B, length[:, None].copy(), length.copy(), nodal, np.zeros((m, 0)), c)


class Tri3(Element):
    """The constant-strain triangle, one integration point."""

    name = "tri3"
    cell_type = "triangle"
    nodes = 3
    points = 1
    dim = 2

    @classmethod
    def _operators(cls, X, c, key, value) -> Operators:
        x = X[c, 0]  # (m, 3)
        y = X[c, 1]
        two_a = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
        edges = np.stack([np.hypot(x[:, b] - x[:, a], y[:, b] - y[:, a]) for a, b in ((0, 1), (1, 2), (2, 0))], 1)
        lmax = edges.max(axis=1)
        _check_area(key, value, 0.5 * two_a, lmax, cls.name)
        m = len(c)
        B = np.zeros((m, 1, 3, 3))
        for a in range(3):
            b, d = (a + 1) % 3, (a + 2) % 3
            B[:, 0, a, 0] = (y[:, b] - y[:, d]) / two_a
            B[:, 0, a, 1] = (x[:, d] - x[:, b]) / two_a
        area = 0.5 * two_a
        nodal = np.repeat((area / 3.0)[:, None], 3, axis=1)
        return Operators(B, area[:, None].copy(), _bound_length(B, area, nodal), nodal, np.zeros((m, 0)), c)


class Quad4(Element):
    """The bilinear quadrilateral with one point at the centre and Flanagan-Belytschko hourglass vectors."""

    name = "quad4"
    cell_type = "quad"
    nodes = 4
    points = 1
    dim = 2
    hourglass = True

    HOURGLASS_BASE = np.array([1.0, -1.0, 1.0, -1.0])
    """FB's hourglass base vector h: the nodal values of xi eta at the corners (-1,-1), (1,-1), (1,1), (-1,1)."""
    CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])

    @classmethod
    def _operators(cls, X, c, key, value) -> Operators:
        x = X[c, 0]  # (m, 4)
        y = X[c, 1]
        area = 0.5 * ((x[:, 2] - x[:, 0]) * (y[:, 3] - y[:, 1]) + (x[:, 1] - x[:, 3]) * (y[:, 2] - y[:, 0]))
        side = np.stack([np.hypot(x[:, (a + 1) % 4] - x[:, a], y[:, (a + 1) % 4] - y[:, a]) for a in range(4)], 1)
        lmax = side.max(axis=1)
        _check_area(key, value, area, lmax, cls.name)
        # det J at each corner, proportional to the cross product of its two edges: all positive iff the bilinear
        # map is invertible (convex, counter-clockwise, no repeated node); a positive total area is not enough
        corner = np.empty_like(x)
        for a in range(4):
            n, p = (a + 1) % 4, (a - 1) % 4
            corner[:, a] = (x[:, n] - x[:, a]) * (y[:, p] - y[:, a]) - (x[:, p] - x[:, a]) * (y[:, n] - y[:, a])
        _refuse(key, value, ~(corner > ZERO_AREA * lmax[:, None] ** 2).all(axis=1),
                "is not convex or has a repeated node (det J <= 0 at a corner): the bilinear map is not invertible",
                cls.name)
        m = len(c)
        B = np.zeros((m, 1, 4, 3))
        inv2a = 1.0 / (2.0 * area)
        for a in range(4):
            n, p = (a + 1) % 4, (a - 1) % 4
            B[:, 0, a, 0] = (y[:, n] - y[:, p]) * inv2a
            B[:, 0, a, 1] = (x[:, p] - x[:, n]) * inv2a
        h = cls.HOURGLASS_BASE
        hx = x @ h
        hy = y @ h
        gamma = 0.25 * (h[None, :] - hx[:, None] * B[:, 0, :, 0] - hy[:, None] * B[:, 0, :, 1])
        nodal = cls.nodal_weights(x, y)
        return Operators(B, area[:, None].copy(), _bound_length(B, area, nodal), nodal, gamma, c)

    @classmethod
    def nodal_weights(cls, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """integral(N_a) dA (m, 4) by 2x2 Gauss quadrature (exact: N_a det J is at most biquadratic)."""
        g = 1.0 / np.sqrt(3.0)
        out = np.zeros_like(x)
        for xi in (-g, g):
            for eta in (-g, g):
                N = 0.25 * (1 + cls.CORNERS[:, 0] * xi) * (1 + cls.CORNERS[:, 1] * eta)
                dxi = 0.25 * cls.CORNERS[:, 0] * (1 + cls.CORNERS[:, 1] * eta)
                deta = 0.25 * cls.CORNERS[:, 1] * (1 + cls.CORNERS[:, 0] * xi)
                det = (x @ dxi) * (y @ deta) - (x @ deta) * (y @ dxi)
                out += det[:, None] * N[None, :]
        return out


class Tet4(Element):
    """The linear (constant-strain) tetrahedron, one integration point."""

    name = "tet4"
    cell_type = "tetra"
    nodes = 4
    points = 1
    dim = 3

    EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))

    @classmethod
    def _operators(cls, X, c, key, value) -> Operators:
        x = X[c]  # (m, 4, 3)
        e1 = x[:, 1] - x[:, 0]
        e2 = x[:, 2] - x[:, 0]
        e3 = x[:, 3] - x[:, 0]
        c23 = np.cross(e2, e3)  # the rows of det(J) J^-1: the cofactors, no inversion
        c31 = np.cross(e3, e1)
        c12 = np.cross(e1, e2)
        six_v = np.einsum("ei,ei->e", e1, c23)
        lmax = np.stack([np.linalg.norm(x[:, b] - x[:, a], axis=1) for a, b in cls.EDGES], 1).max(axis=1)
        _check_volume(key, value, six_v / 6.0, lmax, "is inverted (negative volume: node 3 lies below the face "
                      "0-1-2, against its right-hand normal)", cls.name)
        m = len(c)
        B = np.zeros((m, 1, 4, 3))
        B[:, 0, 1] = c23 / six_v[:, None]
        B[:, 0, 2] = c31 / six_v[:, None]
        B[:, 0, 3] = c12 / six_v[:, None]
        B[:, 0, 0] = -(B[:, 0, 1] + B[:, 0, 2] + B[:, 0, 3])
        vol = six_v / 6.0
        nodal = np.repeat((vol / 4.0)[:, None], 4, axis=1)
        return Operators(B, vol[:, None].copy(), _bound_length(B, vol, nodal), nodal, np.zeros((m, 0)), c)


class Hex8(Element):
    """The trilinear hexahedron with one point, FB's uniform gradient and Flanagan-Belytschko hourglass vectors."""

    name = "hex8"
    cell_type = "hexahedron"
    nodes = 8
    points = 1
    dim = 3
    hourglass = True

    CORNERS = np.array([[-1.0, -1.0, -1.0], [1.0, -1.0, -1.0], [1.0, 1.0, -1.0], [-1.0, 1.0, -1.0],
                        [-1.0, -1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]])
    """(xi_a, eta_a, zeta_a) of the nodes in VTK's (and FB's) order."""
    HOURGLASS_BASE = np.stack([CORNERS[:, 1] * CORNERS[:, 2], CORNERS[:, 2] * CORNERS[:, 0],
                               CORNERS[:, 0] * CORNERS[:, 1], CORNERS[:, 0] * CORNERS[:, 1] * CORNERS[:, 2]])
    """FB's four hourglass base vectors h^alpha (4, 8): eta zeta, zeta xi, xi eta, xi eta zeta at the corners."""
    EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7))

    @classmethod
    def shape(cls, xi: np.ndarray):
        """N_a (8,) and dN_a/dxi (8, 3) at the natural point ``xi`` (3,)."""
        C = cls.CORNERS
        f = 1.0 + C * xi[None, :]  # (8, 3): 1 + xi_a xi, 1 + eta_a eta, 1 + zeta_a zeta
        N = 0.125 * f[:, 0] * f[:, 1] * f[:, 2]
        dN = 0.125 * np.stack([C[:, 0] * f[:, 1] * f[:, 2], C[:, 1] * f[:, 0] * f[:, 2],
                               C[:, 2] * f[:, 0] * f[:, 1]], axis=1)
        return N, dN

    @classmethod
    def jacobian(cls, x: np.ndarray, xi: np.ndarray):
        """J (m, 3, 3), J_ik = dx_i/dxi_k, and its determinant (m,) at ``xi`` for the cells' coordinates x (m, 8, 3)."""
        _, dN = cls.shape(xi)
        J = np.einsum("mai,ak->mik", x, dN)
        return J, np.linalg.det(J)

    @classmethod
    def _operators(cls, X, c, key, value) -> Operators:
        x = X[c]  # (m, 8, 3)
        m = len(c)
        g = 1.0 / np.sqrt(3.0)
        vol = np.zeros(m)
        grad = np.zeros((m, 8, 3))  # integral(grad N_a) dV
        nodal = np.zeros((m, 8))  # integral(N_a) dV
        for xi in cls.CORNERS * g:  # the 2x2x2 Gauss points (weights 1): exact for these integrands
            N, dN = cls.shape(xi)
            J = np.einsum("mai,ak->mik", x, dN)
            # the rows of adj(J) = det(J) J^-1 are cross products of J's columns (no inversion): grad N_a det J =
            # adj(J)^T dN_a/dxi, a polynomial the quadrature integrates exactly
            adj = np.stack([np.cross(J[:, :, 1], J[:, :, 2]), np.cross(J[:, :, 2], J[:, :, 0]),
                            np.cross(J[:, :, 0], J[:, :, 1])], axis=1)  # (m, k, i)
            det = np.einsum("mi,mi->m", J[:, :, 0], adj[:, 0])
            vol += det
            grad += np.einsum("ak,mki->mai", dN, adj)
            nodal += det[:, None] * N[None, :]
        lmax = np.stack([np.linalg.norm(x[:, b] - x[:, a], axis=1) for a, b in cls.EDGES], 1).max(axis=1)
        _check_volume(key, value, vol, lmax, "is inverted (negative volume: its faces 0-1-2-3 and 4-5-6-7 are "
                      "swapped, or it is written in mirror order)", cls.name)
        # det J at each corner (1/8 of the triple product of its three edges): all positive iff the map is locally
        # invertible at the corners (no fold, no repeated node); a positive total volume is not enough
        corner = np.stack([cls.jacobian(x, xi)[1] for xi in cls.CORNERS], 1)
        _refuse(key, value, ~(corner > 0.125 * ZERO_VOLUME * lmax[:, None] ** 3).all(axis=1),
                "is folded, not convex or has a repeated node (det J <= 0 at a corner): the trilinear map is not "
                "invertible", cls.name)
        B = np.zeros((m, 1, 8, 3))
        B[:, 0] = grad / vol[:, None, None]
        h = cls.HOURGLASS_BASE  # (4, 8)
        hx = np.einsum("maj,ka->mkj", x, h)  # (m, 4, 3): h^alpha . X_j
        gamma = 0.125 * (h[None, :, :] - np.einsum("mkj,maj->mka", hx, B[:, 0]))  # (m, 4, 8)
        return Operators(B, vol[:, None].copy(), _bound_length(B, vol, nodal), nodal, gamma, c)

    @classmethod
    def centre_gradient(cls, points, cells) -> np.ndarray:
        """J(0)^-T grad_xi N_a(0) (m, 8, 3), the gradient at the centre: not the element's (FB's uniform gradient
        b_a differs from it on a non-parallelepiped); for comparison (tests)."""
        x = np.asarray(points, dtype=float)[np.asarray(cells)]
        _, dN = cls.shape(np.zeros(3))
        J, _ = cls.jacobian(x, np.zeros(3))
        return np.einsum("ak,mki->mai", dN, np.linalg.inv(J))


def _bound_length(B, area, nodal):
    """2 sqrt(min_a integral(N_a) / (w B:B)) of one-point cells (the module docstring's bound), w the area or
    volume."""
    bb = np.einsum("epaj,epaj->e", B, B)
    return 2.0 * np.sqrt(nodal.min(axis=1) / (area * bb))


def _check_area(key, value, area, lmax, name):
    _refuse(key, value, area < 0.0, "is inverted (negative signed area: its nodes run clockwise)", name)
    _refuse(key, value, ~(area > ZERO_AREA * lmax ** 2), "has zero area (collinear or repeated nodes)", name)


def _check_volume(key, value, volume, lmax, inverted, name):
    _refuse(key, value, volume < 0.0, inverted, name)
    _refuse(key, value, ~(volume > ZERO_VOLUME * lmax ** 3), "has zero volume (coplanar or repeated nodes)", name)


ELEMENTS: dict[str, type[Element]] = {cls.name: cls for cls in (Line2, Tri3, Quad4, Tet4, Hex8)}
"""The element classes by name: "line2", "tri3", "quad4", "tet4", "hex8"."""

_BY_CELL_TYPE = {cls.cell_type: cls for cls in ELEMENTS.values()}


def for_cell_type(cell_type: str, key: str = "body.file", value: object = None) -> type[Element]:
    """The element class of meshio's cell type ("line", "triangle", "quad", "tetra", "hexahedron"); another type
    raises an InputError naming ``key`` and ``value`` and the types there are."""
    try:
        return _BY_CELL_TYPE[cell_type]
    except KeyError:
        raise InputError(key, value, f"cells of type {cell_type!r}: the FE elements are "
                                     + ", ".join(f"{t} ({c.name})" for t, c in _BY_CELL_TYPE.items())) from None


__all__ = ["ELEMENTS", "Element", "Hex8", "Line2", "Operators", "Quad4", "Tet4", "Tri3", "ZERO_AREA", "ZERO_VOLUME",
           "for_cell_type"]
