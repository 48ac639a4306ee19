"""The measures of issue 30's elastic acceptance checks, shared by tests/test_body_acceptance.py and the numbers of
the closing note (`python tests/body_checks.py RUN_DIR ...` prints them for run folders of the plate and the
panel).

- The plate with a hole (quarter model, plane stress): sigma_yy of the particles on the first row above the
  ligament (y = dp/2) for r >= a + 2h against Kirsch's solution with the finite-width correction
  (:func:`tlsph.problem.kirsch.ligament_stress`: Heywood's K_t,gross = 3.03 at d/W = 0.1) and against the static
  FE solution of the same quarter plate at the same points; the far-field stress S = the end reaction over
  (W/2) t; the hole-edge value extrapolated from the profile with Kirsch's shape (see :func:`edge_value`).
- The L panel: the secant stiffness F/u of the strip at the end of the ramp against the static FE's.
"""

from __future__ import annotations

import sys

import numpy as np

from tlsph.body import shapes
from tlsph.fe.static import Fixed, facet_nodes, lpanel_stiffness, solve_static
from tlsph.io.folder import load_result
from tlsph.problem.kirsch import heywood_kt, ligament_stress

FE_LPANEL = {"size": 12.5, "singular_size": 0.5}  # the static reference's mesh: F/U within 0.05 % of its limit


def lpanel_fe(plane: str = "stress", hold_strip_x: bool = False) -> float:
    """The static FE secant stiffness F/U of the L panel [N/mm] (P2 on a graded gmsh mesh)."""
    return lpanel_stiffness(shapes.l_panel(FE_LPANEL["size"], singular_size=FE_LPANEL["singular_size"]), plane,
                            hold_strip_x)


def lpanel_sph(res) -> dict:
    u, F = res.summary["probe_load"]
    s = res.summary
    return {"stiffness": F / u, "kinetic_fraction": s["kinetic"] / s["external_work"], "dp": s["dp"]}


def _last_frame(res):
    frames = res.snapshots
    t, f = frames[len(frames) - 1]
    return t, f


def plate_fe(res, size: float = 4.0, hole_size: float = 0.15):
    """The static FE solution of the run's quarter plate pulled at its end by the displacement the SPH case gives
    it (P2, plane stress; the mesh graded to ``hole_size`` at the hole: K_t within 0.1 % of its limit), and its
    far-field stress, the end reaction over (W/2) t [MPa]."""
    cfg = res.config
    p = cfg.body.parameters
    b = shapes.plate_with_hole(p["width"], p["length"], p["diameter"], size, hole_size=hole_size)
    top = facet_nodes(b, "top")
    U = cfg.bc[0].displacement
    sol = solve_static(b, cfg.material.young, cfg.material.poisson, "stress", cfg.body.thickness,
                       [Fixed(top, 1, U)])
    return sol, sol.reaction(top, 1) / (p["width"] / 2 * cfg.body.thickness)


def plate_profile(res, fe=None, r_min: float | None = None) -> dict:
    """sigma_yy / S on the first row above the ligament (y = dp/2) for r >= a + 2h: its largest error against
    Kirsch-Heywood at y = 0 and, with ``fe`` = :func:`plate_fe`'s (solution, S), against the static FE at the
    same points; the far field S (the end reaction over (W/2) t) and the extrapolated hole-edge value over S
    against Heywood's K_t,gross. ``r_min`` [mm]: the profile's errors over x >= r_min instead of a + 2h (to
    compare spacings over one range)."""
    cfg = res.config
    p = cfg.body.parameters
    a, W = p["diameter"] / 2, p["width"]
    dp, h = res.summary["dp"], res.summary["h"]
    t, f = _last_frame(res)
    X = np.asarray(f["X"])
    sig = np.asarray(f["sigma"]).reshape(-1, 3, 3)
    kind = np.asarray(f["kind"])
    row = (kind == 0) & (np.abs(X[:, 1] - dp / 2) < 1e-6 * dp)
    order = np.argsort(X[row, 0])
    x, syy = X[row, 0][order], sig[row][order, 1, 1]
    S = res.probes["end_force"]["value"][-1][1] / (W / 2 * cfg.body.thickness)
    keep = x >= (a + 2 * h if r_min is None else r_min)
    kh = ligament_stress(x[keep], a, S, W)
    kt = heywood_kt(2 * a / W).gross
    edge = edge_value(x, syy, a, h) / S
    out = {"dp": dp, "a_over_dp": a / dp, "S": S, "x": x, "syy": syy, "kt": kt, "edge": edge,
           "edge_err": abs(edge - kt) / kt, "kirsch_err": float(np.max(np.abs(syy[keep] - kh) / kh))}
    if fe is not None:
        sol, S_fe = fe
        pts = np.column_stack([x[keep], np.full(keep.sum(), dp / 2)])
        ref = sol.stress_at(pts)[:, 1, 1] / S_fe
        out["fe_err"] = float(np.max(np.abs(syy[keep] / S - ref) / ref))
        out["S_fe"] = S_fe
    return out


def edge_value(x: np.ndarray, syy: np.ndarray, a: float, h: float) -> float:
    """The hole-edge stress extrapolated from the profile: a least-squares fit of sigma_yy = c0 + c1 g(x) with
    Kirsch's shape g = a^2/(2x^2) + 3a^4/(2x^4) over the particles at r >= a + 2h (where the kernel does not reach
    the hole), evaluated at x = a (g = 2)."""
    keep = x >= a + 2 * h
    g = a**2 / (2 * x[keep] ** 2) + 3 * a**4 / (2 * x[keep] ** 4)
    A = np.column_stack([np.ones(keep.sum()), g])
    c0, c1 = np.linalg.lstsq(A, syy[keep], rcond=None)[0]
    return float(c0 + 2 * c1)


if __name__ == "__main__":
    for d in sys.argv[1:]:
        r = load_result(d)
        if r.config.body.shape == "l_panel":
            print(d, lpanel_sph(r))
        else:
            fe = plate_fe(r)
            for r_min in (None, 15.2, 20.4):
                m = plate_profile(r, fe, r_min)
                print(d, f"r >= {r_min or 'a + 2h'}:", {k: round(float(v), 5) for k, v in m.items()
                                                        if k not in ("x", "syy")})
