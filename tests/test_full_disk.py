"""A full disk (issue 16, item 5): one clear line (`tlsph: error: cannot write FILE: REASON`), exit status 1, no
temporary file left, no segmentation fault, no summary.json, earlier results untouched.

With root, on a real full file system (a 200 KiB tmpfs, mounted for the test); without, by write failures injected
in-process (an OSError with errno ENOSPC and friends)."""

from __future__ import annotations

import errno
import os
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

import cli_process

from tlsph.cli import main as cli
from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.errors import WriteError
from tlsph.io import atomic, vtk
from tlsph.io.atomic import write_reason, write_text_atomic
from tlsph.io.folder import write_result

SHORT = {"output.end_time": 0.5, "output.times": [0.25, 0.5], "output.report_time": 0.5}
SHORT_SET = [a for k, v in (("output.end_time", "0.5"), ("output.times", "[0.25,0.5]"),
                            ("output.report_time", "0.5")) for a in ("--set", f"{k}={v}")]


def _temporaries(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if ".tmp-" in p.name]


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _tlsph(*args: str) -> subprocess.CompletedProcess:
    return cli_process.run(args, timeout=120)  # a child process (tests/cli_process.py)


def _check_failed_run(r: subprocess.CompletedProcess, out: Path, file: str) -> str:
    """The run failed as a full disk must: exit 1, one error line naming the file, no crash, nothing left over."""
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "Segmentation" not in r.stderr and "Fatal" not in r.stderr, r.stderr
    errors = [line for line in r.stderr.splitlines() if line.startswith("tlsph: error:")]
    assert len(errors) == 1 and r.stderr.strip() == errors[0], r.stderr
    assert f"cannot write {out / file}: no space left on device" in errors[0]
    assert not (out / "summary.json").exists() and not (out / "manifest.json").exists()
    return errors[0]


# -- a real full disk: a small tmpfs (root only) ---------------------------------------------------------------------


def test_full_disk_result_h5(small_disk):
    """sph-1d-201 (result.h5 about 105 KiB) fits once on the 200 KiB disk; the second run does not."""
    earlier = small_disk / "earlier"
    r = _tlsph("run", "sph-1d-201", "--out", str(earlier), "--quiet")
    assert r.returncode == 0, r.stderr
    before = _snapshot(earlier)
    assert {"result.h5", "summary.json", "manifest.json"} <= set(before)

    out = small_disk / "x"
    r = _tlsph("run", "sph-1d-201", "--out", str(out), "--quiet")
    line = _check_failed_run(r, out, "result.h5")
    assert "free some space or write elsewhere with --out" in line
    assert _temporaries(small_disk) == []
    assert _snapshot(earlier) == before  # the earlier result: the same bytes ...
    assert runner.is_complete(earlier, load_config("sph-1d-201"))  # ... and still reusable


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_full_disk_particles_vtkhdf(small_disk):
    """A 3D run: particles.vtkhdf (about 600 KiB, gzip) does not fit. Written by HDF5 itself this used to crash
    the interpreter (a segmentation fault, and a temporary left behind)."""
    earlier = small_disk / "fe"
    assert _tlsph("run", "fe-101", *SHORT_SET, "--out", str(earlier), "--quiet").returncode == 0
    before = _snapshot(earlier)

    out = small_disk / "y"
    r = _tlsph("run", "sph-3d-101", "--set", "material.model=elastic", *SHORT_SET, "--out", str(out), "--quiet")
    _check_failed_run(r, out, "particles.vtkhdf")
    assert not (out / "particles.vtkhdf").exists() and not (out / "result.h5").exists()
    assert _temporaries(small_disk) == []
    assert _snapshot(earlier) == before
    assert runner.is_complete(earlier, load_config("fe-101", SHORT))


# -- injected write failures (no root needed) ------------------------------------------------------------------------


class _FullAfter:
    """A file opened for writing that takes ``room`` bytes, then fails like a full disk (``code``)."""

    def __init__(self, f, room: int, code: int):
        self.f, self.room, self.code = f, room, code

    def write(self, data) -> int:
        data = memoryview(data).cast("B")
        if len(data) > self.room:
            self.f.write(data[:self.room])
            self.room = 0
            raise OSError(self.code, os.strerror(self.code))
        self.room -= len(data)
        return self.f.write(data)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.f.close()

    def __getattr__(self, name):
        return getattr(self.f, name)


def _disk_full(monkeypatch, room: int = 4096, code: int = errno.ENOSPC) -> None:
    """Every HDF5 file tlsph writes (they are written by Python: atomic.h5_file) fails after ``room`` bytes."""
    def full_open(path, mode="r", *a, **k):
        return _FullAfter(open(path, mode, *a, **k), room, code)  # closed by _FullAfter.__exit__

    monkeypatch.setattr(atomic, "open", full_open, raising=False)


@pytest.fixture(scope="module")
def small_result():
    return runner.run("fe-101", SHORT, write=False)


@pytest.mark.parametrize("code, words", [
    (errno.ENOSPC, "no space left on device (the disk is full: free some space or write elsewhere with --out)"),
    (errno.EDQUOT, "disk quota exceeded (the disk quota is used up"),
    (errno.EFBIG, "file too large (the file is too large for this file system)"),
    (errno.EIO, "input/output error (check the disk or the mount)"),
])
def test_write_result_on_a_full_disk(tmp_path, monkeypatch, small_result, code, words):
    earlier = tmp_path / "earlier"
    write_result(earlier, small_result)
    before = _snapshot(earlier)
    _disk_full(monkeypatch, code=code)
    out = tmp_path / "x"
    with pytest.raises(WriteError) as e:
        write_result(out, small_result)
    msg = str(e.value)
    assert msg.startswith(f"cannot write {out / 'result.h5'}: {words}") and "\n" not in msg
    assert isinstance(e.value.__cause__, OSError) and e.value.__cause__.errno == code
    assert sorted(p.name for p in out.iterdir()) == []  # no result.h5, no temporary, no summary
    assert _temporaries(tmp_path) == [] and _snapshot(earlier) == before


def test_a_failed_rewrite_keeps_nothing_that_looks_complete(tmp_path, monkeypatch, small_result):
    """Writing again into a complete folder and failing: the old result.h5 stays whole, but the folder no longer
    passes for complete (its summary and manifest are gone)."""
    write_result(tmp_path, small_result)
    old = (tmp_path / "result.h5").read_bytes()
    _disk_full(monkeypatch)
    with pytest.raises(WriteError):
        write_result(tmp_path, small_result)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["profile.csv", "profile.csv-metadata.json", "result.h5"]
    assert (tmp_path / "result.h5").read_bytes() == old


def test_profile_csv_on_a_full_disk(tmp_path, monkeypatch, small_result):
    def half(fname, *a, **k):
        with open(fname, "w") as f:
            f.write("x,u,eps,sigma,omega\n1.0,")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savetxt", half)
    with pytest.raises(WriteError, match=r"cannot write .*profile\.csv: no space left on device"):
        write_result(tmp_path, small_result)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.h5"]  # no summary, manifest or temporary


def test_summary_on_a_full_disk(tmp_path, monkeypatch, small_result):
    real = Path.write_text

    def full(self, *a, **k):
        if self.name.startswith(".summary.json.tmp-"):
            real(self, "{")
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(WriteError, match=r"cannot write .*summary\.json: no space left on device"):
        write_result(tmp_path, small_result)
    assert not (tmp_path / "summary.json").exists() and _temporaries(tmp_path) == []


def test_a_failed_rename(tmp_path, monkeypatch):
    def eio(src, dst):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(os, "replace", eio)
    with pytest.raises(WriteError, match=r"cannot write .*a\.txt: input/output error"):
        write_text_atomic(tmp_path / "a.txt", "text")
    assert list(tmp_path.iterdir()) == []


def test_an_error_raised_inside_h5py(tmp_path, monkeypatch, small_result):
    """An OSError from h5py (its message carries the errno) while the file is built."""
    def fails(self, *a, **k):
        raise OSError("Can't synchronously write data (file write failed: errno = 28, error message = 'No "
                      "space left on device')")

    monkeypatch.setattr(h5py.Group, "create_dataset", fails)
    with pytest.raises(WriteError, match=r"result\.h5: no space left on device \(the disk is full"):
        write_result(tmp_path, small_result)
    assert list(tmp_path.iterdir()) == []


def _snapshots(n=300, times=(1e-6, 2e-6)):
    rng = np.random.default_rng(1)
    X = rng.uniform(-50, 50, (n, 3))
    return [(t, {"X": X, "u": rng.normal(size=(n, 3)), "v": rng.normal(size=(n, 3)),
                 "eps": rng.normal(size=(n, 3, 3)), "sigma": rng.normal(size=(n, 3, 3)), "omega": rng.random(n),
                 "kappa": rng.random(n), "U": rng.random(n), "dissipated": rng.random(n),
                 "kind": np.zeros(n, dtype=np.int8)}) for t in times]


def test_vtkhdf_on_a_full_disk(tmp_path, monkeypatch):
    p = tmp_path / "particles.vtkhdf"
    vtk.write_vtkhdf(p, _snapshots(), None)
    before = p.read_bytes()
    _disk_full(monkeypatch)
    with pytest.raises(WriteError, match=r"cannot write .*particles\.vtkhdf: no space left on device"):
        vtk.write_vtkhdf(p, _snapshots(times=(3e-6,)), None)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["particles.vtkhdf"] and p.read_bytes() == before


def test_the_cli_says_one_line_and_exits_1(tmp_path, monkeypatch, capsys):
    _disk_full(monkeypatch)
    out = tmp_path / "x"
    assert cli.main(["run", "fe-101", *SHORT_SET, "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"tlsph: error: cannot write {out / 'result.h5'}: no space left")
    assert not (out / "summary.json").exists() and _temporaries(tmp_path) == []


def test_write_reason():
    assert write_reason(OSError(errno.ENOSPC, "x")).startswith("no space left on device (the disk is full")
    assert write_reason(OSError("write failed: errno = 122, error message = '...'")).startswith(
        "disk quota exceeded")
    assert write_reason(OSError("two\nlines")) == "two lines"
