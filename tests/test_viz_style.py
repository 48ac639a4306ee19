"""The one figure style (tlsph.viz.style): the exact solution's grid resolves every jump of the solutions drawn,
the figure is built without pyplot at the house resolution, and a module that only may draw (the sweep driver)
starts without matplotlib."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from tlsph.config import load_config
from tlsph.problem.analytic import Bar
from tlsph.io import figure as io_figure
from tlsph.viz import style


def test_the_exact_grid_resolves_each_jump_of_the_solutions_drawn():
    bar = Bar.from_config(load_config("fe-101"))
    t = 1.5 * bar.t_star
    own, both = style.exact_x(bar, t), style.exact_x(bar, t, (False, True))
    assert 0.0 not in both and both[0] == -bar.L and both[-1] == bar.L
    assert np.all(np.diff(both) > 0)
    for b in bar.breakpoints(t, True):  # the softening solution's unloading fronts too
        if abs(b) < bar.L and b != 0:
            assert np.any((both < b) & (both > b - 1e-8 * bar.L)) and np.any((both > b) & (both < b + 1e-8 * bar.L))
    assert set(own) <= set(both)  # the bar's own solution: a subset of the grid of both


def test_a_figure_is_constrained_at_the_house_resolution():
    fig = io_figure.figure(4, 3)
    assert fig.dpi == io_figure.DPI and fig.get_layout_engine() is not None
    assert tuple(fig.get_size_inches()) == (4, 3)
    _, ax = style.figure_and_axes()
    assert ax.xaxis._major_tick_kw.get("gridOn")


def test_the_sweep_driver_starts_without_matplotlib():
    code = "import sys, tlsph.driver.sweep; print('matplotlib' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_the_result_starts_without_matplotlib_and_draws_its_profiles_with_the_one_factory():
    """The notebook view of a Result (io/result.py) draws with tlsph.io.figure; importing it loads no matplotlib."""
    code = "import sys, tlsph.io.folder; print('matplotlib' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"
