"""The report's rules: constructed summaries for both outcomes, and the quick 1D runs judged consistently."""

import numpy as np
import pytest

from tlsph.paper import nonlocal_study as ns
from tlsph.paper import page
from tlsph.paper import report as rp
from tlsph.paper import rules as rl


def fe_summary(n, count_full, dd=100.0):
    dx = 200 / n
    return {"dp": dx, "count_full": count_full, "width_full": 0.05 * dx * count_full, "dissipated_damage": dd}


def sph_summary(name="r", dp=1.0, h=1.3, count_full=5, w1=10.0, wh=6.0, wf=4.0, dd=300.0, lam=None, peak=1.0):
    return {"case": name, "dp": dp, "h": h, "lambda": lam if lam is not None else h / dp, "count_full": count_full,
            "width_1pct": w1, "width_half": wh, "width_full": wf, "dissipated_damage": dd, "peak_damage": peak}


def test_fe_localises_both_outcomes():
    assert rl.judge_fe_localises({n: fe_summary(n, 1) for n in (31, 101, 201)}).verdict == rl.HOLDS
    assert rl.judge_fe_localises({31: fe_summary(31, 1), 101: fe_summary(101, 5)}).verdict == rl.PARTLY
    assert rl.judge_fe_localises({n: fe_summary(n, 7) for n in (31, 101)}).verdict == rl.FAILS
    assert rl.judge_fe_localises({n: fe_summary(n, 0) for n in (31, 101)}).verdict == rl.FAILS  # no damage at all


def test_sph_spreads_both_outcomes():
    assert rl.judge_sph_spreads({"a": sph_summary(count_full=3), "b": sph_summary(count_full=9)}).verdict == rl.HOLDS
    assert rl.judge_sph_spreads({"a": sph_summary(count_full=2), "b": sph_summary(count_full=3)}).verdict == rl.PARTLY
    assert rl.judge_sph_spreads({"a": sph_summary(count_full=1)}).verdict == rl.FAILS


def _hist(drop_at):
    t = np.linspace(0, 2, 401)
    s = np.where(t < 1.0, 1000.0 * t, np.where(t < 1.0 + drop_at, 1000.0, 0.0))
    return {"time_c": t, "centre_stress": s}


def test_stress_hold_time_and_waves_rule():
    assert rl.stress_hold_time(*_hist(0.3).values()) == pytest.approx(0.3, abs=0.006)
    assert rl.stress_hold_time(np.linspace(0, 2, 5), np.ones(5)) == pytest.approx(1.0)  # never drops: to the end
    ok = rl.judge_waves_pass({"a": (_hist(0.3), _hist(0.05)), "b": (_hist(0.2), _hist(0.1))})
    assert ok.verdict == rl.HOLDS
    assert rl.judge_waves_pass({"a": (_hist(0.3), _hist(0.05)), "b": (_hist(0.05), _hist(0.1))}).verdict == rl.PARTLY
    assert rl.judge_waves_pass({"a": (_hist(0.05), _hist(0.3))}).verdict == rl.FAILS


def test_width_grows_with_h_both_outcomes():
    grow = [sph_summary(lam=l, h=l, wh=w) for l, w in ((1.25, 5), (2.25, 7), (3.25, 9))]
    flat = [sph_summary(lam=l, h=l, wh=w) for l, w in ((1.25, 5), (2.25, 7), (3.25, 7))]
    assert rl.judge_width_grows_with_h({"1D": grow, "3D": grow}).verdict == rl.HOLDS
    assert rl.judge_width_grows_with_h({"1D": grow, "3D": flat}).verdict == rl.PARTLY
    assert rl.judge_width_grows_with_h({"1D": flat[::-1]}).verdict == rl.FAILS


def test_fixed_h_spread_rule():
    # allowance is the larger of 15% of the mean and the coarsest dp
    assert rl.spread_rule([10.0, 11.0, 12.0], 1.98) == (2.0, 1.98, False)  # max(0.15 * 11 = 1.65, 1.98)
    assert rl.spread_rule([10.0, 11.0, 11.9], 1.98)[2]
    assert rl.spread_rule([20.0, 22.0, 23.0], 1.98) == (3.0, pytest.approx(0.15 * 65 / 3), True)
    same = [sph_summary(dp=d, w1=w) for d, w in ((1.98, 10), (1.32, 10.5), (0.995, 11))]
    far = [sph_summary(dp=d, w1=w) for d, w in ((1.98, 10), (1.32, 14), (0.995, 18))]
    assert rl.judge_fixed_h_independent({"1D": same}).verdict == rl.HOLDS
    assert rl.judge_fixed_h_independent({"1D": same, "3D": far}).verdict == rl.PARTLY
    assert rl.judge_fixed_h_independent({"1D": far}).verdict == rl.FAILS


def test_four_h_rule():
    assert rl.judge_four_h({"a": sph_summary(h=2.5, wf=10.0), "b": sph_summary(h=1.0, wf=3.0)}).verdict == rl.HOLDS
    assert rl.judge_four_h({"a": sph_summary(h=2.5, wf=10.0), "b": sph_summary(h=1.0, wf=2.0)}).verdict == rl.PARTLY
    assert rl.judge_four_h({"a": sph_summary(h=2.5, wf=20.0)}).verdict == rl.FAILS


def _peak_hist(final, t_full):
    t = np.linspace(0, 2, 201)
    return {"time_c": t, "peak_damage": np.clip((t - 1.0) / (t_full - 1.0), 0, 1) * final}


def test_peak_falls_with_h_three_outcomes():
    falls = [(sph_summary(h=h), _peak_hist(p, 1.3)) for h, p in ((1, 1.0), (2, 0.8), (3, 0.6))]
    later = [(sph_summary(h=h), _peak_hist(1.0, t)) for h, t in ((1, 1.1), (2, 1.2), (3, 1.3))]
    rises = [(sph_summary(h=h), _peak_hist(p, 1.3)) for h, p in ((1, 0.5), (2, 0.8), (3, 0.9))]
    assert rl.judge_peak_falls_with_h({"g": falls}).verdict == rl.HOLDS
    assert rl.judge_peak_falls_with_h({"g": later}).verdict == rl.PARTLY
    assert rl.judge_peak_falls_with_h({"g": rises}).verdict == rl.FAILS
    assert rl.judge_peak_falls_with_h({"g": falls, "k": rises}).verdict == rl.PARTLY


def test_dissipation_rule():
    fe_falls = {n: fe_summary(n, 1, dd) for n, dd in ((31, 300), (101, 150), (201, 100))}
    fe_flat = {n: fe_summary(n, 1, dd) for n, dd in ((31, 300), (101, 300), (201, 310))}
    steady = [sph_summary(dp=d, dd=v) for d, v in ((1.98, 500), (1.32, 480), (0.995, 470))]
    varies = [sph_summary(dp=d, dd=v) for d, v in ((1.98, 500), (1.32, 300), (0.995, 150))]
    assert rl.judge_dissipation(fe_falls, {"1D": steady}).verdict == rl.HOLDS
    assert rl.judge_dissipation(fe_falls, {"1D": varies}).verdict == rl.PARTLY
    assert rl.judge_dissipation(fe_flat, {"1D": steady}).verdict == rl.PARTLY
    assert rl.judge_dissipation(fe_flat, {"1D": varies}).verdict == rl.FAILS


def test_rendering_markdown_and_html(tmp_path):
    doc = page.Doc(tmp_path)
    doc.h(1, "T")
    doc.p("a **bold** `code` <tag>")
    doc.table([["x", "y"], ["1", "2"]])
    png = tmp_path / "f.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + b"0" * 20)
    doc.fig(png, "cap")
    md, html = doc.markdown(tmp_path), doc.html("T")
    assert "| x | y |" in md and "![cap](f.png)" in md
    assert "<b>bold</b>" in html and "&lt;tag&gt;" in html and "data:image/png;base64," in html


# -- SPH against the nonlocal solution ------------------------------------------------------------------------


def nl_row(case="r", d_nl=None, d_ex=None, ell=2.0, dim=1):
    """A row of the SPH-against-nonlocal rule: distances per field (eps, omega given; u, sigma 1 and 2)."""
    d_nl = {"u": 1.0, "sigma": 1.0, **(d_nl or {})}
    d_ex = {"u": 2.0, "sigma": 2.0, **(d_ex or {})}
    return {"case": case, "dimension": dim, "l": ell, "d_nonlocal": d_nl, "d_exact": d_ex}


def test_sph_closer_to_nonlocal_table_and_wording_for_either_side():
    """A run that matches the exact local solution exactly (d_ex = 0 < d_nl) has the ratio inf in the table, not
    the "-" of a field that was not computed; the numbers line states the factor without claiming a side, since
    below 1 it means closer to the exact local solution."""
    rows = [nl_row("a", {"eps": 1.0, "omega": 0.4}, {"eps": 0.0, "omega": 0.2})]
    v = rl.judge_sph_closer_to_nonlocal(rows)
    assert v.verdict == rl.FAILS
    head = v.table[0]
    assert v.table[1][head.index("eps: d_nl / d_ex")] == "inf"
    assert v.table[1][head.index("omega: d_nl / d_ex")] == "2"
    line = next(n for n in v.numbers if n.startswith("omega"))
    assert "median factor d_ex / d_nl = 0.5 (above 1: SPH is closer to the nonlocal solution" in line
    assert "0 of 1 runs closer to the nonlocal one" in line


def test_sph_closer_to_nonlocal_rule():
    closer = [nl_row("a", {"eps": 1.0, "omega": 0.1}, {"eps": 3.0, "omega": 0.5}),
              nl_row("b", {"eps": 2.0, "omega": 0.2}, {"eps": 4.0, "omega": 0.4}, dim=3)]
    v = rl.judge_sph_closer_to_nonlocal(closer)
    assert v.verdict == rl.HOLDS
    assert "median" in v.rule and "d_nl < d_ex" in v.rule
    eps_line = next(n for n in v.numbers if n.startswith("eps"))
    assert "median factor d_ex / d_nl = 2.5" in eps_line  # median of 3 and 2
    assert len(v.table) == 3
    # one run closer to the exact local solution in damage: partly
    mixed = closer + [nl_row("c", {"eps": 1.0, "omega": 0.6}, {"eps": 3.0, "omega": 0.5})]
    assert rl.judge_sph_closer_to_nonlocal(mixed).verdict == rl.PARTLY
    # u and sigma are not judged: far from the nonlocal solution there changes nothing
    far_u = [nl_row("a", {"eps": 1.0, "omega": 0.1, "u": 9.0}, {"eps": 3.0, "omega": 0.5})]
    assert rl.judge_sph_closer_to_nonlocal(far_u).verdict == rl.HOLDS
    # equal distances are not closer; closer to the exact one everywhere: does not hold
    local = [nl_row("a", {"eps": 3.0, "omega": 0.5}, {"eps": 3.0, "omega": 0.5}),
             nl_row("b", {"eps": 5.0, "omega": 0.5}, {"eps": 3.0, "omega": 0.4})]
    assert rl.judge_sph_closer_to_nonlocal(local).verdict == rl.FAILS


def test_sph_closer_to_nonlocal_not_judged():
    assert rl.judge_sph_closer_to_nonlocal([]).verdict == rl.NOT_JUDGED
    uncalibrated = nl_row("u", {"eps": None, "omega": None}, {"eps": 1.0, "omega": 1.0}, ell=None)
    v = rl.judge_sph_closer_to_nonlocal([uncalibrated])
    assert v.verdict == rl.NOT_JUDGED and any("left out: u" in n for n in v.numbers)
    # an uncalibrated run beside calibrated ones is left out, not counted against the claim
    ok = nl_row("a", {"eps": 1.0, "omega": 0.1}, {"eps": 3.0, "omega": 0.5})
    assert rl.judge_sph_closer_to_nonlocal([ok, uncalibrated]).verdict == rl.HOLDS


def test_closeness_ratio_edges():
    assert rl.closeness_ratio(1.0, 4.0) == 0.25
    assert rl.closeness_ratio(0.0, 0.0) == 1.0  # both exact: not closer
    assert rl.closeness_ratio(0.5, 0.0) == float("inf")  # the exact local one matched exactly
    # SPH without damage is the exact local solution in omega: not closer to the nonlocal one
    v = rl.judge_sph_closer_to_nonlocal([nl_row("a", {"eps": 1.0, "omega": 0.3}, {"eps": 3.0, "omega": 0.0})])
    assert v.verdict == rl.PARTLY


class _Cal:
    """What nonlocal_row reads of a tlsph.paper.calibrate.Calibration."""

    def __init__(self):
        self.case, self.dimension, self.dp, self.h, self.length = "sph-x", 1, 1.0, 1.3, 2.0
        self.l = {"energy": {"1.35": 2.0, "1.5": 2.0, "2": 2.0}, "width_half": {"1.35": 1.2, "1.5": 1.0, "2": 0.8}}

    def drift(self, crit):
        ls = self.l[crit]
        return (ls["2"] - ls["1.35"]) / ls["1.5"]


def test_nonlocal_row_from_arrays():
    x = np.linspace(-10, 10, 21)
    omega = np.clip(1 - np.abs(x) / 4, 0, 1)
    sph = {"x": x, "u": 0.1 * x, "eps": 0.01 + 0.1 * omega, "sigma": 100 * (1 - omega), "omega": omega}
    xf = np.linspace(-10, 10, 81)  # a finer FE profile of the same fields
    of = np.clip(1 - np.abs(xf) / 4, 0, 1)
    fe = {"x": xf, "u": 0.1 * xf, "eps": 0.01 + 0.1 * of, "sigma": 100 * (1 - of), "omega": of}
    exact = {"u": 0.1 * x, "eps": np.full_like(x, 0.01), "sigma": np.full_like(x, 100.0), "omega": np.zeros_like(x)}
    r = rl.nonlocal_row(_Cal(), sph, fe, exact)
    for f in rl.NL_FIELDS:
        assert r["d_nonlocal"][f] == pytest.approx(0.0, abs=1e-12)  # the FE profile interpolates to the same fields
    assert r["rel_exact"]["omega"] is None  # the exact damage is zero: no relative difference
    assert r["d_exact"]["omega"] == pytest.approx(float(np.sqrt(np.mean(omega**2))))
    assert r["rel_exact"]["u"] == 0.0 and r["rel_exact"]["eps"] > 0
    assert r["drift"]["width_half"] == pytest.approx(-0.4) and r["l_width"] == 1.0
    assert rl.judge_sph_closer_to_nonlocal([r]).verdict == rl.HOLDS
    assert rl.nonlocal_row(_Cal(), sph, None, exact)["d_nonlocal"]["eps"] is None
    assert len(rp.nonlocal_table([r])) == 2


def test_stable_criterion_and_mapping_rows():
    best, stats = rl.stable_criterion({"energy": [0.001, -0.002, 0.1], "width_half": [-0.2, -0.25, None]})
    assert best == "energy" and stats["width_half"]["n"] == 2
    assert stats["energy"]["median_abs"] == pytest.approx(0.002)
    assert rl.stable_criterion({"energy": [None]}) == (None, {})
    fit = {"n_runs": 9, "l_over_h_mean": 1.05, "l_over_h_cv": 0.12, "l_over_h_by_criterion": {"width_half": [0.8, 0.9]},
           "fit": {"a": 0.62, "b": 0.31, "c": 0.46, "residual_std": 0.017}, "l_range": [1.5, 2.8],
           "h_range": [1.2, 3.2], "dp_range": [1.0, 2.0]}
    rows = rp.mapping_rows({"fits": {"1": fit, "3": fit}})
    assert len(rows) == 3 and rows[1][0] == "1D" and rows[1][3] == "12.0 %" and rows[1][4] == "0.85"
    obj = ns.objectivity_rows({2.5: {201: {"dissipated_damage": 99.0, "width_half": 10.0},
                                     401: {"dissipated_damage": 101.0, "width_half": 10.0}}}, {101: 50.0, 201: 25.0})
    assert obj[1][3] == "2.00 %" and obj[1][5] == "0.00 %" and obj[2][0] == "local"
