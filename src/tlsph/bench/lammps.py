"""The LAMMPS comparison of ``tlsph bench``: LAMMPS MACHDYN (pair style smd/tlsph) on the same bar
(``benchmarks/lammps/bar.in``, run by ``benchmarks/lammps/run_lammps.py`` in LAMMPS's own interpreter), one MPI
rank: its rate per step next to tlsph's rows of the same bar, the same bar run to the end time of tlsph's whole
run with the deck's own time step, and what the LAMMPS library was built for (the PyPI wheel's platform tag and the
SIMD registers its smd/tlsph functions use).

LAMMPS is never a dependency of tlsph: without it (or outside a source tree) every entry says why it was not
measured.
"""

from __future__ import annotations

import importlib.util
import math
import re
import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
RUNNER = REPO / "benchmarks" / "lammps" / "run_lammps.py"


def lammps_module():
    """benchmarks/lammps/run_lammps.py of the source tree, or None (an installed package has no benchmarks/)."""
    if not RUNNER.is_file():
        return None
    spec = importlib.util.spec_from_file_location("tlsph_run_lammps", RUNNER)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # type: ignore[union-attr]
    return mod


def _not_found() -> dict:
    return {"status": "not measured", "reason": "benchmarks/lammps/run_lammps.py not found (not a source tree)"}


def run_lammps(steps: int, warmup: int, repeats: int = 3) -> dict:
    """LAMMPS's rate on bar.in (median of ``repeats`` runs of ``steps`` steps after ``warmup``), with its build."""
    mod = lammps_module()
    if mod is None:
        return _not_found()
    out = mod.measure_lammps(steps=steps, warmup=warmup, repeats=repeats)
    if out.get("status") == "measured":
        out["build"] = lammps_build(out.get("python") or mod.lammps_python())
    return out


OWN_STEP_FRACTION = 0.8  # of smd/tlsph's CFL estimate: the fraction tlsph takes of its own (solver.cfl)


def run_lammps_to(tlsph_rows: list[dict], rate: dict | None, timeout: float = 1800.0) -> dict:
    """bar.in run from rest to the end time of tlsph's whole run (``tlsph_rows``, from
    :func:`tlsph.bench.suite.run_solution`) with LAMMPS's own stable step: ``OWN_STEP_FRACTION`` of smd/tlsph's CFL
    estimate read in the rate run ``rate`` (the fraction of its own estimate that tlsph takes, solver.cfl 0.8):
    ceil(t_end / dt) steps in one ``run`` (no warm-up), timed by LAMMPS's "Loop time"."""
    ok = [r for r in tlsph_rows if "error" not in r]
    if not ok:
        return {"status": "not measured", "reason": "tlsph's whole run did not finish"}
    if not isinstance(rate, dict) or rate.get("status") != "measured":
        reason = rate.get("reason", rate.get("status")) if isinstance(rate, dict) else "LAMMPS not run"
        return {"status": "not measured", "reason": reason}
    dt_cfl, dp, ce = rate.get("dt_cfl"), rate.get("dp_mm"), rate.get("c_e_mm_s")
    if not (dt_cfl and dp and ce):
        return {"status": "not measured", "reason": "the LAMMPS rate run did not report its stable step"}
    dt = OWN_STEP_FRACTION * dt_cfl
    mod = lammps_module()
    if mod is None:
        return _not_found()
    t_end = ok[0]["t_end_s"]
    steps = max(1, math.ceil(t_end / dt * (1 - 1e-12)))
    out = mod.measure_lammps(steps=steps, warmup=0, repeats=1, timeout=timeout, dt_factor=dt / (dp / ce))
    out.update({"target_t_s": t_end, "dt_s": dt, "dt_cfl_s": dt_cfl, "own_step_fraction": OWN_STEP_FRACTION,
                "t_s": steps * dt, "run_steps": steps})
    return out


def compare_rates(lam: dict | None, rows: list[dict], case: str) -> None:
    """Add to a measured LAMMPS entry tlsph's rate on ``case`` at each thread count and its ratio to LAMMPS's."""
    if not (isinstance(lam, dict) and lam.get("status") == "measured"):
        return
    lam["tlsph"] = {}
    for r in rows:
        if r.get("case") == case and "error" not in r:
            lam["tlsph"][str(r["threads"])] = {
                "particle_steps_per_s": r["particle_steps_per_s"], "steps": r["steps"],
                "ratio": r["particle_steps_per_s"] / lam["particle_steps_per_s"]}


# -- what the LAMMPS library was built for -----------------------------------------------------------------------


def _run(cmd: list[str], timeout: float = 60) -> str:
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def lammps_build(py: str) -> dict:
    """The wheel's platform tags and the SIMD register operands of the smd/tlsph pair style's functions in
    liblammps (objdump over the ``PairTlsph`` symbols: xmm = SSE, ymm = AVX/AVX2, zmm = AVX-512; FMA instructions
    counted apart). Empty fields where a tool is missing."""
    code = ("import importlib.metadata as m, importlib.util as u, pathlib\n"
            "d = m.distribution('lammps')\n"
            "print('TAGS', ' '.join(l.split(':', 1)[1].strip() for l in (d.read_text('WHEEL') or '').splitlines()"
            " if l.startswith('Tag:')))\n"
            "s = u.find_spec('lammps')\n"
            "p = pathlib.Path(s.origin).parent if s and s.origin else None\n"
            "libs = sorted(str(x) for x in p.glob('liblammps.so*')) if p else []\n"
            "print('LIB', libs[0] if libs else '')\n")
    text = _run([py, "-c", code])
    tags = next((ln[5:].split() for ln in text.splitlines() if ln.startswith("TAGS ")), [])
    lib = next((ln[4:].strip() for ln in text.splitlines() if ln.startswith("LIB ")), "")
    out: dict = {"wheel_tags": tags, "library": lib or None}
    if not lib or not (shutil.which("nm") and shutil.which("objdump")):
        return out
    by_address: dict[str, str] = {}  # one symbol per address (constructors and destructors have aliases)
    for ln in _run(["nm", "-D", "--defined-only", lib]).splitlines():
        f = ln.split()
        if len(f) >= 3 and "PairTlsph" in f[-1] and f[1] in "Tt":
            by_address.setdefault(f[0], f[-1])
    syms = list(by_address.values())
    counts = {"instructions": 0, "xmm": 0, "ymm": 0, "zmm": 0, "fma": 0}
    for s in syms:
        for ln in _run(["objdump", "-d", "--no-show-raw-insn", f"--disassemble={s}", lib]).splitlines():
            if not re.match(r"^\s+[0-9a-f]+:\s", ln):
                continue
            counts["instructions"] += 1
            for reg in ("xmm", "ymm", "zmm"):
                counts[reg] += f"%{reg}" in ln
            counts["fma"] += bool(re.search(r"\svfn?m(add|sub)", ln))
    out["pair_functions"] = len(syms)
    out["pair_simd"] = counts
    return out
