"""Input files read safely: only regular files (a symlink to one is fine) of bounded size, opened without blocking,
so that a FIFO, a device or a huge file is refused with one clear :class:`~tlsph.errors.InputError` before
anything is read or written. Configs, sweep files and mappings are read through :func:`read_input` (1 MiB);
mesh files, which meshio reads by path, are checked by :func:`check_input_file` (their own, larger bound)."""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

from tlsph.errors import InputError

INPUT_LIMIT = 1 << 20
"""The largest input file read [bytes], 1 MiB: configs, sweep files and mappings are text of a few kB."""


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
            kind = ("a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode) else
                    "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "not a regular file")
            raise InputError(what, str(p), f"is {kind}; give a regular file")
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
