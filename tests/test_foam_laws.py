"""Tests of the pad laws of issue 18 (rmin_pin.impact.contact.foam_laws) against closed forms
and independent quadratures, and of their use in the two contact evaluations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

import rmin_pin
from rmin_pin.dynamics.reduced import reduced_model, sample_working_mode_states
from rmin_pin.impact.contact.capsules import LinkGeometry
from rmin_pin.impact.contact.foam import (
    Face,
    Segments,
    displaced_area,
    displaced_volume,
    foam_contact,
)
from rmin_pin.impact.contact.foam_laws import (
    contact_width,
    kelvin_voigt_pressure,
    law_area,
    law_energy,
    law_pressure,
    law_volume,
)
from rmin_pin.impact.contact.ifmd import Foam, ifmd_setting
from rmin_pin.impact.contact.model import FoamContact, ReferenceContact

R, LF = 0.01, 0.007  # [m] distal tube radius, head pad thickness


def _textbook(law: str, eps: float, eps_d: float = 0.72) -> float:
    """p / E written from the references, independently of the module."""
    if law == "neo_hookean":  # Treloar: sigma = G (lam - lam^-2), E = 3 G, compression
        lam = 1.0 - eps
        return (lam**-2 - lam) / 3.0
    c = 0.05  # Gibson & Ashby: plateau 0.05 E, pole at eps_D (Maiti et al., m = 1)
    return c * math.tanh(eps / c) + c * (eps / eps_d) ** 2 / (1.0 - eps / eps_d)


def _tube_quad(law: str, delta: float) -> float:
    """int lf s(u / lf) d eta across the tube's contact, by adaptive quadrature."""
    a = math.sqrt(2 * R * delta - delta * delta) if delta < R else R

    def u(eta):
        return max(delta - R + math.sqrt(R * R - eta * eta), 0.0)

    return quad(lambda e: LF * _textbook(law, u(e) / LF), -a, a, epsabs=0, epsrel=1e-13,
                limit=400)[0]  # fmt: skip


def test_linear_law_quadrature_is_the_circular_segment():
    """The quadrature of the linear law = the closed forms A, V of the Winkler layer."""
    d = np.array([1e-4, 1e-3, 4e-3, 9.9e-3, 1e-2, 1.3e-2])
    assert np.allclose(law_area("winkler", d, np.full(6, R), LF), displaced_area(d, R),
                       rtol=1e-12, atol=0)  # fmt: skip
    assert np.allclose(law_volume("winkler", d[1:], np.full(5, R), LF),
                       displaced_volume(d[1:], R), rtol=1e-12, atol=0)  # fmt: skip


@pytest.mark.parametrize("law", ["neo_hookean", "gibson_ashby"])
def test_pressure_and_energy_density_closed_forms(law):
    """s(eps) as in the references; psi' = s (central differences); s ~ eps at 0."""
    eps = np.linspace(0.01, 0.65, 30)
    ref = np.array([_textbook(law, e) for e in eps])
    assert np.allclose(law_pressure(law, eps), ref, rtol=1e-13, atol=0)
    h = 1e-6
    dpsi = (law_energy(law, eps + h) - law_energy(law, eps - h)) / (2 * h)
    assert np.allclose(dpsi, ref, rtol=1e-7)
    assert law_pressure(law, 1e-6) == pytest.approx(1e-6, rel=1e-4)  # modulus E at 0


def test_densifying_foam_plateau_and_lock_up():
    """Gibson & Ashby foam: flat plateau near 0.05 E, steep rise towards eps_D."""
    s = law_pressure("gibson_ashby", np.array([0.15, 0.25, 0.6, 0.68]), 0.72)
    assert 0.05 < s[0] < 0.056 and 0.05 < s[1] < 0.066  # plateau
    assert s[3] > 3.0 * s[2] > 10 * 0.05  # densification
    # beyond the cap (0.95 eps_D) the tangent continuation stays finite and C1
    ec = 0.95 * 0.72
    lo, hi = law_pressure("gibson_ashby", [ec - 1e-9, ec + 1e-9], 0.72)
    assert hi == pytest.approx(lo, rel=1e-6) and np.isfinite(law_pressure("gibson_ashby", 2.0))


@pytest.mark.parametrize("law", ["neo_hookean", "gibson_ashby"])
def test_tube_force_indentation_curve_and_energy(law):
    """Strip-wise force of a tube vs an adaptive quadrature of the textbook pressure;
    the stored energy vs the integral of the force over the indentation."""
    depths = [2e-4, 1e-3, 2.5e-3, 4e-3]
    got = law_area(law, np.array(depths), np.full(4, R), LF)
    ref = [_tube_quad(law, d) for d in depths]
    assert np.allclose(got, ref, rtol=1e-7, atol=0)
    for d in depths:
        work = quad(lambda x: float(law_area(law, np.array([x]), np.array([R]), LF)[0]), 0, d,
                    epsabs=0, epsrel=1e-12, limit=200)[0]  # fmt: skip
        assert float(law_volume(law, np.array([d]), np.array([R]), LF)[0]) == pytest.approx(
            work, rel=1e-8
        )


def test_kelvin_voigt_hysteresis_loop_area():
    """Loop area of sigma(eps) over one cycle of eps = eps0 + a sin(w t): pi eta_v w a^2
    (the elastic part stores and returns), pi tan(delta) E a^2 at the reference frequency."""
    E, tan_d, f_ref = 5.5e6, 0.3, 50.0
    for f in (f_ref, 20.0):
        w = 2 * math.pi * f
        t = np.linspace(0.0, 1.0 / f, 20001)
        eps0, a = 0.2, 0.05
        eps, rate = eps0 + a * np.sin(w * t), a * w * np.cos(w * t)
        sig = kelvin_voigt_pressure("neo_hookean", eps, rate, E, tan_d, f_ref)
        area = np.trapezoid(sig * rate, t)  # closed loop integral of sigma d eps
        eta_v = tan_d * E / (2 * math.pi * f_ref)
        assert area == pytest.approx(math.pi * eta_v * w * a * a, rel=1e-8)
    assert np.trapezoid(sig * 0 + E * law_pressure("neo_hookean", eps) * rate, t) == (
        pytest.approx(0.0, abs=1e-6 * area)
    )


def test_bonded_layer_modulus_is_gents():
    """E_c = E (1 + 2 k S^2), S = 50 mm / (4 x 7 mm), k = 0.53 (Lindley, IRHD 70)."""
    plain, bonded = ifmd_setting("head"), ifmd_setting("head", foam_bonded=True)
    S = 0.05 / (4 * 0.007)
    assert bonded.shape_factor == pytest.approx(S, rel=1e-15)
    assert bonded.pad_modulus / plain.pad_modulus == pytest.approx(1 + 2 * 0.53 * S * S,
                                                                   rel=1e-14)  # fmt: skip
    assert plain.pad_modulus == plain.foam.foundation_modulus  # off: the Winkler modulus
    # the contact force of the Winkler layer scales with the modulus
    face = Face.through(np.zeros(2), -math.pi / 2, 0.05, 48).moved_to(0.0)
    z0 = np.zeros((1, 2))
    seg = Segments(np.array([[-0.04, 0.007]]), np.array([[0.04, 0.006]]), np.array([R]),
                   np.zeros((1, 2, 2)), np.zeros((1, 2, 2)), z0, z0, ("bar",))  # fmt: skip
    a = foam_contact(seg, face, plain, 0.0, 0.0, 2).force
    b = foam_contact(seg, face, bonded, 0.0, 0.0, 2).force
    assert b / a == pytest.approx(1 + 2 * 0.53 * S * S, rel=1e-12)


def test_kelvin_voigt_strip_force_uses_the_contact_width():
    """A flat-lying tube at rate delta': f = f_e + (E/lf) dy (tan d / w) b(delta) delta'."""
    ifmd = ifmd_setting("head", foam_loss_factor=0.3)
    face = Face.through(np.zeros(2), -math.pi / 2, 0.05, 48).moved_to(0.0)
    depth, v = 2e-3, 0.4
    a, b = np.array([[-0.1, R - depth]]), np.array([[0.1, R - depth]])  # n = -z: depth
    seg = Segments(a, b, np.array([R]), np.zeros((1, 2, 2)), np.zeros((1, 2, 2)),
                   np.array([[0.0, -v]]), np.array([[0.0, -v]]), ("bar",))  # fmt: skip
    cs = foam_contact(seg, face, ifmd, 0.0, 0.0, 2)
    E, lf = ifmd.foam.young_modulus, ifmd.foam.thickness
    width = 2 * math.sqrt(2 * R * depth - depth**2)
    fe = E / lf * 0.05 * displaced_area(depth, R)
    fv = E / lf * 0.05 * 0.3 / (2 * math.pi * 50.0) * width * v
    assert cs.force == pytest.approx(float(fe + fv), rel=1e-12)
    assert contact_width(depth, R) == pytest.approx(width, rel=1e-14)


@pytest.mark.parametrize("overrides", [{"foam_law": "neo_hookean"},
                                       {"foam_law": "gibson_ashby", "foam_loss_factor": 0.2},
                                       {"foam_bonded": True}])  # fmt: skip
def test_fast_contact_equals_reference_contact_for_the_laws(overrides):
    """The strip grid (fast) and the strip-by-strip law (reference) agree for each law."""
    robot = rmin_pin.load("rmin")
    geo, ifmd = LinkGeometry(robot), ifmd_setting("head", **overrides)
    rm = reduced_model(robot)
    n = 0
    for qg, dqg in sample_working_mode_states(robot, 3, seed=2):
        rd = rm.reduced_dynamics(qg, dqg)
        x = robot.point("O23", rd.q)
        face = Face.through(x, -math.pi / 4, 0.05, 48)
        face = face.moved_to(float(face.n @ x) - 2e-3)
        fast, ref = FoamContact(geo, face, ifmd), ReferenceContact(geo, face, ifmd)
        for xi in (0.0, 1e-3, 5e-3):
            a = fast(rd.q, rd.dq, xi, 0.1, energy=True)
            b = ref(rd.q, rd.dq, xi, 0.1, energy=True)
            n += a.active > 0
            assert a.force == pytest.approx(b.force, rel=1e-12, abs=1e-12)
            assert a.elastic_energy == pytest.approx(b.elastic_energy, rel=1e-12, abs=1e-15)
            assert np.allclose(rd.S.T @ a.generalized_force, rd.S.T @ b.generalized_force,
                               rtol=1e-11, atol=1e-11)  # fmt: skip
    assert n > 0


def test_nonlinear_foam_force_is_the_gradient_of_its_stored_energy():
    """neo-Hookean pad, no damping: the generalised force of a tilted bar is -dU/dq."""
    ifmd = ifmd_setting("head", restitution=1.0, foam_law="neo_hookean")
    face = Face.through(np.zeros(2), -0.8, ifmd.face_width, ifmd.n_strips).moved_to(0.0)
    n, t, half = face.n, face.t, 0.03

    def seg(q):
        x, z, th = q
        c, u = np.array([x, z]), np.array([math.cos(th), math.sin(th)])
        ja = np.array([[1.0, 0.0, half * math.sin(th)], [0.0, 1.0, -half * math.cos(th)]])
        jb = np.array([[1.0, 0.0, -half * math.sin(th)], [0.0, 1.0, half * math.cos(th)]])
        z0 = np.zeros((1, 2))
        return Segments((c - half * u)[None], (c + half * u)[None], np.array([R]), ja[None],
                        jb[None], z0, z0, ("bar",))  # fmt: skip

    q0 = np.array([*(0.003 - R) * n + 0.004 * t, math.atan2(t[1], t[0]) + 0.05])
    cs = foam_contact(seg(q0), face, ifmd, 0.0, 0.0, 3, energy=True)
    assert cs.active > 3
    grad = np.zeros(3)
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = 1e-7
        up = foam_contact(seg(q0 + dq), face, ifmd, 0.0, 0.0, 3, energy=True).elastic_energy
        dn = foam_contact(seg(q0 - dq), face, ifmd, 0.0, 0.0, 3, energy=True).elastic_energy
        grad[i] = (up - dn) / 2e-7
    assert np.allclose(cs.generalized_force, -grad, rtol=2e-3, atol=1e-3 * abs(grad).max())


@pytest.mark.parametrize(("field", "value"), [("law", "ogden"), ("relative_density", 0.6),
                                              ("bonded", 1), ("loss_factor", -0.1),
                                              ("loss_frequency", 0.0)])  # fmt: skip
def test_bad_foam_options_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        Foam(70.0, 0.007, **{field: value})
