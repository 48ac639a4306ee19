"""Sweep files: a base config, fixed overrides and varied keys, run through the study driver into one folder with a
catalogue of every run (``docs/studies.md``).

A sweep file is TOML::

    name = "h-dp"                      # optional: names the folder runs/sweeps/<name> (default: the file's stem)
    base = "sph-1d-201"                # a case name, or a TOML file path relative to the sweep file
    mode = "grid"                      # optional: "grid" (every combination, the default) or "zip" (i-th with i-th)

    [set]                              # optional: overrides of every run (dotted keys, or nested tables)
    "output.end_time" = 1.5

    [vary]                             # dotted keys -> a list, or a range table
    "solver.h" = {start = 2.0, stop = 4.0, num = 5}     # linspace, both ends included
    "geometry.n_x" = [101, 201, 401]                    # or {start, stop, step}: start, start + step, ... <= stop

    [figures]                          # optional: a PNG of each key against each varied parameter
    keys = ["width_half", "dissipated_damage"]

The sweep folder holds ``runs/<slug>`` (one folder per point; the slug, from the varied values, e.g.
``h2.5-n_x101``, is also the run's ``case``), ``sweep.json`` (the sweep as resolved), ``study-manifest.json`` (the
study's manifest), ``catalogue.parquet`` (one row per point: the varied parameters, one column per dotted key,
``run``, ``status``, ``error``, every scalar of the run's summary.json, ``reused``, ``folder``) and
``figures/<key>-vs-<param>.png``. Running the same sweep again runs only what is missing or failed.

Every mistake in a sweep file raises :class:`~tlsph.errors.InputError` naming the key (``base``, ``mode``,
``[vary] solver.h``, ``[figures] keys``, ...) and what is allowed, before anything runs. pandas, pyarrow and
matplotlib are imported only where the catalogue and the figures are written or read.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from tlsph import __version__
from tlsph.config import load_config, read_toml
from tlsph.config.load import slug_value, slugs
from tlsph.config.reference import key_docs, section_models
from tlsph.config.schema import CASE_MAX_LEN, CASE_PATTERN, SECTIONS
from tlsph.driver.runner import folder_lock, prepare_out
from tlsph.driver.study import Event, Manifest, RunSpec, check_options, run_specs
from tlsph.errors import InputError, InputErrors, Interrupted, WriteError
from tlsph.inputs import file_kind, read_record
from tlsph.io.atomic import atomic_path, write_text_atomic
from tlsph.io.folder import read_summary
from tlsph.plan import cases
from tlsph.problem.measures import SUMMARY_UNITS
from tlsph.problem.scales import scales_of
from tlsph.viz.style import grid
from tlsph.io.figure import figure, save_figure

SWEEP_KEYS = ("name", "base", "mode", "set", "vary", "figures")
MODES = ("grid", "zip")
RANGE_KEYS = ("start", "stop", "num", "step")
MAX_POINTS = 100_000
CATALOGUE = "catalogue.parquet"
FIGURE_KEYS = (  # the summary numbers a figure can show (summary.json, docs/results.md)
    "peak_damage", "width_1pct", "width_half", "width_full", "count_1pct", "count_half", "count_full",
    "crack_opening", "centre_strain", "centre_stress", "dissipated_damage", "dissipated_damage_Y",
    "dissipated_numerical", "dissipated_viscosity", "stabilisation_work", "external_work", "energy_error",
    "n_free", "n_driven", "n_ghost", "n_pairs", "dp", "h", "lambda", "c_e", "v", "nonlocal_length", "steps",
    "wall_s", "setup_s",
)
DEFAULT_TABLE_KEYS = ("width_half", "dissipated_damage", "energy_error")


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file: ``base`` (a case name or an absolute TOML path), ``set`` and ``vary`` (dotted keys;
    ``vary`` maps each to its values, in order), ``mode``, the ``figures`` keys and the file it came from."""

    name: str
    base: str
    set: dict = field(default_factory=dict)
    vary: dict = field(default_factory=dict)
    mode: str = "grid"
    figures: tuple = ()
    path: str | None = None

    @property
    def params(self) -> list[str]:
        return list(self.vary)

    def points(self) -> list[dict]:
        """The varied values of each run, in order (the last key varies fastest in a grid)."""
        keys = self.params
        if self.mode == "zip":
            rows = zip(*(self.vary[k] for k in keys))
        else:
            rows = itertools.product(*(self.vary[k] for k in keys))
        return [dict(zip(keys, row)) for row in rows]

    def slugs(self) -> list[str]:
        return slugs(self.points(), self.params)

    def specs(self, out: str | Path) -> list[RunSpec]:
        """One :class:`RunSpec` per point, into ``out/runs/<slug>``, its ``case`` the slug."""
        root = Path(out) / "runs"
        return [RunSpec(self.base, {**self.set, **p, "case": s}, str(root / s), label=s, params=p)
                for p, s in zip(self.points(), self.slugs())]

    def as_dict(self) -> dict:
        return {"name": self.name, "base": self.base, "mode": self.mode, "set": self.set,
                "vary": {k: list(v) for k, v in self.vary.items()}, "figures": list(self.figures),
                "path": self.path, "tlsph_version": __version__}


# -- parsing -----------------------------------------------------------------------------------------------------------


def _is_range(v: Any) -> bool:
    return isinstance(v, dict) and bool(set(v) & set(RANGE_KEYS))


def _flatten(table: dict, prefix: str, where: str, leaf: Callable[[Any], bool]) -> dict:
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not leaf(v):
            if not v:
                raise InputError(f"{where} {key}", v, "is an empty table; give a value")
            out.update(_flatten(v, f"{key}.", where, leaf))
        else:
            out[key] = v
    return out


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


RANGE_RULE = ("a range table is {start, stop, num} (num >= 2 values from start to stop, both included) or "
              "{start, stop, step} (start, start + step, ... up to stop; step of the sign of stop - start)")


def _range(key: str, r: dict) -> list:
    where = f"[vary] {key}"
    unknown = sorted(set(r) - set(RANGE_KEYS))
    if unknown:
        raise InputError(f"{where}.{unknown[0]}", r[unknown[0]], f"unknown key; {RANGE_RULE}")
    for k in ("start", "stop"):
        if k not in r:
            raise InputError(f"{where}.{k}", None, f"is missing; {RANGE_RULE}")
        if not _number(r[k]):
            raise InputError(f"{where}.{k}", r[k], f"must be a finite number; {RANGE_RULE}")
    if ("num" in r) == ("step" in r):
        raise InputError(f"{where}", r, f"needs exactly one of num and step; {RANGE_RULE}")
    start, stop = r["start"], r["stop"]
    ints = all(isinstance(r[k], int) for k in r)
    if "num" in r:
        num = r["num"]
        if isinstance(num, bool) or not isinstance(num, int) or not 2 <= num <= MAX_POINTS:
            raise InputError(f"{where}.num", num, f"must be an integer from 2 to {MAX_POINTS}; {RANGE_RULE}")
        vals = [start + (stop - start) * i / (num - 1) for i in range(num)]
        vals[-1] = stop
    else:
        step = r["step"]
        if not _number(step) or step == 0 or (stop - start) * step < 0:
            raise InputError(f"{where}.step", step, f"must be a nonzero number of the sign of stop - start "
                             f"({stop} - {start}); {RANGE_RULE}")
        n = math.floor((stop - start) / step * (1 + 1e-12) + 1e-9) + 1
        if n > MAX_POINTS:
            raise InputError(f"{where}.step", step, f"gives {n} values, more than {MAX_POINTS}")
        vals = [start + i * step for i in range(n)]
    vals = [float(f"{v:.12g}") if isinstance(v, float) else v for v in vals]
    if ints and all(float(v).is_integer() for v in vals):
        vals = [int(v) for v in vals]
    return vals


def _check_key(where: str, key: str, value: Any) -> None:
    if key == "case":
        raise InputError(f"{where} {key}", value, "is set by the sweep: each run is named after its varied values "
                         "(the slug of its folder runs/<slug>)")
    if key == "description":
        return
    parts = key.split(".")
    if len(parts) != 2 or parts[0] not in SECTIONS:
        raise InputError(f"{where} {key}", value, f"must be a dotted key section.key with a section of "
                         f"{', '.join(SECTIONS)} (e.g. solver.h), or description")


VALUE_DEPTH = 8
"""The deepest a [vary] value may nest lists (a list of times is 1; a value nested hundreds deep overflowed
Python's stack when its slug was made)."""


def _depth(x: Any) -> int:
    d, level = 0, [x]
    while any(isinstance(v, list) for v in level) and d <= VALUE_DEPTH:  # breadth first, no recursion
        level = [y for v in level if isinstance(v, list) for y in v]
        d += 1
    return d


def _values(key: str, v: Any, mode: str) -> list:
    where = f"[vary] {key}"
    if _is_range(v):
        return _range(key, v)
    if not isinstance(v, list):
        raise InputError(where, v, f"must be a list of values or a range table; {RANGE_RULE}")
    if not v:
        raise InputError(where, v, "is an empty list: give at least one value")
    for x in v:
        if isinstance(x, dict):
            raise InputError(where, x, "a list of values holds numbers, strings, booleans or lists, not tables")
        if _depth(x) > VALUE_DEPTH:
            raise InputError(where, "[[[...]]]", f"a value nests lists more than {VALUE_DEPTH} deep: a value is a "
                             "number, a string, a boolean or a list of them")
    if mode == "grid":  # in a zip a value may come back with other values of the other keys
        reprs = [json.dumps(x, sort_keys=True) for x in v]
        dup = next((x for x, r in zip(v, reprs) if reprs.count(r) > 1), None)
        if dup is not None:
            raise InputError(where, dup, "is listed more than once: each value once")
    return list(v)


def _base(value: Any, here: Path) -> str:
    rule = "must be a case name (see `tlsph cases`) or a TOML file path relative to the sweep file"
    if value is None:
        raise InputError("base", None, f"is missing: {rule}")
    if not isinstance(value, str) or not value.strip():
        raise InputError("base", value, rule)
    p = (here / value) if not Path(value).is_absolute() else Path(value)
    if value.endswith(".toml") or "/" in value or os.sep in value or p.is_file():
        if not p.is_file() and p.exists():  # a FIFO, a device, a folder (or a link to one)
            raise InputError("base", value, f"is {file_kind(p.stat().st_mode)} ({p.absolute()}), not a TOML file; "
                             f"{rule}")
        if not p.is_file():
            raise InputError("base", value, f"no such file ({p.absolute()}); {rule}")
        return str(p.resolve())
    try:
        cases.case_data(value)
    except InputError as e:
        raise InputError("base", value, f"{e.allowed}; or a TOML file path relative to the sweep file") from None
    return value


def parse_sweep(data: Any, here: str | Path = ".", default_name: str = "sweep", path: str | None = None) -> Sweep:
    """A :class:`Sweep` from the plain data of a sweep file; ``here``: the folder relative paths start from."""
    if not isinstance(data, dict):
        raise InputError("sweep file", data, "must be a TOML table")
    for k in data:
        if k not in SWEEP_KEYS:
            raise InputError(k, data[k], f"unknown key; a sweep file accepts: {', '.join(SWEEP_KEYS)}")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not (len(name) <= CASE_MAX_LEN and CASE_PATTERN.fullmatch(name)):
        raise InputError("name", name, "must be a name of letters, digits, '.', '_' or '-', a letter or digit first "
                         "(it names the sweep folder runs/sweeps/<name>)")
    base = _base(data.get("base"), Path(here))
    mode = data.get("mode", "grid")
    if mode not in MODES:
        raise InputError("mode", mode, f"must be one of {', '.join(MODES)} (grid: every combination; zip: the i-th "
                         "value of each key together)")
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise InputError("set", fixed, "must be a table of dotted keys -> values, e.g. \"output.end_time\" = 1.5")
    fixed = _flatten(fixed, "", "[set]", lambda v: False)
    for k, v in fixed.items():
        _check_key("[set]", k, v)
    vary = data.get("vary")
    if not isinstance(vary, dict) or not vary:
        raise InputError("vary", vary, "must be a table of at least one dotted key -> a list of values or a range "
                         "table, e.g. \"solver.h\" = [2.0, 3.0]")
    vary = _flatten(vary, "", "[vary]", _is_range)
    values = {}
    for k, v in vary.items():
        _check_key("[vary]", k, v)
        if k in fixed:
            raise InputError(f"[vary] {k}", v, "is also given in [set]: give it in one of them")
        values[k] = _values(k, v, mode)
    if mode == "zip":
        lengths = {k: len(v) for k, v in values.items()}
        if len(set(lengths.values())) > 1:
            have = ", ".join(f"{k}: {n}" for k, n in lengths.items())
            raise InputError("mode", mode, f"zip needs [vary] lists of one length; have {have} values (or use "
                             "mode = \"grid\" for every combination)")
        rows = [json.dumps(r, sort_keys=True) for r in zip(*values.values())]
        dup = next((i for i, r in enumerate(rows) if rows.count(r) > 1), None)
        if dup is not None:
            point = {k: v[dup] for k, v in values.items()}
            raise InputError("vary", point, "this point comes more than once in the zip: each point once")
    n_points = math.prod(len(v) for v in values.values()) if mode == "grid" else len(next(iter(values.values())))
    if n_points > MAX_POINTS:
        raise InputError("vary", f"{n_points} runs", f"a sweep has at most {MAX_POINTS} runs")
    figs = data.get("figures", {})
    if not isinstance(figs, dict):
        raise InputError("figures", figs, "must be a table: [figures] keys = [\"width_half\", ...]")
    for k in figs:
        if k != "keys":
            raise InputError(f"[figures] {k}", figs[k], "unknown key; [figures] accepts: keys")
    keys = figs.get("keys", [])
    allowed = f"must be a list of summary numbers: {', '.join(FIGURE_KEYS)}"
    if not isinstance(keys, list):
        raise InputError("[figures] keys", keys, allowed)
    for k in keys:
        if k not in FIGURE_KEYS:
            raise InputError("[figures] keys", k, allowed)
    return Sweep(name, base, fixed, {k: tuple(v) for k, v in values.items()}, mode, tuple(keys), path)


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (:func:`parse_sweep`); relative paths in it start from its folder."""
    p = Path(path)
    return parse_sweep(read_toml(p, "sweep file"), p.parent, p.stem, str(p.resolve()))


def _where(key: str, sweep: Sweep) -> str:
    if key in sweep.vary:
        return f"[vary] {key}"
    if key in sweep.set:
        return f"[set] {key}"
    return key


def check(sweep: Sweep, out: str | Path = ".") -> list[RunSpec]:
    """The sweep's run specs, after validating the config of every point: raise :class:`InputErrors` (each
    message once, keyed ``[vary] ...`` or ``[set] ...``, naming the runs) when any is refused."""
    specs = sweep.specs(out)
    errors: dict[tuple, tuple[InputError, list[str]]] = {}
    for s in specs:
        try:
            load_config(s.spec, s.overrides)
        except (InputError, InputErrors) as e:
            for one in (e.errors if isinstance(e, InputErrors) else [e]):
                k = _where(one.key, sweep)
                errors.setdefault((k, one.allowed), (InputError(k, one.value, one.allowed), []))[1].append(s.name)
    if errors:
        out_errors = []
        for e, labels in errors.values():
            more = f" and {len(labels) - 3} more" if len(labels) > 3 else ""
            out_errors.append(InputError(e.key, e.value, f"{e.allowed} (run{'s' if len(labels) > 1 else ''} "
                                         f"{', '.join(labels[:3])}{more})"))
        raise InputErrors(out_errors)
    return specs


# -- running -----------------------------------------------------------------------------------------------------------


def default_out(sweep: Sweep) -> Path:
    return Path("runs") / "sweeps" / sweep.name


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the sweep folder, the manifest, the catalogue and the figures written."""

    sweep: Sweep
    out: Path
    manifest: Manifest
    catalogue: Path | None
    figures: list = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.manifest.complete


def run_sweep(sweep: Sweep | str | Path, out: str | Path | None = None, scheduler: str | None = None,
              workers: int | None = None, threads_per_worker: int | None = None,
              progress: bool | Callable[[Event], None] = True, serial: bool = False,
              dashboard: bool = True, force: bool = False) -> SweepResult:
    """Run a sweep (a :class:`Sweep` or a sweep file) into ``out`` (default ``runs/sweeps/<name>``) with
    :func:`tlsph.driver.study.run_specs`, then write its catalogue and figures. Every point is validated before anything
    runs (:func:`check`); complete runs are reused. The sweep holds the folder's lock while it runs (a second study
    into it is refused, naming the pid of the first, :func:`tlsph.driver.runner.folder_lock`); a folder that holds a
    sweep of another plan is refused unless ``force`` (:func:`check_plan`)."""
    sw = sweep if isinstance(sweep, Sweep) else load_sweep(sweep)
    check_options(scheduler, workers, threads_per_worker, reach=True)  # an unreachable scheduler: no folder made
    if out is not None and not str(out).strip():
        prepare_out(out)  # refuses the empty path (it would be the current folder)
    root = Path(default_out(sw) if out is None else out).absolute()
    specs = check(sw, root)  # before the folder is created: a refused sweep leaves nothing behind
    prepare_out(root)
    with folder_lock(root):
        if not force:
            check_plan(root, sw)
        write_text_atomic(root / "sweep.json", json.dumps(sw.as_dict(), indent=1) + "\n")
        try:
            manifest = run_specs(specs, scheduler=scheduler, workers=workers, threads_per_worker=threads_per_worker,
                                 progress=progress, serial=serial, manifest=root / "study-manifest.json",
                                 name=f"sweep {sw.name}", dashboard=dashboard)
        except Interrupted:
            _catalogue_after_interrupt(root, sw)
            raise
        cat = write_catalogue(root, sw, manifest)
        figs = figures(root, sw) if sw.figures else []
    return SweepResult(sw, root, manifest, cat, figs)


def _catalogue_after_interrupt(root: Path, sweep: Sweep) -> None:
    """The catalogue of an interrupted sweep, from the manifest it wrote (runs complete, cancelled, interrupted),
    so that `tlsph catalogue` shows what the folder holds; a catalogue that cannot be written leaves the earlier
    one (the interruption is what the command reports)."""
    with contextlib.suppress(OSError, ValueError, KeyError, TypeError, WriteError):
        write_catalogue(root, sweep, Manifest.read(root / "study-manifest.json"))


PLAN_KEYS = ("base", "mode", "set", "vary")
"""What makes two sweeps the same plan: the runs they hold (a new name, figures or file path are the same plan)."""


def check_plan(root: Path, sweep: Sweep) -> None:
    """Refuse (InputError on ``--out``, exit 2) a sweep into a folder whose sweep.json holds another plan
    (:data:`PLAN_KEYS`): its catalogue would list only the new sweep's runs, silently dropping the earlier ones.
    A folder without sweep.json that holds another study (study-manifest.json: `tlsph reproduce`'s) or a run
    (result.h5, summary.json) is refused too; one with an unreadable sweep.json is not."""
    if not os.path.lexists(root / "sweep.json"):
        held = [n for n in ("study-manifest.json", "summary.json", "result.h5") if os.path.lexists(root / n)]
        if held:
            kind = "a study of `tlsph reproduce`" if held[0] == "study-manifest.json" else "a run"
            raise InputError("--out", str(root), f"holds {kind} ({', '.join(held)}), not a sweep; choose another "
                             "folder, or pass --force to run this sweep there")
        return
    try:
        old = json.loads(read_record(root / "sweep.json"))
    except (OSError, ValueError, RecursionError):
        return
    new = json.loads(json.dumps(sweep.as_dict()))  # lists as JSON reads them back
    differ = [k for k in PLAN_KEYS if old.get(k) != new.get(k)] if isinstance(old, dict) else list(PLAN_KEYS)
    if differ:
        raise InputError("--out", str(root), f"holds sweep {old.get('name') if isinstance(old, dict) else '?'} of "
                         f"another plan ({', '.join(differ)} differ); choose another folder, or pass --force to run "
                         "this sweep there (its catalogue then lists this sweep's runs only)")


# -- the catalogue -----------------------------------------------------------------------------------------------------


def _scalar(v: Any) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def catalogue_rows(root: Path, sweep: Sweep, manifest: Manifest) -> list[dict]:
    """One row per run: the varied values, run, status, error, the summary's scalars, reused, folder."""
    rows = []
    for e in manifest:
        row: dict[str, Any] = {k: e.params.get(k) for k in sweep.params}
        row.update(run=e.label, status=e.status, error=e.error)
        s = read_summary(Path(e.folder)) if e.status not in ("invalid",) else None
        if s is not None and s.get("config_hash") != e.config_hash:
            s = None  # an earlier run's summary (another config) left in a folder this run could not write
        for k, v in (s or {}).items():
            if k not in ("status", "error") and k not in row and _scalar(v):
                row[k] = v
        try:
            folder = str(Path(e.folder).relative_to(root))
        except ValueError:
            folder = e.folder
        row.update(reused=e.reused, folder=folder)
        rows.append(row)
    return rows


def _column(values: list):
    import pyarrow as pa

    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, ValueError, OverflowError):
        return pa.array([None if v is None else json.dumps(v) if isinstance(v, (list, dict)) else str(v)
                         for v in values], type=pa.string())


def write_catalogue(root: str | Path, sweep: Sweep, manifest: Manifest) -> Path:
    """Write ``root/catalogue.parquet`` (atomically) from the manifest and the run folders' summaries."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    root = Path(root)
    rows = catalogue_rows(root, sweep, manifest)
    names: list[str] = []
    for r in rows:
        names += [k for k in r if k not in names]
    if not rows:
        names = list(sweep.params) + ["run", "status", "error", "reused", "folder"]
    # the row's own keys first, the summary's in the order they appear, reused and folder last
    names = [n for n in names if n not in ("reused", "folder")] + ["reused", "folder"]
    cols = {n: _column([r.get(n) for r in rows]) for n in names}
    base = load_config(sweep.base)
    units = {n: u for n in names if (u := unit_of(n, base)) not in ("", "-")}
    meta = {"sweep": sweep.name, "params": sweep.params, "figures": list(sweep.figures), "mode": sweep.mode,
            "base": sweep.base, "units": units, "tlsph_version": __version__}
    table = pa.table(cols).replace_schema_metadata({"tlsph": json.dumps(meta)})
    path = root / CATALOGUE
    with atomic_path(path) as tmp:  # a full disk: one WriteError naming the file, no temporary left
        pq.write_table(table, tmp)
    return path


def _catalogue_path(path: str | Path) -> Path:
    p = Path(path)
    f = p / CATALOGUE if p.is_dir() else p
    if not f.is_file():
        raise InputError("catalogue", str(p), f"holds no {CATALOGUE} (`tlsph sweep` writes one in its sweep "
                         "folder, e.g. runs/sweeps/<name>)")
    return f


def load_catalogue(path: str | Path):
    """The catalogue of a sweep folder (or a catalogue.parquet file) as a pandas DataFrame, one row per run."""
    import pandas as pd

    f = _catalogue_path(path)
    try:
        return pd.read_parquet(f, engine="pyarrow")
    except Exception as e:  # noqa: BLE001 - pyarrow raises several kinds for a damaged file
        raise InputError("catalogue", str(f), f"cannot be read ({type(e).__name__}: {e})") from None


def catalogue_meta(path: str | Path) -> dict:
    """The metadata written with a catalogue: sweep name, params (the varied keys), figures, mode, base, and the
    unit of each column that has one (``units``: column -> unit, e.g. ``width_half``: mm)."""
    import pyarrow.parquet as pq

    f = _catalogue_path(path)
    try:
        md = pq.read_schema(f).metadata or {}
        return json.loads(md.get(b"tlsph", b"{}"))
    except Exception:  # noqa: BLE001 - a catalogue without our metadata: nothing known
        return {}


def query(df, expr: str):
    """``df.query(expr)`` where dotted column names also work as written (``solver.h > 2``), as well as quoted
    in backticks (`` `solver.h` > 2 ``); a bad expression raises InputError naming ``--where``."""
    from types import SimpleNamespace

    groups: dict[str, dict] = {}
    for c in df.columns:
        if isinstance(c, str) and "." in c:
            a, b = c.split(".", 1)
            if a.isidentifier() and b.isidentifier() and a not in df.columns:
                groups.setdefault(a, {})[b] = df[c]
    resolvers = [{a: SimpleNamespace(**d) for a, d in groups.items()}]
    try:
        out = df.query(expr, resolvers=resolvers)
    except Exception as e:  # noqa: BLE001 - pandas raises SyntaxError, NameError, AttributeError, TypeError, ...
        cols = ", ".join(str(c) for c in df.columns[:12]) + (", ..." if len(df.columns) > 12 else "")
        raise InputError("--where", expr, f"is not a pandas query over the catalogue's columns ({type(e).__name__}: "
                         f"{' '.join(str(e).split())}); e.g. \"status == 'complete' and solver.h > 2\"; columns: "
                         f"{cols}") from None
    if not hasattr(out, "columns") or len(out.columns) != len(df.columns):
        raise InputError("--where", expr, "must be a condition that selects rows, e.g. \"status == 'complete'\"")
    return out


# -- figures -----------------------------------------------------------------------------------------------------------


def _py(v: Any) -> Any:
    """A plain Python value of a catalogue cell (numpy scalars and arrays as Python numbers and lists)."""
    if hasattr(v, "tolist"):
        return v.tolist()
    return v


def _float(v: Any) -> float | None:
    v = _py(v)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def unit_of(key: str, cfg=None) -> str:
    """The unit of a catalogue column: a summary number's (:data:`tlsph.problem.measures.SUMMARY_UNITS`) or a
    dotted config key's (the schema's, for the solver of ``cfg``: ``solver.h`` mm, ``output.report_time``
    L/c_e), in the scales of ``cfg`` when given (:func:`tlsph.problem.scales.scales_of`: a body's energies in mJ,
    its times in s); "" for a string or boolean key (no unit) or one that neither knows."""
    unit = SUMMARY_UNITS.get(key)
    if unit is None and "." in key:
        sec, name = key.split(".", 1)
        models = section_models(cfg.solver.method if cfg is not None else "sph")
        if sec in models:
            unit = next((d.unit for d in key_docs(models[sec], sec) if d.key == name), None)
    if cfg is not None and not cfg.is_bar and unit:  # a body's scales: its energies are totals, its times in s
        sc = scales_of(cfg)
        unit = {"mJ/mm^2": sc.energy_unit, "N s/mm^2": sc.momentum_unit, "L/c_e": cfg.output.time_unit}.get(unit, unit)
    return unit or ""


def column_label(key: str, cfg=None, units: dict[str, str] | None = None) -> str:
    """``key [unit]`` (``width_half [mm]``) for a table header: the unit from ``units`` (a catalogue's stored
    ``units``) when given, else :func:`unit_of`; the key alone without a unit or with "-"."""
    unit = units.get(key, "") if units is not None else unit_of(key, cfg)
    return f"{key} [{unit}]" if unit and unit != "-" else key


def axis_label(key: str, cfg=None) -> str:
    """``key [unit]`` for a figure axis (``width_half [mm]``, ``dissipated_damage [mJ/mm$^2$]``), :func:`unit_of`
    in the figures' mathtext; the key alone for a key without a unit."""
    unit = unit_of(key, cfg).replace("^2", "$^2$").replace("L/c_e", "L/c$_e$")  # as the other figures write them
    return f"{key} [{unit}]" if unit else key


def figures(root: str | Path, sweep: Sweep, df=None) -> list[Path]:
    """A PNG of each ``[figures]`` key against each varied parameter (complete runs; in a grid one line for each
    combination of the other parameters), in ``root/figures/<key>-vs-<param>.png`` at 110 dpi
    (:func:`tlsph.io.figure.save_figure`)."""
    root = Path(root)
    df = load_catalogue(root) if df is None else df
    rows = [r for r in df.to_dict("records") if r.get("status") == "complete"]
    base = load_config(sweep.base)  # the solver whose keys' units label the axes
    out = []
    for key in sweep.figures:
        if key not in df.columns:
            continue
        for p in sweep.params:
            others = [q for q in sweep.params if q != p] if sweep.mode == "grid" else []
            xs_all = list(sweep.vary[p])
            numeric = all(_float(x) is not None for x in xs_all)
            pos = {slug_value(x): i for i, x in enumerate(xs_all)}
            lines: dict[tuple, list] = {}
            for r in rows:
                y = _float(r.get(key))
                x = _py(r.get(p))
                if y is None:
                    continue
                xv = _float(x) if numeric else pos.get(slug_value(x))
                if xv is None:
                    continue
                g = tuple(slug_value(_py(r.get(q))) for q in others)
                lines.setdefault(g, []).append((xv, y))
            if not lines:
                continue
            fig = figure(6.4, 4.4, dpi=None)
            ax = fig.add_subplot()
            order = {q: [slug_value(v) for v in sweep.vary[q]] for q in others}
            for g in sorted(lines, key=lambda g: [order[q].index(v) if v in order[q] else 0
                                                  for q, v in zip(others, g)]):
                pts = sorted(lines[g])
                label = ", ".join(f"{q} = {v}" for q, v in zip(others, g)) or None
                ax.plot([a for a, _ in pts], [b for _, b in pts], marker="o", label=label)
            if not numeric:
                ax.set_xticks(range(len(xs_all)), [slug_value(x) for x in xs_all])
            ax.set_xlabel(axis_label(p, base))
            ax.set_ylabel(axis_label(key, base))
            ax.set_title(f"sweep {sweep.name}: {key} against {p}", fontsize=10)
            grid(ax)
            if 1 < len(lines) <= 12:
                ax.legend(fontsize=8)
            out.append(save_figure(fig, root / "figures" / f"{key}-vs-{p}.png", dpi=110))
    return out
