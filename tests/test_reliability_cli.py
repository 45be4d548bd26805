"""Reliability of the command line (issue 26, findings 11-14; issue 25, items 7 and 11):
work bounded before it starts, worker counts and names checked before any run, one
line naming the problem with the documented exit code, one default per quantity.

The commands run in-process (``main(argv)``); each test reproduces the finding's
command and fails on the code before the fix.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

import pytest

import rmin_pin
from rmin_pin.cli import EXIT_DOMAIN, EXIT_INPUT, EXIT_INTERRUPT, EXIT_PIPE, build_parser, main
from rmin_pin.cli._budget import (
    MAX_CELLS,
    MAX_DESIGNS,
    MAX_DPI,
    MAX_STEPS,
    MAX_STUDY_CELLS,
    check_cells,
)
from rmin_pin.errors import (
    ConvergenceError,
    ImpactSetupError,
    ModelError,
    MotorSaturationError,
    ParameterError,
    WorkspaceError,
)
from rmin_pin.executor import MAX_PROCESSES


def _one_error(capsys, command: str) -> str:
    """The one stderr line of a failed command (no traceback, no usage block)."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"rmin-pin {command}: error: "), err
    assert "Traceback" not in err[0]
    return err[0]


# ------------------------------------------------ finding 11: work bounded before it starts
@pytest.mark.parametrize("resolution", ["1e-5", "5e-4"])
def test_explore_resolution_above_the_cell_bound_is_refused(tmp_path, capsys, resolution):
    """1e-5 ended in a 56 GiB _ArrayMemoryError (and left an explore.json refusing any
    other settings); 5e-4 ran without end."""
    out = tmp_path / "E"
    argv = ["explore", "--vary", "spring.stiffness=100", "--metrics", "workspace",
            "--resolution", resolution, "--no-plots", "--workers", "1", "--out", str(out)]
    assert main(argv) == EXIT_INPUT
    line = _one_error(capsys, "explore")
    assert f"{MAX_CELLS:,} cells" in line and "--force" in line and "--resolution" in line
    assert not out.exists()  # nothing written: a later run with other settings is free


def test_stop_study_resolution_above_the_cell_bound_is_refused(tmp_path, capsys):
    assert main(["stop-study", "--resolution", "1e-5", "--angles", "10",
                 "--out", str(tmp_path / "S")]) == EXIT_INPUT
    line = _one_error(capsys, "stop-study")
    assert f"{MAX_CELLS:,} cells" in line and "--force" in line


def test_track_rate_above_the_step_bound_is_refused(tmp_path, capsys):
    """--rate 1e12 asked 2.7 TiB for its reference."""
    assert main(["track", "--rate", "1e12", "--out", str(tmp_path / "T")]) == EXIT_INPUT
    line = _one_error(capsys, "track")
    assert f"{MAX_STEPS:,} steps" in line and "--rate" in line and "--force" in line


@pytest.mark.parametrize("speed", ["1e9", "1e6"])
def test_impact_speed_above_the_step_bound_is_refused(tmp_path, capsys, speed):
    """--speed 1e9 asked 344 GiB; 1e6 spoke of LineStatics."""
    assert main(["impact", "--speed", speed, "--out", str(tmp_path / "I")]) == EXIT_INPUT
    line = _one_error(capsys, "impact")
    assert f"{MAX_STEPS:,} steps" in line and "--force" in line and "LineStatics" not in line


@pytest.mark.parametrize("speed", ["1e4", "1e6"])
def test_an_approach_out_of_reach_fails_at_once(tmp_path, capsys, speed):
    """--speed 1e4 ran without end (a ramp of 3e6 m sampled every 6 mm); with --force
    1e6 said 'not on the line of the LineStatics'. Now the ends of the approach line
    are checked against the legs' reach before any sample: a domain failure."""
    argv = ["impact", "--speed", speed, "--force", "--out", str(tmp_path / "I")]
    assert main(argv) == EXIT_DOMAIN
    line = _one_error(capsys, "impact")
    assert "out of reach of leg 1" in line and "LineStatics" not in line


def test_impact_study_speeds_above_the_step_bound_are_refused(tmp_path, capsys):
    out = tmp_path / "IS"
    assert main(["impact-study", "--speeds", "1e9", "--options", "foam_relation",
                 "--no-combination", "--out", str(out)]) == EXIT_INPUT
    line = _one_error(capsys, "impact-study")
    assert "--speeds" in line and f"{MAX_STEPS:,} steps" in line
    assert not (out / "scenarios").exists()


def test_simulate_step_count_is_bounded(tmp_path, capsys):
    """1e7 RK4 steps (below the library's hard 5e7) ran for hours without a word."""
    assert main(["simulate", "--dt", "1e-7", "--out", str(tmp_path / "S")]) == EXIT_INPUT
    assert f"{MAX_STEPS:,} steps" in _one_error(capsys, "simulate")


@pytest.mark.parametrize("argv", [["--vary", "spring.stiffness=1:1000:1000000000"],
                                  ["--search", "--vary", "spring.stiffness=100:200",
                                   "--trials", "1000000000",
                                   "--objective", "statics.max_torque_Nm"]])  # fmt: skip
def test_explore_design_count_is_bounded_before_the_grid_is_built(tmp_path, capsys, argv):
    """A grid of 1e9 values was built (8 GB of floats) before any check."""
    out = tmp_path / "E"
    assert main(["explore", *argv, "--metrics", "statics", "--out", str(out)]) == EXIT_INPUT
    line = _one_error(capsys, "explore")
    assert f"{MAX_DESIGNS:,} designs" in line and "--force" in line
    assert not out.exists()


def test_the_docs_state_the_bounds_of_the_code():
    """One value per bound: the getting-started page states the constants in force."""
    from rmin_pin.robots.parameters import MAX_LENGTH, MAX_MASS

    text = (Path(__file__).parents[1] / "docs" / "getting-started.md").read_text()
    text = " ".join(text.split())
    for bound in (f"{MAX_CELLS:,} workspace cells a map", f"{MAX_STUDY_CELLS:,} in a study",
                  f"{MAX_STEPS:,} integration steps", f"at most {MAX_DPI:g}",
                  f"at most {MAX_LENGTH:g} m", f"at most {MAX_MASS:g} kg", "four per core"):
        assert bound in text, bound
    assert MAX_PROCESSES == 4 * (os.cpu_count() or 1)


def test_force_lifts_the_bound_and_the_estimate_needs_no_grid():
    rmin = rmin_pin.robot_parameters("rmin")
    with pytest.raises(ValueError, match="--force"):
        check_cells([rmin], 1e-5, force=False)
    assert check_cells([rmin], 1e-300, force=True) > 1e29  # estimated, not allocated


# ------------------------------------------------------------ finding 12: worker counts
@pytest.mark.parametrize("workers", ["-2", "0", "1000"])
def test_explore_worker_count_out_of_range_is_refused(tmp_path, capsys, workers):
    """-2 hung, 1000 started 1000 processes on 2 cores, 0 silently meant all cores."""
    assert main(["explore", "--vary", "spring.stiffness=100", "--metrics", "statics",
                 "--workers", workers, "--out", str(tmp_path / "E")]) == EXIT_INPUT
    line = _one_error(capsys, "explore")
    assert "--workers" in line and f"[1, {MAX_PROCESSES}]" in line


@pytest.mark.parametrize("n", [-2, 0, 1000])
def test_the_library_cluster_refuses_bad_worker_counts(n):
    from rmin_pin.executor import dask_client

    with pytest.raises(ValueError, match=r"n_workers must be an integer in \[1, "):
        with dask_client(None, n_workers=n):
            pass


def test_impact_study_unknown_robot_is_refused_before_any_run(tmp_path, capsys):
    """--robots nope exited 0 with every run 'failed'."""
    out = tmp_path / "IS"
    assert main(["impact-study", "--robots", "nope", "--out", str(out)]) == EXIT_INPUT
    assert "nope" in _one_error(capsys, "impact-study")
    from rmin_pin.impact.studies.model_study import run_model_study

    with pytest.raises(ModelError, match="unknown robot 'nope'"):
        run_model_study(out, (), robots=("nope",), configs=("Co",), bodies=("head",),
                        speeds=(1.0,), progress=False)  # fmt: skip
    assert not out.exists()


# ------------------------------------------------------ finding 13: rc-1 tracebacks
def test_workspace_of_a_design_whose_loop_cannot_close(tmp_path, capsys):
    """IndexError in plot_inverse_condition_maps after writing area_m2: 0.0."""
    out = tmp_path / "W"
    argv = ["workspace", "--set", "base_half_width=0.9", "--resolution", "0.02",
            "--no-progress", "--out", str(out)]
    assert main(argv) == EXIT_DOMAIN
    assert "the legs cannot meet" in _one_error(capsys, "workspace")
    assert not list(out.glob("workspace_*.json"))  # no area_m2: 0.0 left behind


@pytest.mark.parametrize("command", [["gsm", "--qa", "-2.25", "-0.89"], ["workspace"]])
def test_a_length_of_1e300_is_refused_by_the_design(tmp_path, capsys, command):
    """OverflowError (workspace), 'SVD did not converge' or a 300-digit distance (gsm)."""
    out = [] if command[0] == "gsm" else ["--out", str(tmp_path / "W")]
    assert main([*command, "--set", "proximal.length=1e300", *out]) == EXIT_INPUT
    line = _one_error(capsys, command[0])
    assert "proximal.length" in line and "<= 10 m" in line and len(line) < 200


def test_a_truncated_replay_is_named(tmp_path, capsys):
    """BadZipFile traceback."""
    out = tmp_path / "S"
    assert main(["simulate", "--t", "0.05", "--save-trajectory", "--out", str(out)]) == 0
    npz = out / "trajectory.npz"
    npz.write_bytes(npz.read_bytes()[:2000])
    capsys.readouterr()
    assert main(["view", "--replay", str(npz), "--html", str(tmp_path / "r.html")]) == EXIT_INPUT
    assert str(npz) in _one_error(capsys, "view")


@pytest.mark.parametrize("content", ["[1, 2]", '{"settings_hash": "x"}', '{"design_'])
def test_a_bad_explore_record_is_named_and_recomputed(tmp_path, content):
    """A record that is a list or lacks design_hash was a traceback (AttributeError,
    KeyError); a truncated one said 'Expecting value' without naming its file."""
    from rmin_pin.explore.settings import EvaluationSettings
    from rmin_pin.explore.table import ResultTable

    settings = EvaluationSettings(metrics=("statics",))
    ResultTable(tmp_path, settings).add_to_plan(["abc"])
    bad = tmp_path / "records" / "abc.json"
    bad.write_text(content)
    with pytest.warns(UserWarning, match=f"{bad}[: ].*evaluat"):
        table = ResultTable(tmp_path, settings)
    assert "abc" not in table  # evaluated again by the next run


def test_an_explore_json_without_plan_is_named(tmp_path, capsys):
    """KeyError: 'plan' (a traceback)."""
    from rmin_pin.explore.settings import EvaluationSettings
    from rmin_pin.explore.table import ResultTable

    settings = EvaluationSettings(metrics=("statics",))
    ResultTable(tmp_path, settings).add_to_plan(["abc"])
    manifest = tmp_path / "explore.json"
    stored = json.loads(manifest.read_text())
    del stored["plan"]
    manifest.write_text(json.dumps(stored))
    assert main(["explore", "--vary", "spring.stiffness=100", "--metrics", "statics",
                 "--out", str(tmp_path)]) == EXIT_INPUT
    line = _one_error(capsys, "explore")
    assert "explore.json" in line and "'plan'" in line, line


@pytest.mark.parametrize("link", [False, True])
def test_design_on_dev_zero_is_refused_before_reading(tmp_path, capsys, link):
    """It read until memory ran out (a .toml name on /dev/zero), or said 'unknown robot'."""
    path = "/dev/zero"
    if link:
        path = str(tmp_path / "zero.toml")
        os.symlink("/dev/zero", path)
    assert main(["gsm", "--design", path, "--qa", "-2.25", "-0.89"]) == EXIT_INPUT
    assert f"{path} is not a regular file" in _one_error(capsys, "gsm")


def test_a_body_file_on_dev_zero_is_refused_before_reading(tmp_path, capsys):
    """`stiffness --body-file /dev/zero` read until memory ran out."""
    argv = ["stiffness", "--body-file", "/dev/zero", "--out", str(tmp_path / "S")]
    assert main(argv) == EXIT_INPUT
    assert "--body-file: /dev/zero: not a regular file" in _one_error(capsys, "stiffness")


def test_a_huge_design_file_is_refused(tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * 2_000_000)
    assert main(["gsm", "--design", str(big), "--qa", "-2.25", "-0.89"]) == EXIT_INPUT
    assert "larger than" in _one_error(capsys, "gsm")


# --------------------------------------------------- finding 14: misleading messages
@pytest.fixture(scope="module")
def urdf_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("urdf")
    assert main(["urdf", "--robot", "rmin", "--out", str(folder)]) == 0
    return folder / "rmin.urdf", folder / "rmin.closures.json"


@pytest.mark.parametrize("mass", ["-6.92", "nan", "1e400"])
def test_an_unphysical_urdf_mass_is_named(tmp_path, capfd, urdf_files, mass):
    """A negative mass was reported as com = 1.4e31, NaN and 1e400 as mass = 0.0 after
    urdfdom's own lines."""
    urdf, sidecar = urdf_files
    text = urdf.read_text().replace('mass value="6.92"', f'mass value="{mass}"', 1)
    (tmp_path / urdf.name).write_text(text)
    (tmp_path / sidecar.name).write_text(sidecar.read_text())
    capfd.readouterr()
    with pytest.raises(ParameterError) as info:
        rmin_pin.load_files(tmp_path / urdf.name)
    message = str(info.value)
    assert f"link link_11 mass = '{mass}'" in message and urdf.name in message
    assert "com" not in message
    assert "urdfdom" not in capfd.readouterr().err


def test_a_design_file_named_txt_is_a_design_file(tmp_path, capsys):
    """--design base.txt said 'unknown robot'."""
    design = tmp_path / "base.txt"
    assert main(["design", "--robot", "rmin", "--out", str(tmp_path / "base.toml")]) == 0
    design.write_text((tmp_path / "base.toml").read_text())
    capsys.readouterr()
    assert main(["gsm", "--design", str(design), "--qa", "-2.25", "-0.89"]) == 0
    (tmp_path / "notes.txt").write_text("not = a design = file")
    assert main(["gsm", "--design", str(tmp_path / "notes.txt"), "--p", "0", "-0.48"]) == 2
    line = _one_error(capsys, "gsm")
    assert "not valid TOML" in line and "unknown robot" not in line


def test_explore_dpi_1e9_names_the_option(tmp_path, capsys):
    """A matplotlib constructor error."""
    assert main(["explore", "--vary", "spring.stiffness=100", "--metrics", "statics",
                 "--dpi", "1e9", "--out", str(tmp_path / "E")]) == EXIT_INPUT
    line = _one_error(capsys, "explore")
    assert "--dpi" in line and "RendererAgg" not in line


def test_a_missing_tls_ca_file_is_named(tmp_path, capsys):
    missing = tmp_path / "ca.pem"
    assert main(["explore", "--vary", "spring.stiffness=100", "--metrics", "statics",
                 "--scheduler", "tls://127.0.0.1:8786", "--tls-ca-file", str(missing),
                 "--out", str(tmp_path / "E")]) == EXIT_INPUT
    assert f"--tls-ca-file {missing}: no such file" in _one_error(capsys, "explore")


def test_simulate_dt_longer_than_the_run_is_an_input_error(tmp_path, capsys):
    """--dt 10 was reported as a domain error (no loop closure at t = 0.5 s)."""
    assert main(["simulate", "--dt", "10", "--out", str(tmp_path / "S")]) == EXIT_INPUT
    assert "--dt 10 s is longer than" in _one_error(capsys, "simulate")


def test_gsm_payload_1e308_is_refused_without_warnings(capsys):
    """RuntimeWarnings then 'residual nan'."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["gsm", "--payload", "1e308", "--qa", "-2.25", "-0.89"]) == EXIT_INPUT
    assert not [str(w.message) for w in caught]
    line = _one_error(capsys, "gsm")
    assert "payload" in line and "nan" not in line


# ---------------------------------------------------------------- issue 25, item 7
def test_argparse_errors_are_one_line_without_usage(capsys):
    assert main(["gsm", "--qa", "1"]) == EXIT_INPUT
    line = _one_error(capsys, "gsm")
    assert "--qa" in line and "usage:" not in line


def test_motor_saturation_and_impact_setup_are_domain_failures(tmp_path, capsys, monkeypatch):
    import rmin_pin.impact.scenario.run as scenario

    for exc in (MotorSaturationError("the motors saturate at t = 0.1 s"),
                ImpactSetupError("the contact happens at link_12")):  # fmt: skip
        def fail(*args, _exc=exc, **kwargs):
            raise _exc

        monkeypatch.setattr(scenario, "simulate_impact", fail)
        assert main(["impact", "--out", str(tmp_path / "I")]) == EXIT_DOMAIN
        assert str(exc) in _one_error(capsys, "impact")


def test_ctrl_c_exits_130_without_traceback(capsys, monkeypatch):
    import rmin_pin.cli.gsm as gsm

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(gsm, "forward_geometrico_static", interrupted)
    try:
        code = main(["gsm", "--qa", "-2.25", "-0.89"])
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt escaped main (a traceback)")
    assert code == EXIT_INTERRUPT
    assert capsys.readouterr().err.strip() == "rmin-pin gsm: interrupted"


def test_a_closed_stdout_is_quiet(capsys, monkeypatch):
    """`rmin-pin gsm ... | head` ended with 'error: [Errno 32] Broken pipe'."""
    read, write = os.pipe()
    os.close(read)  # the reader (head) has gone
    stdout = os.fdopen(write, "w")
    monkeypatch.setattr(sys, "stdout", stdout)
    try:
        code = main(["gsm", "--qa", "-2.25", "-0.89"])
    finally:
        monkeypatch.undo()
        stdout.close()
    assert code == EXIT_PIPE
    assert capsys.readouterr().err == ""


def test_the_newton_failure_names_no_iterate(rmin):
    with pytest.raises(ConvergenceError) as info:
        rmin_pin.forward_geometrico_static(rmin, [-2.25, -0.89], max_iter=1)
    assert "x = [" not in str(info.value) and "qa = [-2.25, -0.89] (held fixed" in str(info.value)


def test_a_gentler_ramp_outside_the_workspace_is_said_once(rmin, monkeypatch):
    """A 1,085-character line repeating 'a gentler ramp starts outside the workspace
    (...)' once per ramp tried."""
    from types import SimpleNamespace

    import rmin_pin.impact.scenario.approach as approach
    from rmin_pin.robots.configurations import impact_configuration

    calls = []

    def free_run(plant, geometry, config, st, command, accel, statics):
        calls.append(accel)
        if len(calls) == 1:
            return SimpleNamespace(problem="the motors saturate at t = 0.31 s",
                                   saturated=True, statics=statics)  # fmt: skip
        raise WorkspaceError("rmin Co at 1 m/s: the approach leaves the workspace: " + "x" * 300)

    monkeypatch.setattr(approach, "free_run", free_run)
    st = approach.ApproachSettings(1.0, 25.0, math.radians(0.5), 1e-3, 0.2)
    with pytest.raises(MotorSaturationError) as info:
        approach.calibrate_approach(SimpleNamespace(robot=rmin), None,
                                    impact_configuration("Co"), st)  # fmt: skip
    message = str(info.value)
    assert message.count("gentler ramp") == 1 and "xxx" not in message
    assert len(calls) == 2  # a gentler ramp is longer still: no third try
    assert len(message) < 300


def test_the_sp_3_m_s_failure_is_one_short_line(tmp_path, capsys):
    """R-Min Sp at 3 m/s: 2,086 characters in the report, 'a gentler ramp starts outside
    the workspace (...)' four times with the Newton iterates of each, and exit code 2."""
    assert main(["impact", "--config", "Sp", "--speed", "3", "--out", str(tmp_path)]) == 3
    line = _one_error(capsys, "impact")
    assert line.count("gentler ramp") == 1 and "x = [" not in line and len(line) < 300
    assert "rmin Sp at 3 m/s: no usable approach" in line


# --------------------------------------------------------------- issue 25, item 11
def test_workspace_uses_the_designs_torque_limit_like_explore(tmp_path, capsys):
    """`workspace` defaulted to unlimited torques (0.458 m2 for a user's design) where
    explore uses the design's own limit (0.347 m2)."""
    out = tmp_path / "W"
    argv = ["workspace", "--set", "spring.stiffness=200", "--resolution", "0.04",
            "--processes", "1", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    area = json.loads(capsys.readouterr().out)["area_m2"]
    design = rmin_pin.design_of("rmin", {"spring.stiffness": 200.0})
    explored = rmin_pin.evaluate(design, "workspace", resolution=0.04)
    assert area == pytest.approx(explored["workspace.area_m2"], rel=1e-12)
    assert area < explored["workspace.area_unlimited_m2"]  # the default is not unlimited
    assert main([*argv[:-2], "--no-torque-limit", "--out", str(tmp_path / "U")]) == 0
    unlimited = json.loads(capsys.readouterr().out)["area_m2"]
    assert unlimited == pytest.approx(explored["workspace.area_unlimited_m2"], rel=1e-12)


def _commands() -> dict:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _defaults(command: str) -> dict:
    return {a.dest: a.default for a in _commands()[command]._actions}


def test_one_default_per_quantity_in_the_cli_and_the_library():
    """The CLI's defaults are the library's (the simulate tolerances were 1e-10 / 1e-12
    in the CLI, 1e-9 / 1e-11 in rmin_pin.simulate)."""
    import inspect

    from rmin_pin.control.computed_torque import ComputedTorqueController
    from rmin_pin.control.tracking import track
    from rmin_pin.dynamics.simulate import simulate
    from rmin_pin.explore.search import search
    from rmin_pin.explore.stop_study import stop_study
    from rmin_pin.explore.sweep import explore
    from rmin_pin.impact.scenario.setting import ImpactScenario
    from rmin_pin.statics.workspace import compute_workspace

    def lib(f, name):
        return inspect.signature(f).parameters[name].default

    pairs = {
        ("workspace", "resolution"): lib(compute_workspace, "resolution"),
        ("explore", "resolution"): lib(explore, "resolution"),
        ("explore", "speed"): lib(explore, "speed"),
        ("explore", "trials"): lib(search, "n_trials"),
        ("explore", "population"): lib(search, "population"),
        ("explore", "seed"): lib(search, "seed"),
        ("stop-study", "resolution"): lib(stop_study, "resolution"),
        ("stop-study", "speed"): lib(stop_study, "speed"),
        ("stop-study", "kind"): lib(stop_study, "kind"),
        ("simulate", "dt"): lib(simulate, "dt"),
        ("simulate", "rtol"): lib(simulate, "rtol"),
        ("simulate", "atol"): lib(simulate, "atol"),
        ("simulate", "method"): lib(simulate, "method"),
        ("track", "rate"): lib(ComputedTorqueController, "rate"),
        ("track", "substeps"): lib(track, "substeps"),
        ("track", "t_before"): lib(track, "t_before"),
        ("track", "t_after"): lib(track, "t_after"),
        ("impact", "body"): ImpactScenario.body,
        ("impact", "orientation"): ImpactScenario.orientation,
        ("impact", "plant"): ImpactScenario.plant,
    }
    wrong = {k: (_defaults(k[0])[k[1]], v) for k, v in pairs.items()
             if _defaults(k[0])[k[1]] != v}  # fmt: skip
    assert not wrong, wrong
    assert _defaults("stop-study")["angles"] == list(lib(stop_study, "angles_deg"))
    detector = _defaults("impact")["detector_deg"]
    assert math.radians(detector) == pytest.approx(ImpactScenario.detector_threshold, rel=1e-15)
    # the RK4 step near the foam: the CLI leaves it to the library (it had 0.2 ms of its own)
    assert _defaults("impact")["dt_contact"] is None
    # speed and ramp too: the family's ImpactScenario.speed / .accel, a mechanism
    # configuration's own speed and accel (tests/test_mechanism_configurations_physics.py)
    assert _defaults("impact")["speed"] is None and _defaults("impact")["accel"] is None
    # the configuration too: the family's ImpactScenario.config, a mechanism's Co or its
    # first configuration (test_a_mechanism_impact_without_config_takes_a_configuration)
    assert _defaults("impact")["config"] is None
    assert ImpactScenario.dt_contact == pytest.approx(5e-4, rel=1e-15)  # docs/impact.md


def test_help_shows_each_default_once():
    """`--workers` read '(default: the cores) (default: None)'."""
    for name, command in _commands().items():
        text = " ".join(command.format_help().split())
        assert "(default: None)" not in text, name
        assert "(default: [])" not in text, name
        assert "(default: the cores) (default:" not in text, name
        for action in command._actions:
            help_text = command._get_formatter()._expand_help(action) if action.help else ""
            assert help_text.count("default") <= 1, (name, action.dest, help_text)
    gsm = " ".join(_commands()["gsm"].format_help().split())
    assert "payload mass at P [kg] (default: 0.0)" in gsm  # a zero default is still shown


def test_a_mechanism_impact_without_config_takes_a_configuration(tmp_path, capsys):
    """``rmin-pin impact --robot 3rrr`` (no Co) runs its first configuration, and the
    family's default stays the library's ImpactScenario.config."""
    import json

    from rmin_pin.impact.scenario.setting import ImpactScenario
    from rmin_pin.mechanism.builtins import three_rrr

    assert main(["impact", "--robot", "3rrr", "--out", str(tmp_path / "m")]) == 0
    first = three_rrr().configurations[0].name
    assert json.loads((tmp_path / "m" / "impact.json").read_text())["config"] == first
    capsys.readouterr()
    assert ImpactScenario.config == "Co"
