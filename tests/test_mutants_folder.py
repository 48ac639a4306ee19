"""Tests aimed at the mutants of src/tlsph/io/folder.py that survived its tests (tests/test_open_run.py,
tests/test_results.py, tests/test_manifest.py) in `scripts/mutate.py` (issue 29). Each test checks what a reader
of a run folder sees (what a refusal says a folder holds, what is read back, what the manifest covers) and names
the mutants it kills."""

from __future__ import annotations

import json
import subprocess

import h5py
import pytest

from tlsph import log
from tlsph.driver import runner
from tlsph.io import folder

SHORT = {"output.end_time": 0.3, "output.times": [0.15, 0.3], "output.report_time": 0.3}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A short 1D FE run and a short 2D SPH run (with particles.vtkhdf)."""
    old = log.set_level(log.QUIET)
    try:
        base = tmp_path_factory.mktemp("runs")
        fe = runner.run("fe-101", SHORT, out=base / "fe")
        sph = runner.run("sph-2d-101", SHORT, out=base / "sph")
        return {"fe": (fe, base / "fe"), "sph": (sph, base / "sph")}
    finally:
        log.set_level(old)


def test_folder_state_ignores_the_lock_and_the_write_probe(tmp_path):
    """A folder that holds only the run's .lock and a leftover write probe is empty; one with a checkpoint only
    says so.

    Kills ReplaceAndWithOr (``!= ".lock" or ...``) and AddNot/Delete_Not (``and p.name.startswith(...)``) in
    folder_state."""
    (tmp_path / ".lock").write_text("0\n")
    (tmp_path / ".write-test-123").write_text("")
    assert folder.folder_state(tmp_path) == "it is empty"
    (tmp_path / "checkpoint.h5").write_bytes(b"")
    assert folder.folder_state(tmp_path).startswith("it holds checkpoint.h5 but no result")


def test_folder_state_lists_six_names_then_an_ellipsis(tmp_path):
    """Other files are listed: at most six, sorted, and "..." only when there are more.

    Kills ReplaceComparisonOperator/AddNot (``if not len(names) > 6``) and NumberReplacer (``names[: 5]``) in
    folder_state."""
    for k in range(7):
        (tmp_path / f"f{k}.txt").write_text("")
    assert folder.folder_state(tmp_path) == "it holds f0.txt, f1.txt, f2.txt, f3.txt, f4.txt, f5.txt, ..."
    (tmp_path / "f6.txt").unlink()
    assert folder.folder_state(tmp_path) == "it holds f0.txt, f1.txt, f2.txt, f3.txt, f4.txt, f5.txt"
    for k in range(2, 6):
        (tmp_path / f"f{k}.txt").unlink()
    assert folder.folder_state(tmp_path) == "it holds f0.txt, f1.txt"


def test_folder_state_names_a_running_process_that_holds_the_lock(tmp_path):
    """The .lock names the pid of the last run: when that process still runs, the message says so; a .lock that
    is no pid record (over 64 bytes) is ignored.

    Kills AddNot in _lock_holder (``if not pid <= 0 ...``) and NumberReplacer (``read_record(..., 65)``)."""
    proc = subprocess.Popen(["sleep", "30"])
    try:
        (tmp_path / ".lock").write_text(f"{proc.pid}\n")
        (tmp_path / "result.h5").write_bytes(b"")
        said = folder.folder_state(tmp_path)
        assert said.startswith("it holds result.h5 but no summary.json")
        assert f"; pid {proc.pid}, which last locked it, is running: a run in progress?" in said
        (tmp_path / ".lock").write_text(f"{proc.pid}".ljust(64) + "\n")  # 65 bytes
        assert "pid" not in folder.folder_state(tmp_path)
    finally:
        proc.kill()
        proc.wait()


def test_unreadable_results_read_as_none(tmp_path):
    """stored_config of a result.h5 whose config is not JSON, and load_complete of a path that does not exist or
    holds no HDF5 file, give None.

    Kills ExceptionReplacer in stored_config (ValueError) and in load_complete (OSError)."""
    with h5py.File(tmp_path / "result.h5", "w") as f:
        f.create_group("config").attrs["json"] = "{not json"
    assert folder.stored_config(tmp_path) is None
    assert folder.load_complete(tmp_path / "nowhere") is None
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "result.h5").write_bytes(b"not hdf5")
    assert folder.load_complete(tmp_path / "junk") is None


def test_particles_are_read_back_only_where_the_folder_holds_them(runs):
    """A 2D SPH folder's particles.vtkhdf is read back (lazily) as the snapshots at the output times; a 1D FE
    folder has no particle file and no snapshots; the manifest covers the particle file.

    Kills AddNot in load_result (``if not particles.is_file()``) and ZeroIterationForLoop in write_result (the
    particle and mesh files left out of manifest.json)."""
    _, fe_dir = runs["fe"]
    _, sph_dir = runs["sph"]
    fe = folder.load_result(fe_dir)
    assert not (fe_dir / "particles.vtkhdf").exists() and not fe.snapshots
    sph = folder.load_result(sph_dir)
    assert len(sph.snapshots) == 2  # the output times (the report time among them)
    assert "particles.vtkhdf" in json.loads((sph_dir / "manifest.json").read_text())["files"]


def test_write_result_makes_the_missing_parents(runs, tmp_path):
    """write_result writes into a folder whose parents do not exist yet (it makes them).

    Kills ReplaceTrueWithFalse in write_result (``mkdir(parents=False)``)."""
    res, _ = runs["fe"]
    out = tmp_path / "a" / "b" / "c"
    folder.write_result(out, res)
    assert folder.read_summary(out)["status"] == "complete" and folder.load_complete(out) is not None


def test_folder_state_names_no_pid_that_is_not_another_running_process(tmp_path, monkeypatch):
    """No "pid ... is running" for a .lock that names this process, a negative or zero pid, or a process that has
    ended; one for a process of another user (os.kill answers PermissionError: it exists).

    Kills ReplaceOrWithAnd (``pid <= 0 and pid == os.getpid()``), NumberReplacer (``os.kill(pid, -1)``) and
    ExceptionReplacer (``except OSError`` replaced) in _lock_holder."""
    import os

    (tmp_path / "x.txt").write_text("")
    done = subprocess.Popen(["true"])
    done.wait()
    for pid in (os.getpid(), -1, 0, done.pid):
        (tmp_path / ".lock").write_text(f"{pid}\n")
        assert folder.folder_state(tmp_path) == "it holds x.txt", pid

    def other_users(pid, sig):
        raise PermissionError(1, "Operation not permitted")

    (tmp_path / ".lock").write_text("4242\n")
    monkeypatch.setattr(os, "kill", other_users)
    assert folder.folder_state(tmp_path).endswith("; pid 4242, which last locked it, is running: a run in progress?")


def test_load_complete_of_a_foreign_or_damaged_hdf5_file_is_none(tmp_path):
    """load_complete of an HDF5 file that is no result (no config: a KeyError inside) or whose config is not JSON
    (a ValueError inside) gives None.

    Kills ExceptionReplacer in load_complete (KeyError, ValueError)."""
    (tmp_path / "empty").mkdir()
    with h5py.File(tmp_path / "empty" / "result.h5", "w") as f:
        f.attrs["x"] = 1
    assert folder.load_complete(tmp_path / "empty") is None
    (tmp_path / "bad").mkdir()
    with h5py.File(tmp_path / "bad" / "result.h5", "w") as f:
        f.create_group("config").attrs["json"] = "{not json"
    assert folder.load_complete(tmp_path / "bad") is None


def test_a_result_without_its_report_profile_is_written_without_profile_csv(runs, tmp_path):
    """A result that holds no axis profile at the report time (a body's has none) is written all the same:
    summary.json and result.h5, no profile.csv; and a folder without mesh.vtkhdf reads back without mesh frames.

    Kills ExceptionReplacer in write_result (``except KeyError`` replaced) and AddNot in load_result (``if not
    mesh.is_file()``)."""
    import copy

    res, fe_dir = runs["fe"]
    assert folder.load_result(fe_dir).mesh == []  # (no MeshFrames)
    bare = copy.copy(res)
    bare.profiles = []
    with pytest.raises(KeyError):
        bare.report
    out = tmp_path / "bare"
    folder.write_result(out, bare)
    assert folder.read_summary(out)["status"] == "complete" and not (out / "profile.csv").exists()
    assert "profile.csv" not in json.loads((out / "manifest.json").read_text())["files"]
