"""The method registry (tlsph.problem.methods) and the models keyed by it (tlsph.driver.runner.KINDS, per kind of problem): one
entry per method the config accepts, and each entry's answers match what its model and its runs do."""

from __future__ import annotations

import pytest

from tlsph.config import derive, load_config
from tlsph.config.schema import METHODS as CONFIG_METHODS
from tlsph.driver import runner
from tlsph.errors import InputError
from tlsph.problem.build import build
from tlsph.problem.methods import METHODS, method_of
from tlsph.problem.params import FEParams, SPHParams


def test_one_entry_per_method_the_config_accepts():
    assert set(METHODS) == set(CONFIG_METHODS)
    assert all(set(k.models) == set(METHODS) for k in runner.KINDS.values())  # every kind has every method
    assert all(m.name == k for k, m in METHODS.items())
    with pytest.raises(InputError, match="solver.method = 'bem'"):
        method_of("bem")


@pytest.mark.parametrize("case", ["sph-1d-101", "sph-3d-101", "fe-101"])
def test_an_entry_matches_its_model_and_summary(case):
    cfg = load_config(case)
    m = method_of(cfg.solver.method)
    p = build(cfg)
    assert isinstance(p.solver, SPHParams if m.smoothing else FEParams)
    d = derive(cfg)
    extras = m.summary_extras(d)
    assert list(extras) == ["h", "lambda"]
    assert (extras["h"] is not None) is m.smoothing and (extras["lambda"] == (d.lam if m.smoothing else None))
    model_cls = runner.KINDS["bar"].models[cfg.solver.method]
    assert model_cls.point == m.point
    g = cfg.geometry
    work = runner.work_size(cfg)
    assert work == model_cls.work_estimate(g.n_x, g.dimension, d.n_particles, d.lam) > 0
    if not m.smoothing:
        assert work == g.n_x  # elements per step
    assert model_cls.memory_estimate(g.n_x, g.dimension, d.n_particles, d.lam) >= 600 * d.n_particles
    assert ("particles" in m.text(d)) is m.smoothing and f"{d.dp:.4g}" in m.text(d)
    label = m.run_label(g.dimension, g.n_x, d)
    assert (label.startswith("FE, n = ") is (not m.smoothing)) and f"{d.dp:.3g}" in label


def test_the_registry_answers_what_runs_do(tmp_path):
    ov = {"output.end_time": 0.3, "output.times": [0.15, 0.3], "output.report_time": 0.3}
    sph = runner.run("sph-2d-101", ov, out=tmp_path / "s")
    fe = runner.run("fe-101", ov, out=tmp_path / "f")
    assert method_of("sph").particle_snapshots and (tmp_path / "s" / "particles.vtkhdf").is_file()
    assert not method_of("fe").particle_snapshots and not (tmp_path / "f" / "particles.vtkhdf").exists()
    assert sph.summary["h"] is not None and fe.summary["h"] is None and fe.summary["lambda"] is None
    assert "dissipated_damage_Y" in fe.history and "dissipated_damage_Y" not in sph.history


@pytest.mark.parametrize("case", ["sph-1d-101", "fe-101", "plate-hole-sph-elastic", "plate-hole-fe-elastic"])
def test_each_kind_builds_its_model_and_names_its_summary_keys(case):
    """The kind registry (runner.KINDS) is the one place a bar and a body differ in the runner: the model class,
    the counts, the summary keys a complete run must hold, and whether the model is built before the folder."""
    cfg = load_config(case)
    p = build(cfg)
    kind = runner.kind_of(cfg)
    assert kind is runner.kind_of(p) and kind.name == cfg.problem_kind == p.kind
    assert (kind.name == "bar") is cfg.is_bar
    model = runner.make_model(p)
    assert type(model) is kind.models[cfg.solver.method]
    keys = runner.problem_summary_keys(cfg)
    assert (keys == ()) is cfg.is_bar
    assert kind.model_first is (not cfg.is_bar)
    if not cfg.is_bar:
        assert set(runner.BODY_SUMMARY_KEYS) <= set(keys)
        assert all(f"probe_{pr.name}" in keys for pr in cfg.probe if pr.kind != "line")
