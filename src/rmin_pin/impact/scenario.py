"""Impact of the robot on the IFMD (Sec. 5.2-5.3): approach, placement, simulation.

One **impact scenario** (Sec. 5.2.2) is a robot (R-Min, R-Min+, five-bar), an impact
configuration of Table 4 (Co, Cp, So, Sp), a body part (IFMD setting of Table 3) and
an end-effector speed at the time of impact ``ve(tc)``. :func:`simulate_impact` runs it:

1. **Approach** (:func:`approach_trajectory`): a straight line through ``p(tc)`` along
   ``theta_e``, travelled with a quintic ramp up to the speed ``ve`` (peak
   acceleration ``accel``), a stretch at constant speed through ``p(tc)`` and a ramp
   down beyond it (which the robot never reaches: it hits the IFMD). Motor references
   by the quasi-static inverse (:func:`rmin_pin.control.trajectory.motor_reference`); the
   whole path must lie in the torque-limited workspace.
2. **Free run** (no IFMD): the closed loop of the control issue (Eq. 22 on the
   encoder estimate for R-Min, computed torque for the five-bar, 1 kHz, saturation)
   on the true dynamics (Eq. 19) until P crosses ``p(tc)``. The measured speed of P
   there corrects the commanded speed (R-Min's passive joints swing, so P does not
   move exactly as the reference) until ``|p'| = ve`` within 0.5 %.
3. **Placement**: the IFMD axis, along ``theta_c`` (Table 4, default) or normal to
   the distal arm at that instant (``orientation="normal"``), passes through the
   intended point (O23 for R-Min and ``link_22@0.2`` for the five-bar in Co/So, P in
   Cp/Sp); the foam surface is moved along the axis until it touches the robot's
   capsules at that instant. If the robot would first touch the face elsewhere than
   on the links around the intended point, :class:`ImpactSetupError` says where.
4. **Impact run**: the same closed loop with the foam contact
   (:func:`rmin_pin.impact.ifmd.foam_contact`) and the impactor on its spring, fixed-step
   RK4 (``dt_free`` far from the foam, ``dt_contact`` when within a few millimetres
   of it), the controller held between its ticks (ZOH). An impact detector (the
   tracking-error detector of :mod:`rmin_pin.control.computed_torque`) switches the controller to
   gravity compensation (Sec. 5.1.1).
5. **Checks**: at the first contact the intended point is on the IFMD axis within
   1 mm and ``|p'|`` equals ``ve`` within 2 % (else :class:`ImpactSetupError`).

The contact force enters the dynamics through the contact Jacobian: for each loaded
strip of the face, ``J^T f g`` with ``J = J_tree(point) S`` the Jacobian of the
segment point in the generalised coordinates ``qg`` (``q_tree' = S qg'``).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np

from rmin_pin.control.computed_torque import (
    ComputedTorqueController,
    Measurement,
    TrackingErrorDetector,
)
from rmin_pin.control.trajectory import (
    CartesianLine,
    CartesianTrajectory,
    MotorReference,
    motor_reference,
)
from rmin_pin.core.robot import Robot, load
from rmin_pin.errors import ConvergenceError, ImpactSetupError, NoEquilibriumError, WorkspaceError
from rmin_pin.impact.ifmd import (
    IFMD,
    ContactState,
    Face,
    Segments,
    foam_contact,
    ifmd_setting,
    sensor_signal,
)
from rmin_pin.impact.ifmd import silhouette as _silhouette
from rmin_pin.robots.configurations import ImpactConfiguration, contact_point, distal_arm_normal
from rmin_pin.robots.configurations import impact_configuration as _impact_configuration
from rmin_pin.statics.equilibrium import inverse_geometrico_static

__all__ = [
    "ApproachLaw",
    "ImpactScenario",
    "ImpactResult",
    "ImpactPlacement",
    "approach_trajectory",
    "robot_segments",
    "simulate_impact",
    "allowed_links",
    "POINT_TOLERANCE",
    "SPEED_TOLERANCE",
]

POINT_TOLERANCE = 1e-3  # [m], intended point on the IFMD axis at first contact
SPEED_TOLERANCE = 0.02  # relative, |p'| vs ve at first contact
_SPEED_TARGET = 0.005  # relative, goal of the speed correction of the free run
_MAX_SPEED_PASSES = 5
_ACCEL_FACTORS = (1.0, 0.7, 0.5, 0.35, 0.25)  # ramp acceleration tried when the motors saturate

Orientation = Literal["table", "normal"]


# ---------------------------------------------------------------------- approach
@dataclass(frozen=True)
class ApproachLaw:
    """Ramp up, constant speed, ramp down: ``s(t)`` on a path of length ``length``.

    The ramps are the halves of a quintic point-to-point law (zero acceleration at
    both ends of each ramp): ramp up over ``d_acc`` in ``t_acc = 1.875 d_acc / v``,
    peak acceleration ``0.821 v^2 / d_acc``.

    Attributes
    ----------
    d_acc, d_cruise, d_dec : float
        Lengths of the ramp up, the constant-speed part and the ramp down [m].
    speed : float
        Cruise speed v [m/s].
    """

    d_acc: float
    d_cruise: float
    d_dec: float
    speed: float

    def __post_init__(self) -> None:
        for name in ("d_acc", "d_dec", "speed"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")
        if not (math.isfinite(self.d_cruise) and self.d_cruise >= 0):
            raise ValueError(f"d_cruise must be >= 0, got {self.d_cruise}")

    @property
    def length(self) -> float:
        return self.d_acc + self.d_cruise + self.d_dec

    @property
    def t_acc(self) -> float:
        return 1.875 * self.d_acc / self.speed

    @property
    def t_dec(self) -> float:
        return 1.875 * self.d_dec / self.speed

    @property
    def duration(self) -> float:
        return self.t_acc + self.d_cruise / self.speed + self.t_dec

    def time_at(self, s: float) -> float:
        """Time at which the cruise part reaches arc length ``s`` (``d_acc <= s``)."""
        return self.t_acc + (s - self.d_acc) / self.speed

    def evaluate(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s, s', s'')`` at times ``t``."""
        t = np.asarray(t, dtype=float)
        v, ta, td = self.speed, self.t_acc, self.t_dec
        t_end_cruise = ta + self.d_cruise / v
        sa, dsa, ddsa = _quintic(2.0 * self.d_acc, 2.0 * ta, t)
        sd, dsd, ddsd = _quintic(2.0 * self.d_dec, 2.0 * td, t - t_end_cruise + td)
        up, down = t < ta, t > t_end_cruise
        s = np.where(
            up,
            sa,
            np.where(down, self.d_acc + self.d_cruise + sd - self.d_dec, self.d_acc + v * (t - ta)),
        )
        ds = np.where(up, dsa, np.where(down, dsd, v))
        dds = np.where(up, ddsa, np.where(down, ddsd, 0.0))
        return s, ds, dds


def _quintic(length: float, duration: float, t: np.ndarray):
    r = np.clip(t / duration, 0.0, 1.0)
    r2 = r * r
    return (
        length * r2 * r * (10.0 - 15.0 * r + 6.0 * r2),
        length / duration * r2 * (30.0 - 60.0 * r + 30.0 * r2),
        length / duration**2 * r * (60.0 - 180.0 * r + 120.0 * r2),
    )


def approach_trajectory(
    config: ImpactConfiguration,
    speed: float,
    accel: float = 25.0,
    cruise_before: float = 0.02,
    cruise_after: float = 0.02,
) -> tuple[CartesianTrajectory, float]:
    """Straight approach to ``p(tc)`` along ``theta_e`` at ``speed`` (Sec. 5.2.1).

    Returns the trajectory and the reference time at which it passes ``p(tc)``.
    """
    if not (math.isfinite(accel) and accel > 0):
        raise ValueError(f"accel must be > 0 m/s^2, got {accel}")
    e = np.array([math.cos(config.theta_e), math.sin(config.theta_e)])
    d_acc = 0.821 * speed * speed / accel
    law = ApproachLaw(d_acc, cruise_before + cruise_after, 0.5 * d_acc, speed)
    pc = np.asarray(config.p, dtype=float)
    line = CartesianLine(pc - (d_acc + cruise_before) * e, pc + (cruise_after + law.d_dec) * e)
    return CartesianTrajectory(line, law), law.time_at(d_acc + cruise_before)


# ---------------------------------------------------------------------- geometry
class _Geometry:
    """Closed-form link end points and their Jacobians (Eq. 1)."""

    def __init__(self, robot: Robot) -> None:
        p = robot.params
        names = list(robot.coordinate_names)
        self.nq = robot.nq
        self.legs = []
        for i, leg in enumerate(p.legs, start=1):
            base = ((-1.0 if i == 1 else 1.0) * p.base_half_width, 0.0)
            idx = [names.index(f"q{i}{j}") for j in range(1, len(leg) + 1)]
            self.legs.append((base, idx, [lk.length for lk in leg]))
        self.names = tuple(
            f"link_{i}{j}" for i, leg in enumerate(p.legs, 1) for j in range(1, len(leg) + 1)
        )
        self.radius = np.array([lk.radius for leg in p.legs for lk in leg])
        # segment k: (leg, index of its start joint point, index of its end point)
        self.segment_legs = [
            (li, m) for li, (_, idx, _) in enumerate(self.legs) for m in range(len(idx))
        ]

    def joint_points(self, q) -> list[list[tuple[float, float]]]:
        """Per leg: base, O_i2, ..., tip (x, z) [m]."""
        out = []
        for base, idx, lengths in self.legs:
            x, z = base
            pts = [base]
            th = 0.0
            for k, ell in zip(idx, lengths, strict=True):
                th += q[k]
                x += ell * math.cos(th)
                z += ell * math.sin(th)
                pts.append((x, z))
            out.append(pts)
        return out

    def endpoints(self, pts) -> tuple[np.ndarray, np.ndarray]:
        a = np.array([pts[li][m] for li, m in self.segment_legs])
        b = np.array([pts[li][m + 1] for li, m in self.segment_legs])
        return a, b

    def point_jacobian(self, pts, leg: int, m: int, S: np.ndarray) -> np.ndarray:
        """Jacobian (2, ng) of joint point ``m`` of ``leg`` in qg (``S``: velocity map)."""
        _, idx, _ = self.legs[leg]
        px, pz = pts[leg][m]
        J = np.zeros((2, S.shape[1]))
        for k in range(m):
            ox, oz = pts[leg][k]
            row = S[idx[k]]
            J[0] -= (pz - oz) * row
            J[1] += (px - ox) * row
        return J

    def points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """End points (ns, 2) and their tree Jacobians (ns, 2, nq)."""
        pts = self.joint_points(q)
        a, b = self.endpoints(pts)
        eye = np.eye(self.nq)
        ja = np.array([self.point_jacobian(pts, li, m, eye) for li, m in self.segment_legs])
        jb = np.array([self.point_jacobian(pts, li, m + 1, eye) for li, m in self.segment_legs])
        return a, b, ja, jb

    def segments(self, q, S, dqg, face: Face | None = None, surface: float = -math.inf):
        """Capsules whose top along ``face.n`` is above ``surface`` (all without face)."""
        pts = self.joint_points(q)
        a, b = self.endpoints(pts)
        keep = range(len(self.segment_legs))
        if face is not None:
            n = face.n
            top = np.maximum(a @ n, b @ n) + self.radius
            at, bt = a @ face.t, b @ face.t
            half = 0.5 * face.strip_width
            lateral = (np.minimum(at, bt) - self.radius < face.y[-1] + half) & (
                np.maximum(at, bt) + self.radius > face.y[0] - half
            )
            keep = np.nonzero((top > surface) & lateral)[0]
            if keep.size == 0:
                return None, float(surface - top.max())
        sl = [self.segment_legs[k] for k in keep]
        ja = np.array([self.point_jacobian(pts, li, m, S) for li, m in sl])
        jb = np.array([self.point_jacobian(pts, li, m + 1, S) for li, m in sl])
        keep = list(keep)
        seg = Segments(
            a[keep],
            b[keep],
            self.radius[keep],
            ja,
            jb,
            ja @ dqg,
            jb @ dqg,
            tuple(self.names[k] for k in keep),
        )
        return seg, 0.0


def robot_segments(
    robot: Robot, q: np.ndarray, S: np.ndarray, dqg: np.ndarray, geometry: _Geometry | None = None
) -> Segments:
    """Capsules of every link at tree configuration ``q`` (radii of Tables 1-2 tubes).

    ``S`` is the velocity map (``q' = S qg'``); the Jacobians are in ``qg``.
    """
    g = geometry or _Geometry(robot)
    return g.segments(q, S, np.asarray(dqg, dtype=float))[0]


def allowed_links(robot: Robot, target: str) -> tuple[str, ...]:
    """Links on which a contact counts as "at" the intended point ``target``."""
    if target == "P":
        n = robot.params.n_links_per_leg
        return (f"link_1{n}", f"link_2{n}")
    if target.startswith("link_"):
        return (target.partition("@")[0],)
    if target.startswith("O") and len(target) == 3:
        i, j = target[1], int(target[2])
        return (f"link_{i}{j - 1}", f"link_{i}{j}")
    raise ValueError(f"no contact rule for point {target!r}")


# ---------------------------------------------------------------------- dynamics
class _Plant:
    """Robot + IFMD: reduced dynamics (Eq. 19), capsules, foam, impactor."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.geometry = _Geometry(robot)
        self.ng = 4 if robot.underactuated else 2
        try:
            from rmin_pin.dynamics.reduced import reduced_model

            rm = reduced_model(robot)
            self._reduced = rm.reduced_dynamics
            self.backend = "pinocchio"
        except ImportError:  # pragma: no cover - the Lagrange model as fallback
            self._reduced = None
            self.backend = "lagrange"

    def reduced(self, qg, dqg):
        """``(M, c, q_tree, S)`` at the state."""
        if self._reduced is not None:
            rd = self._reduced(qg, dqg)
            return rd.M, rd.c, rd.q, rd.S
        from rmin_pin import lagrange  # pragma: no cover

        p = self.robot.params
        M, c = lagrange.reduced_dynamics(p, qg, dqg)
        return M, c, lagrange.closure(p, qg), lagrange.velocity_map(p, qg)

    def segments(self, q, S, dqg) -> Segments:
        return self.geometry.segments(q, S, dqg)[0]

    def _contact(
        self,
        q,
        S,
        dqg,
        face: Face,
        ifmd: IFMD,
        xi: float,
        dxi: float,
        details: bool = False,
        energy: bool = False,
    ) -> ContactState:
        surface = face.surface + xi
        seg, gap = self.geometry.segments(q, S, dqg, face, surface)
        if seg is None:
            return ContactState(np.zeros(self.ng), 0.0, 0.0, 0.0, gap, 0.0, 0)
        return foam_contact(seg, face, ifmd, xi, dxi, self.ng, details, energy)

    def rhs(self, y, tau, face: Face | None, ifmd: IFMD | None):
        ng = self.ng
        qg, dqg = y[:ng], y[ng : 2 * ng]
        M, c, q, S = self.reduced(qg, dqg)
        f = -c
        f[:2] += tau
        out = np.empty_like(y)
        out[:ng] = dqg
        out[2 * ng + 3] = tau @ dqg[:2]  # motor work
        if face is None:
            out[ng : 2 * ng] = np.linalg.solve(M, f)
            out[2 * ng : 2 * ng + 3] = 0.0
            return out
        xi, dxi = y[2 * ng], y[2 * ng + 1]
        cs = self._contact(q, S, dqg, face, ifmd, xi, dxi)
        out[ng : 2 * ng] = np.linalg.solve(M, f + cs.generalized_force)
        out[2 * ng] = dxi
        out[2 * ng + 1] = (cs.force - ifmd.spring_stiffness * xi) / ifmd.impactor_mass
        out[2 * ng + 2] = cs.dissipation_power
        return out

    def contact(
        self, y, face: Face, ifmd: IFMD, details: bool = False, energy: bool = False
    ) -> ContactState:
        ng = self.ng
        qg, dqg = y[:ng], y[ng : 2 * ng]
        _, _, q, S = self.reduced(qg, dqg)
        return self._contact(q, S, dqg, face, ifmd, y[2 * ng], y[2 * ng + 1], details, energy)

    def point_velocity(self, name: str, y) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity of a named point at state ``y``."""
        ng = self.ng
        qg, dqg = y[:ng], y[ng : 2 * ng]
        _, _, q, S = self.reduced(qg, dqg)
        return self.robot.point(name, q), self.robot.point_jacobian(name, q) @ (S @ dqg)

    def energy(self, y, ifmd: IFMD | None, face: Face | None) -> float:
        """Mechanical energy: robot (kinetic + gravity + spring), impactor, foam [J]."""
        ng = self.ng
        qg, dqg = y[:ng], y[ng : 2 * ng]
        M, _, q, _ = self.reduced(qg, dqg)
        E = 0.5 * float(dqg @ M @ dqg) + self.robot.potential_energy(q)
        if ifmd is not None:
            xi, dxi = y[2 * ng], y[2 * ng + 1]
            E += 0.5 * ifmd.spring_stiffness * xi * xi + 0.5 * ifmd.impactor_mass * dxi * dxi
            if face is not None:
                E += self.contact(y, face, ifmd, energy=True).elastic_energy
        return E


def _rk4(f, y, h, *args):
    k1 = f(y, *args)
    k2 = f(y + 0.5 * h * k1, *args)
    k3 = f(y + 0.5 * h * k2, *args)
    k4 = f(y + h * k3, *args)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@dataclass
class _Log:
    t: list = field(default_factory=list)
    y: list = field(default_factory=list)
    tau: list = field(default_factory=list)
    force: list = field(default_factory=list)
    depth: list = field(default_factory=list)
    first: tuple | None = None  # (t, y) at the first step ending in contact


def _closed_loop(
    plant: _Plant,
    controller,
    y0,
    t0: float,
    t_end: float,
    dt_free: float,
    dt_contact: float,
    face: Face | None = None,
    ifmd: IFMD | None = None,
    t_after: float | None = None,
    near: float = 3e-3,
) -> tuple[_Log, np.ndarray, float]:
    """Fixed-step RK4 of the sampled closed loop; returns the log, last state, time.

    With a face, the step is ``dt_contact`` during the controller periods that start
    within ``near`` (plus twice the distance covered in one period) of the foam; the
    foam force is logged at those steps, and the run stops ``t_after`` after the
    first contact. Without a face (a free run) the run stops at the first tick where
    the controller has left its tracking mode or saturates the motors.
    """
    period = controller.period
    n_free = max(1, round(period / dt_free))
    n_fine = max(1, round(period / dt_contact))
    ng = plant.ng
    log = _Log()
    y = np.array(y0, dtype=float)
    t = t0
    n_ticks = math.ceil((t_end - t0) / period - 1e-9)
    limit = plant.robot.params.motor_torque_limit - 1e-9
    for _ in range(n_ticks):
        tau = controller(t, Measurement(y[:2], y[ng : ng + 2]))
        if face is None and (controller.mode != "tracking" or np.any(np.abs(tau) >= limit)):
            log.t.append(t)  # a free run that can no longer be used: stop
            log.y.append(y)
            log.tau.append(tau)
            log.force.append(0.0)
            log.depth.append(0.0)
            break
        fine = False
        if face is not None:
            cs = plant.contact(y, face, ifmd)
            speed = float(np.max(np.abs(y[ng : 2 * ng]))) * 0.8 + abs(y[2 * ng + 1])
            fine = cs.active > 0 or cs.gap < near + 2.0 * period * speed
        m = n_fine if fine else n_free
        h = period / m
        for j in range(m):
            y = _rk4(plant.rhs, y, h, tau, face, ifmd)
            t += h
            if fine:
                cs = plant.contact(y, face, ifmd)
                if log.first is None and cs.active > 0:
                    log.first = (t, y.copy())
                log.force.append(cs.force)
                log.depth.append(cs.max_depth)
            elif j < m - 1:
                continue
            else:
                log.force.append(0.0)
                log.depth.append(0.0)
            log.t.append(t)
            log.y.append(y)
            log.tau.append(tau)
        if not np.all(np.isfinite(y)):
            raise FloatingPointError(f"{plant.robot.name}: simulation diverged at t = {t:.4f} s")
        if log.first is not None and t_after is not None and t >= log.first[0] + t_after:
            break
    return log, y, t


# ---------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class ImpactScenario:
    """One impact scenario of Sec. 5.2.2 and the numerical settings of its simulation.

    Attributes
    ----------
    robot : str
        ``"rmin"``, ``"rmin_plus"`` or ``"fivebar"``.
    config : str or ImpactConfiguration
        ``"Co"``, ``"Cp"``, ``"So"``, ``"Sp"`` (Table 4), or a configuration of one's own.
    body : str
        ``"head"``, ``"leg"``, ``"belly"`` (Table 3).
    speed : float
        ``ve(tc)`` [m/s].
    orientation : {"table", "normal"}
        IFMD axis along theta_c of Table 4, or normal to the distal arm of leg 2
        (O22 -> P) at the time of impact.
    ifmd_overrides : tuple of (str, value)
        Changes to the IFMD of Table 3 (e.g. ``(("restitution", 0.3),)``).
    accel : float
        Peak acceleration of the approach ramp [m/s^2].
    detector_threshold : float
        Motor tracking error that detects the impact [rad].
    dt_free, dt_contact : float
        RK4 steps away from and near the foam [s].
    t_before, t_after : float
        Rest before the move; simulated time after the first contact [s].
    theta_c : float or None
        Override of the IFMD axis direction [rad] (for tests of bad input).
    """

    robot: str = "rmin"
    config: str | ImpactConfiguration = "Co"
    body: str = "head"
    speed: float = 1.0  # [m/s]
    orientation: str = "table"
    ifmd_overrides: tuple = ()
    accel: float = 25.0  # [m/s^2]
    detector_threshold: float = math.radians(0.5)  # [rad]
    dt_free: float = 2.5e-4  # [s]
    dt_contact: float = 1e-4  # [s]
    t_before: float = 0.2  # [s]
    t_after: float = 0.15  # [s]
    theta_c: float | None = None

    def __post_init__(self) -> None:
        if self.orientation not in ("table", "normal"):
            raise ValueError(f"orientation must be 'table' or 'normal', got {self.orientation!r}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"speed must be finite and > 0 m/s, got {self.speed}")
        for name in ("dt_free", "dt_contact", "t_after", "detector_threshold"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")
        self.configuration()
        ifmd_setting(self.body)

    def configuration(self) -> ImpactConfiguration:
        """The impact configuration (Table 4 row or the one given)."""
        if isinstance(self.config, ImpactConfiguration):
            return self.config
        return _impact_configuration(self.config)

    @property
    def key(self) -> str:
        """File-name key, e.g. ``"rmin_Co_head_1.00"``."""
        extra = "" if self.orientation == "table" else "_normal"
        return f"{self.robot}_{self.configuration().name}_{self.body}_{self.speed:.2f}{extra}"

    def ifmd(self) -> IFMD:
        return ifmd_setting(self.body, **dict(self.ifmd_overrides))


@dataclass(frozen=True)
class ImpactPlacement:
    """Where the IFMD is placed (step 3 of the module docstring).

    Attributes
    ----------
    target : str
        Intended contact point.
    target_position : numpy.ndarray
        Its position at the time of impact [m] (on the IFMD axis).
    theta_c : float
        Direction of the IFMD axis used [rad].
    theta_c_table : float
        Table 4's value [rad].
    arm_normal : float
        Direction of the normal to the distal arm O22 -> P at the time of impact [rad].
    surface : float
        Position ``n . X`` of the foam surface at rest [m].
    first_link : str
        Link that touches the face first.
    first_point : numpy.ndarray
        Where (segment point under the first-touching strip) [m].
    first_offset : float
        Distance from the intended point to that point [m].
    """

    target: str
    target_position: np.ndarray
    theta_c: float
    theta_c_table: float
    arm_normal: float
    surface: float
    first_link: str
    first_point: np.ndarray
    first_offset: float


@dataclass(frozen=True, eq=False)
class ImpactResult:
    """A simulated impact. Times are relative to the first contact (``t = 0``).

    Attributes
    ----------
    scenario : ImpactScenario
    placement : ImpactPlacement
    t : numpy.ndarray
        Sample times [s] (fine during the contact).
    sensor_force : numpy.ndarray
        Spring force ``kh xi`` read by the sensor [N] (unfiltered).
    contact_force : numpy.ndarray
        Foam force on the impactor along the axis [N].
    t_filtered, sensor_filtered : numpy.ndarray
        The sensor signal at 7 kHz after the 1 kHz Butterworth filter.
    peak_force : float
        Maximum of the filtered sensor signal [N] (the paper's impact force).
    peak_force_raw, peak_contact_force : float
        Maxima of the unfiltered spring force and of the foam force [N].
    ee_velocity, contact_velocity : numpy.ndarray
        Velocities of P and of the intended point at the first contact [m/s].
    contact_position : numpy.ndarray
        Intended point at the first contact [m].
    axis_offset : float
        Its distance from the IFMD axis at the first contact [m].
    center_of_pressure : numpy.ndarray
        Force-weighted contact point at the peak of the foam force [m].
    max_depth, max_strain : float
        Largest foam compression [m] and ``max_depth / lf``.
    contact_duration : float
        Length of the first contact [s].
    detection_time : float or None
        When the controller switched to gravity compensation [s].
    energy : dict
        ``E0, E1`` (mechanical energy at the start and end of the impact run),
        ``motor_work``, ``dissipated`` [J].
    qg, t_qg : numpy.ndarray
        Generalised coordinates along the run and their times.
    snapshot_qg : numpy.ndarray
        ``qg`` 100 ms after the first contact (Fig. 13).
    snapshot_xi : float
        Impactor displacement at that time [m].
    face : Face
        The IFMD face as placed (at rest).
    contact_qg, contact_dqg : numpy.ndarray
        ``qg`` and its rates at the first contact.
    speed_passes : int
        Free runs used to reach the speed.
    accel : float
        Peak acceleration of the approach ramp used [m/s^2].
    command_speed : float
        Cruise speed of the reference [m/s].
    saturated_before_contact : bool
        Whether the motor torques saturated before the contact (False: approaches
        that saturate are replaced by a gentler ramp, see ``accel``).
    wall_time, simulated_time : float
        [s]; their ratio is the real-time factor.
    backend : str
    """

    scenario: ImpactScenario
    placement: ImpactPlacement
    t: np.ndarray
    sensor_force: np.ndarray
    contact_force: np.ndarray
    t_filtered: np.ndarray
    sensor_filtered: np.ndarray
    peak_force: float
    peak_force_raw: float
    peak_contact_force: float
    ee_velocity: np.ndarray
    contact_velocity: np.ndarray
    contact_position: np.ndarray
    axis_offset: float
    center_of_pressure: np.ndarray
    max_depth: float
    max_strain: float
    contact_duration: float
    detection_time: float | None
    energy: dict
    qg: np.ndarray
    t_qg: np.ndarray
    snapshot_qg: np.ndarray
    snapshot_xi: float
    face: Face
    contact_qg: np.ndarray
    contact_dqg: np.ndarray
    speed_passes: int
    accel: float
    command_speed: float
    saturated_before_contact: bool
    wall_time: float
    simulated_time: float
    backend: str

    @property
    def ee_speed(self) -> float:
        return float(np.linalg.norm(self.ee_velocity))

    @property
    def contact_speed(self) -> float:
        """``|vi(tc)|``, speed of the intended contact point [m/s] (Sec. 5.3.3)."""
        return float(np.linalg.norm(self.contact_velocity))

    @property
    def theta_i(self) -> float:
        """Direction of the contact-point velocity [rad] (Table 4's theta_i, dynamic)."""
        return math.atan2(self.contact_velocity[1], self.contact_velocity[0])

    @property
    def real_time_factor(self) -> float:
        """Wall time per simulated second."""
        return self.wall_time / self.simulated_time

    def summary(self, profile: bool = True) -> dict:
        """JSON-friendly summary (the CLI's output; the campaign's files)."""
        s = self.scenario
        pl = self.placement
        out = {
            "scenario": asdict(s) | {"key": s.key},
            "robot": s.robot,
            "config": s.configuration().name,
            "body": s.body,
            "speed_setpoint_m_s": s.speed,
            "peak_force_N": self.peak_force,
            "peak_force_raw_N": self.peak_force_raw,
            "peak_contact_force_N": self.peak_contact_force,
            "contact_point": pl.target,
            "contact_position_m": self.contact_position.tolist(),
            "axis_offset_m": self.axis_offset,
            "first_touch_link": pl.first_link,
            "first_touch_point_m": pl.first_point.tolist(),
            "first_touch_offset_m": pl.first_offset,
            "center_of_pressure_m": self.center_of_pressure.tolist(),
            "ee_speed_m_s": self.ee_speed,
            "ee_velocity_m_s": self.ee_velocity.tolist(),
            "contact_point_speed_m_s": self.contact_speed,
            "contact_point_velocity_m_s": self.contact_velocity.tolist(),
            "theta_i_deg": math.degrees(self.theta_i),
            "theta_c_deg": math.degrees(pl.theta_c),
            "theta_c_table_deg": math.degrees(pl.theta_c_table),
            "arm_normal_deg": math.degrees(pl.arm_normal),
            "max_depth_m": self.max_depth,
            "max_strain": self.max_strain,
            "contact_duration_s": self.contact_duration,
            "detection_time_s": self.detection_time,
            "energy_J": self.energy,
            "speed_passes": self.speed_passes,
            "approach_accel_m_s2": self.accel,
            "command_speed_m_s": self.command_speed,
            "saturated_before_contact": self.saturated_before_contact,
            "contact_qg": self.contact_qg.tolist(),
            "snapshot_qg_100ms": self.snapshot_qg.tolist(),
            "snapshot_xi_100ms_m": self.snapshot_xi,
            "ifmd": {
                "center_m": self.face.center.tolist(),
                "theta_c_deg": math.degrees(pl.theta_c),
                "face_width_m": float(self.face.strip_width * self.face.y.size),
                "surface_m": self.face.surface,
                "impactor_mass_kg": s.ifmd().impactor_mass,
                "spring_N_per_m": s.ifmd().spring_stiffness,
                "foam_shore_a": s.ifmd().foam.shore_a,
                "foam_thickness_m": s.ifmd().foam.thickness,
                "foam_young_modulus_Pa": s.ifmd().foam.young_modulus,
                "restitution": s.ifmd().restitution,
            },
            "wall_time_s": self.wall_time,
            "simulated_time_s": self.simulated_time,
            "real_time_factor": self.real_time_factor,
            "backend": self.backend,
        }
        if profile:
            keep = self.t_filtered <= 0.1
            out["profile"] = {
                "t_s": np.round(self.t_filtered[keep], 6).tolist(),
                "force_N": np.round(self.sensor_filtered[keep], 3).tolist(),
            }
        return out


def _hermite(t0, y0, f0, t1, y1, f1, t):
    """Cubic Hermite interpolation of positions with their rates."""
    h = t1 - t0
    r = (t - t0) / h
    h00, h10 = 2 * r**3 - 3 * r**2 + 1, r**3 - 2 * r**2 + r
    h01, h11 = -2 * r**3 + 3 * r**2, r**3 - r**2
    return h00 * y0 + h10 * h * f0 + h01 * y1 + h11 * h * f1


def _check_contact_configuration(robot: Robot, config: ImpactConfiguration) -> None:
    p = np.asarray(config.p)
    where = f"{robot.name}: the contact configuration of {config.name}, p(tc) = {p.tolist()} m,"
    try:
        eq = inverse_geometrico_static(robot, p)
    except (NoEquilibriumError, ConvergenceError) as exc:
        raise WorkspaceError(f"{where} is outside the workspace: {exc}") from exc
    if not eq.stable:
        raise WorkspaceError(f"{where} is an unstable equilibrium (outside the workspace)")
    limit = robot.params.motor_torque_limit
    if np.max(np.abs(eq.motor_torques)) > limit:
        raise WorkspaceError(
            f"{where} is outside the torque-limited workspace: static motor torques "
            f"{np.round(eq.motor_torques, 2).tolist()} N m exceed {limit} N m"
        )


class _Setup:
    """Approach, free runs and placement of one scenario (steps 1-3)."""

    def __init__(self, scenario: ImpactScenario) -> None:
        s = scenario
        self.s = s
        self.robot = load(s.robot)
        self.config = s.configuration()
        self.ifmd = s.ifmd()
        self.plant = _Plant(self.robot)
        self.target = contact_point(self.robot, self.config)
        self.e = np.array([math.cos(self.config.theta_e), math.sin(self.config.theta_e)])
        self.pc = np.asarray(self.config.p, dtype=float)
        _check_contact_configuration(self.robot, self.config)

    def reference(self, speed: float, accel: float) -> tuple[MotorReference, float]:
        traj, t_ref = approach_trajectory(self.config, speed, accel)
        try:
            ref = motor_reference(self.robot, traj, dt=2e-3)
        except WorkspaceError as exc:
            raise WorkspaceError(
                f"{self.robot.name} {self.config.name} at {speed:.3g} m/s: the approach to "
                f"p(tc) = {self.pc.tolist()} m along theta_e = "
                f"{math.degrees(self.config.theta_e):.1f} deg leaves the workspace: {exc}"
            ) from exc
        return ref, t_ref

    def controller(self, ref: MotorReference) -> ComputedTorqueController:
        det = TrackingErrorDetector(threshold=self.s.detector_threshold)
        return ComputedTorqueController(self.robot, ref, impact_detector=det)

    def initial_state(self, ref: MotorReference) -> np.ndarray:
        qa, qd = ref.qa[0], ref.qd[0]
        qg = np.array([qa[0], qa[1], qd[0], qd[2]]) if self.robot.underactuated else qa.copy()
        y = np.zeros(2 * self.plant.ng + 4)
        y[: self.plant.ng] = qg
        return y

    def free_run(self, speed: float, accel: float):
        """Free run to the crossing of p(tc).

        Returns ``(ref, state, time, P', problem)``; ``problem`` is None or says why
        the run is not usable (torque saturation, impact detector tripped, p(tc) not
        reached).
        """
        ref, t_ref = self.reference(speed, accel)
        ctl = self.controller(ref)
        plant = self.plant
        y0 = self.initial_state(ref)
        ng = plant.ng

        def progress(y):
            _, _, q, _ = plant.reduced(y[:ng], y[ng : 2 * ng])
            return float((plant.geometry.points(q)[1][-1] - self.pc) @ self.e)  # tip of leg 2

        log, _, _ = _closed_loop(
            plant, ctl, y0, -self.s.t_before, t_ref + 0.01, self.s.dt_free, self.s.dt_free
        )
        ts = np.array(log.t)
        ys = np.array(log.y)
        prog = np.array([progress(y) for y in ys])
        k = int(np.argmax(prog >= 0.0))
        limit = self.robot.params.motor_torque_limit - 1e-9
        taus = np.abs(np.array(log.tau))
        if prog[k] < 0 or k == 0:
            why = "P does not reach p(tc)"
            if ctl.impact_time is not None:
                why += f" (impact detector tripped at t = {ctl.impact_time:.3f} s)"
            if np.any(taus >= limit):
                why += " (motor torques saturated)"
            return ref, None, None, None, why
        # cubic Hermite in time between the bracketing samples, bisection on progress
        a, b = ts[k - 1], ts[k]
        ya, yb = ys[k - 1], ys[k]
        fa, fb = plant.rhs(ya, log.tau[k], None, None), plant.rhs(yb, log.tau[k], None, None)
        lo, hi = a, b
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if progress(_hermite(a, ya, fa, b, yb, fb, mid)) >= 0.0:
                hi = mid
            else:
                lo = mid
        yc = _hermite(a, ya, fa, b, yb, fb, hi)
        _, v = plant.point_velocity("P", yc)
        problem = None
        if np.any(taus[ts <= hi] >= limit):
            problem = "motor torques saturated before p(tc)"
        elif ctl.impact_time is not None and ctl.impact_time <= hi:
            problem = f"impact detector tripped at t = {ctl.impact_time:.3f} s before p(tc)"
        return ref, yc, hi, v, problem

    def placement(self, yc: np.ndarray) -> tuple[Face, ImpactPlacement]:
        plant, ng = self.plant, self.plant.ng
        _, _, q, S = plant.reduced(yc[:ng], yc[ng : 2 * ng])
        x_t = self.robot.point(self.target, q)
        normal = distal_arm_normal(self.robot, q, leg=2)
        arm_normal = math.atan2(normal[1], normal[0])
        if self.s.theta_c is not None:
            theta_c = float(self.s.theta_c)
        elif self.s.orientation == "normal":
            theta_c = arm_normal
        else:
            theta_c = self.config.theta_c
        face = Face.through(x_t, theta_c, self.ifmd.face_width, self.ifmd.n_strips)
        seg = plant.segments(q, S, yc[ng : 2 * ng])
        H, s, _, _ = _silhouette(seg, face)
        j = np.argmax(H, axis=0)
        k = int(np.argmax(H[j, np.arange(H.shape[1])]))
        jj = int(j[k])
        top = float(H[jj, k])
        if not math.isfinite(top):
            raise ImpactSetupError(
                f"{self.robot.name} {self.config.name}: no part of the robot lies in front "
                f"of the IFMD face centred on {self.target} at {np.round(x_t, 4).tolist()} m"
            )
        first = seg.a[jj] + s[jj, k] * (seg.b[jj] - seg.a[jj])
        offset = float(np.linalg.norm(first - x_t))
        link = seg.names[jj]
        pl = ImpactPlacement(
            self.target, x_t, theta_c, self.config.theta_c, arm_normal, top, link, first, offset
        )
        allowed = allowed_links(self.robot, self.target)
        if link not in allowed:
            raise ImpactSetupError(
                f"{self.robot.name} {self.config.name}: with the IFMD axis at "
                f"{math.degrees(theta_c):.1f} deg through {self.target} "
                f"({x_t[0]:.4f}, {x_t[1]:.4f}) m, the foam would first touch {link} at "
                f"({first[0]:.4f}, {first[1]:.4f}) m, {1e3 * offset:.1f} mm from "
                f"{self.target}, not the intended {' or '.join(allowed)}"
            )
        return face.moved_to(top), pl


def simulate_impact(scenario: ImpactScenario) -> ImpactResult:
    """Simulate one impact scenario (module docstring, steps 1-5).

    Raises
    ------
    WorkspaceError
        ``p(tc)`` or the approach path is outside the torque-limited workspace.
    ImpactSetupError
        The contact would not happen at the intended point (the message says where)
        or not at the intended speed.
    """
    wall = time.perf_counter()
    st = _Setup(scenario)
    s, plant, ng, ifmd = scenario, st.plant, st.plant.ng, st.ifmd
    # -- 1-2: approach and free runs, correcting the commanded speed
    # the ramp's acceleration is halved while the free run saturates the motors
    passes = 0
    for factor in _ACCEL_FACTORS:
        accel = s.accel * factor
        command = s.speed
        for _ in range(_MAX_SPEED_PASSES):
            passes += 1
            try:
                ref, yc, tc, v_p, problem = st.free_run(command, accel)
            except WorkspaceError as exc:
                if factor == 1.0:
                    raise
                problem = f"{problem}; a gentler ramp starts outside the workspace ({exc})"
                break
            if problem is not None:
                break
            ratio = float(np.linalg.norm(v_p)) / s.speed
            if abs(ratio - 1.0) <= _SPEED_TARGET:
                break
            command /= ratio
        if problem is None:
            break
    if problem is not None:
        raise ImpactSetupError(
            f"{st.robot.name} {st.config.name} at {s.speed:g} m/s: no usable approach down "
            f"to a ramp acceleration of {accel:g} m/s^2: {problem}"
        )
    saturated = False
    # -- 3: placement
    face, pl = st.placement(yc)
    # -- 4: impact run
    ctl = st.controller(ref)
    y0 = st.initial_state(ref)
    t_start = -s.t_before
    E0 = plant.energy(y0, ifmd, face)
    log, y_end, t_end = _closed_loop(
        plant,
        ctl,
        y0,
        t_start,
        tc + 0.05 + s.t_after,
        s.dt_free,
        s.dt_contact,
        face,
        ifmd,
        s.t_after,
    )
    if log.first is None:
        raise ImpactSetupError(
            f"{st.robot.name} {st.config.name}: no contact with the IFMD (placed at "
            f"{pl.target} {np.round(pl.target_position, 4).tolist()} m) within "
            f"{tc + 0.05:.3f} s"
        )
    t1, y1 = log.first
    x1, v1 = plant.point_velocity(pl.target, y1)
    _, vp1 = plant.point_velocity("P", y1)
    axis_offset = abs(float(face.t @ (x1 - face.center)))
    speed_err = float(np.linalg.norm(vp1)) / s.speed - 1.0
    if axis_offset > POINT_TOLERANCE:
        raise ImpactSetupError(
            f"{st.robot.name} {st.config.name}: the first contact happens with {pl.target} "
            f"{1e3 * axis_offset:.2f} mm from the IFMD axis (at {np.round(x1, 4).tolist()} m), "
            f"more than {1e3 * POINT_TOLERANCE:.1f} mm"
        )
    if abs(speed_err) > SPEED_TOLERANCE:
        raise ImpactSetupError(
            f"{st.robot.name} {st.config.name}: |p'| = {np.linalg.norm(vp1):.4f} m/s at the "
            f"first contact, {100 * speed_err:+.1f} % from ve = {s.speed} m/s "
            f"(after {passes} free runs)"
        )
    # -- 5: signals
    ts = np.array(log.t)
    ys = np.array(log.y)
    contact = np.array(log.force)
    depth = np.array(log.depth)
    sensor = ifmd.spring_stiffness * ys[:, 2 * ng]
    window = ts >= t1 - 5e-3
    kpk = int(np.argmax(contact))
    cs_pk = plant.contact(ys[kpk], face, ifmd, details=True)
    k0 = int(np.searchsorted(ts, t1))
    off = np.nonzero(contact[k0:] <= 0.0)[0]
    duration = float(ts[k0 + off[0]] - t1) if off.size else float(ts[-1] - t1)
    tf, ff = sensor_signal(ts[window] - t1, sensor[window])
    qg = ys[:, :ng]
    snap_k = int(np.argmin(np.abs(ts - (t1 + 0.1))))
    E1 = plant.energy(y_end, ifmd, face)
    energy = {
        "E0": E0,
        "E1": E1,
        "motor_work": float(y_end[2 * ng + 3]),
        "dissipated": float(y_end[2 * ng + 2]),
    }
    return ImpactResult(
        scenario=s,
        placement=pl,
        t=ts - t1,
        sensor_force=sensor,
        contact_force=contact,
        t_filtered=tf,
        sensor_filtered=ff,
        peak_force=float(ff.max()),
        peak_force_raw=float(sensor.max()),
        peak_contact_force=float(contact.max()),
        ee_velocity=vp1,
        contact_velocity=v1,
        contact_position=x1,
        axis_offset=axis_offset,
        center_of_pressure=cs_pk.center if cs_pk.center is not None else x1,
        max_depth=float(depth.max()),
        max_strain=float(depth.max()) / ifmd.foam.thickness,
        contact_duration=duration,
        detection_time=None if ctl.impact_time is None else float(ctl.impact_time - t1),
        energy=energy,
        qg=qg,
        t_qg=ts - t1,
        snapshot_qg=qg[snap_k],
        snapshot_xi=float(ys[snap_k, 2 * ng]),
        face=face,
        contact_qg=y1[:ng],
        contact_dqg=y1[ng : 2 * ng],
        speed_passes=passes,
        accel=accel,
        command_speed=command,
        saturated_before_contact=saturated,
        wall_time=time.perf_counter() - wall,
        simulated_time=float(t_end - t_start),
        backend=plant.backend,
    )
