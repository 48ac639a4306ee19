"""Checkpoint and restart (issue 16, items 1-3): a run killed with SIGKILL midway and continued with ``--resume``
ends bit for bit where an uninterrupted run ends (1D and 3D); ``--resume`` refuses other physics, other code and
a folder without a checkpoint (exit 2, saying why); changed output keys extend a finished run; SIGTERM and Ctrl-C
stop a run with its interrupted result and a checkpoint (exit 143, 130); a second signal during the final write
loses nothing; a folder holds one run (old files removed, a second writer refused)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from tlsph.driver import runner
from tlsph.errors import InputError, Interrupted
from tlsph.io import checkpoint
from tlsph.time import integrate

ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1"}
# a child whose Ctrl-C raises KeyboardInterrupt even when the test runner's shell ignores SIGINT
LAUNCH = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
          "from tlsph.cli.main import main; sys.exit(main(sys.argv[1:]))")
WALL_KEYS = {"wall_s", "setup_s", "jit_s"}

CASES = {  # case and settings, checkpoint interval in steps (often: slow enough to be killed midway)
    "1d": (["sph-1d-201"], 4),
    "3d": (["sph-3d-101", "--set", "output.end_time=1.5", "--set", "output.times=[0.5, 1.0, 1.5]"], 2),
}


def cli(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", LAUNCH, *args], capture_output=True, text=True, env=ENV,
                          timeout=timeout)


def start(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", LAUNCH, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=ENV)


def wait_for_checkpoint(p: subprocess.Popen, folder: Path, timeout: float = 120) -> None:
    t0 = time.time()
    while not (folder / checkpoint.NAME).exists():
        assert p.poll() is None, f"the run ended before its first checkpoint: {p.communicate()}"
        assert time.time() - t0 < timeout
        time.sleep(0.002)


def arrays(path: Path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, o: out.__setitem__(name, o[()]) if isinstance(o, h5py.Dataset) else None)
    return out


def assert_same_run(a: Path, b: Path) -> None:
    """profile.csv byte for byte, every array of result.h5 (and particles.vtkhdf), summary.json but wall time."""
    assert (a / "profile.csv").read_bytes() == (b / "profile.csv").read_bytes()
    for name in ("result.h5", "particles.vtkhdf"):
        if (a / name).exists() or (b / name).exists():
            A, B = arrays(a / name), arrays(b / name)
            assert A.keys() == B.keys(), name
            differ = [k for k in A if not np.array_equal(A[k], B[k])]
            assert not differ, f"{name}: {differ}"
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    assert sa["status"] == "complete"
    assert {k: v for k, v in sa.items() if k not in WALL_KEYS} == {k: v for k, v in sb.items() if k not in WALL_KEYS}


@pytest.mark.parametrize("dim", [pytest.param(d, marks=[pytest.mark.slow] if d == "3d" else []) for d in sorted(CASES)])
def test_sigkill_midway_then_resume_is_bit_for_bit(tmp_path, dim):
    spec, every = CASES[dim]
    ref, run = tmp_path / "ref", tmp_path / "run"
    r = cli("run", *spec, "--quiet", "--out", str(ref))
    assert r.returncode == 0, r.stderr
    steps = json.loads((ref / "summary.json").read_text())["steps"]
    p = start("run", *spec, "--quiet", "--out", str(run), "--set", f"output.checkpoint_steps={every}")
    wait_for_checkpoint(p, run)
    time.sleep(0.3)
    p.kill()
    p.communicate()
    assert not (run / "summary.json").exists(), "the run ended before it was killed"
    with h5py.File(run / checkpoint.NAME, "r") as f:
        at = int(f.attrs["step"])
    assert 0 < at < steps
    r = cli("run", *spec, "--quiet", "--out", str(run), "--resume")  # output keys may change: no checkpoints now
    assert r.returncode == 0, r.stderr
    assert f"continuing from step {at}" in r.stderr
    assert_same_run(ref, run)
    assert not list(run.glob(".*.tmp-*"))


def _finished(tmp_path, *extra) -> Path:
    out = tmp_path / "done"
    r = cli("run", "sph-1d-201", "--quiet", "--out", str(out), "--set", "output.checkpoint_steps=100", *extra)
    assert r.returncode == 0, r.stderr
    return out


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_resume_refuses_other_physics_other_code_and_no_checkpoint(tmp_path):
    out = _finished(tmp_path)
    r = cli("run", "sph-1d-201", "--quiet", "--out", str(out), "--resume", "--set", "load.velocity=7e4")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--resume" in r.stderr and "other physics" in r.stderr and "config hash" in r.stderr
    with h5py.File(out / checkpoint.NAME, "r+") as f:
        f.attrs["source_hash"] = "0" * 16
    r = cli("run", "sph-1d-201", "--quiet", "--out", str(out), "--resume")
    assert r.returncode == 2 and "other code" in r.stderr, r.stderr
    with h5py.File(out / checkpoint.NAME, "r+") as f:
        f.attrs["source_hash"] = checkpoint.source_hash()
        f.attrs["tlsph_version"] = "0.0.1"
    r = cli("run", "sph-1d-201", "--quiet", "--out", str(out), "--resume")
    assert r.returncode == 2 and "tlsph 0.0.1" in r.stderr, r.stderr
    empty = tmp_path / "empty"
    r = cli("run", "sph-1d-201", "--quiet", "--out", str(empty), "--resume")
    assert r.returncode == 2 and "holds no checkpoint.h5" in r.stderr, r.stderr


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_resume_extends_a_finished_run(tmp_path):
    out = _finished(tmp_path)
    first = json.loads((out / "summary.json").read_text())
    r = cli("run", "sph-1d-201", "--quiet", "--out", str(out), "--resume", "--set", "output.end_time=3",
            "--set", "output.times=[0.5, 1.0, 1.5, 2.0, 3.0]")
    assert r.returncode == 0, r.stderr
    ext = json.loads((out / "summary.json").read_text())
    ref = tmp_path / "ref3"
    r = cli("run", "sph-1d-201", "--quiet", "--out", str(ref), "--set", "output.end_time=3",
            "--set", "output.times=[0.5, 1.0, 1.5, 2.0, 3.0]")
    assert r.returncode == 0, r.stderr
    whole = json.loads((ref / "summary.json").read_text())
    assert ext["status"] == "complete" and ext["steps"] == whole["steps"] > first["steps"]
    A, B = arrays(out / "result.h5"), arrays(ref / "result.h5")
    assert [k for k in A if k.startswith("profiles/")] == [k for k in B if k.startswith("profiles/")]
    # the trajectory is the uninterrupted one: displacements, strains, damage at every output time; the one
    # difference is the look at t = 2, the old end, whose velocities used the end-of-run half kick
    for k in A:
        if k.startswith("profiles/") and k.rsplit("/", 1)[1] in ("u", "eps", "sigma", "omega", "x"):
            assert np.array_equal(A[k], B[k]), k
    assert np.array_equal(A["history/time"], B["history/time"])
    assert np.array_equal(A["history/external_work"], B["history/external_work"])


def _interrupt_midway(tmp_path, signum) -> tuple[subprocess.CompletedProcess, Path]:
    out = tmp_path / f"sig{signum}"
    p = start("run", "sph-1d-201", "--quiet", "--out", str(out), "--set", "output.checkpoint_steps=4")
    wait_for_checkpoint(p, out)
    time.sleep(0.2)
    p.send_signal(signum)
    so, se = p.communicate(timeout=60)
    return subprocess.CompletedProcess(p.args, p.returncode, so, se), out


@pytest.mark.parametrize("signum,code", [pytest.param(signal.SIGTERM, 143, marks=pytest.mark.slow), (signal.SIGINT, 130)])
def test_signal_stops_with_an_interrupted_result_and_a_checkpoint(tmp_path, signum, code):
    r, out = _interrupt_midway(tmp_path, signum)
    assert r.returncode == code, r.stderr
    assert "Traceback" not in r.stderr and "--resume" in r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and signal.Signals(signum).name in s["error"]
    with h5py.File(out / checkpoint.NAME, "r") as f:
        assert int(f.attrs["step"]) == s["steps"]
    r2 = cli("run", "sph-1d-201", "--quiet", "--out", str(out), "--resume")
    assert r2.returncode == 0, r2.stderr
    ref = tmp_path / "ref"
    assert cli("run", "sph-1d-201", "--quiet", "--out", str(ref)).returncode == 0
    assert_same_run(ref, out)


class _SignalAt:
    """An observer that sends ``signum`` to this process at step ``at`` (a user pressing Ctrl-C)."""

    name = "signal"

    def __init__(self, at, signum=signal.SIGINT):
        self.at, self.signum = at, signum

    def observe(self, integ, state, ev):
        if state.step == self.at:
            os.kill(os.getpid(), self.signum)

    def data(self):
        return None

    def restore(self, data):
        pass


@pytest.fixture
def ctrl_c():
    """Ctrl-C raises KeyboardInterrupt in this process, as on a terminal, even where the test runner's shell
    ignores SIGINT (nohup, a background job: the run would then rightly keep ignoring it)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def test_second_ctrl_c_during_the_final_write_loses_nothing(tmp_path, monkeypatch, ctrl_c):
    out = tmp_path / "x"
    real_write = runner.write_result
    orig_obs = runner.observers_for

    def write_twice_interrupted(d, res):
        os.kill(os.getpid(), signal.SIGINT)  # the user presses Ctrl-C again, and again, while the files are written
        os.kill(os.getpid(), signal.SIGINT)
        real_write(d, res)

    monkeypatch.setattr(runner, "write_result", write_twice_interrupted)
    monkeypatch.setattr(runner, "observers_for", lambda p, m, prog=None: orig_obs(p, m, prog) + [_SignalAt(50)])
    with pytest.raises(Interrupted) as e:
        runner.run("sph-1d-201", out=out)
    assert e.value.signum == signal.SIGINT
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["steps"] == 51
    assert (out / "result.h5").is_file() and (out / checkpoint.NAME).is_file()
    assert not list(out.glob(".*.tmp-*"))


def test_deferred_signals_hold_back_a_signal_until_the_block_ends(ctrl_c):
    with integrate.deferred_signals() as late:
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGINT)
        done = True
    assert done and late.signum == signal.SIGTERM


def test_a_run_clears_the_previous_runs_files_first(tmp_path, monkeypatch):
    out = tmp_path / "x"
    out.mkdir()
    for name in ("result.h5", "profile.csv", "summary.json", "particles.vtkhdf", ".result.h5.tmp-1"):
        (out / name).write_text("stale")
    seen = {}

    def crash(*a, **k):
        seen["files"] = sorted(p.name for p in out.iterdir())
        raise RuntimeError("the solver crashed")

    monkeypatch.setattr(runner, "simulate", crash)
    with pytest.raises(RuntimeError):
        runner.run("sph-1d-201", out=out)
    assert seen["files"] == [".lock"]


def test_a_second_run_into_a_folder_in_use_is_refused(tmp_path):
    out = tmp_path / "busy"
    out.mkdir()
    with runner.folder_lock(out):
        r = cli("run", "sph-1d-201", "--quiet", "--out", str(out))
        with pytest.raises(InputError, match="in use by another tlsph run"):
            with runner.folder_lock(out):
                pass
    assert r.returncode == 2 and "in use by another tlsph run" in r.stderr and f"pid {os.getpid()}" in r.stderr
    assert not (out / "summary.json").exists()
    with runner.folder_lock(out):  # released
        pass


def test_checkpoint_round_trips_every_field(tmp_path):
    cfg = runner.load_config("sph-1d-201")
    sim = runner.start(cfg)
    integ, st = sim.integ, sim.state
    for _ in range(7):
        integ.step(st, integ.stable_step(st))
    checkpoint.save(tmp_path / "c.h5", cfg, st, sim.observers, 1.5)
    ck = checkpoint.load(tmp_path / "c.h5")
    assert ck.meta["step"] == 7 and ck.meta["wall_s"] == 1.5 and checkpoint.mismatch(ck, sim.problem) is None
    for name, a in vars(st).items():
        b = getattr(ck.state, name)
        if isinstance(a, dict):
            assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a), name
        elif isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and np.array_equal(a, b), name
        else:
            assert a == b and type(a) is type(b) or float(a) == float(b), name


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_ctrl_c_in_reproduce_exits_130_with_one_line(tmp_path):
    out = tmp_path / "rep"
    p = start("reproduce", "--quick", "--out", str(out))
    t0 = time.time()
    while not list((out / "fe" / "runs").glob("*/summary.json")):  # the mesh study is running
        assert p.poll() is None, p.communicate()
        assert time.time() - t0 < 120
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    so, se = p.communicate(timeout=120)
    assert p.returncode == 130, se
    assert "Traceback" not in se and "KeyError" not in se
    assert se.strip().splitlines()[-1].startswith("tlsph: error: interrupted by SIGINT")


def test_reuse_continues_an_interrupted_run_from_its_checkpoint(tmp_path, monkeypatch, capsys, ctrl_c):
    out = tmp_path / "x"
    orig_obs = runner.observers_for
    monkeypatch.setattr(runner, "observers_for", lambda p, m, prog=None: orig_obs(p, m, prog) + [_SignalAt(80)])
    with pytest.raises(Interrupted):
        runner.run("sph-1d-201", out=out)
    monkeypatch.setattr(runner, "observers_for", orig_obs)
    capsys.readouterr()
    res = runner.run_cached("sph-1d-201", None, out)
    assert "continuing from step 81" in capsys.readouterr().err
    assert res.summary["status"] == "complete"
    ref = runner.run("sph-1d-201", out=tmp_path / "ref")
    assert_same_run(tmp_path / "ref", out)
    assert ref.summary["steps"] == res.summary["steps"]


# -- what a review of the first version found ------------------------------------------------------------------


def test_reuse_does_not_continue_a_finished_runs_checkpoint_under_other_outputs(tmp_path, capsys):
    out = tmp_path / "x"
    runner.run("sph-1d-201", {"output.checkpoint_steps": 100}, out=out)  # ends with a final checkpoint
    new = {"output.checkpoint_steps": 100, "output.report_time": 1.25, "output.times": [0.5, 1.0, 1.25, 1.5, 2.0]}
    capsys.readouterr()
    res = runner.run_cached("sph-1d-201", new, out)
    err = capsys.readouterr().err
    assert "not continuing checkpoint.h5" in err and "continuing from step" not in err
    assert res.summary["status"] == "complete" and res.summary["width_half"] is not None
    assert [round(p.time_c, 9) for p in res.profiles] == [0.5, 1.0, 1.25, 1.5, 2.0]


def test_resume_refuses_output_times_before_the_checkpoint_that_were_not_recorded(tmp_path):
    out = _finished(tmp_path)
    r = cli("run", "sph-1d-201", "--quiet", "--out", str(out), "--resume", "--set",
            "output.times=[0.25, 0.5, 1.0, 1.5, 2.0]")
    assert r.returncode == 2 and "0.25 L/c_e" in r.stderr and "were not recorded" in r.stderr, r.stderr


def test_reuse_judges_the_energy_tolerance_it_does_not_hash(tmp_path, capsys):
    out = tmp_path / "x"
    first = runner.run_cached("fe-101", None, out)
    err = first.summary["energy_error"]
    again = runner.run_cached("fe-101", {"solver.energy_tolerance": err / 2}, out)
    assert not again.reused and "exceeds solver.energy_tolerance" in capsys.readouterr().err
    assert again.summary["status"] == "failed"


def test_a_file_system_without_flock_is_a_clear_error(tmp_path, monkeypatch):
    import errno
    import fcntl

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    with pytest.raises(InputError, match="cannot be locked .No locks available.: a file system without flock"):
        runner.run("sph-1d-201", out=tmp_path / "x")


def test_a_signal_during_the_last_look_is_not_lost(tmp_path, monkeypatch, ctrl_c):
    orig_obs = runner.observers_for
    monkeypatch.setattr(runner, "observers_for", lambda p, m, prog=None: orig_obs(p, m, prog) + [_SignalAt(240)])
    with pytest.raises(Interrupted) as e:
        runner.run("sph-1d-201", out=tmp_path / "x")
    assert e.value.result.summary["status"] == "complete" and e.value.result.summary["steps"] == 240
    assert json.loads((tmp_path / "x" / "summary.json").read_text())["status"] == "complete"


def test_a_study_whose_runs_left_no_result_says_so(tmp_path):
    from tlsph.driver.study import Entry, Manifest
    from tlsph.errors import StudyError

    m = Manifest([Entry(str(tmp_path / "gone"), "gone", "fe-101", None, {}, None, "0", "failed", "KilledWorker")])
    with pytest.raises(StudyError, match=r"FE mesh study: 1 run\(s\) left no result: gone \(failed: KilledWorker\)"):
        m.require_results("FE mesh study")
