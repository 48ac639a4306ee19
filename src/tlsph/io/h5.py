"""result.h5, the HDF5 form of a :class:`~tlsph.io.result.Result`: the resolved config, the history (one row per
recorded step), the axis profiles at each output time, a body's probes and the summary. Every dataset has a
``units`` attribute (:meth:`Scales.history_units <tlsph.problem.scales.Scales.history_units>`,
:data:`~tlsph.io.result.PROFILE_UNITS`); the config and the summary are also stored as groups of attributes
(:func:`write_attrs`, read back by :func:`read_attrs`), besides the JSON text that :func:`read_h5` reads. The
file is built in memory and written by Python (:func:`tlsph.io.atomic.h5_file`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tlsph import __version__
from tlsph.config import make_config, migrate
from tlsph.errors import InputError
from tlsph.io.atomic import h5_file
from tlsph.io.result import PROFILE_UNITS, SCHEMA_VERSION, UNKNOWN_UNIT, Profile, Result, jsonable


TEXT_ATTRS = ("json", "toml")  # the attributes of /config and /summary that hold the whole as text


def write_attrs(g: h5py.Group, data: dict[str, Any]) -> None:
    """Write plain data as HDF5 attributes of ``g``, a nested dict as a subgroup (browsable in HDFView): numbers,
    booleans and strings as they are, None as an empty attribute (HDF5's null), a list of numbers or of strings
    as an array, any other list as its JSON text. :func:`read_attrs` reads it back."""
    for k, v in data.items():
        if k in TEXT_ATTRS:
            raise ValueError(f"write_attrs: the key {k!r} is taken by the JSON/TOML text attributes")
        if isinstance(v, dict):
            write_attrs(g.create_group(k), v)
        elif v is None:
            g.attrs[k] = h5py.Empty("f8")
        elif isinstance(v, (list, tuple)):
            if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                g.attrs[k] = np.asarray(v, dtype=float if any(isinstance(x, float) for x in v) or not v else int)
            elif v and all(isinstance(x, str) for x in v):
                g.attrs[k] = list(v)
            else:
                g.attrs[k] = json.dumps(v)
        else:
            g.attrs[k] = v


def read_attrs(g: h5py.Group) -> dict[str, Any]:
    """The plain data of :func:`write_attrs` (arrays as lists, the null attribute as None), subgroups as dicts;
    the text attributes (``json``, ``toml``) are left out."""
    out: dict[str, Any] = {}
    for k, v in g.attrs.items():
        if k in TEXT_ATTRS:
            continue
        if isinstance(v, h5py.Empty):
            v = None
        elif isinstance(v, np.ndarray):
            v = [x.decode() if isinstance(x, bytes) else x for x in v.tolist()]
        elif isinstance(v, np.generic):
            v = v.item()
        elif isinstance(v, bytes):
            v = v.decode()
        out[k] = v
    for k, sub in g.items():
        if isinstance(sub, h5py.Group):
            out[k] = read_attrs(sub)
    return out


def _dataset(g: h5py.Group, name: str, data, unit: str) -> None:
    g.create_dataset(name, data=np.asarray(data)).attrs["units"] = unit


def write_h5(path: Path, result: Result) -> None:
    with h5_file(path) as f:
        f.attrs["schema_version"] = SCHEMA_VERSION
        f.attrs["status"] = result.summary.get("status", "complete")
        sc = result.scales
        f.attrs["units"] = json.dumps(sc.units())
        g = f.create_group("config")
        config = result.config.as_dict()
        g.attrs["toml"] = result.config.to_toml()
        g.attrs["json"] = json.dumps(config)
        write_attrs(g, config)  # the same, browsable: /config/geometry/@n_x, ...
        summary = jsonable(result.summary)
        sg = f.create_group("summary")
        sg.attrs["json"] = json.dumps(summary)
        write_attrs(sg, summary)
        hg = f.create_group("history")
        units = sc.history_units()
        for k, v in result.history.items():
            _dataset(hg, k, v, units.get(k, UNKNOWN_UNIT))
        if result.probes:
            write_probes(f.create_group("probes"), result.probes)
        pg = f.create_group("profiles")
        for i, p in enumerate(result.profiles):
            sg = pg.create_group(f"{i:03d}")
            sg.attrs["time"] = p.time
            sg.attrs["time_c"] = p.time_c
            for k, v in p.fields.items():
                _dataset(sg, k, v, PROFILE_UNITS.get(k, UNKNOWN_UNIT))


def write_probes(g: h5py.Group, probes: dict[str, dict]) -> None:
    """``/probes/<name>``: ``time`` [s] and ``value`` (k, 3) with the probe's unit (a reaction [N], a
    displacement [mm]; a damaged area (k, 2) [mm^2] above omega 0.5 and 0.99) and the attributes ``kind``,
    ``region``, ``point``; a line: ``value`` (output times, points) in its field's unit, ``s`` [mm] along the
    segment, ``points`` (points, 3) [mm], the attribute ``field``; a band width: one dataset per measure
    (width_half, width_half_segment, length, width_integral [mm], angle [deg]) at the output times; a load curve: ``displacement`` [mm] and
    ``force`` [N] (k,), the attributes ``kind = "load_curve"``, ``component`` and ``of`` (its two probes)."""
    for name, pr in probes.items():
        sg = g.create_group(name)
        sg.attrs["kind"] = pr["kind"]
        _dataset(sg, "time", pr["time"], "s")
        if "columns" in pr:  # a band width: one dataset per measure, each with its unit
            for k, (v, unit) in pr["columns"].items():
                _dataset(sg, k, v, unit)
        elif pr["kind"] == "load_curve":
            _dataset(sg, "force", pr["force"], "N")
            _dataset(sg, "displacement", pr["displacement"], "mm")
            sg.attrs["component"] = pr["component"]
            sg.attrs["of"] = json.dumps(pr["of"])
        else:
            _dataset(sg, "value", pr["value"], pr["unit"])
            sg.attrs["region"] = pr["region"]
            sg.attrs["point"] = json.dumps(pr["point"])
            if pr["kind"] == "line":
                _dataset(sg, "s", pr["s"], "mm")
                _dataset(sg, "points", pr["points"], "mm")
                sg.attrs["field"] = pr["field"]


def read_probes(g: h5py.Group) -> dict[str, dict]:
    """What :func:`write_probes` wrote."""
    out: dict[str, dict] = {}
    for name, sg in g.items():
        pr: dict[str, Any] = {"kind": str(sg.attrs["kind"]), "time": np.asarray(sg["time"])}
        if pr["kind"] == "band_width":
            pr["columns"] = {k: (np.asarray(d), str(d.attrs["units"])) for k, d in sg.items() if k != "time"}
        elif pr["kind"] == "load_curve":
            pr.update(force=np.asarray(sg["force"]), displacement=np.asarray(sg["displacement"]),
                      component=str(sg.attrs["component"]), of=json.loads(sg.attrs["of"]))
        else:
            pr.update(value=np.asarray(sg["value"]), unit=str(sg["value"].attrs["units"]),
                      region=str(sg.attrs["region"]), point=json.loads(sg.attrs["point"]))
            if pr["kind"] == "line":
                pr.update(s=np.asarray(sg["s"]), points=np.asarray(sg["points"]), field=str(sg.attrs["field"]))
        out[name] = pr
    return out




def read_h5(path: Path) -> Result:
    """The :class:`~tlsph.io.result.Result` of a result.h5 file: its config (migrated to this schema), summary,
    history, profiles and probes; ``Result.path`` is the file's folder. A file of a newer schema is an
    :class:`InputError` (upgrade tlsph)."""
    path = Path(path)
    with h5py.File(path, "r") as f:
        version = int(f.attrs.get("schema_version", 1))
        if version > SCHEMA_VERSION:
            raise InputError("result", str(path), f"was written with result schema {version}; this tlsph "
                             f"({__version__}) reads schemas up to {SCHEMA_VERSION}: upgrade tlsph")
        cfg = make_config(migrate(json.loads(f["config"].attrs["json"]), version))
        summary = json.loads(f["summary"].attrs["json"])
        history = {k: np.asarray(v) for k, v in f["history"].items()}
        profiles = []
        for k in sorted(f["profiles"]):
            g = f["profiles"][k]
            profiles.append(Profile(float(g.attrs["time"]), float(g.attrs["time_c"]),
                                    {n: np.asarray(d) for n, d in g.items()}))
        probes = read_probes(f["probes"]) if "probes" in f else {}
    return Result(cfg, summary, history, profiles, path.parent, probes=probes)


def read_config(path: Path) -> dict[str, Any]:
    """The config stored in a result.h5 file as its JSON text gives it (not migrated, not validated)."""
    with h5py.File(Path(path), "r") as f:
        return json.loads(f["config"].attrs["json"])
