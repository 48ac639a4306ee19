"""An FE body's output (issue 31, item 5): mesh.vtkhdf, a VTKHDF temporal UnstructuredGrid written by
tlsph.io.vtk.write_mesh_vtkhdf, read back with VTK's own reader and with tlsph.io.frames.MeshFrames; the runner
writes it for an FE body with output.vtk and lists it in the manifest; `tlsph view` draws a field on the mesh."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tlsph.config import make_config
from tlsph.driver import runner
from tlsph.fe.bodies import FEBodyModel
from tlsph.io.folder import load_result
from tlsph.io.frames import MESH_CELL_FIELDS, MESH_FILE, MESH_POINT_FIELDS, MeshFrames
from tlsph.io.manifest import RESULT_FILES, check_manifest
from tlsph.io.vtk import UNITS, read_mesh_vtkhdf, write_mesh_vtkhdf
from tlsph.problem.build import build
from tlsph.problem.observers import MeshSnapshots

vtk = pytest.importorskip("vtk")
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

E, NU, RHO = 70800.0, 0.125, 1.55e-9
W, H, THICK = 40.0, 20.0, 2.0
U, RAMP = 0.01, 1e-4  # [mm], [s]: a smooth ramp of about 17 transits of the 40 mm
TIMES = (RAMP / 4, RAMP / 2, RAMP)
END = 1.25 * RAMP  # the end is no output time: the observer adds a frame there
CELL_KEYS = ("omega", "sigma", "eps", "mises", "kappa", "U", "dissipated")
VTK_IDS = {"triangle": 5, "quad": 9}


def _cfg(quads: bool = False, **output) -> object:
    """The 40 x 20 mm rectangle of tests/test_fe_bodies.py, elastic, pulled in x on the right edge with a smooth
    ramp to U, output at TIMES and the end."""
    return make_config({
        "case": "rect-fe-out", "body": {"kind": "shape", "shape": "rectangle", "plane": "stress",
                                        "thickness": THICK,
                                        "parameters": {"width": W, "height": H, "size": 4.0, "quads": quads}},
        "material": {"model": "elastic", "young": E, "poisson": NU, "density": RHO},
        "solver": {"method": "fe"},
        "bc": [{"region": "left", "components": ["x"], "fixed": True},
               {"region": "right", "components": ["x"], "displacement": U, "duration": RAMP}],
        "probe": [{"name": "F", "kind": "reaction", "region": "right"},
                  {"name": "u", "kind": "displacement", "region": "right"},
                  {"name": "load", "kind": "load_curve", "force": "F", "displacement": "u", "component": "x"}],
        "output": {"times": list(TIMES), "report_time": RAMP, "end_time": END, "history_stride": 10, **output}})


@pytest.fixture(scope="module", params=[False, True], ids=["tri3", "quad4"])
def fe_run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("fe") / "run"
    cfg = _cfg(quads=request.param)
    res = runner.run(cfg, out=out)
    model = runner.model_for(cfg)
    return res, out, model


def open_reader(path):
    r = vtk.vtkHDFReader()
    r.SetFileName(str(path))
    r.UpdateInformation()
    info = r.GetOutputInformation(0)
    sddp = vtk.vtkStreamingDemandDrivenPipeline
    steps = info.Get(sddp.TIME_STEPS()) if info.Has(sddp.TIME_STEPS()) else ()
    return r, tuple(steps or ())


def cell_array(out, name):
    a = out.GetCellData().GetArray(name)
    assert a is not None, f"no cell array {name!r}"
    return vtk_to_numpy(a)


def point_array(out, name):
    a = out.GetPointData().GetArray(name)
    assert a is not None, f"no point array {name!r}"
    return vtk_to_numpy(a)


# -- the writer and readers on made-up frames ---------------------------------------------------------------------


def _mesh(cell_type: str):
    """A 3 x 2 grid of quads (or each split into two triangles) with nodes (n, 3)."""
    x, y = np.meshgrid(np.linspace(0, 30, 4), np.linspace(0, 20, 3))
    X = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    quads = np.array([[j * 4 + i, j * 4 + i + 1, (j + 1) * 4 + i + 1, (j + 1) * 4 + i]
                      for j in range(2) for i in range(3)])
    if cell_type == "quad":
        return X, quads
    return X, np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])


def _frames(X, cells, times, seed=0):
    rng = np.random.default_rng(seed)
    n, m = len(X), len(cells)
    frames = []
    for t in times:
        sig = rng.normal(0, 10, (m, 3, 3))
        frames.append((t, {"X": X.copy(), "u": rng.normal(0, 0.1, (n, 3)), "omega": rng.uniform(0, 1, m),
                           "sigma": sig, "eps": rng.normal(0, 1e-3, (m, 3, 3)), "mises": rng.uniform(0, 20, m),
                           "kappa": rng.uniform(0, 1e-3, m), "U": rng.uniform(0, 1e-2, m),
                           "dissipated": rng.uniform(0, 1e-2, m)}))
    return frames


@pytest.mark.parametrize("cell_type", ["triangle", "quad"])
def test_the_vtk_reader_reads_every_step_of_a_mesh_file(tmp_path, cell_type):
    X, cells = _mesh(cell_type)
    frames = _frames(X, cells, [1e-5, 2e-5, 4e-5])
    p = tmp_path / MESH_FILE
    write_mesh_vtkhdf(p, X, cells, cell_type, frames[::-1], build(_cfg()))  # sorted by time when written
    assert [q.name for q in tmp_path.iterdir()] == [MESH_FILE]  # no temporary left
    r, steps = open_reader(p)
    assert np.allclose(steps, [t for t, _ in frames], rtol=1e-15, atol=0)
    for t, f in frames[::-1]:  # backwards in time too
        r.UpdateTimeStep(t)
        r.Update()
        out = r.GetOutput()
        assert out.IsA("vtkUnstructuredGrid")
        assert out.GetNumberOfPoints() == len(X) and out.GetNumberOfCells() == len(cells)
        assert {out.GetCellType(i) for i in range(out.GetNumberOfCells())} == {VTK_IDS[cell_type]}
        conn = vtk_to_numpy(out.GetCells().GetConnectivityArray()).reshape(cells.shape)
        assert np.array_equal(conn, cells)
        assert np.array_equal(vtk_to_numpy(out.GetPoints().GetData()), X)  # the reference mesh, static
        assert np.array_equal(point_array(out, "displacement"), f["u"])
        assert np.array_equal(point_array(out, "reference_position"), X)
        assert np.array_equal(cell_array(out, "damage"), f["omega"])
        assert np.array_equal(cell_array(out, "stress"), f["sigma"].reshape(-1, 9))  # row-major
        assert np.array_equal(cell_array(out, "strain"), f["eps"].reshape(-1, 9))
        assert np.array_equal(cell_array(out, "von_mises"), f["mises"])
        assert np.array_equal(cell_array(out, "energy_density_elastic"), f["U"])
        cd = out.GetCellData()
        assert {cd.GetArrayName(i) for i in range(cd.GetNumberOfArrays())} == set(MESH_CELL_FIELDS)
    back = read_mesh_vtkhdf(p)
    assert [t for t, _ in back] == [t for t, _ in frames]
    t_c = build(_cfg()).t_c  # a body's: 1 s
    for (t, f), (_, fb) in zip(frames, back):
        for k in ("u", "X", *CELL_KEYS):
            assert fb[k].shape == np.shape(f[k]) and np.array_equal(fb[k], f[k]), k
        assert fb["time_c"] == pytest.approx(t / t_c, rel=1e-14)
    with h5py.File(p, "r") as h5:
        root = h5["VTKHDF"]
        assert root.attrs["Type"] == b"UnstructuredGrid" and list(root.attrs["Version"]) == [2, 2]
        assert root["Points"].shape == (len(X), 3)  # stored once
        assert root["CellData/stress"].shape == (3 * len(cells), 9)
        assert root["Steps"].attrs["NSteps"] == 3
        assert h5["tlsph"].attrs["units"] == UNITS and h5["tlsph"].attrs["cell_type"] == cell_type
        units = {name: root[f"CellData/{name}"].attrs["units"] for name in MESH_CELL_FIELDS}
        assert units == {name: f.unit for name, f in MESH_CELL_FIELDS.items()}
        assert root["PointData/displacement"].attrs["units"] == MESH_POINT_FIELDS["displacement"].unit == "mm"
    mf = MeshFrames(p)
    assert len(mf) == 3 and mf.cell_type == cell_type and np.array_equal(mf.cells, cells)
    assert np.array_equal(mf[-1][1]["sigma"], frames[-1][1]["sigma"])


def test_a_mesh_file_write_that_fails_leaves_the_old_file(tmp_path):
    X, cells = _mesh("triangle")
    p = tmp_path / MESH_FILE
    write_mesh_vtkhdf(p, X, cells, "triangle", _frames(X, cells, [1e-5]), None)
    before = p.read_bytes()
    bad = _frames(X, cells, [1e-5, 2e-5])
    bad[1][1]["sigma"] = bad[1][1]["sigma"][:3]
    with pytest.raises(ValueError):
        write_mesh_vtkhdf(p, X, cells, "triangle", bad, None)
    with pytest.raises(ValueError):
        write_mesh_vtkhdf(tmp_path / "x.vtkhdf", X, cells, "polygon", _frames(X, cells, [1e-5]), None)
    with pytest.raises(ValueError):
        write_mesh_vtkhdf(tmp_path / "x.vtkhdf", X, cells, "triangle", [], None)
    assert p.read_bytes() == before and [q.name for q in tmp_path.iterdir()] == [MESH_FILE]


# -- a run ------------------------------------------------------------------------------------------------------------


def test_an_fe_run_writes_mesh_vtkhdf_at_the_output_times_and_the_end(fe_run):
    res, out, model = fe_run
    p = out / MESH_FILE
    assert res.summary["status"] == "complete"
    assert MESH_FILE in RESULT_FILES and MESH_FILE in json.loads((out / "manifest.json").read_text())["files"]
    assert check_manifest(out) is None
    r, steps = open_reader(p)
    assert np.allclose(steps, [*TIMES, END], rtol=1e-9, atol=0)
    r.UpdateTimeStep(steps[-1])
    r.Update()
    grid = r.GetOutput()
    assert grid.GetNumberOfPoints() == model.n and grid.GetNumberOfCells() == model.ne
    assert grid.GetCellType(0) == VTK_IDS[model.params.body.cell_type]
    u = point_array(grid, "displacement")
    right = model.nodes_of("right")
    assert np.allclose(u[right, 0], U, rtol=1e-12)  # the ramp is done: the right edge is at U
    sig = cell_array(grid, "stress").reshape(-1, 3, 3)
    # uniaxial stress at the end of a smooth ramp: sigma_xx = E U / W in every cell, the rest near zero
    assert np.allclose(sig[:, 0, 0], E * U / W, rtol=0.02)
    assert np.abs(sig[:, 1, 1]).max() < 0.02 * E * U / W
    assert np.allclose(cell_array(grid, "von_mises"), np.abs(sig[:, 0, 0]), rtol=0.03)
    assert np.array_equal(cell_array(grid, "damage"), np.zeros(model.ne))  # elastic
    r.UpdateTimeStep(steps[0])
    r.Update()
    assert point_array(r.GetOutput(), "displacement")[right, 0].max() < 0.5 * U  # a quarter of the ramp's time
    # read back lazily: Result.mesh, the frames at the output times and the end
    back = load_result(out)
    assert isinstance(back.mesh, MeshFrames) and back.mesh._index is None  # nothing read yet
    assert np.allclose(back.mesh.times, [*TIMES, END], rtol=1e-9)
    t, f = back.mesh[-1]
    assert np.array_equal(f["u"], u) and np.array_equal(f["sigma"], sig)
    assert np.array_equal(back.mesh.cells, model.cells) and np.array_equal(back.mesh.points, model.X)
    assert back.mesh.cell_type == model.params.body.cell_type
    assert isinstance(res.mesh, MeshFrames) and len(res.mesh) == 4  # the run's own Result too


def test_reuse_checks_the_mesh_file(fe_run, tmp_path):
    import shutil

    res, out, _ = fe_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    again = runner.run_cached(res.config, out=copy)
    assert again.reused and len(again.mesh) == 4
    with h5py.File(copy / MESH_FILE, "r+") as h5:  # same size, other bytes
        d = h5["VTKHDF/FieldData/time_c"]
        d[0] = d[0] * 1.5
    assert check_manifest(copy) == f"{MESH_FILE} checksum differs from manifest.json"
    (copy / MESH_FILE).unlink()
    assert check_manifest(copy) == f"{MESH_FILE} is missing (listed in manifest.json)"


def test_no_mesh_file_without_output_vtk(tmp_path):
    res = runner.run(_cfg(vtk=False), out=tmp_path / "r")
    assert not (tmp_path / "r" / MESH_FILE).exists() and len(load_result(tmp_path / "r").mesh) == 0
    assert res.summary["status"] == "complete"


def test_the_snapshot_of_the_model_and_the_observer():
    cfg = _cfg()
    p = build(cfg)
    model = FEBodyModel(p.body, p.material, p.solver)
    ms = model.init_material()
    ms["sig"][:] = np.diag([3.0, 1.0, 0.0])
    ms["work"][:] = 2.0
    ms["U"][:] = 0.5
    u = np.ones((model.n, 3))
    f = model.snapshot(ms, u)
    u[:] = 0.0  # a copy
    assert np.all(f["u"] == 1.0) and f["X"].shape == (model.n, 3)
    assert f["sigma"].shape == (model.ne, 3, 3) and f["omega"].shape == (model.ne,)
    assert np.allclose(f["mises"], np.sqrt(3.0 ** 2 - 3.0 + 1.0))  # sqrt(s1^2 - s1 s2 + s2^2)
    assert np.allclose(f["dissipated"], 1.5)
    obs = MeshSnapshots(model)
    obs.items = [(1e-5, f)]
    data = obs.data()
    other = MeshSnapshots(model)
    other.restore(data)
    assert len(other.items) == 1 and np.array_equal(other.items[0][1]["sigma"], f["sigma"])


def test_a_resumed_run_writes_the_mesh_file_of_the_uninterrupted_run(tmp_path):
    """To RAMP with checkpoints, then --resume to END: the frames (at TIMES and END) equal the uninterrupted
    run's to the bit."""
    ref = runner.run(_cfg(), out=tmp_path / "ref")
    data = _cfg().as_dict()
    data["output"].update(end_time=RAMP, checkpoint_steps=50)
    runner.run(make_config(data), out=tmp_path / "b")
    back = runner.run(_cfg(checkpoint_steps=50), out=tmp_path / "b", resume=True)
    assert back.summary["status"] == "complete"
    a, b = load_result(tmp_path / "ref").mesh, load_result(tmp_path / "b").mesh
    assert np.array_equal(a.times, b.times) and len(a) == 4
    for (_, fa), (_, fb) in zip(a, b):
        for k in ("u", *CELL_KEYS):
            np.testing.assert_array_equal(fa[k], fb[k])
    assert ref.summary["status"] == "complete"


# -- looking at it ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("field", ["mises", "ux", "omega"])
def test_view_draws_a_field_on_the_mesh(fe_run, field, tmp_path):
    from matplotlib.collections import PolyCollection

    from tlsph.viz import view

    res, out, model = fe_run
    fig = view.view_figure(view.open_viewable(out), field)
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0  # to scale
    assert "reference mesh, to scale" in ax.get_title() and "t = 0.0001 s" in ax.get_title()  # the report time
    polys = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert polys and len(polys[0].get_paths()) == model.ne  # one polygon per cell
    (bar,) = ax.child_axes  # the colour bar, beside the body, with its unit
    assert bar.get_ylabel().endswith({"mises": "[MPa]", "ux": "[mm]", "omega": "[-]"}[field])
    assert any(a.get_lines() and a.get_xlabel() == "displacement [mm]" for a in fig.axes)  # the load curve
    if field == "mises":
        cells = [c for c in polys if c.get_array() is not None][0].get_array()
        assert np.allclose(cells, E * U / W, rtol=0.03)
    png = view.save(fig, tmp_path / f"{field}.png")
    assert png.stat().st_size > 10_000


def test_view_of_an_fe_run_at_a_time_and_a_wrong_time(fe_run, capsys, tmp_path):
    from clihelp import run_cli

    res, out, _ = fe_run
    rc, o, err = run_cli(capsys, "view", out, "--field", "syy", "--time", str(RAMP / 2),
                         "--out", tmp_path / "v.png")
    assert rc == 0 and (tmp_path / "v.png").is_file(), err
    rc, o, err = run_cli(capsys, "view", out, "--time", "3e-5", "--out", tmp_path / "w.png")
    assert rc == 2 and "--time" in err and "mesh frame time" in err


def test_every_mesh_field_is_documented_with_its_unit():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
    start = text.index("## `mesh.vtkhdf`")
    section = text[start:text.index("\n## ", start + 1)]
    rows = {m.group(1): (m.group(2).strip(), m.group(3).strip())
            for m in re.finditer(r"^\| `(\w+)` \| ([^|]+) \| \d+ \| (point|cell) \|", section, re.M)}
    for where, table in (("point", MESH_POINT_FIELDS), ("cell", MESH_CELL_FIELDS)):
        for name, f in table.items():
            assert rows.get(name) == (f.unit, where), (name, rows.get(name), f.unit)
