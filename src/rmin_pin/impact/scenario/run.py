"""One impact scenario (Sec. 5.2-5.3): setup, placement of the IFMD, impact run, result.

One **impact scenario** (Sec. 5.2.2) is a robot (R-Min, R-Min+, five-bar, or any
design), an impact configuration of Table 4 (Co, Cp, So, Sp), a body part (IFMD
setting of Table 3) and an end-effector speed at the time of impact ``ve(tc)``.
:func:`simulate_impact` runs it:

1. **Approach** (:mod:`rmin_pin.impact.scenario.approach`): straight line along ``theta_e``,
   free runs of the closed loop correcting the commanded speed until
   ``|p'(tc)| = ve`` within 0.5 %.
2. **Placement**: the IFMD axis, along ``theta_c`` (Table 4, default) or normal to
   the distal arm at that instant (``orientation="normal"``), passes through the
   intended point (O23 for R-Min and ``link_22@0.2`` for the five-bar in Co/So, P in
   Cp/Sp); the foam surface is moved along the axis until it touches the robot's
   capsules at that instant. If the robot would first touch the face elsewhere than
   on the links around the intended point, :class:`ImpactSetupError` says where.
3. **Impact run** (:func:`rmin_pin.impact.scenario.loop.closed_loop`): the same closed loop
   with the foam contact (:mod:`rmin_pin.impact.contact.model`) and the impactor on its
   spring, restarted from the approach's last checkpoint before the foam; fixed-step
   RK4 (``dt_free`` far from the foam, ``dt_contact`` near it). An impact detector
   (the tracking-error detector of :mod:`rmin_pin.control.computed_torque`) switches
   the controller to gravity compensation (Sec. 5.1.1).
4. **Checks**: at the first contact the intended point is on the IFMD axis within
   1 mm and ``|p'|`` equals ``ve`` within 2 % (else :class:`ImpactSetupError`).
5. **Signals**: the sensor force (spring ``kh xi``, filtered as in the paper), the
   contacts of every link with the foam (the impact and any secondary contact), the
   closure forces and drift of the plant.

The plant is the opened tree under its closures (:class:`rmin_pin.impact.scenario.plants.TreePlant`)
by default: it has no chart singularity. ``plant="reduced"`` and
``contact="reference"`` select the former implementation (the benchmark's baseline).
:func:`simulate_impacts` runs several body parts of one approach, the approach once.
"""

from __future__ import annotations

import copy
import math
import time
from typing import Literal

import numpy as np

from rmin_pin.control.line_reference import LineStatics
from rmin_pin.core.loading import as_robot
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics.reduced import generalized_coordinate_names
from rmin_pin.errors import ConvergenceError, ImpactSetupError, NoEquilibriumError, WorkspaceError
from rmin_pin.impact.contact.capsules import LinkGeometry
from rmin_pin.impact.contact.foam import Face, silhouette
from rmin_pin.impact.contact.ifmd import IFMD, sensor_signal
from rmin_pin.impact.contact.impactor import sensor_force, sensor_force_rate
from rmin_pin.impact.contact.link_compliance import CompliantContact
from rmin_pin.impact.contact.model import contact_model
from rmin_pin.impact.scenario.approach import Approach, ApproachSettings, calibrate_approach
from rmin_pin.impact.scenario.loop import RunLog, closed_loop, restart_index
from rmin_pin.impact.scenario.plants import TorqueLag, impact_plant
from rmin_pin.impact.scenario.result import ImpactResult, SecondaryContact
from rmin_pin.impact.scenario.setting import ImpactPlacement, ImpactScenario, allowed_links
from rmin_pin.robots.configurations import ImpactConfiguration, contact_point, distal_arm_normal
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


def _check_contact_configuration(
    robot: Robot, config: ImpactConfiguration, limit: float | None = None
) -> None:
    p = np.asarray(config.p)
    where = f"{robot.name}: the contact configuration of {config.name}, p(tc) = {p.tolist()} m,"
    try:
        eq = inverse_geometrico_static(robot, p)
    except (NoEquilibriumError, ConvergenceError) as exc:
        raise WorkspaceError(f"{where} is outside the workspace: {exc}") from exc
    if not eq.stable:
        raise WorkspaceError(f"{where} is an unstable equilibrium (outside the workspace)")
    limit = robot.params.motor_torque_limit if limit is None else limit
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
        opts = scenario.robot_model
        lag = None if opts.torque_time_constant == 0.0 else TorqueLag(opts.torque_time_constant)
        self.plant = impact_plant(scenario.plant, self.robot, opts.friction(), lag)
        self.geometry = LinkGeometry(self.robot)
        self.target = contact_point(self.robot, self.config)
        _check_contact_configuration(self.robot, self.config, opts.torque_limit)

    def approach(
        self, settings: ApproachSettings | None = None, statics: LineStatics | None = None
    ) -> Approach:
        """The calibrated approach (``settings``: default the scenario's), continuing
        the quasi-static inverse ``statics`` of the approach line if given."""
        st = self.s.approach_settings() if settings is None else settings
        return calibrate_approach(self.plant, self.geometry, self.config, st, statics)

    def arm_normal(self, q: np.ndarray) -> float:
        """Direction of the normal to the distal arm of leg 2 at ``q`` [rad]."""
        normal = distal_arm_normal(self.robot, q, leg=2)
        return math.atan2(normal[1], normal[0])

    def allowed_links(self, q: np.ndarray) -> tuple[str, ...]:
        """Links on which a first touch counts as at the intended point."""
        return allowed_links(self.robot, self.target)

    def generalized_index(self) -> list[int]:
        """Tree indices of the generalised coordinates ``qg`` of the result."""
        names = self.robot.coordinate_names
        return [names.index(c) for c in generalized_coordinate_names(self.robot)]

    def placement(self, s: ImpactScenario, yc: np.ndarray) -> tuple[Face, ImpactPlacement]:
        """Face through the intended point, touching the robot at the state ``yc``."""
        ifmd = s.ifmd()
        q, dq = self.plant.tree_state(yc)
        x_t = self.robot.point(self.target, q)
        arm_normal = self.arm_normal(q)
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
        allowed = self.allowed_links(q)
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


def simulate_impacts(scenarios, errors: bool = False, approaches: dict | None = None) -> list:
    """Simulate scenarios, sharing the approach of those with equal ``approach_key``.

    Approaches of one robot, configuration, plant and robot-side options (other
    speeds, ramps or detectors) share the setup and continue the nodes of the
    approach line (:class:`rmin_pin.control.line_reference.LineStatics`): the
    references then agree with those of separate runs to the interpolation's 1e-10 rad.

    With ``errors=True`` an :class:`rmin_pin.errors.RMinError` is returned in place of
    the result of its scenario instead of being raised. ``approaches``, if given, is
    filled with ``{approach_key: (setup, approach)}`` of the groups whose approach was
    calibrated: a second computation of one of these impacts (MuJoCo's,
    :mod:`rmin_pin.explore.stop_peer`) starts from the same state without simulating it
    again.
    """
    from rmin_pin.errors import RMinError

    out: list = [None] * len(scenarios)
    groups: dict = {}
    for i, s in enumerate(scenarios):
        groups.setdefault(s.approach_key(), []).append(i)
    setups: dict = {}  # robot, configuration, plant, options -> (setup, line nodes)
    for idx in groups.values():
        wall = time.perf_counter()
        s0 = scenarios[idx[0]]
        key = s0.approach_key()[:3] + (s0.robot_model,)
        try:
            setup, statics = setups.get(key) or (ImpactSetup(s0), None)
            approach = setup.approach(s0.approach_settings(), statics)
            setups[key] = (setup, approach.run.statics)
            if approaches is not None:
                approaches[s0.approach_key()] = (setup, approach)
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
    assert run.state is not None and run.time is not None  # calibrated: it reached p(tc)
    name = f"{setup.robot.name} {setup.config.name}"
    face, pl = setup.placement(s, run.state)
    contact = contact_model(s.contact, setup.geometry, face, ifmd)
    if s.robot_model.link_modulus is not None:  # bending of the distal tubes
        opts = s.robot_model
        assert opts.link_modulus is not None
        contact = CompliantContact(contact, setup.geometry, opts.link_modulus, opts.tube_wall)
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
    sensor = sensor_force(ifmd, ys[:, 2 * n])
    window = ts >= t1 - 5e-3
    kpk = int(np.argmax(contact_f))
    cs_pk = plant.contact(ys[kpk], contact, details=True)
    k0 = int(np.searchsorted(ts, t1))
    off = np.nonzero(contact_f[k0:] <= 0.0)[0]
    duration = float(ts[k0 + off[0]] - t1) if off.size else float(ts[-1] - t1)
    rate = sensor_force_rate(ifmd, ys[window, 2 * n + 1])  # kh xi': Hermite resampling
    tf, ff = sensor_signal(ts[window] - t1, sensor[window], force_rate=rate)
    # the contact point's speed from the tree state of each step (its position is not
    # needed: plant.point_velocity's velocity without its forward kinematics)
    jacobian = plant.robot.point_jacobian
    q_list, vi_list = [], []
    for y in ys:
        q, dq = plant.tree_state(y)
        q_list.append(q)
        vi_list.append(np.linalg.norm(jacobian(pl.target, q) @ dq))
    qs, vi = np.array(q_list), np.array(vi_list)
    g_idx = setup.generalized_index()
    qg = qs[:, g_idx]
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
        simulated_time=float(t_end - run.t_start),
        backend=f"{plant.backend}/{s.contact}",
    )
