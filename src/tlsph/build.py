"""From a validated :class:`~tlsph.config.Config` to the plain frozen parameter objects the solvers take.

:func:`build` is the one place where a config becomes a problem: the bar, the material (with its damage law
object), the solver settings of the method, the load and the time schedule (in seconds). Solvers never see the
config; derived quantities come from :func:`tlsph.config.derive`, computed once here. Units: mm, tonne, s, N,
MPa, mJ.
"""

from __future__ import annotations

from dataclasses import dataclass

from tlsph.config import Config, Derived, derive
from tlsph.integrate import Schedule
from tlsph.materials import MaterialParams, params_from_config

TIME_TOL = 1e-9  # output times are hit to this fraction of L/c_e


@dataclass(frozen=True)
class BarParams:
    """The bar: 2L = ``length`` along x, ``n_x`` particles (elements) along it, ``n_t`` across [mm]."""

    length: float
    n_x: int
    n_t: int
    dimension: int
    dp: float  # particle spacing or element length
    section: float  # cross-section area the energies are divided by [mm^2] (1 in 1D)
    n_driven_layers: int  # SPH: driven particle layers at each end
    symmetry_planes: str
    lateral_motion: str


@dataclass(frozen=True)
class SPHParams:
    h: float  # smoothing length [mm]
    kernel: str
    cfl: float
    av_alpha: float
    av_beta: float
    hourglass: float
    xsph: float


@dataclass(frozen=True)
class FEParams:
    cfl: float
    regularisation: str  # none or nonlocal (the length is the material's)
    bulk_viscosity: bool
    bulk_q1: float
    bulk_q2: float
    bulk_viscosity_in_tension: bool


@dataclass(frozen=True)
class LoadParams:
    velocity: float  # each end pulled outward at this speed [mm/s]
    ramp_time: float  # linear ramp of the end velocity [s] (0: a step)


@dataclass(frozen=True)
class OutputParams:
    times_c: tuple[float, ...]  # profile output times [L/c_e]
    report_time_c: float  # [L/c_e]
    history_stride: int
    vtk: bool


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

    @property
    def t_c(self) -> float:
        """L / c_e [s], the runner's unit of time."""
        return self.derived.t_c


def build(cfg: Config) -> Problem:
    d = derive(cfg)
    g, s, o = cfg.geometry, cfg.solver, cfg.output
    bar = BarParams(g.length, g.n_x, g.n_t, g.dimension, d.dp, d.section, d.n_driven_layers, g.symmetry_planes,
                    g.lateral_motion)
    if s.method == "sph":
        solver: SPHParams | FEParams = SPHParams(d.h, s.kernel, s.cfl, s.av_alpha, s.av_beta, s.hourglass, s.xsph)
    else:
        solver = FEParams(s.cfl, s.regularisation, bool(s.bulk_viscosity), float(s.bulk_q1), float(s.bulk_q2),
                          bool(s.bulk_viscosity_in_tension))
    t_c = d.t_c
    schedule = Schedule(end=o.end_time * t_c, outputs=tuple(float(t) * t_c for t in o.times), tol=TIME_TOL * t_c,
                        time_ref=(t_c, "L/c_e"))
    output = OutputParams(tuple(float(t) for t in o.times), float(o.report_time), int(o.history_stride),
                          bool(o.vtk))
    load = LoadParams(cfg.load.velocity, cfg.load.ramp_time * t_c)
    return Problem(s.method, bar, params_from_config(cfg.material), solver, load, schedule, output, d)
