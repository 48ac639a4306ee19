"""Mesh files as bodies: :func:`read_mesh` reads any file meshio reads into a :class:`~tlsph.body.body.Body`,
:func:`write_mesh` writes one back.

The body's cells are the file's cells of the body's dimension, of one linear type (``line``; ``triangle`` or
``quad``; ``tetra`` or ``hexahedron``). Named sets come from

- gmsh's physical groups (``$PhysicalNames`` with the ``gmsh:physical`` tag of each element, or, in MSH 4.1, the
  entities' physical tags): a group of the body's dimension is a ``cell_sets`` entry, one of dimension dim - 1 a
  ``facet_sets`` entry (its cells' node connectivity), and every group, of any dimension (a physical point too),
  a ``node_sets`` entry (the sorted nodes of its elements);
- other formats' cell sets (Abaqus ``*Elset``, ...) the same way, by the dimension of the cells they hold, and
  their point sets (``*Nset``) as node sets;
- cell data named ``set:<name>`` holding 0 and 1 per cell (a cell or facet set), point data of that name holding 0
  and 1 per node (a node set): how :func:`write_mesh` stores sets in formats that have none of their own (VTU,
  XDMF, VTK).

Nodes that no cell of the body uses (the geometry's points that gmsh writes, the nodes of other cell types) are
dropped and every set renumbered; a facet or a set's node that is not part of the body is dropped with them. An
element that appears more than once (gmsh's MSH 2.2 repeats an element for each physical group it is in) is one
cell of the body. Coordinates are mm; a 2D body lies in the plane z = 0, a 1D body on the x axis.
"""

from __future__ import annotations

import importlib
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from tlsph.body.body import CELL_DIMENSION, Body
from tlsph.errors import InputError, WriteError
from tlsph.inputs import check_input_file


class LazyModule:
    """A module imported when first used: meshio (about 0.3 s to import) and gmsh (0.15-0.25 s) are needed only to
    read or write a mesh file and to build a shape, and ``tlsph cases``, ``tlsph show`` and every bar's run import
    this package without doing either."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr):
        return getattr(importlib.import_module(self._name), attr)


meshio = LazyModule("meshio")
_meshio_helpers = LazyModule("meshio._helpers")

MESH_LIMIT = 256 << 20
"""The largest mesh file read [bytes], 256 MiB (each file: an XDMF file's data files too): some 5 million
tetrahedra in gmsh's ASCII MSH 4.1 (about 40 bytes a tetrahedron, 60 a node, 5.5 tetrahedra a node), far more
than an explicit solver of this package runs; a larger file is refused before meshio reads it."""

SET_PREFIX = "set:"
"""The cell- and point-data prefix of a named set in formats without sets of their own (``set:<name>``, 0 or 1 per
cell or node)."""

# the topological dimension of meshio's cell types, by the name without its node count (triangle6 -> triangle)
_TYPE_DIMENSION = {"vertex": 0, "line": 1, "triangle": 2, "quad": 2, "polygon": 2, "tetra": 3, "hexahedron": 3,
                   "wedge": 3, "pyramid": 3, "polyhedron": 3}

# the linear facet types of a body of each dimension (1D bodies end in points)
_FACET_TYPES = {1: ("vertex",), 2: ("line",), 3: ("triangle", "quad")}

# formats tried first when an extension has several: a .msh file is gmsh's far more often than ANSYS's
_PREFERRED = ("gmsh",)


def _type_dimension(cell_type: str) -> int | None:
    return _TYPE_DIMENSION.get(re.sub(r"\d+$", "", cell_type))


def known_extensions() -> list[str]:
    """The file extensions meshio reads, sorted (``.msh``, ``.vtu``, ...)."""
    return sorted(ext for ext, formats in meshio.extension_to_filetypes.items()
                  if any(f in _meshio_helpers.reader_map for f in formats))


def _formats(p: Path) -> list[str]:
    """meshio's formats for the path's extension (the longest suffix chain first, as meshio deduces them)."""
    out: list[str] = []
    ext = ""
    for suffix in reversed(p.suffixes):
        ext = (suffix + ext).lower()
        out += [f for f in meshio.extension_to_filetypes.get(ext, []) if f in _meshio_helpers.reader_map]
    out = list(dict.fromkeys(out))
    return sorted(out, key=lambda f: f not in _PREFERRED)


def _companions(p: Path) -> list[Path]:
    """The other files a mesh file makes meshio read: an XDMF file's HDF5 and binary data files, a TetGen file's
    .node or .ele twin."""
    suffix = p.suffix.lower()
    if suffix in (".node", ".ele"):
        return [p.with_suffix(".ele" if suffix == ".node" else ".node")]
    if suffix not in (".xdmf", ".xmf"):
        return []
    try:
        root = ET.parse(p).getroot()
    except (ET.ParseError, OSError, ValueError):
        return []  # the reader says what is wrong with it
    out = []
    for item in root.iter():
        if not isinstance(item.tag, str) or not item.tag.endswith("DataItem") or not (item.text or "").strip():
            continue
        fmt = item.attrib.get("Format", "XML")
        if fmt == "HDF":  # relative to the XDMF file's folder, as meshio opens it
            out.append(p.resolve().parent / item.text.strip().split(":")[0])
        elif fmt == "Binary":  # as given (meshio opens it relative to the working folder)
            out.append(Path(item.text.strip()))
    return list(dict.fromkeys(out))


def _read_meshio(p: Path, key: str) -> meshio.Mesh:
    """The meshio mesh of a checked file, or an InputError saying why it cannot be read."""
    formats = _formats(p)
    if not formats:
        raise InputError(key, str(p), f"has an extension meshio does not read ({''.join(p.suffixes) or 'none'}); "
                                      f"give a mesh file ending in one of {' '.join(known_extensions())}")
    for other in _companions(p):
        # the same checks as the file itself: a FIFO, a device or a huge file behind it is refused, not read
        try:
            check_input_file(other, key, MESH_LIMIT)
        except InputError as e:
            raise InputError(key, str(p), f"refers to {other}, which {e.allowed}") from None
    errors = []
    for fmt in formats:
        # meshio.read prints and calls sys.exit(1) when a reader fails, so each format's reader is called itself;
        # a corrupt file makes readers fail in many ways (ReadError, ValueError, IndexError, struct and XML errors)
        try:
            return _meshio_helpers.reader_map[fmt](str(p))
        except Exception as e:  # noqa: BLE001 - every reader failure is the same refusal
            errors.append(f"as {fmt}: {type(e).__name__}: {str(e).strip()[:200] or 'no detail'}")
    raise InputError(key, str(p), f"cannot be read as a mesh ({'; '.join(errors)}); give a mesh file meshio reads")


def _named_members(mesh: meshio.Mesh) -> tuple[dict[str, list[np.ndarray]], dict[str, np.ndarray]]:
    """(name -> member rows of each cell block, name -> point indices) of every named set of the file."""
    nblocks = len(mesh.cells)
    sets: dict[str, list[np.ndarray]] = {}
    for name, per_block in (mesh.cell_sets or {}).items():
        if name.startswith("gmsh:"):  # meshio's bookkeeping (bounding entities), not a set
            continue
        sets[name] = [np.zeros(0, np.int64) if rows is None else np.asarray(rows, np.int64).ravel()
                      for rows in list(per_block)[:nblocks]] + [np.zeros(0, np.int64)] * (nblocks - len(per_block))
    # gmsh's physical groups: MSH 4.1 has them as cell_sets already; MSH 2.2 only as element tags
    physical = mesh.cell_data.get("gmsh:physical")
    if physical is not None:
        for name, tag_dim in (mesh.field_data or {}).items():
            tag_dim = np.asarray(tag_dim).ravel()
            if name in sets or len(tag_dim) < 2:
                continue
            tag, gdim = int(tag_dim[0]), int(tag_dim[1])
            sets[name] = [np.flatnonzero(np.asarray(phys) == tag) if _type_dimension(block.type) == gdim
                          else np.zeros(0, np.int64) for block, phys in zip(mesh.cells, physical)]
    for data_name, per_block in mesh.cell_data.items():
        if data_name.startswith(SET_PREFIX) and data_name[len(SET_PREFIX):] and len(per_block) == nblocks:
            sets.setdefault(data_name[len(SET_PREFIX):],
                            [np.flatnonzero(np.asarray(v).ravel() != 0) for v in per_block])
    point_sets = {name: np.asarray(idx, np.int64).ravel() for name, idx in (mesh.point_sets or {}).items()}
    for data_name, values in mesh.point_data.items():
        if data_name.startswith(SET_PREFIX) and data_name[len(SET_PREFIX):]:
            point_sets.setdefault(data_name[len(SET_PREFIX):], np.flatnonzero(np.asarray(values).ravel() != 0))
    return sets, point_sets


def _unique_rows(conn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the distinct rows in order of first appearance, the index of each input row among them)."""
    if len(conn) == 0:
        return conn, np.zeros(0, np.int64)
    _, first, inverse = np.unique(conn, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty(len(first), np.int64)
    rank[order] = np.arange(len(first))
    return conn[np.sort(first)], rank[inverse.ravel()]


def _dimension(mesh: meshio.Mesh, dim: int | None, p: Path, key: str) -> int:
    present = {_type_dimension(b.type) for b in mesh.cells if len(b.data)} - {None, 0}
    if dim is None:
        if not present:
            raise InputError(key, str(p), "has no cells (lines, triangles, quads, tetrahedra or hexahedra); give a "
                                          "mesh of the body")
        return max(present)
    if dim not in (1, 2, 3) or isinstance(dim, bool):
        raise InputError(f"{key.rsplit('.', 1)[0]}.dim" if "." in key else "dim", dim, "must be 1, 2 or 3")
    return dim


def _body_cells(mesh: meshio.Mesh, dim: int, p: Path, key: str) -> tuple[str, list[int]]:
    """The body's cell type and the blocks holding its cells."""
    blocks = [i for i, b in enumerate(mesh.cells) if _type_dimension(b.type) == dim and len(b.data)]
    types = sorted({mesh.cells[i].type for i in blocks})
    allowed = " or ".join(t for t, d in CELL_DIMENSION.items() if d == dim)
    if not types:
        found = sorted({b.type for b in mesh.cells if len(b.data)}) or ["none"]
        raise InputError(key, str(p), f"has no cells of a {dim}D body (its cells: {', '.join(found)}); give a mesh "
                                      f"with {allowed} cells")
    if len(types) > 1:
        raise InputError(key, str(p), f"mixes {' and '.join(types)} cells; a {dim}D body has one cell type "
                                      f"({allowed})")
    if CELL_DIMENSION.get(types[0]) != dim:
        raise InputError(key, str(p), f"has {types[0]} cells; a {dim}D body has linear cells ({allowed})")
    return types[0], blocks


def read_mesh(path: str | Path, dim: int | None = None, key: str = "body.file") -> Body:
    """The body of a mesh file of any format meshio reads (see the module docstring for the sets).

    ``dim``: the body's dimension; None takes the highest dimension of the file's cells. Coordinates are read as
    mm. Everything wrong with the file raises an :class:`InputError` naming ``key`` before anything is written: a
    missing file, one that is not a regular file (a folder, a FIFO, a device), one larger than
    :data:`MESH_LIMIT`, an extension meshio does not know, a file no reader of that extension can parse, no cells
    of the body's dimension, two cell types of that dimension (triangles and quads), higher-order cells, points
    off the plane z = 0 (2D) or the x axis (1D), non-finite coordinates. The files an XDMF or TetGen file makes
    meshio read are checked as the file itself.
    """
    p = Path(path)
    if not p.exists() and p.is_symlink():  # a loop, or a link to nothing
        raise InputError(key, str(p), "is a symlink that leads to no file (a loop, or its target is missing); give "
                         "the path of a mesh file meshio reads (.msh, .vtu, ...)")
    if not p.exists():
        raise InputError(key, str(p), "no such file; give the path of a mesh file meshio reads (.msh, .vtu, ...)")
    check_input_file(p, key, MESH_LIMIT)
    mesh = _read_meshio(p, key)
    dim = _dimension(mesh, dim, p, key)
    cell_type, blocks = _body_cells(mesh, dim, p, key)

    points = np.asarray(mesh.points, float)
    if points.ndim != 2 or points.shape[1] > 3 or len(points) == 0:
        raise InputError(key, str(p), f"cannot be read as a mesh (points of shape {points.shape}); give a mesh "
                                      f"file meshio reads")
    points = np.hstack([points, np.zeros((len(points), 3 - points.shape[1]))])
    n_points = len(points)
    for b in mesh.cells:
        c = np.asarray(b.data)
        if c.size and (c.min() < 0 or c.max() >= n_points):
            raise InputError(key, str(p), f"cannot be read as a mesh ({b.type} cells refer to nodes it does not "
                                          f"have); give a consistent mesh file")

    # the body's cells, once each, and where each row of each block went
    stacked = np.concatenate([np.asarray(mesh.cells[i].data, np.int64) for i in blocks])
    conn, where = _unique_rows(stacked)
    body_index = {}
    start = 0
    for i in blocks:
        k = len(mesh.cells[i].data)
        body_index[i] = where[start:start + k]
        start += k

    used = np.unique(conn)
    renumber = np.full(n_points, -1, np.int64)
    renumber[used] = np.arange(len(used))
    points = points[used]
    if not np.all(np.isfinite(points)):
        raise InputError(key, str(p), "has non-finite node coordinates; give finite coordinates [mm]")
    extent = float(np.max(np.ptp(points, axis=0))) or 1.0
    off = np.abs(points[:, dim:]).max(initial=0.0)
    if off > 1e-12 * extent:
        where_ = {1: "on the x axis (y = z = 0)", 2: "in the x-y plane (z = 0)"}.get(dim)
        raise InputError(key, str(p), f"has nodes off the plane of a {dim}D body (|coordinate| up to {off:g} mm); "
                                      f"a {dim}D body lies {where_}")
    points[:, dim:] = 0.0

    sets, point_sets = _named_members(mesh)
    facet_types = _FACET_TYPES[dim]
    cell_sets: dict[str, np.ndarray] = {}
    facet_sets: dict[str, np.ndarray] = {}
    node_sets: dict[str, np.ndarray] = {}
    for name, per_block in sets.items():
        members: list[np.ndarray] = []
        facets: dict[str, list[np.ndarray]] = {}
        nodes = []
        for i, rows in enumerate(per_block):
            if len(rows) == 0:
                continue
            block = mesh.cells[i]
            rows = rows[(rows >= 0) & (rows < len(block.data))]
            c = np.asarray(block.data, np.int64)[rows]
            nodes.append(c.ravel())
            if i in body_index:
                members.append(body_index[i][rows])
            elif block.type in facet_types:
                facets.setdefault(block.type, []).append(renumber[c])
        if members:
            cell_sets[name] = np.unique(np.concatenate(members))
        if len(facets) > 1:
            raise InputError(key, str(p), f"set {name!r} mixes {' and '.join(sorted(facets))} facets; give each "
                                          f"boundary set one facet type")
        for ftype, parts in facets.items():
            f = np.concatenate(parts)
            f = f[np.all(f >= 0, axis=1)]  # facets not on the body are no part of it
            facet_sets[name] = _unique_rows(f)[0]
        node_sets[name] = _nodes(renumber, nodes)
    for name, idx in point_sets.items():
        idx = idx[(idx >= 0) & (idx < n_points)]
        node_sets.setdefault(name, _nodes(renumber, [idx]))
    return Body(points, dim, cell_type, renumber[conn], node_sets=node_sets, cell_sets=cell_sets,
                facet_sets=facet_sets)


def _nodes(renumber: np.ndarray, parts: list[np.ndarray]) -> np.ndarray:
    """The sorted body indices of the file's nodes in ``parts`` (nodes not in the body left out)."""
    if not parts:
        return np.zeros(0, np.int64)
    idx = renumber[np.unique(np.concatenate(parts))]
    return np.sort(idx[idx >= 0])


def write_mesh(body: Body, path: str | Path, file_format: str | None = None) -> Path:
    """Write a mesh body to ``path`` through meshio (format from the extension, or ``file_format``, meshio's name),
    so that :func:`read_mesh` gives the same body back: points, cells (in order) and named sets.

    A ``.msh`` file is gmsh's MSH 2.2 (not 4.1: meshio 5.3's MSH 4.1 writer makes files of several cell types that
    its reader cannot read; gmsh itself reads 2.2) with each set a physical group of
    its dimension: the body's cells once (in the group of a cell set holding all of them, if one does), then the
    cells of each other cell set again (an element has one physical tag); each facet set as elements of dimension
    dim - 1; each node set that is not the nodes of a same-named cell or facet set as vertex elements (dimension
    0). Other formats hold the body's cells once, the facet-set blocks after them, each cell and facet set as a
    ``set:<name>`` cell-data array and each node set of its own as ``set:<name>`` point data (1 for the members).
    Raises :class:`WriteError` when the file
    cannot be written, ValueError for a particle set (it has no cells).
    """
    if not body.is_mesh:
        raise ValueError("a particle set has no cells to write as a mesh")
    p = Path(path)
    if file_format == "gmsh":
        raise ValueError("meshio 5.3 writes MSH 4.1 files of several cell types that it cannot read back: write MSH "
                         "2.2 (file_format='gmsh22', the default for .msh)")
    fmt = file_format or ("gmsh22" if p.suffix.lower() == ".msh" else None)
    gmsh_like = fmt == "gmsh22"
    n_cells = len(body.cells)
    all_cells = np.arange(n_cells)

    # (cell type, connectivity, set name or None, dimension) per block
    cells_ = np.asarray(body.cells, np.int64)
    blocks: list[tuple[str, np.ndarray, str | None, int]] = []
    whole = [name for name, idx in body.cell_sets.items() if np.array_equal(np.unique(idx), all_cells)]
    if gmsh_like:
        # an element has one physical tag in MSH 2.2 (and in meshio's MSH 4.1 writer): the body's cells once, under
        # a set holding all of them if there is one, then the cells of every other set again (read back as one)
        blocks.append((body.cell_type, cells_, whole[0] if whole else None, body.dim))
        blocks += [(body.cell_type, cells_[np.asarray(idx, np.int64)], name, body.dim)
                   for name, idx in body.cell_sets.items() if not whole or name != whole[0]]
    else:
        blocks.append((body.cell_type, cells_, None, body.dim))
    facet_type = {1: "vertex", 2: "line"}.get(body.dim)
    for name, f in body.facet_sets.items():
        f = np.asarray(f, np.int64).reshape(len(f), -1)
        blocks.append((facet_type or {3: "triangle", 4: "quad"}[f.shape[1]], f, name, body.dim - 1))
    extra_nodes: dict[str, np.ndarray] = {}  # node sets of their own (not a cell or facet set's nodes)
    for name, idx in body.node_sets.items():
        derived = None
        if name in body.cell_sets:
            derived = np.unique(cells_[np.asarray(body.cell_sets[name], np.int64)])
        elif name in body.facet_sets:
            derived = np.unique(np.asarray(body.facet_sets[name]))
        if derived is None:
            extra_nodes[name] = np.asarray(idx, np.int64).ravel()
        elif not np.array_equal(derived, np.unique(idx)):
            raise ValueError(f"node set {name!r} is not the nodes of the cell or facet set of that name; a mesh file "
                             f"cannot hold both: rename one")

    point_data: dict[str, np.ndarray] = {}
    if gmsh_like:
        blocks += [("vertex", idx.reshape(-1, 1), name, 0) for name, idx in extra_nodes.items()]
    else:
        # node sets as point data: meshio's XDMF cannot read vertex cells among others back
        for name, idx in extra_nodes.items():
            member = np.zeros(body.n, np.int8)
            member[idx] = 1
            point_data[SET_PREFIX + name] = member
    cells = [meshio.CellBlock(t, c) for t, c, _, _ in blocks]
    if gmsh_like:
        names = list(dict.fromkeys(name for _, _, name, _ in blocks if name is not None))
        tags = {name: k + 1 for k, name in enumerate(names)}
        gdim = {name: d for _, _, name, d in blocks if name is not None}
        cell_data = {"gmsh:physical": [np.full(len(c), tags.get(name, 0), np.int64) for _, c, name, _ in blocks],
                     "gmsh:geometrical": [np.full(len(c), k + 1, np.int64) for k, (_, c, _, _) in enumerate(blocks)]}
        field_data = {name: np.array([tags[name], gdim[name]]) for name in names}
    else:
        cell_data = {}
        for name, idx in body.cell_sets.items():
            member = np.zeros(n_cells, np.int8)
            member[np.asarray(idx, np.int64)] = 1
            cell_data[SET_PREFIX + name] = [member] + [np.zeros(len(c), np.int8) for _, c, _, _ in blocks[1:]]
        for k, (_, c, name, _) in enumerate(blocks[1:], start=1):
            cell_data[SET_PREFIX + name] = [np.full(len(b), j == k, np.int8) for j, (_, b, _, _) in
                                            enumerate(blocks)]
        field_data = {}
    mesh = meshio.Mesh(np.asarray(body.points, float), cells, point_data=point_data, cell_data=cell_data,
                       field_data=field_data)
    try:
        meshio.write(p, mesh, file_format=fmt)
    except (OSError, meshio.WriteError) as e:
        raise WriteError(f"{p}: {e}") from e
    return p


__all__ = ["MESH_LIMIT", "SET_PREFIX", "known_extensions", "read_mesh", "write_mesh"]
