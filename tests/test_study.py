"""The study driver (tlsph.driver.study) on Dask: a worker killed mid-run, a real `dask scheduler` / `dask worker`, Ctrl-C;
and its bookkeeping (keys, duplicates, invalid specs) in this process.

The Dask sweep is 3 x 2 runs of the 1D bar of 101 particles for 40 L/c_e (about 1 s each), so that a kill lands
mid-run; its results must equal, number for number, those of the same sweep run here serially.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tlsph.driver.study import Manifest, RunSpec, run_specs
from tlsph.driver.sweep import load_catalogue, run_sweep
from tlsph.errors import InputErrors

ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "OMP_WAIT_POLICY": "passive", "PYTHONDONTWRITEBYTECODE": "1"}
LONG_SWEEP = """\
name = "long"
base = "sph-1d-101"
[set]
"output.end_time" = 40.0
[vary]
"solver.h" = [2.0, 2.5, 3.0]
"load.velocity" = [9e4, 1e5]
"""
VOLATILE = {"wall_s", "setup_s", "jit_s", "folder", "reused"}  # what may differ between two runs of the same physics


@pytest.fixture(autouse=True)
def _env(monkeypatch):
    # the LocalCluster's workers inherit this process's environment
    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")
    monkeypatch.setenv("OMP_WAIT_POLICY", "passive")


@pytest.fixture(scope="module")
def long_sweep(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("sweepfile") / "long.toml"
    p.write_text(LONG_SWEEP)
    return p


@pytest.fixture(scope="module")
def serial_catalogue(long_sweep, tmp_path_factory):
    """The long sweep run in this process, one run after another (no Dask): the reference."""
    res = run_sweep(long_sweep, out=tmp_path_factory.mktemp("serial") / "long", serial=True, progress=False)
    assert res.complete
    return load_catalogue(res.out)


def assert_same_runs(a, b) -> None:
    """Same rows (runs) and, except wall times and folders, the same values, exactly."""
    a = a.sort_values("run").reset_index(drop=True)
    b = b.sort_values("run").reset_index(drop=True)
    assert list(a["run"]) == list(b["run"])
    assert a["run"].is_unique
    cols = [c for c in a.columns if c not in VOLATILE]
    assert set(cols) <= set(b.columns), set(cols) - set(b.columns)
    for c in cols:
        for x, y in zip(a[c], b[c]):
            assert x == y or (x != x and y != y) or (x is None and y is None), (c, x, y)


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_a_worker_killed_mid_run_is_retried_and_loses_nothing(long_sweep, serial_catalogue, tmp_path):
    killed: dict = {}
    starts: list = []
    timers: list = []

    def on_event(ev):
        if ev.kind != "start":
            return
        starts.append(ev)
        # the third run started: its worker is warm (compiled kernels loaded), the run lasts about a second
        if len(starts) == 3 and not killed:
            assert ev.pid and ev.pid != os.getpid()
            folder = tmp_path / "long" / "runs" / ev.label
            killed.update(label=ev.label, pid=ev.pid)

            def kill():
                killed["finished_before"] = (folder / "summary.json").exists()
                os.kill(ev.pid, signal.SIGKILL)

            t = threading.Timer(0.3, kill)
            timers.append(t)
            t.start()

    t0 = time.perf_counter()
    res = run_sweep(long_sweep, out=tmp_path / "long", workers=2, progress=on_event, dashboard=False)
    wall = time.perf_counter() - t0
    for t in timers:
        t.join()
    assert killed and killed["finished_before"] is False, killed  # the kill landed mid-run
    by_label = {e.label: e for e in res.manifest}
    assert by_label[killed["label"]].attempts >= 2  # Dask ran it again on another worker
    assert by_label[killed["label"]].status == "complete"
    assert [e.status for e in res.manifest] == ["complete"] * 6, [(e.label, e.error) for e in res.manifest]
    assert not any(e.reused for e in res.manifest)
    cat = load_catalogue(res.out)
    assert len(cat) == 6 and cat["run"].is_unique and set(cat["status"]) == {"complete"}
    assert_same_runs(cat, serial_catalogue)  # the same numbers as a serial run
    # the manifest on disk says the same
    m = Manifest.read(res.out / "study-manifest.json")
    assert [e.label for e in m] == [e.label for e in res.manifest]
    assert wall < 60


@pytest.fixture
def dask_cluster(tmp_path):
    """A real `dask scheduler` and `dask worker` (2 processes of one thread) on 127.0.0.1, random ports, no
    dashboard; stopped by their pids."""
    sfile = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")
    procs = []
    try:
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(sfile)], env=ENV, stdout=log, stderr=log, cwd=tmp_path))
        deadline = time.time() + 60
        while not sfile.is_file() and time.time() < deadline:
            assert procs[0].poll() is None, (tmp_path / "dask.log").read_text()
            time.sleep(0.1)
        address = json.loads(sfile.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2", "--nthreads", "1",
             "--no-dashboard", "--memory-limit", "0", "--local-directory", str(tmp_path / "worker-space")],
            env=ENV, stdout=log, stderr=log, cwd=tmp_path))
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        log.close()


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_sweep_on_a_running_scheduler_equals_the_local_run(long_sweep, serial_catalogue, dask_cluster, tmp_path):
    out = tmp_path / "remote"
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "sweep", str(long_sweep), "--scheduler", dask_cluster,
                        "--out", str(out)], capture_output=True, text=True, env=ENV, timeout=180)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"scheduler {dask_cluster}" in r.stderr and "[6/6]" in r.stderr  # plain progress lines, not a tty
    assert "Traceback" not in r.stderr
    assert_same_runs(load_catalogue(out), serial_catalogue)


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_ctrl_c_stops_a_cluster_sweep_with_one_line(long_sweep, tmp_path):
    out = tmp_path / "stopped"
    # a session of its own, so that the SIGINT reaches the whole group, workers included, as Ctrl-C on a terminal
    # the driver's process takes Ctrl-C even when the test runner's shell ignores SIGINT (nohup, a background job)
    launch = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
              "from tlsph.cli.main import main; sys.exit(main(sys.argv[1:]))")
    p = subprocess.Popen([sys.executable, "-c", launch, "sweep", str(long_sweep), "--workers", "2",
                          "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                         start_new_session=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not list((out / "runs").glob("*/.lock")):
            time.sleep(0.1)
        time.sleep(0.5)
        os.killpg(p.pid, signal.SIGINT)
        stdout, stderr = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 130, stdout + stderr
    assert "Traceback" not in stderr, stderr  # the workers ignore SIGINT: the driver stops them
    err = [ln for ln in stderr.splitlines() if ln.startswith("tlsph: error:")]
    assert len(err) == 1 and "interrupted by SIGINT" in err[0], stderr
    m = Manifest.read(out / "study-manifest.json")
    assert {e.status for e in m} <= {"complete", "cancelled", "failed"} and "cancelled" in {e.status for e in m}


# -- bookkeeping, in this process -------------------------------------------------------------------------------------


SHORT = {"output.end_time": 1.5, "output.times": [1.5]}


def test_identical_specs_into_one_folder_run_once(tmp_path):
    a = RunSpec("sph-1d-101", SHORT, tmp_path / "a", params={"k": 1})
    b = RunSpec("sph-1d-101", {**SHORT, "solver.h": 2.5}, tmp_path / "b")
    starts = []
    m = run_specs([a, b, a], serial=True, progress=lambda ev: ev.kind == "start" and starts.append(ev.label))
    assert starts == ["a", "b"]  # the duplicate ran once
    assert [e.status for e in m] == ["complete"] * 3 and m[0].folder == m[2].folder
    assert m[0].config_hash == m[2].config_hash != m[1].config_hash
    assert m[0].key.endswith(m[0].tlsph_version) and m[0].params == {"k": 1}
    assert m.complete and m[1].load().summary["h"] == 2.5
    # again: nothing runs, everything is reused
    again = run_specs([a, b, a], serial=True, progress=False, manifest=tmp_path / "m.json")
    assert all(e.reused and e.status == "complete" for e in again)
    assert [e.folder for e in Manifest.read(tmp_path / "m.json")] == [e.folder for e in again]


def test_invalid_specs_are_refused_up_front_or_recorded(tmp_path):
    good = RunSpec("sph-1d-101", SHORT, tmp_path / "good")
    bad = RunSpec("sph-1d-101", {**SHORT, "solver.hh": 2}, tmp_path / "bad")
    clash = RunSpec("sph-1d-101", {**SHORT, "solver.h": 3.0}, tmp_path / "good")
    with pytest.raises(InputErrors) as e:
        run_specs([good, bad, clash], serial=True, progress=False)
    msgs = [str(x) for x in e.value.errors]
    assert any("solver.hh" in x and "unknown key" in x and "(run bad)" in x for x in msgs), msgs
    assert any(x.startswith("folder = ") and "two different runs" in x for x in msgs), msgs
    assert not (tmp_path / "good").exists()  # nothing ran
    m = run_specs([good, bad], serial=True, progress=False, invalid="record")
    assert [e.status for e in m] == ["complete", "invalid"] and "solver.hh" in m[1].error
