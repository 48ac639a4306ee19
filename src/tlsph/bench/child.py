"""The child processes of ``tlsph bench``: every job (one case at one thread count, one profile, one whole run,
the hardware rates, a cold compile) runs in a fresh interpreter (``python -m tlsph.bench --child JOB``), so that
its peak memory and its thread count are its own. numpy's BLAS is held at one thread there
(``OPENBLAS_NUM_THREADS=1``; the hardware job's dgemm gets the row's count) and numba gets ``NUMBA_NUM_THREADS``
= the row's thread count. The child prints its result as one JSON line after :data:`RESULT_MARK`.

In a case child:

* ``jit_s``: wall time of the first call of every compiled kernel of a run: a tiny model of the same method and
  dimension is built and integrated for 3 steps. numba caches compiled kernels on disk (``cache=True``), so this is
  the load time of the cache when it is warm and the compile time when it is cold; each row records the cache hits
  and misses (``jit_cache_hits``, ``jit_cache_misses``), and the full suite also measures a cold compile with an
  empty cache (``jit_cold_s`` of the result).
* ``setup_s``: building the model, after the kernels are compiled: the lattice, the neighbour list, the kernel
  gradients, the correction matrices and their inverses, the stabilisation weights, the state arrays (FE: the mesh
  and its arrays).
* ``loop_s_*``: the time loop (:func:`tlsph.bench.timing.timed_loop`), stopped after ``steps`` steps, timed from
  the initial state (``integ.init()``, which evaluates the initial forces, is not timed) to the return,
  ``repeats`` times, each from a fresh initial state. ``particle_steps_per_s`` = particles x steps / median loop
  time, particles = free + driven (every integrated point; FE: nodes); ``ns_per_pair_step`` = median loop time /
  (steps x pairs), pairs = directed neighbour entries (images included; :func:`tlsph.bench.costs.directed_pairs`).
* ``peak_rss_mb``: the peak resident memory of the child (VmHWM, reset after compilation through
  /proc/self/clear_refs) minus its resident memory after imports and compilation (VmRSS): set-up and loop together.
  ``bytes_per_pair``: the model's per-pair arrays (``model.info["pair_bytes"]``) per directed pair.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

from tlsph import _numba
from tlsph.bench import machine, timing
from tlsph.bench.costs import directed_pairs, step_costs
from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.problem.methods import method_of

RESULT_MARK = "TLSPH_BENCH_RESULT "
SRC = Path(__file__).resolve().parents[2]  # the folder that holds the tlsph package


def _threads(job: dict) -> int:
    threads = int(job["threads"])
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    return threads


def _particles(model) -> int:
    """Particles or nodes of a model, free and driven (FE: every node)."""
    counts = model.counts
    return int(counts["n_free"] + counts["n_driven"])


def case_job(job: dict) -> dict:
    """One row: set-up, ``repeats`` time loops of ``steps`` steps, memory and the step's stated costs."""
    threads = _threads(job)
    cfg = load_config(job["spec"], job["overrides"])
    method, dim = cfg.solver.method, cfg.geometry.dimension
    jit_s = timing.warm_up(method, dim)
    hits, misses = timing.cache_stats()
    rss_base = machine.status_kb("VmRSS") or 0.0
    hwm_reset = machine.reset_hwm()
    runner.check_memory(cfg)
    t0 = time.perf_counter()
    sim = runner.start(cfg)
    setup_s = time.perf_counter() - t0
    rss_setup = machine.status_kb("VmRSS") or 0.0
    model = sim.model
    loops, steps = [], int(job["steps"])
    busy0 = machine.cpu_busy()
    for r in range(int(job["repeats"])):
        if r:
            timing.fresh(sim)
        loop_s, taken = timing.timed_loop(sim, steps)
        if taken != steps:
            raise RuntimeError(f"took {taken} steps, not {steps}")
        loops.append(loop_s)
    others = machine.others(busy0, machine.cpu_busy())
    dt_s = sim.state.t / steps
    history_s = timing.history_cost(sim)
    hwm = machine.status_kb("VmHWM") or 0.0
    counts, info = model.counts, model.info
    med = float(np.median(loops))
    particles = _particles(model)
    pairs = directed_pairs(counts)
    costs = step_costs(sim)
    d = sim.problem.derived
    row = {
        "case": job["name"], "method": method, "dimension": dim, "particles": particles,
        "n_free": int(counts["n_free"]), "n_driven": int(counts["n_driven"]), "n_ghost": int(counts["n_ghost"]),
        "pairs": pairs, "threads": threads, "steps": steps, "setup_s": setup_s, "jit_s": jit_s,
        "loop_s_median": med, "loop_s_min": float(min(loops)), "loop_s_max": float(max(loops)),
        "particle_steps_per_s": particles * steps / med,
        "ns_per_pair_step": med / (steps * pairs) * 1e9 if pairs else None,
        "peak_rss_mb": max(hwm - rss_base, 0.0) / 1024,
        "bytes_per_pair": info["pair_bytes"] / pairs if pairs else None,
        # extra
        "spec": job["spec"], "overrides": job["overrides"], "note": job.get("note", ""),
        "repeats": len(loops), "loop_s_all": loops, "step_s_median": med / steps,
        "ns_per_particle_step": med / (steps * particles) * 1e9,
        "elements": info["elements"], "image_pairs": int(info["image_pairs"]), "lambda": info["lambda"],
        "history_s_per_step": history_s,
        "jit_cache_hits": hits, "jit_cache_misses": misses,
        "rss_base_mb": rss_base / 1024, "rss_after_setup_mb": (rss_setup - rss_base) / 1024,
        "peak_rss_reset": hwm_reset,
        "bytes_per_step": sum(b for b, _ in costs.values()), "flops_per_step": sum(f for _, f in costs.values()),
        "threading_layer": _numba.THREADING_LAYER, "numba_threads": numba.get_num_threads(),
        "others_cores": others,
        "dt_s": dt_s, "dp_mm": d.dp, "c_e_mm_s": d.c_e,
    }
    keys = method_of(method).stabilisation
    if keys:
        row["stabilisation"] = {k: getattr(cfg.solver, k) for k in keys}
    if info.get("pair_arrays"):  # {array: bytes per pair entry}, where the model names them
        row["pair_arrays"] = dict(info["pair_arrays"])
    return row


def profile_job(job: dict) -> dict:
    """One step split per timed part (:class:`tlsph.bench.timing.StepProfiler`), with each part's stated costs."""
    threads = _threads(job)
    cfg = load_config(job["spec"], job["overrides"])
    timing.warm_up(cfg.solver.method, cfg.geometry.dimension)
    sim = runner.start(cfg)
    steps = int(job["steps"])
    loop_s, _ = timing.timed_loop(sim, steps)  # the step as the integrator takes it, no timer
    timing.fresh(sim)
    busy0 = machine.cpu_busy()
    prof = timing.StepProfiler()
    timing.timed_loop(sim, steps, prof)
    others = machine.others(busy0, machine.cpu_busy())
    timing.fresh(sim)
    loop2_s, _ = timing.timed_loop(sim, steps)
    done = prof.complete_steps()
    names = sorted({k for st in done for k in st})
    times = {k: [st.get(k, 0.0) for st in done] for k in names}
    totals = [sum(st.values()) for st in done]
    costs = step_costs(sim)
    kernels = {k: {"median_s": float(np.median(v)), "min_s": float(np.min(v)),
                   "bytes": costs.get(k, (None, None))[0], "flops": costs.get(k, (None, None))[1]}
               for k, v in times.items()}
    model = sim.model
    return {"case": job["name"], "threads": threads, "steps": steps, "particles": int(model.n),
            "pairs": directed_pairs(model.counts),
            "step_s": float(np.median(totals)), "step_s_min": float(np.min(totals)),
            "integrate_run_step_s": min(loop_s, loop2_s) / steps,
            "kernels_s": sum(k["median_s"] for k in kernels.values()),
            "python_overhead_s": None, "kernels": kernels, "others_cores": others}


def solution_job(job: dict) -> dict:
    """The whole run of a case (to the end of its schedule, with its output times and observers), ``repeats``
    times from a fresh initial state: its time to solution after set-up and compilation."""
    threads = _threads(job)
    cfg = load_config(job["spec"], job["overrides"])
    method = cfg.solver.method
    jit_s = timing.warm_up(method, cfg.geometry.dimension)
    t0 = time.perf_counter()
    sim = runner.start(cfg)
    setup_s = time.perf_counter() - t0
    loops, steps = [], None
    busy0 = machine.cpu_busy()
    for r in range(int(job["repeats"])):
        if r:
            timing.fresh(sim)
        loop_s, taken = timing.timed_run(sim)
        if steps is not None and taken != steps:
            raise RuntimeError(f"repeat {r + 1} took {taken} steps, the first {steps}")
        steps = taken
        loops.append(loop_s)
    others = machine.others(busy0, machine.cpu_busy())
    d = sim.problem.derived
    med = float(np.median(loops))
    return {"case": job["name"], "spec": job["spec"], "overrides": job["overrides"], "threads": threads,
            "method": method, "particles": _particles(sim.model), "pairs": directed_pairs(sim.model.counts),
            "steps": int(steps or 0), "t_end_s": float(sim.state.t), "end_s": float(sim.problem.schedule.end),
            "t_c_s": float(d.t_c), "dt_mean_s": float(sim.state.t) / max(int(steps or 0), 1), "dp_mm": d.dp,
            "c_e_mm_s": d.c_e, "setup_s": setup_s, "jit_s": jit_s, "repeats": len(loops), "loop_s_median": med,
            "loop_s_min": float(min(loops)), "loop_s_max": float(max(loops)), "loop_s_all": loops,
            "others_cores": others, "numba_threads": numba.get_num_threads()}


def jit_cold_job(job: dict) -> dict:
    """First call of a run's kernels with an empty numba cache (the parent points NUMBA_CACHE_DIR at a new folder)."""
    s = timing.warm_up(job["method"], int(job["dimension"]))
    hits, misses = timing.cache_stats()
    return {"method": job["method"], "dimension": int(job["dimension"]), "jit_cold_s": s, "compiled": misses,
            "cache_hits": hits}


MODES = {"case": case_job, "profile": profile_job, "solution": solution_job, "hardware": machine.measure_hardware,
         "jit_cold": jit_cold_job}


def entry(argv: list[str]) -> int:
    """``python -m tlsph.bench --child JOB``: run one job, print its result after :data:`RESULT_MARK`."""
    job = json.loads(argv[0])
    out = MODES[job["mode"]](job)
    sys.stdout.write("\n" + RESULT_MARK + json.dumps(out) + "\n")
    sys.stdout.flush()
    return 0


def spawn(job: dict, threads: int, timeout: float = 1200.0, env_extra: dict | None = None) -> dict:
    """Run one job in a fresh interpreter; its result, or {"error": ...}."""
    env = dict(os.environ)
    env.update({"OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": str(threads),
                "PYTHONUNBUFFERED": "1"})
    env.update(env_extra or {})
    env["PYTHONPATH"] = str(SRC) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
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
