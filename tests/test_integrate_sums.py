"""The integrator's compiled sums against numpy, every component, over several fixed blocks; the kick's impulse;
the loop's corner cases (issue 19: all found by mutation testing, see scripts/mutate.py).

``tlsph.time.integrate`` sums momentum, reaction, kinetic energy and the step's works in fixed blocks of SUM_BLOCK
items so that the bits do not depend on the thread count. The bars that the physics tests run hold their lateral
components at zero (uniaxial strain), so a wrong index in the y or z sum, or a block count that drops the last
partial block, passed every test; here each sum is compared with its numpy definition on random data with random
free/prescribed masks, for a count that is not a multiple of the block size.
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from test_state import _Spring  # one free mass on a linear spring (k = 8, m = 2)
from tlsph.time import integrate
from tlsph.time.integrate import SUM_BLOCK

N = 2 * SUM_BLOCK + 37  # three blocks, the last one partial


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(19)
    free = (rng.random((N, 3)) < 0.7).astype(float)
    return {
        "v": rng.normal(size=(N, 3)), "w": rng.normal(size=(N, 3)), "mass": rng.uniform(0.5, 2.0, N),
        "f0": rng.normal(size=(3, N, 3)), "f1": rng.normal(size=(3, N, 3)), "free": free,
    }


def test_momentum_of_the_free_dofs(data):
    d = data
    expect = np.sum(d["free"] * d["mass"][:, None] * d["v"], axis=0)
    np.testing.assert_allclose(integrate._momentum(d["v"], d["mass"], d["free"]), expect, rtol=1e-12)


def test_reaction_is_minus_the_force_on_the_prescribed_dofs(data):
    d = data
    f = d["f0"][0]
    expect = -np.sum((1.0 - d["free"]) * f, axis=0)
    np.testing.assert_allclose(integrate._reaction(f, d["free"]), expect, rtol=1e-12)


def test_kinetic_energy_product_form(data):
    d = data
    expect = 0.5 * np.sum(d["mass"][:, None] * d["free"] * d["v"] * d["w"])
    assert integrate._kinetic(d["v"], d["w"], d["mass"], d["free"]) == pytest.approx(expect, rel=1e-12)


def test_dot(data):
    a, b = data["mass"], data["v"][:, 0].copy()
    assert integrate.dot(a, b) == pytest.approx(float(a @ b), rel=1e-12)
    assert integrate.dot(a[:5], b[:5]) == pytest.approx(float(a[:5] @ b[:5]), rel=1e-12)


@pytest.mark.parametrize("nch", [1, 2, 3])
def test_works_of_a_step_trapezoidal(data, nch):
    """(external work on the prescribed DOFs, loss of channel 1, loss of channel 2) over one step of dt with
    velocity v: W_ext = -sum (1 - free) (f0 + f1)/2 . v dt summed over every channel; the losses are minus the
    trapezoidal work of channels 1 and 2 over every DOF."""
    d = data
    dt = 0.37
    f0 = np.ascontiguousarray(d["f0"][:nch])
    f1 = np.ascontiguousarray(d["f1"][:nch])
    mean = 0.5 * (f0 + f1)
    du = dt * d["v"]
    wext = -np.sum((1.0 - d["free"]) * mean.sum(axis=0) * du)
    loss = [-np.sum(mean[c] * du) if c < nch else 0.0 for c in (1, 2)]
    got = integrate._works(f0, f1, d["v"], dt, d["free"])
    np.testing.assert_allclose(got, [wext, *loss], rtol=1e-12, atol=1e-12 * np.abs(mean).sum() * dt)


class _Pushed:
    """A model whose force is a fixed random field in all three components (one channel); some DOFs prescribed."""

    def __init__(self, f):
        self.f = f
        self.n = f.shape[0]
        self.mass = np.full(self.n, 2.0)
        self.channels = ("stress",)

    def init_material(self):
        return {}

    def stable_dt(self, ms):
        return 1.0

    def forces(self, ms, u, v, x, t, dt, f, timer=None):
        f[0][:] = self.f

    def stored_energy(self, ms):
        return 0.0

    def stress_work(self, ms):
        return 0.0


def test_kick_books_the_impulse_of_the_reaction_on_every_axis(data):
    """The kick's impulse is dt^n times the reaction of the prescribed DOFs, each component its own (found by
    mutation: the y impulse taken from the x reaction passed, the bars' lateral reactions being zero)."""
    d = data
    f = d["f0"][1]
    bc = integrate.Boundary(free=d["free"], velocity=np.zeros((N, 3)))
    integ = integrate.CentralDifference(_Pushed(f), bc, cfl=0.5)
    st = integ.init()
    st.dt_prev = 0.2
    integ.kick(st, 0.3)
    expect = 0.25 * -np.sum((1.0 - d["free"]) * f, axis=0)
    np.testing.assert_allclose(st.kick_impulse, expect, rtol=1e-12)
    free = d["free"] > 0
    np.testing.assert_allclose(st.v_half[free], (st.v + 0.25 * f / 2.0)[free], rtol=1e-14)


def _spring_run(schedule, observers=()):
    m = _Spring()
    bc = integrate.Boundary(free=np.array([[1.0, 0.0, 0.0]]), velocity=np.zeros((1, 3)))
    integ = integrate.CentralDifference(m, bc, cfl=0.1)
    st = integ.init()
    st.u[0, 0] = 0.5
    m.forces(st.material, st.u, st.v, st.x, 0.0, 0.0, st.f)
    return integ, st, integrate.run(integ, st, schedule, list(observers))


def test_a_run_without_a_step_kicks_by_the_stable_step():
    """At the end of a run the closing half-kick uses the last step; a run that ends before its first step (no
    previous step) uses the stable step, not zero (found by mutation: dt_prev >= 0 for dt_prev > 0 passed)."""
    integ, st, info = _spring_run(integrate.Schedule(end=1.0, max_steps=0))
    assert info.status == "complete" and st.step == 0
    dtk = 0.5 * (0.0 + integ.stable_step(st))  # dt^n = (dt_prev + dt) / 2, dt_prev = 0 before the first step
    assert st.v_half[0, 0] == pytest.approx(dtk * (-8.0 * 0.5) / 2.0, rel=1e-14)


def test_a_finished_run_is_consistent():
    """RunInfo.consistent is False only after a second Ctrl-C; a run that ends normally, or stops at its step
    limit, is consistent (the runner writes checkpoints and particle frames only then) (found by mutation: the
    default False passed)."""
    for schedule in (integrate.Schedule(end=1.0), integrate.Schedule(end=1.0, max_steps=3)):
        _, st, info = _spring_run(schedule)
        assert info.status == "complete" and info.consistent is True


@pytest.mark.parametrize("nch", [1, 3])
def test_costs_count_the_arrays_each_kernel_streams(nch):
    """The integrator's stated bytes per step (the benchmark's floor) are the arrays each kernel reads and writes,
    for one and three force channels: (n, 3) float arrays of 24 B per point, the inverse mass 8 B; every cost
    scales with n (found by mutation: changed constants and 6 / n for 6 * n passed)."""
    v3 = 24  # B per point of an (n, 3) float64 array
    expect = {
        # the nch channels read and their sum written; v_old, free, v_dir read and v_new written; inv_m
        "_kick": nch * v3 + v3 + 4 * v3 + 8,
        "_reaction": 2 * v3,  # f and free read
        "_drift": 3 * v3,  # u read and written, v read
        "_works": 2 * nch * v3 + 2 * v3,  # f at both ends of the step, every channel; v and free
    }
    per = {}
    for n in (10, 1000):
        f = np.zeros((n, 3))
        model = _Pushed(f)
        model.channels = ("stress", "viscosity", "stabilisation")[:nch]
        bc = integrate.Boundary(free=np.ones((n, 3)), velocity=np.zeros((n, 3)))
        per[n] = integrate.CentralDifference(model, bc, cfl=0.5).costs()
    assert set(per[10]) == set(expect)
    # flops per point where the count is plain: u += dt v (2 per DOF); nch - 1 adds per DOF (the channel sum) and
    # v + dtk f inv_m (3 per DOF)
    assert [per[10][k][1] for k in ("_drift", "_kick")] == [60, 10 * (3 * (nch - 1) + 9)]
    for name, b in expect.items():
        assert per[10][name][0] == 10 * b and per[1000][name][0] == 1000 * b, name
        flops10, flops1000 = per[10][name][1], per[1000][name][1]
        assert flops10 > 0 and flops1000 == pytest.approx(100 * flops10, rel=1e-15), name


def test_boundary_ramp():
    """The prescribed velocity is scaled by min(1, t / ramp_time): 0 at the start, linear, 1 from the end of the
    ramp on; a step (1 from t = 0) when ramp_time is 0 (found by mutation: min(0, ...) passed)."""
    z = np.zeros((1, 3))
    ramp = integrate.Boundary(free=z, velocity=z, ramp_time=2e-5)
    assert [ramp.scale(t) for t in (0.0, 5e-6, 1e-5, 2e-5, 1.0)] == pytest.approx([0.0, 0.25, 0.5, 1.0, 1.0])
    assert integrate.Boundary(free=z, velocity=z).scale(0.0) == 1.0


@pytest.mark.parametrize("which", ["free", "velocity", "mass"])
def test_integrator_refuses_arrays_of_the_wrong_shape(which):
    """The compiled kernels index free, velocity and mass unchecked: a boundary or mass of another shape than the
    model's (n, 3) and (n,) is refused with the array named, before it can read past an array's end (found by
    mutation: an FE model whose free mask was (n, 2) passed every test)."""
    n = 4
    model = _Pushed(np.zeros((n, 3)))
    free, vel = np.ones((n, 3)), np.zeros((n, 3))
    if which == "free":
        free = np.ones((n, 2))
    elif which == "velocity":
        vel = np.zeros((n + 1, 3))
    else:
        model.mass = np.ones(n - 1)
    with pytest.raises(ValueError, match=f"(boundary )?{which} has shape"):
        integrate.CentralDifference(model, integrate.Boundary(free=free, velocity=vel), cfl=0.5)


def test_schedule_labels_times_in_its_unit():
    """Error messages give times in the schedule's reference unit: t / time_ref (found by mutation: t * time_ref
    passed)."""
    s = integrate.Schedule(end=1.0, time_ref=(4e-5, "L/c_e"))
    assert s.label(6e-5) == "1.5000 L/c_e"
    assert integrate.Schedule(end=1.0).label(0.25) == "0.2500 s"


def test_booked_ledger_names_are_external_then_the_booked_channels():
    """State.work holds the external work and then each channel after the stress (booked by the integrator); the
    stress channel is booked by the material (found by mutation: channels[0:] passed)."""
    model = _Pushed(np.zeros((2, 3)))
    model.channels = ("stress", "viscosity", "stabilisation")
    bc = integrate.Boundary(free=np.ones((2, 3)), velocity=np.zeros((2, 3)))
    integ = integrate.CentralDifference(model, bc, cfl=0.5)
    assert integ.booked == ("external", "viscosity", "stabilisation")
    assert integ.init().work.shape == (3,)


class _Signal:
    """Sends this process ``signum`` while the observers look at step ``at``."""

    name = "signal"

    def __init__(self, signum, at):
        self.signum, self.at = signum, at

    def observe(self, integ, state, ev):
        if state.step == self.at:
            os.kill(os.getpid(), self.signum)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_run_names_its_signal(signum):
    """The error of an interrupted run names the signal, and says Ctrl-C only for SIGINT (found by mutation: the
    Ctrl-C label negated passed)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _, st, info = _spring_run(integrate.Schedule(end=1.0), [_Signal(signum, 3)])
    finally:
        signal.signal(signal.SIGINT, old)
    assert info.status == "interrupted" and st.step == 4
    name = signal.Signals(signum).name
    assert info.error == f"interrupted by {name}" + (" (Ctrl-C)" if signum == signal.SIGINT else "")



def test_a_zero_stable_step_is_refused():
    """A model whose stable step is 0 (or not finite) stops the run with a SimulationError naming the step, rather
    than stepping by nothing (found by mutation: dt_crit >= 0 for dt_crit > 0 passed)."""
    for bad in (0.0, float("nan")):
        model = _Pushed(np.zeros((1, 3)))
        model.stable_dt = lambda ms, bad=bad: bad
        integ = integrate.CentralDifference(model, integrate.Boundary(free=np.ones((1, 3)), velocity=np.zeros((1, 3))),
                                            cfl=0.5)
        # (a step limit, so that a loop that accepted the step would end, and fail here, instead of hanging)
        info = integrate.run(integ, integ.init(), integrate.Schedule(end=1.0, max_steps=5), [])
        assert info.status == "failed" and "stable time step" in info.error


def test_the_ramp_is_read_at_the_half_step():
    """The kick gives the prescribed DOFs v_dir * scale(t^n + dt/2), the velocity at the half step that it sets
    (found by mutation: scale(t - dt/2) passed)."""
    model = _Pushed(np.zeros((1, 3)))
    free = np.array([[0.0, 1.0, 1.0]])
    bc = integrate.Boundary(free=free, velocity=np.array([[3.0, 0.0, 0.0]]), ramp_time=1.0)
    integ = integrate.CentralDifference(model, bc, cfl=0.5)
    st = integ.init()
    st.t = 0.2
    integ.kick(st, 0.1)
    assert st.v_half[0, 0] == pytest.approx(3.0 * 0.25, rel=1e-14)


def test_boundary_schedule_and_event_are_frozen():
    """The integrator's plain parameter objects cannot change under a running loop (found by mutation:
    frozen=False passed)."""
    import dataclasses

    z = np.zeros((1, 3))
    for obj, name in ((integrate.Boundary(free=z, velocity=z), "ramp_time"), (integrate.Schedule(end=1.0), "end"),
                      (integrate.Event(None, False), "end")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, 1.0)
