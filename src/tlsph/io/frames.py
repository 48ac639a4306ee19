"""The particle and mesh frames of a run folder: ``particles.vtkhdf`` (2D/3D SPH) and ``mesh.vtkhdf`` (an FE body),
their fields (name in the file, snapshot key, components, unit, meaning) and their lazy readers
(:class:`ParticleFrames`, :class:`MeshFrames`). The files are written by :mod:`tlsph.io.vtk`; a frame is read
from the file when it is used, so a long animation costs no memory until then.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

PARTICLES_FILE = "particles.vtkhdf"  # the particle file of a 2D/3D SPH run (tlsph.io.vtk)
MESH_FILE = "mesh.vtkhdf"  # the mesh file of an FE body's run (tlsph.io.vtk)


@dataclass(frozen=True)
class ParticleField:
    """A point-data array of particles.vtkhdf: the snapshot key it holds (``SPHModel.snapshot``), its number of
    components (9: a tensor, row-major xx, xy, xz, yx, ...), its unit and what it is."""

    key: str
    components: int
    unit: str
    meaning: str


PARTICLE_FIELDS: dict[str, ParticleField] = {
    "displacement": ParticleField("u", 3, "mm", "displacement u = x - X (x the current position)"),
    "velocity": ParticleField("v", 3, "mm/s", "velocity v^n at the time of the step (the mean of v^(n-1/2) "
                              "and v^(n+1/2))"),
    "strain": ParticleField("eps", 9, "-", "small strain sym(F) - I of the material update, a tensor"),
    "stress": ParticleField("sigma", 9, "MPa", "Cauchy stress of the material update (damage included), a tensor"),
    "damage": ParticleField("omega", 1, "-", "damage omega, 0 (intact) to 1 (broken)"),
    "kappa": ParticleField("kappa", 1, "-", "history variable of the damage law: the largest driving strain "
                           "reached"),
    "energy_density_elastic": ParticleField("U", 1, "mJ/mm^3", "stored elastic energy density U = 1/2 sigma : eps"),
    "energy_density_dissipated": ParticleField("dissipated", 1, "mJ/mm^3", "energy density dissipated by damage: "
                                               "the stress work density minus U"),
    "kind": ParticleField("kind", 1, "-", "0 free particle, 1 driven at x = -L (moves at -v), 2 driven at x = +L "
                          "(moves at +v)"),
    "reference_position": ParticleField("X", 3, "mm", "reference (initial) position X"),
}
"""The particle fields of particles.vtkhdf by their name in the file (``/VTKHDF/PointData/<name>``)."""

MESH_POINT_FIELDS: dict[str, ParticleField] = {
    "displacement": ParticleField("u", 3, "mm", "displacement u = x - X of the node (x the current position)"),
    "reference_position": ParticleField("X", 3, "mm", "reference (initial) position X of the node: the mesh's "
                                        "points"),
}
"""The node fields of mesh.vtkhdf by their name in the file (``/VTKHDF/PointData/<name>``), keyed as
:meth:`tlsph.fe.bodies.FEBodyModel.snapshot` gives them."""
MESH_CELL_FIELDS: dict[str, ParticleField] = {
    "damage": ParticleField("omega", 1, "-", "damage omega of the cell, 0 (intact) to 1 (broken)"),
    **{k: PARTICLE_FIELDS[k] for k in ("stress", "strain")},  # (the material's fields: the particles' entries)
    "von_mises": ParticleField("mises", 1, "MPa", "von Mises stress sqrt(3/2 s' : s') of the cell's stress"),
    **{k: PARTICLE_FIELDS[k] for k in ("kappa", "energy_density_elastic", "energy_density_dissipated")},
}
"""The cell fields of mesh.vtkhdf by their name in the file (``/VTKHDF/CellData/<name>``): one value per cell
(the mean over its integration points; tri3 and quad4 have one)."""
VTK_CELL_TYPES = {"triangle": 5, "quad": 9, "tetra": 10, "hexahedron": 12}
"""VTK's cell type id of each meshio cell type (``/VTKHDF/Types`` of mesh.vtkhdf); node order: meshio's is VTK's
for these linear cells."""


class ParticleFrames(Sequence):
    """The particle frames of a particles.vtkhdf file, read lazily: a sequence of (t [s], fields), fields as
    ``SPHModel.snapshot`` ("X", "u", "v", "eps" (n,3,3), "sigma" (n,3,3), "omega", "kappa", "U",
    "dissipated", "kind" int8) plus "points" (X + u as stored) and "time_c" (t / (L/c_e)).

    Nothing is read when it is made; the first use reads the file's index (a few numbers per frame), and each
    frame is read from the file when it is asked for (``frames[k]``; ``list(frames)`` reads them all), so a
    long animation (``output.snapshot_stride``) costs no memory until its frames are used. ``times_c``, when
    given, keeps only the frames at those times [L/c_e] (to 1e-9): the output times, which is what
    :func:`tlsph.io.folder.load_result` gives as ``Result.snapshots``; :meth:`all_frames` gives every frame.
    """

    def __init__(self, path: str | Path, times_c: Sequence[float] | None = None):
        self.path = Path(path)
        self.times_c = None if times_c is None else sorted(float(t) for t in times_c)
        self._index: dict[str, Any] | None = None

    def all_frames(self) -> "ParticleFrames":
        """Every frame of the file (the output times and those of ``output.snapshot_stride``)."""
        return ParticleFrames(self.path)

    def _idx(self) -> dict[str, Any]:
        if self._index is None:
            with h5py.File(self.path, "r") as h5:
                root = h5["VTKHDF"]
                st = root["Steps"]
                S = int(st.attrs["NSteps"])
                ix = {"times": st["Values"][()], "n": root["NumberOfPoints"][()], "parts": st["PartOffsets"][()],
                      "points": st["PointOffsets"][()],
                      "time_c": root["FieldData/time_c"][()] if "FieldData/time_c" in root else np.full(S, np.nan),
                      "fdo": st["FieldDataOffsets/time_c"][()] if "FieldDataOffsets/time_c" in st else np.arange(S),
                      "offsets": {name: st[f"PointDataOffsets/{name}"][()] for name in PARTICLE_FIELDS}}
            keep = list(range(S))
            if self.times_c is not None:
                tc = ix["time_c"][ix["fdo"]]
                keep = [k for k in keep if any(abs(tc[k] - t) < 1e-9 for t in self.times_c)]
            ix["keep"] = keep
            self._index = ix
        return self._index

    def __len__(self) -> int:
        return len(self._idx()["keep"])

    @property
    def times(self) -> np.ndarray:
        """t [s] of each frame."""
        ix = self._idx()
        return np.asarray(ix["times"][ix["keep"]], dtype=float)

    def __getitem__(self, i):
        keep = self._idx()["keep"]
        if isinstance(i, slice):
            return [self._read(k) for k in keep[i]]
        return self._read(keep[i])

    def __iter__(self):
        for k in self._idx()["keep"]:
            yield self._read(k)

    def _read(self, k: int) -> tuple[float, dict[str, Any]]:
        ix = self._idx()
        with h5py.File(self.path, "r") as h5:
            root = h5["VTKHDF"]
            n = int(ix["n"][ix["parts"][k]])
            p0 = int(ix["points"][k])
            f: dict[str, Any] = {"points": root["Points"][p0:p0 + n]}
            for name, pf in PARTICLE_FIELDS.items():
                o = int(ix["offsets"][name][k])
                a = root[f"PointData/{name}"][o:o + n]
                if pf.components == 9:
                    a = a.reshape(n, 3, 3)
                if pf.key == "kind":
                    a = a.astype(np.int8)
                f[pf.key] = a
        f["time_c"] = float(ix["time_c"][ix["fdo"][k]])
        return float(ix["times"][k]), f

    def __repr__(self) -> str:
        return f"<ParticleFrames {self.path}{'' if self._index is None else f': {len(self)} frames'}>"


def _cell_type(h5: h5py.File, root: h5py.Group) -> str:
    """meshio's name of a mesh file's cells: /tlsph's ``cell_type``, else from the first VTK type id."""
    name = h5["tlsph"].attrs.get("cell_type") if "tlsph" in h5 else None
    if name:
        return name.decode() if isinstance(name, bytes) else str(name)
    ids = {v: k for k, v in VTK_CELL_TYPES.items()}
    types = root["Types"]
    return ids.get(int(types[0]), f"VTK type {int(types[0])}") if types.shape[0] else ""


class MeshFrames(Sequence):
    """The frames of an FE body's mesh.vtkhdf, read lazily: a sequence of (t [s], fields), fields as
    :meth:`tlsph.fe.bodies.FEBodyModel.snapshot` (nodes: "X" (n,3), "u" (n,3) [mm]; cells: "omega", "sigma"
    (m,3,3) [MPa], "eps" (m,3,3), "mises" [MPa], "kappa", "U", "dissipated" [mJ/mm^3]) plus "time_c" (t / t_c).

    The mesh is static: :attr:`points` (n, 3) [mm], :attr:`cells` (m, k) node indices and :attr:`cell_type`
    (meshio's name: "triangle", "quad"), read once. Nothing is read when it is made; each frame is read when it
    is asked for (``frames[k]``; ``list(frames)`` reads them all)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._index: dict[str, Any] | None = None

    def _idx(self) -> dict[str, Any]:
        if self._index is None:
            with h5py.File(self.path, "r") as h5:
                root = h5["VTKHDF"]
                st = root["Steps"]
                S = int(st.attrs["NSteps"])
                n, m = int(root["NumberOfPoints"][0]), int(root["NumberOfCells"][0])
                off = root["Offsets"][: m + 1]
                conn = root["Connectivity"][()]
                k = int(off[1] - off[0]) if m else 0
                if m and not np.all(np.diff(off) == k):
                    raise ValueError(f"{self.path}: cells of several sizes; a tlsph mesh has one cell type")
                cells = conn[off[0]:off[0] + m * k].reshape(m, k)
                ix = {"S": S, "n": n, "m": m, "points": root["Points"][()], "cells": cells,
                      "types": root["Types"][()], "times": st["Values"][()],
                      "time_c": root["FieldData/time_c"][()] if "FieldData/time_c" in root else np.full(S, np.nan),
                      "cell_type": _cell_type(h5, root),
                      "point_offsets": {name: st[f"PointDataOffsets/{name}"][()] for name in MESH_POINT_FIELDS},
                      "cell_offsets": {name: st[f"CellDataOffsets/{name}"][()] for name in MESH_CELL_FIELDS}}
            self._index = ix
        return self._index

    @property
    def points(self) -> np.ndarray:
        """The nodes' reference positions (n, 3) [mm]."""
        return self._idx()["points"]

    @property
    def cells(self) -> np.ndarray:
        """The cells' node indices (m, k)."""
        return self._idx()["cells"]

    @property
    def cell_type(self) -> str:
        """meshio's name of the cells ("triangle", "quad")."""
        return self._idx()["cell_type"]

    def __len__(self) -> int:
        return self._idx()["S"]

    @property
    def times(self) -> np.ndarray:
        """t [s] of each frame."""
        return np.asarray(self._idx()["times"], dtype=float)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._read(k) for k in range(len(self))[i]]
        k = range(len(self))[i]  # negative indices; an IndexError past the end
        return self._read(k)

    def __iter__(self):
        for k in range(len(self)):
            yield self._read(k)

    def _read(self, k: int) -> tuple[float, dict[str, Any]]:
        ix = self._idx()
        f: dict[str, Any] = {}
        with h5py.File(self.path, "r") as h5:
            root = h5["VTKHDF"]
            for group, table, count, offsets in (("PointData", MESH_POINT_FIELDS, ix["n"], ix["point_offsets"]),
                                                 ("CellData", MESH_CELL_FIELDS, ix["m"], ix["cell_offsets"])):
                for name, fd in table.items():
                    o = int(offsets[name][k])
                    a = root[f"{group}/{name}"][o:o + count]
                    f[fd.key] = a.reshape(count, 3, 3) if fd.components == 9 else a
        f["time_c"] = float(ix["time_c"][k])
        return float(ix["times"][k]), f

    def __repr__(self) -> str:
        return f"<MeshFrames {self.path}{'' if self._index is None else f': {len(self)} frames'}>"

