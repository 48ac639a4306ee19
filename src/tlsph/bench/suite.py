"""The fixed suite of ``tlsph bench`` and running it: the cases, the profiled case, the whole run timed to its end,
the hardware rates, a cold compile and the LAMMPS comparison, each job in a fresh process
(:mod:`tlsph.bench.child`); the result is the dict that BENCHMARKS.md is rendered from
(:func:`tlsph.bench.render.render_markdown`) and that ``--json`` writes.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable

from tlsph.bench import lammps as lmp
from tlsph.bench.child import spawn
from tlsph.bench.costs import add_floors
from tlsph.bench.machine import loadavg, machine_info
from tlsph.bench.timing import ELASTIC
from tlsph.errors import InputError
from tlsph.log import info as log_info
from tlsph.plan import cases

SCHEMA = 3  # 2: the whole run to its end (``solution``), steps and SIMD targets of both codes; 3: the 2D body rows
# (their element and cells, element rates), profiles split into pair and particle passes, ``nonlocal_weights``

# the keys every case row has, in table order; rows carry more (see :func:`tlsph.bench.child.case_job`)
ROW_KEYS = ("case", "method", "dimension", "particles", "n_free", "n_driven", "n_ghost", "pairs", "threads", "steps",
            "setup_s", "jit_s", "loop_s_median", "loop_s_min", "loop_s_max", "particle_steps_per_s",
            "ns_per_pair_step", "peak_rss_mb", "bytes_per_pair")


@dataclass(frozen=True)
class BenchCase:
    name: str  # row label
    spec: str  # built-in case
    overrides: dict = field(default_factory=dict)
    steps: int = 30
    repeats: int = 3
    note: str = ""
    # a body case: the overrides (on top of ``overrides``) that make it tiny for the warm-up, so that the kernels
    # of its own run (element, conditions, probes, regularisation) are compiled or loaded before the timed set-up;
    # empty: the tiny bar of the method and dimension (:data:`tlsph.bench.timing.TINY`)
    warm: dict = field(default_factory=dict)


@dataclass(frozen=True)
class WeightsCase:
    """The build of the nonlocal weights (:func:`tlsph.physics.regularisation.body_weights`) over the centres of
    an ``nx`` x ``ny`` grid of cells of size ``dx`` (the integration points of a rectangle of one-point quad4
    cells) at nonlocal length ``length`` (gauss, truncated at 3 l)."""

    name: str
    nx: int
    ny: int
    dx: float  # [mm]
    length: float  # [mm]
    repeats: int = 3

    @property
    def points(self) -> int:
        return self.nx * self.ny


@dataclass(frozen=True)
class RunCase:
    """A whole run, to the end of the case's own schedule (its time to solution)."""

    name: str
    spec: str
    overrides: dict = field(default_factory=dict)
    repeats: int = 3

    @property
    def command(self) -> str:
        """The ``tlsph run`` command of this run."""
        return " ".join(["tlsph run", self.spec, *(f"--set {k}={v}" for k, v in self.overrides.items())])


def _case(name, spec, extra=None, steps=30, repeats=3, note="", warm=None):
    return BenchCase(name, spec, {**ELASTIC, **(extra or {})}, steps, repeats, note, dict(warm or {}))


# The 2D L panel (tlsph.plan.cases: lpanel-*, plane stress, t = 100 mm), elastic as the bars: SPH at dp 5 and 2.5 mm
# (lambda 1.3 as the cases, and at h/dp = 2, 44 neighbours inside, the 3D bar's comparison), explicit FE on quad4
# and tri3 meshes of the shape's cell size 5 and 2.5 mm (`body.parameters`), and the nonlocal FE average on the
# 2.5 mm quad4 mesh (damage-linear with l = 5 mm = 2 h_e, its weights applied in every step; no point damages in the
# benchmarked steps). Each warms up on a coarse copy of itself (dp 20 mm; cells of 50 mm).
_SPH_WARM = {"body.dp": 20.0, "body.parameters": {"size": 40.0}}
_NONLOCAL = {"solver.regularisation": "nonlocal", "material.model": "damage-linear", "material.nonlocal_length": 5.0}


def _fe_mesh(size: float, quads: bool) -> dict:
    return {"body.parameters": {"size": size, "quads": quads}}


def _fe_warm(quads: bool, nonlocal_: bool = False) -> dict:
    return {**_fe_mesh(50.0, quads), **({"material.nonlocal_length": 20.0} if nonlocal_ else {})}


BODY_SUITE = (
    _case("lpanel-sph-dp5", "lpanel-sph-elastic", steps=50, repeats=5, note="L panel, dp 5 mm, lambda 1.3",
          warm=_SPH_WARM),
    _case("lpanel-sph-dp2.5", "lpanel-sph-elastic-fine", steps=30, repeats=5, note="L panel, dp 2.5 mm, lambda 1.3",
          warm=_SPH_WARM),
    _case("lpanel-sph-dp2.5-h2", "lpanel-sph-elastic-fine", {"solver.lambda": 2.0}, steps=30, repeats=5,
          note="L panel, dp 2.5 mm, h/dp 2", warm={**_SPH_WARM, "solver.lambda": 2.0}),
    _case("lpanel-fe-quad4-5", "lpanel-fe-elastic", _fe_mesh(5.0, True), steps=50, repeats=3,
          note="L panel, quad4 of 5 mm", warm=_fe_warm(True)),
    _case("lpanel-fe-quad4-2.5", "lpanel-fe-elastic", _fe_mesh(2.5, True), steps=50, repeats=3,
          note="L panel, quad4 of 2.5 mm", warm=_fe_warm(True)),
    _case("lpanel-fe-tri3-5", "lpanel-fe-elastic", _fe_mesh(5.0, False), steps=50, repeats=3,
          note="L panel, tri3 of 5 mm", warm=_fe_warm(False)),
    _case("lpanel-fe-tri3-2.5", "lpanel-fe-elastic", _fe_mesh(2.5, False), steps=50, repeats=3,
          note="L panel, tri3 of 2.5 mm", warm=_fe_warm(False)),
    _case("lpanel-fe-nl-quad4-2.5-l5", "lpanel-fe-elastic", {**_fe_mesh(2.5, True), **_NONLOCAL}, steps=50,
          repeats=3, note="L panel, quad4 of 2.5 mm, nonlocal damage l = 5 mm", warm=_fe_warm(True, True)),
)
_BODY = {c.name: c for c in BODY_SUITE}

# 3D explicit FE (issue 34): the paper's bar as 201 x 11 x 11 hex8 cells (bar3d-fe-hex8) and the same grid split into
# six tet4 each, elastic; each warms up on a 21 x 3 x 3 copy of itself.
_BAR3D = dict(cases.get("bar3d-fe-hex8").data["body"]["parameters"])


def _bar3d(hexes: bool, coarse: bool = False) -> dict:
    counts = {"nx": 21.0, "ny": 3.0, "nz": 3.0} if coarse else {}
    return {"body.parameters": {**_BAR3D, "hexes": hexes, **counts}}


SOLID_SUITE = (
    _case("bar3d-fe-hex8", "bar3d-fe-hex8", _bar3d(True), steps=30, repeats=3,
          note="the 3D bar, 201 x 11 x 11 hex8", warm=_bar3d(True, True)),
    _case("bar3d-fe-tet4", "bar3d-fe-hex8", _bar3d(False), steps=30, repeats=3,
          note="the 3D bar, 201 x 11 x 11 x 6 tet4", warm=_bar3d(False, True)),
)


# Full suite: the paper's 3D bars (Table 4-2) at lambda 1.3 and the finest at lambda 3.25 (experiment 2), the 1D bar
# at its paper resolution and at 1e5 and 1e6 particles, the FE bar at 201 and 1e6 elements (a fixed 50 steps) and
# the nonlocal FE bar (its weights are applied in every step, elastic or not), all elastic; the 2D L panel
# (BODY_SUITE).
FULL_SUITE = (
    _case("sph-3d-101", "sph-3d-101", steps=30, repeats=5, note="lambda 1.3"),
    _case("sph-3d-151", "sph-3d-151", steps=30, repeats=5, note="lambda 1.3"),
    _case("sph-3d-201", "sph-3d-201", steps=30, repeats=5, note="lambda 1.3 (the LAMMPS bar)"),
    _case("sph-3d-201-lam3.25", "sph-3d-201", {"solver.lambda": 3.25}, steps=10, repeats=3, note="lambda 3.25"),
    _case("sph-1d-201", "sph-1d-201", steps=50, repeats=5, note="lambda 1.3"),
    _case("sph-1d-1e5", "sph-1d-201", {"geometry.n_x": 100_000}, steps=50, repeats=3, note="1e5 particles"),
    _case("sph-1d-1e6", "sph-1d-201", {"geometry.n_x": 1_000_000}, steps=50, repeats=3, note="1e6 particles"),
    _case("fe-201", "fe-201", steps=50, repeats=5, note=""),
    _case("fe-1e6", "fe-201", {"geometry.n_x": 1_000_000}, steps=50, repeats=3, note="1e6 elements"),
    _case("nl-fe-801-l2.5", "nl-fe-801-l2.5", steps=50, repeats=5, note="nonlocal damage l = 2.5 mm"),
    *BODY_SUITE,
    *SOLID_SUITE,
)
# Quick suite (under 3 minutes): the smallest and the largest lambda-1.3 3D bar, 1D at 201 and 1e5, FE at 201 and
# 1e6 (20 steps there), the coarse L panel by SPH and by quad4, fewer steps and 3 repeats; no whole run, no weights'
# build.
QUICK_SUITE = (
    _case("sph-3d-101", "sph-3d-101", steps=20, repeats=3, note="lambda 1.3"),
    _case("sph-3d-201", "sph-3d-201", steps=10, repeats=3, note="lambda 1.3 (the LAMMPS bar)"),
    _case("sph-1d-201", "sph-1d-201", steps=50, repeats=3, note="lambda 1.3"),
    _case("sph-1d-1e5", "sph-1d-201", {"geometry.n_x": 100_000}, steps=50, repeats=3, note="1e5 particles"),
    _case("fe-201", "fe-201", steps=50, repeats=3, note=""),
    _case("fe-1e6", "fe-201", {"geometry.n_x": 1_000_000}, steps=20, repeats=3, note="1e6 elements"),
    _case("nl-fe-801-l2.5", "nl-fe-801-l2.5", steps=50, repeats=3, note="nonlocal damage l = 2.5 mm"),
    replace(_BODY["lpanel-sph-dp5"], steps=20, repeats=3),
    replace(_BODY["lpanel-fe-quad4-5"], steps=50, repeats=3),
)
PROFILE_CASE = "sph-3d-201"  # the case whose step is split per kernel (at every thread count)
PROFILE_STEPS = {True: 10, False: 20}  # quick, full
# (case, threads): where the per-particle kernels dominate; the 2D SPH step at h/dp = 2 (its pair passes against the
# 3D bar's, at each thread count); the nonlocal FE average's share of a 2D FE step
EXTRA_PROFILES_FULL = (("sph-1d-1e6", 1), ("lpanel-sph-dp2.5-h2", 1), ("lpanel-sph-dp2.5-h2", 2),
                       ("lpanel-fe-nl-quad4-2.5-l5", 1))
EXTRA_PROFILE_STEPS = 10
# the nonlocal weights' build (issue 31): 1e5 integration points at l = 2 h_e (full suite, one thread: the build
# is scipy's k-d tree and numpy, one thread whatever numba's count)
WEIGHTS_CASE = WeightsCase("weights-1e5-l2h", nx=400, ny=250, dx=1.0, length=2.0, repeats=3)
LAMMPS_CASE = "sph-3d-201"  # the bar of benchmarks/lammps/bar.in
# the paper-resolution elastic run to its end, next to LAMMPS running bar.in to the same time (full suite)
SOLUTION_RUN = RunCase("sph-3d-201", "sph-3d-201", dict(ELASTIC), repeats=3)


# -- one job each --------------------------------------------------------------------------------------------------


def run_case(case: BenchCase, threads: int, timeout: float = 1200.0) -> dict:
    """One row: ``case`` at ``threads`` numba threads, in a fresh process."""
    job = {"mode": "case", "name": case.name, "spec": case.spec, "overrides": case.overrides, "steps": case.steps,
           "repeats": case.repeats, "threads": threads, "note": case.note, "warm": case.warm}
    row = spawn(job, threads, timeout)
    if "error" in row:
        row = {"case": case.name, "threads": threads, "steps": case.steps, "spec": case.spec,
               "overrides": case.overrides, "error": row["error"]}
    return row


def run_profile(case: BenchCase, threads: int, steps: int) -> dict:
    job = {"mode": "profile", "name": case.name, "spec": case.spec, "overrides": case.overrides, "steps": steps,
           "threads": threads, "warm": case.warm}
    out = spawn(job, threads)
    out.setdefault("case", case.name)
    out.setdefault("threads", threads)
    return out


def run_solution(run: RunCase, threads: int, timeout: float = 1800.0) -> dict:
    """The whole run at ``threads`` numba threads, in a fresh process."""
    job = {"mode": "solution", "name": run.name, "spec": run.spec, "overrides": run.overrides,
           "repeats": run.repeats, "threads": threads}
    out = spawn(job, threads, timeout)
    out.setdefault("case", run.name)
    out.setdefault("threads", threads)
    return out


def run_weights(case: WeightsCase, threads: int = 1, timeout: float = 600.0) -> dict:
    """The nonlocal weights' build of ``case``, in a fresh process."""
    job = {"mode": "weights", "name": case.name, "nx": case.nx, "ny": case.ny, "dx": case.dx,
           "length": case.length, "repeats": case.repeats, "threads": threads}
    out = spawn(job, threads, timeout)
    out.setdefault("name", case.name)
    out.setdefault("threads", threads)
    out.setdefault("points", case.points)
    return out


def run_hardware(threads: int, mbytes: int = 400) -> dict:
    out = spawn({"mode": "hardware", "threads": threads, "mbytes": mbytes}, threads,
                env_extra={"OPENBLAS_NUM_THREADS": str(threads)})
    out.setdefault("threads", threads)
    return out


def run_jit_cold(method: str, dimension: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="tlsph-numba-cold-") as tmp:
        out = spawn({"mode": "jit_cold", "method": method, "dimension": dimension}, 1,
                    env_extra={"NUMBA_CACHE_DIR": tmp})
    out.setdefault("method", method)
    return out


def parse_threads(text: str | None) -> list[int]:
    """``--thread-counts N[,M]``: positive integers, sorted, each once (default 1,2)."""
    if text is None:
        return [1, 2]
    try:
        out = [int(s) for s in str(text).split(",") if s.strip()]
    except ValueError:
        out = []
    if not out or any(t < 1 for t in out):
        raise InputError("--thread-counts", text, "must be positive integers separated by commas, e.g. 1,2")
    return sorted(dict.fromkeys(out))


def command(quick: bool, threads: list[int]) -> str:
    """The ``tlsph bench`` command that runs this suite."""
    return "tlsph bench" + (" --quick" if quick else "") + f" --thread-counts {','.join(map(str, threads))}"


# -- the suite -----------------------------------------------------------------------------------------------------


def run_suite(quick: bool = False, threads: list[int] | None = None, cases: tuple[BenchCase, ...] | None = None,
              profile: bool = True, lammps: bool = True, hardware: bool = True, jit_cold: bool | None = None,
              solution: bool | None = None, weights: bool | None = None,
              log: Callable[[str], None] | None = None) -> dict:
    """Run the suite; returns the result (``meta``, ``hardware``, ``rows``, ``profiles``, ``lammps``,
    ``solution``, ``jit_cold``, ``nonlocal_weights``). ``solution`` (default: the full suite) times
    :data:`SOLUTION_RUN` to its end and, with ``lammps``, LAMMPS to the same time; ``weights`` (default: the full
    suite) times the nonlocal weights' build :data:`WEIGHTS_CASE`."""
    log = log or log_info
    threads = threads or [1, 2]
    cases = cases if cases is not None else (QUICK_SUITE if quick else FULL_SUITE)
    jit_cold = (not quick) if jit_cold is None else jit_cold
    solution = (not quick) if solution is None else solution
    weights = (not quick) if weights is None else weights
    t_start = time.perf_counter()
    meta = {"schema": SCHEMA, "quick": quick, "threads": threads,
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "command": command(quick, threads),
            "loadavg_start": loadavg(), "machine": machine_info()}
    result: dict[str, Any] = {"meta": meta, "hardware": {}, "rows": [], "profiles": [], "lammps": None,
                              "solution": None, "jit_cold": [], "nonlocal_weights": []}
    jobs: list[tuple[str, Callable[[], Any]]] = []
    if hardware:
        for t in threads:
            jobs.append((f"hardware, {t} thread(s)",
                         lambda t=t: result["hardware"].__setitem__(str(t), run_hardware(t))))
    for c in cases:
        for t in threads:
            jobs.append((f"{c.name}, {t} thread(s)", lambda c=c, t=t: result["rows"].append(run_case(c, t))))
        if lammps and c.name == LAMMPS_CASE:  # right after tlsph's rows of the same bar
            jobs.append(("LAMMPS", lambda c=c: result.__setitem__(
                "lammps", lmp.run_lammps(c.steps, 2 if quick else 5, c.repeats))))
    if solution:
        run = SOLUTION_RUN
        result["solution"] = {"case": run.name, "spec": run.spec, "overrides": run.overrides,
                              "command": run.command, "rows": [], "lammps": None}
        for t in threads:
            jobs.append((f"{run.name} to its end, {t} thread(s)",
                         lambda t=t: result["solution"]["rows"].append(run_solution(run, t))))
        if lammps:
            jobs.append(("LAMMPS to the same time", lambda: result["solution"].__setitem__(
                "lammps", lmp.run_lammps_to(result["solution"]["rows"], result["lammps"]))))
    by_name = {c.name: c for c in cases}
    if profile and PROFILE_CASE in by_name:
        for t in threads:
            jobs.append((f"profile {PROFILE_CASE}, {t} thread(s)", lambda t=t: result["profiles"].append(
                run_profile(by_name[PROFILE_CASE], t, PROFILE_STEPS[quick]))))
        if not quick:
            for name, t in EXTRA_PROFILES_FULL:
                if name in by_name and t in threads:
                    jobs.append((f"profile {name}, {t} thread(s)", lambda name=name, t=t: result["profiles"].append(
                        run_profile(by_name[name], t, EXTRA_PROFILE_STEPS))))
    if weights:
        wc = WEIGHTS_CASE
        jobs.append((f"nonlocal weights' build, {wc.points:,} points", lambda: result["nonlocal_weights"].append(
            run_weights(wc, 1))))
    if jit_cold:
        for method, dim in (("sph", 3), ("fe", 1)):
            jobs.append((f"cold compile {method}", lambda m=method, d=dim: result["jit_cold"].append(
                run_jit_cold(m, d))))
    for i, (label, fn) in enumerate(jobs, 1):
        t0 = time.perf_counter()
        fn()
        log(f"[{i}/{len(jobs)}] {label}: {time.perf_counter() - t0:.1f} s")
    add_floors(result["rows"], result["hardware"])
    lmp.compare_rates(result["lammps"], result["rows"], LAMMPS_CASE)
    meta["loadavg_end"] = loadavg()
    meta["wall_s"] = time.perf_counter() - t_start
    return result
