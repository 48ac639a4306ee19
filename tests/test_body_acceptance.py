"""Issue 30 acceptance, elastic bodies against their static references (slow: SPH runs of a minute or two).

- The L panel (Winkler): the strip's secant stiffness F/u at the end of the smooth ramp (kinetic energy far below
  1 % of the external work) at dp = 10 and 5 mm, against the static FE's (P2 on a graded gmsh mesh, 0.05 % from
  its limit 60 170 N/mm): the error falls with dp, and the plane strain / plane stress ratio is the FE's to 0.5 %.
  The case's own spacings (5 and 2.5 mm) are the closing note's: 3.15 % and 1.46 % below the FE.
- The plate with a hole at a/dp = 2.5 and 5 (the case's 5 and 10 are the note's): sigma_yy along the ligament for
  r >= a + 2h against Kirsch's solution with Heywood's finite-width correction and against the static FE at the
  same points, the error falling with dp; the hole-edge value extrapolated from the profile falling towards
  K_t,gross = 3.03.
"""

from __future__ import annotations

import pytest

from body_checks import lpanel_fe, lpanel_sph, plate_fe, plate_profile
from tlsph.config import load_config
from tlsph.driver import runner

pytestmark = pytest.mark.slow


def _lpanel(dp: float, plane: str = "stress"):
    cfg = load_config("lpanel-sph-elastic", {"body.dp": dp, "body.parameters": {"size": 2 * dp},
                                             "body.plane": plane})
    return lpanel_sph(runner.simulate(cfg)[0])


def test_the_l_panel_stiffness_converges_to_the_static_fe():
    fe = lpanel_fe("stress")
    coarse, fine = _lpanel(10.0), _lpanel(5.0)
    errs = [abs(r["stiffness"] / fe - 1) for r in (coarse, fine)]
    assert errs[1] < errs[0]
    assert errs[1] < 0.035  # measured 3.15 % at dp = 5 (1.46 % at the fine case's 2.5)
    for r in (coarse, fine):
        assert r["kinetic_fraction"] < 0.01
    ratio = _lpanel(10.0, "strain")["stiffness"] / coarse["stiffness"]
    assert ratio == pytest.approx(lpanel_fe("strain") / fe, rel=0.005)


def _plate(dp: float):
    cfg = load_config("plate-hole-sph-elastic", {"body.dp": dp})  # (the mesh the lattice is clipped to: 4 mm)
    res = runner.simulate(cfg)[0]
    return plate_profile(res, plate_fe(res))


def test_the_plate_with_a_hole_approaches_kirsch_and_the_fe():
    coarse, fine = _plate(4.0), _plate(2.0)
    assert fine["kirsch_err"] < coarse["kirsch_err"] and fine["fe_err"] < coarse["fe_err"]
    assert fine["kirsch_err"] < 0.05 and fine["fe_err"] < 0.05  # measured 3.5 % and 3.3 % at a/dp = 5
    assert fine["edge_err"] < coarse["edge_err"]
    # the far field: the end reaction over (W/2) t against the FE's, within 1 %
    assert fine["S"] == pytest.approx(fine["S_fe"], rel=0.01)
