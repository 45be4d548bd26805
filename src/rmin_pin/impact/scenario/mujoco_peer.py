"""A second computation of an impact: the robot in MuJoCo, the same IFMD, the same start.

The package's impact run (:mod:`rmin_pin.impact.scenario.run`) integrates the opened tree
under its closures with Pinocchio; here the same robot, exported to MJCF with its
spring, motors and mechanical stop (:mod:`rmin_pin.robots.mjcf`), is integrated by
MuJoCo instead (its own mass matrix, closures as ``connect`` equalities, the rigid
stop as a one-sided joint limit, the bumper as a dead-band tendon spring), from the
package's state at the last checkpoint before the foam (the same contact state), with

* **the same IFMD** (Sec. 5.1.2): the impactor ``mp`` on its spring ``kh`` is a
  slide joint added to the MJCF (gravity compensated: gravity along the axis only
  shifts its rest); the foam's force between the robot's capsules and the face is
  the package's contact law (:func:`rmin_pin.impact.contact.foam.foam_contact`, the device
  under test, not the robot) evaluated on MuJoCo's link frames and Jacobians, and
  applied as ``qfrc_applied`` on the robot and on the impactor;
* **the same controller** (a copy of the run's controller at the checkpoint: Eq. 22 on
  the encoder estimate, the impact detector and its switch to gravity compensation)
  fed with MuJoCo's motor angles and rates, 1 kHz;
* a bumper's Hunt-Crossley damping (which MJCF cannot state) as an applied torque on
  q13, q23: ``f_i = max(0, k delta_i (1 + chi delta_i'))`` less the tendon's
  ``k delta_i``.

The foam's and the bumper's forces are held over each MuJoCo step (50 us: the peak
within 0.2 % of a 10 us run). The sensor force ``kh xi`` is filtered as the package's
(:func:`sensor_signal`). What is shared: the contact law and the controller's code;
what is not: the robot's dynamics, its closures and its stop. :func:`mujoco_impact`
runs one scenario of the default robot model (no friction, drive lag, tube bending).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from rmin_pin.control.computed_torque import Measurement
from rmin_pin.core.stop import STOP_SIGNS
from rmin_pin.errors import InputError
from rmin_pin.impact.contact.foam import Segments, StripLoads, foam_contact, strip_loads
from rmin_pin.impact.contact.ifmd import sensor_signal
from rmin_pin.impact.contact.model import contact_model
from rmin_pin.impact.scenario.loop import restart_index
from rmin_pin.impact.scenario.robot_model import RobotModelOptions
from rmin_pin.impact.scenario.run import ImpactScenario, ImpactSetup
from rmin_pin.robots.mjcf import mjcf_string

__all__ = ["FRICTION_SPEED", "MUJOCO_TIMESTEP", "MujocoImpact", "mujoco_impact", "peer_model"]

FRICTION_SPEED = 0.05  #: [m/s] regularisation of the foam friction (slip ~0.4 m/s at Cp)
MUJOCO_TIMESTEP = 5e-5  #: [s] MuJoCo's RK4 step in the impact (peak within 0.2 % of 1e-5 s)


@dataclass(frozen=True, eq=False)
class MujocoImpact:
    """The MuJoCo run of one impact scenario.

    Attributes
    ----------
    peak_force : float
        Peak of the filtered sensor force ``kh xi`` [N] (the package's ``peak_force``).
    peak_contact_force : float
        Peak foam force [N].
    t : numpy.ndarray
        Time from the first contact [s].
    sensor_force, contact_force : numpy.ndarray
        ``kh xi`` and the foam force [N].
    q13, q23 : numpy.ndarray
        The passive joints [rad].
    stop_torque : numpy.ndarray, shape (n, 2)
        The stop's torque ``s_i f_i`` on q13, q23 [N m] (limit force or tendon + damping).
    impact_time : float or None
        The controller's switch to gravity compensation, from the first contact [s].
    timestep : float
        MuJoCo's step [s].
    """

    peak_force: float
    peak_contact_force: float
    t: np.ndarray
    sensor_force: np.ndarray
    contact_force: np.ndarray
    q13: np.ndarray
    q23: np.ndarray
    stop_torque: np.ndarray
    impact_time: float | None
    timestep: float


def peer_model(params, ifmd_mass: float, kh: float, timestep: float = MUJOCO_TIMESTEP):
    """The MJCF of ``params`` with the impactor's slide joint ``xi`` (mass, spring)."""
    import mujoco

    root = ET.fromstring(mjcf_string(params))
    opt = root.find("option")
    assert opt is not None
    opt.set("timestep", repr(float(timestep)))
    opt.set("integrator", "RK4")
    world = root.find("worldbody")
    assert world is not None
    body = ET.SubElement(world, "body", name="impactor", pos="0 0.5 0", gravcomp="1")
    ET.SubElement(body, "joint", name="xi", type="slide", axis="1 0 0",
                  stiffness=repr(float(kh)), springref="0")  # fmt: skip
    ET.SubElement(body, "inertial", pos="0 0 0", mass=repr(float(ifmd_mass)),
                  diaginertia="1e-4 1e-4 1e-4")  # fmt: skip
    return mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))


class _Links:
    """The robot's capsules from MuJoCo's frames: ends, Jacobians (x, z rows), rates."""

    def __init__(self, m, params) -> None:
        import mujoco

        self._mj = mujoco
        self.bodies, self.length, radius, self.names = [], [], [], []
        for i, leg in enumerate(params.legs, start=1):
            for j, link in enumerate(leg, start=1):
                name = f"link_{i}{j}"
                self.bodies.append(m.body(name).id)
                self.length.append(link.length)
                radius.append(link.radius)
                self.names.append(name)
        self.radius = np.array(radius)
        self._jp = np.zeros((3, m.nv))

    def segments(self, m, d, dofs: np.ndarray) -> Segments:
        ns = len(self.bodies)
        a, b = np.empty((ns, 2)), np.empty((ns, 2))
        ja, jb = np.empty((ns, 2, dofs.size)), np.empty((ns, 2, dofs.size))
        for k, (bid, length) in enumerate(zip(self.bodies, self.length, strict=True)):
            x0 = d.xpos[bid]
            x1 = x0 + length * d.xmat[bid].reshape(3, 3)[:, 0]
            for end, x, jac in ((a, x0, ja), (b, x1, jb)):
                end[k] = x[0], x[2]
                self._mj.mj_jac(m, d, self._jp, None, x, bid)
                jac[k, 0] = self._jp[0, dofs]
                jac[k, 1] = self._jp[2, dofs]
        v = d.qvel[dofs]
        return Segments(a, b, self.radius, ja, jb, ja @ v, jb @ v, tuple(self.names))


def mujoco_impact(
    scenario: ImpactScenario,
    setup: ImpactSetup | None = None,
    approach=None,
    timestep: float = MUJOCO_TIMESTEP,
    t_after: float = 0.05,
    rigid_stop: str = "limit",
    foam_friction: float = 0.0,
) -> MujocoImpact:
    """Run ``scenario``'s impact in MuJoCo from the package's contact state (module notes).

    ``setup`` and ``approach`` (:class:`ImpactSetup`, its calibrated approach) are reused
    when given (the package's own run of the scenario shares them). ``rigid_stop``:
    a rigid stop as MuJoCo's one-sided joint limit (``"limit"``, the MJCF export's) or
    as the package's dynamic law, a stiff Hunt-Crossley bumper of
    ``RIGID_STOP_STIFFNESS`` (``"law"``: isolates that modelling choice).
    ``foam_friction``: a Coulomb friction ``mu`` of the foam on the links (the package's
    foam is frictionless; a what-if of docs/stop.md), ``-mu f_k tanh(u_k / v_s) t`` on
    each loaded strip ``k`` along the face (``u_k`` the slip of the link point under it,
    ``v_s`` = :data:`FRICTION_SPEED`), its reaction taken by the impactor's guide.
    """
    if not (math.isfinite(foam_friction) and foam_friction >= 0.0):
        raise InputError(f"foam_friction must be finite and >= 0, got {foam_friction}")
    if rigid_stop not in ("limit", "law"):
        raise InputError(f"rigid_stop must be 'limit' or 'law', got {rigid_stop!r}")
    if scenario.robot_model != RobotModelOptions():
        raise InputError(
            "the MuJoCo peer models the default robot (no friction, drive lag, tube "
            f"bending or encoder), got {scenario.robot_model}"
        )
    import mujoco

    setup = setup if setup is not None else ImpactSetup(scenario)
    approach = approach if approach is not None else setup.approach()
    plant, run, robot = setup.plant, approach.run, setup.robot
    ifmd = scenario.ifmd()
    face, _ = setup.placement(scenario, run.state)
    ref_contact = contact_model(scenario.contact, setup.geometry, face, ifmd)
    cp = run.log.checkpoints[restart_index(plant, run.log, ref_contact, setup.geometry)]
    ctl = copy.copy(cp.controller)
    params = robot.params
    stop = params.stop if robot.layout.distal_passive else None
    if stop is not None and stop.rigid and rigid_stop == "law":
        stop = dataclasses.replace(stop, kind="bumper", stiffness=stop.dynamic_stiffness)
        params = dataclasses.replace(params, stop=stop)
    m = peer_model(params, ifmd.impactor_mass, ifmd.series_stiffness, timestep)
    d = mujoco.MjData(m)
    names = robot.coordinate_names
    qadr = np.array([m.joint(n).qposadr[0] for n in names])
    dofs = np.array([m.joint(n).dofadr[0] for n in names])
    xi_q, xi_v = m.joint("xi").qposadr[0], m.joint("xi").dofadr[0]
    q0, v0 = plant.tree_state(cp.y)
    d.qpos[qadr], d.qvel[dofs] = q0, v0
    n = plant.npos
    d.qpos[xi_q], d.qvel[xi_v] = cp.y[2 * n], cp.y[2 * n + 1]
    motors = [m.actuator(f"motor_{j}").id for j in ("q11", "q21")]
    mq = qadr[[names.index("q11"), names.index("q21")]]
    mdofs = dofs[[names.index("q11"), names.index("q21")]]
    links = _Links(m, params)
    passive = [dofs[names.index(c)] for c in robot.layout.distal_passive]
    i13, i23 = passive if passive else (0, 0)
    period = ctl.period
    steps = max(1, round(period / timestep))
    t, t_end = cp.t, run.time + 0.05 + t_after
    first = None
    log_t, log_xi, log_f, log_q, log_mu = [], [], [], [], []
    while t < t_end - 1e-12 and (first is None or t < first + t_after):
        tau = ctl(t, Measurement(d.qpos[mq].copy(), d.qvel[mdofs].copy()))
        d.ctrl[motors] = tau
        for _ in range(steps):
            mujoco.mj_forward(m, d)
            seg = links.segments(m, d, dofs)
            cs = foam_contact(seg, face, ifmd, d.qpos[xi_q], d.qvel[xi_v], dofs.size)
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[dofs] = cs.generalized_force
            d.qfrc_applied[xi_v] = cs.force
            if foam_friction > 0.0 and cs.force > 0.0:
                d.qfrc_applied[dofs] += _friction(seg, face, ifmd, d.qpos[xi_q],
                                                  d.qvel[xi_v], foam_friction)  # fmt: skip
            mu = _stop_torques(stop, d, (i13, i23))
            if stop is not None and not stop.rigid:
                d.qfrc_applied[[i13, i23]] += mu - _tendon(stop, d, (i13, i23))
            if first is None and cs.force > 0.0:
                first = t
            log_t.append(t)
            log_xi.append(d.qpos[xi_q])
            log_f.append(cs.force)
            log_q.append((d.qpos[i13], d.qpos[i23]) if passive else (math.nan, math.nan))
            log_mu.append(mu if stop is None or not stop.rigid else _limits(m, d, (i13, i23)))
            mujoco.mj_step(m, d)
            t += timestep
    if first is None:
        raise RuntimeError(f"{robot.name}: no contact with the IFMD in the MuJoCo run")
    ts = np.array(log_t) - first
    sensor = ifmd.series_stiffness * np.array(log_xi)
    keep = ts >= -5e-3
    tf, ff = sensor_signal(ts[keep], sensor[keep])
    q = np.array(log_q)
    return MujocoImpact(
        peak_force=float(ff.max()),
        peak_contact_force=float(np.max(log_f)),
        t=ts,
        sensor_force=sensor,
        contact_force=np.array(log_f),
        q13=q[:, 0],
        q23=q[:, 1],
        stop_torque=np.array(log_mu),
        impact_time=None if ctl.impact_time is None else float(ctl.impact_time - first),
        timestep=timestep,
    )


def _friction(seg: Segments, face, ifmd, xi: float, dxi: float, mu: float) -> np.ndarray:
    """Generalised force of the foam's Coulomb friction on the links (``foam_friction``)."""
    loads = strip_loads(seg, face, ifmd, xi, dxi)
    assert isinstance(loads, StripLoads) and seg.ja is not None and seg.jb is not None
    jj, sk = loads.capsule, loads.s
    v = (1.0 - sk)[:, None] * seg.va[jj] + sk[:, None] * seg.vb[jj]
    slip = v @ face.t
    f = -mu * loads.force * np.tanh(slip / FRICTION_SPEED)  # along t, on the robot
    J = (1.0 - sk)[:, None, None] * seg.ja[jj] + sk[:, None, None] * seg.jb[jj]
    return np.einsum("kij,ki->j", J, f[:, None] * face.t[None, :])


def _tendon(stop, d, dofs) -> np.ndarray:
    """The dead-band spring's torques ``s_i k delta_i`` on q13, q23 [N m] (hinges:
    ``qpos`` and ``qvel`` share their indices in this model)."""
    out = np.zeros(2)
    for i, dof in enumerate(dofs):
        s = STOP_SIGNS[i]
        out[i] = s * stop.stiffness * max(0.0, stop.angle - s * d.qpos[dof])
    return out


def _stop_torques(stop, d, dofs) -> np.ndarray:
    """Hunt-Crossley torques ``s_i max(0, k delta (1 + chi delta'))`` of a bumper [N m]."""
    out = np.zeros(2)
    if stop is None or stop.rigid:
        return out
    for i, dof in enumerate(dofs):
        s = STOP_SIGNS[i]
        delta = stop.angle - s * d.qpos[dof]
        if delta > 0.0:
            f = stop.stiffness * delta * (1.0 - stop.damping * s * d.qvel[dof])
            out[i] = s * max(0.0, f)
    return out


def _limits(m, d, dofs) -> np.ndarray:
    """The joint-limit forces ``s_i f_i`` of a rigid stop on q13, q23 [N m]."""
    import mujoco

    out = np.zeros(2)
    for c in range(d.nefc):
        if d.efc_type[c] != mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT:
            continue
        dof = m.jnt_dofadr[d.efc_id[c]]
        for i, target in enumerate(dofs):
            if dof == target:
                out[i] += d.efc_force[c] * (1.0 if i == 0 else -1.0)
    return out
