"""The config of bodies (``[body]`` with ``kind = "mesh"`` or ``"shape"``, ``[[bc]]``, ``[[probe]]``), through
:func:`tlsph.config.make_config`: every check of :mod:`tlsph.config.bodies` and the bar's refusals of the keys of
bodies (:func:`tlsph.config.messages._bar_relations`), each named by its key, its value and its message; and the
bar's config unchanged by bodies: the same hash for every built-in bar case as before bodies were added, no
``body``, ``bc``, ``probe`` nor ``output.time_unit`` in its stored config.

Fast: no mesh is read or built (what needs the body itself is checked when the problem is built,
tests/test_body_*.py)."""

from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path

import pytest

from tlsph.config import derive, load_config, make_config
from tlsph.config.bodies import PLANE_RULE, parse_plane
from tlsph.errors import InputError, InputErrors
from tlsph.plan import cases

DATA = Path(__file__).resolve().parent / "data"
PLATE = "plate-hole-sph-elastic"
LPANEL = "lpanel-sph-elastic"
BAR_CASES = [c for c in cases.names() if cases.get(c).group != "body"]


def body(case: str = PLATE, **changes) -> dict:
    """The config data of a body case with ``changes`` (``section={key: value}`` merged into the section, or a
    whole value for ``bc``, ``probe``, ``solver``)."""
    data = copy.deepcopy(cases.case_data(case))
    for sec, v in changes.items():
        if isinstance(v, dict) and sec != "solver":
            data.setdefault(sec, {}).update(v)
        else:
            data[sec] = v
    return data


def errors(data: dict) -> list[InputError]:
    with pytest.raises(InputErrors) as e:
        make_config(data)
    return e.value.errors


def error(data: dict, key: str) -> InputError:
    """The one error of ``data`` named ``key`` (others may come with it)."""
    found = [e for e in errors(data) if e.key == key]
    assert len(found) == 1, [str(e) for e in errors(data)]
    return found[0]


def only(data: dict) -> InputError:
    """The only error of ``data``."""
    errs = errors(data)
    assert len(errs) == 1, [str(e) for e in errs]
    return errs[0]


def test_the_body_cases_load():
    for name in cases.names(group="body"):
        cfg = make_config(cases.case_data(name))
        assert not cfg.is_bar and cfg.output.time_unit == "s" and cfg.bc, name


# -- [[bc]] ----------------------------------------------------------------------------------------------------------


def _bc(**kw) -> dict:
    return {"region": "top", "components": ["y"], **kw}


def test_a_condition_with_both_velocity_and_displacement():
    e = only(body(bc=[_bc(velocity=1.0, displacement=0.3, duration=1e-3)]))
    assert e.key == "bc.0"
    assert e.value == {"fixed": False, "velocity": 1.0, "displacement": 0.3}
    assert e.allowed == "give exactly one of fixed = true, velocity [mm/s] or displacement [mm]"
    assert str(e).startswith("bc.0 = {'fixed': False, 'velocity': 1.0, 'displacement': 0.3}: give exactly one")


@pytest.mark.parametrize("bc", [_bc(history="step"), _bc(fixed=True, velocity=2.0)])
def test_a_condition_with_none_or_two_of_fixed_velocity_displacement(bc):
    e = error(body(bc=[_bc(fixed=True), bc]), "bc.1")  # the second table: bc.1
    assert "give exactly one of fixed = true" in e.allowed


@pytest.mark.parametrize("components", [["y", "y"], []])
def test_components_listed_once_and_at_least_one(components):
    e = only(body(bc=[_bc(components=components, fixed=True)]))
    assert (e.key, e.value) == ("bc.0.components", components)
    assert e.allowed == "list each of 'x', 'y', 'z' at most once, and at least one"


def test_components_are_x_y_z():
    e = only(body(bc=[_bc(components=["w"], fixed=True)]))
    assert e.key == "bc.0.components.0" and e.value == "w" and "'x', 'y' or 'z'" in e.allowed


@pytest.mark.parametrize("extra", [{"history": "step"}, {"duration": 1e-3}, {"table": [[0.0, 0.0], [1.0, 1.0]]}])
def test_a_fixed_condition_has_no_history(extra):
    e = only(body(bc=[_bc(fixed=True, **extra)]))
    assert e.key == "bc.0.history" and e.value == extra.get("history", "smooth")
    assert e.allowed == "a fixed condition holds zero displacement: give no history, duration or table"


def test_a_smooth_history_needs_its_duration():
    e = only(body(bc=[_bc(displacement=0.3, history="smooth")]))
    assert (e.key, e.value) == ("bc.0.duration", None)
    assert e.allowed == "history 'smooth' needs its duration T [s] (a number > 0)"
    assert str(e) == "bc.0.duration = None: history 'smooth' needs its duration T [s] (a number > 0)"


def test_smooth_is_the_default_history():
    e = only(body(bc=[_bc(velocity=5.0)]))
    assert e.key == "bc.0.duration"


def test_a_duration_only_for_smooth():
    e = only(body(bc=[_bc(velocity=5.0, history="step", duration=1e-3)]))
    assert (e.key, e.value) == ("bc.0.duration", 1e-3)
    assert e.allowed == "applies to history 'smooth' only (this is 'step')"


def test_a_duration_is_positive():
    e = only(body(bc=[_bc(velocity=5.0, duration=0.0)]))
    assert e.key == "bc.0.duration" and "greater than 0" in e.allowed


TABLE_RULE = ("history 'table' needs [[t, f], ...]: at least two pairs of finite numbers, t [s] from 0 and "
              "increasing")


@pytest.mark.parametrize("table", [
    None,  # no table
    [[0.0, 0.0]],  # one pair
    [[0.1, 0.0], [1.0, 1.0]],  # not from 0
    [[0.0, 0.0], [1.0, 1.0], [1.0, 2.0]],  # not increasing
    [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]],  # rows of three
    [[0.0], [1.0]],  # rows of one
])
def test_a_malformed_table(table):
    e = only(body(bc=[_bc(velocity=5.0, history="table", **({} if table is None else {"table": table}))]))
    assert (e.key, e.value, e.allowed) == ("bc.0.table", table, TABLE_RULE)


def test_a_table_of_non_numbers_or_nan_is_refused_by_its_type():
    e = only(body(bc=[_bc(velocity=5.0, history="table", table=[[0.0, 0.0], [1.0, math.nan]])]))
    assert e.key == "bc.0.table.1.1" and "finite number" in e.allowed
    e = only(body(bc=[_bc(velocity=5.0, history="table", table=[[0.0, 0.0], [1.0, "a"]])]))
    assert e.key == "bc.0.table.1.1" and e.value == "a"


def test_a_table_only_for_history_table():
    e = only(body(bc=[_bc(velocity=5.0, duration=1e-3, table=[[0.0, 0.0], [1.0, 1.0]])]))
    assert e.key == "bc.0.table" and e.allowed == "applies to history 'table' only (this is 'smooth')"


def test_a_displacement_cannot_be_a_step():
    e = only(body(bc=[_bc(displacement=0.3, history="step")]))
    assert (e.key, e.value) == ("bc.0.history", "step")
    assert e.allowed.startswith("a displacement cannot jump at t = 0 (an infinite velocity)")


def test_valid_conditions_of_each_kind_load():
    cfg = make_config(body(bc=[
        _bc(fixed=True, components=["x", "y"]), _bc(velocity=2.0, history="step"),
        _bc(displacement=0.1, history="table", table=[[0, 0], [1e-3, 1]], layer="inside"),
        _bc(velocity=-1.0, duration=1e-3)]))
    assert [b.history for b in cfg.bc] == ["smooth", "step", "table", "smooth"]
    assert cfg.bc[2].table == [[0.0, 0.0], [1e-3, 1.0]]


def test_a_body_needs_a_condition():
    e = only(body(bc=[]))
    assert (e.key, e.value) == ("bc", [])
    assert e.allowed == "a body needs at least one [[bc]] table (nothing else loads it)"


def test_a_condition_table_is_checked_for_its_keys():
    e = only(body(bc=[{"region": "top", "components": ["y"], "fixed": True, "value": 1.0}]))
    assert (e.key, e.value) == ("bc.0.value", 1.0) and e.allowed.startswith("unknown key")
    e = only(body(bc=[{"components": ["y"], "fixed": True}]))
    assert e.key == "bc.0.region" and e.allowed == "Field required"
    e = only(body(probe=[{**REACTION, "where": "top"}]))
    assert (e.key, e.value) == ("probe.0.where", "top") and e.allowed.startswith("unknown key")


def test_an_unknown_key_of_a_table_lists_the_tables_keys():
    e = only(body(bc=[{"region": "top", "components": ["y"], "fixed": True, "value": 1.0}]))
    assert e.key == "bc.0.value"
    assert e.allowed.startswith("unknown key; a [[bc]] table accepts: region, components, fixed, velocity")


# -- [[probe]] -------------------------------------------------------------------------------------------------------

REACTION = {"name": "f", "kind": "reaction", "region": "top"}
DISPLACEMENT = {"name": "d", "kind": "displacement", "region": "top"}


def test_a_load_curve_whose_force_is_not_a_reaction():
    e = only(body(probe=[DISPLACEMENT, {"name": "c", "kind": "load_curve", "force": "d", "displacement": "d"}]))
    assert (e.key, e.value) == ("probe.1.force", "d")
    assert e.allowed == "must name a probe of kind reaction (probes: d, c)"


def test_a_load_curve_naming_no_probe():
    e = only(body(probe=[REACTION, {"name": "c", "kind": "load_curve", "force": "f", "displacement": "gone"}]))
    assert (e.key, e.value) == ("probe.1.displacement", "gone")
    assert e.allowed == "must name a probe of kind displacement or point (probes: f, c)"


def test_a_load_curve_needs_force_and_displacement():
    errs = errors(body(probe=[{"name": "c", "kind": "load_curve"}]))
    assert [(e.key, e.value, e.allowed) for e in errs] == [
        ("probe.0.force", None, "a 'load_curve' probe needs force"),
        ("probe.0.displacement", None, "a 'load_curve' probe needs displacement")]


def test_a_probe_needs_its_kinds_keys_and_no_other():
    e = only(body(probe=[{"name": "f", "kind": "reaction"}]))
    assert (e.key, e.value, e.allowed) == ("probe.0.region", None, "a 'reaction' probe needs region")
    e = only(body(probe=[{"name": "p", "kind": "point", "point": [0.0, 1.0], "region": "top"}]))
    assert (e.key, e.value) == ("probe.0.region", "top")
    assert e.allowed == "does not apply to a 'point' probe (it takes point)"


@pytest.mark.parametrize("point", [[1.0], [1.0, 2.0, 3.0, 4.0]])
def test_a_point_is_2d_or_3d(point):
    e = only(body(probe=[{"name": "p", "kind": "point", "point": point}]))
    assert (e.key, e.value, e.allowed) == ("probe.0.point", point, "must be [x, y] or [x, y, z] [mm], finite")


def test_probe_names_are_unique_identifiers():
    errs = errors(body(probe=[REACTION, {**DISPLACEMENT, "name": "f"}]))
    assert [(e.key, e.value) for e in errs] == [("probe.0.name", "f"), ("probe.1.name", "f")]
    assert all(e.allowed == "names another probe too: probe names must be unique" for e in errs)
    e = only(body(probe=[{**REACTION, "name": "end force"}]))
    assert (e.key, e.value) == ("probe.0.name", "end force") and e.allowed.startswith("must be an identifier")


def test_a_body_without_probes_loads():
    assert make_config(body(probe=[])).probe == []


# -- [body] and [solver] of a body -----------------------------------------------------------------------------------


def test_a_mesh_needs_its_file():
    data = body(body={"kind": "mesh", "shape": None, "parameters": {}})
    data["body"] = {k: v for k, v in data["body"].items() if v is not None}
    e = only(data)
    assert (e.key, e.value, e.allowed) == ("body.file", None, "body.kind = 'mesh' needs body.file")
    assert str(e) == "body.file = None: body.kind = 'mesh' needs body.file"


def test_a_mesh_refuses_a_shapes_keys():
    errs = errors(body(body={"kind": "mesh", "file": "plate.msh"}))
    got = {e.key: (e.value, e.allowed) for e in errs}
    assert got["body.shape"] == ("plate_with_hole", "does not apply to body.kind = 'mesh'")
    assert got["body.parameters"][1] == "are a shape's (body.kind = 'shape')"
    assert set(got) == {"body.shape", "body.parameters"}


def test_a_shape_needs_its_shape_and_refuses_a_file_and_a_dimension():
    data = body(body={"file": "plate.msh", "dimension": 2})
    del data["body"]["shape"]
    got = {e.key: (e.value, e.allowed) for e in errors(data)}
    assert got == {"body.shape": (None, "body.kind = 'shape' needs body.shape"),
                   "body.file": ("plate.msh", "does not apply to body.kind = 'shape'"),
                   "body.dimension": (2, "applies to body.kind = 'mesh' (a shape has its own: box is 3D, the "
                                         "others 2D)")}


def test_a_lattice_needs_dp_and_cells_refuse_it():
    data = body()
    del data["body"]["dp"]
    e = error(data, "body.dp")
    assert (e.value, e.allowed) == (None, "an SPH body of lattice particles needs the spacing dp [mm]")
    e = error(body(body={"particles": "cells"}, solver={"method": "sph", "h": 5.0}), "body.dp")
    assert e.value == 2.0
    assert e.allowed == ("applies to body.particles = 'lattice' (with 'cells' the particles are the mesh's cell "
                         "centroids)")


def test_cells_with_lambda_need_h():
    data = body(body={"particles": "cells"})
    del data["body"]["dp"]
    e = only(data)
    assert (e.key, e.value) == ("solver.lambda", 1.3)
    assert e.allowed == "lambda = h/dp needs body.dp; with body.particles = 'cells' give solver.h [mm]"
    data["solver"] = {"method": "sph", "h": 5.0}
    assert make_config(data).body.particles == "cells"


@pytest.mark.parametrize("solver,key,value,allowed", [
    ({"h": 3.0, "lambda": 1.3}, "solver.h", 3.0, "give solver.h or solver.lambda, not both (lambda = 1.3)"),
    ({}, "solver.h", None, "method 'sph' needs exactly one of solver.h [mm] or solver.lambda"),
    ({"lambda": 0.9}, "solver.lambda", 0.9, "must be >= 1 (h >= dp)"),
    ({"h": 1.5}, "solver.h", 1.5, "must be >= body.dp = 2 mm"),
    ({"lambda": 1.3, "regularisation": "nonlocal"}, "solver.regularisation", "nonlocal",
     "'nonlocal' is explicit FE's (the bar and bodies; SPH regularises through its kernel); allowed with an SPH "
     "body: 'none'"),
])
def test_the_smoothing_length_of_a_body(solver, key, value, allowed):
    e = only(body(solver={"method": "sph", **solver}))
    assert (e.key, e.value, e.allowed) == (key, value, allowed)


def test_fe_of_a_body_refuses_the_sph_spacing():
    """Explicit FE computes on the body's mesh (tlsph.fe.bodies): SPH's body.dp is refused, naming the key."""
    e = only(body(solver={"method": "fe"}))
    assert (e.key, e.value) == ("body.dp", 2.0)
    assert "explicit FE computes on the body's mesh" in e.allowed


@pytest.mark.parametrize("plane", ["w = 3", "x = nan", "x = 1e999", "x", "x = 1 mm", 3.0])
def test_a_symmetry_plane_that_is_not_x_y_or_z_equal_c(plane):
    e = only(body(body={"symmetry": ["x = 0", plane]}) if isinstance(plane, str) else body(body={"symmetry": [plane]}))
    if isinstance(plane, str):
        assert (e.key, e.value, e.allowed) == ("body.symmetry.1", plane, PLANE_RULE)
    else:  # not a string: refused by its type
        assert e.key == "body.symmetry.0" and "valid string" in e.allowed


def test_symmetry_plane_first_and_w_equals_3():
    e = only(body(body={"symmetry": ["w = 3"]}))
    assert str(e) == f"body.symmetry.0 = 'w = 3': {PLANE_RULE}"


@pytest.mark.parametrize("text,axis,offset", [("x = 0", 0, 0.0), ("y=-2.5", 1, -2.5), (" Z = 1e2 ", 2, 100.0)])
def test_symmetry_planes_parse(text, axis, offset):
    p = parse_plane(text)
    assert (p.axis, p.offset) == (axis, offset)
    cfg = make_config(body(body={"symmetry": [text]}))
    assert cfg.body.symmetry == [text]


def test_a_body_key_unknown_or_of_the_wrong_type():
    e = only(body(body={"size": 3.0}))
    assert e.key == "body.size" and e.allowed.startswith("unknown key; [body] accepts: kind, file, file_sha256, "
                                                         "shape, parameters")
    e = only(body(body={"parameters": {"width": "wide"}}))
    assert e.key == "body.parameters.width" and e.value == "wide"
    e = only(body(body={"kind": "sphere"}))
    assert e.key == "body.kind" and "'bar', 'mesh' or 'shape'" in e.allowed


# -- the bar refuses the keys of bodies ------------------------------------------------------------------------------


def bar(**changes) -> dict:
    data = cases.case_data("sph-1d-201")
    data.update(changes)
    return data


def test_a_bar_refuses_bc_tables():
    e = only(bar(bc=[_bc(fixed=True)]))
    assert (e.key, e.value) == ("bc", "[[bc]] (1 tables)")
    assert e.allowed == ("applies to a body (body.kind = 'mesh' or 'shape'); the bar is pulled by [load] and "
                         "measured by its profiles")


def test_a_bar_refuses_probe_tables():
    e = only(bar(probe=[REACTION, DISPLACEMENT]))
    assert (e.key, e.value) == ("probe", "[[probe]] (2 tables)")
    assert e.allowed.startswith("applies to a body (body.kind = 'mesh' or 'shape')")


@pytest.mark.parametrize("key,value", [("dp", 2.0), ("file", "plate.msh"), ("shape", "l_panel"),
                                       ("plane", "stress"), ("thickness", 1.0), ("dimension", 2)])
def test_a_bar_refuses_body_keys(key, value):
    e = only(bar(body={key: value}))
    assert (e.key, e.value) == (f"body.{key}", value)
    assert e.allowed == "applies to body.kind = 'mesh' or 'shape' only; the bar is described by [geometry]"


@pytest.mark.parametrize("key,value", [("parameters", {"width": 2.0}), ("symmetry", ["x = 0"])])
def test_a_bar_refuses_a_bodys_parameters_and_symmetry(key, value):
    e = only(bar(body={"kind": "bar", key: value}))
    assert (e.key, e.value) == (f"body.{key}", value)
    assert e.allowed == ("applies to body.kind = 'mesh' or 'shape' only; the bar's symmetry planes are "
                         "geometry.symmetry_planes")


def test_a_bar_refuses_body_keys_by_its_overrides():
    with pytest.raises(InputErrors) as e:
        load_config("sph-1d-201", ["body.dp=2"])
    assert [x.key for x in e.value.errors] == ["body.dp"]


# -- the bar's config is what it was before bodies ---------------------------------------------------------------------


def test_every_bar_case_keeps_its_hash():
    """The hashes of ``tests/data/bar_hashes.json`` were computed at commit 121890508982f60c4ae9f0a5fe24325ae84dee02,
    before bodies were added, by::

        git clone -q /work/main /tmp/hashbase
        PYTHONPATH=/tmp/hashbase/src .venv/bin/python -c "import json; from tlsph.plan import cases; \\
            from tlsph.config import load_config; \\
            print(json.dumps({c: load_config(c).hash for c in cases.names()}, indent=1, sort_keys=True))" \\
            > tests/data/bar_hashes.json

    (every case of that commit is a bar). A hash that changes sends every run folder and checkpoint of that case
    to a new folder: no cached run is reused, no run resumed."""
    want = json.loads((DATA / "bar_hashes.json").read_text())
    assert sorted(BAR_CASES) == sorted(want)  # a new bar case: add its hash with the reason
    got = {c: load_config(c).hash for c in BAR_CASES}
    assert got == want


@pytest.mark.parametrize("case", ["sph-1d-201", "fe-101", "sph-3d-201", "nl-fe-801-l2.5", "paper-exp2-1d-lam3.25"])
def test_a_bars_stored_config_has_no_body_keys(case):
    cfg = load_config(case)
    d = cfg.as_dict()
    assert not {"body", "bc", "probe"} & set(d)
    assert "time_unit" not in d["output"] and cfg.output.time_unit == "L/c_e"
    assert list(d) == ["case", "description", "geometry", "material", "load", "solver", "output"]
    text = cfg.to_toml()
    assert "[body" not in text and "[[" not in text and "time_unit" not in text
    assert not {"body", "bc", "probe"} & set(cfg.physics_dict())


def test_a_bar_with_the_default_body_is_the_bar():
    plain = make_config(bar())
    explicit = make_config(bar(body={"kind": "bar", "particles": "lattice", "symmetry": [], "parameters": {}},
                               bc=[], probe=[], output={**cases.case_data("sph-1d-201").get("output", {}),
                                                        "time_unit": "L/c_e"}))
    assert explicit.as_dict() == plain.as_dict() and explicit.hash == plain.hash


def test_a_bar_in_seconds_is_refused():
    """A bar's profiles, measures, checkpoints and report read its times in L/c_e: output.time_unit = "s" on a bar
    is refused (a body's times are in seconds)."""
    data = bar()
    t_c = derive(make_config(data)).t_c
    data["output"] = {"times": [1.5 * t_c], "report_time": 1.5 * t_c, "end_time": 2 * t_c, "time_unit": "s"}
    e = only(data)
    assert (e.key, e.value) == ("output.time_unit", "s") and "must be 'L/c_e'" in e.allowed


# -- a body's config ---------------------------------------------------------------------------------------------------


def test_a_bodys_stored_config_and_hash():
    cfg = load_config(PLATE)
    d = cfg.as_dict()
    assert d["body"]["kind"] == "shape" and len(d["bc"]) == 1 and len(d["probe"]) == 4
    assert d["output"]["time_unit"] == "s"
    physics = cfg.physics_dict()
    assert not {"geometry", "load", "output", "case"} & set(physics)
    assert {"body", "bc", "probe", "material", "solver"} <= set(physics)
    # [geometry] and [load] are the bar's: they change no hash of a body, and its TOML leaves them out
    other = make_config(body(geometry={"n_x": 51}, load={"velocity": 7e4}))
    assert other.hash == cfg.hash
    data = tomllib.loads(cfg.to_toml())
    assert "geometry" not in data and "load" not in data
    assert make_config(data).hash == cfg.hash
    assert make_config(body(bc=[_bc(displacement=0.2, duration=1e-3)])).hash != cfg.hash
    assert make_config(body(probe=[])).hash != cfg.hash  # the probes are part of what a run records


def test_a_bodys_derived_quantities():
    d = derive(load_config(LPANEL))
    assert math.isnan(d.L) and d.t_c == 1.0 and d.dp == 5.0 and d.h == pytest.approx(6.5)
    assert d.n_particles == 0 and d.warnings == []


# -- scales ------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("over", [{"material.young": 5e-324}, {"material.young": 1e300},
                                  {"material.density": 5e-324}, {"solver.cfl": 5e-324}])
def test_a_bodys_scales_out_of_range_are_refused(over):
    """Each refused naming the key of the scale that fails, as the bar's: E = 1e300 gives a finite M but a wave
    speed sqrt(M/rho) that overflows, which is named by material.density (with M in the message), as for a bar."""
    with pytest.raises(InputErrors) as e:
        load_config(PLATE, over)
    want = ["material.density"] if over == {"material.young": 1e300} else list(over)
    assert [x.key for x in e.value.errors] == want


def test_the_body_cases_keep_their_config_hashes():
    """The SPH body cases' hashes of commit c81ec6c (tests/data/body_hashes.json): keys added since (body.elastic_regions,
    material.max_damage, ...) stay out of them at their defaults, so their run folders are still reused."""
    want = json.loads((DATA / "body_hashes.json").read_text())
    assert {c: load_config(c).hash for c in want} == want
