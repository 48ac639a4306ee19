"""Run a config with its solver and write the result folder: the one entry point of the CLI and the Python API.

>>> from tlsph.runner import run
>>> res = run("sph-1d-201", {"material.model": "elastic"}, out="runs/elastic-201")
>>> res.summary["energy_error"]
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from tlsph import measures as ms
from tlsph.config import Config, derive, load_config
from tlsph.errors import InputError
from tlsph.results import Profile, Result, SCHEMA_VERSION, clear_summary, git_commit, versions, write_result


def build_model(cfg: Config):
    if cfg.solver.method == "sph":
        from tlsph.sph.solver import SPHModel

        return SPHModel(cfg)
    from tlsph.fe.solver import FEModel

    return FEModel(cfg)


def check_memory(cfg: Config) -> None:
    """Refuse, with a clear message, a problem whose neighbour list would not fit in the available memory."""
    from tlsph.sph.neighbours import BYTES_PER_PAIR, estimate_pairs

    d = derive(cfg)
    g = cfg.geometry
    if cfg.solver.method == "sph":
        n = (g.n_x + 2 * d.n_driven_layers) * g.n_t ** (g.dimension - 1)
        need = estimate_pairs(n, g.dimension, d.lam) * (BYTES_PER_PAIR + 48) + n * 600
    else:
        need = (g.n_x + 1) * 600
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


def history_measures(M: float, weight: float) -> Callable[[dict], dict]:
    def f(ax: dict) -> dict:
        w = ms.widths(ax["x"], ax["omega"])
        return {
            "centre_strain": ms.centre_value(ax["x"], ax["eps"]),
            "centre_stress": ms.centre_value(ax["x"], ax["sigma"]),
            "peak_damage": w["peak_damage"],
            "width_1pct": w["width_1pct"],
            "width_half": w["width_half"],
            "width_full": w["width_full"],
            "crack_opening": ms.crack_opening(ax["eps"], ax["sigma"], M, weight),
        }

    return f


def simulate(cfg: Config, progress: Callable[[float, int], None] | None = None) -> tuple[Result, Any]:
    """Run a config in memory; returns the :class:`Result` (not written) and the model."""
    from tlsph import integrate

    d = derive(cfg)
    t0 = time.perf_counter()
    model = build_model(cfg)
    setup_s = time.perf_counter() - t0
    o = cfg.output
    snap = model.snapshot if (o.vtk and hasattr(model, "snapshot")) else None
    out = integrate.run(model, d.t_c, o.end_time, o.times, cfg.solver.cfl, cfg.load.ramp_time, o.history_stride,
                        history_measures(d.M, d.dp), progress, snap)
    profiles = [Profile(t, t / d.t_c, ax) for t, ax in out.profiles]
    summary = make_summary(cfg, model, out, profiles, setup_s)
    return Result(cfg, summary, out.history, profiles, snapshots=out.snapshots), model


def make_summary(cfg: Config, model, out, profiles: list[Profile], setup_s: float) -> dict[str, Any]:
    d = derive(cfg)
    s: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "status": out.status}
    s.update(versions())
    s["commit"] = git_commit()
    s["config_hash"] = cfg.hash
    s["method"] = cfg.solver.method
    s["case"] = cfg.case
    s.update(model.counts)
    s.update({"dp": d.dp, "h": d.h if cfg.solver.method == "sph" else None,
              "lambda": d.lam if cfg.solver.method == "sph" else None, "c_e": d.c_e, "v": d.v,
              "report_time": cfg.output.report_time})
    rep = next((p for p in profiles if abs(p.time_c - cfg.output.report_time) < 1e-9), None)
    keys = ("peak_damage", "width_1pct", "width_half", "width_full", "crack_opening", "centre_strain",
            "centre_stress", "dissipated_damage", "dissipated_numerical")
    for k in keys:
        s[k] = None
    h = out.history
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
        s.update({c: w[c] for c in ("count_1pct", "count_half", "count_full")})
    if len(h.get("external_work", [])):
        wmax = float(np.max(np.abs(h["external_work"])))
        s["energy_error"] = float(np.max(np.abs(h["balance_error"])) / wmax) if wmax > 0 else 0.0
    else:
        s["energy_error"] = None
    s["steps"] = out.steps
    s["wall_s"] = round(out.wall_s + setup_s, 4)
    s["setup_s"] = round(setup_s, 4)
    s["error"] = out.error
    s["units"] = "mm, tonne, s, N, MPa, mJ; energies in mJ per mm^2 of cross-section"
    return s


SERIAL_BELOW_PAIRS = 100_000  # per-step pair (or element) count below which one numba thread is faster


def work_size(cfg: Config) -> int:
    """Pair interactions (SPH) or elements (FE) per step, estimated from the config."""
    from tlsph.sph.neighbours import estimate_pairs

    g = cfg.geometry
    if cfg.solver.method == "fe":
        return g.n_x
    d = derive(cfg)
    n = (g.n_x + 2 * d.n_driven_layers) * g.n_t ** (g.dimension - 1)
    return estimate_pairs(n, g.dimension, d.lam)


@contextlib.contextmanager
def threads(n: int | None, cfg: Config | None = None):
    """Run with ``n`` numba threads, restored afterwards; ``n = None`` picks one thread for small problems.

    A small run does ~10 microseconds of work per compiled kernel call; a parallel launch costs more than that
    and, on a loaded machine, can stall for ~0.5 ms (an 800-element FE run: 2-6 s on two threads, 0.25 s on one).
    """
    import numba

    old = numba.get_num_threads()
    if n is None and cfg is not None and work_size(cfg) < SERIAL_BELOW_PAIRS:
        n = 1
    if n is not None:
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)


def is_complete(out: str | Path, cfg: Config) -> bool:
    """True when ``out`` holds a complete result of ``cfg`` (same config hash) from this tlsph version."""
    from tlsph import __version__
    from tlsph.results import read_summary

    s = read_summary(out)
    return (s is not None and s.get("status") == "complete" and s.get("config_hash") == cfg.hash
            and s.get("tlsph_version") == __version__ and (Path(out) / "result.h5").is_file())


def run_cached(spec, overrides=None, out: str | Path | None = None, progress=None) -> Result:
    """Like :func:`run`, but read the folder back instead when it already holds this run (:func:`is_complete`).

    This is what makes an interrupted ``tlsph reproduce`` resume. The check covers the config and the tlsph
    version, not uncommitted code changes: delete the folder after changing a solver.
    """
    from tlsph.results import load_result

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
    check_memory(cfg)
    out_dir = prepare_out(out or default_out(cfg)) if write else None
    if out_dir is not None:
        clear_summary(out_dir)
    with threads(n_threads, cfg):
        res, _ = simulate(cfg, progress)
    if out_dir is not None:
        if res.snapshots and cfg.output.vtk:
            from tlsph import vtk

            vtk.write_vtkhdf(out_dir / "particles.vtkhdf", res.snapshots, cfg)
        write_result(out_dir, res)  # summary.json last: it marks the folder complete
    return res
