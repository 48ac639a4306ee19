"""The Total-Lagrangian SPH model of a body (a mesh file or a gmsh shape), as a
:class:`tlsph.time.integrate.Model`: the bar's equations (:class:`tlsph.sph.solver.SPHModel`) on any particle set,
with boundary conditions as data and symmetry planes on any axis.

Set-up, from a :class:`tlsph.problem.bodies.BodyParams`:

1. the particles: a lattice of spacing dp clipped to the body, or one per cell (:mod:`tlsph.body.particles`);
2. for each ``[[bc]]`` on an edge region (a 3D body's face region) with ``layer = "outside"``: a layer of
   particles 2h thick added outside the body along it (the lattice continued), which moves as prescribed; with
   ``layer = "inside"`` the body's own particles within 2h of the edge or face; a cell or node region selects the
   body's particles it holds;
3. the neighbour list with the images across the body's symmetry planes;
4. the prescribed DOFs: each condition's components of its particles, as a group of the integrator's
   :class:`~tlsph.time.integrate.Boundary` with its time function. Two conditions that prescribe one DOF
   differently are refused, naming both; a condition that selects no particle is refused, naming its region.

2D bodies are per unit thickness inside the kernels (volumes are areas): the History multiplies energies, the
probes forces, by the thickness (``section`` = 1/t, the bar's division by its section turned into that
product). Plane stress sets F_zz from sigma_zz = 0 (:func:`tlsph.physics.materials.plane_stress_strain`); plane strain
keeps F_zz = 1, as the bar's 2D runs do. Units: mm, tonne, s, N, MPa, mJ.
"""

from __future__ import annotations

import numpy as np

from tlsph import log
from tlsph.body import particles as bp
from tlsph.errors import InputError
from tlsph.physics import damage
from tlsph.physics.materials import MaterialParams
from tlsph.problem.bodies import BodyParams, Condition, check_reaction_probes, prescribe
from tlsph.problem.params import SPHParams
from tlsph.sph.neighbours import build
from tlsph.sph.solver import SPHModel
from tlsph.time.integrate import Boundary

LAYER_DEPTH = 2.0
"""Depth of a boundary layer [h]: at least one kernel support (2h), as the bar's driven layers."""


class SPHBodyModel(SPHModel):
    """Fixed data and operators of one SPH run of a body (see the module docstring)."""

    def __init__(self, params: BodyParams, material: MaterialParams, solver: SPHParams):
        self.params, self.material, self.solver = params, material, solver
        body = params.body
        h = solver.h
        closure = damage.closure_warning(material.law_params)
        if closure:
            log.notice(f"WARNING: {closure}")
        parts = (bp.lattice_particles(body, params.dp) if params.particles == "lattice"
                 else bp.cell_particles(body))
        if parts.n == 0:
            raise InputError("body.dp", params.dp, "leaves no particle inside the body: give a spacing smaller "
                             "than the body")
        depth = LAYER_DEPTH * h
        def outside(c: Condition) -> bool:  # a layer added outside an edge (on a lattice)
            return c.region in body.facet_sets and c.layer == "outside" and parts.lattice

        # layers first (they add particles), then the particle index sets of every condition
        layer_kind: dict[str, int] = {}  # an edge's layer, shared by every condition on that edge
        for c in params.conditions:
            if outside(c) and c.region not in layer_kind:
                X = bp.layer_particles(body, parts, c.region, depth, taken=parts.X[parts.kind != bp.BODY])
                layer_kind[c.region] = 1 + c.index
                parts = parts.with_layer(X, 1 + c.index)
        self.lat = parts
        selected: list[np.ndarray] = []
        for c in params.conditions:
            if outside(c):
                idx = np.flatnonzero(parts.kind == layer_kind[c.region])
            elif c.region in body.facet_sets:
                idx = bp.inside_layer(body, parts, c.region, depth)
            else:
                idx = bp.region_particles(body, parts, c.region)
            if len(idx) == 0:
                raise InputError(f"bc.{c.index}.region", c.region, "selects no particle: refine body.dp, or name "
                                 "a region with particles near it (a layer outside an edge that lies on a symmetry "
                                 "plane has no room: the mirror is there; use layer = 'inside' or leave the edge "
                                 "to the plane)")
            selected.append(idx)
        n = self.n = parts.n
        self.V = np.asarray(parts.V, float)
        self.mass = material.density * self.V
        planes = tuple(body.symmetry) if body.symmetry else "none"
        self.nb = build(parts, h, solver.kernel, volume=self.V, planes=planes)
        self.pairs = self.nb.pairs
        self.section = 1.0 / params.scale
        self.dp, self.h = parts.dp, h
        self.c_e = material.c_e
        free = np.ones((n, 3))
        free[:, body.dim:] = 0.0  # the unused dimensions hold still (2D: no z motion)
        self.groups = prescribe(params.conditions, selected, free, "particle")
        self.free = free
        self.v_dir = np.zeros((n, 3))
        self.region_index = {c.region: idx for c, idx in zip(params.conditions, selected)}
        self.axis_idx = np.zeros(0, np.int64)
        self.n_axis = 0
        self._operators(material, solver, plane_stress=params.plane == "stress")
        self.hold_elastic(params.elastic_regions)
        check_reaction_probes(params.probes, self.free, self.particles_of, body.dim)

    def hold_elastic(self, regions: tuple[str, ...]) -> None:
        """The body's particles in the cell regions ``regions`` (``body.elastic_regions``) never damage: their
        drive, the local equivalent strain (:func:`tlsph.physics.strains.equivalent_strain_field`, bit for bit the
        one the law computes itself), is held at 0, so kappa and omega stay 0, as FE's cells there."""
        held = np.zeros(self.n, bool)
        for r in regions:
            held[bp.region_particles(self.params.body, self.lat, r)] = True
        if held.any():
            self._held, self._e_eq = held, np.zeros(self.n)

    def boundary(self, ramp_time: float = 0.0) -> Boundary:
        """The conditions' groups, each with its time function (``ramp_time``, the bar's, is not used)."""
        return Boundary(self.free, self.v_dir, 0.0, self.groups)

    def particles_of(self, region: str) -> np.ndarray:
        """The particles a region names: a condition's (its layer, or the body's particles it selects), else the
        body's particles in it (:func:`tlsph.body.particles.region_particles`)."""
        if region in self.region_index:
            return self.region_index[region]
        return bp.region_particles(self.params.body, self.lat, region)

    # -- what the probes read (tlsph.problem.observers.Probes): FE's nodes and cells are SPH's particles here --------
    @property
    def node_X(self) -> np.ndarray:
        """Reference positions of the points that carry u (every particle, layers included)."""
        return self.lat.X

    @property
    def material_X(self) -> np.ndarray:
        """Reference positions of the material points (every particle)."""
        return self.lat.X

    @property
    def material_points(self) -> np.ndarray:
        """Indices of the body's own particles (not its layers)."""
        return np.flatnonzero(self.lat.kind == bp.BODY)

    def material_u(self, u: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """The displacement of particles ``idx``."""
        return u[idx]

    def axis(self, ms: dict, u, v, x) -> None:
        """A body has no axis profile (its line and point probes measure it)."""
        return None

    @property
    def counts(self) -> dict[str, int]:
        kind = self.lat.kind
        return {"n_free": int(np.sum(kind == bp.BODY)), "n_driven": int(np.sum(kind != bp.BODY)),
                "n_ghost": self.nb.n_ghost, "n_pairs": self.nb.n_pairs}
