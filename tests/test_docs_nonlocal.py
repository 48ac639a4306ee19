"""docs/nonlocal.md: its generated tables are what the code computes now (objectivity, dissipation against l, the
shipped mapping), and the bars they document hold."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tlsph.paper import nonlocal_study as ns

DOC = Path(__file__).resolve().parents[1] / "docs" / "nonlocal.md"


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_generated_tables_are_current():
    assert ns.generated_block(DOC.read_text()) == ns.markdown(), (
        "docs/nonlocal.md is stale: python -c \"import tlsph.paper.nonlocal_study as s; s.update('docs/nonlocal.md')\"")


def test_dissipation_grows_linearly_with_l():
    s = ns.dissipation_vs_length()
    assert np.all(np.diff(s["D"]) > 0)
    fit = np.polyval([s["slope"], s["intercept"]], s["l"])
    assert np.max(np.abs(fit - s["D"]) / np.asarray(s["D"])) < 0.05
    assert 1.0 < s["slope_over_g"] < 10.0
