"""A run of the L-panel study as its rules' record (tlsph.paper.lpanel_gather.record), on coarse copies of the
study's cases: SPH at dp = 20 mm, h = 40 mm (2 s) and, in the slow suite, the local FE panel on cells of 25 mm,
12.5 mm in the crack band (8 s). Each value is checked against the run's own probes and history."""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.driver.runner import run
from tlsph.errors import InputError
from tlsph.io.folder import open_run
from tlsph.paper import lpanel_gather as lg
from tlsph.paper import lpanel_rules as lr

COARSE = {
    "sph": ("lpanel-sph-dp10-h20", {"body.dp": 20.0, "solver.h": 40.0}),
    "fe": ("lpanel-fe-local-h5", {"body.parameters": {"size": 25.0, "quads": True, "band_size": 12.5, "pad": 20.0}}),
}


@pytest.fixture(scope="module", params=[
    "sph", pytest.param("fe", marks=pytest.mark.slow)])
def coarse(request, tmp_path_factory):
    case, over = COARSE[request.param]
    out = tmp_path_factory.mktemp(request.param) / "run"
    run(case, over, out=out, n_threads=1)
    res = open_run(out)
    return request.param, res, lg.record(res)


def test_the_record_reads_the_load_curve_at_its_peak_and_at_1_mm(coarse):
    method, res, r = coarse
    lc = res.probes["load"]
    F, u, t = (np.asarray(lc[k]) for k in ("force", "displacement", "time"))
    assert r["method"] == method and r["run"] == res.summary["case"]
    assert r["peak_force"] == F.max() > 0 and r["u_at_peak"] == u[np.argmax(F)]
    assert r["reached_u_end"] and abs(r["u_end"] - lg.U_END) <= lg.U_TOL
    end = int(np.nonzero(u >= lg.U_END - lg.U_TOL)[0][0])
    h = res.history
    row = int(np.argmin(np.abs(h["time"] - t[end])))
    assert r["energy"] == h["dissipated_damage"][row] > 0
    assert r["numerical"] == h["dissipated_viscosity"][row] + h["stabilisation_work"][row]
    assert r["ke_end"] == h["kinetic"][row] / h["external_work"][row]
    assert lr.quasi_static(r) is (r["ke_peak"] <= 0.02 and r["ke_end"] <= 0.02)
    if method == "sph":
        assert (r["dp"], r["h"], r["h_e"]) == (20.0, 40.0, None)
    else:
        assert r["h"] is None and r["dp"] is None and r["h_e"] == 12.5  # (FE: no spacing, its cells vary)


def test_the_record_takes_the_band_widths_at_the_last_output_time(coarse):
    _, res, r = coarse
    for x in lr.SEGMENTS:
        cols = res.probes[f"band_x{x}"]["columns"]
        for m in lr.WIDTHS:
            assert r[lr.width_key(m, x)] == cols[m][0][-1]


def test_the_crack_path_is_read_left_of_the_corner(coarse):
    _, res, r = coarse
    s, y = r["path"]
    assert s.size >= 3 and np.all(s <= lg.CRACK_X_MAX + 0.5 * lg._spacing(res))
    assert np.all((y > 150.0) & (y < 350.0))  # the crack leaves the corner at y = 250 mm, roughly along it


def test_a_run_without_the_load_curve_is_refused():
    res = run("sph-1d-101", {"output.vtk": False}, write=False)
    with pytest.raises(InputError, match="no probe 'load'"):
        lg.record(res)
