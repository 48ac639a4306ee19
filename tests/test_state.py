"""The state is a value: a run saved after N steps (the state and the observers' data, deep-copied) and continued
with a freshly built model ends bit for bit where an uninterrupted run ends; the integrator knows no physics."""

from __future__ import annotations

import dataclasses
import os
import re
import signal
from pathlib import Path

import numpy as np
import pytest

from tlsph.config import load_config
from tlsph.driver.runner import simulate, start
from tlsph.time import integrate



class Saver:
    """Deep-copies the state and every other observer's data after step ``at`` (what a checkpoint holds)."""

    name = "saver"

    def __init__(self, at: int, others: list):
        self.at, self.others, self.saved = at, others, None

    def observe(self, integ, state, ev) -> None:
        pass

    def after_step(self, integ, state) -> None:
        if state.step == self.at:
            self.saved = (state.copy(), [o.data() for o in self.others])


CASES = {  # name: (case, overrides, N: steps before the copy; the runs take 2N, past the damage onset)
    # 1D SPH with damage and every stabilisation term, an output time inside the second half
    "sph-1d": ("sph-1d-101", {"solver.xsph": 0.3, "output.times": [0.25, 1.5], "output.report_time": 1.5}, 50),
    # 3D SPH with images, lateral motion free and the quarter-model planes
    "sph-3d": ("sph-3d-101", {"geometry.n_x": 31, "geometry.n_t": 3, "geometry.symmetry_planes": "lower",
                              "geometry.lateral_motion": "free", "output.times": [0.3, 1.5],
                              "output.report_time": 1.5}, 16),
    # FE with bulk viscosity in tension too (its critical step is material state)
    "fe": ("fe-101", {"solver.bulk_viscosity_in_tension": True, "output.times": [0.4, 1.5],
                      "output.report_time": 1.5}, 50),
}


def _schedule(sim, steps: int):
    return dataclasses.replace(sim.problem.schedule, max_steps=steps)


def _assert_same_state(a, b):
    for k in ("u", "v", "x", "f", "work", "impulse"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert (a.t, a.dt_prev, a.step) == (b.t, b.dt_prev, b.step)
    assert a.material.keys() == b.material.keys()
    for k in a.material:
        np.testing.assert_array_equal(a.material[k], b.material[k], err_msg=k)


@pytest.mark.parametrize("name", CASES)
def test_copy_and_continue_equals_uninterrupted(name):
    spec, ov, N = CASES[name]
    cfg = load_config(spec, {"output.vtk": True, **ov})
    whole = start(cfg)
    info = integrate.run(whole.integ, whole.state, _schedule(whole, 2 * N), whole.observers)
    assert info.status == "complete" and info.steps == 2 * N

    first = start(cfg)
    saver = Saver(N, first.observers)
    integrate.run(first.integ, first.state, _schedule(first, N + 5), first.observers + [saver])
    state, data = saver.saved
    assert state.step == N

    second = start(cfg)  # a fresh model, integrator and observers
    assert second.model is not first.model
    second.state = state
    for ob, d in zip(second.observers, data):
        ob.restore(d)
    info2 = integrate.run(second.integ, second.state, _schedule(second, 2 * N), second.observers)
    assert info2.status == "complete" and info2.steps == 2 * N

    _assert_same_state(whole.state, second.state)
    if name != "sph-3d":
        assert whole.state.material["omega"].max() > 0  # the copy is taken in the middle of softening
    for a, b in zip(whole.observers, second.observers):
        da, db = a.data(), b.data()
        if isinstance(da, dict):  # the history
            assert da.keys() == db.keys()
            for k in da:
                np.testing.assert_array_equal(np.asarray(da[k]), np.asarray(db[k]), err_msg=k)
        elif isinstance(da, list):  # profiles, snapshots: (t, fields)
            assert [t for t, _ in da] == [t for t, _ in db]
            assert len(da) >= 1
            for (_, fa), (_, fb) in zip(da, db):
                for k in fa:
                    np.testing.assert_array_equal(fa[k], fb[k], err_msg=k)
    # the saved copy is independent of the run it came from
    assert first.state.step == N + 5


def test_state_copy_is_deep():
    sim = start(load_config("sph-1d-101"))
    integrate.run(sim.integ, sim.state, _schedule(sim, 10), sim.observers)
    c = sim.state.copy()
    sim.integ.step(sim.state, sim.integ.stable_step(sim.state))
    assert sim.state.step == c.step + 1
    assert not np.array_equal(sim.state.u, c.u)
    assert not np.shares_memory(sim.state.material["sig"], c.material["sig"])


def test_stable_dt_estimate_leaves_the_model_alone():
    """The power iteration works on material states of its own: a run after it equals a run without it."""
    cfg = load_config("sph-1d-101")
    r0, _ = simulate(cfg)
    sim = start(cfg)
    sim.model.stable_dt_estimate(iterations=20)
    info = integrate.run(sim.integ, sim.state, sim.problem.schedule, sim.observers)
    assert info.status == "complete"
    h = sim.observers[0].history()
    for k in r0.history:
        np.testing.assert_array_equal(r0.history[k], h[k], err_msg=k)


class _Spring:
    """A model that is not a bar: one free mass on a linear spring, one channel. The integrator runs it."""

    n = 1
    mass = np.array([2.0])
    channels = ("stress",)
    k = 8.0

    def init_material(self):
        return {"U": np.zeros(1), "work": np.zeros(1), "u_prev": np.zeros(1), "f_prev": np.zeros(1)}

    def stable_dt(self, ms):
        return 2.0 / np.sqrt(self.k / self.mass[0])

    def forces(self, ms, u, v, x, t, dt, f, timer=None):
        fx = -self.k * u[0, 0]
        ms["work"][0] += -0.5 * (ms["f_prev"][0] + fx) * (u[0, 0] - ms["u_prev"][0])
        ms["U"][0] = 0.5 * self.k * u[0, 0] ** 2
        ms["u_prev"][0], ms["f_prev"][0] = u[0, 0], fx
        f[0][:] = 0.0
        f[0][0, 0] = fx

    def stored_energy(self, ms):
        return float(ms["U"][0])

    def stress_work(self, ms):
        return float(ms["work"][0])


def test_integrator_knows_no_bar():
    """A spring with an initial push (a prescribed-free DOF set at t = 0): energy conserved by the product-form
    kinetic energy to second order, the period right, times in seconds."""
    m = _Spring()
    bc = integrate.Boundary(free=np.array([[1.0, 0.0, 0.0]]), velocity=np.zeros((1, 3)))
    integ = integrate.CentralDifference(m, bc, cfl=0.05)
    st = integ.init()
    st.v[0, 0] = 1.0  # v^{-1/2}
    omega = np.sqrt(m.k / m.mass[0])
    rows = []

    class Rec:
        name = "rec"

        def observe(self, integ, state, ev):
            rows.append((state.t, integ.energies(state), state.u[0, 0]))

    period = 2 * np.pi / omega
    info = integrate.run(integ, st, integrate.Schedule(end=period, tol=1e-12 * period), [Rec()])
    assert info.status == "complete"
    assert rows[-1][0] == pytest.approx(period, rel=1e-12)  # hit exactly, in seconds
    e = [r[1] for r in rows]
    total = [x["kinetic"] + x["elastic"] for x in e]
    assert np.ptp(total) < 1e-2 * total[0]
    assert abs(rows[-1][2]) < 0.02 * 1.0 / omega  # back near the start after one period
    assert set(e[0]) == {"external_work", "kinetic", "elastic", "dissipated_damage", "balance_error"}


def test_architecture_doc_example_runs():
    """The code block of docs/architecture.md runs as printed."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "architecture.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    ns: dict = {}
    exec(compile(code, "docs/architecture.md", "exec"), ns)
    assert ns["info"].status == "complete"
    assert ns["state"].t == pytest.approx(ns["p"].schedule.end, rel=1e-12)


class _CtrlC:
    """Sends this process a SIGINT (a Ctrl-C) while the observers look at step ``at``."""

    name = "ctrl-c"

    def __init__(self, at: int):
        self.at = at

    def observe(self, integ, state, ev):
        if state.step == self.at:
            os.kill(os.getpid(), signal.SIGINT)


@pytest.fixture
def default_sigint():
    """Python's own SIGINT handler for the test (a background job may have SIGINT ignored), restored after."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def test_ctrl_c_stops_at_a_step_boundary_and_the_run_continues_exactly(default_sigint):
    cfg = load_config("sph-1d-101")
    whole = start(cfg)
    integrate.run(whole.integ, whole.state, whole.problem.schedule, whole.observers)
    sim = start(cfg)
    info = integrate.run(sim.integ, sim.state, sim.problem.schedule, sim.observers + [_CtrlC(30)])
    assert info.status == "interrupted" and info.consistent
    assert sim.state.step == 31  # the step in progress was completed, then the loop stopped
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler is restored
    info = integrate.run(sim.integ, sim.state, sim.problem.schedule, sim.observers)
    assert info.status == "complete"
    _assert_same_state(whole.state, sim.state)
    for k, v in whole.observers[0].history().items():
        np.testing.assert_array_equal(v, sim.observers[0].history()[k], err_msg=k)


def test_extending_a_finished_run_does_not_look_twice():
    cfg = load_config("fe-101", {"output.end_time": 1.0, "output.times": [0.5, 1.0], "output.report_time": 1.0})
    sim = start(cfg)
    integrate.run(sim.integ, sim.state, sim.problem.schedule, sim.observers)
    rows = len(sim.observers[0].history()["time"])
    longer = dataclasses.replace(sim.problem.schedule, end=1.5 * sim.problem.t_c,
                                 outputs=sim.problem.schedule.outputs + (1.5 * sim.problem.t_c,))
    integrate.run(sim.integ, sim.state, longer, sim.observers)
    t = sim.observers[0].history()["time"]
    assert len(t) > rows and np.all(np.diff(t) > 0)  # no row repeated
    assert [round(p[0] / sim.problem.t_c, 9) for p in sim.observers[1].items] == [0.5, 1.0, 1.5]


def test_an_ignored_sigint_stays_ignored():
    """A background job that ignores SIGINT keeps ignoring it during a run (and the handler is left as it was)."""
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        sim = start(load_config("fe-101", {"output.end_time": 0.5, "output.times": [0.5], "output.report_time": 0.5}))
        info = integrate.run(sim.integ, sim.state, sim.problem.schedule, sim.observers + [_CtrlC(5)])
        assert info.status == "complete"
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, old)
