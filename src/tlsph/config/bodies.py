"""The checks of a body's config (``body.kind = "mesh"`` or ``"shape"``) that need no mesh: which keys a body
needs and which it must not have, each ``[[bc]]`` and ``[[probe]]`` table whole, and the symmetry planes' text.

What needs the body itself (a region a condition names, a mesh file's cells, two conditions on one DOF) is checked
when the problem is built (:mod:`tlsph.problem.bodies`), before anything is written. Units: mm, s.
"""

from __future__ import annotations

import math
import re

from tlsph.body.body import Plane
from tlsph.body.shapes import SOLID_SHAPES
from tlsph.config.schema import BC, Config, FESolver, SPHSolver
from tlsph.errors import InputError

_PLANE = re.compile(r"\s*([xyzXYZ])\s*=\s*([-+0-9.eE]+)\s*")
PLANE_RULE = "each symmetry plane is 'x = c', 'y = c' or 'z = c' with c a number [mm]"


def parse_plane(text: str, key: str = "body.symmetry") -> Plane:
    """The :class:`Plane` of a text such as ``"x = 0"`` or ``"y=-2.5"``."""
    m = _PLANE.fullmatch(text) if isinstance(text, str) else None
    try:
        offset = float(m.group(2)) if m else math.nan
    except ValueError:
        offset = math.nan
    if m is None or not math.isfinite(offset):
        raise InputError(key, text, PLANE_RULE)
    return Plane("xyz".index(m.group(1).lower()), offset)


def planes_of(cfg: Config) -> tuple[Plane, ...]:
    """The body's symmetry planes, in the order the config gives them."""
    return tuple(parse_plane(t, f"body.symmetry.{i}") for i, t in enumerate(cfg.body.symmetry))


def _bc_errors(i: int, bc: BC) -> list[InputError]:
    key = f"bc.{i}"
    errs = []
    given = [k for k in ("velocity", "displacement") if getattr(bc, k) is not None] + (["fixed"] if bc.fixed else [])
    if len(given) != 1:
        errs.append(InputError(key, {k: getattr(bc, k) for k in ("fixed", "velocity", "displacement")},
                               "give exactly one of fixed = true, velocity [mm/s] or displacement [mm]"))
    if len(set(bc.components)) != len(bc.components) or not bc.components:
        errs.append(InputError(f"{key}.components", bc.components, "list each of 'x', 'y', 'z' at most once, and "
                               "at least one"))
    if bc.fixed:
        if bc.history != "smooth" or bc.duration is not None or bc.table is not None:
            # 'smooth' is the default: a fixed condition has no history to set
            errs.append(InputError(f"{key}.history", bc.history, "a fixed condition holds zero displacement: give "
                                   "no history, duration or table"))
        return errs
    if bc.history == "smooth" and bc.duration is None:
        errs.append(InputError(f"{key}.duration", None, "history 'smooth' needs its duration T [s] (a number > 0)"))
    if bc.history != "smooth" and bc.duration is not None:
        errs.append(InputError(f"{key}.duration", bc.duration, f"applies to history 'smooth' only (this is "
                               f"{bc.history!r})"))
    if bc.history == "table":
        t = bc.table
        ok = (isinstance(t, list) and len(t) >= 2 and all(isinstance(r, list) and len(r) == 2 for r in t)
              and all(math.isfinite(v) for r in t for v in r))
        if ok:
            times = [r[0] for r in t]
            ok = times[0] == 0 and all(b > a for a, b in zip(times, times[1:]))
        if not ok:
            errs.append(InputError(f"{key}.table", t, "history 'table' needs [[t, f], ...]: at least two pairs of "
                                   "finite numbers, t [s] from 0 and increasing"))
        elif bc.displacement is not None and t[0][1] != 0:
            errs.append(InputError(f"{key}.table", t, "a displacement's table starts at f = 0 (the body starts "
                                   "undeformed: a jump at t = 0 would be an infinite velocity)"))
    elif bc.table is not None:
        errs.append(InputError(f"{key}.table", bc.table, f"applies to history 'table' only (this is {bc.history!r})"))
    if bc.history == "step" and bc.displacement is not None:
        errs.append(InputError(f"{key}.history", "step", "a displacement cannot jump at t = 0 (an infinite velocity): "
                               "use 'smooth' or 'table' for a displacement, or prescribe a velocity"))
    return errs


def _probe_errors(cfg: Config) -> list[InputError]:
    errs = []
    names = [p.name for p in cfg.probe]
    for i, p in enumerate(cfg.probe):
        key = f"probe.{i}"
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", p.name):
            errs.append(InputError(f"{key}.name", p.name, "must be an identifier: a letter or digit, then letters, "
                                   "digits, '.', '_' or '-' (it names /probes/<name> in result.h5)"))
        if names.count(p.name) > 1:
            errs.append(InputError(f"{key}.name", p.name, "names another probe too: probe names must be unique"))
        need = {"reaction": ("region",), "displacement": ("region",), "point": ("point",),
                "load_curve": ("force", "displacement"), "line": ("start", "end"), "band_width": ("start", "end"),
                "damaged_area": ()}[p.kind]
        for k in ("region", "point", "force", "displacement", "start", "end"):
            v = getattr(p, k)
            if k in need and v is None:
                errs.append(InputError(f"{key}.{k}", None, f"a {p.kind!r} probe needs {k}"))
            elif k not in need and v is not None:
                errs.append(InputError(f"{key}.{k}", v, f"does not apply to a {p.kind!r} probe (it takes "
                                       f"{', '.join(need) or 'no other key'})"))
        for k in ("point", "start", "end"):
            v = getattr(p, k)
            if v is not None and not (len(v) in (2, 3) and all(math.isfinite(c) for c in v)):
                errs.append(InputError(f"{key}.{k}", v, "must be [x, y] or [x, y, z] [mm], finite"))
        if p.kind in ("line", "band_width") and p.start is not None and p.end is not None and list(p.start) == list(p.end):
            errs.append(InputError(f"{key}.end", p.end, "must differ from start (a segment)"))
        if p.kind == "load_curve":
            kinds = {q.name: q.kind for q in cfg.probe}
            for k, want in (("force", ("reaction",)), ("displacement", ("displacement", "point"))):
                ref = getattr(p, k)
                if ref is not None and kinds.get(ref) not in want:
                    errs.append(InputError(f"{key}.{k}", ref, f"must name a probe of kind {' or '.join(want)} "
                                           f"(probes: {', '.join(names)})"))
    return errs


def check_body(cfg: Config) -> list[InputError]:
    """The errors of a body's config (see the module docstring); none for a bar."""
    b, s = cfg.body, cfg.solver
    errs: list[InputError] = []
    if cfg.is_bar:
        return errs
    if cfg.output.time_unit != "s":
        errs.append(InputError("output.time_unit", cfg.output.time_unit, "a body's times are in seconds (it has no "
                               "L): must be 's'"))
    if isinstance(s, FESolver):  # the mesh is the discretisation: no particles, no spacing
        if b.dp is not None:
            errs.append(InputError("body.dp", b.dp, "is SPH's particle spacing; explicit FE computes on the body's "
                                   "mesh (set its cell size in body.parameters.size, or give a mesh file)"))
        if b.particles != "lattice":
            errs.append(InputError("body.particles", b.particles, "is SPH's; explicit FE computes on the mesh"))
        if s.regularisation == "nonlocal" and cfg.material.nonlocal_length is None:
            errs.append(InputError("material.nonlocal_length", None, "solver.regularisation = 'nonlocal' needs the "
                                   "characteristic length l [mm] (a number > 0, e.g. 5)"))
    need, never = ("file",) if b.kind == "mesh" else ("shape",), ("shape",) if b.kind == "mesh" else ("file", "file_sha256")
    for k in need:
        if getattr(b, k) is None:
            errs.append(InputError(f"body.{k}", None, f"body.kind = {b.kind!r} needs body.{k}"))
    for k in never:
        if getattr(b, k) is not None:
            errs.append(InputError(f"body.{k}", getattr(b, k), f"does not apply to body.kind = {b.kind!r}"))
    if b.kind == "mesh" and b.parameters:
        errs.append(InputError("body.parameters", b.parameters, "are a shape's (body.kind = 'shape')"))
    if b.kind == "shape" and b.dimension is not None:
        errs.append(InputError("body.dimension", b.dimension, "applies to body.kind = 'mesh' (a shape has its own: "
                               "box is 3D, the others 2D)"))
    if isinstance(s, SPHSolver):
        if b.particles == "lattice" and b.dp is None:
            errs.append(InputError("body.dp", None, "an SPH body of lattice particles needs the spacing dp [mm]"))
        if b.particles == "cells" and b.dp is not None:
            errs.append(InputError("body.dp", b.dp, "applies to body.particles = 'lattice' (with 'cells' the "
                                   "particles are the mesh's cell centroids)"))
        if s.h is not None and s.lambda_ is not None:
            errs.append(InputError("solver.h", s.h, f"give solver.h or solver.lambda, not both (lambda = {s.lambda_})"))
        elif s.h is None and s.lambda_ is None:
            errs.append(InputError("solver.h", None, "method 'sph' needs exactly one of solver.h [mm] or "
                                   "solver.lambda"))
        elif s.h is None and b.dp is None:
            errs.append(InputError("solver.lambda", s.lambda_, "lambda = h/dp needs body.dp; with "
                                   "body.particles = 'cells' give solver.h [mm]"))
        elif s.lambda_ is not None and s.lambda_ < 1 - 1e-12:
            errs.append(InputError("solver.lambda", s.lambda_, "must be >= 1 (h >= dp)"))
        elif s.h is not None and b.dp is not None and s.h < b.dp * (1 - 1e-12):
            errs.append(InputError("solver.h", s.h, f"must be >= body.dp = {b.dp:g} mm"))
        if s.regularisation == "nonlocal":
            errs.append(InputError("solver.regularisation", "nonlocal", "'nonlocal' is explicit FE's (the bar and "
                                   "bodies; SPH regularises through its kernel); allowed with an SPH body: "
                                   "'none'"))
    solid = (b.shape in SOLID_SHAPES) if b.kind == "shape" else b.dimension == 3
    if cfg.material.nonlocal_visibility:
        if not isinstance(s, FESolver) or s.regularisation != "nonlocal":
            errs.append(InputError("material.nonlocal_visibility", True, "applies to nonlocal damage by explicit "
                                   "FE (solver.method = 'fe', solver.regularisation = 'nonlocal')"))
        elif solid:
            errs.append(InputError("material.nonlocal_visibility", True, "is built for 2D bodies (the boundary's "
                                   "edges); this body is 3D"))
    if solid:
        for i, p in enumerate(cfg.probe):
            if p.kind == "band_width":
                errs.append(InputError(f"probe.{i}.kind", p.kind, "is built for 2D bodies (a band crossing a "
                                       "plane); this body is 3D: use a 'line' probe of omega"))
    for i, t in enumerate(b.symmetry):
        try:
            parse_plane(t, f"body.symmetry.{i}")
        except InputError as e:
            errs.append(e)
    for i, bc in enumerate(cfg.bc):
        errs.extend(_bc_errors(i, bc))
    errs.extend(_probe_errors(cfg))
    if not cfg.bc:
        errs.append(InputError("bc", [], "a body needs at least one [[bc]] table (nothing else loads it)"))
    return errs
