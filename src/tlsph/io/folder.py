"""A run folder, written and read back: the one place that opens its result.h5 and parses its summary.json.

A run folder holds

* ``result.h5``: the resolved config, the history (one row per recorded step), the axis profiles at each output
  time and the summary (:mod:`tlsph.io.h5`);
* ``profile.csv``: the axis profile at the report time, columns ``x,u,eps,sigma,omega``, and its units in
  ``profile.csv-metadata.json`` (:data:`tlsph.io.result.PROFILE_METADATA`);
* ``particles.vtkhdf`` (2D/3D SPH): the particles and their fields at the output times (and every
  ``output.snapshot_stride`` steps), for ParaView; written by :mod:`tlsph.io.vtk`, read back lazily
  (:class:`tlsph.io.frames.ParticleFrames`);
* ``mesh.vtkhdf`` (an FE body): the mesh and its node and cell fields at the output times and the end, for
  ParaView; written by :mod:`tlsph.io.vtk`, read back lazily (:class:`tlsph.io.frames.MeshFrames`);
* ``manifest.json``: the size and SHA-256 of each of the files above and of the summary.json written after it
  (:func:`tlsph.io.manifest.check_manifest`: what reuse verifies before it reads a folder back);
* ``summary.json``: the scalar summary, ``status`` first among its keys; written last, so a folder whose
  ``summary.json`` says ``complete`` holds a complete result.

Every file is written under a temporary name and renamed when complete (:mod:`tlsph.io.atomic`); a failed write
raises :class:`tlsph.errors.WriteError` and leaves no summary.json. Readers: :func:`load_result` (a folder or
its result.h5 as a :class:`~tlsph.io.result.Result`), :func:`open_run` (the same, as every command reads one, with
an error naming the folder), :func:`load_complete` (a complete run or None), :func:`read_summary` (summary.json)
and :func:`stored_config` (the config stored in result.h5); :func:`folder_state` says what a folder without a
complete run holds.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
from typing import Any

from tlsph.errors import InputError
from tlsph.inputs import read_record
from tlsph.io.atomic import write_errors, write_reason, write_text_atomic
from tlsph.io.frames import MESH_FILE, PARTICLES_FILE, MeshFrames, ParticleFrames
from tlsph.io.h5 import read_config, read_h5, write_h5
from tlsph.io.manifest import write_manifest
from tlsph.io.result import PROFILE_METADATA, Result, profile_metadata, summary_text, write_profile_csv


def write_result(out_dir: Path, result: Result) -> None:
    """Write result.h5, profile.csv (when the report profile exists), manifest.json (with particles.vtkhdf and
    mesh.vtkhdf when the folder holds them, written before) and, last, summary.json.

    A previous summary.json and manifest.json are removed first. A failed write raises
    :class:`~tlsph.errors.WriteError` and leaves no temporary file and no summary.json: the folder never passes for
    complete.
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
        write_text_atomic(out_dir / PROFILE_METADATA, json.dumps(profile_metadata(rep.time_c), indent=2) + "\n")
        written += ["profile.csv", PROFILE_METADATA]
    for name in (PARTICLES_FILE, MESH_FILE):
        if (out_dir / name).is_file():
            written.append(name)
    text = summary_text(result.summary)
    write_manifest(out_dir, written, text, result.summary.get("config_hash"))
    write_text_atomic(out_dir / "summary.json", text)
    result.path = out_dir


def read_summary(out_dir: Path) -> dict[str, Any] | None:
    """The summary.json of a run folder, None when it is missing or unreadable."""
    p = Path(out_dir) / "summary.json"
    try:
        return json.loads(read_record(p))  # (a FIFO or a device in its place: unreadable, not waited on)
    except (OSError, ValueError, RecursionError):  # (ValueError: not JSON, or not UTF-8; RecursionError: nested deep)
        return None


def stored_config(out_dir: Path) -> dict[str, Any] | None:
    """The config stored in a run folder's result.h5, a plain dict as its JSON text gives it (not migrated: what
    the run wrote), None when it is missing or unreadable."""
    try:
        return read_config(Path(out_dir) / "result.h5")
    except (OSError, KeyError, ValueError):
        return None


def load_result(path: str | Path) -> Result:
    """Read a run folder (or its result.h5) back into a :class:`~tlsph.io.result.Result`.

    When the folder holds particles.vtkhdf (2D/3D SPH), ``Result.snapshots`` is a :class:`ParticleFrames` of
    the frames at the output times, read **lazily**: loading reads nothing of that file, each frame is read
    when it is used (``res.snapshots[k]``; ``list(res.snapshots)`` reads all of them);
    ``res.snapshots.all_frames()`` also gives the frames of ``output.snapshot_stride``. When it holds
    mesh.vtkhdf (an FE body), ``Result.mesh`` is a :class:`MeshFrames`, read lazily too."""
    p = Path(path)
    h5 = p / "result.h5" if p.is_dir() else p
    res = read_h5(h5)
    particles, mesh = h5.parent / PARTICLES_FILE, h5.parent / MESH_FILE
    if particles.is_file():
        o = res.config.output
        res.snapshots = ParticleFrames(particles, [*o.times, o.report_time])
    if mesh.is_file():
        res.mesh = MeshFrames(mesh)
    return res


def _lock_holder(folder: Path) -> int | None:
    """The pid a folder's ``.lock`` names when that process is still running (a run in progress, most likely:
    the file keeps the pid of the last run that locked it), else None. Nothing is locked to find out."""
    try:
        pid = int(read_record(folder / ".lock", 64).split()[0])
    except (OSError, ValueError, IndexError):
        return None
    if pid <= 0 or pid == os.getpid():
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except OSError:  # another user's process: it exists
        pass
    return pid


def folder_state(folder: str | Path) -> str:
    """What a folder that holds no complete run holds, in a few words (for the messages that refuse it): empty,
    a checkpoint only, result.h5 without summary.json, or its files; and whether the process that last locked it
    still runs (a run in progress)."""
    folder = Path(folder)
    try:
        names = sorted(p.name for p in folder.iterdir() if p.name != ".lock" and not p.name.startswith(".write-test-"))
    except OSError as e:
        return f"it cannot be listed ({write_reason(e)})"
    if not names:
        what = "it is empty"
    elif "result.h5" not in names and "checkpoint.h5" in names:
        what = ("it holds checkpoint.h5 but no result: a run interrupted or killed before it wrote its result "
                "(`tlsph run CASE --out FOLDER --resume` continues it)")
    elif "result.h5" in names and "summary.json" not in names:
        what = ("it holds result.h5 but no summary.json: a run killed while it wrote its result, or one whose "
                "write failed (a full disk)")
    else:
        what = f"it holds {', '.join(names[:6])}{', ...' if len(names) > 6 else ''}"
    pid = _lock_holder(folder)
    return what + (f"; pid {pid}, which last locked it, is running: a run in progress?" if pid else "")


def open_run(path: str | Path) -> Result:
    """The run in folder ``path`` (or its result.h5), as every command reads one (``tlsph show``, ``view``,
    ``compare``, ``calibrate``): an :class:`InputError` naming the folder (key ``RUN_DIR``) when it does not
    exist, holds no result.h5 or holds one that cannot be read; ``Result.path`` is the folder."""
    p = Path(path)
    if not p.exists():
        raise InputError("RUN_DIR", str(path), "does not exist")
    h5 = p / "result.h5" if p.is_dir() else p
    if not h5.is_file():
        where = f"{folder_state(p)}; " if p.is_dir() else ""
        raise InputError("RUN_DIR", str(path), f"holds no result.h5, so it is not a run folder ({where}one holds "
                         "result.h5 and summary.json: `tlsph run` writes them; a run still going, or killed, has not "
                         "written them yet)")
    try:
        res = load_result(h5)
    except InputError:
        raise
    except (OSError, KeyError, ValueError) as e:  # a damaged or foreign HDF5 file
        raise InputError("RUN_DIR", str(path), f"its result.h5 cannot be read ({' '.join(str(e).split())})") from None
    return res


def load_complete(path: str | Path) -> Result | None:
    """The result in ``path`` if it is readable and its status is ``complete``, else None."""
    try:
        r = load_result(path)
    except (OSError, KeyError, ValueError):
        return None
    return r if r.summary.get("status") == "complete" else None

