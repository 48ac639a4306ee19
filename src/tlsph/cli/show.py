"""What ``tlsph show`` prints: the config of a case, a TOML file or a run folder as annotated TOML.

Every line that is not part of the config is a TOML comment, so the whole output can be saved as a file and run:
``tlsph show sph-1d-201 > my.toml`` starts from the case (``base = "sph-1d-201"``, no case line, so the file runs
into ``runs/my``) with every key written out. A run folder adds its summary, each number with its unit.

A body's config (``body.kind = "mesh"`` or ``"shape"``) has no ``[geometry]``, ``[load]`` and no half length L:
its derived lines are the particle spacing, h, c_e and the time step, the body, its conditions and probes in words,
and its times are in s (``output.time_unit``).

This module imports no solver and no HDF5 (``tlsph show CASE`` answers in well under a second); the command line
reads a run folder's ``result.h5`` and passes the :class:`~tlsph.io.result.Result` in.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from tlsph.body import shapes
from tlsph.config import Config, Derived, apply_overrides, derive, load_config
from tlsph.config.load import base_data, read_spec
from tlsph.config.reference import annotated_toml, toml_value
from tlsph.plan import cases
from tlsph.problem.measures import SUMMARY_UNITS as UNITS
from tlsph.problem.methods import method_of
from tlsph.text import number

UNITS_LINE = "# units: mm, tonne, s, N, MPa, mJ; output times in L/c_e"
SAVE_LINE = ("# this is TOML: saved as NAME.toml, `tlsph run NAME.toml` runs it into runs/NAME; every key is "
             "described in docs/config.md")

SHOWN_SUMMARY = (
    "status", "case", "method", "config_hash", "tlsph_version", "commit", "n_free", "n_driven", "n_ghost", "n_pairs",
    "dp", "h", "lambda", "c_e", "v", "nonlocal_length", "report_time", "peak_damage", "width_1pct", "width_half",
    "width_full", "crack_opening", "centre_strain", "centre_stress", "dissipated_damage", "dissipated_numerical",
    "external_work", "energy_error", "steps", "wall_s", "jit_s", "error",
)
SUMMARY_UNITS: dict[str, str] = {k: UNITS.get(k, "") for k in SHOWN_SUMMARY}
"""The summary keys ``tlsph show RUN_DIR`` prints, in this order, with their units (docs/results.md)."""
_UNLESS_SET = ("h", "lambda", "nonlocal_length", "jit_s", "error")  # left out when null: they do not apply to the run
BODY_SUMMARY_UNITS: dict[str, str] = {
    **{k: SUMMARY_UNITS[k] for k in ("status", "case", "method", "config_hash", "tlsph_version", "commit")},
    "body_dimension": "-", "particles": "", "plane": "", "thickness": "mm", "elements": "-", "element": "",
    **{k: UNITS.get(k, "-") for k in ("n_particles", "n_free", "n_driven", "n_ghost", "n_pairs", "dp", "h",
                                       "lambda", "c_e")},
    "report_time": "s",
    **{k: "mJ" for k in ("external_work", "kinetic", "elastic", "dissipated_damage", "dissipated_viscosity",
                         "stabilisation_work")},
    **{k: SUMMARY_UNITS[k] for k in ("energy_error", "steps", "wall_s", "jit_s", "error")},
}
"""The summary keys ``tlsph show RUN_DIR`` prints for a body (``tlsph.driver.runner.body_summary``), those the
summary has, with their units: energies are totals over the body [mJ], not per mm^2; then each probe's last value
(``probe_<name>``)."""
PROBE_UNITS = {"reaction": "N", "displacement": "mm", "point": "mm"}


def config_text(cfg: Config, base: str | None, default_case: str | None) -> str:
    """``cfg`` as annotated TOML that loads back to it, but for the case name, which follows the file's name:
    ``base = "<base>"`` first when it has one; a case line only when the case is not ``default_case`` (a case's
    own name, a file's stem: the name the saved text gets anyway) and names no built-in case (a file may not);
    a description line unless it is the one the base gives (``from <case> (...)``)."""
    implied = base_data(base)["description"] if base is not None else ""
    write_case = cfg.case is not None and cfg.case != default_case and cfg.case not in cases.REGISTRY
    return annotated_toml(cfg, base=base, case=write_case, description=cfg.description != implied)


def units_line(cfg: Config) -> str:
    """:data:`UNITS_LINE`, with the unit of the config's output times (``output.time_unit``)."""
    unit = cfg.output.time_unit
    return UNITS_LINE if unit == "L/c_e" else UNITS_LINE.replace("in L/c_e", f"in {unit}")


def comment_text(text: str) -> str:
    """``text`` as it may stand in a TOML comment: as it is, or quoted with TOML's escapes where it holds a control
    character (a newline would end the comment, and TOML allows no other control character in one)."""
    if any(ord(c) < 32 and c != "\t" or ord(c) == 127 for c in text):
        return toml_value(text)
    return text


def velocity_lines(cfg: Config, d: Derived) -> list[str]:
    return d.velocity_lines(cfg) + [f"WARNING: {w}" for w in d.warnings]


def derived_lines(cfg: Config, d: Derived) -> list[str]:
    """The derived quantities and the velocity check, as comment lines (a body's: :func:`body_lines`)."""
    if not cfg.is_bar:
        return body_lines(cfg, d)
    sph = method_of(cfg.solver.method).smoothing  # h, lambda and driven particle layers; else FE's element length
    out = ["# derived"]
    out.append(f"# L = {d.L:g} mm (half length), dp = {d.dp:.6g} mm" + (
        f", h = {d.h:.6g} mm, lambda = h/dp = {d.lam:.6g}, driven layers = {d.n_driven_layers} "
        f"({d.n_driven_layers * d.dp:.4g} mm = {d.n_driven_layers * d.dp / d.h:.3g} h each)"
        if sph else " (element length)"))
    seconds = d.t_c if cfg.output.time_unit == "L/c_e" else 1.0  # of one unit of the output times
    steps = f"at least {cfg.output.end_time * seconds / d.dt_max:.0f} steps"
    if sph:
        out.append(f"# time step at most cfl * h / c_e = {d.dt_max:.4g} s (hourglass control and viscosity lower "
                   f"it a little); {steps}")
        out.append(f"# free particles: {d.n_free}; driven: {d.n_driven}")
    else:
        out.append(f"# time step at most cfl * dx / c_e = {d.dt_max:.4g} s (bulk viscosity lowers it in "
                   f"compression); {steps}")
        out.append(f"# nodes: {d.n_particles}; free: {d.n_free}; driven (the two ends): {d.n_driven}")
        if d.nonlocal_length is not None:
            m = cfg.material
            extent = (f"kept for r <= {m.nonlocal_truncation:g} l" if m.nonlocal_weight == "gauss"
                      else "R = sqrt(7) l")
            out.append(f"# nonlocal damage: l = {d.nonlocal_length:g} mm = {d.l_over_dx:.4g} dx, weight "
                       f"{m.nonlocal_weight} ({extent})")
    out += [f"# {line}" for line in velocity_lines(cfg, d)]
    return out


def _history_words(bc: Any) -> str:
    if bc.history == "step":
        return "from t = 0 (a step)"
    if bc.history == "smooth":
        return (f"ramped smoothly over T = {number(bc.duration, 'g', unit='s')}" if bc.duration is not None
                else "ramped smoothly")
    rows = bc.table or []
    end = f" to t = {number(rows[-1][0], 'g', unit='s')}" if rows and rows[-1] else ""
    return f"times the table of {len(rows)} (t, f) pairs{end}"


def bc_words(i: int, bc: Any, nodes: bool = False) -> str:
    """One ``[[bc]]`` in words: ``bc.0: region top, y: displacement 0.3 mm, ramped smoothly over T = 0.001 s``;
    ``nodes``: an FE body's (the region's nodes: no layer)."""
    comps = ", ".join(bc.components)
    if bc.fixed:
        what = "held fixed"
    elif bc.velocity is not None:
        what = f"velocity {number(bc.velocity, 'g', unit='mm/s')}, {_history_words(bc)}"
    elif bc.displacement is not None:
        what = f"displacement {number(bc.displacement, 'g', unit='mm')}, {_history_words(bc)}"
    else:
        what = "nothing prescribed"
    layer = ("; on the region's nodes" if nodes else "" if bc.layer == "outside"
             else "; the body's own particles near it (layer inside)")
    return f"bc.{i}: region {bc.region}, {comps}: {what}{layer}"


def probe_words(p: Any) -> str:
    """One ``[[probe]]`` in words, with the unit of what it records."""
    if p.kind == "reaction":
        return f"{p.name}: the reaction of region {p.region} [N]"
    if p.kind == "displacement":
        return f"{p.name}: the mean displacement of region {p.region} [mm]"
    if p.kind == "point":
        at = ", ".join(f"{c:g}" for c in p.point or [])
        return f"{p.name}: the displacement of the particle nearest ({at}) mm [mm]"
    if p.kind in ("line", "band_width"):
        a, b = (", ".join(f"{c:g}" for c in e or []) for e in (p.start, p.end))
        what = (f"{p.field} at {p.points} points" if p.kind == "line"
                else f"the widths of the damage band across {p.points} points [mm]")
        return f"{p.name}: {what} on the segment ({a}) - ({b}) mm, at the output times"
    if p.kind == "damaged_area":
        return f"{p.name}: the area (3D: volume) where omega exceeds 0.5 and 0.99 [mm^2, mm^3]"
    return (f"{p.name}: load curve, the {p.component} force of {p.force} [N] against the {p.component} "
            f"displacement of {p.displacement} [mm]")


def body_words(cfg: Config) -> str:
    """What the body is: its kind (the shape and its parameters, or the mesh file), 2D plane and thickness, and its
    symmetry planes."""
    b = cfg.body
    if b.kind == "shape":
        params = ", ".join(f"{k} {str(v).lower()}" if isinstance(v, bool) else
                           f"{k} {v:g}" if k in shapes.COUNT_PARAMETERS else f"{k} {v:g} mm"
                           for k, v in b.parameters.items())
        what = f"shape {b.shape}" + (f" ({params})" if params else "")
        dim = 3 if b.shape in shapes.SOLID_SHAPES else 2
    else:
        what = f"mesh file {b.file}"
        dim = b.dimension
    parts = [what]
    if dim == 3:
        parts.append("3D")
    else:
        flat = f"plane {b.plane or 'strain'}, thickness t = {number(b.thickness or 1.0, 'g', unit='mm')}"
        parts.append(f"2D: {flat}" if dim == 2 else f"if 2D (the file's cells decide): {flat}")
    if b.symmetry:
        parts.append("symmetry planes " + ", ".join(t.strip() for t in b.symmetry))
    return "; ".join(parts)


def body_lines(cfg: Config, d: Derived) -> list[str]:
    """A body's derived quantities, as comment lines: what is known before its mesh is read or built (the counts
    are the run's, in its summary); no L and no end velocity: its times are in s, its loads are its [[bc]]."""
    b = cfg.body
    out = ["# derived", f"# body: {body_words(cfg)}"]
    meshed = method_of(cfg.solver.method).meshed
    if meshed:
        out.append("# explicit FE on the body's mesh: its nodes and cells (their number and the stable step when the "
                   "mesh is read or built: `tlsph run`; the run's summary has them)")
    elif b.particles == "lattice" and b.dp is not None:
        out.append(f"# particles: a lattice of spacing dp = {d.dp:.6g} mm clipped to the body; h = {d.h:.6g} mm, "
                   f"lambda = h/dp = {d.lam:.6g}")
    else:
        out.append(f"# particles: one per cell of the mesh (its centroid); h = {d.h:.6g} mm")
    seconds = d.t_c if cfg.output.time_unit == "L/c_e" else 1.0
    end = cfg.output.end_time * seconds
    out.append(f"# c_e = sqrt(M/rho) = {d.c_e:.6g} mm/s (M = E(1-nu)/((1+nu)(1-2nu)) = {d.M:.6g} MPa)")
    if meshed:
        out.append(f"# conditions ({len(cfg.bc)}):")
        out += [f"#   {bc_words(i, bc, nodes=True)}" for i, bc in enumerate(cfg.bc)]
        if cfg.probe:
            out.append(f"# probes ({len(cfg.probe)}), recorded every {cfg.output.history_stride} steps:")
            out += [f"#   {probe_words(p)}" for p in cfg.probe]
        return out
    steps = (f"at least {end / d.dt_max:.0f} steps to t = {end:g} s" if math.isfinite(d.dt_max) and d.dt_max > 0
             else f"no finite number of steps to t = {end:g} s")  # (a body's scales are not range-checked yet)
    out.append(f"# time step at most cfl * h / c_e = {d.dt_max:.4g} s (hourglass control and viscosity lower it a "
               f"little); {steps}")
    out.append("# particle counts: when the body is built (`tlsph run`; the run's summary has them)")
    out.append(f"# conditions ({len(cfg.bc)}):")
    out += [f"#   {bc_words(i, bc)}" for i, bc in enumerate(cfg.bc)]
    if cfg.probe:
        out.append(f"# probes ({len(cfg.probe)}), recorded every {cfg.output.history_stride} steps:")
        out += [f"#   {probe_words(p)}" for p in cfg.probe]
    else:
        out.append("# probes: none")
    out += [f"# WARNING: {w}" for w in d.warnings]
    return out


def spec_text(spec: str | Path | dict | Config, overrides: list[str] | dict | None = None) -> str:
    """What ``tlsph show CASE|FILE`` prints: a header, the annotated config, the derived quantities."""
    src = read_spec(spec)
    cfg = load_config(spec, overrides)  # named after its overrides, as `tlsph run` names it
    named = apply_overrides(src.data, overrides).get("case") != cfg.case  # renamed by its overrides
    d = derive(cfg)
    head = [f"# case: {cfg.case or '-'}  ({comment_text(cfg.description) or 'no description'})",
            f"{units_line(cfg)}; config hash {cfg.hash}", SAVE_LINE]
    # the name the overrides give is no case line: the saved file is named after itself
    default_case = cfg.case if named else src.default_case
    return "\n".join(head) + "\n" + config_text(cfg, src.base, default_case) + "\n" + \
        "\n".join(derived_lines(cfg, d)) + "\n"


def run_folder(spec: str) -> Path | None:
    """The run folder ``spec`` names, or None when it is a case or a file (``.toml``, as :func:`read_spec` reads
    it). A built-in case name wins over a folder of the same name in the working directory (``./sph-1d-201``
    names the folder)."""
    if spec in cases.REGISTRY or spec.endswith(".toml"):
        return None
    p = Path(spec)
    return p if p.is_dir() else None


def _value(v: Any, unit: str) -> str:
    return number(v, ".6g", none="null", unit="" if unit == "-" else unit)


def summary_lines(summary: dict[str, Any], cfg: Config | None = None) -> list[str]:
    """The summary's key numbers with their units, as comment lines (:data:`SUMMARY_UNITS`; a body's,
    ``cfg`` given: :data:`BODY_SUMMARY_UNITS` and its probes)."""
    if cfg is not None and not cfg.is_bar:
        return body_summary_lines(summary, cfg)
    units = dict(SUMMARY_UNITS)
    if cfg is not None:
        units["report_time"] = cfg.output.time_unit  # L/c_e, or s for a bar timed in seconds
    rows = [(k, _value(summary.get(k), u)) for k, u in units.items()
            if not (k in _UNLESS_SET and summary.get(k) is None)]
    width = max(len(k) for k, _ in rows)
    return [f"#   {k:<{width}}  {v}" for k, v in rows]


def _given(v: Any) -> bool:
    return v is not None and not (isinstance(v, float) and not math.isfinite(v))


def _probe_value(v: Any, kind: str) -> str:
    if kind == "load_curve" and isinstance(v, list) and len(v) == 2:
        return f"displacement {_value(v[0], 'mm')}, force {_value(v[1], 'N')}"
    if isinstance(v, list):
        text = "[" + ", ".join(number(x, ".6g", none="None") for x in v) + "]"
        return f"{text} {PROBE_UNITS.get(kind, '')}".strip()
    return _value(v, PROBE_UNITS.get(kind, ""))


def body_summary_lines(summary: dict[str, Any], cfg: Config) -> list[str]:
    """A body's summary with units, as comment lines: the keys of :data:`BODY_SUMMARY_UNITS` it has (none null
    but ``status``), then the last value of each probe (``probe_<name>``)."""
    units = {**BODY_SUMMARY_UNITS, "report_time": cfg.output.time_unit}
    rows = [(k, _value(summary.get(k), u)) for k, u in units.items() if _given(summary.get(k)) or k == "status"]
    kinds = {p.name: p.kind for p in cfg.probe}
    for name, kind in kinds.items():
        v = summary.get(f"probe_{name}")
        if v is not None:
            rows.append((f"probe_{name}", _probe_value(v, kind)))
    width = max(len(k) for k, _ in rows)
    return [f"#   {k:<{width}}  {v}" for k, v in rows]


def base_case(case: str | None) -> str | None:
    """The built-in case a run's case name starts from: the case itself, or the longest built-in case that a
    name given by overrides begins with (``sph-1d-201-velocity70000``: ``sph-1d-201``); None for another name."""
    if case is None or case in cases.REGISTRY:
        return case
    starts = [c for c in cases.REGISTRY if case.startswith(c + "-")]
    return max(starts, key=len) if starts else None


def run_text(result: Any, folder: str | Path) -> str:
    """What ``tlsph show RUN_DIR`` prints for a :class:`~tlsph.io.result.Result` read from ``folder``: its config
    (``base`` = the built-in case it starts from, :func:`base_case`; never a case line, so the saved text does
    not run into the same folder) and its summary."""
    cfg, summary = result.config, result.summary
    base = base_case(cfg.case)
    head = [f"# run folder: {folder}  (status {summary.get('status', '-')}; case {cfg.case or '-'}: "
            f"{comment_text(cfg.description) or 'no description'})",
            f"{units_line(cfg)}; config hash {cfg.hash}", SAVE_LINE]
    return ("\n".join(head) + "\n" + config_text(cfg, base, cfg.case) + "\n"
            + "# summary\n" + "\n".join(summary_lines(summary, cfg)) + "\n")
