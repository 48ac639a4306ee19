"""The reproduction report: every claim of the paper judged by a stated rule, with the numbers behind it.

Written by ``tlsph reproduce`` as ``<out>/report/report.md`` and ``report.html``: the page is the Markdown rendered
by markdown-it-py, with a table of contents, each verdict coloured and linked to its evidence, and the figures
embedded with captions and alt text (PNG re-encoded with a small palette, so the page stands alone at a few MB). The rules are pure functions of run summaries and histories (``judge_*``), so tests can feed them
constructed inputs. Unless stated, a rule is applied at 1e5 mm/s at t = 1.5 L/c_e; every verdict is repeated at
the paper's 7e4 mm/s, where the continuum does not soften and damage is driven by the overshoot behind the
discrete wave fronts.

SPH against the nonlocal solution (issue 14): the paper's "nonlocal solution" is read, by tlsph, as a converged
nonlocal integral FE run (gauss weight, 801 elements). Every experiment run at 1e5 mm/s calibrated by
:mod:`tlsph.paper.calibrate` is compared, field by field at 1.5 L/c_e, with the nonlocal FE profile at its calibrated l
and with the exact local solution (:func:`nonlocal_row`), and :func:`judge_sph_closer_to_nonlocal` judges the
claim that SPH is closer to the former; the section also gives the mesh objectivity of the nonlocal FE, the
mapping l = a h + b dp + c and which calibration criterion is stable (:func:`stable_criterion`).

Verdicts: ``holds``, ``partly``, ``does not hold`` (and ``not judged`` when the runs it needs are missing).
"""

from __future__ import annotations

import base64
import datetime
import html as _html
import io
import math
import os
import platform
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from markdown_it import MarkdownIt
from PIL import Image

from tlsph import __version__
from tlsph.config import derive, load_config
from tlsph.driver.study import Manifest
from tlsph.io.results import git_commit, load_complete, write_text_atomic
from tlsph.paper import calibrate as cb
from tlsph.paper import mapping as mp
from tlsph.paper import mesh_study
from tlsph.plan import paper as pp
from tlsph.plan.paper import (
    CALIBRATE_DIR, DEFAULT, EXPERIMENT_RUNS, EXPERIMENTS, EXTRA_2D, NONLOCAL_FIG_DIR, NONLOCAL_FIGS, PAPER,
    REPORT_FE_MESHES, VELOCITIES, canonical, experiment_cases, experiment_dims, sph_nonlocal_fig,
)
from tlsph.problem import measures as ms
from tlsph.problem.analytic import Bar
from tlsph.problem.methods import method_of

HOLDS, PARTLY, FAILS, NOT_JUDGED = "holds", "partly", "does not hold", "not judged"


@dataclass
class Verdict:
    claim: str
    source: str  # where the paper makes it
    rule: str
    verdict: str
    numbers: list[str] = field(default_factory=list)  # lines of evidence
    table: list[list[str]] | None = None  # optional table, first row the header


def _fmt(x, spec=".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return format(float(x), spec)


def _grade(passed: list[bool]) -> str:
    if not passed:
        return NOT_JUDGED
    if all(passed):
        return HOLDS
    return PARTLY if any(passed) else FAILS


# -- the rules -------------------------------------------------------------------------------------------------


def judge_fe_localises(fe: dict[int, dict]) -> Verdict:
    """FE localises in a single element: the omega > 0.99 zone spans at most 3 elements at every mesh, so its
    length (at most 3 dx) is proportional to dx. ``fe``: mesh -> summary (with ``count_full``, ``width_full``,
    ``dp``)."""
    rows = [["elements", "dx [mm]", "count_full", "width_full [mm]", "width_full / dx", "count_full * dx [mm]"]]
    ok = []
    for n in sorted(fe):
        s = fe[n]
        c = s.get("count_full") or 0
        ok.append(1 <= c <= 3)
        rows.append([str(n), _fmt(s["dp"]), str(c), _fmt(s["width_full"]), _fmt(s["width_full"] / s["dp"]),
                     _fmt(c * s["dp"])])
    return Verdict("FE: strain softening is localised in a single element and cannot propagate",
                   "highlight 1; Section 4.3.1; conclusion",
                   "holds if the omega > 0.99 zone spans 1 to 3 elements at every mesh (its length then scales with "
                   "dx); partly if at some meshes; does not hold if at none", _grade(ok), [], rows)


def judge_sph_spreads(sph: dict[str, dict]) -> Verdict:
    """SPH does not localise: the omega > 0.99 zone spans at least 3 particles at every resolution."""
    rows = [["run", "dp [mm]", "h [mm]", "count_full", "width_full [mm]"]]
    ok = []
    for name, s in sph.items():
        c = s.get("count_full") or 0
        ok.append(c >= 3)
        rows.append([name, _fmt(s["dp"]), _fmt(s["h"]), str(c), _fmt(s["width_full"])])
    return Verdict("SPH: localisation due to strain softening is not present", "highlight 3; conclusion",
                   "holds if the omega > 0.99 zone spans at least 3 particles in every SPH run; partly if in some",
                   _grade(ok), [], rows)


def stress_hold_time(time_c, centre_stress, t_star_c: float = 1.0, frac: float = 0.1) -> float:
    """How long after t = L/c_e the centre keeps at least ``frac`` of its peak |stress| [units of L/c_e]."""
    t = np.asarray(time_c)
    s = np.abs(np.asarray(centre_stress))
    peak = float(s.max()) if s.size else 0.0
    if peak <= 0:
        return 0.0
    after = t >= t_star_c
    below = after & (s < frac * peak)
    if not np.any(below):
        return float(t[after].max() - t_star_c) if np.any(after) else 0.0
    return float(t[np.argmax(below)] - t_star_c)


def judge_waves_pass(pairs: dict[str, tuple[dict, dict]]) -> Verdict:
    """Waves pass through the SPH softening zone: after L/c_e the centre keeps >= 10 % of its peak stress longer in
    SPH than in FE at the same spacing. ``pairs``: label -> (SPH history, FE history), each with time_c,
    centre_stress."""
    rows = [["spacing", "SPH: time above 10% of peak [L/c_e]", "FE: time above 10% of peak [L/c_e]"]]
    ok = []
    for label, (hs, hf) in pairs.items():
        ts = stress_hold_time(hs["time_c"], hs["centre_stress"])
        tf = stress_hold_time(hf["time_c"], hf["centre_stress"])
        ok.append(ts > tf)
        rows.append([label, _fmt(ts), _fmt(tf)])
    return Verdict("Stress waves propagate through the SPH softening zone, not through the FE one",
                   "Sections 4.3.1-4.3.2; conclusion",
                   "holds if, after t = L/c_e, the centre keeps at least 10% of its peak stress longer in SPH than in "
                   "FE at every common spacing (dp = dx = 200/101, 200/151, 200/201 mm); partly if at some",
                   _grade(ok), [], rows)


def judge_width_grows_with_h(exp2: dict[str, list[dict]]) -> Verdict:
    """The SPH damage width grows with h: width_half increases with lambda in experiment 2 (each dimension)."""
    rows = [["dimension", "lambda", "h [mm]", "width_half [mm]", "width_1pct [mm]", "width_full [mm]"]]
    ok = []
    for dim, runs in exp2.items():
        runs = sorted(runs, key=lambda s: s["lambda"])
        w = [s["width_half"] for s in runs]
        ok.append(all(b > a for a, b in zip(w, w[1:])))
        for s in runs:
            rows.append([dim, _fmt(s["lambda"]), _fmt(s["h"]), _fmt(s["width_half"]), _fmt(s["width_1pct"]),
                         _fmt(s["width_full"])])
    return Verdict("The size of the softening zone is set by the smoothing length and grows with it",
                   "highlight 4; experiment 2", "holds if width_half increases strictly with lambda (fixed dp) in "
                   "experiment 2 in every dimension run; partly if in some", _grade(ok), [], rows)


def spread_rule(values: list[float], coarsest_dp: float) -> tuple[float, float, bool]:
    """(spread = max - min, allowance = max(15% of the mean, the coarsest dp), spread <= allowance)."""
    v = np.asarray(values, dtype=float)
    spread = float(v.max() - v.min())
    allow = max(0.15 * float(v.mean()), coarsest_dp)
    return spread, allow, spread <= allow


def judge_fixed_h_independent(exp3: dict[str, list[dict]]) -> Verdict:
    """At fixed h the width does not depend on dp: in experiment 3 the spread of width_1pct is at most the larger
    of 15 % (of the mean) and one coarsest dp; width_half and width_full are judged by the same rule, for
    information."""
    rows = [["dimension", "measure", "values (dp = 200/101, 200/151, 200/201 mm)", "spread [mm]", "allowed [mm]",
             "within"]]
    ok = []
    notes = []
    for dim, runs in exp3.items():
        runs = sorted(runs, key=lambda s: -s["dp"])
        coarsest = max(s["dp"] for s in runs)
        for key in ("width_1pct", "width_half", "width_full"):
            vals = [s[key] for s in runs]
            spread, allow, within = spread_rule(vals, coarsest)
            if key == "width_1pct":
                ok.append(within)
            else:
                notes.append(f"{dim}: {key} {'within' if within else 'outside'} the same rule")
            rows.append([dim, key, ", ".join(_fmt(v) for v in vals), _fmt(spread), _fmt(allow),
                         "yes" if within else "no"])
    return Verdict("For a fixed smoothing length the softening zone is independent of the particle spacing",
                   "highlight 5; experiment 3", "holds if in experiment 3 (h = 2.5 mm) the spread of width_1pct over "
                   "dp is at most max(15% of its mean, one coarsest dp) in every dimension run; partly if in some",
                   _grade(ok), notes, rows)


def judge_four_h(sph: dict[str, dict]) -> Verdict:
    """The damage zone is about 4h wide: width_full/h in [3, 5] for every run."""
    rows = [["run", "h [mm]", "width_full / h", "width_half / h", "width_1pct / h"]]
    ok = []
    for name, s in sph.items():
        r = s["width_full"] / s["h"]
        ok.append(3 <= r <= 5)
        rows.append([name, _fmt(s["h"]), _fmt(r), _fmt(s["width_half"] / s["h"]), _fmt(s["width_1pct"] / s["h"])])
    return Verdict("Damage is localised within a zone about 4h in size", "Figs. 24, 31, 38; experiment 3 (4h = 10 mm)",
                   "holds if width_full / h lies in [3, 5] for every SPH run; partly if for some", _grade(ok), [], rows)


def full_damage_time(time_c, peak_damage, level: float = 0.99) -> float | None:
    t = np.asarray(time_c)
    w = np.asarray(peak_damage)
    hit = w >= level
    return float(t[np.argmax(hit)]) if np.any(hit) else None


def judge_peak_falls_with_h(groups: dict[str, list[tuple[dict, dict]]]) -> Verdict:
    """Peak damage falls as h grows (experiment 2) and as the neighbours increase at fixed h (experiment 3).

    Judged on the history: the largest peak damage over the run, and, when it saturates at 1, the time the peak
    first reaches 0.99 (later = slower damage growth); dissipated_damage is reported. ``groups``: label ->
    [(summary, history)] ordered by increasing h (or neighbours)."""
    rows = [["group", "run", "h [mm]", "lambda", "max peak damage", "peak at 1.5 L/c_e", "t(peak >= 0.99) [L/c_e]",
             "dissipated_damage [mJ/mm^2]"]]
    grades = []
    for label, runs in groups.items():
        peaks = [float(np.max(h["peak_damage"])) for _, h in runs]
        tfull = [full_damage_time(h["time_c"], h["peak_damage"]) for _, h in runs]
        falls = all(b < a - 1e-6 for a, b in zip(peaks, peaks[1:]))
        saturated = all(p >= 0.99 for p in peaks)
        later = saturated and all(t is not None for t in tfull) and all(b > a for a, b in zip(tfull, tfull[1:]))
        grades.append(HOLDS if falls else (PARTLY if later else FAILS))
        for (s, h), p, tf in zip(runs, peaks, tfull):
            rows.append([label, s.get("case") or "-", _fmt(s["h"]), _fmt(s["lambda"]), _fmt(p), _fmt(s["peak_damage"]),
                         _fmt(tf), _fmt(s["dissipated_damage"])])
    if not grades:
        v = NOT_JUDGED
    elif all(g == HOLDS for g in grades):
        v = HOLDS
    elif all(g == FAILS for g in grades):
        v = FAILS
    else:
        v = PARTLY
    return Verdict("The peak damage falls as the smoothing length (or the number of neighbours) grows",
                   "experiments 2 and 3; summary of the experiments",
                   "per group: holds if the largest peak damage over the run falls strictly as h (exp. 2) or the "
                   "number of neighbours (exp. 3) grows; partly if every run saturates at omega = 1 but reaches 0.99 "
                   "strictly later as h grows; does not hold otherwise. Overall: holds if every group holds, does "
                   "not hold if none does better, partly otherwise", v, [], rows)


def judge_dissipation(fe: dict[int, dict], exp3: dict[str, list[dict]]) -> Verdict:
    """Local FE dissipates less and less as dx falls (Bazant & Belytschko: to zero), while SPH at fixed h does not:
    FE dissipated_damage falls strictly with dx, and in experiment 3 it varies by at most 15 % of its mean."""
    rows = [["run", "dp or dx [mm]", "dissipated_damage [mJ/mm^2]"]]
    fe_sorted = [fe[n] for n in sorted(fe)]
    dd = [s["dissipated_damage"] for s in fe_sorted]
    fe_falls = len(dd) > 1 and all(b < a for a, b in zip(dd, dd[1:]))
    for n, s in zip(sorted(fe), fe_sorted):
        rows.append([f"FE {n}", _fmt(s["dp"]), _fmt(s["dissipated_damage"])])
    sph_ok = []
    notes = [f"FE: dissipated_damage {'falls' if fe_falls else 'does not fall'} strictly as dx falls"]
    for dim, runs in exp3.items():
        v = np.array([s["dissipated_damage"] for s in runs])
        rel = ms.relative_spread(v)
        sph_ok.append(rel <= 0.15)
        notes.append(f"SPH experiment 3 ({dim}): relative spread of dissipated_damage {rel:.1%} "
                     f"({'<=' if rel <= 0.15 else '>'} 15%)")
        for s in sorted(runs, key=lambda s: -s["dp"]):
            rows.append([f"SPH {dim} {s.get('case') or ''}".rstrip(), _fmt(s["dp"]), _fmt(s["dissipated_damage"])])
    parts = [fe_falls, all(sph_ok) if sph_ok else False]
    return Verdict("Local FE dissipates less and less as the mesh is refined (mesh sensitivity); SPH at fixed h "
                   "does not", "highlight 2; Section 2.3 (Bazant & Belytschko); conclusion",
                   "holds if the FE dissipated_damage falls strictly as dx falls and, in experiment 3, the SPH "
                   "dissipated_damage varies by at most 15% of its mean in every dimension run; partly if one of "
                   "the two", _grade(parts), notes, rows)


# -- SPH against the nonlocal solution (issue 14) ----------------------------------------------------------------

NL_FIELDS = ("u", "eps", "sigma", "omega")
NL_JUDGED = ("eps", "omega")  # the fields in which a local and a nonlocal solution differ in kind
NL_CLAIM = "SPH behaves as a nonlocal integral regularisation: its profiles are closer to the nonlocal solution " \
           "than to the exact local one"


def _rms(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a**2))) if a.size else float("nan")


def nonlocal_row(cal, sph_profile, fe_profile, exact: dict[str, np.ndarray]) -> dict[str, Any]:
    """One row of the SPH-against-nonlocal table, from arrays only: the SPH axis profile (``x`` and the fields of
    :data:`NL_FIELDS`), the nonlocal FE profile at the calibrated l (element centres, interpolated onto the SPH x
    by np.interp; None when the run is not calibrated) and the exact local fields at the SPH x (``omega`` zero:
    the exact local damage is 1 at x = 0 only, a zone of zero width).

    ``d_nonlocal`` / ``d_exact``: RMS distance of the SPH field from each reference on the SPH points (the L2
    distance on equally weighted points over sqrt(n)); ``rel_*``: :func:`tlsph.problem.measures.rel_l2` against each
    reference (None where the reference is zero, the exact damage)."""
    x = np.asarray(sph_profile["x"], dtype=float)
    row: dict[str, Any] = {
        "case": cal.case, "dimension": cal.dimension, "dp": cal.dp, "h": cal.h, "l": cal.length,
        "l_width": cal.l.get("width_half", {}).get("1.5"),
        "drift": {"energy": cal.drift("energy"), "width_half": cal.drift("width_half")},
        "rel_nonlocal": {}, "rel_exact": {}, "d_nonlocal": {}, "d_exact": {},
    }
    for f in NL_FIELDS:
        s = np.asarray(sph_profile[f], dtype=float)
        ex = np.asarray(exact[f], dtype=float)
        row["d_exact"][f] = _rms(s - ex)
        row["rel_exact"][f] = ms.rel_l2(s, ex) if np.any(ex != 0) else None
        if fe_profile is None:
            row["d_nonlocal"][f] = row["rel_nonlocal"][f] = None
            continue
        nl = np.interp(x, np.asarray(fe_profile["x"], dtype=float), np.asarray(fe_profile[f], dtype=float))
        row["d_nonlocal"][f] = _rms(s - nl)
        row["rel_nonlocal"][f] = ms.rel_l2(s, nl) if np.any(nl != 0) else None
    return row


def closeness_ratio(d_nonlocal: float, d_exact: float) -> float:
    """d_nonlocal / d_exact (< 1: closer to the nonlocal solution); inf when only the exact one is matched
    exactly, 1 when both are."""
    if d_exact > 0:
        return d_nonlocal / d_exact
    return 1.0 if d_nonlocal == 0 else float("inf")


def judge_sph_closer_to_nonlocal(rows: list[dict]) -> Verdict:
    """SPH is closer to the calibrated nonlocal solution than to the exact local one: for every calibrated run,
    in strain and in damage, the RMS distance from the nonlocal FE profile is below that from the exact local
    profile. ``rows``: :func:`nonlocal_row` dicts (at least ``case``, ``dimension``, ``l``, ``d_nonlocal``,
    ``d_exact``)."""
    rule = ("for each SPH run at 1e5 mm/s calibrated by the energy criterion and each of the fields strain and "
            "damage (where the local and the nonlocal solution differ in kind: a Dirac delta and a zero-width "
            "crack against a finite zone), the RMS distance on the SPH axis points at 1.5 L/c_e of the SPH "
            "profile from the nonlocal FE profile at the run's calibrated l, d_nl, is compared with its distance "
            "from the exact local solution, d_ex (the same points, weights and units for both references, so "
            "neither reference's norm weights the comparison). Holds if d_nl < d_ex for every run in both "
            "fields; partly if for some (run, field) pairs; does not hold if for none; not judged without a "
            "calibrated run. The factor is the median over the runs of d_ex / d_nl, per field; displacement and "
            "stress are reported, not judged")
    head = ["run", "dim", "l [mm]"] + [f"{f}: d_nl / d_ex" for f in NL_FIELDS] + ["closer (eps, omega)"]
    table = [head]
    passed: list[bool] = []
    factors: dict[str, list[float]] = {f: [] for f in NL_FIELDS}
    skipped = []
    for r in rows:
        if r.get("l") is None or any(r["d_nonlocal"].get(f) is None for f in NL_JUDGED):
            skipped.append(str(r.get("case")))
            continue
        ratios = {f: closeness_ratio(r["d_nonlocal"][f], r["d_exact"][f]) for f in NL_FIELDS
                  if r["d_nonlocal"].get(f) is not None}
        ok = [ratios[f] < 1.0 for f in NL_JUDGED]
        passed += ok
        for f, q in ratios.items():
            factors[f].append(1.0 / q if q > 0 else float("inf"))
        table.append([str(r["case"]), str(r["dimension"]), _fmt(r["l"])]
                     + ["inf" if ratios.get(f) == math.inf else _fmt(ratios.get(f)) for f in NL_FIELDS]
                     + [", ".join("yes" if o else "no" for o in ok)])
    numbers = []
    for f in NL_FIELDS:
        v = np.asarray(factors[f], dtype=float)
        if v.size:
            # worded for either side: a factor below 1 means closer to the exact local solution
            numbers.append(f"{f}{' (judged)' if f in NL_JUDGED else ' (for information)'}: median factor d_ex / d_nl "
                           f"= {float(np.median(v)):.3g} (above 1: SPH is closer to the nonlocal solution than to "
                           f"the exact local one; range {float(v.min()):.3g} to {float(v.max()):.3g}, "
                           f"{int(np.sum(v > 1))} of {v.size} runs closer to the nonlocal one)")
    if skipped:
        numbers.append("not calibrated, left out: " + ", ".join(skipped))
    return Verdict(NL_CLAIM, "Section 3.1 (eqs. 3-1, 3-2); conclusion", rule, _grade(passed), numbers,
                   table if len(table) > 1 else None)


def stable_criterion(drifts: dict[str, list[float | None]]) -> tuple[str | None, dict[str, dict[str, float]]]:
    """The calibration criterion whose l moves least over 1.35 .. 2 L/c_e: the smallest median |drift|.
    ``drifts``: criterion -> drift of each run ((l(2) - l(1.35)) / l(1.5)); returns (criterion, statistics)."""
    stats = {}
    for crit, values in drifts.items():
        v = np.asarray([x for x in values if x is not None], dtype=float)
        if v.size:
            stats[crit] = {"median_abs": float(np.median(np.abs(v))), "min": float(v.min()), "max": float(v.max()),
                           "n": int(v.size)}
    best = min(stats, key=lambda c: stats[c]["median_abs"]) if stats else None
    return best, stats


def mapping_rows(mapping: dict[str, Any]) -> list[list[str]]:
    """The mapping document's fits as a table: per dimension l/h (mean, CV) and l = a h + b dp + c."""
    rows = [["dimension", "runs", "l/h mean (energy)", "CV of l/h", "l/h mean (width_half)", "a", "b", "c [mm]",
             "residual std [mm]", "fitted on l [mm]", "h [mm]", "dp [mm]"]]
    for dim, f in sorted(mapping.get("fits", {}).items()):
        fit = f["fit"]
        wh = [x for x in f.get("l_over_h_by_criterion", {}).get("width_half", []) if x is not None]
        rows.append([f"{dim}D", str(f["n_runs"]), _fmt(f["l_over_h_mean"]), f"{100 * f['l_over_h_cv']:.1f} %",
                     _fmt(float(np.mean(wh)) if wh else None), _fmt(fit["a"], ".4g"), _fmt(fit["b"], ".4g"),
                     _fmt(fit["c"], ".4g"), _fmt(fit["residual_std"]),
                     f"{_fmt(f['l_range'][0])} to {_fmt(f['l_range'][1])}",
                     f"{_fmt(f['h_range'][0])} to {_fmt(f['h_range'][1])}",
                     f"{_fmt(f['dp_range'][0])} to {_fmt(f['dp_range'][1])}"])
    return rows


def objectivity_rows(study: dict[int | float, dict[int, dict]], local: dict[int, float] | None = None
                     ) -> list[list[str]]:
    """Mesh objectivity: per l the dissipated damage energy and width_half on each mesh and their spread
    (max - min) / mean; ``study``: l -> {elements -> {"dissipated_damage", "width_half"}}; ``local``: the local
    FE energy per mesh, for comparison."""
    rows = [["model", "meshes", "dissipated_damage [mJ/mm^2]", "spread", "width_half [mm]", "spread"]]

    def spread(v):
        s = ms.relative_spread(v)
        return f"{100 * s:.2f} %" if len(v) > 1 and math.isfinite(s) else "-"

    for ell, runs in sorted(study.items()):
        n = sorted(runs)
        d = [runs[k]["dissipated_damage"] for k in n]
        w = [runs[k]["width_half"] for k in n]
        rows.append([f"nonlocal, l = {ell:g} mm", ", ".join(map(str, n)), ", ".join(_fmt(x, ".4g") for x in d),
                     spread(d), ", ".join(_fmt(x, ".4g") for x in w), spread(w)])
    if local:
        n = sorted(local)
        d = [local[k] for k in n]
        rows.append(["local", ", ".join(map(str, n)), ", ".join(_fmt(x, ".4g") for x in d), spread(d), "-", "-"])
    return rows


# -- gathering the runs ------------------------------------------------------------------------------------------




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


def verdicts_for(fe: dict[int, Any], sph: dict[str, Any], vel: str, dims) -> list[Verdict]:
    """All the rules for one velocity, from loaded results."""

    prefix = VELOCITIES[vel]
    S = {n: r.summary for n, r in sph.items()}
    out = [judge_fe_localises({n: r.summary for n, r in fe.items()}), judge_sph_spreads(S)]
    pairs = {}
    for template, n, *_ in EXPERIMENT_RUNS["exp1"]:  # dp = dx: the SPH spacings the FE study has too
        for dim in dims:
            name = prefix + template.format(d=dim)
            if name in sph and n in fe:
                pairs[f"200/{n} mm ({dim}D SPH)"] = (sph[name].history, fe[n].history)
    out.append(judge_waves_pass(pairs))

    def group(exp, dim):
        return [sph[n] for n in experiment_cases(exp, dim, vel) if n in sph]

    out.append(judge_width_grows_with_h({f"{d}D": [r.summary for r in group("exp2", d)] for d in dims
                                         if len(group("exp2", d)) == 3}))
    exp3 = {f"{d}D": [r.summary for r in group("exp3", d)] for d in dims if len(group("exp3", d)) == 3}
    out.append(judge_fixed_h_independent(exp3))
    out.append(judge_four_h(S))
    groups = {}
    for d in dims:
        g2 = sorted(group("exp2", d), key=lambda r: r.summary["h"])
        g3 = sorted(group("exp3", d), key=lambda r: r.summary["lambda"])
        if len(g2) == 3:
            groups[f"exp. 2, {d}D (h grows)"] = [(r.summary, r.history) for r in g2]
        if len(g3) == 3:
            groups[f"exp. 3, {d}D (neighbours grow)"] = [(r.summary, r.history) for r in g3]
    out.append(judge_peak_falls_with_h(groups))
    out.append(judge_dissipation({n: r.summary for n, r in fe.items()}, exp3))
    return out


# -- rendering ----------------------------------------------------------------------------------------------------
#
# Markdown (report.md) is the source; the HTML page (report.html) is that Markdown rendered by markdown-it-py
# (CommonMark with its table rule, raw HTML off, so every text is escaped), with heading anchors, a table of
# contents, verdicts coloured by CSS class, and figures as <figure> with alt text and a caption, embedded as PNG
# re-encoded with a small palette (Pillow) so that the page stands alone at a few MB.

VERDICT_CLASS = {HOLDS: "v-holds", PARTLY: "v-partly", FAILS: "v-fails", NOT_JUDGED: "v-not-judged"}
_VERDICT_CELL = re.compile(r"^\[?\*\*(" + "|".join(map(re.escape, VERDICT_CLASS)) + r")\*\*")
EMBED_COLOURS = 32  # palette of an embedded figure: a line plot needs few colours
CSS = (
    "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45;"
    "color:#222}h1,h2,h3{line-height:1.25}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:2em}"
    "h3{margin-top:1.6em}:target{scroll-margin-top:1em;background:#fffbe6}"
    ".table-wrap{overflow-x:auto;margin:.6em 0}table{border-collapse:collapse;font-size:88%}"
    "td,th{border:1px solid #bbb;padding:2px 6px;vertical-align:top}th{background:#eee;text-align:left}"
    "img{max-width:100%;height:auto}figure{margin:1.2em 0}figcaption{font-size:90%;color:#333;margin-top:.3em}"
    "code{background:#f4f4f4;padding:0 .2em}nav.toc{background:#f8f8f8;border:1px solid #ddd;padding:.4em 1em}"
    "nav.toc h2{margin-top:.4em;border:none}nav.toc ul{margin:.2em 0;padding-left:1.4em}nav.toc>ul>li{margin:.15em 0}"
    "b.verdict{padding:0 .3em;border-radius:3px}"
    "td.v-holds,b.v-holds{background:#dff2df;color:#0b5d0b}td.v-partly,b.v-partly{background:#fff0cc;color:#7a4f00}"
    "td.v-fails,b.v-fails{background:#fadcdc;color:#9b0000}"
    "td.v-not-judged,b.v-not-judged{background:#eee;color:#555}td.v-holds a,td.v-partly a,td.v-fails a,"
    "td.v-not-judged a{color:inherit}"
)


def slug(text: str, seen: dict[str, int]) -> str:
    """The anchor of a heading, as GitHub makes it (lower case, punctuation dropped, spaces to hyphens, "-1",
    "-2" ... on repeats), from its text without Markdown marks; ``seen`` counts the anchors so far."""
    s = re.sub(r"[^\w\- ]", "", re.sub(r"[*`]", "", text).strip().lower()).replace(" ", "-")
    n = seen.get(s, 0)
    seen[s] = n + 1
    return s if n == 0 else f"{s}-{n}"


def _markdown_it() -> MarkdownIt:
    """CommonMark with tables, raw HTML off; **bold** as <b> (with the verdict's class when it is one) and a
    table cell that holds a verdict classed by it."""
    md = MarkdownIt("commonmark", {"html": False}).enable("table")

    def strong_open(self, tokens, idx, options, env):
        nxt = tokens[idx + 1] if idx + 1 < len(tokens) else None
        cls = VERDICT_CLASS.get(nxt.content) if nxt is not None and nxt.type == "text" else None
        return f'<b class="verdict {cls}">' if cls else "<b>"

    def strong_close(self, tokens, idx, options, env):
        return "</b>"

    def td_open(self, tokens, idx, options, env):
        nxt = tokens[idx + 1] if idx + 1 < len(tokens) else None
        m = _VERDICT_CELL.match(nxt.content.strip()) if nxt is not None and nxt.type == "inline" else None
        if m:
            tokens[idx].attrSet("class", VERDICT_CLASS[m.group(1)])
        return self.renderToken(tokens, idx, options, env)

    md.add_render_rule("strong_open", strong_open)
    md.add_render_rule("strong_close", strong_close)
    md.add_render_rule("td_open", td_open)
    return md


def embed_png(path: Path) -> tuple[str, int | None, int | None]:
    """(base64 of the PNG to embed, width, height in pixels): the figure re-encoded with a palette of
    :data:`EMBED_COLOURS` colours (no dithering), or as it is when that is not smaller or Pillow cannot read it."""
    raw = Path(path).read_bytes()
    data, w, h = raw, None, None
    try:
        with Image.open(io.BytesIO(raw)) as im:
            im.load()
            w, h = im.size
            pal = im.convert("RGB").quantize(EMBED_COLOURS, method=Image.Quantize.FASTOCTREE,
                                             dither=Image.Dither.NONE)
        buf = io.BytesIO()
        pal.save(buf, "PNG", optimize=True)
        if len(buf.getvalue()) < len(raw):
            data = buf.getvalue()
    except (OSError, ValueError):  # not an image Pillow reads: embedded as it is
        pass
    return base64.b64encode(data).decode("ascii"), w, h


def _alt(caption: str) -> str:
    """A figure's alt text: its caption's first sentence, without Markdown marks."""
    first = re.split(r"(?<=[\w)])\.\s+(?=[A-Z])", caption.strip(), maxsplit=1)[0]
    return re.sub(r"[*`]", "", first).rstrip(".")


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


class Doc:
    """Blocks rendered to Markdown and to a standalone HTML page (figures embedded as base64 PNG).

    Headings get GitHub-style anchors; a heading given a ``key`` can be linked from any text as
    ``[text](#@key)`` (:meth:`ref`), resolved to its anchor when rendered. :meth:`toc` places the table of
    contents (headings of levels 2 and 3)."""

    def __init__(self, root: Path):
        self.blocks: list[tuple[str, Any]] = []
        self.root = root

    def h(self, level: int, text: str, key: str | None = None):
        self.blocks.append(("h", (level, text, key)))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def ul(self, items: list[str]):
        self.blocks.append(("ul", items))

    def table(self, rows: list[list[str]]):
        self.blocks.append(("table", rows))

    def toc(self):
        self.blocks.append(("toc", None))

    def fig(self, path: Path, caption: str, alt: str | None = None):
        if Path(path).is_file():
            self.blocks.append(("fig", (Path(path), caption, alt or _alt(caption))))

    @staticmethod
    def ref(key: str) -> str:
        """The link target of the heading with ``key``: ``f"[text]({Doc.ref(key)})"``."""
        return f"#@{key}"

    # the parts shared by both renderings

    def _anchors(self) -> tuple[dict[int, str], dict[str, str]]:
        """block index -> anchor of each heading; key -> anchor."""
        seen: dict[str, int] = {"contents": 1}
        ids, keys = {}, {}
        for i, (kind, b) in enumerate(self.blocks):
            if kind == "h":
                ids[i] = slug(b[1], seen)
                if b[2]:
                    keys[b[2]] = ids[i]
        return ids, keys

    def _md(self, kind: str, b, ids: dict[int, str], i: int) -> str:
        """The Markdown of one block but a figure's (the same in report.md and in the page)."""
        if kind == "h":
            return "#" * b[0] + " " + b[1]
        if kind == "p":
            return b
        if kind == "ul":
            return "\n".join(f"- {x}" for x in b)
        if kind == "table":
            lines = ["| " + " | ".join(map(_cell, b[0])) + " |", "|" + "---|" * len(b[0])]
            return "\n".join(lines + ["| " + " | ".join(map(_cell, r)) + " |" for r in b[1:]])
        if kind == "toc":
            out = []
            for j, (k, hb) in enumerate(self.blocks):
                if k == "h" and hb[0] in (2, 3):
                    text = re.sub(r"[\[\]]", "", hb[1])
                    out.append("  " * (hb[0] - 2) + f"- [{text}](#{ids[j]})")
            return "\n".join(out)
        raise ValueError(kind)

    def markdown(self, md_dir: Path) -> str:
        ids, keys = self._anchors()
        out, n = [], 0
        for i, (kind, b) in enumerate(self.blocks):
            if kind == "fig":
                n += 1
                rel = Path(_relpath(b[0], md_dir)).as_posix()
                alt = re.sub(r"([\[\]])", r"\\\1", b[2])
                out.append(f"![{alt}]({rel})\n\n*Figure {n}. {b[1].replace('*', chr(92) + '*')}*")
            elif kind == "toc":
                out.append("**Contents**\n\n" + self._md(kind, b, ids, i))
            else:
                out.append(_resolve(self._md(kind, b, ids, i), keys))
            out.append("")
        return "\n".join(out)

    def html(self, title: str) -> str:
        md = _markdown_it()
        ids, keys = self._anchors()
        e = _html.escape
        out = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
               "<meta name='viewport' content='width=device-width, initial-scale=1'>",
               f"<title>{e(title)}</title><style>{CSS}</style></head><body>"]
        n = 0
        for i, (kind, b) in enumerate(self.blocks):
            if kind == "h":
                out.append(f"<h{b[0]} id=\"{e(ids[i])}\">{md.renderInline(_resolve(b[1], keys))}</h{b[0]}>")
            elif kind == "fig":
                n += 1
                data, w, hgt = embed_png(b[0])
                size = f" width=\"{w}\" height=\"{hgt}\"" if w and hgt else ""
                out.append(f"<figure id=\"figure-{n}\"><img src=\"data:image/png;base64,{data}\" alt=\"{e(b[2])}\""
                           f"{size}><figcaption><b>Figure {n}.</b> {md.renderInline(b[1])}</figcaption></figure>")
            elif kind == "toc":
                out.append("<nav class=\"toc\" aria-label=\"Contents\"><h2 id=\"contents\">Contents</h2>"
                           + md.render(self._md(kind, b, ids, i)) + "</nav>")
            elif kind == "table":
                out.append("<div class=\"table-wrap\">" + md.render(_resolve(self._md(kind, b, ids, i), keys))
                           + "</div>")
            else:
                out.append(md.render(_resolve(self._md(kind, b, ids, i), keys)))
        out.append("</body></html>")
        return "\n".join(out)


def _resolve(text: str, keys: dict[str, str]) -> str:
    """Links to a heading's key (``](#@key)``) as links to its anchor."""
    return re.sub(r"\]\(#@([\w.-]+)\)", lambda m: f"](#{keys.get(m.group(1), m.group(1))})", text)


def _relpath(p: Path, start: Path) -> str:
    return os.path.relpath(p, start)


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
    out = {"dp or dx [mm]": _fmt(dp), "h [mm]": _fmt(h), "lambda": _fmt(s.get("lambda")),
           "peak": _fmt(s["peak_damage"]), **{f"{k} [mm]": _fmt(x) for k, x in w.items()},
           **{f"{k}/h": _fmt(x / h) if h else "-" for k, x in w.items()},
           **{f"{k}/dp": _fmt(x / dp) for k, x in w.items()},
           "opening [mm]": _fmt(s["crack_opening"]), "D_damage [mJ/mm^2]": _fmt(s["dissipated_damage"]),
           "D_numerical [mJ/mm^2]": _fmt(s["dissipated_numerical"]), "centre strain": _fmt(s["centre_strain"]),
           "centre stress [MPa]": _fmt(s["centre_stress"]), "energy error": _fmt(s["energy_error"], ".1e"),
           "wall [s]": _fmt(s["wall_s"], ".3g")}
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


# -- SPH against the nonlocal solution: reading the runs, the section -------------------------------------------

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


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:+.1f} %"


def _pair(a, b) -> str:
    return f"{_fmt(a)} / {_fmt(b)}"


def nonlocal_table(rows: list[dict]) -> list[list[str]]:
    head = ["run", "dim", "dp [mm]", "h [mm]", "l energy [mm]", "l/h", "l width_half [mm]", "drift energy",
            "drift width_half"] + [f"rel L2 {f}: vs nonlocal / vs exact" for f in NL_FIELDS]
    out = [head]
    for r in rows:
        out.append([str(r["case"]), str(r["dimension"]), _fmt(r["dp"]), _fmt(r["h"]), _fmt(r["l"], ".4g"),
                    _fmt(r["l"] / r["h"] if r["l"] is not None else None), _fmt(r["l_width"], ".4g"),
                    _pct(r["drift"]["energy"]), _pct(r["drift"]["width_half"])]
                   + [_pair(r["rel_nonlocal"][f], r["rel_exact"][f]) for f in NL_FIELDS])
    return out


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
                "L/c_e against l on 201, 401 and 801 elements")
        doc.fig(figs / NONLOCAL_FIGS["elements"], "Dissipated damage energy at 1.5 L/c_e against the number of "
                "elements: local FE and nonlocal FE (l = 2.5 and 5 mm) side by side")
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
    doc = Doc(root)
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
              f"is in `{_relpath(Path(fe_numbers['table']), root)}`.")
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
