"""The config reference, read from the schema: each key's type, default, unit, allowed values and meaning.

Two things are made from it: the annotated TOML of ``tlsph show`` (:func:`annotated_toml`: every key with its
unit and meaning as a comment, still TOML that loads to the same config) and ``docs/config.md``
(:func:`markdown`). Nothing is written twice: the unit is the ``[unit]`` of a field's description (a number
without one is dimensionless, ``-``), the allowed range is pydantic's ``ge``/``gt``/``le``/``lt``, the choices are
its ``Literal``. Regenerate the page with ``python -m tlsph.config.reference --write docs/config.md``; a test
fails while it differs from what :func:`markdown` gives.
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
from tlsph.config.schema import CASE_RULE, METHODS, SECTION_MODELS, SECTIONS, SOLVERS, Config

# A unit is a bracketed word without spaces or commas: "[mm]", "[tonne/mm^3]", "[L/c_e]", "[-]"; an interval such
# as "[-L, L]" is part of the meaning, not a unit.
_UNIT = re.compile(r"\s*\[([^\]\s,]+)\]")
DIMENSIONLESS = "-"
PAGE_WIDTH = 115  # the prose of docs/*.md is wrapped at this width; tables are not
UNITS = ("-", "mm", "mm/s", "s", "MPa", "tonne/mm^3", "L/c_e", "h", "l", "steps")
"""The units a key may have (mm, tonne, s, N, MPa, mJ; times of [output] in L/c_e; lengths in units of the
smoothing length h or the nonlocal length l; a number of time steps); a test checks every numeric key against
this list."""


@dataclass(frozen=True)
class KeyDoc:
    """One key of one section, as the reference shows it."""

    section: str
    key: str  # as written in TOML (lambda, not lambda_)
    type: str  # "float", "integer", "string", "boolean", "list of floats"; ", optional" when it may be left unset
    default: Any  # None: not set
    unit: str  # "" for strings and booleans
    allowed: str  # the range, the choices, or "any"
    meaning: str  # the description without its unit


def _parts(annotation: Any) -> tuple[Any, bool]:
    """The annotation without ``None`` and whether ``None`` was allowed."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = typing.get_args(annotation)
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:  # the schema's optional keys are one type or None; anything else is refused below
            return rest[0], len(rest) < len(args)
    return annotation, False


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        kinds = {type(a) for a in typing.get_args(tp)}
        return "integer" if kinds == {int} else "string"
    if origin is list:
        (inner,) = typing.get_args(tp)
        return f"list of {_type_name(inner)}s"
    names = {bool: "boolean", int: "integer", float: "float", str: "string"}
    if tp not in names:
        raise TypeError(f"the config reference knows no type {tp!r}: add it to tlsph.config.reference")
    return names[tp]


def toml_value(value: Any) -> str:
    """A value as TOML writes it; lists on one line."""
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return tomli_w.dumps({"v": value})[len("v = "):].strip()


def _numeric(tp: Any) -> bool:
    if typing.get_origin(tp) is list:
        return _numeric(typing.get_args(tp)[0])
    if typing.get_origin(tp) is Literal:  # geometry.dimension: a number with choices
        return all(type(a) is int for a in typing.get_args(tp))
    return tp in (int, float)


def unit_and_meaning(description: str, numeric: bool) -> tuple[str, str]:
    """The unit in a field's description (``-`` for a number without one, ``""`` for anything else) and the
    description without it."""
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
    if origin is list:
        return "finite numbers"
    return "finite" if _numeric(tp) else "any"


def key_docs(model: type[BaseModel], section: str) -> list[KeyDoc]:
    """The reference of every key of one section model (for ``solver``: :class:`SPHSolver` or :class:`FESolver`)."""
    out = []
    for name, f in model.model_fields.items():
        tp, optional = _parts(f.annotation)
        unit, meaning = unit_and_meaning(f.description or "", _numeric(tp))
        out.append(KeyDoc(section, f.alias or name, _type_name(tp) + (", optional" if optional else ""),
                          f.default, unit, _allowed(model, section, f.alias or name, tp), meaning))
    return out


def section_models(method: str) -> dict[str, type[BaseModel]]:
    """The model of each section of a config whose solver is ``method``."""
    return {sec: (SOLVERS[method] if sec == "solver" else SECTION_MODELS[sec]) for sec in SECTIONS}


# -- tlsph show: the config as TOML with a comment on each key -------------------------------------------------------


def comment(doc: KeyDoc) -> str:
    """What ``tlsph show`` writes after a key: the unit (or the choices) and the meaning."""
    if doc.unit:
        head = f"[{doc.unit}]"
    elif doc.type.startswith("boolean"):
        head = ""
    else:
        head = f"one of {doc.allowed}:"
    return f"{head} {doc.meaning}".strip()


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
    for sec, model in section_models(cfg.solver.method).items():
        if lines:
            lines.append("")
        lines.append(f"[{sec}]")
        docs = {d.key: d for d in key_docs(model, sec)}
        rows = [(f"{k} = {toml_value(v)}", comment(docs[k])) for k, v in data[sec].items() if v is not None]
        pad = min(width, max(len(r) for r, _ in rows))
        lines += [f"{r:<{pad}}  # {c}" for r, c in rows]
    return "\n".join(lines) + "\n"


# -- docs/config.md ----------------------------------------------------------------------------------------------------

_SECTION_TEXT = {
    "geometry": "The bar: length 2L = `length` along x, `n_x` particles (SPH) or elements (FE) along it, a square "
                "section of `n_t` particles across in 2D/3D.",
    "material": "Table 4-1 of the paper; `model = \"elastic\"` ignores the damage keys.",
    "load": "Both ends are pulled outward at `velocity`.",
    "output": "What a run records and when it stops; these keys do not enter the config hash.",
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
    "With `geometry.dimension = 1` (or FE) `geometry.n_t` is 1; `output.vtk` left out is on in 2D/3D.",
]


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|")


def _table(docs: list[KeyDoc]) -> list[str]:
    out = ["| key | type | default | unit | allowed | meaning |", "|---|---|---|---|---|---|"]
    for d in docs:
        default = "not set" if d.default is None else f"`{toml_value(d.default)}`"
        out.append(f"| `{d.key}` | {d.type} | {default} | {_cell(d.unit)} | {_cell(d.allowed)} | "
                   f"{_cell(d.meaning)} |")
    return out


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
               "in L/c_e (L the half length, c_e = sqrt(M/rho) the P-wave speed of uniaxial strain); `h` and `l` "
               "are lengths in units of the smoothing length and of the nonlocal length. A bound such as "
               "`0 < solver.cfl <= 1` is checked when the config is loaded, and a value outside it is refused with "
               "a message naming the key."),
        "## The file",
        "",
        *_para("A config is a TOML file (or a case name, or a dict in Python) with the sections below, each "
               "optional: every key has a default. Three keys sit above the sections:"),
        "| key | meaning |",
        "|---|---|",
        f"| `{BASE_KEY}` | a built-in case (`tlsph cases`) the file starts from: the file gives only the keys it "
        "changes, which replace the case's as `--set` does (`solver.h` replaces the case's `solver.lambda`; "
        "another `solver.method` drops the case's solver keys). The base's case name is not taken over, and its "
        "description becomes `from <case> (<description>)` |",
        f"| `case` | the run's name and folder, `runs/<case>`; default: the file's name without `.toml`. It "
        f"{_cell(CASE_RULE)}. A file's case line may not name a built-in case (that "
        "folder belongs to the case): with `base` it names the run, the base gives the keys |",
        "| `description` | free text, shown by `tlsph show` and stored with the run |",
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
               "not `[output]`."),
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
