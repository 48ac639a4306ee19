"""How ``tlsph bench`` times a run: the time loop of :func:`tlsph.time.integrate.run` itself, as
:func:`tlsph.driver.runner.simulate` calls it (the run's observers: history every step with its measures), optionally
with :class:`StepProfiler` as the integrator's timer hook; fresh states between repeats; the first call of every
compiled kernel (warm-up) and numba's cache statistics.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time

import numba
import numpy as np

from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.problem.observers import History
from tlsph.time import integrate
from tlsph.time.integrate import Schedule

ELASTIC = {"material.model": "elastic"}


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


def bench_schedule(sim, steps: int) -> Schedule:
    """The run's own schedule without output times or end, stopped after ``steps`` steps."""
    return dataclasses.replace(sim.problem.schedule, end=math.inf, outputs=(), max_steps=steps)


def _run(sim, schedule: Schedule, profiler: StepProfiler | None = None) -> tuple[float, integrate.RunInfo]:
    sim.integ.timer = profiler
    if profiler is not None:
        profiler.start()
    t0 = time.perf_counter()
    info = integrate.run(sim.integ, sim.state, schedule, sim.observers)
    loop_s = time.perf_counter() - t0
    sim.integ.timer = None
    if info.status != "complete":
        raise RuntimeError(f"benchmark run {info.status}: {info.error}")
    return loop_s, info


def timed_loop(sim, steps: int, profiler: StepProfiler | None = None) -> tuple[float, int]:
    """Integrate ``steps`` steps from the simulation's state as :func:`tlsph.driver.runner.simulate` does (the run's
    observers: history every step with its measures), optionally with ``profiler`` as the timer hook;
    (loop seconds, steps taken)."""
    loop_s, info = _run(sim, bench_schedule(sim, steps), profiler)
    return loop_s, info.steps


def timed_run(sim) -> tuple[float, int]:
    """The whole run, to the end of the run's own schedule with its output times: the time loop of
    :func:`tlsph.driver.runner.simulate` (what ``tlsph run`` takes after the set-up); (loop seconds, steps taken)."""
    loop_s, info = _run(sim, sim.problem.schedule)
    return loop_s, info.steps


def fresh(sim) -> None:
    """A new initial state and fresh observers for the next repeat (the model is reused: it holds no state)."""
    sim.state = sim.integ.init()
    sim.observers = runner.observers_for(sim.problem, sim.model)


def history_cost(sim, calls: int = 10) -> float:
    """Median time of one history row (energies, momentum, the axis profile and its measures) on the last state."""
    hist = next(o for o in sim.observers if isinstance(o, History))
    ev = integrate.Event(None, True)
    ts = []
    for _ in range(calls):
        t0 = time.perf_counter()
        hist.observe(sim.integ, sim.state, ev)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


TINY = {  # (method, dimension): the smallest model of a method and dimension that calls every kernel of its run
    ("fe", 1): ("fe-201", {**ELASTIC, "geometry.n_x": 10}),
    ("sph", 1): ("sph-1d-201", {**ELASTIC, "geometry.n_x": 11}),
    ("sph", 2): ("sph-2d-101", {**ELASTIC, "geometry.n_x": 11, "geometry.n_t": 3}),
    ("sph", 3): ("sph-3d-101", {**ELASTIC, "geometry.n_x": 11, "geometry.n_t": 3}),
}


def _tiny_overrides(method: str, dim: int) -> tuple[str, dict]:
    return TINY.get((method, dim)) or TINY[(method, 1)]  # FE is 1D, whatever the dimension asked


def warm_up(method: str, dim: int) -> float:
    """Build a tiny model of this method and dimension and integrate 3 steps: every kernel of a run is called.
    Returns the wall time (the modules are imported already: compilation or cache loading, and the tiny run)."""
    return warm_up_config(*_tiny_overrides(method, dim))


def warm_up_config(spec: str, overrides: dict) -> float:
    """:func:`warm_up` on a given tiny config: a body case made coarse (its own conditions, probes, element and
    regularisation, so every kernel of its run is called; :attr:`tlsph.bench.suite.BenchCase.warm`)."""
    cfg = load_config(spec, overrides)
    t0 = time.perf_counter()
    timed_loop(runner.start(cfg), 3)
    return time.perf_counter() - t0


def _dispatchers():
    """Every compiled function (numba CPUDispatcher) of tlsph's modules loaded in this process, each once, with
    its dotted name."""
    seen: set[int] = set()
    for name, mod in list(sys.modules.items()):
        if not (name == "tlsph" or name.startswith("tlsph.")) or mod is None:
            continue
        for obj in vars(mod).values():
            if isinstance(obj, numba.core.registry.CPUDispatcher) and id(obj) not in seen:
                seen.add(id(obj))
                yield f"{obj.__module__}.{obj.__name__}", obj


def compile_costs() -> list[dict]:
    """What each compiled variant of tlsph's kernels cost to compile in this process, largest first: per compiled
    signature of every dispatcher, ``kernel`` (dotted name), ``variants`` (its compiled signatures), ``compile_s``
    (numba's own timer: the whole compilation, type inference, parfor passes and lowering, with the functions it
    inlines or calls compiled inside it) and ``llvm_s`` (the part LLVM took). A variant loaded from the on-disk
    cache has no timers and is left out: call it after a cold run (an empty NUMBA_CACHE_DIR)."""
    rows = []
    for name, disp in _dispatchers():
        for sig in disp.signatures:
            timers = (disp.get_metadata(sig) or {}).get("timers") or {}
            if "compiler_lock" in timers:
                rows.append({"kernel": name, "variants": len(disp.signatures),
                             "compile_s": float(timers["compiler_lock"]), "llvm_s": float(timers.get("llvm_lock", 0.0))})
    return sorted(rows, key=lambda r: -r["compile_s"])


def cache_stats() -> tuple[int, int]:
    """numba on-disk cache hits and misses (compilations) of the compiled functions of tlsph's modules loaded in
    this process."""
    hits = misses = 0
    for _, obj in _dispatchers():
        st = obj.stats
        hits += sum(st.cache_hits.values())
        misses += sum(st.cache_misses.values())
    return hits, misses
