"""Run the paper's 3D elastic bar in LAMMPS (MACHDYN, pair style smd/tlsph, one MPI rank) and in tlsph, in the
same session, and print both rates (particle-steps per second) and their ratio.

    python benchmarks/lammps/run_lammps.py [--steps 30] [--warmup 5] [--threads 1,2]

LAMMPS is never a dependency of tlsph. Install it into an environment of its own, e.g.

    python -m venv /tmp/lmpvenv && /tmp/lmpvenv/bin/pip install 'lammps[mpi]'

(the PyPI wheel includes MACHDYN; its MPI library comes from the ``mpich`` wheel) and point this script at that
interpreter with ``TLSPH_LAMMPS_PYTHON=/tmp/lmpvenv/bin/python``; without the variable it tries ``import lammps`` in
the interpreter that runs it. Without LAMMPS it prints "LAMMPS not installed: ..." and exits 0.

Run this script with tlsph's interpreter (``.venv/bin/python``): the LAMMPS side runs in a child process of the
LAMMPS interpreter (``--lammps-only``), the tlsph side through :func:`tlsph.bench.run_case` (a fresh process per
thread count). ``tlsph bench`` calls :func:`measure_lammps` of this file for its LAMMPS row.

Timing: LAMMPS runs ``warmup`` steps (its set-up: reference configuration, neighbour lists), then ``steps`` steps
whose "Loop time" (LAMMPS's own timer) is the loop time; rate = atoms x steps / loop time. tlsph: the loop time of
``integrate.run`` for the same number of steps (see tlsph.bench). Both count every particle, driven layers included
(25047 for the 201 x 11 x 11 bar with 3 driven layers at each end).

Time step: LAMMPS takes the deck's fixed ``timestep`` (``dt`` of the result). After the timed runs, one more step
(not logged) under ``fix smd/adjust_dt 1.0`` reads smd/tlsph's own CFL estimate of the stable step (``dt_cfl``);
``dp_mm`` and ``c_e_mm_s`` are the deck's particle spacing and wave speed.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
DECK = HERE / "bar.in"
MARK = "TLSPH_LAMMPS_RESULT "


def lammps_python() -> str:
    return os.environ.get("TLSPH_LAMMPS_PYTHON") or sys.executable


def _env(py: str) -> dict:
    """The child's environment: one OpenMP thread, and the lib/ folder of the LAMMPS interpreter's environment on
    the library path (the mpich wheel installs libmpi.so.12 there, which liblammps.so needs)."""
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = "1"
    lib = Path(py).resolve().parent.parent / "lib"
    lib2 = Path(py).parent.parent / "lib"
    extra = os.pathsep.join(str(p) for p in dict.fromkeys((lib2, lib)) if p.is_dir())
    if extra:
        env["LD_LIBRARY_PATH"] = extra + (os.pathsep + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
    return env


def _preload_mpi() -> None:
    """In the LAMMPS child: load libmpi of this environment before liblammps (if LD_LIBRARY_PATH did not)."""
    import ctypes

    for name in ("libmpi.so.12", "libmpi.so"):
        p = Path(sys.prefix) / "lib" / name
        if p.exists():
            try:
                ctypes.CDLL(str(p), mode=ctypes.RTLD_GLOBAL)
            except OSError:
                pass
            return


def _open_lammps(args: list[str]):
    _preload_mpi()
    import lammps  # ImportError: not installed

    return lammps.lammps(cmdargs=args)


def _probe_child() -> dict:
    try:
        lmp = _open_lammps(["-log", "none", "-screen", "none"])
    except Exception as e:  # noqa: BLE001  (ImportError, OSError of a missing library, ...)
        return {"ok": False, "reason": f"{type(e).__name__}: {e}"}
    ok = lmp.has_package("MACHDYN") and "smd/tlsph" in lmp.available_styles("pair")
    out = {"ok": bool(ok), "version": lmp.version(), "mpi": bool(lmp.has_mpi_support)}
    if not ok:
        out["reason"] = "this LAMMPS has no MACHDYN package (pair style smd/tlsph)"
    lmp.close()
    return out


def _run_child(steps: int, warmup: int, repeats: int, dt_factor: float = 0.5) -> dict:
    import time

    with tempfile.TemporaryDirectory(prefix="tlsph-lammps-") as tmp:
        log = Path(tmp) / "log.lammps"
        lmp = _open_lammps(["-log", str(log), "-screen", "none", "-var", "steps", str(steps), "-var", "warmup",
                            str(warmup), "-var", "repeats", str(repeats), "-var", "dtfactor", repr(dt_factor)])
        t0 = time.perf_counter()
        lmp.file(str(DECK))
        wall = time.perf_counter() - t0
        natoms = int(lmp.get_natoms())
        version = lmp.version()
        dt = float(lmp.extract_global("dt"))  # the deck's time step
        dp, ce = float(lmp.extract_variable("dp")), float(lmp.extract_variable("ce"))  # spacing, wave speed
        # smd/tlsph's own CFL estimate of the stable step: one more step, unlogged, under fix smd/adjust_dt with
        # safety factor 1 (it sets dt to the smallest estimate over the particles at the end of the step)
        lmp.command("log none")
        lmp.command("fix tlsph_cfl tlsph smd/adjust_dt 1.0")
        lmp.command("run 1")
        dt_cfl = float(lmp.extract_global("dt"))
        lmp.close()
        text = log.read_text()
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    if len(loops) != repeats + 1:
        raise RuntimeError(f"{len(loops)} 'Loop time' lines in the LAMMPS log, expected {repeats + 1}")
    timed = sorted(float(x[0]) for x in loops[1:])
    loop_s = timed[len(timed) // 2] if len(timed) % 2 else 0.5 * (timed[len(timed) // 2 - 1] + timed[len(timed) // 2])
    procs, nsteps, atoms = int(loops[-1][1]), int(loops[-1][2]), int(loops[-1][3])
    avg = re.findall(r"average # of neighbors/particle in group tlsph = ([0-9.eE+-]+)", text)
    mx = re.findall(r"max # of neighbors for a single particle = (\d+)", text)
    avg_nb = float(avg[-1]) if avg else None
    pairs = avg_nb * atoms if avg_nb else None
    ke = re.findall(r"^\s+(\d+)\s+(\d+)\s+([0-9.eE+-]+|nan|-nan|inf)\s", text, flags=re.M)
    return {"status": "measured", "version": version, "procs": procs, "steps": nsteps, "warmup": warmup,
            "repeats": repeats, "atoms": atoms, "natoms": natoms, "loop_s": loop_s, "loop_s_min": timed[0],
            "loop_s_max": timed[-1], "loop_s_all": [float(x[0]) for x in loops[1:]], "wall_s_total": wall,
            "particle_steps_per_s": atoms * nsteps / loop_s,
            "ns_per_pair_step": loop_s / (nsteps * pairs) * 1e9 if pairs else None,
            "avg_neighbours": avg_nb, "max_neighbours": int(mx[-1]) if mx else None,
            "final_kinetic_energy": ke[-1][2] if ke else None, "dt": dt, "dt_cfl": dt_cfl,
            "dp_mm": dp, "c_e_mm_s": ce}


def _child(py: str, mode: str, timeout: float, *args: str) -> dict:
    cmd = [py, str(Path(__file__).resolve()), mode, *args]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=_env(py))
    except FileNotFoundError:
        return {"ok": False, "status": "not installed", "reason": f"no interpreter {py!r} (TLSPH_LAMMPS_PYTHON)"}
    except subprocess.TimeoutExpired:
        return {"ok": False, "status": "failed", "reason": f"timed out after {timeout:.0f} s"}
    for line in reversed(p.stdout.splitlines()):
        if line.startswith(MARK):
            return json.loads(line[len(MARK):])
    tail = " | ".join((p.stderr or p.stdout).strip().splitlines()[-3:])
    return {"ok": False, "status": "failed", "reason": f"exit status {p.returncode}: {tail}"}


def probe(py: str | None = None) -> dict:
    """{"ok": True, "version": ...} when ``py`` (default :func:`lammps_python`) imports lammps with MACHDYN."""
    return _child(py or lammps_python(), "--probe", 120)


def _busy() -> tuple[float, float, float]:
    """(wall clock, busy CPU seconds of the machine, CPU seconds of this process's finished children)."""
    import resource
    import time

    busy = float("nan")
    try:
        with open("/proc/stat") as f:
            v = [float(x) for x in f.readline().split()[1:]]
        busy = (sum(v[:8]) - v[3] - v[4]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        pass
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.perf_counter(), busy, r.ru_utime + r.ru_stime


def measure_lammps(steps: int = 30, warmup: int = 5, repeats: int = 3, py: str | None = None,
                   timeout: float = 900, dt_factor: float = 0.5) -> dict:
    """LAMMPS's rate on bar.in, one MPI rank, median of ``repeats`` timed runs of ``steps`` steps at the fixed step
    dt = ``dt_factor`` dp / c_e: {"status": "measured", "particle_steps_per_s", ...}, or
    {"status": "not installed" | "failed", "reason": ...}.
    ``others_cores``: cores that other processes kept busy meanwhile (0 on a quiet machine)."""
    py = py or lammps_python()
    pr = probe(py)
    if not pr.get("ok"):
        return {"status": pr.get("status", "not installed"), "reason": pr.get("reason", "unknown"),
                "python": py}
    b0 = _busy()
    out = _child(py, "--lammps-only", timeout, str(steps), str(warmup), str(repeats), repr(float(dt_factor)))
    b1 = _busy()
    wall = b1[0] - b0[0]
    other = (b1[1] - b0[1]) - (b1[2] - b0[2])
    out["others_cores"] = max(other, 0.0) / wall if wall > 0 and math.isfinite(other) else None
    if out.get("status") != "measured":
        out.setdefault("status", "failed")
    out["python"] = py
    out["deck"] = "benchmarks/lammps/bar.in"
    return out


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=30, help="timed steps (default 30)")
    ap.add_argument("--warmup", type=int, default=5, help="LAMMPS steps before the timed run (default 5)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs, LAMMPS and tlsph (default 3)")
    ap.add_argument("--threads", default="1,2", help="tlsph thread counts (default 1,2)")
    a = ap.parse_args(argv)
    lam = measure_lammps(a.steps, a.warmup, a.repeats)
    if lam["status"] == "not installed":
        print(f"LAMMPS not installed: {lam['reason']} (python: {lam['python']}; set TLSPH_LAMMPS_PYTHON to an "
              "interpreter with `pip install 'lammps[mpi]'`)")
        return 0
    if lam["status"] != "measured":
        print(f"LAMMPS run failed: {lam.get('reason')}")
        return 0
    print(f"LAMMPS {lam['version']} smd/tlsph, {lam['procs']} MPI rank: {lam['atoms']} atoms, {lam['steps']} steps, "
          f"loop {lam['loop_s']:.3f} s (median of {lam['repeats']}): {lam['particle_steps_per_s']:.4g} "
          f"particle-steps/s ({lam['avg_neighbours']} neighbours per particle); time step {lam['dt']:.4g} s "
          f"(smd/tlsph's CFL estimate {lam['dt_cfl']:.4g} s)")
    try:
        from tlsph import bench
    except ImportError as e:
        print(f"tlsph not importable in {sys.executable} ({e}): run this script with tlsph's interpreter")
        return 0
    case = next(c for c in bench.FULL_SUITE if c.name == bench.LAMMPS_CASE)
    case = bench.BenchCase(case.name, case.spec, case.overrides, a.steps, a.repeats, case.note)
    for t in bench.parse_threads(a.threads):
        r = bench.run_case(case, t)
        if "error" in r:
            print(f"tlsph {t} thread(s): error {r['error']}")
            continue
        print(f"tlsph {case.name}, {t} thread(s): {r['particles']} particles, {r['steps']} steps, loop "
              f"{r['loop_s_median']:.3f} s: {r['particle_steps_per_s']:.4g} particle-steps/s; "
              f"ratio tlsph / LAMMPS = {r['particle_steps_per_s'] / lam['particle_steps_per_s']:.2f}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] in ("--probe", "--lammps-only"):
        if sys.argv[1] == "--probe":
            res = _probe_child()
        else:
            res = _run_child(int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]),
                             float(sys.argv[5]) if len(sys.argv) > 5 else 0.5)
        print(MARK + json.dumps(res))
        sys.exit(0)
    sys.exit(main())
