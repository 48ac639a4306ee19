"""Example 2: the strain-softening bar, 1D TLSPH against explicit FE at the same spacing.

Both ends are pulled at v = 1e5 mm/s, so v/c_e = 0.0145 < eps_i = 0.022 < 2v/c_e = 0.0291: the incoming waves stay
elastic, and when they meet at t* = L/c_e the centre softens. The exact local solution (docs/theory.md, (b)) has a
crack of zero width at x = 0 that opens as 4v(t - t*) and dissipates no energy. A local FE model approaches it: the
damage sits in about one element, whatever the mesh. SPH with the same local material spreads the damage over a
zone of a few smoothing lengths h: the kernel makes the method nonlocal (Vignjevic et al. 2014).

Runs in memory (about 1 s each); ``python examples/sph_vs_fe.py`` also plots the damage profiles into
runs/examples/sph_vs_fe.png.
"""

import tlsph
from tlsph.physics.damage import law_from_material

# The same spacing dp = 200/201 mm for both: 201 particles (h = 1.3 dp) and 201 two-node elements.
runs = {name: tlsph.run(case, write=False) for name, case in (("SPH", "sph-1d-201"), ("FE", "fe-201"))}

bar = tlsph.Bar.from_config(runs["SPH"].config)
t = runs["SPH"].report.time  # the report time, 1.5 L/c_e
OPENING_EXACT = bar.opening(t)  # 4 v (t - L/c_e) [mm]
H = runs["SPH"].summary["h"]  # smoothing length [mm]
DP = runs["SPH"].summary["dp"]  # particle spacing = element length [mm]
m = runs["SPH"].config.material
G_F = law_from_material(m).fracture_energy_density(bar.M)  # 1/2 M eps_i eps_f: energy to break 1 mm^3 [mJ/mm^3]

# The measures of docs/results.md, taken on the axis profile at the report time.
KEYS = ("width_full", "count_full", "width_half", "crack_opening", "dissipated_damage", "energy_error")
SPH = {k: runs["SPH"].summary[k] for k in KEYS}
FE = {k: runs["FE"].summary[k] for k in KEYS}
for r in (SPH, FE):  # the width of a fully broken zone that would dissipate the same energy, D / g_f
    r["dissipation_width"] = r["dissipated_damage"] / G_F

print(f"softening bar at v = {bar.v:g} mm/s, t = {t / bar.t_star:g} L/c_e; dp = {DP:.4g} mm, SPH h = {H:.4g} mm")
print(f"{'':34}{'SPH':>10}{'FE':>10}")
rows = [("width_full (omega > 0.99) [mm]", "width_full", ".3f"), ("count_full [points]", "count_full", "d"),
        ("width_half (omega > peak/2) [mm]", "width_half", ".3f"),
        ("crack opening [mm]", "crack_opening", ".3f"), ("dissipated by damage D [mJ/mm^2]", "dissipated_damage", ".1f"),
        ("D / g_f [mm]", "dissipation_width", ".3f"),
        ("energy balance error", "energy_error", ".1e")]
for label, k, fmt in rows:
    print(f"  {label:32}{SPH[k]:>10{fmt}}{FE[k]:>10{fmt}}")
print(f"  width_full / h (SPH) = {SPH['width_full'] / H:.2f};  width_full / dx (FE) = {FE['width_full'] / DP:.2f}")
print(f"  exact local crack opening 4v(t - L/c_e) = {OPENING_EXACT:.3f} mm; exact dissipation 0")

if __name__ == "__main__":
    from pathlib import Path

    import matplotlib.pyplot as plt

    out = Path("runs/examples")
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for name, r in runs.items():
        ax.plot(r.report["x"], r.report["omega"], "o-", ms=3, label=name)
    ax.set(xlim=(-10, 10), xlabel="x [mm]", ylabel="damage omega", title=f"t = {t / bar.t_star:g} L/c_e")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "sph_vs_fe.png", dpi=150)
    print(f"wrote {out / 'sph_vs_fe.png'}")
