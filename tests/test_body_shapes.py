"""gmsh shapes (tlsph.body.shapes): each shape's area is its analytic area (exactly for straight outlines, up to the
chord error for the hole), its named edges cover the mesh's boundary once each and lie where their names say, the
refinements make the cells small where asked, ``contains`` sees the hole, and build_shape refuses every parameter
it cannot take with an InputError naming body.<parameter>."""

from __future__ import annotations

import math
import threading

import gmsh
import numpy as np
import pytest

from tlsph.body import shapes as S
from tlsph.body.body import Body, Plane
from tlsph.errors import InputError


def _boundary_edges(b: Body) -> set[tuple[int, int]]:
    """The edges of exactly one cell, as sorted node pairs."""
    k = b.cells.shape[1]
    e = np.sort(np.vstack([b.cells[:, [i, (i + 1) % k]] for i in range(k)]), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    return {tuple(r) for r in uniq[count == 1]}


def _edges_named_once(b: Body) -> None:
    """Every boundary edge is in exactly one facet set, and every facet is a boundary edge."""
    named = [tuple(r) for f in b.facet_sets.values() for r in np.sort(f, axis=1)]
    assert len(named) == len(set(named))
    assert set(named) == _boundary_edges(b)


def _length(b: Body, name: str) -> float:
    f = b.points[b.facet_sets[name]]
    return float(np.linalg.norm(f[:, 1] - f[:, 0], axis=1).sum())


def _edge_lengths(b: Body) -> tuple[np.ndarray, np.ndarray]:
    """(length, midpoint) of every cell edge."""
    k = b.cells.shape[1]
    e = np.vstack([b.cells[:, [i, (i + 1) % k]] for i in range(k)])
    a, c = b.points[e[:, 0]], b.points[e[:, 1]]
    return np.linalg.norm(c - a, axis=1), (a + c) / 2


@pytest.mark.parametrize("quads", [False, True])
def test_rectangle(quads):
    b = S.rectangle(40.0, 20.0, 4.0, quads=quads)
    assert b.dim == 2 and b.cell_type == ("quad" if quads else "triangle")
    assert math.isclose(b.measure(), 800.0, rel_tol=1e-12)
    assert np.all(b.cell_volumes() > 0)
    _edges_named_once(b)
    assert sorted(b.facet_sets) == ["bottom", "left", "right", "top"] and list(b.cell_sets) == ["body"]
    P = b.points
    assert np.all(P[b.facet_sets["bottom"]][..., 1] == 0) and np.all(P[b.facet_sets["top"]][..., 1] == 20)
    assert np.all(P[b.facet_sets["left"]][..., 0] == 0) and np.all(P[b.facet_sets["right"]][..., 0] == 40)
    assert math.isclose(_length(b, "bottom"), 40.0) and math.isclose(_length(b, "left"), 20.0)
    np.testing.assert_array_equal(b.node_sets["left"], np.unique(b.facet_sets["left"]))
    lengths, _ = _edge_lengths(b)
    assert 0.5 * 4.0 < np.median(lengths) < 1.25 * 4.0  # the target edge length (quads: about the same)


@pytest.mark.parametrize("notches", [1, 2])
def test_notched_rectangle(notches):
    w, h, nd, nw = 60.0, 30.0, 12.0, 2.0
    b = S.notched_rectangle(w, h, nd, nw, 3.0, notches=notches)
    assert math.isclose(b.measure(), w * h - notches * nd * nw, rel_tol=1e-12)
    _edges_named_once(b)
    assert sorted(b.facet_sets) == ["bottom", "left", "notch", "right", "top"]
    assert math.isclose(_length(b, "notch"), notches * (2 * nd + nw))
    assert math.isclose(_length(b, "left"), h - nw)
    assert math.isclose(_length(b, "right"), h - (nw if notches == 2 else 0))
    notch = b.points[b.facet_sets["notch"]]
    assert np.all(np.abs(notch[..., 1] - h / 2) <= nw / 2 + 1e-12)
    # the notch is cut out: its middle is outside, the body beside it inside
    inside = b.contains(np.array([[nd / 2, h / 2, 0], [w - nd / 2, h / 2, 0], [nd / 2, h / 2 + nw, 0]]))
    assert inside.tolist() == [False, notches == 1, True]


def test_notch_tip_refinement():
    b = S.notched_rectangle(60.0, 30.0, 12.0, 2.0, 3.0, tip_size=0.3)
    lengths, mid = _edge_lengths(b)
    near = np.linalg.norm(mid[:, :2] - [12.0, 15.0], axis=1) < 1.0
    far = np.linalg.norm(mid[:, :2] - [12.0, 15.0], axis=1) > 4 * (3.0 - 0.3) + 3.0
    assert np.median(lengths[near]) < 2 * 0.3 + 0.25 and np.median(lengths[far]) > 0.6 * 3.0


def _chord_excess(b: Body, r: float) -> float:
    """The area the hole's chords add: r^2/2 (t - sin t) per segment of angle t (the mesh's hole is the inscribed
    polygon), so the mesh's area is the analytic area plus this, exactly up to rounding."""
    f = b.points[b.facet_sets["hole"]]
    chord = np.linalg.norm(f[:, 1] - f[:, 0], axis=1)
    t = 2 * np.arcsin(np.clip(chord / (2 * r), 0, 1))
    return float(np.sum(r**2 / 2 * (t - np.sin(t))))


def test_plate_with_hole_quarter():
    w, ln, d, size = 100.0, 200.0, 20.0, 5.0
    r = d / 2
    b = S.plate_with_hole(w, ln, d, size)
    exact = w * ln / 4 - math.pi * r**2 / 4
    # the chord error: each segment of angle t <= about size / r misses r^2 t^3 / 12, so at most
    # (pi/2) r^2 t^2 / 12 = pi size^2 / 24 in all (3.3 mm^2 here, 7e-4 of the area); the exact excess sum closes it
    excess = _chord_excess(b, r)
    assert 0 < excess < math.pi * (1.5 * size) ** 2 / 24
    assert math.isclose(b.measure(), exact + excess, rel_tol=1e-12)
    _edges_named_once(b)
    assert sorted(b.facet_sets) == ["hole", "side", "top", "x0", "y0"]
    P = b.points
    hole = P[np.unique(b.facet_sets["hole"])]
    np.testing.assert_allclose(np.linalg.norm(hole[:, :2], axis=1), r, rtol=1e-12)
    assert np.all(P[b.facet_sets["x0"]][..., 0] == 0) and np.all(P[b.facet_sets["y0"]][..., 1] == 0)
    assert np.all(P[b.facet_sets["top"]][..., 1] == ln / 2) and np.all(P[b.facet_sets["side"]][..., 0] == w / 2)
    assert math.isclose(_length(b, "x0"), ln / 2 - r) and math.isclose(_length(b, "y0"), w / 2 - r)
    assert b.symmetry == (Plane(0, 0.0), Plane(1, 0.0))
    inside = b.contains(np.array([[r / 2, r / 2, 0], [r, r, 0], [w / 2 - 1, ln / 2 - 1, 0], [w, ln, 0],
                                  [-1.0, 20.0, 0]]))
    assert inside.tolist() == [False, True, True, False, False]


def test_plate_with_hole_full_and_refined():
    w, ln, d = 60.0, 80.0, 20.0
    b = S.plate_with_hole(w, ln, d, 4.0, quarter=False)
    assert math.isclose(b.measure(), w * ln - math.pi * (d / 2) ** 2 + _chord_excess(b, d / 2), rel_tol=1e-12)
    _edges_named_once(b)
    assert sorted(b.facet_sets) == ["bottom", "hole", "left", "right", "top"] and b.symmetry == ()
    assert math.isclose(_length(b, "left"), ln) and math.isclose(_length(b, "top"), w)
    assert b.contains(np.array([[0, 0, 0], [0, d / 2 + 1, 0]])).tolist() == [False, True]
    fine = S.plate_with_hole(w, ln, d, 4.0, hole_size=0.5)
    f = fine.points[fine.facet_sets["hole"]]
    assert np.mean(np.linalg.norm(f[:, 1] - f[:, 0], axis=1)) < 0.5 * 1.3
    assert _chord_excess(fine, d / 2) < _chord_excess(b, d / 2) / 16  # the chord error goes as size^2


@pytest.mark.parametrize("quads", [False, True])
def test_l_panel(quads):
    b = S.l_panel(25.0, quads=quads)
    assert math.isclose(b.measure(), 3 * 250.0**2, rel_tol=1e-12)
    _edges_named_once(b)
    assert sorted(b.facet_sets) == ["arm_lower", "clamped", "inner", "left", "load_strip", "right", "top"]
    P = b.points
    strip = P[b.facet_sets["load_strip"]]
    assert np.all(strip[..., 1] == 250.0) and np.all((strip[..., 0] >= 470.0) & (strip[..., 0] <= 500.0))
    assert math.isclose(_length(b, "load_strip"), 30.0)
    clamped = P[b.facet_sets["clamped"]]
    assert np.all(clamped[..., 1] == 0.0) and math.isclose(_length(b, "clamped"), 250.0)
    assert np.all(P[b.facet_sets["inner"]][..., 0] == 250.0) and math.isclose(_length(b, "arm_lower"), 220.0)
    np.testing.assert_array_equal(P[b.node_sets["corner"]], [[250.0, 250.0, 0.0]])
    assert b.contains(np.array([[400.0, 100.0, 0], [100.0, 100.0, 0]])).tolist() == [False, True]


def test_l_panel_corner_refinement_follows_the_size_field():
    """h(d) = h_f + d/4 up to size: the mean edge length in rings around the corner, and the cell count against
    estimated_cells (the refinement's extra cells, three quarters of a disc inside)."""
    size, fine = 10.0, 1.0
    b, coarse = S.l_panel(size, corner_size=fine), S.l_panel(size)
    lengths, mid = _edge_lengths(b)
    d = np.linalg.norm(mid[:, :2] - [250.0, 250.0], axis=1)
    for lo, hi in [(0, 2), (5, 10), (10, 20)]:
        ring = (d >= lo) & (d < hi)
        expected = fine + S.GRADE * (lo + hi) / 2
        assert 0.7 * expected < lengths[ring].mean() < 1.2 * expected
    assert 0.9 * size < lengths[d > 60].mean() < 1.1 * size
    extra = S.estimated_cells(1.0, size, [(1, fine)]) - S.estimated_cells(1.0, size)
    assert 0.5 * 0.75 * extra < len(b.cells) - len(coarse.cells) < 1.5 * 0.75 * extra
    assert 0.9 < len(coarse.cells) / S.estimated_cells(3 * 250.0**2, size) < 1.15


def test_shapes_are_deterministic_and_thread_safe():
    ref = S.l_panel(50.0)
    out = [None] * 3

    def work(i):
        out[i] = S.l_panel(50.0)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for b in out:
        np.testing.assert_array_equal(b.points, ref.points)
        np.testing.assert_array_equal(b.cells, ref.cells)


def test_a_callers_gmsh_session_is_left_as_found():
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("mine")
        gmsh.model.geo.addPoint(1.0, 2.0, 3.0)
        gmsh.model.geo.synchronize()
        gmsh.option.setNumber("Mesh.Algorithm", 5)
        b = S.rectangle(10.0, 5.0, 2.0)
        assert gmsh.isInitialized() and gmsh.model.getCurrent() == "mine"
        assert gmsh.model.getEntities() == [(0, 1)] and gmsh.option.getNumber("Mesh.Algorithm") == 5
    finally:
        gmsh.finalize()
    assert math.isclose(b.measure(), 50.0)


def test_build_shape_builds_each_shape():
    b = S.build_shape("plate_with_hole", {"width": 40, "length": 60, "diameter": 10, "size": 5, "quarter": False})
    assert sorted(b.facet_sets) == ["bottom", "hole", "left", "right", "top"]
    assert set(S.SHAPES) == {"rectangle", "notched_rectangle", "plate_with_hole", "l_panel", "box", "notched_block"}
    assert S.SOLID_SHAPES == {"box", "notched_block"}
    assert S.shape_parameters("l_panel") == (["size"], ["corner_size", "quads", "singular_size", "band_size", "pad"])


@pytest.mark.parametrize("name,params,key,match", [
    ("circle", {"size": 1}, "body.shape", "must be one of the shapes rectangle, notched_rectangle, plate_with_hole"),
    ("rectangle", {"width": 1, "height": 1, "size": 1, "radius": 2}, "body.radius",
     "is not a parameter of the shape rectangle; its parameters: width, height, size, quads"),
    ("rectangle", {"height": 1, "size": 1}, "body.width", "is missing: the shape rectangle needs width, height, size"),
    ("rectangle", {"width": 0, "height": 1, "size": 1}, "body.width", "must be a positive length"),
    ("rectangle", {"width": 1, "height": -2.0, "size": 1}, "body.height", "must be a positive length"),
    ("rectangle", {"width": 1, "height": 1, "size": float("nan")}, "body.size", "must be a positive length"),
    ("rectangle", {"width": True, "height": 1, "size": 1}, "body.width", "must be a positive length"),
    ("rectangle", {"width": "10", "height": 1, "size": 1}, "body.width", "must be a positive length"),
    ("rectangle", {"width": 1, "height": 1, "size": 1, "quads": 1}, "body.quads", "must be true or false"),
    ("rectangle", {"width": 1000, "height": 1000, "size": 0.5}, "body.size",
     r"more than a shape may have \(2000000\); give a size of at least"),
    ("notched_rectangle", {"width": 10, "height": 10, "notch_depth": 10, "notch_width": 1, "size": 1},
     "body.notch_depth", "must be less than the width: 10 mm"),
    ("notched_rectangle", {"width": 10, "height": 10, "notch_depth": 6, "notch_width": 1, "size": 1, "notches": 2},
     "body.notch_depth", r"must be less than half the width \(two notches\): 5 mm"),
    ("notched_rectangle", {"width": 10, "height": 10, "notch_depth": 2, "notch_width": 10, "size": 1},
     "body.notch_width", "must be less than the height"),
    ("notched_rectangle", {"width": 10, "height": 10, "notch_depth": 2, "notch_width": 1, "size": 1, "notches": 3},
     "body.notches", "must be 1 .* or 2"),
    ("notched_rectangle", {"width": 10, "height": 10, "notch_depth": 2, "notch_width": 1, "size": 1,
                           "tip_size": 2}, "body.tip_size", "must be at most body.size = 1 mm"),
    ("plate_with_hole", {"width": 10, "length": 20, "diameter": 10, "size": 1}, "body.diameter",
     r"must be less than the plate's width \(10 mm\)"),
    ("plate_with_hole", {"width": 30, "length": 20, "diameter": 25, "size": 1}, "body.diameter",
     r"must be less than the plate's length \(20 mm\)"),
    ("plate_with_hole", {"width": 30, "length": 20, "diameter": 5, "size": 1, "quarter": "yes"}, "body.quarter",
     "must be true or false"),
    ("plate_with_hole", {"width": 30, "length": 20, "diameter": 5, "size": 1, "hole_size": 0}, "body.hole_size",
     "must be a positive length .*, or leave it out for a uniform mesh"),
    ("plate_with_hole", {"width": 100, "length": 200, "diameter": 20, "size": 5, "hole_size": 1e-4},
     "body.hole_size", "give a coarser refinement"),
])
def test_build_shape_refusals(name, params, key, match):
    with pytest.raises(InputError, match=match) as info:
        S.build_shape(name, params)
    assert info.value.key == key


def test_build_shape_names_the_callers_table():
    with pytest.raises(InputError) as info:
        S.build_shape("rectangle", {"width": 1, "height": 1, "size": -1}, key="bodies.left.shape")
    assert info.value.key == "bodies.left.size"
    with pytest.raises(InputError) as info:
        S.build_shape("rectangle", {"width": 1, "height": 1}, key="bodies.left.shape")
    assert info.value.key == "bodies.left.size"
    with pytest.raises(InputError) as info:
        S.build_shape("disc", {}, key="bodies.left.shape")
    assert info.value.key == "bodies.left.shape"


def test_the_l_panel_refined_at_its_singular_points():
    """singular_size refines towards the corner and the ends of the clamped edge and of the load strip (where the
    elastic stress is singular): the smallest cells are there, of about that size, and far from them the mesh
    keeps its size."""
    b = S.l_panel(25.0, singular_size=1.0)
    c = b.centroids()
    edge = np.sqrt(b.cell_volumes() * 4 / np.sqrt(3))
    for p in ((0, 0), (250, 0), (250, 250), (470, 250), (500, 250)):
        near = np.linalg.norm(c[:, :2] - p, axis=1) < 3.0
        assert near.any() and edge[near].min() < 2.0
    far = np.linalg.norm(c[:, :2] - (100, 400), axis=1) < 30
    assert edge[far].min() > 10.0
    with pytest.raises(InputError):
        S.l_panel(25.0, corner_size=2.0, singular_size=1.0)


def test_the_l_panels_crack_band_and_pad():
    """band_size refines the box LPANEL_BAND to that size (cells there about band_size; outside, the coarse size),
    pad names the cells under the load strip; one refinement at a time."""
    from tlsph.body.shapes import LPANEL_BAND, l_panel

    b = l_panel(20.0, band_size=5.0, pad=20.0)
    c = b.centroids()
    x0, x1, y0, y1 = LPANEL_BAND
    inside = (c[:, 0] > x0 + 5) & (c[:, 0] < x1 - 5) & (c[:, 1] > y0 + 5) & (c[:, 1] < y1 - 5)
    edge = np.sqrt(4 / np.sqrt(3) * b.cell_volumes())  # the edge of an equilateral triangle of that area
    assert np.median(edge[inside]) == pytest.approx(5.0, rel=0.2)
    far = c[:, 1] < 100
    assert np.median(edge[far]) == pytest.approx(20.0, rel=0.25)
    pad = c[b.cell_sets["pad"]]
    assert len(pad) > 0 and np.all(pad[:, 0] >= 470) and np.all((pad[:, 1] >= 250) & (pad[:, 1] <= 270))
    with pytest.raises(InputError) as e:
        l_panel(20.0, band_size=5.0, corner_size=2.0)
    assert "one of corner_size, singular_size and band_size" in str(e.value)
    with pytest.raises(InputError) as e:
        l_panel(20.0, pad=-1.0)
    assert e.value.key == "body.pad"
