"""What ``tlsph show`` prints: the config of a case, a TOML file or a run folder as annotated TOML.

Every line that is not part of the config is a TOML comment, so the whole output can be saved as a file and run:
``tlsph show sph-1d-201 > my.toml`` starts from the case (``base = "sph-1d-201"``, no case line, so the file runs
into ``runs/my``) with every key written out. A run folder adds its summary, each number with its unit.

This module imports no solver and no HDF5 (``tlsph show CASE`` answers in well under a second); the command line
reads a run folder's ``result.h5`` and passes the :class:`~tlsph.io.results.Result` in.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tlsph.config import Config, Derived, apply_overrides, derive, load_config
from tlsph.config.load import base_data, read_spec
from tlsph.config.reference import annotated_toml
from tlsph.plan import cases
from tlsph.problem.measures import SUMMARY_UNITS as UNITS
from tlsph.problem.methods import method_of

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


def config_text(cfg: Config, base: str | None, default_case: str | None) -> str:
    """``cfg`` as annotated TOML that loads back to it, but for the case name, which follows the file's name:
    ``base = "<base>"`` first when it has one; a case line only when the case is not ``default_case`` (a case's
    own name, a file's stem: the name the saved text gets anyway) and names no built-in case (a file may not);
    a description line unless it is the one the base gives (``from <case> (...)``)."""
    implied = base_data(base)["description"] if base is not None else ""
    write_case = cfg.case is not None and cfg.case != default_case and cfg.case not in cases.REGISTRY
    return annotated_toml(cfg, base=base, case=write_case, description=cfg.description != implied)


def velocity_lines(cfg: Config, d: Derived) -> list[str]:
    return d.velocity_lines(cfg) + [f"WARNING: {w}" for w in d.warnings]


def derived_lines(cfg: Config, d: Derived) -> list[str]:
    """The derived quantities and the velocity check, as comment lines."""
    sph = method_of(cfg.solver.method).smoothing  # h, lambda and driven particle layers; else FE's element length
    out = ["# derived"]
    out.append(f"# L = {d.L:g} mm (half length), dp = {d.dp:.6g} mm" + (
        f", h = {d.h:.6g} mm, lambda = h/dp = {d.lam:.6g}, driven layers = {d.n_driven_layers} "
        f"({d.n_driven_layers * d.dp:.4g} mm = {d.n_driven_layers * d.dp / d.h:.3g} h each)"
        if sph else " (element length)"))
    steps = f"at least {cfg.output.end_time * d.t_c / d.dt_max:.0f} steps"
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


def spec_text(spec: str | Path | dict | Config, overrides: list[str] | dict | None = None) -> str:
    """What ``tlsph show CASE|FILE`` prints: a header, the annotated config, the derived quantities."""
    src = read_spec(spec)
    cfg = load_config(spec, overrides)  # named after its overrides, as `tlsph run` names it
    named = apply_overrides(src.data, overrides).get("case") != cfg.case  # renamed by its overrides
    d = derive(cfg)
    head = [f"# case: {cfg.case or '-'}  ({cfg.description or 'no description'})",
            f"{UNITS_LINE}; config hash {cfg.hash}", SAVE_LINE]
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
    if v is None:
        return "null"
    text = f"{v:.6g}" if isinstance(v, float) else str(v)
    return f"{text} {unit}" if unit and unit != "-" else text


def summary_lines(summary: dict[str, Any]) -> list[str]:
    """The summary's key numbers with their units, as comment lines (:data:`SUMMARY_UNITS`)."""
    rows = [(k, _value(summary.get(k), u)) for k, u in SUMMARY_UNITS.items()
            if not (k in _UNLESS_SET and summary.get(k) is None)]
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
    """What ``tlsph show RUN_DIR`` prints for a :class:`~tlsph.io.results.Result` read from ``folder``: its config
    (``base`` = the built-in case it starts from, :func:`base_case`; never a case line, so the saved text does
    not run into the same folder) and its summary."""
    cfg, summary = result.config, result.summary
    base = base_case(cfg.case)
    head = [f"# run folder: {folder}  (status {summary.get('status', '-')}; case {cfg.case or '-'}: "
            f"{cfg.description or 'no description'})",
            f"{UNITS_LINE}; config hash {cfg.hash}", SAVE_LINE]
    return ("\n".join(head) + "\n" + config_text(cfg, base, cfg.case) + "\n"
            + "# summary\n" + "\n".join(summary_lines(summary)) + "\n")
