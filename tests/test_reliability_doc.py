"""docs/reliability.md's table of faults and bad inputs is what the code does now: every row is run again
(tests/reliability_table.py) and the rendered table must equal the page's. The test compares; it never rewrites
the page (``python tests/reliability_table.py --write`` does, by hand)."""

from __future__ import annotations

import difflib

import pytest

from reliability_table import page_table, table


@pytest.mark.slow
def test_reliability_table_is_what_the_code_does():
    want, got = page_table(), table()
    diff = "\n".join(difflib.unified_diff(want.splitlines(), got.splitlines(), "docs/reliability.md", "the code",
                                          lineterm=""))
    assert want == got, f"docs/reliability.md differs from what the code does; after checking the change, run " \
                        f"`python tests/reliability_table.py --write`\n{diff}"
