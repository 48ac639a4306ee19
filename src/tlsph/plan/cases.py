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

import difflib
from dataclasses import dataclass, field

from tlsph.errors import InputError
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
    return reg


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
    data = {k: dict(v) for k, v in c.data.items()}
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
