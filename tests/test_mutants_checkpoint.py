"""Tests aimed at the mutants of src/tlsph/io/checkpoint.py that survived its tests (tests/test_checkpoint_checksum.py,
tests/test_checkpoint.py) in `scripts/mutate.py` (issue 29). Each test checks what a caller sees (the reason a
checkpoint is refused, what it reads back) and names the mutant it kills.

Equivalent, so not killed: ReplaceBinaryOperator_BitOr_BitAnd 0 in _damage (``-> str & None``): checkpoint.py has
``from __future__ import annotations``, so the annotation is a string that is never evaluated; only
``typing.get_type_hints`` would evaluate it, and neither tlsph nor its documentation calls it."""

from __future__ import annotations

import json
from types import SimpleNamespace

import h5py
import numpy as np
import pytest

from tlsph import __version__
from tlsph.io import checkpoint
from tlsph.time.integrate import State


def _ck(**meta) -> checkpoint.Checkpoint:
    base = {"config_hash": "h1", "tlsph_version": __version__, "commit": "c0ffee", "source_hash": "s0"}
    return checkpoint.Checkpoint({**base, **meta}, state=None, observers={})


def test_other_code_names_both_commits_and_sources(monkeypatch):
    """A checkpoint of other code is refused naming its commit and sources and this code's commit and sources.

    Kills ReplaceOrWithAnd in mismatch (``commit and 'unknown'``: this commit shown as 'unknown')."""
    monkeypatch.setattr(checkpoint, "git_commit", lambda: "abc1234")
    why = checkpoint.mismatch(_ck(), SimpleNamespace(config_hash="h1"))
    assert why is not None
    assert "commit c0ffee, sources s0" in why
    assert f"this is commit abc1234, sources {checkpoint.source_hash()}" in why
    # no commit on either side: both said to be unknown
    monkeypatch.setattr(checkpoint, "git_commit", lambda: None)
    why = checkpoint.mismatch(_ck(commit=""), SimpleNamespace(config_hash="h1"))
    assert "commit unknown, sources s0" in why and "this is commit unknown" in why
    # the same code (and the same physics and version): nothing to refuse
    monkeypatch.setattr(checkpoint, "git_commit", lambda: "abc1234")
    ok = _ck(commit="abc1234", source_hash=checkpoint.source_hash())
    assert checkpoint.mismatch(ok, SimpleNamespace(config_hash="h1")) is None


def _problem(times_c, report_c, t_c=2.0):
    return SimpleNamespace(t_c=t_c, output=SimpleNamespace(times_c=list(times_c), report_time_c=report_c))


def test_missing_outputs_reads_the_profiles_of_a_bar_and_the_history_of_a_body():
    """The output times before a checkpoint that it did not record: a bar's profiles say which were recorded (its
    history rows need not fall on them), a body's history (it has no profiles) records a row at each.

    Kills AddNot in missing_outputs (``if not "profiles" in ck.observers``)."""
    p = _problem([0.5, 1.0], 1.0)  # t_c = 2 s: output times at 1 s and 2 s
    state = SimpleNamespace(t=2.5)  # 1.25 t_c: both output times lie before it
    bar = checkpoint.Checkpoint({}, state, {"profiles": [(1.0, {}), (2.0, {})], "history": {"time": [0.1, 0.3]}})
    assert checkpoint.missing_outputs(bar, p) == []
    bar_short = checkpoint.Checkpoint({}, state, {"profiles": [(1.0, {})], "history": {"time": [2.0]}})
    assert checkpoint.missing_outputs(bar_short, p) == [1.0]
    body = checkpoint.Checkpoint({}, state, {"history": {"time": [0.2, 1.0, 2.0]}})
    assert checkpoint.missing_outputs(body, p) == []
    body_short = checkpoint.Checkpoint({}, state, {"history": {"time": [1.0]}})
    assert checkpoint.missing_outputs(body_short, p) == [1.0]
    # an output time after the checkpoint is not missing
    assert checkpoint.missing_outputs(body_short, _problem([0.5, 2.0], 2.0)) == []


def test_a_short_run_keeps_no_checkpoint_and_a_checkpointed_one_keeps_its_end(tmp_path):
    """A complete run that wrote no checkpoint on the way (a run under output.checkpoint_seconds, no
    checkpoint_steps) leaves none; one that wrote one keeps its end state, marked final.

    Kills NumberReplacer in Checkpointer.__init__ (``self.written = 1``: every complete run saved a final
    checkpoint)."""
    from tlsph import log
    from tlsph.driver import runner

    short = {"output.end_time": 0.15, "output.times": [0.15], "output.report_time": 0.15}
    old = log.set_level(log.QUIET)
    try:
        runner.run("fe-101", {**short, "output.checkpoint_seconds": 0}, out=tmp_path / "plain")
        runner.run("fe-101", {**short, "output.checkpoint_seconds": 0, "output.checkpoint_steps": 5},
                   out=tmp_path / "steps")
    finally:
        log.set_level(old)
    assert (tmp_path / "plain" / "summary.json").is_file()
    assert not (tmp_path / "plain" / checkpoint.NAME).exists()
    ck = checkpoint.load(tmp_path / "steps" / checkpoint.NAME)
    assert ck.meta["final"] and ck.damaged is None


def test_checkpointer_counts_what_it_wrote(tmp_path):
    """Checkpointer.written counts the checkpoints written: none before the first is due."""
    ob = checkpoint.Checkpointer(tmp_path / checkpoint.NAME, cfg=None, observers=[], steps=3)
    assert ob.written == 0
    ob.after_step(None, SimpleNamespace(step=1))
    assert ob.written == 0 and not (tmp_path / checkpoint.NAME).exists()


# -- a small checkpoint written by checkpoint.save, read back by checkpoint.load ----------------------------------


def _state(step: int = 0) -> State:
    z = np.zeros((2, 3))
    return State(u=z.copy(), v=np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]), x=z.copy(), f=np.zeros((1, 2, 3)),
                 t=1e-6 * step, dt_prev=1e-6, step=step, work=np.zeros(1), impulse=np.zeros(3),
                 material={"eps": np.zeros(2)}, v_half=z.copy(), f_next=np.zeros((1, 2, 3)))


_CFG = SimpleNamespace(hash="h1", as_dict=lambda: {"output": {"checkpoint_seconds": 0.5}})


def _written(tmp_path, monkeypatch):
    monkeypatch.setattr(checkpoint, "git_commit", lambda: "c0ffee")
    path = tmp_path / checkpoint.NAME
    checkpoint.save(path, _CFG, _state(7), [], wall_s=1.0)
    return path


def test_a_checkpoint_with_an_array_attribute_is_checked_by_its_values(tmp_path, monkeypatch):
    """An array attribute counts in the checksums by its values: a checkpoint sealed with one loads intact, and
    one whose array attribute changed afterwards is refused naming the dataset that carries it (no TypeError).

    Kills ReplaceBinaryOperator_Add_Sub 1 in _attr_bytes (``... + repr(v.shape).encode() - v.tobytes()``:
    bytes minus bytes, so a checkpoint with an array attribute is unreadable instead of checked)."""
    path = _written(tmp_path, monkeypatch)
    with h5py.File(path, "r+") as f:  # an array attribute, sealed as if written with the checkpoint
        f["state/v"].attrs["scale"] = np.array([1.0, 2.0])
        f.attrs[checkpoint.CHECKSUMS] = json.dumps(checkpoint.digests(f), sort_keys=True)
    ck = checkpoint.load(path)
    assert ck.damaged is None and ck.state.step == 7
    with h5py.File(path, "r+") as f:  # one value of it changed afterwards (the same dtype and shape)
        f["state/v"].attrs["scale"] = np.array([1.0, 2.5])
    ck = checkpoint.load(path)
    assert ck.damaged == "state/v changed after the checkpoint was written (the checksum written with it differs)"
    assert checkpoint.mismatch(ck, SimpleNamespace(config_hash="h1")) == ck.damaged


def test_checksums_that_are_not_json_are_refused_as_changed(tmp_path, monkeypatch):
    """A checkpoint whose root attribute ``checksums`` is not JSON (text or bytes) is refused saying its checksums
    are not the ones written with it, not with the JSON decoder's message.

    Kills ExceptionReplacer 0 in load (``except CosmicRayTestingException`` for ``except ValueError``: the
    JSONDecodeError or UnicodeDecodeError of json.loads escapes, "Expecting value: line 1 column 1 (char 0)")."""
    path = _written(tmp_path, monkeypatch)
    for bad in ("not json {", np.bytes_(b"\x80 not utf-8")):  # a JSONDecodeError, a UnicodeDecodeError
        with h5py.File(path, "r+") as f:
            f.attrs[checkpoint.CHECKSUMS] = bad
        with pytest.raises(ValueError, match=r"its root attribute checksums is not the digests written with it"):
            checkpoint.load(path)


def test_a_checkpoint_missing_a_dataset_is_refused_naming_it(tmp_path, monkeypatch):
    """A checkpoint from which a dataset of the state was deleted is refused naming that dataset as missing (what
    the checksums found), not with h5py's KeyError about the object it cannot open.

    Kills ExceptionReplacer 1 in load (``except (CosmicRayTestingException, ValueError, TypeError)``: the
    KeyError of the missing dataset escapes)."""
    path = _written(tmp_path, monkeypatch)
    with h5py.File(path, "r+") as f:
        del f["state/v"]
    with pytest.raises(ValueError) as e:
        checkpoint.load(path)
    assert type(e.value) is ValueError
    assert str(e.value) == "state/v is missing (it was written with the checkpoint)"


def test_checkpoints_every_checkpoint_seconds_of_wall_time(tmp_path, monkeypatch):
    """With output.checkpoint_seconds = 0.5 (under a second) and no checkpoint_steps, a checkpoint is written
    after the first step that ends 0.5 s of wall time after the last one (or the start), holding that step and
    its wall time, and not before; checkpoint_seconds = 0 writes none, however long the run.

    Kills NumberReplacer 26 in Checkpointer.after_step (``self.seconds > 1``: an interval under a second wrote
    no checkpoint)."""
    clock = [100.0]
    monkeypatch.setattr(checkpoint, "time", SimpleNamespace(perf_counter=lambda: clock[0]))
    monkeypatch.setattr(checkpoint, "git_commit", lambda: "c0ffee")
    path = tmp_path / checkpoint.NAME
    ob = checkpoint.Checkpointer(path, _CFG, [], steps=0, seconds=0.5, wall_before=2.0)
    last = None  # the step of the checkpoint in the file
    for step, now, due in [(1, 100.25, False), (2, 100.5, True), (3, 100.75, False), (4, 101.0, True)]:
        clock[0] = now
        ob.after_step(None, _state(step))
        if due:
            assert path.exists(), f"no checkpoint {now - 100.0} s after the start"
            ck = checkpoint.load(path)
            assert ck.state.step == step and ck.meta["wall_s"] == 2.0 + now - 100.0, (step, now)
            assert not ck.meta["final"] and ck.damaged is None
            last = step
        else:
            assert (checkpoint.load(path).state.step if path.exists() else None) == last, (step, now)
    assert ob.written == 2
    off = checkpoint.Checkpointer(tmp_path / "off.h5", _CFG, [], steps=0, seconds=0)
    clock[0] = 1e6
    off.after_step(None, _state(5))
    assert not (tmp_path / "off.h5").exists() and off.written == 0


def test_checkpointer_written_is_the_number_of_checkpoints_written(tmp_path, monkeypatch):
    """Checkpointer.written is the number of checkpoints it wrote: every output.checkpoint_steps = 2 steps over
    six steps, then the final one (each overwriting the last: the file holds the latest).

    Kills NumberReplacer 28 in Checkpointer.save (``self.written += 2``: each checkpoint counted twice)."""
    monkeypatch.setattr(checkpoint, "git_commit", lambda: "c0ffee")
    path = tmp_path / checkpoint.NAME
    ob = checkpoint.Checkpointer(path, _CFG, [], steps=2)
    for step in range(1, 7):
        ob.after_step(None, _state(step))
        assert ob.written == step // 2
        assert (checkpoint.load(path).state.step if path.exists() else None) == (step // 2 * 2 or None)
    ob.save(_state(6), final=True)
    assert ob.written == 4 and checkpoint.load(path).meta["final"]


def test_source_hash_covers_the_package_and_nothing_beside_it(tmp_path, monkeypatch):
    """The source hash changes when a Python file of the tlsph package changes (committed or not) and not when a
    Python file beside the package (another package of the same site-packages or src/ folder) changes.

    Kills NumberReplacer 2 in source_hash (``Path(__file__).resolve().parents[2]``: it hashed the folder that holds
    the package, so editing or installing any module beside tlsph refused every checkpoint as other code)."""
    site = tmp_path / "site"
    (site / "tlsph" / "io").mkdir(parents=True)
    (site / "tlsph" / "__init__.py").write_text("")
    (site / "tlsph" / "io" / "__init__.py").write_text("")
    (site / "tlsph" / "io" / "checkpoint.py").write_text("# the module\n")
    (site / "tlsph" / "mech.py").write_text("E = 1.0\n")
    (site / "beside.py").write_text("x = 1\n")
    monkeypatch.setattr(checkpoint, "__file__", str(site / "tlsph" / "io" / "checkpoint.py"))

    def fresh() -> str:
        monkeypatch.setattr(checkpoint, "_SOURCE_HASH", None)  # (the hash is computed once per process)
        return checkpoint.source_hash()

    h0 = fresh()
    assert len(h0) == 16
    (site / "beside.py").write_text("x = 2\n")
    (site / "other_pkg").mkdir()
    (site / "other_pkg" / "__init__.py").write_text("y = 3\n")
    assert fresh() == h0
    (site / "tlsph" / "mech.py").write_text("E = 2.0\n")
    h1 = fresh()
    assert h1 != h0
    (site / "tlsph" / "io" / "new.py").write_text("")
    assert fresh() not in (h0, h1)
