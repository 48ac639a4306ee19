"""Tests aimed at the mutants of src/tlsph/driver/runner.py that survived its tests (tests/test_no_overwrite.py,
tests/test_derive_once.py, tests/test_methods.py) in `scripts/mutate.py` (issue 29). Each test checks what a user
of the runner sees (a summary, a refusal and its message, a folder's reuse, the memory estimate) and names the
mutants it kills."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import time
import tracemalloc
from types import SimpleNamespace

import numba
import numpy as np
import pytest
from numba.core import event as numba_event

from tlsph import log
from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.errors import InputError, Interrupted
from tlsph.io import checkpoint
from tlsph.plan.cases import case_data
from tlsph.problem.build import build
from tlsph.problem.observers import BAND_COLUMNS, BAND_UNITS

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


# -- the second sample of survivors (issue 29) ------------------------------------------------------------------------

COMPILE = (0.4, 0.1)  # [s] in the outer and in the nested acquisition of numba's compiler lock


def _compiling_body_model(real):
    """body_model as a first run of a process sees it: numba's compiler lock held while the model is built (0.5 s
    in all, 0.1 s of it nested, as a kernel compiling the functions it calls)."""
    def slow(*a, **k):
        with numba_event.trigger_event("numba:compiler_lock"):
            time.sleep(COMPILE[0])
            with numba_event.trigger_event("numba:compiler_lock"):
                time.sleep(COMPILE[1])
        return real(*a, **k)
    return slow


def _small_panel() -> dict:
    """The elastic L panel at dp = 10 mm (about 2000 particles) over 0.2 ms, with a line probe listed before a
    point probe and the load curve (the summary holds every probe's last value but the line's)."""
    d = case_data("lpanel-sph-elastic")
    d["body"]["dp"] = 10.0
    d["output"] = {"times": [1e-4, 2e-4], "report_time": 2e-4, "end_time": 2e-4, "history_stride": 5}
    d["probe"].insert(2, {"name": "edge", "kind": "line", "start": [0.0, 250.0], "end": [250.0, 250.0],
                          "field": "uy", "points": 11})
    d["probe"].append({"name": "corner", "kind": "point", "point": [250.0, 250.0]})
    return d


@pytest.fixture(scope="module")
def body_run(tmp_path_factory):
    """A short run of a body whose model build spends 0.5 s in numba's compiler lock; (Result, config dict,
    folder, the seconds run() took)."""
    old = log.set_level(log.QUIET)
    try:
        out = tmp_path_factory.mktemp("body") / "run"
        d = _small_panel()
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(runner, "body_model", _compiling_body_model(runner.body_model))
            t0 = time.perf_counter()
            res = runner.run(d, out=out)
            elapsed = time.perf_counter() - t0
        return res, d, out, elapsed
    finally:
        log.set_level(old)


def test_compile_time_of_a_body_model_is_in_jit_s_and_not_in_the_wall_time(body_run):
    """The seconds a body's model build spends in numba's compiler (nested acquisitions of its lock timed once,
    from the outermost) are in jit_s, and wall_s (set-up and time stepping without compilation) and jit_s are
    disjoint parts of the time run() took.

    Kills ReplaceBinaryOperator_Sub_Add 9 in run (``... - t0 + jit_model.seconds``: the compile time counted
    three times), ReplaceComparisonOperator_Eq_NotEq 5 and AddNot 29 in _JitTimer.on_start (``self._depth != 0``,
    ``not self._depth == 0``: the outermost acquisition's start not taken, so the nested one's or perf_counter's
    origin is timed)."""
    res, _, _, elapsed = body_run
    s = res.summary
    assert s["status"] == "complete"
    assert sum(COMPILE) <= s["jit_s"] <= elapsed
    assert 0 <= s["setup_s"] <= s["wall_s"]
    assert s["wall_s"] + s["jit_s"] <= elapsed + 1e-3  # (4-decimal rounding)


def test_a_body_summary_holds_every_probe_after_a_line_and_each_last_value(body_run):
    """A body's summary has probe_<name> for every probe but the lines, listed after a line too, each the last
    value of the series result.h5 records (a point probe: its last row; a load curve: its last displacement and
    force), so the folder is complete and reused.

    Kills ReplaceContinueWithBreak 0 in body_summary (``break`` at the line probe: the probes after it left out)
    and ReplaceUnaryOperator_USub_UAdd 5 in body_summary (``pr["value"][+1]``: the second row, not the last)."""
    res, d, out, _ = body_run
    s, pr = res.summary, res.probes
    assert len(pr["corner"]["value"]) > 2 and "probe_edge" not in s
    assert s["probe_corner"] == [float(x) for x in pr["corner"]["value"][-1]]
    assert s["probe_corner"] != [float(x) for x in pr["corner"]["value"][1]]
    assert s["probe_load"] == [float(pr["load"]["displacement"][-1]), float(pr["load"]["force"][-1])]
    assert s["probe_strip_force"] == [float(x) for x in pr["strip_force"]["value"][-1]]
    assert runner.is_complete(out, load_config(d))


def _guard_ratio(h: dict, floor: float) -> float:
    """The largest |balance error| / max(the largest |external work| so far, floor) over the rows of a history:
    what the guard of :class:`tlsph.problem.observers.History` compares with solver.energy_tolerance."""
    w = np.maximum.accumulate(np.abs(h["external_work"]))
    return float(np.max(np.abs(h["balance_error"]) / np.maximum(w, floor)))


def test_the_bar_guard_judges_the_first_steps_against_half_m_v_squared(sph_run, tmp_path):
    """The history's energy floor is the kinetic energy of the whole bar at the end speed, 1/2 M v^2: a run of a
    tolerance twice the largest ratio its history has against max(external work, floor) completes (and the same
    history against the work alone exceeds that tolerance: the floor is what lets the first steps pass).

    Kills ReplaceBinaryOperator_Mul_Div 1 in _bar_observers (``/ v ** 2``: a floor of ~1e-17 mJ)."""
    res, cfg, _ = sph_run
    p = build(cfg)
    floor = 0.5 * float(np.sum(runner.model_for(cfg).mass)) * p.load.velocity ** 2 / p.derived.section
    tol = 2 * _guard_ratio(res.history, floor)
    assert _guard_ratio(res.history, 1e-30) > tol
    again = runner.run(load_config(cfg.as_dict(), {"solver.energy_tolerance": tol}), out=tmp_path / "r")
    assert again.summary["status"] == "complete" and again.summary["steps"] == res.summary["steps"]


def test_the_body_guard_judges_the_first_steps_against_half_m_v_squared(body_run, tmp_path):
    """A body's energy floor is the kinetic energy of the body at the fastest prescribed speed (the strip's
    smooth ramp: 2 U / T), 1/2 m v^2 (totals, as the history's energies): a run of a tolerance twice the largest
    ratio its history has against max(external work, floor) completes (against the work alone its history
    exceeds that tolerance).

    Kills ReplaceBinaryOperator_Mul_Div 3 in _body_observers (``/ v ** 2``: the floor 1/v^4 = 1/160000 of it)."""
    res, d, _, _ = body_run
    cfg = load_config(d)
    p = build(cfg)
    v = max(c.speed() for c in p.body.conditions)
    assert v == pytest.approx(2 * 0.1 / 1e-2)
    model = runner.model_for(cfg)
    floor = 0.5 * float(np.sum(model.mass)) * v ** 2 / model.section  # (section: 1 / thickness)
    tol = 2 * _guard_ratio(res.history, floor)
    assert _guard_ratio(res.history, 1e-30) > tol
    again = runner.run(load_config(d, {"solver.energy_tolerance": tol}), out=tmp_path / "r")
    assert again.summary["status"] == "complete" and again.summary["steps"] == res.summary["steps"]


def test_a_failed_run_counts_the_step_it_failed_at_in_the_units_of_its_history():
    """energy_error of a failed run includes the step it failed at, which the history does not record, in the
    history's units: the model's energies of a 2D body (per unit thickness) divided by its section 1 / thickness.

    Kills ReplaceBinaryOperator_Div_Mul 11 in make_summary (``fail["balance_error"] * section``)."""
    p = build(load_config("fe-101", SHORT))
    section = 0.01  # a body 100 mm thick
    model = SimpleNamespace(counts={}, section=section)
    fail = {"external_work": 0.011, "balance_error": 2e-4}  # per unit thickness, as the guard saw them
    info = SimpleNamespace(status="failed", failure=fail, steps=7, error="energy balance")
    h = {"external_work": np.array([0.0, 0.5, 1.0]), "balance_error": np.array([0.0, 1e-4, 1e-3])}
    s = runner.make_summary(p, model, info, h, [], setup_s=0.0, wall_s=0.0)
    want = max(1e-3, 2e-4 / section) / max(1.0, 0.011 / section)
    assert s["energy_error"] == pytest.approx(want, rel=1e-12)


@pytest.fixture(scope="module")
def fe_checkpointed(tmp_path_factory):
    """A short FE bar run that wrote checkpoints (every 5 steps): its folder holds the end state's checkpoint."""
    old = log.set_level(log.QUIET)
    try:
        out = tmp_path_factory.mktemp("fe") / "run"
        res = runner.run("fe-101", {**SHORT, "output.checkpoint_seconds": 0, "output.checkpoint_steps": 5}, out=out)
        return res, out
    finally:
        log.set_level(old)


def test_resume_past_the_end_time_names_the_checkpoint_time_in_l_over_c(fe_checkpointed):
    """--resume of a checkpoint at t = 0.3 L/c_e with output.end_time = 0.15 is refused naming the checkpoint's
    time in L/c_e.

    Kills ReplaceBinaryOperator_Div_Mul 19 in _to_continue (``ck.state.t * t_c``: the time in s * s)."""
    _, out = fe_checkpointed
    with pytest.raises(InputError) as e:
        runner.run("fe-101", {"output.end_time": 0.15, "output.times": [0.15], "output.report_time": 0.15}, out=out,
                   resume=True)
    assert "it is at t = 0.3 L/c_e, after output.end_time = 0.15" in str(e.value), str(e.value)


def test_a_checkpoint_that_records_no_wall_time_adds_none(fe_checkpointed):
    """A checkpoint whose attributes lack wall_s (the wall time spent before it) continues with none spent before:
    the summary's wall_s is at least its set-up time.

    Kills NumberReplacer 9 in start (``meta.get("wall_s", -1)``: a second taken off the run's wall time)."""
    _, out = fe_checkpointed
    ck = checkpoint.load(out / checkpoint.NAME)
    ck.meta.pop("wall_s")
    res, _ = runner.simulate(load_config("fe-101", SHORT), resume_from=ck)
    assert res.summary["status"] == "complete"
    assert res.summary["wall_s"] >= res.summary["setup_s"] >= 0


def test_result_of_counts_no_compile_time_unless_given(fe_checkpointed):
    """result_of takes the times as make_summary does: jit_s, when not given, is 0 (a process that has its
    kernels).

    Kills NumberReplacer 122 in result_of (``jit_s: float = 1.0``)."""
    _, out = fe_checkpointed
    _, sim = runner.simulate(load_config("fe-101", SHORT), resume_from=checkpoint.load(out / checkpoint.NAME))
    s = runner.result_of(load_config("fe-101", SHORT), sim, sim.info, 0.25, 0.5).summary
    assert (s["setup_s"], s["jit_s"], s["wall_s"]) == (0.25, 0.0, 0.75)


def test_the_nonlocal_weights_estimate_counts_the_entries_the_model_builds():
    """The memory estimate of an FE bar with nonlocal damage holds as many weight entries as the model builds:
    entry_count of the support radius over the element size, at least the entries made and at most 2 n more (the
    bell's exclusive edge).

    Kills ReplaceBinaryOperator_Div_Mul 0 in memory_needs (``radius * d.dp``: the reach in mm^2, about 4 times
    the entries at dx = 1.98 mm)."""
    cfg = load_config("fe-101", {**SHORT, "solver.regularisation": "nonlocal", "material.nonlocal_length": 4.0})
    b, what = runner.memory_needs(cfg)["nonlocal weights"]
    entries = b // runner.FEModel.NONLOCAL_BYTES_PER_ENTRY
    model = runner.model_for(cfg)
    made, n = len(model.weights.data), cfg.geometry.n_x
    assert made <= entries <= made + 2 * n, (made, entries)
    assert f"{model.nonlocal_.radius / model.dx:.1f} elements" in what


CHECKPOINTED = {  # case and settings of a model whose checkpoint is sized
    "sph-bar": ("sph-1d-101", {**SHORT, "geometry.n_x": 4001}),
    "fe-bar": ("fe-101", {**SHORT, "geometry.n_x": 4001}),
    "fe-tri3": ("lpanel-fe-elastic", {"material.model": "elastic",
                                      "body.parameters": {"size": 20.0, "quads": False}}),  # two cells a node
    "fe-tet4": ("bar3d-fe-hex8", {"material.model": "elastic", "body.parameters": {
        "length": 200.0, "width": 20.0, "height": 20.0, "nx": 41.0, "ny": 5.0, "nz": 5.0, "hexes": False,
        "centred": True}}),  # about six tetrahedra a node
}


@pytest.mark.parametrize("name", list(CHECKPOINTED))
def test_the_checkpoint_estimate_covers_what_writing_the_state_allocates(tmp_path, name):
    """memory_needs' checkpoint part (the state, copied while it is written) covers what checkpoint.save
    allocates to write the state (tracemalloc's peak: about 1.6 times the state of an SPH bar, 1.7 of an FE one).
    An FE body's estimate was 800 B a node against a peak of 1466 B on triangles and 3192 B on tetrahedra (the
    material's arrays at every cell), before state_bytes(dimension).

    Kills ReplaceBinaryOperator_Mul_Div 15 in memory_needs (``2 / STATE_BYTES * n``: a few bytes) and
    NumberReplacer 43 in memory_needs (``1 * STATE_BYTES``: one state, less than writing it allocates)."""
    spec, over = CHECKPOINTED[name]
    cfg = load_config(spec, over)
    p = build(cfg)
    sim = runner.start(cfg, problem=p)
    path = tmp_path / f"{name}.h5"
    checkpoint.save(path, cfg, sim.state, [], 0.0)  # (the source hash and h5py's first allocations)
    tracemalloc.start()
    try:
        checkpoint.save(path, cfg, sim.state, [], 0.0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    est = runner.memory_needs(cfg, p.derived)["checkpoint"][0]
    if cfg.is_bar:  # the state is most of what is written (a body's tiny mesh: h5py's own allocations weigh)
        assert peak > 0.5 * sim.model.n * runner.kind_of(cfg).models[cfg.solver.method].STATE_BYTES
    assert est >= peak, (name, est, peak)


def test_only_a_bar_of_several_dimensions_names_geometry_n_t_as_its_size():
    """The parts of a bar's estimate that the runner sizes (the checkpoint's copy of the state, the particle
    snapshots) name geometry.n_x as what sizes them in 1D, geometry.n_x and geometry.n_t in 2D (the keys a memory
    refusal tells the user to reduce).

    Kills AddNot 11 in memory_needs (``if not g.dimension > 1``: the two swapped)."""
    one = runner.memory_needs(load_config("sph-1d-101"))
    two = runner.memory_needs(load_config("sph-2d-101"))
    assert one["checkpoint"][1].endswith(": geometry.n_x"), one["checkpoint"][1]
    for part in ("checkpoint", "particle snapshots"):
        assert two[part][1].endswith(" geometry.n_x, geometry.n_t"), two[part][1]


def test_the_first_compilation_of_a_process_is_announced_once(monkeypatch, capsys):
    """The first real numba compilation of a process says COMPILING on stderr, once; its seconds are timed.

    Kills AddNot 28 in _Announce.on_start (``if not not _Announce.said``: never said)."""
    monkeypatch.setattr(runner._Announce, "said", False)  # a fresh process
    log.set_level(log.NORMAL)
    capsys.readouterr()
    for k in (1, 2):
        t0 = time.perf_counter()
        with runner.compiling() as timer:
            assert numba.njit(lambda x: x + k)(1) == 1 + k  # a new function: compiled here
        assert 0 < timer.seconds <= time.perf_counter() - t0
    assert capsys.readouterr().err.count(runner.COMPILING) == 1


def test_nested_acquisitions_of_the_compiler_lock_are_timed_once_from_the_outermost():
    """compiling()'s timer counts the seconds numba holds its compiler lock: a nested acquisition (a kernel
    compiling the functions it calls) once, from the outermost's start to its end.

    Kills ReplaceComparisonOperator_Eq_NotEq 5 and AddNot 29 in _JitTimer.on_start (``self._depth != 0``, ``not
    self._depth == 0``: the nested acquisition's start taken for the outermost's)."""
    t0 = time.perf_counter()
    with runner.compiling() as timer:
        for _ in range(2):
            with numba_event.trigger_event("numba:compiler_lock"):
                time.sleep(0.1)
                with numba_event.trigger_event("numba:compiler_lock"):
                    time.sleep(0.02)
    assert 0.24 <= timer.seconds <= time.perf_counter() - t0


def test_threads_without_a_config_or_for_a_large_problem_keep_the_thread_count():
    """threads(None) without a config keeps numba's thread count (nothing to size), and so does a problem above
    SERIAL_BELOW_PAIRS; a small one runs on one thread.

    Kills ReplaceAndWithOr 15 in threads (``cfg is not None or ...``: work_size(None) raises; every problem
    serial)."""
    from tlsph import _numba

    assert _numba.requested_threads() is None
    old = numba.get_num_threads()
    with runner.threads(None):
        assert numba.get_num_threads() == old
    big = load_config("sph-2d-101", BIG)
    assert runner.work_size(big) >= runner.SERIAL_BELOW_PAIRS
    with runner.threads(None, big):
        assert numba.get_num_threads() == old
    with runner.threads(None, load_config("sph-1d-101")):
        assert numba.get_num_threads() == 1
    assert numba.get_num_threads() == old


def test_an_address_space_limit_is_all_available_when_its_use_cannot_be_read(monkeypatch):
    """With an address-space limit (ulimit -v) and no /proc to read (no MemAvailable, no VmSize), the whole limit
    is available: a problem that needs MEMORY_MARGIN of it runs, and a limit one byte smaller refuses it.

    Kills NumberReplacer 96 in _available_memory (``VmSize ... or 1``: a byte in use that nobody measured)."""
    import resource

    cfg = load_config("sph-1d-101")
    need = _need(cfg)
    soft = math.ceil(need / runner.MEMORY_MARGIN)
    while runner.MEMORY_MARGIN * soft < need:
        soft += 1
    while runner.MEMORY_MARGIN * (soft - 1) >= need:
        soft -= 1
    monkeypatch.setattr(runner, "_proc_bytes", lambda path, field: None)
    limit = [soft]
    monkeypatch.setattr(runner.resource, "getrlimit",
                        lambda which: (limit[0], resource.RLIM_INFINITY) if which == resource.RLIMIT_AS else (-1, -1))
    runner.check_memory(cfg)  # fits
    limit[0] = soft - 1
    with pytest.raises(InputError) as e:
        runner.check_memory(cfg)
    assert e.value.key == "geometry.n_x"


def test_a_band_width_probe_summary_is_its_last_output_times_width():
    """A band_width probe's summary value is width_half at the last output time of its series.

    Kills NumberReplacer 132 in body_summary (``w[- 2]``: the output time before)."""
    p = build(load_config("plate-hole-sph-elastic"))
    times = np.array([1e-3, 1.5e-3, 2e-3])
    cols = {k: (np.array([1.0, 2.0, 3.0]) * (j + 1), BAND_UNITS[k]) for j, k in enumerate(BAND_COLUMNS)}
    probes = {"band": {"kind": "band_width", "time": times, "columns": cols, "region": "", "point": []}}
    s = runner.body_summary(p, SimpleNamespace(n=5), {}, probes)
    assert s["probe_band"] == float(cols["width_half"][0][-1]) == 3.0


def test_a_lock_file_that_is_a_symlink_is_refused_and_its_target_kept(tmp_path):
    """A run folder whose .lock is a symlink (to a file of the user's) is refused naming the link, and the file it
    points to is left as it was (the run's pid is not written through the link).

    Kills ReplaceBinaryOperator_BitOr_BitAnd 32 in folder_lock (``os.O_NOFOLLOW & os.O_NONBLOCK``, which is 0: the
    link followed)."""
    out = tmp_path / "r"
    out.mkdir()
    precious = tmp_path / "notes.txt"
    precious.write_text("keep me\n")
    (out / ".lock").symlink_to(precious)
    with pytest.raises(InputError) as e:
        runner.run("sph-1d-101", SHORT, out=out)
    assert e.value.key == "--out" and "its lock file .lock is a symlink" in str(e.value)
    assert precious.read_text() == "keep me\n" and not (out / "summary.json").exists()


# -- the third sample of survivors (issue 29) -------------------------------------------------------------------------
# Not killed here, equivalent: BitOr_BitAnd 14, 28, 35 (``X & None`` in the annotations of simulate, run_cached and
# _to_continue: strings under ``from __future__ import annotations``, never evaluated), NumberReplacer 14 in
# _body_observers (``default=1.0``: a body has a condition per [[bc]], and the config refuses a body without one).


def test_the_particle_snapshot_estimate_covers_the_frames_held_and_writing_them():
    """memory_needs' particle snapshots (a 2D bar with output.vtk) cover the frames a run holds at its output times
    and what writing them to particles.vtkhdf allocates besides (tracemalloc's peak: about 1.3 times the frames).

    Kills ReplaceBinaryOperator_Mul_Div 12 in memory_needs (``held / n_particles``: a few bytes) and Mul_Div 14
    (``SNAPSHOT_BYTES / DATA_COPIES``: a sixteenth, about the frames alone)."""
    import tempfile
    from pathlib import Path

    from tlsph.io import vtk

    cfg = load_config("sph-2d-101", SHORT)
    res, sim = runner.simulate(cfg)
    assert len(res.snapshots) == len(cfg.output.times)
    held = sum(a.nbytes for _, f in res.snapshots for a in f.values())
    with tempfile.TemporaryDirectory() as tmp:
        vtk.write_vtkhdf(Path(tmp) / "first.vtkhdf", res.snapshots, sim.problem)  # (h5py's first allocations)
        tracemalloc.start()
        try:
            vtk.write_vtkhdf(Path(tmp) / "particles.vtkhdf", res.snapshots, sim.problem)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    est, what = runner.memory_needs(cfg, sim.problem.derived)["particle snapshots"]
    assert what.startswith(f"{len(cfg.output.times)} output times of {sim.model.n} particles")
    assert est >= held + peak, (est, held, peak)


FE_BODY = {"output.times": [1e-5, 2e-5], "output.report_time": 2e-5, "output.end_time": 2e-5,
           "body.parameters": {"width": 200.0, "length": 600.0, "diameter": 20.0, "size": 20.0, "hole_size": 0.5}}


def test_an_fe_body_result_opens_its_mesh_frames(tmp_path):
    """An FE body's run (output.vtk) writes mesh.vtkhdf and its Result opens it: a frame per output time, on the
    model's nodes, the last at the end time; the folder is complete.

    Kills ReplaceBinaryOperator_Div_Mul 26 in run (``out_dir * "mesh.vtkhdf"``: a TypeError once the frames are
    written, no summary.json)."""
    cfg = load_config("plate-hole-fe-elastic", FE_BODY)
    assert cfg.output.vtk
    out = tmp_path / "r"
    res = runner.run(cfg, out=out)
    assert res.summary["status"] == "complete"
    assert res.mesh is not None and res.mesh.path == out / "mesh.vtkhdf"
    assert len(res.mesh) == 2 and res.mesh.points.shape == (res.summary["n_particles"], 3)
    t, fields = res.mesh[-1]
    assert t == pytest.approx(2e-5) and fields["u"].shape == res.mesh.points.shape
    assert runner.is_complete(out, cfg)


def test_a_folder_of_other_output_settings_is_not_reused_but_other_checkpoint_intervals_are(sph_run):
    """A complete folder is not reused by a config of the same physics whose [output] settings differ (another
    output.history_stride: the folder holds other rows), and is reused when only the checkpoint intervals differ.

    Kills ReplaceComparisonOperator_Is_IsNot 7 in _recorded (``output is not None``: every [output] None, so any
    settings reused)."""
    _, cfg, out = sph_run
    other = load_config(cfg.as_dict(), {"output.history_stride": cfg.output.history_stride + 6})
    assert other.hash == cfg.hash
    assert runner.reuse_problem(out, other) == "its [output] settings differ from the config's"
    assert runner.reuse_problem(out, load_config(cfg.as_dict(), {"output.checkpoint_steps": 7})) is None


def test_the_memory_refusal_of_a_body_names_its_mesh_parameters_or_its_file(monkeypatch):
    """A meshed body's memory refusal names what sizes it: a shape's body.parameters (with their value), a mesh
    body's body.file.

    Kills AddNot 19 in size_key (``if not b.kind == "mesh"``: body.file named for a shape, None its value)."""
    cfg = load_config("plate-hole-fe-elastic")
    monkeypatch.setattr(runner, "_available_memory", lambda: 1000)
    with pytest.raises(InputError) as e:
        runner.check_memory(cfg)
    assert e.value.key == "body.parameters" and e.value.value == cfg.body.parameters
    d = case_data("plate-hole-fe-elastic")
    d["body"] = {k: v for k, v in d["body"].items() if k not in ("shape", "parameters")} | {"kind": "mesh",
                                                                                             "file": "plate.msh"}
    assert runner.size_key(load_config(d)) == ("body.file", "plate.msh")


def test_a_folder_without_a_readable_summary_says_which(tmp_path):
    """reuse_problem of a folder without summary.json says so; of one whose summary.json is not JSON, that it is
    unreadable.

    Kills AddNot 54 in reuse_problem (``if not (out / "summary.json").exists()``: the two swapped)."""
    cfg = load_config("sph-1d-101")
    assert runner.reuse_problem(tmp_path, cfg) == "no summary.json"
    (tmp_path / "summary.json").write_text("{not json")
    assert runner.reuse_problem(tmp_path, cfg) == "summary.json is unreadable"


def test_resume_from_a_checkpoint_of_another_size_names_both_counts(fe_checkpointed):
    """Continuing a checkpoint of another number of points (of fe-101's 102 nodes, by a model of 52) is refused on
    --resume naming the checkpoint's count and the model's.

    Kills NumberReplacer 7 in start (``np.shape(u)[-1]``: the checkpoint said to hold 3 points)."""
    _, out = fe_checkpointed
    ck = checkpoint.load(out / checkpoint.NAME)
    with pytest.raises(InputError) as e:
        runner.start(load_config("fe-101", {**SHORT, "geometry.n_x": 51}), resume_from=ck)
    assert e.value.key == "--resume"
    assert "the checkpoint holds a state of 102 points, not this model's 52" in str(e.value), str(e.value)


def test_an_address_space_limit_of_zero_leaves_nothing_available(monkeypatch):
    """A soft address-space limit of 0 bytes (``setrlimit(RLIMIT_AS, 0)``) is a limit, not 'none': nothing is
    available below it, whatever MemAvailable says, and every problem is refused.

    Kills NumberReplacer 92 in _available_memory (``soft < 1``: a limit of 0 taken for none, MemAvailable used)."""
    import resource

    monkeypatch.setattr(runner, "_proc_bytes", lambda path, field: 2**40 if field == "MemAvailable" else None)
    monkeypatch.setattr(runner.resource, "getrlimit",
                        lambda which: (0, resource.RLIM_INFINITY) if which == resource.RLIMIT_AS else (-1, -1))
    assert runner._available_memory() == 0
    with pytest.raises(InputError) as e:
        runner.check_memory(load_config("sph-1d-101"))
    assert e.value.key == "geometry.n_x" and "but 0.0 GiB are available" in str(e.value)


def test_simulate_without_a_model_built_before_counts_only_its_own_compile_time(fe_checkpointed):
    """simulate() without ``built`` (no model built before it) reports in jit_s the seconds it spent in numba's
    compiler lock, as a timer around it measures them, and none below zero.

    Kills NumberReplacer 115 in simulate (``built = (0.0, -1.0)``: a second taken off jit_s)."""
    with runner.compiling() as outer:
        res, _ = runner.simulate(load_config("fe-101", SHORT))
    s = res.summary
    assert s["status"] == "complete" and s["jit_s"] >= 0
    assert s["jit_s"] == pytest.approx(outer.seconds, abs=1e-3)
