"""``tlsph reproduce lpanel``: the L-panel study of :mod:`tlsph.plan.lpanel`, run and judged.

Every run of the plan goes through the study driver (:func:`tlsph.driver.study.run_specs`: reuse of verified
folders, ``--jobs N`` on a Dask LocalCluster, retries, Ctrl-C), largest first, into ``<out>/lpanel/runs/<case>``;
the driver's manifest is ``<out>/lpanel/study-manifest.json``; then the report
(:func:`tlsph.paper.lpanel_report.write`: ``<out>/lpanel/report.md`` and ``report.html``, figures in
``<out>/lpanel/figures/``). The study folder is locked while it runs (a second reproduction into it exits 2 naming
the first's pid), as the paper's reproduction is. It resumes: a second call reruns only what is not complete.

Units: mm, tonne, s, N, MPa, mJ (the panel's forces and energies are totals over its 100 mm thickness).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from tlsph import log
from tlsph.config import load_config
from tlsph.driver.runner import check_not_study, folder_lock, prepare_out, work_size
from tlsph.driver.study import RunSpec, run_specs
from tlsph.errors import InputError
from tlsph.paper import lpanel_report
from tlsph.paper.mapping import read_mapping
from tlsph.plan import lpanel as lp

MANIFEST = "study-manifest.json"
RUNS_DIR = "runs"


def study_root(out: str | Path) -> Path:
    """The study's folder under the output root: ``<out>/lpanel``."""
    return Path(out) / lp.STUDY_DIR


def run_plan(root: Path, quick: bool = False, jobs: int = 1):
    """Run (or reuse) every case of the plan into ``root/runs/<case>``, largest first; returns the manifest."""
    cases = sorted(lp.study_cases(quick), key=lambda c: -work_size(load_config(c)))
    specs = [RunSpec(c, None, root / RUNS_DIR / c, label=c) for c in cases]
    per = max(1, (os.cpu_count() or 1) // jobs)
    return run_specs(specs, workers=jobs, serial=jobs <= 1, threads_per_worker=None if jobs <= 1 else per,
                     name="L panel")


def main(out: str | Path = "runs", quick: bool = False, jobs: int = 1) -> int:
    """The study and its report (the module docstring). Returns 0, or 1 when a run did not complete (the report
    is written all the same, its claims on the missing runs not judged)."""
    if jobs < 1:
        raise InputError("--jobs", jobs, "must be a positive integer")
    root = prepare_out(study_root(out))
    with folder_lock(root):
        if os.path.lexists(root / "sweep.json"):  # its study-manifest.json would be written over the sweep's
            check_not_study(root, "--out", " (--out DIR)")
        for var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # inherited by the spawned workers
            os.environ.setdefault(var, "1")
        t0 = time.perf_counter()
        log.info(f"tlsph reproduce lpanel{' --quick' if quick else ''}: output in {root}/ (units mm, tonne, s, N, "
                 "MPa, mJ; forces and energies totals over the 100 mm thickness)")
        manifest = run_plan(root, quick, jobs)
        manifest.write(root / MANIFEST)
        bad = {e.label: e.status for e in manifest if e.status != "complete"}
        if bad:
            log.info(f"runs not complete: {bad}; the claims that need them are not judged")
        md, html = lpanel_report.write(root, quick=quick, wall_s=time.perf_counter() - t0,
                                       bar_fit=read_mapping()["fits"]["1"]["fit"])
        log.info(f"report: {md} and {html}")
        log.info(f"done in {time.perf_counter() - t0:.0f} s")
    return 0 if not bad else 1
