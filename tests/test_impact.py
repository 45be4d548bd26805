"""Tests of rmin_pin.impact.contact.ifmd and rmin_pin.impact.scenario.run (Sec. 5.1.2-5.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.linalg import expm

import rmin_pin
from rmin_pin import inverse_geometrico_static
from rmin_pin.dynamics import lagrange
from rmin_pin.errors import ImpactSetupError, WorkspaceError
from rmin_pin.impact.contact.capsules import LinkGeometry
from rmin_pin.impact.contact.foam import (
    Face,
    Segments,
    displaced_area,
    displaced_volume,
    foam_contact,
    silhouette,
)
from rmin_pin.impact.contact.ifmd import ifmd_setting, sensor_signal, shore_a_to_young_modulus
from rmin_pin.impact.contact.rigid import rigid_impact
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
from rmin_pin.robots.configurations import ImpactConfiguration

# ------------------------------------------------------------------ foam law


def test_sensor_resampling_with_the_rate_keeps_a_coarsely_sampled_peak():
    """A 40 Hz half-sine sampled every 0.5 ms: the linear 7 kHz resampling loses about
    (w h)^2 / 8 of the peak, the cubic Hermite one with the exact rate keeps it."""
    w, h = 2 * math.pi * 40.0, 5e-4
    t = np.arange(0.0, 0.03, h) + 1.234e-4  # the peak at 6.25 ms falls between samples
    f = 100.0 * np.sin(w * t).clip(0.0)
    df = np.where(np.sin(w * t) > 0, 100.0 * w * np.cos(w * t), 0.0)
    _, lin = sensor_signal(t, f)
    _, cub = sensor_signal(t, f, force_rate=df)
    dense_t = np.arange(t[0], t[-1], 1.0 / 7000.0)
    _, exact = sensor_signal(dense_t, 100.0 * np.sin(w * dense_t).clip(0.0), rate=7000.0)
    assert exact.max() == pytest.approx(100.0, rel=2e-3)  # the filter keeps a 40 Hz peak
    assert abs(cub.max() / exact.max() - 1.0) < 1e-5
    assert 1 - lin.max() / exact.max() > 10 * abs(cub.max() / exact.max() - 1.0)


def test_displaced_area_is_the_circular_segment_by_quadrature():
    """A(delta) = int of the chord length of the tube's section below the surface."""
    r = 0.01
    for d in (1e-4, 2e-3, 7e-3, 0.01, 0.014):
        # chord 2 r sin(phi) at height r cos(phi), integrated over the depth
        phi0 = math.acos(max(r - d, 0.0) / r)
        chord = quad(lambda p: 2.0 * r * r * math.sin(p) ** 2, 0.0, phi0, epsabs=0)[0]
        ref = chord + 2.0 * r * max(d - r, 0.0)  # straight sides beyond r
        assert float(displaced_area(d, r)) == pytest.approx(ref, rel=1e-9)


def test_displaced_volume_is_the_integral_of_the_area():
    r = 0.01
    d = np.linspace(1e-4, 0.018, 40)
    h = 1e-7
    fd = (displaced_volume(d + h, r) - displaced_volume(d - h, r)) / (2 * h)
    assert np.allclose(fd, displaced_area(d, r), rtol=1e-5, atol=1e-12)


def test_shore_relations_increase_and_agree_at_high_hardness():
    """Gent and Qi et al. are independent fits; they agree within 20 % at Shore 70."""
    s = np.arange(5, 96, 5)
    for rel in ("gent", "qi"):
        e = [shore_a_to_young_modulus(x, rel) for x in s]
        assert np.all(np.diff(e) > 0)
    assert shore_a_to_young_modulus(70, "gent") == pytest.approx(
        shore_a_to_young_modulus(70, "qi"), rel=0.2
    )
    with pytest.raises(ValueError, match="Shore A"):
        shore_a_to_young_modulus(120)


def test_silhouette_matches_brute_force_sampling_of_capsules():
    """Highest capsule point per strip vs a dense scan of the segment: at the strip's
    lateral coordinate y, the disc of radius r about each segment point reaches
    n.X(s) + sqrt(r^2 - (y - t.X(s))^2)."""
    rng = np.random.default_rng(3)
    face = Face.through(np.zeros(2), 0.3, 0.06, 24)
    a = rng.uniform(-0.05, 0.05, (5, 2))
    b = rng.uniform(-0.05, 0.05, (5, 2))
    r = rng.uniform(0.005, 0.015, 5)
    z = np.zeros((5, 2, 1))
    H, _, _, _ = silhouette(Segments(a, b, r, z, z, a * 0, a * 0, tuple("abcde")), face)
    s = np.linspace(0.0, 1.0, 200001)
    for j in range(5):
        axis = a[j] + s[:, None] * (b[j] - a[j])
        at, an = axis @ face.t, axis @ face.n
        for k, yk in enumerate(face.y):
            inside = np.abs(yk - at) <= r[j]
            if not np.any(inside):
                assert H[j, k] == -np.inf
                continue
            ref = np.max(an[inside] + np.sqrt(r[j] ** 2 - (yk - at[inside]) ** 2))
            assert H[j, k] == pytest.approx(ref, abs=1e-7)


def test_foam_force_is_the_gradient_of_its_stored_energy():
    """Without damping (e = 1) the generalised force of a rigid bar (x, z, angle) tilted
    on the face is -dU/dq: the contact Jacobian and the force direction g are exact."""
    ifmd = ifmd_setting("head", restitution=1.0)
    face = Face.through(np.zeros(2), -0.8, ifmd.face_width, ifmd.n_strips)
    face = face.moved_to(0.0)
    n, t = face.n, face.t
    half = 0.03

    def seg(q):
        x, z, th = q
        c = np.array([x, z])
        u = np.array([math.cos(th), math.sin(th)])
        ja = np.array([[1.0, 0.0, half * math.sin(th)], [0.0, 1.0, -half * math.cos(th)]])
        jb = np.array([[1.0, 0.0, -half * math.sin(th)], [0.0, 1.0, half * math.cos(th)]])
        z0 = np.zeros((1, 2))
        return Segments(
            (c - half * u)[None],
            (c + half * u)[None],
            np.array([0.01]),
            ja[None],
            jb[None],
            z0,
            z0,
            ("bar",),
        )

    tilt = math.atan2(t[1], t[0]) + 0.05
    q0 = np.array([*(0.0015 - 0.01) * n + 0.004 * t, tilt])
    cs = foam_contact(seg(q0), face, ifmd, 0.0, 0.0, 3, energy=True)
    assert cs.active > 3 and cs.force > 0
    grad = np.zeros(3)
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = 1e-7
        up = foam_contact(seg(q0 + dq), face, ifmd, 0.0, 0.0, 3, energy=True).elastic_energy
        dn = foam_contact(seg(q0 - dq), face, ifmd, 0.0, 0.0, 3, energy=True).elastic_energy
        grad[i] = (up - dn) / 2e-7
    assert np.allclose(cs.generalized_force, -grad, rtol=2e-3, atol=1e-3 * abs(grad).max())


# ------------------------------------------------------------ rigid sanity case


def _linear_stack_peak(m, v0, kf, mp, kh):
    """Exact peak of kh*xi for a mass m hitting a linear foam kf on mp and kh (matrix
    exponential during contact, free oscillation of the impactor after separation)."""
    A = np.array(
        [[0, 1, 0, 0], [-kf / m, 0, kf / m, 0], [0, 0, 0, 1], [kf / mp, 0, -(kf + kh) / mp, 0]]
    )
    y0 = np.array([0.0, v0, 0.0, 0.0])
    ts = np.linspace(0, 0.2, 200001)
    step = expm(A * (ts[1] - ts[0]))
    ys = np.empty((ts.size, 4))
    ys[0] = y0
    for k in range(1, ts.size):
        ys[k] = step @ ys[k - 1]
        if ys[k, 0] - ys[k, 2] < 0:  # separation
            xi, dxi = ys[k, 2], ys[k, 3]
            amp = math.hypot(xi, dxi / math.sqrt(kh / mp))
            return kh * max(ys[:k, 2].max(), amp)
    return kh * ys[:, 2].max()


def test_point_mass_on_linear_stack_matches_closed_form():
    ifmd = ifmd_setting("leg", restitution=1.0, linear_stiffness=2.0e5)
    m, v0 = 0.8, 1.2
    res = rigid_impact(m, v0, ifmd, dt=2e-5, duration=0.2)
    ref = _linear_stack_peak(m, v0, 2.0e5, ifmd.impactor_mass, ifmd.spring_stiffness)
    assert res.sensor_force.max() == pytest.approx(ref, rel=2e-3)


@pytest.mark.parametrize("body", ["head", "belly"])
def test_point_mass_on_nonlinear_foam_matches_solve_ivp(body):
    """Winkler tube law + Hunt-Crossley, written here from the documented formulas
    (area by quadrature), integrated by scipy's Radau; peak sensor and foam forces."""
    ifmd = ifmd_setting(body)
    m, v0, r = 1.2, 1.5, 0.01
    kw = ifmd.foam.foundation_modulus * ifmd.face_width
    chi = 1.5 * (1 - ifmd.restitution) / ifmd.restitution_speed

    def area(d):
        if d <= 0:
            return 0.0
        phi0 = math.acos(max(r - d, 0.0) / r)
        seg = quad(lambda p: 2.0 * r * r * math.sin(p) ** 2, 0.0, phi0, epsabs=0)[0]
        return seg + 2.0 * r * max(d - r, 0.0)

    def force(y):
        d, dd = y[0] - y[2], y[1] - y[3]
        return max(kw * area(d) * (1 + chi * dd), 0.0)

    def rhs(_, y):
        f = force(y)
        return [y[1], -f / m, y[3], (f - ifmd.spring_stiffness * y[2]) / ifmd.impactor_mass]

    sol = solve_ivp(
        rhs, (0, 0.12), [0, v0, 0, 0], method="Radau", rtol=1e-9, atol=1e-12, max_step=2e-5
    )
    ref_sensor = ifmd.spring_stiffness * sol.y[2].max()
    ref_foam = max(force(y) for y in sol.y.T)
    res = rigid_impact(m, v0, ifmd, dt=5e-5, duration=0.12)
    assert res.sensor_force.max() == pytest.approx(ref_sensor, rel=5e-3)
    assert res.contact_force.max() == pytest.approx(ref_foam, rel=5e-3)


def test_rigid_impact_momentum_and_energy_bookkeeping():
    """Impulse of the foam = momentum lost by the body; kinetic energy lost by the
    body + impactor system = foam dissipation (+ what the spring and foam store)."""
    ifmd = ifmd_setting("leg", restitution=0.4)
    m, v0 = 1.0, 1.0
    res = rigid_impact(m, v0, ifmd, dt=2e-5, duration=0.06)
    impulse = np.trapezoid(res.contact_force, res.t)
    assert impulse == pytest.approx(m * (v0 - res.v[-1]), rel=2e-3)
    energy = (
        0.5 * m * res.v**2
        + 0.5 * ifmd.impactor_mass * res.dxi**2
        + 0.5 * ifmd.spring_stiffness * res.xi**2
        + res.elastic_energy
    )
    lost = energy[0] - energy[-1]
    assert res.dissipated[-1] > 0.05 * energy[0]
    assert lost == pytest.approx(res.dissipated[-1], rel=1e-2)


# ------------------------------------------------------------------- robots


def test_capsule_end_points_and_jacobians_match_pinocchio():
    for name in ("rmin", "fivebar"):
        robot = rmin_pin.load(name)
        eq = inverse_geometrico_static(robot, [0.05, -0.46])
        a, b, ja, jb = LinkGeometry(robot).points(eq.q)
        pts = ["O11", "O12", "O13", "T1", "O21", "O22", "O23", "T2"]
        if not robot.layout.has_unactuated:
            pts = ["O11", "O12", "T1", "O21", "O22", "T2"]
        per = len(pts) // 2
        k = 0
        for leg in range(2):
            for j in range(per - 1):
                start, end = pts[leg * per + j], pts[leg * per + j + 1]
                assert np.allclose(a[k], robot.point(start, eq.q), atol=1e-12)
                assert np.allclose(b[k], robot.point(end, eq.q), atol=1e-12)
                assert np.allclose(jb[k], robot.point_jacobian(end, eq.q), atol=1e-10)
                k += 1


@pytest.fixture(scope="module")
def rmin_co():
    return simulate_impact(ImpactScenario("rmin", "Co", "head", 1.0))


def test_contact_at_intended_point_and_speed(rmin_co):
    """Independent check on the stored first-contact state: Lagrange closure and
    velocity map, Pinocchio point Jacobian; O23 on the IFMD axis, |p'| = ve."""
    res = rmin_co
    robot = rmin_pin.load("rmin")
    q = lagrange.closure(robot.params, res.contact_qg)
    S = lagrange.velocity_map(robot.params, res.contact_qg)
    x_t = robot.point("O23", q)
    th = res.placement.theta_c
    lateral = np.array([-math.sin(th), math.cos(th)])
    assert abs(lateral @ (x_t - res.placement.target_position)) <= 1e-3
    v_p = robot.point_jacobian("P", q) @ S @ res.contact_dqg
    assert np.linalg.norm(v_p) == pytest.approx(1.0, rel=0.02)
    # the foam is untouched before t = 0 and loaded right after
    assert np.all(res.contact_force[res.t < -1e-9] == 0.0)
    assert res.contact_force[(res.t > 0) & (res.t < 2e-3)].max() > 0.0


def test_energy_lost_equals_foam_dissipation(rmin_co):
    """E1 - E0 = motor work - foam dissipation (robot, impactor, spring and foam)."""
    e = rmin_co.energy
    assert e["dissipated"] > 0
    assert (e["E1"] - e["E0"]) - (e["motor_work"] - e["dissipated"]) == pytest.approx(
        0.0, abs=0.01 * e["dissipated"]
    )


def test_peak_force_converges_when_the_step_is_halved():
    base = dict(robot="fivebar", config="Cp", body="head", speed=1.0, t_after=0.04)
    coarse = simulate_impact(ImpactScenario(**base))  # default steps 0.25 ms / 0.1 ms
    fine = simulate_impact(ImpactScenario(**base, dt_free=1.25e-4, dt_contact=5e-5))
    assert fine.peak_force == pytest.approx(coarse.peak_force, rel=0.02)
    assert fine.peak_contact_force == pytest.approx(coarse.peak_contact_force, rel=0.02)


def test_rmin_distal_impact_is_softer_than_fivebar(rmin_co):
    """Sec. 5.3.1's claim at Co (head, 1 m/s) as a property of the two models."""
    fb = simulate_impact(ImpactScenario("fivebar", "Co", "head", 1.0, t_after=0.05))
    assert rmin_co.peak_force < fb.peak_force


# ---------------------------------------------------------------- bad input


def test_contact_outside_workspace_is_rejected():
    far = ImpactConfiguration("far", (0.0, -0.80), -math.pi / 2, -math.pi / 2, False)
    with pytest.raises(WorkspaceError, match="outside the workspace"):
        simulate_impact(ImpactScenario("fivebar", far, "head", 1.0))


def test_contact_elsewhere_than_intended_is_rejected_with_location():
    """An IFMD axis turned by 90 deg (facing the arm's upper side) meets the proximal
    link first: rejected, and the message says where the contact would occur."""
    s = ImpactScenario("fivebar", "Co", "head", 1.0, theta_c=math.radians(45.0))
    with pytest.raises(ImpactSetupError, match=r"would first touch link_\d\d at \("):
        simulate_impact(s)


# ------------------------------------------------------------- campaign, CLI


def test_regression_through_origin_recovers_a_line_and_its_error():
    from rmin_pin.impact.studies.analysis import regression_through_origin

    v = np.array([0.5, 1.0, 1.5])
    exact = regression_through_origin(v, 300.0 * v)
    assert exact.slope == pytest.approx(300.0) and exact.max_error < 1e-12
    bent = regression_through_origin(v, 300.0 * v * np.array([1.0, 1.1, 1.0]))
    assert bent.max_error > 0.03


def test_campaign_is_resumable(tmp_path):
    from rmin_pin.impact.studies.campaign import run_campaign

    s = [ImpactScenario("fivebar", "Cp", "head", 1.0, t_after=0.03)]
    first = run_campaign(tmp_path, s, processes=1, progress=False)
    path = tmp_path / "scenarios" / f"{s[0].key}.json"
    stamp = path.stat().st_mtime_ns
    again = run_campaign(tmp_path, s, processes=1, progress=False)
    assert path.stat().st_mtime_ns == stamp  # not recomputed
    assert again[0]["peak_force_N"] == first[0]["peak_force_N"]


def test_cli_impact_writes_force_profile_and_json(tmp_path):
    import json

    from rmin_pin.cli import main

    assert (
        main(
            [
                "impact",
                "--robot",
                "fivebar",
                "--config",
                "Sp",
                "--body",
                "head",
                "--speed",
                "1.0",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    out = json.loads((tmp_path / "impact.json").read_text())
    assert out["contact_point"] == "P" and out["peak_force_N"] > 0
    assert out["contact_point_speed_m_s"] == pytest.approx(1.0, rel=0.02)
    assert (tmp_path / "impact.png").stat().st_size > 10_000
    series = np.load(tmp_path / "impact.npz")
    table = np.loadtxt(tmp_path / "impact_timeseries.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "impact_timeseries.csv").read_text().splitlines()[0].split(",")
    speed = table[:, header.index("contact_point_speed_m_s")]
    np.testing.assert_array_equal(speed, series["contact_point_speed_m_s"])
    np.testing.assert_array_equal(table[:, header.index("t_s")], series["t_s"])
    assert series["sensor_filtered_N"].max() == out["peak_force_N"]
