"""The report of the L-panel study (issue 33): ``<out>/lpanel/report.md`` and ``report.html`` (:func:`write`), each
claim of :mod:`tlsph.paper.lpanel_rules` judged on the complete runs of the study folder, with the numbers behind
it, on the page of :mod:`tlsph.paper.page`.

The study folder ``root`` holds each run of :func:`tlsph.plan.lpanel.study_cases` in ``root/runs/<case>``; the
report reads whatever complete run is there (:func:`tlsph.io.folder.load_complete`; a folder without one is a
missing run) as the record of :func:`tlsph.paper.lpanel_gather.record`. A rule whose runs are missing is
"not judged", and the claims table says which runs it needs. The document: the study, the claims table (each
verdict linked to its evidence; energy claims marked unreliable where :func:`~tlsph.paper.lpanel_rules.
judge_numerical` fails on the runs they use), the evidence, the quasi-static check and the energy ledger of each
run, the records, and the figures of :mod:`tlsph.viz.lpanel` in ``root/figures/``.

The prediction reads the nonlocal FE runs at the l the bar's mapping gives for each SPH run and the 2D calibration
(the l at which the nonlocal panel dissipates what an SPH run does, interpolated on the plan's grid of lengths);
the bar's l/h is its fit's at the same (h, dp), from the caller (:func:`tlsph.paper.lpanel_study.main` passes the
shipped mapping's 1D fit).

Not in this report yet (its text says so too): the damage maps at the running peak (only the last frame, u = 1 mm,
is drawn); the 2D fit l = a h + b dp + c, which needs 7 distinct (h, dp) (the plan has 6: l/h only).

Units: mm, N, mJ (a 2D body's forces and energies are totals over its thickness).
"""

from __future__ import annotations

import datetime
import math
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tlsph import __version__
from tlsph.errors import InputError
from tlsph.io.atomic import write_text_atomic
from tlsph.io.folder import load_complete
from tlsph.io.provenance import git_commit
from tlsph.paper import lpanel_rules as lr
from tlsph.paper import lpanel_gather as lg
from tlsph.paper.lpanel_gather import CRACK_X_MAX, FREE, record
from tlsph.paper.page import Doc, fmt
from tlsph.paper.rules import FAILS, HOLDS, NOT_JUDGED, PARTLY, VERDICT_MARKS, Verdict
from tlsph.plan import lpanel as plan
from tlsph.problem import winkler
from tlsph.viz import lpanel as fig

RUNS_DIR = "runs"  # root/runs/<case>
FIG_DIR = "figures"  # root/figures/
FIGURES = {"load": "load_displacement.png", "damage": "damage_last_frame.png", "paths": "crack_paths.png",
           "widths": "widths_energy.png"}
TITLE = "L-shaped concrete panel: is SPH's smoothing length a nonlocal length?"


# -- the runs -----------------------------------------------------------------------------------------------------


@dataclass
class Run:
    """One planned run: its ``case``, its series (``group``, :data:`tlsph.viz.lpanel.GROUPS`), what the plan gives
    it (``planned``: dp, h [mm]; h_e [mm]; l [mm]), the complete Result in ``root/runs/<case>`` (None when missing)
    and its record (None when missing; ``error`` says why a run that is there gives none)."""

    case: str
    group: str
    planned: dict[str, float]
    res: Any = None
    rec: dict | None = None
    error: str | None = None
    ledger: dict[str, float] = field(default_factory=dict)


def planned_runs(quick: bool = False) -> list[Run]:
    """The runs of :func:`tlsph.plan.lpanel.study_cases` in its order, each with its series and planned values."""
    known: dict[str, tuple[str, dict]] = {}
    for dp, h in plan.SWEEP_A:
        known[plan.sph_case(dp, h)] = ("sph-a", {"dp": dp, "h": h})
    for dp, h in plan.SWEEP_B:
        known[plan.sph_case(dp, h)] = ("sph-b", {"dp": dp, "h": h})
    for dp, h in plan.CRACK_BAND:
        known[plan.crack_band_case(dp, h)] = ("sph-cb", {"dp": dp, "h": h})
    for h_e in plan.FE_MESHES:
        known[plan.local_case(h_e)] = ("fe-local", {"h_e": h_e})
        known[plan.nonlocal_case(h_e)] = ("fe-nonlocal", {"h_e": h_e, "l": plan.NONLOCAL_LENGTH})
    for h_e, v in plan.length_runs():
        known.setdefault(plan.nonlocal_case(h_e, v), ("fe-lengths", {"h_e": h_e, "l": v}))
    return [Run(c, *known[c]) for c in plan.study_cases(quick)]


def gather(root: Path, quick: bool = False) -> list[Run]:
    """The planned runs with what ``root/runs/<case>`` holds (see :class:`Run`)."""
    runs = planned_runs(quick)
    for r in runs:
        folder = root / RUNS_DIR / r.case
        r.res = load_complete(folder)
        if r.res is None:
            r.error = "no complete run" if folder.exists() else "not run"
            continue
        try:
            r.rec = record(r.res, r.case)
            r.ledger = lg.ledger(r.res)
        except (InputError, KeyError) as e:  # a folder that holds another case's run: reported, not judged
            r.rec, r.error = None, f"not a run of an lpanel case ({e})"
    return runs


def _present(runs: list[Run], group: str) -> list[Run]:
    return [r for r in runs if r.group == group and r.rec is not None]


INITIAL_FRACTION = 0.4  # the initial slope is fitted on the rise below this fraction of the peak (before cracking)


def initial_slope(u, F) -> float:
    """The initial slope of a load curve [N/mm]: F = k u fitted through the origin (least squares) on the points
    of the rise before the peak whose force is below :data:`INITIAL_FRACTION` of it (the first point with u > 0
    if none is); nan without such a point."""
    u, F = np.asarray(u, float), np.asarray(F, float)
    if not F.size:
        return math.nan
    k = int(np.argmax(F))
    rise = (np.arange(F.size) <= k) & (u > 0)
    pick = rise & (F <= INITIAL_FRACTION * F[k])
    if not pick.any():
        pick = rise & (np.cumsum(rise) == 1)
    if not pick.any():
        return math.nan
    return float(np.sum(u[pick] * F[pick]) / np.sum(u[pick] ** 2))


def plan_differences(r: Run) -> str:
    """"dp 20 (plan 10), h 40 (plan 20)": where the run read differs from the plan (a run made with overrides),
    empty when it does not."""
    rec = r.rec or {}
    out = []
    for k, v in r.planned.items():
        got = rec.get(k)
        if got is None or not math.isclose(float(got), v, rel_tol=1e-9):
            out.append(f"{k} {fmt(got)} (plan {fmt(v)})")
    return ", ".join(out)


# -- the claims ---------------------------------------------------------------------------------------------------



EXPERIMENT_PATH = ("The experiment's crack, in words (not digitised, not judged): published figures show it leaving "
                   "the re-entrant corner (250, 250) roughly horizontally and curving slightly upwards on its way to "
                   "the left edge (shared/data/lpanel/README.md).")


@dataclass
class Claim:
    """A judged claim: its verdict, ``needs`` (what runs it needs, said when it is not judged), whether it is an
    energy claim and, if so, whether the runs it uses keep numerical dissipation small (``reliable``)."""

    key: str
    verdict: Verdict
    needs: str = ""
    energy: bool = False
    reliable: bool | None = None
    unreliable_runs: list[str] = field(default_factory=list)


def _count(n: int) -> str:
    return "one run" if n == 1 else f"{n} runs"


def _needs(runs: list[Run], group: str, at_least: int, what: str) -> str:
    """What a claim on ``group`` needs: at least ``at_least`` of its runs; the planned ones missing (or, when the
    plan itself has too few, as in --quick, the full study's)."""
    planned = [r.case for r in runs if r.group == group]
    missing = [r.case for r in runs if r.group == group and r.rec is None]
    if len(planned) < at_least:
        full = [r.case for r in planned_runs(False) if r.group == group]
        return (f"needs at least {_count(at_least)} of {what} ({', '.join(full)}); "
                + ("this plan (--quick) has " + (", ".join(planned) if planned else "none of them")))
    return f"needs at least {_count(at_least)} of {what}; missing: " + (", ".join(missing) or "none")


def _reliability(c: Claim, recs: list[dict]) -> None:
    """An energy claim's reliability: :func:`~tlsph.paper.lpanel_rules.judge_numerical` on the runs it uses."""
    c.energy = True
    if c.verdict.verdict == NOT_JUDGED or not recs:
        return
    _, c.reliable = lr.judge_numerical(recs)
    c.unreliable_runs = [r["run"] for r in recs if not lr.numerically_clean(r)]


@dataclass
class Calibration:
    """One SPH run against the nonlocal FE panel: its record, the nonlocal run at the l the bar's mapping gives
    for it (None when missing) and the 2D calibrated l (None when the grid does not bracket its energy)."""

    sph: dict
    mapped_l: float
    mapped: dict | None
    calibrated_l: float | None


CALIBRATION_MESH = plan.length_mesh(min(plan.GRID_LENGTHS))  # [mm] the cells the D(l) points are read on


def calibration_points(runs: list[Run]) -> list[tuple[float, float, str]]:
    """The D(l) points the 2D calibration interpolates: (l [mm], energy at u = 1 mm [mJ], case) of every complete
    nonlocal run on the calibration mesh (the grid, the mapped lengths on that mesh and the meshes' l = 5 mm run)."""
    lengths = {v for h_e, v in plan.length_runs() if h_e == CALIBRATION_MESH} | {plan.NONLOCAL_LENGTH}
    by_case = {r.case: r.rec for r in runs if r.rec is not None}
    return [(v, by_case[c]["energy"], c) for v in sorted(lengths)
            if (c := plan.nonlocal_case(CALIBRATION_MESH, v)) in by_case]


def calibrations(runs: list[Run]) -> list[Calibration]:
    """Every complete SPH run's :class:`Calibration`: the mapped run by its case, the calibrated l by
    :func:`~tlsph.paper.lpanel_rules.calibrated_length` on :func:`calibration_points`."""
    by_case = {r.case: r.rec for r in runs if r.rec is not None}
    energies = [(v, e) for v, e, _ in calibration_points(runs)]
    out = []
    for r in _present(runs, "sph-a") + _present(runs, "sph-b"):
        key = (r.planned["dp"], r.planned["h"])
        out.append(Calibration(r.rec, plan.MAPPED_LENGTHS[key], by_case.get(plan.mapped_case(*key)),
                               lr.calibrated_length(energies, r.rec["energy"])))
    return out


def _prediction(pairs, l2d, lbar, why: str) -> Verdict:
    """The prediction's verdict; where the l/h half cannot be judged, a note says why and the claim holds at most
    partly (the energy and peak pairs alone do not make it)."""
    v = lr.judge_prediction(pairs, l2d, lbar)
    if pairs and l2d is None:
        v.numbers.append(f"l/h not judged: {why}")
        if v.verdict == HOLDS:
            v.verdict = PARTLY
    return v


def fit_length(fit: dict, h: float, dp: float) -> tuple[float, float]:
    """The bar's mapping at (h, dp) [mm]: l = a h + b dp + c and the standard error of that prediction,
    sqrt(x^T cov x + residual_std^2) with x = (h, dp, 1) (``fit``: a mapping's ``fits["1"]["fit"]``)."""
    x = np.array([h, dp, 1.0])
    var = float(x @ np.asarray(fit["cov"], float) @ x) + float(fit.get("residual_std", 0.0)) ** 2
    return fit["a"] * h + fit["b"] * dp + fit["c"], math.sqrt(max(var, 0.0))


def l_over_h_pair(cal: list[Calibration], fit: dict | None):
    """The l/h comparison of the prediction, over the SPH runs the grid calibrates: the 2D value (the mean of
    calibrated l / h, its standard error over the runs) and the bar's at the same (h, dp) (the mean of the fit's
    l / h and of its standard errors / h); (None, None, why) when it cannot be made."""
    done = [c for c in cal if c.calibrated_l is not None]
    if fit is None:
        return None, None, "the bar's mapping was not given to this report"
    if len(done) < 2:
        return None, None, f"{len(done)} SPH run(s) calibrated on the grid (two needed)"
    mean, sd = lr.l_over_h_spread([(c.sph["h"], c.calibrated_l) for c in done])
    bar = [fit_length(fit, c.sph["h"], c.sph["dp"]) for c in done]
    b = float(np.mean([v / c.sph["h"] for (v, _), c in zip(bar, done)]))
    ub = float(np.mean([se / c.sph["h"] for (_, se), c in zip(bar, done)]))
    return (mean, sd / math.sqrt(len(done))), (b, ub), ""


def judge(runs: list[Run], bar_fit: dict | None = None) -> tuple[list[Claim], Verdict]:
    """Every claim of :mod:`tlsph.paper.lpanel_rules` on the runs present, in the issue's order, and the verdict of
    the numerical dissipation over all runs (itself the last claim too). ``bar_fit``: the bar's 1D mapping fit (a
    mapping's ``fits["1"]["fit"]``: a, b, c, cov, residual_std) for the prediction's l/h comparison."""
    cal = calibrations(runs)
    pairs = [(c.sph, c.mapped) for c in cal if c.mapped is not None]
    l2d, lbar, why = l_over_h_pair(cal, bar_fit)
    a = [r.rec for r in _present(runs, "sph-a")]
    b = [r.rec for r in _present(runs, "sph-b")]
    cb = [r.rec for r in _present(runs, "sph-cb")]
    local = {r.rec["h_e"]: r.rec["energy"] for r in _present(runs, "fe-local")}
    nonlocal_fe = sorted((r.rec for r in _present(runs, "fe-nonlocal")), key=lambda x: x["h_e"])
    # the crack paths of sweep A are compared with the finest nonlocal FE mesh's (the converged reference)
    fe_ref = nonlocal_fe[0] if nonlocal_fe else None
    claims = [
        Claim("band_dp", lr.judge_band_dp_independent(a), _needs(runs, "sph-a", 2, "sweep A")),
        Claim("band_h", lr.judge_band_follows_h(b), _needs(runs, "sph-b", 2, "sweep B")),
        Claim("energy_dp", lr.judge_energy_dp_independent(a), _needs(runs, "sph-a", 2, "sweep A")),
        Claim("prediction", _prediction(pairs, l2d, lbar, why),
              _needs(runs, "fe-lengths", 1, "the nonlocal FE runs at the grid's and the mapped lengths (each SPH "
                     "run its mapped one; two SPH runs the grid calibrates for l/h)")),
        Claim("crack_band", lr.judge_crack_band(cb), _needs(runs, "sph-cb", 2, "the crack-band runs")),
        Claim("paths", lr.judge_paths(a, fe_ref),
              _needs(runs, "sph-a", 1, "sweep A") + " (and two paths: two runs of sweep A, or one and a nonlocal "
              "FE run)"),
        Claim("local_fe", lr.judge_local_fe_fails(local), _needs(runs, "fe-local", 2, "local FE")),
    ]
    by = {c.key: c for c in claims}
    _reliability(by["energy_dp"], a)
    _reliability(by["local_fe"], [r.rec for r in _present(runs, "fe-local")])
    _reliability(by["prediction"], [x for sph, fe in pairs for x in (sph, fe)]
                 + [r.rec for r in runs if r.rec is not None and r.case in {c for *_, c in calibration_points(runs)}])
    _reliability(by["crack_band"], cb)
    allrec = [r.rec for r in runs if r.rec is not None]
    numerical, _ = lr.judge_numerical(allrec)
    claims.append(Claim("numerical", numerical, "needs at least one complete run"))
    return claims, numerical


# -- the document -------------------------------------------------------------------------------------------------


def _newton(x: float | None) -> str:
    """A force [N] to the newton: 7219, not 7.22e+03."""
    return fmt(x, ".0f")


def _label(v: str) -> str:
    return f"**{v}**"


def _key(c: Claim) -> str:
    return f"evidence-{c.key}"


def _numbers(c: Claim, limit: int = 6) -> str:
    """The claims table's numbers of a verdict: its notes, then its table's rows (each as "cell / cell / ...",
    at most ``limit``; the evidence has them all); a claim not judged: what it needs."""
    v = c.verdict
    if v.verdict == NOT_JUDGED:
        return c.needs
    parts = list(v.numbers)
    rows = (v.table or [])[1:]
    head = (v.table or [[]])[0]
    parts += [f"{row[0]}: " + ", ".join(f"{h} {x}" for h, x in zip(head[1:], row[1:])) for row in rows[:limit]]
    if len(rows) > limit:
        parts.append(f"... {len(rows) - limit} more rows in the evidence")
    return "; ".join(parts)


def _reliability_text(c: Claim) -> str:
    if not c.energy:
        return "-"
    if c.reliable is None:
        return "not judged"
    if c.reliable:
        return "reliable"
    return (f"**unreliable**: numerical dissipation >= {lr.NUMERICAL_SHARE:.0%} of the damage dissipation in "
            + ", ".join(c.unreliable_runs))


def claims_section(doc: Doc, claims: list[Claim]) -> None:
    rows = [["claim", "rule", "verdict", "numbers", "energy claim: reliable?"]]
    for c in claims:
        rows.append([c.verdict.claim, c.verdict.rule, f"[{_label(c.verdict.verdict)}]({Doc.ref(_key(c))})",
                     _numbers(c), _reliability_text(c)])
    doc.h(2, "Claims and verdicts")
    doc.table(rows)
    doc.p("Verdicts: " + ", ".join(_label(v) for v in (HOLDS, PARTLY, FAILS, NOT_JUDGED)) + "; each links to its "
          "evidence. An energy claim (the dissipated energy enters its rule) is marked **unreliable** when "
          f"artificial viscosity plus hourglass work reaches {lr.NUMERICAL_SHARE:.0%} of the damage dissipation at "
          "u = 1 mm in any run it uses (the rule of the last claim, applied to those runs), whatever its verdict.")
    doc.h(2, "Evidence")
    for c in claims:
        v = c.verdict
        doc.h(3, f"{v.claim}: {_label(v.verdict)}", _key(c))
        doc.p(f"Source: {v.source}. Rule: {v.rule}."
              + (f" Not judged: {c.needs}." if v.verdict == NOT_JUDGED else "")
              + (f" Energy claim: {_reliability_text(c)}." if c.energy and c.reliable is not None else ""))
        if v.numbers:
            doc.ul(v.numbers)
        if v.table and len(v.table) > 1:
            doc.table(v.table)
        if c.key == "paths":
            doc.p(EXPERIMENT_PATH)


def quasi_static_rows(runs: list[Run]) -> list[list[str]]:
    rows = [["run", "KE / W at the peak", "KE / W at u = 1 mm", f"both <= {lr.KE_SHARE:.0%}"]]
    for r in runs:
        if r.rec is None:
            continue
        ok = lr.quasi_static(r.rec)
        rows.append([r.case, lr.pct(r.rec["ke_peak"]), lr.pct(r.rec["ke_end"]),
                     _label(HOLDS) if ok else _label(FAILS) + ": not quasi-static"])
    return rows


def ledger_rows(runs: list[Run]) -> list[list[str]]:
    rows = [["run", "external work [mJ]", "kinetic [mJ]", "damage [mJ]", "artificial viscosity [mJ]",
             "hourglass [mJ]", "numerical / damage", f"below {lr.NUMERICAL_SHARE:.0%}"]]
    for r in runs:
        if r.rec is None:
            continue
        g = r.ledger
        share = lr.numerical_share(r.rec)
        rows.append([r.case, fmt(g["external"]), fmt(g["kinetic"]), fmt(g["damage"]), fmt(g["viscosity"]),
                     fmt(g["hourglass"]), lr.pct(share),
                     _label(HOLDS) if share < lr.NUMERICAL_SHARE else _label(FAILS)])
    return rows


def calibration_rows(runs: list[Run]) -> list[list[str]]:
    """The prediction and the 2D calibration per SPH run: its energy and peak, the nonlocal FE run at its mapped l,
    the l the grid calibrates and l/h."""
    rows = [["SPH run", "h [mm]", "dp [mm]", "energy at 1 mm [mJ]", "peak [N]", "mapped l [mm]",
             "FE at mapped l: energy [mJ], peak [N]", "calibrated l [mm]", "l / h"]]
    points = calibration_points(runs)
    for c in calibrations(runs):
        fe = c.mapped
        rows.append([c.sph["run"], fmt(c.sph["h"]), fmt(c.sph["dp"]), fmt(c.sph["energy"]),
                     _newton(c.sph["peak_force"]), fmt(c.mapped_l),
                     f"{fmt(fe['energy'])}, {_newton(fe['peak_force'])}" if fe else "not run",
                     fmt(c.calibrated_l) if c.calibrated_l is not None else _uncalibrated(c, points),
                     fmt(c.calibrated_l / c.sph["h"]) if c.calibrated_l is not None else "-"])
    return rows


def _uncalibrated(c: Calibration, points) -> str:
    """Why an SPH run has no calibrated l: no grid run yet, or its energy below or above the points'."""
    if len(points) < 2:
        return f"grid not run ({len(points)} of {len(plan.GRID_LENGTHS)} points)"
    lo, hi = min(e for _, e, _ in points), max(e for _, e, _ in points)
    return "below the grid's energies" if c.sph["energy"] < lo else (
        "above the grid's energies" if c.sph["energy"] > hi else "not bracketed")


def record_tables(runs: list[Run]) -> tuple[list[list[str]], list[list[str]]]:
    """The records as two tables (discretisation and load; widths and path), one row per planned run (a missing
    one: why)."""
    peak = lr.EXPERIMENT_PEAK
    a = [["run", "series", "dp [mm]", "h [mm]", "h_e [mm]", "l [mm]", "peak F [N]", "peak / measured",
          "u at peak [mm]", "initial slope [kN/mm]", "u reached [mm]", "differs from the plan"]]
    b = [["run", "width_integral x=150 [mm]", "width_half x=150 [mm]", "width_integral x=50 [mm]",
          "width_half x=50 [mm]", "crack path x range [mm]", "crack path y at its ends [mm]"]]
    for r in runs:
        series = fig.GROUPS[r.group][0].split(" (")[0]
        if r.rec is None:
            a.append([r.case, series] + ["-"] * 9 + [r.error or "missing"])
            continue
        x = r.rec
        lc = r.res.probes[lg.LOAD_PROBE]
        a.append([r.case, series, fmt(x["dp"]), fmt(x["h"]), fmt(x["h_e"]), fmt(x["l"]), _newton(x["peak_force"]),
                  fmt(x["peak_force"] / peak), fmt(x["u_at_peak"]),
                  fmt(initial_slope(lc["displacement"], lc["force"]) / 1e3), fmt(x["u_end"]) + ("" if x["reached_u_end"]
                                                                                          else " (not 1 mm)"),
                  plan_differences(r) or "-"])
        p = x.get("path")
        has = p is not None and len(p[0])
        b.append([r.case] + [fmt(x[lr.width_key(m, s)]) for s in lr.SEGMENTS for m in lr.WIDTHS]
                 + ([f"{fmt(p[0][0])} to {fmt(p[0][-1])}", f"{fmt(p[1][0])}, {fmt(p[1][-1])}"] if has
                    else ["no omega > 0.9", "-"]))
    return a, b


# -- the figures --------------------------------------------------------------------------------------------------


def _short(r: Run) -> str:
    """A run's label in the figures: its case without the common prefix."""
    return r.case.removeprefix("lpanel-")


def damage_map(r: Run) -> fig.DamageMap | None:
    """The damage of a run's last frame (FE: mesh cells; SPH: free particles at reference positions), or None."""
    res = r.res
    title = f"{_short(r)}, u = {fmt(r.rec['u_end'])} mm"
    if len(res.mesh):
        _, f = res.mesh[-1]
        return fig.DamageMap(title, r.group, np.asarray(f["omega"]), points=np.asarray(res.mesh.points),
                             cells=np.asarray(res.mesh.cells))
    if len(res.snapshots):
        _, f = res.snapshots[-1]
        free = np.asarray(f["kind"]) == FREE
        return fig.DamageMap(title, r.group, np.asarray(f["omega"])[free], X=np.asarray(f["X"])[free][:, :2],
                             dp=float(r.rec["dp"]))
    return None


WIDTH_NAMES = {"width_integral": "integral width", "width_half": "width_half"}


def _series(runs: list[Run], group: str, xkey: str, label: str) -> list[fig.Series]:
    rs = sorted(_present(runs, group), key=lambda r: r.rec[xkey])
    if not rs:
        return []
    widths = {f"{WIDTH_NAMES[m]}, x = {s} mm": [r.rec[lr.width_key(m, s)] for r in rs]
              for s in lr.SEGMENTS for m in lr.WIDTHS}
    return [fig.Series(label, group, [r.rec[xkey] for r in rs], widths, [r.rec["energy"] for r in rs])]


def figures(root: Path, runs: list[Run]) -> dict[str, Path]:
    """Write the four figures (:data:`FIGURES`) into ``root/figures/``; returns their paths by key."""
    out = root / FIG_DIR
    # the grid's and the mapped lengths' runs are read by the calibration table; the figures show the series
    done = [r for r in runs if r.rec is not None and r.group != "fe-lengths"]
    curves = []
    for r in done:
        lc = r.res.probes[lg.LOAD_PROBE]
        curves.append(fig.Curve(_short(r), r.group, np.asarray(lc["displacement"]), np.asarray(lc["force"])))
    paths = {"load": fig.load_curves_png(curves, out / FIGURES["load"], winkler.series_a())}
    maps = [m for m in (damage_map(r) for r in done) if m is not None]
    paths["damage"] = fig.damage_maps_png(maps, out / FIGURES["damage"], "last frame (u = 1 mm)")
    cracks = [(_short(r), r.group, r.rec["path"][0], r.rec["path"][1]) for r in done
              if r.rec.get("path") is not None and len(r.rec["path"][0])]
    paths["paths"] = fig.crack_paths_png(cracks, out / FIGURES["paths"])
    columns = [("SPH sweep A (h fixed)", "particle spacing dp [mm]", _series(runs, "sph-a", "dp", "SPH sweep A")),
               ("SPH sweep B (h/dp fixed)", "smoothing length h [mm]", _series(runs, "sph-b", "h", "SPH sweep B")),
               ("FE meshes", "element size in the band h$_e$ [mm]",
                _series(runs, "fe-local", "h_e", "local FE") + _series(runs, "fe-nonlocal", "h_e", "nonlocal FE"))]
    paths["widths"] = fig.widths_energy_png(columns, out / FIGURES["widths"])
    return paths


# -- the report ---------------------------------------------------------------------------------------------------


def _study_text(quick: bool) -> str:
    a = ", ".join(f"dp {fmt(dp)} mm" for dp, _ in plan.SWEEP_A)
    b = ", ".join(f"h {fmt(h)} mm" for _, h in plan.SWEEP_B)
    m = ", ".join(f"{fmt(h)} mm" for h in plan.FE_MESHES)
    return (
        "Winkler's L-shaped concrete panel (500 x 500 mm, the quarter x > 250, y < 250 mm removed, 100 mm thick, "
        "plane stress) is clamped along its lower edge and its load strip (y = 250 mm, 470 <= x <= 500 mm) is pushed "
        "up to 1 mm; the crack starts at the re-entrant corner and chooses its own path. The study asks whether "
        "SPH's smoothing length h acts there as the nonlocal length l does in FE. "
        f"**Sweep A** holds h = {fmt(plan.SWEEP_A[0][1])} mm and varies the particle spacing ({a}): band width, "
        f"dissipated energy, peak load and crack path should not follow dp. **Sweep B** holds h/dp = 2 and varies "
        f"h by a factor 4 ({b}) at one eps_f: band width and energy should follow h (the width is judged, the "
        f"energy shown). **Local FE** on three meshes (h_e = {m} in the crack band) is the negative control: its "
        f"energy should fall with the mesh. **Nonlocal FE** at l = {fmt(plan.NONLOCAL_LENGTH)} mm on the same "
        "meshes is the regularised reference the crack paths are compared with (its mesh objectivity is not judged "
        "here; at h_e = 5 mm l spans one element). **Nonlocal FE at more lengths**: on the grid l = "
        + ", ".join(fmt(v) for v in plan.GRID_LENGTHS) + " mm (the 2D calibration) and at the l the bar's mapping "
        "gives for each SPH run (the prediction). **The crack-band runs** repeat sweep B with eps_f = 2 G_f / (f_t w) "
        f"set per h, w = {fmt(plan.NONLOCAL_W_PER_L)} times the mapped l (the bar's nonlocal band's width for the "
        "energy): peak and energy should then not depend on h."
        + (" **Quick mode** (`--quick`): the two coarsest SPH runs (sweep B) and the coarsest local and nonlocal FE "
           "pair only, so the claims on sweep A, on the mesh series, the prediction and the crack band are not "
           "judged." if quick else ""))


def _experiment_text() -> str:
    m = winkler.series_a()
    u, F = m.peak
    return (f"The experiment ({m.label}; {len(m.u)} digitised points): peak {_newton(F)} N at u = {fmt(u)} mm, "
            f"initial slope {fmt(initial_slope(m.u, m.F) / 1e3)} kN/mm (about 41 kN/mm by the issue's reading), "
            "well below the elastic panel's (about 60 kN/mm): the test set-up is softer than the panel, so a model's "
            "peak sits at a smaller displacement. The records compare peak loads (peak / measured) and give the "
            "displacement at the peak and each run's initial slope as facts, not judged.")


def run_seconds(res) -> float:
    """What a complete run cost when it was made [s]: its set-up and time loop (the summary's wall_s, which holds
    setup_s; a resumed run's includes its earlier parts) and numba's compilation (jit_s)."""
    s = res.summary
    return float(s.get("wall_s") or 0.0) + float(s.get("jit_s") or 0.0)


def _run_time_text(done: list[Run]) -> str:
    """The complete runs' own times, added: a call that reuses runs made earlier spends none of it."""
    if not done:
        return ""
    return (f"; their own times (set-up, compilation and time loop, as each summary gives them) add up to "
            f"{sum(run_seconds(r.res) for r in done):.0f} s")


def build(root: Path, quick: bool = False, wall_s: float | None = None,
          bar_fit: dict | None = None) -> tuple[Doc, list[Claim], list[Run]]:
    """The document of the study in ``root`` (with its figures written), its claims and its runs (``bar_fit``: see
    :func:`judge`)."""
    runs = gather(root, quick)
    claims, _ = judge(runs, bar_fit)
    figs = figures(root, runs)
    done = [r for r in runs if r.rec is not None]
    doc = Doc(root, VERDICT_MARKS)
    doc.h(1, TITLE)
    doc.p(f"Generated by `tlsph reproduce lpanel{' --quick' if quick else ''}` on "
          f"{datetime.date.today().isoformat()}, tlsph {__version__}, commit {git_commit() or 'unknown'}, "
          f"{platform.platform()}" + (f"; this call's wall time {wall_s:.0f} s" if wall_s else "")
          + f". {len(done)} of {len(runs)} planned runs complete" + _run_time_text(done)
          + ". Units: mm, N, mJ; forces and energies are totals over the 100 mm thickness.")
    doc.toc()
    doc.h(2, "The study")
    doc.p(_study_text(quick))
    doc.p(_experiment_text())
    missing = [r for r in runs if r.rec is None]
    if missing:
        doc.p("Runs missing (no complete run in `runs/<case>`): "
              + ", ".join(f"`{r.case}` ({r.error})" for r in missing) + ".")
    doc.p("Not in this report yet: the damage maps at the running peak (only the last frame, u = 1 mm, is drawn); "
          "the 2D fit l = a h + b dp + c, which needs at least 7 distinct (h, dp) (the plan has "
          f"{len(plan.SPH_RUNS)}: l/h only).")
    claims_section(doc, claims)
    doc.h(2, "Every run")
    doc.h(3, "The quasi-static check")
    doc.p(f"Kinetic energy over external work at the peak and at u = 1 mm; a run above {lr.KE_SHARE:.0%} at either "
          "is marked: its load curve holds inertia, not only the panel's resistance.")
    doc.table(quasi_static_rows(runs))
    doc.h(3, "The energy ledger")
    doc.p("At u = 1 mm (the history row nearest it) [mJ]. Numerical dissipation = artificial viscosity + hourglass "
          "(stabilisation) work; its share of the damage dissipation is the last claim's measure.")
    doc.table(ledger_rows(runs))
    t1, t2 = record_tables(runs)
    doc.h(3, "The records")
    doc.p("What each rule reads of a run (tlsph.paper.lpanel_gather.record): discretisation, peak load and the "
          f"displacement at it (peak / measured: against the experiment's {_newton(lr.EXPERIMENT_PEAK)} N), the "
          f"initial slope (F / u fitted through the origin on the points below {INITIAL_FRACTION:.0%} of the peak); "
          "a run made with other values than the plan's says so in its last column.")
    doc.table(t1)
    doc.p("Band widths across the vertical segments x = 150 and 50 mm (y from 150 to 450 mm: the issue's 230 mm "
          "lower end lowered so that a band leaving the corner downwards still crosses them) at the last output "
          "time: band_width_half, the width normal to the band at the crossing, and the integral width, the damaged "
          "area (omega > 0.5) per unit length of band near the crossing (tlsph.problem.measures.band_widths: in a "
          "square aligned with the band, centred on the crossing, of half-side max(3 width_half_segment, 4 dp); "
          "damage away from the crack, at the clamped edge or beside the pad, does not enter); the crack path is the "
          f"ridge of omega > 0.9 over x <= {fmt(CRACK_X_MAX)} mm (its largest connected set of points: a separate "
          "damaged zone does not pull it).")
    doc.table(t2)
    doc.h(3, "The prediction and the 2D calibration")
    bar = ("the bar's l/h is the fit's at each calibrated run's (h, dp), with the fit's standard error, averaged "
           "over those runs (its mean over the bar's own runs, 1.05, is not what it predicts at the panel's h: "
           "c / h and b dp / h shrink as h grows); the 2D l/h the calibrated runs' mean with its standard error"
           if bar_fit else "the bar's mapping was not given to this report: l/h is not compared")
    doc.p("Each SPH run against nonlocal FE: the run at the l the bar's 1D mapping gives for its (h, dp) (l = a h + "
          f"b dp + c, rounded to {fmt(plan.MAPPED_ROUNDING)} mm; the panel's h lies beyond the bar's calibrated "
          "range, so this extrapolates the fit), and the l at which the nonlocal panel dissipates the SPH run's "
          "energy at u = 1 mm, interpolated linearly on the grid l = "
          + ", ".join(fmt(v) for v in plan.GRID_LENGTHS)
          + f" mm and the mapped lengths on the same {fmt(CALIBRATION_MESH)} "
          f"mm cells (not extrapolated); {bar}. Grid and mapped runs "
          f"use cells of {fmt(plan.length_mesh(min(plan.GRID_LENGTHS)))} mm in the band up to l = "
          f"{fmt(plan.LENGTH_MESH_SPLIT)} mm, {fmt(plan.length_mesh(max(plan.GRID_LENGTHS)))} mm beyond.")
    doc.table(calibration_rows(runs))
    doc.h(2, "Figures")
    doc.fig(figs["load"], "Force on the load strip [kN] against its displacement [mm] of every complete run but the "
            "grid's and the mapped lengths' (in the calibration table) (SPH "
            "solid, local FE dashed, nonlocal FE dash-dotted; each run's peak marked), over Winkler's test series A "
            "(open circles, N converted to kN). Forces are totals over the 100 mm thickness.")
    doc.fig(figs["damage"], "Damage omega [-] at the last frame (u = 1 mm) of every complete run but the grid's "
            "and the mapped lengths', one column per series (SPH sweep A, sweep B, crack band, local FE, nonlocal "
            "FE), on the reference configuration, x and y in mm, "
            "one colour scale 0 to 1; SPH particles as squares, FE cells filled; the black line is the panel's "
            "outline.")
    doc.fig(figs["paths"], f"Crack paths y(x) [mm] (the omega-weighted ridge of omega > 0.9 over x <= "
            f"{fmt(CRACK_X_MAX)} mm, binned by the spacing) of every run that has one, on the panel's outline, to "
            "scale. " + EXPERIMENT_PATH)
    doc.fig(figs["widths"], "Band widths [mm] (top: integral width and width_half across x = 150 and 50 mm) and "
            "damage dissipation at u = 1 mm [mJ, totals] (bottom) against dp [mm] in sweep A, h [mm] in sweep B and "
            "h_e [mm] for the FE meshes. A width of 0 is a segment the band does not cross.")
    return doc, claims, runs


def write(root: str | Path, quick: bool = False, wall_s: float | None = None,
          bar_fit: dict | None = None) -> tuple[Path, Path]:
    """Write ``root/report.md`` and ``root/report.html`` (and the figures in ``root/figures/``) for the study
    folder ``root`` (= <out>/lpanel); returns the two paths."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    doc, _, _ = build(root, quick, wall_s, bar_fit)
    md, html = root / f"{plan.REPORT_NAME}.md", root / f"{plan.REPORT_NAME}.html"
    write_text_atomic(md, doc.markdown(root))
    write_text_atomic(html, doc.html(TITLE))
    return md, html


__all__ = ["FIGURES", "FIG_DIR", "RUNS_DIR", "Claim", "Run", "build", "gather", "judge", "planned_runs", "write"]
