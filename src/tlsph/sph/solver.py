"""The Total-Lagrangian SPH model of the bar, as a :class:`tlsph.time.integrate.Model`.

Per step (from u^{n+1}, v^{n+1/2}): deformation gradient (eq. 3-10, :func:`equations.deformation_gradient`),
material update with its history per particle (:func:`tlsph.physics.materials.update_tensor`), stress forces in the
momentum-conserving adjoint form (:func:`equations.stress_forces`), then artificial viscosity and hourglass
control (:func:`equations.stabilisation_forces`). The stress is the small-strain stress sigma = C : (sym F - I),
used as the first Piola-Kirchhoff stress (exact for the axial component in uniaxial strain). Driven end layers
move at -v and +v; lateral motion is restricted (uniaxial strain, as in the paper) unless
``geometry.lateral_motion = "free"``, and the long faces are symmetry planes represented by image particles.

Force channels: ``stress``, ``viscosity`` (artificial viscosity), ``stabilisation`` (hourglass control). The
material state (:meth:`SPHModel.init_material`) holds F, the strain and stress, kappa, omega, the energy
densities U and work, and mu_max (the viscosity's largest approach rate, which sets the step); the model itself
holds only the lattice, the neighbour list and their fixed weights.

Time step: dt = cfl / sqrt((c_eff/h)^2 + (1/dt_hg)^2) (default cfl 0.8; see :meth:`SPHModel.stable_dt`). The
corrected-gradient operator with the kernel evaluated once is softer than a mesh at the particle scale (its
odd-even mode has no stiffness at all): its stability limit scales with h, not dp. ``stable_dt_estimate``
measures the limit by power iteration (a test asserts the step is below it).
"""

from __future__ import annotations

import math

import numpy as np

from tlsph.body.geometry import DRIVEN_LEFT, DRIVEN_RIGHT, FREE, Lattice, axis_indices, bar_lattice
from tlsph.physics import materials, strains
from tlsph.physics.materials import MaterialParams, PointState, plane_stress_strain  # noqa: F401 (re-exported)
from tlsph.problem.params import BarParams, SPHParams
from tlsph.sph import equations
from tlsph.sph.neighbours import BYTES_PER_PAIR, Neighbours, build, estimate_pairs
from tlsph.time import integrate
from tlsph.time.integrate import Boundary, Timer


def _no_tick(name: str) -> None:
    pass


class SPHModel:
    """Fixed data and operators of one SPH run (see the module docstring)."""

    channels = ("stress", "viscosity", "stabilisation")
    point = "particle"  # a point of the discretisation, in messages

    @staticmethod
    def work_estimate(n_x: int, dimension: int, n_points: int, lam: float) -> int:
        """Pair interactions per step (images included), estimated before the list is built."""
        return estimate_pairs(n_points, dimension, lam)

    STATE_BYTES = 512
    """Bytes per particle of the state a checkpoint holds (u, v, v_half, x, the three force channels and their
    next values, F, strain, stress and five scalars of the material state; 496 B measured on the L panel)."""

    @staticmethod
    def state_bytes(dimension: int) -> int:
        """Bytes per particle of the state a checkpoint holds, in any dimension (:data:`STATE_BYTES`)."""
        return SPHModel.STATE_BYTES
    AXIS_FIELDS = 7
    """Fields of an axis profile (:meth:`axis`: x, u, v, eps, sigma, omega, sigma_lat), one value per axis
    particle."""
    SNAPSHOT_BYTES = 257
    """Bytes per particle of a particle snapshot (:meth:`snapshot`: X, u, v, the strain and stress tensors,
    omega, kappa, U, the dissipated energy density and the kind)."""

    @staticmethod
    def memory_parts(n_x: int, dimension: int, n_points: int, lam: float,
                     nonlocal_reach: float | None = None) -> dict[str, tuple[int, str]]:
        """Bytes of the model's arrays, by part, each with what sets it (the config keys that shrink it): the
        neighbour list and its build (BYTES_PER_PAIR) plus the allocator's slack (measured 16 B per pair at
        lambda 3.25); its geometry table, one row of 18 floats (the table and its tiled gradients) per lattice
        offset within 2h; and about 1000 B per particle (the lattice, the correction matrices, the state, the
        scratch arrays: 960-980 B measured with tracemalloc at 2e3 to 1e5 particles).
        ``nonlocal_reach`` is FE's (SPH regularises through its kernel) and is not used."""
        r = 2 * lam
        offsets = {1: 2 * r, 2: math.pi * r * r, 3: 4 / 3 * math.pi * r**3}[dimension] * 1.1 + 1
        pairs = estimate_pairs(n_points, dimension, lam)
        size = "geometry.n_x, geometry.n_t" if dimension > 1 else "geometry.n_x"  # (a 1D bar has no n_t)
        return {"neighbour list": (pairs * (BYTES_PER_PAIR + 8), f"about {pairs} pairs: {size}, "
                                   "solver.lambda or solver.h"),
                "neighbour table": (int(offsets) * 18 * 8, "solver.lambda or solver.h"),
                "particles": (n_points * 1000, f"{n_points} particles: {size}")}

    @staticmethod
    def memory_estimate(n_x: int, dimension: int, n_points: int, lam: float,
                        nonlocal_reach: float | None = None) -> int:
        """Bytes of the model's arrays: the sum of :meth:`memory_parts`. What a run keeps besides (history,
        profiles, snapshots, checkpoints) the runner adds (:func:`tlsph.driver.runner.memory_needs`)."""
        return sum(b for b, _ in SPHModel.memory_parts(n_x, dimension, n_points, lam).values())

    def __init__(self, bar: BarParams, material: MaterialParams, solver: SPHParams, velocity: float,
                 lattice: Lattice | None = None, neighbours: Neighbours | None = None):
        self.bar, self.material, self.solver = bar, material, solver
        self.lat = lattice or bar_lattice(bar.length, bar.n_x, bar.dimension, bar.n_t, bar.n_driven_layers)
        self.nb = neighbours or build(self.lat, solver.h, solver.kernel, planes=bar.symmetry_planes)
        self.pairs = self.nb.pairs
        n = self.n = self.lat.n
        self.V = np.full(n, self.lat.volume)
        self.mass = material.density * self.V
        self.section = bar.section
        self.dp, self.h = bar.dp, solver.h
        self.c_e = material.c_e
        kind = self.lat.kind
        free = np.zeros((n, 3))
        free[kind == FREE, 0] = 1.0
        if bar.lateral_motion == "free":
            free[:, 1:bar.dimension] = 1.0  # the driven layers move laterally too: only their axial speed is set
        v_dir = np.zeros((n, 3))
        v_dir[kind == DRIVEN_LEFT, 0] = -velocity
        v_dir[kind == DRIVEN_RIGHT, 0] = velocity
        self.free, self.v_dir = free, v_dir
        self.axis_idx = axis_indices(self.lat)
        self.n_axis = len(self.axis_idx)
        self._operators(material, solver)

    def _operators(self, material: MaterialParams, solver: SPHParams, plane_stress: bool = False) -> None:
        """The stabilisation parameters, the material's constants, the scratch arrays and the hourglass step
        bound, once ``n``, ``pairs`` and the volumes are set. ``plane_stress``: F_zz follows from sigma_zz = 0
        (:func:`plane_stress_strain`) before each material update."""
        n = self.n
        # eps_zz = -k (eps_xx + eps_yy), k = lambda / (lambda + 2 mu) = nu / (1 - nu): sigma_zz = 0
        self._plane_k = material.lam / (material.lam + 2.0 * material.mu) if plane_stress else None
        self.stab = equations.StabParams(solver.h, material.density, self.c_e, solver.av_alpha, solver.av_beta,
                                         solver.hourglass, material.M)
        self._elastic, self._law = material.elastic, material.law_params
        # scratch, overwritten by every step before it is read
        self._vx = np.zeros((n, 3))
        self._Q = np.zeros((n, 3, 3))
        self._record = equations.record_array(n)
        self._held, self._e_eq = None, None  # particles that never damage (SPHBodyModel.hold_elastic)
        self._dt_hourglass = np.inf
        self._stabilised = solver.hourglass > 0 or solver.av_alpha > 0 or solver.av_beta > 0
        if solver.hourglass > 0:
            bound = equations.hourglass_stiffness_bound(self.pairs)
            self._dt_hourglass = 2.0 / np.sqrt(2.0 * solver.hourglass * material.M / material.density * bound)

    def boundary(self, ramp_time: float = 0.0) -> Boundary:
        """The driven layers at -v and +v (axially), restricted lateral DOFs at 0; ``ramp_time`` [s]."""
        return Boundary(self.free, self.v_dir, ramp_time)

    # -- Model protocol -------------------------------------------------------------------------------------------
    def init_material(self) -> dict[str, np.ndarray]:
        n = self.n
        F = np.zeros((n, 3, 3))
        F[:] = np.eye(3)
        st = materials.point_state(n, tensor=True)
        return {"F": F, "eps": st.eps, "sig": st.sig, "kappa": st.kappa, "omega": st.omega, "U": st.U,
                "work": st.work, "mu_max": np.zeros(n)}

    @staticmethod
    def point_state(ms: dict) -> PointState:
        return PointState(ms["eps"], ms["sig"], ms["kappa"], ms["omega"], ms["U"], ms["work"])

    def stable_dt(self, ms: dict) -> float:
        """1 / sqrt((c_eff / h)^2 + (1 / dt_hg)^2), with c_eff = c_e + 0.6 (alpha c_e + beta max mu).

        h / c_eff is the acoustic step with Monaghan's viscous correction: the stress operator of corrected
        reference-configuration SPH is stable up to 1.75-1.96 h/c_e (measured by power iteration in 1D and 3D,
        lambda 1.25-3.25, lateral motion restricted or free). dt_hg = 2 / omega_hg bounds the hourglass forces,
        omega_hg^2 <= 2 hg (M/rho0) max_i sum_j V_j W_ij/|X_ij|^2 (Gershgorin). Their frequencies add at most in
        quadrature-like fashion (lambda_max(K1 + K2) <= lambda_max(K1) + lambda_max(K2)), so the combination is
        stable at cfl = 1 with margin.
        """
        s = self.solver
        c = self.c_e
        if s.av_alpha > 0 or s.av_beta > 0:
            c += 0.6 * (s.av_alpha * self.c_e + s.av_beta * float(ms["mu_max"].max()))
        return 1.0 / np.sqrt((c / self.h) ** 2 + (1.0 / self._dt_hourglass) ** 2)

    def forces(self, ms: dict, u, v, x, t, dt, f, timer: Timer | None = None) -> None:
        """One evaluation of the step: ``ms`` (the material state) updated, f[0..2] (stress, viscosity,
        stabilisation) written, and the positions ``x`` moved (XSPH) or set to u. ``timer(name)``, if given, is
        called after each kernel with its name (the benchmark's per-kernel profile)."""
        tick = timer or _no_tick
        nb_, s = self.nb, self.solver
        omega = ms["omega"]
        if s.xsph > 0:
            equations.xsph_velocity(self.pairs, v, omega, s.xsph, self._vx)
            # XSPH smooths the free particles' motion only: the driven ones move exactly at +-v
            self._vx *= self.free
            self._vx += v * (1.0 - self.free)
            x += dt * self._vx
            tick("xsph_velocity")
        else:
            x[:] = u
            tick("copy x")
        F = ms["F"]
        equations.deformation_gradient(self.pairs, u, F)
        tick("deformation_gradient")
        if self._plane_k is not None:
            plane_stress_strain(F, self._plane_k)
            tick("plane_stress_strain")
        drive = materials.NO_DRIVE
        if self._held is not None:  # elastic regions (a body's): the local drive, held at 0 there
            strains.equivalent_strain_field(F, self._law, self._e_eq)
            self._e_eq[self._held] = 0.0
            drive = self._e_eq
            tick("equivalent_strain_field")
        materials.update_tensor(F, drive, self.point_state(ms), self._elastic, self._law)
        tick("update_tensor")
        equations.corrected_stress(ms["sig"], nb_.Ainv, self._Q)
        tick("corrected_stress")
        equations.stress_forces(self.pairs, self.V, self._Q, f[0])
        tick("stress_forces")
        if self._stabilised:
            # without XSPH the positions are u itself (x holds a copy for the state): u is passed for both
            equations.stabilisation_forces(self.pairs, self.V, F, u, x if s.xsph > 0 else u, v, omega, self.stab,
                                           f[1], f[2], ms["mu_max"], self._record)
        else:
            f[1][:] = 0.0
            f[2][:] = 0.0
        tick("stabilisation_forces")

    def stored_energy(self, ms: dict) -> float:
        return integrate.dot(self.V, ms["U"])

    def stress_work(self, ms: dict) -> float:
        return integrate.dot(self.V, ms["work"])

    def extra_energies(self, ms: dict) -> dict[str, float]:
        """Energies recorded beside the ledger [mJ]: none (FE records its Y d(omega) check here)."""
        return {}

    def axis(self, ms: dict, u, v, x) -> dict[str, np.ndarray]:
        """Fields of the free particles on the bar axis, x ascending (the runner's profiles)."""
        i = self.axis_idx
        sig = ms["sig"]
        return {
            "x": self.lat.X[i, 0].copy(), "u": (x if self.solver.xsph > 0 else u)[i, 0].copy(), "v": v[i, 0].copy(),
            "eps": ms["eps"][i, 0, 0].copy(), "sigma": sig[i, 0, 0].copy(), "omega": ms["omega"][i].copy(),
            "sigma_lat": sig[i, 1, 1].copy(),
        }

    def snapshot(self, ms: dict, u, v, x) -> dict[str, np.ndarray]:
        """Every particle's fields (for the ParaView file)."""
        return {
            "X": self.lat.X.copy(), "u": u.copy(), "v": v.copy(), "eps": ms["eps"].copy(), "sigma": ms["sig"].copy(),
            "omega": ms["omega"].copy(), "kappa": ms["kappa"].copy(), "U": ms["U"].copy(),
            "dissipated": (ms["work"] - ms["U"]).copy(), "kind": self.lat.kind.copy(),
        }

    # -- info -----------------------------------------------------------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        return {"n_free": self.lat.n_free, "n_driven": self.lat.n_driven, "n_ghost": self.nb.n_ghost,
                "n_pairs": self.nb.n_pairs}

    @property
    def info(self) -> dict[str, float | int | None]:
        """What the benchmark reports of the model: bytes of the neighbour list (per-entry arrays, row pointers
        and the geometry table), its per-entry arrays by name, image pair entries, h / dp, elements (None)."""
        nb_ = self.nb
        return {"pair_bytes": nb_.nbytes,
                "pair_arrays": {"nbr": nb_.nbr.itemsize, "code": nb_.code.itemsize, "geo": nb_.geo.itemsize},
                "table_rows": int(nb_.table.shape[0]),
                "image_pairs": nb_.n_image_pairs, "lambda": self.h / self.dp, "elements": None}

    def costs(self) -> dict[str, tuple[float, float]]:
        """(bytes, flops) of each kernel of one step, named as in the profile.

        Bytes: the arrays a kernel streams, each read (and written) once per call: per entry of the neighbour list
        the neighbour index (4 B) and the geometry row (2 B; the sign code, 1 B, on image entries only), and the
        per-particle arrays of the particle itself. The geometry table and the data gathered from neighbours (u, Q,
        F, x, v, omega of particle j) are counted once, as if they stayed in cache. Flops: additions and
        multiplications of the loop bodies (a fused multiply-add counts 2), per pair and per particle; approximate
        (+-30 %).
        """
        n = float(self.n)
        nb_, s = self.nb, self.solver
        P = float(nb_.n_pairs)
        Pi = float(nb_.n_image_pairs)
        per_entry = float(nb_.nbr.itemsize + nb_.geo.itemsize)
        av = s.av_alpha > 0 or s.av_beta > 0
        hg = s.hourglass > 0
        damage = self.material.law.code != 0
        c: dict[str, tuple[float, float]] = {}
        if s.xsph > 0:
            c["xsph_velocity"] = (per_entry * P + Pi + 128 * n, 10 * P + 2 * Pi + 8 * n)
        else:
            c["copy x"] = (48 * n, 0.0)
        # per pair: 9 FMA (+ 2 sign products on images: 3 with an x plane, not counted); per particle: indptr,
        # isplit, b, Ainv, u, F
        c["deformation_gradient"] = (per_entry * P + Pi + 232 * n, 18 * P + 2 * Pi + 81 * n)
        # F read, eps_prev and sig read and written, U written, work read and written (+ kappa, omega with damage)
        c["update_tensor"] = ((464 + (32 if damage else 0)) * n, (70 + (130 if damage else 0)) * n)
        c["corrected_stress"] = (216 * n, 45 * n)  # sig, Ainv read, Q written; 9 x (3 mul + 2 add)
        # 9 FMA (+ 9 sign products on images) per pair; per particle indptr, isplit, b, V, Q read, f written
        c["stress_forces"] = (per_entry * P + Pi + 152 * n, 18 * P + 9 * Pi + 24 * n)
        if self._stabilised:
            # viscosity about 40 (every pair: the loop has no branch), hourglass about 43 per pair; per particle:
            # the neighbour record (u, v, omega, F read, 128 B written), then indptr, isplit, V, the record (and x
            # with XSPH) read, two forces and mu_max written
            fp = (40 if av else 0) + (43 if hg else 0)
            c["stabilisation_forces"] = (per_entry * P + Pi + (464 + (24 if s.xsph > 0 else 0)) * n,
                                         fp * P + 8 * Pi + 43 * n)
        else:
            c["stabilisation_forces"] = (48 * n, 0.0)
        c["stable_dt"] = (8 * n if av else 0.0, n if av else 0.0)
        return c

    def stable_dt_estimate(self, iterations: int = 200, seed: int = 0) -> float:
        """2 / omega_max of the linear elastic operator (stress and hourglass forces), by power iteration on
        M^-1 K over the free DOFs. Works on material states of its own: the model is left as it was."""
        rng = np.random.default_rng(seed)
        u = rng.standard_normal((self.n, 3)) * self.free
        z = np.zeros((self.n, 3))
        f = np.zeros((3, self.n, 3))
        lam = 0.0
        for _ in range(iterations):
            u *= 1e-9 / np.linalg.norm(u)  # tiny, so that no point reaches the damage threshold
            self.forces(self.init_material(), u, z, z.copy(), 0.0, 0.0, f)
            w = -((f[0] + f[2]) / self.mass[:, None]) * self.free
            lam = float(np.vdot(u, w) / np.vdot(u, u))
            u = w
        return 2.0 / np.sqrt(max(lam, 1e-300))
