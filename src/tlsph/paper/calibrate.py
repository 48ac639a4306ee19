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

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["length"] = self.length
        d["drift"] = {c: self.drift(c) for c in CRITERIA}
        return d


def _tkey(t: float) -> str:
    return f"{t:g}"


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
    if sph.summary.get("status") != "complete":
        raise InputError("run", cfg.case, f"is not complete (status {sph.summary.get('status')})")
    last = float(sph.history["time_c"][-1])
    if last < max(TIMES) - 1e-9:
        raise InputError("output.end_time", last, f"the SPH run must reach {max(TIMES):g} L/c_e (the drift window)")
    d = derive(cfg)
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
        raise InputError("--mapping", str(p), f"must be a mapping written by `tlsph calibrate --fit` ({e})") from None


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
                         "a mapping does not extrapolate: fit one for your range (`tlsph calibrate --fit`)")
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
                          **{f"solver.{k}": a[k] for k in SPH_SETTINGS}}
    if rec.dimension == 3:
        ov["geometry.n_t"] = max(3, round(THICKNESS[n] * rec.n_x / n) | 1)  # the paper's 11 across 201, kept odd
    return base, ov


def verify(rec: Recommendation, mapping: dict[str, Any], root: str | Path = DEFAULT_ROOT,
           mesh: int = DEFAULT_MESH) -> dict[str, float]:
    """Run the recommended SPH bar and the nonlocal FE bar at the material length; their damage dissipations at
    the report time and the relative difference."""
    base, ov = sph_overrides(rec, mapping)
    sph = run_cached(base, ov, Path(root) / ov["case"])
    ref = Reference(sph.config, mesh, root)
    d_sph = at_time(sph, "dissipated_damage", REPORT_TIME)
    d_fe = ref.value(rec.material_length, "energy", REPORT_TIME)
    return {"sph_dissipated_damage": d_sph, "nonlocal_dissipated_damage": d_fe, "relative_difference":
            (d_sph - d_fe) / d_fe, "sph_wall_s": float(sph.summary.get("wall_s") or 0.0), "sph_case": base}


def load_run(spec: str, root: str | Path = RUNS) -> Result:
    """A run folder (with summary.json, or any folder that is not a built-in case's name: :func:`open_run` names
    what it lacks), or an SPH case run (or reused) into ``root/sph/<case>``, where ``tlsph reproduce`` keeps its
    runs."""
    p = Path(spec)
    if (p / "summary.json").is_file() or (p.is_dir() and spec not in cases.REGISTRY):
        return open_run(p)
    cfg = load_config(spec)
    if not method_of(cfg.solver.method).calibratable:
        raise InputError("run", spec, "must be an SPH run or case (calibrate measures SPH against nonlocal FE)")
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
