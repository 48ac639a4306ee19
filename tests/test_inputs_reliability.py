"""Inputs that pass the type checks but are unsafe or make no sense are refused with a message naming the key,
the value and what is allowed (issue 16, items 6 and 7).

* paths: ``case`` is an identifier (it names ``runs/<case>``), an empty ``--out`` is refused, nothing is written
  outside the folder the user named;
* scales: ``geometry.length`` in [1e-3, 1e6] mm, h at most a quarter of the bar, ``load.velocity`` below the wave
  speed c_e, a time step that does not vanish, and sizes beyond the free memory or the address-space limit
  (``ulimit -v``).

A handful go through the real command line (exit 2, one ``tlsph: error:`` line, no traceback); the rest are
checked in-process.
"""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys

import pytest

import cli_process

from tlsph.config import derive, load_config, make_config
from tlsph.config.messages import LENGTH_RANGE
from tlsph.driver import runner
from tlsph.errors import InputError, InputErrors
from tlsph.plan import cases

ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1"}
SHORT = ["--set", "output.end_time=0.1", "--set", "output.times=[0.1]", "--set", "output.report_time=0.1"]


def cli(*args: str, cwd=None, preexec_fn=None, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m tlsph.cli.main ARGS`` in a child process (tests/cli_process.py; a new interpreter where
    ``preexec_fn`` sets limits on it)."""
    if preexec_fn is None:
        return cli_process.run(args, cwd=cwd, env=ENV, timeout=timeout)
    return subprocess.run([sys.executable, "-m", "tlsph.cli.main", *args], capture_output=True, text=True, cwd=cwd,
                          env=ENV, timeout=timeout, preexec_fn=preexec_fn, check=False)


def assert_bad(r: subprocess.CompletedProcess, *expected: str) -> str:
    both = r.stdout + r.stderr
    assert "Traceback" not in both, both
    assert r.returncode == 2, both
    err = r.stderr.strip()
    assert err.startswith("tlsph: error: ") and len(err.splitlines()) == 1, both
    for piece in expected:
        assert piece in err, f"{piece!r} not in {err!r}"
    return err


def error_of(spec, overrides=None) -> InputError:
    with pytest.raises((InputError, InputErrors)) as info:
        load_config(spec, overrides)
    e = info.value
    errs = e.errors if isinstance(e, InputErrors) else [e]
    assert len(errs) == 1, [str(x) for x in errs]
    return errs[0]


def files_under(path) -> list[str]:
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


# -- item 6: paths ---------------------------------------------------------------------------------------------------

CASE_RULE = "must be an identifier"


@pytest.mark.parametrize("name", ["../x", "a/b", "/abs", ".hidden", "..", ".", "", " x", "x y", "-x", "_x",
                                  "a\\b", "caf\u00e9", "x\n", "a" * 129])
def test_bad_case_names_are_refused(name):
    err = error_of("sph-1d-201", {"case": name})
    assert err.key == "case" and err.value == name
    assert CASE_RULE in err.allowed and "a letter or digit first" in err.allowed and "'.', '_' or '-'" in err.allowed


@pytest.mark.parametrize("name", ["x", "0", "run-1.2_b", "A.b-c_d", "a" * 128])
def test_identifiers_are_case_names(name):
    assert load_config("sph-1d-201", {"case": name}).case == name


def test_every_shipped_case_name_is_an_identifier():
    for name in cases.REGISTRY:
        assert load_config(name).case == name


def test_case_in_a_toml_file_and_a_leading_dot_file_name(tmp_path):
    (tmp_path / "ab.toml").write_text('case = "a/b"\n[solver]\nlambda = 1.3\n')
    (tmp_path / ".hidden.toml").write_text("[solver]\nlambda = 1.3\n")
    (tmp_path / "ok.toml").write_text("[solver]\nlambda = 1.3\n")
    assert error_of(tmp_path / "ab.toml").value == "a/b"
    assert error_of(tmp_path / ".hidden.toml").value == ".hidden"  # the case of a file without one: its stem
    assert load_config(tmp_path / "ok.toml").case == "ok"
    with pytest.raises(InputErrors):
        make_config({"case": "../../etc", "solver": {"lambda": 1.3}})


def test_cli_case_with_a_separator_writes_nothing(tmp_path):
    assert_bad(cli("run", "fe-101", "--set", "case=../x", *SHORT, cwd=tmp_path), "case = '../x'", CASE_RULE)
    assert_bad(cli("show", "sph-1d-201", "--set", "case=.x", cwd=tmp_path), "case = '.x'", CASE_RULE)
    (tmp_path / "ab.toml").write_text('case = "a/b"\n[solver]\nlambda = 1.3\n')
    assert_bad(cli("run", "ab.toml", cwd=tmp_path), "case = 'a/b'", CASE_RULE)
    assert files_under(tmp_path) == ["ab.toml"]


def test_in_process_run_with_a_bad_case_writes_nothing(tmp_path):
    with pytest.raises(InputErrors):
        runner.run("fe-101", {"case": "../x"}, out=tmp_path / "o")
    assert files_under(tmp_path) == []


@pytest.mark.parametrize("out", ["", " ", "\t", None])
def test_prepare_out_refuses_an_empty_path(out, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError) as info:
        runner.prepare_out(out)
    assert info.value.key == "--out" and "must name a folder" in info.value.allowed
    assert files_under(tmp_path) == []


def test_prepare_out_makes_the_named_folder(tmp_path):
    assert runner.prepare_out(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert files_under(tmp_path) == ["a", "a/b"]  # the write probe is gone


@pytest.mark.parametrize("args", [["reproduce", "--quick", "--out", ""], ["calibrate", "--fit", "--quick", "--out", ""],
                                  ["calibrate", "--material-length", "2", "--no-verify", "--out", " "],
                                  ["sensitivity", "--quick", "--out", ""]])
def test_cli_empty_out_is_refused(args, tmp_path):
    assert_bad(cli(*args, cwd=tmp_path), "--out = ", "must name a folder")
    assert files_under(tmp_path) == []


def test_cli_run_empty_out_is_refused(tmp_path):
    assert_bad(cli("run", "fe-101", *SHORT, "--quiet", "--out", "", cwd=tmp_path), "--out = ''", "must name a folder")
    assert_bad(cli("run", "fe-101", *SHORT, "--quiet", "--out", "  ", cwd=tmp_path), "--out = '  '")
    assert files_under(tmp_path) == []


# -- item 7: scales --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ["sph-1d-201", "fe-101", "sph-3d-101"])
@pytest.mark.parametrize("length", [1e-300, 1e-4, 2e6, 1e300])
def test_length_outside_the_range_is_refused(case, length):
    err = error_of(case, {"geometry.length": length})
    assert err.key == "geometry.length" and err.value == length
    assert "allowed: 0.001 <= geometry.length <= 1e+06" in err.allowed


@pytest.mark.parametrize("case", ["sph-1d-201", "fe-101", "sph-3d-101"])
@pytest.mark.parametrize("length", LENGTH_RANGE)
def test_length_at_the_ends_of_the_range_loads(case, length):
    cfg = load_config(case, {"geometry.length": length})
    d = derive(cfg)
    assert d.dp > 0 and d.dt_max > 0 and d.t_c > 0


@pytest.mark.parametrize("args,key,value", [
    (["sph-1d-201", "--set", "geometry.length=1e-300"], "geometry.length", "1e-300"),
    (["fe-101", "--set", "geometry.length=1e300"], "geometry.length", "1e+300"),
    (["sph-1d-201", "--set", "load.velocity=7e6"], "load.velocity", "7000000.0"),
    (["sph-1d-201", "--set", "solver.lambda=60"], "solver.lambda", "60.0"),
])
def test_cli_scales(args, key, value, tmp_path):
    assert_bad(cli("show", *args), f"{key} = {value}", "allowed: ")
    assert_bad(cli("run", *args, "--out", str(tmp_path / "o")), f"{key} = {value}")
    assert files_under(tmp_path) == []


def test_h_at_most_a_quarter_of_the_bar():
    assert load_config("sph-1d-201", {"solver.h": 50.0}).solver.h == 50.0
    err = error_of("sph-1d-201", {"solver.h": 50.1})
    assert err.key == "solver.h" and "must be <= geometry.length/4 = 50 mm" in err.allowed
    assert load_config("sph-1d-201", {"solver.lambda": 201 / 4}).solver.lambda_ == 50.25
    err = error_of("sph-1d-201", {"solver.lambda": 51})
    assert err.key == "solver.lambda" and "allowed: 1 <= solver.lambda <= geometry.n_x/4 = 50.25" in err.allowed
    # the bound follows the bar: fewer particles, a shorter bar
    assert error_of("sph-3d-101", {"geometry.n_x": 4}).key == "solver.lambda"  # 1.3 dp > length/4
    assert error_of("sph-1d-201", {"solver.h": 3.0, "geometry.length": 10.0}).key == "solver.h"
    # FE has no kernel: its element length is not bounded by this
    assert load_config("fe-101", {"geometry.n_x": 3}).geometry.n_x == 3


def test_velocity_below_the_wave_speed():
    c_e = derive(load_config("fe-101")).c_e
    for case in ("fe-101", "sph-1d-201"):
        for v in (c_e, 1.0001 * c_e, 1e300):
            err = error_of(case, {"load.velocity": v})
            assert err.key == "load.velocity" and err.value == v
            assert f"c_e = sqrt(M/rho) = {c_e:.6g} mm/s" in err.allowed and "allowed: 0 < load.velocity <" in err.allowed
        assert load_config(case, {"load.velocity": 0.999 * c_e}).load.velocity == 0.999 * c_e
    # the wave speed follows the material: a soft material makes the default velocity too fast
    err = error_of("fe-101", {"material.young": 1.0})
    assert err.key == "load.velocity" and "material.young = 1" in err.allowed


def test_a_vanishing_time_step_is_refused():
    err = error_of("sph-1d-201", {"solver.cfl": 5e-324})
    assert err.key == "solver.cfl" and "time step" in err.allowed


def test_a_velocity_whose_strain_underflows_is_refused():
    err = error_of("fe-101", {"load.velocity": 5e-324})
    assert err.key == "load.velocity" and "underflows to 0" in err.allowed
    assert load_config("fe-101", {"load.velocity": 1e-300}).load.velocity == 1e-300


@pytest.mark.parametrize("method", ["[]", "{a = 1}", "1", "'other'"])
def test_a_solver_method_that_is_no_method_name(method):
    err = error_of("sph-1d-201", [f"solver.method={method}"])
    assert err.key == "solver.method" and "must be 'sph' or 'fe'" in err.allowed


# -- item 7: memory --------------------------------------------------------------------------------------------------


def _vmsize() -> int:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmSize:"))


def test_available_memory_honours_the_address_space_limit(monkeypatch):
    free = runner._available_memory()
    limit = _vmsize() + 2**30  # a soft limit 1 GiB above what the process uses now
    monkeypatch.setattr(resource, "getrlimit", lambda which: (limit, resource.RLIM_INFINITY))
    avail = runner._available_memory()
    assert avail is not None and avail <= 2**30 and (free is None or avail <= free)
    assert avail > 2**30 - 256 * 2**20  # VmSize read at about the same moment
    monkeypatch.setattr(resource, "getrlimit", lambda which: (_vmsize() // 2, resource.RLIM_INFINITY))
    assert runner._available_memory() == 0  # a limit below the address space in use: nothing is left
    monkeypatch.setattr(resource, "getrlimit", lambda which: (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
    if free is not None:  # no limit: MemAvailable (which moves a little)
        assert abs(runner._available_memory() - free) < 2**30


def test_check_memory_refuses_beyond_the_limit(monkeypatch):
    # the lambda 3.25 bar needs about 0.6 GiB (the neighbour list at 7 B per pair, and its build): 512 MiB are too few
    cfg = load_config("sph-3d-201", {"solver.lambda": 3.25})
    monkeypatch.setattr(resource, "getrlimit", lambda which: (_vmsize() + 2**29, resource.RLIM_INFINITY))
    with pytest.raises(InputError) as info:
        runner.check_memory(cfg)
    e = info.value
    assert e.key == "geometry.n_x" and e.value == 201 and "ulimit -v" in e.allowed and "GiB are available" in e.allowed
    runner.check_memory(load_config("fe-101"))  # a small run fits


def test_cli_run_under_ulimit_v(tmp_path):
    def limit():  # like `ulimit -v 2097152` (2 GiB) in the shell that starts tlsph
        resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, resource.getrlimit(resource.RLIMIT_AS)[1]))

    # the lambda 3.25 bar fits in 2 GiB now (7 B per pair); the same bar with a section of 21 x 21 does not
    err = assert_bad(cli("run", "sph-3d-201", "--set", "solver.lambda=3.25", "--set", "geometry.n_t=21", "--out",
                         str(tmp_path / "o"), preexec_fn=limit), "geometry.n_x = 201", "ulimit -v")
    avail = float(re.search(r"but ([0-9.]+) GiB are available", err).group(1))
    assert avail <= 2.0
    assert files_under(tmp_path) == []
