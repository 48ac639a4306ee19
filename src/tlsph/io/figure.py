"""The one way tlsph makes a figure and writes it: :func:`figure` (a ``matplotlib.figure.Figure`` without pyplot,
in the constrained layout) and :func:`save_figure` (every figure file written atomically, PDF and SVG with fixed
metadata so that the same figure gives the same bytes), at :data:`DPI`. The figure style (labels, zoom, grid) is
:mod:`tlsph.viz.style`; this sits in io/ because writing a figure is one of the writes a crash or a full disk must
not leave half-done, and because the Result's notebook view (:mod:`tlsph.io.result`) draws with it too.

matplotlib is imported where a figure is made or written, so that the modules which may draw (the sweep driver,
the Result) start without it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from tlsph.io.atomic import atomic_path, write_errors

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 150
FORMATS = ("png", "pdf", "svg")  # what a figure is written as: PNG always; pdf or svg also, beside it

# metadata without dates, so that the same figure gives the same bytes
_META = {"png": None, "pdf": {"CreationDate": None, "ModDate": None}, "svg": {"Date": None}}


def figure(width: float, height: float, cls: type | None = None, dpi: float | None = DPI) -> Figure:
    """A figure ``width`` x ``height`` inches in the constrained layout, without pyplot (drawn by the Agg canvas
    when it is saved); ``cls`` a Figure subclass (default :class:`matplotlib.figure.Figure`), ``dpi`` None:
    matplotlib's default."""
    from matplotlib.figure import Figure  # here only: see the module docstring

    return (cls or Figure)(figsize=(width, height), dpi=dpi, layout="constrained")


def save_figure(fig: Figure, path: str | Path, dpi: float | None = DPI, also: tuple[str, ...] = ()) -> Path:
    """The one way tlsph writes a figure: ``path`` in the format of its suffix (at ``dpi``), and beside it each
    format of ``also`` (pdf, svg: with the fixed metadata that makes them reproducible), each file under a
    temporary name renamed when it is complete, so that a crash or a full disk leaves no figure half-written (a
    :class:`~tlsph.errors.WriteError` naming the file)."""
    from matplotlib import rc_context  # here only: see the module docstring

    path = Path(path)
    with write_errors(path.parent, "cannot create the folder"):
        path.parent.mkdir(parents=True, exist_ok=True)
    with rc_context({"svg.hashsalt": "tlsph", "pdf.compression": 9}):
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".").lower() or "png")
        for fmt in also:
            with atomic_path(path.with_suffix("." + fmt)) as tmp:
                fig.savefig(tmp, format=fmt, metadata=_META[fmt])
    return path
