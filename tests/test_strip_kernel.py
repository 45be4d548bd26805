"""The compiled strip kernel (issue 27) against the numpy form of the same law and the
per-strip reference of rmin_pin.impact.contact.foam (independent evaluations of Sec. 5.1.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rmin_pin.impact.contact.foam import Face, Segments, strip_loads
from rmin_pin.impact.contact.ifmd import ifmd_setting
from rmin_pin.impact.contact.strip_grid import Capsule, GridLoads, StripGrid, grid_loads


def _random_capsules(rng, face: Face, k: int) -> list[Capsule]:
    """k capsules in front of the face, some reaching through it."""
    caps = []
    for _ in range(k):
        mid = face.center + face.t * rng.uniform(-0.03, 0.03) + face.n * rng.uniform(-0.02, 0.01)
        ang = rng.uniform(-math.pi, math.pi)
        half = 0.5 * rng.uniform(0.02, 0.3) * np.array([math.cos(ang), math.sin(ang)])
        a, b = mid - half, mid + half
        caps.append(Capsule(*a, *b, rng.choice([0.01, 0.015]), *rng.normal(0, 1, 4)))
    return caps


def _reference(caps, face, ifmd, surface, dxi):
    """Per-capsule sums by the per-strip reference (foam.strip_loads)."""
    seg = Segments(
        np.array([[c.ax, c.az] for c in caps]), np.array([[c.bx, c.bz] for c in caps]),
        np.array([c.radius for c in caps]), None, None,
        np.array([[c.vax, c.vaz] for c in caps]), np.array([[c.vbx, c.vbz] for c in caps]),
        tuple(f"c{j}" for j in range(len(caps))),
    )  # fmt: skip
    return strip_loads(seg, face, ifmd, surface - face.surface, dxi)


@pytest.mark.parametrize("linear", [False, True])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_kernel_equals_numpy_form_and_per_strip_reference(k, linear):
    ifmd = ifmd_setting("head")
    if linear:
        ifmd = ifmd.with_(linear_stiffness=2.0e4)
    face = Face.through(np.array([0.1, 0.3]), -0.7, 0.05, 48)
    grid = StripGrid(face, ifmd)
    rng = np.random.default_rng(10 + k)
    loaded = gaps = 0
    for _ in range(80):
        caps = _random_capsules(rng, face, k)
        surface = face.surface + rng.uniform(0.0, 0.04)
        dxi = rng.normal(0.0, 0.5)
        a = grid_loads(caps, grid, surface, dxi, details=True, energy=True)
        b = grid_loads(caps, grid, surface, dxi, details=True, energy=True, compiled=False)
        ref = _reference(caps, face, ifmd, surface, dxi)
        if not isinstance(a, GridLoads):
            assert not isinstance(b, GridLoads) and not hasattr(ref, "force")
            assert a == pytest.approx(b, rel=1e-13, abs=1e-16)  # (the reference's gap is
            gaps += 1  # that of the whole capsules, not of their part in front of the face)
            continue
        assert isinstance(b, GridLoads) and hasattr(ref, "force")
        loaded += 1
        assert a.active == b.active == ref.force.size
        assert a.force == pytest.approx(b.force, rel=1e-12, abs=1e-12)
        assert a.force == pytest.approx(float(ref.force.sum()), rel=1e-12, abs=1e-12)
        assert a.max_depth == pytest.approx(float(ref.depth.max()), rel=1e-13)
        diss = float(((ref.force - ref.elastic) * ref.rate).sum())
        assert a.dissipation_power == pytest.approx(diss, rel=1e-10, abs=1e-10)
        assert a.elastic_energy == pytest.approx(b.elastic_energy, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(a.link_forces, b.link_forces, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.array(a.end_forces), np.array(b.end_forces),
                                   rtol=1e-11, atol=1e-11)  # fmt: skip
        share = np.bincount(ref.capsule, weights=ref.force, minlength=k)
        np.testing.assert_allclose(a.link_forces, share, rtol=1e-12, atol=1e-12)
        assert a.link == b.link
        np.testing.assert_allclose(a.center, b.center, rtol=0, atol=1e-13)
        np.testing.assert_allclose(a.first, b.first, rtol=0, atol=1e-13)
    assert loaded >= 15 and gaps >= 5


def test_kernel_hands_a_capsule_along_n_to_the_reference():
    face = Face.through(np.array([0.0, 0.0]), 0.0, 0.05, 8)  # n = x
    grid = StripGrid(face, ifmd_setting("head"))
    along = Capsule(-0.05, 0.0, 0.01, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0)
    assert grid_loads([along], grid, 0.0, 0.0) is None
    assert grid_loads([along], grid, 0.0, 0.0, compiled=False) is None


@pytest.mark.parametrize(("name", "point", "body"), [("rmin", "O23", "head"),
                                                   ("fivebar", "P", "belly")])  # fmt: skip
def test_compiled_contact_equals_the_python_contact(name, point, body):
    """contact_kernel (joint states, broad phase, strips, tree force in one pass) =
    FoamContact in Python and numpy (compiled=False), every output."""
    import rmin_pin
    from rmin_pin.dynamics.reduced import reduced_model, sample_working_mode_states
    from rmin_pin.impact.contact.capsules import LinkGeometry
    from rmin_pin.impact.contact.model import FoamContact

    robot = rmin_pin.load(name)
    geo = LinkGeometry(robot)
    ifmd = ifmd_setting(body)
    rng = np.random.default_rng(3)
    seen = {"gap": 0, "loaded": 0, "multi": 0}
    for qg, dqg in sample_working_mode_states(robot, 8, seed=5):
        rd = reduced_model(robot).reduced_dynamics(qg, dqg)
        x = robot.point(point, rd.q)
        face = Face.through(x, -math.pi / 4 + rng.uniform(-0.3, 0.3), 0.05, 48)
        face = face.moved_to(float(face.n @ x) - 2e-3)
        fast = FoamContact(geo, face, ifmd)
        slow = FoamContact(geo, face, ifmd, compiled=False)
        assert fast.compiled and not slow.compiled
        for xi in (0.0, 1e-3, 5e-3, -0.02, 0.03, 0.2):
            for details, energy in ((False, False), (True, True)):
                a = fast(rd.q, rd.dq, xi, 0.1, details=details, energy=energy)
                b = slow(rd.q, rd.dq, xi, 0.1, details=details, energy=energy)
                assert a.active == b.active
                assert a.gap == pytest.approx(b.gap, rel=1e-13, abs=1e-16)
                np.testing.assert_allclose(a.generalized_force, b.generalized_force,
                                           rtol=1e-12, atol=1e-12)  # fmt: skip
                assert a.force == pytest.approx(b.force, rel=1e-13, abs=1e-13)
                assert a.elastic_energy == pytest.approx(b.elastic_energy, rel=1e-12, abs=1e-16)
                assert a.dissipation_power == pytest.approx(b.dissipation_power, rel=1e-11,
                                                            abs=1e-12)  # fmt: skip
                assert a.max_depth == pytest.approx(b.max_depth, rel=1e-13)
                if details and a.active:
                    assert a.link == b.link
                    assert a.link_forces.keys() == b.link_forces.keys()
                    np.testing.assert_allclose(list(a.link_forces.values()),
                                               list(b.link_forces.values()),
                                               rtol=1e-12, atol=1e-12)  # fmt: skip
                    np.testing.assert_allclose(a.center, b.center, rtol=0, atol=1e-13)
                    np.testing.assert_allclose(a.first, b.first, rtol=0, atol=1e-13)
                seen["gap"] += a.active == 0
                seen["loaded"] += a.active > 0
                seen["multi"] += details and a.active > 0 and len(a.link_forces) > 1
    assert seen["gap"] >= 4 and seen["loaded"] >= 8 and seen["multi"] >= 1, seen


def test_import_rmin_pin_does_not_import_numba():
    """The compiled kernel is imported at its first use (numba costs ~0.2-0.5 s)."""
    import subprocess
    import sys

    code = "import sys, rmin_pin, rmin_pin.impact.scenario.run; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("name", ["rmin", "fivebar"])
def test_family_legs_are_one_case_of_the_generic_capsule_contact(name):
    """The family's legs given as generic capsules (end points, rates and tree Jacobians
    from LinkGeometry's closed form, Eq. 1) through CapsuleContact (capsule_kernel,
    Q = J^T F) = FoamContact (contact_kernel: the legs in closed form, the same
    capsule_kernel, Q_ik = sum (X - O_ik) x F)."""
    import rmin_pin
    from rmin_pin.dynamics.reduced import reduced_model, sample_working_mode_states
    from rmin_pin.impact.contact.capsules import LinkGeometry
    from rmin_pin.impact.contact.model import CapsuleContact, FoamContact

    robot = rmin_pin.load(name)
    geo = LinkGeometry(robot)

    class Capsules:  # the generic form of the family's legs
        names, radius, nq = geo.names, geo.radius, geo.nq

        @staticmethod
        def capsule_states(q, dq):
            pts, vel = geo.joint_states(q, dq)
            eye = np.eye(geo.nq)
            ends, rates, jac = [], [], []
            for li, m in geo.segment_legs:
                ends.append([*pts[li][m], *pts[li][m + 1]])
                rates.append([*vel[li][m], *vel[li][m + 1]])
                jac.append(np.vstack([geo.point_jacobian(pts, li, m, eye),
                                      geo.point_jacobian(pts, li, m + 1, eye)]))  # fmt: skip
            J = np.array(jac).reshape(-1, geo.nq)
            return np.array(ends), np.array(rates), lambda F: F.reshape(-1) @ J

    ifmd = ifmd_setting("head")
    rng = np.random.default_rng(7)
    loaded = 0
    for qg, dqg in sample_working_mode_states(robot, 6, seed=8):
        rd = reduced_model(robot).reduced_dynamics(qg, dqg)
        x = robot.point("P", rd.q)
        face = Face.through(x, -math.pi / 4 + rng.uniform(-0.3, 0.3), 0.05, 48)
        face = face.moved_to(float(face.n @ x) - 2e-3)
        fam, gen = FoamContact(geo, face, ifmd), CapsuleContact(Capsules(), face, ifmd)
        for xi in (0.0, 1e-3, 5e-3, -0.02):
            a = fam(rd.q, rd.dq, xi, 0.1, details=True, energy=True)
            b = gen(rd.q, rd.dq, xi, 0.1, details=True, energy=True)
            assert (a.active, a.link) == (b.active, b.link)
            assert a.gap == pytest.approx(b.gap, rel=1e-13, abs=1e-16)
            assert a.force == pytest.approx(b.force, rel=1e-13, abs=1e-13)
            assert a.elastic_energy == pytest.approx(b.elastic_energy, rel=1e-13, abs=1e-16)
            # a strip over P (shared by both legs) loads either leg: compare S^T Q (Eq. 19)
            np.testing.assert_allclose(rd.S.T @ a.generalized_force,
                                       rd.S.T @ b.generalized_force, rtol=1e-11,
                                       atol=1e-11)  # fmt: skip
            loaded += a.active > 0
    assert loaded >= 6
