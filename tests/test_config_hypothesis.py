"""Property-based tests over the config space: whatever a user writes, the loader answers with a config or with
:class:`~tlsph.errors.InputError` naming a key, never with another exception.

Configs are generated as random keys of every section (and unknown keys, unknown sections, the other method's
solver keys, ``case`` and ``description``) with random values of random types: values in the allowed range,
out-of-range numbers, wrong types, huge and tiny floats, NaN and infinities, strings with slashes. They go
through :func:`make_config` (nested data), :func:`load_config` with a dict of overrides and with ``--set``-style
strings, then :func:`derive` and :func:`tlsph.driver.runner.check_memory`. A config that loads has finite, positive
derived scales. A few examples go through the real command line as well.

Bodies (``[body]`` with ``kind = "mesh"`` or ``"shape"``, the arrays of tables ``[[bc]]`` and ``[[probe]]``): the
keys of ``[body]`` are drawn like any section's, ``bc`` and ``probe`` as lists of tables drawn from their models
(mostly valid, else odd), over the bar cases as before and over the built-in body cases in tests of their own. A
body's config that loads derives h, c_e and the time step (it has no L) and goes through ``tlsph show`` and its
TOML back to the same hash. The range checks of a body's derived scales (the bar's ``check_scales``: an infinite
wave speed, a time step that underflows) do not exist yet: tests/test_config_bodies.py holds that gap as a strict
xfail, and here a body's c_e and time step are checked for sign and NaN only.

The profile is fixed (derandomized, no example database) so CI sees the same examples on every run.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import tomllib
import typing

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tlsph.cli.show import spec_text
from tlsph.config import SECTIONS, SOLVERS, derive, load_config, make_config
from tlsph.config.schema import BC, SECTION_MODELS, TABLE_LISTS, Probe, accepted_keys
from tlsph.driver.runner import check_memory
from tlsph.errors import InputError, InputErrors
from tlsph.plan import cases

PROFILE = settings(max_examples=300, derandomize=True, deadline=None, database=None,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
CASES = ("sph-1d-201", "fe-101", "sph-3d-101", "nl-fe-201-l2.5", "exp2-3d-lam3.25", "paper-sph-2d-151")
BODY_CASES = tuple(c for c in cases.names() if cases.get(c).group == "body")

MODELS = {**{sec: [m] for sec, m in SECTION_MODELS.items()}, "solver": list(SOLVERS.values())}
SCHEMA_KEYS = {f"{sec}.{k}" for sec, ms in MODELS.items() for m in ms for k in accepted_keys(m)}
SCHEMA_KEYS |= {"case", "description", "config", *SECTIONS, *TABLE_LISTS}  # errors name bc.<i>.<key> below "bc"
TABLE_MODELS = {"bc": BC, "probe": Probe}
REGIONS = ["top", "bottom", "left", "clamped", "load_strip", "body", "nowhere", ""]
PROBE_NAMES = ["f", "d", "p", "load", "end_force", "bad name", ""]
PLANES = ["x = 0", "y = 0", "z=-2.5", "y = 1e3", "w = 3", "x = nan", "x", ""]

ODD_FLOATS = [0.0, -0.0, 5e-324, 1e-310, 1e-300, 1e-20, 1e20, 1e300, 1.7976931348623157e308, -1e300, -1.0,
              math.nan, math.inf, -math.inf]
ODD_STRINGS = ["../x", "a/b", "/abs/path", ".hidden", "..", "", " ", "sph", "fe", "other", "nonlocal", "cubic",
               "1e5", "nan", "true", "x\ny"]


# -- values ------------------------------------------------------------------------------------------------------


def _bounds(f) -> dict:
    b = {}
    for m in f.metadata:
        for attr in ("gt", "ge", "lt", "le"):
            if getattr(m, attr, None) is not None:
                b[attr] = getattr(m, attr)
    return b


def _valid_for(f, name: str = "") -> st.SearchStrategy:
    """Values of a field's own type, mostly inside its bounds (a strategy built from the schema itself)."""
    ann = f.annotation
    args = [a for a in typing.get_args(ann) if a is not type(None)]
    if typing.get_origin(ann) is typing.Literal:
        return st.sampled_from(typing.get_args(ann))
    base = args[0] if args and typing.get_origin(ann) not in (list, dict) else ann
    b = _bounds(f)
    if typing.get_origin(base) is typing.Literal:  # an optional choice: output.time_unit, body.plane
        return st.sampled_from(typing.get_args(base))
    if typing.get_origin(base) is dict:  # body.parameters: lengths [mm] by name
        return st.dictionaries(st.sampled_from(["width", "length", "diameter", "size", "notch"]),
                               st.one_of(st.floats(0.5, 600), st.sampled_from(ODD_FLOATS)), max_size=4)
    if typing.get_origin(base) is list:
        (inner,) = typing.get_args(base)
        if typing.get_origin(inner) is typing.Literal:  # bc.components
            return st.lists(st.sampled_from(typing.get_args(inner)), max_size=3)
        if inner is str:  # body.symmetry: planes; body.elastic_regions: region names
            return st.lists(st.sampled_from(REGIONS if name == "elastic_regions" else PLANES), max_size=2)
        if typing.get_origin(inner) is list:  # bc.table: [[t, f], ...]
            return st.one_of(st.sampled_from([[[0.0, 0.0], [1e-3, 1.0]], [[0.0, 0.0], [1e-3, 1.0], [2e-3, 0.5]]]),
                             st.lists(st.lists(st.floats(0, 3, allow_nan=False), max_size=3), max_size=4))
    if base is str and name in ("region", "force", "displacement", "name", "file", "shape"):
        return st.sampled_from({"region": REGIONS, "file": ["plate.msh", "../x", ""],
                                "shape": ["plate_with_hole", "l_panel", "circle"]}.get(name, PROBE_NAMES))
    if base is bool:
        return st.booleans()
    if base is str:
        return st.text(max_size=20)
    if base is int:
        return st.integers(b.get("ge", b.get("gt", 0) + 1), b.get("le", 10**9))
    if base is float:
        lo, hi = b.get("gt", b.get("ge")), b.get("lt", b.get("le"))
        near = [f.default * s for s in (0.5, 1, 2)] if isinstance(f.default, float) else []
        extreme = [x for x in (5e-324, 1e-300, 1e-12, 1e-4, 1e7, 1e12, 1e300)
                   if (lo is None or x > lo or (x == lo and "ge" in b)) and (hi is None or x < hi)]
        return st.one_of(st.floats(lo, hi, exclude_min="gt" in b, exclude_max="lt" in b, allow_nan=False,
                                   allow_infinity=False), st.sampled_from(near or [0.0]),
                         st.sampled_from(extreme or [0.0]))
    if typing.get_origin(ann) is list:
        return st.lists(st.floats(0, 3, allow_nan=False), max_size=5)
    return st.none()


VALID = {f"{sec}.{m.model_fields[n].alias or n}": _valid_for(m.model_fields[n], n)
         for sec, ms in MODELS.items() for m in ms for n in m.model_fields}
VALID["description"] = st.text(max_size=20)

ANY_VALUE = st.one_of(
    st.integers(-10, 10**6), st.integers(), st.floats(), st.sampled_from(ODD_FLOATS), st.booleans(), st.none(),
    st.sampled_from(ODD_STRINGS), st.text(max_size=12),
    st.lists(st.one_of(st.floats(), st.integers(-5, 5), st.text(max_size=3)), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


@st.composite
def table_of(draw, model) -> dict:
    """One table of ``[[bc]]`` or ``[[probe]]``: its required keys mostly, each optional key now and then, values
    mostly of the key's type (:func:`_valid_for`), else odd numbers or anything; one in ten has an unknown key."""
    out = {}
    for n, f in model.model_fields.items():
        if draw(st.integers(0, 9)) < (9 if f.is_required() else 3):
            r = draw(st.integers(0, 9))
            out[n] = draw(_valid_for(f, n) if r < 8 else st.one_of(st.sampled_from(ODD_FLOATS), ANY_VALUE))
    if draw(st.integers(0, 9)) == 0:
        out[draw(st.sampled_from(["foo", "Region", "value"]))] = 1.0
    return out


for _name, _model in TABLE_MODELS.items():
    VALID[_name] = st.lists(table_of(_model), max_size=3)

# the keys that set the scales of a run come up more often: their extremes are what the cross-key checks catch
SCALES = ["geometry.length", "geometry.n_x", "geometry.n_t", "geometry.dimension", "material.young",
          "material.density", "material.poisson", "load.velocity", "solver.h", "solver.lambda", "solver.cfl"]
# The bar's tests draw the keys the bar had before bodies, as they did then: their examples, and so what they
# cover of the bar, are the same example for example (a new key in the draw would shift every example). The keys
# bodies added (of [body], [[bc]], [[probe]] and output.time_unit, which a bar may set too) are drawn by the tests
# of bodies below, over bar and body cases.
BAR_SECTIONS = tuple(sec for sec in SECTIONS if sec != "body")
BODY_KEYS = sorted(k for k in SCHEMA_KEYS if k.startswith("body.")) + [*TABLE_LISTS, "output.time_unit"]
BAR_KEYS = ({k for k in SCHEMA_KEYS if k.split(".")[0] in BAR_SECTIONS and "." in k} - set(BODY_KEYS)
            | {"case", "description"})
SCHEMA_KEY = st.one_of(st.sampled_from(sorted(BAR_KEYS)), st.sampled_from(SCALES))
ODD_KEY = st.one_of(
    st.builds(lambda s, k: f"{s}.{k}", st.sampled_from(BAR_SECTIONS),
              st.sampled_from(["foo", "Length", "lambda_", ""])),
    st.sampled_from(["foo", "foo.bar", "geometry.n_x.y", "solver..h", *BAR_SECTIONS]),
)
ANY_KEY = st.one_of(st.sampled_from(sorted(SCHEMA_KEYS - {"config", *SECTIONS})), st.sampled_from(SCALES),
                    st.sampled_from(BODY_KEYS))
ODD_BODY_KEY = st.one_of(st.sampled_from(["body.Kind", "body.parameters.width", "bc.0.region", "probe.name",
                                          "body", "bc", "probe"]), ODD_KEY)
CASE_NAMES = st.one_of(st.from_regex(r"[A-Za-z0-9][A-Za-z0-9._-]{0,15}", fullmatch=True), st.text(max_size=10),
                       st.sampled_from(ODD_STRINGS))


@st.composite
def key_values(draw, n_max: int = 4, keys: st.SearchStrategy = SCHEMA_KEY, odd: st.SearchStrategy = ODD_KEY) -> dict:
    """Random keys with values: mostly keys of the schema (one in ten unknown or malformed), with values mostly of
    the key's own type and range, else odd numbers (huge, tiny, NaN, inf) or anything. ``keys``: the bar's keys
    (the default) or every key (:data:`ANY_KEY`, the tests of bodies)."""
    out = {}
    for _ in range(draw(st.integers(1, n_max))):
        key = draw(odd if draw(st.integers(0, 9)) == 0 else keys)
        r = draw(st.integers(0, 9))
        if key == "solver.method":
            value = draw(st.sampled_from(["sph", "fe", "other", "SPH", ""]) if r < 8 else ANY_VALUE)
        elif key == "case":
            value = draw(CASE_NAMES if r < 8 else ANY_VALUE)
        elif key in VALID and r < 6:
            value = draw(VALID[key])
        elif r < 8:
            value = draw(st.sampled_from(ODD_FLOATS))
        else:
            value = draw(ANY_VALUE)
        out[key] = value
    return out


def _nested(base: dict, kv: dict) -> dict:
    """``kv`` written into nested config data, as a TOML file would hold it (a section may become a non-table)."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for key, value in kv.items():
        sec, _, k = key.partition(".")
        if not k:
            data[sec] = value
            continue
        if not isinstance(data.get(sec), dict):
            data[sec] = {}
        data[sec][k] = value
    return data


def _flat_keys(data: dict) -> set[str]:
    keys = set()
    for k, v in data.items():
        keys.add(str(k))
        if isinstance(v, dict):
            keys |= {f"{k}.{kk}" for kk in v}
    return keys


# -- the property ------------------------------------------------------------------------------------------------


def _errors(e: Exception) -> list[InputError]:
    errs = e.errors if isinstance(e, InputErrors) else [e]
    assert errs, "InputErrors without an error"
    return errs


def _names_an_input_key(key: str, input_keys: set[str]) -> bool:
    return (key in input_keys or key in SCHEMA_KEYS or any(key.startswith(f"{k}.") for k in input_keys if k))


def check_outcome(load, input_keys: set[str], changed: set[str] | None = None) -> None:
    """``load()`` gives a config, or InputError(s) naming keys of the input or of the schema; nothing else.

    ``changed``: the keys changed on top of a valid case; then some error must mention one of them (as
    ``section.key`` or its bare key name), since the case alone loads.
    """
    try:
        cfg = load()
    except (InputError, InputErrors) as e:
        errs = _errors(e)
        for one in errs:
            assert isinstance(one, InputError), type(one)
            assert str(one).startswith(f"{one.key} = "), str(one)
            assert one.allowed, str(one)
            assert _names_an_input_key(one.key, input_keys), (one.key, sorted(input_keys))
        if changed:
            text = "\n".join(str(one) for one in errs)
            names = set(changed) | {k.split(".")[-1] for k in changed} | {k.split(".")[0] for k in changed}
            assert any(n and n in text for n in names), (text, changed)
        return
    try:
        d = derive(cfg)  # a config that loads derives without an error, to finite, positive scales
    except ArithmeticError:
        # a body's scales are not range-checked yet (the bar's are, by check_scales): material.young = 5e-324
        # gives c_e = 0 and a division by zero; tests/test_config_bodies.py holds that gap as a strict xfail
        assert not cfg.is_bar
        return
    if not cfg.is_bar:
        check_body_outcome(cfg, d)
        return
    for name in ("L", "dp", "h", "lam", "M", "c_e", "t_c", "dt_max", "section"):
        value = getattr(d, name)
        assert math.isfinite(value) and value > 0, (name, value)
    assert 0 < d.v_over_c < 1
    assert cfg.geometry.length / 1e6 <= 1 <= cfg.geometry.length * 1e3
    if cfg.solver.method == "sph":
        assert d.h <= cfg.geometry.length / 4 * (1 + 1e-9)
    assert cfg.case is None or re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", cfg.case, re.ASCII), cfg.case
    try:
        check_memory(cfg, d)
    except InputError as e:
        assert e.key == "geometry.n_x" and "GiB" in e.allowed, str(e)


def check_body_outcome(cfg, d) -> None:
    """A body's config that loads: h, lambda and the spacing as the config gives them, t_c = 1 s (no L), a wave
    speed and a time step that are no NaN (their range is not checked yet: tests/test_config_bodies.py); its
    hash leaves out [geometry] and [load]; its TOML and its `tlsph show` text load back to the same hash."""
    b = cfg.body
    assert b.kind in ("mesh", "shape") and cfg.bc and cfg.output.time_unit in ("s", "L/c_e")
    assert d.t_c == 1.0 and math.isnan(d.L)
    if cfg.solver.method == "fe":  # FE computes on the mesh: its size and step are known once it is read or built
        assert b.dp is None and math.isnan(d.h) and math.isnan(d.dt_max) and d.M > 0 and d.c_e > 0
    else:
        assert math.isfinite(d.h) and d.h > 0, d.h
        if b.particles == "lattice":
            assert b.dp is not None and math.isfinite(d.dp) and d.dp > 0 and d.lam >= 1 - 1e-9, (d.dp, d.lam)
        else:
            assert b.dp is None and cfg.solver.h is not None
        assert d.M > 0 and d.c_e > 0 and d.dt_max >= 0, (d.M, d.c_e, d.dt_max)  # inf / 0 possible: no range check
    physics = cfg.physics_dict()
    assert "geometry" not in physics and "load" not in physics and physics["body"]["kind"] == b.kind
    assert make_config(tomllib.loads(cfg.to_toml())).hash == cfg.hash
    text = spec_text(cfg)
    assert "nan" not in text.lower(), text
    again = make_config(tomllib.loads(text))
    assert again.hash == cfg.hash and again.bc == cfg.bc and again.probe == cfg.probe


@PROFILE
@given(base=st.sampled_from([None, *CASES, *CASES]), kv=key_values())
def test_nested_data(base, kv):
    data = _nested(cases.case_data(base) if base else {}, kv)
    check_outcome(lambda: make_config(data), _flat_keys(data), set(kv) if base else None)


@PROFILE
@given(case=st.sampled_from(CASES), kv=key_values())
def test_overrides_dict(case, kv):
    keys = _flat_keys(cases.case_data(case)) | set(kv)
    check_outcome(lambda: load_config(case, kv), keys, set(kv))


# -- bodies: [body], [[bc]], [[probe]] ----------------------------------------------------------------------------


@st.composite
def body_key_values(draw) -> dict:
    """Keys of every section (a body ignores [geometry] and [load], and must still refuse their wrong values), the
    keys of [body] and the tables more often."""
    out = draw(key_values(3, ANY_KEY, ODD_BODY_KEY))
    for _ in range(draw(st.integers(0, 2))):
        key = draw(st.sampled_from(BODY_KEYS))
        out[key] = draw(VALID[key] if key in VALID and draw(st.integers(0, 9)) < 7 else ANY_VALUE)
    return out


@st.composite
def valid_bc(draw) -> dict:
    """A ``[[bc]]`` table the config accepts (its region is checked when the body is built)."""
    t = {"region": draw(st.sampled_from(REGIONS[:5])),
         "components": draw(st.lists(st.sampled_from(["x", "y", "z"]), min_size=1, max_size=3, unique=True))}
    how = draw(st.sampled_from(["fixed", "velocity", "displacement"]))
    if how == "fixed":
        t["fixed"] = True
        return t
    t[how] = draw(st.floats(-10, 10, allow_nan=False))
    history = draw(st.sampled_from(["smooth", "table"] + (["step"] if how == "velocity" else [])))
    t["history"] = history
    if history == "smooth":
        t["duration"] = draw(st.sampled_from([1e-4, 1e-3, 0.5]))
    elif history == "table":
        t["table"] = draw(st.sampled_from([[[0.0, 0.0], [1e-3, 1.0]], [[0, 0], [1, 2], [3, -1.5]]]))
    if draw(st.booleans()):
        t["layer"] = draw(st.sampled_from(["outside", "inside"]))
    return t


VALID_PROBES = st.sampled_from([
    [],
    [{"name": "f", "kind": "reaction", "region": "top"}],
    [{"name": "f", "kind": "reaction", "region": "top"}, {"name": "p", "kind": "point", "point": [1.0, 2.0, 0.0]},
     {"name": "c", "kind": "load_curve", "force": "f", "displacement": "p", "component": "x"}],
    [{"name": "d", "kind": "displacement", "region": "load_strip"}],
])


@PROFILE
@given(case=st.sampled_from(CASES), kv=body_key_values())
def test_bar_with_body_keys(case, kv):
    # a bar case given the keys of bodies: a body's config, or errors naming the keys (the bar refuses bc, probe
    # and body keys but kind)
    data = _nested(cases.case_data(case), kv)
    check_outcome(lambda: make_config(data), _flat_keys(data), set(kv))


@PROFILE
@given(base=st.sampled_from(BODY_CASES), kv=body_key_values())
def test_body_nested_data(base, kv):
    data = _nested(cases.case_data(base), kv)
    check_outcome(lambda: make_config(data), _flat_keys(data), set(kv))


@PROFILE
@given(case=st.sampled_from(BODY_CASES), kv=body_key_values())
def test_body_overrides_dict(case, kv):
    keys = _flat_keys(cases.case_data(case)) | set(kv)
    check_outcome(lambda: load_config(case, kv), keys, set(kv))


@PROFILE
@given(case=st.sampled_from(BODY_CASES), bc=st.one_of(VALID["bc"], st.lists(valid_bc(), min_size=1, max_size=3)),
       probe=st.one_of(VALID["probe"], VALID_PROBES))
def test_body_tables(case, bc, probe):
    # the conditions and probes of a body case replaced by generated tables: each error names bc.<i> or probe.<i>
    data = {**cases.case_data(case), "bc": bc, "probe": probe}
    check_outcome(lambda: make_config(data), _flat_keys(data), {"bc", "probe"})


def _literal(value) -> str:
    """A ``--set`` value text: a TOML literal of the value where there is one, else the bare text."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return {math.inf: "inf", -math.inf: "-inf"}.get(value, "nan" if math.isnan(value) else repr(value))
    if isinstance(value, str):
        return value
    return str(value)


@PROFILE
@given(case=st.sampled_from(CASES), kv=key_values(3), quote=st.booleans())
def test_set_strings(case, kv, quote):
    sets = [f"{k}={_literal(v)!r}" if quote and isinstance(v, str) else f"{k}={_literal(v)}" for k, v in kv.items()]
    keys = _flat_keys(cases.case_data(case)) | {s.split("=", 1)[0].strip() for s in sets}
    check_outcome(lambda: load_config(case, sets), keys)


@PROFILE
@given(kv=key_values(2), method=st.sampled_from(["sph", "fe"]), lam=st.sampled_from([None, 1.3, 60.0]))
def test_solver_method_switch(kv, method, lam):
    # switching the method of a case of the other method: its solver keys are dropped, the given ones are checked
    case = "fe-101" if method == "sph" else "sph-1d-201"
    over = {"solver.method": method, **({} if lam is None or method == "fe" else {"solver.lambda": lam}), **kv}
    check_outcome(lambda: load_config(case, over), _flat_keys(cases.case_data(case)) | set(over))


# -- the same through the command line: exit 2 and one message per error naming the key, never a traceback ----------

ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1"}
BAD = st.sampled_from([
    ("geometry.length", "1e-300"), ("geometry.length", "1e300"), ("load.velocity", "1e9"), ("case", "../x"),
    ("solver.lambda", "1e6"), ("material.young", "nan"), ("solver.cfl", "5e-324"), ("output.times", "[0.5, 'a']"),
])


@settings(max_examples=4, derandomize=True, deadline=None, database=None)
@given(case=st.sampled_from(["sph-1d-201", "fe-101"]), kv=BAD)
def test_cli_matches_the_loader(case, kv):
    key, text = kv
    try:
        load_config(case, [f"{key}={text}"])
        expect_ok = True
    except (InputError, InputErrors):
        expect_ok = False
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "show", case, "--set", f"{key}={text}"],
                       capture_output=True, text=True, env=ENV, timeout=60, check=False)
    both = r.stdout + r.stderr
    assert "Traceback" not in both, both
    if expect_ok:
        assert r.returncode == 0, both
        return
    assert r.returncode == 2, both
    lines = r.stderr.strip().splitlines()
    assert lines and all(line.startswith("tlsph: error: ") for line in lines), both
    assert any(key in line or key.split(".")[-1] in line for line in lines), both
