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

Units: mm, tonne, s, N, MPa, mJ; energies per mm^2 of cross-section.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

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
    from tlsph.analytic import Bar
    from tlsph.config import load_config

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
