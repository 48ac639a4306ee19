"""Numba set-up shared by every compiled kernel; imported before any of them runs.

Threading layer: numba's default here is ``workqueue``, whose parallel-region launch costs ~180 microseconds on
this kind of 2-core VM, against ~10 for the OpenMP layer (GNU libgomp). A time step launches about a dozen
parallel regions, so for the paper's 3D bar the default layer alone cost as much as the physics. We select
``omp`` when it loads, unless the user chose a layer with NUMBA_THREADING_LAYER. GNU OpenMP is not fork-safe:
code that runs several solvers at once uses processes started by "spawn", never "fork".
"""

from __future__ import annotations

import contextlib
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


_requested: int | None = None  # the numba thread count the user asked for (``--threads``), None: nobody asked


def request_threads(n: int | None) -> None:
    """Ask for ``n`` numba threads (capped at NUMBA_NUM_THREADS) and apply it now; ``None`` forgets the request.

    An explicit request wins over the automatic one-thread choice for small problems
    (:func:`tlsph.driver.runner.threads`)."""
    global _requested
    _requested = None if n is None else max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    if _requested is not None:
        numba.set_num_threads(_requested)


def requested_threads() -> int | None:
    """The numba thread count asked for with :func:`request_threads` (None if nobody asked)."""
    return _requested


@contextlib.contextmanager
def slp_vectorised():
    """Compile the kernels first called inside with LLVM's SLP vectoriser on (numba leaves it off by default).

    The SLP vectoriser packs the independent scalar operations of one loop iteration into vector instructions;
    :func:`tlsph.sph.equations.stress_forces` is written for it. Only compilation reads the setting (it does not
    change code compiled before, nor code loaded from numba's cache), so a kernel called inside this context is
    compiled with it, whichever call compiles it first, and other kernels keep numba's default. Restored on exit.
    """
    old = numba.config.SLP_VECTORIZE
    numba.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = old
