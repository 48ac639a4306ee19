"""``tlsph calibrate``: the characteristic length l of nonlocal damage at which SPH regularises like it.

The paper's thesis (Vignjevic et al. 2014, Section 3.1): SPH acts as a nonlocal integral regularisation, so "the
SPH smoothing length should be linked to the material characteristic length". This module makes the link a
number. The reference is the nonlocal FE solution (:mod:`tlsph.physics.regularisation`; Gaussian weight, 801 elements by
default, converged: see docs/nonlocal.md).

* :class:`Reference`: the nonlocal FE runs of one material and load (:func:`nonlocal_config`), cached;
  :func:`check_reference`: what the reference assumes (uniaxial strain, a damage material, driven end layers
  as thick as the kernel support); a run that differs is refused, naming the key.
* :func:`calibrate`: for one SPH run, the l at which the nonlocal FE bar dissipates the same damage energy at the
  report time (criterion ``energy``, the default) or has the same ``width_half`` (criterion ``width_half``). Both
  measures grow with l, so the root is bracketed on a fixed grid of lengths (:data:`tlsph.plan.paper.GRID`, 0.5 to 16
  mm, shared by every calibration, each FE run cached in its own folder) and refined by regula falsi (Illinois) on
  real runs to a relative tolerance of 1e-3. The other criterion, and both criteria at the ends of the drift window
  (:data:`WINDOW`), are read off the grid by interpolation, linear in log l.
* :class:`Uncertainty`: the parts of the uncertainty of l (residual, the spread between the criteria, the drift
  over the window) and their root-sum-square, an indicative total (not a confidence interval).
* :func:`load_run`: the run to calibrate (a folder, or a case run after the checks that need only its config).

The mapping l = a h + b dp + c and its inverse are :mod:`tlsph.paper.mapping`; the search of h by real
calibrations is :mod:`tlsph.paper.search`.

Units: mm, tonne, s, N, MPa, mJ; energies per mm^2 of cross-section; times in L/c_e.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tlsph import log
from tlsph.config import Config, derive, load_config
from tlsph.driver.runner import run_cached
from tlsph.driver.study import RunSpec, run_specs
from tlsph.errors import InputError, StudyError
from tlsph.io.folder import open_run
from tlsph.io.result import Result
from tlsph.plan import cases
from tlsph.plan.paper import (  # the calibration's place in the study: its grid of l, reference mesh, times, folders
    CALIBRATE_DIR, DEFAULT_MESH, GRID, REPORT_TIME, RUNS, SPACINGS, THICKNESS, TIMES, nonlocal_case, sph_run_dir,
    cached_run_dir,
)
from tlsph.problem.methods import method_of

CRITERIA = {"energy": "dissipated_damage", "width_half": "width_half"}  # criterion: history key
DEFAULT_CRITERION = "energy"  # the stable one (docs/nonlocal.md: the drift of each)
DEFAULT_ROOT = f"{RUNS}/{CALIBRATE_DIR}"  # runs/calibrate
TOL = 1e-3
MIN_DRIVEN_THICKNESS = 2.0  # [h]: the kernel support; a thinner driven layer truncates it at the driven ends
WINDOW = f"{TIMES[0]:g} .. {TIMES[-1]:g} L/c_e"  # the drift window, as printed
DRIFT_IS = f"|l({TIMES[-1]:g}) - l({TIMES[0]:g})|"  # the drift part of the uncertainty, as printed


# -- the nonlocal FE reference -----------------------------------------------------------------------------------


def nonlocal_config(sph: Config, ell: float, mesh: int = DEFAULT_MESH) -> Config:
    """The nonlocal FE bar matching an SPH config: same length, material, load; Gaussian l = ``ell`` mm, ``mesh``
    elements, outputs at :data:`TIMES` (report time 1.5), to 2 L/c_e."""
    m = {k: v for k, v in sph.material.model_dump().items() if v is not None}
    m.update({"nonlocal_length": float(ell), "nonlocal_weight": "gauss"})
    data = {
        "case": nonlocal_case(mesh, ell),
        "description": f"nonlocal FE reference, {mesh} elements, l = {ell:.6g} mm",
        "geometry": {"dimension": 1, "n_x": int(mesh), "length": sph.geometry.length},
        "material": m,
        "load": sph.load.model_dump(),
        "solver": {"method": "fe", "regularisation": "nonlocal"},
        "output": {"times": list(TIMES), "report_time": REPORT_TIME, "end_time": max(TIMES), "vtk": False},
    }
    return load_config(data)


class Reference:
    """The nonlocal FE runs of one material and load, cached in memory and in ``root/<case>-<hash>``."""

    def __init__(self, sph: Config, mesh: int = DEFAULT_MESH, root: str | Path = DEFAULT_ROOT):
        self.sph, self.mesh, self.root = sph, int(mesh), Path(root)
        self.runs: dict[float, Result] = {}

    def _run(self, ell: float) -> tuple[Config, Path]:
        cfg = nonlocal_config(self.sph, ell, self.mesh)
        return cfg, self.root / cached_run_dir(cfg.case, cfg.hash)

    def run_all(self, ells, jobs: int = 1, progress: bool = True) -> None:
        """Run (or reuse) the nonlocal runs at every l of ``ells`` [mm] through the study driver, in this process
        (``jobs`` = 1) or on a Dask LocalCluster of ``jobs`` workers (``--jobs`` of ``tlsph reproduce``);
        :meth:`result` then reads them back."""
        specs = []
        for ell in ells:
            cfg, folder = self._run(float(f"{ell:.6g}"))
            specs.append(RunSpec(cfg, None, folder, label=cfg.case))
        manifest = run_specs(specs, workers=jobs, serial=jobs <= 1, progress=progress,
                             name=f"nonlocal FE reference ({self.mesh} elements)")
        for e in manifest.failed:  # as result() does: a reference that cannot be run stops the calibration
            raise StudyError(f"nonlocal FE reference run {e.label} {e.status}: {e.error}; the calibration cannot go "
                             "on without it")

    def result(self, ell: float) -> Result:
        ell = float(f"{ell:.6g}")
        if ell not in self.runs:
            cfg, folder = self._run(ell)
            res = run_cached(cfg, None, folder)
            if res.summary["status"] != "complete":
                raise StudyError(f"nonlocal FE reference run at l = {ell:g} mm ({folder}) {res.summary['status']}: "
                                 f"{res.summary.get('error')}; the calibration cannot go on without it")
            self.runs[ell] = res
        return self.runs[ell]

    def value(self, ell: float, criterion: str, time_c: float) -> float:
        return at_time(self.result(ell), CRITERIA[criterion], time_c)


REFERENCE_KEYS = ("material", "load", "geometry.length")  # what nonlocal_config copies from the SPH config


def check_reference(cfg: Config, what: str = "run") -> None:
    """Refuse (:class:`InputError` naming the key and its value) an SPH config that the nonlocal FE reference
    (:func:`nonlocal_config`: the 1D bar in uniaxial strain, prescribed end nodes, the same material and load)
    does not describe: another method, a material without damage, a 2D/3D bar not in uniaxial strain (lateral
    motion free, or long faces other than the paper's symmetry planes), driven end layers thinner than the
    kernel support. The material, the velocity and the ramp are not checked: the reference is built with
    them."""
    name = cfg.case or f"run-{cfg.hash}"
    if not method_of(cfg.solver.method).calibratable:
        raise InputError(what, name, "must be an SPH run or case (calibrate measures SPH against nonlocal FE)")
    if cfg.material.model != "damage-linear":
        raise InputError("material.model", cfg.material.model,
                         f"{what} {name}: must be 'damage-linear' to calibrate (no damage dissipates nothing: there "
                         "is no length to match)")
    g = cfg.geometry
    if g.dimension > 1 and g.lateral_motion != "restricted":
        raise InputError("geometry.lateral_motion", g.lateral_motion,
                         f"{what} {name} ({g.dimension}D): the nonlocal FE reference is the 1D bar in uniaxial strain; "
                         "calibrate needs lateral_motion = 'restricted' (the paper's); a free section has no 1D "
                         "reference here")
    if g.dimension > 1 and g.symmetry_planes != "all":
        raise InputError("geometry.symmetry_planes", g.symmetry_planes,
                         f"{what} {name} ({g.dimension}D): the nonlocal FE reference is the 1D bar in uniaxial strain, "
                         "the paper's bar with symmetry planes on all long faces; calibrate needs symmetry_planes = "
                         "'all'")
    if g.driven_thickness < MIN_DRIVEN_THICKNESS - 1e-12:
        raise InputError("geometry.driven_thickness", g.driven_thickness,
                         f"{what} {name}: must be >= {MIN_DRIVEN_THICKNESS:g} [h] to calibrate: a thinner driven layer "
                         "truncates the kernel support (2h) at the driven ends, a boundary the nonlocal FE reference "
                         "(prescribed end nodes) does not have")


def check_window(cfg: Config) -> None:
    """Refuse (:class:`InputError` on ``output.end_time``) an SPH config that ends before the drift window does
    (:data:`TIMES`): its calibration would fail after the run."""
    if cfg.output.end_time < max(TIMES) - 1e-9:
        raise InputError("output.end_time", cfg.output.end_time,
                         f"must be >= {max(TIMES):g} [L/c_e] to calibrate: the drift window is {WINDOW}")


def reference_differences(a: Config, b: Config) -> list[tuple[str, Any, Any]]:
    """The keys of :data:`REFERENCE_KEYS` in which the nonlocal references of ``a`` and ``b`` differ, with both
    values: ``[(key, value in a, value in b)]``."""
    out = []
    for sec in ("material", "load"):
        # every field's value (not model_dump, which leaves keys added later out at their defaults)
        sa, sb = getattr(a, sec), getattr(b, sec)
        out += [(f"{sec}.{k}", getattr(sa, k), getattr(sb, k)) for k in type(sa).model_fields
                if getattr(sa, k) != getattr(sb, k)]
    if a.geometry.length != b.geometry.length:
        out.append(("geometry.length", a.geometry.length, b.geometry.length))
    return out


def at_time(res: Result, key: str, time_c: float) -> float:
    """A history series at ``time_c`` [L/c_e], linearly interpolated between the recorded steps."""
    h = res.history
    return float(np.interp(time_c, h["time_c"], h[key]))


# -- one calibration -----------------------------------------------------------------------------------------------


@dataclass
class Calibration:
    """The calibrated lengths of one SPH run: ``l[criterion][time]`` [mm] and the SPH ``target`` values matched."""

    case: str | None
    dimension: int
    dp: float
    h: float
    lam: float
    criterion: str
    mesh: int
    l: dict[str, dict[str, float | None]] = field(default_factory=dict)
    target: dict[str, dict[str, float]] = field(default_factory=dict)
    refined_runs: int = 0

    @property
    def length(self) -> float | None:
        """l of the chosen criterion at the report time [mm]."""
        return self.l[self.criterion][tkey(REPORT_TIME)]

    def drift(self, criterion: str) -> float | None:
        """(l(2.0) - l(1.35)) / l(1.5) (:data:`TIMES`): how far the calibrated length moves over the window."""
        ls = self.l[criterion]
        a, b, c = ls[tkey(TIMES[0])], ls[tkey(REPORT_TIME)], ls[tkey(TIMES[-1])]
        return None if None in (a, b, c) else (c - a) / b

    def uncertainty(self, residual: float | None = None, residual_name: str = "refinement tolerance",
                    residual_is: str = f"the refinement's tolerance, {TOL:g} of l") -> Uncertainty:
        """The parts of the uncertainty of :attr:`length`: the refinement's tolerance (:data:`TOL` of l; or the
        ``residual`` given, named ``residual_name``: a search's |l - L|), the spread between the criteria at the
        report time, the drift of the chosen one."""
        ell = self.length
        if residual is None and ell is not None:
            residual = TOL * ell
        return Uncertainty(
            residual=residual,
            criteria=_spread(self.l, REPORT_TIME),
            drift=_drift_mm(self.l[self.criterion]),
            residual_is=residual_is,
            criteria_is=_criteria_text(self.l, REPORT_TIME),
            drift_is=f"{DRIFT_IS} of {self.criterion}",
            residual_name=residual_name,
        )

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["length"] = self.length
        d["drift"] = {c: self.drift(c) for c in CRITERIA}
        d["uncertainty"] = self.uncertainty().as_dict()
        return d


def tkey(t: float) -> str:
    return f"{t:g}"


@dataclass
class Uncertainty:
    """The uncertainty of a calibrated or recommended l [mm], part by part, and their root-sum-square
    :attr:`total` (so the total is at least each part). A part that cannot be measured is None (left out); the
    total is None when every part is. The total is indicative: it combines a standard error (a mapping's) with
    worst-case spreads, so it is not a confidence interval.

    * ``residual``: what the answer's own fit leaves: a mapping's standard error of the prediction (its residual
      std and the fit's covariance), a search's |l - L| at the verifying run, a calibration's refinement tolerance;
    * ``criteria``: the spread between the two criteria, |l(energy) - l(width_half)| at the report time;
    * ``drift``: how far l moves over the window, |l(2) - l(1.35)| L/c_e of the chosen criterion.

    ``residual_name`` is what the residual part is called where it is printed ("fit residual" for a mapping,
    "refinement tolerance" for one calibration, "search residual" for a search).
    """

    residual: float | None
    criteria: float | None
    drift: float | None
    residual_is: str = ""
    criteria_is: str = ""
    drift_is: str = ""
    residual_name: str = "fit residual"

    PARTS = ("residual", "criteria", "drift")

    @property
    def total(self) -> float | None:
        given = [v for v in (self.residual, self.criteria, self.drift) if v is not None]
        return math.sqrt(sum(v * v for v in given)) if given else None

    def as_dict(self) -> dict[str, Any]:
        return {"residual": self.residual, "criteria": self.criteria, "drift": self.drift, "total": self.total,
                "unit": "mm", "combined": "root-sum-square of the parts given (indicative, not a confidence interval)",
                "residual_name": self.residual_name, "residual_is": self.residual_is, "criteria_is": self.criteria_is,
                "drift_is": self.drift_is}


def _spread(ls: dict[str, dict[str, float | None]], t: float) -> float | None:
    vals = [ls[c][tkey(t)] for c in CRITERIA]
    return None if None in vals else abs(vals[0] - vals[1])


def _criteria_text(ls: dict[str, dict[str, float | None]], t: float) -> str:
    vals = ", ".join(f"{c} {'-' if ls[c][tkey(t)] is None else format(ls[c][tkey(t)], '.4g')}" for c in CRITERIA)
    return f"|l(energy) - l(width_half)| at {t:g} L/c_e ({vals} mm)"


def _drift_mm(ls: dict[str, float | None]) -> float | None:
    a, b = ls[tkey(TIMES[0])], ls[tkey(TIMES[-1])]
    return None if None in (a, b) else abs(b - a)


def _invert_on_grid(ref: Reference, criterion: str, time_c: float, target: float) -> tuple[float | None, int]:
    """l where the grid's values cross ``target`` (linear in log l), and the index of the bracket's lower end."""
    vals = [ref.value(ell, criterion, time_c) for ell in GRID]
    for k in range(len(GRID) - 1):
        lo, hi = vals[k], vals[k + 1]
        if lo <= target <= hi and hi > lo:
            f = (target - lo) / (hi - lo)
            return math.exp(math.log(GRID[k]) + f * (math.log(GRID[k + 1]) - math.log(GRID[k]))), k
    return None, -1


def _refine(ref: Reference, criterion: str, time_c: float, target: float, k: int) -> tuple[float, int]:
    """Regula falsi (Illinois) on real runs inside the grid bracket [GRID[k], GRID[k+1]], to relative ``TOL``."""
    a, b = GRID[k], GRID[k + 1]
    fa = ref.value(a, criterion, time_c) - target
    fb = ref.value(b, criterion, time_c) - target
    side = 0
    runs = 0
    c = a
    for _ in range(40):
        c = (a * fb - b * fa) / (fb - fa)
        fc = ref.value(c, criterion, time_c) - target
        runs += 1
        if abs(fc) <= TOL * abs(target) or (b - a) <= TOL * c:
            break
        if fc * fb > 0:
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return c, runs


def calibrate(sph: Result, criterion: str = DEFAULT_CRITERION, mesh: int = DEFAULT_MESH,
              root: str | Path = DEFAULT_ROOT, ref: Reference | None = None) -> Calibration:
    """The l at which the nonlocal FE bar matches the SPH run ``sph`` (see the module docstring)."""
    if criterion not in CRITERIA:
        raise InputError("--criterion", criterion, f"must be one of {', '.join(CRITERIA)}")
    cfg = sph.config
    check_reference(cfg)
    if sph.summary.get("status") != "complete":
        raise InputError("run", cfg.case, f"is not complete (status {sph.summary.get('status')})")
    last = float(sph.history["time_c"][-1])
    if last < max(TIMES) - 1e-9:
        raise InputError("output.end_time", last, f"the SPH run must reach {max(TIMES):g} L/c_e (the drift window "
                         f"{WINDOW})")
    d = derive(cfg)
    if ref is not None and reference_differences(ref.sph, cfg):  # a shared reference of other physics: match it
        diff = ", ".join(f"{k} = {b!r} (reference {a!r})" for k, a, b in reference_differences(ref.sph, cfg))
        log.info(f"{cfg.case}: the nonlocal FE reference is built for this run's {diff}")
        ref = Reference(cfg, ref.mesh, ref.root)
    ref = ref or Reference(cfg, mesh, root)
    cal = Calibration(cfg.case, cfg.geometry.dimension, d.dp, d.h, d.lam, criterion, int(mesh))
    for crit, key in CRITERIA.items():
        cal.l[crit], cal.target[crit] = {}, {}
        for t in TIMES:
            target = at_time(sph, key, t)
            cal.target[crit][tkey(t)] = target
            ell, k = _invert_on_grid(ref, crit, t, target)
            if ell is not None and crit == criterion and abs(t - REPORT_TIME) < 1e-12:
                ell, cal.refined_runs = _refine(ref, crit, t, target, k)
            cal.l[crit][tkey(t)] = ell
    return cal


# -- the SPH bars to calibrate -------------------------------------------------------------------------------------


def search_bar(base: Config, dimension: int, n_x: int, h: float, case: str | None = None) -> Config:
    """``base`` as a ``dimension``-D bar of ``n_x`` particles along it at smoothing length ``h`` [mm], run to at
    least 2 L/c_e (the drift window), without VTK output (a search's trial, a verifying run). In 2D/3D the
    section keeps its width: ``n_t`` scales with ``n_x`` (from the base's own, or the paper's 11 across 201),
    kept odd."""
    g = base.geometry
    ov: dict[str, Any] = {"geometry.dimension": int(dimension), "geometry.n_x": int(n_x), "solver.h": float(h),
                          "output.vtk": False, "case": case or f"search-{dimension}d-n{n_x}-h{h:.6g}"}
    if dimension > 1:
        n0, t0 = (g.n_x, g.n_t) if g.dimension == dimension else (max(SPACINGS), THICKNESS[max(SPACINGS)])
        ov["geometry.n_t"] = max(3, round(t0 * n_x / n0) | 1)
    else:
        ov["geometry.n_t"] = 1
    if base.output.end_time < max(TIMES):
        ov["output.end_time"] = max(TIMES)
    return load_config(base, ov)


def load_run(spec: str, root: str | Path = RUNS, overrides: list[str] | dict | None = None) -> Result:
    """A run folder (with summary.json, or any folder that is not a built-in case's name: :func:`open_run` names
    what it lacks), or an SPH case or TOML file (with ``--set`` overrides, which name the run after them) run (or
    reused) into ``root/sph/<case>``, where ``tlsph reproduce`` keeps its runs; a config the nonlocal FE reference
    does not describe, or one that ends before the drift window does, is refused before it runs
    (:func:`check_reference`, :func:`check_window`)."""
    p = Path(spec)
    if (p / "summary.json").is_file() or (p.is_dir() and spec not in cases.REGISTRY):
        if overrides:
            raise InputError("--set", list(overrides)[0], f"does not apply to a run folder ({spec}): it holds the "
                             "run it ran; give a case or a TOML file to run with overrides")
        return open_run(p)
    cfg = load_config(spec, overrides)
    check_reference(cfg)
    check_window(cfg)
    return run_cached(cfg, None, Path(root) / sph_run_dir(cfg.case or f"run-{cfg.hash}"))


