"""Open every robot of Gepetto's example-parallel-robots as a mechanism (a local check).

Not in the test suite: it needs a copy of https://github.com/Gepetto/example-parallel-robots
(a clone, or a bare git directory: its ``robots/*/robot.{urdf,yaml}`` are read with
``git show`` into a temporary folder, never copied into this project). For each robot
folder it prints one line: opened (the plane map, the locked joints, the home
equilibrium: output, motor angles and torques, stability; two checks written apart
from the package's core — the closure residual there by Pinocchio on the folder's own
URDF, and the motor torques by virtual work, central differences of Pinocchio's
potential energy of that URDF; and the workspace area at a coarse resolution) or
refused (the ``ModelError`` message).

Run: ``python benchmarks/check_epr_robots.py PATH [--resolution 0.01]``
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import rmin_pin
from rmin_pin.errors import ModelError, RMinError
from rmin_pin.mechanism.epr_plane import plane_map
from rmin_pin.mechanism.workspace import mechanism_workspace


def _robot_folders(source: Path, tmp: Path) -> tuple[str, Path, list[Path]]:
    """The commit, the ``robots`` folder and the robot folders (those holding a
    ``robot.urdf`` or a ``robot.yaml``) of a clone or of a bare git directory."""
    if (source / "robots").is_dir():
        rev = subprocess.run(
            ["git", "-C", str(source), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
        ).stdout.strip()
        found = {p.parent for p in (source / "robots").glob("**/robot.*")}
        return rev or "?", source / "robots", sorted(found)
    git = ["git", "--git-dir", str(source)]
    rev = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    files = subprocess.run(
        [*git, "ls-tree", "-r", "--name-only", "HEAD", "robots"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    folders = set()
    for name in files:
        if Path(name).name in ("robot.urdf", "robot.yaml"):
            out = tmp / name
            out.parent.mkdir(parents=True, exist_ok=True)
            blob = subprocess.run([*git, "show", f"HEAD:{name}"], capture_output=True, check=True)
            out.write_bytes(blob.stdout)
            folders.add(out.parent)
    return rev.stdout.strip(), tmp / "robots", sorted(folders)


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x + 0.0:.4g}" for x in np.asarray(v, float)) + "]"


def _original_q(model, mm, q: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    qo = pin.neutral(model)
    for j in range(1, model.njoints):
        if model.names[j] in mm.joint_names:
            qo[model.joints[j].idx_q] = q[mm.joint_names.index(model.names[j])]
    return qo


def virtual_work_torques(folder: Path, mm, eq, h: float = 1e-6) -> np.ndarray:
    """Motor torques by virtual work: central differences of Pinocchio's potential
    energy of the folder's own URDF (its own world and gravity) along the closed
    configurations of the forward model, ``tau_i = dU/dqa_i`` (a mechanism with no
    passive freedom, no springs)."""
    import pinocchio as pin

    from rmin_pin.mechanism.gsm import forward_gsm

    model = pin.buildModelFromUrdf(str(folder / "robot.urdf"))
    data = model.createData()
    tau = np.zeros(eq.qa.size)
    # the KKT tolerance is absolute: for torques of 1e6 N m (5bar_linkage) 1e-10 is
    # below their round-off; 1e-15 relative keeps the positions exact
    tol = max(1e-10, 1e-15 * float(np.abs(eq.motor_torques).max()))
    for i in range(eq.qa.size):
        U = []
        for s in (1.0, -1.0):
            qa = eq.qa.copy()
            qa[i] += s * h
            f = forward_gsm(mm, qa, guess=eq, tol=tol)
            U.append(pin.computePotentialEnergy(model, data, _original_q(model, mm, f.q)))
        tau[i] = (U[0] - U[1]) / (2 * h)
    return tau


def original_residual(folder: Path, mm, q: np.ndarray) -> float:
    """The largest closure gap at ``q`` by Pinocchio on the folder's own URDF (joints
    the mechanism locked at 0): ``|log6(oMf1^-1 oMf2)|`` for a ``'6d'`` pair, the
    distance of the origins for a ``'3d'`` one."""
    import pinocchio as pin
    import yaml

    model = pin.buildModelFromUrdf(str(folder / "robot.urdf"))
    data = model.createData()
    pin.forwardKinematics(model, data, _original_q(model, mm, q))
    pin.updateFramePlacements(model, data)
    spec = yaml.safe_load((folder / "robot.yaml").read_text())
    gap = 0.0
    for (a, b), kind in zip(spec["closed_loop"], spec["type"], strict=True):
        Ma, Mb = (data.oMf[model.getFrameId(f)] for f in (a, b))
        if kind.lower() == "6d":
            gap = max(gap, float(np.linalg.norm(pin.log6(Ma.inverse() * Mb).vector)))
        else:
            gap = max(gap, float(np.linalg.norm(Ma.translation - Mb.translation)))
    return gap


def check(folder: Path, root: Path, resolution: float) -> str:
    name = folder.relative_to(root).as_posix()
    if not (folder / "robot.yaml").is_file() or not (folder / "robot.urdf").is_file():
        missing = [f for f in ("robot.urdf", "robot.yaml") if not (folder / f).is_file()]
        return f"| {name} | no {', '.join(missing)} | | |"
    try:
        mm = rmin_pin.load(folder)
    except ModelError as exc:
        msg = str(exc).replace(str(folder) + "/", "").replace("|", "/")
        return f"| {name} | refused: {msg} | | |"
    eq = mm.home_equilibrium
    assert eq is not None
    pm = plane_map(mm.mechanism.urdf)
    plane = "x-z" if pm is None else f"normal {_fmt(pm.normal)}"
    locked = f", locked {', '.join(pm.locked)}" if pm is not None and pm.locked else ""
    tried = []
    for res in (resolution, resolution / 2, resolution / 5, resolution / 10):
        t0 = time.perf_counter()
        try:
            ws = mechanism_workspace(mm, eq, res, torque_limit=math.inf)
        except RMinError as exc:  # the first cell not reached from home: finer cells
            tried.append(f"{res:g} m: {str(exc).replace('|', '/')}")
            continue
        area = f"{ws.area:.4g} m² ({res:g} m cells, {time.perf_counter() - t0:.1f} s)"
        if tried:
            area += f"; coarser failed ({'; '.join(tried)})"
        break
    else:
        heavy = max(range(1, mm.model.njoints), key=lambda j: mm.model.inertias[j].mass)
        area = (
            f"failed at every resolution ({tried[0]}; ...; {tried[-1]}); heaviest body: "
            f"joint {mm.model.names[heavy]!r}, {mm.model.inertias[heavy].mass:.4g} kg"
        )
    home = (
        f"output {_fmt(eq.output)} m, qa {_fmt(eq.qa)} rad, torques "
        f"{_fmt(eq.motor_torques)} N m, {'stable' if eq.stable else 'UNSTABLE'}; closure "
        f"on the original URDF (Pinocchio) {original_residual(folder, mm, eq.q):.1e}"
    )
    if mm.passive.size == mm.m and not mm.torsion and not mm.linear_joint:
        vw = virtual_work_torques(folder, mm, eq)
        rel = np.abs(vw - eq.motor_torques).max() / max(np.abs(eq.motor_torques).max(), 1e-300)
        home += f"; torques by virtual work (original URDF) {_fmt(vw)}, rel. diff {rel:.1e}"
    return (
        f"| {name} | opens: {len(mm.mechanism.actuated)} motors {list(mm.mechanism.actuated)}, "
        f"{len(mm.mechanism.closures)} closures ({mm.m} rows), {mm.n} joints, plane {plane}"
        f"{locked} | {home} | {area} |"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source", type=Path, help="a clone or a bare git directory")
    ap.add_argument("--resolution", type=float, default=0.01, help="workspace cell [m]")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        rev, root, folders = _robot_folders(args.source, Path(tmp))
        print(f"example-parallel-robots at {rev}: {len(folders)} robot folders")
        print("| robot | result | home equilibrium | workspace (no torque limit) |")
        print("|---|---|---|---|")
        for folder in folders:
            print(check(folder, root, args.resolution), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
