"""Explicit FE of a 2D body (tlsph.fe.bodies): tri3 and quad4 meshes of gmsh shapes through the runner, conditions
on nodes, symmetry planes, probes, plane stress and strain, nonlocal damage, and the refusals of FE's keys."""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.config import load_config, make_config
from tlsph.driver import runner
from tlsph.errors import InputError, InputErrors
from tlsph.problem.build import build

E, NU, RHO = 70800.0, 0.125, 1.55e-9
W, H = 40.0, 20.0
U, RAMP = 0.01, 1e-4  # [mm], [s]: about 17 transits of the 40 mm


def _cfg(plane="stress", quads=False, size=4.0, bcs=None, solver=None, material=None, **body):
    bcs = bcs if bcs is not None else [
        {"region": "left", "components": ["x"], "fixed": True},
        {"region": "right", "components": ["x"], "displacement": U, "duration": RAMP}]
    return make_config({
        "case": "rect-fe", "body": {"kind": "shape", "shape": "rectangle", "plane": plane, "thickness": 2.0,
                                    "parameters": {"width": W, "height": H, "size": size, "quads": quads}, **body},
        "material": {"model": "elastic", "young": E, "poisson": NU, "density": RHO, **(material or {})},
        "solver": {"method": "fe", **(solver or {})}, "bc": bcs,
        "probe": [{"name": "F", "kind": "reaction", "region": "right"},
                  {"name": "F_left", "kind": "reaction", "region": "left"},
                  {"name": "u", "kind": "displacement", "region": "right"},
                  {"name": "mid", "kind": "line", "start": [0.0, H / 2], "end": [W, H / 2], "field": "ux",
                   "points": 9}],
        "output": {"times": [RAMP], "report_time": RAMP, "end_time": RAMP, "history_stride": 10}})


@pytest.mark.parametrize("quads", [False, True], ids=["tri3", "quad4"])
def test_a_rectangle_pulled_quasi_statically_has_the_plane_stress_stiffness(quads, tmp_path):
    """x held on the left edge, pulled on the right (y free): uniaxial stress, F/u = E H t / W exactly for a
    linear field (both elements pass the patch test); the reactions balance; the energy balance closes; the line
    probe of ux is linear along the middle."""
    res = runner.run(_cfg(quads=quads), out=tmp_path / "run")
    assert res.summary["status"] == "complete" and res.summary["method"] == "fe"
    F = res.probes["F"]["value"][-1, 0]
    assert res.probes["u"]["value"][-1, 0] == pytest.approx(U, rel=1e-12)
    assert F / U == pytest.approx(E * H * 2.0 / W, rel=2e-3)
    assert res.probes["F_left"]["value"][-1, 0] == pytest.approx(-F, rel=0.02)
    assert res.summary["energy_error"] < 1e-6
    assert res.history["kinetic"][-1] < 1e-3 * res.history["external_work"][-1]
    line = res.probes["mid"]
    s, ux = line["s"], line["value"][-1]
    fit = np.polyfit(s, ux, 1)
    assert fit[0] == pytest.approx(U / W, rel=0.05)  # cell centroids near the line: a linear profile
    assert res.summary["units"].endswith("totals over the body (its thickness in 2D)")


def test_plane_strain_is_stiffer_by_one_over_one_minus_nu_squared():
    F = {p: runner.simulate(_cfg(p))[0].probes["F"]["value"][-1, 0] for p in ("stress", "strain")}
    assert F["strain"] / F["stress"] == pytest.approx(1 / (1 - NU ** 2), rel=2e-3)


def test_a_symmetry_plane_holds_the_normal_of_its_nodes():
    """The rectangle's left edge on a symmetry plane x = 0 instead of a fixed condition: the same stiffness."""
    cfg = _cfg(bcs=[{"region": "right", "components": ["x"], "displacement": U, "duration": RAMP}],
               symmetry=["x = 0"])
    res = runner.simulate(cfg)[0]
    assert res.probes["F"]["value"][-1, 0] / U == pytest.approx(E * H * 2.0 / W, rel=2e-3)


def test_thread_counts_give_identical_bits():
    a = runner.simulate(_cfg(quads=True, size=2.0, solver={"cfl": 0.5}))[0]
    with runner.threads(1):
        b = runner.simulate(_cfg(quads=True, size=2.0, solver={"cfl": 0.5}))[0]
    for k in ("external_work", "elastic", "stabilisation_work"):
        np.testing.assert_array_equal(a.history[k], b.history[k])


def test_hourglass_modes_of_quads_are_held_and_booked():
    """A cantilever of quad4 cells (left edge held, the right edge's y pushed 0.01 mm): bending excites quad4's
    hourglass modes. With alpha = 0 nothing holds them: no stabilisation work, a softer beam; with alpha = 0.1 and
    0.5 the work is booked (positive) and the beam stiffens with alpha; a uniform pull excites none (its work stays
    below 1e-3 of the elastic energy)."""
    bend = [{"region": "left", "components": ["x", "y"], "fixed": True},
            {"region": "right", "components": ["y"], "displacement": U, "duration": RAMP}]
    F, W = {}, {}
    for alpha in (0.0, 0.1, 0.5):
        res = runner.simulate(_cfg(quads=True, bcs=bend, solver={"hourglass": alpha}))[0]
        F[alpha] = res.probes["F"]["value"][-1, 1]
        W[alpha] = res.history["stabilisation_work"][-1]
    assert W[0.0] == 0.0 and W[0.1] > 0 and W[0.5] > W[0.1]
    assert 0 < F[0.0] < F[0.1] < F[0.5]
    pull = runner.simulate(_cfg(quads=True))[0]
    assert 0 <= pull.history["stabilisation_work"][-1] < 1e-3 * pull.history["elastic"][-1]


def _pulled_past_peak(material, solver):
    mat = {"eps_i": 1e-4, "eps_f": 2e-3, **material}
    d = _cfg(material=mat, solver=solver, size=2.0,
             bcs=[{"region": "left", "components": ["x"], "fixed": True},
                  {"region": "right", "components": ["x"], "displacement": 0.03, "duration": 3 * RAMP}]).as_dict()
    d["output"].update(end_time=3 * RAMP, times=[3 * RAMP], report_time=3 * RAMP)
    return runner.simulate(make_config(d))[0]


@pytest.mark.parametrize("material, solver", [
    ({"model": "damage-linear"}, {}),
    ({"model": "damage-exponential", "nonlocal_length": 4.0}, {"regularisation": "nonlocal"}),
    ({"model": "damage-linear", "nonlocal_length": 4.0, "max_damage": 0.99}, {"regularisation": "nonlocal"}),
    ({"model": "damage-linear", "nonlocal_length": 4.0, "compression_damage": True}, {"regularisation": "nonlocal"}),
], ids=["local", "nonlocal-exponential", "nonlocal-capped", "nonlocal-isotropic"])
def test_local_and_nonlocal_damage_run_on_a_mesh(material, solver):
    """A rectangle of 2 mm cells pulled past its peak (0.03 mm over 3e-4 s): local damage-linear, nonlocal damage
    at l = 4 mm with the exponential law, nonlocal damage-linear capped at omega = 0.99 (material.max_damage), and
    uncapped with isotropic damage (compression_damage: omega reaches 1 over a band, its nodes float). Each
    completes with the energy balance closed, and the Y d(omega) integral checks the ledger's booking (stress
    work - U) to 1e-3."""
    res = _pulled_past_peak(material, solver)
    assert res.summary["status"] == "complete"
    assert res.summary["energy_error"] < 1e-3
    D = res.history["dissipated_damage"][-1]
    assert D > 0.5 * res.history["external_work"][-1]  # past the peak: most of the work is dissipated
    assert res.history["dissipated_damage_Y"][-1] == pytest.approx(D, rel=1e-3)


def test_the_tension_only_switch_on_a_body_is_warned_and_breaks_the_balance(capsys):
    """Uncapped nonlocal damage-linear in tension only (the default): omega = 1 over a band, and the switch on
    tr eps of the broken cells, which float, gains energy (docs/theory.md): the run fails its balance, and set-up
    warned of it. With compression damage (above) the same run closes its balance."""
    res = _pulled_past_peak({"model": "damage-linear", "nonlocal_length": 4.0}, {"regularisation": "nonlocal"})
    assert "damage acts in tension only" in capsys.readouterr().err
    assert res.summary["status"] == "failed" and res.summary["energy_error"] > 0.05


def test_fe_keys_of_a_body_are_checked():
    with pytest.raises(InputErrors) as e:
        _cfg(dp=2.0)
    assert any(x.key == "body.dp" for x in e.value.errors)
    with pytest.raises(InputErrors) as e:
        _cfg(particles="cells")
    assert any(x.key == "body.particles" for x in e.value.errors)


def test_conflicting_conditions_on_nodes_are_refused():
    cfg = _cfg(bcs=[{"region": "left", "components": ["x"], "fixed": True},
                    {"region": "bottom", "components": ["x"], "displacement": U, "duration": RAMP}])
    with pytest.raises(InputError) as e:
        runner.body_model(cfg, build(cfg))
    assert e.value.key == "bc.1" and "bc.0" in str(e.value)


def test_the_fe_bars_hash_is_unchanged_by_the_hourglass_key():
    cfg = load_config("fe-101")
    assert "hourglass" not in cfg.to_toml()
    assert load_config("fe-101", {"solver.hourglass": 0.1}).hash == cfg.hash
    assert load_config("fe-101", {"solver.hourglass": 0.2}).hash != cfg.hash


def test_a_nonlocal_length_beyond_the_body_is_refused_and_one_below_the_cells_warned(capsys):
    mat = {"model": "damage-linear", "eps_i": 1e-4, "eps_f": 1e-3}
    cfg = _cfg(material={**mat, "nonlocal_length": 50.0}, solver={"regularisation": "nonlocal"})
    with pytest.raises(InputError) as e:
        runner.body_model(cfg, build(cfg))
    assert e.value.key == "material.nonlocal_length" and "shorter than the body" in str(e.value)
    cfg = _cfg(material={**mat, "nonlocal_length": 0.5}, solver={"regularisation": "nonlocal"})
    runner.body_model(cfg, build(cfg))
    assert "WARNING" in capsys.readouterr().err


def _lpanel_damage(**body):
    return load_config("lpanel-fe-elastic", {
        "body.parameters": {"size": 25.0, "quads": True, "pad": 30.0}, "material.model": "damage-linear",
        "material.eps_i": 2e-6, "material.eps_f": 1e-4, "output.end_time": 2e-3, "output.times": [2e-3],
        "output.report_time": 2e-3, **{f"body.{k}": v for k, v in body.items()}})  # (u = 5 um at 2 ms)


def test_an_elastic_region_keeps_its_cells_undamaged():
    """The L panel's pad under the load strip (body.parameters.pad = 30 mm, body.elastic_regions = ['pad']): its
    cells keep omega = 0 while cells around it damage; without the key they damage too."""
    for regions in ([], ["pad"]):
        cfg = _lpanel_damage(elastic_regions=regions)
        res, sim = runner.simulate(cfg)[:2]
        pad = sim.model.params.body.cell_sets["pad"]
        om = sim.state.material["omega"]
        assert om.max() > 0.5
        if regions:
            assert np.all(om[pad] == 0.0)
        else:
            assert om[pad].max() > 0.0


def test_elastic_regions_are_checked():
    with pytest.raises(InputErrors) as e:
        build(_lpanel_damage(elastic_regions=["nowhere"]))
    assert e.value.errors[0].key == "body.elastic_regions.0" and "pad" in str(e.value)
    # (SPH keeps them too since issue 33: tests/test_sph_elastic_regions.py)


def test_the_energy_guard_speaks_in_the_bodys_totals():
    """A run stopped by its energy guard names the energies as the history holds them (totals: times the
    thickness; doubling it doubles them, with the same ratio), its time in s and where its fastest node is."""
    import re

    msgs = {}
    for t in (2.0, 4.0):
        cfg = _cfg(solver={"energy_tolerance": 1e-9}, thickness=t,
                   material={"model": "damage-linear", "eps_i": 1e-4, "eps_f": 1e-3},
                   bcs=[{"region": "left", "components": ["x"], "fixed": True},
                        {"region": "right", "components": ["x"], "displacement": 0.03, "duration": RAMP}])
        res = runner.simulate(cfg)[0]
        assert res.summary["status"] == "failed"
        msgs[t] = res.summary["error"]
    num = {t: [float(x) for x in re.findall(r"error ([0-9.e+-]+) mJ is ([0-9.e+-]+) .*= ([0-9.e+-]+) mJ", m)[0]]
           for t, m in msgs.items()}
    assert num[4.0][0] == pytest.approx(2 * num[2.0][0], rel=1e-3)  # the error
    assert num[4.0][2] == pytest.approx(2 * num[2.0][2], rel=1e-3)  # max(external work, floor)
    assert num[4.0][1] == pytest.approx(num[2.0][1], rel=1e-3)  # the ratio
    assert re.search(r"t = [0-9.e+-]+ s;", msgs[2.0]) and "(X = " in msgs[2.0]


def test_nonlocal_fe_of_a_body_needs_its_length():
    with pytest.raises(InputErrors) as e:
        _cfg(solver={"regularisation": "nonlocal"}, material={"model": "damage-linear"})
    assert any(x.key == "material.nonlocal_length" for x in e.value.errors)


def test_the_memory_check_counts_an_fe_bodys_nonlocal_weights():
    mat = {"model": "damage-linear", "eps_i": 1e-4, "eps_f": 1e-3, "nonlocal_length": 4.0}
    cfg = _cfg(material=mat, solver={"regularisation": "nonlocal"}, size=2.0)
    p = build(cfg)
    need = runner.memory_needs(cfg, p.derived)
    assert "nonlocal weights" in need
    model = runner.body_model(cfg, p)
    assert need["nonlocal weights"][0] >= 16 * len(model.weights.data)  # at least what the weights keep


def test_nonlocal_visibility_drops_the_pairs_across_the_boundary():
    """material.nonlocal_visibility on the L panel's FE mesh: the weights lose the pairs around the re-entrant
    corner (a point next to it sees fewer points), every row still sums to 1; at its default the key leaves the
    hash alone; the bar (no boundary between its points) and an SPH body refuse it when the config is read, naming
    the key."""
    cfgs = {v: load_config("lpanel-fe-nl-h5-l5", {"material.nonlocal_visibility": v}) for v in (False, True)}
    assert cfgs[False].hash == load_config("lpanel-fe-nl-h5-l5").hash != cfgs[True].hash
    models = {v: runner.body_model(c, build(c)) for v, c in cfgs.items()}
    w0, w1 = models[False].weights, models[True].weights
    assert len(w1.data) < len(w0.data)
    c = models[True].centroids
    i = int(np.argmin(np.hypot(c[:, 0] - 252.0, c[:, 1] - 248.0)))  # the cell at the corner
    assert w1.indptr[i + 1] - w1.indptr[i] < w0.indptr[i + 1] - w0.indptr[i]
    sums = np.add.reduceat(w1.data, w1.indptr[:-1])
    np.testing.assert_allclose(sums, 1.0, rtol=1e-12)
    for spec in ("nl-fe-801-l2.5", "lpanel-sph-elastic"):
        with pytest.raises(InputErrors) as e:
            load_config(spec, {"material.nonlocal_visibility": True})
        assert [x.key for x in e.value.errors] == ["material.nonlocal_visibility"]
