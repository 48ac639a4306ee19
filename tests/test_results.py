"""The result format (docs/results.md): writer and reader round trip, atomic writes, and the definitions of the
damage widths, the crack opening, the relative L2 error and the energy error, on profiles with known answers."""

from __future__ import annotations

import json
import math
import shutil

import h5py
import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tlsph.config import derive, load_config
from tlsph.driver import runner
from tlsph.errors import InputError, WriteError
from tlsph.io import folder as io_folder
from tlsph.io.atomic import atomic_path
from tlsph.io.folder import load_result, read_summary, write_result
from tlsph.io.manifest import check_manifest
from tlsph.io.result import (HISTORY_KEYS, PROFILE_COLUMNS, PROFILE_METADATA, PROFILE_UNITS, SCHEMA_VERSION,
                             SUMMARY_KEYS, UNITS, Profile, Result, read_profile_csv, write_profile_csv)
from tlsph.problem import measures as ms

# -- a real run, shared by the tests of this module (about a second) -------------------------------------------------


@pytest.fixture(scope="module")
def elastic_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("elastic")
    res = runner.run("sph-1d-101", {"material.model": "elastic"}, out=out)
    return res, out


@pytest.fixture(scope="module")
def damage_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("damage")
    res = runner.run("sph-1d-101", out=out)
    return res, out


def test_run_folder_holds_exactly_the_result_files(elastic_run):
    _, out = elastic_run
    names = sorted(p.name for p in out.iterdir() if p.name != ".lock")  # (.lock: the folder lock of the run)
    assert names == ["manifest.json", "profile.csv", "profile.csv-metadata.json", "result.h5", "summary.json"]  # no temp files


def test_summary_json_keys_and_status_first(elastic_run):
    res, out = elastic_run
    text = (out / "summary.json").read_text()
    s = json.loads(text)
    assert next(iter(s)) == "status"
    assert s["status"] == "complete"
    for k in SUMMARY_KEYS:
        assert k in s, k
    assert s["schema_version"] == SCHEMA_VERSION
    assert s["config_hash"] == res.config.hash
    assert s["method"] == "sph" and s["case"] == "sph-1d-101-modelelastic"  # named after its overrides
    assert s["n_free"] == 101 and s["n_driven"] > 0 and s["n_pairs"] > 0
    assert s["report_time"] == res.config.output.report_time
    d = derive(res.config)
    assert s["dp"] == pytest.approx(d.dp) and s["h"] == pytest.approx(d.h) and s["lambda"] == pytest.approx(1.3)
    assert s["c_e"] == pytest.approx(d.c_e) and s["v"] == pytest.approx(1e5)
    assert s["steps"] > 0 and s["wall_s"] >= 0
    assert read_summary(out) == s


def test_history_has_every_key(elastic_run):
    res, out = elastic_run
    n = len(res.history["time"])
    assert n > 10
    for k in HISTORY_KEYS:
        assert k in res.history, k
        assert res.history[k].shape == (n,), k
        assert np.all(np.isfinite(res.history[k])), k
    assert np.all(np.diff(res.history["time"]) > 0)


def test_output_times_hit_exactly(elastic_run):
    res, _ = elastic_run
    tc = res.history["time_c"]
    for t in (0.5, 1.0, 1.5, 2.0):
        assert np.min(np.abs(tc - t)) < 1e-12, t
    assert [p.time_c for p in res.profiles] == pytest.approx([0.5, 1.0, 1.5, 2.0], abs=1e-12)
    t_c = derive(res.config).t_c
    for p in res.profiles:
        assert p.time == pytest.approx(p.time_c * t_c, rel=1e-12)


def test_round_trip_of_a_run(elastic_run):
    res, out = elastic_run
    back = load_result(out)
    assert back.path == out
    assert back.config.hash == res.config.hash == back.summary["config_hash"]
    assert back.config.as_dict() == res.config.as_dict()
    assert back.summary == json.loads((out / "summary.json").read_text())
    assert set(back.history) == set(res.history)
    for k, v in res.history.items():
        np.testing.assert_array_equal(back.history[k], v)
    assert len(back.profiles) == len(res.profiles)
    for a, b in zip(back.profiles, res.profiles):
        assert a.time == b.time and a.time_c == b.time_c
        assert set(a.fields) == set(b.fields)
        for k in b.fields:
            np.testing.assert_array_equal(a[k], b[k])
    # the result.h5 file itself may be given too
    assert load_result(out / "result.h5").config.hash == res.config.hash


def test_h5_layout(elastic_run):
    res, out = elastic_run
    with h5py.File(out / "result.h5", "r") as f:
        assert set(f) == {"config", "summary", "history", "profiles"}
        assert f.attrs["schema_version"] == SCHEMA_VERSION
        assert f.attrs["status"] == "complete"
        assert json.loads(f.attrs["units"]) == UNITS
        assert "toml" in f["config"].attrs and "json" in f["config"].attrs
        assert load_config(json.loads(f["config"].attrs["json"])).hash == res.config.hash
        assert json.loads(f["summary"].attrs["json"])["config_hash"] == res.config.hash
        assert sorted(f["profiles"]) == ["000", "001", "002", "003"]
        g = f["profiles"]["002"]
        assert g.attrs["time_c"] == pytest.approx(1.5, abs=1e-12)
        for c in PROFILE_COLUMNS:
            assert g[c].shape == (101,)


def test_profile_csv_is_the_report_profile(elastic_run):
    res, out = elastic_run
    with open(out / "profile.csv") as f:
        assert f.readline().strip() == "x,u,eps,sigma,omega"
    csv = read_profile_csv(out / "profile.csv")
    assert tuple(csv) == PROFILE_COLUMNS
    assert np.all(np.diff(csv["x"]) > 0)
    rep = load_result(out).profile_at(1.5)
    assert rep is not None
    for c in PROFILE_COLUMNS:
        np.testing.assert_allclose(csv[c], rep[c], rtol=1e-9, atol=1e-300)
    assert csv["x"][0] > -100 and csv["x"][-1] < 100  # the free bar only
    assert len(csv["x"]) == 101


def test_elastic_crack_opening_is_zero(elastic_run):
    res, _ = elastic_run
    s = res.summary
    assert s["peak_damage"] == 0.0
    assert s["width_1pct"] == s["width_half"] == s["width_full"] == 0.0
    scale = abs(s["centre_strain"]) * 200.0  # a displacement scale of the bar [mm]
    assert abs(s["crack_opening"]) < 1e-9 * scale
    assert np.max(np.abs(res.history["crack_opening"])) < 1e-9 * scale


def test_energy_error_definition(elastic_run, damage_run):
    for res, _ in (elastic_run, damage_run):
        h = res.history
        expect = np.max(np.abs(h["balance_error"])) / np.max(np.abs(h["external_work"]))
        assert res.summary["energy_error"] == pytest.approx(expect, rel=1e-12)
        bal = h["external_work"] - (h["kinetic"] + h["elastic"] + h["dissipated_damage"]
                                    + h["dissipated_viscosity"] + h["stabilisation_work"])
        np.testing.assert_allclose(h["balance_error"], bal, atol=1e-9 * np.max(np.abs(h["external_work"])))


def test_summary_measures_follow_the_definitions(damage_run):
    res, out = damage_run
    s = json.loads((out / "summary.json").read_text())
    rep = res.report
    w = ms.widths(rep["x"], rep["omega"])
    assert s["peak_damage"] > 0.99  # this run localises
    for k in ("peak_damage", "width_1pct", "width_half", "width_full"):
        assert s[k] == pytest.approx(w[k], rel=1e-12), k
    assert s["width_full"] <= s["width_half"] <= s["width_1pct"] <= 200.0
    d = derive(res.config)
    assert s["crack_opening"] == pytest.approx(ms.crack_opening(rep["eps"], rep["sigma"], d.M, d.dp), rel=1e-12)
    assert s["crack_opening"] > 0
    assert s["centre_strain"] == pytest.approx(ms.centre_value(rep["x"], rep["eps"]), rel=1e-12)
    # the history row at the report time carries the same numbers
    k = int(np.argmin(np.abs(res.history["time_c"] - 1.5)))
    for key in ("peak_damage", "width_1pct", "width_half", "width_full", "crack_opening"):
        assert res.history[key][k] == pytest.approx(s[key], rel=1e-12), key
    assert s["dissipated_damage"] == pytest.approx(res.history["dissipated_damage"][k], rel=1e-12)


# -- a hand-built result: round trip without a solver ----------------------------------------------------------------


def _hand_result() -> Result:
    cfg = load_config("sph-1d-101", {"output.times": [0.0, 0.75, 1.5], "output.report_time": 0.75})
    d = derive(cfg)
    n = 7
    t = np.linspace(0, 1.5, n)
    rng = np.random.default_rng(1)
    history = {k: rng.standard_normal(n) for k in HISTORY_KEYS}
    history["time_c"], history["time"] = t, t * d.t_c
    x = np.linspace(-99.0, 99.0, 11)
    profiles = [Profile(tc * d.t_c, tc, {"x": x, "u": tc * x * 1e-3, "v": 0 * x, "eps": np.full(11, tc * 1e-3),
                                         "sigma": np.full(11, tc * 73.4), "omega": np.clip(1 - np.abs(x) / 20, 0, 1),
                                         "sigma_lat": 0.1 * x})
                for tc in (0.0, 0.75, 1.5)]
    summary = {"schema_version": SCHEMA_VERSION, "status": "complete", "config_hash": cfg.hash,
               "case": cfg.case, "energy_error": 1.5e-4, "width_full": float("nan"), "steps": np.int64(12),
               "peak_damage": np.float64(1.0), "list": [1, 2.5]}
    return Result(cfg, summary, history, profiles)


def test_round_trip_hand_built(tmp_path):
    res = _hand_result()
    write_result(tmp_path, res)
    assert res.path == tmp_path
    back = load_result(tmp_path)
    assert back.config.hash == res.config.hash
    for k in HISTORY_KEYS:
        np.testing.assert_array_equal(back.history[k], res.history[k])
    assert [p.time_c for p in back.profiles] == [0.0, 0.75, 1.5]
    for a, b in zip(back.profiles, res.profiles):
        for k in b.fields:
            np.testing.assert_array_equal(a[k], b[k])
    np.testing.assert_array_equal(back.report["omega"], res.profile_at(0.75)["omega"])
    s = json.loads((tmp_path / "summary.json").read_text())
    assert next(iter(s)) == "status"
    assert s["width_full"] is None  # non-finite numbers are written as null (valid JSON)
    assert s["steps"] == 12 and s["peak_damage"] == 1.0 and s["list"] == [1, 2.5]
    assert back.summary == s
    csv = read_profile_csv(tmp_path / "profile.csv")
    np.testing.assert_allclose(csv["omega"], res.profile_at(0.75)["omega"], rtol=1e-10)
    with pytest.raises(KeyError):
        back.profile_at(1.0)


def test_read_summary_of_missing_or_broken_file(tmp_path):
    assert read_summary(tmp_path) is None
    (tmp_path / "summary.json").write_text('{"status": "comp')
    assert read_summary(tmp_path) is None


# -- atomic writes ---------------------------------------------------------------------------------------------------


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "file.txt"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            assert tmp.exists() and not target.exists()
            raise RuntimeError("disk full")
    assert _names(tmp_path) == []
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("new, half")
            raise RuntimeError("disk full")
    assert _names(tmp_path) == ["file.txt"] and target.read_text() == "old"  # the previous file is intact


def test_profile_csv_write_failing_midway(tmp_path, monkeypatch):
    def boom(fname, *a, **k):
        with open(fname, "w") as f:
            f.write("x,u,eps,sigma,omega\n1.0,")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savetxt", boom)
    with pytest.raises(WriteError, match="profile.csv: disk full"):
        write_profile_csv(tmp_path / "profile.csv", _hand_result().profiles[0])
    assert _names(tmp_path) == []


def test_h5_write_failing_midway(tmp_path, monkeypatch):
    calls = {"n": 0}
    real = h5py.Group.create_dataset

    def flaky(self, *a, **k):
        calls["n"] += 1
        if calls["n"] > 3:
            raise OSError("disk full")
        return real(self, *a, **k)

    monkeypatch.setattr(h5py.Group, "create_dataset", flaky)
    with pytest.raises(WriteError, match="result.h5: disk full"):
        write_result(tmp_path, _hand_result())
    assert calls["n"] > 3  # it failed half way through the file
    assert _names(tmp_path) == []  # no result.h5, no temp file, and no summary.json


def test_summary_written_last(tmp_path, monkeypatch):
    def boom(path, prof):
        raise OSError("disk full")

    monkeypatch.setattr(io_folder, "write_profile_csv", boom)  # as write_result finds it
    with pytest.raises(OSError):
        write_result(tmp_path, _hand_result())
    assert _names(tmp_path) == ["result.h5"]  # no summary.json: the folder does not pass for complete


def test_run_removes_a_stale_summary_before_starting(tmp_path, monkeypatch):
    (tmp_path / "summary.json").write_text('{"status": "complete"}\n')
    seen = {}

    def crash(cfg, *args, **kwargs):
        seen["summary_during_run"] = (tmp_path / "summary.json").exists()
        raise RuntimeError("solver crashed")

    monkeypatch.setattr(runner, "simulate", crash)
    with pytest.raises(RuntimeError):
        runner.run("sph-1d-101", out=tmp_path)
    assert seen == {"summary_during_run": False}
    assert not (tmp_path / "summary.json").exists()


# -- versions: a 0.1 folder is read, a newer schema refused, reuse checks the outputs ------------------------------

V1_SOLVER = {  # the [solver] table as tlsph 0.1 stored it: every key of both methods, unused ones null
    "method": "sph", "cfl": 0.8, "h": None, "lambda": 1.3, "kernel": "cubic", "regularisation": "none",
    "av_alpha": 0.1, "av_beta": 0.0, "hourglass": 1.0, "xsph": 0.0, "bulk_viscosity": True, "bulk_q1": 1.5,
    "bulk_q2": 0.06, "bulk_viscosity_in_tension": False,
}


def _as_v1(folder):
    """Rewrite a result.h5 as tlsph 0.1 wrote it (schema 1, the 0.1 [solver] table)."""
    with h5py.File(folder / "result.h5", "r+") as f:
        f.attrs["schema_version"] = 1
        data = json.loads(f["config"].attrs["json"])
        data["solver"] = {**V1_SOLVER, "cfl": data["solver"]["cfl"]}
        f["config"].attrs["json"] = json.dumps(data)


def test_a_0_1_folder_is_read(tmp_path, elastic_run):
    res, out = elastic_run
    shutil.copytree(out, tmp_path / "v1")
    _as_v1(tmp_path / "v1")
    old = load_result(tmp_path / "v1")
    assert old.config == res.config and old.config.hash == res.config.hash
    np.testing.assert_array_equal(old.history["external_work"], res.history["external_work"])


def test_a_newer_schema_is_refused(tmp_path, elastic_run):
    _, out = elastic_run
    shutil.copytree(out, tmp_path / "new")
    with h5py.File(tmp_path / "new" / "result.h5", "r+") as f:
        f.attrs["schema_version"] = SCHEMA_VERSION + 1
    with pytest.raises(InputError, match="schema"):
        load_result(tmp_path / "new")


def test_reuse_needs_the_same_outputs(tmp_path):
    """The hash leaves the [output] keys out; a folder is reused only for the outputs it holds."""
    out = tmp_path / "fe-31"
    first = runner.run_cached("fe-31", None, out)
    assert runner.is_complete(out, load_config("fe-31"))
    other = load_config("fe-31", {"output.times": [0.5, 1.0, 1.5], "output.end_time": 1.5})
    assert other.hash == first.config.hash
    assert not runner.is_complete(out, other)
    again = runner.run_cached(other, None, out)
    assert [p.time_c for p in again.profiles] == pytest.approx([0.5, 1.0, 1.5], rel=1e-12)
    assert again.summary["steps"] < first.summary["steps"]


# -- damage widths on profiles whose answer is known -----------------------------------------------------------------


@pytest.mark.parametrize("a", [1.0, 7.5])
@pytest.mark.parametrize("t", [0.01, 0.25, 0.5, 0.99, 0.0, 0.999999])
def test_triangle_widths_exact(a, t):
    # omega = max(0, 1 - |x|/a), sampled on a grid that includes -a, 0 and a: the interpolant is the triangle
    x = np.concatenate([np.linspace(-3 * a, -a, 7), np.linspace(-a, a, 9)[1:-1], np.linspace(a, 3 * a, 7)])
    omega = np.maximum(0.0, 1 - np.abs(x) / a)
    assert ms.zone_length(x, omega, t) == pytest.approx(2 * a * (1 - t), rel=1e-12, abs=1e-12)
    w = ms.widths(x, omega)
    assert w["peak_damage"] == 1.0
    assert w["width_1pct"] == pytest.approx(2 * a * 0.99, rel=1e-12)
    assert w["width_half"] == pytest.approx(a, rel=1e-12)
    assert w["width_full"] == pytest.approx(2 * a * 0.01, rel=1e-12)


def test_triangle_not_depending_on_the_grid_between_breakpoints():
    a = 2.0
    for n in (3, 5, 41, 401):
        x = np.linspace(-2 * a, 2 * a, 2 * (n - 1) + 1)  # includes -a, 0, a
        omega = np.maximum(0.0, 1 - np.abs(x) / a)
        assert ms.widths(x, omega)["width_half"] == pytest.approx(a, rel=1e-12)


@pytest.mark.parametrize("c,expect", [(0.0, (0.0, 0.0, 0.0)), (0.005, (0.0, 10.0, 0.0)), (0.5, (10.0, 10.0, 0.0)),
                                      (1.0, (10.0, 10.0, 10.0))])
def test_constant_profile(c, expect):
    # a constant omega: every width is the axis length or zero (half the peak is always exceeded when c > 0)
    x = np.linspace(-5.0, 5.0, 21)
    w = ms.widths(x, np.full_like(x, c))
    assert (w["width_1pct"], w["width_half"], w["width_full"]) == pytest.approx(expect)
    assert w["peak_damage"] == c
    assert w["count_half"] == (21 if c > 0 else 0)


@pytest.mark.parametrize("dx", [0.5, 200 / 101])
def test_single_spike_fe_like(dx):
    # one point fully damaged, its neighbours undamaged: widths from the interpolation, not the cell size
    x = (np.arange(11) - 5) * dx
    omega = np.zeros(11)
    omega[5] = 1.0
    w = ms.widths(x, omega)
    assert w["width_full"] == pytest.approx(2 * 0.01 * dx, rel=1e-12)
    assert w["width_half"] == pytest.approx(dx, rel=1e-12)
    assert w["width_1pct"] == pytest.approx(2 * 0.99 * dx, rel=1e-12)
    assert (w["count_1pct"], w["count_half"], w["count_full"]) == (1, 1, 1)


def test_zone_touching_the_end_is_not_extrapolated():
    a = 4.0
    x = np.linspace(0.0, 3 * a, 13)  # includes a
    omega = np.maximum(0.0, 1 - x / a)  # peak at the first point
    for t in (0.01, 0.5, 0.99):
        assert ms.zone_length(x, omega, t) == pytest.approx(a * (1 - t), rel=1e-12)
    # fully damaged at both ends of the axis: the zone stops at the first and last point
    x = np.linspace(-1.0, 1.0, 5)
    omega = np.array([1.0, 0.0, 0.0, 0.0, 1.0])
    assert ms.zone_length(x, omega, 0.99) == pytest.approx(2 * 0.01 * 0.5, rel=1e-12)
    assert ms.zone_length(x, np.ones(5), 0.99) == pytest.approx(2.0)


def test_degenerate_axes():
    assert ms.zone_length([0.0], [1.0], 0.5) == 0.0
    assert ms.zone_length([], [], 0.5) == 0.0
    w = ms.widths([0.0], [1.0])
    assert w["width_full"] == 0.0 and w["count_full"] == 1


@st.composite
def profiles(draw):
    n = draw(st.integers(2, 30))
    steps = draw(st.lists(st.floats(0.01, 10.0), min_size=n - 1, max_size=n - 1))
    x = np.concatenate([[draw(st.floats(-100, 100))], np.zeros(n - 1)])
    x[1:] = x[0] + np.cumsum(steps)
    omega = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n)))
    return x, omega


@settings(max_examples=150, deadline=None)
@given(profiles(), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_zone_length_bounded_and_monotone(prof, t1, t2):
    x, omega = prof
    lo, hi = min(t1, t2), max(t1, t2)
    span = x[-1] - x[0]
    a, b = ms.zone_length(x, omega, lo), ms.zone_length(x, omega, hi)
    assert -1e-12 <= b <= a + 1e-9 * span
    assert a <= span * (1 + 1e-12)
    # the profile read backwards has the same zone
    assert ms.zone_length(-x[::-1], omega[::-1], lo) == pytest.approx(a, rel=1e-9, abs=1e-9 * span)


@settings(max_examples=60, deadline=None)
@given(profiles(), st.floats(0.001, 0.999))
def test_zone_length_equals_a_fine_sampling(prof, t):
    x, omega = prof
    k = 400  # samples per segment, at their midpoints
    s = (np.arange(k) + 0.5) / k
    xf = (x[:-1, None] + s[None, :] * np.diff(x)[:, None]).ravel()
    wf = np.interp(xf, x, omega)
    cell = (np.diff(x)[:, None] / k * np.ones(k)).ravel()
    approx = float(np.sum(cell[wf > t]))
    # each crossing of the threshold costs at most one sample cell
    assert ms.zone_length(x, omega, t) == pytest.approx(approx, abs=np.max(np.diff(x)) / k * (len(x) + 1))


@settings(max_examples=150, deadline=None)
@given(profiles())
def test_widths_ordered_when_fully_damaged(prof):
    x, omega = prof
    w = ms.widths(x, omega)
    span = x[-1] - x[0]
    assert w["peak_damage"] == omega.max()
    for k in ("width_1pct", "width_half", "width_full"):
        assert 0.0 <= w[k] <= span * (1 + 1e-12)
    assert w["count_1pct"] == np.sum(omega > 0.01) and w["count_full"] == np.sum(omega > 0.99)
    if w["peak_damage"] > 0.99:  # then 0.01 < peak/2 < 0.99
        assert w["width_full"] <= w["width_half"] + 1e-9 * span
        assert w["width_half"] <= w["width_1pct"] + 1e-9 * span
        assert w["count_full"] <= w["count_half"] <= w["count_1pct"]


# -- crack opening and relative L2 error -----------------------------------------------------------------------------


def test_crack_opening_of_an_elastic_profile_is_zero():
    M = 73422.2
    eps = np.linspace(-0.01, 0.03, 50)
    assert ms.crack_opening(eps, M * eps, M, 0.4) == pytest.approx(0.0, abs=1e-15)


def test_crack_opening_is_the_damaged_inelastic_strain():
    # in uniaxial tension sigma = (1 - omega) M eps, so delta = sum w omega eps
    M, dx = 7e4, 0.5
    eps = np.array([0.01, 0.02, 0.5, 0.02, 0.01])
    omega = np.array([0.0, 0.2, 1.0, 0.2, 0.0])
    delta = ms.crack_opening(eps, (1 - omega) * M * eps, M, dx)
    assert delta == pytest.approx(dx * np.sum(omega * eps), rel=1e-12)
    w = np.array([0.5, 0.5, 1.0, 0.5, 0.5])  # lengths per point may differ
    assert ms.crack_opening(eps, (1 - omega) * M * eps, M, w) == pytest.approx(np.sum(w * omega * eps), rel=1e-12)


def test_rel_l2():
    r = np.array([1.0, -2.0, 3.0])
    assert ms.rel_l2(r, r) == 0.0
    assert ms.rel_l2(2 * r, r) == pytest.approx(1.0)
    assert ms.rel_l2(r + np.array([0.0, 0.0, 1.0]), r) == pytest.approx(1 / math.sqrt(14))
    with pytest.raises(ValueError):
        ms.rel_l2(r, np.zeros(3))


def test_centre_value():
    x = np.array([-1.0, 0.0, 1.0])
    assert ms.centre_value(x, [1.0, 5.0, 3.0]) == 5.0
    x = np.array([-1.5, -0.5, 0.5, 1.5])
    assert ms.centre_value(x, [1.0, 2.0, 4.0, 8.0]) == 3.0


def test_relative_spread():
    """(max - min) / mean, the one definition the report and docs/nonlocal.md use; inf for a non-positive mean."""
    assert ms.relative_spread([9.0, 10.0, 11.0]) == pytest.approx(0.2, rel=1e-15)
    assert ms.relative_spread([5.0]) == 0.0
    assert ms.relative_spread([0.0, 0.0]) == math.inf and ms.relative_spread([-1.0, 0.5]) == math.inf


def test_profile_csv_stays_plain_and_its_units_are_beside_it(tmp_path):
    """profile.csv is a header and numbers (any CSV reader takes it); profile.csv-metadata.json (CSV on the Web)
    gives each column's unit, the same as result.h5's units attributes (issue 28)."""
    res = runner.run("fe-101", {"material.model": "elastic"}, out=tmp_path / "r")
    df = pd.read_csv(res.path / "profile.csv")
    assert list(df.columns) == list(PROFILE_COLUMNS) and all(t.kind == "f" for t in df.dtypes)
    meta = json.loads((res.path / PROFILE_METADATA).read_text())
    assert meta["url"] == "profile.csv" and meta["@context"] == "http://www.w3.org/ns/csvw"
    cols = meta["tableSchema"]["columns"]
    assert [c["name"] for c in cols] == list(df.columns)
    assert {c["name"]: c["unit"] for c in cols} == {c: PROFILE_UNITS[c] for c in df.columns}
    assert {c["name"]: c["titles"] for c in cols}["sigma"] == "sigma [MPa]"
    assert check_manifest(res.path) is None  # listed and checked with the other files
