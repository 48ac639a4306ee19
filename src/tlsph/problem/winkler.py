"""Winkler's L-shaped concrete panel: the measured load-displacement curve the ``lpanel-*`` cases are compared with.

Test series A of B. Winkler's dissertation (Universitaet Innsbruck, 2001), Abb. 7.12: the load F [N] on the loaded
strip (y = 250 mm, 470 <= x <= 500 mm, thickness 100 mm) against its vertical displacement u [mm], 32 points
digitised in the public repository PSAAPGroupLinder/lShapedPanelBenchmark (``experimental/``), shipped as
``tlsph/data/winkler_series_a.csv`` with that source in its header (shared/data/lpanel/README.md). Peak 7219 N at
u = 0.2078 mm. The test set-up is softer than the panel (the initial slope, about 41 kN/mm, is well below the elastic
panel's 60 kN/mm): compare peak loads; the displacement at the peak is a fact of the set-up, not of the concrete.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

SERIES_A = Path(__file__).resolve().parents[1] / "data" / "winkler_series_a.csv"
"""The packaged CSV: ``#`` lines (title and source), the header ``u_mm,F_N``, then the points."""


@dataclass(frozen=True, eq=False)
class Measured:
    """A measured load-displacement curve: displacement ``u`` [mm], force ``F`` [N] (both (k,)), the ``source``
    lines of its file and a ``label`` for plots."""

    u: np.ndarray
    F: np.ndarray
    source: tuple[str, ...]
    label: str

    @property
    def peak(self) -> tuple[float, float]:
        """(u [mm], F [N]) at the largest force."""
        k = int(np.argmax(self.F))
        return float(self.u[k]), float(self.F[k])


@cache
def series_a() -> Measured:
    """Winkler's test series A (module docstring), read from the packaged CSV once per process."""
    lines = SERIES_A.read_text(encoding="utf-8").splitlines()
    source = tuple(line.lstrip("# ").rstrip() for line in lines if line.startswith("#"))
    rows = [line for line in lines if line and not line.startswith("#")]
    if rows[0].replace(" ", "") != "u_mm,F_N":
        raise ValueError(f"{SERIES_A}: header {rows[0]!r}, expected 'u_mm,F_N'")
    data = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
    u, F = data[:, 0], data[:, 1]
    u.flags.writeable = F.flags.writeable = False
    return Measured(u, F, source, "Winkler (2001), test series A (measured)")


__all__ = ["SERIES_A", "Measured", "series_a"]
