"""Stiffness, effective mass and Annex A at any point of any mechanism, each against an
independent second computation:

* m_eff (and the rotational one) against an impulse on the closed-loop tree: the KKT
  system of Pinocchio's ``crba`` with the loop constraints from Pinocchio's frame
  Jacobians, the velocity change read at the point;
* Kc (and the rotational stiffness) against central differences of the equilibrium
  under a small force (moment) at the point, solved by ``scipy.optimize.fsolve`` on the
  gradient of U and Pinocchio's frame placements, the motors held by the controller;
* Eq. (24)'s Kp against the motors' inverse inertia of the constrained tree;
* ``from_design(rmin)`` / ``from_design(fivebar)`` against the family core
  (:mod:`rmin_pin.safety.effective_mass`, :mod:`rmin_pin.safety.stiffness`);
* Annex A against its hand formula on the numbers of ``data/body_regions.json``.
"""

from __future__ import annotations

import json
import math
from importlib import resources

import numpy as np
import pinocchio as pin
import pytest
import scipy.optimize

import rmin_pin
from rmin_pin.errors import InputError, ModelError
from rmin_pin.mechanism.builtins import from_design
from rmin_pin.mechanism.effective_mass import mechanism_effective_mass
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.mechanism.model import MechanismModel
from rmin_pin.mechanism.stiffness import (
    mechanism_contact_stiffness,
    mechanism_controller_stiffness,
)
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS
from rmin_pin.robots.registry import robot_parameters
from rmin_pin.safety.effective_mass import effective_mass
from rmin_pin.safety.mechanism_contact import assess_mechanism_contact, configuration_equilibrium
from rmin_pin.safety.stiffness import contact_stiffness, controller_stiffness, proportional_gain
from rmin_pin.statics.equilibrium import inverse_geometrico_static

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Tree:
    """The opened tree on Pinocchio alone: frames added for the closure points and the
    contact point, their (x, z) and Jacobians from ``computeFrameJacobian``."""

    def __init__(self, mm: MechanismModel, point: str) -> None:
        self.mm = mm
        self.model = pin.buildModelFromXML(mm.mechanism.urdf)
        self.model.gravity.linear = np.array([0.0, 0.0, -mm.mechanism.gravity])
        m = mm.mechanism
        self.closures = [
            (self._add(c.frame1, c.offset1), self._add(c.frame2, c.offset2)) for c in m.closures
        ]
        names = {p.name: (p.frame, p.offset) for p in m.points}
        if point in names:
            frame, off = names[point]
        elif point == "output":
            frame, off = m.output.frame, m.output.offset
        else:
            frame, _, s = point.partition("@")
            off = (float(s) if s else 0.0, 0.0)
        self.contact = self._add(frame, off)
        self.data = self.model.createData()
        self.actuated = [self.model.joints[self.model.getJointId(j)].idx_v for j in m.actuated]

    def _add(self, frame: str, off) -> int:
        model = self.model
        if frame == "universe":
            joint, parent, base = 0, 0, pin.SE3.Identity()
        else:
            parent = model.getFrameId(frame)
            joint, base = model.frames[parent].parentJoint, model.frames[parent].placement
        place = base * pin.SE3(np.eye(3), np.array([off[0], 0.0, off[1]]))
        name = f"test_{len(model.frames)}"
        return model.addFrame(pin.Frame(name, joint, parent, place, pin.FrameType.OP_FRAME))

    def update(self, q):
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.computeJointJacobians(self.model, self.data, q)

    def xz(self, fid):
        return self.data.oMf[fid].translation[[0, 2]].copy()

    def jac(self, fid):
        """Rows x, z and the planar rate (counter-clockwise from +x to +z: -omega_y)."""
        J = pin.getFrameJacobian(self.model, self.data, fid, LWA)
        return np.vstack([J[0], J[2], -J[4]])

    def phi(self):
        return np.concatenate([self.xz(a) - self.xz(b) for a, b in self.closures])

    def closure_jacobian(self):
        return np.vstack([self.jac(a)[:2] - self.jac(b)[:2] for a, b in self.closures])


def _impulse_response(tree: Tree, q, rows: np.ndarray, locked: bool, held=()) -> np.ndarray:
    """Velocity change of ``rows @ v`` after a unit impulse along each row: the KKT of
    ``M dv = rows^T P + J^T lam``, ``J dv = 0`` (and ``dqa = 0`` when locked, ``dq_j = 0``
    for the joints ``held``)."""
    tree.update(q)
    M = pin.crba(tree.model, tree.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    J = tree.closure_jacobian()
    fixed = list(tree.actuated) if locked else []
    fixed += [tree.model.joints[tree.model.getJointId(j)].idx_v for j in held]
    if fixed:
        J = np.vstack([J, np.eye(M.shape[0])[fixed]])
    n, m = M.shape[0], J.shape[0]
    K = np.block([[M, J.T], [J, np.zeros((m, m))]])
    rhs = np.vstack([rows.T, np.zeros((m, rows.shape[0]))])
    dv = np.linalg.lstsq(K, rhs, rcond=None)[0][:n]
    return rows @ dv


def _deflected(tree: Tree, eq, Kp, wrench_rows: np.ndarray, wrench: np.ndarray):
    """The equilibrium under the generalised force ``wrench_rows^T wrench``, the motors
    on the controller spring around ``eq.qa`` with the feed-forward ``eq.motor_torques``."""
    mm = tree.mm
    n, a = mm.n, tree.actuated

    def residual(z):
        q, lam = z[:n], z[n:]
        mm.kinematics(q)
        g, _ = mm.energy_derivatives(q)
        tree.update(q)
        J = tree.closure_jacobian()
        rows = np.vstack([tree.jac(tree.contact)[r] for r in wrench_rows])
        r = g + J.T @ lam - rows.T @ wrench
        r[a] -= eq.motor_torques - Kp @ (q[a] - eq.qa)
        return np.concatenate([r, tree.phi()])

    z0 = np.concatenate([eq.q, eq.lam])
    z, info, ier, msg = scipy.optimize.fsolve(residual, z0, xtol=1e-15, full_output=True)
    assert np.max(np.abs(residual(z))) < 1e-10, msg
    tree.update(z[:n])
    return z[:n]


def _finite_difference_compliance(tree: Tree, eq, Kp, rows, h: float) -> np.ndarray:
    """Columns: the change of ``(x, z[, angle])`` of the point per unit force (moment)."""
    C = np.zeros((len(rows), len(rows)))
    for k in range(len(rows)):
        out = []
        for s in (1.0, -1.0):
            w = np.zeros(len(rows))
            w[k] = s * h[k] if np.ndim(h) else s * h
            _deflected(tree, eq, Kp, rows, w)
            pos = tree.xz(tree.contact)
            angle = math.atan2(
                tree.data.oMf[tree.contact].rotation[2, 0],
                tree.data.oMf[tree.contact].rotation[0, 0],
            )
            out.append(np.append(pos, angle)[: len(rows)])
        step = 2 * (h[k] if np.ndim(h) else h)
        C[:, k] = (out[0] - out[1]) / step
    return C


CASES = [
    ("3rrr", None, "platform"),
    ("3rrr", "distal_normal", "distal_1@0.1"),
    ("rmin_torsion", "Co", "O23"),
    ("rmin_torsion", "Cp", "P"),
]


def _at(name, config):
    mm = load_mechanism(name)
    if config is None:
        return mm, mm.home_equilibrium
    return mm, configuration_equilibrium(mm, mm.mechanism.configuration(config))


@pytest.mark.parametrize(("name", "config", "point"), CASES)
def test_effective_mass_against_an_impulse_on_the_tree(name, config, point):
    mm, eq = _at(name, config)
    tree = Tree(mm, point)
    tree.update(eq.q)
    pose = mm.mechanism.output.kind == "pose"
    rows = tree.jac(tree.contact)[: 3 if pose else 2]
    scale = np.max(np.abs(_impulse_response(tree, eq.q, rows, False)))
    for motors in ("free", "locked"):
        response = _impulse_response(tree, eq.q, rows, motors == "locked")
        for theta in (0.3, -1.2, 2.0):
            n = np.array([math.cos(theta), math.sin(theta)])
            em = mechanism_effective_mass(mm, eq, point, theta, motors)
            w = n @ response[:2, :2] @ n
            if w < 1e-12 * scale:
                assert em.mass == math.inf  # a structure: the point cannot move
            else:
                assert em.mass == pytest.approx(1.0 / w, rel=1e-10)
        if pose and motors == "free":
            assert em.rotational_mass == pytest.approx(1.0 / response[2, 2], rel=1e-10)


@pytest.mark.parametrize(("name", "config", "point"), CASES)
def test_contact_stiffness_against_the_deflected_equilibrium(name, config, point):
    mm, eq = _at(name, config)
    Kp = mechanism_controller_stiffness(mm, eq, proportional_gain())
    st = mechanism_contact_stiffness(mm, eq, Kp, point)
    tree = Tree(mm, point)
    pose = mm.mechanism.output.kind == "pose"
    rows = [0, 1, 2] if pose else [0, 1]
    h = np.array([0.002, 0.002, 2e-5])[: len(rows)]  # [N, N, N m]; the error goes as h^2
    C = _finite_difference_compliance(tree, eq, Kp, rows, h)
    assert np.max(np.abs(C[:2, :2] - st.compliance)) < 1e-7 * np.max(np.abs(st.compliance))
    if pose:
        assert st.pose_compliance is not None and st.rotational is not None
        assert np.max(np.abs(C - st.pose_compliance)) < 1e-7 * np.max(np.abs(st.pose_compliance))
        assert st.rotational == pytest.approx(1.0 / C[2, 2], rel=1e-7)


def test_the_pose_stiffness_exists_only_where_the_body_has_three_freedoms():
    """The platform of the 3-RRR moves in x, z and phi: K3 C3 = I. A distal link turns
    and moves with its own leg's two joints only, so its pose compliance has rank 2 (the
    finite differences of the deflected equilibrium above give the same rank) and no K3."""
    mm, eq = _at("3rrr", None)
    Kp = mechanism_controller_stiffness(mm, eq, proportional_gain())
    platform = mechanism_contact_stiffness(mm, eq, Kp, "platform")
    K3 = platform.pose_matrix
    assert K3 is not None
    assert np.allclose(K3 @ platform.pose_compliance, np.eye(3), atol=1e-9)
    mm, eq = _at("3rrr", "distal_normal")
    Kp = mechanism_controller_stiffness(mm, eq, proportional_gain())
    distal = mechanism_contact_stiffness(mm, eq, Kp, "distal_1@0.1")
    C3 = distal.pose_compliance
    assert C3 is not None and np.linalg.matrix_rank(C3, tol=1e-9 * np.abs(C3).max()) == 2
    assert distal.pose_matrix is None


def test_a_joint_on_its_stop_stays_locked_in_the_impact():
    import dataclasses

    from rmin_pin.mechanism.builtins import rmin_torsion
    from rmin_pin.mechanism.description import JointStop

    base = rmin_torsion()
    m = dataclasses.replace(base, stops=(JointStop("q23", -0.08, 1.0),))  # q23 = -0.10 free
    mm = load_mechanism(m)
    eq = configuration_equilibrium(mm, m.configuration("Co"))
    assert [s[:2] for s in eq.stops] == [("q23", "lower")]
    tree = Tree(mm, "O23")
    tree.update(eq.q)
    rows = tree.jac(tree.contact)[:2]
    n = np.array([math.cos(-math.pi / 4), math.sin(-math.pi / 4)])
    for stop, held in (("equilibrium", ("q23",)), ("free", ())):
        response = _impulse_response(tree, eq.q, rows, False, held)
        em = mechanism_effective_mass(mm, eq, "O23", n, stop=stop)
        assert em.mass == pytest.approx(1.0 / (n @ response @ n), rel=1e-10)
    locked = mechanism_effective_mass(mm, eq, "O23", n).mass
    assert locked > mechanism_effective_mass(mm, eq, "O23", n, stop="free").mass


def test_a_given_controller_stiffness_is_the_one_used():
    mm, eq = _at("rmin_torsion", "Co")
    Kp = np.array([[30.0, 4.0], [4.0, 20.0]])  # [N m/rad], not Eq. (24)'s
    st = mechanism_contact_stiffness(mm, eq, Kp, "O23")
    C = _finite_difference_compliance(Tree(mm, "O23"), eq, Kp, [0, 1], 0.002)
    assert np.max(np.abs(C - st.compliance)) < 1e-7 * np.max(np.abs(st.compliance))
    c = assess_mechanism_contact(mm, eq, "O23", -math.pi / 4, Kp=Kp)
    np.testing.assert_allclose(c.Kc, st.matrix)


@pytest.mark.parametrize(("name", "config"), [("3rrr", None), ("rmin_torsion", "Co")])
def test_eq24_controller_stiffness_against_the_motors_inverse_inertia(name, config):
    mm, eq = _at(name, config)
    tree = Tree(mm, "output")
    rows = np.eye(mm.n)[tree.actuated]
    inv = _impulse_response(tree, eq.q, rows, locked=False)
    kp = proportional_gain()
    Kp = mechanism_controller_stiffness(mm, eq, kp)
    np.testing.assert_allclose(Kp, kp * np.linalg.inv(inv), rtol=1e-10)


@pytest.mark.parametrize("design", ["rmin", "fivebar"])
def test_a_family_design_as_a_mechanism_gives_the_family_core(design):
    robot = rmin_pin.load(design)
    mm = load_mechanism(from_design(robot_parameters(design)))
    kp = proportional_gain()
    for cfg in mm.mechanism.configurations:
        fam = inverse_geometrico_static(robot, IMPACT_CONFIGURATIONS[cfg.name].p)
        eq = configuration_equilibrium(mm, cfg)
        Kp = mechanism_controller_stiffness(mm, eq, kp)
        np.testing.assert_allclose(Kp, controller_stiffness(robot, fam), rtol=1e-9)
        for point in dict.fromkeys((cfg.point, "P")):
            fs = contact_stiffness(robot, fam, point)
            ms = mechanism_contact_stiffness(mm, eq, Kp, point)
            np.testing.assert_allclose(ms.matrix, fs.matrix, rtol=1e-9, atol=1e-9 * 1e4)
            for motors in ("free", "locked"):
                a = effective_mass(robot, fam, point, cfg.theta_c, motors).mass
                b = mechanism_effective_mass(mm, eq, point, cfg.theta_c, motors).mass
                assert b == a if math.isinf(a) else b == pytest.approx(a, rel=1e-9)


def _hand_annex_a(set_name: str, region: str, m_r: float, v: float):
    data = json.loads(resources.files("rmin_pin").joinpath("data/body_regions.json").read_text())
    entry = data["sets"][set_name]["regions"][region]
    m_h, k = entry["effective_mass_kg"], 1000.0 * entry["spring_constant_N_per_mm"]
    mu = 1.0 / (1.0 / m_h + 1.0 / m_r)
    force = v * math.sqrt(mu * k)
    limit = entry.get("transient_force_N")
    return force, None if limit is None else limit / math.sqrt(mu * k)


@pytest.mark.parametrize(("body", "regions"), [
    ("belly", {"iso_ts_15066": "abdomen", "ifmd": "belly"}),
    ("head", {"iso_ts_15066": "skull_forehead", "ifmd": "skull_forehead"}),
    ("hand", {"iso_ts_15066": "hand"}),
])  # fmt: skip
def test_annex_a_against_the_hand_formula(body, regions):
    mm, eq = _at("3rrr", "platform_up")
    c = assess_mechanism_contact(mm, eq, "platform", math.pi / 2, 0.7, body)
    assert set(c.transient) == set(regions)
    for s, region in regions.items():
        force, vmax = _hand_annex_a(s, region, c.m_eff, 0.7)
        t = c.transient[s]
        assert t.region.name == region
        assert t.peak_force == pytest.approx(force, rel=1e-12)
        assert (t.max_speed is None) == (vmax is None)
        if vmax is not None:
            assert t.max_speed == pytest.approx(vmax, rel=1e-12)


def test_bad_inputs_are_named():
    mm, eq = _at("3rrr", None)
    with pytest.raises(ModelError, match="no point 'elbow'"):
        mechanism_effective_mass(mm, eq, "elbow", 0.0)
    with pytest.raises(ModelError, match="no point 'elbow'"):
        mechanism_contact_stiffness(mm, eq, np.eye(3), "elbow")
    with pytest.raises(InputError, match="unknown body region 'knee'"):
        assess_mechanism_contact(mm, eq, "platform", 0.0, body="knee")
    with pytest.raises(InputError, match="motors must be one of"):
        mechanism_effective_mass(mm, eq, "platform", 0.0, motors="held")
    with pytest.raises(InputError, match="speed"):
        assess_mechanism_contact(mm, eq, "platform", 0.0, speed=0.0)


# ------------------------------------------------------------------------- CLI
def test_the_cli_writes_kc_kr_and_m_eff_for_both_mechanisms(tmp_path, capsys):
    import csv

    from rmin_pin.cli import main

    runs = {
        "s3": (["--robot", "3rrr", "--point", "platform"], "3rrr", None, "platform"),
        "st": (["--robot", "rmin_torsion", "--config", "Co", "--point", "O23"],
               "rmin_torsion", "Co", "O23"),
    }  # fmt: skip
    for folder, (argv, name, config, point) in runs.items():
        out = tmp_path / folder
        assert main(["stiffness", *argv, "--out", str(out)]) == 0
        printed = json.loads(capsys.readouterr().out)
        saved = json.loads((out / "stiffness.json").read_text())
        assert printed == saved
        assert (out / "stiffness.png").stat().st_size > 10_000
        row = next(csv.DictReader((out / "stiffness.csv").open()))
        assert float(row["kr_N_per_m"]) == pytest.approx(saved["kr"], rel=1e-12)
        assert float(row["m_eff_kg"]) == pytest.approx(saved["m_eff"], rel=1e-12)
        mm, eq = _at(name, config)
        theta = saved["theta_c"]
        c = assess_mechanism_contact(mm, eq, point, theta)
        np.testing.assert_allclose(saved["Kc"], c.Kc, rtol=1e-12)
        assert saved["kr"] == pytest.approx(c.kr, rel=1e-12)
        assert saved["m_eff"] == pytest.approx(c.m_eff, rel=1e-12)
    s3 = json.loads((tmp_path / "s3" / "stiffness.json").read_text())
    assert s3["rotational_stiffness"] > 0 and s3["rotational_m_eff"] > 0
    # with no configuration, n is the softest direction of Kc: kr is the least stiffness
    assert s3["kr"] == pytest.approx(min(s3["principal_stiffness"]), rel=1e-12)
    st = json.loads((tmp_path / "st" / "stiffness.json").read_text())
    assert st["theta_c"] == pytest.approx(IMPACT_CONFIGURATIONS["Co"].theta_c)
    assert st["rotational_stiffness"] is None


def test_the_cli_takes_a_mechanism_folder_and_its_configuration(tmp_path, capsys):
    from rmin_pin.cli import main

    assert main(["urdf", "--robot", "3rrr", "--out", str(tmp_path / "m")]) == 0
    capsys.readouterr()
    argv = ["stiffness", "--mechanism", str(tmp_path / "m"), "--config", "distal_down",
            "--body", "belly", "--speed", "0.5", "--out", str(tmp_path / "o")]  # fmt: skip
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["point"] == "distal_1@0.1" and d["body_region"] == "belly"
    assert d["annex_a"]["iso_ts_15066"]["region"] == "abdomen"
    assert d["annex_a"]["ifmd"]["speed"] == 0.5


@pytest.mark.parametrize(("argv", "message"), [
    (["--robot", "3rrr", "--config", "Co"], "no configuration 'Co'; its configurations: "
     "platform_up, platform_out, distal_normal, distal_down"),
    (["--robot", "3rrr", "--p", "0", "0"], "--p takes its pose output X Z PHI"),
    (["--robot", "rmin_torsion", "--controller-stiffness", "1", "2"], "takes 4 finite values"),
    (["--robot", "rmin_torsion", "--point", "knee"], "no point 'knee'"),
    (["--robot", "rmin", "--body", "head"], "--body: for a mechanism"),
    (["--robot", "rmin", "--p", "0", "-0.4", "0"], "--p takes the end-effector position X Z"),
    (["--robot", "rmin", "--config", "Cx"], "unknown impact configuration 'Cx'"),
])  # fmt: skip
def test_the_cli_names_bad_input_in_one_line(argv, message, capsys, tmp_path):
    from rmin_pin.cli import EXIT_INPUT, main

    assert main(["stiffness", *argv, "--out", str(tmp_path)]) == EXIT_INPUT
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_the_safety_map_takes_a_point_along_a_link():
    from rmin_pin.safety.mechanism_safety_map import mechanism_safety_map

    mm = load_mechanism("3rrr")
    sm = mechanism_safety_map(mm, ("distal_1@0.1",), ("hand",), resolution=0.04)
    cells = np.argwhere(np.isfinite(sm.m_eff[0]))
    assert cells.size
    # the worst-direction m_eff of a cell: the largest principal effective mass there
    from rmin_pin.mechanism.gsm import inverse_gsm

    i, j = min(cells.tolist(), key=lambda c: math.hypot(sm.x[c[1]], sm.z[c[0]]))
    eq = inverse_gsm(mm, [sm.x[j], sm.z[i], 0.0], guess=mm.home_equilibrium)
    em = mechanism_effective_mass(mm, eq, "distal_1@0.1", 0.0)
    assert sm.m_eff[0, i, j] == pytest.approx(em.principal()[0][1], rel=1e-8)
    with pytest.raises(InputError, match="no point elbow"):
        mechanism_safety_map(mm, ("elbow",), ("hand",), resolution=0.04)
