"""Notebook use (issue 18, part 2): a short ``repr`` of a Result, its ``_repr_html_`` (a table and a small profile
plot), ``to_dataframe`` for the profiles and the history, ``dir(tlsph)`` listing the public API, and the one line
that the first compilation of the kernels prints."""

from __future__ import annotations

import base64
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import tlsph
from tlsph.driver import runner
from tlsph.io.folder import load_result
from tlsph.io.result import UNKNOWN_UNIT, Profile, Result

SHORT = {"output.end_time": 0.5, "output.times": [0.25, 0.5], "output.report_time": 0.5}


@pytest.fixture(scope="module")
def run_1d(tmp_path_factory):
    out = tmp_path_factory.mktemp("r1d")
    return runner.run("sph-1d-101", {**SHORT, "load.velocity": 3e5}, out=out), out


# -- repr -------------------------------------------------------------------------------------------------------


def test_repr_is_one_short_line(run_1d):
    res, out = run_1d
    assert len(repr(res.history["time"])) > 0 and sum(v.size for v in res.history.values()) > 500  # much data
    for r in (res, load_result(out)):
        text = repr(r)
        assert len(text) < 500 and "\n" not in text, text
        # a run with overrides is named after them (issue 28)
        assert text.startswith("<Result sph-1d-101-velocity300000: sph, complete, "), text
        assert f"{r.summary['steps']} steps" in text and f"path {out}" in text
        assert f"width_half {r.summary['width_half']:.4g} mm" in text
        assert f"energy_error {r.summary['energy_error']:.4g}" in text
    bare = Result(res.config, {"status": "failed"}, {})
    assert repr(bare) == f"<Result {res.config.case}: sph, failed, ? steps>"


# -- _repr_html_ ---------------------------------------------------------------------------------------------------


def test_repr_html_has_the_table_and_a_small_png(run_1d):
    res, out = run_1d
    page = res._repr_html_()
    assert "sph-1d-101" in page and "<table>" in page and ">complete<" in page
    assert f">{res.summary['energy_error']:.4g}<" in page and str(out) in page
    m = re.search(r"<img src='data:image/png;base64,([A-Za-z0-9+/=]+)' alt='strain and damage[^']*'/>", page)
    assert m, page[:500]
    png = base64.b64decode(m.group(1))
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and 2_000 < len(png) < 60_000
    width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    assert 300 <= width <= 600 and 100 <= height <= 250  # small: a preview beside the table
    assert len(page) < 100_000


def test_repr_html_without_profiles_is_a_table_only(run_1d):
    res, _ = run_1d
    bare = Result(res.config, {"status": "failed", "error": "energy <balance> error"}, {})
    page = bare._repr_html_()
    assert "<img" not in page and ">failed<" in page
    assert "energy &lt;balance&gt; error" in page  # escaped


# -- to_dataframe --------------------------------------------------------------------------------------------------


def test_profiles_dataframe_is_long_format(run_1d):
    res, _ = run_1d
    df = res.to_dataframe()
    fields = list(res.profiles[0].fields)
    n = len(res.profiles[0]["x"])
    assert list(df.columns) == ["time_c", "x"] + [k for k in fields if k != "x"]
    assert df.shape == (n * len(res.profiles), len(fields) + 1)
    assert df["time_c"].tolist() == [p.time_c for p in res.profiles for _ in range(n)]
    for p in res.profiles:
        rows = df[df["time_c"] == p.time_c]
        for k in fields:
            np.testing.assert_array_equal(rows[k].to_numpy(), p[k], err_msg=k)
    assert df.attrs["units"]["x"] == "mm" and df.attrs["units"]["sigma"] == "MPa"
    assert df.attrs["units"]["time_c"] == "L/c_e"


def test_history_dataframe_has_one_column_per_series(run_1d):
    res, _ = run_1d
    df = res.to_dataframe("history")
    assert list(df.columns) == list(res.history)
    assert df.shape == (len(res.history["time"]), len(res.history))
    for k, v in res.history.items():
        np.testing.assert_array_equal(df[k].to_numpy(), v, err_msg=k)
    assert df.attrs["units"]["kinetic"] == "mJ/mm^2" and df.attrs["units"]["time"] == "s"


def test_dataframe_of_a_hand_built_result_and_a_bad_kind(run_1d):
    res, _ = run_1d
    x = np.linspace(-1, 1, 3)
    r = Result(res.config, {}, {"time": np.zeros(2)}, [Profile(0.0, 0.0, {"x": x, "omega": x * 0}),
                                                       Profile(1.0, 0.5, {"x": x, "omega": x + 1, "new": x})])
    df = r.to_dataframe("profiles")
    assert list(df.columns) == ["time_c", "x", "omega", "new"] and df.shape == (6, 4)
    assert np.isnan(df["new"][:3]).all() and df["new"][3:].tolist() == x.tolist()
    assert df.attrs["units"]["new"] == UNKNOWN_UNIT
    with pytest.raises(ValueError, match="kind must be one of profiles, history"):
        res.to_dataframe("particles")


# -- dir(tlsph) ----------------------------------------------------------------------------------------------------


def test_dir_lists_the_public_api():
    names = dir(tlsph)
    assert names == sorted(names)
    assert set(tlsph.__all__) <= set(names) and "_LAZY" not in names
    assert {"run", "load_result", "Result", "load_config", "__version__", "__doc__"} <= set(names)
    for name in tlsph.__all__:
        assert getattr(tlsph, name) is not None, name
    assert tlsph.Result is Result and tlsph.load_result is load_result


# -- the first compilation says so --------------------------------------------------------------------------------

_RUN = ("import tlsph; tlsph.run('fe-101', {'output.end_time': 0.25, 'output.times': [0.25], "
        "'output.report_time': 0.25}, write=False)")


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_first_compile_says_so_once_and_a_cached_run_says_nothing(tmp_path):
    """With an empty numba cache (NUMBA_CACHE_DIR) the kernels compile (about 15-40 s here): one line; the same
    run again loads them from that cache and prints nothing."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache"), "PYTHONDONTWRITEBYTECODE": "1"}
    cold = subprocess.run([sys.executable, "-c", _RUN], capture_output=True, text=True, env=env, timeout=600,
                          check=False)
    assert cold.returncode == 0, cold.stderr[-2000:]
    assert cold.stderr.count(runner.COMPILING) == 1, cold.stderr
    assert runner.COMPILING == "compiling kernels, once, about 15 s"
    assert any((tmp_path / "numba-cache").rglob("*.nbi"))  # the kernels went into that cache
    warm = subprocess.run([sys.executable, "-c", _RUN], capture_output=True, text=True, env=env, timeout=300,
                          check=False)
    assert warm.returncode == 0, warm.stderr[-2000:]
    assert runner.COMPILING not in warm.stderr, warm.stderr
