"""``--robot 3rrr`` / ``--mechanism FOLDER``: the sub-commands that apply to any mechanism.

A command that serves a mechanism (:mod:`rmin_pin.mechanism`) adds
:func:`add_mechanism_arguments` and asks :func:`mechanism_from_args` first; a command
that does not apply to one calls :func:`refuse_mechanism`, which says so in one line.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from rmin_pin.errors import InputError, RMinError
from rmin_pin.mechanism.builtins import MECHANISM_NAMES
from rmin_pin.mechanism.model import MechanismModel

__all__ = [
    "MECHANISM_COMMANDS",
    "MECHANISM_NAMES",
    "mechanism_refusal",
    "add_mechanism_arguments",
    "mechanism_from_args",
    "mechanism_keys_from_args",
    "refuse_mechanism",
    "run_mechanism_export",
    "run_mechanism_gsm",
    "run_mechanism_simulate",
    "run_mechanism_workspace",
    "write_mechanism_files",
]


#: The sub-commands that take ``--robot 3rrr`` / ``--mechanism FOLDER``.
MECHANISM_COMMANDS = (
    "design", "explore", "export", "gsm", "impact", "safety-map", "simulate", "stiffness",
    "urdf", "view", "workspace",
)  # fmt: skip
#: Why each other sub-command does not (said in one line, before argparse's choices).
_WHY_NOT = {
    "impact-campaign": "the impact scenarios (Sec. 7) are the family's contact points and plant",
    "impact-study": "the impact scenarios (Sec. 7) are the family's contact points and plant",
    "report": "the report reproduces the paper's tables for the family's robots",
    "stop-study": "the stop study is R-Min's stop between links i2 and i3 (Sec. 5.3)",
    "track": "tracking (Sec. 4.3) runs the family's reference move and plant; on a "
    "mechanism use rmin_pin.mechanism.simulate",
}


def mechanism_refusal(argv: list[str]) -> str | None:
    """The one-line refusal of a sub-command that does not apply to a mechanism named on
    its command line (``--robot 3rrr``, ``--mechanism FOLDER``), else None."""
    argv = [str(a) for a in argv]
    if not argv or argv[0] in MECHANISM_COMMANDS:
        return None
    named = None
    for k, a in enumerate(argv):
        if a in ("--robot", "--mechanism") and k + 1 < len(argv):
            value = argv[k + 1]
        elif a.startswith(("--robot=", "--mechanism=")):
            value = a.split("=", 1)[1]
        else:
            continue
        if a.startswith("--mechanism") or value in MECHANISM_NAMES:
            named = value
    if named is None:
        return None
    why = _WHY_NOT.get(argv[0], "it applies to the R-Min family's robots only")
    served = ", ".join(MECHANISM_COMMANDS)
    return f"{named} is a mechanism: {why} (mechanisms: {served})"


def add_mechanism_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--mechanism FOLDER`` (URDF + YAML, ``rmin-pin urdf --robot 3rrr``)."""
    parser.add_argument(
        "--mechanism",
        metavar="FOLDER",
        default=None,
        help="a mechanism folder (URDF + example-parallel-robots YAML); replaces --robot",
    )


def mechanism_from_args(args: argparse.Namespace) -> MechanismModel | None:
    """The mechanism named by ``--mechanism`` or a mechanism ``--robot``, else None."""
    source = getattr(args, "mechanism", None)
    if source is None and getattr(args, "robot", None) in MECHANISM_NAMES:
        source = args.robot
    if source is None:
        return None
    if getattr(args, "design", None):
        raise InputError("--design applies to the R-Min family, not to a mechanism")
    from rmin_pin.mechanism.loading import load_mechanism

    return load_mechanism(source, mechanism_keys_from_args(args))


def mechanism_keys_from_args(args: argparse.Namespace) -> dict[str, object]:
    """The ``--set KEY=VALUE`` keys of a built-in mechanism generator (numbers; the
    generator checks the keys and values)."""
    from rmin_pin.robots.keys import parse_override

    texts = getattr(args, "overrides", None) or []
    return dict(parse_override(text) for text in texts)


def refuse_mechanism(args: argparse.Namespace, what: str) -> None:
    """Raise a one-line ValueError if the options name a mechanism (``what`` is why)."""
    if getattr(args, "mechanism", None) or getattr(args, "robot", None) in MECHANISM_NAMES:
        name = getattr(args, "mechanism", None) or args.robot
        raise InputError(f"{name}: {what} applies to the R-Min family's robots only")


def write_mechanism_files(args: argparse.Namespace) -> list[Path]:
    """``rmin-pin urdf --robot 3rrr``: the URDF and YAML of a built-in mechanism."""
    from rmin_pin.mechanism.builtins import builtin_mechanism
    from rmin_pin.mechanism.files import write_mechanism

    if args.stem:
        raise InputError("--stem applies to the R-Min family, not to a mechanism")
    return list(write_mechanism(builtin_mechanism(args.robot, mechanism_keys_from_args(args)),
                                args.out))


def run_mechanism_export(mm: MechanismModel, args: argparse.Namespace) -> int:
    """``rmin-pin export`` on a mechanism: ``<name>.xml`` (MJCF, the home equilibrium as
    keyframe unless ``--no-keyframe``) or the URDF + YAML folder (``--format epr``)."""
    from rmin_pin.files import atomic_write_text
    from rmin_pin.mechanism.files import write_mechanism
    from rmin_pin.mechanism.mjcf import mechanism_mjcf

    if args.stem:
        raise InputError("--stem applies to the R-Min family; a mechanism's files take its name")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report: dict = {"name": mm.name, "mechanism_hash": mm.mechanism_hash, "format": args.format}
    if args.format == "mjcf":
        key = None if args.no_keyframe else mm.home_equilibrium
        path = atomic_write_text(out / f"{mm.name}.xml", mechanism_mjcf(mm, keyframe=key))
        report["files"] = [str(path)]
        if key is not None:
            report["keyframe"] = {"q": key.q.tolist(), "motor_torques": key.motor_torques.tolist()}
    else:
        report["files"] = [str(p) for p in write_mechanism(mm.mechanism, out)]
    print(json.dumps(report, indent=2))
    return 0


def run_mechanism_gsm(mm: MechanismModel, args: argparse.Namespace) -> int:
    """``rmin-pin gsm`` on a mechanism: forward (``--qa``) or inverse (``--p``)."""
    from rmin_pin.mechanism.gsm import forward_gsm, inverse_gsm

    if getattr(args, "payload", 0.0):
        raise InputError("--payload is not supported for a mechanism yet")
    home = mm.home_equilibrium
    if args.qa is not None:
        eq = forward_gsm(mm, args.qa, guess=home)
    else:
        eq = inverse_gsm(mm, args.p, guess=home)
    print(json.dumps(eq.as_dict(), indent=2))
    return 0


def write_printed_json(path: Path, value: object) -> int:
    """Write ``value`` as indented JSON to ``path`` (its folder made, atomically), print
    it, and return the exit code 0."""
    from rmin_pin.files import atomic_write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(value, indent=2)
    atomic_write_text(path, text + "\n")
    print(text)
    return 0


def run_mechanism_simulate(mm: MechanismModel, args: argparse.Namespace) -> int:
    """``rmin-pin simulate`` on a mechanism: RK4 on Eq. (19) from an equilibrium held by
    its motor torques, every ``qg`` displaced by ``--displacement`` (or ``--qg``)."""
    from rmin_pin.mechanism.dynamics import independent_coordinates
    from rmin_pin.mechanism.gsm import forward_gsm
    from rmin_pin.mechanism.simulate import simulate_mechanism

    if args.method not in ("auto", "rk4") or args.viscous or args.coulomb:
        raise InputError("a mechanism simulates with --method rk4 (auto), no friction")
    assert mm.home_equilibrium is not None
    eq = mm.home_equilibrium
    if args.equilibrium is not None:
        eq = forward_gsm(mm, args.equilibrium, guess=eq)
    coords = independent_coordinates(mm, mm.home_q)
    ng = coords.generalized.size
    q0 = eq.q.copy()
    if args.qg is not None:
        if len(args.qg) != ng:
            raise InputError(f"--qg takes {ng} values {coords.names}, got {len(args.qg)}")
        q0[coords.generalized] = args.qg
    else:
        q0[coords.generalized] += args.displacement
    dqg = np.zeros(ng) if args.dqg is None else np.array(args.dqg, float)
    tau = eq.motor_torques if args.torque is None else np.array(args.torque, float)
    tr = simulate_mechanism(mm, coords, q0, dqg, tau, args.t, args.dt)
    budget = tr.energy - tr.qg[:, : mm.actuated.size] @ tau
    summary = {
        "mechanism": mm.name,
        "mechanism_hash": mm.mechanism_hash,
        "coordinates": list(coords.names),
        "t_final_s": float(tr.t[-1]),
        "samples": int(tr.t.size),
        "torque_nm": tau.tolist(),
        "qg0_rad": tr.qg[0].tolist(),
        "qg_final_rad": tr.qg[-1].tolist(),
        "energy_initial_j": float(tr.energy[0]),
        "energy_final_j": float(tr.energy[-1]),
        "max_energy_balance_error_j": float(np.max(np.abs(budget - budget[0]))),
    }
    if args.save_trajectory:  # the mechanism inside: rmin-pin view --replay plays it
        tr.save(Path(args.out) / "trajectory", mm, {"torque_nm": tau.tolist()})
        summary["trajectory"] = "trajectory.npz"
    return write_printed_json(Path(args.out) / "summary.json", summary)


def run_mechanism_workspace(mm: MechanismModel, args: argparse.Namespace) -> int:
    """``rmin-pin workspace`` on a mechanism: map, JSON summary (area in m^2) and figure."""
    import matplotlib.pyplot as plt

    from rmin_pin.files import atomic_write_text
    from rmin_pin.mechanism.workspace import CellStatus, mechanism_workspace
    from rmin_pin.viz.plots_mechanism import (
        plot_mechanism_singularities,
        plot_mechanism_workspace,
    )

    if not (math.isfinite(args.resolution) and args.resolution > 0):
        raise InputError(f"--resolution must be a positive length [m], got {args.resolution}")
    limit = math.inf if args.torque_limit is None else args.torque_limit
    if not limit > 0:
        raise InputError(f"--torque-limit must be a positive torque [N m], got {limit}")
    phi = getattr(args, "orientation", 0.0) or 0.0
    assert mm.home_equilibrium is not None
    ws = mechanism_workspace(mm, mm.home_equilibrium, args.resolution, phi, limit)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = mm.name
    np.savez_compressed(
        out / f"workspace_{name}.npz",
        x=ws.x,
        z=ws.z,
        status=ws.status,
        max_torque=ws.max_torque,
        singularity=ws.singularity,
        icn_type1=np.asarray(ws.icn_type1, float),
        icn_type2=np.asarray(ws.icn_type2, float),
    )
    summary = {
        "mechanism": name,
        "mechanism_hash": mm.mechanism.mechanism_hash,
        "output": mm.mechanism.output.kind,
        "orientation_rad": phi if mm.mechanism.output.kind == "pose" else None,
        "resolution_m": args.resolution,
        "torque_limit_Nm": None if math.isinf(limit) else limit,
        "area_m2": ws.area,
        "area_unlimited_m2": ws.unlimited_area,
        "cells": {s.name.lower(): int(np.count_nonzero(ws.status == s)) for s in CellStatus},
    }
    atomic_write_text(out / f"workspace_{name}.json", json.dumps(summary, indent=2) + "\n")
    q, label = mm.home_equilibrium.q, "mechanism at home"
    if mm.mechanism.output.kind == "pose" and phi != mm.home_equilibrium.output[2]:
        from rmin_pin.mechanism.gsm import inverse_gsm

        home = mm.home_equilibrium.output
        try:  # the mechanism at home turned to the slice's orientation, if it has one there
            q = inverse_gsm(mm, [home[0], home[1], phi], guess=mm.home_equilibrium).q
            label = f"mechanism at home, φ = {math.degrees(phi):.4g}°"
        except RMinError:
            label = "mechanism at home (φ of home)"
    png = out / f"workspace_{name}.png"
    plt.close(plot_mechanism_workspace(ws, name, png, mm, q, label))
    png = out / f"singularities_{name}.png"
    plt.close(plot_mechanism_singularities(ws, name, png, mm, q, label))
    print(json.dumps(summary, indent=2))
    return 0
