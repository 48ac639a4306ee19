"""The memory check counts every large array of a run (issue 29, item 4): FE's nonlocal weights, SPH's neighbour
list and table, the history, the profiles and particle snapshots at the output times and the checkpoint's copy of
the state, for every method; a run that does not fit is refused with exit 2 before anything is written, and a
MemoryError that still escapes a run is one error line (exit 2, as the check's refusal), the folder lock released.

Through the real command line under ``ulimit -v`` (the probe's command), and in-process with the available memory
monkeypatched (:func:`tlsph.driver.runner._available_memory`)."""

from __future__ import annotations

import fcntl
import json
import os
import shlex
import subprocess
import sys

import numpy as np
import pytest

from test_cli_errors import assert_bad
from tlsph.body.geometry import bar_mesh
from tlsph.config import derive, load_config
from tlsph.driver import runner
from tlsph.errors import InputError
from tlsph.physics import regularisation as rg
from tlsph.problem import observers

ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1"}
GiB = 2**30
# the probe's run: 20001 elements, l = 60 mm, truncation 10: the support spans the bar, 20001^2 weight entries
HUGE_NONLOCAL = {"geometry.n_x": 20001, "solver.regularisation": "nonlocal", "material.nonlocal_length": 60.0,
                 "material.nonlocal_truncation": 10.0}
SHORT = {"output.end_time": 0.2, "output.times": [0.2], "output.report_time": 0.2}
ULIMIT_KB = 4_000_000  # `ulimit -v 4000000`: 3.8 GiB of address space, far below the 18 GiB the weights need


def _sets(overrides: dict) -> list[str]:
    return [a for k, v in overrides.items() for a in ("--set", f"{k}={v}")]


def _under_ulimit(code: str, timeout: float = 180) -> subprocess.CompletedProcess:
    """``python -c code`` in a shell that set ``ulimit -v`` first."""
    cmd = f"ulimit -v {ULIMIT_KB}; exec {shlex.quote(sys.executable)} -c {shlex.quote(code)}"
    return subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, env=ENV, timeout=timeout,
                          check=False)


def _cli_code(args: list[str], no_check: bool = False) -> str:
    pre = "import tlsph.driver.runner as r; r._available_memory = lambda: None\n" if no_check else ""
    return pre + f"from tlsph.cli.main import main\nraise SystemExit(main({args!r}))\n"


def _lock_is_free(folder) -> bool:
    fd = os.open(folder / ".lock", os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except BlockingIOError:
        return False
    finally:
        os.close(fd)


# -- what is counted -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n,ell,c,weight", [
    (101, 2.5, 3.0, "gauss"), (801, 2.5, 3.0, "bell"), (1001, 0.3, 3.0, "gauss"),  # interior rows and the ends
    (101, 60.0, 10.0, "gauss"),  # the support spans the bar: n^2
    (201, 1.0, 1.0, "gauss"), (101, 0.3, 3.0, "bell"),  # reach below one element: n entries (the identity)
])
def test_entry_count_is_the_number_of_weights_built(n, ell, c, weight):
    mesh = bar_mesh(200.0, n)
    p = rg.NonlocalParams(ell, weight, c)
    built = len(rg.weights(mesh.centres, np.full(n, mesh.dx), p).data)
    assert rg.entry_count(n, p.radius / mesh.dx) == built


def test_the_estimate_counts_the_nonlocal_weights():
    cfg = load_config("fe-101", HUGE_NONLOCAL)
    parts = runner.memory_needs(cfg)
    b, what = parts["nonlocal weights"]
    assert b >= 40 * 20001**2  # 41 B per entry while they are built (measured)
    assert str(20001**2) in what and "material.nonlocal_length" in what and "material.nonlocal_truncation" in what
    local = runner.memory_needs(load_config("fe-101", {"geometry.n_x": 20001}))
    assert "nonlocal weights" not in local
    need = sum(b for b, _ in parts.values())
    assert need > 17 * GiB and sum(b for b, _ in local.values()) < 0.1 * GiB


@pytest.mark.parametrize("case", ["sph-1d-101", "sph-3d-101", "fe-101"])
def test_every_method_counts_history_profiles_and_checkpoint(case):
    cfg = load_config(case)
    d = derive(cfg)
    parts = runner.memory_needs(cfg, d)
    for name in ("history", "profiles", "checkpoint"):
        assert parts[name][0] > 0, name
    model = runner.KINDS["bar"].models[cfg.solver.method]
    g = cfg.geometry
    assert set(model.memory_parts(g.n_x, g.dimension, d.n_particles, d.lam)) <= set(parts)
    if cfg.solver.method == "sph":
        assert parts["neighbour list"][0] > 0 and parts["neighbour table"][0] > 0
    assert ("particle snapshots" in parts) is (cfg.output.vtk and cfg.solver.method == "sph")
    assert parts["checkpoint"][0] == 2 * model.state_bytes(g.dimension) * d.n_particles


def test_history_rows_follow_the_steps_and_the_stride():
    base = {"geometry.n_x": 2001, "output.end_time": 100.0, "output.times": [100.0], "output.report_time": 100.0}
    every = runner.memory_needs(load_config("fe-101", base))["history"][0]
    tenth = runner.memory_needs(load_config("fe-101", {**base, "output.history_stride": 10}))["history"][0]
    longer = runner.memory_needs(load_config("fe-101", {**base, "output.end_time": 200.0,
                                                        "output.times": [200.0], "output.report_time": 200.0}))
    assert 9 < every / tenth < 10.1 and 1.9 < longer["history"][0] / every < 2.1


def test_snapshots_grow_with_the_output_times_and_vtk_off_has_none():
    few = runner.memory_needs(load_config("sph-3d-101"))
    times = [0.01 * i for i in range(1, 201)]
    many = runner.memory_needs(load_config("sph-3d-101", {"output.times": times, "output.report_time": 1.0}))
    assert many["particle snapshots"][0] == pytest.approx(few["particle snapshots"][0] * 200 / 4)
    assert "particle snapshots" not in runner.memory_needs(load_config("sph-3d-101", {"output.vtk": False}))


# -- refusals --------------------------------------------------------------------------------------------------------


def test_check_memory_refuses_nonlocal_weights_beyond_the_memory(monkeypatch):
    monkeypatch.setattr(runner, "_available_memory", lambda: 8 * GiB)
    with pytest.raises(InputError) as info:
        runner.check_memory(load_config("fe-101", HUGE_NONLOCAL))
    e = info.value
    assert e.key == "geometry.n_x" and e.value == 20001
    assert "GiB are available" in e.allowed and "nonlocal weights" in e.allowed
    assert "material.nonlocal_length" in e.allowed and "material.nonlocal_truncation" in e.allowed
    # a reach of a few elements fits
    runner.check_memory(load_config("fe-101", {**HUGE_NONLOCAL, "material.nonlocal_length": 0.5,
                                               "material.nonlocal_truncation": 3.0}))


def test_check_memory_refuses_a_history_beyond_the_memory(monkeypatch):
    # 2e5 elements to 1000 L/c_e: about 1.4e8 steps, a history row each; the model itself needs 0.1 GiB
    monkeypatch.setattr(runner, "_available_memory", lambda: 16 * GiB)
    cfg = load_config("fe-101", {"geometry.n_x": 200_000, "output.end_time": 1000.0, "output.times": [1000.0],
                                 "output.report_time": 1000.0})
    with pytest.raises(InputError) as info:
        runner.check_memory(cfg)
    assert "history" in info.value.allowed and "output.history_stride" in info.value.allowed
    runner.check_memory(load_config("fe-101", {"geometry.n_x": 200_000, "output.end_time": 1000.0,
                                               "output.times": [1000.0], "output.report_time": 1000.0,
                                               "output.history_stride": 100_000}))


def test_check_memory_refuses_snapshots_beyond_the_memory(monkeypatch):
    monkeypatch.setattr(runner, "_available_memory", lambda: 4 * GiB)
    times = [round(0.0005 * i, 4) for i in range(1, 4001)]
    ov = {"geometry.n_t": 12, "output.times": times, "output.report_time": 1.0}
    with pytest.raises(InputError) as info:
        runner.check_memory(load_config("sph-3d-101", ov))
    assert "particle snapshots" in info.value.allowed and "output.vtk" in info.value.allowed
    runner.check_memory(load_config("sph-3d-101", {**ov, "output.vtk": False}))


def test_cli_refuses_the_probe_run_under_ulimit_before_writing(tmp_path):
    """The probe's command: exit 2 naming the keys, no traceback, no folder (it was a MemoryError and a .lock)."""
    out = tmp_path / "o"
    args = ["run", "fe-101", *_sets(HUGE_NONLOCAL), "--out", str(out)]
    r = _under_ulimit(_cli_code(args))
    err = assert_bad(r, "geometry.n_x = 20001", "GiB are available", "nonlocal weights", "material.nonlocal_length",
                     "material.nonlocal_truncation", "ulimit -v")
    assert "MemoryError" not in err
    assert not out.exists()


# -- a MemoryError that escapes the estimate -------------------------------------------------------------------------


@pytest.mark.slow  # a real resource (tmpfs, a LocalCluster, ulimit -v): seconds each
def test_cli_memory_error_that_escapes_is_one_line(tmp_path):
    """With the check blinded (no memory known), numpy's MemoryError of the weights under ulimit -v: one line, exit
    2, no traceback, no summary.json; the lock file may stay, unheld."""
    out = tmp_path / "o"
    r = _under_ulimit(_cli_code(["run", "fe-101", *_sets({**HUGE_NONLOCAL, **SHORT}), "--out", str(out)],
                                no_check=True))
    both = r.stdout + r.stderr
    assert r.returncode == 2 and "Traceback" not in both, both
    errors = [line for line in r.stderr.splitlines() if line.startswith("tlsph: error: ")]
    assert len(errors) == 1 and r.stderr.strip().splitlines()[-1] == errors[0], both  # (after the run's info lines)
    for piece in ("geometry.n_x = 20001", "ran out of memory", "MemoryError", "no summary.json",
                  "material.nonlocal_length"):
        assert piece in errors[0], both
    assert not (out / "summary.json").exists()
    assert _lock_is_free(out)


def _raise_memory(*args, **kwargs):
    raise MemoryError("Unable to allocate 2.98 GiB for an array with shape (400040001,) and data type int64")


@pytest.mark.parametrize("where", ["building", "running", "writing"])
def test_memory_error_of_a_run_is_an_input_error_and_frees_the_lock(tmp_path, monkeypatch, where):
    monkeypatch.setattr(runner, "_available_memory", lambda: None)
    if where == "building":
        monkeypatch.setattr(rg, "weights", _raise_memory)
    elif where == "running":
        monkeypatch.setattr(observers.History, "observe", _raise_memory)
    else:
        monkeypatch.setattr(runner, "write_result", _raise_memory)
    out = tmp_path / "o"
    cfg = load_config("fe-101", {"solver.regularisation": "nonlocal", "material.nonlocal_length": 2.5, **SHORT})
    with pytest.raises(InputError) as info:
        runner.run(cfg, out=out)
    e = info.value
    assert e.key == "geometry.n_x" and "ran out of memory" in e.allowed and "Unable to allocate" in e.allowed
    assert ("writing the result" in e.allowed) is (where == "writing")
    assert not (out / "summary.json").exists()
    assert _lock_is_free(out)
    monkeypatch.undo()
    assert runner.run(cfg, out=out).summary["status"] == "complete"  # the folder is usable at once


def test_memory_error_without_a_folder_is_an_input_error(monkeypatch):
    monkeypatch.setattr(runner, "_available_memory", lambda: None)
    monkeypatch.setattr(rg, "weights", _raise_memory)
    cfg = load_config("fe-101", {"solver.regularisation": "nonlocal", "material.nonlocal_length": 2.5, **SHORT})
    with pytest.raises(InputError, match="ran out of memory while setting up or running"):
        runner.run(cfg, write=False)


# -- the estimate against a real run ----------------------------------------------------------------------------------

_MEASURE = r'''
import json, sys
from tlsph.config import load_config
from tlsph.driver import runner
def status(field):
    for line in open("/proc/self/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024
short = {"output.end_time": 0.05, "output.times": [0.05], "output.report_time": 0.05}
out = []
for i, (case, ov) in enumerate(json.loads(sys.argv[1])):
    runner.run(case, short, out=sys.argv[2] + f"/warm{i}")  # compiled kernels and the first allocations
    cfg = load_config(case, ov)
    need = sum(b for b, _ in runner.memory_needs(cfg).values())
    base = status("VmRSS")
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # resets VmHWM, the peak resident set
    runner.run(cfg, out=sys.argv[2] + f"/run{i}")
    out.append({"need": need, "grew": status("VmHWM") - base})
print(json.dumps(out))
'''


@pytest.mark.slow  # a real resource (tmpfs, a LocalCluster, ulimit -v): seconds each
def test_a_run_that_passes_the_check_fits(tmp_path):
    """What a run allocates at its peak (its resident set, measured) stays within what the check lets it use,
    estimate / MEMORY_MARGIN: nonlocal FE with 4e6 weight entries, and a 3D SPH bar at lambda 3.25."""
    runs = [("fe-101", {"geometry.n_x": 2001, "solver.regularisation": "nonlocal", "material.nonlocal_length": 60.0,
                        "material.nonlocal_truncation": 10.0, **SHORT}),
            ("sph-3d-101", {"geometry.n_t": 6, "solver.lambda": 3.25, **SHORT})]
    r = subprocess.run([sys.executable, "-c", _MEASURE, json.dumps(runs), str(tmp_path)], capture_output=True,
                       text=True, env=ENV, timeout=300, check=False)
    assert r.returncode == 0, r.stderr[-3000:]
    for (case, _), m in zip(runs, json.loads(r.stdout.strip().splitlines()[-1])):
        assert m["grew"] <= m["need"] / runner.MEMORY_MARGIN, (case, m)
        assert m["need"] <= 4 * m["grew"] + 64 * 2**20, (case, m)  # and not far above it


def test_a_1d_bars_parts_name_only_the_keys_it_has():
    """A 1D bar has no geometry.n_t: its neighbour list and particles name geometry.n_x alone; a 3D bar both."""
    one = runner.memory_needs(load_config("sph-1d-101"))
    three = runner.memory_needs(load_config("sph-3d-101"))
    for part in ("neighbour list", "particles"):
        assert "geometry.n_t" not in one[part][1] and "geometry.n_x" in one[part][1], one[part][1]
        assert "geometry.n_x, geometry.n_t" in three[part][1], three[part][1]
