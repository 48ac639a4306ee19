"""Numba set-up shared by every compiled kernel; imported before any of them runs.

Threading layer: numba's default here is ``workqueue``, whose parallel-region launch costs ~180 microseconds on
this kind of 2-core VM, against ~10 for the OpenMP layer (GNU libgomp). A time step launches about a dozen
parallel regions, so for the paper's 3D bar the default layer alone cost as much as the physics. We select
``omp`` when it loads, unless the user chose a layer with NUMBA_THREADING_LAYER. GNU OpenMP is not fork-safe:
code that runs several solvers at once uses processes started by "spawn", never "fork".
"""

from __future__ import annotations

import os

import numba


def _choose_layer() -> str:
    if "NUMBA_THREADING_LAYER" in os.environ:
        return os.environ["NUMBA_THREADING_LAYER"]
    try:
        from numba.np.ufunc import omppool  # noqa: F401
    except ImportError:
        return numba.config.THREADING_LAYER
    numba.config.THREADING_LAYER = "omp"
    return "omp"


THREADING_LAYER = _choose_layer()
