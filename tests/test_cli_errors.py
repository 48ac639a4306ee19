"""Bad input through the real command line: one message naming the key, the value and what is allowed, exit 2.

Every test runs ``python -m tlsph.cli.main`` in a child process (forked from one that has done the imports:
tests/cli_process.py), as a user would, and checks the exit status, that the
message on stderr names the key, the value and what is allowed, and that no traceback is printed. Also: the
commands that run no solver answer in under 2 s and import no solver code.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

import cli_process

ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1"}


def cli(*args: str, cwd=None, timeout: float = 60, fresh: bool = False) -> subprocess.CompletedProcess:
    """``python -m tlsph.cli.main ARGS`` in a child process (tests/cli_process.py; ``fresh``: a new interpreter)."""
    return cli_process.run(args, cwd=cwd, env=ENV, timeout=timeout, fresh=fresh)


def assert_bad(r: subprocess.CompletedProcess, *expected: str, lines: int | None = 1) -> str:
    """Exit 2, no traceback, and the stderr message contains every ``expected`` piece (key, value, allowed)."""
    both = r.stdout + r.stderr
    assert "Traceback" not in both, both
    assert r.returncode == 2, both
    err = r.stderr.strip()
    assert err.startswith("tlsph: error: "), both
    if lines is not None:
        assert len(err.splitlines()) == lines, err
    for piece in expected:
        assert piece in err, f"{piece!r} not in {err!r}"
    return err


def toml(tmp_path, text: str, name: str = "bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


SPH = "[solver]\nlambda = 1.3\n"  # a valid SPH solver section, so that only the mistake under test is reported


# -- unknown keys ----------------------------------------------------------------------------------------------------


def test_unknown_key_in_toml(tmp_path):
    p = toml(tmp_path, SPH + "[material]\nfoo = 1\n")
    assert_bad(cli("show", str(p)), "material.foo = 1", "unknown key", "[material] accepts: model, density, young")


def test_unknown_section_in_toml(tmp_path):
    p = toml(tmp_path, SPH + "[bogus]\nfoo = 1\n")
    assert_bad(cli("show", str(p)), "bogus = ", "unknown key", "geometry, material, load, solver, output")


def test_unknown_key_by_set():
    assert_bad(cli("show", "sph-1d-101", "--set", "load.speed=7e4"), "load.speed = 70000.0", "unknown key",
               "[load] accepts: velocity, ramp_time")


def test_override_not_key_value():
    assert_bad(cli("show", "sph-1d-101", "--set", "load.velocity"), "--set = 'load.velocity'", "must be key=value")


def test_override_key_without_section():
    assert_bad(cli("show", "sph-1d-101", "--set", "velocity=7e4"), "velocity = '7e4'", "section.key",
               "geometry, material, load, solver, output")


# -- wrong types ----------------------------------------------------------------------------------------------------


def test_wrong_type_string_for_number(tmp_path):
    p = toml(tmp_path, SPH + '[material]\ndensity = "heavy"\n')
    assert_bad(cli("show", str(p)), "material.density = 'heavy'", "must be a valid number")


def test_wrong_type_float_for_integer(tmp_path):
    p = toml(tmp_path, SPH + "[geometry]\nn_x = 10.5\n")
    assert_bad(cli("show", str(p)), "geometry.n_x = 10.5", "must be a valid integer")


def test_wrong_type_bool_for_integer():
    assert_bad(cli("show", "sph-1d-101", "--set", "geometry.n_x=true"), "geometry.n_x = True",
               "must be a valid integer")


def test_wrong_type_section_not_a_table(tmp_path):
    p = toml(tmp_path, "material = 1\n" + SPH)
    assert_bad(cli("show", str(p)), "material = 1", "must be a valid dictionary")


# -- non-finite numbers ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("key,literal,shown", [
    ("material.young", "nan", "nan"),
    ("load.velocity", "inf", "inf"),
    ("material.density", "-inf", "-inf"),
    ("output.report_time", "+inf", "inf"),
])
def test_non_finite_in_toml(tmp_path, key, literal, shown):
    sec, k = key.split(".")
    p = toml(tmp_path, SPH + f"[{sec}]\n{k} = {literal}\n")
    assert_bad(cli("show", str(p)), f"{key} = {shown}", "must be a finite number")


def test_non_finite_by_set():
    assert_bad(cli("show", "sph-1d-101", "--set", "material.young=nan"), "material.young = nan",
               "must be a finite number")


def test_non_finite_in_list():
    assert_bad(cli("show", "sph-1d-101", "--set", "output.times=[0.5, nan]"), "output.times.1 = nan",
               "must be a finite number")


@pytest.mark.parametrize("key,value", [("material.young", "1e308"), ("material.density", "5e-324"),
                                       ("geometry.length", "1e-320")])
def test_finite_values_whose_scales_overflow(key, value):
    # finite inputs whose wave speed or time step overflow or vanish: refused, not a ZeroDivisionError
    assert_bad(cli("show", "sph-3d-101", "--set", f"{key}={value}"), "must be finite and positive",
               "physical range")


# -- out-of-range values ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("value,shown", [("0", "0"), ("-1.5e-9", "-1.5e-09")])
def test_density_not_positive(value, shown):
    assert_bad(cli("show", "sph-1d-101", "--set", f"material.density={value}"), f"material.density = {shown}",
               "greater than 0", "allowed: 0 < material.density")


@pytest.mark.parametrize("value,bound", [("0.5", "less than 0.5"), ("0.7", "less than 0.5"),
                                         ("-1", "greater than -1"), ("-1.5", "greater than -1")])
def test_poisson_outside_open_interval(value, bound):
    assert_bad(cli("show", "sph-1d-101", "--set", f"material.poisson={value}"), f"material.poisson = {value}",
               bound, "allowed: -1 < material.poisson < 0.5")


@pytest.mark.parametrize("value", ["0.01", "0.022"])
def test_eps_f_not_above_eps_i(value):
    assert_bad(cli("show", "sph-1d-101", "--set", f"material.eps_f={value}"), f"material.eps_f = {value}",
               "must be greater than material.eps_i = 0.022")


@pytest.mark.parametrize("value,bound", [("0", "greater than 0"), ("-0.1", "greater than 0"),
                                         ("1.5", "less than or equal to 1")])
def test_cfl_outside_0_1(value, bound):
    assert_bad(cli("show", "fe-101", "--set", f"solver.cfl={value}"), f"solver.cfl = {value}", bound,
               "allowed: 0 < solver.cfl <= 1")


def test_cfl_one_is_allowed():
    r = cli("show", "fe-101", "--set", "solver.cfl=1")
    assert r.returncode == 0, r.stderr
    assert "cfl = 1" in r.stdout


# -- keys of the other solver method ---------------------------------------------------------------------------------


def test_sph_key_on_an_fe_case_is_refused(tmp_path):
    out = tmp_path / "o"
    assert_bad(cli("run", "fe-101", "--set", "solver.av_alpha=0.5", "--out", str(out)), "solver.av_alpha = 0.5",
               "applies to solver.method = 'sph' only",
               "with method 'fe', [solver] accepts: method, cfl, regularisation, bulk_viscosity, bulk_q1, bulk_q2, "
               "bulk_viscosity_in_tension")
    assert not out.exists()


def test_fe_key_on_an_sph_case_is_refused(tmp_path):
    out = tmp_path / "o"
    assert_bad(cli("run", "sph-1d-101", "--set", "solver.bulk_q1=2", "--out", str(out)), "solver.bulk_q1 = 2",
               "applies to solver.method = 'fe' only",
               "with method 'sph', [solver] accepts: method, cfl, h, lambda, kernel, regularisation, av_alpha, "
               "av_beta, hourglass, xsph")
    assert not out.exists()


def test_key_of_the_other_method_in_toml(tmp_path):
    p = toml(tmp_path, '[solver]\nmethod = "fe"\nlambda = 1.3\nxsph = 0.5\n')
    assert_bad(cli("show", str(p)), "solver.lambda = 1.3", "solver.xsph = 0.5",
               "applies to solver.method = 'sph' only", lines=2)


def test_unknown_solver_key_lists_the_keys_of_the_method():
    assert_bad(cli("show", "fe-101", "--set", "solver.foo=1"), "solver.foo = 1",
               "unknown key; with method 'fe', [solver] accepts: method, cfl, regularisation, bulk_viscosity")


def _solver_keys(stdout: str) -> list[str]:
    """The keys of the [solver] table that ``tlsph show`` prints."""
    table = stdout.split("[solver]\n", 1)[1].split("\n\n", 1)[0]
    return [line.split(" = ")[0] for line in table.splitlines()]


def test_show_lists_only_the_keys_of_the_method():
    fe = cli("show", "fe-101")
    assert fe.returncode == 0, fe.stderr
    assert _solver_keys(fe.stdout) == ["method", "cfl", "regularisation", "bulk_viscosity", "bulk_q1", "bulk_q2",
                                       "bulk_viscosity_in_tension", "energy_tolerance"]
    for key in ("av_alpha", "hourglass", "lambda =", "kernel"):
        assert key not in fe.stdout, key
    assert "cfl = 0.9" in fe.stdout
    assert "# nodes: 102; free: 100; driven (the two ends): 2" in fe.stdout
    sph = cli("show", "sph-1d-201")
    assert sph.returncode == 0, sph.stderr
    assert _solver_keys(sph.stdout) == ["method", "cfl", "lambda", "kernel", "regularisation", "av_alpha", "av_beta",
                                        "hourglass", "xsph", "energy_tolerance"]
    assert "bulk_q1" not in sph.stdout and "bulk_viscosity" not in sph.stdout
    assert "lambda = 1.3" in sph.stdout and "cfl = 0.8" in sph.stdout
    assert "# free particles: 201; driven: 6" in sph.stdout


def test_show_sph_3d_particle_counts():
    r = cli("show", "sph-3d-201")
    assert r.returncode == 0, r.stderr
    assert "# free particles: 24321; driven: 726" in r.stdout  # 201 x 11 x 11; 2 x 3 layers x 11 x 11


def test_set_method_fe_on_an_sph_case():
    r = cli("show", "sph-1d-201", "--set", "solver.method=fe")
    assert r.returncode == 0, r.stderr
    fe = cli("show", "fe-201")
    assert _solver_keys(r.stdout) == _solver_keys(fe.stdout)  # the case's lambda is gone
    assert 'method = "fe"' in r.stdout and "cfl = 0.9" in r.stdout
    assert _hash("sph-1d-201", "--set", "solver.method=fe") == _hash("fe-201")  # the same run as the FE case


def _hash(*args: str) -> str:
    r = cli("show", *args)
    assert r.returncode == 0, r.stderr
    return r.stdout.split("config hash ", 1)[1].split()[0]


def test_hash_ignores_output_keys():
    base = _hash("sph-1d-201")
    for ov in ("output.end_time=3", "output.times=[0.5, 1.5]", "output.vtk=true", "output.history_stride=5"):
        assert _hash("sph-1d-201", "--set", ov) == base, ov
    assert _hash("sph-1d-201", "--set", "load.velocity=7e4") != base


# -- h and lambda ----------------------------------------------------------------------------------------------------


def test_both_h_and_lambda_by_set():
    assert_bad(cli("show", "sph-1d-101", "--set", "solver.h=3", "--set", "solver.lambda=1.3"), "solver.h = 3",
               "give solver.h or solver.lambda, not both", "lambda = 1.3")


def test_both_h_and_lambda_in_toml(tmp_path):
    # one message, even though h would also be below dp
    p = toml(tmp_path, "[solver]\nh = 0.5\nlambda = 1.3\n")
    assert_bad(cli("show", str(p)), "solver.h = 0.5", "not both")


def test_neither_h_nor_lambda(tmp_path):
    p = toml(tmp_path, '[solver]\nmethod = "sph"\n')
    assert_bad(cli("show", str(p)), "solver.h = None", "needs exactly one of solver.h [mm] or solver.lambda")


def test_h_below_dp():
    # sph-1d-101: dp = 200/101 = 1.9802 mm; an h override replaces the case's lambda
    assert_bad(cli("show", "sph-1d-101", "--set", "solver.h=1.5"), "solver.h = 1.5", "must be >= dp", "1.9802 mm")


def test_lambda_below_one():
    assert_bad(cli("show", "sph-1d-101", "--set", "solver.lambda=0.8"), "solver.lambda = 0.8", "must be >= 1")


def test_h_not_positive():
    assert_bad(cli("show", "sph-1d-101", "--set", "solver.h=0"), "solver.h = 0", "allowed: 0 < solver.h")


# -- names that do not exist -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("key,value,allowed", [
    ("material.model", "plastic", "must be 'elastic', 'damage-linear' or 'damage-exponential'"),
    ("solver.method", "mpm", "must be 'sph' or 'fe'"),
    ("solver.kernel", "gauss", "must be 'cubic' or 'wendland'"),
])
def test_unknown_model(key, value, allowed):
    assert_bad(cli("show", "sph-1d-101", "--set", f"{key}={value}"), f"{key} = '{value}'", allowed)


def test_unknown_case():
    assert_bad(cli("show", "no-such-case"), "case = 'no-such-case'", "unknown case (see `tlsph cases`)")


def test_unknown_case_suggests_close_names():
    assert_bad(cli("run", "sph-1d-10"), "case = 'sph-1d-10'", "unknown case", "did you mean", "sph-1d-101")


def test_unknown_group():
    assert_bad(cli("cases", "--group", "nope"), "--group = 'nope'", "must be one of", "fe", "sph")


def test_threads_not_positive():
    assert_bad(cli("--threads", "0", "show", "fe-101"), "--threads = 0", "must be a positive integer")


def test_fe_in_3d():
    assert_bad(cli("show", "fe-101", "--set", "geometry.dimension=3"), "geometry.dimension = 3", "must be 1")


# -- files -----------------------------------------------------------------------------------------------------------


def test_missing_file(tmp_path):
    p = tmp_path / "missing.toml"
    assert_bad(cli("show", str(p)), f"config file = '{p}'", "cannot be read", "No such file or directory")


def test_directory_as_file(tmp_path):
    p = tmp_path / "folder.toml"
    p.mkdir()
    assert_bad(cli("run", str(p)), f"config file = '{p}'", "is a folder; give a regular file")  # (issue 29)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="running as root: chmod 000 does not stop root reading the file")
def test_unreadable_file(tmp_path):
    p = toml(tmp_path, SPH, "secret.toml")
    p.chmod(0)
    try:
        assert_bad(cli("show", str(p)), f"config file = '{p}'", "cannot be read", "Permission denied")
    finally:
        p.chmod(0o644)


def test_malformed_toml(tmp_path):
    p = toml(tmp_path, "[solver]\nlambda = 1.3\nh =\n")
    assert_bad(cli("show", str(p)), f"config file = '{p}'", "is not valid TOML", "line 3")


def test_not_utf8(tmp_path):
    p = tmp_path / "binary.toml"
    p.write_bytes(b"\xff\xfe[solver]\n")
    assert_bad(cli("show", str(p)), f"config file = '{p}'", "is not valid TOML", "utf-8")


# -- output folder and size ------------------------------------------------------------------------------------------


def test_unwritable_output_folder(tmp_path):
    # a folder below a regular file cannot be created, not even by root
    (tmp_path / "afile").write_text("")
    out = tmp_path / "afile" / "sub"
    assert_bad(cli("run", "sph-1d-101", "--quiet", "--out", str(out)), f"--out = '{out}'",
               "output folder is not writable")


def test_output_folder_is_a_file(tmp_path):
    out = tmp_path / "afile"
    out.write_text("keep")
    assert_bad(cli("run", "sph-1d-101", "--quiet", "--out", str(out)), f"--out = '{out}'", "not writable")
    assert out.read_text() == "keep"


def test_problem_too_large_for_memory(tmp_path):
    out = tmp_path / "big"
    t0 = time.perf_counter()
    r = cli("run", "sph-3d-201", "--set", "geometry.n_x=5000000", "--set", "geometry.n_t=50", "--out", str(out),
            timeout=30)
    wall = time.perf_counter() - t0
    assert_bad(r, "geometry.n_x = 5000000", "GiB", "are available", "use fewer particles")
    assert wall < 10, f"refusing a too-large problem took {wall:.1f} s: it must be refused before allocating"
    assert not out.exists()  # refused before the output folder is made


def test_run_reports_several_mistakes_at_once(tmp_path):
    p = toml(tmp_path, SPH + "[material]\ndensity = 0\npoisson = 0.5\n")
    err = assert_bad(cli("run", str(p), "--out", str(tmp_path / "o")), "material.density = 0",
                     "material.poisson = 0.5", lines=2)
    assert not (tmp_path / "o").exists()
    assert "allowed" in err


# -- commands that run no solver -------------------------------------------------------------------------------------


@pytest.mark.parametrize("args", [("cases",), ("show", "sph-3d-201"), ("cases", "--markdown")])
def test_fast_commands_under_2s(args):
    cli(*args, fresh=True)  # warm the file cache; the second call is what a user sees
    t0 = time.perf_counter()
    r = cli(*args, fresh=True)
    wall = time.perf_counter() - t0
    assert r.returncode == 0, r.stderr
    assert wall < 2.0, f"tlsph {' '.join(args)} took {wall:.2f} s"


@pytest.mark.parametrize("argv", [["show", "fe-101"], ["show", "sph-3d-201"], ["cases"], ["cases", "--markdown"]])
def test_fast_commands_import_no_solver(argv):
    code = (
        "import sys, io, contextlib\n"
        "from tlsph.cli.main import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    rc = main({argv!r})\n"
        "print(rc, [m for m in ('numba', 'h5py', 'scipy', 'matplotlib') if m in sys.modules])\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "0 []"
