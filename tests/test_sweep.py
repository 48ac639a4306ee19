"""Sweep files (tlsph.driver.sweep) and the `tlsph sweep` / `tlsph catalogue` commands, in this process (serial runs of the
1D bar, a fraction of a second each): the file format and its errors, failed runs, resuming, the catalogue, the
example examples/sweep-h-dp.toml. The Dask paths are in test_study.py."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import pandas as pd
import pytest

import tlsph
from tlsph.cli.main import main
from tlsph.config.schema import CASE_PATTERN
from tlsph.driver.runner import folder_lock
from tlsph.driver.study import Manifest
from tlsph.driver.sweep import catalogue_meta, load_catalogue, load_sweep, parse_sweep, run_sweep, slugs
from tlsph.errors import InputError

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sweep-h-dp.toml"
SHORT = '[set]\n"output.end_time" = 1.5\n"output.times" = [1.5]\n'


def sweep_file(tmp_path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def cli(capsys, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


# -- the file format -------------------------------------------------------------------------------------------------


def test_ranges_lists_and_dotted_keys(tmp_path):
    sw = parse_sweep({"base": "sph-1d-101", "mode": "grid",
                      "set": {"output": {"end_time": 1.5}},  # a nested table is the same as "output.end_time"
                      "vary": {"solver": {"h": {"start": 2.0, "stop": 4.0, "num": 5}},
                               "geometry.n_x": {"start": 101, "stop": 401, "step": 100},
                               "load.velocity": [9e4, 1e5]}})
    assert sw.set == {"output.end_time": 1.5}
    assert sw.vary["solver.h"] == (2.0, 2.5, 3.0, 3.5, 4.0)
    assert sw.vary["geometry.n_x"] == (101, 201, 301, 401) and all(type(v) is int for v in sw.vary["geometry.n_x"])
    assert len(sw.points()) == 5 * 4 * 2 and sw.points()[1] == {"solver.h": 2.0, "geometry.n_x": 101,
                                                               "load.velocity": 1e5}
    assert parse_sweep({"base": "sph-1d-101", "vary": {"solver.xsph": {"start": 0.1, "stop": 0.3, "step": 0.1}}}) \
        .vary["solver.xsph"] == (0.1, 0.2, 0.3)
    names = sw.slugs()
    assert names[0] == "h2-n_x101-velocity90000" and len(set(names)) == len(names)
    assert all(CASE_PATTERN.fullmatch(s) for s in names)
    zipped = parse_sweep({"base": "sph-1d-101", "mode": "zip", "vary": {"solver.h": [2, 3], "load.velocity": [1, 2]}})
    assert zipped.points() == [{"solver.h": 2, "load.velocity": 1}, {"solver.h": 3, "load.velocity": 2}]
    # odd values still give valid, unique names; keys that end alike keep their section
    odd = slugs([{"a.x": "-w/1", "b.x": 1.5e-7}, {"a.x": "-w 1", "b.x": True}], ["a.x", "b.x"])
    assert all(CASE_PATTERN.fullmatch(s) for s in odd) and len(set(odd)) == 2
    assert slugs([{"a.x": 1}, {"a.x": 1.0}], ["a.x"]) == ["x1", "x1-2"]  # the same name twice: numbered
    spec = sw.specs(tmp_path)[0]
    assert spec.overrides["case"] == names[0] and spec.folder == str(tmp_path / "runs" / names[0])


@pytest.mark.parametrize("text, pieces", [
    ('base = "sph-1d-101"\n[vary]\n"solver.hh" = [2.0, 3.0]\n',
     ["[vary] solver.hh = ", "unknown key", "[solver] accepts: method, cfl, h, lambda"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = {start = 2.0, stop = 3.0}\n',
     ["[vary] solver.h = ", "exactly one of num and step", "{start, stop, num}"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = {start = 2.0, stop = 3.0, num = 1}\n',
     ["[vary] solver.h.num = 1", "integer from 2"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = {start = 2.0, stop = 3.0, step = -0.5}\n',
     ["[vary] solver.h.step = -0.5", "sign of stop - start"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = {start = 2.0, stop = "x", num = 3}\n',
     ["[vary] solver.h.stop = 'x'", "finite number"]),
    ('base = "sph-1d-101"\nmode = "zip"\n[vary]\n"solver.h" = [2.0, 3.0]\n"geometry.n_x" = [101]\n',
     ["mode = 'zip'", "lists of one length", "solver.h: 2", "geometry.n_x: 1"]),
    ('base = "sph-1d-999"\n[vary]\n"solver.h" = [2.0]\n', ["base = 'sph-1d-999'", "unknown case", "TOML file"]),
    ('base = "nope.toml"\n[vary]\n"solver.h" = [2.0]\n', ["base = 'nope.toml'", "no such file", "case name"]),
    ('[vary]\n"solver.h" = [2.0]\n', ["base = None", "is missing"]),
    ('base = "sph-1d-101"\nmode = "cross"\n[vary]\n"solver.h" = [2.0]\n', ["mode = 'cross'", "grid, zip"]),
    ('base = "sph-1d-101"\nbogus = 1\n[vary]\n"solver.h" = [2.0]\n', ["bogus = 1", "accepts: name, base, mode"]),
    ('base = "sph-1d-101"\n', ["vary = None", "at least one dotted key"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = []\n', ["[vary] solver.h = []", "at least one value"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = 2.0\n', ["[vary] solver.h = 2.0", "list of values or a range"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = [2.0, 2.0]\n', ["[vary] solver.h = 2.0", "more than once"]),
    ('base = "sph-1d-101"\nmode = "zip"\n[vary]\n"solver.h" = [2.0, 2.0]\n"solver.xsph" = [0.1, 0.1]\n',
     ["vary = {'solver.h': 2.0, 'solver.xsph': 0.1}", "more than once in the zip"]),
    ('base = "sph-1d-101"\n[vary]\nh = [2.0]\n', ["[vary] h = [2.0]", "section.key"]),
    ('base = "sph-1d-101"\n[vary]\ncase = ["a"]\n', ["[vary] case", "set by the sweep"]),
    ('base = "sph-1d-101"\n[set]\n"solver.h" = 2.0\n[vary]\n"solver.h" = [2.0]\n', ["[vary] solver.h", "[set]"]),
    ('base = "sph-1d-101"\n[set]\n"solver.cfl" = 7\n[vary]\n"solver.h" = [2.0]\n', ["[set] solver.cfl = 7"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = [0.5, 1.0, 2.0]\n',
     ["[vary] solver.h = 0.5", "must be >= dp", "runs h0.5, h1"]),
    ('base = "sph-1d-101"\n[vary]\n"solver.h" = [2.0]\n[figures]\nkeys = ["widthhalf"]\n',
     ["[figures] keys = 'widthhalf'", "width_half"]),
    ('name = "a/b"\nbase = "sph-1d-101"\n[vary]\n"solver.h" = [2.0]\n', ["name = 'a/b'", "letters, digits"]),
    ('base = "sph-1d-101"\n[vary\n', ["sweep file = ", "not valid TOML"]),
])
def test_sweep_file_errors_exit_2_naming_the_key(tmp_path, capsys, text, pieces):
    f = sweep_file(tmp_path, text)
    out = tmp_path / "out"
    rc, stdout, err = cli(capsys, "sweep", f, "--out", out, "--workers", "1")
    assert rc == 2, stdout + err
    assert "Traceback" not in err and err.startswith("tlsph: error: ")
    for p in pieces:
        assert p in err, f"{p!r} not in {err!r}"
    assert not out.exists()  # refused before anything ran (or any folder was made)


def test_bad_options_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    f = sweep_file(tmp_path, 'base = "sph-1d-101"\n[vary]\n"solver.h" = [2.0]\n')
    rc, _, err = cli(capsys, "sweep", f, "--workers", "0")
    assert rc == 2 and "--workers = 0" in err
    rc, _, err = cli(capsys, "sweep", f, "--threads-per-worker", "-1")
    assert rc == 2 and "--threads-per-worker = -1" in err
    rc, _, err = cli(capsys, "sweep", f, "--scheduler", "localhost")
    assert rc == 2 and "--scheduler = 'localhost'" in err and "tcp://" in err
    rc, _, err = cli(capsys, "sweep", f, "--out", "")
    assert rc == 2 and "--out = ''" in err
    rc, _, err = cli(capsys, "catalogue", tmp_path / "nothing")
    assert rc == 2 and "catalogue.parquet" in err
    assert not (tmp_path / "runs").exists()  # a refusal makes no folder (not even the default runs/sweeps/s)


# -- running, failing, resuming, the catalogue -------------------------------------------------------------------------


FAILING = ('name = "fails"\nbase = "sph-1d-101"\nmode = "zip"\n' + SHORT + '[vary]\n"solver.h" = [2.0, 2.5, 3.0]\n'
           '"solver.energy_tolerance" = [0.05, 1e-9, 0.05]\n[figures]\nkeys = ["width_half"]\n')


def test_a_failed_run_is_recorded_and_a_resumed_sweep_reruns_only_what_is_missing(tmp_path, capsys):
    f = sweep_file(tmp_path, FAILING)
    out = tmp_path / "fails"
    rc, stdout, err = cli(capsys, "sweep", f, "--out", out, "--workers", "1")
    assert rc == 1, stdout + err
    assert "3 runs, 2 complete (0 reused), 1 failed" in stdout
    assert "run h2.5-energy_tolerance1e-09 failed: energy balance error" in err
    cat = load_catalogue(out)
    assert list(cat["run"]) == ["h2-energy_tolerance0.05", "h2.5-energy_tolerance1e-09", "h3-energy_tolerance0.05"]
    assert list(cat["status"]) == ["complete", "failed", "complete"]
    assert cat["error"][1].startswith("energy balance error") and cat["error"].isna()[[0, 2]].all()
    assert list(cat["solver.h"]) == [2.0, 2.5, 3.0] and list(cat["width_half"].notna()) == [True, False, True]
    assert cat["case"][0] == "h2-energy_tolerance0.05" and cat["folder"][0] == "runs/h2-energy_tolerance0.05"
    assert (out / "figures" / "width_half-vs-solver.h.png").is_file()
    # one run goes missing; the same command again runs that one and the failed one, and reads the other back
    (out / "runs" / "h3-energy_tolerance0.05" / "summary.json").unlink()
    rc, stdout, err = cli(capsys, "sweep", f, "--out", out, "--workers", "1")
    assert rc == 1
    m = {e.label: e for e in Manifest.read(out / "study-manifest.json")}
    assert m["h2-energy_tolerance0.05"].reused and m["h2-energy_tolerance0.05"].status == "complete"
    assert not m["h2.5-energy_tolerance1e-09"].reused and m["h2.5-energy_tolerance1e-09"].status == "failed"
    assert not m["h3-energy_tolerance0.05"].reused and m["h3-energy_tolerance0.05"].status == "complete"
    assert list(load_catalogue(out)["status"]) == ["complete", "failed", "complete"]

    # the catalogue command: a table, a query, CSV to stdout and to a file
    rc, table, _ = cli(capsys, "catalogue", out)
    assert rc == 0 and "h2.5-energy_tolerance1e-09" in table and "width_half" in table and "energy balance" in table
    head = table.splitlines()[0]  # each column headed by its unit (issue 28)
    for label in ("solver.h [mm]", "width_half [mm]", "wall_s [s]", "jit_s [s]"):
        assert label in head, head
    assert "status [" not in head and "run [" not in head
    assert catalogue_meta(out)["units"]["width_half"] == "mm" and catalogue_meta(out)["units"]["solver.h"] == "mm"
    rc, csv, _ = cli(capsys, "catalogue", out, "--where", "status == 'complete'", "--csv")
    assert rc == 0
    df = pd.read_csv(io.StringIO(csv))
    assert list(df["run"]) == ["h2-energy_tolerance0.05", "h3-energy_tolerance0.05"]
    assert {"solver.h", "width_half", "dissipated_damage", "config_hash", "folder"} <= set(df.columns)
    rc, _, _ = cli(capsys, "catalogue", out, "--where", "solver.h > 2.2 and status == 'complete'", "--csv",
                   tmp_path / "c.csv")
    assert rc == 0 and list(pd.read_csv(tmp_path / "c.csv")["solver.h"]) == [3.0]
    for bad in ("status ==", "no_such_column > 1", "solver.hh > 1", "width_half + 1"):
        rc, _, err = cli(capsys, "catalogue", out, "--where", bad)
        assert rc == 2 and err.startswith("tlsph: error: --where = ") and "Traceback" not in err, (bad, err)


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_the_example_sweep(tmp_path):
    """examples/sweep-h-dp.toml, whole (15 runs of the 1D bar, about 3 s here): experiments 2 and 3 as one
    surface. The damage zone grows with h and hardly depends on dp."""
    sw = load_sweep(EXAMPLE)
    assert sw.name == "h-dp" and sw.params == ["solver.h", "geometry.n_x"] and len(sw.points()) == 15
    assert sw.figures == ("width_half", "dissipated_damage")
    res = run_sweep(EXAMPLE, out=tmp_path / "h-dp", serial=True, progress=False)
    assert res.complete and len(res.figures) == 4 and all(p.is_file() for p in res.figures)
    cat = tlsph.load_catalogue(res.out)  # the lazy API
    assert len(cat) == 15 and set(cat["status"]) == {"complete"}
    for n_x, g in cat.groupby("geometry.n_x"):
        w = g.sort_values("solver.h")["width_half"].to_numpy()
        assert (w[1:] > w[:-1]).all(), (n_x, w)  # wider with h
    for h, g in cat.groupby("solver.h"):
        w = g["width_half"]
        assert w.max() / w.min() < 1.1, (h, list(w))  # the same zone for dp = 2, 1 and 0.5 mm
    meta = json.loads((res.out / "sweep.json").read_text())
    assert meta["vary"]["solver.h"] == [2.0, 2.5, 3.0, 3.5, 4.0]
    # complete: the same sweep again on a "cluster" reuses every run and starts none
    again = run_sweep(EXAMPLE, out=tmp_path / "h-dp", workers=2, progress=False)
    assert all(e.reused for e in again.manifest)


def test_lazy_api_names():
    assert tlsph.load_catalogue is load_catalogue and tlsph.run_sweep is run_sweep
    assert callable(tlsph.run_specs) and tlsph.RunSpec.__name__ == "RunSpec"
    with pytest.raises(InputError):
        load_catalogue("/nonexistent/folder")


def test_a_range_of_small_numbers_keeps_its_significant_digits():
    from tlsph.driver.sweep import _range

    vals = _range("material.density", {"start": 1.5e-9, "stop": 1.6e-9, "num": 9})
    assert vals[1] == pytest.approx(1.5125e-9, rel=1e-12) and vals[3] == pytest.approx(1.5375e-9, rel=1e-12)


# -- the study folder: one sweep at a time, one plan (issue 29, item 2) ------------------------------------------------

TWO = 'name = "two"\nbase = "sph-1d-101"\n' + SHORT + '[vary]\n"solver.h" = [2.0, 2.5]\n'


def test_a_second_sweep_into_a_folder_in_use_is_refused(tmp_path, capsys):
    out = tmp_path / "busy"
    out.mkdir()
    with folder_lock(out):  # the first sweep holds the folder
        rc, _, err = cli(capsys, "sweep", sweep_file(tmp_path, TWO), "--out", out, "--workers", "1")
    assert rc == 2 and f"is in use by another tlsph run (pid {os.getpid()})" in err, err
    assert not (out / "sweep.json").exists() and not (out / "catalogue.parquet").exists()


def test_a_sweep_of_another_plan_into_a_sweep_folder_needs_force(tmp_path, capsys):
    out = tmp_path / "s"
    rc, _, err = cli(capsys, "sweep", sweep_file(tmp_path, TWO), "--out", out, "--workers", "1")
    assert rc == 0, err
    before = (out / "catalogue.parquet").read_bytes()
    other = TWO.replace("[2.0, 2.5]", "[3.0]")
    rc, _, err = cli(capsys, "sweep", sweep_file(tmp_path, other, "o.toml"), "--out", out, "--workers", "1")
    assert rc == 2 and "holds sweep two of another plan (vary differ)" in err and "--force" in err, err
    assert (out / "catalogue.parquet").read_bytes() == before
    # the same plan again (another file name) reuses; --force runs the other plan there
    rc, stdout, err = cli(capsys, "sweep", sweep_file(tmp_path, TWO, "again.toml"), "--out", out, "--workers", "1")
    assert rc == 0 and "2 reused" in stdout, stdout + err
    rc, _, err = cli(capsys, "sweep", sweep_file(tmp_path, other, "o.toml"), "--out", out, "--workers", "1", "--force")
    assert rc == 0 and list(load_catalogue(out)["solver.h"]) == [3.0], err
