"""Issue 28, item 1: a run never silently replaces a result of other physics. A run with overrides is named after
them and runs into its own folder; a folder that holds a complete run of another config hash is refused (exit 2,
both hashes named) unless ``--force``."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tlsph.config import load_config
from tlsph.config.schema import CASE_MAX_LEN, CASE_PATTERN
from tlsph.driver import runner
from tlsph.errors import InputError
from tlsph.io.folder import read_summary

SHORT = {"output.end_time": 0.5, "output.times": [0.5], "output.report_time": 0.5}


def test_overrides_name_the_run():
    base = load_config("sph-1d-201")
    cfg = load_config("sph-1d-201", ["load.velocity=2e6"])
    assert cfg.case == "sph-1d-201-velocity2000000"
    assert cfg.description == f"{base.description} (overrides: load.velocity = 2e+06)"
    assert cfg.hash != base.hash and cfg.hash == load_config("sph-1d-201", {"load.velocity": 2e6}).hash
    # a key set to the value it has changes nothing, so the run keeps its name (and folder)
    same = load_config("sph-1d-201", {"load.velocity": base.load.velocity})
    assert (same.case, same.description) == (base.case, base.description)
    # overrides that name the case name the run themselves (sweeps, the mesh study)
    assert load_config("sph-1d-201", {"load.velocity": 2e6, "case": "mine"}).case == "mine"
    # [output] keys and the energy tolerance change what is recorded, not the physics (nor the hash): the run keeps
    # its folder, so `tlsph run CASE --resume --set output.end_time=3` extends it there
    for ov in ({"output.end_time": 3.0}, {"solver.energy_tolerance": 0.5}):
        kept = load_config("sph-1d-201", ov)
        assert (kept.case, kept.hash) == (base.case, base.hash), ov
    mixed = load_config("sph-1d-201", {"output.end_time": 3.0, "material.model": "elastic"})
    assert mixed.case == "sph-1d-201-modelelastic" and "end_time" not in mixed.description
    assert runner.default_out(cfg).name == "sph-1d-201-velocity2000000"


def test_more_overrides_on_a_renamed_config_name_it_from_its_case():
    once = load_config("sph-1d-201", {"load.velocity": 2e6})
    again = load_config(once, {"load.velocity": 3e6})
    assert again.case == "sph-1d-201-velocity3000000"
    assert again.description == f"{load_config('sph-1d-201').description} (overrides: load.velocity = 3e+06)"
    more = load_config(again, {"material.model": "elastic"})
    assert more.case == "sph-1d-201-velocity3000000-modelelastic"
    assert more.description.endswith("(overrides: load.velocity = 3e+06, material.model = elastic)")
    # a description that only looks like the note, on a case that does not end with its name, is kept whole
    own = load_config({**once.as_dict(), "case": "mine"}, {"load.velocity": 3e6})
    assert own.case == "mine-velocity3000000" and own.description.count("(overrides:") == 2


def test_long_overrides_give_a_valid_case_name():
    ov = {f"solver.{k}": v for k, v in (("av_alpha", 0.123456789), ("av_beta", 0.987654321),
                                         ("hourglass", 2.123456789), ("xsph", 0.3333333333))}
    ov.update({"material.eps_i": 0.0212345678, "material.eps_f": 0.0612345678, "load.velocity": 123456.789})
    cfg = load_config("paper-sph-3d-201", ov)
    assert len(cfg.case) <= CASE_MAX_LEN and CASE_PATTERN.fullmatch(cfg.case), cfg.case
    assert cfg.case.startswith("paper-sph-3d-201-")
    other = load_config("paper-sph-3d-201", {**ov, "load.velocity": 123456.7})
    assert other.case != cfg.case  # the shortened names stay apart (a hash of the whole name)


def test_python_run_keeps_the_first_result(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = runner.run("sph-1d-101", SHORT)
    assert first.path.name == "sph-1d-101"  # [output] keys only: the case's own folder
    before = (first.path / "summary.json").read_bytes()
    second = runner.run("sph-1d-101", {**SHORT, "load.velocity": 2e5})
    assert second.path != first.path and second.path.parent == first.path.parent
    assert (first.path / "summary.json").read_bytes() == before
    assert second.config.case.endswith("-velocity200000") and "load.velocity = 200000" in second.config.description
    # into the first folder by name: refused, naming both hashes, and the first result untouched
    with pytest.raises(InputError) as e:
        runner.run("sph-1d-101", {**SHORT, "load.velocity": 2e5}, out=first.path)
    assert first.config.hash in str(e.value) and second.config.hash in str(e.value) and "--force" in str(e.value)
    assert (first.path / "summary.json").read_bytes() == before
    # the same physics with other output settings may replace it; --force replaces any
    runner.run("sph-1d-101", {**SHORT, "output.history_stride": 2}, out=first.path)
    assert read_summary(first.path)["config_hash"] == first.config.hash
    runner.run("sph-1d-101", {**SHORT, "load.velocity": 2e5}, out=first.path, force=True)
    assert read_summary(first.path)["config_hash"] == second.config.hash


def test_resume_with_output_overrides_extends_the_case_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = runner.run("sph-1d-101", {**SHORT, "output.checkpoint_steps": 10})
    longer = runner.run("sph-1d-101", {"output.end_time": 1.0, "output.times": [0.5, 1.0],
                                       "output.report_time": 0.5, "output.checkpoint_steps": 10}, resume=True)
    assert longer.path == first.path and longer.summary["steps"] > first.summary["steps"]


def _tlsph(*args, cwd):
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    return subprocess.run([sys.executable, "-m", "tlsph", *args], cwd=cwd, capture_output=True, text=True,
                          env=env, timeout=600)


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_cli_run_with_overrides_goes_to_its_own_folder(tmp_path):
    r = _tlsph("run", "sph-1d-201", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    first = (tmp_path / "runs/sph-1d-201/summary.json").read_bytes()
    r = _tlsph("run", "sph-1d-201", "--set", "load.velocity=2e6", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "runs/sph-1d-201/summary.json").read_bytes() == first
    own = tmp_path / "runs/sph-1d-201-velocity2000000"
    s = json.loads((own / "summary.json").read_text())
    assert s["case"] == "sph-1d-201-velocity2000000" and s["v"] == 2e6
    shown = _tlsph("show", str(own), cwd=tmp_path)
    assert shown.returncode == 0 and "(overrides: load.velocity = 2e+06)" in shown.stdout.splitlines()[0]
    # --out onto the first folder: exit 2 naming both hashes, nothing written
    r = _tlsph("run", "sph-1d-201", "--set", "load.velocity=2e6", "--out", "runs/sph-1d-201", "--quiet", cwd=tmp_path)
    assert r.returncode == 2 and s["config_hash"] in r.stderr and "--force" in r.stderr, r.stderr
    assert json.loads(first)["config_hash"] in r.stderr
    assert (tmp_path / "runs/sph-1d-201/summary.json").read_bytes() == first
    r = _tlsph("run", "sph-1d-201", "--set", "load.velocity=2e6", "--out", "runs/sph-1d-201", "--force", "--quiet",
               cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "runs/sph-1d-201/summary.json").read_text())["config_hash"] == s["config_hash"]
