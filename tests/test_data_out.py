"""Results saved to files (issue 17, "Data out"): round trips and cross-checks."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import rmin_pin
from rmin_pin.core.robot import PointForce
from rmin_pin.dynamics import lagrange
from rmin_pin.files import load_record, load_series, save_csv, save_record, series_columns
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
from rmin_pin.safety.stiffness import contact_stiffness
from rmin_pin.statics.equilibrium import Equilibrium
from rmin_pin.statics.kinematostatics import kinemato_static


def test_record_round_trip_and_csv_at_full_precision(tmp_path):
    rng = np.random.default_rng(17)
    series = {"t": np.linspace(0.0, 1.0, 7), "x": rng.normal(size=(7, 3)), "none": None}
    scalars = {"a": 1.5, "b": [1, 2], "c": None}
    js, npz = save_record(tmp_path / "run.json", scalars, series)
    assert (js.name, npz.name) == ("run.json", "run.npz")
    back_scalars, back = load_record(tmp_path / "run")
    assert back_scalars == scalars and set(back) == {"t", "x"}
    for k in back:
        np.testing.assert_array_equal(back[k], series[k])
    cols = series_columns(series, {"x": ("u", "v", "w")})
    assert list(cols) == ["t", "u", "v", "w"]
    save_csv(tmp_path / "run.csv", cols)
    table = np.loadtxt(tmp_path / "run.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 0], series["t"])
    np.testing.assert_array_equal(table[:, 1:], series["x"])
    assert not list(tmp_path.glob(".*.tmp"))
    with pytest.raises(ValueError, match="different lengths"):
        series_columns({"t": np.zeros(3), "x": np.zeros(4)})


@pytest.fixture(scope="module")
def fivebar_sp():
    return simulate_impact(ImpactScenario("fivebar", "Sp", "head", 1.0))


def test_contact_point_speed_series_against_finite_differences(fivebar_sp):
    """|vi(t)| (Pinocchio point Jacobian on the plant state) against central differences
    of P placed by the Lagrange closure of the logged qg."""
    res = fivebar_sp
    robot = rmin_pin.load("fivebar")
    p = np.array([robot.point("P", lagrange.closure(robot.params, qg)) for qg in res.qg])
    v = np.linalg.norm(np.gradient(p, res.t, axis=0), axis=1)
    np.testing.assert_allclose(res.contact_point_speed[1:-1], v[1:-1], rtol=2e-2)
    k = int(np.argmin(np.abs(res.t)))
    assert res.contact_point_speed[k] == pytest.approx(res.contact_speed, rel=1e-3)


def test_impact_result_save_load_and_frame(fivebar_sp, tmp_path):
    pd = pytest.importorskip("pandas")
    res = fivebar_sp
    js, npz = res.save(tmp_path / "impact")
    scalars, series = load_record(js)
    assert json.loads(json.dumps(res.to_dict())).items() <= scalars.items()
    assert scalars["design"]["name"] == "fivebar" and scalars["digest"]  # self-describing
    assert scalars["peak_force_N"] == res.peak_force and "profile" not in scalars
    for key, value in res.series().items():
        np.testing.assert_array_equal(series[key], value)
    assert series["sensor_filtered_N"].max() == res.peak_force
    frame = res.to_frame()
    assert list(frame.columns) == ["t_s", "sensor_force_N", "contact_force_N",
                                   "contact_point_speed_m_s", "q11_rad", "q21_rad"]
    res.save_csv(tmp_path / "impact.csv")
    back = pd.read_csv(tmp_path / "impact.csv")
    np.testing.assert_array_equal(back.to_numpy(), frame.to_numpy())
    np.testing.assert_array_equal(back[["q11_rad", "q21_rad"]].to_numpy(), res.qg)
    assert set(load_series(npz)) == set(res.series())


def test_trajectory_round_trip(rmin, tmp_path):
    from rmin_pin.dynamics import reduced as dyn
    from rmin_pin.dynamics.simulate import Trajectory, simulate

    qe = dyn.free_equilibrium(rmin)
    tr = simulate(rmin, qe + 0.02, np.zeros(4), 0.02, dt=1e-3)
    tr.save(tmp_path / "traj")
    back = Trajectory.load(tmp_path / "traj.npz")
    assert back.to_dict() == tr.to_dict()
    for key, value in tr.series().items():
        if value is None:
            assert getattr(back, key) is None
        else:
            np.testing.assert_array_equal(getattr(back, key), value)
    np.testing.assert_array_equal(back.energy_balance_error, tr.energy_balance_error)
    frame = tr.to_frame()
    assert frame.shape[0] == tr.t.size
    np.testing.assert_array_equal(frame[["qg.q11", "qg.q21", "qg.q12", "qg.q22"]].to_numpy(), tr.qg)


def test_tracking_result_round_trip(fivebar, tmp_path):
    from rmin_pin.control.tracking import TrackingResult, track
    from rmin_pin.control.trajectory import motor_reference, reference_move

    ref = motor_reference(fivebar, reference_move(), dt=2e-3)
    res = track(fivebar, ref, t_before=0.0, t_after=0.0)
    res.save(tmp_path / "track")
    back = TrackingResult.load(tmp_path / "track")
    assert back.passive is None and back.to_dict() == res.to_dict()
    for key, value in res.series().items():
        if value is not None:
            np.testing.assert_array_equal(getattr(back, key), value)
    assert back.summary() == res.summary()
    assert res.to_frame().shape == (res.t.size, 1 + 2 * 8)


def test_equilibrium_save(rmin, tmp_path):
    eq = rmin_pin.forward_geometrico_static(rmin, [-1.9, -0.6])
    eq.save(tmp_path / "eq.json")
    back = json.loads((tmp_path / "eq.json").read_text())
    assert eq.to_dict().items() <= back.items() and back["design_hash"] == eq.design_hash
    assert back["design"]["spring"]["stiffness"] == 111.2  # the design is embedded
    np.testing.assert_array_equal(back["qd"], eq.qd)


def _assert_same_equilibrium(a, b):
    for f in dataclasses.fields(a):
        if not f.init:
            continue
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "forces":
            assert [p.point for p in x] == [p.point for p in y]
            for p, q in zip(x, y, strict=True):
                np.testing.assert_array_equal(q.force, p.force)
        elif isinstance(x, np.ndarray) or x is None:
            assert (x is None) == (y is None), f.name
            if x is not None:
                np.testing.assert_array_equal(y, x, err_msg=f.name)
        else:
            assert x == y and type(x) is type(y), f.name


@pytest.mark.parametrize(
    "name, extra",
    [("rmin", {}), ("fivebar", {}), ("rmin", {"stop.angle_deg": 10.0})],
)
def test_equilibrium_load_round_trip(name, extra, tmp_path):
    """save -> load gives the same equilibrium, and the models that read its Hessian and
    closure Jacobian (kinemato-statics, stiffness) give the same numbers on both."""
    robot = rmin_pin.load(name, **extra)
    force = PointForce("O12", np.array([1.5, -2.0]))
    eq = rmin_pin.inverse_geometrico_static(robot, [0.15, -0.46], payload=0.2, forces=[force])
    paths = eq.save(tmp_path / "eq")
    assert [p.suffix for p in paths] == [".json", ".npz"]
    back = Equilibrium.load(tmp_path / "eq.npz")
    _assert_same_equilibrium(eq, back)
    assert (eq.stop_torques is not None) == ("stop.angle_deg" in extra)
    ks, ks_back = kinemato_static(robot, eq), kinemato_static(robot, back)
    np.testing.assert_array_equal(ks_back.G_PD, ks.G_PD)
    np.testing.assert_array_equal(
        contact_stiffness(robot, back, "P").matrix, contact_stiffness(robot, eq, "P").matrix
    )
