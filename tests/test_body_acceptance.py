"""Issue 30 acceptance, elastic bodies against their static references (slow: SPH runs of a minute or two).

- The L panel (Winkler): the strip's secant stiffness F/u at the end of the smooth ramp (kinetic energy far below
  1 % of the external work) at dp = 10 and 5 mm, against the static FE's (P2 on a graded gmsh mesh, 0.05 % from
  its limit 60 170 N/mm): the error falls with dp, and the plane strain / plane stress ratio is the FE's to 0.5 %.
  The case's own spacings (5 and 2.5 mm) are the closing note's: 3.15 % and 1.46 % below the FE.
- The plate with a hole at a/dp = 5 and 10: sigma_yy along the ligament for r >= a + 2h against Kirsch's solution
  with Heywood's finite-width correction and against the static FE at the same points, within 5 %, the error over
  a common range falling with dp; the hole-edge value extrapolated from the profile falling towards
  K_t,gross = 3.03, within 10 % at a/dp = 10.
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
    fe = plate_fe(res)
    return plate_profile(res, fe), plate_profile(res, fe, r_min=COMMON_R)


COMMON_R = 10.0 + 2 * 1.3 * 2.0  # a + 2h at a/dp = 5: the range over which the two spacings are compared [mm]


def test_the_plate_with_a_hole_approaches_kirsch_and_the_fe():
    """a/dp = 5 and 10 (the cases plate-hole-sph-elastic and -fine; the fine run takes a few minutes). Measured:
    sigma_yy for r >= a + 2h within 3.5 % and 3.3 % of Kirsch-Heywood (whose own error near the free edge is
    about 2 %), 3.3 % and 3.4 % of the FE; over the common range r >= 15.2 mm 3.5 % -> 2.3 % (Kirsch-Heywood) and
    3.3 % -> 2.0 % (FE); the extrapolated edge value 3.35 -> 3.19 against K_t = 3.03 (10.6 % -> 5.2 %); the far
    field 0.65 % -> 0.31 % below the FE's."""
    (coarse, coarse_c), (fine, fine_c) = _plate(2.0), _plate(1.0)
    assert fine["kirsch_err"] < 0.05 and coarse["kirsch_err"] < 0.05
    assert fine_c["kirsch_err"] < coarse_c["kirsch_err"] and fine_c["fe_err"] < coarse_c["fe_err"]
    assert fine["edge_err"] < coarse["edge_err"] and fine["edge_err"] < 0.10
    assert abs(fine["S"] / fine["S_fe"] - 1) < abs(coarse["S"] / coarse["S_fe"] - 1) < 0.01
