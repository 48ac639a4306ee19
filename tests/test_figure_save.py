"""One atomic save for every figure (tlsph.io.figure.save_figure): a write that fails (a full disk) leaves neither
the figure nor a temporary, and says which file; the files it writes are the figure's bytes as matplotlib makes
them."""

from __future__ import annotations

import errno
import io

import pytest
from matplotlib.figure import Figure

from tlsph.errors import InputError, WriteError
from tlsph.io import figure as style
from tlsph.viz import view


def _fig() -> Figure:
    fig = Figure(figsize=(3, 2))
    fig.add_subplot().plot([0, 1], [1, 0])
    return fig


def test_a_failed_write_leaves_nothing(tmp_path, monkeypatch):
    fig = _fig()
    real = Figure.savefig

    def full_disk(self, fname, *a, **k):
        real(self, fname, *a, **k)  # the bytes reach the temporary, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", full_disk)
    with pytest.raises(WriteError, match="no space left on device") as e:
        style.save_figure(fig, tmp_path / "a.png", also=("pdf",))
    assert "a.png" in str(e.value)
    with pytest.raises(WriteError, match="no space left on device"):  # the disk's failure: exit 1, not a bad --out
        view.save(fig, tmp_path / "b.svg")
    assert list(tmp_path.iterdir()) == []


def test_a_path_that_cannot_be_written_is_a_bad_out(tmp_path):
    """A figure path under a file (not a folder) names --out (exit 2); the disk is not at fault."""
    (tmp_path / "f").write_text("")
    with pytest.raises(InputError, match="--out"):
        view.save(_fig(), tmp_path / "f" / "b.png")
    assert [p.name for p in tmp_path.iterdir()] == ["f"]


def test_the_saved_bytes_are_matplotlibs(tmp_path):
    fig = _fig()
    path = style.save_figure(fig, tmp_path / "a.png", also=("svg",))
    buf = io.BytesIO()
    fig.savefig(buf, dpi=style.DPI, format="png")
    assert path.read_bytes() == buf.getvalue()
    assert (tmp_path / "a.svg").read_text().startswith("<?xml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "a.svg"]
