"""Explicit FE solver (issue 4): operators, the elastic and softening bar against the exact solution, energies.

The runs are 1D and small (101-801 elements, <= 1000 steps); they run on one numba thread (the parallel launch
costs more than the work at this size, see ``tlsph.driver.runner.threads``).
"""

from __future__ import annotations

import json

import numba
import numpy as np
import pytest

from tlsph.config import derive, load_config
from tlsph.driver.runner import model_for, simulate
from tlsph.problem import measures as ms
from tlsph.problem.analytic import Bar

MESHES = (101, 201, 401, 801)


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


_cache: dict = {}


def fe_run(n: int, base: str = "fe-101", **overrides):
    key = (n, base, tuple(sorted(overrides.items())))
    if key not in _cache:
        cfg = load_config(base, {"geometry.n_x": n, **overrides})
        res, model = simulate(cfg)
        assert res.summary["status"] == "complete", res.summary["error"]
        _cache[key] = (res, model)
    return _cache[key]


def exact_at_report(res):
    cfg = res.config
    d = derive(cfg)
    p = res.report
    return Bar.from_config(cfg), p, cfg.output.report_time * d.t_c, d


# -- operators -------------------------------------------------------------------------------------------------------


def test_mesh_mass_boundary_conditions():
    cfg = load_config("fe-101")
    m = model_for(cfg)
    ms0 = m.init_material()
    d = derive(cfg)
    assert m.n == 102 and m.section == 1.0
    assert m.mass.sum() == pytest.approx(cfg.material.density * cfg.geometry.length, rel=1e-12)
    assert m.mass[0] == pytest.approx(0.5 * m.mass[1])
    assert np.all(m.free[1:-1, 0] == 1) and m.free[0, 0] == 0 and m.free[-1, 0] == 0
    assert np.all(m.free[:, 1:] == 0)
    assert m.v_dir[0, 0] == -cfg.load.velocity and m.v_dir[-1, 0] == cfg.load.velocity
    assert np.all(m.v_dir[1:-1] == 0)
    assert m.counts == {"n_free": 100, "n_driven": 2, "n_ghost": 0, "n_pairs": 0}
    assert m.channels == ("stress", "viscosity")  # no stabilisation channel of zeros
    assert m.stable_dt(ms0) == pytest.approx(d.dp / d.c_e, rel=1e-12)
    ax = m.axis(ms0, np.zeros((m.n, 3)), np.zeros((m.n, 3)), None)
    assert set(ax) == {"x", "u", "v", "eps", "sigma", "omega"}
    assert np.all(np.diff(ax["x"]) > 0) and len(ax["x"]) == 101 and ax["x"][50] == pytest.approx(0, abs=1e-12)


def _forces(m, u, dt):
    """(material state, stress force, viscous force) of one evaluation from the virgin state."""
    ms = m.init_material()
    f = np.zeros((len(m.channels), m.n, 3))
    m.forces(ms, u, np.zeros((m.n, 3)), None, 0.0, dt, f)
    return ms, f[0], f[1]


def test_uniform_strain_patch_and_momentum():
    """A uniform strain loads no interior node; the end nodes carry -+sigma; the forces sum to zero."""
    cfg = load_config("fe-101", {"material.model": "elastic"})
    m = model_for(cfg)
    e0 = 1e-3
    u = np.zeros((m.n, 3))
    u[:, 0] = e0 * m.mesh.nodes
    ms, fs, fv = _forces(m, u, 0.0)
    M = derive(cfg).M
    assert np.allclose(ms["eps"], e0, rtol=1e-12)
    assert np.max(np.abs(fs[1:-1, 0])) < 1e-9 * M * e0
    assert fs[0, 0] == pytest.approx(M * e0) and fs[-1, 0] == pytest.approx(-M * e0)
    assert abs(fs[:, 0].sum()) < 1e-9 * M * e0
    assert np.all(fv == 0) and np.all(fs[:, 1:] == 0)
    assert m.stored_energy(ms) == pytest.approx(0.5 * M * e0**2 * cfg.geometry.length, rel=1e-12)


def test_bulk_viscosity_formula_and_step():
    """sigma_v = rho l (q1 l |r| r + q2 c r) in compression (or always with the tension flag); dt_crit from Q."""
    for tension in (False, True):
        cfg = load_config("fe-101", {"material.model": "elastic", "solver.bulk_viscosity_in_tension": tension})
        m = model_for(cfg)
        d = derive(cfg)
        rho, l, c, q1, q2 = cfg.material.density, d.dp, d.c_e, cfg.solver.bulk_q1, cfg.solver.bulk_q2
        dt = 1e-8
        u = np.zeros((m.n, 3))
        u[:, 0] = 1e-4 * np.sin(np.linspace(0, 7, m.n))
        ms, fs, fv = _forces(m, u, dt)
        r = np.diff(u[:, 0]) / l / dt
        active = (r < 0) | tension
        sv = np.where(active, rho * l * (q1 * l * np.abs(r) * r + q2 * c * r), 0.0)
        assert np.allclose(ms["sig_v"], sv, rtol=1e-12, atol=0)
        assert np.allclose(fv[:, 0], np.concatenate([sv, [0]]) - np.concatenate([[0], sv]), rtol=1e-12, atol=1e-12)
        assert np.all(ms["sig_v"] * r >= 0)  # dissipative
        Q = np.where(active, q2 * c + q1 * l * np.abs(r), 0.0)
        assert m.stable_dt(ms) == pytest.approx(np.min(l / (Q + np.sqrt(Q**2 + c**2))), rel=1e-12)
        assert m.stable_dt(ms) < l / c
    cfg = load_config("fe-101", {"solver.bulk_viscosity": False})
    m = model_for(cfg)
    ms, fs, fv = _forces(m, u, dt)
    assert np.all(fv == 0) and m.stable_dt(ms) == pytest.approx(derive(cfg).dp / derive(cfg).c_e)


# -- elastic bar ---------------------------------------------------------------------------------------------------


def test_elastic_convergence_of_u():
    errs, dxs = [], []
    for n in MESHES:
        res, _ = fe_run(n, **{"material.model": "elastic"})
        bar, p, t, d = exact_at_report(res)
        u_ex = bar.fields(p["x"], t)[0]
        errs.append(ms.rel_l2(p["u"], u_ex))
        dxs.append(d.dp)
        assert res.summary["energy_error"] < 0.01
        assert res.summary["peak_damage"] == 0.0
    rate = ms.observed_order(dxs, errs)
    print("elastic rel. L2 error of u at 1.5 L/c_e:", dict(zip(MESHES, errs)), "observed order", rate)
    assert errs[1] < 0.02  # 201 elements
    assert all(a > b for a, b in zip(errs, errs[1:]))
    # u has kinks at the step fronts: first order is what a discontinuous strain allows (measured 0.93)
    assert rate > 0.7


# -- softening bar at 1e5 mm/s ---------------------------------------------------------------------------------------


def test_softening_localises_in_at_most_three_elements():
    for n in MESHES:
        res, _ = fe_run(n)
        s = res.summary
        dx = derive(res.config).dp
        assert 1 <= s["count_full"] <= 3, (n, s["count_full"])
        # count_full points above 0.99, interpolated between centres: the length is below (count + 1) dx
        assert 0 < s["width_full"] <= (s["count_full"] + 1) * dx
        assert s["width_full"] <= 4 * dx
        assert s["energy_error"] < 0.01


def test_crack_opening_converges_to_exact():
    errs = []
    for n in MESHES:
        res, _ = fe_run(n)
        bar, _, t, _ = exact_at_report(res)
        exact = bar.opening(t)
        assert exact == pytest.approx(4 * res.config.load.velocity * (t - bar.t_star))
        errs.append((res.summary["crack_opening"] - exact) / exact)
    print("crack opening relative error per mesh:", dict(zip(MESHES, errs)))
    # measured -7.9%, -5.0%, -2.3%, -1.4%: the centre element needs a time ~ dx/c_e to fail, so the opening lags
    assert all(abs(a) > abs(b) for a, b in zip(errs, errs[1:]))
    assert abs(errs[-1]) < 0.02


def test_strain_localises_far_beyond_eps_f():
    for n in MESHES:
        res, _ = fe_run(n)
        assert np.max(res.report["eps"]) > 3 * res.config.material.eps_f


def test_dissipated_energy_falls_with_dx():
    D = [fe_run(n)[0].summary["dissipated_damage"] for n in MESHES]
    print("dissipated by damage [mJ/mm^2]:", dict(zip(MESHES, D)))
    assert all(x > 0 for x in D)
    assert all(a > b for a, b in zip(D, D[1:]))
    assert D[-1] < 0.5 * D[0]  # Bazant & Belytschko: -> 0 with dx (measured 148.6 -> 35.0)


def test_u_converges_outside_the_centre():
    errs, dxs = [], []
    for n in MESHES:
        res, _ = fe_run(n)
        bar, p, t, d = exact_at_report(res)
        out = np.abs(p["x"]) >= 5 * d.dp
        errs.append(ms.rel_l2(p["u"][out], bar.fields(p["x"][out], t)[0]))
        dxs.append(d.dp)
    rate = ms.observed_order(dxs, errs)
    print("softening rel. L2 error of u for |x| >= 5 dx:", dict(zip(MESHES, errs)), "order", rate)
    assert all(a > b for a, b in zip(errs, errs[1:]))
    assert errs[-1] < 0.01
    assert rate > 0.5


# -- energy bookkeeping of the bulk viscosity ----------------------------------------------------------------------


def test_bulk_viscosity_energy_bookkeeping():
    res, _ = fe_run(201, **{"solver.bulk_viscosity": False})
    h = res.history
    assert np.all(h["dissipated_viscosity"] == 0.0) and res.summary["dissipated_viscosity"] == 0.0
    assert res.summary["energy_error"] < 0.01
    for tension in (False, True):
        res, _ = fe_run(201, **{"solver.bulk_viscosity": True, "solver.bulk_viscosity_in_tension": tension})
        h = res.history
        assert h["dissipated_viscosity"][-1] > 0
        assert np.min(h["dissipated_viscosity"]) >= -1e-9 * np.max(h["external_work"])
        assert res.summary["energy_error"] < 0.01
        assert np.all(h["stabilisation_work"] == 0.0)


def test_paper_velocity_damage_is_front_overshoot():
    """At 7e4 mm/s the continuum stays elastic (2v/c_e < eps_i); the FE centre element still fails, from the
    overshoot behind the discrete fronts, unless a bulk viscosity in tension damps that overshoot."""
    res, _ = fe_run(201, "paper-fe-201")
    d = derive(res.config)
    assert not d.softens and d.two_v_over_c < res.config.material.eps_i
    assert res.summary["peak_damage"] == 1.0  # the artefact (a characterisation, not a requirement)
    res_t, _ = fe_run(201, "paper-fe-201", **{"solver.bulk_viscosity_in_tension": True})
    assert res_t.summary["peak_damage"] == 0.0
    assert np.max(res_t.report["eps"]) == pytest.approx(d.two_v_over_c, rel=0.02)


# -- runner and the study helper --------------------------------------------------------------------------------------


def test_runner_writes_fe_folder_and_run_cached_reuses_it(tmp_path):
    from tlsph.driver.runner import run_cached

    out = tmp_path / "fe-31"
    res = run_cached("fe-31", None, out)
    for f in ("result.h5", "profile.csv", "summary.json"):
        assert (out / f).is_file()
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "complete" and s["method"] == "fe" and s["config_hash"] == load_config("fe-31").hash
    again = run_cached("fe-31", None, out)
    assert again.summary == res.summary  # read back, not rerun (wall_s and commit would differ)
    other = run_cached("fe-31", {"solver.cfl": 0.5}, out)  # another config: rerun into the same folder
    assert other.summary["config_hash"] != s["config_hash"]
    assert other.summary["steps"] > s["steps"]


# -- found by mutation testing (issue 19) --------------------------------------------------------------------------


def test_stable_step_without_viscosity_is_dx_over_c():
    """Where no bulk viscosity acts (a stretching step, not in tension mode; or viscosity off) each element's
    critical step is l / (0 + sqrt(0 + c^2)) = dx / c_e exactly (found by mutation: Q starting at -1 for 0 moved
    the step by ~1/c relative and passed)."""
    for ov in ({"material.model": "elastic"}, {"material.model": "elastic", "solver.bulk_viscosity": False}):
        cfg = load_config("fe-101", ov)
        m = model_for(cfg)
        d = derive(cfg)
        u = np.zeros((m.n, 3))
        u[:, 0] = (1e-3 if "solver.bulk_viscosity" not in ov else -1e-3) * m.mesh.nodes
        ms_, _, _ = _forces(m, u, 1e-7)
        assert m.stable_dt(ms_) == pytest.approx(d.dp / d.c_e, rel=1e-14)


def test_axis_fields_are_element_means_of_the_nodal_axial_components():
    """The profile's u and v at an element centre are the means of its two nodes' x components; the lateral
    components play no part (found by mutation: v from the z component of one node passed)."""
    m = model_for(load_config("fe-101"))
    rng = np.random.default_rng(4)
    u, v = rng.normal(size=(m.n, 3)), rng.normal(size=(m.n, 3))
    ax = m.axis(m.init_material(), u, v, None)
    np.testing.assert_array_equal(ax["u"], 0.5 * (u[1:, 0] + u[:-1, 0]))
    np.testing.assert_array_equal(ax["v"], 0.5 * (v[1:, 0] + v[:-1, 0]))


def test_info_and_costs_of_the_fe_model():
    """FE has no particle pairs; its nonlocal entries are those of the weight matrix (none for a local run); each
    kernel's stated cost grows with the element count (found by mutation: -1 pair bytes, 1 entry for none, and
    costs divided by the element count passed)."""
    local = model_for(load_config("fe-101"))
    info = local.info
    assert (info["pair_bytes"], info["image_pairs"], info["nonlocal_entries"], info["elements"]) == (0, 0, 0, 101)
    nl = model_for(load_config("fe-101", {"solver.regularisation": "nonlocal", "material.nonlocal_length": 2.5}))
    assert nl.info["nonlocal_entries"] == len(nl.weights.data) > 101
    # the nonlocal average: per weight entry an index and a weight (8 B each) and 3 flops, plus the strain read and
    # the average written (8 B each) per element; a local model has no such kernel
    nnz, ne = len(nl.weights.data), nl.ne
    assert nl.costs()["nonlocal_strain"] == (16 * nnz + 16 * ne, 3 * nnz) and "nonlocal_strain" not in local.costs()
    big = model_for(load_config("fe-101", {"geometry.n_x": 1001}))
    c1, c2 = local.costs(), big.costs()
    assert set(c1) == set(c2)
    for k in c1:
        for a, b in zip(c1[k], c2[k]):
            assert (a == b == 0.0) or (b / a == pytest.approx(1001 / 101, rel=1e-2)), k


def test_bulk_viscosity_acts_at_any_compression_rate():
    """The bulk viscosity acts wherever the element compresses (r < 0), however slowly: r = -0.5 /s gives
    sigma_v = rho l (q1 l |r| r + q2 c r) (found by mutation: the threshold r < -1 passed, the tested rates being
    far larger)."""
    cfg = load_config("fe-101", {"material.model": "elastic"})
    m = model_for(cfg)
    d = derive(cfg)
    rho, l, c, q1, q2 = cfg.material.density, d.dp, d.c_e, cfg.solver.bulk_q1, cfg.solver.bulk_q2
    dt, r = 1e-6, -0.5
    u = np.zeros((m.n, 3))
    u[:, 0] = r * dt * m.mesh.nodes  # uniform strain r dt from the virgin state: rate r in every element
    ms_, _, _ = _forces(m, u, dt)
    np.testing.assert_allclose(ms_["rate"], r, rtol=1e-9)
    np.testing.assert_allclose(ms_["sig_v"], rho * l * (q1 * l * abs(r) * r + q2 * c * r), rtol=1e-9)
