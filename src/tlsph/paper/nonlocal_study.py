"""The numbers of docs/nonlocal.md: mesh objectivity of the nonlocal FE bar, its dissipation against l, and the
shipped mapping. :func:`markdown` writes the generated part of the document; a test keeps it in step.

* Objectivity: Gaussian l = 5 mm on 201, 401, 801, 1601 elements and l = 2.5 mm on 401, 801, 1601, with the local
  FE on the same meshes beside it; spread = (max - min) / mean of dissipated_damage and width_half at 1.5 L/c_e.
* Dissipation against l: l = 1 .. 6 mm on 801 elements, and the least-squares slope dD/dl as a multiple of the
  fracture energy density g = M eps_i eps_f / 2.

Runs in memory (no folders), about 10 s; the meshes and lengths are those of :mod:`tlsph.plan.paper` (section 5).
Units: mm; energies in mJ/mm^2; times in L/c_e.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from tlsph.config import derive, load_config
from tlsph.driver.runner import simulate
from tlsph.paper.mapping import read_mapping
from tlsph.physics.damage import law_from_material
from tlsph.plan.paper import DOC_LENGTHS as LENGTHS, DOC_OBJECTIVITY as OBJECTIVITY, DOC_SLOPE_MESH as SLOPE_MESH
from tlsph.plan.paper import FE_TEMPLATE_MESH, fe_case
from tlsph.problem.measures import relative_spread

BEGIN, END = "<!-- generated: tlsph.paper.nonlocal_study.markdown() -->", "<!-- /generated -->"


def _summary(n: int, ell: float | None) -> dict:
    return dict(_run_summary(n, ell))  # a copy: the cached one stays as the run made it


@functools.lru_cache(maxsize=None)
def _run_summary(n: int, ell: float | None) -> dict:
    """The summary of the FE bar of n elements (nonlocal with l = ``ell`` mm, or local), run once per process:
    the document's tables and the tests that check them share the runs."""
    ov = {"geometry.n_x": n, "output.vtk": False}
    if ell is not None:
        ov.update({"solver.regularisation": "nonlocal", "material.nonlocal_length": ell})
    res, _ = simulate(load_config(fe_case(FE_TEMPLATE_MESH), ov))
    return res.summary


def objectivity() -> list[dict]:
    rows = []
    for ell, meshes in OBJECTIVITY:
        nl = [_summary(n, ell) for n in meshes]
        loc = [_summary(n, None) for n in meshes]
        rows.append({"l": ell, "meshes": meshes, "D": [s["dissipated_damage"] for s in nl],
                     "W": [s["width_half"] for s in nl], "D_local": [s["dissipated_damage"] for s in loc],
                     "W_local": [s["width_half"] for s in loc]})
    return rows


def dissipation_vs_length() -> dict:
    cfg = load_config(fe_case(FE_TEMPLATE_MESH))
    d = derive(cfg)
    g = law_from_material(cfg.material).fracture_energy_density(d.M)
    D = [_summary(SLOPE_MESH, ell)["dissipated_damage"] for ell in LENGTHS]
    slope, icpt = np.polyfit(LENGTHS, D, 1)
    return {"l": list(LENGTHS), "D": D, "slope": float(slope), "intercept": float(icpt), "g": g,
            "slope_over_g": float(slope / g)}


def markdown() -> str:
    """The generated block of docs/nonlocal.md (between the BEGIN and END markers)."""
    L = [BEGIN, "", "### Mesh objectivity (dissipated_damage and width_half at 1.5 L/c_e, gauss weight)", "",
         "| l [mm] | elements | D nonlocal [mJ/mm^2] | width_half nonlocal [mm] | D local [mJ/mm^2] | "
         "width_half local [mm] |", "|---:|---:|---:|---:|---:|---:|"]
    for r in objectivity():
        for k, n in enumerate(r["meshes"]):
            L.append(f"| {r['l']:g} | {n} | {r['D'][k]:.4g} | {r['W'][k]:.4g} | {r['D_local'][k]:.4g} | "
                     f"{r['W_local'][k]:.4g} |")
        L.append(f"| {r['l']:g} | **spread** | **{100 * relative_spread(r['D']):.2f} %** | **{100 * relative_spread(r['W']):.2f} %** "
                 f"| {100 * relative_spread(r['D_local']):.0f} % | {100 * relative_spread(r['W_local']):.0f} % |")
    s = dissipation_vs_length()
    L += ["", f"### Dissipated energy against l ({SLOPE_MESH} elements, 1.5 L/c_e)", "",
          "| l [mm] | " + " | ".join(f"{x:g}" for x in s["l"]) + " |",
          "|---|" + "---:|" * len(s["l"]),
          "| D [mJ/mm^2] | " + " | ".join(f"{x:.4g}" for x in s["D"]) + " |", "",
          f"Least-squares slope dD/dl = {s['slope']:.4g} mJ/mm^3 = **{s['slope_over_g']:.3f} g** "
          f"(g = M eps_i eps_f / 2 = {s['g']:.4g} mJ/mm^3), intercept {s['intercept']:.3g} mJ/mm^2."]
    m = read_mapping()
    L += ["", f"### The shipped mapping (`src/tlsph/data/mapping.json`: {m['reference']}, criterion "
          f"{m['criterion']}, tlsph {m['tlsph_version']}, {m['date']})", "",
          "| dim | runs | l/h mean | l/h CV | a | b | c [mm] | residual std [mm] | l range [mm] | "
          "drift of l, energy | drift of l, width_half |", "|---|---:|---:|---:|---:|---:|---:|---:|---|---|---|"]
    for dim, f in m["fits"].items():
        fit = f["fit"]
        dr = {c: [x for x in f["drift"][c] if x is not None] for c in f["drift"]}
        rng = {c: (f"{100 * min(v):+.1f} .. {100 * max(v):+.1f} %" if v else "-") for c, v in dr.items()}
        L.append(f"| {dim}D | {f['n_runs']} | {f['l_over_h_mean']:.3f} | {100 * f['l_over_h_cv']:.1f} % | "
                 f"{fit['a']:.4f} | {fit['b']:.4f} | {fit['c']:.4f} | {fit['residual_std']:.3g} | "
                 f"{f['l_range'][0]:.3g} .. {f['l_range'][1]:.3g} | {rng['energy']} | {rng['width_half']} |")
    L += ["", END]
    return "\n".join(L) + "\n"


def generated_block(text: str) -> str:
    """The generated block of a document (markers included)."""
    a, b = text.index(BEGIN), text.index(END) + len(END)
    return text[a:b] + "\n"


def update(path) -> None:
    """Rewrite the generated block of ``path`` in place."""
    p = Path(path)
    text = p.read_text()
    a, b = text.index(BEGIN), text.index(END) + len(END)
    p.write_text(text[:a] + markdown().rstrip("\n") + text[b:])
