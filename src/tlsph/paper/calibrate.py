"""``tlsph calibrate``: the characteristic length l of nonlocal damage at which SPH regularises like it, and back.

The paper's thesis (Vignjevic et al. 2014, Section 3.1): SPH acts as a nonlocal integral regularisation, so "the
SPH smoothing length should be linked to the material characteristic length". This module makes the link a
number. The reference is the nonlocal FE solution (:mod:`tlsph.physics.regularisation`; Gaussian weight, 801 elements by
default, converged: see docs/nonlocal.md).

* :func:`calibrate`: for one SPH run, the l at which the nonlocal FE bar dissipates the same damage energy at the
  report time (criterion ``energy``, the default) or has the same ``width_half`` (criterion ``width_half``). Both
  measures grow with l, so the root is bracketed on a fixed grid of lengths (:data:`tlsph.plan.paper.GRID`, 0.5 to 16
  mm, shared by every calibration, each FE run cached in its own folder) and refined by regula falsi (Illinois) on
  real runs to a relative tolerance of 1e-3. The other criterion, and both criteria at 1.35 and 2 L/c_e (the drift), are read
  off the grid by interpolation, linear in log l.
* :func:`fit_mapping`: over the calibrated experiment runs, 1D and 3D apart, l/h (mean and coefficient of
  variation) and the least-squares fit l = a h + b dp + c with its residuals and the standard error of a
  prediction.
* :func:`recommend`: the inverse, which h (or which dp at a given lambda) makes SPH regularise like a material of
  characteristic length L, from a fitted mapping; :func:`verify` runs that SPH bar and the nonlocal FE bar at L.
* :func:`search`: where no mapping covers the case (L outside its range, another material, velocity or SPH
  setting), the h at which SPH regularises like a material of length L, found by real calibrations: SPH runs at
  trial h, bracketed and then refined by regula falsi on log h (bisection where it stalls), at most a stated
  number of SPH runs; the nonlocal FE reference is built for the base config's material and load, and cached.
* :func:`fit_runs`: the mapping from the user's own runs (run folders, a sweep folder's ``runs/<slug>/``).
* :func:`check_reference`: what the reference assumes (uniaxial strain, a damage material, driven end layers
  as thick as the kernel support); a run that differs is refused, naming the key. :class:`Uncertainty`: the parts
  of the uncertainty of l (residual, the spread between the criteria, the drift over the window) and their
  root-sum-square.

Units: mm, tonne, s, N, MPa, mJ; energies per mm^2 of cross-section; times in L/c_e.
"""

from __future__ import annotations

import datetime
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tlsph import __version__, log
from tlsph.config import Config, derive, load_config
from tlsph.config.schema import Geometry
from tlsph.driver.runner import run_cached
from tlsph.driver.study import RunSpec, run_specs
from tlsph.errors import InputError
from tlsph.io.results import Result, git_commit, open_run, write_text_atomic
from tlsph.plan import cases
from tlsph.plan.paper import (  # the calibration's place in the study: its grid of l, reference mesh, times, folders
    CALIBRATE_DIR, DEFAULT_MESH, GRID, REPORT_TIME, RUNS, SPACINGS, THICKNESS, TIMES, cached_run_dir, experiment_dims,
    experiment_runs, nonlocal_case, sph_case, sph_run_dir,
)
from tlsph.problem.methods import method_of

CRITERIA = {"energy": "dissipated_damage", "width_half": "width_half"}  # criterion: history key
DEFAULT_CRITERION = "energy"  # the stable one (docs/nonlocal.md: the drift of each)
DEFAULT_ROOT = f"{RUNS}/{CALIBRATE_DIR}"  # runs/calibrate
TOL = 1e-3
SPH_SETTINGS = ("kernel", "av_alpha", "av_beta", "hourglass", "xsph", "cfl")  # what a mapping assumes
SEARCH_MAX_RUNS = 8  # SPH runs a search may make (tlsph calibrate --max-runs)
SEARCH_TOL = 0.02  # a search stops when |l - L| <= this fraction of L
MIN_DRIVEN_THICKNESS = 2.0  # [h]: the kernel support; a thinner driven layer truncates it at the driven ends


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
            raise RuntimeError(f"nonlocal FE run {e.label} {e.status}: {e.error}")

    def result(self, ell: float) -> Result:
        ell = float(f"{ell:.6g}")
        if ell not in self.runs:
            cfg, folder = self._run(ell)
            res = run_cached(cfg, None, folder)
            if res.summary["status"] != "complete":
                raise RuntimeError(f"nonlocal FE run at l = {ell} mm {res.summary['status']}: {res.summary['error']}")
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


def reference_differences(a: Config, b: Config) -> list[tuple[str, Any, Any]]:
    """The keys of :data:`REFERENCE_KEYS` in which the nonlocal references of ``a`` and ``b`` differ, with both
    values: ``[(key, value in a, value in b)]``."""
    out = []
    for sec in ("material", "load"):
        da, db = getattr(a, sec).model_dump(), getattr(b, sec).model_dump()
        out += [(f"{sec}.{k}", da[k], db.get(k)) for k in da if da[k] != db.get(k)]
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
        return self.l[self.criterion][_tkey(REPORT_TIME)]

    def drift(self, criterion: str) -> float | None:
        """(l(2.0) - l(1.35)) / l(1.5): how far the calibrated length moves over the window."""
        ls = self.l[criterion]
        a, b, c = ls[_tkey(TIMES[0])], ls[_tkey(REPORT_TIME)], ls[_tkey(TIMES[-1])]
        return None if None in (a, b, c) else (c - a) / b

    def uncertainty(self) -> Uncertainty:
        """The parts of the uncertainty of :attr:`length`: the refinement's residual (its relative tolerance
        :data:`TOL`), the spread between the criteria at the report time, the drift of the chosen one."""
        ell = self.length
        return Uncertainty(
            residual=None if ell is None else TOL * ell,
            criteria=_spread(self.l, REPORT_TIME),
            drift=_drift_mm(self.l[self.criterion]),
            residual_is=f"the refinement's tolerance, {TOL:g} of l",
            criteria_is=_criteria_text(self.l, REPORT_TIME),
            drift_is=f"|l(2) - l(1.35)| of {self.criterion}",
        )

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["length"] = self.length
        d["drift"] = {c: self.drift(c) for c in CRITERIA}
        d["uncertainty"] = self.uncertainty().as_dict()
        return d


def _tkey(t: float) -> str:
    return f"{t:g}"


@dataclass
class Uncertainty:
    """The uncertainty of a calibrated or recommended l [mm], part by part, and their root-sum-square
    :attr:`total` (so the total is at least each part). A part that cannot be measured is None (left out).

    * ``residual``: what the answer's own fit leaves: a mapping's standard error of the prediction (its residual
      std and the fit's covariance), a search's |l - L| at the verifying run, a calibration's refinement tolerance;
    * ``criteria``: the spread between the two criteria, |l(energy) - l(width_half)| at the report time;
    * ``drift``: how far l moves over the window, |l(2) - l(1.35)| L/c_e of the chosen criterion.
    """

    residual: float | None
    criteria: float | None
    drift: float | None
    residual_is: str = ""
    criteria_is: str = ""
    drift_is: str = ""

    PARTS = ("residual", "criteria", "drift")

    @property
    def total(self) -> float:
        return math.sqrt(sum(v * v for v in (self.residual, self.criteria, self.drift) if v is not None))

    def as_dict(self) -> dict[str, Any]:
        return {"residual": self.residual, "criteria": self.criteria, "drift": self.drift, "total": self.total,
                "unit": "mm", "combined": "root-sum-square of the parts given",
                "residual_is": self.residual_is, "criteria_is": self.criteria_is, "drift_is": self.drift_is}


def _spread(ls: dict[str, dict[str, float | None]], t: float) -> float | None:
    vals = [ls[c][_tkey(t)] for c in CRITERIA]
    return None if None in vals else abs(vals[0] - vals[1])


def _criteria_text(ls: dict[str, dict[str, float | None]], t: float) -> str:
    vals = ", ".join(f"{c} {'-' if ls[c][_tkey(t)] is None else format(ls[c][_tkey(t)], '.4g')}" for c in CRITERIA)
    return f"|l(energy) - l(width_half)| at {t:g} L/c_e ({vals} mm)"


def _drift_mm(ls: dict[str, float | None]) -> float | None:
    a, b = ls[_tkey(TIMES[0])], ls[_tkey(TIMES[-1])]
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
    if not method_of(cfg.solver.method).calibratable:
        raise InputError("run", cfg.case, "must be an SPH run (calibrate measures SPH against nonlocal FE)")
    check_reference(cfg)
    if sph.summary.get("status") != "complete":
        raise InputError("run", cfg.case, f"is not complete (status {sph.summary.get('status')})")
    last = float(sph.history["time_c"][-1])
    if last < max(TIMES) - 1e-9:
        raise InputError("output.end_time", last, f"the SPH run must reach {max(TIMES):g} L/c_e (the drift window)")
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
            cal.target[crit][_tkey(t)] = target
            ell, k = _invert_on_grid(ref, crit, t, target)
            if ell is not None and crit == criterion and abs(t - REPORT_TIME) < 1e-12:
                ell, cal.refined_runs = _refine(ref, crit, t, target, k)
            cal.l[crit][_tkey(t)] = ell
    return cal


# -- the mapping ---------------------------------------------------------------------------------------------------


def fit_mapping(cals: list[Calibration], criterion: str = DEFAULT_CRITERION) -> dict[str, Any]:
    """l/h statistics and the least-squares fit l = a h + b dp + c of calibrations of one dimension."""
    rows = [c for c in cals if c.l[criterion][_tkey(REPORT_TIME)] is not None]
    if len(rows) < 4:
        raise ValueError(f"a mapping needs at least 4 calibrated runs, got {len(rows)}")
    h = np.array([c.h for c in rows])
    dp = np.array([c.dp for c in rows])
    ell = np.array([c.l[criterion][_tkey(REPORT_TIME)] for c in rows])
    A = np.column_stack([h, dp, np.ones_like(h)])
    coef, *_ = np.linalg.lstsq(A, ell, rcond=None)
    res = ell - A @ coef
    dof = max(len(ell) - 3, 1)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(A.T @ A)
    ratio = ell / h
    other = {crit: [c.l[crit][_tkey(REPORT_TIME)] / c.h if c.l[crit][_tkey(REPORT_TIME)] else None for c in rows]
             for crit in CRITERIA}
    return {
        "criterion": criterion, "dimension": rows[0].dimension, "n_runs": len(rows),
        "cases": [c.case for c in rows], "h": h.tolist(), "dp": dp.tolist(), "l": ell.tolist(),
        "l_over_h": ratio.tolist(), "l_over_h_mean": float(ratio.mean()),
        "l_over_h_cv": float(ratio.std(ddof=1) / ratio.mean()),
        "l_over_h_by_criterion": other,
        "fit": {"a": float(coef[0]), "b": float(coef[1]), "c": float(coef[2]), "cov": cov.tolist(),
                "residuals": res.tolist(), "residual_std": math.sqrt(s2)},
        "l_range": [float(ell.min()), float(ell.max())],
        "h_range": [float(h.min()), float(h.max())], "dp_range": [float(dp.min()), float(dp.max())],
        "drift": {crit: [c.drift(crit) for c in rows] for crit in CRITERIA},
    }


def mapping_document(fits: dict[int, dict], sph_cfg: Config, mesh: int) -> dict[str, Any]:
    """The mapping as written to JSON: the fits per dimension and what they assume."""
    s = sph_cfg.solver
    return {
        "tlsph_version": __version__, "commit": git_commit(), "date": datetime.date.today().isoformat(),
        "reference": f"nonlocal FE, gauss weight, {mesh} elements", "criterion": DEFAULT_CRITERION,
        "assumes": {"method": "sph", **{k: getattr(s, k) for k in SPH_SETTINGS},
                    "velocity": sph_cfg.load.velocity, "material": sph_cfg.material.model_dump(),
                    "length": sph_cfg.geometry.length},
        "fits": {str(dim): f for dim, f in fits.items()},
    }


PACKAGED_MAPPING = Path(__file__).resolve().parents[1] / "data" / "mapping.json"  # tlsph/data/


def read_mapping(path: str | Path | None = None) -> dict[str, Any]:
    p = Path(path) if path is not None else PACKAGED_MAPPING
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise InputError("--mapping", str(p),
                         f"must be a mapping written by `tlsph calibrate --fit [FOLDER|RUN...]` ({e})") from None


def write_mapping(path: str | Path, doc: dict[str, Any]) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(p, json.dumps(doc, indent=1) + "\n")
    return p


# -- the inverse: a material length -> SPH settings ----------------------------------------------------------------


@dataclass
class Recommendation:
    material_length: float
    dimension: int
    dp: float
    h: float
    lam: float
    n_x: int
    sigma_l: float  # standard error of the predicted l at these (h, dp) [mm]


def recommend(mapping: dict[str, Any], material_length: float, dimension: int = 1, dp: float | None = None,
              lam: float | None = None) -> Recommendation:
    """h (at a given dp) or dp and h (at a given lambda) with a h + b dp + c = L, on the bar's lattice (dp = 2L/n_x,
    so the dp actually used is the nearest one; h follows from it)."""
    fits = mapping["fits"]
    if str(dimension) not in fits:
        raise InputError("--dimension", dimension, f"the mapping has fits for dimensions {', '.join(fits)}")
    f = fits[str(dimension)]
    lo, hi = f["l_range"]
    if not (lo <= material_length <= hi):
        raise InputError("--material-length", material_length,
                         f"lies outside the lengths the mapping was fitted on, [{lo:.3g}, {hi:.3g}] mm ({dimension}D); "
                         "a mapping does not extrapolate: `tlsph calibrate --material-length L` searches h by SPH "
                         "runs there (tlsph.paper.calibrate.search), or fit a mapping from your own runs with "
                         "`tlsph calibrate --fit FOLDER|RUN...` and use it with --mapping FILE")
    if (dp is None) == (lam is None):
        raise InputError("--dp", dp, "give exactly one of --dp DP [mm] or --lambda LAM")
    a, b, c = f["fit"]["a"], f["fit"]["b"], f["fit"]["c"]
    length = mapping["assumes"]["length"]
    if dp is not None:
        if not dp > 0:
            raise InputError("--dp", dp, "must be > 0 [mm]")
        n_x = max(3, round(length / dp))
        dp_used = length / n_x
        h = (material_length - b * dp_used - c) / a
    else:
        if not lam >= 1:
            raise InputError("--lambda", lam, "must be >= 1")
        dp0 = (material_length - c) / (a * lam + b)
        if not dp0 > 0:
            raise InputError("--lambda", lam, f"no positive dp gives l = {material_length} mm at this lambda")
        n_x = max(3, round(length / dp0))
        dp_used = length / n_x
        h = lam * dp_used
    if not h >= dp_used:
        raise InputError("--material-length", material_length, f"needs h = {h:.3g} mm < dp = {dp_used:.3g} mm: "
                         "use a finer dp")
    cov = np.asarray(f["fit"]["cov"])
    x = np.array([h, dp_used, 1.0])
    sigma = math.sqrt(max(float(x @ cov @ x), 0.0) + f["fit"]["residual_std"] ** 2)
    return Recommendation(material_length, dimension, dp_used, h, h / dp_used, n_x, sigma)


def sph_overrides(rec: Recommendation, mapping: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The case and overrides of the recommended SPH bar (the settings the mapping assumes)."""
    n = max(SPACINGS)  # the paper's finest bar, 201 x 11 x 11
    base = sph_case(1 if rec.dimension == 1 else 3, n)
    a = mapping["assumes"]
    ov: dict[str, Any] = {"geometry.n_x": rec.n_x, "solver.h": rec.h, "load.velocity": a["velocity"],
                          "output.vtk": False, "case": f"recommended-{rec.dimension}d-L{rec.material_length:g}",
                          **{f"solver.{k}": a[k] for k in SPH_SETTINGS}, **_assumed_bar(a)}
    if rec.dimension == 3:
        ov["geometry.n_t"] = max(3, round(THICKNESS[n] * rec.n_x / n) | 1)  # the paper's 11 across 201, kept odd
    return base, ov


def _assumed_bar(a: dict[str, Any]) -> dict[str, Any]:
    """Overrides for what a mapping assumes of the bar beyond the SPH settings and the velocity: its material, its
    length and, where the mapping records them, the ramp and the driven layers (the shipped mapping's are the
    sph-* cases' own, so its bars are the same configs)."""
    ov = {f"material.{k}": v for k, v in a.get("material", {}).items() if v is not None}
    if "length" in a:
        ov["geometry.length"] = a["length"]
    if "ramp_time" in a:
        ov["load.ramp_time"] = a["ramp_time"]
    if "driven_thickness" in a:
        ov["geometry.driven_thickness"] = a["driven_thickness"]
    return ov


def verify(rec: Recommendation, mapping: dict[str, Any], root: str | Path = DEFAULT_ROOT,
           mesh: int = DEFAULT_MESH, base: Config | None = None) -> dict[str, float]:
    """Run the recommended SPH bar and the nonlocal FE bar at the material length; their damage dissipations at
    the report time and the relative difference. ``base``: the user's base config (its material, load, SPH
    settings; :func:`search_bar` sets n_x and h), else the bar the mapping assumes (:func:`sph_overrides`)."""
    if base is None:
        case, ov = sph_overrides(rec, mapping)
        sph = run_cached(case, ov, Path(root) / ov["case"])
    else:
        cfg = search_bar(base, rec.dimension, rec.n_x, rec.h, f"recommended-{rec.dimension}d-L{rec.material_length:g}")
        check_reference(cfg, "base")
        sph = run_cached(cfg, None, Path(root) / cached_run_dir(cfg.case, cfg.hash))
        case = str(sph.path)
    ref = Reference(sph.config, mesh, root)
    d_sph = at_time(sph, "dissipated_damage", REPORT_TIME)
    d_fe = ref.value(rec.material_length, "energy", REPORT_TIME)
    return {"sph_dissipated_damage": d_sph, "nonlocal_dissipated_damage": d_fe, "relative_difference":
            (d_sph - d_fe) / d_fe, "sph_wall_s": float(sph.summary.get("wall_s") or 0.0), "sph_case": case}


def load_run(spec: str, root: str | Path = RUNS, overrides: list[str] | dict | None = None) -> Result:
    """A run folder (with summary.json, or any folder that is not a built-in case's name: :func:`open_run` names
    what it lacks), or an SPH case or TOML file (with ``--set`` overrides, which name the run after them) run (or
    reused) into ``root/sph/<case>``, where ``tlsph reproduce`` keeps its runs; a config the nonlocal FE reference
    does not describe is refused before it runs (:func:`check_reference`)."""
    p = Path(spec)
    if (p / "summary.json").is_file() or (p.is_dir() and spec not in cases.REGISTRY):
        if overrides:
            raise InputError("--set", list(overrides)[0], f"does not apply to a run folder ({spec}): it holds the "
                             "run it ran; give a case or a TOML file to run with overrides")
        return open_run(p)
    cfg = load_config(spec, overrides)
    if not method_of(cfg.solver.method).calibratable:
        raise InputError("run", spec, "must be an SPH run or case (calibrate measures SPH against nonlocal FE)")
    check_reference(cfg)
    return run_cached(cfg, None, Path(root) / sph_run_dir(cfg.case or f"run-{cfg.hash}"))


def fit_experiments(out: Path, quick: bool = False, mesh: int = DEFAULT_MESH,
                    jobs: int = 1) -> tuple[dict, list[Calibration]]:
    """Calibrate every experiment run at 1e5 mm/s (stored as ``tlsph reproduce`` stores them, ``out/sph/<case>``,
    reused when complete) and fit the mapping per dimension; the reference's grid of l runs through the study
    driver (``jobs`` workers), the refinement of each calibration one run at a time."""
    cals: list[Calibration] = []
    fits = {}
    ref = None
    first_cfg = None
    for dim in experiment_dims(quick):
        dim_cals = []
        for name in experiment_runs(dim):
            res = run_cached(name, None, out / sph_run_dir(name))
            first_cfg = first_cfg or res.config
            if ref is None:
                ref = Reference(res.config, mesh, out / CALIBRATE_DIR)
                ref.run_all(GRID, jobs)
            c = calibrate(res, DEFAULT_CRITERION, mesh, ref=ref)
            log.info(f"{name}: l = {c.length:.4g} mm (l/h = {c.length / c.h:.3f})" if c.length
                     else f"{name}: not matched")
            dim_cals.append(c)
        fits[dim] = fit_mapping(dim_cals)
        cals += dim_cals
    return mapping_document(fits, first_cfg, mesh), cals


# -- where a mapping holds, and its honest uncertainty -------------------------------------------------------------


def assumption_differences(assumes: dict[str, Any], cfg: Config) -> list[tuple[str, Any, Any]]:
    """The keys in which the SPH config ``cfg`` differs from what a mapping assumes: ``[(key, cfg's value, the
    mapping's)]`` (the SPH settings, the velocity and ramp, the material, the bar's length, the driven layers;
    a key the mapping does not record is taken at its default, the value its runs had)."""
    out: list[tuple[str, Any, Any]] = []

    def differ(key: str, mine: Any, theirs: Any) -> None:
        same = (math.isclose(mine, theirs, rel_tol=1e-9) if isinstance(mine, float) and isinstance(theirs, (int, float))
                and not isinstance(theirs, bool) else mine == theirs)
        if not same:
            out.append((key, mine, theirs))

    s = cfg.solver
    for k in SPH_SETTINGS:
        differ(f"solver.{k}", getattr(s, k, None), assumes.get(k))
    differ("load.velocity", cfg.load.velocity, assumes.get("velocity"))
    differ("load.ramp_time", cfg.load.ramp_time, assumes.get("ramp_time", 0.0))
    mine = cfg.material.model_dump()
    for k, v in assumes.get("material", {}).items():
        if k.startswith("nonlocal_"):  # SPH regularises through its kernel: the nonlocal keys do not act
            continue
        differ(f"material.{k}", mine.get(k), v)
    differ("geometry.length", cfg.geometry.length, assumes.get("length"))
    differ("geometry.driven_thickness", cfg.geometry.driven_thickness,
           assumes.get("driven_thickness", Geometry.model_fields["driven_thickness"].default))
    return out


def mapping_gap(mapping: dict[str, Any], material_length: float, dimension: int,
                cfg: Config | None = None) -> str | None:
    """Why ``mapping`` does not answer for a material of length ``material_length`` in ``dimension`` D with the
    SPH config ``cfg`` (None: the bar the mapping assumes), or None where it does."""
    fits = mapping["fits"]
    why = []
    if str(dimension) not in fits:
        why.append(f"the mapping has no {dimension}D fit (it has {', '.join(f'{d}D' for d in fits)})")
    else:
        lo, hi = fits[str(dimension)]["l_range"]
        if not lo <= material_length <= hi:
            why.append(f"L = {material_length:g} mm lies outside the lengths it was fitted on, [{lo:.3g}, {hi:.3g}] mm "
                       f"({dimension}D)")
    if cfg is not None:
        why += [f"{k} = {_g(a)}, the mapping was fitted at {_g(b)}"
                for k, a, b in assumption_differences(mapping["assumes"], cfg)]
    return "; ".join(why) or None


def _g(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else repr(v)


def mapping_uncertainty(mapping: dict[str, Any], rec: Recommendation) -> Uncertainty:
    """The parts of the uncertainty of l at a recommendation from ``mapping``: its standard error of the prediction
    (``rec.sigma_l``), and, scaled to L, the largest relative spread between the two criteria and the largest
    drift over its fitted runs (what the mapping says of the runs it was fitted on)."""
    f = mapping["fits"][str(rec.dimension)]
    crit = f.get("criterion", mapping.get("criterion", DEFAULT_CRITERION))
    by = f.get("l_over_h_by_criterion", {})
    rel = [abs(e - w) / r for e, w, r in zip(by.get("energy", []), by.get("width_half", []), by.get(crit, []))
           if None not in (e, w, r) and r]
    drifts = [abs(d) for d in f.get("drift", {}).get(crit, []) if d is not None]
    L = rec.material_length
    n = f.get("n_runs", len(rel))
    return Uncertainty(
        residual=rec.sigma_l, criteria=L * max(rel) if rel else None, drift=L * max(drifts) if drifts else None,
        residual_is="the mapping's standard error of the prediction, from its residual std and covariance",
        criteria_is=f"|l(energy) - l(width_half)| / l, the largest over its {n} fitted runs, times L",
        drift_is=f"|l(2) - l(1.35)| / l of {crit}, the largest over its {n} fitted runs, times L",
    )


# -- the search: h by real calibrations where no mapping covers the case -------------------------------------------


def base_config(spec: str | None, overrides: list[str] | dict | None = None) -> Config:
    """The base config of a search or a check: a case, a TOML file or a run folder (its config), with ``--set``
    overrides."""
    p = Path(spec) if spec is not None else None
    if p is not None and ((p / "summary.json").is_file() or (p / "result.h5").is_file()):
        return load_config(open_run(p).config, overrides)
    return load_config(spec, overrides)


def mapping_bar(mapping: dict[str, Any], dimension: int, overrides: list[str] | dict | None = None) -> Config:
    """The SPH bar a mapping assumes (the paper's finest bar of ``dimension`` D with its settings), with the
    user's ``--set`` overrides over it."""
    a = mapping["assumes"]
    ov = {"load.velocity": a["velocity"], **{f"solver.{k}": a[k] for k in SPH_SETTINGS}, **_assumed_bar(a)}
    cfg = load_config(sph_case(1 if dimension == 1 else 3, max(SPACINGS)), ov)
    return load_config(cfg, overrides) if overrides else cfg


def search_bar(base: Config, dimension: int, n_x: int, h: float, case: str | None = None) -> Config:
    """``base`` as a ``dimension``-D bar of ``n_x`` particles along it at smoothing length ``h`` [mm], run to at
    least 2 L/c_e (the drift window), without VTK output. In 3D the section keeps its width: ``n_t`` scales with
    ``n_x`` (from the base's own, or the paper's 11 across 201), kept odd."""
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
            "mesh": self.mesh, "held": self.held, "max_runs": self.max_runs, "tolerance": self.tolerance,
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
        a, b, c = f["fit"]["a"], f["fit"]["b"], f["fit"]["c"]
        h = (L - b * dp - c) / a if dp is not None else lam * (L - c) / (a * lam + b)
        if h > 0 and math.isfinite(h):
            return h
    return L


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
    h_max = length / 4  # the kernel support 2h fits in half the bar
    if dp is not None:
        n_fixed = max(3, round(length / dp))
        h_min = length / n_fixed
    else:
        n_min = max(3, math.ceil(4 * lam - 1e-9))

    def snap(h: float) -> tuple[int, float]:
        """The lattice's (n_x, h) nearest h, inside the bounds."""
        if dp is not None:
            return n_fixed, float(f"{min(max(h, h_min), h_max):.6g}")
        n = max(n_min, round(lam * length / h))
        return n, lam * length / n

    n0, h0 = snap(_first_guess(mapping, L, dimension, None if dp is None else h_min, lam))
    check_reference(search_bar(base, dimension, n0, h0), "base")  # in its dimension: lateral motion, symmetry
    root = Path(root)
    ref = Reference(base, mesh, root)
    ref.run_all(GRID, jobs)
    steps: list[SearchStep] = []
    cals: dict[tuple[int, float], Calibration] = {}

    def run_at(n_x: int, h: float) -> SearchStep:
        cfg = search_bar(base, dimension, n_x, h)
        folder = root / cached_run_dir(cfg.case, cfg.hash)
        res = run_cached(cfg, None, folder)
        if res.summary.get("status") != "complete":
            raise RuntimeError(f"SPH run {folder} {res.summary.get('status')}: {res.summary.get('error')}")
        cal = calibrate(res, criterion, mesh, ref=ref)
        ell = cal.length
        if ell is None:  # outside the grid: below its first length or above its last
            side = -1 if cal.target[criterion][_tkey(REPORT_TIME)] < ref.value(GRID[0], criterion, REPORT_TIME) else 1
        else:
            side = -1 if ell < L else 1
        st = SearchStep(n_x, length / n_x, h, ell, side, str(folder), bool(res.reused))
        steps.append(st)
        cals[(n_x, h)] = cal
        log.info(f"search run {len(steps)} of at most {max_runs}: n_x = {n_x}, dp = {st.dp:.4g} mm, h = {h:.4g} mm: "
                 + (f"l = {ell:.4g} mm ({100 * (ell - L) / L:+.1f} % of L)" if ell is not None else
                    f"l {'below' if side < 0 else 'above'} the grid"))
        return st

    lo: SearchStep | None = None  # the largest h with l < L
    hi: SearchStep | None = None  # the smallest h with l > L
    moved = 0  # the end the last refinement moved (-1 lo, +1 hi)
    converged, why = False, ""
    n_x, h = n0, h0
    while True:
        if (n_x, h) in cals:
            why = ("the lattice has no h between the bracket's ends" if lo and hi
                   else f"h reached its bound ({h:.4g} mm) without bracketing L")
            break
        st = run_at(n_x, h)
        if st.l is not None and abs(st.l - L) <= tol * L:
            converged, why = True, f"|l - L| <= {tol:g} L"
            break
        end = 0
        if st.side < 0 and (lo is None or st.h > lo.h):
            lo, end = st, -1
        elif st.side > 0 and (hi is None or st.h < hi.h):
            hi, end = st, 1
        if len(steps) >= max_runs:
            why = f"the budget of {max_runs} SPH runs is spent"
            break
        if lo is not None and hi is not None:  # bracketed: regula falsi on log h, or bisection
            xa, xb = math.log(lo.h), math.log(hi.h)
            x = 0.5 * (xa + xb)
            if lo.l is not None and hi.l is not None and not (end != 0 and end == moved):
                fa, fb = lo.l - L, hi.l - L
                xr = (xa * fb - xb * fa) / (fb - fa)
                if xa + 0.05 * (xb - xa) < xr < xb - 0.05 * (xb - xa):
                    x = xr
            moved = end
            h_try = math.exp(x)
            n_x, h = snap(h_try)
            if (n_x, h) in cals and dp is None:  # the nearest whole particle count strictly inside the bracket
                inside = range(min(lo.n_x, hi.n_x) + 1, max(lo.n_x, hi.n_x))
                if len(inside):
                    n_x = min(inside, key=lambda n: abs(lam * length / n - h_try))
                    h = lam * length / n_x
        else:  # not bracketed: along the secant of the last two runs, else by L/l; at most a factor 2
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
            n_x, h = snap(st.h * factor)
            if (n_x, h) == (st.n_x, st.h) and dp is None:
                n_x = st.n_x - 1 if st.side < 0 else st.n_x + 1  # l grows with h, h falls with n_x
                n_x, h = snap(lam * length / max(n_x, n_min))
    known = [x for x in steps if x.l is not None]
    best = min(known, key=lambda x: abs(x.l - L)) if known else None
    out = SearchResult(L, dimension, criterion, int(mesh), "dp" if dp is not None else "lambda", max_runs, tol,
                       steps, converged, why, best)
    if best is not None:
        cal = cals[(best.n_x, best.h)]
        out.calibration = cal
        res = open_run(best.folder)
        d_sph = at_time(res, "dissipated_damage", REPORT_TIME)
        d_fe = ref.value(L, "energy", REPORT_TIME)
        out.check = {"sph_run": best.folder, "sph_dissipated_damage": d_sph, "nonlocal_dissipated_damage": d_fe,
                     "relative_difference": (d_sph - d_fe) / d_fe}
        if criterion == "width_half":
            w_sph, w_fe = at_time(res, "width_half", REPORT_TIME), ref.value(L, "width_half", REPORT_TIME)
            out.check.update({"sph_width_half": w_sph, "nonlocal_width_half": w_fe,
                              "width_relative_difference": (w_sph - w_fe) / w_fe})
        u = cal.uncertainty()
        out.uncertainty = Uncertainty(abs(best.l - L), u.criteria, u.drift,
                                      residual_is="the search's |l - L| at the verifying run",
                                      criteria_is=u.criteria_is, drift_is=u.drift_is)
    return out


# -- a mapping from the user's runs --------------------------------------------------------------------------------


def collect_runs(specs: list[str]) -> list[Path]:
    """The run folders that ``specs`` name: a run folder (summary.json or result.h5), a sweep folder (its
    ``runs/<slug>/``), or a folder of run folders."""
    found: list[Path] = []
    for spec in specs:
        p = Path(spec)
        if not p.exists():
            raise InputError("--fit", spec, "does not exist: give run folders, a sweep folder or a folder of runs")
        if (p / "summary.json").is_file() or (p / "result.h5").is_file():
            found.append(p)
            continue
        parent = p / "runs" if (p / "runs").is_dir() else p
        subs = sorted(q for q in parent.iterdir() if q.is_dir() and ((q / "summary.json").is_file()
                                                                    or (q / "result.h5").is_file()))
        if not subs:
            raise InputError("--fit", spec, "holds no run: give run folders (summary.json), a sweep folder "
                             "(runs/<slug>/) or a folder of run folders")
        found += subs
    return list(dict.fromkeys(found))


def fit_runs(specs: list[str], criterion: str = DEFAULT_CRITERION, mesh: int = DEFAULT_MESH,
             root: str | Path = DEFAULT_ROOT, jobs: int = 1) -> tuple[dict, list[Calibration]]:
    """Calibrate the user's SPH runs (:func:`collect_runs`; FE and incomplete runs are left out, with a notice)
    and fit a mapping per dimension with at least 4 of them. The runs must share what a mapping assumes (SPH
    settings, velocity, ramp, material, length, driven layers): one that differs is refused, naming the key and
    both runs. Each reference is built for the runs' material and load (cached in ``root``)."""
    results: list[Result] = []
    left: dict[str, list[str]] = {}
    for folder in collect_runs(specs):
        res = open_run(folder)
        if not method_of(res.config.solver.method).calibratable:
            left.setdefault("not SPH", []).append(str(folder))
            continue
        if res.summary.get("status") != "complete":
            left.setdefault(f"status {res.summary.get('status')}", []).append(str(folder))
            continue
        check_reference(res.config, f"run {folder}:")
        results.append(res)
    for why, folders in left.items():
        more = f" and {len(folders) - 3} more" if len(folders) > 3 else ""
        log.notice(f"left out of the fit ({why}): {', '.join(folders[:3])}{more}")
    if not results:
        raise InputError("--fit", " ".join(specs), "holds no complete SPH run to calibrate")
    first = results[0]
    a0 = _assumes(first.config)
    for res in results[1:]:
        diffs = assumption_differences(a0, res.config)
        if diffs:
            k, mine, theirs = diffs[0]
            raise InputError(k, mine, f"run {res.path} differs from run {first.path} ({k} = {_g(theirs)}): a mapping "
                             "assumes one material, load and set of SPH settings; fit such runs apart")
    ref = Reference(first.config, mesh, root)
    ref.run_all(GRID, jobs, progress=log.level() > 0)
    cals: list[Calibration] = []
    for res in results:
        c = calibrate(res, criterion, mesh, ref=ref)
        c.case = str(res.path)
        log.info(f"{res.path}: l = {c.length:.4g} mm (l/h = {c.length / c.h:.3f})" if c.length
                 else f"{res.path}: not matched")
        cals.append(c)
    fits = {}
    for dim in sorted({c.dimension for c in cals}):
        rows = [c for c in cals if c.dimension == dim]
        n_ok = sum(c.l[criterion][_tkey(REPORT_TIME)] is not None for c in rows)
        if n_ok < 4:
            log.notice(f"{dim}D: {n_ok} calibrated runs, a fit needs at least 4: no {dim}D fit")
            continue
        fits[dim] = fit_mapping(rows, criterion)
    if not fits:
        counts = ", ".join(f"{d}D: {sum(c.dimension == d for c in cals)}" for d in sorted({c.dimension for c in cals}))
        raise InputError("--fit", " ".join(specs), f"a mapping needs at least 4 calibrated runs of one dimension; "
                         f"{counts}")
    doc = mapping_document(fits, first.config, mesh)
    doc["criterion"] = criterion
    doc["assumes"] = a0
    doc["sources"] = [str(r.path) for r in results]
    return doc, cals


def _assumes(cfg: Config) -> dict[str, Any]:
    """What a mapping fitted on runs of ``cfg``'s physics assumes (as :func:`mapping_document` records it, with the
    ramp and the driven layers too)."""
    s = cfg.solver
    return {"method": "sph", **{k: getattr(s, k) for k in SPH_SETTINGS}, "velocity": cfg.load.velocity,
            "ramp_time": cfg.load.ramp_time, "material": cfg.material.model_dump(), "length": cfg.geometry.length,
            "driven_thickness": cfg.geometry.driven_thickness}
