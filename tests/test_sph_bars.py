"""SPH part 2: 2D and 3D lattices, symmetry planes by images, the 3D and 2D elastic bars."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tlsph.body.geometry import FREE, bar_lattice, symmetry_images
from tlsph.config import load_config
from tlsph.driver.runner import simulate
from tlsph.problem import measures as ms
from tlsph.problem.analytic import Bar
from tlsph.sph.neighbours import build

from test_sph_core import OFF, STABILISATION, deformation_gradient

small = st.floats(-1e-2, 1e-2, allow_nan=False)


@settings(max_examples=10, deadline=None)
@given(A=st.lists(small, min_size=9, max_size=9), dim=st.sampled_from([2, 3]),
       kind=st.sampled_from(["cubic", "wendland"]), lam=st.sampled_from([1.3, 2.0]))
def test_patch_free_block_random_linear_field(A, dim, kind, lam):
    A = np.array(A).reshape(3, 3)
    A[dim:, :] = 0
    A[:, dim:] = 0
    lat = bar_lattice(16.0, 8, dim, 6, n_layers=0)
    nb = build(lat, lam * lat.dp, kind, planes="none")
    u = lat.X @ A.T + np.array([0.1, -0.2, 0.3]) * (np.arange(3) < dim)
    F = deformation_gradient(lat, nb, u)
    assert np.abs(F - (np.eye(3) + A)).max() < 1e-10


@settings(max_examples=10, deadline=None)
@given(d=st.lists(small, min_size=3, max_size=3), dim=st.sampled_from([2, 3]), lam=st.sampled_from([1.3, 2.5]))
def test_patch_with_symmetry_images_diagonal_field(d, dim, lam):
    """Mirror images across y = -a (and z = -a) reproduce F = I + D for a diagonal D, u = D (X - X_plane).

    A linear lateral field is mirror-consistent about one plane per axis only (it cannot be odd about both
    y = -a and y = +a), so the two-sided planes of the bar are checked with the axial component alone below.
    """
    D = np.diag(d)
    D[dim:, dim:] = 0
    lat = bar_lattice(16.0, 8, dim, 6, n_layers=0)
    nb = build(lat, lam * lat.dp, "cubic", planes="lower")
    assert nb.n_ghost > 0
    X0 = np.array([0.0, -lat.half_width, -lat.half_width if dim == 3 else 0.0])
    F = deformation_gradient(lat, nb, (lat.X - X0) @ D.T)
    assert np.abs(F - (np.eye(3) + D)).max() < 1e-10


@pytest.mark.parametrize("lam", [1.3, 3.25])
def test_patch_bar_all_planes_axial_field(lam):
    # lambda 3.25 on 6 particles across: the support reaches past the opposite face (images of images)
    lat = bar_lattice(20.0, 10, 3, 6, n_layers=3)
    nb = build(lat, lam * lat.dp, "cubic", planes="all")
    a = 4e-3
    u = np.zeros((lat.n, 3))
    u[:, 0] = a * lat.X[:, 0]
    F = deformation_gradient(lat, nb, u)
    expect = np.eye(3)
    expect[0, 0] += a
    assert np.abs(F - expect).max() < 1e-10


def test_images_are_mirrors_and_counted():
    lat = bar_lattice(20.0, 10, 3, 5, n_layers=2)
    Xg, src, sign = symmetry_images(lat, 2 * 1.3 * lat.dp, "all")
    a = lat.half_width
    # each image is at the mirror (or translated mirror) of its source, outside the section
    assert np.all((np.abs(Xg[:, 1]) > a) | (np.abs(Xg[:, 2]) > a))
    refl_y = sign[:, 1] < 0
    assert np.allclose(np.abs(Xg[refl_y, 1] + lat.X[src[refl_y], 1]), 2 * a)
    assert np.allclose(Xg[:, 0], lat.X[src, 0])


@pytest.fixture(scope="module", params=list(STABILISATION))
def bar3d(request):
    cfg = load_config("sph-3d-201", {"material.model": "elastic", "output.vtk": False,
                                     **STABILISATION[request.param]})
    res, sim = simulate(cfg)
    return request.param, cfg, res, sim


def test_3d_elastic_bar_error_energy(bar3d):
    stab, cfg, res, sim = bar3d
    assert sim.model.counts["n_free"] == 24321
    p = res.report
    err = ms.rel_l2(p["u"], Bar.from_config(cfg).fields(p["x"], p.time)[0])
    print(f"3D 201x11x11 elastic, {stab}: L2(u) = {err:.4f}, energy_error = {res.summary['energy_error']:.2e}")
    assert err < 0.02
    assert res.summary["energy_error"] < 0.01


def test_3d_lateral_stress_is_nu_over_one_minus_nu_axial(bar3d):
    _, cfg, res, sim = bar3d
    model, sig = sim.model, sim.state.material["sig"]
    p = res.report
    bar = Bar.from_config(cfg)
    fronts = bar.breakpoints(p.time, softening=False)
    far = np.all(np.abs(p["x"][:, None] - fronts[None, :]) > 2 * model.h, axis=1)
    loaded = np.abs(p["sigma"]) > 0.1 * bar.M * bar.v / bar.c
    mask = far & loaded
    assert mask.sum() > 100
    nu = cfg.material.poisson
    assert np.abs(p["sigma_lat"][mask] / p["sigma"][mask] / (nu / (1 - nu)) - 1).max() < 0.01
    # uniaxial strain: every particle of a cross-section moves alike (images on all four long faces)
    free = model.lat.kind == FREE
    assert np.allclose(sig[free, 1, 1], sig[free, 2, 2], rtol=1e-9, atol=1e-9)


def test_1d_and_3d_elastic_agree(bar3d):
    stab, cfg, res, _ = bar3d
    cfg1 = load_config("sph-1d-201", {"material.model": "elastic", **STABILISATION[stab]})
    r1, _ = simulate(cfg1)
    diff = ms.rel_l2(res.report["u"], r1.report["u"])
    print(f"1D vs 3D elastic ({stab}): relative L2 of the difference of u = {diff:.2e}")
    assert diff < 0.01


@pytest.mark.parametrize("stab", STABILISATION)
def test_2d_elastic_bar(stab):
    cfg = load_config("sph-2d-201", {"material.model": "elastic", "output.vtk": False, **STABILISATION[stab]})
    res, sim = simulate(cfg)
    assert sim.model.counts["n_free"] == 201 * 11
    p = res.report
    err = ms.rel_l2(p["u"], Bar.from_config(cfg).fields(p["x"], p.time)[0])
    assert err < 0.02
    assert res.summary["energy_error"] < 0.01


def test_lateral_motion_free_bar_contracts():
    """A free-surface 3D bar (no planes, lateral motion free) is not in uniaxial strain: it contracts laterally."""
    cfg = load_config("sph-3d-101", {"material.model": "elastic", "geometry.symmetry_planes": "none",
                                     "geometry.lateral_motion": "free", "output.vtk": False, **OFF,
                                     "output.end_time": 1.0, "output.times": [0.5, 1.0], "output.report_time": 1.0})
    res, sim = simulate(cfg)
    assert res.summary["status"] == "complete"
    assert sim.model.nb.n_ghost == 0
    free = sim.model.lat.kind == FREE
    assert np.abs(sim.state.material["eps"][free, 1, 1]).max() > 1e-4  # Poisson contraction under the incoming tension waves


@pytest.mark.slow
def test_3d_lambda_325_run_completes():
    """The paper's largest run, 24321 particles at lambda 3.25 (about 3e7 neighbour pairs)."""
    res, _ = simulate(load_config("exp2-3d-lam3.25", {"output.vtk": False}))
    s = res.summary
    print(f"exp2-3d-lam3.25: {s['wall_s']:.0f} s, {s['steps']} steps, {s['n_pairs']} pairs")
    assert s["status"] == "complete"
    assert s["n_free"] == 24321
    assert s["energy_error"] < 0.01
    assert s["count_full"] >= 3
