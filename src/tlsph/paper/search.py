"""The search: the h at which SPH regularises like a material of characteristic length L, found by real
calibrations, where no mapping covers the case (L outside its range, another material, velocity, SPH setting or
criterion).

:func:`search`: SPH runs at trial h, each calibrated against the nonlocal FE reference of the base config's
material and load (cached), bracketed and then refined by regula falsi on log h (bisection where it stalls), at
most a stated number of SPH runs. The choice of the next trial is :func:`next_trial`, a pure function of the runs
so far and the lattice (:class:`Lattice`).

Units: mm, tonne, s, N, MPa, mJ; energies per mm^2 of cross-section; times in L/c_e.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tlsph import log
from tlsph.config import Config, load_config
from tlsph.driver.runner import run_cached
from tlsph.errors import InputError
from tlsph.io.folder import open_run
from tlsph.paper.calibrate import (
    CRITERIA, DEFAULT_CRITERION, DEFAULT_ROOT, Calibration, Reference, Uncertainty, tkey, calibrate,
    check_reference, search_bar,
)
from tlsph.paper.mapping import assumed_overrides, dissipation_check, line_point
from tlsph.plan.paper import DEFAULT_MESH, GRID, REPORT_TIME, SPACINGS, cached_run_dir, sph_case

SEARCH_MAX_RUNS = 8  # SPH runs a search may make (tlsph calibrate --max-runs)
SEARCH_TOL = 0.02  # a search stops when |l - L| <= this fraction of L


# -- the search: h by real calibrations where no mapping covers the case -------------------------------------------


def base_config(spec: str | None, overrides: list[str] | dict | None = None) -> Config:
    """The base config of a search or a check: a case, a TOML file or a run folder (its config), with ``--set``
    overrides."""
    p = Path(spec) if spec is not None else None
    if p is not None and ((p / "summary.json").is_file() or (p / "result.h5").is_file()):
        return load_config(open_run(p).config, overrides)
    return load_config(spec, overrides)


def mapping_bar(mapping: dict[str, Any], dimension: int, overrides: list[str] | dict | None = None) -> Config:
    """The SPH bar a mapping assumes (the paper's finest bar of ``dimension`` D, 1, 2 or 3, with its settings), with the
    user's ``--set`` overrides over it."""
    cfg = load_config(sph_case(dimension, max(SPACINGS)), assumed_overrides(mapping["assumes"]))
    return load_config(cfg, overrides) if overrides else cfg


@dataclass
class SearchStep:
    """One SPH run of a search: its lattice, its h [mm] and the calibrated l [mm] (None: outside the grid;
    ``side`` then says which way: -1 below L, +1 above)."""

    n_x: int
    dp: float
    h: float
    l: float | None
    side: int
    folder: str
    reused: bool = False


@dataclass
class SearchResult:
    material_length: float
    dimension: int
    criterion: str
    mesh: int
    held: str  # "lambda" or "dp": what the search keeps fixed
    held_value: float  # lambda, or the dp of the lattice, length/n_x [mm] (the nearest to the dp given)
    max_runs: int
    tolerance: float
    steps: list[SearchStep]
    converged: bool
    why: str  # how the search ended
    best: SearchStep | None = None
    calibration: Calibration | None = None
    check: dict[str, Any] = field(default_factory=dict)
    uncertainty: Uncertainty | None = None

    @property
    def runs(self) -> int:
        return len(self.steps)

    def as_dict(self) -> dict[str, Any]:
        b = self.best
        return {
            "material_length": self.material_length, "dimension": self.dimension, "criterion": self.criterion,
            "mesh": self.mesh, "held": self.held, "held_value": self.held_value, "max_runs": self.max_runs,
            "tolerance": self.tolerance,
            "sph_runs": self.runs, "converged": self.converged, "why": self.why,
            "h": b.h if b else None, "dp": b.dp if b else None, "n_x": b.n_x if b else None,
            "lambda": b.h / b.dp if b else None, "l": b.l if b else None,
            "steps": [asdict(st) for st in self.steps],
            "calibration": self.calibration.as_dict() if self.calibration else None, "check": self.check,
            "uncertainty": self.uncertainty.as_dict() if self.uncertainty else None,
        }


def _first_guess(mapping: dict[str, Any] | None, L: float, dimension: int, dp: float | None,
                 lam: float | None) -> float:
    """A first h [mm]: the mapping's line (outside its range too: only a start), else l/h = 1."""
    f = (mapping or {}).get("fits", {}).get(str(dimension))
    if f:
        h = line_point(f["fit"], L, dp, lam)[1]
        if h > 0 and math.isfinite(h):
            return h
    return L


@dataclass(frozen=True)
class Lattice:
    """The (n_x, h) a search may try on a bar of ``length`` [mm]: with ``lam`` held, h = lam length/n_x and
    n_x >= :attr:`n_min` (the support 2h fits in half the bar); with ``dp`` held, n_x = round(length/dp) and h in
    [length/n_x, length/4], to 6 digits."""

    length: float
    lam: float | None = None
    dp: float | None = None

    @property
    def h_max(self) -> float:
        return self.length / 4  # the kernel support 2h fits in half the bar

    @property
    def n_fixed(self) -> int:
        return max(3, round(self.length / self.dp))

    @property
    def h_min(self) -> float:
        return self.length / self.n_fixed

    @property
    def n_min(self) -> int:
        return max(3, math.ceil(4 * self.lam - 1e-9))

    def snap(self, h: float) -> tuple[int, float]:
        """The lattice's (n_x, h) nearest h, inside the bounds."""
        if self.dp is not None:
            return self.n_fixed, float(f"{min(max(h, self.h_min), self.h_max):.6g}")
        n = max(self.n_min, round(self.lam * self.length / h))
        return n, self.lam * self.length / n


@dataclass
class Bracket:
    """What a search knows of L so far: ``lo`` the run of largest h with l < L, ``hi`` the run of smallest h with
    l > L, ``moved`` the end the last refinement moved (-1 lo, +1 hi, 0 none)."""

    lo: SearchStep | None = None
    hi: SearchStep | None = None
    moved: int = 0

    @property
    def closed(self) -> bool:
        return self.lo is not None and self.hi is not None


def next_trial(steps: list[SearchStep], L: float, lattice: Lattice, bracket: Bracket) -> tuple[int, float]:
    """The next (n_x, h) of a search after ``steps`` (the runs so far, the last one just made), on ``lattice``;
    ``bracket`` is updated with the last run. No SPH run: a pure step. l grows with h: until L is bracketed it
    steps along the secant of the last two runs, else by L/l (2x or 0.5x for a run outside the grid), at most a
    factor 2 and at least one whole particle; once bracketed, regula falsi on log h (bisection where it lands
    within 5 % of an end, or when the same end moved twice running), then the nearest untried particle count
    strictly inside the bracket where the lattice rounds back onto a run. A returned (n_x, h) already among
    ``steps`` means the lattice has nothing new to try."""
    st = steps[-1]
    tried = {(x.n_x, x.h) for x in steps}
    end = 0
    if st.side < 0 and (bracket.lo is None or st.h > bracket.lo.h):
        bracket.lo, end = st, -1
    elif st.side > 0 and (bracket.hi is None or st.h < bracket.hi.h):
        bracket.hi, end = st, 1
    lo, hi = bracket.lo, bracket.hi
    lam, length = lattice.lam, lattice.length
    if lo is not None and hi is not None:  # bracketed: regula falsi on log h, or bisection
        xa, xb = math.log(lo.h), math.log(hi.h)
        x = 0.5 * (xa + xb)
        if lo.l is not None and hi.l is not None and not (end != 0 and end == bracket.moved):
            fa, fb = lo.l - L, hi.l - L
            xr = (xa * fb - xb * fa) / (fb - fa)
            if xa + 0.05 * (xb - xa) < xr < xb - 0.05 * (xb - xa):
                x = xr
        bracket.moved = end
        h_try = math.exp(x)
        n_x, h = lattice.snap(h_try)
        if (n_x, h) in tried and lattice.dp is None:  # the nearest whole particle count strictly inside the bracket
            inside = range(min(lo.n_x, hi.n_x) + 1, max(lo.n_x, hi.n_x))
            if len(inside):
                n_x = min(inside, key=lambda n: abs(lam * length / n - h_try))
                h = lam * length / n_x
        return n_x, h
    # not bracketed: along the secant of the last two runs, else by L/l; at most a factor 2
    known = [x for x in steps if x.l is not None]
    if st.l is None:
        h_try = st.h * (2.0 if st.side < 0 else 0.5)
    elif len(known) >= 2 and known[-1].l != known[-2].l and known[-1] is st:
        p, q = known[-2], known[-1]
        slope = (q.l - p.l) / (q.h - p.h)
        h_try = q.h + (L - q.l) / slope if slope > 0 else q.h * L / q.l
    else:
        h_try = st.h * L / st.l
    factor = min(2.0, max(0.5, h_try / st.h))
    if abs(factor - 1) < 0.01:  # a step the lattice could swallow: one whole particle at least
        factor = 1.01 if st.side < 0 else 0.99
    n_x, h = lattice.snap(st.h * factor)
    if (n_x, h) == (st.n_x, st.h) and lattice.dp is None:
        n_x = st.n_x - 1 if st.side < 0 else st.n_x + 1  # l grows with h, h falls with n_x
        n_x, h = lattice.snap(lam * length / max(n_x, lattice.n_min))
    return n_x, h


def search(base: Config, material_length: float, dimension: int = 1, dp: float | None = None,
           lam: float | None = None, criterion: str = DEFAULT_CRITERION, mesh: int = DEFAULT_MESH,
           root: str | Path = DEFAULT_ROOT, max_runs: int = SEARCH_MAX_RUNS, tol: float = SEARCH_TOL,
           mapping: dict[str, Any] | None = None, jobs: int = 1) -> SearchResult:
    """The h at which the SPH bar of ``base`` (its material, load, SPH settings) regularises like a material of
    characteristic length L = ``material_length`` [mm], by real calibrations.

    With ``lam`` held (h = lam dp, dp = length/n_x on the bar's lattice) or ``dp`` held (n_x = round(length/dp),
    h free in [dp, length/4]), each trial h is run (SPH, ``root/search-<dim>d-n<n_x>-h<h>-<hash>``, reused when
    complete) and calibrated (:func:`calibrate`, criterion ``criterion``) against the nonlocal FE reference of
    ``base``'s material and load (``mesh`` elements, its grid run once and cached in ``root``). l grows with h: from
    a first h (the mapping's line, extrapolated, or l/h = 1) it steps (by L/l, then along the secant, at most a
    factor 2) until L is bracketed, then refines by regula falsi on log h, bisecting when the same end moves twice
    running; it stops when |l - L| <= ``tol`` L, when the lattice has no h between the bracket's ends, when h
    reaches its bound, or after ``max_runs`` SPH runs. The run whose l is nearest L is the verifying run: its damage
    dissipation against the nonlocal FE bar at l = L (``check``) and its :class:`Uncertainty` (|l - L|, the
    criteria's spread, the drift)."""
    if criterion not in CRITERIA:
        raise InputError("--criterion", criterion, f"must be one of {', '.join(CRITERIA)}")
    if (dp is None) == (lam is None):
        raise InputError("--dp", dp, "give exactly one of --dp DP [mm] or --lambda LAM")
    if isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 1:
        raise InputError("--max-runs", max_runs, "must be an integer >= 1 (SPH runs the search may make)")
    if not GRID[0] <= material_length <= GRID[-1]:
        raise InputError("--material-length", material_length,
                         f"lies outside the lengths the calibration reaches, [{GRID[0]:g}, {GRID[-1]:g}] mm (the grid "
                         "of the nonlocal FE reference)")
    if dp is not None and not dp > 0:
        raise InputError("--dp", dp, "must be > 0 [mm]")
    if lam is not None and not lam >= 1:
        raise InputError("--lambda", lam, "must be >= 1")
    check_reference(base, "base")
    L, length = material_length, base.geometry.length
    lattice = Lattice(length, lam, dp)
    n0, h0 = lattice.snap(_first_guess(mapping, L, dimension, None if dp is None else lattice.h_min, lam))
    check_reference(search_bar(base, dimension, n0, h0), "base")  # in its dimension: lateral motion, symmetry
    root = Path(root)
    ref = Reference(base, mesh, root)
    ref.run_all(GRID, jobs)
    steps: list[SearchStep] = []
    cals: dict[tuple[int, float], Calibration] = {}

    def run_at(n_x: int, h: float) -> SearchStep | str:
        """The trial's step, or why it has none (its SPH run failed)."""
        cfg = search_bar(base, dimension, n_x, h)
        folder = root / cached_run_dir(cfg.case, cfg.hash)
        res = run_cached(cfg, None, folder)
        if res.summary.get("status") != "complete":
            return (f"the SPH run at n_x = {n_x}, h = {h:.4g} mm ({folder}) {res.summary.get('status')}: "
                    f"{res.summary.get('error')}")
        cal = calibrate(res, criterion, mesh, ref=ref)
        ell = cal.length
        if ell is None:  # outside the grid: below its first length or above its last
            side = -1 if cal.target[criterion][tkey(REPORT_TIME)] < ref.value(GRID[0], criterion, REPORT_TIME) else 1
        else:
            side = -1 if ell < L else 1
        st = SearchStep(n_x, length / n_x, h, ell, side, str(folder), bool(res.reused))
        steps.append(st)
        cals[(n_x, h)] = cal
        log.info(f"search run {len(steps)} of at most {max_runs}: n_x = {n_x}, dp = {st.dp:.4g} mm, h = {h:.4g} mm: "
                 + (f"l = {ell:.4g} mm ({100 * (ell - L) / L:+.1f} % of L)" if ell is not None else
                    f"l {'below' if side < 0 else 'above'} the grid"))
        return st

    bracket = Bracket()
    converged, why = False, ""
    n_x, h = n0, h0
    while True:
        if (n_x, h) in cals:
            why = ("the lattice has no h between the bracket's ends" if bracket.closed
                   else f"h reached its bound ({h:.4g} mm) without bracketing L")
            break
        st = run_at(n_x, h)
        if isinstance(st, str):  # a failed trial ends the search: the runs made so far are its answer
            why = st
            log.notice(f"search stopped: {why}")
            break
        if st.l is not None and abs(st.l - L) <= tol * L:
            converged, why = True, f"|l - L| <= {tol:g} L"
            break
        if len(steps) >= max_runs:
            why = f"the budget of {max_runs} SPH runs is spent"
            break
        n_x, h = next_trial(steps, L, lattice, bracket)
    known = [x for x in steps if x.l is not None]
    best = min(known, key=lambda x: abs(x.l - L)) if known else None
    out = SearchResult(L, dimension, criterion, int(mesh), "dp" if dp is not None else "lambda",
                       lattice.h_min if dp is not None else lam, max_runs, tol, steps, converged, why, best)
    if best is not None:
        cal = cals[(best.n_x, best.h)]
        out.calibration = cal
        out.check = dissipation_check(open_run(best.folder), ref, L, criterion)
        out.uncertainty = cal.uncertainty(abs(best.l - L), "search residual",
                                          "the search's |l - L| at the verifying run")
    return out


