"""The hardware floor of a step, from the costs the parts of a run state themselves.

The bench holds no byte or flop counts of its own: every timed part of a step says what it streams and computes,
the model (``model.costs()``: :meth:`tlsph.sph.solver.SPHModel.costs`, :meth:`tlsph.fe.solver.FEModel.costs`),
the integrator (``integ.costs()``) and the history observer (``History.costs``). The floor of a part is
max(bytes / copy bandwidth, flops / dgemm rate), the rates measured on the same machine
(:func:`tlsph.bench.machine.measure_hardware`).

Pairs are directed neighbour entries (i sees j and j sees i: two), images included, whatever a kernel's loop
visits: ns per pair-step and bytes per pair stay comparable when a loop visits each pair once.
"""

from __future__ import annotations

from tlsph.problem.observers import History


def directed_pairs(counts: dict) -> int:
    """Directed neighbour entries of a model's ``counts`` (``n_directed_pairs`` where a model gives it, else
    ``n_pairs``, which counts directed entries)."""
    return int(counts.get("n_directed_pairs", counts["n_pairs"]))


def step_costs(sim) -> dict[str, tuple[float, float]]:
    """(bytes, flops) of each timed part of one step of a :class:`tlsph.driver.runner.Simulation`, named as in the
    profile: the model's kernels (``model.costs()``), the integrator's (``integ.costs()``) and the history
    observer's row (``History.costs``)."""
    c = dict(sim.model.costs())
    c.update(sim.integ.costs())
    hist = next(o for o in sim.observers if isinstance(o, History))
    c[hist.name] = hist.costs(sim.model.n, sim.model.n_axis)
    return c


def floor_s(nbytes: float, flops: float, hw: dict) -> tuple[float, float]:
    """(memory floor, flop floor) in s of ``nbytes`` streamed and ``flops`` done on hardware ``hw``."""
    return nbytes / (hw["copy_gb_s"] * 1e9), flops / (hw["dgemm_gflops"] * 1e9)


def add_floors(rows: list[dict], hardware: dict) -> None:
    """Add the hardware floor of a step to each row measured at a thread count with measured hardware."""
    for r in rows:
        hw = hardware.get(str(r.get("threads")))
        if "error" in r or not hw or "error" in hw:
            continue
        mem, flop = floor_s(r["bytes_per_step"], r["flops_per_step"], hw)
        r["floor_mem_s"], r["floor_flop_s"] = mem, flop
        r["floor_s"] = max(mem, flop)
        r["x_floor"] = r["step_s_median"] / r["floor_s"]
