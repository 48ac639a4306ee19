"""Tests aimed at the mutants of src/tlsph/driver/runner.py that survived its tests (tests/test_no_overwrite.py,
tests/test_derive_once.py, tests/test_methods.py) in `scripts/mutate.py` (issue 29). Each test checks what a user
of the runner sees (a summary, a refusal and its message, a folder's reuse, the memory estimate) and names the
mutants it kills."""

from __future__ import annotations

import json
import os
import re
import signal
from types import SimpleNamespace

import numpy as np
import pytest

from tlsph import log
from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.errors import InputError, Interrupted
from tlsph.problem.build import build

SHORT = {"output.end_time": 0.3, "output.times": [0.15, 0.3], "output.report_time": 0.3}


@pytest.fixture(autouse=True)
def _quiet():
    old = log.set_level(log.QUIET)
    yield
    log.set_level(old)


@pytest.fixture(scope="module")
def sph_run(tmp_path_factory):
    """A short SPH run with artificial viscosity and hourglass control (both numerical dissipations > 0)."""
    old = log.set_level(log.QUIET)
    try:
        out = tmp_path_factory.mktemp("sph") / "run"
        cfg = load_config("sph-1d-101", {**SHORT, "solver.av_alpha": 0.5, "solver.hourglass": 1.0})
        return runner.run(cfg, out=out), cfg, out
    finally:
        log.set_level(old)


def test_summary_energies_add_up_as_documented(sph_run):
    """dissipated_numerical is the viscosity's dissipation plus the stabilisation's work at the report time, and
    energy_error is the largest balance error over the largest external work of the history.

    Kills ReplaceBinaryOperator_Add_Sub in make_summary (``viscosity - stabilisation``) and Div_Mul (``* wmax``)."""
    res, _, _ = sph_run
    s, h = res.summary, res.history
    assert s["dissipated_viscosity"] > 0 and s["stabilisation_work"] > 0
    assert s["dissipated_numerical"] == pytest.approx(s["dissipated_viscosity"] + s["stabilisation_work"], rel=1e-12)
    want = np.max(np.abs(h["balance_error"])) / np.max(np.abs(h["external_work"]))
    assert s["energy_error"] == pytest.approx(want, rel=1e-12)


def test_a_complete_run_is_reused_and_a_too_large_energy_error_is_not(sph_run):
    """A complete folder of the same config is reusable; the same folder under a tolerance below its energy error
    is not, naming the error.

    Kills ReplaceAndWithOr in reuse_problem (``isinstance(err, ...) or err > tol``: never reused)."""
    res, cfg, out = sph_run
    assert runner.reuse_problem(out, cfg) is None and runner.is_complete(out, cfg)
    err = res.summary["energy_error"]
    strict = load_config(cfg.as_dict(), {"solver.energy_tolerance": err / 2})
    why = runner.reuse_problem(out, strict)
    assert why is not None and "exceeds solver.energy_tolerance" in why


def test_a_complete_run_without_checkpoints_leaves_none(sph_run):
    """A run that wrote no checkpoint on the way (shorter than output.checkpoint_seconds) leaves none at its end.

    Kills AddNot in simulate (``if not info.status == "interrupted"``: a checkpoint saved at every end)."""
    _, _, out = sph_run
    assert not (out / "checkpoint.h5").exists()


def test_an_empty_output_folder_is_refused(tmp_path):
    """``--out ""`` (or blanks) would write into the current folder: refused naming --out.

    Kills ReplaceOrWithAnd in prepare_out (``out is None and ...``: a blank path accepted)."""
    for bad in ("", "   ", None):
        with pytest.raises(InputError) as e:
            runner.prepare_out(bad)
        assert e.value.key == "--out" and "must name a folder" in str(e.value)
    assert runner.prepare_out(tmp_path / "ok").is_dir()


def test_the_memory_refusal_gives_small_parts_in_mib(monkeypatch):
    """The refusal names the largest parts with their sizes, below 0.1 GiB in MiB.

    Kills NumberReplacer in _size (``0.1 * 2*30``: every size above 6 B said in GiB, 0.0 GiB)."""
    monkeypatch.setattr(runner, "_available_memory", lambda: 1000)
    with pytest.raises(InputError) as e:
        runner.check_memory(load_config("sph-2d-101"))
    msg = str(e.value)
    assert re.search(r"particles \d+\.\d MiB \(", msg), msg
    assert " 0.0 GiB (" not in msg


def test_an_interrupted_run_says_where_it_stopped(tmp_path, monkeypatch):
    """Ctrl-C during a run: Interrupted names the folder, the status and step, and the time it stopped at.

    Kills AddNot in run (``if not res.summary["status"] != "complete"``: the time left out of the message)."""
    from tlsph.problem.observers import Progress

    monkeypatch.setattr(Progress.__init__, "__defaults__", (0.0,))  # the callback at every step
    calls = []

    def progress(t, step):
        calls.append(step)
        if len(calls) == 3:  # mid-run, once the run's own handler is in place
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(Interrupted) as e:
        runner.run("fe-101", {"output.end_time": 3.0, "output.times": [1.5, 3.0], "output.report_time": 3.0},
                   out=tmp_path / "r", progress=progress)
    msg = str(e.value)
    assert "interrupted at step" in msg and re.search(r", t = \d\.\d{4} L/c_e", msg), msg
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["status"] == "interrupted"


def test_an_automatic_resume_does_not_continue_the_end_of_a_finished_run(tmp_path, capsys):
    """run_cached on a folder whose result was lost but whose final checkpoint (the end of a finished run) is
    there runs again from t = 0, saying why: only `tlsph run --resume` extends a finished run.

    Kills ReplaceComparisonOperator_Is_IsNot in _to_continue (``why is not None and not strict``: the final
    checkpoint continued)."""
    over = {**SHORT, "output.checkpoint_seconds": 0, "output.checkpoint_steps": 5}
    out = tmp_path / "r"
    first = runner.run("fe-101", over, out=out)
    (out / "summary.json").unlink()
    log.set_level(log.NORMAL)
    capsys.readouterr()
    again = runner.run_cached("fe-101", over, out=out)
    err = capsys.readouterr().err
    assert "it is the end of a finished run" in err and "running from t = 0" in err
    assert again.summary["steps"] == first.summary["steps"] and again.summary["status"] == "complete"


def test_resume_is_refused_with_any_streaming_of_particles(tmp_path):
    """--resume with output.snapshot_stride > 0 (1 included) is refused: the frames streamed before the checkpoint
    are in no checkpoint.

    Kills NumberReplacer in _to_continue (``snapshot_stride > 1``)."""
    out = tmp_path / "r"
    runner.run("fe-101", {**SHORT, "output.checkpoint_seconds": 0, "output.checkpoint_steps": 5}, out=out)
    with pytest.raises(InputError) as e:
        runner.run("fe-101", {**SHORT, "output.checkpoint_steps": 5, "output.snapshot_stride": 1}, out=out,
                   resume=True)
    assert "output.snapshot_stride = 1 streams particle frames" in str(e.value)


def test_a_body_summary_holds_each_probe_and_an_sph_body_has_no_mesh_frames():
    """A body's summary holds each probe's last value; an SPH body's memory estimate has no mesh frames (only FE's
    mesh.vtkhdf holds them), an FE body's has.

    Kills ZeroIterationForLoop in body_summary (no probe keys) and ReplaceAndWithOr in _body_memory (``meshed or
    vtk``)."""
    cfg = load_config("plate-hole-sph-elastic")
    p = build(cfg)
    probes = {"load": {"kind": "load_curve", "displacement": [0.0, 0.1], "force": [0.0, 2.0]},
              "hole_edge": {"kind": "point", "value": [[1.0, 2.0], [3.0, 4.0]]}}
    s = runner.body_summary(p, SimpleNamespace(n=5), {}, probes)
    assert s["probe_load"] == [0.1, 2.0] and s["probe_hole_edge"] == [3.0, 4.0] and s["n_particles"] == 5
    assert cfg.output.vtk and "mesh frames" not in runner.memory_needs(cfg)
    assert "mesh frames" in runner.memory_needs(load_config("plate-hole-fe-elastic"))


def test_the_size_key_of_an_sph_body_of_cells_is_its_mesh():
    """The key a memory refusal names: body.dp for a lattice body, the mesh's parameters for cell particles.

    Kills ReplaceAndWithOr in size_key (``... or not meshed``: body.dp named for cell particles)."""
    cfg = load_config("plate-hole-sph-elastic")
    assert runner.size_key(cfg) == ("body.dp", cfg.body.dp)
    cells = load_config("plate-hole-sph-elastic", {"body.particles": "cells", "body.dp": None,
                                                         "solver.lambda": None, "solver.h": 4.0})
    assert runner.size_key(cells)[0] in ("body.parameters", "body.file")


def test_the_history_estimate_counts_every_row_a_run_records(tmp_path):
    """With one history row per output time only (a history_stride beyond the run), the estimate holds the
    rows the run records: the first, one per output time and the last.

    Kills NumberReplacer in memory_needs (``+ frames - 1``)."""
    over = {**SHORT, "output.history_stride": 10**9}
    cfg = load_config("fe-101", over)
    est = runner.memory_needs(cfg)["history"][0] // (runner.HISTORY_VALUES * runner.HISTORY_BYTES_PER_VALUE)
    res = runner.run(cfg, out=tmp_path / "r")
    assert est >= len(res.history["time"])


BIG = {"geometry.n_x": 20001, "geometry.dimension": 2, "geometry.n_t": 41}  # an estimate of some GiB, nothing built


def _need(cfg):
    return sum(b for b, _ in runner.memory_needs(cfg).values())


def test_memory_messages_give_the_estimate_in_gib(monkeypatch):
    """The refusal of check_memory and the error of a MemoryError that escapes both state the estimate in GiB, as
    memory_needs sums it (a problem of some GiB here, so that a factor of two shows in the first decimal).

    Kills NumberReplacer in check_memory (``need / 2** 31``) and in out_of_memory (``need / 2** 29``)."""
    cfg = load_config("sph-2d-101", BIG)
    need = _need(cfg)
    assert need > 0.5 * 2**30
    monkeypatch.setattr(runner, "_available_memory", lambda: 1000)
    with pytest.raises(InputError) as e:
        runner.check_memory(cfg)
    assert f"the problem needs about {need / 2**30:.1f} GiB but 0.0 GiB are available" in str(e.value)
    with pytest.raises(InputError) as e, runner.out_of_memory(cfg, build(cfg).derived, "testing"):
        raise MemoryError("no room")
    msg = str(e.value)
    assert "ran out of memory while testing (MemoryError: no room)" in msg
    assert f"the estimate was about {need / 2**30:.1f} GiB" in msg


def test_sizes_are_said_in_mib_below_a_tenth_of_a_gib():
    """The sizes in the memory messages: MiB below 0.1 GiB (102.4 MiB), GiB from there.

    Kills NumberReplacer in _size (``0.1 * 2** 29``: 51 to 102 MiB said in GiB)."""
    assert runner._size(80 * 2**20) == "80.0 MiB"
    assert runner._size(0.2 * 2**30) == "0.2 GiB"
    assert runner._size(2 * 2**20) == "2.0 MiB"


def test_proc_fields_are_read_in_bytes(tmp_path):
    """A ``Field:  N kB`` line of /proc is N x 1024 bytes; a missing field or file is None.

    Kills NumberReplacer in _proc_bytes (``* 1023``)."""
    f = tmp_path / "meminfo"
    f.write_text("MemTotal:       4096 kB\nMemAvailable:   2048 kB\n")
    assert runner._proc_bytes(str(f), "MemAvailable") == 2048 * 1024
    assert runner._proc_bytes(str(f), "SwapFree") is None
    assert runner._proc_bytes(str(tmp_path / "none"), "MemTotal") is None


def test_summary_times_are_rounded_to_a_tenth_of_a_millisecond():
    """summary.json's setup_s, jit_s and wall_s (set-up and loop) are rounded to 4 decimals.

    Kills NumberReplacer in make_summary (``round(jit_s, 3)``)."""
    p = build(load_config("fe-101", SHORT))
    model = SimpleNamespace(counts={}, section=p.derived.section)
    info = SimpleNamespace(status="complete", failure=None, steps=3, error=None)
    s = runner.make_summary(p, model, info, {}, [], setup_s=0.123456, wall_s=1.0, jit_s=0.654321)
    assert (s["setup_s"], s["jit_s"], s["wall_s"]) == (0.1235, 0.6543, 1.1235)


def test_a_checkpoint_without_its_state_is_refused_as_unreadable(tmp_path):
    """--resume of a checkpoint.h5 that lacks its state group (a foreign or truncated file: a KeyError when read)
    is refused naming the file as unreadable, not a traceback.

    Kills ExceptionReplacer in _to_continue (``KeyError`` replaced)."""
    import h5py

    from tlsph.io import checkpoint

    out = tmp_path / "r"
    out.mkdir()
    with h5py.File(out / "checkpoint.h5", "w") as f:  # its checksums right, so the decoder meets the gap
        f.attrs["format"] = checkpoint.FORMAT
        f.attrs["checksums"] = json.dumps(checkpoint.digests(f), sort_keys=True)
    with pytest.raises(KeyError):
        checkpoint.load(out / "checkpoint.h5")
    with pytest.raises(InputError) as e:
        runner.run("fe-101", SHORT, out=out, resume=True)
    assert e.value.key == "--resume" and "checkpoint.h5 is unreadable" in str(e.value)


def test_a_body_that_its_model_refuses_leaves_no_folder(tmp_path):
    """A body's model is built before its run folder is touched: a refusal of the model (the L panel at dp = 25 mm:
    a particle whose kernel correction is singular) leaves no folder behind.

    Kills ReplaceComparisonOperator_Is_IsNot in run (``model is not None and ...``: the model built after the
    folder was made)."""
    cfg = load_config("lpanel-sph-elastic", {"body.dp": 25.0})
    with pytest.raises(InputError) as e:
        runner.run(cfg, out=tmp_path / "run")
    assert e.value.key == "solver.h"
    assert not (tmp_path / "run").exists()
