"""Command-line basics (issue 18, items 1 and 4): ``--version``, ``python -m tlsph``, ``--threads`` after the
command, bench's ``--thread-counts``, ``--quiet`` / ``--verbose``, defaults in ``--help``, sensitivity writing into
its output folder, and ``tlsph view`` / ``tlsph compare`` (figures that decode, clear errors naming the folder).

Most tests call :func:`tlsph.cli.main.main` in this process (the solver compiles once); the entry points run as
subprocesses. The runs are tiny: sph-1d-101 with 51 particles, sph-2d-101 with 31 x 3, fe-101 with 51 elements.
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import numba
import pytest
from matplotlib.image import imread

from tlsph import _numba, log
import tlsph
from tlsph.cli import main as cli
from tlsph.errors import EXIT_CODES, exit_codes_markdown
from tlsph.io.folder import open_run
from tlsph.time import integrate
from tlsph.viz import view

ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1"}
SPH_1D = ["sph-1d-101", "--set", "geometry.n_x=51"]
SPH_2D = {"geometry.n_x": 31, "geometry.n_t": 3}
FE = {"geometry.n_x": 51}
SHORT = ["--set", "output.end_time=0.5", "--set", "output.times=[0.25,0.5]", "--set", "output.report_time=0.5"]


def entry(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tlsph", *args], capture_output=True, text=True, env=ENV,
                          timeout=timeout)


def main(capsys, *args: str) -> tuple[int, str, str]:
    rc = cli.main(list(args))
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def one_error(err: str, *pieces: str) -> None:
    """stderr is one line, ``tlsph: error: ...``, holding every piece."""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tlsph: error: "), err
    for piece in pieces:
        assert piece in lines[0], (piece, lines[0])


def decodes(path) -> None:
    img = imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100, img.shape


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Folders of a 1D SPH run, a 2D SPH run (with particles.vtkhdf), an FE run of the same bar and a 1D SPH run
    at another velocity."""
    root = tmp_path_factory.mktemp("runs")
    out = {"1d": root / "sph1d", "2d": root / "sph2d", "fe": root / "fe", "slow": root / "slow"}
    tlsph.run("sph-1d-101", {"geometry.n_x": 51}, out=out["1d"])
    tlsph.run("sph-2d-101", SPH_2D, out=out["2d"])
    tlsph.run("fe-101", FE, out=out["fe"])
    tlsph.run("sph-1d-101", {"geometry.n_x": 51, "load.velocity": 7e4}, out=out["slow"])
    return out


# -- entry points, version, help ---------------------------------------------------------------------------------


def test_version_through_python_m():
    r = entry("--version")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"tlsph {tlsph.__version__}"


def test_python_m_help_lists_the_commands_and_the_exit_codes():
    r = entry("--help")
    assert r.returncode == 0, r.stderr
    for word in ("run", "view", "compare", "reproduce", "--version", "--threads", "exit status:", "130"):
        assert word in r.stdout, word


def test_exit_codes_are_one_table_for_the_help_and_the_docs():
    """`tlsph --help` and docs/results.md list the statuses of tlsph.errors.EXIT_CODES, each with its meaning."""
    doc = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
    block = re.search(r"  <!-- exit-codes -->\n(.*?)  <!-- /exit-codes -->\n", doc, re.S)
    assert block and block.group(1) == exit_codes_markdown("  "), "docs/results.md's exit-code table is stale"
    help_text = " ".join(entry("--help").stdout.split())
    for code, meaning in EXIT_CODES:
        assert f"{code} {meaning}" in help_text, code
    assert [c for c, _ in EXIT_CODES] == [0, 1, 2, 130, 143]
    assert cli.EXIT_INPUT == 2 and cli.EXIT_FAILED == 1


def test_help_shows_defaults(capsys):
    for argv, expected in ((["sensitivity", "--help"], "(default: runs/sensitivity)"),
                           (["view", "--help"], "(default: omega)"),
                           (["compare", "--help"], "(default: omega)")):
        with pytest.raises(SystemExit) as e:
            cli.main(argv)
        assert e.value.code == 0
        out = capsys.readouterr().out
        assert expected in " ".join(out.split()), (argv, out)
        assert "(default: None)" not in out and "(default: False)" not in out  # no empty defaults


# -- --threads after the command, bench --thread-counts -----------------------------------------------------------


def test_threads_after_the_command_is_parsed_as_before_it():
    p = cli._parser()
    assert p.parse_args(["run", "fe-101", "--threads", "3"]).threads == 3
    assert p.parse_args(["--threads", "2", "run", "fe-101"]).threads == 2  # not reset by the command's default
    assert p.parse_args(["run", "fe-101"]).threads is None
    for command in cli.LONG_COMMANDS:
        assert p.parse_args([command, *(["x"] if command in ("run", "sweep") else []), "--threads", "1"]).threads == 1


def test_threads_after_run_reach_the_kernels(tmp_path, monkeypatch, capsys):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs two numba threads")
    seen = []
    kick = integrate._kick

    def spy(*args):
        seen.append(numba.get_num_threads())
        return kick(*args)

    monkeypatch.setattr(integrate, "_kick", spy)
    old = numba.get_num_threads()
    try:
        rc, _, _ = main(capsys, "run", *SPH_1D, *SHORT, "--out", str(tmp_path / "o"), "--quiet", "--threads", "2")
    finally:
        _numba.request_threads(None)
        numba.set_num_threads(old)
    assert rc == 0
    assert seen and set(seen) == {2}  # a 51-particle run gets one thread unless asked


def test_bad_threads_after_the_command(capsys):
    rc, _, err = main(capsys, "run", "fe-101", "--threads", "0")
    assert rc == 2
    one_error(err, "--threads = 0", "positive integer")


def test_bench_thread_counts(monkeypatch, capsys):
    import tlsph.bench

    got = {}
    monkeypatch.setattr(tlsph.bench, "main", lambda **kw: got.update(kw) or 0)
    assert cli.main(["bench", "--quick", "--thread-counts", "2,1"]) == 0
    assert got["threads"] == "2,1" and got["quick"] is True
    rc, _, err = main(capsys, "bench", "--thread-counts", "0,x")
    assert rc == 2
    one_error(err, "--thread-counts = '0,x'", "positive integers")
    with pytest.raises(SystemExit) as e:  # the old spelling is numba's --threads now: a single integer
        cli.main(["bench", "--threads", "1,2"])
    assert e.value.code == 2


def test_sensitivity_writes_into_its_output_folder(tmp_path, monkeypatch):
    import tlsph.paper.sensitivity

    got = {}
    monkeypatch.setattr(tlsph.paper.sensitivity, "main", lambda **kw: got.update(kw) or 0)
    assert cli.main(["sensitivity", "--quick", "--out", str(tmp_path / "s")]) == 0
    assert got["doc"] == str(tmp_path / "s" / "sph-sensitivity.md")
    assert cli.main(["sensitivity", "--out", str(tmp_path / "s"), "--doc", str(tmp_path / "d.md")]) == 0
    assert got["doc"] == str(tmp_path / "d.md")


# -- --quiet and --verbose ---------------------------------------------------------------------------------------------


def test_run_quiet_normal_verbose(tmp_path, capsys):
    said = {}
    for flag in ("--quiet", None, "--verbose"):
        args = ["run", *SPH_1D, "--out", str(tmp_path / (flag or "normal").strip("-"))] + ([flag] if flag else [])
        rc, out, err = main(capsys, *args)
        assert rc == 0, err
        said[flag] = (out, err)
    q_out, q_err = said["--quiet"]
    n_out, n_err = said[None]
    v_out, v_err = said["--verbose"]
    assert q_err == ""
    assert len(q_out.strip().splitlines()) == 1 and "complete" in q_out and "energy_error" in q_out
    assert len(q_out + q_err) < len(n_out + n_err)
    assert "v/c_e" in n_err  # the velocity check: normal, not quiet
    assert set(n_err.splitlines()) < set(v_err.splitlines())  # verbose says all that normal says, and more
    assert "numba threads" in v_err and "result.h5" in v_err and "numba threads" not in n_err
    assert log.level() == log.NORMAL  # main restores the level


def test_sweep_quiet_normal_verbose(tmp_path, capsys):
    sweep = tmp_path / "tiny.toml"
    sweep.write_text('name = "tiny"\nbase = "sph-1d-101"\n[vary]\n"geometry.n_x" = [31, 41]\n')
    said = {}
    for flag in ("--quiet", None, "--verbose"):
        args = ["sweep", str(sweep), "--workers", "1", "--out", str(tmp_path / (flag or "normal").strip("-"))]
        rc, out, err = main(capsys, *args + ([flag] if flag else []))
        assert rc == 0, err
        said[flag] = err
    assert said["--quiet"] == ""
    assert "[2/2]" in said[None]
    assert said[None].splitlines()[0] in said["--verbose"]  # the head line (the others hold timings)
    assert sum("width_half" in line for line in said["--verbose"].splitlines()) == 2  # one line per run


def test_quiet_and_verbose_exclude_each_other():
    with pytest.raises(SystemExit) as e:
        cli._parser().parse_args(["run", "fe-101", "--quiet", "--verbose"])
    assert e.value.code == 2


def test_quiet_filter_keeps_errors_warnings_and_tracebacks(monkeypatch):
    sink = io.StringIO()
    monkeypatch.setattr(sys, "stderr", sink)
    old = log.set_level(log.QUIET)
    try:
        with log.quiet_stderr():
            assert sys.stderr is not sink and not sys.stderr.isatty()
            print("[1/3] a run: complete in 1 s", file=sys.stderr)
            log.info("progress")
            sys.stderr.write("tlsph: error: run x failed\npartial ")
            sys.stderr.write("line dropped\n")
            print("x.py:1: UserWarning: careful", file=sys.stderr)
            print("Traceback (most recent call last):\n  File 'x'\nValueError: boom", file=sys.stderr)
        assert sys.stderr is sink
    finally:
        log.set_level(old)
    assert sink.getvalue() == ("tlsph: error: run x failed\nx.py:1: UserWarning: careful\n"
                               "Traceback (most recent call last):\n  File 'x'\nValueError: boom\n")


def test_quiet_filter_is_off_at_normal(monkeypatch):
    sink = io.StringIO()
    monkeypatch.setattr(sys, "stderr", sink)
    with log.quiet_stderr():
        assert sys.stderr is sink
    with pytest.raises(ValueError, match="must be one of"):
        log.set_level(5)


# -- view and compare --------------------------------------------------------------------------------------------


def test_view_1d_writes_a_png_into_the_run_folder(runs, capsys):
    rc, out, err = main(capsys, "view", str(runs["1d"]))
    assert rc == 0, err
    path = runs["1d"] / "view-omega.png"
    assert out.strip() == str(path)
    decodes(path)


def test_view_2d_draws_the_particles(runs, tmp_path, capsys):
    rc, out, err = main(capsys, "view", str(runs["2d"]), "--field", "eps", "--time", "1.5",
                        "--out", str(tmp_path / "v.png"))
    assert rc == 0, err
    decodes(tmp_path / "v.png")
    res = open_run(runs["2d"])
    one, two = view.view_figure(open_run(runs["1d"])), view.view_figure(res, "omega")
    assert len(two.axes) > len(one.axes)  # the particle panels (and their colour bar)
    assert len(view.view_figure(res, "sigma", 1.0).axes[0].lines) == 1
    assert len(view.view_figure(res, "sigma").axes[0].lines) == len(res.profiles)
    snaps = view.particle_snapshots(res)
    assert [round(t, 6) for t, _ in snaps] == [round(p.time_c, 6) for p in res.profiles]


def test_compare_with_the_exact_solution(runs, tmp_path, capsys):
    out = tmp_path / "c.png"
    rc, said, err = main(capsys, "compare", str(runs["1d"]), str(runs["2d"]), str(runs["fe"]), "--field", "eps",
                         "--out", str(out))
    assert rc == 0, err
    assert said.strip() == str(out)
    decodes(out)
    same = [open_run(runs[k]) for k in ("1d", "fe")]
    labels = [line.get_label() for line in view.compare_figure(same, "u").axes[0].lines]
    assert any(label.startswith("exact") for label in labels) and len(labels) == 3
    mixed = [open_run(runs[k]) for k in ("1d", "slow")]
    fig = view.compare_figure(mixed, "u")
    assert not any(line.get_label().startswith("exact") for line in fig.axes[0].lines)
    assert "no exact solution" in fig.axes[0].get_title()


def test_compare_writes_into_runs_by_default(runs, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # issue 28: runs/compare-<field>-<folders>.png, not compare-<field>.png here
    rc, said, err = main(capsys, "compare", str(runs["1d"]), str(runs["slow"]), "--field", "sigma", "--time", "1")
    assert rc == 0, err
    assert said.strip() == str(Path("runs") / "compare-sigma-sph1d-vs-slow.png")
    decodes(tmp_path / "runs" / "compare-sigma-sph1d-vs-slow.png")
    assert not list(tmp_path.glob("*.png"))


def test_view_errors_name_the_folder(runs, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    for args, pieces in (
        (["view", str(empty)], (str(empty), "not a run folder", "result.h5")),
        (["view", str(tmp_path / "missing")], (str(tmp_path / "missing"), "does not exist")),
        (["view", str(runs["1d"]), "--field", "kappa"], ("--field = 'kappa'", str(runs["1d"]), "omega, eps")),
        (["view", str(runs["1d"]), "--time", "1.2"], ("--time = 1.2", str(runs["1d"]), "0.5, 1, 1.5, 2")),
        (["compare", str(runs["1d"]), str(empty)], (str(empty), "not a run folder")),
        (["view", str(runs["1d"]), "--out", str(tmp_path / "v.jpg")], ("--out", ".png, .pdf or .svg")),
    ):
        rc, _, err = main(capsys, *args)
        assert rc == 2, args
        one_error(err, *pieces)
    assert not (tmp_path / "v.jpg").exists()
