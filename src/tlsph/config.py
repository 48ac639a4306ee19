"""Run configuration: TOML sections validated with pydantic, ``--set`` overrides, hashing, derived quantities.

A run is described by five sections, ``geometry``, ``material``, ``load``, ``solver`` and ``output``. Every key has
a default (the paper's Table 4-1 material, the bar of Section 4.2); ``tlsph show CASE`` prints the resolved
config. Units are consistent throughout: mm, tonne, s, N, MPa, mJ. Times in ``output`` are in units of
L/c_e, where L is the half length of the bar and c_e = sqrt(M/rho) the P-wave speed of uniaxial strain.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from tlsph.errors import InputError, InputErrors

SECTIONS = ("geometry", "material", "load", "solver", "output")
DEFAULT_CFL = {"sph": 0.8, "fe": 0.9}


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, populate_by_name=True)


class Geometry(_Section):
    """The bar: 2L = ``length`` along x, a square section of ``n_t`` particles across (2D/3D)."""

    dimension: Literal[1, 2, 3] = Field(1, description="1, 2 or 3 spatial dimensions (FE is 1D)")
    n_x: int = Field(201, ge=3, le=50_000_000, description="particles or elements along the free bar [-L, L]")
    n_t: int = Field(1, ge=1, le=1000, description="particles through the thickness (2D/3D); 1 in 1D")
    length: float = Field(200.0, gt=0, description="length 2L of the free bar [mm]")
    driven_thickness: float = Field(
        2.0, gt=0, le=20, description="thickness of each driven end layer, in units of h (SPH); at least 2 by default"
    )
    symmetry_planes: Literal["all", "lower", "none"] = Field(
        "all", description="SPH 2D/3D: mirror planes on all long faces, on y=-a (and z=-a) only, or none"
    )
    lateral_motion: Literal["restricted", "free"] = Field(
        "restricted", description="SPH 2D/3D: restrict lateral motion (uniaxial strain, the paper's) or not"
    )


class Material(_Section):
    """Table 4-1 of the paper (Vignjevic et al. 2014)."""

    model: Literal["elastic", "damage-linear"] = Field("damage-linear", description="constitutive model")
    density: float = Field(1.55e-9, gt=0, description="rho [tonne/mm^3]")
    young: float = Field(70800.0, gt=0, description="Young's modulus E [MPa]")
    poisson: float = Field(0.125, gt=-1, lt=0.5, description="Poisson's ratio nu")
    eps_i: float = Field(0.022, gt=0, description="damage initiation strain (peak stress) [-]")
    eps_f: float = Field(0.060, gt=0, description="critical failure strain (zero stress) [-]")
    compression_damage: bool = Field(
        False, description="true: the paper's literal law, (1 - omega) also in compression; false: tension only"
    )


class Load(_Section):
    velocity: float = Field(1.0e5, gt=0, description="speed v at which each end is pulled outward [mm/s]")
    ramp_time: float = Field(0.0, ge=0, le=1, description="linear ramp of the end velocity, in L/c_e (0: a step)")


class Solver(_Section):
    method: Literal["sph", "fe"] = Field("sph", description="Total-Lagrangian SPH or explicit FE")
    cfl: float | None = Field(None, gt=0, le=1, description="fraction of the stable step (default sph 0.8, fe 0.9)")
    h: float | None = Field(None, gt=0, description="smoothing length [mm] (SPH; give h or lambda, not both)")
    lambda_: float | None = Field(None, alias="lambda", gt=0, description="h / dp (SPH)")
    kernel: Literal["cubic", "wendland"] = Field("cubic", description="SPH kernel, support radius 2h")
    regularisation: Literal["none"] = Field("none", description="explicit nonlocal regularisation (none yet)")
    # Stabilisation defaults (docs/sph.md): the least that keeps the particle-scale energy of the
    # 3D elastic bar from growing over 10 L/c_e, at a numerical dissipation well below that of damage.
    av_alpha: float = Field(0.1, ge=0, le=10,
                            description="Monaghan artificial viscosity, linear term (SPH); 0.1 damps ringing, 0 = off")
    av_beta: float = Field(0.0, ge=0, le=10,
                           description="Monaghan artificial viscosity, quadratic term (SPH); for shocks, none here")
    hourglass: float = Field(1.0, ge=0, le=100,
                             description="zero-energy-mode (hourglass) control coefficient (SPH); 0 = off")
    xsph: float = Field(0.0, ge=0, le=1,
                        description="XSPH factor (SPH); moves positions only, F is from velocities; 0 = off")
    bulk_viscosity: bool = Field(True, description="DYNA3D-type bulk viscosity (FE)")
    bulk_q1: float = Field(1.5, ge=0, le=10, description="quadratic bulk viscosity coefficient (FE)")
    bulk_q2: float = Field(0.06, ge=0, le=10, description="linear bulk viscosity coefficient (FE)")
    bulk_viscosity_in_tension: bool = Field(False, description="apply bulk viscosity in tension too (FE)")

    @property
    def lam(self) -> float | None:
        return self.lambda_


class Output(_Section):
    times: list[float] = Field([0.5, 1.0, 1.5, 2.0], description="profile output times [L/c_e]")
    report_time: float = Field(1.5, ge=0, description="time of profile.csv and the summary [L/c_e]")
    end_time: float = Field(2.0, gt=0, le=1000, description="end of the run [L/c_e]")
    history_stride: int = Field(1, ge=1, description="record the history every this many steps")
    vtk: bool | None = Field(None, description="write particles.vtkhdf for ParaView (default: on in 2D/3D)")


class Config(BaseModel):
    """A complete, validated run description. Build with :func:`load_config` or :func:`make_config`."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    case: str | None = None
    description: str = ""
    geometry: Geometry = Field(default_factory=Geometry)
    material: Material = Field(default_factory=Material)
    load: Load = Field(default_factory=Load)
    solver: Solver = Field(default_factory=Solver)
    output: Output = Field(default_factory=Output)

    @model_validator(mode="after")
    def _resolve(self) -> "Config":
        # Defaults that depend on other keys are filled in here, so the stored config is complete.
        if self.geometry.dimension == 1 or self.solver.method == "fe":
            self.geometry.n_t = 1
        if self.solver.cfl is None:
            self.solver.cfl = DEFAULT_CFL[self.solver.method]
        if self.output.vtk is None:
            self.output.vtk = self.geometry.dimension > 1
        return self

    # -- serialisation -----------------------------------------------------------------------------------
    def as_dict(self) -> dict[str, Any]:
        """The resolved config as nested plain data, keys as written in TOML (``lambda``, not ``lambda_``)."""
        d = self.model_dump(by_alias=True)
        return d

    def physics_dict(self) -> dict[str, Any]:
        d = self.as_dict()
        d.pop("case", None)
        d.pop("description", None)
        return d

    def to_toml(self) -> str:
        import tomli_w

        d = self.as_dict()
        for sec in SECTIONS:
            d[sec] = {k: v for k, v in d[sec].items() if v is not None}
        d = {k: v for k, v in d.items() if v is not None and v != ""}
        return tomli_w.dumps(d)

    @property
    def hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the resolved physics config; the case name does not enter."""
        s = json.dumps(self.physics_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(s.encode()).hexdigest()[:16]


_SECTION_MODELS: dict[str, type[_Section]] = {
    "geometry": Geometry, "material": Material, "load": Load, "solver": Solver, "output": Output,
}

# -- building and validating --------------------------------------------------------------------------------


def _pretty_msg(msg: str) -> str:
    return msg.replace("Input should be", "must be").replace("Value error, ", "")


_BOUND_ERRORS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def _allowed_range(loc: list[str]) -> str | None:
    """The full allowed interval of a bounded numeric key, e.g. ``0 < solver.cfl <= 1``."""
    if len(loc) != 2 or loc[0] not in SECTIONS:
        return None
    model = _SECTION_MODELS[loc[0]]
    f = model.model_fields.get(loc[1]) or next(
        (fi for fi in model.model_fields.values() if fi.alias == loc[1]), None
    )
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


def _errors_from_pydantic(err: ValidationError, data: dict) -> InputErrors:
    out: list[InputError] = []
    for e in err.errors():
        loc = [str(p) for p in e["loc"] if not str(p).startswith("function-")]
        key = ".".join(loc) if loc else "config"
        value = e.get("input")
        if e["type"] == "extra_forbidden":
            sec = loc[0] if len(loc) > 1 else None
            if sec in SECTIONS:
                model = _SECTION_MODELS[sec]
                allowed = ", ".join(f.alias or n for n, f in model.model_fields.items())
                out.append(InputError(key, value, f"unknown key; [{sec}] accepts: {allowed}"))
            else:
                out.append(InputError(key, value, f"unknown key; a config has the sections {', '.join(SECTIONS)}"))
            continue
        if isinstance(value, dict):
            value = "{...}"
        msg = _pretty_msg(e["msg"])
        rng = _allowed_range(loc) if e["type"] in _BOUND_ERRORS else None
        out.append(InputError(key, value, f"{msg} (allowed: {rng})" if rng else msg))
    return InputErrors(out)


def _check_relations(cfg: Config) -> None:
    """Checks between keys that a single field cannot express."""
    errs: list[InputError] = []
    m, s, g, o = cfg.material, cfg.solver, cfg.geometry, cfg.output
    if m.eps_f <= m.eps_i:
        errs.append(InputError("material.eps_f", m.eps_f, f"must be greater than material.eps_i = {m.eps_i}"))
    if s.h is not None and s.lambda_ is not None:
        errs.append(InputError("solver.h", s.h, f"give solver.h or solver.lambda, not both (lambda = {s.lambda_})"))
    if s.method == "sph" and (s.h is None) != (s.lambda_ is None):  # exactly one given: check h >= dp
        dp = g.length / g.n_x
        if s.h is not None and s.h < dp * (1 - 1e-12):
            errs.append(InputError("solver.h", s.h, f"must be >= dp = length/n_x = {dp:.6g} mm"))
        elif s.lambda_ is not None and s.lambda_ < 1 - 1e-12:
            errs.append(InputError("solver.lambda", s.lambda_, "must be >= 1 (h >= dp)"))
    elif s.method == "sph" and s.h is None:
        errs.append(InputError("solver.h", None, "method 'sph' needs exactly one of solver.h [mm] or solver.lambda"))
    if s.method == "fe" and g.dimension != 1:
        errs.append(InputError("geometry.dimension", g.dimension, "method 'fe' is the 1D uniaxial-strain bar: must be 1"))
    if not o.times:
        errs.append(InputError("output.times", o.times, "must list at least one time"))
    for t in o.times:
        if not (math.isfinite(t) and 0 <= t <= o.end_time):
            errs.append(InputError("output.times", o.times, f"each time must lie in [0, end_time = {o.end_time}]"))
            break
    if not any(abs(t - o.report_time) < 1e-12 for t in o.times):
        errs.append(InputError("output.report_time", o.report_time, f"must be one of output.times = {o.times}"))
    if not errs:
        errs.extend(_check_scales(cfg))
    if errs:
        raise InputErrors(errs)


def _positive_finite(*values: float) -> bool:
    return all(math.isfinite(v) and v > 0 for v in values)


def _check_scales(cfg: Config) -> list[InputError]:
    """Finite inputs whose derived scales (modulus, wave speed, spacing, time step) overflow or vanish."""
    g, m, s = cfg.geometry, cfg.material, cfg.solver
    physical = "use values in a physical range (units mm, tonne, s, MPa)"
    try:
        M = m.young * (1 - m.poisson) / ((1 + m.poisson) * (1 - 2 * m.poisson))
    except ArithmeticError:
        M = math.inf
    if not _positive_finite(M):
        return [InputError("material.young", m.young, f"with material.poisson = {m.poisson:g} the P-wave modulus "
                           f"M = E(1-nu)/((1+nu)(1-2nu)) must be finite and positive; {physical}")]
    try:
        c_e = math.sqrt(M / m.density)
    except ArithmeticError:
        c_e = math.inf
    if not _positive_finite(c_e):
        return [InputError("material.density", m.density, f"with M = {M:g} MPa the wave speed c_e = sqrt(M/rho) "
                           f"must be finite and positive; {physical}")]
    try:
        dp = g.length / g.n_x
        h = s.h if s.h is not None else (s.lambda_ or 1.0) * dp
        section = (g.n_t * dp) ** (g.dimension - 1)
        t_c = (g.length / 2) / c_e
        dt = s.cfl * dp / c_e
        ok = _positive_finite(dp, h, section, t_c, dt, cfg.output.end_time * t_c / dt)
    except ArithmeticError:
        ok = False
    if not ok:
        return [InputError("geometry.length", g.length, f"with geometry.n_x = {g.n_x} and c_e = {c_e:g} mm/s the "
                           "particle spacing, cross-section, L/c_e and time step must be finite and positive; "
                           f"{physical}")]
    return []


def make_config(data: dict | None = None) -> Config:
    """Validate nested plain data (as read from TOML) into a :class:`Config`; raise :class:`InputErrors`."""
    data = data or {}
    if not isinstance(data, dict):
        raise InputErrors([InputError("config", data, "must be a table of sections")])
    try:
        cfg = Config.model_validate(data)
    except ValidationError as err:
        raise _errors_from_pydantic(err, data) from None
    _check_relations(cfg)
    return cfg


def parse_value(text: str) -> Any:
    """A ``--set`` value: a TOML literal (``7e4``, ``true``, ``[0.5, 1.5]``, ``"x"``) or else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict, overrides: list[str] | dict[str, Any] | None) -> dict:
    """Apply ``key=value`` overrides (``section.key``) to nested config data, returning a new dict."""
    import copy

    out = copy.deepcopy(data)
    if not overrides:
        return out
    items = list(overrides.items()) if isinstance(overrides, dict) else [_split_override(o) for o in overrides]
    given: dict[str, set] = {}
    for key, _ in items:
        if "." in key:
            sec_name, k = key.split(".", 1)
            given.setdefault(sec_name, set()).add(k)
    for key, value in items:
        parts = key.split(".")
        if len(parts) == 1 and parts[0] in ("case", "description"):
            out[parts[0]] = value
            continue
        if len(parts) != 2 or parts[0] not in SECTIONS:
            raise InputError(key, value, f"override keys are section.key with a section of {', '.join(SECTIONS)}")
        sec = out.setdefault(parts[0], {})
        if not isinstance(sec, dict):
            raise InputError(parts[0], sec, "must be a table")
        if isinstance(value, str) and not isinstance(overrides, dict):
            value = parse_value(value)
        sec[parts[1]] = value
        # h and lambda are two ways to say one thing: overriding one replaces the other from the base config
        if parts[0] == "solver" and parts[1] in ("h", "lambda") and parts[1] in given.get("solver", set()):
            other = "lambda" if parts[1] == "h" else "h"
            if other not in given["solver"]:
                sec.pop(other, None)
    return out


def _split_override(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise InputError("--set", text, "must be key=value, e.g. --set load.velocity=7e4")
    k, v = text.split("=", 1)
    return k.strip(), v.strip()


def read_toml(path: str | Path) -> dict:
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise InputError("config file", str(p), f"cannot be read ({e.strerror or e})") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise InputError("config file", str(p), f"is not valid TOML ({e})") from None


def load_config(spec: str | Path | dict | Config, overrides: list[str] | dict | None = None) -> Config:
    """A config from a case name, a TOML file, a dict or a Config, with overrides applied.

    >>> cfg = load_config("sph-1d-201", {"load.velocity": 7e4})
    """
    from tlsph import cases

    if isinstance(spec, Config):
        data = spec.as_dict()
        data = {k: v for k, v in data.items() if v is not None}
        for sec in SECTIONS:
            data[sec] = {k: v for k, v in data[sec].items() if v is not None}
    elif isinstance(spec, dict):
        data = spec
    else:
        s = str(spec)
        if s.endswith(".toml") or Path(s).is_file():
            data = read_toml(s)
            data.setdefault("case", Path(s).stem)
        else:
            data = cases.case_data(s)
    data = apply_overrides(data, overrides)
    return make_config(data)


# -- derived quantities ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Derived:
    """Quantities that follow from a config (all in mm, tonne, s, N, MPa, mJ)."""

    L: float  # half length [mm]
    dp: float  # particle spacing or element length [mm]
    h: float  # smoothing length [mm] (SPH), dx for FE
    lam: float  # h / dp
    M: float  # constrained (P-wave) modulus [MPa]
    lame_l: float
    lame_mu: float
    c_e: float  # P-wave speed sqrt(M/rho) [mm/s]
    t_c: float  # L / c_e [s]
    v: float
    v_over_c: float
    two_v_over_c: float
    softens: bool  # eps_i < 2v/c_e and v/c_e < eps_i: the continuum softens at the centre only
    n_driven_layers: int
    section: float  # cross-section area [mm^2] (1 in 1D: energies per mm^2)
    warnings: list[str] = field(default_factory=list)

    def velocity_lines(self, cfg: Config) -> list[str]:
        m = cfg.material
        return [
            f"c_e = sqrt(M/rho) = {self.c_e:.6g} mm/s (M = E(1-nu)/((1+nu)(1-2nu)) = {self.M:.6g} MPa); "
            f"L/c_e = {self.t_c:.6g} s",
            f"v = {self.v:.6g} mm/s: v/c_e = {self.v_over_c:.5f}, 2v/c_e = {self.two_v_over_c:.5f} "
            f"against eps_i = {m.eps_i:g}, eps_f = {m.eps_f:g}",
        ]


def derive(cfg: Config) -> Derived:
    g, m, s = cfg.geometry, cfg.material, cfg.solver
    L = g.length / 2
    dp = g.length / g.n_x
    nu, E = m.poisson, m.young
    M = E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    lame_l = E * nu / ((1 + nu) * (1 - 2 * nu))
    lame_mu = E / (2 * (1 + nu))
    c_e = math.sqrt(M / m.density)
    if s.method == "sph":
        h = s.h if s.h is not None else s.lambda_ * dp
        lam = h / dp
        n_layers = max(1, math.ceil(g.driven_thickness * h / dp - 1e-9))
    else:
        h, lam, n_layers = dp, 1.0, 0
    v = cfg.load.velocity
    voc = v / c_e
    softens = voc < m.eps_i < 2 * voc
    warnings = []
    if m.model == "damage-linear" and not softens:
        if 2 * voc <= m.eps_i:
            warnings.append(
                f"the continuum cannot soften: 2v/c_e = {2 * voc:.5f} <= eps_i = {m.eps_i:g} "
                f"(needs eps_i c_e/2 = {m.eps_i * c_e / 2:.4g} < v < eps_i c_e = {m.eps_i * c_e:.4g} mm/s); "
                "any damage in a discrete run comes from the wave-front overshoot"
            )
        else:
            warnings.append(
                f"v/c_e = {voc:.5f} >= eps_i = {m.eps_i:g}: the incoming waves damage the bar before they meet; "
                "the exact solution of the softening bar does not apply"
            )
    section = (g.n_t * dp) ** (g.dimension - 1) if s.method == "sph" else 1.0
    return Derived(
        L=L, dp=dp, h=h, lam=lam, M=M, lame_l=lame_l, lame_mu=lame_mu, c_e=c_e, t_c=L / c_e, v=v,
        v_over_c=voc, two_v_over_c=2 * voc, softens=softens, n_driven_layers=n_layers, section=section,
        warnings=warnings,
    )
