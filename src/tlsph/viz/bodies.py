"""Looking at a body's run (``tlsph view`` of a folder whose ``[body]`` is a mesh or a shape): the body to scale
with a field on its particles (SPH) or on its mesh (FE: :func:`draw_mesh`) and a colour bar, the
load-displacement curves of its probes, and its energies.

Fields (:data:`BODY_FIELDS`): damage, the displacement's magnitude or a component, a stress component or the von
Mises stress. Units: mm, s, N (curves in kN), MPa, mJ (a body's energies are totals).
"""

from __future__ import annotations

import numpy as np

from tlsph.errors import InputError
from tlsph.fe.elements import Hex8, Tet4
from tlsph.io.result import Result
from tlsph.problem import winkler
from tlsph.problem.measures import von_mises
from tlsph.problem.methods import method_of
from tlsph.io.figure import figure
from tlsph.viz.style import grid, legend_below

BODY_FIELDS = {  # name -> (label with unit, function of a snapshot's fields)
    "omega": ("damage $\\omega$ [-]", lambda f: np.asarray(f["omega"])),
    "u": ("displacement $|u|$ [mm]", lambda f: np.linalg.norm(np.asarray(f["u"]), axis=1)),
    "ux": ("displacement $u_x$ [mm]", lambda f: np.asarray(f["u"])[:, 0]),
    "uy": ("displacement $u_y$ [mm]", lambda f: np.asarray(f["u"])[:, 1]),
    "sxx": ("stress $\\sigma_{xx}$ [MPa]", lambda f: np.asarray(f["sigma"]).reshape(-1, 9)[:, 0]),
    "syy": ("stress $\\sigma_{yy}$ [MPa]", lambda f: np.asarray(f["sigma"]).reshape(-1, 9)[:, 4]),
    "sxy": ("stress $\\sigma_{xy}$ [MPa]", lambda f: np.asarray(f["sigma"]).reshape(-1, 9)[:, 1]),
    "mises": ("von Mises stress [MPa]", lambda f: von_mises(np.asarray(f["sigma"]).reshape(-1, 3, 3))),
}
"""The fields ``tlsph view --field`` draws on a body (a bar's fields are those of its profiles)."""
FIELD_ALIASES = {"sigma": "mises", "eps": "mises"}  # the bar's default names, on a body: its nearest meaning
NODE_FIELDS = ("u", "ux", "uy")  # on a mesh, fields of the nodes (the others are the cells')
EDGE_PIXELS = 6.0  # a cell's edges are drawn where it is at least this many pixels across (else they hide it)
DEFORMED_FRACTION = 0.05  # the deformed outline's largest displacement, drawn as this fraction of the body's size


def body_field(field: str) -> str:
    """The body field ``--field`` names (an :class:`InputError` listing them otherwise)."""
    name = FIELD_ALIASES.get(field, field)
    if name not in BODY_FIELDS:
        raise InputError("--field", field, f"a body's fields are {', '.join(BODY_FIELDS)}")
    return name


def _marker(ax, fig, X: np.ndarray, dp: float) -> float:
    """Marker area [pt^2] so that neighbouring particles about touch in the panel."""
    span = max(float(np.ptp(X[:, 0])), float(np.ptp(X[:, 1])), dp)
    width_in = ax.get_position().width * fig.get_figwidth()
    pitch = 72.0 * width_in * dp / span
    return float(np.clip(0.8 * pitch ** 2, 0.3, 60.0))


def draw_body(fig, ax, res: Result, field: str, snap: tuple[float, dict]) -> None:
    """The particles at their reference positions, coloured by ``field`` at the snapshot's time, to scale; the
    particles of boundary layers (kind > 0) drawn grey."""
    t, f = snap
    label, value = BODY_FIELDS[field]
    X = np.asarray(f["X"])
    c = value(f)
    kind = np.asarray(f["kind"])
    body = kind == 0
    lo, hi = (0.0, 1.0) if field == "omega" else (float(np.min(c[body])), float(np.max(c[body])))
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    dp = res.summary.get("dp")
    dp = float(dp) if dp else float(np.sqrt(np.ptp(X[:, 0]) * np.ptp(X[:, 1]) / max(len(X), 1)))
    s = _marker(ax, fig, X, dp)
    ax.scatter(X[~body, 0], X[~body, 1], s=s, c="0.75", edgecolors="none", label="boundary layers")
    sc = ax.scatter(X[body, 0], X[body, 1], c=c[body], s=s, cmap="viridis", vmin=lo, vmax=hi, edgecolors="none")
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"{label.split(' [')[0]} at t = {t:.4g} s (reference positions, to scale)", fontsize=9)
    fig.colorbar(sc, ax=ax, label=label, shrink=0.85)


def _triangles(cells: np.ndarray) -> np.ndarray:
    """Triangles of a mesh's cells: triangles as they are, each quad (or polygon) split into a fan from its
    first node."""
    k = cells.shape[1]
    if k == 3:
        return cells
    return np.concatenate([cells[:, [0, j, j + 1]] for j in range(1, k - 1)])


def boundary_edges(cells: np.ndarray) -> np.ndarray:
    """The edges (e, 2) of a 2D mesh that belong to one cell only: its outline (holes included)."""
    k = cells.shape[1]
    edges = np.concatenate([cells[:, [j, (j + 1) % k]] for j in range(k)])
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return edges[counts[inverse.ravel()] == 1]


CELL_EDGES = {"tetra": Tet4.EDGES, "hexahedron": Hex8.EDGES}
"""The edges of the 3D cells (VTK node order) that :func:`section` cuts."""


def section(points: np.ndarray, cells: np.ndarray, cell_type: str, z: float):
    """The cut of a 3D mesh by the plane z = ``z``: for each cell it crosses, the polygon where the plane meets the
    cell (the points where it crosses the cell's edges, in angular order about their mean: exact for a tetrahedron
    and for a hexahedron with plane faces, both convex), with the weights that interpolate a node field at those
    points linearly along the edges. Returns (polygons: a list of (k_i, 2) arrays of x, y [mm], the index of each
    polygon's cell, a list of (k_i, n_nodes_of_cell) weight arrays)."""
    edges = np.asarray(CELL_EDGES[cell_type])
    P = points[cells]  # (m, k, 3)
    zc = P[:, :, 2]
    crossed = np.flatnonzero((zc.min(axis=1) <= z) & (zc.max(axis=1) >= z))
    polys, which, weights = [], [], []
    k = cells.shape[1]
    for e in crossed:
        pts, ws = [], []
        for a, b in edges:
            za, zb = zc[e, a], zc[e, b]
            if za == zb or not (min(za, zb) <= z <= max(za, zb)):
                continue
            t = (z - za) / (zb - za)
            w = np.zeros(k)
            w[a], w[b] = 1.0 - t, t
            pts.append((1.0 - t) * P[e, a, :2] + t * P[e, b, :2])
            ws.append(w)
        if len(pts) < 3:
            continue
        pts, ws = np.array(pts), np.array(ws)
        _, first = np.unique(np.round(pts, 9), axis=0, return_index=True)  # a node on the plane: one point
        pts, ws = pts[np.sort(first)], ws[np.sort(first)]
        if len(pts) < 3:
            continue
        c = pts.mean(axis=0)
        order = np.argsort(np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0]))
        polys.append(pts[order])
        which.append(e)
        weights.append(ws[order])
    return polys, np.asarray(which, dtype=np.int64), weights


def mid_plane(points: np.ndarray, cells: np.ndarray) -> float:
    """The z of the cut :func:`draw_mesh` draws: the centroid of the cell nearest the middle of the body's z
    range (a structured mesh is cut through the middle of a layer of cells, not along its nodes)."""
    zc = points[cells][:, :, 2].mean(axis=1)
    mid = 0.5 * (points[:, 2].min() + points[:, 2].max())
    return float(zc[np.argmin(np.abs(zc - mid))])


def _draw_section(fig, ax, field: str, frame: tuple[float, dict], mesh) -> None:
    """:func:`draw_mesh` of a 3D mesh: its cut by the plane z = :func:`mid_plane`, each cut polygon coloured by
    its cell's value (a node field: by the value interpolated at the polygon's corners, averaged), the deformed
    cut dashed."""
    from matplotlib.collections import LineCollection, PolyCollection

    t, f = frame
    label, value = BODY_FIELDS[field]
    X = np.asarray(mesh.points)
    cells = np.asarray(mesh.cells)
    z = mid_plane(X, cells)
    polys, which, weights = section(X, cells, mesh.cell_type, z)
    c = np.asarray(value(f), dtype=float)
    if field in NODE_FIELDS:
        vals = np.array([float(np.mean(w @ c[cells[e]])) for e, w in zip(which, weights)])
        where = "node values, cell means"
    else:
        vals = c[which]
        where = "cell values"
    lo, hi = (0.0, 1.0) if field == "omega" else (float(np.min(vals)), float(np.max(vals)))
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    art = PolyCollection(polys, array=vals, cmap="viridis", edgecolors=[(0.55, 0.55, 0.55, 1.0)], linewidths=0.2)
    art.set_clim(lo, hi)
    ax.add_collection(art)
    u = np.asarray(f["u"])
    umax = float(np.max(np.linalg.norm(u, axis=1))) if len(u) else 0.0
    size = max(float(np.ptp(X[:, 0])), float(np.ptp(X[:, 1])))
    outline = ""
    if umax > 0 and size > 0:
        scale = DEFORMED_FRACTION * size / umax
        moved = [p + scale * (w @ u[cells[e]])[:, :2] for p, e, w in zip(polys, which, weights)]
        # the cut's outline: the polygon sides no neighbouring polygon shares (keyed by their reference ends)
        sides, keys = [], []
        for p, m in zip(polys, moved):
            for a in range(len(p)):
                b = (a + 1) % len(p)
                keys.append(tuple(sorted((tuple(np.round(p[a], 7)), tuple(np.round(p[b], 7))))))
                sides.append((m[a], m[b]))
        count: dict = {}
        for k in keys:
            count[k] = count.get(k, 0) + 1
        rim = [sd for sd, k in zip(sides, keys) if count[k] == 1]
        ax.add_collection(LineCollection(rim, colors="C3", linewidths=0.8, linestyles="--"))
        outline = f"\nred dashed: the cut's outline deformed, u magnified {scale:.3g} times (max |u| = {umax:.3g} mm)"
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"{label.split(' [')[0]} at t = {t:.4g} s ({where}, the cut z = {z:.4g} mm of the reference "
                 f"mesh){outline}", fontsize=9)
    cax = ax.inset_axes([1.03, 0.0, 0.035, 1.0])
    fig.colorbar(art, cax=cax, label=label)


def draw_mesh(fig, ax, res: Result, field: str, frame: tuple[float, dict], mesh) -> None:
    """An FE body's mesh in its reference configuration, to scale, coloured by ``field`` at the frame's time:
    a cell field (damage, stress) as one colour per cell, a node field (displacement) interpolated linearly
    over each triangle (a quad split in two); the edges of the cells drawn :data:`EDGE_PIXELS` across or more
    (small cells of a graded mesh would be hidden by theirs) and, dashed,
    the deformed outline with the displacement magnified so that its largest is :data:`DEFORMED_FRACTION` of the
    body's size. ``mesh``: the frames' mesh (``points``, ``cells``: :class:`tlsph.io.frames.MeshFrames`). A 3D
    mesh (tetrahedra, hexahedra) is drawn as its cut by a plane z = const through its middle (:func:`section`)."""
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.tri import Triangulation

    if mesh.cell_type in CELL_EDGES:
        _draw_section(fig, ax, field, frame, mesh)
        return

    t, f = frame
    label, value = BODY_FIELDS[field]
    X = np.asarray(mesh.points)[:, :2]
    cells = np.asarray(mesh.cells)
    c = np.asarray(value(f), dtype=float)
    lo, hi = (0.0, 1.0) if field == "omega" else (float(np.min(c)), float(np.max(c)))
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    P = X[cells]  # (m, k, 2) the cells' corners
    area = 0.5 * np.abs(np.sum(P[:, :, 0] * np.roll(P[:, :, 1], -1, axis=1)
                               - np.roll(P[:, :, 0], -1, axis=1) * P[:, :, 1], axis=1))
    pos = ax.get_position()
    px_per_mm = fig.dpi * min(pos.width * fig.get_figwidth() / max(float(np.ptp(X[:, 0])), 1e-300),
                              pos.height * fig.get_figheight() / max(float(np.ptp(X[:, 1])), 1e-300))
    edged = np.sqrt(area) * px_per_mm >= EDGE_PIXELS
    grey = np.array([0.55, 0.55, 0.55, 1.0])
    if field in NODE_FIELDS:
        tri = Triangulation(X[:, 0], X[:, 1], _triangles(cells))
        art = ax.tripcolor(tri, c, shading="gouraud", cmap="viridis", vmin=lo, vmax=hi)
        if edged.any():
            ax.add_collection(PolyCollection(P[edged], facecolors="none", edgecolors=[grey], linewidths=0.2,
                                             alpha=0.5))
        where = "node values"
    else:
        from matplotlib import colormaps
        from matplotlib.colors import Normalize

        face = colormaps["viridis"](Normalize(lo, hi)(c))
        art = PolyCollection(P, array=c, cmap="viridis", edgecolors=np.where(edged[:, None], grey, face),
                             linewidths=0.2)
        art.set_clim(lo, hi)
        ax.add_collection(art)
        where = "cell values"
    u = np.asarray(f["u"])[:, :2]
    umax = float(np.max(np.linalg.norm(u, axis=1))) if len(u) else 0.0
    size = max(float(np.ptp(X[:, 0])), float(np.ptp(X[:, 1])))
    outline = ""
    if umax > 0 and size > 0:
        scale = DEFORMED_FRACTION * size / umax
        ax.add_collection(LineCollection((X + scale * u)[boundary_edges(cells)], colors="C3", linewidths=0.8,
                                         linestyles="--"))
        outline = f"\nred dashed: the deformed outline, u magnified {scale:.3g} times (max |u| = {umax:.3g} mm)"
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"{label.split(' [')[0]} at t = {t:.4g} s ({where} on the reference mesh, to scale){outline}",
                 fontsize=9)
    cax = ax.inset_axes([1.03, 0.0, 0.035, 1.0])  # beside the body's box, as tall as the body is drawn
    fig.colorbar(art, cax=cax, label=label)


def is_lpanel_fracture(res: Result) -> bool:
    """A run of Winkler's L panel with damage (the ``l_panel`` shape, a damage law): its load curve is drawn over
    the experiment's points (:func:`tlsph.problem.winkler.series_a`)."""
    cfg = res.config
    return (not cfg.is_bar and cfg.body.kind == "shape" and cfg.body.shape == "l_panel"
            and cfg.material.model != "elastic")


def draw_load_curves(ax, runs: list[tuple[str, Result]]) -> int:
    """Every load curve of the runs: force [kN] against displacement [mm]; returns how many were drawn. Where one
    run is the L panel with damage, the measured curve of Winkler's test series A is drawn as points beneath."""
    drawn = 0
    if any(is_lpanel_fracture(res) for _, res in runs):
        m = winkler.series_a()
        ax.plot(m.u, m.F / 1e3, "o", ms=3, color="0.4", label=m.label, zorder=1)
    for name, res in runs:
        for pname, pr in res.probes.items():
            if pr["kind"] != "load_curve":
                continue
            ax.plot(pr["displacement"], np.asarray(pr["force"]) / 1e3, label=f"{name}: {pname}")
            drawn += 1
    ax.set_xlabel("displacement [mm]")
    ax.set_ylabel("force [kN]")
    grid(ax)
    if not drawn:
        ax.text(0.5, 0.5, "no load_curve probe", ha="center", va="center", transform=ax.transAxes)
    return drawn


def draw_energies(ax, res: Result) -> None:
    h = res.history
    t = np.asarray(h["time"])
    for k, lab in (("external_work", "external work"), ("elastic", "elastic"), ("kinetic", "kinetic"),
                   ("dissipated_damage", "dissipated by damage")):
        if k in h:
            ax.plot(t * 1e3, h[k], label=lab)
    ax.set_xlabel("t [ms]")
    ax.set_ylabel(f"energy [{res.scales.energy_unit}] (totals)")
    grid(ax)


def body_figure(figure_class, res: Result, field: str, snap: tuple[float, dict] | None, title: str, mesh=None):
    """The view of a body's run (see the module docstring); ``figure_class`` the Figure subclass to build;
    ``mesh``: an FE body's mesh frames (:class:`tlsph.io.frames.MeshFrames`), ``snap`` then one of them."""
    fig = figure(13, 6.2, figure_class)
    gs = fig.add_gridspec(2, 5)
    ax_body = fig.add_subplot(gs[:, :3])
    ax_curve = fig.add_subplot(gs[0, 3:])
    ax_energy = fig.add_subplot(gs[1, 3:])
    if snap is not None and mesh is not None:
        draw_mesh(fig, ax_body, res, field, snap, mesh)
    elif snap is not None:
        draw_body(fig, ax_body, res, field, snap)
    else:
        what = "mesh frames (mesh.vtkhdf" if method_of(res.config.solver.method).meshed else "particle snapshots ("
        ax_body.text(0.5, 0.5, f"no {what}; output.vtk = false?)", ha="center", va="center",
                     transform=ax_body.transAxes)
    draw_load_curves(ax_curve, [(res.config.case or "run", res)])
    ax_curve.set_title("load-displacement curves of the probes", fontsize=9)
    draw_energies(ax_energy, res)
    legend_below(fig, [ax_curve, ax_energy], fontsize=7)
    fig.suptitle(title, fontsize=10)
    return fig
