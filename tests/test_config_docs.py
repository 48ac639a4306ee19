"""The config reference: docs/config.md is what the generator makes of the schema, lists every key with a unit
from a known list and its range or choices; `tlsph show` writes each key with its unit and meaning as a TOML
comment and its output loads back to the same config, for a case, a file and a run folder."""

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
from tlsph.config.reference import UNITS, key_docs, markdown, section_models, unit_and_meaning
from tlsph.config.schema import SECTION_MODELS, accepted_keys
from tlsph.io.results import SUMMARY_KEYS, Profile, Result, write_result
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
                         + [(f'### `[solver]` with `method = "{m}"`', cls) for m, cls in SOLVERS.items()])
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


def test_every_number_has_a_known_unit_and_others_none():
    for sec in SECTIONS:
        for method in SOLVERS:
            for d in key_docs(section_models(method)[sec], sec):
                if d.type.split(",")[0] in ("float", "integer", "list of floats"):
                    assert d.unit in UNITS, (sec, d.key, d.unit)
                else:
                    assert d.unit == "", (sec, d.key, d.unit)
                assert d.meaning and "[" + d.unit + "]" not in d.meaning, (sec, d.key, d.meaning)


def test_an_interval_in_a_description_is_no_unit():
    assert unit_and_meaning("particles along the free bar [-L, L]", True) == (
        "-", "particles along the free bar [-L, L]")
    assert unit_and_meaning("length l [mm]: the weight", True) == ("mm", "length l: the weight")
    assert unit_and_meaning("constitutive model", False) == ("", "constitutive model")


def test_docs_list_the_base_key_and_link_from_the_readme():
    assert "| `base` |" in DOC.read_text()
    readme = (REPO / "README.md").read_text()
    assert "docs/config.md" in readme and 'base = "' in readme


# -- tlsph show CASE|FILE ----------------------------------------------------------------------------------------------


def _config_lines(text: str) -> dict[str, list[str]]:
    """section -> the key lines `tlsph show` printed in it."""
    out, sec = {}, None
    for line in text.splitlines():
        if line.startswith("["):
            sec = line.strip("[]")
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
    lines = _config_lines(spec_text("sph-1d-201"))
    cfg = load_config("sph-1d-201")
    assert list(lines) == list(SECTIONS)
    for sec, model in section_models("sph").items():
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
    """A run folder written by tlsph.io.results from made-up numbers: what `show` reads needs no solver."""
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
