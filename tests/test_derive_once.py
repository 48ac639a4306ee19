"""A config is derived once per run (issue 27): `tlsph run`, :func:`tlsph.driver.runner.run`, a study's run and
:func:`~tlsph.driver.runner.run_cached` (what a reproduction calls) build the run's Problem once, and everything
after (memory check, threads, model, observers, summary, checkpoint, particles.vtkhdf) takes it.

The spy replaces :func:`tlsph.config.derive` in every loaded tlsph module that holds it, so a call from any of
them is counted."""

from __future__ import annotations

import collections
import contextlib
import sys

import pytest

from tlsph import log
from tlsph.cli import main as cli
from tlsph.config import load_config
import tlsph.config.derived
from tlsph.driver import runner
from tlsph.driver.study import RunSpec, run_specs

SHORT = {"output.end_time": 0.3, "output.times": [0.15, 0.3], "output.report_time": 0.3}


@contextlib.contextmanager
def spy():
    """Count derive() calls by config hash while the block runs."""
    original = tlsph.config.derived.derive
    calls: collections.Counter = collections.Counter()

    def counting(cfg):
        calls[cfg.hash] += 1
        return original(cfg)

    patched = []
    for name, mod in list(sys.modules.items()):
        if (name == "tlsph" or name.startswith("tlsph.")) and getattr(mod, "derive", None) is original:
            patched.append(mod)
            mod.derive = counting
    assert len(patched) >= 3, "the spy found too few modules holding derive"
    try:
        yield calls
    finally:
        for mod in patched:
            mod.derive = original


def test_the_spy_counts_a_call_from_any_module():
    cfg = load_config("fe-101")
    with spy() as calls:
        runner.work_size(load_config("sph-1d-101"))
        runner.check_memory(cfg)
    assert sum(calls.values()) == 2 and calls[cfg.hash] == 1


@pytest.mark.parametrize("case", ["sph-2d-101", "fe-101"])
def test_tlsph_run_derives_once(tmp_path, case, capsys):
    old = log.set_level(log.QUIET)
    try:
        with spy() as calls:
            rc = cli.main(["run", case, "--out", str(tmp_path / "r"), "--quiet",
                           *[f"--set={k}={v}" for k, v in SHORT.items()]])
    finally:
        log.set_level(old)
    assert rc == 0, capsys.readouterr().err
    assert list(calls.values()) == [1], calls
    if case.startswith("sph-2d"):
        assert (tmp_path / "r" / "particles.vtkhdf").is_file()  # the writer took the Problem


def test_runner_run_and_a_resumed_run_derive_once(tmp_path):
    ov = {**SHORT, "output.checkpoint_steps": 5}
    with spy() as calls:
        res = runner.run("sph-1d-101", ov, out=tmp_path / "r")
    assert res.summary["status"] == "complete" and list(calls.values()) == [1]
    with spy() as calls:
        runner.run("sph-1d-101", ov, out=tmp_path / "r", resume="auto")  # reads the checkpoint back
    assert list(calls.values()) == [1], calls
    with spy() as calls:
        runner.run("sph-1d-101", ov, write=False)
    assert list(calls.values()) == [1], calls


def test_a_study_and_run_cached_derive_once_per_run(tmp_path):
    specs = [RunSpec("fe-101", SHORT, tmp_path / "a"), RunSpec("sph-1d-101", SHORT, tmp_path / "b")]
    with spy() as calls:
        m = run_specs(specs, serial=True, progress=False)
    assert [e.status for e in m] == ["complete", "complete"]
    assert sorted(calls.values()) == [1, 1], calls
    with spy() as calls:
        res = runner.run_cached("fe-101", {**SHORT, "output.report_time": 0.15}, tmp_path / "c")
    assert res.reused is False and list(calls.values()) == [1], calls
