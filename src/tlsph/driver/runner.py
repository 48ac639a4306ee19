"""Run a config with its solver and write the result folder: the one entry point of the CLI and the Python API.

>>> from tlsph.driver.runner import run
>>> res = run("sph-1d-201", {"material.model": "elastic"}, out="runs/elastic-201")
>>> res.summary["energy_error"]
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import resource
import stat
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numba
import numpy as np
from numba.core import event as numba_event

from tlsph import __version__, _numba, log
from tlsph.config import Config, Derived, derive, load_config
from tlsph.errors import InputError, Interrupted, WriteError
from tlsph.fe.bodies import FEBodyModel
from tlsph.fe.solver import FEModel
from tlsph.inputs import file_kind
from tlsph.io import checkpoint, vtk
from tlsph.io.folder import load_result, read_summary, stored_config, write_result
from tlsph.io.manifest import RESULT_FILES, check_manifest, clear_results, remove_result_file
from tlsph.io.provenance import git_commit, versions
from tlsph.io.result import SCHEMA_VERSION, SUMMARY_KEYS, Profile, Result
from tlsph.physics import regularisation
from tlsph.problem import measures as ms
from tlsph.problem.build import Problem, build
from tlsph.problem.methods import method_of
from tlsph.problem.observers import (History, MeshSnapshots, Probes, Profiles, Progress, Snapshots, SnapshotStream,
                                     history_measures)
from tlsph.sph.bodies import SPHBodyModel
from tlsph.sph.neighbours import estimate_pairs
from tlsph.sph.solver import SPHModel
from tlsph.time import integrate
from tlsph.time.integrate import CentralDifference, State


def _bar_model(p: Problem, cls):
    return cls(p.bar, p.material, p.solver, p.load.velocity)


def _body_model(p: Problem, cls):
    return cls(p.body, p.material, p.solver)


def _bar_counts(cfg: Config, d: Derived) -> Derived:
    return d


def _body_counts(cfg: Config, d: Derived) -> Derived:
    # a body's counts are the mesh's (or its particles'): known once the body is read
    return build(cfg).derived if d.n_particles == 0 else d


@dataclass(frozen=True)
class Kind:
    """One kind of problem (the config's ``body.kind``: ``"bar"``, or any other body, shape or mesh file), as the
    runner builds, runs, sizes and summarises it. The registry's other axis is the method
    (:data:`tlsph.problem.methods.METHODS`): ``models`` holds one model class per method, with its static
    ``work_estimate``, ``memory_parts`` and ``memory_estimate`` and the sizes :func:`memory_needs` reads
    (``state_bytes``, ``AXIS_FIELDS``, ``SNAPSHOT_BYTES``). A new kind of problem adds an entry here (and its
    parameters in :mod:`tlsph.problem.build`); nothing else in the runner tests which kind it holds."""

    name: str  # Problem.kind, Config.problem_kind
    models: dict[str, type]  # method: model class
    make: Callable[[Problem, type], Any]  # (problem, model class): the model, from the problem's plain parameters
    counts: Callable[[Config, Derived], Derived]  # the derived numbers with the problem's point counts
    observers: Callable[[Problem, Any, Callable | None], list]  # (problem, model, progress): the run's observers
    memory: Callable[[Config, Derived, dict], dict]  # the kind's own parts of :func:`memory_needs`
    summary_keys: Callable[[Config], tuple[str, ...]]  # the summary keys of a complete run beyond SUMMARY_KEYS
    summary_extras: Callable[[Problem, Any, dict, dict], dict]  # (problem, model, history, probes): those keys
    model_first: bool  # the model is built before the run folder is touched (:func:`body_model`)


def kind_of(cfg: Config | Problem) -> Kind:
    """The registry entry of a config's or a problem's kind."""
    return KINDS[cfg.problem_kind if isinstance(cfg, Config) else cfg.kind]


def make_model(p: Problem):
    """The solver model of a problem, built from its plain parameters."""
    k = kind_of(p)
    return k.make(p, k.models[p.method])


def model_for(cfg: Config):
    """The solver model of a config (tests, examples, diagnostics)."""
    return make_model(build(cfg))


@dataclass
class Simulation:
    """A run in memory: the problem, the model, the integrator, the state and the observers; ``info`` once run,
    ``wall_before`` the wall time of earlier sessions of a resumed run [s]."""

    problem: Problem
    model: Any
    integ: CentralDifference
    state: State
    observers: list
    info: integrate.RunInfo | None = None
    wall_before: float = 0.0
    late_signum: int | None = None  # a signal that came after the loop, while its result was made
    particles: Path | None = None  # the particle file the run streamed (output.snapshot_stride), once renamed


def start(cfg: Config, progress: Callable[[float, int], None] | None = None,
          resume_from: checkpoint.Checkpoint | None = None, problem: Problem | None = None,
          model=None) -> Simulation:
    """Build the model, the integrator, the initial state (or the state of ``resume_from``, with the observers'
    data it holds) and the bar's observers of a config; ``problem``: the config's Problem when the caller built
    it already (:func:`build` runs once per run); ``model``: its model, when built already (a body's, built
    before its run folder is touched, so that a condition it refuses leaves nothing written)."""
    p = problem if problem is not None else build(cfg)
    model = model if model is not None else make_model(p)
    integ = CentralDifference(model, model.boundary(p.load.ramp_time), p.solver.cfl)
    obs = observers_for(p, model, progress)
    if resume_from is None:
        return Simulation(p, model, integ, integ.init(), obs)
    if np.shape(resume_from.state.u) != (model.n, 3):  # (the kernels index the state unchecked)
        raise InputError("--resume", f"{model.n} points", f"the checkpoint holds a state of "
                         f"{np.shape(resume_from.state.u)[0]} points, not this model's {model.n}: it is of another "
                         "body (a mesh file changed since?); run without --resume")
    checkpoint.restore(resume_from, obs)
    return Simulation(p, model, integ, resume_from.state, obs, wall_before=float(resume_from.meta.get("wall_s", 0)))


def observers_for(p: Problem, model, progress: Callable[[float, int], None] | None = None) -> list:
    """History (first: it stops a run that blows up), profiles, snapshots (2D/3D with VTK on), progress (last).

    The history's energy floor is the kinetic energy of the whole bar at the end speed, 1/2 M v^2 [mJ]: the
    scale below which a balance error is not judged against the external work (the first steps)."""
    return kind_of(p).observers(p, model, progress)


def _bar_observers(p: Problem, model, progress) -> list:
    """The bar's observers; the history's energy floor is the kinetic energy of the whole bar at the end speed."""
    d = p.derived
    floor = 0.5 * float(np.sum(model.mass)) * p.load.velocity ** 2
    obs: list = [History(model, p.bar.section, d.t_c, p.output.history_stride, history_measures(d.M, d.dp),
                         p.output.energy_tolerance, floor),
                 Profiles(model)]
    if p.output.vtk and method_of(p.method).particle_snapshots:
        obs.append(Snapshots(model))
    if progress is not None:
        obs.append(Progress(progress, d.t_c))
    return obs


def _body_observers(p: Problem, model, progress) -> list:
    """A body's observers: the history (energies are totals: times the thickness), the probes, the particle
    snapshots (with output.vtk), progress. The energy floor of the guard is the kinetic energy of the body moving
    at the fastest prescribed speed (:meth:`tlsph.problem.bodies.Condition.speed`), 1/2 m v^2, in the model's
    energies (per unit thickness of a 2D body) as the guard compares them [mJ]."""
    b = p.body
    v = max((c.speed() for c in b.conditions), default=0.0)
    floor = 0.5 * float(np.sum(model.mass)) * v ** 2  # in the model's energies: per unit thickness of a 2D body
    obs: list = [History(model, model.section, p.derived.t_c, p.output.history_stride, None,
                         p.output.energy_tolerance, floor, p.scales.time_c_unit, b.scale),
                 Probes(model, b.probes, p.output.history_stride, b.scale)]
    if p.output.vtk and method_of(p.method).particle_snapshots:
        obs.append(Snapshots(model))
    elif p.output.vtk and method_of(p.method).meshed:  # FE: the mesh's fields, for mesh.vtkhdf
        obs.append(MeshSnapshots(model))
    if progress is not None:
        obs.append(Progress(progress, p.derived.t_c))
    return obs


HISTORY_VALUES = 20
"""Values in one history row, at most: time, time_c, seven energies, momentum, impulse, seven measures of the axis
profile and FE's Y d(omega) check."""
HISTORY_BYTES_PER_VALUE = 64
"""Bytes per history value at the peak of a run: 36 in the History's lists (an 8 B pointer and a 24 B float object,
and the lists' slack), 24 in the copies made while a checkpoint or the result is written (a list, its array, the
file built in memory)."""
STEP_FACTOR = 1.3
"""Steps of a run per output.end_time t_c / dt_max (dt_max the step before stabilisation and bulk viscosity shorten
it, and output times cut one short): 1.03 to 1.28 measured over the shipped FE and SPH cases."""
DATA_COPIES = 4
"""Profiles and particle snapshots are held once and copied about three times while a checkpoint (the copy of the
observers' data, its arrays, the file built in memory) or the result (result.h5, particles.vtkhdf) is written."""
MEMORY_MARGIN = 0.8
"""A run is refused when its estimate exceeds this fraction of the memory available (the allocator's slack, the
estimate's error)."""


def memory_needs(cfg: Config, d: Derived | None = None) -> dict[str, tuple[int, str]]:
    """The bytes a run of ``cfg`` needs, by part, each with what sets it (the config keys that shrink it),
    estimated from the config alone (nothing is built): the model's arrays (``memory_parts`` of its class in
    :data:`KINDS`: SPH's neighbour list and table, FE's nonlocal weights), the history (a row every
    output.history_stride steps), the axis profiles and particle snapshots at the output times, and the copy of
    the state a checkpoint makes (:mod:`tlsph.io.checkpoint`; every run may write one, on Ctrl-C at least)."""
    kind = kind_of(cfg)
    d = kind.counts(cfg, d or derive(cfg))
    g, o, m = cfg.geometry, cfg.output, cfg.material
    model = kind.models[cfg.solver.method]
    reach = None
    if d.nonlocal_length is not None:
        radius = regularisation.NonlocalParams(d.nonlocal_length, m.nonlocal_weight, m.nonlocal_truncation).radius
        reach = radius / d.dp
    parts = dict(model.memory_parts(g.n_x, d.dimension or g.dimension, d.n_particles, d.lam, reach))
    size = "geometry.n_x, geometry.n_t" if g.dimension > 1 else "geometry.n_x"
    steps = STEP_FACTOR * o.end_time * d.t_c / d.dt_max
    frames = len(o.times)
    rows = math.ceil(steps / o.history_stride) + frames + 1
    parts["history"] = (rows * HISTORY_VALUES * HISTORY_BYTES_PER_VALUE,
                        f"about {rows} rows: output.history_stride, output.end_time")
    parts["profiles"] = (frames * g.n_x * model.AXIS_FIELDS * 8 * DATA_COPIES,
                         f"{frames} output times of {g.n_x} points: output.times, geometry.n_x")
    if o.vtk and method_of(cfg.solver.method).particle_snapshots:
        held = frames + (2 if o.snapshot_stride > 0 else 0)  # a streamed frame and its buffer besides
        parts["particle snapshots"] = (held * d.n_particles * model.SNAPSHOT_BYTES * DATA_COPIES,
                                       f"{frames} output times of {d.n_particles} particles: output.times, "
                                       f"output.vtk (false writes none), {size}")
    parts["checkpoint"] = (2 * model.state_bytes(d.dimension or g.dimension) * d.n_particles,
                           f"the state, copied while it is written: {size}")
    return kind.memory(cfg, d, parts)


MESH_FRAME_BYTES_PER_CELL = 250
"""Bytes per cell of one frame of mesh.vtkhdf held in memory (stress, strain and six scalars per cell, the nodes'
displacement shared about two cells per node)."""
BODY_TABLE_BYTES_PER_PAIR = 144
"""A body of cell particles (unequal volumes) has a geometry row per neighbour entry, not per lattice offset
(:func:`tlsph.sph.neighbours.build`): 18 floats per entry as the lattice's per offset (the table and its tiled
gradients). Measured with tracemalloc on the L panel's 17462 cell particles (1.04e6 pairs): 160 B per pair kept,
180 B at the peak of the build, all of the model included; the estimate, 226 MB, covers the 186 MB peak."""


def _body_memory(cfg: Config, d: Derived, parts: dict[str, tuple[int, str]]) -> dict[str, tuple[int, str]]:
    """A body's :func:`memory_needs`: its keys (body.dp, the mesh, solver.lambda or solver.h), no axis profile,
    and with cell particles the per-entry geometry table."""
    cells = cfg.body.particles == "cells"
    size = "the mesh's cells (body.file or body.parameters)" if cells else "body.dp"
    out = {k: (b, why.replace("geometry.n_x, geometry.n_t", size).replace("geometry.n_x", size))
           for k, (b, why) in parts.items() if k != "profiles"}
    if method_of(cfg.solver.method).meshed and cfg.output.vtk:  # mesh.vtkhdf's frames, held until the end
        frames = len(cfg.output.times) + 2  # the output times, the report time, the end
        cells_est = KINDS["body"].models[cfg.solver.method].work_estimate(0, d.dimension, d.n_particles, None)
        out["mesh frames"] = (frames * cells_est * MESH_FRAME_BYTES_PER_CELL * DATA_COPIES,
                              f"{frames} frames of about {cells_est} cells: output.times, output.vtk (false writes "
                              "none), the mesh")
    if cells:
        pairs = estimate_pairs(d.n_particles, d.dimension, d.lam)
        out["neighbour table"] = (pairs * BODY_TABLE_BYTES_PER_PAIR, f"one row per neighbour entry (cell particles, "
                                  f"unequal volumes), about {pairs} pairs: {size}, solver.h")
    return out


def size_key(cfg: Config) -> tuple[str, Any]:
    """The key (and its value) that sets the size of every part of a run (the key of a memory refusal): the bar's
    geometry.n_x; a body's body.dp, or its mesh (body.file, body.parameters) when its particles are the mesh's
    cells or it is meshed (FE)."""
    b = getattr(cfg, "body", None)
    if b is None or b.kind == "bar":
        return "geometry.n_x", cfg.geometry.n_x
    if b.dp is not None and b.particles != "cells" and not method_of(cfg.solver.method).meshed:
        return "body.dp", b.dp
    return ("body.file", b.file) if b.kind == "mesh" else ("body.parameters", b.parameters)


def _size(b: float) -> str:
    return f"{b / 2**30:.1f} GiB" if b >= 0.1 * 2**30 else f"{b / 2**20:.1f} MiB"


def check_memory(cfg: Config, d: Derived | None = None) -> None:
    """Refuse, with a clear message, a problem that would not fit in the available memory: the free memory
    (``MemAvailable``) or, when the process has one (``ulimit -v``), what is left below its address-space limit.
    The need is :func:`memory_needs` (every large array of the run); the message names the (at most three) parts
    that need the most and the keys that shrink them; the key of the error is the one that sizes every part
    (:func:`size_key`: geometry.n_x for the bar, body.dp or the mesh for a body)."""
    d = d or derive(cfg)
    parts = memory_needs(cfg, d)
    need = sum(b for b, _ in parts.values())
    avail = _available_memory()
    if avail is not None and need > MEMORY_MARGIN * avail:
        big = sorted(parts.items(), key=lambda kv: -kv[1][0])
        shown = [f"{name} {_size(b)} ({what})" for name, (b, what) in big[:3] if b >= 0.05 * need]
        raise InputError(
            *size_key(cfg),
            f"the problem needs about {need / 2**30:.1f} GiB but {avail / 2**30:.1f} GiB are available (the free "
            "memory, or what the address-space limit `ulimit -v` leaves when that is less; a run may use "
            f"{MEMORY_MARGIN:.0%} of it): {'; '.join(shown)}; make the largest part smaller with the keys named: "
            "use fewer particles or elements, a smaller solver.lambda / solver.h, a shorter nonlocal reach, fewer "
            "history rows or output times",
        )


@contextlib.contextmanager
def out_of_memory(cfg: Config, d: Derived, what: str):
    """Turn a MemoryError of the block (an allocation the estimate of :func:`check_memory` did not foresee, or
    memory that other processes took meanwhile) into an :class:`InputError` on :func:`size_key` (exit 2, as the
    check's refusal): one line naming the allocation that failed, the estimate and the keys that shrink a run.
    The folder lock is released as the error leaves :func:`folder_lock`; no summary.json is written."""
    try:
        yield
    except MemoryError as e:
        need = sum(b for b, _ in memory_needs(cfg, d).values())
        said = " ".join(str(e).split()) or "no message"
        raise InputError(
            *size_key(cfg),
            f"ran out of memory while {what} ({type(e).__name__}: {said}); the estimate was about "
            f"{need / 2**30:.1f} GiB; no summary.json was written: use fewer particles or elements (geometry.n_x, "
            "geometry.n_t), a smaller solver.lambda / solver.h or a shorter nonlocal reach "
            "(material.nonlocal_length, material.nonlocal_truncation), or free memory",
        ) from None


def _proc_bytes(path: str, field: str) -> int | None:
    """A ``Field:  N kB`` line of a /proc file, in bytes (None when it cannot be read)."""
    try:
        with open(path) as f:
            for line in f:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _available_memory() -> int | None:
    """Bytes a run may still allocate: MemAvailable or, when the process has an address-space limit (``ulimit
    -v``, the soft RLIMIT_AS) and that leaves less, the limit minus the address space in use (``VmSize``).
    None when neither is known."""
    free = _proc_bytes("/proc/meminfo", "MemAvailable")
    try:
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    except (OSError, ValueError):
        return free
    if soft == resource.RLIM_INFINITY or soft < 0:
        return free
    left = max(0, soft - (_proc_bytes("/proc/self/status", "VmSize") or 0))
    return left if free is None else min(free, left)


def prepare_out(out: str | Path) -> Path:
    """Create the output folder and check that it is writable; refuse an empty path (it would be the current
    folder)."""
    if out is None or not str(out).strip():
        raise InputError("--out", "" if out is None else str(out),
                         "must name a folder (an empty path would write into the current folder)")
    p = Path(out)
    if p.exists() and not p.is_dir():  # (was "not writable (File exists)")
        raise InputError("--out", str(p), f"output folder is not writable: it is {file_kind(p.stat().st_mode)}, "
                         "not a folder (name a folder; it is made when missing)")
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise InputError("--out", str(p), f"output folder is not writable ({e.strerror or e})") from None
    return p


COMPILING = "compiling kernels, once, about 15 s"


class _Announce(numba_event.Listener):
    """Says :data:`COMPILING` (stderr) when numba starts its first real compilation in this process. numba sends
    ``numba:compile`` only after its cache missed, so a run whose kernels are all cached says nothing."""

    said = False

    def on_start(self, event) -> None:
        if not _Announce.said:
            _Announce.said = True
            log.notice(COMPILING)

    def on_end(self, event) -> None:
        pass


class _JitTimer(numba_event.Listener):
    """The seconds spent inside numba's compiler lock (``numba:compiler_lock``), where it compiles a kernel and
    where it loads one from its cache: what a first call costs beyond the computation. Nested acquisitions (a
    kernel compiles the functions it calls) are timed once, as the outermost. The lock is not taken when a
    compiled kernel is called, so the listener is not on any step's path. With numba threads in other Python
    threads (not tlsph's case: a run compiles in its own thread), the wait for the lock would be counted too."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._depth = 0
        self._t0 = 0.0

    def on_start(self, event) -> None:
        if self._depth == 0:
            self._t0 = time.perf_counter()
        self._depth += 1

    def on_end(self, event) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._t0


@contextlib.contextmanager
def compiling():
    """A block whose numba compilations and cache loads are timed (the timer's ``seconds``, [s]), the first real
    compilation of the process announced once (:class:`_Announce`)."""
    timer = _JitTimer()
    with contextlib.ExitStack() as stack:
        if not _Announce.said:
            stack.enter_context(numba_event.install_listener("numba:compile", _Announce()))
        stack.enter_context(numba_event.install_listener("numba:compiler_lock", timer))
        yield timer


def simulate(cfg: Config, progress: Callable[[float, int], None] | None = None,
             checkpoint_path: str | Path | None = None,
             resume_from: checkpoint.Checkpoint | None = None,
             particles: str | Path | None = None, problem: Problem | None = None,
             model=None, built: tuple[float, float] = (0.0, 0.0)) -> tuple[Result, Simulation]:
    """Run a config in memory; returns the :class:`Result` (not written) and the :class:`Simulation`.

    With ``checkpoint_path``, checkpoints are written there (:mod:`tlsph.io.checkpoint`): as ``output.checkpoint_*``
    ask, when the run is interrupted, and at the end of a run that wrote one (or was resumed). ``resume_from``
    continues a checkpoint. With ``particles`` and ``output.snapshot_stride`` > 0 (a run with particle
    snapshots), the particles are streamed into that file as the run goes (:class:`tlsph.io.vtk.ParticleStream`,
    renamed when the run ends, however it ends but by an exception; ``Simulation.particles`` says it was);
    ``Result.snapshots`` holds the output times only. ``problem``, ``model``: as for :func:`start`; ``built``: the
    (set-up, compile) seconds [s] of a ``model`` built before (:func:`run` builds a body's before its folder), which
    the summary's ``setup_s`` and ``jit_s`` include."""
    t0 = time.perf_counter()
    with compiling() as jit_setup:
        sim = start(cfg, progress, resume_from, problem, model)
    setup_s = time.perf_counter() - t0 - jit_setup.seconds + built[0]
    observers = sim.observers
    ck = None
    if checkpoint_path is not None:
        o = sim.problem.output
        ck = checkpoint.Checkpointer(checkpoint_path, cfg, sim.observers, o.checkpoint_steps, o.checkpoint_seconds,
                                     sim.wall_before)
        observers = sim.observers + [ck]
    stride = cfg.output.snapshot_stride
    streams = particles is not None and stride > 0 and any(isinstance(o, Snapshots) for o in sim.observers)
    with (vtk.ParticleStream(Path(particles), sim.problem) if streams else contextlib.nullcontext()) as stream:
        if stream is not None:
            observers = observers + [SnapshotStream(sim.model, stride, stream.append)]
        t1 = time.perf_counter()
        with compiling() as jit_run:
            info = sim.info = integrate.run(sim.integ, sim.state, sim.problem.schedule, observers)
        with integrate.deferred_signals() as late:  # a second Ctrl-C must not lose the checkpoint or the result
            if ck is not None:
                if info.status == "interrupted" and info.consistent:
                    ck.save(sim.state)  # between two steps: the run continues from here
                elif info.status == "complete" and (ck.written or resume_from is not None):
                    ck.save(sim.state, final=True)  # the end state: a finished run can be extended (--resume)
            if stream is not None and info.consistent:  # (a second Ctrl-C may have cut a frame short: dropped)
                sim.particles = stream.finish()  # what was streamed, as a result of any status is written
            wall_s = time.perf_counter() - t1 - jit_run.seconds
            res = result_of(cfg, sim, info, setup_s, wall_s + sim.wall_before,
                            jit_setup.seconds + jit_run.seconds + built[1])
    sim.late_signum = late.signum
    return res, sim


def result_of(cfg: Config, sim: Simulation, info: integrate.RunInfo, setup_s: float, wall_s: float,
              jit_s: float = 0.0) -> Result:
    """The :class:`Result` of a simulation from its observers' data; the times [s] as :func:`make_summary` takes
    them. ``cfg``: the config the Result keeps (result.h5 stores it as /config); the summary is the Problem's."""
    t_c = sim.problem.t_c
    hist = next(o for o in sim.observers if isinstance(o, History))
    prof = next((o for o in sim.observers if isinstance(o, Profiles)), None)
    probes = next((o.series() for o in sim.observers if isinstance(o, Probes)), {})
    snaps = next((o.items for o in sim.observers if isinstance(o, Snapshots)), [])
    profiles = [Profile(t, t / t_c, ax) for t, ax in prof.items] if prof is not None else []
    history = hist.history()
    summary = make_summary(sim.problem, sim.model, info, history, profiles, setup_s, wall_s, jit_s)
    summary.update(kind_of(sim.problem).summary_extras(sim.problem, sim.model, history, probes))
    return Result(cfg, summary, history, profiles, snapshots=list(snaps), probes=probes,
                  problem_scales=sim.problem.scales)


def body_summary(p: Problem, model, h: dict[str, np.ndarray], probes: dict[str, dict]) -> dict[str, Any]:
    """A body's summary keys (docs/bodies.md): its kind and particle counts, plane and thickness, the energy
    ledger at the end [mJ, totals], and each probe's last value (a load curve's last force and displacement)."""
    b = p.body
    meshed = method_of(p.method).meshed  # FE computes on the mesh: its nodes and cells, no particles
    s: dict[str, Any] = {"body_dimension": b.body.dim, "particles": None if meshed else b.particles,
                         "plane": b.plane, "thickness": b.thickness, "n_particles": int(model.n)}
    if meshed:
        s["elements"] = int(model.ne)
        s["element"] = model.element.name
    for k in ("external_work", "kinetic", "elastic", "dissipated_damage", "dissipated_viscosity",
              "stabilisation_work"):
        s[k] = float(h[k][-1]) if k in h and len(h[k]) else None
    for name, pr in probes.items():
        if pr["kind"] == "load_curve":
            s[f"probe_{name}"] = ([float(pr["displacement"][-1]), float(pr["force"][-1])]
                                  if len(pr["force"]) else None)
        elif pr["kind"] == "line":  # a profile: in result.h5, not in the summary
            continue
        elif pr["kind"] == "band_width":  # the last output time's normal width_half [mm]
            w = pr["columns"]["width_half"][0]
            s[f"probe_{name}"] = float(w[-1]) if len(w) else None
        else:
            s[f"probe_{name}"] = [float(x) for x in pr["value"][-1]] if len(pr["value"]) else None
    s["units"] = p.scales.units_line
    return s


def make_summary(problem: Problem, model, info: integrate.RunInfo, h: dict[str, np.ndarray],
                 profiles: list[Profile], setup_s: float, wall_s: float, jit_s: float = 0.0) -> dict[str, Any]:
    """The run's summary.json (docs/results.md), of ``problem`` (its hash, case, method, report time, derived
    numbers and scales). Times [s]: ``setup_s`` the set-up, ``wall_s`` the set-up and the time loop, each without
    the time in numba's compiler (compiling kernels or loading them from its cache), which is ``jit_s`` (0 once
    the process has its kernels): catalogues compare runs, not compile times."""
    d, report_time = problem.derived, problem.output.report_time_c
    s: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "status": info.status}
    s.update(versions())
    s["commit"] = git_commit()
    s["config_hash"] = problem.config_hash
    s["method"] = problem.method
    s["case"] = problem.case
    s.update(model.counts)
    s.update({"dp": d.dp, **method_of(problem.method).summary_extras(d), "c_e": d.c_e, "v": d.v,
              "report_time": report_time, "nonlocal_length": d.nonlocal_length})
    rep = next((p for p in profiles if abs(p.time_c - report_time) < 1e-9), None)
    keys = ("peak_damage", "width_1pct", "width_half", "width_full", "crack_opening", "centre_strain",
            "centre_stress", "dissipated_damage", "dissipated_numerical")
    for k in keys:
        s[k] = None
    if rep is not None:
        w = ms.widths(rep["x"], rep["omega"])
        s.update({k: w[k] for k in ("peak_damage", "width_1pct", "width_half", "width_full")})
        s["crack_opening"] = ms.crack_opening(rep["eps"], rep["sigma"], d.M, d.dp)
        s["centre_strain"] = ms.centre_value(rep["x"], rep["eps"])
        s["centre_stress"] = ms.centre_value(rep["x"], rep["sigma"])
        k = int(np.argmin(np.abs(h["time_c"] - report_time)))
        s["dissipated_damage"] = float(h["dissipated_damage"][k])
        s["dissipated_numerical"] = float(h["dissipated_viscosity"][k] + h["stabilisation_work"][k])
        s["external_work"] = float(h["external_work"][k])
        s["dissipated_viscosity"] = float(h["dissipated_viscosity"][k])
        s["stabilisation_work"] = float(h["stabilisation_work"][k])
        if "dissipated_damage_Y" in h:
            s["dissipated_damage_Y"] = float(h["dissipated_damage_Y"][k])
        s.update({c: w[c] for c in ("count_1pct", "count_half", "count_full")})
    work, error = list(h.get("external_work", [])), list(h.get("balance_error", []))
    fail = info.failure or {}
    if all(math.isfinite(fail.get(k, math.nan)) for k in ("external_work", "balance_error")):
        # the step a failed run stopped at is not in its history: judged all the same (its error message's step)
        section = getattr(model, "section", d.section)  # the History's divisor (a body's: 1 / thickness)
        work.append(fail["external_work"] / section)
        error.append(fail["balance_error"] / section)
    if work:
        wmax = float(np.max(np.abs(work)))
        s["energy_error"] = float(np.max(np.abs(error)) / wmax) if wmax > 0 else 0.0
    else:
        s["energy_error"] = None
    s["steps"] = info.steps
    s["wall_s"] = round(wall_s + setup_s, 4)
    s["setup_s"] = round(setup_s, 4)
    s["jit_s"] = round(jit_s, 4)
    s["error"] = info.error
    s["units"] = problem.scales.units_line
    return s


SERIAL_BELOW_PAIRS = 100_000  # per-step pair (or element) count below which one numba thread is faster


def work_size(cfg: Config, d: Derived | None = None) -> int:
    """Pair interactions (SPH) or elements (FE) per step, estimated from the config (the model's
    ``work_estimate``)."""
    d = d or derive(cfg)
    g = cfg.geometry
    return kind_of(cfg).models[cfg.solver.method].work_estimate(g.n_x, d.dimension or g.dimension, d.n_particles, d.lam)


@contextlib.contextmanager
def threads(n: int | None, cfg: Config | None = None, d: Derived | None = None):
    """Run with ``n`` numba threads, restored afterwards; ``n = None`` keeps an explicit request, else picks one
    thread for small problems.

    An explicit count wins: ``--threads`` (:func:`tlsph._numba.request_threads`) or an enclosing ``threads(n)``
    (it is the request while it lasts), so an inner ``threads(None)`` keeps it. Only when nobody asked does a
    small run get one thread: it does ~10 microseconds of work per compiled kernel call; a parallel launch costs
    more than that and, on a loaded machine, can stall for ~0.5 ms (an 800-element FE run: 2-6 s on two threads,
    0.25 s on one).
    """
    old = numba.get_num_threads()
    asked = _numba.requested_threads()
    if n is not None:
        _numba.request_threads(n)  # the request while this context lasts (applies it)
    elif asked is not None:
        numba.set_num_threads(asked)
    elif cfg is not None and work_size(cfg, d) < SERIAL_BELOW_PAIRS:
        numba.set_num_threads(1)
    try:
        yield
    finally:
        if n is not None:
            _numba.request_threads(asked)
        numba.set_num_threads(old)


BODY_SUMMARY_KEYS = ("body_dimension", "particles", "plane", "thickness", "n_particles")
"""The summary keys of a body's run besides :data:`SUMMARY_KEYS` (and a ``probe_<name>`` per probe)."""


def problem_summary_keys(cfg: Config) -> tuple[str, ...]:
    """The summary keys a complete run of ``cfg`` has beyond the generic ones: a body's own and one per probe;
    none for the bar (its measures are among the generic keys)."""
    return kind_of(cfg).summary_keys(cfg)


def _body_summary_keys(cfg: Config) -> tuple[str, ...]:
    return BODY_SUMMARY_KEYS + tuple(f"probe_{p.name}" for p in cfg.probe if p.kind != "line")


KINDS: dict[str, Kind] = {
    "bar": Kind("bar", {"sph": SPHModel, "fe": FEModel}, _bar_model, _bar_counts, _bar_observers,
                lambda cfg, d, parts: parts, lambda cfg: (), lambda p, model, h, probes: {}, False),
    "body": Kind("body", {"sph": SPHBodyModel, "fe": FEBodyModel}, _body_model, _body_counts, _body_observers,
                 _body_memory, _body_summary_keys, body_summary, True),
}
"""The kinds of problem (see :class:`Kind`): the bar of ``[geometry]`` and ``[load]``, whose models take
``Model(bar, material, solver, velocity)``, and a body (``[body]`` of kind shape or mesh), whose models take
``Model(body_params, material, solver)``."""


def reuse_problem(out: str | Path, cfg: Config) -> str | None:
    """None when ``out`` holds a complete result of ``cfg`` that can be reused, else what is wrong, in a few words.

    Checked, cheapest first: summary.json says ``complete`` and has every key of :data:`SUMMARY_KEYS` (and a body's
    own, :func:`problem_summary_keys`); this tlsph
    version; the same config hash (the physics); manifest.json lists result.h5 and every result file there, with
    its size and SHA-256, and the summary's (:func:`tlsph.io.manifest.check_manifest`; a folder without one, from an
    older tlsph, is not reused); the same output settings (the hash leaves them out, but they decide what the
    folder holds)."""
    out = Path(out)
    s = read_summary(out)
    if s is None:
        return "summary.json is unreadable" if (out / "summary.json").exists() else "no summary.json"
    if s.get("status") != "complete":
        return f"summary.json says status {s.get('status')!r}, not 'complete'"
    missing = [k for k in SUMMARY_KEYS + problem_summary_keys(cfg) if k not in s]
    if missing:
        return f"summary.json lacks {', '.join(missing)}"
    if s.get("tlsph_version") != __version__:
        return f"written by tlsph {s.get('tlsph_version')}, not {__version__}"
    if s.get("config_hash") != cfg.hash:
        return f"holds config {s.get('config_hash')}, not {cfg.hash}"
    err, tol = s.get("energy_error"), cfg.solver.energy_tolerance  # the tolerance is not hashed: judge it here
    if isinstance(err, (int, float)) and err > tol:
        return f"its energy error {err:.3g} exceeds solver.energy_tolerance = {tol:g}"
    problem = check_manifest(out)
    if problem is not None:
        return problem
    stored = stored_config(out)
    if _recorded(None if stored is None else stored.get("output")) != _recorded(cfg.as_dict()["output"]):
        return "its [output] settings differ from the config's"
    return None


def _recorded(output: dict | None) -> dict | None:
    """The ``[output]`` keys that decide what a folder holds (the checkpoint intervals do not)."""
    return None if output is None else {k: v for k, v in output.items() if not k.startswith("checkpoint_")}


def is_complete(out: str | Path, cfg: Config) -> bool:
    """True when ``out`` holds a complete, intact result of ``cfg`` from this tlsph version
    (:func:`reuse_problem` finds nothing wrong)."""
    return reuse_problem(out, cfg) is None


def run_cached(spec, overrides=None, out: str | Path | None = None, progress=None,
               problem: Problem | None = None) -> Result:
    """Like :func:`run`, but read the folder back instead when it already holds this run (:func:`reuse_problem`);
    the Result says which (``reused``).

    This is what makes an interrupted ``tlsph reproduce`` resume: a folder that holds result files but cannot be
    reused is run again, with one line on stderr naming the folder and what did not match, continuing its
    checkpoint when it has one of the same physics and code (``resume="auto"``). The check covers the
    config, the tlsph version and the files' checksums, not uncommitted code changes: delete the folder after
    changing a solver. ``problem``: the config's Problem when the caller built it already.
    """
    cfg = load_config(spec, overrides)
    out = Path(out or default_out(cfg))
    why = reuse_problem(out, cfg)
    if why is None:
        try:
            res = load_result(out)
            res.reused = True
            return res
        except (OSError, KeyError, ValueError) as e:
            why = f"result.h5 cannot be read ({' '.join(str(e).split())})"
    if any((out / name).exists() for name in RESULT_FILES):
        log.notice(f"{out}: {why}; running again")
    # a study owns its folders: one that holds other physics (a changed plan) is run again
    return run(cfg, out=out, progress=progress, resume="auto", problem=problem, force=True)


STUDY_FILES = ("study-manifest.json", "sweep.json")
"""The records of a study folder (a sweep's, `tlsph reproduce`'s): a run folder holds none."""


def check_not_study(out: Path, what: str = "run folder", hint: str = " (--out DIR), or pass --force to write "
                    "the run there") -> None:
    """Refuse (InputError on ``what``, exit 2) a folder that holds a study: a sweep (sweep.json) or a study of
    ``tlsph reproduce`` (study-manifest.json), whose records a run or another kind of study would mix with its
    own or write over."""
    held = [n for n in STUDY_FILES if os.path.lexists(Path(out) / n)]
    if held:
        kind = "a sweep" if "sweep.json" in held else "a study of `tlsph reproduce`"
        raise InputError(what, str(out), f"holds {kind} ({', '.join(held)}); choose another folder{hint}")


def check_replace(out: Path, cfg: Config) -> None:
    """Refuse (InputError on the run folder, exit 2) to replace a complete run of other physics: a folder whose
    summary.json says ``complete`` with a config hash other than ``cfg``'s. A run of the same physics (other output
    settings, a rerun) and an unreadable folder are replaced; an interrupted or failed run of other physics too,
    with a line on stderr; ``--force`` replaces any."""
    s = read_summary(out)
    if not s or s.get("config_hash") in (None, cfg.hash):
        return
    if s.get("status") != "complete":
        log.notice(f"{out}: replacing a{'n' if s.get('status') == 'interrupted' else ''} {s.get('status')} run of "
                   f"other physics (case {s.get('case')}, config hash {s.get('config_hash')})")
        return
    raise InputError("run folder", str(out), f"holds a complete run of other physics (case {s.get('case')}, config "
                     f"hash {s.get('config_hash')}); this run is case {cfg.case}, config hash {cfg.hash}: give it "
                     "another folder (--out DIR, or --set case=NAME), or pass --force to replace that run")


def default_out(cfg: Config) -> Path:
    return Path("runs") / (cfg.case or f"run-{cfg.hash}")


@contextlib.contextmanager
def folder_lock(out: Path):
    """Hold the advisory lock of a run folder (``.lock``, flock) while a run writes it; a second run into the
    same folder is refused with the pid of the one that holds it. The kernel drops the lock when the process
    ends, however it ends."""
    path = Path(out) / ".lock"
    try:  # never through a symlink: the pid written into the lock would overwrite the file it points to
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK, 0o644)
    except OSError as e:
        if e.errno == errno.ELOOP and path.is_symlink():
            raise InputError("--out", str(out), f"its lock file {path.name} is a symlink (to {os.readlink(path)}); "
                             "remove it: a run writes its pid into a regular .lock of its own") from None
        raise InputError("--out", str(out), f"cannot create its lock file ({e.strerror or e})") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise InputError("--out", str(out), f"its lock file {path.name} is {file_kind(mode)}; remove it: a run "
                         "writes its pid into a regular .lock of its own")
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise InputError("--out", str(out), f"is in use by another tlsph run (pid {holder}); wait for it to "
                             "finish or choose another folder") from None
        except OSError as e:  # a file system without flock (some NFS, CIFS or Lustre mounts)
            raise InputError("--out", str(out), f"cannot be locked ({e.strerror or e}): a file system without "
                             "flock; choose a folder on a local disk") from None
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError as e:
            raise WriteError(f"cannot write {path}: {e.strerror or e}") from None
        yield
    finally:
        os.close(fd)  # releases the lock


def _to_continue(out: Path, cfg: Config, problem: Problem, resume: bool | str) -> checkpoint.Checkpoint | None:
    """The checkpoint of ``out`` that a run of ``cfg`` (its ``problem``) continues, or None to start at t = 0.

    ``resume=True`` (``tlsph run --resume``) refuses, naming why, a folder without a usable checkpoint;
    ``"auto"`` (reuse in studies) continues a usable one and otherwise starts from t = 0, saying why."""
    if not resume:
        return None
    path = Path(out) / checkpoint.NAME
    strict = resume is True
    if path.exists() and not path.is_file():  # a folder, a FIFO, a device (or a link to one) in its place
        why = f"{path} is {file_kind(path.stat().st_mode)}, not a checkpoint"
        if strict:
            raise InputError("--resume", str(out), f"{why}; remove it and run without --resume to start at t = 0")
        log.notice(f"{out}: {why}; running from t = 0")
        return None
    if not path.is_file():
        if strict:
            raise InputError("--resume", str(out), f"holds no {checkpoint.NAME} to continue (one is written when a "
                             "run is interrupted, every output.checkpoint_seconds or output.checkpoint_steps, and "
                             "at the end of a run that wrote one); run without --resume to start at t = 0")
        return None
    try:
        ck = checkpoint.load(path)
    except (OSError, KeyError, ValueError, TypeError) as e:
        why = f"{path} is unreadable ({e})"
        if strict:
            raise InputError("--resume", str(out), why) from None
        log.notice(f"{out}: {why}; running from t = 0")
        return None
    why = checkpoint.mismatch(ck, problem)
    if why is None and cfg.output.snapshot_stride > 0:
        # the frames streamed before the checkpoint are in no checkpoint: a continued run would lack them
        why = (f"output.snapshot_stride = {cfg.output.snapshot_stride} streams particle frames into "
               "particles.vtkhdf as the run goes, and a checkpoint does not hold those already written; run "
               "without --resume (from t = 0), or continue with --set output.snapshot_stride=0 (the particles at "
               "the output times only)")
    t_c = problem.t_c
    unit = cfg.output.time_unit  # (the unit of t / t_c: L/c_e for the bar, s for a body, whose t_c is 1 s)
    if why is None and ck.state.t > cfg.output.end_time * t_c * (1 + 1e-9):
        why = f"it is at t = {ck.state.t / t_c:.4g} {unit}, after output.end_time = {cfg.output.end_time:g}"
    missing = checkpoint.missing_outputs(ck, problem) if why is None else []
    if missing:
        why = (f"output times {', '.join(f'{t:g}' for t in missing)} {unit} (output.times, output.report_time) lie "
               f"before it (t = {ck.state.t / t_c:.4g} {unit}) and were not recorded")
    if why is None and not strict:
        stored = json.loads(ck.meta.get("output", "null") or "null")
        if ck.meta.get("final"):
            why = "it is the end of a finished run (only `tlsph run --resume` extends one)"
        elif _recorded(stored) != _recorded(cfg.as_dict()["output"]):
            why = "it was written with other [output] settings"
    if why is not None:
        if strict:
            raise InputError("--resume", str(out), f"cannot continue {path}: {why}")
        log.notice(f"{out}: not continuing {checkpoint.NAME}: {why}; running from t = 0")
        return None
    return ck


def body_model(cfg: Config, problem: Problem, n_threads: int | None = None):
    """The model of a body's problem, built before its run folder is touched: the conditions are checked on its
    particles (a region that selects none, two conditions on one DOF), and a refusal must leave nothing
    written."""
    d = problem.derived
    with threads(n_threads, cfg, d), out_of_memory(cfg, d, "setting up the problem"):
        return make_model(problem)


def run(
    spec: str | Path | dict | Config,
    overrides: list[str] | dict | None = None,
    out: str | Path | None = None,
    progress: Callable[[float, int], None] | None = None,
    write: bool = True,
    n_threads: int | None = None,
    resume: bool | str = False,
    problem: Problem | None = None,
    force: bool = False,
    model=None,
) -> Result:
    """Load, validate, run and (by default) write a run; returns its :class:`Result`.

    The folder is ``out`` or ``runs/<case>``; it holds one run: the run locks it (:func:`folder_lock`) and first
    removes every result file of an earlier run (summary.json first), writes its own when it ends, summary.json
    last, with ``status`` complete, interrupted or failed, and keeps its checkpoint (:mod:`tlsph.io.checkpoint`).
    ``resume``: True continues the folder's checkpoint (refusing one of other physics or code, and any run with
    ``output.snapshot_stride`` > 0, whose streamed frames no checkpoint holds), ``"auto"`` continues it when it
    can. A folder that holds a complete run of other physics (another config hash) is refused unless ``force``
    (:func:`check_replace`). ``n_threads``: numba threads (None: see :func:`threads`). ``problem``: the config's
    Problem when the caller built it already; otherwise it is built here, once (the config is derived once per run).
    ``model``: a body's model when the caller built it already (:func:`body_model`).

    A run stopped by Ctrl-C or SIGTERM writes its interrupted result and checkpoint, then raises
    :class:`~tlsph.errors.Interrupted` (its ``result`` attribute holds the Result), so a study stops too.
    """
    cfg = load_config(spec, overrides)
    problem = problem if problem is not None else build(cfg)
    d = problem.derived
    check_memory(cfg, d)
    if not write:
        with threads(n_threads, cfg, d), out_of_memory(cfg, d, "setting up or running the problem"):
            res, sim = simulate(cfg, progress, problem=problem)
        signum = sim.info.signum or sim.late_signum
        if signum is not None:
            e = Interrupted(signum, f"{res.summary['status']} at step {res.summary['steps']}")
            e.result = res
            raise e
        return res
    built = (0.0, 0.0)
    if model is None and kind_of(problem).model_first:
        t0 = time.perf_counter()
        with compiling() as jit_model:
            model = body_model(cfg, problem, n_threads)
        built = (time.perf_counter() - t0 - jit_model.seconds, jit_model.seconds)
    out_dir = prepare_out(out or default_out(cfg))
    with folder_lock(out_dir):
        if not force and resume is not True:  # (--resume refuses a checkpoint of other physics itself)
            check_not_study(out_dir)
            check_replace(out_dir, cfg)
        ck = _to_continue(out_dir, cfg, problem, resume)
        clear_results(out_dir)
        for tmp in out_dir.glob(f".{checkpoint.NAME}.tmp-*"):  # a checkpoint being written when SIGKILL came
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        if ck is None:
            remove_result_file(out_dir, checkpoint.NAME)  # (a folder of that name: exit 2, not a traceback)
        else:
            log.notice(f"{out_dir}: continuing from step {ck.state.step}, t = {ck.state.t / d.t_c:.4g} "
                       f"{problem.scales.time_c_unit}")
        with threads(n_threads, cfg, d), out_of_memory(cfg, d, "setting up or running the problem"):
            res, sim = simulate(cfg, progress, out_dir / checkpoint.NAME, ck, out_dir / "particles.vtkhdf",
                                problem, model, built)
        # a second Ctrl-C must not lose the result being written
        with integrate.deferred_signals() as late, out_of_memory(cfg, d, "writing the result"):
            if res.snapshots and cfg.output.vtk and sim.particles is None:  # (a streamed file is written)
                vtk.write_vtkhdf(out_dir / "particles.vtkhdf", res.snapshots, sim.problem)
            mesh = next((o for o in sim.observers if o.name == "mesh_snapshots"), None)  # an FE body's frames
            if mesh is not None and mesh.items and cfg.output.vtk:
                m = sim.model
                vtk.write_mesh_vtkhdf(out_dir / "mesh.vtkhdf", m.X, m.cells, m.params.body.cell_type, mesh.items,
                                      sim.problem)
                res.mesh = vtk.MeshFrames(out_dir / "mesh.vtkhdf")
            write_result(out_dir, res)  # summary.json last: it marks the folder complete
    signum = sim.info.signum or sim.late_signum or late.signum
    if signum is not None:
        e = Interrupted(signum, f"{out_dir}: {res.summary['status']} at step {res.summary['steps']}"
                        + (f", t = {sim.state.t / d.t_c:.4f} L/c_e" if res.summary["status"] != "complete" else ""))
        e.result = res
        raise e
    return res
