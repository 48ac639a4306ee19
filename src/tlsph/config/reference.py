"""The config reference, read from the schema: each key's type, default, unit, allowed values and meaning.

Two things are made from it: the annotated TOML of ``tlsph show`` (:func:`annotated_toml`: every key with its
unit and meaning as a comment, still TOML that loads to the same config) and ``docs/config.md``
(:func:`markdown`). Nothing is written twice: the unit is the ``[unit]`` of a field's description (a number
without one is dimensionless, ``-``), the allowed range is pydantic's ``ge``/``gt``/``le``/``lt``, the choices are
its ``Literal``. A list of rows (``bc.table``, written ``[[t, f], ...]`` in its description) has a unit per
column: ``t [s]`` where the description gives one, ``-`` where it does not; only numbers have units (a bracket in
the description of a string is part of its meaning). Regenerate the page with ``python -m tlsph.config.reference
--write docs/config.md``; a test fails while it differs from what :func:`markdown` gives.

``[body]`` is a section like the others (a bar's config leaves it out, and so does ``tlsph show``); ``[[bc]]`` and
``[[probe]]`` are arrays of tables (:data:`TABLE_MODELS`), shown one table after another, each named ``bc.<i>`` as
the messages name it.
"""

from __future__ import annotations

import argparse
import re
import sys
import textwrap
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import tomli_w
from pydantic import BaseModel

from tlsph.config.load import BASE_KEY
from tlsph.config.messages import LENGTH_RANGE, MAX_OUTPUT_TIMES, allowed_range
from tlsph.config.schema import (
    BC, CASE_RULE, METHODS, SECTION_MODELS, SECTIONS, SOLVERS, TABLE_LISTS, Config, Probe,
)
from tlsph.text import cell, md_table

# A unit is a bracketed word without spaces or commas: "[mm]", "[tonne/mm^3]", "[L/c_e]", "[-]"; an interval such
# as "[-L, L]" is part of the meaning, not a unit.
_UNIT = re.compile(r"\s*\[([^\]\s,]+)\]")
_ROWS = re.compile(r"\[\[([^\[\]]+)\],\s*\.\.\.\]")  # "[[t, f], ...]": rows whose columns are named t and f
DIMENSIONLESS = "-"
PAGE_WIDTH = 115  # the prose of docs/*.md is wrapped at this width; tables are not
UNITS = ("-", "mm", "mm/s", "s", "MPa", "tonne/mm^3", "L/c_e", "h", "l", "steps")
"""The units a key may have (mm, tonne, s, N, MPa, mJ; times of [output] in L/c_e; lengths in units of the
smoothing length h or the nonlocal length l; a number of time steps); a test checks every numeric key against
this list (each column of a list of rows, whose unit reads ``s, -``)."""
TABLE_MODELS: dict[str, type[BaseModel]] = {"bc": BC, "probe": Probe}
"""The model of each table of an array of tables (:data:`~tlsph.config.schema.TABLE_LISTS`): ``[[bc]]``,
``[[probe]]``."""
TIME_KEYS = ("times", "report_time", "end_time")
"""The keys of ``[output]`` whose unit is ``output.time_unit`` (L/c_e in the schema's descriptions)."""


@dataclass(frozen=True)
class KeyDoc:
    """One key of one section, as the reference shows it."""

    section: str
    key: str  # as written in TOML (lambda, not lambda_)
    type: str  # "float", "integer", "string", "boolean", "list of floats", "table of floats", "list of lists of
    # floats"; ", optional" when it may be left unset
    default: Any  # None: not set (and not required)
    unit: str  # "" for strings and booleans
    allowed: str  # the range, the choices, or "any"
    meaning: str  # the description without its unit
    required: bool = False  # no default: each table of [[bc]] and [[probe]] must give it


def _parts(annotation: Any) -> tuple[Any, bool]:
    """The annotation without ``None`` and whether ``None`` was allowed."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = typing.get_args(annotation)
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:  # the schema's optional keys are one type or None; anything else is refused below
            return rest[0], len(rest) < len(args)
    return annotation, False


def _plural(name: str) -> str:
    return "lists of " + name[len("list of "):] if name.startswith("list of ") else name + "s"


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        kinds = {type(a) for a in typing.get_args(tp)}
        return "integer" if kinds == {int} else "string"
    if origin is list:
        (inner,) = typing.get_args(tp)
        return f"list of {_plural(_type_name(inner))}"
    if origin is dict:  # a sub-table of named values: body.parameters
        key, value = typing.get_args(tp)
        if key is not str:
            raise TypeError(f"the config reference knows no type {tp!r}: add it to tlsph.config.reference")
        if typing.get_origin(value) in (typing.Union, types.UnionType):  # body.parameters: numbers and switches
            names = [_plural(_type_name(a)) for a in typing.get_args(value)]
            return f"table of {' and '.join(names)}"
        return f"table of {_plural(_type_name(value))}"
    names = {bool: "boolean", int: "integer", float: "float", str: "string"}
    if tp not in names:
        raise TypeError(f"the config reference knows no type {tp!r}: add it to tlsph.config.reference")
    return names[tp]


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def toml_key(key: str) -> str:
    """A key as TOML writes it: bare when it can be, else quoted."""
    return key if _BARE_KEY.fullmatch(key) else toml_value(key)


def toml_value(value: Any) -> str:
    """A value as TOML writes it; lists and tables on one line (a table inline, ``{a = 1.0, b = 2.0}``)."""
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    return tomli_w.dumps({"v": value})[len("v = "):].strip()


def _numeric(tp: Any) -> bool:
    if typing.get_origin(tp) is list:
        return _numeric(typing.get_args(tp)[0])
    if typing.get_origin(tp) is dict:
        value = typing.get_args(tp)[1]
        if typing.get_origin(value) in (typing.Union, types.UnionType):  # numbers and switches: the numbers' unit
            return any(_numeric(a) for a in typing.get_args(value))
        return _numeric(value)
    if typing.get_origin(tp) is Literal:  # geometry.dimension: a number with choices
        return all(type(a) is int for a in typing.get_args(tp))
    return tp in (int, float)


def _rows_unit(description: str) -> tuple[str, str] | None:
    """The units of the columns of a list of rows whose description writes them ``[[t, f], ...]``, ``, ``-joined
    (``t [s]`` in the description: ``s``; a column without a unit: ``-``), and the description without them;
    None when the description names no columns."""
    m = _ROWS.search(description)
    if m is None:
        return None
    units, meaning = [], description
    for name in (n.strip() for n in m.group(1).split(",")):
        u = re.search(rf"(?<![\w\[]){re.escape(name)}(\s*\[([^\]\s,]+)\])", meaning[m.end():])
        if u is None:
            units.append(DIMENSIONLESS)
            continue
        units.append(u.group(2))
        at = m.end() + u.start(1)
        meaning = meaning[:at] + meaning[m.end() + u.end(1):]
    return ", ".join(units), meaning.strip()


def unit_and_meaning(description: str, numeric: bool, rows: bool = False) -> tuple[str, str]:
    """The unit in a field's description (``-`` for a number without one, ``""`` for anything else) and the
    description without it. Only a number has a unit: a bracket in the description of a string or a boolean
    (``bc.history``'s ``(t [s], f) pairs``) is part of its meaning. ``rows``: a list of rows (a list of lists of
    numbers), whose unit is one per column (:func:`_rows_unit`)."""
    if not numeric:
        return "", description
    if rows:
        found = _rows_unit(description)
        if found is not None:
            return found
    m = _UNIT.search(description)
    if m is None:
        return (DIMENSIONLESS if numeric else ""), description
    return m.group(1), (description[:m.start()] + description[m.end():]).strip()


def _allowed(model: type[BaseModel], section: str, key: str, tp: Any) -> str:
    if (section, key) == ("solver", "method"):  # each solver model allows its own tag; a config, either
        return ", ".join(toml_value(m) for m in METHODS)
    origin = typing.get_origin(tp)
    if origin is Literal:
        return ", ".join(toml_value(a) for a in typing.get_args(tp))
    if tp is bool:
        return "true, false"
    rng = allowed_range(model, [section, key])
    if rng:
        return rng
    if origin is list and typing.get_origin(typing.get_args(tp)[0]) is Literal:  # each item one of the choices
        return _allowed(model, section, key, typing.get_args(tp)[0])
    if origin in (list, dict):
        return "finite numbers" if _numeric(tp) else "any"
    return "finite" if _numeric(tp) else "any"


def _rows_type(tp: Any) -> bool:
    """A list of lists: rows with one unit per column."""
    return typing.get_origin(tp) is list and typing.get_origin(typing.get_args(tp)[0]) is list


def key_docs(model: type[BaseModel], section: str) -> list[KeyDoc]:
    """The reference of every key of one section model (for ``solver``: :class:`SPHSolver` or :class:`FESolver`)."""
    out = []
    for name, f in model.model_fields.items():
        tp, optional = _parts(f.annotation)
        unit, meaning = unit_and_meaning(f.description or "", _numeric(tp), _rows_type(tp))
        required = f.is_required()
        default = None if required else f.get_default(call_default_factory=True)
        out.append(KeyDoc(section, f.alias or name, _type_name(tp) + (", optional" if optional else ""),
                          default, unit, _allowed(model, section, f.alias or name, tp), meaning, required))
    return out


def section_models(method: str) -> dict[str, type[BaseModel]]:
    """The model of each section of a config whose solver is ``method``."""
    return {sec: (SOLVERS[method] if sec == "solver" else SECTION_MODELS[sec]) for sec in SECTIONS}


# -- tlsph show: the config as TOML with a comment on each key -------------------------------------------------------


def comment(doc: KeyDoc, time_unit: str | None = None) -> str:
    """What ``tlsph show`` writes after a key: the unit (or the choices) and the meaning. ``time_unit``: the
    config's ``output.time_unit``, the unit of the output times (:data:`TIME_KEYS`) when it is not L/c_e."""
    unit = doc.unit
    if time_unit and doc.section == "output" and doc.key in TIME_KEYS:
        unit = time_unit
    if unit:
        head = f"[{unit}]"
    elif doc.type.startswith("boolean") or doc.allowed == "any":
        head = ""
    else:
        head = f"one of {doc.allowed}:"
    return f"{head} {doc.meaning}".strip()


def shown_sections(cfg: Config) -> list[str]:
    """The sections of ``cfg`` that its TOML holds, in order: a bar's without ``[body]`` (at its default, left out
    of its config), a body's without ``[geometry]`` and ``[load]`` (only the bar reads them), as
    :meth:`Config.to_toml`."""
    data = cfg.as_dict()
    return [s for s in SECTIONS if s in data and (cfg.is_bar or s not in ("geometry", "load"))]


def _key_lines(docs: dict[str, KeyDoc], values: dict[str, Any], width: int, time_unit: str | None) -> list[str]:
    rows = [(f"{toml_key(k)} = {toml_value(v)}", comment(docs[k], time_unit)) for k, v in values.items()
            if v is not None]
    if not rows:
        return []
    pad = min(width, max(len(r) for r, _ in rows))
    return [f"{r:<{pad}}  # {c}" for r, c in rows]


def annotated_toml(cfg: Config, base: str | None = None, case: bool = True, description: bool = True,
                   width: int = 36) -> str:
    """``cfg`` as TOML with each key's unit and meaning as a comment; it loads back to ``cfg``.

    ``base``: write ``base = "<case>"`` first; ``case`` / ``description``: write those lines (left out when
    loading the text gives the same value anyway, see ``tlsph show``). Unset keys (``solver.h`` when ``lambda``
    is given) are left out, as in :meth:`Config.to_toml`.
    """
    data = cfg.as_dict()
    lines = []
    if base is not None:
        lines.append(f"{BASE_KEY} = {toml_value(base)}")
    if case and cfg.case is not None:
        lines.append(f"case = {toml_value(cfg.case)}")
    if description:
        lines.append(f"description = {toml_value(cfg.description)}")
    time_unit = None if cfg.output.time_unit == "L/c_e" else cfg.output.time_unit
    models = section_models(cfg.solver.method)
    for sec in shown_sections(cfg):
        if lines:
            lines.append("")
        lines.append(f"[{sec}]")
        docs = {d.key: d for d in key_docs(models[sec], sec)}
        tables = {k: v for k, v in data[sec].items() if isinstance(v, dict)}  # body.parameters: a sub-table
        lines += _key_lines(docs, {k: v for k, v in data[sec].items() if k not in tables}, width, time_unit)
        for k, v in tables.items():
            if not v:  # an empty table is the default: nothing to write
                continue
            d = docs[k]
            lines += ["", f"[{sec}.{toml_key(k)}]  # {d.meaning}"]
            lines += _key_lines({n: KeyDoc(sec, n, "float", None, d.unit, d.allowed, "") for n in v}, v, width,
                                time_unit)
    for name in TABLE_LISTS:
        docs = {d.key: d for d in key_docs(TABLE_MODELS[name], name)}
        for i, t in enumerate(data.get(name, [])):
            lines += ["", f"[[{name}]]  # {name}.{i}"]
            lines += _key_lines(docs, t, width, time_unit)
    return "\n".join(lines) + "\n"


# -- docs/config.md ----------------------------------------------------------------------------------------------------

_SECTION_TEXT = {
    "geometry": "The bar: length 2L = `length` along x, `n_x` particles (SPH) or elements (FE) along it, a square "
                "section of `n_t` particles across in 2D/3D.",
    "material": "Table 4-1 of the paper; `model = \"elastic\"` ignores the damage keys.",
    "load": "Both ends are pulled outward at `velocity`.",
    "output": "What a run records and when it stops; these keys do not enter the config hash. The times "
              "(`times`, `report_time`, `end_time`) are in `time_unit`: L/c_e for the bar, s for a body (which has "
              "no L); a bar's config leaves `time_unit` out while it is L/c_e.",
    "body": "What is discretised. `kind = \"bar\"` (the default) is the bar of `[geometry]`, pulled by `[load]`; a "
            "bar's config leaves `[body]` out (its keys other than `kind` are refused for the bar), so its hash "
            "is what it was before bodies. `kind = \"mesh\"` reads the mesh file `file` (its physical groups "
            "become named regions), `kind = \"shape\"` meshes the gmsh shape `shape` with its `parameters` (a "
            "sub-table `[body.parameters]`, lengths in mm). A body is loaded by its `[[bc]]` tables and measured "
            "by its `[[probe]]` tables; it reads neither `[geometry]` nor `[load]`, which its TOML and its hash "
            "leave out, and its times are in s.",
}
_TABLE_TEXT = {
    "bc": "An array of tables, one `[[bc]]` per condition, of a body only: the prescribed motion of a named region's "
          "`components`, either held (`fixed = true`) or a `velocity` [mm/s] or a `displacement` [mm] times the "
          "history f(t): `step` (1 from t = 0), `smooth` (t/T - sin(2 pi t/T)/(2 pi) up to T = `duration` [s], 1 "
          "after) or `table` (f linear between the (t [s], f) pairs of `table`, held after the last). A message "
          "names the n-th table (from 0) `bc.n`, e.g. `bc.0.duration`.",
    "probe": "An array of tables, one `[[probe]]` per measurement, of a body only, recorded every "
             "`output.history_stride` steps into result.h5 as `/probes/<name>`: a `reaction` (the force [N] of a "
             "region's prescribed components on the body), a region's mean `displacement` [mm], the displacement of "
             "the particle nearest a `point` [mm], or a `load_curve`: the reaction probe `force` against the "
             "displacement or point probe `displacement`, both in `component`. A message names the n-th table "
             "`probe.n`.",
}
_SOLVER_TEXT = {
    "sph": "Total-Lagrangian SPH (also when `method` is left out). Give the smoothing length as `h` or as "
           "`lambda` = h/dp, one of them (the built-in cases give `lambda = 1.3`).",
    "fe": "Explicit FE with two-node elements, 1D only.",
}
_RELATIONS = [
    "`material.eps_f` > `material.eps_i`.",
    "SPH: exactly one of `solver.h` and `solver.lambda`; h >= dp = `geometry.length` / `geometry.n_x` "
    "(lambda >= 1), and 2h <= L (h <= `geometry.length` / 4).",
    "FE: `geometry.dimension` = 1.",
    "`solver.regularisation = \"nonlocal\"`: FE only, and it needs `material.nonlocal_length`, shorter than the "
    "bar.",
    "Every `output.times` lies in [0, `output.end_time`], there is at least one, and `output.report_time` is one "
    "of them.",
    f"`output.times` lists at most {MAX_OUTPUT_TIMES} times (result.h5 stores the config as HDF5 attributes, and an "
    "attribute holds at most 8183 numbers).",
    "`load.velocity` < c_e = sqrt(M/rho), M = E(1-nu)/((1+nu)(1-2nu)); `geometry.length` in "
    f"[{LENGTH_RANGE[0]:g}, {LENGTH_RANGE[1]:.0f}] mm; the wave speed, the spacing and the time step finite and "
    "positive.",
    "With `geometry.dimension = 1` (or FE) `geometry.n_t` is 1; `output.vtk` left out is on in 2D/3D (and for a "
    "body).",
    "The bar (`body.kind = \"bar\"`) refuses `[[bc]]`, `[[probe]]` and every key of `[body]` but `kind`.",
    "A body (`body.kind = \"mesh\"` or `\"shape\"`): `mesh` needs `body.file`, `shape` needs `body.shape`, and "
    "each refuses the other's key; `body.parameters` are a shape's, `body.dimension` a mesh's; SPH without `solver.regularisation = \"nonlocal\"` (FE: tri3, quad4, tet4, hex8; "
    "`material.nonlocal_visibility` with FE's nonlocal damage of a 2D body only; a 3D body refuses the "
    "`band_width` probe); with `body.particles = "
    "\"lattice\"` it needs `body.dp`, with `\"cells\"` it refuses it; exactly one of `solver.h` and "
    "`solver.lambda` (lambda needs `body.dp`), h >= dp; at least one `[[bc]]`. Each `body.symmetry` is "
    "`'x = c'`, `'y = c'` or `'z = c'` with c a number [mm].",
    "Each `[[bc]]`: exactly one of `fixed = true`, `velocity` and `displacement`; `components` lists each of x, "
    "y, z at most once, and one at least; a fixed condition has no `history`, `duration` or `table`; `duration` "
    "is needed by `history = \"smooth\"` and refused by the others, `table` is needed by `history = \"table\"` "
    "(at least two [t, f] pairs of finite numbers, t [s] from 0 and increasing) and refused by the others; a "
    "`displacement` cannot be a `step`.",
    "Each `[[probe]]`: a unique `name`, an identifier; `reaction` and `displacement` need `region`, `point` "
    "needs `point` ([x, y] or [x, y, z] mm), `load_curve` needs `force` (the name of a reaction probe) and "
    "`displacement` (of a displacement or point probe); a key of another kind is refused.",
    "What needs the body itself (that each region named exists, the mesh file's cells) is checked when the "
    "problem is built, before anything is written.",
]


def _table(docs: list[KeyDoc]) -> list[str]:
    rows = []
    for d in docs:
        default = "required" if d.required else "not set" if d.default is None else f"`{toml_value(d.default)}`"
        rows.append([f"`{d.key}`", d.type, default, cell(d.unit), cell(d.allowed), cell(d.meaning)])
    return md_table(["key", "type", "default", "unit", "allowed", "meaning"], rows)


def _para(text: str) -> list[str]:
    """A paragraph wrapped as the other pages of docs/ are (code spans kept whole)."""
    return textwrap.wrap(text, PAGE_WIDTH, break_long_words=False, break_on_hyphens=False) + [""]


def markdown() -> str:
    """The text of ``docs/config.md``: every key of every section, and of both solver methods."""
    lines = [
        "# Config reference",
        "",
        *_para("Generated from the schema (`tlsph.config.schema`) by `python -m tlsph.config.reference --write "
               "docs/config.md`; a test keeps this file in step with the code. `tlsph show CASE|FILE|RUN_DIR` "
               "prints a config in this form, every key with its unit and meaning as a TOML comment."),
        *_para("Units: mm, tonne, s, N, MPa, mJ; `-` is dimensionless; times of `[output]` and `load.ramp_time` are "
               "in L/c_e (L the half length, c_e = sqrt(M/rho) the P-wave speed of uniaxial strain; a body's "
               "times of `[output]` are in s, `output.time_unit`); `h` and `l` "
               "are lengths in units of the smoothing length and of the nonlocal length; a list of rows has a unit "
               "per column (`s, -`). A bound such as "
               "`0 < solver.cfl <= 1` is checked when the config is loaded, and a value outside it is refused with "
               "a message naming the key."),
        "## The file",
        "",
        *_para("A config is a TOML file (or a case name, or a dict in Python) with the sections below, each "
               "optional: every key has a default. Three keys sit above the sections:"),
        *md_table(["key", "meaning"], [
            [f"`{BASE_KEY}`", "a built-in case (`tlsph cases`) the file starts from: the file gives only the keys it "
             "changes, which replace the case's as `--set` does (`solver.h` replaces the case's `solver.lambda`; "
             "another `solver.method` drops the case's solver keys). The base's case name is not taken over, and its "
             "description becomes `from <case> (<description>)`"],
            ["`case`", f"the run's name and folder, `runs/<case>`; default: the file's name without `.toml`. It "
             f"{cell(CASE_RULE)}. A file's case line may not name a built-in case (that "
             "folder belongs to the case): with `base` it names the run, the base gives the keys"],
            ["`description`", "free text, shown by `tlsph show` and stored with the run"],
        ]),
        "",
        "```toml",
        f'{BASE_KEY} = "sph-1d-201"      # my.toml: runs into runs/my',
        "",
        "[load]",
        "velocity = 7e4",
        "```",
        "",
        *_para("`tlsph show sph-1d-201 > my.toml` writes a built-in case this way (`base` and every key, no case "
               "line); `--set section.key=value` overrides a key of a case or a file. The config hash covers "
               "`[geometry]`, `[material]`, `[load]` and `[solver]` but `solver.energy_tolerance`: not the names, "
               "not `[output]`; a body's hash covers `[material]`, `[solver]`, `[body]`, `[[bc]]` and `[[probe]]` "
               "instead of `[geometry]` and `[load]`."),
    ]
    for sec in SECTIONS:
        if sec == "solver":
            lines += ["## `[solver]`", "",
                      "The keys depend on `method`; a key of the other method is refused.", ""]
            for method, model in SOLVERS.items():
                lines += [f"### `[solver]` with `method = \"{method}\"`", "", *_para(_SOLVER_TEXT[method])]
                lines += _table(key_docs(model, sec)) + [""]
            continue
        lines += [f"## `[{sec}]`", "", *_para(_SECTION_TEXT[sec])]
        lines += _table(key_docs(SECTION_MODELS[sec], sec)) + [""]
    for name in TABLE_LISTS:
        lines += [f"## `[[{name}]]`", "", *_para(_TABLE_TEXT[name])]
        lines += _table(key_docs(TABLE_MODELS[name], name)) + [""]
    lines += ["## Checks between keys", "",
              "Checked when a config is loaded, after the bounds above:", ""]
    for r in _RELATIONS:
        first, *rest = textwrap.wrap(r, PAGE_WIDTH - 2, break_long_words=False, break_on_hyphens=False)
        lines += [f"- {first}", *(f"  {x}" for x in rest)]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m tlsph.config.reference",
                                description="print (or write) docs/config.md, generated from the config schema")
    p.add_argument("--write", metavar="FILE", default=None, help="write it to FILE (e.g. docs/config.md)")
    args = p.parse_args(argv)
    text = markdown()
    if args.write is None:
        sys.stdout.write(text)
    else:
        Path(args.write).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
