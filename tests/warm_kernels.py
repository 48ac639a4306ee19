"""Compile the numba kernels the fast suite meets (or load them from numba's cache), one process per group.

``make test`` runs the fast suite on two pytest-xdist workers. On a fresh clone numba's on-disk cache is empty, and
each worker compiled every kernel its first tests met: the same kernels twice, the two compilations of the 3D SPH
step at once on the two cores (about 25 s each). tests/conftest.py runs this script before the workers start, its
groups in parallel processes (SPH in one, FE in the other), so each kernel compiles once and every worker loads it
from the cache. Each entry is a tiny copy of a case that calls every kernel of its run (3 steps, with damage where
the case has it). Run alone: ``.venv/bin/python tests/warm_kernels.py sph`` (or ``fe``), or with no argument all
groups in this process."""

from __future__ import annotations

import sys
import time

from tlsph.bench import timing
from tlsph.plan import cases

_SPH_BODY = {"body.dp": 20.0, "body.parameters": {"size": 40.0}}
_FE_L = {"body.parameters": {"size": 50.0, "quads": True}}
_FE_L_TRI = {"body.parameters": {"size": 50.0, "quads": False}}
_NONLOCAL_1D = {"solver.regularisation": "nonlocal", "material.nonlocal_length": 2.5}
_BAR3D = dict(cases.get("bar3d-fe-hex8").data["body"]["parameters"])
_COARSE3D = {"nx": 21.0, "ny": 3.0, "nz": 3.0}

GROUPS: dict[str, list[tuple[str, dict]]] = {
    "sph": [
        ("sph-1d-201", {"geometry.n_x": 11}),
        ("sph-1d-201", {"geometry.n_x": 11, "material.model": "elastic"}),
        ("sph-2d-101", {"geometry.n_x": 11, "geometry.n_t": 3}),
        ("sph-3d-101", {"geometry.n_x": 11, "geometry.n_t": 3}),
        ("sph-3d-101", {"geometry.n_x": 11, "geometry.n_t": 3, "material.model": "elastic"}),
        ("lpanel-sph-elastic", _SPH_BODY),
    ],
    "fe": [
        ("fe-201", {"geometry.n_x": 10}),
        ("fe-201", {"geometry.n_x": 10, "material.model": "elastic"}),
        ("fe-201", {"geometry.n_x": 21, **_NONLOCAL_1D}),
        ("lpanel-fe-elastic", _FE_L),
        ("lpanel-fe-elastic", _FE_L_TRI),
        ("lpanel-fe-elastic", {**_FE_L, "solver.regularisation": "nonlocal", "material.model": "damage-linear",
                               "material.nonlocal_length": 20.0}),
        ("bar3d-fe-hex8", {"body.parameters": {**_BAR3D, "hexes": True, **_COARSE3D}}),
        ("bar3d-fe-hex8", {"body.parameters": {**_BAR3D, "hexes": False, **_COARSE3D}}),
    ],
}


def warm(group: str) -> float:
    """Run the group's tiny configs; the wall time [s]."""
    t0 = time.perf_counter()
    for spec, overrides in GROUPS[group]:
        timing.warm_up_config(spec, overrides)
    return time.perf_counter() - t0


if __name__ == "__main__":
    for g in sys.argv[1:] or list(GROUPS):
        print(f"{g}: {warm(g):.1f} s", flush=True)
