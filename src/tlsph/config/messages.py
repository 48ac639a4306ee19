"""What a user reads when a config is wrong: pydantic's errors as :class:`~tlsph.errors.InputError`, and the
checks between keys that a single field cannot express.

Every message names the key as written in TOML (``solver.lambda``, ``output.times.1``), the value, and what is
allowed: the full interval of a bounded number, the keys a section accepts, the method a solver key belongs to.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from tlsph.config.schema import (
    BC, DEFAULT_METHOD, SECTION_MODELS, SECTIONS, SOLVERS, Config, Probe, SPHSolver, accepted_keys,
)
from tlsph.config.bodies import check_body
from tlsph.errors import InputError, InputErrors
from tlsph.physics.elasticity import elastic_constants, wave_speed

_BOUND_ERRORS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def pretty_msg(msg: str) -> str:
    return msg.replace("Input should be", "must be").replace("Value error, ", "")


TABLE_MODELS: dict[str, type[BaseModel]] = {"bc": BC, "probe": Probe}
"""The models of the arrays of tables ([[bc]], [[probe]]): an error's loc is (table, index, key)."""


def _model_of(loc: list[str]) -> tuple[type[BaseModel] | None, list[str]]:
    """The section model a pydantic ``loc`` points into and the loc with the union tag removed.

    Errors inside ``[solver]`` carry the method as a tag, ``('solver', 'fe', 'av_alpha')``; the user wrote
    ``solver.av_alpha``.
    """
    if loc and loc[0] == "solver" and len(loc) > 1 and loc[1] in SOLVERS:
        return SOLVERS[loc[1]], [loc[0], *loc[2:]]
    if loc and loc[0] in SECTION_MODELS:
        return SECTION_MODELS[loc[0]], loc
    if len(loc) >= 2 and loc[0] in TABLE_MODELS:
        return TABLE_MODELS[loc[0]], loc
    return None, loc


def _field(model: type[BaseModel], key: str) -> FieldInfo | None:
    return model.model_fields.get(key) or next((f for f in model.model_fields.values() if f.alias == key), None)


def allowed_range(model: type[BaseModel] | None, loc: list[str]) -> str | None:
    """The full allowed interval of a bounded numeric key, e.g. ``0 < solver.cfl <= 1``."""
    if model is None or len(loc) not in (2, 3) or (len(loc) == 3 and loc[0] not in TABLE_MODELS):
        return None
    f = _field(model, loc[-1])
    if f is None:
        return None
    lo = hi = ""
    for m in f.metadata:
        for attr, text in (("gt", "{} < "), ("ge", "{} <= ")):
            if getattr(m, attr, None) is not None:
                lo = text.format(getattr(m, attr))
        for attr, text in (("lt", " < {}"), ("le", " <= {}")):
            if getattr(m, attr, None) is not None:
                hi = text.format(getattr(m, attr))
    if not (lo or hi):
        return None
    return f"{lo}{'.'.join(loc)}{hi}"


def _methods_text() -> str:
    names = [repr(m) for m in SOLVERS]
    return " or ".join(names) if len(names) < 3 else ", ".join(names[:-1]) + " or " + names[-1]


def _extra_key(model: type[BaseModel] | None, loc: list[str], value: Any) -> InputError:
    key = ".".join(loc)
    sec = loc[0] if len(loc) > 1 else None
    if sec == "solver" and model is not None:
        method = model.model_fields["method"].default
        allowed = ", ".join(accepted_keys(model))
        owners = [m for m, cls in SOLVERS.items() if m != method and _field(cls, loc[1]) is not None]
        if owners:
            which = " or ".join(f"solver.method = {m!r}" for m in owners)
            return InputError(key, value, f"applies to {which} only; with method {method!r}, [solver] accepts: "
                                          f"{allowed}")
        return InputError(key, value, f"unknown key; with method {method!r}, [solver] accepts: {allowed}")
    if sec in SECTION_MODELS:
        allowed = ", ".join(accepted_keys(SECTION_MODELS[sec]))
        return InputError(key, value, f"unknown key; [{sec}] accepts: {allowed}")
    if sec in TABLE_MODELS:
        allowed = ", ".join(accepted_keys(TABLE_MODELS[sec]))
        return InputError(key, value, f"unknown key; a [[{sec}]] table accepts: {allowed}")
    return InputError(key, value, f"unknown key; a config has the sections {', '.join(SECTIONS)}")


def errors_from_pydantic(err: ValidationError) -> InputErrors:
    """One :class:`InputError` per pydantic error, keys as written in TOML."""
    out: list[InputError] = []
    seen_params: set[str] = set()
    for e in err.errors():
        raw = [str(p) for p in e["loc"] if not str(p).startswith("function-")]
        if raw[:2] == ["body", "parameters"] and len(raw) == 4 and raw[3] in ("float", "bool"):
            # body.parameters holds numbers or switches: one error per parameter, not one per member of the union
            key = ".".join(raw[:3])
            if key not in seen_params:
                seen_params.add(key)
                out.append(InputError(key, e.get("input"), "must be a number [mm] or a boolean (true, false)"))
            continue
        model, loc = _model_of(raw)
        value = e.get("input")
        if e["type"] == "extra_forbidden":
            out.append(_extra_key(model, loc, value))
            continue
        if e["type"] in ("union_tag_invalid", "union_tag_not_found") and loc == ["solver"]:
            method = value.get("method", DEFAULT_METHOD) if isinstance(value, dict) else value
            out.append(InputError("solver.method", method, f"must be {_methods_text()}"))
            continue
        if isinstance(value, dict):
            value = "{...}"
        key = ".".join(loc) if loc else "config"
        msg = pretty_msg(e["msg"])
        rng = allowed_range(model, loc) if e["type"] in _BOUND_ERRORS else None
        out.append(InputError(key, value, f"{msg} (allowed: {rng})" if rng else msg))
    return InputErrors(out)


# -- checks between keys ----------------------------------------------------------------------------------------------

MAX_OUTPUT_TIMES = 8000
"""The most output.times a config may list. result.h5 stores the config as HDF5 attributes too (/config/output,
:func:`tlsph.io.h5.write_attrs`), and HDF5 keeps an attribute in its object header, one message of at most
64 KiB: an array of 8183 float64 times fits there, 8184 do not ("object header message is too large", measured
with h5py 3.16 / HDF5 2.0). The texts of the config (its JSON and TOML) are variable-length strings, stored on the
heap: no limit there. 8000 leaves the header's overhead a margin."""


class _Abbreviated(list):
    """A long list as a message shows it: its first and last items and its length."""

    def __repr__(self) -> str:
        head = ", ".join(f"{x:g}" if isinstance(x, float) else repr(x) for x in self[:3])
        return f"[{head}, ..., {self[-1]:g}] ({len(self)} items)" if len(self) > 4 else super().__repr__()



def _bar_relations(cfg: Config) -> list[InputError]:
    """The bar's checks: h against dp and the bar's length, FE in 1D only, nonlocal damage in FE only."""
    errs: list[InputError] = []
    m, s, g = cfg.material, cfg.solver, cfg.geometry
    if isinstance(s, SPHSolver):
        if s.h is not None and s.lambda_ is not None:
            errs.append(InputError("solver.h", s.h, f"give solver.h or solver.lambda, not both (lambda = {s.lambda_})"))
        elif s.h is None and s.lambda_ is None:
            errs.append(InputError("solver.h", None,
                                   "method 'sph' needs exactly one of solver.h [mm] or solver.lambda"))
        else:  # exactly one given: check h >= dp
            dp = g.length / g.n_x
            quarter = g.length / 4  # the kernel support 2h must fit in half the bar
            if s.h is not None and s.h < dp * (1 - 1e-12):
                errs.append(InputError("solver.h", s.h, f"must be >= dp = length/n_x = {dp:.6g} mm"))
            elif s.lambda_ is not None and s.lambda_ < 1 - 1e-12:
                errs.append(InputError("solver.lambda", s.lambda_, "must be >= 1 (h >= dp)"))
            elif s.h is not None and s.h > quarter * (1 + 1e-12):
                errs.append(InputError("solver.h", s.h, f"must be <= geometry.length/4 = {quarter:.6g} mm (the "
                                       f"kernel support 2h must fit in half the bar; allowed: {dp:.6g} <= "
                                       f"solver.h <= {quarter:.6g})"))
            elif s.lambda_ is not None and s.lambda_ * dp > quarter * (1 + 1e-12):
                errs.append(InputError("solver.lambda", s.lambda_, f"gives h = lambda dp = {s.lambda_ * dp:.6g} mm "
                                       f"> geometry.length/4 = {quarter:.6g} mm (the kernel support 2h must fit in "
                                       f"half the bar; allowed: 1 <= solver.lambda <= geometry.n_x/4 = {g.n_x / 4:g})"))
    elif g.dimension != 1:
        errs.append(InputError("geometry.dimension", g.dimension,
                               "method 'fe' is the 1D uniaxial-strain bar: must be 1"))
    if s.regularisation == "nonlocal":
        if isinstance(s, SPHSolver):
            errs.append(InputError("solver.regularisation", s.regularisation,
                                   "'nonlocal' is implemented for method 'fe' only (SPH regularises through its "
                                   "kernel: set solver.h); allowed with method 'sph': 'none'"))
        elif m.nonlocal_length is None:
            errs.append(InputError("material.nonlocal_length", None,
                                   "solver.regularisation = 'nonlocal' needs the characteristic length l [mm] "
                                   "(a number > 0, e.g. 2.5)"))
        elif m.nonlocal_length >= g.length:
            errs.append(InputError("material.nonlocal_length", m.nonlocal_length,
                                   f"must be shorter than the bar (geometry.length = {g.length:g} mm)"))
    if cfg.bc or cfg.probe:
        key = "bc" if cfg.bc else "probe"
        errs.append(InputError(key, f"[[{key}]] ({len(getattr(cfg, key))} tables)",
                               "applies to a body (body.kind = 'mesh' or 'shape'); the bar is pulled by [load] "
                               "and measured by its profiles"))
    for k in ("file", "file_sha256", "shape", "dp", "plane", "thickness", "dimension"):
        if getattr(cfg.body, k) is not None:
            errs.append(InputError(f"body.{k}", getattr(cfg.body, k), "applies to body.kind = 'mesh' or "
                                   "'shape' only; the bar is described by [geometry]"))
    if cfg.body.particles != "lattice":
        errs.append(InputError("body.particles", cfg.body.particles, "applies to body.kind = 'mesh' or 'shape' only "
                               "(the bar's particles are its lattice)"))
    if cfg.output.time_unit != "L/c_e":
        errs.append(InputError("output.time_unit", cfg.output.time_unit, "the bar's times are in L/c_e (its "
                               "profiles, measures, checkpoints and report read them so): must be 'L/c_e'"))
    for k in ("parameters", "symmetry"):
        if getattr(cfg.body, k):
            errs.append(InputError(f"body.{k}", getattr(cfg.body, k), "applies to body.kind = 'mesh' or "
                                   "'shape' only; the bar's symmetry planes are geometry.symmetry_planes"))
    if cfg.material.nonlocal_visibility:
        errs.append(InputError("material.nonlocal_visibility", True, "applies to a 2D body by explicit FE (a bar "
                               "has no boundary between its points to see across)"))
    return errs


def check_relations(cfg: Config) -> None:
    """Checks between keys that a single field cannot express; raise :class:`InputErrors`."""
    errs: list[InputError] = []
    m, s, g, o = cfg.material, cfg.solver, cfg.geometry, cfg.output
    if m.eps_f <= m.eps_i:
        errs.append(InputError("material.eps_f", m.eps_f, f"must be greater than material.eps_i = {m.eps_i}"))
    if cfg.is_bar:
        errs.extend(_bar_relations(cfg))
    else:
        errs.extend(check_body(cfg))
    if len(o.times) > MAX_OUTPUT_TIMES:  # (the times themselves are not checked: a message would list them all)
        errs.append(InputError("output.times", _Abbreviated(o.times), f"lists {len(o.times)} times; result.h5 holds "
                               f"at most {MAX_OUTPUT_TIMES} (the config is stored as HDF5 attributes, and an array "
                               "attribute must fit in a 64 KiB object-header message): give at most "
                               f"{MAX_OUTPUT_TIMES} output times (the history records every "
                               "output.history_stride steps besides)"))
    else:
        if not o.times:
            errs.append(InputError("output.times", o.times, "must list at least one time"))
        for t in o.times:
            if not (math.isfinite(t) and 0 <= t <= o.end_time):
                errs.append(InputError("output.times", o.times,
                                       f"each time must lie in [0, end_time = {o.end_time}]"))
                break
        if not any(abs(t - o.report_time) < 1e-12 for t in o.times):
            errs.append(InputError("output.report_time", o.report_time, f"must be one of output.times = {o.times}"))
    if not errs:
        errs.extend(check_scales(cfg) if cfg.is_bar else body_scales(cfg))
    if errs:
        raise InputErrors(errs)


def nonlocal_reach_warning(cfg: Config) -> str | None:
    """A warning, or None: a nonlocal FE run (``solver.regularisation = 'nonlocal'``) whose weight reaches no
    neighbouring element. Neighbouring element centres are dx = geometry.length / geometry.n_x apart, and the
    weight's support ends at c l (gauss, c = material.nonlocal_truncation, the cut-off inclusive) or R = sqrt(7) l
    (bell, its edge exclusive): shorter than dx, the weights are the identity and the run is the local one bit for
    bit (:mod:`tlsph.physics.regularisation`). A warning (printed by ``tlsph run`` and ``tlsph show``), not a
    refusal: that local limit is the nonlocal solver's own check (tests/test_nonlocal.py runs it)."""
    m, s, g = cfg.material, cfg.solver, cfg.geometry
    if s.regularisation != "nonlocal" or m.nonlocal_length is None:
        return None
    ell, dx = m.nonlocal_length, g.length / g.n_x
    if m.nonlocal_weight == "gauss":
        radius = m.nonlocal_truncation * ell
        if radius >= dx * (1 - 1e-9):
            return None
        how = f"c l = material.nonlocal_truncation x material.nonlocal_length = {m.nonlocal_truncation:g} x {ell:g} mm"
        need = f"material.nonlocal_length >= dx / c = {dx / m.nonlocal_truncation:.6g} mm"
        if dx / ell <= 10:  # (the largest truncation allowed)
            need += f" or material.nonlocal_truncation >= dx / l = {dx / ell:.6g}"
    else:
        radius = math.sqrt(7.0) * ell
        if radius > dx * (1 + 1e-9):
            return None
        how = f"R = sqrt(7) l, l = material.nonlocal_length = {ell:g} mm, the bell weight's edge"
        need = f"material.nonlocal_length > dx / sqrt(7) = {dx / math.sqrt(7.0):.6g} mm"
    return (f"the nonlocal weight reaches {radius:.6g} mm ({how}), not the neighbouring element {dx:.6g} mm away "
            f"(dx = geometry.length / geometry.n_x): the weights are the identity and the run is local damage "
            f"exactly; for nonlocal damage use {need} (or more elements), or solver.regularisation = 'none' for "
            "local damage")


LENGTH_RANGE = (1e-3, 1e6)
"""Allowed geometry.length [mm]: every shipped case (200 mm) lies well inside; outside, spacings and volumes
(dp^3) overflow or underflow in the solvers."""


def _positive_finite(*values: float) -> bool:
    return all(math.isfinite(v) and v > 0 for v in values)


PHYSICAL = "use values in a physical range (units mm, tonne, s, MPa)"


def _material_scales(m) -> tuple[float, float, list[InputError]]:
    """(M, c_e, errors) of a ``[material]``: the P-wave modulus and the wave speed, each refused naming its key
    (material.young, material.density) when it overflows or vanishes."""
    try:
        M = elastic_constants(m.young, m.poisson)[2]
    except ArithmeticError:
        M = math.inf
    if not _positive_finite(M):
        return M, math.nan, [InputError("material.young", m.young, f"with material.poisson = {m.poisson:g} the "
                                        "P-wave modulus M = E(1-nu)/((1+nu)(1-2nu)) must be finite and positive; "
                                        f"{PHYSICAL}")]
    try:
        c_e = wave_speed(M, m.density)
    except ArithmeticError:
        c_e = math.inf
    if not _positive_finite(c_e):
        return M, c_e, [InputError("material.density", m.density, f"with M = {M:g} MPa the wave speed c_e = "
                                   f"sqrt(M/rho) must be finite and positive; {PHYSICAL}")]
    return M, c_e, []


def body_scales(cfg: Config) -> list[InputError]:
    """A body's finite inputs whose derived scales overflow or vanish, each named by the key that sets it: the
    modulus (material.young), the wave speed (material.density), and the time step cfl h / c_e with the steps to
    output.end_time [s] (solver.cfl)."""
    m, s, b = cfg.material, cfg.solver, cfg.body
    physical = "use values in a physical range (units mm, tonne, s, MPa)"
    M, c_e, errs = _material_scales(m)
    if errs or s.method == "fe":  # (FE's step comes from its mesh, read later: its cells are checked there)
        return errs
    try:
        h = s.h if s.h is not None else s.lambda_ * b.dp
    except (ArithmeticError, TypeError):
        h = math.nan
    if not _positive_finite(h):
        key, value = ("solver.h", s.h) if s.h is not None else ("body.dp", b.dp)
        return [InputError(key, value, f"gives a smoothing length h = {h:g} mm that must be finite and positive; "
                           f"{physical}")]
    try:
        dt = s.cfl * h / c_e
        ok = _positive_finite(dt, cfg.output.end_time / dt)
    except (ArithmeticError, TypeError):
        dt, ok = 0.0, False
    if not ok:
        # a cfl far below its usual 0.1-1 is the culprit, else the spacing
        key, value = (("solver.cfl", s.cfl) if s.cfl < 1e-6 else ("solver.h", s.h) if s.h is not None
                      else ("body.dp", b.dp))
        return [InputError(key, value, f"gives a time step cfl h/c_e = {dt:g} s (cfl = {s.cfl:g}, h = {h:g} mm, "
                           f"c_e = {c_e:g} mm/s) and a step count to output.end_time = {cfg.output.end_time:g} s "
                           f"that must be finite and positive; {physical}")]
    return []


def check_scales(cfg: Config) -> list[InputError]:
    """Finite inputs whose derived scales (modulus, wave speed, spacing, time step) overflow or vanish, a bar
    length outside :data:`LENGTH_RANGE`, and an end velocity at or above the wave speed c_e (no wave could carry
    the pull into the bar: the continuum solution does not exist).

    Plain float arithmetic may overflow to ``inf`` or underflow to 0 without an exception, or raise an
    :class:`ArithmeticError` (a division by an underflowed 0): both count as out of range here.
    """
    g, m, s = cfg.geometry, cfg.material, cfg.solver
    physical = "use values in a physical range (units mm, tonne, s, MPa)"
    M, c_e, errs = _material_scales(m)
    if errs:
        return errs
    lo, hi = LENGTH_RANGE
    try:
        dp = g.length / g.n_x
        if isinstance(s, SPHSolver):
            h = s.h if s.h is not None else s.lambda_ * dp
        else:
            h = dp
        section = (g.n_t * dp) ** (g.dimension - 1)
        t_c = (g.length / 2) / c_e
        ok = _positive_finite(dp, h, section, t_c)
    except ArithmeticError:
        ok = False
    if not (ok and lo <= g.length <= hi):
        return [InputError("geometry.length", g.length, f"must be in [{lo:g}, {hi:g}] mm (allowed: {lo:g} <= "
                           f"geometry.length <= {hi:g}), and with geometry.n_x = {g.n_x} and c_e = {c_e:g} mm/s the "
                           "particle spacing, cross-section and L/c_e must be finite and positive; "
                           f"{physical}")]
    try:
        dt = s.cfl * dp / c_e
        ok = _positive_finite(dt, cfg.output.end_time * t_c / dt)
    except ArithmeticError:
        dt, ok = 0.0, False
    if not ok:
        return [InputError("solver.cfl", s.cfl, f"gives a time step cfl dp/c_e = {dt:g} s (dp = {dp:g} mm, c_e = "
                           f"{c_e:g} mm/s) and a step count to output.end_time = {cfg.output.end_time:g} L/c_e that "
                           f"must be finite and positive; {physical}")]
    v = cfg.load.velocity
    if not v < c_e:
        return [InputError("load.velocity", v, f"must be below the elastic wave speed c_e = sqrt(M/rho) = "
                           f"{c_e:.6g} mm/s of material.young = {m.young:g}, material.poisson = {m.poisson:g}, "
                           f"material.density = {m.density:g} (M = E(1-nu)/((1+nu)(1-2nu)) = {M:.6g} MPa); allowed: "
                           f"0 < load.velocity < {c_e:.6g}")]
    if not v / c_e > 0:
        return [InputError("load.velocity", v, f"is so small against the wave speed c_e = {c_e:.6g} mm/s that the "
                           f"strain v/c_e underflows to 0; {physical}")]
    return []
