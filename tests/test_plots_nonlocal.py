"""The figures of the nonlocal solution and of SPH against it are written from small constructed inputs."""

import numpy as np
import pytest

from tlsph.config import load_config
from tlsph.io.result import Profile, Result
from tlsph.viz import plots

PNG = b"\x89PNG\r\n\x1a\n"


def _ok(p, path):
    assert p == path and p.read_bytes()[:8] == PNG and p.stat().st_size > 10_000


def _result(spec, n, width):
    """A Result of ``spec`` with a constructed axis profile at 1.5 L/c_e: a damage zone of the given width."""
    cfg = load_config(spec)
    x = np.linspace(-100, 100, n)
    omega = np.clip(1.5 - np.abs(x) / width, 0, 1)
    fields = {"x": x, "u": 1e-3 * x, "eps": 0.0145 + 0.3 * omega, "sigma": 100 * (1 - omega), "omega": omega}
    return Result(cfg, {"status": "complete"}, {}, [Profile(1.5 * 2.9e-5, 1.5, fields)])


def test_nonlocal_objectivity_png(tmp_path):
    ell = [0.5, 1.0, 2.0, 4.0]
    series = {n: {"l": ell, "dissipated_damage": [100 * e + n / 100 for e in ell], "width_half": [5 * e for e in ell]}
              for n in (201, 401)}
    _ok(plots.nonlocal_objectivity_png(series, tmp_path / "o.png"), tmp_path / "o.png")


def test_dissipation_elements_png(tmp_path):
    local = {31: 370.0, 101: 150.0, 201: 108.0}
    nl = {2.5: {201: 480.0, 401: 486.0}, 5.0: {201: 975.0, 401: 977.0}}
    _ok(plots.dissipation_elements_png(local, nl, tmp_path / "d.png"), tmp_path / "d.png")


def test_mapping_png(tmp_path):
    h = [1.3, 2.5, 3.2, 2.5]
    dp = [1.0, 1.0, 1.0, 2.0]
    fit = {"a": 0.6, "b": 0.3, "c": 0.5, "residual_std": 0.02}
    fits = {"1": {"h": h, "dp": dp, "l": [0.6 * a + 0.3 * b + 0.5 for a, b in zip(h, dp)], "fit": fit},
            "3": {"h": h, "dp": dp, "l": [0.5 * a + 0.3 * b + 0.6 for a, b in zip(h, dp)], "fit": fit}}
    _ok(plots.mapping_png(fits, tmp_path / "m.png"), tmp_path / "m.png")


def test_sph_nonlocal_png(tmp_path):
    runs = [(_result("sph-1d-101", 101, 4.0), _result("nl-fe-201-l2.5", 201, 4.5), 2.5),
            (_result("exp3-1d-151", 151, 6.0), None, None)]
    _ok(plots.sph_nonlocal_png(runs, tmp_path / "s.png", "title"), tmp_path / "s.png")
    with pytest.raises(ValueError):
        plots.sph_nonlocal_png([], tmp_path / "e.png")
