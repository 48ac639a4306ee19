"""Errors that the command line turns into one clear message and exit status 2.

Everything a user can get wrong (a config key, a value, a file, a case name, an output folder) raises
:class:`InputError`, which names the key, the value and what is allowed. Physics failures during a run (a
NaN, a blown-up step) raise :class:`SimulationError`; the run is then recorded as ``failed``.
"""

from __future__ import annotations

import textwrap

from tlsph.text import md_table

EXIT_OK, EXIT_FAILED, EXIT_INPUT = 0, 1, 2
EXIT_CODES = (  # (status, meaning): `tlsph --help` and the table of docs/results.md are made from this
    (EXIT_OK, "done: every run complete"),
    (EXIT_FAILED, "a run failed (non-finite values, an energy balance error above solver.energy_tolerance), a result "
                  "could not be written (a full disk), or a study left runs incomplete"),
    (EXIT_INPUT, "bad input: a config key or value, a file, a case, an option, an output folder in use by another "
                 "run or holding a complete run of other physics (without --force), a checkpoint that --resume "
                 "cannot continue"),
    (130, "interrupted by Ctrl-C (SIGINT): the interrupted result and a checkpoint are written"),
    (143, "stopped by SIGTERM: as Ctrl-C"),
)


def exit_codes_text(width: int = 116) -> str:
    """The exit statuses as ``tlsph --help`` ends with them."""
    lines = ["exit status:"]
    for code, meaning in EXIT_CODES:
        lines += textwrap.wrap(meaning, width, initial_indent=f"  {code:<5}", subsequent_indent=" " * 7)
    return "\n".join(lines)


def exit_codes_markdown(indent: str = "") -> str:
    """The exit statuses as a Markdown table (docs/results.md, between its ``exit-codes`` markers)."""
    rows = md_table(["exit", "meaning"], EXIT_CODES)
    return "\n".join(indent + r for r in rows) + "\n"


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
