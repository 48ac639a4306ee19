"""Mutation testing of tlsph with cosmic-ray (`make mutate`; not part of CI: about three hours on two cores).

    python scripts/mutate.py [--jobs N] [MODULE ...]     # default: every module of TARGETS, two at a time

For each module a copy of the source tree is made under runs/mutate/tree-<module> (cosmic-ray edits files in
place, so the working tree is never touched); cosmic-ray applies one mutation at a time and runs the module's own
tests (TARGETS, with -x: the first failure kills the mutant) against the copy (PYTHONPATH points at it).

**numba's cache.** numba keys a cached kernel on its own file's time stamp only: a kernel in materials.py that
calls a damage law from damage.py keeps its cached machine code when damage.py changes. Before each mutant's tests
run, the cached kernels of the mutated module and of every module that imports it (directly or not) are deleted,
so a mutated kernel, and every kernel it is compiled into, really runs; the rest of the cache stays warm.

**Which mutants.** cosmic-ray's full operator set replaces each binary operator by every other (`a + b` by
`a ** b`, `a >> b`, ...): 13 mutants per operator, nearly all of them type errors or nonsense killed by any test.
KEEP keeps the mutations that model real slips: a wrong sign or inverse (+/-, * and /, ** to *), an edge moved by
one (< and <=, > and >=), a negated test (== and !=, < and >=, is, in, not, and/or, True/False), a number off by
one (one mutant per literal), a loop that never runs, a wrong exception, break/continue. RemoveDecorator is left
out (without @njit a kernel runs in Python, the same result: equivalent by construction). For paper/rules.py only
the rules are mutated (the judge_* functions and their helpers, DEFINITIONS); the report's page is tested elsewhere.

Writes runs/mutate/<module>.txt (score, then every surviving mutant with its diff) and runs/mutate/summary.md,
and prints one line per module. A survivor is either a missing test or an equivalent mutant (say which).
"""

from __future__ import annotations

import argparse
import ast
import os
import random
import re
import shutil
import sqlite3
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "runs" / "mutate"

# module file: the tests aimed at it
TARGETS = {  # the longest first: with two jobs, one works through it while the other takes the rest
    "src/tlsph/sph/equations.py": ["tests/test_operator_identities.py", "tests/test_stabilisation_terms.py",
                                   "tests/test_sph_core.py"],
    "src/tlsph/problem/measures.py": ["tests/test_measures_mutants.py", "tests/test_results.py"],
    "src/tlsph/paper/rules.py": ["tests/test_report.py", "tests/test_report_edges.py", "tests/test_report_mutants.py"],
    "src/tlsph/time/integrate.py": ["tests/test_integrate_sums.py", "tests/test_state.py", "tests/test_step_sequence.py",
                               "tests/test_ledger_margins.py"],
    "src/tlsph/physics/materials.py": ["tests/test_materials.py"],
    "src/tlsph/physics/damage.py": ["tests/test_materials.py"],
    "src/tlsph/fe/solver.py": ["tests/test_mutants_fe_solver.py", "tests/test_fe.py", "tests/test_nonlocal.py"],
    # issue 29: the driver, the run folder, the checkpoint, SPH's model set-up and the nonlocal regularisation
    # (the tests written for their survivors first: with -x they kill those mutants in a second or two)
    "src/tlsph/physics/regularisation.py": ["tests/test_mutants_regularisation.py", "tests/test_nonlocal.py",
                                            "tests/test_nonlocal_body.py"],
    "src/tlsph/io/checkpoint.py": ["tests/test_mutants_checkpoint.py", "tests/test_checkpoint_checksum.py",
                                   "tests/test_checkpoint.py"],
    "src/tlsph/driver/study.py": ["tests/test_mutants_study.py", "tests/test_study.py", "tests/test_study_writes.py"],
    "src/tlsph/sph/solver.py": ["tests/test_mutants_sph_solver.py", "tests/test_sph_core.py",
                                "tests/test_symmetry_planes.py"],
    "src/tlsph/driver/runner.py": ["tests/test_mutants_runner.py", "tests/test_no_overwrite.py",
                                   "tests/test_derive_once.py", "tests/test_methods.py"],
    "src/tlsph/io/folder.py": ["tests/test_mutants_folder.py", "tests/test_open_run.py", "tests/test_results.py",
                               "tests/test_manifest.py"],
}

# module file: the most mutants run there (a random sample with a fixed seed, the same every time; --full runs
# every kept mutant). The caps of the first seven modules fit both cores in about two hours: a mutant of a kernel
# module pays numba's compilation of that module (about 15 s for sph/equations.py) besides its tests. The six
# modules of issue 29 (regularisation.py to io/folder.py) take about 65 minutes more on both cores: a mutant of
# them costs some 15 s (io/folder.py) to 55 s (io/checkpoint.py, whose tests stop runs with signals), so each
# gets about 20 minutes of one core (measured: 64 minutes for the six with --jobs 2, on a machine shared with
# another test run).
SAMPLE = {
    "src/tlsph/sph/equations.py": 200,
    "src/tlsph/fe/solver.py": 80,
    "src/tlsph/time/integrate.py": 200,
    "src/tlsph/physics/materials.py": 150,
    "src/tlsph/physics/regularisation.py": 35,
    "src/tlsph/io/checkpoint.py": 22,
    "src/tlsph/driver/study.py": 24,
    "src/tlsph/sph/solver.py": 26,
    "src/tlsph/driver/runner.py": 40,
    "src/tlsph/io/folder.py": 60,
}

# module file: the only functions mutated there (None: the whole module)
DEFINITIONS: dict[str, set[str] | None] = {
    "src/tlsph/paper/rules.py": {"_grade", "judge_fe_localises", "judge_sph_spreads", "stress_hold_time",
                            "judge_waves_pass", "judge_width_grows_with_h", "spread_rule",
                            "judge_fixed_h_independent", "judge_four_h", "full_damage_time",
                            "judge_peak_falls_with_h", "judge_dissipation", "_rms", "nonlocal_row",
                            "closeness_ratio", "judge_sph_closer_to_nonlocal", "stable_criterion", "verdicts_for"},
}

_BIN = r"ReplaceBinaryOperator_(Add_Sub|Sub_Add|Mul_Div|Div_Mul|Pow_Mul|FloorDiv_Mul|Mod_FloorDiv|" \
       r"BitAnd_BitOr|BitOr_BitAnd|LShift_RShift|RShift_LShift)"
_CMP = r"ReplaceComparisonOperator_(Lt_LtE|LtE_Lt|Gt_GtE|GtE_Gt|Lt_GtE|GtE_Lt|Gt_LtE|LtE_Gt|Eq_NotEq|NotEq_Eq|" \
       r"Is_IsNot|IsNot_Is|In_NotIn|NotIn_In)"
_UNARY = r"ReplaceUnaryOperator_(USub_UAdd|UAdd_USub|Not_Nothing|Delete_Not)"
_OTHER = r"(AddNot|NumberReplacer|ReplaceTrueWithFalse|ReplaceFalseWithTrue|ReplaceAndWithOr|ReplaceOrWithAnd|" \
         r"ZeroIterationForLoop|ExceptionReplacer|ReplaceBreakWithContinue|ReplaceContinueWithBreak)"
KEEP = re.compile(rf"core/({_BIN}|{_CMP}|{_UNARY}|{_OTHER})$")


def _stem(module: str) -> str:
    return Path(module).relative_to("src/tlsph").with_suffix("").as_posix().replace("/", ".")


def _dependents(module: str) -> set[str]:
    """Dotted names (below tlsph) of the module and of every tlsph module importing it, directly or not."""
    src = REPO / "src" / "tlsph"
    imports: dict[str, set[str]] = {}
    for path in src.rglob("*.py"):
        name = path.relative_to(src).with_suffix("").as_posix().replace("/", ".")
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("tlsph"):
                base = node.module.removeprefix("tlsph").lstrip(".")
                deps.add(base)
                deps.update(f"{base}.{a.name}".lstrip(".") for a in node.names)
            elif isinstance(node, ast.Import):
                deps.update(a.name.removeprefix("tlsph.") for a in node.names if a.name.startswith("tlsph."))
        imports[name] = deps
    closure, grew = {_stem(module)}, True
    while grew:
        new = {m for m, deps in imports.items() if deps & closure} - closure
        closure |= new
        grew = bool(new)
    return closure


def _copy_tree(tree: Path) -> None:
    if tree.exists():
        shutil.rmtree(tree)
    tree.mkdir(parents=True)
    for name in ("src", "tests", "docs", "examples", "README.md", "pyproject.toml"):
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, tree / name, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
        else:
            shutil.copy2(src, tree / name)


def _copy_tests(tree: Path) -> None:
    """The tests as they are now into the tree (a retest or a resume runs them)."""
    shutil.rmtree(tree / "tests")
    shutil.copytree(REPO / "tests", tree / "tests", ignore=shutil.ignore_patterns("__pycache__"))


def test_one(module: str, tests: list[str]) -> int:
    """Run inside cosmic-ray for each mutant: drop the stale cached kernels, then the module's tests."""
    cache = Path(os.environ["NUMBA_CACHE_DIR"])
    # cached files are named <module file stem>.<function>-<line>.pyXY[.N].nb[ic]; module files of different
    # packages share no stem in tlsph except __init__, which holds no kernel
    stems = {d.rsplit(".", 1)[-1] for d in _dependents(module)}
    for f in cache.rglob("*.nb[ic]"):
        if f.name.split(".", 1)[0] in stems:
            f.unlink(missing_ok=True)
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--no-header", *tests]
    return subprocess.call(cmd)


def _filter(session: Path, module: str, cap: int | None) -> tuple[int, int]:
    """Mark every mutant outside KEEP (or outside DEFINITIONS, or outside the sample) as skipped; return (kept,
    all)."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    keep_defs = DEFINITIONS.get(module)
    total = 0
    kept_ids: list[str] = []
    number_seen: dict[tuple, int] = {}
    with use_db(str(session), WorkDB.Mode.open) as db:
        items = list(db.pending_work_items)
        skipped = []
        for item in items:
            total += 1
            m = item.mutations[0]
            ok = bool(KEEP.match(m.operator_name))
            if ok and keep_defs is not None:
                ok = m.definition_name in keep_defs
            if ok and m.operator_name == "core/NumberReplacer":
                # two mutants per literal (+1 and -1): keep the first
                key = (tuple(m.start_pos), tuple(m.end_pos))
                number_seen[key] = number_seen.get(key, 0) + 1
                ok = number_seen[key] == 1
            if ok:
                kept_ids.append(item.job_id)
            else:
                skipped.append(item.job_id)
        db.set_multiple_results(skipped, WorkResult(output="filtered", worker_outcome=WorkerOutcome.SKIPPED))
        if cap is not None and len(kept_ids) > cap:
            sample = set(random.Random(0).sample(kept_ids, cap))
            db.set_multiple_results([j for j in kept_ids if j not in sample],
                                    WorkResult(output="not sampled", worker_outcome=WorkerOutcome.SKIPPED))
    return len(kept_ids), total


def _counts(session: Path) -> tuple[int, int]:
    """(mutants kept by KEEP and DEFINITIONS, mutants generated) of a session."""
    con = sqlite3.connect(session)
    total = con.execute("select count(*) from work_items").fetchone()[0]
    filtered = con.execute("select count(*) from work_results where output = 'filtered'").fetchone()[0]
    return total - filtered, total


def _score(session: Path) -> dict[str, int]:
    con = sqlite3.connect(session)
    rows = con.execute("select worker_outcome, test_outcome, count(*) from work_results group by 1, 2").fetchall()
    out = {"killed": 0, "survived": 0, "incompetent": 0, "timeout": 0, "skipped": 0}
    for worker, test, n in rows:
        worker, test = (worker or "").lower(), (test or "").lower()
        if worker == "skipped":
            out["skipped"] += n
        elif worker == "abnormal":
            out["timeout"] += n
        elif test in out:
            out[test] += n
    return out


def run(module: str, timeout: float, full: bool, retest: bool = False, resume: bool = False) -> str:
    """Mutate ``module`` afresh, or (``retest``) run the survivors of its last session again against the tests as
    they are now (after tests were added for them; the module's source must be unchanged), or (``resume``) go on
    with the mutants of an interrupted session that have no result yet (a fresh start where there is none)."""
    stem = _stem(module)
    tree = OUT / f"tree-{stem}"
    session = OUT / f"{stem}.sqlite"
    missing = [t for t in TARGETS[module] if not (REPO / t).exists()]
    if missing:  # pytest would fail on every mutant, and each would count as killed
        raise SystemExit(f"mutate: {module}: test file(s) {missing} not found")
    resume = resume and session.exists() and (tree / module).exists()
    if resume:  # a mutant applied when the run was stopped is still in the file: the unmutated source back
        if (tree / module).read_bytes() != (REPO / module).read_bytes():
            shutil.copy2(REPO / module, tree / module)
        _copy_tests(tree)
    elif retest:
        if not session.exists() or (tree / module).read_bytes() != (REPO / module).read_bytes():
            return f"{module}: no session, or its source changed since: run it afresh"
        _copy_tests(tree)
        con = sqlite3.connect(session)
        con.execute("delete from work_results where lower(test_outcome) = 'survived'")
        con.commit()
        con.close()
    else:
        _copy_tree(tree)
        session.unlink(missing_ok=True)
    tests = " ".join(TARGETS[module])
    cfg = OUT / f"{stem}.toml"
    cfg.write_text(
        "[cosmic-ray]\n"
        f'module-path = "{module}"\n'
        f"timeout = {timeout}\n"
        "excluded-modules = []\n"
        f'test-command = "{sys.executable} {Path(__file__).resolve()} --test {module} {tests}"\n\n'
        "[cosmic-ray.distributor]\n"
        'name = "local"\n'
    )
    # GIT_CEILING_DIRECTORIES: the tree lies inside the checkout, whose commit and clean/dirty state the results
    # record; a commit or an edit there while the tests run changed that state between a checkpoint written by a
    # fixture and its resume in a child, and the resume was refused (a false kill, or a failed baseline)
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), NUMBA_CACHE_DIR=str(OUT / f"numba-cache-{stem}"),
               OPENBLAS_NUM_THREADS="1", NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1",
               GIT_CEILING_DIRECTORIES=str(OUT))
    log = (OUT / f"{stem}.log").open("a" if retest or resume else "w")
    t0 = time.perf_counter()
    if not (retest or resume):
        subprocess.run(["cosmic-ray", "init", str(cfg), str(session)], cwd=tree, env=env, check=True, stdout=log,
                       stderr=log)
        _filter(session, module, None if full else SAMPLE.get(module))
    # the unmutated tree must pass (the new tests too, on a retest)
    subprocess.run(["cosmic-ray", "baseline", str(cfg)], cwd=tree, env=env, check=True, stdout=log, stderr=log)
    kept, total = _counts(session)
    subprocess.run(["cosmic-ray", "exec", str(cfg), str(session)], cwd=tree, env=env, check=True, stdout=log,
                   stderr=log)
    wall = time.perf_counter() - t0
    s = _score(session)
    done = s["killed"] + s["survived"] + s["incompetent"] + s["timeout"]
    score = 100.0 * (done - s["survived"]) / max(done, 1)
    sampled = ", sampled" if done < kept else ""
    line = (f"{module}: {done} mutants ({total} generated, {kept} kept{sampled}), killed {s['killed']}, "
            f"incompetent {s['incompetent']}, timeout {s['timeout']}, survived {s['survived']}: "
            f"score {score:.1f} % in {wall:.0f} s")
    survivors = subprocess.run(["cr-report", "--surviving-only", "--show-diff", "--no-show-output", str(session)],
                               cwd=tree, env=env, capture_output=True, text=True).stdout
    (OUT / f"{stem}.txt").write_text(line + "\n\n" + survivors)
    return line


def main(argv: list[str]) -> int:
    if argv[:1] == ["--test"]:
        return test_one(argv[1], argv[2:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("modules", nargs="*", help=f"module files (default: all of {list(TARGETS)})")
    ap.add_argument("--jobs", type=int, default=2, help="modules mutated at the same time (default 2)")
    ap.add_argument("--full", action="store_true", help="every kept mutant, no sampling (many hours)")
    ap.add_argument("--retest", action="store_true",
                    help="run the survivors of the last session again against the current tests")
    ap.add_argument("--resume", action="store_true",
                    help="go on with the mutants of stopped sessions that have no result yet")
    # (300 s: the baseline of driver/study.py's tests with a cold numba cache passed 150 s on a loaded machine)
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per mutant before it counts as a timeout")
    args = ap.parse_args(argv)
    modules = args.modules or list(TARGETS)
    unknown = [m for m in modules if m not in TARGETS]
    if unknown:
        print(f"mutate: unknown module(s) {unknown}; choose from {list(TARGETS)}", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for line in pool.map(lambda m: run(m, args.timeout, args.full, args.retest, args.resume), modules):
            print(line, flush=True)
    print(f"{'retest' if args.retest else 'mutation'} of {len(modules)} module(s): {time.perf_counter() - t0:.0f} s")
    # every module's latest line, whichever run wrote it
    firsts = [(OUT / f"{_stem(m)}.txt") for m in TARGETS]
    (OUT / "summary.md").write_text("".join(f"- {p.read_text().splitlines()[0]}\n" for p in firsts if p.exists()))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
