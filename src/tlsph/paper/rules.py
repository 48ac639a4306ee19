"""The rules of the reproduction report: every claim of the paper judged by a stated rule, with the numbers behind it.

The rules are pure functions of run summaries and histories (``judge_*``), so tests can feed them constructed
inputs; :func:`verdicts_for` applies them to the loaded runs of one velocity. Unless stated, a rule is applied at
1e5 mm/s at t = 1.5 L/c_e; every verdict is repeated at the paper's 7e4 mm/s, where the continuum does not soften
and damage is driven by the overshoot behind the discrete wave fronts.

SPH against the nonlocal solution (issue 14): every experiment run at 1e5 mm/s calibrated by
:mod:`tlsph.paper.calibrate` is compared, field by field at 1.5 L/c_e, with the nonlocal FE profile at its calibrated l
and with the exact local solution (:func:`nonlocal_row`), and :func:`judge_sph_closer_to_nonlocal` judges the
claim that SPH is closer to the former; :func:`stable_criterion` says which calibration criterion is stable.

Verdicts: ``holds``, ``partly``, ``does not hold`` (and ``not judged`` when the runs it needs are missing), each
shown on a page as its :data:`VERDICT_MARKS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tlsph.paper.page import Mark, fmt
from tlsph.plan.paper import EXPERIMENT_RUNS, VELOCITIES, experiment_cases
from tlsph.problem import measures as ms

HOLDS, PARTLY, FAILS, NOT_JUDGED = "holds", "partly", "does not hold", "not judged"
VERDICT_MARKS = {  # verdict: how a page shows it (every judged report alike)
    HOLDS: Mark("v-holds", "#dff2df", "#0b5d0b"), PARTLY: Mark("v-partly", "#fff0cc", "#7a4f00"),
    FAILS: Mark("v-fails", "#fadcdc", "#9b0000"), NOT_JUDGED: Mark("v-not-judged", "#eee", "#555"),
}
VERDICT_CLASS = {v: m.css_class for v, m in VERDICT_MARKS.items()}


@dataclass
class Verdict:
    claim: str
    source: str  # where the paper makes it
    rule: str
    verdict: str
    numbers: list[str] = field(default_factory=list)  # lines of evidence
    table: list[list[str]] | None = None  # optional table, first row the header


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
        rows.append([str(n), fmt(s["dp"]), str(c), fmt(s["width_full"]), fmt(s["width_full"] / s["dp"]),
                     fmt(c * s["dp"])])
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
        rows.append([name, fmt(s["dp"]), fmt(s["h"]), str(c), fmt(s["width_full"])])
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
        rows.append([label, fmt(ts), fmt(tf)])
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
            rows.append([dim, fmt(s["lambda"]), fmt(s["h"]), fmt(s["width_half"]), fmt(s["width_1pct"]),
                         fmt(s["width_full"])])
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
            rows.append([dim, key, ", ".join(fmt(v) for v in vals), fmt(spread), fmt(allow),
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
        rows.append([name, fmt(s["h"]), fmt(r), fmt(s["width_half"] / s["h"]), fmt(s["width_1pct"] / s["h"])])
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
            rows.append([label, s.get("case") or "-", fmt(s["h"]), fmt(s["lambda"]), fmt(p), fmt(s["peak_damage"]),
                         fmt(tf), fmt(s["dissipated_damage"])])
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
        rows.append([f"FE {n}", fmt(s["dp"]), fmt(s["dissipated_damage"])])
    sph_ok = []
    notes = [f"FE: dissipated_damage {'falls' if fe_falls else 'does not fall'} strictly as dx falls"]
    for dim, runs in exp3.items():
        v = np.array([s["dissipated_damage"] for s in runs])
        rel = ms.relative_spread(v)
        sph_ok.append(rel <= 0.15)
        notes.append(f"SPH experiment 3 ({dim}): relative spread of dissipated_damage {rel:.1%} "
                     f"({'<=' if rel <= 0.15 else '>'} 15%)")
        for s in sorted(runs, key=lambda s: -s["dp"]):
            rows.append([f"SPH {dim} {s.get('case') or ''}".rstrip(), fmt(s["dp"]), fmt(s["dissipated_damage"])])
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
        table.append([str(r["case"]), str(r["dimension"]), fmt(r["l"])]
                     + ["inf" if ratios.get(f) == math.inf else fmt(ratios.get(f)) for f in NL_FIELDS]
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


# -- applied to the runs of one velocity ------------------------------------------------------------------------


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

