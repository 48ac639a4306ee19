"""Mutation testing of tlsph with cosmic-ray (`make mutate`; not part of CI).

    python scripts/mutate.py [MODULE ...]      # default: every module of TARGETS

For each module, a copy of the source tree is made under runs/mutate/tree (cosmic-ray edits files in place, so
the working tree is never touched), cosmic-ray applies one mutation at a time and runs the module's own tests
(TARGETS) against the copy (PYTHONPATH points at it), with numba's cache in a folder of its own: numba keys its
cache on the source file's modification time, so a mutated kernel is compiled again and the mutant really runs.
Writes runs/mutate/<module>.txt (cosmic-ray's report: score and the surviving mutants) and prints one line per
module. A mutant survives when the module's tests pass with it; each survivor is either a missing test or an
equivalent mutant (say which in the notes).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "runs" / "mutate"
TREE = OUT / "tree"

# module file: the tests aimed at it (run with -x: the first failure kills the mutant)
TARGETS = {
    "src/tlsph/measures.py": ["tests/test_results.py"],
    "src/tlsph/report.py": ["tests/test_report.py", "tests/test_report_edges.py"],
    "src/tlsph/integrate.py": ["tests/test_state.py", "tests/test_step_sequence.py", "tests/test_ledger_margins.py"],
    "src/tlsph/materials.py": ["tests/test_materials.py"],
    "src/tlsph/damage.py": ["tests/test_materials.py"],
    "src/tlsph/sph/equations.py": ["tests/test_operator_identities.py", "tests/test_stabilisation_terms.py",
                                   "tests/test_sph_core.py"],
    "src/tlsph/fe/solver.py": ["tests/test_fe.py", "tests/test_nonlocal.py"],
}


def _copy_tree() -> None:
    if TREE.exists():
        shutil.rmtree(TREE)
    TREE.mkdir(parents=True)
    for name in ("src", "tests", "docs", "examples", "README.md", "pyproject.toml"):
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, TREE / name, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
        else:
            shutil.copy2(src, TREE / name)


def _config(module: str, tests: list[str], timeout: float) -> Path:
    cmd = f"{sys.executable} -m pytest -x -q -p no:cacheprovider {' '.join(tests)}"
    cfg = OUT / (Path(module).stem + ".toml")
    cfg.write_text(
        "[cosmic-ray]\n"
        f'module-path = "{module}"\n'
        f"timeout = {timeout}\n"
        "excluded-modules = []\n"
        f'test-command = "{cmd}"\n\n'
        "[cosmic-ray.distributor]\n"
        'name = "local"\n'
    )
    return cfg


def run(module: str, timeout: float = 300.0) -> str:
    tests = TARGETS[module]
    stem = Path(module).stem
    session = OUT / f"{stem}.sqlite"
    session.unlink(missing_ok=True)
    cfg = _config(module, tests, timeout)
    env = dict(os.environ, PYTHONPATH=str(TREE / "src"), NUMBA_CACHE_DIR=str(OUT / "numba-cache"),
               OPENBLAS_NUM_THREADS="1")
    t0 = time.perf_counter()
    subprocess.run(["cosmic-ray", "init", str(cfg), str(session)], cwd=TREE, env=env, check=True)
    subprocess.run(["cosmic-ray", "baseline", str(cfg)], cwd=TREE, env=env, check=True)
    subprocess.run(["cosmic-ray", "exec", str(cfg), str(session)], cwd=TREE, env=env, check=True)
    report = subprocess.run(["cr-report", "--show-output", str(session)], cwd=TREE, env=env, capture_output=True,
                            text=True).stdout
    (OUT / f"{stem}.txt").write_text(report)
    score = [ln for ln in report.splitlines() if "surviving mutants" in ln.lower() or "complete" in ln.lower()]
    return f"{module}: {'; '.join(score)} ({time.perf_counter() - t0:.0f} s; report in runs/mutate/{stem}.txt)"


def main(argv: list[str]) -> int:
    modules = argv or list(TARGETS)
    unknown = [m for m in modules if m not in TARGETS]
    if unknown:
        print(f"mutate: unknown module(s) {unknown}; choose from {list(TARGETS)}", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    _copy_tree()
    for m in modules:
        print(run(m), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
