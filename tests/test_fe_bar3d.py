"""Issue 34 acceptance, the paper's bar in hex8 (slow: four 3D runs of about 10 s each on one core, two 1D ones).

- ``bar3d-fe-hex8`` with the paper's damage beside ``fe-201``'s line2 elements: a cube's characteristic length is
  dx / sqrt(3), so the hex8 bar steps at 1/sqrt(3) of line2's at the same CFL (416 against 240 steps to
  2 L/c_e). Local damage follows the step (the discrete front's overshoot sets how much the centre softens): line2
  at its own step dissipates 108 mJ/mm^2 by 1.5 L/c_e, at the hex8 bar's step (CFL 0.9 / sqrt(3)) 146.0, the hex8
  bar 146.2 (the mesh study's table "The 3D bar in hex8 beside line2").
- ``bar3d-fe-hex8-free`` elastic, a quarter bar (symmetry planes y = -a and z = -a, top and front free): behind
  each front (15 mm and more), where the section has had time to contract, the state is uniaxial stress:
  eps_xx = v / c_0 with c_0 = sqrt(E / rho), eps_yy = -nu eps_xx. Measured at 1 L/c_e: eps_xx +1.6 %, eps_yy
  +1.3 % from it (the lateral inertia of the step front; SPH +1.2 and +1.2 %); at 2 L/c_e, 15 mm inside the two
  crossed fronts, +0.8 and +1.0 % of 2 v / c_0; against ``sph-3d-201`` with lateral motion free and the same planes
  (symmetry_planes = lower): eps_yy within 0.1 % at 1 L/c_e, 0.4 % at 2 L/c_e.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tlsph.config import derive, load_config
from tlsph.driver import runner
from tlsph.io.vtk import read_vtkhdf
from tlsph.paper import mesh_study
from tlsph.plan.paper import HEX8_LINE2_CFL

pytestmark = pytest.mark.slow

FREE_SPH = {"geometry.lateral_motion": "free", "geometry.symmetry_planes": "lower", "material.model": "elastic"}


def _run(case: str, overrides: dict | None = None, out=None):
    """The run in memory, or with ``out`` written there (for its particles.vtkhdf)."""
    if out is None:
        res = runner.simulate(load_config(case, {"output.vtk": False, **(overrides or {})}))[0]
    else:
        res = runner.run(case, overrides, out=out)
    assert res.summary["status"] == "complete" and res.summary["energy_error"] < 1e-3
    return res


def test_hex8_bar_dissipates_as_line2_at_the_same_step():
    hex8 = mesh_study.bar_row(_run("bar3d-fe-hex8"))
    own = mesh_study.bar_row(_run("fe-201"))
    same = mesh_study.bar_row(_run("fe-201", {"solver.cfl": HEX8_LINE2_CFL}))
    assert same["dt"] == pytest.approx(hex8["dt"], rel=0.01)
    assert own["dt"] == pytest.approx(math.sqrt(3) * hex8["dt"], rel=0.01)
    assert hex8["dissipated_damage"] == pytest.approx(same["dissipated_damage"], rel=0.01)
    assert hex8["dissipated_viscosity"] == pytest.approx(same["dissipated_viscosity"], rel=0.02)
    # what the comparison at the same step controls for: at its own step line2 dissipates a quarter less
    assert own["dissipated_damage"] < 0.8 * hex8["dissipated_damage"]


def _behind_fronts(x, t, c0, waves: int, margin=15.0):
    """The points ``margin`` mm or more behind the fronts of one wave (from each end; the fronts at |x| = 100 - c0 t)
    or of both (after they have crossed: |x| < c0 t - 100)."""
    return np.abs(x) > 100.0 - c0 * t + margin if waves == 1 else np.abs(x) < c0 * t - 100.0 - margin


def _strains_fe(res, j, a, dp):
    """eps_xx (the axis cells' ux differentiated) and eps_yy (the top cells' uy over their distance from the plane
    y = -a) along the quarter bar at its j-th output time."""
    ax, lat = res.probes["axis"], res.probes["lateral"]
    x = np.asarray(ax["points"])[:, 0]
    exx = np.gradient(np.asarray(ax["value"][j]), x)
    eyy = np.asarray(lat["value"][j]) / (2 * a - dp / 2)
    return x, exx, eyy, float(ax["time"][j])


def _strains_sph(frame, a):
    X, u, kind = frame["X"], frame["u"], frame["kind"]
    lo, top = X[:, 1].min(), X[:, 1].max()
    z0 = X[:, 2].min()
    edge = (kind == 0) & np.isclose(X[:, 1], lo) & np.isclose(X[:, 2], z0)
    up = (kind == 0) & np.isclose(X[:, 1], top) & np.isclose(X[:, 2], z0)
    o, p = np.argsort(X[edge, 0]), np.argsort(X[up, 0])
    x = X[edge, 0][o]
    assert np.allclose(x, X[up, 0][p])
    return x, np.gradient(u[edge, 0][o], x), u[up, 1][p] / (top + a)


def test_free_hex8_bar_contracts_as_uniaxial_stress_and_as_sph(tmp_path):
    fe = _run("bar3d-fe-hex8-free", {"material.model": "elastic"})
    sph = _run("sph-3d-201", FREE_SPH, out=tmp_path / "sph")
    cfg = fe.config
    m = cfg.material
    c0 = math.sqrt(m.young / m.density)
    v = derive(load_config("sph-3d-201")).v
    a = cfg.body.parameters["width"] / 2
    dp = cfg.body.parameters["length"] / cfg.body.parameters["nx"]
    frames = {round(f["time_c"], 6): f for _, f in read_vtkhdf(tmp_path / "sph" / "particles.vtkhdf")}
    t_c = derive(sph.config).t_c
    for j, tc in ((1, 1.0), (3, 2.0)):
        x, exx, eyy, t = _strains_fe(fe, j, a, dp)
        assert t == pytest.approx(tc * t_c, rel=1e-9)
        xs, exx_s, eyy_s = _strains_sph(frames[tc], a)
        assert np.allclose(xs, x)
        waves = 1 if tc == 1.0 else 2  # at 2 L/c_e the two fronts have crossed: 2 v / c_0 between them
        k = _behind_fronts(x, t, c0, waves)
        assert k.sum() > 100
        assert np.mean(exx[k]) == pytest.approx(waves * v / c0, rel=0.03)
        assert np.mean(eyy[k]) == pytest.approx(-m.poisson * waves * v / c0, rel=0.03)
        assert np.mean(eyy[k]) == pytest.approx(np.mean(eyy_s[k]), rel=0.02)


def test_free_hex8_bar_damage_only_dissipates():
    """The free bar breaks at the centre and its section rings; with the case's isotropic damage the dissipated
    energy never falls (damage in tension only would make it fall by 10 % as broken cells' traces change sign,
    docs/bodies.md)."""
    res = _run("bar3d-fe-hex8-free")
    assert res.config.material.compression_damage
    D = np.asarray(res.history["dissipated_damage"])
    b = res.config.body.parameters
    assert D[-1] / (b["width"] * b["height"]) > 50.0  # it broke: 106.8 mJ/mm^2 of the quarter section
    assert np.all(np.diff(D) >= -1e-9 * D[-1])
