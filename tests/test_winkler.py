"""Winkler's measured L-panel curve (tlsph.problem.winkler, issue 33): shipped in the package with its source, the
numbers shared/data/lpanel/README.md and the L-panel issue state, and drawn beneath an L panel's load curve when
the panel has damage."""

from __future__ import annotations

import tomllib
from pathlib import Path
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

from tlsph.config import load_config
from tlsph.problem import winkler
from tlsph.viz import bodies

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402 (after the backend)

REPO = Path(__file__).resolve().parents[1]


def test_series_a_is_the_published_curve():
    m = winkler.series_a()
    assert len(m.u) == len(m.F) == 32 and np.all(np.diff(m.u) > 0)
    u, F = m.peak
    assert u == pytest.approx(0.2078, abs=1e-4) and F == pytest.approx(7219.0, abs=1.0)
    # the points of the softening branch and the set-up's initial slope (about 41 kN/mm)
    assert np.interp(0.45, m.u, m.F) == pytest.approx(3.0e3, rel=0.05)
    assert np.interp(1.0, m.u, m.F) == pytest.approx(1.04e3, rel=0.05)
    assert np.interp(0.1, m.u, m.F) / 0.1 == pytest.approx(41e3, rel=0.05)
    assert any("Winkler" in line and "2001" in line for line in m.source)
    assert any("lShapedPanelBenchmark" in line for line in m.source)
    with pytest.raises(ValueError):
        m.F[0] = 1.0  # read-only: one copy per process


def test_the_csv_ships_in_the_package_as_the_shared_file():
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert "data/*.csv" in meta["tool"]["setuptools"]["package-data"]["tlsph"]
    shared = REPO.parent / "shared" / "data" / "lpanel" / "winkler_series_a.csv"
    if shared.is_file():  # (a checkout beside the project's shared folder)
        assert winkler.SERIES_A.read_bytes() == shared.read_bytes()


def _run(case: str) -> SimpleNamespace:
    u = np.linspace(0.0, 1.0, 11)
    return SimpleNamespace(config=load_config(case), probes={
        "load": {"kind": "load_curve", "displacement": u, "force": 7e3 * u * np.exp(-3 * u)}})


@pytest.mark.parametrize("case,measured", [("lpanel-fe-local-h5", True), ("lpanel-fe-nl-h5-l5", True),
                                           ("lpanel-fe-elastic", False), ("plate-hole-fe-elastic", False)])
def test_the_measured_points_are_drawn_beneath_an_l_panel_with_damage(case, measured):
    ax = Figure().add_subplot()
    assert bodies.draw_load_curves(ax, [(case, _run(case))]) == 1
    labels = [line.get_label() for line in ax.get_lines()]
    assert (winkler.series_a().label in labels) == measured
    assert bodies.is_lpanel_fracture(_run(case)) == measured
