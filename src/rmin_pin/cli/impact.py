"""``rmin-pin impact``: one impact on the IFMD (Sec. 5.2): force profile PNG, JSON, time series."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from rmin_pin.cli._budget import add_force_argument, check_impacts
from rmin_pin.cli._design_args import add_design_arguments, design_from_args
from rmin_pin.cli._figure_args import add_figure_arguments
from rmin_pin.impact.contact.ifmd import BODY_PARTS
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
    add_design_arguments(p)
    p.add_argument("--config", choices=tuple(IMPACT_CONFIGURATIONS), default="Co")
    p.add_argument("--body", choices=tuple(BODY_PARTS), default="head")
    p.add_argument("--speed", type=float, default=1.0, help="ve(tc) [m/s]")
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


def run(args: argparse.Namespace) -> int:
    import matplotlib.pyplot as plt

    from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
    from rmin_pin.viz.plots_impact import plot_force_profile

    overrides = []
    if args.restitution is not None:
        overrides.append(("restitution", args.restitution))
    if args.face_width is not None:
        overrides.append(("face_width", args.face_width))
    if args.shore_relation is not None:
        overrides.append(("foam_relation", args.shore_relation))
    model: dict = {}
    if args.model == "physical":
        from rmin_pin.impact.studies.model_combination import PHYSICAL, combination_settings

        model = combination_settings(PHYSICAL)
        overrides = [*model.pop("ifmd_overrides", ()), *overrides]
    scenario = ImpactScenario(
        **model,
        robot=design_from_args(args),
        config=args.config,
        body=args.body,
        speed=args.speed,
        orientation=args.orientation,
        ifmd_overrides=tuple(overrides),
        detector_threshold=math.radians(args.detector_deg),
        plant=args.plant,
        **({} if args.dt_contact is None else {"dt_contact": args.dt_contact}),
    )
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
