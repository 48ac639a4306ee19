"""Compile the numba kernels the fast suite meets (or load them from numba's cache), one process per group.

``make test`` runs the fast suite on two pytest-xdist workers. On a fresh clone numba's on-disk cache is empty, and
each worker compiled every kernel its first tests met: the same kernels twice, the two compilations of the 3D SPH
step at once on the two cores (about 25 s each). tests/conftest.py runs this script before the workers start, its
groups in parallel processes (SPH in one, FE in the other), so each kernel compiles once and every worker loads it
from the cache. Each entry is a tiny copy of a case that calls every kernel of its run (3 steps, with damage where
the case has it; the bodies as the benchmark's own warm-ups make them, BenchCase.warm). Run alone:
``.venv/bin/python tests/warm_kernels.py sph`` (or ``fe``), or with no argument all groups in this process."""

from __future__ import annotations

import sys
import time

from tlsph.bench import suite, timing
from tlsph.config import load_config


def _bodies(method: str) -> list[tuple[str, dict]]:
    """The benchmark's body cases of ``method`` as their own warm-ups make them tiny (BenchCase.warm: the L panel
    by SPH at dp 20 mm, by FE on 50 mm cells, tri3, quad4 and nonlocal; the 3D bar in hex8 and tet4), each once."""
    out: list[tuple[str, dict]] = []
    for c in suite.BODY_SUITE + suite.SOLID_SUITE:
        entry = (c.spec, {**c.overrides, **c.warm})
        if entry not in out and load_config(*entry).solver.method == method:
            out.append(entry)
    return out


GROUPS: dict[str, list[tuple[str, dict]]] = {
    "sph": [
        ("sph-1d-201", {"geometry.n_x": 11}),
        ("sph-1d-201", {"geometry.n_x": 11, "material.model": "elastic"}),
        ("sph-1d-201", {"geometry.n_x": 11, "solver.xsph": 0.5}),  # positions apart from u: their own variants
        ("sph-2d-101", {"geometry.n_x": 11, "geometry.n_t": 3}),
        ("sph-3d-101", {"geometry.n_x": 11, "geometry.n_t": 3}),
        ("sph-3d-101", {"geometry.n_x": 11, "geometry.n_t": 3, "material.model": "elastic"}),
        *_bodies("sph"),
    ],
    "fe": [
        ("fe-201", {"geometry.n_x": 10}),
        ("fe-201", {"geometry.n_x": 10, "material.model": "elastic"}),
        ("fe-201", {"geometry.n_x": 21, "solver.regularisation": "nonlocal", "material.nonlocal_length": 2.5}),
        *_bodies("fe"),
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
