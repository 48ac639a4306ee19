"""The report's rules: constructed summaries for both outcomes, and the quick 1D runs judged consistently."""

import numpy as np
import pytest

from tlsph import report as rp


def fe_summary(n, count_full, dd=100.0):
    dx = 200 / n
    return {"dp": dx, "count_full": count_full, "width_full": 0.05 * dx * count_full, "dissipated_damage": dd}


def sph_summary(name="r", dp=1.0, h=1.3, count_full=5, w1=10.0, wh=6.0, wf=4.0, dd=300.0, lam=None, peak=1.0):
    return {"case": name, "dp": dp, "h": h, "lambda": lam if lam is not None else h / dp, "count_full": count_full,
            "width_1pct": w1, "width_half": wh, "width_full": wf, "dissipated_damage": dd, "peak_damage": peak}


def test_fe_localises_both_outcomes():
    assert rp.judge_fe_localises({n: fe_summary(n, 1) for n in (31, 101, 201)}).verdict == rp.HOLDS
    assert rp.judge_fe_localises({31: fe_summary(31, 1), 101: fe_summary(101, 5)}).verdict == rp.PARTLY
    assert rp.judge_fe_localises({n: fe_summary(n, 7) for n in (31, 101)}).verdict == rp.FAILS
    assert rp.judge_fe_localises({n: fe_summary(n, 0) for n in (31, 101)}).verdict == rp.FAILS  # no damage at all


def test_sph_spreads_both_outcomes():
    assert rp.judge_sph_spreads({"a": sph_summary(count_full=3), "b": sph_summary(count_full=9)}).verdict == rp.HOLDS
    assert rp.judge_sph_spreads({"a": sph_summary(count_full=2), "b": sph_summary(count_full=3)}).verdict == rp.PARTLY
    assert rp.judge_sph_spreads({"a": sph_summary(count_full=1)}).verdict == rp.FAILS


def _hist(drop_at):
    t = np.linspace(0, 2, 401)
    s = np.where(t < 1.0, 1000.0 * t, np.where(t < 1.0 + drop_at, 1000.0, 0.0))
    return {"time_c": t, "centre_stress": s}


def test_stress_hold_time_and_waves_rule():
    assert rp.stress_hold_time(*_hist(0.3).values()) == pytest.approx(0.3, abs=0.006)
    assert rp.stress_hold_time(np.linspace(0, 2, 5), np.ones(5)) == pytest.approx(1.0)  # never drops: to the end
    ok = rp.judge_waves_pass({"a": (_hist(0.3), _hist(0.05)), "b": (_hist(0.2), _hist(0.1))})
    assert ok.verdict == rp.HOLDS
    assert rp.judge_waves_pass({"a": (_hist(0.3), _hist(0.05)), "b": (_hist(0.05), _hist(0.1))}).verdict == rp.PARTLY
    assert rp.judge_waves_pass({"a": (_hist(0.05), _hist(0.3))}).verdict == rp.FAILS


def test_width_grows_with_h_both_outcomes():
    grow = [sph_summary(lam=l, h=l, wh=w) for l, w in ((1.25, 5), (2.25, 7), (3.25, 9))]
    flat = [sph_summary(lam=l, h=l, wh=w) for l, w in ((1.25, 5), (2.25, 7), (3.25, 7))]
    assert rp.judge_width_grows_with_h({"1D": grow, "3D": grow}).verdict == rp.HOLDS
    assert rp.judge_width_grows_with_h({"1D": grow, "3D": flat}).verdict == rp.PARTLY
    assert rp.judge_width_grows_with_h({"1D": flat[::-1]}).verdict == rp.FAILS


def test_fixed_h_spread_rule():
    # allowance is the larger of 15% of the mean and the coarsest dp
    assert rp.spread_rule([10.0, 11.0, 12.0], 1.98) == (2.0, 1.98, False)  # max(0.15 * 11 = 1.65, 1.98)
    assert rp.spread_rule([10.0, 11.0, 11.9], 1.98)[2]
    assert rp.spread_rule([20.0, 22.0, 23.0], 1.98) == (3.0, pytest.approx(0.15 * 65 / 3), True)
    same = [sph_summary(dp=d, w1=w) for d, w in ((1.98, 10), (1.32, 10.5), (0.995, 11))]
    far = [sph_summary(dp=d, w1=w) for d, w in ((1.98, 10), (1.32, 14), (0.995, 18))]
    assert rp.judge_fixed_h_independent({"1D": same}).verdict == rp.HOLDS
    assert rp.judge_fixed_h_independent({"1D": same, "3D": far}).verdict == rp.PARTLY
    assert rp.judge_fixed_h_independent({"1D": far}).verdict == rp.FAILS


def test_four_h_rule():
    assert rp.judge_four_h({"a": sph_summary(h=2.5, wf=10.0), "b": sph_summary(h=1.0, wf=3.0)}).verdict == rp.HOLDS
    assert rp.judge_four_h({"a": sph_summary(h=2.5, wf=10.0), "b": sph_summary(h=1.0, wf=2.0)}).verdict == rp.PARTLY
    assert rp.judge_four_h({"a": sph_summary(h=2.5, wf=20.0)}).verdict == rp.FAILS


def _peak_hist(final, t_full):
    t = np.linspace(0, 2, 201)
    return {"time_c": t, "peak_damage": np.clip((t - 1.0) / (t_full - 1.0), 0, 1) * final}


def test_peak_falls_with_h_three_outcomes():
    falls = [(sph_summary(h=h), _peak_hist(p, 1.3)) for h, p in ((1, 1.0), (2, 0.8), (3, 0.6))]
    later = [(sph_summary(h=h), _peak_hist(1.0, t)) for h, t in ((1, 1.1), (2, 1.2), (3, 1.3))]
    rises = [(sph_summary(h=h), _peak_hist(p, 1.3)) for h, p in ((1, 0.5), (2, 0.8), (3, 0.9))]
    assert rp.judge_peak_falls_with_h({"g": falls}).verdict == rp.HOLDS
    assert rp.judge_peak_falls_with_h({"g": later}).verdict == rp.PARTLY
    assert rp.judge_peak_falls_with_h({"g": rises}).verdict == rp.FAILS
    assert rp.judge_peak_falls_with_h({"g": falls, "k": rises}).verdict == rp.PARTLY


def test_dissipation_rule():
    fe_falls = {n: fe_summary(n, 1, dd) for n, dd in ((31, 300), (101, 150), (201, 100))}
    fe_flat = {n: fe_summary(n, 1, dd) for n, dd in ((31, 300), (101, 300), (201, 310))}
    steady = [sph_summary(dp=d, dd=v) for d, v in ((1.98, 500), (1.32, 480), (0.995, 470))]
    varies = [sph_summary(dp=d, dd=v) for d, v in ((1.98, 500), (1.32, 300), (0.995, 150))]
    assert rp.judge_dissipation(fe_falls, {"1D": steady}).verdict == rp.HOLDS
    assert rp.judge_dissipation(fe_falls, {"1D": varies}).verdict == rp.PARTLY
    assert rp.judge_dissipation(fe_flat, {"1D": steady}).verdict == rp.PARTLY
    assert rp.judge_dissipation(fe_flat, {"1D": varies}).verdict == rp.FAILS


def test_rendering_markdown_and_html(tmp_path):
    doc = rp.Doc(tmp_path)
    doc.h(1, "T")
    doc.p("a **bold** `code` <tag>")
    doc.table([["x", "y"], ["1", "2"]])
    png = tmp_path / "f.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + b"0" * 20)
    doc.fig(png, "cap")
    md, html = doc.markdown(tmp_path), doc.html("T")
    assert "| x | y |" in md and "![cap](f.png)" in md
    assert "<b>bold</b>" in html and "&lt;tag&gt;" in html and "data:image/png;base64," in html
