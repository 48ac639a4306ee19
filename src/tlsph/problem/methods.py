"""The registry of the discretisation methods, keyed by the config's ``solver.method``.

Each :class:`Method` says what a run of that method is made of and how it is described: its solver parameters
(built from the derived numbers and the ``[solver]`` section), its name for a point of the discretisation, whether
it has a smoothing length (h and lambda = h/dp: the summary, ``tlsph show``, docs/cases.md), particle snapshots
(particles.vtkhdf), driven end layers, stabilisation keys, and whether ``tlsph calibrate`` measures it. The
solver's model class, with its work and memory estimates, is the registry's other half, keyed the same way
(:data:`tlsph.driver.runner.KINDS`, per kind of problem), since the models sit above this layer. The modules that build, run,
describe, plot, judge or benchmark a run ask the registry instead of testing the method's name
(``tests/test_layers.py`` greps for such tests elsewhere); a third method adds one entry here, one there, and a
row to the few tables still keyed by the method (docs/architecture.md, "Methods").

Units: mm, s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from tlsph.config import Derived
from tlsph.errors import InputError
from tlsph.problem.params import FEParams, SPHParams


def _sph_params(d: Derived, s) -> SPHParams:
    return SPHParams(d.h, s.kernel, s.cfl, s.av_alpha, s.av_beta, s.hourglass, s.xsph)


def _fe_params(d: Derived, s) -> FEParams:
    return FEParams(s.cfl, s.regularisation, bool(s.bulk_viscosity), float(s.bulk_q1), float(s.bulk_q2),
                    bool(s.bulk_viscosity_in_tension), float(s.hourglass))


def _sph_text(d: Derived) -> str:
    return f"{d.n_free} free and {d.n_driven} driven particles, dp = {d.dp:.4g} mm, h = {d.h:.4g} mm"


def _fe_text(d: Derived) -> str:
    return f"{d.n_particles} nodes, dx = {d.dp:.4g} mm"


def _sph_label(dimension: int, n_x: int, d: Derived) -> str:
    return f"{dimension}D, dp = {d.dp:.3g} mm, $\\lambda$ = {d.lam:.3g}, h = {d.h:.3g} mm"


def _fe_label(dimension: int, n_x: int, d: Derived) -> str:
    return f"FE, n = {n_x}, dx = {d.dp:.3g} mm"


@dataclass(frozen=True)
class Method:
    """One discretisation method (see the module docstring)."""

    name: str  # the config's solver.method
    label: str  # as printed: "SPH", "FE"
    point: str  # a point of the discretisation, in messages ("particle", "node")
    centre: str  # the point a centre history is read at ("centre particle", "central element")
    smoothing: bool  # has a smoothing length h and lambda = h/dp
    particle_snapshots: bool  # writes particles.vtkhdf (2D/3D, output.vtk)
    driven_layers: bool  # the ends are driven layers of particles (their boundary layers show in strain profiles)
    calibratable: bool  # `tlsph calibrate` measures it against the nonlocal FE bar
    meshed: bool  # a body's points are its mesh's nodes (FE), not particles placed in it (its counts: the mesh's)
    stabilisation: tuple[str, ...]  # the [solver] keys of its stabilisation (what the benchmark records)
    solver_params: Callable[[Derived, object], SPHParams | FEParams]  # (derived numbers, [solver] section)
    text: Callable[[Derived], str]  # the discretisation in words (`tlsph run --verbose`)
    run_label: Callable[[int, int, Derived], str]  # (dimension, n_x, derived): a figure's legend entry

    def summary_extras(self, d: Derived) -> dict[str, float | None]:
        """The summary's smoothing-length keys, in the summary's order (None where the method has none)."""
        return {"h": d.h if self.smoothing else None, "lambda": d.lam if self.smoothing else None}


METHODS: dict[str, Method] = {
    "sph": Method("sph", "SPH", "particle", "centre particle", smoothing=True, particle_snapshots=True,
                  driven_layers=True, calibratable=True, meshed=False, stabilisation=("av_alpha", "av_beta", "hourglass"),
                  solver_params=_sph_params, text=_sph_text, run_label=_sph_label),
    "fe": Method("fe", "FE", "node", "central element", smoothing=False, particle_snapshots=False,
                 driven_layers=False, calibratable=False, meshed=True, stabilisation=(), solver_params=_fe_params, text=_fe_text,
                 run_label=_fe_label),
}


def method_of(name: str) -> Method:
    """The registry's entry of ``solver.method`` = ``name``."""
    try:
        return METHODS[name]
    except KeyError:
        raise InputError("solver.method", name, f"must be one of {', '.join(METHODS)}") from None
