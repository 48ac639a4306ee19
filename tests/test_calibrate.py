"""tlsph calibrate: the l of an SPH run matches the nonlocal FE dissipation, the mapping fit recovers a known law,
the inverse round-trips, and bad input exits 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from test_cli_errors import assert_bad, cli
from tlsph.config import load_config
from tlsph.driver.runner import run_cached
from tlsph.errors import InputError
from tlsph.paper import calibrate as cb
from tlsph.paper import mapping as mp


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return tmp_path_factory.mktemp("calibrate")


@pytest.fixture(scope="module")
def sph_1d(root):
    return run_cached("sph-1d-101", None, root / "sph-1d-101")


@pytest.fixture(scope="module")
def cal(sph_1d, root):
    return cb.calibrate(sph_1d, root=root / "ref")


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_energy_calibration_matches_the_dissipation(cal, sph_1d, root):
    ell = cal.length
    assert cal.criterion == "energy" and 0.5 < ell < 16
    ref = cb.Reference(sph_1d.config, cb.DEFAULT_MESH, root / "ref")
    d_fe = ref.value(ell, "energy", cb.REPORT_TIME)
    d_sph = cb.at_time(sph_1d, "dissipated_damage", cb.REPORT_TIME)
    assert d_fe == pytest.approx(d_sph, rel=cb.TOL)
    # the bracket: a shorter length dissipates less, a longer one more
    assert ref.value(0.9 * ell, "energy", 1.5) < d_sph < ref.value(1.1 * ell, "energy", 1.5)
    # the width criterion gives its own l, and both drifts are numbers
    assert cal.l["width_half"]["1.5"] is not None
    assert all(cal.drift(c) is not None for c in cb.CRITERIA)


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_energy_is_the_stable_criterion(cal):
    """The reason for the default: over 1.35 .. 2 L/c_e the energy-calibrated l moves far less than the width's."""
    assert abs(cal.drift("energy")) < 0.02
    assert abs(cal.drift("width_half")) > 5 * abs(cal.drift("energy"))


def test_nonlocal_config_matches_the_sph_bar(sph_1d):
    cfg = cb.nonlocal_config(sph_1d.config, 2.5)
    assert cfg.solver.method == "fe" and cfg.solver.regularisation == "nonlocal"
    assert cfg.material.nonlocal_length == 2.5 and cfg.geometry.n_x == cb.DEFAULT_MESH
    assert cfg.load == sph_1d.config.load and cfg.geometry.length == sph_1d.config.geometry.length
    assert cfg.material.young == sph_1d.config.material.young


def _fake(h, dp, ell, dim=1):
    c = cb.Calibration(f"fake-{h:g}-{dp:g}", dim, dp, h, h / dp, "energy", 801)
    for crit in cb.CRITERIA:
        c.l[crit] = {"1.35": ell, "1.5": ell, "2": ell}
        c.target[crit] = {"1.35": 1.0, "1.5": 1.0, "2": 1.0}
    return c


def test_fit_recovers_a_known_linear_law():
    rng = np.random.default_rng(2)
    h = rng.uniform(1, 4, 9)
    dp = rng.uniform(0.8, 2, 9)
    ell = 0.7 * h + 0.9 * dp + 0.2
    f = mp.fit_mapping([_fake(a, b, c) for a, b, c in zip(h, dp, ell)])
    assert f["fit"]["a"] == pytest.approx(0.7, abs=1e-9) and f["fit"]["b"] == pytest.approx(0.9, abs=1e-9)
    assert f["fit"]["c"] == pytest.approx(0.2, abs=1e-9) and f["fit"]["residual_std"] < 1e-9
    assert f["l_over_h_mean"] == pytest.approx(np.mean(ell / h))
    with pytest.raises(ValueError):
        mp.fit_mapping([_fake(1, 1, 1)] * 3)


def _mapping(a=0.7, b=0.9, c=0.2, lo=1.0, hi=4.0):
    f = {"fit": {"a": a, "b": b, "c": c, "cov": np.zeros((3, 3)).tolist(), "residual_std": 0.05},
         "l_range": [lo, hi]}
    return {"fits": {"1": f, "3": f}, "assumes": {"length": 200.0, "velocity": 1e5, "kernel": "cubic",
                                                   "av_alpha": 0.1, "av_beta": 0.0, "hourglass": 1.0, "xsph": 0.0,
                                                   "cfl": 0.8}}


def test_recommend_inverts_the_mapping():
    m = _mapping()
    r = mp.recommend(m, 2.5, 1, dp=1.0)
    assert r.dp == pytest.approx(1.0) and r.n_x == 200
    assert 0.7 * r.h + 0.9 * r.dp + 0.2 == pytest.approx(2.5)
    r = mp.recommend(m, 2.5, 1, lam=1.5)
    assert r.lam == pytest.approx(1.5) and r.dp == pytest.approx(200 / r.n_x)
    assert abs(0.7 * r.h + 0.9 * r.dp + 0.2 - 2.5) < 0.7 * 1.5 * (r.dp * 0.01) + 0.05  # dp rounded to the lattice
    with pytest.raises(InputError, match="outside the lengths"):
        mp.recommend(m, 9.0, 1, dp=1.0)
    with pytest.raises(InputError, match="exactly one"):
        mp.recommend(m, 2.5, 1)
    with pytest.raises(InputError, match="finer dp"):
        mp.recommend(m, 1.1, 1, dp=1.0)  # h = (1.1 - 0.9 - 0.2)/0.7 = 0 < dp


def test_shipped_mapping_is_complete():
    m = mp.read_mapping()
    assert set(m["fits"]) == {"1", "3"} and m["criterion"] == "energy"
    for f in m["fits"].values():
        assert f["n_runs"] == 9 and f["fit"]["residual_std"] > 0 and f["l_range"][0] < f["l_range"][1]
    assert m["assumes"]["kernel"] == "cubic"


@pytest.mark.parametrize("length", [1.7, 2.1, 2.6])
def test_material_length_round_trip_1d(length, root):
    """A length the mapping was not fitted on: the SPH bar at the recommended h dissipates within 10 % of the
    nonlocal FE bar at l = L (the issue's bar)."""
    m = mp.read_mapping()
    r = mp.recommend(m, length, 1, lam=1.3)
    v = mp.verify(r, m, root / "verify")
    assert v["sph_case"] == f"recommended-1d-L{length:g}" and v["sph_run"] == str(root / "verify" / v["sph_case"])
    print(f"L = {length} mm: h = {r.h:.3f} mm, dp = {r.dp:.3f} mm: SPH {v['sph_dissipated_damage']:.1f}, "
          f"nonlocal FE {v['nonlocal_dissipated_damage']:.1f} mJ/mm^2 ({100 * v['relative_difference']:+.1f} %)")
    assert abs(v["relative_difference"]) <= 0.10


@pytest.mark.parametrize("length", [pytest.param(1.8, marks=pytest.mark.slow), 2.2, 2.5])
def test_material_length_round_trip_3d(length, tmp_path):
    m = mp.read_mapping()
    r = mp.recommend(m, length, 3, lam=1.3)
    v = mp.verify(r, m, tmp_path)
    print(f"3D L = {length} mm: h = {r.h:.3f} mm: SPH {v['sph_dissipated_damage']:.1f}, nonlocal FE "
          f"{v['nonlocal_dissipated_damage']:.1f} mJ/mm^2 ({100 * v['relative_difference']:+.1f} %)")
    assert abs(v["relative_difference"]) <= 0.10


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_cli_calibrates_a_case(tmp_path, sph_1d):
    r = cli("calibrate", str(sph_1d.path), "--out", str(tmp_path), "--json", str(tmp_path / "c.json"),
            timeout=300)
    assert r.returncode == 0, r.stderr
    assert "energy: l = " in r.stdout and "(chosen)" in r.stdout and "drift" in r.stdout
    d = json.loads((tmp_path / "c.json").read_text())
    assert d["criterion"] == "energy" and d["length"] > 0


@pytest.mark.parametrize("args,expected", [
    ([], ("calibrate", "exactly one of RUN_DIR|CASE")),
    (["sph-1d-101", "--criterion", "volume"], ("--criterion", "volume", "energy, width_half")),
    (["sph-1d-101", "--mesh", "10"], ("--mesh", "10", "[101, 20001]")),
    (["--material-length", "-1"], ("--material-length", "-1", "> 0")),
    (["--material-length", "2", "--dp", "1", "--lambda", "1.3"], ("--dp", "exactly one")),
    (["--material-length", "2", "--dimension", "4"], ("--dimension", "4", "1, 2 or 3")),
    (["--material-length", "3"], ("--dp", "exactly one of --dp DP [mm] or --lambda LAM")),  # not a TypeError
    (["--material-length", "50", "--dp", "1"], ("--material-length", "50", "outside the lengths")),
    (["--dp", "1"], ("calibrate", "exactly one")),
    (["fe-101"], ("run", "SPH run")),
])
def test_cli_bad_input(args, expected, tmp_path):
    assert_bad(cli("calibrate", *args, "--out", str(tmp_path)), *expected)


def test_a_case_that_ends_before_the_window_is_refused_before_it_runs(tmp_path):
    """`tlsph calibrate CASE --set output.end_time=1.8`: refused from the config alone (exit 2), nothing run."""
    assert_bad(cli("calibrate", "sph-1d-101", "--set", "output.end_time=1.8", "--set", "output.times=[0.5, 1.5]",
                   "--out", str(tmp_path)), "output.end_time", "1.8", ">= 2", "1.35 .. 2 L/c_e")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(InputError) as e:
        cb.load_run("sph-1d-101", tmp_path, {"output.end_time": 1.8, "output.times": [0.5, 1.5]})
    assert e.value.key == "output.end_time" and list(tmp_path.iterdir()) == []


def test_line_point_is_the_inverse_of_the_line():
    fit = {"a": 0.7, "b": 0.9, "c": 0.2}
    dp, h = mp.line_point(fit, 2.5, dp=1.0)
    assert dp == 1.0 and 0.7 * h + 0.9 * dp + 0.2 == pytest.approx(2.5)
    dp, h = mp.line_point(fit, 2.5, lam=1.5)
    assert h == pytest.approx(1.5 * dp) and 0.7 * h + 0.9 * dp + 0.2 == pytest.approx(2.5)


def test_the_built_in_fit_records_what_fit_runs_records():
    """One builder of what a mapping assumes: the keys the built-in fit writes are those fit_runs writes, and
    they are what assumption_differences reads (the ramp and the driven layers included)."""
    cfg = load_config("sph-1d-201")
    doc = mp.mapping_document({}, cfg, 801)
    assert doc["assumes"] == mp.assumes(cfg) and doc["criterion"] == "energy"
    assert {"ramp_time", "driven_thickness"} <= set(doc["assumes"])
    assert mp.assumption_differences(doc["assumes"], cfg) == []
    assert mp.mapping_document({}, cfg, 801, "width_half")["criterion"] == "width_half"
    # the shipped mapping (which does not record them) and one that does give the same bar
    shipped = mp.read_mapping()
    assert "ramp_time" not in shipped["assumes"]
    full = {**shipped, "assumes": {**shipped["assumes"], "ramp_time": 0.0, "driven_thickness": 2.0}}
    rec = mp.recommend(shipped, 2.2, 1, lam=1.3)
    assert load_config(*mp.sph_overrides(rec, shipped)).hash == load_config(*mp.sph_overrides(rec, full)).hash


def test_the_reference_grid_runs_through_the_study_driver(tmp_path):
    """Reference.run_all runs (or reuses) the grid's nonlocal FE runs through the study driver, into the folders
    Reference.result reads back without running again (so `tlsph reproduce --jobs N` reaches them)."""
    ref = cb.Reference(load_config("sph-1d-201"), 101, tmp_path)
    ref.run_all([1.5, 3.0], progress=False)
    folders = sorted(p.name for p in tmp_path.iterdir())
    assert len(folders) == 2 and all(json.loads((tmp_path / f / "summary.json").read_text())["status"] == "complete"
                                     for f in folders)
    res = ref.result(1.5)
    assert res.reused and res.config.material.nonlocal_length == 1.5 and res.config.geometry.n_x == 101
    assert sorted(p.name for p in tmp_path.iterdir()) == folders  # nothing new was run
