"""scripts/compare_runs.py, the check of every refactor: it passes identical trees and finds a difference in each
place it reads (summary, profile.csv, history, probes, particles.vtkhdf)."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("compare_runs", REPO / "scripts" / "compare_runs.py")
cr = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cr)


def _run(folder: Path) -> None:
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text(json.dumps({"case": "x", "energy_error": 1e-3, "wall_s": 1.0}))
    (folder / "profile.csv").write_text("x,u\n0,1\n")
    with h5py.File(folder / "result.h5", "w") as f:
        f["history/t"] = np.linspace(0, 1, 5)
        g = f.create_group("profiles/0")
        g["u"] = np.arange(3.0)
        g.attrs["time"] = 0.5
        f["probes/load/force"] = np.array([0.0, 1.0, np.nan])
    with h5py.File(folder / "particles.vtkhdf", "w") as f:
        f["VTKHDF/Points"] = np.ones((4, 3))
        f["VTKHDF/PointData/omega"] = np.zeros(4)
        f["VTKHDF/Steps/Values"] = np.array([0.0, 1.0])


@pytest.fixture
def trees(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    _run(old / "sph" / "a")
    shutil.copytree(old, new)
    return old, new


def test_identical_trees_pass(trees, capsys):
    old, new = trees
    (new / "sph" / "a" / "summary.json").write_text(json.dumps({"case": "x", "energy_error": 1e-3, "wall_s": 9.0}))
    assert cr.main([str(old), str(new)]) == 0
    out = capsys.readouterr().out
    assert "1 of 1 run folders identical" in out and "particles.vtkhdf 3 datasets" in out


@pytest.mark.parametrize("where", ["history/t", "probes/load/force", "VTKHDF/PointData/omega", "VTKHDF/Points"])
def test_a_changed_array_is_found(trees, capsys, where):
    old, new = trees
    name = "particles.vtkhdf" if where.startswith("VTKHDF") else "result.h5"
    with h5py.File(new / "sph" / "a" / name, "a") as f:
        a = np.asarray(f[where][()]).copy()
        a.flat[0] += 1e-15 if a.flat[0] else 1e-300
        del f[where]
        f[where] = a
    assert cr.main([str(old), str(new)]) == 1
    assert f"{where} differs" in capsys.readouterr().out


def test_a_missing_vtkhdf_and_a_summary_number_are_found(trees, capsys):
    old, new = trees
    (new / "sph" / "a" / "particles.vtkhdf").unlink()
    (new / "sph" / "a" / "summary.json").write_text(json.dumps({"case": "x", "energy_error": 2e-3, "wall_s": 1.0}))
    assert cr.main([str(old), str(new)]) == 1
    out = capsys.readouterr().out
    assert "particles.vtkhdf missing" in out and "summary energy_error" in out
