"""``body.elastic_regions`` in SPH (issue 33: the L panel's pad under the load strip, kept elastic as in the FE
cases): the particles inside the regions' cells never damage, the others do; the drive the SPH step then passes
(the local equivalent strain, held at 0 in the regions) is the one the law computes itself, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.body import particles as bp
from tlsph.config import load_config
from tlsph.driver import runner
from tlsph.errors import InputErrors
from tlsph.physics import materials, strains
from tlsph.problem.build import build, material_params


def _lpanel_sph_damage(**body):
    return load_config("lpanel-sph-elastic", {
        "body.parameters": {"size": 20.0, "pad": 30.0}, "body.dp": 10.0, "material.model": "damage-linear",
        "material.eps_i": 2e-7, "material.eps_f": 1e-4, "material.compression_damage": True,
        "output.end_time": 2e-3, "output.times": [2e-3], "output.report_time": 2e-3, "output.vtk": False,
        **{f"body.{k}": v for k, v in body.items()}})  # (u = 5 um at 2 ms)


def test_an_elastic_region_keeps_its_particles_undamaged():
    for regions in ([], ["pad"]):
        res, sim = runner.simulate(_lpanel_sph_damage(elastic_regions=regions))[:2]
        m = sim.model
        pad = bp.region_particles(m.params.body, m.lat, "pad")
        om = sim.state.material["omega"]
        assert res.summary["status"] == "complete" and len(pad) > 3
        assert om.max() > 0.5
        if regions:
            assert np.all(om[pad] == 0.0) and np.all(sim.state.material["kappa"][pad] == 0.0)
            assert np.array_equal(np.flatnonzero(m._held), np.sort(pad))
        else:
            assert om[pad].max() > 0.0 and m._held is None


def test_an_sph_elastic_region_must_be_a_cell_region():
    with pytest.raises(InputErrors) as e:
        build(_lpanel_sph_damage(elastic_regions=["nowhere"]))
    assert e.value.errors[0].key == "body.elastic_regions.0" and "pad" in str(e.value)


@pytest.mark.parametrize("strain", ["rankine", "mazars", "mises"])
def test_the_explicit_local_drive_is_the_laws_own_bit_for_bit(strain):
    rng = np.random.default_rng(3)
    n = 400
    F = np.eye(3) + rng.normal(scale=2e-4, size=(n, 3, 3))
    p = material_params(load_config("lpanel-fe-local-h5", {"material.equivalent_strain": strain,
                                                           "material.mises_k": 10.0}).material)
    states = [materials.point_state(n, tensor=True) for _ in range(2)]
    e_eq = np.zeros(n)
    for step in range(3):  # (kappa carries over: the history too)
        G = F * (1 + step)
        strains.equivalent_strain_field(G, p.law_params, e_eq)
        materials.update_tensor(G.copy(), materials.NO_DRIVE, states[0], p.elastic, p.law_params)
        materials.update_tensor(G.copy(), e_eq, states[1], p.elastic, p.law_params)
    for a, b in zip(states[0], states[1]):
        assert np.array_equal(a, b)
    assert states[0].omega.max() > 0
