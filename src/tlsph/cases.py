"""Built-in named cases: the paper's runs (Tables 4-1, 4-2) at 1e5 mm/s and, prefixed ``paper-``, at 7e4 mm/s.

Why two velocities: with Table 4-1, c_e = 6.8825e6 mm/s, so at the paper's 7e4 mm/s the two incoming waves
superpose to 2v/c_e = 0.0203 < eps_i = 0.022 and the continuum never softens; any damage a discrete run shows
comes from the overshoot behind a discrete step front. At 1e5 mm/s, 2v/c_e = 0.0291 lies in (eps_i, eps_f)
while v/c_e = 0.0145 < eps_i, the window in which the exact solution of the softening bar applies.

A case is plain config data (validated where it is used, by :mod:`tlsph.config`); this module imports no other
part of tlsph but its errors. ``docs/cases.md`` is generated from the registry by :mod:`tlsph.casedoc`.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field

from tlsph.errors import InputError

DEFAULT_VELOCITY = 1.0e5
PAPER_VELOCITY = 7.0e4
THICKNESS = {101: 5, 151: 9, 201: 11}  # Table 4-2: particles through the thickness
EXP2_LAMBDAS = (1.25, 2.25, 3.25)
EXP3_H = 2.5  # mm; Table 4-2 prints "h = 25 mm", a typo for 2.5 mm (the text and Fig. 38 say 2.5 mm)


NONLOCAL_MESHES = (201, 401, 801, 1601)
NONLOCAL_LENGTHS = (1.0, 2.5, 5.0)  # mm


def nonlocal_case(n: int, ell: float) -> str:
    """The name of the nonlocal FE case with ``n`` elements and length ``ell`` mm, e.g. nl-fe-801-l2.5."""
    return f"nl-fe-{n}-l{ell:g}"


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

    for n in (31, 101, 151, 201):
        add(f"fe-{n}", "fe", f"explicit FE, {n} two-node elements (Figs. 11-17)",
            {"geometry": {"dimension": 1, "n_x": n}, "solver": {"method": "fe"}})
    for n in NONLOCAL_MESHES:
        for ell in NONLOCAL_LENGTHS:
            add(nonlocal_case(n, ell), "nl-fe", f"explicit FE, {n} elements, nonlocal damage (gauss, l = {ell:g} mm)",
                {"geometry": {"dimension": 1, "n_x": n}, "solver": {"method": "fe", "regularisation": "nonlocal"},
                 "material": {"nonlocal_length": ell}})
    for dim in (1, 2, 3):
        for n in (101, 151, 201):
            sec = f" x {THICKNESS[n]}" * (dim - 1)
            add(f"sph-{dim}d-{n}", "sph", f"TLSPH {dim}D, {n}{sec} particles, lambda 1.3", _sph(dim, n, **{"lambda": 1.3}))
    for dim in (1, 3):
        for n in (101, 151, 201):
            add(f"exp1-{dim}d-{n}", "exp1", f"experiment 1 (dp = 200/{n} mm, lambda 1.3), {dim}D",
                _sph(dim, n, **{"lambda": 1.3}), alias_of=f"sph-{dim}d-{n}")
        for lam in EXP2_LAMBDAS:
            add(f"exp2-{dim}d-lam{lam}", "exp2", f"experiment 2 (dp = 200/201 mm, lambda {lam}), {dim}D",
                _sph(dim, 201, **{"lambda": lam}))
        for n in (101, 151, 201):
            add(f"exp3-{dim}d-{n}", "exp3", f"experiment 3 (h = {EXP3_H} mm, dp = 200/{n} mm), {dim}D",
                _sph(dim, n, h=EXP3_H))
    for name, c in list(reg.items()):
        data = {k: dict(v) for k, v in c.data.items()}
        data["load"] = {"velocity": PAPER_VELOCITY}
        reg["paper-" + name] = Case(
            "paper-" + name, c.group, c.description + ", at the paper's 7e4 mm/s", data,
            ("paper-" + c.alias_of) if c.alias_of else None,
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
        if paper is not None and n.startswith("paper-") != paper:
            continue
        out.append(n)
    return out
