"""Run a config with its solver and write the result folder: the one entry point of the CLI and the Python API.

>>> from tlsph.runner import run
>>> res = run("sph-1d-201", {"material.model": "elastic"}, out="runs/elastic-201")
>>> res.summary["energy_error"]
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import h5py
import numba
import numpy as np

from tlsph import __version__, integrate, measures as ms, vtk
from tlsph.build import Problem, build
from tlsph.config import Config, Derived, derive, load_config
from tlsph.errors import InputError
from tlsph.fe.solver import FEModel
from tlsph.integrate import CentralDifference, State
from tlsph.observers import History, Profiles, Progress, Snapshots, history_measures
from tlsph.results import (Profile, Result, SCHEMA_VERSION, clear_summary, git_commit, load_result, read_summary,
                           versions, write_result)
from tlsph.sph.neighbours import BYTES_PER_PAIR, estimate_pairs
from tlsph.sph.solver import SPHModel


def make_model(p: Problem):
    """The solver model of a problem (SPH or FE), built from its plain parameters."""
    if p.method == "sph":
        return SPHModel(p.bar, p.material, p.solver, p.load.velocity)
    return FEModel(p.bar, p.material, p.solver, p.load.velocity)


def model_for(cfg: Config):
    """The solver model of a config (tests, examples, diagnostics)."""
    return make_model(build(cfg))


@dataclass
class Simulation:
    """A run in memory: the problem, the model, the integrator, the state and the observers."""

    problem: Problem
    model: Any
    integ: CentralDifference
    state: State
    observers: list


def start(cfg: Config, progress: Callable[[float, int], None] | None = None) -> Simulation:
    """Build the model, the integrator, the initial state and the bar's observers of a config."""
    p = build(cfg)
    model = make_model(p)
    integ = CentralDifference(model, model.boundary(p.load.ramp_time), p.solver.cfl)
    state = integ.init()
    return Simulation(p, model, integ, state, observers_for(p, model, progress))


def observers_for(p: Problem, model, progress: Callable[[float, int], None] | None = None) -> list:
    """History (first: it stops a run whose energies are not finite), profiles, snapshots (2D/3D with VTK on),
    progress (last)."""
    d = p.derived
    obs: list = [History(model, p.bar.section, d.t_c, p.output.history_stride, history_measures(d.M, d.dp)),
                 Profiles(model)]
    if p.output.vtk and hasattr(model, "snapshot"):
        obs.append(Snapshots(model))
    if progress is not None:
        obs.append(Progress(progress, d.t_c))
    return obs


def check_memory(cfg: Config, d: Derived | None = None) -> None:
    """Refuse, with a clear message, a problem whose neighbour list would not fit in the available memory."""
    d = d or derive(cfg)
    g = cfg.geometry
    if cfg.solver.method == "sph":
        n = d.n_particles
        need = estimate_pairs(n, g.dimension, d.lam) * (BYTES_PER_PAIR + 48) + n * 600
    else:
        need = d.n_particles * 600
    avail = _available_memory()
    if avail is not None and need > 0.8 * avail:
        raise InputError(
            "geometry.n_x", g.n_x,
            f"the problem needs about {need / 2**30:.1f} GiB but {avail / 2**30:.1f} GiB are available; "
            "use fewer particles (geometry.n_x, geometry.n_t) or a smaller solver.lambda / solver.h",
        )


def _available_memory() -> int | None:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def prepare_out(out: str | Path) -> Path:
    """Create the output folder and check that it is writable."""
    p = Path(out)
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe = p / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise InputError("--out", str(p), f"output folder is not writable ({e.strerror or e})") from None
    return p


def simulate(cfg: Config, progress: Callable[[float, int], None] | None = None) -> tuple[Result, Simulation]:
    """Run a config in memory; returns the :class:`Result` (not written) and the :class:`Simulation`."""
    t0 = time.perf_counter()
    sim = start(cfg, progress)
    setup_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    info = integrate.run(sim.integ, sim.state, sim.problem.schedule, sim.observers)
    wall_s = time.perf_counter() - t1
    return result_of(cfg, sim, info, setup_s, wall_s), sim


def result_of(cfg: Config, sim: Simulation, info: integrate.RunInfo, setup_s: float, wall_s: float) -> Result:
    """The :class:`Result` of a simulation from its observers' data."""
    t_c = sim.problem.t_c
    hist = next(o for o in sim.observers if isinstance(o, History))
    prof = next(o for o in sim.observers if isinstance(o, Profiles))
    snaps = next((o.items for o in sim.observers if isinstance(o, Snapshots)), [])
    profiles = [Profile(t, t / t_c, ax) for t, ax in prof.items]
    history = hist.history()
    summary = make_summary(cfg, sim.problem.derived, sim.model, info, history, profiles, setup_s, wall_s)
    return Result(cfg, summary, history, profiles, snapshots=list(snaps))


def make_summary(cfg: Config, d: Derived, model, info: integrate.RunInfo, h: dict[str, np.ndarray],
                 profiles: list[Profile], setup_s: float, wall_s: float) -> dict[str, Any]:
    sph = cfg.solver.method == "sph"
    s: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "status": info.status}
    s.update(versions())
    s["commit"] = git_commit()
    s["config_hash"] = cfg.hash
    s["method"] = cfg.solver.method
    s["case"] = cfg.case
    s.update(model.counts)
    s.update({"dp": d.dp, "h": d.h if sph else None, "lambda": d.lam if sph else None, "c_e": d.c_e, "v": d.v,
              "report_time": cfg.output.report_time, "nonlocal_length": d.nonlocal_length})
    rep = next((p for p in profiles if abs(p.time_c - cfg.output.report_time) < 1e-9), None)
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
        k = int(np.argmin(np.abs(h["time_c"] - cfg.output.report_time)))
        s["dissipated_damage"] = float(h["dissipated_damage"][k])
        s["dissipated_numerical"] = float(h["dissipated_viscosity"][k] + h["stabilisation_work"][k])
        s["external_work"] = float(h["external_work"][k])
        s["dissipated_viscosity"] = float(h["dissipated_viscosity"][k])
        s["stabilisation_work"] = float(h["stabilisation_work"][k])
        if "dissipated_damage_Y" in h:
            s["dissipated_damage_Y"] = float(h["dissipated_damage_Y"][k])
        s.update({c: w[c] for c in ("count_1pct", "count_half", "count_full")})
    if len(h.get("external_work", [])):
        wmax = float(np.max(np.abs(h["external_work"])))
        s["energy_error"] = float(np.max(np.abs(h["balance_error"])) / wmax) if wmax > 0 else 0.0
    else:
        s["energy_error"] = None
    s["steps"] = info.steps
    s["wall_s"] = round(wall_s + setup_s, 4)
    s["setup_s"] = round(setup_s, 4)
    s["error"] = info.error
    s["units"] = "mm, tonne, s, N, MPa, mJ; energies in mJ per mm^2 of cross-section"
    return s


SERIAL_BELOW_PAIRS = 100_000  # per-step pair (or element) count below which one numba thread is faster


def work_size(cfg: Config, d: Derived | None = None) -> int:
    """Pair interactions (SPH) or elements (FE) per step, estimated from the config."""
    if cfg.solver.method == "fe":
        return cfg.geometry.n_x
    d = d or derive(cfg)
    return estimate_pairs(d.n_particles, cfg.geometry.dimension, d.lam)


@contextlib.contextmanager
def threads(n: int | None, cfg: Config | None = None, d: Derived | None = None):
    """Run with ``n`` numba threads, restored afterwards; ``n = None`` picks one thread for small problems.

    A small run does ~10 microseconds of work per compiled kernel call; a parallel launch costs more than that
    and, on a loaded machine, can stall for ~0.5 ms (an 800-element FE run: 2-6 s on two threads, 0.25 s on one).
    """
    old = numba.get_num_threads()
    if n is None and cfg is not None and work_size(cfg, d) < SERIAL_BELOW_PAIRS:
        n = 1
    if n is not None:
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)


def _stored_output(out: Path) -> dict | None:
    """The ``[output]`` section of the config stored in ``out/result.h5`` (None if unreadable)."""
    try:
        with h5py.File(Path(out) / "result.h5", "r") as f:
            return json.loads(f["config"].attrs["json"]).get("output")
    except (OSError, KeyError, ValueError):
        return None


def is_complete(out: str | Path, cfg: Config) -> bool:
    """True when ``out`` holds a complete result of ``cfg`` from this tlsph version: the same config hash (the
    physics) and the same output settings (the hash leaves them out, but they decide what the folder holds)."""
    s = read_summary(out)
    return (s is not None and s.get("status") == "complete" and s.get("config_hash") == cfg.hash
            and s.get("tlsph_version") == __version__ and (Path(out) / "result.h5").is_file()
            and _stored_output(Path(out)) == cfg.as_dict()["output"])


def run_cached(spec, overrides=None, out: str | Path | None = None, progress=None) -> Result:
    """Like :func:`run`, but read the folder back instead when it already holds this run (:func:`is_complete`).

    This is what makes an interrupted ``tlsph reproduce`` resume. The check covers the config and the tlsph
    version, not uncommitted code changes: delete the folder after changing a solver.
    """
    cfg = load_config(spec, overrides)
    out = Path(out or default_out(cfg))
    if is_complete(out, cfg):
        try:
            return load_result(out)
        except (OSError, KeyError, ValueError):
            pass
    return run(cfg, out=out, progress=progress)


def default_out(cfg: Config) -> Path:
    return Path("runs") / (cfg.case or f"run-{cfg.hash}")


def run(
    spec: str | Path | dict | Config,
    overrides: list[str] | dict | None = None,
    out: str | Path | None = None,
    progress: Callable[[float, int], None] | None = None,
    write: bool = True,
    n_threads: int | None = None,
) -> Result:
    """Load, validate, run and (by default) write a run; returns its :class:`Result`.

    The folder is ``out`` or ``runs/<case>``. Its summary.json is removed when the run starts and written last,
    with ``status`` complete, interrupted or failed. ``n_threads``: numba threads (None: one for small problems,
    see :func:`threads`, else all).
    """
    cfg = load_config(spec, overrides)
    d = derive(cfg)
    check_memory(cfg, d)
    out_dir = prepare_out(out or default_out(cfg)) if write else None
    if out_dir is not None:
        clear_summary(out_dir)
    with threads(n_threads, cfg, d):
        res, _ = simulate(cfg, progress)
    if out_dir is not None:
        if res.snapshots and cfg.output.vtk:
            vtk.write_vtkhdf(out_dir / "particles.vtkhdf", res.snapshots, cfg)
        write_result(out_dir, res)  # summary.json last: it marks the folder complete
    return res
