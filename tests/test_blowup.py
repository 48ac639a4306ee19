"""Blow-ups are caught (issue 16, item 8): a run whose values become non-finite, or whose energy balance error
exceeds ``solver.energy_tolerance`` of max(external work so far, floor), stops with status ``failed`` and exit 1,
and the message names the step, the time, the quantity and the point with the largest velocity. The floor keeps
the first steps, where the work is near zero, from tripping the check; the shipped cases stay well inside it."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

import cli_process

from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.errors import SimulationError
from tlsph.time import integrate

ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1"}


def cli(*args):
    return cli_process.run(args, env=ENV, timeout=120)  # a child process (tests/cli_process.py)


@pytest.mark.parametrize("case,point", [("sph-1d-201", "particle"), ("fe-101", "node")])
def test_energy_error_above_the_tolerance_fails_the_run(tmp_path, case, point):
    out = tmp_path / "x"
    r = cli("run", case, "--quiet", "--out", str(out), "--set", "solver.energy_tolerance=1e-7")
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed"
    for piece in ("energy balance error", "solver.energy_tolerance = 1e-07", "at step", "L/c_e",
                  "largest velocity |v| =", f"at {point} "):
        assert piece in s["error"] and piece in r.stderr, piece
    assert s["steps"] < 100  # stopped early: the whole run takes more than 100 steps


class _Poison:
    """After step ``at``, one displacement becomes NaN (a blow-up at one point)."""

    name = "poison"

    def __init__(self, at, i):
        self.at, self.i = at, i

    def observe(self, integ, state, ev):
        pass

    def after_step(self, integ, state):
        if state.step == self.at:
            state.u[self.i, 0] = math.nan

    def data(self):
        return None

    def restore(self, data):
        pass


@pytest.mark.parametrize("case", ["sph-1d-201", "sph-3d-101", "fe-101"])
def test_non_finite_values_fail_the_run_naming_the_point(case):
    cfg = load_config(case)
    sim = runner.start(cfg)
    i = sim.model.n // 2
    info = integrate.run(sim.integ, sim.state, sim.problem.schedule, sim.observers + [_Poison(30, i)])
    assert info.status == "failed"
    # the NaN enters the forces of step 31 (the kick of step 30 used the forces before it)
    assert "became non-finite at step 31" in info.error and "a non-finite velocity at" in info.error
    assert ("particle " if hasattr(sim.model, "lat") else "node ") in info.error and "(X = " in info.error


def test_the_floor_keeps_the_first_steps_from_tripping_and_shipped_runs_pass():
    """Shipped cases run with a tolerance 5x below the default: the guard measures against a scale that is never
    near zero (the first steps book almost no work), and these runs' errors are well below it."""
    for case in ("sph-1d-201", "sph-3d-101", "fe-101"):
        cfg = load_config(case, {"solver.energy_tolerance": 0.01})
        res = runner.run(cfg, write=False)
        assert res.summary["status"] == "complete", (case, res.summary["error"])
    # the floor: in the first steps the work is near zero and round-off is not; against the floor a balance
    # error of 1e-9 mJ passes, against the work alone (1e-10 mJ) it would be 1000 %
    cfg = load_config("sph-1d-201")
    sim = runner.start(cfg)
    hist = sim.observers[0]
    assert hist.floor == pytest.approx(0.5 * np.sum(sim.model.mass) * cfg.load.velocity ** 2)
    e = {"external_work": 1e-10, "kinetic": 0.0, "elastic": 0.0, "balance_error": 1e-9}
    hist._guard(sim.state, e)
    hist.floor = 0.0
    with pytest.raises(SimulationError, match=r"energy balance error 1e-09 mJ is 10 \(1e\+03 %\)"):
        hist._guard(sim.state, e)


def test_energy_tolerance_is_not_part_of_the_hash():
    a = load_config("sph-1d-201")
    b = load_config("sph-1d-201", {"solver.energy_tolerance": 0.5})
    assert a.hash == b.hash and b.solver.energy_tolerance == 0.5
