"""Issue 34: a 3D body from gmsh in tet4, the notched block (``notched-block-fe-tet4``), against the static
solution of the same body (slow: the explicit run takes about a minute on one core, the static P2 solve 20 s).

The explicit run pulls the top face up 0.01 mm by a smooth ramp over 1 ms with the bottom face clamped; at the end
of the ramp its kinetic energy is 1e-10 of the work (measured 9.5e-11), so it is at rest, and its secant
stiffness F/U (the top face's reaction over its displacement) is the static one of its own discretisation:
against the static P1 solution of the same mesh (the same element, tlsph.fe.static) +5.7e-6, against P2 on the
same mesh +0.66 % (the constant-strain tetrahedron is stiffer; 882 766, 882 761 and 876 965 N/mm)."""

from __future__ import annotations

import pytest

from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.fe.static import Fixed, facet_nodes, solve_static
from tlsph.plan.cases import NOTCHED_BLOCK_U

pytestmark = pytest.mark.slow


def test_the_notched_tet4_block_is_stiff_as_its_static_solution():
    cfg = load_config("notched-block-fe-tet4", {"output.vtk": False})
    res, sim = runner.simulate(cfg)[:2]
    s = res.summary
    assert s["status"] == "complete" and s["element"] == "tet4" and s["energy_error"] < 1e-6
    assert s["kinetic"] < 1e-9 * s["external_work"]
    u, F = s["probe_load"]
    assert u == pytest.approx(NOTCHED_BLOCK_U, rel=1e-9)
    body = sim.model.params.body
    bottom, top = facet_nodes(body, "bottom"), facet_nodes(body, "top")
    held = [Fixed(bottom, 0), Fixed(bottom, 1), Fixed(bottom, 2), Fixed(top, 1, NOTCHED_BLOCK_U)]
    m = cfg.material
    k1, k2 = (solve_static(body, m.young, m.poisson, conditions=held, order=k).reaction(top, 1) / NOTCHED_BLOCK_U
              for k in (1, 2))
    assert F / u == pytest.approx(k1, rel=1e-4)
    assert k2 < k1 < 1.01 * k2
