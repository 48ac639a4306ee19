"""Tests aimed at the mutants of src/tlsph/driver/study.py that survived its tests (tests/test_study.py,
tests/test_study_writes.py) in `scripts/mutate.py` (issue 29). Each test checks what a caller of run_specs sees
(its progress events and lines, its manifest) and names the mutant it kills."""

from __future__ import annotations

from tlsph.driver.study import RunSpec, run_specs

SHORT = {"output.end_time": 0.15, "output.times": [0.15], "output.report_time": 0.15}


def test_the_eta_is_known_once_a_run_has_finished(tmp_path):
    """The progress callback gets no ETA before any run has finished, and one (>= 0 s) after the first run that ran
    (not reused) ends: the rate of the work done so far.

    Kills AddNot in _Tracker.end (``if not not entry.reused``: only reused runs counted as work done, so the ETA
    stayed unknown)."""
    events = []
    specs = [RunSpec("fe-101", SHORT, tmp_path / "a"), RunSpec("fe-101", SHORT, tmp_path / "b")]
    m = run_specs(specs, serial=True, progress=events.append)
    assert [e.status for e in m] == ["complete", "complete"] and not any(e.reused for e in m)
    seq = [(ev.kind, ev.label) for ev in events]
    assert seq == [("start", "a"), ("end", "a"), ("start", "b"), ("end", "b")]
    assert events[0].eta_s is None  # nothing done yet
    assert events[1].eta_s is not None and events[1].eta_s >= 0.0
    assert events[2].eta_s is not None  # b is running: about half of its work is left
    assert events[3].eta_s == 0.0 and events[3].counts == {"total": 2, "done": 2, "running": 0, "failed": 0,
                                                          "left": 0}


def test_a_study_that_ends_says_so_without_interrupted(tmp_path, capsys):
    """The last progress line of a study that ran to its end counts its runs and does not say interrupted.

    Kills AddNot in _Tracker.finish (``if not interrupted``: every finished study said "(interrupted)")."""
    m = run_specs([RunSpec("fe-101", SHORT, tmp_path / "a")], serial=True, progress=True, name="mystudy")
    assert m.complete
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("mystudy: ")]
    assert lines[-1].startswith("mystudy: 1 runs: 1 complete (0 reused) in ") and lines[-1].endswith(" s"), lines
    assert not any("interrupted" in x for x in lines)


def _screen(text: str) -> list[str]:
    """What a terminal shows after ``text``: lines, carriage returns, cursor up (ESC[nA) and erase line (ESC[2K);
    other escape sequences (colours, the cursor's visibility) are dropped."""
    import re

    screen, row, col = [""], 0, 0
    for tok in re.findall(r"\x1b\[[0-9;?]*[A-Za-z]|\r|\n|[^\x1b\r\n]+", text):
        if tok == "\n":
            row, col = row + 1, 0
            if row == len(screen):
                screen.append("")
        elif tok == "\r":
            col = 0
        elif tok.startswith("\x1b["):
            if tok.endswith("A"):
                row = max(0, row - int(tok[2:-1] or 1))
            elif tok == "\x1b[2K":
                screen[row] = ""
        else:
            line = screen[row].ljust(col)
            screen[row] = line[:col] + tok + line[col + len(tok):]
            col += len(tok)
    return [x for x in screen if x.strip()]


def test_on_a_terminal_the_live_line_goes_when_the_study_ends(tmp_path, monkeypatch):
    """On a terminal the study draws a live progress line; when it ends the line is gone, and the screen holds
    the head line and the summary line.

    Kills ReplaceTrueWithFalse in _Tracker.begin (``transient=False``: the last live line left on the screen)."""
    import io
    import sys

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    monkeypatch.setenv("TERM", "xterm")
    m = run_specs([RunSpec("fe-101", SHORT, tmp_path / "a")], serial=True, progress=True, name="live")
    assert m.complete
    shown = _screen(term.getvalue())
    assert "ETA" in term.getvalue()  # the live line was drawn
    assert [x for x in shown if x.startswith("live:")] == [shown[0], shown[-1]], shown
    assert shown[0].startswith("live: 1 runs, 0 reused, 1 to run") and shown[-1].startswith("live: 1 runs: 1 complete")


def test_a_run_refused_where_it_runs_is_failed_not_reused(tmp_path, monkeypatch):
    """A run that its runner refuses (here: the memory check, with almost no memory available) is recorded failed
    with the refusal, not reused, and the study goes on.

    Kills ReplaceFalseWithTrue in execute (``reused=True`` on an InputError)."""
    from tlsph.driver import runner

    monkeypatch.setattr(runner, "_available_memory", lambda: 1000)
    events = []
    m = run_specs([RunSpec("fe-101", SHORT, tmp_path / "a")], serial=True, progress=events.append)
    (e,) = m
    assert e.status == "failed" and not e.reused and "geometry.n_x" in e.error and "GiB are available" in e.error
    assert m.counts()["failed"] == 1 and m.counts()["reused"] == 0
    assert not events[-1].entry.reused


def test_counts_count_a_status_of_another_version_too():
    """Manifest.counts() counts every status, one it does not know (a manifest of another tlsph read back)
    included.

    Kills NumberReplacer in Manifest.counts (``out.get(e.status, -1) + 1``)."""
    from tlsph.driver.study import Entry, Manifest

    def entry(status):
        return Entry(folder="f", label="l", spec="s", overrides={}, params={}, config_hash=None,
                     tlsph_version="0", status=status)

    c = Manifest([entry("complete"), entry("paused"), entry("paused")]).counts()
    assert c["complete"] == 1 and c["paused"] == 2 and c["failed"] == 0 and c["reused"] == 0


def test_the_local_workers_have_no_dask_memory_limit():
    """tlsph's own memory check sizes each run before it starts (docs/reliability.md); Dask's memory manager must not
    also pause a worker at 80 % or restart it at 95 % of a limit: with ``memory_limit=1`` (a fraction, 100 % of the
    machine's memory) a run using most of the memory would be paused or killed mid-run and counted as a failure.

    Kills NumberReplacer in _connect (``memory_limit=1``)."""
    from tlsph.driver.study import _connect

    client, cluster = _connect(None, 1, False)
    try:
        limits = client.run(lambda dask_worker: dask_worker.memory_manager.memory_limit)
        assert list(limits.values()) == [None]
        assert all(w["memory_limit"] == 0 for w in client.scheduler_info()["workers"].values())
    finally:
        client.close()
        cluster.close()
