"""`tlsph reproduce lpanel --quick` end to end (slow: about 3-6 minutes on two cores): its four runs through the
study driver on two workers, the report and its figures; a second call reuses every run and writes the same
records."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tlsph.io.folder import load_complete
from tlsph.paper import lpanel_gather as lg
from tlsph.plan import lpanel as lp

pytestmark = pytest.mark.slow


def _reproduce(out):
    return subprocess.run([sys.executable, "-m", "tlsph.cli.main", "reproduce", "lpanel", "--quick", "--jobs", "2",
                           "--out", str(out)], capture_output=True, text=True, timeout=1500)


def test_the_quick_study_runs_reports_and_resumes(tmp_path):
    r = _reproduce(tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    root = tmp_path / lp.STUDY_DIR
    assert f"reproduce lpanel: complete: {root / 'report.md'}" in r.stdout
    md = (root / "report.md").read_text()
    assert (root / "report.html").stat().st_size > 10_000
    for fig in sorted((root / "figures").glob("*.png")):
        assert f"figures/{fig.name}" in md and fig.stat().st_size > 5_000
    assert len(list((root / "figures").glob("*.png"))) >= 4
    runs = {c: load_complete(root / "runs" / c) for c in lp.study_cases(quick=True)}
    assert all(res is not None for res in runs.values()), [c for c, res in runs.items() if res is None]
    manifest = json.loads((root / "study-manifest.json").read_text())
    assert sorted(e["label"] for e in manifest["entries"]) == sorted(runs)
    before = {c: lg.record(res) for c, res in runs.items()}
    assert all(lp.sph_case(dp, h) in md for dp, h in lp.QUICK_SPH)

    again = _reproduce(tmp_path)  # resumes: every run reused, the same records
    assert again.returncode == 0, again.stderr[-3000:]
    assert "4 reused" in again.stderr + again.stdout
    after = {c: lg.record(load_complete(root / "runs" / c)) for c in runs}
    for c in runs:
        assert {k: v for k, v in before[c].items() if k != "path"} == {k: v for k, v in after[c].items() if k != "path"}
