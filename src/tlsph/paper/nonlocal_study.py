"""The objectivity study of the nonlocal FE bar, from one plan (:mod:`tlsph.plan.paper`, section 5) that both its
readers take:

* ``tlsph reproduce`` runs it into folders (:func:`run`): the ``nl-fe-<n>-l<l>`` cases at
  :data:`~tlsph.plan.paper.OBJECTIVITY_LENGTHS` on :data:`~tlsph.plan.paper.NONLOCAL_MESHES`, the local FE beside
  them on :data:`~tlsph.plan.paper.OBJECTIVITY_LOCAL_MESHES` (the mesh study's runs where they are complete), and
  the nonlocal bars over the calibration grid up to :data:`~tlsph.plan.paper.OBJECTIVITY_L_MAX` on
  :data:`~tlsph.plan.paper.OBJECTIVITY_GRID_MESHES`; its report's table is :func:`objectivity_rows`.
* docs/nonlocal.md's generated part (:func:`markdown`; a test keeps it in step) runs the same bars in memory (no
  folders, about 10 s): the meshes on which l spans :data:`~tlsph.plan.paper.DOC_ELEMENTS_PER_L` elements, the
  local FE on the same meshes; spread = (max - min) / mean of dissipated_damage and width_half at 1.5 L/c_e. Beside
  it the dissipation against l (:data:`~tlsph.plan.paper.DOC_LENGTHS` on the calibration's mesh) with its
  least-squares slope dD/dl as a multiple of the fracture energy density g = M eps_i eps_f / 2, and the shipped
  mapping.

Units: mm; energies in mJ/mm^2; times in L/c_e.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from tlsph.config import Config, derive, load_config
from tlsph.driver.runner import simulate
from tlsph.driver.study import RunSpec, run_specs
from tlsph.io.folder import load_complete
from tlsph.paper import calibrate as cb
from tlsph.paper.mapping import read_mapping
from tlsph.paper.page import fmt
from tlsph.physics.damage import law_from_material
from tlsph.plan import paper as pp
from tlsph.plan.paper import (
    DEFAULT_MESH, DOC_ELEMENTS_PER_L, DOC_LENGTHS, FE_TEMPLATE_MESH, NONLOCAL_MESHES, OBJECTIVITY_GRID_MESHES,
    OBJECTIVITY_L_MAX, OBJECTIVITY_LENGTHS, OBJECTIVITY_LOCAL_MESHES, fe_case, nonlocal_case,
)
from tlsph.problem.measures import relative_spread
from tlsph.text import md_table

BEGIN, END = "<!-- generated: tlsph.paper.nonlocal_study.markdown() -->", "<!-- /generated -->"


# -- the bars of the study ---------------------------------------------------------------------------------------


def nonlocal_bar(n: int, ell: float) -> Config:
    """The nonlocal FE bar of ``n`` elements and l = ``ell`` mm a reproduction runs: its ``nl-fe-<n>-l<l>`` case."""
    return load_config(nonlocal_case(n, ell))


def local_bar(n: int) -> Config:
    """The local FE bar of ``n`` elements a reproduction runs where the mesh study has none: fe-101 on ``n``
    elements, named fe-<n>."""
    return load_config(fe_case(FE_TEMPLATE_MESH), {"geometry.n_x": n, "case": fe_case(n)})


def memory_bar(n: int, ell: float | None) -> Config:
    """The bar of docs/nonlocal.md, run in memory: fe-101 on ``n`` elements, nonlocal with l = ``ell`` mm (any l,
    not only the registered cases') or local; the physics of :func:`nonlocal_bar` and :func:`local_bar`."""
    ov = {"geometry.n_x": n, "output.vtk": False}
    if ell is not None:
        ov.update({"solver.regularisation": "nonlocal", "material.nonlocal_length": ell})
    return load_config(fe_case(FE_TEMPLATE_MESH), ov)


def doc_meshes(ell: float) -> tuple[int, ...]:
    """The meshes of the study that docs/nonlocal.md's table shows at l = ``ell`` mm: those with l >=
    :data:`~tlsph.plan.paper.DOC_ELEMENTS_PER_L` dx."""
    length = load_config(fe_case(FE_TEMPLATE_MESH)).geometry.length
    return tuple(n for n in NONLOCAL_MESHES if ell >= DOC_ELEMENTS_PER_L * length / n)


# -- the reproduction's runs and its report's table --------------------------------------------------------------


def _folder(root: Path, cfg) -> Path:
    """Where the study keeps a run of its own: ``root/nonlocal/<case>-<hash>``."""
    return root / pp.NONLOCAL_DIR / pp.cached_run_dir(cfg.case, cfg.hash)


def run(root: Path, sph_cfg=None, jobs: int = 1) -> dict:
    """The study's runs in ``root`` (see the module docstring); returns ``objectivity`` (elements -> {l,
    dissipated_damage, width_half} at 1.5 L/c_e, over the calibration grid), ``meshes`` (l -> elements ->
    {dissipated_damage, width_half}) and ``local`` (elements -> dissipated_damage). ``sph_cfg``: the calibration's
    SPH run, whose material and load the grid's bars take (so its 801-element runs are the calibration's)."""
    sph_cfg = sph_cfg or load_config("sph-1d-201")
    t = pp.REPORT_TIME
    # the nonlocal bars of the mesh table, and the local bars the FE mesh study has not run (the mesh study's run
    # is read when it is complete), through the study driver (``jobs`` workers); each is read back once below, a
    # run that failed there left out
    nonlocal_runs = {(ell, n): nonlocal_bar(n, ell) for ell in OBJECTIVITY_LENGTHS for n in NONLOCAL_MESHES}
    local = {n: load_complete(root / pp.fe_run_dir(fe_case(n))) for n in OBJECTIVITY_LOCAL_MESHES}
    local_runs = {n: local_bar(n) for n, r in local.items() if r is None}
    run_specs([RunSpec(cfg, None, _folder(root, cfg), label=cfg.case)
               for cfg in [*nonlocal_runs.values(), *local_runs.values()]],
              workers=jobs, serial=jobs <= 1, name="nonlocal study")
    objectivity = {}
    for n in OBJECTIVITY_GRID_MESHES:
        ref = cb.Reference(sph_cfg, n, root / (pp.CALIBRATE_DIR if n == DEFAULT_MESH else pp.NONLOCAL_DIR))
        ells = [ell for ell in pp.GRID if ell <= OBJECTIVITY_L_MAX * (1 + 1e-9)]
        ref.run_all(ells, jobs)
        objectivity[n] = {"l": ells, "dissipated_damage": [ref.value(ell, "energy", t) for ell in ells],
                          "width_half": [ref.value(ell, "width_half", t) for ell in ells]}
    meshes: dict[float, dict[int, dict[str, float]]] = {ell: {} for ell in OBJECTIVITY_LENGTHS}
    for (ell, n), cfg in nonlocal_runs.items():
        r = load_complete(_folder(root, cfg))
        if r is not None:
            meshes[ell][n] = {k: cb.at_time(r, k, t) for k in ("dissipated_damage", "width_half")}
    for n, cfg in local_runs.items():
        local[n] = load_complete(_folder(root, cfg))
    dissipated = {n: cb.at_time(r, "dissipated_damage", t) for n, r in local.items() if r is not None}
    return {"objectivity": objectivity, "meshes": meshes, "local": dissipated}


def objectivity_rows(study: dict[int | float, dict[int, dict]], local: dict[int, float] | None = None
                     ) -> list[list[str]]:
    """Mesh objectivity: per l the dissipated damage energy and width_half on each mesh and their spread
    (max - min) / mean; ``study``: l -> {elements -> {"dissipated_damage", "width_half"}}; ``local``: the local
    FE energy per mesh, for comparison."""
    rows = [["model", "meshes", "dissipated_damage [mJ/mm^2]", "spread", "width_half [mm]", "spread"]]

    def spread(v):
        s = relative_spread(v)
        return f"{100 * s:.2f} %" if len(v) > 1 and math.isfinite(s) else "-"

    for ell, runs in sorted(study.items()):
        n = sorted(runs)
        d = [runs[k]["dissipated_damage"] for k in n]
        w = [runs[k]["width_half"] for k in n]
        rows.append([f"nonlocal, l = {ell:g} mm", ", ".join(map(str, n)), ", ".join(fmt(x, ".4g") for x in d),
                     spread(d), ", ".join(fmt(x, ".4g") for x in w), spread(w)])
    if local:
        n = sorted(local)
        d = [local[k] for k in n]
        rows.append(["local", ", ".join(map(str, n)), ", ".join(fmt(x, ".4g") for x in d), spread(d), "-", "-"])
    return rows


# -- docs/nonlocal.md ----------------------------------------------------------------------------------------------


def _summary(n: int, ell: float | None) -> dict:
    return dict(_run_summary(n, ell))  # a copy: the cached one stays as the run made it


@functools.lru_cache(maxsize=None)
def _run_summary(n: int, ell: float | None) -> dict:
    """The summary of :func:`memory_bar`, run once per process: the document's tables and the tests that check
    them share the runs."""
    res, _ = simulate(memory_bar(n, ell))
    return res.summary


def objectivity() -> list[dict]:
    """docs/nonlocal.md's table: per l, the longest first, the bars of :func:`doc_meshes` and the local FE on the
    same meshes."""
    rows = []
    for ell in sorted(OBJECTIVITY_LENGTHS, reverse=True):
        meshes = doc_meshes(ell)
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
    D = [_summary(DEFAULT_MESH, ell)["dissipated_damage"] for ell in DOC_LENGTHS]
    slope, icpt = np.polyfit(DOC_LENGTHS, D, 1)
    return {"l": list(DOC_LENGTHS), "D": D, "slope": float(slope), "intercept": float(icpt), "g": g,
            "slope_over_g": float(slope / g)}


def markdown() -> str:
    """The generated block of docs/nonlocal.md (between the BEGIN and END markers)."""
    rows = []
    for r in objectivity():
        rows += [[f"{r['l']:g}", str(n), f"{r['D'][k]:.4g}", f"{r['W'][k]:.4g}", f"{r['D_local'][k]:.4g}",
                  f"{r['W_local'][k]:.4g}"] for k, n in enumerate(r["meshes"])]
        rows.append([f"{r['l']:g}", "**spread**", f"**{100 * relative_spread(r['D']):.2f} %**",
                     f"**{100 * relative_spread(r['W']):.2f} %**", f"{100 * relative_spread(r['D_local']):.0f} %",
                     f"{100 * relative_spread(r['W_local']):.0f} %"])
    L = [BEGIN, "", "### Mesh objectivity (dissipated_damage and width_half at 1.5 L/c_e, gauss weight)", "",
         *md_table(["l [mm]", "elements", "D nonlocal [mJ/mm^2]", "width_half nonlocal [mm]", "D local [mJ/mm^2]",
                    "width_half local [mm]"], rows, "r")]
    s = dissipation_vs_length()
    L += ["", f"### Dissipated energy against l ({DEFAULT_MESH} elements, 1.5 L/c_e)", "",
          *md_table(["l [mm]", *(f"{x:g}" for x in s["l"])], [["D [mJ/mm^2]", *(f"{x:.4g}" for x in s["D"])]], "lr"),
          "",
          f"Least-squares slope dD/dl = {s['slope']:.4g} mJ/mm^3 = **{s['slope_over_g']:.3f} g** "
          f"(g = M eps_i eps_f / 2 = {s['g']:.4g} mJ/mm^3), intercept {s['intercept']:.3g} mJ/mm^2."]
    m = read_mapping()
    rows = []
    for dim, f in m["fits"].items():
        fit = f["fit"]
        dr = {c: [x for x in f["drift"][c] if x is not None] for c in f["drift"]}
        rng = {c: (f"{100 * min(v):+.1f} .. {100 * max(v):+.1f} %" if v else "-") for c, v in dr.items()}
        rows.append([f"{dim}D", f"{f['n_runs']}", f"{f['l_over_h_mean']:.3f}", f"{100 * f['l_over_h_cv']:.1f} %",
                     f"{fit['a']:.4f}", f"{fit['b']:.4f}", f"{fit['c']:.4f}", f"{fit['residual_std']:.3g}",
                     f"{f['l_range'][0]:.3g} .. {f['l_range'][1]:.3g}", rng["energy"], rng["width_half"]])
    L += ["", f"### The shipped mapping (`src/tlsph/data/mapping.json`: {m['reference']}, criterion "
          f"{m['criterion']}, tlsph {m['tlsph_version']}, {m['date']})", "",
          *md_table(["dim", "runs", "l/h mean", "l/h CV", "a", "b", "c [mm]", "residual std [mm]", "l range [mm]",
                     "drift of l, energy", "drift of l, width_half"], rows, "lrrrrrrrlll")]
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
