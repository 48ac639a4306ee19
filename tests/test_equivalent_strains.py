"""Equivalent strains (rankine, mazars, mises) and the exponential damage law (issue 31, item 3).

The references here are written independently of the code: principal strains from numpy's eigvalsh, J2 from the
deviator, the exponential law from its formula, its fracture energy from numerical quadrature. Table 4-1:
E = 70800 MPa, nu = 0.125, eps_i = 0.022, eps_f = 0.060.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from tlsph.config import load_config, make_config
from tlsph.errors import InputError, InputErrors
from tlsph.physics import damage, materials as mat, strains
from tlsph.physics.elasticity import elastic_constants
from tlsph.problem.build import material_params

E, NU, EI, EF = 70800.0, 0.125, 0.022, 0.060
LAM, MU, M = elastic_constants(E, NU)
RHO = 1.55e-9
K = 10.0

RANKINE, MAZARS = strains.Rankine(), strains.Mazars()
MISES = strains.Mises(K, NU)
ALL = (RANKINE, MAZARS, MISES)
LIN, EXP = damage.LinearSoftening(EI, EF), damage.ExponentialSoftening(EI, EF)


# -- independent references ------------------------------------------------------------------------------------------


def ref_rankine(eps):
    return float(np.linalg.eigvalsh(eps)[-1])


def ref_mazars(eps):
    w = np.linalg.eigvalsh(eps)
    return float(np.sqrt(np.sum(np.maximum(w, 0.0) ** 2)))


def ref_mises(eps, k=K, nu=NU):
    i1 = np.trace(eps)
    dev = eps - i1 / 3 * np.eye(3)
    j2 = 0.5 * np.sum(dev * dev)
    a = (k - 1) / (1 - 2 * nu)
    return float(a * i1 / (2 * k) + np.sqrt(a * a * i1 * i1 + 12 * k * j2 / (1 + nu) ** 2) / (2 * k))


REF = {"rankine": ref_rankine, "mazars": ref_mazars, "mises": ref_mises}


def ref_omega_exp(kappa):
    k = np.asarray(kappa, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = 1.0 - (EI / k) * np.exp(-(k - EI) / (EF - EI))
    return np.where(k <= EI, 0.0, w)


def rotation(a, b, c):
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    Rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return Rz @ Ry @ Rx


def one(s, eps):
    """The equivalent strain ``s`` of one tensor, through the compiled field kernel."""
    return float(s.of(np.asarray(eps, dtype=float)))


# -- the three strains on known tensors ------------------------------------------------------------------------------

e = 0.01


def test_uniaxial_strain_tensor():
    """eps = diag(e, 0, 0): rankine = mazars = e; mises = c_+ e, c_+ = 1.26258... at k = 10, nu = 0.125."""
    eps = np.diag([e, 0.0, 0.0])
    assert one(RANKINE, eps) == e and one(MAZARS, eps) == e
    a = 9 / 0.75  # (k - 1)/(1 - 2 nu)
    c_plus = (a + math.sqrt(a * a + 40 / 1.125**2)) / 20
    assert c_plus == pytest.approx(1.2625800673722476, rel=1e-14)
    assert one(MISES, eps) == pytest.approx(c_plus * e, rel=1e-14)
    assert MISES.uniaxial_factors()[0] == pytest.approx(c_plus, rel=1e-14)
    # compression: rankine, mazars 0; mises c_- |e| > 0
    eps = np.diag([-e, 0.0, 0.0])
    assert one(RANKINE, eps) == 0.0 and one(MAZARS, eps) == 0.0
    assert one(MISES, eps) == pytest.approx((math.sqrt(a * a + 40 / 1.125**2) - a) / 20 * e, rel=1e-12)


@pytest.mark.parametrize("k", [1.0, 3.0, 10.0, 20.0])
def test_mises_is_e_in_uniaxial_stress_tension_and_e_over_k_in_compression(k):
    """de Vree's calibration: uniaxial stress, eps = diag(e, -nu e, -nu e), gives e in tension, |e|/k in
    compression, for every k."""
    s = strains.Mises(k, NU)
    assert one(s, np.diag([e, -NU * e, -NU * e])) == pytest.approx(e, rel=1e-13)
    assert one(s, np.diag([-e, NU * e, NU * e])) == pytest.approx(e / k, rel=1e-12)
    # rankine and mazars of the same compression: the lateral extension nu e (mazars: both lateral ones)
    assert one(RANKINE, np.diag([-e, NU * e, NU * e])) == pytest.approx(NU * e, rel=1e-15)
    assert one(MAZARS, np.diag([-e, NU * e, NU * e])) == pytest.approx(math.sqrt(2) * NU * e, rel=1e-15)


def test_biaxial_tension():
    a, b = 0.012, 0.005
    eps = np.diag([a, b, 0.0])
    assert one(RANKINE, eps) == a
    assert one(MAZARS, eps) == pytest.approx(math.hypot(a, b), rel=1e-15)
    i1, j2 = a + b, ((a - b) ** 2 + b**2 + a**2) / 6
    q = (K - 1) / (1 - 2 * NU)
    want = (q * i1 + math.sqrt(q * q * i1 * i1 + 12 * K * j2 / (1 + NU) ** 2)) / (2 * K)
    assert one(MISES, eps) == pytest.approx(want, rel=1e-14)
    # equal biaxial, rotated: a double largest principal strain
    R = rotation(0.3, -0.7, 1.1)
    eps = R @ np.diag([a, a, 0.0]) @ R.T
    assert one(RANKINE, eps) == pytest.approx(a, rel=1e-7)
    assert one(MAZARS, eps) == pytest.approx(math.sqrt(2) * a, rel=1e-7)


def test_pure_shear():
    """eps_xy = g: principal strains g, 0, -g; I1 = 0, J2 = g^2: mises = g sqrt(3/k)/(1 + nu)."""
    g = 0.004
    eps = np.array([[0, g, 0], [g, 0, 0], [0, 0, 0.0]])
    assert one(RANKINE, eps) == pytest.approx(g, rel=1e-14)
    assert one(MAZARS, eps) == pytest.approx(g, rel=1e-14)
    assert one(MISES, eps) == pytest.approx(g * math.sqrt(3 / K) / (1 + NU), rel=1e-14)


def test_hydrostatic():
    """Compression -p I: rankine -p, mazars 0, mises 0 (k >= 1). Tension p I: mazars sqrt(3) p, mises
    3 p (k - 1)/(k (1 - 2 nu)) (0 at k = 1: the k = 1 strain is deviatoric)."""
    p = 0.003
    comp = -p * np.eye(3)
    assert one(RANKINE, comp) == -p
    assert one(MAZARS, comp) == 0.0
    assert one(MISES, comp) == pytest.approx(0.0, abs=1e-18)
    ten = p * np.eye(3)
    assert one(MAZARS, ten) == pytest.approx(math.sqrt(3) * p, rel=1e-15)
    assert one(MISES, ten) == pytest.approx(3 * p * (K - 1) / (K * (1 - 2 * NU)), rel=1e-14)
    assert one(strains.Mises(1.0, NU), ten) == pytest.approx(0.0, abs=1e-18)


_p = st.floats(-0.05, 0.05, allow_nan=False)
_angle = st.floats(-3.2, 3.2, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(_p, min_size=6, max_size=6))
def test_mises_at_k1_is_von_mises(c):
    """k = 1: eps_eq = sqrt(3 J2)/(1 + nu), for any strain tensor."""
    eps = np.array([[c[0], c[3], c[4]], [c[3], c[1], c[5]], [c[4], c[5], c[2]]])
    dev = eps - np.trace(eps) / 3 * np.eye(3)
    j2 = 0.5 * np.sum(dev * dev)
    # near a hydrostatic strain J2 is round-off, ~1e-16 |eps|^2, whose square root is ~1e-8 |eps| in either
    # formula (hypothesis found J2 = 7e-35 at |eps| = 0.05): the absolute bound scales with that, not a constant
    tiny = 1e-7 * max(max(abs(x) for x in c), 1e-300)
    for nu in (0.0, NU, 0.3):
        assert one(strains.Mises(1.0, nu), eps) == pytest.approx(math.sqrt(3 * j2) / (1 + nu), rel=1e-12, abs=tiny)


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-4, 0.05), st.floats(-0.05, 0.0), st.floats(-0.05, 0.0), _angle, _angle, _angle)
def test_mazars_is_rankine_when_one_principal_strain_is_positive(a, b, c, x, y, z):
    R = rotation(x, y, z)
    eps = R @ np.diag([a, b, c]) @ R.T
    eps = 0.5 * (eps + eps.T)
    r, m = one(RANKINE, eps), one(MAZARS, eps)
    assert m == pytest.approx(r, rel=1e-12, abs=1e-15)
    assert m == pytest.approx(a, rel=1e-9, abs=1e-12)
    # diagonal: exactly equal, bit for bit
    assert one(MAZARS, np.diag([a, b, c])) == one(RANKINE, np.diag([a, b, c])) == a


@settings(max_examples=80, deadline=None)
@given(st.lists(_p, min_size=3, max_size=3), _angle, _angle, _angle)
def test_rotation_invariance_and_the_independent_references(w, x, y, z):
    """Each strain of R diag(w) R^T equals that of diag(w) and the eigvalsh-based reference. The closed-form
    eigenvalues lose ~sqrt(machine eps) near a double eigenvalue (acos near +-1): a looser tolerance there."""
    R = rotation(x, y, z)
    eps = R @ np.diag(w) @ R.T
    eps = 0.5 * (eps + eps.T)
    scale = max(max(abs(v) for v in w), 1e-12)
    s = sorted(w)
    gap = min(s[1] - s[0], s[2] - s[1])
    tol = 1e-11 * scale if gap > 1e-4 * scale else 1e-6 * scale
    for obj in ALL:
        rot, diag = one(obj, eps), one(obj, np.diag(w))
        assert rot == pytest.approx(diag, abs=1e-12 * scale if obj is MISES else tol)
        assert rot == pytest.approx(REF[obj.name](eps), abs=1e-12 * scale if obj is MISES else tol)


@pytest.mark.slow  # moved from the fast suite for its time (README, "Tests")
def test_field_kernels_fill_from_F_and_from_the_axial_strain():
    rng = np.random.default_rng(3)
    F = np.eye(3) + rng.uniform(-0.03, 0.03, (50, 3, 3))  # not symmetric: the kernel takes sym(F) - I
    for obj in ALL:
        out = np.full(50, np.nan)
        strains.equivalent_strain_field(F, obj.params(), out)
        eps = 0.5 * (F + np.swapaxes(F, 1, 2)) - np.eye(3)
        want = np.array([REF[obj.name](x) for x in eps])
        assert np.allclose(out, want, rtol=1e-9, atol=1e-12)
        # a LawParams carries the same three fields: the kernel takes it too
        lp = LIN.params(False, obj.params())
        out2 = np.full(50, np.nan)
        strains.equivalent_strain_field(F, lp, out2)
        assert np.array_equal(out, out2)
    ex = np.linspace(-0.03, 0.03, 13)
    assert np.array_equal(RANKINE.uniaxial(ex), np.maximum(ex, 0.0))
    assert np.array_equal(MAZARS.uniaxial(ex), np.maximum(ex, 0.0))
    cp, cm = MISES.uniaxial_factors()
    assert np.allclose(MISES.uniaxial(ex), np.where(ex > 0, cp * ex, -cm * ex), rtol=1e-13, atol=1e-18)
    assert np.allclose(MISES.uniaxial(ex), [ref_mises(np.diag([x, 0, 0])) for x in ex], rtol=1e-12, atol=1e-18)


def test_registry_and_objects():
    assert list(strains.STRAINS) == ["rankine", "mazars", "mises"]
    assert [strains.STRAINS[n].code for n in strains.STRAINS] == [strains.RANKINE, strains.MAZARS, strains.MISES]
    assert len({strains.RANKINE, strains.MAZARS, strains.MISES}) == 3
    assert MISES.params() == strains.StrainParams(strains.MISES, K, NU)
    assert RANKINE.params() == strains.StrainParams(strains.RANKINE, 1.0, 0.0)
    for k in (0.0, -1.0, float("inf"), float("nan")):
        with pytest.raises(InputError, match="material.mises_k"):
            strains.Mises(k, NU)
    with pytest.raises(InputError, match="material.equivalent_strain.*tresca.*rankine, mazars, mises"):
        strains.strain_from_material(type("M", (), {"equivalent_strain": "tresca"})())


# -- the exponential law ----------------------------------------------------------------------------------------------


def test_exponential_omega_against_its_formula():
    k = np.array([0.0, 0.01, EI, 0.023, 0.03, EF, 0.1, 0.5])
    assert np.allclose(EXP.omega(k), ref_omega_exp(k), rtol=0, atol=1e-15)
    assert EXP.omega(EF)[0] == pytest.approx(1 - EI / EF * math.exp(-1), rel=1e-14)
    assert EXP.params().code == damage.EXPONENTIAL_SOFTENING != damage.LINEAR_SOFTENING
    assert EXP.params()[:4] == (damage.EXPONENTIAL_SOFTENING, EI, EF, False)


def test_exponential_omega_monotone_continuous_below_one():
    k = np.linspace(0.0, 20 * EF, 20001)
    w = EXP.omega(k)
    assert np.all(np.diff(w) >= 0)
    assert np.all(np.diff(w[(k > EI) & (k < 0.6)]) > 0)  # strictly increasing past eps_i (until 1 - omega < ulp)
    assert np.all(w[k <= EI] == 0.0)
    assert np.all((w >= 0) & (w < 1))
    # continuity at eps_i: omega ~ (1/eps_i + 1/(eps_f - eps_i)) (kappa - eps_i) just above
    d = 1e-9
    assert EXP.omega(EI + d)[0] == pytest.approx((1 / EI + 1 / (EF - EI)) * d, rel=1e-5)


def test_exponential_softening_curve_and_its_slope():
    eps = np.linspace(-0.01, 0.4, 4001)
    closed = EXP.softening_curve(eps, M)
    generic = damage.DamageLaw.softening_curve(EXP, eps, M)  # (1 - omega(eps)) M eps, through the kernel
    assert np.allclose(closed, generic, rtol=1e-12, atol=1e-9)
    assert closed[eps > EI].min() > 0  # never zero
    assert EXP.softening_curve(EI, M) == pytest.approx(M * EI, rel=1e-15)  # the peak, continuous
    assert EXP.softening_curve(EF, M) == pytest.approx(M * EI / math.e, rel=1e-14)
    h = 1e-8
    slope = (EXP.softening_curve(EI + h, M) - EXP.softening_curve(EI, M)) / h
    assert slope == pytest.approx(-M * EI / (EF - EI), rel=1e-5)  # the linear law's tangent: eps_f sets it


def test_exponential_fracture_energy_by_quadrature():
    g = EXP.fracture_energy_density(M)
    num = (integrate.quad(lambda x: float(EXP.softening_curve(x, M)), 0.0, EI)[0]
           + integrate.quad(lambda x: float(EXP.softening_curve(x, M)), EI, np.inf)[0])
    assert g == pytest.approx(num, rel=1e-9)
    assert g == pytest.approx(M * EI * (EF - EI / 2), rel=1e-14)
    assert g == pytest.approx(79.149156, rel=1e-7)
    # the same through the compiled omega: the secant curve integrated on a fine grid
    x = np.linspace(0.0, EI + 40 * (EF - EI), 400001)
    assert np.trapezoid(damage.DamageLaw.softening_curve(EXP, x, M), x) == pytest.approx(g, rel=1e-6)
    # and the linear law's, for scale: the exponential tail holds 1/2 M eps_i (eps_f - eps_i) more
    assert g - LIN.fracture_energy_density(M) == pytest.approx(0.5 * M * EI * (EF - EI), rel=1e-12)


def test_exponential_parameters_validated():
    for ei, ef in ((0.05, 0.04), (0.04, 0.04), (0.0, 0.04), (-1.0, 0.04)):
        with pytest.raises(InputError, match="material.eps_"):
            damage.ExponentialSoftening(ei, ef)


def test_exponential_law_from_config():
    cfg = load_config("fe-101", {"material.model": "damage-exponential"})
    assert damage.law_from_material(cfg.material) == EXP
    assert material_params(cfg.material).law_params.code == damage.EXPONENTIAL_SOFTENING


# -- the updates with each strain -------------------------------------------------------------------------------------


def params(law=LIN, strain=RANKINE, comp=False):
    return mat.MaterialParams(RHO, LAM, MU, M, law, comp, None, strain)


def omega_ref(law, kappa):
    return float(ref_omega_exp(kappa)) if law is EXP else float(LIN.omega(kappa)[0])


@pytest.mark.parametrize("law", [LIN, EXP], ids=["linear", "exponential"])
@pytest.mark.parametrize("strain", ALL, ids=lambda s: s.name)
def test_tensor_update_with_each_strain(law, strain):
    """A general strain (rotated principal strains): omega = omega(kappa) with kappa the reference equivalent
    strain (the running max along a path), sigma = f C : eps."""
    R = rotation(0.4, -1.2, 2.0)
    path = [R @ np.diag(w) @ R.T for w in ([0.01, -0.004, 0.002], [0.03, 0.01, -0.01], [0.015, 0.0, -0.02],
                                          [0.05, 0.02, 0.01])]
    F = np.array([np.eye(3) + 0.5 * (x + x.T) for x in path])
    sig, w = mat.tensor_path(F, params(law, strain))
    kappa = 0.0
    for t, x in enumerate(path):
        eps = 0.5 * (x + x.T)
        kappa = max(kappa, REF[strain.name](eps))
        assert w[t] == pytest.approx(omega_ref(law, kappa), abs=1e-9)
        tr = np.trace(eps)
        f = 1 - w[t] if tr > 0 else 1.0
        assert np.allclose(sig[t], f * (LAM * tr * np.eye(3) + 2 * MU * eps), rtol=0, atol=1e-9 * M * EI)
    assert w[-1] > 0  # the path damages with every strain


@pytest.mark.parametrize("law", [LIN, EXP], ids=["linear", "exponential"])
@pytest.mark.parametrize("strain", ALL, ids=lambda s: s.name)
def test_uniaxial_update_with_each_strain(law, strain):
    """1D: kappa is the running max of the strain's uniaxial value (max(e, 0), or c_+- |e| for mises), and the
    tensor kernel with F = diag(1 + e, 1, 1) gives the same damage and sigma_xx."""
    ex = np.array([0.005, 0.015, -0.02, 0.02, -0.4, 0.01, 0.03, 0.07, -0.01])
    sig, w, k = mat.uniaxial_path(ex, params(law, strain))
    eq = np.array([REF[strain.name](np.diag([x, 0.0, 0.0])) for x in ex])
    assert np.allclose(k, np.maximum.accumulate(np.maximum(eq, 0.0)), rtol=1e-13, atol=0)
    assert np.allclose(w, [omega_ref(law, x) for x in k], rtol=0, atol=1e-12)
    f = np.where(ex > 0, 1 - w, 1.0)
    assert np.allclose(sig, f * M * ex, rtol=1e-13, atol=1e-9)
    sig3, w3 = mat.tensor_path(np.array([np.diag([1 + x, 1, 1]) for x in ex]), params(law, strain))
    assert np.allclose(w3, w, rtol=0, atol=1e-12)
    assert np.allclose(sig3[:, 0, 0], sig, rtol=1e-12, atol=1e-9)
    if strain is MISES:  # e = -0.4 < -eps_i/c_- = -0.35: mises damages in compression, rankine never
        assert eq[4] == pytest.approx(0.4 * MISES.uniaxial_factors()[1], rel=1e-13) and eq[4] > EI
    else:
        assert np.array_equal(k, np.maximum.accumulate(np.maximum(ex, 0.0)))  # exactly the old drive


def test_the_default_path_is_rankine():
    lp = material_params(load_config("fe-101").material).law_params
    assert lp == damage.LawParams(damage.LINEAR_SOFTENING, EI, EF, False, strains.RANKINE, 1.0, 0.0)
    assert lp == LIN.params(False)  # the law's params without a strain: rankine
    m = load_config("fe-101", {"material.equivalent_strain": "mises", "material.mises_k": 4.0}).material
    assert material_params(m).law_params[4:7] == (strains.MISES, 4.0, NU)
    assert material_params(m).law_params.max_damage == 1.0  # no cap by default
    assert material_params(m).strain == strains.Mises(4.0, NU)


def test_runs_with_each_strain_and_law():
    """The 1D FE bar: mazars gives rankine's run exactly (the same drive in uniaxial strain), mises and the
    exponential law differ; every run completes with a small energy error."""
    from tlsph.driver.runner import simulate

    def go(**o):
        res, _ = simulate(load_config("fe-31", {f"material.{k}": v for k, v in o.items()}))
        assert res.summary["status"] == "complete", res.summary.get("error")
        return res

    base = go()
    mz = go(equivalent_strain="mazars")
    for key in base.history:
        assert np.array_equal(base.history[key], mz.history[key]), key
    ms = go(equivalent_strain="mises")
    ex = go(model="damage-exponential")
    assert not np.array_equal(base.history["dissipated_damage"], ms.history["dissipated_damage"])
    assert not np.array_equal(base.history["dissipated_damage"], ex.history["dissipated_damage"])
    assert ex.summary["peak_damage"] < 1.0  # the exponential law never breaks a point completely
    for r in (ms, ex):
        assert abs(r.summary["energy_error"]) < 0.01


# -- the config -------------------------------------------------------------------------------------------------------


def errors(overrides) -> list[InputError]:
    with pytest.raises(InputErrors) as ei:
        load_config("sph-1d-101", overrides)
    return ei.value.errors


def test_unknown_equivalent_strain_is_refused():
    (err,) = errors({"material.equivalent_strain": "tresca"})
    assert err.key == "material.equivalent_strain" and err.value == "tresca"
    assert "'rankine', 'mazars' or 'mises'" in err.allowed


@pytest.mark.parametrize("k", [0.0, -2.0])
def test_mises_k_must_be_positive(k):
    (err,) = errors({"material.mises_k": k})
    assert err.key == "material.mises_k" and err.value == k
    assert "0 < material.mises_k" in err.allowed


@pytest.mark.parametrize("k", [float("inf"), float("nan")])
def test_mises_k_must_be_finite(k):
    with pytest.raises(InputErrors) as ei:
        make_config({"solver": {"lambda": 1.3}, "material": {"mises_k": k}})
    (err,) = ei.value.errors
    assert err.key == "material.mises_k" and "finite" in err.allowed


def test_the_new_model_and_keys_validate():
    cfg = load_config("sph-1d-101", {"material.model": "damage-exponential", "material.equivalent_strain": "mises",
                                     "material.mises_k": 3})
    assert cfg.material.model == "damage-exponential" and cfg.material.mises_k == 3


@pytest.mark.parametrize("case", ["sph-1d-101", "fe-101", "sph-2d-101", "nl-fe-201-l2.5"])
def test_hash_and_stored_config_unchanged_at_defaults(case):
    base = load_config(case)
    explicit = load_config(case, {"material.equivalent_strain": "rankine", "material.mises_k": 10.0})
    as_int = load_config(case, {"material.mises_k": 10})
    assert explicit.hash == base.hash == as_int.hash
    assert explicit.case == base.case  # an override that changes nothing keeps the name
    assert explicit.as_dict() == base.as_dict()
    assert explicit.to_toml() == base.to_toml()
    assert "equivalent_strain" not in base.to_toml() and "mises_k" not in base.to_toml()
    assert "equivalent_strain" not in base.as_dict()["material"]
    # the keys are read back (their defaults) from a stored config without them
    back = make_config(base.as_dict())
    assert back.material.equivalent_strain == "rankine" and back.material.mises_k == 10.0
    assert back.hash == base.hash
    # a value other than the default is in the hash, the stored config and the TOML, and round-trips
    for o in ({"material.equivalent_strain": "mazars"}, {"material.equivalent_strain": "mises"},
              {"material.mises_k": 4.0}, {"material.model": "damage-exponential"}):
        other = load_config(case, o)
        assert other.hash != base.hash, o
        assert make_config(other.as_dict()).hash == other.hash
    mz = load_config(case, {"material.equivalent_strain": "mazars"})
    assert 'equivalent_strain = "mazars"' in mz.to_toml()


def test_hash_at_defaults_from_toml_text(tmp_path):
    from tlsph.config.load import load_config as lc

    plain = tmp_path / "plain.toml"
    plain.write_text('case = "x"\n[solver]\nlambda = 1.3\n')
    explicit = tmp_path / "explicit.toml"
    explicit.write_text('case = "x"\n[solver]\nlambda = 1.3\n[material]\nequivalent_strain = "rankine"\n'
                        'mises_k = 10.0\n')
    assert lc(plain).hash == lc(explicit).hash


ENV = {**os.environ, "NUMBA_NUM_THREADS": "2", "PYTHONDONTWRITEBYTECODE": "1"}


@pytest.mark.parametrize("line, pieces", [
    ('equivalent_strain = "tresca"', ("material.equivalent_strain = 'tresca'", "'rankine', 'mazars' or 'mises'")),
    ("mises_k = 0.0", ("material.mises_k = 0.0", "0 < material.mises_k")),
    ("mises_k = -3.0", ("material.mises_k = -3.0", "0 < material.mises_k")),
    ("mises_k = inf", ("material.mises_k = inf", "finite")),
    ('model = "damage-cubic"', ("material.model = 'damage-cubic'", "'damage-exponential'")),
])
def test_bad_values_exit_2_with_one_line(tmp_path, line, pieces):
    p = tmp_path / "bad.toml"
    p.write_text(f"[solver]\nlambda = 1.3\n[material]\n{line}\n")
    r = subprocess.run([sys.executable, "-m", "tlsph.cli.main", "show", str(p)], capture_output=True, text=True,
                       env=ENV, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    err = r.stderr.strip()
    assert "Traceback" not in r.stderr and len(err.splitlines()) == 1, err
    for piece in pieces:
        assert piece in err, (piece, err)


def test_the_1d_nonlocal_fe_averages_the_laws_equivalent_strain():
    """Nonlocal FE of the bar: mazars (max(e, 0) in uniaxial strain) gives rankine's run to the bit; mises averages
    its own equivalent strain (c+ e in tension, c- |e| in compression, c+ = 1.26 at k = 10), so damage starts
    earlier and the run differs."""
    import numpy as np

    from tlsph.config import load_config
    from tlsph.driver import runner

    base = {"output.end_time": 1.5, "output.times": [1.5], "output.report_time": 1.5}
    runs = {s: runner.simulate(load_config("nl-fe-201-l2.5", {**base, "material.equivalent_strain": s}))[0]
            for s in ("rankine", "mazars", "mises")}
    np.testing.assert_array_equal(runs["mazars"].history["dissipated_damage"],
                                  runs["rankine"].history["dissipated_damage"])
    def onset(r):  # the first recorded time with damage dissipation [s]
        h = r.history
        return float(h["time"][np.argmax(np.asarray(h["dissipated_damage"]) > 1e-9)])

    assert onset(runs["mises"]) < onset(runs["rankine"])
    assert runs["mises"].summary["dissipated_damage"] != runs["rankine"].summary["dissipated_damage"]


def test_max_damage_caps_omega_and_keeps_the_default_bits():
    """material.max_damage caps omega (a residual stiffness); at its default 1 the law is untouched and the key
    stays out of the hash."""
    import numpy as np

    from tlsph.config import load_config
    from tlsph.physics import damage
    from tlsph.physics.materials import MaterialParams, uniaxial_path

    law = damage.LinearSoftening(0.022, 0.06)
    path = np.linspace(0, 0.1, 50)
    full = MaterialParams(1.55e-9, 1.0, 1.0, 70800.0, law, False)
    capped = MaterialParams(1.55e-9, 1.0, 1.0, 70800.0, law, False, max_damage=0.9)
    s1, w1, _ = uniaxial_path(path, full)
    s2, w2, _ = uniaxial_path(path, capped)
    assert w1.max() == 1.0 and w2.max() == 0.9
    np.testing.assert_array_equal(w1[w1 <= 0.9], w2[w1 <= 0.9])
    assert np.all(s2[path > 0.06] == pytest.approx(0.1 * 70800.0 * path[path > 0.06]))
    assert load_config("sph-1d-201", {"material.max_damage": 1.0}).hash == load_config("sph-1d-201").hash


def test_calibration_sees_a_change_of_equivalent_strain_or_cap():
    """The nonlocal reference and the shipped mapping compare every material field, so a key at its default (left
    out of the dump, and so of the hash) still differs from one that is not."""
    from tlsph.config import load_config
    from tlsph.paper import mapping
    from tlsph.paper.calibrate import reference_differences

    a = load_config("sph-1d-201")
    b = load_config("sph-1d-201", {"material.equivalent_strain": "mises", "material.max_damage": 0.9})
    want = {("material.equivalent_strain", "rankine", "mises"), ("material.max_damage", 1.0, 0.9)}
    assert set(reference_differences(a, b)) == want
    assert not reference_differences(a, a)
    assert set(mapping.assumption_differences(mapping.assumes(a), b)) == {(k, y, x) for k, x, y in want}
    assert not mapping.assumption_differences(mapping.assumes(a), a)
