"""The model-form study (issue 18): registry, runner, tables, resume, CLI, figure."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import matplotlib.pyplot as plt
import pytest

from rmin_pin.cli import main
from rmin_pin.impact.scenario.model_options import ModelOption, apply_option
from rmin_pin.impact.scenario.run import simulate_impact
from rmin_pin.impact.scenario.setting import ImpactScenario
from rmin_pin.impact.studies.model_study import (
    MODEL_OPTIONS,
    UnknownOptionError,
    run_model_study,
    select_options,
    study_plan,
)
from rmin_pin.impact.studies.model_study_table import (
    RunRow,
    ratio_table,
    tornado_table,
)

GRID = {"bodies": ("head",), "configs": ("Co",), "speeds": (1.0,)}
OPTION = "foam_relation"  # ("gent", "qi"): "gent" is the default model's run
TABLES = ("runs.csv", "forces.csv", "ratios.csv", "tornado_rmin_Co_head_1.00.csv")


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("model_study")
    return run_model_study(out, select_options([OPTION]), processes=1, progress=False, **GRID)


# ------------------------------------------------------------------------ registry
@pytest.mark.parametrize("option", MODEL_OPTIONS, ids=lambda o: o.name)
def test_every_option_applies_to_a_default_scenario_and_changes_the_model(option):
    base = ImpactScenario()
    where, name = option.where, option.field
    # the option's default is today's model: read it back from the scenario or its IFMD
    if where == "ifmd":
        holder = base.ifmd()
        today = getattr(holder.foam, name[5:]) if name.startswith("foam_") else getattr(
            holder, name)
    elif where == "scenario":
        today = getattr(base, name)
    else:  # an option group held by the scenario (robot_model)
        today = getattr(getattr(base, where), name)
    assert today == option.default
    assert option.source and option.description
    for value in option.values:
        s = apply_option(base, option, value)
        if value == option.default:
            continue
        assert s != base
        if where == "ifmd":
            assert s.ifmd() != base.ifmd()
        elif where == "scenario":
            assert getattr(s, name) == value
        else:
            assert getattr(getattr(s, where), name) == value


def test_unknown_option_name_raises_before_any_work(tmp_path):
    with pytest.raises(UnknownOptionError, match="foam_restitution"):
        select_options(["no_such_option"])
    bad = ModelOption("bad", "ifmd.no_such_field", 0.0, (1.0,))
    with pytest.raises(ValueError, match="bad"):
        run_model_study(tmp_path / "s", (bad,), progress=False, **GRID)
    assert not (tmp_path / "s").exists()


def test_cli_unknown_option_exits_2(tmp_path, capsys):
    assert main(["impact-study", "--out", str(tmp_path / "s"), "--options", "nope"]) == 2
    assert "unknown model option 'nope'" in capsys.readouterr().err
    assert main(["impact-study", "--out", str(tmp_path / "s"), "--speeds", "0"]) == 2
    assert "speed must be finite and > 0" in capsys.readouterr().err
    assert not (tmp_path / "s" / "scenarios").exists()


def test_a_default_value_shares_the_default_run():
    plan = study_plan(select_options([OPTION]), **GRID)
    keys = {(r.option, r.label, r.scenario.robot_name): r.key for r in plan}
    assert keys[(OPTION, "gent", "rmin")] == keys[("default", "", "rmin")]
    assert keys[(OPTION, "qi", "rmin")] == "foam_relation=qi__rmin_Co_head_1.00"


# ------------------------------------------------------------------------- tables
def test_ratio_is_the_quotient_of_the_forces_of_runs_csv(study):
    runs = _csv(study.out / "runs.csv")
    assert len(runs) == 2 * 3  # (default, gent, qi) x (rmin, fivebar)
    assert len(list((study.out / "scenarios").glob("*.json"))) == 4  # gent = default
    force = {(r["option"], r["value"], r["robot"]): float(r["peak_force_N"]) for r in runs}
    ratios = {(r["option"], r["value"]): float(r["rmin_Co_head_1.00"])
              for r in _csv(study.out / "ratios.csv")}  # fmt: skip
    forces = {(r["option"], r["value"]): r for r in _csv(study.out / "forces.csv")}
    for (opt, val), r in ratios.items():
        assert r == force[(opt, val, "fivebar")] / force[(opt, val, "rmin")]
        row = forces[(opt, val)]
        assert float(row["fivebar_Co_head_1.00"]) / float(row["rmin_Co_head_1.00"]) == r
    (t,) = _csv(study.out / "tornado_rmin_Co_head_1.00.csv")
    assert (t["low"], t["high"]) == ("gent", "qi")
    assert float(t["r_low"]) == float(t["r_default"]) == ratios[("default", "")]
    assert float(t["r_high"]) == ratios[(OPTION, "qi")]
    assert float(t["swing"]) == abs(ratios[(OPTION, "qi")] - ratios[("default", "")])
    assert study.summary["most_influential"]["rmin_Co_head_1.00"]["option"] == OPTION


def test_default_and_option_rows_equal_a_direct_simulation(study):
    rows = {(r.option, r.value, r.robot): r.peak_force for r in study.rows}
    base = ImpactScenario(robot="rmin", config="Co", body="head", speed=1.0)
    direct = simulate_impact(base).peak_force
    assert math.isclose(rows[("default", "", "rmin")], direct, rel_tol=1e-12)
    qi = apply_option(replace(base, robot="fivebar"), select_options([OPTION])[0], "qi")
    assert math.isclose(rows[(OPTION, "qi", "fivebar")], simulate_impact(qi).peak_force,
                        rel_tol=1e-12)  # fmt: skip


def test_tornado_sorts_by_swing_and_a_failed_run_gives_no_ratio():
    opts = (ModelOption("a", "ifmd.restitution", 0.5, (0.3, 0.8)),
            ModelOption("b", "ifmd.face_width", 0.05, (0.03, 0.08)))  # fmt: skip

    def row(option, value, robot, force):
        return RunRow(option, value, "-", "foam", robot, "Co", "head", 1.0, force,
                      "ok" if math.isfinite(force) else "failed", "", "k")  # fmt: skip

    rows = [row("default", "", "rmin", 100.0), row("default", "", "fivebar", 400.0),
            row("a", "0.3", "rmin", 100.0), row("a", "0.3", "fivebar", 410.0),
            row("a", "0.8", "rmin", 100.0), row("a", "0.8", "fivebar", 390.0),
            row("b", "0.03", "rmin", 50.0), row("b", "0.03", "fivebar", 400.0),
            row("b", "0.08", "rmin", math.nan), row("b", "0.08", "fivebar", 400.0)]  # fmt: skip
    ratios = ratio_table(rows, ("rmin", "fivebar"))
    assert math.isnan(ratios[("b", "0.08")]["rmin_Co_head_1.00"])
    (first, second) = tornado_table(ratios, opts)["rmin_Co_head_1.00"]
    assert (first.option, first.r_low, first.swing) == ("b", 8.0, 4.0)
    assert math.isnan(first.r_high)
    assert second.option == "a"
    assert (second.d_low, second.d_high) == pytest.approx((0.1, -0.1), rel=1e-12)


# ------------------------------------------------------------------------- resume
def test_resume_recomputes_nothing_and_gives_the_same_tables(study, tmp_path):
    out = tmp_path / "staged"
    run_model_study(out, (), processes=1, progress=False, **GRID)  # default model only
    files = sorted((out / "scenarios").glob("*.json"))
    assert [p.name for p in files] == ["default__fivebar_Co_head_1.00.json",
                                       "default__rmin_Co_head_1.00.json"]  # fmt: skip
    first = {p.name: p.stat().st_mtime_ns for p in files}
    run_model_study(out, select_options([OPTION]), processes=1, progress=False, **GRID)
    after = {p.name: p.stat().st_mtime_ns for p in (out / "scenarios").glob("*.json")}
    assert {k: after[k] for k in first} == first  # the default runs were not recomputed
    for name in TABLES:
        assert (out / name).read_text() == (study.out / name).read_text(), name
    # an interrupted run: one record lost; only that one is computed again
    (out / "scenarios" / "foam_relation=qi__rmin_Co_head_1.00.json").unlink()
    again = run_model_study(out, select_options([OPTION]), processes=1, progress=False, **GRID)
    now = {p.name: p.stat().st_mtime_ns for p in (out / "scenarios").glob("*.json")}
    changed = {k for k in now if now[k] != after[k]}
    assert changed == {"foam_relation=qi__rmin_Co_head_1.00.json"}
    assert again.summary["records_found_at_start"] == 3
    for name in TABLES:
        assert (out / name).read_text() == (study.out / name).read_text(), name


# ------------------------------------------------------------------- CLI, figure
def test_cli_resumes_the_study_and_writes_the_figure(study, capsys):
    before = {p.name: p.stat().st_mtime_ns for p in (study.out / "scenarios").glob("*.json")}
    code = main(["impact-study", "--out", str(study.out), "--options", OPTION, "--configs",
                 "Co", "--bodies", "head", "--speeds", "1", "--no-progress"])  # fmt: skip
    assert code == 0
    after = {p.name: p.stat().st_mtime_ns for p in (study.out / "scenarios").glob("*.json")}
    assert after == before
    assert (study.out / "tornado_Co.png").stat().st_size > 0
    assert "rmin_Co_head_1.00: r = " in capsys.readouterr().out


def test_tornado_figure_has_a_panel_per_body_and_speed(study):
    from rmin_pin.viz.plots_model_study import tornado_figure, value_text

    fig = tornado_figure(study.tornado, "Co", ("head", "leg"), (1.0, 2.0))
    assert len(fig.axes) == 4
    assert "foam_relation" in fig.axes[0].get_yticklabels()[0].get_text()
    assert value_text("0.00872665", "rad") == "0.5 deg"
    assert value_text("0.03", "m") == "30 mm"
    plt.close(fig)


def test_a_failing_scenario_is_recorded_with_its_reason_not_raised(tmp_path):
    # R-Min+ cannot hold Cp (static motor torques above 23.9 N m): it fails at setup
    grid = {"robots": ("rmin_plus", "fivebar"), "configs": ("Cp",), "bodies": ("head",),
            "speeds": (1.0,)}  # fmt: skip
    study = run_model_study(tmp_path, (), processes=1, progress=False, **grid)
    runs = {r["robot"]: r for r in _csv(tmp_path / "runs.csv")}
    assert runs["rmin_plus"]["status"] == "failed"
    assert runs["rmin_plus"]["reason"].startswith("WorkspaceError: ")
    assert runs["rmin_plus"]["peak_force_N"] == ""
    assert runs["fivebar"]["status"] == "ok"
    assert _csv(tmp_path / "ratios.csv")[0]["rmin_plus_Cp_head_1.00"] == ""
    assert study.summary["failed_simulations"] == 1
    failed = tmp_path / "scenarios" / "default__rmin_plus_Cp_head_1.00.json"
    stamp = failed.stat().st_mtime_ns
    run_model_study(tmp_path, (), processes=1, progress=False, **grid)
    assert failed.stat().st_mtime_ns == stamp  # a deterministic failure is kept
    with pytest.warns(UserWarning, match="retrying"):
        run_model_study(tmp_path, (), processes=1, progress=False, retry_failed=True, **grid)
    assert failed.stat().st_mtime_ns != stamp


# ------------------------------------------------------------------ combination
def test_combination_settings_set_every_choice_and_nothing_else():
    """The settings of a combination, passed to ImpactScenario, give the scenario that
    applying its options one after the other gives; the untouched fields keep their
    defaults; an unknown option name is refused."""
    import dataclasses

    from rmin_pin.impact.studies.model_combination import (
        PHYSICAL,
        ModelCombination,
        combination_settings,
    )
    from rmin_pin.impact.studies.model_study import UnknownOptionError

    settings = combination_settings(PHYSICAL)
    s = ImpactScenario(**settings)
    assert s.robot_model.link_modulus == 70e9 and s.robot_model.joint_coulomb == 0.02
    assert s.robot_model.encoder_counts == 2**21 and s.robot_model.detector_latency == 1e-3
    assert s.ifmd().sensor_stiffness == 1e8
    assert s.ifmd().restitution == ImpactScenario().ifmd().restitution
    changed = {f.name for f in dataclasses.fields(s)
               if getattr(s, f.name) != getattr(ImpactScenario(), f.name)}  # fmt: skip
    assert changed == {"robot_model", "ifmd_overrides"}
    with pytest.raises(UnknownOptionError):
        combination_settings(ModelCombination("x", (("no_such_option", 1.0),)))


def test_cli_impact_with_the_physical_model(tmp_path):
    """``rmin-pin impact --model physical``: the five-bar's head force at Co falls with
    the bending tubes (a softer series spring), as the option's own test predicts."""
    from rmin_pin.cli import main

    args = ["impact", "--robot", "fivebar", "--config", "Co", "--body", "head"]
    assert main([*args, "--out", str(tmp_path / "d")]) == 0
    assert main([*args, "--model", "physical", "--out", str(tmp_path / "p")]) == 0
    import json

    f_d = json.loads((tmp_path / "d" / "impact.json").read_text())["peak_force_N"]
    f_p = json.loads((tmp_path / "p" / "impact.json").read_text())["peak_force_N"]
    assert 0.8 * f_d < f_p < 0.97 * f_d
