"""The ``tlsph calibrate`` command: input checks, the three modes of :mod:`tlsph.paper.calibrate`, and what they print.

* ``tlsph calibrate RUN_DIR|CASE [--criterion energy|width_half] [--mesh N]``: l of one SPH run;
* ``tlsph calibrate --material-length L [--dp DP | --lambda LAM] [--dimension 1|3]``: the SPH settings that
  regularise like a material of length L, checked by one SPH run against the nonlocal FE bar;
* ``tlsph calibrate --fit [--quick]``: every experiment run at 1e5 mm/s, and the mapping l = a h + b dp + c.

Units: mm; energies in mJ per mm^2 of cross-section; times in L/c_e.
"""

from __future__ import annotations

import json
from pathlib import Path

from tlsph.errors import InputError
from tlsph.io.results import write_text_atomic
from tlsph.paper import calibrate as cb
from tlsph.plan.paper import (
    CALIBRATE_DIR, EXPERIMENT_DIMS, MAPPING_JSON, TIMES,
)


def _check(args) -> None:
    if args.criterion is not None and args.criterion not in cb.CRITERIA:
        raise InputError("--criterion", args.criterion, f"must be one of {', '.join(cb.CRITERIA)}")
    if args.mesh is not None and not 101 <= args.mesh <= 20001:
        raise InputError("--mesh", args.mesh, "must be an element count in [101, 20001]")
    if args.dimension not in EXPERIMENT_DIMS:  # the dimensions a mapping is fitted in
        raise InputError("--dimension", args.dimension, f"must be {' or '.join(map(str, EXPERIMENT_DIMS))}")
    if not str(args.out).strip():  # Path("") is the current folder: runs and calibrate/ would land there
        raise InputError("--out", args.out, "must name a folder (an empty path would write into the current folder)")
    modes = [bool(args.spec), args.material_length is not None, bool(args.fit)]
    if sum(modes) != 1:
        raise InputError("calibrate", args.spec or "", "give exactly one of RUN_DIR|CASE, --material-length L or --fit")
    if args.material_length is not None and not args.material_length > 0:
        raise InputError("--material-length", args.material_length, "must be > 0 [mm]")
    if args.material_length is None and (args.dp is not None or args.lam is not None):
        raise InputError("--dp" if args.dp is not None else "--lambda", args.dp or args.lam,
                         "applies with --material-length only")


def _l(x) -> str:
    return "-" if x is None else f"{x:.4g} mm"


def print_calibration(c: cb.Calibration) -> None:
    t = cb._tkey(cb.REPORT_TIME)
    print(f"calibration of {c.case} ({c.dimension}D, dp = {c.dp:.4g} mm, h = {c.h:.4g} mm, lambda = {c.lam:.3g}) "
          f"against nonlocal FE ({c.mesh} elements, gauss weight), at t = {cb.REPORT_TIME:g} L/c_e:")
    for crit in cb.CRITERIA:
        ell = c.l[crit][t]
        mark = "  (chosen)" if crit == c.criterion else ""
        ratio = f", l/h = {ell / c.h:.3f}, l/dp = {ell / c.dp:.3f}" if ell else ""
        print(f"  {crit:>10}: l = {_l(ell)}{ratio}{mark}")
    print("  drift of l over 1.35 .. 2 L/c_e (l(1.35), l(1.5), l(2.0); (l(2) - l(1.35)) / l(1.5)):")
    for crit in cb.CRITERIA:
        ls = c.l[crit]
        d = c.drift(crit)
        print(f"  {crit:>10}: {', '.join(_l(ls[cb._tkey(t)]) for t in TIMES)}; "
              f"drift {'-' if d is None else f'{100 * d:+.1f} %'}")
    units = {"energy": "mJ/mm^2", "width_half": "mm"}
    print("  SPH values matched at 1.5 L/c_e: " + ", ".join(
        f"{crit} {c.target[crit][t]:.4g} {units[crit]}" for crit in cb.CRITERIA))


def _one(args) -> int:
    res = cb.load_run(args.spec, args.out)
    c = cb.calibrate(res, args.criterion or cb.DEFAULT_CRITERION, args.mesh or cb.DEFAULT_MESH,
                     Path(args.out) / CALIBRATE_DIR)
    print_calibration(c)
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
    doc, cals = cb.fit_experiments(out, args.quick, args.mesh or cb.DEFAULT_MESH)
    path = cb.write_mapping(Path(args.json) if args.json else out / CALIBRATE_DIR / MAPPING_JSON, doc)
    print_mapping(doc)
    print(f"written to {path}")
    return 0


def _material(args) -> int:
    mapping = cb.read_mapping(args.mapping)
    rec = cb.recommend(mapping, args.material_length, args.dimension, args.dp, args.lam)
    a = mapping["assumes"]
    print(f"for a material of characteristic length L = {rec.material_length:g} mm ({rec.dimension}D SPH):")
    print(f"  h = {rec.h:.4g} mm at dp = {rec.dp:.4g} mm (n_x = {rec.n_x}), lambda = h/dp = {rec.lam:.3f}; "
          f"uncertainty of l at these settings +-{rec.sigma_l:.2g} mm")
    print(f"  the mapping assumes: {', '.join(f'{k} = {a[k]}' for k in cb.SPH_SETTINGS)}, v = {a['velocity']:g} mm/s, "
          f"the Table 4-1 material and a {a['length']:g} mm bar ({mapping['reference']}, "
          f"tlsph {mapping['tlsph_version']}, {mapping['date']}); other settings: fit anew with `tlsph calibrate --fit`")
    if args.verify:
        v = cb.verify(rec, mapping, Path(args.out) / CALIBRATE_DIR, args.mesh or cb.DEFAULT_MESH)
        print(f"  check: the SPH bar dissipates {v['sph_dissipated_damage']:.4g} mJ/mm^2 at 1.5 L/c_e, the nonlocal "
              f"FE bar at l = L {v['nonlocal_dissipated_damage']:.4g} mJ/mm^2 ({100 * v['relative_difference']:+.1f} %)")
        if args.json:
            write_text_atomic(Path(args.json), json.dumps({"recommendation": rec.__dict__, "check": v}, indent=1))
    return 0


def main(args) -> int:
    _check(args)
    if args.fit:
        return _fit(args)
    if args.material_length is not None:
        return _material(args)
    return _one(args)
