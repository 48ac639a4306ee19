"""The runs a reproduction report reads: the FE and SPH runs from the study driver's manifest, the 3D bar
comparison, and SPH against the nonlocal solution (each calibrated run beside its nonlocal FE run, as the rows of
:func:`tlsph.paper.rules.nonlocal_row`). Run folders are read only through :func:`tlsph.io.folder.load_complete`
(the calibration's nonlocal runs through :class:`tlsph.paper.calibrate.Reference`).

Units: mm, tonne, s, N, MPa, mJ; times in L/c_e.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tlsph.driver.study import Manifest
from tlsph.io.folder import load_complete
from tlsph.paper import calibrate as cb
from tlsph.paper import mesh_study
from tlsph.paper.rules import nonlocal_row
from tlsph.plan import paper as pp
from tlsph.plan.paper import (
    CALIBRATE_DIR, EXPERIMENTS, EXTRA_2D, REPORT_FE_MESHES, VELOCITIES, canonical, experiment_cases, experiment_dims,
)
from tlsph.problem.analytic import Bar


def run_folders(root: Path) -> dict[str, Path]:
    """Run label -> folder of the FE and SPH runs of a reproduction, from the study driver's manifest
    (``<root>/study-manifest.json``, written by :func:`tlsph.paper.reproduce.main`); relative folders are as the
    reproduction named them."""
    return {e.label: Path(e.folder) for e in Manifest.read(Path(root) / pp.STUDY_MANIFEST)}


def gather(root: Path, quick: bool, extra: bool = False, folders: dict[str, Path] | None = None):
    """Read the runs of a reproduction: FE (mesh -> Result) and SPH (case -> Result) per velocity; ``extra`` adds
    the 2D runs, which are not part of the paper's experiments (the run table shows them, no rule uses them).
    ``folders``: label -> folder (default: :func:`run_folders`); a run the manifest lacks is left out."""

    folders = run_folders(root) if folders is None else folders

    def load(label: str):
        return load_complete(folders[label]) if label in folders else None

    fe: dict[str, dict[int, Any]] = {}
    sph: dict[str, dict[str, Any]] = {}
    for vel, prefix in VELOCITIES.items():
        fe[vel] = {}
        for n in REPORT_FE_MESHES:
            r = load(f"{pp.fe_base(vel)}-{n}")
            if r is not None:
                fe[vel][n] = r
        sph[vel] = {}
        for exp in EXPERIMENTS:
            for dim in experiment_dims(quick):
                for name in experiment_cases(exp, dim, vel):
                    r = load(canonical(name))
                    if r is not None:
                        sph[vel][name] = r
        for name in (EXTRA_2D if extra and not quick else []):
            r = load(prefix + name)
            if r is not None:
                sph[vel][prefix + name] = r
    return fe, sph


def bar3d_results(root: Path, quick: bool, folders: dict[str, Path] | None = None) -> list:
    """The complete runs of the mesh study's 3D bar comparison (:func:`tlsph.paper.mesh_study.hex8_folders`), in its
    order; empty when any is missing (``--quick`` runs none)."""
    folders = run_folders(root) if folders is None else folders
    runs = [load_complete(folders[k]) if k in folders else None for k in mesh_study.hex8_folders(quick)]
    return runs if runs and all(r is not None for r in runs) else []



def nonlocal_runs(root: Path, calibrations) -> dict[str, tuple[Any, Any, float | None]]:
    """case -> (SPH Result from its folder in the study manifest, nonlocal FE Result at the calibrated l from the
    calibration runs in ``root/calibrate`` (run there if missing), l); runs without a calibrated l get (SPH, None,
    None)."""
    folders = run_folders(root)
    out = {}
    for cal in calibrations:
        sph = load_complete(folders[cal.case]) if cal.case in folders else None
        if sph is None:
            continue
        fe = None
        if cal.length is not None:
            fe = cb.Reference(sph.config, cal.mesh, root / CALIBRATE_DIR).result(cal.length)
        out[cal.case] = (sph, fe, cal.length)
    return out


def nonlocal_rows(calibrations, runs: dict[str, tuple[Any, Any, float | None]]) -> list[dict]:
    """:func:`nonlocal_row` of each calibration whose SPH run was read, at the calibration's report time."""
    rows = []
    t_c = cb.REPORT_TIME
    for cal in calibrations:
        if cal.case not in runs:
            continue
        sph, fe, _ = runs[cal.case]
        p = sph.profile_at(t_c)
        bar = Bar.from_config(sph.config)
        u, _, eps, sig = bar.fields(np.asarray(p["x"]), t_c * bar.t_star)
        exact = {"u": u, "eps": eps, "sigma": sig, "omega": np.zeros_like(u)}
        rows.append(nonlocal_row(cal, p, None if fe is None else fe.profile_at(t_c), exact))
    return rows
