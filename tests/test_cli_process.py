"""tests/cli_process.py, the forked child processes the CLI tests run in, gives what a fresh ``python -m`` gives: the
exit status, stdout, stderr, a traceback for an uncaught exception, the working folder and environment asked for, a
killed child on a timeout, and a child that cannot change its parent."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import cli_process


@pytest.fixture(scope="module")
def module(tmp_path_factory):
    """The environment of a module ``probe_mod`` on sys.path whose behaviour its argv picks (one zygote for all)."""
    tmp_path = tmp_path_factory.mktemp("probe_mod")
    (tmp_path / "probe_mod.py").write_text(
        "import os, sys, time\n"
        "a = sys.argv[1]\n"
        "if a == 'exit': print('out'); print('err', file=sys.stderr); sys.exit(int(sys.argv[2]))\n"
        "if a == 'raise': raise ValueError('boom')\n"
        "if a == 'where': print(os.getcwd()); print(os.environ.get('PROBE_VAR')); print(sys.argv)\n"
        "if a == 'sleep': time.sleep(60)\n"
        "if a == 'message': sys.exit('a message')\n"
        "if a == 'main': print(__name__)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    return env


@pytest.mark.parametrize("code", [0, 2, 130])
def test_the_exit_status_and_both_streams(module, code):
    r = cli_process.run(["exit", code], module="probe_mod", env=module)
    assert (r.returncode, r.stdout, r.stderr) == (code, "out\n", "err\n")
    assert r.args[1:3] == ["-m", "probe_mod"]


def test_an_uncaught_exception_prints_its_traceback_and_exits_1(module):
    r = cli_process.run(["raise"], module="probe_mod", env=module)
    assert r.returncode == 1 and "Traceback" in r.stderr and "ValueError: boom" in r.stderr


def test_sys_exit_with_a_message_prints_it_and_exits_1(module):
    r = cli_process.run(["message"], module="probe_mod", env=module)
    assert (r.returncode, r.stderr) == (1, "a message\n")


def test_the_folder_environment_and_argv_asked_for(module, tmp_path):
    r = cli_process.run(["where", "x y"], module="probe_mod", env={**module, "PROBE_VAR": "v"}, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == str(tmp_path) and lines[1] == "v" and lines[2].endswith("'where', 'x y']")
    assert os.getcwd() != str(tmp_path) and "PROBE_VAR" not in os.environ


def test_the_module_runs_as_main(module):
    assert cli_process.run(["main"], module="probe_mod", env=module).stdout == "__main__\n"


def test_a_timeout_kills_the_child_and_the_next_call_works(module):
    with pytest.raises(subprocess.TimeoutExpired):
        cli_process.run(["sleep"], module="probe_mod", env=module, timeout=1)
    assert cli_process.run(["exit", 3], module="probe_mod", env=module).returncode == 3


def test_the_cli_itself():
    r = cli_process.run(["cases", "--group", "nope"])
    assert r.returncode == 2 and r.stderr.startswith("tlsph: error: --group = 'nope'"), r.stderr
