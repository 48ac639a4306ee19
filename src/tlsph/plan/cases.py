"""Built-in named cases: the paper's runs (Tables 4-1, 4-2) at 1e5 mm/s and, prefixed ``paper-``, at 7e4 mm/s.

Why two velocities: with Table 4-1, c_e = 6.8825e6 mm/s, so at the paper's 7e4 mm/s the two incoming waves
superpose to 2v/c_e = 0.0203 < eps_i = 0.022 and the continuum never softens; any damage a discrete run shows
comes from the overshoot behind a discrete step front. At 1e5 mm/s, 2v/c_e = 0.0291 lies in (eps_i, eps_f)
while v/c_e = 0.0145 < eps_i, the window in which the exact solution of the softening bar applies.

A case is plain config data (validated where it is used, by :mod:`tlsph.config`); this module imports no other
part of tlsph but its errors and the plan of the study (:mod:`tlsph.plan.paper`: meshes, spacings, lambdas, h, the
velocities), which it turns into cases. ``docs/cases.md`` is generated from the registry by :mod:`tlsph.cli.casedoc`.
"""

from __future__ import annotations

import copy
import difflib
import math
from dataclasses import dataclass, field

from tlsph.errors import InputError
from tlsph.plan import lpanel
from tlsph.plan.paper import (
    DEFAULT_VELOCITY, EXPERIMENT_DIMS, EXPERIMENT_RUNS, LAMBDA, NONLOCAL_LENGTHS, NONLOCAL_MESHES, PAPER,
    PAPER_MESHES, PAPER_PREFIX, PAPER_VELOCITY, SPACINGS, SPH_DIMS, THICKNESS, fe_case, nonlocal_case, sph_case,
)


@dataclass(frozen=True)
class Case:
    name: str
    group: str
    description: str
    data: dict = field(default_factory=dict)
    alias_of: str | None = None  # the same run under another name (same config hash)


def _sph(dim: int, n: int, **solver) -> dict:
    geo = {"dimension": dim, "n_x": n}
    if dim > 1:
        geo["n_t"] = THICKNESS[n]
    return {"geometry": geo, "solver": {"method": "sph", **solver}}


def _build() -> dict[str, Case]:
    reg: dict[str, Case] = {}

    def add(name, group, desc, data, alias_of=None):
        reg[name] = Case(name, group, desc, data, alias_of)

    for n in PAPER_MESHES:
        add(fe_case(n), "fe", f"explicit FE, {n} two-node elements (Figs. 11-17)",
            {"geometry": {"dimension": 1, "n_x": n}, "solver": {"method": "fe"}})
    for n in NONLOCAL_MESHES:
        for ell in NONLOCAL_LENGTHS:
            add(nonlocal_case(n, ell), "nl-fe", f"explicit FE, {n} elements, nonlocal damage (gauss, l = {ell:g} mm)",
                {"geometry": {"dimension": 1, "n_x": n}, "solver": {"method": "fe", "regularisation": "nonlocal"},
                 "material": {"nonlocal_length": ell}})
    for dim in SPH_DIMS:
        for n in SPACINGS:
            sec = f" x {THICKNESS[n]}" * (dim - 1)
            add(sph_case(dim, n), "sph", f"TLSPH {dim}D, {n}{sec} particles, lambda {LAMBDA:g}",
                _sph(dim, n, **{"lambda": LAMBDA}))
    for dim in EXPERIMENT_DIMS:
        for exp, runs in EXPERIMENT_RUNS.items():
            for template, n, solver, desc, alias in runs:
                add(template.format(d=dim), exp, f"{desc}, {dim}D", _sph(dim, n, **solver),
                    alias_of=sph_case(dim, n) if alias else None)
    for name, c in list(reg.items()):
        data = {k: dict(v) for k, v in c.data.items()}
        data["load"] = {"velocity": PAPER_VELOCITY}
        reg[PAPER_PREFIX + name] = Case(
            PAPER_PREFIX + name, c.group, c.description + f", at the paper's {PAPER} mm/s", data,
            (PAPER_PREFIX + c.alias_of) if c.alias_of else None,
        )
    for c in reg.values():
        c.data.setdefault("load", {"velocity": DEFAULT_VELOCITY})
    for name, (desc, data) in BODY_CASES.items():
        add(name, "body", desc, data)
    return reg


# -- bodies (docs/bodies.md): <body>-<method>-<variant>; times in s ---------------------------------------------------

TABLE_4_1 = {"density": 1.55e-9, "young": 70800.0, "poisson": 0.125}
PLATE = {"width": 200.0, "length": 600.0, "diameter": 20.0}  # [mm]: d/W = 0.1
PLATE_STRAIN = 1e-3  # the far-field strain the ends are pulled to (elastic)
PLATE_RAMP = 1e-3  # [s]: about 23 transit times of the quarter plate's 300 mm (c = 6.8e6 mm/s)
LPANEL = {"density": 2.4e-9, "young": 25850.0, "poisson": 0.18}  # ../shared/data/lpanel/README.md
LPANEL_U = 0.1  # the strip's displacement [mm] (elastic)
LPANEL_RAMP = 1e-2  # [s]: about 5 periods of the panel's first mode (2.1 ms, measured) and 67 transits of its 500 mm


def _plate_hole(dp: float) -> dict:
    half = PLATE["length"] / 2
    end = 1.5 * PLATE_RAMP
    return {
        "body": {"kind": "shape", "shape": "plate_with_hole", "parameters": {**PLATE, "size": 2 * dp},
                 "dp": dp, "plane": "stress", "thickness": 1.0, "symmetry": ["x = 0", "y = 0"]},
        "material": {"model": "elastic", **TABLE_4_1},
        "solver": {"method": "sph", "lambda": LAMBDA},
        "bc": [{"region": "top", "components": ["y"], "displacement": PLATE_STRAIN * half,
                "history": "smooth", "duration": PLATE_RAMP}],
        "probe": [{"name": "end_force", "kind": "reaction", "region": "top"},
                  {"name": "end_displacement", "kind": "displacement", "region": "top"},
                  {"name": "load", "kind": "load_curve", "force": "end_force", "displacement": "end_displacement",
                   "component": "y"},
                  {"name": "hole_edge", "kind": "point", "point": [PLATE["diameter"] / 2, 0.0]}],
        "output": {"times": [PLATE_RAMP, end], "report_time": end, "end_time": end, "history_stride": 20},
    }


def _lpanel(dp: float, plane: str = "stress") -> dict:
    end = LPANEL_RAMP  # the secant stiffness is read at the end of the ramp
    return {
        "body": {"kind": "shape", "shape": "l_panel", "parameters": {"size": 2 * dp}, "dp": dp, "plane": plane,
                 "thickness": 100.0},
        "material": {"model": "elastic", **LPANEL},
        "solver": {"method": "sph", "lambda": LAMBDA},
        "bc": [{"region": "clamped", "components": ["x", "y"], "fixed": True},
               {"region": "load_strip", "components": ["y"], "displacement": LPANEL_U, "history": "smooth",
                "duration": LPANEL_RAMP}],
        "probe": [{"name": "strip_force", "kind": "reaction", "region": "load_strip"},
                  {"name": "strip_displacement", "kind": "displacement", "region": "load_strip"},
                  {"name": "load", "kind": "load_curve", "force": "strip_force",
                   "displacement": "strip_displacement", "component": "y"}],
        "output": {"times": [LPANEL_RAMP / 2, end], "report_time": end, "end_time": end, "history_stride": 20},
    }


def _fe(data: dict, **parameters) -> dict:
    """A body case for explicit FE: the mesh is the discretisation (no dp, no lambda), with ``parameters`` of its
    shape (its cell size, grading, quads)."""
    d = copy.deepcopy(data)
    d["body"].pop("dp")
    d["body"]["parameters"] = {**d["body"]["parameters"], **parameters}
    d["solver"] = {"method": "fe"}
    return d


# The L panel with damage (issue 31's FE cases; the L-panel issue's study builds on them): the concrete of
# shared/data/lpanel/README.md, eps_i = f_t / E, the Rankine strain, isotropic damage (compression_damage: the
# tension-only switch on tr eps gains energy where the broken band's cells float, docs/theory.md), linear
# softening with eps_f = 2 G_f / (f_t w), G_f = 0.09 N/mm (the middle of the 0.065-0.13 the sources give) and
# w = 10 mm the band width assumed (twice the nonlocal length 5 mm; the nonlocal band measured is wider, see
# docs/bodies.md), the cells under the load strip elastic (the published models' stiff pad: otherwise the strip's
# edges start a second crack), quad4 of 10 mm graded to h_e in the crack band (LPANEL_BAND of tlsph.body.shapes),
# the strip pushed up 1 mm by a smooth ramp over 25 ms (about 12 periods of the first mode).
LPANEL_FT, LPANEL_GF, LPANEL_W = 2.7, 0.09, 10.0  # [MPa], [N/mm], [mm]
LPANEL_DAMAGE_U, LPANEL_DAMAGE_RAMP = 1.0, 25e-3  # [mm], [s]
# the meshes (h_e in the band), the SPH runs (dp, h) and the nonlocal length of the L-panel study (tlsph.plan.lpanel)
LPANEL_MESHES, LPANEL_SPH, LPANEL_NONLOCAL = lpanel.FE_MESHES, lpanel.SPH_RUNS, lpanel.NONLOCAL_LENGTH


def _lpanel_damage(h_e: float, nonlocal_length: float | None = None) -> dict:
    return _with_damage(_fe(_lpanel(5.0), size=10.0, quads=True, band_size=h_e, pad=20.0), nonlocal_length)


def _lpanel_sph_damage(dp: float, h: float, band_width: float = LPANEL_W) -> dict:
    """The L panel with local damage by SPH (issue 33's ``lpanel-sph-dp<dp>-h<h>``): the FE cases' material, pad,
    ramp and probes, lattice particles of spacing dp [mm] and the smoothing length h [mm]; eps_f = 2 G_f / (f_t w)
    for the band width ``band_width`` w [mm] (the crack-band runs: tlsph.plan.lpanel.crack_band_width)."""
    d = _lpanel(dp)
    d["body"]["parameters"]["pad"] = 20.0
    d["solver"] = {"method": "sph", "h": h}
    d = _with_damage(d)
    d["material"]["eps_f"] = 2 * LPANEL_GF / (LPANEL_FT * band_width)
    return d


def _with_damage(d: dict, nonlocal_length: float | None = None) -> dict:
    """An L panel case ``d`` with the damage of the module comment above: the material, the pad kept elastic, the
    strip's ramp to 1 mm, the band and damage probes and the output times (nonlocal with ``nonlocal_length``)."""
    E = LPANEL["young"]
    d["material"] = {"model": "damage-linear", **LPANEL, "eps_i": LPANEL_FT / E,
                     "eps_f": 2 * LPANEL_GF / (LPANEL_FT * LPANEL_W), "compression_damage": True}
    d["body"]["elastic_regions"] = ["pad"]
    if nonlocal_length is not None:
        d["material"]["nonlocal_length"] = nonlocal_length
        d["solver"]["regularisation"] = "nonlocal"
    d["bc"][1].update(displacement=LPANEL_DAMAGE_U, duration=LPANEL_DAMAGE_RAMP)
    # the band widths across x = 150 and 50 mm, from 100 mm below the corner's level (the nonlocal zone reaches
    # 60 mm below it) to 200 mm above, at 1 mm
    d["probe"] += [{"name": f"band_x{x}", "kind": "band_width", "start": [float(x), 150.0], "end": [float(x), 450.0],
                    "points": 301} for x in (150, 50)] + [{"name": "damaged", "kind": "damaged_area"}]
    t = LPANEL_DAMAGE_RAMP
    d["output"] = {"times": [t / 4, t / 2, 3 * t / 4, t], "report_time": t, "end_time": t, "history_stride": 50}
    return d


def _bar3d_fe(free: bool = False) -> dict:
    """The paper's 3D bar (sph-3d-201) as an FE body: 201 x 11 x 11 hexahedra of dp = 200/201 mm, whose centroids
    are the SPH bar's free particles (2L = 200 mm, a square section of side n_t dp = 10.945 mm, centred on the
    axis), both end faces pulled outward at v from t = 0, the lateral faces holding their normal motion (uniaxial
    strain, the restricted lateral motion of sph-3d-201), the paper's material (Table 4-1, damage-linear), output
    at 0.5, 1, 1.5 and 2 L/c_e (in s, as every body's times).

    ``free``: lateral motion free with the symmetry planes of ``sph-3d-201 --set geometry.lateral_motion=free
    --set geometry.symmetry_planes=lower``: the faces y = -a (bottom) and z = -a (back) hold their normal motion
    (symmetry planes), top and front are free surfaces, the end faces are pulled axially and move laterally, so the
    box is a quarter of a bar of side 4a = 21.9 mm whose section contracts (uniaxial stress away from the fronts);
    its damage acts in compression too (``material.compression_damage``, below)."""
    n, nt = PAPER_MESHES[-1], THICKNESS[PAPER_MESHES[-1]]
    dp = 200.0 / n
    E, nu, rho = TABLE_4_1["young"], TABLE_4_1["poisson"], TABLE_4_1["density"]
    t_c = 100.0 / math.sqrt(E * (1 - nu) / ((1 + nu) * (1 - 2 * nu)) / rho)  # L / c_e [s]
    v = DEFAULT_VELOCITY
    # the axis: the centre line (restricted), the cells along the edge y = z = -a, the quarter bar's axis (free);
    # lateral: the cells under the top face on the plane z = -a, whose uy is the section's contraction (free)
    a = nt * dp / 2
    c = -a + dp / 2 if free else 0.0
    return {
        "body": {"kind": "shape", "shape": "box",
                 "parameters": {"length": 200.0, "width": nt * dp, "height": nt * dp, "nx": float(n),
                                "ny": float(nt), "nz": float(nt), "hexes": True, "centred": True}},
        # a free section rings once the centre breaks, and its broken cells' traces change sign: damage in tension
        # only would create energy there (docs/theory.md; measured: the dissipated energy falls from 102.8 to
        # 92.3 mJ/mm^2 between 1.2 and 2 L/c_e), so the free bar's damage is isotropic (106.8, constant)
        "material": {"model": "damage-linear", **TABLE_4_1, **({"compression_damage": True} if free else {})},
        "solver": {"method": "fe"},
        "bc": [{"region": "left", "components": ["x"], "velocity": -v, "history": "step"},
               {"region": "right", "components": ["x"], "velocity": v, "history": "step"},
               {"region": "bottom", "components": ["y"], "fixed": True},
               *([] if free else [{"region": "top", "components": ["y"], "fixed": True}]),
               {"region": "back", "components": ["z"], "fixed": True},
               *([] if free else [{"region": "front", "components": ["z"], "fixed": True}])],
        "probe": [{"name": "end_force", "kind": "reaction", "region": "right"},
                  {"name": "axis", "kind": "line", "start": [-100.0 + dp / 2, c, c],
                   "end": [100.0 - dp / 2, c, c], "field": "ux", "points": n}]
        + ([{"name": "lateral", "kind": "line", "start": [-100.0 + dp / 2, a - dp / 2, c],
             "end": [100.0 - dp / 2, a - dp / 2, c], "field": "uy", "points": n}] if free else []),
        "output": {"times": [f * t_c for f in (0.5, 1.0, 1.5, 2.0)], "report_time": 1.5 * t_c,
                   "end_time": 2.0 * t_c, "history_stride": 1},
    }


# A notched block in tet4 (issue 34): the notched rectangle's outline extruded 20 mm (tlsph.body.shapes.notched_block),
# 100 x 50 mm with a 20 x 4 mm notch from the left edge at mid-height, gmsh tetrahedra of 5 mm graded to 1 mm at the
# notch tip's edges; the concrete of the L panel, elastic; the bottom face clamped, the top face pulled up 0.01 mm by
# a smooth ramp over 1 ms (the block's lowest periods are below 0.1 ms), its other motion free, so the notch opens
# (mode I). The reference is the static solution of the same body (tlsph.fe.static, tests/test_fe_notched_block.py).
NOTCHED_BLOCK = {"width": 100.0, "height": 50.0, "thickness": 20.0, "notch_depth": 20.0, "notch_width": 4.0,
                 "size": 5.0, "tip_size": 1.0}  # [mm]
NOTCHED_BLOCK_U, NOTCHED_BLOCK_RAMP = 0.01, 1e-3  # [mm], [s]


def _notched_block() -> dict:
    T = NOTCHED_BLOCK_RAMP
    return {
        "body": {"kind": "shape", "shape": "notched_block", "parameters": dict(NOTCHED_BLOCK)},
        "material": {"model": "elastic", **LPANEL},
        "solver": {"method": "fe"},
        "bc": [{"region": "bottom", "components": ["x", "y", "z"], "fixed": True},
               {"region": "top", "components": ["y"], "displacement": NOTCHED_BLOCK_U, "history": "smooth",
                "duration": T}],
        "probe": [{"name": "top_force", "kind": "reaction", "region": "top"},
                  {"name": "top_displacement", "kind": "displacement", "region": "top"},
                  {"name": "load", "kind": "load_curve", "force": "top_force", "displacement": "top_displacement",
                   "component": "y"}],
        "output": {"times": [T / 2, T], "report_time": T, "end_time": T, "history_stride": 20},
    }


FE_PLATE_HOLE_SIZE = 0.25  # [mm] tri3 cells at the hole (a / h_e = 40): the projected edge stress within 3 % of K_t
FE_PLATE_HOLE_SIZE_QUAD = 0.2  # [mm] quad4's (at 0.25 mm it is 3.1 % low)
FE_LPANEL_SIZE = 5.0  # [mm] the quad cells of lpanel-fe-elastic

BODY_CASES: dict[str, tuple[str, dict]] = {
    "plate-hole-sph-elastic": ("plate with a central hole (W 200, L 600, d 20 mm), quarter model, plane stress, "
                               "elastic, ends pulled by a smooth displacement ramp; dp = 2 mm (a/dp = 5)",
                               _plate_hole(2.0)),
    "plate-hole-sph-elastic-fine": ("the plate with a hole at dp = 1 mm (a/dp = 10)", _plate_hole(1.0)),
    "lpanel-sph-elastic": ("Winkler's L-shaped panel, plane stress, t = 100 mm, elastic, the load strip moved up "
                           "0.1 mm by a smooth ramp, its horizontal motion free; dp = 5 mm", _lpanel(5.0)),
    "lpanel-sph-elastic-fine": ("the elastic L panel at dp = 2.5 mm", _lpanel(2.5)),
    "lpanel-sph-elastic-strain": ("the elastic L panel in plane strain, dp = 5 mm", _lpanel(5.0, "strain")),
    "plate-hole-fe-elastic": ("the plate with a hole by explicit FE, tri3 cells of 8 mm graded to 0.25 mm at the "
                              "hole", _fe(_plate_hole(2.0), size=8.0, hole_size=FE_PLATE_HOLE_SIZE)),
    "plate-hole-fe-elastic-quad": ("the plate with a hole by explicit FE, quad4 cells of 8 mm graded to 0.2 mm at "
                                   "the hole", _fe(_plate_hole(2.0), size=8.0, hole_size=FE_PLATE_HOLE_SIZE_QUAD,
                                                   quads=True)),
    "lpanel-fe-elastic": ("the elastic L panel by explicit FE, quad4 cells of 5 mm (hourglass alpha 0.1)",
                          _fe(_lpanel(5.0), size=FE_LPANEL_SIZE, quads=True)),
    **{lpanel.local_case(h): (f"the L panel with local damage by explicit FE, quad4 of {h:g} mm in the crack "
                                   "band (the negative control: its band and energy follow the mesh)",
                                   _lpanel_damage(h)) for h in LPANEL_MESHES},
    **{lpanel.sph_case(dp, h): (f"the L panel with local damage by SPH, dp = {dp:g} mm, h = {h:g} mm (h/dp = "
                                        f"{h / dp:.3g}), the FE cases' material, pad, ramp and probes",
                                        _lpanel_sph_damage(dp, h)) for dp, h in LPANEL_SPH},
    **{lpanel.crack_band_case(dp, h): (
        f"the L panel's crack-band run by SPH, dp = {dp:g} mm, h = {h:g} mm: eps_f = 2 G_f / (f_t w) for the band "
        f"width w = {lpanel.NONLOCAL_W_PER_L:g} x {lpanel.MAPPED_LENGTHS[(dp, h)]:g} mm (the bar's nonlocal band at the "
        "l its mapping gives for (h, dp)), so that it dissipates G_f whatever h",
        _lpanel_sph_damage(dp, h, lpanel.crack_band_width(dp, h))) for dp, h in lpanel.CRACK_BAND},
    "bar3d-fe-hex8": ("the paper's 3D bar by explicit FE: 201 x 11 x 11 hex8 cells (their centroids are "
                      "sph-3d-201's particles), lateral motion restricted, ends pulled at v", _bar3d_fe()),
    "bar3d-fe-hex8-free": ("the 3D bar in hex8 with lateral motion free: a quarter bar, symmetry planes y = -a and "
                           "z = -a, top and front free (as sph-3d-201 with lateral_motion free, symmetry_planes "
                           "lower)", _bar3d_fe(free=True)),
    "notched-block-fe-tet4": ("a notched concrete block (100 x 50 x 20 mm, a 20 x 4 mm edge notch) by explicit FE in "
                              "gmsh tet4 of 5 mm graded to 1 mm at the notch tip, elastic, the top face pulled up "
                              "0.01 mm by a smooth ramp", _notched_block()),
    **{lpanel.nonlocal_case(h, LPANEL_NONLOCAL): (
        f"the L panel with nonlocal damage (l = {LPANEL_NONLOCAL:g} mm, gauss) by explicit FE, quad4 of {h:g} mm in "
        "the crack band (mesh-objective: its band and energy follow l)", _lpanel_damage(h, LPANEL_NONLOCAL))
       for h in LPANEL_MESHES},
    **{lpanel.nonlocal_case(h, v): (
        f"the L panel with nonlocal damage (l = {v:g} mm, gauss) by explicit FE, quad4 of {h:g} mm in the crack band: "
        "a length of the study's grid or the one the bar's mapping gives for an SPH run (tlsph.plan.lpanel)",
        _lpanel_damage(h, v)) for h, v in lpanel.length_runs() if v != LPANEL_NONLOCAL},
}


REGISTRY: dict[str, Case] = _build()


def get(name: str) -> Case:
    try:
        return REGISTRY[name]
    except KeyError:
        close = difflib.get_close_matches(name, REGISTRY, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise InputError("case", name, f"unknown case (see `tlsph cases`){hint}") from None


def case_data(name: str) -> dict:
    """Nested config data of a case (a fresh copy), with ``case`` set to its name."""
    c = get(name)
    data = copy.deepcopy(c.data)
    data["case"] = name
    data["description"] = c.description
    return data


def names(group: str | None = None, paper: bool | None = None) -> list[str]:
    out = []
    for n, c in REGISTRY.items():
        if group is not None and c.group != group:
            continue
        if paper is not None and n.startswith(PAPER_PREFIX) != paper:
            continue
        out.append(n)
    return out
