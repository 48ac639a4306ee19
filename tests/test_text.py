"""The one Markdown table and the one number format (tlsph.text) that every generated document uses: the rules
each of the seven builders and formatters they replaced relied on (docs/config.md, docs/cases.md and the exit-code
table of docs/results.md are compared byte for byte with the code in test_config_docs, test_docs_cases and
test_cli_basics)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np

from tlsph.text import cell, md_table, number


def test_a_table_is_its_header_rule_and_rows():
    assert md_table(["a", "b"], [["1", "2"], [3, None]]) == ["| a | b |", "|---|---|", "| 1 | 2 |", "| 3 | None |"]
    assert md_table(["a"], []) == ["| a |", "|---|"]


def test_the_last_alignment_letter_stands_for_the_columns_beyond():
    rule = lambda align: md_table(["a", "b", "c", "d"], [], align)[1]  # noqa: E731
    assert rule("l") == "|---|---|---|---|"
    assert rule("r") == "|---:|---:|---:|---:|"
    assert rule("lr") == "|---|---:|---:|---:|"  # BENCHMARKS.md: the first column a name
    assert rule("llr") == "|---|---|---:|---:|"
    assert rule("lrrl") == "|---|---:|---:|---|"  # docs/nonlocal.md's mapping table


def test_cells_are_escaped_on_request():
    assert cell("a | b\nc") == "a \\| b c"
    assert md_table(["x|y"], [["1\n2"]], escape=True) == ["| x\\|y |", "|---|", "| 1 2 |"]
    assert md_table(["x|y"], [["1|2"]])[2] == "| 1|2 |"  # unescaped: the caller escapes what needs it


def test_a_number_by_its_spec_and_a_missing_one_as_a_dash():
    assert number(0.123456) == "0.1235" and number(0.123456, ".3g") == "0.123"
    assert number(-0.0123, "+.2%") == "-1.23%"
    assert number(None) == "-" and number(None, none="null") == "null"
    assert number(0.001, "g", unit="s") == "0.001 s" and number(None, unit="s") == "-"


def test_a_nan_is_written_by_the_spec_unless_given_a_text():
    assert number(math.nan, ".3g") == "nan" and number(math.inf, ",.0f") == "inf"
    assert number(math.nan, nan="-") == "-" and number(-math.inf, nan="-") == "-"
    assert number(np.float64("nan"), ".2e", nan="-") == "-"


def test_a_count_stays_a_count():
    assert number(12345, ".3g") == "12345"  # an integer in a column of floats: whole
    assert number(np.int64(7), ".4g") == "7"
    assert number(12345, ",d") == "12,345" and number(5, "d") == "5"
    assert number(True) == "True" and number("complete") == "complete" and number([1, 2]) == "[1, 2]"


def test_text_imports_only_the_standard_library():
    code = "import sys, tlsph.text; print(sorted(m for m in ('numpy', 'pydantic', 'matplotlib') if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"
