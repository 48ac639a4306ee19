"""Tests aimed at the mutants of src/tlsph/io/checkpoint.py that survived its tests (tests/test_checkpoint_checksum.py,
tests/test_checkpoint.py) in `scripts/mutate.py` (issue 29). Each test checks what a caller sees (the reason a
checkpoint is refused, what it reads back) and names the mutant it kills."""

from __future__ import annotations

from types import SimpleNamespace

from tlsph import __version__
from tlsph.io import checkpoint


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
