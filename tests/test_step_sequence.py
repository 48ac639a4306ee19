"""The integrator's step sequence (issue 19): every step at least half the stable step, every output time hit
exactly, and the equal-halves shortening before an output time.

``tlsph.time.integrate.run`` takes the model's stable step times cfl; when an output time (or the end) is less than two
steps ahead, the two steps before it are shortened to reach it in equal halves. Issue 19 found that dropping the
equal halves (one full step, then whatever remains) passed every test: output times were still hit, but a step of
6 % of the stable step appeared, the kind the FE docs say excites the odd-even mode. The observers here record
every step (``state.dt`` after the kick) and the stable step at each look (the loop computed it from the same
material state just before the kick).
"""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.config import load_config
from tlsph.driver.runner import start
from tlsph.time import integrate

REL = 1e-12
OUTPUTS = [0.3, 0.77, 1.1, 1.5, 2.0]  # [L/c_e]; none a whole number of steps from the one before


class _Steps:
    """Per look: step, t, dt^{n+1/2} of the kick, the stable step cfl * stable_dt(material), the event."""

    name = "steps"

    def __init__(self):
        self.rows: list = []

    def observe(self, integ, state, ev):
        self.rows.append((state.step, state.t, state.dt, integ.cfl * integ.model.stable_dt(state.material),
                          ev.output, ev.end))

    def data(self):
        return None

    def restore(self, data):
        pass


def _record(integ, state, schedule):
    rec = _Steps()
    info = integrate.run(integ, state, schedule, [rec])
    assert info.status == "complete"
    return rec.rows


def _check_sequence(rows, outputs, end, *, full_halves=True):
    """The rules of the step sequence for a run's looks; returns the number of targets reached by shortened,
    equal halves.

    * each output time is looked at once, in order, at t equal to it to 1e-12 (relative), the end last;
    * consecutive looks are one step apart: t^{n+1} - t^n = dt^{n+1/2};
    * every step lies in [stable/2, stable] (``full_halves``: where the targets are at least a stable step apart);
    * the step that lands on a target is the full stable step, or the whole interval from the target before (or
      t = 0) when that is shorter than a stable step, or the second of two equal halves (1e-12), or,
      where the stable step grew during the step before it, at least as long as that step (the remainder after a
      full step was at most the new stable step: no halving needed, none shorter).
    """
    steps = [r[0] for r in rows]
    assert steps == list(range(len(rows)))
    t = np.array([r[1] for r in rows])
    dt = np.array([r[2] for r in rows])
    stable = np.array([r[3] for r in rows])
    outs = [(k, r[1]) for k, r in enumerate(rows) if r[4] is not None]
    assert [rows[k][4] for k, _ in outs] == list(range(len(outputs)))
    for (_, tk), T in zip(outs, outputs):
        assert tk == pytest.approx(T, rel=REL, abs=0)
    assert rows[-1][5] and all(not r[5] for r in rows[:-1])
    assert t[-1] == pytest.approx(end, rel=REL, abs=0)
    # dt of the last look is no step (the end look repeats the previous one for the kinetic energy)
    dt, stable = dt[:-1], stable[:-1]
    np.testing.assert_allclose(np.diff(t), dt, rtol=0, atol=REL * t[-1])
    assert np.all(dt <= stable * (1 + REL))
    if full_halves:
        assert np.all(dt >= 0.5 * stable * (1 - REL)), (dt / stable).min()
    halves = 0
    landing = sorted({k for k, _ in outs} | {len(rows) - 1})
    for prev, k in zip([0] + landing, landing):
        if k == 0:
            continue
        n = k - 1  # the step from look n lands on the target
        if dt[n] >= stable[n] * (1 - REL):
            continue  # a full step
        if n == prev:
            continue  # the previous target (or t = 0) is less than a stable step back: one step to it
        if dt[n] == pytest.approx(dt[n - 1], rel=REL, abs=0):
            halves += 1
        else:
            assert stable[n] > stable[n - 1] and dt[n] >= dt[n - 1] * (1 - REL), (k, dt[n - 2:n + 1] / stable[n])
    return halves


@pytest.mark.parametrize("case", ["sph-1d-101", "fe-101"])
def test_bar_run_steps_hit_outputs_in_equal_halves(case):
    """A whole sph-1d-101 and fe-101 run (FE: the bulk viscosity makes the stable step vary) with output times
    0.3, 0.77, 1.1, 1.5, 2.0 L/c_e: every step at least half the stable step, every output time hit exactly, and
    each shortened landing step the second of two equal steps (all five targets here).

    Catches: dropping the equal-halves shortening (issue 19: it left steps of 6 % of the stable step), missing
    or repeated outputs, an output time overshot or hit only to the loop's tolerance, a step longer than stable.
    """
    cfg = load_config(case, {"output.times": OUTPUTS, "output.report_time": 1.5})
    sim = start(cfg)
    sched = sim.problem.schedule
    rows = _record(sim.integ, sim.state, sched)
    assert len(rows) > 100
    halves = _check_sequence(rows, sched.outputs, sched.end)
    assert halves == len(OUTPUTS)


class _Spring:
    """One free mass on a linear spring (like tests/test_state.py) whose stable step is a given function of t:
    ``d0`` before ``t_switch``, ``d1`` from then on (the forces store the time they were evaluated at)."""

    n = 1
    mass = np.array([2.0])
    channels = ("stress",)
    k = 8.0

    def __init__(self, d0=0.1, d1=0.1, t_switch=np.inf):
        self.d0, self.d1, self.t_switch = d0, d1, t_switch

    def init_material(self):
        return {"U": np.zeros(1), "work": np.zeros(1), "t": np.zeros(1)}

    def stable_dt(self, ms):
        return self.d0 if ms["t"][0] < self.t_switch else self.d1

    def forces(self, ms, u, v, x, t, dt, f, timer=None):
        ms["t"][0] = t
        ms["U"][0] = 0.5 * self.k * u[0, 0] ** 2
        f[0][:] = 0.0
        f[0][0, 0] = -self.k * u[0, 0]

    def stored_energy(self, ms):
        return float(ms["U"][0])

    def stress_work(self, ms):
        return float(ms["work"][0])


def _spring_steps(model, outputs, end):
    bc = integrate.Boundary(free=np.array([[1.0, 0.0, 0.0]]), velocity=np.zeros((1, 3)))
    integ = integrate.CentralDifference(model, bc, cfl=1.0)
    st = integ.init()
    st.v[0, 0] = 1.0
    rows = _record(integ, st, integrate.Schedule(end=end, outputs=tuple(outputs), tol=1e-12))
    return rows, np.array([r[2] for r in rows[:-1]])


def test_spring_schedule_remaining_below_two_steps():
    """A spring with a stable step of 0.1 s and targets 0.03, 0.25, 0.5, 0.53, 1.0 and the end 1.17: the steps are
    exactly 0.03 | 0.1, 0.06, 0.06 | 0.1, 0.075, 0.075 | 0.03 | 0.1, 0.1, 0.1, 0.085, 0.085 | 0.085, 0.085.

    Covers each branch of the shortening: remaining < dt (one short step, where two targets are closer than a
    step), dt < remaining < 2 dt (equal halves), remaining >= 2 dt (a full step). Catches: dropping the halves
    (0.1, 0.02 instead of 0.06, 0.06), halving when remaining <= dt, overshooting a target.
    """
    outputs, end = (0.03, 0.25, 0.5, 0.53, 1.0), 1.17
    rows, dt = _spring_steps(_Spring(), outputs, end)
    expect = [0.03, 0.1, 0.06, 0.06, 0.1, 0.075, 0.075, 0.03, 0.1, 0.1, 0.1, 0.085, 0.085, 0.085, 0.085]
    np.testing.assert_allclose(dt, expect, rtol=1e-12, atol=1e-14)
    # the generic rules hold too (targets closer than a stable step force a short step: no half-step rule there)
    _check_sequence(rows, outputs, end, full_halves=False)
    ok = np.ones(len(dt), bool)
    ok[[0, 7]] = False  # the two steps to targets 0.03 s after the previous one
    assert np.all(dt[ok] >= 0.05 * (1 - REL))


def test_spring_output_at_start_and_exactly_two_steps_ahead():
    """An output at t = 0 is looked at before the first step, and a target exactly two stable steps ahead is reached
    by two full steps (no halving when remaining = 2 dt), one exactly one step ahead by one full step."""
    outputs, end = (0.0, 0.25, 0.5), 0.625
    rows, dt = _spring_steps(_Spring(d0=0.125, d1=0.125), outputs, end)
    assert rows[0][4] == 0 and rows[0][1] == 0.0
    np.testing.assert_array_equal(dt, [0.125, 0.125, 0.125, 0.125, 0.125])  # binary fractions: exact
    assert [r[4] for r in rows] == [0, None, 1, None, 2, None]


def test_spring_stable_step_that_grows_before_a_target():
    """The stable step grows from 0.1 to 0.104 s after t = 0.35 s, and the target 0.502 s is 2.02 steps ahead at
    t = 0.3: a full step (0.1) leaves 0.102, within the new stable step, so the target is reached by one step of
    0.102 (shortened, but not a half, and longer than the step before it); every step still at least half stable.
    This is the one case in which the landing step is shortened without an equal partner.
    """
    m = _Spring(d0=0.1, d1=0.104, t_switch=0.35)
    end = 0.864  # then 0.104, 0.104 and two halves of 0.077 to the end
    rows, dt = _spring_steps(m, (0.502,), end)
    np.testing.assert_allclose(dt, [0.1, 0.1, 0.1, 0.1, 0.102, 0.104, 0.104, 0.077, 0.077], rtol=1e-12, atol=1e-14)
    assert _check_sequence(rows, (0.502,), end) == 1  # the end is reached in halves, the output is not
