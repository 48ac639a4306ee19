"""Issue 28, item 5: numba's compilation is timed apart (``jit_s``), so ``wall_s`` compares runs, not compile
times; the ``tlsph run`` printout gives every number its unit."""

from __future__ import annotations

import contextlib
import time

import numba as nb
import pytest

from tlsph.cli.main import print_summary
from tlsph.config import load_config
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


class _Fixed:
    seconds = 0.25


@contextlib.contextmanager
def _fixed_compiling():
    time.sleep(_Fixed.seconds)  # a compilation of 0.25 s inside the block, as numba's listener would time it
    yield _Fixed()


def test_summary_keeps_compilation_out_of_wall_time(monkeypatch):
    """simulate's two timed blocks (set-up, time loop) each spend and report 0.25 s in the compiler: jit_s is their
    sum and wall_s + jit_s is the time the run took, so wall_s holds no compile time."""
    ov = {"output.end_time": 0.5, "output.times": [0.5], "output.report_time": 0.5}
    runner.simulate(load_config("sph-1d-101", ov))  # the kernels loaded: the run below has nothing of its own
    monkeypatch.setattr(runner, "compiling", _fixed_compiling)
    t0 = time.perf_counter()
    res, _ = runner.simulate(load_config("sph-1d-101", ov))
    elapsed = time.perf_counter() - t0
    s = res.summary
    assert s["jit_s"] == 0.5
    assert 0 <= s["setup_s"] <= s["wall_s"] < elapsed - 0.45  # both without the 0.5 s
    assert s["wall_s"] + s["jit_s"] <= elapsed + 1e-3  # compile time counted once, not also in wall_s
    assert s["wall_s"] + s["jit_s"] >= 0.5 * elapsed


@pytest.mark.parametrize("key", ["width_half", "centre_stress", "dissipated_damage", "c_e", "wall_s", "dp"])
def test_run_printout_gives_units(capsys, key):
    s = {"status": "complete", "case": "x", "method": "sph", "dp": 1.0, "h": 1.3, "lambda": 1.3, "c_e": 6.9e6,
         "v": 1e5, "width_half": 4.2, "centre_stress": 120.0, "dissipated_damage": 0.5, "steps": 10, "wall_s": 0.25,
         "jit_s": 0.0, "energy_error": 1e-4}
    print_summary(s)
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.split(":")[0].strip() == key)
    assert line.rstrip().endswith(f" {SUMMARY_UNITS[key]}"), line
