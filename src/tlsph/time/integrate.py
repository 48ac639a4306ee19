"""Central-difference (leapfrog) time integration and the energy ledger: a state value and a step that knows no
physics (JAX-MD's ``init``/``step`` split), shared by the SPH and FE solvers.

A solver supplies a :class:`Model`: nodal masses, the names of its force channels (the first is the stress, whose
work the material books itself; the others are dissipative or stabilising terms whose work is booked here), its
material state (:meth:`Model.init_material`, a dict of arrays that lives in the :class:`State`), a stable time
step, and ``forces``, which from the displacements u^{n+1} and the half-step velocities v^{n+1/2} updates the
material state and writes the nodal forces of each channel. A :class:`Boundary` says which degrees of freedom are
prescribed and at what velocity. Everything a step needs is in the :class:`State`; the model holds only fixed data
and scratch arrays that every step overwrites before reading them.

    v^{n+1/2} = v^{n-1/2} + (dt^{n-1/2} + dt^{n+1/2})/2 * f^n / m      (free DOFs; prescribed DOFs: v = v_p(t))
    u^{n+1}   = u^n + dt^{n+1/2} v^{n+1/2}

Energy ledger (in mJ; a runner divides by a section if it wants energies per area):

* work of each channel over a step by the trapezoidal rule, 1/2 (f^n + f^{n+1}) . (u^{n+1} - u^n);
* external work W = minus the work of all internal forces on the prescribed DOFs (the reactions that keep them
  moving at v_p); the driven particles' own kinetic energy is constant and is left out of both sides;
* kinetic energy of the free DOFs K^n = 1/2 m v^{n-1/2} . v^{n+1/2} (the product form, for which the leapfrog
  scheme balances the trapezoidal work exactly at constant dt);
* the model reports its stored elastic energy U and its stress work; dissipated-by-damage = stress work - U;
* balance error = W - (K + U + D_damage + sum of the other channels' losses).

One pass of :func:`run` per step: choose dt (:meth:`CentralDifference.stable_step`, shortened before output
times), :meth:`~CentralDifference.kick`, let the observers look (they see u^n, v^{n-1/2}, v^{n+1/2}, f^n at t^n),
then :meth:`~CentralDifference.advance`. Output times are hit exactly: when an output time is less than two
steps ahead, the two steps before it are shortened to reach it in equal halves. Times are in seconds.
"""

from __future__ import annotations

import copy
import math
import signal
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.errors import SimulationError

Timer = Callable[[str], None]  # called after each kernel with its name (the benchmark's per-kernel profile)
MAX_CHANNELS = 3  # stress plus at most two booked channels (the compiled work sum has one accumulator each)


class Model(Protocol):
    n: int
    mass: np.ndarray  # (n,)
    channels: tuple[str, ...]  # force channels; channels[0] is the stress

    def init_material(self) -> dict[str, np.ndarray]: ...

    def stable_dt(self, material: dict) -> float: ...

    def forces(self, material: dict, u, v, x, t: float, dt: float, f, timer: Timer | None = None) -> None: ...

    def stored_energy(self, material: dict) -> float: ...

    def stress_work(self, material: dict) -> float: ...

    def costs(self) -> dict[str, tuple[float, float]]: ...


@dataclass(frozen=True)
class Prescribed:
    """One group of prescribed DOFs: the components ``components`` of the points ``points`` move with
    ``value`` f(t), f a time function (f(0) = 0 unless a step), as a ``quantity``:

    - ``"velocity"`` [mm/s]: v^{n+1/2} = value f(t^n + dt/2);
    - ``"displacement"`` [mm]: v^{n+1/2} = value (f(t^{n+1}) - f(t^n)) / dt, so that the drift
      u^{n+1} = u^n + dt v^{n+1/2} puts the DOFs at value f(t^{n+1}) (to round-off).
    """

    points: np.ndarray  # (k,) int64
    components: np.ndarray  # (c,) int64
    quantity: str
    value: float
    history: Callable[[float], float]

    def velocity(self, t: float, dt: float) -> float:
        if self.quantity == "velocity":
            return self.value * self.history(t + 0.5 * dt)
        if dt <= 0:
            return 0.0
        return self.value * (self.history(t + dt) - self.history(t)) / dt


@dataclass(frozen=True)
class Boundary:
    """Prescribed velocities: ``free`` (n, 3) is 1 on free DOFs and 0 on prescribed ones, which move at
    ``velocity`` (n, 3) times min(1, t / ramp_time) (a step when ``ramp_time`` is 0) [mm/s, s] (the bar's), or,
    when ``groups`` are given, each group at its own time function (:class:`Prescribed`; ``velocity`` is then
    the array they are written into, DOFs of no group at 0)."""

    free: np.ndarray
    velocity: np.ndarray
    ramp_time: float = 0.0
    groups: tuple[Prescribed, ...] = ()

    def scale(self, t: float) -> float:
        return 1.0 if self.ramp_time <= 0 else min(1.0, t / self.ramp_time)

    def fill(self, t: float, dt: float, out: np.ndarray) -> None:
        """The prescribed velocities v^{n+1/2} of the step from ``t`` of length ``dt`` into ``out`` (n, 3)."""
        for g in self.groups:
            out[g.points[:, None], g.components[None, :]] = g.velocity(t, dt)


@dataclass
class State:
    """Everything a run needs to continue: a value (``copy.deepcopy`` gives an independent run).

    u (n, 3) at t^n; v (n, 3) = v^{n-1/2}; x (n, 3) the model-defined positions (XSPH); f (channels, n, 3) at t^n;
    t, dt_prev = dt^{n-1/2} [s]; step n; ``work`` [mJ]: external work and the loss of each booked channel (same
    order as ``model.channels[1:]``); ``impulse`` (3,) of the prescribed DOFs on the free ones up to v^{n-1/2}
    [N s]; ``material`` the model's arrays (strain, stress, history, ...). ``v_half``, ``f_next`` and ``kick_impulse``
    are the kick's results inside a step (v^{n+1/2}, the next forces, the impulse of this kick), kept here so
    that no array is allocated per step.
    """

    u: np.ndarray
    v: np.ndarray
    x: np.ndarray
    f: np.ndarray
    t: float
    dt_prev: float
    step: int
    work: np.ndarray
    impulse: np.ndarray
    material: dict[str, np.ndarray]
    v_half: np.ndarray
    f_next: np.ndarray
    kick_impulse: np.ndarray = field(default_factory=lambda: np.zeros(3))
    dt: float = 0.0  # dt^{n+1/2} of the current kick
    observed: int = -1  # the step the observers last looked at (a continued run does not look twice)

    def copy(self) -> "State":
        return copy.deepcopy(self)


@nb.njit(cache=True, parallel=True)
def _kick(v_new, v_old, f, ftot, inv_m, free, v_dir, scale, dtk):
    """ftot = sum_c f[c] (channel 0, then each channel in turn) and v^{n+1/2} = v^{n-1/2} + dtk ftot / m on the
    free DOFs, the prescribed velocity on the others: one pass over the forces instead of a numpy sum before."""
    n = v_new.shape[0]
    nch = f.shape[0]
    for i in nb.prange(n):
        for a in range(3):
            s = f[0, i, a]
            for c in range(1, nch):
                s += f[c, i, a]
            ftot[i, a] = s
            if free[i, a] > 0.0:
                v_new[i, a] = v_old[i, a] + dtk * s * inv_m[i]
            else:
                v_new[i, a] = v_dir[i, a] * scale


@nb.njit(cache=True, parallel=True)
def _drift(u, v, dt):
    n = u.shape[0]
    for i in nb.prange(n):
        for a in range(3):
            u[i, a] += dt * v[i, a]


SUM_BLOCK = 1024  # items per block of the compiled sums (partial sums per block, then summed serially in order)

# The sums below: fixed blocks, summed in order: the same bits on any number of threads (a prange reduction
# splits the items by thread count). Each block loops over slices from 0, so that the indices are known
# non-negative (no wraparound checks: as fast as the prange reduction); the partials are np.empty, since np.zeros
# would be a parallel region of its own.


@nb.njit(cache=True, parallel=True)
def _kinetic(v_old, v_new, mass, free):
    """Kinetic energy 1/2 sum_i m_i free_i v_old_i . v_new_i (product form). Fixed blocks, summed in order: the
    same bits on any number of threads."""
    n = v_old.shape[0]
    nblk = (n + SUM_BLOCK - 1) // SUM_BLOCK
    part = np.empty(nblk)  # every block writes its entry
    for blk in nb.prange(nblk):
        lo = blk * SUM_BLOCK
        hi = min(n, lo + SUM_BLOCK)
        vo = v_old[lo:hi]
        vn = v_new[lo:hi]
        m = mass[lo:hi]
        fr = free[lo:hi]
        s = 0.0
        for i in range(hi - lo):
            k = 0.0
            for a in range(3):
                k += fr[i, a] * vo[i, a] * vn[i, a]
            s += 0.5 * m[i] * k
        part[blk] = s
    total = 0.0
    for blk in range(nblk):
        total += part[blk]
    return total


@nb.njit(cache=True, parallel=True)
def _works(f0, f1, v, dt, free):
    """Trapezoidal work over one step: (external on prescribed DOFs, loss of channel 1, loss of channel 2).

    f0, f1 are (channels, n, 3) at the start and end of the step; channel 0 is the stress (booked by the
    material), channels 1 and 2 (where present) are booked here as positive losses. Fixed blocks, summed in
    order: the same bits on any number of threads."""
    n = v.shape[0]
    nch = f0.shape[0]
    nblk = (n + SUM_BLOCK - 1) // SUM_BLOCK
    part = np.empty((nblk, 3))  # every block writes its entry
    for blk in nb.prange(nblk):
        lo = blk * SUM_BLOCK
        hi = min(n, lo + SUM_BLOCK)
        p0 = f0[0, lo:hi]  # one channel per slice (C-contiguous); a missing channel reads the last one, unused
        q0 = f1[0, lo:hi]
        p1 = f0[min(1, nch - 1), lo:hi]
        q1 = f1[min(1, nch - 1), lo:hi]
        p2 = f0[min(2, nch - 1), lo:hi]
        q2 = f1[min(2, nch - 1), lo:hi]
        vb = v[lo:hi]
        fr = free[lo:hi]
        wext = 0.0
        w1 = 0.0
        w2 = 0.0
        for i in range(hi - lo):
            e = 0.0
            q = 0.0
            s = 0.0
            for a in range(3):
                du = dt * vb[i, a]
                ft = 0.5 * (p0[i, a] + q0[i, a])
                if nch > 1:
                    fv = 0.5 * (p1[i, a] + q1[i, a])
                    ft = ft + fv
                    q += fv * du
                if nch > 2:
                    fh = 0.5 * (p2[i, a] + q2[i, a])
                    ft = ft + fh
                    s += fh * du
                e += (1.0 - fr[i, a]) * ft * du
            wext -= e
            w1 -= q
            w2 -= s
        part[blk, 0] = wext
        part[blk, 1] = w1
        part[blk, 2] = w2
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for blk in range(nblk):
        t0 += part[blk, 0]
        t1 += part[blk, 1]
        t2 += part[blk, 2]
    return t0, t1, t2


@nb.njit(cache=True, parallel=True)
def dot(a, b):
    """sum_i a_i b_i, compiled: numpy's dot goes through BLAS, whose own threads fight numba's for the cores.
    Fixed blocks, summed in order: the same bits on any number of threads."""
    n = a.shape[0]
    nblk = (n + SUM_BLOCK - 1) // SUM_BLOCK
    part = np.empty(nblk)  # every block writes its entry
    for blk in nb.prange(nblk):
        lo = blk * SUM_BLOCK
        hi = min(n, lo + SUM_BLOCK)
        ab = a[lo:hi]
        bb = b[lo:hi]
        s = 0.0
        for i in range(hi - lo):
            s += ab[i] * bb[i]
        part[blk] = s
    total = 0.0
    for blk in range(nblk):
        total += part[blk]
    return total


@nb.njit(cache=True, parallel=True)
def _momentum(v, mass, free):
    """Momentum (3,) of the free DOFs; fixed blocks, summed in order: the same bits on any number of threads."""
    n = v.shape[0]
    nblk = (n + SUM_BLOCK - 1) // SUM_BLOCK
    part = np.empty((nblk, 3))  # every block writes its entry
    for blk in nb.prange(nblk):
        lo = blk * SUM_BLOCK
        hi = min(n, lo + SUM_BLOCK)
        vb = v[lo:hi]
        m = mass[lo:hi]
        fr = free[lo:hi]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for i in range(hi - lo):
            s0 += fr[i, 0] * m[i] * vb[i, 0]
            s1 += fr[i, 1] * m[i] * vb[i, 1]
            s2 += fr[i, 2] * m[i] * vb[i, 2]
        part[blk, 0] = s0
        part[blk, 1] = s1
        part[blk, 2] = s2
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for blk in range(nblk):
        t0 += part[blk, 0]
        t1 += part[blk, 1]
        t2 += part[blk, 2]
    return t0, t1, t2


@nb.njit(cache=True, parallel=True)
def _reaction(f, free):
    """Force (3,) that the prescribed DOFs exert on the rest: minus the internal force on them. Fixed blocks,
    summed in order: the same bits on any number of threads."""
    n = f.shape[0]
    nblk = (n + SUM_BLOCK - 1) // SUM_BLOCK
    part = np.empty((nblk, 3))  # every block writes its entry
    for blk in nb.prange(nblk):
        lo = blk * SUM_BLOCK
        hi = min(n, lo + SUM_BLOCK)
        fb = f[lo:hi]
        fr = free[lo:hi]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for i in range(hi - lo):
            s0 -= (1.0 - fr[i, 0]) * fb[i, 0]
            s1 -= (1.0 - fr[i, 1]) * fb[i, 1]
            s2 -= (1.0 - fr[i, 2]) * fb[i, 2]
        part[blk, 0] = s0
        part[blk, 1] = s1
        part[blk, 2] = s2
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    for blk in range(nblk):
        t0 += part[blk, 0]
        t1 += part[blk, 1]
        t2 += part[blk, 2]
    return t0, t1, t2


class CentralDifference:
    """The explicit central-difference scheme for one model and its boundary (see the module docstring).

    ``cfl`` is the fraction of the model's stable step taken. ``timer(name)``, if set, is called after each
    kernel of a step (the model's kernels included): the benchmark's profile observer.
    """

    def __init__(self, model: Model, bc: Boundary, cfl: float):
        if not 1 <= len(model.channels) <= MAX_CHANNELS:
            raise ValueError(f"a model has 1 to {MAX_CHANNELS} force channels, not {len(model.channels)}")
        # the compiled kernels index these arrays unchecked: a wrong shape would read past their ends
        shapes = {"boundary free": np.shape(bc.free), "boundary velocity": np.shape(bc.velocity)}
        for name, shape in shapes.items():
            if shape != (model.n, 3):
                raise ValueError(f"{name} has shape {shape}; it must be (n, 3) = ({model.n}, 3)")
        if np.shape(model.mass) != (model.n,):
            raise ValueError(f"model mass has shape {np.shape(model.mass)}; it must be (n,) = ({model.n},)")
        self.model, self.bc, self.cfl = model, bc, float(cfl)
        self.free = np.ascontiguousarray(bc.free, dtype=float)
        self.v_dir = np.ascontiguousarray(bc.velocity, dtype=float)
        if bc.groups:  # written every step: the integrator's own array, not the boundary's
            self.v_dir = self.v_dir.copy()
        self.inv_m = 1.0 / model.mass
        self.nch = len(model.channels)
        self._ftot = np.zeros((model.n, 3))
        self.timer: Timer | None = None

    @property
    def booked(self) -> tuple[str, ...]:
        """Names of the ledger entries of ``State.work``: the external work, then each booked channel."""
        return ("external",) + tuple(self.model.channels[1:])

    def init(self) -> State:
        """The state at t = 0: at rest, undeformed, with the forces f^0 evaluated."""
        n, nch = self.model.n, self.nch
        z = lambda: np.zeros((n, 3))  # noqa: E731
        st = State(u=z(), v=z(), x=z(), f=np.zeros((nch, n, 3)), t=0.0, dt_prev=0.0, step=0,
                   work=np.zeros(nch), impulse=np.zeros(3), material=self.model.init_material(), v_half=z(),
                   f_next=np.zeros((nch, n, 3)))
        self.model.forces(st.material, st.u, st.v, st.x, 0.0, 0.0, st.f)
        return st

    def stable_step(self, state: State) -> float:
        dt = self.cfl * self.model.stable_dt(state.material)
        self._tick("stable_dt")
        return dt

    def _tick(self, name: str) -> None:
        if self.timer is not None:
            self.timer(name)

    def kick(self, state: State, dt: float) -> None:
        """v^{n+1/2} into ``state.v_half`` with dt^{n+1/2} = ``dt``; the impulse of the kick into
        ``state.kick_impulse`` (added to ``state.impulse`` by :meth:`advance`). Repeatable: it reads only
        v^{n-1/2}, f^n and t^n."""
        ftot = self._ftot
        dtk = 0.5 * (state.dt_prev + dt)
        if self.bc.groups:
            self.bc.fill(state.t, dt, self.v_dir)
            scale = 1.0
        else:
            scale = self.bc.scale(state.t + 0.5 * dt)
        _kick(state.v_half, state.v, state.f, ftot, self.inv_m, self.free, self.v_dir, scale, dtk)
        self._tick("_kick")
        r = _reaction(ftot, self.free)
        state.kick_impulse[0] = dtk * r[0]
        state.kick_impulse[1] = dtk * r[1]
        state.kick_impulse[2] = dtk * r[2]
        state.dt = dt
        self._tick("_reaction")

    def advance(self, state: State, dt: float) -> State:
        """From the kicked state at t^n to t^{n+1} = t^n + dt: drift, forces, work of the step."""
        m = self.model
        state.impulse += state.kick_impulse
        _drift(state.u, state.v_half, dt)
        self._tick("_drift")
        m.forces(state.material, state.u, state.v_half, state.x, state.t + dt, dt, state.f_next, self.timer)
        w = _works(state.f, state.f_next, state.v_half, dt, self.free)
        for c in range(self.nch):
            state.work[c] += w[c]
        self._tick("_works")
        state.f, state.f_next = state.f_next, state.f
        state.v, state.v_half = state.v_half, state.v
        state.dt_prev = dt
        state.t += dt
        state.step += 1
        return state

    def step(self, state: State, dt: float) -> State:
        """One whole step of length ``dt`` (kick, then advance)."""
        self.kick(state, dt)
        return self.advance(state, dt)

    # -- what observers read (after a kick) ----------------------------------------------------------------------
    def energies(self, state: State) -> dict[str, float]:
        """The ledger at t^n of a kicked state [mJ]: external_work, kinetic, elastic, dissipated_damage, the loss of
        each booked channel (by name) and balance_error."""
        m = self.model
        K = _kinetic(state.v, state.v_half, m.mass, self.free)
        U = m.stored_energy(state.material)
        Dd = m.stress_work(state.material) - U
        out = {"external_work": float(state.work[0]), "kinetic": K, "elastic": U, "dissipated_damage": Dd}
        total = K + U + Dd
        for c, name in enumerate(m.channels[1:], 1):
            out[name] = float(state.work[c])
            total = total + state.work[c]
        out["balance_error"] = float(state.work[0] - total)
        return out

    @property
    def total_force(self) -> np.ndarray:
        """The total force (n, 3) of every channel at t^n, as the last kick summed it [N] (per unit thickness of a
        2D body): what a probe of reaction forces reads after the kick."""
        return self._ftot

    def momentum(self, state: State) -> np.ndarray:
        """Momentum (3,) of the free DOFs at v^{n+1/2} of a kicked state [N s]."""
        return np.array(_momentum(state.v_half, self.model.mass, self.free))

    def impulse(self, state: State) -> np.ndarray:
        """Impulse (3,) of the prescribed DOFs on the free ones up to v^{n+1/2} of a kicked state [N s]."""
        return state.impulse + state.kick_impulse

    def costs(self) -> dict[str, tuple[float, float]]:
        """(bytes, flops) of the integrator's own kernels per step ((n, 3) float arrays are 24 B per point)."""
        n = float(self.model.n)
        # _kick: the nch force channels read, their sum written, v_old, free, v_dir read, v_new written, inv_m read
        return {"_kick": ((24 * self.nch + 128) * n, (3 * (self.nch - 1) + 9) * n), "_reaction": (48 * n, 2 * n),
                "_drift": (72 * n, 6 * n), "_works": ((48 * self.nch + 48) * n, 40 * n)}


# -- the loop ---------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Schedule:
    """When to stop and where to stop exactly: ``end`` and ``outputs`` in s; ``tol`` [s] the time tolerance;
    ``max_steps`` an optional step limit (the benchmark's). ``time_ref`` (value [s], name) only labels times in
    error messages (e.g. (L/c_e, "L/c_e"))."""

    end: float
    outputs: tuple[float, ...] = ()
    tol: float = 0.0
    max_steps: int | None = None
    time_ref: tuple[float, str] = (1.0, "s")

    def label(self, t: float) -> str:
        return f"{t / self.time_ref[0]:.4f} {self.time_ref[1]}"


@dataclass(frozen=True)
class Event:
    """What the loop tells observers about a kicked state: ``output`` (index into ``Schedule.outputs``, or None)
    and ``end`` (the last look of the run)."""

    output: int | None
    end: bool


class Observer(Protocol):
    """Looks at each kicked state; may raise :class:`SimulationError` to stop the run as failed. ``data()``
    returns what it accumulated (picklable) and ``restore(data)`` puts it back, so a saved run can continue.
    An observer may also have ``after_step(integ, state)``, called after each completed step with the state
    between steps (the state a run continues from: where a checkpoint is taken)."""

    name: str

    def observe(self, integ: CentralDifference, state: State, event: Event) -> None: ...

    def data(self) -> Any: ...

    def restore(self, data: Any) -> None: ...


@dataclass
class RunInfo:
    status: str  # complete, interrupted or failed
    error: str | None
    steps: int
    consistent: bool = True  # False only after a second Ctrl-C, which may stop the run inside a step
    signum: int | None = None  # the signal that interrupted the run, or came during its last look (SIGINT, SIGTERM)
    failure: dict | None = None  # a failed run: the energy ledger [mJ] of the state it failed at (not in the history)


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _Interrupts:
    """SIGINT (Ctrl-C) and SIGTERM set a flag that the loop reads between steps, so an interrupted run stops at a
    step boundary with a state it can continue from; a second signal interrupts at once (``hard``). Installed
    only in the main thread (Python delivers signals there) and only for signals that are not ignored (a
    background job keeps ignoring SIGINT), restored afterwards. With ``defer`` a second signal does not
    interrupt either: the block (the final write of a result) runs to its end, and :attr:`signum` says what came.
    """

    def __init__(self, defer: bool = False):
        self.flag = False
        self.hard = False
        self.defer = defer
        self.signum: int | None = None
        self._prev: dict[int, Any] = {}

    def _handler(self, signum, frame):
        if self.flag:
            if self.defer:
                return
            self.hard = True
            raise KeyboardInterrupt
        self.flag = True
        self.signum = signum

    def __enter__(self):
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in STOP_SIGNALS:
            if signal.getsignal(sig) is signal.SIG_IGN:
                continue
            try:
                self._prev[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main interpreter
                pass
        return self

    def __exit__(self, *exc):
        for sig, prev in self._prev.items():
            signal.signal(sig, prev)
        self._prev.clear()
        return False


def deferred_signals() -> _Interrupts:
    """A block that SIGINT and SIGTERM do not interrupt (``with deferred_signals() as d: ...``; afterwards
    ``d.signum`` is the first signal that came, or None): the final write of a result."""
    return _Interrupts(defer=True)


def run(integ: CentralDifference, state: State, schedule: Schedule, observers: list | tuple = ()) -> RunInfo:
    """Integrate ``state`` (in place) to ``schedule.end`` (see the module docstring); observers look at every
    kicked state, once (a state they already looked at, the end of a finished run that is continued, is not shown
    again). Ctrl-C or SIGTERM stops the loop at the next step boundary with status ``interrupted`` (a second
    signal at once, possibly inside a step: ``RunInfo.consistent`` is then False); a :class:`SimulationError`
    raised by the step or an observer ends it with status ``failed``. Otherwise the state is that of the last
    completed step.
    """
    outs = sorted(set(float(o) for o in schedule.outputs))
    next_out = sum(1 for o in outs if o < state.t - schedule.tol)
    status, error = "complete", None
    tick = integ.timer
    after = [ob for ob in observers if hasattr(ob, "after_step")]
    interrupts = _Interrupts()
    try:
        with interrupts:
            _loop(integ, state, schedule, observers, after, outs, next_out, tick, interrupts)
    except KeyboardInterrupt:
        signum = interrupts.signum or signal.SIGINT
        status = "interrupted"
        error = f"interrupted by {signal.Signals(signum).name}" + (
            " (Ctrl-C)" if signum == signal.SIGINT else "")
        return RunInfo(status, error, state.step, not interrupts.hard, signum)
    except SimulationError as e:
        status, error = "failed", str(e)
        try:
            failure = integ.energies(state)  # what the observer that stopped the run judged
        except Exception:  # noqa: BLE001 - a state too broken to book: the history says what it can
            failure = None
        return RunInfo(status, error, state.step, not interrupts.hard, interrupts.signum, failure)
    # a signal that came during the last look (the loop ends without another check) is still reported
    return RunInfo(status, error, state.step, not interrupts.hard, interrupts.signum)


def _loop(integ, state, schedule, observers, after, outs, next_out, tick, interrupts) -> None:
    """The steps of :func:`run` until the end of the schedule (raises KeyboardInterrupt or SimulationError)."""
    t_end, tol = schedule.end, schedule.tol
    while True:
        if interrupts.flag:
            raise KeyboardInterrupt
        at_end = state.t >= t_end - tol or (schedule.max_steps is not None and state.step >= schedule.max_steps)
        dt_crit = integ.stable_step(state)
        if not (dt_crit > 0 and math.isfinite(dt_crit)):
            raise SimulationError(f"non-finite stable time step {dt_crit!r} at t = {schedule.label(state.t)}")
        dt = dt_crit
        t = state.t
        is_out = next_out < len(outs) and abs(t - outs[next_out]) <= tol
        k_next = next_out + 1 if is_out else next_out
        target = min(outs[k_next] if k_next < len(outs) else t_end, t_end)
        remaining = target - t
        if remaining > tol:
            if remaining <= dt:
                dt = remaining
            elif remaining < 2 * dt:
                dt = 0.5 * remaining
        dt_kick = dt if not at_end else (state.dt_prev if state.dt_prev > 0 else dt)
        integ.kick(state, dt_kick)
        if state.observed != state.step:
            ev = Event(next_out if is_out else None, at_end)
            for ob in observers:
                ob.observe(integ, state, ev)
                if tick is not None:
                    tick(ob.name)
            state.observed = state.step
        if is_out:
            next_out += 1
        if at_end:
            break
        integ.advance(state, dt)
        for ob in after:
            ob.after_step(integ, state)
