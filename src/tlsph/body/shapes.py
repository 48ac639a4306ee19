"""Plane shapes meshed with gmsh: each function returns a 2D :class:`~tlsph.body.body.Body` in the x-y plane with
named physical groups (units mm).

The outline is built with gmsh's built-in kernel from its straight edges and circular arcs, so each named edge is
one or more curves known by construction (no boolean operation renumbers them). The mesh is gmsh's
Frontal-Delaunay triangulation (``Mesh.Algorithm = 6``) with a target edge length ``size`` [mm] at every point of
the outline; ``quads=True`` recombines it into quadrilaterals and splits every cell into quads (gmsh's
``Mesh.SubdivisionAlgorithm = 1``: all cells are quads, built from a triangulation of size 2 ``size`` so the quads'
edges are about ``size``). A refinement (``hole_size``, ``tip_size``, ``corner_size``) is a gmsh Threshold field
on the distance d to the hole, the notch tips or the corner: h(d) = h_f + (size - h_f) min(d / D, 1) with
D = 4 (size - h_f), a size gradient dh/dd = 1/4, so neighbouring cells differ by about a quarter in size.

Every shape's cells are in the cell group ``body``; each edge group is a facet set (segments) and a node set; the
L panel's re-entrant corner is a node set of one node. The mesh goes from gmsh through a temporary MSH 4.1 file to
:func:`tlsph.body.mesh.read_mesh`, the path of every mesh file. gmsh is one global state and not thread safe: a
module lock serialises the shapes; a gmsh session the caller already opened is left as it was found (a new model,
removed afterwards, and the options restored).

:func:`build_shape` builds a shape from a config table (``body.shape = "plate_with_hole"`` and its parameters)
with one :class:`~tlsph.errors.InputError` per mistake, naming ``body.<parameter>``.

Two shapes are 3D: :func:`box`, a rectangular block meshed on a grid of given divisions, structured hexahedra
(gmsh's transfinite volume, recombined) or tetrahedra (that grid split, or gmsh's Delaunay mesher), its six faces
named facet sets (:data:`BOX_FACES`); and :func:`notched_block`, the notched rectangle extruded through a
thickness, in tetrahedra.
"""

from __future__ import annotations

import inspect
import math
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from tlsph.body.body import CELL_SIMPLICES, Body, Plane
from tlsph.body.mesh import LazyModule, read_mesh
from tlsph.errors import InputError


gmsh = LazyModule("gmsh")  # (imported when a shape is built)

SHAPE_CELL_LIMIT = 2_000_000
"""The most cells a shape may have, as estimated before meshing (see :func:`estimated_cells`): a runaway
``size`` is refused rather than meshed for hours; 2 million triangles is a 30 MB MSH file and far more than an
explicit 2D run of this package needs."""

GRADE = 0.25
"""The size gradient dh/dd of a refinement: the size grows from the fine size to ``size`` over 4 (size - fine)."""

# Winkler's L-shaped panel [mm] (shared/data/lpanel/README.md): the outline's corners and the load strip's start
LPANEL_ARM = 250.0  # the side of each of the three 250 mm squares
LPANEL_STRIP_START = 470.0  # the load strip y = 250, 470 <= x <= 500
LPANEL_BAND = (0.0, 260.0, 190.0, 335.0)
"""The L panel's crack band (x0, x1, y0, y1) [mm] that ``band_size`` refines: from the left edge to 10 mm past the
re-entrant corner (250, 250), 60 mm below it to 85 mm above. The published cracks leave the corner roughly
horizontally and curve upwards on their way to the left edge (shared/data/lpanel/README.md); the local crack
(``lpanel-fe-local-*``) runs at y of about 250-275 mm. The nonlocal damage zone at l = 5 mm (``lpanel-fe-nl-*``,
h_e = 2.5 mm, u = 1 mm) has omega > 0.5 from y = 197 to 283 mm and omega > 0.99 from 204 to 275 mm: the box holds
it (omega > 0.1 reaches y = 175 mm at x = 100-200 mm, in the graded margin), and the corner's singularity.
Changing this box changes the mesh of every config with ``band_size`` under the same config hash (it moved from
y0 = 235 mm to 190 mm in the change that registered the nonlocal cases)."""

_LOCK = threading.RLock()

_OPTIONS = {
    "General.Terminal": 0,  # nothing printed
    "General.Verbosity": 0,
    "General.NumThreads": 1,  # one thread: the same mesh on every machine
    "Mesh.Algorithm": 6,  # Frontal-Delaunay
    "Mesh.MeshSizeFromPoints": 1,
    "Mesh.MeshSizeFromCurvature": 0,
    "Mesh.MeshSizeExtendFromBoundary": 1,
    "Mesh.ElementOrder": 1,
    "Mesh.RecombineAll": 0,
    "Mesh.SubdivisionAlgorithm": 0,
    "Mesh.SaveAll": 0,  # only the physical groups' elements: no stray geometry points
    "Mesh.MshFileVersion": 4.1,
    "Mesh.Binary": 1,
}


# -- parameter checks ----------------------------------------------------------------------------------------------

def _length(name: str, value, *, optional: bool = False) -> float | None:
    """A positive finite length [mm] (TOML int or float), else an InputError naming ``body.<name>``."""
    if value is None and optional:
        return None
    if (isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating))
            or not math.isfinite(value) or value <= 0):
        what = "a positive length [mm], or leave it out for a uniform mesh" if optional else "a positive length [mm]"
        raise InputError(f"body.{name}", value, f"must be {what}")
    return float(value)


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"body.{name}", value, "must be true or false")
    return bool(value)


def _fine(name: str, value, size: float) -> float | None:
    fine = _length(name, value, optional=True)
    if fine is not None and fine > size:
        raise InputError(f"body.{name}", value, f"must be at most body.size = {size:g} mm (it refines the mesh)")
    return fine


def estimated_cells(area: float, size: float, points: list[tuple[int, float]] = (),
                    curves: list[tuple[float, float]] = ()) -> float:
    """An estimate of the number of triangles of a mesh of ``area`` [mm^2] at edge length ``size`` [mm] (gmsh's
    counts are within about 10 % of it: 482 for 462 on a 100 x 50 mm rectangle at 5 mm).

    A triangle of edge h has area sqrt(3)/4 h^2, so a uniform mesh has N = 4/sqrt(3) A / size^2. A refinement
    h(d) = h_f + g d (g = :data:`GRADE`) adds at most the integral of 1/h^2 over its zone: around ``points``
    (count, h_f), int_0^D 2 pi d / h^2 dd = 2 pi / g^2 (ln r + 1/r - 1) with r = size / h_f per point (a whole disc,
    independent of the scale; the L panel's corner at 10 and 1 mm: 245 inside for 248 more cells measured); along
    ``curves`` (length l, h_f), both sides, 2 l / g (1/h_f - 1/size).
    """
    n = area / size**2
    for count, fine in points:
        r = size / fine
        n += count * 2 * math.pi / GRADE**2 * (math.log(r) + 1 / r - 1)
    for length, fine in curves:
        n += 2 * length / GRADE * (1 / fine - 1 / size)
    return 4 / math.sqrt(3) * n


def _check_cells(area: float, size: float, fine_key: str | None = None, points=(), curves=(),
                 quads: bool = False) -> None:
    uniform = estimated_cells(area, size)
    total = estimated_cells(area, size, points, curves)
    if total <= SHAPE_CELL_LIMIT:
        return
    cells = "quads" if quads else "triangles"
    if fine_key is None or uniform > SHAPE_CELL_LIMIT / 2:
        smallest = size * math.sqrt(total / SHAPE_CELL_LIMIT)
        raise InputError("body.size", size, f"gives about {total:.3g} {cells}, more than a shape may have "
                                            f"({SHAPE_CELL_LIMIT}); give a size of at least {smallest:.3g} mm")
    raise InputError(f"body.{fine_key}", (points or curves)[0][-1],
                     f"gives about {total:.3g} {cells}, more than a shape may have ({SHAPE_CELL_LIMIT}); give a "
                     f"coarser refinement")


# -- gmsh session and mesh -----------------------------------------------------------------------------------------

@contextmanager
def _gmsh_model(name: str) -> Iterator[None]:
    """A fresh gmsh model with this module's options, under the module lock; gmsh is finalised afterwards if this
    opened it, else the caller's model and options are put back."""
    with _LOCK:
        own = not gmsh.isInitialized()
        if own:
            # no config files and no SIGINT handler of gmsh's own (the caller's Ctrl-C handling stays)
            gmsh.initialize(readConfigFiles=False, interruptible=False)
            previous, saved = None, {}
        else:
            previous = gmsh.model.getCurrent()
            saved = {o: gmsh.option.getNumber(o) for o in _OPTIONS}
        try:
            for option, value in _OPTIONS.items():
                gmsh.option.setNumber(option, value)
            gmsh.model.add(name)
            yield
        finally:
            if own:
                gmsh.finalize()
            else:
                gmsh.model.remove()
                for option, value in saved.items():
                    gmsh.option.setNumber(option, value)
                if previous is not None:
                    gmsh.model.setCurrent(previous)


def _mesh(name: str, build: Callable[[], None], quads: bool) -> Body:
    """Build a shape's geometry and groups with ``build`` (built-in kernel), mesh it in 2D, read it as a body."""
    with _gmsh_model(name):
        try:
            build()
            gmsh.model.geo.synchronize()
            if quads:
                gmsh.option.setNumber("Mesh.RecombineAll", 1)
                gmsh.option.setNumber("Mesh.SubdivisionAlgorithm", 1)
            gmsh.model.mesh.generate(2)
            with tempfile.TemporaryDirectory(prefix="tlsph-shape-") as tmp:
                path = Path(tmp) / f"{name}.msh"
                gmsh.write(str(path))
                return read_mesh(path, dim=2, key=f"shape {name} (gmsh's mesh)")
        except InputError:
            raise
        except Exception as e:  # gmsh reports every failure as a bare Exception with its last error
            raise RuntimeError(f"gmsh could not mesh the shape {name}: {e}") from e


def _polygon(corners: list[tuple[float, float]], lc: float) -> tuple[list[int], list[int]]:
    """Points and the closing straight lines of a polygon (counter-clockwise corners, mm)."""
    g = gmsh.model.geo
    pts = [g.addPoint(x, y, 0.0, lc) for x, y in corners]
    lines = [g.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
    return pts, lines


def _surface(loops: list[list[int]]) -> int:
    """A plane surface bounded by curve loops (the outer one first, then the holes)."""
    g = gmsh.model.geo
    return g.addPlaneSurface([g.addCurveLoop(c) for c in loops])


def _groups(surface: int, edges: dict[str, list[int]], points: dict[str, list[int]] | None = None) -> None:
    """The physical groups: ``body`` (the surface), the named edges (curves) and points."""
    gmsh.model.geo.synchronize()
    gmsh.model.addPhysicalGroup(2, [surface], name="body")
    for name, curves in edges.items():
        gmsh.model.addPhysicalGroup(1, curves, name=name)
    for name, pts in (points or {}).items():
        gmsh.model.addPhysicalGroup(0, pts, name=name)


def _refine(size: float, fine: float | None, points: list[int] = (), curves: list[int] = (),
            sampling: int = 100) -> None:
    """The Threshold field of the module docstring around ``points`` / ``curves``, as the background size."""
    if fine is None or fine >= size:
        return
    gmsh.model.geo.synchronize()
    f = gmsh.model.mesh.field
    d = f.add("Distance")
    if points:
        f.setNumbers(d, "PointsList", list(points))
    if curves:
        f.setNumbers(d, "CurvesList", list(curves))
        f.setNumber(d, "Sampling", sampling)
    t = f.add("Threshold")
    f.setNumber(t, "InField", d)
    f.setNumber(t, "SizeMin", fine)
    f.setNumber(t, "SizeMax", size)
    f.setNumber(t, "DistMin", 0.0)
    f.setNumber(t, "DistMax", (size - fine) / GRADE)
    f.setAsBackgroundMesh(t)
    # the field alone sets the size: gmsh's interpolation of the boundary's sizes into the surface would carry the
    # fine size far beyond D (two thirds of size at 2 D, measured)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)


def _refine_box(size: float, fine: float, box: tuple[float, float, float, float]) -> None:
    """A gmsh Box field of size ``fine`` inside ``box`` (x0, x1, y0, y1) [mm], graded to ``size`` over a margin of
    (size - fine) / :data:`GRADE` outside it, as the background size (as :func:`_refine`)."""
    if fine >= size:
        return
    gmsh.model.geo.synchronize()
    f = gmsh.model.mesh.field
    b = f.add("Box")
    f.setNumber(b, "VIn", fine)
    f.setNumber(b, "VOut", size)
    for k, v in zip(("XMin", "XMax", "YMin", "YMax"), box):
        f.setNumber(b, k, v)
    f.setNumber(b, "Thickness", (size - fine) / GRADE)
    f.setAsBackgroundMesh(b)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)


# -- the shapes ----------------------------------------------------------------------------------------------------

def rectangle(width: float, height: float, size: float, quads: bool = False) -> Body:
    """The rectangle [0, width] x [0, height] [mm], mesh size ``size`` [mm].

    Groups: cells ``body``; edges ``bottom`` (y = 0), ``right`` (x = width), ``top`` (y = height), ``left``
    (x = 0). Area width height [mm^2].
    """
    w, h, s = _length("width", width), _length("height", height), _length("size", size)
    quads = _flag("quads", quads)
    _check_cells(w * h, s, quads=quads)
    lc = 2 * s if quads else s

    def build():
        _, (bottom, right, top, left) = _polygon([(0, 0), (w, 0), (w, h), (0, h)], lc)
        surface = _surface([[bottom, right, top, left]])
        _groups(surface, {"bottom": [bottom], "right": [right], "top": [top], "left": [left]})

    return _mesh("rectangle", build, quads)


def _notched_outline(width, height, notch_depth, notch_width, notches) -> tuple:
    """(w, h, notch depth, notch width, corners, edges, tips) of the notched rectangle (:func:`notched_rectangle`):
    its outline counter-clockwise from (0, 0), the name of each edge (from corner i to corner i + 1: bottom,
    [right lower, notch x3, right upper | right], top, left upper, notch x3, left lower) and the indices of the
    notch tips' corners; each mistake an InputError naming ``body.<parameter>``."""
    w, h = _length("width", width), _length("height", height)
    nd, nw = _length("notch_depth", notch_depth), _length("notch_width", notch_width)
    if isinstance(notches, bool) or notches not in (1, 2):
        raise InputError("body.notches", notches, "must be 1 (the left edge) or 2 (both edges)")
    if nd >= w / notches:
        what = "the width" if notches == 1 else "half the width (two notches)"
        raise InputError("body.notch_depth", notch_depth, f"must be less than {what}: {w / notches:g} mm")
    if nw >= h:
        raise InputError("body.notch_width", notch_width, f"must be less than the height: {h:g} mm")
    lo, hi = h / 2 - nw / 2, h / 2 + nw / 2
    corners = [(0, 0), (w, 0)]
    if notches == 2:
        corners += [(w, lo), (w - nd, lo), (w - nd, hi), (w, hi)]
    corners += [(w, h), (0, h), (0, hi), (nd, hi), (nd, lo), (0, lo)]
    right = ["right", "notch", "notch", "notch", "right"] if notches == 2 else ["right"]
    edges = ["bottom", *right, "top", "left", "notch", "notch", "notch", "left"]
    tips = [3, 4, 9, 10] if notches == 2 else [5, 6]  # (nd or w - nd, lo or hi)
    return w, h, nd, nw, corners, edges, tips


def _named_edges(edges: list[str], tags: list[int]) -> dict[str, list[int]]:
    """The outline's gmsh entities (its lines, or the faces extruded from them) grouped by their edges' names."""
    out: dict[str, list[int]] = {}
    for name, tag in zip(edges, tags):
        out.setdefault(name, []).append(tag)
    return out


def notched_rectangle(width: float, height: float, notch_depth: float, notch_width: float, size: float,
                      notches: int = 1, tip_size: float | None = None, quads: bool = False) -> Body:
    """The rectangle [0, width] x [0, height] [mm] with a rectangular edge notch at mid-height: ``notch_depth``
    [mm] into the body from the left edge (x in [0, notch_depth]), ``notch_width`` [mm] high
    (|y - height/2| <= notch_width/2); ``notches = 2`` cuts the same notch into the right edge (double-edge
    notched). Mesh size ``size`` [mm]; ``tip_size`` [mm] refines it towards the notch tips' corners.

    Groups: cells ``body``; edges ``bottom``, ``top``, ``left`` and ``right`` (the straight parts of the sides,
    above and below the notch), ``notch`` (the notch faces: its upper and lower faces and its tip, of every
    notch). Area width height - notches notch_depth notch_width [mm^2]. Allowed: notch_depth < width (two notches:
    < width/2), notch_width < height.
    """
    w, h, nd, nw, corners, edges, tip_corners = _notched_outline(width, height, notch_depth, notch_width, notches)
    s = _length("size", size)
    fine = _fine("tip_size", tip_size, s)
    quads = _flag("quads", quads)
    _check_cells(w * h - notches * nd * nw, s, "tip_size", [(2 * notches, fine)] if fine else (), quads=quads)
    lc = 2 * s if quads else s

    def build():
        pts, lines = _polygon(corners, lc)
        surface = _surface([lines])
        _refine(lc, fine and fine * lc / s, points=[pts[i] for i in tip_corners])
        _groups(surface, _named_edges(edges, lines))

    return _mesh("notched_rectangle", build, quads)


def plate_with_hole(width: float, length: float, diameter: float, size: float, quarter: bool = True,
                    hole_size: float | None = None, quads: bool = False) -> Body:
    """A plate ``width`` x ``length`` [mm] with a central circular hole of ``diameter`` [mm] (the Kirsch problem:
    a stress concentration of 3 at the hole's edge under uniaxial tension along y, for a hole small against the
    plate). Mesh size ``size`` [mm]; ``hole_size`` [mm] refines it towards the hole.

    ``quarter=True``: the quarter model x in [0, width/2], y in [0, length/2] with the hole centred at the origin;
    groups: edges ``hole`` (the arc of radius diameter/2), ``x0`` (x = 0, the symmetry edge), ``y0`` (y = 0),
    ``top`` (y = length/2), ``side`` (x = width/2), cells ``body``; the body carries the symmetry planes x = 0 and
    y = 0. Area width length / 4 - pi diameter^2 / 16 [mm^2].

    ``quarter=False``: the whole plate [-width/2, width/2] x [-length/2, length/2]; groups ``hole``, ``top``,
    ``bottom``, ``left``, ``right``, ``body``. Area width length - pi diameter^2 / 4 [mm^2].

    Allowed: diameter < width and diameter < length.
    """
    w, ln, d, s = (_length("width", width), _length("length", length), _length("diameter", diameter),
                   _length("size", size))
    for key, side, value in (("width", w, width), ("length", ln, length)):
        if d >= side:
            raise InputError("body.diameter", diameter, f"must be less than the plate's {key} ({side:g} mm)")
    quarter = _flag("quarter", quarter)
    fine = _fine("hole_size", hole_size, s)
    quads = _flag("quads", quads)
    r = d / 2
    share = 0.25 if quarter else 1.0
    arc = 2 * math.pi * r * share
    _check_cells(share * (w * ln - math.pi * d**2 / 4), s, "hole_size", curves=[(arc, fine)] if fine else (),
                 quads=quads)
    lc = 2 * s if quads else s
    sampling = max(100, int(4 * arc / (fine or s)))
    g = gmsh.model.geo

    def build():
        centre = g.addPoint(0, 0, 0, lc)
        if quarter:
            a, b, c, e, f = (g.addPoint(x, y, 0, lc) for x, y in
                             [(r, 0), (w / 2, 0), (w / 2, ln / 2), (0, ln / 2), (0, r)])
            y0, side, top, x0 = g.addLine(a, b), g.addLine(b, c), g.addLine(c, e), g.addLine(e, f)
            hole = [g.addCircleArc(f, centre, a)]
            surface = _surface([[y0, side, top, x0] + hole])
            edges = {"hole": hole, "x0": [x0], "y0": [y0], "top": [top], "side": [side]}
        else:
            _, (bottom, right, top, left) = _polygon([(-w / 2, -ln / 2), (w / 2, -ln / 2), (w / 2, ln / 2),
                                                      (-w / 2, ln / 2)], lc)
            rim = [g.addPoint(r * math.cos(t), r * math.sin(t), 0, lc) for t in np.arange(4) * math.pi / 2]
            hole = [g.addCircleArc(rim[k], centre, rim[(k + 1) % 4]) for k in range(4)]
            surface = _surface([[bottom, right, top, left], hole])
            edges = {"hole": hole, "top": [top], "bottom": [bottom], "left": [left], "right": [right]}
        _refine(lc, fine and fine * lc / s, curves=hole, sampling=sampling)
        _groups(surface, edges)

    body = _mesh("plate_with_hole", build, quads)
    return body.with_symmetry((Plane(0, 0.0), Plane(1, 0.0))) if quarter else body


def l_panel(size: float, corner_size: float | None = None, quads: bool = False,
            singular_size: float | None = None, band_size: float | None = None, pad: float = 0.0) -> Body:
    """Winkler's L-shaped concrete panel (B. Winkler, dissertation, Universität Innsbruck, 2001; see
    ``shared/data/lpanel/README.md``): the outline (0,0)-(250,0)-(250,250)-(500,250)-(500,500)-(0,500) [mm], three
    250 mm squares. Mesh size ``size`` [mm]; ``corner_size`` [mm] refines it towards the re-entrant corner, where
    the crack starts; ``singular_size`` [mm] refines it towards every point where the elastic stress is singular:
    the corner and the ends of the clamped edge and of the load strip (a rigid punch's edges), which a static FE
    reference needs to converge (tlsph.fe.static); give one of the two. ``band_size`` [mm] refines the crack band
    :data:`LPANEL_BAND` to that size (a gmsh Box field, graded outside it as the others), instead of either.
    ``pad`` [mm] > 0 names the cells under the load strip (centroid in 470 <= x <= 500, 250 <= y <= 250 + pad) the
    cell set ``pad``: the region the published models keep elastic, so that the strip's edges start no second crack
    (``body.elastic_regions``).

    Groups: edges ``clamped`` (y = 0, 0 <= x <= 250), ``inner`` (x = 250, 0 <= y <= 250), ``arm_lower`` (y = 250,
    250 <= x <= 470), ``load_strip`` (y = 250, 470 <= x <= 500: the last 30 mm of the arm's lower face, its own
    curve), ``right`` (x = 500, 250 <= y <= 500), ``top`` (y = 500), ``left`` (x = 0); node ``corner`` (250, 250);
    cells ``body``. Area 3 x 250^2 = 187 500 mm^2.
    """
    s = _length("size", size)
    fine = _fine("corner_size", corner_size, s)
    singular = _fine("singular_size", singular_size, s)
    band = _fine("band_size", band_size, s)
    if sum(x is not None for x in (fine, singular, band)) > 1:
        raise InputError("body.band_size" if band else "body.singular_size", band_size if band else singular_size,
                         "give one of corner_size, singular_size and band_size")
    if isinstance(pad, bool) or not isinstance(pad, (int, float)) or not math.isfinite(pad):
        raise InputError("body.pad", pad, f"must be a depth [mm] in [0, {LPANEL_ARM:g})")
    pad = float(pad)
    if not (0.0 <= pad < LPANEL_ARM):
        raise InputError("body.pad", pad, f"must be a depth [mm] in [0, {LPANEL_ARM:g})")
    quads = _flag("quads", quads)
    a = LPANEL_ARM
    key = "singular_size" if singular else "corner_size"
    if band:
        x0, x1, y0, y1 = LPANEL_BAND
        # the box at the band's size and a graded margin of (size - band) / GRADE around it (its perimeter)
        _check_cells(3 * a**2 + (x1 - x0) * (y1 - y0) * ((s / band) ** 2 - 1), s, "band_size",
                     curves=[(2 * (x1 - x0 + y1 - y0), band)], quads=quads)
    else:
        _check_cells(3 * a**2, s, key, [(5 if singular else 1, singular or fine)] if (fine or singular) else (),
                     quads=quads)
    lc = 2 * s if quads else s

    def build():
        pts, lines = _polygon([(0, 0), (a, 0), (a, a), (LPANEL_STRIP_START, a), (2 * a, a), (2 * a, 2 * a),
                               (0, 2 * a)], lc)
        clamped, inner, arm_lower, load_strip, right, top, left = lines
        surface = _surface([lines])
        if band:
            _refine_box(lc, band * lc / s, LPANEL_BAND)
        elif singular:
            _refine(lc, singular * lc / s, points=pts[:5])
        else:
            _refine(lc, fine and fine * lc / s, points=[pts[2]])
        _groups(surface, {"clamped": [clamped], "inner": [inner], "arm_lower": [arm_lower],
                          "load_strip": [load_strip], "right": [right], "top": [top], "left": [left]},
                {"corner": [pts[2]]})

    body = _mesh("l_panel", build, quads)
    if pad > 0:
        c = body.centroids()
        inside = (c[:, 0] >= LPANEL_STRIP_START) & (c[:, 1] >= a) & (c[:, 1] <= a + pad)
        if not inside.any():
            raise InputError("body.pad", pad, "holds no cell centroid under the load strip: give a depth of at "
                             "least the cells' size there")
        body = Body(body.points, body.dim, body.cell_type, body.cells, body.volumes, body.node_sets,
                    {**body.cell_sets, "pad": np.flatnonzero(inside)}, body.facet_sets, body.symmetry)
    return body


# -- a 3D shape: the box -------------------------------------------------------------------------------------------

BOX_FACES: dict[str, tuple[int, int]] = {"left": (0, 0), "right": (0, 1), "bottom": (1, 0), "top": (1, 1),
                                         "back": (2, 0), "front": (2, 1)}
"""The box's faces, name -> (axis, end: 0 the lower, 1 the upper): ``left``/``right`` at x min/max, ``bottom``/
``top`` at y min/max (the rectangle's edges, extruded along z), ``back``/``front`` at z min/max (front faces a
viewer on the +z axis looking at the x-y plane)."""

BOX_TETS_PER_CUBE = 6.0
"""Tetrahedra per hexahedron of the box's grid: gmsh's transfinite volume splits each into 6 (exactly); its
unstructured Delaunay mesh (``structured = false``) of edge h has 4.5-4.8 per h^3 once the box is some ten cells
across (measured on boxes of 20^3 to 200 x 11 x 11 edges; more on a box a few cells thick: 5.2 at 10 x 6 x 4, 7.3
at 5 x 3 x 2, where the count is far below the limit), so 6 V / h^3 bounds it where the cell check matters."""

_BOX_OPTIONS = {"Mesh.Algorithm3D": 1}  # Delaunay (unstructured tetrahedra); restored afterwards in a caller's session
_AXES = "xyz"
# a cell as tetrahedra of its local nodes, each right-handed when the cell is (VTK order): body.py's split
_CELL_TETS = {k: CELL_SIMPLICES[k] for k in ("tetra", "hexahedron")}


def _count(name: str, value) -> int | None:
    """A whole number of divisions >= 1 (a TOML int, or the float the config's parameters table makes of it),
    else an InputError naming ``body.<name>``; None stays None."""
    if value is None:
        return None
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating))
            or not math.isfinite(value) or value < 1 or value != math.floor(value)):
        raise InputError(f"body.{name}", value, "must be a whole number of cells >= 1 along its axis, or leave it "
                                                "out to take it from body.size")
    return int(value)


def box_divisions(extent: tuple[float, float, float], size: float | None,
                  counts: tuple[int | None, int | None, int | None]) -> tuple[int, int, int]:
    """The divisions (n_x, n_y, n_z) of a box of ``extent`` (x, y, z) [mm]: each given count, else
    max(1, round(extent / size)) (the cells' edge nearest ``size``)."""
    out = []
    for e, n in zip(extent, counts):
        if n is None:
            if size is None:
                raise InputError("body.size", None, "is missing: give the cells' edge length [mm], or all of "
                                 "nx, ny and nz")
            n = max(1, int(round(e / size)))
        out.append(int(n))
    return tuple(out)


def _check_box_cells(extent, size, given, n, hexes: bool, structured: bool) -> None:
    """Refuse a box of more than :data:`SHAPE_CELL_LIMIT` cells, naming ``body.size`` when it sets a division that
    matters (with the smallest size that fits), else the count that does. Structured: nx ny nz hexahedra or 6 times
    as many tetrahedra, exactly; unstructured: :data:`BOX_TETS_PER_CUBE` V / h^3 at the edge h = min(extent / n)."""
    what = "hexahedra" if hexes else "tetrahedra"
    grid = " x ".join(str(k) for k in n)
    if structured:
        per = 1.0 if hexes else BOX_TETS_PER_CUBE
        total = per * math.prod(n)
        if total <= SHAPE_CELL_LIMIT:
            return
        free = [a for a in range(3) if given[a] is None]
        if free:
            fixed = per * math.prod(n[a] for a in range(3) if given[a] is not None)
            smallest = (fixed * math.prod(extent[a] for a in free) / SHAPE_CELL_LIMIT) ** (1.0 / len(free))

            def fits(h: float) -> bool:  # the divisions round(extent / h) of the free axes, as box_divisions takes them
                return fixed * math.prod(max(1, int(round(extent[a] / h))) for a in free) <= SHAPE_CELL_LIMIT

            while not fits(smallest):  # rounding may leave the bound's grid just over the limit
                smallest *= 1.001
            smallest = math.ceil(smallest * 1000.0) / 1000.0  # printed to 3 decimals, and still fitting
            raise InputError("body.size", size, f"gives a grid of {grid}: {int(total)} {what}, more than a shape may "
                                                f"have ({SHAPE_CELL_LIMIT}); give a size of at least {smallest:g} mm")
        a = max(range(3), key=lambda k: n[k])
    else:
        h = min(e / k for e, k in zip(extent, n))
        volume = math.prod(extent)
        total = BOX_TETS_PER_CUBE * volume / h**3
        if total <= SHAPE_CELL_LIMIT:
            return
        a = min(range(3), key=lambda k: extent[k] / n[k])  # the axis whose division sets h
        if given[a] is None:
            smallest = (BOX_TETS_PER_CUBE * volume / SHAPE_CELL_LIMIT) ** (1.0 / 3.0)
            raise InputError("body.size", size, f"gives tetrahedra of edge {h:.3g} mm: about {total:.3g}, more than "
                                                f"a shape may have ({SHAPE_CELL_LIMIT}); give a size of at least "
                                                f"{smallest:.3g} mm")
    raise InputError(f"body.n{_AXES[a]}", given[a], f"gives a grid of {grid}: about {total:.3g} {what}, more than a "
                                                    f"shape may have ({SHAPE_CELL_LIMIT}); give fewer divisions")


def _signed_volumes(points: np.ndarray, cells: np.ndarray, cell_type: str) -> np.ndarray:
    """Signed volume of each tetrahedron or hexahedron (VTK node order: positive for a right-handed cell)."""
    local = np.array(_CELL_TETS[cell_type])
    simp = cells[:, local]  # (m, s, 4)
    E = points[simp[..., 1:]] - points[simp[..., :1]]  # (m, s, 3, 3)
    return np.linalg.det(E).sum(axis=1) / 6.0


def box(length: float, width: float, height: float, size: float | None = None, hexes: bool = False,
        structured: bool = True, nx: float | None = None, ny: float | None = None, nz: float | None = None,
        centred: bool = False) -> Body:
    """The box [0, length] x [0, width] x [0, height] [mm] (x, y, z), or with ``centred = true`` the box
    [-length/2, length/2] x [-width/2, width/2] x [-height/2, height/2]: a 3D body.

    Divisions: ``nx``, ``ny``, ``nz`` cells along x, y, z where given, else extent / ``size`` rounded (at least 1;
    ``size`` [mm] is needed unless all three counts are given). ``hexes = true``: the structured grid of
    nx ny nz hexahedra (meshio's ``hexahedron``, VTK node order), gmsh's transfinite volume with recombined
    faces. ``hexes = false`` (the default, as the plane shapes' triangles): tetrahedra (``tetra``); with
    ``structured = true`` (default) the same grid, each hexahedron split into 6 (6 nx ny nz in all, conforming),
    with ``structured = false`` gmsh's unstructured Delaunay mesh of edge about min(extent / n) (every box edge
    divided into its n equal segments). Hexahedra need ``structured = true``.

    Groups: cells ``body``; faces ``left`` (x min), ``right`` (x max), ``bottom`` (y min), ``top`` (y max),
    ``back`` (z min), ``front`` (z max) (:data:`BOX_FACES`), each a facet set (quads with hexahedra, triangles with
    tetrahedra) and a node set. Volume length width height [mm^3].

    The paper's 3D bar (``sph-3d-201``: n_x = 201 particles at dp = 2L / n_x = 200/201 mm along [-L, L], L = 100,
    n_t = 11 across a square section of side n_t dp = 2200/201 = 10.945 mm, centred on the axis) is
    ``length = 200, width = height = 2200/201, nx = 201, ny = nz = 11, centred = true, hexes = true``: its
    elements' centres are the SPH particles.
    """
    ext = (_length("length", length), _length("width", width), _length("height", height))
    s = None if size is None else _length("size", size)
    given = (_count("nx", nx), _count("ny", ny), _count("nz", nz))
    hexes = _flag("hexes", hexes)
    structured = _flag("structured", structured)
    centred = _flag("centred", centred)
    if hexes and not structured:
        raise InputError("body.structured", structured, "hexahedra are the structured grid's (gmsh's transfinite "
                         "volume): give structured = true, or hexes = false for unstructured tetrahedra")
    n = box_divisions(ext, s, given)
    _check_box_cells(ext, s, given, n, hexes, structured)
    lo = [-e / 2 if centred else 0.0 for e in ext]
    hi = [l + e for l, e in zip(lo, ext)]
    lc = min(e / k for e, k in zip(ext, n))
    corner = [(lo[0], lo[1], lo[2]), (hi[0], lo[1], lo[2]), (hi[0], hi[1], lo[2]), (lo[0], hi[1], lo[2]),
              (lo[0], lo[1], hi[2]), (hi[0], lo[1], hi[2]), (hi[0], hi[1], hi[2]), (lo[0], hi[1], hi[2])]
    # the 12 edges (corner pairs, along +x, +y or +z) and each face as a cycle of corners, outward normal
    edges = [(0, 1), (3, 2), (4, 5), (7, 6), (0, 3), (1, 2), (4, 7), (5, 6), (0, 4), (1, 5), (2, 6), (3, 7)]
    cycles = {"left": (0, 4, 7, 3), "right": (1, 2, 6, 5), "bottom": (0, 1, 5, 4), "top": (3, 7, 6, 2),
              "back": (0, 3, 2, 1), "front": (4, 5, 6, 7)}

    def build():
        g = gmsh.model.geo
        pts = [g.addPoint(*c, lc) for c in corner]
        line = {e: g.addLine(pts[e[0]], pts[e[1]]) for e in edges}

        def oriented(a, b):
            return line[(a, b)] if (a, b) in line else -line[(b, a)]

        faces = {name: g.addPlaneSurface([g.addCurveLoop([oriented(c[i], c[(i + 1) % 4]) for i in range(4)])])
                 for name, c in cycles.items()}
        volume = g.addVolume([g.addSurfaceLoop(list(faces.values()))])
        g.synchronize()
        m = gmsh.model.mesh
        for (a, b), tag in line.items():
            axis = int(np.argmax(np.abs(np.subtract(corner[b], corner[a]))))
            m.setTransfiniteCurve(tag, n[axis] + 1)
        if structured:
            for tag in faces.values():
                m.setTransfiniteSurface(tag)
                if hexes:
                    m.setRecombine(2, tag)
            m.setTransfiniteVolume(volume)
        gmsh.model.addPhysicalGroup(3, [volume], name="body")
        for name, tag in faces.items():
            gmsh.model.addPhysicalGroup(2, [tag], name=name)

    return _mesh3d("box", build)


def _mesh3d(name: str, build: Callable[[], None]) -> Body:
    """Build a solid shape's geometry and groups with ``build`` (built-in kernel, synchronised by it), mesh it in
    3D (:data:`_BOX_OPTIONS`), read it as a body whose every cell is right-handed (positive volume in VTK order,
    whatever orientation gmsh gave it)."""
    with _gmsh_model(name):
        saved = {o: gmsh.option.getNumber(o) for o in _BOX_OPTIONS}
        try:
            for option, value in _BOX_OPTIONS.items():
                gmsh.option.setNumber(option, value)
            build()
            gmsh.model.mesh.generate(3)
            with tempfile.TemporaryDirectory(prefix="tlsph-shape-") as tmp:
                path = Path(tmp) / f"{name}.msh"
                gmsh.write(str(path))
                body = read_mesh(path, dim=3, key=f"shape {name} (gmsh's mesh)")
        except InputError:
            raise
        except Exception as e:  # gmsh reports every failure as a bare Exception with its last error
            raise RuntimeError(f"gmsh could not mesh the shape {name}: {e}") from e
        finally:
            for option, value in saved.items():
                gmsh.option.setNumber(option, value)
    cells = np.array(body.cells, np.int64)
    flip = _signed_volumes(body.points, cells, body.cell_type) < 0
    if flip.any():
        swap = [4, 5, 6, 7, 0, 1, 2, 3] if body.cell_type == "hexahedron" else [0, 2, 1, 3]
        cells[flip] = cells[flip][:, swap]
        body = Body(body.points, body.dim, body.cell_type, cells, body.volumes, body.node_sets, body.cell_sets,
                    body.facet_sets, body.symmetry)
    return body


def estimated_tets(volume: float, size: float, lines: list[tuple[float, float]] = ()) -> float:
    """An estimate of the number of tetrahedra of a mesh of ``volume`` [mm^3] at edge length ``size`` [mm]:
    :data:`BOX_TETS_PER_CUBE` per size^3, and a refinement h(d) = h_f + g d (g = :data:`GRADE`) around each of
    ``lines`` (length l, h_f) adds at most the integral of that density over a whole cylinder of radius
    D = (size - h_f) / g, 2 pi l / g^2 (1 / (2 h_f) - 1 / size + h_f / (2 size^2))."""
    n = volume / size**3
    for length, fine in lines:
        n += 2 * math.pi * length / GRADE**2 * (1 / (2 * fine) - 1 / size + fine / (2 * size**2))
    return BOX_TETS_PER_CUBE * n


def notched_block(width: float, height: float, thickness: float, notch_depth: float, notch_width: float,
                  size: float, notches: int = 1, tip_size: float | None = None) -> Body:
    """The notched rectangle (:func:`notched_rectangle`: [0, width] x [0, height] [mm], a rectangular edge notch
    of ``notch_depth`` x ``notch_width`` at mid-height from the left edge, ``notches = 2`` from both) extruded to
    z in [0, ``thickness``] [mm]: a 3D body of tetrahedra (gmsh's Delaunay mesher), edge length ``size`` [mm],
    ``tip_size`` [mm] towards the notch tips' edges (the lines along z through the tips' corners, the Threshold
    field of the module docstring on the distance to them).

    Groups: cells ``body``; faces ``bottom``, ``top``, ``left``, ``right``, ``notch`` (the faces extruded from the
    notched rectangle's edges of those names), ``back`` (z = 0) and ``front`` (z = thickness), each a facet set
    (triangles) and a node set. Volume (width height - notches notch_depth notch_width) thickness [mm^3].
    Allowed: as :func:`notched_rectangle`."""
    w, h, nd, nw, corners, edges, tip_corners = _notched_outline(width, height, notch_depth, notch_width, notches)
    s, t = _length("size", size), _length("thickness", thickness)
    fine = _fine("tip_size", tip_size, s)
    volume = (w * h - notches * nd * nw) * t
    total = estimated_tets(volume, s, [(t, fine)] * (2 * notches) if fine else ())
    if total > SHAPE_CELL_LIMIT:
        uniform = estimated_tets(volume, s)
        if fine and uniform <= SHAPE_CELL_LIMIT / 2:
            raise InputError("body.tip_size", tip_size, f"gives about {total:.3g} tetrahedra, more than a shape may "
                                                        f"have ({SHAPE_CELL_LIMIT}); give a coarser refinement")
        smallest = s * (uniform / SHAPE_CELL_LIMIT) ** (1.0 / 3.0)
        raise InputError("body.size", size, f"gives about {total:.3g} tetrahedra, more than a shape may have "
                                            f"({SHAPE_CELL_LIMIT}); give a size of at least {smallest:.3g} mm")

    def build():
        _, lines = _polygon(corners, s)
        g = gmsh.model.geo
        surface = _surface([lines])
        out = g.extrude([(2, surface)], 0.0, 0.0, t)
        front, volume_tag, sides = out[0][1], out[1][1], [tag for _, tag in out[2:]]
        g.synchronize()
        eps = 1e-6 * max(w, h, t)
        tip_lines = [tag for x, y in (corners[i] for i in tip_corners) for _, tag in
                     gmsh.model.getEntitiesInBoundingBox(x - eps, y - eps, -eps, x + eps, y + eps, t + eps, 1)]
        _refine(s, fine, curves=tip_lines)
        gmsh.model.addPhysicalGroup(3, [volume_tag], name="body")
        faces = {**_named_edges(edges, sides), "back": [surface], "front": [front]}
        for name, tags in faces.items():
            gmsh.model.addPhysicalGroup(2, tags, name=name)

    return _mesh3d("notched_block", build)


SHAPES: dict[str, Callable[..., Body]] = {
    "rectangle": rectangle,
    "notched_rectangle": notched_rectangle,
    "plate_with_hole": plate_with_hole,
    "l_panel": l_panel,
    "box": box,
    "notched_block": notched_block,
}
"""The shapes a config may name (``body.shape``), each with its parameters (``body.<parameter>``)."""
SOLID_SHAPES = frozenset({"box", "notched_block"})
"""The shapes that are 3D bodies; the others are plane (2D)."""
COUNT_PARAMETERS = frozenset({"nx", "ny", "nz"})
"""Shape parameters that are numbers of cells (no unit)."""


def shape_parameters(name: str) -> tuple[list[str], list[str]]:
    """(required, optional) parameter names of a shape."""
    params = inspect.signature(SHAPES[name]).parameters.values()
    return ([p.name for p in params if p.default is inspect.Parameter.empty],
            [p.name for p in params if p.default is not inspect.Parameter.empty])


def build_shape(name: str, params: dict, key: str = "body.shape") -> Body:
    """The body of shape ``name`` with the parameters of a config table. Each mistake raises an InputError: an
    unknown shape names ``key`` and lists the shapes; an unknown or missing parameter, or a value that is not
    allowed, names ``<table>.<parameter>`` (``body.width`` for the default key), saying what is allowed."""
    table = key.rsplit(".", 1)[0] if "." in key else "body"
    if not isinstance(name, str) or name not in SHAPES:
        raise InputError(key, name, f"must be one of the shapes {', '.join(SHAPES)}")
    required, optional = shape_parameters(name)
    known = ", ".join(required + [f"{p} (optional)" for p in optional])
    for p, value in params.items():
        if p not in required and p not in optional:
            raise InputError(f"{table}.{p}", value, f"is not a parameter of the shape {name}; its parameters: {known}")
    for p in required:
        if p not in params:
            raise InputError(f"{table}.{p}", None, f"is missing: the shape {name} needs {', '.join(required)}")
    try:
        return SHAPES[name](**params)
    except InputError as e:
        if table == "body" or not e.key.startswith("body."):
            raise
        raise InputError(table + e.key[len("body"):], e.value, e.allowed) from None


__all__ = ["BOX_FACES", "BOX_TETS_PER_CUBE", "COUNT_PARAMETERS", "GRADE", "SHAPES", "SHAPE_CELL_LIMIT",
           "SOLID_SHAPES", "box", "box_divisions", "build_shape", "estimated_cells", "estimated_tets", "l_panel",
           "notched_block", "notched_rectangle", "plate_with_hole", "rectangle",
           "shape_parameters"]
