"""The stopped robot in MuJoCo (issues 25.4 and 28): export, statics, apparent mass, impacts.

Each test holds the package against MuJoCo's own computation of the exported MJCF:
the stop's elements (one-sided limit, dead-band tendon), the bumper's equilibrium
solved by MuJoCo alone, a rest of 2 s from the exported keyframe, the apparent mass at
P along the IFMD axis from MuJoCo's mass matrix and closure Jacobians against the
package's effective mass and its plant's response, and the peak force of the head at
Co and Cp simulated by both from the same contact state.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from rmin_pin.cli import main
from rmin_pin.core.loading import load
from rmin_pin.dynamics.constrained import ConstrainedTree
from rmin_pin.explore.stop_peer import apparent_mass, two_mass_force
from rmin_pin.explore.stop_study import stop_design
from rmin_pin.impact.contact.ifmd import ifmd_setting
from rmin_pin.impact.scenario.mujoco_peer import mujoco_impact
from rmin_pin.impact.scenario.run import ImpactScenario, ImpactSetup, impact_run
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS
from rmin_pin.robots.mjcf import Keyframe, mjcf_string, stop_tendon_name
from rmin_pin.safety.effective_mass import effective_mass
from rmin_pin.statics.equilibrium import forward_geometrico_static, inverse_geometrico_static
from tests.test_export import QA, _closure, _full_mass_matrix, _order, mujoco_equilibrium


@pytest.fixture(scope="module")
def mujoco():
    return pytest.importorskip("mujoco", reason="mujoco not installed (pip install -e '.[test]')")


def _drift(mujoco, m, seconds: float = 2.0) -> float:
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    q0 = d.qpos.copy()
    drift = 0.0
    for _ in range(round(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
        drift = max(drift, float(np.abs(d.qpos - q0).max()))
    return drift


@pytest.mark.parametrize("kind", ["bumper", "rigid"])
def test_cli_export_carries_the_stop_and_the_keyframe_rests(mujoco, tmp_path, capsys, kind):
    """Issue 25.4: ``rmin-pin export --set stop.angle_deg=15 --set stop.kind=K --format
    mjcf``, then MuJoCo from the keyframe: drift <= 1e-3 rad over 2 s. The same keyframe
    in the MJCF of the design without its stop drifts far more (the check can fail)."""
    argv = ["export", "--robot", "rmin", "--set", "stop.angle_deg=15", "--set",
            f"stop.kind={kind}", "--format", "mjcf", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    (path,) = out["files"]
    m = mujoco.MjModel.from_xml_path(path)
    assert _drift(mujoco, m) <= 1e-3
    design = stop_design("rmin", 15.0, kind)
    key = Keyframe("k", tuple(m.key_qpos[0]), tuple(m.key_ctrl[0]))
    bare = dataclasses.replace(design, stop=None)
    assert _drift(mujoco, mujoco.MjModel.from_xml_string(mjcf_string(bare, [key]))) > 1e-2


def test_mjcf_stop_elements_follow_the_design(mujoco):
    """A bumper: one-sided torque k (theta_s - s q_i3) past the stop, zero off it. A rigid
    stop: the range of q13 starts at theta_s, that of q23 ends at -theta_s."""
    design = stop_design("rmin", 12.0, "bumper")
    design = dataclasses.replace(design, stop=dataclasses.replace(design.stop, stiffness=250.0))
    m = mujoco.MjModel.from_xml_string(mjcf_string(design))
    d = mujoco.MjData(m)
    th = math.radians(12.0)
    j13, j23 = (m.joint(n).dofadr[0] for n in ("q13", "q23"))
    for q13, q23, f13, f23 in ((th - 0.02, -th - 0.03, 250.0 * 0.02, 0.0),
                               (th + 0.01, -th + 0.01, 0.0, -250.0 * 0.01)):  # fmt: skip
        d.qpos[:] = 0.0
        d.qpos[j13], d.qpos[j23] = q13, q23
        mujoco.mj_forward(m, d)
        spring = d.qfrc_passive.copy()
        assert spring[j13] == pytest.approx(f13, abs=1e-12)
        assert spring[j23] == pytest.approx(f23, abs=1e-12)
    assert m.tendon(stop_tendon_name(1)).id >= 0
    rigid = mujoco.MjModel.from_xml_string(mjcf_string(stop_design("rmin", 12.0, "rigid")))
    assert rigid.jnt_range[rigid.joint("q13").id][0] == pytest.approx(th, abs=1e-15)
    assert rigid.jnt_range[rigid.joint("q23").id][1] == pytest.approx(-th, abs=1e-15)
    assert rigid.ntendon == 0


def test_mujoco_statics_of_the_bumper_is_the_package_equilibrium(mujoco):
    """MuJoCo's equilibrium of the exported bumper design (its own gravity, spring and
    tendon), solved exactly at the paper's qa, is the package's forward statics."""
    design = stop_design("rmin", 15.0, "bumper")
    robot = load(design)
    eq = forward_geometrico_static(robot, QA)
    assert eq.qd[1] < math.radians(15.0) - 1e-4  # pressed into the bumper: it acts
    m = mujoco.MjModel.from_xml_string(mjcf_string(design))
    order = _order(mujoco, m, robot)
    start = np.zeros(m.nq)
    shift = np.full(robot.nq, 0.003)  # away from eq, deeper into both bumpers (C1 kink)
    names = robot.coordinate_names
    shift[names.index("q13")], shift[names.index("q23")] = -0.003, 0.003
    start[order] = eq.q + shift
    q, tau = mujoco_equilibrium(mujoco, m, QA, start)
    assert np.abs(q[order] - eq.q).max() < 1e-9
    assert np.allclose(tau, eq.motor_torques, rtol=1e-8, atol=1e-9)


@pytest.mark.parametrize("angle", [10.0, 30.0])
def test_apparent_mass_at_p_of_the_stopped_plant_is_mujocos(mujoco, angle):
    """At the stopped equilibrium of Cp, the apparent mass at P along the IFMD axis
    1 / (n^T J M^-1 J^T n) from MuJoCo's own mass matrix and closure Jacobians (the
    preload bar's rod and sleeve in it), with the stopped rows locked and free, equals
    the package's effective mass and the response of the impact plant to a force at P."""
    design = stop_design("rmin", angle)
    robot = load(design)
    cfg = IMPACT_CONFIGURATIONS["Cp"]
    eq = inverse_geometrico_static(robot, np.asarray(cfg.p))
    assert all(eq.stop_active)
    n = np.array([math.cos(cfg.theta_c), math.sin(cfg.theta_c)])
    m = mujoco.MjModel.from_xml_string(mjcf_string(design))
    d = mujoco.MjData(m)
    order = _order(mujoco, m, robot)
    d.qpos[order] = eq.q
    mujoco.mj_forward(m, d)
    M = _full_mass_matrix(mujoco, m, d)
    _, Jc = _closure(mujoco, m, d)
    jp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, None, m.site("P").id)
    Jp = jp[[0, 2]]

    def mujoco_mass(locked) -> float:
        rows = [Jc] + [np.eye(m.nv)[[m.joint(c).dofadr[0]]] for c in locked]
        A = np.vstack(rows)
        A = A[np.linalg.norm(A, axis=1) > 1e-12]
        Mi = np.linalg.inv(M)
        Mc = Mi - Mi @ A.T @ np.linalg.pinv(A @ Mi @ A.T) @ A @ Mi
        return float(1.0 / (n @ Jp @ Mc @ Jp.T @ n))

    free, locked = mujoco_mass(()), mujoco_mass(("q13", "q23"))
    assert locked > free * 1.05  # locking the arms matters: the check can fail
    assert effective_mass(robot, eq, "P", n, "free", "free").mass == pytest.approx(free, rel=1e-9)
    assert effective_mass(robot, eq, "P", n, "free").mass == pytest.approx(locked, rel=1e-9)
    assert apparent_mass(robot, eq.q, "P", n) == pytest.approx(free, rel=1e-9)
    tree = ConstrainedTree(robot)
    v0 = np.zeros(robot.nq)
    f0 = tree.joint_force(eq.q, np.zeros(2), v=v0)
    a0 = tree.acceleration(eq.q, v0, f0)
    J = robot.point_jacobian("P", eq.q)
    a1 = tree.acceleration(eq.q, v0, f0 + J.T @ (10.0 * n))
    assert 10.0 / float(n @ J @ (a1 - a0)) == pytest.approx(free, rel=1e-6)
    bar = dataclasses.replace(design.preload, rod=dataclasses.replace(design.preload.rod,
                              mass=1e-6, inertia=1e-9),
                              sleeve=dataclasses.replace(design.preload.sleeve, mass=1e-6,
                                                         inertia=1e-9))  # fmt: skip
    light = load(dataclasses.replace(design, preload=bar))
    assert free - apparent_mass(light, eq.q, "P", n) > 0.5  # the rod and sleeve reach P


@pytest.mark.parametrize(("config", "angle"), [("Cp", 30.0), ("Co", 10.0)])
def test_mujoco_peer_of_the_stopped_impact(mujoco, config, angle):
    """The head at 1 m/s, from the same contact state with the same IFMD and controller:
    MuJoCo with the package's stop law (a stiff Hunt-Crossley bumper) gives the package's
    peak within 0.5 %; with MuJoCo's own rigid joint limit within 10 % (Cp: 3 %)."""
    s = ImpactScenario(robot=stop_design("rmin", angle), config=config, body="head")
    setup = ImpactSetup(s)
    approach = setup.approach()
    pkg = impact_run(setup, approach, s, 0.0).peak_force
    law = mujoco_impact(s, setup, approach, rigid_stop="law").peak_force
    limit = mujoco_impact(s, setup, approach).peak_force
    assert law == pytest.approx(pkg, rel=5e-3)
    assert limit == pytest.approx(pkg, rel=0.03 if config == "Cp" else 0.10)


def test_two_mass_force_grows_with_the_mass():
    """Annex A's check: a heavier robot at the same speed gives a larger sensor peak,
    and the five-bar's mass at P (1.34 kg) gives about the package's five-bar force."""
    ifmd = ifmd_setting("head")
    forces = [two_mass_force(m, 0.91, ifmd) for m in (1.0, 1.34, 1.6)]
    assert forces[0] < forces[1] < forces[2]
    assert 280.0 < forces[1] < 330.0


@pytest.mark.parametrize(("config", "pressed"), [("Cp", False), ("Co", True)])
def test_the_stop_state_of_the_impact_is_the_studys(mujoco, config, pressed):
    """The stop study's m_eff takes the impact's stop state (``IMPACT_STOP``): at Cp the
    push folds both arms off the stop before the peak (no stop torque at the peak, in
    MuJoCo's run with its own rigid limit); at Co it presses the arm of leg 2 onto it."""
    from rmin_pin.explore.stop_study import IMPACT_STOP

    s = ImpactScenario(robot=stop_design("rmin", 20.0), config=config, body="head")
    mj = mujoco_impact(s)
    k = int(np.argmax(mj.sensor_force))
    at_peak = np.abs(mj.stop_torque[k])
    at_contact = np.abs(mj.stop_torque[int(np.searchsorted(mj.t, 0.0))])
    assert at_contact.min() > 0.1  # both arms rest on the stop at first contact
    if pressed:
        assert at_peak[1] > 1.0 and IMPACT_STOP["distal"] == "equilibrium"
    else:
        assert at_peak.max() == 0.0 and IMPACT_STOP["P"] == "free"


def test_cli_stop_study_writes_the_mujoco_columns(mujoco, tmp_path, capsys):
    """Issue 28: ``rmin-pin stop-study`` writes, beside the package's forces, MuJoCo's for
    Co and Cp (head, 1 m/s) and their ratio, within 10 % of each other."""
    import pandas as pd

    argv = ["stop-study", "--robot", "rmin", "--angles", "30", "--no-fivebar",
            "--resolution", "0.05", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    capsys.readouterr()
    table = pd.read_csv(tmp_path / "stop_study_rmin.csv")
    assert list(table["theta_s_deg"].astype(str)) == ["none", "30"]
    for c in ("Co", "Cp"):
        ratio = table[f"F_pkg_{c}_N"] / table[f"F_mujoco_{c}_N"]
        assert np.allclose(ratio, table[f"ratio_{c}"], rtol=1e-12)
        assert ratio.between(0.9, 1.1).all()
    assert table["F_two_mass_Cp_N"].notna().all()


def test_mujoco_peer_foam_friction_what_if(mujoco):
    """The what-if of docs/stop.md: a Coulomb friction of the foam on the links raises
    the head force at Cp (theta_s = 30 deg) but keeps it below the five-bar's there
    (mu = 0.5); mu = 0 is the frictionless run; a negative mu is refused."""
    s = ImpactScenario(robot=stop_design("rmin", 30.0), config="Cp", body="head")
    setup = ImpactSetup(s)
    approach = setup.approach()
    base = mujoco_impact(s, setup, approach, rigid_stop="law").peak_force
    assert mujoco_impact(s, setup, approach, rigid_stop="law", foam_friction=0.0).peak_force == base
    grip = mujoco_impact(s, setup, approach, rigid_stop="law", foam_friction=0.5).peak_force
    five = ImpactScenario(robot="fivebar", config="Cp", body="head")
    five_grip = mujoco_impact(five, foam_friction=0.5).peak_force
    assert base * 1.05 < grip < 0.9 * five_grip
    with pytest.raises(ValueError, match="foam_friction"):
        mujoco_impact(s, setup, approach, foam_friction=-0.1)


def test_the_stop_study_peer_reuses_the_studys_impacts(mujoco, monkeypatch):
    """With impacts and MuJoCo, the head impacts at Co and Cp are simulated once: the
    peer columns reuse the study's (no further package impact run), and they equal, to
    the bit, those of the peer computed on its own from a fresh setup and approach."""
    from rmin_pin.explore import stop_peer
    from rmin_pin.explore.stop_study import study_record

    design = stop_design("rmin", 10.0)
    alone = stop_peer.peer_record(design, 1.0)  # its own setups, approaches and runs
    calls = []
    real = stop_peer.impact_run
    monkeypatch.setattr(stop_peer, "impact_run", lambda *a: calls.append(a) or real(*a))
    rec = study_record(design, resolution=0.05, impacts=True, bodies=("head",), mujoco=True)
    assert calls == []  # nothing simulated twice
    assert rec["peer"] == alone
    assert {c: rec["impacts"][f"{c}.head"]["peak_force_N"] for c in ("Co", "Cp")} == {
        c: alone[c]["package_N"] for c in ("Co", "Cp")}
    rec = study_record(design, resolution=0.05, mujoco=True)  # without impacts: its own
    assert len(calls) == 2 and rec["peer"] == alone
