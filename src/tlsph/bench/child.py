"""The child processes of ``tlsph bench``: every job (one case at one thread count, one profile, one whole run,
the hardware rates, a cold compile) runs in a fresh interpreter (``python -m tlsph.bench --child JOB``), so that
its peak memory and its thread count are its own. numpy's BLAS is held at one thread there
(``OPENBLAS_NUM_THREADS=1``; the hardware job's dgemm gets the row's count) and numba gets ``NUMBA_NUM_THREADS``
= the row's thread count. The child prints its result as one JSON line after :data:`RESULT_MARK`.

In a case child:

* ``jit_s``: wall time of the first call of every compiled kernel of a run: a tiny model of the same method and
  dimension is built and integrated for 3 steps (a body case: the case itself made coarse by the case's ``warm``
  overrides, so that its element, conditions, probes and regularisation are called). numba caches compiled
  kernels on disk (``cache=True``), so this is the load time of the cache when it is warm and the compile time
  when it is cold; each row records the cache hits and misses (``jit_cache_hits``, ``jit_cache_misses``), and the
  full suite also measures a cold compile with an empty cache (``jit_cold_s`` of the result).
* ``setup_s``: building the model, after the kernels are compiled: the lattice, the neighbour list, the kernel
  gradients, the correction matrices and their inverses, the stabilisation weights, the state arrays (FE: the mesh
  and its arrays).
* ``loop_s_*``: the time loop (:func:`tlsph.bench.timing.timed_loop`), stopped after ``steps`` steps, timed from
  the initial state (``integ.init()``, which evaluates the initial forces, is not timed) to the return,
  ``repeats`` times, each from a fresh initial state. ``particle_steps_per_s`` = particles x steps / median loop
  time, particles = free + driven (every integrated point; FE: nodes); ``ns_per_pair_step`` = median loop time /
  (steps x pairs), pairs = directed neighbour entries (images included; :func:`tlsph.bench.costs.directed_pairs`).
  FE: ``element_steps_per_s`` = cells x steps / median loop time and ``ns_per_element_step`` its inverse in ns
  (``elements`` the cells, ``integration_points`` theirs); ``dimension`` is the body's where the case is a body.
* ``peak_rss_mb``: the peak resident memory of the child (VmHWM, reset after compilation through
  /proc/self/clear_refs) minus its resident memory after imports and compilation (VmRSS): set-up and loop together.
  ``bytes_per_pair``: the model's per-pair arrays (``model.info["pair_bytes"]``) per directed pair.

A profile child splits an SPH step into its pair and particle passes (:func:`tlsph.bench.costs.pass_split`); a
weights child times :func:`tlsph.physics.regularisation.body_weights` on a uniform grid of points
(:func:`weights_job`).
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
from tlsph.bench.costs import directed_pairs, pass_split, step_costs
from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.physics import regularisation as rg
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


def _warm_up(job: dict, cfg) -> float:
    """The first call of every kernel of the job's run: the job's ``warm`` overrides (a body case made coarse) on
    its own config, else the tiny model of its method and dimension."""
    if job.get("warm"):
        return timing.warm_up_config(job["spec"], {**job["overrides"], **job["warm"]})
    return timing.warm_up(cfg.solver.method, cfg.geometry.dimension)


def _dimension(sim, cfg) -> int:
    """The dimension of a run: its body's (a body case's ``geometry.dimension`` is the unused bar's), else the bar's."""
    body = sim.problem.body
    return int(body.body.dim) if body is not None else int(cfg.geometry.dimension)


def _discretisation(sim, cfg) -> dict:
    """What a row's model is made of beyond its counts: the FE element and its cells, the cell size of a body's
    mesh, the nonlocal weights where the average runs, the body's shape."""
    model = sim.model
    out: dict = {}
    element = getattr(model, "element", None)
    if element is not None:
        out["element"] = getattr(element, "name", None)
        if getattr(model, "nq", None) is not None:
            out["integration_points"] = int(model.nq)
    nl = getattr(model, "nonlocal_", None)
    if nl is not None and getattr(model, "weights", None) is not None:
        out["nonlocal_length_mm"] = float(nl.length)
        out["nonlocal_radius_mm"] = float(nl.radius)
        out["nonlocal_entries"] = int(len(model.weights.data))
    if sim.problem.body is not None:
        out["body"] = cfg.body.shape or cfg.body.kind
        size = (cfg.body.parameters or {}).get("size")
        if element is not None:  # a mesh's cells: the shape's size parameter and the mean cell's
            out["mesh_size_mm"] = float(size) if size is not None else None
            out["cell_size_mm"] = float(np.sqrt(np.mean(model.V)))  # sqrt of the mean cell area
    return out


def case_job(job: dict) -> dict:
    """One row: set-up, ``repeats`` time loops of ``steps`` steps, memory and the step's stated costs."""
    threads = _threads(job)
    cfg = load_config(job["spec"], job["overrides"])
    method = cfg.solver.method
    jit_s = _warm_up(job, cfg)
    hits, misses = timing.cache_stats()
    rss_base = machine.status_kb("VmRSS") or 0.0
    hwm_reset = machine.reset_hwm()
    runner.check_memory(cfg)
    t0 = time.perf_counter()
    sim = runner.start(cfg)
    setup_s = time.perf_counter() - t0
    rss_setup = machine.status_kb("VmRSS") or 0.0
    model = sim.model
    dim = _dimension(sim, cfg)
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
    cells = info["elements"]
    if cells:  # FE: the cells' rates (a cell is an element step's unit of work)
        row["element_steps_per_s"] = cells * steps / med
        row["ns_per_element_step"] = med / (steps * cells) * 1e9
    row.update(_discretisation(sim, cfg))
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
    _warm_up(job, cfg)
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
    out = {"case": job["name"], "threads": threads, "steps": steps, "particles": int(model.n),
           "pairs": directed_pairs(model.counts),
           "step_s": float(np.median(totals)), "step_s_min": float(np.min(totals)),
           "integrate_run_step_s": min(loop_s, loop2_s) / steps,
           "kernels_s": sum(k["median_s"] for k in kernels.values()),
           "python_overhead_s": None, "kernels": kernels, "others_cores": others,
           "method": cfg.solver.method, "dimension": _dimension(sim, cfg), "lambda": model.info["lambda"],
           "elements": model.info["elements"]}
    out.update(_discretisation(sim, cfg))
    split = pass_split(out)
    if split:
        out.update(split)
    return out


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
            "cache_hits": hits, "kernels": timing.compile_costs()}


def grid_points(nx: int, ny: int, dx: float) -> tuple[np.ndarray, np.ndarray]:
    """The centres of the nx x ny cells of a uniform grid of spacing ``dx`` [mm], as (n, 3) with z = 0, and their
    areas dx^2 [mm^2]: the integration points of a rectangle of one-point quad4 cells of size dx."""
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dx, indexing="ij")
    X = np.zeros((nx * ny, 3))
    X[:, 0], X[:, 1] = gx.ravel(), gy.ravel()
    return X, np.full(nx * ny, dx * dx)


def weights_job(job: dict) -> dict:
    """The build of the nonlocal weights (:func:`tlsph.physics.regularisation.body_weights`, the normalised form)
    over the ``nx`` x ``ny`` points of :func:`grid_points` at nonlocal length ``length``, ``repeats`` times after a
    first build on a small grid (compilation or cache loading): seconds per build, entries per point, the CSR's
    bytes and the peak memory of a build (VmHWM, reset before the timed builds, minus VmRSS before them)."""
    threads = _threads(job)
    nx, ny, dx = int(job["nx"]), int(job["ny"]), float(job["dx"])
    p = rg.NonlocalParams(float(job["length"]), job.get("weight", "gauss"), float(job.get("truncation", 3.0)))
    X, V = grid_points(nx, ny, dx)
    Xs, Vs = grid_points(20, 20, dx)
    rg.body_weights(Xs, Vs, p)
    rss_base = machine.status_kb("VmRSS") or 0.0
    hwm_reset = machine.reset_hwm()
    times = []
    busy0 = machine.cpu_busy()
    w = None
    for _ in range(int(job["repeats"])):
        w = None  # the previous build freed before the next is timed
        t0 = time.perf_counter()
        w = rg.body_weights(X, V, p)
        times.append(time.perf_counter() - t0)
    others = machine.others(busy0, machine.cpu_busy())
    hwm = machine.status_kb("VmHWM") or 0.0
    n = len(X)
    per_row = np.diff(w.indptr)
    centre = (nx // 2) * ny + ny // 2  # the row of the point nearest the grid's centre
    nnz = int(len(w.data))
    med = float(np.median(times))
    return {"name": job["name"], "threads": threads, "points": n, "nx": nx, "ny": ny, "dx_mm": dx,
            "length_mm": p.length, "weight": p.weight, "truncation": p.truncation, "radius_mm": p.radius,
            "treatment": "normalised", "entries": nnz, "entries_per_point": nnz / n,
            "entries_max": int(per_row.max()), "entries_interior": int(per_row[centre]),
            "entries_estimate": int(rg.body_entry_count(V, p.radius, 2)),
            "csr_mb": (w.indptr.nbytes + w.indices.nbytes + w.data.nbytes) / 1e6,
            "repeats": len(times), "build_s_median": med, "build_s_min": float(min(times)),
            "build_s_max": float(max(times)), "build_s_all": times, "ns_per_entry": med / nnz * 1e9,
            "peak_rss_mb": max(hwm - rss_base, 0.0) / 1024, "peak_rss_reset": hwm_reset, "others_cores": others,
            "chunk_entries": rg.CHUNK_ENTRIES}


MODES = {"case": case_job, "profile": profile_job, "solution": solution_job, "hardware": machine.measure_hardware,
         "jit_cold": jit_cold_job, "weights": weights_job}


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
