"""The L-panel study (issue 33), declared once: which runs ``tlsph reproduce lpanel`` makes, where it writes them,
which of them ``--quick`` keeps. The cases (:mod:`tlsph.plan.cases`), the study's driver and its report read it
from here.

Winkler's L-shaped concrete panel (../shared/data/lpanel/) cracks from its re-entrant corner along a path of its
own choosing; the study asks whether SPH's smoothing length h acts there as the nonlocal length l does in FE:

1. sweep A, h fixed at 7.5 mm, dp varied (h/dp = 1.5, 2, 3): the band, energy and peak should not follow dp;
2. sweep B, h/dp fixed at 2, h varied by a factor 4 (5, 10, 20 mm) at one eps_f: band and energy should follow h
   (the report judges the band);
3. local FE on three meshes (h_e = 5, 2.5, 1.25 mm in the crack band): the negative control, mesh-dependent;
4. nonlocal FE at l = 5 mm on the same meshes, the regularised reference the crack paths are compared with;
5. nonlocal FE on a fixed grid of lengths shared by every SPH run (the 2D calibration: the l at which the nonlocal
   panel dissipates what an SPH run does, interpolated on the grid) and at the l the bar's mapping gives for each
   SPH run (the prediction), l rounded to 0.25 mm; a length on the grid is one run for both;
6. the crack-band runs: sweep B's (dp, h) again with eps_f set per h so that SPH dissipates G_f by the bar's
   mapping (the band SPH forms at (h, dp) dissipates as a nonlocal one at the mapped l, whose width for the
   energy is :data:`NONLOCAL_W_PER_L` l): peak and energy should then not depend on h.

Plain data and tiny pure functions only: imports nothing of tlsph. Units: mm.
"""

from __future__ import annotations

STUDY_DIR = "lpanel"  # the study's folder under the output root (runs/lpanel/), its runs in runs/lpanel/runs/
REPORT_NAME = "report"  # runs/lpanel/report.md and report.html

SWEEP_A = ((5.0, 7.5), (3.75, 7.5), (2.5, 7.5))  # (dp, h) [mm]: fixed h
SWEEP_B = ((2.5, 5.0), (5.0, 10.0), (10.0, 20.0))  # (dp, h) [mm]: fixed h/dp = 2
SPH_RUNS = SWEEP_A + SWEEP_B  # the lpanel-sph-dp<dp>-h<h> cases
FE_MESHES = (5.0, 2.5, 1.25)  # h_e [mm] in the crack band: lpanel-fe-local-h<h_e>, lpanel-fe-nl-h<h_e>-l<l>
NONLOCAL_LENGTH = 5.0  # l [mm] of the nonlocal FE cases

# The 2D calibration's grid [mm]: it must bracket the SPH runs' energies, not the mapped lengths. Measured so far
# (docs/lpanel.md): the nonlocal panel at l = 5 mm on 2.5 mm cells dissipates 4822 mJ at u = 1 mm, and D(l) is close
# to linear (on the bar, D = 4.044 g l), so about 960 mJ per mm of l; SPH's dp5-h10 and dp10-h20 dissipate 3906 and
# 5413 mJ (l of about 4 and 5.6 mm). The grid spans 2.5-8 mm (D about 2400-7700 mJ); 5 mm is the FE meshes' run.
GRID_LENGTHS = (2.5, 3.5, 5.0, 6.0, 8.0)
# The l the bar's 1D mapping (src/tlsph/data/mapping.json: l = a h + b dp + c, energy criterion) gives for each SPH
# run, rounded to 0.25 mm (at most 3 % of l): data, kept equal to the shipped mapping's prediction by
# tests/test_lpanel_plan.py. The panel's h (5-20 mm) lies beyond the bar's calibrated range (h 1.2-3.2 mm): the
# prediction extrapolates the fit, which is what the claim tests.
MAPPED_LENGTHS = {(5.0, 7.5): 6.75, (3.75, 7.5): 6.25, (2.5, 7.5): 6.0, (2.5, 5.0): 4.25, (5.0, 10.0): 8.25,
                  (10.0, 20.0): 16.0}
MAPPED_ROUNDING = 0.25  # [mm]
LENGTH_MESH_SPLIT = 10.0  # [mm]: a length up to this runs on cells of 2.5 mm in the band, a longer one on 5 mm


def length_mesh(length: float) -> float:
    """The band's cell size h_e [mm] of a grid or mapped run: 2.5 mm up to l = 10 mm (l / h_e >= 1: at l = 5 mm the
    5 and 2.5 mm meshes, l / h_e = 1 and 2, dissipate within 2.5 % of each other), 5 mm beyond (the nonlocal pairs
    grow as (l / h_e)^2: a 16 mm length on 2.5 mm cells would average over ~1200 cells). The refined box of the
    mesh (LPANEL_BAND, y 190-335 mm) was sized for l = 5 mm, whose omega > 0.5 zone spans y 197-283 mm at x = 150:
    a longer l may spread into the graded 10 mm cells (not checked yet)."""
    return 2.5 if length <= LENGTH_MESH_SPLIT else 5.0


def length_runs() -> list[tuple[float, float]]:
    """The (h_e, l) of the grid and mapped runs, each once, by l."""
    ls = sorted(set(GRID_LENGTHS) | set(MAPPED_LENGTHS.values()))
    return [(length_mesh(v), v) for v in ls]


CRACK_BAND = SWEEP_B  # (dp, h) [mm] of the crack-band runs
# The bar's nonlocal band (gauss weight, linear softening) dissipates D = 4.044 g l per unit area, g = E eps_i eps_f/2
# the energy per volume of a fully softened point (docs/nonlocal.md, "Dissipated energy against l": the slope of D(l)
# at 801 elements, 1.5 L/c_e; its intercept, -0.7 % of D at l = 2 mm, is left out): the band's width for the energy.
NONLOCAL_W_PER_L = 4.044


def crack_band_width(dp: float, h: float) -> float:
    """The band width w [mm] a crack-band run's eps_f is set for: NONLOCAL_W_PER_L times the mapped l of (dp, h)
    (:data:`MAPPED_LENGTHS`, rounded to 0.25 mm: at most 3 % in w); eps_f = 2 G_f / (f_t w) then makes the band
    dissipate G_f per unit crack area."""
    return NONLOCAL_W_PER_L * MAPPED_LENGTHS[(dp, h)]


def crack_band_case(dp: float, h: float) -> str:
    return f"lpanel-sph-cb-dp{dp:g}-h{h:g}"


QUICK_SPH = ((10.0, 20.0), (5.0, 10.0))  # --quick: the two coarsest SPH runs (13 s and 2 minutes here) ...
QUICK_FE = (5.0,)  # ... and the coarsest local and nonlocal FE pair


def sph_case(dp: float, h: float) -> str:
    return f"lpanel-sph-dp{dp:g}-h{h:g}"


def local_case(h_e: float) -> str:
    return f"lpanel-fe-local-h{h_e:g}"


def nonlocal_case(h_e: float, length: float = NONLOCAL_LENGTH) -> str:
    return f"lpanel-fe-nl-h{h_e:g}-l{length:g}"


def mapped_case(dp: float, h: float) -> str:
    """The nonlocal FE case at the mapped l of the SPH run (dp, h)."""
    length = MAPPED_LENGTHS[(dp, h)]
    return nonlocal_case(length_mesh(length), length)


def study_cases(quick: bool = False) -> list[str]:
    """The cases a reproduction of the study runs, each into runs/lpanel/runs/<case>: the SPH runs, the crack-band
    runs, local and nonlocal FE mesh by mesh, then the grid and mapped lengths (``quick``: the two coarsest SPH runs
    and the coarsest FE pair)."""
    sph = QUICK_SPH if quick else SPH_RUNS
    meshes = QUICK_FE if quick else FE_MESHES
    lengths = [] if quick else [nonlocal_case(h_e, v) for h_e, v in length_runs()]
    crack_band = [] if quick else [crack_band_case(dp, h) for dp, h in CRACK_BAND]
    fe = [c for h_e in meshes for c in (local_case(h_e), nonlocal_case(h_e))]
    return [sph_case(dp, h) for dp, h in sph] + crack_band + fe + [c for c in lengths if c not in fe]
