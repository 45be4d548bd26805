"""ISO/TS 15066 Annex A transient contact: the closed form against a simulated two-mass
collision, the data file against the paper's Table 3, overrides and bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import rmin_pin
from rmin_pin.safety.iso15066 import (
    body_region,
    body_regions,
    iso_robot_mass,
    max_permissible_speed,
    paper_setting,
    reduced_mass,
    transient_contact,
    transient_peak_force,
)


def _simulated_peak_force(m_h, m_r, k, v):
    """Peak spring force of robot mass m_r hitting body mass m_h (spring k) at speed v."""

    def rhs(t, y):
        xr, vr, xh, vh = y
        f = k * max(xr - xh, 0.0)  # compression of the body spring
        return [vr, -f / m_r, vh, f / m_h]

    T = math.pi * math.sqrt(reduced_mass(m_h, m_r) / k)  # contact duration
    sol = solve_ivp(rhs, (0, T), [0.0, v, 0.0, 0.0], rtol=1e-10, atol=1e-13, max_step=T / 400)
    return float(np.max(k * np.maximum(sol.y[0] - sol.y[2], 0.0)))


@pytest.mark.parametrize("part", ["head", "leg", "belly"])
@pytest.mark.parametrize("set_name", ["iso_ts_15066", "ifmd"])
def test_peak_force_matches_a_simulated_collision(part, set_name):
    region = paper_setting(part, set_name)
    for m_r, v in ((0.47, 1.0), (5.7, 1.5)):
        f = transient_peak_force(region, m_r, v)
        f_sim = _simulated_peak_force(region.effective_mass, m_r, region.spring_constant, v)
        assert f == pytest.approx(f_sim, rel=1e-4)


def test_max_speed_inverts_the_peak_force():
    region = body_region("abdomen")
    v = max_permissible_speed(region, 2.0)
    assert transient_peak_force(region, 2.0, v) == pytest.approx(region.transient_force)
    c = transient_contact(region, 2.0, speed=1.0)
    assert c.max_speed == pytest.approx(v)
    assert c.peak_force == pytest.approx(region.transient_force / v)  # F is linear in v


def test_rigid_robot_limit_and_monotonicity():
    region = body_region("thigh")
    assert reduced_mass(region.effective_mass, math.inf) == region.effective_mass
    forces = [transient_peak_force(region, m, 1.0) for m in (0.1, 1.0, 10.0, 1e9)]
    assert all(a < b for a, b in zip(forces, forces[1:], strict=False))
    assert forces[-1] == pytest.approx(math.sqrt(region.effective_mass * region.spring_constant))


def test_data_file_agrees_with_the_paper():
    # Table 3 and Sec. 5.3.2 of the paper (docs/paper.md), in SI units
    ifmd = body_regions("ifmd")
    for name, mp, kh in (
        ("belly", 1.72, 11.3e3),
        ("upper_leg", 1.64, 43e3),
        ("skull_forehead", 1.57, 116e3),
    ):
        assert ifmd[name].effective_mass == pytest.approx(mp)
        assert ifmd[name].spring_constant == pytest.approx(kh)
    assert ifmd["belly"].transient_force == 220 and ifmd["upper_leg"].transient_force == 260
    assert ifmd["skull_forehead"].transient_force is None
    iso = body_regions()
    # the paper: ISO stiffnesses range from 10 (belly) to 150 N/mm (head)
    ks = [r.spring_constant for r in iso.values()]
    assert min(ks) == iso["abdomen"].spring_constant == 10e3
    assert max(ks) == iso["skull_forehead"].spring_constant == 150e3
    assert all(r.source for r in iso.values())


def test_user_file_and_overrides(tmp_path):
    path = tmp_path / "regions.json"
    data = {
        "sets": {
            "mine": {
                "source": "test",
                "regions": {"arm": {"effective_mass_kg": 2.0, "spring_constant_N_per_mm": 40}},
            }
        }
    }
    path.write_text(json.dumps(data))
    arm = body_region("arm", "mine", path)
    assert arm.spring_constant == 40e3 and arm.transient_force is None
    with pytest.raises(ValueError, match="no transient force threshold"):
        max_permissible_speed(arm, 1.0)
    assert max_permissible_speed(arm, 1.0, force_limit=100.0) > 0
    soft = body_region("abdomen", spring_constant=5e3)
    assert transient_peak_force(soft, 1.0, 1.0) < transient_peak_force(
        body_region("abdomen"), 1.0, 1.0
    )


def test_bad_input():
    with pytest.raises(ValueError, match="abdomen"):
        body_region("belly")  # not an ISO name: the message lists them
    with pytest.raises(ValueError, match="iso_ts_15066"):
        body_regions("nope")
    with pytest.raises(ValueError, match="> 0"):
        body_region("abdomen", effective_mass=-1.0)
    with pytest.raises(ValueError, match="speed"):
        transient_peak_force(body_region("abdomen"), 1.0, math.nan)
    with pytest.raises(ValueError, match="head"):
        paper_setting("arm")


def test_iso_robot_mass():
    # M/2 + m_L from the masses of Tables 1-2 summed by hand
    rmin = 2 * (6.92 + 0.302 + 0.250) + 0.54 + 0.81
    fivebar = 2 * (6.92 + 0.59)
    assert iso_robot_mass(rmin_pin.robot_parameters("rmin")) == pytest.approx(rmin / 2)
    assert iso_robot_mass(rmin_pin.robot_parameters("fivebar"), 1.0) == pytest.approx(
        fivebar / 2 + 1
    )
