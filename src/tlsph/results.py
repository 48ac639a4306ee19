"""The result format every solver writes (documented in ``docs/results.md``).

A run folder holds

* ``result.h5``: the resolved config, the history (one row per recorded step), the axis profiles at each output
  time and the summary;
* ``profile.csv``: the axis profile at the report time, columns ``x,u,eps,sigma,omega``;
* ``particles.vtkhdf`` (2D/3D SPH): the particles and their fields at the output times, for ParaView;
* ``manifest.json``: the size and SHA-256 of each of the files above and of the summary.json written after it
  (:func:`check_manifest`: what reuse verifies before it reads a folder back);
* ``summary.json``: the scalar summary, ``status`` first among its keys; written last, so a folder whose
  ``summary.json`` says ``complete`` holds a complete result.

Every file is written under a temporary name and renamed when complete (atomic on POSIX), so no file appears
under its final name half written. A write that fails (a full disk, a lost mount) raises
:class:`tlsph.errors.WriteError` naming the file and the reason, and leaves no temporary file. HDF5 files are
built in memory and written to the disk by Python (:func:`h5_file`): HDF5 never sees a failed write, which on a
full disk can leave it in a state that crashes the interpreter. Energies are per mm^2 of cross-section
[mJ/mm^2]; lengths in mm, time in s, stress in MPa.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import hashlib
import io
import json
import os
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numba
import numpy as np

from tlsph import __version__
from tlsph.config import make_config, migrate
from tlsph.errors import InputError, WriteError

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
    reused: bool = False  # read back from a complete folder by runner.run_cached instead of run

    def profile_at(self, time_c: float) -> Profile:
        for p in self.profiles:
            if abs(p.time_c - time_c) < 1e-9:
                return p
        raise KeyError(f"no profile at t = {time_c} L/c_e; have {[p.time_c for p in self.profiles]}")

    @property
    def report(self) -> Profile:
        return self.profile_at(self.config.output.report_time)


# -- atomic writes ------------------------------------------------------------------------------------------------


_HINTS = {
    errno.ENOSPC: "the disk is full: free some space or write elsewhere with --out",
    errno.EDQUOT: "the disk quota is used up: free some space or write elsewhere with --out",
    errno.EFBIG: "the file is too large for this file system",
    errno.EIO: "check the disk or the mount",
    errno.EROFS: "write elsewhere with --out",
}


def write_reason(e: BaseException) -> str:
    """One line saying why a write failed: the system's message for the error number (found in an h5py message
    too), and what to do for a full disk."""
    code = getattr(e, "errno", None)
    if not code:
        m = re.search(r"errno = (\d+)", str(e))
        code = int(m.group(1)) if m else None
    if code:
        text = os.strerror(code)
        text = text[:1].lower() + text[1:]
    else:
        text = " ".join(str(e).split()) or type(e).__name__
    return f"{text} ({_HINTS[code]})" if code in _HINTS else text


@contextlib.contextmanager
def write_errors(path: Path, what: str = "cannot write"):
    """Turn an OSError raised in the block (a full disk, a lost mount) into a one-line :class:`WriteError`
    naming ``path``; other exceptions pass unchanged."""
    try:
        yield
    except WriteError:
        raise
    except OSError as e:
        raise WriteError(f"{what} {path}: {write_reason(e)}") from e


@contextlib.contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside ``path``; rename it to ``path`` only if the block succeeds. The temporary is
    removed in any case; an OSError of the block or of the rename becomes a :class:`WriteError`."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with write_errors(path):
            yield tmp
            os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


WRITE_CHUNK = 1 << 20  # bytes per write() and per read of a checksum


@contextlib.contextmanager
def h5_file(path: Path):
    """Yield an ``h5py.File`` built in memory; when the block succeeds it is written to ``path`` by Python, under
    a temporary name (:func:`atomic_path`).

    HDF5 does no disk I/O of its own here. With sec2 (HDF5 2.0, h5py 3.16) a write that fails on a full disk while
    a compressed dataset is closed is only reported as "Exception ignored", and the next call crashes the process
    (a segmentation fault). Written by Python, a full disk is an OSError, hence a :class:`WriteError`. The cost:
    the file's bytes are held in memory once more while it is written.
    """
    path = Path(path)
    buf = io.BytesIO()
    with write_errors(path):
        with h5py.File(buf, "w") as f:
            yield f
        with atomic_path(path) as tmp, buf.getbuffer() as view, open(tmp, "wb") as out:
            for i in range(0, len(view), WRITE_CHUNK):
                out.write(view[i:i + WRITE_CHUNK])


def write_text_atomic(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


# -- provenance ------------------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """Commit of the source tree the package was imported from, if it is a git checkout (asked once per process:
    the code that runs is the code imported at its start)."""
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


def summary_text(summary: dict[str, Any]) -> str:
    """The text of summary.json: ``status`` first, non-finite numbers as null."""
    ordered = {"status": summary["status"]}
    ordered.update({k: v for k, v in summary.items() if k != "status"})
    return json.dumps(_jsonable(ordered), indent=2) + "\n"


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    write_text_atomic(path, summary_text(summary))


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
    with h5_file(path) as f:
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
    """Write result.h5, profile.csv (when the report profile exists), manifest.json (with particles.vtkhdf when
    the folder holds one, written before) and, last, summary.json.

    A previous summary.json and manifest.json are removed first. A failed write raises :class:`WriteError` and
    leaves no temporary file and no summary.json: the folder never passes for complete.
    """
    out_dir = Path(out_dir)
    with write_errors(out_dir, "cannot create the folder"):
        out_dir.mkdir(parents=True, exist_ok=True)
    for name in ("summary.json", "manifest.json"):
        with write_errors(out_dir / name, "cannot remove"), contextlib.suppress(FileNotFoundError):
            (out_dir / name).unlink()
    write_h5(out_dir / "result.h5", result)
    written = ["result.h5"]
    try:
        rep = result.report
    except KeyError:
        rep = None
    if rep is not None:
        write_profile_csv(out_dir / "profile.csv", rep)
        written.append("profile.csv")
    if (out_dir / "particles.vtkhdf").is_file():
        written.append("particles.vtkhdf")
    text = summary_text(result.summary)
    write_manifest(out_dir, written, text, result.summary.get("config_hash"))
    write_text_atomic(out_dir / "summary.json", text)
    result.path = out_dir


RESULT_FILES = ("summary.json", "manifest.json", "result.h5", "profile.csv", "particles.vtkhdf")
"""The files a run writes into its folder (summary.json first: removing it first makes the folder incomplete)."""
DATA_FILES = RESULT_FILES[2:]  # the files a manifest lists, besides the summary

# -- the manifest: what reuse checks before it reads a folder back ----------------------------------------------------

MANIFEST_VERSION = 1


def file_digest(path: Path) -> tuple[int, str]:
    """(size in bytes, SHA-256 hex digest) of a file, read in 1 MiB pieces."""
    h = hashlib.sha256()
    size = 0
    buf = memoryview(bytearray(WRITE_CHUNK))
    with open(path, "rb", buffering=0) as f:
        while n := f.readinto(buf):
            h.update(buf[:n])
            size += n
    return size, h.hexdigest()


def write_manifest(out_dir: Path, names: list[str], summary: str, config_hash: str | None = None) -> None:
    """Write ``out_dir/manifest.json``: size and SHA-256 of each file in ``names`` and of the text of the
    summary.json about to be written (the summary is written after the manifest, so it cannot list itself)."""
    files = {}
    for name in names:
        with write_errors(out_dir / name, "cannot read back"):
            size, digest = file_digest(out_dir / name)
        files[name] = {"bytes": size, "sha256": digest}
    data = summary.encode()
    doc = {"manifest_version": MANIFEST_VERSION, "tlsph_version": __version__, "config_hash": config_hash,
           "algorithm": "sha256", "files": files,
           "summary": {"file": "summary.json", "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}}
    write_text_atomic(Path(out_dir) / "manifest.json", json.dumps(doc, indent=2) + "\n")


def read_manifest(out_dir: Path) -> dict[str, Any] | None:
    try:
        m = json.loads((Path(out_dir) / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    return m if isinstance(m, dict) else None


def check_manifest(out_dir: Path) -> str | None:
    """None when ``out_dir/manifest.json`` lists result.h5, every listed file (and summary.json) is there with its
    size and SHA-256, and no result file is there unlisted; else what did not match, in a few words.

    Sizes are compared first, so a file cut short is found without reading anything."""
    out_dir = Path(out_dir)
    m = read_manifest(out_dir)
    if m is None:
        if not (out_dir / "manifest.json").exists():
            return "no manifest.json (a folder written by an older tlsph)"
        return "manifest.json is unreadable"
    try:
        files = dict(m["files"])
        entries = [(n, int(e["bytes"]), str(e["sha256"])) for n, e in files.items()]
        s = m["summary"]
        entries.append(("summary.json", int(s["bytes"]), str(s["sha256"])))
    except (KeyError, TypeError, ValueError, AttributeError):
        return "manifest.json is malformed"
    unknown = sorted(set(files) - set(DATA_FILES))
    if unknown:
        return f"manifest.json lists unknown files ({', '.join(unknown)})"
    if "result.h5" not in files:
        return "manifest.json does not list result.h5"
    for name in DATA_FILES:
        if name not in files and (out_dir / name).exists():
            return f"{name} is not listed in manifest.json"
    for name, size, _ in entries:
        try:
            have = (out_dir / name).stat().st_size
        except OSError:
            return f"{name} is missing (listed in manifest.json)"
        if have != size:
            return f"{name} size differs from manifest.json ({have} bytes, not {size})"
    for name, _, digest in entries:
        try:
            _, have_digest = file_digest(out_dir / name)
        except OSError as e:
            return f"{name} cannot be read ({write_reason(e)})"
        if have_digest != digest:
            return f"{name} checksum differs from manifest.json"
    return None


def clear_results(out_dir: Path) -> None:
    """Remove every result file of a previous run (:data:`RESULT_FILES`, summary first), so that a folder holds
    one run: a stale result.h5 never survives beside the next run's files."""
    out_dir = Path(out_dir)
    for name in RESULT_FILES:
        with contextlib.suppress(FileNotFoundError):
            (out_dir / name).unlink()
        for tmp in out_dir.glob(f".{name}.tmp-*"):  # left by a process killed while writing (SIGKILL)
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()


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
