"""Constitutive laws of the IFMD pad beyond the linear Winkler layer (issue 18).

The pad is a layer of thickness ``lf`` on the impactor; as in
:mod:`rmin_pin.impact.contact.foam` each column of the layer is compressed independently
(Winkler, Johnson 1985, Sec. 5.9) by the local depth ``u``, so its pressure is a
function of the local strain ``eps = u / lf`` only. This module gives that pressure
for several laws (:data:`FOAM_LAWS`), written ``p = E s(eps)`` with the Young modulus
``E`` of the Shore A relation and a dimensionless law ``s``, with its stored energy
density ``E psi(eps)``, ``psi = int_0^eps s`` (so the force stays the gradient of the
stored energy), and the tube integrals of the strip law.

Laws (``Foam.law``)
-------------------
``"winkler"`` (default)
    Linear, ``s = eps`` (the closed forms of :mod:`rmin_pin.impact.contact.foam`).
``"neo_hookean"``
    Solid, incompressible elastomer in unconfined (lubricated) uniaxial compression,
    neo-Hookean (Treloar, *The Physics of Rubber Elasticity*, 3rd ed. 1975, Ch. 5):
    with the stretch ``lam = 1 - eps`` and ``E = 3 G``, the nominal pressure is
    ``s = (lam^-2 - lam) / 3``, ``psi = (lam^2 + 2 / lam - 3) / 6``. It stiffens with
    the strain (x2.3 the linear law at 0.5, x5 at 0.7) and locks at ``eps = 1``.
``"gibson_ashby"``
    Open-cell elastomeric foam (Gibson & Ashby, *Cellular Solids*, 2nd ed. 1997,
    Ch. 5): linear elasticity up to the elastic-buckling plateau
    ``sigma_el = 0.05 E`` (their ``sigma*_el / E* ~ 0.05``), then densification at
    ``eps_D = 1 - 1.4 R`` (``R`` the relative density ``rho*/rho_s``,
    ``Foam.relative_density``), with the pole ``1 / (1 - eps / eps_D)`` of Maiti,
    Gibson & Ashby (1984), Acta Metall. 32, 1963-1975 (exponent m = 1). Written
    smoothly, ``s = c [tanh(eps / c) + x^2 / (1 - x)]``, ``c = 0.05``,
    ``x = eps / eps_D``; ``psi = c^2 ln cosh(eps / c) + c eps_D (-x^2/2 - x -
    ln(1 - x))``. Its initial modulus is ``E``.

Both nonlinear laws have a pole; beyond ``CAP`` of it (``eps_c = 0.9`` for the
neo-Hookean law, ``0.95 eps_D`` for the foam) the law is continued by its tangent
(``psi`` by the matching quadratic), so a step that overshoots stays finite.

Tube integrals
--------------
A tube of radius ``r`` pressed ``delta`` into the layer compresses the column at the
out-of-plane coordinate ``eta = r sin(phi)`` by ``u = delta - r + r cos(phi)``
(``|phi| <= phi_a = acos(max(1 - delta / r, 0))``; straight sides beyond
``delta = r``), so per unit length of strip the force is
``(E / lf) int lf s(u / lf) d eta`` = ``(E / lf) A_law(delta)`` and the energy
``(E / lf) V_law(delta)`` with ``V_law = int lf^2 psi(u / lf) d eta``. With
``eta = r sin(phi)`` the integrands are smooth in ``phi``; Gauss-Legendre with
:data:`NODES` nodes on ``[0, phi_a]`` gives them to about 1e-13 (for the linear law
``A_law`` is the circular segment area of :func:`rmin_pin.impact.contact.foam.displaced_area`,
a test). ``d V_law / d delta = A_law`` holds to the same accuracy.

Bonded layer
------------
A thin, nearly incompressible rubber layer bonded to rigid plates is stiffer in
compression than its Young modulus: Gent & Lindley (1959), "The compression of bonded
rubber blocks", Proc. Inst. Mech. Eng. 173, 111-122 (and Gent, *Engineering with
Rubber*, 3rd ed. 2012, Ch. 8), ``E_c = E (1 + 2 k S^2)`` with the shape factor
``S`` = loaded area / free (bulging) area and a material factor ``k`` that falls with
the hardness (``k = 1`` for an ideal neo-Hookean rubber; Lindley's tables,
*Engineering Design with Natural Rubber*, MRPRA 1974: k = 0.93 at IRHD 30 down to
0.53 at 70, :func:`bonded_factor_k`). The pad covers the impactor face, taken square
(``face_width`` a side, the paper gives no size): ``S = face_width / (4 lf)``.

Viscoelastic layer
------------------
A Kelvin-Voigt layer (spring and dashpot in parallel, ``sigma = E s(eps) +
eta_v eps'``) with the viscosity set by the elastomer's loss factor ``tan(delta)``
at the frequency ``f_ref`` of the impact: ``eta_v = tan(delta) E / (2 pi f_ref)``.
For a sinusoidal strain ``eps0 sin(w t)`` it dissipates ``pi eta_v w eps0^2`` per
cycle and unit volume (``pi tan(delta) E eps0^2`` at ``f_ref``). In a strip the
dashpot acts on the contact width ``2 r sin(phi_a)``: the strip force gains
``(E / lf) (tan(delta) / w_ref) b(delta) delta'`` (``b`` the width) and the
Hunt-Crossley term is switched off (the loss factor replaces the restitution).
"""

from __future__ import annotations

import math

import numpy as np

from rmin_pin.errors import InputError

__all__ = [
    "FOAM_LAWS",
    "NODES",
    "CAP",
    "PLATEAU_RATIO",
    "law_pressure",
    "law_energy",
    "law_area",
    "law_volume",
    "contact_width",
    "densification_strain",
    "bonded_factor_k",
    "bonded_modulus_factor",
    "kelvin_voigt_pressure",
]

FOAM_LAWS = ("winkler", "neo_hookean", "gibson_ashby")
NODES = 24  # Gauss-Legendre nodes on each part of [0, phi_a]
CAP = {"neo_hookean": 0.9, "gibson_ashby": 0.95}  # fraction of the pole's strain
PLATEAU_RATIO = 0.05  # Gibson & Ashby: sigma*_el / E* of elastomeric foams

_X, _W = np.polynomial.legendre.leggauss(NODES)
_XI = 0.5 * (_X + 1.0)  # nodes on [0, 1]
_WI = 0.5 * _W
# Lindley (1974): IRHD hardness -> k of Gent & Lindley's bonded-block formula
_LINDLEY_IRHD = (30.0, 35.0, 40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0)
_LINDLEY_K = (0.93, 0.89, 0.85, 0.80, 0.73, 0.64, 0.57, 0.54, 0.53)


def densification_strain(relative_density: float) -> float:
    """Gibson & Ashby's densification strain ``eps_D = 1 - 1.4 rho*/rho_s``."""
    return 1.0 - 1.4 * float(relative_density)


def _pole(law: str, eps_d: float) -> float:
    return 1.0 if law == "neo_hookean" else eps_d


def _raw(law: str, eps: np.ndarray, eps_d: float):
    """``(s, s', psi)`` of ``law`` below its cap."""
    if law == "winkler":
        return eps, np.ones_like(eps), 0.5 * eps * eps
    if law == "neo_hookean":
        lam = 1.0 - eps
        return ((1.0 / (lam * lam) - lam) / 3.0, (2.0 / lam**3 + 1.0) / 3.0,
                (lam * lam + 2.0 / lam - 3.0) / 6.0)  # fmt: skip
    if law == "gibson_ashby":
        c = PLATEAU_RATIO
        z = eps / c
        th = np.tanh(z)
        x = eps / eps_d
        s = c * (th + x * x / (1.0 - x))
        ds = (1.0 - th * th) + c / eps_d * (x * (2.0 - x) / (1.0 - x) ** 2)
        az = np.abs(z)
        lncosh = az + np.log1p(np.exp(-2.0 * az)) - math.log(2.0)
        psi = c * c * lncosh + c * eps_d * (-0.5 * x * x - x - np.log1p(-x))
        return s, ds, psi
    raise InputError(f"foam law must be one of {FOAM_LAWS}, got {law!r}")


def _law(law: str, eps, eps_d: float):
    """``(s, psi)`` with the tangent continuation beyond the cap."""
    eps = np.maximum(np.asarray(eps, dtype=float), 0.0)
    if law == "winkler":
        return eps, 0.5 * eps * eps
    ec = CAP[law] * _pole(law, eps_d)
    below = np.minimum(eps, ec)
    s, _, psi = _raw(law, below, eps_d)
    over = eps - below
    if not np.any(over > 0.0):
        return s, psi
    sc, dsc, pc = (float(v) for v in _raw(law, np.array(ec), eps_d))
    return s + dsc * over, psi + sc * over + 0.5 * dsc * over * over


def law_pressure(law: str, eps, eps_d: float = 0.72) -> np.ndarray:
    """Dimensionless pressure ``s(eps) = p / E`` of ``law`` (module docstring)."""
    return _law(law, eps, eps_d)[0]


def law_energy(law: str, eps, eps_d: float = 0.72) -> np.ndarray:
    """Dimensionless energy density ``psi(eps) = int_0^eps s``."""
    return _law(law, eps, eps_d)[1]


def _tube(law: str, delta, r, lf: float, eps_d: float, energy: bool) -> np.ndarray:
    d = np.maximum(np.asarray(delta, dtype=float), 0.0)
    r = np.asarray(r, dtype=float)
    phi_a = np.arccos(np.clip(1.0 - d / r, 0.0, 1.0))
    # split at the cap's strain (the law's second derivative jumps there)
    uc = (CAP[law] * _pole(law, eps_d) if law in CAP else 2.0 * d.max() / lf + 1.0) * lf
    phi_c: np.ndarray = np.arccos(np.clip((uc - d + r) / r, np.cos(phi_a), 1.0))
    out: np.ndarray = np.zeros(np.shape(d))
    bands: tuple[tuple[float | np.ndarray, np.ndarray], ...] = ((0.0, phi_c), (phi_c, phi_a))
    for lo, hi in bands:
        span = hi - lo
        phi = (lo if np.ndim(lo) == 0 else np.asarray(lo)[..., None]) + span[..., None] * _XI
        rr = r[..., None] if r.ndim else r
        u = np.maximum(d[..., None] - rr + rr * np.cos(phi), 0.0)
        s, psi = _law(law, u / lf, eps_d)
        density = lf * lf * psi if energy else lf * s
        out = out + 2.0 * span * ((density * rr * np.cos(phi)) @ _WI)
    return out


def law_area(law: str, delta, r, lf: float, eps_d: float = 0.72) -> np.ndarray:
    """``A_law(delta) = int lf s(u / lf) d eta`` [m^2]: the strip force is ``kw A_law``."""
    return _tube(law, delta, r, lf, eps_d, energy=False)


def law_volume(law: str, delta, r, lf: float, eps_d: float = 0.72) -> np.ndarray:
    """``V_law(delta) = int lf^2 psi(u / lf) d eta`` [m^3]: the stored energy is ``kw V_law``."""
    return _tube(law, delta, r, lf, eps_d, energy=True)


def contact_width(delta, r) -> np.ndarray:
    """Width ``2 r sin(phi_a)`` [m] of the tube's contact with the layer at depth ``delta``."""
    d = np.maximum(np.asarray(delta, dtype=float), 0.0)
    r = np.asarray(r, dtype=float)
    x = np.clip(r - d, 0.0, None)
    return 2.0 * np.sqrt(np.maximum(r * r - x * x, 0.0))


def bonded_factor_k(shore_a: float) -> float:
    """Gent & Lindley's material factor ``k`` for a rubber of hardness ``shore_a``.

    Lindley's table (IRHD 30-70, IRHD ~ Shore A), linear interpolation, the end
    values outside it (Shore A 10 is an extrapolation).
    """
    return float(np.interp(float(shore_a), _LINDLEY_IRHD, _LINDLEY_K))


def bonded_modulus_factor(shore_a: float, shape_factor: float) -> float:
    """``E_c / E = 1 + 2 k S^2`` (Gent & Lindley 1959) for the shape factor ``S``."""
    return 1.0 + 2.0 * bonded_factor_k(shore_a) * float(shape_factor) ** 2


def kelvin_voigt_pressure(
    law: str, eps, rate, modulus: float, loss_factor: float, frequency: float,
    eps_d: float = 0.72,
) -> np.ndarray:  # fmt: skip
    """Pressure [Pa] of a Kelvin-Voigt layer ``E s(eps) + eta_v eps'`` (module docstring).

    ``eta_v = loss_factor E / (2 pi frequency)``; ``rate`` is ``eps'`` [1/s].
    """
    eta_v = loss_factor * modulus / (2.0 * math.pi * frequency)
    return modulus * law_pressure(law, eps, eps_d) + eta_v * np.asarray(rate, dtype=float)
