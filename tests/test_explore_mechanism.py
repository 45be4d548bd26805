"""Design studies of any mechanism (issue 23 item 3): generator keys, metrics, baselines.

The keys are checked against an independent hand model of R-Min with torsion springs
(planar kinematics and the Lagrange equations of each leg, solved by scipy), the study's
baseline row against an independent evaluation of the baseline.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

import rmin_pin
from rmin_pin.cli import main
from rmin_pin.errors import InputError
from rmin_pin.mechanism.builtins import mechanism_keys, rmin_torsion, three_rrr
from rmin_pin.robots.registry import robot_parameters

#: The built-ins' content hashes on main without keys (issue 22's numbers and the impact
#: configurations of issue 23 item 2), computed on main's generators before the merge.
HASH_3RRR = "dc8f874f08bc01d971aa84ecd319cb0f064183a83fa75ff8fa66dd9aeee02984"
HASH_TORSION = "da65d97686da1faf839b6f3014cbf6b8bc317a2410bfccc12d5c6cef5245c9dc"


# ------------------------------------------------------------------ generator keys
def test_default_keys_give_the_builtins_hashes():
    assert three_rrr().mechanism_hash == HASH_3RRR
    assert rmin_torsion().mechanism_hash == HASH_TORSION
    defaults = {k: v for k, v in mechanism_keys("3rrr").items()}
    assert three_rrr(**defaults).mechanism_hash == HASH_3RRR
    assert rmin_torsion(**{"torsion.stiffness": 2.0, "torsion.rest_angle": 0.0,
                           "proximal.mass": 6.92}).mechanism_hash == HASH_TORSION
    assert rmin_pin.load("rmin_torsion").mechanism_hash == HASH_TORSION
    other = rmin_pin.load("rmin_torsion", **{"torsion.stiffness": 5.0})
    assert other.mechanism_hash != HASH_TORSION
    assert [s.stiffness for s in other.mechanism.torsion_springs] == [5.0, 5.0]
    assert rmin_pin.load("3rrr", **{"distal.length": 0.25}).mechanism_hash != HASH_3RRR


@pytest.mark.parametrize(
    ("source", "keys", "culprit"),
    [
        ("rmin_torsion", {"torsion.stiffness": -1.0}, "torsion.stiffness"),
        ("rmin_torsion", {"torsion.stiffness": math.nan}, "torsion.stiffness"),
        ("rmin_torsion", {"torsion.rest_angle": 4.0}, "torsion.rest_angle"),
        ("rmin_torsion", {"torsion.stifness": 1.0}, "torsion.stifness"),
        ("rmin_torsion", {"spring.stiffness": 100.0}, "spring.stiffness"),  # no preload bar
        ("rmin_torsion", {"proximal.mass": -1.0}, "proximal.mass"),
        ("3rrr", {"platform.mass": 0.0}, "platform.mass"),
        ("3rrr", {"base.radius": 1.0}, "base.radius"),  # legs cannot reach
        ("3rrr", {"motor.torque_limit": "x"}, "motor.torque_limit"),
    ],
)
def test_bad_keys_are_refused_naming_the_key(source, keys, culprit):
    with pytest.raises(InputError, match=culprit.replace(".", r"\.")):
        rmin_pin.load(source, **keys)


def test_keys_on_files_are_refused(tmp_path):
    from rmin_pin.mechanism.files import write_mechanism

    write_mechanism(three_rrr(), tmp_path)
    with pytest.raises(InputError, match="built-in generator"):
        rmin_pin.load(tmp_path, **{"base.radius": 0.3})


def _hand_equilibrium(k: float, rest: float, p=(0.0, -0.48)):
    """R-Min with torsion springs held at P by its motors, by hand: each leg a chain of
    three links from O_i1 = (-+b, 0) (absolute angles summed from +x towards +z), its
    tip at P, and the Lagrange equations of each leg dU_i/dq_i = (tau_i, 0, 0) + J_i^T
    f_i with f_2 = -f_1 (the force of one leg on the other), solved by scipy."""
    params = robot_parameters("rmin")
    b, g = params.base_half_width, 9.81

    def chain(q, i):
        """Joints O_i1.., tip and (mass, com) of each link of leg i."""
        x0 = -b if i == 0 else b
        joints, coms, th = [np.array([x0, 0.0])], [], 0.0
        for qj, link in zip(q, params.legs[i], strict=True):
            th += qj
            u = np.array([math.cos(th), math.sin(th)])
            coms.append((link.mass, joints[-1] + link.com * u))
            joints.append(joints[-1] + link.length * u)
        return joints, coms

    def leg_terms(q, i):
        """Tip, its Jacobian (column j: perp(tip - O_ij), perp(x, z) = (-z, x)) and dU/dq."""
        joints, coms = chain(q, i)
        tip = joints[-1]
        J = np.array([[-(tip - o)[1], (tip - o)[0]] for o in joints[:3]]).T
        dU = np.array([sum(m * g * (c[0] - joints[j][0]) for m, c in coms[j:])
                       for j in range(3)])  # fmt: skip
        dU[2] += k * (q[2] - rest)
        return tip, J, dU

    def residual(x):
        q1, q2, f, tau = x[0:3], x[3:6], x[6:8], x[8:10]
        r = []
        for q, i, fi in ((q1, 0, f), (q2, 1, -f)):
            tip, J, dU = leg_terms(q, i)
            r += [tip - p, dU - np.array([tau[i], 0, 0]) - J.T @ fi]
        return np.concatenate(r)

    guess = dict(rmin_torsion().home.q)  # straight arms, not the equilibrium
    x0 = np.array([guess[n] for n in ("q11", "q12", "q13", "q21", "q22", "q23")] + [0.0] * 4)
    x, _, ok, msg = fsolve(residual, x0, full_output=True, xtol=1e-14)
    assert np.max(np.abs(residual(x))) < 1e-10, msg
    return x[:6], x[8:10]


@pytest.mark.parametrize(("k", "rest"), [(1.0, 0.0), (2.0, 0.0), (5.0, 0.0), (2.0, 0.2)])
def test_torsion_keys_change_the_home_torques_as_the_torsion_law_predicts(k, rest):
    mm = rmin_pin.load("rmin_torsion", **{"torsion.stiffness": k, "torsion.rest_angle": rest})
    eq = mm.home_equilibrium
    q, tau = _hand_equilibrium(k, rest)
    assert eq.q == pytest.approx(q, abs=1e-7)
    assert eq.motor_torques == pytest.approx(tau, abs=1e-6)


def test_torsion_stiffness_moves_the_home_torques():
    taus = [rmin_pin.load("rmin_torsion", **{"torsion.stiffness": k}).home_equilibrium
            .motor_torques for k in (1.0, 2.0, 5.0)]  # fmt: skip
    assert abs(taus[0][0] - taus[2][0]) > 1e-3


def test_set_on_the_mechanism_commands(tmp_path, capsys):
    import json

    argv = ["gsm", "--robot", "rmin_torsion", "--set", "torsion.stiffness=5", "--p", "0",
            "-0.48"]
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    want = rmin_pin.load("rmin_torsion", **{"torsion.stiffness": 5.0}).home_equilibrium
    assert printed["motor_torques"] == pytest.approx(want.motor_torques.tolist(), abs=1e-9)
    assert main(["gsm", "--robot", "rmin_torsion", "--set", "torsion.stiffness=-5", "--p",
                 "0", "-0.48"]) == 2
    err = capsys.readouterr().err.strip()
    assert "torsion.stiffness" in err and "\n" not in err


# ------------------------------------------------------------------ studies
@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as c:
        yield c


GRID = ["torsion.stiffness=1,5"]
COARSE = 0.05  #: [m] cells of the tests' workspace maps


def test_tiny_study_writes_table_and_ratios_with_the_baseline_found_by_hash(tmp_path, client):
    """The baseline is a design file under another name with the five-bar's numbers: its
    row is the five-bar's content hash; the row equals an independent evaluation (the
    family core's kr and m_eff at Table 4, the workspace map of the mechanism core), the
    ratios the division of the table's rows."""
    import pandas as pd

    from rmin_pin.explore.mechanism_sweep import explore_mechanism
    from rmin_pin.explore.metrics import check_configuration, safety_metric
    from rmin_pin.mechanism.builtins import from_design
    from rmin_pin.mechanism.loading import load_mechanism
    from rmin_pin.mechanism.workspace import mechanism_workspace
    from rmin_pin.robots.design_file import write_design
    from rmin_pin.robots.naming import BUILTIN_HASHES

    five = rmin_pin.design_of("fivebar")
    import dataclasses

    mine = write_design(dataclasses.replace(five, name="mine"), tmp_path / "mine.toml")
    study = explore_mechanism("rmin_torsion", GRID, "workspace,safety", tmp_path / "et",
                              baselines=[str(mine)], resolution=COARSE, client=client,
                              progress=False)  # fmt: skip
    df = pd.read_csv(tmp_path / "et" / "results.csv")
    assert len(df) == 3 and study.baselines[0].design_hash == BUILTIN_HASHES["fivebar"]
    base = df[df["design_hash"] == BUILTIN_HASHES["fivebar"]].iloc[0]
    assert base["name"] == "mine" and base["kind"] == "family"
    robot = rmin_pin.load("fivebar")  # the family core
    family = safety_metric(robot, {c: check_configuration(robot, c) for c in
                                   ("Co", "Cp", "So", "Sp")})  # fmt: skip
    for c in ("Co", "Cp", "So", "Sp"):
        for col in (f"safety.{c}.kr_N_per_m", f"safety.{c}.m_eff_kg"):
            assert base[col] == pytest.approx(family[col], rel=1e-9), col
    mm = load_mechanism(from_design(five))
    area = mechanism_workspace(mm, mm.home_equilibrium, COARSE).area
    assert base["workspace.area_m2"] == pytest.approx(area, rel=1e-12)
    ratios = pd.read_csv(tmp_path / "et" / "ratios.csv")
    assert len(ratios) == 3 and set(ratios["baseline_hash"]) == {BUILTIN_HASHES["fivebar"]}
    for _, row in ratios.iterrows():
        rec = df[df["design_hash"] == row["design_hash"]].iloc[0]
        for col in ("workspace.area_m2", "safety.Co.m_eff_kg", "safety.m_eff_max_kg"):
            assert row[col] == pytest.approx(rec[col] / base[col], rel=1e-12)
    own = ratios[ratios["design_hash"] == BUILTIN_HASHES["fivebar"]].iloc[0]
    assert own["safety.kr_max_N_per_m"] == 1.0
    k = {d.design_hash: dict(d.keys)["torsion.stiffness"] for d in study.designs}
    assert sorted(k.values()) == [1.0, 5.0]
    assert (tmp_path / "et" / "pareto.csv").is_file()
    from rmin_pin.explore.evaluation import evaluate

    one = evaluate("rmin_torsion", "workspace,safety", resolution=COARSE,
                   overrides={"torsion.stiffness": 5.0})
    row = df[df["design_hash"] == one["design_hash"]].iloc[0]
    for col in ("workspace.area_m2", "safety.Co.kr_N_per_m", "safety.Sp.m_eff_kg"):
        assert row[col] == pytest.approx(one[col], rel=1e-12)


def test_study_resumes_and_evaluates_only_what_is_missing(tmp_path, client):
    import pandas as pd

    from rmin_pin.explore.mechanism_sweep import explore_mechanism
    from rmin_pin.robots.naming import BUILTIN_HASHES

    kw = dict(baselines=["fivebar", "rmin"], resolution=COARSE, client=client, progress=False)
    first = explore_mechanism("rmin_torsion", GRID, "safety", tmp_path, **kw)
    records = tmp_path / "records"
    stamps = {p.name: p.stat().st_mtime_ns for p in records.glob("*.json")}
    assert len(stamps) == 4
    ratios = pd.read_csv(tmp_path / "ratios.csv")  # every row over each baseline
    assert len(ratios) == 8 and set(ratios["baseline_hash"]) == {BUILTIN_HASHES["fivebar"],
                                                                 BUILTIN_HASHES["rmin"]}
    lost = sorted(stamps)[0]
    (records / lost).unlink()  # a run killed before this record
    again = explore_mechanism("rmin_torsion", GRID, "safety", tmp_path, **kw)
    after = {p.name: p.stat().st_mtime_ns for p in records.glob("*.json")}
    assert {k: v for k, v in after.items() if k != lost} == {
        k: v for k, v in stamps.items() if k != lost}
    cols = [c for c in first.table if not c.startswith("time.") and c != "wall_time_s"]
    assert first.table[cols].equals(again.table[cols])
    with pytest.raises(rmin_pin.ParameterError, match="other settings"):
        explore_mechanism("rmin_torsion", GRID, "workspace", tmp_path, **kw)


@pytest.mark.parametrize(
    ("vary", "culprit"),
    [
        (["torsion.stifness=1,2"], "torsion.stifness"),
        (["torsion.stiffness=-1,2"], "torsion.stiffness"),
        (["spring.stiffness=1,2"], "spring.stiffness"),
        (["torsion.stiffness=1,1"], "torsion.stiffness"),
        (["working_mode.q11=1,2"], "working_mode.q11"),
        ([], "vary"),
    ],
)
def test_bad_studies_fail_before_any_work(tmp_path, vary, culprit):
    from rmin_pin.explore.mechanism_sweep import explore_mechanism

    out = tmp_path / "never"
    with pytest.raises((InputError, rmin_pin.ParameterError), match=culprit.replace(".", r"\.")):
        explore_mechanism("rmin_torsion", vary, "safety", out, baselines=["fivebar"])
    assert not out.exists()
    with pytest.raises(InputError, match="--baseline nowhere"):
        explore_mechanism("rmin_torsion", GRID, "safety", out, baselines=["nowhere"])
    assert not out.exists()


def test_impact_without_the_pipeline_is_refused_in_one_line(tmp_path, capsys, monkeypatch):
    import importlib

    evaluation = importlib.import_module("rmin_pin.explore.mechanism_evaluation")
    monkeypatch.setattr(evaluation, "impact_available", lambda: False)  # an install without it
    argv = ["explore", "--robot", "rmin_torsion", "--vary", "torsion.stiffness=1,2",
            "--metrics", "workspace,safety,impact", "--baseline", "fivebar", "--out",
            str(tmp_path / "never")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "impact" in err and "\n" not in err
    assert not (tmp_path / "never").exists()


def test_cli_study_prints_its_baseline_and_table(tmp_path, capsys, client):
    import json

    argv = ["explore", "--robot", "3rrr", "--vary", "distal.mass=0.3,0.5", "--metrics",
            "safety", "--baseline", "3rrr", "--scheduler", client.scheduler.address,
            "--out", str(tmp_path), "--no-progress"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["baselines"] == {"3rrr": HASH_3RRR} and out["rows"] == 3
    import pandas as pd

    df = pd.read_csv(tmp_path / "results.csv").sort_values("design.distal.mass")
    assert df["design.distal.mass"].tolist() == [0.3, 0.4, 0.5]
    assert df["safety.m_eff_max_kg"].is_monotonic_increasing  # heavier links, heavier contact
    assert (tmp_path / "pareto.png").stat().st_size > 5_000


def test_family_study_names_its_default_baseline_and_writes_ratios(tmp_path, capsys, client):
    import json

    import pandas as pd

    from rmin_pin.robots.naming import BUILTIN_HASHES

    argv = ["explore", "--robot", "rmin", "--vary", "spring.stiffness=100,200", "--metrics",
            "workspace", "--resolution", "0.05", "--scheduler", client.scheduler.address,
            "--out", str(tmp_path), "--no-progress", "--no-plots"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["baselines"] == {"fivebar": BUILTIN_HASHES["fivebar"]}
    df = pd.read_csv(tmp_path / "results.csv")
    ratios = pd.read_csv(tmp_path / "ratios.csv")
    base = df[df["design_hash"] == BUILTIN_HASHES["fivebar"]]["workspace.area_m2"].item()
    assert len(ratios) == 3
    assert ratios["workspace.area_m2"].to_numpy() == pytest.approx(
        df["workspace.area_m2"].to_numpy() / base, rel=1e-12)
    argv[argv.index("--out") + 1] = str(tmp_path / "never")
    assert main([*argv, "--baseline", "rmin_torsion"]) == 2
    assert "R-Min family" in capsys.readouterr().err


def test_nsga2_search_over_a_generator_key_resumes_by_replaying(tmp_path, client):
    import json

    from rmin_pin.explore.mechanism_search import search_mechanism

    kw = dict(objectives=["safety.m_eff_max_kg", "safety.kr_max_N_per_m"],
              constraints=["safety.Co.max_torque_Nm<=23.9"], metrics="safety", out=tmp_path,
              n_trials=4, population=2, baselines=["fivebar"], progress=False)
    first = search_mechanism("rmin_torsion", ["torsion.stiffness=0.5:10"], client=client, **kw)
    stamps = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "records").glob("*.json")}
    again = search_mechanism("rmin_torsion", ["torsion.stiffness=0.5:10"], **kw)  # no cluster
    assert [t["params"] for t in again.trials] == [t["params"] for t in first.trials]
    assert stamps == {p.name: p.stat().st_mtime_ns for p in (tmp_path / "records").glob("*")}
    assert len(first.table) == 5 and first.pareto  # 4 trials and the baseline
    for t in first.trials:  # each trial's design is the generator at the suggested key
        want = rmin_pin.load("rmin_torsion", **t["params"]).mechanism_hash
        assert t["design_hash"] == want and t["state"] == "COMPLETE"
    assert json.loads((tmp_path / "search.json").read_text())["pareto"] == first.pareto
    assert (tmp_path / "ratios.csv").is_file()
    with pytest.raises(InputError, match="torsion.stiffness"):
        search_mechanism("rmin_torsion", ["torsion.stiffness=-1:10"], **kw)


def test_design_keys_of_a_generator(capsys):
    import json

    assert main(["design", "--robot", "rmin_torsion", "--keys", "--set",
                 "torsion.rest_angle=0.1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["torsion.rest_angle"] == 0.1 and out["torsion.stiffness"] == 2.0
    assert out["mechanism_hash"] == rmin_pin.load(
        "rmin_torsion", **{"torsion.rest_angle": 0.1}).mechanism_hash
    assert out["proximal.mass"] == robot_parameters("rmin").legs[0][0].mass


def test_impact_metric_of_the_five_bar_against_the_family_pipeline():
    """The study's impact metric on the five-bar as a mechanism (its tree plant, its
    capsules) against the family's impact pipeline on the same design (Co and Cp, head,
    1 m/s)."""
    from rmin_pin.explore.mechanism_evaluation import evaluate_mechanism, family_design
    from rmin_pin.explore.mechanism_impact import impact_available
    from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impacts

    if not impact_available():
        pytest.skip("the mechanism impact pipeline is not installed")
    five = rmin_pin.design_of("fivebar")
    rec = evaluate_mechanism(family_design(five), "impact")
    family = simulate_impacts([ImpactScenario(robot=five, config=c, body="head", speed=1.0)
                               for c in ("Co", "Cp")])  # fmt: skip
    for c, res in zip(("Co", "Cp"), family, strict=True):
        assert rec[f"impact.{c}.head.peak_force_N"] == pytest.approx(res.peak_force, rel=1e-4)
    assert rec["impact.worst_N"] == max(rec[f"impact.{c}.head.peak_force_N"]
                                        for c in ("Co", "Cp", "So", "Sp"))  # fmt: skip


def test_grid_with_fixed_keys():
    from rmin_pin.explore.mechanism_sweep import mechanism_grid

    grid = mechanism_grid("rmin_torsion", ["torsion.stiffness=1,5"], {"proximal.mass": 7.0})
    for d, k in zip(grid, (1.0, 5.0), strict=True):
        want = rmin_pin.load("rmin_torsion", **{"proximal.mass": 7.0, "torsion.stiffness": k})
        assert d.design_hash == want.mechanism_hash
        assert dict(d.keys)["proximal.mass"] == 7.0 and dict(d.keys)["torsion.stiffness"] == k
    with pytest.raises(InputError, match="proximal.mass"):
        mechanism_grid("rmin_torsion", ["torsion.stiffness=1,5"], {"proximal.mass": -7.0})


def test_mechanism_front_keeps_complete_rows_only():
    """Hand-made table: the largest area (maximised) against the worst force (minimised);
    a worst force over fewer simulated configurations stays off the front."""
    import pandas as pd

    from rmin_pin.explore.mechanism_sweep import mechanism_front

    frame = pd.DataFrame({
        "design_hash": ["a", "b", "c", "d", "e"],
        "workspace.area_m2": [0.40, 0.41, 0.45, 0.39, 0.42],
        "impact.worst_N": [200.0, 250.0, 100.0, 260.0, None],
        "impact.n_simulated": [4, 4, 2, 4, 0],
    })  # fmt: skip
    front = mechanism_front(frame, [("workspace.area_m2", True), ("impact.worst_N", False)])
    assert list(front["design_hash"]) == ["b", "a"]  # d is dominated by a; c incomplete
