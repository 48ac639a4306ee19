"""Figures (PNG, matplotlib without pyplot: each figure is a ``matplotlib.figure.Figure`` drawn by the Agg canvas).

Organisation: one small function per figure, ``<name>_png(..., path) -> Path``, writes one PNG and returns its
path; ``*_figures(out_dir) -> list[Path]`` functions group the figures of one topic. Shared styling and saving
live in the helpers at the top.

Exact solution (Section 2.3 of the paper, ``docs/theory.md``):

* :func:`exact_profile_png`: u, eps or sigma along the bar at one time, elastic (a) and local softening (b)
  (the paper's Figures 3-5);
* :func:`exact_energies_png`: external work, kinetic, elastic and dissipated energy against t/(L/c_e) over the
  window [0, 2] for both solutions (Figure 6);
* :func:`exact_figures`: all four for a config (default: ``fe-101``, the Table 4-1 material at 1e5 mm/s).

Nonlocal solution and SPH against it (issue 14; the data are plain numbers, dicts and Results, so this module
needs no :mod:`tlsph.calibrate`):

* :func:`nonlocal_objectivity_png`: dissipated damage energy and width_half at the report time against the
  characteristic length l, one curve per mesh (objectivity at a glance);
* :func:`dissipation_elements_png`: dissipated damage energy against the number of elements, local FE and
  nonlocal FE side by side;
* :func:`mapping_png`: the calibrated l against h, 1D and 3D markers, with the fitted l = a h + b dp + c;
* :func:`sph_nonlocal_png`: SPH strain and damage profiles beside the nonlocal FE profile at each run's
  calibrated l and the exact local solution.

Units: mm, tonne, s, N, MPa, mJ; energies per mm^2 of cross-section.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from tlsph.analytic import Bar
from tlsph.config import derive, load_config
from tlsph.damage import law_from_material
from tlsph.vtk import read_vtkhdf

DPI = 150
SOLUTIONS = {False: ("(a) elastic", "C0", "-"), True: ("(b) local softening", "C3", "--")}
FIELDS = {  # index into Bar.fields, axis label
    "u": (0, "displacement u [mm]"),
    "eps": (2, "strain $\\varepsilon_x$ [-]"),
    "sigma": (3, "stress $\\sigma_x$ [MPa]"),
}
ENERGIES = {  # key of Bar.energies, label, colour
    "external_work": ("external work W", "k"),
    "kinetic": ("kinetic K", "C0"),
    "elastic": ("elastic U", "C2"),
    "dissipated": ("dissipated D", "C3"),
}


# -- helpers ----------------------------------------------------------------------------------------------------


def _figure(width: float = 7.0, height: float = 4.2) -> tuple[Figure, object]:
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    ax = fig.add_subplot()
    ax.grid(True, alpha=0.3)
    return fig, ax


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def _bar(cfg):
    return Bar.from_config(load_config("fe-101") if cfg is None else cfg)


def _profile_x(bar, t: float, n: int = 2001) -> np.ndarray:
    """Positions along [-L, L] that resolve every jump: a grid plus points just either side of each breakpoint.

    x = 0 itself is left out (the displacement of (b) is two-valued there)."""
    d = 1e-9 * bar.L
    b = np.union1d(bar.breakpoints(t, False), bar.breakpoints(t, True))
    x = np.concatenate([np.linspace(-bar.L, bar.L, n), b - d, b + d])
    x = np.clip(x, -bar.L, bar.L)
    return np.unique(x[x != 0])


def _regime_note(bar) -> str:
    """A second title line when (b) is drawn for a damage material whose continuum would not soften."""
    if bar.eps_i is None or bar.softens:
        return ""
    return (f"\n(b) for comparison only: v/c$_e$ = {bar.v / bar.c:.4f}, 2v/c$_e$ = {2 * bar.v / bar.c:.4f} "
            f"against $\\varepsilon_i$ = {bar.eps_i:g}: this bar does not soften as (b)")


# -- exact solution -------------------------------------------------------------------------------------------


def exact_profile_png(bar, field: str, t: float, path: str | Path) -> Path:
    """One field (``u``, ``eps`` or ``sigma``) of both exact solutions along the bar at time t [s]."""
    idx, ylabel = FIELDS[field]
    x = _profile_x(bar, t)
    fig, ax = _figure()
    for soft, (label, colour, ls) in SOLUTIONS.items():
        y = bar.fields(x, t, softening=soft)[idx]
        ax.plot(x, y, color=colour, ls=ls, lw=1.8, label=label)
    if bar.eps_i is not None and field in ("eps", "sigma"):
        ref = bar.eps_i if field == "eps" else bar.M * bar.eps_i
        name = "$\\varepsilon_i$" if field == "eps" else "peak M$\\varepsilon_i$"
        ax.axhline(ref, color="0.4", lw=0.9, ls=":", label=f"{name} = {ref:.4g}{' MPa' if field == 'sigma' else ''} (damage initiation)")
    t_c = t / bar.t_star
    w = bar.opening(t, softening=True)
    if field == "eps" and w > 0:
        # the Dirac delta of weight 4v(t - t*) at x = 0 in (b): an arrow off the top of the plot
        top = 2.6 * bar.v / bar.c
        ax.set_ylim(-0.05 * top, top)
        ax.annotate("", xy=(0, top), xytext=(0, 0), xycoords="data",
                    arrowprops=dict(arrowstyle="-|>", color=SOLUTIONS[True][1], lw=2.0, mutation_scale=18))
        ax.annotate(f"(b): Dirac delta at x = 0,\nweight 4v(t - t*) = {w:.4g} mm", xy=(0, 0.93 * top),
                    xytext=(0.04 * bar.L, 0.80 * top), color=SOLUTIONS[True][1], fontsize=9)
    if field == "u" and w > 0:
        ax.annotate(f"(b): jump at x = 0 = crack opening\n4v(t - t*) = {w:.4g} mm", xy=(0, w / 2),
                    xytext=(0.12 * bar.L, 0.15 * w), color=SOLUTIONS[True][1], fontsize=9,
                    arrowprops=dict(arrowstyle="->", color=SOLUTIONS[True][1]))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel(ylabel)
    ax.set_xlim(-bar.L, bar.L)
    ax.set_title(f"exact solution at t = {t_c:.3g} L/c$_e$ = {t:.4g} s (v = {bar.v:.3g} mm/s)" + _regime_note(bar),
                 fontsize=10)
    ax.legend(loc="best", fontsize=9)
    return _save(fig, path)


def exact_energies_png(bar, path: str | Path, n: int = 201) -> Path:
    """Energies per mm^2 of both exact solutions against t/(L/c_e) over the window [0, 2], one panel each."""
    tau = np.linspace(0.0, 2.0, n)
    fig = Figure(figsize=(10.0, 4.2), dpi=DPI, layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (soft, (label, _, _)) in zip(axes, SOLUTIONS.items()):
        rows = [bar.energies(min(s * bar.t_star, bar.t_end), softening=soft) for s in tau]
        for key, (elabel, colour) in ENERGIES.items():
            y = np.array([r[key] for r in rows])
            ax.plot(tau, y, color=colour, lw=1.8, ls="--" if key == "dissipated" else "-", label=elabel)
        total = np.array([r["kinetic"] + r["elastic"] + r["dissipated"] for r in rows])
        ax.plot(tau, total, color="0.6", lw=4, alpha=0.35, zorder=0, label="K + U + D")
        ax.axvline(1.0, color="0.5", lw=0.8, ls=":")
        ax.text(1.02, 0.95, "t* = L/c$_e$", transform=ax.get_xaxis_transform(), fontsize=8, color="0.4")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0, 2)
        ax.set_xlabel("t / (L/c$_e$) [-]")
        ax.set_title(label, fontsize=10)
        ax.legend(loc="upper left", fontsize=8)
    axes[0].set_ylabel("energy per unit cross-section [mJ/mm$^2$]")
    fig.suptitle(f"exact solutions, v = {bar.v:.3g} mm/s: W = K + U, D = 0 in both "
                 "((b): the softening zone has zero width)" + _regime_note(bar), fontsize=10)
    return _save(fig, path)


def exact_figures(out_dir: str | Path, cfg=None, t_over_tc: float = 1.5) -> list[Path]:
    """Figures 3-6 of the paper from the exact solutions, for ``cfg`` (default ``fe-101``): u, eps, sigma at
    t = 1.5 L/c_e and the energy histories. Returns the paths of the four PNG files written to ``out_dir``."""
    out = Path(out_dir)
    bar = _bar(cfg)
    t = t_over_tc * bar.t_star
    paths = [exact_profile_png(bar, f, t, out / f"exact_{f}.png") for f in FIELDS]
    paths.append(exact_energies_png(bar, out / "exact_energies.png"))
    return paths


# -- runs: SPH experiments and any list of results --------------------------------------------------------------


def run_label(res) -> str:
    """'3D, dp = 0.995 mm, lambda = 1.3, h = 1.29 mm' (SPH) or 'FE, n = 101, dx = 1.98 mm'."""

    cfg = res.config
    d = derive(cfg)
    if cfg.solver.method == "fe":
        return f"FE, n = {cfg.geometry.n_x}, dx = {d.dp:.3g} mm"
    return f"{cfg.geometry.dimension}D, dp = {d.dp:.3g} mm, $\\lambda$ = {d.lam:.3g}, h = {d.h:.3g} mm"


def _exact_bar(results):
    return Bar.from_config(results[0].config)


def centre_stress_strain_png(results, path, title: str = "", log_strain: bool = False) -> Path:
    """Stress against strain of the centre point over the run, with the material's loading curve
    (the paper's Figs. 11, 18, 25, 32); left the whole run (``log_strain`` for FE, whose central element strains
    to many times eps_f), right a zoom on 0 <= eps <= 1.5 eps_f."""

    cfg = results[0].config
    d = derive(cfg)
    m = cfg.material
    fig = Figure(figsize=(11, 4.2), dpi=DPI, layout="constrained")
    axs = fig.subplots(1, 2)
    e_law = np.linspace(0, m.eps_f, 200)
    for ax, zoom in zip(axs, (False, True)):
        ax.grid(True, alpha=0.3)
        for r in results:
            ax.plot(r.history["centre_strain"], r.history["centre_stress"], lw=1.1, label=run_label(r))
        ax.plot(e_law, law_from_material(m).softening_curve(e_law, d.M), "k--", lw=1, label="material law (loading)")
        ax.set_xlabel("strain at the centre $\\varepsilon_x$ [-]")
        ax.set_ylabel("stress at the centre $\\sigma_x$ [MPa]")
        if zoom:
            ax.set_xlim(0, 1.5 * m.eps_f)
            ax.set_title("zoom, 0 <= eps <= 1.5 eps_f", fontsize=9)
        else:
            if log_strain:
                ax.set_xscale("log")
                ax.set_xlim(1e-3, None)
            ax.set_title(title or "centre point, whole run", fontsize=9)
    axs[0].legend(fontsize=7)
    return _save(fig, path)


def profile_png(results, field: str, path, title: str = "", exact: bool = True, xlim=None,
                per_cell: bool = False) -> Path:
    """A field along the bar axis at the report time for each run, with the exact local solution
    (u, eps, sigma: the paper's Figs. 13-15, 20-22, 27-29, 34-36; omega: Figs. 12, 19, 26, 33).
    ``per_cell`` draws a value per element as a step (FE strain, stress, damage)."""
    labels = {"u": "displacement u [mm]", "eps": "strain $\\varepsilon_x$ [-]", "sigma": "stress $\\sigma_x$ [MPa]",
              "omega": "damage $\\omega$ [-]"}
    fig, ax = _figure(8, 4.4)
    t_c = results[0].config.output.report_time
    if exact and field in FIELDS:
        bar = _exact_bar(results)
        t = t_c * bar.t_star
        x = _profile_x(bar, t)
        ax.plot(x, bar.fields(x, t)[FIELDS[field][0]], "k-", lw=2, alpha=0.5,
                label="exact, local (Bazant & Belytschko, uniaxial strain)")
    for r in results:
        p = r.report
        label = run_label(r) + (f" (max {p[field].max():.3g})" if field == "eps" else "")
        if per_cell and field != "u":
            ax.step(p["x"], p[field], where="mid", lw=1, label=label)
        else:
            ax.plot(p["x"], p[field], "-", lw=1, marker=".", ms=2.5, label=label)
    if field == "eps":
        m = results[0].config.material
        ax.set_ylim(-0.005, max(2.2 * m.eps_f, 0.01))
        title = (title + "\n" if title else "") + "the exact local strain has a Dirac delta at x = 0 (clipped)"
    if xlim is not None:
        ax.set_xlim(*xlim)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel(labels[field])
    ax.set_title(title or f"{field} at t = {t_c:g} L/c$_e$", fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, path)


def internal_energy_png(results, path, title: str = "") -> Path:
    """Internal energy (elastic + dissipated by damage) against t/(L/c_e), dotted: dissipated by damage,
    dashed: numerical dissipation (viscosity + stabilisation) (the paper's Figs. 16, 23, 30, 37)."""
    fig, ax = _figure(8, 4.4)
    bar = _exact_bar(results)
    tt = np.linspace(0, 2.0, 201)
    ax.plot(tt, [bar.energies(x * bar.t_star)["elastic"] for x in tt], "k-", lw=2, alpha=0.5,
            label="exact, local: elastic = internal (no dissipation)")
    for r in results:
        h = r.history
        line, = ax.plot(h["time_c"], h["elastic"] + h["dissipated_damage"], lw=1.2, label=run_label(r))
        ax.plot(h["time_c"], h["dissipated_damage"], ":", lw=1, color=line.get_color())
        ax.plot(h["time_c"], h["dissipated_viscosity"] + h["stabilisation_work"], "--", lw=0.8,
                color=line.get_color())
    ax.set_xlabel("t / (L/c$_e$)")
    ax.set_ylabel("energy [mJ per mm$^2$ of cross-section]")
    ax.set_title(title or "internal energy; dotted: dissipated by damage; dashed: numerical", fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, path)


def damage_history_png(results, path, title: str = "") -> Path:
    """Peak damage and width_half against t/(L/c_e), one curve per run."""
    fig = Figure(figsize=(11, 4.0), dpi=DPI, layout="constrained")
    axs = fig.subplots(1, 2)
    for r in results:
        h = r.history
        axs[0].plot(h["time_c"], h["peak_damage"], lw=1.1, label=run_label(r))
        axs[1].plot(h["time_c"], h["width_half"], lw=1.1, label=run_label(r))
    for ax, lab in zip(axs, ("peak damage [-]", "width_half [mm]")):
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t / (L/c$_e$)")
        ax.set_ylabel(lab)
    axs[0].set_title(title or "peak damage", fontsize=9)
    axs[1].set_title("length of the bar axis where omega > half its peak", fontsize=9)
    axs[0].legend(fontsize=7)
    return _save(fig, path)


def particles_png(runs, path, time_c: float = 1.5, half_window: float = 15.0, title: str = "") -> Path:
    """3D particles near the centre coloured by damage, one panel per run (the paper's Figs. 24, 31, 38).

    ``runs``: list of (label, particles.vtkhdf path). Shown: the particles of the mid-plane z ~ 0 within
    |x| < ``half_window`` mm, in their current positions, at the output time closest to ``time_c``.
    """


    fig = Figure(figsize=(10, 1.2 + 1.5 * len(runs)), dpi=DPI, layout="constrained")
    axs = np.atleast_1d(fig.subplots(len(runs), 1, sharex=True))
    sc = None
    for ax, (label, vpath) in zip(axs, runs):
        snaps = read_vtkhdf(vpath)
        k = int(np.argmin([abs(s[1].get("time_c", np.inf) - time_c) for s in snaps])) if snaps else 0
        f = snaps[k][1]
        X = f["X"]
        pos = X + f["u"]
        zs = np.unique(X[:, 2])
        z0 = zs[np.argmin(np.abs(zs))]  # the lattice plane nearest the axis
        sel = (np.abs(X[:, 2] - z0) < 1e-9 * max(1.0, float(np.ptp(X[:, 0])))) & (np.abs(X[:, 0]) < half_window)
        sc = ax.scatter(pos[sel, 0], pos[sel, 1], c=f["omega"][sel], s=10, cmap=colormaps["inferno_r"], vmin=0,
                        vmax=1, edgecolors="none")
        ax.set_aspect("equal")
        ax.set_ylabel("y [mm]")
        ax.set_title(label, fontsize=8)
    axs[-1].set_xlabel("x [mm] (current position)")
    if sc is not None:
        fig.colorbar(sc, ax=list(axs), label="damage $\\omega$ [-]", shrink=0.8)
    if title:
        fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def strain_strips_png(results, path, title: str = "") -> Path:
    """Strain along the bar at the report time as one colour strip per run, whole bar and |x| < 12 mm (the
    paper's Fig. 17); colours clipped at eps_f. Cells are the FE elements (1D profiles of any run: the cells
    between the midpoints of the profile points)."""
    cfg0 = results[0].config
    eps_f = cfg0.material.eps_f
    t_rep = cfg0.output.report_time
    L = cfg0.geometry.length / 2
    fig = Figure(figsize=(12, 0.8 + 0.7 * len(results)), dpi=DPI, layout="constrained")
    axs = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    mappable = None
    for ax, xlim in zip(axs, ((-L, L), (-12.0, 12.0))):
        for k, r in enumerate(results):
            x = np.asarray(r.report["x"])
            edges = np.concatenate([[-L], 0.5 * (x[1:] + x[:-1]), [L]])
            mappable = ax.pcolormesh(edges, [k, k + 0.8], np.asarray(r.report["eps"])[None, :], cmap="viridis",
                                     vmin=0.0, vmax=eps_f, shading="flat")
        ax.set_yticks([k + 0.4 for k in range(len(results))])
        ax.set_yticklabels([run_label(r) for r in results] if ax is axs[0] else [], fontsize=8)
        ax.set_xlim(*xlim)
        ax.set_xlabel("x [mm]")
    axs[0].set_title(title or f"strain at t = {t_rep:g} L/c_e (colour clipped at eps_f = {eps_f:g})", fontsize=9)
    axs[1].set_title("zoom |x| < 12 mm", fontsize=9)
    fig.colorbar(mappable, ax=list(axs), label="eps [-]", extend="max")
    return _save(fig, path)


# -- nonlocal solution and SPH against it -------------------------------------------------------------------------


def nonlocal_objectivity_png(series: dict[int, dict[str, list[float]]], path, time_c: float = 1.5,
                             title: str = "") -> Path:
    """Dissipated damage energy (left) and width_half (right) at ``time_c`` L/c_e against l, one curve per mesh.

    ``series``: elements -> {"l": lengths [mm], "dissipated_damage": [mJ/mm^2], "width_half": [mm]}."""
    fig = Figure(figsize=(11, 4.2), dpi=DPI, layout="constrained")
    axs = fig.subplots(1, 2, sharex=True)
    styles = ("-", "--", ":", "-.")
    lo, hi = np.inf, 0.0
    for k, (n, s) in enumerate(sorted(series.items())):
        ell = np.asarray(s["l"], dtype=float)
        lo, hi = min(lo, float(ell.min())), max(hi, float(ell.max()))
        order = np.argsort(ell)
        for ax, key in zip(axs, ("dissipated_damage", "width_half")):
            ax.plot(ell[order], np.asarray(s[key], dtype=float)[order], ls=styles[k % len(styles)], marker="o",
                    ms=3, lw=1.3, label=f"{n} elements (dx = {200.0 / n:.3g} mm)")
    for ax, lab in zip(axs, ("dissipated by damage [mJ/mm$^2$]", "width_half [mm]")):
        ax.grid(True, alpha=0.3)
        ax.set_xscale("log")
        ticks = [t for t in (0.25, 0.5, 1, 2, 4, 8, 16, 32) if lo / 1.01 <= t <= hi * 1.01]
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.set_xticks([], minor=True)
        ax.set_xlabel("characteristic length l [mm] (gauss weight, l its standard deviation)")
        ax.set_ylabel(lab)
    axs[0].set_title(title or f"nonlocal FE at t = {time_c:g} L/c$_e$: curves on top of each other = objective",
                     fontsize=9)
    axs[1].set_title("length of the bar axis where omega > half its peak", fontsize=9)
    axs[0].legend(fontsize=8)
    return _save(fig, path)


def dissipation_elements_png(local: dict[int, float], nonlocal_fe: dict[float, dict[int, float]], path,
                             time_c: float = 1.5) -> Path:
    """Dissipated damage energy at ``time_c`` against the number of elements: local FE (left; ``local``:
    elements -> energy) and nonlocal FE (right; ``nonlocal_fe``: l [mm] -> {elements -> energy}), same axes."""
    fig = Figure(figsize=(11, 4.2), dpi=DPI, layout="constrained")
    axs = fig.subplots(1, 2, sharey=True, sharex=True)
    if local:
        n = sorted(local)
        axs[0].plot(n, [local[k] for k in n], "ko-", lw=1.3, ms=4, label="local FE")
    for k, (ell, runs) in enumerate(sorted(nonlocal_fe.items())):
        n = sorted(runs)
        axs[1].plot(n, [runs[j] for j in n], marker="os^v"[k % 4], color=f"C{k}", lw=1.3, ms=4,
                    label=f"nonlocal FE, l = {ell:g} mm")
    for ax, t in zip(axs, ("local FE: the damage localises in one element, its energy falls with dx",
                           "nonlocal FE (gauss): the energy is set by l, not by the mesh")):
        ax.grid(True, alpha=0.3)
        ax.set_xscale("log")
        ax.set_xlabel("number of elements")
        ax.set_title(t, fontsize=9)
        ax.legend(fontsize=8)
        ax.set_ylim(bottom=0)
    axs[0].set_ylabel(f"dissipated by damage at t = {time_c:g} L/c$_e$ [mJ/mm$^2$]")
    return _save(fig, path)


def mapping_png(fits: dict, path, title: str = "") -> Path:
    """The calibrated l against h, one marker per run (circles 1D, squares 3D), with the least-squares fit
    l = a h + b dp + c drawn as one line per particle spacing dp of the runs.

    ``fits``: dimension -> {"h": [...], "dp": [...], "l": [...], "fit": {"a", "b", "c", "residual_std"}} (the
    dicts of a mapping document)."""
    fig, ax = _figure(8, 5)
    markers = {1: "o", 2: "^", 3: "s"}
    hmax = 0.0
    for k, (dim, f) in enumerate(sorted(fits.items(), key=lambda kv: int(kv[0]))):
        dim = int(dim)
        h, dp, ell = (np.asarray(f[key], dtype=float) for key in ("h", "dp", "l"))
        a, b, c, s = (f["fit"][key] for key in ("a", "b", "c", "residual_std"))
        colour = f"C{k}"
        ax.scatter(h, ell, marker=markers.get(dim, "D"), s=36, color=colour, zorder=3,
                   label=f"{dim}D runs; fit l = {a:.3f} h {b:+.3f} dp {c:+.3f} mm (residual std {s:.2g} mm)")
        hmax = max(hmax, float(h.max()))
        hh = np.linspace(0.9 * h.min(), 1.1 * h.max(), 20)
        for j, d in enumerate(np.unique(np.round(dp, 9))):
            ax.plot(hh, a * hh + b * d + c, color=colour, lw=1, ls=("-", "--", ":", "-.")[j % 4], alpha=0.8,
                    label=f"{dim}D fit at dp = {d:.3g} mm")
    if hmax > 0:
        hh = np.array([0.0, 1.1 * hmax])
        ax.plot(hh, hh, color="0.6", lw=0.8, ls=":", label="l = h")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("SPH smoothing length h [mm]")
    ax.set_ylabel("calibrated characteristic length l [mm]")
    ax.set_title(title or "the mapping: l of the nonlocal FE bar that dissipates as the SPH run, against h",
                 fontsize=9)
    ax.legend(fontsize=7)
    return _save(fig, path)


def sph_nonlocal_png(runs, path, title: str = "", time_c: float | None = None, omega_xlim=(-25.0, 25.0)) -> Path:
    """SPH strain (left, whole bar) and damage (right, near the centre) at ``time_c`` L/c_e (default: the
    report time), each run beside the nonlocal FE profile at its calibrated l (dashed, same colour) and the
    exact local solution (black).

    ``runs``: list of (SPH Result, nonlocal FE Result, l [mm]); the FE result may be None (no calibration)."""
    if not runs:
        raise ValueError("sph_nonlocal_png needs at least one run")
    cfg0 = runs[0][0].config
    t_c = cfg0.output.report_time if time_c is None else time_c
    fig = Figure(figsize=(12, 4.6), dpi=DPI, layout="constrained")
    axs = fig.subplots(1, 2)
    bar = Bar.from_config(cfg0)
    t = t_c * bar.t_star
    x = _profile_x(bar, t)
    axs[0].plot(x, bar.fields(x, t)[2], "k-", lw=2, alpha=0.45, label="exact, local (Dirac delta at x = 0 not drawn)")
    axs[1].plot([0, 0], [0, 1], "k-", lw=2, alpha=0.45, label="exact, local: omega = 1 at x = 0 only (zero width)")
    eps_top = 0.0
    for k, (sph, fe, ell) in enumerate(runs):
        colour = f"C{k % 10}"
        p = sph.profile_at(t_c)
        axs[0].plot(p["x"], p["eps"], "-", color=colour, lw=1, marker=".", ms=2.5, label="SPH " + run_label(sph))
        axs[1].plot(p["x"], p["omega"], "-", color=colour, lw=1, marker=".", ms=2.5, label="SPH " + run_label(sph))
        eps_top = max(eps_top, float(np.max(p["eps"])))
        if fe is not None:
            q = fe.profile_at(t_c)
            lab = f"nonlocal FE, l = {ell:.3g} mm ({len(q['x'])} elements)"
            axs[0].plot(q["x"], q["eps"], "--", color=colour, lw=1.2, label=lab)
            axs[1].plot(q["x"], q["omega"], "--", color=colour, lw=1.2, label=lab)
            eps_top = max(eps_top, float(np.max(q["eps"])))
    m = cfg0.material
    axs[0].set_ylim(-0.005, max(1.1 * eps_top, 2.2 * (m.eps_f or 0.0), 0.01))
    axs[0].set_xlim(-bar.L, bar.L)
    axs[1].set_xlim(*omega_xlim)
    axs[1].set_ylim(-0.02, 1.05)
    for ax, lab in zip(axs, ("strain $\\varepsilon_x$ [-]", "damage $\\omega$ [-]")):
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel(lab)
        ax.legend(fontsize=6)
    axs[0].set_title(f"strain at t = {t_c:g} L/c$_e$, whole bar", fontsize=9)
    axs[1].set_title(f"damage at t = {t_c:g} L/c$_e$, near the centre", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=9)
    return _save(fig, path)
