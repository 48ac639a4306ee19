"""Run configuration: TOML sections validated with pydantic, ``--set`` overrides, hashing, derived quantities.

A run is described by five sections, ``geometry``, ``material``, ``load``, ``solver`` and ``output``. Every key has
a default (the paper's Table 4-1 material, the bar of Section 4.2); ``tlsph show CASE`` prints the resolved
config. ``[solver]`` depends on ``solver.method``: :class:`SPHSolver` (``"sph"``, the default) or
:class:`FESolver` (``"fe"``), each with its own keys. Units are consistent throughout: mm, tonne, s, N, MPa, mJ.
Times in ``output`` are in units of L/c_e, where L is the half length of the bar and c_e = sqrt(M/rho) the P-wave
speed of uniaxial strain.

Hashes changed with tlsph 0.2.0: :attr:`Config.hash` covers what changes results, no longer the ``output``
section nor the keys of the other solver method.

A TOML file may start from a built-in case, ``base = "sph-1d-201"``, and give only the keys it changes
(:func:`read_spec`); ``docs/config.md`` lists every key (type, default, unit, allowed values, meaning).

The modules: :mod:`~tlsph.config.schema` (the sections and :class:`Config`), :mod:`~tlsph.config.load`
(building a config from a case, a file or data, ``base``, overrides, :func:`migrate`),
:mod:`~tlsph.config.messages` (error messages and the checks between keys), :mod:`~tlsph.config.derived`
(:func:`derive`) and :mod:`~tlsph.config.reference` (the annotated TOML of ``tlsph show`` and ``docs/config.md``;
not imported here, so that ``python -m tlsph.config.reference`` runs it cleanly).
"""

from tlsph.config.derived import Derived, derive
from tlsph.config.load import (
    Source, apply_overrides, load_config, make_config, migrate, parse_value, read_spec, read_toml,
)
from tlsph.config.schema import (
    DEFAULT_CFL, METHODS, SECTIONS, SOLVERS, Config, FESolver, Geometry, Load, Material, Output, Solver, SPHSolver,
)

__all__ = [
    "Config", "Geometry", "Material", "Load", "Output", "SPHSolver", "FESolver", "Solver", "SOLVERS", "METHODS",
    "SECTIONS", "DEFAULT_CFL", "make_config", "load_config", "read_spec", "Source", "apply_overrides",
    "parse_value", "read_toml", "migrate", "derive", "Derived",
]
