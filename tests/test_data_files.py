"""The data files (issue 18, part 7): a ``units`` attribute on every HDF5 dataset tlsph writes, the config and the
summary as groups of attributes beside their JSON text, every particles.vtkhdf field documented in
docs/results.md, profile.csv's header, and ``output.snapshot_stride``: particle frames streamed into
particles.vtkhdf as the run goes, written under a temporary name, never continued by --resume, and safe on a full
disk (tlsph.io.atomic.GuardedFile)."""

from __future__ import annotations

import errno
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from tlsph.config import derive, load_config
from tlsph.driver import runner
from tlsph.errors import InputError, InputErrors, WriteError
from tlsph.io import atomic, vtk
from tlsph.io.atomic import GuardedFile
from tlsph.io.folder import load_result
from tlsph.io.frames import PARTICLE_FIELDS, ParticleFrames
from tlsph.io.h5 import read_attrs, write_attrs
from tlsph.io.result import UNKNOWN_UNIT
from tlsph.problem.build import build
from tlsph.problem.observers import SnapshotStream

REPO = Path(__file__).resolve().parents[1]
SHORT = {"output.end_time": 0.5, "output.times": [0.25, 0.5], "output.report_time": 0.5}
STRIDE = 7
SNAPSHOT_KEYS = ("X", "u", "v", "eps", "sigma", "omega", "kappa", "U", "dissipated", "kind")


@pytest.fixture(scope="module")
def run_2d(tmp_path_factory):
    """A small damaging 2D bar (about 30 steps), particle snapshots at the output times only."""
    out = tmp_path_factory.mktemp("r2d")
    return runner.run("sph-2d-101", {**SHORT, "load.velocity": 3e5}, out=out), out


@pytest.fixture(scope="module")
def run_stride(tmp_path_factory):
    """The same bar with a particle frame every STRIDE steps, and the history at every step (to count them)."""
    out = tmp_path_factory.mktemp("stride")
    res = runner.run("sph-2d-101", {**SHORT, "load.velocity": 3e5, "output.snapshot_stride": STRIDE,
                                    "output.history_stride": 1}, out=out)
    return res, out


@pytest.fixture(scope="module")
def run_fe(tmp_path_factory):
    out = tmp_path_factory.mktemp("fe")
    return runner.run("fe-101", SHORT, out=out), out


def _datasets(path: Path) -> dict[str, str | None]:
    """{name: units attribute (or None)} of every dataset of an HDF5 file, walked with visititems."""
    found: dict = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                u = obj.attrs.get("units")
                found[name] = u.decode() if isinstance(u, bytes) else u
        f.visititems(visit)
    return found


# -- units -------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["run_2d", "run_fe"])
def test_every_result_dataset_has_its_unit(which, request):
    res, out = request.getfixturevalue(which)
    units = _datasets(out / "result.h5")
    assert len(units) > 30
    missing = [k for k, u in units.items() if not u or u == UNKNOWN_UNIT]
    assert not missing, missing
    assert units["history/time"] == "s" and units["history/time_c"] == "L/c_e"
    assert units["history/external_work"] == "mJ/mm^2" and units["history/momentum"] == "N s/mm^2"
    assert units["history/centre_stress"] == "MPa" and units["history/width_half"] == "mm"
    assert units["profiles/000/x"] == "mm" and units["profiles/001/v"] == "mm/s"
    assert units["profiles/000/eps"] == "-" and units["profiles/000/sigma"] == "MPa"
    if which == "run_fe":
        assert units["history/dissipated_damage_Y"] == "mJ/mm^2"
    else:
        assert units["profiles/000/sigma_lat"] == "MPa"


@pytest.mark.parametrize("which", ["run_2d", "run_stride"])
def test_every_particle_dataset_has_its_unit(which, request):
    _, out = request.getfixturevalue(which)
    units = _datasets(out / "particles.vtkhdf")
    assert len(units) > 40
    assert [k for k, u in units.items() if not u] == []
    for name, pf in PARTICLE_FIELDS.items():
        assert units[f"VTKHDF/PointData/{name}"] == pf.unit, name
    assert units["VTKHDF/Points"] == "mm" and units["VTKHDF/Steps/Values"] == "s"
    assert units["VTKHDF/FieldData/time_c"] == "L/c_e" and units["tlsph/time"] == "s"
    assert units["VTKHDF/NumberOfPoints"] == units["VTKHDF/Steps/PointDataOffsets/damage"] == "-"


# -- config and summary as groups ------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["run_2d", "run_fe"])
def test_config_and_summary_groups_equal_their_json(which, request):
    res, out = request.getfixturevalue(which)
    with h5py.File(out / "result.h5", "r") as f:
        config_json = json.loads(f["config"].attrs["json"])
        summary_json = json.loads(f["summary"].attrs["json"])
        config_tree, summary_tree = read_attrs(f["config"]), read_attrs(f["summary"])
        assert set(f["config"]) >= {"geometry", "material", "load", "solver", "output"}  # groups, for HDFView
        assert f["config/geometry"].attrs["n_x"] == 101
        assert isinstance(f["config/output"].attrs["times"], np.ndarray)
        none_key = next(k for k, v in summary_json.items() if v is None)  # e.g. h of FE, error of a complete run
        assert isinstance(f["summary"].attrs[none_key], h5py.Empty)  # None is HDF5's null, not a string
    assert config_tree == config_json == res.config.as_dict()
    assert summary_tree == summary_json == json.loads((out / "summary.json").read_text())
    assert load_result(out).config.hash == res.config.hash  # the JSON text is still what is read back


def test_attrs_of_every_kind_round_trip(tmp_path):
    data = {"i": 3, "f": 2.5, "b": True, "s": "text", "none": None, "floats": [0.5, 1.0], "ints": [1, 2],
            "empty": [], "strings": ["a", "bc"], "mixed": [1, "a"], "sub": {"deeper": {"x": -1.0}}}
    with h5py.File(tmp_path / "a.h5", "w") as f:
        write_attrs(f.create_group("g"), data)
        with pytest.raises(ValueError, match="json"):
            write_attrs(f.create_group("h"), {"json": 1})
    with h5py.File(tmp_path / "a.h5", "r") as f:
        back = read_attrs(f["g"])
    assert back == {**data, "mixed": json.dumps([1, "a"])}  # a list of mixed kinds is kept as its JSON text
    assert isinstance(back["b"], bool) and isinstance(back["i"], int)


# -- the documentation and the csv header -------------------------------------------------------------------------


def test_every_particle_field_is_documented_with_its_unit():
    text = (REPO / "docs" / "results.md").read_text()
    section = text[text.index("## `particles.vtkhdf`"):]
    rows = {m.group(1): m.group(2).strip() for m in re.finditer(r"^\| `(\w+)` \| ([^|]+) \|", section, re.M)}
    for name, pf in PARTICLE_FIELDS.items():
        assert name in rows, f"docs/results.md does not document the particle field {name}"
        assert rows[name] == f"{pf.unit}", (name, rows[name], pf.unit)
    assert "snapshot_stride" in section


def test_profile_csv_keeps_its_header(run_2d):
    _, out = run_2d
    assert (out / "profile.csv").read_text().splitlines()[0] == "x,u,eps,sigma,omega"


# -- load_result reads the particle snapshots back (lazily) -----------------------------------------------------


def _assert_same_snapshots(got, want) -> None:
    assert len(got) == len(want) > 0
    for (t, f), (tw, fw) in zip(got, want):
        assert t == tw
        for k in SNAPSHOT_KEYS:
            assert f[k].dtype == np.asarray(fw[k]).dtype, k
            np.testing.assert_array_equal(f[k], fw[k], err_msg=k)


def test_load_result_reads_the_snapshots_of_a_2d_run(run_2d):
    res, out = run_2d
    assert res.summary["peak_damage"] > 0  # a damaging run: omega is not all zeros
    back = load_result(out)
    assert isinstance(back.snapshots, ParticleFrames) and back.snapshots._index is None  # nothing read yet
    assert len(back.snapshots) == len(res.snapshots) == 2
    _assert_same_snapshots(list(back.snapshots), res.snapshots)
    _assert_same_snapshots([back.snapshots[-1]], [res.snapshots[-1]])
    t_c = derive(res.config).t_c
    assert back.snapshots[0][1]["time_c"] == pytest.approx(0.25, abs=1e-12)
    np.testing.assert_allclose(back.snapshots.times / t_c, [0.25, 0.5], atol=1e-12)


def test_load_result_of_a_1d_run_has_no_snapshots(run_fe):
    assert list(load_result(run_fe[1]).snapshots) == []


# -- output.snapshot_stride ----------------------------------------------------------------------------------------


def test_snapshot_stride_is_an_output_key_outside_the_hash():
    a = load_config("sph-2d-101")
    b = load_config("sph-2d-101", {"output.snapshot_stride": 5})
    assert b.output.snapshot_stride == 5 and a.output.snapshot_stride == 0
    assert a.hash == b.hash
    with pytest.raises(InputErrors, match=r"output.snapshot_stride = -1: must be greater than or equal to 0"):
        load_config("sph-2d-101", {"output.snapshot_stride": -1})


def test_stride_gives_a_frame_every_n_steps_and_at_the_output_times(run_stride):
    res, out = run_stride
    h = res.history
    steps = res.summary["steps"]
    assert len(h["time"]) == steps + 1 > 3 * STRIDE  # history_stride 1: row k is step k
    at_output = {k for k in range(steps + 1) if np.min(np.abs(h["time_c"][k] - np.array([0.25, 0.5]))) < 1e-9}
    assert len(at_output) == 2
    expected = sorted(set(range(0, steps + 1, STRIDE)) | at_output)
    assert len(expected) > len(at_output) + 2
    with h5py.File(out / "particles.vtkhdf", "r") as f:
        assert f["VTKHDF/Steps"].attrs["NSteps"] == len(expected)
        np.testing.assert_array_equal(f["VTKHDF/Steps/Values"][()], h["time"][expected])
        n = f["VTKHDF/NumberOfPoints"][()]
        assert f["VTKHDF/Points"].shape == (n.sum(), 3)
        assert f["VTKHDF/Points"].maxshape == (None, 3)  # resizable: appended as the run went
    frames = load_result(out).snapshots
    assert len(frames) == 2 and len(frames.all_frames()) == len(expected)
    assert [p.name for p in out.iterdir() if ".tmp-" in p.name] == []
    assert "particles.vtkhdf" in json.loads((out / "manifest.json").read_text())["files"]
    assert runner.is_complete(out, res.config)


def test_stride_frames_match_the_snapshots_at_the_output_times(run_stride, run_2d):
    res, out = run_stride
    ref, ref_out = run_2d
    assert res.summary["config_hash"] == ref.summary["config_hash"]
    assert len(res.snapshots) == 2  # the run keeps the output times in memory, the stride frames only on disk
    _assert_same_snapshots(res.snapshots, ref.snapshots)
    every = vtk.read_vtkhdf(out / "particles.vtkhdf")
    at_outputs = [fr for fr in every if any(abs(fr[1]["time_c"] - t) < 1e-9 for t in (0.25, 0.5))]
    _assert_same_snapshots(at_outputs, ref.snapshots)
    _assert_same_snapshots(at_outputs, vtk.read_vtkhdf(ref_out / "particles.vtkhdf"))
    first = every[0][1]
    assert every[0][0] == 0.0 and np.all(first["u"] == 0)  # step 0: the undeformed bar
    assert np.abs(every[-2][1]["u"]).max() > 0


def test_paraview_reads_every_stride_frame(run_stride):
    vtkmod = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    _, out = run_stride
    frames = vtk.read_vtkhdf(out / "particles.vtkhdf")
    r = vtkmod.vtkHDFReader()
    r.SetFileName(str(out / "particles.vtkhdf"))
    r.UpdateInformation()
    steps = r.GetOutputInformation(0).Get(vtkmod.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert np.allclose(steps, [t for t, _ in frames], rtol=1e-15, atol=0)
    for t, f in frames[::3]:
        r.UpdateTimeStep(t)
        r.Update()
        got = r.GetOutput()
        assert got.GetNumberOfPoints() == len(f["X"])
        np.testing.assert_array_equal(vtk_to_numpy(got.GetPointData().GetArray("damage")), f["omega"])


def test_stride_is_ignored_without_a_particle_file(tmp_path):
    res = runner.run("fe-101", {**SHORT, "output.snapshot_stride": 3}, out=tmp_path / "fe")
    assert res.summary["status"] == "complete" and not (tmp_path / "fe" / "particles.vtkhdf").exists()


def test_resume_with_a_stride_is_refused_or_restarts(tmp_path, capsys):
    out = tmp_path / "r"
    over = {**SHORT, "output.snapshot_stride": 10, "output.checkpoint_steps": 10}
    first = runner.run("sph-2d-101", over, out=out)
    assert (out / "checkpoint.h5").exists()
    before = (out / "particles.vtkhdf").read_bytes()
    with pytest.raises(InputError, match=r"snapshot_stride = 10 streams particle frames.*snapshot_stride=0"):
        runner.run("sph-2d-101", over, out=out, resume=True)
    assert (out / "particles.vtkhdf").read_bytes() == before  # a refusal leaves the folder as it was
    capsys.readouterr()
    again = runner.run("sph-2d-101", over, out=out, resume="auto")  # a study's reuse: from t = 0, saying why
    assert "snapshot_stride" in capsys.readouterr().err
    assert again.summary["steps"] == first.summary["steps"] and again.summary["status"] == "complete"
    # without the stride the finished run continues from its checkpoint, as any run
    cont = runner.run("sph-2d-101", {**over, "output.snapshot_stride": 0}, out=out, resume=True)
    assert cont.summary["status"] == "complete" and len(load_result(out).snapshots) == 2


# -- the stream: atomic, one layout with write_vtkhdf ---------------------------------------------------------


def _snapshots(n=40, times=(0.0, 1e-6, 2e-6, 3e-6), seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-50, 50, (n, 3))
    return [(t, {"X": X, "u": rng.normal(size=(n, 3)), "v": rng.normal(size=(n, 3)),
                 "eps": rng.normal(size=(n, 3, 3)), "sigma": rng.normal(size=(n, 3, 3)), "omega": rng.random(n),
                 "kappa": rng.random(n), "U": rng.random(n), "dissipated": rng.random(n),
                 "kind": rng.integers(0, 3, n).astype(np.int8)}) for t in times]


def test_stream_is_renamed_only_when_finished(tmp_path):
    cfg = load_config("sph-2d-101")
    path = tmp_path / "particles.vtkhdf"
    snaps = _snapshots()
    with vtk.ParticleStream(path, build(cfg)) as s:
        for t, f in snaps:
            s.append(t, f)
            assert not path.exists() and len(list(tmp_path.glob(".particles.vtkhdf.tmp-*"))) == 1
        with pytest.raises(ValueError, match="ascending"):
            s.append(0.5e-6, snaps[0][1])
        assert s.finish() == path
    assert sorted(p.name for p in tmp_path.iterdir()) == ["particles.vtkhdf"]
    write_once = tmp_path / "once.vtkhdf"
    vtk.write_vtkhdf(write_once, snaps, build(cfg))  # the same layout, built in memory
    _assert_same_snapshots(vtk.read_vtkhdf(path), vtk.read_vtkhdf(write_once))
    _assert_same_snapshots(vtk.read_vtkhdf(path), snaps)
    with h5py.File(path, "r") as f:
        assert f["VTKHDF/PointData/reference_position"].shape == (40, 3)  # stored once: X does not change

    with pytest.raises(RuntimeError):  # an error inside the block: no file, no temporary
        with vtk.ParticleStream(tmp_path / "b.vtkhdf", build(cfg)) as s:
            s.append(*snaps[0])
            raise RuntimeError("boom")
    with vtk.ParticleStream(tmp_path / "c.vtkhdf", build(cfg)) as s:
        assert s.finish() is None  # no frame: no file
    assert sorted(p.name for p in tmp_path.iterdir()) == ["once.vtkhdf", "particles.vtkhdf"]


def test_snapshot_stream_observer_picks_the_steps():
    class Model:
        def snapshot(self, ms, u, v, x):
            return {"v": v}

    class State:
        def __init__(self, step):
            self.step, self.t, self.material, self.u, self.x = step, step * 1e-7, {}, None, None
            self.v, self.v_half = np.ones((1, 3)), 3 * np.ones((1, 3))

    class Ev:
        def __init__(self, output):
            self.output, self.end = output, False

    got = []
    ob = SnapshotStream(Model(), 4, lambda t, f: got.append((t, f)))
    for k in range(11):
        ob.observe(None, State(k), Ev(0 if k == 5 else None))
    assert [round(t / 1e-7) for t, _ in got] == [0, 4, 5, 8] and ob.frames == 4
    assert np.all(got[0][1]["v"] == 2)  # v^n, the mean of the half-step velocities, as Snapshots
    assert ob.data() is None
    with pytest.raises(ValueError, match="stride"):
        SnapshotStream(Model(), 0, print)


# -- a full disk while streaming ---------------------------------------------------------------------------------


def test_guarded_file_goes_on_in_memory_after_a_failed_write(tmp_path, monkeypatch):
    real = os.pwrite
    room = {"left": 2000}

    def pwrite(fd, data, pos):
        if len(data) > room["left"]:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        room["left"] -= len(data)
        return real(fd, data, pos)

    monkeypatch.setattr(atomic.os, "pwrite", pwrite)
    g = GuardedFile(tmp_path / "g.bin")
    page = GuardedFile.PAGE
    g.write(b"a" * 2000)
    assert g.error is None
    g.seek(page - 10)
    g.write(b"b" * 30)  # crosses a page boundary; the disk is full: kept in memory
    assert g.error is not None and g.error.errno == errno.ENOSPC
    g.seek(1000)
    g.write(b"c" * 5)  # on a page the disk holds: read from the disk first, then overwritten in memory
    g.seek(0)
    data = g.read(page + 20)
    assert data[:1000] == b"a" * 1000 and data[1000:1005] == b"ccccc" and data[1005:2000] == b"a" * 995
    assert data[2000:page - 10] == bytes(page - 2010) and data[page - 10:] == b"b" * 30
    assert g.read(5) == b""  # the end of the file
    g.close()


_FULL_SCRIPT = """
import errno, os, sys
import numpy as np
from tlsph.io import atomic, vtk
from tlsph.errors import WriteError
real, left = os.pwrite, [20000]
def pwrite(fd, data, pos):
    if len(data) > left[0]:
        raise OSError(errno.ENOSPC, "No space left on device")
    left[0] -= len(data)
    return real(fd, data, pos)
atomic.os.pwrite = pwrite
rng = np.random.default_rng(0)
n = 2000
f = {"X": rng.normal(size=(n, 3)), "u": rng.normal(size=(n, 3)), "v": rng.normal(size=(n, 3)),
     "eps": rng.normal(size=(n, 3, 3)), "sigma": rng.normal(size=(n, 3, 3)), "omega": rng.random(n),
     "kappa": rng.random(n), "U": rng.random(n), "dissipated": rng.random(n), "kind": np.zeros(n, np.int8)}
out = sys.argv[1]
try:
    with vtk.ParticleStream(os.path.join(out, "particles.vtkhdf"), None) as s:
        for k in range(50):
            s.append(k * 1e-6, f)
        s.finish()
except WriteError as e:
    print("WriteError:", e)
import h5py
with h5py.File(os.path.join(out, "after.h5"), "w") as g:  # HDF5 still works
    g["a"] = np.arange(3)
print(sorted(os.listdir(out)))
"""


def test_a_full_disk_while_streaming_is_one_write_error_and_no_crash(tmp_path):
    """Injected in a subprocess: a crash (HDF5 after a failed write, at exit) would show as a signal."""
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(_FULL_SCRIPT), str(tmp_path)], capture_output=True,
                       text=True, timeout=120, check=False)
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr
    assert f"WriteError: cannot write {tmp_path / 'particles.vtkhdf'}: no space left on device" in r.stdout
    assert r.stdout.strip().endswith("['after.h5']")  # no particle file, no temporary


def test_a_real_full_disk_while_streaming(small_disk):
    out = small_disk / "x"
    args = [a for k, v in (("output.end_time", "0.5"), ("output.times", "[0.25,0.5]"), ("output.report_time", "0.5"),
                           ("output.snapshot_stride", "1")) for a in ("--set", f"{k}={v}")]
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "run", "sph-2d-101", *args, "--out", str(out), "--quiet"],
                       capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    lines = [line for line in r.stderr.splitlines() if line != runner.COMPILING]  # (a cold numba cache says so)
    assert lines == [(f"tlsph: error: cannot write {out / 'particles.vtkhdf'}: no space left on device "
                                "(the disk is full: free some space or write elsewhere with --out)")]
    assert sorted(p.name for p in out.iterdir()) == [".lock"]  # no temporary, no result, no summary


def test_stream_write_error_names_the_file(tmp_path, monkeypatch):
    def boom(fd, data, pos):
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(atomic.os, "pwrite", boom)
    path = tmp_path / "p.vtkhdf"
    with pytest.raises(WriteError, match=r"cannot write .*p\.vtkhdf: input/output error"):
        with vtk.ParticleStream(path, None) as s:
            s.append(*_snapshots(n=400)[0])
            s.finish()
    assert list(tmp_path.iterdir()) == []
