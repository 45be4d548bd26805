"""No NaN leaves a public function, solver options and contact points are checked
(issue 16, items 5 and 6)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rmin_pin.cli import EXIT_DOMAIN, EXIT_INPUT, main
from rmin_pin.dynamics.reduced import free_equilibrium, reduced_dynamics
from rmin_pin.dynamics.simulate import simulate
from rmin_pin.errors import ModelError, NumericalError, RMinError
from rmin_pin.safety.stiffness import contact_stiffness
from rmin_pin.statics.equilibrium import forward_geometrico_static
from rmin_pin.statics.newton import TOL_MAX

QA = [-2.68007, 0.46382]  # [rad]


@pytest.fixture(scope="module")
def rest(rmin):
    """The free equilibrium qg of R-Min."""
    return free_equilibrium(rmin)


# ------------------------------------------------------------------ item 5: no NaN
def test_numerical_error_is_a_package_error():
    assert issubclass(NumericalError, RMinError) and issubclass(NumericalError, FloatingPointError)


@pytest.mark.parametrize("dqg", [[1e154] * 4, [1e154, 0, 0, 0], [0, 0, 0, 3e200]])
def test_overflowing_rates_raise_naming_the_state(rmin, rest, dqg):
    with pytest.raises(NumericalError, match=r"dqg = \[.*e\+(154|200)"):
        reduced_dynamics(rmin, rest, dqg)


def test_overflowing_angles_raise_naming_the_state(rmin):
    with pytest.raises(NumericalError, match=r"qg = \[1e\+308"):
        reduced_dynamics(rmin, [1e308] * 4, [0.0] * 4)


def test_large_finite_rates_still_give_finite_dynamics(rmin, rest):
    rd = reduced_dynamics(rmin, rest, [1e6, 0, 0, 0])  # fast, not overflowing
    assert np.all(np.isfinite(rd.c)) and np.all(np.isfinite(rd.M))


def test_simulation_raises_instead_of_returning_nan(rmin, rest):
    with pytest.raises(NumericalError, match=r"t = "):
        simulate(rmin, rest, [1e154, 0, 0, 0], 0.01)


def test_cli_simulate_overflow_is_a_domain_error(tmp_path, capsys):
    out = tmp_path / "sim"
    code = main(["simulate", "--dqg", "1e154", "0", "0", "0", "--t", "0.01", "--out", str(out)])
    assert code == EXIT_DOMAIN
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("rmin-pin")]
    assert len(err) == 1 and "not finite" in err[0] and "dqg = [1e+154" in err[0]
    for f in out.glob("*.json") if out.exists() else ():
        assert "NaN" not in f.read_text()


def test_cli_simulate_summary_holds_no_nan(tmp_path):
    out = tmp_path / "sim"
    assert main(["simulate", "--t", "0.01", "--out", str(out)]) == 0
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    json.loads(text)


@pytest.mark.parametrize("rate", ["0", "-5", "nan", "inf"])
def test_cli_track_rate_is_checked(tmp_path, capsys, rate):
    assert main(["track", "--rate", rate, "--out", str(tmp_path)]) == EXIT_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--rate" in err[0]


# -------------------------------------------------------- item 6: solver options
@pytest.mark.parametrize("tol", [1e300, 1e-5, float("nan"), float("inf"), 0.0, -1e-10, True])
def test_bad_tolerances_are_refused(rmin, tol):
    with pytest.raises(ValueError, match="tol must be"):
        forward_geometrico_static(rmin, QA, tol=tol)


@pytest.mark.parametrize("max_iter", [-1, 0, 2.5, True])
def test_bad_iteration_limits_are_refused(rmin, max_iter):
    with pytest.raises(ValueError, match="max_iter must be an integer >= 1"):
        forward_geometrico_static(rmin, QA, max_iter=max_iter)


def test_the_loosest_tolerance_gives_an_equilibrium(rmin):
    loose = forward_geometrico_static(rmin, QA, tol=TOL_MAX)
    tight = forward_geometrico_static(rmin, QA)
    assert loose.residual < TOL_MAX
    # a residual below 1e-6 is an equilibrium: P within a few micrometres of the exact one
    assert np.linalg.norm(loose.p - tight.p) < 1e-4
    assert tight.residual < 1e-10


# ------------------------------------------------------- item 6: contact points
@pytest.mark.parametrize("d", ["5", "-0.01", "0.2000001"])
def test_a_point_beyond_its_link_is_refused(rmin, d):
    eq = forward_geometrico_static(rmin, QA)
    with pytest.raises(ModelError, match=r"off link_22.*\[0, 0\.2\] m"):
        contact_stiffness(rmin, eq, f"link_22@{d}")


def test_points_at_the_ends_of_a_link_are_its_joints(rmin, fivebar):
    eq = forward_geometrico_static(rmin, QA)
    q = eq.q
    length = rmin.params.legs[1][1].length
    np.testing.assert_allclose(rmin.point("link_22@0", q), rmin.point("O22", q), atol=1e-15)
    np.testing.assert_allclose(rmin.point(f"link_22@{length!r}", q), rmin.point("O23", q),
                               atol=1e-12)
    assert fivebar.point("link_22@0.2", np.zeros(fivebar.nq)).shape == (2,)
