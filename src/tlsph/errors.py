"""Errors that the command line turns into one clear message and exit status 2.

Everything a user can get wrong (a config key, a value, a file, a case name, an output folder) raises
:class:`InputError`, which names the key, the value and what is allowed. Physics failures during a run (a
NaN, a blown-up step) raise :class:`SimulationError`; the run is then recorded as ``failed``.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: ``key`` = ``value`` is not allowed; ``allowed`` says what is."""

    def __init__(self, key: str, value: object, allowed: str):
        self.key = key
        self.value = value
        self.allowed = allowed
        super().__init__(f"{key} = {value!r}: {allowed}")


class InputErrors(ValueError):
    """Several :class:`InputError` found at once (a config with more than one mistake)."""

    def __init__(self, errors: list[InputError]):
        self.errors = errors
        super().__init__("\n".join(str(e) for e in errors))


class SimulationError(RuntimeError):
    """A run became non-finite or otherwise unphysical; the result is marked ``failed``."""


class WriteError(RuntimeError):
    """A result could not be written (a full disk, a lost mount): one line naming the file and the reason; the
    command exits with status 1 and leaves no temporary file and no result that looks complete."""


class Interrupted(KeyboardInterrupt):
    """A run or a study stopped by Ctrl-C (SIGINT) or SIGTERM after writing what it had: the command exits with
    128 + the signal number (130, 143). ``result`` is the interrupted run's result when there is one."""

    def __init__(self, signum: int, message: str = ""):
        super().__init__(signum, message)
        self.signum = int(signum)
        self.message = message
        self.result = None


class StudyError(RuntimeError):
    """A study cannot go on: runs it needs ended without a result (their errors are in the message and in the
    study's manifest); the command exits with status 1."""
