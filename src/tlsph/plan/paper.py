"""The paper's study, declared once: what ``tlsph reproduce`` runs, where it writes it, which figures it makes.

Vignjevic et al. (2014), Tables 4-1 and 4-2, Section 4.3, read top to bottom:

1. the two end velocities (the default 1e5 mm/s and the paper's 7e4 mm/s), their labels and case-name prefixes;
2. the names of the runs (case-name templates);
3. the FE mesh study (Figs. 11-17) and its time-step and bulk-viscosity table;
4. the SPH experiments 1-3 of Table 4-2 (Figs. 18-38) and the 2D runs beside them;
5. the nonlocal solution: the ``nl-fe-*`` cases, the objectivity runs, the calibration and the numbers of
   docs/nonlocal.md;
6. the SPH sensitivity study (docs/sph-sensitivity.md);
7. the output folders of a reproduction and the file names of its figures.

Plain data and tiny pure functions only: this module imports nothing of tlsph (it sits beside
:mod:`tlsph.plan.cases`, which turns the plan into the built-in cases, below the config), so every module that runs,
plots or judges the study reads it from here and no number of the study is written twice.

Units: mm, s (velocities in mm/s); times in units of L/c_e.
"""

from __future__ import annotations

# -- 1. velocities ------------------------------------------------------------------------------------------------
# With Table 4-1, c_e = 6.8825e6 mm/s: at 1e5 mm/s, 2v/c_e = 0.0291 lies in (eps_i, eps_f) and the exact solution
# of the softening bar applies; at the paper's 7e4 mm/s, 2v/c_e = 0.0203 < eps_i and the continuum never softens
# (any damage comes from the overshoot behind a discrete wave front). Every case exists at both.

LOADS = {  # label: (end velocity [mm/s], case-name prefix); the first is the default
    "1e5": (1.0e5, ""),
    "7e4": (7.0e4, "paper-"),
}
DEFAULT, PAPER = "1e5", "7e4"  # the labels
DEFAULT_VELOCITY, PAPER_VELOCITY = LOADS[DEFAULT][0], LOADS[PAPER][0]
PAPER_PREFIX = LOADS[PAPER][1]
VELOCITIES = {label: prefix for label, (_, prefix) in LOADS.items()}  # label -> case-name prefix


# -- 2. run names -------------------------------------------------------------------------------------------------


def fe_case(n: int) -> str:
    """The local FE bar of ``n`` two-node elements, e.g. fe-101."""
    return f"fe-{n}"


def sph_case(dim: int, n: int) -> str:
    """The SPH bar of ``n`` particles along it in ``dim`` dimensions at lambda :data:`LAMBDA`, e.g. sph-3d-201."""
    return f"sph-{dim}d-{n}"


def nonlocal_case(n: int, ell: float) -> str:
    """The name of the nonlocal FE case with ``n`` elements and length ``ell`` mm, e.g. nl-fe-801-l2.5."""
    return f"nl-fe-{n}-l{ell:g}"


# -- 3. the FE mesh study (Section 4.3, Figs. 11-17) -------------------------------------------------------------

PAPER_MESHES = (31, 101, 151, 201)  # elements: the paper's meshes, the registered fe-N cases, Figs. 11-17
TABLE_MESHES = (101, 201, 401, 801)  # the time-step and viscosity table and the elastic convergence
QUICK_TABLE_MESHES = (101, 201)  # the same with --quick
FE_TEMPLATE_MESH = 101  # a mesh without a case is run as fe-101 with geometry.n_x set
CFLS = (0.5, 0.9, 1.0)  # 0.9: the FE default of solver.cfl, at which (with the default viscosity) a run is fe-N
VISCOSITY = {  # name: solver overrides
    # without viscosity the odd-even mode grows (what the table shows): the energy error reaches 9 % at CFL 1,
    # above the 5 % default at which a run is stopped as a blow-up
    "off": {"solver.bulk_viscosity": False, "solver.energy_tolerance": 0.25},
    "compression": {"solver.bulk_viscosity": True, "solver.bulk_viscosity_in_tension": False},
    "tension": {"solver.bulk_viscosity": True, "solver.bulk_viscosity_in_tension": True},
}
DEFAULT_VISCOSITY = "compression"


def fe_base(velocity: str) -> str:
    """The case-name stem of the FE runs at a velocity label: "fe" (1e5), "paper-fe" (7e4)."""
    return VELOCITIES[velocity] + "fe"


FE_BASES = {fe_base(label): label for label in LOADS}  # "fe", "paper-fe" -> velocity label
REPORT_FE_MESHES = tuple(sorted(set(PAPER_MESHES) | set(TABLE_MESHES)))  # the FE runs the report reads


def mesh_study_meshes(quick: bool) -> tuple[int, ...]:
    """The softening runs of the mesh study at both velocities: the paper meshes and the table meshes."""
    return tuple(sorted(set(PAPER_MESHES) | set(table_meshes(quick))))


def table_meshes(quick: bool) -> tuple[int, ...]:
    return QUICK_TABLE_MESHES if quick else TABLE_MESHES


# The paper's bar in 3D FE (issue 34), beside line2 (not with --quick): the hex8 bar of sph-3d-201's grid, and the
# line2 bar of the same 201 elements at the hex8 bar's step. A cube's characteristic length is dx/sqrt(3)
# (tlsph.fe.elements), so the hex8 bar steps at 1/sqrt(3) of line2's at the same CFL; local damage depends on the
# step (the discrete front's overshoot sets where and how much it softens), so line2 is run at both.
HEX8_BAR, HEX8_MESH = "bar3d-fe-hex8", PAPER_MESHES[-1]
HEX8_LINE2_CFL = 0.9 / 3 ** 0.5  # the line2 bar's CFL whose step is the hex8 bar's at FE's default 0.9 (a test checks it)


def hex8_runs(quick: bool) -> tuple[str, ...]:
    """The 3D FE cases the mesh study runs (folder name = case name)."""
    return () if quick else (HEX8_BAR,)


# -- 4. the SPH experiments (Table 4-2, Figs. 18-38) -------------------------------------------------------------

SPACINGS = (101, 151, 201)  # particles along the bar: dp = 200/n mm
THICKNESS = {101: 5, 151: 9, 201: 11}  # Table 4-2: particles through the thickness (2D, 3D)
LAMBDA = 1.3  # h/dp of experiment 1 and of every sph-* run
EXP2_N = 201
EXP2_LAMBDAS = (1.25, 2.25, 3.25)
EXP3_H = 2.5  # mm; Table 4-2 prints "h = 25 mm", a typo for 2.5 mm (the text and Fig. 38 say 2.5 mm)
SPH_DIMS = (1, 2, 3)  # the sph-* cases
EXPERIMENT_DIMS = (1, 3)  # the experiments are run in 1D and 3D ...
QUICK_DIMS = (1,)  # ... and in 1D with --quick

EXPERIMENT_RUNS = {  # experiment: [(case-name template ({d}: dimension), n_x, solver settings, description,
    #                                   whether the run is the sph-{d}d-<n_x> run under another name)]
    "exp1": [(f"exp1-{{d}}d-{n}", n, {"lambda": LAMBDA}, f"experiment 1 (dp = 200/{n} mm, lambda {LAMBDA:g})", True)
             for n in SPACINGS],
    "exp2": [(f"exp2-{{d}}d-lam{lam}", EXP2_N, {"lambda": lam},
              f"experiment 2 (dp = 200/{EXP2_N} mm, lambda {lam})", False) for lam in EXP2_LAMBDAS],
    "exp3": [(f"exp3-{{d}}d-{n}", n, {"h": EXP3_H}, f"experiment 3 (h = {EXP3_H} mm, dp = 200/{n} mm)", False)
             for n in SPACINGS],
}
EXPERIMENTS = {  # experiment: (title, case-name templates)
    "exp1": (f"Experiment 1: dp variable, lambda = {LAMBDA:g}", [r[0] for r in EXPERIMENT_RUNS["exp1"]]),
    "exp2": (f"Experiment 2: dp = 200/{EXP2_N} mm, lambda variable", [r[0] for r in EXPERIMENT_RUNS["exp2"]]),
    "exp3": (f"Experiment 3: h = {EXP3_H:g} mm, dp variable", [r[0] for r in EXPERIMENT_RUNS["exp3"]]),
}
PAPER_FIGS = {  # experiment: (stress-strain, damage, u, eps, sigma, energy, particles): EXPERIMENT_FIG_KINDS
    "exp1": (18, 19, 20, 21, 22, 23, 24), "exp2": (25, 26, 27, 28, 29, 30, 31), "exp3": (32, 33, 34, 35, 36, 37, 38),
}
EXTRA_2D = [sph_case(2, n) for n in SPACINGS]  # not in the paper; every sph-* case is run (issue 7)

_ALIASES = {prefix + t.format(d=d): prefix + sph_case(d, n) for prefix in VELOCITIES.values()
            for runs in EXPERIMENT_RUNS.values() for t, n, _, _, alias in runs if alias for d in EXPERIMENT_DIMS}


def experiment_dims(quick: bool) -> tuple[int, ...]:
    return QUICK_DIMS if quick else EXPERIMENT_DIMS


def canonical(name: str) -> str:
    """The registry name a run is stored under (an alias such as exp1-1d-101 is the run sph-1d-101)."""
    return _ALIASES.get(name, name)


def experiment_cases(exp: str, dim: int, velocity: str) -> list[str]:
    return [VELOCITIES[velocity] + n.format(d=dim) for n in EXPERIMENTS[exp][1]]


def experiment_runs(dimension: int, velocity: str = DEFAULT) -> list[str]:
    """The distinct SPH runs of experiments 1-3 in one dimension (the registry names they are stored under); at
    1e5 mm/s, the runs the calibration fits its mapping on."""
    names = []
    for exp in EXPERIMENTS:
        names += [canonical(n) for n in experiment_cases(exp, dimension, velocity)]
    return list(dict.fromkeys(names))


def extra_cases(quick: bool) -> list[str]:
    return [] if quick else [VELOCITIES[v] + n for v in VELOCITIES for n in EXTRA_2D]


def sph_plan(quick: bool) -> list[str]:
    """Every SPH run of a reproduction (folder names under ``sph/``), both velocities."""
    names = []
    for vel in VELOCITIES:
        for exp in EXPERIMENTS:
            for dim in experiment_dims(quick):
                names += [canonical(n) for n in experiment_cases(exp, dim, vel)]
    return list(dict.fromkeys(names + extra_cases(quick)))


# -- 5. the nonlocal solution (issue 14; docs/nonlocal.md) ---------------------------------------------------------

NONLOCAL_MESHES = (201, 401, 801, 1601)  # the nl-fe-<n>-l<l> cases
NONLOCAL_LENGTHS = (1.0, 2.5, 5.0)  # mm

# the calibration (tlsph calibrate): SPH run -> the l at which the nonlocal FE bar matches it
DEFAULT_MESH = 801  # elements of the nonlocal FE reference
REPORT_TIME = 1.5  # L/c_e
TIMES = (1.35, REPORT_TIME, 2.0)  # L/c_e: the report time and the two ends of the drift window
GRID = tuple(0.5 * 2.0 ** (k / 4.0) for k in range(21))  # mm: 0.5 .. 16, ratio 2^(1/4)

# The objectivity study of the nonlocal FE bar (tlsph.paper.nonlocal_study), declared once: a reproduction runs it
# into folders for its report's table and figures, and docs/nonlocal.md's tables run the same bars in memory.
OBJECTIVITY_LENGTHS = (2.5, 5.0)  # mm: the nl-fe-<n>-l<l> cases on every mesh of NONLOCAL_MESHES
OBJECTIVITY_LOCAL_MESHES = tuple(sorted(set(REPORT_FE_MESHES) | set(NONLOCAL_MESHES)))  # local FE beside them
OBJECTIVITY_GRID_MESHES = (201, 401, 801)  # nonlocal FE over GRID up to OBJECTIVITY_L_MAX (801: the calibration's)
OBJECTIVITY_L_MAX = 8.0  # mm
DOC_ELEMENTS_PER_L = 5.0  # docs/nonlocal.md's table: the meshes with l >= 5 dx, the local FE on the same meshes
DOC_LENGTHS = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)  # mm: docs/nonlocal.md's dissipation against l, on DEFAULT_MESH


# -- 6. the SPH sensitivity study (tlsph sensitivity, docs/sph-sensitivity.md) ------------------------------------

SENSITIVITY_CASES = (sph_case(1, 201), sph_case(3, 151))
SENSITIVITY_BASE = {"solver.h": EXP3_H, "output.vtk": False}  # both cases at the h of experiment 3
SENSITIVITY_VARIATIONS: dict[str, list[dict]] = {  # one at a time from the defaults
    "artificial viscosity (alpha, beta)": [
        {"solver.av_alpha": 0.0, "solver.av_beta": 0.0}, {"solver.av_alpha": 0.1, "solver.av_beta": 0.0},
        {"solver.av_alpha": 0.5, "solver.av_beta": 0.0}, {"solver.av_alpha": 1.0, "solver.av_beta": 0.0},
        {"solver.av_alpha": 1.0, "solver.av_beta": 1.0},
    ],
    "hourglass": [{"solver.hourglass": v} for v in (0.0, 0.3, 1.0, 3.0, 10.0)],
    "xsph": [{"solver.xsph": v} for v in (0.0, 0.25, 0.5)],
    "cfl": [{"solver.cfl": v} for v in (0.4, 0.8, 1.0)],
    "driven-layer thickness [h]": [{"geometry.driven_thickness": v} for v in (1.0, 2.0, 3.0, 4.0)],
}


# -- 7. the output of a reproduction (folders relative to its root, `runs/` by default) --------------------------

RUNS = "runs"  # the default root
EXACT_DIR = "exact"  # the exact solutions, Figs. 3-6
FE_DIR = "fe"  # the mesh study: FE_DIR/FE_RUNS/<run>, FE_DIR/FE_FIGURES, FE_DIR/FE_TABLE
FE_RUNS, FE_FIGURES, FE_TABLE = "runs", "figures", "fe_study.md"
SPH_DIR = "sph"  # one folder per SPH run, named by sph_plan
FIGURES_DIR = "figures"  # figures/<exp>-<dim>d-v<velocity>/: Figs. 18-38 and damage_history.png
CALIBRATE_DIR = "calibrate"  # the nonlocal FE runs of the calibrations (tlsph calibrate --fit), <case>-<hash>
NONLOCAL_DIR = "nonlocal"  # the other nonlocal and local FE runs of the objectivity study, <case>-<hash>
NONLOCAL_FIG_DIR = f"{FIGURES_DIR}/nonlocal"  # objectivity, dissipation against elements, mapping, SPH vs nonlocal
REPORT_DIR = "report"  # report.md, report.html, mapping.json
REPORT_MD, REPORT_HTML, MAPPING_JSON = "report.md", "report.html", "mapping.json"
STUDY_MANIFEST = "study-manifest.json"  # the study driver's manifest of the FE and SPH runs: what the report reads
SENSITIVITY_OUT = f"{RUNS}/sensitivity"
SENSITIVITY_DOC = "docs/sph-sensitivity.md"


def fe_run_dir(name: str) -> str:
    """A mesh-study run, relative to the root: fe/runs/<name>."""
    return f"{FE_DIR}/{FE_RUNS}/{name}"


def sph_run_dir(case: str) -> str:
    return f"{SPH_DIR}/{case}"


def cached_run_dir(case: str, config_hash: str) -> str:
    """The folder of a run under calibrate/ or nonlocal/: its case and config hash."""
    return f"{case}-{config_hash}"


def experiment_fig_dir(exp: str, dim: int, velocity: str) -> str:
    """The figures of one experiment, relative to figures/: e.g. exp1-3d-v1e5."""
    return f"{exp}-{dim}d-v{velocity}"


# which figures each set of runs makes: fig<number>_<what>.png
FE_FIGS = {"centre_stress_strain": 11, "damage": 12, "displacement": 13, "strain": 14, "stress": 15,
           "internal_energy": 16, "strain_strips": 17}
EXPERIMENT_FIG_KINDS = ("centre_stress_strain", "damage", "displacement", "strain", "stress", "internal_energy",
                        "particles_damage")  # the order of PAPER_FIGS; particles_damage: 3D only
DAMAGE_HISTORY_FIG = "damage_history.png"
NONLOCAL_FIGS = {"objectivity": "nonlocal_objectivity.png", "elements": "dissipation_elements.png",
                 "mapping": "mapping.png"}


def fig_file(number: int, what: str) -> str:
    return f"fig{number}_{what}.png"


def fe_fig_files() -> dict[str, str]:
    return {k: fig_file(n, k) for k, n in FE_FIGS.items()}


def experiment_fig_files(exp: str) -> dict[str, str]:
    """what -> file name of the paper's figures of one experiment (its Figs. of :data:`PAPER_FIGS`)."""
    return {k: fig_file(n, k) for k, n in zip(EXPERIMENT_FIG_KINDS, PAPER_FIGS[exp])}


def sph_nonlocal_fig(exp: str, dim: int) -> str:
    """SPH against the nonlocal solution at the calibrated l, one experiment and dimension (in NONLOCAL_FIG_DIR)."""
    return f"sph_nonlocal_{exp}-{dim}d.png"
