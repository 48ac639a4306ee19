"""The particles and their fields at the output times (and every ``output.snapshot_stride`` steps), as one VTKHDF
file for ParaView (``particles.vtkhdf``).

Written with h5py in the VTK HDF5 format (https://docs.vtk.org/en/latest/vtk_file_formats/vtkhdf_file_format/):
a temporal ``PolyData`` with one vertex cell per particle and one part per output time. Opened in ParaView
(``vtkHDFReader``; VTKHDF 2.x needs ParaView 5.12 or later) the output times are its time steps, in seconds.
Checked against VTK 9.7's ``vtkHDFReader`` (tests/test_vtk.py) and against the layout ``vtkHDFWriter`` writes.

Layout (``n_k`` particles at step ``k``, ``N = sum n_k``, ``S`` steps)::

    /VTKHDF                      attrs Version = [2, 2], Type = "PolyData", Units, TimeUnit (custom, ignored by VTK)
        NumberOfPoints  (S,)     n_k
        Points          (N, 3)   current positions X + u [mm], the steps one after the other
        Vertices/                NumberOfCells (S,) = n_k, NumberOfConnectivityIds (S,) = n_k,
                                 Connectivity (N,) = 0..n_k-1 per step, Offsets (N + S,) = 0..n_k per step
        Lines/, Polygons/, Strips/   empty (NumberOf* zeros, Offsets one 0 per step, Connectivity empty)
        PointData/<name>         (N,) or (N, c): see POINT_FIELDS; a field equal at every step
                                 (reference_position, kind) is stored once and its offsets repeat 0;
                                 kind is stored as int32 (VTK turns 8-bit integers into char arrays)
        FieldData/time_c (S,)    t / t_c at each step: L/c_e for the bar, s for a body (t_c = 1 s); the reader
                                 adds its own "Time" [s]
        CellData/                empty
        Steps/                   attr NSteps = S
            Values (S,)          t [s]
            PartOffsets (S,) = k, NumberOfParts (S,) = 1, PointOffsets (S,) = sum_{j<k} n_j,
            CellOffsets (S, 4), ConnectivityIdOffsets (S, 4): Vertices column sum_{j<k} n_j, others 0
            PointDataOffsets/<name> (S,), FieldDataOffsets/<name> (S,) = k, FieldDataSizes/<name> (S, 2) = [1, 1]
    /tlsph                       attrs units, time_unit, t_c [s], case, config_hash, format, point_fields;
                                 datasets time (S,) [s], time_c (S,) [L/c_e; a body's s] (outside VTKHDF: ignored
                                 by VTK)

Every dataset has a ``units`` attribute (VTK ignores it): the point data as in
:data:`tlsph.io.frames.PARTICLE_FIELDS` (documented in docs/results.md), Points mm, Steps/Values s, time_c the
problem's (:attr:`tlsph.problem.scales.Scales.time_c_unit`),
counts and offsets "-". Every dataset that grows with the steps is chunked and resizable, so one layout serves a
file written at once (:func:`write_vtkhdf`) and one streamed as a run goes (:class:`ParticleStream`).

Tensors (strain, Cauchy stress) are 9 components, row-major (xx, xy, xz, yx, ...), as VTK expects. Units: mm, tonne,
s, N, MPa, mJ (energy densities in mJ/mm^3 = MPa). :func:`write_vtkhdf` builds the file in memory and writes it
under a temporary name, renamed when complete (:func:`tlsph.io.atomic.h5_file`); :class:`ParticleStream` writes
its temporary on disk step by step, by Python (:class:`tlsph.io.atomic.GuardedFile`), and renames it when the run
ends. Either way a failed write (a full disk) raises :class:`tlsph.errors.WriteError` and leaves no temporary
file. Frames are read back lazily by :class:`tlsph.io.frames.ParticleFrames` (:func:`read_vtkhdf`: all at once).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tlsph.errors import WriteError
from tlsph.io.atomic import GuardedFile, h5_file, write_errors, write_reason
from tlsph.io.frames import (MESH_CELL_FIELDS, MESH_POINT_FIELDS, PARTICLE_FIELDS, VTK_CELL_TYPES, MeshFrames,
                             ParticleFrames)

VERSION = (2, 2)  # VTKHDF 2.0: temporal PolyData; 2.2: data outside /VTKHDF officially ignored
UNITS = "mm, tonne, s, N, MPa, mJ"
TOPOLOGIES = ("Vertices", "Lines", "Polygons", "Strips")  # the order of the CellOffsets columns

# point-data name in the file -> (snapshot key, number of components); units and meaning: PARTICLE_FIELDS
POINT_FIELDS: dict[str, tuple[str, int]] = {name: (f.key, f.components) for name, f in PARTICLE_FIELDS.items()}
STATIC_CANDIDATES = ("reference_position", "kind")  # stored once while equal to the first step's
_COMPRESS: dict[str, Any] = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
CHUNK_BYTES = 1 << 20  # the most bytes of one chunk of a per-point dataset
STEP_CHUNK = 64  # entries per chunk of the per-step datasets (offsets, counts, times)
COUNT = "-"  # the unit of counts and offsets


def _field(fields: dict, key: str, comps: int, n: int) -> np.ndarray:
    a = np.asarray(fields[key])
    shape = (n,) if comps == 1 else (n, comps)
    if a.size != n * comps:
        raise ValueError(f"snapshot field {key!r} has shape {a.shape}; expected {n} x {comps}")
    return np.ascontiguousarray(a.reshape(shape))


class _Layout:
    """The module docstring's layout in an open h5py file, one time step appended at a time (:meth:`append`).

    Datasets are made at the first step, when the particle count is known (it sizes the chunks): per-point ones
    chunked by whole steps (gzip when a chunk holds 1024 values or more), per-step ones by :data:`STEP_CHUNK`.
    A static candidate (reference position, kind) equal to the first step's is not stored again: its offset
    repeats 0."""

    def __init__(self, h5: h5py.File, problem):
        self.h5, self.t_c = h5, (None if problem is None else float(problem.t_c))
        sc = getattr(problem, "scales", None)
        self.tc_unit = tc_unit = "L/c_e" if sc is None else sc.time_c_unit  # t / t_c: L/c_e (bar), s (body)
        self.steps = 0
        self.last_t = -np.inf
        self.first: dict[str, np.ndarray] = {}
        root = h5.create_group("VTKHDF")
        root.attrs["Version"] = np.array(VERSION, dtype=np.int64)
        root.attrs.create("Type", np.bytes_("PolyData"))  # fixed-length ASCII, as VTK writes it
        root.attrs.create("Units", np.bytes_(UNITS))
        root.attrs.create("TimeUnit", np.bytes_("s"))
        meta = h5.create_group("tlsph")
        meta.attrs["format"] = "tlsph particles: VTKHDF temporal PolyData, one vertex per particle"
        meta.attrs["units"] = UNITS
        meta.attrs["time_unit"] = f"s (Steps/Values); FieldData/time_c in {tc_unit}"
        meta.attrs["t_c"] = self.t_c if self.t_c else np.nan
        meta.attrs["point_fields"] = ", ".join(f"{k} <- {v[0]}" for k, v in POINT_FIELDS.items())
        if problem is not None:
            meta.attrs["case"] = str(problem.case or "")
            meta.attrs["config_hash"] = str(problem.config_hash or "")
        self.root, self.meta = root, meta

    # -- datasets -------------------------------------------------------------------------------------------------

    def _make(self, g: h5py.Group, name: str, tail: tuple, dtype, unit: str, rows: int) -> None:
        itemsize = np.dtype(dtype).itemsize * int(np.prod(tail, dtype=np.int64))
        rows = max(1, min(rows, CHUNK_BYTES // itemsize))
        opts = _COMPRESS if rows * int(np.prod(tail, dtype=np.int64)) >= 1024 else {}
        d = g.create_dataset(name, shape=(0, *tail), maxshape=(None, *tail), chunks=(rows, *tail), dtype=dtype,
                             **opts)
        d.attrs["units"] = unit

    def _start(self, n: int) -> None:
        root, meta = self.root, self.meta

        def steps(g: h5py.Group, name: str, unit: str = COUNT, tail: tuple = (), dtype=np.int64) -> None:
            self._make(g, name, tail, dtype, unit, STEP_CHUNK)  # one entry (or row) per step
        steps(root, "NumberOfPoints")
        self._make(root, "Points", (3,), np.float64, PARTICLE_FIELDS["displacement"].unit, n)
        for topo in TOPOLOGIES:
            g = root.create_group(topo)
            steps(g, "NumberOfCells")
            steps(g, "NumberOfConnectivityIds")
            if topo == "Vertices":
                self._make(g, "Connectivity", (), np.int64, COUNT, n)
                self._make(g, "Offsets", (), np.int64, COUNT, n + 1)
            else:  # empty: no connectivity, one 0 offset per step
                g.create_dataset("Connectivity", data=np.zeros(0, dtype=np.int64)).attrs["units"] = COUNT
                steps(g, "Offsets")
        pd = root.create_group("PointData")
        for name, pf in PARTICLE_FIELDS.items():
            dtype = np.int32 if name == "kind" else np.float64  # 8-bit arrays come out as char in VTK
            self._make(pd, name, () if pf.components == 1 else (pf.components,), dtype, pf.unit, n)
        root.create_group("CellData")
        steps(root.create_group("FieldData"), "time_c", self.tc_unit, dtype=np.float64)
        st = root.create_group("Steps")
        steps(st, "Values", "s", dtype=np.float64)
        for name in ("PartOffsets", "NumberOfParts", "PointOffsets"):
            steps(st, name)
        steps(st, "CellOffsets", tail=(len(TOPOLOGIES),))
        steps(st, "ConnectivityIdOffsets", tail=(len(TOPOLOGIES),))
        pdo = st.create_group("PointDataOffsets")
        for name in PARTICLE_FIELDS:
            steps(pdo, name)
        st.create_group("CellDataOffsets")
        steps(st.create_group("FieldDataOffsets"), "time_c")
        steps(st.create_group("FieldDataSizes"), "time_c", tail=(2,))  # 1 component, 1 tuple per step
        steps(meta, "time", "s", dtype=np.float64)
        steps(meta, "time_c", self.tc_unit, dtype=np.float64)

    @staticmethod
    def _push(d: h5py.Dataset, a) -> int:
        """Append ``a`` along the first axis of ``d``; returns the offset it starts at."""
        a = np.asarray(a, dtype=d.dtype).reshape((-1, *d.shape[1:]))
        k = d.shape[0]
        d.resize(k + a.shape[0], axis=0)
        d[k:] = a
        return k

    # -- one step ---------------------------------------------------------------------------------------------------

    def append(self, t: float, fields: dict) -> None:
        """Add the particles of one time step (``t`` [s], later than the last; fields as ``SPHModel.snapshot``)."""
        t = float(t)
        if not t > self.last_t:
            raise ValueError(f"snapshot times must be distinct and ascending; got {t!r} after {self.last_t!r}")
        n = len(np.asarray(fields["X"]))
        arrays = {name: _field(fields, key, comps, n) for name, (key, comps) in POINT_FIELDS.items()}
        if self.steps == 0:
            self._start(n)
        root, st, push = self.root, self.root["Steps"], self._push
        points = np.asarray(arrays["reference_position"], dtype=np.float64) + np.asarray(arrays["displacement"],
                                                                                        dtype=np.float64)
        start = push(root["Points"], points)
        push(root["NumberOfPoints"], [n])
        push(root["Vertices/NumberOfCells"], [n])
        push(root["Vertices/NumberOfConnectivityIds"], [n])
        push(root["Vertices/Connectivity"], np.arange(n, dtype=np.int64))
        push(root["Vertices/Offsets"], np.arange(n + 1, dtype=np.int64))
        for topo in TOPOLOGIES[1:]:
            for name in ("NumberOfCells", "NumberOfConnectivityIds", "Offsets"):
                push(root[f"{topo}/{name}"], [0])
        for name, a in arrays.items():
            d = root[f"PointData/{name}"]
            if name in STATIC_CANDIDATES and self.steps > 0 and a.shape == self.first[name].shape and np.array_equal(
                    a, self.first[name]):
                offset = 0  # the first step's copy serves
            else:
                offset = push(d, a)
                if self.steps == 0 and name in STATIC_CANDIDATES:
                    self.first[name] = a.copy()
            push(st[f"PointDataOffsets/{name}"], [offset])
        tc = t / self.t_c if self.t_c else np.nan
        push(root["FieldData/time_c"], [tc])
        push(st["Values"], [t])
        push(st["PartOffsets"], [self.steps])
        push(st["NumberOfParts"], [1])
        push(st["PointOffsets"], [start])
        push(st["CellOffsets"], [[start, 0, 0, 0]])
        push(st["ConnectivityIdOffsets"], [[start, 0, 0, 0]])
        push(st["FieldDataOffsets/time_c"], [self.steps])
        push(st["FieldDataSizes/time_c"], [[1, 1]])
        push(self.meta["time"], [t])
        push(self.meta["time_c"], [tc])
        self.steps += 1
        st.attrs["NSteps"] = np.int64(self.steps)
        self.last_t = t


def write_vtkhdf(path: Path, snapshots: list[tuple[float, dict]], problem) -> None:
    """Write ``snapshots`` [(t [s], fields from ``SPHModel.snapshot``)] to ``path`` (see the module docstring), at
    once: the file is built in memory and written when complete.

    ``problem`` (the run's :class:`tlsph.problem.build.Problem`, or None) gives t_c = L/c_e for the ``time_c``
    field data and the provenance attributes (case, config hash).
    """
    path = Path(path)
    snaps = sorted(((float(t), f) for t, f in snapshots), key=lambda s: s[0])
    if not snaps:
        raise ValueError("write_vtkhdf needs at least one snapshot")
    times = [t for t, _ in snaps]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise ValueError(f"snapshot times must be distinct; got {times}")
    with write_errors(path.parent, "cannot create the folder"):
        path.parent.mkdir(parents=True, exist_ok=True)
    with h5_file(path) as h5:
        layout = _Layout(h5, problem)
        for t, f in snaps:
            layout.append(t, f)


class ParticleStream:
    """particles.vtkhdf written step by step while a run goes (``output.snapshot_stride``): each :meth:`append`
    adds one frame to the resizable datasets of the file, so the frames are not held in memory.

    The file is written under a temporary name beside ``path`` (``.particles.vtkhdf.tmp-PID``, which a run
    that starts in the folder removes) and renamed by :meth:`finish`; leaving the ``with`` block without
    :meth:`finish` (an error, a crash) removes it, so a file under its final name is always complete. The bytes
    go to the disk by Python (:class:`tlsph.io.atomic.GuardedFile`): a full disk is a :class:`WriteError` from the
    :meth:`append` (or :meth:`finish`) that meets it, and HDF5 never sees a failed write.
    """

    def __init__(self, path: Path, problem):
        self.path = Path(path)
        self.tmp = self.path.with_name(f".{self.path.name}.tmp-{os.getpid()}")
        with write_errors(self.path.parent, "cannot create the folder"):
            self.path.parent.mkdir(parents=True, exist_ok=True)
        with write_errors(self.path):
            self._file = GuardedFile(self.tmp)
        self._h5: h5py.File | None = None
        self.done = False
        try:
            self._h5 = h5py.File(self._file, "w")
            self._layout = _Layout(self._h5, problem)
        except BaseException:
            self.__exit__()
            raise

    @property
    def frames(self) -> int:
        return self._layout.steps

    def append(self, t: float, fields: dict) -> None:
        """Add one frame (``t`` [s], after the last; fields as ``SPHModel.snapshot``)."""
        if self._h5 is None:
            raise ValueError(f"{self.path}: the stream is closed")
        self._layout.append(t, fields)
        self._raise_write_error()

    def _raise_write_error(self) -> None:
        e = self._file.error
        if e is not None:
            raise WriteError(f"cannot write {self.path}: {write_reason(e)}") from e

    def finish(self) -> Path | None:
        """Close the file and rename it to ``path``; returns ``path``, or None (and no file) when no frame was
        written."""
        if self._h5 is None:
            raise ValueError(f"{self.path}: the stream is closed")
        frames = self.frames
        self._close()
        if frames == 0:
            self._remove()
            return None
        try:
            self._raise_write_error()
            with write_errors(self.path):
                os.replace(self.tmp, self.path)
        except BaseException:
            self._remove()
            raise
        self.done = True
        return self.path

    def _close(self) -> None:
        h5, self._h5 = self._h5, None
        if h5 is not None:
            h5.close()  # cannot fail on a write: the GuardedFile keeps the error instead
        self._file.close()

    def _remove(self) -> None:
        with contextlib.suppress(OSError):
            self.tmp.unlink()

    def __enter__(self) -> "ParticleStream":
        return self

    def __exit__(self, *exc) -> bool:
        if not self.done:
            self._close()
            self._remove()
        return False


def read_vtkhdf(path: Path) -> list[tuple[float, dict]]:
    """Read a particles file back as [(t [s], fields)], every frame, with the snapshot keys of
    ``SPHModel.snapshot`` ("X", "u", "v", "eps" (n,3,3), "sigma" (n,3,3), "omega", "kappa", "U", "dissipated",
    "kind" int8) plus "points" (X + u as stored) and "time_c" (t / (L/c_e), a float). For a long file
    (``output.snapshot_stride``), :class:`tlsph.io.frames.ParticleFrames` reads frames one by one instead."""
    return list(ParticleFrames(path))


# -- an FE body's mesh: mesh.vtkhdf, a temporal UnstructuredGrid -------------------------------------------------------

MESH_POINT = {name: (f.key, f.components) for name, f in MESH_POINT_FIELDS.items()}
"""mesh.vtkhdf's point data: name in the file -> (snapshot key, components); units and meaning: MESH_POINT_FIELDS."""
MESH_CELL = {name: (f.key, f.components) for name, f in MESH_CELL_FIELDS.items()}
"""mesh.vtkhdf's cell data: name in the file -> (snapshot key, components); units and meaning: MESH_CELL_FIELDS."""
MESH_STATIC = ("reference_position",)  # point data stored once (the mesh does not move in the file)


def _dataset(g: h5py.Group, name: str, a, unit: str, dtype=None) -> h5py.Dataset:
    """A dataset of ``a`` (gzip when it holds 1024 values or more) with its ``units`` attribute."""
    a = np.ascontiguousarray(a if dtype is None else np.asarray(a, dtype=dtype))
    d = g.create_dataset(name, data=a, **(_COMPRESS if a.size >= 1024 else {}))
    d.attrs["units"] = unit
    return d


def write_mesh_vtkhdf(path: Path, points, cells, cell_type: str, frames: list[tuple[float, dict]],
                      problem) -> None:
    """Write an FE body's mesh and its fields at the output times, ``frames`` [(t [s], fields from
    :meth:`tlsph.fe.bodies.FEBodyModel.snapshot`)], to ``path`` as a VTKHDF temporal **UnstructuredGrid**
    (ParaView 5.12+: the times are its time steps, in seconds), built in memory and written when complete
    (:func:`tlsph.io.atomic.h5_file`: a failed write is a :class:`WriteError` and leaves no file).

    ``points`` (n, 2 or 3) the nodes' reference positions [mm], ``cells`` (m, k) their node indices, all of one
    meshio ``cell_type`` (:data:`tlsph.io.frames.VTK_CELL_TYPES`: triangle 5, quad 9, tetra 10, hexahedron 12;
    meshio's node order is VTK's for these). ``problem`` (the run's Problem, or None) gives t_c and the
    provenance, as for :func:`write_vtkhdf`.

    The mesh is static: stored once, in the reference configuration, and every step's offsets into it repeat 0
    (so the reader keeps one mesh); the displacement is point data (ParaView's Warp By Vector draws the deformed
    mesh). Layout (``S`` steps)::

        /VTKHDF                       attrs Version = [2, 2], Type = "UnstructuredGrid", Units, TimeUnit
            NumberOfPoints (1,) = n, NumberOfCells (1,) = m, NumberOfConnectivityIds (1,) = m k: one part
            Points (n, 3)             reference positions X [mm]
            Types (m,) uint8          the VTK cell type id
            Connectivity (m k,)       node indices, cell after cell; Offsets (m + 1,) = 0, k, 2k, ...
            PointData/displacement (S n, 3) [mm]; reference_position (n, 3) [mm], stored once
            CellData/<name> (S m,) or (S m, 9): see tlsph.io.frames.MESH_CELL_FIELDS
            FieldData/time_c (S,)     t / t_c
            Steps/                    attr NSteps = S; Values (S,) t [s]; PartOffsets, PointOffsets, CellOffsets,
                                      ConnectivityIdOffsets (S,) = 0; NumberOfParts (S,) = 1;
                                      PointDataOffsets/displacement (S,) = k n, .../reference_position = 0;
                                      CellDataOffsets/<name> (S,) = k m; FieldDataOffsets/time_c (S,) = k,
                                      FieldDataSizes/time_c (S, 2) = [1, 1]
        /tlsph                        attrs units, time_unit, t_c, case, config_hash, format, cell_type,
                                      point_fields, cell_fields; datasets time (S,) [s], time_c (S,)

    Every dataset has a ``units`` attribute. Read back by :class:`tlsph.io.frames.MeshFrames`
    (:func:`read_mesh_vtkhdf`: every frame at once).
    """
    path = Path(path)
    if cell_type not in VTK_CELL_TYPES:
        raise ValueError(f"write_mesh_vtkhdf: cell type {cell_type!r} is not one of {', '.join(VTK_CELL_TYPES)}")
    X = np.asarray(points, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] not in (2, 3):
        raise ValueError(f"write_mesh_vtkhdf: points have shape {X.shape}; expected (n, 2) or (n, 3)")
    if X.shape[1] == 2:
        X = np.column_stack([X, np.zeros(len(X))])
    C = np.asarray(cells, dtype=np.int64)
    if C.ndim != 2 or (C.size and (C.min() < 0 or C.max() >= len(X))):
        raise ValueError(f"write_mesh_vtkhdf: cells of shape {C.shape} do not index the {len(X)} points")
    snaps = sorted(((float(t), f) for t, f in frames), key=lambda s: s[0])
    if not snaps:
        raise ValueError("write_mesh_vtkhdf needs at least one frame")
    times = np.array([t for t, _ in snaps])
    if np.any(np.diff(times) <= 0):
        raise ValueError(f"mesh frame times must be distinct; got {times.tolist()}")
    n, (m, k), S = len(X), C.shape, len(snaps)
    point = {name: [_field(f, key, comps, n) for _, f in snaps] for name, (key, comps) in MESH_POINT.items()
             if name not in MESH_STATIC}
    cell = {name: [_field(f, key, comps, m) for _, f in snaps] for name, (key, comps) in MESH_CELL.items()}
    t_c = None if problem is None else float(problem.t_c)
    sc = getattr(problem, "scales", None)
    tc_unit = "L/c_e" if sc is None else sc.time_c_unit
    time_c = times / t_c if t_c else np.full(S, np.nan)
    with write_errors(path.parent, "cannot create the folder"):
        path.parent.mkdir(parents=True, exist_ok=True)
    with h5_file(path) as h5:
        root = h5.create_group("VTKHDF")
        root.attrs["Version"] = np.array(VERSION, dtype=np.int64)
        root.attrs.create("Type", np.bytes_("UnstructuredGrid"))
        root.attrs.create("Units", np.bytes_(UNITS))
        root.attrs.create("TimeUnit", np.bytes_("s"))
        mm = MESH_POINT_FIELDS["reference_position"].unit
        _dataset(root, "NumberOfPoints", [n], COUNT, np.int64)
        _dataset(root, "NumberOfCells", [m], COUNT, np.int64)
        _dataset(root, "NumberOfConnectivityIds", [m * k], COUNT, np.int64)
        _dataset(root, "Points", X, mm)
        _dataset(root, "Types", np.full(m, VTK_CELL_TYPES[cell_type]), COUNT, np.uint8)
        _dataset(root, "Connectivity", C.ravel(), COUNT)
        _dataset(root, "Offsets", np.arange(m + 1, dtype=np.int64) * k, COUNT)
        pd, cd = root.create_group("PointData"), root.create_group("CellData")
        _dataset(pd, "reference_position", X, mm)
        for name, arrays in point.items():
            _dataset(pd, name, np.concatenate(arrays), MESH_POINT_FIELDS[name].unit, np.float64)
        for name, arrays in cell.items():
            _dataset(cd, name, np.concatenate(arrays), MESH_CELL_FIELDS[name].unit, np.float64)
        _dataset(root.create_group("FieldData"), "time_c", time_c, tc_unit)
        st = root.create_group("Steps")
        st.attrs["NSteps"] = np.int64(S)
        steps = np.arange(S, dtype=np.int64)
        zeros = np.zeros(S, dtype=np.int64)
        _dataset(st, "Values", times, "s")
        for name in ("PartOffsets", "PointOffsets", "CellOffsets", "ConnectivityIdOffsets"):
            _dataset(st, name, zeros, COUNT)  # the one mesh serves every step
        _dataset(st, "NumberOfParts", np.ones(S, dtype=np.int64), COUNT)
        pdo, cdo = st.create_group("PointDataOffsets"), st.create_group("CellDataOffsets")
        _dataset(pdo, "reference_position", zeros, COUNT)
        for name in point:
            _dataset(pdo, name, steps * n, COUNT)
        for name in cell:
            _dataset(cdo, name, steps * m, COUNT)
        _dataset(st.create_group("FieldDataOffsets"), "time_c", steps, COUNT)
        _dataset(st.create_group("FieldDataSizes"), "time_c", np.ones((S, 2), dtype=np.int64), COUNT)
        meta = h5.create_group("tlsph")
        meta.attrs["format"] = "tlsph mesh: VTKHDF temporal UnstructuredGrid, the mesh static (reference positions)"
        meta.attrs["units"] = UNITS
        meta.attrs["time_unit"] = f"s (Steps/Values); FieldData/time_c in {tc_unit}"
        meta.attrs["t_c"] = t_c if t_c else np.nan
        meta.attrs["cell_type"] = cell_type
        meta.attrs["point_fields"] = ", ".join(f"{k} <- {v[0]}" for k, v in MESH_POINT.items())
        meta.attrs["cell_fields"] = ", ".join(f"{k} <- {v[0]}" for k, v in MESH_CELL.items())
        if problem is not None:
            meta.attrs["case"] = str(problem.case or "")
            meta.attrs["config_hash"] = str(problem.config_hash or "")
        _dataset(meta, "time", times, "s")
        _dataset(meta, "time_c", time_c, tc_unit)


def read_mesh_vtkhdf(path: Path) -> list[tuple[float, dict]]:
    """Read a mesh file back as [(t [s], fields)], every frame, keyed as :meth:`FEBodyModel.snapshot` ("X", "u",
    "omega", "sigma" (m,3,3), "eps" (m,3,3), "mises", "kappa", "U", "dissipated") plus "time_c";
    :class:`tlsph.io.frames.MeshFrames` reads them one by one (and gives the mesh: points, cells, cell_type)."""
    return list(MeshFrames(path))
