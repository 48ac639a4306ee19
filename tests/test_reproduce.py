"""tlsph reproduce --quick: killed midway it resumes without recomputing finished runs; its report's verdicts
follow from the runs by the stated rules."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tlsph.paper import gather as ga
from tlsph.paper import rules as rl

# One reproduction, killed and resumed, feeds every test here: about a minute of runs, so the slow suite (`make
# test-slow`, in CI) holds them and the fast one stays short.
pytestmark = pytest.mark.slow


def _complete(folders):
    out = {}
    for f in folders:
        try:
            s = json.loads((f / "summary.json").read_text())
        except (OSError, json.JSONDecodeError):
            continue
        if s.get("status") == "complete":
            out[f] = (f / "result.h5").stat().st_mtime_ns
    return out


@pytest.fixture(scope="module")
def quick_reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "runs"
    cmd = [sys.executable, "-m", "tlsph.cli.main", "reproduce", "--quick", "--out", str(out)]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    deadline = time.time() + 300
    done = {}
    while time.time() < deadline and proc.poll() is None:
        done = _complete((out / "fe" / "runs").glob("*")) if (out / "fe" / "runs").is_dir() else {}
        if len(done) >= 5:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "reproduce finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = _complete((out / "fe" / "runs").glob("*"))
    assert len(done) >= 5
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    return out, done, r, time.perf_counter() - t0


def test_resume_does_not_recompute_finished_runs(quick_reproduction):
    out, done, r, wall = quick_reproduction
    assert r.returncode == 0, r.stderr[-2000:]
    for folder, mtime in done.items():
        assert (folder / "result.h5").stat().st_mtime_ns == mtime, f"{folder.name} was recomputed"
    assert "Traceback" not in r.stderr
    print(f"resumed quick reproduction: {wall:.1f} s")


def test_quick_reproduction_outputs(quick_reproduction):
    out, _, r, _ = quick_reproduction
    for name in ("exact_u.png", "exact_eps.png", "exact_sigma.png", "exact_energies.png"):
        assert (out / "exact" / name).stat().st_size > 10_000
    figs = list((out / "fe" / "figures").glob("fig1[1-7]_*.png"))
    assert len(figs) == 7
    for exp, first in (("exp1", 18), ("exp2", 25), ("exp3", 32)):
        for vel in ("1e5", "7e4"):
            d = out / "figures" / f"{exp}-1d-v{vel}"
            names = {p.name for p in d.glob("*.png")}
            for k in range(first, first + 6):
                assert any(n.startswith(f"fig{k}_") for n in names), (exp, vel, k, names)
            assert "damage_history.png" in names
    md = (out / "report" / "report.md").read_text()
    html = (out / "report" / "report.html").read_text()
    assert "data:image/png;base64," in html
    table = md.split("## Claims and verdicts")[1].split("##")[0]
    rows = [line for line in table.splitlines() if line.startswith("| ") and "verdict" not in line]
    assert len(rows) == 9
    for line in rows:
        assert rl.NOT_JUDGED not in line
        n = 1 if line.startswith("| " + rl.NL_CLAIM) else 2  # the nonlocal claim: at 1e5 mm/s only
        assert sum(line.count(v) for v in ("**holds**", "**partly**", "**does not hold**")) == n, line


def test_quick_reproduction_nonlocal(quick_reproduction):
    """The calibration of the 1D runs, the mapping and the nonlocal figures are written; the report's nonlocal
    table has one row per calibrated run."""
    out, _, _, _ = quick_reproduction
    mapping = json.loads((out / "report" / "mapping.json").read_text())
    assert set(mapping["fits"]) == {"1"} and mapping["fits"]["1"]["n_runs"] == 9
    d = out / "figures" / "nonlocal"
    names = {"nonlocal_objectivity.png", "dissipation_elements.png", "mapping.png"} | {
        f"sph_nonlocal_{e}-1d.png" for e in ("exp1", "exp2", "exp3")}
    for name in names:
        assert (d / name).stat().st_size > 10_000, name
    md = (out / "report" / "report.md").read_text()
    section = md.split("## SPH against the nonlocal solution")[1].split("\n## ")[0]
    assert "tlsph's reading" in section and "801 elements" in section
    table = section.split("### Each SPH run")[1].split("###")[0]
    rows = [line for line in table.splitlines() if line.startswith("| ") and not line.startswith("| run")]
    assert len(rows) == 9


def test_verdicts_follow_from_the_quick_runs(quick_reproduction):
    """Recompute three verdicts from the stored summaries with independent code and compare with the rules'."""
    out, _, _, _ = quick_reproduction
    fe, sph = ga.gather(Path(out), quick=True)
    for vel in ("1e5", "7e4"):
        verdicts = {v.claim: v.verdict for v in rl.verdicts_for(fe[vel], sph[vel], vel, (1,))}
        counts = [r.summary["count_full"] for r in sph[vel].values()]
        expect = rl.HOLDS if min(counts) >= 3 else (rl.PARTLY if max(counts) >= 3 else rl.FAILS)
        assert verdicts["SPH: localisation due to strain softening is not present"] == expect
        fe_counts = [r.summary["count_full"] for r in fe[vel].values()]
        ok = [1 <= c <= 3 for c in fe_counts]
        expect = rl.HOLDS if all(ok) else (rl.PARTLY if any(ok) else rl.FAILS)
        assert verdicts["FE: strain softening is localised in a single element and cannot propagate"] == expect
        ratios = [r.summary["width_full"] / r.summary["h"] for r in sph[vel].values()]
        inside = [3 <= x <= 5 for x in ratios]
        expect = rl.HOLDS if all(inside) else (rl.PARTLY if any(inside) else rl.FAILS)
        assert verdicts["Damage is localised within a zone about 4h in size"] == expect
        wh = [sph[vel][f"{'paper-' if vel == '7e4' else ''}exp2-1d-lam{l}"].summary["width_half"]
              for l in (1.25, 2.25, 3.25)]
        expect = rl.HOLDS if np.all(np.diff(wh) > 0) else rl.FAILS
        assert verdicts["The size of the softening zone is set by the smoothing length and grows with it"] == expect
