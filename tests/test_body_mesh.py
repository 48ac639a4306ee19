"""Mesh files as bodies (tlsph.body.mesh): round trips through .msh (MSH 2.2 and 4.1), .vtu and .xdmf keep points,
cells and every named set; gmsh's own files give the physical groups as cell, facet and node sets (an element in
two groups once); unused nodes are dropped with every set renumbered; and every file read_mesh cannot take is
refused with an InputError naming body.file and saying what is allowed, before anything is written."""

from __future__ import annotations

import importlib.util
import os

import gmsh
import meshio
import numpy as np
import pytest

from tlsph.body import mesh as M
from tlsph.body.body import Body
from tlsph.body.shapes import l_panel, rectangle
from tlsph.errors import InputError, WriteError

FORMATS = [("r.msh", None), ("r22.msh", "gmsh22"), ("r.vtu", None), ("r.vtk", None)]
if importlib.util.find_spec("h5py") is not None:
    FORMATS.append(("r.xdmf", None))


@pytest.fixture(scope="module")
def rect() -> Body:
    """The 40 x 20 mm rectangle at 4 mm with an extra node set (one node) and a cell set of half its cells (one
    that overlaps ``body``: MSH 2.2 writes those cells twice)."""
    b = rectangle(40.0, 20.0, 4.0)
    half = np.flatnonzero(b.centroids()[:, 0] < 20.0)
    node_sets = {**b.node_sets, "pin": np.array([3]), "half": np.unique(b.cells[half])}
    return Body(b.points, 2, b.cell_type, b.cells, node_sets=node_sets,
                cell_sets={**b.cell_sets, "half": half}, facet_sets=b.facet_sets)


def _same(a: Body, b: Body) -> None:
    assert a.dim == b.dim and a.cell_type == b.cell_type
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.cells, b.cells)
    for attr in ("node_sets", "cell_sets", "facet_sets"):
        sa, sb = getattr(a, attr), getattr(b, attr)
        assert sorted(sa) == sorted(sb), attr
        for name in sa:
            np.testing.assert_array_equal(np.asarray(sa[name]), np.asarray(sb[name]), err_msg=f"{attr}[{name}]")


@pytest.mark.parametrize("name,fmt", FORMATS)
def test_round_trip_keeps_points_cells_and_sets(rect, tmp_path, name, fmt):
    path = M.write_mesh(rect, tmp_path / name, file_format=fmt)
    _same(M.read_mesh(path), rect)
    _same(M.read_mesh(path, dim=2), rect)


def test_round_trip_of_the_l_panel_keeps_its_corner_node(tmp_path):
    b = l_panel(50.0)
    for name in ("lp.msh", "lp.vtu"):
        back = M.read_mesh(M.write_mesh(b, tmp_path / name))
        _same(back, b)
        np.testing.assert_array_equal(back.points[back.node_sets["corner"]], [[250.0, 250.0, 0.0]])


def _gmsh_file(path, version: float, binary: bool, extra_group: bool = True) -> None:
    """The L panel's outline written by gmsh itself, with the groups of the shape plus ``lower`` holding the
    clamped edge again (MSH 2.2 then writes those elements twice)."""
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        g = gmsh.model.geo
        xy = [(0, 0), (250, 0), (250, 250), (470, 250), (500, 250), (500, 500), (0, 500)]
        p = [g.addPoint(x, y, 0, 60.0) for x, y in xy]
        lines = [g.addLine(p[i], p[(i + 1) % 7]) for i in range(7)]
        s = g.addPlaneSurface([g.addCurveLoop(lines)])
        g.synchronize()
        gmsh.model.addPhysicalGroup(2, [s], name="body")
        gmsh.model.addPhysicalGroup(1, [lines[0]], name="clamped")
        gmsh.model.addPhysicalGroup(1, [lines[3]], name="load_strip")
        if extra_group:
            gmsh.model.addPhysicalGroup(1, [lines[0], lines[6]], name="lower")
        gmsh.model.addPhysicalGroup(0, [p[2]], name="corner")
        gmsh.model.mesh.generate(2)
        gmsh.option.setNumber("Mesh.MshFileVersion", version)
        gmsh.option.setNumber("Mesh.Binary", int(binary))
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


@pytest.mark.parametrize("version,binary", [(2.2, False), (2.2, True), (4.1, False), (4.1, True)])
def test_gmsh_physical_groups_become_sets(tmp_path, version, binary):
    path = tmp_path / "lp.msh"
    _gmsh_file(path, version, binary)
    b = M.read_mesh(path)
    assert b.dim == 2 and b.cell_type == "triangle"
    assert np.isclose(b.measure(), 3 * 250.0**2, rtol=1e-12)
    assert len(np.unique(np.sort(b.cells, axis=1), axis=0)) == len(b.cells)  # each element once
    assert sorted(b.cell_sets) == ["body"] and len(b.cell_sets["body"]) == len(b.cells)
    assert sorted(b.facet_sets) == ["clamped", "load_strip", "lower"]
    assert sorted(b.node_sets) == ["body", "clamped", "corner", "load_strip", "lower"]
    strip = b.points[b.facet_sets["load_strip"]]
    assert strip.shape[1:] == (2, 3) and np.all(strip[..., 1] == 250.0)
    assert strip[..., 0].min() == 470.0 and strip[..., 0].max() == 500.0
    clamped = b.points[b.facet_sets["clamped"]]
    assert np.all(clamped[..., 1] == 0.0) and clamped[..., 0].min() == 0.0 and clamped[..., 0].max() == 250.0
    lengths = np.linalg.norm(np.diff(b.points[b.facet_sets["lower"]], axis=1)[:, 0], axis=1)
    assert np.isclose(lengths.sum(), 250.0 + 500.0)
    np.testing.assert_array_equal(b.points[b.node_sets["corner"]], [[250.0, 250.0, 0.0]])
    # the node set of an edge group is the nodes of its facets; only mesh nodes remain (gmsh's geometry points
    # are nodes of the mesh too)
    np.testing.assert_array_equal(b.node_sets["clamped"], np.unique(b.facet_sets["clamped"]))
    assert len(np.unique(b.cells)) == b.n


def test_a_3d_gmsh_mesh_has_triangle_facets(tmp_path):
    path = tmp_path / "box.msh"
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.addBox(0, 0, 0, 10, 4, 2)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 2.0)
        gmsh.model.addPhysicalGroup(3, [1], name="solid")
        faces = gmsh.model.getEntities(2)
        x0 = [t for d, t in faces if np.isclose(gmsh.model.occ.getCenterOfMass(d, t)[0], 0.0)]
        gmsh.model.addPhysicalGroup(2, x0, name="x0")
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    b = M.read_mesh(path)
    assert b.dim == 3 and b.cell_type == "tetra"
    assert np.isclose(b.measure(), 80.0)
    f = b.facet_sets["x0"]
    assert f.shape[1] == 3 and np.all(b.points[f][..., 0] == 0.0)
    assert sorted(b.cell_sets) == ["solid"] and sorted(b.node_sets) == ["solid", "x0"]
    with pytest.raises(InputError, match="off the plane of a 2D body"):
        M.read_mesh(path, dim=2)


def test_unused_nodes_are_dropped_and_sets_renumbered(tmp_path):
    """A stray node (index 1) before the used ones: the cells, a point set and a cell set follow the renumbering;
    a point-set entry that is not a node of the body is left out."""
    pts = np.array([[0, 0, 0], [9, 9, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    cells = [("quad", np.array([[0, 2, 3, 4]])), ("line", np.array([[0, 2], [1, 2]]))]
    mesh = meshio.Mesh(pts, cells, point_data={"set:p": np.array([0, 1, 0, 1, 0])},
                       cell_data={"set:bottom": [np.array([0]), np.array([1, 1])]})
    path = tmp_path / "q.vtu"
    mesh.write(path)
    b = M.read_mesh(path)
    np.testing.assert_array_equal(b.points, pts[[0, 2, 3, 4]])
    np.testing.assert_array_equal(b.cells, [[0, 1, 2, 3]])
    np.testing.assert_array_equal(b.node_sets["p"], [2])
    np.testing.assert_array_equal(b.facet_sets["bottom"], [[0, 1]])  # the facet to the stray node is dropped
    assert b.measure() == 1.0


def test_abaqus_sets_by_dimension(tmp_path):
    """Another format's cell and point sets: an element set of the body's cells is a cell set, one of boundary
    lines a facet set, a node set a node set."""
    pts = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    mesh = meshio.Mesh(pts, [("triangle", np.array([[0, 1, 2], [0, 2, 3]])), ("line", np.array([[0, 1]]))],
                       cell_sets={"upper": [np.array([1]), np.array([], int)],
                                  "base": [np.array([], int), np.array([0])]},
                       point_sets={"tip": np.array([2])})
    path = tmp_path / "t.inp"
    mesh.write(path)
    b = M.read_mesh(path)
    assert b.dim == 2 and b.points.shape == (4, 3)
    np.testing.assert_array_equal(b.cell_sets["upper"], [1])
    np.testing.assert_array_equal(b.facet_sets["base"], [[0, 1]])
    np.testing.assert_array_equal(b.node_sets["tip"], [2])
    np.testing.assert_array_equal(b.node_sets["upper"], [0, 2, 3])


# -- refusals ------------------------------------------------------------------------------------------------------

def _refused(path, match: str, **kw) -> InputError:
    with pytest.raises(InputError, match=match) as info:
        M.read_mesh(path, **kw)
    assert info.value.key == kw.get("key", "body.file") and info.value.value == str(path)
    return info.value


def test_missing_file(tmp_path):
    _refused(tmp_path / "none.msh", "no such file; give the path of a mesh file")


def test_folder_fifo_and_device(tmp_path):
    (tmp_path / "d.msh").mkdir()
    _refused(tmp_path / "d.msh", "is a folder; give a regular file")
    os.mkfifo(tmp_path / "f.msh")
    _refused(tmp_path / "f.msh", "is a FIFO; give a regular file")  # refused, not waited on
    (tmp_path / "z.msh").symlink_to("/dev/zero")
    _refused(tmp_path / "z.msh", "is a device; give a regular file")


@pytest.mark.skipif(importlib.util.find_spec("h5py") is None, reason="meshio's XDMF needs h5py")
def test_the_data_file_of_an_xdmf_file_is_checked_too(rect, tmp_path):
    path = M.write_mesh(rect, tmp_path / "r.xdmf")
    h5 = tmp_path / "r.h5"
    assert h5.exists()
    h5.unlink()
    os.mkfifo(h5)
    e = _refused(path, "refers to .*r.h5, which is a FIFO; give a regular file")  # refused, not waited on
    assert e.key == "body.file"
    h5.unlink()
    h5.symlink_to("/dev/zero")
    _refused(path, "refers to .*r.h5, which is a device")
    h5.unlink()
    _refused(path, r"refers to .*r.h5, which cannot be read \(No such file")


def test_the_twin_of_a_tetgen_file_is_checked_too(tmp_path):
    (tmp_path / "t.node").write_text("4 3 0 0\n")
    os.mkfifo(tmp_path / "t.ele")
    _refused(tmp_path / "t.node", "refers to .*t.ele, which is a FIFO")


def test_oversize(rect, tmp_path, monkeypatch):
    path = M.write_mesh(rect, tmp_path / "r.msh")
    monkeypatch.setattr(M, "MESH_LIMIT", 1000)
    _refused(path, r"bytes, more than .*\(1000 bytes\)")


@pytest.mark.parametrize("name,text", [("g.msh", "$MeshFormat\ngarbage\n"), ("g.vtu", "<VTKFile garbage"),
                                       ("g.xdmf", "nope"), ("g.inp", "*Node\n1, a, b\n"),
                                       ("g.vtk", "\x00\x01binary junk")])
def test_garbage_with_a_known_extension(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    e = _refused(tmp_path / name, "cannot be read as a mesh")
    assert "give a mesh file meshio reads" in e.allowed


@pytest.mark.parametrize("name", ["m.xyz", "noext"])
def test_unknown_extension(tmp_path, name):
    (tmp_path / name).write_text("x")
    e = _refused(tmp_path / name, "has an extension meshio does not read")
    assert ".msh" in e.allowed and ".vtu" in e.allowed and ".xdmf" in e.allowed


def test_no_cells_of_the_dimension(rect, tmp_path):
    path = M.write_mesh(rect, tmp_path / "r.vtu")
    _refused(path, r"has no cells of a 3D body \(its cells: line, triangle\); give a mesh with tetra or "
                   r"hexahedron cells", dim=3)
    pts = np.array([[0, 0, 0], [1, 0, 0]], float)
    meshio.Mesh(pts, [("vertex", np.array([[0], [1]]))]).write(tmp_path / "v.vtu")
    _refused(tmp_path / "v.vtu", "has no cells")
    with pytest.raises(InputError, match="1, 2 or 3"):
        M.read_mesh(path, dim=4)


def test_mixed_cell_types_and_higher_order(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]], float)
    meshio.Mesh(pts, [("triangle", np.array([[0, 1, 2]])), ("quad", np.array([[1, 4, 5, 2]]))]).write(
        tmp_path / "mixed.vtu")
    _refused(tmp_path / "mixed.vtu", r"mixes quad and triangle cells; a 2D body has one cell type \(triangle or "
                                     r"quad\)")
    meshio.Mesh(pts, [("triangle6", np.array([[0, 1, 2, 3, 4, 5]]))]).write(tmp_path / "t6.vtu")
    _refused(tmp_path / "t6.vtu", r"has triangle6 cells; a 2D body has linear cells")


def test_points_off_the_plane(tmp_path):
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.5]], float)
    meshio.Mesh(pts, [("triangle", np.array([[0, 1, 2]]))]).write(tmp_path / "lifted.vtu")
    _refused(tmp_path / "lifted.vtu", r"off the plane of a 2D body .* lies in the x-y plane \(z = 0\)")


def test_the_key_is_the_callers(tmp_path):
    _refused(tmp_path / "none.vtu", "no such file", key="bodies.left.file")


def test_nothing_is_written_by_a_refusal(tmp_path):
    (tmp_path / "g.msh").write_text("garbage")
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(InputError):
        M.read_mesh(tmp_path / "g.msh")
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_write_refuses_a_particle_set_and_msh41(rect, tmp_path):
    b = Body(np.zeros((2, 3)), 1, volumes=np.ones(2))
    with pytest.raises(ValueError, match="particle set"):
        M.write_mesh(b, tmp_path / "p.vtu")
    with pytest.raises(ValueError, match="MSH 4.1"):
        M.write_mesh(rect, tmp_path / "r.msh", file_format="gmsh")
    assert not (tmp_path / "r.msh").exists()


def test_write_error_names_the_file(rect, tmp_path):
    with pytest.raises(WriteError, match="r.vtu"):
        M.write_mesh(rect, tmp_path / "no" / "such" / "r.vtu")
