"""The FE mesh-sensitivity study (paper Section 4.3, Figs. 11-17) and the time-step and bulk-viscosity table.

>>> from pathlib import Path
>>> from tlsph.paper.mesh_study import mesh_study
>>> numbers = mesh_study(Path("study-fe"), quick=True)

Every run goes through the study driver (:func:`tlsph.driver.study.run_specs`) into its own folder ``out_dir/runs/<name>``
(result.h5, profile.csv, summary.json); a folder that holds a complete, verified result of the requested run is
read back instead of run again. Figures (PNG) go to ``out_dir/figures``, the tables to ``out_dir/fe_study.md``.

* Mesh study: the paper's meshes of 31, 101, 151 and 201 elements at 1e5 mm/s (cases ``fe-N``), compared with the
  exact solution at t = 1.5 L/c_e: stress against strain of the central element (Fig. 11), damage (Fig. 12),
  u, eps and sigma along the bar (Figs. 13-15), internal energy = elastic + dissipated by damage (Fig. 16), strain
  along the bar as a colour strip per mesh (Fig. 17). The same meshes at the paper's 7e4 mm/s (``paper-fe-N``)
  are tabulated: there the continuum does not soften (2v/c_e = 0.0203 < eps_i = 0.022), so any damage comes
  from the overshoot behind the discrete wave fronts.
* Elastic convergence: relative L2 error of u at 1.5 L/c_e on the element centres, and its observed order.
* Time step and viscosity: for 1e5 and 7e4 mm/s, meshes 101/201/401/801 (quick: 101/201), CFL 0.5, 0.9, 1.0
  and bulk viscosity off / on in compression (the default) / on in tension too: counts and widths of the
  damaged zone (omega > 0.99 and > 0.01), the crack opening and the energies.
* The 3D bar in hex8 beside line2 (not with ``quick``): ``bar3d-fe-hex8`` with the paper's damage, ``fe-201``
  at its own step and at the hex8 bar's (:data:`tlsph.plan.paper.HEX8_LINE2_CFL`): the energies at the report
  time per mm^2 of the section (:func:`bar_row`).

Units: mm, tonne, s, N, MPa, mJ; energies per mm^2 of cross-section.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from tlsph.config import DEFAULT_CFL, derive, load_config
from tlsph.driver.study import RunSpec, run_specs
from tlsph.io.atomic import write_text_atomic
from tlsph.io.folder import load_result
from tlsph.io.result import Result
from tlsph.paper.calibrate import at_time
from tlsph.plan.paper import (
    CFLS, DEFAULT, DEFAULT_VISCOSITY, FE_BASES, FE_FIGURES, FE_RUNS, FE_TABLE, FE_TEMPLATE_MESH, HEX8_LINE2_CFL,
    HEX8_MESH, PAPER_MESHES, PAPER_VELOCITY, VISCOSITY, fe_base, fe_case, fe_fig_files, hex8_runs, mesh_study_meshes,
    table_meshes,
)
from tlsph.problem import measures as ms
from tlsph.problem.analytic import Bar
from tlsph.text import md_table, number
from tlsph.viz import plots


def _velocity(base: str) -> str:
    """'1e5 mm/s' for the base "fe", '7e4 mm/s' for "paper-fe"."""
    return f"{FE_BASES[base]} mm/s"


# -- run specifications -------------------------------------------------------------------------------------------


def _spec(base: str, n: int, cfl: float | None = None, visc: str | None = None) -> tuple[str, str, dict]:
    """(folder name, case spec, overrides) of the FE run of ``base`` ("fe" or "paper-fe") with n elements."""
    default = (cfl is None or cfl == DEFAULT_CFL["fe"]) and (visc is None or visc == DEFAULT_VISCOSITY)
    name = f"{base}-{n}" if default else f"{base}-{n}-cfl{cfl:g}-visc-{visc}"
    spec = f"{base}-{n}" if n in PAPER_MESHES else f"{base}-{FE_TEMPLATE_MESH}"  # the fe-N cases: PAPER_MESHES
    ov: dict[str, Any] = {"geometry.n_x": n, "case": name}
    if not default:
        ov["solver.cfl"] = float(cfl)
        ov.update(VISCOSITY[visc])
        v = _velocity(base)
        ov["description"] = f"explicit FE, {n} two-node elements, {v}, CFL {cfl:g}, bulk viscosity {visc}"
    elif n not in PAPER_MESHES:
        ov["description"] = f"explicit FE, {n} two-node elements, {_velocity(base)}"
    return name, spec, ov


def _named(base: str, n: int, cfl=None, visc=None, extra: dict | None = None,
           suffix: str = "") -> tuple[str, str, dict]:
    """:func:`_spec` with ``extra`` overrides, the folder name then ending in ``suffix``."""
    name, spec, ov = _spec(base, n, cfl, visc)
    if extra:
        ov.update(extra)
        name = name + suffix
        ov["case"] = name
    return name, spec, ov


ELASTIC = ({"material.model": "elastic"}, "-elastic")  # the elastic convergence runs: overrides, folder suffix


def study_runs(quick: bool = False) -> list[tuple[str, str, dict]]:
    """(folder name, case spec, overrides) of every run of the study, in the order :func:`mesh_study` reads
    them: the mesh study at both velocities, the elastic convergence, the time-step and viscosity table (whose
    default-CFL, default-viscosity runs are the mesh study's own folders)."""
    default_base = fe_base(DEFAULT)
    out = [_named(base, n) for base in FE_BASES for n in mesh_study_meshes(quick)]
    out += [_named(default_base, n, extra=ELASTIC[0], suffix=ELASTIC[1]) for n in table_meshes(quick)]
    out += [_named(base, n, cfl, visc) for base in FE_BASES for n in table_meshes(quick) for cfl in CFLS
            for visc in VISCOSITY]
    if hex8_runs(quick):
        out += [(case, case, {}) for case in hex8_runs(quick)]
        out += [_named(default_base, HEX8_MESH, HEX8_LINE2_CFL, DEFAULT_VISCOSITY)]
    return out


def hex8_folders(quick: bool = False) -> list[str]:
    """The folder names (= labels) of the 3D bar comparison, in its table's order: line2 at its own step, line2 at
    the hex8 bar's step, the hex8 bar (none with ``quick``)."""
    if not hex8_runs(quick):
        return []
    base = fe_base(DEFAULT)
    return [_named(base, HEX8_MESH)[0], _named(base, HEX8_MESH, HEX8_LINE2_CFL, DEFAULT_VISCOSITY)[0],
            *hex8_runs(quick)]


def bar_row(res: Result) -> dict[str, Any]:
    """The 3D bar comparison's numbers of one run, a line2 bar or a hex8 body: its element and cells, CFL, steps,
    the mean step [s], and the energies dissipated by damage and by the bulk viscosity at the report time
    (interpolated in the history, :func:`tlsph.paper.calibrate.at_time`), per mm^2 of the bar's section (a body's
    totals over its width x height; a bar's are per mm^2 already), with the energy error. Times: a bar's in L/c_e,
    a body's in s (its t_c is 1 s), both in ``history["time_c"]``."""
    cfg, s = res.config, res.summary
    t_c = derive(cfg).t_c
    section = 1.0 if cfg.is_bar else cfg.body.parameters["width"] * cfg.body.parameters["height"]
    t = cfg.output.report_time
    return {"run": cfg.case, "element": "line2" if cfg.is_bar else s["element"],
            "cells": cfg.geometry.n_x if cfg.is_bar else s["elements"], "cfl": cfg.solver.cfl, "steps": s["steps"],
            "dt": cfg.output.end_time * t_c / s["steps"], "time": t * t_c,
            "dissipated_damage": at_time(res, "dissipated_damage", t) / section,
            "dissipated_viscosity": at_time(res, "dissipated_viscosity", t) / section,
            "energy_error": s["energy_error"]}


def _key_numbers(res: Result) -> dict[str, Any]:
    """Softening measures of one run at its report time (see the module docstring)."""
    cfg, s = res.config, res.summary
    d = derive(cfg)
    p = res.report
    t = cfg.output.report_time * d.t_c
    bar = Bar.from_config(cfg)
    exact_open = bar.opening(t)
    u_ex, _, _, _ = bar.fields(p["x"], t)
    outside = np.abs(p["x"]) >= 5 * d.dp
    out = {
        "n": cfg.geometry.n_x, "dx": d.dp, "cfl": cfg.solver.cfl, "steps": s["steps"],
        "peak_damage": s["peak_damage"], "count_full": s["count_full"], "count_1pct": s["count_1pct"],
        "width_full": s["width_full"], "width_1pct": s["width_1pct"], "crack_opening": s["crack_opening"],
        "crack_opening_exact": exact_open,
        "crack_opening_error": (s["crack_opening"] - exact_open) / exact_open if exact_open > 0 else None,
        "max_strain": float(np.max(p["eps"])),
        "max_strain_over_eps_f": float(np.max(p["eps"])) / cfg.material.eps_f,
        "u_l2_outside_5dx": ms.rel_l2(p["u"][outside], u_ex[outside]),
        "dissipated_damage": s["dissipated_damage"], "dissipated_viscosity": s["dissipated_viscosity"],
        "external_work": s["external_work"], "energy_error": s["energy_error"], "wall_s": s["wall_s"],
    }
    return out


# -- figures --------------------------------------------------------------------------------------------------------


def _figures(results: list[Result], fig_dir: Path) -> list[Path]:
    """Figs. 11-17 through the shared plot functions (:mod:`tlsph.viz.plots`)."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    f = fe_fig_files()
    cfg0 = results[0].config
    t_rep = cfg0.output.report_time
    head = f"FE, v = {cfg0.load.velocity:.0e} mm/s"
    at = f"{head}, t = {t_rep:g} L/c_e"
    return [
        plots.centre_stress_strain_png(results, fig_dir / f["centre_stress_strain"],
                                       f"central element, whole run (log strain axis; {head})", log_strain=True),
        plots.profile_png(results, "omega", fig_dir / f["damage"], at, exact=False, xlim=(-20, 20),
                          per_cell=True),
        plots.profile_png(results, "u", fig_dir / f["displacement"], at),
        plots.profile_png(results, "eps", fig_dir / f["strain"], at, per_cell=True),
        plots.profile_png(results, "sigma", fig_dir / f["stress"], at, per_cell=True),
        plots.internal_energy_png(results, fig_dir / f["internal_energy"],
                                  "FE internal energy = elastic + dissipated by damage (dotted: dissipated by "
                                  "damage; dashed: bulk viscosity)"),
        plots.strain_strips_png(results, fig_dir / f["strain_strips"]),
    ]


# -- the study --------------------------------------------------------------------------------------------------------


def mesh_study(out_dir: Path, quick: bool = False, jobs: int = 1, progress=True) -> dict:
    """Run the FE mesh study through the study driver (:func:`tlsph.driver.study.run_specs`: in this process, or with
    ``jobs`` > 1 on a Dask LocalCluster), write figures and tables under ``out_dir``; return the key numbers
    (``manifest``: the driver's manifest of the runs)."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    runs = out_dir / FE_RUNS
    runs.mkdir(parents=True, exist_ok=True)
    numbers: dict[str, Any] = {"quick": quick}
    default_base = fe_base(DEFAULT)  # "fe"
    specs = [RunSpec(spec, ov, runs / name, label=name) for name, spec, ov in study_runs(quick)]
    manifest = run_specs(specs, workers=jobs, serial=jobs <= 1, progress=progress, name="FE mesh study")
    manifest.require_results("FE mesh study")
    loaded = {Path(f).name: load_result(f) for f in dict.fromkeys(e.folder for e in manifest)}
    numbers["manifest"] = manifest

    def _run(base, n, cfl=None, visc=None, extra=None, suffix=""):
        return loaded[_named(base, n, cfl, visc, extra, suffix)[0]]

    # mesh study, both velocities (the paper meshes plus the table meshes at the default CFL and viscosity)
    meshes = mesh_study_meshes(quick)
    soft: dict[str, dict[int, dict]] = {}
    paper_results: list[Result] = []
    for base in FE_BASES:
        soft[base] = {}
        for n in meshes:
            r = _run(base, n)
            soft[base][n] = _key_numbers(r)
            if base == default_base and n in PAPER_MESHES:
                paper_results.append(r)
    for base, label in FE_BASES.items():
        numbers[f"softening_{label}"] = soft[base]
    numbers["figures"] = [str(p) for p in _figures(paper_results, out_dir / FE_FIGURES)]

    # elastic convergence of u
    el_meshes = table_meshes(quick)
    el: dict[int, float] = {}
    dxs = []
    for n in el_meshes:
        r = _run(default_base, n, extra=ELASTIC[0], suffix=ELASTIC[1])
        d = derive(r.config)
        p = r.report
        u_ex, _, _, _ = Bar.from_config(r.config).fields(p["x"], r.config.output.report_time * d.t_c)
        el[n] = ms.rel_l2(p["u"], u_ex)
        dxs.append(d.dp)
    numbers["elastic_u_l2"] = el
    numbers["elastic_order"] = ms.observed_order(dxs, list(el.values()))

    # time step and viscosity
    rows = []
    for base in FE_BASES:
        for n in el_meshes:
            for cfl in CFLS:
                for visc in VISCOSITY:
                    r = _run(base, n, cfl, visc)
                    k = _key_numbers(r)
                    k.update({"velocity": _velocity(base), "viscosity": visc})
                    rows.append(k)
    numbers["cfl_viscosity"] = rows
    numbers["bar3d"] = [bar_row(loaded[name]) for name in hex8_folders(quick)]

    md = _markdown(numbers, soft)
    write_text_atomic(out_dir / FE_TABLE, md)
    numbers["table"] = str(out_dir / FE_TABLE)
    numbers["wall_s"] = time.perf_counter() - t0
    return numbers


def _markdown(numbers: dict, soft: dict) -> str:
    cfg = load_config(fe_case(FE_TEMPLATE_MESH))
    d = derive(cfg)
    lines = [
        "# FE mesh-sensitivity study",
        "",
        "Explicit central-difference FE, two-node elements with one integration point (uniaxial strain), lumped mass,",
        "local damage-linear material (Table 4-1), ends pulled at +-v. Measures at t = 1.5 L/c_e "
        f"(L/c_e = {d.t_c:.4g} s, c_e = {d.c_e:.6g} mm/s).",
        "Energies in mJ/mm^2. `count_full`/`width_full`: elements with omega > 0.99 and the length where the",
        "interpolated omega exceeds 0.99; `_1pct` likewise for 0.01. Crack opening: sum dx (eps - sigma/M), exact",
        "4v(t - L/c_e) at 1e5 mm/s (0 at 7e4 mm/s, where the continuum does not soften: 2v/c_e = "
        f"{2 * PAPER_VELOCITY / d.c_e:.4f} < eps_i = {cfg.material.eps_i}).",
        "",
    ]
    head = ["n", "dx [mm]", "steps", "peak omega", "count_full", "width_full [mm]", "count_1pct", "width_1pct [mm]",
            "opening [mm]", "exact [mm]", "rel. error", "max eps / eps_f", "u L2 (abs x >= 5dx)", "D_damage",
            "D_viscosity", "W_ext", "energy error", "wall [s]"]
    for base, title in ((b, f"{_velocity(b)} (cases {b}-N)") for b in FE_BASES):
        lines += [f"## Softening bar at {title}, default CFL {DEFAULT_CFL['fe']:g}, bulk viscosity in "
                  f"{DEFAULT_VISCOSITY}", ""]
        lines += md_table(head, [
            [n, number(k["dx"]), k["steps"], number(k["peak_damage"], ".3f"), k["count_full"], number(k["width_full"]),
             k["count_1pct"], number(k["width_1pct"]), number(k["crack_opening"]), number(k["crack_opening_exact"]),
             number(k["crack_opening_error"], "+.2%"), number(k["max_strain_over_eps_f"], ".3g"),
             number(k["u_l2_outside_5dx"], ".3e"), number(k["dissipated_damage"]), number(k["dissipated_viscosity"]),
             number(k["external_work"]), number(k["energy_error"], ".2e"), number(k["wall_s"], ".3g")]
            for n, k in soft[base].items()])
        lines.append("")
    lines += ["## Elastic bar: relative L2 error of u at 1.5 L/c_e (element centres)", ""]
    lines += md_table(["n", "rel. L2 error of u"], [[n, f"{e:.4e}"] for n, e in numbers["elastic_u_l2"].items()])
    lines += ["", f"Observed order: {numbers['elastic_order']:.3f}", ""]
    lines += ["## Time step and viscosity", ""]
    lines += md_table(
        ["v", "n", "CFL", "bulk viscosity", "count_full", "width_full [mm]", "count_1pct", "width_1pct [mm]",
         "opening [mm]", "rel. error", "max eps / eps_f", "D_damage", "D_viscosity", "energy error"],
        [[k["velocity"], k["n"], f"{k['cfl']:g}", k["viscosity"], k["count_full"], number(k["width_full"]),
          k["count_1pct"], number(k["width_1pct"]), number(k["crack_opening"]),
          number(k["crack_opening_error"], "+.2%"), number(k["max_strain_over_eps_f"], ".3g"),
          number(k["dissipated_damage"]), number(k["dissipated_viscosity"]), number(k["energy_error"], ".2e")]
         for k in numbers["cfl_viscosity"]])
    lines.append("")
    if numbers["bar3d"]:
        table = bar3d_table(numbers["bar3d"])
        lines += ["## The 3D bar in hex8 beside line2", "", *bar3d_text(numbers["bar3d"]), "",
                  *md_table(table[0], table[1:]), ""]
    return "\n".join(lines)


def bar3d_text(rows: list[dict]) -> list[str]:
    """What the 3D bar comparison shows, from its rows (:func:`bar_row` of :func:`hex8_folders`' runs)."""
    own, same, hex8 = rows
    diff = hex8["dissipated_damage"] / same["dissipated_damage"] - 1
    return [f"`{hex8['run']}`: the paper's bar as {hex8['cells']} hexahedra, lateral faces holding their normal "
            f"motion (uniaxial strain), beside `{own['run']}`'s {own['cells']} line2 elements of the same length, at "
            f"line2's own step (CFL {own['cfl']:g}) and at the hex8 bar's (CFL {same['cfl']:.4g} = "
            f"{own['cfl']:g} / sqrt(3): a cube's characteristic length is dx / sqrt(3)). Energies at "
            f"{hex8['time']:.4g} s (the report time) in mJ per mm^2 of the section. Local damage follows the step: the "
            f"hex8 bar's dissipation differs from line2's by {diff:+.2%} at the same step, by "
            f"{hex8['dissipated_damage'] / own['dissipated_damage'] - 1:+.1%} at line2's own."]


def bar3d_table(rows: list[dict]) -> list[list[str]]:
    """The 3D bar comparison as table rows (header first), for fe_study.md and the report."""
    out = [["run", "element", "cells", "CFL", "steps", "mean step [s]", "D_damage [mJ/mm^2]",
            "D_viscosity [mJ/mm^2]", "energy error"]]
    for r in rows:
        out.append([r["run"], r["element"], str(r["cells"]), f"{r['cfl']:.4g}", str(r["steps"]), f"{r['dt']:.4g}",
                    number(r["dissipated_damage"]), number(r["dissipated_viscosity"]),
                    number(r["energy_error"], ".2e")])
    return out
