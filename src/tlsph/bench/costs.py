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

# the timed parts of an SPH step that loop over the neighbour list (their per-particle work, the neighbour record
# of the stabilisation, included); every other part of a step (the material update, the corrected stress, the
# integrator's kicks and drift, the works, the history and the observers) is a particle pass
PAIR_PASSES = ("xsph_velocity", "deformation_gradient", "stress_forces", "stabilisation_forces")


def directed_pairs(counts: dict) -> int:
    """Directed neighbour entries of a model's ``counts`` (``n_directed_pairs`` where a model gives it, else
    ``n_pairs``, which counts directed entries)."""
    return int(counts.get("n_directed_pairs", counts["n_pairs"]))


def step_costs(sim) -> dict[str, tuple[float, float]]:
    """(bytes, flops) of each timed part of one step of a :class:`tlsph.driver.runner.Simulation`, named as in the
    profile: the model's kernels (``model.costs()``), the integrator's (``integ.costs()``) and the history
    observer's row (``History.costs``) per step: a row every ``stride`` steps (the bars record every step, a body
    every ``output.history_stride``)."""
    c = dict(sim.model.costs())
    c.update(sim.integ.costs())
    hist = next(o for o in sim.observers if isinstance(o, History))
    stride = max(int(getattr(hist, "stride", 1) or 1), 1)
    nbytes, flops = hist.costs(sim.model.n, sim.model.n_axis)
    c[hist.name] = (nbytes / stride, flops / stride)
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


def pass_split(profile: dict) -> dict | None:
    """A profile's step split into its pair passes (:data:`PAIR_PASSES`) and its particle passes (the rest of the
    step): their seconds per step, ns per pair-step of the pair passes (per directed pair) and ns per particle-step
    of the particle passes; None for a profile without pairs (FE) or without kernels."""
    kernels = profile.get("kernels") or {}
    pairs, particles = profile.get("pairs") or 0, profile.get("particles") or 0
    if not kernels or pairs <= 0 or particles <= 0:
        return None
    pair_s = sum(v["median_s"] for k, v in kernels.items() if k in PAIR_PASSES)
    # medians of each part, as the profile's table lists them (Python overhead, where booked apart, included)
    particle_s = (sum(v["median_s"] for k, v in kernels.items() if k not in PAIR_PASSES)
                  + (profile.get("python_overhead_s") or 0.0))
    step = profile["step_s"]
    return {"pair_passes_s": pair_s, "particle_passes_s": particle_s,
            "pair_passes_ns_per_pair_step": pair_s / pairs * 1e9,
            "particle_passes_ns_per_particle_step": particle_s / particles * 1e9,
            "step_ns_per_pair_step": step / pairs * 1e9, "pairs_per_particle": pairs / particles}
