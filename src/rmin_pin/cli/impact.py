"""``rmin-pin impact``: one impact on the IFMD (Sec. 5.2): force profile PNG, JSON, time series."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from rmin_pin.cli._budget import add_force_argument, check_impacts
from rmin_pin.cli._design_args import add_design_arguments, design_from_args
from rmin_pin.cli._figure_args import add_figure_arguments
from rmin_pin.cli._mechanism_args import add_mechanism_arguments, mechanism_from_args
from rmin_pin.errors import InputError
from rmin_pin.impact.contact.ifmd import BODY_PARTS
from rmin_pin.mechanism.builtins import MECHANISM_NAMES
from rmin_pin.robots.configurations import IMPACT_CONFIGURATIONS
from rmin_pin.robots.embedded import save_result


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "impact",
        help="simulate one impact on the IFMD (Table 4 configuration, Table 3 body part)",
        description="Simulate one impact scenario of Sec. 5.2.2 and write impact.json "
        "(peak_force_N, contact point and speed, ...), impact.png (force profile), "
        "impact.npz (the time series) and impact_timeseries.csv (force, contact-point "
        "speed and qg against time).",
    )
    add_design_arguments(p, MECHANISM_NAMES)
    add_mechanism_arguments(p)
    p.add_argument(
        "--config",
        default=None,
        help=f"impact configuration: Table 4 ({', '.join(IMPACT_CONFIGURATIONS)}) or a "
        "mechanism's (Mechanism.configurations, e.g. 3rrr: platform_out, distal_normal); "
        "default Co, or a mechanism's first configuration when it has no Co",
    )
    p.add_argument(
        "--permissible",
        action="store_true",
        help="find the speed at which the simulated peak force equals --force-limit "
        "(bisection on simulated impacts; writes permissible.json)",
    )
    p.add_argument(
        "--force-limit",
        type=float,
        default=None,
        help="threshold of --permissible [N]; default the body part's transient limit, for "
        "the head (no transient contact permitted) its quasi-static 130 N",
    )
    p.add_argument(
        "--accel", type=float, default=None,
        help="peak acceleration of the approach ramp [m/s^2] (default: the library's "
        "ImpactScenario.accel, 25; a mechanism's configuration may name its own)",
    )  # fmt: skip
    p.add_argument("--body", choices=tuple(BODY_PARTS), default="head")
    p.add_argument(
        "--speed", type=float, default=None,
        help="ve(tc) [m/s] (default: the library's ImpactScenario.speed, 1.0; a "
        "mechanism's: its configuration's speed)",
    )  # fmt: skip
    p.add_argument(
        "--orientation",
        choices=("table", "normal"),
        default="table",
        help="IFMD axis: theta_c of Table 4, or normal to the distal arm",
    )
    p.add_argument("--restitution", type=float, default=None, help="foam restitution e")
    p.add_argument("--face-width", type=float, default=None, help="impactor face width [m]")
    p.add_argument("--shore-relation", choices=("gent", "qi"), default=None)
    p.add_argument(
        "--detector-deg",
        type=float,
        default=0.5,
        help="impact detector threshold on the motor tracking error [deg]",
    )
    p.add_argument(
        "--dt-contact",
        type=float,
        default=None,
        help="RK4 step near the foam [s] (default: the library's ImpactScenario.dt_contact, "
        "0.5 ms)",
    )
    p.add_argument(
        "--plant",
        choices=("tree", "reduced"),
        default="tree",
        help="opened tree under its closures (default) or the chart qg of Eq. (19)",
    )
    p.add_argument(
        "--model",
        choices=("default", "physical"),
        default="default",
        help="impact model: today's default, or the combination judged most physical "
        "(bending aluminium tubes, bearing friction, current-loop lag, 21-bit encoders, "
        "1 ms detector latency, stiff sensor; docs/impact-model.md), about 2-3x slower",
    )
    p.add_argument("--out", type=Path, default=Path("impact_out"))
    add_force_argument(p)
    add_figure_arguments(p)
    p.set_defaults(func=run)


def _force_limit(args: argparse.Namespace) -> float:
    """--force-limit, else the body part's transient (head: quasi-static) ISO limit [N]."""
    from rmin_pin.safety.iso15066 import paper_setting

    if args.force_limit is not None:
        return float(args.force_limit)
    region = paper_setting(args.body)
    limit = region.transient_force or region.quasi_static_force
    if limit is None:
        raise InputError(f"no ISO/TS 15066 force limit for the {args.body}: give --force-limit")
    return float(limit)


def _permissible(scenario, args, simulate) -> int:
    from rmin_pin.impact.studies.permissible import permissible_speed

    limit = _force_limit(args)
    res = permissible_speed(scenario, force_limit=limit, simulate=simulate)
    args.out.mkdir(parents=True, exist_ok=True)
    out = res.as_dict()
    (args.out / "permissible.json").write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))
    return 0 if res.ve_max is not None else 1


def run_mechanism_impact(mm, args: argparse.Namespace) -> int:
    """``rmin-pin impact --robot 3rrr|rmin_torsion`` / ``--mechanism FOLDER``."""
    import matplotlib.pyplot as plt

    from rmin_pin.impact.scenario.mechanism_run import (
        MechanismImpactScenario,
        save_mechanism_impact,
        simulate_mechanism_impact,
    )
    from rmin_pin.viz.plots_impact import plot_force_profile

    if args.plant != "tree" or args.model != "default":
        raise InputError("a mechanism's impact runs the default model on its tree plant "
                         "(--plant, --model)")
    config = args.config
    if config is None:
        names = [c.name for c in mm.mechanism.configurations]
        if not names:
            raise InputError(f"mechanism {mm.name!r} has no impact configurations: add some "
                             "to its YAML (rmin_pin.configurations)")
        config = "Co" if "Co" in names else names[0]
    cfg = mm.mechanism.configuration(config)  # its defaults (an unknown name fails)
    accel = (cfg.accel or MechanismImpactScenario.accel) if args.accel is None else args.accel
    scenario = MechanismImpactScenario(
        mechanism=mm.mechanism, config=config, body=args.body,
        speed=cfg.speed if args.speed is None else args.speed, accel=accel,
        orientation=args.orientation, ifmd_overrides=tuple(_overrides(args)),
        detector_threshold=math.radians(args.detector_deg),
        **({} if args.dt_contact is None else {"dt_contact": args.dt_contact}),
    )  # fmt: skip

    def simulate(s):
        return simulate_mechanism_impact(s, mm)

    if args.permissible:
        return _permissible(scenario, args, simulate)
    result = simulate(scenario)
    args.out.mkdir(parents=True, exist_ok=True)
    save_mechanism_impact(result, args.out / "impact")
    plt.close(plot_force_profile(result, args.out / "impact.png"))
    s = result.summary(profile=False)
    keys = ("peak_force_N", "contact_point", "contact_position_m", "contact_point_speed_m_s",
            "ee_speed_m_s", "first_touch_link", "wall_time_s")  # fmt: skip
    print(json.dumps({k: s[k] for k in keys}, indent=1))
    return 0


def _overrides(args: argparse.Namespace) -> list:
    overrides: list = []
    if args.restitution is not None:
        overrides.append(("restitution", args.restitution))
    if args.face_width is not None:
        overrides.append(("face_width", args.face_width))
    if args.shore_relation is not None:
        overrides.append(("foam_relation", args.shore_relation))
    return overrides


def run(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
    from rmin_pin.viz.plots_impact import plot_force_profile

    mm = mechanism_from_args(args)
    if mm is not None:
        return run_mechanism_impact(mm, args)
    overrides = _overrides(args)
    model: dict = {}
    if args.model == "physical":
        from rmin_pin.impact.studies.model_combination import PHYSICAL, combination_settings

        model = combination_settings(PHYSICAL)
        overrides = [*model.pop("ifmd_overrides", ()), *overrides]
    scenario = ImpactScenario(
        **model,
        robot=design_from_args(args),
        config=ImpactScenario.config if args.config is None else args.config,
        body=args.body,
        speed=ImpactScenario.speed if args.speed is None else args.speed,
        orientation=args.orientation,
        ifmd_overrides=tuple(overrides),
        detector_threshold=math.radians(args.detector_deg),
        plant=args.plant,
        accel=ImpactScenario.accel if args.accel is None else args.accel,
        **({} if args.dt_contact is None else {"dt_contact": args.dt_contact}),
    )
    if args.permissible:
        return _permissible(scenario, args, simulate_impact)
    check_impacts([scenario], args.force)
    result = simulate_impact(scenario)
    args.out.mkdir(parents=True, exist_ok=True)
    # impact.json (the summary, the design, a digest) + impact.npz: view --replay reads them
    save_result(args.out / "impact", result.summary(), result.series(), result.scenario.design())
    result.save_csv(args.out / "impact_timeseries.csv")
    plt.close(plot_force_profile(result, args.out / "impact.png"))
    s = result.summary(profile=False)
    print(
        json.dumps(
            {
                k: s[k]
                for k in (
                    "peak_force_N",
                    "contact_point",
                    "contact_position_m",
                    "contact_point_speed_m_s",
                    "ee_speed_m_s",
                    "secondary_contacts",
                )
            },
            indent=1,
        )
    )
    return 0
