"""Determinism (issue 16, item 9): ``--threads N`` is obeyed, and a run gives the same bits on 1 and 2 threads.

Each case runs twice through the real command line (``python -m tlsph.cli.main --threads N run ...`` in a subprocess),
on one and on two numba threads, and every output must agree: profile.csv byte for byte, every dataset and
attribute of the HDF5 files (result.h5 with its history, particles.vtkhdf), summary.json apart from the wall
times. The cases are cut short (a fast load, so that damage starts at once) but are big enough that the compiled
sums of :mod:`tlsph.time.integrate` span several blocks (3D SPH, the long FE bar) or one (1D SPH, nonlocal FE).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numba
import numpy as np
import pytest

# OMP_WAIT_POLICY=passive: on a loaded 2-core machine spinning OpenMP workers slow a two-thread run tenfold; the
# wait policy changes the timing only, not which thread sums what
ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1", "OMP_WAIT_POLICY": "passive",
       "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
FAST = ["--set", "load.velocity=3e5"]  # the driven ends damage from the first steps


def _short(t: float) -> list[str]:
    return ["--set", f"output.end_time={t}", "--set", f"output.times=[{t}]", "--set", f"output.report_time={t}"]


CASES = {
    "sph-1d": ["sph-1d-201", *FAST, *_short(0.6)],
    "sph-3d": ["sph-3d-101", *FAST, *_short(0.3)],  # 2675 points: three blocks of the sums
    "fe-long": ["fe-101", "--set", "geometry.n_x=2049", *FAST, *_short(0.3)],  # 2050 nodes: two blocks
    "nl-fe": ["nl-fe-201-l2.5", *FAST, *_short(0.5)],
}


def _run(out: Path, threads: int, args: list[str]) -> None:
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "--threads", str(threads), "run", *args, "--out",
                        str(out), "--quiet"], capture_output=True, text=True, env=ENV, timeout=300, check=False)
    assert r.returncode == 0, r.stdout + r.stderr


def _no_wall(summary: dict) -> dict:
    """The summary without its wall times (``wall_s``, ``setup_s``, any other ``*_s`` key: seconds of wall time)."""
    return {k: v for k, v in summary.items() if not k.endswith("_s")}


def _h5(path: Path) -> dict:
    """Every dataset (its value) and attribute of an HDF5 file, by path; the stored summary without wall times."""
    out: dict = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
            for k, v in obj.attrs.items():
                if name == "summary" and k == "json":
                    v = json.dumps(_no_wall(json.loads(v)), sort_keys=True)
                elif name == "summary" and k.endswith("_s"):
                    continue  # the summary's wall times as attributes (the summary as a group, for HDFView)
                out[f"{name}@{k}"] = v

        visit("/", f)
        f.visititems(visit)
    return out


def _assert_same(a: Path, b: Path) -> None:
    assert (a / "profile.csv").read_bytes() == (b / "profile.csv").read_bytes()
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    assert sa["status"] == "complete", sa
    assert _no_wall(sa) == _no_wall(sb)
    files = sorted(p.name for p in a.iterdir() if p.suffix in (".h5", ".vtkhdf"))
    assert "result.h5" in files
    assert files == sorted(p.name for p in b.iterdir() if p.suffix in (".h5", ".vtkhdf"))
    for name in files:
        da, db = _h5(a / name), _h5(b / name)
        assert da.keys() == db.keys(), name
        differ = [k for k in da if not np.array_equal(np.asarray(da[k]), np.asarray(db[k]))]
        assert not differ, f"{name}: {differ}"
    with h5py.File(a / "result.h5", "r") as f:
        assert len(f["history/kinetic"]) > 10  # the history was recorded (and compared)


@pytest.mark.parametrize("case", [pytest.param(c, marks=[pytest.mark.slow] if c in ("sph-3d", "fe-long") else [])
                                  for c in CASES])  # (the two longest in make test-slow)
def test_same_bits_on_one_and_two_threads(case, tmp_path):
    args = CASES[case]
    _run(tmp_path / "t1", 1, args)
    _run(tmp_path / "t2", 2, args)
    _assert_same(tmp_path / "t1", tmp_path / "t2")


def test_compiled_sums_do_not_depend_on_threads():
    """The integrator's sums give the same bits on 1 and 2 threads, over one block, several and a ragged end."""
    from tlsph.time import integrate as ig

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs two numba threads")
    rng = np.random.default_rng(1)
    old = numba.get_num_threads()
    try:
        for n in (7, ig.SUM_BLOCK, 3 * ig.SUM_BLOCK + 5):
            v0, v1, f = rng.normal(size=(3, n, 3))
            m = rng.random(n)
            free = (rng.random((n, 3)) > 0.2).astype(float)
            f0, f1 = rng.normal(size=(2, 3, n, 3))
            got = []
            for t in (1, 2):
                numba.set_num_threads(t)
                got.append((ig._kinetic(v0, v1, m, free), ig._works(f0, f1, v0, 1e-3, free),
                            ig._works(f0[:1].copy(), f1[:1].copy(), v0, 1e-3, free), ig.dot(m, v0[:, 0].copy()),
                            ig._momentum(v0, m, free), ig._reaction(f, free)))
            assert repr(got[0]) == repr(got[1]), n
            kin = 0.5 * np.sum(m * np.sum(free * v0 * v1, axis=1))
            assert got[0][0] == pytest.approx(kin, rel=1e-12)
            assert got[0][4] == pytest.approx(np.sum(free * m[:, None] * v0, axis=0), rel=1e-12)
    finally:
        numba.set_num_threads(old)


def test_explicit_thread_count_wins_for_small_problems():
    """Nobody asked: one thread for a small run. ``--threads`` (request_threads) or an enclosing threads(n) wins
    over the inner threads(None) of runner.run; everything is restored afterwards."""
    from tlsph import _numba
    from tlsph.config import load_config
    from tlsph.driver import runner

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs two numba threads")
    cfg = load_config("sph-1d-201")
    assert runner.work_size(cfg) < runner.SERIAL_BELOW_PAIRS
    old = numba.get_num_threads()
    assert _numba.requested_threads() is None
    with runner.threads(None, cfg):
        assert numba.get_num_threads() == 1
    with runner.threads(2):
        assert _numba.requested_threads() == 2
        with runner.threads(None, cfg):  # runner.run inside reproduce._worker's threads(n)
            assert numba.get_num_threads() == 2
    assert _numba.requested_threads() is None
    assert numba.get_num_threads() == old
    _numba.request_threads(2)
    try:
        with runner.threads(None, cfg):
            assert numba.get_num_threads() == 2
        with runner.threads(1), runner.threads(None, cfg):
            assert numba.get_num_threads() == 1
        assert _numba.requested_threads() == 2
    finally:
        _numba.request_threads(None)
        numba.set_num_threads(old)


def test_cli_threads_reach_the_kernels(tmp_path, monkeypatch):
    """``tlsph --threads 2 run`` of a small case runs its kernels on two threads (it ran on one before)."""
    from tlsph import _numba
    from tlsph.cli import main as cli
    from tlsph.time import integrate

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs two numba threads")
    seen = []
    kick = integrate._kick

    def spy(*args):
        seen.append(numba.get_num_threads())
        return kick(*args)

    monkeypatch.setattr(integrate, "_kick", spy)
    old = numba.get_num_threads()
    try:
        rc = cli.main(["--threads", "2", "run", "sph-1d-101", *_short(0.1), "--out", str(tmp_path / "o"),
                       "--quiet"])
    finally:
        _numba.request_threads(None)
        numba.set_num_threads(old)
    assert rc == 0
    assert seen and set(seen) == {2}
