"""The L-panel study (issue 33), declared once: which runs ``tlsph reproduce lpanel`` makes, where it writes them,
which of them ``--quick`` keeps. The cases (:mod:`tlsph.plan.cases`), the study's driver and its report read it
from here.

Winkler's L-shaped concrete panel (../shared/data/lpanel/) cracks from its re-entrant corner along a path of its
own choosing; the study asks whether SPH's smoothing length h acts there as the nonlocal length l does in FE:

1. sweep A, h fixed at 7.5 mm, dp varied (h/dp = 1.5, 2, 3): the band, energy and peak should not follow dp;
2. sweep B, h/dp fixed at 2, h varied by a factor 4 (5, 10, 20 mm) at one eps_f: band and energy should follow h
   (the report judges the band);
3. local FE on three meshes (h_e = 5, 2.5, 1.25 mm in the crack band): the negative control, mesh-dependent;
4. nonlocal FE at l = 5 mm on the same meshes, the regularised reference the crack paths are compared with.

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

QUICK_SPH = ((10.0, 20.0), (5.0, 10.0))  # --quick: the two coarsest SPH runs (13 s and 2 minutes here) ...
QUICK_FE = (5.0,)  # ... and the coarsest local and nonlocal FE pair


def sph_case(dp: float, h: float) -> str:
    return f"lpanel-sph-dp{dp:g}-h{h:g}"


def local_case(h_e: float) -> str:
    return f"lpanel-fe-local-h{h_e:g}"


def nonlocal_case(h_e: float, length: float = NONLOCAL_LENGTH) -> str:
    return f"lpanel-fe-nl-h{h_e:g}-l{length:g}"


def study_cases(quick: bool = False) -> list[str]:
    """The cases a reproduction of the study runs, each into runs/lpanel/runs/<case>: the SPH runs, then local
    and nonlocal FE mesh by mesh (``quick``: the two coarsest SPH runs and the coarsest FE pair)."""
    sph = QUICK_SPH if quick else SPH_RUNS
    meshes = QUICK_FE if quick else FE_MESHES
    return [sph_case(dp, h) for dp, h in sph] + [c for h_e in meshes for c in (local_case(h_e), nonlocal_case(h_e))]
