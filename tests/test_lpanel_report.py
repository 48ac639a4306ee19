"""The L-panel study's report (tlsph.paper.lpanel_report, issue 33): on an empty study folder (every claim not
judged, the figures still drawn) and, in the slow suite, on a study folder holding coarse copies of three of its
cases where the plan puts them: SPH at dp = 20 mm, h = 40 mm in runs/lpanel-sph-dp10-h20 (3 s), local and nonlocal
FE on cells of 25 mm, 12.5 mm in the crack band (l = 25 mm) in runs/lpanel-fe-local-h5 and lpanel-fe-nl-h5-l5
(9 and 13 s here: about 25 s for the fixture, hence slow)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tlsph.driver.runner import run
from tlsph.paper import lpanel_report as rep
from tlsph.paper import lpanel_rules as lr
from tlsph.paper.rules import NOT_JUDGED, VERDICT_MARKS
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
    assert "0 of 12 planned runs complete. Units" in text  # no run: no run time to add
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
    assert "3 of 12 planned runs complete" in md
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
    assert total > 0 and all(rep.run_seconds(r.res) >= r.res.summary["wall_s"] > 0 for r in done)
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
    for rule in (lr.judge_prediction, lr.judge_crack_band):
        row = _claim_row(md, rule([]).claim)
        assert _verdict(row) == NOT_JUDGED and "no runs in this plan yet" in row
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
