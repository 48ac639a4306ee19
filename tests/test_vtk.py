"""The ParaView file (tlsph.io.vtk): VTKHDF temporal PolyData, checked with h5py and with VTK's own reader."""

import h5py
import numpy as np
import pytest

from tlsph.config import derive, load_config
from tlsph.io.vtk import POINT_FIELDS, UNITS, read_vtkhdf, write_vtkhdf
from tlsph.problem.build import build

vtk = pytest.importorskip("vtk")
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

N, TIMES_C = 50, (0.25, 0.5, 1.0)
KEYS = ("X", "u", "v", "eps", "sigma", "omega", "kappa", "U", "dissipated", "kind")


@pytest.fixture(scope="module")
def cfg():
    return load_config("sph-3d-101")


def make_snapshots(cfg, seed=0, moving_reference=False, sizes=None):
    """Random fields, shaped as SPHModel.snapshot makes them, at TIMES_C (in L/c_e; snapshot times in s)."""
    rng = np.random.default_rng(seed)
    t_c = derive(cfg).t_c
    sizes = sizes or [N] * len(TIMES_C)
    X = rng.uniform(-100, 100, (sizes[0], 3))
    kind = rng.integers(0, 3, sizes[0]).astype(np.int8)
    snaps = []
    for tc, n in zip(TIMES_C, sizes):
        if moving_reference or n != sizes[0]:
            X = rng.uniform(-100, 100, (n, 3))
            kind = rng.integers(0, 3, n).astype(np.int8)
        eps = rng.normal(0, 1e-3, (n, 3, 3))
        f = {
            "X": X.copy(), "u": rng.normal(0, 0.1, (n, 3)), "v": rng.normal(0, 1e3, (n, 3)),
            "eps": eps, "sigma": rng.normal(0, 10, (n, 3, 3)), "omega": rng.uniform(0, 1, n),
            "kappa": rng.uniform(0, 1e-3, n), "U": rng.uniform(0, 1e-2, n), "dissipated": rng.uniform(0, 1e-2, n),
            "kind": kind.copy(),
        }
        snaps.append((tc * t_c, f))
    return snaps


def open_reader(path):
    r = vtk.vtkHDFReader()
    r.SetFileName(str(path))
    r.UpdateInformation()
    info = r.GetOutputInformation(0)
    sddp = vtk.vtkStreamingDemandDrivenPipeline
    steps = info.Get(sddp.TIME_STEPS()) if info.Has(sddp.TIME_STEPS()) else ()
    return r, tuple(steps or ())


def arr(data, name):
    a = data.GetPointData().GetArray(name)
    assert a is not None, f"no point array {name!r}"
    return vtk_to_numpy(a)


@pytest.mark.parametrize("moving_reference", [False, True])
def test_round_trip_h5py(tmp_path, cfg, moving_reference):
    snaps = make_snapshots(cfg, moving_reference=moving_reference)
    p = tmp_path / "particles.vtkhdf"
    write_vtkhdf(p, snaps, build(cfg))
    assert p.exists() and [q.name for q in tmp_path.iterdir()] == ["particles.vtkhdf"]  # no temp file left
    back = read_vtkhdf(p)
    assert [t for t, _ in back] == [t for t, _ in snaps]
    t_c = derive(cfg).t_c
    for (t, f), (tb, fb) in zip(snaps, back):
        assert fb["time_c"] == pytest.approx(t / t_c, rel=1e-14)
        for k in KEYS:
            assert fb[k].shape == f[k].shape, k
            assert fb[k].dtype == f[k].dtype, k
            assert np.array_equal(fb[k], f[k]), k
        assert np.array_equal(fb["points"], f["X"] + f["u"])
    with h5py.File(p, "r") as h5:
        root = h5["VTKHDF"]
        assert root.attrs["Type"] == b"PolyData"
        assert list(root.attrs["Version"]) == [2, 2]
        assert root["Steps"].attrs["NSteps"] == len(TIMES_C)
        assert np.array_equal(root["Steps/Values"][()], [t for t, _ in snaps])
        assert h5["tlsph"].attrs["units"] == UNITS == "mm, tonne, s, N, MPa, mJ"
        assert h5["tlsph"].attrs["t_c"] == t_c
        # reference position and kind are stored once when they do not change
        assert root["PointData/reference_position"].shape[0] == N * (3 if moving_reference else 1)
        assert root["PointData/stress"].shape == (N * len(TIMES_C), 9)


def test_vtk_reader_reads_every_step(tmp_path, cfg):
    snaps = make_snapshots(cfg, seed=1)
    p = tmp_path / "particles.vtkhdf"
    write_vtkhdf(p, snaps[::-1], build(cfg))  # order of the input does not matter: steps are sorted by time
    r, steps = open_reader(p)
    assert len(steps) == len(snaps)
    assert np.allclose(steps, [t for t, _ in snaps], rtol=1e-15, atol=0)
    names = set(POINT_FIELDS)
    for t, f in snaps:
        r.UpdateTimeStep(t)
        r.Update()
        out = r.GetOutput()
        assert out.GetNumberOfPoints() == N
        assert out.GetNumberOfCells() == N and out.GetNumberOfVerts() == N  # one vertex per particle
        assert np.array_equal(vtk_to_numpy(out.GetPoints().GetData()), f["X"] + f["u"])
        pd = out.GetPointData()
        assert {pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())} == names
        assert np.array_equal(arr(out, "damage"), f["omega"])
        assert np.array_equal(arr(out, "stress"), f["sigma"].reshape(N, 9))
        assert np.array_equal(arr(out, "strain"), f["eps"].reshape(N, 9))
        assert np.array_equal(arr(out, "displacement"), f["u"])
        assert np.array_equal(arr(out, "velocity"), f["v"])
        assert np.array_equal(arr(out, "reference_position"), f["X"])
        assert np.array_equal(arr(out, "kind"), f["kind"])
        assert np.array_equal(arr(out, "energy_density_dissipated"), f["dissipated"])
        tc = vtk_to_numpy(out.GetFieldData().GetArray("time_c"))
        assert tc.shape == (1,) and tc[0] == pytest.approx(t / derive(cfg).t_c, rel=1e-14)


def test_vtk_reader_particle_count_changes(tmp_path, cfg):
    sizes = [50, 37, 61]
    snaps = make_snapshots(cfg, seed=2, sizes=sizes)
    p = tmp_path / "p.vtkhdf"
    write_vtkhdf(p, snaps, build(cfg))
    r, steps = open_reader(p)
    assert len(steps) == 3
    for (t, f), n in zip(snaps[::-1], sizes[::-1]):  # also backwards in time
        r.UpdateTimeStep(t)
        r.Update()
        out = r.GetOutput()
        assert out.GetNumberOfPoints() == n == out.GetNumberOfVerts()
        assert np.array_equal(arr(out, "kappa"), f["kappa"])
        assert np.array_equal(arr(out, "reference_position"), f["X"])
    assert all(np.array_equal(fb["sigma"], f["sigma"]) for (_, f), (_, fb) in zip(snaps, read_vtkhdf(p)))


def test_write_is_atomic(tmp_path, cfg):
    p = tmp_path / "particles.vtkhdf"
    good = make_snapshots(cfg)
    write_vtkhdf(p, good, build(cfg))
    before = p.read_bytes()
    bad = make_snapshots(cfg, seed=3)
    bad[1][1]["sigma"] = bad[1][1]["sigma"][:10]  # wrong shape: the write fails
    with pytest.raises(ValueError):
        write_vtkhdf(p, bad, build(cfg))
    assert p.read_bytes() == before  # the old file is untouched ...
    assert [q.name for q in tmp_path.iterdir()] == ["particles.vtkhdf"]  # ... and no temporary is left
    with pytest.raises(ValueError):
        write_vtkhdf(tmp_path / "empty.vtkhdf", [], build(cfg))
    assert not (tmp_path / "empty.vtkhdf").exists()


def test_run_writes_particles_file(tmp_path):
    from tlsph.driver.runner import run

    res = run("sph-3d-101", {"material.model": "elastic", "output.end_time": 0.5, "output.times": [0.25, 0.5],
                             "output.report_time": 0.5}, out=tmp_path / "r")
    n_real = res.summary["n_free"] + res.summary["n_driven"]
    p = tmp_path / "r" / "particles.vtkhdf"
    r, steps = open_reader(p)
    t_c = derive(res.config).t_c
    assert len(steps) == 2
    assert np.allclose(np.array(steps) / t_c, [0.25, 0.5], rtol=1e-9)
    for t in steps:
        r.UpdateTimeStep(t)
        r.Update()
        out = r.GetOutput()
        assert out.GetNumberOfPoints() == n_real
        assert np.all(np.isfinite(vtk_to_numpy(out.GetPoints().GetData())))
        u = arr(out, "displacement")
        X = arr(out, "reference_position")
        assert np.allclose(vtk_to_numpy(out.GetPoints().GetData()), X + u, rtol=0, atol=1e-12)
    last = read_vtkhdf(p)[-1][1]
    assert last["time_c"] == pytest.approx(0.5)
    assert set(np.unique(last["kind"]).tolist()) == {0, 1, 2}
    assert int(np.sum(last["kind"] == 0)) == res.summary["n_free"]
    assert np.abs(last["u"][:, 0]).max() > 0  # the driven ends have moved the bar
