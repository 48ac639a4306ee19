"""The exact-solution figures (the paper's Figures 3-6) are written and non-trivial."""

from tlsph.config import load_config
from tlsph.viz.plots import exact_figures


def test_exact_figures(tmp_path):
    paths = exact_figures(tmp_path)
    assert [p.name for p in paths] == ["exact_u.png", "exact_eps.png", "exact_sigma.png", "exact_energies.png"]
    for p in paths:
        assert p.parent == tmp_path and p.is_file()
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert p.stat().st_size > 10_000, p


def test_exact_figures_elastic_material(tmp_path):
    """An elastic config (no eps_i): the softening curves are still drawn, no initiation line; no error."""
    paths = exact_figures(tmp_path / "el", load_config("fe-101", {"material.model": "elastic"}), t_over_tc=1.2)
    assert all(p.stat().st_size > 10_000 for p in paths)
