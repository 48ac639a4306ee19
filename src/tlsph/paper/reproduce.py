"""``tlsph reproduce``: the paper's study in one command, resumable.

1. the exact solutions (Figs. 3-6) -> ``<out>/exact/``;
2. the FE mesh study and the time-step/viscosity table (Figs. 11-17), and (not with ``--quick``) the paper's bar in
   hex8 beside line2 -> ``<out>/fe/`` (:mod:`tlsph.paper.mesh_study`);
3. the SPH experiments 1-3 of Table 4-2, in 1D and 3D (``--quick``: 1D only), at 1e5 mm/s and at the paper's
   7e4 mm/s (``paper-`` cases) -> one folder per run in ``<out>/sph/``; their figures -> ``<out>/figures/``
   (Figs. 18-38, plus peak damage and width_half against time);
4. the nonlocal solution (issue 14): every experiment run at 1e5 mm/s (1D, and 3D unless ``--quick``) is
   calibrated against the nonlocal FE bar (:func:`tlsph.paper.mapping.fit_experiments`; FE runs in ``<out>/calibrate/``), the
   mapping l = a h + b dp + c -> ``<out>/report/mapping.json``; the nonlocal FE objectivity study
   (:func:`tlsph.paper.nonlocal_study.run`, the plan's ``OBJECTIVITY_*``) -> ``<out>/nonlocal/``; its figures and
   SPH against the nonlocal solution -> ``<out>/figures/nonlocal/``;
5. the report that judges each claim of the paper -> ``<out>/report/report.md`` and ``report.html``.

Figures are PNG; ``--format pdf`` (or ``svg``) writes each also in that format beside its PNG.

The FE mesh study, the SPH experiments, the calibration's grid of nonlocal runs and the nonlocal study's runs go
through the study driver (:func:`tlsph.driver.study.run_specs`); the manifest of the first two
(``<out>/study-manifest.json``) is what the report reads. A run whose folder holds a complete,
verified result of the same config hash and tlsph version is read back, not run again, and an interrupted run
continues from its checkpoint, so an interrupted reproduction resumes where it stopped. ``--jobs N`` runs N
solvers at once on a Dask LocalCluster (worker processes started by "spawn": the OpenMP runtime is not
fork-safe), each with cores/N numba threads. BLAS is kept to one thread in every process
(``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS``, set before the workers start: they import numpy first).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from tlsph import log
from tlsph.config import load_config
from tlsph.driver.runner import check_not_study, folder_lock, prepare_out, work_size
from tlsph.driver.study import Manifest, RunSpec, run_specs
from tlsph.errors import InputError
from tlsph.io.folder import load_result
from tlsph.paper import mapping as mp
from tlsph.paper import nonlocal_study, report
from tlsph.paper.gather import nonlocal_runs
from tlsph.paper.mesh_study import mesh_study
from tlsph.plan import paper as pp
from tlsph.plan.paper import (
    DEFAULT, EXPERIMENTS, PAPER, VELOCITIES, canonical, experiment_cases, experiment_dims, sph_plan,
)
from tlsph.viz import plots


def run_sph(names: list[str], root: Path, jobs: int = 1) -> Manifest:
    """Run every case into ``root/<case>`` (largest first) through the study driver, reusing verified folders:
    in this process with ``jobs`` = 1, else on a Dask LocalCluster of ``jobs`` workers with cores/jobs numba
    threads each. Returns the driver's manifest (its labels are the case names)."""

    order = sorted(names, key=lambda n: -work_size(load_config(n)))
    specs = [RunSpec(n, None, root / n, label=n) for n in order]
    per = max(1, (os.cpu_count() or 1) // jobs)
    return run_specs(specs, workers=jobs, serial=jobs <= 1, threads_per_worker=None if jobs <= 1 else per,
                     name="SPH experiments")


def experiment_figures(exp: str, dim: int, velocity: str, sph_root: Path, fig_root: Path) -> list[Path]:
    """The figures of one experiment (one dimension, one velocity) from its stored runs."""

    names = [canonical(n) for n in experiment_cases(exp, dim, velocity)]
    results = [load_result(sph_root / n) for n in names]
    f = pp.experiment_fig_files(exp)
    d = fig_root / pp.experiment_fig_dir(exp, dim, velocity)
    head = f"{EXPERIMENTS[exp][0]}, {dim}D, v = {velocity} mm/s"
    if velocity == PAPER:
        head += " (continuum does not soften: damage from wave-front overshoot)"
    out = [
        plots.centre_stress_strain_png(results, d / f["centre_stress_strain"], head),
        plots.profile_png(results, "omega", d / f["damage"], head + ", t = 1.5 L/c_e", exact=False,
                          xlim=(-25, 25)),
        plots.profile_png(results, "u", d / f["displacement"], head + ", t = 1.5 L/c_e"),
        plots.profile_png(results, "eps", d / f["strain"], head + ", t = 1.5 L/c_e"),
        plots.profile_png(results, "sigma", d / f["stress"], head + ", t = 1.5 L/c_e"),
        plots.internal_energy_png(results, d / f["internal_energy"], head),
        plots.damage_history_png(results, d / pp.DAMAGE_HISTORY_FIG, head),
    ]
    vtk = [(plots.run_label(r), sph_root / n / "particles.vtkhdf") for r, n in zip(results, names)]
    if dim == 3 and all(p.is_file() for _, p in vtk):
        out.append(plots.particles_png(vtk, d / f["particles_damage"], 1.5, 15.0,
                                       head + ": particles of the mid-plane near the centre, t = 1.5 L/c_e"))
    return out


def nonlocal_figures(root: Path, study: dict, mapping: dict | None, runs: dict, dims) -> list[Path]:
    """The figures of the nonlocal solution and of SPH against it (``runs``: :func:`tlsph.paper.gather.nonlocal_runs`),
    in ``root/figures/nonlocal``."""
    d = root / pp.NONLOCAL_FIG_DIR
    out = [plots.nonlocal_objectivity_png(study["objectivity"], d / pp.NONLOCAL_FIGS["objectivity"]),
           plots.dissipation_elements_png(study["local"], {ell: {n: v["dissipated_damage"] for n, v in runs.items()}
                                                           for ell, runs in study["meshes"].items()},
                                          d / pp.NONLOCAL_FIGS["elements"])]
    if mapping and mapping.get("fits"):
        out.append(plots.mapping_png(mapping["fits"], d / pp.NONLOCAL_FIGS["mapping"]))
    for exp in EXPERIMENTS:
        for dim in dims:
            names = [canonical(n) for n in experiment_cases(exp, dim, DEFAULT)]
            triples = [runs[n] for n in names if n in runs]
            if triples:
                out.append(plots.sph_nonlocal_png(triples, d / pp.sph_nonlocal_fig(exp, dim),
                                                  f"{EXPERIMENTS[exp][0]}, {dim}D, v = 1e5 mm/s: SPH (solid), "
                                                  "nonlocal FE at the calibrated l (dashed)"))
    return out


def main(out: str | Path = pp.RUNS, quick: bool = False, jobs: int = 1, fig_format: str = "png") -> int:
    """The whole study (see the module docstring); ``fig_format`` "pdf" or "svg" writes every figure also in that
    format beside its PNG (:func:`tlsph.viz.plots.formats`). Returns 0, or 1 when a run did not complete."""
    if jobs < 1:
        raise InputError("--jobs", jobs, "must be a positive integer")
    if fig_format not in plots.FORMATS:
        raise InputError("--format", fig_format, f"one of {', '.join(plots.FORMATS)}")
    root = prepare_out(out)
    # one reproduction per folder at a time: a second one exits 2 naming the pid of the first (its runs' own
    # folder locks would make it record the runs the first is computing as failed)
    with folder_lock(root), plots.formats(fig_format):
        if os.path.lexists(root / "sweep.json"):  # its study-manifest.json would be written over the sweep's
            check_not_study(root, "--out", " (--out DIR)")
        return _main(root, quick, jobs)


def _main(root: Path, quick: bool, jobs: int) -> int:
    for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # inherited by the spawned workers
        os.environ.setdefault(var, "1")
    t0 = time.perf_counter()
    log.info(f"tlsph reproduce{' --quick' if quick else ''}: output in {root}/ (units mm, tonne, s, N, MPa, mJ)")
    figs = plots.exact_figures(root / pp.EXACT_DIR)
    log.info(f"exact solutions: {len(figs)} figures in {root / pp.EXACT_DIR}")
    fe = mesh_study(root / pp.FE_DIR, quick=quick, jobs=jobs)
    log.info(f"FE mesh study: {len(fe['figures'])} figures, table {fe['table']} ({fe['wall_s']:.0f} s)")
    sph = run_sph(sph_plan(quick), root / pp.SPH_DIR, jobs)
    Manifest(fe["manifest"] + sph).write(root / pp.STUDY_MANIFEST)  # what the report reads
    sph.require_results("SPH experiments")
    statuses = {e.label: e.status for e in sph}
    bad = {k: v for k, v in statuses.items() if v != "complete"}
    fe_bad = {e.label: e.status for e in fe["manifest"] if e.status != "complete"}
    if fe_bad:
        log.info(f"FE runs not complete: {fe_bad}")
    if bad:
        log.info(f"runs not complete: {bad}; their figures and verdicts are left out")
    fig_paths = []
    for vel in VELOCITIES:
        for exp in EXPERIMENTS:
            for dim in experiment_dims(quick):
                if any(canonical(n) in bad for n in experiment_cases(exp, dim, vel)):
                    continue
                fig_paths += experiment_figures(exp, dim, vel, root / pp.SPH_DIR, root / pp.FIGURES_DIR)
    log.info(f"SPH experiments: {len(statuses)} runs, {len(fig_paths)} figures in {root / pp.FIGURES_DIR}")

    dims = experiment_dims(quick)
    t1 = time.perf_counter()
    mapping, cals = None, []
    needed = [n for dim in dims for n in pp.experiment_runs(dim, DEFAULT)]
    if any(n in bad for n in needed):
        log.info("calibration left out: an experiment run at 1e5 mm/s is not complete")
    else:
        try:
            mapping, cals = mp.fit_experiments(root, quick, jobs=jobs)
            path = mp.write_mapping(root / pp.REPORT_DIR / pp.MAPPING_JSON, mapping)
            log.info(f"calibration: {len(cals)} runs, mapping {path} ({time.perf_counter() - t1:.0f} s)")
        except (ValueError, RuntimeError, InputError) as e:
            log.info(f"calibration failed ({e}); the nonlocal claim is not judged")
    t1 = time.perf_counter()
    # the calibration's material and load (every experiment run shares them), so its 801-element runs are reused
    sph_cfg = load_result(root / pp.sph_run_dir(cals[0].case)).config if cals else None
    study = nonlocal_study.run(root, sph_cfg, jobs)
    nl_runs = nonlocal_runs(root, cals)  # read once, for the figures and the report
    nl_figs = nonlocal_figures(root, study, mapping, nl_runs, dims)
    log.info(f"nonlocal solution: {len(nl_figs)} figures in {root / pp.NONLOCAL_FIG_DIR} "
         f"({time.perf_counter() - t1:.0f} s)")

    md, html = report.write(root, quick=quick, fe_numbers=fe, wall_s=time.perf_counter() - t0, calibrations=cals,
                            mapping=mapping, nonlocal_study=study, nl_runs=nl_runs)
    log.info(f"report: {md} and {html}")
    log.info(f"done in {time.perf_counter() - t0:.0f} s")
    return 0 if not (bad or fe_bad) else 1
