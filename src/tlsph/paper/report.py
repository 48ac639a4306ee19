"""The reproduction report: the paper's document, every claim judged by a stated rule (:mod:`tlsph.paper.rules`)
on the runs of the reproduction (:mod:`tlsph.paper.gather`), with the numbers behind it.

Written by ``tlsph reproduce`` as ``<out>/report/report.md`` and ``report.html`` (:func:`write`) on the page of
:mod:`tlsph.paper.page`: a table of contents, each verdict coloured and linked to its evidence, and the figures
embedded with captions and alt text. This module holds the document: its sections (inputs, claims and verdicts,
the evidence at both velocities, SPH against the nonlocal solution, every run, the figures), their tables and the
figures' captions.

SPH against the nonlocal solution (issue 14): the paper's "nonlocal solution" is read, by tlsph, as a converged
nonlocal integral FE run (gauss weight, 801 elements); the section gives each calibrated SPH run against it, the
verdict, the mesh objectivity of the nonlocal FE (:mod:`tlsph.paper.nonlocal_study`), the mapping
l = a h + b dp + c and which calibration criterion is stable.
"""

from __future__ import annotations

import datetime
import platform
import re
from pathlib import Path
from typing import Any

import numpy as np

from tlsph import __version__
from tlsph.config import derive, load_config
from tlsph.io.atomic import write_text_atomic
from tlsph.io.provenance import git_commit
from tlsph.paper import calibrate as cb
from tlsph.paper import mapping as mp
from tlsph.paper import mesh_study
from tlsph.paper.gather import bar3d_results, gather, nonlocal_rows, nonlocal_runs
from tlsph.paper.nonlocal_study import objectivity_rows
from tlsph.paper.page import Doc, fmt, relpath
from tlsph.paper.rules import (
    FAILS, HOLDS, NL_FIELDS, NOT_JUDGED, PARTLY, VERDICT_MARKS, Verdict, judge_sph_closer_to_nonlocal,
    stable_criterion, verdicts_for,
)
from tlsph.plan import paper as pp
from tlsph.plan.paper import (
    DEFAULT, EXPERIMENTS, NONLOCAL_FIG_DIR, NONLOCAL_FIGS, OBJECTIVITY_GRID_MESHES, OBJECTIVITY_LENGTHS, PAPER,
    VELOCITIES, experiment_dims, sph_nonlocal_fig,
)
from tlsph.problem.methods import method_of
from tlsph.text import number


# -- the document's tables ----------------------------------------------------------------------------------------

RUN_TABLES = (
    ("Widths and crack opening",
     ["dp or dx [mm]", "h [mm]", "lambda", "peak", "w_1% [mm]", "w_half [mm]", "w_full [mm]", "opening [mm]"]),
    ("Widths in units of h and of dp", ["w_1%/h", "w_half/h", "w_full/h", "w_1%/dp", "w_half/dp", "w_full/dp"]),
    ("Energies, centre values and errors",
     ["D_damage [mJ/mm^2]", "D_numerical [mJ/mm^2]", "centre strain", "centre stress [MPa]", "energy error",
      "wall [s]"]),
)
"""The report's tables of every run (:func:`run_tables`): three narrow tables of one row per run, each first
column the run and its method, so none scrolls sideways on the page."""


def _run_values(s: dict) -> dict[str, str]:
    h = s["h"] if s.get("h") else None
    dp = s["dp"]
    w = dict(zip(("w_1%", "w_half", "w_full"), (s["width_1pct"], s["width_half"], s["width_full"])))
    out = {"dp or dx [mm]": fmt(dp), "h [mm]": fmt(h), "lambda": fmt(s.get("lambda")),
           "peak": fmt(s["peak_damage"]), **{f"{k} [mm]": fmt(x) for k, x in w.items()},
           **{f"{k}/h": fmt(x / h) if h else "-" for k, x in w.items()},
           **{f"{k}/dp": fmt(x / dp) for k, x in w.items()},
           "opening [mm]": fmt(s["crack_opening"]), "D_damage [mJ/mm^2]": fmt(s["dissipated_damage"]),
           "D_numerical [mJ/mm^2]": fmt(s["dissipated_numerical"]), "centre strain": fmt(s["centre_strain"]),
           "centre stress [MPa]": fmt(s["centre_stress"]), "energy error": fmt(s["energy_error"], ".1e"),
           "wall [s]": fmt(s["wall_s"], ".3g")}
    return out


def run_tables(fe: dict[int, Any], sph: dict[str, Any], vel: str) -> list[tuple[str, list[list[str]]]]:
    """(title, rows) of each of :data:`RUN_TABLES` for the runs at ``vel``: the FE mesh study's (each named by its
    case at that velocity, ``fe-N`` or ``paper-fe-N``), then the SPH runs."""
    items = [(f"{pp.fe_base(vel)}-{n}", r) for n, r in sorted(fe.items())] + list(sph.items())
    values = [(name, r.summary["method"], _run_values(r.summary)) for name, r in items]
    return [(title, [["run", "method"] + cols] + [[name, method] + [v[c] for c in cols] for name, method, v in values])
            for title, cols in RUN_TABLES]


def _verdict_label(v: str) -> str:
    return f"**{v}**"


def _verdict_link(v: str, key: str) -> str:
    """The verdict, bold, linked to its evidence section (the heading of ``key``)."""
    return f"[{_verdict_label(v)}]({Doc.ref(key)})"


def _evidence_key(vel: str, k: int) -> str:
    return f"evidence-{vel}-{k}"


NL_KEY = "evidence-nonlocal"


def _pct(x) -> str:
    return "-" if x is None else number(100 * x, "+.1f", unit="%")


def _pair(a, b) -> str:
    return f"{fmt(a)} / {fmt(b)}"


def nonlocal_table(rows: list[dict]) -> list[list[str]]:
    head = ["run", "dim", "dp [mm]", "h [mm]", "l energy [mm]", "l/h", "l width_half [mm]", "drift energy",
            "drift width_half"] + [f"rel L2 {f}: vs nonlocal / vs exact" for f in NL_FIELDS]
    out = [head]
    for r in rows:
        out.append([str(r["case"]), str(r["dimension"]), fmt(r["dp"]), fmt(r["h"]), fmt(r["l"], ".4g"),
                    fmt(r["l"] / r["h"] if r["l"] is not None else None), fmt(r["l_width"], ".4g"),
                    _pct(r["drift"]["energy"]), _pct(r["drift"]["width_half"])]
                   + [_pair(r["rel_nonlocal"][f], r["rel_exact"][f]) for f in NL_FIELDS])
    return out


def mapping_rows(mapping: dict[str, Any]) -> list[list[str]]:
    """The mapping document's fits as a table: per dimension l/h (mean, CV) and l = a h + b dp + c."""
    rows = [["dimension", "runs", "l/h mean (energy)", "CV of l/h", "l/h mean (width_half)", "a", "b", "c [mm]",
             "residual std [mm]", "fitted on l [mm]", "h [mm]", "dp [mm]"]]
    for dim, f in sorted(mapping.get("fits", {}).items()):
        fit = f["fit"]
        wh = [x for x in f.get("l_over_h_by_criterion", {}).get("width_half", []) if x is not None]
        rows.append([f"{dim}D", str(f["n_runs"]), fmt(f["l_over_h_mean"]), f"{100 * f['l_over_h_cv']:.1f} %",
                     fmt(float(np.mean(wh)) if wh else None), fmt(fit["a"], ".4g"), fmt(fit["b"], ".4g"),
                     fmt(fit["c"], ".4g"), fmt(fit["residual_std"]),
                     f"{fmt(f['l_range'][0])} to {fmt(f['l_range'][1])}",
                     f"{fmt(f['h_range'][0])} to {fmt(f['h_range'][1])}",
                     f"{fmt(f['dp_range'][0])} to {fmt(f['dp_range'][1])}"])
    return rows


# -- figure captions ---------------------------------------------------------------------------------------------

EXACT_CAPTIONS = {  # file in exact/: caption
    "exact_u.png": "Exact solutions at 1.5 L/c_e, (a) elastic and (b) local softening: displacement u along the bar "
                   "(the paper's Fig. 3). In (b) u jumps at x = 0 by the crack opening 4v(t - t_c), t_c = L/c_e.",
    "exact_eps.png": "Exact solutions at 1.5 L/c_e: strain along the bar (Fig. 4). The strain of (b) is zero between "
                     "the unloading fronts and has a Dirac delta at x = 0 (the arrow), of weight the crack opening.",
    "exact_sigma.png": "Exact solutions at 1.5 L/c_e: stress along the bar (Fig. 5); the dotted line is the peak "
                       "stress M eps_i at which damage starts.",
    "exact_energies.png": "Exact solutions: external work W, kinetic K, elastic U and dissipated D energy per unit "
                          "cross-section against t / (L/c_e) (Fig. 6). D = 0 in both: the softening zone of (b) has "
                          "zero width.",
}
FIGURE_CAPTIONS = {  # kind of figure (file name without figNN_): what it shows
    "centre_stress_strain": "Stress against strain at the centre ({point}) over the whole run (left; a log strain "
                            "axis where the centre strains to many eps_f) and on 0 <= eps <= 1.5 eps_f (right), "
                            "with the material's loading curve (eq. 4-2).",
    "damage": "Damage omega along the bar axis near the centre at t = 1.5 L/c_e.",
    "displacement": "Displacement u along the bar at t = 1.5 L/c_e, with the {exact}.",
    "strain": "Strain along the bar at t = 1.5 L/c_e, with the {exact}; the axis is linear below eps_f and "
              "logarithmic above, so that the waves and the localised peak show at once (the exact Dirac delta at "
              "x = 0 is not drawn).",
    "stress": "Stress along the bar at t = 1.5 L/c_e, with the {exact}.",
    "internal_energy": "Internal energy per unit cross-section (elastic + dissipated by damage, solid) against "
                       "t / (L/c_e), the energy dissipated by damage (dotted) and the numerical dissipation "
                       "(viscosity and stabilisation, dashed), with the exact local solution.",
    "strain_strips": "Strain along the bar at t = 1.5 L/c_e as one colour strip per mesh, the whole bar and "
                     "|x| < 12 mm (colour clipped at eps_f): the strain localises in one element, as wide as dx.",
    "particles_damage": "The particles of the mid-plane near the centre at t = 1.5 L/c_e in their current "
                        "positions, coloured by damage (undamaged dark, fully damaged yellow).",
    "damage_history": "Peak damage (left) and width_half (right) against t / (L/c_e).",
}
ARTEFACTS = {  # method: the numerical artefacts a strain or stress profile shows, as its caption states them
    "fe": "Numerical artefact, not physics: the over- and undershoot behind the unloading fronts (|x| about "
          "30-50 mm, where the exact field is constant) is ringing of the discrete solution, the dispersion of a "
          "step front on the mesh, damped but not removed by the bulk viscosity.",
    "sph": "Numerical artefacts, not physics: the oscillations behind the unloading fronts (|x| below about 40 mm, "
           "where the exact field is constant) are ringing of the discrete solution, the dispersion of a step "
           "front on the particle lattice, damped but not removed by the artificial viscosity; the spikes at the "
           "first free particles next to the driven end layers (x = -100 and +100 mm) are a boundary artefact of "
           "the rigidly moving layers, not a stress concentration of the bar.",
}


def figure_caption(path: Path, head: str, velocity: str, method: str) -> str:
    """The caption of a figure of the FE mesh study (``method`` "fe") or of an SPH experiment ("sph") from its
    file name (``fig<N>_<kind>.png`` or ``<kind>.png``): ``head`` (which runs), what it shows, the paper's figure
    number, and the numerical artefacts of a strain or stress profile."""
    m = re.match(r"fig(\d+)_(.+)", path.stem)
    number, kind = (int(m.group(1)), m.group(2)) if m else (None, path.stem)
    exact = ("exact local solution" if velocity != PAPER else
             "exact solution (elastic: at 7e4 mm/s the continuum does not soften)")
    text = FIGURE_CAPTIONS.get(kind, kind.replace("_", " ") + ".").format(
        point=method_of(method).centre, exact=exact)
    out = f"{head}: {text[0].lower()}{text[1:]}" + (f" The paper's Fig. {number}." if number else "")
    if kind in ("strain", "stress"):
        out += " " + ARTEFACTS[method]
    return out


def evidence(doc: Doc, v: Verdict, key: str | None = None) -> None:
    """A verdict's heading (linkable by ``key``, :meth:`Doc.ref`), source and rule, its numbers and its table."""
    doc.h(3, f"{v.claim}: {_verdict_label(v.verdict)}", key)
    doc.p(f"Source: {v.source}. Rule: {v.rule}.")
    if v.numbers:
        doc.ul(v.numbers)
    if v.table:
        doc.table(v.table)


def _and(items) -> str:
    """"201, 401 and 801": the items of the plan a text names."""
    words = [f"{x:g}" for x in items]
    return ", ".join(words[:-1]) + " and " + words[-1] if len(words) > 1 else "".join(words)


def _dims_text(dims, apart: str = "apart") -> str:
    """"1D and 3D apart" (or "1D only" in quick mode): what a mapping's fit or figure holds."""
    return f"{dims[0]}D only" if len(dims) == 1 else " and ".join(f"{d}D" for d in dims) + f" {apart}"


def nonlocal_section(doc: Doc, root: Path, rows: list[dict], verdict: Verdict, calibrations, mapping,
                     study: dict | None, dims) -> None:
    """The section "SPH against the nonlocal solution": the reading, objectivity, the table, the verdict, the
    mapping, the figures."""
    figs = root / NONLOCAL_FIG_DIR
    doc.h(2, "SPH against the nonlocal solution")
    doc.p("The paper's thesis (Section 3.1, eqs. 3-1 and 3-2) is that SPH acts as a nonlocal integral "
          "regularisation, and it compares its SPH runs with a \"nonlocal solution\" it never defines: its Figs. "
          "3-6 label the local solutions \"local and nonlocal\". **Reading the paper's nonlocal solution as a "
          "converged nonlocal integral FE run is tlsph's reading, not the paper's**: explicit FE with damage "
          "driven by the nonlocal equivalent strain (Pijaudier-Cabot & Bazant 1987), the Gaussian weight of eq. "
          "3-2 with l its standard deviation (gauss weight), 801 elements (docs/nonlocal.md). Each SPH run of "
          "experiments 1-3 at 1e5 mm/s is calibrated against it (`tlsph calibrate`): l (energy) is the "
          f"characteristic length at which the nonlocal FE bar dissipates the same damage energy at "
          f"{cb.REPORT_TIME:g} L/c_e as the SPH run, l (width_half) the one at which it has the same width_half; "
          "the drift is (l(2) - l(1.35)) / l(1.5), l calibrated at 1.35, 1.5 and 2 L/c_e.")
    if study:
        doc.h(3, "The nonlocal solution is mesh-objective; the local one is not")
        doc.p("Spread = (max - min) / mean over the meshes, at 1.5 L/c_e (the `nl-fe-<n>-l<l>` cases; local FE: the "
              "mesh study runs, and the same meshes).")
        doc.table(objectivity_rows(study.get("meshes", {}), study.get("local")))
        doc.fig(figs / NONLOCAL_FIGS["objectivity"], "Nonlocal FE: dissipated damage energy and width_half at 1.5 "
                f"L/c_e against l on {_and(OBJECTIVITY_GRID_MESHES)} elements")
        doc.fig(figs / NONLOCAL_FIGS["elements"], "Dissipated damage energy at 1.5 L/c_e against the number of "
                f"elements: local FE and nonlocal FE (l = {_and(OBJECTIVITY_LENGTHS)} mm) side by side")
    doc.h(3, "Each SPH run against the nonlocal solution at its calibrated l and the exact local solution")
    if rows:
        doc.p("Relative L2 differences (tlsph.problem.measures.rel_l2, on the SPH axis points) at 1.5 L/c_e of the SPH "
              "profile against the nonlocal FE profile at the run's calibrated l (element-centre fields "
              "interpolated onto the SPH x) and against the exact local solution (which has no damage field: its "
              "damage is 1 at x = 0 only, so omega has no relative difference against it, \"-\"; the rule below "
              "uses distances, which it has).")
        doc.table(nonlocal_table(rows))
    else:
        doc.p("No calibrated SPH runs (the calibration did not run or failed): nothing to compare.")
    evidence(doc, verdict, NL_KEY)
    for exp in EXPERIMENTS:
        for dim in dims:
            doc.fig(figs / sph_nonlocal_fig(exp, dim), f"{EXPERIMENTS[exp][0]}, {dim}D, 1e5 mm/s: SPH strain and "
                    "damage at 1.5 L/c_e, the nonlocal FE profile at each run's calibrated l (dashed) and the exact "
                    "local solution; the strain axis is linear below eps_f and logarithmic above. "
                    + ARTEFACTS["sph"])
    doc.h(3, "The mapping between h and l")
    if mapping and mapping.get("fits"):
        doc.p(f"Least-squares fit l = a h + b dp + c over the calibrated runs ({mapping.get('reference')}, "
              f"criterion {mapping.get('criterion')}), {_dims_text(dims)}; the same mapping is written to "
              "`report/mapping.json` (read by `tlsph calibrate --material-length L --mapping FILE`). It holds for "
              "the SPH settings it assumes: " + ", ".join(f"{k} = {mapping['assumes'][k]}" for k in mp.SPH_SETTINGS
                                                          if k in mapping.get("assumes", {}))
              + f", v = {mapping.get('assumes', {}).get('velocity', float('nan')):g} mm/s, and only for l in the "
              "fitted range.")
        doc.table(mapping_rows(mapping))
    else:
        doc.p("No mapping (fewer than four calibrated runs in a dimension, or the calibration did not run).")
    drifts = {crit: [c.drift(crit) for c in calibrations] for crit in cb.CRITERIA}
    best, stats = stable_criterion(drifts)
    if best is not None:
        doc.p(f"**The stable criterion is {best}** (the smallest median |drift| of l over 1.35 .. 2 L/c_e; "
              + ("it is the default of `tlsph calibrate`" if best == cb.DEFAULT_CRITERION else
                 f"the default of `tlsph calibrate` is {cb.DEFAULT_CRITERION}") + "): "
              + "; ".join(f"{c}: median |drift| {100 * s['median_abs']:.1f} %, from {100 * s['min']:+.1f} % to "
                          f"{100 * s['max']:+.1f} % over {s['n']} runs" for c, s in stats.items()) + ".")
    doc.fig(figs / NONLOCAL_FIGS["mapping"], f"The mapping: calibrated l against h, {_dims_text(dims, 'markers')}, "
            "with the fit")


def claims_section(doc: Doc, per_vel: dict[str, list[Verdict]], nl_verdict: Verdict) -> None:
    """The table of claims and verdicts (both velocities; each verdict linked to its evidence) and the evidence
    sections of the per-velocity claims. ``per_vel``: velocity label -> the verdicts of :func:`verdicts_for`;
    ``nl_verdict``: the nonlocal claim's, whose evidence is in :func:`nonlocal_section`."""
    rows = [["claim", "source", "verdict at 1e5 mm/s", "verdict at 7e4 mm/s (overshoot-driven)"]]
    for k, (a, b) in enumerate(zip(per_vel[DEFAULT], per_vel[PAPER])):
        rows.append([a.claim, a.source, _verdict_link(a.verdict, _evidence_key(DEFAULT, k)),
                     _verdict_link(b.verdict, _evidence_key(PAPER, k))])
    rows.append([nl_verdict.claim, nl_verdict.source, _verdict_link(nl_verdict.verdict, NL_KEY),
                 "not applied (the calibration is at 1e5 mm/s, where the continuum softens)"])
    doc.h(2, "Claims and verdicts")
    doc.table(rows)
    doc.p("Verdicts: " + ", ".join(_verdict_label(v) for v in (HOLDS, PARTLY, FAILS, NOT_JUDGED))
          + "; each links to its evidence (the rule, the numbers and the table it was judged on). \"not applied\": "
          "the claim is not tested at that velocity (the row says why).")
    for vel in VELOCITIES:
        doc.h(2, f"Evidence at v = {vel} mm/s" + (" (the continuum does not soften: overshoot-driven)"
                                                 if vel == PAPER else ""))
        for k, v in enumerate(per_vel[vel]):
            evidence(doc, v, _evidence_key(vel, k))


def build(root: Path, quick: bool = False, fe_numbers: dict | None = None, wall_s: float | None = None,
          calibrations=None, mapping: dict | None = None, nonlocal_study: dict | None = None,
          nl_runs: dict | None = None) -> Doc:
    """The report of the reproduction in ``root``. ``calibrations`` (:class:`tlsph.paper.calibrate.Calibration` of the
    experiment runs at 1e5 mm/s), ``mapping`` (the mapping document) and ``nonlocal_study`` (the objectivity
    numbers: ``meshes`` l -> {elements -> {dissipated_damage, width_half}}, ``local`` elements -> energy) feed
    the section "SPH against the nonlocal solution"; without them its claim is not judged. ``nl_runs``: the
    :func:`nonlocal_runs` of the calibrations when the caller has read them already."""
    fe, sph = gather(root, quick)
    calibrations = list(calibrations or [])
    dims = experiment_dims(quick)
    doc = Doc(root, VERDICT_MARKS)
    doc.h(1, "Reproduction of Vignjevic et al. (2014), SPH as nonlocal regularisation")
    doc.p(f"Generated by `tlsph reproduce{' --quick' if quick else ''}` on {datetime.date.today().isoformat()}, "
          f"tlsph {__version__}, commit {git_commit() or 'unknown'}, {platform.platform()}"
          + (f"; reproduction wall time {wall_s:.0f} s" if wall_s else "") + ". Units: mm, tonne, s, N, MPa, mJ; "
          "energies per mm^2 of cross-section; times in L/c_e."
          + (" **Quick mode: 1D SPH twins and the FE study only; the 3D runs are not judged.**" if quick else ""))
    doc.toc()
    cfg = load_config(pp.fe_case(pp.FE_TEMPLATE_MESH))
    d = derive(cfg)
    m = cfg.material
    doc.h(2, "Inputs and the velocity check")
    doc.table([["quantity", "value"],
               ["density rho", f"{m.density:g} t/mm^3"], ["Young's modulus E", f"{m.young:g} MPa"],
               ["Poisson's ratio nu", f"{m.poisson:g}"], ["eps_i, eps_f", f"{m.eps_i:g}, {m.eps_f:g}"],
               ["constrained modulus M = E(1-nu)/((1+nu)(1-2nu))", f"{d.M:.6g} MPa"],
               ["c_e = sqrt(M/rho)", f"{d.c_e:.6g} mm/s"],
               ["paper's c_e (Section 4.2)", "7357730.67 mm/s = sqrt(E/(rho(1+nu)(1-2nu))): the (1-nu) of eq. 2-10 "
                                             "dropped"],
               ["bar 2L, L/c_e", f"{2 * d.L:g} mm, {d.t_c:.6g} s"],
               ["softening window eps_i c_e/2 < v < eps_i c_e", f"{m.eps_i * d.c_e / 2:.4g} < v < "
                                                                 f"{m.eps_i * d.c_e:.4g} mm/s"]])
    for vel in VELOCITIES:
        c = load_config(f"{pp.fe_base(vel)}-{pp.FE_TEMPLATE_MESH}")
        dd = derive(c)
        doc.p(f"v = {vel} mm/s: " + "; ".join(dd.velocity_lines(c)[1:]) + ". "
              + ("The continuum softens at the centre." if dd.softens else
                 "**The continuum cannot soften: 2v/c_e < eps_i. Any damage in a discrete run comes from the "
                 "overshoot behind a discrete step front.**"))
    doc.p("The paper compares its SPH results with a \"nonlocal solution\" (Figs. 3-6 and Section 4.3.2) that it "
          "never defines; this report compares them with the exact local solution and, in the section \"SPH "
          "against the nonlocal solution\", with a converged nonlocal integral FE run, which is tlsph's reading "
          "of that nonlocal solution.")

    per_vel = {vel: verdicts_for(fe[vel], sph[vel], vel, dims) for vel in VELOCITIES}
    nl_rows = nonlocal_rows(calibrations, nl_runs if nl_runs is not None else nonlocal_runs(root, calibrations))
    nl_verdict = judge_sph_closer_to_nonlocal(nl_rows)
    claims_section(doc, per_vel, nl_verdict)
    nonlocal_section(doc, root, nl_rows, nl_verdict, calibrations, mapping, nonlocal_study, dims)
    doc.h(2, "Every run")
    doc.p("Widths in mm (omega > 0.01, > half its peak, > 0.99 along the bar axis), divided by h and by dp; crack "
          "opening in mm; energies in mJ per mm^2 of cross-section; D_numerical = viscosity + stabilisation work. "
          "The 2D runs are not part of the paper's experiments and enter no rule.")
    _, with_2d = gather(root, quick, extra=True)
    for vel in VELOCITIES:
        doc.h(3, f"v = {vel} mm/s")
        for title, rows in run_tables(fe[vel], with_2d[vel], vel):
            doc.p(f"**{title}** (v = {vel} mm/s)")
            doc.table(rows)
        bar3d = bar3d_results(root, quick) if vel == DEFAULT else []
        if bar3d:
            rows = [mesh_study.bar_row(r) for r in bar3d]
            doc.p(f"**The 3D bar in hex8 beside line2** (v = {vel} mm/s). " + " ".join(mesh_study.bar3d_text(rows)))
            doc.table(mesh_study.bar3d_table(rows))
    doc.h(2, "Figures")
    doc.p("Every figure of the reproduction, as written under its folder (PNG; `tlsph reproduce --format pdf` or "
          "`svg` writes each also in that format beside it). Profiles are at t = 1.5 L/c_e, times in L/c_e, "
          "energies in mJ/mm^2 of cross-section.")
    doc.h(3, "Exact solutions (Figs. 3-6)")
    ex = root / pp.EXACT_DIR
    for name, cap in EXACT_CAPTIONS.items():
        doc.fig(ex / name, cap)
    fe_figs = sorted((root / pp.FE_DIR / pp.FE_FIGURES).glob("*.png"))
    if fe_figs:
        doc.h(3, "FE mesh study, v = 1e5 mm/s (Figs. 11-17)")
    for p in fe_figs:
        doc.fig(p, figure_caption(p, f"FE mesh study, v = {DEFAULT} mm/s", DEFAULT, "fe"))
    for vel in VELOCITIES:
        for exp in EXPERIMENTS:
            for dim in dims:
                figs = sorted((root / pp.FIGURES_DIR / pp.experiment_fig_dir(exp, dim, vel)).glob("*.png"))
                head = f"{EXPERIMENTS[exp][0]}, {dim}D, v = {vel} mm/s"
                if figs:
                    doc.h(3, head)
                for p in figs:
                    doc.fig(p, figure_caption(p, head, vel, "sph"))
    if fe_numbers and fe_numbers.get("table"):
        doc.p(f"The FE time-step and bulk-viscosity table (and, without --quick, the 3D bar in hex8 beside line2) "
              f"is in `{relpath(Path(fe_numbers['table']), root)}`.")
    return doc


def write(root: str | Path, quick: bool = False, fe_numbers: dict | None = None,
          wall_s: float | None = None, calibrations=None, mapping: dict | None = None,
          nonlocal_study: dict | None = None, nl_runs: dict | None = None) -> tuple[Path, Path]:
    """Write ``<root>/report/report.md`` and ``report.html``; returns their paths (the arguments: :func:`build`)."""

    root = Path(root)
    out = root / pp.REPORT_DIR
    out.mkdir(parents=True, exist_ok=True)
    doc = build(root, quick, fe_numbers, wall_s, calibrations, mapping, nonlocal_study, nl_runs)
    md, html = out / pp.REPORT_MD, out / pp.REPORT_HTML
    write_text_atomic(md, doc.markdown(out))
    write_text_atomic(html, doc.html("tlsph reproduction report"))
    return md, html
