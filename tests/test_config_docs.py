"""The config reference: docs/config.md is what the generator makes of the schema, lists every key with a unit
from a known list and its range or choices; `tlsph show` writes each key with its unit and meaning as a TOML
comment and its output loads back to the same config, for a case, a file and a run folder; a bar's output is what it
was before bodies (no [body], no output.time_unit), a body's has [body], [body.parameters], its [[bc]] and [[probe]]
tables and no [geometry] or [load]."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from tlsph.cli.main import main
from tlsph.cli.show import SUMMARY_UNITS, spec_text
from tlsph.config import SECTIONS, SOLVERS, load_config
from tlsph.config.reference import (
    TABLE_MODELS, UNITS, key_docs, markdown, section_models, shown_sections, unit_and_meaning,
)
from tlsph.config.schema import SECTION_MODELS, TABLE_LISTS, accepted_keys
from tlsph.io.folder import write_result
from tlsph.io.result import SUMMARY_KEYS, Profile, Result
from tlsph.plan import cases

REPO = Path(__file__).resolve().parents[1]
DOC = REPO / "docs" / "config.md"


def cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


# -- docs/config.md ----------------------------------------------------------------------------------------------------


def test_docs_config_md_is_generated():
    assert DOC.read_text() == markdown(), (
        "docs/config.md differs from the schema: run `.venv/bin/python -m tlsph.config.reference --write "
        "docs/config.md`")


def _rows(text: str, heading: str) -> dict[str, list[str]]:
    """The rows of the key table under a heading of docs/config.md: key -> its cells."""
    part = text.split(heading + "\n", 1)[1].split("\n#", 1)[0]
    rows = {}
    for line in part.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            rows[cells[0].strip("`")] = cells
    return rows


@pytest.mark.parametrize("heading,model", [(f"## `[{s}]`", m) for s, m in SECTION_MODELS.items()]
                         + [(f'### `[solver]` with `method = "{m}"`', cls) for m, cls in SOLVERS.items()]
                         + [(f"## `[[{t}]]`", TABLE_MODELS[t]) for t in TABLE_LISTS])
def test_every_key_has_a_row(heading, model):
    rows = _rows(DOC.read_text(), heading)
    assert list(rows) == accepted_keys(model)  # lambda as written in TOML, every key, in the schema's order


def test_rows_say_type_default_unit_range_and_choices():
    text = DOC.read_text()
    sph = _rows(text, '### `[solver]` with `method = "sph"`')
    fe = _rows(text, '### `[solver]` with `method = "fe"`')
    assert sph["cfl"][1:5] == ["float", "`0.8`", "-", "0 < solver.cfl <= 1"]
    assert fe["cfl"][1:5] == ["float", "`0.9`", "-", "0 < solver.cfl <= 1"]
    assert sph["h"][1:5] == ["float, optional", "not set", "mm", "0 < solver.h"]
    assert sph["kernel"][4] == '"cubic", "wendland"' and sph["method"][4] == fe["method"][4] == '"sph", "fe"'
    mat = _rows(text, "## `[material]`")
    assert mat["poisson"][3:5] == ["-", "-1 < material.poisson < 0.5"]
    assert mat["density"][2:4] == ["`1.55e-09`", "tonne/mm^3"] and mat["density"][5] == "density rho"
    assert _rows(text, "## `[geometry]`")["dimension"][4] == "1, 2, 3"
    out = _rows(text, "## `[output]`")
    assert out["times"][1:4] == ["list of floats", "`[0.5, 1.0, 1.5, 2.0]`", "L/c_e"]
    assert _rows(text, "## `[load]`")["ramp_time"][3:5] == ["L/c_e", "0 <= load.ramp_time <= 1"]
    assert out["time_unit"][1:5] == ["string, optional", "not set", "", '"L/c_e", "s"']
    body = _rows(text, "## `[body]`")
    assert body["parameters"][1:5] == ["table of floats and booleans", "`{}`", "mm", "finite numbers"]
    assert body["symmetry"][1:5] == ["list of strings", "`[]`", "", "any"]
    assert body["dp"][1:5] == ["float, optional", "not set", "mm", "0 < body.dp"]
    assert body["thickness"][3] == "mm" and body["dimension"][1:5] == ["integer, optional", "not set", "-", "2, 3"]
    bc = _rows(text, "## `[[bc]]`")
    assert bc["region"][1:3] == ["string", "required"]
    assert bc["components"][1:5] == ["list of strings", "required", "", '"x", "y", "z"']
    assert bc["velocity"][3] == "mm/s" and bc["displacement"][3] == "mm"
    assert bc["duration"][3:5] == ["s", "0 < bc.duration"]
    assert bc["table"][1:4] == ["list of lists of floats, optional", "not set", "s, -"]
    assert bc["history"][3] == "" and "(t [s], f) pairs" in bc["history"][5]  # a string's brackets: its meaning
    probe = _rows(text, "## `[[probe]]`")
    assert probe["point"][1:4] == ["list of floats, optional", "not set", "mm"]
    assert probe["name"][2] == "required" and probe["kind"][3] == ""


NUMERIC_TYPES = ("float", "integer", "list of floats", "table of floats and booleans")


def _all_key_docs():
    for sec in SECTIONS:
        for method in SOLVERS:
            yield from key_docs(section_models(method)[sec], sec)
    for name in TABLE_LISTS:
        yield from key_docs(TABLE_MODELS[name], name)


def test_every_number_has_a_known_unit_and_others_none():
    seen = set()
    for d in _all_key_docs():
        sec = d.section
        seen.add(d.type.split(",")[0])
        if d.type.split(",")[0] in NUMERIC_TYPES:
            assert d.unit in UNITS, (sec, d.key, d.unit)
        elif d.type.split(",")[0] == "list of lists of floats":  # rows: a unit per column
            assert d.unit and all(u in UNITS for u in d.unit.split(", ")), (sec, d.key, d.unit)
        else:
            assert d.unit == "", (sec, d.key, d.unit)
        assert d.meaning and "[" + d.unit + "]" not in d.meaning, (sec, d.key, d.meaning)
    assert seen == {*NUMERIC_TYPES, "list of lists of floats", "string", "boolean", "list of strings"}, seen


def test_the_units_the_brief_names():
    units = {(d.section, d.key): d.unit for d in _all_key_docs()}
    assert units[("bc", "velocity")] == "mm/s" and units[("bc", "displacement")] == "mm"
    assert units[("bc", "duration")] == "s" and units[("bc", "table")] == "s, -"  # t [s], f [-]
    assert units[("body", "dp")] == units[("body", "thickness")] == units[("probe", "point")] == "mm"
    assert units[("body", "parameters")] == "mm"


def test_an_interval_in_a_description_is_no_unit():
    assert unit_and_meaning("particles along the free bar [-L, L]", True) == (
        "-", "particles along the free bar [-L, L]")
    assert unit_and_meaning("length l [mm]: the weight", True) == ("mm", "length l: the weight")
    assert unit_and_meaning("constitutive model", False) == ("", "constitutive model")
    # only a number has a unit: a string's or a boolean's brackets stay in its meaning
    assert unit_and_meaning("table: f from (t [s], f) pairs", False) == ("", "table: f from (t [s], f) pairs")
    # a list of rows: one unit per column named in "[[t, f], ...]", "-" for a column without one
    assert unit_and_meaning("'table': [[t, f], ...] with t [s] from 0", True, rows=True) == (
        "s, -", "'table': [[t, f], ...] with t from 0")
    assert unit_and_meaning("pairs [[x, F], ...], x [mm] and F [MPa]", True, rows=True) == (
        "mm, MPa", "pairs [[x, F], ...], x and F")
    assert unit_and_meaning("rows without named columns [s]", True, rows=True) == ("s", "rows without named columns")


def test_docs_list_the_base_key_and_link_from_the_readme():
    assert "| `base` |" in DOC.read_text()
    readme = (REPO / "README.md").read_text()
    assert "docs/config.md" in readme and 'base = "' in readme


# -- tlsph show CASE|FILE ----------------------------------------------------------------------------------------------


def _config_lines(text: str) -> dict[str, list[str]]:
    """section -> the key lines `tlsph show` printed in it (a table of an array of tables: ``bc.0``)."""
    out, sec = {}, None
    for line in text.splitlines():
        if line.startswith("[["):
            name = line.split("]]", 1)[0].strip("[")
            sec = f"{name}.{sum(1 for k in out if k.startswith(name + '.'))}"
            out[sec] = []
        elif line.startswith("["):
            sec = line.split("]", 1)[0].strip("[")
            out[sec] = []
        elif sec and line and not line.startswith("#"):
            out[sec].append(line)
    return out


def _same_config(a, b):
    da, db = a.as_dict(), b.as_dict()
    for d in (da, db):
        d.pop("case")
    assert da == db
    assert a.hash == b.hash


@pytest.mark.parametrize("spec,overrides", [
    ("sph-1d-201", None), ("fe-101", None), ("nl-fe-801-l2.5", None), ("sph-3d-201", None),
    ("paper-exp2-1d-lam3.25", None), ("exp3-3d-151", None),
    ("sph-1d-201", ["solver.h=2.5", "load.velocity=7e4", "output.times=[0.25, 1.0]", "output.report_time=1.0"]),
    ("sph-1d-201", ["solver.method=fe"]), ("fe-101", ["description=my own words", "solver.bulk_q1=2"]),
    ("sph-2d-101", ["geometry.symmetry_planes=none", "output.vtk=false"]),
    ("plate-hole-sph-elastic", None), ("lpanel-sph-elastic", None),
    ("lpanel-sph-elastic", ["body.plane=strain", "output.history_stride=10", "solver.h=7.5"]),
])
def test_show_output_is_toml_that_loads_to_the_same_config(tmp_path, spec, overrides):
    text = spec_text(spec, overrides)
    data = tomllib.loads(text)  # every line that is not config is a comment
    assert data["base"] == spec and "case" not in data  # a built-in case: base, no case line
    assert data["description"] == load_config(spec, overrides).description
    p = tmp_path / "mine.toml"
    p.write_text(text)
    again = load_config(p)
    want = load_config(spec, overrides)
    assert again.case == "mine"
    _same_config(again, want)
    if overrides and any(o.startswith("description=") for o in overrides):
        assert again.description == "my own words"


def test_show_comments_every_key_with_its_unit_and_meaning():
    text = spec_text("sph-1d-201")
    lines = _config_lines(text)
    cfg = load_config("sph-1d-201")
    # a bar's show is what it was before bodies: its five sections, no [body], no [[bc]]/[[probe]], no time_unit
    assert list(lines) == ["geometry", "material", "load", "solver", "output"] == shown_sections(cfg)
    assert "[body" not in text and "[[" not in text and "time_unit" not in text
    assert "# units: mm, tonne, s, N, MPa, mJ; output times in L/c_e; config hash" in text
    for sec in shown_sections(cfg):
        model = section_models("sph")[sec]
        docs = {d.key: d for d in key_docs(model, sec)}
        shown = {ln.split(" = ")[0]: ln for ln in lines[sec]}
        given = [k for k, v in cfg.as_dict()[sec].items() if v is not None]
        assert list(shown) == given
        for k, line in shown.items():
            value, note = line.split("  # ", 1)
            d = docs[k]
            assert note.endswith(d.meaning), line
            if d.unit:
                assert note.startswith(f"[{d.unit}] "), line
    g = {ln.split(" = ")[0]: ln for ln in lines["geometry"]}
    assert "# [mm] length 2L of the free bar" in g["length"]
    assert '# one of "all", "lower", "none":' in g["symmetry_planes"]
    assert "# [L/c_e] profile output times" in {ln.split(" = ")[0]: ln for ln in lines["output"]}["times"]


def test_show_of_a_body_prints_its_tables_with_comments_and_no_bar_sections():
    text = spec_text("plate-hole-sph-elastic")
    cfg = load_config("plate-hole-sph-elastic")
    lines = _config_lines(text)
    assert list(lines) == ["material", "solver", "output", "body", "body.parameters", "bc.0",
                           "probe.0", "probe.1", "probe.2", "probe.3"] == (
        shown_sections(cfg) + ["body.parameters", "bc.0"] + [f"probe.{i}" for i in range(4)])
    assert "\n[geometry]" not in text and "\n[load]" not in text and "geometry" not in tomllib.loads(text)
    assert "[[bc]]  # bc.0" in text and "[[probe]]  # probe.3" in text
    assert "[body.parameters]  # kind 'shape': the shape's parameters" in text
    assert "nan" not in text.lower() and "L = " not in text and "v/c_e" not in text
    assert "# units: mm, tonne, s, N, MPa, mJ; output times in s; config hash" in text
    out = {ln.split(" = ")[0]: ln for ln in lines["output"]}
    assert "# [s] profile output times" in out["times"] and "# [s] end of the run" in out["end_time"]
    assert out["time_unit"].startswith('time_unit = "s"')
    params = {ln.split(" = ")[0]: ln for ln in lines["body.parameters"]}
    assert list(params) == ["width", "length", "diameter", "size"]
    assert all(ln.endswith("# [mm]") for ln in params.values())
    for name in ("body", "bc.0", "probe.0", "probe.3"):
        sec = name.split(".")[0]
        model = TABLE_MODELS.get(sec) or section_models("sph")[sec]
        docs = {d.key: d for d in key_docs(model, sec)}
        for line in lines[name]:
            k = line.split(" = ")[0]
            value, note = line.split("  # ", 1)
            assert note.endswith(docs[k].meaning), line
            if docs[k].unit:
                assert note.startswith(f"[{docs[k].unit}] "), line
    bc = {ln.split(" = ")[0]: ln for ln in lines["bc.0"]}
    assert "# [mm] prescribed displacement" in bc["displacement"] and "# [s] T of the smooth history" in bc["duration"]
    derived = text.split("# derived\n", 1)[1]
    assert "# body: shape plate_with_hole (width 200 mm, length 600 mm, diameter 20 mm, size 4 mm); 2D: plane " \
           "stress, thickness t = 1 mm; symmetry planes x = 0, y = 0" in derived
    assert "dp = 2 mm" in derived and "h = 2.6 mm" in derived and "c_e = sqrt(M/rho) = 6.88253e+06 mm/s" in derived
    assert "#   bc.0: region top, y: displacement 0.3 mm, ramped smoothly over T = 0.001 s" in derived
    assert "#   end_force: the reaction of region top [N]" in derived
    assert "#   hole_edge: the displacement of the particle nearest (10, 0) mm [mm]" in derived
    assert "#   load: load curve, the y force of end_force [N] against the y displacement of end_displacement [mm]" \
        in derived


def test_show_of_a_body_in_words_fixed_velocity_table_cells(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text('[body]\nkind = "shape"\nshape = "l_panel"\nparticles = "cells"\nsymmetry = ["x = 0"]\n'
                 '[body.parameters]\nsize = 10.0\n[solver]\nh = 6.0\n'
                 '[output]\ntimes = [0.001]\nreport_time = 0.001\nend_time = 0.001\n'
                 '[[bc]]\nregion = "clamped"\ncomponents = ["x", "y"]\nfixed = true\n'
                 '[[bc]]\nregion = "load_strip"\ncomponents = ["y"]\nvelocity = 10.0\nhistory = "table"\n'
                 'table = [[0.0, 0.0], [0.001, 1.0], [0.002, 1.0]]\nlayer = "inside"\n'
                 '[[bc]]\nregion = "load_strip"\ncomponents = ["x"]\nvelocity = -1.5\nhistory = "step"\n')
    text = spec_text(p)
    data = tomllib.loads(text)
    assert "dp" not in data["body"] and data["bc"][1]["table"] == [[0.0, 0.0], [0.001, 1.0], [0.002, 1.0]]
    again = tmp_path / "again.toml"
    again.write_text(text)
    _same_config(load_config(again), load_config(p))
    derived = text.split("# derived\n", 1)[1]
    assert "nan" not in text.lower()
    assert "# particles: one per cell of the mesh (its centroid); h = 6 mm" in derived
    assert "#   bc.0: region clamped, x, y: held fixed" in derived
    assert ("#   bc.1: region load_strip, y: velocity 10 mm/s, times the table of 3 (t, f) pairs to t = 0.002 s; "
            "the body's own particles near it (layer inside)") in derived
    assert "#   bc.2: region load_strip, x: velocity -1.5 mm/s, from t = 0 (a step)" in derived
    assert "symmetry planes x = 0" in derived
    rc, out, err = cli("show", str(p))
    assert rc == 0, err
    assert out == text


def test_show_of_a_based_file_writes_its_base_and_no_case_line(tmp_path):
    p = tmp_path / "soft.toml"
    p.write_text('base = "fe-101"\n[material]\nyoung = 5e4\n')
    text = spec_text(p)
    data = tomllib.loads(text)
    assert data["base"] == "fe-101" and "case" not in data and "description" not in data
    assert data["material"]["young"] == 5e4
    q = tmp_path / "copy.toml"
    q.write_text(text)
    a, b = load_config(q), load_config(p)
    _same_config(a, b)
    assert a.description == b.description


def test_show_of_a_file_keeps_a_case_line_of_its_own(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text('case = "named"\ndescription = "x"\n[solver]\nlambda = 1.5\n')
    data = tomllib.loads(spec_text(p))
    assert data["case"] == "named" and data["description"] == "x" and "base" not in data


def test_cli_show_case_prints_the_same_text():
    rc, out, err = cli("show", "fe-101")
    assert rc == 0, err
    assert out == spec_text("fe-101")
    assert out.startswith("# case: fe-101")


# -- tlsph show RUN_DIR ------------------------------------------------------------------------------------------------


def _fake_run(folder: Path, spec: str, overrides=None) -> Result:
    """A run folder written by tlsph.io.folder from made-up numbers: what `show` reads needs no solver."""
    cfg = load_config(spec, overrides)
    x = np.linspace(-100, 100, 5)
    fields = {k: np.zeros(5) for k in ("u", "v", "eps", "sigma", "omega")}
    fields["x"] = x
    summary = {"status": "complete", "case": cfg.case, "method": cfg.solver.method, "config_hash": cfg.hash,
               "n_free": 5, "n_driven": 2, "n_ghost": 0, "n_pairs": 0, "dp": 40.0, "h": None, "lambda": None,
               "c_e": 6.88253e6, "v": 1e5, "report_time": 1.5, "peak_damage": 0.75, "width_1pct": 12.5,
               "width_half": 4.0589, "width_full": 0.0, "crack_opening": 0.01, "centre_strain": 0.03,
               "centre_stress": 120.5, "dissipated_damage": 0.02, "dissipated_numerical": 1e-4,
               "energy_error": 1e-6, "steps": 123, "wall_s": 0.5, "error": None}
    res = Result(cfg, summary, {"time": np.zeros(3), "time_c": np.zeros(3)},
                 [Profile(1.5 * 1.45e-5, 1.5, fields)])
    write_result(folder, res)
    return res


def test_show_run_dir_prints_config_and_summary_with_units(tmp_path):
    folder = tmp_path / "fe-run"
    res = _fake_run(folder, "fe-101", {"material.young": 6e4})
    rc, out, err = cli("show", str(folder))
    assert rc == 0, err
    data = tomllib.loads(out)  # still TOML: the summary is in comments
    assert data["base"] == "fe-101" and "case" not in data
    q = tmp_path / "again.toml"
    q.write_text(out)
    _same_config(load_config(q), res.config)
    summary = {ln.split()[1]: ln.split()[2:] for ln in out.split("# summary\n", 1)[1].splitlines()}
    assert summary["width_half"] == ["4.0589", "mm"]
    assert summary["centre_stress"] == ["120.5", "MPa"]
    assert summary["dissipated_damage"] == ["0.02", "mJ/mm^2"]
    assert summary["report_time"] == ["1.5", "L/c_e"]
    assert summary["status"] == ["complete"] and summary["steps"] == ["123"]
    assert "h" not in summary and "error" not in summary  # null and not applying to an FE run
    assert set(summary) <= set(SUMMARY_UNITS)
    assert f"# run folder: {folder}  (status complete" in out


def test_show_run_dir_of_a_body(tmp_path):
    cfg = load_config("plate-hole-sph-elastic")
    summary = {"status": "complete", "case": cfg.case, "method": "sph", "config_hash": cfg.hash, "n_free": 7000,
               "n_driven": 300, "n_ghost": 0, "n_pairs": 123456, "dp": 2.0, "h": 2.6, "lambda": 1.3,
               "c_e": 6.88253e6, "v": 0.0, "report_time": 0.0015, "nonlocal_length": None, "peak_damage": None,
               "width_1pct": None, "width_half": None, "dissipated_damage": 0.0, "energy_error": 1e-4,
               "external_work": 12.5, "steps": 4963, "wall_s": 9.5, "error": None, "body_dimension": 2,
               "particles": "lattice", "plane": "stress", "thickness": 1.0, "n_particles": 7300, "kinetic": 0.5,
               "elastic": 12.0, "probe_end_force": [0.0, 2100.5, 0.0], "probe_end_displacement": [0.0, 0.3, 0.0],
               "probe_load": [0.3, 2100.5], "probe_hole_edge": [0.01, 0.0, 0.0]}
    folder = tmp_path / "body-run"
    x = np.linspace(-100, 100, 5)
    fields = {k: np.zeros(5) for k in ("u", "v", "eps", "sigma", "omega")}
    fields["x"] = x
    write_result(folder, Result(cfg, summary, {"time": np.zeros(3), "time_c": np.zeros(3)},
                                [Profile(0.0015, 0.0015, fields)]))
    rc, out, err = cli("show", str(folder))
    assert rc == 0, err
    data = tomllib.loads(out)
    assert data["base"] == "plate-hole-sph-elastic" and "geometry" not in data and "load" not in data
    q = tmp_path / "again.toml"
    q.write_text(out)
    _same_config(load_config(q), cfg)
    rows = {ln.split()[1]: " ".join(ln.split()[2:]) for ln in out.split("# summary\n", 1)[1].splitlines()}
    assert rows["report_time"] == "0.0015 s" and rows["thickness"] == "1 mm" and rows["plane"] == "stress"
    assert rows["external_work"] == "12.5 mJ" and rows["elastic"] == "12 mJ"  # totals over the body, not per mm^2
    assert rows["probe_end_force"] == "[0, 2100.5, 0] N" and rows["probe_hole_edge"] == "[0.01, 0, 0] mm"
    assert rows["probe_load"] == "displacement 0.3 mm, force 2100.5 N"
    assert not {"peak_damage", "width_half", "v", "nonlocal_length", "error", "width_1pct"} & set(rows)
    assert "null" not in out.split("# summary\n", 1)[1] and "nan" not in out.lower()


def test_show_run_dir_of_a_file_run_has_no_base_and_no_case_line(tmp_path):
    p = tmp_path / "mine.toml"
    p.write_text('base = "sph-1d-101"\n[load]\nvelocity = 8e4\n')
    folder = tmp_path / "runs" / "mine"
    res = _fake_run(folder, str(p))
    rc, out, err = cli("show", str(folder))
    assert rc == 0, err
    data = tomllib.loads(out)
    assert "base" not in data and "case" not in data  # never a line that would run into the same folder
    assert data["description"] == res.config.description
    q = tmp_path / "other.toml"
    q.write_text(out)
    _same_config(load_config(q), res.config)


def test_show_run_dir_errors(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    rc, out, err = cli("show", str(empty))
    assert rc == 2 and out == ""
    assert err.startswith(f"tlsph: error: RUN_DIR = '{empty}': holds no result.h5")
    folder = tmp_path / "run"
    _fake_run(folder, "fe-101")
    rc, out, err = cli("show", str(folder), "--set", "load.velocity=7e4")
    assert rc == 2 and "applies to a case or a TOML file, not to a run folder" in err
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "result.h5").write_bytes(b"not hdf5")
    rc, out, err = cli("show", str(tmp_path / "bad"))
    assert rc == 2 and "result.h5 cannot be read" in err


def test_a_case_name_wins_over_a_folder_of_that_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "fe-101").mkdir()
    rc, out, err = cli("show", "fe-101")
    assert rc == 0, err
    assert out == spec_text("fe-101")


def test_show_prints_summary_keys_that_exist():
    # a key misspelt in SUMMARY_UNITS would print "null" for every run
    extra = set(SUMMARY_UNITS) - set(SUMMARY_KEYS) - {"nonlocal_length", "external_work", "jit_s", "error"}
    assert not extra, extra


def test_cli_show_run_dir_in_a_fresh_process(tmp_path):
    folder = tmp_path / "r"
    _fake_run(folder, "sph-1d-101")
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "show", str(folder)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert tomllib.loads(r.stdout)["base"] == "sph-1d-101"
    assert "#   width_half" in r.stdout
    assert cases.REGISTRY["sph-1d-101"].description in r.stdout
