"""A bare example-parallel-robots folder (URDF + robot.yaml, no rmin_pin keys) opens as a
mechanism with the defaults of :mod:`rmin_pin.mechanism.epr_defaults`.

The fixture is a planar five-bar written here, closed at the URDF's zero configuration
(as a CAD export is), with an ``effector`` frame at the first leg's tip. Its home pose
and its elbows are computed in closed form in the test (law of cosines), apart from the
package's Newton solvers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rmin_pin
from rmin_pin.errors import ModelError
from rmin_pin.mechanism.gsm import inverse_gsm
from rmin_pin.mechanism.urdf_writer import TreeJoint, TreeLink, tree_urdf

A1, A2, L1, L2 = (-0.1, 0.0), (0.1, 0.0), 0.2, 0.25
HOME = (0.02, -0.3)


def _angles(base, elbow_ccw: bool, target=HOME) -> tuple[float, float]:
    """Absolute proximal angle and relative distal angle reaching ``target`` (law of
    cosines)."""
    dx, dz = target[0] - base[0], target[1] - base[1]
    d = math.hypot(dx, dz)
    g = math.acos((L1**2 + d**2 - L2**2) / (2 * L1 * d))
    t1 = math.atan2(dz, dx) + (g if elbow_ccw else -g)
    c = (base[0] + L1 * math.cos(t1), base[1] + L1 * math.sin(t1))
    return t1, math.atan2(target[1] - c[1], target[0] - c[0]) - t1


def _fivebar_urdf() -> str:
    links, joints = [], []
    for i, (base, ccw) in enumerate(((A1, False), (A2, True)), start=1):
        t1, t2 = _angles(base, ccw)
        links += [
            TreeLink(f"proximal_{i}", 0.5, (L1 / 2, 0.0), 0.5 * L1**2 / 12, L1),
            TreeLink(f"distal_{i}", 0.3, (L2 / 2, 0.0), 0.3 * L2**2 / 12, L2),
            TreeLink(f"tip_{i}"),
        ]
        joints += [
            TreeJoint(f"mot{i}", "revolute", "base", f"proximal_{i}", base, t1),
            TreeJoint(f"free{i}", "revolute", f"proximal_{i}", f"distal_{i}", (L1, 0.0), t2),
            TreeJoint(f"tip_{i}_joint", "fixed", f"distal_{i}", f"tip_{i}", (L2, 0.0)),
        ]
    links.append(TreeLink("effector"))
    joints.append(TreeJoint("effector_joint", "fixed", "distal_1", "effector", (L2, 0.0)))
    return tree_urdf("fivebar_epr", links, joints, "planar five-bar fixture (tests)")


EPR_YAML = "closed_loop: [['tip_1', 'tip_2']]\ntype: ['3d']\nname_mot: ['mot']\n"


def _folder(tmp_path, yaml_text=EPR_YAML, urdf=None, name="fivebar_epr"):
    d = tmp_path / name
    d.mkdir()
    (d / "robot.urdf").write_text(urdf if urdf is not None else _fivebar_urdf())
    (d / "robot.yaml").write_text(yaml_text)
    return d


def test_a_bare_epr_folder_opens_with_the_defaults(tmp_path):
    mm = rmin_pin.load(_folder(tmp_path))
    m = mm.mechanism
    assert m.name == "fivebar_epr" and m.actuated == ("mot1", "mot2")
    assert m.output.kind == "point" and m.output.frame == "effector"
    assert [(c.frame1, c.frame2, c.type) for c in m.closures] == [
        ("tip_1", "tip_2", "planar_point")
    ]
    assert m.torsion_springs == () and m.linear_springs == () and m.stops == ()
    assert math.isinf(m.motor_torque_limit) and m.gravity == 9.81
    # home: the URDF's zero configuration, closed, output at the effector
    np.testing.assert_allclose(m.home.output, HOME, atol=1e-12)
    np.testing.assert_allclose(mm.home_equilibrium.q, 0.0, atol=1e-9)
    # working mode: each elbow on its home side (leg 1 clockwise, leg 2 counter-clockwise)
    labels = {(o.a, o.b, o.c) for o in m.working_mode.orientations}
    assert labels == {("tip_1", "mot1", "free1"), ("mot2", "tip_2", "free2")}
    # the inverse model elsewhere matches the closed form, and the other assembly mode
    # (an elbow flipped) is a working-mode violation
    target = (-0.03, -0.33)
    eq = inverse_gsm(mm, target, guess=mm.home_equilibrium)
    t11, _ = _angles(A1, False, target)
    t21, _ = _angles(A2, True, target)
    t11_flip, t12_flip = _angles(A1, True, target)
    a0 = np.array([_angles(A1, False)[0], _angles(A2, True)[0]])  # the URDF's zero offsets
    np.testing.assert_allclose(eq.qa + a0, [t11, t21], atol=1e-10)
    q = eq.q.copy()
    q[mm.joint_names.index("mot1")] = t11_flip - a0[0]
    q[mm.joint_names.index("free1")] = t12_flip - _angles(A1, False)[1]
    mm.kinematics(q)
    np.testing.assert_allclose(mm.closure(q)[0], 0.0, atol=1e-12)  # still closed
    assert mm.working_mode_violations(q) == ("cross2(mot1-tip_1, free1-tip_1) > 0",)


def test_the_bare_folder_round_trips_through_rmin_pin_urdf_files(tmp_path):
    from rmin_pin.mechanism.files import read_mechanism, write_mechanism

    mm = rmin_pin.load(_folder(tmp_path))
    write_mechanism(mm.mechanism, tmp_path / "out")
    again = read_mechanism(tmp_path / "out")
    assert again.mechanism_hash == mm.mechanism.mechanism_hash


@pytest.mark.parametrize(
    ("yaml_text", "urdf_edit", "message"),
    [
        (
            "closed_loop: [['tip_1', 'tip_2']]\ntype: ['6d']\nname_mot: ['mot']\n",
            None,
            "the loops leave 1 degree(s) of freedom for 2 motors",
        ),
        (
            "closed_loop: [['tip_1', 'tip_2']]\ntype: ['3d']\nname_mot: ['nothing']\n",
            None,
            "selects the joints []",
        ),
        (
            EPR_YAML + "joint_name: ['free1']\njoint_type: ['SPHERICAL']\n",
            None,
            "joint_type turns joint 'free1' into a SPHERICAL joint",
        ),
        (EPR_YAML + "extra: 1\n", None, "unknown keys ['extra']"),
        (EPR_YAML, ('"effector"', '"hand"'), "no end-effector frame"),
    ],
)
def test_a_bare_epr_folder_is_refused_in_one_line(tmp_path, yaml_text, urdf_edit, message):
    urdf = _fivebar_urdf()
    if urdf_edit is not None:
        urdf = urdf.replace(*urdf_edit)
    with pytest.raises(ModelError, match=None) as err:
        rmin_pin.load(_folder(tmp_path, yaml_text, urdf))
    text = str(err.value)
    assert message in text and "\n" not in text, text


def test_a_non_planar_tree_is_refused_naming_the_joint(tmp_path):
    urdf = _fivebar_urdf()
    i = urdf.index('<axis xyz="0.0 -1.0 0.0"', urdf.index('name="free2"'))
    urdf = urdf[:i] + '<axis xyz="0.6 -0.8 0.0"' + urdf[i + len('<axis xyz="0.0 -1.0 0.0"') :]
    with pytest.raises(ModelError, match="not a planar mechanism: revolute joint 'free2'"):
        rmin_pin.load(_folder(tmp_path, urdf=urdf))


def _turned_frames(urdf: str) -> str:
    """The same tree with every link frame turned by C = R_x(pi/2), as a CAD export
    writes it (revolute axes along the frames' z): origins, axes and inertials
    re-expressed, the world placement of every body unchanged."""
    import xml.etree.ElementTree as ET

    import pinocchio as pin

    C = pin.rpy.rpyToMatrix(math.pi / 2, 0.0, 0.0)
    root = ET.fromstring(urdf)

    def vec(el, key, default="0 0 0"):
        return np.array([float(v) for v in el.get(key, default).split()])

    def put(el, key, v):
        el.set(key, " ".join(repr(float(x)) for x in v))

    for joint in root.iter("joint"):
        o = joint.find("origin")
        R = pin.rpy.rpyToMatrix(*vec(o, "rpy"))
        t = vec(o, "xyz")
        moving_parent = joint.find("parent").get("link") != "base"
        Rp = C.T if moving_parent else np.eye(3)
        put(o, "xyz", Rp @ t)
        put(o, "rpy", pin.rpy.matrixToRpy(Rp @ R @ C))
        axis = joint.find("axis")
        if axis is not None:
            put(axis, "xyz", np.round(C.T @ vec(axis, "xyz"), 12) + 0.0)
    for link in root.iter("link"):
        for tag in ("inertial", "visual", "collision"):
            for el in link.findall(tag):
                o = el.find("origin")
                if o is None:
                    continue
                R = pin.rpy.rpyToMatrix(*vec(o, "rpy"))
                put(o, "xyz", C.T @ vec(o, "xyz"))
                put(o, "rpy", pin.rpy.matrixToRpy(C.T @ R))
    return ET.tostring(root, encoding="unicode")


def test_turned_joint_frames_give_the_same_mechanism(tmp_path):
    """A CAD-like URDF (every frame turned, axes along z) of the same five-bar: the
    kernel against Pinocchio on it (1e-12), and the same equilibria as the plain one."""
    from rmin_pin.mechanism.gsm import kkt_point, kkt_point_pinocchio

    plain = rmin_pin.load(_folder(tmp_path))
    turned_urdf = _turned_frames(_fivebar_urdf())
    assert turned_urdf.count('<axis xyz="0.0 0.0 1.0"') == 4
    turned = rmin_pin.load(_folder(tmp_path, urdf=turned_urdf, name="turned"))
    rng = np.random.default_rng(7)
    q = rng.normal(size=turned.n) * 0.3
    lam = rng.normal(size=turned.m)
    a, b = kkt_point(turned, q, lam), kkt_point_pinocchio(turned, q, lam)
    for x, y in [
        (a.grad, b.grad),
        (a.hessian, b.hessian),
        (a.phi, b.phi),
        (a.jacobian, b.jacobian),
        (a.y, b.y),
        (a.output_jacobian, b.output_jacobian),
    ]:
        np.testing.assert_allclose(x, y, atol=1e-12)
    for target in [HOME, (-0.03, -0.33), (0.06, -0.28)]:
        e1 = inverse_gsm(plain, target, guess=plain.home_equilibrium)
        e2 = inverse_gsm(turned, target, guess=turned.home_equilibrium)
        np.testing.assert_allclose(e2.q, e1.q, atol=1e-12)
        np.testing.assert_allclose(e2.motor_torques, e1.motor_torques, atol=1e-12)
