"""Figures fit for a paper (issue 18, part 5): every figure also as PDF or SVG on request, one house style for
L/c_e, velocities and energy units, every line in a legend and the legend off the data, no text outside the
canvas, a log strain axis where the strain spans decades, particle plots without empty canvas and with undamaged
particles visible, and the numerical artefacts of a profile named on it."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from tlsph.config import load_config
from tlsph.io.result import Profile, Result
from tlsph.problem.analytic import Bar
from tlsph.viz import plots


@pytest.fixture
def figures(monkeypatch):
    """The Figure objects the plot functions save, drawn, in order."""
    saved = []
    save = plots._save

    def keep(fig, path):
        out = save(fig, path)
        FigureCanvasAgg(fig).draw()
        saved.append(fig)
        return out

    monkeypatch.setattr(plots, "_save", keep)
    return saved


def _run(spec, eps_peak=0.9, n=101):
    """A Result of ``spec`` with a constructed report profile and history: the centre strains to ``eps_peak``."""
    cfg = load_config(spec)
    x = np.linspace(-100, 100, n)
    omega = np.clip(1.5 - np.abs(x) / 4.0, 0, 1)
    eps = 0.0145 + eps_peak * omega
    eps[0] = eps[-1] = 0.016  # a spike next to each driven end
    fields = {"x": x, "u": 1e-3 * x, "eps": eps, "sigma": 100 * (1 - omega), "omega": omega}
    t = np.linspace(0, 2, 81)
    e = np.where(t < 1, 0.03 * t, 0.03 + eps_peak * (t - 1))
    history = {"time_c": t, "centre_strain": e, "centre_stress": np.where(e < 0.022, 73422 * e, 0.0),
               "elastic": 1500 * t, "dissipated_damage": 100 * np.clip(t - 1, 0, None),
               "dissipated_viscosity": 5 * t, "stabilisation_work": 2 * t, "peak_damage": np.clip(t - 1, 0, 1),
               "width_half": 5 * np.clip(t - 1, 0, 1)}
    return Result(cfg, {"status": "complete"}, history, [Profile(1.5 * 2.9e-5, 1.5, fields)])


def _inside(fig):
    """Everything drawn lies on the canvas (no clipped title, label, tick label or legend)."""
    r = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    boxes = [ax.get_tightbbox(r) for ax in fig.axes] + [g.get_window_extent(r) for g in fig.legends]
    if fig._suptitle is not None:
        boxes.append(fig._suptitle.get_window_extent(r))
    for b in boxes:
        assert b.x0 >= -1 and b.y0 >= -1 and b.x1 <= W + 1 and b.y1 <= H + 1, (b, (W, H))


def _legend_off_data(fig):
    """The figure's legend is below every axes: it covers no data."""
    r = fig.canvas.get_renderer()
    assert fig.legends, "no legend"
    top = fig.legends[0].get_window_extent(r).y1
    for ax in fig.axes:
        if ax.get_label() != "<colorbar>":
            assert top <= ax.get_window_extent(r).y0 + 1


def test_house_style():
    assert plots.house("t = 1.5 L/c_e, v = 1e+05 mm/s") == "t = 1.5 L/c$_e$, v = 1e5 mm/s"
    assert plots.house("lambda = 1.3, omega > 0.99, eps_f = 0.06, 0 <= x") == (
        "$\\lambda$ = 1.3, $\\omega$ > 0.99, $\\varepsilon_f$ = 0.06, 0 \u2264 x")
    once = plots.house("FE, v = 7e+04 mm/s, t = 1.5 L/c_e (eps_i)")
    assert plots.house(once) == once  # idempotent
    assert plots.house("$\\lambda$ and $x_e$ eps_f") == "$\\lambda$ and $x_e$ $\\varepsilon_f$"  # math untouched
    assert plots.house("2.179e-05 s, lambda_max") == "2.179e-05 s, lambda_max"
    assert [plots.velocity_text(v) for v in (1e5, 7e4, 1.25e5)] == ["1e5 mm/s", "7e4 mm/s", "1.25e5 mm/s"]


def test_wrapped_titles_keep_mathtext_whole():
    text = "Experiment 1: dp variable, lambda = 1.3, 1D, v = 7e4 mm/s (continuum does not soften: damage from " \
           "wave-front overshoot), t = 1.5 L/c_e, zoom 0 <= $\\varepsilon_x \\leq 1$"
    lines = plots._wrap(text, 4.0).split("\n")
    assert len(lines) > 1 and all(line.count("$") % 2 == 0 for line in lines)


@pytest.mark.parametrize("fmt", ["pdf", "svg"])
def test_formats_beside_the_png(tmp_path, fmt):
    bar = Bar.from_config(load_config("fe-101"))
    with plots.formats(fmt):
        p = plots.exact_profile_png(bar, "sigma", 1.5 * bar.t_star, tmp_path / "a" / "s.png")
    assert p.suffix == ".png" and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    other = p.with_suffix("." + fmt).read_bytes()
    assert other.startswith(b"%PDF") if fmt == "pdf" else b"<svg" in other[:2000]
    with plots.formats(fmt):  # the same figure gives the same bytes (no dates in the metadata)
        plots.exact_profile_png(bar, "sigma", 1.5 * bar.t_star, tmp_path / "b" / "s.png")
    assert (tmp_path / "b" / f"s.{fmt}").read_bytes() == other
    plots.exact_profile_png(bar, "sigma", 1.5 * bar.t_star, tmp_path / "c" / "s.png")  # outside: PNG only
    assert sorted(q.name for q in (tmp_path / "c").iterdir()) == ["s.png"]
    with pytest.raises(ValueError):
        with plots.formats("jpeg"):
            pass


def test_profile_figures_legend_log_axis_and_artefacts(tmp_path, figures):
    runs = [_run("sph-1d-101"), _run("sph-1d-151", 0.5)]
    plots.profile_png(runs, "eps", tmp_path / "e.png", "Experiment 1, 1D, v = 1e+05 mm/s, t = 1.5 L/c_e")
    plots.profile_png(runs, "sigma", tmp_path / "s.png", "stress")
    plots.profile_png([_run("fe-101")], "sigma", tmp_path / "f.png", "FE", per_cell=True)
    eps, sig, fe = figures
    for fig in figures:
        _inside(fig)
        _legend_off_data(fig)
    ax = eps.axes[0]
    assert ax.get_yscale() == "symlog" and ax.get_ylim()[1] > 0.9  # the localised peak is on the axis
    labels = [t.get_text() for t in eps.legends[0].get_texts()]
    assert any("exact" in t for t in labels) and any("logarithmic above" in t for t in labels)
    assert len(labels) == len([line for line in ax.get_lines() if not line.get_label().startswith("_")])
    assert "L/c$_e$" in ax.get_title() and "1e5 mm/s" in ax.get_title()
    assert "driven ends" in sig.axes[0].get_title() and "ringing" in sig.axes[0].get_title()
    assert "ringing" in fe.axes[0].get_title() and "driven ends" not in fe.axes[0].get_title()


def test_centre_stress_strain_log_axis_when_it_spans_decades(tmp_path, figures):
    plots.centre_stress_strain_png([_run("sph-1d-101", 0.9)], tmp_path / "a.png", "SPH")
    plots.centre_stress_strain_png([_run("sph-1d-101", 0.04)], tmp_path / "b.png", "SPH")
    wide, narrow = figures
    assert wide.axes[0].get_xscale() == "log" and narrow.axes[0].get_xscale() == "linear"
    for fig in figures:
        _inside(fig)
        _legend_off_data(fig)


def test_energy_figure_names_every_line_style(tmp_path, figures):
    plots.internal_energy_png([_run("sph-1d-101"), _run("sph-1d-151")], tmp_path / "i.png", "internal energy")
    (fig,) = figures
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(t.startswith("dotted") for t in labels) and any(t.startswith("dashed") for t in labels)
    assert fig.axes[0].get_ylabel() == "energy per unit cross-section [mJ/mm$^2$]"
    assert fig.axes[0].get_xlabel() == plots.TIME_LABEL
    _inside(fig)
    _legend_off_data(fig)


def test_particles_fill_the_canvas_and_show_undamaged_particles(tmp_path, monkeypatch, figures):
    dp = 2.0
    gx, gy, gz = np.meshgrid(np.arange(-49, 50, dp), np.arange(-4, 5, dp), np.arange(-4, 5, dp), indexing="ij")
    X = np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])
    omega = np.clip(1.5 - np.abs(X[:, 0]) / 4.0, 0, 1)
    snap = {"X": X, "u": np.zeros_like(X), "omega": omega, "time_c": 1.5}
    monkeypatch.setattr(plots, "read_vtkhdf", lambda path: [(4.4e-5, snap)])
    plots.particles_png([("run a", "a.vtkhdf"), ("run b", "b.vtkhdf")], tmp_path / "p.png", 1.5, 15.0,
                        "Experiment 1, 3D, v = 1e5 mm/s: particles of the mid-plane, t = 1.5 L/c_e")
    (fig,) = figures
    _inside(fig)
    r = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 2
    W, H = fig.bbox.width, fig.bbox.height
    boxes = [ax.get_window_extent(r) for ax in panels]
    assert sum(b.height for b in boxes) > 0.6 * H  # the panels fill the height: no empty canvas
    assert min(b.x0 for b in boxes) < 0.12 * W and max(b.x1 for b in boxes) > 0.7 * W
    sc = panels[0].collections[0]
    undamaged = sc.get_facecolors()[np.argmin(sc.get_array())]
    assert np.mean(undamaged[:3]) < 0.6  # an undamaged particle is dark on the white canvas, not invisible
    assert sc.get_sizes()[0] > 20  # discs of about the spacing, not dots
