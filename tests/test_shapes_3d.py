"""The 3D shape ``box`` (tlsph.body.shapes.box): structured hexahedra and tetrahedra of exactly the requested
divisions, every cell right-handed in VTK order, volume L W H, the six named faces covering the boundary once each
and lying where their names say; the paper's 3D bar as a box (its cells' centres are sph-3d-201's particles); a
config with ``shape = "box"`` loads and builds into a 3D body for FE and SPH; bad parameters are refused naming
``body.<parameter>``."""

from __future__ import annotations

import math

import gmsh
import numpy as np
import pytest
from scipy.spatial import cKDTree

from tlsph.body import particles as bp
from tlsph.body import shapes as S
from tlsph.body.body import Body
from tlsph.body.geometry import FREE, bar_lattice
from tlsph.config import make_config
from tlsph.errors import InputError
from tlsph.problem.build import build

FACES = {"left": (0, 0), "right": (0, 1), "bottom": (1, 0), "top": (1, 1), "back": (2, 0), "front": (2, 1)}

# the faces of a cell in VTK node order (as node index tuples of the cell)
_CELL_FACES = {"hexahedron": [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)],
               "tetra": [(0, 2, 1), (0, 1, 3), (1, 2, 3), (0, 3, 2)]}


def _volumes(b: Body) -> np.ndarray:
    """Each cell's volume by the FE element's operators (which refuse an inverted or folded cell)."""
    from tlsph.fe.elements import Hex8, Tet4

    element = Hex8 if b.cell_type == "hexahedron" else Tet4
    return element.operators(b.points, b.cells, "test", "box").w.sum(axis=1)


def _boundary_faces(b: Body) -> set[tuple[int, ...]]:
    """The faces of exactly one cell, as sorted node tuples."""
    f = np.sort(np.vstack([b.cells[:, list(face)] for face in _CELL_FACES[b.cell_type]]), axis=1)
    uniq, count = np.unique(f, axis=0, return_counts=True)
    return {tuple(r) for r in uniq[count == 1]}


def _area(b: Body, name: str) -> float:
    f = np.asarray(b.facet_sets[name])
    tris = [f[:, [0, 1, 2]]] + ([f[:, [0, 2, 3]]] if f.shape[1] == 4 else [])
    P = b.points
    return float(sum(0.5 * np.linalg.norm(np.cross(P[t[:, 1]] - P[t[:, 0]], P[t[:, 2]] - P[t[:, 0]]), axis=1).sum()
                     for t in tris))


def _check_box(b: Body, lo, hi, cell_type: str, n_cells: int | None = None) -> None:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    L, W, H = hi - lo
    assert b.dim == 3 and b.cell_type == cell_type
    if n_cells is not None:
        assert len(b.cells) == n_cells
    np.testing.assert_allclose(b.bounds()[0], lo, atol=1e-12 * L)
    np.testing.assert_allclose(b.bounds()[1], hi, atol=1e-12 * L)
    V = _volumes(b)
    assert np.all(V > 0)
    assert V.sum() == pytest.approx(L * W * H, rel=1e-12)
    assert b.measure() == pytest.approx(L * W * H, rel=1e-12)
    # the six faces: each facet on its plane, every boundary face of the mesh named exactly once
    assert sorted(b.facet_sets) == sorted(FACES)
    assert list(b.cell_sets) == ["body"] and len(b.cell_sets["body"]) == len(b.cells)
    k = 4 if cell_type == "hexahedron" else 3
    named = []
    for name, (axis, end) in FACES.items():
        f = np.asarray(b.facet_sets[name])
        assert f.shape[1] == k
        plane = (lo, hi)[end][axis]
        np.testing.assert_allclose(b.points[f][..., axis], plane, rtol=0, atol=1e-12 * L)
        np.testing.assert_array_equal(b.node_sets[name], np.unique(f))
        named += [tuple(r) for r in np.sort(f, axis=1)]
    assert len(named) == len(set(named))
    assert set(named) == _boundary_faces(b)
    areas = {name: _area(b, name) for name in FACES}
    assert areas["left"] == pytest.approx(W * H, rel=1e-12) and areas["right"] == pytest.approx(W * H, rel=1e-12)
    assert areas["bottom"] == pytest.approx(L * H, rel=1e-12) and areas["top"] == pytest.approx(L * H, rel=1e-12)
    assert areas["back"] == pytest.approx(L * W, rel=1e-12) and areas["front"] == pytest.approx(L * W, rel=1e-12)
    assert sum(areas.values()) == pytest.approx(2 * (L * W + L * H + W * H), rel=1e-12)


def test_hex_box_is_the_structured_grid_of_the_given_divisions():
    b = S.box(12.0, 5.0, 4.0, size=1.0, hexes=True, nx=6, nz=3)  # ny from the size: 5
    _check_box(b, (0, 0, 0), (12, 5, 4), "hexahedron", 6 * 5 * 3)
    # a regular grid: every cell 2 x 1 x 4/3 mm, its centroids the grid's cell centres
    np.testing.assert_allclose(_volumes(b), 2.0 * 1.0 * 4.0 / 3.0, rtol=1e-9)  # (gmsh's nodes: to 1e-11)
    c = b.centroids()
    for axis, (e, k) in enumerate(zip((12.0, 5.0, 4.0), (6, 5, 3))):
        np.testing.assert_allclose(np.unique(np.round(c[:, axis], 9)), (np.arange(k) + 0.5) * e / k, atol=1e-9)
    assert b.n == 7 * 6 * 4
    assert len(b.facet_sets["left"]) == 5 * 3 and len(b.facet_sets["top"]) == 6 * 3


def test_hex_box_centred():
    b = S.box(20.0, 4.0, 6.0, 2.0, hexes=True, centred=True)
    _check_box(b, (-10, -2, -3), (10, 2, 3), "hexahedron", 10 * 2 * 3)


@pytest.mark.parametrize("structured", [True, False])
def test_tet_box(structured):
    b = S.box(10.0, 6.0, 4.0, 2.0, structured=structured)
    _check_box(b, (0, 0, 0), (10, 6, 4), "tetra", 6 * 5 * 3 * 2 if structured else None)
    if not structured:  # gmsh's Delaunay mesh: 4.5-4.8 tets per size^3 ten cells across, below the check's 6
        b = S.box(12.0, 12.0, 12.0, 1.0, structured=False)
        _check_box(b, (0, 0, 0), (12, 12, 12), "tetra")
        assert 4 * 12**3 < len(b.cells) < S.BOX_TETS_PER_CUBE * 12**3
        # every box edge in its equal segments (the surface meshes meet the edges at the grid's nodes)
        edge = b.points[(b.points[:, 1] == 0) & (b.points[:, 2] == 0), 0]
        np.testing.assert_allclose(np.sort(edge), np.arange(13.0), atol=1e-9)


def test_the_paper_bar_as_a_box_has_the_sph_particles_as_its_cell_centres():
    """sph-3d-201: n_x = 201 particles at dp = 200/201 mm on [-100, 100], n_t = 11 across a square section of side
    n_t dp = 2200/201 mm, centred on the axis (tlsph.body.geometry.bar_lattice). The box of that extent, centred,
    201 x 11 x 11 hexahedra: the cells' centroids are the free particles; the lattice of spacing dp clipped to the box
    is the same set. (200 x 10 x 10 cells of 1 mm, a 10 mm section, is another bar.)"""
    lat = bar_lattice(200.0, 201, dim=3, n_t=11)
    a = 11 * 200.0 / 201
    assert lat.dp == pytest.approx(200.0 / 201) and 2 * lat.half_width == pytest.approx(a)
    free = lat.X[lat.kind == FREE]
    b = S.box(200.0, a, a, hexes=True, nx=201, ny=11, nz=11, centred=True)
    assert len(b.cells) == len(free) == 201 * 11 * 11
    np.testing.assert_allclose(b.bounds()[0], [-100.0, -a / 2, -a / 2], rtol=0, atol=1e-9)
    d, nearest = cKDTree(free).query(b.centroids())
    assert d.max() < 1e-8 and len(np.unique(nearest)) == len(free)
    np.testing.assert_allclose(_volumes(b), lat.dp ** 3, rtol=1e-8)
    parts = bp.lattice_particles(b, lat.dp)
    d, nearest = cKDTree(free).query(parts.X)
    assert parts.n == len(free) and d.max() < 1e-9 and len(np.unique(nearest)) == len(free)
    # the same divisions from the size alone (round(extent / size))
    assert S.box_divisions((200.0, a, a), lat.dp, (None, None, None)) == (201, 11, 11)
    assert S.box_divisions((200.0, 10.0, 10.0), 1.0, (None, None, None)) == (200, 10, 10)


def _config(method: str, parameters: dict, **body):
    d = {"case": "box", "body": {"kind": "shape", "shape": "box", "parameters": parameters, **body},
         "material": {"model": "elastic"}, "solver": {"method": method},
         "bc": [{"region": "left", "components": ["x", "y", "z"], "fixed": True},
                {"region": "right", "components": ["x"], "displacement": 0.01, "duration": 1e-5}],
         "probe": [{"name": "F", "kind": "reaction", "region": "right"}],
         "output": {"times": [1e-5], "report_time": 1e-5, "end_time": 1e-5, "vtk": False}}
    if method == "sph":
        d["solver"]["lambda"] = 1.3
    return make_config(d)


@pytest.mark.parametrize("hexes", [True, False])
def test_a_box_config_builds_a_3d_fe_body(hexes):
    params = {"length": 20, "width": 4, "height": 4, "size": 1.0, "nx": 10, "hexes": hexes, "centred": True}
    cfg = _config("fe", params)
    assert cfg.body.parameters["nx"] == 10  # (a float in the config's table: a whole one is a count)
    p = build(cfg)
    body = p.body.body
    assert body.dim == 3 and body.cell_type == ("hexahedron" if hexes else "tetra")
    assert len(body.cells) == 10 * 4 * 4 * (1 if hexes else 6)
    assert set(FACES) <= set(body.regions)
    assert p.derived.n_particles == body.n == 11 * 5 * 5  # FE's "particles" are the mesh's nodes


def test_a_box_config_builds_an_sph_body_with_face_layers():
    cfg = _config("sph", {"length": 20, "width": 4, "height": 4, "size": 1.0, "hexes": True}, dp=1.0)
    p = build(cfg)
    body = p.body.body
    assert body.dim == 3 and body.cell_type == "hexahedron"
    parts = bp.lattice_particles(body, 1.0)
    assert parts.n == 20 * 4 * 4
    depth = 2.0 * 1.3
    X = bp.layer_particles(body, parts, "right", depth)
    assert len(X) == math.ceil(depth) * 4 * 4  # the face's footprint only, rows of the continued lattice
    assert np.all(X[:, 0] > 20.0)
    assert len(bp.inside_layer(body, parts, "left", depth)) == math.ceil(depth) * 4 * 4
    assert p.derived.n_free == 20 * 4 * 4 and p.derived.n_driven >= 2 * len(X)


def test_a_box_config_with_a_bad_parameter_names_it():
    with pytest.raises(InputError) as e:
        build(_config("fe", {"length": 20, "width": 4, "height": 4, "size": 1.0, "ny": 2.5}))
    assert e.value.key == "body.parameters.ny" and e.value.value == 2.5
    with pytest.raises(InputError) as e:
        build(_config("fe", {"length": 20, "width": 4, "height": 4, "depth": 1.0}))
    assert e.value.key == "body.parameters.depth"


@pytest.mark.parametrize("params, key, words", [
    ({"length": 0, "width": 1, "height": 1, "size": 1}, "body.length", "positive length"),
    ({"length": 1, "width": -1, "height": 1, "size": 1}, "body.width", "positive length"),
    ({"length": 1, "width": 1, "height": math.inf, "size": 1}, "body.height", "positive length"),
    ({"length": 1, "width": 1, "height": 1, "size": 0}, "body.size", "positive length"),
    ({"length": 1, "width": 1, "height": 1, "nx": 2, "ny": 2}, "body.size", "is missing"),
    ({"length": 1, "width": 1, "height": 1, "size": 1, "nx": 0}, "body.nx", "whole number"),
    ({"length": 1, "width": 1, "height": 1, "size": 1, "ny": 2.5}, "body.ny", "whole number"),
    ({"length": 1, "width": 1, "height": 1, "size": 1, "nz": True}, "body.nz", "whole number"),
    ({"length": 1, "width": 1, "height": 1, "size": 1, "nz": "4"}, "body.nz", "whole number"),
    ({"length": 1, "width": 1, "height": 1, "size": 1, "hexes": 1}, "body.hexes", "true or false"),
    ({"length": 1, "width": 1, "height": 1, "size": 1, "centred": "yes"}, "body.centred", "true or false"),
    ({"length": 1, "width": 1, "height": 1, "size": 1, "hexes": True, "structured": False}, "body.structured",
     "hexahedra are the structured grid's"),
    ({"length": 1000, "width": 1000, "height": 1000, "size": 5, "hexes": True}, "body.size", "at least 7.969 mm"),
    ({"length": 1000, "width": 1000, "height": 1000, "size": 10}, "body.size", "at least 14.423 mm"),
    ({"length": 1000, "width": 10, "height": 10, "size": 1, "nx": 300000, "hexes": True}, "body.size",
     "at least 4.003 mm"),
    ({"length": 1, "width": 1, "height": 1, "nx": 300, "ny": 100, "nz": 100, "hexes": True}, "body.nx",
     "fewer divisions"),
    ({"length": 10, "width": 10, "height": 10, "size": 1, "nx": 1000, "structured": False}, "body.nx",
     "fewer divisions"),
    ({"length": 100, "width": 100, "height": 100, "size": 0.5, "structured": False}, "body.size", "at least"),
])
def test_bad_box_parameters_are_refused_naming_the_key(params, key, words):
    with pytest.raises(InputError) as e:
        S.build_shape("box", params)
    assert e.value.key == key
    assert words in e.value.allowed
    if "at least" in words and words != "at least" and params.get("structured", True):
        # the advised size fits: its grid, rounded as box_divisions rounds, is within the limit
        h = float(words.split()[-2])
        counts = tuple(None if params.get(f"n{a}") is None else int(params[f"n{a}"]) for a in "xyz")
        n = S.box_divisions((params["length"], params["width"], params["height"]), h, counts)
        per = 1 if params.get("hexes") else S.BOX_TETS_PER_CUBE
        assert per * n[0] * n[1] * n[2] <= S.SHAPE_CELL_LIMIT


def test_box_is_a_registered_3d_shape():
    assert S.SHAPES["box"] is S.box
    assert S.shape_parameters("box") == (["length", "width", "height"],
                                         ["size", "hexes", "structured", "nx", "ny", "nz", "centred"])
    assert S.BOX_FACES == FACES
    b = S.build_shape("box", {"length": 2, "width": 2, "height": 2, "nx": 1, "ny": 1, "nz": 1, "hexes": True})
    _check_box(b, (0, 0, 0), (2, 2, 2), "hexahedron", 1)


def test_box_leaves_a_callers_gmsh_session_as_it_was():
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("mine")
        gmsh.option.setNumber("Mesh.Algorithm3D", 10)
        gmsh.option.setNumber("Mesh.Algorithm", 5)
        b = S.box(4.0, 2.0, 2.0, 1.0, structured=False)
        assert b.cell_type == "tetra"
        assert gmsh.model.getCurrent() == "mine"
        assert gmsh.option.getNumber("Mesh.Algorithm3D") == 10
        assert gmsh.option.getNumber("Mesh.Algorithm") == 5
    finally:
        gmsh.finalize()


def test_signed_volumes_see_a_mirrored_cell():
    """The orientation guard of box: a right-handed unit cube and tetrahedron in VTK order are positive, their
    mirror orders (the box swaps them back) negative."""
    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    hexes = np.array([[0, 1, 2, 3, 4, 5, 6, 7], [4, 5, 6, 7, 0, 1, 2, 3]])
    np.testing.assert_allclose(S._signed_volumes(P, hexes, "hexahedron"), [1.0, -1.0], rtol=1e-14)
    tets = np.array([[0, 1, 3, 4], [0, 3, 1, 4]])
    np.testing.assert_allclose(S._signed_volumes(P, tets, "tetra"), [1 / 6, -1 / 6], rtol=1e-14)
