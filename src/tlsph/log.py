"""How much the long commands say: one switch, set by ``--quiet`` / ``--verbose``, for their progress and log lines.

Three levels: :data:`QUIET` (errors, warnings and the command's final result only), :data:`NORMAL` (progress and
log lines, the default) and :data:`VERBOSE` (also per-run detail). Progress and log lines go to stderr, results to
stdout, so ``tlsph ... > result.txt`` keeps the result apart from the progress.

:func:`info` and :func:`detail` print a line when the level allows it, :func:`notice` at every level (this is
the package's one logger: modules call these rather than print to stderr); :func:`quiet_stderr` hides, at QUIET,
what code that prints to stderr by itself (the study driver's progress) writes there, letting through only error
lines (``tlsph: error: ...``), warnings and tracebacks.

The level is module state (one command per process); :func:`set_level` returns the previous one, so a caller that
runs several commands in one process (the tests, a notebook calling ``tlsph.cli.main.main``) can restore it.
"""

from __future__ import annotations

import contextlib
import io
import sys

QUIET, NORMAL, VERBOSE = 0, 1, 2
NAMES = {QUIET: "quiet", NORMAL: "normal", VERBOSE: "verbose"}

_level = NORMAL


def set_level(level: int) -> int:
    """Set the level (:data:`QUIET`, :data:`NORMAL` or :data:`VERBOSE`); returns the previous one."""
    global _level
    if level not in NAMES:
        raise ValueError(f"log level {level!r} must be one of {', '.join(f'{k} ({v})' for k, v in NAMES.items())}")
    old, _level = _level, level
    return old


def level() -> int:
    return _level


def info(msg: str) -> None:
    """A progress or log line on stderr (not at QUIET)."""
    if _level >= NORMAL:
        print(msg, file=sys.stderr, flush=True)


def notice(msg: str) -> None:
    """A line on stderr at every level: what even ``tlsph run --quiet`` says (a run continued from its checkpoint,
    or why not; a folder run again). The study commands at QUIET (reproduce, sweep, ...) filter it out with the
    rest of their stderr (:func:`quiet_stderr`), as before."""
    print(msg, file=sys.stderr, flush=True)


def detail(msg: str) -> None:
    """A line of per-run detail on stderr (at VERBOSE only)."""
    if _level >= VERBOSE:
        print(msg, file=sys.stderr, flush=True)


# lines that pass the QUIET filter: what a user must see even from a quiet command
_KEEP_PREFIXES = ("tlsph: error", "Traceback (most recent call last)", "Fatal Python error")
_KEEP_WORDS = ("Warning:", "WARNING")


class _ErrorsOnly(io.TextIOBase):
    """A text stream in front of stderr that drops every line except error lines, warnings and tracebacks (from
    the first line of a traceback on, everything passes: its frames and its message are the error)."""

    def __init__(self, stream):
        super().__init__()
        self._stream = stream
        self._partial = ""
        self._passing = False

    def writable(self) -> bool:
        return True

    def isatty(self) -> bool:
        return False  # a live progress display (rich) would only be dropped: have callers print plain lines

    def fileno(self) -> int:
        return self._stream.fileno()  # what writes to the descriptor itself (faulthandler) is not filtered

    @property
    def encoding(self):
        return getattr(self._stream, "encoding", "utf-8")

    def write(self, s: str) -> int:
        text = self._partial + s
        *lines, self._partial = text.split("\n")
        for line in lines:
            self._emit(line + "\n")
        return len(s)

    def _emit(self, line: str) -> None:
        if not self._passing and line.startswith(_KEEP_PREFIXES[1:]):
            self._passing = True
        if self._passing or line.startswith(_KEEP_PREFIXES) or any(w in line for w in _KEEP_WORDS):
            self._stream.write(line)
            self._stream.flush()

    def flush(self) -> None:
        with contextlib.suppress(AttributeError, ValueError):
            self._stream.flush()

    def close_partial(self) -> None:
        """Emit (if it qualifies) a last line written without its newline."""
        if self._partial:
            self._emit(self._partial)
            self._partial = ""


@contextlib.contextmanager
def quiet_stderr():
    """At QUIET, route ``sys.stderr`` through a filter that keeps only errors, warnings and tracebacks while the
    block runs; at the other levels, do nothing."""
    if _level > QUIET:
        yield
        return
    real = sys.stderr
    filt = _ErrorsOnly(real)
    sys.stderr = filt
    try:
        yield
    finally:
        filt.close_partial()
        sys.stderr = real
