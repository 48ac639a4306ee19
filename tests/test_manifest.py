"""Reuse checks what it reuses (issue 16, item 4): every run folder holds manifest.json, the size and SHA-256 of
its files and of its summary; runner.run_cached reads a folder back only when the manifest, the files and the
summary keys all match, and otherwise runs again, saying so in one line on stderr."""

from __future__ import annotations

import hashlib
import json
import os
import shutil

import pytest

from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.io.atomic import WRITE_CHUNK
from tlsph.io.manifest import MANIFEST_VERSION, check_manifest, file_digest
from tlsph.io.result import SUMMARY_KEYS
from tlsph.paper import reproduce

CASE = "fe-101"
SHORT = {"output.end_time": 0.5, "output.times": [0.25, 0.5], "output.report_time": 0.5}  # about 0.05 s a run


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    out = tmp_path_factory.mktemp("manifest") / "fe"
    runner.run(CASE, SHORT, out=out)
    return out


@pytest.fixture
def folder(original, tmp_path):
    """A fresh copy of a complete run folder (the copy keeps the bytes, so its manifest still holds)."""
    out = tmp_path / "fe"
    shutil.copytree(original, out)
    return out


def _cfg():
    return load_config(CASE, SHORT)


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _rerun(folder, capsys):
    """run_cached on the folder: (the Result, whether it ran, the stderr lines)."""
    mtime = (folder / "result.h5").stat().st_mtime_ns
    res = runner.run_cached(CASE, SHORT, folder)
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    ran = (folder / "result.h5").stat().st_mtime_ns != mtime
    assert ran == (not res.reused)
    return res, ran, err


# -- what the manifest holds ---------------------------------------------------------------------------------------


def test_manifest_lists_every_file_with_size_and_sha256(folder):
    m = json.loads((folder / "manifest.json").read_text())
    assert m["algorithm"] == "sha256" and m["manifest_version"] == MANIFEST_VERSION
    assert m["config_hash"] == _cfg().hash
    assert sorted(m["files"]) == ["profile.csv", "profile.csv-metadata.json", "result.h5"]  # FE: no particles.vtkhdf
    for name, e in m["files"].items():
        assert e == {"bytes": (folder / name).stat().st_size, "sha256": _sha(folder / name)}
    assert m["summary"]["file"] == "summary.json"
    assert m["summary"]["bytes"] == (folder / "summary.json").stat().st_size
    assert m["summary"]["sha256"] == _sha(folder / "summary.json")
    assert check_manifest(folder) is None


def test_manifest_is_written_just_before_the_summary(tmp_path, monkeypatch):
    order = []
    real = os.replace

    def record(src, dst):
        order.append(os.path.basename(dst))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", record)
    runner.run(CASE, SHORT, out=tmp_path / "r")
    assert order[-2:] == ["manifest.json", "summary.json"]
    assert order.index("result.h5") < order.index("manifest.json")


def test_file_digest_streams_in_pieces(tmp_path):
    p = tmp_path / "big.bin"
    data = os.urandom(3 * WRITE_CHUNK + 17)
    p.write_bytes(data)
    assert file_digest(p) == (len(data), hashlib.sha256(data).hexdigest())


# -- reuse -------------------------------------------------------------------------------------------------------------


def test_an_intact_folder_is_reused_without_running(folder, capsys, monkeypatch):
    def no_run(*a, **k):
        raise AssertionError("an intact folder was run again")

    monkeypatch.setattr(runner, "run", no_run)
    res = runner.run_cached(CASE, SHORT, folder)
    assert res.reused and res.summary["status"] == "complete" and res.path == folder
    assert capsys.readouterr().err == ""
    assert runner.is_complete(folder, _cfg()) and runner.reuse_problem(folder, _cfg()) is None


def test_one_corrupt_byte_of_result_h5_runs_again_and_says_so(folder, capsys):
    p = folder / "result.h5"
    data = bytearray(p.read_bytes())
    data[len(data) // 2] ^= 0x01  # the same size: only the checksum can tell
    p.write_bytes(bytes(data))
    assert runner.reuse_problem(folder, _cfg()) == "result.h5 checksum differs from manifest.json"
    assert not runner.is_complete(folder, _cfg())
    res, ran, err = _rerun(folder, capsys)
    assert ran and not res.reused and res.summary["status"] == "complete"
    assert err == [f"{folder}: result.h5 checksum differs from manifest.json; running again"]
    assert runner.is_complete(folder, _cfg())  # the new run wrote a folder that holds
    _, ran, err = _rerun(folder, capsys)
    assert not ran and err == []


def test_a_missing_summary_key_runs_again(folder, capsys):
    s = json.loads((folder / "summary.json").read_text())
    del s["steps"]
    (folder / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    res, ran, err = _rerun(folder, capsys)
    assert ran and not res.reused and "steps" in res.summary
    assert err == [f"{folder}: summary.json lacks steps; running again"]
    assert all(k in json.loads((folder / "summary.json").read_text()) for k in SUMMARY_KEYS)


def test_an_edited_summary_runs_again(folder, capsys):
    text = (folder / "summary.json").read_text()
    i = text.index('"width_half": ') + len('"width_half": ')
    assert text[i].isdigit()
    text = text[:i] + str((int(text[i]) + 1) % 10) + text[i + 1:]  # every key there, one digit changed
    (folder / "summary.json").write_text(text)
    _, ran, err = _rerun(folder, capsys)
    assert ran and err == [f"{folder}: summary.json checksum differs from manifest.json; running again"]


def test_a_truncated_profile_runs_again(folder, capsys):
    p = folder / "profile.csv"
    p.write_bytes(p.read_bytes()[:-10])
    problem = runner.reuse_problem(folder, _cfg())
    assert problem.startswith("profile.csv size differs from manifest.json")
    _, ran, err = _rerun(folder, capsys)
    assert ran and err == [f"{folder}: {problem}; running again"]


def test_a_missing_file_runs_again(folder, capsys):
    (folder / "profile.csv").unlink()
    _, ran, err = _rerun(folder, capsys)
    assert ran and err == [f"{folder}: profile.csv is missing (listed in manifest.json); running again"]


def test_a_folder_without_manifest_is_not_reused(folder, capsys):
    """A folder written by an older tlsph (no manifest.json) is run again."""
    (folder / "manifest.json").unlink()
    _, ran, err = _rerun(folder, capsys)
    assert ran and err == [f"{folder}: no manifest.json (a folder written by an older tlsph); running again"]
    assert (folder / "manifest.json").is_file()


@pytest.mark.parametrize("text, problem", [
    ("{not json", "manifest.json is unreadable"),
    ('{"files": {"result.h5": {"bytes": 1}}}', "manifest.json is malformed"),
    ('{"files": {}, "summary": {"bytes": 1, "sha256": "0"}}', "manifest.json does not list result.h5"),
])
def test_a_broken_manifest_is_not_reused(folder, text, problem):
    (folder / "manifest.json").write_text(text)
    assert runner.reuse_problem(folder, _cfg()) == problem


def test_an_unlisted_result_file_is_not_reused(folder):
    (folder / "particles.vtkhdf").write_bytes(b"left from another run")
    assert runner.reuse_problem(folder, _cfg()) == "particles.vtkhdf is not listed in manifest.json"


def test_another_config_and_a_failed_run_are_named(folder):
    other = load_config(CASE, {**SHORT, "solver.cfl": 0.5})
    assert runner.reuse_problem(folder, other) == f"holds config {_cfg().hash}, not {other.hash}"
    s = json.loads((folder / "summary.json").read_text())
    (folder / "summary.json").write_text(json.dumps({**s, "status": "failed"}))
    assert runner.reuse_problem(folder, _cfg()) == "summary.json says status 'failed', not 'complete'"


def test_a_fresh_folder_runs_silently(tmp_path, capsys):
    res = runner.run_cached(CASE, SHORT, tmp_path / "new")
    assert not res.reused and capsys.readouterr().err == ""


# -- tlsph reproduce logs "reused" only for runs that were reused ------------------------------------------------------


def test_run_sph_reports_what_run_cached_did(tmp_path, capsys):
    (first,) = reproduce.run_sph(["fe-31"], tmp_path)
    assert (first.status, first.reused) == ("complete", False)  # ran
    (again,) = reproduce.run_sph(["fe-31"], tmp_path)
    assert (again.label, again.status, again.reused) == ("fe-31", "complete", True)
    p = tmp_path / "fe-31" / "result.h5"
    data = bytearray(p.read_bytes())
    data[-100] ^= 0xFF
    p.write_bytes(bytes(data))
    capsys.readouterr()
    (corrupt,) = reproduce.run_sph(["fe-31"], tmp_path)
    assert corrupt.reused is False and corrupt.status == "complete"  # ran again, not "reused"
    assert "result.h5 checksum differs" in capsys.readouterr().err


def test_run_sph_logs_reused_only_for_reused_runs(tmp_path, capsys):
    reproduce.run_sph(["fe-31"], tmp_path)
    first = capsys.readouterr().err
    assert "fe-31: complete in" in first and "0 reused" in first
    reproduce.run_sph(["fe-31"], tmp_path)
    again = capsys.readouterr().err
    assert "1 reused" in again and "fe-31: complete in" not in again
    (tmp_path / "fe-31" / "manifest.json").unlink()
    reproduce.run_sph(["fe-31"], tmp_path)
    err = capsys.readouterr().err
    assert "no manifest.json" in err and "fe-31: complete in" in err and "0 reused" in err