"""One impact scenario (Sec. 5.2-5.3): setup, placement of the IFMD, impact run, result.

One **impact scenario** (Sec. 5.2.2) is a robot (R-Min, R-Min+, five-bar, or any
design), an impact configuration of Table 4 (Co, Cp, So, Sp), a body part (IFMD
setting of Table 3) and an end-effector speed at the time of impact ``ve(tc)``.
:func:`simulate_impact` runs it:

1. **Approach** (:mod:`rmin_pin.impact.approach`): straight line along ``theta_e``,
   free runs of the closed loop correcting the commanded speed until
   ``|p'(tc)| = ve`` within 0.5 %.
2. **Placement**: the IFMD axis, along ``theta_c`` (Table 4, default) or normal to
   the distal arm at that instant (``orientation="normal"``), passes through the
   intended point (O23 for R-Min and ``link_22@0.2`` for the five-bar in Co/So, P in
   Cp/Sp); the foam surface is moved along the axis until it touches the robot's
   capsules at that instant. If the robot would first touch the face elsewhere than
   on the links around the intended point, :class:`ImpactSetupError` says where.
3. **Impact run** (:func:`rmin_pin.impact.loop.closed_loop`): the same closed loop
   with the foam contact (:mod:`rmin_pin.impact.contact`) and the impactor on its
   spring, restarted from the approach's last checkpoint before the foam; fixed-step
   RK4 (``dt_free`` far from the foam, ``dt_contact`` near it). An impact detector
   (the tracking-error detector of :mod:`rmin_pin.control.computed_torque`) switches
   the controller to gravity compensation (Sec. 5.1.1).
4. **Checks**: at the first contact the intended point is on the IFMD axis within
   1 mm and ``|p'|`` equals ``ve`` within 2 % (else :class:`ImpactSetupError`).
5. **Signals**: the sensor force (spring ``kh xi``, filtered as in the paper), the
   contacts of every link with the foam (the impact and any secondary contact), the
   closure forces and drift of the plant.

The plant is the opened tree under its closures (:class:`rmin_pin.impact.plants.TreePlant`)
by default: it has no chart singularity. ``plant="reduced"`` and
``contact="reference"`` select the former implementation (the benchmark's baseline).
:func:`simulate_impacts` runs several body parts of one approach, the approach once.
"""

from __future__ import annotations

import copy
import json
import math
import time
from dataclasses import asdict, dataclass, fields, replace
from typing import Literal

import numpy as np

from rmin_pin.core.loading import as_robot
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.reduced import generalized_coordinate_names
from rmin_pin.errors import ConvergenceError, ImpactSetupError, NoEquilibriumError, WorkspaceError
from rmin_pin.impact.approach import Approach, ApproachSettings, calibrate_approach
from rmin_pin.impact.capsules import LinkGeometry
from rmin_pin.impact.contact import CONTACT_MODELS, contact_model
from rmin_pin.impact.foam import Face, silhouette
from rmin_pin.impact.ifmd import IFMD, ifmd_setting, sensor_signal
from rmin_pin.impact.loop import RunLog, closed_loop, restart_index
from rmin_pin.impact.plants import PLANTS, impact_plant
from rmin_pin.impact.result import ImpactResult, SecondaryContact
from rmin_pin.robots.configurations import ImpactConfiguration, contact_point, distal_arm_normal
from rmin_pin.robots.configurations import impact_configuration as _impact_configuration
from rmin_pin.robots.parameters import RobotParameters
from rmin_pin.robots.registry import ROBOT_NAMES, design_of, robot_parameters
from rmin_pin.statics.equilibrium import inverse_geometrico_static

__all__ = [
    "ImpactScenario",
    "ImpactPlacement",
    "ImpactSetup",
    "simulate_impact",
    "simulate_impacts",
    "allowed_links",
    "POINT_TOLERANCE",
    "SPEED_TOLERANCE",
]

POINT_TOLERANCE = 1e-3  # [m], intended point on the IFMD axis at first contact
SPEED_TOLERANCE = 0.02  # relative, |p'| vs ve at first contact

Orientation = Literal["table", "normal"]


def _builtin(name: str) -> RobotParameters | None:
    return robot_parameters(name) if name in ROBOT_NAMES else None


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


# ---------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class ImpactScenario:
    """One impact scenario of Sec. 5.2.2 and the numerical settings of its simulation.

    Attributes
    ----------
    robot : str, RobotParameters or Robot
        ``"rmin"``, ``"rmin_plus"``, ``"fivebar"``, a design
        (:class:`rmin_pin.robots.parameters.RobotParameters`) or a built robot. A
        campaign sends the design to its worker processes (:meth:`portable`).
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
        RK4 steps away from and near the foam [s] (defaults: one step per
        controller period, two per period near the foam; see ``docs/impact.md``).
    t_before, t_after : float
        Rest before the move; simulated time after the first contact [s].
    theta_c : float or None
        Override of the IFMD axis direction [rad] (for tests of bad input).
    plant : {"tree", "reduced"}
        The opened tree under its closures (default) or the chart ``qg`` of Eq. (19)
        (the former plant; :mod:`rmin_pin.impact.plants`).
    contact : {"fast", "reference"}
        Contact evaluation (:mod:`rmin_pin.impact.contact`).
    self_collision : bool
        Check the links for self-collision at each controller tick of the impact
        run (:mod:`rmin_pin.impact.loop`); False lets the links pass through each
        other (to study the plant beyond that point).
    """

    robot: str | RobotParameters | Robot = "rmin"
    config: str | ImpactConfiguration = "Co"
    body: str = "head"
    speed: float = 1.0  # [m/s]
    orientation: str = "table"
    ifmd_overrides: tuple = ()
    accel: float = 25.0  # [m/s^2]
    detector_threshold: float = math.radians(0.5)  # [rad]
    dt_free: float = 1e-3  # [s]
    dt_contact: float = 5e-4  # [s]
    t_before: float = 0.2  # [s]
    t_after: float = 0.15  # [s]
    theta_c: float | None = None
    plant: str = "tree"
    contact: str = "fast"
    self_collision: bool = True

    def __post_init__(self) -> None:
        if self.orientation not in ("table", "normal"):
            raise ValueError(f"orientation must be 'table' or 'normal', got {self.orientation!r}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"speed must be finite and > 0 m/s, got {self.speed}")
        for name in ("dt_free", "dt_contact", "t_after", "detector_threshold"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")
        if self.plant not in PLANTS:
            raise ValueError(f"plant must be one of {PLANTS}, got {self.plant!r}")
        if self.contact not in CONTACT_MODELS:
            raise ValueError(f"contact must be one of {CONTACT_MODELS}, got {self.contact!r}")
        if not isinstance(self.robot, str | RobotParameters | Robot):
            raise TypeError(f"robot must be a name, a design or a Robot, got {self.robot!r}")
        self.configuration()
        ifmd_setting(self.body)

    @property
    def robot_name(self) -> str:
        """Name of the robot (of the design)."""
        if isinstance(self.robot, str):
            return self.robot
        return self.robot.params.name if isinstance(self.robot, Robot) else self.robot.name

    @property
    def design_hash(self) -> str:
        """Hash of the scenario's design (:attr:`rmin_pin.Design.design_hash`)."""
        if isinstance(self.robot, Robot):
            return self.robot.design_hash
        return design_of(self.robot).design_hash

    def portable(self) -> ImpactScenario:
        """The same scenario with the robot as a design (it pickles; a Robot does not)."""
        if isinstance(self.robot, Robot):
            return replace(self, robot=self.robot.params)
        return self

    def approach_settings(self) -> ApproachSettings:
        """What the approach depends on (shared by the body parts)."""
        return ApproachSettings(
            self.speed, self.accel, self.detector_threshold, self.dt_free, self.t_before
        )

    def approach_key(self) -> tuple:
        """Scenarios with equal keys share their approach (:func:`simulate_impacts`)."""
        robot = self.robot if isinstance(self.robot, str) else self.portable().robot
        return (robot, self.configuration(), self.plant, self.approach_settings())

    def as_dict(self) -> dict:
        """JSON-friendly settings (the robot by name, a non-built-in design in full)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["robot"] = self.robot_name
        design = self.portable().robot
        if not isinstance(design, str) and design != _builtin(design.name):
            out["design"] = json.loads(json.dumps(asdict(design), default=str))
        if isinstance(self.config, ImpactConfiguration):
            out["config"] = asdict(self.config)
        out["ifmd_overrides"] = [list(kv) for kv in self.ifmd_overrides]
        out["key"] = self.key
        return out

    def configuration(self) -> ImpactConfiguration:
        """The impact configuration (Table 4 row or the one given)."""
        if isinstance(self.config, ImpactConfiguration):
            return self.config
        return _impact_configuration(self.config)

    @property
    def key(self) -> str:
        """File-name key, e.g. ``"rmin_Co_head_1.00"``."""
        extra = "" if self.orientation == "table" else "_normal"
        return (
            f"{self.robot_name}_{self.configuration().name}_{self.body}_{self.speed:.2f}{extra}"
        )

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


class ImpactSetup:
    """Robot, plant, geometry and the intended point of one scenario's approach."""

    def __init__(self, scenario: ImpactScenario, robot: Robot | None = None) -> None:
        self.s = scenario
        self.robot = robot if robot is not None else as_robot(scenario.robot)
        self.config = scenario.configuration()
        self.plant = impact_plant(scenario.plant, self.robot)
        self.geometry = LinkGeometry(self.robot)
        self.target = contact_point(self.robot, self.config)
        _check_contact_configuration(self.robot, self.config)

    def approach(self) -> Approach:
        return calibrate_approach(
            self.plant, self.geometry, self.config, self.s.approach_settings()
        )

    def placement(self, s: ImpactScenario, yc: np.ndarray) -> tuple[Face, ImpactPlacement]:
        """Face through the intended point, touching the robot at the state ``yc``."""
        ifmd = s.ifmd()
        q, dq = self.plant.tree_state(yc)
        x_t = self.robot.point(self.target, q)
        normal = distal_arm_normal(self.robot, q, leg=2)
        arm_normal = math.atan2(normal[1], normal[0])
        if s.theta_c is not None:
            theta_c = float(s.theta_c)
        elif s.orientation == "normal":
            theta_c = arm_normal
        else:
            theta_c = self.config.theta_c
        face = Face.through(x_t, theta_c, ifmd.face_width, ifmd.n_strips)
        seg, _ = self.geometry.segments(q, np.eye(self.robot.nq), dq)
        H, sp, _, _ = silhouette(seg, face)
        j = np.argmax(H, axis=0)
        k = int(np.argmax(H[j, np.arange(H.shape[1])]))
        jj = int(j[k])
        top = float(H[jj, k])
        name = f"{self.robot.name} {self.config.name}"
        if not math.isfinite(top):
            raise ImpactSetupError(
                f"{name}: no part of the robot lies in front "
                f"of the IFMD face centred on {self.target} at {np.round(x_t, 4).tolist()} m"
            )
        first = seg.a[jj] + sp[jj, k] * (seg.b[jj] - seg.a[jj])
        offset = float(np.linalg.norm(first - x_t))
        link = seg.names[jj]
        pl = ImpactPlacement(
            self.target, x_t, theta_c, self.config.theta_c, arm_normal, top, link, first, offset
        )
        allowed = allowed_links(self.robot, self.target)
        if link not in allowed:
            raise ImpactSetupError(
                f"{name}: with the IFMD axis at "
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
    MotorSaturationError
        The motors saturate before the impact for every approach ramp tried.
    ImpactSetupError
        The contact would not happen at the intended point (the message says where)
        or not at the intended speed.
    LinkCollisionError
        Two links of the robot collide during the run (when, which).
    """
    wall = time.perf_counter()
    setup = ImpactSetup(scenario)
    return impact_run(setup, setup.approach(), scenario, wall)


def simulate_impacts(scenarios, errors: bool = False) -> list:
    """Simulate scenarios, sharing the approach of those with equal ``approach_key``.

    With ``errors=True`` an :class:`rmin_pin.errors.RMinError` is returned in place of
    the result of its scenario instead of being raised.
    """
    from rmin_pin.errors import RMinError

    out: list = [None] * len(scenarios)
    groups: dict = {}
    for i, s in enumerate(scenarios):
        groups.setdefault(s.approach_key(), []).append(i)
    for idx in groups.values():
        wall = time.perf_counter()
        try:
            setup = ImpactSetup(scenarios[idx[0]])
            approach = setup.approach()
        except RMinError as exc:
            if not errors:
                raise
            for i in idx:
                out[i] = exc
            continue
        for i in idx:
            try:
                out[i] = impact_run(setup, approach, scenarios[i], wall)
            except RMinError as exc:
                if not errors:
                    raise
                out[i] = exc
            wall = time.perf_counter()
    return out


def impact_run(setup: ImpactSetup, approach: Approach, s: ImpactScenario, wall: float):
    """Steps 2-5 for scenario ``s`` on a calibrated approach of ``setup``."""
    plant, ifmd, run = setup.plant, s.ifmd(), approach.run
    name = f"{setup.robot.name} {setup.config.name}"
    face, pl = setup.placement(s, run.state)
    contact = contact_model(s.contact, setup.geometry, face, ifmd)
    k = restart_index(plant, run.log, contact, setup.geometry)
    cp = run.log.checkpoints[k]
    ctl = copy.copy(cp.controller)  # the checkpoint stays reusable (other body parts)
    E0 = plant.energy(cp.y, contact)
    log, y_end, t_end = closed_loop(
        plant, ctl, cp.y, cp.t, run.time + 0.05 + s.t_after, s.dt_free, s.dt_contact,
        contact, s.t_after, geometry=setup.geometry if s.self_collision else None,
        near_geometry=setup.geometry,
    )  # fmt: skip
    if log.first is None:
        raise ImpactSetupError(
            f"{name}: no contact with the IFMD (placed at "
            f"{pl.target} {np.round(pl.target_position, 4).tolist()} m) within "
            f"{run.time + 0.05:.3f} s"
        )
    t1, y1 = log.first
    x1, v1 = plant.point_velocity(pl.target, y1)
    _, vp1 = plant.point_velocity("P", y1)
    axis_offset = abs(float(face.t @ (x1 - face.center)))
    speed_err = float(np.linalg.norm(vp1)) / s.speed - 1.0
    if axis_offset > POINT_TOLERANCE:
        raise ImpactSetupError(
            f"{name}: the first contact happens with {pl.target} "
            f"{1e3 * axis_offset:.2f} mm from the IFMD axis (at {np.round(x1, 4).tolist()} m), "
            f"more than {1e3 * POINT_TOLERANCE:.1f} mm"
        )
    if abs(speed_err) > SPEED_TOLERANCE:
        raise ImpactSetupError(
            f"{name}: |p'| = {np.linalg.norm(vp1):.4f} m/s at the "
            f"first contact, {100 * speed_err:+.1f} % from ve = {s.speed} m/s "
            f"(after {approach.passes} free runs)"
        )
    n = plant.npos
    energy = {
        "E0": E0,
        "E1": plant.energy(y_end, contact),
        "motor_work": float(y_end[2 * n + 3] - cp.y[2 * n + 3]),
        "dissipated": float(y_end[2 * n + 2] - cp.y[2 * n + 2]),
    }
    return _result(setup, approach, s, ifmd, face, pl, contact, log, t_end, energy, ctl,
                   (t1, y1, x1, v1, vp1, axis_offset), wall)  # fmt: skip


def _contacts(ts, log: RunLog, t1: float) -> tuple[SecondaryContact, ...]:
    """Contact intervals of each link with the foam, in order of their start."""
    force = np.array(log.force)
    names = sorted({n for d in log.links if d for n in d})
    if not names:
        return ()
    per = np.array([[(d or {}).get(n, 0.0) for n in names] for d in log.links])
    kpk = int(np.argmax(force))
    peak = float(force[kpk])
    out = []
    for j, n in enumerate(names):
        on = per[:, j] > 0.0
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            seg = per[a:b, j]
            share = float(per[kpk, j] / peak) if a <= kpk < b and peak > 0 else 0.0
            out.append(
                SecondaryContact(
                    n, float(ts[a] - t1), float(ts[b - 1] - t1), float(seg.max()), share,
                    float(seg.max() / peak) if peak > 0 else 0.0,
                )
            )  # fmt: skip
    return tuple(sorted(out, key=lambda c: c.t_start))


def _result(setup, approach, s, ifmd: IFMD, face, pl, contact, log, t_end, energy, ctl,
            first, wall) -> ImpactResult:  # fmt: skip
    plant, run = setup.plant, approach.run
    t1, y1, x1, v1, vp1, axis_offset = first
    n = plant.npos
    ts = np.array(log.t)
    ys = np.array(log.y)
    contact_f = np.array(log.force)
    depth = np.array(log.depth)
    sensor = ifmd.spring_stiffness * ys[:, 2 * n]
    window = ts >= t1 - 5e-3
    kpk = int(np.argmax(contact_f))
    cs_pk = plant.contact(ys[kpk], contact, details=True)
    k0 = int(np.searchsorted(ts, t1))
    off = np.nonzero(contact_f[k0:] <= 0.0)[0]
    duration = float(ts[k0 + off[0]] - t1) if off.size else float(ts[-1] - t1)
    rate = ifmd.spring_stiffness * ys[window, 2 * n + 1]  # kh xi': Hermite resampling
    tf, ff = sensor_signal(ts[window] - t1, sensor[window], force_rate=rate)
    qs = np.array([plant.tree_state(y)[0] for y in ys])
    names = setup.robot.coordinate_names
    g_idx = [names.index(c) for c in generalized_coordinate_names(setup.robot)]
    qg = qs[:, g_idx]
    vi = np.array([np.linalg.norm(plant.point_velocity(pl.target, y)[1]) for y in ys])
    snap_k = int(np.argmin(np.abs(ts - (t1 + 0.1))))
    stride = max(1, ts.size // 200)
    # the contact of each fine step is in the log; off the foam (depth 0) it adds nothing
    lam = [
        plant.closure_forces(ys[i], log.tau[i], contact if depth[i] > 0.0 else None,
                             log.contacts[i])  # fmt: skip
        for i in range(0, ts.size, stride)
    ]
    drift = [plant.closure_drift(ys[i]) for i in range(0, ts.size, stride)]
    lam_max = float(max(np.max(np.abs(x)) for x in lam))
    q1, dq1 = plant.tree_state(y1)
    return ImpactResult(
        scenario=s,
        placement=pl,
        t=ts - t1,
        sensor_force=sensor,
        contact_force=contact_f,
        contact_point_speed=vi,
        t_filtered=tf,
        sensor_filtered=ff,
        peak_force=float(ff.max()),
        peak_force_raw=float(sensor.max()),
        peak_contact_force=float(contact_f.max()),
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
        snapshot_xi=float(ys[snap_k, 2 * n]),
        face=face,
        contact_qg=q1[g_idx],
        contact_dqg=dq1[g_idx],
        contact_q=q1.copy(),
        snapshot_q=qs[snap_k],
        contacts=_contacts(ts, log, t1),
        closure_force_max=lam_max,
        closure_drift_max=float(max(drift)),
        collision=None if log.collision is None else str(log.collision),
        speed_passes=approach.passes,
        accel=run.accel,
        command_speed=run.command,
        saturated_before_contact=False,
        wall_time=time.perf_counter() - wall,
        simulated_time=float(t_end + s.t_before),
        backend=f"{plant.backend}/{s.contact}",
    )
