"""The mapping l = a h + b dp + c between SPH's smoothing length and the characteristic length of nonlocal damage,
and its inverse.

* :func:`fit_mapping`: over calibrated runs (:func:`tlsph.paper.calibrate.calibrate`), 1D and 3D apart, l/h (mean
  and coefficient of variation) and the least-squares fit l = a h + b dp + c with its residuals and the standard
  error of a prediction; :func:`mapping_document`: the mapping as written to JSON, with what it assumes
  (:func:`assumes`); :func:`fit_experiments`: the built-in fit over the paper's experiment runs;
  :func:`fit_runs`: the mapping from the user's own runs (run folders, a sweep folder's ``runs/<slug>/``).
* :func:`recommend`: the inverse, which h (or which dp at a given lambda) makes SPH regularise like a material of
  characteristic length L (:func:`line_point`); :func:`verify` runs that SPH bar and the nonlocal FE bar at L.
* :func:`mapping_gap`: why a mapping does not answer (L outside its range, another material, velocity, SPH
  setting or criterion); :func:`mapping_uncertainty`: its uncertainty, part by part.

Units: mm, tonne, s, N, MPa, mJ; energies per mm^2 of cross-section; times in L/c_e.
"""

from __future__ import annotations

import datetime
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tlsph import __version__, log
from tlsph.config import Config
from tlsph.config.load import read_input
from tlsph.config.schema import MATERIAL_LATER_KEYS, Geometry
from tlsph.driver.runner import run_cached
from tlsph.errors import InputError, StudyError
from tlsph.io.atomic import write_text_atomic
from tlsph.io.folder import open_run
from tlsph.io.provenance import git_commit
from tlsph.io.result import Result
from tlsph.paper.calibrate import (
    CRITERIA, DEFAULT_CRITERION, DEFAULT_ROOT, DRIFT_IS, Calibration, Reference, Uncertainty, at_time, calibrate,
    check_reference, search_bar, tkey,
)
from tlsph.plan.paper import (
    CALIBRATE_DIR, DEFAULT_MESH, GRID, REPORT_TIME, SPACINGS, THICKNESS, cached_run_dir, experiment_dims,
    experiment_runs, sph_case, sph_run_dir,
)
from tlsph.problem.methods import method_of

SPH_SETTINGS = ("kernel", "av_alpha", "av_beta", "hourglass", "xsph", "cfl")  # what a mapping assumes


# -- the mapping ---------------------------------------------------------------------------------------------------


def fit_mapping(cals: list[Calibration], criterion: str = DEFAULT_CRITERION) -> dict[str, Any]:
    """l/h statistics and the least-squares fit l = a h + b dp + c of calibrations of one dimension."""
    rows = [c for c in cals if c.l[criterion][tkey(REPORT_TIME)] is not None]
    if len(rows) < 4:
        raise ValueError(f"a mapping needs at least 4 calibrated runs, got {len(rows)}")
    h = np.array([c.h for c in rows])
    dp = np.array([c.dp for c in rows])
    ell = np.array([c.l[criterion][tkey(REPORT_TIME)] for c in rows])
    A = np.column_stack([h, dp, np.ones_like(h)])
    coef, *_ = np.linalg.lstsq(A, ell, rcond=None)
    res = ell - A @ coef
    dof = max(len(ell) - 3, 1)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(A.T @ A)
    ratio = ell / h
    other = {crit: [c.l[crit][tkey(REPORT_TIME)] / c.h if c.l[crit][tkey(REPORT_TIME)] else None for c in rows]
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


def assumes(cfg: Config) -> dict[str, Any]:
    """What a mapping fitted on runs of ``cfg``'s physics assumes: the method, the SPH settings, the velocity, the
    material, the bar's length, the ramp and the driven layers (:func:`assumption_differences` compares a config
    with it; :func:`assumed_overrides` sets it on a bar)."""
    s = cfg.solver
    return {"method": "sph", **{k: getattr(s, k) for k in SPH_SETTINGS}, "velocity": cfg.load.velocity,
            "material": cfg.material.model_dump(), "length": cfg.geometry.length, "ramp_time": cfg.load.ramp_time,
            "driven_thickness": cfg.geometry.driven_thickness}


def mapping_document(fits: dict[int, dict], sph_cfg: Config, mesh: int,
                     criterion: str = DEFAULT_CRITERION) -> dict[str, Any]:
    """The mapping as written to JSON: the fits per dimension and what they assume (:func:`assumes`)."""
    return {
        "tlsph_version": __version__, "commit": git_commit(), "date": datetime.date.today().isoformat(),
        "reference": f"nonlocal FE, gauss weight, {mesh} elements", "criterion": criterion,
        "assumes": assumes(sph_cfg),
        "fits": {str(dim): f for dim, f in fits.items()},
    }


PACKAGED_MAPPING = Path(__file__).resolve().parents[1] / "data" / "mapping.json"  # tlsph/data/


def read_mapping(path: str | Path | None = None) -> dict[str, Any]:
    """A mapping file (the packaged one without ``path``): read as an input file (:func:`tlsph.config.load.read_input`:
    a regular file of at most 1 MiB) and checked (:func:`check_mapping`); every fault an InputError on ``--mapping``."""
    p = Path(path) if path is not None else PACKAGED_MAPPING
    raw = read_input(p, "--mapping")
    try:
        doc = json.loads(raw.decode("utf-8"))
    except RecursionError:
        raise InputError("--mapping", str(p), "must be a mapping written by `tlsph calibrate --fit [FOLDER|RUN...]` "
                         "(it is JSON nested more deeply than Python's reader can read)") from None
    except (UnicodeDecodeError, ValueError) as e:
        raise InputError("--mapping", str(p),
                         f"must be a mapping written by `tlsph calibrate --fit [FOLDER|RUN...]` ({e})") from None
    check_mapping(doc, p)
    return doc


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def check_mapping(doc: Any, path: str | Path = "mapping") -> None:
    """Refuse (InputError on ``--mapping``, naming the entry) a mapping document without what the commands read
    from it: ``reference``, ``tlsph_version`` and ``date`` (strings), ``criterion``, ``assumes`` (velocity, the SPH settings, length, a material table), and ``fits`` by
    dimension, each with ``fit`` {a, b, c} (finite, a > 0), ``l_range``, ``h_range`` and ``dp_range`` (two finite
    numbers, low <= high)."""
    def bad(where: str, rule: str) -> InputError:
        return InputError("--mapping", str(path), f"{where} {rule} (a mapping is written by `tlsph calibrate --fit "
                                                  "[FOLDER|RUN...] --mapping FILE`)")

    if not isinstance(doc, dict):
        raise bad("the document", "must be a JSON object")
    for k in ("reference", "tlsph_version", "date"):
        if not isinstance(doc.get(k), str):
            raise bad(k, "must be a string")
    if not isinstance(doc.get("criterion"), str) or doc["criterion"] not in CRITERIA:
        raise bad("criterion", f"must be one of {', '.join(CRITERIA)}")
    a = doc.get("assumes")
    if not isinstance(a, dict):
        raise bad("assumes", "must be an object")
    for k in ("velocity", "length"):
        if not _number(a.get(k)) or not a[k] > 0:
            raise bad(f"assumes.{k}", "must be a positive number")
    for k in SPH_SETTINGS:
        if k not in a:
            raise bad(f"assumes.{k}", "is missing")
    if not isinstance(a.get("material", {}), dict):
        raise bad("assumes.material", "must be an object")
    fits = doc.get("fits")
    if not isinstance(fits, dict) or not fits:
        raise bad("fits", "must be an object with a fit for each dimension (\"1\", \"3\")")
    for dim, f in fits.items():
        if dim not in ("1", "2", "3") or not isinstance(f, dict):
            raise bad(f"fits.{dim}", "must be a dimension 1, 2 or 3 holding an object")
        fit = f.get("fit")
        if not isinstance(fit, dict) or not all(_number(fit.get(k)) for k in ("a", "b", "c")) or not fit["a"] > 0:
            raise bad(f"fits.{dim}.fit", "must hold finite numbers a (> 0), b and c")
        if not _number(fit.get("residual_std")) or fit["residual_std"] < 0:
            raise bad(f"fits.{dim}.fit.residual_std", "must be a finite number >= 0 [mm]")
        cov = fit.get("cov")
        if not (isinstance(cov, list) and len(cov) == 3 and all(isinstance(r, list) and len(r) == 3
                                                                and all(_number(x) for x in r) for r in cov)):
            raise bad(f"fits.{dim}.fit.cov", "must be a 3 x 3 list of finite numbers (the covariance of a, b, c)")
        for k in ("l_range", "h_range", "dp_range"):
            r = f.get(k)
            if not (isinstance(r, list) and len(r) == 2 and all(_number(x) for x in r) and r[0] <= r[1]):
                raise bad(f"fits.{dim}.{k}", "must be [low, high], two finite numbers")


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


def line_point(fit: dict[str, Any], material_length: float, dp: float | None = None,
               lam: float | None = None) -> tuple[float, float]:
    """(dp, h) [mm] on the fitted line a h + b dp + c = L (``fit``: a mapping's ``fits[dim]["fit"]``): h at the
    given ``dp``, or dp and h = ``lam`` dp. No lattice, no bounds: :func:`recommend` puts it on the bar's lattice,
    a search starts from it."""
    a, b, c = fit["a"], fit["b"], fit["c"]
    if dp is not None:
        return dp, (material_length - b * dp - c) / a
    dp = (material_length - c) / (a * lam + b)
    return dp, lam * dp


def _usable(fit: dict[str, Any], dimension: int, material_length: float, **point: float) -> None:
    """Refuse (InputError on ``--mapping``) a fit whose line gives a non-finite h or dp (coefficients so large that
    a h + b dp + c overflows): the mapping is at fault, not the --dp or --lambda given."""
    (name, value), = point.items()
    if not math.isfinite(value):
        raise InputError("--mapping", f"fits.{dimension}.fit = a {fit['a']:g}, b {fit['b']:g}, c {fit['c']:g}",
                         f"gives {name} = {value} mm for L = {material_length:g} mm: not a usable fit (refit it with "
                         "`tlsph calibrate --fit FOLDER|RUN... --mapping FILE`)")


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
                         "runs there (tlsph.paper.search.search), or fit a mapping from your own runs with "
                         "`tlsph calibrate --fit FOLDER|RUN...` and use it with --mapping FILE")
    if (dp is None) == (lam is None):
        raise InputError("--dp", dp, "give exactly one of --dp DP [mm] or --lambda LAM")
    length = mapping["assumes"]["length"]
    if dp is not None:
        if not dp > 0:
            raise InputError("--dp", dp, "must be > 0 [mm]")
        n_x = max(3, round(length / dp))
        dp_used = length / n_x
        h = line_point(f["fit"], material_length, dp=dp_used)[1]
        _usable(f["fit"], dimension, material_length, h=h)
    else:
        if not lam >= 1:
            raise InputError("--lambda", lam, "must be >= 1")
        dp0 = line_point(f["fit"], material_length, lam=lam)[0]
        _usable(f["fit"], dimension, material_length, dp=dp0)
        if not dp0 > 0:
            raise InputError("--lambda", lam, f"no positive dp gives l = {material_length} mm at this lambda")
        ratio = length / dp0  # (inf for a dp0 below 1e-306, from a mapping of an absurd slope a)
        n_max = next(m.le for m in Geometry.model_fields["n_x"].metadata if hasattr(m, "le"))
        if not ratio <= n_max:
            raise InputError("--lambda", lam, f"gives dp = {dp0:.3g} mm, n_x = "
                             f"{round(ratio) if math.isfinite(ratio) else 'inf'} particles on the "
                             f"{length:g} mm bar, more than geometry.n_x allows ({n_max}): give a smaller lambda")
        n_x = max(3, round(ratio))
        dp_used = length / n_x
        h = lam * dp_used
    if not h >= dp_used:
        raise InputError("--material-length", material_length, f"needs h = {h:.3g} mm < dp = {dp_used:.3g} mm: "
                         "use a finer dp")
    if not h <= length / 4:  # (a mapping of an absurd slope a gives an h no bar can have)
        raise InputError("--material-length", material_length, f"needs h = {h:.3g} mm, more than the "
                         f"{length:g} mm bar allows (h <= length/4 = {length / 4:g} mm: the kernel support 2h must "
                         "fit in half the bar)")
    cov = np.asarray(f["fit"]["cov"])
    x = np.array([h, dp_used, 1.0])
    sigma = math.sqrt(max(float(x @ cov @ x), 0.0) + f["fit"]["residual_std"] ** 2)
    return Recommendation(material_length, dimension, dp_used, h, h / dp_used, n_x, sigma)


def sph_overrides(rec: Recommendation, mapping: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The case and overrides of the recommended SPH bar (the settings the mapping assumes)."""
    n = max(SPACINGS)  # the paper's finest bar, 201 x 11 x 11
    base = sph_case(1 if rec.dimension == 1 else 3, n)
    ov: dict[str, Any] = {"geometry.n_x": rec.n_x, "solver.h": rec.h, "output.vtk": False,
                          "case": f"recommended-{rec.dimension}d-L{rec.material_length:g}",
                          **assumed_overrides(mapping["assumes"])}
    if rec.dimension == 3:
        ov["geometry.n_t"] = max(3, round(THICKNESS[n] * rec.n_x / n) | 1)  # the paper's 11 across 201, kept odd
    return base, ov


def assumed_overrides(a: dict[str, Any]) -> dict[str, Any]:
    """Overrides for what a mapping assumes (``a``: its ``assumes``): the velocity, the SPH settings, the
    material, the bar's length and, where the mapping records them, the ramp and the driven layers (the shipped
    mapping does not: its runs had the sph-* cases' own, so its bars are the same configs)."""
    ov = {"load.velocity": a["velocity"], **{f"solver.{k}": a[k] for k in SPH_SETTINGS}}
    ov.update({f"material.{k}": v for k, v in a.get("material", {}).items() if v is not None})
    if "length" in a:
        ov["geometry.length"] = a["length"]
    if "ramp_time" in a:
        ov["load.ramp_time"] = a["ramp_time"]
    if "driven_thickness" in a:
        ov["geometry.driven_thickness"] = a["driven_thickness"]
    return ov


def dissipation_check(sph: Result, ref: Reference, material_length: float,
                      criterion: str = DEFAULT_CRITERION) -> dict[str, Any]:
    """The SPH run ``sph`` against the nonlocal FE bar of ``ref`` at l = ``material_length``: their damage
    dissipations at the report time and the relative difference (and, for the criterion ``width_half``, their
    width_half too); ``sph_run`` is the run's folder, ``sph_case`` its case name."""
    d_sph = at_time(sph, "dissipated_damage", REPORT_TIME)
    d_fe = ref.value(material_length, "energy", REPORT_TIME)
    out: dict[str, Any] = {"sph_run": str(sph.path), "sph_case": sph.config.case, "sph_dissipated_damage": d_sph,
                           "nonlocal_dissipated_damage": d_fe, "relative_difference": (d_sph - d_fe) / d_fe}
    if criterion == "width_half":
        w_sph, w_fe = at_time(sph, "width_half", REPORT_TIME), ref.value(material_length, "width_half", REPORT_TIME)
        out.update({"sph_width_half": w_sph, "nonlocal_width_half": w_fe,
                    "width_relative_difference": (w_sph - w_fe) / w_fe})
    return out


def verify(rec: Recommendation, mapping: dict[str, Any], root: str | Path = DEFAULT_ROOT,
           mesh: int = DEFAULT_MESH, base: Config | None = None) -> dict[str, Any]:
    """Run the recommended SPH bar and the nonlocal FE bar at the material length: :func:`dissipation_check`
    and the SPH run's wall time. ``base``: the user's base config (its material, load, SPH settings;
    :func:`tlsph.paper.calibrate.search_bar` sets n_x and h), else the bar the mapping assumes
    (:func:`sph_overrides`). A failed SPH run raises :class:`StudyError`."""
    if base is None:
        case, ov = sph_overrides(rec, mapping)
        sph = run_cached(case, ov, Path(root) / ov["case"])
    else:
        cfg = search_bar(base, rec.dimension, rec.n_x, rec.h, f"recommended-{rec.dimension}d-L{rec.material_length:g}")
        check_reference(cfg, "base")
        sph = run_cached(cfg, None, Path(root) / cached_run_dir(cfg.case, cfg.hash))
    if sph.summary.get("status") != "complete":
        raise StudyError(f"the verifying SPH run {sph.path} {sph.summary.get('status')}: {sph.summary.get('error')}")
    ref = Reference(sph.config, mesh, root)
    return {**dissipation_check(sph, ref, rec.material_length),
            "sph_wall_s": float(sph.summary.get("wall_s") or 0.0)}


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
    m = cfg.material
    fields = type(m).model_fields
    theirs = assumes.get("material", {})
    for k in fields:  # every field: a key the assumptions leave out is at its default there (a later key)
        if k.startswith("nonlocal_"):  # SPH regularises through its kernel: the nonlocal keys do not act
            continue
        if k in theirs or k in MATERIAL_LATER_KEYS:
            differ(f"material.{k}", getattr(m, k), theirs.get(k, fields[k].default))
    differ("geometry.length", cfg.geometry.length, assumes.get("length"))
    differ("geometry.driven_thickness", cfg.geometry.driven_thickness,
           assumes.get("driven_thickness", Geometry.model_fields["driven_thickness"].default))
    return out


def mapping_gap(mapping: dict[str, Any], material_length: float, dimension: int,
                cfg: Config | None = None, criterion: str | None = None) -> str | None:
    """Why ``mapping`` does not answer for a material of length ``material_length`` in ``dimension`` D with the
    SPH config ``cfg`` (None: the bar the mapping assumes) and the ``criterion`` (None: the mapping's), or None
    where it does."""
    fits = mapping["fits"]
    why = []
    fitted = mapping.get("criterion", DEFAULT_CRITERION)
    if criterion is not None and criterion != fitted:
        why.append(f"criterion {criterion} asked, the mapping was fitted with criterion {fitted}")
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
        drift_is=f"{DRIFT_IS} / l of {crit}, the largest over its {n} fitted runs, times L",
    )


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
        check_reference(res.config, f"run {folder}")
        results.append(res)
    for why, folders in left.items():
        more = f" and {len(folders) - 3} more" if len(folders) > 3 else ""
        log.notice(f"left out of the fit ({why}): {', '.join(folders[:3])}{more}")
    if not results:
        raise InputError("--fit", " ".join(specs), "holds no complete SPH run to calibrate")
    first = results[0]
    a0 = assumes(first.config)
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
        n_ok = sum(c.l[criterion][tkey(REPORT_TIME)] is not None for c in rows)
        if n_ok < 4:
            log.notice(f"{dim}D: {n_ok} calibrated runs, a fit needs at least 4: no {dim}D fit")
            continue
        fits[dim] = fit_mapping(rows, criterion)
    if not fits:
        counts = ", ".join(f"{d}D: {sum(c.dimension == d for c in cals)}" for d in sorted({c.dimension for c in cals}))
        raise InputError("--fit", " ".join(specs), f"a mapping needs at least 4 calibrated runs of one dimension; "
                         f"{counts}")
    doc = mapping_document(fits, first.config, mesh, criterion)
    doc["sources"] = [str(r.path) for r in results]
    return doc, cals

