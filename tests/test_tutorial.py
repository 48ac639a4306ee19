"""docs/tutorial.md is executed: its console and python blocks run in order (tests/doc_exec.py) and every output
block must be what the code prints now. The test compares; it never rewrites the page
(``.venv/bin/python tests/doc_exec.py --write`` does, by hand, after checking the difference).

The whole page runs in about 20 s on a quiet 2-core machine (the 1D runs of the examples and a few more, 14 s of one
xdist worker in `make test`): the longest single test of the fast suite, so it runs in `make test-slow` (issue
27's 180 s for the fast suite)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import doc_exec
from doc_exec import fit, masked

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_tutorial_shows_what_the_code_prints():
    r = subprocess.run([sys.executable, str(REPO / "tests" / "doc_exec.py")], cwd=REPO, capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, f"docs/tutorial.md differs from what the code prints (to regenerate, after checking " \
                              f"the change: `{doc_exec.REGENERATE}`)\n{r.stdout}\n{r.stderr[-3000:]}"


# -- the executor's own rules ------------------------------------------------------------------------------------


def test_checks_pair_each_python_block_with_the_text_block_after_it():
    page = ["```python", "print(1)", "```", "", "```text", "1", "```", "<!-- doc-exec: skip -->", "```python",
            "x", "```", "```console", "$ tlsph cases", "a", "b", "$ ls", "```", "```python", "y = 2", "```"]
    cs = doc_exec.checks(page)
    assert [(c.kind, c.code.strip(), page[c.a:c.b]) for c in cs] == [
        ("python", "print(1)", ["1"]), ("console", "tlsph cases", ["a", "b"]), ("console", "ls", []),
        ("python", "y = 2", [])]
    assert cs[-1].insert and not cs[0].insert


def test_an_ellipsis_keeps_its_cut_and_takes_the_new_numbers():
    got = ["head 1", "progress 1", "progress 2", "[load]", "velocity = 7.0", "x = 1", "tail 3.5"]
    want = ["head 2", "...", "[load]", "velocity = 6.0", "...", "tail 3.4"]
    new, why = fit(want, got)
    assert why == "" and new == ["head 1", "...", "[load]", "velocity = 7.0", "...", "tail 3.5"]
    assert fit(["a", "b"], ["a", "b", "c"])[0] == ["a", "b", "c"]  # no ellipsis: the whole output
    assert fit(["...", "[solver]", "..."], got) == (None, "the lines starting '[solver]' are not in the output")
    assert fit(["a", "...", "b", "c"], ["a", "c"])[0] is None  # fewer lines than the page shows


def test_times_and_round_off_are_masked_but_numbers_are_not():
    assert masked("                wall_s: 0.1915") == masked("                wall_s: 18.5784")
    assert masked("crack opening  -3.56e-16 mm") == masked("crack opening  2.8e-17 mm")
    assert masked("density = 1.55e-09") != masked("density = 1.56e-09")
    assert masked("energy error 2.3e-04") != masked("energy error 3.3e-04")
