"""Atomic writes and the messages of a write that fails.

Every file of a run folder is written under a temporary name and renamed when complete (atomic on POSIX), so no
file appears under its final name half written (:func:`atomic_path`, :func:`write_text_atomic`). A write that fails
(a full disk, a lost mount) raises :class:`tlsph.errors.WriteError` naming the file and the reason
(:func:`write_errors`, :func:`write_reason`), and leaves no temporary file. HDF5 files are built in memory and
written to the disk by Python (:func:`h5_file`): HDF5 never sees a failed write, which on a full disk can leave it
in a state that crashes the interpreter; a file streamed as a run goes (the particle frames of
``output.snapshot_stride``) is written by Python too, through h5py's file-object driver and a :class:`GuardedFile`
that HDF5 never sees fail.
"""

from __future__ import annotations

import contextlib
import errno
import io
import os
import re
import stat
from pathlib import Path

import h5py

from tlsph.errors import WriteError


_HINTS = {
    errno.ENOSPC: "the disk is full: free some space or write elsewhere with --out",
    errno.EDQUOT: "the disk quota is used up: free some space or write elsewhere with --out",
    errno.EFBIG: "the file is too large for this file system",
    errno.EIO: "check the disk or the mount",
    errno.EROFS: "write elsewhere with --out",
}


# the failures of the disk itself, not of the path a user gave: a command exits 1 on them, never 2 (a bad input)
DISK_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO})


def disk_failure(e: BaseException) -> bool:
    """Whether the write error ``e`` (or the OSError it was raised from) is the disk's failure (full, over quota,
    an I/O error), rather than a path that cannot be written (no such folder, no permission, read-only)."""
    while e is not None:
        if getattr(e, "errno", None) in DISK_ERRNOS:
            return True
        e = e.__cause__
    return False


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
    with contextlib.suppress(OSError):  # a device is never replaced by a file (/dev/full named as an output)
        mode = os.stat(path).st_mode
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
            raise WriteError(f"cannot write {path}: it is a device, not a file (give the path of a regular file)")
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


class GuardedFile:
    """A file on disk for h5py's file-object driver (``h5py.File(GuardedFile(path), "w")``) that HDF5 never sees
    fail: for a file written as a run goes, which :func:`h5_file` would hold in memory.

    HDF5 that sees a failed write (a full disk) is left in a state that crashes the process later (HDF5 2.0, h5py
    3.16: a segmentation fault at exit, with the sec2 driver and with a plain Python file alike). Here the
    first OSError of a write is kept in :attr:`error` and not raised; from then on the file lives on in memory
    (the pages written after the error, over what the disk holds), so HDF5 goes on and closes cleanly. The
    caller checks :attr:`error` after each piece it writes, raises it (:class:`WriteError`) and removes the file.
    """

    PAGE = 1 << 16  # bytes of one page of the in-memory overlay after an error

    def __init__(self, path: Path):
        self.path = Path(path)
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o644)
        self._pos = 0
        self._size = 0
        self._pages: dict[int, bytearray] = {}
        self.error: OSError | None = None

    # the methods h5py's driver calls: seek, tell, read, write, truncate, flush
    def seek(self, pos: int, whence: int = 0) -> int:
        base = (0, self._pos, self._size)[whence]
        self._pos = base + int(pos)
        return self._pos

    def tell(self) -> int:
        return self._pos

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        n = len(view)
        if self.error is None:
            try:
                done = 0
                while done < n:
                    done += os.pwrite(self._fd, view[done:], self._pos + done)
            except OSError as e:
                self.error = e
        if self.error is not None:
            self._overlay(view, self._pos)
        self._pos += n
        self._size = max(self._size, self._pos)
        return n

    def read(self, n: int = -1) -> bytes:
        n = self._size - self._pos if n is None or n < 0 else min(int(n), self._size - self._pos)
        if n <= 0:
            return b""
        out = bytearray(self._disk(self._pos, n))
        out.extend(bytes(n - len(out)))  # a hole (after a truncate that extends): zeros
        if self._pages:
            start, stop = self._pos, self._pos + n
            for k in range(start // self.PAGE, (stop - 1) // self.PAGE + 1):
                page = self._pages.get(k)
                if page is not None:
                    a, b = max(start, k * self.PAGE), min(stop, (k + 1) * self.PAGE)
                    out[a - start:b - start] = page[a - k * self.PAGE:b - k * self.PAGE]
        self._pos += n
        return bytes(out)

    def truncate(self, size: int | None = None) -> int:
        size = self._pos if size is None else int(size)
        if self.error is None:
            try:
                os.ftruncate(self._fd, size)
            except OSError as e:
                self.error = e
        for k, page in self._pages.items():  # what lies past the end reads as zeros if the file grows again
            if (k + 1) * self.PAGE > size:
                cut = max(0, size - k * self.PAGE)
                page[cut:] = bytes(len(page) - cut)
        self._size = size
        return size

    def flush(self) -> None:
        pass  # every write went to the kernel already (pwrite)

    def close(self) -> None:
        fd, self._fd = self._fd, -1
        if fd >= 0:  # once only: a closed descriptor's number may already belong to another file
            with contextlib.suppress(OSError):
                os.close(fd)

    def _disk(self, pos: int, n: int) -> bytes:
        parts, got = [], 0
        try:
            while got < n:
                b = os.pread(self._fd, n - got, pos + got)
                if not b:
                    break
                parts.append(b)
                got += len(b)
        except OSError as e:  # a read that fails (EIO): zeros, and the file is refused as for a failed write
            self.error = self.error or e
        return b"".join(parts)

    def _overlay(self, view: memoryview, pos: int) -> None:
        stop = pos + len(view)
        for k in range(pos // self.PAGE, (stop - 1) // self.PAGE + 1 if stop > pos else pos // self.PAGE):
            page = self._pages.get(k)
            if page is None:
                page = bytearray(self._disk(k * self.PAGE, self.PAGE))
                page.extend(bytes(self.PAGE - len(page)))
                self._pages[k] = page
            a, b = max(pos, k * self.PAGE), min(stop, (k + 1) * self.PAGE)
            page[a - k * self.PAGE:b - k * self.PAGE] = view[a - pos:b - pos]


def write_text_atomic(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
