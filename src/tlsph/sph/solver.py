"""The Total-Lagrangian SPH model of the bar, as a :class:`tlsph.integrate.Model`.

Per step (from u^{n+1}, v^{n+1/2}): deformation gradient (eq. 3-10, :func:`equations.deformation_gradient`),
material update with its history per particle (:func:`tlsph.materials.update_tensor`), stress forces in the
momentum-conserving adjoint form (:func:`equations.stress_forces`). The stress is the small-strain stress
sigma = C : (sym F - I), used as the first Piola-Kirchhoff stress (exact for the axial component in uniaxial
strain). Driven end layers move at -v and +v; lateral motion is restricted (uniaxial strain, as in the paper),
and the long faces are symmetry planes represented by image particles.

Time step: dt = cfl / sqrt((c_eff/h)^2 + (1/dt_hg)^2) (default cfl 0.8; see :meth:`SPHModel.stable_dt`). The
corrected-gradient operator with the kernel evaluated once is softer than a mesh at the particle scale (its
odd-even mode has no stiffness at all): its stability limit scales with h, not dp. ``stable_dt_estimate``
measures the limit by power iteration (a test asserts the step is below it).
"""

from __future__ import annotations

import numpy as np

from tlsph import integrate, materials
from tlsph.config import Config, derive
from tlsph.geometry import DRIVEN_LEFT, DRIVEN_RIGHT, FREE, Lattice, axis_indices, bar_lattice
from tlsph.sph import equations
from tlsph.sph.neighbours import Neighbours, build


def _no_tick(name: str) -> None:
    pass


class SPHModel:
    """State and operators of one SPH run (see the module docstring)."""

    def __init__(self, cfg: Config, lattice: Lattice | None = None, neighbours: Neighbours | None = None):
        d = derive(cfg)
        g, m, s = cfg.geometry, cfg.material, cfg.solver
        self.cfg, self.derived = cfg, d
        self.lat = lattice or bar_lattice(g.length, g.n_x, g.dimension, g.n_t, d.n_driven_layers)
        self.nb = neighbours or build(self.lat, d.h, s.kernel, planes=g.symmetry_planes)
        n = self.n = self.lat.n
        self.V = np.full(n, self.lat.volume)
        self.mass = m.density * self.V
        self.section = d.section
        self.dp, self.h, self.c_e = d.dp, d.h, d.c_e
        kind = self.lat.kind
        self.free = np.zeros((n, 3))
        self.free[kind == FREE, 0] = 1.0
        if g.lateral_motion == "free":
            self.free[:, 1:g.dimension] = 1.0  # the driven layers move laterally too: only their axial speed is set
        self.v_dir = np.zeros((n, 3))
        self.v_dir[kind == DRIVEN_LEFT, 0] = -cfg.load.velocity
        self.v_dir[kind == DRIVEN_RIGHT, 0] = cfg.load.velocity
        self.mp = materials.params_from_config(m)
        self.F = np.zeros((n, 3, 3))
        self.F[:] = np.eye(3)
        self.eps = np.zeros((n, 3, 3))
        self.sig = np.zeros((n, 3, 3))
        self.kappa = np.zeros(n)
        self.omega = np.zeros(n)
        self.U = np.zeros(n)
        self.work = np.zeros(n)
        self.axis_idx = axis_indices(self.lat)
        self.av_alpha, self.av_beta = s.av_alpha, s.av_beta
        self.hourglass, self.xsph = s.hourglass, s.xsph
        self.rho0, self.M = m.density, d.M
        self.mu_max = np.zeros(n)
        self._vx = np.zeros((n, 3))
        # XSPH smooths the free particles' motion only: the driven ones move exactly at +-v
        self._prescribed_mask_complement = self.free.copy()
        self._dt_hourglass = np.inf
        self.Q = np.zeros((n, 3, 3))
        nb_ = self.nb
        self.kw = np.zeros(0)
        self.dwr = np.zeros(0)
        if self.hourglass > 0 or self.av_alpha > 0 or self.av_beta > 0:
            self.kw = np.empty(nb_.n_pairs)
            self.dwr = np.empty(nb_.n_pairs)
            equations.stabilisation_weights(nb_.indptr, nb_.dX, nb_.nbr, self.V, nb_.kernel, nb_.dim, nb_.h,
                                            self.kw, self.dwr)
        if self.hourglass > 0:
            bound = equations.hourglass_stiffness_bound(nb_.indptr, self.kw)
            self._dt_hourglass = 2.0 / np.sqrt(2.0 * self.hourglass * self.M / self.rho0 * bound)

    # -- Model protocol -------------------------------------------------------------------------------------------
    def stable_dt(self) -> float:
        """1 / sqrt((c_eff / h)^2 + (1 / dt_hg)^2), with c_eff = c_e + 0.6 (alpha c_e + beta max mu).

        h / c_eff is the acoustic step with Monaghan's viscous correction: the stress operator of corrected
        reference-configuration SPH is stable up to 1.75-1.96 h/c_e (measured by power iteration in 1D and 3D,
        lambda 1.25-3.25, lateral motion restricted or free). dt_hg = 2 / omega_hg bounds the hourglass forces,
        omega_hg^2 <= 2 hg (M/rho0) max_i sum_j V_j W_ij/|X_ij|^2 (Gershgorin). Their frequencies add at most in
        quadrature-like fashion (lambda_max(K1 + K2) <= lambda_max(K1) + lambda_max(K2)), so the combination is
        stable at cfl = 1 with margin.
        """
        c = self.c_e
        if self.av_alpha > 0 or self.av_beta > 0:
            c += 0.6 * (self.av_alpha * self.c_e + self.av_beta * float(self.mu_max.max()))
        return 1.0 / np.sqrt((c / self.h) ** 2 + (1.0 / self._dt_hourglass) ** 2)

    def forces(self, u, v, x, t, dt, f_stress, f_visc, f_stab, timer=None) -> None:
        """One evaluation of the step (see the module docstring). ``timer(name)``, if given, is called after each
        kernel with its name (the benchmark's per-kernel profile)."""
        tick = timer or _no_tick
        nb_, mp = self.nb, self.mp
        if self.xsph > 0:
            equations.xsph_velocity(nb_.indptr, nb_.nbr, nb_.code, nb_.dX, self.V, v, self.omega, nb_.kernel,
                                    nb_.dim, nb_.h, self.xsph, self._vx)
            self._vx *= self._prescribed_mask_complement
            self._vx += v * (1.0 - self._prescribed_mask_complement)
            x += dt * self._vx
            tick("xsph_velocity")
        else:
            x[:] = u
            tick("copy x")
        equations.deformation_gradient(nb_.indptr, nb_.isplit, nb_.nbr, nb_.code, nb_.w, nb_.b, nb_.Ainv, u, self.F)
        tick("deformation_gradient")
        materials.update_tensor(self.F, self.eps, self.sig, self.kappa, self.omega, self.U, self.work, mp.model,
                                mp.lam, mp.mu, mp.eps_i, mp.eps_f, mp.compression_damage)
        tick("update_tensor")
        equations.corrected_stress(self.sig, nb_.Ainv, self.Q)
        tick("corrected_stress")
        equations.stress_forces(nb_.indptr, nb_.isplit, nb_.nbr, nb_.code, nb_.w, nb_.b, self.V, self.Q, f_stress)
        tick("stress_forces")
        if self.kw.size:
            equations.stabilisation_forces(nb_.indptr, nb_.nbr, nb_.code, nb_.dX, self.kw, self.dwr, self.V, self.F,
                                           u, x, v, self.omega, nb_.h, self.rho0, self.c_e, self.av_alpha,
                                           self.av_beta, self.hourglass, self.M, f_visc, f_stab, self.mu_max)
        else:
            f_visc[:] = 0.0
            f_stab[:] = 0.0
        tick("stabilisation_forces")

    def stored_energy(self) -> float:
        return integrate.dot(self.V, self.U)

    def stress_work(self) -> float:
        return integrate.dot(self.V, self.work)

    def axis(self, u, v, x) -> dict[str, np.ndarray]:
        i = self.axis_idx
        return {
            "x": self.lat.X[i, 0].copy(), "u": (x if self.xsph > 0 else u)[i, 0].copy(), "v": v[i, 0].copy(),
            "eps": self.eps[i, 0, 0].copy(), "sigma": self.sig[i, 0, 0].copy(), "omega": self.omega[i].copy(),
            "sigma_lat": self.sig[i, 1, 1].copy(),
        }

    def snapshot(self, u, v, x) -> dict[str, np.ndarray]:
        """Every particle's fields (for the ParaView file)."""
        return {
            "X": self.lat.X.copy(), "u": u.copy(), "v": v.copy(), "eps": self.eps.copy(), "sigma": self.sig.copy(),
            "omega": self.omega.copy(), "kappa": self.kappa.copy(), "U": self.U.copy(),
            "dissipated": (self.work - self.U).copy(), "kind": self.lat.kind.copy(),
        }

    # -- info -----------------------------------------------------------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        return {"n_free": self.lat.n_free, "n_driven": self.lat.n_driven, "n_ghost": self.nb.n_ghost,
                "n_pairs": self.nb.n_pairs}

    def stable_dt_estimate(self, iterations: int = 200, seed: int = 0) -> float:
        """2 / omega_max of the linear elastic operator (stress and hourglass forces), by power iteration on
        M^-1 K over the free DOFs."""
        rng = np.random.default_rng(seed)
        u = rng.standard_normal((self.n, 3)) * self.free
        f = np.zeros((self.n, 3))
        z = np.zeros((self.n, 3))
        saved = (self.kappa.copy(), self.omega.copy(), self.eps.copy(), self.sig.copy(), self.work.copy())
        lam = 0.0
        for _ in range(iterations):
            u *= 1e-9 / np.linalg.norm(u)  # tiny, so that no point reaches the damage threshold
            self.eps[:] = 0.0
            self.sig[:] = 0.0
            self.kappa[:] = 0.0
            self.omega[:] = 0.0
            fh = np.zeros_like(f)
            self.forces(u, z, z.copy(), 0.0, 0.0, f, z.copy(), fh)
            w = -((f + fh) / self.mass[:, None]) * self.free
            lam = float(np.vdot(u, w) / np.vdot(u, u))
            u = w
        self.kappa, self.omega, self.eps, self.sig, self.work = saved
        return 2.0 / np.sqrt(max(lam, 1e-300))
