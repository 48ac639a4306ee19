"""Explicit finite elements for the bar in uniaxial strain, as a :class:`tlsph.time.integrate.Model`.

Mesh: ``geometry.n_x`` two-node linear elements on [-L, L], dx = 2L/n_x, nodes X_i = -L + i dx
(:func:`tlsph.body.geometry.bar_mesh`). One integration point per element: the 1D equivalent of the laterally
constrained one-point 8-node hexahedron of DYNA3D (the lateral DOFs are prescribed zero, so an element sees
only its axial strain and the constrained modulus M). Everything is per unit cross-section (``section`` = 1),
so energies are in mJ/mm^2.

* Lumped mass: rho dx / 2 per node per element, so m_i = rho dx inside and rho dx / 2 at the two end nodes.
* Kinematics: B = [-1/dx, 1/dx], engineering strain eps_e = (u_{e+1} - u_e) / dx.
* Material: :func:`tlsph.physics.materials.update_uniaxial` with its history per element (eps_prev, sig, kappa, omega,
  U, work); the stored energy is dx sum_e U_e, the stress work dx sum_e work_e, the damage dissipation
  (stress work - stored energy) follows in the integrator's ledger.
* Force channels: ``stress`` and ``viscosity`` (the bulk viscosity); the material state holds the element
  strain, its previous value, the stress, kappa, omega, U, work, the strain rate, the viscous stress and the
  critical step of the latest evaluation.
* Internal nodal forces f = -dx B^T sigma: element e adds +sigma_e to node e and -sigma_e to node e+1, i.e.
  f_i = sigma_i - sigma_{i-1} (sigma_{-1} = sigma_{n_x} = 0).
* Bulk viscosity (DYNA3D / LS-DYNA, 1D): with the element strain rate of the current step
  eps_dot = (eps^{n+1} - eps^n) / dt (= (v_{e+1} - v_e)^{n+1/2} / dx), the viscous stress

      sigma_v = rho l (q1 l |eps_dot| eps_dot + q2 c eps_dot),   l = dx, c = c_e = sqrt(M / rho),

  acts when eps_dot < 0 (compression) or, with ``solver.bulk_viscosity_in_tension``, for every eps_dot. It has
  the sign of eps_dot, so it always dissipates. Its nodal forces (same assembly as the stress) go into
  ``f_visc``: the integrator books their work as viscous dissipation, apart from the material's stress work.
  q1 = ``solver.bulk_q1`` (quadratic, default 1.5), q2 = ``solver.bulk_q2`` (linear, default 0.06).
* Stable step (the integrator multiplies by ``solver.cfl``): dt_crit = min_e l / (Q_e + sqrt(Q_e^2 + c^2)),
  Q_e = q2 c + q1 l |eps_dot_e| where the viscosity acts on element e (latest strain rate), Q_e = 0 elsewhere.
  Without viscosity this is dx / c, the exact stability limit 2 / omega_max of the lumped 1D mesh
  (omega_max = 2 c / dx); at cfl = 1 the elastic scheme reproduces d'Alembert's solution at the nodes, but it
  is only neutrally stable there: without bulk viscosity, the odd-even mode excited by the shortened steps
  before output times grows linearly and spreads damage over the whole bar (see the CFL table of
  :mod:`tlsph.paper.mesh_study`). With the viscosity on, Q > 0 keeps the step below dx / c where the bar compresses.
* Boundary conditions: the node at x = -L moves at -v, the node at x = +L at +v (``v_dir``; the integrator
  prescribes them); y and z are prescribed zero at every node.

One step costs two compiled (numba, parallel) loops over the elements and nodes plus the material update; no
Python loop runs over elements.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.body.geometry import bar_mesh, bar_mesh_body
from tlsph.fe import assembly
from tlsph.fe.elements import Line2
from tlsph.physics import materials, regularisation, strains
from tlsph.physics.materials import MaterialParams, PointState
from tlsph.problem.params import BarParams, FEParams
from tlsph.time.integrate import Boundary, Timer


class BulkViscosity(NamedTuple):
    """Parameters of :func:`_strain_viscosity` [mm, tonne/mm^3, mm/s]; ``inv_dx`` (n_elements,) the line2
    elements' dN_1/dX = 1/dx (:class:`tlsph.fe.elements.Line2`)."""

    inv_dx: np.ndarray
    dx: float
    rho: float
    c: float
    q1: float
    q2: float
    on: bool
    tension: bool


class ElementRates(NamedTuple):
    """Per-element arrays :func:`_strain_viscosity` reads and writes (n_elements,)."""

    eps_prev: np.ndarray  # strain of the previous step (read)
    eps: np.ndarray  # strain (written)
    rate: np.ndarray  # strain rate (written)
    sig_v: np.ndarray  # bulk-viscosity stress (written)


@nb.njit(cache=True, parallel=True)
def _strain_viscosity(u, er, bv, dt):
    """Element strain, strain rate and bulk-viscosity stress; returns the critical step min_e l/(Q + sqrt(Q^2+c^2)).

    ``er`` is the :class:`ElementRates` tuple, ``bv`` the :class:`BulkViscosity` parameters."""
    eps_prev = er.eps_prev  # one attribute per statement (numba's parallel backend copies unpacked tuples)
    eps = er.eps
    rate = er.rate
    sig_v = er.sig_v
    inv = bv.inv_dx
    dx = bv.dx
    rho = bv.rho
    c = bv.c
    q1 = bv.q1
    q2 = bv.q2
    visc = bv.on
    tension = bv.tension
    ne = eps.shape[0]
    dt_min = dx / c
    for e in nb.prange(ne):
        en = (u[e + 1, 0] - u[e, 0]) * inv[e]  # line2's strain B u, in 1D's operand order
        r = (en - eps_prev[e]) / dt if dt > 0.0 else 0.0
        eps[e] = en
        rate[e] = r
        s = 0.0
        q = 0.0
        if visc and (r < 0.0 or tension):
            a = abs(r)
            s = rho * dx * (q1 * dx * a * r + q2 * c * r)
            q = q2 * c + q1 * dx * a
        sig_v[e] = s
        dte = dx / (q + math.sqrt(q * q + c * c))
        dt_min = min(dt_min, dte)
    return dt_min


@nb.njit(cache=True, parallel=True)
def _assemble(sig, sig_v, f_stress, f_visc):
    """f_i = s_i - s_{i-1} (axial; s_{-1} = s_{ne} = 0) for the material and the viscous stress; y and z zero.
    One pass over the nodes (the step is memory bound at 1e6 elements)."""
    nn = f_stress.shape[0]
    ne = nn - 1
    for i in nb.prange(nn):
        a = sig[i] if i < ne else 0.0
        b = sig[i - 1] if i > 0 else 0.0
        av = sig_v[i] if i < ne else 0.0
        bv = sig_v[i - 1] if i > 0 else 0.0
        f_stress[i, 0] = a - b
        f_stress[i, 1] = 0.0
        f_stress[i, 2] = 0.0
        f_visc[i, 0] = av - bv
        f_visc[i, 1] = 0.0
        f_visc[i, 2] = 0.0


class FEModel:
    """Fixed data and operators of one explicit FE run (see the module docstring)."""

    channels = ("stress", "viscosity")
    point = "node"  # a point of the discretisation, in messages

    @staticmethod
    def work_estimate(n_x: int, dimension: int, n_points: int, lam: float | None) -> int:
        """Elements per step."""
        return n_x

    STATE_BYTES = 320
    """Bytes per node of the state a checkpoint holds (u, v, v_half, x, the two force channels and their next
    values, 13 element arrays of the material state)."""

    @staticmethod
    def state_bytes(dimension: int) -> int:
        """Bytes per node of the state a checkpoint holds (:data:`STATE_BYTES`; the bar is 1D)."""
        return FEModel.STATE_BYTES
    AXIS_FIELDS = 6
    """Fields of an axis profile (:meth:`axis`: x, u, v, eps, sigma, omega), one value per element."""
    SNAPSHOT_BYTES = 0
    """Bytes per point of a particle snapshot: FE writes none."""
    NONLOCAL_BYTES_PER_ENTRY = 48
    """Bytes per entry of the nonlocal weights while :func:`tlsph.physics.regularisation.weights` builds them
    (41 B measured with tracemalloc, at 4e3 to 2e5 elements: the row and column indices, the offsets and
    unnormalised weights, before they are compacted into the 16 B kept, an index and a weight)."""

    @staticmethod
    def memory_parts(n_x: int, dimension: int, n_points: int, lam: float | None,
                     nonlocal_reach: float | None = None) -> dict[str, tuple[int, str]]:
        """Bytes of the model's arrays, by part, each with what sets it (the config keys that shrink it): the
        nodes and elements, about 600 B per node (the mesh, the mass, the state, the material arrays: 390 B
        measured, 470 B at the peak of a run), and with nonlocal damage the weights
        (:data:`NONLOCAL_BYTES_PER_ENTRY` per entry while they are built, as many entries as
        :func:`tlsph.physics.regularisation.entry_count` counts; ``nonlocal_reach`` the support radius in
        elements, radius / dx, None for local damage)."""
        parts = {"nodes and elements": (n_points * 600, "geometry.n_x")}
        if nonlocal_reach is not None:
            entries = regularisation.entry_count(n_x, nonlocal_reach)
            parts["nonlocal weights"] = (entries * FEModel.NONLOCAL_BYTES_PER_ENTRY,
                                         f"{entries} element pairs within the weight's reach, {nonlocal_reach:.1f} "
                                         "elements: geometry.n_x, material.nonlocal_length, "
                                         "material.nonlocal_truncation")
        return parts

    @staticmethod
    def memory_estimate(n_x: int, dimension: int, n_points: int, lam: float | None,
                        nonlocal_reach: float | None = None) -> int:
        """Bytes of the model's arrays: the sum of :meth:`memory_parts` (the nonlocal weights counted when
        ``nonlocal_reach`` is given). What a run keeps besides (history, profiles, checkpoints) the runner adds
        (:func:`tlsph.driver.runner.memory_needs`)."""
        return sum(b for b, _ in FEModel.memory_parts(n_x, dimension, n_points, lam, nonlocal_reach).values())

    def __init__(self, bar: BarParams, material: MaterialParams, solver: FEParams, velocity: float):
        self.bar, self.material, self.solver = bar, material, solver
        self.mesh = bar_mesh(bar.length, bar.n_x)
        self.dx = self.mesh.dx
        ne = self.ne = self.mesh.n_elements
        n = self.n = ne + 1
        self.rho = material.density
        self.M = material.M
        self.c_e = material.c_e
        self.section = 1.0
        body = bar_mesh_body(self.mesh)
        self.element = Line2
        self.ops = Line2.operators(body.points, body.cells, "geometry.n_x", bar.n_x, dx=self.dx)
        # the row sums rho dx/2 per node and element: rho dx inside, rho dx / 2 at the ends (exactly: halving is)
        self.mass = assembly.lumped_mass(body.cells, self.ops, self.rho, n)
        self.free = np.zeros((n, 3))
        self.free[1:-1, 0] = 1.0
        self.v_dir = np.zeros((n, 3))
        self.v_dir[0, 0] = -velocity
        self.v_dir[-1, 0] = velocity
        self._law = material.law_params
        # nonlocal damage: the normalised weights over the element centres, built once (O(n l / dx) entries)
        self.nonlocal_ = material.nonlocal_ if solver.regularisation == "nonlocal" else None
        self.weights = (regularisation.weights(self.mesh.centres, np.full(ne, self.dx), self.nonlocal_)
                        if self.nonlocal_ is not None else None)
        self._bv = BulkViscosity(np.ascontiguousarray(self.ops.B[:, 0, 1, 0]), self.dx, self.rho, self.c_e,
                                 solver.bulk_q1, solver.bulk_q2, solver.bulk_viscosity,
                                 solver.bulk_viscosity_in_tension)
        self.centres = self.mesh.centres
        self.n_axis = ne

    def boundary(self, ramp_time: float = 0.0) -> Boundary:
        """The end nodes at -v and +v, y and z prescribed zero everywhere; ``ramp_time`` [s]."""
        return Boundary(self.free, self.v_dir, ramp_time)

    # -- Model protocol -------------------------------------------------------------------------------------------
    def init_material(self) -> dict[str, np.ndarray]:
        ne = self.ne
        st = materials.point_state(ne, tensor=False)
        ms = {"eps": np.zeros(ne), "eps_prev": st.eps, "sig": st.sig, "kappa": st.kappa, "omega": st.omega,
              "U": st.U, "work": st.work, "rate": np.zeros(ne), "sig_v": np.zeros(ne),
              "dt_crit": np.array([self.dx / self.c_e]),
              # the Y d(omega) check of the damage dissipation: Y and omega of the last step, the integral
              "Y": np.zeros(ne), "omega_prev": np.zeros(ne), "dissipated_Y": np.zeros(ne)}
        if self.weights is not None:
            ms["ebar"] = np.zeros(ne)  # the nonlocal equivalent strain that drives the damage
            if self._law.strain != strains.RANKINE:
                ms["e_eq"] = np.zeros(ne)  # the local equivalent strain it averages
        return ms

    @staticmethod
    def point_state(ms: dict) -> PointState:
        return PointState(ms["eps_prev"], ms["sig"], ms["kappa"], ms["omega"], ms["U"], ms["work"])

    def stable_dt(self, ms: dict) -> float:
        """min_e l / (Q_e + sqrt(Q_e^2 + c^2)) from the latest strain rates (dx / c_e without viscosity)."""
        return float(ms["dt_crit"][0])

    def forces(self, ms: dict, u, v, x, t, dt, f, timer: Timer | None = None) -> None:
        """One evaluation of the step: f[0] (stress) and f[1] (bulk viscosity); ``timer(name)``, if given, is called
        after each kernel (profiling)."""
        er = ElementRates(ms["eps_prev"], ms["eps"], ms["rate"], ms["sig_v"])
        ms["dt_crit"][0] = _strain_viscosity(u, er, self._bv, float(dt))
        if timer:
            timer("_strain_viscosity")
        drive = materials.NO_DRIVE
        if self.weights is not None:
            if self._law.strain == strains.RANKINE:  # the average of max(eps, 0): the paper's path, its bits
                regularisation.nonlocal_strain(self.weights, ms["eps"], ms["ebar"])
            else:  # the law's equivalent strain of each element, then its average
                strains.equivalent_strain_uniaxial_field(ms["eps"], self._law, ms["e_eq"])
                regularisation.nonlocal_average(self.weights, ms["e_eq"], ms["ebar"])
            drive = ms["ebar"]
            if timer:
                timer("nonlocal_strain")
        materials.update_uniaxial(ms["eps"], drive, self.point_state(ms), self.M, self._law)
        if timer:
            timer("update_uniaxial")
        regularisation.release_rate_work(ms["eps"], ms["omega"], ms["Y"], ms["omega_prev"], ms["dissipated_Y"],
                                         self.M, self._law.compression)
        if timer:
            timer("release_rate_work")
        _assemble(ms["sig"], ms["sig_v"], f[0], f[1])
        if timer:
            timer("_assemble")

    def stored_energy(self, ms: dict) -> float:
        return float(self.dx * np.sum(ms["U"]))

    def stress_work(self, ms: dict) -> float:
        return float(self.dx * np.sum(ms["work"]))

    def extra_energies(self, ms: dict) -> dict[str, float]:
        """Energies recorded beside the ledger [mJ]: the damage dissipation as the integral of Y d(omega), a check
        of the ledger's stress work minus stored energy (they agree to the time discretisation)."""
        return {"dissipated_damage_Y": float(self.dx * np.sum(ms["dissipated_Y"]))}

    def axis(self, ms: dict, u, v, x) -> dict[str, np.ndarray]:
        """Element fields at the element centres, x ascending (nodal u and v averaged)."""
        return {
            "x": self.centres.copy(), "u": 0.5 * (u[1:, 0] + u[:-1, 0]), "v": 0.5 * (v[1:, 0] + v[:-1, 0]),
            "eps": ms["eps"].copy(), "sigma": ms["sig"].copy(), "omega": ms["omega"].copy(),
        }

    # -- info -----------------------------------------------------------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        return {"n_free": self.n - 2, "n_driven": 2, "n_ghost": 0, "n_pairs": 0}

    @property
    def info(self) -> dict[str, float | int | None]:
        """What the benchmark reports of the model (see :attr:`tlsph.sph.solver.SPHModel.info`)."""
        return {"pair_bytes": 0, "image_pairs": 0, "lambda": None, "elements": self.ne,
                "nonlocal_entries": 0 if self.weights is None else len(self.weights.data)}

    def costs(self) -> dict[str, tuple[float, float]]:
        """(bytes, flops) of each kernel of one step, named as in the profile (approximate, +-30 %)."""
        ne, n = float(self.ne), float(self.n)
        damage = self.material.law.code != 0
        c = {"_strain_viscosity": (64 * ne, 15 * ne),
             "update_uniaxial": ((56 + (32 if damage else 0)) * ne, (10 + (10 if damage else 0)) * ne),
             "release_rate_work": (48 * ne, 8 * ne), "_assemble": (64 * n, 4 * n), "stable_dt": (0.0, 0.0)}
        if self.weights is not None:  # per entry: index 8 B, weight 8 B, the gathered strain (cached); 3 flops
            nnz = float(len(self.weights.data))
            c["nonlocal_strain"] = (16 * nnz + 16 * ne, 3 * nnz)
        return c
