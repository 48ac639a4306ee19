"""The files of a run folder and its manifest: ``manifest.json`` gives the size and SHA-256 of each of them and
of the summary.json written after it (:func:`check_manifest`: what reuse verifies before it reads a folder back).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from pathlib import Path
from typing import Any

from tlsph import __version__
from tlsph.errors import InputError
from tlsph.inputs import read_record
from tlsph.io.atomic import WRITE_CHUNK, write_errors, write_reason, write_text_atomic
from tlsph.io.frames import MESH_FILE
from tlsph.io.result import PROFILE_METADATA

RESULT_FILES = ("summary.json", "manifest.json", "result.h5", "profile.csv", PROFILE_METADATA, "particles.vtkhdf",
                MESH_FILE)
"""The files a run writes into its folder (summary.json first: removing it first makes the folder incomplete)."""
DATA_FILES = RESULT_FILES[2:]  # the files a manifest lists, besides the summary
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
        m = json.loads(read_record(Path(out_dir) / "manifest.json"))
    except (OSError, ValueError, RecursionError):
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


def remove_result_file(out_dir: Path, name: str) -> None:
    """Remove the file ``name`` of an earlier run from ``out_dir`` (nothing when there is none); a folder of that
    name, or a file that cannot be removed, is refused (InputError on ``--out``, exit 2) before the run starts."""
    p = Path(out_dir) / name
    try:
        p.unlink()
    except FileNotFoundError:
        pass
    except IsADirectoryError:
        raise InputError("--out", str(out_dir), f"holds a folder named {name}, where a run writes its {name}: "
                         "remove it or choose another folder") from None
    except OSError as e:
        raise InputError("--out", str(out_dir), f"its {name} of an earlier run cannot be removed "
                         f"({e.strerror or e}): remove it or choose another folder") from None


def clear_results(out_dir: Path) -> None:
    """Remove every result file of a previous run (:data:`RESULT_FILES`, summary first), so that a folder holds
    one run: a stale result.h5 never survives beside the next run's files."""
    out_dir = Path(out_dir)
    for name in RESULT_FILES:
        remove_result_file(out_dir, name)
        for tmp in out_dir.glob(f".{name}.tmp-*"):  # left by a process killed while writing (SIGKILL)
            with contextlib.suppress(OSError):  # (one that cannot be removed is left: no run reads it)
                tmp.unlink()

