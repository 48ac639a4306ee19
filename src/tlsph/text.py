"""Text for people: the one Markdown table and the one way of writing a number, for every document tlsph
generates (docs/config.md, docs/cases.md, docs/results.md's exit codes, the study tables, the report,
BENCHMARKS.md) and for what the commands print.

Standard library only, so that every layer may use it (the base layer).

>>> md_table(["n", "D [mJ/mm^2]"], [["101", number(0.12345)], ["201", number(None)]], align="lr")
['| n | D [mJ/mm^2] |', '|---|---:|', '| 101 | 0.1235 |', '| 201 | - |']
>>> number(0.001, "g", unit="s"), number(float("nan"), ".3g"), number(float("nan"), ".3g", nan="-")
('0.001 s', 'nan', '-')
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Sequence

ALIGN = {"l": "---", "r": "---:"}  # a column's rule: left (the Markdown default) or right-aligned


def cell(text: Any) -> str:
    """``text`` as one table cell: a ``|`` escaped (it would end the cell), a line break a space (a row is one
    line)."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def md_table(head: Sequence[Any], rows: Sequence[Sequence[Any]], align: str = "l", escape: bool = False) -> list[str]:
    """A Markdown table as its lines: the header, the rule, one line per row.

    ``align``: one letter per column, ``l`` (``---``) or ``r`` (``---:``), its last letter standing for every column
    beyond it (``"l"`` all left, ``"lr"`` the first left and the others right). ``escape``: every cell through
    :func:`cell`; without it the cells are written as they are (a caller escapes the cells that need it)."""
    text = cell if escape else str
    rule = [ALIGN[align[min(i, len(align) - 1)]] for i in range(len(head))]
    return ["| " + " | ".join(map(text, head)) + " |", "|" + "|".join(rule) + "|"] + [
        "| " + " | ".join(map(text, r)) + " |" for r in rows]


def number(x: Any, spec: str = ".4g", none: str = "-", unit: str = "", nan: str | None = None) -> str:
    """``x`` written by the format ``spec``, and `` unit`` after it when given.

    ``none`` stands for a missing value (None), ``nan`` for a non-finite float (None: written by ``spec``,
    ``nan``, ``inf``). An integer (numpy's too) is written whole unless ``spec`` is an integer format (``d``,
    ``,d``): a count in a column of floats stays a count. A bool and anything that is not a number are written as
    ``str`` writes them."""
    if x is None:
        return none
    if isinstance(x, bool) or not isinstance(x, numbers.Real):
        s = str(x)
    elif isinstance(x, numbers.Integral):
        s = format(int(x), spec) if spec.endswith("d") else str(int(x))
    elif nan is not None and not math.isfinite(x):
        return nan
    else:
        s = format(float(x), spec)
    return f"{s} {unit}" if unit else s
