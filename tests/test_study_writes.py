"""A study's own writes and limits (issue 29, items 4, 5, 6): the catalogue, the manifest and the figures of a sweep
under the full-disk rule (one line `tlsph: error: cannot write FILE: REASON`, exit 1, no temporary, a run that kept
result.h5 without summary.json never counted as a result); the LocalCluster's workers capped at the runs and a notice
above the cores; an unreachable `--scheduler` refused before the sweep folder is made; runs that finished while a
sweep shut down after Ctrl-C recorded complete.

Full disks are injected in-process (an OSError with errno ENOSPC where the file is written), and, with root, real: a
200 KiB tmpfs (the `small_disk` fixture of conftest.py), partly filled beforehand so that each write of a sweep
meets the full disk in turn."""

from __future__ import annotations

import errno
import json
import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from clihelp import error_lines, run_cli

from tlsph.driver import study
from tlsph.driver.study import Manifest, RunSpec, run_specs
from tlsph.driver.sweep import load_catalogue
from tlsph.errors import StudyError, WriteError

SWEEP = ('name = "two"\nbase = "sph-1d-101"\n[set]\n"output.end_time" = 1.5\n"output.times" = [1.5]\n'
         '[vary]\n"solver.h" = [2.0, 2.5]\n[figures]\nkeys = ["width_half"]\n')
FULL = "no space left on device (the disk is full: free some space or write elsewhere with --out)"


def _sweep(tmp_path: Path, text: str = SWEEP) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


_cli = run_cli
_errors = error_lines


def _temporaries(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if ".tmp-" in p.name]


def _enospc() -> OSError:
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


# -- every write of a sweep under the full-disk rule (item 4) ---------------------------------------------------------


def _fail_catalogue(monkeypatch, out: Path) -> Path:
    import pyarrow.parquet as pq

    def half(table, where, *a, **k):  # pyarrow's own message, as it raises it on a full disk
        Path(where).write_bytes(b"PAR1")
        raise OSError(errno.ENOSPC, "Error writing bytes to file. Detail: [errno 28] No space left on device")

    monkeypatch.setattr(pq, "write_table", half)
    return out / "catalogue.parquet"


def _fail_figure(monkeypatch, out: Path) -> Path:
    from matplotlib.figure import Figure

    def half(self, fname, *a, **k):
        Path(fname).write_bytes(b"\x89PNG")
        raise _enospc()

    monkeypatch.setattr(Figure, "savefig", half)
    return out / "figures" / "width_half-vs-solver.h.png"


def _fail_figures_folder(monkeypatch, out: Path) -> Path:
    real = Path.mkdir

    def full(self, *a, **k):
        if self.name == "figures":
            raise _enospc()
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "mkdir", full)
    return out / "figures"


def _fail_manifest(monkeypatch, out: Path) -> Path:
    real = Path.write_text

    def full(self, *a, **k):
        if self.name.startswith(".study-manifest.json.tmp-"):
            real(self, "{")
            raise _enospc()
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full)
    return out / "study-manifest.json"


@pytest.mark.parametrize("fail, verb", [(_fail_catalogue, "cannot write"), (_fail_figure, "cannot write"),
                                        (_fail_figures_folder, "cannot create the folder"),
                                        (_fail_manifest, "cannot write")],
                         ids=["catalogue", "figure", "figures folder", "manifest"])
def test_a_full_disk_in_a_sweep_write_is_one_line_and_exit_1(tmp_path, monkeypatch, capsys, fail, verb):
    out = tmp_path / "sw"
    file = fail(monkeypatch, out)
    rc, _, err = _cli(capsys, "sweep", _sweep(tmp_path), "--out", out, "--workers", "1", "--quiet")
    assert rc == 1, err
    assert "Traceback" not in err and err.strip() == _errors(err)[0], err  # --quiet: the one error line only
    assert _errors(err) == [f"tlsph: error: {verb} {file}: {FULL}"]
    assert _temporaries(tmp_path) == [] and not file.exists()
    if file.name != "study-manifest.json":  # the runs are on record before the catalogue and the figures
        assert [e.status for e in Manifest.read(out / "study-manifest.json")] == ["complete", "complete"]


def test_a_manifest_whose_folder_cannot_be_made(tmp_path, monkeypatch):
    _fail_figures_folder(monkeypatch, tmp_path)
    with pytest.raises(WriteError, match=f"^cannot create the folder {tmp_path / 'figures'}: no space left"):
        Manifest().write(tmp_path / "figures" / "m.json")


def test_a_run_that_kept_result_h5_without_its_summary_left_no_result(tmp_path):
    """A write that failed after result.h5 (profile.csv, summary.json on a full disk) leaves result.h5, whose own
    summary says complete; without summary.json the folder holds no complete result, and a study that needs it
    stops, naming it (it used to count as a result)."""
    specs = [RunSpec("sph-1d-101", {"output.end_time": 1.5, "output.times": [1.5]}, tmp_path / "r")]
    m = run_specs(specs, serial=True, progress=False)
    m.require_results()  # complete: no error
    (tmp_path / "r" / "summary.json").unlink()
    m[0].status, m[0].error = "failed", "WriteError: cannot write .../summary.json: no space left on device"
    with pytest.raises(StudyError, match=r"1 run\(s\) left no result: r \(failed: WriteError"):
        m.require_results()


def _tlsph(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tlsph.cli.main", *args], capture_output=True, text=True,
                          timeout=300, check=False)


@pytest.mark.slow  # a real resource (tmpfs, a LocalCluster, ulimit -v): seconds each
def test_a_sweep_onto_a_real_full_disk(small_disk, tmp_path):
    """Four runs with a figure into a 200 KiB tmpfs, filled beforehand by 0 to 144 KiB: whichever write meets the
    full disk (the figure, the catalogue, the manifest, a run's profile.csv after its result.h5, every run's
    result.h5), exit 1, no traceback, no temporary, one line naming the file (or one per failed run, naming the
    run and the file); a run folder without summary.json is never on record as complete."""
    sweep = _sweep(tmp_path, SWEEP.replace("[2.0, 2.5]", "[2.0, 2.5, 3.0, 3.5]"))
    seen = set()
    for filler in (0, 16, 48, 144):  # KiB: the figure, the catalogue, the manifest, the runs' files meet the full disk
        for p in small_disk.iterdir():
            subprocess.run(["rm", "-rf", str(p)], check=True)
        (small_disk / "filler").write_bytes(b"\0" * filler * 1024)
        out = small_disk / "sw"
        r = _tlsph("sweep", str(sweep), "--out", str(out), "--workers", "1", "--quiet")
        assert r.returncode == 1, (filler, r.stderr[-2000:])
        errors = _errors(r.stderr)
        assert "Traceback" not in r.stderr and r.stderr.strip() == "\n".join(errors), r.stderr
        assert len(errors) == 1 or all(" failed: WriteError: cannot write " in e for e in errors), errors
        assert all(FULL in e for e in errors), errors
        seen.add(Path(re.search(r"cannot write (\S+): no space", errors[0]).group(1)).name)
        assert _temporaries(small_disk) == []
        if (out / "study-manifest.json").is_file():
            m = Manifest.read(out / "study-manifest.json")
            for e in m:
                if not (Path(e.folder) / "summary.json").is_file():
                    assert e.status == "failed" and FULL in e.error, e
            if any(e.status != "complete" for e in m):
                with pytest.raises(StudyError):
                    m.require_results()
    assert len(seen) >= 3, seen  # the fillers met the full disk at different writes


# -- workers capped at the runs, a notice above the cores (item 5) ----------------------------------------------------


def test_workers_are_capped_at_the_runs(tmp_path, monkeypatch, capsys):
    got = {}

    def fake(todo, entries, scheduler, workers, *a, **k):
        got["workers"] = workers
        raise KeyboardInterrupt

    monkeypatch.setattr(study, "_run_dask", fake)
    monkeypatch.setattr(study, "_cores", lambda: 2)
    rc, _, err = _cli(capsys, "sweep", _sweep(tmp_path), "--out", tmp_path / "sw", "--workers", "64")
    assert rc == 130 and got["workers"] == 2, err  # two runs: two workers, not 64
    assert "worker processes on" not in err  # not above the cores: no notice
    rc, _, err = _cli(capsys, "sweep", _sweep(tmp_path), "--out", tmp_path / "sw2")
    assert got["workers"] == 2  # the default (the cores) is capped too
    monkeypatch.setattr(study, "_cores", lambda: 1)
    rc, _, err = _cli(capsys, "sweep", _sweep(tmp_path), "--out", tmp_path / "sw3", "--workers", "64")
    assert got["workers"] == 2
    assert "--workers 64: 2 worker processes on 1 core: the runs share the cores" in err, err


@pytest.mark.slow  # a real resource (tmpfs, a LocalCluster, ulimit -v): seconds each
def test_workers_64_on_a_real_cluster_start_two(tmp_path, monkeypatch, capsys):
    """The probe: `--workers 64` for a sweep of two runs starts a LocalCluster of two workers, and finishes."""
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    monkeypatch.setattr(study, "_cores", lambda: 1)  # this process believes it has one core: the notice
    rc, out, err = _cli(capsys, "sweep", _sweep(tmp_path), "--out", tmp_path / "sw", "--workers", "64")
    assert rc == 0, err
    assert "to run on a LocalCluster of 2 workers" in err and "--workers 64: 2 worker processes on 1 core" in err
    assert list(load_catalogue(tmp_path / "sw")["status"]) == ["complete", "complete"]


# -- an unreachable scheduler, before the folder (item 6) -------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_refused_before_the_folder_is_made(tmp_path, capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"
    out = tmp_path / "sw"
    rc, _, err = _cli(capsys, "sweep", _sweep(tmp_path), "--scheduler", address, "--out", out)
    assert rc == 2, err
    assert _errors(err) == [f"tlsph: error: --scheduler = '{address}': no Dask scheduler answers there "
                            f"(ConnectionRefusedError: [Errno {errno.ECONNREFUSED}] Connection refused); give its "
                            "address as tcp://HOST:PORT (`dask scheduler` prints it)"], err
    assert not out.exists()


def test_a_listening_address_passes_the_check(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        study.check_options(f"tcp://127.0.0.1:{s.getsockname()[1]}", reach=True)  # no error


# -- runs that finished while the sweep shut down (item 6) ------------------------------------------------------------


def _finish_then_ctrl_c(n_done: int):
    """A _run_dask whose workers finish the first ``n_done`` runs while the cluster shuts down after Ctrl-C: the
    driver has recorded every pending run cancelled, as the real one does, before it knows."""
    def fake(todo, entries, *a, **k):
        for r in todo[:n_done]:
            study.execute(r.cfg, r.folder, 1, problem=r.problem)
        for r in todo:
            study._record(entries, r, {"status": "cancelled", "error": "the study was interrupted", "reused": False,
                                       "wall_s": None})
        raise KeyboardInterrupt
    return fake


@pytest.mark.parametrize("n_done", [2, 1])
def test_runs_finished_during_the_shutdown_are_recorded_complete(tmp_path, monkeypatch, capsys, n_done):
    monkeypatch.setattr(study, "_run_dask", _finish_then_ctrl_c(n_done))
    out = tmp_path / "sw"
    rc, _, err = _cli(capsys, "sweep", _sweep(tmp_path), "--out", out, "--workers", "2", "--quiet")
    assert rc == 130, err
    assert _errors(err) == [f"tlsph: error: interrupted by SIGINT: sweep two: {n_done} of 2 runs complete, the "
                            "others cancelled or interrupted; finished runs are kept, and running the command again "
                            "continues (`tlsph run ... --resume` for a single run)"], err
    want = ["complete"] * n_done + ["cancelled"] * (2 - n_done)
    m = Manifest.read(out / "study-manifest.json")
    assert [e.status for e in m] == want and all(e.error is None for e in m[:n_done])
    assert list(load_catalogue(out)["status"]) == want  # the catalogue says so too
    again = run_specs([RunSpec(e.spec, e.overrides, e.folder) for e in m], serial=True, progress=False)
    assert [e.reused for e in again] == [True] * n_done + [False] * (2 - n_done)


def test_a_run_stopped_in_this_process_stays_interrupted(tmp_path, monkeypatch):
    """--workers 1: the run Ctrl-C stopped wrote an interrupted result; it is not made complete."""
    from tlsph.errors import Interrupted

    specs = [RunSpec("sph-1d-101", {"output.end_time": 1.5, "output.times": [1.5], "case": "a"}, tmp_path / "a")]
    calls = []

    def stop(*a, **k):
        calls.append(1)
        raise KeyboardInterrupt

    monkeypatch.setattr(study, "execute", stop)
    with pytest.raises(Interrupted, match="0 of 1 runs complete"):
        run_specs(specs, serial=True, progress=False, manifest=tmp_path / "m.json")
    assert calls and json.loads((tmp_path / "m.json").read_text())["entries"][0]["status"] == "interrupted"
