"""Example 3: your own material and smoothing length.

A config is plain data: here a TOML string (a dict works the same; a .toml file too, `tlsph run my.toml`) with a
softer, more brittle material than the paper's Table 4-1: a glassy polymer, E = 3 GPa, softening from
eps_i = 1% to zero stress at eps_f = 2% (the paper's material: 2.2% to 6%). Keys left out keep their defaults
(`tlsph show` lists them all). The smoothing length is the user's choice, solver.h = 2.5 mm (lambda = h/dp = 2.5).

The exact softening solution needs v/c_e < eps_i < 2v/c_e (docs/theory.md, section 3): the two incoming waves,
of strain v/c_e each, must stay elastic, and their superposition 2v/c_e at the centre must soften. The default
v = 1e5 mm/s breaks the first condition for this material, so we compute the admissible window from c_e and pick
v inside it. Runs in memory, about 1 s.
"""

import tomllib

import tlsph

TOML = """
case = "own-material"
description = "glassy polymer, brittle linear softening, h = 2.5 mm"

[geometry]
dimension = 1
n_x = 201              # dp = 200/201 mm

[material]
density = 1.2e-9       # tonne/mm^3
young = 3000.0         # MPa
poisson = 0.35
eps_i = 0.01           # damage initiation (peak stress)
eps_f = 0.02           # zero stress

[solver]
method = "sph"
h = 2.5                # mm, the smoothing length (or lambda = h/dp, not both)
"""
cfg0 = tlsph.load_config(tomllib.loads(TOML))  # validated; a bad key or value raises tlsph.errors.InputErrors
d0 = tlsph.derive(cfg0)  # c_e, M, L/c_e, h/dp, ... and the velocity check
print("at the default velocity:", *d0.velocity_lines(cfg0), *[f"WARNING: {w}" for w in d0.warnings], sep="\n  ")

# The admissible window eps_i c_e / 2 < v < eps_i c_e. Stay clear of both ends: near the lower end the centre
# barely reaches eps_i; near the upper end the overshoot behind a discrete wave front already damages the bar.
eps_i, c_e = cfg0.material.eps_i, d0.c_e
V_WINDOW = (eps_i * c_e / 2, eps_i * c_e)
V = 0.6 * eps_i * c_e  # so that 2v/c_e = 1.2 eps_i

cfg = tlsph.load_config(cfg0, {"load.velocity": V})
d = tlsph.derive(cfg)
SOFTENS, WARNINGS = d.softens, d.warnings
print(f"window {V_WINDOW[0]:.4g} < v < {V_WINDOW[1]:.4g} mm/s; chosen:", *d.velocity_lines(cfg),
      f"softens: {SOFTENS}, warnings: {WARNINGS}", sep="\n  ")

res = tlsph.run(cfg, write=False)
s = res.summary
H = d.h
WIDTH_FULL_OVER_H = s["width_full"] / H
COUNT_FULL = s["count_full"]
OPENING, OPENING_EXACT = s["crack_opening"], tlsph.Bar.from_config(cfg).opening(res.report.time)
ENERGY_ERROR = s["energy_error"]
print(f"h = {H:g} mm (lambda = {d.lam:.3g}): width_full = {s['width_full']:.3f} mm = {WIDTH_FULL_OVER_H:.2f} h "
      f"({COUNT_FULL} particles), width_half = {s['width_half'] / H:.2f} h")
print(f"crack opening {OPENING:.3f} mm (exact local {OPENING_EXACT:.3f}); dissipated by damage "
      f"{s['dissipated_damage']:.3g} mJ/mm^2 of W = {s['external_work']:.3g}; energy error {ENERGY_ERROR:.1e}")
