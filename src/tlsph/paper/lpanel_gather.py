"""A run of the L-panel study as the record its rules read (:mod:`tlsph.paper.lpanel_rules`).

:func:`record` reads one complete run of an ``lpanel-*`` case (SPH or FE, local or nonlocal damage; a
:class:`~tlsph.io.result.Result` from :func:`tlsph.io.folder.open_run` or :func:`~tlsph.io.folder.load_complete`):

- the load strip's load curve (probe ``load``): the peak force [N] and the displacement at it [mm];
- the moment the strip reaches u = 1 mm (:data:`U_END`; the end of the run if it never does) and, from the
  history row nearest it, the damage dissipation and the numerical dissipation (artificial viscosity plus
  hourglass work) [mJ, totals over the thickness];
- the kinetic energy over the external work at the peak and at u = 1 mm [-] (the quasi-static check);
- the band widths across the two vertical segments (probes ``band_x150`` and ``band_x50``: the integral width and
  ``width_half``, at the last output time) [mm];
- the crack path (:func:`tlsph.problem.measures.crack_path`) of the last frame over x <= 250 mm
  (:data:`CRACK_X_MAX`): SPH's free particles at their reference positions, or FE's cell centroids, binned by the
  spacing (SPH: dp; FE: the element size in the crack band, ``body.parameters.band_size``); ``ridge_length``, the
  length of that path [mm], and ``g_f``, the damage dissipation at u = 1 mm over the thickness times the ridge's
  length [N/mm = mJ/mm^2] (what the crack-band runs are set to dissipate: G_f; None without a path).

Units: mm, N, mJ.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tlsph.errors import InputError
from tlsph.paper.lpanel_rules import SEGMENTS, WIDTHS, width_key
from tlsph.problem.measures import crack_path

U_END = 1.0  # [mm] the strip's displacement at which energies and widths are read (issue 33's "at u = 1 mm")
U_TOL = 1e-6  # [mm] the strip has reached U_END when within this of it
LOAD_PROBE = "load"  # the cases' load curve
FREE = 0  # particles.vtkhdf's kind of a free particle (the body's own)
CRACK_X_MAX = 250.0  # [mm] the crack runs from the re-entrant corner (250, 250) to the left edge: its path is read
# over x <= 250 mm, so that damage elsewhere (beside the load strip's pad, at the clamped edge's inner end) is not in it


def _row(times: np.ndarray, t: float) -> int:
    return int(np.argmin(np.abs(np.asarray(times) - t)))


def _share(num: float, den: float) -> float:
    return num / den if den > 0 else math.inf


def _spacing(res) -> float:
    """The bin width of the crack path: SPH's dp, FE's element size in the crack band (else the summary's dp)."""
    if res.summary.get("h") is not None:
        return float(res.summary["dp"])
    params = res.config.body.parameters or {}
    return float(params.get("band_size") or res.summary["dp"])


def _last_damage(res) -> tuple[np.ndarray, np.ndarray] | None:
    """(points (n, 3) in the reference configuration, omega (n,)) of the run's last frame, or None without one."""
    if len(res.mesh):
        _, f = res.mesh[-1]
        cells = np.asarray(res.mesh.cells)
        centroids = np.asarray(res.mesh.points)[cells].mean(axis=1)
        return centroids, np.asarray(f["omega"])
    if len(res.snapshots):
        _, f = res.snapshots[-1]
        free = np.asarray(f["kind"]) == FREE
        return np.asarray(f["X"])[free], np.asarray(f["omega"])[free]
    return None


def moments(res) -> tuple[int, int, int, int, bool]:
    """Where a run's record is read: (the load curve's sample at the peak, its sample where the strip reaches u = 1
    mm (else its last), the history rows nearest those two times, whether the strip reached 1 mm)."""
    if LOAD_PROBE not in res.probes:
        raise InputError("RUN_DIR", str(res.path), f"has no probe {LOAD_PROBE!r}: not a run of an lpanel-* case")
    lc = res.probes[LOAD_PROBE]
    F, u, t = (np.asarray(lc[k], float) for k in ("force", "displacement", "time"))
    k = int(np.argmax(F))
    reached = np.nonzero(u >= U_END - U_TOL)[0]
    end = int(reached[0]) if reached.size else len(u) - 1
    times = res.history["time"]
    return k, end, _row(times, t[k]), _row(times, t[end]), bool(reached.size)


LEDGER = {"external": "external_work", "kinetic": "kinetic", "damage": "dissipated_damage",
          "viscosity": "dissipated_viscosity", "hourglass": "stabilisation_work"}


def ledger(res) -> dict[str, float]:
    """The energy ledger of a run where its record's energies are read (:func:`moments`: u = 1 mm) [mJ]: external
    work, kinetic, damage, artificial viscosity and hourglass (stabilisation) work."""
    row = moments(res)[3]
    return {k: float(res.history[v][row]) for k, v in LEDGER.items()}


def record(res, name: str | None = None) -> dict[str, Any]:
    """The record of one L-panel run (the module docstring); ``name`` defaults to the run's case."""
    pr = res.probes
    k, end, hp, he, reached = moments(res)
    lc = pr[LOAD_PROBE]
    F, u = (np.asarray(lc[key], float) for key in ("force", "displacement"))
    hist = res.history
    s = res.summary
    out: dict[str, Any] = {
        "run": name or s.get("case") or str(res.path), "method": s.get("method"),
        "dp": s.get("dp") if s.get("h") is not None else None, "h": s.get("h"),  # (FE: no spacing; its cells vary)
        "h_e": (res.config.body.parameters or {}).get("band_size") if s.get("h") is None else None,
        "l": s.get("nonlocal_length"), "peak_force": float(F[k]), "u_at_peak": float(u[k]),
        "u_end": float(u[end]), "reached_u_end": reached,
        "energy": float(hist["dissipated_damage"][he]),
        "numerical": float(hist["dissipated_viscosity"][he] + hist["stabilisation_work"][he]),
        "ke_peak": _share(float(hist["kinetic"][hp]), float(hist["external_work"][hp])),
        "ke_end": _share(float(hist["kinetic"][he]), float(hist["external_work"][he])),
    }
    for x in SEGMENTS:
        cols = pr.get(f"band_x{x:g}", {}).get("columns", {})
        for m in WIDTHS:
            vals = cols.get(m, ((),))[0]
            out[width_key(m, x)] = float(vals[-1]) if len(vals) else None
    dmg = _last_damage(res)
    if dmg is None:
        out["path"] = None
    else:
        dx = _spacing(res)
        left = dmg[0][:, 0] <= CRACK_X_MAX + 0.5 * dx
        out["path"] = crack_path(dmg[0][left], dmg[1][left], dx)
    out["ridge_length"] = ridge_length(out["path"])
    t = res.config.body.thickness
    out["g_f"] = out["energy"] / (t * out["ridge_length"]) if t and out["ridge_length"] else None
    return out


def ridge_length(path) -> float | None:
    """The length of a crack path (s, c) [mm]: its polyline's; None for no path, 0 for a single bin."""
    if path is None or not len(path[0]):
        return None
    return float(np.sum(np.hypot(np.diff(path[0]), np.diff(path[1]))))
