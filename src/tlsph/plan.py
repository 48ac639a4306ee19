"""The plan of the paper's study, in one place: experiments 1-3 of Table 4-2, the two velocities, the figure numbers.

Read by :mod:`tlsph.reproduce` (what to run and plot) and :mod:`tlsph.report` (what to judge), so neither
rebuilds the other's constants. The runs themselves are the built-in cases (:mod:`tlsph.cases`).
"""

from __future__ import annotations

from tlsph import cases

EXPERIMENTS = {
    "exp1": ("Experiment 1: dp variable, lambda = 1.3", ["exp1-{d}d-101", "exp1-{d}d-151", "exp1-{d}d-201"]),
    "exp2": ("Experiment 2: dp = 200/201 mm, lambda variable",
             ["exp2-{d}d-lam1.25", "exp2-{d}d-lam2.25", "exp2-{d}d-lam3.25"]),
    "exp3": ("Experiment 3: h = 2.5 mm, dp variable", ["exp3-{d}d-101", "exp3-{d}d-151", "exp3-{d}d-201"]),
}
VELOCITIES = {"1e5": "", "7e4": "paper-"}  # label: case-name prefix
PAPER_FIGS = {  # experiment: (stress-strain, damage, u, eps, sigma, energy, particles)
    "exp1": (18, 19, 20, 21, 22, 23, 24), "exp2": (25, 26, 27, 28, 29, 30, 31), "exp3": (32, 33, 34, 35, 36, 37, 38),
}


def canonical(name: str) -> str:
    """The registry name a run is stored under (an alias such as exp1-1d-101 is the run sph-1d-101)."""
    c = cases.get(name)
    return c.alias_of or name


def experiment_cases(exp: str, dim: int, velocity: str) -> list[str]:
    return [VELOCITIES[velocity] + n.format(d=dim) for n in EXPERIMENTS[exp][1]]


EXTRA_2D = ["sph-2d-101", "sph-2d-151", "sph-2d-201"]  # not in the paper; every sph-* case is run (issue 7)


def extra_cases(quick: bool) -> list[str]:
    return [] if quick else [VELOCITIES[v] + n for v in VELOCITIES for n in EXTRA_2D]


def sph_plan(quick: bool) -> list[str]:
    dims = (1,) if quick else (1, 3)
    names = []
    for vel in VELOCITIES:
        for exp in EXPERIMENTS:
            for dim in dims:
                names += [canonical(n) for n in experiment_cases(exp, dim, vel)]
    return list(dict.fromkeys(names + extra_cases(quick)))
