"""Tests aimed at the mutants of src/tlsph/sph/solver.py (the SPH model's set-up) that survived its tests
(tests/test_sph_core.py, tests/test_symmetry_planes.py) in `scripts/mutate.py` (issue 29). Each test checks what
a user of the model sees (its forces, its time step, its memory estimate, the benchmark's kernel costs) and names
the mutants it kills."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from tlsph.config import load_config
from tlsph.driver.runner import model_for

VISCOUS = {"solver.av_alpha": 0.0, "solver.av_beta": 0.5, "solver.hourglass": 0.0}


def _model(case="sph-1d-101", **over):
    return model_for(load_config(case, over))


def _forces(m, v, dt=1e-9, names=None):
    n = m.n
    ms = m.init_material()
    u = np.zeros((n, 3))
    x = m.lat.X.copy()
    f = np.zeros((3, n, 3))
    m.forces(ms, u, v, x, 0.0, dt, f, names.append if names is not None else None)
    return ms, x, f


def test_bulk_viscosity_alone_acts_and_shortens_the_step():
    """Monaghan's beta term alone (alpha = 0, no hourglass control) gives viscous forces under compression and
    shortens the step with the largest approach rate: dt = h / (c_e + 0.6 beta mu_max).

    Kills NumberReplacer in _operators (``av_beta > 1``: the stabilisation kernel skipped) and in stable_dt
    (``av_beta > 1``: the step not shortened)."""
    m = _model(**{**VISCOUS, "solver.av_beta": 0.5})
    v = np.zeros((m.n, 3))
    v[:, 0] = -1e3 * (m.lat.X[:, 0] - m.lat.X[:, 0].mean())  # the bar squeezed towards its centre
    ms, _, f = _forces(m, v)
    assert np.abs(f[1]).max() > 0 and ms["mu_max"].max() > 0
    assert not np.any(f[2])  # no hourglass control
    ms0 = m.init_material()
    assert m.stable_dt(ms0) == pytest.approx(m.h / m.c_e, rel=1e-14)
    ms0["mu_max"][:] = 2.0e5
    assert m.stable_dt(ms0) == pytest.approx(m.h / (m.c_e + 0.6 * 0.5 * 2.0e5), rel=1e-14)


def test_no_hourglass_control_builds_without_a_warning_and_steps_at_h_over_c():
    """hourglass = 0 (and no viscosity): no hourglass bound is computed (no division by zero warned about), and
    the step is the acoustic one, h / c_e.

    Kills ReplaceComparisonOperator_Gt_GtE in _operators (``hourglass >= 0``: 2 / sqrt(0) computed, a
    RuntimeWarning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = _model(**{**VISCOUS, "solver.av_beta": 0.0})
    assert m.stable_dt(m.init_material()) == pytest.approx(m.h / m.c_e, rel=1e-14)


def test_xsph_moves_the_particles_with_their_smoothed_velocity():
    """With XSPH a uniform velocity is its own average: every particle moves by dt v.

    Kills NumberReplacer in _operators (``np.zeros((n, 4))``: the XSPH scratch of the wrong shape)."""
    m = _model(**{"solver.xsph": 0.5})
    v = np.zeros((m.n, 3))
    v[:, 0] = 2.0
    X = m.lat.X.copy()
    _, x, _ = _forces(m, v, dt=1e-6)
    np.testing.assert_allclose(x[:, 0] - X[:, 0], 2e-6, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(x[:, 1:], X[:, 1:])


def test_the_memory_estimate_covers_the_neighbour_list():
    """The estimate of the neighbour list's bytes (what the memory check counts) is at least what the built list
    holds.

    Kills ReplaceBinaryOperator_Add_Sub in memory_parts (``BYTES_PER_PAIR - 8``: 3 B an entry)."""
    for case in ("sph-1d-101", "sph-2d-101"):
        m = _model(case)
        parts = m.memory_parts(m.bar.n_x, m.bar.dimension, m.n, m.h / m.dp)
        assert parts["neighbour list"][0] >= m.nb.nbytes, case
        assert m.memory_estimate(m.bar.n_x, m.bar.dimension, m.n, m.h / m.dp) == sum(b for b, _ in parts.values())


@pytest.mark.parametrize("xsph", [0.0, 0.5])
def test_costs_name_each_profiled_kernel_and_count_what_it_streams(xsph):
    """costs() has one entry per kernel that forces() times (by the timer's names) and stable_dt: never a negative
    count, no flops for the copy of x, and a kernel that loops over the neighbour list streams at least its per-entry
    arrays (neighbour index and geometry row) once.

    Kills ReplaceComparisonOperator_Gt_LtE in costs (``s.xsph <= 0``: the xsph kernel's entry without XSPH),
    NumberReplacer (``"copy x": (48 * n, -1.0)``), ReplaceBinaryOperator_Mul_Div (``per_entry / P`` in
    stress_forces, ``48 / n`` in copy x)."""
    m = _model(**{"solver.xsph": xsph})
    names = []
    v = np.zeros((m.n, 3))
    _forces(m, v, names=names)
    c = m.costs()
    assert set(c) == set(names) | {"stable_dt"}
    assert all(b >= 0 and fl >= 0 for b, fl in c.values())
    nb = m.nb
    per_entry = (nb.nbr.itemsize + nb.geo.itemsize) * nb.n_pairs
    for k in ("deformation_gradient", "stress_forces", "stabilisation_forces", "xsph_velocity"):
        if k in c:
            assert c[k][0] >= per_entry and c[k][1] > 0, k
    if "copy x" in c:  # u read and x written, three doubles each per particle
        assert c["copy x"] == (48.0 * m.n, 0.0)


def test_costs_per_particle_as_documented():
    """The per-particle counts costs() documents: corrected_stress reads sig and Ainv and writes Q (27 doubles a
    particle) with 9 x (3 mul + 2 add) flops; every count grows with the bar (201 particles against 101, the same
    lambda: about twice each), the stabilisation's 43 flops a particle included.

    Kills NumberReplacer (``45`` to ``44``) and ReplaceBinaryOperator_Mul_Div (``45 / n``, ``43 / n``) in costs."""
    small, large = _model("sph-1d-101"), _model("sph-1d-101", **{"geometry.n_x": 201})
    assert small.h / small.dp == pytest.approx(large.h / large.dp)
    for m in (small, large):
        assert m.costs()["corrected_stress"] == (216.0 * m.n, 45.0 * m.n)
        s = m.solver
        fp = (40 if (s.av_alpha > 0 or s.av_beta > 0) else 0) + (43 if s.hourglass > 0 else 0)
        nb = m.nb
        flops = m.costs()["stabilisation_forces"][1]
        assert flops - fp * nb.n_pairs - 8 * nb.n_image_pairs == pytest.approx(43.0 * m.n)
    cs, cl = small.costs(), large.costs()
    ratio = large.n / small.n
    for k in cs:
        for a, b in zip(cs[k], cl[k]):
            if a:
                assert 0.8 * ratio < b / a < 1.2 * ratio, k


def test_a_longer_neighbour_list_costs_its_entries_in_every_pair_loop():
    """The bar with a larger h (more neighbours each, a few more driven particles): every kernel that loops over
    the neighbour list streams at least the per-entry arrays of the extra entries more (4 B index + 2 B geometry
    row each).

    Kills ReplaceBinaryOperator_Mul_Div in costs (``per_entry / P`` in stress_forces)."""
    short, long_ = _model(**{"solver.lambda": 1.3}), _model(**{"solver.lambda": 3.0})
    assert long_.nb.n_pairs > 2 * short.nb.n_pairs
    nb = long_.nb
    extra = (nb.nbr.itemsize + nb.geo.itemsize) * (long_.nb.n_pairs - short.nb.n_pairs)
    cs, cl = short.costs(), long_.costs()
    for k in ("deformation_gradient", "stress_forces", "stabilisation_forces"):
        assert cl[k][0] - cs[k][0] >= extra, k
        assert cl[k][1] > cs[k][1], k


@pytest.mark.parametrize("case", ["sph-1d-101", "sph-2d-101", "sph-3d-101"])
def test_the_memory_estimate_covers_the_geometry_table(case):
    """The estimate of the geometry table (one row of 18 floats, the table and its tiled gradients, per lattice
    offset within 2h) covers the rows the built list holds, in 1D, 2D and 3D; and info() reports lambda = h / dp.

    Kills ReplaceBinaryOperator_Mul_Div (``math.pi / r * r``, ``4 / 3 * math.pi / r**3``) and Pow_Mul
    (``r*3``) in memory_parts, and Div_Mul in info (``self.h * self.dp``)."""
    m = _model(case, **({"geometry.n_x": 21} if "3d" in case else {}))
    parts = m.memory_parts(m.bar.n_x, m.bar.dimension, m.n, m.h / m.dp)
    assert parts["neighbour table"][0] >= m.nb.table.shape[0] * 18 * 8
    assert m.info["lambda"] == pytest.approx(1.3) and m.info["table_rows"] == m.nb.table.shape[0]


def test_without_xsph_the_positions_are_the_displacements():
    """Without XSPH forces() sets x to u (the positions the state records) and times a "copy x", not the XSPH
    kernel.

    Kills AddNot in forces (``if not s.xsph > 0``)."""
    m = _model(**{"solver.xsph": 0.0})
    n = m.n
    ms = m.init_material()
    u = np.full((n, 3), 1e-6)
    v = np.ones((n, 3))
    x = np.zeros((n, 3))
    names = []
    m.forces(ms, u, v, x, 0.0, 1e-3, np.zeros((3, n, 3)), names.append)
    np.testing.assert_array_equal(x, u)
    assert names[0] == "copy x" and "xsph_velocity" not in names


def test_the_deformation_gradient_counts_two_sign_products_per_image_entry():
    """costs(): the deformation gradient's flops are 9 FMA per entry plus 2 sign products per image entry
    (a 2D bar has image particles across its long faces) plus 81 per particle, as its comment counts them.

    Kills NumberReplacer in costs (``1 * Pi``)."""
    m = _model("sph-2d-101")
    nb = m.nb
    assert nb.n_image_pairs > 0
    assert m.costs()["deformation_gradient"][1] == 18 * nb.n_pairs + 2 * nb.n_image_pairs + 81 * m.n
