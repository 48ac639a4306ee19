"""The config schema: one pydantic model per TOML section, and the :class:`Config` that holds them.

``[solver]`` is a union told apart by ``method``: :class:`SPHSolver` (``method = "sph"``, also when ``method`` is
left out) or :class:`FESolver` (``method = "fe"``). Each accepts only its own keys, so a key of the other method
is refused instead of being silently ignored, and ``tlsph show`` lists only the keys that apply.

Hashes changed with tlsph 0.2.0: the hash covers only what changes results (geometry, material, load and the
keys of the solver that runs), no longer the output section (times, strides, VTK) nor the keys of the other
method, so a config hashed by tlsph 0.1 has another hash under 0.2.
"""

from __future__ import annotations

import hashlib
import json
import re
from typing import Annotated, Any, Literal, Union

import tomli_w
from pydantic import (
    BaseModel, ConfigDict, Discriminator, Field, Tag, field_validator, model_serializer, model_validator,
)

SECTIONS = ("geometry", "material", "load", "solver", "output", "body")
TABLE_LISTS = ("bc", "probe")  # arrays of tables: [[bc]], [[probe]] (a body's conditions and probes)
NOT_HASHED = (("solver", "energy_tolerance"),)  # keys outside [output] that decide only whether a run is stopped
METHODS = ("sph", "fe")
DEFAULT_METHOD = "sph"  # a [solver] table without ``method`` is SPH
CASE_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*", re.ASCII)
CASE_MAX_LEN = 128
CASE_RULE = (f"must be an identifier of at most {CASE_MAX_LEN} characters: a letter or digit first, then letters, "
             "digits, '.', '_' or '-' (it names the run folder runs/<case>; a TOML file without a case line is "
             "named after its file)")


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, populate_by_name=True)


class Geometry(_Section):
    """The bar: 2L = ``length`` along x, a square section of ``n_t`` particles across (2D/3D)."""

    dimension: Literal[1, 2, 3] = Field(1, description="1, 2 or 3 spatial dimensions (FE is 1D)")
    n_x: int = Field(201, ge=3, le=50_000_000, description="particles or elements along the free bar [-L, L]")
    n_t: int = Field(1, ge=1, le=1000, description="particles through the thickness (2D/3D); 1 in 1D")
    length: float = Field(200.0, gt=0, description="length 2L of the free bar [mm]")
    driven_thickness: float = Field(
        2.0, gt=0, le=20,
        description="thickness of each driven end layer, in units of h [h] (SPH); at least 2 by default",
    )
    symmetry_planes: Literal["all", "lower", "none"] = Field(
        "all", description="SPH 2D/3D: mirror planes on all long faces, on y=-a (and z=-a) only, or none"
    )
    lateral_motion: Literal["restricted", "free"] = Field(
        "restricted", description="SPH 2D/3D: restrict lateral motion (uniaxial strain, the paper's) or not"
    )


class Material(_Section):
    """Table 4-1 of the paper (Vignjevic et al. 2014).

    ``equivalent_strain``, ``mises_k``, ``max_damage`` and ``nonlocal_visibility`` came later: at their defaults
    they are left out of the dumped section
    (:meth:`_leave_out_new_keys_at_defaults`), so the stored config, its TOML and its hash stay what they were
    before them."""

    model: Literal["elastic", "damage-linear", "damage-exponential"] = Field(
        "damage-linear", description="constitutive model: elastic, damage-linear (eq. 4-2: linear softening to zero "
        "stress at eps_f) or damage-exponential (omega = 1 - (eps_i/kappa) exp(-(kappa - eps_i)/(eps_f - eps_i)), "
        "Peerlings et al. 1996)")
    density: float = Field(1.55e-9, gt=0, description="density rho [tonne/mm^3]")
    young: float = Field(70800.0, gt=0, description="Young's modulus E [MPa]")
    poisson: float = Field(0.125, gt=-1, lt=0.5, description="Poisson's ratio nu")
    eps_i: float = Field(0.022, gt=0, description="damage initiation strain (peak stress) [-]")
    eps_f: float = Field(0.060, gt=0, description="critical failure strain [-]: damage-linear, the strain of zero "
                         "stress; damage-exponential, the slope: the tangent at the peak, -M eps_i/(eps_f - eps_i), "
                         "reaches zero at eps_f, the stress itself never does")
    compression_damage: bool = Field(
        False, description="true: the paper's literal law, (1 - omega) also in compression; false: tension only"
    )
    equivalent_strain: Literal["rankine", "mazars", "mises"] = Field(
        "rankine", description="the strain that drives damage: rankine, the largest principal strain (the "
        "paper's); mazars, sqrt of the sum of the squared positive principal strains (Mazars 1984); mises, de "
        "Vree's modified von Mises strain with k = material.mises_k (de Vree et al. 1995)")
    max_damage: float = Field(1.0, gt=0, le=1, description="the largest damage omega a point reaches: 1, the law's "
                              "own (default), or below, a residual stiffness (1 - max_damage) C that keeps a broken "
                              "band's nodes attached; at 0.99 or below, the measures of full damage (omega > 0.99: "
                              "width_full, the damaged area's second level) read nothing [-]")
    mises_k: float = Field(10.0, gt=0, description="the ratio k of compressive to tensile strength of the mises "
                           "equivalent strain (read only with equivalent_strain = 'mises') [-]")
    nonlocal_length: float | None = Field(
        None, gt=0, description="characteristic length l of nonlocal damage [mm]: the standard deviation of the "
        "weight (used with solver.regularisation = 'nonlocal')")
    nonlocal_weight: Literal["gauss", "bell"] = Field(
        "gauss", description="nonlocal weight: gauss exp(-r^2/2l^2) (eq. 3-2), or bell (1 - r^2/R^2)^2, R = sqrt(7) l "
        "(the same variance)")
    nonlocal_truncation: float = Field(
        3.0, gt=0, le=10, description="the gauss weight is kept for r <= this many l [l] (cut-off inclusive)")
    nonlocal_visibility: bool = Field(
        False, description="true: a pair of points whose segment crosses the body's boundary (across a notch, "
        "around a re-entrant corner) has no nonlocal weight (the visibility criterion; FE of a 2D body only); "
        "false: every pair within the support counts")

    @model_serializer(mode="wrap")
    def _leave_out_new_keys_at_defaults(self, handler):
        # keys added after configs were hashed and stored: out of the dump while at their defaults, so that every
        # earlier config keeps its stored form and its hash (reading it back gives the defaults again)
        d = handler(self)
        for k in MATERIAL_LATER_KEYS:
            if k in d and d[k] == type(self).model_fields[k].default:
                d.pop(k)
        return d


MATERIAL_LATER_KEYS = ("equivalent_strain", "mises_k", "max_damage", "nonlocal_visibility")
"""[material] keys left out of its dump (stored config, TOML, hash) while at their defaults."""


class Load(_Section):
    velocity: float = Field(1.0e5, gt=0, description="speed v at which each end is pulled outward [mm/s]")
    ramp_time: float = Field(0.0, ge=0, le=1, description="linear ramp of the end velocity [L/c_e] (0: a step)")


class Output(_Section):
    times: list[float] = Field([0.5, 1.0, 1.5, 2.0], description="profile output times [L/c_e]")
    report_time: float = Field(1.5, ge=0, description="time of profile.csv and the summary [L/c_e]")
    end_time: float = Field(2.0, gt=0, le=1000, description="end of the run [L/c_e]")
    history_stride: int = Field(1, ge=1, description="record the history every this many steps")
    vtk: bool | None = Field(None, description="write particles.vtkhdf for ParaView (default: on in 2D/3D)")
    checkpoint_steps: int = Field(0, ge=0, description="write checkpoint.h5 (the state and the observers' data, "
                                  "for --resume) every this many steps; 0 = off")
    checkpoint_seconds: float = Field(60.0, ge=0, description="write checkpoint.h5 every this many seconds of wall "
                                      "time [s]; 0 = off (the default 60 leaves runs under a minute without one)")
    time_unit: Literal["L/c_e", "s"] | None = Field(None, description="the unit of times, end_time and "
                                                     "report_time: L/c_e (the bar's default) or s (a body's "
                                                     "default; a body has no L)")
    snapshot_stride: int = Field(0, ge=0, le=1_000_000_000, description="also write every particle to "
                                 "particles.vtkhdf every this many steps [steps] (2D/3D SPH with output.vtk), "
                                 "streamed as the run goes, for ParaView animations; 0 = off (the output times "
                                 "only); a run with a stride is not continued by --resume")


class Body(_Section):
    """``[body]``: what is discretised. ``kind = "bar"`` (the default) is the bar of ``[geometry]`` pulled by
    ``[load]``; ``"mesh"`` a mesh file (``file``) and ``"shape"`` a gmsh shape (``shape`` and ``parameters``), whose
    loads are ``[[bc]]`` tables and whose measurements are ``[[probe]]`` tables (docs/bodies.md)."""

    kind: Literal["bar", "mesh", "shape"] = Field("bar", description="the bar of [geometry] and [load], a mesh "
                                                   "file, or a gmsh shape")
    file: str | None = Field(None, description="kind 'mesh': a mesh file meshio reads (gmsh .msh, .vtu, .xdmf, "
                             "...; physical groups become named regions); relative to the config file's folder")
    file_sha256: str | None = Field(None, description="kind 'mesh': the SHA-256 of body.file, filled in when a "
                                    "config file is read, so that the config hash covers the mesh itself (a run of "
                                    "a changed file is another run); a body read with another digest is refused")
    shape: str | None = Field(None, description="kind 'shape': rectangle, notched_rectangle, plate_with_hole, "
                              "l_panel (2D), box, notched_block (3D) (tlsph.body.shapes)")
    parameters: dict[str, float | bool] = Field(
        default_factory=dict, description="kind 'shape': the shape's parameters [mm] and switches, e.g. {width = "
        "200, length = 600, diameter = 20, size = 5, quarter = true}")
    dimension: Literal[2, 3] | None = Field(None, description="kind 'mesh': the body's dimension (default: the "
                                            "highest of the file's cells)")
    dp: float | None = Field(None, gt=0, description="SPH particle spacing of the lattice clipped to the body "
                             "[mm] (body.particles = 'lattice')")
    particles: Literal["lattice", "cells"] = Field("lattice", description="SPH particles: a lattice of spacing dp "
                                                   "clipped to the body, or one per cell (centroid, V = cell area "
                                                   "or volume)")
    plane: Literal["strain", "stress"] | None = Field(None, description="2D: plane strain (eps_zz = 0) or plane "
                                                      "stress (sigma_zz = 0); default strain")
    thickness: float | None = Field(None, gt=0, description="2D: out-of-plane thickness t [mm]; forces and "
                                    "energies of the body are totals over it (default 1)")
    symmetry: list[str] = Field(default_factory=list, description="symmetry planes 'x = c', 'y = c' or 'z = c' "
                                "[mm]: the body is one side, its mirror image the other")
    elastic_regions: list[str] = Field(default_factory=list, description="cell regions whose material does not "
                                       "damage (FE: their cells, SPH: the particles inside them): e.g. the L "
                                       "panel's 'pad' under its load strip, which the published models keep "
                                       "elastic")

    @model_serializer(mode="wrap")
    def _leave_out_new_keys_at_defaults(self, handler):
        # as Material's: keys added after body configs were hashed and stored stay out while at their defaults
        d = handler(self)
        for k in BODY_LATER_KEYS:
            if k in d and d[k] == type(self).model_fields[k].get_default(call_default_factory=True):
                d.pop(k)
        return d


BODY_LATER_KEYS = ("elastic_regions",)
"""[body] keys left out of its dump (stored config, TOML, hash) while at their defaults."""


BC_COMPONENTS = ("x", "y", "z")


class BC(_Section):
    """A ``[[bc]]`` table: a prescribed motion of a region's components (docs/bodies.md)."""

    region: str = Field(description="a named region of the body (a physical group)")
    components: list[Literal["x", "y", "z"]] = Field(description="the prescribed components, e.g. ['y']")
    fixed: bool = Field(False, description="hold the components at zero displacement")
    velocity: float | None = Field(None, description="prescribed velocity [mm/s], times the history")
    displacement: float | None = Field(None, description="prescribed displacement [mm], times the history")
    history: Literal["step", "smooth", "table"] = Field(
        "smooth", description="step: the value from t = 0; smooth: f(t) = t/T - sin(2 pi t/T)/(2 pi) up to T = "
        "duration, 1 after; table: f from (t [s], f) pairs, linear between, held after the last")
    duration: float | None = Field(None, gt=0, description="T of the smooth history [s]")
    table: list[list[float]] | None = Field(None, description="history = 'table': [[t, f], ...] with t [s] "
                                            "increasing from 0")
    layer: Literal["outside", "inside"] | None = Field(
        None, description="an edge region of an SPH body: a layer of particles 2h thick added outside the body "
        "along it (the default with lattice particles), or the body's own particles within 2h of it (the default "
        "with cell particles)")


LINE_FIELDS = ("omega", "ux", "uy", "uz", "exx", "eyy", "exy", "sxx", "syy", "szz", "sxy", "mises")


class Probe(_Section):
    """A ``[[probe]]`` table: a measurement recorded at the history stride (docs/bodies.md)."""

    name: str = Field(description="the probe's name: result.h5 /probes/<name>")
    kind: Literal["reaction", "displacement", "point", "load_curve", "line", "damaged_area", "band_width"] = Field(
        description="reaction: the force of a region's prescribed DOFs on the body [N]; displacement: a region's "
        "mean displacement [mm]; point: the displacement of the particle nearest a point [mm]; load_curve: a "
        "reaction component against a displacement component; line: a field along a segment at the output "
        "times; damaged_area: the area (3D: volume) where omega exceeds 0.5 and 0.99 [mm^2]; band_width: the "
        "widths of a damage band the segment crosses, at the output times [mm]")
    region: str | None = Field(None, description="reaction, displacement: the region")
    point: list[float] | None = Field(None, description="point: its reference position [mm]")
    force: str | None = Field(None, description="load_curve: the name of a reaction probe")
    displacement: str | None = Field(None, description="load_curve: the name of a displacement or point probe")
    component: Literal["x", "y", "z"] = Field("y", description="load_curve: the component of both")
    start: list[float] | None = Field(None, description="line, band_width: the segment's first end [mm]")
    end: list[float] | None = Field(None, description="line, band_width: the segment's other end [mm]")
    points: int = Field(50, ge=2, le=100_000, description="line, band_width: sample points along the segment, "
                        "ends included")
    field: Literal[LINE_FIELDS] = Field("omega", description="line: the field sampled (the particle nearest each "
                                        "sample point): omega, ux, uy, uz, exx, eyy, exy, sxx, syy, szz, sxy, mises")


class SPHSolver(_Section):
    """``[solver]`` with ``method = "sph"``: Total-Lagrangian SPH."""

    method: Literal["sph"] = Field("sph", description="Total-Lagrangian SPH or explicit FE")
    cfl: float = Field(0.8, gt=0, le=1, description="fraction of the stable step (default sph 0.8, fe 0.9)")
    h: float | None = Field(None, gt=0, description="smoothing length [mm] (SPH; give h or lambda, not both)")
    lambda_: float | None = Field(None, alias="lambda", gt=0, description="h / dp (SPH)")
    kernel: Literal["cubic", "wendland"] = Field("cubic", description="SPH kernel, support radius 2h")
    regularisation: Literal["none", "nonlocal"] = Field(
        "none", description="explicit regularisation: none (SPH regularises through its kernel; 'nonlocal' is FE only)")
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
    energy_tolerance: float = Field(
        0.05, gt=0, le=10, description="stop the run as failed when |energy balance error| exceeds this fraction of "
        "max(external work so far, a floor); not part of the config hash (it changes no result of a run it lets "
        "finish)")


class FESolver(_Section):
    """``[solver]`` with ``method = "fe"``: explicit FE, two-node elements of the bar (1D), triangles and
    quadrilaterals of a 2D body, tetrahedra and hexahedra of a 3D body (:mod:`tlsph.fe.bodies`).

    ``hourglass`` came later: at its default it is left out of the dumped section, so every earlier FE config keeps
    its stored form and hash."""

    method: Literal["fe"] = Field("fe", description="Total-Lagrangian SPH or explicit FE")
    cfl: float = Field(0.9, gt=0, le=1, description="fraction of the stable step (default sph 0.8, fe 0.9)")
    regularisation: Literal["none", "nonlocal"] = Field(
        "none", description="none: local damage; nonlocal: damage driven by the nonlocal equivalent strain "
        "(Pijaudier-Cabot & Bazant 1987) of length material.nonlocal_length")
    bulk_viscosity: bool = Field(True, description="DYNA3D-type bulk viscosity (FE)")
    bulk_q1: float = Field(1.5, ge=0, le=10, description="quadratic bulk viscosity coefficient (FE)")
    bulk_q2: float = Field(0.06, ge=0, le=10, description="linear bulk viscosity coefficient (FE)")
    bulk_viscosity_in_tension: bool = Field(False, description="apply bulk viscosity in tension too (FE)")
    hourglass: float = Field(0.1, ge=0, le=10, description="Flanagan-Belytschko stiffness hourglass coefficient "
                             "alpha of one-point quad4 elements (k = alpha M A B:B / 2; tlsph.fe.assembly); unused "
                             "by the bar's line2 and by triangles [-]")
    energy_tolerance: float = Field(
        0.05, gt=0, le=10, description="stop the run as failed when |energy balance error| exceeds this fraction of "
        "max(external work so far, a floor); not part of the config hash (it changes no result of a run it lets "
        "finish)")

    @model_serializer(mode="wrap")
    def _leave_out_new_keys_at_defaults(self, handler):
        # as Material's: a key added after FE configs were hashed and stored stays out while at its default
        d = handler(self)
        for k in FE_LATER_KEYS:
            if k in d and d[k] == type(self).model_fields[k].default:
                d.pop(k)
        return d


FE_LATER_KEYS = ("hourglass",)
"""[solver] keys of method fe left out of its dump (stored config, TOML, hash) while at their defaults."""


SOLVERS: dict[str, type[_Section]] = {"sph": SPHSolver, "fe": FESolver}
DEFAULT_CFL: dict[str, float] = {m: cls.model_fields["cfl"].default for m, cls in SOLVERS.items()}


def solver_method(value: Any) -> Any:
    """The discriminator of ``[solver]``: its ``method`` (``"sph"`` when absent), of a table or a solver model.

    A value that is not a table is sent to :class:`SPHSolver`, whose error (``must be a valid dictionary``) is
    the one to report; a method that is not a string is returned as is and refused as an unknown tag.
    """
    if isinstance(value, dict):
        m = value.get("method", DEFAULT_METHOD)
        return m if isinstance(m, str) else repr(m)
    return getattr(value, "method", DEFAULT_METHOD)


Solver = Annotated[
    Union[Annotated[SPHSolver, Tag("sph")], Annotated[FESolver, Tag("fe")]],
    Discriminator(solver_method),
]


def accepted_keys(model: type[BaseModel]) -> list[str]:
    """The keys a section accepts, as written in TOML (``lambda``, not ``lambda_``)."""
    return [f.alias or n for n, f in model.model_fields.items()]


class Config(BaseModel):
    """A complete, validated run description. Build with :func:`load_config` or :func:`make_config`."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    case: str | None = None
    description: str = ""
    geometry: Geometry = Field(default_factory=Geometry)
    material: Material = Field(default_factory=Material)
    load: Load = Field(default_factory=Load)
    solver: Solver = Field(default_factory=SPHSolver)
    output: Output = Field(default_factory=Output)
    body: Body = Field(default_factory=Body)
    bc: list[BC] = Field(default_factory=list)
    probe: list[Probe] = Field(default_factory=list)

    @field_validator("case")
    @classmethod
    def _case_is_identifier(cls, v: str | None) -> str | None:
        # the case names the run folder runs/<case>: no separators, no leading dot, nothing that leaves runs/
        if v is not None and not (len(v) <= CASE_MAX_LEN and CASE_PATTERN.fullmatch(v)):
            raise ValueError(CASE_RULE)
        return v

    @model_validator(mode="after")
    def _resolve(self) -> "Config":
        # Defaults that depend on other keys are filled in here, so the stored config is complete.
        if self.geometry.dimension == 1 or self.solver.method == "fe":
            self.geometry.n_t = 1
        if self.output.vtk is None:
            self.output.vtk = self.is_bar is False or self.geometry.dimension > 1
        if self.output.time_unit is None:
            self.output.time_unit = "L/c_e" if self.is_bar else "s"
        return self

    @property
    def is_bar(self) -> bool:
        """Whether the config describes the bar of [geometry] and [load] (``body.kind = "bar"``)."""
        return self.body.kind == "bar"

    @property
    def problem_kind(self) -> str:
        """The kind of problem the runner's registry knows it by (``tlsph.driver.runner.KINDS``): ``"bar"``, or
        ``"body"`` for a shape or a mesh file."""
        return "bar" if self.is_bar else "body"

    # -- serialisation -----------------------------------------------------------------------------------
    def as_dict(self) -> dict[str, Any]:
        """The resolved config as nested plain data, keys as written in TOML (``lambda``, not ``lambda_``).

        A bar's config leaves out what bodies added while it is at its default (``[body]``, empty ``[[bc]]`` and
        ``[[probe]]``, ``output.time_unit = "L/c_e"``): the stored config, its TOML and its hash stay what they
        were before bodies, so every folder and checkpoint of a bar is still reused and resumed."""
        d = self.model_dump(by_alias=True)
        if self.body.kind == "bar":
            if d["body"] == _DEFAULT_BODY:
                d.pop("body")
            for k in TABLE_LISTS:
                if not d[k]:
                    d.pop(k)
            if d["output"]["time_unit"] == "L/c_e":
                d["output"].pop("time_unit")
        return d

    def physics_dict(self) -> dict[str, Any]:
        """What changes results: :meth:`as_dict` without ``case``, ``description``, the ``output`` section and
        ``solver.energy_tolerance`` (:data:`NOT_HASHED`). A bar's config leaves out ``[body]``, ``[[bc]]`` and
        ``[[probe]]`` while they are at their defaults (so every config of tlsph before bodies keeps its hash);
        a body's leaves out ``[geometry]`` and ``[load]``, which only the bar reads."""
        d = self.as_dict()
        for k in ("case", "description", "output"):
            d.pop(k, None)
        for sec, k in NOT_HASHED:
            d[sec].pop(k, None)
        if not self.is_bar:
            d.pop("geometry")
            d.pop("load")
        return d

    def to_toml(self) -> str:
        d = self.as_dict()
        for sec in SECTIONS:
            if sec in d:
                d[sec] = {k: v for k, v in d[sec].items() if v is not None}
        for k in TABLE_LISTS:
            if k in d:
                d[k] = [{a: v for a, v in t.items() if v is not None} for t in d[k]]
        if not self.is_bar:  # what only the bar reads stays out of a body's TOML (its defaults come back on reading)
            d.pop("geometry")
            d.pop("load")
        d = {k: v for k, v in d.items() if v is not None and v != "" and v != []}
        return tomli_w.dumps(d)

    @property
    def hash(self) -> str:
        """SHA-256 (first 16 hex digits) of :meth:`physics_dict`: case name, description and output do not enter."""
        s = json.dumps(self.physics_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(s.encode()).hexdigest()[:16]


_DEFAULT_BODY = Body().model_dump(by_alias=True)

SECTION_MODELS: dict[str, type[_Section]] = {
    "geometry": Geometry, "material": Material, "load": Load, "output": Output, "body": Body,
}
"""The models of the sections with one model; ``solver`` has one per method (:data:`SOLVERS`)."""
