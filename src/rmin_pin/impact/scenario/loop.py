"""The sampled closed loop of an impact run: controller ticks, fixed-step RK4, the log.

The controller (1 kHz, zero-order hold) computes a torque at each tick; between two
ticks the plant is integrated by fixed-step RK4: one step of ``dt_free`` per
sub-period far from the foam, ``dt_contact`` during the ticks that start within
``near`` (plus twice the distance the robot and impactor cover in one period) of
it. A coarse tick that would end in contact is integrated again at the fine step,
so the foam is never entered with a coarse step.

A free run (no face) can record **checkpoints**: the state and a copy of the
controller at each tick. The impact run of the same approach restarts from the
last checkpoint before the foam comes near (:func:`restart_index`): the approach
is simulated once, and the result is the same as a run from the start (the ticks
before are coarse in both).

A preloaded IFMD spring holds the impactor on a plastic stop
(:func:`rmin_pin.impact.contact.impactor.stop_projection`, applied after each step).

**Physical failures** end a run: two links whose capsules overlap
(:class:`rmin_pin.errors.LinkCollisionError`, checked at each tick) raise before the
impact has been measured (during the approach or the first contact); after the first
contact is over the run stops there and the log keeps the collision (the result
reports it). A diverging state raises :class:`rmin_pin.errors.NumericalError` (a
FloatingPointError) naming the state and the time.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from rmin_pin.control.computed_torque import Measurement
from rmin_pin.errors import LinkCollisionError, NumericalError
from rmin_pin.impact.contact.capsules import LinkGeometry
from rmin_pin.impact.contact.impactor import stop_projection
from rmin_pin.impact.contact.model import ContactModel

__all__ = ["Checkpoint", "RunLog", "closed_loop", "restart_index", "rk4", "hermite"]


def rk4(f, y, h, *args, k1=None):
    """One classical Runge-Kutta step of ``y' = f(y, *args)`` (``k1 = f(y)`` if known)."""
    if k1 is None:
        k1 = f(y, *args)
    k2 = f(y + 0.5 * h * k1, *args)
    k3 = f(y + 0.5 * h * k2, *args)
    k4 = f(y + h * k3, *args)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def hermite(t0, y0, f0, t1, y1, f1, t):
    """Cubic Hermite interpolation of positions with their rates."""
    h = t1 - t0
    r = (t - t0) / h
    h00, h10 = 2 * r**3 - 3 * r**2 + 1, r**3 - 2 * r**2 + r
    h01, h11 = -2 * r**3 + 3 * r**2, r**3 - r**2
    return h00 * y0 + h10 * h * f0 + h01 * y1 + h11 * h * f1


@dataclass(frozen=True, eq=False)
class Checkpoint:
    """State at the start of a controller tick and the controller before that tick."""

    t: float
    y: np.ndarray
    controller: object


@dataclass
class RunLog:
    """Samples of a run (every fine step, the end of every coarse tick)."""

    t: list = field(default_factory=list)
    y: list = field(default_factory=list)
    tau: list = field(default_factory=list)
    force: list = field(default_factory=list)
    depth: list = field(default_factory=list)
    links: list = field(default_factory=list)  # per-link foam forces (dict) or None
    contacts: list = field(default_factory=list)  # ContactState at the sample, or None
    first: tuple | None = None  # (t, y) at the first step ending in contact
    checkpoints: list = field(default_factory=list)
    collision: LinkCollisionError | None = None  # a self-collision that ended the run

    def append(self, t, y, tau, force=0.0, depth=0.0, links=None, contact=None) -> None:
        self.t.append(t)
        self.y.append(y)
        self.tau.append(tau)
        self.force.append(force)
        self.depth.append(depth)
        self.links.append(links)
        self.contacts.append(contact)


def _near(plant, y, geometry: LinkGeometry, period: float) -> float:
    """Distance the robot and the impactor may close in two periods [m]."""
    q, dq = plant.tree_state(y)
    _, vel = geometry.joint_states(q, dq)
    speed = max(math.hypot(vx, vz) for leg in vel for vx, vz in leg)
    return 2.0 * period * (speed + abs(y[2 * plant.npos + 1]))


def closed_loop(
    plant,
    controller,
    y0,
    t0: float,
    t_end: float,
    dt_free: float,
    dt_contact: float,
    contact: ContactModel | None = None,
    t_after: float | None = None,
    near: float = 3e-3,
    geometry: LinkGeometry | None = None,
    checkpoints: bool = False,
    near_geometry: LinkGeometry | None = None,
) -> tuple[RunLog, np.ndarray, float]:
    """Run the sampled closed loop from ``(t0, y0)``; returns the log, last state, time.

    With a ``contact`` the run stops ``t_after`` after the first contact. Without one
    (a free run) it stops at the first tick where the controller has left its
    tracking mode or saturates the motors. ``geometry`` enables the self-collision
    check at each tick; ``near_geometry`` (default ``geometry``) gives the link
    speeds of the fine-step criterion.

    Raises
    ------
    LinkCollisionError
        Two links overlap (the message names them and the time).
    NumericalError
        The state is no longer finite (a FloatingPointError; the message names it).
    """
    period = controller.period
    n_free = max(1, round(period / dt_free))
    n_fine = max(1, round(period / dt_contact))
    log = RunLog()
    y = np.array(y0, dtype=float)
    t = t0
    n_ticks = math.ceil((t_end - t0) / period - 1e-9)
    limit = controller.torque_limit - 1e-9
    name = plant.robot.name
    near_geometry = near_geometry or geometry
    cs = None  # contact at (t, y) when known
    stop = None if contact is None else stop_projection(contact.ifmd, plant.npos)
    for _ in range(n_ticks):
        if geometry is not None:
            hits = geometry.collisions(plant.tree_state(y)[0])
            if hits:
                exc = _collision(name, t, hits, log.first)
                if log.first is None or not _first_contact_over(log):
                    raise exc
                log.collision = exc  # after the impact: the run ends here
                break
        if checkpoints:
            log.checkpoints.append(Checkpoint(t, y, copy.copy(controller)))
        qa, dqa = plant.measurement(y)
        tau = controller(t, Measurement(qa, dqa))
        y = plant.hold(y, tau)  # a drive lag starts the tick (else y itself)
        if contact is None and (controller.mode != "tracking" or np.any(np.abs(tau) >= limit)):
            log.append(t, y, tau)  # a free run that can no longer be used: stop
            break
        fine = False
        if contact is not None:
            if cs is None:  # else: the contact at the end of the last fine step (same y)
                cs = plant.contact(y, contact)
            assert near_geometry is not None  # a run with a contact has its geometry
            fine = cs.active > 0 or cs.gap < near + _near(plant, y, near_geometry, period)
        if not fine:
            h = period / n_free
            yc = y
            for _ in range(n_free):
                yc = rk4(plant.rhs, yc, h, tau, contact)
                if stop is not None:
                    yc = stop(yc)
            if contact is None or plant.contact(yc, contact).active == 0:
                y, cs = yc, None
                t += period
                log.append(t, y, tau)
                _check_finite(name, y, t)
                if log.first is not None and t_after is not None and t >= log.first[0] + t_after:
                    break
                continue
        h = period / n_fine
        t_tick = t
        for j in range(n_fine):
            # the contact at the step's start (logged) is the first RK4 stage's
            y0, k1 = y, plant.rhs(y, tau, contact, cs)
            y = rk4(plant.rhs, y0, h, tau, contact, k1=k1)
            if stop is not None:
                y = stop(y)
            t = t_tick + (j + 1) * h
            cs = plant.contact(y, contact, details=True)
            if log.first is None and cs.active > 0:
                log.first = _onset(plant, contact, tau, t - h, y0, k1, t, y, cs)
            log.append(t, y, tau, cs.force, cs.max_depth, cs.link_forces, cs)
        _check_finite(name, y, t)
        if log.first is not None and t_after is not None and t >= log.first[0] + t_after:
            break
    return log, y, t


def _onset(plant, contact, tau, t0, y0, f0, t1, y1, cs1) -> tuple[float, np.ndarray]:
    """First contact within the step ``(t0, y0) -> (t1, y1)``: ``(t, y)`` just after it.

    Bisection on the cubic Hermite interpolant of the step (positions with their
    rates, as the free run's crossing of ``p(tc)``), to 1e-8 s: the first-contact
    state does not depend on the step.
    """
    f1 = plant.rhs(y1, tau, contact, cs1)
    lo, hi, y_hi = t0, t1, y1
    while hi - lo > 1e-8:
        mid = 0.5 * (lo + hi)
        ym = hermite(t0, y0, f0, t1, y1, f1, mid)
        if plant.contact(ym, contact).active > 0:
            hi, y_hi = mid, ym
        else:
            lo = mid
    return hi, np.array(y_hi)


def _collision(name: str, t: float, hits, first) -> LinkCollisionError:
    h = hits[0]
    when = f"t = {t:.4f} s"
    if first is not None:
        when += f" ({1e3 * (t - first[0]):.1f} ms after the first contact with the IFMD)"
    elif t < 0:
        when += " (before the move)"
    return LinkCollisionError(
        f"{name}: links {h.links[0]} and {h.links[1]} collide at {when}: their capsules "
        f"overlap by {-1e3 * h.clearance:.1f} mm",
        t=t,
        links=h.links,
    )


def _first_contact_over(log: RunLog) -> bool:
    """Whether the foam force has come back to zero since the first contact."""
    f = np.array(log.force)
    k = int(np.argmax(f > 0.0))
    return bool(np.any(f[k:] <= 0.0))


def _check_finite(name: str, y: np.ndarray, t: float) -> None:
    if not np.all(np.isfinite(y)):
        raise NumericalError(
            f"{name}: simulation diverged at t = {t:.4f} s (state {np.round(y, 6).tolist()})"
        )


def restart_index(
    plant, free_log: RunLog, contact: ContactModel, geometry: LinkGeometry, near: float = 3e-3
) -> int:
    """Index of the checkpoint of a free run from which the impact run must start.

    The first tick whose start is close enough to the foam to be integrated at the
    fine step (the criterion of :func:`closed_loop`); the ticks before it are coarse
    in the impact run as in the free run.
    """
    cps = free_log.checkpoints
    cs_next = None  # the contact at checkpoint k + 1, reused at the next k
    for k, cp in enumerate(cps):
        period = cp.controller.period
        cs = cs_next if cs_next is not None else plant.contact(cp.y, contact)
        if cs.active > 0 or cs.gap < near + _near(plant, cp.y, geometry, period):
            return k
        cs_next = plant.contact(cps[k + 1].y, contact) if k + 1 < len(cps) else None
        if cs_next is not None and cs_next.active > 0:
            return k  # tick k would end in contact: integrated again at the fine step
    return len(cps) - 1
