"""The L-panel study's plan (tlsph.plan.lpanel) and the command that runs it (`tlsph reproduce lpanel`): every
planned case is a built-in case with the sweep's (dp, h) or mesh, --quick keeps the coarsest, bad options exit 2
before anything is written."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tlsph.config import load_config
from tlsph.plan import cases
from tlsph.plan import lpanel as lp


def test_every_planned_case_exists_with_its_sweeps_numbers():
    full, quick = lp.study_cases(), lp.study_cases(quick=True)
    assert len(full) == len(set(full)) == (len(lp.SPH_RUNS) + len(lp.CRACK_BAND) + 2 * len(lp.FE_MESHES)
                                           + len(lp.length_runs()) - sum((h_e, v) in {(m, lp.NONLOCAL_LENGTH)
                                                                                      for m in lp.FE_MESHES}
                                                                         for h_e, v in lp.length_runs()))
    assert set(quick) <= set(full) and len(quick) == len(lp.QUICK_SPH) + 2 * len(lp.QUICK_FE)
    assert all(c in cases.REGISTRY for c in full)
    for dp, h in lp.SPH_RUNS:
        b = load_config(lp.sph_case(dp, h))
        assert (b.body.dp, b.solver.h, b.solver.method) == (dp, h, "sph")
    for h_e in lp.FE_MESHES:
        loc, nl = load_config(lp.local_case(h_e)), load_config(lp.nonlocal_case(h_e))
        assert loc.body.parameters["band_size"] == nl.body.parameters["band_size"] == h_e
        assert loc.solver.regularisation == "none" and nl.material.nonlocal_length == lp.NONLOCAL_LENGTH
    assert len({h for _, h in lp.SWEEP_A}) == 1 and len({h / dp for dp, h in lp.SWEEP_B}) == 1
    assert max(h for _, h in lp.SWEEP_B) == 4 * min(h for _, h in lp.SWEEP_B)
    assert [dp for dp, _ in lp.QUICK_SPH] == sorted((dp for dp, _ in lp.SPH_RUNS), reverse=True)[:2]


def test_the_mapped_lengths_are_the_shipped_mappings_prediction_for_each_sph_run():
    """MAPPED_LENGTHS (plain data in the plan) is l = a h + b dp + c of the packaged mapping's 1D fit, rounded to
    0.25 mm, for every SPH run; a regenerated mapping that moves one fails here (then the plan's numbers and the
    case names follow it)."""
    from tlsph.paper.mapping import read_mapping

    fit = read_mapping()["fits"]["1"]["fit"]
    assert set(lp.MAPPED_LENGTHS) == set(lp.SPH_RUNS)
    for (dp, h), length in lp.MAPPED_LENGTHS.items():
        exact = fit["a"] * h + fit["b"] * dp + fit["c"]
        assert length == round(exact / lp.MAPPED_ROUNDING) * lp.MAPPED_ROUNDING, (dp, h, exact)
        assert abs(length - exact) <= 0.03 * exact


def test_every_grid_and_mapped_length_is_a_nonlocal_case_on_its_mesh():
    """Each length of the grid and of the mapping is one nonlocal FE case (a length on the grid serves both), on
    2.5 mm cells up to 10 mm and 5 mm beyond, with l / h_e >= 1; the grid holds the FE meshes' l = 5 mm."""
    ls = [v for _, v in lp.length_runs()]
    assert len(ls) == len(set(ls)) and set(lp.GRID_LENGTHS) <= set(ls) and set(lp.MAPPED_LENGTHS.values()) <= set(ls)
    assert lp.NONLOCAL_LENGTH in lp.GRID_LENGTHS and 4 <= len(lp.GRID_LENGTHS) <= 6
    full = lp.study_cases()
    for h_e, v in lp.length_runs():
        cfg = load_config(lp.nonlocal_case(h_e, v))
        assert cfg.material.nonlocal_length == v and cfg.body.parameters["band_size"] == h_e
        assert cfg.solver.regularisation == "nonlocal" and v / h_e >= 1.0
        assert lp.nonlocal_case(h_e, v) in full
    for dp, h in lp.SPH_RUNS:
        assert lp.mapped_case(dp, h) in full
    assert not any(c in lp.study_cases(quick=True) for c in (lp.nonlocal_case(*r) for r in lp.length_runs())
                   if c != lp.nonlocal_case(lp.QUICK_FE[0]))


def test_the_crack_band_runs_set_eps_f_for_the_bars_band_at_the_mapped_length():
    """Each crack-band run is its sweep-B run (the same dp, h, material and everything else) but eps_f =
    2 G_f / (f_t w), w = NONLOCAL_W_PER_L x the mapped l; NONLOCAL_W_PER_L is the slope docs/nonlocal.md states for
    the bar's D(l); eps_f stays above eps_i (a softening law) and falls as h grows."""
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "nonlocal.md").read_text()
    assert f"= **{lp.NONLOCAL_W_PER_L:.3f} g**" in text
    eps = []
    for dp, h in lp.CRACK_BAND:
        cb, base = load_config(lp.crack_band_case(dp, h)), load_config(lp.sph_case(dp, h))
        m = cb.material
        ft = m.eps_i * m.young
        w = lp.NONLOCAL_W_PER_L * lp.MAPPED_LENGTHS[(dp, h)]
        assert m.eps_f == pytest.approx(2 * cases.LPANEL_GF / (ft * w), rel=1e-12) and m.eps_f > m.eps_i
        a, b = cb.as_dict(), base.as_dict()
        a["material"].pop("eps_f"), b["material"].pop("eps_f")
        a.pop("description", None), b.pop("description", None), a.pop("case", None), b.pop("case", None)
        assert a == b
        eps.append(m.eps_f)
    assert eps == sorted(eps, reverse=True)


@pytest.mark.parametrize("args, key", [(["--format", "pdf"], "--format"), (["--jobs", "0"], "--jobs")])
def test_bad_options_exit_2_and_write_nothing(tmp_path, args, key):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "reproduce", "lpanel", "--out", str(out), *args],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert key in r.stderr and "Traceback" not in r.stderr
    assert not (out / lp.STUDY_DIR).exists()
