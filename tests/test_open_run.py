"""One reader of a run folder for every command (tlsph.io.folder.open_run): the same error, naming the folder, from
`tlsph show`, `view`, `compare` and `calibrate` for a folder that does not exist, holds no result.h5 or holds one
that cannot be read; a run folder reads back with its path."""

from __future__ import annotations

import pytest

import tlsph
from tlsph.cli import main as cli
from tlsph.driver import runner
from tlsph.errors import InputError
from tlsph.io.folder import open_run

SHORT = {"output.end_time": 0.3, "output.times": [0.15, 0.3], "output.report_time": 0.3}


def _bad_folders(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    (damaged / "result.h5").write_bytes(b"not an HDF5 file")
    return {"missing": (tmp_path / "missing", "does not exist"),
            "empty": (empty, "holds no result.h5, so it is not a run folder"),
            "damaged": (damaged, "its result.h5 cannot be read")}


def test_open_run_reads_a_folder_and_names_a_bad_one(tmp_path):
    res = runner.run("fe-101", SHORT, out=tmp_path / "r")
    back = open_run(tmp_path / "r")
    assert back.path == tmp_path / "r" and back.summary == res.summary
    assert open_run(tmp_path / "r" / "result.h5").path == tmp_path / "r"
    assert tlsph.open_run is open_run
    for folder, why in _bad_folders(tmp_path).values():
        with pytest.raises(InputError) as e:
            open_run(folder)
        assert e.value.key == "RUN_DIR" and e.value.value == str(folder) and why in e.value.allowed


@pytest.mark.parametrize("command", [["show"], ["view"], ["compare", "{ok}"], ["calibrate"]])
@pytest.mark.parametrize("kind", ["empty", "damaged"])
def test_every_command_prints_the_same_error(tmp_path, capsys, command, kind):
    folder, why = _bad_folders(tmp_path)[kind]
    runner.run("fe-101", SHORT, out=tmp_path / "ok")
    argv = [a.format(ok=tmp_path / "ok") for a in command] + [str(folder)]
    rc = cli.main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert f"tlsph: error: RUN_DIR = '{folder}': {why}" in err, err
