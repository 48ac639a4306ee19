"""Tests aimed at the mutants of src/tlsph/problem/measures.py that survived tests/test_results.py (issue 19).

Each test names the surviving mutants it kills, by cosmic-ray operator and occurrence (the numbering of
`cr-report --show-diff runs/mutate/measures.sqlite`). The 8 survivors not named here are equivalent:

* ReplaceBinaryOperator_BitAnd_Mul 0 (``above_a * above_b``): numpy's product of two bool arrays is their
  logical and, as a bool array, so the mask is the same.
* ReplaceComparisonOperator_Eq_LtE 0 in rel_l2 (``den <= 0.0``): den is a square root of a sum of squares,
  never negative (and NaN fails both comparisons).
* The ``peak > 0`` guards of width_half / count_half changed to ``!= 0``, ``>= 0`` or ``> -1``
  (ReplaceComparisonOperator_Gt_NotEq 2 and 5, ReplaceComparisonOperator_Gt_GtE 2 and 5, NumberReplacer 19
  and 23): they only differ for peak <= 0, and then half = peak / 2 >= peak >= every omega, so no point and no
  part of a segment is strictly above half; zone_length and the count give 0, as the guard does.
"""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.problem import measures as ms

# -- zone_length / widths on two points ------------------------------------------------------------------------------


def test_zone_length_of_a_single_segment():
    """Two axis points form one segment, which is measured like any other.

    Kills ReplaceComparisonOperator_Lt_Eq 0 (``x.size == 2``), ReplaceComparisonOperator_Lt_LtE 0
    (``x.size <= 2``) and NumberReplacer 4 (``x.size < 3``): each returns 0 for a two-point axis.
    """
    assert ms.zone_length([0.0, 2.0], [1.0, 1.0], 0.5) == pytest.approx(2.0, rel=1e-15)
    # a crossing inside the segment: omega = x / 2 is above 0.5 on [1, 2], omega = 1 - x / 2 above 0.25 on [0, 1.5]
    assert ms.zone_length([0.0, 2.0], [0.0, 1.0], 0.5) == pytest.approx(1.0, rel=1e-15)
    assert ms.zone_length([0.0, 2.0], [1.0, 0.0], 0.25) == pytest.approx(1.5, rel=1e-15)
    w = ms.widths([-1.0, 1.0], [1.0, 1.0])
    assert w["width_1pct"] == pytest.approx(2.0) and w["width_full"] == pytest.approx(2.0)
    assert w["width_half"] == pytest.approx(2.0)
    assert (w["count_1pct"], w["count_half"], w["count_full"]) == (2, 2, 2)


def test_zone_length_of_a_single_point_given_as_a_scalar():
    """A single axis point has no length, also when the profile is passed as 0-d arrays (scalars).

    Kills NumberReplacer 5 (``x.size < 1``): for 1-D input this mutant is equivalent (one point gives an empty
    ``np.diff``), but a 0-d ``x`` reaches ``w[:-1]`` and raises IndexError.
    """
    assert ms.zone_length(0.0, 1.0, 0.5) == 0.0
    assert ms.zone_length(np.float64(3.0), np.float64(0.0), 0.01) == 0.0
    w = ms.widths(0.0, 1.0)
    assert w["width_1pct"] == w["width_half"] == w["width_full"] == 0.0
    assert (w["count_1pct"], w["count_full"]) == (1, 1)


# -- widths: counts strictly above the threshold, the empty profile ---------------------------------------------------


def test_count_half_is_strictly_above_half_the_peak():
    """``count_half`` counts the points strictly above half the peak (docs/results.md), not those equal to it.

    Kills ReplaceComparisonOperator_Gt_GtE 4 (``w >= half``), which counts the two points at exactly peak / 2.
    """
    x = np.arange(5.0)
    omega = np.array([0.0, 0.5, 1.0, 0.5, 0.0])
    w = ms.widths(x, omega)
    assert w["peak_damage"] == 1.0
    assert w["count_half"] == 1
    assert w["width_half"] == pytest.approx(2.0 * 2.0 * (1 - 0.5), rel=1e-12)
    # the same with a peak that is not 1: the points at 0.3 = 0.6 / 2 are not counted
    w = ms.widths(x, np.array([0.1, 0.3, 0.6, 0.3, 0.2]))
    assert w["count_half"] == 1
    assert ms.widths(x, np.array([0.1, 0.30001, 0.6, 0.3, 0.2]))["count_half"] == 2


def test_widths_of_an_empty_profile_are_zero():
    """An empty profile has peak damage 0 and every width and count 0.

    Kills NumberReplacer 14 (``else 1.0``) and NumberReplacer 15 (``else -1.0``): the peak of an empty profile.
    """
    w = ms.widths([], [])
    assert w == {
        "peak_damage": 0.0,
        "width_1pct": 0.0,
        "width_half": 0.0,
        "width_full": 0.0,
        "count_1pct": 0,
        "count_half": 0,
        "count_full": 0,
    }
    assert isinstance(w["peak_damage"], float)


# -- observed_order ---------------------------------------------------------------------------------------------------


def test_observed_order_of_an_exact_power_law():
    """errors = C h^p gives the slope p, whatever C.

    Kills NumberReplacer 32 (degree 2: the leading coefficient, the curvature, is 0), NumberReplacer 33
    (degree 0: the mean of log(error)), NumberReplacer 34 (``[1]``: the intercept log C) and NumberReplacer 35
    (``[-1]``: the same intercept).
    """
    h = np.array([0.1, 0.05, 0.025, 0.0125])
    for C, p in ((3.0, 2.0), (0.2, 1.0), (50.0, 0.5)):
        assert ms.observed_order(h, C * h**p) == pytest.approx(p, rel=1e-10)
    # lists work too
    assert ms.observed_order([1.0, 0.5, 0.25], [8.0, 1.0, 0.125]) == pytest.approx(3.0, rel=1e-12)


def test_observed_order_is_the_least_squares_slope():
    """For errors that are not a power law, the result is the least-squares slope of log(e) against log(h).

    Kills the same mutants as above (NumberReplacer 32, 33, 34, 35) on a noisy convergence series.
    """
    h = np.array([0.2, 0.1, 0.05, 0.025, 0.0125])
    e = np.array([0.09, 0.021, 0.0061, 0.0014, 0.00037])
    lx, ly = np.log(h), np.log(e)
    slope = np.sum((lx - lx.mean()) * (ly - ly.mean())) / np.sum((lx - lx.mean()) ** 2)
    assert ms.observed_order(h, e) == pytest.approx(slope, rel=1e-10)


# -- centre_value -----------------------------------------------------------------------------------------------------


def test_centre_value_straddling_pair_away_from_the_middle_index():
    """Without a point at 0, the mean of the two points that straddle 0, wherever they are in the array.

    Kills ReplaceBinaryOperator_Sub_RShift 5 (``f[right >> 1]``): with right = 3 it takes f[1] instead of f[2]
    (test_results.py only has right = 2, where right >> 1 == right - 1).
    """
    x = np.array([-2.5, -1.5, -0.5, 0.5, 1.5])
    f = np.array([1.0, 2.0, 4.0, 8.0, 16.0])
    assert ms.centre_value(x, f) == 6.0
    # more asymmetric axes: the straddling pair at every position
    for n_left in range(1, 7):
        x = np.concatenate([-0.25 - np.arange(n_left)[::-1], 0.75 + np.arange(3)])
        f = 2.0 ** np.arange(x.size)
        assert ms.centre_value(x, f) == 0.5 * (f[n_left - 1] + f[n_left])


def test_centre_value_tolerance_scales_with_a_long_bar():
    """On a long bar (length 1000), a point 1e-7 off 0 is the point at 0: the tolerance is 1e-9 of the length.

    Kills ReplaceBinaryOperator_Mul_Div 3 (tolerance 1e-9 / length), ReplaceBinaryOperator_Mul_FloorDiv 3
    (tolerance 0), ReplaceBinaryOperator_Mul_Mod 3 (tolerance 1e-9) and ReplaceBinaryOperator_Mul_Pow 3
    (tolerance 1e-9 ** length): each averages the straddling pair instead. Its last case (the pair f[4], f[5])
    also kills ReplaceBinaryOperator_Sub_RShift 5.
    """
    x = np.linspace(-500.0, 500.0, 11)
    x[5] = 1e-7
    f = np.arange(11.0) ** 2
    assert ms.centre_value(x, f) == f[5]
    x[5] = -5e-7
    assert ms.centre_value(x, f) == f[5]
    # well beyond the tolerance (1e-6 here): the mean of the straddling pair
    x[5] = 2e-6
    assert ms.centre_value(x, f) == 0.5 * (f[4] + f[5])


def test_centre_value_tolerance_edges_on_short_bars():
    """For a bar no longer than 1 the tolerance is the absolute 1e-9: on the edge the point counts as at 0,
    just outside it does not, and it does not shrink with the length.

    Kills ReplaceComparisonOperator_LtE_Lt 0 (``<``: a point exactly on the edge 1e-9 is not at 0),
    NumberReplacer 38 (``max(2.0, ...)``: a point 1.5e-9 off 0 on a unit bar would count as at 0) and
    NumberReplacer 39 (``max(0.0, ...)``: the tolerance on a bar of length 0.01 would be 1e-11).
    """
    f = np.array([1.0, 2.0, 4.0])
    # unit bar (ptp exactly 1.0): on the edge
    assert ms.centre_value(np.array([-0.5, 1e-9, 0.5]), f) == 2.0
    # just outside: the mean of the pair that straddles 0
    assert ms.centre_value(np.array([-0.5, 1.5e-9, 0.5]), f) == 1.5
    assert ms.centre_value(np.array([-0.5, -1.5e-9, 0.5]), f) == 3.0
    # a short bar (length 0.01): the tolerance is still 1e-9, not 1e-9 of the length
    assert ms.centre_value(np.array([-0.005, 5e-10, 0.005]), f) == 2.0
    assert ms.centre_value(np.array([-0.005, 2e-9, 0.005]), f) == 1.5


def test_relative_spread_of_small_positive_values():
    """A mean below 1 is still positive: the spread is finite.

    Kills NumberReplacer on the guard (``v.mean() > 1``), which gives inf for every measure below 1 (widths in
    mm of a fine bar, energies in mJ)."""
    assert ms.relative_spread([0.2, 0.3]) == pytest.approx(0.4, rel=1e-14)
