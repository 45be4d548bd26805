"""``rmin-pin stiffness`` on a mechanism (``--robot 3rrr``, ``--mechanism FOLDER``).

At a configuration of the mechanism (``--config NAME``), a pose (``--p X Z [PHI]``) or
its home pose: Kc, kr along the IFMD axis, m_eff, the rotational stiffness and moment of
inertia for a pose output, and ISO/TS 15066 Annex A for the body region
(:func:`rmin_pin.safety.mechanism_contact.assess_mechanism_contact`). Writes
``stiffness.json``, ``stiffness.csv`` (one row, SI units) and ``stiffness.png``.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
from pathlib import Path

import numpy as np

from rmin_pin.errors import InputError
from rmin_pin.mechanism.model import MechanismModel

__all__ = ["run_mechanism_stiffness"]


def _pose(mm: MechanismModel, args: argparse.Namespace):
    """The configuration (or None) and the equilibrium at contact."""
    from rmin_pin.mechanism.gsm import inverse_gsm
    from rmin_pin.safety.mechanism_contact import configuration_equilibrium

    cfg = None if args.config is None else mm.mechanism.configuration(args.config)
    if args.p is not None:
        size = mm.mechanism.output.size
        if len(args.p) != size:
            names = "X Z PHI" if size == 3 else "X Z"
            raise InputError(
                f"{mm.name}: --p takes its {mm.mechanism.output.kind} output {names}, "
                f"got {len(args.p)} values"
            )
        return cfg, inverse_gsm(mm, args.p, guess=mm.home_equilibrium)
    if cfg is not None:
        return cfg, configuration_equilibrium(mm, cfg)
    assert mm.home_equilibrium is not None
    return None, mm.home_equilibrium


def _controller(mm: MechanismModel, args: argparse.Namespace) -> np.ndarray | None:
    values = getattr(args, "controller_stiffness", None)
    if values is None:
        return None
    na = mm.actuated.size
    if len(values) != na * na or not all(math.isfinite(v) for v in values):
        raise InputError(
            f"--controller-stiffness takes {na * na} finite values (the {na} x {na} Kp, "
            f"row by row) [N m/rad], got {values}"
        )
    return np.array(values, float).reshape(na, na)


def _csv_row(d: dict) -> str:
    kc = d["Kc"]
    row = {
        "mechanism": d["mechanism"],
        "config": d["config"] or "",
        "point": d["point"],
        "x_m": d["position"][0],
        "z_m": d["position"][1],
        "theta_c_deg": d["theta_c_deg"],
        "Kc_xx_N_per_m": kc[0][0],
        "Kc_xz_N_per_m": kc[0][1],
        "Kc_zz_N_per_m": kc[1][1],
        "kr_N_per_m": d["kr"],
        "m_eff_kg": d["m_eff"],
        "m_eff_locked_motors_kg": d["m_eff_locked_motors"],
        "rotational_stiffness_Nm_per_rad": d["rotational_stiffness"],
        "rotational_m_eff_kg_m2": d["rotational_m_eff"],
        "speed_m_per_s": d["speed"],
        "body_region": d["body_region"],
    }
    for s, a in d["annex_a"].items():
        row[f"{s}_region"] = a["region"]
        row[f"{s}_peak_force_N"] = a["peak_force"]
        row[f"{s}_max_speed_m_per_s"] = a["max_speed"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(row), lineterminator="\n")
    w.writeheader()
    w.writerow({k: "" if v is None else v for k, v in row.items()})
    return buf.getvalue()


def run_mechanism_stiffness(mm: MechanismModel, args: argparse.Namespace) -> int:
    """The command on a mechanism (module docstring); the direction n is ``--theta``
    [deg], else the configuration's theta_c, else the softest direction of Kc."""
    import matplotlib.pyplot as plt

    from rmin_pin.cli._mechanism_args import write_printed_json
    from rmin_pin.files import atomic_write_text
    from rmin_pin.mechanism.stiffness import mechanism_contact_stiffness
    from rmin_pin.safety.mechanism_contact import assess_mechanism_contact
    from rmin_pin.safety.stiffness import proportional_gain
    from rmin_pin.viz.plots_mechanism_stiffness import mechanism_stiffness_figure

    cfg, eq = _pose(mm, args)
    point = args.point or (cfg.point if cfg is not None else "output")
    Kp = _controller(mm, args)
    if args.theta is not None:
        theta = math.radians(args.theta)
    elif cfg is not None:
        theta = cfg.theta_c
    else:  # the softest direction of Kc
        from rmin_pin.mechanism.stiffness import mechanism_controller_stiffness

        K = Kp if Kp is not None else mechanism_controller_stiffness(mm, eq, proportional_gain())
        _, v = mechanism_contact_stiffness(mm, eq, K, point).principal()
        theta = math.atan2(v[1, 0], v[0, 0])
    speed = args.speed if args.speed is not None else (cfg.speed if cfg else 1.0)
    body = args.body or (cfg.body_region if cfg else "head")
    c = assess_mechanism_contact(
        mm, eq, point, theta, speed, body, Kp=Kp, config=cfg.name if cfg else None,
        body_file=args.body_file, force_limit=args.force_limit,
    )  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    d = c.as_dict()
    atomic_write_text(out / "stiffness.csv", _csv_row(d))
    plt.close(mechanism_stiffness_figure(mm, eq.q, c, out / "stiffness.png"))
    return write_printed_json(out / "stiffness.json", d)
