"""The result format every solver writes (documented in ``docs/results.md``).

A run folder holds

* ``result.h5``: the resolved config, the history (one row per recorded step), the axis profiles at each output
  time and the summary;
* ``profile.csv``: the axis profile at the report time, columns ``x,u,eps,sigma,omega``;
* ``summary.json``: the scalar summary, ``status`` first among its keys; written last, so a folder whose
  ``summary.json`` says ``complete`` holds a complete result;
* ``particles.vtkhdf`` (2D/3D SPH): the particles and their fields at the output times, for ParaView.

Every file is written under a temporary name and renamed when complete (atomic on POSIX), so no file appears
under its final name half written. Energies are per mm^2 of cross-section [mJ/mm^2]; lengths in mm, time in s,
stress in MPa.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numba
import numpy as np

from tlsph import __version__
from tlsph.config import make_config, migrate
from tlsph.errors import InputError

SCHEMA_VERSION = 2  # 2: tlsph 0.2 (solver keys of one method only; the hash leaves the output keys out)
PROFILE_COLUMNS = ("x", "u", "eps", "sigma", "omega")
HISTORY_KEYS = (
    "time", "time_c", "external_work", "kinetic", "elastic", "dissipated_damage", "dissipated_viscosity",
    "stabilisation_work", "balance_error", "centre_strain", "centre_stress", "peak_damage", "width_1pct",
    "width_half", "width_full", "crack_opening",
)
SUMMARY_KEYS = (
    "schema_version", "status", "tlsph_version", "commit", "config_hash", "numpy_version", "numba_version",
    "method", "case", "n_free", "n_driven", "n_ghost", "n_pairs", "dp", "h", "lambda", "c_e", "v", "report_time",
    "peak_damage", "width_1pct", "width_half", "width_full", "crack_opening", "centre_strain", "centre_stress",
    "dissipated_damage", "dissipated_numerical", "energy_error", "steps", "wall_s",
)
UNITS = {
    "length": "mm", "time": "s", "mass": "tonne", "force": "N", "stress": "MPa", "energy": "mJ",
    "energies in history and summary": "mJ per mm^2 of cross-section",
}


@dataclass
class Profile:
    """Fields along the bar axis at one time: x ascending (reference position), u, v, eps, sigma, omega, ..."""

    time: float  # s
    time_c: float  # t / (L/c_e)
    fields: dict[str, np.ndarray]

    def __getitem__(self, k: str) -> np.ndarray:
        return self.fields[k]


@dataclass
class Result:
    """A run read back from its folder (or just produced by a solver)."""

    config: Any  # tlsph.config.Config
    summary: dict[str, Any]
    history: dict[str, np.ndarray]
    profiles: list[Profile] = field(default_factory=list)
    path: Path | None = None
    snapshots: list = field(default_factory=list)  # (t, full fields) at the output times, in memory only

    def profile_at(self, time_c: float) -> Profile:
        for p in self.profiles:
            if abs(p.time_c - time_c) < 1e-9:
                return p
        raise KeyError(f"no profile at t = {time_c} L/c_e; have {[p.time_c for p in self.profiles]}")

    @property
    def report(self) -> Profile:
        return self.profile_at(self.config.output.report_time)


# -- atomic writes ------------------------------------------------------------------------------------------------


@contextlib.contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside ``path``; rename it to ``path`` only if the block succeeds."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text_atomic(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


# -- provenance ------------------------------------------------------------------------------------------------------


def git_commit() -> str | None:
    """Commit of the source tree the package was imported from, if it is a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5)
        if out.returncode == 0:
            commit = out.stdout.strip()
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                                   capture_output=True, text=True, timeout=5).stdout.strip()
            return commit + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return None


def versions() -> dict[str, str]:
    return {"tlsph_version": __version__, "numpy_version": np.__version__, "numba_version": numba.__version__}


# -- writing -----------------------------------------------------------------------------------------------------------


def write_profile_csv(path: Path, prof: Profile) -> None:
    cols = [np.asarray(prof.fields[c], dtype=float) for c in PROFILE_COLUMNS]
    data = np.column_stack(cols)
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=",".join(PROFILE_COLUMNS), comments="", fmt="%.10e")


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    ordered = {"status": summary["status"]}
    ordered.update({k: v for k, v in summary.items() if k != "status"})
    write_text_atomic(path, json.dumps(_jsonable(ordered), indent=2) + "\n")


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def write_h5(path: Path, result: Result) -> None:
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["schema_version"] = SCHEMA_VERSION
            f.attrs["status"] = result.summary.get("status", "complete")
            f.attrs["units"] = json.dumps(UNITS)
            g = f.create_group("config")
            g.attrs["toml"] = result.config.to_toml()
            g.attrs["json"] = json.dumps(result.config.as_dict())
            f.create_group("summary").attrs["json"] = json.dumps(_jsonable(result.summary))
            hg = f.create_group("history")
            for k, v in result.history.items():
                hg.create_dataset(k, data=np.asarray(v))
            pg = f.create_group("profiles")
            for i, p in enumerate(result.profiles):
                sg = pg.create_group(f"{i:03d}")
                sg.attrs["time"] = p.time
                sg.attrs["time_c"] = p.time_c
                for k, v in p.fields.items():
                    sg.create_dataset(k, data=np.asarray(v))


def write_result(out_dir: Path, result: Result) -> None:
    """Write result.h5, profile.csv (when the report profile exists) and, last, summary.json."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_h5(out_dir / "result.h5", result)
    try:
        rep = result.report
    except KeyError:
        rep = None
    if rep is not None:
        write_profile_csv(out_dir / "profile.csv", rep)
    write_summary(out_dir / "summary.json", result.summary)
    result.path = out_dir


RESULT_FILES = ("summary.json", "manifest.json", "result.h5", "profile.csv", "particles.vtkhdf")
"""The files a run writes into its folder (summary.json first: removing it first makes the folder incomplete)."""


def clear_summary(out_dir: Path) -> None:
    """Remove a previous summary before a run starts, so stale files never pass for a complete result."""
    with contextlib.suppress(FileNotFoundError):
        (Path(out_dir) / "summary.json").unlink()


def clear_results(out_dir: Path) -> None:
    """Remove every result file of a previous run (:data:`RESULT_FILES`, summary first), so that a folder holds
    one run: a stale result.h5 never survives beside the next run's files."""
    for name in RESULT_FILES:
        with contextlib.suppress(FileNotFoundError):
            (Path(out_dir) / name).unlink()


# -- reading -----------------------------------------------------------------------------------------------------------


def read_summary(out_dir: Path) -> dict[str, Any] | None:
    p = Path(out_dir) / "summary.json"
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def load_result(path: str | Path) -> Result:
    """Read a run folder (or its result.h5) back into a :class:`Result`."""
    p = Path(path)
    h5 = p / "result.h5" if p.is_dir() else p
    with h5py.File(h5, "r") as f:
        version = int(f.attrs.get("schema_version", 1))
        if version > SCHEMA_VERSION:
            raise InputError("result", str(h5), f"was written with result schema {version}; this tlsph "
                             f"({__version__}) reads schemas up to {SCHEMA_VERSION}: upgrade tlsph")
        cfg = make_config(migrate(json.loads(f["config"].attrs["json"]), version))
        summary = json.loads(f["summary"].attrs["json"])
        history = {k: np.asarray(v) for k, v in f["history"].items()}
        profiles = []
        for k in sorted(f["profiles"]):
            g = f["profiles"][k]
            profiles.append(Profile(float(g.attrs["time"]), float(g.attrs["time_c"]),
                                    {n: np.asarray(d) for n, d in g.items()}))
    return Result(cfg, summary, history, profiles, h5.parent)


def load_complete(path: str | Path) -> Result | None:
    """The result in ``path`` if it is readable and its status is ``complete``, else None."""
    try:
        r = load_result(path)
    except (OSError, KeyError, ValueError):
        return None
    return r if r.summary.get("status") == "complete" else None


def read_profile_csv(path: str | Path) -> dict[str, np.ndarray]:
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(PROFILE_COLUMNS)}
