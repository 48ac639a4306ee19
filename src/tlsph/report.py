"""The reproduction report: every claim of the paper judged by a stated rule, with the numbers behind it.

Written by ``tlsph reproduce`` as ``<out>/report/report.md`` and ``report.html`` (figures embedded, so the file
stands alone). The rules are pure functions of run summaries and histories (``judge_*``), so tests can feed them
constructed inputs. Unless stated, a rule is applied at 1e5 mm/s at t = 1.5 L/c_e; every verdict is repeated at
the paper's 7e4 mm/s, where the continuum does not soften and damage is driven by the overshoot behind the
discrete wave fronts.

Verdicts: ``holds``, ``partly``, ``does not hold`` (and ``not judged`` when the runs it needs are missing).
"""

from __future__ import annotations

import base64
import datetime
import html as _html
import math
import os
import platform
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tlsph import __version__
from tlsph.config import derive, load_config
from tlsph.plan import EXPERIMENTS, EXTRA_2D, VELOCITIES, canonical, experiment_cases
from tlsph.results import git_commit, load_result, write_text_atomic

HOLDS, PARTLY, FAILS, NOT_JUDGED = "holds", "partly", "does not hold", "not judged"
FE_MESHES = (31, 101, 151, 201, 401, 801)
SPACINGS = (101, 151, 201)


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
        rel = float((v.max() - v.min()) / v.mean()) if v.mean() > 0 else float("inf")
        sph_ok.append(rel <= 0.15)
        notes.append(f"SPH experiment 3 ({dim}): relative spread of dissipated_damage {rel:.1%} "
                     f"({'<=' if rel <= 0.15 else '>'} 15%)")
        for s in sorted(runs, key=lambda s: -s["dp"]):
            rows.append([f"SPH {dim} {s.get('case') or ''}", _fmt(s["dp"]), _fmt(s["dissipated_damage"])])
    parts = [fe_falls, all(sph_ok) if sph_ok else False]
    return Verdict("Local FE dissipates less and less as the mesh is refined (mesh sensitivity); SPH at fixed h "
                   "does not", "highlight 2; Section 2.3 (Bazant & Belytschko); conclusion",
                   "holds if the FE dissipated_damage falls strictly as dx falls and, in experiment 3, the SPH "
                   "dissipated_damage varies by at most 15% of its mean in every dimension run; partly if one of "
                   "the two", _grade(parts), notes, rows)


# -- gathering the runs ------------------------------------------------------------------------------------------


def _load(folder: Path):
    try:
        return load_result(folder)
    except (OSError, KeyError, ValueError):
        return None


def gather(root: Path, quick: bool, extra: bool = False):
    """Read the runs of a reproduction: FE (mesh -> Result) and SPH (case -> Result) per velocity; ``extra`` adds
    the 2D runs, which are not part of the paper's experiments (the run table shows them, no rule uses them)."""

    fe: dict[str, dict[int, Any]] = {}
    sph: dict[str, dict[str, Any]] = {}
    for vel, prefix in VELOCITIES.items():
        fe[vel] = {}
        for n in FE_MESHES:
            r = _load(root / "fe" / "runs" / f"{prefix}fe-{n}")
            if r is not None and r.summary.get("status") == "complete":
                fe[vel][n] = r
        sph[vel] = {}
        for exp in EXPERIMENTS:
            for dim in ((1,) if quick else (1, 3)):
                for name in experiment_cases(exp, dim, vel):
                    r = _load(root / "sph" / canonical(name))
                    if r is not None and r.summary.get("status") == "complete":
                        sph[vel][name] = r
        for name in (EXTRA_2D if extra and not quick else []):
            r = _load(root / "sph" / (prefix + name))
            if r is not None and r.summary.get("status") == "complete":
                sph[vel][prefix + name] = r
    return fe, sph


def verdicts_for(fe: dict[int, Any], sph: dict[str, Any], vel: str, dims) -> list[Verdict]:
    """All the rules for one velocity, from loaded results."""

    prefix = VELOCITIES[vel]
    S = {n: r.summary for n, r in sph.items()}
    out = [judge_fe_localises({n: r.summary for n, r in fe.items()}), judge_sph_spreads(S)]
    pairs = {}
    for n in SPACINGS:
        for dim in dims:
            name = f"{prefix}exp1-{dim}d-{n}"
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


class Doc:
    """Blocks rendered to Markdown and to standalone HTML (figures embedded as base64 PNG)."""

    def __init__(self, root: Path):
        self.blocks: list[tuple[str, Any]] = []
        self.root = root

    def h(self, level: int, text: str):
        self.blocks.append(("h", (level, text)))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def ul(self, items: list[str]):
        self.blocks.append(("ul", items))

    def table(self, rows: list[list[str]]):
        self.blocks.append(("table", rows))

    def fig(self, path: Path, caption: str):
        if Path(path).is_file():
            self.blocks.append(("fig", (Path(path), caption)))

    def markdown(self, md_dir: Path) -> str:
        out = []
        for kind, b in self.blocks:
            if kind == "h":
                out.append("#" * b[0] + " " + b[1])
            elif kind == "p":
                out.append(b)
            elif kind == "ul":
                out.append("\n".join(f"- {x}" for x in b))
            elif kind == "table":
                out.append("| " + " | ".join(b[0]) + " |")
                out.append("|" + "---|" * len(b[0]))
                out.extend("| " + " | ".join(r) + " |" for r in b[1:])
            elif kind == "fig":
                rel = Path(_relpath(b[0], md_dir))
                out.append(f"![{b[1]}]({rel.as_posix()})\n\n*{b[1]}*")
            out.append("")
        return "\n".join(out)

    def html(self, title: str) -> str:
        e = _html.escape
        out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
               "table{border-collapse:collapse;font-size:90%;margin:0.5em 0}td,th{border:1px solid #bbb;"
               "padding:2px 6px}th{background:#eee}img{max-width:100%}figure{margin:1em 0}"
               ".holds{color:#060;font-weight:bold}.partly{color:#a60;font-weight:bold}"
               ".fails{color:#b00;font-weight:bold}</style></head><body>"]
        for kind, b in self.blocks:
            if kind == "h":
                out.append(f"<h{b[0]}>{_inline(b[1])}</h{b[0]}>")
            elif kind == "p":
                out.append(f"<p>{_inline(b)}</p>")
            elif kind == "ul":
                out.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in b) + "</ul>")
            elif kind == "table":
                out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in b[0]) + "</tr>")
                out.extend("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in b[1:])
                out.append("</table>")
            elif kind == "fig":
                data = base64.b64encode(b[0].read_bytes()).decode()
                out.append(f"<figure><img src='data:image/png;base64,{data}'><figcaption>{e(b[1])}"
                           "</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)


def _relpath(p: Path, start: Path) -> str:
    return os.path.relpath(p, start)


def _inline(text: str) -> str:
    """Markdown-lite for HTML: escape, then **bold** and `code`."""

    t = _html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"`(.+?)`", r"<code>\1</code>", t)
    return t


def run_rows(fe: dict[int, Any], sph: dict[str, Any]) -> list[list[str]]:
    head = ["run", "method", "dp or dx [mm]", "h [mm]", "lambda", "peak", "w_1% [mm]", "w_half [mm]", "w_full [mm]",
            "w_1%/h", "w_half/h", "w_full/h", "w_1%/dp", "w_half/dp", "w_full/dp", "opening [mm]",
            "D_damage", "D_numerical", "centre strain", "centre stress [MPa]", "energy error", "wall [s]"]
    rows = [head]
    items = [(f"fe-{n}", r) for n, r in sorted(fe.items())] + list(sph.items())
    for name, r in items:
        s = r.summary
        h = s["h"] if s.get("h") else None
        dp = s["dp"]
        w = [s["width_1pct"], s["width_half"], s["width_full"]]
        rows.append([name, s["method"], _fmt(dp), _fmt(h), _fmt(s.get("lambda")), _fmt(s["peak_damage"])]
                    + [_fmt(x) for x in w] + [_fmt(x / h) if h else "-" for x in w] + [_fmt(x / dp) for x in w]
                    + [_fmt(s["crack_opening"]), _fmt(s["dissipated_damage"]), _fmt(s["dissipated_numerical"]),
                       _fmt(s["centre_strain"]), _fmt(s["centre_stress"]), _fmt(s["energy_error"], ".1e"),
                       _fmt(s["wall_s"], ".3g")])
    return rows


def _verdict_label(v: str) -> str:
    return f"**{v}**"


def build(root: Path, quick: bool = False, fe_numbers: dict | None = None, wall_s: float | None = None) -> Doc:
    fe, sph = gather(root, quick)
    dims = (1,) if quick else (1, 3)
    doc = Doc(root)
    doc.h(1, "Reproduction of Vignjevic et al. (2014), SPH as nonlocal regularisation")
    doc.p(f"Generated by `tlsph reproduce{' --quick' if quick else ''}` on {datetime.date.today().isoformat()}, "
          f"tlsph {__version__}, commit {git_commit() or 'unknown'}, {platform.platform()}"
          + (f"; reproduction wall time {wall_s:.0f} s" if wall_s else "") + ". Units: mm, tonne, s, N, MPa, mJ; "
          "energies per mm^2 of cross-section; times in L/c_e."
          + (" **Quick mode: 1D SPH twins and the FE study only; the 3D runs are not judged.**" if quick else ""))
    cfg = load_config("fe-101")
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
    for vel, prefix in VELOCITIES.items():
        c = load_config(f"{prefix}fe-101")
        dd = derive(c)
        doc.p(f"v = {vel} mm/s: " + "; ".join(dd.velocity_lines(c)[1:]) + ". "
              + ("The continuum softens at the centre." if dd.softens else
                 "**The continuum cannot soften: 2v/c_e < eps_i. Any damage in a discrete run comes from the "
                 "overshoot behind a discrete step front.**"))
    doc.p("The paper compares its SPH results with a \"nonlocal solution\" (Figs. 3-6 and Sections 4.3.2) that it "
          "never defines; this report compares with the exact local solution only and says where SPH differs.")

    summary_rows = [["claim", "source", "verdict at 1e5 mm/s", "verdict at 7e4 mm/s (overshoot-driven)"]]
    per_vel = {vel: verdicts_for(fe[vel], sph[vel], vel, dims) for vel in VELOCITIES}
    for a, b in zip(per_vel["1e5"], per_vel["7e4"]):
        summary_rows.append([a.claim, a.source, _verdict_label(a.verdict), _verdict_label(b.verdict)])
    doc.h(2, "Claims and verdicts")
    doc.table(summary_rows)
    for vel in VELOCITIES:
        doc.h(2, f"Evidence at v = {vel} mm/s" + (" (the continuum does not soften: overshoot-driven)"
                                                 if vel == "7e4" else ""))
        for v in per_vel[vel]:
            doc.h(3, f"{v.claim}: {_verdict_label(v.verdict)}")
            doc.p(f"Source: {v.source}. Rule: {v.rule}.")
            if v.numbers:
                doc.ul(v.numbers)
            if v.table:
                doc.table(v.table)
    doc.h(2, "Every run")
    doc.p("Widths in mm (omega > 0.01, > half its peak, > 0.99 along the bar axis), divided by h and by dp; crack "
          "opening in mm; energies in mJ per mm^2 of cross-section; D_numerical = viscosity + stabilisation work. "
          "The 2D runs are not part of the paper's experiments and enter no rule.")
    _, with_2d = gather(root, quick, extra=True)
    for vel in VELOCITIES:
        doc.h(3, f"v = {vel} mm/s")
        doc.table(run_rows(fe[vel], with_2d[vel]))
    doc.h(2, "Figures")
    ex = root / "exact"
    for name, cap in (("exact_u.png", "Exact solutions, u at 1.5 L/c_e (Fig. 3)"),
                      ("exact_eps.png", "Exact solutions, strain (Fig. 4)"),
                      ("exact_sigma.png", "Exact solutions, stress (Fig. 5)"),
                      ("exact_energies.png", "Exact solutions, energies (Fig. 6)")):
        doc.fig(ex / name, cap)
    for p in sorted((root / "fe" / "figures").glob("*.png")):
        doc.fig(p, f"FE mesh study, 1e5 mm/s: {p.stem}")
    for vel in VELOCITIES:
        for exp in EXPERIMENTS:
            for dim in dims:
                for p in sorted((root / "figures" / f"{exp}-{dim}d-v{vel}").glob("*.png")):
                    doc.fig(p, f"{EXPERIMENTS[exp][0]}, {dim}D, v = {vel} mm/s: {p.stem}")
    if fe_numbers and fe_numbers.get("table"):
        doc.p(f"The FE time-step and bulk-viscosity table is in `{_relpath(Path(fe_numbers['table']), root)}`.")
    return doc


def write(root: str | Path, quick: bool = False, fe_numbers: dict | None = None,
          wall_s: float | None = None) -> tuple[Path, Path]:
    """Write ``<root>/report/report.md`` and ``report.html``; returns their paths."""

    root = Path(root)
    out = root / "report"
    out.mkdir(parents=True, exist_ok=True)
    doc = build(root, quick, fe_numbers, wall_s)
    md, html = out / "report.md", out / "report.html"
    write_text_atomic(md, doc.markdown(out))
    write_text_atomic(html, doc.html("tlsph reproduction report"))
    return md, html
