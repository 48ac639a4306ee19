"""``tlsph reproduce``: the paper's study in one command, resumable.

1. the exact solutions (Figs. 3-6) -> ``<out>/exact/``;
2. the FE mesh study and the time-step/viscosity table (Figs. 11-17) -> ``<out>/fe/`` (:mod:`tlsph.mesh_study`);
3. the SPH experiments 1-3 of Table 4-2, in 1D and 3D (``--quick``: 1D only), at 1e5 mm/s and at the paper's
   7e4 mm/s (``paper-`` cases) -> one folder per run in ``<out>/sph/``; their figures -> ``<out>/figures/``
   (Figs. 18-38, plus peak damage and width_half against time);
4. the report that judges each claim of the paper -> ``<out>/report/report.md`` and ``report.html``.

A run whose folder holds a complete result of the same config hash and tlsph version is read back, not run again
(:func:`tlsph.runner.run_cached`), so an interrupted reproduction resumes where it stopped. ``--jobs N`` runs N
solvers at once in processes started by "spawn" (the OpenMP runtime is not fork-safe), each with cores/N numba
threads.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tlsph import plots, report
from tlsph.config import load_config
from tlsph.errors import InputError
from tlsph.mesh_study import mesh_study
from tlsph.results import load_result
from tlsph.runner import is_complete, prepare_out, run_cached, threads, work_size
from tlsph.plan import EXPERIMENTS, PAPER_FIGS, VELOCITIES, canonical, experiment_cases, sph_plan

def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _worker(case: str, folder: str, n_threads: int) -> tuple[str, str, float, bool]:
    """Run (or reuse) one case in a worker process; returns (case, status, wall s, reused)."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

    cfg = load_config(case)
    reused = is_complete(folder, cfg)
    t0 = time.perf_counter()
    with threads(n_threads, cfg):
        res = run_cached(case, None, folder)
    return case, res.summary["status"], time.perf_counter() - t0, reused


def run_sph(names: list[str], root: Path, jobs: int = 1) -> dict[str, str]:
    """Run every case into ``root/<case>`` (largest first), reusing complete folders; returns case -> status."""

    order = sorted(names, key=lambda n: -work_size(load_config(n)))
    ncores = os.cpu_count() or 1
    statuses: dict[str, str] = {}
    t_all = time.perf_counter()

    def line(k, case, status, wall, reused):
        what = "reused" if reused else f"{status} in {wall:.1f} s"
        _log(f"[{k}/{len(order)}] {case}: {what} (elapsed {time.perf_counter() - t_all:.0f} s)")

    if jobs <= 1:
        for k, n in enumerate(order, 1):
            case, status, wall, reused = _worker(n, str(root / n), None)  # type: ignore[arg-type]
            statuses[case] = status
            line(k, case, status, wall, reused)
        return statuses

    per = max(1, ncores // jobs)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as pool:
        futs = [pool.submit(_worker, n, str(root / n), per) for n in order]
        for k, f in enumerate(as_completed(futs), 1):
            case, status, wall, reused = f.result()
            statuses[case] = status
            line(k, case, status, wall, reused)
    return statuses


def experiment_figures(exp: str, dim: int, velocity: str, sph_root: Path, fig_root: Path) -> list[Path]:
    """The figures of one experiment (one dimension, one velocity) from its stored runs."""

    names = [canonical(n) for n in experiment_cases(exp, dim, velocity)]
    results = [load_result(sph_root / n) for n in names]
    f = PAPER_FIGS[exp]
    tag = f"{exp}-{dim}d-v{velocity}"
    d = fig_root / tag
    head = f"{EXPERIMENTS[exp][0]}, {dim}D, v = {velocity} mm/s"
    if velocity == "7e4":
        head += " (continuum does not soften: damage from wave-front overshoot)"
    out = [
        plots.centre_stress_strain_png(results, d / f"fig{f[0]}_centre_stress_strain.png", head),
        plots.profile_png(results, "omega", d / f"fig{f[1]}_damage.png", head + ", t = 1.5 L/c_e", exact=False,
                          xlim=(-25, 25)),
        plots.profile_png(results, "u", d / f"fig{f[2]}_displacement.png", head + ", t = 1.5 L/c_e"),
        plots.profile_png(results, "eps", d / f"fig{f[3]}_strain.png", head + ", t = 1.5 L/c_e"),
        plots.profile_png(results, "sigma", d / f"fig{f[4]}_stress.png", head + ", t = 1.5 L/c_e"),
        plots.internal_energy_png(results, d / f"fig{f[5]}_internal_energy.png", head),
        plots.damage_history_png(results, d / "damage_history.png", head),
    ]
    vtk = [(plots.run_label(r), sph_root / n / "particles.vtkhdf") for r, n in zip(results, names)]
    if dim == 3 and all(p.is_file() for _, p in vtk):
        out.append(plots.particles_png(vtk, d / f"fig{f[6]}_particles_damage.png", 1.5, 15.0,
                                       head + ": particles of the mid-plane near the centre, t = 1.5 L/c_e"))
    return out


def main(out: str | Path = "runs", quick: bool = False, jobs: int = 1) -> int:
    if jobs < 1:
        raise InputError("--jobs", jobs, "must be a positive integer")
    t0 = time.perf_counter()
    root = prepare_out(out)
    _log(f"tlsph reproduce{' --quick' if quick else ''}: output in {root}/ (units mm, tonne, s, N, MPa, mJ)")
    figs = plots.exact_figures(root / "exact")
    _log(f"exact solutions: {len(figs)} figures in {root / 'exact'}")
    fe = mesh_study(root / "fe", quick=quick)
    _log(f"FE mesh study: {len(fe['figures'])} figures, table {fe['table']} ({fe['wall_s']:.0f} s)")
    statuses = run_sph(sph_plan(quick), root / "sph", jobs)
    bad = {k: v for k, v in statuses.items() if v != "complete"}
    if bad:
        _log(f"runs not complete: {bad}; their figures and verdicts are left out")
    fig_paths = []
    for vel in VELOCITIES:
        for exp in EXPERIMENTS:
            for dim in ((1,) if quick else (1, 3)):
                if any(canonical(n) in bad for n in experiment_cases(exp, dim, vel)):
                    continue
                fig_paths += experiment_figures(exp, dim, vel, root / "sph", root / "figures")
    _log(f"SPH experiments: {len(statuses)} runs, {len(fig_paths)} figures in {root / 'figures'}")

    md, html = report.write(root, quick=quick, fe_numbers=fe, wall_s=time.perf_counter() - t0)
    _log(f"report: {md} and {html}")
    _log(f"done in {time.perf_counter() - t0:.0f} s")
    return 0 if not bad else 1
