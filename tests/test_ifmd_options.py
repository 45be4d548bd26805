"""Tests of the IFMD options of issue 18 (rmin_pin.impact.contact.impactor: guide friction,
sensor in series, spring preload) against closed forms, of their registry
(rmin_pin.impact.scenario.contact_options) and of the defaults reproducing today's forces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rmin_pin.impact.contact.ifmd import ifmd_setting
from rmin_pin.impact.contact.impactor import (
    impactor_acceleration,
    impactor_energy,
    sensor_force,
    stop_projection,
)
from rmin_pin.impact.scenario.contact_options import CONTACT_OPTIONS
from rmin_pin.impact.scenario.loop import rk4
from rmin_pin.impact.scenario.model_options import apply_option
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact


def _free_run(ifmd, y0, foam_force, t_end, h=1e-5):
    """A free impactor (no robot): y = [xi, xi', dissipated], RK4 + the stop."""

    def rhs(y):
        acc, loss = impactor_acceleration(ifmd, y[0], y[1], foam_force)
        return np.array([y[1], acc, loss])

    stop = stop_projection(ifmd, 0)
    y, out = np.array(y0, dtype=float), []
    for _ in range(round(t_end / h)):
        y = rk4(rhs, y, h)
        y = stop(y) if stop is not None else y
        out.append(y)
    return np.array(out)


def test_guide_friction_dissipates_mu_n_times_the_sliding_distance():
    """Impactor launched at v0 on its spring with Coulomb friction Fc: it stops at
    x_max = -Fc/k + sqrt((Fc/k)^2 + (v0/w)^2), having lost Fc x_max (closed forms)."""
    ifmd = ifmd_setting("head", guide_friction=1.5)
    k, m, v0, fc = ifmd.spring_stiffness, ifmd.impactor_mass, 0.8, 1.5
    w = math.sqrt(k / m)
    ys = _free_run(ifmd, [0.0, v0, 0.0], 0.0, 0.5 * math.pi / w)
    i = int(np.argmax(ys[:, 0]))
    x_max = -fc / k + math.sqrt((fc / k) ** 2 + (v0 / w) ** 2)
    assert ys[i, 0] == pytest.approx(x_max, rel=1e-6)
    assert ys[i, 2] == pytest.approx(fc * x_max, rel=1e-4)  # mu N times the distance
    # the energy balance: kinetic energy = spring energy + friction work
    left = impactor_energy(ifmd, ys[i, 0], ys[i, 1])
    assert 0.5 * m * v0**2 == pytest.approx(left + ys[i, 2], rel=1e-9)


def test_series_sensor_gives_the_two_spring_stiffness():
    """kh and ks in series: k = 1 / (1/kh + 1/ks); a step force F from rest reaches
    xi_max = 2 F / k (undamped step response) and the sensor reads k xi."""
    ks = 2e6
    ifmd = ifmd_setting("head", sensor_stiffness=ks)
    k = 1.0 / (1.0 / ifmd.spring_stiffness + 1.0 / ks)
    assert ifmd.series_stiffness == pytest.approx(k, rel=1e-15)
    F = 50.0
    period = 2 * math.pi * math.sqrt(ifmd.impactor_mass / k)
    ys = _free_run(ifmd, [0.0, 0.0, 0.0], F, 0.6 * period)
    assert ys[:, 0].max() == pytest.approx(2 * F / k, rel=1e-7)
    assert float(sensor_force(ifmd, ys[:, 0]).max()) == pytest.approx(2 * F, rel=1e-7)
    assert ifmd_setting("head").series_stiffness == ifmd.spring_stiffness  # ks = inf


def test_preload_holds_the_impactor_and_shifts_the_force():
    """Preload F0: below it the impactor stays on its stop; a step force F > F0 moves it
    by (F - F0) (1 - cos w t) / k and the sensor reads F0 + k xi (max 2F - F0)."""
    f0 = 20.0
    ifmd = ifmd_setting("head", spring_preload=f0)
    k, m = ifmd.spring_stiffness, ifmd.impactor_mass
    held = _free_run(ifmd, [0.0, 0.0, 0.0], 0.9 * f0, 0.01)
    assert np.all(held[:, :2] == 0.0)
    F, w = 60.0, math.sqrt(k / m)
    h = 1e-5
    ys = _free_run(ifmd, [0.0, 0.0, 0.0], F, 1.2 * math.pi / w, h)
    t = h * np.arange(1, len(ys) + 1)
    assert np.allclose(ys[:, 0], (F - f0) * (1 - np.cos(w * t)) / k, rtol=1e-7, atol=1e-12)
    sensor = sensor_force(ifmd, ys[:, 0])
    assert np.allclose(sensor - f0, k * ys[:, 0], rtol=1e-15)
    assert float(sensor.max()) == pytest.approx(2 * F - f0, rel=1e-6)


def test_preloaded_impactor_returns_to_its_stop_and_loses_its_energy():
    """Launched off the stop, the impactor comes back and stays on it at rest; the
    energy it had is all dissipated (plastic stop)."""
    ifmd = ifmd_setting("head", spring_preload=20.0)
    y0 = [0.0, 0.3, 0.0]
    ys = _free_run(ifmd, y0, 0.0, 0.05)
    assert ys[-1, 0] == 0.0 and ys[-1, 1] == 0.0
    assert ys[-1, 2] == pytest.approx(impactor_energy(ifmd, 0.0, 0.3), rel=1e-6)


@pytest.mark.parametrize(("field", "value"), [("guide_friction", -1.0),
                                              ("sensor_stiffness", 0.0),
                                              ("spring_preload", math.nan)])  # fmt: skip
def test_bad_ifmd_options_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        ifmd_setting("head", **{field: value})


def test_every_option_at_its_default_leaves_the_peak_forces_unchanged():
    """All contact options set explicitly to their defaults: the same run, the same
    peaks (to 1e-12) as the default IFMD."""
    s = ImpactScenario("rmin", "Co", "head", 1.0, t_after=0.04)
    explicit = s
    for opt in CONTACT_OPTIONS:
        explicit = apply_option(explicit, opt, opt.default)
    assert len(explicit.ifmd_overrides) == len(CONTACT_OPTIONS)
    a, b = simulate_impact(s), simulate_impact(explicit)
    assert b.peak_force == pytest.approx(a.peak_force, rel=1e-12)
    assert b.peak_contact_force == pytest.approx(a.peak_contact_force, rel=1e-12)
    assert b.peak_force_raw == pytest.approx(a.peak_force_raw, rel=1e-12)


def test_registry_is_complete_and_grounded():
    names = [o.name for o in CONTACT_OPTIONS]
    assert len(set(names)) == len(names)
    for o in CONTACT_OPTIONS:
        assert o.group in ("foam", "ifmd") and o.source and o.description
        assert o.where == "ifmd"
        assert o.default not in o.values


@pytest.mark.cheap
@pytest.mark.parametrize(("opt", "value"), [(o, v) for o in CONTACT_OPTIONS for v in o.values],
                         ids=lambda x: getattr(x, "name", str(x)))  # fmt: skip
def test_each_option_value_runs(opt, value):
    """apply_option on the default scenario and one short impact per value."""
    s = apply_option(ImpactScenario(t_after=0.03), opt, value)
    assert getattr(s.ifmd().foam if opt.field.startswith("foam_") else s.ifmd(),
                   opt.field.removeprefix("foam_")) == value  # fmt: skip
    res = simulate_impact(s)
    assert 20.0 < res.peak_force < 300.0
    e = res.energy
    assert e["E1"] - e["E0"] - e["motor_work"] + e["dissipated"] == pytest.approx(
        0.0, abs=2e-3 * e["E0"]
    )
