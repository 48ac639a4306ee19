"""Operator identities of the SPH stress terms on every boundary treatment (issue 19).

Two identities are checked for 1D, 2D and 3D lattices, with each ``geometry.symmetry_planes`` setting (all,
lower, none) and both ``geometry.lateral_motion`` settings (restricted, free):

* a uniform stress is in equilibrium: ``equations.stress_forces`` of Q = P A^-T gives no force on any particle
  that a free surface does not reach, the particles next to the symmetry planes and the ends of the free bar
  included;
* the adjoint identity sum_i f_i . v_i = -sum_i V_i P_i : dF_i/dt, with dF/dt from
  ``equations.deformation_gradient`` applied to u = v (F - I is linear in u), for random v and random P per
  particle, every component included: the exact work of the internal forces that the energy ledger relies on.

Both read the reflection signs of the image neighbours, so a flipped y or z sign of an image entry in
``stress_forces`` or in ``deformation_gradient`` breaks them (issue 19: such a mutant passed every test, because
every tested bar with planes had its lateral motion fixed). A compiled kernel cannot be monkeypatched, so
:func:`test_identities_detect_a_wrong_reflection` shows the detection on a small numpy reference implementation
of the two kernels that can be given the wrong sign on purpose.
"""

from __future__ import annotations

import numpy as np
import pytest

from tlsph.body.geometry import FREE
from tlsph.config import load_config
from tlsph.driver.runner import model_for
from tlsph.sph import equations

LATTICES = {  # small lattices: every particle is within a few h of a plane or an end
    1: ("sph-1d-101", {"geometry.n_x": 21}),
    2: ("sph-2d-101", {"geometry.n_x": 21, "geometry.n_t": 5}),
    3: ("sph-3d-101", {"geometry.n_x": 15, "geometry.n_t": 3}),
}
PLANES = ("all", "lower", "none")
LATERAL = ("restricted", "free")
_MODELS: dict = {}


def _model(dim: int, planes: str, lateral: str, **extra):
    key = (dim, planes, lateral, tuple(sorted(extra.items())))
    if key not in _MODELS:
        case, ov = LATTICES[dim]
        _MODELS[key] = model_for(load_config(case, {**ov, "geometry.symmetry_planes": planes,
                                                    "geometry.lateral_motion": lateral, **extra}))
    return _MODELS[key]


def _sym(rng, k=None):
    a = rng.standard_normal((3, 3) if k is None else (k, 3, 3))
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def _uniform_stress(dim: int, planes: str, rng) -> np.ndarray:
    """A uniform stress that is an equilibrium state of the bar's lateral boundary treatment.

    A uniform field must be compatible with the mirrors: under the reflection S across a plane normal to y,
    P' = S P S flips the shear components xy and yz (z: xz and yz), so a uniform stress is its own image only if
    those vanish. With planes on ("all", "lower") the stress is therefore diagonal. Where a long face is free
    ("lower": the upper faces, "none": all of them), a uniform stress is an equilibrium only if it puts no
    traction on that face, P n = 0: the components along that face's normal vanish too (otherwise the particles
    within 2h of the face carry the traction as a force, correctly). What remains:

    * 1D: a random full symmetric P (no planes, no long faces; the lateral components still enter the forces);
    * 2D/3D, planes "all": a random diagonal P, lateral components included;
    * 2D, "lower" or "none": P_xx, P_zz, P_xz (z is no dimension of the 2D lattice, y is the free normal);
    * 3D, "lower" or "none": P_xx only.
    """
    P = _sym(rng)
    if dim == 1:
        return P
    P = np.diag(np.diag(P)) if planes == "all" else P
    if planes != "all":
        keep = np.zeros((3, 3), bool)
        keep[0, 0] = True
        if dim == 2:
            keep[2, 2] = keep[0, 2] = keep[2, 0] = True
        P = np.where(keep, P, 0.0)
    return P


def _deep(model) -> np.ndarray:
    """Particles that the free surfaces at the outer ends of the driven layers do not reach: their own kernel
    support and those of all their neighbours are complete along x (no lattice position within 2h missing).
    The stress operator reaches two supports deep (f_i reads Q_j = P_j A_j^-T of its neighbours). With the default
    driven layers (2h) this leaves out only the first free particle at each end of the free bar. The long faces
    are kept in: the stress of :func:`_uniform_stress` puts no traction on a free long face."""
    X = model.lat.X[:, 0]
    dp, h = model.dp, model.h
    complete = (X - X.min() + dp >= 2 * h - 1e-9 * dp) & (X.max() - X + dp >= 2 * h - 1e-9 * dp)
    p = model.pairs
    rows = np.repeat(np.arange(model.n), np.diff(p.indptr.astype(np.int64)))
    bad = np.zeros(model.n, bool)
    np.logical_or.at(bad, rows, ~complete[p.nbr])
    return complete & ~bad


def _stress_forces(model, P):
    n = model.n
    Q = np.zeros((n, 3, 3))
    f = np.zeros((n, 3))
    equations.corrected_stress(np.ascontiguousarray(P), model.pairs.Ainv, Q)
    equations.stress_forces(model.pairs, model.V, Q, f)
    return Q, f


@pytest.mark.parametrize("lateral", LATERAL)
@pytest.mark.parametrize("planes", PLANES)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_uniform_stress_gives_no_force(dim, planes, lateral):
    """A uniform stress (lateral components included, as far as the boundary admits them, see
    :func:`_uniform_stress`) gives zero force to round-off on every particle the outer free ends do not reach
    (:func:`_deep`): every particle next to a plane, every free particle but the first one at each end of the
    free bar (for that one see the next test).

    Catches: a wrong reflection sign of an image entry in ``stress_forces`` (an O(1) lateral force next to a
    plane, issue 19), a wrong sign of the Q_i b_i term, or a correction matrix applied on the wrong side.
    """
    rng = np.random.default_rng(100 * dim + 10 * PLANES.index(planes) + LATERAL.index(lateral))
    m = _model(dim, planes, lateral)
    if dim > 1 and planes != "none":
        assert m.nb.n_image_pairs > 0
    P = _uniform_stress(dim, planes, rng)
    _, f = _stress_forces(m, np.broadcast_to(P, (m.n, 3, 3)))
    scale = np.abs(P).max() * m.V[0] / m.dp
    deep = _deep(m)
    assert np.all(deep[np.abs(m.lat.X[:, 0]) < m.dp])  # the middle of the bar, next to the planes, is deep
    free = m.lat.kind == FREE
    first = free & (np.abs(np.abs(m.lat.X[:, 0]) - (m.lat.n_x - 1) / 2 * m.dp) < 1e-9 * m.dp)
    assert np.array_equal(deep[free], ~first[free])
    assert np.abs(f[deep]).max() < 1e-12 * scale
    # the outer ends do carry the traction (not vacuous)
    assert np.abs(f[~deep]).max() > 1e-3 * scale


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_uniform_stress_no_force_on_any_free_particle_with_thick_driven_layers(dim):
    """With driven layers 4h thick, no free particle is reached by the outer free surfaces: a uniform stress gives
    zero force on every free particle, the ones next to the ends of the free bar included.

    (With the default 2h the particle next to each end feels a force of about 0.3 % of |P| V/dp: its driven
    neighbours' supports reach the outer surface, and the adjoint form carries their correction matrices.)
    Catches: a wrong sign of the Q_i b_i term or of the neighbours' terms in ``stress_forces``.
    """
    rng = np.random.default_rng(7 + dim)
    m = _model(dim, "all", "free", **{"geometry.driven_thickness": 4.0})
    P = _uniform_stress(dim, "all", rng)
    _, f = _stress_forces(m, np.broadcast_to(P, (m.n, 3, 3)))
    scale = np.abs(P).max() * m.V[0] / m.dp
    assert np.abs(f[m.lat.kind == FREE]).max() < 1e-12 * scale


def _adjoint_error(model, v, P, f=None, dF=None):
    """|sum f.v + sum V P : dF| relative to sum_i V_i |P_i : dF_i|, with f and dF from the compiled kernels unless
    given."""
    n = model.n
    if dF is None:
        F = np.zeros((n, 3, 3))
        equations.deformation_gradient(model.pairs, np.ascontiguousarray(v), F)
        dF = F - np.eye(3)
    if f is None:
        _, f = _stress_forces(model, P)
    power = np.einsum("ia,ia->", f, v)
    terms = model.V * np.einsum("iab,iab->i", P, dF)
    return abs(power + terms.sum()) / np.abs(terms).sum()


@pytest.mark.parametrize("lateral", LATERAL)
@pytest.mark.parametrize("planes", PLANES)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_adjoint_identity_stress_power_equals_stress_work_rate(dim, planes, lateral):
    """sum_i f_i . v_i = -sum_i V_i P_i : dF_i/dt for random v on every DOF and random P per particle (all nine
    components), to 1e-12; again with v on the DOFs the model leaves free (``lateral_motion``) only.

    The identity is algebraic (it holds for any v and P): it pairs each image entry of a row with the entry of
    the image's source that sees the mirror of the row's particle, so it checks the reflection signs of
    ``deformation_gradient`` and ``stress_forces`` together. Catches: a flipped y or z sign of an image entry in
    either kernel (issue 19), a dropped S on Q_j, a wrong sign of the -u_i (x) b_i or Q_i b_i terms, an image
    set that is not closed under the reflections.
    """
    rng = np.random.default_rng(1000 + 100 * dim + 10 * PLANES.index(planes) + LATERAL.index(lateral))
    m = _model(dim, planes, lateral)
    v = rng.standard_normal((m.n, 3))
    P = rng.standard_normal((m.n, 3, 3))
    assert _adjoint_error(m, v, P) < 1e-12
    assert _adjoint_error(m, v * m.free, _sym(rng, m.n)) < 1e-12


# -- a numpy reference of the two kernels, with a deliberately wrong reflection on request ---------------------------


def pairs_w(pairs):
    """w_ij = V_j grad_i W_ij per entry, from the pair geometry table."""
    return pairs.table[pairs.geo.astype(np.int64), 3:6]


def _rows(pairs):
    return np.repeat(np.arange(len(pairs.indptr) - 1), np.diff(pairs.indptr.astype(np.int64)))


def _image_signs(pairs, flip: str | None = None):
    """Per-entry diagonal of S (entries, 3); ``flip`` ("y" or "z") negates that sign on every image entry (the
    mutant)."""
    code = pairs.code.astype(np.int64)
    s = np.ones((len(code), 3))
    s[:, 1] = np.where(code & 1, -1.0, 1.0)
    s[:, 2] = np.where(code & 2, -1.0, 1.0)
    if flip is not None:
        img = np.zeros(len(code), bool)
        for i in range(len(pairs.indptr) - 1):
            img[pairs.isplit[i]:pairs.indptr[i + 1]] = True
        s[img, "xyz".index(flip)] *= -1.0
    return s


def _ref_stress_forces(pairs, V, Q, flip=None):
    """f_i = V_i (Q_i b_i + sum_j S Q_j S w_ij); ``flip`` gets the output sign of image entries wrong."""
    s_in = _image_signs(pairs)
    s_out = _image_signs(pairs, flip)
    q = np.einsum("kab,kb->ka", Q[pairs.nbr], s_in * pairs_w(pairs)) * s_out
    acc = np.einsum("iab,ib->ia", Q, pairs.b)
    rows = _rows(pairs)
    for a in range(3):
        acc[:, a] += np.bincount(rows, weights=q[:, a], minlength=len(V))
    return V[:, None] * acc


def _ref_deformation_gradient(pairs, u, flip=None):
    """F_i = I + (sum_j S u_j (x) w_ij - u_i (x) b_i) A_i^-1; ``flip`` gets the sign of S u_j wrong on images."""
    s = _image_signs(pairs, flip)
    n = len(pairs.indptr) - 1
    G = -np.einsum("ia,ib->iab", u, pairs.b)
    outer = np.einsum("ka,kb->kab", s * u[pairs.nbr], pairs_w(pairs))
    rows = _rows(pairs)
    for a in range(3):
        for b in range(3):
            G[:, a, b] += np.bincount(rows, weights=outer[:, a, b], minlength=n)
    return np.eye(3) + G @ pairs.Ainv


@pytest.mark.parametrize("mutant", ["stress_forces y", "stress_forces z", "deformation_gradient y"])
def test_identities_detect_a_wrong_reflection(mutant):
    """The identities see a wrong reflection sign: the numpy reference kernels agree with the compiled ones to
    round-off and satisfy both identities; with one image sign flipped (the mutant of issue 19 that survived
    every test) the adjoint identity fails by O(1) on a 3D bar with planes "all" and free lateral motion, and a
    flipped stress-force sign also gives a uniform diagonal stress an O(1) lateral force next to the planes.

    This is the evidence that the tests above catch the mutant: numba's compiled kernels cannot be monkeypatched.
    """
    kernel, axis = mutant.split()
    rng = np.random.default_rng(19)
    m = _model(3, "all", "free")
    pairs, n = m.pairs, m.n
    v = rng.standard_normal((n, 3))
    P = rng.standard_normal((n, 3, 3))
    Q, f = _stress_forces(m, P)
    F = np.zeros((n, 3, 3))
    equations.deformation_gradient(pairs, v, F)
    f_ref = _ref_stress_forces(pairs, m.V, Q)
    F_ref = _ref_deformation_gradient(pairs, v)
    assert np.abs(f_ref - f).max() < 1e-12 * np.abs(f).max()
    assert np.abs(F_ref - F).max() < 1e-12 * np.abs(F - np.eye(3)).max()
    assert _adjoint_error(m, v, P, f=f_ref, dF=F_ref - np.eye(3)) < 1e-12

    if kernel == "stress_forces":
        f_bad = _ref_stress_forces(pairs, m.V, Q, flip=axis)
        assert _adjoint_error(m, v, P, f=f_bad, dF=F_ref - np.eye(3)) > 1e-4
        # the uniform-stress test sees it too
        Pu = np.broadcast_to(np.diag([1.0, 0.7, 0.4]), (n, 3, 3))
        Qu, fu = _stress_forces(m, Pu)
        deep = _deep(m)
        scale = m.V[0] / m.dp
        assert np.abs(fu[deep]).max() < 1e-12 * scale
        assert np.abs(_ref_stress_forces(pairs, m.V, Qu)[deep]).max() < 1e-12 * scale
        bad = _ref_stress_forces(pairs, m.V, Qu, flip=axis)[deep]
        assert np.abs(bad[:, "xyz".index(axis)]).max() > 1e-2 * scale
    else:
        F_bad = _ref_deformation_gradient(pairs, v, flip=axis)
        assert _adjoint_error(m, v, P, f=f_ref, dF=F_bad - np.eye(3)) > 1e-4
