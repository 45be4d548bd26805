"""The report's section "Beyond the paper": the mechanism core's numbers for R-Min and
the five-bar (``from_design``) against the family core's (an independent computation:
its own model, equilibrium solver, workspace continuation, stiffness and effective mass),
the simulated head impact against the family's pipeline."""

from __future__ import annotations

import numpy as np
import pytest

from rmin_pin.core.loading import load
from rmin_pin.mechanism.loading import load_mechanism
from rmin_pin.mechanism.workspace import mechanism_workspace
from rmin_pin.report.builder import ReportSettings
from rmin_pin.report.sections.s80_beyond import (
    TORQUE_LIMIT,
    beyond_resolution,
    compared_mechanism,
    contact_row,
)
from rmin_pin.safety.assessment import assess_configuration
from rmin_pin.statics.workspace import compute_workspace


@pytest.fixture(scope="module", params=["rmin", "fivebar"])
def pair(request):
    name = request.param
    return name, load(name), load_mechanism(compared_mechanism(name))


@pytest.mark.parametrize("config", ["Co", "Cp"])
def test_kr_and_m_eff_equal_the_family_cores(pair, config):
    """kr and m_eff of the section (mechanism core) = the stiffness section's (family
    core: ``assess_configuration``), same point, same direction θc."""
    name, robot, mm = pair
    row = contact_row(mm, name, config)
    fam = assess_configuration(robot, config)
    assert row.point == {"Co": {"rmin": "O23", "fivebar": "link_22@0.2"}[name], "Cp": "P"}[config]
    assert row.theta == pytest.approx(fam.theta, abs=1e-12)
    assert row.kr == pytest.approx(fam.kr, rel=1e-8)
    assert row.m_eff == pytest.approx(fam.m_eff, rel=1e-8)
    assert row.annex_a_head == pytest.approx(fam.transient["ifmd", "head"].peak_force, rel=1e-8)


def test_workspace_areas_equal_the_family_cores(pair):
    """The same grid (cell centres on multiples of h), the same cells: torque-limited and
    unlimited areas of the two cores are equal (cell for cell)."""
    name, robot, mm = pair
    h = beyond_resolution(ReportSettings.tiny())
    ws = mechanism_workspace(mm, mm.home_equilibrium, h, 0.0, TORQUE_LIMIT)
    fam = compute_workspace(robot, h, progress=False)
    assert ws.unlimited_area == pytest.approx(fam.area, rel=1e-12)
    assert ws.area == pytest.approx(fam.with_torque_limit(TORQUE_LIMIT).area, rel=1e-12)


def test_five_bar_stays_out_of_the_crossed_assembly_mode():
    """From home straight up x = 0 the five-bar's distal links become collinear between
    z = -0.06 and -0.05 m (type 2); above, the family core finds no equilibrium in its
    working mode, and the mechanism core flags the working mode left."""
    from rmin_pin.mechanism.gsm import inverse_gsm
    from rmin_pin.statics.equilibrium import inverse_geometrico_static

    mm = load_mechanism(compared_mechanism("fivebar"))
    eq = mm.home_equilibrium
    for z in np.linspace(-0.47, -0.03, 45):
        eq = inverse_gsm(mm, np.array([0.0, z]), guess=eq, check_working_mode=False)
        below = z < -0.055
        assert (not eq.violations) == below, (z, eq.violations)
    with pytest.raises(Exception, match="(?i)equilibrium|working mode"):
        inverse_geometrico_static(load("fivebar"), np.array([0.0, -0.03]))


def test_head_impact_equals_the_family_pipeline():
    """The section's simulated head impact of R-Min at Co (mechanism pipeline on
    ``from_design(rmin)``, the encoder estimate holding q13 = q23 = 0) = the family
    pipeline's (its own plant, capsules, contact kernel and controller), same settings."""
    from dataclasses import replace

    from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
    from rmin_pin.report.sections.s80_beyond import head_impact

    mm = load_mechanism(compared_mechanism("rmin"))
    family = simulate_impact(replace(ImpactScenario(robot="rmin", config="Co"), t_after=0.05))
    # 2e-5: the two pipelines' motor references interpolate differently (3e-6 measured)
    assert head_impact(mm, "Co", quick=True) == pytest.approx(family.peak_force, rel=2e-5)
