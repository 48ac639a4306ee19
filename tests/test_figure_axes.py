"""Figures that say what they show (issue 28, items 5 and 6): every axis of the ``tlsph view``, ``tlsph compare``
and sweep figures carries its unit (label texts checked); ``view`` draws each output time in its own line style
(coinciding damage profiles stay visible), zooms on the damage zone with the report's window (plots.ZOOM_HALF)
and draws strain on the report's linear-then-log axis; ``compare`` puts its legend below the axes, names the
config keys that differ between the runs (in the title and the labels) and writes into runs/ by default.

The runs are tiny: sph-1d-101 with 51 particles (and one with lambda 1.6), sph-2d-101 with 31 x 3, fe-101 with
51 elements."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib.figure
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

import tlsph
from tlsph.driver import sweep
from tlsph.io.folder import open_run
from tlsph.problem.measures import SUMMARY_UNITS
from tlsph.viz import plots, style, view

UNIT = re.compile(r"\[[^\]]+\]")  # "[mm]", "[-]", "[mJ/mm$^2$]", "[L/c$_e$]"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("axes")
    out = {"1d": root / "sph1d", "lam": root / "sph1d-lam", "2d": root / "sph2d", "fe": root / "fe"}
    tlsph.run("sph-1d-101", {"geometry.n_x": 51}, out=out["1d"])
    tlsph.run("sph-1d-101", {"geometry.n_x": 51, "solver.lambda": 1.6}, out=out["lam"])
    tlsph.run("sph-2d-101", {"geometry.n_x": 31, "geometry.n_t": 3}, out=out["2d"])
    tlsph.run("fe-101", {"geometry.n_x": 51}, out=out["fe"])
    return {k: open_run(v) for k, v in out.items()}


def _labelled_axes(fig):
    """(axes, xlabel, ylabel) of every axes of a figure; a colour bar's axes has one label only."""
    return [(ax, ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]


def _every_axis_has_a_unit(fig) -> None:
    for ax, xl, yl in _labelled_axes(fig):
        labels = [t for t in (xl, yl) if t]
        assert labels, f"an axes without labels: {ax}"
        for text in labels:
            assert UNIT.search(text), f"no unit in {text!r}"


# -- view ------------------------------------------------------------------------------------------------------------


def test_view_axes_carry_units(runs):
    fig = view.view_figure(runs["1d"])
    _every_axis_has_a_unit(fig)
    whole, zoom, energy = fig.axes[:3]
    assert whole.get_xlabel() == zoom.get_xlabel() == "x [mm] (reference position)"
    assert whole.get_ylabel() == zoom.get_ylabel() == "damage $\\omega$ [-]"
    assert energy.get_xlabel() == plots.TIME_LABEL == "t / (L/c$_e$) [-]"
    assert energy.get_ylabel() == "energy per unit cross-section [mJ/mm$^2$]"
    fig2 = view.view_figure(runs["2d"], "sigma")
    _every_axis_has_a_unit(fig2)
    assert [ax.get_xlabel() for ax in fig2.axes[3:5]] == ["x [mm] (current position)"] * 2
    assert [ax.get_ylabel() for ax in fig2.axes[3:5]] == ["y [mm]"] * 2
    assert fig2.axes[-1].get_ylabel() == "stress $\\sigma_x$ [MPa], x component"  # the colour bar


def test_view_draws_each_output_time_distinctly(runs):
    res = runs["1d"]
    fig = view.view_figure(res)
    for ax in fig.axes[:2]:
        lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("t = ")]
        assert len(lines) == len(res.profiles) == 4
        looks = {(ln.get_linestyle(), ln.get_linewidth(), ln.get_marker()) for ln in lines}
        assert len(looks) == len(lines)  # no two times drawn alike
        widths = [ln.get_linewidth() for ln in lines]
        assert widths == sorted(widths, reverse=True)  # later times thinner ...
        z = [ln.get_zorder() for ln in lines]
        assert z == sorted(z) and len(set(z)) == len(z)  # ... and on top
    # t = 1.5 and 2 L/c_e: the damage is frozen, the profiles coincide; both are drawn, the later on top
    p15, p2 = res.profiles[2], res.profiles[3]
    assert max(abs(a - b) for a, b in zip(p15["omega"], p2["omega"])) < 1e-6


def test_view_zooms_on_the_damage_zone_with_the_reports_window(runs):
    assert view.ZOOM_HALF is plots.ZOOM_HALF is style.ZOOM_HALF == 15.0  # one constant, defined in viz.style
    fig = view.view_figure(runs["1d"])
    whole, zoom = fig.axes[:2]
    assert zoom.get_xlim() == (-plots.ZOOM_HALF, plots.ZOOM_HALF)
    assert whole.get_xlim()[1] > 90  # the whole bar beside it
    assert "15 mm" in zoom.get_title()
    assert fig.axes[0].get_legend() is None and len(fig.legends) == 1  # one legend, below the panels


def test_view_strain_uses_the_reports_linear_then_log_axis(runs, tmp_path):
    res = runs["1d"]
    fig = view.view_figure(res, "eps")
    eps_f = res.config.material.eps_f
    for ax in fig.axes[:2]:
        assert ax.get_yscale() == "symlog"
        assert ax.yaxis.get_transform().linthresh == pytest.approx(eps_f)
    elastic = tlsph.run("sph-1d-101", {"geometry.n_x": 51, "material.model": "elastic", "output.end_time": 0.5,
                                       "output.times": [0.5], "output.report_time": 0.5}, out=tmp_path / "el")
    assert view.view_figure(elastic, "eps").axes[0].get_yscale() == "linear"  # no eps_f: a linear axis


# -- compare ---------------------------------------------------------------------------------------------------------


def test_compare_axes_carry_units(runs):
    for field in ("omega", "eps", "sigma", "u"):
        fig = view.compare_figure([runs["1d"], runs["fe"]], field)
        _every_axis_has_a_unit(fig)
        assert fig.axes[2].get_xlabel() == plots.TIME_LABEL
        assert fig.axes[2].get_ylabel() == "dissipated energy per unit cross-section [mJ/mm$^2$]"
    assert fig.axes[0].get_ylabel() == "displacement $u_x$ [mm]"


def test_compare_legend_sits_below_the_axes(runs):
    fig = view.compare_figure([runs["1d"], runs["lam"], runs["fe"]], "eps")
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    r = FigureCanvasAgg(fig).get_renderer()
    fig.draw(r)
    legend = fig.legends[0].get_window_extent(r)
    assert all(legend.y1 <= ax.get_tightbbox(r).y0 + 1 for ax in fig.axes)  # below every panel, off the data
    assert fig.axes[1].get_xlim() == (-plots.ZOOM_HALF, plots.ZOOM_HALF)
    assert fig.axes[0].get_yscale() == "symlog"


def test_compare_names_the_settings_that_differ(runs):
    a, lam, fe = runs["1d"], runs["lam"], runs["fe"]
    assert view.config_differences([a, lam]) == ["solver.lambda"]
    assert view.config_differences([a, a]) == []
    both = view.config_differences([a, lam, fe])
    assert {"solver.method", "solver.lambda"} <= set(both) and "solver.kernel" not in both  # FE has no kernel
    fig = view.compare_figure([a, lam])
    assert "solver.lambda" in fig.get_suptitle()
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(t.startswith("sph1d: ") and "solver.lambda = 1.3" in t for t in texts), texts
    assert any(t.startswith("sph1d-lam: ") and "solver.lambda = 1.6" in t for t in texts), texts
    fig = view.compare_figure([a, fe])
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(t.startswith("fe: ") and "solver.method = fe" in t for t in texts), texts
    assert "the same" in view.compare_figure([a, a]).get_suptitle()


def test_compare_default_path_is_under_runs(runs):
    path = view.default_compare_path([runs["1d"], runs["fe"]], "eps")
    assert path == Path("runs") / "compare-eps-sph1d-vs-fe.png"
    many = view.default_compare_path([runs["1d"]] * 30, "omega")
    assert many.parent == Path("runs") and re.fullmatch(r"compare-omega-30-runs-[0-9a-f]{10}\.png", many.name)


# -- sweep figures ---------------------------------------------------------------------------------------------------


def test_every_sweep_figure_key_has_a_unit():
    assert set(sweep.FIGURE_KEYS) <= set(SUMMARY_UNITS)
    for key in sweep.FIGURE_KEYS:
        assert UNIT.search(sweep.axis_label(key)), key
    cfg = tlsph.load_config("sph-1d-101")
    assert sweep.axis_label("solver.h", cfg) == "solver.h [mm]"
    assert sweep.axis_label("load.velocity", cfg) == "load.velocity [mm/s]"
    assert sweep.axis_label("geometry.n_x", cfg) == "geometry.n_x [-]"
    assert sweep.axis_label("output.report_time", cfg) == "output.report_time [L/c$_e$]"
    assert sweep.axis_label("dissipated_damage", cfg) == "dissipated_damage [mJ/mm$^2$]"
    assert sweep.axis_label("solver.kernel", cfg) == "solver.kernel"  # a string: no unit
    assert sweep.axis_label("solver.bulk_q1", tlsph.load_config("fe-101")) == "solver.bulk_q1 [-]"


def test_sweep_figures_label_their_axes_with_units(tmp_path, monkeypatch):
    f = tmp_path / "s.toml"
    f.write_text('name = "u"\nbase = "sph-1d-101"\n[vary]\n"solver.h" = [2.5, 3.5]\n"load.velocity" = [1e5, 1.2e5]\n'
                 '[figures]\nkeys = ["width_half", "dissipated_damage", "energy_error"]\n')
    sw = sweep.load_sweep(f)
    df = pd.DataFrame([{"solver.h": h, "load.velocity": v, "status": "complete", "width_half": 10 * h,
                        "dissipated_damage": 500 + h, "energy_error": 1e-4} for h in (2.5, 3.5) for v in (1e5, 1.2e5)])
    seen = []
    save = matplotlib.figure.Figure.savefig

    def record(fig, *args, **kwargs):
        seen.append((fig.axes[0].get_xlabel(), fig.axes[0].get_ylabel()))
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", record)
    paths = sweep.figures(tmp_path / "sw", sw, df)
    assert len(paths) == 6 and all(p.is_file() for p in paths)
    assert set(seen) == {(x, y) for x in ("solver.h [mm]", "load.velocity [mm/s]")
                         for y in ("width_half [mm]", "dissipated_damage [mJ/mm$^2$]", "energy_error [-]")}
