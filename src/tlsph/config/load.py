"""Building a :class:`~tlsph.config.schema.Config`: from a case name, a TOML file or plain data, with ``--set``
overrides, and from the config data stored by an older tlsph (:func:`migrate`).

A TOML file (or a dict) may start from a built-in case, ``base = "sph-1d-201"``, and give only the keys it
changes (:func:`read_spec`). The base is resolved here, one layer above the case registry: :mod:`tlsph.plan.cases` is
plain data that imports nothing of the config (a case is validated where it is used), so the import goes one way,
config -> cases, and no cycle can form.
"""

from __future__ import annotations

import contextlib
import copy
import difflib
import hashlib
import operator
import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from tlsph.body.mesh import MESH_LIMIT
from tlsph.config.messages import check_relations, errors_from_pydantic
from tlsph.config.schema import (
    CASE_MAX_LEN, CASE_PATTERN, DEFAULT_METHOD, FE_LATER_KEYS, NOT_HASHED, SECTIONS, SOLVERS, Config, accepted_keys,
)
from tlsph.errors import InputError, InputErrors
from tlsph.inputs import INPUT_LIMIT, file_sha256, read_input  # noqa: F401  (INPUT_LIMIT: part of its interface)
from tlsph.plan import cases


def make_config(data: dict | None = None) -> Config:
    """Validate nested plain data (as read from TOML) into a :class:`Config`; raise :class:`InputErrors`."""
    data = data or {}
    if not isinstance(data, dict):
        raise InputErrors([InputError("config", data, "must be a table of sections")])
    try:
        cfg = Config.model_validate(data)
    except ValidationError as err:
        raise errors_from_pydantic(err) from None
    check_relations(cfg)
    return cfg


def parse_value(text: str) -> Any:
    """A ``--set`` value: a TOML literal (``7e4``, ``true``, ``[0.5, 1.5]``, ``"x"``) or else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _method_of(solver: Any) -> Any:
    return solver.get("method", DEFAULT_METHOD) if isinstance(solver, dict) else None


def apply_overrides(data: dict, overrides: list[str] | dict[str, Any] | None) -> dict:
    """Apply ``key=value`` overrides (``section.key``) to nested config data, returning a new dict.

    Overrides replace what the base data says about the same thing. ``solver.h`` and ``solver.lambda`` are two
    ways to give the smoothing length: setting one drops the other from the base. ``solver.method`` picks the
    keys ``[solver]`` accepts: changing it drops from the base the solver keys the new method does not accept
    (an SPH case's ``lambda`` when ``solver.method=fe``). Keys given in the overrides themselves are never
    dropped: a key of the other method given there is refused by :func:`make_config`.
    """
    out = copy.deepcopy(data)
    if not overrides:
        return out
    items = _override_items(overrides)
    given: dict[str, set] = {}
    for key, _ in items:
        if "." in key:
            sec_name, k = key.split(".", 1)
            given.setdefault(sec_name, set()).add(k)
    base_method = _method_of(out.get("solver", {}))
    for key, value in items:
        parts = key.split(".")
        if len(parts) == 1 and parts[0] in ("case", "description"):
            out[parts[0]] = value
            continue
        if len(parts) != 2 or parts[0] not in SECTIONS:
            raise InputError(key, value, f"override keys are section.key with a section of {', '.join(SECTIONS)}")
        sec = out.setdefault(parts[0], {})
        if not isinstance(sec, dict):
            raise InputError(parts[0], sec, "must be a table")
        if isinstance(value, str) and not isinstance(overrides, dict):
            value = parse_value(value)
        sec[parts[1]] = value
        # h and lambda are two ways to say one thing: overriding one replaces the other from the base config
        if parts[0] == "solver" and parts[1] in ("h", "lambda"):
            other = "lambda" if parts[1] == "h" else "h"
            if other not in given["solver"]:
                sec.pop(other, None)
    solver = out.get("solver")
    new_method = _method_of(solver)
    if ("method" in given.get("solver", ()) and new_method != base_method and isinstance(new_method, str)
            and new_method in SOLVERS):  # a method that is not a string (a list, a table) is refused by make_config
        keep = set(accepted_keys(SOLVERS[new_method])) | given["solver"]
        for k in [k for k in solver if k not in keep]:
            del solver[k]
    return out


def _split_override(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise InputError("--set", text, "must be key=value, e.g. --set load.velocity=7e4")
    k, v = text.split("=", 1)
    return k.strip(), v.strip()


def read_toml(path: str | Path, what: str = "config file") -> dict:
    """The tables of a TOML file (:func:`read_input`); an unreadable or invalid file is an :class:`InputError`
    naming ``what``."""
    p = Path(path)
    raw = read_input(p, what)
    try:
        return tomllib.loads(raw.decode("utf-8-sig"))  # (a byte-order mark, as some editors write, is not TOML)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise InputError(what, str(p), f"is not valid TOML ({e})") from None
    except RecursionError:  # arrays or tables nested thousands deep
        raise InputError(what, str(p), "is nested more deeply than a config may be (arrays or tables within "
                         "each other, hundreds deep)") from None


def _without_none(data: dict) -> dict:
    out = {k: v for k, v in data.items() if v is not None}
    for sec in SECTIONS:
        if isinstance(out.get(sec), dict):
            out[sec] = {k: v for k, v in out[sec].items() if v is not None}
    return out


BASE_KEY = "base"
"""The top-level key of a TOML file (or dict) that names the built-in case it starts from."""


@dataclass(frozen=True)
class Source:
    """What a spec stands for, before overrides (:func:`read_spec`).

    ``data``: nested config data with ``base`` resolved; ``base``: the built-in case it starts from (a case given
    by name is its own base), None without one; ``default_case``: the case name the data gets when nothing names
    it (a case's own name, a file's stem, None for a dict or a Config), which ``tlsph show`` leaves out.
    """

    data: dict
    base: str | None = None
    default_case: str | None = None


def _cases_text() -> str:
    return (f"the built-in cases are {', '.join(cases.names(paper=False))}, each also prefixed paper- "
            "(`tlsph cases` describes them)")


def base_data(name: Any) -> dict:
    """The config data of the built-in case ``name`` as a base: its keys, not its case name (a config that starts
    from a case is another run, in another folder), and the description ``from <case> (<its description>)``."""
    if not isinstance(name, str) or name not in cases.REGISTRY:
        close = difflib.get_close_matches(name, list(cases.REGISTRY), n=3) if isinstance(name, str) else []
        hint = f"did you mean {', '.join(close)}? " if close else ""
        raise InputError(BASE_KEY, name, f"must name a built-in case, e.g. base = \"sph-1d-201\"; {hint}"
                                         f"{_cases_text()}")
    data = cases.case_data(name)
    del data["case"]
    # the keys given over the base may change what the case's own description says (its lambda, its velocity)
    data["description"] = f"from {name} ({data['description']})"
    return data


def with_base(data: dict) -> tuple[dict, str | None]:
    """``data`` over the case its ``base`` names (a new dict, without ``base``), and that base (None without one).

    The keys given replace the base's as ``--set`` overrides do (:func:`apply_overrides`): ``solver.h`` drops
    the base's ``solver.lambda`` (and the reverse), a new ``solver.method`` drops the base's solver keys of the
    other method. A key that is no ``section.key`` (an unknown top-level key, a section that is not a table) is
    passed on as given, for :func:`make_config` to name.
    """
    if BASE_KEY not in data:
        return data, None
    rest = dict(data)
    name = rest.pop(BASE_KEY)
    out = base_data(name)
    over: dict[str, Any] = {}
    for key, value in rest.items():
        if key in SECTIONS and isinstance(value, dict):
            for k, v in value.items():
                if "." in k:  # a quoted dotted key inside a table is an unknown key, not a path
                    out.setdefault(key, {})[k] = v
                else:
                    over[f"{key}.{k}"] = v
        elif key in ("case", "description"):
            over[key] = value
        else:
            out[key] = value
    return apply_overrides(out, over), name


def _file_data(path: Path) -> dict:
    data = read_toml(path)
    body = data.get("body")
    if isinstance(body, dict) and isinstance(body.get("file"), str) and not Path(body["file"]).is_absolute():
        # a mesh file is named relative to the config file's folder; stored as an absolute path, so that the
        # config means the same file from any working folder (a run folder's config, a study's workers)
        try:
            body["file"] = str((path.parent / body["file"]).resolve())
        except (OSError, RuntimeError):  # a symlink loop: refused, naming it, when the file is checked
            body["file"] = os.path.abspath(path.parent / body["file"])
    if isinstance(body, dict) and isinstance(body.get("file"), str) and "file_sha256" not in body:
        with contextlib.suppress(InputError):  # (a file that cannot be read is refused, naming it, when built)
            body["file_sha256"] = file_sha256(body["file"], "body.file", MESH_LIMIT)
    case = data.get("case")
    if isinstance(case, str) and case in cases.REGISTRY:
        # a file is another run than the case of the same name: it must not write into (or be reused from)
        # runs/<case>, which the study and `tlsph reproduce` own
        raise InputError("case", case, f"names a built-in case; a config file runs into runs/<file name> "
                         f"(here runs/{path.stem}) or runs/<its own case name>: leave the case line out or name "
                         f"the run otherwise, and write base = \"{case}\" to start from that case")
    return data


def read_spec(spec: str | Path | dict | Config) -> Source:
    """The data a case name, a TOML file, a dict or a Config stands for (:class:`Source`), ``base`` resolved.

    A spec that ends in ``.toml`` or names a file is a TOML file, anything else a case name. A file without a
    case line is named after its stem (``my.toml`` runs into ``runs/my``); its case line may not name a built-in
    case. ``base`` with a case line: the case line names the run, the base gives the keys.
    """
    if isinstance(spec, Config):
        return Source(_without_none(spec.as_dict()))
    if isinstance(spec, dict):
        data, base = with_base(spec)
        return Source(data, base)
    s = str(spec)
    if not s.strip():  # (Path("") is the current folder)
        raise InputError("case", s, "is empty: give a case name (see `tlsph cases`) or a TOML file")
    if s.endswith(".toml") or Path(s).is_file():
        p = Path(s)
        data, base = with_base(_file_data(p))
        data.setdefault("case", p.stem)
        return Source(data, base, p.stem)
    if s not in cases.REGISTRY and Path(s).is_dir():  # not "unknown case" for a run folder or an empty one
        raise InputError("case", s, "is a folder, not a case or a TOML file (`tlsph show DIR` and `tlsph view DIR` "
                         "read a run folder; `tlsph run DIR --resume` is `tlsph run CASE|FILE --out DIR --resume`)")
    return Source(cases.case_data(s), s, s)


def load_config(spec: str | Path | dict | Config, overrides: list[str] | dict | None = None) -> Config:
    """A config from a case name, a TOML file, a dict or a Config (:func:`read_spec`), with overrides applied.

    Overrides that change the physics rename the run (:func:`overridden_name`): ``sph-1d-201`` with
    ``load.velocity=2e6`` is the case ``sph-1d-201-velocity2000000``, whose description ends ``(overrides:
    load.velocity = 2e+06)``, so it runs into its own folder (``runs/<case>``), never into the folder of the case
    it starts from. Overrides that set ``case`` name the run themselves; ``[output]`` keys and
    ``solver.energy_tolerance`` (what the config hash leaves out: they change what is recorded, not the physics,
    so ``--resume --set output.end_time=3`` extends the run in its own folder) and overrides that change nothing
    keep the name. A config renamed so and given more overrides is named from the case it started from, with
    all its overrides (not ``...-velocity2000000-velocity3000000``).

    >>> load_config("sph-1d-201", {"load.velocity": 7e4}).case
    'sph-1d-201-velocity70000'
    """
    data = read_spec(spec).data
    cfg = make_config(apply_overrides(data, overrides))
    keys = _changed_keys(data, cfg, overrides)
    if not keys or cfg.case is None:
        return cfg
    case, description, earlier = _started_from(data)
    after = cfg.as_dict()
    changes = {k: _value_at(after, k) for k in dict.fromkeys(earlier + keys)}
    update = {"case": overridden_name(case, changes)}
    if not any(k == "description" for k, _ in _override_items(overrides)):  # words the user gave stay as given
        update["description"] = (f"{description} (overrides: "
                                 + ", ".join(f"{k} = {_described(v)}" for k, v in changes.items()) + ")")
    return cfg.model_copy(update=update)


_OVERRIDES_NOTE = re.compile(r"(.*) \(overrides: (.*)\)", re.S)
_NOTE_KEY = re.compile(r"(?:^|, )([A-Za-z_]+\.[A-Za-z0-9_]+) = ")


def _started_from(data: dict) -> tuple[str, str, list[str]]:
    """The case and description that ``data`` started from, and the overrides that renamed it: its own case and
    description and none, unless its description ends ``(overrides: k = v, ...)`` and its case ends with the
    name those overrides give (a config :func:`load_config` renamed)."""
    case, description = data.get("case"), data.get("description") or ""
    m = _OVERRIDES_NOTE.fullmatch(description)
    if m is None or not isinstance(case, str):
        return case, description, []
    keys = _NOTE_KEY.findall(m.group(2))
    try:
        values = {k: _value_at(data, k) for k in keys}
        suffix = "-" + slugs([values], keys)[0] if keys else ""
    except (AttributeError, ValueError):  # a description that only looks like the note
        return case, description, []
    if not suffix or not case.endswith(suffix) or len(case) == len(suffix):
        return case, description, []
    return case[:-len(suffix)], m.group(1), keys


def _override_items(overrides: list[str] | dict | None) -> list[tuple[str, Any]]:
    if not overrides:
        return []
    return list(overrides.items()) if isinstance(overrides, dict) else [_split_override(o) for o in overrides]


def _value_at(d: dict, key: str) -> Any:
    sec, k = key.split(".", 1)
    return d.get(sec, {}).get(k)


def _changed_keys(data: dict, cfg: Config, overrides: list[str] | dict | None) -> list[str]:
    """The physics ``section.key`` overrides (:func:`_is_physics`) whose value in ``cfg`` differs from the config
    of ``data`` alone (all of them when that config does not validate alone); none when the overrides name the
    case themselves."""
    items = _override_items(overrides)
    if any(k == "case" for k, _ in items):
        return []
    keys = list(dict.fromkeys(k for k, _ in items if "." in k and _is_physics(k)))
    if not keys:
        return []
    try:
        before = make_config(data).as_dict()
    except InputErrors:
        return keys
    after = cfg.as_dict()
    return [k for k in keys if _value_at(before, k) != _value_at(after, k)]


def _is_physics(key: str) -> bool:
    """A dotted key that enters the config hash (:meth:`Config.physics_dict`): not ``[output]``, not
    :data:`NOT_HASHED`."""
    sec, k = key.split(".", 1)
    return sec != "output" and (sec, k) not in NOT_HASHED


def _described(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def overridden_name(case: str, changes: dict[str, Any]) -> str:
    """The case name of ``case`` with the overrides ``changes`` (dotted key -> value): the case, '-', and the
    overrides as a sweep names its runs (:func:`slugs`), shortened with a hash to a case name's length."""
    name = f"{case}-{slugs([changes], list(changes))[0]}"
    if len(name) > CASE_MAX_LEN:
        name = name[:CASE_MAX_LEN - 9] + "-" + hashlib.sha1(name.encode()).hexdigest()[:8]
    return name


def slug_value(v: Any) -> str:
    """A value as it appears in a run name: integers and whole floats without a point, lists joined by '_'."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v.is_integer() and abs(v) < 1e15:
            return str(int(v))
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "_".join(slug_value(x) for x in v)
    return str(v)


def _clean(s: str) -> str:
    out = "".join(c if (c.isascii() and (c.isalnum() or c in "._-")) else "_" for c in s)
    if not out or not out[0].isalnum():
        out = "r" + out
    return out


def slugs(points: list[dict], keys: list[str]) -> list[str]:
    """Readable, unique run names from the varied values (``h2.5-n_x101``): the last part of each dotted key
    (the whole key with '_' for '.' where two keys end alike) and the value; only letters, digits, '.', '_' and
    '-', a letter or digit first, at most the length a case name may have. Sweeps name their runs so, and
    :func:`overridden_name` a run with overrides."""
    last = [k.rsplit(".", 1)[-1] for k in keys]
    short = [k.replace(".", "_") if last.count(s) > 1 else s for k, s in zip(keys, last)]
    seen: dict[str, int] = {}
    out = []
    for p in points:
        s = _clean("-".join(f"{n}{slug_value(p[k])}" for n, k in zip(short, keys)))
        if len(s) > CASE_MAX_LEN - 12:
            s = s[:CASE_MAX_LEN - 21] + "-" + hashlib.sha1(s.encode()).hexdigest()[:8]
        n = seen.get(s, 0) + 1
        seen[s] = n
        out.append(s if n == 1 else f"{s}-{n}")
    assert all(CASE_PATTERN.fullmatch(s) and len(s) <= CASE_MAX_LEN for s in out), out
    return out


LATER_SOLVER_KEYS = {"fe": FE_LATER_KEYS}
"""[solver] keys a method gained after schema 1 (tlsph 0.1), whose stored files hold another method's key of that
name (:func:`migrate` drops them)."""


def migrate(data: dict, schema_version: int) -> dict:
    """Config data as stored by an older tlsph (``result.h5``), as data this version validates (a new dict).

    * ``schema_version`` 1 (tlsph 0.1): one ``[solver]`` held the keys of both methods, those of the other
      method at their defaults, ``h`` or ``lambda`` as None, ``cfl`` resolved. None values and the solver keys
      the stored method does not accept are dropped; every value that applied is kept, so the run is the same
      (its hash is the 0.2 hash of that run, not the one stored).
    * 2 and later (tlsph 0.2): unchanged.

    Applying it to data that is already current changes nothing. ``schema_version`` may be a numpy integer (an
    HDF5 attribute).
    """
    try:  # an int, or numpy's, as h5py reads an attribute
        version = None if isinstance(schema_version, bool) else operator.index(schema_version)
    except TypeError:
        version = None
    if version is None or version < 1:
        raise InputError("schema_version", schema_version, "must be a positive integer (1: tlsph 0.1)")
    out = copy.deepcopy(data)
    if version >= 2 or not isinstance(out, dict):
        return out
    out = _without_none(out)
    solver = out.get("solver")
    method = _method_of(solver)
    if method in SOLVERS:
        # the keys the method accepted then: today's, less those it gained later (FE's hourglass: the 0.1 file's
        # "hourglass" was SPH's, at its default, and must not become FE's coefficient)
        accepted = set(accepted_keys(SOLVERS[method])) - set(LATER_SOLVER_KEYS.get(method, ()))
        out["solver"] = {k: v for k, v in solver.items() if k in accepted}
    return out
