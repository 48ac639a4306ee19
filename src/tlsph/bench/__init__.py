"""``tlsph bench``: the fixed benchmark suite, the cost of a time step, set-up and memory, against the hardware
floor and LAMMPS; BENCHMARKS.md is rendered from its result (or its JSON).

One module per job:

* :mod:`tlsph.bench.machine`: machine facts (CPU, numba's target, load, memory) and the copy-bandwidth and dgemm
  rates the floor is measured against;
* :mod:`tlsph.bench.costs`: the floor of a step from the costs the model, the integrator and the history observer
  state (``costs()``); pairs are directed neighbour entries;
* :mod:`tlsph.bench.timing`: the time loop of :func:`tlsph.time.integrate.run` as a run takes it, the per-kernel
  profiler, warm-up and numba's cache statistics;
* :mod:`tlsph.bench.child`: the jobs, each in a fresh process (``python -m tlsph.bench --child JOB``);
* :mod:`tlsph.bench.suite`: the cases (the bars, the 2D L panel by SPH and FE, the nonlocal weights' build) and
  running the suite;
* :mod:`tlsph.bench.lammps`: the LAMMPS smd/tlsph comparison (``benchmarks/lammps/``);
* :mod:`tlsph.bench.table`, :mod:`tlsph.bench.render`: the terminal table and BENCHMARKS.md (one function per
  section).
"""

from __future__ import annotations

import json
from pathlib import Path

from tlsph.bench.costs import add_floors, directed_pairs, pass_split, step_costs
from tlsph.bench.render import render_markdown
from tlsph.bench.suite import (BODY_SUITE, FULL_SUITE, LAMMPS_CASE, PROFILE_CASE, QUICK_SUITE, ROW_KEYS, SCHEMA,
                               SOLUTION_RUN, WEIGHTS_CASE, BenchCase, RunCase, WeightsCase, parse_threads, run_case,
                               run_profile, run_solution, run_suite, run_weights)
from tlsph.bench.table import print_table, table_rows
from tlsph.bench.timing import StepProfiler
from tlsph.errors import InputError
from tlsph.inputs import read_input
from tlsph.io.atomic import write_text_atomic

__all__ = ["BODY_SUITE", "FULL_SUITE", "LAMMPS_CASE", "PROFILE_CASE", "QUICK_SUITE", "ROW_KEYS", "SCHEMA",
           "SOLUTION_RUN", "WEIGHTS_CASE", "BenchCase", "RunCase", "StepProfiler", "WeightsCase", "add_floors",
           "directed_pairs", "main", "parse_threads", "pass_split", "print_table", "render_markdown", "run_case",
           "run_profile", "run_solution", "run_suite", "run_weights", "step_costs", "table_rows"]


def _write(path: Path, text: str) -> None:
    """``text`` into ``path`` (its folder made when missing), atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, text)


def _read_result(path: str) -> dict:
    try:
        result = json.loads(read_input(path, "--from-json"))  # a regular file of at most 1 MiB: a FIFO is refused
        result["rows"]
        result["meta"]
    except InputError:
        raise
    except (OSError, ValueError, KeyError, TypeError, RecursionError) as e:
        raise InputError("--from-json", path, f"must be a JSON file written by `tlsph bench --json` ({e})")
    return result


def main(quick: bool = False, json_path: str | None = None, threads: str | None = None,
         markdown: str | None = None, from_json: str | None = None, thread_counts: str | None = None) -> int:
    """``tlsph bench``: run the suite (or read ``from_json``), print the table, write JSON and/or Markdown.
    ``thread_counts`` (``--thread-counts N[,M]``; ``threads`` is its older name) the numba thread counts."""
    counts = thread_counts if thread_counts is not None else threads
    if from_json is not None:
        result = _read_result(from_json)
        result["meta"].setdefault("json", str(from_json))
    else:
        for opt, p in (("--json", json_path), ("--markdown", markdown)):
            if p is not None and Path(p).is_dir():
                raise InputError(opt, p, "is a folder; give a file name")
        result = run_suite(quick=quick, threads=parse_threads(counts))
        if json_path is not None:
            result["meta"]["json"] = str(json_path)
    print_table(result)
    if json_path is not None and from_json is None:
        _write(Path(json_path), json.dumps(result, indent=1) + "\n")
    if markdown is not None:
        _write(Path(markdown), render_markdown(result))
    return 1 if any("error" in r for r in result["rows"]) else 0
