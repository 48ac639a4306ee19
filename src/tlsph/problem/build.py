"""From a validated :class:`~tlsph.config.Config` to the plain frozen parameter objects the solvers take.

:func:`build` is the one place where a config becomes a problem: the bar, the material (with its damage law
object), the solver settings of the method, the load and the time schedule (in seconds). Solvers never see the
config; derived quantities come from :func:`tlsph.config.derive`, computed once here. Units: mm, tonne, s, N,
MPa, mJ.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from tlsph.config import Config, Derived, derive
from tlsph.physics import damage
from tlsph.physics.elasticity import elastic_constants
from tlsph.physics.materials import MaterialParams
from tlsph.physics.regularisation import NonlocalParams
from tlsph.physics.strains import strain_from_material
from tlsph.problem.bodies import BodyParams, body_params, estimated_counts, fe_estimates
from tlsph.problem.methods import method_of
from tlsph.problem.params import BarParams, FEParams, LoadParams, OutputParams, SPHParams
from tlsph.problem.scales import Scales, bar_scales, body_scales
from tlsph.time.integrate import Schedule

TIME_TOL = 1e-9  # output times are hit to this fraction of L/c_e


@dataclass(frozen=True)
class Problem:
    """Everything a run is made of, as plain values."""

    method: str
    bar: BarParams
    material: MaterialParams
    solver: SPHParams | FEParams
    load: LoadParams
    schedule: Schedule
    output: OutputParams
    derived: Derived
    case: str | None = None  # the config's case label (what the writers record beside the data)
    config_hash: str = ""  # the config's hash (the physics the data belong to)
    body: BodyParams | None = None  # a body's geometry, conditions and probes (None: the bar)
    scales: Scales | None = None  # the units of its data (tlsph.problem.scales): every writer takes them from here

    @property
    def t_c(self) -> float:
        """L / c_e [s], the runner's unit of time."""
        return self.derived.t_c

    @property
    def kind(self) -> str:
        """The kind of problem (``tlsph.driver.runner.KINDS``): ``"bar"`` or ``"body"``."""
        return "body" if self.body is not None else "bar"


def material_params(material) -> MaterialParams:
    """The material of a validated ``[material]`` section: elastic constants, the damage law object, the nonlocal
    length when given, the equivalent strain that drives damage (``material.equivalent_strain``, rankine when
    the section has none)."""
    lam, mu, M = elastic_constants(material.young, material.poisson)
    nl = (NonlocalParams(material.nonlocal_length, material.nonlocal_weight, material.nonlocal_truncation,
                         bool(material.nonlocal_visibility))
          if material.nonlocal_length is not None else None)
    return MaterialParams(material.density, lam, mu, M, damage.law_from_material(material),
                          bool(material.compression_damage), nl, strain_from_material(material),
                          float(material.max_damage))


def build(cfg: Config) -> Problem:
    """The problem of a validated config: the one call of :func:`tlsph.config.derive` of a run (every later step
    of the run, the writers included, takes the Problem)."""
    d = derive(cfg)
    g, s, o = cfg.geometry, cfg.solver, cfg.output
    bar = BarParams(g.length, g.n_x, g.n_t, g.dimension, d.dp, d.section, d.n_driven_layers, g.symmetry_planes,
                    g.lateral_motion)
    solver = method_of(s.method).solver_params(d, s)
    t_c = d.t_c
    unit = t_c if o.time_unit == "L/c_e" else 1.0  # seconds per unit of the output times
    # a body's times are in s: the tolerance is a fraction of the run's length, not of a second
    tol = TIME_TOL * (t_c if cfg.is_bar else o.end_time)
    schedule = Schedule(end=o.end_time * unit, outputs=tuple(float(t) * unit for t in o.times), tol=tol,
                        time_ref=(unit, o.time_unit))
    output = OutputParams(tuple(float(t) for t in o.times), float(o.report_time), int(o.history_stride),
                          bool(o.vtk), float(s.energy_tolerance), int(o.checkpoint_steps),
                          float(o.checkpoint_seconds))
    load = LoadParams(cfg.load.velocity, cfg.load.ramp_time * t_c)
    body = None
    scales = bar_scales(t_c, d.section)
    if not cfg.is_bar:
        body = body_params(cfg)
        meshed = method_of(s.method).meshed
        d = replace(d, **(fe_estimates(body, s.cfl, d.c_e) if meshed else estimated_counts(body, d.h)))
        if meshed and s.regularisation == "nonlocal":  # (the memory check counts the weights by it)
            d = replace(d, nonlocal_length=cfg.material.nonlocal_length)
        scales = body_scales(body.scale)
    return Problem(s.method, bar, material_params(cfg.material), solver, load, schedule, output, d, cfg.case,
                   cfg.hash, body, scales)
