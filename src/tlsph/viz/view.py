"""Looking at runs afterwards: ``tlsph view RUN_DIR`` and ``tlsph compare RUN_DIR RUN_DIR ...``.

* :func:`view_figure`: one run: a field along the bar axis at its output times (or at one), the energy history
  and, for 2D/3D runs, the particles coloured by the field (the whole bar and a zoom on the centre);
* :func:`compare_figure`: several runs: their profiles of one field at one output time overlaid, with the exact
  solution of the bar (:class:`tlsph.problem.analytic.Bar`) where one applies, and their dissipated energies.

Each returns a :class:`NotebookFigure`, a ``matplotlib.figure.Figure`` built without pyplot (the Agg canvas draws
it: no display needed) whose ``_repr_png_`` lets a notebook show it as an image without ``%matplotlib inline``;
writing a file is the caller's choice (:func:`save`; ``tlsph compare`` writes into ``runs/`` by default,
:func:`default_compare_path`). Runs are read with
:func:`tlsph.io.folder.open_run` (a Result, with a clear error for a folder that holds none); the particles of a
2D/3D run come from its ``particles.vtkhdf`` (:func:`particle_frame`, :func:`particle_snapshots`). Field names
are those of ``profile.csv``: ``omega``, ``eps``, ``sigma``, ``u``; times are in L/c_e. Units: mm, tonne, s, N,
MPa, mJ; energies per mm^2 of cross-section.
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from tlsph.config import derive
from tlsph.errors import InputError, WriteError
from tlsph.inputs import file_kind
from tlsph.io.atomic import disk_failure
from tlsph.io.figure import DPI, FORMATS, figure, save_figure
from tlsph.io.folder import folder_state, open_run, read_summary
from tlsph.io.frames import MESH_FILE, MeshFrames
from tlsph.io.result import Profile, Result
from tlsph.io.vtk import read_vtkhdf
from tlsph.problem.analytic import Bar
from tlsph.problem.methods import method_of
from tlsph.text import number
from tlsph.viz import bodies
from tlsph.viz.plots import run_label
from tlsph.viz.style import (
    ENERGY_UNIT, EXACT_INDEX, FIELDS as LABELS, TIME_LABEL, ZOOM_HALF, exact_x, grid, legend_below, strain_axis,
)

# profile field -> axis label: the figures' labels, u's x component (the particle panels show the x component of
# u, eps and sigma)
FIELDS = {**LABELS, "u": "displacement $u_x$ [mm]"}
TIME_TOL = 1e-6  # [L/c_e]: output times are stored as computed floats (1.4999999999999998); a typed 1.5 matches
SUFFIXES = tuple(f".{f}" for f in FORMATS)  # what --out may end in
PARTICLES_FILE = "particles.vtkhdf"
RUNS_DIR = Path("runs")  # where `tlsph compare` writes its figure unless --out says otherwise
LINE_STYLES = ("-", "--", "-.", ":")  # one per output time, so that coinciding profiles all stay visible
MARKERS = ("o", "s", "^", "D", "v")  # hollow, one per output time in the zoom, largest first
MAX_DIFF_KEYS = 4  # differing config keys named in each legend label of compare (the title names them all)
CMAP = "viridis"  # its lowest colour is dark, so undamaged particles stay visible (not white on white)


class NotebookFigure(Figure):
    """A Figure that shows itself in a notebook: IPython displays an object with ``_repr_png_`` as image/png, so
    the figure appears without ``%matplotlib inline`` (pyplot never manages it; where the inline backend is on,
    its own formatter draws the same PNG)."""

    def _repr_png_(self) -> bytes:
        buf = io.BytesIO()
        self.savefig(buf, format="png", dpi=self.dpi)
        return buf.getvalue()


# -- reading ---------------------------------------------------------------------------------------------------------


def _where(res: Result) -> str:
    return str(res.path) if res.path is not None else (res.config.case or "the run")


def open_viewable(path: str | Path) -> Result:
    """The run in folder ``path`` as ``tlsph view`` and ``compare`` read it: :func:`tlsph.io.folder.open_run`,
    and refused (an :class:`InputError` naming the folder, key ``RUN_DIR``) when the folder holds no complete run,
    whatever its result.h5 says: no summary.json (the run is in progress, was killed, or its write failed: it
    is written last), an unreadable one, or one of another run than result.h5. A run whose summary says
    ``interrupted`` or ``failed`` is read: its figure says so (:func:`status_note`)."""
    res = open_run(path)
    folder = Path(res.path)
    why = "holds no complete run"
    sp = folder / "summary.json"
    if sp.exists() and not sp.is_file():  # a FIFO, a device, a folder (or a link to one): no run wrote it
        kind = file_kind(sp.stat().st_mode)
        raise InputError("RUN_DIR", str(path), f"{why}: its summary.json is {kind}, not the file a run writes "
                         "(last, when it ends); run it again")
    if not sp.is_file():
        raise InputError("RUN_DIR", str(path), f"{why}: no summary.json (a run writes it last, when it ends): "
                         f"{folder_state(folder)}; wait for a run in progress, or run it again")
    summary = read_summary(folder)
    if not isinstance(summary, dict):
        raise InputError("RUN_DIR", str(path), f"{why}: its summary.json cannot be read (damaged, or cut short); "
                         "run it again")
    if summary.get("config_hash") != res.summary.get("config_hash"):
        raise InputError("RUN_DIR", str(path), f"{why}: its summary.json (config {summary.get('config_hash')}) and "
                         f"result.h5 (config {res.summary.get('config_hash')}) are of different runs; run it again")
    res.summary = {**res.summary, **summary}  # summary.json, written last, says how the run ended
    return res


def status_note(res: Result) -> str:
    """"" for a complete run; else what a figure's title says first: ``INCOMPLETE: status interrupted``."""
    status = res.summary.get("status", "?")
    return "" if status == "complete" else f"INCOMPLETE: status {status}"


def check_field(res: Result, field: str) -> None:
    if field not in FIELDS:
        raise InputError("--field", field, f"{_where(res)} has no such field; one of {', '.join(FIELDS)}")
    if res.profiles and field not in res.profiles[0].fields:
        have = ", ".join(k for k in FIELDS if k in res.profiles[0].fields)
        raise InputError("--field", field, f"{_where(res)} has no profile of it; it has {have or 'none'}")


def output_times(res: Result) -> list[float]:
    """The times of the run's profiles [L/c_e]."""
    return [p.time_c for p in res.profiles]


def _times_text(times) -> str:
    return ", ".join(f"{t:.6g}" for t in times) or "none"


def profiles_at(res: Result, time_c: float | None = None) -> list[Profile]:
    """Every profile of the run (``time_c`` None) or the one at output time ``time_c`` [L/c_e]; an
    :class:`InputError` naming the folder when it has none there."""
    if not res.profiles:
        raise InputError("RUN_DIR", _where(res), "holds no profiles (the run stopped before its first output time)")
    if time_c is None:
        return list(res.profiles)
    for p in res.profiles:
        if abs(p.time_c - time_c) <= TIME_TOL:
            return [p]
    raise InputError("--time", time_c, f"is not an output time of {_where(res)}; it has "
                     f"{_times_text(output_times(res))} (L/c_e)")


def _unreadable(res: Result, e: Exception) -> InputError:
    return InputError("RUN_DIR", _where(res), f"its {PARTICLES_FILE} cannot be read ({' '.join(str(e).split())})")


def _frames(res: Result):
    """The run's particle frames, a sequence of (t [s], fields): ``Result.snapshots`` (load_result reads them
    lazily from the folder's particles.vtkhdf; a Result just made holds them in memory), else the folder's file
    read here, else empty (1D runs, ``output.vtk = false``)."""
    try:
        frames = res.snapshots if res.snapshots is not None and len(res.snapshots) else []
        if not frames and res.path is not None and (Path(res.path) / PARTICLES_FILE).is_file():
            frames = read_vtkhdf(Path(res.path) / PARTICLES_FILE)
    except (OSError, KeyError, ValueError) as e:
        raise _unreadable(res, e) from None
    return frames


def _frame_times(res: Result, frames) -> list[float]:
    """t / (L/c_e) of each frame, without reading the frames' fields where the sequence knows its times."""
    t_c = derive(res.config).t_c
    try:
        times = getattr(frames, "times", None)
        times = [t for t, _ in frames] if times is None else list(times)
    except (OSError, KeyError, ValueError) as e:
        raise _unreadable(res, e) from None
    return [float(t) / t_c for t in times]


def particle_snapshots(res: Result) -> list[tuple[float, dict]]:
    """[(t / (L/c_e), fields)] of every particle frame of the run (empty for a 1D run or without particle
    output). Fields as ``SPHModel.snapshot``: "X", "u", "eps", "sigma", "omega", ..."""
    frames = _frames(res)
    return [(tc, frames[k][1]) for k, tc in enumerate(_frame_times(res, frames))]


def particle_frame(res: Result, time_c: float | None = None) -> tuple[float, dict] | None:
    """(t / (L/c_e), fields) of the particle frame at ``time_c`` (default: the report time when it is a frame's
    time, else the last frame); None when the run has no particle frames; an :class:`InputError` naming the
    folder when ``time_c`` is given and is no frame's time. Reads that frame only."""
    frames = _frames(res)
    times = _frame_times(res, frames)
    if not times:
        return None
    want = res.config.output.report_time if time_c is None else time_c
    near = [k for k, t in enumerate(times) if abs(t - want) <= TIME_TOL]
    if not near and time_c is not None:
        raise InputError("--time", time_c, f"is not a particle snapshot time of {_where(res)}; it has "
                         f"{_times_text(times)} (L/c_e)")
    k = near[0] if near else len(times) - 1
    try:
        return times[k], frames[k][1]
    except (OSError, KeyError, ValueError) as e:
        raise _unreadable(res, e) from None


def _x_component(a) -> np.ndarray:
    """The x (xx) component of a per-particle field: scalars as they are, vectors and tensors their first entry."""
    a = np.asarray(a)
    return a if a.ndim == 1 else a.reshape(len(a), -1)[:, 0]


# -- drawing helpers -------------------------------------------------------------------------------------------------


def _time_colours(n: int) -> list:
    cmap = colormaps["viridis"]
    return [cmap(0.85 * k / max(n - 1, 1)) for k in range(n)]


def _time_styles(n: int) -> list[dict]:
    """Line properties of each of ``n`` output times: an earlier time wide and translucent, a later one thinner,
    in another dash and on top; in the zoom, hollow markers of another shape, smaller for later times. Profiles
    that coincide (the damage once it is frozen) so all stay visible."""
    widths = np.linspace(4.5, 1.2, n) if n > 1 else [1.4]
    sizes = np.linspace(8.0, 3.5, n) if n > 1 else [4.0]
    return [dict(color=c, ls=LINE_STYLES[k % len(LINE_STYLES)], lw=float(w), alpha=1.0 if k == n - 1 else 0.55,
                 zorder=2 + k, marker=MARKERS[k % len(MARKERS)], ms=float(m), mfc="none", mew=1.0)
            for k, (c, w, m) in enumerate(zip(_time_colours(n), widths, sizes))]


def _softening_eps_f(res: Result) -> float | None:
    """eps_f of a run's softening material (None for an elastic one, whose eps_f is not used)."""
    m = res.config.material
    return m.eps_f if m.model != "elastic" and m.eps_f else None


def _profile_panels(whole, zoom, field: str, profiles: list[Profile], eps_f: float | None, title: str) -> None:
    """The frame of a profile drawn twice: along the whole bar (``whole``, titled ``title``, the zoom window
    shaded) and over |x| <= ZOOM_HALF (``zoom``, the damage zone); a strain field of a softening material
    (``eps_f`` not None) on the report's strain axis, linear below eps_f and logarithmic above
    (:func:`tlsph.viz.plots.strain_axis`), else linear."""
    if field == "eps" and eps_f and profiles:
        top = max(float(np.max(p[field])) for p in profiles)
        low = min(float(np.min(p[field])) for p in profiles)
        for ax in (whole, zoom):
            strain_axis(ax, eps_f, top, 1.2 * low)
    whole.axvspan(-ZOOM_HALF, ZOOM_HALF, color="0.5", alpha=0.12, lw=0, zorder=0)
    zoom.set_xlim(-ZOOM_HALF, ZOOM_HALF)
    whole.set_title(f"{title} (shaded: the zoom)", fontsize=9)
    zoom.set_title(f"zoom on the centre, |x| \u2264 {ZOOM_HALF:g} mm", fontsize=9)
    for ax in (whole, zoom):
        ax.set_xlabel("x [mm] (reference position)")
        ax.set_ylabel(FIELDS[field])


def _draw_profiles(axs, res: Result, field: str, profiles: list[Profile]) -> None:
    """``field`` along the whole bar (``axs[0]``, the zoom window shaded) and over |x| <= ZOOM_HALF (``axs[1]``,
    the damage zone, each particle or element a dot)."""
    whole, zoom = axs
    for p, style in zip(profiles, _time_styles(len(profiles))):
        label = f"t = {p.time_c:.3g} L/c$_e$"
        line = {k: v for k, v in style.items() if k not in ("marker", "ms", "mfc", "mew")}
        whole.plot(p["x"], p[field], label=label, **line)
        zoom.plot(p["x"], p[field], label=label, **style)
    _profile_panels(whole, zoom, field, profiles, _softening_eps_f(res), f"{field} along the bar axis")
    for ax in axs:
        grid(ax)


def _draw_energies(ax, res: Result, mark: list[float]) -> None:
    h = res.history
    if not len(h.get("time_c", [])):
        ax.text(0.5, 0.5, "no history recorded", ha="center", va="center", transform=ax.transAxes)
        return
    tc = np.asarray(h["time_c"])
    numerical = np.asarray(h["dissipated_viscosity"]) + np.asarray(h["stabilisation_work"])
    total = np.asarray(h["kinetic"]) + np.asarray(h["elastic"]) + np.asarray(h["dissipated_damage"]) + numerical
    ax.plot(tc, total, color="0.6", lw=4, alpha=0.35, label="K + U + D + numerical")
    for key, label, colour, ls in (("external_work", "external work W", "k", "-"),
                                   ("kinetic", "kinetic K", "C0", "-"),
                                   ("elastic", "elastic U", "C2", "-"),
                                   ("dissipated_damage", "dissipated by damage D", "C3", "--")):
        ax.plot(tc, h[key], color=colour, ls=ls, lw=1.4, label=label)
    ax.plot(tc, numerical, color="C1", ls=":", lw=1.4, label="numerical (viscosity + stabilisation)")
    for t in mark:
        ax.axvline(t, color="0.5", lw=0.8, ls=":")
    err = res.summary.get("energy_error")
    ax.set_title("energies" + (f" (energy error {err:.2g})" if isinstance(err, (int, float)) else ""), fontsize=9)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(f"energy per unit cross-section [{ENERGY_UNIT}]")
    grid(ax)


def _axis_plane(X: np.ndarray, dp: float) -> np.ndarray:
    """The particles of one x-y plane: all of a 2D run, the lattice plane nearest z = 0 of a 3D run."""
    zs = np.unique(X[:, 2])
    z0 = zs[np.argmin(np.abs(zs))]
    return np.abs(X[:, 2] - z0) <= 1e-6 * dp


def _marker_size(ax_width_in: float, span: float, dp: float) -> float:
    """Marker area [pt^2] so that neighbouring particles about touch in a panel ``ax_width_in`` wide over ``span``."""
    pitch = 72.0 * ax_width_in * dp / max(span, dp)
    return float(np.clip(0.6 * pitch**2, 1.5, 80.0))


def _draw_particles(fig, axs, res: Result, field: str, snap: tuple[float, dict]) -> None:
    time_c, f = snap
    d = derive(res.config)
    X = np.asarray(f["X"])
    pos = X + np.asarray(f["u"])
    c = _x_component(f[field])
    sel = _axis_plane(X, d.dp)
    lo, hi = (0.0, 1.0) if field == "omega" else (float(np.min(c[sel])), float(np.max(c[sel])))
    if hi <= lo:  # a uniform field (an elastic run's damage): still a valid colour scale
        lo, hi = lo - 0.5, hi + 0.5
    plane = "" if res.config.geometry.dimension == 2 else ", the lattice plane nearest z = 0"
    sc = None
    for ax, zoom in zip(axs, (False, True)):
        s = sel & (np.abs(X[:, 0]) <= ZOOM_HALF) if zoom else sel
        span = 2 * ZOOM_HALF if zoom else 2 * d.L
        width = (0.4 if zoom else 0.6) * fig.get_figwidth()
        sc = ax.scatter(pos[s, 0], pos[s, 1], c=c[s], s=_marker_size(width, span, d.dp), cmap=CMAP, vmin=lo, vmax=hi,
                        edgecolors="none")
        ax.set_xlabel("x [mm] (current position)")
        ax.set_ylabel("y [mm]")
        if zoom:
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_title(f"|x| < {ZOOM_HALF:g} mm, to scale", fontsize=9)
        else:
            ax.set_title(f"particles at t = {time_c:.3g} L/c$_e${plane} (y stretched)", fontsize=9)
    fig.colorbar(sc, ax=list(axs), label=FIELDS[field] + ("" if field == "omega" else ", x component"),
                 shrink=0.9)


# -- one run ---------------------------------------------------------------------------------------------------------


def view_figure(res: Result, field: str = "omega", time_c: float | None = None) -> NotebookFigure:
    """One run at a glance: ``field`` along the bar axis at every output time (or at ``time_c`` [L/c_e] only),
    whole bar and a zoom on the centre (|x| <= ZOOM_HALF), the energy history and, for a 2D/3D run with particle
    snapshots, the particles coloured by ``field`` at ``time_c`` (default: the report time when it is an output
    time, else the last one). One legend, below the panels. ``axes[0]`` is the whole-bar profile panel."""
    if not res.config.is_bar:
        return _body_view(res, field, time_c)
    check_field(res, field)
    profiles = profiles_at(res, time_c)
    dim = res.config.geometry.dimension
    snap = particle_frame(res, time_c) if dim > 1 else None
    fig = figure(13, 7.6 if snap else 4.4, NotebookFigure)
    # profiles (whole bar, zoom) and energies above; below, for 2D/3D, the particles: the whole bar and the zoom
    gs = fig.add_gridspec(2 if snap else 1, 12, height_ratios=[3, 2] if snap else None)
    top = [fig.add_subplot(gs[0, :5]), fig.add_subplot(gs[0, 5:8]), fig.add_subplot(gs[0, 8:])]
    bottom = [fig.add_subplot(gs[1, :7]), fig.add_subplot(gs[1, 7:])] if snap else []
    _draw_profiles(top[:2], res, field, profiles)
    _draw_energies(top[2], res, [time_c] if time_c is not None else [])
    legend_below(fig, [top[1], top[0], top[2]], fontsize=7)  # the zoom's lines first: with their markers
    note = ""
    if snap:
        _draw_particles(fig, bottom, res, field, snap)
    elif dim > 1:
        note = f"\nno particle snapshots ({PARTICLES_FILE}; output.vtk = false?)"
    status = res.summary.get("status", "?")
    incomplete = status_note(res)
    head = f"{incomplete}: " if incomplete else ""
    fig.suptitle(f"{head}{_where(res)}: {run_label(res)}, v = {res.config.load.velocity:.3g} mm/s, {status}" + note,
                 fontsize=10, color="C3" if head else None)
    return fig


def _mesh_frames(res: Result):
    """An FE body's mesh frames: ``Result.mesh`` (load_result reads them lazily from the folder's mesh.vtkhdf),
    else the folder's file, else None."""
    try:
        frames = res.mesh if res.mesh is not None and len(res.mesh) else None
        if frames is None and res.path is not None and (Path(res.path) / MESH_FILE).is_file():
            frames = MeshFrames(Path(res.path) / MESH_FILE)
            len(frames)  # (reads the index: an unreadable file is said here)
    except (OSError, KeyError, ValueError) as e:
        raise InputError("RUN_DIR", _where(res), f"its {MESH_FILE} cannot be read ({' '.join(str(e).split())})") \
            from None
    return frames


def mesh_frame(res: Result, time_c: float | None = None):
    """(mesh frames, (t [s], fields) of the frame at ``time_c`` [s]) of an FE body's run: by default the frame at
    the report time when there is one, else the last; (None, None) without mesh frames; an :class:`InputError`
    naming the folder when ``time_c`` is given and is no frame's time. Reads that frame only."""
    frames = _mesh_frames(res)
    if frames is None:
        return None, None
    times = [float(t) / derive(res.config).t_c for t in frames.times]
    want = res.config.output.report_time if time_c is None else time_c
    near = [k for k, t in enumerate(times) if abs(t - want) <= TIME_TOL * max(abs(want), abs(t), 1e-300)]
    if not near and time_c is not None:
        raise InputError("--time", time_c, f"is not a mesh frame time of {_where(res)}; it has "
                         f"{_times_text(times)} (s)")
    k = near[0] if near else len(times) - 1
    try:
        return frames, frames[k]
    except (OSError, KeyError, ValueError) as e:
        raise InputError("RUN_DIR", _where(res), f"its {MESH_FILE} cannot be read ({' '.join(str(e).split())})") \
            from None


def _body_view(res: Result, field: str, time_c: float | None) -> NotebookFigure:
    """A body's view (:func:`tlsph.viz.bodies.body_figure`); ``time_c`` is a snapshot time [s]. An FE body's
    field is drawn on its mesh (mesh.vtkhdf), an SPH body's on its particles (particles.vtkhdf)."""
    name = bodies.body_field(field)
    mesh, snap = mesh_frame(res, time_c) if method_of(res.config.solver.method).meshed else (None, None)
    if mesh is None:
        snap = particle_frame(res, time_c)
    status = res.summary.get("status", "?")
    incomplete = status_note(res)
    head = f"{incomplete}: " if incomplete else ""
    s = res.summary
    if s.get("h") is None:  # a method without a smoothing length computes on the mesh (FE)
        disc = (f"{method_of(res.config.solver.method).label} body, {s.get('n_particles')} nodes, "
                f"{s.get('elements')} {s.get('element') or ''} cells")
    else:
        dp = "one per cell" if s.get("dp") is None else f"dp = {s.get('dp'):.3g} mm"
        disc = f"SPH body, {s.get('n_particles')} particles, {dp}, h = {s.get('h'):.3g} mm"
    title = (f"{head}{_where(res)}: {disc}, {s.get('plane') or '3D'}" +
             (f", t = {s.get('thickness'):g} mm" if s.get("plane") else "") + f", {status}")
    return bodies.body_figure(NotebookFigure, res, name, snap, title, mesh)


# -- several runs ----------------------------------------------------------------------------------------------------


def _compare_bodies(results: list[Result]) -> NotebookFigure:
    """Bodies' runs: their load-displacement curves overlaid (force in kN against displacement in mm) and their
    energies; the title names the config keys that differ."""
    differ = config_differences(results)
    labels = []
    for n, r in zip(_names(results), results):
        flat = _flat(r.config.as_dict())
        shown = [f"{k} = {_value_text(flat[k]) if k in flat else 'n/a'}" for k in differ[:MAX_DIFF_KEYS]]
        dp = r.summary.get("dp")
        labels.append(f"{n}: " + ("particles per cell" if dp is None else f"dp = {dp:.3g} mm")
                      + (f" [{', '.join(shown)}]" if shown else ""))
    fig = figure(12, 4.8, NotebookFigure)
    ax_curve, ax_energy = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    drawn = bodies.draw_load_curves(ax_curve, list(zip(labels, results)))
    if not drawn:
        raise InputError("RUN_DIR", _where(results[0]), "none of these bodies' runs has a load_curve probe to "
                         "compare")
    ax_curve.set_title("load-displacement curves", fontsize=9)
    for lab, r in zip(labels, results):
        h = r.history
        ax_energy.plot(np.asarray(h["time"]) * 1e3, h["external_work"], label=f"{lab}: external work")
    ax_energy.set_xlabel("t [ms]")
    ax_energy.set_ylabel("energy [mJ] (totals)")
    grid(ax_energy)
    legend_below(fig, [ax_curve, ax_energy], fontsize=7)
    fig.suptitle(f"{len(results)} bodies' runs; {_differ_text(differ)}", fontsize=10)
    return fig



def _names(results: list[Result]) -> list[str]:
    """Each run's folder: its name when the names differ, else the whole path."""
    names = [Path(r.path).name if r.path is not None else (r.config.case or "run") for r in results]
    if len(set(names)) < len(names):
        names = [_where(r) for r in results]
    return names


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _value_text(v) -> str:
    """A config value as a legend gives it: TOML's true and false, a list in brackets, a number to four figures."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value_text(x) for x in v) + "]"
    return number(v, ".4g", none="unset")


def config_differences(results: list[Result]) -> list[str]:
    """The dotted config keys (of ``Config.as_dict()``) whose values differ between the runs, in the config's
    order; ``case`` and ``description`` left out (the folder names the run), and so are keys that only some runs
    have, where those runs agree (an SPH run's kernel beside an FE run: ``solver.method`` differs already); a key
that two SPH runs beside an FE run set differently (``solver.lambda``) is named."""
    flats = [_flat(r.config.as_dict()) for r in results]
    keys = []
    for f in flats:
        keys += [k for k in f if k not in keys and k not in ("case", "description")]
    return [k for k in keys if len({repr(f[k]) for f in flats if k in f}) > 1]


def _labels(results: list[Result], differ: list[str]) -> list[str]:
    """Each run's folder, its discretisation and its values of the differing config keys (at most MAX_DIFF_KEYS
    of them, the title names every one)."""
    out = []
    for n, r in zip(_names(results), results):
        flat = _flat(r.config.as_dict())
        shown = [f"{k} = {_value_text(flat[k]) if k in flat else 'n/a'}" for k in differ[:MAX_DIFF_KEYS]]
        more = f", +{len(differ) - MAX_DIFF_KEYS} more" if len(differ) > MAX_DIFF_KEYS else ""
        out.append(f"{n}: {run_label(r)}" + (f" [{', '.join(shown)}{more}]" if shown else ""))
    return out


def _differ_text(differ: list[str]) -> str:
    if not differ:
        return "the runs' configs are the same (but for case and description)"
    return "settings that differ between the runs (values in the legend): " + ", ".join(differ)


def exact_bar(results: list[Result], time_c: float) -> tuple[Bar | None, str]:
    """(the bar whose exact solution applies to every run at ``time_c``, "") or (None, why none applies)."""
    cfgs = [r.config for r in results]
    if any(c.load.ramp_time > 0 for c in cfgs):
        return None, "no exact solution: it assumes a step in velocity (load.ramp_time = 0)"
    if any(c.geometry.dimension > 1 and c.geometry.lateral_motion != "restricted" for c in cfgs):
        return None, "no exact solution: it is for uniaxial strain (geometry.lateral_motion = restricted)"
    bars = {Bar.from_config(c) for c in cfgs}
    if len(bars) > 1:
        return None, "no exact solution drawn: the runs differ in length, material or velocity"
    bar = bars.pop()
    if time_c * bar.t_star > bar.t_end * (1 + 1e-12):
        return None, "no exact solution after 2 L/c$_e$ (the waves reach the driven ends again)"
    return bar, ""


def _draw_exact(ax, bar: Bar, field: str, time_c: float) -> None:
    t = time_c * bar.t_star
    soft = bar.softens
    what = "exact, local softening" if soft else "exact, elastic"
    if field == "omega":
        if soft and t > bar.t_star:
            ax.plot([-bar.L, 0, 0, 0, bar.L], [0, 0, 1, 0, 0], "k-", lw=2, alpha=0.45,
                    label=f"{what}: $\\omega$ = 1 at x = 0 only (zero width)")
        else:
            ax.plot([-bar.L, bar.L], [0, 0], "k-", lw=2, alpha=0.45, label=f"{what}: no damage")
        return
    x = exact_x(bar, t)
    y = bar.fields(x, t)[EXACT_INDEX[field]]
    delta = field == "eps" and soft and t > bar.t_star
    ax.plot(x, y, "k-", lw=2, alpha=0.45,
            label=what + (" (its Dirac delta of strain at x = 0 not drawn)" if delta else ""))


def compare_figure(results: list[Result], field: str = "omega", time_c: float | None = None,
                   exact: bool = True) -> NotebookFigure:
    """Several runs: ``field`` along the bar axis at output time ``time_c`` [L/c_e] (default: the first run's
    report time), every run overlaid, with the exact solution of the bar where it applies (the same bar and
    velocity in every run, a step in velocity, uniaxial strain, t <= 2 L/c_e); beside it the energy each run
    dissipates by damage (solid) and numerically (dashed), against time. The legend sits below the axes; the
    title names the config keys whose values differ between the runs (:func:`config_differences`) and each
    label gives the run's values of them. A strain field of a softening material gets the report's axis,
    linear below eps_f and logarithmic above."""
    if not results:
        raise InputError("RUN_DIR", "", "compare needs at least one run folder")
    bars = [r.config.is_bar for r in results]
    if not all(bars):
        if any(bars):
            raise InputError("RUN_DIR", _where(results[bars.index(True)]), "is a bar's run and the others are "
                             "bodies': compare bars with bars (profiles) and bodies with bodies (load curves)")
        return _compare_bodies(results)
    for r in results:
        check_field(r, field)
    t = results[0].config.output.report_time if time_c is None else time_c
    profiles = [profiles_at(r, t)[0] for r in results]
    differ = config_differences(results)
    labels = _labels(results, differ)
    fig = figure(14, 4.8, NotebookFigure)
    whole, zoom, energy = fig.subplots(1, 3, gridspec_kw={"width_ratios": [5, 3, 4]})
    bar, why = exact_bar(results, t) if exact else (None, "")
    if bar is not None:
        for ax in (whole, zoom):
            _draw_exact(ax, bar, field, t)
        energy.axhline(0.0, color="k", lw=2, alpha=0.45, label="exact: no dissipation (zero-width zone)")
    for k, (r, p, label) in enumerate(zip(results, profiles, labels)):
        extra = f" (max {np.max(p[field]):.3g})" if field == "eps" else ""
        colour = f"C{k % 10}"
        whole.plot(p["x"], p[field], "-", lw=1.0, color=colour, label=label + extra)
        zoom.plot(p["x"], p[field], "-", marker=".", ms=3.5, lw=1.0, color=colour, label=label + extra)
        h = r.history
        if len(h.get("time_c", [])):  # no labels: the colour names the run in the legend
            energy.plot(h["time_c"], h["dissipated_damage"], lw=1.2, color=colour)
            energy.plot(h["time_c"], np.asarray(h["dissipated_viscosity"]) + np.asarray(h["stabilisation_work"]),
                        "--", lw=0.9, color=colour)
    # the localised peak (tens of eps_f) and the waves (about eps_i) both visible: the first softening run's eps_f
    eps_f = next((e for e in map(_softening_eps_f, results) if e), None)
    _profile_panels(whole, zoom, field, profiles, eps_f, f"{field} at t = {t:.3g} L/c$_e$")
    if why:
        whole.set_title(f"{whole.get_title()}\n{why}", fontsize=9)
    energy.axvline(t, color="0.5", lw=0.8, ls=":")
    energy.set_xlabel(TIME_LABEL)
    energy.set_ylabel(f"dissipated energy per unit cross-section [{ENERGY_UNIT}]")
    energy.set_title("dissipated by damage (solid) and numerically (dashed)", fontsize=9)
    axs = [whole, zoom, energy]
    for ax in axs:
        grid(ax)
    styles = [(Line2D([], [], color="0.3", lw=1.2), "solid: dissipated by damage"),
              (Line2D([], [], color="0.3", lw=0.9, ls="--"), "dashed: numerical (viscosity + stabilisation)")]
    incomplete = [f"{name} ({status_note(r)[len('INCOMPLETE: '):]})" for name, r in zip(_names(results), results)
                  if status_note(r)]
    head = f"INCOMPLETE: {', '.join(incomplete)}\n" if incomplete else ""
    fig.suptitle(head + _differ_text(differ), fontsize=9, color="C3" if head else None)
    legend_below(fig, axs, extra=styles, fontsize=7)
    return fig


# -- files -----------------------------------------------------------------------------------------------------------


def default_view_path(res: Result, field: str) -> Path:
    return Path(res.path if res.path is not None else ".") / f"view-{field}.png"


def default_compare_path(results: list[Result], field: str) -> Path:
    """``runs/compare-<field>-<folder>-vs-<folder>....png`` (relative to the current folder, never the current
    folder itself); the folder names are the runs' as the legend gives them (:func:`_names`: the whole paths when
    two names are alike; a character outside letters, digits and ``._-`` as ``_``); a name over 120 characters
    becomes ``compare-<field>-<n>-runs-<hash of the paths>``."""
    names = _names(results)
    stem = "".join(c if c.isascii() and (c.isalnum() or c in "._-") else "_"
                   for c in f"compare-{field}-" + "-vs-".join(names))
    if len(stem) > 120:
        digest = hashlib.sha1("\n".join(_where(r) for r in results).encode()).hexdigest()[:10]
        stem = f"compare-{field}-{len(results)}-runs-{digest}"
    return RUNS_DIR / f"{stem}.png"


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (.png, .pdf or .svg, by its suffix), under a temporary name renamed when complete;
    an :class:`InputError` naming ``--out`` for another suffix or a path that cannot be written (exit 2); the
    :class:`WriteError` of a full or failing disk as it is (exit 1, as for every other write)."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise InputError("--out", str(path), f"must end in {', '.join(SUFFIXES[:-1])} or {SUFFIXES[-1]}")
    try:
        return save_figure(fig, path, DPI)
    except WriteError as e:  # "cannot write PATH: REASON"
        if disk_failure(e):
            raise
        raise InputError("--out", str(path), str(e)) from None
