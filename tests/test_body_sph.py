"""Issue 30: SPH on a body (a gmsh shape), boundary conditions as data, plane stress and strain, probes.

Small rectangles (coarse lattices) so that each run takes a second or two; the physics checks are quasi-static
elastic states reached by a smooth displacement ramp much slower than the body's first mode."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tlsph.body import shapes
from tlsph.config import make_config
from tlsph.driver import runner
from tlsph.errors import InputError, InputErrors
from tlsph.io.folder import load_result
from tlsph.physics import damage
from tlsph.physics.elasticity import elastic_constants
from tlsph.physics.materials import Elastic, NO_DRIVE, point_state, update_tensor
from tlsph.problem.bodies import History
from tlsph.problem.build import build
from tlsph.physics.materials import plane_stress_strain
from tlsph.time.integrate import Boundary, CentralDifference, Prescribed

E, NU, RHO = 70800.0, 0.125, 1.55e-9
W, H = 40.0, 20.0  # the rectangle [mm]
U = 0.01  # the pull [mm]
RAMP = 1e-4  # [s]: about 17 transit times of the 40 mm


def _cfg(plane="stress", bcs=None, probes=None, dp=2.0, end=RAMP, **body):
    bcs = bcs if bcs is not None else [
        {"region": "left", "components": ["x"], "fixed": True},
        {"region": "right", "components": ["x"], "displacement": U, "duration": RAMP}]
    probes = probes if probes is not None else [
        {"name": "F", "kind": "reaction", "region": "right"},
        {"name": "F_left", "kind": "reaction", "region": "left"},
        {"name": "u", "kind": "displacement", "region": "right"},
        {"name": "load", "kind": "load_curve", "force": "F", "displacement": "u", "component": "x"}]
    return make_config({
        "case": "rect", "body": {"kind": "shape", "shape": "rectangle", "dp": dp, "plane": plane,
                                 "parameters": {"width": W, "height": H, "size": 4.0}, **body},
        "material": {"model": "elastic", "young": E, "poisson": NU, "density": RHO},
        "solver": {"lambda": 1.3}, "bc": bcs, "probe": probes,
        "output": {"times": [end], "report_time": end, "end_time": end, "history_stride": 10}})


@pytest.fixture(scope="module")
def stress_run():
    return runner.simulate(_cfg("stress"))[0]


def test_a_rectangle_in_tension_has_the_plane_stress_stiffness(stress_run):
    """Uniaxial stress (the lateral faces free, the left layer held in x only): F = E eps A with A = H t and eps
    the pull over W, the distance between the held and the pulled layers (they sit outside the body). SPH is
    softer by an amount of first order in dp (measured: 8.2 %, 4.3 %, 2.3 % at dp = 2, 1, 0.5 mm: as if each grip
    began about 1.6 dp inside the body, where the kernel straddles the rigid layer): checked as within 10 % at
    dp = 2 and falling by more than 1.6 to within 5 % at dp = 1."""
    s = stress_run.summary
    F, u = stress_run.probes["load"]["force"][-1], stress_run.probes["load"]["displacement"][-1]
    assert u == pytest.approx(U, rel=1e-12)
    expected = E * (U / W) * H * 1.0
    err2 = 1 - F / expected
    assert 0 < err2 < 0.10
    assert s["kinetic"] < 0.01 * s["external_work"]
    # equilibrium: the held layer pulls back as hard as the pulled one pulls
    assert stress_run.probes["F_left"]["value"][-1][0] == pytest.approx(-F, rel=0.01)
    fine = runner.simulate(_cfg("stress", dp=1.0))[0]
    err1 = 1 - fine.probes["load"]["force"][-1] / expected
    assert 0 < err1 < 0.05 and err1 < err2 / 1.6


def test_plane_strain_is_stiffer_by_one_over_one_minus_nu_squared(stress_run):
    """Lateral faces free: plane strain gives sigma_xx = E/(1 - nu^2) eps, plane stress E eps."""
    strain = runner.simulate(_cfg("strain"))[0]
    ratio = strain.probes["load"]["force"][-1] / stress_run.probes["load"]["force"][-1]
    assert ratio == pytest.approx(1.0 / (1.0 - NU**2), rel=0.005)


def test_thickness_scales_forces_and_energies(stress_run):
    thick = runner.simulate(_cfg("stress", thickness=4.0))[0]
    assert thick.probes["F"]["value"][-1][0] == pytest.approx(4.0 * stress_run.probes["F"]["value"][-1][0],
                                                              rel=1e-12)
    assert thick.summary["external_work"] == pytest.approx(4.0 * stress_run.summary["external_work"], rel=1e-12)


def test_probes_are_written_and_read_back(stress_run, tmp_path):
    res = runner.run(_cfg("stress"), out=tmp_path / "rect")
    back = load_result(tmp_path / "rect")
    assert set(back.probes) == {"F", "F_left", "u", "load"}
    np.testing.assert_array_equal(back.probes["F"]["value"], res.probes["F"]["value"])
    assert back.probes["F"]["unit"] == "N" and back.probes["u"]["unit"] == "mm"
    assert back.probes["load"]["of"] == ["F", "u"]
    assert back.summary["probe_load"] == [pytest.approx(U), pytest.approx(res.probes["load"]["force"][-1])]
    assert back.config.hash == res.config.hash


# -- the boundary's time functions ---------------------------------------------------------------------------------


def test_the_smooth_history_and_a_table():
    h = History("smooth", 2.0)
    assert h(0.0) == 0.0 and h(2.0) == 1.0 and h(5.0) == 1.0
    assert h(1.0) == pytest.approx(0.5)
    # zero slope at both ends: f'(t) = (1 - cos(2 pi t/T)) / T
    assert (h(1e-4) - h(0.0)) / 1e-4 < 1e-6
    t = History("table", table=((0.0, 0.0), (1.0, 2.0), (3.0, 2.0)))
    assert t(0.5) == 1.0 and t(2.0) == 2.0 and t(10.0) == 2.0
    assert History("step")(0.0) == 0.0 and History("step")(1e-30) == 1.0


class _Spring:
    """One point of unit mass on a spring of stiffness k (x only): a model the boundary groups drive."""

    channels = ("stress",)
    n = 2

    def __init__(self, k=1.0):
        self.k = k
        self.mass = np.ones(2)

    def init_material(self):
        return {}

    def stable_dt(self, ms):
        return 0.1

    def forces(self, ms, u, v, x, t, dt, f, timer=None):
        f[0][:] = 0.0
        f[0][0, 0] = -self.k * (u[0, 0] - u[1, 0])
        f[0][1, 0] = -f[0][0, 0]

    def stored_energy(self, ms):
        return 0.0

    def stress_work(self, ms):
        return 0.0

    def costs(self):
        return {}


def test_a_prescribed_displacement_is_met_at_every_step():
    """v^{n+1/2} = (u(t^{n+1}) - u(t^n)) / dt: the drift puts the DOF at U f(t^{n+1}) to round-off, for any step
    sequence."""
    m = _Spring()
    free = np.zeros((2, 3))
    free[0, 0] = 1.0
    hist = History("smooth", 1.0)
    g = Prescribed(np.array([1]), np.array([0]), "displacement", 0.3, hist)
    bc = Boundary(free, np.zeros((2, 3)), 0.0, (g,))
    integ = CentralDifference(m, bc, 1.0)
    st = integ.init()
    rng = np.random.default_rng(1)
    for _ in range(40):
        st = integ.step(st, float(rng.uniform(0.01, 0.05)))
        assert st.u[1, 0] == pytest.approx(0.3 * hist(st.t), abs=1e-15)
    assert np.all(bc.velocity == 0.0)  # the boundary's own array is left as it was


def test_a_prescribed_velocity_follows_its_history_at_mid_step():
    m = _Spring()
    free = np.zeros((2, 3))
    free[0, 0] = 1.0
    hist = History("table", table=((0.0, 0.0), (1.0, 1.0)))
    g = Prescribed(np.array([1]), np.array([0]), "velocity", 2.0, hist)
    integ = CentralDifference(m, Boundary(free, np.zeros((2, 3)), 0.0, (g,)), 1.0)
    st = integ.init()
    t0 = st.t
    integ.kick(st, 0.1)
    assert st.v_half[1, 0] == pytest.approx(2.0 * hist(t0 + 0.05))


# -- plane stress -----------------------------------------------------------------------------------------------------


def test_plane_stress_leaves_no_out_of_plane_stress_elastic_and_damaged():
    """eps_zz = -nu/(1 - nu) (eps_xx + eps_yy) makes sigma_zz vanish, with or without damage (the factor
    (1 - omega) multiplies the whole stress)."""
    lam, mu, M = elastic_constants(E, NU)
    rng = np.random.default_rng(3)
    n = 50
    F = np.tile(np.eye(3), (n, 1, 1))
    F[:, :2, :2] += rng.normal(0, 0.03, (n, 2, 2))
    plane_stress_strain(F, lam / (lam + 2 * mu))
    for law in (damage.NoDamage(), damage.LinearSoftening(0.01, 0.05)):
        st = point_state(n, tensor=True)
        update_tensor(F, NO_DRIVE, st, Elastic(lam, mu), law.params())
        assert np.max(np.abs(st.sig[:, 2, 2])) < 1e-10 * np.max(np.abs(st.sig))
        if law.code:
            assert np.any(st.omega > 0)
    assert F[0, 2, 2] - 1.0 == pytest.approx(-NU / (1 - NU) * (F[0, 0, 0] + F[0, 1, 1] - 2.0), rel=1e-12)


def test_biaxial_compression_in_plane_stress_damages_through_eps_zz():
    """The equivalent strain sees eps_zz: equal biaxial compression eps_xx = eps_yy = -e gives eps_zz =
    2 nu/(1 - nu) e > 0, the largest principal strain, so the tension-driven law damages a body that no tension
    reaches in its plane (once 2 nu e/(1 - nu) > eps_i). Stated in docs/bodies.md."""
    lam, mu, M = elastic_constants(E, NU)
    eps_i = 0.002
    e = 1.2 * eps_i * (1 - NU) / (2 * NU)  # eps_zz = 1.2 eps_i
    F = np.tile(np.eye(3), (1, 1, 1))
    F[0, 0, 0] = F[0, 1, 1] = 1.0 - e
    plane_stress_strain(F, lam / (lam + 2 * mu))
    assert F[0, 2, 2] - 1.0 == pytest.approx(1.2 * eps_i)
    st = point_state(1, tensor=True)
    update_tensor(F, NO_DRIVE, st, Elastic(lam, mu), damage.LinearSoftening(eps_i, 0.02).params())
    assert st.kappa[0] == pytest.approx(1.2 * eps_i)
    assert st.omega[0] > 0


# -- refusals that need the body -------------------------------------------------------------------------------------


def _error(cfg_or_data):
    with pytest.raises((InputError, InputErrors)) as e:
        build(cfg_or_data if not isinstance(cfg_or_data, dict) else make_config(cfg_or_data))
    errs = e.value.errors if isinstance(e.value, InputErrors) else [e.value]
    return errs


def test_a_condition_on_an_unknown_region_is_refused_naming_the_regions():
    cfg = _cfg(bcs=[{"region": "nowhere", "components": ["x"], "fixed": True}], probes=[])
    (err,) = _error(cfg)
    assert err.key == "bc.0.region" and err.value == "nowhere"
    assert "bottom, left, right, top" in err.allowed


def test_two_conditions_on_one_dof_are_refused_naming_both():
    bcs = [{"region": "right", "components": ["x"], "displacement": U, "duration": RAMP},
           {"region": "right", "components": ["x", "y"], "fixed": True}]
    cfg = _cfg(bcs=bcs, probes=[])
    with pytest.raises(InputError) as e:
        runner.make_model(build(cfg))
    assert e.value.key == "bc.1" and "bc.0" in e.value.allowed and "'x'"[1] in e.value.allowed


def test_a_condition_on_a_symmetry_plane_normal_is_refused():
    bcs = [{"region": "left", "components": ["x"], "fixed": True},
           {"region": "right", "components": ["x"], "displacement": U, "duration": RAMP}]
    cfg = _cfg(bcs=bcs, probes=[], symmetry=["x = 0"])
    (err,) = _error(cfg)
    assert err.key == "bc.0.components" and "symmetry plane x = 0" in err.allowed


def test_a_region_that_selects_no_particle_is_refused():
    """A cell-particle body whose 'inside' layer along an edge finds no particle within 2h: impossible on a
    mesh; a node region far finer than dp selects its nearest particle, so the empty case is a lattice too
    coarse for the body."""
    cfg = _cfg(dp=50.0)
    with pytest.raises(InputError) as e:
        runner.make_model(build(cfg))
    assert e.value.key == "body.dp"


def test_plane_keys_and_z_components_on_a_2d_body():
    cfg = _cfg(bcs=[{"region": "left", "components": ["z"], "fixed": True}], probes=[])
    (err,) = _error(cfg)
    assert err.key == "bc.0.components" and "'x', 'y'" in err.allowed


def test_the_shape_builds_once_per_problem(monkeypatch):
    calls = []
    real = shapes.build_shape
    monkeypatch.setattr(shapes, "build_shape", lambda *a, **k: calls.append(1) or real(*a, **k))
    p = build(_cfg())
    runner.make_model(p)
    assert len(calls) == 1 and p.derived.n_particles > 0 and p.derived.dimension == 2
    assert math.isnan(p.derived.L) and p.t_c == 1.0


def test_a_complete_body_run_is_reused_and_a_missing_probe_key_is_not(tmp_path):
    cfg = _cfg("stress")
    out = tmp_path / "rect"
    runner.run(cfg, out=out)
    assert runner.reuse_problem(out, cfg) is None
    again = runner.run_cached(cfg, out=out)
    assert again.reused and set(again.probes) == {"F", "F_left", "u", "load"}
    s = json.loads((out / "summary.json").read_text())
    del s["probe_load"]
    (out / "summary.json").write_text(json.dumps(s))
    assert runner.reuse_problem(out, cfg) == "summary.json lacks probe_load"


def test_view_and_compare_of_bodies(tmp_path, capsys):
    """`tlsph view` of a body draws it to scale with a colour bar and its load curve; `tlsph compare` overlays
    the load curves of bodies and refuses to mix a bar's run with them."""
    from clihelp import error_lines, run_cli
    from PIL import Image

    runner.run(_cfg("stress"), out=tmp_path / "a")
    runner.run(_cfg("strain"), out=tmp_path / "b")
    rc, out, err = run_cli(capsys, "view", tmp_path / "a", "--field", "syy")
    assert rc == 0 and (tmp_path / "a" / "view-syy.png").is_file()
    with Image.open(tmp_path / "a" / "view-syy.png") as im:
        assert im.size[0] > 1000
    rc, out, err = run_cli(capsys, "view", tmp_path / "a", "--field", "nosuch")
    assert rc == 2 and "a body's fields are omega, u, ux, uy, sxx, syy, sxy, mises" in error_lines(err)[0]
    rc, out, err = run_cli(capsys, "compare", tmp_path / "a", tmp_path / "b", "--out", tmp_path / "c.png")
    assert rc == 0 and (tmp_path / "c.png").is_file()
    runner.run("fe-101", out=tmp_path / "bar")
    rc, out, err = run_cli(capsys, "compare", tmp_path / "a", tmp_path / "bar", "--out", tmp_path / "d.png")
    assert rc == 2 and "compare bars with bars" in error_lines(err)[0]


def test_the_bar_as_a_body():
    """The bar's lattice and FE mesh as bodies: the regions are the lattice's kinds, the planes its long faces."""
    from tlsph.body.geometry import DRIVEN_LEFT, bar_body, bar_lattice, bar_mesh, bar_mesh_body

    lat = bar_lattice(200.0, 51, 3, 5, 3)
    b = bar_body(lat)
    assert b.n == lat.n and b.measure() == pytest.approx(lat.n * lat.volume)
    assert sorted(b.regions) == ["free", "left_driven", "right_driven"]
    np.testing.assert_array_equal(b.node_sets["left_driven"], np.flatnonzero(lat.kind == DRIVEN_LEFT))
    assert sum(len(v) for v in b.node_sets.values()) == lat.n
    assert {(p.axis, p.offset) for p in b.symmetry} == {(1, -lat.half_width), (1, lat.half_width),
                                                        (2, -lat.half_width), (2, lat.half_width)}
    assert len(bar_body(lat, "lower").symmetry) == 2 and bar_body(lat, "none").symmetry == ()
    m = bar_mesh_body(bar_mesh(200.0, 10))
    assert m.cell_type == "line" and m.measure() == pytest.approx(200.0)
    assert m.node_sets["right_driven"].tolist() == [10] and len(m.node_sets["free"]) == 9


# -- the review's findings, each refused or kept right --------------------------------------------------------------


def test_a_symmetry_plane_that_cuts_the_body_is_refused():
    (err,) = _error(_cfg(probes=[], bcs=[{"region": "right", "components": ["x"], "fixed": True}],
                         symmetry=["x = 30"]))
    assert err.key == "body.symmetry" and "cuts the body" in err.allowed


def test_a_reaction_probe_without_a_prescribed_dof_is_refused_before_the_folder(tmp_path, capsys):
    from clihelp import error_lines, run_cli

    cfg = _cfg(probes=[{"name": "F", "kind": "reaction", "region": "top"}])
    (tmp_path / "b.toml").write_text(cfg.to_toml().replace('case = "rect"', 'case = "b"'))
    rc, out, err = run_cli(capsys, "run", tmp_path / "b.toml", "--out", tmp_path / "out")
    assert rc == 2 and error_lines(err)[0].startswith("tlsph: error: probe.0.region = 'top': has no prescribed DOF")
    assert not (tmp_path / "out").exists()


def test_cell_particles_default_to_inside_layers_and_refuse_outside_ones():
    bcs = [{"region": "left", "components": ["x"], "fixed": True},
           {"region": "right", "components": ["x"], "displacement": U, "duration": RAMP}]
    data = _cfg(bcs=bcs, probes=[]).as_dict()
    data["body"].update(particles="cells", dp=None)
    data["solver"] = {"h": 3.0}
    p = build(make_config(data))
    assert [c.layer for c in p.body.conditions] == ["inside", "inside"]
    data["bc"][0]["layer"] = "outside"
    (err,) = _error(make_config(data))
    assert err.key == "bc.0.layer" and "body.particles = 'lattice'" in err.allowed


def test_a_displacement_table_must_start_at_zero():
    bcs = [{"region": "right", "components": ["x"], "displacement": U, "history": "table",
            "table": [[0.0, 1.0], [1e-4, 1.0]]}]
    with pytest.raises(InputErrors) as e:
        _cfg(bcs=bcs, probes=[])
    assert [x.key for x in e.value.errors] == ["bc.0.table"]


def test_a_changed_mesh_file_is_refused_and_its_digest_is_hashed(tmp_path):
    from tlsph.body import mesh
    from tlsph.config import load_config

    mesh.write_mesh(shapes.rectangle(W, H, 4.0), tmp_path / "m.msh")
    text = _cfg(probes=[]).to_toml().replace('case = "rect"\n', "")
    text = text.replace('kind = "shape"', 'kind = "mesh"\nfile = "m.msh"').replace('shape = "rectangle"\n', "")
    text = text.split("[body.parameters]")[0] + "\n[[bc]]" + text.split("[[bc]]", 1)[1]
    (tmp_path / "b.toml").write_text(text)
    cfg = load_config(tmp_path / "b.toml")
    assert cfg.body.file == str((tmp_path / "m.msh").resolve()) and len(cfg.body.file_sha256) == 64
    build(cfg)  # the same file: fine
    mesh.write_mesh(shapes.rectangle(W, H, 2.0), tmp_path / "m.msh")
    (err,) = _error(cfg)
    assert err.key == "body.file" and "has changed since its config was read" in err.allowed
    assert load_config(tmp_path / "b.toml").hash != cfg.hash


def test_a_body_run_resumed_from_its_checkpoint_is_identical(tmp_path, capsys):
    """Run to the ramp's end with checkpoints, extend it with --resume to twice that: the probes and the history
    equal those of the uninterrupted run to the bit, but for the kicked quantities of the first session's last
    row (kinetic energy, momentum, impulse, balance error at t = RAMP): a run's end row is kicked with its last
    step's dt, not with the next step's (time.integrate._loop; the bar's runs extended so do the same)."""
    from clihelp import run_cli

    full = _cfg(end=2 * RAMP)
    data = full.as_dict()
    data["output"].update(times=[RAMP, 2 * RAMP], report_time=2 * RAMP, end_time=2 * RAMP)
    ref = runner.simulate(make_config(data))[0]
    data["output"].update(times=[RAMP], report_time=RAMP, end_time=RAMP, checkpoint_steps=50)
    (tmp_path / "b.toml").write_text(make_config(data).to_toml().replace('case = "rect"', 'case = "b"'))
    out = tmp_path / "out"
    assert run_cli(capsys, "run", tmp_path / "b.toml", "--out", out, "--quiet")[0] == 0
    rc, o, err = run_cli(capsys, "run", tmp_path / "b.toml", "--out", out, "--resume", "--quiet",
                         "--set", f"output.end_time={2 * RAMP}", "--set", f"output.times=[{RAMP}, {2 * RAMP}]",
                         "--set", f"output.report_time={2 * RAMP}")
    assert rc == 0, err
    back = load_result(out)
    for name in ref.probes:
        for k in ("time", "value", "force", "displacement"):
            if k in ref.probes[name]:
                np.testing.assert_array_equal(back.probes[name][k], ref.probes[name][k])
    end_row = np.flatnonzero(ref.history["time"] == RAMP)
    assert len(end_row) == 1
    kicked = ("kinetic", "momentum", "impulse", "balance_error")
    for k in ref.history:
        a, b = back.history[k], ref.history[k]
        if k in kicked:
            a, b = np.delete(a, end_row), np.delete(b, end_row)
        np.testing.assert_array_equal(a, b)


def test_a_line_probe_and_the_damaged_area(tmp_path):
    """A line probe samples its field at the output times at the particle nearest each sample point (here sigma_xx
    across the pulled rectangle: uniform, about E eps); the damaged area of an elastic run is zero, and of a
    damaged one the particle areas above each threshold (omega > 0.5 holds omega > 0.99)."""
    probes = [{"name": "F", "kind": "reaction", "region": "right"},
              {"name": "mid", "kind": "line", "start": [W / 2, 1.0], "end": [W / 2, H - 1.0], "points": 7,
               "field": "sxx"},
              {"name": "cracked", "kind": "damaged_area"}]
    runner.run(_cfg("stress", probes=probes), out=tmp_path / "r")
    res = load_result(tmp_path / "r")  # (as written to result.h5 and read back)
    line = res.probes["mid"]
    assert line["field"] == "sxx" and line["points"].shape == (7, 3)
    assert line["value"].shape == (1, 7) and line["unit"] == "MPa" and line["s"][-1] == pytest.approx(H - 2.0)
    assert line["value"][-1] == pytest.approx(np.full(7, E * U / W), rel=0.1)
    assert np.all(res.probes["cracked"]["value"] == 0.0) and res.probes["cracked"]["unit"] == "mm^2"
    data = _cfg("stress", probes=probes).as_dict()
    data["material"] = {"model": "damage-linear", "young": E, "poisson": NU, "density": RHO, "eps_i": 1e-4,
                        "eps_f": 3e-4}
    dam = runner.simulate(make_config(data))[0]
    area = dam.probes["cracked"]["value"][-1]
    assert area[0] >= area[1] and area[0] > 0
    assert "probe_mid" not in dam.summary and dam.summary["probe_cracked"] == pytest.approx(list(area))


@pytest.mark.parametrize("angle", [90.0, 60.0, 30.0])
def test_band_widths_are_measured_normal_to_the_band(angle):
    """A straight band of damage 6 mm wide at 90, 60 and 30 degrees to a horizontal segment, on a 1 mm lattice:
    the segment sees 6 / sin(angle); the fitted tangent gives the angle and the normal width back within a
    spacing's fraction; the integral width (damaged area over the band's length) is the band's width too."""
    from tlsph.problem.measures import band_widths

    dp = 1.0
    g = np.arange(0.5, 100.0, dp)
    X = np.array([(x, y, 0.0) for x in g for y in g])
    V = np.full(len(X), dp * dp)
    th = np.radians(angle)
    n = np.array([-np.sin(th), np.cos(th)])
    om = np.where(np.abs((X[:, :2] - [50.0, 50.0]) @ n) < 3.0, 1.0, 0.0)
    a, b = np.array([0.5, 50.5]), np.array([99.5, 50.5])
    P = a + np.linspace(0, 1, 400)[:, None] * (b - a)
    idx = [int(np.argmin(np.sum((X[:, :2] - q) ** 2, axis=1))) for q in P]
    r = band_widths(np.linalg.norm(P - a, axis=1), om[idx], a, (b - a) / 99.0, X, V, om, dp)
    assert r["angle"] == pytest.approx(angle, abs=0.5)
    assert r["width_half"] == pytest.approx(6.0, abs=0.5 * dp)
    assert r["width_half_segment"] == pytest.approx(6.0 / np.sin(th), abs=dp / np.sin(th))
    assert r["width_integral"] == pytest.approx(6.0, rel=0.05)
    none = band_widths(np.arange(5.0), np.zeros(5), a, (b - a) / 99.0, X, V, np.zeros(len(X)), dp)
    assert none["width_half"] == 0.0 and none["angle"] == 90.0


def test_the_integral_width_is_measured_where_the_segment_crosses_the_band():
    """A horizontal band 6 mm wide (y = 47..53 mm) on a 1 mm lattice, crossed by a vertical segment at x = 50 mm: its
    integral width is 6 mm; a damaged block of 30 x 30 mm far from the crossing (a clamp's corner) and a band that
    ends 10 mm past the segment (a crack's tip) leave it at 6 mm, where the whole body's damaged area over the band's
    length would read 6 + 900 / 100 = 15 mm and 6 mm; the band's length takes every damaged particle."""
    from tlsph.problem.measures import band_widths

    dp = 1.0
    g = np.arange(0.5, 100.0, dp)
    X = np.array([(x, y, 0.0) for x in g for y in g])
    V = np.full(len(X), dp * dp)
    band = np.abs(X[:, 1] - 50.0) < 3.0
    blob = (X[:, 0] > 70.0) & (X[:, 1] < 30.0)
    a, b = np.array([50.5, 0.5]), np.array([50.5, 99.5])
    P = a + np.linspace(0, 1, 400)[:, None] * (b - a)
    idx = [int(np.argmin(np.sum((X[:, :2] - q) ** 2, axis=1))) for q in P]

    def widths(om):
        return band_widths(np.linalg.norm(P - a, axis=1), om[idx], a, (b - a) / 99.0, X, V, om, dp)

    alone = widths(np.where(band, 1.0, 0.0))
    assert alone["width_integral"] == pytest.approx(6.0, rel=0.02)
    with_blob = widths(np.where(band | blob, 1.0, 0.0))
    assert with_blob["width_integral"] == pytest.approx(alone["width_integral"], rel=1e-12)
    assert with_blob["angle"] == pytest.approx(90.0, abs=0.5)
    assert with_blob["length"] == pytest.approx(100.0, abs=dp)
    tip = widths(np.where(band & (X[:, 0] < 60.0), 1.0, 0.0))
    assert tip["width_integral"] == pytest.approx(6.0, rel=0.02)
    assert tip["length"] == pytest.approx(60.0, abs=dp)


def test_a_band_width_probe_is_written_with_its_units(tmp_path):
    probes = [{"name": "F", "kind": "reaction", "region": "right"},
              {"name": "band", "kind": "band_width", "start": [1.0, H / 2], "end": [W - 1.0, H / 2], "points": 80}]
    data = _cfg("stress", probes=probes).as_dict()
    data["material"] = {"model": "damage-linear", "young": E, "poisson": NU, "density": RHO, "eps_i": 1e-4,
                        "eps_f": 3e-4}
    runner.run(make_config(data), out=tmp_path / "r")
    back = load_result(tmp_path / "r")
    cols = back.probes["band"]["columns"]
    assert set(cols) == {"width_half", "width_half_segment", "angle", "length", "width_integral"}
    assert cols["angle"][1] == "deg" and cols["width_half"][1] == "mm"
    # (a pulled rectangle damages all over, not in a band: the segment sees damage above half its peak along its
    # whole length; the "band" of all the particles is the rectangle, along x, so the normal width is ~0)
    w, seg, ang = cols["width_half"][0][-1], cols["width_half_segment"][0][-1], cols["angle"][0][-1]
    assert seg > 0 and 0 <= ang <= 90 and w == pytest.approx(seg * np.sin(np.radians(ang)), abs=1e-12)
    assert back.summary["probe_band"] == pytest.approx(w)


def test_a_spacing_that_leaves_a_particle_without_a_spanning_support_is_refused(tmp_path):
    """The L panel at dp = 25 mm: a layer particle at the strip's end has two neighbours on a line, so its kernel
    correction is singular; refused naming solver.h and the particle, before the folder is made (not numpy's
    bare "Singular matrix")."""
    from tlsph.config import load_config

    cfg = load_config("lpanel-sph-elastic", {"body.dp": 25.0})
    with pytest.raises(InputError) as e:
        runner.run(cfg, out=tmp_path / "run")
    assert e.value.key == "solver.h" and "singular kernel correction" in str(e.value)
    assert "particle" in str(e.value.value)
    assert not (tmp_path / "run").exists()


def _cells_cfg(size=8.0):
    return make_config({
        "case": "rect-cells", "body": {"kind": "shape", "shape": "rectangle", "particles": "cells",
                                       "parameters": {"width": 40.0, "height": 20.0, "size": size}},
        "material": {"model": "elastic", "young": E, "poisson": NU, "density": RHO}, "solver": {"h": 1.5 * size},
        "bc": [{"region": "left", "components": ["x"], "fixed": True}],
        "output": {"times": [1e-6], "report_time": 1e-6, "end_time": 1e-6, "vtk": False}})


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_a_body_of_cell_particles_runs_through_the_runner(tmp_path):
    """Cell particles have no dp, so no lambda: the memory check estimates h over the cells' mean spacing (it
    crashed on lambda = NaN before) and the run completes."""
    res = runner.run(_cells_cfg(), out=tmp_path / "run")
    assert res.summary["status"] == "complete" and res.summary["particles"] == "cells"


def test_the_memory_estimate_of_cell_particles_covers_their_table():
    """The per-entry geometry table of cell particles (unequal volumes) is counted: the estimate of the model's
    arrays is at least the peak that tracemalloc measures while the model is built."""
    import tracemalloc

    cfg = _cells_cfg(2.0)
    p = build(cfg)
    runner.body_model(cfg, p)  # compiled before the measurement
    tracemalloc.start()
    runner.body_model(cfg, p)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    need = runner.memory_needs(cfg, p.derived)
    model = sum(need[k][0] for k in ("neighbour list", "neighbour table", "particles"))
    assert model >= peak
    assert "body" in need["neighbour table"][1] or "mesh" in need["neighbour table"][1]
