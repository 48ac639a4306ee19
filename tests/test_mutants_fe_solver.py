"""Tests aimed at the mutants of src/tlsph/fe/solver.py (the explicit 1D FE bar model) that survived its tests
(tests/test_fe.py, tests/test_nonlocal.py) in `scripts/mutate.py`. Each test checks what a user of the model sees
(its nodal forces, its time step, its axis profile, the benchmark's kernel costs) and names the mutants it kills."""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.config import load_config
from tlsph.driver.runner import model_for
from tlsph.fe.solver import FEModel, _assemble


def _model(**over):
    return model_for(load_config("fe-101", over))


def _stretched(m, eps0=4e-2):
    """Nodal displacements of a uniform axial strain ``eps0`` (tension for eps0 > 0)."""
    u = np.zeros((m.n, 3))
    u[:, 0] = eps0 * m.dx * np.arange(m.n)
    return u


def test_assembly_reads_only_the_element_stresses():
    """The nodal forces of _assemble depend on the ne element stresses only: the same stresses given as the first
    ne entries of a longer buffer whose next entry is a huge sentinel give the same forces as a plain array (the
    last node sees sigma_{n_x} = 0, not whatever lies past the end).

    Kills ReplaceComparisonOperator_Lt_LtE 1 in _assemble (``sig[i] if i <= ne``: sig[ne] read past the end)."""
    ne = 9
    n = ne + 1
    rng = np.random.default_rng(3)
    sig = rng.standard_normal(ne)
    sig_v = rng.standard_normal(ne)
    buf = np.full(ne + 1, 1e30)
    buf[:ne] = sig
    f0, f1 = np.full((n, 3), np.nan), np.full((n, 3), np.nan)
    g0, g1 = np.full((n, 3), np.nan), np.full((n, 3), np.nan)
    _assemble(sig.copy(), sig_v.copy(), f0, f1)
    _assemble(buf[:ne], sig_v.copy(), g0, g1)
    assert np.array_equal(f0, g0) and np.array_equal(f1, g1)
    assert f0[-1, 0] == -sig[-1] and f0[0, 0] == sig[0]  # f_i = s_i - s_{i-1}, s_{-1} = s_{ne} = 0


@pytest.mark.parametrize("over", [{"solver.bulk_viscosity": False},
                                  {"solver.bulk_viscosity": True, "solver.bulk_viscosity_in_tension": False}])
def test_step_is_dx_over_c_where_no_viscosity_acts(over):
    """Without bulk viscosity, or with it on but the bar stretched (it acts in compression only), the critical step
    after an evaluation with dt > 0 is exactly the acoustic dx / c_e (Q_e = 0 in dx / (Q + sqrt(Q^2 + c^2))).

    Kills NumberReplacer 14 in _strain_viscosity (``q = 1.0``: dx / (1 + sqrt(1 + c^2)) where no viscosity acts)."""
    m = _model(**over)
    ms = m.init_material()
    u = _stretched(m, 1e-6)
    f = np.zeros((2, m.n, 3))
    m.forces(ms, u, np.zeros((m.n, 3)), u.copy(), 0.0, 1e-8, f)
    assert np.all(ms["rate"] > 0)
    assert m.stable_dt(ms) == pytest.approx(m.dx / m.c_e, rel=1e-13, abs=0.0)


def test_axis_profile_has_as_many_fields_as_axis_fields():
    """The axis profile has :data:`FEModel.AXIS_FIELDS` fields (what the runner sizes the profiles by), one value per
    element each.

    Kills NumberReplacer 60 (``AXIS_FIELDS = 7``)."""
    m = _model()
    ms = m.init_material()
    u = _stretched(m)
    ax = m.axis(ms, u, np.zeros((m.n, 3)), u.copy())
    assert len(ax) == FEModel.AXIS_FIELDS
    assert all(a.shape == (m.ne,) for a in ax.values())


# the model arrays each kernel is given to read (besides those it writes, which the test finds by their change)
_READS = {"_strain_viscosity": ("eps_prev",), "update_uniaxial": ("eps",), "release_rate_work": ("eps", "omega"),
          "_assemble": ("sig", "sig_v")}


@pytest.mark.parametrize("model", ["elastic", "damage-linear"])
def test_costs_stream_whole_doubles_and_at_least_the_arrays_each_kernel_touches(model):
    """One evaluation of a stretched bar (damage growing for the damage law), the model's arrays and the force
    channels (NaN before) compared after each kernel: every kernel with a cost entry streams, per element (per node
    for the assembly), a whole number of doubles (all its arrays are float64), at least once each array it writes
    and the arrays it reads, and does some arithmetic.

    Kills ReplaceBinaryOperator_Add_Sub 8 and 9 in costs (``56 - 32``: 24 B an element for a damage update that
    writes six arrays, ``10 - 10``: no flops), NumberReplacer 152, 160, 164 in costs (57 B, 49 B, 65 B: not whole
    doubles)."""
    m = _model(**{"material.model": model})
    assert (m.material.law.code != 0) == (model != "elastic")
    ms = m.init_material()
    u = _stretched(m)
    f = np.full((2, m.n, 3), np.nan)
    snaps = []

    def timer(name):
        snaps.append((name, {k: a.copy() for k, a in ms.items()}, f.copy()))

    before = ({k: a.copy() for k, a in ms.items()}, f.copy())
    m.forces(ms, u, np.zeros((m.n, 3)), u.copy(), 0.0, 1e-8, f, timer)
    if model != "elastic":
        assert np.all(ms["omega"] > 0)
    c = m.costs()
    assert set(c) == {name for name, _, _ in snaps} | {"stable_dt"}
    prev_ms, prev_f = before
    for name, now_ms, now_f in snaps:
        written = [k for k in now_ms if k != "dt_crit" and not np.array_equal(now_ms[k], prev_ms[k], equal_nan=True)]
        nbytes = sum(now_ms[k].nbytes for k in set(written) | set(_READS[name]))
        if not np.array_equal(now_f, prev_f, equal_nan=True):
            nbytes += now_f.nbytes
        per = m.n if name == "_assemble" else m.ne
        b, fl = c[name]
        assert b >= nbytes, (name, b, nbytes, written)
        assert (b / per) % 8 == 0, (name, b / per)
        assert fl > 0, name
        prev_ms, prev_f = now_ms, now_f
    assert c["stable_dt"] == (0.0, 0.0)
