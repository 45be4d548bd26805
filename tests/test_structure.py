"""The one structure object (``robot.layout``): every layer decides by data, not by kind.

* the scan: no ``underactuated`` / ``has_preload_bar`` / ``preload is None`` branch in
  ``src/rmin_pin`` outside the family generators (``robots/``, ``mechanism/builtins.py``),
  and the scan finds one that is added back;
* designs that differ from the built-ins by data only (R-Min with a zero preload
  stiffness, a re-dimensioned five-bar) and a structure with torsion springs (data of
  the sidecar) keep working, each checked against a second computation written apart:
  finite differences of the potential energy and of the closure on the equilibria,
  the Lagrange model's reduced mass matrix, a closed-form five-bar closure, SLSQP.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize

import rmin_pin
from rmin_pin.core.layout import LinearSpring, TorsionSpring
from rmin_pin.core.robot import Robot
from rmin_pin.dynamics import lagrange as lg
from rmin_pin.dynamics import reduced as dyn
from rmin_pin.robots.keys import with_overrides
from rmin_pin.robots.urdf import closure_sidecar
from rmin_pin.statics.solver import planar_kkt

SRC = Path(rmin_pin.__file__).parent
#: The family generators: the only modules that may know a robot's kind.
GENERATORS = ("robots/", "mechanism/builtins.py")
KIND_BRANCH = re.compile(r"underactuated|has_preload_bar|preload is None")
#: The Lagrange oracle (a second model written apart, one symbolic model per family)
#: chooses its own equations from the design: ``preload is None`` only.
ORACLE = ("dynamics/lagrange/",)


def kind_branches(root: Path) -> list[str]:
    """Lines of ``root``'s modules that test a robot's kind, outside the generators."""
    hits = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith(GENERATORS):
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            match = KIND_BRANCH.search(line)
            if match and not (rel.startswith(ORACLE) and match.group() == "preload is None"):
                hits.append(f"{rel}:{i}: {line.strip()}")
    return hits


def test_no_kind_branch_below_the_family_generators():
    assert kind_branches(SRC) == []


def test_the_scan_finds_a_kind_branch_added_back(tmp_path):
    (tmp_path / "statics").mkdir()
    (tmp_path / "robots").mkdir()
    (tmp_path / "dynamics" / "lagrange").mkdir(parents=True)
    (tmp_path / "statics" / "a.py").write_text(
        "x = 1\nif robot.underactuated:\n    pass\nif layout.has_preload_bar:\n    pass\n"
    )
    (tmp_path / "statics" / "b.py").write_text("if params.preload is None:\n    pass\n")
    (tmp_path / "robots" / "gen.py").write_text("if params.is_underactuated:\n    pass\n")
    (tmp_path / "dynamics" / "lagrange" / "o.py").write_text("if params.preload is None: 0\n")
    hits = kind_branches(tmp_path)
    where = [h.split(": ")[0] for h in hits]
    assert where == ["statics/a.py:2", "statics/a.py:4", "statics/b.py:1"]


# ------------------------------------------------------------ designs by data
def _paper_residuals(robot: Robot, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``U`` and ``phi = [T1 - p; T2 - p]`` differentiated by central differences in
    paper coordinates (the energy and the named points only): ``(dU/dx, dphi/dx)``."""

    def energy(y):
        return robot.potential_energy(robot.tree_configuration(y))

    def phi(y):
        q = robot.tree_configuration(y)
        return np.concatenate([robot.point("T1", q) - y[-2:], robot.point("T2", q) - y[-2:]])

    h = 1e-6
    g = np.zeros(robot.n)
    J = np.zeros((4, robot.n))
    for i in range(robot.n):
        e = np.zeros(robot.n)
        e[i] = h
        g[i] = (energy(x + e) - energy(x - e)) / (2 * h)
        J[:, i] = (phi(x + e) - phi(x - e)) / (2 * h)
    return g, J


def _assert_equilibrium(robot: Robot, eq) -> None:
    """``eq`` closes the loop and is stationary on the closure manifold with the motors
    held (Eq. 2; the motor torques balance the rest): the finite-difference gradient of
    U is orthogonal to the closure's tangent space at fixed ``qa``."""
    x = eq.x
    g, J = _paper_residuals(robot, x)
    free = np.arange(2, robot.n)
    q = robot.tree_configuration(x)
    closure = np.concatenate([robot.point("T1", q) - x[-2:], robot.point("T2", q) - x[-2:]])
    assert np.abs(closure).max() < 1e-12
    Jf = J[:, free]
    _, s, vt = np.linalg.svd(Jf)
    Z = vt[int(np.sum(s > 1e-9)) :].T  # tangent space of the closure, qa fixed
    assert np.abs(Z.T @ g[free]).max(initial=0.0) < 1e-6 * max(1.0, np.abs(g).max())


def _rmin_zero_spring():
    return rmin_pin.load(with_overrides(rmin_pin.design_of("rmin"), {"spring.stiffness": 0.0}))


def _fivebar_redimensioned():
    design = with_overrides(
        rmin_pin.design_of("fivebar"),
        {"proximal.length": 0.3, "distal_1.length": 0.42, "base_half_width": 0.2},
        rescale=True,
    )
    return rmin_pin.load(design)


def test_a_zero_preload_stiffness_is_data():
    base, robot = rmin_pin.load("rmin"), _rmin_zero_spring()
    layout = robot.layout
    for field in ("actuated", "passive", "unactuated", "generalized", "dependent",
                  "dependent_tree", "distal_passive", "bar_index"):  # fmt: skip
        assert getattr(layout, field) == getattr(base.layout, field), field
    (spring,) = layout.springs
    assert isinstance(spring, LinearSpring) and spring.kt == 0.0
    q = robot.tree_configuration(rmin_pin.forward_geometrico_static(base, [-2.2, -0.9]).x)
    gravity = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    np.testing.assert_array_equal(robot.potential_gradient(q), gravity)  # no spring left
    eq = rmin_pin.inverse_geometrico_static(robot, [0.0, -0.5])
    _assert_equilibrium(robot, eq)
    eq = rmin_pin.forward_geometrico_static(robot, eq.qa, guess=eq)
    _assert_equilibrium(robot, eq)


def test_a_redimensioned_fivebar_is_data():
    base, robot = rmin_pin.load("fivebar"), _fivebar_redimensioned()
    assert robot.design_hash != base.design_hash
    assert robot.layout.generalized == base.layout.generalized == ("q11", "q21")
    assert robot.layout.springs == () and robot.layout.distal_passive == ()
    qa = np.array([-2.2, -0.9])
    eq = rmin_pin.forward_geometrico_static(robot, qa)
    # closed form (written here): P on both distal circles about the elbows
    d = robot.params
    b, (l11, l12), (l21, l22) = d.base_half_width, *((k.length for k in leg) for leg in d.legs)
    e1 = np.array([-b + l11 * math.cos(qa[0]), l11 * math.sin(qa[0])])
    e2 = np.array([b + l21 * math.cos(qa[1]), l21 * math.sin(qa[1])])
    assert abs(np.linalg.norm(eq.p - e1) - l12) < 1e-12
    assert abs(np.linalg.norm(eq.p - e2) - l22) < 1e-12
    _assert_equilibrium(robot, eq)
    # the reduced dynamics from the structure against the Lagrange model
    qg, dqg = eq.qa, np.array([0.3, -0.2])
    rd = dyn.reduced_dynamics(robot, qg, dqg)
    ref = lg.reduced_dynamics(robot.params, qg, dqg)
    np.testing.assert_allclose(rd.M, ref.M, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(rd.c, ref.c, rtol=1e-10, atol=1e-12)


def test_rmin_zero_spring_reduced_dynamics_against_lagrange():
    robot = _rmin_zero_spring()
    qg, dqg = np.array([-2.2532, -0.8884, 1.55, -1.55]), np.array([0.2, -0.1, 0.3, 0.1])
    rd = dyn.reduced_dynamics(robot, qg, dqg)
    ref = lg.reduced_dynamics(robot.params, qg, dqg)
    np.testing.assert_allclose(rd.M, ref.M, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(rd.c, ref.c, rtol=1e-10, atol=1e-12)


# ------------------------------------------------------------ torsion springs
K_TORSION = 2.0  # [N m/rad]


def _rmin_with_torsion() -> Robot:
    """R-Min whose sidecar adds torsion springs on q13, q23 (rest 0)."""
    params = rmin_pin.design_of("rmin")
    sidecar = closure_sidecar(params)
    sidecar["torsion_springs"] = [
        {"joint": "q13", "stiffness": K_TORSION, "rest": 0.0},
        {"joint": "q23", "stiffness": K_TORSION, "rest": 0.0},
    ]
    return Robot(params, sidecar=sidecar)


def test_torsion_springs_are_structure_data():
    base, robot = rmin_pin.load("rmin"), _rmin_with_torsion()
    assert [type(s) for s in robot.layout.springs] == [LinearSpring, TorsionSpring, TorsionSpring]
    assert planar_kkt(robot) is None  # the general assembly takes them
    q = robot.tree_configuration(rmin_pin.forward_geometrico_static(base, [-2.2, -0.9]).x)
    i13, i23 = (robot.coordinate_names.index(n) for n in ("q13", "q23"))
    extra = 0.5 * K_TORSION * (q[i13] ** 2 + q[i23] ** 2)
    assert robot.potential_energy(q) == pytest.approx(base.potential_energy(q) + extra, abs=1e-12)
    grad = base.potential_gradient(q)
    grad[[i13, i23]] += K_TORSION * q[[i13, i23]]
    np.testing.assert_allclose(robot.potential_gradient(q), grad, atol=1e-12)


def test_torsion_equilibrium_against_slsqp():
    robot = _rmin_with_torsion()
    qa = np.array([-2.2, -0.9])
    eq = rmin_pin.forward_geometrico_static(robot, qa)
    _assert_equilibrium(robot, eq)
    # SLSQP: minimise U over the closure manifold, qa fixed, from a perturbed start

    def energy(y):
        return robot.potential_energy(robot.tree_configuration(np.concatenate([qa, y])))

    def closure(y):
        x = np.concatenate([qa, y])
        q = robot.tree_configuration(x)
        return np.concatenate([robot.point("T1", q) - x[-2:], robot.point("T2", q) - x[-2:]])

    start = eq.x[2:] + 0.01 * np.array([1.0, -1.0, 1.0, -1.0, 0.0, 0.0])
    res = minimize(energy, start, method="SLSQP", constraints={"type": "eq", "fun": closure},
                   options={"ftol": 1e-14, "maxiter": 500})  # fmt: skip
    assert res.success
    np.testing.assert_allclose(res.x, eq.x[2:], atol=1e-5)
    free = rmin_pin.forward_geometrico_static(rmin_pin.load("rmin"), qa)
    assert np.abs(free.x - eq.x).max() > 1e-3  # the springs changed the equilibrium
