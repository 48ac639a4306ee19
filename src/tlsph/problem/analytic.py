"""Exact solutions of the bar pulled at both ends (Bazant & Belytschko 1985, adapted to uniaxial strain).

The bar occupies -L <= x <= L (2L = 200 mm), is at rest at t = 0 and from t = 0 its ends move outward at speed v.
In uniaxial strain the wave speed is c_e = sqrt(M/rho) with M = E(1-nu)/((1+nu)(1-2nu)) (eq. 2-10). The
derivation is in ``docs/theory.md``. Both solutions hold for 0 <= t <= 2L/c_e: after that the waves reflected at the
centre (b), or the waves that crossed it (a), reach the driven ends and reflect again.

(a) elastic: two step waves of strain v/c_e run inward from the ends (eq. 2-11, 2-12), meet at t* = L/c_e and
    superpose to 2v/c_e with zero particle velocity.
(b) local softening: if eps_i < 2v/c_e (and v/c_e < eps_i, so the incoming waves do not damage the bar) the
    centre point enters softening at t*, its stress drops to zero at once whatever the softening curve, and each
    half of the bar sees a free end at x = 0. Unloading waves run outward at c_e; behind them (|x| < c_e (t - t*))
    sigma = 0, eps = 0 and the particle velocity is +-2v; the displacement jumps at x = 0 by 4v(t - t*), the crack
    opening. The softening zone has zero width and dissipates no energy.

Energies are per unit cross-section area [mJ/mm^2]. Units: mm, tonne, s, N, MPa, mJ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tlsph.config import derive


@dataclass(frozen=True)
class Bar:
    """The problem data: half length L [mm], density rho [t/mm^3], constrained modulus M [MPa], speed v [mm/s]."""

    L: float
    rho: float
    M: float
    v: float
    eps_i: float | None = None  # damage initiation strain; None: elastic material

    @property
    def c(self) -> float:
        return float(np.sqrt(self.M / self.rho))

    @property
    def t_star(self) -> float:
        """Arrival of the two waves at the centre, L/c_e [s]."""
        return self.L / self.c

    @property
    def t_end(self) -> float:
        """End of the window in which the solutions hold, 2L/c_e [s]."""
        return 2 * self.L / self.c

    @property
    def softens(self) -> bool:
        """True when the local continuum softens at the centre: v/c_e < eps_i < 2v/c_e."""
        e = self.v / self.c
        return self.eps_i is not None and e < self.eps_i < 2 * e

    @classmethod
    def from_config(cls, cfg) -> "Bar":
        d = derive(cfg)
        eps_i = cfg.material.eps_i if cfg.material.model == "damage-linear" else None
        return cls(L=d.L, rho=cfg.material.density, M=d.M, v=cfg.load.velocity, eps_i=eps_i)

    # -- fields --------------------------------------------------------------------------------------------------
    def _check_t(self, t: float) -> None:
        if not (0 <= t <= self.t_end * (1 + 1e-12)):
            raise ValueError(f"t = {t:g} s is outside the window 0 <= t <= 2L/c_e = {self.t_end:g} s")

    def fields(self, x, t: float, softening: bool | None = None):
        """Displacement u [mm], velocity [mm/s], strain [-], stress [MPa] at positions ``x`` and time ``t``.

        ``softening`` picks solution (b) (default: whenever :attr:`softens`). At x = 0 in (b) the displacement
        is discontinuous: u(0) is returned as 0 (the mean of the two sides) and the strain there, a Dirac delta
        of weight 4v(t - t*), is not represented (it is the crack opening, :meth:`opening`).
        """
        self._check_t(t)
        soft = self.softens if softening is None else softening
        x = np.asarray(x, dtype=float)
        c, L, v = self.c, self.L, self.v
        # wave from the left end (moving right) and from the right end (moving left), eq. (2-11)
        tl = np.maximum(t - (x + L) / c, 0.0)
        tr = np.maximum(t - (L - x) / c, 0.0)
        u = -v * tl + v * tr
        vel = -v * (tl > 0) + v * (tr > 0)
        eps = (v / c) * ((tl > 0).astype(float) + (tr > 0).astype(float))
        if soft and t > self.t_star:
            s = c * (t - self.t_star)  # unloading fronts at x = +-s
            ax = np.abs(x)
            behind = ax < s
            sign = np.sign(x)
            # outside the unloading zone only the wave from the near end has arrived
            near = np.where(x >= 0, tr, tl)
            u_out = sign * v * near
            vel_out = sign * v * (near > 0)
            eps_out = (v / c) * (near > 0)
            u = np.where(behind, sign * 2 * v * (t - self.t_star), u_out)
            vel = np.where(behind, sign * 2 * v, vel_out)
            eps = np.where(behind, 0.0, eps_out)
            u = np.where(x == 0, 0.0, u)
            vel = np.where(x == 0, 0.0, vel)
        return u, vel, eps, self.M * eps

    def opening(self, t: float, softening: bool | None = None) -> float:
        """Displacement jump at x = 0 (crack opening) [mm]: 4v(t - t*) in (b), 0 in (a)."""
        self._check_t(t)
        soft = self.softens if softening is None else softening
        return 4 * self.v * max(t - self.t_star, 0.0) if soft else 0.0

    def breakpoints(self, t: float, softening: bool | None = None) -> np.ndarray:
        """Positions where the fields jump at time t (wave fronts, unloading fronts, the centre)."""
        soft = self.softens if softening is None else softening
        c, L = self.c, self.L
        pts = [-L, L, -L + c * t, L - c * t, 0.0]
        if soft and t > self.t_star:
            s = c * (t - self.t_star)
            pts += [-s, s]
        return np.unique(np.clip(pts, -L, L))

    # -- energies per unit cross-section [mJ/mm^2] --------------------------------------------------------------
    def energies(self, t: float, softening: bool | None = None) -> dict[str, float]:
        """External work, kinetic, elastic and dissipated energy per mm^2 of cross-section at time t.

        Kinetic and elastic energy are integrated exactly over the piecewise-constant fields (midpoint value
        times length of each piece between breakpoints). External work is the end force times the end speed
        integrated in time: the stress at the ends is rho c_e v for 0 < t < 2L/c_e in both solutions. The
        dissipated energy is zero in both (the softening zone of (b) has zero width).
        """
        self._check_t(t)
        b = self.breakpoints(t, softening)
        mids = 0.5 * (b[1:] + b[:-1])
        lengths = np.diff(b)
        _, vel, eps, sig = self.fields(mids, t, softening)
        kinetic = float(np.sum(0.5 * self.rho * vel**2 * lengths))
        elastic = float(np.sum(0.5 * sig * eps * lengths))
        # the end stress is constant over the window; read it where no reflected wave can have arrived
        _, _, _, s_end = self.fields(np.array([self.L * (1 - 1e-9)]), 0.5 * self.t_star, softening)
        external = 2 * float(s_end[0]) * self.v * t
        return {"external_work": external, "kinetic": kinetic, "elastic": elastic, "dissipated": 0.0}


def exact_for(cfg, x, t: float):
    """(u, vel, eps, sigma) of the exact solution for a config at positions x [mm] and time t [s]."""
    return Bar.from_config(cfg).fields(x, t)
