"""Safety maps of any planar mechanism (``rmin_pin.mechanism``, e.g. the 3-RRR).

The same per-cell quantities as :mod:`rmin_pin.safety.safety_map`, on the generic
layer: the grid and the cells of :func:`rmin_pin.mechanism.workspace.mechanism_workspace`
(torque-limited, orientation slice ``phi`` for a pose output), each OK cell's
equilibrium solved again by continuation from its neighbour (``inverse_gsm``), and at
each contact point (``"output"``, a named point of ``mm.points``, e.g. the platform
joints ``B1``... and elbows ``C1``... of the 3-RRR, a frame or ``"<frame>@<s>"``):

- m_eff in the worst direction: the largest eigenvalue of ``Lambda = (Jg M^-1 Jg^T)^-1``,
  ``M`` the reduced mass matrix of Eq. (19) and ``Jg = Jc S``
  (:func:`rmin_pin.mechanism.effective_mass.mechanism_effective_mass`), motors free, a
  joint on a stop locked; the impact direction u is that eigenvector (worst-direction
  maps only);
- kr along u (:func:`rmin_pin.mechanism.stiffness.mechanism_contact_stiffness` with the
  controller's ``Kp`` of Eq. 24);
- Annex A per body region and the clamping bound ``|tau_0 + F Ja^T u| <= limit``
  (as :func:`rmin_pin.safety.safety_map.clamping_force`, the passive joints held).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from rmin_pin.errors import (
    ConvergenceError,
    InputError,
    ModelError,
    NoEquilibriumError,
    SingularityError,
)
from rmin_pin.mechanism.dynamics import independent_coordinates, mechanism_reduced_dynamics
from rmin_pin.mechanism.effective_mass import mechanism_effective_mass
from rmin_pin.mechanism.gsm import MechanismEquilibrium, inverse_gsm
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.stiffness import (
    mechanism_contact_stiffness,
    mechanism_controller_stiffness,
)
from rmin_pin.mechanism.workspace import CellStatus, MechanismWorkspace, mechanism_workspace
from rmin_pin.safety.safety_map import (
    SAME_BRANCH_TOL,
    SafetyMap,
    annex_a_arrays,
    motor_force_bound,
    resolve_bodies,
)
from rmin_pin.safety.stiffness import proportional_gain

__all__ = ["mechanism_safety_map", "mechanism_cell_equilibria"]


def _resolves(mm: MechanismModel, point: str) -> bool:
    try:
        mm.contact_ref(point)
    except ModelError:
        return False
    return True


def _target(mm: MechanismModel, x: float, z: float, phi: float) -> np.ndarray:
    return np.array([x, z, phi]) if mm.mechanism.output.size == 3 else np.array([x, z])


def mechanism_cell_equilibria(
    mm: MechanismModel, ws: MechanismWorkspace
) -> dict[tuple[int, int], MechanismEquilibrium]:
    """The equilibrium of every OK cell of ``ws``, by breadth-first continuation from the
    home equilibrium through the OK and torque-limited cells (as the map itself); each
    must reproduce its cell's largest motor torque within :data:`SAME_BRANCH_TOL`
    relative (the same branch)."""
    assert mm.home_equilibrium is not None
    ok = ws.status == CellStatus.OK
    walk = ok | (ws.status == CellStatus.TORQUE)
    if not ok.any():
        return {}
    ii, jj = np.nonzero(ok)
    home = mm.home_equilibrium.output
    k0 = int(np.argmin(np.hypot(ws.x[jj] - home[0], ws.z[ii] - home[1])))
    start = (int(ii[k0]), int(jj[k0]))
    out: dict[tuple[int, int], MechanismEquilibrium] = {}
    guess = mm.home_equilibrium
    a = guess.output
    b = _target(mm, float(ws.x[start[1]]), float(ws.z[start[0]]), ws.orientation)
    steps = max(1, math.ceil(float(np.max(np.abs(b - a))) / 0.01))
    for k in range(1, steps + 1):
        guess = inverse_gsm(mm, a + (b - a) * k / steps, guess=guess, check_working_mode=False)
    queue = [(start, guess)]
    seen = {start}
    while queue:
        (i, j), g = queue.pop(0)
        target = _target(mm, float(ws.x[j]), float(ws.z[i]), ws.orientation)
        try:
            eq = inverse_gsm(mm, target, guess=g, check_working_mode=False)
        except (ConvergenceError, NoEquilibriumError):
            continue
        ref = ws.max_torque[i, j]
        if abs(eq.torque_ratio - ref) > SAME_BRANCH_TOL * max(abs(ref), 1.0):
            continue
        if ok[i, j]:
            out[i, j] = eq
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nb = (i + di, j + dj)
            if nb not in seen and 0 <= nb[0] < ok.shape[0] and 0 <= nb[1] < ok.shape[1]:
                if walk[nb]:
                    seen.add(nb)
                    queue.append((nb, eq))
    return out


def mechanism_safety_map(
    mm: MechanismModel,
    points: Sequence[str] = ("output",),
    bodies: Sequence[str] = ("head", "hand", "belly"),
    resolution: float = 0.01,
    speed: float = 1.0,
    orientation: float = 0.0,
    torque_limit: float | None = None,
    body_set: str = "iso_ts_15066",
    body_file=None,
) -> SafetyMap:
    """Worst-direction safety map of a mechanism (module docstring).

    Raises
    ------
    ValueError
        Unknown point (the message lists the mechanism's), bad speed or region.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise InputError(f"speed must be finite and > 0 m/s, got {speed}")
    points = tuple(points)
    unknown = [p for p in points if not _resolves(mm, p)]
    if unknown or not points:
        raise InputError(f"{mm.name} has no point {', '.join(unknown) or '(none given)'}; "
                         f"its points are output, {', '.join(mm.points)}, a frame or "
                         "'<frame>@<distance>'")  # fmt: skip
    regions = resolve_bodies(bodies, body_set, body_file)
    assert mm.home_equilibrium is not None
    ws = mechanism_workspace(mm, mm.home_equilibrium, resolution, orientation, torque_limit)
    limit = ws.torque_limit
    t0 = time.perf_counter()
    eqs = mechanism_cell_equilibria(mm, ws)
    coords = independent_coordinates(mm, mm.home_q)
    na = mm.actuated.size
    kp = proportional_gain()
    shape = (len(points), *ws.status.shape)
    m_eff, angle, kr, clamp = (np.full(shape, np.nan) for _ in range(4))
    for (i, j), eq in eqs.items():
        dyn = mechanism_reduced_dynamics(mm, coords, eq.q, np.zeros(coords.generalized.size))
        Kp = mechanism_controller_stiffness(mm, eq, kp, coords)
        mm.kinematics(eq.q)
        for k, name in enumerate(points):
            em = mechanism_effective_mass(mm, eq, name, 0.0, dynamics=dyn)
            masses, V = em.principal()
            u = V[:, 1]  # a rigid direction (e.g. along a proximal link) is inf
            m_eff[k, i, j] = masses[1]
            Jg = mm.point_jacobian(mm.contact_ref(name))[1] @ dyn.S
            try:
                kr[k, i, j] = mechanism_contact_stiffness(mm, eq, Kp, name).along(u)
            except SingularityError:
                pass  # the point is held rigidly along some direction: kr infinite
            mm.kinematics(eq.q)
            angle[k, i, j] = math.atan2(u[1], u[0])
            clamp[k, i, j] = motor_force_bound(eq.motor_torques, Jg[:, :na].T @ u, limit)
    ratio = np.where(np.isnan(m_eff), np.nan, 1.0)  # the point moves at the given speed
    peak, vmax = annex_a_arrays(regions, m_eff, ratio, speed)
    inside = np.zeros(ws.status.shape, bool)
    for i, j in eqs:
        inside[i, j] = True
    return SafetyMap(
        robot=mm.name,
        design_hash=mm.home_equilibrium.mechanism_hash,
        x=ws.x,
        z=ws.z[::-1] if ws.z[0] < ws.z[-1] else ws.z,
        resolution=ws.resolution,
        torque_limit=limit,
        speed=float(speed),
        speed_direction=None,
        points=points,
        regions=regions,
        bodies=tuple(bodies),
        inside=_flip(inside, ws),
        m_eff=_flip(m_eff, ws),
        m_eff_worst=_flip(m_eff.copy(), ws),
        impact_angle=_flip(angle, ws),
        speed_ratio=_flip(ratio, ws),
        kr=_flip(kr, ws),
        clamp_force=_flip(clamp, ws),
        peak_force=_flip(peak, ws),
        permissible_speed=_flip(vmax, ws),
        workspace=ws,
        seconds=time.perf_counter() - t0,
    )


def _flip(a: np.ndarray, ws: MechanismWorkspace) -> np.ndarray:
    """Rows with z decreasing, as the two-leg maps (``imshow`` with origin upper)."""
    return a[..., ::-1, :] if ws.z[0] < ws.z[-1] else a
