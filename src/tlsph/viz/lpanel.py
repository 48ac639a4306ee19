"""The figures of the L-panel study's report (issue 33; :mod:`tlsph.paper.lpanel_report` gathers their data):

* :func:`load_curves_png`: every run's load strip force against its displacement over Winkler's measured points,
  the peak of each run marked;
* :func:`damage_maps_png`: the damage of each run's last frame, one small panel per run, grouped by series, one
  colour bar, to scale, the panel's outline drawn;
* :func:`crack_paths_png`: the crack paths (the ridge of omega > 0.9) of every run on one axes, to scale;
* :func:`widths_energy_png`: the band widths and the dissipated energy against dp (sweep A), h (sweep B) and h_e
  (the FE meshes).

The inputs are plain arrays and dicts (no Result, no record), so that the figures can be drawn from constructed
data. Each run belongs to one of :data:`GROUPS` (its series in the plan); colours are shades of the group's colour
map, SPH drawn solid and FE dashed. Units: mm, N (drawn in kN), mJ (a 2D body's totals over its thickness).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tlsph.body.shapes import LPANEL_ARM
from tlsph.io.figure import figure, save_figure
from tlsph.problem.winkler import Measured
from tlsph.viz.style import FIELDS, grid, house, legend_below

GROUPS = {  # group -> (legend title, colour map, line style, peak marker)
    "sph-a": ("SPH, sweep A (h fixed, dp varied)", "Blues", "-", "o"),
    "sph-b": ("SPH, sweep B (h/dp fixed, h varied)", "Greens", "-", "o"),
    "sph-cb": ("SPH, crack band (eps_f set per h)", "Greys", "-", "v"),
    "fe-local": ("local FE", "Reds", "--", "s"),
    "fe-nonlocal": ("nonlocal FE", "Purples", "-.", "D"),
    "fe-lengths": ("nonlocal FE, grid and mapped lengths", "Oranges", ":", "^"),
}
"""The series of the study, in the order the figures draw them (the report keeps the grid's and the mapped lengths'
runs out of its figures: they are read by its calibration table)."""

OUTLINE = np.array([(0.0, 0.0), (LPANEL_ARM, 0.0), (LPANEL_ARM, LPANEL_ARM), (2 * LPANEL_ARM, LPANEL_ARM),
                    (2 * LPANEL_ARM, 2 * LPANEL_ARM), (0.0, 2 * LPANEL_ARM), (0.0, 0.0)])
"""The L panel's outline [mm] (tlsph.body.shapes.l_panel), closed."""
MARGIN = 10.0  # [mm] around the outline in the maps, so that the outline is not cut by the axes' frame


def _colours(groups: Sequence[str]) -> list:
    """A colour per entry: shades of its group's map, dark to light (0.9 to 0.45 of the map), in order of entry,
    so that the runs of one series read as one family."""
    from matplotlib import colormaps

    out, seen = [], {}
    counts = {g: list(groups).count(g) for g in set(groups)}
    for g in groups:
        k = seen.get(g, 0)
        seen[g] = k + 1
        n = counts[g]
        out.append(colormaps[GROUPS[g][1]](0.9 - 0.45 * (k / (n - 1) if n > 1 else 0.0)))
    return out


def draw_outline(ax, **kw) -> None:
    ax.plot(OUTLINE[:, 0], OUTLINE[:, 1], color=kw.pop("color", "k"), lw=kw.pop("lw", 0.8), **kw)


def _panel_axes(ax) -> None:
    ax.set_xlim(-MARGIN, 2 * LPANEL_ARM + MARGIN)
    ax.set_ylim(-MARGIN, 2 * LPANEL_ARM + MARGIN)
    ax.set_aspect("equal")


@dataclass(frozen=True)
class Curve:
    """One run's load curve: ``label``, its ``group`` (:data:`GROUPS`), displacement ``u`` [mm] and force ``F``
    [N] of the load strip."""

    label: str
    group: str
    u: np.ndarray
    F: np.ndarray


def load_curves_png(curves: Sequence[Curve], path: str | Path, measured: Measured | None = None) -> Path:
    """The load strip's force [kN] against its displacement [mm] of every curve, each run's peak marked by its
    group's marker, over the measured points of ``measured`` (grey circles, drawn last so that no curve hides
    them)."""
    fig = figure(7.5, 4.6)
    ax = fig.add_subplot()
    grid(ax)
    for c, col in zip(curves, _colours([c.group for c in curves])):
        _, _, ls, mk = GROUPS[c.group]
        u, F = np.asarray(c.u, float), np.asarray(c.F, float)
        ax.plot(u, F / 1e3, ls=ls, color=col, lw=1.3, label=c.label)
        if F.size:
            k = int(np.argmax(F))
            ax.plot(u[k], F[k] / 1e3, mk, color=col, ms=6, mec="k", mew=0.6)
    extra = []
    if measured is not None:
        ax.plot(measured.u, measured.F / 1e3, "o", ms=4, mfc="white", mec="0.25", mew=1.0, zorder=5,
                label=measured.label)
        pu, pF = measured.peak
        ax.annotate(f"measured peak {pF / 1e3:.2f} kN at {pu:.3g} mm", (pu, pF / 1e3), xytext=(12, 8),
                    textcoords="offset points", fontsize=8, color="0.25")
    from matplotlib.lines import Line2D

    kinds = {}  # one legend entry per peak marker: sweeps A and B share SPH's
    for g in dict.fromkeys(c.group for c in curves):
        kinds.setdefault(GROUPS[g][3], GROUPS[g][0].split(",")[0])
    for mk, name in kinds.items():
        extra.append((Line2D([], [], ls="none", marker=mk, color="0.5", mec="k", mew=0.6),
                      f"peak of an {name} run" if name[0] in "AEFHILMNORSX" else f"peak of a {name} run"))
    ax.set_xlabel("displacement of the load strip u [mm]")
    ax.set_ylabel("force on the load strip F [kN]")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    if not curves:
        ax.text(0.5, 0.5, "no complete run", ha="center", va="center", transform=ax.transAxes)
    ax.set_title("L panel: load against displacement (totals over the 100 mm thickness)", fontsize=9)
    legend_below(fig, [ax], extra, fontsize=7)
    return save_figure(fig, path)


@dataclass(frozen=True)
class DamageMap:
    """One run's damage at one frame: ``title``, ``group``, ``omega`` (n,) and either the particles' reference
    positions ``X`` (n, 2) with their spacing ``dp`` [mm] (SPH) or the mesh's ``points`` (p, 2) and ``cells``
    (n, k) (FE, one value per cell) [mm]."""

    title: str
    group: str
    omega: np.ndarray
    X: np.ndarray | None = None
    dp: float | None = None
    points: np.ndarray | None = None
    cells: np.ndarray | None = None


PANEL_IN = 2.3  # [in] the side of one map


def damage_maps_png(maps: Sequence[DamageMap], path: str | Path, when: str = "last frame") -> Path:
    """The damage maps side by side: one column per group present (:data:`GROUPS` order), its runs down the
    column, all on the colour scale 0 to 1 of one colour bar, each to scale with the panel's outline. SPH particles
    are squares one spacing across (sized once the layout is fixed, so that the body reads as filled)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize

    cols = [g for g in GROUPS if any(m.group == g for m in maps)] or [None]
    nrows = max([sum(m.group == g for m in maps) for g in cols if g] or [1])
    fig = figure(max(PANEL_IN * len(cols) + 1.0, 5.0), PANEL_IN * nrows + 0.6)
    norm, cmap = Normalize(0.0, 1.0), colormaps["viridis"]
    axes, particles = [], []
    for j, g in enumerate(cols):
        runs = [m for m in maps if m.group == g]
        for i in range(nrows):
            ax = fig.add_subplot(nrows, len(cols), i * len(cols) + j + 1)
            axes.append(ax)
            if i >= len(runs):
                ax.set_axis_off()
                continue
            m = runs[i]
            om = np.asarray(m.omega, float)
            if m.cells is not None:
                P = np.asarray(m.points, float)[:, :2][np.asarray(m.cells)]
                face = cmap(norm(om))
                # edges in the face colour: a fine band of cells would be drawn black by its edges otherwise
                ax.add_collection(PolyCollection(P, facecolors=face, edgecolors=face, linewidths=0.2))
            else:
                X = np.asarray(m.X, float)
                sc = ax.scatter(X[:, 0], X[:, 1], c=om, s=1.0, cmap=cmap, norm=norm, edgecolors="none", marker="s")
                particles.append((ax, sc, float(m.dp or 5.0)))
            draw_outline(ax)
            _panel_axes(ax)
            ax.set_title(house(m.title), fontsize=7)
            ax.tick_params(labelsize=6)
            ax.set_xlabel("x [mm]", fontsize=7)
            ax.set_ylabel("y [mm]", fontsize=7)
            if i == 0:
                ax.set_title(f"{GROUPS[g][0]}\n{house(m.title)}", fontsize=7)
    if not maps:
        axes[0].text(0.5, 0.5, "no frame to draw", ha="center", va="center", transform=axes[0].transAxes)
    fig.colorbar(ScalarMappable(norm, cmap), ax=axes, label=FIELDS["omega"], shrink=0.8)
    fig.suptitle(f"Damage at the {when}: reference configuration, to scale", fontsize=9)
    fig.get_layout_engine().execute(fig)
    for ax, sc, dp in particles:
        pts_per_mm = ax.get_position().width * fig.get_figwidth() * 72.0 / (2 * LPANEL_ARM + 2 * MARGIN)
        sc.set_sizes([(1.05 * dp * pts_per_mm) ** 2])  # a square marker's side is sqrt(s) points
    return save_figure(fig, path)


def crack_paths_png(paths: Sequence[tuple[str, str, np.ndarray, np.ndarray]], path: str | Path) -> Path:
    """The crack paths ``(label, group, x, y)`` [mm] on one axes, to scale, over the panel's outline; a path of
    one point is drawn as a marker."""
    fig = figure(6.0, 6.0)
    ax = fig.add_subplot()
    grid(ax)
    draw_outline(ax, color="0.4", label="panel outline")
    for (label, g, x, y), col in zip(paths, _colours([p[1] for p in paths])):
        ax.plot(x, y, ls=GROUPS[g][2], marker=".", ms=3, color=col, lw=1.3, label=label)
    _panel_axes(ax)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(house("Crack paths: the ridge of omega > 0.9 over x <= 250 mm (last frame)"), fontsize=9)
    if not paths:
        ax.text(0.5, 0.5, "no run with a crack path", ha="center", va="center", transform=ax.transAxes)
    legend_below(fig, [ax], fontsize=7)
    return save_figure(fig, path)


@dataclass(frozen=True)
class Series:
    """One line of :func:`widths_energy_png`: ``label``, ``group``, ``x`` (dp, h or h_e [mm]), ``widths``
    (measure label -> values [mm], one per x; None where not measured) and ``energy`` [mJ] per x."""

    label: str
    group: str
    x: Sequence[float]
    widths: dict[str, Sequence[float | None]]
    energy: Sequence[float]


WIDTH_STYLES = ("o", "s", "^", "v")  # a marker per width measure (integral or half, segment x = 150 or 50 mm)


def widths_energy_png(columns: Sequence[tuple[str, str, Sequence[Series]]], path: str | Path) -> Path:
    """Band widths [mm] (top row) and dissipated energy at u = 1 mm [mJ] (bottom row) against the x of each
    column, ``columns``: (its title, x axis label with its unit, its series); a width measure by marker, a series
    by colour and line style."""
    ncol = max(len(columns), 1)
    fig = figure(3.4 * ncol, 5.6)
    axs = fig.subplots(2, ncol, squeeze=False)
    names: dict[str, str] = {}  # width measure -> its marker: one legend entry each, the series by their colour
    for j, (title, xlabel, series) in enumerate(columns):
        aw, ae = axs[0, j], axs[1, j]
        for s, col in zip(series, _colours([s.group for s in series])):
            x = np.asarray(s.x, float)
            for (name, vals), mk in zip(s.widths.items(), WIDTH_STYLES):
                v = np.array([np.nan if w is None else w for w in vals], float)
                aw.plot(x, v, ls=GROUPS[s.group][2], marker=mk, color=col, ms=4, lw=1.0)
                names.setdefault(name, mk)
            ae.plot(x, s.energy, ls=GROUPS[s.group][2], marker="o", color=col, ms=4, lw=1.2, label=s.label)
        for ax in (aw, ae):
            grid(ax)
            ax.set_xlabel(xlabel)
            if not series:
                ax.text(0.5, 0.5, "no complete run", ha="center", va="center", transform=ax.transAxes)
        aw.set_title(title, fontsize=8)
        aw.set_ylabel("band width [mm]")
        ae.set_ylabel("damage dissipation [mJ]")
        aw.set_ylim(bottom=0.0)
        ae.set_ylim(bottom=0.0)
    from matplotlib.lines import Line2D

    extra = [(Line2D([], [], ls="none", marker=mk, color="0.35", ms=4), name) for name, mk in names.items()]
    legend_below(fig, list(axs.ravel()), extra, fontsize=7)
    fig.suptitle("Band widths at the last output time and damage dissipation at u = 1 mm (totals over the "
                 "thickness)", fontsize=9)
    return save_figure(fig, path)


__all__ = ["GROUPS", "OUTLINE", "Curve", "DamageMap", "Series", "crack_paths_png", "damage_maps_png",
           "draw_outline", "load_curves_png", "widths_energy_png"]
