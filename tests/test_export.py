"""Export to MuJoCo (MJCF) and to the example-parallel-robots convention (URDF + YAML).

MuJoCo is an independent model of the exported robot: its mass matrix, potential
energy, static equilibrium and holding torques are computed by MuJoCo from the MJCF
alone and compared with Pinocchio's and the package's statics. The YAML closures are
read back, compared with the JSON sidecar and checked with Pinocchio's own kinematics
(the frame pairs coincide at an equilibrium).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yaml
from scipy.optimize import root

from rmin_pin import design_of, forward_geometrico_static, load
from rmin_pin.cli import main
from rmin_pin.errors import ModelError
from rmin_pin.robots.epr import (
    EprClosures,
    actuated_joints,
    check_sidecar,
    epr_closures,
    epr_yaml,
    parse_epr,
    read_epr,
    write_epr_files,
)
from rmin_pin.robots.mjcf import Keyframe, mjcf_string, motor_name

QA = np.array([-2.2532, -0.8884])  # [rad], the paper's reference equilibrium
ROBOTS = ("rmin", "rmin_plus", "fivebar")


@pytest.fixture(scope="module")
def mujoco():
    return pytest.importorskip("mujoco", reason="mujoco not installed (pip install -e '.[test]')")


@pytest.fixture(scope="module", params=ROBOTS)
def case(request):
    robot = load(request.param)
    return robot, forward_geometrico_static(robot, QA)


# ------------------------------------------------------------------ MuJoCo helpers
def _model(mujoco, xml: str):
    return mujoco.MjModel.from_xml_string(xml)


def _order(mujoco, m, robot) -> np.ndarray:
    """MuJoCo qpos index of each Pinocchio tree coordinate (robot.coordinate_names)."""
    adr = {m.joint(j).name: m.jnt_qposadr[j] for j in range(m.njnt)}
    return np.array([adr[n] for n in robot.coordinate_names])


def _full_mass_matrix(mujoco, m, d) -> np.ndarray:
    M = np.zeros((m.nv, m.nv))
    if hasattr(d, "qM"):  # MuJoCo 3
        mujoco.mj_fullM(m, M, d.qM)
    else:  # MuJoCo 4
        mujoco.mj_fullM(m, d, M)
    return M


def _closure(mujoco, m, d) -> tuple[np.ndarray, np.ndarray]:
    """(x, z) residual site1 - site2 of every connect equality and its Jacobian."""
    res, jac = [], []
    for k in range(m.neq):
        s1, s2 = m.eq_obj1id[k], m.eq_obj2id[k]
        j1, j2 = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, j1, None, s1)
        mujoco.mj_jacSite(m, d, j2, None, s2)
        res.append((d.site_xpos[s1] - d.site_xpos[s2])[[0, 2]])
        jac.append((j1 - j2)[[0, 2]])
    return np.concatenate(res), np.vstack(jac)


def _motor_dofs(m) -> np.ndarray:
    return np.array([m.jnt_dofadr[m.actuator_trnid[k, 0]] for k in range(m.nu)])


def mujoco_equilibrium(mujoco, m, qa, q_start):
    """The static equilibrium of the MJCF with the motors at qa, from MuJoCo alone.

    Solves ``(qfrc_passive - qfrc_bias + J^T lam)[passive] = 0`` and ``closure = 0``
    (gravity and spring from MuJoCo at zero velocity, J from ``mj_jacSite``); returns
    qpos and the motor torques ``-(qfrc_passive - qfrc_bias + J^T lam)[motors]``.
    """
    d = mujoco.MjData(m)
    motors = _motor_dofs(m)  # hinge/slide joints only: qpos index = dof index
    free = np.setdiff1d(np.arange(m.nv), motors)
    q = np.array(q_start, dtype=float)
    q[motors] = qa
    n_rows = 2 * m.neq

    def static(z):
        q[free] = z[: free.size]
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        r, J = _closure(mujoco, m, d)
        g = d.qfrc_passive - d.qfrc_bias + J.T @ z[free.size :]
        return g, r

    def F(z):
        g, r = static(z)
        return np.concatenate([g[free], r])

    sol = root(F, np.concatenate([q[free], np.zeros(n_rows)]), method="hybr", tol=1e-13)
    g, r = static(sol.x)  # hybr may stop at xtol with the residual at round-off: check it
    assert np.abs(np.concatenate([g[free], r])).max() < 1e-10, sol.message
    return q.copy(), -g[motors]


# ------------------------------------------------------------------ MJCF: the model
def test_mjcf_tree_is_the_urdf_tree(mujoco, case):
    robot, eq = case
    m = _model(mujoco, mjcf_string(robot.params))
    assert [m.joint(j).name for j in range(m.njnt)] == list(robot.coordinate_names)
    assert [m.actuator(k).name for k in range(m.nu)] == [motor_name("q11"), motor_name("q21")]
    assert m.neq == len(robot.sidecar["closures"])
    assert np.allclose(m.opt.gravity, robot.model.gravity.linear, rtol=0, atol=0)
    # body masses and COMs against Pinocchio's inertias of the same joints
    for j in range(m.njnt):
        inertia = robot.model.inertias[robot.model.getJointId(m.joint(j).name)]
        b = m.jnt_bodyid[j]
        assert m.body_mass[b] == pytest.approx(inertia.mass, rel=1e-15)
        assert np.allclose(m.body_ipos[b], inertia.lever, rtol=0, atol=1e-15)
    tau = robot.params.motor_torque_limit
    assert np.array_equal(m.actuator_ctrlrange, [[-tau, tau], [-tau, tau]])


def test_mjcf_mass_matrix_is_pinocchio_crba(mujoco, case):
    """mj_fullM on the opened tree equals pin.crba for the same tree coordinates."""
    robot, eq = case
    m = _model(mujoco, mjcf_string(robot.params))
    d = mujoco.MjData(m)
    order = _order(mujoco, m, robot)
    rng = np.random.default_rng(17)
    worst = 0.0
    for q in [eq.q.copy(), *rng.uniform(-np.pi, np.pi, (5, robot.nq))]:
        if robot.layout.has_unactuated:
            q[-1] = abs(q[-1]) % 0.8  # rho inside the rod
        d.qpos[order] = q
        mujoco.mj_forward(m, d)
        M_mj = _full_mass_matrix(mujoco, m, d)[np.ix_(order, order)]
        M_pin = pin.crba(robot.model, robot.data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        worst = max(worst, np.abs(M_mj - M_pin).max() / np.abs(M_pin).max())
        # and the potential energy: gravity + preload spring (A7)
        assert d.energy[0] == pytest.approx(robot.potential_energy(q), rel=1e-12, abs=1e-12)
    assert worst < 1e-12


def test_mjcf_equilibrium_is_the_package_equilibrium(mujoco, case):
    """MuJoCo's statics of the exported model, solved exactly, at the paper's qa."""
    robot, eq = case
    m = _model(mujoco, mjcf_string(robot.params))
    order = _order(mujoco, m, robot)
    start = np.zeros(m.nq)
    start[order] = eq.q + 0.02  # a nearby start: the equilibrium is MuJoCo's own
    q, tau = mujoco_equilibrium(mujoco, m, QA, start)
    q_tree = q[order]
    names = robot.coordinate_names
    passive = [names.index(n) for n in ("q12", "q13", "q22", "q23") if n in names]
    assert np.abs(q_tree[passive] - eq.qd).max() < 1e-9
    assert np.abs(q_tree - eq.q).max() < 1e-9
    assert np.allclose(tau, eq.motor_torques, rtol=1e-8, atol=1e-9)


def test_mjcf_simulation_settles_at_the_equilibrium(mujoco, case):
    """mj_step with the motors locked at qa (joint equalities) and damped passive
    joints, from the equilibrium at another qa: the passive joints settle at eq.qd."""
    robot, eq = case
    start = forward_geometrico_static(robot, QA + [0.1, -0.1])
    root_el = ET.fromstring(mjcf_string(robot.params, [Keyframe("start", tuple(start.q))]))
    equality = root_el.find("equality")
    for joint, angle in zip(("q11", "q21"), QA, strict=True):
        ET.SubElement(equality, "joint", joint1=joint, polycoef=f"{float(angle)!r} 0 0 0 0")
    m = _model(mujoco, ET.tostring(root_el, encoding="unicode"))
    motors = _motor_dofs(m)
    m.dof_damping[:] = 0.05  # [N m s/rad]
    m.dof_damping[motors] = 0.0
    if robot.layout.has_unactuated:
        m.dof_damping[m.jnt_dofadr[m.joint("rho").id]] = 5.0  # [N s/m]
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    for _ in range(20000):  # 10 s
        mujoco.mj_step(m, d)
    assert np.abs(d.qvel).max() < 1e-8
    order = _order(mujoco, m, robot)
    q = d.qpos[order]
    assert np.abs(q - eq.q).max() < 1e-6  # soft constraints: ~4e-7 rad


def test_mjcf_keyframe_holds_with_the_package_motor_torques(mujoco, case):
    """At the keyframe, MuJoCo's generalised forces with ctrl = eq.motor_torques are
    balanced by closure forces alone (in the range of J^T)."""
    robot, eq = case
    key = Keyframe("equilibrium", tuple(eq.q), tuple(eq.motor_torques))
    m = _model(mujoco, mjcf_string(robot.params, [key]))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("equilibrium").id)
    mujoco.mj_forward(m, d)
    r, J = _closure(mujoco, m, d)
    f = d.qfrc_actuator + d.qfrc_passive - d.qfrc_bias
    lam = np.linalg.lstsq(J.T, -f, rcond=None)[0]
    assert np.abs(r).max() < 1e-12
    assert np.abs(f + J.T @ lam).max() < 1e-9 * np.abs(f).max()
    bad = Keyframe("bad", tuple(eq.q), tuple(-eq.motor_torques))
    m_bad = _model(mujoco, mjcf_string(robot.params, [bad]))
    d_bad = mujoco.MjData(m_bad)
    mujoco.mj_resetDataKeyframe(m_bad, d_bad, 0)
    mujoco.mj_forward(m_bad, d_bad)
    f_bad = d_bad.qfrc_actuator + d_bad.qfrc_passive - d_bad.qfrc_bias
    lam = np.linalg.lstsq(J.T, -f_bad, rcond=None)[0]
    assert np.abs(f_bad + J.T @ lam).max() > 1e-3  # the check can fail


def test_mjcf_keyframe_is_a_rest_state(mujoco, case):
    """Simulated for 2 s from the keyframe with its ctrl, the robot stays at rest and
    the soft closures hold the loops."""
    robot, eq = case
    key = Keyframe("equilibrium", tuple(eq.q), tuple(eq.motor_torques))
    m = _model(mujoco, mjcf_string(robot.params, [key]))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    gap = 0.0
    for _ in range(4000):
        mujoco.mj_step(m, d)
        gap = max(gap, np.abs(_closure(mujoco, m, d)[0]).max())
    assert gap < 1e-7  # [m]
    assert np.abs(d.qpos[_order(mujoco, m, robot)] - eq.q).max() < 1e-6


def test_mjcf_spring_follows_the_design(mujoco):
    """A --set override reaches MuJoCo: the spring force at rho is -kt (rho - (l4 - l0))."""
    design = design_of("rmin", {"spring.stiffness": 200.0, "spring.count": 2})
    m = _model(mujoco, mjcf_string(design))
    d = mujoco.MjData(m)
    rho = m.jnt_dofadr[m.joint("rho").id]
    d.qpos[rho] = 0.5
    mujoco.mj_forward(m, d)
    bar = design.preload
    assert d.qfrc_passive[rho] == pytest.approx(
        -400.0 * (0.5 - (bar.rod.length - bar.spring.free_length)), rel=1e-14
    )


def test_mjcf_bad_keyframe_is_refused():
    with pytest.raises(ValueError, match="qpos needs 8"):
        mjcf_string(design_of("rmin"), [Keyframe("k", (0.0,) * 4)])
    with pytest.raises(ValueError, match="finite"):
        mjcf_string(design_of("fivebar"), [Keyframe("k", (0.0, np.nan, 0.0, 0.0))])


def test_cli_export_mjcf_loads_and_holds_the_paper_equilibrium(mujoco, tmp_path, capsys):
    """The issue's 'done when': rmin-pin export --robot rmin --format mjcf --out DIR."""
    assert main(["export", "--robot", "rmin", "--format", "mjcf", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    path = tmp_path / "rmin.xml"
    assert out["files"] == [str(path)]
    robot = load("rmin")
    eq = forward_geometrico_static(robot, QA)
    m = mujoco.MjModel.from_xml_path(str(path))
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TEXT, "design_hash")
    adr = m.text_adr[k]
    assert bytes(m.text_data[adr : adr + m.text_size[k] - 1]).decode() == robot.design_hash
    order = _order(mujoco, m, robot)
    assert np.array_equal(m.key("equilibrium").qpos[order], eq.q)
    start = np.asarray(m.key("equilibrium").qpos) + 0.02
    q, tau = mujoco_equilibrium(mujoco, m, QA, start)
    assert np.abs(q[order] - eq.q).max() < 1e-6
    assert np.allclose(out["equilibrium"]["qd"], eq.qd, rtol=0, atol=0)


def test_cli_export_without_equilibrium_is_a_domain_error(tmp_path, capsys):
    """Motor angles whose equilibrium leaves the working mode: exit 3, no file."""
    code = main(["export", "--robot", "fivebar", "--qa", "-0.6", "-2.5", "--out", str(tmp_path)])
    assert code == 3
    assert "rmin-pin export: error" in capsys.readouterr().err
    assert not (tmp_path / "fivebar.xml").exists()
    assert main(["export", "--robot", "fivebar", "--qa", "-0.6", "-2.5", "--no-keyframe",
                 "--out", str(tmp_path)]) == 0
    assert "<keyframe" not in (tmp_path / "fivebar.xml").read_text()


# ----------------------------------------------------- example-parallel-robots (YAML)
@pytest.mark.parametrize("name", ROBOTS)
def test_epr_yaml_round_trip(name):
    epr = epr_closures(design_of(name))
    assert parse_epr(epr_yaml(epr, "a comment\non two lines")) == epr
    data = yaml.safe_load(epr_yaml(epr))  # as the convention's loader reads it
    assert list(data) == ["closed_loop", "type", "name_mot", "joint_name", "joint_type"]
    if name == "fivebar":
        assert data["closed_loop"] == [["leg1_tip", "leg2_tip"]]
    else:
        assert data["closed_loop"] == [["leg1_tip", "P"], ["leg2_tip", "P"]]
    assert data["type"] == ["3d"] * len(data["closed_loop"])
    assert data["name_mot"] == ["q11", "q21"]
    assert data["joint_name"] == data["joint_type"] == []


@pytest.mark.parametrize("name", ROBOTS)
def test_epr_files_agree_with_the_sidecar_and_close_in_pinocchio(name, tmp_path):
    urdf, side, yml = write_epr_files(design_of(name), tmp_path)
    assert (urdf.name, side.name, yml.name) == (f"{name}.urdf", f"{name}.closures.json",
                                                f"{name}.yaml")
    epr = read_epr(yml)
    sidecar = json.loads(side.read_text())
    check_sidecar(epr, sidecar)
    # the convention's reading, with Pinocchio alone: the URDF, the motors by substring
    model = pin.buildModelFromUrdf(str(urdf))
    names = list(model.names)[1:]
    motors = actuated_joints(epr, names)
    assert motors == ["q11", "q21"]
    robot = load(name)
    eq = forward_geometrico_static(robot, QA)
    q = np.array(eq.q)
    assert [model.joints[model.getJointId(n)].idx_q for n in motors] == [
        robot.coordinate_names.index(n) for n in motors]
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    for (f1, f2), kind in zip(epr.closed_loop, epr.type, strict=True):
        assert kind == "3d"
        M1, M2 = data.oMf[model.getFrameId(f1)], data.oMf[model.getFrameId(f2)]
        assert np.abs(M1.translation - M2.translation).max() < 1e-12
        # a 6-D weld would not hold: the frames' orientations differ at the equilibrium
        R1, R2 = M1.rotation, M2.rotation
        assert np.abs(R1 - R2).max() > 1e-3


def test_epr_sidecar_mismatches_are_named(tmp_path):
    design = design_of("rmin")
    _, side, _ = write_epr_files(design, tmp_path)
    sidecar = json.loads(side.read_text())
    good = epr_closures(design)
    bad = {
        "closed_loop": EprClosures((("P", "leg1_tip"), ("leg2_tip", "P")), good.type,
                                   good.name_mot),
        "type": EprClosures(good.closed_loop, ("6d", "3d"), good.name_mot),
        "joint_name": EprClosures(good.closed_loop, good.type, good.name_mot, ("q13",),
                                  ("SPHERICAL",)),
        "selects the joints": EprClosures(good.closed_loop, good.type, ("q1", "q21")),
    }
    for what, epr in bad.items():
        with pytest.raises(ModelError, match=what):
            check_sidecar(epr, sidecar)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("closed_loop: [[a, b]]\n", "missing key 'name_mot'"),
        ("- 1\n- 2\n", "expected a mapping"),
        ("closed_loop: [[a, b, c]]\nname_mot: [m]\n", "not a pair"),
        ("closed_loop: [[a, b]]\ntype: [4d]\nname_mot: [m]\n", "type must give"),
        ("closed_loop: [[a, b], [c, d]]\ntype: [3d]\nname_mot: [m]\n", "type must give"),
        ("closed_loop: [[a, b]]\nname_mot: m\n", "name_mot must be a list"),
        ("closed_loop: [[a, b]]\nname_mot: [m]\njoint_name: [j]\n", "differ in length"),
        ("closed_loop: [[a, b]\n", "not YAML"),
    ],
)
def test_epr_malformed_yaml_is_refused(text, message):
    with pytest.raises(ModelError, match=message):
        parse_epr(text, "robot.yaml")


def test_epr_defaults_follow_the_convention():
    """No type: 6-D welds, as the convention's loader; upper case types are read."""
    epr = parse_epr("closed_loop: [[a, b], [c, d]]\nname_mot: [mot]\n")
    assert epr.type == ("6d", "6d") and epr.joint_name == ()
    assert parse_epr("closed_loop: [[a, b]]\ntype: ['3D']\nname_mot: [mot]\n").type == ("3d",)
    assert actuated_joints(epr, ["mot1", "free", "mot2"]) == ["mot1", "mot2"]


def test_cli_export_epr(tmp_path, capsys):
    args = ["export", "--robot", "rmin", "--set", "spring.stiffness=200", "--format", "yaml",
            "--stem", "robot", "--out", str(tmp_path)]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert [p.rsplit("/", 1)[-1] for p in out["files"]] == [
        "robot.urdf", "robot.closures.json", "robot.yaml"]
    sidecar = json.loads((tmp_path / "robot.closures.json").read_text())
    assert sidecar["preload_spring"]["stiffness"] == 200.0
    check_sidecar(read_epr(tmp_path / "robot.yaml"), sidecar)
