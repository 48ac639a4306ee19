"""The particles and their fields at the output times, as one VTKHDF file for ParaView (``particles.vtkhdf``).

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
        FieldData/time_c (S,)    t / (L/c_e) at each step (the reader adds its own "Time" [s])
        CellData/                empty
        Steps/                   attr NSteps = S
            Values (S,)          t [s]
            PartOffsets (S,) = k, NumberOfParts (S,) = 1, PointOffsets (S,) = sum_{j<k} n_j,
            CellOffsets (S, 4), ConnectivityIdOffsets (S, 4): Vertices column sum_{j<k} n_j, others 0
            PointDataOffsets/<name> (S,), FieldDataOffsets/<name> (S,) = k, FieldDataSizes/<name> (S, 2) = [1, 1]
    /tlsph                       attrs units, time_unit, t_c [s], case, config_hash, format (outside VTKHDF: ignored
                                 by VTK, read by :func:`read_vtkhdf`)

Tensors (strain, Cauchy stress) are 9 components, row-major (xx, xy, xz, yx, ...), as VTK expects. Units: mm, tonne,
s, N, MPa, mJ (energy densities in mJ/mm^3 = MPa). The file is built in memory and written under a temporary name,
renamed when complete (:func:`tlsph.results.h5_file`); a failed write (a full disk) raises
:class:`tlsph.errors.WriteError` and leaves no temporary file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import h5py
import numpy as np

from tlsph.config import derive
from tlsph.results import h5_file, write_errors

VERSION = (2, 2)  # VTKHDF 2.0: temporal PolyData; 2.2: data outside /VTKHDF officially ignored
UNITS = "mm, tonne, s, N, MPa, mJ"
TOPOLOGIES = ("Vertices", "Lines", "Polygons", "Strips")  # the order of the CellOffsets columns

# point-data name in the file -> (snapshot key, number of components)
POINT_FIELDS: dict[str, tuple[str, int]] = {
    "displacement": ("u", 3),
    "velocity": ("v", 3),
    "strain": ("eps", 9),
    "stress": ("sigma", 9),
    "damage": ("omega", 1),
    "kappa": ("kappa", 1),
    "energy_density_elastic": ("U", 1),
    "energy_density_dissipated": ("dissipated", 1),
    "kind": ("kind", 1),
    "reference_position": ("X", 3),
}
STATIC_CANDIDATES = ("reference_position", "kind")  # stored once when equal at every step
_COMPRESS: dict[str, Any] = {"compression": "gzip", "compression_opts": 4, "shuffle": True}


def _t_c(cfg) -> float | None:
    if cfg is None:
        return None

    return float(derive(cfg).t_c)


def _field(fields: dict, key: str, comps: int, n: int) -> np.ndarray:
    a = np.asarray(fields[key])
    shape = (n,) if comps == 1 else (n, comps)
    if a.size != n * comps:
        raise ValueError(f"snapshot field {key!r} has shape {a.shape}; expected {n} x {comps}")
    return np.ascontiguousarray(a.reshape(shape))


def _dset(g: h5py.Group, name: str, data: np.ndarray, compress: bool = False) -> h5py.Dataset:
    data = np.asarray(data)
    opts = _COMPRESS if (compress and data.size >= 1024) else {}
    return g.create_dataset(name, data=data, **opts)


def write_vtkhdf(path: Path, snapshots: list[tuple[float, dict]], cfg) -> None:
    """Write ``snapshots`` [(t [s], fields from ``SPHModel.snapshot``)] to ``path`` (see the module docstring).

    ``cfg`` (a :class:`tlsph.config.Config`, or None) gives t_c = L/c_e for the ``time_c`` field data and the
    provenance attributes.
    """
    path = Path(path)
    snaps = sorted(((float(t), f) for t, f in snapshots), key=lambda s: s[0])
    if not snaps:
        raise ValueError("write_vtkhdf needs at least one snapshot")
    times = np.array([t for t, _ in snaps], dtype=np.float64)
    if np.any(np.diff(times) <= 0):
        raise ValueError(f"snapshot times must be distinct; got {times.tolist()}")
    t_c = _t_c(cfg)
    time_c = times / t_c if t_c else np.full(len(times), np.nan)
    ns = np.array([len(np.asarray(f["X"])) for _, f in snaps], dtype=np.int64)
    S = len(snaps)
    starts = np.concatenate([[0], np.cumsum(ns)[:-1]]).astype(np.int64)

    arrays: dict[str, list[np.ndarray]] = {name: [] for name in POINT_FIELDS}
    points = []
    for (_, f), n in zip(snaps, ns):
        for name, (key, comps) in POINT_FIELDS.items():
            arrays[name].append(_field(f, key, comps, int(n)))
        points.append(np.asarray(arrays["reference_position"][-1], dtype=np.float64)
                      + np.asarray(arrays["displacement"][-1], dtype=np.float64))
    static = {name for name in STATIC_CANDIDATES
              if all(a.shape == arrays[name][0].shape and np.array_equal(a, arrays[name][0]) for a in arrays[name])}

    with write_errors(path.parent, "cannot create the folder"):
        path.parent.mkdir(parents=True, exist_ok=True)
    with h5_file(path) as h5:
        root = h5.create_group("VTKHDF")
        root.attrs["Version"] = np.array(VERSION, dtype=np.int64)
        root.attrs.create("Type", np.bytes_("PolyData"))  # fixed-length ASCII, as VTK writes it
        root.attrs.create("Units", np.bytes_(UNITS))
        root.attrs.create("TimeUnit", np.bytes_("s"))

        _dset(root, "NumberOfPoints", ns)
        _dset(root, "Points", np.concatenate(points), compress=True)
        verts = root.create_group("Vertices")
        _dset(verts, "NumberOfCells", ns)
        _dset(verts, "NumberOfConnectivityIds", ns)
        _dset(verts, "Connectivity", np.concatenate([np.arange(n, dtype=np.int64) for n in ns]), compress=True)
        _dset(verts, "Offsets", np.concatenate([np.arange(n + 1, dtype=np.int64) for n in ns]), compress=True)
        for topo in TOPOLOGIES[1:]:
            g = root.create_group(topo)
            _dset(g, "NumberOfCells", np.zeros(S, dtype=np.int64))
            _dset(g, "NumberOfConnectivityIds", np.zeros(S, dtype=np.int64))
            _dset(g, "Connectivity", np.zeros(0, dtype=np.int64))
            _dset(g, "Offsets", np.zeros(S, dtype=np.int64))

        pd = root.create_group("PointData")
        for name, parts in arrays.items():
            data = parts[0] if name in static else np.concatenate(parts)
            if name == "kind":
                data = data.astype(np.int32)  # 8-bit arrays come out as (signed) char in VTK: keep it numeric
            _dset(pd, name, data, compress=True)
        root.create_group("CellData")
        fd = root.create_group("FieldData")
        _dset(fd, "time_c", time_c)

        st = root.create_group("Steps")
        st.attrs["NSteps"] = np.int64(S)
        _dset(st, "Values", times)
        _dset(st, "PartOffsets", np.arange(S, dtype=np.int64))
        _dset(st, "NumberOfParts", np.ones(S, dtype=np.int64))
        _dset(st, "PointOffsets", starts)
        topo_offsets = np.zeros((S, len(TOPOLOGIES)), dtype=np.int64)
        topo_offsets[:, 0] = starts
        _dset(st, "CellOffsets", topo_offsets)
        _dset(st, "ConnectivityIdOffsets", topo_offsets)
        pdo = st.create_group("PointDataOffsets")
        for name in arrays:
            _dset(pdo, name, np.zeros(S, dtype=np.int64) if name in static else starts)
        st.create_group("CellDataOffsets")
        fdo = st.create_group("FieldDataOffsets")
        fds = st.create_group("FieldDataSizes")
        _dset(fdo, "time_c", np.arange(S, dtype=np.int64))
        _dset(fds, "time_c", np.ones((S, 2), dtype=np.int64))  # 1 component, 1 tuple per step

        meta = h5.create_group("tlsph")
        meta.attrs["format"] = "tlsph particles: VTKHDF temporal PolyData, one vertex per particle"
        meta.attrs["units"] = UNITS
        meta.attrs["time_unit"] = "s (Steps/Values); FieldData/time_c in L/c_e"
        meta.attrs["t_c"] = t_c if t_c else np.nan
        meta.attrs["point_fields"] = ", ".join(f"{k} <- {v[0]}" for k, v in POINT_FIELDS.items())
        if cfg is not None:
            meta.attrs["case"] = str(getattr(cfg, "case", None) or "")
            meta.attrs["config_hash"] = str(getattr(cfg, "hash", "") or "")
        _dset(meta, "time", times)
        _dset(meta, "time_c", time_c)


def read_vtkhdf(path: Path) -> list[tuple[float, dict]]:
    """Read a file from :func:`write_vtkhdf` back as [(t [s], fields)], with the snapshot keys of
    ``SPHModel.snapshot`` ("X", "u", "v", "eps" (n,3,3), "sigma" (n,3,3), "omega", "kappa", "U", "dissipated",
    "kind" int8) plus "points" (X + u as stored) and "time_c" (t / (L/c_e), a float)."""
    out: list[tuple[float, dict]] = []
    with h5py.File(Path(path), "r") as h5:
        root = h5["VTKHDF"]
        st = root["Steps"]
        S = int(st.attrs["NSteps"])
        times = st["Values"][()]
        n_pts = root["NumberOfPoints"][()]
        parts = st["PartOffsets"][()]
        p_off = st["PointOffsets"][()]
        time_c = root["FieldData/time_c"][()] if "FieldData/time_c" in root else np.full(S, np.nan)
        fdo = st["FieldDataOffsets/time_c"][()] if "FieldDataOffsets/time_c" in st else np.arange(S)
        for k in range(S):
            n = int(n_pts[parts[k]])
            f: dict[str, Any] = {"points": root["Points"][p_off[k]:p_off[k] + n]}
            for name, (key, comps) in POINT_FIELDS.items():
                o = int(st[f"PointDataOffsets/{name}"][k])
                a = root[f"PointData/{name}"][o:o + n]
                if comps == 9:
                    a = a.reshape(n, 3, 3)
                if key == "kind":
                    a = a.astype(np.int8)
                f[key] = a
            f["time_c"] = float(time_c[fdo[k]])
            out.append((float(times[k]), f))
    return out
