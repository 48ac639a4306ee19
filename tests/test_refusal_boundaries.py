"""Every numeric refusal rule at its exact edge (issue 29, "tests for every boundary of a rule").

Each test puts a rule's value exactly on its bound and on the nearest value beyond it (the next float,
:func:`math.nextafter`, or the next integer), so that a mutation of the comparison (``<`` to ``<=``, ``>`` to
``>=``, a bound's literal moved by one) changes one of the two outcomes. Where a rule carries a relative tolerance
(``h >= dp (1 - 1e-12)``), the edge is the float the code itself computes, found by :func:`_on_edge`.

Rules whose edges other tests already pin are left out: the 8000 output times (tests/test_output_limits.py), the
1 MiB input file (tests/test_special_files.py), the 128-character case name (tests/test_inputs_reliability.py),
solver.cfl (tests/test_cli_errors.py); where one side of an edge is pinned elsewhere, both sides are here.

Everything runs in this process from the config, the option checks and the memory estimate: no solver, no Dask.
"""

from __future__ import annotations

import contextlib
import io
import math
import struct

import pytest

from tlsph.cli import main as cli
from tlsph.config import derive, load_config
from tlsph.config.messages import LENGTH_RANGE, nonlocal_reach_warning
from tlsph.errors import InputError, InputErrors
from tlsph.physics.elasticity import elastic_constants, wave_speed

INF = math.inf
TINY = 5e-324  # the smallest positive float: the edge of a bound "> 0"
NL = {"solver.regularisation": "nonlocal"}
DP_101 = 200.0 / 101  # dp = geometry.length / geometry.n_x of the *-101 bars [mm]


def up(x: float) -> float:
    return math.nextafter(x, INF)


def down(x: float) -> float:
    return math.nextafter(x, -INF)


def _on_edge(f, target: float, x0: float) -> float:
    """The float x near ``x0`` with ``f(x) == target`` exactly (the value a rule computes lands on its bound)."""
    for n in range(64):
        for step in (INF, -INF):
            x = x0
            for _ in range(n):
                x = math.nextafter(x, step)
            if f(x) == target:
                return x
    raise AssertionError(f"no float near {x0!r} gives {target!r}")


def refused(spec, overrides=None) -> list[str]:
    """The keys of the errors :func:`load_config` raises for ``spec`` with ``overrides``; [] when it loads."""
    try:
        load_config(spec, overrides)
    except InputErrors as e:
        return [one.key for one in e.errors]
    except InputError as e:
        return [e.key]
    return []


def assert_edge(spec, key: str, inside: dict, beyond: dict) -> None:
    """``inside`` loads; ``beyond`` is refused with exactly one error, naming ``key``."""
    assert refused(spec, inside) == [], inside
    assert refused(spec, beyond) == [key], beyond


# -- schema.py: pydantic Field bounds -------------------------------------------------------------------------------

PLATE = "plate-hole-sph-elastic"  # an SPH body (a shape): loads without meshing


def _line_probe(points: int) -> dict:
    return {"base": PLATE, "probe": [{"name": "cut", "kind": "line", "start": [0.0, 0.0], "end": [10.0, 0.0],
                                      "points": points}]}


@pytest.mark.parametrize("spec,key,inside,beyond", [
    # Geometry.n_x: Field(ge=3, le=50_000_000)
    ("fe-101", "geometry.n_x", 3, 2),
    ("fe-101", "geometry.n_x", 50_000_000, 50_000_001),
    # Geometry.n_t: Field(ge=1, le=1000)
    ("sph-3d-101", "geometry.n_t", 1000, 1001),
    # Geometry.driven_thickness: Field(gt=0, le=20)
    ("sph-1d-101", "geometry.driven_thickness", 20.0, up(20.0)),
    # Material.poisson: Field(gt=-1, lt=0.5) (0.5 and -1 refused in test_cli_errors; the floats inside are not)
    ("sph-1d-101", "material.poisson", down(0.5), 0.5),
    ("sph-1d-101", "material.poisson", up(-1.0), -1.0),
    # Material.max_damage: Field(gt=0, le=1)
    ("sph-1d-101", "material.max_damage", 1.0, up(1.0)),
    ("sph-1d-101", "material.max_damage", TINY, 0.0),
    # Material.nonlocal_truncation: Field(gt=0, le=10)
    ("fe-101", "material.nonlocal_truncation", 10.0, up(10.0)),
    # Load.ramp_time: Field(ge=0, le=1)
    ("sph-1d-101", "load.ramp_time", 1.0, up(1.0)),
    # Output.end_time: Field(gt=0, le=1000)
    ("fe-101", "output.end_time", 1000.0, up(1000.0)),
    # Output.history_stride: Field(ge=1)
    ("fe-101", "output.history_stride", 1, 0),
    # Output.snapshot_stride: Field(ge=0, le=1_000_000_000)
    ("sph-2d-101", "output.snapshot_stride", 1_000_000_000, 1_000_000_001),
    # Output.checkpoint_seconds: Field(ge=0)
    ("fe-101", "output.checkpoint_seconds", 0.0, -TINY),
    # SPHSolver.xsph: Field(ge=0, le=1); SPHSolver.hourglass: le=100, FESolver.hourglass: le=10 (one name, two bounds)
    ("sph-1d-101", "solver.xsph", 1.0, up(1.0)),
    ("sph-1d-101", "solver.hourglass", 100.0, up(100.0)),
    ("fe-101", "solver.hourglass", 10.0, up(10.0)),
    # FESolver.bulk_q1: Field(ge=0, le=10) (11 refused in test_config; the next float is not)
    ("fe-101", "solver.bulk_q1", 10.0, up(10.0)),
    # SPHSolver.energy_tolerance: Field(gt=0, le=10)
    ("sph-1d-101", "solver.energy_tolerance", 10.0, up(10.0)),
    ("sph-1d-101", "solver.energy_tolerance", TINY, 0.0),
], ids=lambda v: repr(v) if isinstance(v, float) else None)
def test_field_bound(spec, key, inside, beyond):
    """schema.py, the section models: a key's Field bound (ge/gt/le/lt), the value on it and the nearest beyond."""
    assert_edge(spec, key, {key: inside}, {key: beyond})


@pytest.mark.parametrize("inside,beyond", [(2, 1), (100_000, 100_001)], ids=["lower", "upper"])
def test_probe_points_bound(inside, beyond):
    """schema.py, Probe.points: Field(ge=2, le=100_000), on a [[probe]] table of a body's config."""
    assert refused(_line_probe(inside)) == []
    assert refused(_line_probe(beyond)) == ["probe.0.points"]


# -- messages.py: check_relations, _bar_relations, check_scales --------------------------------------------------


def test_eps_f_must_exceed_eps_i():
    """messages.py, check_relations: ``m.eps_f <= m.eps_i`` is refused; the next float above eps_i loads."""
    eps_i = load_config("sph-1d-101").material.eps_i
    assert_edge("sph-1d-101", "material.eps_f", {"material.eps_f": up(eps_i)}, {"material.eps_f": eps_i})


def test_bar_h_at_least_dp():
    """messages.py, _bar_relations: ``s.h < dp * (1 - 1e-12)`` is refused (dp = length/n_x)."""
    edge = DP_101 * (1 - 1e-12)
    assert_edge("sph-1d-101", "solver.h", {"solver.h": edge}, {"solver.h": down(edge)})


def test_bar_lambda_at_least_one():
    """messages.py, _bar_relations: ``s.lambda_ < 1 - 1e-12`` is refused."""
    edge = 1 - 1e-12
    assert_edge("sph-1d-101", "solver.lambda", {"solver.lambda": edge}, {"solver.lambda": down(edge)})


def test_bar_h_at_most_a_quarter_of_the_bar():
    """messages.py, _bar_relations: ``s.h > quarter * (1 + 1e-12)`` is refused (quarter = length/4: 2h fits in
    half the bar)."""
    edge = 200.0 / 4 * (1 + 1e-12)
    assert_edge("sph-1d-101", "solver.h", {"solver.h": edge}, {"solver.h": up(edge)})


def test_bar_lambda_dp_at_most_a_quarter_of_the_bar():
    """messages.py, _bar_relations: ``s.lambda_ * dp > quarter * (1 + 1e-12)`` is refused; the edge is the lambda
    whose product with dp is the bound exactly."""
    bound = 200.0 / 4 * (1 + 1e-12)
    lam = _on_edge(lambda x: x * DP_101, bound, bound / DP_101)
    assert up(lam) * DP_101 > bound
    assert_edge("sph-1d-101", "solver.lambda", {"solver.lambda": lam}, {"solver.lambda": up(lam)})


def test_nonlocal_length_shorter_than_the_bar():
    """messages.py, _bar_relations: ``m.nonlocal_length >= g.length`` is refused (nonlocal FE of the bar)."""
    assert_edge("fe-101", "material.nonlocal_length", {**NL, "material.nonlocal_length": down(200.0)},
                {**NL, "material.nonlocal_length": 200.0})


@pytest.mark.parametrize("inside,beyond", [
    ([0.0, 2.0], [-TINY, 2.0]),  # 0 <= t
    ([1.5, 2.0], [1.5, up(2.0)]),  # t <= end_time (2)
], ids=["zero", "end_time"])
def test_output_times_within_the_run(inside, beyond):
    """messages.py, check_relations: each output time must satisfy ``0 <= t <= o.end_time``."""
    ov = {"output.end_time": 2.0, "output.report_time": 2.0}
    assert_edge("fe-101", "output.times", {**ov, "output.times": inside}, {**ov, "output.times": beyond})


def test_report_time_one_of_the_times():
    """messages.py, check_relations: report_time must be an output time, ``abs(t - report_time) < 1e-12``: at t = 0
    the difference is the report time itself, so 1e-12 is the edge (refused) and the float below it loads."""
    ov = {"output.times": [0.0, 2.0]}
    assert_edge("fe-101", "output.report_time", {**ov, "output.report_time": down(1e-12)},
                {**ov, "output.report_time": 1e-12})


@pytest.mark.parametrize("inside,beyond", [(LENGTH_RANGE[0], down(LENGTH_RANGE[0])),
                                           (LENGTH_RANGE[1], up(LENGTH_RANGE[1]))], ids=["lower", "upper"])
def test_bar_length_range(inside, beyond):
    """messages.py, check_scales: ``lo <= g.length <= hi`` with (lo, hi) = LENGTH_RANGE = (1e-3, 1e6) mm."""
    assert LENGTH_RANGE == (1e-3, 1e6)
    assert_edge("fe-101", "geometry.length", {"geometry.length": inside}, {"geometry.length": beyond})


def _c_e(spec: str) -> float:
    m = load_config(spec).material
    return wave_speed(elastic_constants(m.young, m.poisson)[2], m.density)


def test_velocity_below_the_wave_speed():
    """messages.py, check_scales: ``not v < c_e`` is refused: v = c_e itself is refused, the float below loads."""
    c_e = _c_e("fe-101")
    assert_edge("fe-101", "load.velocity", {"load.velocity": down(c_e)}, {"load.velocity": c_e})


def _bits(x: float) -> int:
    return struct.unpack("<q", struct.pack("<d", x))[0]


def _float(i: int) -> float:
    return struct.unpack("<d", struct.pack("<q", i))[0]


def test_velocity_whose_strain_underflows():
    """messages.py, check_scales: ``not v / c_e > 0`` is refused (a positive v whose v/c_e underflows to 0); the
    edge is the largest v with v/c_e == 0, found by bisection over the floats."""
    c_e = _c_e("fe-101")
    lo, hi = _bits(TINY), _bits(1e-300)  # v/c_e == 0 at lo, > 0 at hi (positive floats order as their bits)
    assert _float(lo) / c_e == 0 < _float(hi) / c_e
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if _float(mid) / c_e > 0 else (mid, hi)
    zero, positive = _float(lo), _float(hi)
    assert zero / c_e == 0 and positive / c_e > 0 and up(zero) == positive
    assert_edge("fe-101", "load.velocity", {"load.velocity": positive}, {"load.velocity": zero})


# -- bodies.py: check_body -----------------------------------------------------------------------------------------


def test_body_lambda_at_least_one():
    """bodies.py, check_body: an SPH body's ``s.lambda_ < 1 - 1e-12`` is refused."""
    edge = 1 - 1e-12
    assert_edge(PLATE, "solver.lambda", {"solver.lambda": edge}, {"solver.lambda": down(edge)})


def test_body_h_at_least_dp():
    """bodies.py, check_body: an SPH body's ``s.h < b.dp * (1 - 1e-12)`` is refused (the plate's dp = 2 mm)."""
    dp = load_config(PLATE).body.dp
    edge = dp * (1 - 1e-12)
    assert_edge(PLATE, "solver.h", {"solver.h": edge}, {"solver.h": down(edge)})


# -- warnings: derived.py, derive; messages.py, nonlocal_reach_warning ------------------------------------------------


def _unresolved(ell: float) -> bool:
    ws = derive(load_config("fe-101", {**NL, "material.nonlocal_length": ell})).warnings
    assert not any("local damage exactly" in w for w in ws)  # the weight reaches its neighbours here
    return any("is not resolved by the mesh" in w for w in ws)


def test_nonlocal_length_resolved_from_two_elements():
    """derived.py, derive: the warning ``ell < 2 * dp`` (the weight is not resolved by the mesh): none at
    l = 2 dx, one at the float below."""
    edge = 2 * DP_101
    assert not _unresolved(edge)
    assert _unresolved(down(edge))


def _reach(ell: float, weight: str) -> str | None:
    return nonlocal_reach_warning(load_config("fe-101", {**NL, "material.nonlocal_length": ell,
                                                         "material.nonlocal_weight": weight}))


def test_gauss_weight_reaches_the_neighbour_at_the_cut_off():
    """messages.py, nonlocal_reach_warning: a gauss weight reaches the neighbour when ``radius >= dx * (1 - 1e-9)``
    (radius = c l, c = 3, the cut-off inclusive): no warning on the edge, a warning at the float below."""
    bound = DP_101 * (1 - 1e-9)
    ell = _on_edge(lambda x: 3.0 * x, bound, bound / 3)
    assert 3.0 * down(ell) < bound
    # (pins the rule as written: in its 1e-9 window, dx (1 - 1e-9) <= c l < dx, the weights themselves, cut at
    # r <= c l without a tolerance, are still the identity while no warning is given)
    assert _reach(ell, "gauss") is None
    assert "local damage exactly" in _reach(down(ell), "gauss")


def test_bell_weight_edge_excluded():
    """messages.py, nonlocal_reach_warning: a bell weight reaches the neighbour only when ``radius > dx * (1 +
    1e-9)`` (R = sqrt(7) l, its edge exclusive): a warning on the edge, none at the float above."""
    bound = DP_101 * (1 + 1e-9)
    ell = _on_edge(lambda x: math.sqrt(7.0) * x, bound, bound / math.sqrt(7.0))
    assert math.sqrt(7.0) * up(ell) > bound
    # (pins the rule as written: in its window, dx < R <= dx (1 + 1e-9), the weights hold the neighbours at about
    # 1e-18 of the row, not exactly the identity the warning names)
    assert "local damage exactly" in _reach(ell, "bell")
    assert _reach(up(ell), "bell") is None


# -- driver/runner.py: check_memory -----------------------------------------------------------------------------------


def test_memory_need_up_to_the_margin(monkeypatch):
    """driver/runner.py, check_memory: ``need > MEMORY_MARGIN * avail`` is refused (MEMORY_MARGIN = 0.8): a need of
    exactly 0.8 of the available memory runs, one byte less available refuses it, naming geometry.n_x."""
    from tlsph.driver import runner

    need, avail = 4 << 20, 5 << 20
    assert runner.MEMORY_MARGIN == 0.8 and runner.MEMORY_MARGIN * avail == need
    monkeypatch.setattr(runner, "memory_needs", lambda cfg, d=None: {"model": (need, "the model")})
    cfg = load_config("fe-101")
    monkeypatch.setattr(runner, "_available_memory", lambda: avail)
    runner.check_memory(cfg)
    monkeypatch.setattr(runner, "_available_memory", lambda: avail - 1)
    with pytest.raises(InputError) as info:
        runner.check_memory(cfg)
    assert info.value.key == "geometry.n_x" and "GiB are available" in info.value.allowed


# -- cli/main.py: option checks ---------------------------------------------------------------------------------------


def _main(*argv: str) -> tuple[int, str]:
    """:func:`tlsph.cli.main.main` in this process: its exit status and stderr."""
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        rc = cli.main(list(argv))
    return rc, err.getvalue()


def test_threads_at_least_one(monkeypatch):
    """cli/main.py, main: ``args.threads < 1`` is refused: --threads 1 is asked of numba, 0 is refused."""
    import tlsph._numba

    asked = []
    monkeypatch.setattr(tlsph._numba, "request_threads", asked.append)  # (the process keeps its thread count)
    assert _main("--threads", "1", "cases", "--group", "fe") == (0, "")
    assert asked == [1]
    rc, err = _main("--threads", "0", "cases", "--group", "fe")
    assert rc == 2 and "--threads = 0: must be a positive integer" in err and asked == [1]


@pytest.mark.parametrize("option", ["--workers", "--threads-per-worker"])
def test_sweep_options_at_least_one(option, tmp_path):
    """cli/main.py, _cmd_sweep: ``v < 1`` is refused for --workers and --threads-per-worker: with 1 the command goes
    on to read the sweep file (here missing, so that nothing runs), with 0 it stops at the option."""
    missing = str(tmp_path / "none.toml")
    rc, err = _main("sweep", missing, option, "1")
    assert rc == 2 and "sweep file" in err and option not in err, err
    rc, err = _main("sweep", missing, option, "0")
    assert rc == 2 and f"{option} = 0: must be a positive integer" in err, err


def test_bench_thread_counts_at_least_one():
    """cli/main.py, _thread_counts: ``any(n < 1 for n in counts)`` is refused: 1 is a count, 0 is not (the test of
    test_cli_basics gives '0,x', refused for the 'x')."""
    assert cli._thread_counts("1") == "1"
    assert cli._thread_counts("2,1") == "2,1"
    for text in ("0", "1,0"):
        with pytest.raises(InputError) as info:
            cli._thread_counts(text)
        assert info.value.key == "--thread-counts"


# -- cli/calibration.py: _check, check_spacing -----------------------------------------------------------------------


def _calibrate_check(*argv: str) -> str | None:
    """The key of the InputError that ``tlsph calibrate ARGV``'s option check raises (None: it accepts them)."""
    from tlsph.cli.calibration import _check

    try:
        _check(cli._parser().parse_args(["calibrate", *argv]))
    except InputError as e:
        return e.key
    return None


MATERIAL = ("--material-length", "3")


@pytest.mark.parametrize("option,inside,beyond", [
    ("--mesh", ("sph-1d-101", "--mesh", "101"), ("sph-1d-101", "--mesh", "100")),  # 101 <= mesh
    ("--mesh", ("sph-1d-101", "--mesh", "20001"), ("sph-1d-101", "--mesh", "20002")),  # mesh <= 20001
    ("--lambda", (*MATERIAL, "--lambda", "1"), (*MATERIAL, "--lambda", repr(down(1.0)))),  # 1 <= lam
    ("--lambda", (*MATERIAL, "--lambda", "12500000"),
     (*MATERIAL, "--lambda", repr(up(12_500_000.0)))),  # lam <= LAMBDA_MAX
    ("--material-length", ("--material-length", repr(TINY), "--lambda", "1.3"),
     ("--material-length", "0", "--lambda", "1.3")),  # material_length > 0
    ("--dp", (*MATERIAL, "--dp", repr(TINY)), (*MATERIAL, "--dp", "0")),  # dp > 0
    ("--max-runs", (*MATERIAL, "--lambda", "1.3", "--max-runs", "1"),
     (*MATERIAL, "--lambda", "1.3", "--max-runs", "0")),  # max_runs >= 1
], ids=["mesh-lower", "mesh-upper", "lambda-lower", "lambda-upper", "material-length", "dp", "max-runs"])
def test_calibrate_option_bounds(option, inside, beyond):
    """cli/calibration.py, _check: ``101 <= mesh <= 20001``, ``1 <= lam <= LAMBDA_MAX`` (n_x max / 4),
    ``material_length > 0``, ``dp > 0``, ``max_runs >= 1``: the option's value on the bound passes, the nearest
    beyond is refused naming the option."""
    from tlsph.cli.calibration import LAMBDA_MAX

    assert LAMBDA_MAX == 12_500_000
    assert _calibrate_check(*inside) is None
    assert _calibrate_check(*beyond) == option


@pytest.mark.parametrize("side", ["lower", "upper"])
def test_calibrate_spacing_on_the_lattice(side):
    """cli/calibration.py, check_spacing: ``lo * (1 - 1e-9) <= dp <= hi * (1 + 1e-9)`` with lo = length/N_X_MAX,
    hi = length/N_X_MIN: the bound itself passes, the float beyond is refused naming --dp."""
    from tlsph.cli.calibration import N_X_MAX, N_X_MIN, check_spacing

    length = 200.0
    edge = length / N_X_MAX * (1 - 1e-9) if side == "lower" else length / N_X_MIN * (1 + 1e-9)
    check_spacing(edge, length)
    with pytest.raises(InputError) as info:
        check_spacing(down(edge) if side == "lower" else up(edge), length)
    assert info.value.key == "--dp"


# -- driver/sweep.py: _range, parse_sweep ------------------------------------------------------------------------------


def _sweep_error(**data) -> str | None:
    """The key of the InputError :func:`parse_sweep` raises for a sweep of fe-101 (None: it parses)."""
    from tlsph.driver.sweep import parse_sweep

    try:
        parse_sweep({"base": "fe-101", **data})
    except InputError as e:
        return e.key
    return None


def _vary(*nums: int) -> dict:
    keys = ("solver.cfl", "load.velocity", "geometry.n_x")
    return {"vary": {k: {"start": 1, "stop": 2 * n, "num": n} for k, n in zip(keys, nums)}}


def test_sweep_range_num_bounds():
    """driver/sweep.py, _range: ``2 <= num <= MAX_POINTS`` (100 000)."""
    from tlsph.driver.sweep import MAX_POINTS

    assert MAX_POINTS == 100_000
    assert _sweep_error(**_vary(2)) is None and _sweep_error(**_vary(1)) == "[vary] solver.cfl.num"
    assert _sweep_error(**_vary(MAX_POINTS)) is None
    assert _sweep_error(**_vary(MAX_POINTS + 1)) == "[vary] solver.cfl.num"


def test_sweep_range_step_count():
    """driver/sweep.py, _range: a {start, stop, step} range giving ``n > MAX_POINTS`` values is refused: 0..99 999
    by 1 gives 100 000 values and parses, 0..100 000 gives 100 001 and is refused."""
    def steps(stop: int) -> dict:
        return {"vary": {"solver.cfl": {"start": 0, "stop": stop, "step": 1}}}

    assert _sweep_error(**steps(99_999)) is None
    assert _sweep_error(**steps(100_000)) == "[vary] solver.cfl.step"


def test_sweep_point_count():
    """driver/sweep.py, parse_sweep: a grid of ``n_points > MAX_POINTS`` runs is refused: 10 x 10 000 = 100 000
    parses, 11 x 9091 = 100 001 is refused (each range on its own is allowed)."""
    assert _sweep_error(**_vary(10, 10_000)) is None
    assert _sweep_error(**_vary(11, 9091)) == "vary"


def test_sweep_name_length():
    """driver/sweep.py, parse_sweep: the name's ``len(name) <= CASE_MAX_LEN`` (128)."""
    assert _sweep_error(name="s" * 128, **_vary(2)) is None
    assert _sweep_error(name="s" * 129, **_vary(2)) == "name"
