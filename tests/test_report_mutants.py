"""Tests aimed at the mutants of the report rules (src/tlsph/paper/rules.py; in report.py when they were mutated)
that survived tests/test_report.py and tests/test_report_edges.py.

Those files pin each rule's verdict at the edges of its thresholds; the survivors are in what a reader sees beside
the verdict (the evidence tables and notes of a :class:`tlsph.paper.rules.Verdict`), in :func:`tlsph.paper.rules.nonlocal_row`
and in :func:`tlsph.paper.rules.verdicts_for`, which no test called: which runs it pairs and which experiments it
groups (only complete ones, exactly 3 runs). Each test names the surviving mutants it kills, by cosmic-ray operator
and occurrence (the numbering of the mutation run on report.py). The 5 survivors not named here are equivalent:

* ReplaceBinaryOperator_BitOr_BitAnd 0, 1 and 2 (``float & None``, ``str & None`` in the annotations of
  full_damage_time and stable_criterion): rules.py has ``from __future__ import annotations``, so an annotation
  is a string that is never evaluated; only ``typing.get_type_hints`` would evaluate it, and neither tlsph nor its
  documentation (no Sphinx autodoc) calls it. The functions behave identically.
* NumberReplacer 15 in stress_hold_time (``peak = ... else -1.0``): the branch is taken only for an empty stress
  history, and then ``peak <= 0`` returns 0.0 whether peak is 0.0 or -1.0. Its twin ``else 1.0`` (NumberReplacer
  14 in the run of 2026-12-24 on paper/rules.py) returns 0.0 too: with no times, nothing lies after t = L/c_e.
* NumberReplacer 37 in judge_peak_falls_with_h (``saturated = all(p >= -0.01 ...)``): ``later`` also requires
  every ``full_damage_time`` to be a time, i.e. every history to have a peak damage >= 0.99 somewhere, so then
  every ``p = max(peak_damage) >= 0.99 >= -0.01`` and both tests pass; a NaN in a history makes ``p`` NaN, which
  fails both comparisons. ``saturated`` is implied by the ``full_damage_time`` test, whatever its bound below 0.99.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from test_report import fe_summary, nl_row, sph_summary
from tlsph.paper import report as rp
from tlsph.paper import rules as rl
from tlsph.plan.paper import DEFAULT, EXP2_LAMBDAS, EXP3_H, PAPER, SPACINGS, VELOCITIES, experiment_cases
from tlsph.problem import measures as ms


def column(v: rl.Verdict, name: str) -> list[str]:
    """The cells of the column headed ``name`` of a verdict's table, below the header."""
    k = v.table[0].index(name)
    return [row[k] for row in v.table[1:]]


def floats(cells) -> list[float]:
    return [float(c) for c in cells]


def rms(a) -> float:
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.sum(a**2) / a.size))


# -- FE localises: the table ------------------------------------------------------------------------------------


def test_fe_localises_table_columns_are_the_ratio_and_the_length():
    """The columns "width_full / dx" and "count_full * dx [mm]" are what their headers say, per mesh.

    Kills ReplaceBinaryOperator_Div_Mul 0 (width_full * dx) and ReplaceBinaryOperator_Mul_Div 0 (count_full / dx).
    """
    fe = {}
    for n, c, wf in ((31, 1, 5.2), (101, 2, 3.5), (201, 3, 2.7)):
        fe[n] = {"dp": 200 / n, "count_full": c, "width_full": wf, "dissipated_damage": 100.0}
    v = rl.judge_fe_localises(fe)
    assert column(v, "elements") == ["31", "101", "201"]
    assert floats(column(v, "width_full / dx")) == [pytest.approx(fe[n]["width_full"] / fe[n]["dp"], rel=5e-3)
                                                    for n in (31, 101, 201)]
    assert floats(column(v, "count_full * dx [mm]")) == [
        pytest.approx(fe[n]["count_full"] * fe[n]["dp"], rel=5e-3) for n in (31, 101, 201)]


def test_fe_localises_missing_count_is_shown_as_no_element():
    """A summary without ``count_full`` (None) counts as no fully damaged element: the table shows 0 elements and
    a zone of length 0, as for count_full = 0.

    Kills NumberReplacer 1 (``or -1``): the verdict is the same (-1 is outside 1 to 3), the table shows -1 and a
    negative length.
    """
    dx = 200 / 101
    v = rl.judge_fe_localises({101: {"dp": dx, "count_full": None, "width_full": 0.0, "dissipated_damage": 1.0}})
    assert v.verdict == rl.FAILS
    assert column(v, "count_full") == ["0"]
    assert floats(column(v, "count_full * dx [mm]")) == [0.0]
    assert column(v, "count_full") == column(rl.judge_fe_localises({101: fe_summary(101, 0)}), "count_full")


# -- SPH spreads: the table -------------------------------------------------------------------------------------


def test_sph_spreads_missing_count_is_shown_as_no_particle():
    """A summary without ``count_full`` shows 0 particles in the table.

    Kills NumberReplacer 7 (``or -1``), which shows -1 (the verdict is the same).
    """
    v = rl.judge_sph_spreads({"a": sph_summary(count_full=None), "b": sph_summary(count_full=4)})
    assert v.verdict == rl.PARTLY
    assert column(v, "count_full") == ["0", "4"]


# -- about 4h: the table ----------------------------------------------------------------------------------------


def test_four_h_table_divides_every_width_by_h():
    """The three w/h columns are each width divided by the run's h (h = 2.5 mm, not 1, so * and / differ).

    Kills ReplaceBinaryOperator_Div_Mul 2 (width_half * h) and ReplaceBinaryOperator_Div_Mul 3 (width_1pct * h).
    """
    runs = {"a": sph_summary(h=2.5, w1=12.0, wh=6.0, wf=10.0), "b": sph_summary(h=1.3, w1=9.1, wh=5.2, wf=3.9)}
    v = rl.judge_four_h(runs)
    assert v.verdict == rl.HOLDS
    for key, head in (("width_full", "width_full / h"), ("width_half", "width_half / h"),
                      ("width_1pct", "width_1pct / h")):
        assert floats(column(v, head)) == [pytest.approx(s[key] / s["h"], rel=5e-3) for s in runs.values()]


# -- width grows with h: the table ------------------------------------------------------------------------------


def test_width_grows_table_lists_every_run_by_lambda():
    """Each run of experiment 2 is a row (dimension, lambda, h, the three widths), in increasing lambda, whatever
    order the runs come in.

    Kills ZeroIterationForLoop 4 (no rows: the table is the header only).
    """
    runs = [sph_summary(lam=lam, h=lam * 200 / 201, w1=3 * wh, wh=wh, wf=wh / 2)
            for lam, wh in ((3.25, 9.0), (1.25, 5.0), (2.25, 7.0))]
    v = rl.judge_width_grows_with_h({"1D": runs, "3D": runs[:2]})
    by_lam = sorted(runs, key=lambda s: s["lambda"])
    assert len(v.table) == 1 + 3 + 2
    assert column(v, "dimension") == ["1D"] * 3 + ["3D"] * 2
    assert floats(column(v, "lambda")) == [pytest.approx(s["lambda"], rel=5e-3)
                                           for s in by_lam + sorted(runs[:2], key=lambda s: s["lambda"])]
    assert floats(column(v, "width_half [mm]"))[:3] == [s["width_half"] for s in by_lam]
    assert floats(column(v, "width_1pct [mm]"))[:3] == [s["width_1pct"] for s in by_lam]
    assert floats(column(v, "width_full [mm]"))[:3] == [s["width_full"] for s in by_lam]


# -- fixed h: the table -----------------------------------------------------------------------------------------

VALUES = "values (dp = 200/101, 200/151, 200/201 mm)"


def test_fixed_h_values_are_listed_coarsest_first():
    """The values column lists the runs in the order its header gives, dp = 200/101, 200/151, 200/201 mm (dp
    falling), whatever order the runs come in.

    Kills ReplaceUnaryOperator_USub_UAdd 0 (sorted by dp rising: finest first; spread and verdict unchanged).
    """
    w1 = {101: 10.0, 151: 10.5, 201: 11.0}
    runs = [sph_summary(dp=200 / n, h=EXP3_H, w1=w1[n], wh=w1[n] / 2, wf=w1[n] / 3) for n in (151, 201, 101)]
    v = rl.judge_fixed_h_independent({"1D": runs})
    cells = dict(zip(column(v, "measure"), column(v, VALUES)))
    assert floats(cells["width_1pct"].split(", ")) == [w1[n] for n in SPACINGS]
    assert floats(cells["width_half"].split(", ")) == [pytest.approx(w1[n] / 2, rel=5e-3) for n in SPACINGS]


@pytest.mark.parametrize("w1", [(10.0, 10.5, 11.0), (10.0, 14.0, 18.0)])
def test_fixed_h_within_column_is_the_spread_rule(w1):
    """The "within" column says "yes" exactly where :func:`spread_rule` finds the spread within the allowance, for
    each measure, and agrees with the verdict on width_1pct and with the notes on the others.

    Kills AddNot 11 (the column inverted).
    """
    dps = [200 / n for n in SPACINGS]
    runs = [sph_summary(dp=d, h=EXP3_H, w1=a, wh=6.0, wf=20.0 * d) for d, a in zip(dps, w1)]
    v = rl.judge_fixed_h_independent({"1D": runs})
    within = dict(zip(column(v, "measure"), column(v, "within")))
    for key in ("width_1pct", "width_half", "width_full"):
        expected = rl.spread_rule([s[key] for s in runs], max(dps))[2]
        assert within[key] == ("yes" if expected else "no")
    assert within["width_half"] == "yes" and within["width_full"] == "no"  # equal widths; 20 dp spread far
    assert (within["width_1pct"] == "yes") == (v.verdict == rl.HOLDS)
    assert "1D: width_half within the same rule" in v.numbers
    assert "1D: width_full outside the same rule" in v.numbers


# -- peak falls with h: the table -------------------------------------------------------------------------------


def _peak_hist(final, t_full):
    """Peak damage rising linearly from t = 1 to ``final`` at ``t_full``, then constant."""
    t = np.linspace(0.0, 2.0, 201)
    return {"time_c": t, "peak_damage": np.clip((t - 1.0) / (t_full - 1.0), 0.0, 1.0) * final}


def test_peak_falls_table_has_a_row_per_run_named_by_its_case():
    """Each run of each group is a row: the group, the run's case name ("-" when the summary has none), its h,
    the largest peak damage over the history and the time it first reaches 0.99.

    Kills ReplaceOrWithAnd 3 (``case and "-"``: every named run shown as "-", an unnamed one as None) and
    ZeroIterationForLoop 9 (no rows).
    """
    runs = [(sph_summary(name=f"exp2-1d-lam{lam}", h=lam * 200 / 201, lam=lam), _peak_hist(1.0, t))
            for lam, t in zip(EXP2_LAMBDAS, (1.1, 1.2, 1.3))]
    unnamed = [(sph_summary(name=None, h=h), _peak_hist(p, 1.3)) for h, p in ((1.0, 0.9), (2.0, 0.8), (3.0, 0.7))]
    v = rl.judge_peak_falls_with_h({"exp. 2": runs, "other": unnamed})
    assert v.verdict == rl.PARTLY  # saturated but later (partly), falling (holds)
    assert column(v, "group") == ["exp. 2"] * 3 + ["other"] * 3
    assert column(v, "run") == [s["case"] for s, _ in runs] + ["-"] * 3
    assert floats(column(v, "h [mm]")) == [pytest.approx(s["h"], rel=5e-3) for s, _ in runs + unnamed]
    assert floats(column(v, "max peak damage")) == [pytest.approx(float(np.max(h["peak_damage"])), rel=5e-3)
                                                    for _, h in runs + unnamed]
    t_full = column(v, "t(peak >= 0.99) [L/c_e]")
    assert floats(t_full[:3]) == [pytest.approx(rl.full_damage_time(h["time_c"], h["peak_damage"]), rel=5e-3)
                                  for _, h in runs]
    assert t_full[3:] == ["-"] * 3  # never reaches 0.99


# -- dissipation: the table and the notes -----------------------------------------------------------------------


def test_dissipation_table_lists_fe_then_sph_coarsest_first():
    """The table has a row per FE mesh ("FE <n>", n rising, i.e. dx falling) and per SPH run of experiment 3
    ("SPH <dim> <case>", dp falling, as the FE rows), with its spacing and dissipated_damage.

    Kills ZeroIterationForLoop 10 (no FE rows), ZeroIterationForLoop 12 (no SPH rows), ReplaceUnaryOperator_USub_UAdd
    1 (SPH rows finest first) and ReplaceOrWithAnd 4 (``case and ''``: the case name dropped from the row label).
    """
    fe = {n: fe_summary(n, 1, dd) for n, dd in ((201, 100.0), (31, 300.0), (101, 150.0))}
    sph = [sph_summary(name=f"exp3-1d-{n}", dp=200 / n, h=EXP3_H, dd=dd) for n, dd in ((151, 480.0), (201, 470.0),
                                                                                       (101, 500.0))]
    v = rl.judge_dissipation(fe, {"1D": sph})
    assert v.verdict == rl.HOLDS
    assert column(v, "run") == ["FE 31", "FE 101", "FE 201"] + [f"SPH 1D exp3-1d-{n}" for n in SPACINGS]
    dps = floats(column(v, "dp or dx [mm]"))
    assert dps == [pytest.approx(200 / n, rel=5e-3) for n in (31, 101, 201) + SPACINGS]
    assert dps[3:] == sorted(dps[3:], reverse=True)
    assert floats(column(v, "dissipated_damage [mJ/mm^2]")) == [300.0, 150.0, 100.0, 500.0, 480.0, 470.0]


@pytest.mark.parametrize("dds, falls", [((300.0, 150.0, 100.0), True), ((300.0, 300.0, 100.0), False)])
def test_dissipation_fe_note_says_whether_it_falls(dds, falls):
    """The first note states the FE half of the rule as judged: "falls" exactly when the verdict credits it.

    Kills AddNot 16 (the note inverted).
    """
    steady = [sph_summary(dp=200 / n, dd=20.0) for n in SPACINGS]
    v = rl.judge_dissipation({n: fe_summary(n, 1, dd) for n, dd in zip((31, 101, 201), dds)}, {"1D": steady})
    assert v.verdict == (rl.HOLDS if falls else rl.PARTLY)
    assert v.numbers[0] == ("FE: dissipated_damage falls strictly as dx falls" if falls else
                            "FE: dissipated_damage does not fall strictly as dx falls")


# -- nonlocal_row: distances and relative differences from arrays -----------------------------------------------


class _Cal:
    """What nonlocal_row reads of a tlsph.paper.calibrate.Calibration."""

    def __init__(self):
        self.case, self.dimension, self.dp, self.h, self.length = "sph-1d-101", 1, 200 / 101, 1.3 * 200 / 101, 2.0
        self.l = {"energy": {"1.35": 1.9, "1.5": 2.0, "2": 2.1}, "width_half": {"1.35": 1.2, "1.5": 1.0, "2": 0.8}}

    def drift(self, crit):
        ls = self.l[crit]
        return (ls["2"] - ls["1.35"]) / ls["1.5"]


def _profiles(fe_damaged=True):
    """An SPH profile, a coarser nonlocal FE profile that differs from it, and the exact local fields (all positive
    but the exact damage, which is zero)."""
    x = np.linspace(-10.0, 10.0, 41)
    omega = np.clip(1 - np.abs(x) / 4, 0, 1)
    sph = {"x": x, "u": 0.1 * x + 0.02, "eps": 0.01 + 0.1 * omega, "sigma": 100.0 * (1.2 - omega), "omega": omega}
    xf = np.linspace(-10.0, 10.0, 21)
    of = np.clip(1 - np.abs(xf) / 5, 0, 1) if fe_damaged else np.zeros_like(xf)
    fe = {"x": xf, "u": 0.11 * xf, "eps": 0.012 + 0.08 * of, "sigma": 100.0 * (1.1 - of), "omega": of}
    exact = {"u": 0.1 * x, "eps": np.full_like(x, 0.01), "sigma": np.full_like(x, 100.0), "omega": np.zeros_like(x)}
    return sph, fe, exact


def test_nonlocal_row_distances_from_the_exact_solution():
    """d_exact is the RMS of the SPH field minus the exact local one on the SPH points, in every field (the u,
    eps and sigma of the exact solution are not zero, so a sum instead of the difference shows).

    Kills ReplaceBinaryOperator_Sub_Add 4 (``_rms(s + ex)``).
    """
    sph, fe, exact = _profiles()
    r = rl.nonlocal_row(_Cal(), sph, fe, exact)
    for f in rl.NL_FIELDS:
        assert r["d_exact"][f] == pytest.approx(rms(sph[f] - exact[f]), rel=1e-12)
        assert r["d_exact"][f] > 0
    # the uncalibrated row has the same distances from the exact solution
    r0 = rl.nonlocal_row(_Cal(), sph, None, exact)
    assert r0["d_exact"] == pytest.approx(r["d_exact"], rel=1e-15)


def test_nonlocal_row_relative_differences_from_the_nonlocal_profile():
    """rel_nonlocal is tlsph.problem.measures.rel_l2 of the SPH field against the FE field interpolated onto the SPH x, in
    every field where that field is not zero everywhere; where it is (an FE run that did not damage), None, as
    for the exact damage. d_nonlocal is the RMS of the same difference.

    Kills ReplaceComparisonOperator_NotEq_Eq 1 (``np.any(nl == 0)``: None for eps and sigma, which are nowhere
    zero), AddNot 22 (the guard inverted: None wherever the FE field is not zero) and NumberReplacer 53
    (``nl != -1``: an all-zero FE damage is taken as a reference and rel_l2 raises).
    """
    sph, fe, exact = _profiles(fe_damaged=True)
    r = rl.nonlocal_row(_Cal(), sph, fe, exact)
    for f in rl.NL_FIELDS:
        nl = np.interp(sph["x"], fe["x"], fe[f])
        assert r["rel_nonlocal"][f] == pytest.approx(ms.rel_l2(sph[f], nl), rel=1e-12)
        assert r["d_nonlocal"][f] == pytest.approx(rms(sph[f] - nl), rel=1e-12)
    assert r["rel_exact"]["omega"] is None
    assert r["rel_exact"]["eps"] == pytest.approx(ms.rel_l2(sph["eps"], exact["eps"]), rel=1e-12)

    sph, fe, exact = _profiles(fe_damaged=False)
    r = rl.nonlocal_row(_Cal(), sph, fe, exact)
    assert r["rel_nonlocal"]["omega"] is None
    assert r["d_nonlocal"]["omega"] == pytest.approx(rms(sph["omega"]), rel=1e-12)
    assert r["rel_nonlocal"]["eps"] == pytest.approx(
        ms.rel_l2(sph["eps"], np.interp(sph["x"], fe["x"], fe["eps"])), rel=1e-12)
    assert len(rp.nonlocal_table([r])) == 2


# -- SPH closer to the nonlocal solution: the table and the numbers ---------------------------------------------

YES = nl_row("a", {"eps": 1.0, "omega": 0.1}, {"eps": 3.0, "omega": 0.5})  # closer in both
EPS_ONLY = nl_row("b", {"eps": 2.0, "omega": 0.6}, {"eps": 4.0, "omega": 0.5}, dim=3)  # closer in eps only
NOT = nl_row("c", {"eps": 5.0, "omega": 0.6}, {"eps": 3.0, "omega": 0.5})  # closer in neither
SKIP = nl_row("s", {"eps": None, "omega": None}, {"eps": 1.0, "omega": 1.0}, ell=None)  # not calibrated


def test_sph_closer_table_column_says_which_fields_are_closer():
    """The last column gives, per run, "yes" / "no" for eps then omega: d_nl < d_ex in that field.

    Kills AddNot 27 (the column inverted).
    """
    v = rl.judge_sph_closer_to_nonlocal([YES, EPS_ONLY, NOT])
    assert v.verdict == rl.PARTLY
    assert column(v, "run") == ["a", "b", "c"]
    expected = [", ".join("yes" if r["d_nonlocal"][f] < r["d_exact"][f] else "no" for f in rl.NL_JUDGED)
                for r in (YES, EPS_ONLY, NOT)]
    assert column(v, "closer (eps, omega)") == expected == ["yes, yes", "yes, no", "no, no"]
    assert floats(column(v, "eps: d_nl / d_ex")) == [pytest.approx(1 / 3, rel=5e-3), 0.5, pytest.approx(5 / 3,
                                                                                                         rel=5e-3)]


def test_sph_closer_numbers_label_the_judged_fields_and_count_the_closer_runs():
    """Each field's line says whether the field is judged (eps, omega) or for information (u, sigma), and counts
    the runs strictly closer to the nonlocal solution (factor d_ex / d_nl > 1) out of all.

    Kills AddNot 29 (the labels swapped) and ReplaceComparisonOperator_Gt_LtE 6 (counting the runs with a factor
    <= 1: 1 of 3 instead of 2 of 3 in eps; test_report_edges.py has 1 of 2, where both counts agree).
    """
    v = rl.judge_sph_closer_to_nonlocal([YES, EPS_ONLY, NOT])
    lines = {n.split(" ")[0].rstrip(":"): n for n in v.numbers}
    for f in rl.NL_FIELDS:
        label = "(judged)" if f in rl.NL_JUDGED else "(for information)"
        assert lines[f].startswith(f"{f} {label}: ")
    closer = {f: sum(r["d_exact"][f] > r["d_nonlocal"][f] for r in (YES, EPS_ONLY, NOT)) for f in rl.NL_FIELDS}
    assert closer == {"u": 3, "eps": 2, "omega": 1, "sigma": 3}
    for f in rl.NL_FIELDS:
        assert f"{closer[f]} of 3 runs closer" in lines[f]


def test_sph_closer_without_a_judged_run_has_no_table():
    """A table of the header alone is no table: with no rows, or only uncalibrated ones, ``table`` is None (and
    the verdict not judged); with one calibrated run it has its row.

    Kills ReplaceComparisonOperator_Gt_GtE 7 (``len(table) >= 1``) and NumberReplacer 69 (``len(table) > 0``).
    """
    for rows in ([], [SKIP]):
        v = rl.judge_sph_closer_to_nonlocal(rows)
        assert v.verdict == rl.NOT_JUDGED and v.table is None
    assert len(rl.judge_sph_closer_to_nonlocal([SKIP, YES]).table) == 2


def test_sph_closer_an_uncalibrated_run_first_does_not_hide_the_others():
    """An uncalibrated run is left out wherever it comes: the runs after it are judged, and every uncalibrated
    run is named.

    Kills ReplaceContinueWithBreak 1 (the loop stops at the first uncalibrated run: not judged).
    """
    v = rl.judge_sph_closer_to_nonlocal([SKIP, YES])
    assert v.verdict == rl.HOLDS and column(v, "run") == ["a"]
    skip2 = nl_row("t", {"eps": 1.0, "omega": None}, {"eps": 2.0, "omega": 2.0})
    v = rl.judge_sph_closer_to_nonlocal([SKIP, NOT, skip2, YES])
    assert v.verdict == rl.PARTLY and column(v, "run") == ["c", "a"]
    assert "not calibrated, left out: s, t" in v.numbers


# -- verdicts_for: which runs each rule gets ---------------------------------------------------------------------


def _stress_hist(hold):
    """Centre stress rising to 1000 MPa at t = L/c_e, held for ``hold`` L/c_e, then zero."""
    t = np.linspace(0.0, 2.0, 401)
    s = np.where(t < 1.0, 1000.0 * t, np.where(t < 1.0 + hold, 1000.0, 0.0))
    return {"time_c": t, "centre_stress": s, "peak_damage": np.clip(t - 1.0, 0.0, 1.0)}


def _result(summary, history):
    """What verdicts_for reads of a tlsph.io.result.Result."""
    return SimpleNamespace(summary=summary, history=history)


def _fe_results(meshes=(31, 101, 151, 201), hold=0.05):
    """FE runs that localise and whose dissipation falls with dx."""
    return {n: _result(fe_summary(n, 1, 3e4 / n), _stress_hist(hold)) for n in meshes}


def _exp1(vel, dim, ns=SPACINGS, hold=0.3):
    names = dict(zip(SPACINGS, experiment_cases("exp1", dim, vel)))
    return {names[n]: _result(sph_summary(names[n], dp=200 / n, h=1.3 * 200 / n, wf=4 * 1.3 * 200 / n),
                              _stress_hist(hold)) for n in ns}


def _exp2(vel, dim, k=3, good=True):
    """The first ``k`` runs of experiment 2: width_half grows and peak damage falls with lambda (``good``), or
    the reverse."""
    out = {}
    for i, (name, lam) in enumerate(list(zip(experiment_cases("exp2", dim, vel), EXP2_LAMBDAS))[:k]):
        h = lam * 200 / 201
        wh, peak = (4.0 + lam, 0.9 - 0.1 * i) if good else (8.0 - lam, 0.5 + 0.1 * i)
        out[name] = _result(sph_summary(name, dp=200 / 201, h=h, lam=lam, wh=wh, wf=4 * h), _peak_hist(peak, 1.3))
    return out


def _exp3(vel, dim, k=3, good=True):
    """The first ``k`` runs of experiment 3 (h = 2.5 mm, dp falling): width_1pct and dissipated_damage steady and
    peak damage falling (``good``), or spread and rising."""
    out = {}
    for i, (name, n) in enumerate(list(zip(experiment_cases("exp3", dim, vel), SPACINGS))[:k]):
        w1, dd, peak = ((10.0 + 0.5 * i, 500.0 - 15 * i, 0.9 - 0.1 * i) if good else
                        (10.0 + 4.0 * i, 500.0 - 175 * i, 0.5 + 0.1 * i))
        out[name] = _result(sph_summary(name, dp=200 / n, h=EXP3_H, w1=w1, wf=10.0, dd=dd), _peak_hist(peak, 1.3))
    return out


def _by_rule(verdicts):
    """The verdicts of verdicts_for by rule (each judge's claim)."""
    claims = {"fe": rl.judge_fe_localises({}).claim, "spreads": rl.judge_sph_spreads({}).claim,
              "waves": rl.judge_waves_pass({}).claim, "grows": rl.judge_width_grows_with_h({}).claim,
              "fixed_h": rl.judge_fixed_h_independent({}).claim, "four_h": rl.judge_four_h({}).claim,
              "peak": rl.judge_peak_falls_with_h({}).claim, "dissipation": rl.judge_dissipation({}, {}).claim}
    out = {v.claim: v for v in verdicts}
    assert len(verdicts) == len(claims) == len(out)
    return {k: out[c] for k, c in claims.items()}


@pytest.mark.parametrize("vel", [DEFAULT, PAPER])
def test_verdicts_for_pairs_each_exp1_run_with_the_fe_mesh_of_its_spacing(vel):
    """The waves rule gets one pair per experiment-1 run of the velocity (its case-name prefix) whose spacing the
    FE study has too (dp = dx = 200/n), labelled by n and dimension, and nothing for a run or a mesh that is
    missing.

    Kills ReplaceBinaryOperator_Add_Sub 7 (``prefix - name``: TypeError), AddNot 43 (``not name in sph and n in
    fe``: looks up a missing SPH run, KeyError), ReplaceAndWithOr 6 (``name in sph or n in fe``: looks up a
    missing one, KeyError), ZeroIterationForLoop 26 and 27 (no pairs: not judged).
    """
    other = PAPER if vel == DEFAULT else DEFAULT
    fe = _fe_results(meshes=(31, 101, 201))  # no 151: the 1D run at 200/151 has no FE twin
    sph = {**_exp1(vel, 1, ns=(101, 151)), **_exp1(vel, 3, ns=(101,)),
           **_exp1(other, 1, ns=(201,))}  # the 1D run at 200/201 exists only at the other velocity
    assert VELOCITIES[vel] + "exp1-1d-101" in sph and VELOCITIES[other] + "exp1-1d-201" in sph
    v = _by_rule(rl.verdicts_for(fe, sph, vel, (1, 3)))["waves"]
    assert v.verdict == rl.HOLDS
    assert column(v, "spacing") == ["200/101 mm (1D SPH)", "200/101 mm (3D SPH)"]
    held = rl.stress_hold_time(**{k: _stress_hist(0.3)[k] for k in ("time_c", "centre_stress")})
    assert floats(column(v, "SPH: time above 10% of peak [L/c_e]")) == [pytest.approx(held, rel=5e-3)] * 2
    # without a common spacing the rule is not judged
    assert _by_rule(rl.verdicts_for(_fe_results(meshes=(31,)), sph, vel, (1, 3)))["waves"].verdict == rl.NOT_JUDGED


def test_verdicts_for_judges_only_complete_experiments():
    """Experiments 2 and 3 are judged in a dimension only when all their 3 runs are there: here 1D is complete and
    passes every rule, 3D has 2 runs of each, which would fail them. Each rule then holds on 1D alone, and its
    table has 1D rows only; the peak rule has one group per complete experiment.

    Kills, for experiment 2 in the width rule, ReplaceComparisonOperator_Eq_NotEq 4 (``!= 3``: 3D judged, 1D
    not) and NumberReplacer 88 (``== 4``: nothing judged); for experiment 3 in the fixed-h and dissipation rules,
    ReplaceComparisonOperator_Eq_NotEq 5 and NumberReplacer 90; for the groups of the peak rule,
    ReplaceComparisonOperator_Eq_NotEq 6, AddNot 44 and NumberReplacer 93 (``== 2``: the 2-run 3D group instead
    of the 1D one) for experiment 2, ReplaceComparisonOperator_Eq_NotEq 7, AddNot 45 and NumberReplacer 94 for
    experiment 3, and ZeroIterationForLoop 28 (no groups: not judged).
    """
    vel = DEFAULT
    sph = {**_exp1(vel, 1), **_exp1(vel, 3), **_exp2(vel, 1), **_exp3(vel, 1),
           **_exp2(vel, 3, k=2, good=False), **_exp3(vel, 3, k=2, good=False)}
    v = _by_rule(rl.verdicts_for(_fe_results(), sph, vel, (1, 3)))
    # the 3D runs that are there would fail each rule if they were judged
    assert rl.judge_width_grows_with_h({"3D": [sph[n].summary for n in experiment_cases("exp2", 3, vel)[:2]]}
                                       ).verdict == rl.FAILS
    assert rl.judge_fixed_h_independent({"3D": [sph[n].summary for n in experiment_cases("exp3", 3, vel)[:2]]}
                                        ).verdict == rl.FAILS

    assert v["grows"].verdict == rl.HOLDS
    assert column(v["grows"], "dimension") == ["1D"] * 3
    assert v["fixed_h"].verdict == rl.HOLDS
    assert column(v["fixed_h"], "dimension") == ["1D"] * 3  # width_1pct, width_half, width_full
    assert v["peak"].verdict == rl.HOLDS
    assert column(v["peak"], "group") == ["exp. 2, 1D (h grows)"] * 3 + ["exp. 3, 1D (neighbours grow)"] * 3
    # experiment 2 ordered by h, experiment 3 by lambda (dp falling at h = 2.5 mm)
    assert column(v["peak"], "run") == experiment_cases("exp2", 1, vel) + experiment_cases("exp3", 1, vel)
    assert v["dissipation"].verdict == rl.HOLDS
    assert [r for r in column(v["dissipation"], "run") if r.startswith("SPH")] == [
        f"SPH 1D {n}" for n in experiment_cases("exp3", 1, vel)]
    assert not any("3D" in n for n in v["dissipation"].numbers)

    # with both dimensions complete, both are judged
    sph.update({**_exp2(vel, 3), **_exp3(vel, 3)})
    v = _by_rule(rl.verdicts_for(_fe_results(), sph, vel, (1, 3)))
    assert column(v["grows"], "dimension") == ["1D"] * 3 + ["3D"] * 3
    assert set(column(v["peak"], "group")) == {"exp. 2, 1D (h grows)", "exp. 3, 1D (neighbours grow)",
                                               "exp. 2, 3D (h grows)", "exp. 3, 3D (neighbours grow)"}
    assert all(x.verdict == rl.HOLDS for x in v.values())
