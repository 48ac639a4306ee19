"""Limits checked before a run starts (issue 29, items 5 and 6).

* output.times: result.h5 stores the config as HDF5 attributes, and an array attribute must fit in one object-header
  message (64 KiB): 8183 float64 times fit, 8184 do not. A config with more than
  :data:`tlsph.config.messages.MAX_OUTPUT_TIMES` (8000) is refused when it loads (exit 2, naming output.times, the
  count and the maximum), where 100 000 times used to run for a minute and then fail with "cannot write result.h5";
  a run with the maximum writes its result.
* A nonlocal weight that reaches no neighbouring element (c l < dx for gauss, sqrt(7) l <= dx for bell) is local
  damage exactly: `tlsph run` and `tlsph show` warn, naming the keys, dx and the smallest l that reaches a
  neighbour. A warning, not a refusal: the local limit is the nonlocal solver's own check (tests/test_nonlocal.py).
"""

from __future__ import annotations

import io
import math

import h5py
import numpy as np
import pytest

from test_cli_errors import assert_bad, cli
from tlsph.config import derive, load_config
from tlsph.config.messages import MAX_OUTPUT_TIMES
from tlsph.driver import runner
from tlsph.errors import InputErrors
from tlsph.io import checkpoint

NL = {"solver.regularisation": "nonlocal"}
DX = 200.0 / 101  # fe-101's element length [mm]


def _times(n: int, end: float = 2.0) -> list[float]:
    return [float(t) for t in np.linspace(0.0, end, n)]


# -- output.times ------------------------------------------------------------------------------------------------------


def _fits(n: int) -> bool:
    """Whether /config/output of result.h5 can hold an attribute of n float64 times (as write_attrs writes it)."""
    try:
        with h5py.File(io.BytesIO(), "w") as f:
            g = f.create_group("config").create_group("output")
            g.attrs["report_time"] = 1.5
            g.attrs["times"] = np.zeros(n)
        return True
    except (ValueError, RuntimeError, OSError):
        return False


def test_the_maximum_is_below_what_the_result_format_holds():
    assert _fits(MAX_OUTPUT_TIMES) and not _fits(2 * MAX_OUTPUT_TIMES)
    with h5py.File(io.BytesIO(), "w") as f:  # text attributes (the config's JSON and TOML) have no such limit
        f.attrs["json"] = "x" * (4 << 20)


@pytest.mark.parametrize("n", [MAX_OUTPUT_TIMES + 1, 100_000])
def test_more_output_times_than_the_format_holds_are_refused(n):
    with pytest.raises(InputErrors) as info:
        load_config("fe-101", {"output.times": _times(n), "output.report_time": 2.0})
    (e,) = info.value.errors
    assert e.key == "output.times" and f"lists {n} times" in e.allowed and f"at most {MAX_OUTPUT_TIMES}" in e.allowed
    assert f"({n} items)" in str(e) and len(str(e)) < 600  # the times are not listed


def test_the_maximum_count_is_accepted():
    cfg = load_config("fe-101", {"output.times": _times(MAX_OUTPUT_TIMES), "output.report_time": 2.0})
    assert len(cfg.output.times) == MAX_OUTPUT_TIMES


def test_cli_refuses_100000_output_times_before_writing(tmp_path):
    toml = tmp_path / "many.toml"
    listed = ", ".join(f"{t:.6g}" for t in _times(100_000))
    toml.write_text(f'base = "fe-101"\n[output]\ntimes = [{listed}]\nreport_time = 2.0\n')
    r = cli("run", str(toml), "--out", str(tmp_path / "o"))
    assert_bad(r, "output.times", "100000 times", f"at most {MAX_OUTPUT_TIMES}", "result.h5")
    assert not (tmp_path / "o").exists()


def test_a_run_with_the_maximum_count_writes_its_result_and_checkpoint(tmp_path):
    """MAX_OUTPUT_TIMES times, all but one the same (two profiles: fast), so that /config/output/@times holds the
    maximum; checkpoints on, and the run continued from its final checkpoint."""
    times = [0.1] * (MAX_OUTPUT_TIMES - 1) + [0.2]
    ov = {"output.end_time": 0.2, "output.times": times, "output.report_time": 0.2, "output.checkpoint_steps": 5}
    res = runner.run("fe-101", ov, out=tmp_path / "o")
    assert res.summary["status"] == "complete"
    with h5py.File(tmp_path / "o" / "result.h5", "r") as f:
        assert len(f["config/output"].attrs["times"]) == MAX_OUTPUT_TIMES
    assert runner.is_complete(tmp_path / "o", load_config("fe-101", ov))
    ck = checkpoint.load(tmp_path / "o" / checkpoint.NAME)
    assert ck.damaged is None and ck.meta["final"]
    more = runner.run("fe-101", {**ov, "output.end_time": 0.3}, out=tmp_path / "o", resume=True)
    assert more.summary["status"] == "complete"


@pytest.mark.slow
def test_a_run_with_the_maximum_count_of_distinct_times_writes_its_result(tmp_path):
    """MAX_OUTPUT_TIMES distinct times: as many profiles in result.h5 (about a minute, most of it writing them)."""
    times = _times(MAX_OUTPUT_TIMES)
    res = runner.run("fe-101", {"output.times": times, "output.report_time": 2.0}, out=tmp_path / "o")
    assert res.summary["status"] == "complete" and len(res.profiles) == MAX_OUTPUT_TIMES
    with h5py.File(tmp_path / "o" / "result.h5", "r") as f:
        assert len(f["profiles"]) == MAX_OUTPUT_TIMES and len(f["config/output"].attrs["times"]) == MAX_OUTPUT_TIMES


# -- a nonlocal weight that reaches no neighbour ----------------------------------------------------------------------


def _local_warning(ov: dict) -> str | None:
    found = [w for w in derive(load_config("fe-101", {**NL, **ov})).warnings if "local damage exactly" in w]
    assert len(found) <= 1
    return found[0] if found else None


@pytest.mark.parametrize("ov,keys", [
    ({"material.nonlocal_length": 0.1}, ("material.nonlocal_length >= dx / c = 0.660066 mm",)),
    ({"material.nonlocal_length": 10.0, "material.nonlocal_truncation": 0.1},
     ("material.nonlocal_length >= dx / c = 19.802 mm", "material.nonlocal_truncation >= dx / l = 0.19802")),
    ({"material.nonlocal_length": 0.5, "material.nonlocal_weight": "bell"},
     ("material.nonlocal_length > dx / sqrt(7) = 0.748445 mm",)),
])
def test_a_weight_inside_one_element_warns_that_the_run_is_local(ov, keys):
    w = _local_warning(ov)
    assert w is not None and "1.9802 mm" in w and "the weights are the identity" in w
    for k in keys:
        assert k in w


def test_the_local_warning_has_its_edge_at_one_element():
    c = 3.0
    assert _local_warning({"material.nonlocal_length": DX / c * (1 - 1e-6)}) is not None
    assert _local_warning({"material.nonlocal_length": DX / c}) is None  # c l = dx reaches (the cut-off inclusive)
    bell = {"material.nonlocal_weight": "bell"}
    assert _local_warning({**bell, "material.nonlocal_length": DX / math.sqrt(7)}) is not None  # R = dx: excluded
    assert _local_warning({**bell, "material.nonlocal_length": DX / math.sqrt(7) * (1 + 1e-6)}) is None
    assert _local_warning({"material.nonlocal_length": 2.5}) is None  # the weight reaches: nonlocal (resolved or not)
    assert not [w for w in derive(load_config("fe-101")).warnings if "nonlocal" in w]  # local runs: no word


def test_the_warning_marks_exactly_the_runs_whose_weights_are_the_identity():
    for ov in ({"material.nonlocal_length": DX / 3 * (1 - 1e-6)}, {"material.nonlocal_length": DX / 3 * 1.01},
               {"material.nonlocal_length": 0.5, "material.nonlocal_weight": "bell"},
               {"material.nonlocal_length": 0.8, "material.nonlocal_weight": "bell"}):
        model = runner.model_for(load_config("fe-101", {**NL, **ov}))
        identity = len(model.weights.data) == model.ne
        assert (_local_warning(ov) is not None) is identity, ov


def test_tlsph_run_and_show_print_the_warning(tmp_path):
    sets = ["--set", "solver.regularisation=nonlocal", "--set", "material.nonlocal_length=10", "--set",
            "material.nonlocal_truncation=0.1"]
    r = cli("show", "fe-101", *sets)
    assert r.returncode == 0, r.stderr
    assert "WARNING: the nonlocal weight reaches 1 mm" in r.stdout and "local damage exactly" in r.stdout
    r = cli("run", "fe-101", *sets, "--set", "output.end_time=0.2", "--set", "output.times=[0.2]", "--set",
            "output.report_time=0.2", "--out", str(tmp_path / "o"))
    assert r.returncode == 0, r.stderr
    assert "WARNING: the nonlocal weight reaches 1 mm" in r.stdout + r.stderr
