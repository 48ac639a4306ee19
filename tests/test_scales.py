"""The Problem's scales (tlsph.problem.scales): the units a run's files, summary and tables carry, one definition
for the bar (energies per mm^2, times in L/c_e) and for a body (totals in mJ, times in s)."""

import json

import h5py
import pytest

from tlsph.config import derive, load_config, make_config
from tlsph.driver import runner
from tlsph.driver.sweep import unit_of
from tlsph.io.folder import load_result
from tlsph.problem.build import build
from tlsph.problem.scales import BAR, BODY, bar_scales, body_scales, scales_of


def test_bar_scales_keep_the_strings_its_files_always_carried():
    sc = bar_scales(1.0, 1.0)
    assert sc.units() == {"length": "mm", "time": "s", "mass": "tonne", "force": "N", "stress": "MPa",
                          "energy": "mJ", "energies in history and summary": "mJ per mm^2 of cross-section"}
    h = sc.history_units()
    assert h["time_c"] == "L/c_e" and h["external_work"] == "mJ/mm^2" and h["momentum"] == "N s/mm^2"
    assert sc.units_line == "mm, tonne, s, N, MPa, mJ; energies in mJ per mm^2 of cross-section"


def test_problem_scales_of_the_bar_and_of_a_body():
    cfg = load_config("sph-1d-101")
    p = build(cfg)
    d = derive(cfg)
    assert p.scales.kind == BAR and p.scales.t_c == d.t_c and p.scales.section == d.section
    assert p.scales.seconds == d.t_c
    assert scales_of(cfg) == p.scales  # a reader's (from the config) is the runner's
    body = build(load_config("lpanel-sph-elastic"))
    sc = body.scales
    assert sc.kind == BODY and sc.time_unit == "s" and sc.seconds == 1.0 and sc.time_c_unit == "s"
    assert sc.section == pytest.approx(1.0 / body.body.thickness)
    assert sc.energy_unit == "mJ" and sc.history_units()["kinetic"] == "mJ"
    assert sc.history_units()["impulse"] == "N s"
    assert scales_of(load_config("lpanel-sph-elastic")) == sc
    assert body_scales(100.0).section == pytest.approx(0.01)


def test_sweep_units_follow_the_config():
    bar, body = load_config("sph-1d-101"), load_config("lpanel-sph-elastic")
    assert unit_of("dissipated_damage", bar) == "mJ/mm^2"
    assert unit_of("dissipated_damage", body) == "mJ"
    assert unit_of("output.report_time", bar) == "L/c_e"
    assert unit_of("output.report_time", body) == "s"
    assert unit_of("solver.h", body) == "mm"


def test_a_body_result_h5_says_its_energies_are_totals(tmp_path):
    """A short elastic run of a rectangle: result.h5's history units, its units attribute and the summary's line are
    the body's (mJ, s), not the bar's per mm^2."""
    cfg = make_config({
        "case": "rect", "body": {"kind": "shape", "shape": "rectangle", "dp": 4.0, "thickness": 2.0,
                                 "parameters": {"width": 40.0, "height": 20.0, "size": 8.0}},
        "material": {"model": "elastic"}, "solver": {"lambda": 1.3},
        "bc": [{"region": "left", "components": ["x"], "fixed": True},
               {"region": "right", "components": ["x"], "displacement": 0.01, "duration": 1e-5}],
        "output": {"times": [1e-5], "report_time": 1e-5, "end_time": 1e-5}})
    res = runner.run(cfg, out=tmp_path / "run")
    assert res.summary["units"].endswith("totals over the body (its thickness in 2D)")
    with h5py.File(tmp_path / "run" / "result.h5") as f:
        assert json.loads(f.attrs["units"])["energies in history and summary"].startswith("mJ, totals")
        assert f["history/external_work"].attrs["units"] == "mJ"
        assert f["history/time_c"].attrs["units"] == "s"
    with h5py.File(tmp_path / "run" / "particles.vtkhdf") as f:
        assert f["VTKHDF/FieldData/time_c"].attrs["units"] == "s" and f["tlsph/time_c"].attrs["units"] == "s"
    back = load_result(tmp_path / "run")
    assert back.scales.kind == BODY and back.scales.section == pytest.approx(0.5)
    assert back.to_dataframe("history").attrs["units"]["elastic"] == "mJ"


def test_a_sweep_of_a_body_labels_its_energies_in_mj(tmp_path):
    """A sweep whose base is a body (the L panel, two coarse spacings, a few steps): both runs complete, and the
    catalogue's units and the figure's axis are the body's (mJ, s), not the bar's."""
    from tlsph.driver.sweep import catalogue_meta, parse_sweep, run_sweep

    sw = parse_sweep({"name": "lp", "base": "lpanel-sph-elastic",
                      "set": {"output.end_time": 1e-5, "output.times": [1e-5], "output.report_time": 1e-5,
                              "output.vtk": False},
                      "vary": {"body.dp": [20.0, 15.0]}, "figures": {"keys": ["external_work"]}})
    run_sweep(sw, out=tmp_path / "sw", workers=1)
    meta = catalogue_meta(tmp_path / "sw")
    assert meta["units"]["external_work"] == "mJ" and meta["units"]["report_time"] == "s"
    assert (tmp_path / "sw" / "figures" / "external_work-vs-body.dp.png").is_file()


def test_a_body_runs_setup_time_includes_building_its_model(tmp_path, monkeypatch):
    """runner.run builds a body's model before its folder (a refusal writes nothing): the summary's setup_s counts
    that build too (a model whose set-up takes 0.3 s longer shows it)."""
    import time

    from tlsph.sph.bodies import SPHBodyModel

    init = SPHBodyModel.__init__

    def slow(self, *a, **k):
        time.sleep(0.3)
        init(self, *a, **k)

    monkeypatch.setattr(SPHBodyModel, "__init__", slow)
    cfg = make_config({
        "case": "rect", "body": {"kind": "shape", "shape": "rectangle", "dp": 4.0,
                                 "parameters": {"width": 40.0, "height": 20.0, "size": 8.0}},
        "material": {"model": "elastic"}, "solver": {"lambda": 1.3},
        "bc": [{"region": "left", "components": ["x"], "fixed": True}],
        "output": {"times": [1e-6], "report_time": 1e-6, "end_time": 1e-6, "vtk": False}})
    s = runner.run(cfg, out=tmp_path / "run").summary
    assert s["setup_s"] >= 0.3 and s["wall_s"] >= s["setup_s"]
