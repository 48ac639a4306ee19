"""Every rule of the report at both edges of each threshold (issue 19).

For each threshold of each ``judge_*`` rule (and the helpers they use) the constructed input sits exactly on the
edge, just inside and just outside (by a practical margin such as 2.999 / 5.001 and, where the quantity is fed in
directly, by one ulp), so that widening or narrowing a band, or swapping ``<`` for ``<=``, fails a test. Each rule
is also driven to each of its verdicts (holds, partly, does not hold, not judged), and its ``rule=`` text is checked
to state the threshold the code applies, on the side the code applies it.
"""

import math

import numpy as np
import pytest

from test_report import fe_summary, nl_row, sph_summary
from tlsph.paper import rules as rl

INF = math.inf


def below(x):
    """The largest float below x."""
    return float(np.nextafter(x, -INF))


def above(x):
    """The smallest float above x."""
    return float(np.nextafter(x, INF))


# -- FE localises: 1 <= count_full <= 3 ---------------------------------------------------------------------------


def test_fe_localises_rule_text_states_the_band():
    assert "1 to 3 elements" in rl.judge_fe_localises({}).rule


@pytest.mark.parametrize("count, inside", [(0, False), (1, True), (2, True), (3, True), (4, False), (None, False)])
def test_fe_localises_band_edges(count, inside):
    dx = 200 / 101
    probe = {"dp": dx, "count_full": count, "width_full": 0.05 * dx * (count or 0), "dissipated_damage": 100.0}
    alone = rl.judge_fe_localises({101: probe})
    beside = rl.judge_fe_localises({31: fe_summary(31, 2), 101: probe})
    assert alone.verdict == (rl.HOLDS if inside else rl.FAILS)
    assert beside.verdict == (rl.HOLDS if inside else rl.PARTLY)


def test_fe_localises_every_verdict():
    assert rl.judge_fe_localises({n: fe_summary(n, c) for n, c in ((31, 1), (101, 3))}).verdict == rl.HOLDS
    assert rl.judge_fe_localises({n: fe_summary(n, c) for n, c in ((31, 3), (101, 4))}).verdict == rl.PARTLY
    assert rl.judge_fe_localises({n: fe_summary(n, c) for n, c in ((31, 0), (101, 4))}).verdict == rl.FAILS
    assert rl.judge_fe_localises({}).verdict == rl.NOT_JUDGED


# -- SPH spreads: count_full >= 3 ----------------------------------------------------------------------------------


def test_sph_spreads_rule_text_states_the_bound():
    assert "at least 3 particles" in rl.judge_sph_spreads({}).rule


@pytest.mark.parametrize("count, inside", [(2, False), (3, True), (4, True), (0, False), (None, False)])
def test_sph_spreads_bound_edges(count, inside):
    probe = sph_summary(count_full=count)
    assert rl.judge_sph_spreads({"p": probe}).verdict == (rl.HOLDS if inside else rl.FAILS)
    beside = rl.judge_sph_spreads({"a": sph_summary(count_full=3), "p": probe})
    assert beside.verdict == (rl.HOLDS if inside else rl.PARTLY)


def test_sph_spreads_every_verdict():
    assert rl.judge_sph_spreads({"a": sph_summary(count_full=3), "b": sph_summary(count_full=3)}).verdict == rl.HOLDS
    assert rl.judge_sph_spreads({"a": sph_summary(count_full=3), "b": sph_summary(count_full=2)}).verdict == rl.PARTLY
    assert rl.judge_sph_spreads({"a": sph_summary(count_full=2), "b": sph_summary(count_full=2)}).verdict == rl.FAILS
    assert rl.judge_sph_spreads({}).verdict == rl.NOT_JUDGED


# -- stress hold time: |stress| >= 10 % of the peak, from t = L/c_e on --------------------------------------------


def _held(level, t_drop=1.75, peak=1000.0):
    """Peak ``peak`` up to t = 1, then ``level`` from 1.25 until ``t_drop``, then zero."""
    t = np.array([0.0, 0.5, 1.0, 1.25, t_drop, 2.0])
    s = np.array([0.0, peak, peak, level, 0.0, 0.0])
    return t, s


def test_stress_hold_time_ten_percent_edge():
    # exactly 10 % of the peak is still "at least 10 %": held until the drop at 1.75
    assert rl.stress_hold_time(*_held(100.0)) == 0.75
    assert rl.stress_hold_time(*_held(100.001)) == 0.75
    assert rl.stress_hold_time(*_held(above(100.0))) == 0.75
    # just below 10 %: the hold ends where the stress first falls below it, at 1.25
    assert rl.stress_hold_time(*_held(99.999)) == 0.25
    assert rl.stress_hold_time(*_held(below(100.0))) == 0.25
    # the fraction is an argument: the same history at 20 %
    assert rl.stress_hold_time(*_held(200.0), frac=0.2) == 0.75
    assert rl.stress_hold_time(*_held(199.999), frac=0.2) == 0.25


def test_stress_hold_time_uses_the_magnitude():
    t, s = _held(100.0)
    assert rl.stress_hold_time(t, -s) == 0.75  # compression: |stress|
    t, s = _held(99.999)
    assert rl.stress_hold_time(t, -s) == 0.25


def test_stress_hold_time_start_edge():
    # a point below 10 % exactly at t = L/c_e counts (t >= 1): the hold is zero
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    assert rl.stress_hold_time(t, np.array([0.0, 1000.0, 50.0, 1000.0, 0.0])) == 0.0
    # the same point just before L/c_e does not count: the hold runs to the next drop (at 2.0)
    t = np.array([0.0, 0.5, below(1.0), 1.0, 1.5, 2.0])
    assert rl.stress_hold_time(t, np.array([0.0, 1000.0, 50.0, 1000.0, 1000.0, 0.0])) == 1.0
    # and just after L/c_e it counts
    t = np.array([0.0, 0.5, above(1.0), 1.5, 2.0])
    assert rl.stress_hold_time(t, np.array([0.0, 1000.0, 50.0, 1000.0, 0.0])) == pytest.approx(0.0, abs=1e-15)
    # the start is an argument
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    assert rl.stress_hold_time(t, np.array([0.0, 1000.0, 50.0, 1000.0, 0.0]), t_star_c=1.5) == 0.5


def test_stress_hold_time_degenerate_histories():
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    assert rl.stress_hold_time(t, np.zeros(5)) == 0.0  # no stress at all: no peak
    assert rl.stress_hold_time(t, np.full(5, 10.0)) == 1.0  # never below: to the last time
    assert rl.stress_hold_time(t[:2], np.array([0.0, 1000.0])) == 0.0  # the run ends before L/c_e
    assert rl.stress_hold_time(np.array([]), np.array([])) == 0.0
    # the peak is taken over the whole run, before L/c_e included: 10 % of 1000, not of 150
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    assert rl.stress_hold_time(t, np.array([0.0, 1000.0, 150.0, 99.0, 0.0])) == 0.5


# -- waves pass: SPH hold time > FE hold time ---------------------------------------------------------------------


def _hist(level, t_drop):
    t, s = _held(level, t_drop)
    return {"time_c": t, "centre_stress": s}


def test_waves_pass_rule_text_states_the_rule():
    r = rl.judge_waves_pass({}).rule
    assert "after t = L/c_e" in r and "at least 10% of its peak stress longer in SPH than in FE" in r


def test_waves_pass_strictly_longer_edge():
    fe = _hist(100.0, 1.5)  # FE held 0.5
    assert rl.judge_waves_pass({"a": (_hist(100.0, 1.5), fe)}).verdict == rl.FAILS  # equal: not longer
    assert rl.judge_waves_pass({"a": (_hist(100.0, above(1.5)), fe)}).verdict == rl.HOLDS
    assert rl.judge_waves_pass({"a": (_hist(100.0, 1.5 + 1e-6), fe)}).verdict == rl.HOLDS
    assert rl.judge_waves_pass({"a": (_hist(100.0, below(1.5)), fe)}).verdict == rl.FAILS


def test_waves_pass_uses_the_ten_percent_edge():
    fe = _hist(100.0, 1.5)  # 0.5
    assert rl.judge_waves_pass({"a": (_hist(100.0, 1.75), fe)}).verdict == rl.HOLDS  # SPH 0.75 at exactly 10 %
    assert rl.judge_waves_pass({"a": (_hist(99.999, 1.75), fe)}).verdict == rl.FAILS  # SPH 0.25
    # the FE history on the same edge: exactly 10 % held (0.5) against SPH 0.4; just below, FE holds 0.25
    assert rl.judge_waves_pass({"a": (_hist(100.0, 1.4), _hist(100.0, 1.5))}).verdict == rl.FAILS
    assert rl.judge_waves_pass({"a": (_hist(100.0, 1.4), _hist(99.999, 1.5))}).verdict == rl.HOLDS


def test_waves_pass_every_verdict():
    longer, equal = (_hist(100.0, 1.75), _hist(100.0, 1.5)), (_hist(100.0, 1.5), _hist(100.0, 1.5))
    assert rl.judge_waves_pass({"a": longer, "b": longer}).verdict == rl.HOLDS
    assert rl.judge_waves_pass({"a": longer, "b": equal}).verdict == rl.PARTLY
    assert rl.judge_waves_pass({"a": equal, "b": equal}).verdict == rl.FAILS
    assert rl.judge_waves_pass({}).verdict == rl.NOT_JUDGED


# -- width grows with h: width_half strictly increasing in lambda --------------------------------------------------


def _exp2(widths, lams=(1.25, 2.25, 3.25)):
    return [sph_summary(lam=l, h=l, wh=w) for l, w in zip(lams, widths)]


def test_width_grows_rule_text_states_strict():
    assert "increases strictly with lambda" in rl.judge_width_grows_with_h({}).rule


@pytest.mark.parametrize("widths, grows", [
    ((5.0, 7.0, 9.0), True),
    ((5.0, 5.0, 9.0), False),  # equal: not strictly
    ((5.0, 9.0, 9.0), False),
    ((5.0, above(5.0), 9.0), True),  # one ulp more is an increase
    ((5.0, 5.001, 9.0), True),
    ((5.0, below(5.0), 9.0), False),
    ((5.0, 4.999, 9.0), False),
])
def test_width_grows_strict_edges(widths, grows):
    assert rl.judge_width_grows_with_h({"1D": _exp2(widths)}).verdict == (rl.HOLDS if grows else rl.FAILS)
    beside = rl.judge_width_grows_with_h({"1D": _exp2(widths), "3D": _exp2((5.0, 7.0, 9.0))})
    assert beside.verdict == (rl.HOLDS if grows else rl.PARTLY)


def test_width_grows_orders_by_lambda():
    runs = _exp2((9.0, 5.0, 7.0), lams=(3.25, 1.25, 2.25))  # given out of order, growing in lambda
    assert rl.judge_width_grows_with_h({"1D": runs}).verdict == rl.HOLDS
    runs = _exp2((5.0, 9.0, 7.0), lams=(3.25, 1.25, 2.25))  # falling in lambda
    assert rl.judge_width_grows_with_h({"1D": runs}).verdict == rl.FAILS


def test_width_grows_every_verdict():
    g, f = _exp2((5.0, 7.0, 9.0)), _exp2((5.0, 5.0, 9.0))
    assert rl.judge_width_grows_with_h({"1D": g, "3D": g}).verdict == rl.HOLDS
    assert rl.judge_width_grows_with_h({"1D": g, "3D": f}).verdict == rl.PARTLY
    assert rl.judge_width_grows_with_h({"1D": f, "3D": f}).verdict == rl.FAILS
    assert rl.judge_width_grows_with_h({}).verdict == rl.NOT_JUDGED


# -- spread rule: max - min <= max(15 % of the mean, coarsest dp) -------------------------------------------------
# [18.5, 20, 21.5 + d]: mean 20 (+ d/3), spread 3 + d, and 0.15 * 20 == 3.0 exactly in floating point.


@pytest.mark.parametrize("top, within", [
    (21.5, True),  # spread 3.0 == 15 % of the mean 20: on the edge, inside
    (21.499, True),
    (21.501, False),  # spread 3.001 > 15 % of 20.0003
    (above(21.5), False),
])
def test_spread_rule_fifteen_percent_edge(top, within):
    vals = [18.5, 20.0, top]
    spread, allow, ok = rl.spread_rule(vals, coarsest_dp=1.98)
    assert allow == pytest.approx(0.15 * np.mean(vals), rel=1e-15)  # 15 % of the mean beats the coarsest dp
    assert ok is within


def test_spread_rule_fifteen_percent_exact_numbers():
    assert rl.spread_rule([18.5, 20.0, 21.5], 1.98) == (3.0, 3.0, True)


@pytest.mark.parametrize("top, within", [
    (12.0, True),  # spread 2.0 == coarsest dp 2.0 (15 % of the mean is 1.65): on the edge, inside
    (11.999, True),
    (12.001, False),
    (above(12.0), False),
])
def test_spread_rule_coarsest_dp_edge(top, within):
    spread, allow, ok = rl.spread_rule([10.0, 11.0, top], coarsest_dp=2.0)
    assert allow == 2.0
    assert ok is within


def test_spread_rule_takes_the_larger_allowance():
    # 15 % of 20 = 3 > dp 1: a spread of 2.5 (above dp, below 15 %) is within; 3.5 is outside both
    assert rl.spread_rule([18.5, 20.0, 21.0], 1.0)[1:] == (pytest.approx(0.15 * 59.5 / 3), True)
    assert not rl.spread_rule([18.0, 20.0, 21.5], 1.0)[2]
    # dp 4 > 15 % of 20: a spread of 3.5 is within, 4.001 outside
    assert rl.spread_rule([18.0, 20.0, 21.5], 4.0) == (3.5, 4.0, True)
    assert not rl.spread_rule([18.0, 20.0, 22.001], 4.0)[2]


# -- fixed h independent: the spread rule on width_1pct, with the coarsest dp of the runs --------------------------


def _exp3(w1, wh=(10.0, 10.0, 10.0), dps=(1.98, 1.32, 0.995)):
    return [sph_summary(dp=d, w1=a, wh=b) for d, a, b in zip(dps, w1, wh)]


def test_fixed_h_rule_text_states_the_allowance():
    assert "at most max(15% of its mean, one coarsest dp)" in rl.judge_fixed_h_independent({}).rule


@pytest.mark.parametrize("w1, within", [
    ((18.5, 20.0, 21.5), True),  # on the 15 % edge
    ((18.5, 20.0, 21.501), False),
    ((10.0, 11.0, 12.0), True),  # with dps (2, 1.5, 1): on the coarsest-dp edge
    ((10.0, 11.0, 12.001), False),
])
def test_fixed_h_edges(w1, within):
    dps = (1.98, 1.32, 0.995) if w1[0] == 18.5 else (2.0, 1.5, 1.0)
    runs = _exp3(w1, dps=dps)
    assert rl.judge_fixed_h_independent({"1D": runs}).verdict == (rl.HOLDS if within else rl.FAILS)
    beside = rl.judge_fixed_h_independent({"1D": runs, "3D": _exp3((10.0, 10.0, 10.0))})
    assert beside.verdict == (rl.HOLDS if within else rl.PARTLY)


def test_fixed_h_coarsest_dp_is_the_largest_of_the_runs():
    # the coarsest run given last: the allowance is still 2.0
    runs = _exp3((12.0, 11.0, 10.0), dps=(1.0, 1.5, 2.0))
    assert rl.judge_fixed_h_independent({"1D": runs}).verdict == rl.HOLDS
    runs = _exp3((12.001, 11.0, 10.0), dps=(1.0, 1.5, 2.0))
    assert rl.judge_fixed_h_independent({"1D": runs}).verdict == rl.FAILS


def test_fixed_h_only_width_1pct_is_judged():
    # width_half far outside the rule: reported in the notes, the verdict unchanged
    v = rl.judge_fixed_h_independent({"1D": _exp3((18.5, 20.0, 21.5), wh=(5.0, 10.0, 20.0))})
    assert v.verdict == rl.HOLDS and "1D: width_half outside the same rule" in v.numbers
    # width_half on the 15 % edge is "within" in the notes, just outside "outside"
    v = rl.judge_fixed_h_independent({"1D": _exp3((10.0, 10.0, 10.0), wh=(18.5, 20.0, 21.5))})
    assert "1D: width_half within the same rule" in v.numbers
    v = rl.judge_fixed_h_independent({"1D": _exp3((10.0, 10.0, 10.0), wh=(18.5, 20.0, 21.501))})
    assert "1D: width_half outside the same rule" in v.numbers
    # width_1pct outside, width_half and width_full inside: does not hold
    assert rl.judge_fixed_h_independent({"1D": _exp3((18.5, 20.0, 21.501))}).verdict == rl.FAILS


def test_fixed_h_every_verdict():
    ok, out = _exp3((18.5, 20.0, 21.5)), _exp3((18.5, 20.0, 21.501))
    assert rl.judge_fixed_h_independent({"1D": ok, "3D": ok}).verdict == rl.HOLDS
    assert rl.judge_fixed_h_independent({"1D": ok, "3D": out}).verdict == rl.PARTLY
    assert rl.judge_fixed_h_independent({"1D": out, "3D": out}).verdict == rl.FAILS
    assert rl.judge_fixed_h_independent({}).verdict == rl.NOT_JUDGED


# -- about 4h: width_full / h in [3, 5] ---------------------------------------------------------------------------


def test_four_h_rule_text_states_the_closed_band():
    assert "width_full / h lies in [3, 5]" in rl.judge_four_h({}).rule


FOUR_H = [(3.0, True), (5.0, True), (4.0, True), (3.001, True), (4.999, True), (2.999, False), (5.001, False),
          (above(3.0), True), (below(5.0), True), (below(3.0), False), (above(5.0), False), (0.0, False)]


@pytest.mark.parametrize("ratio, inside", FOUR_H)
def test_four_h_band_edges(ratio, inside):
    probe = sph_summary(h=1.0, wf=ratio)  # width_full / 1.0 is the ratio itself, to the ulp
    assert rl.judge_four_h({"p": probe}).verdict == (rl.HOLDS if inside else rl.FAILS)
    beside = rl.judge_four_h({"a": sph_summary(h=2.5, wf=10.0), "p": probe})
    assert beside.verdict == (rl.HOLDS if inside else rl.PARTLY)


@pytest.mark.parametrize("wf, inside", [(7.5, True), (12.5, True), (7.4975, False), (12.5025, False)])
def test_four_h_band_edges_at_h_2_5(wf, inside):
    # h = 2.5 mm (experiment 3): 7.5 / 2.5 == 3.0 and 12.5 / 2.5 == 5.0 exactly; 2.999 h and 5.001 h outside
    assert rl.judge_four_h({"p": sph_summary(h=2.5, wf=wf)}).verdict == (rl.HOLDS if inside else rl.FAILS)


def test_four_h_every_verdict():
    lo, hi, out = sph_summary(h=1.0, wf=3.0), sph_summary(h=1.0, wf=5.0), sph_summary(h=1.0, wf=5.001)
    assert rl.judge_four_h({"a": lo, "b": hi}).verdict == rl.HOLDS
    assert rl.judge_four_h({"a": lo, "b": out}).verdict == rl.PARTLY
    assert rl.judge_four_h({"a": sph_summary(h=1.0, wf=2.999), "b": out}).verdict == rl.FAILS
    assert rl.judge_four_h({}).verdict == rl.NOT_JUDGED


# -- full damage time: the first time peak damage >= 0.99 ---------------------------------------------------------


@pytest.mark.parametrize("level, hit", [(0.99, True), (0.991, True), (above(0.99), True), (1.0, True),
                                        (0.989, False), (below(0.99), False)])
def test_full_damage_time_edge(level, hit):
    t = np.array([0.0, 1.0, 1.2, 1.4])
    w = np.array([0.0, 0.5, level, 0.5])  # the level is reached at 1.2 only
    assert rl.full_damage_time(t, w) == (1.2 if hit else None)


def test_full_damage_time_first_hit_and_level_argument():
    t = np.array([0.0, 1.0, 1.2, 1.4])
    assert rl.full_damage_time(t, np.array([0.0, 0.99, 1.0, 1.0])) == 1.0
    assert rl.full_damage_time(t, np.array([0.0, 0.5, 0.6, 0.7]), level=0.6) == 1.2
    assert rl.full_damage_time(t, np.array([0.0, 0.5, below(0.6), 0.5]), level=0.6) is None


# -- peak falls with h: falls by more than 1e-6; else saturated (>= 0.99) and t(0.99) strictly later --------------


def _run(peak, t_full=1.5, h=1.0):
    """A run whose peak damage is 0.5 * peak until ``t_full``, then ``peak``."""
    t = np.array([0.0, 1.0, t_full, 2.0])
    return sph_summary(h=h), {"time_c": t, "peak_damage": np.array([0.0, 0.5 * peak, peak, peak])}


def _group(peaks, t_full=(1.5, 1.5, 1.5)):
    return [_run(p, tf, h) for p, tf, h in zip(peaks, t_full, (1.0, 2.0, 3.0))]


def _peak_verdict(*groups):
    return rl.judge_peak_falls_with_h({f"g{i}": g for i, g in enumerate(groups)}).verdict


def test_peak_falls_rule_text():
    r = rl.judge_peak_falls_with_h({}).rule
    assert "falls strictly" in r and "reaches 0.99 strictly later as h grows" in r
    assert "holds if every group holds, does not hold if none does better, partly otherwise" in r


@pytest.mark.parametrize("drop, falls", [
    (0.0, False),
    (0.5e-6, False),  # within the tolerance
    (1e-6, False),  # on the tolerance: not a fall
    (2e-6, True),
    (0.1, True),
])
def test_peak_falls_tolerance_edge(drop, falls):
    # unsaturated peaks, so a group that does not fall does not hold
    peaks = (0.8, 0.8 - drop, 0.5)
    assert _peak_verdict(_group(peaks)) == (rl.HOLDS if falls else rl.FAILS)


def test_peak_falls_tolerance_to_the_ulp():
    a = 0.8
    assert _peak_verdict(_group((a, a - 1e-6, 0.5))) == rl.FAILS  # b == a - 1e-6: on the edge
    assert _peak_verdict(_group((a, below(a - 1e-6), 0.5))) == rl.HOLDS  # one ulp further: falls
    assert _peak_verdict(_group((a, above(a - 1e-6), 0.5))) == rl.FAILS
    # the tolerance applies between every consecutive pair, the last included
    assert _peak_verdict(_group((0.8, 0.6, 0.6 - 1e-6))) == rl.FAILS
    assert _peak_verdict(_group((0.8, 0.6, below(0.6 - 1e-6)))) == rl.HOLDS
    # a rise is not a fall
    assert _peak_verdict(_group((0.5, 0.6, 0.4))) == rl.FAILS


@pytest.mark.parametrize("last, saturated", [(1.0, True), (0.99, True), (0.991, True), (above(0.99), True),
                                             (0.989, False), (below(0.99), False)])
def test_peak_falls_saturation_edge(last, saturated):
    # peaks 1, 1, last: no fall (1 == 1); reaching 0.99 strictly later as h grows -> partly if all saturate
    g = _group((1.0, 1.0, last), t_full=(1.2, 1.4, 1.6))
    assert _peak_verdict(g) == (rl.PARTLY if saturated else rl.FAILS)


@pytest.mark.parametrize("t3, later", [(1.6, True), (above(1.4), True), (1.4 + 1e-6, True), (1.4, False),
                                       (below(1.4), False), (1.3, False)])
def test_peak_falls_strictly_later_edge(t3, later):
    g = _group((1.0, 1.0, 1.0), t_full=(1.2, 1.4, t3))  # the last pair
    assert _peak_verdict(g) == (rl.PARTLY if later else rl.FAILS)


@pytest.mark.parametrize("t1, later", [(1.2, True), (below(1.4), True), (1.4 - 1e-6, True), (1.4, False),
                                       (above(1.4), False), (1.5, False)])
def test_peak_falls_strictly_later_edge_first_pair(t1, later):
    g = _group((1.0, 1.0, 1.0), t_full=(t1, 1.4, 1.6))
    assert _peak_verdict(g) == (rl.PARTLY if later else rl.FAILS)


def test_peak_falls_a_fall_beats_saturation():
    # saturated at 0.99 and 1 but falling by more than the tolerance: holds, whatever the times
    assert _peak_verdict(_group((1.0, 0.995, 0.99), t_full=(1.6, 1.4, 1.2))) == rl.HOLDS


def test_peak_falls_every_verdict_and_the_overall_grade():
    holds = _group((0.8, 0.7, 0.6))
    partly = _group((1.0, 1.0, 1.0), t_full=(1.2, 1.4, 1.6))
    fails = _group((0.8, 0.8, 0.6))
    assert _peak_verdict(holds) == rl.HOLDS
    assert _peak_verdict(holds, holds) == rl.HOLDS
    assert _peak_verdict(partly) == rl.PARTLY
    assert _peak_verdict(partly, partly) == rl.PARTLY
    assert _peak_verdict(holds, partly) == rl.PARTLY
    assert _peak_verdict(holds, fails) == rl.PARTLY
    assert _peak_verdict(partly, fails) == rl.PARTLY  # one group does better than "does not hold"
    assert _peak_verdict(fails) == rl.FAILS
    assert _peak_verdict(fails, fails) == rl.FAILS
    assert _peak_verdict() == rl.NOT_JUDGED


# -- dissipation: FE falls strictly with dx; SPH (max - min) / mean <= 15 % ---------------------------------------


def _fe(dds, meshes=(31, 101, 201)):
    return {n: fe_summary(n, 1, dd) for n, dd in zip(meshes, dds)}


def _sph(dds):
    return [sph_summary(dp=d, dd=v) for d, v in zip((1.98, 1.32, 0.995), dds)]


FE_FALLS, SPH_STEADY = _fe((300.0, 150.0, 100.0)), _sph((20.0, 20.0, 20.0))


def test_dissipation_rule_text():
    r = rl.judge_dissipation({}, {}).rule
    assert "falls strictly as dx falls" in r and "varies by at most 15% of its mean" in r


@pytest.mark.parametrize("dds, falls", [
    ((300.0, 200.0, 100.0), True),
    ((300.0, 200.0, 200.0), False),  # equal: not strictly
    ((300.0, 300.0, 100.0), False),
    ((300.0, 200.0, below(200.0)), True),
    ((300.0, 200.0, above(200.0)), False),
    ((300.0, 200.0, 199.999), True),
    ((300.0, 200.0, 200.001), False),
])
def test_dissipation_fe_strict_fall_edge(dds, falls):
    assert rl.judge_dissipation(_fe(dds), {"1D": SPH_STEADY}).verdict == (rl.HOLDS if falls else rl.PARTLY)


def test_dissipation_fe_ordered_by_mesh_and_needs_two_meshes():
    # given out of order: sorted by the number of elements (dx falling)
    fe = {201: fe_summary(201, 1, 100.0), 31: fe_summary(31, 1, 300.0), 101: fe_summary(101, 1, 150.0)}
    assert rl.judge_dissipation(fe, {"1D": SPH_STEADY}).verdict == rl.HOLDS
    fe = {201: fe_summary(201, 1, 300.0), 31: fe_summary(31, 1, 100.0), 101: fe_summary(101, 1, 150.0)}
    assert rl.judge_dissipation(fe, {"1D": SPH_STEADY}).verdict == rl.PARTLY
    # one mesh shows no fall
    assert rl.judge_dissipation(_fe((300.0,)), {"1D": SPH_STEADY}).verdict == rl.PARTLY
    assert rl.judge_dissipation(_fe((300.0, 299.0), (31, 101)), {"1D": SPH_STEADY}).verdict == rl.HOLDS


@pytest.mark.parametrize("dds, steady", [
    ((18.5, 20.0, 21.5), True),  # (max - min) / mean = 3 / 20 == 0.15: on the edge, inside
    ((18.5, 20.0, 21.499), True),
    ((18.5, 20.0, 21.501), False),
    ((18.5, 20.0, above(21.5)), False),
    ((20.0, 20.0, 20.0), True),
    ((0.0, 0.0, 0.0), False),  # no dissipation at all: the relative spread is taken as infinite
])
def test_dissipation_sph_fifteen_percent_edge(dds, steady):
    v = rl.judge_dissipation(FE_FALLS, {"1D": _sph(dds)})
    assert v.verdict == (rl.HOLDS if steady else rl.PARTLY)
    assert any(("(<= 15%)" if steady else "(> 15%)") in n for n in v.numbers)
    beside = rl.judge_dissipation(FE_FALLS, {"1D": SPH_STEADY, "3D": _sph(dds)})  # every dimension run
    assert beside.verdict == (rl.HOLDS if steady else rl.PARTLY)


def test_dissipation_every_verdict():
    flat, varies = _fe((300.0, 300.0, 100.0)), _sph((18.5, 20.0, 21.501))
    assert rl.judge_dissipation(FE_FALLS, {"1D": SPH_STEADY}).verdict == rl.HOLDS
    assert rl.judge_dissipation(FE_FALLS, {"1D": varies}).verdict == rl.PARTLY
    assert rl.judge_dissipation(flat, {"1D": SPH_STEADY}).verdict == rl.PARTLY
    assert rl.judge_dissipation(flat, {"1D": varies}).verdict == rl.FAILS


def test_dissipation_without_runs_is_graded_not_left_unjudged():
    # The module docstring says "not judged when the runs it needs are missing", but this rule never gives it:
    # without experiment 3 the SPH half counts as failed, without FE meshes the FE half does (reported, issue 19).
    assert rl.judge_dissipation(FE_FALLS, {}).verdict == rl.PARTLY
    assert rl.judge_dissipation({}, {"1D": SPH_STEADY}).verdict == rl.PARTLY
    assert rl.judge_dissipation({}, {}).verdict == rl.FAILS


def test_dissipation_no_sph_dissipation_is_an_infinite_spread():
    v = rl.judge_dissipation(FE_FALLS, {"1D": _sph((0.0, 0.0, 0.0))})
    assert v.verdict == rl.PARTLY
    assert "SPH experiment 3 (1D): relative spread of dissipated_damage inf% (> 15%)" in v.numbers


# -- closeness ratio and SPH closer to nonlocal: d_nl / d_ex < 1 --------------------------------------------------


def test_closeness_ratio_zero_edges():
    assert rl.closeness_ratio(0.0, 0.0) == 1.0
    assert rl.closeness_ratio(5e-324, 0.0) == INF  # the smallest positive distance from the nonlocal one
    assert rl.closeness_ratio(0.0, 5e-324) == 0.0  # the smallest positive distance from the exact one
    assert rl.closeness_ratio(3.0, 3.0) == 1.0
    assert rl.closeness_ratio(below(3.0), 3.0) < 1.0
    assert rl.closeness_ratio(above(3.0), 3.0) > 1.0


def test_sph_closer_rule_text():
    r = rl.judge_sph_closer_to_nonlocal([]).rule
    assert "Holds if d_nl < d_ex for every run in both fields" in r and "not judged without a calibrated run" in r


@pytest.mark.parametrize("d_nl, d_ex, closer", [
    (3.0, 3.0, False),  # equal: not closer
    (below(3.0), 3.0, True),
    (above(3.0), 3.0, False),
    (2.999, 3.0, True),
    (3.001, 3.0, False),
    (0.0, 0.0, False),  # both matched exactly: not closer
    (0.0, 5e-324, True),
    (5e-324, 0.0, False),
])
@pytest.mark.parametrize("field", rl.NL_JUDGED)
def test_sph_closer_edges(field, d_nl, d_ex, closer):
    other = "omega" if field == "eps" else "eps"
    alone = nl_row("a", {field: d_nl, other: 1.0}, {field: d_ex, other: 2.0})  # the other field closer
    assert rl.judge_sph_closer_to_nonlocal([alone]).verdict == (rl.HOLDS if closer else rl.PARTLY)
    both = nl_row("a", {field: d_nl, other: d_nl}, {field: d_ex, other: d_ex})
    assert rl.judge_sph_closer_to_nonlocal([both]).verdict == (rl.HOLDS if closer else rl.FAILS)


def test_sph_closer_displacement_and_stress_are_not_judged():
    for f in ("u", "sigma"):
        far = nl_row("a", {"eps": 1.0, "omega": 1.0, f: 3.0}, {"eps": 2.0, "omega": 2.0, f: 3.0})
        assert rl.judge_sph_closer_to_nonlocal([far]).verdict == rl.HOLDS
        gone = nl_row("a", {"eps": 1.0, "omega": 1.0, f: None}, {"eps": 2.0, "omega": 2.0})  # not skipped
        assert rl.judge_sph_closer_to_nonlocal([gone]).verdict == rl.HOLDS


def test_sph_closer_every_verdict_and_skipping():
    yes = nl_row("a", {"eps": 1.0, "omega": 1.0}, {"eps": 2.0, "omega": 2.0})
    no = nl_row("b", {"eps": 2.0, "omega": 2.0}, {"eps": 2.0, "omega": 2.0})
    assert rl.judge_sph_closer_to_nonlocal([yes, yes]).verdict == rl.HOLDS
    assert rl.judge_sph_closer_to_nonlocal([yes, no]).verdict == rl.PARTLY
    assert rl.judge_sph_closer_to_nonlocal([no, no]).verdict == rl.FAILS
    assert rl.judge_sph_closer_to_nonlocal([]).verdict == rl.NOT_JUDGED
    # left out: no calibrated l, or no nonlocal distance in a judged field
    for skip in (nl_row("s", {"eps": 1.0, "omega": 1.0}, {"eps": 2.0, "omega": 2.0}, ell=None),
                 nl_row("s", {"eps": None, "omega": 1.0}, {"eps": 2.0, "omega": 2.0}),
                 nl_row("s", {"eps": 1.0, "omega": None}, {"eps": 2.0, "omega": 2.0})):
        assert rl.judge_sph_closer_to_nonlocal([skip]).verdict == rl.NOT_JUDGED
        assert rl.judge_sph_closer_to_nonlocal([no, skip]).verdict == rl.FAILS
        assert rl.judge_sph_closer_to_nonlocal([yes, skip]).verdict == rl.HOLDS
    # l = 0 is a calibrated length, not a missing one
    zero_l = nl_row("z", {"eps": 1.0, "omega": 1.0}, {"eps": 2.0, "omega": 2.0}, ell=0.0)
    assert rl.judge_sph_closer_to_nonlocal([zero_l]).verdict == rl.HOLDS


def test_sph_closer_factor_counts_strictly_closer_runs():
    rows = [nl_row("a", {"eps": 1.0, "omega": 1.0}, {"eps": 2.0, "omega": 2.0}),
            nl_row("b", {"eps": 2.0, "omega": 2.0}, {"eps": 2.0, "omega": 2.0})]
    eps = next(n for n in rl.judge_sph_closer_to_nonlocal(rows).numbers if n.startswith("eps"))
    assert "1 of 2 runs closer" in eps  # a factor of exactly 1 is not closer


# -- stable criterion: the smallest median |drift| ----------------------------------------------------------------


def test_stable_criterion_smallest_median_abs_edges():
    # a tie goes to the first criterion given
    assert rl.stable_criterion({"energy": [0.1, -0.2, 0.3], "width_half": [-0.2, 0.1, 0.3]})[0] == "energy"
    assert rl.stable_criterion({"width_half": [-0.2, 0.1, 0.3], "energy": [0.1, -0.2, 0.3]})[0] == "width_half"
    # one ulp smaller wins, one ulp larger loses
    assert rl.stable_criterion({"energy": [0.2], "width_half": [below(0.2)]})[0] == "width_half"
    assert rl.stable_criterion({"energy": [0.2], "width_half": [above(0.2)]})[0] == "energy"
    # the magnitude: a drift of -0.3 is larger than one of 0.2
    assert rl.stable_criterion({"energy": [-0.3], "width_half": [0.2]})[0] == "width_half"
    # the median, not the mean: [0.01, 0.01, 0.9] (median 0.01) beats [0.1, 0.1, 0.1] (mean 0.1 < 0.307)
    best, stats = rl.stable_criterion({"energy": [0.1, 0.1, 0.1], "width_half": [0.01, 0.9, 0.01]})
    assert best == "width_half" and stats["width_half"]["median_abs"] == 0.01
    assert stats["width_half"]["min"] == 0.01 and stats["width_half"]["max"] == 0.9


def test_stable_criterion_missing_drifts():
    best, stats = rl.stable_criterion({"energy": [None, None], "width_half": [None, 0.5]})
    assert best == "width_half" and list(stats) == ["width_half"] and stats["width_half"]["n"] == 1
    assert rl.stable_criterion({}) == (None, {})
    assert rl.stable_criterion({"energy": []}) == (None, {})
