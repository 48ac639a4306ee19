"""tlsph calibrate for the user's own material, velocity and length (issue 28, items 2 and 3): the search of h by
real calibrations stays within its run budget, a mapping fitted from the user's runs is the one --mapping reads, a
run the nonlocal FE reference does not describe is refused naming the key (exit 2), a reference of other physics
is replaced by the matching one, and the uncertainty is given part by part.

The fast tests use a 101-element nonlocal FE reference (the search's logic, not its accuracy); the acceptance of
the issue (801 elements, `tlsph calibrate --material-length 3 --lambda 1.3`, and at 9e4 mm/s) is marked slow."""

from __future__ import annotations

import json
import math
import types

import pytest

from test_cli_errors import assert_bad, cli
from tlsph.config import load_config
from tlsph.cli import calibration as cli_cal
from tlsph.cli.main import main as tlsph_main
from tlsph.driver.runner import run, run_cached
from tlsph.errors import InputError, StudyError
from tlsph.io.folder import open_run
from tlsph.paper import calibrate as cb
from tlsph.paper import mapping as mp
from tlsph.paper import search as sr

MESH = 101  # elements of the fast tests' nonlocal FE reference
SHORT = {"output.end_time": 0.1, "output.times": [0.1], "output.report_time": 0.1, "output.vtk": False}


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return tmp_path_factory.mktemp("search")


@pytest.fixture(scope="module")
def base():
    return load_config("sph-1d-101", {"output.vtk": False})


@pytest.fixture(scope="module")
def found(base, root):
    return sr.search(base, 3.0, 1, lam=1.3, mesh=MESH, root=root, max_runs=6, mapping=mp.read_mapping())


# -- the search ----------------------------------------------------------------------------------------------------


def test_search_converges_within_its_run_budget(found):
    """L = 3 mm lies outside the shipped mapping (1.54 .. 2.77 mm in 1D): the search finds h at lambda 1.3 within
    the tolerance and the budget, and its verifying run dissipates like the nonlocal FE bar at l = L."""
    assert found.converged and 1 <= found.runs <= found.max_runs == 6
    b = found.best
    assert abs(b.l - 3.0) <= sr.SEARCH_TOL * 3.0
    assert b.h == pytest.approx(1.3 * b.dp) and b.dp == pytest.approx(200.0 / b.n_x)
    assert abs(found.check["relative_difference"]) <= 0.10
    assert found.check["sph_run"] == b.folder and found.calibration.length == pytest.approx(b.l)
    # every step is a real SPH run, calibrated: the steps' l bracket L or the last one is within tolerance
    assert all(st.l is not None for st in found.steps)


def test_search_stops_at_the_budget(base, root):
    """One run allowed: the first guess (the mapping's line extrapolated) is not within 2 % at L = 3 mm, so the
    search stops after it, not converged, and says why."""
    r = sr.search(base, 3.0, 1, lam=1.3, mesh=MESH, root=root, max_runs=1, mapping=mp.read_mapping())
    assert r.runs == 1 and not r.converged and "budget of 1" in r.why
    assert r.best is r.steps[0] and r.uncertainty is not None


def test_search_with_dp_held(base, root):
    r = sr.search(base, 3.0, 1, dp=1.9, mesh=MESH, root=root, max_runs=6, mapping=mp.read_mapping())
    assert r.converged and r.runs <= 6 and all(st.n_x == 105 for st in r.steps)
    assert abs(r.best.l - 3.0) <= sr.SEARCH_TOL * 3.0 and r.best.h >= r.best.dp
    assert r.held == "dp" and r.held_value == pytest.approx(200 / 105) == r.best.dp  # the lattice's, not 1.9


def test_a_failed_trial_ends_the_search_with_its_reason(found, base, root, monkeypatch):
    """A trial SPH run that fails ends the search, saying which run and why; no traceback, no answer."""
    failed = types.SimpleNamespace(summary={"status": "failed", "error": "SimulationError: NaN"}, reused=False)
    monkeypatch.setattr(sr, "run_cached", lambda *a, **k: failed)
    r = sr.search(base, 3.0, 1, lam=1.3, mesh=MESH, root=root, max_runs=6, mapping=mp.read_mapping())
    assert r.steps == [] and r.best is None and not r.converged
    assert "failed" in r.why and "SimulationError: NaN" in r.why and "n_x = " in r.why


def test_a_failed_reference_run_is_a_study_error(found, tmp_path, monkeypatch, capsys):
    """A nonlocal FE reference run that fails raises StudyError (exit 1 from the CLI, no traceback)."""
    failed = types.SimpleNamespace(summary={"status": "failed", "error": "boom"}, reused=False)
    monkeypatch.setattr(cb, "run_cached", lambda *a, **k: failed)
    with pytest.raises(StudyError, match="nonlocal FE reference run at l = 1.234 mm .* failed: boom"):
        cb.Reference(load_config("sph-1d-101"), MESH, tmp_path).result(1.234)
    rc = tlsph_main(["calibrate", found.best.folder, "--mesh", str(MESH), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 1 and "nonlocal FE reference run" in err and "Traceback" not in err


# -- the next trial: a pure step, no SPH run ------------------------------------------------------------------------


def _step(n_x, h, ell, L=3.0, length=200.0):
    side = -1 if ell is not None and ell < L else 1
    return sr.SearchStep(n_x, length / n_x, h, ell, side, f"run-{n_x}")


def test_next_trial_steps_by_l_over_l_then_along_the_secant():
    lat = sr.Lattice(200.0, lam=1.3)
    b = sr.Bracket()
    s1 = _step(100, 2.6, 2.0)  # l below L = 3: h grows by L/l = 1.5
    n, h = sr.next_trial([s1], 3.0, lat, b)
    assert b.lo is s1 and b.hi is None
    assert (n, h) == lat.snap(2.6 * 1.5) and h > 2.6
    s2 = _step(n, h, 2.5)  # still below: along the secant of the two runs, at most a factor 2
    n2, h2 = sr.next_trial([s1, s2], 3.0, lat, b)
    slope = (2.5 - 2.0) / (h - 2.6)
    assert (n2, h2) == lat.snap(h * min(2.0, (h + (3.0 - 2.5) / slope) / h))
    assert b.lo is s2


def test_next_trial_refines_inside_the_bracket():
    lat = sr.Lattice(200.0, lam=1.3)
    b = sr.Bracket()
    lo, hi = _step(100, 2.6, 2.0), _step(60, 200 * 1.3 / 60, 3.5)
    sr.next_trial([lo], 3.0, lat, b)
    n, h = sr.next_trial([lo, hi], 3.0, lat, b)
    assert b.closed and b.lo is lo and b.hi is hi and b.moved == 1
    assert 60 < n < 100 and lo.h < h < hi.h  # regula falsi on log h, inside the bracket
    xa, xb, fa, fb = math.log(lo.h), math.log(hi.h), 2.0 - 3.0, 3.5 - 3.0
    assert (n, h) == lat.snap(math.exp((xa * fb - xb * fa) / (fb - fa)))
    # the same end moving twice running: bisection
    hi2 = _step(n, h, 3.2)
    n3, h3 = sr.next_trial([lo, hi, hi2], 3.0, lat, b)
    assert b.hi is hi2 and (n3, h3) == lat.snap(math.exp(0.5 * (xa + math.log(h))))
    # the lattice rounds back onto a run: the nearest untried particle count strictly inside
    lo2, hi2 = _step(80, 200 * 1.3 / 80, 2.9), _step(79, 200 * 1.3 / 79, 3.1)
    n, h = sr.next_trial([lo2, hi2], 3.0, lat, sr.Bracket(lo2, hi2))
    assert (n, h) in {(80, lo2.h), (79, hi2.h)}  # none strictly inside 79 .. 80: the search then stops


def test_next_trial_outside_the_grid_and_with_dp_held():
    lat = sr.Lattice(200.0, dp=2.0)
    assert lat.n_fixed == 100 and lat.h_min == 2.0 and lat.h_max == 50.0
    s1 = sr.SearchStep(100, 2.0, 4.0, None, -1, "a")  # below the grid: h doubles
    assert sr.next_trial([s1], 3.0, lat, sr.Bracket()) == (100, 8.0)
    s1 = sr.SearchStep(100, 2.0, 4.0, None, 1, "a")  # above the grid: h halves, not below dp
    assert sr.next_trial([s1], 3.0, lat, sr.Bracket()) == (100, 2.0)
    assert sr.Lattice(200.0, dp=1.9).snap(1.0) == (105, float(f"{200 / 105:.6g}"))


@pytest.mark.parametrize("kw,key", [
    ({"material_length": 50.0, "lam": 1.3}, "--material-length"),
    ({"material_length": 3.0}, "--dp"),
    ({"material_length": 3.0, "lam": 1.3, "max_runs": 0}, "--max-runs"),
    ({"material_length": 3.0, "lam": 0.5}, "--lambda"),
    ({"material_length": 3.0, "lam": 1.3, "criterion": "volume"}, "--criterion"),
])
def test_search_bad_input(base, tmp_path, kw, key):
    with pytest.raises(InputError) as e:
        sr.search(base, dimension=1, mesh=MESH, root=tmp_path, **kw)
    assert e.value.key == key
    assert list(tmp_path.iterdir()) == []  # refused before anything ran


def test_search_json_carries_the_uncertainty(found):
    d = json.loads(json.dumps(found.as_dict()))
    u = d["uncertainty"]
    assert set(cb.Uncertainty.PARTS) <= set(u) and u["unit"] == "mm"
    assert u["total"] >= max(v for v in (u["residual"], u["criteria"], u["drift"]) if v is not None)
    assert d["sph_runs"] == found.runs and d["converged"] and d["h"] == found.best.h


# -- uncertainty ---------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("parts", [(0.02, 0.5, 0.1), (0.3, None, 0.0), (0.0, 0.2, 0.4)])
def test_uncertainty_total_is_at_least_each_part(parts):
    u = cb.Uncertainty(*parts)
    given = [p for p in parts if p is not None]
    assert u.total == pytest.approx(math.sqrt(sum(p * p for p in given)))
    assert all(u.total >= p for p in given)
    assert u.as_dict()["total"] == u.total


def test_an_uncertainty_of_no_parts_has_no_total(capsys):
    u = cb.Uncertainty(None, None, None)
    assert u.total is None and u.as_dict()["total"] is None
    cli_cal.print_uncertainty(u)
    out = capsys.readouterr().out
    assert "indicative): -\n" in out and "+-0" not in out


def test_uncertainty_parts_of_a_search(found):
    u = found.uncertainty
    cal = found.calibration
    assert u.residual == pytest.approx(abs(found.best.l - 3.0))
    assert u.criteria == pytest.approx(abs(cal.l["energy"]["1.5"] - cal.l["width_half"]["1.5"]))
    assert u.drift == pytest.approx(abs(cal.l["energy"]["2"] - cal.l["energy"]["1.35"]))
    assert u.total >= max(u.residual, u.criteria, u.drift) and u.criteria > 0


def test_uncertainty_of_the_shipped_mapping_is_not_the_residual_alone():
    """Issue 28, item 4: the fit residual (+-0.019 mm at L = 2.2) is the smallest part; the criteria's spread
    (20-40 % of l in the fitted runs) and the drift are named beside it."""
    m = mp.read_mapping()
    rec = mp.recommend(m, 2.2, 1, lam=1.3)
    u = mp.mapping_uncertainty(m, rec)
    assert u.residual == pytest.approx(rec.sigma_l)
    assert u.criteria > 5 * u.residual and u.drift > u.residual
    assert u.total >= max(u.residual, u.criteria, u.drift)


def test_cli_prints_each_part(found, root, tmp_path):
    """`tlsph calibrate RUN_DIR --json`: the uncertainty, each part on its own line, and the same in the JSON."""
    r = cli("calibrate", found.best.folder, "--mesh", str(MESH), "--out", str(root / "cli"), "--json",
            str(tmp_path / "c.json"), timeout=300)
    assert r.returncode == 0, r.stderr
    for line in ("uncertainty of l (root-sum-square", "refinement tolerance:", "spread between the criteria:",
                 "drift over 1.35 .. 2 L/c_e:"):
        assert line in r.stdout
    assert "fit residual" not in r.stdout  # one calibration fits nothing: its part is the refinement's tolerance
    u = json.loads((tmp_path / "c.json").read_text())["uncertainty"]
    assert u["total"] >= max(u["residual"], u["criteria"], u["drift"])
    assert u["residual_name"] == "refinement tolerance"


# -- where the mapping holds -----------------------------------------------------------------------------------------


def test_mapping_gap():
    m = mp.read_mapping()
    assert mp.mapping_gap(m, 2.2, 1) is None and mp.mapping_gap(m, 2.2, 3) is None
    assert "outside the lengths" in mp.mapping_gap(m, 3.0, 1)
    assert mp.mapping_gap(m, 2.2, 1, sr.mapping_bar(m, 1)) is None
    gap = mp.mapping_gap(m, 2.2, 1, sr.mapping_bar(m, 1, ["load.velocity=9e4"]))
    assert "load.velocity = 90000" in gap and "fitted at 100000" in gap
    assert "material.eps_f" in mp.mapping_gap(m, 2.2, 1, sr.mapping_bar(m, 1, ["material.eps_f=0.07"]))
    assert "solver.kernel" in mp.mapping_gap(m, 2.2, 1, load_config("sph-1d-201", ["solver.kernel='wendland'"]))
    assert "no 2D fit" in mp.mapping_gap(m, 2.2, 2)
    assert mp.mapping_gap(m, 2.2, 1, criterion="energy") is None
    assert "criterion width_half asked" in mp.mapping_gap(m, 2.2, 1, criterion="width_half")


# -- the CLI's choice between the mapping and a search (search replaced: no SPH run) -------------------------------


@pytest.fixture()
def fake_search(monkeypatch):
    """sr.search replaced by one that records its arguments and returns a search that made no run."""
    calls = []

    def fake(base, L, dim, dp, lam, crit, mesh, root, max_runs, mapping=None):
        calls.append({"base": base, "dim": dim, "criterion": crit, "dp": dp, "lam": lam})
        held_value = lam if dp is None else base.geometry.length / round(base.geometry.length / dp)
        return sr.SearchResult(L, dim, crit, mesh, "dp" if dp else "lambda", held_value, max_runs, 0.02, [], False,
                               "the SPH run at n_x = 7 failed: boom")

    monkeypatch.setattr(sr, "search", fake)
    return calls


def test_cli_criterion_other_than_the_mappings_searches(fake_search, tmp_path, capsys):
    """--criterion width_half where the mapping was fitted with energy: a gap (named), so the command searches
    with width_half instead of answering from the energy mapping."""
    rc = tlsph_main(["calibrate", "--material-length", "2.2", "--lambda", "1.3", "--criterion", "width_half",
                     "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 1 and fake_search[0]["criterion"] == "width_half"
    assert "criterion width_half asked, the mapping was fitted with criterion energy" in out
    assert "no run was calibrated (the SPH run at n_x = 7 failed: boom)" in out


def test_cli_dimension_2_searches_in_2d(fake_search, tmp_path, capsys):
    rc = tlsph_main(["calibrate", "--material-length", "2.2", "--dp", "1.9", "--dimension", "2", "--out",
                     str(tmp_path)])
    out = capsys.readouterr().out
    call = fake_search[0]
    assert rc == 1 and call["dim"] == 2 and call["base"].geometry.dimension == 2 and "no 2D fit" in out
    assert "dp = 1.905 mm held (n_x = 105, the lattice's nearest to the 1.9 mm given)" in out
    bar = cb.search_bar(call["base"], 2, 105, 2.5)
    assert bar.geometry.dimension == 2 and bar.geometry.n_t > 1
    cb.check_reference(bar)


def test_cli_mapping_advice_knows_a_base_was_given(tmp_path, capsys):
    args = ["--material-length", "2.2", "--lambda", "1.3", "--no-verify", "--out", str(tmp_path)]
    assert tlsph_main(["calibrate", *args]) == 0
    assert "for other settings give them (a base config, --set)" in capsys.readouterr().out
    assert tlsph_main(["calibrate", "sph-1d-201", *args]) == 0
    out = capsys.readouterr().out
    assert "from the mapping" in out and "your settings (the base config, --set) are those it assumes" in out
    assert "for other settings give them" not in out


def test_the_mapping_bar_is_the_shipped_verification_bar():
    """The default base of a search is the bar the mapping's own verification runs (same config hash)."""
    m = mp.read_mapping()
    rec = mp.recommend(m, 2.2, 1, lam=1.3)
    case, ov = mp.sph_overrides(rec, m)
    bar = cb.search_bar(sr.mapping_bar(m, 1), 1, rec.n_x, rec.h)
    assert bar.hash == load_config(case, ov).hash


# -- the reference must match ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("overrides,key,value", [
    ({"geometry.lateral_motion": "free"}, "geometry.lateral_motion", "free"),
    ({"geometry.symmetry_planes": "none"}, "geometry.symmetry_planes", "none"),
    ({"geometry.symmetry_planes": "lower"}, "geometry.symmetry_planes", "lower"),
    ({"geometry.driven_thickness": 1.0}, "geometry.driven_thickness", 1.0),
    ({"material.model": "elastic"}, "material.model", "elastic"),
])
def test_check_reference_refuses_what_the_reference_does_not_describe(overrides, key, value):
    with pytest.raises(InputError) as e:
        cb.check_reference(load_config("sph-2d-101", overrides))
    assert e.value.key == key and e.value.value == value


def test_check_reference_accepts_uniaxial_strain():
    for case in ("sph-1d-101", "sph-2d-101", "sph-3d-101"):
        cb.check_reference(load_config(case))
    cb.check_reference(load_config("sph-1d-101", {"geometry.lateral_motion": "free"}))  # no lateral motion in 1D
    with pytest.raises(InputError, match="SPH run"):
        cb.check_reference(load_config("fe-101"))


def test_a_2d_free_lateral_run_is_refused(tmp_path):
    """The issue's run: 2D, lateral motion free, no symmetry planes. Calibrating its folder exits 2 naming the key,
    and so does the case with --set (refused before it runs), and a search from such a base."""
    folder = tmp_path / "free"
    run("sph-2d-101", {"geometry.lateral_motion": "free", "geometry.symmetry_planes": "none", "geometry.n_x": 31,
                       "geometry.n_t": 3, **SHORT}, out=folder)
    with pytest.raises(InputError) as e:
        cb.calibrate(cb.load_run(str(folder)), mesh=MESH, root=tmp_path / "ref")
    assert e.value.key == "geometry.lateral_motion"
    assert not (tmp_path / "ref").exists()
    with pytest.raises(InputError) as e:
        mp.fit_runs([str(folder)], mesh=MESH, root=tmp_path / "ref")
    assert e.value.key == "geometry.lateral_motion" and f"run {folder} " in str(e.value) and "::" not in str(e.value)
    assert_bad(cli("calibrate", str(folder), "--out", str(tmp_path)), "geometry.lateral_motion = 'free'",
               "uniaxial strain")
    assert_bad(cli("calibrate", "sph-2d-101", "--set", "geometry.lateral_motion=free", "--out", str(tmp_path / "o")),
               "geometry.lateral_motion = 'free'")
    assert not (tmp_path / "o").exists()
    assert_bad(cli("calibrate", "--material-length", "3", "--lambda", "1.3", "--base", "sph-2d-101", "--set",
                   "geometry.symmetry_planes=none", "--out", str(tmp_path / "o")), "geometry.symmetry_planes = 'none'")


def test_a_reference_of_other_physics_is_replaced(tmp_path):
    """calibrate() with a reference of another velocity builds the one of the run's own velocity (the matching
    1D uniaxial-strain reference exists) instead of calibrating against the wrong bar."""
    sph = run_cached("sph-1d-101", {"load.velocity": 9e4, "output.vtk": False}, tmp_path / "v9e4")
    other = cb.Reference(load_config("sph-1d-101"), MESH, tmp_path / "ref")
    assert [k for k, _, _ in cb.reference_differences(other.sph, sph.config)] == ["load.velocity"]
    cal = cb.calibrate(sph, mesh=MESH, ref=other)
    assert cal.length is not None
    made = [open_run(f).config.load.velocity for f in (tmp_path / "ref").iterdir()]
    assert made and set(made) == {9e4} and other.runs == {}


# -- a mapping from the user's runs ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def user_runs(tmp_path_factory):
    """A folder laid out as a sweep's: runs/<slug>/, four 1D runs over h and n_x."""
    top = tmp_path_factory.mktemp("sweep")
    for n_x in (81, 101):
        for h in (2.6, 3.4):
            run_cached("sph-1d-101", {"geometry.n_x": n_x, "solver.h": h, "output.vtk": False},
                       top / "runs" / f"n_x{n_x}-h{h:g}")
    return top


def test_fit_runs_of_a_sweep_folder(user_runs, tmp_path):
    doc, cals = mp.fit_runs([str(user_runs)], mesh=MESH, root=tmp_path / "ref")
    f = doc["fits"]["1"]
    assert f["n_runs"] == 4 and set(doc["fits"]) == {"1"} and len(doc["sources"]) == 4
    assert doc["assumes"]["velocity"] == 1e5 and doc["assumes"]["ramp_time"] == 0.0
    assert set(doc["assumes"]) == set(mp.mapping_document({}, load_config("sph-1d-101"), MESH)["assumes"])
    path = mp.write_mapping(tmp_path / "my.json", doc)
    m = mp.read_mapping(path)
    lo, hi = m["fits"]["1"]["l_range"]
    mid = 0.5 * (lo + hi)
    assert mp.mapping_gap(m, mid, 1, sr.mapping_bar(m, 1)) is None  # its own bar and range: covered
    rec = mp.recommend(m, mid, 1, lam=1.3)
    assert rec.h > 0


def test_fit_runs_refuses_mixed_physics(user_runs, tmp_path):
    other = tmp_path / "v9e4"
    run_cached("sph-1d-101", {"load.velocity": 9e4, "output.vtk": False}, other)
    with pytest.raises(InputError) as e:
        mp.fit_runs([str(user_runs), str(other)], mesh=MESH, root=tmp_path / "ref")
    assert e.value.key == "load.velocity" and "fit such runs apart" in e.value.allowed
    with pytest.raises(InputError, match="at least 4"):
        mp.fit_runs([str(other)], mesh=MESH, root=tmp_path / "ref")
    with pytest.raises(InputError, match="no complete SPH run"):  # the reference's FE runs alone
        mp.fit_runs([str(tmp_path / "ref")], mesh=MESH, root=tmp_path / "ref2")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="holds no run"):
        mp.fit_runs([str(tmp_path / "empty")], mesh=MESH, root=tmp_path / "ref2")


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_cli_fit_writes_where_mapping_reads(user_runs, tmp_path):
    out = tmp_path / "my.json"
    r = cli("calibrate", "--fit", str(user_runs), "--mapping", str(out), "--mesh", str(MESH), "--out",
            str(tmp_path), timeout=300)
    assert r.returncode == 0, r.stderr
    assert f"written to {out}" in r.stdout and f"--mapping {out}" in r.stdout
    lo, hi = json.loads(out.read_text())["fits"]["1"]["l_range"]
    r = cli("calibrate", "--material-length", f"{0.5 * (lo + hi):.4f}", "--lambda", "1.3", "--mapping", str(out),
            "--no-verify", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "from the mapping" in r.stdout and "fit residual:" in r.stdout


@pytest.mark.parametrize("args,expected", [
    (["--fit", "x", "--quick"], ("--quick", "--fit alone")),
    (["--fit", "--set", "load.velocity=9e4"], ("--set", "--fit")),
    (["sph-1d-101", "--max-runs", "3"], ("--max-runs", "--material-length only")),
    (["sph-1d-101", "--search"], ("--search", "--material-length only")),
    (["--material-length", "3", "--lambda", "1.3", "--max-runs", "0"], ("--max-runs", "0", ">= 1")),
    (["--material-length", "3", "--lambda", "1.3", "--base", "fe-101"], ("base", "SPH run")),
    (["--material-length", "3", "sph-1d-101", "--base", "sph-1d-201"], ("--base", "once")),
    (["--fit", "no-such-folder"], ("--fit", "no-such-folder", "does not exist")),
])
def test_cli_bad_input(args, expected, tmp_path):
    assert_bad(cli("calibrate", *args, "--out", str(tmp_path)), *expected)


def test_cli_set_on_a_run_folder_is_refused(found, tmp_path):
    assert_bad(cli("calibrate", found.best.folder, "--set", "load.velocity=9e4", "--out", str(tmp_path)),
               "--set", "run folder")


# -- the acceptance of issue 28 (801 elements) -----------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("extra", [[], ["--set", "load.velocity=9e4"]])
def test_cli_material_length_outside_the_mapping(extra, tmp_path):
    """`tlsph calibrate --material-length 3 --lambda 1.3` (and at 9e4 mm/s): h, dp, the criterion and the
    verifying run, within 10 % of the nonlocal FE bar's dissipation, within the run budget."""
    r = cli("calibrate", "--material-length", "3", "--lambda", "1.3", *extra, "--out", str(tmp_path), "--json",
            str(tmp_path / "s.json"), timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "the mapping does not answer" in r.stdout and "verifying run" in r.stdout and "criterion energy" in r.stdout
    d = json.loads((tmp_path / "s.json").read_text())
    assert d["source"] == "search" and d["converged"] and d["sph_runs"] <= sr.SEARCH_MAX_RUNS
    assert abs(d["check"]["relative_difference"]) <= 0.10
    assert d["h"] == pytest.approx(1.3 * d["dp"])
    u = d["uncertainty"]
    assert u["total"] >= max(u["residual"], u["criteria"], u["drift"])
    if extra:
        assert "load.velocity = 90000" in r.stdout
        assert cb.load_run(d["check"]["sph_run"]).config.load.velocity == 9e4


@pytest.mark.slow
def test_cli_fit_over_a_tlsph_sweep(tmp_path):
    """A sweep made with `tlsph sweep`, fitted with `--fit FOLDER --mapping FILE`, and that mapping used."""
    (tmp_path / "sw.toml").write_text('name = "cal"\nbase = "sph-1d-101"\n[set]\n"output.vtk" = false\n'
                                      '[vary]\n"geometry.n_x" = [81, 101]\n"solver.h" = [2.6, 3.2, 3.8]\n')
    r = cli("sweep", str(tmp_path / "sw.toml"), "--workers", "1", "--out", str(tmp_path / "sweep"), timeout=600)
    assert r.returncode == 0, r.stderr
    r = cli("calibrate", "--fit", str(tmp_path / "sweep"), "--mapping", str(tmp_path / "my.json"), "--out",
            str(tmp_path), timeout=900)
    assert r.returncode == 0, r.stderr
    assert "1D, 6 runs" in r.stdout
    lo, hi = json.loads((tmp_path / "my.json").read_text())["fits"]["1"]["l_range"]
    L = f"{0.5 * (lo + hi):.4f}"
    r = cli("calibrate", "--material-length", L, "--lambda", "1.3", "--mapping", str(tmp_path / "my.json"),
            "--out", str(tmp_path), timeout=900)
    assert r.returncode == 0, r.stderr
    assert "from the mapping" in r.stdout and "check: the SPH bar dissipates" in r.stdout
