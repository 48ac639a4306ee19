"""The benchmark harness (tlsph.bench): one tiny case in a fresh process, the per-kernel profile of the real step
(an observer), fresh states between repeats, the Markdown renderer on a constructed result, and the LAMMPS script
without LAMMPS."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tlsph import bench

TINY = bench.BenchCase("tiny-3d", "sph-3d-101", {"material.model": "elastic", "geometry.n_x": 15, "geometry.n_t": 3},
                       steps=4, repeats=3)
REPO = Path(__file__).resolve().parents[1]


def _check_row(row: dict) -> None:
    assert "error" not in row, row.get("error")
    for k in bench.ROW_KEYS:
        assert k in row, k
    for k in ("particles", "n_free", "n_driven", "pairs", "threads", "steps", "setup_s", "jit_s", "loop_s_median",
              "loop_s_min", "loop_s_max", "particle_steps_per_s", "ns_per_pair_step", "bytes_per_pair"):
        v = row[k]
        assert isinstance(v, (int, float)) and math.isfinite(v) and v > 0, (k, v)
    assert row["n_ghost"] >= 0 and row["peak_rss_mb"] >= 0
    assert row["loop_s_min"] <= row["loop_s_median"] <= row["loop_s_max"]
    assert row["particles"] == row["n_free"] + row["n_driven"]


def test_run_case_tiny_row():
    row = bench.run_case(TINY, threads=1)
    _check_row(row)
    assert row["threads"] == 1 and row["steps"] == 4 and row["repeats"] == 3 and len(row["loop_s_all"]) == 3
    assert row["method"] == "sph" and row["dimension"] == 3
    # the neighbour list holds 69 B per pair entry plus the row pointers
    assert 69 <= row["bytes_per_pair"] < 75
    assert row["particle_steps_per_s"] == pytest.approx(row["particles"] * row["steps"] / row["loop_s_median"])
    json.dumps(row)  # serialisable


def _tiny_sim(spec="sph-3d-101", **ov):
    from tlsph.config import load_config
    from tlsph.runner import start

    over = {"material.model": "elastic", **ov}
    if spec.startswith("sph-3d"):
        over.setdefault("geometry.n_x", 9)
        over.setdefault("geometry.n_t", 3)
    return start(load_config(spec, over))


@pytest.mark.parametrize("spec", ["sph-3d-101", "fe-201"])
def test_profiler_times_the_real_step_and_changes_nothing(spec):
    """The profile is the run's own loop with the profiler as the integrator's timer hook: the same state as an
    untimed run, every timed part named as in the cost model, and the parts add up to the step."""
    s1, s2 = _tiny_sim(spec), _tiny_sim(spec)
    bench._timed_loop(s1, 5)
    prof = bench.StepProfiler()
    loop_s, steps = bench._timed_loop(s2, 5, prof)
    assert steps == 5 and loop_s > 0
    for k in ("u", "v", "x", "f"):
        np.testing.assert_array_equal(getattr(s1.state, k), getattr(s2.state, k))
    for k, a in s1.state.material.items():
        np.testing.assert_array_equal(a, s2.state.material[k])
    done = prof.complete_steps()
    assert len(done) == 5
    names = {k for st in done for k in st}
    costs = bench.kernel_costs(s2)
    observers = {o.name for o in s2.observers} - {"history"}
    assert names - observers == set(costs), (names, set(costs))
    for st in done:
        assert all(v >= 0 for v in st.values())
    assert sum(sum(st.values()) for st in done) <= loop_s


def test_repeats_start_from_a_fresh_state():
    sim = _tiny_sim()
    bench._timed_loop(sim, 4)
    first = sim.state.copy()
    bench._fresh(sim)
    assert sim.state.step == 0 and not sim.state.u.any()
    bench._timed_loop(sim, 4)
    np.testing.assert_array_equal(first.u, sim.state.u)
    np.testing.assert_array_equal(first.material["work"], sim.state.material["work"])


def _fake_result() -> dict:
    def row(case, method, dim, n, pairs, t, step):
        steps = 10
        loop = step * steps
        r = {"case": case, "method": method, "dimension": dim, "particles": n, "n_free": n - 6, "n_driven": 6,
             "n_ghost": 0, "pairs": pairs, "threads": t, "steps": steps, "setup_s": 1e-6 * n, "jit_s": 0.8,
             "loop_s_median": loop, "loop_s_min": 0.9 * loop, "loop_s_max": 1.2 * loop,
             "particle_steps_per_s": n * steps / loop, "ns_per_pair_step": loop / (steps * pairs) * 1e9 if pairs else None,
             "peak_rss_mb": 1e-4 * n, "bytes_per_pair": 69.5 if pairs else None, "step_s_median": step,
             "ns_per_particle_step": step / n * 1e9, "history_s_per_step": 0.1 * step, "jit_cache_misses": 0,
             "bytes_per_step": 2000.0 * n, "flops_per_step": 300.0 * n, "threading_layer": "omp",
             "others_cores": 0.0}
        return r

    rows = []
    for t in (1, 2):
        rows += [row("sph-3d-201", "sph", 3, 25047, 1994322, t, 0.07 / t),
                 row("sph-1d-201", "sph", 1, 207, 822, t, 1e-3),
                 row("sph-1d-1e5", "sph", 1, 100006, 400018, t, 0.04 / t),
                 row("fe-201", "fe", 1, 202, 0, t, 2e-4),
                 row("fe-1e6", "fe", 1, 1000001, 0, t, 0.1 / t)]
    rows.append({"case": "sph-1d-1e6", "threads": 1, "steps": 50, "error": "timed out after 1200 s"})
    hardware = {"1": {"copy_gb_s": 10.0, "read_gb_s": 12.0, "dgemm_gflops": 60.0, "array_mb": 400, "dgemm_n": 2048},
                "2": {"copy_gb_s": 15.0, "read_gb_s": 20.0, "dgemm_gflops": 110.0, "array_mb": 400, "dgemm_n": 2048}}
    bench._floors(rows, hardware)
    kernels = {"stress_forces": {"median_s": 0.02, "min_s": 0.019, "bytes": 6e7, "flops": 4e7},
               "stabilisation_forces": {"median_s": 0.03, "min_s": 0.028, "bytes": 1e8, "flops": 1.5e8},
               "_kick": {"median_s": 0.001, "min_s": 0.001, "bytes": 3e6, "flops": 2e5}}
    prof = {"case": "sph-3d-201", "threads": 1, "steps": 20, "particles": 25047, "pairs": 1994322, "step_s": 0.07,
            "kernels_s": 0.051, "python_overhead_s": 0.019, "kernels": kernels}
    lam = {"status": "measured", "version": 20250722, "procs": 1, "steps": 10, "warmup": 5, "atoms": 25047,
           "loop_s": 1.5, "particle_steps_per_s": 25047 * 10 / 1.5, "ns_per_pair_step": 75.0,
           "avg_neighbours": 79.6, "max_neighbours": 80,
           "tlsph": {"1": {"particle_steps_per_s": 25047 * 10 / 0.7, "steps": 10, "ratio": 1.5 / 0.7}}}
    meta = {"schema": 1, "quick": True, "threads": [1, 2], "date": "2025-01-01T00:00:00Z", "command": "tlsph bench",
            "loadavg_start": [0.1, 0.1, 0.1], "loadavg_end": [1.5, 1.0, 0.5], "wall_s": 100.0,
            "machine": {"cpu_model": "Test CPU 9000", "cores": 2, "logical_cpus": 2, "cpu_mhz": 2600.0,
                        "simd": ["avx2", "avx512f"], "commit": "abc123", "memory_gib": 24.0,
                        "nominal_gflops_per_core": 83.2, "nominal_flops_per_cycle": 32}}
    return {"meta": meta, "hardware": hardware, "rows": rows, "profiles": [prof], "lammps": lam,
            "jit_cold": [{"method": "sph", "jit_cold_s": 14.0, "compiled": 20}]}


def test_render_markdown_from_json(tmp_path):
    res = json.loads(json.dumps(_fake_result()))  # as read back from the JSON file
    md = bench.render_markdown(res)
    for text in ("Test CPU 9000", "2 cores", "abc123", "2025-01-01", "## LAMMPS", "tlsph / LAMMPS = 2.14",
                 "## Hardware floor", "## Where a step's time goes", "Three largest: stabilisation_forces (43 %), "
                 "stress_forces (29 %), Python overhead (27 %)", "## Scaling", "timed out after 1200 s",
                 "Cold compile", "| sph-3d-201 | sph | 3 | 25,047 |"):
        assert text in md, text
    # one table row per case and thread count
    assert md.count("| sph-1d-1e5 | sph |") == 2
    # through the CLI: render from the JSON without running anything
    js = tmp_path / "bench.json"
    js.write_text(json.dumps(res))
    out = tmp_path / "BENCHMARKS.md"
    rc = subprocess.run([sys.executable, "-m", "tlsph.cli", "bench", "--from-json", str(js), "--markdown", str(out)],
                        capture_output=True, text=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    assert rc.returncode == 1, rc.stderr  # the constructed result has a failed case
    res["meta"]["json"] = str(js)
    assert out.read_text() == bench.render_markdown(res)
    assert f"--from-json {js} --markdown" in out.read_text()
    assert "sph-3d-201" in rc.stdout and "LAMMPS smd/tlsph" in rc.stdout


def test_render_markdown_without_lammps():
    res = _fake_result()
    res["lammps"] = {"status": "not installed", "reason": "ModuleNotFoundError: No module named 'lammps'"}
    res["profiles"] = []
    md = bench.render_markdown(res)
    assert "Not measured: ModuleNotFoundError" in md
    assert "pip install 'lammps[mpi]'" in md


def test_parse_threads():
    from tlsph.errors import InputError

    assert bench.parse_threads(None) == [1, 2]
    assert bench.parse_threads("2,1,2") == [1, 2]
    for bad in ("0", "a", "", "1,-1"):
        with pytest.raises(InputError):
            bench.parse_threads(bad)


def test_lammps_script_without_lammps_exits_0():
    env = {**os.environ, "TLSPH_LAMMPS_PYTHON": str(REPO / "no-such-python")}
    p = subprocess.run([sys.executable, str(REPO / "benchmarks" / "lammps" / "run_lammps.py"), "--steps", "1"],
                       capture_output=True, text=True, env=env, timeout=60)
    assert p.returncode == 0
    assert p.stdout.startswith("LAMMPS not installed:")
