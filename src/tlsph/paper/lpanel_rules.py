"""The rules of the L-panel study (issue 33): each claim that SPH's smoothing length acts as a nonlocal length on
Winkler's L-shaped panel, judged by a stated rule with the numbers behind it.

The rules are pure functions of per-run records, so that tests feed them constructed inputs at their edges; the
study's gathering turns each run folder into such a record. A record is a dict of numbers (units mm, N, mJ; a
2D body's forces and energies are totals over its thickness):

- ``run`` (its name), ``dp``, ``h`` (SPH; ``h_e`` the band's element size for FE), ``l`` (nonlocal FE);
- ``peak_force`` [N] and ``u_at_peak`` [mm] of the load strip's reaction against its displacement;
- ``energy``: the damage dissipation at u = 1 mm [mJ]; ``numerical``: artificial viscosity plus hourglass work
  at u = 1 mm [mJ];
- ``width_integral_<x>`` and ``width_half_<x>`` [mm]: the band's widths across the vertical segment at x = 150 and
  x = 50 mm (:func:`tlsph.problem.measures.band_widths`);
- ``ke_peak`` and ``ke_end``: kinetic energy over external work at the peak and at u = 1 mm [-];
- ``path``: the crack path (s, y) of :func:`tlsph.problem.measures.crack_path` (optional); ``g_f``: the damage
  dissipation over the thickness times the path's length [N/mm] (optional, shown beside the crack-band rule).

Verdicts and their marks are the paper report's (:mod:`tlsph.paper.rules`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from tlsph.paper.page import fmt
from tlsph.paper.rules import FAILS, HOLDS, NOT_JUDGED, Verdict, _grade
from tlsph.plan import lpanel as lp
from tlsph.problem.measures import path_distance, relative_spread

SEGMENTS = (150, 50)  # [mm] the x of the two vertical segments the band widths are measured across
WIDTHS = ("width_integral", "width_half")
WIDTH_SPREAD = 0.10  # sweep A: spread of a width over dp at most max(10 %, dp / w)
DOUBLING_RATIO, DOUBLING_TOL = 2.0, 0.20  # sweep B: width ratio per doubling of h, 2.0 +- 20 %
ENERGY_SPREAD, PEAK_SPREAD = 0.10, 0.05  # sweep A: dissipated energy and peak load over dp
PREDICT_ENERGY, PREDICT_PEAK = 0.15, 0.10  # nonlocal FE at the mapped l against SPH
CRACK_BAND_SPREAD, EXPERIMENT_TOL = 0.10, 0.15  # crack-band runs: over h; their peak against the experiment's
EXPERIMENT_PEAK = 7220.0  # [N] Winkler's test series A (../shared/data/lpanel/, tlsph.problem.winkler)
LOCAL_FE_DROP = 0.30  # local FE: its energy falls by at least 30 % from h_e = 5 to 1.25 mm
LOCAL_FE_MESHES = (max(lp.FE_MESHES), min(lp.FE_MESHES))  # [mm] the coarse and fine h_e it compares
NUMERICAL_SHARE = 0.05  # viscosity plus hourglass below 5 % of the damage dissipation
KE_SHARE = 0.02  # quasi-static: kinetic energy at most 2 % of the external work at the peak and at u = 1 mm


def pct(x: float | None) -> str:
    """A fraction as a percentage with one decimal ("-" for None or a non-finite value)."""
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.1f} %"


def width_key(measure: str, x: float) -> str:
    """The record key of a band width: ``width_integral_150``."""
    return f"{measure}_{x:g}"


def width_allowance(coarsest_dp: float, mean_width: float) -> float:
    """The spread a width may have over dp in sweep A: max(10 %, dp / w), dp the coarsest spacing (an interpolated
    width is good to about dp/2 at each end, so one dp over the mean width is what resolution alone can give)."""
    return max(WIDTH_SPREAD, coarsest_dp / mean_width if mean_width > 0 else math.inf)


def judge_band_dp_independent(sweep_a: Sequence[dict]) -> Verdict:
    """SPH's band width does not depend on dp at fixed h: on each segment and each width (integral and
    ``band_width_half``), the relative spread over sweep A is at most :func:`width_allowance`."""
    rows = [["segment x [mm]", "width", "values [mm] (dp " + ", ".join(fmt(r["dp"]) for r in sweep_a) + " mm)",
             "spread", "allowed", "within"]]
    ok = []
    if len(sweep_a) >= 2:
        coarsest = max(r["dp"] for r in sweep_a)
        for x in SEGMENTS:
            for m in WIDTHS:
                vals = [r.get(width_key(m, x)) for r in sweep_a]
                if any(v is None or not v > 0 for v in vals):  # no band across the segment in some run: no width
                    ok.append(False)
                    rows.append([f"{x:g}", m, ", ".join(fmt(v) for v in vals), "-", "-", "no (no band crossed)"])
                    continue
                spread, allow = relative_spread(vals), width_allowance(coarsest, float(np.mean(vals)))
                ok.append(spread <= allow)
                rows.append([f"{x:g}", m, ", ".join(fmt(v) for v in vals), pct(spread), pct(allow),
                             "yes" if ok[-1] else "no"])
    return Verdict("SPH: at fixed h the damage band's width does not depend on the particle spacing",
                   "issue 33, sweep A", f"holds if on both segments (x = 150 and 50 mm) the spread (max - min) / mean "
                   f"of the integral width and of band_width_half over sweep A is at most max({WIDTH_SPREAD:.0%}, "
                   "coarsest dp / mean width), a run without a band across a segment failing it; partly if some are; "
                   "not judged with fewer than two runs",
                   _grade(ok), [], rows)


def doubling_ratio(h0: float, w0: float, h1: float, w1: float) -> float:
    """The width ratio per doubling of h between two runs: (w1 / w0) ** (ln 2 / ln(h1 / h0)) (w1 / w0 itself when
    h1 = 2 h0)."""
    return (w1 / w0) ** (math.log(2.0) / math.log(h1 / h0))


def judge_band_follows_h(sweep_b: Sequence[dict]) -> Verdict:
    """SPH's band width follows h: between consecutive runs of sweep B (fixed h/dp, one eps_f), the width ratio
    per doubling of h is 2.0 +- 20 % on each segment and width."""
    runs = sorted(sweep_b, key=lambda r: r["h"])
    rows = [["segment x [mm]", "width", "h [mm]", "ratio per doubling of h", "within"]]
    ok = []
    for x in SEGMENTS:
        for m in WIDTHS:
            k = width_key(m, x)
            for a, b in zip(runs, runs[1:]):
                wa, wb = a.get(k), b.get(k)
                usable = wa is not None and wb is not None and wa > 0 and wb > 0 and b["h"] > a["h"]
                r = doubling_ratio(a["h"], wa, b["h"], wb) if usable else math.nan  # (nan: not within)
                ok.append(abs(r - DOUBLING_RATIO) <= DOUBLING_TOL * DOUBLING_RATIO)
                rows.append([f"{x:g}", m, f"{fmt(a['h'])} -> {fmt(b['h'])}", fmt(r), "yes" if ok[-1] else "no"])
    return Verdict("SPH: the damage band's width follows the smoothing length", "issue 33, sweep B",
                   f"holds if between consecutive h of sweep B every width ratio per doubling of h lies in "
                   f"{DOUBLING_RATIO:g} +- {DOUBLING_TOL:.0%}; partly if some do; not judged with fewer than two runs",
                   _grade(ok), [], rows)


def judge_energy_dp_independent(sweep_a: Sequence[dict]) -> Verdict:
    """SPH's dissipated energy at u = 1 mm does not depend on dp at fixed h (spread at most 10 %), nor its peak
    load (at most 5 %)."""
    rows = [["measure", "values", "spread", "allowed", "within"]]
    ok = []
    if len(sweep_a) >= 2:
        for key, unit, allow in (("energy", "mJ", ENERGY_SPREAD), ("peak_force", "N", PEAK_SPREAD)):
            vals = [r[key] for r in sweep_a]
            spread = relative_spread(vals)
            ok.append(spread <= allow)
            rows.append([f"{key} [{unit}]", ", ".join(fmt(v) for v in vals), pct(spread), pct(allow),
                         "yes" if ok[-1] else "no"])
    return Verdict("SPH: at fixed h the dissipated energy and the peak load do not depend on the particle spacing",
                   "issue 33, sweep A", f"holds if over sweep A the spread of the damage dissipation at u = 1 mm is at "
                   f"most {ENERGY_SPREAD:.0%} and that of the peak load at most {PEAK_SPREAD:.0%}; partly if one is",
                   _grade(ok), [], rows)


def relative_gap(value: float, reference: float) -> float:
    """|value - reference| / |reference| (inf for a zero reference)."""
    return abs(value - reference) / abs(reference) if reference != 0 else math.inf


def calibrated_length(grid: Sequence[tuple[float, float]], energy: float) -> float | None:
    """The 2D calibration of one SPH run: the nonlocal length l [mm] at which the nonlocal FE panel dissipates
    ``energy`` [mJ], D(l) interpolated linearly between the two grid runs (l, D) whose energies bracket it (the
    first such pair by l; D(l) is close to linear on the bar). None with fewer than two grid runs or when no pair
    brackets it: the grid does not reach that energy, and l is not extrapolated."""
    pts = sorted((float(v), float(d)) for v, d in grid)
    for (l0, d0), (l1, d1) in zip(pts, pts[1:]):
        if min(d0, d1) <= energy <= max(d0, d1):
            return l0 if d1 == d0 else l0 + (energy - d0) * (l1 - l0) / (d1 - d0)
    return None


def l_over_h_spread(pairs: Sequence[tuple[float, float]]) -> tuple[float, float] | None:
    """(mean, sample standard deviation) of l / h over calibrated runs (h, l) [mm]; None with fewer than two (one
    ratio has no spread to compare within)."""
    r = [v / h for h, v in pairs]
    if len(r) < 2:
        return None
    return float(np.mean(r)), float(np.std(r, ddof=1))


def judge_prediction(pairs: Sequence[tuple[dict, dict]], l_over_h_2d: tuple[float, float] | None = None,
                     l_over_h_bar: tuple[float, float] | None = None) -> Verdict:
    """The prediction: the nonlocal FE panel at the l the bar's mapping gives for an SPH run dissipates within 15 %
    of that run and peaks within 10 % of it; and the 2D calibrated l/h agrees with the bar's within their stated
    uncertainties (``(value, uncertainty)`` each: agreement when |a - b| <= u_a + u_b, the two intervals touch)."""
    rows = [["SPH run", "l [mm]", "energy SPH / FE [mJ]", "gap", "peak SPH / FE [N]", "gap", "within"]]
    ok = []
    for sph, fe in pairs:
        ge, gp = relative_gap(fe["energy"], sph["energy"]), relative_gap(fe["peak_force"], sph["peak_force"])
        ok.append(ge <= PREDICT_ENERGY and gp <= PREDICT_PEAK)
        rows.append([sph["run"], fmt(fe["l"]), f"{fmt(sph['energy'])} / {fmt(fe['energy'])}", pct(ge),
                     f"{fmt(sph['peak_force'])} / {fmt(fe['peak_force'])}", pct(gp), "yes" if ok[-1] else "no"])
    notes = []
    if l_over_h_2d is not None and l_over_h_bar is not None:
        (a, ua), (b, ub) = l_over_h_2d, l_over_h_bar
        agree = abs(a - b) <= ua + ub
        ok.append(agree)
        notes.append(f"l/h: 2D {fmt(a)} +- {fmt(ua)}, bar {fmt(b)} +- {fmt(ub)}: "
                     + ("they agree" if agree else f"they differ by {fmt(abs(a - b) - ua - ub)} beyond the two "
                        "uncertainties"))
    return Verdict("The bar's mapping predicts the nonlocal length that makes FE dissipate and peak as SPH does",
                   "issue 33, prediction", f"holds if for every SPH run the nonlocal FE panel at the mapped l "
                   f"dissipates within {PREDICT_ENERGY:.0%} and peaks within {PREDICT_PEAK:.0%} of it, and the 2D "
                   "calibrated l/h agrees with the bar's within their uncertainties; partly if some of these hold",
                   _grade(ok), notes, rows)


def judge_crack_band(runs: Sequence[dict], experiment_peak: float = EXPERIMENT_PEAK) -> Verdict:
    """The crack-band runs (eps_f set per h through the mapping): peak load and energy independent of h within
    10 %, and each peak within 15 % of the experiment's."""
    rows = [["run", "h [mm]", "peak [N]", "against the experiment", "energy [mJ]", "G_f measured [N/mm]"]]
    ok = []
    if len(runs) >= 2:
        ok += [relative_spread([r["peak_force"] for r in runs]) <= CRACK_BAND_SPREAD,
               relative_spread([r["energy"] for r in runs]) <= CRACK_BAND_SPREAD]
    for r in sorted(runs, key=lambda r: r["h"]):
        g = relative_gap(r["peak_force"], experiment_peak)
        ok.append(g <= EXPERIMENT_TOL)
        rows.append([r["run"], fmt(r["h"]), fmt(r["peak_force"]), pct(g), fmt(r["energy"]),
                     fmt(r.get("g_f")) if r.get("g_f") is not None else "-"])
    notes = []
    if len(runs) >= 2:
        notes.append(f"spread over h: peak {pct(relative_spread([r['peak_force'] for r in runs]))}, energy "
                     f"{pct(relative_spread([r['energy'] for r in runs]))}")
    return Verdict("Crack band in SPH: with eps_f set per h, the peak load and the energy do not depend on h and the "
                   "peak matches the experiment", "issue 33, crack-band runs",
                   f"holds if over h the spread of the peak load and of the energy are at most {CRACK_BAND_SPREAD:.0%} "
                   f"and every peak lies within {EXPERIMENT_TOL:.0%} of the experiment's {fmt(experiment_peak)} N; "
                   "partly if some of these hold", _grade(ok), notes, rows)


def judge_paths(sweep_a: Sequence[dict], fe: dict | None = None) -> Verdict:
    """The crack paths of sweep A lie within one h of each other and of the nonlocal FE's: the largest distance
    across each pair of paths over the stretch both cover (:func:`tlsph.problem.measures.path_distance`) is at most
    h (the SPH runs' h; sweep A holds h fixed)."""
    rows = [["pair", "largest distance [mm]", "over [mm]", "h [mm]", "within"]]
    ok = []
    runs = [r for r in sweep_a if r.get("path") is not None]
    others = runs + ([fe] if fe is not None and fe.get("path") is not None else [])
    if runs:
        h = max(r["h"] for r in runs)
        for i, a in enumerate(runs):
            for b in others[i + 1:]:
                d, over = path_distance(a["path"], b["path"])
                ok.append(d <= h)
                rows.append([f"{a['run']} / {b['run']}", fmt(d), fmt(over), fmt(h), "yes" if ok[-1] else "no"])
    return Verdict("The crack path does not depend on the particle spacing and is the nonlocal FE's",
                   "issue 33, crack paths", "holds if every pair of crack paths (the ridge of omega > 0.9) of sweep A, "
                   "and each against the nonlocal FE's, lies within one h over the stretch both cover; partly if "
                   "some pairs do", _grade(ok), [], rows)


def judge_local_fe_fails(local: dict[float, float], meshes: tuple[float, float] = LOCAL_FE_MESHES) -> Verdict:
    """The negative control: local FE's dissipated energy falls by at least 30 % from h_e = 5 to 1.25 mm (``local``:
    h_e -> energy [mJ]; ``meshes``: the coarse and fine h_e compared). If it does not, the study cannot tell a
    regularised result from an unregularised one, and the verdict says so (does not hold). Not judged without both
    meshes, or with no damage on the coarse one."""
    rows = [["h_e [mm]", "energy [mJ]"]] + [[fmt(h), fmt(local[h])] for h in sorted(local, reverse=True)]
    coarse_h, fine_h = meshes
    if coarse_h not in local or fine_h not in local or not local[coarse_h] > 0:
        return Verdict("Local FE is mesh-dependent (the study's negative control)", "issue 33, local FE",
                       f"needs the meshes h_e = {fmt(coarse_h)} and {fmt(fine_h)} mm, damage on the coarser",
                       NOT_JUDGED, [], rows)
    coarse, fine = local[coarse_h], local[fine_h]
    drop = 1.0 - fine / coarse
    ok = drop >= LOCAL_FE_DROP
    notes = [f"energy falls by {pct(drop)} from h_e = {fmt(coarse_h)} to {fmt(fine_h)} mm"]
    if not ok:
        notes.append("the study is not sensitive enough: local damage does not lose its energy with the mesh here, "
                     "so the objectivity verdicts above cannot tell regularisation from its absence")
    return Verdict("Local FE is mesh-dependent (the study's negative control)", "issue 33, local FE",
                   f"holds if the damage dissipation at u = 1 mm falls by at least {LOCAL_FE_DROP:.0%} from the "
                   "coarsest to the finest mesh", HOLDS if ok else FAILS, notes, rows)


def numerical_share(r: dict) -> float:
    """Artificial viscosity plus hourglass work over the damage dissipation [-] (inf with no damage)."""
    return r["numerical"] / r["energy"] if r["energy"] > 0 else math.inf


def numerically_clean(r: dict) -> bool:
    """Whether a run's viscosity plus hourglass work stays below 5 % of its damage dissipation."""
    return numerical_share(r) < NUMERICAL_SHARE


def judge_numerical(runs: Sequence[dict]) -> tuple[Verdict, bool]:
    """Numerical dissipation (viscosity plus hourglass) below 5 % of the damage dissipation in every run.
    Returns the verdict and whether the energy claims are reliable (False: the report marks them unreliable)."""
    rows = [["run", "numerical [mJ]", "damage [mJ]", "share", "below"]]
    ok = []
    for r in runs:
        ok.append(numerically_clean(r))
        rows.append([r["run"], fmt(r["numerical"]), fmt(r["energy"]), pct(numerical_share(r)),
                     "yes" if ok[-1] else "no"])
    verdict = NOT_JUDGED if not ok else HOLDS if all(ok) else FAILS  # all or nothing: one run spoils the energies
    v = Verdict("Numerical dissipation is small against the damage dissipation", "issue 33, ledger",
                f"holds if in every run artificial viscosity plus hourglass work stays below {NUMERICAL_SHARE:.0%} of "
                "the damage dissipation at u = 1 mm, does not hold otherwise, and then the energy claims are marked "
                "unreliable", verdict, [], rows)
    return v, bool(ok) and all(ok)


def quasi_static(r: dict) -> bool:
    """The quasi-static check of a run: kinetic energy at most 2 % of the external work at the peak and at
    u = 1 mm."""
    return r["ke_peak"] <= KE_SHARE and r["ke_end"] <= KE_SHARE

