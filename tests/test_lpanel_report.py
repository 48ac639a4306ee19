"""The L-panel study's report (tlsph.paper.lpanel_report, issue 33): on an empty study folder (every claim not
judged, the figures still drawn) and, in the slow suite, on a study folder holding coarse copies of three of its
cases where the plan puts them: SPH at dp = 20 mm, h = 40 mm in runs/lpanel-sph-dp10-h20 (3 s), local and nonlocal
FE on cells of 25 mm, 12.5 mm in the crack band (l = 25 mm) in runs/lpanel-fe-local-h5 and lpanel-fe-nl-h5-l5
(9 and 13 s here: about 25 s for the fixture, hence slow)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tlsph.driver.runner import run
from tlsph.paper import lpanel_report as rep
from tlsph.paper import lpanel_rules as lr
from tlsph.paper.page import fmt
from tlsph.paper.rules import HOLDS, NOT_JUDGED, PARTLY, VERDICT_MARKS
from tlsph.plan import lpanel as plan

FE = {"body.parameters": {"size": 25.0, "quads": True, "band_size": 12.5, "pad": 20.0}}
COARSE = {
    "lpanel-sph-dp10-h20": {"body.dp": 20.0, "solver.h": 40.0},
    "lpanel-fe-local-h5": FE,
    "lpanel-fe-nl-h5-l5": {**FE, "material.nonlocal_length": 25.0},  # a long l keeps the coarse mesh's weights few
}
PNG = b"\x89PNG\r\n\x1a\n"


def _claims() -> list[str]:
    """Every claim of the rules module, by its own text (each rule on no runs)."""
    return [lr.judge_band_dp_independent([]).claim, lr.judge_band_follows_h([]).claim,
            lr.judge_energy_dp_independent([]).claim, lr.judge_prediction([]).claim, lr.judge_crack_band([]).claim,
            lr.judge_paths([]).claim, lr.judge_local_fe_fails({}).claim, lr.judge_numerical([])[0].claim]


def _claim_row(md: str, claim: str) -> str:
    rows = [line for line in md.splitlines() if line.startswith(f"| {claim} |")]
    assert len(rows) == 1, claim
    return rows[0]


def _verdict(row: str) -> str:
    found = [v for v in VERDICT_MARKS if f"[**{v}**]" in row]
    assert len(found) == 1, row
    return found[0]


def _check_figures(root: Path, md: str) -> None:
    for name in rep.FIGURES.values():
        p = root / rep.FIG_DIR / name
        assert p.is_file() and p.stat().st_size > 1000 and p.read_bytes()[:8] == PNG, p
        assert f"]({rep.FIG_DIR}/{name})" in md, name


def _check_self_contained(html: str) -> None:
    assert html.startswith("<!DOCTYPE html>")
    srcs = re.findall(r"""\bsrc\s*=\s*["']([^"']*)""", html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert "<link" not in html and "<script" not in html
    assert not re.search(r"""href\s*=\s*["'](?!#)""", html)  # only links inside the page


def test_an_empty_study_folder_gives_a_report_of_claims_not_judged(tmp_path):
    md, html = rep.write(tmp_path)
    assert md == tmp_path / "report.md" and html == tmp_path / "report.html"
    text = md.read_text()
    for claim in _claims():
        assert _verdict(_claim_row(text, claim)) == NOT_JUDGED
    assert f"0 of {len(plan.study_cases())} planned runs complete. Units" in text  # no run: no run time to add
    for case in plan.study_cases():
        assert f"`{case}` (not run)" in text
    _check_figures(tmp_path, text)
    _check_self_contained(html.read_text())


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("lpanel")
    for case, over in COARSE.items():
        run(case, over, out=root / rep.RUNS_DIR / case, n_threads=1)
    md, html = rep.write(root, wall_s=25.0)
    runs = rep.gather(root)
    return root, md.read_text(), html.read_text(), runs


@pytest.mark.slow
def test_both_files_are_written_with_every_claim_and_its_verdict(study):
    root, md, html, _ = study
    assert (root / "report.md").is_file() and (root / "report.html").is_file()
    assert f"3 of {len(plan.study_cases())} planned runs complete" in md
    for claim in _claims():
        _verdict(_claim_row(md, claim))
        assert claim in html


@pytest.mark.slow
def test_the_header_gives_the_calls_wall_time_and_the_runs_own_times(study):
    """The report's wall time is this call's (25 s given to write); beside it the complete runs' own set-up,
    compilation and time-loop seconds, added from their summaries: a call that reuses every run still says what
    the runs cost."""
    _, md, _, runs = study
    done = [r for r in runs if r.rec is not None]
    total = sum(rep.run_seconds(r.res) for r in done)
    assert total > 0 and all(rep.run_seconds(r.res) == r.res.summary["wall_s"] + r.res.summary["jit_s"] > 0
                             for r in done)  # (wall_s holds setup_s)
    assert "this call's wall time 25 s" in md
    assert f"add up to {total:.0f} s" in md


@pytest.mark.slow
def test_claims_whose_runs_are_missing_are_not_judged_and_say_what_they_need(study):
    _, md, _, _ = study
    sweep_a = [plan.sph_case(dp, h) for dp, h in plan.SWEEP_A]
    for rule in (lr.judge_band_dp_independent, lr.judge_energy_dp_independent):
        row = _claim_row(md, rule([]).claim)
        assert _verdict(row) == NOT_JUDGED and all(c in row for c in sweep_a)
    # sweep B has one run of three: the two missing are named
    row = _claim_row(md, lr.judge_band_follows_h([]).claim)
    assert _verdict(row) == NOT_JUDGED and "lpanel-sph-dp2.5-h5" in row and "lpanel-sph-dp5-h10" in row
    row = _claim_row(md, lr.judge_local_fe_fails({}).claim)
    assert _verdict(row) == NOT_JUDGED and "lpanel-fe-local-h1.25" in row
    # no SPH run has its mapped nonlocal run, no crack-band run is there: both name the runs they need
    row = _claim_row(md, lr.judge_prediction([]).claim)
    assert _verdict(row) == NOT_JUDGED and all(plan.mapped_case(dp, h) in row for dp, h in plan.SPH_RUNS)
    row = _claim_row(md, lr.judge_crack_band([]).claim)
    assert _verdict(row) == NOT_JUDGED and all(plan.crack_band_case(dp, h) in row for dp, h in plan.CRACK_BAND)
    assert _verdict(_claim_row(md, lr.judge_paths([]).claim)) == NOT_JUDGED
    assert "`lpanel-sph-dp5-h7.5` (not run)" in md


@pytest.mark.slow
def test_the_numerical_claim_and_the_ledger_read_every_present_run(study):
    _, md, _, runs = study
    present = [r for r in runs if r.rec is not None]
    assert sorted(r.case for r in present) == sorted(COARSE)
    row = _claim_row(md, lr.judge_numerical([])[0].claim)
    assert _verdict(row) != NOT_JUDGED
    for r in present:
        assert r.ledger["viscosity"] + r.ledger["hourglass"] == pytest.approx(r.rec["numerical"], rel=1e-12)
        assert r.ledger["damage"] == r.rec["energy"]
        assert r.case in row
        qs = [line for line in md.splitlines() if line.startswith(f"| {r.case} | ") and "KE" not in line]
        assert qs  # in the quasi-static table, the ledger and the records
    # the coarse runs were made with other values than the plan's: the records say so
    assert "dp 20 (plan 10), h 40 (plan 20)" in md and "l 25 (plan 5)" in md


@pytest.mark.slow
def test_the_figures_exist_and_the_page_stands_alone(study):
    root, md, html, _ = study
    _check_figures(root, md)
    _check_self_contained(html)
    assert html.count("<figure") == len(rep.FIGURES)


@pytest.mark.slow
def test_quick_mode_plans_only_the_quick_runs(study):
    root, _, _, _ = study
    md = rep.write(root, quick=True)[0].read_text()
    assert "Quick mode" in md and f"3 of {len(plan.study_cases(True))} planned runs complete" in md
    assert "`lpanel-sph-dp5-h10` (not run)" in md and "lpanel-sph-dp5-h7.5` (not run)" not in md
    # sweep A is not in --quick: its claims say which runs of the full study they need
    row = _claim_row(md, lr.judge_band_dp_independent([]).claim)
    assert _verdict(row) == NOT_JUDGED and "this plan (--quick) has none of them" in row


def _constructed(energy_sph, energy_fe, drop=()):
    """planned_runs with constructed records: each SPH run dissipating energy_sph(h), each nonlocal FE run (the
    meshes' l = 5 mm, the grid and the mapped lengths) energy_fe(l), peaks of 10 kN everywhere; the cases in
    ``drop`` left missing."""
    runs = rep.planned_runs()
    for r in runs:
        if r.case in drop or r.group not in ("sph-a", "sph-b", "fe-lengths", "fe-nonlocal"):
            continue
        if r.group in ("fe-lengths", "fe-nonlocal"):
            e = energy_fe(r.planned["l"])
            r.rec = {"run": r.case, "dp": None, "h": None, "h_e": r.planned["h_e"], "l": r.planned["l"]}
        else:
            e = energy_sph(r.planned["h"])
            r.rec = {"run": r.case, "dp": r.planned["dp"], "h": r.planned["h"], "h_e": None, "l": None}
        r.rec.update(energy=e, peak_force=10000.0, numerical=0.0)
    return runs


def test_the_prediction_reads_the_mapped_runs_and_the_grid_calibrates_l_over_h():
    """D(l) = 300 l on the grid and the mapped runs; SPH dissipating 300 x 1.1 h: the grid calibrates l = 1.1 h for
    every run it brackets (h = 20 mm gives 22 mm, beyond the grid's 16: not extrapolated); the prediction pairs
    each SPH run with the FE run at its mapped l; with SPH equal to FE at the mapped l every pair holds and the 2D
    l/h is judged against the bar's by the two uncertainties; with the mapped runs missing it is not judged and
    says which runs it needs."""
    runs = _constructed(lambda h: 330.0 * h, lambda v: 300.0 * v)
    points = rep.calibration_points(runs)
    assert [v for v, _, _ in points] == sorted({v for h_e, v in plan.length_runs() if h_e == 2.5} | {5.0})
    top = max(v for v, _, _ in points)  # 8.25 mm, a mapped length on the 2.5 mm cells
    cal = rep.calibrations(runs)
    assert len(cal) == len(plan.SPH_RUNS)
    for c in cal:
        h = c.sph["h"]
        assert c.mapped_l == plan.MAPPED_LENGTHS[(c.sph["dp"], h)] and c.mapped["l"] == c.mapped_l
        if 1.1 * h <= top:
            assert c.calibrated_l == pytest.approx(1.1 * h)
        else:
            assert c.calibrated_l is None
    rows = rep.calibration_rows(runs)
    above = sum(1.1 * h > top for _, h in plan.SPH_RUNS)
    assert len(rows) == 1 + len(plan.SPH_RUNS) and sum("above the grid's energies" in r for r in rows) == above == 2
    assert all(any(cell.startswith("grid not run (0 of") for cell in r) for r in rep.calibration_rows(_constructed(lambda h: 330.0 * h, lambda v: 0.0,
               drop=[c for *_, c in points]))[1:])

    # SPH dissipating what FE does at its mapped l: every pair holds, and the grid calibrates l = the mapped l (h =
    # 20 mm's 16 mm lies above the 2.5 mm cells' points: five runs), l/h = 0.842 +- 0.017 (standard error); a bar
    # fit l = 0.84 h agrees, l = h does not (the claim holds partly), and without a fit l/h is not judged
    runs = _constructed(lambda h: 0.0, lambda v: 300.0 * v)
    for r in runs:
        if r.group in ("sph-a", "sph-b"):
            r.rec["energy"] = 300.0 * plan.MAPPED_LENGTHS[(r.planned["dp"], r.planned["h"])]
    fit = {"a": 0.84, "b": 0.0, "c": 0.0, "cov": [[0.0] * 3] * 3, "residual_std": 0.0}
    pred = {c.key: c for c in rep.judge(runs, fit)[0]}["prediction"].verdict
    assert pred.verdict == HOLDS and len(pred.table) == 1 + len(plan.SPH_RUNS)
    assert any("they agree" in n for n in pred.numbers)
    pred = {c.key: c for c in rep.judge(runs, {**fit, "a": 1.0})[0]}["prediction"].verdict
    assert pred.verdict == PARTLY and any("beyond the two uncertainties" in n for n in pred.numbers)
    pred = {c.key: c for c in rep.judge(runs)[0]}["prediction"].verdict
    assert pred.verdict == PARTLY and any("l/h not judged" in n for n in pred.numbers)

    gone = [plan.mapped_case(dp, h) for dp, h in plan.SPH_RUNS]
    claims, _ = rep.judge(_constructed(lambda h: 330.0 * h, lambda v: 300.0 * v, drop=gone), (1.05, 0.13))
    c = {c.key: c for c in claims}["prediction"]
    assert c.verdict.verdict == NOT_JUDGED and "missing" in c.needs
    assert all(g in c.needs for g in gone if g not in [plan.nonlocal_case(*r) for r in plan.length_runs()
                                                       if r[1] in plan.GRID_LENGTHS])


def test_the_crack_band_claim_reads_the_crack_band_runs():
    """Crack-band records with peaks of 7.0, 7.2 and 7.4 kN and energies within 5 %: judged, holds (spreads below
    10 %, each peak within 15 % of 7.22 kN), its table giving each run's measured G_f; without them: not judged,
    naming the missing runs."""
    runs = rep.planned_runs()
    cb = [r for r in runs if r.group == "sph-cb"]
    assert [r.case for r in cb] == [plan.crack_band_case(dp, h) for dp, h in plan.CRACK_BAND]
    for r, peak, energy in zip(cb, (7000.0, 7200.0, 7400.0), (1000.0, 1020.0, 1040.0)):
        r.rec = {"run": r.case, "dp": r.planned["dp"], "h": r.planned["h"], "h_e": None, "l": None,
                 "peak_force": peak, "energy": energy, "numerical": 0.0, "g_f": energy / (100.0 * 120.0)}
    c = {c.key: c for c in rep.judge(runs)[0]}["crack_band"]
    assert c.verdict.verdict == HOLDS and c.reliable is True
    assert [row[-1] for row in c.verdict.table[1:]] == [fmt(e / 12000.0) for e in (1000.0, 1020.0, 1040.0)]
    for r in cb:
        r.rec = None
    c = {c.key: c for c in rep.judge(runs)[0]}["crack_band"]
    assert c.verdict.verdict == NOT_JUDGED and all(r.case in c.needs for r in cb)


def test_the_ridge_length_and_the_measured_fracture_energy():
    from tlsph.paper.lpanel_gather import ridge_length

    assert ridge_length(None) is None and ridge_length((np.empty(0), np.empty(0))) is None
    assert ridge_length((np.array([0.0, 3.0, 6.0]), np.array([0.0, 4.0, 8.0]))) == pytest.approx(10.0)
    assert ridge_length((np.array([5.0]), np.array([1.0]))) == 0.0


def test_the_bars_fit_length_and_its_standard_error():
    """fit_length is a h + b dp + c with sqrt(x cov x + residual^2): at a point of the shipped mapping's own runs it
    gives the fit's value there, its error at least the residual's and larger far outside the bar's range."""
    from tlsph.paper.mapping import read_mapping

    f = read_mapping()["fits"]["1"]
    fit = f["fit"]
    h, dp = f["h"][0], f["dp"][0]
    v, se = rep.fit_length(fit, h, dp)
    assert v == pytest.approx(fit["a"] * h + fit["b"] * dp + fit["c"]) and se >= fit["residual_std"]
    assert rep.fit_length(fit, 20.0, 10.0)[1] > se
    zero = {"a": 1.0, "b": 0.0, "c": 0.0, "cov": [[0.0] * 3] * 3, "residual_std": 0.0}
    assert rep.fit_length(zero, 7.0, 3.0) == (7.0, 0.0)
