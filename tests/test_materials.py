"""The damage-linear material (eqs. 4-1, 4-2) against its closed forms; the ``tlsph show`` velocity check.

Table 4-1: E = 70800 MPa, nu = 0.125, eps_i = 0.022, eps_f = 0.060; M = 73422.2 MPa, so the peak stress is
M eps_i = 1615.29 MPa and the fracture energy density g_f = 1/2 M eps_i eps_f = 48.4587 mJ/mm^3.
"""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tlsph.config import load_config
from tlsph.physics import damage, materials as mat
from tlsph.physics.elasticity import elastic_constants
from tlsph.problem.build import material_params

E, NU, EI, EF = 70800.0, 0.125, 0.022, 0.060
LAM, MU, M = elastic_constants(E, NU)
LAW = damage.LinearSoftening(EI, EF)
RHO = 1.55e-9


def params(comp=False, law=LAW):
    return mat.MaterialParams(RHO, LAM, MU, M, law, comp)


def update_uniaxial(e, st, comp=False):
    """One uniaxial update of the point state ``st`` with the local driving strain."""
    mat.update_uniaxial(e, mat.NO_DRIVE, st, M, LAW.params(comp))


def omega_ref(kappa):
    """Eq. (4-2), written independently of the code: 0 below eps_i, 1 from eps_f on."""
    k = np.asarray(kappa, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        w = EF * (k - EI) / (k * (EF - EI))
    return np.where(k <= EI, 0.0, np.where(k >= EF, 1.0, w))


def test_constants():
    assert M == pytest.approx(73422.2222222, rel=1e-12)
    assert LAM == pytest.approx(70800 * 0.125 / (1.125 * 0.75), rel=1e-14)
    assert MU == pytest.approx(70800 / 2.25, rel=1e-14)
    assert params().M == pytest.approx(M, rel=1e-15)
    p = material_params(load_config("fe-101").material)
    assert p == params()
    assert p.c_e == pytest.approx(6882526.834472942, rel=1e-15)
    assert LAW.fracture_energy_density(M) == pytest.approx(48.45867, rel=1e-6)


def test_closed_form_curve():
    s = LAW.softening_curve([0.0, 0.011, EI, 0.041, EF, 0.08], M)
    assert s[0] == 0 and s[1] == pytest.approx(M * 0.011)
    assert s[2] == pytest.approx(M * EI) and s[2] == pytest.approx(1615.2889, rel=1e-7)  # peak
    assert s[3] == pytest.approx(M * EI / 2, rel=1e-12)  # half way down the softening branch
    assert s[4] == 0 and s[5] == 0
    # the tangent of eq. (4-1), with M for E in uniaxial strain
    e = np.array([0.03, 0.031])
    sl = np.diff(LAW.softening_curve(e, M))[0] / 0.001
    assert sl == pytest.approx(-M * EI / (EF - EI), rel=1e-9)


def test_monotonic_path_is_the_curve():
    """Loading path eps = kappa: (1 - omega) M eps = M eps_i (eps_f - eps)/(eps_f - eps_i), to round-off."""
    eps = np.sort(np.concatenate([np.linspace(0, 0.07, 701), [EI, EF]]))
    sig, w, k = mat.uniaxial_path(eps, params())
    assert np.array_equal(k, eps)
    assert np.allclose(w, omega_ref(eps), rtol=0, atol=1e-15)
    ref = LAW.softening_curve(eps, M)
    assert np.max(np.abs(sig - ref)) <= 1e-12 * M * EI
    soft = (eps > EI) & (eps < EF)
    assert np.allclose(sig[soft], M * EI * (EF - eps[soft]) / (EF - EI), rtol=1e-13, atol=1e-10)
    i = np.flatnonzero(eps == EI)[0]
    assert sig[i] == pytest.approx(M * EI, rel=1e-14) and w[i] == 0.0
    assert sig[np.flatnonzero(eps == EF)[0]] == 0.0
    assert np.all(w[eps >= EF] == 1.0)


def test_dissipated_energy_to_full_damage_is_g_f():
    """Work of the stress along a monotonic path to eps_f, less the stored energy (0 there), is g_f."""
    eps_path = np.concatenate([np.linspace(0, EI, 11), np.linspace(EI, EF, 101)[1:]])
    e, st = np.zeros(1), mat.point_state(1, tensor=False)
    for val in eps_path:
        e[0] = val
        update_uniaxial(e, st)
    u, w, wk = st.U, st.omega, st.work
    assert u[0] == pytest.approx(0.0, abs=1e-9) and w[0] == 1.0
    assert wk[0] - u[0] == pytest.approx(LAW.fracture_energy_density(M), rel=1e-12)


def test_dissipated_energy_partial_damage():
    """Load to kappa on the branch, unload on the secant to 0: D = g_f (kappa - eps_i)/(eps_f - eps_i)
    = 1/2 M eps_i kappa omega (docs/theory.md); the trapezoidal work is exact on these straight segments."""
    kap = 0.035
    eps_path = np.concatenate([np.linspace(0, EI, 5), np.linspace(EI, kap, 14)[1:], np.linspace(kap, 0, 8)[1:]])
    e, st = np.zeros(1), mat.point_state(1, tensor=False)
    for val in eps_path:
        e[0] = val
        update_uniaxial(e, st)
    s, w, u, wk = st.sig, st.omega, st.U, st.work
    g_f = LAW.fracture_energy_density(M)
    assert u[0] == 0.0 and s[0] == 0.0
    assert wk[0] == pytest.approx(g_f * (kap - EI) / (EF - EI), rel=1e-12)
    assert wk[0] == pytest.approx(0.5 * M * EI * kap * w[0], rel=1e-12)


def test_secant_unloading_and_reloading():
    k0 = 0.035
    w0 = float(omega_ref(k0))
    path = np.concatenate([np.linspace(0, k0, 36), np.linspace(k0, 0, 36)[1:], np.linspace(0, k0, 36)[1:],
                           np.linspace(k0, 0.045, 11)[1:]])
    sig, w, k = mat.uniaxial_path(path, params())
    j = 35  # the first time kappa = k0
    assert path[j] == k0
    after = slice(j, len(path) - 10)
    # unloading to the origin and reloading on the same secant of slope (1 - omega) M, omega frozen
    assert np.all(w[after] == w[j]) and w[j] == pytest.approx(w0, rel=1e-14)
    assert np.allclose(sig[after], (1 - w0) * M * path[after], rtol=1e-13, atol=1e-12)
    assert sig[j + 35] == 0.0 and path[j + 35] == 0.0  # back at the origin, no residual stress
    # beyond kappa the loading curve resumes
    tail = slice(len(path) - 10, None)
    assert np.allclose(sig[tail], LAW.softening_curve(path[tail], M), rtol=1e-12, atol=1e-9)


def test_irreversibility_and_elastic_model():
    path = [0.0, 0.03, 0.01, 0.025, 0.04, 0.0, 0.05]
    _, w, k = mat.uniaxial_path(path, params())
    assert np.all(np.diff(w) >= 0) and np.all(np.diff(k) >= 0)
    assert k.tolist() == [0.0, 0.03, 0.03, 0.03, 0.04, 0.04, 0.05]
    s, w, _ = mat.uniaxial_path(path, params(law=damage.NoDamage()))
    assert np.all(w == 0) and np.allclose(s, M * np.asarray(path), rtol=1e-15)


def test_tension_only_vs_compression_damage():
    """Compression never drives damage; by default a damaged point carries full compression (closed crack)."""
    path = [0.04, 0.0, -0.01, -0.02]
    w0 = float(omega_ref(0.04))
    s_t, w_t, _ = mat.uniaxial_path(path, params(comp=False))
    s_c, w_c, _ = mat.uniaxial_path(path, params(comp=True))
    assert np.all(w_t == w0) and np.all(w_c == w0)
    assert s_t[0] == s_c[0] == pytest.approx((1 - w0) * M * 0.04, rel=1e-14)
    assert s_t[2:] == pytest.approx(M * np.array([-0.01, -0.02]), rel=1e-15)
    assert s_c[2:] == pytest.approx((1 - w0) * M * np.array([-0.01, -0.02]), rel=1e-14)
    # a virgin point in compression: no damage either way, even far beyond -eps_f
    for comp in (False, True):
        s, w, k = mat.uniaxial_path([-0.03, -0.1], params(comp))
        assert np.all(w == 0) and np.all(k == 0) and s == pytest.approx(M * np.array([-0.03, -0.1]))
    # the same rule in 3D (tr eps < 0 there)
    F = np.array([np.diag([1.04, 1, 1]), np.diag([0.98, 1, 1])])
    for comp, fac in ((False, 1.0), (True, 1 - w0)):
        sig, w = mat.tensor_path(F, params(comp))
        assert sig[1, 0, 0] == pytest.approx(fac * M * -0.02, rel=1e-14)
        assert sig[1, 1, 1] == pytest.approx(fac * LAM * -0.02, rel=1e-14)


def test_3d_uniaxial_strain_reproduces_1d():
    """F = diag(1 + e, 1, 1) through tensor_path: sigma_xx and omega equal the 1D path; lateral stress
    sigma_yy = sigma_zz = lam e (1 - omega) = nu/(1 - nu) sigma_xx."""
    e = np.concatenate([np.linspace(0, 0.045, 46), np.linspace(0.045, -0.01, 12)[1:], np.linspace(-0.01, 0.065, 16)])
    F = np.zeros((len(e), 3, 3))
    F[:] = np.eye(3)
    F[:, 0, 0] += e
    for comp in (False, True):
        sig3, w3 = mat.tensor_path(F, params(comp))
        sig1, w1, _ = mat.uniaxial_path(e, params(comp))
        # (1 + e) - 1 differs from e by round-off (~1e-17), so omega agrees to ~1e-14, not bit for bit
        assert np.allclose(w3, w1, rtol=0, atol=1e-13)
        assert np.allclose(sig3[:, 0, 0], sig1, rtol=1e-12, atol=1e-9)
        fac = np.where((e > 0) | comp, 1 - w1, 1.0)
        assert np.allclose(sig3[:, 1, 1], LAM * e * fac, rtol=1e-12, atol=1e-9)
        assert np.array_equal(sig3[:, 1, 1], sig3[:, 2, 2])
        assert np.allclose(sig3[:, 1, 1], NU / (1 - NU) * sig3[:, 0, 0], rtol=1e-13, atol=1e-11)
        off = sig3[:, [0, 0, 1], [1, 2, 2]]
        assert np.all(off == 0)


def _rotation(a, b, c):
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return rz @ ry @ rx


def test_rotated_uniaxial_strain_same_damage():
    """The driving strain is the largest principal strain: a rotated uniaxial strain damages the same, and the
    stress is the rotated uniaxial stress (the law is isotropic)."""
    R = _rotation(0.7, -0.4, 1.9)
    e = np.linspace(0, 0.05, 26)
    F = np.array([np.eye(3) + R @ np.diag([x, 0, 0]) @ R.T for x in e])  # symmetric F: eps = R diag(e,0,0) R^T
    sig_r, w_r = mat.tensor_path(F, params())
    F0 = np.array([np.diag([1 + x, 1, 1]) for x in e])
    sig0, w0 = mat.tensor_path(F0, params())
    assert np.allclose(w_r, w0, rtol=0, atol=1e-12)
    assert np.allclose(sig_r, R @ sig0 @ R.T, rtol=0, atol=1e-9 * M * EI)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-3.2, 3.2), min_size=3, max_size=3), st.lists(st.floats(-0.03, 0.08), min_size=3, max_size=3))
def test_driving_strain_is_max_principal(angles, principal):
    """A general strain state (principal strains in a rotated frame): omega = omega(largest principal strain)."""
    R = _rotation(*angles)
    eps = R @ np.diag(principal) @ R.T
    eps = 0.5 * (eps + eps.T)
    F = np.eye(3) + eps
    sig, w = mat.tensor_path(F[None], params())
    kappa = max(max(principal), 0.0)
    # the closed-form (trigonometric) eigenvalue of max_principal_sym3 is accurate to round-off unless the
    # largest principal strain is (nearly) double, where acos near -1 costs ~sqrt(machine eps) (~1e-8 relative)
    top = sorted(principal)
    tol = 1e-10 if top[2] - top[1] > 1e-4 * max(abs(x) for x in principal) else 1e-6
    assert w[0] == pytest.approx(float(omega_ref(kappa)), abs=tol)
    tr = (F[0, 0] - 1.0) + (F[1, 1] - 1.0) + (F[2, 2] - 1.0)  # as the kernel forms it (sign decides the rule)
    fac = 1 - w[0] if tr > 0 else 1.0
    assert np.allclose(sig[0], fac * (LAM * tr * np.eye(3) + 2 * MU * eps), rtol=0, atol=tol * M * EI)


def test_equal_biaxial_tension_double_largest_principal():
    """eps = diag(0, a, a) rotated: the largest principal strain is double; omega is right to ~1e-8."""
    R = _rotation(0.0, 0.0, 1.0)
    for a in (0.025, 0.03125, 0.05):
        eps = R @ np.diag([0.0, a, a]) @ R.T
        _, w = mat.tensor_path((np.eye(3) + eps)[None], params())
        assert w[0] == pytest.approx(float(omega_ref(a)), abs=1e-6)


_strain = st.floats(-0.03, 0.08, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(_strain, min_size=1, max_size=40), st.booleans())
def test_random_paths_stay_on_the_secant(path, comp):
    """Any path: omega non-decreasing in [0, 1], kappa the running max of max(eps, 0), sigma on the secant."""
    e = np.asarray(path)
    sig, w, k = mat.uniaxial_path(e, params(comp))
    kap = np.maximum.accumulate(np.maximum(e, 0.0))
    assert np.array_equal(k, kap)
    assert np.all(np.diff(w) >= 0) and np.all((w >= 0) & (w <= 1))
    assert np.allclose(w, omega_ref(kap), rtol=0, atol=1e-15)
    fac = np.where((e > 0) | comp, 1 - w, 1.0)
    assert np.allclose(sig, fac * M * e, rtol=1e-14, atol=1e-12)
    # never above the envelope: |sigma| <= the loading curve at kappa in tension
    t = e > 0
    assert np.all(sig[t] <= LAW.softening_curve(e[t], M) + 1e-9)


# -- damage laws as objects, the explicit driving strain -------------------------------------------------------


def test_law_omega_is_eq_4_2_through_the_compiled_function():
    k = np.array([0.0, 0.01, EI, 0.03, 0.045, EF, 0.07])
    assert np.allclose(LAW.omega(k), omega_ref(k), rtol=0, atol=1e-15)
    assert np.array_equal(damage.NoDamage().omega(k), np.zeros_like(k))
    # the softening curve of the object and the generic (1 - omega) M eps form agree
    e = np.linspace(0, 0.07, 71)
    assert np.allclose(LAW.softening_curve(e, M), damage.DamageLaw.softening_curve(LAW, e, M), rtol=1e-12,
                       atol=1e-9)


def test_law_validates_its_parameters():
    from tlsph.errors import InputError

    with pytest.raises(InputError, match="material.eps_f"):
        damage.LinearSoftening(0.05, 0.04)
    with pytest.raises(InputError, match="material.eps_f"):
        damage.LinearSoftening(0.04, 0.04)  # eps_f = eps_i: a vertical drop, eq. (4-2) divides by zero
    with pytest.raises(InputError, match="material.eps_i"):
        damage.LinearSoftening(0.0, 0.04)
    assert damage.law_from_material(load_config("fe-101", {"material.model": "elastic"}).material) == \
        damage.NoDamage()
    # a model name the schema would refuse, given straight to the law table: the same clear error
    from types import SimpleNamespace

    with pytest.raises(InputError, match="material.model.*plastic.*must be one of elastic, damage-linear"):
        damage.law_from_material(SimpleNamespace(model="plastic"))


def test_driving_strain_is_separate_from_the_stress_strain():
    """A driving strain passed explicitly sets kappa and omega; the stress uses the point's own strain."""
    e = np.array([0.01, 0.01, 0.01])
    drive = np.array([0.0, 0.03, 0.05])
    st = mat.point_state(3, tensor=False)
    mat.update_uniaxial(e, drive, st, M, LAW.params())
    assert np.array_equal(st.kappa, drive)
    w = omega_ref(drive)
    assert np.allclose(st.omega, w, rtol=0, atol=1e-15)
    assert np.allclose(st.sig, (1 - w) * M * 0.01, rtol=1e-14)
    # the tensor loop takes the same argument
    F = np.tile(np.eye(3), (3, 1, 1))
    F[:, 0, 0] += 0.01
    st3 = mat.point_state(3, tensor=True)
    mat.update_tensor(F, drive, st3, params().elastic, LAW.params())
    assert np.allclose(st3.omega, w, rtol=0, atol=1e-15)
    assert np.allclose(st3.sig[:, 0, 0], (1 - w) * M * 0.01, rtol=1e-12)


# -- the velocity check of `tlsph show` ------------------------------------------------------------------------


def _show(case):
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "show", case], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_cli_show_paper_velocity_warns():
    out = _show("paper-fe-101")
    assert "c_e = sqrt(M/rho) = 6.88253e+06 mm/s" in out
    assert "M = E(1-nu)/((1+nu)(1-2nu)) = 73422.2 MPa" in out
    assert "2v/c_e = 0.02034" in out
    warn = [ln for ln in out.splitlines() if "WARNING" in ln]
    assert len(warn) == 1 and "cannot soften" in warn[0] and "eps_i = 0.022" in warn[0]


def test_cli_show_default_velocity_no_warning():
    out = _show("fe-101")
    assert "c_e = sqrt(M/rho) = 6.88253e+06 mm/s" in out
    assert "v/c_e = 0.01453, 2v/c_e = 0.02906" in out
    assert "WARNING" not in out


def test_tensor_update_of_an_elastic_point_stress_energy_and_work():
    """Without damage, update_tensor gives sigma = lam tr(eps) I + 2 mu eps with eps = sym(F) - I, U = 1/2 sigma : eps,
    and the trapezoidal stress work summed over a path of general deformation gradients (shear included) equals U
    at every step (exact for a linear material), so work - U, the damage dissipation, is zero (found by mutation:
    the stress factor starting at 0, the work's shear terms and the stored previous strain changed, all passed)."""
    rng = np.random.default_rng(41)
    el = mat.Elastic(LAM, MU)
    law = damage.NoDamage().params(False)
    st = mat.point_state(3, tensor=True)
    F = np.broadcast_to(np.eye(3), (3, 3, 3)).copy()
    for _ in range(6):
        F = F + 2e-3 * rng.normal(size=(3, 3, 3))  # a random walk of three points, stretch and shear
        mat.update_tensor(F.copy(), mat.NO_DRIVE, st, el, law)
        eps = 0.5 * (F + F.transpose(0, 2, 1)) - np.eye(3)
        sig = LAM * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(3) + 2 * MU * eps
        scale = np.abs(sig).max()
        np.testing.assert_allclose(st.sig, sig, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(st.eps, eps, rtol=0, atol=1e-15)
        U = 0.5 * np.einsum("nab,nab->n", sig, eps)
        np.testing.assert_allclose(st.U, U, rtol=1e-12)
        np.testing.assert_allclose(st.work, U, rtol=1e-10, atol=1e-12 * np.abs(U).max())


def test_damage_laws_are_frozen_values():
    """A damage law is a frozen parameter object (solvers take plain frozen parameters): it cannot be changed after
    validation, and equal parameters make equal laws (found by mutation: frozen=False passed)."""
    import dataclasses

    for law in (damage.LinearSoftening(EI, EF), damage.NoDamage()):
        with pytest.raises(dataclasses.FrozenInstanceError):
            law.compression = True
    assert damage.LinearSoftening(EI, EF) == LAW and hash(damage.LinearSoftening(EI, EF)) == hash(LAW)
    with pytest.raises(dataclasses.FrozenInstanceError):
        LAW.eps_i = 0.03
    with pytest.raises(dataclasses.FrozenInstanceError):  # the material's parameters too
        params().density = 1.0


def test_law_params_default_to_tension_only_damage():
    """LawParams of a law built without saying: damage acts in tension only, as the config's default
    material.compression_damage = false (found by mutation: a default of True passed)."""
    assert load_config("fe-101").material.compression_damage is False
    for law in (LAW, damage.NoDamage()):
        assert law.params().compression is False and law.params(True).compression is True
