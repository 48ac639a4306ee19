"""SPH part 3: artificial viscosity, hourglass control, XSPH, their energy ledger, damage that does not localise."""

import numpy as np
import pytest

from tlsph.body.geometry import FREE
from tlsph.config import load_config
from tlsph.driver.runner import model_for, simulate, start
from tlsph.problem.analytic import Bar
from tlsph.sph import equations
from tlsph.time import integrate
from tlsph.time.integrate import Event


def _stab_forces(model, u, v, x, omega=None):
    n = model.n
    ms = model.init_material()
    if omega is not None:
        ms["omega"][:] = omega
    fv, fh = np.zeros((n, 3)), np.zeros((n, 3))
    equations.deformation_gradient(model.pairs, u, ms["F"])
    equations.stabilisation_forces(model.pairs, model.V, ms["F"], u, x, v, ms["omega"], model.stab, fv, fh,
                                   ms["mu_max"])
    return fv, fh


@pytest.mark.parametrize("case", ["sph-1d-101", "sph-3d-101"])
def test_hourglass_force_vanishes_for_linear_fields(case):
    model = model_for(load_config(case, {"solver.hourglass": 5.0}))
    A = np.zeros((3, 3))
    A[0, 0] = 3e-3
    u = model.lat.X @ A.T + np.array([0.01, 0.0, 0.0])  # an axial shift: the mirror planes admit no lateral one
    fv, fh = _stab_forces(model, u, np.zeros_like(u), u)
    assert np.abs(fh).max() < 1e-9 * model.material.M * model.V[0] / model.dp


def test_hourglass_resists_odd_even_mode_and_conserves_momentum():
    model = model_for(load_config("sph-1d-101", {"solver.hourglass": 1.0, "solver.av_alpha": 0.0}))
    u = np.zeros((model.n, 3))
    u[:, 0] = 1e-4 * (-1.0) ** np.arange(model.n)  # the zero-energy mode of the corrected gradient
    fv, fh = _stab_forces(model, u, np.zeros_like(u), u)
    interior = np.abs(model.lat.X[:, 0]) < 80
    # restoring: the force on each particle opposes its displacement
    assert np.all(fh[interior, 0] * u[interior, 0] < 0)
    assert abs(fh[:, 0].sum()) < 1e-10 * np.abs(fh[:, 0]).sum()


def test_stabilisation_fades_with_damage():
    model = model_for(load_config("sph-1d-101", {"solver.hourglass": 1.0, "solver.av_alpha": 1.0}))
    rng = np.random.default_rng(3)
    u = rng.standard_normal((model.n, 3)) * 1e-4 * np.array([1, 0, 0])
    v = rng.standard_normal((model.n, 3)) * 1e3 * np.array([1, 0, 0])
    X = model.lat.X[:, 0]
    broken = np.abs(X) < 3 * model.dp  # a fully damaged zone
    fv, fh = _stab_forces(model, u, v, u, omega=np.where(broken, 1.0, 0.0))
    assert np.all(fv[broken] == 0) and np.all(fh[broken] == 0)
    # a pair across the zone still interacts only if both ends are intact: compare with the zone's pairs removed
    assert np.abs(fh[~broken]).max() > 0 and np.abs(fv[~broken]).max() > 0


def test_artificial_viscosity_dissipates_only():
    cfg = load_config("sph-1d-201", {"material.model": "elastic", "solver.av_alpha": 1.0, "solver.av_beta": 1.0,
                                     "solver.hourglass": 0.0})
    res, _ = simulate(cfg)
    dv = res.history["dissipated_viscosity"]
    assert dv[-1] > 0
    assert np.all(np.diff(dv) >= -1e-9 * dv[-1])  # non-decreasing: it only takes energy out
    assert res.summary["energy_error"] < 0.01
    assert np.all(res.history["stabilisation_work"] == 0)


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_xsph_moves_positions_only():
    """F comes from the velocities (eq. 3-10): strain, stress and damage are unchanged by XSPH, which changes the
    positions only (here they feed nothing else: no viscosity).

    Unchanged to round-off, not to the bit: without XSPH the stabilisation loop is a compiled variant of its own
    (it reads the positions from the neighbour record, x = u), whose sums LLVM orders its own way; the two runs
    differed by 2e-13 of the largest stress when that variant came in. Any real coupling of XSPH into F is orders
    of magnitude above the 1e-11 allowed here (XSPH moves the displayed displacement by O(1) below)."""
    base = {"solver.av_alpha": 0.0, "solver.hourglass": 1.0}
    r0, m0 = simulate(load_config("sph-1d-201", {**base, "solver.xsph": 0.0}))
    r1, m1 = simulate(load_config("sph-1d-201", {**base, "solver.xsph": 0.5}))
    for key in ("sigma", "omega"):
        a, b = r0.report[key], r1.report[key]
        assert np.abs(a - b).max() <= 1e-11 * max(np.abs(a).max(), 1.0), key
    # what it changes is the displayed displacement (positions)
    assert not np.allclose(r0.report["u"], r1.report["u"])


def test_defaults_energy_ledger_in_softening_run():
    res, _ = simulate(load_config("sph-1d-201"))
    h = res.history
    assert res.summary["energy_error"] < 0.01
    for k in ("dissipated_damage", "dissipated_viscosity", "stabilisation_work"):
        assert h[k][-1] > 0, k
    assert res.summary["dissipated_numerical"] == pytest.approx(
        res.summary["dissipated_viscosity"] + res.summary["stabilisation_work"])


SOFTENING_1D = ["sph-1d-101", "sph-1d-151", "sph-1d-201", "exp2-1d-lam1.25", "exp2-1d-lam2.25", "exp2-1d-lam3.25",
                "exp3-1d-101", "exp3-1d-151", "exp3-1d-201"]


@pytest.mark.parametrize("case", SOFTENING_1D)
def test_sph_damage_does_not_localise_in_one_particle(case):
    cfg = load_config(case)
    res, _ = simulate(cfg)
    s = res.summary
    bar = Bar.from_config(cfg)
    assert s["count_full"] >= 3, s["count_full"]
    # a nonlocal zone dissipates energy, so the opening is below the local solution's 4v(t - L/c_e)
    assert 0 < s["crack_opening"] < bar.opening(cfg.output.report_time * bar.t_star)
    # numerical dissipation well below the damage dissipation (issue bar: 20 %)
    assert s["dissipated_numerical"] < 0.2 * s["dissipated_damage"]


@pytest.mark.slow
@pytest.mark.parametrize("case", ["sph-3d-101", "sph-3d-151", "sph-3d-201"])
def test_sph_3d_damage_does_not_localise(case):
    res, _ = simulate(load_config(case, {"output.vtk": False}))
    s = res.summary
    assert s["count_full"] >= 3
    assert s["dissipated_numerical"] < 0.2 * s["dissipated_damage"]
    assert s["energy_error"] < 0.01


@pytest.mark.slow
def test_long_run_3d_elastic_no_hourglass_growth():
    """201 x 11 x 11, defaults, to 10 L/c_e: the particle-scale energy stays below 1 % of the total."""
    from sph_diagnostics import particle_scale_energy  # a helper of the tests (tests/sph_diagnostics.py)

    times = [float(t) for t in range(1, 11)]
    cfg = load_config("sph-3d-201", {"material.model": "elastic", "output.end_time": 10.0, "output.times": times,
                                     "output.report_time": 1.0, "output.vtk": False})
    sim = start(cfg)
    model = sim.model
    ratios = []

    class Scale:
        """Observer: the particle-scale energy against the total at each output time."""

        name = "particle scale"

        def observe(self, integ, state, ev: Event):
            if ev.output is None:
                return
            v = 0.5 * (state.v + state.v_half)
            total = model.stored_energy(state.material) + 0.5 * float(np.sum(model.mass[:, None] * v * v * model.free))
            ratios.append(particle_scale_energy(model, v) / total)

    out = integrate.run(sim.integ, sim.state, sim.problem.schedule, [Scale()])
    assert out.status == "complete"
    print("particle-scale energy / total at t = 1..10 L/c_e:", ", ".join(f"{r:.2e}" for r in ratios))
    assert max(ratios) < 0.01
    assert ratios[-1] <= ratios[0]  # no growth
    free = model.lat.kind == FREE
    assert np.isfinite(sim.state.material["sig"][free]).all()
