"""The numbers of docs/stop.md, "Which model is right at P" (issue 28), reproduced.

    PYTHONPATH=src python docs/figures/stop_diagnosis.py   # a few minutes

Head at Cp (and Co), 1 m/s, R-Min with a rigid stop at theta_s = none, 0, 10, 20, 30 deg:
the contact state, the controller variants, the approach's passes, the time step, the
stop's dynamic stiffness, the face width, a head-on approach, and the frozen-contact
decomposition (the robot frozen in its contact configuration as a point of the 2 x 2
contact-space inverse inertia at the centre of pressure, the package's foam on the
real capsules).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pinocchio as pin

import rmin_pin.robots.parameters as parameters
from rmin_pin.explore.stop_peer import two_mass_force
from rmin_pin.explore.stop_study import stop_design
from rmin_pin.impact.contact.foam import Segments, foam_contact
from rmin_pin.impact.contact.ifmd import sensor_signal
from rmin_pin.impact.contact.impactor import sensor_force
from rmin_pin.impact.contact.model import contact_model
from rmin_pin.impact.scenario.loop import closed_loop, restart_index
from rmin_pin.impact.scenario import approach as approach_module
from rmin_pin.impact.scenario import run as sc
from rmin_pin.impact.scenario.setting import ImpactScenario
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS

ANGLES = (None, 0.0, 10.0, 20.0, 30.0)


def run(angle, config="Cp", **kw):
    s = ImpactScenario(robot=stop_design("rmin", angle), config=config, body="head", **kw)
    setup = sc.ImpactSetup(s)
    approach = setup.approach()
    captured = {}
    original = sc.closed_loop

    def capture(*args, **kwargs):
        out = original(*args, **kwargs)
        captured["log"], captured["ctl"] = out[0], args[1]
        return out

    sc.closed_loop = capture
    try:
        res = sc.impact_run(setup, approach, s, 0.0)
    finally:
        sc.closed_loop = original
    return s, setup, approach, res, captured["log"]


def rerun(s, setup, approach, switch_at_contact=False, never_switch=False, dt_contact=None):
    """The impact run again from its checkpoint with a changed controller or step."""
    plant, free = setup.plant, approach.run
    face, _ = setup.placement(s, free.state)
    contact = contact_model(s.contact, setup.geometry, face, s.ifmd())
    cp = free.log.checkpoints[restart_index(plant, free.log, contact, setup.geometry)]
    ctl = copy.copy(cp.controller)
    if never_switch:
        ctl.impact_detector = None
    if switch_at_contact:
        ctl.trigger_gravity_compensation(cp.t)
    log, _, _ = closed_loop(plant, ctl, cp.y, cp.t, free.time + 0.05 + s.t_after, s.dt_free,
                            dt_contact or s.dt_contact, contact, s.t_after,
                            near_geometry=setup.geometry)  # fmt: skip
    ys = np.array(log.y)
    return float(sensor_force(s.ifmd(), ys[:, 2 * plant.npos]).max())


def constrained_inverse_mass(robot, q):
    M = pin.crba(robot.model, robot.model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    A = robot.closure_jacobian(q)
    A = A[np.linalg.norm(A, axis=1) > 1e-12]
    Mi = np.linalg.inv(M)
    return Mi - Mi @ A.T @ np.linalg.pinv(A @ Mi @ A.T) @ A @ Mi


def frozen(s, setup, res, log, full=True, dt=2e-5, duration=0.05, slide=True):
    """Peak of the frozen-contact model (module notes); ``full=False``: normal speed
    only and an isotropic mass (the apparent mass along the axis); ``slide=False``: the
    body moves along the axis only (a contact that sticks instead of sliding)."""
    robot = setup.robot
    n = robot.nq
    q, dq = log.first[1][:n], log.first[1][n : 2 * n]
    face, ifmd = res.face, s.ifmd()
    P, O23 = robot.point("P", q), robot.point("O23", q)
    length = float(np.linalg.norm(P - O23))
    along = length - float(np.linalg.norm(res.center_of_pressure - P))
    J = robot.point_jacobian(f"link_23@{along}", q)
    W = J @ constrained_inverse_mass(robot, q) @ J.T
    V = J @ dq
    if not full:
        W = np.eye(2) * float(face.n @ W @ face.n)
        V = face.n * float(face.n @ V)
    if not slide:
        W = np.outer(face.n, face.n) * float(face.n @ W @ face.n)
        V = face.n * float(face.n @ V)
    seg0 = setup.geometry.segments(q, np.eye(n), dq)[0]
    keep = [k for k, name in enumerate(seg0.names) if name[-1] in "23"]
    a0, b0, radius = seg0.a[keep], seg0.b[keep], seg0.radius[keep]
    names = tuple(seg0.names[k] for k in keep)
    eye = np.broadcast_to(np.eye(2), (len(keep), 2, 2)).copy()

    def rhs(y):
        v = np.broadcast_to(y[2:4], (len(keep), 2)).copy()
        seg = Segments(a0 + y[:2], b0 + y[:2], radius, eye, eye, v, v, names)
        cs = foam_contact(seg, face, ifmd, y[4], y[5], 2)
        return np.concatenate([y[2:4], W @ cs.generalized_force,
                               [y[5], (cs.force - ifmd.series_stiffness * y[4]) / ifmd.impactor_mass]])  # noqa: E501  # fmt: skip

    y = np.concatenate([-V * 1e-3, V, [0.0, 0.0]])
    ts, sensor = [], []
    for k in range(int(duration / dt)):
        k1 = rhs(y)
        k2 = rhs(y + 0.5 * dt * k1)
        k3 = rhs(y + 0.5 * dt * k2)
        k4 = rhs(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        ts.append(k * dt)
        sensor.append(ifmd.series_stiffness * y[4])
    return float(sensor_signal(np.array(ts), np.array(sensor))[1].max()), float(face.n @ W @ face.n)


def main() -> None:
    print("== contact state, stop torques, controller, time step, decomposition (Cp)")
    for angle in ANGLES:
        s, setup, approach, res, log = run(angle)
        robot, plant = setup.robot, setup.plant
        names = robot.coordinate_names
        q = res.contact_q
        link23 = math.degrees(q[names.index("q21")] + q[names.index("q22")] + q[names.index("q23")]) + 180  # noqa: E501
        face_dir = math.degrees(res.placement.theta_c) + 90.0
        v = res.ee_velocity
        ys, ts = np.array(log.y), np.array(log.t) - log.first[0]
        n = plant.npos
        i13, i23 = names.index("q13"), names.index("q23")
        off_stop = None
        if plant.stop is not None:
            mu = np.array([plant.stop.torques(y[i13], y[i23], y[n + i13], y[n + i23]) for y in ys])
            on = np.abs(mu).max(axis=1) > 0
            after = np.nonzero((ts > 0) & ~on)[0]
            if on[ts <= 0].any() and after.size:
                off_stop = round(1e3 * float(ts[after[0]]), 1)
        mass = 1.0 / frozen(s, setup, res, log, duration=1e-4)[1]  # along the axis, at the cop
        tube = two_mass_force(mass, float(res.face.n @ res.contact_velocity), s.ifmd())
        print(f"theta_s {angle}: peak {res.peak_force:.1f} N; p - Cp "
              f"{np.round(1e3 * (res.contact_position - np.asarray(IMPACT_CONFIGURATIONS['Cp'].p)), 2)} mm; "  # noqa: E501
              f"|p'| {np.linalg.norm(v):.4f} m/s at {math.degrees(math.atan2(v[1], v[0])):.1f} deg; "
              f"link 23 to face {link23 - face_dir:.1f} deg; centre of pressure "
              f"{1e3 * np.linalg.norm(res.center_of_pressure - res.placement.target_position):.1f} mm; "  # noqa: E501
              f"off the stop at {off_stop} ms; detection {1e3 * res.detection_time:.1f} ms; "
              f"passes {res.speed_passes}")  # fmt: skip
        print(f"   switch at contact {rerun(s, setup, approach, switch_at_contact=True):.1f}, "
              f"never {rerun(s, setup, approach, never_switch=True):.1f}, "
              f"dt_contact 50 us {rerun(s, setup, approach, dt_contact=5e-5):.1f} N (raw peaks)")
        print(f"   decomposition: tube across the face {tube:.1f} (m {mass:.3f} kg), frozen isotropic "
              f"{frozen(s, setup, res, log, full=False)[0]:.1f}, frozen 2-D "
              f"{frozen(s, setup, res, log)[0]:.1f}, frozen without sliding "
              f"{frozen(s, setup, res, log, slide=False)[0]:.1f} N")
    print("== why 5 passes at 30 deg")
    original = approach_module.free_run

    def logged(*args, **kw):
        out = original(*args, **kw)
        speed = None if out.ee_velocity is None else float(np.linalg.norm(out.ee_velocity))
        print(f"   ramp {args[5]:.2f} m/s^2, command {args[4]:.4f} m/s: |p'| {speed}, {out.problem}")
        return out

    approach_module.free_run = logged
    try:
        run(30.0)
    finally:
        approach_module.free_run = original
    print("== face width, head-on approach (Cp)")
    head_on = dataclasses.replace(IMPACT_CONFIGURATIONS["Cp"], theta_e=IMPACT_CONFIGURATIONS["Cp"].theta_c)  # noqa: E501
    for angle in (None, 30.0):
        widths = [run(angle, ifmd_overrides=(("face_width", w),))[3].peak_force for w in (0.03, 0.1)]
        s = ImpactScenario(robot=stop_design("rmin", angle), config=head_on, body="head")
        print(f"   theta_s {angle}: face 30 / 100 mm {widths[0]:.1f} / {widths[1]:.1f} N; head-on "
              f"{sc.simulate_impact(s).peak_force:.1f} N")
    s = ImpactScenario(robot="fivebar", config=head_on, body="head")
    print(f"   five-bar head-on {sc.simulate_impact(s).peak_force:.1f} N")
    print("== foam friction (MuJoCo, the package's stop law), head at Cp")
    from rmin_pin.impact.scenario.mujoco_peer import mujoco_impact

    for angle in (None, 20.0, 30.0, "fivebar"):
        robot = "fivebar" if angle == "fivebar" else stop_design("rmin", angle)
        s = ImpactScenario(robot=robot, config="Cp", body="head")
        setup = sc.ImpactSetup(s)
        approach = setup.approach()
        forces = [mujoco_impact(s, setup, approach, rigid_stop="law", foam_friction=mu).peak_force
                  for mu in (0.0, 0.3, 0.5, 1.0)]  # fmt: skip
        print(f"   {angle}: mu = 0 / 0.3 / 0.5 / 1: {np.round(forces, 1)} N")
    print("== RIGID_STOP_STIFFNESS")
    saved = parameters.RIGID_STOP_STIFFNESS
    try:
        for k in (3000.0, 1e4, 3e4):
            parameters.RIGID_STOP_STIFFNESS = k
            forces = [run(a, c)[3].peak_force for c, a in (("Co", 10.0), ("Co", 30.0), ("Cp", 30.0))]
            print(f"   k = {k:g} N m/rad: Co 10 / Co 30 / Cp 30 deg: {np.round(forces, 1)} N")
    finally:
        parameters.RIGID_STOP_STIFFNESS = saved


if __name__ == "__main__":
    main()
