"""Example 1: the elastic bar pulled at both ends, 1D TLSPH against the exact solution.

The built-in case ``sph-1d-201`` (201 particles on 2L = 200 mm, lambda = h/dp = 1.3) with the damage switched off.
Each end is pulled outward at v = 1e5 mm/s; two step waves of strain v/c_e run inward, meet at the centre at
t* = L/c_e and superpose to 2v/c_e (docs/theory.md, solution (a)). We compare the displacement at the report time
1.5 L/c_e with the exact solution and check the energy ledger W = K + U + D (docs/results.md).

Importing this module runs the simulation in memory (about 1 s) and writes nothing; ``python examples/elastic_bar.py``
also plots u against the exact solution into runs/examples/elastic_bar.png.
"""

import tlsph
from tlsph.problem.measures import rel_l2

# In memory: write=False keeps the run out of runs/; overrides are {"section.key": value}, as `--set` on the CLI.
res = tlsph.run("sph-1d-201", {"material.model": "elastic"}, write=False)
cfg = res.config
p = res.report  # the axis profile at output.report_time = 1.5 L/c_e: p["x"], p["u"], p["eps"], ...

# The exact solution of the same bar (L, rho, M = E(1-nu)/((1+nu)(1-2nu)), v all from the config).
bar = tlsph.Bar.from_config(cfg)
u_exact, v_exact, eps_exact, sigma_exact = bar.fields(p["x"], p.time)

L2_ERROR = rel_l2(p["u"], u_exact)  # ||u - u_exact|| / ||u_exact|| over the free particles
ENERGY_ERROR = res.summary["energy_error"]  # max_t |W - (K + U + D)| / max_t |W|, over the whole run
# The work done by the driven ends, against the exact 2 rho c_e v^2 t (per mm^2 of cross-section).
W_EXACT = bar.energies(p.time)["external_work"]
WORK_ERROR = abs(res.summary["external_work"] - W_EXACT) / W_EXACT
CRACK_OPENING = res.summary["crack_opening"]  # inelastic opening: zero for an elastic bar

print(f"elastic 1D SPH, {res.summary['n_free']} particles, h = {res.summary['h']:.4g} mm, "
      f"t = {p.time_c:g} L/c_e = {p.time:.4g} s")
print(f"  relative L2 error of u         {L2_ERROR:.4f}")
print(f"  energy balance error           {ENERGY_ERROR:.2e}")
print(f"  external work W = {res.summary['external_work']:.2f} mJ/mm^2 (exact {W_EXACT:.2f}), "
      f"error {WORK_ERROR:.2e}")
print(f"  crack opening                  {CRACK_OPENING:.2e} mm")

if __name__ == "__main__":
    from pathlib import Path

    import matplotlib.pyplot as plt

    out = Path("runs/examples")
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(p["x"], u_exact, "k-", label="exact")
    ax.plot(p["x"], p["u"], "o", ms=2.5, label="TLSPH 1D")
    ax.set(xlabel="x [mm]", ylabel="u [mm]", title=f"elastic bar at t = {p.time_c:g} L/c_e")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "elastic_bar.png", dpi=150)
    print(f"wrote {out / 'elastic_bar.png'}")
