"""The examples in examples/ double as regression tests: import each one and assert its results physically.

Each example runs in memory at import (1D runs, about 1 s each) and writes nothing.
"""

import importlib.util
import os
import tempfile
from functools import cache
from pathlib import Path

import tlsph

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@cache
def example(name: str):
    """Import examples/<name>.py once (under a private module name, so nothing shadows a real module).

    The import runs in an empty temporary folder, and must leave it empty: an imported example writes nothing.
    """
    spec = importlib.util.spec_from_file_location(f"tlsph_example_{name}", EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    old = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            spec.loader.exec_module(mod)
            written = os.listdir(tmp)
        finally:
            os.chdir(old)
    assert written == [], f"importing examples/{name}.py wrote {written}"
    return mod


def test_elastic_bar_matches_exact_solution():
    ex = example("elastic_bar")
    assert ex.L2_ERROR < 0.02
    assert ex.ENERGY_ERROR < 0.01
    assert ex.WORK_ERROR < 0.02  # the ends do the exact work 2 rho c_e v^2 t
    assert abs(ex.CRACK_OPENING) < 1e-9  # no inelastic strain in an elastic bar


def test_sph_spreads_damage_fe_localises():
    ex = example("sph_vs_fe")
    sph, fe = ex.SPH, ex.FE
    # FE: the local continuum localises in about one element; SPH: a zone of several particles, a few h wide
    assert fe["count_full"] <= 3
    assert sph["count_full"] >= 3
    assert fe["width_full"] < sph["width_full"]
    assert fe["width_full"] <= 2 * ex.DP
    assert 1.0 <= sph["width_full"] / ex.H <= 6.0  # measured 3.16
    # a zone of finite width still carries stress while it softens (and dissipates energy on the way), so the bar
    # opens more slowly than the exact zero-width crack, which drops the stress to zero at once
    assert 0 < sph["crack_opening"] < ex.OPENING_EXACT
    assert sph["dissipated_damage"] > fe["dissipated_damage"] > 0
    assert sph["energy_error"] < 0.01 and fe["energy_error"] < 0.01


def test_own_material_softens_with_a_zone_of_a_few_h():
    ex = example("own_material")
    # the default 1e5 mm/s is outside this material's window; the chosen velocity inside it softens the centre
    assert ex.d0.warnings and not ex.d0.softens
    assert ex.V_WINDOW[0] < ex.V < ex.V_WINDOW[1]
    assert ex.SOFTENS and ex.WARNINGS == []
    assert ex.cfg.solver.h == 2.5 and ex.cfg.material.young == 3000.0
    # measured 2.0-5.3 h for h = 1.5-4 mm and v = 0.55-0.7 eps_i c_e: nonlocal, on the scale of the kernel (2h)
    assert ex.COUNT_FULL >= 3
    assert 1.0 <= ex.WIDTH_FULL_OVER_H <= 6.0
    assert 0 < ex.OPENING < ex.OPENING_EXACT
    assert ex.ENERGY_ERROR < 0.01
    damaged = ex.res.report["x"][ex.res.report["omega"] > 0.01]
    assert abs(damaged).max() < 0.2 * ex.d.L  # the damage sits at the centre, where the waves meet


def test_own_material_zone_grows_with_h():
    """The zone width is set by h, not by the particle spacing: doubling h (same dp) about doubles it."""
    ex = example("own_material")
    wide = tlsph.run(ex.cfg, {"solver.h": 2 * ex.H}, write=False).summary
    assert 1.5 < wide["width_full"] / ex.res.summary["width_full"] < 2.5  # measured 1.99 for h = 2.5 -> 5 mm
