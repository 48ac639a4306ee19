"""The L panel with local damage by SPH (issue 33's first case, ``lpanel-sph-dp5-h10``; slow: about two minutes on
one core). The FE cases' concrete, pad, 25 ms ramp and probes on 7724 lattice particles at dp = 5 mm, h = 10 mm.

Measured: the run completes with its balance closed (1.2e-6); the kinetic energy is 1.7 % of the work at the
peak and 0.05 % at u = 1 mm (the issue's 2 % at both); the peak is 10.77 kN at u = 0.283 mm (the experiment's
7.22 kN, the published models' 6.5-8.1 kN, the nonlocal FE's at l = 5 mm 12.3 kN: G_f and the band are not yet
calibrated); the crack leaves the re-entrant corner along y of about 250 mm and crosses both band probes
(band_width_half 34.7 mm at x = 150 and 35.0 mm at x = 50, about 3.5 h); the pad under the strip stays
undamaged. The hourglass work is 311 mJ, 8 % of the 3906 mJ dissipated by damage: above the issue's 5 %, which
its report is to state (docs/bodies.md)."""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.body import particles as bp
from tlsph.config import load_config
from tlsph.driver import runner

pytestmark = pytest.mark.slow


def test_the_sph_l_panel_cracks_from_the_corner_quasi_statically():
    cfg = load_config("lpanel-sph-dp5-h10", {"output.vtk": False})
    res, sim = runner.simulate(cfg)[:2]
    s, h = res.summary, res.history
    assert s["status"] == "complete" and s["energy_error"] < 1e-3
    lc = res.probes["load"]
    F, u = np.asarray(lc["force"]), np.asarray(lc["displacement"])
    k = int(np.argmax(F))
    at_peak = int(np.argmin(np.abs(np.asarray(h["time"]) - lc["time"][k])))
    assert h["kinetic"][at_peak] < 0.02 * h["external_work"][at_peak]
    assert h["kinetic"][-1] < 0.02 * h["external_work"][-1]
    assert u[-1] == pytest.approx(1.0, rel=1e-9) and F[-1] < 0.3 * F[k]
    m, om = sim.model, sim.state.material["omega"]
    X = m.lat.X
    broken = om > 0.9
    assert broken[np.hypot(X[:, 0] - 250, X[:, 1] - 250) < 2 * m.dp].any()  # from the corner
    for x in (150, 50):  # across both band probes, a band of a few h
        w = res.probes[f"band_x{x}"]["columns"]["width_half"][0][-1]
        assert 1.5 * s["h"] < w < 6 * s["h"]
    assert np.all(om[bp.region_particles(m.params.body, m.lat, "pad")] == 0.0)
