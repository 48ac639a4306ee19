"""Looking at runs afterwards: ``tlsph view RUN_DIR`` and ``tlsph compare RUN_DIR RUN_DIR ...``.

* :func:`view_figure`: one run: a field along the bar axis at its output times (or at one), the energy history
  and, for 2D/3D runs, the particles coloured by the field (the whole bar and a zoom on the centre);
* :func:`compare_figure`: several runs: their profiles of one field at one output time overlaid, with the exact
  solution of the bar (:class:`tlsph.problem.analytic.Bar`) where one applies, and their dissipated energies.

Each returns a ``matplotlib.figure.Figure`` built without pyplot (the Agg canvas draws it: no display needed, and a
notebook shows it as it is); writing a file is the caller's choice (:func:`save`). Runs are read with
:func:`tlsph.io.results.open_run` (a Result, with a clear error for a folder that holds none); the particles of a
2D/3D run come from its ``particles.vtkhdf`` (:func:`particle_frame`, :func:`particle_snapshots`). Field names
are those of ``profile.csv``: ``omega``, ``eps``, ``sigma``, ``u``; times are in L/c_e. Units: mm, tonne, s, N,
MPa, mJ; energies per mm^2 of cross-section.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from tlsph.config import derive
from tlsph.errors import InputError, WriteError
from tlsph.io.results import Profile, Result
from tlsph.io.vtk import read_vtkhdf
from tlsph.problem.analytic import Bar
from tlsph.viz.plots import DPI, run_label, save_figure

FIELDS = {  # profile field -> axis label (the particle panels show the x component of u, eps and sigma)
    "omega": "damage $\\omega$ [-]",
    "eps": "strain $\\varepsilon_x$ [-]",
    "sigma": "stress $\\sigma_x$ [MPa]",
    "u": "displacement $u_x$ [mm]",
}
EXACT_INDEX = {"u": 0, "eps": 2, "sigma": 3}  # index into Bar.fields
TIME_TOL = 1e-6  # [L/c_e]: output times are stored as computed floats (1.4999999999999998); a typed 1.5 matches
FORMATS = (".png", ".pdf", ".svg")
PARTICLES_FILE = "particles.vtkhdf"
ZOOM_HALF = 15.0  # [mm] half window of the centre zoom of the particle panels
CMAP = "viridis"  # its lowest colour is dark, so undamaged particles stay visible (not white on white)


# -- reading ---------------------------------------------------------------------------------------------------------


def _where(res: Result) -> str:
    return str(res.path) if res.path is not None else (res.config.case or "the run")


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


def _grid(ax) -> None:
    ax.grid(True, alpha=0.3)


def _time_colours(n: int) -> list:
    cmap = colormaps["viridis"]
    return [cmap(0.85 * k / max(n - 1, 1)) for k in range(n)]


def _draw_profiles(ax, res: Result, field: str, profiles: list[Profile]) -> None:
    for p, colour in zip(profiles, _time_colours(len(profiles))):
        ax.plot(p["x"], p[field], "-", marker=".", ms=2.5, lw=1.1, color=colour,
                label=f"t = {p.time_c:.3g} L/c$_e$")
    ax.set_xlabel("x [mm] (reference position)")
    ax.set_ylabel(FIELDS[field])
    ax.set_title(f"{field} along the bar axis", fontsize=9)
    _grid(ax)
    ax.legend(fontsize=7, loc="best")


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
    ax.set_xlabel("t / (L/c$_e$) [-]")
    ax.set_ylabel("energy [mJ per mm$^2$ of cross-section]")
    _grid(ax)
    ax.legend(fontsize=7, loc="upper left")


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


def view_figure(res: Result, field: str = "omega", time_c: float | None = None) -> Figure:
    """One run at a glance: ``field`` along the bar axis at every output time (or at ``time_c`` [L/c_e] only), the
    energy history and, for a 2D/3D run with particle snapshots, the particles coloured by ``field`` at
    ``time_c`` (default: the report time when it is an output time, else the last one)."""
    check_field(res, field)
    profiles = profiles_at(res, time_c)
    dim = res.config.geometry.dimension
    snap = particle_frame(res, time_c) if dim > 1 else None
    fig = Figure(figsize=(11, 7.6 if snap else 4.4), dpi=DPI, layout="constrained")
    if snap:  # profiles and energies above, the particles below: the whole bar (wide) and the centre zoom
        gs = fig.add_gridspec(2, 10, height_ratios=[3, 2])
        top = [fig.add_subplot(gs[0, :5]), fig.add_subplot(gs[0, 5:])]
        bottom = [fig.add_subplot(gs[1, :6]), fig.add_subplot(gs[1, 6:])]
    else:
        top = fig.subplots(1, 2)
    _draw_profiles(top[0], res, field, profiles)
    _draw_energies(top[1], res, [time_c] if time_c is not None else [])
    note = ""
    if snap:
        _draw_particles(fig, bottom, res, field, snap)
    elif dim > 1:
        note = f"\nno particle snapshots ({PARTICLES_FILE}; output.vtk = false?)"
    status = res.summary.get("status", "?")
    fig.suptitle(f"{_where(res)}: {run_label(res)}, v = {res.config.load.velocity:.3g} mm/s, {status}" + note,
                 fontsize=10)
    return fig


# -- several runs ----------------------------------------------------------------------------------------------------


def _labels(results: list[Result]) -> list[str]:
    """Each run's folder (its name when the names differ, else the whole path) and its discretisation."""
    names = [Path(r.path).name if r.path is not None else (r.config.case or "run") for r in results]
    if len(set(names)) < len(names):
        names = [_where(r) for r in results]
    return [f"{n}: {run_label(r)}" for n, r in zip(names, results)]


def _exact_x(bar: Bar, t: float, n: int = 2001) -> np.ndarray:
    """Positions along [-L, L] that resolve every jump (a grid and points just either side of each front); x = 0
    left out, where the displacement of the softening solution is two-valued."""
    eps = 1e-9 * bar.L
    b = bar.breakpoints(t)
    x = np.clip(np.concatenate([np.linspace(-bar.L, bar.L, n), b - eps, b + eps]), -bar.L, bar.L)
    return np.unique(x[x != 0])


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
    x = _exact_x(bar, t)
    y = bar.fields(x, t)[EXACT_INDEX[field]]
    delta = field == "eps" and soft and t > bar.t_star
    ax.plot(x, y, "k-", lw=2, alpha=0.45,
            label=what + (" (its Dirac delta of strain at x = 0 not drawn)" if delta else ""))


def compare_figure(results: list[Result], field: str = "omega", time_c: float | None = None,
                   exact: bool = True) -> Figure:
    """Several runs: ``field`` along the bar axis at output time ``time_c`` [L/c_e] (default: the first run's
    report time), every run overlaid, with the exact solution of the bar where it applies (the same bar and
    velocity in every run, a step in velocity, uniaxial strain, t <= 2 L/c_e); beside it the energy each run
    dissipates by damage (solid) and numerically (dashed), against time."""
    if not results:
        raise InputError("RUN_DIR", "", "compare needs at least one run folder")
    for r in results:
        check_field(r, field)
    t = results[0].config.output.report_time if time_c is None else time_c
    profiles = [profiles_at(r, t)[0] for r in results]
    labels = _labels(results)
    fig = Figure(figsize=(12, 4.8), dpi=DPI, layout="constrained")
    axs = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    bar, why = exact_bar(results, t) if exact else (None, "")
    if bar is not None:
        _draw_exact(axs[0], bar, field, t)
        axs[1].axhline(0.0, color="k", lw=2, alpha=0.45, label="exact: no dissipation (zero-width zone)")
    for r, p, label in zip(results, profiles, labels):
        extra = f" (max {np.max(p[field]):.3g})" if field == "eps" else ""
        line, = axs[0].plot(p["x"], p[field], "-", marker=".", ms=2.5, lw=1.0, label=label + extra)
        h = r.history
        if len(h.get("time_c", [])):
            axs[1].plot(h["time_c"], h["dissipated_damage"], lw=1.2, color=line.get_color(), label=label)
            axs[1].plot(h["time_c"], np.asarray(h["dissipated_viscosity"]) + np.asarray(h["stabilisation_work"]),
                        "--", lw=0.9, color=line.get_color())
    if bar is not None and field == "eps" and bar.softens:
        top = max(2.2 * (results[0].config.material.eps_f or 0.0), 4 * bar.v / bar.c)
        axs[0].set_ylim(-0.05 * top, top)  # the runs' centre strain runs far above: see (max ...) in the legend
    axs[0].set_xlabel("x [mm] (reference position)")
    axs[0].set_ylabel(FIELDS[field])
    axs[0].set_title(f"{field} at t = {t:.3g} L/c$_e$" + (f"\n{why}" if why else ""), fontsize=9)
    axs[1].axvline(t, color="0.5", lw=0.8, ls=":")
    axs[1].set_xlabel("t / (L/c$_e$) [-]")
    axs[1].set_ylabel("dissipated energy [mJ per mm$^2$]")
    axs[1].set_title("by damage (solid), numerical: viscosity + stabilisation (dashed)", fontsize=9)
    for ax in axs:
        _grid(ax)
        ax.legend(fontsize=7, loc="best")
    return fig


# -- files -----------------------------------------------------------------------------------------------------------


def default_view_path(res: Result, field: str) -> Path:
    return Path(res.path if res.path is not None else ".") / f"view-{field}.png"


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (.png, .pdf or .svg, by its suffix), under a temporary name renamed when complete;
    an :class:`InputError` naming ``--out`` for another suffix or a file that cannot be written."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise InputError("--out", str(path), f"must end in {', '.join(FORMATS[:-1])} or {FORMATS[-1]}")
    try:
        return save_figure(fig, path, DPI)
    except WriteError as e:  # "cannot write PATH: REASON"
        raise InputError("--out", str(path), str(e)) from None
