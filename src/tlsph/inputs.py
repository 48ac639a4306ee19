"""Input files read safely: only regular files (a symlink to one is fine) of bounded size, opened without blocking,
so that a FIFO, a device or a huge file is refused with one clear :class:`~tlsph.errors.InputError` before
anything is read or written. Configs, sweep files and mappings are read through :func:`read_input` (1 MiB);
mesh files, which meshio reads by path, are checked by :func:`check_input_file` (their own, larger bound)."""

from __future__ import annotations

import errno
import hashlib
import os
import stat
from pathlib import Path

from tlsph.errors import InputError

INPUT_LIMIT = 1 << 20
"""The largest input file read [bytes], 1 MiB: configs, sweep files and mappings are text of a few kB."""


def file_kind(mode: int) -> str:
    """What a file of ``mode`` (``st_mode``) is, in words: "a folder", "a FIFO", "a device", "a socket"."""
    return ("a regular file" if stat.S_ISREG(mode) else "a folder" if stat.S_ISDIR(mode) else
            "a FIFO" if stat.S_ISFIFO(mode) else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else
            "a socket" if stat.S_ISSOCK(mode) else "not a regular file")


def check_output_file(path: str | Path, what: str) -> Path:
    """``path`` once it is known that a file may be written there: nothing yet (a missing file, a dangling
    symlink) or a regular file. A folder, a FIFO, a device or a socket is refused (an :class:`InputError` naming
    ``what``, exit 2), before anything is computed: tlsph writes a file under a temporary name and renames it
    over ``path``, which would replace the special file itself (``--json /dev/full`` replaced the device)."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return p
    except OSError as e:
        raise InputError(what, str(p), f"cannot be written ({e.strerror or e})") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(what, str(p), f"is {file_kind(st.st_mode)}; give the path of a regular file to write")
    return p


def _open_checked(p: Path, what: str, limit: int) -> int:
    """A descriptor of ``p`` opened without blocking, once it is known to be a regular file of at most ``limit``
    bytes (the caller closes it)."""
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        raise InputError(what, str(p), f"cannot be read ({e.strerror or e})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(what, str(p), f"is {file_kind(st.st_mode)}; give a regular file")
        if st.st_size > limit:
            raise InputError(what, str(p), f"is {st.st_size} bytes, more than an input file may be ({limit} bytes)")
    except BaseException:
        os.close(fd)
        raise
    return fd


def check_input_file(path: str | Path, what: str, limit: int) -> Path:
    """``path`` once it is known to be a readable regular file of at most ``limit`` bytes (as :func:`read_input`
    checks), for readers that take a path (meshio)."""
    p = Path(path)
    os.close(_open_checked(p, what, limit))
    return p


def read_input(path: str | Path, what: str, limit: int = INPUT_LIMIT) -> bytes:
    """The bytes of an input file, read only from a regular file (a symlink to one is fine) of at most ``limit``
    bytes: a FIFO, a device (``/dev/zero``), a socket or a folder is refused, as is a larger file, with an
    :class:`InputError` naming ``what``, before anything is read. The file is opened without blocking, so a FIFO
    with no writer is refused, not waited on."""
    p = Path(path)
    fd = _open_checked(p, what, limit)
    try:
        with os.fdopen(os.dup(fd), "rb") as f:
            raw = f.read(limit + 1)
    except OSError as e:
        raise InputError(what, str(p), f"cannot be read ({e.strerror or e})") from None
    finally:
        os.close(fd)
    if len(raw) > limit:  # it grew while read
        raise InputError(what, str(p), f"is more than an input file may be ({limit} bytes)")
    return raw


RECORD_LIMIT = 256 << 20
"""The largest record of tlsph's own read back from a folder [bytes], 256 MiB (summary.json, manifest.json,
study-manifest.json, sweep.json: a few kB to a few MB)."""


def read_record(path: str | Path, limit: int = RECORD_LIMIT) -> bytes:
    """The bytes of a record tlsph wrote into a folder (summary.json, a manifest, sweep.json, a run folder's
    ``.lock``), read as :func:`read_input` reads (a regular file of at most ``limit`` bytes, opened without
    blocking), but every fault an OSError: a reader that treats an unreadable record as missing treats a FIFO, a
    device or a folder in its place so too, instead of waiting on it or reading without end."""
    try:
        return read_input(path, "record", limit)
    except InputError as e:
        raise OSError(errno.EINVAL, f"{path} {e.allowed}") from None


def file_sha256(path: str | Path, what: str, limit: int) -> str:
    """The SHA-256 (hex) of a checked input file (:func:`check_input_file`), read in 1 MiB pieces."""
    p = Path(path)
    fd = _open_checked(p, what, limit)
    h = hashlib.sha256()
    try:
        with os.fdopen(os.dup(fd), "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError as e:
        raise InputError(what, str(p), f"cannot be read ({e.strerror or e})") from None
    finally:
        os.close(fd)
    return h.hexdigest()
