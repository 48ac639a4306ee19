"""The fixed benchmark suite of ``tlsph bench``: cost of a time step, set-up and memory, against the hardware and
LAMMPS (BENCHMARKS.md is rendered from its JSON by :func:`render_markdown`).

Every case runs in a fresh Python process (started with ``python -m tlsph.bench --child``), one per case and
thread count, so its peak memory and its thread count are its own; numpy's BLAS is held at one thread there
(``OPENBLAS_NUM_THREADS=1``) and numba gets ``NUMBA_NUM_THREADS`` = the row's thread count. In a child:

* ``jit_s``: wall time of the first call of every compiled kernel of a run: a tiny model of the same method and
  dimension is built and integrated for 3 steps. numba caches compiled kernels on disk (``cache=True``), so this is
  the load time of the cache when it is warm and the compile time when it is cold; each row records the cache hits
  and misses (``jit_cache_hits``, ``jit_cache_misses``), and the full suite also measures a cold compile with an
  empty cache (``jit_cold_s`` of the result).
* ``setup_s``: building the model, after the kernels are compiled: the lattice, the neighbour list (k-d tree,
  sorting, images), the kernel gradients, the correction matrices and their inverses, the stabilisation weights,
  the state arrays (FE: the mesh and its arrays).
* ``loop_s_*``: the time loop of :func:`tlsph.integrate.run`, the same call :func:`tlsph.runner.simulate` makes
  with the run's observers (history recorded every step with the run's measures), without output times, stopped
  after ``steps`` steps (``Schedule.max_steps``); timed from the initial state (``integ.init()``, which evaluates
  the initial forces, is not timed) to the return, ``repeats`` times, each from a fresh initial state.
  ``particle_steps_per_s`` = particles x steps / median loop time, particles = free + driven (every integrated
  point; FE: nodes); ``ns_per_pair_step`` = median loop time / (steps x pairs), pairs = directed neighbour entries
  (images included).
* ``peak_rss_mb``: the peak resident memory of the child (VmHWM, reset after compilation through
  /proc/self/clear_refs) minus its resident memory after imports and compilation (VmRSS): set-up and loop together.
  ``bytes_per_pair``: the neighbour list's arrays and the stabilisation weights per pair entry.

The hardware floor of a step (:func:`kernel_costs`) counts the bytes each kernel streams and the floating-point
operations it does, per pair and per particle, from the loops of :mod:`tlsph.sph.equations`, :mod:`tlsph.materials`
and :mod:`tlsph.integrate` (approximate: gathered neighbour data counted once, as if cached); it is compared with
the measured copy bandwidth and dense matrix-product (OpenBLAS dgemm) rate of the same machine.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata as md
import importlib.util
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numba
import numpy as np
from rich.console import Console
from rich.table import Table

from tlsph import __version__, _numba, integrate, kernels, materials, runner
from tlsph.config import load_config
from tlsph.errors import InputError
from tlsph.fe import solver as fe_solver
from tlsph.integrate import Schedule
from tlsph.observers import History
from tlsph.results import git_commit
from tlsph.sph import equations, neighbours

RESULT_MARK = "TLSPH_BENCH_RESULT "
SCHEMA = 1
ELASTIC = {"material.model": "elastic"}

# the keys every case row has (issue 10), in table order; rows carry more (see ``_case_child``)
ROW_KEYS = ("case", "method", "dimension", "particles", "n_free", "n_driven", "n_ghost", "pairs", "threads", "steps",
            "setup_s", "jit_s", "loop_s_median", "loop_s_min", "loop_s_max", "particle_steps_per_s",
            "ns_per_pair_step", "peak_rss_mb", "bytes_per_pair")


@dataclass(frozen=True)
class BenchCase:
    name: str  # row label
    spec: str  # built-in case
    overrides: dict = field(default_factory=dict)
    steps: int = 30
    repeats: int = 3
    note: str = ""


def _case(name, spec, extra=None, steps=30, repeats=3, note=""):
    return BenchCase(name, spec, {**ELASTIC, **(extra or {})}, steps, repeats, note)


# Full suite: the paper's 3D bars (Table 4-2) at lambda 1.3 and the finest at lambda 3.25 (experiment 2), the 1D bar
# at 201, 1e5 and 1e6 particles, the FE bar at 201 and 1e6 elements (a fixed 50 steps) and the nonlocal FE bar at
# 801 elements (its weights are applied in every step, elastic or not), all elastic.
FULL_SUITE = (
    _case("sph-3d-101", "sph-3d-101", steps=30, repeats=5, note="101 x 5 x 5, lambda 1.3"),
    _case("sph-3d-151", "sph-3d-151", steps=30, repeats=5, note="151 x 9 x 9, lambda 1.3"),
    _case("sph-3d-201", "sph-3d-201", steps=30, repeats=5, note="201 x 11 x 11, lambda 1.3 (the LAMMPS bar)"),
    _case("sph-3d-201-lam3.25", "sph-3d-201", {"solver.lambda": 3.25}, steps=10, repeats=3,
          note="201 x 11 x 11, lambda 3.25"),
    _case("sph-1d-201", "sph-1d-201", steps=50, repeats=5, note="201 particles, lambda 1.3"),
    _case("sph-1d-1e5", "sph-1d-201", {"geometry.n_x": 100_000}, steps=50, repeats=3, note="1e5 particles"),
    _case("sph-1d-1e6", "sph-1d-201", {"geometry.n_x": 1_000_000}, steps=50, repeats=3, note="1e6 particles"),
    _case("fe-201", "fe-201", steps=50, repeats=5, note="201 elements"),
    _case("fe-1e6", "fe-201", {"geometry.n_x": 1_000_000}, steps=50, repeats=3, note="1e6 elements"),
    _case("nl-fe-801-l2.5", "nl-fe-801-l2.5", steps=50, repeats=5,
          note="801 elements, nonlocal damage l = 2.5 mm (61 weights per element)"),
)
# Quick suite (under 3 minutes): the smallest and the largest lambda-1.3 3D bar, 1D at 201 and 1e5, FE at 201 and
# 1e6 (20 steps there), fewer steps and 3 repeats.
QUICK_SUITE = (
    _case("sph-3d-101", "sph-3d-101", steps=20, repeats=3, note="101 x 5 x 5, lambda 1.3"),
    _case("sph-3d-201", "sph-3d-201", steps=10, repeats=3, note="201 x 11 x 11, lambda 1.3 (the LAMMPS bar)"),
    _case("sph-1d-201", "sph-1d-201", steps=50, repeats=3, note="201 particles, lambda 1.3"),
    _case("sph-1d-1e5", "sph-1d-201", {"geometry.n_x": 100_000}, steps=50, repeats=3, note="1e5 particles"),
    _case("fe-201", "fe-201", steps=50, repeats=3, note="201 elements"),
    _case("fe-1e6", "fe-201", {"geometry.n_x": 1_000_000}, steps=20, repeats=3, note="1e6 elements"),
    _case("nl-fe-801-l2.5", "nl-fe-801-l2.5", steps=50, repeats=3,
          note="801 elements, nonlocal damage l = 2.5 mm (61 weights per element)"),
)
PROFILE_CASE = "sph-3d-201"  # the case whose step is split per kernel (at every thread count)
PROFILE_STEPS = {True: 10, False: 20}  # quick, full
EXTRA_PROFILES_FULL = (("sph-1d-1e6", 1),)  # (case, threads): where the per-particle kernels dominate
LAMMPS_CASE = "sph-3d-201"


# ================================================================================================================
# machine information
# ================================================================================================================


def machine_info() -> dict[str, Any]:
    """CPU model, cores, SIMD flags, frequency, memory, OS and library versions (no solver import)."""
    info: dict[str, Any] = {"platform": platform.platform(), "python": platform.python_version(),
                            "logical_cpus": os.cpu_count()}
    cpu: dict[str, str] = {}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if ":" in line:
                    k, v = (s.strip() for s in line.split(":", 1))
                    cpu.setdefault(k, v)
    except OSError:
        pass
    info["cpu_model"] = cpu.get("model name") or platform.processor() or "unknown"
    flags = set(cpu.get("flags", "").split())
    info["simd"] = [f for f in ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512_fp16", "amx_tile")
                    if f in flags]
    try:
        info["cpu_mhz"] = float(cpu.get("cpu MHz", "nan"))
    except ValueError:
        info["cpu_mhz"] = None
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=5).stdout
        for line in out.splitlines():
            k, _, v = line.partition(":")
            k, v = k.strip(), v.strip()
            if k in ("Core(s) per socket", "Socket(s)", "Thread(s) per core", "L2 cache", "L3 cache",
                     "Hypervisor vendor", "Model"):
                info["lscpu_" + k.lower().replace("(s)", "s").replace(" ", "_")] = v
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        cores = int(info.get("lscpu_cores_per_socket", 0)) * int(info.get("lscpu_sockets", 1))
    except ValueError:
        cores = 0
    info["cores"] = cores or os.cpu_count()
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal:"):
                    info["memory_gib"] = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    # nominal double-precision peak: cores x clock x flops/cycle (2 FMA units of 8 doubles with AVX-512,
    # of 4 with AVX2; an assumption: the CPU does not say how many FMA units it has)
    per_cycle = 32 if "avx512f" in flags else 16 if ("avx2" in flags and "fma" in flags) else 4
    if info.get("cpu_mhz"):
        info["nominal_gflops_per_core"] = round(info["cpu_mhz"] / 1000 * per_cycle, 1)
        info["nominal_flops_per_cycle"] = per_cycle
    try:
        info["versions"] = {"tlsph": __version__, **{p: md.version(p) for p in ("numpy", "scipy", "numba")}}
    except Exception:  # noqa: BLE001  (an uninstalled package: versions are informative only)
        info["versions"] = {}
    try:
        info["commit"] = git_commit()
    except Exception:  # noqa: BLE001
        info["commit"] = None
    return info


def _loadavg() -> list[float] | None:
    try:
        with open("/proc/loadavg") as f:
            return [float(x) for x in f.read().split()[:3]]
    except (OSError, ValueError):
        return None


# ================================================================================================================
# cost model: bytes streamed and flops per step, per kernel
# ================================================================================================================


def kernel_costs(sim) -> dict[str, tuple[float, float]]:
    """(bytes, flops) of each timed part of one step of a :class:`tlsph.runner.Simulation`, named as in the
    profile: the model's kernels (``model.costs()``), the integrator's (``integ.costs()``) and the history
    observer's row (``History.costs``)."""
    c = dict(sim.model.costs())
    c.update(sim.integ.costs())
    hist = next(o for o in sim.observers if isinstance(o, History))
    c[hist.name] = hist.costs(sim.model.n, sim.model.n_axis)
    return c


# ================================================================================================================
# child processes: one case, one profile, the hardware, a cold compile
# ================================================================================================================


def _status_kb(key: str) -> float | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return None


def _reset_hwm() -> bool:
    """Reset the peak resident set (VmHWM) to the current one (Linux: write 5 to clear_refs)."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _cpu_busy() -> tuple[float, float, float]:
    """(wall clock, CPU seconds of the whole machine busy, CPU seconds of this process), for :func:`_others`."""
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    busy = float("nan")
    try:
        with open("/proc/stat") as f:
            v = [float(x) for x in f.readline().split()[1:]]
        # user nice system idle iowait irq softirq steal ...: everything but idle and iowait (steal included:
        # the hypervisor gave the time to another machine)
        busy = (sum(v[:8]) - v[3] - v[4]) / tick
    except (OSError, ValueError, IndexError):
        pass
    t = os.times()
    return time.perf_counter(), busy, t.user + t.system


def _others(start: tuple[float, float, float], end: tuple[float, float, float]) -> float | None:
    """Average number of cores other processes (or the hypervisor) kept busy between two :func:`_cpu_busy`."""
    wall = end[0] - start[0]
    other = (end[1] - start[1]) - (end[2] - start[2])
    if not (wall > 0 and math.isfinite(other)):
        return None
    return max(other, 0.0) / wall


def _cache_stats() -> tuple[int, int]:
    """numba on-disk cache hits and misses (compilations) of tlsph's kernels in this process."""


    hits = misses = 0
    for mod in (integrate, kernels, materials, fe_solver, equations, neighbours):
        for obj in vars(mod).values():
            if isinstance(obj, numba.core.registry.CPUDispatcher):
                st = obj.stats
                hits += sum(st.cache_hits.values())
                misses += sum(st.cache_misses.values())
    return hits, misses


def _tiny_overrides(method: str, dim: int) -> tuple[str, dict]:
    if method == "fe":
        return "fe-201", {**ELASTIC, "geometry.n_x": 10}
    if dim == 1:
        return "sph-1d-201", {**ELASTIC, "geometry.n_x": 11}
    return f"sph-{dim}d-101", {**ELASTIC, "geometry.n_x": 11, "geometry.n_t": 3}


def _warm_up(method: str, dim: int) -> float:
    """Build a tiny model of this method and dimension and integrate 3 steps: every kernel of a run is called.
    Returns the wall time (modules are imported at the top of this one: compilation or cache loading, and the
    tiny run)."""
    spec, ov = _tiny_overrides(method, dim)
    cfg = load_config(spec, ov)
    t0 = time.perf_counter()
    _timed_loop(runner.start(cfg), 3)
    return time.perf_counter() - t0


class StepProfiler:
    """The benchmark's timer: installed as the integrator's timer hook (``integ.timer``), it is called after each
    kernel of a step (the model's, the integrator's) and after each observer, with its name, and books the wall time
    since the previous call to that name. A step starts at its ``stable_dt`` call; the interpreter between two calls
    is counted with the call that ends the interval, so the parts of a step add up to the step."""

    name = "profiler"

    def __init__(self):
        self.steps: list[dict[str, float]] = []
        self._last = time.perf_counter()

    def start(self) -> None:
        self._last = time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        if name == "stable_dt" or not self.steps:
            self.steps.append({})
        cur = self.steps[-1]
        cur[name] = cur.get(name, 0.0) + (now - self._last)
        self._last = now

    def complete_steps(self) -> list[dict[str, float]]:
        """The steps taken in full (the run's last look, a kick without a step, is left out)."""
        return [st for st in self.steps if "_works" in st]


def _bench_schedule(sim, steps: int) -> Schedule:
    """The run's own schedule without output times or end, stopped after ``steps`` steps."""
    return dataclasses.replace(sim.problem.schedule, end=math.inf, outputs=(), max_steps=steps)


def _timed_loop(sim, steps: int, profiler: StepProfiler | None = None) -> tuple[float, int]:
    """Integrate ``steps`` steps from the simulation's state as :func:`tlsph.runner.simulate` does (the run's
    observers: history every step with its measures), optionally with ``profiler`` as the timer hook;
    (loop seconds, steps taken)."""
    sim.integ.timer = profiler
    if profiler is not None:
        profiler.start()
    t0 = time.perf_counter()
    info = integrate.run(sim.integ, sim.state, _bench_schedule(sim, steps), sim.observers)
    loop_s = time.perf_counter() - t0
    sim.integ.timer = None
    if info.status != "complete":
        raise RuntimeError(f"benchmark run {info.status}: {info.error}")
    return loop_s, info.steps


def _fresh(sim) -> None:
    """A new initial state and fresh observers for the next repeat (the model is reused: it holds no state)."""
    sim.state = sim.integ.init()
    sim.observers = runner.observers_for(sim.problem, sim.model)


def _history_cost(sim, calls: int = 10) -> float:
    """Median time of one history row (energies, momentum, the axis profile and its measures) on the last state."""
    hist = next(o for o in sim.observers if isinstance(o, History))
    ev = integrate.Event(None, True)
    ts = []
    for _ in range(calls):
        t0 = time.perf_counter()
        hist.observe(sim.integ, sim.state, ev)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def _case_child(job: dict) -> dict:
    threads = int(job["threads"])
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    cfg = load_config(job["spec"], job["overrides"])
    method, dim = cfg.solver.method, cfg.geometry.dimension
    jit_s = _warm_up(method, dim)
    hits, misses = _cache_stats()
    rss_base = _status_kb("VmRSS") or 0.0
    hwm_reset = _reset_hwm()
    runner.check_memory(cfg)
    t0 = time.perf_counter()
    sim = runner.start(cfg)
    setup_s = time.perf_counter() - t0
    rss_setup = _status_kb("VmRSS") or 0.0
    model = sim.model
    loops, steps = [], int(job["steps"])
    busy0 = _cpu_busy()
    for r in range(int(job["repeats"])):
        if r:
            _fresh(sim)
        loop_s, taken = _timed_loop(sim, steps)
        if taken != steps:
            raise RuntimeError(f"took {taken} steps, not {steps}")
        loops.append(loop_s)
    others = _others(busy0, _cpu_busy())
    history_s = _history_cost(sim)
    hwm = _status_kb("VmHWM") or 0.0
    counts, info = model.counts, model.info
    med = float(np.median(loops))
    particles = counts["n_free"] + counts["n_driven"] if method == "sph" else model.n
    pairs, pair_bytes, image_pairs = counts["n_pairs"], info["pair_bytes"], info["image_pairs"]
    costs = kernel_costs(sim)
    row = {
        "case": job["name"], "method": method, "dimension": dim, "particles": int(particles),
        "n_free": int(counts["n_free"]), "n_driven": int(counts["n_driven"]), "n_ghost": int(counts["n_ghost"]),
        "pairs": int(pairs), "threads": threads, "steps": steps, "setup_s": setup_s, "jit_s": jit_s,
        "loop_s_median": med, "loop_s_min": float(min(loops)), "loop_s_max": float(max(loops)),
        "particle_steps_per_s": particles * steps / med,
        "ns_per_pair_step": med / (steps * pairs) * 1e9 if pairs else None,
        "peak_rss_mb": max(hwm - rss_base, 0.0) / 1024,
        "bytes_per_pair": pair_bytes / pairs if pairs else None,
        # extra
        "spec": job["spec"], "overrides": job["overrides"], "note": job.get("note", ""),
        "repeats": len(loops), "loop_s_all": loops, "step_s_median": med / steps,
        "ns_per_particle_step": med / (steps * particles) * 1e9,
        "elements": info["elements"], "image_pairs": int(image_pairs), "lambda": info["lambda"],
        "history_s_per_step": history_s,
        "jit_cache_hits": hits, "jit_cache_misses": misses,
        "rss_base_mb": rss_base / 1024, "rss_after_setup_mb": (rss_setup - rss_base) / 1024,
        "peak_rss_reset": hwm_reset,
        "bytes_per_step": sum(b for b, _ in costs.values()), "flops_per_step": sum(f for _, f in costs.values()),
        "threading_layer": _numba.THREADING_LAYER, "numba_threads": numba.get_num_threads(),
        "others_cores": others,
    }
    return row


# -- the profile: one step split per kernel -----------------------------------------------------------------------


def _profile_child(job: dict) -> dict:
    threads = int(job["threads"])
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    cfg = load_config(job["spec"], job["overrides"])
    _warm_up(cfg.solver.method, cfg.geometry.dimension)
    sim = runner.start(cfg)
    steps = int(job["steps"])
    loop_s, _ = _timed_loop(sim, steps)  # the step as the integrator takes it, no timer
    _fresh(sim)
    busy0 = _cpu_busy()
    prof = StepProfiler()
    _timed_loop(sim, steps, prof)
    others = _others(busy0, _cpu_busy())
    _fresh(sim)
    loop2_s, _ = _timed_loop(sim, steps)
    done = prof.complete_steps()
    names = sorted({k for st in done for k in st})
    times = {k: [st.get(k, 0.0) for st in done] for k in names}
    totals = [sum(st.values()) for st in done]
    costs = kernel_costs(sim)
    kernels = {k: {"median_s": float(np.median(v)), "min_s": float(np.min(v)),
                   "bytes": costs.get(k, (None, None))[0], "flops": costs.get(k, (None, None))[1]}
               for k, v in times.items()}
    model = sim.model
    return {"case": job["name"], "threads": threads, "steps": steps, "particles": int(model.n),
            "pairs": int(model.counts["n_pairs"]),
            "step_s": float(np.median(totals)), "step_s_min": float(np.min(totals)),
            "integrate_run_step_s": min(loop_s, loop2_s) / steps,
            "kernels_s": sum(k["median_s"] for k in kernels.values()),
            "python_overhead_s": None, "kernels": kernels, "others_cores": others}


# -- the hardware: copy bandwidth and dense matrix-product rate -------------------------------------------------------


def _hardware_child(job: dict) -> dict:
    threads = int(job["threads"])
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))

    @numba.njit(parallel=True, cache=False)
    def copy(a, b):
        for i in numba.prange(a.shape[0]):
            b[i] = a[i]

    @numba.njit(parallel=True, cache=False, fastmath=True)
    def total(a):
        s = 0.0
        for i in numba.prange(a.shape[0]):
            s += a[i]
        return s

    n = int(job.get("mbytes", 400)) * 2**20 // 8
    a = np.ones(n)
    b = np.zeros(n)
    copy(a[:8], b[:8])
    total(a[:8])
    tc, tr = [], []
    busy0 = _cpu_busy()
    for _ in range(int(job.get("repeats", 5))):
        t0 = time.perf_counter()
        copy(a, b)
        t1 = time.perf_counter()
        total(a)
        t2 = time.perf_counter()
        tc.append(t1 - t0)
        tr.append(t2 - t1)
    del a, b
    m = int(job.get("gemm_n", 2048))
    A = np.random.default_rng(0).standard_normal((m, m))
    B = np.random.default_rng(1).standard_normal((m, m))
    A @ B
    tg = []
    for _ in range(3):
        t0 = time.perf_counter()
        A @ B
        tg.append(time.perf_counter() - t0)
    nbytes = n * 8
    return {"threads": threads, "array_mb": nbytes / 2**20, "others_cores": _others(busy0, _cpu_busy()),
            "copy_gb_s": 2 * nbytes / min(tc) / 1e9,  # read + write (STREAM's convention)
            "read_gb_s": nbytes / min(tr) / 1e9,
            "dgemm_gflops": 2 * m**3 / min(tg) / 1e9, "dgemm_n": m}


def _jit_cold_child(job: dict) -> dict:
    """First call of a run's kernels with an empty numba cache (the parent points NUMBA_CACHE_DIR at a new folder)."""
    s = _warm_up(job["method"], int(job["dimension"]))
    hits, misses = _cache_stats()
    return {"method": job["method"], "dimension": int(job["dimension"]), "jit_cold_s": s, "compiled": misses,
            "cache_hits": hits}


_CHILD_MODES = {"case": _case_child, "profile": _profile_child, "hardware": _hardware_child,
                "jit_cold": _jit_cold_child}


def _child_entry(argv: list[str]) -> int:
    job = json.loads(argv[0])
    out = _CHILD_MODES[job["mode"]](job)
    sys.stdout.write("\n" + RESULT_MARK + json.dumps(out) + "\n")
    sys.stdout.flush()
    return 0


def _spawn(job: dict, threads: int, timeout: float = 1200.0, env_extra: dict | None = None) -> dict:
    """Run one job in a fresh interpreter; its result, or {"error": ...}."""
    env = dict(os.environ)
    env.update({"OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": str(threads),
                "PYTHONUNBUFFERED": "1"})
    env.update(env_extra or {})
    src = str(Path(__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    cmd = [sys.executable, "-m", "tlsph.bench", "--child", json.dumps(job)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {timeout:.0f} s"}
    for line in reversed(p.stdout.splitlines()):
        if line.startswith(RESULT_MARK):
            return json.loads(line[len(RESULT_MARK):])
    tail = (p.stderr or p.stdout).strip().splitlines()[-3:]
    return {"error": f"exit status {p.returncode}: " + " | ".join(tail)}


# ================================================================================================================
# the suite
# ================================================================================================================


def run_case(case: BenchCase, threads: int, timeout: float = 1200.0) -> dict:
    """One row: ``case`` at ``threads`` numba threads, in a fresh process."""
    job = {"mode": "case", "name": case.name, "spec": case.spec, "overrides": case.overrides, "steps": case.steps,
           "repeats": case.repeats, "threads": threads, "note": case.note}
    row = _spawn(job, threads, timeout)
    if "error" in row:
        row = {"case": case.name, "threads": threads, "steps": case.steps, "spec": case.spec,
               "overrides": case.overrides, "error": row["error"]}
    return row


def run_profile(case: BenchCase, threads: int, steps: int) -> dict:
    job = {"mode": "profile", "name": case.name, "spec": case.spec, "overrides": case.overrides, "steps": steps,
           "threads": threads}
    out = _spawn(job, threads)
    out.setdefault("case", case.name)
    out.setdefault("threads", threads)
    return out


def run_hardware(threads: int, mbytes: int = 400) -> dict:
    out = _spawn({"mode": "hardware", "threads": threads, "mbytes": mbytes}, threads,
                 env_extra={"OPENBLAS_NUM_THREADS": str(threads)})
    out.setdefault("threads", threads)
    return out


def run_jit_cold(method: str, dimension: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="tlsph-numba-cold-") as tmp:
        out = _spawn({"mode": "jit_cold", "method": method, "dimension": dimension}, 1,
                     env_extra={"NUMBA_CACHE_DIR": tmp})
    out.setdefault("method", method)
    return out


def _lammps_module():
    """benchmarks/lammps/run_lammps.py of the source tree, or None (an installed package has no benchmarks/)."""

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "lammps" / "run_lammps.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location("tlsph_run_lammps", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def run_lammps(steps: int, warmup: int, repeats: int = 3) -> dict:
    mod = _lammps_module()
    if mod is None:
        return {"status": "not measured", "reason": "benchmarks/lammps/run_lammps.py not found (not a source tree)"}
    return mod.measure_lammps(steps=steps, warmup=warmup, repeats=repeats)


def _floors(rows: list[dict], hardware: dict) -> None:
    """Add the hardware floor of a step to each row: bytes / copy bandwidth, flops / dgemm rate."""
    for r in rows:
        hw = hardware.get(str(r.get("threads")))
        if "error" in r or not hw or "error" in hw:
            continue
        mem = r["bytes_per_step"] / (hw["copy_gb_s"] * 1e9)
        flop = r["flops_per_step"] / (hw["dgemm_gflops"] * 1e9)
        r["floor_mem_s"], r["floor_flop_s"] = mem, flop
        r["floor_s"] = max(mem, flop)
        r["x_floor"] = r["step_s_median"] / r["floor_s"]


def parse_threads(text: str | None) -> list[int]:
    if text is None:
        return [1, 2]
    try:
        out = [int(s) for s in str(text).split(",") if s.strip()]
    except ValueError:
        out = []
    if not out or any(t < 1 for t in out):
        raise InputError("--threads", text, "must be positive integers separated by commas, e.g. 1,2")
    return sorted(dict.fromkeys(out))


def run_suite(quick: bool = False, threads: list[int] | None = None, cases: tuple[BenchCase, ...] | None = None,
              profile: bool = True, lammps: bool = True, hardware: bool = True, jit_cold: bool | None = None,
              log: Callable[[str], None] | None = None) -> dict:
    """Run the suite; returns the result (``meta``, ``hardware``, ``rows``, ``profiles``, ``lammps``)."""
    log = log or (lambda s: print(s, file=sys.stderr, flush=True))
    threads = threads or [1, 2]
    cases = cases if cases is not None else (QUICK_SUITE if quick else FULL_SUITE)
    jit_cold = (not quick) if jit_cold is None else jit_cold
    t_start = time.perf_counter()
    meta = {"schema": SCHEMA, "quick": quick, "threads": threads,
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "command": "tlsph bench" + (" --quick" if quick else "") + f" --threads {','.join(map(str, threads))}",
            "loadavg_start": _loadavg(), "machine": machine_info()}
    result: dict[str, Any] = {"meta": meta, "hardware": {}, "rows": [], "profiles": [], "lammps": None,
                              "jit_cold": []}
    jobs: list[tuple[str, Callable[[], Any]]] = []
    if hardware:
        for t in threads:
            jobs.append((f"hardware, {t} thread(s)", lambda t=t: result["hardware"].__setitem__(str(t), run_hardware(t))))
    for c in cases:
        for t in threads:
            jobs.append((f"{c.name}, {t} thread(s)", lambda c=c, t=t: result["rows"].append(run_case(c, t))))
        if lammps and c.name == LAMMPS_CASE:  # right after tlsph's rows of the same bar
            jobs.append(("LAMMPS", lambda c=c: result.__setitem__(
                "lammps", run_lammps(c.steps, 2 if quick else 5, c.repeats))))
    by_name = {c.name: c for c in cases}
    if profile and PROFILE_CASE in by_name:
        for t in threads:
            jobs.append((f"profile {PROFILE_CASE}, {t} thread(s)", lambda t=t: result["profiles"].append(
                run_profile(by_name[PROFILE_CASE], t, PROFILE_STEPS[quick]))))
        if not quick:
            for name, t in EXTRA_PROFILES_FULL:
                if name in by_name and t in threads:
                    jobs.append((f"profile {name}, {t} thread(s)", lambda name=name, t=t: result["profiles"].append(
                        run_profile(by_name[name], t, 10))))
    if jit_cold:
        for method, dim in (("sph", 3), ("fe", 1)):
            jobs.append((f"cold compile {method}", lambda m=method, d=dim: result["jit_cold"].append(
                run_jit_cold(m, d))))
    for i, (label, fn) in enumerate(jobs, 1):
        t0 = time.perf_counter()
        fn()
        log(f"[{i}/{len(jobs)}] {label}: {time.perf_counter() - t0:.1f} s")
    _floors(result["rows"], result["hardware"])
    lam = result["lammps"]
    if isinstance(lam, dict) and lam.get("status") == "measured":
        lam["tlsph"] = {}
        for r in result["rows"]:
            if r.get("case") == LAMMPS_CASE and "error" not in r:
                lam["tlsph"][str(r["threads"])] = {
                    "particle_steps_per_s": r["particle_steps_per_s"], "steps": r["steps"],
                    "ratio": r["particle_steps_per_s"] / lam["particle_steps_per_s"]}
    meta["loadavg_end"] = _loadavg()
    meta["wall_s"] = time.perf_counter() - t_start
    return result


# ================================================================================================================
# output: terminal table, JSON, Markdown
# ================================================================================================================


def _fmt(v: Any, key: str = "") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return f"{v:,}" if abs(v) >= 10000 else str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        if key in ("particle_steps_per_s", "flops_per_step", "bytes_per_step"):
            return f"{v:.3g}"
        if key == "others_cores":
            return f"{v:.2f}"
        if abs(v) >= 1000:
            return f"{v:,.0f}"
        if abs(v) >= 100:
            return f"{v:.0f}"
        if abs(v) >= 10:
            return f"{v:.1f}"
        if abs(v) >= 0.01:
            return f"{v:.3f}"
        return f"{v:.2e}"
    return str(v)


TABLE_COLUMNS = (
    ("case", "case"), ("method", "method"), ("dimension", "dim"), ("particles", "particles"), ("n_free", "free"),
    ("n_driven", "driven"), ("n_ghost", "ghost"), ("pairs", "pairs"), ("threads", "thr"), ("steps", "steps"),
    ("setup_s", "setup s"), ("jit_s", "jit s"), ("loop_s_median", "loop s med"), ("loop_s_min", "min"),
    ("loop_s_max", "max"), ("particle_steps_per_s", "particle-steps/s"), ("ns_per_pair_step", "ns/pair-step"),
    ("peak_rss_mb", "peak RSS MB"), ("bytes_per_pair", "B/pair"), ("others_cores", "others"),
)


def table_rows(result: dict) -> tuple[list[str], list[list[str]]]:
    head = [h for _, h in TABLE_COLUMNS]
    body = []
    for r in result["rows"]:
        if "error" in r:
            body.append([r.get("case", "?")] + ["-"] * 7 + [str(r.get("threads")), str(r.get("steps"))]
                        + [f"error: {r['error']}"] + ["-"] * (len(head) - 11))
        else:
            body.append([_fmt(r.get(k), k) for k, _ in TABLE_COLUMNS])
    return head, body


def print_table(result: dict, file=None) -> None:
    file = file or sys.stdout
    head, body = table_rows(result)
    if file.isatty():
        t = Table(title="tlsph bench" + (" (quick)" if result["meta"].get("quick") else ""))
        for i, h in enumerate(head):
            t.add_column(h, justify="left" if i < 2 else "right")
        for row in body:
            t.add_row(*row)
        Console(file=file).print(t)
    else:
        widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(head)]
        print("  ".join(h.ljust(w) if i < 2 else h.rjust(w) for i, (h, w) in enumerate(zip(head, widths))), file=file)
        for row in body:
            print("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))),
                  file=file)
    lam = result.get("lammps")
    if isinstance(lam, dict):
        print(_lammps_line(lam), file=file)


def _lammps_line(lam: dict) -> str:
    if lam.get("status") != "measured":
        return f"LAMMPS: {lam.get('status', 'not measured')}: {lam.get('reason', '')}"
    parts = [f"LAMMPS smd/tlsph, 1 MPI rank: {lam['particle_steps_per_s']:.3g} particle-steps/s "
             f"({lam['atoms']} atoms, {lam['steps']} steps)"]
    for t, v in sorted(lam.get("tlsph", {}).items()):
        parts.append(f"tlsph {t} thread(s): {v['particle_steps_per_s']:.3g} (ratio {v['ratio']:.2f})")
    return "; ".join(parts)


def _md_table(head: list[str], body: list[list[str]], right_from: int = 1) -> list[str]:
    lines = ["| " + " | ".join(head) + " |",
             "|" + "|".join("---" if i < right_from else "---:" for i in range(len(head))) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return lines


def _three_largest(prof: dict) -> list[tuple[str, float]]:
    items = [(k, v["median_s"]) for k, v in prof["kernels"].items()]
    if prof.get("python_overhead_s") is not None:
        items.append(("Python overhead", prof["python_overhead_s"]))
    return sorted(items, key=lambda kv: -kv[1])[:3]


def _slope(x1, y1, x2, y2) -> float | None:
    if min(x1, y1, x2, y2) <= 0 or x1 == x2:
        return None
    return math.log(y2 / y1) / math.log(x2 / x1)


def _summary(result: dict, ok: list[dict]) -> list[str]:
    """A few lines with the headline figures of a result."""
    out = []
    for r in ok:
        if r["case"] == LAMMPS_CASE and r["threads"] == 1:
            out.append(f"* The paper's 3D bar (24321 free particles, lambda 1.3), one thread: "
                       f"{r['step_s_median'] * 1e3:.1f} ms per step, {r['particle_steps_per_s']:.3g} particle-steps/s, "
                       f"{r['ns_per_pair_step']:.1f} ns per pair-step"
                       + (f", {r['x_floor']:.1f} x its hardware floor" if "x_floor" in r else "") + ".")
    lam = result.get("lammps")
    if isinstance(lam, dict) and lam.get("status") == "measured" and "1" in lam.get("tlsph", {}):
        out.append(f"* LAMMPS smd/tlsph on the same bar, one MPI rank: {lam['particle_steps_per_s']:.3g} "
                   f"particle-steps/s; tlsph at one thread is {lam['tlsph']['1']['ratio']:.2f} x as fast.")
    elif isinstance(lam, dict):
        out.append(f"* LAMMPS: not measured ({lam.get('reason', lam.get('status'))}).")
    for p in result.get("profiles") or []:
        if "error" not in p and p["case"] == PROFILE_CASE and p["threads"] == 1:
            top = _three_largest(p)
            out.append("* Largest costs of a step (3D bar, one thread): "
                       + ", ".join(f"`{k}` {100 * v / p['step_s']:.0f} %" for k, v in top) + ".")
    return (["## Summary", ""] + out + [""]) if out else []


def render_markdown(result: dict) -> str:
    """BENCHMARKS.md from a result of :func:`run_suite` (or its JSON)."""
    meta, rows = result["meta"], [r for r in result["rows"]]
    mi = meta.get("machine", {})
    ok = [r for r in rows if "error" not in r]
    hw = result.get("hardware") or {}
    L: list[str] = ["# Benchmarks", ""]
    js = meta.get("json", "FILE")
    L += [f"Generated by `{meta.get('command', 'tlsph bench')} --json {js} --markdown BENCHMARKS.md` "
          f"({'the quick suite' if meta.get('quick') else 'the full suite'}; "
          f"{meta.get('wall_s', 0) / 60:.1f} min). Every figure below comes from that one session; "
          f"`tlsph bench --from-json {js} --markdown BENCHMARKS.md` renders this file again from its JSON.", ""]
    load0, load1 = meta.get("loadavg_start"), meta.get("loadavg_end")
    cores = mi.get("cores") or 1
    L += ["## Machine", "",
          f"* CPU: {mi.get('cpu_model', '?')}, {mi.get('cores', '?')} cores "
          f"({mi.get('logical_cpus', '?')} logical CPUs, {mi.get('lscpu_threads_per_core', '?')} thread(s) per core"
          f"{', ' + mi['lscpu_hypervisor_vendor'] + ' virtual machine' if mi.get('lscpu_hypervisor_vendor') else ''}),"
          f" {mi.get('cpu_mhz') or '?'} MHz, SIMD {', '.join(mi.get('simd', [])) or '?'}; "
          f"L2 {mi.get('lscpu_l2_cache', '?')}, L3 {mi.get('lscpu_l3_cache', '?')}; "
          f"memory {mi.get('memory_gib', '?')} GiB",
          f"* date (UTC): {meta.get('date', '?')}; commit: `{mi.get('commit') or 'unknown'}`",
          f"* {mi.get('platform', '?')}; Python {mi.get('python', '?')}; "
          + ", ".join(f"{k} {v}" for k, v in (mi.get("versions") or {}).items())
          + f"; numba threading layer: {next((r.get('threading_layer') for r in ok), '?')}",
          f"* load average (1, 5, 15 min) at the start {load0}, at the end {load1}"]
    busy = [r for r in ok if (r.get("others_cores") or 0) > 0.2]
    worst = max((r.get("others_cores") or 0 for r in ok), default=0)
    if worst > 0.5 or len(busy) > 0.25 * max(len(ok), 1):
        L.append(f"* **The machine was not quiet**: other processes kept up to {worst:.1f} of the {cores} cores busy "
                 f"during the timed loops (column `others`; {len(busy)} of {len(ok)} rows above 0.2 core), so "
                 "those rows, the 2-thread ones most, are slower than this machine can do. Rerun on a quiet "
                 "machine for final numbers.")
    elif busy:
        L.append(f"* The machine was mostly quiet: {len(busy)} of {len(ok)} rows ran while other processes kept more "
                 f"than 0.2 core busy (up to {worst:.2f}; column `others`): "
                 + ", ".join(f"{r['case']} at {r['threads']} thread(s)" for r in busy) + ".")
    L.append("")
    L += _summary(result, ok)
    # -- the table
    L += ["## Results", "",
          "One row per case and thread count, each in a fresh process; every case is the elastic bar "
          "(`material.model = elastic`) through the general 3D solver with its default stabilisation "
          "(artificial viscosity alpha 0.1, hourglass control 1), the step as `tlsph run` takes it, history "
          "included. Times in seconds; `loop s` is the time of `steps` steps (median, min, max over the "
          "repeats); particles = free + driven (FE: nodes); pairs = directed neighbour entries, images included.",
          ""]
    head, body = table_rows(result)
    L += _md_table(head, body, right_from=2)
    slower = []
    for r in ok:
        one = next((q for q in ok if q["case"] == r["case"] and q["threads"] == 1), None)
        if r["threads"] > 1 and one and r["loop_s_median"] > one["loop_s_median"]:
            slower.append(r)
    if slower:
        busy2 = sum(r.get("others_cores") or 0 for r in slower) / len(slower)
        L += ["", f"{len(slower)} of the multi-thread rows are slower than one thread"
              + (f" while other processes kept {busy2:.1f} cores busy: a parallel region ends when its last thread "
                 "does, and a thread that shares its core with another process waits for the scheduler (the "
                 "profile below shows every small parallel kernel taking several milliseconds then)"
                 if busy2 > 0.3 else ": " + ", ".join(r["case"] for r in slower) + ", where a step's parallel "
                 "regions cost more to start and join than their work (`tlsph run` picks one thread for small "
                 "problems, see `tlsph.runner.threads`)") + "."]
    L += ["", "Definitions:", "",
          "* `setup_s`: building the model after compilation: lattice, neighbour list (k-d tree, images, sort), "
          "kernel gradients, correction matrices and inverses, stabilisation weights, state arrays.",
          "* `jit_s`: first call of every compiled kernel of a run (a tiny model of the same method and dimension "
          "built and integrated for 3 steps) in a fresh process. numba's on-disk cache was "
          + ("warm (every kernel loaded from the cache, no compilation)" if ok and all(
              r.get("jit_cache_misses", 1) == 0 for r in ok) else "partly cold (see `jit_cache_misses` in the JSON)")
          + ", so this is a load time; a cold compile is listed below.",
          "* `loop`: `tlsph.integrate.run` for `steps` steps from rest (the call `tlsph run` makes, with the "
          "history of every step and its measures), timed from the end of the initial force evaluation; the step "
          "is held at its initial stable value so every repeat takes exactly `steps` steps.",
          "* `peak_rss_mb`: peak resident memory of the process (VmHWM, reset after compilation) minus its resident "
          "memory after imports and compilation: set-up and loop together. `bytes_per_pair`: the neighbour list "
          "and the stabilisation weights per pair entry (index 4 B, sign code 1 B, w 24 B, dX 24 B, kw 8 B, "
          "dwr 8 B, row pointers).",
          "* `others`: the average number of cores that other processes (or the hypervisor) kept busy during the "
          "timed loops (from /proc/stat less this process's CPU time): 0 on a quiet machine.", ""]
    cold = [c for c in result.get("jit_cold") or [] if "error" not in c]
    if cold:
        L.append("Cold compile (empty numba cache, first call of every kernel of a run): "
                 + "; ".join(f"{c['method']} {c['jit_cold_s']:.1f} s ({c.get('compiled', '?')} compilations)"
                             for c in cold) + ".")
        L.append("")
    nb3 = next((r for r in ok if r["case"] == LAMMPS_CASE), None)
    if nb3:
        L += [f"Neighbours: the 24321-particle bar at lambda 1.3 has {nb3['pairs']:,} directed pairs for "
              f"{nb3['particles']:,} particles ({nb3['pairs'] / nb3['particles']:.1f} per particle; 80 for an "
              "interior particle: the lattice points with 0 < r < 2.6 dp), not the 66 of the issue; a count "
              "depends on the radius convention (here the support radius 2h = 2.6 dp, the LAMMPS deck uses the "
              "same, r_i + r_j = 2 h).", ""]
    # -- LAMMPS
    L += ["## LAMMPS", ""]
    lam = result.get("lammps")
    if isinstance(lam, dict) and lam.get("status") == "measured":
        L += [f"`benchmarks/lammps/bar.in` (the same bar: {lam['atoms']:,} particles, support radius 2h = 2.6 dp, "
              "elastic, periodic lateral faces), LAMMPS "
              f"{lam.get('version', '?')} (PyPI wheel `lammps[mpi]`, MACHDYN, pair style smd/tlsph), one MPI rank, "
              f"{lam.get('warmup', '?')} warm-up steps, then the median of {lam.get('repeats', 1)} runs of "
              f"{lam['steps']} steps timed by LAMMPS's own \"Loop time\" (min {_fmt(lam.get('loop_s_min'))}, max "
              f"{_fmt(lam.get('loop_s_max'))} s), right after tlsph's rows of the same bar in the same session"
              + (f"; other processes kept {lam['others_cores']:.2f} cores busy meanwhile"
                 if lam.get("others_cores") is not None else "")
              + f". LAMMPS's reference neighbours: {lam.get('avg_neighbours', '?')} per particle on average (max "
              f"{lam.get('max_neighbours', '?')}; tlsph: "
              + (f"{nb3['pairs'] / nb3['particles']:.4g}" if nb3 else "?") + "). LAMMPS was installed apart from "
              "tlsph (`python -m venv /tmp/lmpvenv && /tmp/lmpvenv/bin/pip install 'lammps[mpi]'`) and found "
              f"through `TLSPH_LAMMPS_PYTHON={lam.get('python', '?')}`; the same comparison on its own: "
              "`python benchmarks/lammps/run_lammps.py`.", ""]
        body = [["LAMMPS smd/tlsph", "1 rank", _fmt(lam["loop_s"]), _fmt(lam["particle_steps_per_s"], "particle_steps_per_s"),
                 _fmt(lam.get("ns_per_pair_step")), "1.00"]]
        for t, v in sorted(lam.get("tlsph", {}).items()):
            r = next(r for r in ok if r["case"] == LAMMPS_CASE and str(r["threads"]) == t)
            body.append([f"tlsph {LAMMPS_CASE}", f"{t} thread(s)", _fmt(r["loop_s_median"]),
                         _fmt(v["particle_steps_per_s"], "particle_steps_per_s"), _fmt(r["ns_per_pair_step"]),
                         f"{v['ratio']:.2f}"])
        L += _md_table(["code", "parallel", f"loop s ({lam['steps']} steps)", "particle-steps/s", "ns/pair-step",
                        "rate / LAMMPS"], body, right_from=2)
        one = lam.get("tlsph", {}).get("1")
        if one:
            L += ["", f"**Measured ratio on the 24321-particle bar at one thread: tlsph / LAMMPS = "
                      f"{one['ratio']:.2f}** (rates in particle-steps per second, same particles and steps)."]
        L.append("")
    else:
        reason = lam.get("reason") if isinstance(lam, dict) else "not run"
        L += [f"Not measured: {reason}.", "",
              "Install LAMMPS with MACHDYN into a separate environment (never into tlsph's): "
              "`python -m venv /tmp/lmpvenv && /tmp/lmpvenv/bin/pip install 'lammps[mpi]'`, then "
              "`TLSPH_LAMMPS_PYTHON=/tmp/lmpvenv/bin/python tlsph bench`.", ""]
    # -- hardware floor
    L += ["## Hardware floor", ""]
    if hw:
        hb = []
        for t, h in sorted(hw.items()):
            if "error" in h:
                hb.append([t, "error", h["error"], "", ""])
                continue
            nominal = mi.get("nominal_gflops_per_core")
            hb.append([t, f"{h['copy_gb_s']:.1f}", f"{h['read_gb_s']:.1f}", f"{h['dgemm_gflops']:.1f}",
                       f"{nominal * int(t):.0f}" if nominal else "?"])
        L += ["Measured in a fresh process per thread count: copy bandwidth (numba parallel copy of a "
              f"{next(iter(hw.values())).get('array_mb', 400):.0f} MB array, read + write counted, best of 5), "
              "read bandwidth (a parallel sum), and the double-precision rate of a dense matrix product (OpenBLAS "
              f"dgemm, n = {next(iter(hw.values())).get('dgemm_n', 2048)}, as many BLAS threads), taken as the "
              "achievable peak. The nominal peak assumes two 8-wide FMA units per core"
              f" ({mi.get('nominal_flops_per_cycle', '?')} flops per cycle at {mi.get('cpu_mhz', '?')} MHz; the "
              "virtual CPU does not say).", ""]
        L += _md_table(["threads", "copy GB/s", "read GB/s", "dgemm GFLOP/s", "nominal GFLOP/s"], hb)
        L += ["", "Per step, the bytes the kernels stream and the flops they do are counted from the loops "
              "(`tlsph.bench.kernel_costs`: per pair, nbr 4 B + w 24 B read by `deformation_gradient` and by "
              "`stress_forces`, nbr + code + dX + kw + dwr 45 B by `stabilisation_forces`, about 100 flops; per "
              "particle about 2.2 kB and 250 flops over the material update, the corrected stress and the "
              "integrator; neighbours' data counted once, as if cached; approximate, +-30 %). The floor of a "
              "step is max(bytes / copy bandwidth, flops / dgemm rate); `x floor` is the measured step over it. The "
              "bandwidth is that of main memory: a kernel whose arrays stay in cache (the per-particle arrays of "
              "the smaller bars) can run below its floor (`x floor` < 1).", ""]
        fb = []
        for r in ok:
            if "floor_s" not in r:
                continue
            bound = "memory" if r["floor_mem_s"] >= r["floor_flop_s"] else "flops"
            fb.append([r["case"], str(r["threads"]), f"{r['bytes_per_step'] / 1e6:.1f}",
                       f"{r['flops_per_step'] / 1e6:.1f}", _fmt(r["step_s_median"] * 1e3),
                       _fmt(r["floor_mem_s"] * 1e3), _fmt(r["floor_flop_s"] * 1e3), bound, f"{r['x_floor']:.1f}"])
        L += _md_table(["case", "threads", "MB/step", "MFLOP/step", "step ms", "memory floor ms", "flop floor ms",
                        "bound", "x floor"], fb)
        L.append("")
    else:
        L += ["Not measured in this session.", ""]
    # -- profile
    L += ["## Where a step's time goes", ""]
    profs = [p for p in result.get("profiles") or [] if "error" not in p]
    if profs:
        L += ["The steps of `tlsph.integrate.run` itself, timed by an observer (`tlsph.bench.StepProfiler`, the "
              "integrator's timer hook): it is called after each kernel of the model and of the integrator and after "
              "each observer, and books the wall time since the previous call, so the interpreter between two calls "
              "(argument checks and unboxing of the compiled functions, the loop's bookkeeping) is counted with the "
              "call that follows it and the parts add up to the step; medians over the profiled steps. The step of "
              "`integrate.run` without the timer, in the same process, is given for comparison.", ""]
        for p in profs:
            hwp = hw.get(str(p["threads"]), {})
            step = p["step_s"]
            items = sorted(p["kernels"].items(), key=lambda kv: -kv[1]["median_s"])
            pb = []
            for k, v in items:
                floor = None
                if hwp and "error" not in hwp and v.get("bytes") is not None:
                    floor = max(v["bytes"] / (hwp["copy_gb_s"] * 1e9), v["flops"] / (hwp["dgemm_gflops"] * 1e9))
                pb.append([f"`{k}`", f"{v['median_s'] * 1e3:.3f}", f"{100 * v['median_s'] / step:.1f}",
                           f"{floor * 1e3:.3f}" if floor else "-",
                           f"{v['median_s'] / floor:.1f}" if floor else "-"])
            if p.get("python_overhead_s") is not None:
                pb.append(["Python overhead", f"{p['python_overhead_s'] * 1e3:.3f}",
                           f"{100 * p['python_overhead_s'] / step:.1f}", "-", "-"])
            pb.append(["**step**", f"**{step * 1e3:.3f}**", "100", "", ""])
            oc = p.get("others_cores")
            L += [f"### {p['case']}, {p['threads']} thread(s): {p['particles']:,} particles, {p['pairs']:,} pairs, "
                  f"{p['steps']} steps", "",
                  f"Step {step * 1e3:.2f} ms instrumented, {p.get('integrate_run_step_s', step) * 1e3:.2f} ms in "
                  "`integrate.run`" + (f"; other processes kept {oc:.2f} cores busy meanwhile" if oc is not None
                                       else "") + ".", ""]
            L += _md_table(["kernel", "ms", "% of step", "floor ms", "x floor"], pb)
            top = _three_largest(p)
            L += ["", "Three largest: " + ", ".join(f"{k} ({100 * s / step:.0f} %)" for k, s in top) + ".", ""]
    else:
        L += ["Not measured in this session.", ""]
    # -- scaling
    L += ["## Scaling (1D bar and FE bar)", ""]
    sb = []
    for t in meta.get("threads", [1, 2]):
        for method, prefix in (("sph", "sph-1d-"), ("fe", "fe-")):
            rs = sorted([r for r in ok if r["case"].startswith(prefix) and r["threads"] == t],
                        key=lambda r: r["particles"])
            prev = None
            for r in rs:
                n = r["particles"]
                work = r["pairs"] if r["pairs"] else n
                s_setup = s_step = s_nlogn = None
                if prev is not None:
                    pn, pw = prev["particles"], prev["pairs"] if prev["pairs"] else prev["particles"]
                    s_setup = _slope(pn, prev["setup_s"], n, r["setup_s"])
                    s_step = _slope(pw, prev["step_s_median"], work, r["step_s_median"])
                    s_nlogn = _slope(pn, pn * math.log(pn), n, n * math.log(n))
                sb.append([r["case"], str(t), f"{n:,}", f"{r['pairs']:,}", _fmt(r["setup_s"]),
                           f"{r['setup_s'] / (n * math.log2(n)) * 1e9:.1f}",
                           _fmt(r["step_s_median"] * 1e3), f"{r['ns_per_particle_step']:.1f}",
                           _fmt(r.get("ns_per_pair_step")),
                           f"{r['history_s_per_step'] / r['step_s_median'] * 100:.0f}",
                           f"{s_setup:.2f} (N log N: {s_nlogn:.2f})" if s_setup is not None else "",
                           f"{s_step:.2f}" if s_step is not None else ""])
                prev = r
    verdicts = []
    for t in meta.get("threads", [1, 2]):
        for prefix, what in (("sph-1d-", "SPH 1D"), ("fe-", "FE")):
            rs = sorted([r for r in ok if r["case"].startswith(prefix) and r["threads"] == t],
                        key=lambda r: r["particles"])
            if len(rs) < 2:
                continue
            a, b = rs[-2], rs[-1]
            na, nb_ = a["particles"], b["particles"]
            wa, wb = (a["pairs"] or na), (b["pairs"] or nb_)
            s_setup = _slope(na, a["setup_s"], nb_, b["setup_s"])
            s_nlogn = _slope(na, na * math.log(na), nb_, nb_ * math.log(nb_))
            s_step = _slope(wa, a["step_s_median"], wb, b["step_s_median"])
            if s_setup is None or s_step is None:
                continue
            verdicts.append(
                f"* {what}, {t} thread(s), N = {na:,} to {nb_:,}: set-up grows as N^{s_setup:.2f} (N log N: "
                f"N^{s_nlogn:.2f}), {'consistent with' if s_setup <= s_nlogn + 0.15 else 'faster than'} O(N log N); "
                f"a step grows as (work)^{s_step:.2f}, "
                + ("O(pairs)" if 0.85 <= s_step <= 1.15 else "sub-linear (fixed costs still visible)" if s_step < 0.85
                   else "super-linear (caches: the working set outgrows them)")
                + f"; {a['ns_per_particle_step']:.0f} then {b['ns_per_particle_step']:.0f} ns per particle-step.")
    if sb:
        L += ["Exponents between consecutive sizes: set-up time against N (with the exponent N log N would give "
              "over the same interval) and step time against the work per step (pairs for SPH, nodes for FE; 1 "
              "means O(pairs)). `history %` is the share of a step spent recording the history (axis profile and "
              "its measures; in 1D the axis is the whole bar).", ""]
        L += _md_table(["case", "threads", "N", "pairs", "setup s", "setup ns / (N log2 N)", "step ms",
                        "ns / particle-step", "ns / pair-step", "history %", "setup exponent", "step exponent"], sb)
        L.append("")
        if verdicts:
            L += ["Between the two largest sizes (at the smallest, fixed per-call costs dominate):", ""] + verdicts
            L.append("")
    bad = [r for r in rows if "error" in r]
    if bad:
        L += ["## Failed cases", ""] + [f"* {r['case']} ({r['threads']} thread(s)): {r['error']}" for r in bad] + [""]
    return "\n".join(L)


def _write_atomic(path: str | Path, text: str) -> None:
    p = Path(path)
    if p.parent and not p.parent.exists():
        p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + f".tmp-{os.getpid()}")
    tmp.write_text(text)
    tmp.replace(p)


def main(quick: bool = False, json_path: str | None = None, threads: str | None = None,
         markdown: str | None = None, from_json: str | None = None) -> int:
    """``tlsph bench``: run the suite (or read ``from_json``), print the table, write JSON and/or Markdown."""

    if from_json is not None:
        try:
            result = json.loads(Path(from_json).read_text())
            result["rows"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise InputError("--from-json", from_json, f"must be a JSON file written by `tlsph bench --json` ({e})")
    else:
        for opt, p in (("--json", json_path), ("--markdown", markdown)):
            if p is not None and Path(p).is_dir():
                raise InputError(opt, p, "is a folder; give a file name")
        result = run_suite(quick=quick, threads=parse_threads(threads))
    if json_path is not None and from_json is None:
        result["meta"]["json"] = str(json_path)
    elif from_json is not None:
        result["meta"].setdefault("json", str(from_json))
    print_table(result)
    if json_path is not None and from_json is None:
        _write_atomic(json_path, json.dumps(result, indent=1) + "\n")
    if markdown is not None:
        _write_atomic(markdown, render_markdown(result))
    return 1 if any("error" in r for r in result["rows"]) else 0


if __name__ == "__main__":
    # the suite's child processes (``python -m tlsph.bench --child JOB``); the command itself is `tlsph bench`
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        sys.exit(_child_entry(sys.argv[2:]))
    sys.exit("usage: python -m tlsph.bench --child JOB (the benchmark command is `tlsph bench`)")
