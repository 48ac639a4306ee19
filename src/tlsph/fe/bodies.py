"""Explicit finite elements of a 2D body (a mesh file or a gmsh shape of triangles or quadrilaterals) or a 3D body
(a mesh of tetrahedra or hexahedra), as a :class:`tlsph.time.integrate.Model`: the reference that SPH is measured
against on the same body.

Set-up, from a :class:`tlsph.problem.bodies.BodyParams` (the elements of :mod:`tlsph.fe.elements`, the kernels of
:mod:`tlsph.fe.assembly`):

1. the mesh's nodes are the points; the cells' element class (``tri3`` for meshio's triangles, ``quad4`` for its
   quads, ``tet4`` for its tetra, ``hex8`` for its hexahedra) gives the gradient operators, weights and
   characteristic lengths once, in the reference configuration (inverted and zero-area or zero-volume cells are
   refused naming the cell);
2. lumped mass: the row sums of the consistent mass, rho integral(N_a) dA per node and cell;
3. the prescribed DOFs: each ``[[bc]]`` acts on the **nodes** of its region (an edge: its segments' nodes; a node
   set: its nodes; a cell set: its cells' nodes): an FE body has no layers (``bc.layer`` is SPH's); a symmetry
   plane holds the normal DOF of the nodes on it (the mirror's condition). Conflicts and empty regions are refused
   as SPH refuses them;
4. per step: F = I + grad u at each integration point (:func:`tlsph.fe.assembly.deformation_gradient_2d`, in 3D
   :func:`tlsph.fe.assembly.deformation_gradient`; plane stress sets F_zz from sigma_zz = 0,
   :func:`tlsph.physics.materials.plane_stress_strain`), the material update
   (:func:`tlsph.physics.materials.update_tensor`: the law, its equivalent strain, local or nonlocal drive), the
   internal forces f = -sum w sigma . B (:func:`tlsph.fe.assembly.internal_forces_2d`, in 3D
   :func:`tlsph.fe.assembly.internal_forces`), the bulk viscosity (below) and, for quad4 and hex8, the
   Flanagan-Belytschko stiffness hourglass forces (:func:`tlsph.fe.assembly.hourglass_forces`, hex8's four modes
   :func:`tlsph.fe.assembly.hourglass_forces_3d`), each in its own channel.

Force channels: ``stress``, ``viscosity`` (bulk viscosity), ``stabilisation`` (quad4's and hex8's hourglass forces: their
work is booked in the ledger as SPH's stabilisation is). **The hourglass forces fade with (1 - omega)** in a
softening element, as SPH's stabilisation does (a broken element keeps no hourglass stiffness that would carry load
across the crack); their stiffness is alpha = ``solver.hourglass`` of :func:`tlsph.fe.assembly.hourglass_stiffness`.

Bulk viscosity (DYNA3D / LS-DYNA, as the 1D solver's, per element): with the volumetric strain rate
r = (tr eps^{n+1} - tr eps^n) / dt (in 2D the in-plane trace) and l = sqrt(A) (in 3D cbrt(V)) the element's size,

    sigma_v = rho l (q1 l |r| r + q2 c r) I_d,   acting where r < 0 (or everywhere with bulk_viscosity_in_tension);

its forces go into the viscosity channel. The stable step is min_e of the element's bound dt0_e
(:func:`tlsph.fe.assembly.element_steps`, hourglass included: a proven lower bound of the assembled limit)
shortened where the viscosity acts by c / (Q_e + sqrt(Q_e^2 + c^2)), Q_e = q2 c + q1 l_e |r_e| (the 1D solver's
form).

Nonlocal damage (``solver.regularisation = "nonlocal"``): the equivalent strain of every integration point
(:func:`tlsph.physics.strains.equivalent_strain_field`) averaged with the normalised weights of
:func:`tlsph.physics.regularisation.body_weights` over the integration points of the body (built once, a sparse
matrix), drives the damage; the strain that sets the stress stays local.

2D sums are per unit thickness (weights are areas): the History multiplies energies, the probes forces, by the
thickness (``section`` = 1/t), as for SPH; 3D weights are volumes, the sums totals. The P-wave modulus of the step
is E/(1 - nu^2) in plane stress, lambda + 2 mu in plane strain and 3D. Units: mm, tonne, s, N, MPa, mJ.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph import log
from tlsph.errors import InputError
from tlsph.fe import assembly
from tlsph.fe.elements import for_cell_type
from tlsph.physics import damage, materials, regularisation, strains
from tlsph.physics.materials import MaterialParams, PointState
from tlsph.problem.bodies import BodyParams, check_reaction_probes, prescribe
from tlsph.problem.measures import von_mises
from tlsph.problem.params import FEParams
from tlsph.time.integrate import Boundary, Timer


class Viscosity(NamedTuple):
    """Parameters of :func:`_bulk_viscosity` [tonne/mm^3, mm/s]."""

    rho: float
    c: float
    q1: float
    q2: float
    on: bool
    tension: bool
    dim: int  # 2: the in-plane volumetric strain and stress; 3: the whole


@nb.njit(cache=True, parallel=True)
def _bulk_viscosity(F, tr_prev, rate, sig_v, size, dt0, bv, dt):
    """The volumetric strain rate r_e (2D: in-plane), the viscous stress sigma_v = rho l (q1 l |r| r + q2 c r) on
    the diagonal (2D: in-plane) where it acts (see the module docstring; l = ``size``, the cell's V^(1/dim)), and the
    stable step min_e of dt0_e shortened by c / (Q_e + sqrt(Q_e^2 + c^2)) where it acts (dt0_e the elastic bound
    of the element, hourglass included)."""
    rho = bv.rho  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    c = bv.c
    q1 = bv.q1
    q2 = bv.q2
    on = bv.on
    tension = bv.tension
    dim = bv.dim
    m = F.shape[0]
    out = np.empty(m)
    for e in nb.prange(m):
        tr = (F[e, 0, 0] - 1.0) + (F[e, 1, 1] - 1.0)
        if dim == 3:
            tr += F[e, 2, 2] - 1.0
        r = (tr - tr_prev[e]) / dt if dt > 0.0 else 0.0
        tr_prev[e] = tr
        rate[e] = r
        s = 0.0
        shorten = 1.0
        if on and (r < 0.0 or tension):
            le = size[e]
            a = abs(r)
            s = rho * le * (q1 * le * a * r + q2 * c * r)
            q = q2 * c + q1 * le * a
            shorten = c / (q + math.sqrt(q * q + c * c))
        for i in range(3):
            for j in range(3):
                sig_v[e, i, j] = 0.0
        sig_v[e, 0, 0] = s
        sig_v[e, 1, 1] = s
        if dim == 3:
            sig_v[e, 2, 2] = s
        out[e] = dt0[e] * shorten
    return out.min() if m else np.inf


class FEBodyModel:
    """Fixed data and operators of one explicit FE run of a 2D or 3D body (see the module docstring)."""

    channels = ("stress", "viscosity", "stabilisation")
    point = "node"

    @staticmethod
    def work_estimate(n_x: int, dimension: int, n_points: int, lam: float | None) -> int:
        """Cells per step, estimated from the nodes (a triangle mesh has about two per node, a tetrahedral one
        about six: the upper ends, quads and hexahedra have one)."""
        return (2 if dimension < 3 else 6) * n_points

    AXIS_FIELDS = 0
    """A body has no axis profile."""
    SNAPSHOT_BYTES = 0
    """No particle snapshots (particles.vtkhdf is SPH's)."""
    STATE_BYTES = 1000
    """Bytes per node of the state a checkpoint holds in 2D: the nodes' arrays (u, v, v_half, x, three force
    channels and their next values) and the material of the node's share of the cells (F, eps, sig and the scalars
    at each integration point). Measured (numpy's bytes of the state, 2026-12-24): 913-920 B per node on the L
    panel's triangle meshes (two cells per node), 576-620 B on its quad meshes; writing a checkpoint peaked at
    1.6 times the state (tracemalloc), which the estimate's two copies cover."""
    STATE_BYTES_3D = 2200
    """The same in 3D: 1966 B per node on the 3D bar's tetrahedra (about six cells per node), 528 B on its
    hexahedra; writing peaked at 3192 B per node."""

    @staticmethod
    def state_bytes(dimension: int) -> int:
        """Bytes per node of the state a checkpoint holds (:data:`STATE_BYTES`, :data:`STATE_BYTES_3D`)."""
        return FEBodyModel.STATE_BYTES if dimension < 3 else FEBodyModel.STATE_BYTES_3D
    BYTES_PER_NODE = 1600
    """The model's arrays per node: the operators, the node -> cell CSR, the material state and the scratch arrays
    of about two triangles (one quad) per node."""
    BYTES_PER_NODE_3D = 4800
    """The same in 3D: about six tetrahedra (one hexahedron, whose hourglass arrays weigh more) per node."""

    @staticmethod
    def memory_parts(n_x: int, dimension: int, n_points: int, lam: float | None,
                     nonlocal_reach: float | None = None) -> dict[str, tuple[int, str]]:
        """Bytes of the model's arrays by part (``n_points`` the nodes; ``nonlocal_reach`` the support radius over
        the element size): :data:`BYTES_PER_NODE` per node, and with nonlocal damage the weights, pi reach^2 x 2
        entries per cell of 16 B (index and weight) kept, 48 B while they are built."""
        per = FEBodyModel.BYTES_PER_NODE if dimension < 3 else FEBodyModel.BYTES_PER_NODE_3D
        parts = {"nodes and elements": (n_points * per, "the mesh (body.file or body.parameters)")}
        if nonlocal_reach is not None:
            cells = FEBodyModel.work_estimate(n_x, dimension, n_points, lam)
            ball = math.pi * nonlocal_reach ** 2 if dimension < 3 else 4.0 / 3.0 * math.pi * nonlocal_reach ** 3
            entries = int(cells * (ball + 1))
            parts["nonlocal weights"] = (entries * 48, f"about {entries} pairs of integration points within the "
                                         "weight's reach: the mesh, material.nonlocal_length, "
                                         "material.nonlocal_truncation")
        return parts

    def __init__(self, params: BodyParams, material: MaterialParams, solver: FEParams):
        self.params, self.material, self.solver = params, material, solver
        body = params.body
        if body.dim not in (2, 3) or not body.is_mesh:
            raise InputError("solver.method", "fe", f"explicit FE of a body is built for meshes of 2D cells "
                             f"(triangles, quads) or 3D cells (tetrahedra, hexahedra); this body is {body.dim}D"
                             + (f" ({body.cell_type} cells)" if body.is_mesh else " and has no cells"))
        self.element = for_cell_type(body.cell_type, *params.source)
        if self.element.dim != body.dim:
            raise InputError("solver.method", "fe", f"explicit FE of a {body.dim}D body needs {body.dim}D cells; "
                             f"its cells are {body.cell_type} ({self.element.name}, {self.element.dim}D)")
        self.dim = dim = body.dim
        X = np.ascontiguousarray(body.points, dtype=float)
        cells = np.ascontiguousarray(body.cells, dtype=np.int64)
        self.X, self.cells = X, cells
        self.ops = self.element.operators(X, cells, *params.source)  # (a bad cell is named with its source)
        n = self.n = len(X)
        m = self.ne = len(cells)
        self.nq = m * self.ops.n_points
        self.csr = assembly.node_element_csr(cells, n)
        self.mass = assembly.lumped_mass(cells, self.ops, material.density, n)
        self.V = self.ops.measure.copy()  # cell areas [mm^2] or volumes [mm^3]: the material points' measures
        self.centroids = np.einsum("eak,ea->ek", X[cells], self.ops.nodal_w) / self.V[:, None]
        # each cell's size [mm], V^(1/dim) (the bulk viscosity's length), and the mesh's typical one
        self.size = np.sqrt(self.V) if dim == 2 else np.cbrt(self.V)
        self.dp = float(np.sqrt(np.mean(self.V)) if dim == 2 else np.cbrt(np.mean(self.V)))
        self.section = 1.0 / params.scale
        self.c_e = material.c_e
        plane_stress = dim == 2 and params.plane == "stress"
        lam, mu = material.lam, material.mu
        self._plane_k = lam / (lam + 2.0 * mu) if plane_stress else None
        # the P-wave modulus of the element's in-plane state: plane strain lambda + 2 mu, plane stress E/(1 - nu^2)
        self.modulus = 4.0 * mu * (lam + mu) / (lam + 2.0 * mu) if plane_stress else lam + 2.0 * mu
        self.c = math.sqrt(self.modulus / material.density)
        alpha = float(solver.hourglass) if self.element.hourglass else 0.0
        self.hourglass_k = (assembly.hourglass_stiffness(self.ops, self.modulus, alpha)
                            if self.element.hourglass else None)
        self.dt0 = assembly.element_steps(self.ops, self.modulus, material.density, alpha)
        self._bv = Viscosity(material.density, self.c, solver.bulk_q1, solver.bulk_q2, solver.bulk_viscosity,
                             solver.bulk_viscosity_in_tension, dim)
        self._law = material.law_params
        closure = damage.closure_warning(self._law)
        if closure:
            log.notice(f"WARNING: {closure}")
        self.nonlocal_ = material.nonlocal_ if solver.regularisation == "nonlocal" else None
        self.weights = None
        if self.nonlocal_ is not None:
            regularisation.check_nonlocal_length(self.nonlocal_, body)
            warn = regularisation.spacing_warning(self.nonlocal_, self.V, body.dim)
            if warn:
                log.notice(f"WARNING: {warn}")
            if self.nonlocal_.visibility and dim != 2:
                raise InputError("material.nonlocal_visibility", True, "is built for 2D bodies (the boundary's "
                                 "edges); this body is 3D")
            self.weights = regularisation.body_weights(self.centroids, self.V, self.nonlocal_,
                                                       visibility=body if self.nonlocal_.visibility else None)
        self._conditions(params)
        # cells that keep elastic (body.elastic_regions): their drive is held at 0, so kappa and omega stay 0
        held = np.zeros(m, bool)
        for r in params.elastic_regions:
            held[np.asarray(body.cell_sets[r], np.int64)] = True
        self._held = np.repeat(held, self.ops.n_points) if held.any() else None
        # scratch arrays every step overwrites before reading
        self._F = np.zeros((self.nq, 3, 3))
        self._Q = assembly.hourglass_buffers(self.ops) if self.element.hourglass else np.zeros((m, 2))
        self._hourglass = assembly.hourglass_kernel(self.ops) if self.element.hourglass else None
        self._defgrad = assembly.deformation_gradient_2d if dim == 2 else assembly.deformation_gradient
        self._forces = assembly.internal_forces_2d if dim == 2 else assembly.internal_forces
        self._hg_energy = np.zeros(m)
        self._fade = np.ones(m)
        self.n_axis = 0

    # -- boundary conditions ------------------------------------------------------------------------------------------
    def nodes_of(self, region: str) -> np.ndarray:
        """The nodes a region names: an edge's segment nodes, a node set's nodes, a cell set's cells' nodes."""
        body = self.params.body
        if region in body.facet_sets:
            return np.unique(np.asarray(body.facet_sets[region]))
        if region in body.node_sets:
            return np.unique(np.asarray(body.node_sets[region]))
        return np.unique(self.cells[np.asarray(body.cell_sets[region])])

    def _conditions(self, params: BodyParams) -> None:
        body = params.body
        n = self.n
        free = np.ones((n, 3))
        free[:, body.dim:] = 0.0
        lo, hi = body.bounds()
        tol = 1e-9 * float(np.max(hi - lo))
        for pl in body.symmetry:  # the mirror holds the normal motion of the nodes on the plane
            free[np.abs(self.X[:, pl.axis] - pl.offset) <= tol, pl.axis] = 0.0
        selected = []
        for c in params.conditions:
            idx = self.nodes_of(c.region)
            if len(idx) == 0:
                raise InputError(f"bc.{c.index}.region", c.region, "selects no node of the mesh")
            selected.append(idx)
        self.groups = prescribe(params.conditions, selected, free, "node")
        self.free = free
        self.v_dir = np.zeros((n, 3))
        self.region_index = {c.region: idx for c, idx in zip(params.conditions, selected)}
        check_reaction_probes(params.probes, free, self.particles_of, body.dim)

    def boundary(self, ramp_time: float = 0.0) -> Boundary:
        """The conditions' groups, each with its time function (``ramp_time``, the bar's, is not used)."""
        return Boundary(self.free, self.v_dir, 0.0, self.groups)

    def particles_of(self, region: str) -> np.ndarray:
        """The nodes of a region (the probes' name for the points that carry u)."""
        return self.region_index.get(region, self.nodes_of(region))

    # -- what the probes read -------------------------------------------------------------------------------------------
    @property
    def node_X(self) -> np.ndarray:
        """Reference positions of the points that carry u (the nodes)."""
        return self.X

    @property
    def material_X(self) -> np.ndarray:
        """Reference positions of the material points (the cells' centroids)."""
        return self.centroids

    @property
    def material_points(self) -> np.ndarray:
        """Indices of the body's material points (every cell)."""
        return np.arange(self.ne)

    def material_u(self, u: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """The displacement at material points ``idx``: the mean of their cells' nodes (the centroid's value for a
        triangle)."""
        return u[self.cells[idx]].mean(axis=1)

    def nodal_stress(self, ms: dict) -> np.ndarray:
        """The lumped L2 projection of the cells' stress onto the nodes (n, 3, 3) [MPa]:
        sigma_i = sum_(e, a: n_a = i) integral(N_a)_e sigma_e / sum integral(N_a)_e (the consistent projection
        with the mass matrix lumped by row sums; Hinton & Campbell 1974). One point per cell."""
        sig = ms["sig"].reshape(self.ne, -1, 3, 3).mean(axis=1)
        w = self.ops.nodal_w  # (m, k)
        num = np.zeros((self.n, 9))
        np.add.at(num, self.cells.ravel(), (w[:, :, None] * sig.reshape(self.ne, 1, 9)).reshape(-1, 9))
        den = np.bincount(self.cells.ravel(), weights=w.ravel(), minlength=self.n)
        return (num / np.maximum(den, 1e-300)[:, None]).reshape(self.n, 3, 3)

    def snapshot(self, ms: dict, u: np.ndarray) -> dict[str, np.ndarray]:
        """The mesh's fields for mesh.vtkhdf (:func:`tlsph.io.vtk.write_mesh_vtkhdf`), copies: the nodes' "X"
        (n, 3) and "u" (n, 3) [mm]; per cell, the mean over its integration points (tri3 and quad4 have one) of
        "omega", "sigma" (m, 3, 3) [MPa], "eps" (m, 3, 3), "kappa", "U" and "dissipated" (the stress work density
        minus U) [mJ/mm^3], and "mises", the von Mises stress of that mean stress [MPa]."""
        m = self.ne

        def cell(a: np.ndarray) -> np.ndarray:
            a = np.asarray(a)
            return a.reshape(m, -1, *a.shape[1:]).mean(axis=1)

        sig = cell(ms["sig"])
        return {"X": self.X.copy(), "u": np.array(u, dtype=float, copy=True), "omega": cell(ms["omega"]),
                "sigma": sig, "eps": cell(ms["eps"]), "mises": von_mises(sig), "kappa": cell(ms["kappa"]),
                "U": cell(ms["U"]), "dissipated": cell(ms["work"] - ms["U"])}

    # -- Model protocol -------------------------------------------------------------------------------------------
    def init_material(self) -> dict[str, np.ndarray]:
        st = materials.point_state(self.nq, tensor=True)
        ms = {"F": np.tile(np.eye(3), (self.nq, 1, 1)), "eps": st.eps, "sig": st.sig, "kappa": st.kappa,
              "omega": st.omega, "U": st.U, "work": st.work, "tr_prev": np.zeros(self.ne), "rate": np.zeros(self.ne),
              "sig_v": np.zeros((self.ne, 3, 3)), "hourglass_energy": np.zeros(self.ne),
              "dt_crit": np.array([float(self.dt0.min())])}
        if self.weights is not None or self._held is not None:
            ms["e_eq"] = np.zeros(self.nq)
        if self.weights is not None:
            ms["ebar"] = np.zeros(self.nq)
        if self._law.code != 0:  # the Y d(omega) check of the damage dissipation (as the 1D solver's)
            ms.update(Y=np.zeros(self.nq), omega_prev=np.zeros(self.nq), dissipated_Y=np.zeros(self.nq))
        return ms

    @staticmethod
    def point_state(ms: dict) -> PointState:
        return PointState(ms["eps"], ms["sig"], ms["kappa"], ms["omega"], ms["U"], ms["work"])

    def stable_dt(self, ms: dict) -> float:
        return float(ms["dt_crit"][0])

    def forces(self, ms: dict, u, v, x, t, dt, f, timer: Timer | None = None) -> None:
        """One evaluation: f[0] stress, f[1] bulk viscosity, f[2] hourglass (zero for triangles and tetrahedra)."""
        F = ms["F"]
        self._defgrad(u, self.cells, self.ops.B, F)
        if self._plane_k is not None:
            materials.plane_stress_strain(F, self._plane_k)
        if timer:
            timer("deformation_gradient")
        ms["dt_crit"][0] = _bulk_viscosity(F, ms["tr_prev"], ms["rate"], ms["sig_v"], self.size, self.dt0,
                                           self._bv, float(dt))
        if timer:
            timer("_bulk_viscosity")
        drive = materials.NO_DRIVE
        if self.weights is not None:
            strains.equivalent_strain_field(F, self._law, ms["e_eq"])
            regularisation.nonlocal_average(self.weights, ms["e_eq"], ms["ebar"])
            drive = ms["ebar"]
            if timer:
                timer("nonlocal_average")
        if self._held is not None:  # the elastic regions: no drive (the local one, when no average, computed here)
            if self.weights is None:
                strains.equivalent_strain_field(F, self._law, ms["e_eq"])
                drive = ms["e_eq"]
            drive[self._held] = 0.0
        materials.update_tensor(F, drive, self.point_state(ms), self.material.elastic, self._law)
        if timer:
            timer("update_tensor")
        if "dissipated_Y" in ms:
            regularisation.release_rate_work_tensor(ms["eps"], ms["omega"], ms["Y"], ms["omega_prev"],
                                                    ms["dissipated_Y"], self.material.lam, self.material.mu,
                                                    self._law.compression)
        self._forces(ms["sig"], self.ops.B, self.ops.w, self.csr, f[0])
        bv = self._bv
        if bv.on and (bv.tension or ms["rate"].min() < 0.0):  # a cell whose viscosity acts: its forces
            self._forces(ms["sig_v"], self.ops.B, self.ops.w, self.csr, f[1])
        else:  # none acts (every cell opens): no viscous force
            f[1].fill(0.0)
        if self.hourglass_k is not None:
            fade = self._fade
            np.subtract(1.0, ms["omega"], out=fade)  # one point per quad4 / hex8 cell: omega is per cell
            self._hourglass(u, self.cells, self.ops.gamma, self.hourglass_k, fade, self.csr, self._Q,
                            ms["hourglass_energy"], f[2])
        else:
            f[2].fill(0.0)
        if timer:
            timer("internal_forces")

    def stored_energy(self, ms: dict) -> float:
        """Elastic energy per unit thickness [mJ/mm] (3D: the total [mJ]): sum_e w_e U_e (the hourglass energy is
        booked with its channel's work)."""
        return float(np.dot(self.ops.w.ravel(), ms["U"]))

    def stress_work(self, ms: dict) -> float:
        return float(np.dot(self.ops.w.ravel(), ms["work"]))

    def extra_energies(self, ms: dict) -> dict[str, float]:
        """The damage dissipation as the integral of Y d(omega) [mJ per mm of thickness], a check of the ledger's
        stress work minus stored energy (they agree to the time discretisation)."""
        if "dissipated_Y" not in ms:
            return {}
        return {"dissipated_damage_Y": float(np.dot(self.ops.w.ravel(), ms["dissipated_Y"]))}

    def axis(self, ms: dict, u, v, x) -> None:
        """A body has no axis profile (its probes measure it)."""
        return None

    # -- info -----------------------------------------------------------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        prescribed = int(np.sum(np.any(self.free[:, :self.params.body.dim] == 0.0, axis=1)))
        return {"n_free": self.n - prescribed, "n_driven": prescribed, "n_ghost": 0, "n_pairs": 0}

    @property
    def info(self) -> dict[str, float | int | None]:
        return {"pair_bytes": 0, "image_pairs": 0, "lambda": None, "elements": self.ne,
                "nonlocal_entries": 0 if self.weights is None else len(self.weights.data)}

    def costs(self) -> dict[str, tuple[float, float]]:
        """(bytes, flops) of each kernel of one step, named as in the profile (approximate, +-30 %).
        ``internal_forces`` times the stress pass, the viscosity's (counted: some cell is in compression in almost
        every step) and, for quad4 and hex8, the hourglass pass (u of the cell's nodes, gamma, Q, the energy and the
        gather of its forces)."""
        m, n, k = float(self.ne), float(self.n), float(self.cells.shape[1])
        forces = 2 * ((2 * 72 + 96 * k) * m + 48 * n)
        flops = 2 * 36 * k * m
        if self.hourglass_k is not None:
            modes = float(self._Q.size) / m  # 2 (quad4: one mode, x and y) or 12 (hex8: four modes, x y z)
            forces += (8 * k + 24 * k + 8 * k * modes / 3 + 8 * modes + 24) * m + 24 * k * m + 48 * n
            flops += 4 * k * modes * m
        c = {"deformation_gradient": ((8 * k + 72 + 96 * k) * m, 18 * k * m),
             "_bulk_viscosity": (104 * m, 20 * m), "update_tensor": (400 * m, 120 * m),
             "internal_forces": (forces, flops), "stable_dt": (0.0, 0.0)}
        if self.weights is not None:
            nnz = float(len(self.weights.data))
            c["nonlocal_average"] = (16 * nnz + 16 * m, 2 * nnz)
        return c
