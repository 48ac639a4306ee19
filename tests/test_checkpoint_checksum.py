"""Issue 29, item 1: a checkpoint changed after it was written is never continued. Its checksums (one per object:
each dataset's bytes, each object's attributes) are checked on `--resume` (exit 2, naming what changed) and on the
automatic resume of studies (`run_cached`: it runs from t = 0 instead); a checkpoint of the format before
checksums is refused too."""

from __future__ import annotations

import json
import subprocess

import h5py
import numpy as np
import pytest

import cli_process

from tlsph.driver import runner
from tlsph.io import checkpoint

CMD = ["run", "sph-1d-201", "--quiet", "--set", "output.checkpoint_steps=100"]


def _cli(*args) -> subprocess.CompletedProcess:
    return cli_process.run(args, module="tlsph", timeout=300)  # a child process (tests/cli_process.py)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("ck") / "run"
    r = _cli(*CMD, "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out, (out / checkpoint.NAME).read_bytes()


def _fresh(finished, tmp_path):
    out, data = finished
    mine = tmp_path / "run"
    mine.mkdir()
    for p in out.iterdir():
        if p.is_file():
            (mine / p.name).write_bytes(p.read_bytes())
    (mine / checkpoint.NAME).write_bytes(data)
    return mine


def test_an_intact_checkpoint_passes_its_checksums(finished, tmp_path):
    ck = checkpoint.load(_fresh(finished, tmp_path) / checkpoint.NAME)
    assert ck.damaged is None and ck.meta["format"] == checkpoint.FORMAT == 2


@pytest.mark.parametrize("where", ["state/v", "state/material", "observers", "attrs"])
def test_a_changed_checkpoint_is_refused_naming_what_changed(finished, tmp_path, where):
    out = _fresh(finished, tmp_path)
    with h5py.File(out / checkpoint.NAME, "r+") as f:
        if where == "state/v":  # one velocity scaled by 1.001, as the probe did
            v = f["state/v"][()]
            v.flat[int(np.argmax(np.abs(v)))] *= 1.001
            f["state/v"][...] = v
            name = "state/v"
        elif where == "attrs":
            f.attrs["wall_s"] = f.attrs["wall_s"] + 1.0
            name = "its attributes"
        else:
            found = []
            f[where].visititems(lambda n, o: found.append(n) if isinstance(o, h5py.Dataset)
                                and o.dtype.kind == "f" and o.size else None)
            name = f"{where}/{found[0]}"
            a = f[name][()]
            f[name][...] = a + 1.0
    assert checkpoint.load(out / checkpoint.NAME).damaged.startswith(name)
    r = _cli(*CMD, "--out", str(out), "--resume")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert f"{name} changed after the checkpoint was written" in r.stderr, r.stderr


def test_the_format_without_checksums_is_refused(finished, tmp_path):
    out = _fresh(finished, tmp_path)
    with h5py.File(out / checkpoint.NAME, "r+") as f:
        f.attrs["format"] = 1
        del f.attrs[checkpoint.CHECKSUMS]
    r = _cli(*CMD, "--out", str(out), "--resume")
    assert r.returncode == 2 and "checkpoint format 1" in r.stderr and "checksums" in r.stderr, r.stderr


def test_automatic_resume_does_not_continue_a_changed_checkpoint(finished, tmp_path, capsys):
    out = _fresh(finished, tmp_path)
    (out / "summary.json").unlink()  # as if interrupted: a study would continue the checkpoint
    with h5py.File(out / checkpoint.NAME, "r+") as f:
        f.attrs["final"] = False  # (a finished run's final checkpoint is never continued automatically anyway)
        v = f["state/v"][()]
        f["state/v"][...] = v * 1.001
    res = runner.run_cached("sph-1d-201", {"output.checkpoint_steps": 100}, out)
    err = capsys.readouterr().err
    assert "changed after the checkpoint was written" in err and "running from t = 0" in err, err
    want = finished[0]
    assert res.summary["width_half"] == json.loads((want / "summary.json").read_text())["width_half"]
