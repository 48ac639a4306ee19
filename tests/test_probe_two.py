"""Issue 29, the second probe: variants of the first probe's faults that its tests did not list, each through the
command line. A run folder's file that is a folder, a lock file that is a symlink or a FIFO, an output option that
names a FIFO or a folder, a record of a folder (summary.json, sweep.json, a manifest) that is a FIFO or a device, a
mapping of an absurd slope, a mesh file that is a symlink loop, a body's memory refusal, a run or a study into a
folder of another kind of study, a checkpoint whose checksums attribute or whose decoding attributes were changed.
Each was a traceback, a hang, a wrong success or a misleading message before; each is exit 2 with one line now, or
(a record tlsph reads back) treated as missing, not waited on."""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import shutil
import subprocess
from pathlib import Path

import h5py
import pytest

import cli_process

from tlsph.cli.main import main
from tlsph.driver import runner
from tlsph.io import checkpoint
from tlsph.paper import mapping as mp

GiB = 1 << 30
RUN = ("run", "sph-1d-101", "--quiet")
SWEEP = ('name = "two"\nbase = "sph-1d-101"\n[set]\n"output.end_time" = 1.5\n"output.times" = [1.5]\n'
         '[vary]\n"solver.h" = [2.0, 2.5]\n')


def _cli(*argv) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main([str(a) for a in argv])
    return code, err.getvalue()


def _child(*argv, timeout: float = 120) -> subprocess.CompletedProcess:
    """The CLI in a child process (tests/cli_process.py), for what could hang (a FIFO read without a writer): a hang
    is a TimeoutExpired."""
    return cli_process.run(argv, module="tlsph", timeout=timeout)


def _refused(code: int, err: str, *pieces: str) -> None:
    assert code == 2 and "Traceback" not in err, err
    for p in pieces:
        assert p in err, err


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished run with a checkpoint (copied by each test that changes it)."""
    out = tmp_path_factory.mktemp("probe2") / "run"
    code, err = _cli(*RUN, "--set", "output.checkpoint_steps=100", "--out", out)
    assert code == 0, err
    return out


def _copy(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for p in src.iterdir():
        if p.is_file() and p.name != ".lock":
            (dst / p.name).write_bytes(p.read_bytes())
    return dst


# -- a run folder's own files ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["result.h5", "summary.json", "checkpoint.h5"])
def test_a_folder_in_place_of_a_result_file_is_refused(tmp_path, name):
    """Was: IsADirectoryError, a traceback, exit 1 (clear_results unlinked it)."""
    out = tmp_path / "run"
    (out / name).mkdir(parents=True)
    code, err = _cli(*RUN, "--out", out)
    _refused(code, err, f"tlsph: error: --out = '{out}': holds a folder named {name}", "remove it")
    assert (out / name).is_dir() and not (out / "result.h5").is_file()


def test_a_lock_file_that_is_a_symlink_never_writes_through_it(tmp_path):
    """Was: the file the link named was truncated and overwritten with the run's pid, and the run went on (exit 0)."""
    precious = tmp_path / "precious.txt"
    precious.write_text("precious data\n")
    out = tmp_path / "run"
    out.mkdir()
    (out / ".lock").symlink_to(precious)
    code, err = _cli(*RUN, "--out", out)
    _refused(code, err, f"--out = '{out}': its lock file .lock is a symlink (to {precious}); remove it")
    assert precious.read_text() == "precious data\n"
    assert not (out / "result.h5").exists()


def test_a_lock_file_that_is_a_fifo_is_refused_as_input(tmp_path):
    """Was: exit 1, `cannot write DIR/.lock: Invalid argument` (as if the disk had failed)."""
    out = tmp_path / "run"
    out.mkdir()
    os.mkfifo(out / ".lock")
    code, err = _cli(*RUN, "--out", out)
    _refused(code, err, "its lock file .lock is a FIFO; remove it")


# -- output options that name a special file ---------------------------------------------------------------------------


def test_an_output_file_option_naming_a_fifo_or_a_folder_is_refused_before_any_work(tmp_path, finished):
    """Was: `calibrate --json /dev/full` replaced the device by a regular file (the temporary renamed over it), exit 0;
    a FIFO or a folder was refused only after the work, with exit 1."""
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    code, err = _cli("calibrate", "--material-length", 2, "--lambda", 1.3, "--no-verify", "--json", fifo)
    _refused(code, err, f"tlsph: error: --json = '{fifo}': is a FIFO; give the path of a regular file to write")
    assert fifo.is_fifo()
    folder = tmp_path / "figs"
    folder.mkdir()
    code, err = _cli("view", finished, "--out", folder)
    _refused(code, err, f"--out = '{folder}': is a folder; give the path of a regular file to write")
    code, err = _cli("compare", finished, finished, "--out", fifo)
    _refused(code, err, "is a FIFO")
    r = _child("bench", "--from-json", fifo, timeout=60)  # was: a hang
    _refused(r.returncode, r.stderr, f"--from-json = '{fifo}': is a FIFO; give a regular file")


# -- records tlsph reads back from a folder ----------------------------------------------------------------------------


def test_a_fifo_or_a_device_in_place_of_summary_json_is_not_waited_on(tmp_path, finished):
    """Was: `tlsph run --out DIR` hung on a FIFO summary.json (check_replace read it), and ran out of memory
    (MemoryError, a traceback) on a link to /dev/zero."""
    fifo = _copy(finished, tmp_path / "fifo")
    (fifo / "summary.json").unlink()
    os.mkfifo(fifo / "summary.json")
    r = _child(*RUN, "--out", fifo)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert json.loads((fifo / "summary.json").read_text())["status"] == "complete"
    zero = _copy(finished, tmp_path / "zero")
    (zero / "summary.json").unlink()
    (zero / "summary.json").symlink_to("/dev/zero")
    r = _child(*RUN, "--out", zero)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> tuple[Path, Path]:
    """A finished two-run sweep (its spec, its folder), made in this process (copied by each test that changes it)."""
    base = tmp_path_factory.mktemp("probe2sweep")
    sweep = base / "s.toml"
    sweep.write_text(SWEEP)
    code, err = _cli("sweep", sweep, "--out", base / "sweep", "--workers", 1, "--quiet")
    assert code == 0, err
    return sweep, base / "sweep"


@pytest.mark.parametrize("where", ["sweep.json", "runs/h2/manifest.json"])
def test_a_fifo_in_place_of_a_sweep_record_is_not_waited_on(tmp_path, swept, where):
    """Was: a sweep into the folder hung (check_plan read sweep.json; the reuse check a run's manifest.json)."""
    sweep, done = swept
    out = Path(shutil.copytree(done, tmp_path / "sweep", ignore=shutil.ignore_patterns(".lock")))
    (out / where).unlink()
    os.mkfifo(out / where)
    r = _child("sweep", sweep, "--out", out, "--workers", 1, "--quiet")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("summary", [None, "", "[1, 2]"])
def test_show_of_a_folder_without_a_readable_summary_does_not_say_complete(tmp_path, finished, capsys, summary):
    """Was: `# run folder: DIR  (status complete; ...)`, from result.h5, for a folder without summary.json (or with an
    empty one), which `tlsph view` refuses as holding no complete run."""
    out = _copy(finished, tmp_path / "run")
    (out / "summary.json").unlink()
    if summary is not None:
        (out / "summary.json").write_text(summary)
    assert main(["show", str(out)]) == 0
    text = capsys.readouterr().out
    assert "status complete" not in text and "(status incomplete: " in text, text
    assert ("no summary.json" if summary is None else "its summary.json cannot be read") in text


def test_a_config_with_a_byte_order_mark_is_read(tmp_path, capsys):
    """Was: `is not valid TOML (Invalid statement (at line 1, column 1))` for a file that an editor saved with a BOM."""
    cfg = tmp_path / "bom.toml"
    cfg.write_bytes(b"\xef\xbb\xbfbase = \"sph-1d-101\"\n")
    assert main(["show", str(cfg)]) == 0, capsys.readouterr().err


def test_view_names_a_summary_json_that_is_a_fifo(tmp_path, finished):
    """Was: `no summary.json ...: it holds ..., summary.json` (a contradiction)."""
    out = _copy(finished, tmp_path / "run")
    (out / "summary.json").unlink()
    os.mkfifo(out / "summary.json")
    code, err = _cli("view", out, "--out", tmp_path / "v.png")
    _refused(code, err, f"RUN_DIR = '{out}': holds no complete run: its summary.json is a FIFO")


def test_a_sweep_base_that_is_a_fifo_is_named(tmp_path):
    """Was: `base = 'b.toml': no such file (DIR/b.toml)` for a FIFO that is there."""
    os.mkfifo(tmp_path / "b.toml")
    sweep = tmp_path / "s.toml"
    sweep.write_text('base = "b.toml"\n[vary]\n"solver.h" = [2.0]\n')
    code, err = _cli("sweep", sweep, "--out", tmp_path / "out", "--workers", 1)
    _refused(code, err, f"tlsph: error: base = 'b.toml': is a FIFO ({tmp_path / 'b.toml'}), not a TOML file")
    assert not (tmp_path / "out").exists()


def test_catalogue_csv_into_a_fifo_or_onto_a_full_disk(tmp_path, monkeypatch):
    """Was: a hang (the CSV written into a FIFO that no process reads); on a full disk a partial CSV left behind and
    exit 2 (the full-disk rule: exit 1 naming the file, nothing left that looks complete)."""
    sweep = tmp_path / "s.toml"
    sweep.write_text(SWEEP)
    out = tmp_path / "sweep"
    code, err = _cli("sweep", sweep, "--out", out, "--workers", 1, "--quiet")
    assert code == 0, err
    os.mkfifo(tmp_path / "c.csv")
    r = _child("catalogue", out, "--csv", tmp_path / "c.csv", timeout=60)
    _refused(r.returncode, r.stderr, "--csv = ", "is a FIFO; give the path of a regular file to write")
    import pandas as pd

    def full(self, where, *a, **k):
        Path(where).write_text("solver.h,run\n")  # part of it reached the disk
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(pd.DataFrame, "to_csv", full)
    csv = tmp_path / "full.csv"
    code, err = _cli("catalogue", out, "--csv", csv)
    assert code == 1 and f"tlsph: error: cannot write {csv}: no space left on device" in err, err
    assert not csv.exists() and not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]


# -- studies and runs into a folder of another kind --------------------------------------------------------------------


def test_a_run_or_a_study_into_a_folder_of_another_kind_is_refused(tmp_path, finished):
    """Was: a sweep into a folder of `tlsph reproduce` wrote its study-manifest.json over the reproduction's (exit 0);
    `tlsph reproduce` into a sweep folder would write over the sweep's; `tlsph run` into a sweep folder mixed a
    run's files with the sweep's (exit 0)."""
    sweep = tmp_path / "s.toml"
    sweep.write_text(SWEEP)
    study = tmp_path / "study"
    study.mkdir()
    record = '{"entries": []}\n'
    (study / "study-manifest.json").write_text(record)  # as `tlsph reproduce` leaves it: no sweep.json
    code, err = _cli("sweep", sweep, "--out", study, "--workers", 1, "--quiet")
    _refused(code, err, "holds a study of `tlsph reproduce` (study-manifest.json), not a sweep", "--force")
    assert (study / "study-manifest.json").read_text() == record
    run = _copy(finished, tmp_path / "run")
    code, err = _cli("sweep", sweep, "--out", run, "--workers", 1, "--quiet")
    _refused(code, err, "holds a run (summary.json, result.h5), not a sweep")
    out = tmp_path / "sweep"
    code, err = _cli("sweep", sweep, "--out", out, "--workers", 1, "--quiet")
    assert code == 0, err
    code, err = _cli(*RUN, "--out", out)
    _refused(code, err, f"run folder = '{out}': holds a sweep (study-manifest.json, sweep.json)")
    assert not (out / "result.h5").exists()
    before = (out / "study-manifest.json").read_text()
    code, err = _cli("reproduce", "--quick", "--out", out)
    _refused(code, err, f"--out = '{out}': holds a sweep")
    assert (out / "study-manifest.json").read_text() == before


# -- calibrate, mesh files, memory, the spec ---------------------------------------------------------------------------


def _mapping(tmp_path: Path, **fit) -> Path:
    doc = json.loads(mp.PACKAGED_MAPPING.read_text())
    doc["fits"]["1"]["fit"].update(fit)
    p = tmp_path / "m.json"
    p.write_text(json.dumps(doc))
    return p


def test_a_mapping_of_an_absurd_slope_is_refused(tmp_path):
    """Was: OverflowError (round(inf)), a traceback, for a = 1e308; h = 1e308 mm recommended (exit 0) for a = 1e-308."""
    code, err = _cli("calibrate", "--material-length", 2, "--lambda", 1.3, "--no-verify", "--mapping",
                     _mapping(tmp_path, a=1e308))
    _refused(code, err, "tlsph: error: --lambda = 1.3: gives dp = ", "more than geometry.n_x allows")
    code, err = _cli("calibrate", "--material-length", 2, "--dp", 1, "--no-verify", "--mapping",
                     _mapping(tmp_path, a=1e-308))
    _refused(code, err, "tlsph: error: --material-length = 2.0: needs h = ", "h <= length/4 = 50 mm")


def test_a_mesh_file_that_is_a_symlink_loop_is_refused(tmp_path):
    """Was: a traceback (Path.resolve raised on the loop while the config was read)."""
    (tmp_path / "m.msh").symlink_to(tmp_path / "m.msh")
    cfg = tmp_path / "b.toml"
    cfg.write_text('case = "body"\n[body]\nkind = "mesh"\nfile = "m.msh"\ndp = 2.0\n[material]\nmodel = "elastic"\n'
                   '[solver]\nlambda = 1.3\n[output]\ntimes = [1e-5]\nreport_time = 1e-5\nend_time = 1e-5\n'
                   '[[bc]]\nregion = "left"\ncomponents = ["x"]\nfixed = true\n')
    code, err = _cli("run", cfg, "--out", tmp_path / "out")
    _refused(code, err, "body.file = ", "is a symlink that leads to no file (a loop, or its target is missing)")
    assert not (tmp_path / "out").exists()


def test_a_bodys_memory_refusal_names_its_spacing(tmp_path, monkeypatch):
    """Was: `geometry.n_x = 201: the problem needs ...` for a body, which reads no [geometry]."""
    monkeypatch.setattr(runner, "_available_memory", lambda: 2 * GiB)
    code, err = _cli("run", "plate-hole-sph-elastic", "--set", "body.dp=0.05", "--out", tmp_path / "out")
    _refused(code, err, "tlsph: error: body.dp = 0.05: the problem needs about")
    assert "geometry.n_x" not in err and not (tmp_path / "out").exists()


def test_an_output_folder_that_is_a_file_or_a_fifo_is_named(tmp_path):
    """Was: `output folder is not writable (File exists)`."""
    (tmp_path / "f").write_text("")
    os.mkfifo(tmp_path / "p")
    code, err = _cli(*RUN, "--out", tmp_path / "f")
    _refused(code, err, f"--out = '{tmp_path / 'f'}': output folder is not writable: it is a regular file, not a folder")
    code, err = _cli(*RUN, "--out", tmp_path / "p")
    _refused(code, err, "it is a FIFO, not a folder")


def test_an_empty_spec_is_not_called_a_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, err = _cli("run", "")
    _refused(code, err, "tlsph: error: case = '': is empty: give a case name")
    assert "is a folder" not in err


# -- inputs nested deeper than Python's parsers recurse ----------------------------------------------------------------


DEEP = 100_000  # 200 kB of brackets: within the 1 MiB bound of an input file


def test_inputs_nested_deeper_than_the_parsers_recurse_are_refused(tmp_path, finished):
    """Was: RecursionError, a traceback, from tomllib and json (a config, a sweep file, a mapping, a bench JSON), and
    from a sweep's slug of a [vary] value nested 400 deep; a summary.json nested deep was a traceback in `tlsph view`
    and `tlsph run --out`."""
    cfg = tmp_path / "deep.toml"
    cfg.write_text('base = "sph-1d-101"\nx = ' + "[" * DEEP + "]" * DEEP + "\n")
    for command in ("run", "show", "sweep"):
        code, err = _cli(command, cfg)
        what = "sweep file" if command == "sweep" else "config file"
        _refused(code, err, f"tlsph: error: {what} = '{cfg}': is nested more deeply than a config may be")
    sweep = tmp_path / "vary.toml"
    sweep.write_text('base = "sph-1d-101"\n[vary]\n"solver.h" = ' + "[" * 400 + "1.0" + "]" * 400 + "\n")
    code, err = _cli("sweep", sweep, "--out", tmp_path / "sweep", "--workers", 1)
    _refused(code, err, "[vary] solver.h = '[[[...]]]': a value nests lists more than 8 deep")
    doc = tmp_path / "deep.json"
    doc.write_text("[" * DEEP + "]" * DEEP)
    code, err = _cli("calibrate", "--material-length", 2, "--lambda", 1.3, "--no-verify", "--mapping", doc)
    _refused(code, err, f"--mapping = '{doc}': must be a mapping written by `tlsph calibrate --fit")
    code, err = _cli("bench", "--from-json", doc)
    _refused(code, err, f"--from-json = '{doc}': must be a JSON file written by `tlsph bench --json`")
    out = _copy(finished, tmp_path / "run")
    (out / "summary.json").write_text("[" * DEEP + "]" * DEEP)
    code, err = _cli("view", out, "--out", tmp_path / "v.png")
    _refused(code, err, f"RUN_DIR = '{out}': holds no complete run: its summary.json cannot be read")
    code, err = _cli(*RUN, "--out", out)
    assert code == 0 and json.loads((out / "summary.json").read_text())["status"] == "complete", err


# -- checkpoints -------------------------------------------------------------------------------------------------------


def test_a_checkpoint_in_the_place_of_a_fifo_or_folder_is_named(tmp_path, finished):
    """Was: `holds no checkpoint.h5 to continue` for a folder that holds one (a FIFO, a folder)."""
    out = _copy(finished, tmp_path / "run")
    (out / checkpoint.NAME).unlink()
    os.mkfifo(out / checkpoint.NAME)
    code, err = _cli(*RUN, "--set", "output.checkpoint_steps=100", "--out", out, "--resume")
    _refused(code, err, f"{out / checkpoint.NAME} is a FIFO, not a checkpoint")


@pytest.mark.parametrize("change,says", [
    (lambda f: f["state/v"].attrs.__setitem__("kind", "json"), "state/v changed after the checkpoint was written"),
    (lambda f: f["state/v"].attrs.__delitem__("kind"), "state/v changed after the checkpoint was written"),
    (lambda f: f.attrs.__setitem__(checkpoint.CHECKSUMS, 5), "checksums is not the digests written with it"),
    (lambda f: f.attrs.__setitem__(checkpoint.CHECKSUMS, "[1, 2]"), "checksums is not the digests written with it"),
    (lambda f: f.attrs.__delitem__(checkpoint.CHECKSUMS), "checksums is missing"),
])
def test_a_checkpoint_whose_attributes_were_changed_is_refused_naming_the_change(finished, tmp_path, change, says):
    """Was: the decoder's complaint (`the JSON object must be str, ... not ndarray`, `'<' not supported between
    instances of 'str' and 'int'`, `'checksums'`) rather than what changed."""
    out = _copy(finished, tmp_path / "run")
    with h5py.File(out / checkpoint.NAME, "r+") as f:
        change(f)
    with pytest.raises(ValueError, match=says.replace("(", r"\(").replace(")", r"\)")):
        checkpoint.load(out / checkpoint.NAME)
    code, err = _cli(*RUN, "--set", "output.checkpoint_steps=100", "--out", out, "--resume")
    _refused(code, err, f"--resume = '{out}'", says)
