"""The command line in this process, for tests: exit status, stdout and stderr (pytest's capsys), and the error
lines of stderr."""

from __future__ import annotations

from tlsph.cli.main import main


def run_cli(capsys, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def error_lines(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("tlsph: error:")]
