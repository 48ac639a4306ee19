"""Issue 28, item 7: the report's "Every run" tables fit the page (no 22-column table), name the FE runs by their
case at each velocity, and the verdict legend and quick-mode captions say what the page shows."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tlsph.config import DEFAULT_CFL, derive, load_config
from tlsph.paper import gather as ga
from tlsph.paper import mesh_study, page, report
from tlsph.paper import rules as rl
from tlsph.plan.paper import DEFAULT, HEX8_BAR, HEX8_LINE2_CFL, PAPER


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
    doc = page.Doc(tmp_path)
    verdicts = rl.verdicts_for({}, {}, DEFAULT, (1,))
    report.claims_section(doc, {DEFAULT: verdicts, PAPER: rl.verdicts_for({}, {}, PAPER, (1,))},
                          rl.judge_sph_closer_to_nonlocal([]))
    text = doc.markdown(tmp_path)
    legend = next(ln for ln in text.splitlines() if ln.startswith("Verdicts:"))
    assert "not applied" in legend and "not judged" in legend


def test_quick_mode_captions_say_1d_only():
    assert report._dims_text((1,)) == "1D only"
    assert report._dims_text((1, 3)) == "1D and 3D apart"
    assert report._dims_text((1, 3), "markers") == "1D and 3D markers"


def _bar3d_run(case: str, D: float, steps: int) -> SimpleNamespace:
    """A run of ``case`` whose energies grow linearly in time to D and 2 D at the end (mJ, a body's totals), its
    history's time_c in L/c_e (a bar) or s (a body)."""
    cfg = load_config(case)
    end = cfg.output.end_time
    tc = np.linspace(0.0, end, steps + 1)
    s = {"steps": steps, "energy_error": 2e-4,
         **({} if cfg.is_bar else {"element": "hex8", "elements": 24321})}
    return SimpleNamespace(config=cfg, summary=s,
                           history={"time_c": tc, "dissipated_damage": D * tc / end,
                                    "dissipated_viscosity": 2 * D * tc / end})


def test_the_3d_bar_table_is_per_mm2_of_section_at_the_report_time(tmp_path: Path):
    hex8, line2 = _bar3d_run("bar3d-fe-hex8", 1000.0, 400), _bar3d_run("fe-201", 10.0, 240)
    same = _bar3d_run("fe-201", 10.0, 416)
    rows = [mesh_study.bar_row(r) for r in (line2, same, hex8)]
    side = 2200 / 201  # the hex8 bar's section 10.945 mm square
    # the report time is 1.5 of the end's 2 L/c_e: 3/4 of the end values; the body's over its section
    assert rows[2]["dissipated_damage"] == pytest.approx(750.0 / side**2, rel=1e-12)
    assert rows[0]["dissipated_damage"] == pytest.approx(7.5, rel=1e-12)
    assert rows[2]["dissipated_viscosity"] == pytest.approx(1500.0 / side**2, rel=1e-12)
    assert [r["element"] for r in rows] == ["line2", "line2", "hex8"] and [r["cells"] for r in rows] == [201, 201,
                                                                                                        24321]
    t_c = 100.0 / derive(line2.config).c_e  # L / c_e [s]
    assert rows[0]["dt"] == pytest.approx(2.0 * t_c / 240, rel=1e-12)
    assert rows[2]["dt"] == pytest.approx(hex8.config.output.end_time / 400, rel=1e-12)
    assert rows[0]["time"] == pytest.approx(rows[2]["time"], rel=1e-12)  # 1.5 L/c_e, in s
    table = mesh_study.bar3d_table(rows)
    assert table[0][0] == "run" and [r[0] for r in table[1:]] == ["fe-201", "fe-201", "bar3d-fe-hex8"]
    text = " ".join(mesh_study.bar3d_text(rows))
    assert f"{750.0 / side**2 / 7.5 - 1:+.2%}" in text  # the same-step difference, from the rows
    # the report shows it only when all three runs are there, and --quick runs none
    assert mesh_study.hex8_folders(quick=True) == []
    assert ga.bar3d_results(tmp_path, quick=False, folders={}) == []
    assert ga.bar3d_results(tmp_path, quick=True, folders={}) == []


def test_the_3d_bar_runs_are_in_the_full_mesh_study_only():
    full = {name for name, _, _ in mesh_study.study_runs(quick=False)}
    quick = {name for name, _, _ in mesh_study.study_runs(quick=True)}
    folders = mesh_study.hex8_folders(quick=False)
    assert folders[-1] == HEX8_BAR and set(folders) <= full and not set(folders[1:]) & quick
    assert HEX8_LINE2_CFL == pytest.approx(DEFAULT_CFL["fe"] / math.sqrt(3), rel=1e-15)
    assert load_config(HEX8_BAR).solver.cfl == DEFAULT_CFL["fe"]  # the hex8 bar steps at FE's default CFL
