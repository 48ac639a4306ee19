"""Damage laws as objects: the history variable kappa, the damage omega(kappa), its softening curve and energy.

A law is a small frozen object with validated parameters (:class:`LinearSoftening`, eq. 4-2 of Vignjevic et al.
2014, is the first; :class:`ExponentialSoftening`, the exponential form of Peerlings et al. 1996, the second;
:class:`NoDamage` is the elastic material). The compiled kernels do not see the object: they
take its :class:`LawParams` tuple and call one compiled point update, :func:`point_update`, shared by the tensor
and the uniaxial material loops. The only branch on the kind of law sits in :func:`omega_of`, here; adding a law
touches this module (a class, a code, a branch of :func:`omega_of`) and its tests.

The point update is driven by an explicit *driving strain* (the equivalent strain, :mod:`tlsph.physics.strains`:
rankine, mazars or mises), separate from the strain that sets the stress: the local model passes the equivalent
strain of the point itself, a nonlocal model the weighted average of its neighbours' (Pijaudier-Cabot & Bazant
1987). :class:`LawParams` carries the equivalent strain's code and parameters beside the law's, so the material
kernels keep their signatures.

    kappa^{n+1} = max(kappa^n, e_drive),     omega^{n+1} = max(omega^n, omega(kappa^{n+1}))

Units: strains dimensionless, moduli in MPa, energy densities in mJ/mm^3 (= MPa).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import math

import tlsph._numba  # noqa: F401  (threading layer, before any kernel runs)
import numba as nb
import numpy as np

from tlsph.errors import InputError
from tlsph.physics.strains import RANKINE, StrainParams

# law codes of the compiled kernels (LawParams.code)
NONE = 0
LINEAR_SOFTENING = 1
EXPONENTIAL_SOFTENING = 2


class LawParams(NamedTuple):
    """What the compiled kernels know of a law: its code, two parameters, where (1 - omega) acts, and the
    equivalent strain that drives it (:class:`tlsph.physics.strains.StrainParams`'s fields; the default is the
    largest principal strain, rankine)."""

    code: int  # NONE, LINEAR_SOFTENING or EXPONENTIAL_SOFTENING
    p0: float  # LinearSoftening, ExponentialSoftening: eps_i
    p1: float  # LinearSoftening, ExponentialSoftening: eps_f
    compression: bool  # True: (1 - omega) in compression too (the paper's literal law); False: tension only
    strain: int = RANKINE  # the equivalent strain's code (tlsph.physics.strains)
    mises_k: float = 1.0  # mises: compressive / tensile strength ratio k
    nu: float = 0.0  # mises: Poisson's ratio
    max_damage: float = 1.0  # the largest omega a point reaches (below 1: a residual stiffness; material.max_damage)


@nb.njit(cache=True, inline="always")
def is_active(law) -> bool:
    """Whether the law has a history at all (the elastic material has none: kappa and omega stay 0)."""
    return law.code != NONE


@nb.njit(cache=True, inline="always")
def omega_of(law, kappa: float) -> float:
    """omega(kappa) of the law. Linear softening, eq. (4-2): eps_f (kappa - eps_i) / (kappa (eps_f - eps_i)) for
    eps_i < kappa < eps_f, 0 below eps_i, 1 from eps_f on. Exponential softening (Peerlings et al. 1996):
    1 - (eps_i/kappa) exp(-(kappa - eps_i)/(eps_f - eps_i)) for kappa > eps_i, 0 below (below 1 for every finite
    kappa, until exp underflows)."""
    if law.code == LINEAR_SOFTENING:
        eps_i = law.p0
        eps_f = law.p1
        if kappa <= eps_i:
            return 0.0
        if kappa >= eps_f:
            return 1.0
        return eps_f * (kappa - eps_i) / (kappa * (eps_f - eps_i))
    if law.code == EXPONENTIAL_SOFTENING:
        eps_i = law.p0
        eps_f = law.p1
        if kappa <= eps_i:
            return 0.0
        return 1.0 - (eps_i / kappa) * math.exp(-(kappa - eps_i) / (eps_f - eps_i))
    return 0.0


@nb.njit(cache=True, inline="always")
def point_update(law, kappa: float, omega: float, drive: float):
    """(kappa, omega) after one step driven by the equivalent strain ``drive``; both never decrease."""
    if not is_active(law):
        return kappa, omega
    k = kappa
    if drive > k:
        k = drive
    w = omega_of(law, k)
    if w > law.max_damage:  # a residual stiffness (1 - max_damage) C: a broken point keeps its nodes attached
        w = law.max_damage
    if w < omega:
        w = omega
    return k, w


@nb.njit(cache=True, inline="always")
def stress_factor(law, omega: float, opening: bool) -> float:
    """The factor (1 - omega) on the stress where damage acts: always with compression damage, else only where
    the strain opens the crack (tr eps > 0, in uniaxial strain eps > 0)."""
    if law.compression or opening:
        return 1.0 - omega
    return 1.0


def closure_warning(law) -> str | None:
    """A warning (the caller logs it) for a body (2D or 3D) with damage acting in tension only.

    The switch of :func:`stress_factor` on the sign of tr eps is continuous in uniaxial strain (the bar: the whole
    stress vanishes with eps at eps = 0), but not in 2D or 3D: at tr eps = 0 the deviatoric stress is not zero, so a
    damaged point whose strain trace changes sign jumps from (1 - omega) sigma to sigma, with energy that no work
    put in. On a body where omega reaches 1 over a band (nonlocal damage; floating nodes stretch and shear the broken
    cells at random) that energy grows without bound: a 40 x 20 mm rectangle of 2 mm cells at l = 4 mm failed with
    a balance error of 12 % (the run with ``material.compression_damage = true`` closes its balance to 8e-7)."""
    if law.code == NONE or law.compression:
        return None
    return ("damage acts in tension only (material.compression_damage = false): its switch on the sign of tr eps "
            "is continuous in uniaxial strain only; on a 2D or 3D body a damaged point whose strain trace changes "
            "sign while its deviatoric strain is not zero gains energy (docs/theory.md); unless the body stays in "
            "uniaxial strain, set material.compression_damage = true (isotropic damage, whose balance closes)")


@nb.njit(cache=True)
def _omega_array(law, kappa, out):
    for i in range(kappa.shape[0]):
        out[i] = omega_of(law, kappa[i])


class DamageLaw:
    """Base of the damage laws: ``name`` (the config's ``material.model``), :meth:`params` for the kernels."""

    name: ClassVar[str]
    code: ClassVar[int]

    @classmethod
    def from_material(cls, material) -> "DamageLaw":
        """The law with the parameters of a validated ``[material]`` section."""
        return cls()

    def params(self, compression: bool = False, strain: StrainParams | None = None,
               max_damage: float = 1.0) -> LawParams:
        """The kernels' tuple: the law's code and parameters, ``compression``, the equivalent strain ``strain``
        (None: rankine) and the cap ``max_damage`` on omega (1: none)."""
        return LawParams(self.code, *self._p(), bool(compression),
                         *(strain if strain is not None else StrainParams(RANKINE, 1.0, 0.0)), float(max_damage))

    def _p(self) -> tuple[float, float]:
        raise NotImplementedError

    def omega(self, kappa) -> np.ndarray:
        """omega(kappa), vectorised, through the same compiled function the solvers use."""
        k = np.atleast_1d(np.asarray(kappa, dtype=float))
        out = np.empty_like(k)
        _omega_array(self.params(), k, out)
        return out

    def softening_curve(self, eps, M: float) -> np.ndarray:
        """Uniaxial-strain stress on the monotonic loading path (eps = kappa) [MPa]."""
        e = np.asarray(eps, dtype=float)
        return (1.0 - self.omega(np.maximum(e, 0.0)).reshape(e.shape)) * M * e

    def fracture_energy_density(self, M: float) -> float:
        """Energy per unit volume dissipated from virgin to full damage [mJ/mm^3]."""
        raise NotImplementedError


@dataclass(frozen=True)
class NoDamage(DamageLaw):
    """The elastic material: no history, omega = 0."""

    name: ClassVar[str] = "elastic"
    code: ClassVar[int] = NONE

    def _p(self) -> tuple[float, float]:
        return 0.0, 0.0

    def fracture_energy_density(self, M: float) -> float:
        return float("inf")


@dataclass(frozen=True)
class _Softening(DamageLaw):
    """A softening law of two strains, ``eps_i`` (the peak) and ``eps_f`` (its meaning the law's): their fields,
    their reading from ``[material]`` and the kernels' (p0, p1). Each law validates them itself."""

    eps_i: float
    eps_f: float

    @classmethod
    def from_material(cls, material) -> "_Softening":
        return cls(material.eps_i, material.eps_f)

    def _p(self) -> tuple[float, float]:
        return float(self.eps_i), float(self.eps_f)


@dataclass(frozen=True)
class LinearSoftening(_Softening):
    """Linear strain softening (Vignjevic et al. 2014, eqs. 4-1, 4-2): stress M eps up to ``eps_i``, then linear
    to zero at ``eps_f``; secant unloading; g_f = 1/2 M eps_i eps_f."""

    name: ClassVar[str] = "damage-linear"
    code: ClassVar[int] = LINEAR_SOFTENING

    def __post_init__(self):
        if not (self.eps_i > 0):
            raise InputError("material.eps_i", self.eps_i, "must be > 0")
        if not (self.eps_f > self.eps_i):
            raise InputError("material.eps_f", self.eps_f, f"must be greater than material.eps_i = {self.eps_i}")

    def softening_curve(self, eps, M: float) -> np.ndarray:
        """Closed form: M eps up to eps_i, M eps_i (eps_f - eps)/(eps_f - eps_i) to eps_f, zero beyond."""
        eps = np.asarray(eps, dtype=float)
        ei, ef = self.eps_i, self.eps_f
        return np.where(eps <= ei, M * eps, np.where(eps < ef, M * ei * (ef - eps) / (ef - ei), 0.0))

    def fracture_energy_density(self, M: float) -> float:
        return 0.5 * M * self.eps_i * self.eps_f


@dataclass(frozen=True)
class ExponentialSoftening(_Softening):
    """Exponential strain softening, the form of Peerlings, de Borst, Brekelmans & de Vree (1996) with alpha = 1
    and beta = 1/(eps_f - eps_i):

        omega = 1 - (eps_i/kappa) exp(-(kappa - eps_i)/(eps_f - eps_i))   for kappa > eps_i,  0 below.

    On the uniaxial loading path (eps = kappa) sigma = M eps up to ``eps_i``, then
    sigma = M eps_i exp(-(eps - eps_i)/(eps_f - eps_i)): continuous at the peak, with the tangent
    -M eps_i/(eps_f - eps_i) there (the linear law's), decaying toward zero but never reaching it. Here ``eps_f``
    sets the slope (the peak's tangent reaches zero stress at eps_f), not a strain of zero stress; omega < 1 at every
    finite strain. Energy to full damage, g_f = int_0^inf sigma d eps = 1/2 M eps_i^2 + M eps_i (eps_f - eps_i) =
    M eps_i (eps_f - eps_i/2), more than the linear law's 1/2 M eps_i eps_f by 1/2 M eps_i (eps_f - eps_i).

    Reference: R.H.J. Peerlings, R. de Borst, W.A.M. Brekelmans, J.H.P. de Vree, Gradient enhanced damage for
    quasi-brittle materials, Int. J. Numer. Meth. Engng 39 (1996) 3391-3403, whose law
    omega = 1 - (kappa_0/kappa)(1 - alpha + alpha exp(-beta (kappa - kappa_0))) this is at alpha = 1,
    kappa_0 = eps_i.
    """

    name: ClassVar[str] = "damage-exponential"
    code: ClassVar[int] = EXPONENTIAL_SOFTENING

    def __post_init__(self):
        if not (self.eps_i > 0 and math.isfinite(self.eps_i)):
            raise InputError("material.eps_i", self.eps_i, "must be a finite number > 0")
        if not (self.eps_f > self.eps_i and math.isfinite(self.eps_f)):
            raise InputError("material.eps_f", self.eps_f, f"must be greater than material.eps_i = {self.eps_i}")

    def softening_curve(self, eps, M: float) -> np.ndarray:
        """Closed form: M eps up to eps_i, M eps_i exp(-(eps - eps_i)/(eps_f - eps_i)) beyond."""
        eps = np.asarray(eps, dtype=float)
        ei, ef = self.eps_i, self.eps_f
        return np.where(eps <= ei, M * eps, M * ei * np.exp(-(np.maximum(eps, ei) - ei) / (ef - ei)))

    def fracture_energy_density(self, M: float) -> float:
        """g_f = 1/2 M eps_i^2 + M eps_i (eps_f - eps_i) (elastic part plus the exponential tail's integral)."""
        return 0.5 * M * self.eps_i * self.eps_i + M * self.eps_i * (self.eps_f - self.eps_i)


LAWS: dict[str, type[DamageLaw]] = {"elastic": NoDamage, "damage-linear": LinearSoftening,
                                    "damage-exponential": ExponentialSoftening}


def law_from_material(material) -> DamageLaw:
    """The law of a validated ``[material]`` section (``material.model`` names it)."""
    try:
        cls = LAWS[material.model]
    except KeyError:
        raise InputError("material.model", material.model, f"must be one of {', '.join(LAWS)}") from None
    return cls.from_material(material)
