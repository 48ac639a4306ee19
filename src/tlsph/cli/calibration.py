"""The ``tlsph calibrate`` command: input checks, the modes of :mod:`tlsph.paper.calibrate`, :mod:`tlsph.paper.mapping`
and :mod:`tlsph.paper.search`, and what they print.

* ``tlsph calibrate RUN_DIR|CASE [--set KEY=VALUE] [--criterion energy|width_half] [--mesh N]``: l of one SPH
  run (refused, naming the key, where the nonlocal FE reference does not describe it: a 2D/3D bar not in uniaxial
  strain, a material without damage, thin driven layers);
* ``tlsph calibrate --material-length L --dp DP | --lambda LAM [--dimension 1|2|3] [CASE|FILE.toml|RUN_DIR |
  --base SPEC] [--set KEY=VALUE] [--max-runs N]``: the SPH settings that regularise like a material of length L:
  from the mapping (``--mapping FILE``, default the shipped one) where it covers the case, checked by one SPH run
  against the nonlocal FE bar; else (L outside its range, another material, velocity, SPH setting or
  ``--criterion``, 2D, or ``--search``) searched by real calibrations of at most N SPH runs;
* ``tlsph calibrate --fit [--quick]``: every experiment run at 1e5 mm/s, and the mapping l = a h + b dp + c;
  ``tlsph calibrate --fit FOLDER|RUN... [--mapping FILE]``: the mapping from the user's runs (a sweep folder's
  ``runs/<slug>/`` included), written where ``--mapping FILE`` reads it.

Every answer prints its uncertainty part by part (residual, the spread between the criteria, the drift over the
window) and their root-sum-square, an indicative total (not a confidence interval); ``--json`` carries the same
parts.

Units: mm; energies in mJ per mm^2 of cross-section; times in L/c_e.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from tlsph.config.schema import Geometry
from tlsph.errors import InputError
from tlsph.io.atomic import write_text_atomic
from tlsph.paper import calibrate as cb
from tlsph.paper import mapping as mp
from tlsph.paper import search as sr
from tlsph.plan.paper import CALIBRATE_DIR, MAPPING_JSON, TIMES

DIMENSIONS = (1, 2, 3)  # --dimension: a mapping is fitted in 1D and 3D; a 2D answer is searched


def _n_x_bound(kind: str) -> int:
    return next(getattr(m, kind) for m in Geometry.model_fields["n_x"].metadata if hasattr(m, kind))


N_X_MIN, N_X_MAX = _n_x_bound("ge"), _n_x_bound("le")  # geometry.n_x: the bar's lattice, dp = length/n_x
LAMBDA_MAX = N_X_MAX / 4  # h = lambda dp <= length/4 (2h fits in half the bar) at the finest lattice


def _grouped(n: float) -> str:
    return f"{n:,.0f}".replace(",", " ")  # 50 000 000


DP_RULE = f"dp = length/n_x with {N_X_MIN} <= geometry.n_x <= {_grouped(N_X_MAX)}"
LAMBDA_RULE = (f"must be a finite number from 1 to {_grouped(LAMBDA_MAX)} (h = lambda dp: h >= dp, and the support 2h "
               f"fits in half the bar, lambda <= n_x/4 with n_x <= {_grouped(N_X_MAX)})")


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def check_spacing(dp: float | None, length: float) -> None:
    """Refuse (InputError naming ``--dp``) a spacing the bar of ``length`` [mm] cannot have on its lattice:
    dp from length/N_X_MAX to length/N_X_MIN."""
    if dp is None:
        return
    lo, hi = length / N_X_MAX, length / N_X_MIN
    if not lo * (1 - 1e-9) <= dp <= hi * (1 + 1e-9):
        raise InputError("--dp", dp, f"must be from length/{_grouped(N_X_MAX)} to length/{N_X_MIN} = [{lo:.4g}, "
                         f"{hi:.4g}] mm for the {length:g} mm bar ({DP_RULE})")


def _check(args) -> None:
    if args.criterion is not None and args.criterion not in cb.CRITERIA:
        raise InputError("--criterion", args.criterion, f"must be one of {', '.join(cb.CRITERIA)}")
    if args.mesh is not None and not 101 <= args.mesh <= 20001:
        raise InputError("--mesh", args.mesh, "must be an element count in [101, 20001]")
    if args.dimension is not None and args.dimension not in DIMENSIONS:
        raise InputError("--dimension", args.dimension, "must be 1, 2 or 3 (2: searched by SPH runs, the mapping "
                         "has 1D and 3D fits)")
    if not str(args.out).strip():  # Path("") is the current folder: runs and calibrate/ would land there
        raise InputError("--out", args.out, "must name a folder (an empty path would write into the current folder)")
    fit = args.fit is not None
    material = args.material_length is not None
    if args.spec and args.base:
        raise InputError("--base", args.base, f"give the base config once: as RUN_DIR|CASE ({args.spec}) or as --base")
    modes = [bool(args.spec) and not material, material, fit]
    if sum(modes) != 1:
        raise InputError("calibrate", args.spec or "", "give exactly one of RUN_DIR|CASE, --material-length L or --fit")
    if material and not (_finite(args.material_length) and args.material_length > 0):
        raise InputError("--material-length", args.material_length, "must be a finite length > 0 [mm]")
    if material and (args.dp is None) == (args.lam is None):
        raise InputError("--dp", args.dp, "give exactly one of --dp DP [mm] or --lambda LAM with --material-length")
    if material and args.dp is not None and not (_finite(args.dp) and args.dp > 0):
        raise InputError("--dp", args.dp, f"must be a finite spacing > 0 [mm], at most the bar's length/{N_X_MIN} "
                         f"({DP_RULE})")
    if material and args.lam is not None and not (_finite(args.lam) and 1 <= args.lam <= LAMBDA_MAX):
        raise InputError("--lambda", args.lam, LAMBDA_RULE)
    if not material and (args.dp is not None or args.lam is not None):
        raise InputError("--dp" if args.dp is not None else "--lambda", args.dp or args.lam,
                         "applies with --material-length only")
    if not material:
        for flag, given in (("--base", args.base), ("--max-runs", args.max_runs), ("--search", args.search or None)):
            if given is not None:
                raise InputError(flag, given, "applies with --material-length only")
    if args.max_runs is not None and not args.max_runs >= 1:
        raise InputError("--max-runs", args.max_runs, "must be >= 1 (SPH runs the search may make)")
    if fit and args.overrides:
        raise InputError("--set", args.overrides[0], "does not apply with --fit (the runs' configs are fitted as run)")
    if fit and args.fit and args.quick:
        raise InputError("--quick", True, "applies with --fit alone (the built-in experiments), not with FOLDER|RUN")


def _dissipation_text(v: dict) -> str:
    """A dissipation check (:func:`tlsph.paper.mapping.dissipation_check`) in words."""
    return (f"the SPH bar dissipates {v['sph_dissipated_damage']:.4g} mJ/mm^2 at {cb.REPORT_TIME:g} L/c_e, the "
            f"nonlocal FE bar at l = L {v['nonlocal_dissipated_damage']:.4g} mJ/mm^2 "
            f"({100 * v['relative_difference']:+.1f} %)")


def _l(x) -> str:
    return "-" if x is None else f"{x:.4g} mm"


def print_calibration(c: cb.Calibration) -> None:
    t = cb.tkey(cb.REPORT_TIME)
    print(f"calibration of {c.case} ({c.dimension}D, dp = {c.dp:.4g} mm, h = {c.h:.4g} mm, lambda = {c.lam:.3g}) "
          f"against nonlocal FE ({c.mesh} elements, gauss weight), at t = {cb.REPORT_TIME:g} L/c_e:")
    for crit in cb.CRITERIA:
        ell = c.l[crit][t]
        mark = "  (chosen)" if crit == c.criterion else ""
        ratio = f", l/h = {ell / c.h:.3f}, l/dp = {ell / c.dp:.3f}" if ell else ""
        print(f"  {crit:>10}: l = {_l(ell)}{ratio}{mark}")
    ls_ = ", ".join(f"l({t:g})" for t in TIMES)
    print(f"  drift of l over {cb.WINDOW} ({ls_}; (l({TIMES[-1]:g}) - l({TIMES[0]:g})) / l({cb.REPORT_TIME:g})):")
    for crit in cb.CRITERIA:
        ls = c.l[crit]
        d = c.drift(crit)
        print(f"  {crit:>10}: {', '.join(_l(ls[cb.tkey(t)]) for t in TIMES)}; "
              f"drift {'-' if d is None else f'{100 * d:+.1f} %'}")
    units = {"energy": "mJ/mm^2", "width_half": "mm"}
    print(f"  SPH values matched at {cb.REPORT_TIME:g} L/c_e: " + ", ".join(
        f"{crit} {c.target[crit][t]:.4g} {units[crit]}" for crit in cb.CRITERIA))


def print_uncertainty(u: cb.Uncertainty, what: str = "l") -> None:
    """The uncertainty of ``what``, each part on its own line, then their root-sum-square (indicative: "-" where
    no part is known)."""
    def mm(v):
        return "-" if v is None else f"+-{v:.2g} mm"

    rows = [(f"{u.residual_name}:", u.residual, u.residual_is),
            ("spread between the criteria:", u.criteria, u.criteria_is),
            (f"drift over {cb.WINDOW}:", u.drift, u.drift_is)]
    width = max(len(name) for name, _, _ in rows) + 1
    print(f"  uncertainty of {what} (root-sum-square of the parts below, indicative): {mm(u.total)}")
    for name, v, is_ in rows:
        print(f"    {name:<{width}} {mm(v)}: {is_}")


def _one(args) -> int:
    res = cb.load_run(args.spec, args.out, args.overrides)
    c = cb.calibrate(res, args.criterion or cb.DEFAULT_CRITERION, args.mesh or cb.DEFAULT_MESH,
                     Path(args.out) / CALIBRATE_DIR)
    print_calibration(c)
    print_uncertainty(c.uncertainty())
    if args.json:
        write_text_atomic(Path(args.json), json.dumps(c.as_dict(), indent=1) + "\n")
    return 0 if c.length is not None else 1


def print_mapping(doc: dict) -> None:
    print(f"mapping ({doc['reference']}, criterion {doc['criterion']}, tlsph {doc['tlsph_version']}):")
    for dim, f in doc["fits"].items():
        a, b, c = f["fit"]["a"], f["fit"]["b"], f["fit"]["c"]
        print(f"  {dim}D, {f['n_runs']} runs: l/h = {f['l_over_h_mean']:.3f} (CV {100 * f['l_over_h_cv']:.1f} %); "
              f"l = {a:.4f} h {b:+.4f} dp {c:+.4f} mm, residual std {f['fit']['residual_std']:.3g} mm, "
              f"fitted on l in [{f['l_range'][0]:.3g}, {f['l_range'][1]:.3g}] mm")


def _fit(args) -> int:
    out = Path(args.out)
    target = args.mapping or args.json
    if args.fit:  # the user's runs
        doc, cals = mp.fit_runs(args.fit, args.criterion or cb.DEFAULT_CRITERION, args.mesh or cb.DEFAULT_MESH,
                                out / CALIBRATE_DIR)
    else:
        doc, cals = mp.fit_experiments(out, args.quick, args.mesh or cb.DEFAULT_MESH)
    path = mp.write_mapping(Path(target) if target else out / CALIBRATE_DIR / MAPPING_JSON, doc)
    print_mapping(doc)
    if args.fit:
        a = doc["assumes"]
        print(f"  from {len(doc['sources'])} runs; it assumes v = {a['velocity']:g} mm/s, "
              f"{', '.join(f'{k} = {a[k]}' for k in mp.SPH_SETTINGS)}, the material and the {a['length']:g} mm bar "
              "of those runs")
    print(f"written to {path}")
    if args.fit:
        print(f"use it: tlsph calibrate --material-length L --lambda LAM --mapping {path}")
    return 0


def _dimension(args, base) -> int:
    """--dimension, else the base config's, else 1."""
    if args.dimension is not None:
        return args.dimension
    return base.geometry.dimension if base is not None else 1


def _material(args) -> int:
    mapping = mp.read_mapping(args.mapping)
    spec = args.spec or args.base
    base = sr.base_config(spec, args.overrides) if spec else None
    if base is not None:
        cb.check_reference(base, "base")  # before anything runs: method, material, 2D/3D uniaxial strain
    dim = _dimension(args, base)
    given = base is not None or bool(args.overrides)  # the user gave settings of their own
    if base is None and args.overrides:  # --set over the bar the mapping assumes
        base = sr.mapping_bar(mapping, dim, args.overrides)
    check_spacing(args.dp, base.geometry.length if base is not None else mapping["assumes"]["length"])
    gap = mp.mapping_gap(mapping, args.material_length, dim, base, args.criterion)
    if gap is None and not args.search:
        return _from_mapping(args, mapping, base, dim, given)
    if base is None:
        base = sr.mapping_bar(mapping, dim)
    return _search(args, mapping, base, dim, gap or "--search asked for a search")


def _from_mapping(args, mapping: dict, base, dim: int, given: bool) -> int:
    rec = mp.recommend(mapping, args.material_length, dim, args.dp, args.lam)
    a = mapping["assumes"]
    u = mp.mapping_uncertainty(mapping, rec)
    print(f"for a material of characteristic length L = {rec.material_length:g} mm ({rec.dimension}D SPH):")
    print(f"  h = {rec.h:.4g} mm at dp = {rec.dp:.4g} mm (n_x = {rec.n_x}), lambda = h/dp = {rec.lam:.3f}; "
          f"from the mapping (criterion {mapping['criterion']})")
    print_uncertainty(u)
    advice = ("your settings (the base config, --set) are those it assumes" if given else
              "for other settings give them (a base config, --set)")
    print(f"  the mapping assumes: {', '.join(f'{k} = {a[k]}' for k in mp.SPH_SETTINGS)}, v = {a['velocity']:g} mm/s, "
          f"the material and the {a['length']:g} mm bar of its runs ({mapping['reference']}, "
          f"tlsph {mapping['tlsph_version']}, {mapping['date']}); {advice}: where they differ the answer is searched "
          "by SPH runs, or fit a mapping from your runs with `tlsph calibrate --fit FOLDER|RUN...`")
    doc = {"recommendation": rec.__dict__, "source": "mapping", "uncertainty": u.as_dict()}
    if args.verify:
        v = mp.verify(rec, mapping, Path(args.out) / CALIBRATE_DIR, args.mesh or cb.DEFAULT_MESH, base=base)
        print(f"  check: {_dissipation_text(v)}")
        doc["check"] = v
    if args.json:
        write_text_atomic(Path(args.json), json.dumps(doc, indent=1) + "\n")
    return 0


def _search(args, mapping: dict, base, dim: int, gap: str) -> int:
    max_runs = args.max_runs or sr.SEARCH_MAX_RUNS
    crit = args.criterion or cb.DEFAULT_CRITERION
    mesh = args.mesh or cb.DEFAULT_MESH
    root = Path(args.out) / CALIBRATE_DIR
    L = args.material_length
    r = sr.search(base, L, dim, args.dp, args.lam, crit, mesh, root, max_runs, mapping=mapping)
    held = (f"lambda = {r.held_value:g} held" if r.held == "lambda" else
            f"dp = {r.held_value:.4g} mm held (n_x = {round(base.geometry.length / r.held_value)}, the lattice's "
            f"nearest to the {args.dp:g} mm given)")
    print(f"for a material of characteristic length L = {L:g} mm ({dim}D SPH, base {base.case}):")
    print(f"  the mapping does not answer: {gap}")
    print(f"  searched h by calibrations of SPH runs ({held}, criterion {crit}, tolerance {100 * sr.SEARCH_TOL:g} % "
          f"of L, at most {max_runs} SPH runs; nonlocal FE reference {mesh} elements, runs in {root}):")
    for k, st in enumerate(r.steps, 1):
        ell = "outside the grid" if st.l is None else f"l = {st.l:.4g} mm ({100 * (st.l - L) / L:+.1f} %)"
        print(f"    run {k}: n_x = {st.n_x}, dp = {st.dp:.4g} mm, h = {st.h:.4g} mm: {ell}"
              + ("  (reused)" if st.reused else ""))
    b = r.best
    if b is None:
        print(f"  no run was calibrated ({r.why}): no answer")
        _search_json(args, r)
        return 1
    state = (f"converged in {r.runs} SPH runs of at most {max_runs}" if r.converged
             else f"not converged to {100 * sr.SEARCH_TOL:g} % ({r.why}): the best of {r.runs} runs")
    print(f"  h = {b.h:.4g} mm at dp = {b.dp:.4g} mm (n_x = {b.n_x}), lambda = h/dp = {b.h / b.dp:.3f}; "
          f"criterion {crit}: l = {b.l:.4g} mm; {state}")
    v = r.check
    print(f"  verifying run {v['sph_run']}: {_dissipation_text(v)}")
    if "sph_width_half" in v:
        print(f"  its width_half {v['sph_width_half']:.4g} mm, the nonlocal FE bar's {v['nonlocal_width_half']:.4g} mm "
              f"({100 * v['width_relative_difference']:+.1f} %)")
    print_uncertainty(r.uncertainty)
    _search_json(args, r)
    return 0 if r.converged else 1


def _search_json(args, r: sr.SearchResult) -> None:
    if args.json:
        write_text_atomic(Path(args.json), json.dumps({"source": "search", **r.as_dict()}, indent=1) + "\n")


def main(args) -> int:
    _check(args)
    if args.fit is not None:
        return _fit(args)
    if args.material_length is not None:
        return _material(args)
    return _one(args)
