"""A run's data and its plain-text forms: the :class:`Result` and its :class:`Profile` objects, the keys and units
of the history, the profiles and the summary (documented in ``docs/results.md``), the summary's JSON text
(:func:`summary_text`) and the report profile as ``profile.csv`` with its units in
``profile.csv-metadata.json`` (:data:`PROFILE_METADATA`).

The bar's energies are per mm^2 of cross-section [mJ/mm^2]; lengths in mm, time in s, stress in MPa; a body's
energies and forces are totals [mJ, N] (the problem's :class:`~tlsph.problem.scales.Scales`,
:attr:`Result.scales`).

A :class:`Result` shows itself briefly (``repr``), as a small table with a profile plot in a notebook
(``_repr_html_``) and as pandas DataFrames (:meth:`Result.to_dataframe`). pandas and matplotlib are imported only
there: a solver run does not need them, and they would add seconds to the start of every ``tlsph run``.
"""

from __future__ import annotations

import base64
import html
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tlsph.io.atomic import atomic_path
from tlsph.io.figure import figure
from tlsph.problem.scales import BAR_UNITS, Scales, scales_of
from tlsph.text import number

SCHEMA_VERSION = 2  # 2: tlsph 0.2 (solver keys of one method only; the hash leaves the output keys out)
PROFILE_COLUMNS = ("x", "u", "eps", "sigma", "omega")
HISTORY_KEYS = (
    "time", "time_c", "external_work", "kinetic", "elastic", "dissipated_damage", "dissipated_viscosity",
    "stabilisation_work", "balance_error", "centre_strain", "centre_stress", "peak_damage", "width_1pct",
    "width_half", "width_full", "crack_opening",
)
SUMMARY_KEYS = (
    "schema_version", "status", "tlsph_version", "commit", "config_hash", "numpy_version", "numba_version",
    "method", "case", "n_free", "n_driven", "n_ghost", "n_pairs", "dp", "h", "lambda", "c_e", "v", "report_time",
    "peak_damage", "width_1pct", "width_half", "width_full", "crack_opening", "centre_strain", "centre_stress",
    "dissipated_damage", "dissipated_numerical", "energy_error", "steps", "wall_s",
)
UNITS = BAR_UNITS.units()  # the bar's (a run's own: Result.scales.units())
UNKNOWN_UNIT = "unknown"  # the units attribute of a series no table below knows (a solver's new key)
HISTORY_UNITS: dict[str, str] = BAR_UNITS.history_units()
"""The unit of each history series of the bar (the ``units`` attribute of ``/history/<key>``; energies per mm^2);
a run's own: ``Result.scales.history_units()``."""
PROFILE_UNITS: dict[str, str] = {
    "x": "mm", "u": "mm", "v": "mm/s", "eps": "-", "sigma": "MPa", "omega": "-", "sigma_lat": "MPa",
}
"""The unit of each profile field (the ``units`` attribute of ``/profiles/NNN/<field>``)."""


@dataclass
class Profile:
    """Fields along the bar axis at one time: x ascending (reference position), u, v, eps, sigma, omega, ..."""

    time: float  # s
    time_c: float  # t / (L/c_e)
    fields: dict[str, np.ndarray]

    def __getitem__(self, k: str) -> np.ndarray:
        return self.fields[k]


REPR_KEYS = (  # summary key, unit: the numbers a Result shows of itself (repr and the notebook table)
    ("peak_damage", ""), ("width_half", "mm"), ("width_full", "mm"), ("crack_opening", "mm"),
    ("dissipated_damage", "mJ/mm^2"), ("energy_error", ""),
)
HTML_KEYS = (("dp", "mm"), ("h", "mm"), ("v", "mm/s"), ("report_time", "L/c_e")) + REPR_KEYS + (("wall_s", "s"),)
DATAFRAME_KINDS = ("profiles", "history")


@dataclass(repr=False)
class Result:
    """A run read back from its folder (or just produced by a solver).

    ``snapshots``: every particle's fields at the output times, [(t [s], fields)], fields as
    ``SPHModel.snapshot`` ("X", "u", "v", "eps", "sigma", "omega", "kappa", "U", "dissipated", "kind"). A run
    holds them in memory (a list); :func:`~tlsph.io.folder.load_result` gives a
    :class:`~tlsph.io.frames.ParticleFrames`, read lazily from the folder's particles.vtkhdf (which also holds the
    frames of ``output.snapshot_stride``, see :func:`ParticleFrames.all_frames
    <tlsph.io.frames.ParticleFrames.all_frames>`). Empty for 1D, FE and ``output.vtk = false``.

    ``mesh``: an FE body's mesh frames at the output times and the end, [(t [s], fields)], fields as
    :meth:`tlsph.fe.bodies.FEBodyModel.snapshot`: a :class:`~tlsph.io.frames.MeshFrames` read lazily from the folder's
    mesh.vtkhdf (``mesh.points``, ``mesh.cells``, ``mesh.cell_type`` give the mesh). Empty otherwise.
    """

    config: Any  # tlsph.config.Config
    summary: dict[str, Any]
    history: dict[str, np.ndarray]
    profiles: list[Profile] = field(default_factory=list)
    path: Path | None = None
    snapshots: Sequence = field(default_factory=list)  # (t, full fields) at the output times (see above)
    reused: bool = False  # read back from a complete folder by runner.run_cached instead of run
    probes: dict[str, dict] = field(default_factory=dict)  # a body's probes (tlsph.problem.observers.Probes.series)
    problem_scales: Scales | None = None  # the run's Problem.scales (None: taken from the config)
    mesh: Sequence = field(default_factory=list)  # an FE body's mesh frames (see above)

    @property
    def scales(self) -> Scales:
        """The units of the data (:class:`tlsph.problem.scales.Scales`): the run's Problem's, or the config's."""
        if self.problem_scales is None:
            self.problem_scales = scales_of(self.config)
        return self.problem_scales

    def profile_at(self, time_c: float) -> Profile:
        for p in self.profiles:
            if abs(p.time_c - time_c) < 1e-9:
                return p
        raise KeyError(f"no profile at t = {time_c} L/c_e; have {[p.time_c for p in self.profiles]}")

    @property
    def report(self) -> Profile:
        return self.profile_at(self.config.output.report_time)

    # -- how a result shows itself: a line, a notebook cell, DataFrames ------------------------------------------

    def __repr__(self) -> str:
        # the dataclass repr printed every array (166,636 characters for sph-1d-201): a line of what matters
        s = self.summary
        parts = [str(s.get("method") or self.config.solver.method), str(s.get("status", "?")),
                 f"{s.get('steps', '?')} steps"]
        for key, unit in REPR_KEYS:
            if s.get(key) is not None:
                parts.append(f"{key} {number(s[key])}" + (f" {unit}" if unit else ""))
        if self.path is not None:
            parts.append(f"path {_short_path(self.path)}")
        return f"<Result {self.config.case or 'run'}: {', '.join(parts)}>"

    def _repr_html_(self) -> str:
        """A small table (case, method, status, steps, the key numbers of the summary, the folder) and the
        strain and damage profiles at the output times as an inline PNG (a few kB)."""
        s = self.summary
        rows = [("case", self.config.case or "(none)", ""), ("method", s.get("method", ""), ""),
                ("status", s.get("status", ""), ""), ("steps", s.get("steps", ""), "")]
        rows += [(k, number(s[k]), u) for k, u in HTML_KEYS if s.get(k) is not None]
        if s.get("error"):
            rows.append(("error", s["error"], ""))
        if self.path is not None:
            rows.append(("path", str(self.path), ""))
        cells = "".join(f"<tr><th style='text-align:left'>{html.escape(str(k))}</th>"
                        f"<td style='text-align:left'>{html.escape(str(v))}</td><td>{html.escape(u)}</td></tr>"
                        for k, v, u in rows)
        table = f"<table>{cells}</table>"
        img = ""
        if self.profiles:
            png = base64.b64encode(_profile_png(self)).decode("ascii")
            alt = html.escape(f"strain and damage along the bar at t = "
                              f"{', '.join(f'{p.time_c:g}' for p in self.profiles)} L/c_e")
            img = f"<img src='data:image/png;base64,{png}' alt='{alt}'/>"
        return (f"<div><b>tlsph Result</b> {html.escape(self.config.case or '')}"
                f"<div style='display:flex;gap:1em;align-items:flex-start'>{table}{img}</div></div>")

    def to_dataframe(self, kind: str = "profiles"):
        """The profiles or the history as a pandas DataFrame; ``df.attrs["units"]`` gives each column's unit.

        ``kind="profiles"``: long format, one row per axis point and output time, columns ``time_c`` [L/c_e],
        ``x`` and each profile field (u, v, eps, sigma, omega, ...), ``time_c`` ascending, then ``x``.
        ``kind="history"``: one row per recorded step, one column per history series (``time``, ``time_c``, the
        energies, ...), as :attr:`history`.
        """
        import pandas as pd  # here only: see the module docstring

        if kind == "history":
            df = pd.DataFrame({k: np.asarray(v) for k, v in self.history.items()})
            units = self.scales.history_units()
            df.attrs["units"] = {k: units.get(k, UNKNOWN_UNIT) for k in df.columns}
            return df
        if kind != "profiles":
            raise ValueError(f"to_dataframe(kind={kind!r}): kind must be one of {', '.join(DATAFRAME_KINDS)}")
        names: list[str] = ["x"]
        for p in self.profiles:
            names += [k for k in p.fields if k not in names]
        n = [len(p["x"]) for p in self.profiles]
        cols: dict[str, np.ndarray] = {"time_c": np.repeat([p.time_c for p in self.profiles], n).astype(float)}
        for k in names:  # a field missing at one time (none does today) is NaN there
            cols[k] = np.concatenate([np.asarray(p.fields[k], dtype=float) if k in p.fields else np.full(m, np.nan)
                                      for p, m in zip(self.profiles, n)]) if self.profiles else np.zeros(0)
        df = pd.DataFrame(cols)
        df.attrs["units"] = {"time_c": "L/c_e", **{k: PROFILE_UNITS.get(k, UNKNOWN_UNIT) for k in names}}
        return df


def _short_path(p: Path, most: int = 120) -> str:
    s = str(p)
    return s if len(s) <= most else "..." + s[-(most - 3):]


def _profile_png(res: Result) -> bytes:
    """The strain and damage profiles of ``res`` at its output times, a small PNG (matplotlib's Agg canvas: no
    pyplot, so a notebook's own backend is left alone: :func:`tlsph.io.figure.figure`)."""
    fig = figure(6.4, 2.3, dpi=72)
    ax_e, ax_w = fig.subplots(1, 2, sharex=True)
    for p in res.profiles:
        label = f"{p.time_c:g}"
        ax_e.plot(p["x"], p["eps"], lw=1, label=label)
        ax_w.plot(p["x"], p["omega"], lw=1, label=label)
    ax_e.set(xlabel="x [mm]", ylabel="strain eps [-]")
    ax_w.set(xlabel="x [mm]", ylabel="damage omega [-]", ylim=(-0.05, 1.05))
    ax_w.legend(title="t [L/c_e]", fontsize=7, title_fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5),
                frameon=False)  # beside the data, not on it
    for ax in (ax_e, ax_w):
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(8)
        ax.yaxis.label.set_size(8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


# -- the plain-text forms: profile.csv with its units, summary.json ---------------------------------------------------


def write_profile_csv(path: Path, prof: Profile) -> None:
    """profile.csv: a header line ``x,u,eps,sigma,omega`` and one row per axis point, nothing else, so every CSV
    reader takes it as it is; its units are in the companion :func:`profile_metadata`."""
    cols = [np.asarray(prof.fields[c], dtype=float) for c in PROFILE_COLUMNS]
    data = np.column_stack(cols)
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=",".join(PROFILE_COLUMNS), comments="", fmt="%.10e")


PROFILE_METADATA = "profile.csv-metadata.json"
"""The companion of profile.csv that gives its columns' units: CSV on the Web metadata (W3C, "Metadata Vocabulary
for Tabular Data"), which names such a file ``<csv file>-metadata.json``. A units row in the CSV itself would turn
every column into text for pandas, numpy and spreadsheet readers."""
PROFILE_TITLES = {"x": "reference position X along the bar axis", "u": "axial displacement",
                  "eps": "axial strain", "sigma": "axial stress", "omega": "damage"}


def profile_metadata(time_c: float) -> dict[str, Any]:
    """The CSVW metadata of profile.csv at ``time_c`` [L/c_e]: each column's name, title and unit."""
    return {
        "@context": "http://www.w3.org/ns/csvw",
        "url": "profile.csv",
        "dc:description": f"the axis profile at t = {time_c:g} L/c_e (output.report_time); units mm, tonne, s, N, "
                          "MPa, mJ",
        "tableSchema": {"columns": [
            {"name": c, "titles": f"{c} [{PROFILE_UNITS[c]}]", "datatype": "double",
             "dc:description": PROFILE_TITLES[c], "unit": PROFILE_UNITS[c]} for c in PROFILE_COLUMNS]},
    }


def summary_text(summary: dict[str, Any]) -> str:
    """The text of summary.json: ``status`` first, non-finite numbers as null."""
    ordered = {"status": summary["status"]}
    ordered.update({k: v for k, v in summary.items() if k != "status"})
    return json.dumps(jsonable(ordered), indent=2) + "\n"


def jsonable(obj):
    """``obj`` as JSON holds it: numpy scalars as Python numbers, tuples as lists, non-finite numbers as None."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def read_profile_csv(path: str | Path) -> dict[str, np.ndarray]:
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(PROFILE_COLUMNS)}
