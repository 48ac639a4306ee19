"""Issue 28, item 7: the report's "Every run" tables fit the page (no 22-column table), name the FE runs by their
case at each velocity, and the verdict legend and quick-mode captions say what the page shows."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from tlsph.paper import report
from tlsph.plan.paper import DEFAULT, PAPER


def _run(method: str, h: float | None, n: int) -> SimpleNamespace:
    s = {"method": method, "h": h, "dp": 1.0 + n / 1000, "lambda": 1.3 if h else None, "peak_damage": 1.0,
         "width_1pct": 8.0, "width_half": 4.0, "width_full": 2.0, "crack_opening": 0.1, "dissipated_damage": 500.0,
         "dissipated_numerical": 3.0, "centre_strain": 0.03, "centre_stress": 100.0, "energy_error": 1e-4,
         "wall_s": 0.5}
    return SimpleNamespace(summary=s)


def test_every_run_tables_are_narrow_and_keep_every_number():
    fe = {101: _run("fe", None, 101), 201: _run("fe", None, 201)}
    sph = {"sph-1d-201": _run("sph", 2.6, 201)}
    tables = report.run_tables(fe, sph, DEFAULT)
    assert len(tables) == 3
    cols = [c for _, rows in tables for c in rows[0][2:]]
    assert len(cols) == len(set(cols)) == 20  # every column of the old one table, once
    for title, rows in tables:
        assert rows[0][:2] == ["run", "method"] and len(rows[0]) <= 10, (title, rows[0])
        assert [r[0] for r in rows[1:]] == ["fe-101", "fe-201", "sph-1d-201"]
    energies = dict(zip(tables[2][1][0], tables[2][1][1]))
    assert energies["D_damage [mJ/mm^2]"] == "500" and energies["wall [s]"] == "0.5"
    # at the paper's velocity the FE rows are the paper-fe-N cases, not fe-N
    assert [r[0] for r in report.run_tables(fe, sph, PAPER)[0][1][1:3]] == ["paper-fe-101", "paper-fe-201"]


def test_verdict_legend_names_not_applied(tmp_path: Path):
    doc = report.Doc(tmp_path)
    verdicts = report.verdicts_for({}, {}, DEFAULT, (1,))
    report.claims_section(doc, {DEFAULT: verdicts, PAPER: report.verdicts_for({}, {}, PAPER, (1,))},
                          report.judge_sph_closer_to_nonlocal([]))
    text = doc.markdown(tmp_path)
    legend = next(ln for ln in text.splitlines() if ln.startswith("Verdicts:"))
    assert "not applied" in legend and "not judged" in legend


def test_quick_mode_captions_say_1d_only():
    assert report._dims_text((1,)) == "1D only"
    assert report._dims_text((1, 3)) == "1D and 3D apart"
    assert report._dims_text((1, 3), "markers") == "1D and 3D markers"
