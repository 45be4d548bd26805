"""Effective mass of any planar mechanism at a contact point (ISO/TS 15066 Annex A).

As the R-Min family's :mod:`rmin_pin.safety.effective_mass`, on the generic model: with
the velocity map ``q' = S qg'`` of the reduced dynamics (Eq. 19,
:func:`rmin_pin.mechanism.dynamics.mechanism_reduced_dynamics`), ``M = S^T M_t S`` and a
point's tree Jacobian ``Jc``, an impulse ``P n`` at the point changes its velocity by
``Jg M^-1 Jg^T n P`` (``Jg = Jc S``): the contact-space inverse inertia
``Lambda^-1 = Jg M^-1 Jg^T`` and

    m_eff = 1 / (n^T Jg M^-1 Jg^T n).

For a pose output the body that carries the point also turns: with its planar rate
``w . q'`` (``Jw``, one row), an angular impulse sees the moment of inertia
``I_eff = 1 / (Jw S M^-1 S^T Jw^T)`` [kg m^2] (the rotational effective mass).

``motors="free"`` (default: a short impact transmits no impulse through the controller)
or ``"locked"`` (the motor rates held at zero: only ``qu`` is free; a mechanism whose
passive joints are all dependent is then a structure, ``m_eff = inf``). A joint resting
on a stop at the equilibrium (``eq.stops``) stays locked (``stop="equilibrium"``, the
family's default) or is ignored (``"free"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rmin_pin.dynamics.contact_space import MOTOR_MODES, STOP_MODES, direction, mass_along
from rmin_pin.errors import InputError
from rmin_pin.mechanism.dynamics import (
    MechanismCoordinates,
    MechanismDynamics,
    independent_coordinates,
    mechanism_reduced_dynamics,
)
from rmin_pin.mechanism.equilibrium import MechanismEquilibrium
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.statics.stability import kernel_basis

__all__ = ["MechanismEffectiveMass", "mechanism_effective_mass"]


@dataclass(frozen=True, eq=False)
class MechanismEffectiveMass:
    """Effective mass of a mechanism at a point.

    Attributes
    ----------
    mechanism, point, motors : str
    coordinates : tuple of str
        The generalised coordinates free during the impact.
    contact_jacobian : numpy.ndarray
        ``d p_c / d v`` (2 x n_free) in the free rates.
    inverse_inertia : numpy.ndarray
        ``Lambda^-1`` (2 x 2) [1/kg].
    direction : numpy.ndarray
        Unit direction n.
    mass : float
        ``m_eff`` along n [kg] (``inf``: the point cannot move along n).
    rotational_inverse_inertia : float or None
        ``Jw S M^-1 S^T Jw^T`` of the body carrying the point [1/(kg m^2)] (pose outputs).
    """

    mechanism: str
    point: str
    motors: str
    coordinates: tuple[str, ...]
    contact_jacobian: np.ndarray
    inverse_inertia: np.ndarray
    direction: np.ndarray
    mass: float
    rotational_inverse_inertia: float | None = None

    def along(self, n: float | np.ndarray) -> float:
        """m_eff along another direction (angle [rad] or vector) [kg]."""
        return mass_along(self.inverse_inertia, direction(n))

    @property
    def rotational_mass(self) -> float | None:
        """The moment of inertia an angular impulse sees [kg m^2] (``inf``: the body
        cannot turn; None: not a pose output)."""
        w = self.rotational_inverse_inertia
        if w is None:
            return None
        return mass_along(np.array([[w]]), np.ones(1))

    def principal(self) -> tuple[np.ndarray, np.ndarray]:
        """Principal effective masses (ascending) [kg] and their directions (columns)."""
        w, v = np.linalg.eigh(self.inverse_inertia)
        masses = np.array([mass_along(self.inverse_inertia, v[:, k]) for k in (1, 0)])
        return masses, v[:, ::-1]


def mechanism_effective_mass(
    mm: MechanismModel,
    eq: MechanismEquilibrium,
    point: str,
    n: float | np.ndarray,
    motors: str = "free",
    stop: str = "equilibrium",
    coordinates: MechanismCoordinates | None = None,
    dynamics: MechanismDynamics | None = None,
) -> MechanismEffectiveMass:
    """``m_eff = 1 / (n^T Jg M^-1 Jg^T n)`` at a contact point (module docstring).

    Parameters
    ----------
    mm, eq
        The mechanism and the configuration at the time of impact.
    point : str
        A contact point (:meth:`MechanismModel.contact_ref`: a named point,
        ``"output"``, a frame or ``"<frame>@<s>"``).
    n : float or array_like
        Impact direction: an angle from +x [rad] or a 2-vector.
    motors, stop : str
        As :func:`rmin_pin.safety.effective_mass.effective_mass`.
    coordinates : MechanismCoordinates, optional
        ``qg`` (default :func:`independent_coordinates` at home); the result does not
        depend on the choice.
    dynamics : MechanismDynamics, optional
        The reduced model at ``eq.q`` if already evaluated (a map over many points).

    Raises
    ------
    ModelError
        Unknown point (the message lists the named points).
    """
    if motors not in MOTOR_MODES:
        raise InputError(f"motors must be one of {MOTOR_MODES}, got {motors!r}")
    if stop not in STOP_MODES:
        raise InputError(f"stop must be one of {STOP_MODES}, got {stop!r}")
    if eq.mechanism_hash != mm.mechanism_hash:
        raise InputError(f"the equilibrium is of {eq.mechanism!r}, not of {mm.name!r}")
    u = direction(n)
    ref = mm.contact_ref(point)
    if dynamics is not None:
        coords, dyn = dynamics.coordinates, dynamics
    else:
        coords = coordinates or independent_coordinates(mm, mm.home_q)
        dyn = mechanism_reduced_dynamics(mm, coords, eq.q, np.zeros(coords.generalized.size))
    ng = coords.generalized.size
    mm.kinematics(eq.q)
    _, Jc = mm.point_jacobian(ref)
    rows = [Jc]
    pose = mm.mechanism.output.kind == "pose"
    if pose:
        rows.append((mm.w * ref.mask)[None, :])
    Jg = np.vstack(rows) @ dyn.S
    na = mm.actuated.size
    free = np.arange(ng) if motors == "free" else np.arange(na, ng)
    T = np.eye(ng)[:, free]  # qg' = T v
    stopped = [] if stop == "free" else [mm.joint_names.index(j) for j, *_ in eq.stops]
    if stopped and free.size:
        T = T @ kernel_basis(dyn.S[stopped] @ T)
    if T.shape[1]:
        Jf = Jg @ T
        inv = Jf @ np.linalg.solve(T.T @ dyn.M @ T, Jf.T)
        inv = 0.5 * (inv + inv.T)
    else:
        Jf, inv = np.zeros((Jg.shape[0], 0)), np.zeros((Jg.shape[0], Jg.shape[0]))
    names = tuple(coords.names[i] for i in free)
    return MechanismEffectiveMass(
        mechanism=mm.name,
        point=point,
        motors=motors,
        coordinates=names,
        contact_jacobian=Jf[:2],
        inverse_inertia=inv[:2, :2],
        direction=u,
        mass=mass_along(inv[:2, :2], u),
        rotational_inverse_inertia=float(inv[2, 2]) if pose else None,
    )
