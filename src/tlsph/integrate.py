"""Central-difference (leapfrog) time integration and the energy ledger, shared by the SPH and FE solvers.

A solver supplies a :class:`Model`: nodal masses, which degrees of freedom are prescribed (the driven ends at
+-v, the restricted lateral motion at 0), a stable time step, and a function that, from the displacements u^{n+1}
and the half-step velocities v^{n+1/2}, updates its material state and writes the nodal forces split into stress,
viscous and stabilisation parts. The integrator knows no physics (JAX-MD's split of ``init``/``apply``):

    v^{n+1/2} = v^{n-1/2} + (dt^{n-1/2} + dt^{n+1/2})/2 * f^n / m      (free DOFs; prescribed DOFs: v = v_p(t))
    u^{n+1}   = u^n + dt^{n+1/2} v^{n+1/2}

Energy ledger (per mm^2 of cross-section after division by ``model.section``):

* work of each force part over a step by the trapezoidal rule, 1/2 (f^n + f^{n+1}) . (u^{n+1} - u^n);
* external work W = minus the work of all internal forces on the prescribed DOFs (the reactions that keep them
  moving at v_p); the driven particles' own kinetic energy is constant and is left out of both sides;
* kinetic energy of the free DOFs K^n = 1/2 m v^{n-1/2} . v^{n+1/2} (the product form, for which the leapfrog
  scheme balances the trapezoidal work exactly at constant dt);
* the model reports its stored elastic energy U and its stress work; dissipated-by-damage = stress work - U;
* balance error = W - (K + U + D_damage + D_viscosity + W_stabilisation).

Output times are hit exactly: when an output time is less than two steps ahead, the two steps before it are
shortened to reach it in equal halves.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.errors import SimulationError


class Model(Protocol):
    n: int
    mass: np.ndarray  # (n,)
    free: np.ndarray  # (n, 3) float: 1 where the DOF is free, 0 where prescribed
    v_dir: np.ndarray  # (n, 3) prescribed velocity at full load (0 on restricted DOFs)
    section: float  # cross-section area [mm^2] the energies are divided by

    def stable_dt(self) -> float: ...

    def forces(self, u, v, x, t: float, dt: float, f_stress, f_visc, f_stab) -> None: ...

    def stored_energy(self) -> float: ...

    def stress_work(self) -> float: ...

    def axis(self, u, v, x) -> dict[str, np.ndarray]: ...


@nb.njit(cache=True, parallel=True)
def _kick(v_new, v_old, f, inv_m, free, v_dir, scale, dtk):
    n = v_new.shape[0]
    for i in nb.prange(n):
        for a in range(3):
            if free[i, a] > 0.0:
                v_new[i, a] = v_old[i, a] + dtk * f[i, a] * inv_m[i]
            else:
                v_new[i, a] = v_dir[i, a] * scale


@nb.njit(cache=True, parallel=True)
def _drift(u, v, dt):
    n = u.shape[0]
    for i in nb.prange(n):
        for a in range(3):
            u[i, a] += dt * v[i, a]


@nb.njit(cache=True, parallel=True)
def _kinetic(v_old, v_new, mass, free):
    n = v_old.shape[0]
    s = 0.0
    for i in nb.prange(n):
        k = 0.0
        for a in range(3):
            k += free[i, a] * v_old[i, a] * v_new[i, a]
        s += 0.5 * mass[i] * k
    return s


@nb.njit(cache=True, parallel=True)
def _works(fs0, fs1, fv0, fv1, fh0, fh1, v, dt, free):
    """Trapezoidal work over one step: (external on prescribed DOFs, viscous, stabilisation) as positive losses."""
    n = v.shape[0]
    wext = 0.0
    wvis = 0.0
    wstab = 0.0
    for i in nb.prange(n):
        e = 0.0
        q = 0.0
        s = 0.0
        for a in range(3):
            du = dt * v[i, a]
            fv = 0.5 * (fv0[i, a] + fv1[i, a])
            fh = 0.5 * (fh0[i, a] + fh1[i, a])
            ft = 0.5 * (fs0[i, a] + fs1[i, a]) + fv + fh
            e += (1.0 - free[i, a]) * ft * du
            q += fv * du
            s += fh * du
        wext -= e
        wvis -= q
        wstab -= s
    return wext, wvis, wstab


@nb.njit(cache=True, parallel=True)
def dot(a, b):
    """sum_i a_i b_i, compiled: numpy's dot goes through BLAS, whose own threads fight numba's for the cores."""
    s = 0.0
    for i in nb.prange(a.shape[0]):
        s += a[i] * b[i]
    return s


@nb.njit(cache=True, parallel=True)
def _momentum(v, mass, free):
    """Axial momentum of the free DOFs."""
    s = 0.0
    for i in nb.prange(v.shape[0]):
        s += free[i, 0] * mass[i] * v[i, 0]
    return s


@nb.njit(cache=True, parallel=True)
def _reaction(f, free):
    """Axial force that the prescribed DOFs exert on the rest: minus the internal force on them."""
    s = 0.0
    for i in nb.prange(f.shape[0]):
        s -= (1.0 - free[i, 0]) * f[i, 0]
    return s


@dataclass
class RunOutput:
    history: dict[str, np.ndarray]
    profiles: list  # list of (t, axis dict)
    snapshots: list  # list of (t, full-field dict) from ``snapshot``
    steps: int
    wall_s: float
    status: str = "complete"
    error: str | None = None
    extra: dict = field(default_factory=dict)


def run(
    model: Model,
    t_c: float,
    end_time_c: float,
    output_times_c: list[float],
    cfl: float,
    ramp_time_c: float = 0.0,
    history_stride: int = 1,
    measures: Callable[[dict], dict] | None = None,
    progress: Callable[[float, int], None] | None = None,
    snapshot: Callable[[np.ndarray, np.ndarray, np.ndarray], dict] | None = None,
) -> RunOutput:
    """Integrate ``model`` from rest to ``end_time_c`` (units of t_c = L/c_e); see the module docstring.

    ``measures(axis)`` turns an axis profile into history scalars (centre strain, widths, ...); ``progress(t_c, n)``
    is called every ~0.2 s of wall time; ``snapshot(u, v, x)`` returns full fields stored at each output time.
    A KeyboardInterrupt returns what was recorded, with status ``interrupted``.
    """
    n = model.n
    u = np.zeros((n, 3))
    x = np.zeros((n, 3))  # model-defined positions (XSPH); models that do not use them leave them alone
    v_old = np.zeros((n, 3))
    v_new = np.zeros((n, 3))
    inv_m = 1.0 / model.mass
    free = np.ascontiguousarray(model.free, dtype=float)
    v_dir = np.ascontiguousarray(model.v_dir, dtype=float)
    f0 = [np.zeros((n, 3)) for _ in range(3)]  # stress, viscous, stabilisation at step n
    f1 = [np.zeros((n, 3)) for _ in range(3)]  # at step n+1
    ftot = np.zeros((n, 3))

    t_end = end_time_c * t_c
    outs = sorted({float(o) * t_c for o in output_times_c})
    ramp = ramp_time_c * t_c

    def scale_at(tm: float) -> float:
        return 1.0 if ramp <= 0 else min(1.0, tm / ramp)

    hist: dict[str, list] = {k: [] for k in (
        "time", "time_c", "external_work", "kinetic", "elastic", "dissipated_damage", "dissipated_viscosity",
        "stabilisation_work", "balance_error", "momentum", "impulse")}
    profiles, snaps = [], []
    W_ext = W_vis = W_stab = 0.0
    impulse = 0.0  # of the prescribed DOFs on the free ones, up to v^{n+1/2} (axial)
    t = 0.0
    dt_prev = 0.0
    step = 0
    next_out = 0
    t_wall = _time.perf_counter()
    last_progress = t_wall
    status, error = "complete", None
    model.forces(u, v_old, x, 0.0, 0.0, f0[0], f0[1], f0[2])
    tol = 1e-9 * t_c
    try:
        while True:
            at_end = t >= t_end - tol
            dt_crit = cfl * model.stable_dt()
            if not (dt_crit > 0 and math.isfinite(dt_crit)):
                raise SimulationError(f"non-finite stable time step {dt_crit!r} at t = {t / t_c:.4f} L/c_e")
            dt = dt_crit
            is_out = next_out < len(outs) and abs(t - outs[next_out]) <= tol
            k_next = next_out + 1 if is_out else next_out
            target = min(outs[k_next] if k_next < len(outs) else t_end, t_end)
            remaining = target - t
            if remaining > tol:
                if remaining <= dt:
                    dt = remaining
                elif remaining < 2 * dt:
                    dt = 0.5 * remaining
            dt_kick = dt if not at_end else (dt_prev if dt_prev > 0 else dt)
            np.add(f0[0], f0[1], out=ftot)
            ftot += f0[2]
            _kick(v_new, v_old, ftot, inv_m, free, v_dir, scale_at(t + 0.5 * dt_kick),
                  0.5 * (dt_prev + dt_kick))
            impulse += 0.5 * (dt_prev + dt_kick) * _reaction(ftot, free)
            if step % history_stride == 0 or is_out or at_end:
                K = _kinetic(v_old, v_new, model.mass, free)
                U = model.stored_energy()
                Dd = model.stress_work() - U
                bal = W_ext - (K + U + Dd + W_vis + W_stab)
                if not math.isfinite(bal):
                    raise SimulationError(f"energies became non-finite at step {step}, t = {t / t_c:.4f} L/c_e")
                s = model.section
                for k, val in (("time", t), ("time_c", t / t_c), ("external_work", W_ext / s),
                               ("kinetic", K / s), ("elastic", U / s), ("dissipated_damage", Dd / s),
                               ("dissipated_viscosity", W_vis / s), ("stabilisation_work", W_stab / s),
                               ("balance_error", bal / s), ("momentum", _momentum(v_new, model.mass, free) / s),
                               ("impulse", impulse / s)):
                    hist[k].append(val)
                v_mid = 0.5 * (v_old + v_new)
                ax = model.axis(u, v_mid, x)
                if measures is not None:
                    for k, val in measures(ax).items():
                        hist.setdefault(k, []).append(val)
                if is_out:
                    profiles.append((t, ax))
                    if snapshot is not None:
                        snaps.append((t, snapshot(u, v_mid, x)))
                    next_out += 1
            if at_end:
                break
            _drift(u, v_new, dt)
            model.forces(u, v_new, x, t + dt, dt, f1[0], f1[1], f1[2])
            we, wv, ws = _works(f0[0], f1[0], f0[1], f1[1], f0[2], f1[2], v_new, dt, free)
            W_ext += we
            W_vis += wv
            W_stab += ws
            f0, f1 = f1, f0
            v_old, v_new = v_new, v_old
            dt_prev = dt
            t += dt
            step += 1
            if progress is not None:
                now = _time.perf_counter()
                if now - last_progress > 0.2:
                    progress(t / t_c, step)
                    last_progress = now
    except KeyboardInterrupt:
        status, error = "interrupted", "interrupted by the user (KeyboardInterrupt)"
    except SimulationError as e:
        status, error = "failed", str(e)
    if progress is not None and status == "complete":
        progress(t / t_c, step)
    history = {k: np.asarray(v, dtype=float) for k, v in hist.items()}
    return RunOutput(history, profiles, snaps, step, _time.perf_counter() - t_wall, status, error)
