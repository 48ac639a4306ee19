"""The smaller faults of issue 29 (item 6): `tlsph view` / `compare` of a folder that holds no complete run, the
messages for an empty folder or a run in progress, a failed run's energy_error against its own message, and
`calibrate`'s --dp / --lambda / --material-length refused when non-finite or off the bar's lattice."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from clihelp import error_lines, run_cli

from tlsph.driver import runner
from tlsph.io.folder import open_run
from tlsph.viz import view

SHORT = {"output.end_time": 1.5, "output.times": [0.5, 1.5], "output.report_time": 1.5}


_cli = run_cli
_errors = error_lines


@pytest.fixture(scope="module")
def complete(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "ok"
    runner.run("sph-1d-101", SHORT, out=out)
    return out


def _copy(complete, tmp_path, name="x"):
    dst = tmp_path / name
    shutil.copytree(complete, dst)
    for p in dst.glob("view-*.png"):
        p.unlink()
    return dst


# -- view / compare of a folder without a complete run ----------------------------------------------------------------


def test_view_refuses_a_folder_without_summary_json(complete, tmp_path, capsys):
    """A run killed while writing, or whose summary.json write failed (a full disk), keeps result.h5, whose own
    summary says complete: view used to plot it without a word."""
    run = _copy(complete, tmp_path)
    (run / "summary.json").unlink()
    rc, out, err = _cli(capsys, "view", run)
    assert rc == 2 and out == "", err
    assert _errors(err) == [f"tlsph: error: RUN_DIR = '{run}': holds no complete run: no summary.json (a run writes it "
                            "last, when it ends): it holds result.h5 but no summary.json: a run killed while it wrote "
                            "its result, or one whose write failed (a full disk); wait for a run in progress, or run "
                            "it again"]
    assert not (run / "view-omega.png").exists()
    rc, _, err = _cli(capsys, "compare", complete, run, "--out", tmp_path / "c.png")
    assert rc == 2 and f"RUN_DIR = '{run}': holds no complete run: no summary.json" in err, err
    assert not (tmp_path / "c.png").exists()


@pytest.mark.parametrize("text", ["{", "", "[1, 2]"])
def test_view_refuses_an_unreadable_summary(complete, tmp_path, capsys, text):
    run = _copy(complete, tmp_path)
    (run / "summary.json").write_text(text)
    for argv in (["view", run], ["compare", run, complete, "--out", tmp_path / "c.png"]):
        rc, _, err = _cli(capsys, *argv)
        assert rc == 2, err
        assert _errors(err) == [f"tlsph: error: RUN_DIR = '{run}': holds no complete run: its summary.json cannot be "
                                "read (damaged, or cut short); run it again"]


def test_view_refuses_a_summary_of_another_run(complete, tmp_path, capsys):
    run = _copy(complete, tmp_path)
    s = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({**s, "config_hash": "0123456789abcdef"}))
    rc, _, err = _cli(capsys, "view", run)
    assert rc == 2 and "summary.json (config 0123456789abcdef) and result.h5 (config" in err, err


@pytest.mark.parametrize("status", ["interrupted", "failed"])
def test_an_incomplete_run_is_viewed_marked(complete, tmp_path, capsys, status):
    """A run whose summary.json says interrupted or failed is shown, its title saying so first (the status comes
    from summary.json, written last)."""
    run = _copy(complete, tmp_path)
    s = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({**s, "status": status}))
    rc, out, err = _cli(capsys, "view", run)
    assert rc == 0 and out.strip() == str(run / "view-omega.png"), err
    title = view.view_figure(view.open_viewable(run)).get_suptitle()
    assert title.startswith(f"INCOMPLETE: status {status}: {run}"), title
    both = view.compare_figure([view.open_viewable(complete), view.open_viewable(run)]).get_suptitle()
    assert both.startswith(f"INCOMPLETE: {run.name} (status {status})\n"), both
    assert not view.view_figure(view.open_viewable(complete)).get_suptitle().startswith("INCOMPLETE")


# -- what an incomplete folder holds ---------------------------------------------------------------------------------


def test_messages_say_what_the_folder_holds(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    rc, _, err = _cli(capsys, "show", empty)
    assert rc == 2 and f"RUN_DIR = '{empty}': holds no result.h5, so it is not a run folder (it is empty; " in err, err
    going = tmp_path / "going"
    going.mkdir()
    (going / "checkpoint.h5").write_bytes(b"")
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (going / ".lock").write_text(f"{holder.pid}\n")
        for argv in (["show", going], ["view", going]):
            rc, _, err = _cli(capsys, *argv)
            assert rc == 2, err
            assert ("it holds checkpoint.h5 but no result: a run interrupted or killed before it wrote its result "
                    f"(`tlsph run CASE --out FOLDER --resume` continues it); pid {holder.pid}, which last locked it, "
                    "is running: a run in progress?") in err, err
    finally:
        holder.kill()
        holder.wait()
    rc, _, err = _cli(capsys, "view", going)  # the process that locked it is gone: no word of a run in progress
    assert rc == 2 and "checkpoint.h5 but no result" in err and "in progress?" not in err, err


# -- a failed run's energy_error and its message ---------------------------------------------------------------------


def test_a_failed_runs_energy_error_agrees_with_its_message(tmp_path, capsys):
    """The energy balance check stops a run at a step its history does not record (the check comes before the row):
    energy_error, over the history, was the 1e-15 of the steps before while the message said 0.03 %. The step it
    failed at is now counted: energy_error >= the message's ratio (whose denominator is max(external work, floor),
    at least max |W|) and above the tolerance that stopped it."""
    out = tmp_path / "f"
    rc, _, err = _cli(capsys, "run", "sph-1d-201", "--set", "solver.energy_tolerance=1e-7", "--out", out, "--quiet")
    assert rc == 1, err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed"
    m = re.search(r"energy balance error (\S+) mJ is (\S+) \(", s["error"])
    error_mj, ratio = float(m.group(1)), float(m.group(2))
    assert s["energy_error"] > 1e-7 and s["energy_error"] >= ratio * (1 - 1e-3), (s["energy_error"], s["error"])
    h = open_run(out).history  # the history itself is as recorded: the failing step is not in it
    assert np.max(np.abs(h["balance_error"])) < 1e-6 * error_mj
    w = np.max(np.abs(h["external_work"]))
    assert s["energy_error"] == pytest.approx(error_mj / w, rel=0.05)  # |error at the failing step| / max |W|


def test_a_complete_runs_energy_error_is_over_its_history(complete):
    s, h = open_run(complete).summary, open_run(complete).history
    assert s["energy_error"] == float(np.max(np.abs(h["balance_error"])) / np.max(np.abs(h["external_work"])))


# -- calibrate's numbers ---------------------------------------------------------------------------------------------


LATTICE = "must be from length/50 000 000 to length/3 = [4e-06, 66.67] mm for the 200 mm bar (dp = length/n_x with 3 "
LAMBDA = "must be a finite number from 1 to 12 500 000 (h = lambda dp: h >= dp"


@pytest.mark.parametrize("args, start", [
    (["--dp", "1e300"], f"--dp = 1e+300: {LATTICE}"),
    (["--dp", "66.67"], f"--dp = 66.67: {LATTICE}"),
    (["--dp", "3.9e-6"], f"--dp = 3.9e-06: {LATTICE}"),
    (["--dp", "1e-300"], f"--dp = 1e-300: {LATTICE}"),
    (["--dp", "inf"], "--dp = inf: must be a finite spacing > 0 [mm], at most the bar's length/3"),
    (["--dp", "nan"], "--dp = nan: must be a finite spacing > 0 [mm]"),
    (["--dp", "0"], "--dp = 0.0: must be a finite spacing > 0 [mm]"),
    (["--lambda", "nan"], f"--lambda = nan: {LAMBDA}"),
    (["--lambda", "1e300"], f"--lambda = 1e+300: {LAMBDA}"),
    (["--lambda", "12500001"], f"--lambda = 12500001.0: {LAMBDA}"),
    (["--lambda", "0.999"], f"--lambda = 0.999: {LAMBDA}"),
    (["--lambda", "1e6"], "--lambda = 1000000.0: gives dp = 2.79e-06 mm, n_x = 71654207 particles on the 200 mm bar, "
                          "more than geometry.n_x allows (50000000): give a smaller lambda"),
])
def test_calibrate_refuses_numbers_off_the_lattice(tmp_path, capsys, args, start):
    rc, out, err = _cli(capsys, "calibrate", "--material-length", "2.2", *args, "--no-verify", "--out", tmp_path)
    assert rc == 2 and out == "", err
    assert _errors(err)[0].startswith(f"tlsph: error: {start}"), err


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "0", "-1"])
def test_calibrate_refuses_a_material_length_that_is_no_length(tmp_path, capsys, value):
    rc, _, err = _cli(capsys, "calibrate", f"--material-length={value}", "--lambda", "1.3", "--out", tmp_path)
    assert rc == 2 and _errors(err) == [f"tlsph: error: --material-length = {float(value)!r}: must be a finite "
                                        "length > 0 [mm]"], err


@pytest.mark.parametrize("args", [["--dp", str(200 / 3)], ["--dp", "4e-6"], ["--lambda", "1"]])
def test_calibrate_takes_the_lattice_edges(tmp_path, capsys, args):
    """The edges of the rules are allowed: whatever else is said, it is not that --dp or --lambda is out of range."""
    _cli(capsys, "calibrate", "--material-length", "2.2", *args, "--no-verify", "--out", tmp_path)
    err = capsys.readouterr().err
    assert "must be from length/" not in err and "must be a finite" not in err, err


def test_a_mapping_whose_line_overflows_is_blamed(tmp_path, capsys):
    """A fit so large that a h + b dp + c overflows gives h = -inf: the mapping is at fault, not --dp."""
    from tlsph.paper.mapping import PACKAGED_MAPPING

    doc = json.loads(PACKAGED_MAPPING.read_text())
    doc["fits"]["1"]["fit"].update(b=1e308, c=-1e308)
    (tmp_path / "m.json").write_text(json.dumps(doc))
    rc, _, err = _cli(capsys, "calibrate", "--material-length", "2.2", "--dp", "2", "--mapping", tmp_path / "m.json",
                      "--no-verify", "--out", tmp_path)
    assert rc == 2, err
    assert _errors(err) == ["tlsph: error: --mapping = 'fits.1.fit = a 0.623662, b 1e+308, c -1e+308': gives h = -inf "
                            "mm for L = 2.2 mm: not a usable fit (refit it with `tlsph calibrate --fit FOLDER|RUN... "
                            "--mapping FILE`)"], err


@pytest.mark.parametrize("change, entry", [
    (lambda f: f.pop("cov"), "fits.1.fit.cov"), (lambda f: f.update(cov="x"), "fits.1.fit.cov"),
    (lambda f: f.update(cov=[[1, 2, 3]] * 2), "fits.1.fit.cov"),
    (lambda f: f.pop("residual_std"), "fits.1.fit.residual_std"),
    (lambda f: f.update(residual_std=-1), "fits.1.fit.residual_std"),
])
def test_a_mapping_without_its_uncertainty_is_refused(tmp_path, capsys, change, entry):
    """The fit's covariance and residual std give the answer's uncertainty: a KeyError or numpy's error before."""
    from tlsph.paper.mapping import PACKAGED_MAPPING

    doc = json.loads(PACKAGED_MAPPING.read_text())
    change(doc["fits"]["1"]["fit"])
    (tmp_path / "m.json").write_text(json.dumps(doc))
    rc, _, err = _cli(capsys, "calibrate", "--material-length", "2.2", "--lambda", "1.3", "--mapping",
                      tmp_path / "m.json", "--no-verify", "--out", tmp_path)
    assert rc == 2, err
    assert _errors(err)[0].startswith(f"tlsph: error: --mapping = '{tmp_path / 'm.json'}': {entry} must"), err
