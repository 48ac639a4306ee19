"""Issue 29, items 2 and 3: inputs are read only from regular files of bounded size (config.load.INPUT_LIMIT, 1 MiB); a
FIFO (no writer: it would block), a device (/dev/zero, /dev/urandom: endless), a folder or a larger file is refused
with exit 2 before anything is written; a symlink to a regular file is fine."""

from __future__ import annotations

import contextlib
import io
import os

import pytest

from tlsph.cli.main import main
from tlsph.config.load import INPUT_LIMIT, read_input
from tlsph.driver.runner import folder_lock
from tlsph.errors import InputError


def _cli(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(list(argv))
    return code, err.getvalue()


def _special(tmp_path, kind: str):
    p = tmp_path / f"{kind}.toml"
    if kind == "fifo":
        os.mkfifo(p)
    elif kind in ("zero", "urandom"):
        p.symlink_to(f"/dev/{kind}")
    elif kind == "folder":
        p.mkdir()
    elif kind == "big":
        p.write_text("# " + "x" * INPUT_LIMIT + "\n")
    return p


@pytest.mark.parametrize("command", ["run", "show", "sweep"])
@pytest.mark.parametrize("kind,says", [("fifo", "is a FIFO"), ("zero", "is a device"), ("urandom", "is a device"),
                                       ("folder", "is a folder"), ("big", f"is {INPUT_LIMIT + 3} bytes, more than an input file may be")])
def test_special_input_files_are_refused_before_anything_is_written(tmp_path, monkeypatch, command, kind, says):
    monkeypatch.chdir(tmp_path)
    p = _special(tmp_path, kind)
    code, err = _cli(command, str(p))
    what = "sweep file" if command == "sweep" else "config file"
    assert code == 2 and f"tlsph: error: {what} = '{p}': {says}" in err, err
    assert not (tmp_path / "runs").exists()


def test_a_symlink_to_a_regular_file_is_read(tmp_path):
    real = tmp_path / "real.toml"
    real.write_text('base = "sph-1d-101"\n')
    link = tmp_path / "link.toml"
    link.symlink_to(real)
    assert read_input(link, "config file") == real.read_bytes()
    code, err = _cli("show", str(link))
    assert code == 0, err


def test_the_bound_is_inclusive(tmp_path):
    p = tmp_path / "edge.toml"
    p.write_bytes(b"#" * INPUT_LIMIT)
    assert len(read_input(p, "config file")) == INPUT_LIMIT
    p.write_bytes(b"#" * (INPUT_LIMIT + 1))
    with pytest.raises(InputError, match="more than an input file may be"):
        read_input(p, "config file")


def test_a_second_reproduction_into_a_folder_in_use_is_refused(tmp_path):
    """Issue 29, item 2: `tlsph reproduce` holds its folder's lock, as a sweep and a run hold theirs."""
    out = tmp_path / "runs"
    out.mkdir()
    with folder_lock(out):
        code, err = _cli("reproduce", "--quick", "--out", str(out))
    assert code == 2 and f"is in use by another tlsph run (pid {os.getpid()})" in err, err
    assert sorted(p.name for p in out.iterdir()) == [".lock"]


def test_a_folder_given_as_the_case_is_named_a_folder(tmp_path):
    """Issue 29, item 6: `tlsph run DIR` (an empty folder, a run folder) says it is a folder, not "unknown case"."""
    empty = tmp_path / "empty"
    empty.mkdir()
    code, err = _cli("run", str(empty))
    assert code == 2 and f"case = '{empty}': is a folder, not a case or a TOML file" in err, err
    assert "unknown" not in err
