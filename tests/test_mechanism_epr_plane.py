"""Example-parallel-robots folders of another plane, with welds (``'6d'``) and point
contacts (``'3d'``), open as mechanisms of (x, z) (:mod:`rmin_pin.mechanism.epr_plane`).

The fixtures are five-bars written here in the convention's form (URDF + ``robot.yaml``,
closed at the URDF's zero configuration, as a CAD export is): in (x, z), and the same
tree turned as a whole by a rotation about z (a vertical plane: y-z for 90°) or about x
(the horizontal plane). The second computation: the same five-bar loaded in (x, z),
where no plane map is needed, and Pinocchio's own kinematics of the *original* URDF
(frames' placements) for the closure residual at the solutions.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

import rmin_pin
from rmin_pin.errors import ModelError
from rmin_pin.mechanism.epr_plane import plane_map
from rmin_pin.mechanism.gsm import forward_gsm, inverse_gsm, kkt_point, kkt_point_pinocchio
from rmin_pin.mechanism.urdf_writer import TreeJoint, TreeLink, tree_urdf
from tests.test_mechanism_epr import A1, A2, HOME, L1, L2, _angles

TARGETS = [HOME, (-0.03, -0.33), (0.06, -0.28)]


def _fivebar(closure: str, pivot_mass: float = 0.0) -> tuple[str, str]:
    """URDF and ``robot.yaml`` of a five-bar of (x, z) closed at q = 0 at ``HOME``.

    ``"3d"``: frames ``tip_1``, ``tip_2`` at the distal tips, a point contact (``tip_1``
    carries ``pivot_mass`` as a point mass); ``"3dpin"``: the same contact on a pivot
    joint ``pin_1`` (its body of ``pivot_mass`` on its axis, with inertia); ``"6d"``: a
    pivot joint ``pin_1`` at the tip of leg 1, its massless body welded to ``tip_2``;
    ``"6d2"``: a pivot on each tip (``pin_1``, ``pin_2``, bodies of ``pivot_mass / 2``
    each on their axis, with inertia), the two bodies welded (as ``5bar_linkage`` of
    example-parallel-robots).
    """
    links, joints, abs_distal = [], [], []
    for i, (base, ccw) in enumerate(((A1, False), (A2, True)), start=1):
        t1, t2 = _angles(base, ccw)
        abs_distal.append(t1 + t2)
        links += [
            TreeLink(f"proximal_{i}", 0.5, (L1 / 2, 0.0), 0.5 * L1**2 / 12, L1),
            TreeLink(f"distal_{i}", 0.3, (L2 / 2, 0.0), 0.3 * L2**2 / 12, L2),
        ]
        joints += [
            TreeJoint(f"mot{i}", "revolute", "base", f"proximal_{i}", base, t1),
            TreeJoint(f"free{i}", "revolute", f"proximal_{i}", f"distal_{i}", (L1, 0.0), t2),
        ]
    turn = abs_distal[0] - abs_distal[1]  # leg 2's tip frame aligned with leg 1's at q = 0
    if closure == "3d":
        links += [TreeLink("tip_1", pivot_mass), TreeLink("tip_2")]
        joints += [
            TreeJoint("tip_1_joint", "fixed", "distal_1", "tip_1", (L2, 0.0)),
            TreeJoint("tip_2_joint", "fixed", "distal_2", "tip_2", (L2, 0.0)),
        ]
        pair = ("tip_1", "tip_2")
    elif closure == "3dpin":
        links += [TreeLink("pivot_1", pivot_mass, (0.0, 0.0), 2e-5), TreeLink("tip_2")]
        joints += [
            TreeJoint("pin_1", "revolute", "distal_1", "pivot_1", (L2, 0.0)),
            TreeJoint("tip_2_joint", "fixed", "distal_2", "tip_2", (L2, 0.0)),
        ]
        pair = ("pivot_1", "tip_2")
    elif closure == "6d":
        links += [TreeLink("pivot_1"), TreeLink("tip_2")]
        joints += [
            TreeJoint("pin_1", "revolute", "distal_1", "pivot_1", (L2, 0.0)),
            TreeJoint("tip_2_joint", "fixed", "distal_2", "tip_2", (L2, 0.0), turn),
        ]
        pair = ("pivot_1", "tip_2")
    else:
        links += [
            TreeLink("pivot_1", pivot_mass / 2, (0.0, 0.0), 2e-5),
            TreeLink("pivot_2", pivot_mass / 2, (0.0, 0.0), 3e-5),
        ]
        joints += [
            TreeJoint("pin_1", "revolute", "distal_1", "pivot_1", (L2, 0.0)),
            TreeJoint("pin_2", "revolute", "distal_2", "pivot_2", (L2, 0.0), turn),
        ]
        pair = ("pivot_1", "pivot_2")
    links.append(TreeLink("effector"))
    joints.append(TreeJoint("effector_joint", "fixed", "distal_1", "effector", (L2, 0.0)))
    urdf = tree_urdf("fivebar", links, joints, "planar five-bar fixture (tests)")
    kind = "6d" if closure.startswith("6d") else "3d"
    yaml_text = f"closed_loop: [{list(pair)}]\ntype: ['{kind}']\nname_mot: ['mot1', 'mot2']\n"
    return urdf, yaml_text


def _turned(urdf: str, rpy: tuple[float, float, float]) -> str:
    """The whole tree under a new root turned by ``rpy``."""
    head = (
        '<link name="world"/><joint name="turn" type="fixed"><parent link="world"/>'
        f'<child link="base"/><origin xyz="0 0 0" rpy="{rpy[0]!r} {rpy[1]!r} {rpy[2]!r}"/>'
        "</joint>"
    )
    return urdf.replace("</robot>", head + "</robot>")


def _folder(tmp_path, name: str, urdf: str, yaml_text: str):
    d = tmp_path / name
    d.mkdir()
    (d / "robot.urdf").write_text(urdf)
    (d / "robot.yaml").write_text(yaml_text)
    return d


def _to_package(mm, turn: np.ndarray, xz) -> np.ndarray:
    """A point of the unturned (x, z) five-bar in the package coordinates of ``mm``."""
    pm = plane_map(mm.mechanism.urdf)
    R = np.eye(3) if pm is None else pm.matrix
    p = R @ turn @ np.array([xz[0], 0.0, xz[1]])
    assert abs(p[1]) < 1e-12  # the plane maps to (x, z)
    return p[[0, 2]]


def _original_residual(urdf: str, mm, q: np.ndarray, pair, weld: bool) -> float:
    """The closure gap of ``pair`` at the mechanism's ``q``, by Pinocchio on the
    original URDF (locked joints at 0): position [m] and, for a weld, orientation [rad]."""
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    qo = np.zeros(model.nq)
    for j in range(1, model.njoints):
        name = model.names[j]
        if name in mm.joint_names:
            qo[model.joints[j].idx_q] = q[mm.joint_names.index(name)]
    pin.forwardKinematics(model, data, qo)
    pin.updateFramePlacements(model, data)
    a, b = (data.oMf[model.getFrameId(f)] for f in pair)
    gap = float(np.linalg.norm(a.translation - b.translation))
    if weld:
        gap = max(gap, float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation))))
    return gap


PLANES = {
    "y-z": (0.0, 0.0, math.pi / 2),
    "vertical 150°": (0.0, 0.0, math.radians(150.0)),
    "horizontal": (math.pi / 2, 0.0, 0.0),
}


@pytest.mark.parametrize("closure", ["3d", "6d", "6d2"])
@pytest.mark.parametrize("plane", list(PLANES))
def test_a_turned_five_bar_gives_the_gsm_of_the_same_five_bar_in_xz(tmp_path, closure, plane):
    urdf, yaml_text = _fivebar(closure, pivot_mass=0.1 if closure == "6d2" else 0.0)
    rpy = PLANES[plane]
    turned_urdf = _turned(urdf, rpy)
    flat = rmin_pin.load(_folder(tmp_path, "flat", urdf, yaml_text))
    turned = rmin_pin.load(_folder(tmp_path, "turned", turned_urdf, yaml_text))
    assert plane_map(flat.mechanism.urdf) is None or closure == "6d2"  # (x, z): no turn
    pm = plane_map(turned.mechanism.urdf)
    assert pm is not None
    if plane == "horizontal":  # gravity normal to the plane does no work
        assert turned.mechanism.gravity == 0.0
        flat = rmin_pin.load(dataclasses.replace(flat.mechanism, gravity=0.0))
    else:
        assert turned.mechanism.gravity == pytest.approx(9.81, abs=1e-12)
    assert pm.locked == (("pin_2",) if closure == "6d2" else ())
    assert turned.m == (3 if closure.startswith("6d") else 2)
    T = pin.rpy.rpyToMatrix(*rpy)
    pair = [p.strip("[]' ") for p in yaml_text.split("\n")[0].split(":")[1].split(",")]
    for target in TARGETS:
        e1 = inverse_gsm(flat, target, guess=flat.home_equilibrium)
        e2 = inverse_gsm(turned, _to_package(turned, T, target), guess=turned.home_equilibrium)
        np.testing.assert_allclose(e2.qa, e1.qa, atol=1e-12)
        np.testing.assert_allclose(e2.motor_torques, e1.motor_torques, atol=1e-12)
        assert e1.stable and e2.stable
        for name in flat.joint_names:
            i, k = flat.joint_names.index(name), turned.joint_names.index(name)
            assert abs(e2.q[k] - e1.q[i]) < 1e-12, name
        # the closure at the solution, by Pinocchio on the original (turned) URDF
        assert _original_residual(turned_urdf, turned, e2.q, pair, closure != "3d") < 1e-12
        # forward model at those motor angles: the output, mapped
        f2 = forward_gsm(turned, e2.qa, guess=e2)
        np.testing.assert_allclose(f2.output, _to_package(turned, T, target), atol=1e-12)


@pytest.mark.parametrize("closure", ["6d2", "3dpin"])
def test_an_idle_pivot_equals_a_point_contact_with_the_pivot_mass(tmp_path, closure):
    """The idle pivot locked: statics and reduced dynamics of the two-pivot weld (and of
    a point contact on a pivot) equal those of a point contact carrying the pivots'
    mass as a point (to 1e-12)."""
    from rmin_pin.mechanism.dynamics import independent_coordinates, mechanism_reduced_dynamics

    point = rmin_pin.load(_folder(tmp_path, "point", *_fivebar("3d", pivot_mass=0.1)))
    weld = rmin_pin.load(_folder(tmp_path, "weld", *_fivebar(closure, pivot_mass=0.1)))
    pm = plane_map(weld.mechanism.urdf)
    assert pm is not None and pm.locked == ("pin_2" if closure == "6d2" else "pin_1",)
    for target in TARGETS:
        e1 = inverse_gsm(point, target, guess=point.home_equilibrium)
        e2 = inverse_gsm(weld, target, guess=weld.home_equilibrium)
        np.testing.assert_allclose(e2.motor_torques, e1.motor_torques, atol=1e-12)
        np.testing.assert_allclose(e2.qa, e1.qa, atol=1e-12)
    # reduced dynamics in the motor coordinates at home, with rates
    c1 = independent_coordinates(point, point.home_equilibrium.q)
    c2 = independent_coordinates(weld, weld.home_equilibrium.q)
    qd = np.array([0.3, -0.7])
    d1 = mechanism_reduced_dynamics(point, c1, point.home_equilibrium.q, qd)
    d2 = mechanism_reduced_dynamics(weld, c2, weld.home_equilibrium.q, qd)
    assert c1.names == c2.names == ("mot1", "mot2")
    np.testing.assert_allclose(d2.M, d1.M, atol=1e-12)
    np.testing.assert_allclose(d2.c, d1.c, atol=1e-12)


def test_the_weld_rows_of_the_kernel_equal_pinocchios(tmp_path):
    turned = rmin_pin.load(
        _folder(tmp_path, "w", _turned(_fivebar("6d")[0], PLANES["y-z"]), _fivebar("6d")[1])
    )
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.normal(size=turned.n)
        lam = rng.normal(size=turned.m)
        a, b = kkt_point(turned, q, lam), kkt_point_pinocchio(turned, q, lam)
        for x, y in [
            (a.grad, b.grad),
            (a.hessian, b.hessian),
            (a.phi, b.phi),
            (a.jacobian, b.jacobian),
        ]:
            np.testing.assert_allclose(x, y, atol=1e-12)


def test_a_continuous_joint_and_a_fixed_replacement_open(tmp_path):
    urdf, yaml_text = _fivebar("6d")
    base = rmin_pin.load(_folder(tmp_path, "base", urdf, yaml_text))
    i = urdf.index('type="revolute"', urdf.index('name="free1"') - 30)
    cont = urdf[:i] + 'type="continuous"' + urdf[i + len('type="revolute"') :]
    # an extra revolute joint on the effector, locked by the convention's FIXED
    extra = cont.replace(
        'name="effector_joint" type="fixed"', 'name="effector_joint" type="revolute"'
    )
    fixed_yaml = yaml_text + "joint_name: ['effector_joint']\njoint_type: ['FIXED']\n"
    mm = rmin_pin.load(_folder(tmp_path, "cont", extra, fixed_yaml))
    pm = plane_map(mm.mechanism.urdf)
    assert pm is not None and pm.unbounded == ("free1",) and pm.locked == ("effector_joint",)
    e1 = inverse_gsm(base, TARGETS[1], guess=base.home_equilibrium)
    e2 = inverse_gsm(mm, TARGETS[1], guess=mm.home_equilibrium)
    np.testing.assert_allclose(e2.q, e1.q, atol=1e-12)
    np.testing.assert_allclose(e2.motor_torques, e1.motor_torques, atol=1e-12)


def _tilt_axis(urdf: str, joint: str) -> str:
    i = urdf.index('<axis xyz="0.0 -1.0 0.0"', urdf.index(f'name="{joint}"'))
    return urdf[:i] + '<axis xyz="0.6 -0.8 0.0"' + urdf[i + len('<axis xyz="0.0 -1.0 0.0"') :]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (  # a joint out of the plane
            lambda u, y: (_turned(_tilt_axis(u, "free2"), PLANES["y-z"]), y),
            (
                "not a planar mechanism: revolute joint 'free2' has axis",
                "out of the plane normal to [1.0, 0.0, 0.0] of the 4 revolute joints 'mot1'",
            ),
        ),
        (  # malformed YAML
            lambda u, y: (u, "closed_loop: [['pivot_1', 'tip_2']\ntype: [6d]\n"),
            "not YAML",
        ),
        (lambda u, y: (u, "closed_loop: [['pivot_1', 'tip_2']]\n"), "missing key 'name_mot'"),
        (lambda u, y: (u, y.replace("'6d'", "'4d'")), "got ['4d']"),
        (
            lambda u, y: (u, y.replace("pivot_1", "nowhere")),
            "closed_loop frame 'nowhere' is not in the URDF",
        ),
        (  # the closure frames apart across the plane
            lambda u, y: (
                u.replace(
                    '<origin xyz="0.25 0.0 0.0" rpy="0.0 -',
                    '<origin xyz="0.25 0.05 0.0" rpy="0.0 -',
                    1,
                ),
                y,
            ),
            "0.05 m apart across the plane of motion",
        ),
        (  # a mimic joint
            lambda u, y: (
                u.replace(
                    'name="pin_1" type="revolute">',
                    'name="pin_1" type="revolute"><mimic joint="free1" multiplier="2"/>',
                ),
                y,
            ),
            "joint 'pin_1' mimics 'free1'",
        ),
        (
            lambda u, y: (u, y + "joint_name: ['pin_1']\njoint_type: ['SPHERICAL']\n"),
            "joint_type turns joint 'pin_1' into a SPHERICAL joint",
        ),
    ],
)
def test_a_bad_folder_is_refused_in_one_line(tmp_path, edit, message):
    urdf, yaml_text = edit(*_fivebar("6d"))
    with pytest.raises(ModelError) as err:
        rmin_pin.load(_folder(tmp_path, "bad", urdf, yaml_text))
    text = str(err.value)
    for part in (message,) if isinstance(message, str) else message:
        assert part in text and "\n" not in text, text


def test_the_cli_opens_a_y_z_folder(tmp_path, capsys):
    import json

    from rmin_pin.cli import main

    urdf, yaml_text = _fivebar("6d2", pivot_mass=0.1)
    folder = _folder(tmp_path, "yz", _turned(urdf, PLANES["y-z"]), yaml_text)
    mm = rmin_pin.load(folder)
    target = _to_package(mm, pin.rpy.rpyToMatrix(*PLANES["y-z"]), TARGETS[1])
    assert main(["gsm", "--mechanism", str(folder), "--p", *map(repr, target.tolist())]) == 0
    printed = json.loads(capsys.readouterr().out)
    eq = inverse_gsm(mm, target, guess=mm.home_equilibrium)
    np.testing.assert_allclose(printed["motor_torques"], eq.motor_torques, rtol=1e-12)
    ws = tmp_path / "ws"
    argv = ["workspace", "--mechanism", str(folder), "--resolution", "0.02", "--out", str(ws)]
    assert main(argv) == 0
    assert any(ws.iterdir())


@pytest.mark.parametrize("cad", [False, True])
@pytest.mark.parametrize("closure", ["6d", "6d2"])
def test_the_mjcf_of_a_y_z_weld_holds_the_equilibrium_in_mujoco(tmp_path, closure, cad):
    """MuJoCo's model of the turned five-bar with a weld (``cad``: every joint frame
    turned, axes along the frames' z, as a CAD export writes them): Pinocchio's mass
    matrix, and at the core's equilibrium the welded sites coincide (position and
    orientation) and the motor torques, gravity and the weld's forces balance (f in the
    range of the weld's Jacobian), and not with other torques."""
    mujoco = pytest.importorskip("mujoco")
    from rmin_pin.mechanism.mjcf import mechanism_mjcf
    from tests.test_mechanism_epr import _turned_frames

    urdf, yaml_text = _fivebar(closure, pivot_mass=0.1)
    if cad:
        urdf = _turned_frames(urdf)
    mm = rmin_pin.load(_folder(tmp_path, "yz", _turned(urdf, PLANES["y-z"]), yaml_text))
    m = mujoco.MjModel.from_xml_string(mechanism_mjcf(mm))
    order = np.array([m.jnt_qposadr[m.joint(n).id] for n in mm.joint_names])
    target = _to_package(mm, pin.rpy.rpyToMatrix(*PLANES["y-z"]), TARGETS[2])
    eq = inverse_gsm(mm, target, guess=mm.home_equilibrium, tol=1e-12)
    d = mujoco.MjData(m)
    d.qpos[order] = eq.q
    d.ctrl[:] = eq.motor_torques
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M) if not hasattr(d, "qM") else mujoco.mj_fullM(m, M, d.qM)
    M_pin = pin.crba(mm.model, mm.data, eq.q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    np.testing.assert_allclose(M[np.ix_(order, order)], M_pin, atol=1e-10 * np.abs(M_pin).max())
    s1, s2 = m.eq_obj1id[0], m.eq_obj2id[0]
    assert m.eq_type[0] == mujoco.mjtEq.mjEQ_WELD
    assert np.abs(d.site_xpos[s1] - d.site_xpos[s2]).max() < 1e-11
    assert np.abs(d.site_xmat[s1] - d.site_xmat[s2]).max() < 1e-11
    jp, jr = np.zeros((2, 3, m.nv)), np.zeros((2, 3, m.nv))
    for k, s in enumerate((s1, s2)):
        mujoco.mj_jacSite(m, d, jp[k], jr[k], s)
    J = np.vstack([(jp[0] - jp[1])[[0, 2]], (jr[0] - jr[1])[[1]]])
    for tau, balanced in ((eq.motor_torques, True), (eq.motor_torques + 0.05, False)):
        d.ctrl[:] = tau
        mujoco.mj_forward(m, d)
        f = d.qfrc_actuator + d.qfrc_passive - d.qfrc_bias
        lam = np.linalg.lstsq(J.T, -f, rcond=None)[0]
        gap = np.abs(f + J.T @ lam).max()
        assert (gap < 1e-9 * np.abs(f).max()) if balanced else (gap > 1e-3), gap


def test_an_opened_y_z_folder_round_trips_through_rmin_pin_files(tmp_path):
    from rmin_pin.mechanism.files import read_mechanism, write_mechanism

    urdf, yaml_text = _fivebar("6d2", pivot_mass=0.1)
    mm = rmin_pin.load(_folder(tmp_path, "yz", _turned(urdf, PLANES["y-z"]), yaml_text))
    write_mechanism(mm.mechanism, tmp_path / "out")
    assert "type: [6d]" in (tmp_path / "out" / "yz.yaml").read_text()
    again = read_mechanism(tmp_path / "out")
    assert again.mechanism_hash == mm.mechanism.mechanism_hash
    assert plane_map(again.urdf) == plane_map(mm.mechanism.urdf)
