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
    assert len(full) == len(set(full)) == len(lp.SPH_RUNS) + 2 * len(lp.FE_MESHES)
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


@pytest.mark.parametrize("args, key", [(["--format", "pdf"], "--format"), (["--jobs", "0"], "--jobs")])
def test_bad_options_exit_2_and_write_nothing(tmp_path, args, key):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "reproduce", "lpanel", "--out", str(out), *args],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert key in r.stderr and "Traceback" not in r.stderr
    assert not (out / lp.STUDY_DIR).exists()
