"""Figures (matplotlib without pyplot: each figure is a ``matplotlib.figure.Figure`` drawn by the Agg canvas).

Organisation: one small function per figure, ``<name>_png(..., path) -> Path``, writes one PNG and returns its
path; ``*_figures(out_dir) -> list[Path]`` functions group the figures of one topic. The style, the figure and
its atomic save are :mod:`tlsph.viz.style`'s. Inside ``with plots.formats("pdf")`` (or ``"svg"``; ``tlsph
reproduce --format``) every figure is also written in that format beside its PNG, same name, other suffix (the
report embeds the PNG).

House style, the same in every figure (applied to every text of a figure when it is saved, :func:`house`): times
in units of L/c$_e$ (axis label ``t / (L/c$_e$) [-]``), velocities as ``1e5 mm/s``, energies per unit
cross-section in mJ/mm$^2$, Greek symbols for lambda, omega, eps_i and eps_f; titles wrapped to their panel, never
clipped; every line in a legend, and legends below the axes (off the data); a log axis where a quantity spans
decades (the centre strain of a softening run, the strain profiles: symmetric log above eps_f).

Exact solution (Section 2.3 of the paper, ``docs/theory.md``):

* :func:`exact_profile_png`: u, eps or sigma along the bar at one time, elastic (a) and local softening (b)
  (the paper's Figures 3-5);
* :func:`exact_energies_png`: external work, kinetic, elastic and dissipated energy against t/(L/c_e) over the
  window [0, 2] for both solutions (Figure 6);
* :func:`exact_figures`: all four for a config (default: ``fe-101``, the Table 4-1 material at 1e5 mm/s).

Nonlocal solution and SPH against it (issue 14; the data are plain numbers, dicts and Results, so this module
needs no :mod:`tlsph.paper.calibrate`):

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

from contextlib import contextmanager
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text

from tlsph.config import derive, load_config
from tlsph.io.vtk import read_vtkhdf
from tlsph.physics.damage import law_from_material
from tlsph.problem.analytic import Bar
from tlsph.problem.methods import method_of
from tlsph.io.figure import DPI, FORMATS, figure, save_figure
from tlsph.viz.style import (
    ENERGY_UNIT, EXACT_INDEX, FIELDS, TIME_LABEL, ZOOM_HALF, exact_x, figure_and_axes, grid, house, legend_below,
    strain_axis, velocity_text, visible_len,
)

SOLUTIONS = {False: ("(a) elastic", "C0", "-"), True: ("(b) local softening", "C3", "--")}
ENERGIES = {  # key of Bar.energies, label, colour
    "external_work": ("external work W", "k"),
    "kinetic": ("kinetic K", "C0"),
    "elastic": ("elastic U", "C2"),
    "dissipated": ("dissipated D", "C3"),
}
EXACT_LOCAL = "exact, local (Bazant & Belytschko, uniaxial strain)"

_ALSO: list[str] = []  # formats written beside each PNG (the block of :func:`formats`)


@contextmanager
def formats(fmt: str | None = "png"):
    """Within the block every figure is written as PNG and, for ``fmt`` = ``"pdf"`` or ``"svg"``, also in that
    format beside it (same path, other suffix); ``"png"`` or None: PNG only."""
    if fmt is not None and fmt not in FORMATS:
        raise ValueError(f"figure format {fmt!r}: one of {', '.join(FORMATS)}")
    old = list(_ALSO)
    _ALSO[:] = [] if fmt in (None, "png") else [fmt]
    try:
        yield
    finally:
        _ALSO[:] = old


# -- house style -------------------------------------------------------------------------------------------------


def _wrap(text: str, width_in: float, fontsize: float = 9) -> str:
    """``text`` (house style) broken into lines that fit ``width_in`` inches at ``fontsize``; never inside $...$."""
    n = max(24, int(width_in * 13.0 * 9.0 / fontsize))
    out = []
    for line in house(text).split("\n"):
        parts = line.split("$")
        for i in range(1, len(parts), 2):
            parts[i] = parts[i].replace(" ", "\0")
        cur = ""
        for word in "$".join(parts).split(" "):
            if cur and visible_len(cur + " " + word) > n:
                out.append(cur)
                cur = word
            else:
                cur = f"{cur} {word}" if cur else word
        out.append(cur)
    return "\n".join(out).replace("\0", " ")


def _title(ax, text: str, fontsize: float = 9) -> None:
    fig = ax.get_figure()
    ax.set_title(_wrap(text, ax.get_position().width * fig.get_figwidth(), fontsize), fontsize=fontsize)


def _suptitle(fig, text: str, fontsize: float = 10) -> None:
    if text:
        fig.suptitle(_wrap(text, 0.95 * fig.get_figwidth(), fontsize), fontsize=fontsize)


def _save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as PNG to ``path`` (and in the format of :func:`formats` beside it), every text in the house
    style."""
    for t in fig.findobj(Text):
        s = t.get_text()
        if s:
            t.set_text(house(s))
    return save_figure(fig, path, DPI, tuple(_ALSO))


def _fit_height(fig, axs, ratio: float, steps: int = 12) -> None:
    """Set the height of a figure of stacked panels so that each panel's box has height/width ``ratio`` (the data's
    aspect: equal scales on both axes) while filling its slot: no empty canvas beside or between them."""
    width = fig.get_figwidth()

    def box(h):
        fig.set_size_inches(width, h)
        fig.draw_without_rendering()
        pos = axs[0].get_position()
        return pos.height * h / (pos.width * width)

    lo, hi = 0.2 * fig.get_figheight(), 3.0 * fig.get_figheight()
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if box(mid) > ratio:
            hi = mid
        else:
            lo = mid
    box(0.5 * (lo + hi))


def _bar(cfg):
    return Bar.from_config(load_config("fe-101") if cfg is None else cfg)


def _regime_note(bar) -> str:
    """A second title line when (b) is drawn for a damage material whose continuum would not soften."""
    if bar.eps_i is None or bar.softens:
        return ""
    return (f"\n(b) for comparison only: v/c$_e$ = {bar.v / bar.c:.4f}, 2v/c$_e$ = {2 * bar.v / bar.c:.4f} "
            f"against $\\varepsilon_i$ = {bar.eps_i:g}: this bar does not soften as (b)")


# -- exact solution -------------------------------------------------------------------------------------------


def exact_profile_png(bar, field: str, t: float, path: str | Path) -> Path:
    """One field (``u``, ``eps`` or ``sigma``) of both exact solutions along the bar at time t [s]."""
    idx, ylabel = EXACT_INDEX[field], FIELDS[field]
    x = exact_x(bar, t, (False, True))
    fig, ax = figure_and_axes()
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
    _title(ax, f"exact solution at t = {t_c:.3g} L/c$_e$ = {t:.4g} s (v = {velocity_text(bar.v)})"
           + _regime_note(bar), fontsize=10)
    legend_below(fig, [ax], fontsize=9)
    return _save(fig, path)


def exact_energies_png(bar, path: str | Path, n: int = 201) -> Path:
    """Energies per mm^2 of both exact solutions against t/(L/c_e) over the window [0, 2], one panel each."""
    tau = np.linspace(0.0, 2.0, n)
    fig = figure(10.0, 4.2)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (soft, (label, _, _)) in zip(axes, SOLUTIONS.items()):
        rows = [bar.energies(min(s * bar.t_star, bar.t_end), softening=soft) for s in tau]
        for key, (elabel, colour) in ENERGIES.items():
            y = np.array([r[key] for r in rows])
            ax.plot(tau, y, color=colour, lw=1.8, ls="--" if key == "dissipated" else "-", label=elabel)
        total = np.array([r["kinetic"] + r["elastic"] + r["dissipated"] for r in rows])
        ax.plot(tau, total, color="0.6", lw=4, alpha=0.35, zorder=0, label="K + U + D")
        ax.axvline(1.0, color="0.5", lw=0.8, ls=":", label="t* = L/c$_e$: the two waves meet at the centre")
        grid(ax)
        ax.set_xlim(0, 2)
        ax.set_xlabel(TIME_LABEL)
        _title(ax, label, fontsize=10)
    axes[0].set_ylabel(f"energy per unit cross-section [{ENERGY_UNIT}]")
    _suptitle(fig, f"exact solutions, v = {velocity_text(bar.v)}: W = K + U, D = 0 in both "
              "((b): the softening zone has zero width)" + _regime_note(bar))
    legend_below(fig, axes, fontsize=9)
    return _save(fig, path)


def exact_figures(out_dir: str | Path, cfg=None, t_over_tc: float = 1.5) -> list[Path]:
    """Figures 3-6 of the paper from the exact solutions, for ``cfg`` (default ``fe-101``): u, eps, sigma at
    t = 1.5 L/c_e and the energy histories. Returns the paths of the four PNG files written to ``out_dir``."""
    out = Path(out_dir)
    bar = _bar(cfg)
    t = t_over_tc * bar.t_star
    paths = [exact_profile_png(bar, f, t, out / f"exact_{f}.png") for f in EXACT_INDEX]
    paths.append(exact_energies_png(bar, out / "exact_energies.png"))
    return paths


# -- runs: SPH experiments and any list of results --------------------------------------------------------------


def run_label(res) -> str:
    """'3D, dp = 0.995 mm, lambda = 1.3, h = 1.29 mm' (SPH) or 'FE, n = 101, dx = 1.98 mm'."""

    cfg = res.config
    return method_of(cfg.solver.method).run_label(cfg.geometry.dimension, cfg.geometry.n_x, derive(cfg))


def _exact_bar(results):
    return Bar.from_config(results[0].config)


def centre_stress_strain_png(results, path, title: str = "", log_strain: bool | None = None) -> Path:
    """Stress against strain of the centre point over the run, with the material's loading curve
    (the paper's Figs. 11, 18, 25, 32); left the whole run, right a zoom on 0 <= eps <= 1.5 eps_f. The strain
    axis of the whole run is logarithmic when ``log_strain``, or (None) when the centre strains to more than ten
    times eps_f (FE's central element and SPH's centre particle both do in a softening run)."""

    cfg = results[0].config
    d = derive(cfg)
    m = cfg.material
    eps_max = max((float(np.max(r.history["centre_strain"])) for r in results if len(r.history["centre_strain"])),
                  default=0.0)
    eps_f = m.eps_f or eps_max or 1.0
    if log_strain is None:
        log_strain = eps_max > 10 * eps_f
    fig = figure(11, 4.2)
    axs = fig.subplots(1, 2)
    e_law = np.linspace(0, eps_f, 200)
    for ax, zoom in zip(axs, (False, True)):
        grid(ax)
        for k, r in enumerate(results):
            ax.plot(r.history["centre_strain"], r.history["centre_stress"], lw=1.1, color=f"C{k % 10}",
                    label=run_label(r))
        ax.plot(e_law, law_from_material(m).softening_curve(e_law, d.M), "k--", lw=1, label="material law (loading)")
        ax.set_xlabel("strain at the centre $\\varepsilon_x$ [-]" + (" (log axis)" if log_strain and not zoom
                                                                     else ""))
        ax.set_ylabel("stress at the centre $\\sigma_x$ [MPa]")
        if zoom:
            ax.set_xlim(0, 1.5 * eps_f)
            _title(ax, "zoom, 0 <= $\\varepsilon_x$ <= 1.5 eps_f")
        else:
            if log_strain:
                ax.set_xscale("log")
                ax.set_xlim(1e-3, None)
            _title(ax, "whole run" + (", log strain axis" if log_strain else ""))
    _suptitle(fig, title or "centre point")
    legend_below(fig, axs)
    return _save(fig, path)


def profile_png(results, field: str, path, title: str = "", exact: bool = True, xlim=None,
                per_cell: bool = False) -> Path:
    """A field along the bar axis at the report time for each run, with the exact local solution
    (u, eps, sigma: the paper's Figs. 13-15, 20-22, 27-29, 34-36; omega: Figs. 12, 19, 26, 33).
    ``per_cell`` draws a value per element as a step (FE strain, stress, damage). The strain axis is linear
    below eps_f and logarithmic above (the localised peak is tens of eps_f), see :func:`strain_axis`."""
    fig, ax = figure_and_axes(8, 4.4)
    t_c = results[0].config.output.report_time
    if exact and field in EXACT_INDEX:
        bar = _exact_bar(results)
        t = t_c * bar.t_star
        x = exact_x(bar, t, (False, True))
        name = EXACT_LOCAL if bar.softens or bar.eps_i is None else "exact (elastic: this bar does not soften)"
        ax.plot(x, bar.fields(x, t)[EXACT_INDEX[field]], "k-", lw=2, alpha=0.5,
                label=name + ("; its Dirac delta at x = 0 is not drawn" if field == "eps" and bar.softens else ""))
    top, low = 0.0, 0.0
    for k, r in enumerate(results):
        p = r.report
        label = run_label(r) + (f" (max {p[field].max():.3g})" if field == "eps" else "")
        top, low = max(top, float(np.max(p[field]))), min(low, float(np.min(p[field])))
        if per_cell and field != "u":
            ax.step(p["x"], p[field], where="mid", lw=1, color=f"C{k % 10}", label=label)
        else:
            ax.plot(p["x"], p[field], "-", lw=1, marker=".", ms=2.5, color=f"C{k % 10}", label=label)
    if field == "eps":
        strain_axis(ax, results[0].config.material.eps_f, top, 1.2 * low)
    if xlim is not None:
        ax.set_xlim(*xlim)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel(FIELDS[field])
    _title(ax, (title or f"{field} at t = {t_c:g} L/c$_e$") + artefact_note(results, field))
    legend_below(fig, [ax])
    return _save(fig, path)


def artefact_note(results, field: str) -> str:
    """The numerical artefacts a strain or stress profile of these runs shows, as a second title line ("" for
    other fields): the ringing behind the unloading fronts (FE and SPH) and, in SPH, the spikes at the first free
    particles next to the driven end layers."""
    if field not in ("eps", "sigma") or not results:
        return ""
    layers = any(method_of(r.config.solver.method).driven_layers for r in results)
    return ("\nnumerical artefacts: the ringing behind the unloading fronts (dispersion of the discrete fronts)"
            + ("; the spikes next to the driven ends (boundary layers)" if layers else ""))


def internal_energy_png(results, path, title: str = "") -> Path:
    """Internal energy (elastic + dissipated by damage) against t/(L/c_e), dotted: dissipated by damage,
    dashed: numerical dissipation (viscosity + stabilisation) (the paper's Figs. 16, 23, 30, 37); colour: the
    run, line style: the quantity (both in the legend)."""
    fig, ax = figure_and_axes(8, 4.4)
    bar = _exact_bar(results)
    tt = np.linspace(0, 2.0, 201)
    ax.plot(tt, [bar.energies(x * bar.t_star)["elastic"] for x in tt], "k-", lw=2, alpha=0.5,
            label="exact, local: elastic = internal (no dissipation)")
    for k, r in enumerate(results):
        h = r.history
        colour = f"C{k % 10}"
        ax.plot(h["time_c"], h["elastic"] + h["dissipated_damage"], lw=1.2, color=colour, label=run_label(r))
        ax.plot(h["time_c"], h["dissipated_damage"], ":", lw=1, color=colour)
        ax.plot(h["time_c"], h["dissipated_viscosity"] + h["stabilisation_work"], "--", lw=0.8, color=colour)
    styles = [(Line2D([], [], color="0.3", lw=1.2), "solid: internal = elastic + dissipated by damage"),
              (Line2D([], [], color="0.3", lw=1, ls=":"), "dotted: dissipated by damage"),
              (Line2D([], [], color="0.3", lw=0.8, ls="--"),
               "dashed: numerical dissipation (viscosity + stabilisation)")]
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(f"energy per unit cross-section [{ENERGY_UNIT}]")
    _title(ax, title or "internal energy")
    legend_below(fig, [ax], extra=styles)
    return _save(fig, path)


def damage_history_png(results, path, title: str = "") -> Path:
    """Peak damage and width_half against t/(L/c_e), one curve per run."""
    fig = figure(11, 4.0)
    axs = fig.subplots(1, 2)
    for k, r in enumerate(results):
        h = r.history
        axs[0].plot(h["time_c"], h["peak_damage"], lw=1.1, color=f"C{k % 10}", label=run_label(r))
        axs[1].plot(h["time_c"], h["width_half"], lw=1.1, color=f"C{k % 10}", label=run_label(r))
    for ax, lab in zip(axs, ("peak damage [-]", "width_half [mm]")):
        grid(ax)
        ax.set_xlabel(TIME_LABEL)
        ax.set_ylabel(lab)
    _title(axs[0], "peak damage along the bar")
    _title(axs[1], "width_half: the length where omega > half its peak")
    _suptitle(fig, title)
    legend_below(fig, axs)
    return _save(fig, path)


def particles_png(runs, path, time_c: float = 1.5, half_window: float = ZOOM_HALF, title: str = "") -> Path:
    """3D particles near the centre coloured by damage, one panel per run (the paper's Figs. 24, 31, 38).

    ``runs``: list of (label, particles.vtkhdf path). Shown: the particles of the mid-plane z ~ 0 within
    |x| < ``half_window`` mm, in their current positions, at the output time closest to ``time_c``, as discs of
    about their spacing with a dark rim (undamaged particles too). The figure's height follows the section, so
    the panels have no empty canvas."""
    panels = []
    for label, vpath in runs:
        snaps = read_vtkhdf(vpath)
        k = int(np.argmin([abs(s[1].get("time_c", np.inf) - time_c) for s in snaps])) if snaps else 0
        f = snaps[k][1]
        X = f["X"]
        pos = X + f["u"]
        zs = np.unique(X[:, 2])
        z0 = zs[np.argmin(np.abs(zs))]  # the lattice plane nearest the axis
        sel = (np.abs(X[:, 2] - z0) < 1e-9 * max(1.0, float(np.ptp(X[:, 0])))) & (np.abs(X[:, 0]) < half_window)
        ys = np.unique(np.round(X[sel, 1], 9))
        dp = float(np.min(np.diff(ys))) if ys.size > 1 else 1.0
        panels.append((label, pos[sel, 0], pos[sel, 1], f["omega"][sel], dp, f.get("time_c", np.nan)))
    ymin = min((float(p[2].min()) - 0.7 * p[4] for p in panels if p[2].size), default=-1.0)
    ymax = max((float(p[2].max()) + 0.7 * p[4] for p in panels if p[2].size), default=1.0)
    pad = 0.7 * max((p[4] for p in panels), default=1.0)
    xmin = min((float(p[1].min()) for p in panels if p[1].size), default=-half_window) - pad
    xmax = max((float(p[1].max()) for p in panels if p[1].size), default=half_window) + pad
    xspan = xmax - xmin  # current positions: the discs at the window's ends are not cut
    width = 8.0  # inches; the height follows the section (_fit_height)
    panel_h = max(0.5, 6.6 * (ymax - ymin) / xspan)
    n = len(panels)
    head = 0.35 * (1 + (title.count("\n") + 1 if title else 0))
    fig = figure(width, head + n * (panel_h + 0.4) + 0.45)
    axs = np.atleast_1d(fig.subplots(n, 1, sharex=True, sharey=True))
    scs = []
    for ax, (label, x, y, omega, dp, tc) in zip(axs, panels):
        scs.append((ax.scatter(x, y, c=omega, cmap=colormaps["viridis"], vmin=0, vmax=1, edgecolors="0.15",
                               linewidths=0.4), dp))
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_ylabel("y [mm]")
        _title(ax, f"{label} (t = {tc:.3g} L/c$_e$)", fontsize=8)
    axs[-1].set_xlabel("x [mm] (current position)")
    if scs:
        fig.colorbar(scs[0][0], ax=list(axs), label="damage $\\omega$ [-]", shrink=0.9, aspect=max(10, 12 * n))
    _suptitle(fig, title, fontsize=9)
    _fit_height(fig, axs, (ymax - ymin) / xspan, steps=10)
    pts_per_mm = axs[0].get_position().width * width * 72.0 / xspan
    for sc, dp in scs:  # discs of 0.8 dp
        sc.set_sizes([(0.8 * dp * pts_per_mm) ** 2])
    return _save(fig, path)


def strain_strips_png(results, path, title: str = "") -> Path:
    """Strain along the bar at the report time as one colour strip per run, whole bar and |x| < 12 mm (the
    paper's Fig. 17); colours clipped at eps_f. Cells are the FE elements (1D profiles of any run: the cells
    between the midpoints of the profile points)."""
    cfg0 = results[0].config
    eps_f = cfg0.material.eps_f
    t_rep = cfg0.output.report_time
    L = cfg0.geometry.length / 2
    fig = figure(12, 1.0 + 0.7 * len(results))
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
    _title(axs[0], title or f"strain at t = {t_rep:g} L/c$_e$ (colour clipped at eps_f = {eps_f:g})")
    _title(axs[1], "zoom |x| < 12 mm")
    fig.colorbar(mappable, ax=list(axs), label="strain $\\varepsilon_x$ [-]", extend="max")
    return _save(fig, path)


# -- nonlocal solution and SPH against it -------------------------------------------------------------------------


def nonlocal_objectivity_png(series: dict[int, dict[str, list[float]]], path, time_c: float = 1.5,
                             title: str = "") -> Path:
    """Dissipated damage energy (left) and width_half (right) at ``time_c`` L/c_e against l, one curve per mesh.

    ``series``: elements -> {"l": lengths [mm], "dissipated_damage": [mJ/mm^2], "width_half": [mm]}."""
    fig = figure(11, 4.2)
    axs = fig.subplots(1, 2, sharex=True)
    styles = ("-", "--", ":", "-.")
    lo, hi = np.inf, 0.0
    for k, (n, s) in enumerate(sorted(series.items())):
        ell = np.asarray(s["l"], dtype=float)
        lo, hi = min(lo, float(ell.min())), max(hi, float(ell.max()))
        order = np.argsort(ell)
        for ax, key in zip(axs, ("dissipated_damage", "width_half")):
            ax.plot(ell[order], np.asarray(s[key], dtype=float)[order], ls=styles[k % len(styles)], marker="o",
                    ms=3, lw=1.3, color=f"C{k % 10}", label=f"{n} elements (dx = {200.0 / n:.3g} mm)")
    for ax, lab in zip(axs, (f"dissipated by damage [{ENERGY_UNIT}]", "width_half [mm]")):
        grid(ax)
        ax.set_xscale("log")
        ticks = [t for t in (0.25, 0.5, 1, 2, 4, 8, 16, 32) if lo / 1.01 <= t <= hi * 1.01]
        ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        ax.set_xticks([], minor=True)
        ax.set_xlabel("characteristic length l [mm] (gauss weight, l its standard deviation)")
        ax.set_ylabel(lab)
    _title(axs[0], "dissipated by damage")
    _title(axs[1], "width_half: the length where omega > half its peak")
    _suptitle(fig, title or f"nonlocal FE at t = {time_c:g} L/c$_e$: curves on top of each other = objective")
    legend_below(fig, axs)
    return _save(fig, path)


def dissipation_elements_png(local: dict[int, float], nonlocal_fe: dict[float, dict[int, float]], path,
                             time_c: float = 1.5) -> Path:
    """Dissipated damage energy at ``time_c`` against the number of elements: local FE (left; ``local``:
    elements -> energy) and nonlocal FE (right; ``nonlocal_fe``: l [mm] -> {elements -> energy}), same axes."""
    fig = figure(11, 4.2)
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
        grid(ax)
        ax.set_xscale("log")
        ax.set_xlabel("number of elements (log axis)")
        _title(ax, t)
        ax.set_ylim(bottom=0)
    axs[0].set_ylabel(f"dissipated by damage at t = {time_c:g} L/c$_e$ [{ENERGY_UNIT}]")
    legend_below(fig, axs)
    return _save(fig, path)


def mapping_png(fits: dict, path, title: str = "") -> Path:
    """The calibrated l against h, one marker per run (circles 1D, squares 3D), with the least-squares fit
    l = a h + b dp + c drawn as one line per particle spacing dp of the runs.

    ``fits``: dimension -> {"h": [...], "dp": [...], "l": [...], "fit": {"a", "b", "c", "residual_std"}} (the
    dicts of a mapping document)."""
    fig, ax = figure_and_axes(8, 5)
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
    _title(ax, title or "the mapping: l of the nonlocal FE bar that dissipates as the SPH run, against h")
    legend_below(fig, [ax])
    return _save(fig, path)


def sph_nonlocal_png(runs, path, title: str = "", time_c: float | None = None, omega_xlim=(-25.0, 25.0)) -> Path:
    """SPH strain (left, whole bar; linear below eps_f, logarithmic above) and damage (right, near the centre) at
    ``time_c`` L/c_e (default: the report time), each run beside the nonlocal FE profile at its calibrated l
    (dashed, same colour) and the exact local solution (black).

    ``runs``: list of (SPH Result, nonlocal FE Result, l [mm]); the FE result may be None (no calibration)."""
    if not runs:
        raise ValueError("sph_nonlocal_png needs at least one run")
    cfg0 = runs[0][0].config
    t_c = cfg0.output.report_time if time_c is None else time_c
    fig = figure(12, 4.6)
    axs = fig.subplots(1, 2)
    bar = Bar.from_config(cfg0)
    t = t_c * bar.t_star
    x = exact_x(bar, t, (False, True))
    axs[0].plot(x, bar.fields(x, t)[2], "k-", lw=2, alpha=0.45, label="exact, local strain (Dirac delta at x = 0 "
                "not drawn)")
    axs[1].plot([0, 0], [0, 1], "k-", lw=2, alpha=0.45, label="exact, local damage: omega = 1 at x = 0 only "
                "(zero width)")
    eps_top, eps_low = 0.0, 0.0
    for k, (sph, fe, ell) in enumerate(runs):
        colour = f"C{k % 10}"
        p = sph.profile_at(t_c)
        axs[0].plot(p["x"], p["eps"], "-", color=colour, lw=1, marker=".", ms=2.5, label="SPH " + run_label(sph))
        axs[1].plot(p["x"], p["omega"], "-", color=colour, lw=1, marker=".", ms=2.5, label="SPH " + run_label(sph))
        eps_top, eps_low = max(eps_top, float(np.max(p["eps"]))), min(eps_low, float(np.min(p["eps"])))
        if fe is not None:
            q = fe.profile_at(t_c)
            lab = f"nonlocal FE, l = {ell:.3g} mm ({len(q['x'])} elements)"
            axs[0].plot(q["x"], q["eps"], "--", color=colour, lw=1.2, label=lab)
            axs[1].plot(q["x"], q["omega"], "--", color=colour, lw=1.2, label=lab)
            eps_top, eps_low = max(eps_top, float(np.max(q["eps"]))), min(eps_low, float(np.min(q["eps"])))
    strain_axis(axs[0], cfg0.material.eps_f, eps_top, 1.2 * eps_low)
    axs[0].set_xlim(-bar.L, bar.L)
    axs[1].set_xlim(*omega_xlim)
    axs[1].set_ylim(-0.02, 1.05)
    for ax, lab in zip(axs, ("strain $\\varepsilon_x$ [-]", "damage $\\omega$ [-]")):
        grid(ax)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel(lab)
    _title(axs[0], f"strain at t = {t_c:g} L/c$_e$, whole bar")
    _title(axs[1], f"damage at t = {t_c:g} L/c$_e$, near the centre")
    _suptitle(fig, title, fontsize=9)
    legend_below(fig, axs)
    return _save(fig, path)
