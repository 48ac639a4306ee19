"""Issue 28, item 5: numba's compilation is timed apart (``jit_s``), so ``wall_s`` compares runs, not compile
times; the ``tlsph run`` printout gives every number its unit."""

from __future__ import annotations

import time

import numba as nb
import pytest

from tlsph.cli.main import print_summary
from tlsph.driver import runner
from tlsph.problem.measures import SUMMARY_UNITS


def test_compilation_is_timed_once_however_deep_it_nests():
    @nb.njit
    def inner(x):
        return x * 2.0

    @nb.njit
    def outer(x):
        return inner(x) + 1.0

    with runner.compiling() as timer:
        t0 = time.perf_counter()
        assert outer(1.0) == 3.0  # compiles outer, and inner inside it
        elapsed = time.perf_counter() - t0
    assert 0 < timer.seconds <= elapsed and timer._depth == 0
    first = timer.seconds
    with runner.compiling() as again:
        outer(2.0)  # compiled already: nothing to time
    assert again.seconds == 0 and timer.seconds == first


def test_summary_keeps_compilation_out_of_wall_time(tmp_path):
    res = runner.run("sph-1d-101", {"output.end_time": 0.5, "output.times": [0.5], "output.report_time": 0.5},
                     out=tmp_path / "r")
    s = res.summary
    assert {"wall_s", "setup_s", "jit_s"} <= set(s) and s["jit_s"] >= 0
    assert 0 <= s["setup_s"] <= s["wall_s"]


@pytest.mark.parametrize("key", ["width_half", "centre_stress", "dissipated_damage", "c_e", "wall_s", "dp"])
def test_run_printout_gives_units(capsys, key):
    s = {"status": "complete", "case": "x", "method": "sph", "dp": 1.0, "h": 1.3, "lambda": 1.3, "c_e": 6.9e6,
         "v": 1e5, "width_half": 4.2, "centre_stress": 120.0, "dissipated_damage": 0.5, "steps": 10, "wall_s": 0.25,
         "jit_s": 0.0, "energy_error": 1e-4}
    print_summary(s)
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.split(":")[0].strip() == key)
    assert line.rstrip().endswith(f" {SUMMARY_UNITS[key]}"), line
