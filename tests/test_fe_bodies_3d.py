"""Explicit FE of a 3D body (tlsph.fe.bodies with tet4 and hex8, issue 34): a box meshed by gmsh in hexahedra
(structured) and tetrahedra, pulled quasi-statically through the runner; hex8's hourglass work booked; nonlocal
damage on a hex mesh with its Y d(omega) check; mesh.vtkhdf of 3D cells read back; `tlsph view`'s cut."""

from __future__ import annotations

import gmsh
import meshio
import numpy as np
import pytest

from tlsph.config import make_config
from tlsph.driver import runner
from tlsph.errors import InputErrors
from tlsph.io.frames import MeshFrames
from tlsph.viz.bodies import mid_plane, section

E, NU, RHO = 70800.0, 0.125, 1.55e-9
LX, LY, LZ = 20.0, 6.0, 6.0  # [mm]
U, RAMP = 0.01, 6e-5  # [mm], [s]: about 18 transits of the 20 mm


def _box(path, hexes: bool, size: float = 1.0) -> str:
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.addBox(0, 0, 0, LX, LY, LZ)
        gmsh.model.occ.synchronize()
        if hexes:
            for d, t in gmsh.model.getEntities(1):
                b = gmsh.model.getBoundingBox(d, t)
                gmsh.model.mesh.setTransfiniteCurve(t, int(round(max(b[3] - b[0], b[4] - b[1], b[5] - b[2]) / size))
                                                    + 1)
            for d, t in gmsh.model.getEntities(2):
                gmsh.model.mesh.setTransfiniteSurface(t)
                gmsh.model.mesh.setRecombine(2, t)
            gmsh.model.mesh.setTransfiniteVolume(1)
        else:
            gmsh.option.setNumber("Mesh.MeshSizeMax", 1.5 * size)
        gmsh.model.addPhysicalGroup(3, [1], name="solid")
        for name, axis, x in (("x0", 0, 0.0), ("x1", 0, LX), ("y0", 1, 0.0), ("z0", 2, 0.0)):
            faces = [t for d, t in gmsh.model.getEntities(2)
                     if np.isclose(gmsh.model.occ.getCenterOfMass(d, t)[axis], x)]
            gmsh.model.addPhysicalGroup(2, faces, name=name)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    return str(path)


@pytest.fixture(scope="module")
def meshes(tmp_path_factory):
    d = tmp_path_factory.mktemp("box3d")
    return {"hex8": _box(d / "hex.msh", True), "tet4": _box(d / "tet.msh", False)}


def _cfg(file, bcs=None, material=None, solver=None, end=RAMP, probes=None):
    bcs = bcs if bcs is not None else [{"region": "x0", "components": ["x"], "fixed": True},
                                       {"region": "y0", "components": ["y"], "fixed": True},
                                       {"region": "z0", "components": ["z"], "fixed": True},
                                       {"region": "x1", "components": ["x"], "displacement": U, "duration": RAMP}]
    return make_config({
        "case": "box-fe", "body": {"kind": "mesh", "file": file, "dimension": 3},
        "material": {"model": "elastic", "young": E, "poisson": NU, "density": RHO, **(material or {})},
        "solver": {"method": "fe", **(solver or {})}, "bc": bcs,
        "probe": probes or [{"name": "F", "kind": "reaction", "region": "x1"},
                            {"name": "F0", "kind": "reaction", "region": "x0"},
                            {"name": "u", "kind": "displacement", "region": "x1"}],
        "output": {"times": [end], "report_time": end, "end_time": end, "history_stride": 10}})


@pytest.mark.parametrize("element", ["hex8", "tet4"])
def test_a_box_pulled_quasi_statically_has_the_uniaxial_stress_stiffness(meshes, element, tmp_path):
    """x held on x = 0, y on y = 0 and z on z = 0 (symmetry planes: the lateral faces free), x = 20 mm pulled:
    uniaxial stress, F/u = E A / L exactly for a linear field (both elements pass the patch test); the
    reactions balance, the balance closes, the kinetic energy is small; mesh.vtkhdf holds the 3D cells."""
    res = runner.run(_cfg(meshes[element]), out=tmp_path / "run")
    assert res.summary["status"] == "complete" and res.summary["method"] == "fe"
    F = res.probes["F"]["value"][-1, 0]
    assert res.probes["u"]["value"][-1, 0] == pytest.approx(U, rel=1e-12)
    assert F / U == pytest.approx(E * LY * LZ / LX, rel=2e-3)
    assert res.probes["F0"]["value"][-1, 0] == pytest.approx(-F, rel=0.02)
    assert res.summary["energy_error"] < 1e-6
    assert res.history["kinetic"][-1] < 1e-3 * res.history["external_work"][-1]
    frames = MeshFrames(tmp_path / "run" / "mesh.vtkhdf")
    assert frames.cell_type == {"hex8": "hexahedron", "tet4": "tetra"}[element]
    assert frames.cells.shape[1] == {"hex8": 8, "tet4": 4}[element]
    last = frames[-1][1]
    # uniaxial stress: sigma_xx = E U / L in every cell, the lateral stresses vanish
    np.testing.assert_allclose(last["sigma"][:, 0, 0], E * U / LX, rtol=5e-3)
    assert np.max(np.abs(last["sigma"][:, 1, 1])) < 5e-3 * E * U / LX


def test_hex8_hourglass_is_held_and_booked_in_bending(meshes):
    """A cantilever of hexahedra (x = 0 clamped, the x = 20 mm face pushed in y): bending excites hex8's hourglass
    modes; alpha = 0 books no stabilisation work and gives the softer beam; alpha = 0.1 books positive work."""
    bend = [{"region": "x0", "components": ["x", "y", "z"], "fixed": True},
            {"region": "x1", "components": ["y"], "displacement": U, "duration": RAMP}]
    F, W = {}, {}
    for alpha in (0.0, 0.1):
        res = runner.simulate(_cfg(meshes["hex8"], bcs=bend, solver={"hourglass": alpha}))[0]
        assert res.summary["status"] == "complete"
        F[alpha] = res.probes["F"]["value"][-1, 1]
        W[alpha] = res.history["stabilisation_work"][-1]
    assert W[0.0] == 0.0 and W[0.1] > 0
    assert 0 < F[0.0] < F[0.1]


def test_thread_counts_give_identical_bits_in_3d(meshes):
    a = runner.simulate(_cfg(meshes["hex8"]))[0]
    with runner.threads(1):
        b = runner.simulate(_cfg(meshes["hex8"]))[0]
    for k in ("external_work", "elastic", "kinetic"):
        np.testing.assert_array_equal(a.history[k], b.history[k])


@pytest.mark.parametrize("element", ["hex8", pytest.param("tet4", marks=pytest.mark.slow)])
def test_nonlocal_damage_on_a_3d_mesh(meshes, element):
    """Nonlocal damage-linear at l = 2 mm (isotropic, compression damage on) pulled past the peak: the run
    completes with its balance closed and the Y d(omega) integral checks the ledger's booking to 1e-3."""
    end = 3 * RAMP
    cfg = _cfg(meshes[element], material={"model": "damage-linear", "eps_i": 1e-4, "eps_f": 2e-3,
                                          "nonlocal_length": 2.0, "compression_damage": True},
               solver={"regularisation": "nonlocal"}, end=end,
               bcs=[{"region": "x0", "components": ["x"], "fixed": True},
                    {"region": "y0", "components": ["y"], "fixed": True},
                    {"region": "z0", "components": ["z"], "fixed": True},
                    {"region": "x1", "components": ["x"], "displacement": 0.03, "duration": end}])
    res = runner.simulate(cfg)[0]
    assert res.summary["status"] == "complete" and res.summary["energy_error"] < 1e-3
    D = res.history["dissipated_damage"][-1]
    assert D > 0.5 * res.history["external_work"][-1]
    assert res.history["dissipated_damage_Y"][-1] == pytest.approx(D, rel=1e-3)


def test_the_cut_of_a_hex_mesh_is_its_middle_layer(meshes):
    """`tlsph view`'s section of a structured hex mesh: the plane through the middle layer's centroids cuts one
    quad per cell of that layer, of the cells' x-y size, covering the box's x-y extent; a node field interpolated
    at the cut is exact for a linear field."""
    m = meshio.read(meshes["hex8"])
    X = m.points
    cells = m.cells_dict["hexahedron"]
    z = mid_plane(X, cells)
    assert z == pytest.approx(2.5) or z == pytest.approx(3.5)
    polys, which, weights = section(X, cells, "hexahedron", z)
    assert len(polys) == 20 * 6 and all(len(p) == 4 for p in polys)
    area = sum(0.5 * abs(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1)))
               for p in polys)
    assert area == pytest.approx(LX * LY, rel=1e-12)
    f = 2.0 * X[:, 0] - X[:, 1] + 3.0 * X[:, 2]
    for p, e, w in zip(polys, which, weights):
        np.testing.assert_allclose(w @ f[cells[e]], 2.0 * p[:, 0] - p[:, 1] + 3.0 * z, atol=1e-12)


def test_2d_only_keys_are_refused_in_3d(meshes):
    """The visibility criterion and the band_width probe are built for 2D bodies: a 3D body refuses them when the
    config is read, naming the key."""
    with pytest.raises(InputErrors) as e:
        _cfg(meshes["tet4"], material={"model": "damage-linear", "eps_i": 1e-4, "eps_f": 2e-3,
                                       "nonlocal_length": 2.0, "nonlocal_visibility": True},
             solver={"regularisation": "nonlocal"})
    assert [x.key for x in e.value.errors] == ["material.nonlocal_visibility"] and "3D" in str(e.value)
    with pytest.raises(InputErrors) as e:
        _cfg(meshes["hex8"], probes=[{"name": "b", "kind": "band_width", "start": [0.0, 3.0, 3.0],
                                      "end": [20.0, 3.0, 3.0]}])
    assert [x.key for x in e.value.errors] == ["probe.0.kind"]
