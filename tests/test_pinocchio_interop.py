"""Pinocchio at home (issue 25, item 9): the closures as Pinocchio's own vectors, the
proximal settings that solve them, the spring Pinocchio lacks; plain
``pin.constraintDynamics`` gives the accelerations of the package's reduced model."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import rmin_pin
from rmin_pin.dynamics import reduced as dyn

ROOT = Path(__file__).resolve().parents[1]
MOTORS = ("q11", "q21")


def _plain_pinocchio(robot, q, v, tau_motors, data):
    """The recipe of docs/pinocchio.md: Pinocchio's calls only, plus the spring force."""
    tau = robot.spring_force(q)
    tau[[robot.coordinate_names.index(j) for j in MOTORS]] += tau_motors
    return pin.constraintDynamics(robot.model, data, q, v, tau, robot.constraint_models,
                                  robot.constraint_datas, robot.proximal_settings())


@pytest.mark.parametrize("name", ["rmin", "rmin_plus", "fivebar"])
def test_plain_constraint_dynamics_gives_the_reduced_models_accelerations(name):
    robot = rmin_pin.load(name)
    assert isinstance(robot.constraint_models, pin.StdVec_RigidConstraintModel)
    assert isinstance(robot.constraint_datas, pin.StdVec_RigidConstraintData)
    assert len(robot.constraint_models) == len(robot.constraint_datas) == (
        2 if robot.layout.has_unactuated else 1)
    data = robot.model.createData()
    pin.initConstraintDynamics(robot.model, data, robot.constraint_models,
                               robot.constraint_datas)
    rng = np.random.default_rng(7)
    worst = scale = 0.0
    for qg, dqg in dyn.sample_working_mode_states(robot, 8):
        rd = rmin_pin.reduced_dynamics(robot, qg, dqg)  # Eq. (19): CRBA, RNEA, the chart
        tau = rng.uniform(-10.0, 10.0, 2)
        ddq = _plain_pinocchio(robot, rd.q, rd.dq, tau, data)
        ref = rd.forward_dynamics(tau)
        worst = max(worst, np.abs(ddq[rd.generalized_index] - ref).max())
        scale = max(scale, np.abs(ref).max())
    assert scale > 10.0 and worst < 1e-10, (worst, scale)


def test_default_proximal_settings_fail_where_the_robots_succeed():
    """The trap the robot's settings avoid: Pinocchio's defaults give NaN here."""
    robot = rmin_pin.load("rmin")
    eq = rmin_pin.forward_geometrico_static(robot, [-2.2532, -0.8884])
    data = robot.model.createData()
    pin.initConstraintDynamics(robot.model, data, robot.constraint_models,
                               robot.constraint_datas)
    v = np.zeros(robot.model.nv)
    tau = robot.spring_force(eq.q)
    bad = pin.constraintDynamics(robot.model, data, eq.q, v, tau, robot.constraint_models,
                                 robot.constraint_datas, pin.ProximalSettings())
    good = _plain_pinocchio(robot, eq.q, v, np.zeros(2), data)
    assert np.isnan(bad).any() and np.isfinite(good).all()
    settings = robot.proximal_settings()
    assert settings.mu > 0 and settings.max_iter >= 10


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_spring_force_is_minus_the_derivative_of_the_spring_energy(name):
    robot = rmin_pin.load(name)
    eq = rmin_pin.forward_geometrico_static(robot, [-2.2532, -0.8884])
    f = robot.spring_force(eq.q)
    h = 1e-6
    fd = np.zeros(robot.nq)
    for k in range(robot.nq):
        dq = np.zeros(robot.nq)
        dq[k] = h
        fd[k] = -(robot.spring_energy(eq.q + dq) - robot.spring_energy(eq.q - dq)) / (2 * h)
    np.testing.assert_allclose(f, fd, atol=1e-7)
    assert (np.abs(f).max() > 1.0) == robot.layout.has_unactuated


def test_the_documented_recipe_runs_and_holds_the_equilibrium():
    """The Python block of docs/pinocchio.md, run as written: the equilibrium that the
    statics (a different model: the KKT system (4)) finds is held, ddq ~ 0."""
    page = (ROOT / "docs" / "pinocchio.md").read_text()
    code = re.search(r"```python\n(.*?)```", page, re.S).group(1)
    scope: dict = {}
    exec(compile(code, "docs/pinocchio.md", "exec"), scope)  # noqa: S102 - our own docs
    assert np.abs(scope["ddq"]).max() < 1e-8
    assert "StdVec_RigidConstraintModel" in page and "spring_force" in page
    readme = (ROOT / "urdf" / "README.md").read_text()  # the spring beside the URDF
    assert "preload_spring" in readme and "rho" in readme
