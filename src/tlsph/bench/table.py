"""The rows of a ``tlsph bench`` result as a table: number formatting, the columns, the terminal table (rich on a
terminal, aligned text otherwise) and the one-line LAMMPS summary. BENCHMARKS.md uses the same rows
(:mod:`tlsph.bench.render`)."""

from __future__ import annotations

import sys
from typing import Any

from rich.console import Console
from rich.table import Table

from tlsph.text import number


def _float_spec(v: float, key: str) -> str:
    """The format of a float of column ``key``: rates and sizes to three figures, the others' cores to two
    decimals, every other number by its size (about four figures, thousands separated)."""
    if key in ("particle_steps_per_s", "element_steps_per_s", "flops_per_step", "bytes_per_step"):
        return ".3g"
    if key == "others_cores":
        return ".2f"
    for least, spec in ((1000, ",.0f"), (100, ".0f"), (10, ".1f"), (0.01, ".3f")):
        if abs(v) >= least:
            return spec
    return ".2e"


def fmt(v: Any, key: str = "") -> str:
    """A value of a bench row as the tables write it (:func:`tlsph.text.number`): "-" for None, an integer whole
    (thousands separated from 10,000), a float by :func:`_float_spec` (nan and inf as they are)."""
    if isinstance(v, float):
        return number(v, _float_spec(v, key))
    if isinstance(v, int) and not isinstance(v, bool):
        return number(v, ",d" if abs(v) >= 10000 else "d")
    return number(v)


TABLE_COLUMNS = (
    ("case", "case"), ("method", "method"), ("dimension", "dim"), ("particles", "particles"), ("n_free", "free"),
    ("n_driven", "driven"), ("n_ghost", "ghost"), ("pairs", "pairs"), ("threads", "thr"), ("steps", "steps"),
    ("setup_s", "setup s"), ("jit_s", "jit s"), ("loop_s_median", "loop s med"), ("loop_s_min", "min"),
    ("loop_s_max", "max"), ("particle_steps_per_s", "particle-steps/s"), ("ns_per_pair_step", "ns/pair-step"),
    ("peak_rss_mb", "peak RSS MB"), ("bytes_per_pair", "B/pair"), ("elements", "cells"),
    ("element_steps_per_s", "element-steps/s"), ("ns_per_element_step", "ns/element-step"),
    ("others_cores", "others"),
)
# FE rows: particles are nodes; cells, element-steps/s and ns/element-step count the elements (SPH: "-")


def element_rates(r: dict) -> dict:
    """The element rates of an FE row (cells x steps / median loop time, and its inverse in ns), as the row records
    them or, for a row of an older result that records its cells but not the rates, from its cells, steps and
    loop time; {} where the row has no cells."""
    cells, steps, med = r.get("elements"), r.get("steps"), r.get("loop_s_median")
    if "element_steps_per_s" in r or not cells or not steps or not med:
        return {k: r[k] for k in ("element_steps_per_s", "ns_per_element_step") if k in r}
    return {"element_steps_per_s": cells * steps / med, "ns_per_element_step": med / (steps * cells) * 1e9}


def table_rows(result: dict) -> tuple[list[str], list[list[str]]]:
    head = [h for _, h in TABLE_COLUMNS]
    body = []
    for r in result["rows"]:
        if "error" in r:
            body.append([r.get("case", "?")] + ["-"] * 7 + [str(r.get("threads")), str(r.get("steps"))]
                        + [f"error: {r['error']}"] + ["-"] * (len(head) - 11))
        else:
            rr = {**r, **element_rates(r)}
            body.append([fmt(rr.get(k), k) for k, _ in TABLE_COLUMNS])
    return head, body


def lammps_line(lam: dict) -> str:
    if lam.get("status") != "measured":
        return f"LAMMPS: {lam.get('status', 'not measured')}: {lam.get('reason', '')}"
    parts = [f"LAMMPS smd/tlsph, 1 MPI rank: {lam['particle_steps_per_s']:.3g} particle-steps/s "
             f"({lam['atoms']} atoms, {lam['steps']} steps)"]
    for t, v in sorted(lam.get("tlsph", {}).items()):
        parts.append(f"tlsph {t} thread(s): {v['particle_steps_per_s']:.3g} (ratio {v['ratio']:.2f})")
    return "; ".join(parts)


def print_table(result: dict, file=None) -> None:
    file = file or sys.stdout
    head, body = table_rows(result)
    if file.isatty():
        t = Table(title="tlsph bench" + (" (quick)" if result["meta"].get("quick") else ""))
        for i, h in enumerate(head):
            t.add_column(h, justify="left" if i < 2 else "right")
        for row in body:
            t.add_row(*row)
        Console(file=file).print(t)
    else:
        widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(head)]
        print("  ".join(h.ljust(w) if i < 2 else h.rjust(w) for i, (h, w) in enumerate(zip(head, widths))), file=file)
        for row in body:
            print("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))),
                  file=file)
    lam = result.get("lammps")
    if isinstance(lam, dict):
        print(lammps_line(lam), file=file)
