"""Issue 29, item 4: `tlsph calibrate --mapping FILE` reads the file as an input (a regular file of at most 1 MiB)
and checks its structure: JSON of the wrong shape is one error naming the entry (exit 2), never a KeyError or a
TypeError."""

from __future__ import annotations

import contextlib
import copy
import io
import json
import os

import pytest

from tlsph.cli.main import main
from tlsph.paper.mapping import read_mapping

SHIPPED = read_mapping()


def _cli(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(list(argv))
    return code, err.getvalue()


def _broken(change):
    doc = copy.deepcopy(SHIPPED)
    change(doc)
    return doc


CASES = [
    ("a list", lambda d: d.clear() or None, "the document must be a JSON object"),
    ("no fits", lambda d: d.pop("fits"), "fits must be an object"),
    ("fits a list", lambda d: d.__setitem__("fits", [1, 2]), "fits must be an object"),
    ("a fit without a", lambda d: d["fits"]["1"]["fit"].pop("a"), "fits.1.fit must hold finite numbers"),
    ("a as text", lambda d: d["fits"]["1"]["fit"].__setitem__("a", "0.6"), "fits.1.fit must hold finite numbers"),
    ("a range of one", lambda d: d["fits"]["1"].__setitem__("l_range", [1.5]), "fits.1.l_range must be [low, high]"),
    ("a range reversed", lambda d: d["fits"]["3"].__setitem__("h_range", [3.0, 1.0]), "fits.3.h_range"),
    ("no velocity", lambda d: d["assumes"].pop("velocity"), "assumes.velocity must be a positive number"),
    ("no kernel", lambda d: d["assumes"].pop("kernel"), "assumes.kernel is missing"),
    ("an unknown criterion", lambda d: d.__setitem__("criterion", "peak"), "criterion must be one of"),
    ("a dimension 4", lambda d: d["fits"].__setitem__("4", d["fits"]["1"]), "fits.4 must be a dimension 1, 2 or 3"),
]


@pytest.mark.parametrize("what,change,says", CASES, ids=[c[0] for c in CASES])
def test_a_mapping_of_the_wrong_structure_is_refused(tmp_path, what, change, says):
    doc = [] if what == "a list" else _broken(change)
    p = tmp_path / "m.json"
    p.write_text(json.dumps(doc))
    code, err = _cli("calibrate", "--material-length", "2.2", "--lambda", "1.3", "--mapping", str(p), "--no-verify",
                     "--out", str(tmp_path / "runs"))
    assert code == 2 and "Traceback" not in err and f"--mapping = '{p}': {says}" in err, err


def test_a_mapping_that_is_a_fifo_is_refused(tmp_path):
    p = tmp_path / "m.json"
    os.mkfifo(p)
    code, err = _cli("calibrate", "--material-length", "2.2", "--lambda", "1.3", "--mapping", str(p), "--no-verify")
    assert code == 2 and "is a FIFO" in err, err


def test_the_shipped_mapping_passes():
    assert SHIPPED["fits"]["1"]["fit"]["a"] > 0
