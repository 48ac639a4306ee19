"""The benchmark harness (tlsph.bench): one tiny case and one tiny whole run in a fresh process, the per-kernel
profile of the real step (an observer), fresh states between repeats, the Markdown renderer on a constructed result
(its text follows the measured counts), and the LAMMPS script without LAMMPS."""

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
from tlsph.bench import costs, lammps, render, suite, timing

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
    # the neighbour list holds 7 B per pair entry (neighbour, sign code, geometry row) plus the row pointers
    # and the geometry table (one row per lattice offset)
    assert 7 <= row["bytes_per_pair"] < 20
    assert row["pair_arrays"] == {"nbr": 4, "code": 1, "geo": 2}
    assert row["particle_steps_per_s"] == pytest.approx(row["particles"] * row["steps"] / row["loop_s_median"])
    json.dumps(row)  # serialisable


def _tiny_sim(spec="sph-3d-101", **ov):
    from tlsph.config import load_config
    from tlsph.driver.runner import start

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
    timing.timed_loop(s1, 5)
    prof = bench.StepProfiler()
    loop_s, steps = timing.timed_loop(s2, 5, prof)
    assert steps == 5 and loop_s > 0
    for k in ("u", "v", "x", "f"):
        np.testing.assert_array_equal(getattr(s1.state, k), getattr(s2.state, k))
    for k, a in s1.state.material.items():
        np.testing.assert_array_equal(a, s2.state.material[k])
    done = prof.complete_steps()
    assert len(done) == 5
    names = {k for st in done for k in st}
    stated = costs.step_costs(s2)
    observers = {o.name for o in s2.observers} - {"history"}
    assert names - observers == set(stated), (names, set(stated))
    for st in done:
        assert all(v >= 0 for v in st.values())
    assert sum(sum(st.values()) for st in done) <= loop_s


def test_repeats_start_from_a_fresh_state():
    sim = _tiny_sim()
    timing.timed_loop(sim, 4)
    first = sim.state.copy()
    timing.fresh(sim)
    assert sim.state.step == 0 and not sim.state.u.any()
    timing.timed_loop(sim, 4)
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
    costs.add_floors(rows, hardware)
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
    rc = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "bench", "--from-json", str(js), "--markdown", str(out)],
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


def test_whole_run_tiny():
    """The whole run of a case to its own end time (the time-to-solution job), in a fresh process."""
    run = suite.RunCase("tiny-3d", "sph-3d-101", {"material.model": "elastic", "geometry.n_x": 15,
                                                  "geometry.n_t": 3}, repeats=2)
    assert run.command == "tlsph run sph-3d-101 --set material.model=elastic --set geometry.n_x=15 --set geometry.n_t=3"
    r = bench.run_solution(run, 1)
    assert "error" not in r, r.get("error")
    assert r["steps"] > 0 and r["repeats"] == 2 and len(r["loop_s_all"]) == 2
    assert r["t_end_s"] == pytest.approx(r["end_s"], rel=1e-9)
    assert r["end_s"] / r["t_c_s"] == pytest.approx(2.0)
    assert r["loop_s_min"] <= r["loop_s_median"] <= r["loop_s_max"]
    assert r["dt_mean_s"] == pytest.approx(r["t_end_s"] / r["steps"])


def _measured_like(res: dict, n_free: int, n_driven: int, lam: float, pairs: int) -> dict:
    """The constructed result with the LAMMPS bar's rows of other sizes, and the fields a current run records."""
    n = n_free + n_driven
    for r in res["rows"]:
        if r.get("case") == "sph-3d-201" and "error" not in r:
            r.update({"particles": n, "n_free": n_free, "n_driven": n_driven, "pairs": pairs, "lambda": lam,
                      "dp_mm": 0.5, "c_e_mm_s": 5e6, "dt_s": 0.8 * 0.5 / 5e6,
                      "stabilisation": {"av_alpha": 0.3, "av_beta": 0.0, "hourglass": 2.0},
                      "pair_arrays": {"nbr": 4, "w": 24}})
    lam_ = res["lammps"]
    lam_.update({"atoms": n, "dt": 0.5 * 0.5 / 5e6, "dt_cfl": 1.25 * 0.5 / 5e6,
                 "build": {"wheel_tags": ["py3-none-manylinux_2_28_x86_64"], "pair_functions": 12,
                           "pair_simd": {"instructions": 1000, "xmm": 300, "ymm": 0, "zmm": 0, "fma": 0}}})
    res["meta"]["machine"].update({"numba_cpu": "testlake", "numba_simd": ["avx", "avx2", "fma"]})
    res["profiles"][0].update({"particles": n, "pairs": pairs})
    return res


def test_render_follows_the_measured_counts():
    """No particle count, size or issue number is written into the text: it follows the result."""
    res = _measured_like(_fake_result(), 12_000, 345, 1.7, 1_500_000)
    md = bench.render_markdown(json.loads(json.dumps(res)))
    for stale in ("24321", "24,321", "25047", "25,047", "1,994,322", "201 x 11", "lambda 1.3", "2.6 dp", "issue",
                  "alpha 0.1", "hourglass control 1)"):
        assert stale not in md, stale
    nb = render.interior_neighbours(1.7, 3)
    for text in ("(12000 free particles, lambda 1.7)", "the 12000-particle bar at one thread",
                 f"{nb} for an interior particle", "0 < r < 3.4 dp", "support radius 2h = 3.4 dp",
                 "12,345 particles", "alpha 0.3, hourglass control 2", "(nbr 4 B, w 24 B, row pointers)",
                 "`timestep`, 5e-08 s = 0.50 dp/c_e", "1.25e-07 s = 1.25 dp/c_e, so the deck takes 0.40 of it",
                 "tlsph's rows take 8e-08 s = 0.80 dp/c_e", "`py3-none-manylinux_2_28_x86_64`",
                 "AVX-512 registers (zmm) 0 times", "LLVM target `testlake`, up to AVX2",
                 "tlsph bench --quick --thread-counts 1,2 --json"):
        assert text in md, text


def test_interior_neighbours():
    assert render.interior_neighbours(1.3, 3) == 80
    assert render.interior_neighbours(1.3, 1) == 4
    assert render.interior_neighbours(1.3, 2) == 20


def test_render_time_to_solution():
    res = _fake_result()
    md = bench.render_markdown(res)
    assert "## Time to solution" in md and "Not measured in this session (the quick suite leaves it out)" in md

    def row(t, loop):
        return {"case": "sph-3d-201", "threads": t, "particles": 25047, "steps": 248, "end_s": 2.9e-5,
                "t_end_s": 2.9e-5, "t_c_s": 1.45e-5, "dt_mean_s": 2.9e-5 / 248, "dp_mm": 1.0, "c_e_mm_s": 1e7,
                "repeats": 3, "loop_s_median": loop}
    res["solution"] = {"case": "sph-3d-201", "command": "tlsph run sph-3d-201 --set material.model=elastic",
                       "rows": [row(2, 3.0), row(1, 5.0)],
                       "lammps": {"status": "measured", "run_steps": 290, "dt_s": 1e-7, "t_s": 2.9e-5,
                                  "dt_cfl_s": 1.25e-7, "own_step_fraction": 0.8,
                                  "loop_s": 29.0, "others_cores": 0.0}}
    md = bench.render_markdown(json.loads(json.dumps(res)))
    for text in ("`tlsph run sph-3d-201 --set material.model=elastic` (25,047 particles, to 2 L/c_e",
                 "in 248 steps", "290 steps of 1e-07 s = 1.00 dp/c_e, 0.8 of smd/tlsph's own CFL estimate 1.25e-07 s",
                 "| LAMMPS smd/tlsph | 1 rank | 290 | 1.00 | 29.0 | 1.00 |",
                 "| tlsph sph-3d-201 | 1 thread(s) | 248 | 1.17 | 5.000 | 5.80 |",
                 "| tlsph sph-3d-201 | 2 thread(s) | 248 | 1.17 | 3.000 | 9.67 |",
                 "tlsph 5.00 s, LAMMPS 29.00 s (5.80 x)", "per step the ratio is 4.96",
                 "time loop 5.00 s on 1 thread(s), 3.00 s on 2 thread(s); LAMMPS to the same time"):
        assert text in md, text
    res["solution"]["lammps"] = {"status": "not installed", "reason": "no lammps"}
    md = bench.render_markdown(res)
    assert "LAMMPS to the same time: not measured (no lammps)" in md


def test_lammps_to_the_same_time_needs_a_measured_step():
    rows = [{"threads": 1, "t_end_s": 1e-5}]
    assert lammps.run_lammps_to(rows, None)["status"] == "not measured"
    assert "stable step" in lammps.run_lammps_to(rows, {"status": "measured"})["reason"]
    assert lammps.run_lammps_to([{"error": "x"}], {"status": "measured", "dt": 1e-7})["status"] == "not measured"
    out = lammps.lammps_build(str(REPO / "no-such-python"))
    assert out["wheel_tags"] == [] and out["library"] is None


def test_main_accepts_either_thread_option_name():
    assert suite.command(False, [1, 2]) == "tlsph bench --thread-counts 1,2"
    assert suite.command(True, [2]) == "tlsph bench --quick --thread-counts 2"
    import inspect

    params = inspect.signature(bench.main).parameters
    assert "thread_counts" in params and "threads" in params


# -- the 2D bodies (the L panel), the pair/particle split and the nonlocal weights' build ---------------------------


def test_suites_hold_the_2d_rows():
    """The full suite's L panel rows (SPH at two spacings and at h/dp 2, quad4 and tri3 at two sizes, the nonlocal
    average), their profiles and the weights' build; each case and its warm-up copy are valid configs."""
    from tlsph.config import load_config

    full = {c.name: c for c in suite.FULL_SUITE}
    body = [c for c in suite.FULL_SUITE if c.spec.startswith("lpanel-")]
    assert {c.name for c in body} == {"lpanel-sph-dp5", "lpanel-sph-dp2.5", "lpanel-sph-dp2.5-h2",
                                      "lpanel-fe-quad4-5", "lpanel-fe-quad4-2.5", "lpanel-fe-tri3-5",
                                      "lpanel-fe-tri3-2.5", "lpanel-fe-nl-quad4-2.5-l5"}
    for c in body:
        assert c.warm, c.name  # a body warms up on a coarse copy of itself
        for ov in (c.overrides, {**c.overrides, **c.warm}):
            cfg = load_config(c.spec, ov)
            assert cfg.body.kind == "shape" and cfg.body.shape == "l_panel"
        cfg = load_config(c.spec, c.overrides)
        if cfg.solver.method == "fe":
            assert cfg.body.parameters["size"] in (5.0, 2.5)
            assert cfg.body.parameters["quads"] == ("quad4" in c.name)
    nl = load_config(full["lpanel-fe-nl-quad4-2.5-l5"].spec, full["lpanel-fe-nl-quad4-2.5-l5"].overrides)
    assert nl.solver.regularisation == "nonlocal" and nl.material.model == "damage-linear"
    h2 = load_config(full["lpanel-sph-dp2.5-h2"].spec, full["lpanel-sph-dp2.5-h2"].overrides)
    assert h2.solver.lambda_ == 2.0  # h/dp = 2: the 3D bar's comparison
    for name, _t in suite.EXTRA_PROFILES_FULL:
        assert name in full, name
    assert {"lpanel-sph-dp5", "lpanel-fe-quad4-5"} <= {c.name for c in suite.QUICK_SUITE}
    w = suite.WEIGHTS_CASE
    assert w.points == 100_000 and w.length == 2 * w.dx
    # no body row is taken for a 1D row of the scaling section (it groups rows by these prefixes)
    assert not any(c.name.startswith(("sph-1d-", "fe-")) for c in body)


def test_run_case_fe_body_tiny():
    """An FE body row in a fresh process: the body's dimension, its element and cells, the element rates, the
    nonlocal weights, the floor's costs, a warm-up on the case itself (no compilation in the timed set-up)."""
    ov = {"material.model": "damage-linear", "solver.regularisation": "nonlocal", "material.nonlocal_length": 20.0,
          "body.parameters": {"size": 50.0, "quads": False}}
    case = bench.BenchCase("tiny-tri3-nl", "lpanel-fe-elastic", ov, steps=3, repeats=2,
                           warm={"body.parameters": {"size": 60.0, "quads": False}})
    row = bench.run_case(case, threads=1)
    assert "error" not in row, row.get("error")
    for k in bench.ROW_KEYS:
        assert k in row, k
    assert row["method"] == "fe" and row["dimension"] == 2 and row["body"] == "l_panel"
    assert row["element"] == "tri3" and row["elements"] == row["integration_points"] > 0
    assert row["pairs"] == 0 and row["ns_per_pair_step"] is None
    assert row["element_steps_per_s"] == pytest.approx(row["elements"] * 3 / row["loop_s_median"])
    assert row["ns_per_element_step"] == pytest.approx(1e9 / row["element_steps_per_s"])
    assert row["nonlocal_length_mm"] == 20.0 and row["nonlocal_radius_mm"] == 60.0
    assert row["nonlocal_entries"] > row["elements"]
    assert row["mesh_size_mm"] == 50.0 and row["cell_size_mm"] > 0
    assert row["bytes_per_step"] > 0 and row["flops_per_step"] > 0
    assert row["jit_cache_misses"] == 0 or row["jit_s"] > 0
    costs.add_floors([row], {"1": {"copy_gb_s": 10.0, "dgemm_gflops": 50.0}})
    assert row["floor_s"] > 0 and row["x_floor"] > 0
    json.dumps(row)


def test_weights_build_tiny():
    """The weights' build entry on a small grid, in a fresh process: an interior point at l = 2 dx has the 113
    lattice points within 3 l = 6 dx."""
    w = suite.run_weights(suite.WeightsCase("tiny", nx=30, ny=20, dx=1.0, length=2.0, repeats=2))
    assert "error" not in w, w.get("error")
    assert w["points"] == 600 and w["entries_interior"] == 113 == w["entries_max"]
    assert w["entries"] == pytest.approx(w["entries_per_point"] * 600)
    assert w["entries_per_point"] < 113 and w["radius_mm"] == 6.0
    assert w["build_s_min"] <= w["build_s_median"] <= w["build_s_max"] and len(w["build_s_all"]) == 2
    assert w["ns_per_entry"] == pytest.approx(w["build_s_median"] / w["entries"] * 1e9)
    assert w["csr_mb"] == pytest.approx((601 * 8 + 16 * w["entries"]) / 1e6)


def test_pass_split():
    prof = {"case": "x", "threads": 1, "particles": 100, "pairs": 4000, "step_s": 1e-3, "python_overhead_s": None,
            "kernels": {"stabilisation_forces": {"median_s": 5e-4}, "stress_forces": {"median_s": 2e-4},
                        "deformation_gradient": {"median_s": 1e-4}, "update_tensor": {"median_s": 1e-4},
                        "_kick": {"median_s": 1e-4}}}
    sp = costs.pass_split(prof)
    assert sp["pair_passes_s"] == pytest.approx(8e-4) and sp["particle_passes_s"] == pytest.approx(2e-4)
    assert sp["pair_passes_ns_per_pair_step"] == pytest.approx(200.0)
    assert sp["particle_passes_ns_per_particle_step"] == pytest.approx(2000.0)
    assert sp["step_ns_per_pair_step"] == pytest.approx(250.0) and sp["pairs_per_particle"] == 40.0
    assert costs.pass_split({**prof, "pairs": 0}) is None  # FE


def _with_bodies(res: dict) -> dict:
    """The constructed result with 2D body rows, their profiles and the weights' build, as a current run records
    them."""
    def row(case, method, t, n, pairs, step, **extra):
        steps = 10
        loop = step * steps
        r = {"case": case, "method": method, "dimension": 2, "particles": n, "n_free": n - 60, "n_driven": 60,
             "n_ghost": 0, "pairs": pairs, "threads": t, "steps": steps, "setup_s": 0.5, "jit_s": 0.9,
             "loop_s_median": loop, "loop_s_min": 0.9 * loop, "loop_s_max": 1.1 * loop,
             "particle_steps_per_s": n * steps / loop,
             "ns_per_pair_step": loop / (steps * pairs) * 1e9 if pairs else None, "peak_rss_mb": 10.0,
             "bytes_per_pair": 7.4 if pairs else None, "step_s_median": step, "ns_per_particle_step": step / n * 1e9,
             "history_s_per_step": 1e-5, "bytes_per_step": 500.0 * n, "flops_per_step": 200.0 * n,
             "others_cores": 0.0, "body": "l_panel", "elements": None,
             "spec": "lpanel-sph-elastic-fine" if pairs else "lpanel-fe-elastic", **extra}
        if r["elements"]:
            r["element_steps_per_s"] = r["elements"] * steps / loop
            r["ns_per_element_step"] = loop / (steps * r["elements"]) * 1e9
        return r

    rows = []
    for t in (1, 2):
        rows += [row("lpanel-sph-dp2.5-h2", "sph", t, 30448, 1310552, 0.0131 / t, **{"lambda": 2.0, "dp_mm": 2.5}),
                 row("lpanel-fe-quad4-2.5", "fe", t, 35133, 0, 0.004 / t, elements=34732, element="quad4",
                     integration_points=34732, mesh_size_mm=2.5, cell_size_mm=2.32),
                 row("lpanel-fe-nl-quad4-2.5-l5", "fe", t, 35133, 0, 0.010 / t, elements=34732, element="quad4",
                     integration_points=34732, mesh_size_mm=2.5, cell_size_mm=2.32, nonlocal_length_mm=5.0,
                     nonlocal_entries=4321646)]
    costs.add_floors(rows, res["hardware"])
    res["rows"] += rows
    k3 = {"stabilisation_forces": {"median_s": 0.04, "min_s": 0.04, "bytes": 1e8, "flops": 1e8},
          "update_tensor": {"median_s": 0.02, "min_s": 0.02, "bytes": 1e7, "flops": 1e7}}
    k2 = {"stabilisation_forces": {"median_s": 0.009, "min_s": 0.009, "bytes": 1e8, "flops": 1e8},
          "stress_forces": {"median_s": 0.002, "min_s": 0.002, "bytes": 1e7, "flops": 1e7},
          "update_tensor": {"median_s": 0.002, "min_s": 0.002, "bytes": 1e7, "flops": 1e7}}
    kn = {"internal_forces": {"median_s": 0.004, "min_s": 0.004, "bytes": 1e7, "flops": 1e7},
          "nonlocal_average": {"median_s": 0.005, "min_s": 0.005, "bytes": 7e7, "flops": 9e6}}
    res["profiles"][0]["kernels"] = {**res["profiles"][0]["kernels"], **k3}
    res["profiles"] += [{"case": "lpanel-sph-dp2.5-h2", "threads": 1, "steps": 10, "particles": 30448,
                         "pairs": 1310552, "step_s": 0.013, "python_overhead_s": None, "kernels": k2,
                         "method": "sph", "dimension": 2, "lambda": 2.0},
                        {"case": "lpanel-fe-nl-quad4-2.5-l5", "threads": 1, "steps": 10, "particles": 35133,
                         "pairs": 0, "step_s": 0.01, "python_overhead_s": None, "kernels": kn, "method": "fe",
                         "dimension": 2}]
    res["nonlocal_weights"] = [{"name": "weights-1e5-l2h", "threads": 1, "points": 100000, "nx": 400, "ny": 250,
                                "dx_mm": 1.0, "length_mm": 2.0, "weight": "gauss", "truncation": 3.0,
                                "radius_mm": 6.0, "treatment": "normalised", "entries": 11114740,
                                "entries_per_point": 111.1474, "entries_max": 113, "entries_interior": 113,
                                "entries_estimate": 11309734, "csr_mb": 178.6, "repeats": 3, "build_s_median": 1.9,
                                "build_s_min": 1.8, "build_s_max": 2.1, "ns_per_entry": 171.0,
                                "peak_rss_mb": 340.0, "others_cores": 0.0}]
    return res


def test_render_2d_bodies_and_weights():
    old = bench.render_markdown(_fake_result())
    res = json.loads(json.dumps(_with_bodies(_fake_result())))
    md = bench.render_markdown(res)
    # the existing rows render as before, with the new columns at the end (FE: the cells and their rates)
    head = ("| case | method | dim | particles | free | driven | ghost | pairs | thr | steps | setup s | jit s | "
            "loop s med | min | max | particle-steps/s | ns/pair-step | peak RSS MB | B/pair | cells | "
            "element-steps/s | ns/element-step | others |")
    assert head in md and head in old
    for line in (ln for ln in old.splitlines() if ln.startswith("| sph-3d-201 | sph |")):
        assert line in md
    assert "| fe-201 | fe | 1 | 202 | 196 | 6 | 0 | 0 | 1 | 10 |" in md
    assert "| 0.00 |" in md
    # an older result: the sections say that they hold nothing
    assert "## 2D bodies\n\nNot measured in this session (no 2D body rows" in old
    assert "## Nonlocal weights' build\n\nNot measured in this session (the quick suite leaves it out)" in old
    for text in ("## 2D bodies\n", "The body `l_panel` (2D; `tlsph show lpanel-fe-elastic`, "
                 "`tlsph show lpanel-sph-elastic-fine`)", "| lpanel-sph-dp2.5-h2 | dp 2.5 mm, h/dp 2 | 1 | 30,448 | - | 43.0 |",
                 "quad4, size 2.5 mm (mean cell 2.32 mm), nonlocal l = 5 mm",
                 "h/dp 2: 43.0 pairs per particle (44 for an interior particle",
                 "| lpanel-fe-quad4-2.5 | quad4, size 2.5 mm (mean cell 2.32 mm) | 1 | 35,133 | 34,732 | - |",
                 "| 8.68e+06 | 115 | - | - |",  # element-steps/s and ns per element-step of the quad4 row
                 "pair passes ns/pair-step", "| lpanel-sph-dp2.5-h2 | 2 | 1 | 43.0 | 13.0 | 11.0 | 85 | 8.393 |",
                 "ns per pair-step 2D / 3D = 0.28 for the profiled step, 0.28 for the pair passes alone, 0.28 for "
                 "the rows",
                 "| lpanel-fe-nl-quad4-2.5-l5 | 1 | 34,732 | 5 | 2.16 | 124.4 | 10.0 | 4.000 (lpanel-fe-quad4-2.5) "
                 "| 6.000 | 5.000 | 50 | 1.16 |",
                 "## Nonlocal weights' build", "over the 100,000 centres of a 400 x 250 grid",
                 "at l = 2 mm = 2 h_e", "| 100,000 | 2 | 11,114,740 | 111.1 | 113 | 113 | 1.900 |",
                 "* The nonlocal weights of 100,000 points at l = 2 h_e: built in 1.90 s, 111.1 entries per point.",
                 "* The 2D body `l_panel` by SPH (dp 2.5 mm, h/dp 2, 43.0 pairs per particle), one thread: 10.0 ns "
                 "per pair-step, 0.28 x the 3D bar's 35.1.",
                 "* The 2D body `l_panel` by FE, one thread: lpanel-fe-quad4-2.5 115, lpanel-fe-nl-quad4-2.5-l5 288 ns"):
        assert text in md, text
    assert "{" not in md.split("## Results")[0]  # every f-string formatted
    # the FE 2D rows have a floor
    assert "| lpanel-fe-quad4-2.5 | 1 |" in md.split("## Hardware floor")[1]


def test_compile_costs_list_each_compiled_variant_of_tlsphs_kernels(monkeypatch):
    """A kernel of a tlsph module (here a stand-in module, uncached so that it compiles every time), called with two
    signatures: compile_costs gives one row per compiled variant, its compile time (numba's timer) above its LLVM
    part, largest first; a kernel outside tlsph's modules is not listed; BENCHMARKS.md's table lists them per
    method."""
    import types

    import numba

    mod = types.ModuleType("tlsph._compile_costs_probe")

    @numba.njit(cache=False)
    def twice(x):
        return 2 * x

    twice.__module__ = mod.__name__
    mod.twice = twice
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    outside = numba.njit(cache=False)(lambda x: x + 1)
    outside(1)
    twice(1)
    twice(1.0)
    rows = [r for r in timing.compile_costs() if r["kernel"] == f"{mod.__name__}.twice"]
    assert len(rows) == 2 and all(r["variants"] == 2 for r in rows)
    assert all(r["compile_s"] >= r["llvm_s"] > 0 for r in rows)
    every = timing.compile_costs()
    assert [r["compile_s"] for r in every] == sorted((r["compile_s"] for r in every), reverse=True)
    assert not any("lambda" in r["kernel"] for r in every)
    lines = render.compile_cost_lines([{"method": "sph", "jit_cold_s": 1.0, "kernels": rows}, {"method": "fe"}])
    assert sum(line.startswith("| `tlsph._compile_costs_probe.twice` | 2 |") for line in lines) == 2
    assert "sph cold compile (2 variants" in lines[0] and not any("fe cold" in line for line in lines)
