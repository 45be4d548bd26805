"""The approach starts from the settled closed loop (issue 27): the limit of a long rest."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import rmin_pin.impact.scenario.setting as setting
from rmin_pin.impact.scenario.approach import (
    _controller,
    _reference,
    approach_line,
    initial_qg,
    settle_controller,
)
from rmin_pin.impact.scenario.loop import closed_loop
from rmin_pin.impact.scenario.robot_model import RobotModelOptions
from rmin_pin.impact.scenario.run import ImpactScenario, ImpactSetup, simulate_impact


def _peak(s: ImpactScenario, start: str, monkeypatch) -> float:
    orig = setting.ImpactScenario.approach_settings
    monkeypatch.setattr(setting.ImpactScenario, "approach_settings",
                        lambda self: replace(orig(self), start=start))  # fmt: skip
    try:
        return simulate_impact(s).peak_force
    finally:
        monkeypatch.setattr(setting.ImpactScenario, "approach_settings", orig)


@pytest.mark.parametrize("robot", ["rmin", "fivebar"])
def test_the_settled_state_is_a_fixed_point_of_the_closed_loop(robot):
    """Half a second of rest from the settled state: nothing moves (the former start,
    integral at zero, moves R-Min's joints by ~1e-3 rad)."""
    s = ImpactScenario(robot, "Cp", "head", 1.0)
    setup = ImpactSetup(s)
    st = s.approach_settings()
    ref, _, _ = _reference(setup.robot, setup.config, 1.0, st.accel,
                           approach_line(setup.robot, setup.config))  # fmt: skip
    qg = initial_qg(setup.robot, ref)
    y0 = setup.plant.initial_state(qg)
    moved = {}
    for settled in (True, False):
        ctl = _controller(setup.robot, ref, st)
        assert settle_controller(ctl, setup.plant, qg) if settled else True
        log, _, _ = closed_loop(setup.plant, ctl, y0, -0.5, -1e-9, st.dt_free, st.dt_free)
        moved[settled] = float(np.abs(np.array(log.y) - y0).max())
    assert moved[True] < 1e-9
    if robot == "rmin":
        assert moved[False] > 1e-4  # the estimate's error wound up by the integral


def test_settled_start_is_the_limit_of_a_long_rest_with_passive_damping(monkeypatch):
    """With damping in R-Min's passive joints the former start (rest from the
    quasi-static equilibrium, integral at zero) converges to the settled start as the
    rest grows: 0.2 s of rest is 1.7e-4 away, 2 s within 1e-8. (Without damping the
    passive joints keep the swing the former rest gives them, whatever its length.)"""
    s = ImpactScenario("rmin", "Cp", "head", 1.0, robot_model=RobotModelOptions(joint_viscous=0.05))
    settled = _peak(s, "settled", monkeypatch)
    short = _peak(s, "rest", monkeypatch)
    long = _peak(replace(s, t_before=2.0), "rest", monkeypatch)
    assert abs(long / settled - 1) < 1e-8
    assert abs(short / settled - 1) > 1e-5


def test_fivebar_settled_start_is_the_former_rest(monkeypatch):
    """The five-bar's computed torque holds its equilibrium exactly: same peak."""
    s = ImpactScenario("fivebar", "Co", "head", 1.0)
    assert _peak(s, "settled", monkeypatch) == pytest.approx(_peak(s, "rest", monkeypatch),
                                                             rel=1e-11)  # fmt: skip


def test_speeds_of_one_configuration_share_the_line_nodes():
    """simulate_impacts continues the approach line's nodes from one speed to the next:
    the peaks are those of separate runs to the interpolation's accuracy."""
    from rmin_pin.impact.scenario.run import simulate_impacts

    sc = [ImpactScenario("rmin", "Sp", "head", v) for v in (1.0, 2.0)]
    shared = simulate_impacts(sc)
    for s, r in zip(sc, shared, strict=True):
        assert r.peak_force == pytest.approx(simulate_impact(s).peak_force, rel=1e-8)
