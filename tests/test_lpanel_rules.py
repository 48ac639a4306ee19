"""The L-panel study's rules (tlsph.paper.lpanel_rules) and the crack-path measure, on constructed inputs at the
edges of each rule (issue 33: "the rule functions have unit tests on constructed inputs at their edges")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tlsph.paper import lpanel_rules as lr
from tlsph.paper.rules import FAILS, HOLDS, NOT_JUDGED, PARTLY
from tlsph.problem.measures import crack_path, path_distance


def _run(name, dp=5.0, h=10.0, widths=(20.0, 20.0, 20.0, 20.0), **kw):
    r = {"run": name, "dp": dp, "h": h, "peak_force": 10000.0, "energy": 1000.0, "numerical": 10.0, "u_at_peak": 0.3,
         "ke_peak": 0.01, "ke_end": 0.01}
    for (x, m), w in zip([(x, m) for x in lr.SEGMENTS for m in lr.WIDTHS], widths):
        r[lr.width_key(m, x)] = w
    r.update(kw)
    return r


def test_width_allowance_is_ten_percent_or_one_coarsest_dp():
    assert lr.width_allowance(1.0, 20.0) == 0.10
    assert lr.width_allowance(4.0, 20.0) == 0.2  # dp / w above 10 %: what resolution alone allows
    assert lr.width_allowance(1.0, 0.0) == math.inf


@pytest.mark.parametrize("w2, verdict", [(21.0, HOLDS), (21.02, PARTLY)])
def test_band_dp_independent_at_its_edge(w2, verdict):
    """Spread (max - min) / mean of 10 % exactly holds (19 and 21 mm: 2 / 20), a little more does not; the other
    three widths stay equal, so one of four fails: partly."""
    a = _run("a", dp=1.0, widths=(19.0, 20.0, 20.0, 20.0))
    b = _run("b", dp=0.5, widths=(w2, 20.0, 20.0, 20.0))
    v = lr.judge_band_dp_independent([a, b])
    assert v.verdict == verdict
    assert len(v.table) == 1 + len(lr.SEGMENTS) * len(lr.WIDTHS)


def test_band_dp_independent_allows_one_coarsest_dp_and_needs_two_runs():
    a = _run("a", dp=4.0, widths=(18.0, 18.0, 18.0, 18.0))
    b = _run("b", dp=2.0, widths=(22.0, 22.0, 22.0, 22.0))  # 20 % spread, coarsest dp / w = 4 / 20 = 20 %
    assert lr.judge_band_dp_independent([a, b]).verdict == HOLDS
    assert lr.judge_band_dp_independent([a]).verdict == NOT_JUDGED


def test_doubling_ratio():
    assert lr.doubling_ratio(5.0, 10.0, 10.0, 20.0) == 2.0
    assert lr.doubling_ratio(5.0, 10.0, 20.0, 40.0) == pytest.approx(2.0)  # a factor 4 is two doublings
    assert lr.doubling_ratio(5.0, 10.0, 20.0, 10.0 * 1.5 ** 2) == pytest.approx(1.5)


@pytest.mark.parametrize("ratio, verdict", [(1.6, HOLDS), (2.4, HOLDS), (1.59, PARTLY), (2.41, PARTLY)])
def test_band_follows_h_at_its_edges(ratio, verdict):
    a = _run("a", h=5.0, widths=(5.0, 5.0, 5.0, 5.0))
    b = _run("b", h=10.0, widths=(5.0 * ratio, 10.0, 10.0, 10.0))  # one width at the edge, three at 2.0
    assert lr.judge_band_follows_h([b, a]).verdict == verdict  # (sorted by h inside)


def test_band_follows_h_fails_when_the_width_stays():
    runs = [_run(f"h{h}", h=h) for h in (5.0, 10.0, 20.0)]  # all 20 mm wide
    v = lr.judge_band_follows_h(runs)
    assert v.verdict == FAILS and len(v.table) == 1 + 2 * len(lr.SEGMENTS) * len(lr.WIDTHS)


@pytest.mark.parametrize("e2, p2, verdict", [(1050.0, 10250.0, HOLDS), (1052.0, 10250.0, PARTLY),
                                             (1050.0, 10260.0, PARTLY), (1100.0, 11000.0, FAILS)])
def test_energy_and_peak_dp_independent_at_their_edges(e2, p2, verdict):
    """Energy spread 10 % (950 and 1050: 100 / 1000) and peak spread 5 % (9750 and 10250: 500 / 10000) hold."""
    a = _run("a", energy=950.0, peak_force=9750.0)
    b = _run("b", energy=e2, peak_force=p2)
    assert lr.judge_energy_dp_independent([a, b]).verdict == verdict


@pytest.mark.parametrize("fe_energy, fe_peak, verdict", [(1150.0, 11000.0, HOLDS), (850.0, 9000.0, HOLDS),
                                                         (1151.0, 11000.0, FAILS), (1150.0, 11001.0, FAILS)])
def test_prediction_at_its_edges(fe_energy, fe_peak, verdict):
    sph = _run("sph", energy=1000.0, peak_force=10000.0)
    fe = {"run": "fe", "l": 10.5, "energy": fe_energy, "peak_force": fe_peak}
    assert lr.judge_prediction([(sph, fe)]).verdict == verdict


def test_prediction_judges_l_over_h_by_the_two_uncertainties():
    sph, fe = _run("sph"), {"run": "fe", "l": 10.5, "energy": 1000.0, "peak_force": 10000.0}
    v = lr.judge_prediction([(sph, fe)], (1.25, 0.125), (1.0, 0.125))  # |a - b| = u_a + u_b: they touch
    assert v.verdict == HOLDS and "they agree" in v.numbers[0]
    v = lr.judge_prediction([(sph, fe)], (1.5, 0.125), (1.0, 0.125))
    assert v.verdict == PARTLY and "differ by 0.25 beyond" in v.numbers[0]


@pytest.mark.parametrize("peaks, verdict", [((7220 * 0.85, 7220 * 0.85 * 1.05), HOLDS), ((6137.0 - 1.0, 6400.0), PARTLY),
                                            ((7000.0, 8000.0), PARTLY)])
def test_crack_band_runs_against_h_and_the_experiment(peaks, verdict):
    """Each peak within 15 % of 7.22 kN (6137 N is 15 % below) and the peaks within 10 % of each other."""
    runs = [_run(f"h{h}", h=h, peak_force=p) for h, p in zip((5.0, 10.0), peaks)]
    assert lr.judge_crack_band(runs).verdict == verdict


def test_crack_band_energy_spread():
    runs = [_run("a", h=5.0, peak_force=7220.0, energy=900.0), _run("b", h=10.0, peak_force=7220.0, energy=1100.0)]
    v = lr.judge_crack_band(runs)  # energy spread 20 %: one of four checks fails
    assert v.verdict == PARTLY and "energy 20.0 %" in v.numbers[0]


def test_local_fe_fails_at_its_edge_and_says_when_the_study_is_not_sensitive():
    assert lr.judge_local_fe_fails({5.0: 1000.0, 2.5: 800.0, 1.25: 700.0}).verdict == HOLDS  # 30 % exactly
    v = lr.judge_local_fe_fails({5.0: 1000.0, 1.25: 710.0})
    assert v.verdict == FAILS and any("not sensitive enough" in n for n in v.numbers)
    assert lr.judge_local_fe_fails({5.0: 1000.0}).verdict == NOT_JUDGED
    assert lr.judge_local_fe_fails({2.5: 1000.0, 1.25: 500.0}).verdict == NOT_JUDGED  # not the planned pair
    assert lr.judge_local_fe_fails({5.0: 0.0, 1.25: 0.0}).verdict == NOT_JUDGED  # no damage: nothing to lose


def test_numerical_dissipation_marks_the_energy_claims():
    v, reliable = lr.judge_numerical([_run("a", numerical=49.0), _run("b", numerical=10.0)])
    assert v.verdict == HOLDS and reliable
    v, reliable = lr.judge_numerical([_run("a", numerical=50.0), _run("b", numerical=10.0)])  # 5 % is not below
    assert v.verdict == FAILS and not reliable  # all or nothing: one run spoils the energy claims
    v, reliable = lr.judge_numerical([_run("a", energy=0.0)])
    assert v.verdict == FAILS and not reliable
    assert lr.judge_numerical([]) [1] is False


def test_quasi_static_at_two_percent():
    assert lr.quasi_static(_run("a", ke_peak=0.02, ke_end=0.02))
    assert not lr.quasi_static(_run("a", ke_peak=0.0201))
    assert not lr.quasi_static(_run("a", ke_end=0.0201))


def _band(y0, slope, dp=2.5, half=4.0):
    """Particles of a 200 x 200 mm patch (x 50..250, y 150..350) at spacing dp, damaged 1 within ``half`` mm of the
    line y = y0 + slope (x - 250), 0 elsewhere."""
    g = np.arange(50.0 + dp / 2, 250.0, dp)
    X, Y = np.meshgrid(g, np.arange(150.0 + dp / 2, 350.0, dp))
    X, Y = X.ravel(), Y.ravel()
    om = (np.abs(Y - (y0 + slope * (X - 250.0))) <= half).astype(float)
    return np.c_[X, Y, np.zeros_like(X)], om


def test_crack_path_follows_a_straight_band():
    P, om = _band(250.0, 0.2)
    s, y = crack_path(P, om, 2.5)
    assert s.size == 80 and s[0] == pytest.approx(51.25) and np.all(np.diff(s) == pytest.approx(2.5))
    assert np.max(np.abs(y - (250.0 + 0.2 * (s - 250.0)))) < 1.25  # within half a spacing of the band's centre
    assert crack_path(P, np.zeros_like(om), 2.5)[0].size == 0
    assert crack_path(P, 0.9 * np.ones_like(om), 2.5)[0].size == 0  # above 0.9 only


def test_path_distance_over_the_common_stretch():
    a = crack_path(*_band(250.0, 0.0), 2.5)
    b = crack_path(*_band(255.0, 0.0), 2.5)
    d, over = path_distance(a, b)
    assert d == pytest.approx(5.0, abs=1e-9) and over == pytest.approx(a[0][-1] - a[0][0])
    short = (a[0][a[0] > 200.0], a[1][a[0] > 200.0])
    assert path_distance(a, short)[1] == pytest.approx(short[0][-1] - short[0][0])
    assert path_distance(a, (np.empty(0), np.empty(0))) == (math.inf, 0.0)
    far = (a[0] + 500.0, a[1])
    assert path_distance(a, far) == (math.inf, 0.0)


@pytest.mark.parametrize("offset, verdict", [(0.0, HOLDS), (12.0, PARTLY)])
def test_paths_within_one_h(offset, verdict):
    """Sweep A's paths 5 mm apart (h = 10 mm: within); the FE path ``offset`` further: beyond one h it fails."""
    runs = [_run("a", path=crack_path(*_band(250.0, 0.1), 2.5)), _run("b", path=crack_path(*_band(255.0, 0.1), 2.5))]
    fe = {"run": "fe", "path": crack_path(*_band(250.0 + offset, 0.1), 2.5)}
    v = lr.judge_paths(runs, fe)
    assert v.verdict == verdict and len(v.table) == 1 + 3
    assert lr.judge_paths([]).verdict == NOT_JUDGED


def test_band_rules_fail_without_a_band_and_survive_missing_widths():
    """A width of 0 (no band across the segment) or a missing one (no probe) fails the check instead of passing
    (0 / 0) or raising; two runs at one h give no ratio."""
    zero = [_run("a", dp=1.0, widths=(0.0,) * 4), _run("b", dp=0.5, widths=(0.0,) * 4)]
    assert lr.judge_band_dp_independent(zero).verdict == FAILS
    gone = [_run("a", dp=1.0), _run("b", dp=0.5, widths=(None, 20.0, 20.0, 20.0))]
    assert lr.judge_band_dp_independent(gone).verdict == PARTLY
    assert lr.judge_band_follows_h([_run("a", h=5.0), _run("b", h=5.0)]).verdict == FAILS
    assert lr.judge_band_follows_h([_run("a", h=5.0), _run("b", h=10.0, widths=(None, 40.0, 40.0, 40.0))]).verdict \
        == PARTLY


def test_path_distance_is_symmetric():
    a = crack_path(*_band(250.0, 0.0), 2.5)
    bump = (a[0], np.where(np.abs(a[0] - 150.0) < 3.0, a[1] + 9.0, a[1]))  # a 9 mm kink at x = 150 mm
    coarse = (a[0][::8], a[1][::8])  # a coarser path that steps over the kink
    assert path_distance(bump, coarse)[0] == path_distance(coarse, bump)[0] == pytest.approx(9.0)


def test_calibrated_length_interpolates_the_bracketing_grid_pair_and_never_extrapolates():
    """D(l) of a grid (4, 6, 8 mm: 1000, 1400, 2200 mJ): 1200 mJ lies between 4 and 6 mm, at 5 mm; a grid energy
    gives its own l; energies below the smallest or above the largest give None, as does a grid of one run; the
    order of the grid's runs does not matter."""
    grid = [(8.0, 2200.0), (4.0, 1000.0), (6.0, 1400.0)]
    assert lr.calibrated_length(grid, 1200.0) == pytest.approx(5.0)
    assert lr.calibrated_length(grid, 1800.0) == pytest.approx(7.0)
    assert lr.calibrated_length(grid, 1400.0) == pytest.approx(6.0)
    assert lr.calibrated_length(grid, 1000.0) == pytest.approx(4.0)
    assert lr.calibrated_length(grid, 2200.0) == pytest.approx(8.0)
    assert lr.calibrated_length(grid, 999.0) is None and lr.calibrated_length(grid, 2201.0) is None
    assert lr.calibrated_length([(4.0, 1000.0)], 1000.0) is None
    assert lr.calibrated_length([(4.0, 1000.0), (6.0, 1000.0)], 1000.0) == pytest.approx(4.0)


def test_l_over_h_spread_needs_two_runs():
    assert lr.l_over_h_spread([(5.0, 5.0)]) is None
    mean, sd = lr.l_over_h_spread([(5.0, 5.0), (10.0, 12.0)])
    assert mean == pytest.approx(1.1) and sd == pytest.approx(0.1 * math.sqrt(2))


def test_a_separate_damaged_zone_does_not_pull_the_crack_path():
    """The straight band of test_crack_path_follows_a_straight_band plus a fully damaged 15 x 15 mm zone 40 mm below
    it near its right end (as damage at the clamped edge's inner end would be): the path is the band's, bin for bin,
    where averaging every point above 0.9 of a column would pull it tens of mm down over the zone's columns; a
    zone joined to the band (a branch touching it) is part of the crack."""
    P, om = _band(250.0, 0.0)
    alone = crack_path(P, om, 2.5)
    zone = (P[:, 0] > 200.0) & (P[:, 0] < 215.0) & (P[:, 1] > 195.0) & (P[:, 1] < 210.0)
    s, y = crack_path(P, np.where(zone, 1.0, om), 2.5)
    assert np.array_equal(s, alone[0]) and np.array_equal(y, alone[1])
    joined = (P[:, 0] > 200.0) & (P[:, 0] < 215.0) & (P[:, 1] > 231.0) & (P[:, 1] < 250.0)
    s, y = crack_path(P, np.where(joined, 1.0, om), 2.5)
    over = (s > 200.0) & (s < 215.0)
    assert np.all(y[over] < 249.0)  # the branch belongs to the crack: its columns' centre moves down


def test_largest_cluster_joins_steps_up_to_its_reach():
    from tlsph.problem.measures import largest_cluster

    P = np.array([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (10.0, 0.0), (11.0, 0.0), (2.0, 1.0)])
    assert largest_cluster(P, 1.0).tolist() == [True, True, True, False, False, True]
    assert largest_cluster(P, 0.99).tolist() == [True, False, False, False, False, False]  # ties: the first
    assert largest_cluster(P, 8.0).all()
    assert largest_cluster(np.empty((0, 2)), 1.0).size == 0


def test_calibrated_length_takes_the_first_bracketing_pair_of_a_non_monotonic_grid():
    grid = [(4.0, 1000.0), (6.0, 1400.0), (8.0, 1200.0)]  # D falls from 6 to 8 mm: 1300 mJ is bracketed twice
    assert lr.calibrated_length(grid, 1300.0) == pytest.approx(5.5)
